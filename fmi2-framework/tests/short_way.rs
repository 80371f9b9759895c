//! The short ways of fmi2GetReal/fmi2SetReal and fmi3GetFloat64/fmi3SetFloat64, which run no model
//! code: computed values copied out, Real inputs within their ranges taken. Each precondition of a short
//! way is broken here alone, with the others holding (values computed by a step that leaves them so, no
//! trace): the call must then answer as the whole way does, with its refusal and message.

use fmi2_framework::model_description::{DefaultExperiment, Kind, ModelDescription, Unit, Variable};
use fmi2_framework::{
    Context, Failure, Model, Phase, StateContext, StateReader, StateWriter, Values, ffi, ffi3, variable_table,
};
use fmi2_types::*;
use std::ffi::CString;
use std::sync::{Mutex, OnceLock};

variable_table! {
    enum Var {
        U => Variable::input("u", "1", 0.0).bounded(Some(-1.0), Some(1.0)).described("the input, in [-1, 1]"),
        Gain => Variable::parameter("gain", "1", 2.0).tunable().described("scales y"),
        Y => Variable::output("y", "1").depends_on(&[0]).described("gain u"),
        Flag => Variable { kind: Kind::Boolean, ..Variable::calculated_integer("flag").described("a Boolean") },
    }
}

#[derive(Clone)]
struct Scaled;

impl Scaled {
    fn write(values: &mut Values) {
        values.set_real(Var::Y, values.real(Var::Gain) * values.real(Var::U));
    }
}

impl Model for Scaled {
    fn description() -> &'static ModelDescription {
        static D: OnceLock<ModelDescription> = OnceLock::new();
        D.get_or_init(|| {
            let info = fmi2_framework::model_info!(identifier: "Scaled", description: "y = gain u", variable_steps: true,
                units: vec![Unit::si("1", 0, 0, 0, 0)], experiment: DefaultExperiment::fixed_step(1.0, 0.1), equations: "");
            ModelDescription::new(info, Var::table()).unwrap()
        })
    }
    fn new(_: &Values) -> Self {
        Scaled
    }
    fn calculate(&mut self, ctx: &mut Context, _: Phase) -> Result<(), Failure> {
        Self::write(ctx.values);
        Ok(())
    }
    const STEP_READS_CALCULATED: bool = false;
    const STEP_LEAVES_CALCULATED: bool = true;
    fn do_step(&mut self, ctx: &mut Context, _: f64) -> Result<(), Failure> {
        Self::write(ctx.values);
        Ok(())
    }
    fn write_state(&self, _: &StateContext, _: &mut StateWriter) {}
    fn read_state(&mut self, _: &StateContext, _: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

const U: [u32; 1] = [Var::U as u32];
const Y: [u32; 1] = [Var::Y as u32];

/// An FMI 2 instance after one step, its values computed, not tracing; its log.
fn stepped(log: &Mutex<Vec<fmi2_host::LogMessage>>) -> fmi2Component {
    let callbacks = fmi2_host::callbacks(log as *const _ as *const std::ffi::c_void);
    let name = CString::new("scaled").unwrap();
    let guid = CString::new(Scaled::description().guid()).unwrap();
    let c = unsafe {
        ffi::instantiate::<Scaled>(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &callbacks, 0, 0)
    };
    assert!(!c.is_null());
    assert_eq!(ffi::setup_experiment::<Scaled>(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::OK);
    assert_eq!(ffi::enter_initialization_mode::<Scaled>(c), fmi2Status::OK);
    assert_eq!(ffi::exit_initialization_mode::<Scaled>(c), fmi2Status::OK);
    assert_eq!(set(c, &U, 0.5), fmi2Status::OK);
    assert_eq!(ffi::do_step::<Scaled>(c, 0.0, 0.1, 1), fmi2Status::OK);
    c
}

fn set(c: fmi2Component, vrs: &[u32], x: f64) -> fmi2Status {
    unsafe { ffi::set_real::<Scaled>(c, vrs.as_ptr(), vrs.len(), [x].as_ptr()) }
}

fn get(c: fmi2Component, vrs: &[u32]) -> (fmi2Status, f64) {
    let mut x = f64::NAN;
    let status = unsafe { ffi::get_real::<Scaled>(c, vrs.as_ptr(), vrs.len(), &mut x) };
    (status, x)
}

fn last_text(log: &Mutex<Vec<fmi2_host::LogMessage>>) -> String {
    log.lock().unwrap().last().map(|m| m.text.clone()).unwrap_or_default()
}

#[test]
fn a_value_set_the_short_way_is_computed_before_the_next_read() {
    let log = Mutex::new(Vec::new());
    let c = stepped(&log);
    assert_eq!(get(c, &Y), (fmi2Status::OK, 1.0), "computed by the step");
    assert_eq!(set(c, &U, -0.25), fmi2Status::OK);
    assert_eq!(get(c, &Y), (fmi2Status::OK, -0.5), "the set input made the value stale");
    assert_eq!(get(c, &U), (fmi2Status::OK, -0.25));
    // A parameter takes the whole way, which counts it as a change of parameters.
    assert_eq!(set(c, &[Var::Gain as u32], 4.0), fmi2Status::OK);
    assert_eq!(get(c, &Y), (fmi2Status::OK, -1.0));
    assert!(log.lock().unwrap().is_empty(), "{:?}", log.lock().unwrap());
    unsafe { ffi::free_instance::<Scaled>(c) };
}

#[test]
fn the_short_ways_refuse_what_the_whole_way_refuses() {
    let log = Mutex::new(Vec::new());
    let c = stepped(&log);
    // Not a Real variable, with every value computed.
    assert_eq!(get(c, &[Var::Flag as u32]).0, fmi2Status::Error);
    assert!(last_text(&log).contains("fmi2GetReal"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // NULL arrays with a count, and none without one.
    let c = stepped(&log);
    let mut x = 0.0;
    assert_eq!(unsafe { ffi::get_real::<Scaled>(c, std::ptr::null(), 0, std::ptr::null_mut()) }, fmi2Status::OK);
    assert_eq!(unsafe { ffi::set_real::<Scaled>(c, std::ptr::null(), 0, std::ptr::null()) }, fmi2Status::OK);
    assert_eq!(unsafe { ffi::get_real::<Scaled>(c, std::ptr::null(), 1, &mut x) }, fmi2Status::Error);
    assert!(last_text(&log).contains("vr is NULL"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };
    let c = stepped(&log);
    assert_eq!(unsafe { ffi::get_real::<Scaled>(c, Y.as_ptr(), 1, std::ptr::null_mut()) }, fmi2Status::Error);
    assert!(last_text(&log).contains("value is NULL"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };
    let c = stepped(&log);
    assert_eq!(unsafe { ffi::set_real::<Scaled>(c, std::ptr::null(), 1, [0.0].as_ptr()) }, fmi2Status::Error);
    unsafe { ffi::free_instance::<Scaled>(c) };
    let c = stepped(&log);
    assert_eq!(unsafe { ffi::set_real::<Scaled>(c, U.as_ptr(), 1, std::ptr::null()) }, fmi2Status::Error);
    assert!(last_text(&log).contains("value is NULL"), "{}", last_text(&log));

    // Out of range: refused, nothing taken, and the instance is in Error, where setting is not allowed.
    let c = stepped(&log);
    assert_eq!(set(c, &U, 1.5), fmi2Status::Error);
    assert!(last_text(&log).contains("'u'"), "{}", last_text(&log));
    assert_eq!(get(c, &U), (fmi2Status::OK, 0.5), "reading stays allowed in Error");
    assert_eq!(set(c, &U, 0.1), fmi2Status::Error);
    assert!(last_text(&log).contains("not allowed in state"), "{}", last_text(&log));
    assert_eq!(get(c, &U), (fmi2Status::OK, 0.5));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // Not a component of this model.
    let mut not_an_instance = [0u64; 128];
    let stranger = not_an_instance.as_mut_ptr() as fmi2Component;
    assert_eq!(get(stranger, &Y).0, fmi2Status::Error);
    assert_eq!(set(stranger, &U, 0.0), fmi2Status::Error);
}

#[test]
fn a_traced_call_takes_the_whole_way() {
    let log = Mutex::new(Vec::new());
    let c = stepped(&log);
    let all = CString::new("logAll").unwrap();
    assert_eq!(unsafe { ffi::set_debug_logging::<Scaled>(c, 1, 1, [all.as_ptr()].as_ptr()) }, fmi2Status::OK);
    assert_eq!(get(c, &Y), (fmi2Status::OK, 1.0));
    assert!(last_text(&log).starts_with("fmi2GetReal"), "{}", last_text(&log));
    assert_eq!(set(c, &U, 0.0), fmi2Status::OK);
    assert!(last_text(&log).starts_with("fmi2SetReal"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };
}

#[test]
fn an_instance_of_one_face_is_refused_by_the_others_short_ways() {
    let log = Mutex::new(Vec::new());
    let c = stepped(&log);
    let mut x = 0.0;
    assert_eq!(unsafe { ffi3::get_float64::<Scaled>(c, Y.as_ptr(), 1, &mut x, 1) } as i32, fmi2Status::Error as i32);
    assert!(last_text(&log).contains("made by fmi2Instantiate"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };
    let c = stepped(&log);
    assert_eq!(
        unsafe { ffi3::set_float64::<Scaled>(c, U.as_ptr(), 1, [0.0].as_ptr(), 1) } as i32,
        fmi2Status::Error as i32
    );
    assert!(last_text(&log).contains("made by fmi2Instantiate"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // And FMI 3's own face, its values computed by a step, with counts that do not match.
    let name = CString::new("scaled").unwrap();
    let token = CString::new(Scaled::description().instantiation_token()).unwrap();
    let c = unsafe {
        ffi3::instantiate_co_simulation::<Scaled>(
            name.as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            0,
            0,
            0,
            0,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            None,
            None,
        )
    };
    assert!(!c.is_null());
    assert_eq!(ffi3::enter_initialization_mode::<Scaled>(c, 0, 0.0, 0.0, 0, 0.0) as i32, 0);
    assert_eq!(ffi3::exit_initialization_mode::<Scaled>(c) as i32, 0);
    let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
    let stepped = unsafe { ffi3::do_step::<Scaled>(c, 0.0, 0.1, 1, &mut event, &mut terminate, &mut early, &mut last) };
    assert_eq!(stepped as i32, 0);
    assert_eq!(unsafe { ffi3::set_float64::<Scaled>(c, U.as_ptr(), 1, [0.5].as_ptr(), 1) } as i32, 0);
    assert_eq!(unsafe { ffi3::get_float64::<Scaled>(c, Y.as_ptr(), 1, &mut x, 1) } as i32, 0);
    assert_eq!(x, 1.0);
    let mut two = [0.0; 2];
    assert_eq!(unsafe { ffi3::get_float64::<Scaled>(c, Y.as_ptr(), 1, two.as_mut_ptr(), 2) } as i32, 3);
    assert_eq!(unsafe { ffi3::set_float64::<Scaled>(c, U.as_ptr(), 1, [0.0, 0.0].as_ptr(), 2) } as i32, 3);
    unsafe { ffi3::free_instance::<Scaled>(c) };
}

/// fmi2DoStep, and fmi2GetReal of stale values, go straight to the model once the instance, its face and
/// state allow the call and no trace is asked for; each of those broken alone takes the whole way, and a
/// step the model or the time checks refuse is refused with the function's name either way.
#[test]
fn a_step_and_a_stale_get_answer_as_the_whole_way_does() {
    let log = Mutex::new(Vec::new());
    let c = stepped(&log);
    // Stale after the set: computed, then copied, with nothing logged.
    assert_eq!(set(c, &U, -0.5), fmi2Status::OK);
    assert_eq!(get(c, &Y), (fmi2Status::OK, -1.0));
    // Stale, with a reference that is no Real: the whole way's refusal, which names the variable.
    assert_eq!(set(c, &U, 0.25), fmi2Status::OK);
    let mut two = [f64::NAN; 2];
    let both = [Var::Y as u32, Var::Flag as u32];
    assert_eq!(unsafe { ffi::get_real::<Scaled>(c, both.as_ptr(), 2, two.as_mut_ptr()) }, fmi2Status::Error);
    assert!(last_text(&log).starts_with("fmi2GetReal") && last_text(&log).contains("'flag'"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // A step from a point where the last one did not end: refused by the step's own check, named.
    let c = stepped(&log);
    assert_eq!(ffi::do_step::<Scaled>(c, 0.5, 0.1, 1), fmi2Status::Error);
    assert!(last_text(&log).starts_with("fmi2DoStep: communication point 0.5"), "{}", last_text(&log));
    assert_eq!(ffi::do_step::<Scaled>(c, 0.1, 0.1, 1), fmi2Status::Error, "in Error now");
    assert!(last_text(&log).contains("not allowed in state Error"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // Traced: the whole way, which logs the call first; the step is taken.
    let c = stepped(&log);
    let all = CString::new("logAll").unwrap();
    assert_eq!(unsafe { ffi::set_debug_logging::<Scaled>(c, 1, 1, [all.as_ptr()].as_ptr()) }, fmi2Status::OK);
    let before = log.lock().unwrap().len();
    assert_eq!(ffi::do_step::<Scaled>(c, 0.1, 0.1, 1), fmi2Status::OK);
    assert!(
        log.lock().unwrap()[before].text.starts_with("fmi2DoStep in state StepComplete"),
        "{:?}",
        log.lock().unwrap()
    );
    assert_eq!(get(c, &Y), (fmi2Status::OK, 1.0));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // After fmi2Terminate a step is not allowed.
    let c = stepped(&log);
    assert_eq!(ffi::terminate::<Scaled>(c), fmi2Status::OK);
    assert_eq!(ffi::do_step::<Scaled>(c, 0.1, 0.1, 1), fmi2Status::Error);
    assert!(last_text(&log).contains("fmi2DoStep: not allowed in state Terminated"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };

    // An instance of the FMI 2 face, stepped through FMI 3's function: refused, with the face named.
    let c = stepped(&log);
    let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
    let stepped_3 =
        unsafe { ffi3::do_step::<Scaled>(c, 0.1, 0.1, 1, &mut event, &mut terminate, &mut early, &mut last) };
    assert_eq!(stepped_3 as i32, fmi2Status::Error as i32);
    assert!(last_text(&log).contains("made by fmi2Instantiate"), "{}", last_text(&log));
    unsafe { ffi::free_instance::<Scaled>(c) };
    // Not a component of this model.
    let mut not_an_instance = [0u64; 128];
    assert_eq!(ffi::do_step::<Scaled>(not_an_instance.as_mut_ptr() as fmi2Component, 0.0, 0.1, 1), fmi2Status::Error);
}
