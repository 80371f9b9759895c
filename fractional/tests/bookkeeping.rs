//! What the memories and the split operator keep, against values computed here by hand: the first
//! differences of each order, the lengths, the window's bound, the restore checks and the design's
//! stated weight error.

use fractional::{FullGl, GlMemory, Memory, MemoryChoice, MemoryFactory, Operator, ShortMemory, SoeMethod, gl_weights};

/// The GL weights of order q by their recurrence, written out again here.
fn weights(q: f64, n: usize) -> Vec<f64> {
    let mut w = vec![1.0];
    for j in 1..n {
        w.push(w[j - 1] * (1.0 - (q + 1.0) / j as f64));
    }
    w
}

#[test]
fn no_weights_are_no_weights() {
    assert!(gl_weights(0.5, 0).is_empty());
    assert_eq!(gl_weights(0.5, 1), vec![1.0]);
}

/// D^alpha = order-q kernel on the m-th backward difference, which is zero until m samples exist:
/// x = 1, 3, 4, 8, 9, 15 at h = 1, for m = 0 .. 3.
#[test]
fn differences_start_after_m_samples() {
    let x = [1.0, 3.0, 4.0, 8.0, 9.0, 15.0];
    for m in 0..=3usize {
        let alpha = m as f64 + 0.5;
        let factory = MemoryFactory::new(0.5, MemoryChoice::Full).unwrap();
        let mut op = Operator::new(alpha, &factory, 8).unwrap();
        let binomial = [[1.0, 0.0, 0.0, 0.0], [1.0, -1.0, 0.0, 0.0], [1.0, -2.0, 1.0, 0.0], [1.0, -3.0, 3.0, -1.0]][m];
        let difference = |k: usize| if k < m { 0.0 } else { (0..=m).map(|i| binomial[i] * x[k - i]).sum::<f64>() };
        let w = weights(0.5, x.len());
        for k in 0..x.len() {
            let expected: f64 = (0..=k).map(|j| w[j] * difference(k - j)).sum();
            let got = op.step(x[k], 1.0);
            assert!(
                (got - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
                "m = {m}, sample {k}: {got} vs {expected}"
            );
        }
    }
}

/// A full-memory operator preloaded with the differences and samples of a run continues it exactly.
#[test]
fn a_preloaded_operator_continues_the_run() {
    let factory = MemoryFactory::new(0.5, MemoryChoice::Full).unwrap();
    let x: Vec<f64> = (0..30).map(|k| (0.3 * k as f64).sin() + 0.01 * (k * k) as f64).collect();
    let mut stepped = Operator::new(2.5, &factory, 64).unwrap();
    for &xk in &x[..29] {
        stepped.step(xk, 1e-2);
    }
    let history = match stepped.kernel() {
        GlMemory::Full(memory) => memory.history().to_vec(),
        other => panic!("{other:?}"),
    };
    assert_eq!(history.len(), 29);
    let mut preloaded = Operator::new(2.5, &factory, 0).unwrap();
    preloaded.preload_full(history, [x[28], x[27], x[26]], 29, 64);
    assert_eq!(preloaded.step(x[29], 1e-2).to_bits(), stepped.step(x[29], 1e-2).to_bits());
}

/// len() counts every sample pushed, also past the short memory's window.
#[test]
fn every_memory_counts_its_samples() {
    let soe = MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 1000, method: SoeMethod::Trapezoidal };
    for choice in [MemoryChoice::Full, soe, MemoryChoice::Short { length: 5 }] {
        let mut memory = MemoryFactory::new(0.5, choice).unwrap().empty(64).unwrap();
        for n in 0..40 {
            assert_eq!(memory.len(), n, "{choice:?}");
            memory.push(n as f64);
        }
    }
}

/// The window keeps `length` lags (at least one), and Podlubny's bound is h^-alpha |g_0 + ... + g_L| max|x|.
#[test]
fn the_short_window_and_its_bound() {
    assert_eq!(ShortMemory::new(0.5, 5).length(), 5);
    assert_eq!(ShortMemory::new(0.5, 0).length(), 1);
    for (length, h, alpha, max_input) in [(10usize, 1e-3f64, 0.5f64, 2.0f64), (100, 1e-4, 1.5, 0.25)] {
        let q = alpha - alpha.floor();
        let left_out: f64 = weights(q, length + 1).iter().sum();
        let expected = h.powf(-alpha) * left_out.abs() * max_input;
        let got = ShortMemory::new(q, length).bound(h, alpha, max_input);
        assert!((got / expected - 1.0).abs() < 1e-12, "L = {length}: {got:e} vs {expected:e}");
    }
}

/// A restored window: the count is a whole non-negative number and the samples are as many as it and the
/// window allow; anything else is refused.
#[test]
fn a_restored_window_must_fit_its_count() {
    let numbers = |count: f64, samples: usize| {
        let mut n = vec![count];
        n.extend((0..samples).map(|i| i as f64));
        n
    };
    assert!(ShortMemory::from_numbers(0.5, 4, &numbers(3.0, 3)).is_ok());
    assert_eq!(ShortMemory::from_numbers(0.5, 4, &numbers(9.0, 4)).unwrap().len(), 9, "a window past its length");
    for (count, samples) in [(3.0, 2), (2.5, 2), (-1.0, 0), (f64::NAN, 0), (3.0, 4)] {
        assert!(
            ShortMemory::from_numbers(0.5, 4, &numbers(count, samples)).is_err(),
            "count {count}, {samples} samples"
        );
    }
}

/// The design's weight error is the l1 distance of its weights from the exact ones over its horizon:
/// the impulse response of the two memories, lag by lag, measures it independently, for both designs.
#[test]
fn the_stated_weight_error_is_the_measured_one() {
    let horizon = 3000;
    for method in [SoeMethod::Trapezoidal, SoeMethod::Balanced] {
        let soe =
            MemoryFactory::new(0.5, MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon, method }).unwrap();
        assert_eq!(soe.design.as_ref().unwrap().method, method);
        let full = MemoryFactory::new(0.5, MemoryChoice::Full).unwrap();
        let (mut approximate, mut exact) = (soe.empty(horizon + 1).unwrap(), full.empty(horizon + 1).unwrap());
        approximate.push(1.0);
        exact.push(1.0);
        let mut measured = 0.0;
        for _ in 1..=horizon {
            measured += (approximate.lagged_sum() - exact.lagged_sum()).abs();
            approximate.push(0.0);
            exact.push(0.0);
        }
        let stated = soe.weight_error();
        assert!(stated > 0.0 && stated <= 1e-9, "{method:?}: {stated:e}");
        assert!(
            (measured - stated).abs() <= 1e-6 * stated + 1e-15,
            "{method:?}: measured {measured:e}, stated {stated:e}"
        );
        assert_eq!(full.weight_error(), 0.0);
    }
}

/// Each memory says in the log what it is.
#[test]
fn each_memory_describes_itself() {
    let describe = |choice| MemoryFactory::new(0.5, choice).unwrap().describe(1e-3);
    assert!(describe(MemoryChoice::Full).starts_with("memory FullGl"));
    let short = describe(MemoryChoice::Short { length: 200 });
    assert!(short.starts_with("memory ShortMemory") && short.contains("200 samples = 0.2 time units"), "{short}");
    let soe =
        describe(MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 1000, method: SoeMethod::Trapezoidal });
    assert!(soe.starts_with("memory SoeGl") && soe.contains("over 1000 samples"), "{soe}");
    assert!(soe.contains("(trapezoidal design)"), "{soe}");
    let balanced =
        describe(MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 1000, method: SoeMethod::Balanced });
    assert!(balanced.contains("(trapezoidal design reduced by balanced truncation)"), "{balanced}");
}

#[test]
fn a_full_memory_rebuilt_from_one_sample_steps_on() {
    let mut rebuilt = FullGl::from_history(0.5, vec![2.0]);
    let mut pushed = FullGl::new(0.5);
    pushed.push(2.0);
    assert_eq!(rebuilt.lagged_sum_after(1.0).to_bits(), pushed.lagged_sum_after(1.0).to_bits());
    rebuilt.push(1.0);
    pushed.push(1.0);
    assert_eq!(rebuilt.lagged_sum().to_bits(), pushed.lagged_sum().to_bits());
}

/// The design's bound on |D - D_full|: h^-alpha times its l1 weight error times max |input|.
#[test]
fn the_designs_bound_is_its_weight_error_scaled() {
    let design = fractional::SoeDesign::new(0.5, 1e-9, 5000).unwrap();
    for (h, alpha, max_input) in [(1e-3, 0.5, 2.0), (1e-4, 2.5, 0.25)] {
        let expected = f64::powf(h, -alpha) * design.weight_error * max_input;
        let got = design.bound(h, alpha, max_input);
        assert!((got / expected - 1.0).abs() < 1e-12, "{got:e} vs {expected:e}");
    }
}

/// A tolerance that no design of at most 256 modes reaches is refused, naming the limit, instead of
/// halving the node spacing without end.
#[test]
fn an_unreachable_tolerance_is_refused() {
    let err = fractional::SoeDesign::new(0.5, 1e-15, 1_000_000).unwrap_err();
    assert!(err.contains("no design of at most 256 modes"), "{err}");
}

/// A restored exponential-sum memory: its count must be a whole, non-negative number.
#[test]
fn a_restored_exponential_sum_must_have_a_count() {
    let factory = MemoryFactory::new(
        0.5,
        MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 1000, method: SoeMethod::Trapezoidal },
    )
    .unwrap();
    let mut memory = factory.empty(0).unwrap();
    for k in 0..20 {
        memory.push(k as f64);
    }
    let numbers = memory.to_numbers();
    let restored = factory.restore(&numbers).unwrap();
    assert_eq!((restored.len(), restored.lagged_sum().to_bits()), (memory.len(), memory.lagged_sum().to_bits()));
    for count in [2.5, -1.0, f64::NAN] {
        let mut damaged = numbers.clone();
        damaged[0] = count;
        let err = factory.restore(&damaged).unwrap_err();
        // NaN is refused before, as a non-finite number.
        assert!(err.contains("is not a count") || (count.is_nan() && err.contains("non-finite")), "{count}: {err}");
    }
}
