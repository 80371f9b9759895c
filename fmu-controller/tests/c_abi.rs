//! The built `FosmcStcController` binary driven through its C ABI: the framework's rules, and what is
//! particular to a sampled-data law with direct feedthrough.

mod common;
use common::subject;

use fmi2_types::fmi2Status::{Error as ERROR, OK};
use fmi2_conformance::Reached;
use fmu_controller::Var;

fmi2_conformance::conformance_tests!(subject, steps = 300);

/// The controller owns its grid: off-grid points hold u, a coarse step takes every sample it passes, a
/// step shorter than the tolerance changes nothing.
#[test]
fn steps_of_any_size_follow_the_law_grid() {
    let s = subject().slave_in(Reached::StepComplete);
    let u = [Var::Ux.into(), Var::Uy.into()];
    let mut at_start = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut at_start), OK);
    assert_eq!(s.do_step(0.0, 1e-4 * (1.0 + 1e-12)), OK, "rounding of the step is tolerated");
    let mut tiny_before = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut tiny_before), OK);
    assert_eq!(s.do_step(1e-4, 9.4e-14), OK, "a master's clamped last step");
    let mut tiny_after = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut tiny_after), OK);
    assert_eq!(tiny_before.map(f64::to_bits), tiny_after.map(f64::to_bits), "a tiny step changes nothing");
    assert_eq!(s.do_step(1e-4 + 9.4e-14, 0.4e-4), OK);
    let mut held = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut held), OK);
    assert_eq!(s.set_real(&[Var::Qx.into()], &[0.9]), OK);
    let mut still = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut still), OK);
    assert_eq!(held.map(f64::to_bits), still.map(f64::to_bits), "between grid instants u holds");
    assert_eq!(s.do_step(1.4e-4 + 9.4e-14, 2e-3), OK, "a coarse step of 20 periods");
    let endless = subject().slave();
    endless.initialize(0.0, None, &[]).unwrap();
    assert_eq!(endless.do_step(0.0, 1e3), fmi2_types::fmi2Status::Discard, "more than 1e6 samples in one call");
    assert!(endless.last_message().contains("more than 1000000"), "{}", endless.last_message());
}

#[test]
fn mode_must_be_an_item_of_the_enumeration() {
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_integer(&[Var::ControlMode.into()], &[3]), ERROR);
    assert!(s.last_message().contains("FOSMC"), "{}", s.last_message());
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_integer(&[Var::ControlMode.into()], &[1]), OK);
    assert_eq!(s.exit_initialization_mode(), OK);
}

/// u at a communication point follows the inputs set there, without a step: direct feedthrough.
#[test]
fn u_follows_the_inputs_at_the_same_communication_point() {
    let s = subject().slave_in(Reached::StepComplete);
    let u = [Var::Ux.into(), Var::Uy.into()];
    let mut before = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut before), OK);
    assert_eq!(s.set_real(&[Var::Qx.into()], &[0.7]), OK);
    let mut after = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut after), OK);
    assert_ne!(before[0], after[0], "u_x must respond to x at once");
    assert_eq!(s.set_real(&[Var::Qx.into()], &[0.5]), OK);
    let mut again = [0.0; 2];
    assert_eq!(s.get_real(&u, &mut again), OK);
    assert_eq!(again.map(f64::to_bits), before.map(f64::to_bits), "reading does not commit a sample");
}

#[test]
fn invalid_law_settings_are_refused_at_initialization() {
    // mu = 2 leaves no fractional order: outside the declared range, refused when set.
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_real(&[Var::Mu.into()], &[2.0]), ERROR);
    assert!(s.last_message().contains("of 'mu'"), "{}", s.last_message());
    // Values each in range but together beyond the law: the implicit solve's inverse overflows.
    let s = subject().slave_in(Reached::InitializationMode);
    assert_eq!(s.set_real(&[Var::SamplePeriod.into(), Var::NominalDxx.into()], &[10.0, -1e3]), OK);
    assert_eq!(s.exit_initialization_mode(), ERROR);
    assert!(s.last_message().contains("nominal"), "{}", s.last_message());
}
