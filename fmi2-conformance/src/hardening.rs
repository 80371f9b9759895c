//! Checks that no accepted input hangs, aborts or silently corrupts an FMU: status queries without an
//! answer, log categories, FMU states that pass the checksum but not the meaning, and the messages.

use crate::{OK, Reached, Subject};
use fmi2_host::Slave;
use fmi2_types::*;
use model_description::{BaseType, Causality, ModelDescription};
use std::ffi::CString;
use std::sync::mpsc;
use std::time::Duration;

/// Runs `body` on its own thread and fails the test if it has not returned after `limit`: a hang
/// detector with a limit far above the expected time, not a speed requirement.
pub fn returns_within<T: Send + 'static>(limit: Duration, what: &str, body: impl FnOnce() -> T + Send + 'static) -> T {
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = sender.send(body());
    });
    match receiver.recv_timeout(limit) {
        Ok(value) => value,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("{what} did not return within {limit:?}"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("{what} panicked"),
    }
}

/// Generous enough for a debug build under valgrind; a hang never ends.
pub const HANG: Duration = Duration::from_secs(120);

/// A status the FMU cannot provide is fmi2Discard, and the instance goes on as before.
pub fn status_queries_discard(subject: &Subject) {
    let s = subject.slave_in(Reached::StepComplete);
    assert_eq!(s.do_step(0.0, subject.step), OK);
    unsafe {
        let f = s.f();
        let mut integer = 0;
        assert_eq!((f.get_integer_status)(s.component, FMI2_DO_STEP_STATUS, &mut integer), fmi2Status::Discard);
        let mut text: fmi2String = std::ptr::null();
        assert_eq!((f.get_string_status)(s.component, FMI2_PENDING_STATUS, &mut text), fmi2Status::Discard);
        let mut status = fmi2Status::OK;
        assert_eq!((f.get_status)(s.component, FMI2_PENDING_STATUS, &mut status), fmi2Status::Discard);
        let mut real = 0.0;
        assert_eq!((f.get_real_status)(s.component, FMI2_DO_STEP_STATUS, &mut real), fmi2Status::Discard);
        let mut boolean = 0;
        assert_eq!((f.get_boolean_status)(s.component, FMI2_LAST_SUCCESSFUL_TIME, &mut boolean), fmi2Status::Discard);
        assert_eq!(
            (f.get_status)(s.component, FMI2_DO_STEP_STATUS, &mut status),
            OK,
            "the answered kind still answers"
        );
        assert_eq!(status, OK);
    }
    assert_eq!(
        s.do_step(subject.step, subject.step),
        OK,
        "the instance is usable after a Discard: {}",
        s.last_message()
    );
    assert_eq!(s.get_real(&[subject.output], &mut [0.0]), OK);
    assert_eq!(s.terminate(), OK);
}

fn categories_logged(s: &Slave) -> Vec<String> {
    let mut seen: Vec<String> = s.messages().into_iter().map(|m| m.category).collect();
    seen.sort();
    seen.dedup();
    seen
}

fn set_logging(s: &Slave, on: bool, categories: &[&str]) {
    let names: Vec<CString> = categories.iter().map(|c| CString::new(*c).unwrap()).collect();
    let pointers: Vec<fmi2String> = names.iter().map(|c| c.as_ptr()).collect();
    let status =
        unsafe { (s.f().set_debug_logging)(s.component, on as fmi2Boolean, pointers.len(), pointers.as_ptr()) };
    assert_eq!(status, OK, "{}", s.last_message());
    // What the call itself logged was decided under the previous switches.
    s.clear_messages();
}

/// Runs a few calls that log under logAll (every call) and logEvents (initialization).
fn exercise(subject: &Subject, s: &Slave) {
    assert_eq!(s.setup_experiment(0.0, None), OK);
    assert_eq!(s.enter_initialization_mode(), OK);
    assert_eq!(s.exit_initialization_mode(), OK, "{}", s.last_message());
    assert_eq!(s.do_step(0.0, subject.step), OK);
}

/// A list of categories switched on logs exactly those; switched off, those stop; none named, all.
pub fn logging_categories(subject: &Subject) {
    let quiet = Slave::instantiate(&subject.binary, "log", &subject.guid, None, false).unwrap();
    exercise(subject, &quiet);
    assert_eq!(categories_logged(&quiet), Vec::<String>::new(), "loggingOn = false logs nothing but errors");

    let events = Slave::instantiate(&subject.binary, "log", &subject.guid, None, false).unwrap();
    set_logging(&events, true, &["logEvents"]);
    exercise(subject, &events);
    assert_eq!(categories_logged(&events), ["logEvents"], "only the category switched on");

    let narrowed = Slave::instantiate(&subject.binary, "log", &subject.guid, None, true).unwrap();
    set_logging(&narrowed, true, &["logEvents"]);
    exercise(subject, &narrowed);
    assert_eq!(categories_logged(&narrowed), ["logEvents"], "a list narrows what loggingOn = true turned on");

    let all = Slave::instantiate(&subject.binary, "log", &subject.guid, None, false).unwrap();
    set_logging(&all, true, &[]);
    exercise(subject, &all);
    assert_eq!(categories_logged(&all), ["logAll", "logEvents"]);

    let without_calls = Slave::instantiate(&subject.binary, "log", &subject.guid, None, true).unwrap();
    set_logging(&without_calls, false, &["logAll"]);
    exercise(subject, &without_calls);
    assert_eq!(categories_logged(&without_calls), ["logEvents"], "switching one category off leaves the others");
}

/// Edits the variable values and the framework state of serialized FMU state bytes and seals them again
/// with a valid checksum: the layout of `fmi2_framework::snapshot` and `Instance::serialize`.
pub struct StateBytes<'a> {
    description: &'a ModelDescription,
    header: Vec<u8>,
    payload: Vec<u8>,
}

/// The framework's part of the payload: state code, interface code, start, stop flag, stop, time, last
/// successful time, last step status.
const CORE_BYTES: usize = 1 + 1 + 8 + 1 + 8 + 8 + 8 + 1;

impl<'a> StateBytes<'a> {
    pub fn open(description: &'a ModelDescription, bytes: &[u8]) -> Self {
        let mut at = 10;
        for _ in 0..2 {
            let n = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
            at += 4 + n;
        }
        let n = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
        let header = bytes[..at].to_vec();
        let payload = bytes[at + 8..at + 8 + n].to_vec();
        StateBytes { description, header, payload }
    }

    fn offset(&self, vr: u32) -> usize {
        let mut at = CORE_BYTES;
        for v in &self.description.variables[..vr as usize] {
            at += match v.kind.base_type() {
                BaseType::Real => 8,
                BaseType::Integer => 4,
                BaseType::Boolean => 1,
                BaseType::String => 8 + u64::from_le_bytes(self.payload[at..at + 8].try_into().unwrap()) as usize,
            };
        }
        at
    }

    /// Writes a little-endian f64 at a payload offset.
    fn put_f64(&mut self, at: usize, x: f64) -> &mut Self {
        self.payload[at..at + 8].copy_from_slice(&x.to_le_bytes());
        self
    }

    pub fn set_real(&mut self, vr: u32, x: f64) -> &mut Self {
        assert_eq!(self.description.variables[vr as usize].kind.base_type(), BaseType::Real);
        let at = self.offset(vr);
        self.put_f64(at, x)
    }

    pub fn real(&self, vr: u32) -> f64 {
        let at = self.offset(vr);
        f64::from_le_bytes(self.payload[at..at + 8].try_into().unwrap())
    }

    pub fn set_integer(&mut self, vr: u32, k: i32) -> &mut Self {
        assert_eq!(self.description.variables[vr as usize].kind.base_type(), BaseType::Integer);
        let at = self.offset(vr);
        self.payload[at..at + 4].copy_from_slice(&k.to_le_bytes());
        self
    }

    pub fn set_state_code(&mut self, code: u8) -> &mut Self {
        self.payload[0] = code;
        self
    }

    /// The current time of the framework's part (after state, interface, start, stop flag and stop).
    pub fn set_time(&mut self, t: f64) -> &mut Self {
        self.put_f64(19, t)
    }

    /// The start time of the framework's part (after state and interface).
    pub fn set_start_time(&mut self, t: f64) -> &mut Self {
        self.put_f64(2, t)
    }

    /// The stop time (after the stop flag).
    pub fn set_stop_time(&mut self, t: f64) -> &mut Self {
        self.put_f64(11, t)
    }

    /// The last successful time (after the current time).
    pub fn set_last_successful_time(&mut self, t: f64) -> &mut Self {
        self.put_f64(27, t)
    }

    /// 0 Model Exchange, 1 co-simulation.
    pub fn set_interface_code(&mut self, code: u8) -> &mut Self {
        self.payload[1] = code;
        self
    }

    fn real_inputs(&self) -> impl Iterator<Item = u32> + '_ {
        self.description
            .variables
            .iter()
            .filter(|v| v.causality == model_description::Causality::Input && v.kind.base_type() == BaseType::Real)
            .map(|v| v.value_reference)
    }

    /// The slope (input derivative) of a Real input, stored after the variable values.
    pub fn set_input_slope(&mut self, vr: u32, slope: f64) -> &mut Self {
        let index = self.real_inputs().position(|i| i == vr).expect("a Real input");
        let at = self.offset(self.description.variables.len() as u32) + 8 * index;
        self.put_f64(at, slope)
    }

    /// The payload bytes after the variable values and input slopes: the model's own state.
    pub fn model_state(&mut self) -> &mut [u8] {
        let end = self.offset(self.description.variables.len() as u32) + 8 * self.real_inputs().count();
        &mut self.payload[end..]
    }

    pub fn seal(&self) -> Vec<u8> {
        let mut out = self.header.clone();
        out.extend_from_slice(&(self.payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.payload);
        let checksum = crc32fast::hash(&out);
        out.extend_from_slice(&checksum.to_le_bytes());
        out
    }
}

/// The serialized state of an instance after `steps` steps.
pub fn state_after(subject: &Subject, steps: usize) -> Vec<u8> {
    let s = subject.slave_in(Reached::StepComplete);
    for k in 0..steps {
        assert_eq!(s.do_step(k as f64 * subject.step, subject.step), OK, "{}", s.last_message());
    }
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(s.get_fmu_state(&mut state), OK);
    let bytes = s.serialize(state).unwrap();
    assert_eq!(s.free_fmu_state(&mut state), OK);
    bytes
}

/// Deserializes the bytes into a fresh instance: the status and the message.
pub fn restore(subject: &Subject, bytes: &[u8]) -> (fmi2Status, String) {
    let s = subject.slave_in(Reached::StepComplete);
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    let status = s.deserialize(bytes, &mut state);
    let message = s.last_message();
    if !state.is_null() {
        assert_eq!(s.set_fmu_state(state), OK);
        assert_eq!(s.free_fmu_state(&mut state), OK);
    }
    (status, message)
}

/// FMU states whose checksum is right but whose content is not one the FMU can be in are refused, with
/// the reason; the unedited state is accepted.
pub fn state_meaning(subject: &Subject) {
    let description = subject.description;
    let bytes = state_after(subject, 3);
    let (status, message) = restore(subject, &StateBytes::open(description, &bytes).seal());
    assert_eq!(status, OK, "the resealed unedited state is accepted: {message}");

    let refused = |edit: &dyn Fn(&mut StateBytes), reason: &str| {
        let mut state = StateBytes::open(description, &bytes);
        edit(&mut state);
        let (status, message) = restore(subject, &state.seal());
        assert_eq!(status, fmi2Status::Error, "{reason} must be refused");
        assert!(message.contains(reason), "'{message}' should name '{reason}'");
    };
    let output = subject.output;
    let output_name = description.variables[output as usize].name;
    refused(
        &|s| {
            s.set_real(output, f64::NAN);
        },
        &format!("'{output_name}' holds the non-finite value NaN"),
    );
    refused(
        &|s| {
            s.set_state_code(6);
        },
        "Fatal",
    );
    refused(
        &|s| {
            s.set_state_code(9);
        },
        "unknown instance state code 9",
    );
    refused(
        &|s| {
            s.set_interface_code(0);
        },
        "state StepComplete does not exist in Model Exchange",
    );
    // State codes 7 and 8: EventMode and ContinuousTimeMode, Model Exchange states.
    refused(
        &|s| {
            s.set_state_code(7);
        },
        "state EventMode does not exist in co-simulation",
    );
    refused(
        &|s| {
            s.set_state_code(8);
        },
        "state ContinuousTimeMode does not exist in co-simulation",
    );
    refused(
        &|s| {
            s.set_interface_code(7);
        },
        "unknown interface code 7",
    );
    // state_after runs to stop time 10: a co-simulation state cannot be past it.
    refused(
        &|s| {
            s.set_time(11.0);
        },
        "stop time 10 is before the start 0 or the current time 11",
    );
    refused(
        &|s| {
            s.set_stop_time(-1.0);
        },
        "stop time -1 is before the start 0",
    );
    refused(
        &|s| {
            s.set_last_successful_time(5.0);
        },
        "times out of order",
    );
    refused(
        &|s| {
            s.set_last_successful_time(-1.0);
        },
        "times out of order",
    );
    refused(
        &|s| {
            s.set_start_time(5.0);
        },
        "times out of order",
    );
    refused(
        &|s| {
            s.set_start_time(f64::INFINITY);
        },
        "start time inf is not finite",
    );
    input_slopes_in_state(subject, &bytes);
    if let Some(calculated) = subject.calculated {
        let name = description.variables[calculated as usize].name;
        refused(
            &|s| {
                let x = s.real(calculated);
                s.set_real(calculated, x * (1.0 + 1e-15) + 1e-300);
            },
            &format!("the calculated parameter '{name}' does not follow from the parameters"),
        );
    }
    for v in &description.variables {
        if !matches!(v.causality, Causality::Parameter | Causality::Input) {
            continue;
        }
        // Just below the minimum and just above the maximum (a huge memory length, say).
        let below = v.min.map(|min| min - 1.0 - min.abs());
        let above = v.max.map(|max| max + 1.0 + max.abs());
        for x in [below, above].into_iter().flatten() {
            match v.kind.base_type() {
                BaseType::Real => refused(
                    &|s| {
                        s.set_real(v.value_reference, x);
                    },
                    &format!("of '{}'", v.name),
                ),
                BaseType::Integer if x.abs() < i32::MAX as f64 => refused(
                    &|s| {
                        s.set_integer(v.value_reference, x as i32);
                    },
                    &format!("'{}'", v.name),
                ),
                _ => {}
            }
        }
    }
}

/// Large numbers in messages print in exponent form: a value outside a declared range, set.
pub fn messages_print_numbers_short(subject: &Subject) {
    let bounded = subject.description.variables.iter().find(|v| {
        v.kind.base_type() == BaseType::Real
            && v.causality == Causality::Parameter
            && (v.min.is_some() || v.max.is_some())
    });
    let Some(v) = bounded else { return };
    let x = if v.min.is_some() { -1e300 } else { 1e300 };
    let s = subject.slave_in(Reached::Instantiated);
    assert_eq!(s.set_real(&[v.value_reference], &[x]), fmi2Status::Error);
    let message = s.last_message();
    assert!(message.contains(&fmi2_types::number(x)) && message.len() < 200, "'{message}'");
}

/// Loading, using and unloading the library again and again loses no memory: the library frees its
/// statics when it unloads. Run alone in its test binary, so that no other test holds the library
/// loaded or allocates meanwhile; the subject's own handle is dropped first. Returns the bytes lost per
/// cycle.
/// Asserts that 1,000 loads and unloads of the subject's library leave no memory behind. Glibc keeps some
/// freed chunks in its caches, which the count sees as in use: a fixed amount, 58 to 88 bytes per cycle
/// over 1,000 cycles for the three FMUs here. The smallest leak found, the instance registry's
/// emptied-but-allocated node left at unload, gave 396 bytes per cycle; before the library freed its
/// statics at unload, a cycle lost about 13 kB.
pub fn assert_unloading_loses_no_memory(subject: Subject) {
    let lost = load_unload_loses_no_memory(subject, 1000);
    assert!(lost < 200.0, "{lost} bytes lost per load and unload");
}

fn load_unload_loses_no_memory(subject: Subject, cycles: usize) -> f64 {
    let path = subject.binary.path.clone();
    let guid = subject.guid.clone();
    let (step, output) = (subject.step, subject.output);
    drop(subject);
    let cycle = || {
        let binary = fmi2_host::Binary::load(&path).unwrap();
        {
            let s = Slave::instantiate(&binary, "unload", &guid, None, true).unwrap();
            assert_eq!(s.setup_experiment(0.0, Some(1.0)), OK);
            assert_eq!(s.enter_initialization_mode(), OK);
            assert_eq!(s.exit_initialization_mode(), OK, "{}", s.last_message());
            assert_eq!(s.do_step(0.0, step), OK);
            assert_eq!(s.get_real(&[output], &mut [0.0]), OK);
            let mut state: fmi2FMUstate = std::ptr::null_mut();
            assert_eq!(s.get_fmu_state(&mut state), OK);
            let bytes = s.serialize(state).unwrap();
            assert_eq!(s.deserialize(&bytes, &mut state), OK);
            assert_eq!(s.free_fmu_state(&mut state), OK);
        }
        drop(binary);
        let maps = std::fs::read_to_string("/proc/self/maps").unwrap_or_default();
        assert!(!maps.contains(path.to_str().unwrap()), "the library is still mapped after its unload");
    };
    for _ in 0..3 {
        cycle();
    }
    let heap = || fmi2_host::heap_in_use().expect("the unload check reads glibc's heap counters");
    let before = heap();
    for _ in 0..cycles {
        cycle();
    }
    let after = heap();
    after.saturating_sub(before) as f64 / cycles as f64
}

/// The declared minimum and maximum of every parameter are values that work: each, with the other
/// parameters at their start values, initializes and takes a step of the subject's size.
pub fn declared_extremes_work(subject: &Subject) {
    for v in &subject.description.variables {
        if v.causality != Causality::Parameter {
            continue;
        }
        for x in [v.min, v.max].into_iter().flatten() {
            let s = subject.slave_in(Reached::Instantiated);
            assert_eq!(s.setup_experiment(0.0, Some(10.0)), OK);
            assert_eq!(s.enter_initialization_mode(), OK);
            let status = match v.kind.base_type() {
                BaseType::Real => s.set_real(&[v.value_reference], &[x]),
                BaseType::Integer => s.set_integer(&[v.value_reference], &[x as i32]),
                _ => continue,
            };
            assert_eq!(status, OK, "'{}' = {x}: {}", v.name, s.last_message());
            assert_eq!(
                s.exit_initialization_mode(),
                OK,
                "'{}' = {x} is declared but refused: {}",
                v.name,
                s.last_message()
            );
            let step = if subject.step_parameter == Some(v.value_reference) { x } else { subject.step };
            assert_eq!(
                s.do_step(0.0, step),
                OK,
                "'{}' = {x} is declared but its step fails: {}",
                v.name,
                s.last_message()
            );
            let mut y = [0.0];
            assert_eq!(s.get_real(&[subject.output], &mut y), OK);
            assert!(y[0].is_finite(), "'{}' = {x}", v.name);
        }
    }
}

/// A state's input derivatives: a non-finite one is refused, and a finite one is taken exactly when the
/// FMU interpolates inputs.
fn input_slopes_in_state(subject: &Subject, bytes: &[u8]) {
    let description = subject.description;
    let (input, _) = subject.input;
    if description.variables[input as usize].causality != Causality::Input {
        return; // An FMU without inputs (the excitation) keeps no input derivatives.
    }
    let input_name = description.variables[input as usize].name;
    let slope_refused = format!("'{input_name}' holds an input derivative");
    let mut nan = StateBytes::open(description, bytes);
    nan.set_input_slope(input, f64::NAN);
    let (status, message) = restore(subject, &nan.seal());
    assert_eq!(status, fmi2Status::Error, "a NaN input derivative must be refused");
    assert!(message.contains(&slope_refused), "'{message}'");
    let with_slope = {
        let mut state = StateBytes::open(description, bytes);
        state.set_input_slope(input, 2.5);
        restore(subject, &state.seal())
    };
    if description.info.capabilities.can_interpolate_inputs {
        assert_eq!(with_slope.0, OK, "a pending input derivative is part of a state: {}", with_slope.1);
    } else {
        assert_eq!(with_slope.0, fmi2Status::Error, "an FMU that does not interpolate holds no input derivative");
        assert!(with_slope.1.contains(&slope_refused), "'{}'", with_slope.1);
    }
}
