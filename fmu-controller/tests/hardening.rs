//! Settings the controller accepts never hang it, abort the host or take unbounded work: through the C
//! ABI of the built binary.

use fmi2_conformance::built_library;
use fmi2_conformance::hardening::{HANG, returns_within};
use fmi2_host::{Binary, Slave};
use fmi2_types::fmi2Status;
use fmu_controller::{MAX_DESIGN_HORIZON, MAX_FULL_SAMPLES, MAX_SHORT_LENGTH, Var, description};

fn slave() -> Slave {
    let binary = Binary::load(&built_library("fmu-controller")).unwrap();
    Slave::instantiate(&binary, "hardening", description().guid(), None, false).unwrap()
}

fn events(s: &Slave) -> Vec<String> {
    s.messages().into_iter().filter(|m| m.category == "logEvents").map(|m| m.text).collect()
}

/// Initializes with the given reals and integers, logging events: the outcome and the slave.
fn initialize(stop: Option<f64>, reals: Vec<(Var, f64)>, integers: Vec<(Var, i32)>) -> (Result<(), String>, Slave) {
    returns_within(HANG, "initialization", move || {
        let s = slave();
        let on = std::ffi::CString::new("logEvents").unwrap();
        unsafe { (s.f().set_debug_logging)(s.component, 1, 1, &on.as_ptr()) };
        assert_eq!(s.setup_experiment(0.0, stop), fmi2Status::OK);
        assert_eq!(s.enter_initialization_mode(), fmi2Status::OK);
        for (v, k) in &integers {
            assert_eq!(s.set_integer(&[(*v).into()], &[*k]), fmi2Status::OK, "{}", s.last_message());
        }
        for (v, x) in &reals {
            assert_eq!(s.set_real(&[(*v).into()], &[*x]), fmi2Status::OK, "{}", s.last_message());
        }
        let outcome = match s.exit_initialization_mode() {
            fmi2Status::OK => Ok(()),
            _ => Err(s.last_message()),
        };
        (outcome, s)
    })
}

/// nominal_Omega_z = 1e50 hung fmi2ExitInitializationMode in the matrix exponential. It is now outside
/// the declared range; within the ranges, a step map too large to compute is refused, not hung.
#[test]
fn a_huge_nominal_angular_rate_is_refused_not_hung() {
    let s = slave();
    assert_eq!(s.set_real(&[Var::NominalOmegaZ.into()], &[1e50]), fmi2Status::Error);
    assert!(s.last_message().contains("of 'nominal_Omega_z'"), "{}", s.last_message());
    let (outcome, _) = initialize(Some(100.0), vec![(Var::NominalOmegaZ, 1e6), (Var::SamplePeriod, 10.0)], vec![]);
    let message = outcome.unwrap_err();
    assert!(
        message.contains("nominal_Omega_z") && message.contains("||A h||_1 = 20000010.12 exceeds 1000000"),
        "{message}"
    );
}

#[test]
fn memory_sizes_beyond_the_declared_maxima_are_refused_when_set() {
    // memory_length = 1e9 was the declared maximum and aborted the host allocating 8 GB.
    for (variable, limit) in [(Var::MemoryLength, MAX_SHORT_LENGTH), (Var::MemoryHorizon, MAX_DESIGN_HORIZON)] {
        let s = slave();
        assert_eq!(s.set_integer(&[variable.into()], &[limit as i32 + 1]), fmi2Status::Error);
        assert!(s.last_message().contains(&format!("[1, {limit}]")), "{}", s.last_message());
        let declared = description().variable(variable.into()).unwrap().max.unwrap();
        assert_eq!(declared, limit as f64, "the declared maximum is the limit");
    }
}

#[test]
fn the_longest_short_memory_initializes_and_steps() {
    let (outcome, s) =
        initialize(Some(1e-3), vec![], vec![(Var::MemoryMode, 3), (Var::MemoryLength, MAX_SHORT_LENGTH as i32)]);
    outcome.unwrap();
    assert_eq!(s.do_step(0.0, 1e-4), fmi2Status::OK, "{}", s.last_message());
}

#[test]
fn full_memory_longer_than_its_limit_is_refused_at_initialization() {
    // A stop time of 1e5 at h = 1e-4 asked FullGl for 1e9 samples and aborted the host.
    let (outcome, _) = initialize(Some(1e5), vec![], vec![(Var::MemoryMode, 1)]);
    let message = outcome.unwrap_err();
    assert!(message.contains(&format!("at most {MAX_FULL_SAMPLES}")) && message.contains("SoeGl"), "{message}");
    let longest = (MAX_FULL_SAMPLES - 2) as f64 * 1e-4;
    let (outcome, _) = initialize(Some(longest), vec![], vec![(Var::MemoryMode, 1)]);
    assert!(outcome.is_ok(), "{outcome:?}");
}

/// Long experiments design the exponential-sum memory for the longest horizon and say from when its
/// bound no longer holds (a stop time of 1e6 took more than 30 s, 1e4 took 4.7 s).
#[test]
fn long_experiments_cap_the_design_horizon_and_say_so() {
    for (stop, h) in [(1e6, 1e-4), (1.0, 1.5e-9)] {
        let (outcome, s) = initialize(Some(stop), vec![(Var::SamplePeriod, h)], vec![]);
        outcome.unwrap();
        let log = events(&s).join("\n");
        assert!(log.contains(&format!("over {MAX_DESIGN_HORIZON} samples")), "{log}");
        let covered = fmi2_types::number(MAX_DESIGN_HORIZON as f64 * h);
        assert!(log.contains(&format!("holds to t = {covered} only")), "{log}");
    }
}

#[test]
fn without_a_stop_time_the_horizon_is_logged_and_its_crossing_too() {
    let (outcome, s) = initialize(None, vec![], vec![(Var::MemoryHorizon, 40)]);
    outcome.unwrap();
    assert!(
        events(&s).iter().any(|e| e.contains("no stop time") && e.contains("memory_horizon = 40")),
        "{:?}",
        events(&s)
    );
    for k in 0..41 {
        assert_eq!(s.do_step(k as f64 * 1e-4, 1e-4), fmi2Status::OK);
    }
    let crossed: Vec<String> =
        events(&s).into_iter().filter(|e| e.contains("past the memory design's horizon")).collect();
    assert_eq!(crossed.len(), 1, "logged once: {crossed:?}");
    assert!(crossed[0].starts_with("t = 0.004:"), "the 41st sample, at t = 40 h: {crossed:?}");
}

/// The same settings are designed once per library, whatever the number of instances.
#[test]
fn the_memory_design_is_made_once_per_setting() {
    let unique = vec![(Var::MemoryTolerance, 3.25e-9)];
    let (first, a) = initialize(Some(1.0), unique.clone(), vec![]);
    let (second, b) = initialize(Some(1.0), unique, vec![]);
    first.unwrap();
    second.unwrap();
    assert!(events(&a).iter().any(|e| e.contains("(designed now)")), "{:?}", events(&a));
    assert!(events(&b).iter().any(|e| e.contains("(reused")), "{:?}", events(&b));
}
