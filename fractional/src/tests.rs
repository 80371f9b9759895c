use super::*;

/// The closed form D^q t^p = Gamma(p + 1) / Gamma(p + 1 - q) t^(p - q).
fn power_derivative(p: f64, q: f64, t: f64) -> f64 {
    gamma(p + 1.0) / gamma(p + 1.0 - q) * t.powf(p - q)
}

fn gl_at_end(q: f64, h: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
    let mut memory = FullGl::new(q);
    for k in 0..n {
        memory.push(f(k as f64 * h));
    }
    memory.derivative(f(n as f64 * h), h, q)
}

#[test]
fn weights_of_integer_orders_are_binomial() {
    assert_eq!(gl_weights(1.0, 4), vec![1.0, -1.0, 0.0, 0.0]);
    assert_eq!(gl_weights(2.0, 4), vec![1.0, -2.0, 1.0, 0.0]);
    let half = gl_weights(0.5, 3);
    assert!((half[1] + 0.5).abs() < 1e-16 && (half[2] + 0.125).abs() < 1e-16);
}

/// GL is first order in h: halving h halves the error against the closed form.
#[test]
fn power_functions_converge_at_first_order() {
    for (p, q) in [(1.0, 0.5), (2.0, 0.5), (1.5, 0.5), (2.0, 0.3)] {
        let t = 1.0;
        let exact = power_derivative(p, q, t);
        let errors: Vec<f64> = [1e-2, 5e-3, 2.5e-3]
            .iter()
            .map(|&h| (gl_at_end(q, h, (t / h).round() as usize, |s| s.powf(p)) - exact).abs())
            .collect();
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!((1.8..2.2).contains(&ratio), "p = {p}, q = {q}: error ratio {ratio} ({errors:?})");
        }
        // Measured up to 9.4e-4 of the value at h = 2.5e-3 (GL's first-order error C h).
        assert!(errors[2] < 2e-3 * exact.abs().max(1.0), "{errors:?}");
    }
}

/// D^0.5 sin t = sum_k (-1)^k t^(2k+0.5) / Gamma(2k + 1.5), from the series of sin.
#[test]
fn half_derivative_of_sine() {
    let t: f64 = 2.0;
    let mut exact = 0.0;
    for k in 0..30 {
        let p = 2 * k + 1;
        exact += (-1f64).powi(k) / gamma(p as f64 + 1.0) * power_derivative(p as f64, 0.5, t);
    }
    let e1 = (gl_at_end(0.5, 1e-3, 2000, f64::sin) - exact).abs();
    let e2 = (gl_at_end(0.5, 5e-4, 4000, f64::sin) - exact).abs();
    // Measured e1 = 2.3e-4 (first order: C h at h = 1e-3).
    assert!(e1 < 5e-4 && (1.8..2.2).contains(&(e1 / e2)), "errors {e1:e} {e2:e}");
}

/// Order 1.5 in split form (order 0.5 on the sampled derivative) against the closed form of t^3.
#[test]
fn split_form_of_order_one_and_a_half() {
    let h = 1e-3;
    let n = 1000;
    let mut memory = FullGl::new(0.5);
    for k in 0..n {
        let t = k as f64 * h;
        memory.push(3.0 * t * t);
    }
    let got = memory.derivative(3.0, h, 0.5);
    let exact = power_derivative(3.0, 1.5, 1.0);
    // Measured 3.7e-4 of the value (first order at h = 1e-3); an unsplit or wrongly split order misses by
    // order 1.
    assert!((got - exact).abs() < 1e-3 * exact, "{got} vs {exact}");
}

#[test]
fn lagged_sum_after_equals_pushing() {
    let mut memory = FullGl::new(0.5);
    for k in 0..37 {
        memory.push((k as f64 * 0.3).sin());
    }
    let predicted = memory.lagged_sum_after(0.25);
    memory.push(0.25);
    assert!((predicted - memory.lagged_sum()).abs() < 1e-15);
}
