//! The closed loop with the exponential-sum memory against the full memory (the definition).

use closed_loop::{Scenario, run};

#[test]
fn soe_memory_changes_the_closed_loop_by_less_than_1e_7() {
    for mode in [1, 2] {
        let mut full = Scenario::paper(mode, 1e-4, 10.0);
        full.memory = Some(1);
        let mut soe = full.clone();
        soe.memory = Some(2);
        let (a, b) = (run(&full).unwrap(), run(&soe).unwrap());
        assert_eq!(a.rows.len(), b.rows.len());
        let mut worst: f64 = 0.0;
        for (ra, rb) in a.rows.iter().zip(&b.rows) {
            for column in [9, 10] {
                worst = worst.max((ra[column] - rb[column]).abs());
            }
        }
        eprintln!("mode {mode}: max |e_SoeGl - e_FullGl| over T = 10 at h = 1e-4: {worst:.3e}");
        assert!(worst <= 1e-7, "mode {mode}: {worst:e}");
    }
}

#[test]
fn short_memory_is_a_different_law() {
    let mut full = Scenario::paper(2, 1e-3, 10.0);
    full.memory = Some(1);
    let mut short = full.clone();
    short.memory = Some(3);
    short.memory_length = Some(1000);
    let (a, b) = (run(&full).unwrap(), run(&short).unwrap());
    let worst = a.rows.iter().zip(&b.rows).map(|(x, y)| (x[9] - y[9]).abs()).fold(0.0, f64::max);
    eprintln!("ShortMemory(1000 samples) vs FullGl at h = 1e-3: max |delta e_x| = {worst:.3e}");
    assert!(worst > 1e-7, "a window shorter than the run must change the loop");
}
