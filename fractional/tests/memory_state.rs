//! What a memory keeps across an FMU state: its numbers restore a memory that continues exactly as the
//! original, for each kind; and the reported mode count is the design's.

use fractional::{Memory, MemoryChoice, MemoryFactory, SoeMethod};

fn continues_after_restore(choice: MemoryChoice) {
    let factory = MemoryFactory::new(0.5, choice).unwrap();
    let mut original = factory.empty(64).unwrap();
    for k in 0..40 {
        original.push((k as f64 * 0.37).sin() + 0.1 * k as f64);
    }
    let numbers = original.to_numbers();
    assert!(!numbers.is_empty(), "{choice:?}: a memory with 40 samples has something to save");
    let mut restored = factory.restore(&numbers).unwrap();
    for k in 40..60 {
        assert_eq!(restored.lagged_sum().to_bits(), original.lagged_sum().to_bits(), "{choice:?}, sample {k}");
        assert_eq!(restored.lagged_sum_after(0.25).to_bits(), original.lagged_sum_after(0.25).to_bits());
        let x = (k as f64 * 0.37).cos();
        original.push(x);
        restored.push(x);
    }
}

#[test]
fn every_memory_continues_after_a_restore() {
    continues_after_restore(MemoryChoice::Full);
    continues_after_restore(MemoryChoice::SumOfExponentials {
        tolerance: 1e-9,
        horizon: 1000,
        method: SoeMethod::Trapezoidal,
    });
    continues_after_restore(MemoryChoice::Short { length: 16 });
}

#[test]
fn the_mode_count_is_the_designs() {
    let soe = MemoryFactory::new(
        0.5,
        MemoryChoice::SumOfExponentials { tolerance: 1e-9, horizon: 100_000, method: SoeMethod::Trapezoidal },
    )
    .unwrap();
    let design = soe.design.as_ref().unwrap();
    assert!(design.modes.len() > 1, "a design of {} modes", design.modes.len());
    assert_eq!(soe.modes(), design.modes.len());
    assert_eq!(MemoryFactory::new(0.5, MemoryChoice::Full).unwrap().modes(), 0);
}
