//! Checks of the FMI 2.0 rules every FMU of the project must meet, run through the C ABI against a built
//! binary. Each FMU's integration tests call these with its own variables.

pub mod fmi3;
pub mod hardening;
pub mod model_exchange;
pub mod random_calls;
pub mod reference;

use fmi2_host::{Binary, Slave, callbacks};
use fmi2_types::*;
use std::ffi::CString;
use std::sync::Arc;

/// What the checks need to know of an FMU.
pub struct Subject {
    pub binary: Arc<Binary>,
    pub guid: String,
    /// The FMU's model description, for the layout of its FMU state and its declared ranges.
    pub description: &'static model_description::ModelDescription,
    /// A Real input and a value it may take.
    pub input: (u32, f64),
    /// A Real output.
    pub output: u32,
    /// A fixed Real parameter and a valid value.
    pub fixed_parameter: (u32, f64),
    /// A calculated parameter, if the FMU has one.
    pub calculated: Option<u32>,
    /// An Integer (or Enumeration) variable, if the FMU has one.
    pub integer: Option<u32>,
    /// A Boolean variable, if the FMU has one.
    pub boolean: Option<u32>,
    /// A value reference that does not exist.
    pub unknown: u32,
    /// A communication step the FMU accepts.
    pub step: f64,
    /// The parameter that the communication step must follow, if any (the controller's sample period).
    pub step_parameter: Option<u32>,
}

const OK: fmi2Status = fmi2Status::OK;
const ERROR: fmi2Status = fmi2Status::Error;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reached {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Error,
}

pub const ALL_STATES: [Reached; 5] =
    [Reached::Instantiated, Reached::InitializationMode, Reached::StepComplete, Reached::Terminated, Reached::Error];

impl Subject {
    pub fn slave(&self) -> Slave {
        Slave::instantiate(&self.binary, "conformance", &self.guid, None, true)
            .expect("instantiation with the right GUID")
    }

    /// A fresh instance brought into the given state by allowed calls only (Error by a call out of order).
    pub fn slave_in(&self, state: Reached) -> Slave {
        let s = self.slave();
        let until = match state {
            Reached::Instantiated => Until::Instantiated,
            Reached::InitializationMode => Until::InitializationMode,
            _ => Until::Initialized,
        };
        initialize_until(&s, Some(10.0), until);
        match state {
            Reached::Terminated => assert_eq!(s.terminate(), OK),
            Reached::Error => assert_eq!(s.enter_initialization_mode(), ERROR),
            _ => {}
        }
        s
    }
}

/// How far along instantiation and initialization a fresh instance is brought.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Until {
    Instantiated,
    InitializationMode,
    Initialized,
}

/// fmi2SetupExperiment, fmi2EnterInitializationMode and fmi2ExitInitializationMode, as far as `until`
/// says, each asserted to succeed.
pub(crate) fn initialize_until(s: &Slave, stop: Option<f64>, until: Until) {
    if until == Until::Instantiated {
        return;
    }
    assert_eq!(s.setup_experiment(0.0, stop), OK);
    assert_eq!(s.enter_initialization_mode(), OK);
    if until == Until::InitializationMode {
        return;
    }
    assert_eq!(s.exit_initialization_mode(), OK, "{}", s.last_message());
}

/// The states in which the standard allows each probed call (FMI 2.0.4, section 4.2.4).
fn allowed(call: &str) -> &'static [Reached] {
    use Reached::*;
    match call {
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => &[Instantiated],
        "fmi2ExitInitializationMode" => &[InitializationMode],
        "fmi2Terminate" => &[StepComplete],
        "fmi2DoStep" => &[StepComplete],
        "fmi2GetReal" | "fmi2GetInteger" | "fmi2GetBoolean" | "fmi2GetString" | "fmi2GetDirectionalDerivative" => {
            &[InitializationMode, StepComplete, Terminated, Error]
        }
        "fmi2SetReal(input)"
        | "fmi2SetInteger"
        | "fmi2SetBoolean"
        | "fmi2SetString"
        | "fmi2SetRealInputDerivatives" => &[Instantiated, InitializationMode, StepComplete],
        "fmi2SetFMUstate" | "fmi2FreeFMUstate" | "fmi2SerializeFMUstate" | "fmi2DeSerializeFMUstate" => {
            &[Instantiated, InitializationMode, StepComplete, Terminated, Error]
        }
        "fmi2GetStatus" | "fmi2GetBooleanStatus" => &[StepComplete, Terminated],
        "fmi2GetRealOutputDerivatives" => &[StepComplete, Terminated, Error],
        "fmi2CancelStep" => &[],
        "fmi2GetFMUstate" | "fmi2Reset" | "fmi2SetDebugLogging" => {
            &[Instantiated, InitializationMode, StepComplete, Terminated, Error]
        }
        "fmi2GetRealStatus" => &[StepComplete, Terminated],
        other => panic!("no table entry for {other}"),
    }
}

fn probe(subject: &Subject, s: &Slave, call: &str) -> fmi2Status {
    let f = s.f();
    let c = s.component;
    unsafe {
        match call {
            "fmi2SetupExperiment" => s.setup_experiment(0.0, None),
            "fmi2EnterInitializationMode" => s.enter_initialization_mode(),
            "fmi2ExitInitializationMode" => s.exit_initialization_mode(),
            "fmi2Terminate" => s.terminate(),
            "fmi2DoStep" => s.do_step(0.0, subject.step),
            "fmi2GetReal" => s.get_real(&[subject.output], &mut [0.0]),
            "fmi2SetReal(input)" => s.set_real(&[subject.input.0], &[subject.input.1]),
            "fmi2Reset" => s.reset(),
            "fmi2SetDebugLogging" => (f.set_debug_logging)(c, FMI2_TRUE, 0, std::ptr::null()),
            "fmi2GetFMUstate" => {
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                let status = s.get_fmu_state(&mut state);
                if !state.is_null() {
                    assert_eq!(s.free_fmu_state(&mut state), OK);
                }
                status
            }
            "fmi2GetRealStatus" => {
                let mut t = 0.0;
                (f.get_real_status)(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t)
            }
            // A zero count probes the state check alone, for every variable type.
            "fmi2GetInteger" => (f.get_integer)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            "fmi2GetBoolean" => (f.get_boolean)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            "fmi2GetString" => (f.get_string)(c, std::ptr::null(), 0, std::ptr::null_mut()),
            "fmi2SetInteger" => (f.set_integer)(c, std::ptr::null(), 0, std::ptr::null()),
            "fmi2SetBoolean" => (f.set_boolean)(c, std::ptr::null(), 0, std::ptr::null()),
            "fmi2SetString" => (f.set_string)(c, std::ptr::null(), 0, std::ptr::null()),
            "fmi2SetFMUstate" | "fmi2FreeFMUstate" | "fmi2SerializeFMUstate" | "fmi2DeSerializeFMUstate" => {
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                assert_eq!(s.get_fmu_state(&mut state), OK, "fmi2GetFMUstate works in every reachable state");
                let status = match call {
                    "fmi2SetFMUstate" => s.set_fmu_state(state),
                    "fmi2SerializeFMUstate" => s.serialize(state).err().unwrap_or(OK),
                    "fmi2DeSerializeFMUstate" => {
                        let bytes = s.serialize(state).expect("serializable");
                        let mut other: fmi2FMUstate = std::ptr::null_mut();
                        let status = s.deserialize(&bytes, &mut other);
                        if !other.is_null() {
                            s.free_fmu_state(&mut other);
                        }
                        status
                    }
                    _ => OK,
                };
                let freed = s.free_fmu_state(&mut state);
                if status == OK { freed } else { status }
            }
            "fmi2GetStatus" => {
                let mut value = fmi2Status::Error;
                (f.get_status)(c, FMI2_DO_STEP_STATUS, &mut value)
            }
            "fmi2GetBooleanStatus" => {
                let mut value = 0;
                (f.get_boolean_status)(c, FMI2_TERMINATED, &mut value)
            }
            "fmi2GetDirectionalDerivative" => (f.get_directional_derivative)(
                c,
                std::ptr::null(),
                0,
                std::ptr::null(),
                0,
                std::ptr::null(),
                std::ptr::null_mut(),
            ),
            "fmi2SetRealInputDerivatives" => {
                (f.set_real_input_derivatives)(c, std::ptr::null(), 0, std::ptr::null(), std::ptr::null())
            }
            "fmi2GetRealOutputDerivatives" => {
                (f.get_real_output_derivatives)(c, std::ptr::null(), 0, std::ptr::null(), std::ptr::null_mut())
            }
            "fmi2CancelStep" => (f.cancel_step)(c),
            other => panic!("no probe for {other}"),
        }
    }
}

/// Every probed call in every reachable state: allowed ones succeed, the others return fmi2Error with a
/// message naming the function and the state, and leave the instance in Error.
pub fn state_machine(subject: &Subject) {
    let calls = [
        "fmi2SetupExperiment",
        "fmi2EnterInitializationMode",
        "fmi2ExitInitializationMode",
        "fmi2Terminate",
        "fmi2DoStep",
        "fmi2GetReal",
        "fmi2SetReal(input)",
        "fmi2Reset",
        "fmi2SetDebugLogging",
        "fmi2GetFMUstate",
        "fmi2GetRealStatus",
        "fmi2GetInteger",
        "fmi2GetBoolean",
        "fmi2GetString",
        "fmi2SetInteger",
        "fmi2SetBoolean",
        "fmi2SetString",
        "fmi2SetFMUstate",
        "fmi2FreeFMUstate",
        "fmi2SerializeFMUstate",
        "fmi2DeSerializeFMUstate",
        "fmi2GetStatus",
        "fmi2GetBooleanStatus",
        "fmi2GetDirectionalDerivative",
        "fmi2SetRealInputDerivatives",
        "fmi2GetRealOutputDerivatives",
        "fmi2CancelStep",
    ];
    // Capabilities the FMU does not declare: fmi2Error in the states that allow the call, with the
    // capability named.
    let caps = &subject.description.info.capabilities;
    let unsupported: Vec<(&str, &str)> = [
        ("fmi2GetDirectionalDerivative", "providesDirectionalDerivative", caps.provides_directional_derivative),
        ("fmi2SetRealInputDerivatives", "canInterpolateInputs", caps.can_interpolate_inputs),
        ("fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder", caps.max_output_derivative_order > 0),
    ]
    .into_iter()
    .filter(|&(_, _, declared)| !declared)
    .map(|(call, flag, _)| (call, flag))
    .collect();
    for state in ALL_STATES {
        for call in calls {
            let s = subject.slave_in(state);
            s.clear_messages();
            let status = probe(subject, &s, call);
            let function = call.split('(').next().unwrap();
            let capability = unsupported.iter().find(|(name, _)| *name == call).map(|(_, flag)| *flag);
            if let (true, Some(flag)) = (allowed(call).contains(&state), capability) {
                assert_eq!(status, ERROR, "{call} is not supported");
                assert!(s.last_message().contains(flag), "{call} in {state:?}: '{}'", s.last_message());
            } else if allowed(call).contains(&state) {
                assert_eq!(status, OK, "{call} in {state:?} must be allowed: {}", s.last_message());
            } else {
                assert_eq!(status, ERROR, "{call} in {state:?} must be refused");
                let message = s.last_message();
                assert!(message.contains(function) && message.contains("not allowed"), "message '{message}'");
                // After fmi2Error the instance is in Error: stepping is refused, reading and resetting work.
                assert_eq!(s.do_step(0.0, subject.step), ERROR);
                assert_eq!(s.get_real(&[subject.output], &mut [0.0]), OK, "inspection after an error");
                assert_eq!(s.reset(), OK, "fmi2Reset after an error");
                assert_eq!(s.setup_experiment(0.0, None), OK, "the reset instance is Instantiated again");
            }
        }
    }
}

/// fmi2Instantiate refuses wrong arguments with NULL and a logged reason.
pub fn instantiation(subject: &Subject) {
    let b = &subject.binary;
    let wrong = Slave::instantiate(b, "x", "{00000000-0000-0000-0000-000000000000}", None, false);
    assert!(wrong.err().unwrap().contains("does not match"), "a wrong GUID must be refused with a reason");
    // A message with printf directives reaches the logger verbatim: it is passed as the "%s" argument.
    let hostile = Slave::instantiate(b, "x", "%s%n%s%n", None, false).err().unwrap();
    assert!(hostile.contains("'%s%n%s%n'"), "{hostile}");
    assert!(Slave::instantiate(b, "", &subject.guid, None, false).err().unwrap().contains("instance name"));
    for uri in ["file:///tmp/some%20dir/resources", "file:/tmp/resources", "file://localhost/tmp/x"] {
        assert!(Slave::instantiate(b, "x", &subject.guid, Some(uri), false).is_ok(), "{uri} must be accepted");
    }
    assert!(Slave::instantiate(b, "x", &subject.guid, Some("http://example/x"), false).is_err());
    assert!(Slave::instantiate(b, "x", &subject.guid, Some("file:///bad%zz"), false).is_err());

    let name = CString::new("x").unwrap();
    let guid = CString::new(subject.guid.as_str()).unwrap();
    let log = std::sync::Mutex::new(Vec::<fmi2_host::LogMessage>::new());
    let cb = callbacks(&log as *const _ as *const std::ffi::c_void);
    unsafe {
        let f = &b.functions;
        assert_eq!(
            b.model_exchange.is_some(),
            subject.description.info.capabilities.model_exchange,
            "the 10 Model Exchange functions are exported exactly when the interface is declared"
        );
        let model_exchange =
            (f.instantiate)(name.as_ptr(), FMI2_MODEL_EXCHANGE, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
        assert_eq!(
            !model_exchange.is_null(),
            subject.description.info.capabilities.model_exchange,
            "Model Exchange exactly when declared"
        );
        if !model_exchange.is_null() {
            (f.free_instance)(model_exchange);
        }
        assert!((f.instantiate)(name.as_ptr(), 7, guid.as_ptr(), std::ptr::null(), &cb, 0, 0).is_null());
        assert!(
            (f.instantiate)(std::ptr::null(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &cb, 0, 0).is_null()
        );
        assert!(
            (f.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, std::ptr::null(), std::ptr::null(), &cb, 0, 0).is_null()
        );
        assert!(
            (f.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 0)
                .is_null()
        );
        let mut no_logger = cb;
        no_logger.logger = None;
        assert!(
            (f.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &no_logger, 0, 0)
                .is_null()
        );
        let texts: Vec<String> = log.lock().unwrap().iter().map(|m| m.text.clone()).collect();
        assert!(texts.iter().any(|t| t.contains("fmi2CoSimulation = 1")), "{texts:?}");
        assert!(texts.iter().any(|t| t.contains("GUID is NULL")), "{texts:?}");
        assert_eq!(std::ffi::CStr::from_ptr((f.get_version)()).to_str().unwrap(), "2.0");
        assert_eq!(std::ffi::CStr::from_ptr((f.get_types_platform)()).to_str().unwrap(), "default");
    }
}

/// Bad pointers and values get fmi2Error and a message naming the problem; nothing is taken.
pub fn bad_arguments(subject: &Subject) {
    let null_vr: *const fmi2ValueReference = std::ptr::null();
    let fresh = || subject.slave_in(Reached::StepComplete);

    // An experiment may stop where it starts, not before.
    assert_eq!(subject.slave().setup_experiment(1.0, Some(1.0)), OK, "stop time = start time");
    // A defined tolerance must be a positive finite number.
    for (tolerance, accepted) in [(1e-6, true), (0.0, false), (-1e-6, false), (f64::NAN, false), (f64::INFINITY, false)]
    {
        let s = subject.slave();
        let status = unsafe { (s.f().setup_experiment)(s.component, FMI2_TRUE, tolerance, 0.0, FMI2_TRUE, 1.0) };
        assert_eq!(status, if accepted { OK } else { ERROR }, "tolerance {tolerance}: {}", s.last_message());
        if !accepted {
            assert!(s.last_message().contains("tolerance"), "{}", s.last_message());
        }
    }
    let s = subject.slave();
    assert_eq!(s.setup_experiment(1.0, Some(0.5)), ERROR);
    assert!(s.last_message().contains("at or after the start time"), "{}", s.last_message());

    let s = fresh();
    let status = unsafe { (s.f().get_real)(s.component, null_vr, 2, [0.0; 2].as_mut_ptr()) };
    assert_eq!(status, ERROR);
    assert!(s.last_message().contains("NULL"), "{}", s.last_message());

    let s = fresh();
    let status = unsafe { (s.f().set_real)(s.component, [subject.input.0].as_ptr(), 1, std::ptr::null()) };
    assert_eq!(status, ERROR);

    let s = fresh();
    let zero = unsafe { (s.f().get_real)(s.component, null_vr, 0, std::ptr::null_mut()) };
    assert_eq!(zero, OK, "NULL arrays with a zero count are fine");

    let s = fresh();
    assert_eq!(s.get_real(&[subject.unknown], &mut [0.0]), ERROR);
    assert!(s.last_message().contains(&format!("unknown value reference {}", subject.unknown)), "{}", s.last_message());

    let s = fresh();
    assert_eq!(s.get_integer(&[subject.output], &mut [0]), ERROR, "a Real read as Integer");
    assert!(s.last_message().contains("not Integer"), "{}", s.last_message());

    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let s = fresh();
        let mut before = [0.0];
        assert_eq!(s.get_real(&[subject.input.0], &mut before), OK);
        assert_eq!(s.set_real(&[subject.input.0], &[bad]), ERROR, "{bad} must be refused");
        assert!(s.last_message().contains("non-finite"), "{}", s.last_message());
        let mut after = [0.0];
        assert_eq!(s.get_real(&[subject.input.0], &mut after), OK);
        assert_eq!(before[0].to_bits(), after[0].to_bits(), "a refused value is not taken");
    }

    let s = fresh();
    assert_eq!(s.set_real(&[subject.output], &[1.0]), ERROR, "outputs cannot be set");
    if let Some(calculated) = subject.calculated {
        let s = fresh();
        assert_eq!(s.set_real(&[calculated], &[1.0]), ERROR, "calculated parameters cannot be set");
    }
    let s = fresh();
    assert_eq!(
        s.set_real(&[subject.fixed_parameter.0], &[subject.fixed_parameter.1]),
        ERROR,
        "fixed after initialization"
    );
    assert!(s.last_message().contains("fixed"), "{}", s.last_message());

    let s = subject.slave_in(Reached::InitializationMode);
    assert_eq!(
        s.set_real(&[subject.fixed_parameter.0], &[subject.fixed_parameter.1]),
        OK,
        "fixed parameters are set before"
    );
    assert_eq!(s.set_real(&[subject.fixed_parameter.0], &[f64::NAN]), ERROR);

    if let Some(vr) = subject.integer {
        let s = fresh();
        let mut k = [0];
        assert_eq!(s.get_integer(&[vr], &mut k), OK);
        assert_eq!(s.get_real(&[vr], &mut [0.0]), ERROR, "an Integer read as Real");
    }
    if let Some(vr) = subject.boolean {
        let s = fresh();
        assert_eq!(s.get_boolean(&[vr], &mut [0]), OK);
        // A Boolean parameter set before initialization reads back.
        let s = subject.slave_in(Reached::Instantiated);
        assert_eq!(s.setup_experiment(0.0, None), OK);
        assert_eq!(s.enter_initialization_mode(), OK);
        let mut before = [0];
        assert_eq!(s.get_boolean(&[vr], &mut before), OK);
        let flipped = [(before[0] == FMI2_FALSE) as fmi2Boolean];
        assert_eq!(s.set_boolean(&[vr], &flipped), OK);
        let mut after = [0];
        assert_eq!(s.get_boolean(&[vr], &mut after), OK);
        assert_eq!(after, flipped, "a set Boolean reads back");
    }
    let s = fresh();
    assert_eq!(s.get_boolean(&[subject.unknown], &mut [0]), ERROR);
    let s = fresh();
    let mut text: fmi2String = std::ptr::null();
    assert_eq!(unsafe { (s.f().get_string)(s.component, [subject.unknown].as_ptr(), 1, &mut text) }, ERROR);
    let s = fresh();
    let value = CString::new("x").unwrap();
    assert_eq!(unsafe { (s.f().set_string)(s.component, [subject.unknown].as_ptr(), 1, &value.as_ptr()) }, ERROR);
    let s = fresh();
    assert_eq!(unsafe { (s.f().set_string)(s.component, [subject.unknown].as_ptr(), 1, &std::ptr::null()) }, ERROR);

    // The debug categories are the declared ones.
    let s = fresh();
    let unknown = CString::new("logNoSuchThing").unwrap();
    assert_eq!(unsafe { (s.f().set_debug_logging)(s.component, 1, 1, &unknown.as_ptr()) }, ERROR);
    assert!(s.last_message().contains("logNoSuchThing"));
    let s = fresh();
    let known = CString::new("logEvents").unwrap();
    assert_eq!(unsafe { (s.f().set_debug_logging)(s.component, 1, 1, &known.as_ptr()) }, OK);

    // Pointers the FMU never handed out are refused, not followed.
    let s = fresh();
    let mut bogus = [0u64; 64];
    let bogus_component = bogus.as_mut_ptr() as fmi2Component;
    unsafe {
        assert_eq!((s.f().get_real)(bogus_component, [subject.output].as_ptr(), 1, [0.0].as_mut_ptr()), ERROR);
        assert_eq!((s.f().do_step)(std::ptr::null_mut(), 0.0, subject.step, 1), ERROR);
        (s.f().free_instance)(bogus_component);
        (s.f().free_instance)(std::ptr::null_mut());
        assert_eq!((s.f().set_fmu_state)(s.component, bogus.as_mut_ptr() as fmi2FMUstate), ERROR);
    }

    // Functions the FMU does not support answer fmi2Error with a reason.
    let caps = &subject.description.info.capabilities;
    let s = fresh();
    unsafe {
        let f = s.f();
        let status =
            (f.get_directional_derivative)(s.component, null_vr, 0, null_vr, 0, std::ptr::null(), std::ptr::null_mut());
        if caps.provides_directional_derivative {
            assert_eq!(status, OK, "an empty Jacobian product: {}", s.last_message());
            let vr = [subject.output];
            assert_eq!(
                (f.get_directional_derivative)(
                    s.component,
                    vr.as_ptr(),
                    1,
                    vr.as_ptr(),
                    1,
                    std::ptr::null(),
                    std::ptr::null_mut()
                ),
                ERROR
            );
            assert!(s.last_message().contains("NULL"), "{}", s.last_message());
        } else {
            assert_eq!(status, ERROR);
            assert!(s.last_message().contains("providesDirectionalDerivative"));
        }
    }
    let s = fresh();
    unsafe {
        let status = (s.f().set_real_input_derivatives)(s.component, null_vr, 0, std::ptr::null(), std::ptr::null());
        assert_eq!(status, if caps.can_interpolate_inputs { OK } else { ERROR }, "{}", s.last_message());
        if caps.can_interpolate_inputs {
            let vr = [subject.input.0];
            assert_eq!(
                (s.f().set_real_input_derivatives)(s.component, vr.as_ptr(), 1, std::ptr::null(), std::ptr::null()),
                ERROR
            );
            assert!(s.last_message().contains("NULL"), "{}", s.last_message());
        }
    }
    let s = fresh();
    unsafe {
        let status =
            (s.f().get_real_output_derivatives)(s.component, null_vr, 0, std::ptr::null(), std::ptr::null_mut());
        assert_eq!(status, if caps.max_output_derivative_order > 0 { OK } else { ERROR }, "{}", s.last_message());
    }
    let s = fresh();
    unsafe {
        assert_eq!((s.f().cancel_step)(s.component), ERROR);
    }
    let s = fresh();
    unsafe {
        let mut k = 0;
        assert_eq!((s.f().get_integer_status)(s.component, FMI2_LAST_SUCCESSFUL_TIME, &mut k), fmi2Status::Discard);
    }
}

/// Start and stop times are honoured and steps must follow each other.
pub fn stepping(subject: &Subject) {
    let h = subject.step;
    let s = subject.slave();
    assert_eq!(s.setup_experiment(2.0, Some(2.0 + 3.0 * h)), OK);
    assert_eq!(s.enter_initialization_mode(), OK);
    assert_eq!(s.exit_initialization_mode(), OK);
    assert_eq!(s.do_step(0.0, h), ERROR, "the first step starts at the start time");
    assert!(s.last_message().contains("not where the last step ended"), "{}", s.last_message());

    let s = subject.slave();
    assert_eq!(s.setup_experiment(2.0, Some(2.0 + 3.0 * h)), OK);
    assert_eq!(s.enter_initialization_mode(), OK);
    assert_eq!(s.exit_initialization_mode(), OK);
    let mut t = 2.0;
    for _ in 0..3 {
        // Masters send points with rounding error: 2 + h computed another way.
        let sent = t * (1.0 + 4.0 * f64::EPSILON);
        assert_eq!(s.do_step(sent, h), OK, "{}", s.last_message());
        t += h;
    }
    let mut last = 0.0;
    unsafe {
        assert_eq!((s.f().get_real_status)(s.component, FMI2_LAST_SUCCESSFUL_TIME, &mut last), OK);
        let mut terminated = 0;
        assert_eq!((s.f().get_boolean_status)(s.component, FMI2_TERMINATED, &mut terminated), OK);
        assert_eq!(terminated, 1, "the stop time was reached");
        let mut status = fmi2Status::Error;
        assert_eq!((s.f().get_status)(s.component, FMI2_DO_STEP_STATUS, &mut status), OK);
        assert_eq!(status, OK);
    }
    assert!((last - (2.0 + 3.0 * h)).abs() < 1e-12, "last successful time {last}");
    assert_eq!(s.do_step(t, h), ERROR, "a step past the stop time is refused");
    assert!(s.last_message().contains("past the stop time"), "{}", s.last_message());

    for (point, step) in [(0.0, 0.0), (0.0, -h), (0.0, f64::NAN), (f64::NAN, h), (0.0, f64::INFINITY)] {
        let s = subject.slave_in(Reached::StepComplete);
        assert_eq!(s.do_step(point, step), ERROR, "doStep({point}, {step}) must be refused");
    }
    let s = subject.slave_in(Reached::StepComplete);
    assert_eq!(s.do_step(h, h), ERROR, "skipping ahead is refused");
}

/// Reset gives back a fresh instance: the same outputs as a new one after the same steps.
pub fn reset_reproduces_a_fresh_instance(subject: &Subject, steps: usize) {
    let run = |s: &Slave| -> Vec<u64> {
        assert_eq!(s.set_real(&[subject.input.0], &[subject.input.1]), OK, "{}", s.last_message());
        let mut t = 0.0;
        let mut trace = Vec::new();
        for _ in 0..steps {
            assert_eq!(s.do_step(t, subject.step), OK, "{}", s.last_message());
            t += subject.step;
            let mut y = [0.0];
            assert_eq!(s.get_real(&[subject.output], &mut y), OK, "{}", s.last_message());
            trace.push(y[0].to_bits());
        }
        trace
    };
    let fresh = subject.slave_in(Reached::StepComplete);
    let expected = run(&fresh);
    let reused = subject.slave_in(Reached::StepComplete);
    run(&reused);
    assert_eq!(reused.reset(), OK);
    assert_eq!(reused.setup_experiment(0.0, Some(10.0)), OK);
    assert_eq!(reused.enter_initialization_mode(), OK);
    assert_eq!(reused.exit_initialization_mode(), OK);
    let mut input = [0.0];
    assert_eq!(reused.get_real(&[subject.input.0], &mut input), OK);
    assert_ne!(input[0], subject.input.1, "reset restores the input's start value");
    assert_eq!(run(&reused), expected);
}

/// FMU state: saving, restoring and serializing reproduce a run bit for bit; damaged bytes are refused.
pub fn fmu_state(subject: &Subject, steps: usize) {
    let s = subject.slave_in(Reached::StepComplete);
    assert_eq!(s.set_real(&[subject.input.0], &[subject.input.1]), OK, "{}", s.last_message());
    let mut t = 0.0;
    let advance = |t: &mut f64, n: usize| -> Vec<u64> {
        let mut trace = Vec::new();
        for _ in 0..n {
            assert_eq!(s.do_step(*t, subject.step), OK, "{}", s.last_message());
            *t += subject.step;
            let mut y = [0.0];
            assert_eq!(s.get_real(&[subject.output], &mut y), OK, "{}", s.last_message());
            trace.push(y[0].to_bits());
        }
        trace
    };
    advance(&mut t, steps);
    let mut saved: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(s.get_fmu_state(&mut saved), OK);
    let bytes = s.serialize(saved).expect("serializable");
    let t_saved = t;
    let first = advance(&mut t, steps);

    assert_eq!(s.set_fmu_state(saved), OK);
    t = t_saved;
    assert_eq!(advance(&mut t, steps), first, "restoring the state repeats the run bit for bit");

    let mut restored: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(s.deserialize(&bytes, &mut restored), OK, "{}", s.last_message());
    assert_eq!(s.set_fmu_state(restored), OK);
    t = t_saved;
    assert_eq!(advance(&mut t, steps), first, "a deserialized state repeats the run bit for bit");
    assert_eq!(s.serialize(restored).unwrap(), bytes, "serialization is deterministic");

    // The saved state also restores into another instance.
    let other = subject.slave_in(Reached::StepComplete);
    let mut imported: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(other.deserialize(&bytes, &mut imported), OK);
    assert_eq!(other.set_fmu_state(imported), OK);

    // Overwriting an existing state object, then freeing both.
    assert_eq!(s.get_fmu_state(&mut restored), OK);
    assert_eq!(s.free_fmu_state(&mut restored), OK);
    assert!(restored.is_null());
    assert_eq!(s.set_fmu_state(restored), ERROR, "a freed state is refused");

    let mut damaged: Vec<Vec<u8>> = vec![
        Vec::new(),
        bytes[..bytes.len() / 2].to_vec(),
        bytes[..bytes.len() - 1].to_vec(),
        vec![0u8; bytes.len()],
        b"FMI2STAT but nothing of the rest".to_vec(),
    ];
    let mut flipped = bytes.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 0x10;
    damaged.push(flipped);
    let mut longer = bytes.clone();
    longer.push(0);
    damaged.push(longer);
    let mut seed = 0x2545F4914F6CDD1Du64;
    for _ in 0..50 {
        let random: Vec<u8> = (0..bytes.len())
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                seed as u8
            })
            .collect();
        damaged.push(random);
    }
    for (i, bad) in damaged.iter().enumerate() {
        let fresh = subject.slave_in(Reached::StepComplete);
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fresh.deserialize(bad, &mut state), ERROR, "damaged bytes #{i} must be refused");
        assert!(state.is_null());
        assert!(fresh.last_message().contains("cannot read the state"), "{}", fresh.last_message());
    }
    assert_eq!(s.free_fmu_state(&mut saved), OK);
}

/// The conformance checks as `#[test]` functions of an FMU's integration tests, for `$subject()`.
#[macro_export]
macro_rules! conformance_tests {
    ($subject:ident, steps = $steps:expr) => {
        #[test]
        fn state_machine() {
            $crate::state_machine(&$subject());
        }

        #[test]
        fn instantiation() {
            $crate::instantiation(&$subject());
        }

        #[test]
        fn bad_arguments() {
            $crate::bad_arguments(&$subject());
        }

        #[test]
        fn stepping() {
            $crate::stepping(&$subject());
        }

        #[test]
        fn reset() {
            $crate::reset_reproduces_a_fresh_instance(&$subject(), $steps);
        }

        #[test]
        fn fmu_state() {
            $crate::fmu_state(&$subject(), $steps);
        }

        #[test]
        fn status_queries_discard() {
            $crate::hardening::status_queries_discard(&$subject());
        }

        #[test]
        fn logging_categories() {
            $crate::hardening::logging_categories(&$subject());
        }

        #[test]
        fn state_meaning() {
            $crate::hardening::state_meaning(&$subject());
        }

        #[test]
        fn declared_extremes_work() {
            $crate::hardening::declared_extremes_work(&$subject());
        }

        #[test]
        fn messages_print_numbers_short() {
            $crate::hardening::messages_print_numbers_short(&$subject());
        }
    };
}

/// The cdylib of a workspace package, as cargo built it beside the running test executable
/// (`target/[<triple>/]<profile>/deps/<prefix><name><suffix>`). Cargo builds every crate type of a
/// library the tests depend on, the cdylib included, so the test package must depend on `package`
/// (its own tests do); nothing is built from inside the test.
pub fn built_library(package: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("the test executable has a path");
    let deps = exe.parent().expect("tests run from target/<profile>/deps");
    let library = deps.join(fmi2_host::Platform::native().cargo_library(package));
    assert!(
        library.is_file(),
        "{} is missing: cargo builds it with the tests of a package that depends on {package}",
        library.display()
    );
    library
}
