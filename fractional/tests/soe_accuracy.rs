//! SoeGl against the full-memory GL sum, computed for every step at once by FFT convolution.

use fractional::{FullGl, Memory, ShortMemory, SoeDesign, SoeGl, SoeMethod, gl_weights};
use rustfft::{FftPlanner, num_complex::Complex};
use std::sync::Arc;

/// sum_{j=0..n} g_j x_(n-j) for every n.
fn full_convolution(g: &[f64], x: &[f64]) -> Vec<f64> {
    let n = x.len();
    let size = (2 * n).next_power_of_two();
    let mut planner = FftPlanner::new();
    let forward = planner.plan_fft_forward(size);
    let inverse = planner.plan_fft_inverse(size);
    let pad = |v: &[f64]| {
        let mut c: Vec<Complex<f64>> = v.iter().map(|&r| Complex::new(r, 0.0)).collect();
        c.resize(size, Complex::new(0.0, 0.0));
        c
    };
    let (mut a, mut b) = (pad(&g[..n]), pad(x));
    forward.process(&mut a);
    forward.process(&mut b);
    for (p, q) in a.iter_mut().zip(&b) {
        *p *= q;
    }
    inverse.process(&mut a);
    a[..n].iter().map(|c| c.re / size as f64).collect()
}

/// The m-th backward difference, zero before enough samples exist.
fn difference(x: &[f64], m: usize) -> Vec<f64> {
    let mut d = x.to_vec();
    for _ in 0..m {
        let previous = d.clone();
        for k in 0..d.len() {
            d[k] = if k == 0 { 0.0 } else { previous[k] - previous[k - 1] };
        }
    }
    d
}

struct Outcome {
    normalized: f64,
    bound_held: bool,
}

fn compare(alpha: f64, h: f64, n: usize, tolerance: f64, method: SoeMethod, signal: impl Fn(f64) -> f64) -> Outcome {
    let m = alpha.floor() as usize;
    let q = alpha - m as f64;
    let x: Vec<f64> = (0..n).map(|k| signal(k as f64 * h)).collect();
    let input = difference(&x, m);
    let scale = h.powf(-alpha);
    let reference: Vec<f64> = full_convolution(&gl_weights(q, n), &input).iter().map(|v| v * scale).collect();
    let design = Arc::new(SoeDesign::with_method(q, tolerance, n, method).unwrap());
    assert_eq!(design.method, method);
    let mut soe = SoeGl::new(design.clone()).unwrap();
    let (mut worst, mut largest, mut max_input) = (0.0f64, 0.0f64, 0.0f64);
    // The FFT reference carries rounding of about 1e-16 of the largest term, at every step.
    let input_scale = input.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut bound_held = true;
    for k in 0..n {
        let d = soe.derivative(input[k], h, alpha);
        soe.push(input[k]);
        max_input = max_input.max(input[k].abs());
        let error = (d - reference[k]).abs();
        let rounding = 1e-12 * (reference[k].abs() + scale * input_scale);
        if error > design.bound(h, alpha, max_input) + rounding {
            if bound_held {
                eprintln!(
                    "bound fails first at step {k}: error {error:e}, bound {:e}, d {d:e}, reference {:e}",
                    design.bound(h, alpha, max_input),
                    reference[k]
                );
            }
            bound_held = false;
        }
        worst = worst.max(error);
        largest = largest.max(reference[k].abs());
    }
    Outcome { normalized: worst / largest, bound_held }
}

fn oscillating(t: f64) -> f64 {
    (3.0 * t).sin() + 0.5 * (7.3 * t + 0.4).cos()
}

fn growing(t: f64) -> f64 {
    (1.0 + t).sqrt() * (1.0 + 0.2 * (0.9 * t).sin()) + 0.05 * t * t
}

/// Both designs: the trapezoidal one and the one balanced truncation reduces from it, each checked
/// against its own a-priori bound.
#[test]
fn soe_matches_full_memory_within_its_tolerance() {
    let n = 100_000;
    for method in [SoeMethod::Trapezoidal, SoeMethod::Balanced] {
        for (tolerance, target) in [(1e-9, 1e-8), (1e-6, 1e-5)] {
            for alpha in [0.5, 1.5, 2.5] {
                for h in [1e-4, 1e-3] {
                    for (name, signal) in [("oscillating", oscillating as fn(f64) -> f64), ("growing", growing)] {
                        let o = compare(alpha, h, n, tolerance, method, signal);
                        eprintln!(
                            "{method:?} eps {tolerance:e} alpha {alpha} h {h:e} {name}: normalized error {:.2e}",
                            o.normalized
                        );
                        assert!(
                            o.normalized <= target,
                            "{method:?} alpha {alpha}, h {h}, {name}: {:.3e} > {target:e}",
                            o.normalized
                        );
                        assert!(o.bound_held, "{method:?} alpha {alpha}, h {h}, {name}: the a-priori bound failed");
                    }
                }
            }
        }
    }
}

/// Balanced truncation keeps at most two thirds of the trapezoidal design's modes for the same
/// tolerance (58 -> 24 for order 0.5 at 1e-9 over 100,001 lags) over the orders, tolerances and horizons a user may set, and never
/// more: where no reduction has fewer, the trapezoidal design is the answer and says so.
#[test]
fn balanced_designs_take_at_most_two_thirds_of_the_modes() {
    for horizon in [1_000, 100_001, 1_000_000] {
        for order in [1e-6, 0.2, 0.5, 0.8, 0.999999] {
            for tolerance in [1e-12, 1e-9, 1e-6, 1e-2] {
                let plain = SoeDesign::new(order, tolerance, horizon).unwrap();
                let balanced = SoeDesign::balanced(order, tolerance, horizon).unwrap();
                let (k, reduced) = (plain.modes.len(), balanced.modes.len());
                eprintln!(
                    "q {order} tolerance {tolerance:e} horizon {horizon}: K {k} -> {reduced} ({:?}), error {:.2e}",
                    balanced.method, balanced.weight_error
                );
                assert!(balanced.weight_error <= tolerance, "{:e}", balanced.weight_error);
                // The design says what it was made for, whichever design it was cut from.
                assert_eq!(
                    (balanced.order, balanced.tolerance, balanced.horizon),
                    (order, tolerance, horizon),
                    "the balanced design's own order, tolerance and horizon"
                );
                assert!(balanced.modes.iter().all(|&(lambda, c, _)| lambda > 0.0 && lambda < 1.0 && c < 0.0));
                match balanced.method {
                    SoeMethod::Balanced => {
                        assert!(3 * reduced <= 2 * k, "q {order} {tolerance:e} {horizon}: {k} -> {reduced}")
                    }
                    SoeMethod::Trapezoidal => assert_eq!(balanced, plain),
                }
                // The fallback is for the corner of the smallest tolerance at the longest horizons, where the
                // Gramian's eigenvectors lose the accuracy the cut needs (benchmarks/WORST_CASES.md); at 1e-9
                // (the default) and above the cut is taken.
                if tolerance >= 1e-9 {
                    assert_eq!(balanced.method, SoeMethod::Balanced, "q {order} {tolerance:e} {horizon}");
                }
            }
        }
    }
    // The cut starts from a design for a tenth of the tolerance where one can be made: for the
    // controller's default (order 0.5, 1e-9 over 100,001 lags) its cut keeps 24 modes, where the cut of
    // the design for the tolerance itself keeps 25.
    let default = SoeDesign::balanced(0.5, 1e-9, 100_001).unwrap();
    assert_eq!((default.modes.len(), default.method), (24, SoeMethod::Balanced));
}

#[test]
fn designs_stay_small_and_grow_with_the_log_of_the_horizon() {
    let mut previous = 0;
    for horizon in [1_000, 10_000, 100_000, 1_000_000] {
        let d = SoeDesign::new(0.5, 1e-9, horizon).unwrap();
        eprintln!("horizon {horizon}: {} modes, l1 weight error {:.2e}", d.modes.len(), d.weight_error);
        assert!(d.weight_error <= 1e-9);
        assert!(d.modes.len() <= 120, "{} modes", d.modes.len());
        assert!(d.modes.len() >= previous);
        previous = d.modes.len();
    }
}

#[test]
fn lagged_sum_after_equals_pushing_for_every_memory() {
    let design = Arc::new(SoeDesign::new(0.5, 1e-9, 1000).unwrap());
    let mut memories: Vec<Box<dyn Memory>> =
        vec![Box::new(FullGl::new(0.5)), Box::new(SoeGl::new(design).unwrap()), Box::new(ShortMemory::new(0.5, 10))];
    for memory in &mut memories {
        for k in 0..200 {
            let x = (k as f64 * 0.37).sin();
            let predicted = memory.lagged_sum_after(x);
            memory.push(x);
            let actual = memory.lagged_sum();
            assert!((predicted - actual).abs() < 1e-14, "step {k}: {predicted} vs {actual}");
        }
    }
}

#[test]
fn saved_numbers_restore_the_same_memory() {
    let design = Arc::new(SoeDesign::new(0.5, 1e-9, 1000).unwrap());
    let mut soe = SoeGl::new(design.clone()).unwrap();
    let mut short = ShortMemory::new(0.5, 7);
    for k in 0..50 {
        soe.push(k as f64);
        short.push(k as f64);
    }
    let soe_again = SoeGl::from_numbers(design, &soe.to_numbers()).unwrap();
    assert_eq!(soe_again.lagged_sum().to_bits(), soe.lagged_sum().to_bits());
    let short_again = ShortMemory::from_numbers(0.5, 7, &short.to_numbers()).unwrap();
    assert_eq!(short_again.lagged_sum().to_bits(), short.lagged_sum().to_bits());
}

/// The short memory is a different law: its error against full memory is what Podlubny's bound says.
#[test]
fn short_memory_error_is_within_its_bound() {
    let (h, n, length) = (1e-3, 20_000, 1000);
    let x: Vec<f64> = (0..n).map(|k| oscillating(k as f64 * h)).collect();
    let reference = full_convolution(&gl_weights(0.5, n), &x);
    let mut short = ShortMemory::new(0.5, length);
    let mut worst: f64 = 0.0;
    for k in 0..n {
        let d = short.derivative(x[k], h, 0.5);
        short.push(x[k]);
        worst = worst.max((d - reference[k] * h.powf(-0.5)).abs());
    }
    let bound = short.bound(h, 0.5, 1.5);
    assert!(worst <= bound, "{worst} > {bound}");
    assert!(worst > 1e-3 * bound, "the short memory really differs ({worst})");
}
