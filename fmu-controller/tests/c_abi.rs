//! The built `FosmcStcController` binary driven through its C ABI: the framework's rules, and what is
//! particular to a sampled-data law with direct feedthrough.

mod common;
use common::subject;

use fmi2_types::fmi2Status::{Error as ERROR, OK};
use fmi2_conformance::Reached;
use fmu_controller::Var;

fmi2_conformance::conformance_tests!(subject, steps = 300);

#[test]
fn a_step_other_than_the_sample_period_is_refused() {
    let s = subject().slave_in(Reached::StepComplete);
    assert_eq!(s.do_step(0.0, 2e-4), ERROR);
    assert!(s.last_message().contains("sample_period"), "{}", s.last_message());
    let s = subject().slave_in(Reached::StepComplete);
    assert_eq!(s.do_step(0.0, 1e-4 * (1.0 + 1e-12)), OK, "rounding of the step is tolerated");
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
