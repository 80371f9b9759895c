//! The closed loop with the exponential-sum memory against the full memory (the definition).

mod common;

use common::{column, run};

fn errors(mode: &str, step: f64, memory: &[(&str, &str)]) -> (Vec<f64>, Vec<f64>) {
    let trace = run(packaging::DIRECT, &[mode], |o| {
        o.step = Some(step);
        o.overrides.extend(memory.iter().map(|(n, v)| (format!("controller.{n}"), v.to_string())));
    });
    (column(&trace, "e_x"), column(&trace, "e_y"))
}

fn worst(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// SoeGl (2) and SoeGlBalanced (4), each against FullGl (1).
#[test]
fn soe_memory_changes_the_closed_loop_by_less_than_1e_7() {
    for mode in ["fosmc", "fosmc_stc"] {
        let full = errors(mode, 1e-4, &[("memory", "1")]);
        for (memory, name) in [("2", "SoeGl"), ("4", "SoeGlBalanced")] {
            let soe = errors(mode, 1e-4, &[("memory", memory)]);
            let difference = worst(&full.0, &soe.0).max(worst(&full.1, &soe.1));
            eprintln!("{mode}: max |e_{name} - e_FullGl| over T = 10 at h = 1e-4: {difference:.3e}");
            assert!(difference <= 1e-7, "{mode}, {name}: {difference:e}");
        }
    }
}

#[test]
fn short_memory_is_a_different_law() {
    let full = errors("fosmc_stc", 1e-3, &[("memory", "1")]);
    let short = errors("fosmc_stc", 1e-3, &[("memory", "3"), ("memory_length", "1000")]);
    let difference = worst(&full.0, &short.0);
    eprintln!("ShortMemory(1000 samples) vs FullGl at h = 1e-3: max |delta e_x| = {difference:.3e}");
    assert!(difference > 1e-7, "a window shorter than the run must change the loop");
}
