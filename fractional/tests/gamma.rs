//! Gamma against values known in closed form, on both sides of the reflection at 1/2.

use fractional::gamma;

#[test]
fn gamma_matches_closed_forms() {
    let sqrt_pi = std::f64::consts::PI.sqrt();
    for (x, exact) in [
        (5.0, 24.0),
        (1.5, sqrt_pi / 2.0),
        (0.5, sqrt_pi),
        (0.25, 3.625_609_908_221_908),
        (-0.5, -2.0 * sqrt_pi),
        (-1.5, 4.0 * sqrt_pi / 3.0),
    ] {
        let got = gamma(x);
        assert!((got - exact).abs() <= 1e-13 * exact.abs(), "Gamma({x}) = {got}, exact {exact}");
    }
}
