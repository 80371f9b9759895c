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
    for k in 0..trace.len() {
        for c in &columns {
            hash.update(c[k].to_le_bytes());
        }
    }
    hash.finalize()[..16].iter().map(|b| format!("{b:02x}")).collect()
}

/// Digests of the loop's traces (T = 1, h = 1e-4 unless said). Until commit 3ab1c53 they were those of the
/// pure-Rust `closed-loop` command of commit 70963e6, the loop before the SSP. They changed once, when the
/// controller came to take its samples at its own grid t_0 + k h (issue 8): before, the u a master read
/// was evaluated at the framework's time (the previous point plus the step, a floating-point sum) while the
/// committed sample used t_0 + k h, so the two could differ by an ulp of t. Against commit 3ab1c53 that
/// moved e by at most 7.3e-14 and u by 6.7e-10 (2e-13 relative) over T = 10 (FOSMC; FOSMC+STC with the
/// disturbance: 4.3e-14 and 6.6e-10). They changed again when the models' transcendental functions came
/// from the `libm` crate instead of the C library, so that linux64 and win64 give the same bits (issue 9):
/// against glibc that moved e by at most 6.4e-14 and u by 6.0e-11 over T = 10 (FOSMC; FOSMC+STC with the
/// disturbance: 4.1e-14 and 3.6e-11; with the alternative gains 3.8e-15 and 4.1e-11).
/// (name, parameter sets, step, stop, Jacobi, digest)
type Pinned = (&'static str, &'static [&'static str], Option<f64>, Option<f64>, bool, &'static str);
const BEFORE: [Pinned; 8] = [
    ("fosmc", &["fosmc"], None, Some(1.0), false, "19386ccf5a226ba608f94d9acbc4690c"),
    ("stc", &["fosmc_stc"], None, Some(1.0), false, "ad539a7d00fbb13ed310e0176489cba1"),
    ("stc, disturbance", &["fosmc_stc", "disturbance"], None, Some(1.0), false, "3e848e20ec83fd56018a0de6ea3d764f"),
    ("fosmc, k and d +10 %", &["fosmc", "plant_plus10"], None, Some(1.0), false, "96bd988529f21ce481fe71b3599f250c"),
    ("stc, k and d -10 %", &["fosmc_stc", "plant_minus10"], None, Some(1.0), false, "ef2a660fb1acd02b613c604b308fd250"),
    (
        "stc, alternative gains",
        &["fosmc_stc", "alternative_gains"],
        None,
        Some(1.0),
        false,
        "52775f1327c723261ffdbdc57f884279",
    ),
    ("stc, Jacobi", &["fosmc_stc"], None, Some(1.0), true, "992a9bb22c77a8154d01807b50f2b27e"),
    ("fosmc, h = 1e-3, T = 10", &["fosmc"], Some(1e-3), Some(10.0), false, "8fac30c08ff893e6439719a62307a481"),
];

#[test]
fn both_backends_reproduce_the_loops_before_the_ssp_bit_for_bit() {
    for (label, sets, step, stop, jacobi, expected) in BEFORE {
        for backend in [Backend::Fmi, packaging::DIRECT] {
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
        assert!(
            (e_x[k] - 0.5 * t[k].sin()).abs() <= 1e-15 && (e_y[k] - 0.5 * t[k].cos()).abs() <= 1e-15,
            "t = {}",
            t[k]
        );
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
    assert_eq!(trace.len(), 201);
}

#[test]
fn an_unknown_parameter_set_or_variable_is_a_clear_error() {
    use cosim_master::{Options, Simulation};
    let err = Simulation::new(&mut common::open(), &Options::new(packaging::DIRECT).with_sets(&["nonexistent"]))
        .err()
        .unwrap();
    assert!(err.contains("nonexistent") && err.contains("alternative_gains"), "{err}");
    let mut options = Options::new(packaging::DIRECT);
    options.overrides.push(("controller.no_such".into(), "1".into()));
    let err = Simulation::new(&mut common::open(), &options).err().unwrap();
    assert!(err.contains("no_such"), "{err}");
    let mut options = Options::new(Backend::Fmi);
    options.overrides.push(("controller.mode".into(), "3".into()));
    let err = Simulation::new(&mut common::open(), &options).err().unwrap();
    assert!(err.contains("FOSMC"), "{err}");
}
