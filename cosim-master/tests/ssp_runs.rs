//! The loop run from its SSP, by both backends: the same numbers bit for bit, and the same numbers as
//! the hand-written loops this master replaced.

mod common;

use common::{LOOP_COLUMNS, column, run};
use cosim_master::{Backend, Coupling};
use sha2::{Digest, Sha256};

/// SHA-256 (first 16 bytes) of the little-endian bits of the 13 loop columns, row by row.
fn digest(trace: &cosim_master::Trace) -> String {
    let columns: Vec<Vec<f64>> = LOOP_COLUMNS.iter().map(|c| column(trace, c)).collect();
    let mut hash = Sha256::new();
    for k in 0..trace.rows.len() {
        for c in &columns {
            hash.update(c[k].to_le_bytes());
        }
    }
    hash.finalize()[..16].iter().map(|b| format!("{b:02x}")).collect()
}

/// Digests of the traces of the pure-Rust `closed-loop` command of commit 70963e6, the loop as it was
/// written before the SSP (T = 1, h = 1e-4 unless said; E injected by the driver as 0.5 [sin t, cos t]).
const BEFORE: [(&str, &[&str], Option<f64>, Option<f64>, bool, &str); 8] = [
    ("fosmc", &["fosmc"], None, Some(1.0), false, "d851a3ca650c4e67d47f7860b767759e"),
    ("stc", &["fosmc_stc"], None, Some(1.0), false, "d23ec94356209183048259c8d886e96e"),
    ("stc, disturbance", &["fosmc_stc", "disturbance"], None, Some(1.0), false, "bca7a0f11acd3e539084d92a32155619"),
    ("fosmc, k and d +10 %", &["fosmc", "plant_plus10"], None, Some(1.0), false, "5a1c92ec196e6b1a9e34e70d05ece14b"),
    ("stc, k and d -10 %", &["fosmc_stc", "plant_minus10"], None, Some(1.0), false, "bc6d0ebdc548612937212903c4d974ca"),
    ("stc, alternative gains", &["fosmc_stc", "alternative_gains"], None, Some(1.0), false, "9af5f8256457c707a7959f3901477049"),
    ("stc, Jacobi", &["fosmc_stc"], None, Some(1.0), true, "2701704bad9f3b18f32075e6e125fcf4"),
    ("fosmc, h = 1e-3, T = 10", &["fosmc"], Some(1e-3), Some(10.0), false, "48b4a2725ca6eef682097dd16185b3a9"),
];

#[test]
fn both_backends_reproduce_the_loops_before_the_ssp_bit_for_bit() {
    for (label, sets, step, stop, jacobi, expected) in BEFORE {
        for backend in [Backend::Fmi, Backend::Direct] {
            let trace = run(backend, sets, |o| {
                o.step = step;
                o.stop = stop;
                if jacobi {
                    o.coupling = Coupling::Jacobi;
                }
            });
            assert_eq!(trace.diverged_at, None, "{label}");
            assert_eq!(digest(&trace), expected, "{label}, {backend:?}");
        }
    }
}

#[test]
fn the_disturbance_reaches_the_plant_from_the_excitation_fmu() {
    let trace = run(Backend::Fmi, &["fosmc_stc", "disturbance"], |o| o.stop = Some(0.5));
    let (t, e_x, e_y) = (column(&trace, "time"), column(&trace, "E_x"), column(&trace, "E_y"));
    for k in 0..t.len() {
        assert!((e_x[k] - 0.5 * t[k].sin()).abs() <= 1e-15 && (e_y[k] - 0.5 * t[k].cos()).abs() <= 1e-15, "t = {}", t[k]);
    }
    let undisturbed = run(Backend::Fmi, &["fosmc_stc"], |o| o.stop = Some(0.5));
    assert!(column(&undisturbed, "E_x").iter().all(|&e| e == 0.0));
    assert_ne!(column(&trace, "x"), column(&undisturbed, "x"), "E moves the plant");
}

#[test]
fn the_step_parameter_follows_the_step() {
    // The controller refuses a step other than its sample period: a run at another step works only if
    // the master set sample_period to it, as the SSP's annotation asks.
    let trace = run(Backend::Fmi, &["fosmc"], |o| {
        o.step = Some(5e-4);
        o.stop = Some(0.1);
    });
    assert_eq!(trace.rows.len(), 201);
}

#[test]
fn an_unknown_parameter_set_or_variable_is_a_clear_error() {
    use cosim_master::{Options, Simulation};
    let err = Simulation::new(&mut common::open(), &Options::new(Backend::Direct).with_sets(&["nonexistent"])).err().unwrap();
    assert!(err.contains("nonexistent") && err.contains("alternative_gains"), "{err}");
    let mut options = Options::new(Backend::Direct);
    options.overrides.push(("controller.no_such".into(), "1".into()));
    let err = Simulation::new(&mut common::open(), &options).err().unwrap();
    assert!(err.contains("no_such"), "{err}");
    let mut options = Options::new(Backend::Fmi);
    options.overrides.push(("controller.mode".into(), "3".into()));
    let err = Simulation::new(&mut common::open(), &options).err().unwrap();
    assert!(err.contains("FOSMC"), "{err}");
}
