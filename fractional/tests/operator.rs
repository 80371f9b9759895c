//! The split-form operator against closed-form fractional derivatives: first order in h.

use fractional::{MemoryChoice, MemoryFactory, Operator, SoeMethod, gamma};

fn at_one(alpha: f64, p: f64, h: f64, choice: MemoryChoice) -> f64 {
    let n = (1.0 / h).round() as usize;
    let factory = MemoryFactory::new(alpha - alpha.floor(), choice).unwrap();
    let mut op = Operator::new(alpha, &factory, n + 1).unwrap();
    let mut d = 0.0;
    for k in 0..=n {
        d = op.step((k as f64 * h).powf(p), h);
    }
    d
}

#[test]
fn powers_converge_at_first_order_for_every_memory() {
    let soe = MemoryChoice::SumOfExponentials { tolerance: 1e-12, horizon: 20_000, method: SoeMethod::Trapezoidal };
    for choice in [MemoryChoice::Full, soe] {
        for (alpha, p) in [(0.5, 2.0), (1.5, 3.0), (2.5, 3.0), (2.5, 4.0)] {
            let exact = gamma(p + 1.0) / gamma(p + 1.0 - alpha);
            let errors: Vec<f64> =
                [4e-3, 2e-3, 1e-3].iter().map(|&h| (at_one(alpha, p, h, choice) - exact).abs()).collect();
            for pair in errors.windows(2) {
                let ratio = pair[0] / pair[1];
                assert!((1.8..2.3).contains(&ratio), "{choice:?} alpha {alpha} t^{p}: errors {errors:?}");
            }
            // Measured up to 1.9e-3 of the value at h = 1e-3 (first order), the same for both memories.
            assert!(errors[2] < 4e-3 * exact, "{errors:?} vs {exact}");
        }
    }
}

/// D^1.5 sin t = sum_k (-1)^k t^(2k+1-1.5) / Gamma(2k + 2 - 1.5), from the series of sin.
#[test]
fn sine_of_order_one_and_a_half() {
    let t: f64 = 1.0;
    let exact: f64 =
        (0..25).map(|k| (-1f64).powi(k) * t.powf(2.0 * k as f64 - 0.5) / gamma(2.0 * k as f64 + 0.5)).sum();
    let run = |h: f64| {
        let n = (t / h).round() as usize;
        let factory = MemoryFactory::new(0.5, MemoryChoice::Full).unwrap();
        let mut op = Operator::new(1.5, &factory, n + 1).unwrap();
        let mut d = 0.0;
        for k in 0..=n {
            d = op.step((k as f64 * h).sin(), h);
        }
        (d - exact).abs()
    };
    let (e1, e2) = (run(2e-3), run(1e-3));
    // Measured e2 = 8.5e-4 (first order at h = 1e-3).
    assert!(e2 < 2e-3 && (1.7..2.3).contains(&(e1 / e2)), "errors {e1:e} {e2:e}, exact {exact}");
}
