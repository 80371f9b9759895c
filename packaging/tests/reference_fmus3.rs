//! The FMI 3.0 Reference FMUs (../shared/tools/reference-fmus/fmi3, the FMI project's own C FMUs)
//! through this project's FMI 3 host and archive reader, as a check of the host itself: their documented
//! behaviour, computed here by hand.

use cosim_master::unit::Fmu3;
use fmi2_host::fmi3::{CoSimulationOptions, Instance3};
use std::path::PathBuf;

fn reference(name: &str) -> Fmu3 {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/tools/reference-fmus/fmi3")
        .join(format!("{name}.fmu"));
    assert!(path.is_file(), "{} is missing: the tests need ../shared/tools/reference-fmus", path.display());
    Fmu3::open(&path).unwrap_or_else(|e| panic!("{e}"))
}

fn instance(fmu: &Fmu3, options: CoSimulationOptions) -> Instance3 {
    Instance3::co_simulation(&fmu.binary, "reference", &fmu.description.guid, None, options).unwrap()
}

/// Dahlquist, x' = -k x with x(0) = 1 and k = 1, by its forward Euler at fixedInternalStepSize = 0.1:
/// x(1) = 0.9^10 after one communication step of 1.
#[test]
fn dahlquist_steps_its_forward_euler() {
    let fmu = reference("Dahlquist");
    let x = fmu.description.value_reference("x").unwrap();
    let s = instance(&fmu, CoSimulationOptions::default());
    s.enter_initialization_mode(0.0, Some(10.0)).unwrap();
    s.exit_initialization_mode().unwrap();
    let step = s.do_step(0.0, 1.0).unwrap();
    assert!(!step.early_return);
    assert!((s.get_float64(&[x]).unwrap()[0] - 0.9f64.powi(10)).abs() < 1e-12);
    s.terminate().unwrap();
}

/// Feedthrough passes its continuous input to its output at the same point.
#[test]
fn feedthrough_passes_its_input_on() {
    let fmu = reference("Feedthrough");
    let (input, output) = (
        fmu.description.value_reference("Float64_continuous_input").unwrap(),
        fmu.description.value_reference("Float64_continuous_output").unwrap(),
    );
    let s = instance(&fmu, CoSimulationOptions::default());
    s.enter_initialization_mode(0.0, None).unwrap();
    s.exit_initialization_mode().unwrap();
    s.set_float64(&[input], &[0.7]).unwrap();
    assert_eq!(s.get_float64(&[output]).unwrap(), [0.7]);
    s.do_step(0.0, 0.1).unwrap();
    s.set_float64(&[input], &[-2.5]).unwrap();
    assert_eq!(s.get_float64(&[output]).unwrap(), [-2.5]);
}

/// Stair counts the seconds with time events: with early return and Event Mode a step of 10 returns at
/// 1, needing event handling there, as fmpy lands on it.
#[test]
fn stair_returns_early_at_its_time_events() {
    let fmu = reference("Stair");
    assert!(fmu.description.fmi_version == 3);
    let s =
        instance(&fmu, CoSimulationOptions { early_return_allowed: true, event_mode_used: true, logging_on: false });
    s.enter_initialization_mode(0.0, Some(10.0)).unwrap();
    s.exit_initialization_mode().unwrap();
    s.update_discrete_states().unwrap();
    s.enter_step_mode().unwrap();
    let mut t = 0.0;
    for second in 1..=3 {
        let step = s.do_step(t, 10.0 - t).unwrap();
        assert!(step.early_return && step.event_handling_needed, "{step:?}");
        assert!((step.last_successful_time - second as f64).abs() < 1e-9, "{step:?}");
        t = step.last_successful_time;
        s.enter_event_mode().unwrap();
        s.update_discrete_states().unwrap();
        s.enter_step_mode().unwrap();
    }
}
