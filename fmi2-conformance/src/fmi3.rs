//! The same FMU's FMI 3.0 face, through its C ABI: all 75 functions exported, the state machine of the
//! standard (a call out of order is refused with a message naming it and the state), the instantiation
//! and argument checks, what the FMU does not offer refused with the reason, FMU state, and the same
//! numbers as the FMI 2 face bit for bit.

use crate::{Subject, Until, initialize_until};
use fmi2_host::fmi3::{Binary3, CoSimulationOptions, Instance3};
use fmi3_types::*;
use std::ffi::CString;
use std::sync::Arc;

const OK: fmi3Status = fmi3Status::OK;
const ERROR: fmi3Status = fmi3Status::Error;

/// The states an FMI 3 co-simulation instance is brought into by allowed calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reached3 {
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
    Error,
}

pub const ALL_STATES3: [Reached3; 5] =
    [Reached3::Instantiated, Reached3::InitializationMode, Reached3::StepMode, Reached3::Terminated, Reached3::Error];

impl Subject {
    /// The same binary, loaded through its FMI 3 functions (all 75 must be exported).
    pub fn binary3(&self) -> Arc<Binary3> {
        Binary3::load(&self.binary.path).unwrap_or_else(|e| panic!("{e}"))
    }

    pub fn token(&self) -> &'static str {
        self.description.instantiation_token()
    }

    pub fn instance3(&self, options: CoSimulationOptions) -> Instance3 {
        Instance3::co_simulation(&self.binary3(), "conformance3", self.token(), None, options)
            .unwrap_or_else(|e| panic!("{e}"))
    }

    pub fn instance3_in(&self, state: Reached3) -> Instance3 {
        let s = self.instance3(CoSimulationOptions { logging_on: true, ..Default::default() });
        if state == Reached3::Instantiated {
            return s;
        }
        s.enter_initialization_mode(0.0, Some(10.0)).unwrap();
        if state == Reached3::InitializationMode {
            return s;
        }
        if let Some(vr) = self.step_parameter {
            s.set_float64(&[vr], &[self.step]).unwrap();
        }
        s.exit_initialization_mode().unwrap();
        match state {
            Reached3::Terminated => s.terminate().unwrap(),
            Reached3::Error => assert!(s.exit_initialization_mode().is_err()),
            _ => {}
        }
        s
    }
}

/// One probed call with valid arguments: its status.
fn probe(subject: &Subject, s: &Instance3, call: &str) -> fmi3Status {
    let f = &s.binary.functions;
    let c = s.instance;
    let output = [subject.output];
    let mut value = [0.0];
    let (mut a, mut b, mut d, mut e) = (0u8, 0u8, 0u8, 0.0);
    unsafe {
        match call {
            "fmi3EnterInitializationMode" => (f.enter_initialization_mode)(c, 0, 0.0, 0.0, 1, 10.0),
            "fmi3ExitInitializationMode" => (f.exit_initialization_mode)(c),
            "fmi3Terminate" => (f.terminate)(c),
            "fmi3DoStep" => (f.do_step)(c, 0.0, subject.step, 1, &mut a, &mut b, &mut d, &mut e),
            "fmi3GetFloat64" => (f.get_float64)(c, output.as_ptr(), 1, value.as_mut_ptr(), 1),
            "fmi3SetFloat64(input)" => {
                let (vr, x) = subject.input;
                (f.set_float64)(c, &vr, 1, &x, 1)
            }
            "fmi3Reset" => (f.reset)(c),
            "fmi3SetDebugLogging" => (f.set_debug_logging)(c, 1, 0, std::ptr::null()),
            "fmi3EnterEventMode" => (f.enter_event_mode)(c),
            "fmi3EnterStepMode" => (f.enter_step_mode)(c),
            "fmi3UpdateDiscreteStates" => {
                let (mut g, mut h) = (0u8, 0.0);
                (f.update_discrete_states)(c, &mut a, &mut b, &mut d, &mut g, &mut a, &mut h)
            }
            other => panic!("no probe for {other}"),
        }
    }
}

/// The co-simulation states each probed call is allowed in (eventModeUsed off).
fn allowed(call: &str) -> &'static [Reached3] {
    use Reached3::*;
    match call {
        "fmi3EnterInitializationMode" => &[Instantiated],
        "fmi3ExitInitializationMode" => &[InitializationMode],
        "fmi3Terminate" => &[StepMode],
        "fmi3DoStep" => &[StepMode],
        "fmi3GetFloat64" => &[InitializationMode, StepMode, Terminated, Error],
        "fmi3SetFloat64(input)" => &[Instantiated, InitializationMode, StepMode],
        "fmi3Reset" | "fmi3SetDebugLogging" => &[Instantiated, InitializationMode, StepMode, Terminated, Error],
        // Event Mode needs eventModeUsed; none of these is allowed without it.
        "fmi3EnterEventMode" | "fmi3EnterStepMode" | "fmi3UpdateDiscreteStates" => &[],
        other => panic!("no states for {other}"),
    }
}

/// Every probed call in every reachable state: allowed ones succeed, the others return fmi3Error with a
/// message naming the function, and leave the instance in Error (where reading and resetting work).
pub fn state_machine(subject: &Subject) {
    let calls = [
        "fmi3EnterInitializationMode",
        "fmi3ExitInitializationMode",
        "fmi3Terminate",
        "fmi3DoStep",
        "fmi3GetFloat64",
        "fmi3SetFloat64(input)",
        "fmi3Reset",
        "fmi3SetDebugLogging",
        "fmi3EnterEventMode",
        "fmi3EnterStepMode",
        "fmi3UpdateDiscreteStates",
    ];
    for state in ALL_STATES3 {
        for call in calls {
            let s = subject.instance3_in(state);
            s.clear_messages();
            let status = probe(subject, &s, call);
            let function = call.split('(').next().unwrap();
            if allowed(call).contains(&state) {
                assert_eq!(status, OK, "{call} in {state:?} must be allowed: {}", s.last_message());
            } else {
                assert_eq!(status, ERROR, "{call} in {state:?} must be refused");
                let message = s.last_message();
                assert!(message.contains(function), "message '{message}'");
                assert!(
                    message.contains("not allowed") || message.contains("eventModeUsed"),
                    "{call} in {state:?}: '{message}'"
                );
                assert!(s.do_step(0.0, subject.step).is_err(), "stepping after fmi3Error");
                assert!(s.get_float64(&[subject.output]).is_ok(), "inspection after an error");
                assert_eq!(unsafe { (s.binary.functions.reset)(s.instance) }, OK, "fmi3Reset after an error");
                assert!(s.enter_initialization_mode(0.0, None).is_ok(), "the reset instance is Instantiated again");
            }
        }
    }
}

/// The instantiate functions refuse what is wrong with NULL and a logged reason; the FMI 2 and FMI 3
/// faces do not take each other's instances.
pub fn instantiation(subject: &Subject) {
    let b = subject.binary3();
    let options = CoSimulationOptions::default();
    let wrong = Instance3::co_simulation(&b, "x", "{00000000-0000-0000-0000-000000000000}", None, options);
    assert!(wrong.err().unwrap().contains("does not match"), "a wrong token must be refused with a reason");
    let fmi2_guid = Instance3::co_simulation(&b, "x", subject.description.guid(), None, options);
    assert!(fmi2_guid.is_err(), "the FMI 2 GUID is not the FMI 3 token");
    let hostile = Instance3::co_simulation(&b, "x", "%s%n%s%n", None, options).err().unwrap();
    assert!(hostile.contains("'%s%n%s%n'"), "{hostile}");
    assert!(Instance3::co_simulation(&b, "", subject.token(), None, options).err().unwrap().contains("instance name"));
    let model_exchange = Instance3::model_exchange(&b, "x", subject.token(), false);
    assert_eq!(
        model_exchange.is_ok(),
        subject.description.fmi3_model_exchange(),
        "Model Exchange exactly when declared: {:?}",
        model_exchange.err()
    );
    let name = CString::new("x").unwrap();
    let token = CString::new(subject.token()).unwrap();
    unsafe {
        let f = &b.functions;
        let scheduled = (f.instantiate_scheduled_execution)(
            name.as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            0,
            std::ptr::null_mut(),
            None,
            None,
            None,
            None,
        );
        assert!(scheduled.is_null(), "no scheduled execution");
        let required = [subject.output];
        let with_intermediate = (f.instantiate_co_simulation)(
            name.as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            0,
            0,
            0,
            required.as_ptr(),
            1,
            std::ptr::null_mut(),
            None,
            None,
        );
        assert!(with_intermediate.is_null(), "no intermediate update");
        assert_eq!(std::ffi::CStr::from_ptr((f.get_version)()).to_str().unwrap(), "3.0");
    }
    // An FMI 2 instance is no FMI 3 instance: the FMI 3 functions refuse it.
    let fmi2 = subject.slave();
    let status = unsafe { (b.functions.enter_configuration_mode)(fmi2.component) };
    assert_eq!(status, ERROR);
    assert!(fmi2.last_message().contains("made by fmi2Instantiate"), "{}", fmi2.last_message());
    let refused = unsafe { (b.functions.terminate)(fmi2.component) };
    assert_eq!(refused, ERROR);
}

/// What the FMU does not have is refused with the reason, and what it has is checked: the value arrays'
/// lengths, the types of the references, the independent variable.
pub fn bad_arguments(subject: &Subject) {
    let s = subject.instance3_in(Reached3::StepMode);
    let f = &s.binary.functions;
    let c = s.instance;
    let output = [subject.output];
    let unknown = subject.description.time_value_reference() + 1;
    unsafe {
        type Call<'a> = Box<dyn Fn() -> fmi3Status + 'a>;
        let calls: [(Call, &str); 7] = [
            (Box::new(|| (f.enter_configuration_mode)(c)), "structural parameters"),
            (Box::new(|| (f.evaluate_discrete_states)(c)), "providesEvaluateDiscreteStates"),
            (
                Box::new(|| (f.get_float32)(c, output.as_ptr(), 1, [0f32].as_mut_ptr(), 1)),
                "of type Float64: the FMU has no Float32 variable",
            ),
            (Box::new(|| (f.get_clock)(c, output.as_ptr(), 1, [0u8].as_mut_ptr())), "no Clock variable"),
            (
                Box::new(|| (f.get_float64)(c, output.as_ptr(), 1, [0.0; 2].as_mut_ptr(), 2)),
                "2 values for 1 value references",
            ),
            (Box::new(|| (f.get_float64)(c, std::ptr::null(), 1, [0.0].as_mut_ptr(), 1)), "NULL"),
            (
                // FMI 3's `time` takes the reference after the table's: the one after it is unknown.
                Box::new(|| (f.get_float64)(c, [unknown].as_ptr(), 1, [0.0].as_mut_ptr(), 1)),
                "unknown value reference",
            ),
        ];
        for (call, reason) in calls {
            s.clear_messages();
            assert_eq!(call(), ERROR, "{reason}");
            assert!(s.last_message().contains(reason), "'{}' should say '{reason}'", s.last_message());
            assert_eq!((f.reset)(c), OK);
            s.enter_initialization_mode(0.0, Some(10.0)).unwrap();
        }
        assert_eq!((f.get_float32)(c, std::ptr::null(), 0, std::ptr::null_mut(), 0), OK, "no reference, no error");
    }
    // The independent variable reads as the current time and is never set.
    let s = subject.instance3_in(Reached3::StepMode);
    let time = subject.description.time_value_reference();
    assert!(s.do_step(0.0, subject.step).is_ok());
    let values = s.get_float64(&[time, subject.output, time]).unwrap();
    assert_eq!((values[0], values[2]), (subject.step, subject.step));
    let refused = s.set_float64(&[time], &[1.0]).unwrap_err();
    assert!(refused.contains("independent variable"), "{refused}");
    // Integers: an Int32 variable through Int32, an enumeration through Int64, and not the other way.
    if let Some(vr) = subject.integer {
        let s = subject.instance3_in(Reached3::InitializationMode);
        let variable = &subject.description.variables[vr as usize];
        let enumeration = matches!(variable.kind, model_description::Kind::Enumeration(_));
        let start = match variable.start {
            Some(model_description::Start::Integer(k)) => k,
            _ => 0,
        };
        let (right, wrong) = if enumeration {
            (s.set_int64(&[vr], &[start as i64]), s.set_int32(&[vr], &[start]))
        } else {
            (s.set_int32(&[vr], &[start]), s.set_int64(&[vr], &[start as i64]))
        };
        assert!(right.is_ok(), "{right:?}");
        assert!(wrong.unwrap_err().contains(&format!("value reference {vr} is '{}'", variable.name)));
    }
}

/// The same calls through both faces give the same outputs, bit for bit; an FMU state serialized at a
/// point and restored later gives the same continuation.
pub fn same_as_fmi2_and_fmu_state(subject: &Subject, steps: usize) {
    let fmi2 = subject.slave();
    initialize_until(&fmi2, Some(10.0), Until::Initialized);
    let fmi3 = subject.instance3_in(Reached3::StepMode);
    let outputs: Vec<u32> = subject
        .description
        .variables
        .iter()
        .filter(|v| v.causality == model_description::Causality::Output)
        .filter(|v| v.kind.base_type() == model_description::BaseType::Real)
        .map(|v| v.value_reference)
        .collect();
    let mut halfway = None;
    let mut trace3 = Vec::new();
    for k in 0..steps {
        let t = k as f64 * subject.step;
        let mut values2 = vec![0.0; outputs.len()];
        assert_eq!(fmi2.get_real(&outputs, &mut values2), fmi2_types::fmi2Status::OK);
        let values3 = fmi3.get_float64(&outputs).unwrap();
        assert_eq!(
            values2.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            values3.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            "step {k}: the FMI 2 and FMI 3 faces give the same outputs"
        );
        if k == steps / 2 {
            halfway = Some(fmi3.serialized_state().unwrap());
        }
        if k >= steps / 2 {
            trace3.push(values3);
        }
        assert_eq!(fmi2.do_step(t, subject.step), fmi2_types::fmi2Status::OK, "{}", fmi2.last_message());
        let step = fmi3.do_step(t, subject.step).unwrap();
        assert_eq!(step.status, OK, "{}", fmi3.last_message());
        assert!(!step.early_return && !step.event_handling_needed, "no early return nor event unless asked");
        assert_eq!(step.last_successful_time, t + subject.step);
    }
    let restored = subject.instance3_in(Reached3::StepMode);
    restored.restore_serialized(&halfway.unwrap()).unwrap();
    for (j, expected) in trace3.iter().enumerate() {
        let k = steps / 2 + j;
        let values = restored.get_float64(&outputs).unwrap();
        assert_eq!(
            values.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            expected.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            "step {k} after restoring the serialized state"
        );
        restored.do_step(k as f64 * subject.step, subject.step).unwrap();
    }
    // An FMI 2 state is not restored into an FMI 3 instance's face of another build, and garbage is refused.
    assert!(restored.restore_serialized(b"not a state").unwrap_err().contains("fmi3DeserializeFMUState"));
}

/// The FMI 3 checks of every FMU, as tests of the crate that invokes it.
#[macro_export]
macro_rules! conformance_tests_fmi3 {
    ($subject:ident, steps = $steps:expr) => {
        #[test]
        fn fmi3_state_machine() {
            $crate::fmi3::state_machine(&$subject());
        }

        #[test]
        fn fmi3_instantiation() {
            $crate::fmi3::instantiation(&$subject());
        }

        #[test]
        fn fmi3_bad_arguments() {
            $crate::fmi3::bad_arguments(&$subject());
        }

        #[test]
        fn fmi3_same_as_fmi2_and_fmu_state() {
            $crate::fmi3::same_as_fmi2_and_fmu_state(&$subject(), $steps);
        }
    };
}
