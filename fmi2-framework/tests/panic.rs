//! A model that panics: the framework catches the panic at the C boundary, logs it and returns fmi2Error.

use fmi2_framework::model_description::{DefaultExperiment, ModelDescription, Unit, Variable};
use fmi2_framework::{
    Context, Failure, Model, Phase, StateContext, StateReader, StateWriter, Values, ffi, variable_table,
};
use fmi2_types::*;
use std::ffi::CString;
use std::sync::{Mutex, OnceLock};

variable_table! {
    enum Var {
        Input => Variable::input("u", "1", 0.0).described("an input"),
        Output => Variable::output("y", "1").described("an output").depends_on(&[Input.into()]).initially_from(&[Input.into()]),
    }
}

#[derive(Clone)]
struct Panicking;

impl Model for Panicking {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(|| {
            let info = fmi2_framework::model_info!(identifier: "Panicking", description: "panics when stepped", variable_steps: true,
                units: vec![Unit::si("1", 0, 0, 0, 0)], experiment: DefaultExperiment::fixed_step(1.0, 0.1), equations: "");
            ModelDescription::new(info, Var::table()).unwrap()
        })
    }
    fn new(_: &Values) -> Self {
        Panicking
    }
    fn calculate(&mut self, _: &mut Context, _: Phase) -> Result<(), Failure> {
        Ok(())
    }
    fn do_step(&mut self, _: &mut Context, _: f64) -> Result<(), Failure> {
        let v: Vec<u8> = Vec::new();
        let _ = v[3]; // an index out of bounds: a panic
        Ok(())
    }
    fn write_state(&self, _: &StateContext, _: &mut StateWriter) {}
    fn read_state(&mut self, _: &StateContext, _: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

/// Drives the panicking model through the C entry points; returns the logged texts.
fn panic_through_the_ffi() -> Vec<String> {
    let log: Mutex<Vec<fmi2_host::LogMessage>> = Mutex::new(Vec::new());
    let callbacks = fmi2_host::callbacks(&log as *const _ as *const std::ffi::c_void);
    let name = CString::new("panicking").unwrap();
    let guid = CString::new(Panicking::description().guid()).unwrap();
    unsafe {
        let c = ffi::instantiate::<Panicking>(
            name.as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(ffi::setup_experiment::<Panicking>(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::OK);
        assert_eq!(ffi::enter_initialization_mode::<Panicking>(c), fmi2Status::OK);
        assert_eq!(ffi::exit_initialization_mode::<Panicking>(c), fmi2Status::OK);
        assert_eq!(ffi::do_step::<Panicking>(c, 0.0, 0.1, 1), fmi2Status::Error);
        assert_eq!(ffi::do_step::<Panicking>(c, 0.0, 0.1, 1), fmi2Status::Error, "the instance is in Error now");
        assert_eq!(ffi::reset::<Panicking>(c), fmi2Status::OK);
        ffi::free_instance::<Panicking>(c);
    }

    log.lock().unwrap().iter().map(|m| m.text.clone()).collect()
}

#[test]
fn a_panic_becomes_fmi2error_and_a_message_with_its_place() {
    let texts = panic_through_the_ffi();
    let expected = format!("(at {}:", file!());
    assert!(
        texts.iter().any(|t| t.contains("fmi2DoStep: internal error (panic)")
            && t.contains("index out of bounds")
            && t.contains(&expected)),
        "{texts:?}"
    );
}

/// A caught panic reaches the master's logger only: this test runs itself again in a child process,
/// output uncaptured, and reads the child's stderr. A panic outside an FMU call still prints.
#[test]
fn a_caught_panic_prints_nothing_to_stderr() {
    if std::env::var_os("PANIC_CHILD").is_some() {
        panic_through_the_ffi();
        let outside = std::panic::catch_unwind(|| panic!("a panic outside any FMU call"));
        assert!(outside.is_err());
        return;
    }
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "a_caught_panic_prints_nothing_to_stderr", "--nocapture", "--test-threads=1"])
        .env("PANIC_CHILD", "1")
        .output()
        .unwrap();
    assert!(child.status.success(), "{child:?}");
    let stderr = String::from_utf8_lossy(&child.stderr);
    assert!(!stderr.contains("index out of bounds"), "the caught panic printed: {stderr}");
    assert!(stderr.contains("a panic outside any FMU call"), "the host's own panics still print: {stderr}");
}
