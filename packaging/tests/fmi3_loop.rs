//! The loop of the three FMI 3 archives (`dist/fmi3/GyroscopeLoop.ssp`), by both backends: on the
//! controller's grid the FMI 2 loop's trace bit for bit; at a communication step of 1e-3 with early
//! return allowed, the 1e-4 loop's trace at every sample instant (the controller returns at each), where
//! the same step without early return opens the loop for nine samples of ten and diverges.

mod common;

use common::{LOOP_COLUMNS, column, fmi3_ssp_path, run, run_ssp};
use cosim_master::Backend;

fn bits(trace: &cosim_master::Trace) -> Vec<Vec<u64>> {
    LOOP_COLUMNS.iter().map(|c| column(trace, c).iter().map(|x| x.to_bits()).collect()).collect()
}

#[test]
fn on_the_controllers_grid_the_fmi3_loop_is_the_fmi2_loop_bit_for_bit() {
    for sets in [&["fosmc"][..], &["fosmc_stc", "disturbance"]] {
        let fmi2 = run(Backend::Fmi, sets, |o| o.stop = Some(1.0));
        for backend in [Backend::Fmi, packaging::DIRECT] {
            for early_return in [false, true] {
                let fmi3 = run_ssp(&fmi3_ssp_path(), backend, sets, |o| {
                    o.stop = Some(1.0);
                    o.early_return = early_return;
                });
                assert_eq!(fmi3.len(), 10_001);
                assert!(bits(&fmi3) == bits(&fmi2), "{sets:?} {backend:?}, early return {early_return}");
            }
        }
    }
}

/// Measured over T = 1: the plant's states and errors within 4e-14 of the 1e-4 loop's, u within 1.2e-14
/// and s within 3.7e-12 of their largest magnitude (over T = 10: 8e-14, 7.8e-14 and 2.1e-11). Not bit for
/// bit: the plant steps by t_k - t_(k-1), which differs from 1e-4 by an ulp where the 1e-4 master's
/// steps are 1e-4 exactly.
#[test]
fn early_return_at_a_step_of_1e_3_gives_the_1e_4_loop_at_every_sample_instant() {
    let fine = run(Backend::Fmi, &["fosmc_stc"], |o| o.stop = Some(1.0));
    for backend in [Backend::Fmi, packaging::DIRECT] {
        let coarse = run_ssp(&fmi3_ssp_path(), backend, &["fosmc_stc"], |o| {
            o.stop = Some(1.0);
            o.step = Some(1e-3);
            o.early_return = true;
        });
        assert_eq!(coarse.len(), fine.len(), "a row at every sample instant");
        assert!(coarse.diverged_at.is_none());
        for (name, relative) in [
            ("time", 1e-15),
            ("x", 1e-13),
            ("y", 1e-13),
            ("v_x", 1e-13),
            ("v_y", 1e-13),
            ("e_x", 1e-13),
            ("e_y", 1e-13),
            ("u_x", 1e-13),
            ("u_y", 1e-13),
            ("s_x", 1e-11),
            ("s_y", 1e-11),
        ] {
            let (a, b) = (column(&fine, name), column(&coarse, name));
            let scale = a.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1.0);
            let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(worst <= relative * scale, "{backend:?} {name}: {worst:e} against {scale}");
        }
    }
}

#[test]
fn without_early_return_the_same_step_opens_the_loop_and_diverges() {
    let coarse = run_ssp(&fmi3_ssp_path(), Backend::Fmi, &["fosmc_stc"], |o| {
        o.stop = Some(1.0);
        o.step = Some(1e-3);
    });
    let at = coarse.diverged_at.expect("nine samples in ten with the measurement held: the loop diverges");
    assert!(at < 0.1, "diverged at {at}");
}
