//! Property-based tests: random sequences of FMI calls with random arguments, through the C ABI, checked
//! against the standard's state machine written out here (not the framework's table).
//!
//! Invariants: every call returns (a watchdog fails a hang); the status is OK, Discard or Error (or Warning, with a message, from a step that was done), and
//! Error exactly where the state machine refuses the call or the FMU names a reason; after Error only
//! the calls allowed in Error succeed; no Real read with OK is NaN or infinite.

use crate::Subject;
use crate::hardening::{HANG, StateBytes, returns_within};
use fmi2_host::Slave;
use fmi2_types::*;
use model_description::BaseType;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRng, TestRunner};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Machine {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

use Machine::*;

/// A value of the kinds that break code: non-finite, huge, tiny, zero, signed zero, or ordinary.
fn real() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(1e300),
        Just(-1e300),
        Just(1e-300),
        Just(1e50),
        Just(5e-324),
        -10.0..10.0f64,
        0.0..3.0f64,
    ]
}

fn step() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(1e-4),
        Just(1e-4),
        Just(1e-3),
        Just(0.0),
        Just(-1e-4),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e-14),
        Just(1.0),
        Just(1e10),
        1e-6..1e-2f64,
    ]
}

#[derive(Clone, Debug)]
enum Call {
    /// Setup from 0 without a stop time, enter and exit initialization mode.
    Initialize,
    Setup {
        start: f64,
        stop: Option<f64>,
    },
    EnterInitialization,
    ExitInitialization,
    /// From the current time, from another point, or from a random one.
    DoStep {
        from: Point,
        step: f64,
    },
    SetReal {
        variable: usize,
        value: f64,
    },
    SetInteger {
        variable: usize,
        value: i32,
    },
    SetBoolean {
        variable: usize,
        value: bool,
    },
    GetReals,
    GetIntegers,
    Terminate,
    Reset,
    Logging {
        on: bool,
        events_only: bool,
    },
    GetState,
    SetState {
        index: usize,
    },
    FreeState {
        index: usize,
    },
    /// Serialize a held state and read it back, possibly with one byte changed and the checksum
    /// recomputed, or read bytes of another instance or another FMU.
    RoundTrip {
        index: usize,
        source: Source,
    },
    Statuses,
}

#[derive(Clone, Copy, Debug)]
enum Point {
    Current,
    Zero,
    Ahead,
}

#[derive(Clone, Debug)]
enum Source {
    Own,
    Mutated { offset: usize, byte: u8 },
    Foreign { index: usize },
}

/// Calls weighted so that sequences get past their first error often enough: ordinary steps and reads
/// are frequent, the calls that end a run rare.
fn call(variables: usize) -> impl Strategy<Value = Call> {
    let index = 0..variables + 1;
    let ordinary_step = prop_oneof![4 => Just(1e-4), 1 => 1e-5..1e-3f64];
    prop_oneof![
        4 => Just(Call::Initialize),
        1 => (real(), proptest::option::of(real())).prop_map(|(start, stop)| Call::Setup { start, stop }),
        1 => Just(Call::EnterInitialization),
        1 => Just(Call::ExitInitialization),
        12 => ordinary_step.prop_map(|step| Call::DoStep { from: Point::Current, step }),
        2 => (prop_oneof![Just(Point::Current), Just(Point::Zero), Just(Point::Ahead)], step())
            .prop_map(|(from, step)| Call::DoStep { from, step }),
        2 => (index.clone(), real()).prop_map(|(variable, value)| Call::SetReal { variable, value }),
        1 => (index.clone(), prop_oneof![Just(i32::MIN), Just(i32::MAX), Just(0), -3..10i32, Just(1_000_000_000)])
            .prop_map(|(variable, value)| Call::SetInteger { variable, value }),
        1 => (index, any::<bool>()).prop_map(|(variable, value)| Call::SetBoolean { variable, value }),
        4 => Just(Call::GetReals),
        1 => Just(Call::GetIntegers),
        1 => Just(Call::Terminate),
        4 => Just(Call::Reset),
        1 => (any::<bool>(), any::<bool>()).prop_map(|(on, events_only)| Call::Logging { on, events_only }),
        2 => Just(Call::GetState),
        2 => (0..4usize).prop_map(|index| Call::SetState { index }),
        1 => (0..4usize).prop_map(|index| Call::FreeState { index }),
        2 => (
            0..4usize,
            prop_oneof![
                Just(Source::Own),
                (any::<usize>(), any::<u8>()).prop_map(|(offset, byte)| Source::Mutated { offset, byte }),
                (0..8usize).prop_map(|index| Source::Foreign { index }),
            ]
        )
            .prop_map(|(index, source)| Call::RoundTrip { index, source }),
        1 => Just(Call::Statuses),
    ]
}

/// What the standard allows in each state (FMI 2.0.4, section 4.2.4), for the calls above.
fn allowed(call: &Call, state: Machine) -> bool {
    match call {
        Call::Initialize | Call::Setup { .. } | Call::EnterInitialization => state == Instantiated,
        Call::ExitInitialization => state == InitializationMode,
        Call::DoStep { .. } => state == StepComplete,
        Call::SetReal { .. } | Call::SetInteger { .. } | Call::SetBoolean { .. } => {
            matches!(state, Instantiated | InitializationMode | StepComplete)
        }
        Call::GetReals | Call::GetIntegers => state != Instantiated,
        Call::Terminate => matches!(state, StepComplete | StepFailed),
        // Allowed in every state but Fatal, which no call here reaches.
        Call::Reset
        | Call::Logging { .. }
        | Call::GetState
        | Call::SetState { .. }
        | Call::FreeState { .. }
        | Call::RoundTrip { .. } => true,
        Call::Statuses => matches!(state, StepComplete | StepFailed | Terminated),
    }
}

/// What the sequences reached, so that a test can tell they got past the first calls.
#[derive(Default, Debug)]
pub struct Coverage {
    pub steps: usize,
    pub discarded_steps: usize,
    pub restores: usize,
    pub errors: usize,
}

struct Run<'a> {
    coverage: Coverage,
    subject: &'a Subject,
    foreign: &'a [Vec<u8>],
    slave: Slave,
    /// The modelled state; None after restoring bytes whose state is not known (another instance's, or
    /// changed ones), until a reset.
    machine: Option<Machine>,
    time: f64,
    states: Vec<fmi2FMUstate>,
    /// The machine state and time each held FMU state was taken in.
    taken: Vec<(Option<Machine>, f64)>,
}

fn fail(message: String) -> TestCaseError {
    TestCaseError::fail(message)
}

impl Run<'_> {
    fn new<'a>(subject: &'a Subject, foreign: &'a [Vec<u8>]) -> Run<'a> {
        Run {
            coverage: Coverage::default(),
            subject,
            foreign,
            slave: subject.slave(),
            machine: Some(Instantiated),
            time: 0.0,
            states: Vec::new(),
            taken: Vec::new(),
        }
    }

    fn vr_of(&self, variable: usize) -> u32 {
        variable as u32
    }

    fn variables_of(&self, base: BaseType) -> Vec<u32> {
        let d = self.subject.description;
        d.variables.iter().filter(|v| v.kind.base_type() == base).map(|v| v.value_reference).collect()
    }

    /// Performs the call, returns its status and updates the modelled state for a success.
    fn perform(&mut self, c: &Call) -> Result<fmi2Status, TestCaseError> {
        let s = &self.slave;
        let status = match c {
            Call::Initialize => unreachable!("apply splits it"),
            Call::Setup { start, stop } => {
                let status = s.setup_experiment(*start, *stop);
                if status == fmi2Status::OK {
                    self.time = *start;
                }
                status
            }
            Call::EnterInitialization => s.enter_initialization_mode(),
            Call::ExitInitialization => s.exit_initialization_mode(),
            Call::DoStep { from, step } => {
                let point = match from {
                    Point::Current => self.time,
                    Point::Zero => 0.0,
                    Point::Ahead => self.time + 1.0,
                };
                let status = s.do_step(point, *step);
                // Warning: the step was done, with something for the master to know.
                if matches!(status, fmi2Status::OK | fmi2Status::Warning) {
                    self.time = point + step;
                }
                status
            }
            Call::SetReal { variable, value } => s.set_real(&[self.vr_of(*variable)], &[*value]),
            Call::SetInteger { variable, value } => s.set_integer(&[self.vr_of(*variable)], &[*value]),
            Call::SetBoolean { variable, value } => s.set_boolean(&[self.vr_of(*variable)], &[*value as i32]),
            Call::GetReals => {
                let vrs = self.variables_of(BaseType::Real);
                let mut out = vec![0.0; vrs.len()];
                let status = s.get_real(&vrs, &mut out);
                if status == fmi2Status::OK
                    && let Some((vr, x)) = vrs.iter().zip(&out).find(|(_, x)| !x.is_finite())
                {
                    return Err(fail(format!("value reference {vr} reads {x} with status OK")));
                }
                status
            }
            Call::GetIntegers => {
                let vrs = self.variables_of(BaseType::Integer);
                let mut out = vec![0; vrs.len()];
                s.get_integer(&vrs, &mut out)
            }
            Call::Terminate => s.terminate(),
            Call::Reset => s.reset(),
            Call::Logging { on, events_only } => {
                let name = std::ffi::CString::new("logEvents").unwrap();
                let n = *events_only as usize;
                unsafe { (s.f().set_debug_logging)(s.component, *on as fmi2Boolean, n, &name.as_ptr()) }
            }
            Call::GetState => {
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                let status = s.get_fmu_state(&mut state);
                if status == fmi2Status::OK {
                    self.states.push(state);
                    self.taken.push((self.machine, self.time));
                }
                status
            }
            Call::SetState { index } => match self.states.get(*index) {
                Some(&state) => {
                    let status = s.set_fmu_state(state);
                    if status == fmi2Status::OK {
                        (self.machine, self.time) = self.taken[*index];
                        return Ok(status);
                    }
                    status
                }
                None => return Ok(fmi2Status::OK),
            },
            Call::FreeState { index } => {
                if *index >= self.states.len() {
                    return Ok(fmi2Status::OK);
                }
                let mut state = self.states.remove(*index);
                self.taken.remove(*index);
                s.free_fmu_state(&mut state)
            }
            Call::RoundTrip { index, source } => {
                let held = self.states.get(*index).copied();
                let bytes = match (source, held) {
                    (Source::Foreign { index }, _) if !self.foreign.is_empty() => {
                        self.foreign[index % self.foreign.len()].clone()
                    }
                    (Source::Foreign { .. }, _) | (_, None) => return Ok(fmi2Status::OK),
                    (_, Some(state)) => match s.serialize(state) {
                        Ok(bytes) => bytes,
                        Err(status) => return Ok(status),
                    },
                };
                let bytes = match source {
                    Source::Mutated { offset, byte } => {
                        let mut state = StateBytes::open(self.subject.description, &bytes);
                        let model = state.model_state();
                        if !model.is_empty() {
                            let at = offset % model.len();
                            model[at] = *byte;
                        }
                        state.seal()
                    }
                    _ => bytes,
                };
                let mut state: fmi2FMUstate = std::ptr::null_mut();
                let status = s.deserialize(&bytes, &mut state);
                if status != fmi2Status::OK {
                    return Ok(status);
                }
                let restored = s.set_fmu_state(state);
                if s.free_fmu_state(&mut state) != fmi2Status::OK || restored != fmi2Status::OK {
                    return Err(fail(format!("a state read back could not be set or freed: {}", s.last_message())));
                }
                let known = match source {
                    Source::Own => self.taken[*index],
                    _ => (None, self.time),
                };
                (self.machine, self.time) = known;
                return Ok(fmi2Status::OK);
            }
            Call::Statuses => unsafe {
                let f = s.f();
                let mut status = fmi2Status::OK;
                let mut real = 0.0;
                let mut boolean = 0;
                let mut integer = 0;
                let mut text: fmi2String = std::ptr::null();
                let first = (f.get_status)(s.component, FMI2_DO_STEP_STATUS, &mut status);
                if first != fmi2Status::OK {
                    return Ok(first);
                }
                let answers = [
                    first,
                    (f.get_real_status)(s.component, FMI2_LAST_SUCCESSFUL_TIME, &mut real),
                    (f.get_boolean_status)(s.component, FMI2_TERMINATED, &mut boolean),
                ];
                for discarded in [
                    (f.get_integer_status)(s.component, FMI2_DO_STEP_STATUS, &mut integer),
                    (f.get_string_status)(s.component, FMI2_PENDING_STATUS, &mut text),
                ] {
                    if discarded != fmi2Status::Discard {
                        return Err(fail(format!("a status without an answer gave {discarded:?}, not Discard")));
                    }
                }
                if answers.iter().any(|&a| a != fmi2Status::OK) {
                    return Err(fail(format!("status queries answered {answers:?}")));
                }
                fmi2Status::OK
            },
        };
        Ok(status)
    }

    fn apply(&mut self, c: &Call) -> Result<(), TestCaseError> {
        if let Call::Initialize = c {
            for part in [Call::Setup { start: 0.0, stop: None }, Call::EnterInitialization, Call::ExitInitialization] {
                self.apply(&part)?;
            }
            return Ok(());
        }
        let before = self.machine;
        let status = self.perform(c)?;
        let message = self.slave.last_message();
        let counted = &mut self.coverage;
        match (c, status) {
            (Call::DoStep { .. }, fmi2Status::OK | fmi2Status::Warning) => counted.steps += 1,
            (Call::DoStep { .. }, fmi2Status::Discard) => counted.discarded_steps += 1,
            (Call::RoundTrip { .. } | Call::SetState { .. }, fmi2Status::OK) => counted.restores += 1,
            (_, fmi2Status::Error) => counted.errors += 1,
            _ => {}
        }
        if !matches!(status, fmi2Status::OK | fmi2Status::Discard | fmi2Status::Error) {
            // A step may be done with a warning (the controller's first coarse step), and says why.
            if !(status == fmi2Status::Warning && matches!(c, Call::DoStep { .. }) && !message.is_empty()) {
                return Err(fail(format!("{c:?} in {before:?} returned {status:?}")));
            }
        }
        if status == fmi2Status::Error && message.is_empty() {
            return Err(fail(format!("{c:?} in {before:?} returned Error without a message")));
        }
        if status == fmi2Status::Discard && !matches!(c, Call::DoStep { .. } | Call::Statuses) {
            return Err(fail(format!("{c:?} returned Discard")));
        }
        if matches!(c, Call::RoundTrip { .. } | Call::SetState { .. }) && status == fmi2Status::OK {
            return Ok(());
        }
        let Some(state) = before else {
            if matches!(c, Call::Reset) && status == fmi2Status::OK {
                self.machine = Some(Instantiated);
                self.time = 0.0;
            }
            return Ok(());
        };
        if !allowed(c, state) {
            if status != fmi2Status::Error {
                return Err(fail(format!("{c:?} is not allowed in {state:?} but returned {status:?}")));
            }
            self.machine = Some(Error);
            return Ok(());
        }
        self.machine = Some(match status {
            fmi2Status::Error => Error,
            fmi2Status::Discard => StepFailed,
            _ => match c {
                Call::EnterInitialization => InitializationMode,
                Call::ExitInitialization => StepComplete,
                Call::Terminate => Terminated,
                Call::Reset => {
                    self.time = 0.0;
                    Instantiated
                }
                _ => state,
            },
        });
        Ok(())
    }
}

/// Runs `cases` random sequences of up to 40 calls on fresh instances of the subject; returns what they
/// reached.
pub fn random_call_sequences(subject: Subject, foreign: Vec<Vec<u8>>, cases: u32) -> Coverage {
    returns_within(HANG * 4, "the random call sequences", move || {
        let total = std::cell::RefCell::new(Coverage::default());
        let variables = subject.description.variables.len();
        // A fixed seed: the same sequences on every run, so that a failure in CI repeats here.
        let config = Config { cases, failure_persistence: None, ..Config::default() };
        let rng = TestRng::deterministic_rng(config.rng_algorithm);
        let mut runner = TestRunner::new_with_rng(config, rng);
        let sequences = (any::<bool>(), proptest::collection::vec(call(variables), 1..40));
        let outcome = runner.run(&sequences, |(initialized, calls)| {
            let mut run = Run::new(&subject, &foreign);
            // Half the sequences start from an initialized instance, so that they get past initialization.
            let prefix = [Call::Setup { start: 0.0, stop: None }, Call::EnterInitialization, Call::ExitInitialization];
            for c in prefix.iter().filter(|_| initialized).chain(&calls) {
                run.apply(c)?;
            }
            for mut state in std::mem::take(&mut run.states) {
                run.slave.free_fmu_state(&mut state);
            }
            let mut sum = total.borrow_mut();
            sum.steps += run.coverage.steps;
            sum.discarded_steps += run.coverage.discarded_steps;
            sum.restores += run.coverage.restores;
            sum.errors += run.coverage.errors;
            Ok(())
        });
        if let Err(failure) = outcome {
            panic!("{failure}");
        }
        total.into_inner()
    })
}
