//! A model whose step fails with each status a model may give: the framework returns it, logs it in its
//! category and moves the state machine as the standard says (Warning: the step is done; Discard:
//! StepFailed; Error: Error; Fatal: Fatal, where only fmi2FreeInstance is left). The same model, with a
//! tunable parameter and both interfaces, checks what no FMU here has: a tunable parameter in Model
//! Exchange, the time tolerances at their exact boundaries, a Boolean parameter read by the model,
//! Boolean and String calculated parameters in a restored state, and the Model trait's defaults (no
//! partial derivatives, every Real input interpolated).

use fmi2_framework::model_description::{DefaultExperiment, Kind, ModelDescription, Unit, Variable};
use fmi2_framework::{
    Context, Failure, Model, Phase, StateContext, StateReader, StateWriter, Values, ffi, variable_table,
};
use fmi2_types::*;
use std::ffi::CString;
use std::sync::{Mutex, OnceLock};

variable_table! {
    enum Var {
        Outcome => Variable::input("outcome", "1", 0.0).described("0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal at the next step"),
        Gain => Variable::parameter("gain", "1", 1.0).tunable().described("scales echo; settable at events"),
        Negate => Variable::boolean_parameter("negate", false).described("negates echo"),
        Echo => Variable::output("echo", "1").depends_on(&[0]).described("gain outcome, negated if negate"),
        Flag => Variable { kind: Kind::Boolean, ..Variable::calculated_integer("flag").described("a Boolean left at its default") },
        Label => Variable { kind: Kind::String, ..Variable::calculated_integer("label").described("a String left at its default") },
    }
}

#[derive(Clone)]
struct Failing;

impl Model for Failing {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(|| {
            let mut info = fmi2_framework::model_info!(identifier: "Failing", description: "fails its steps on demand", variable_steps: true,
                units: vec![Unit::si("1", 0, 0, 0, 0)], experiment: DefaultExperiment::fixed_step(1.0, 0.1), equations: "");
            info.capabilities.model_exchange = true;
            info.capabilities.provides_directional_derivative = true;
            info.capabilities.can_interpolate_inputs = true;
            info.capabilities.max_output_derivative_order = 1;
            ModelDescription::new(info, Var::table()).unwrap()
        })
    }
    fn new(_: &Values) -> Self {
        Failing
    }
    fn calculate(&mut self, ctx: &mut Context, _: Phase) -> Result<(), Failure> {
        if ctx.values.real(Var::Gain) < 0.0 {
            return Err(Failure::error("gain must not be negative"));
        }
        let sign = if ctx.values.boolean(Var::Negate) { -1.0 } else { 1.0 };
        ctx.values.set_real(Var::Echo, sign * ctx.values.real(Var::Gain) * ctx.values.real(Var::Outcome));
        Ok(())
    }
    fn do_step(&mut self, ctx: &mut Context, _: f64) -> Result<(), Failure> {
        let status = match ctx.values.real(Var::Outcome) as i32 {
            0 => return Ok(()),
            1 => fmi2Status::Warning,
            2 => fmi2Status::Discard,
            3 => fmi2Status::Error,
            _ => fmi2Status::Fatal,
        };
        Err(Failure { status, message: format!("asked for {}", status.name()) })
    }
    fn write_state(&self, _: &StateContext, _: &mut StateWriter) {}
    fn read_state(&mut self, _: &StateContext, _: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

/// (status of the failing step, status of fmi2GetReal after it, the categories logged).
fn step_failing_with(outcome: f64) -> (fmi2Status, fmi2Status, Vec<(i32, String)>) {
    let log: Mutex<Vec<fmi2_host::LogMessage>> = Mutex::new(Vec::new());
    let callbacks = logging_to(&log);
    let vr = [Var::Outcome as u32];
    let c = instantiate(FMI2_CO_SIMULATION, &callbacks, None);
    let (stepped, read) = unsafe {
        assert_eq!(ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [outcome].as_ptr()), fmi2Status::OK);
        let stepped = ffi::do_step::<Failing>(c, 0.0, 0.1, 1);
        let mut x = 0.0;
        let read = ffi::get_real::<Failing>(c, vr.as_ptr(), 1, &mut x);
        ffi::free_instance::<Failing>(c);
        (stepped, read)
    };
    let logged = log.lock().unwrap().iter().map(|m| (m.status, m.category.clone())).collect();
    (stepped, read, logged)
}

#[test]
fn each_failure_status_is_returned_logged_and_followed() {
    let (status, read, logged) = step_failing_with(0.0);
    assert_eq!((status, read), (fmi2Status::OK, fmi2Status::OK));
    assert!(logged.is_empty(), "{logged:?}");
    for (outcome, expected, category, read_after) in [
        (1.0, fmi2Status::Warning, "logStatusWarning", fmi2Status::OK),
        (2.0, fmi2Status::Discard, "logStatusWarning", fmi2Status::OK),
        (3.0, fmi2Status::Error, "logStatusError", fmi2Status::OK),
        (4.0, fmi2Status::Fatal, "logStatusError", fmi2Status::Error),
    ] {
        let (status, read, logged) = step_failing_with(outcome);
        assert_eq!(status, expected, "outcome {outcome}");
        assert_eq!(logged.first(), Some(&(expected as i32, category.to_string())), "outcome {outcome}: {logged:?}");
        // Inspection stays allowed after Warning, Discard and Error; after Fatal nothing but freeing is.
        assert_eq!(read, read_after, "fmi2GetReal after {}", expected.name());
    }
}

/// fmi2Warning from a step means the step was done: the time advances, and the next step starts there;
/// a Discard leaves the time where it was.
#[test]
fn a_warned_step_is_done_and_a_discarded_one_is_not() {
    for (outcome, expected, time_after) in [(1.0, fmi2Status::Warning, 0.1), (2.0, fmi2Status::Discard, 0.0)] {
        let log: Mutex<Vec<fmi2_host::LogMessage>> = Mutex::new(Vec::new());
        let callbacks = logging_to(&log);
        let vr = [Var::Outcome as u32];
        let c = instantiate(FMI2_CO_SIMULATION, &callbacks, None);
        unsafe {
            assert_eq!(ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [outcome].as_ptr()), fmi2Status::OK);
            assert_eq!(ffi::do_step::<Failing>(c, 0.0, 0.1, 1), expected);
            let mut last = f64::NAN;
            assert_eq!(ffi::get_real_status::<Failing>(c, FMI2_LAST_SUCCESSFUL_TIME, &mut last), fmi2Status::OK);
            assert_eq!(last, time_after, "after {}", expected.name());
            if expected == fmi2Status::Warning {
                assert_eq!(ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [0.0].as_ptr()), fmi2Status::OK);
                assert_eq!(
                    ffi::do_step::<Failing>(c, 0.1, 0.1, 1),
                    fmi2Status::OK,
                    "the next step starts where it ended"
                );
            }
            ffi::free_instance::<Failing>(c);
        }
    }
}

fn logging_to(log: &Mutex<Vec<fmi2_host::LogMessage>>) -> fmi2CallbackFunctions {
    fmi2_host::callbacks(log as *const _ as *const std::ffi::c_void)
}

/// An instance of the test model through initialization, in the given interface, with a stop time or none.
fn instantiate(interface: fmi2Type, callbacks: &fmi2CallbackFunctions, stop: Option<f64>) -> fmi2Component {
    instantiate_with(interface, callbacks, stop, |_| {})
}

/// The same, with `initialize` run in InitializationMode (where fixed parameters are set).
fn instantiate_with(
    interface: fmi2Type,
    callbacks: &fmi2CallbackFunctions,
    stop: Option<f64>,
    initialize: impl FnOnce(fmi2Component),
) -> fmi2Component {
    let name = CString::new("failing").unwrap();
    let guid = CString::new(Failing::description().guid()).unwrap();
    let c = unsafe {
        ffi::instantiate::<Failing>(name.as_ptr(), interface, guid.as_ptr(), std::ptr::null(), callbacks, 0, 0)
    };
    assert!(!c.is_null());
    let (defined, stop) = (i32::from(stop.is_some()), stop.unwrap_or(0.0));
    assert_eq!(ffi::setup_experiment::<Failing>(c, 0, 0.0, 0.0, defined, stop), fmi2Status::OK);
    assert_eq!(ffi::enter_initialization_mode::<Failing>(c), fmi2Status::OK);
    initialize(c);
    assert_eq!(ffi::exit_initialization_mode::<Failing>(c), fmi2Status::OK);
    c
}

/// Section 3.2.3: a tunable parameter changes at events, not while the master integrates.
#[test]
fn a_tunable_parameter_is_refused_in_continuous_time_mode_and_taken_in_event_mode() {
    let log = Mutex::new(Vec::new());
    let callbacks = logging_to(&log);
    let c = instantiate(FMI2_MODEL_EXCHANGE, &callbacks, None);
    let vr = [Var::Gain as u32];
    let set = |x: f64| unsafe { ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [x].as_ptr()) };
    assert_eq!(set(2.0), fmi2Status::OK, "in EventMode after initialization");
    assert_eq!(ffi::enter_continuous_time_mode::<Failing>(c), fmi2Status::OK);
    assert_eq!(set(3.0), fmi2Status::Error);
    let message = log.lock().unwrap().last().map(|m| m.text.clone()).unwrap_or_default();
    assert!(message.contains("'gain'") && message.contains("ContinuousTimeMode"), "{message}");
    unsafe { ffi::free_instance::<Failing>(c) };
    let c = instantiate(FMI2_MODEL_EXCHANGE, &callbacks, None);
    assert_eq!(ffi::enter_continuous_time_mode::<Failing>(c), fmi2Status::OK);
    assert_eq!(ffi::enter_event_mode::<Failing>(c), fmi2Status::OK);
    assert_eq!(unsafe { ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [4.0].as_ptr()) }, fmi2Status::OK);
    let mut x = 0.0;
    assert_eq!(unsafe { ffi::get_real::<Failing>(c, vr.as_ptr(), 1, &mut x) }, fmi2Status::OK);
    assert_eq!(x, 4.0);
    // At an event the model is evaluated: a gain it refuses is refused by fmi2NewDiscreteStates.
    assert_eq!(unsafe { ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [-1.0].as_ptr()) }, fmi2Status::OK);
    let mut info = fmi2EventInfo::default();
    assert_eq!(unsafe { ffi::new_discrete_states::<Failing>(c, &mut info) }, fmi2Status::Error);
    let message = log.lock().unwrap().last().map(|m| m.text.clone()).unwrap_or_default();
    assert!(message.contains("gain must not be negative"), "{message}");
    unsafe { ffi::free_instance::<Failing>(c) };
}

/// A communication point off the last step's end by exactly the tolerance is that end; by more, it is not.
#[test]
fn the_communication_point_may_be_off_by_the_tolerance_and_no_more() {
    let h = 0.1;
    let tolerance = fmi2_framework::time_tolerance(0.0, h);
    assert_eq!(tolerance, 1e-9);
    for (point, expected) in
        [(tolerance, fmi2Status::OK), (-tolerance, fmi2Status::OK), (2.0 * tolerance, fmi2Status::Error)]
    {
        let log = Mutex::new(Vec::new());
        let callbacks = logging_to(&log);
        let c = instantiate(FMI2_CO_SIMULATION, &callbacks, None);
        assert_eq!(ffi::do_step::<Failing>(c, point, h, 1), expected, "point {point:e}");
        unsafe { ffi::free_instance::<Failing>(c) };
    }
}

/// A step may end past the stop time by the tolerance, and not by more.
#[test]
fn a_step_may_end_past_the_stop_time_by_the_tolerance_and_no_more() {
    let stop = 0.1;
    let tolerance = fmi2_framework::time_tolerance(stop, stop);
    assert_eq!(tolerance, 1e-9);
    for (step, expected) in
        [(stop, fmi2Status::OK), (stop + tolerance, fmi2Status::OK), (stop + 3.0 * tolerance, fmi2Status::Error)]
    {
        let log = Mutex::new(Vec::new());
        let callbacks = logging_to(&log);
        let c = instantiate(FMI2_CO_SIMULATION, &callbacks, Some(stop));
        assert_eq!(ffi::do_step::<Failing>(c, 0.0, step, 1), expected, "step {step:e}");
        unsafe { ffi::free_instance::<Failing>(c) };
    }
}

/// The model reads its Boolean parameter; a state with Boolean and String calculated parameters restores;
/// the trait's defaults refuse partial derivatives and take an input slope.
#[test]
fn booleans_calculated_parameters_and_the_model_defaults() {
    let log = Mutex::new(Vec::new());
    let callbacks = logging_to(&log);
    let (outcome, gain, negate, echo) =
        ([Var::Outcome as u32], [Var::Gain as u32], [Var::Negate as u32], [Var::Echo as u32]);
    let c = instantiate_with(FMI2_CO_SIMULATION, &callbacks, None, |c| unsafe {
        assert_eq!(ffi::set_boolean::<Failing>(c, negate.as_ptr(), 1, [1].as_ptr()), fmi2Status::OK);
        assert_eq!(ffi::set_real::<Failing>(c, gain.as_ptr(), 1, [2.0].as_ptr()), fmi2Status::OK);
    });
    unsafe {
        assert_eq!(ffi::set_real::<Failing>(c, outcome.as_ptr(), 1, [0.25].as_ptr()), fmi2Status::OK);
        let mut x = 0.0;
        assert_eq!(ffi::get_real::<Failing>(c, echo.as_ptr(), 1, &mut x), fmi2Status::OK);
        assert_eq!(x, -0.5, "echo = -gain outcome with negate set");

        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(ffi::get_fmu_state::<Failing>(c, &mut state), fmi2Status::OK);
        let mut size = 0;
        assert_eq!(ffi::serialized_fmu_state_size::<Failing>(c, state, &mut size), fmi2Status::OK);
        let mut bytes = vec![0 as fmi2Byte; size];
        assert_eq!(ffi::serialize_fmu_state::<Failing>(c, state, bytes.as_mut_ptr(), size), fmi2Status::OK);
        let mut restored: fmi2FMUstate = std::ptr::null_mut();
        let status = ffi::deserialize_fmu_state::<Failing>(c, bytes.as_ptr(), size, &mut restored);
        let last = log.lock().unwrap().last().map(|m| m.text.clone()).unwrap_or_default();
        assert_eq!(status, fmi2Status::OK, "{last}");
        assert_eq!(ffi::set_fmu_state::<Failing>(c, restored), fmi2Status::OK);
        assert_eq!(ffi::free_fmu_state::<Failing>(c, &mut restored), fmi2Status::OK);
        assert_eq!(ffi::free_fmu_state::<Failing>(c, &mut state), fmi2Status::OK);

        assert_eq!(
            ffi::set_real_input_derivatives::<Failing>(c, outcome.as_ptr(), 1, [1].as_ptr(), [0.5].as_ptr()),
            fmi2Status::OK
        );
        // An error last: it leaves the instance in the Error state.
        let mut dx = 0.0;
        assert_eq!(
            ffi::get_directional_derivative::<Failing>(
                c,
                echo.as_ptr(),
                1,
                outcome.as_ptr(),
                1,
                [1.0].as_ptr(),
                &mut dx
            ),
            fmi2Status::Error
        );
        let last = log.lock().unwrap().last().map(|m| m.text.clone()).unwrap_or_default();
        assert!(last.contains("provides no partial derivatives"), "{last}");
        ffi::free_instance::<Failing>(c);
    }
}

/// A second model type over the same description: what the registry tells apart is the type.
#[derive(Clone)]
struct Twin(Failing);

impl Model for Twin {
    fn description() -> &'static ModelDescription {
        Failing::description()
    }
    fn new(values: &Values) -> Self {
        Twin(Failing::new(values))
    }
    fn calculate(&mut self, ctx: &mut Context, phase: Phase) -> Result<(), Failure> {
        self.0.calculate(ctx, phase)
    }
    fn do_step(&mut self, ctx: &mut Context, h: f64) -> Result<(), Failure> {
        self.0.do_step(ctx, h)
    }
    fn write_state(&self, _: &StateContext, _: &mut StateWriter) {}
    fn read_state(&mut self, _: &StateContext, _: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

/// A call is answered only for a live instance of its own model, also for the instance the previous
/// call found (which the registry answers without its lock): one of another model, one freed and a
/// pointer never handed out get fmi2Error, and nothing is read through them as an instance.
#[test]
fn only_a_live_instance_of_the_calling_model_is_answered() {
    let log = Mutex::new(Vec::new());
    let callbacks = logging_to(&log);
    let vr = [Var::Outcome as u32];
    let set = |c: fmi2Component, on_twin: bool| unsafe {
        if on_twin {
            ffi::set_real::<Twin>(c, vr.as_ptr(), 1, [0.0].as_ptr())
        } else {
            ffi::set_real::<Failing>(c, vr.as_ptr(), 1, [0.0].as_ptr())
        }
    };
    let failing = instantiate(FMI2_CO_SIMULATION, &callbacks, None);
    let name = CString::new("twin").unwrap();
    let guid = CString::new(Twin::description().guid()).unwrap();
    let twin = unsafe {
        ffi::instantiate::<Twin>(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &callbacks, 0, 0)
    };
    assert!(!twin.is_null());
    for _ in 0..2 {
        assert_eq!(set(failing, false), fmi2Status::OK);
        assert_eq!(set(failing, true), fmi2Status::Error, "a Failing instance asked right after as a Twin");
        assert_eq!(set(twin, true), fmi2Status::OK);
        assert_eq!(set(twin, false), fmi2Status::Error, "a Twin instance asked right after as a Failing");
    }
    let never_handed_out = [0u64; 64];
    assert_eq!(set(never_handed_out.as_ptr() as fmi2Component, false), fmi2Status::Error);
    assert_eq!(set(std::ptr::null_mut(), false), fmi2Status::Error);
    assert_eq!(set(twin, true), fmi2Status::OK);
    unsafe { ffi::free_instance::<Twin>(twin) };
    assert_eq!(set(twin, true), fmi2Status::Error, "the instance the last call found, freed since");
    assert_eq!(set(failing, false), fmi2Status::OK, "the other instance lives on");
    unsafe { ffi::free_instance::<Failing>(failing) };
    assert_eq!(set(failing, false), fmi2Status::Error);
}
