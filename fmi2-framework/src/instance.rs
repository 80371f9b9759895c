//! One FMU instance in safe Rust: the state machine, the argument checks and the FMU state, with the C
//! pointers already turned into slices by `ffi`.

use crate::logger::Logger;
use crate::model::{Context, Failure, Model, Phase, StateContext, Values};
use crate::snapshot::{self, StateReader, StateWriter};
use crate::state::{Face, Interface, State};
use crate::types::{fmi2Status, number};
use model_description::{BaseType, Causality, Kind, ModelDescription, Variability, Variable};
use std::any::TypeId;
use std::collections::HashSet;
use std::ffi::CString;

mod derivatives;
mod model_exchange;
pub use model_exchange::EventInfo;

/// What the framework itself keeps of an instance besides values and model.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Core {
    pub state: State,
    pub interface: Interface,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub time: f64,
    pub last_successful_time: f64,
    pub last_step_status: fmi2Status,
    /// An input or parameter changed since the model last computed its outputs.
    pub stale: bool,
}

impl Core {
    fn new(interface: Interface) -> Self {
        Core {
            state: State::Instantiated,
            interface,
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            last_successful_time: 0.0,
            last_step_status: fmi2Status::OK,
            stale: true,
        }
    }

    fn write(&self, w: &mut StateWriter) {
        w.u8(self.state as u8);
        w.u8(self.interface as u8);
        w.f64(self.start_time);
        w.bool(self.stop_time.is_some());
        w.f64(self.stop_time.unwrap_or(0.0));
        w.f64(self.time);
        w.f64(self.last_successful_time);
        w.u8(self.last_step_status as u8);
    }

    fn read(r: &mut StateReader) -> Result<Self, String> {
        let code = r.u8()?;
        let state = State::from_code(code).ok_or(format!("unknown instance state code {code}"))?;
        let interface = match r.u8()? {
            0 => Interface::ModelExchange,
            1 => Interface::CoSimulation,
            other => return Err(format!("unknown interface code {other}")),
        };
        // Event Mode is also co-simulation's, in FMI 3 with eventModeUsed (checked where it is restored).
        let only_in = match state {
            State::StepComplete | State::StepFailed => Some(Interface::CoSimulation),
            State::ContinuousTimeMode => Some(Interface::ModelExchange),
            _ => None,
        };
        if only_in.is_some_and(|i| i != interface) {
            return Err(format!("state {} does not exist in {}", state.name(), interface.name()));
        }
        let start_time = r.f64()?;
        let stop_defined = r.bool()?;
        let stop = r.f64()?;
        let time = r.f64()?;
        let last_successful_time = r.f64()?;
        let last_step_status = match r.u8()? {
            0 => fmi2Status::OK,
            2 => fmi2Status::Discard,
            other => return Err(format!("step status code {other} is not one a step leaves behind")),
        };
        if state == State::Fatal {
            return Err("the state machine state Fatal is not one an FMU state is taken in".into());
        }
        for (name, t) in [
            ("start time", start_time),
            ("time", time),
            ("stop time", stop),
            ("last successful time", last_successful_time),
        ] {
            if !t.is_finite() {
                return Err(format!("{name} {} is not finite", number(t)));
            }
        }
        let tolerance = time_tolerance(time, 0.0);
        if time < start_time - tolerance
            || last_successful_time < start_time - tolerance
            || last_successful_time > time + tolerance
        {
            return Err(format!(
                "times out of order: start {}, last successful {}, current {}",
                number(start_time),
                number(last_successful_time),
                number(time)
            ));
        }
        // A Model Exchange solver may have evaluated the model past the stop time.
        let past_stop = interface == Interface::CoSimulation && time > stop + time_tolerance(stop, 0.0);
        if stop_defined && (stop < start_time || past_stop) {
            return Err(format!(
                "stop time {} is before the start {} or the current time {}",
                number(stop),
                number(start_time),
                number(time)
            ));
        }
        Ok(Core {
            state,
            interface,
            start_time,
            stop_time: stop_defined.then_some(stop),
            time,
            last_successful_time,
            last_step_status,
            stale: true,
        })
    }
}

/// A saved FMU state, handed to the master as an opaque pointer.
#[derive(Clone)]
pub struct Snapshot<M: Model> {
    core: Core,
    values: Values,
    model: M,
}

/// `repr(C)` with its model's type first, whatever the model: the registry's one-load check
/// (`library::is_registered`) reads the type of a registered component without knowing its model.
#[repr(C)]
pub struct Instance<M: Model> {
    pub(crate) model_type: TypeId,
    pub(crate) logger: Logger,
    pub(crate) core: Core,
    values: Values,
    model: M,
    /// The FMU states this instance handed out and has not freed: a pointer not in here is refused.
    pub(crate) fmu_states: HashSet<usize>,
    pub resource_location: Option<String>,
    /// The C face it was made through; the other face's functions refuse it.
    pub(crate) face: Face,
    /// FMI 3 co-simulation: the master handles events in Event Mode (eventModeUsed), and lets a step
    /// return before its end (earlyReturnAllowed).
    pub(crate) event_mode_used: bool,
    pub(crate) early_return_allowed: bool,
    /// Some Real input carries a non-zero slope for the coming step: only then does a step look at them.
    pub(crate) slopes_pending: bool,
    /// The description's facts the hot calls check, by value reference.
    access: Access,
}

/// What a get or set of Reals checks, as flat arrays by value reference, so that the calls a master
/// makes at every step find their answer in one look-up; anything else takes the full checks, which
/// say what is wrong.
struct Access {
    base: Box<[BaseType]>,
    /// [min, max] of a Real input (settable in every state), within the finite numbers; an empty range
    /// (NaN) for every other variable.
    input_range: Box<[(f64, f64)]>,
}

impl Access {
    fn of(description: &ModelDescription) -> Access {
        let variables = &description.variables;
        Access {
            base: variables.iter().map(|v| v.kind.base_type()).collect(),
            input_range: variables
                .iter()
                .map(|v| match (v.kind.base_type(), v.causality) {
                    (BaseType::Real, Causality::Input) => {
                        (v.min.unwrap_or(f64::MIN).max(f64::MIN), v.max.unwrap_or(f64::MAX).min(f64::MAX))
                    }
                    _ => (f64::NAN, f64::NAN),
                })
                .collect(),
        }
    }

    /// Every value reference is of this type.
    #[inline]
    fn all_of(&self, base: BaseType, vrs: &[u32]) -> bool {
        vrs.iter().all(|&vr| self.base.get(vr as usize) == Some(&base))
    }

    /// Every value reference is a Real input and its value finite and within its range.
    #[inline]
    fn settable_inputs(&self, vrs: &[u32], xs: &[f64]) -> bool {
        vrs.iter()
            .zip(xs)
            .all(|(&vr, &x)| self.input_range.get(vr as usize).is_some_and(|&(lo, hi)| x >= lo && x <= hi))
    }
}

/// How an FMI 3 step ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepEnd {
    /// The time reached: the step's end, or the model's event instant before it.
    pub time: f64,
    pub early_return: bool,
    /// The time reached is one of the model's event instants and the master uses Event Mode.
    pub event_handling_needed: bool,
}

impl<M: Model> Drop for Instance<M> {
    fn drop(&mut self) {
        crate::library::instance_dropped();
    }
}

/// How far a communication point may be from the instance's time and still be taken as the same point:
/// masters send points such as `0.30000000000000004`.
pub fn time_tolerance(t: f64, step: f64) -> f64 {
    // Comparisons where f64::max and min would test for NaN apart: a NaN falls to the other side alike.
    let scale = if t.abs() > 1.0 { t.abs() } else { 1.0 };
    let by_step = 1e-6 * step.abs();
    let tolerance = if by_step < 1e-9 * scale { by_step } else { 1e-9 * scale };
    let floor = 64.0 * f64::EPSILON * scale;
    if tolerance > floor { tolerance } else { floor }
}

fn type_name(kind: &Kind) -> &'static str {
    match kind {
        Kind::Enumeration(_) => "Enumeration",
        other => other.base_type().as_str(),
    }
}

impl<M: Model> Instance<M> {
    pub fn new(logger: Logger, resource_location: Option<String>, interface: Interface) -> Self {
        let values = Values::from_start(M::description());
        let model = M::new(&values);
        crate::library::instance_created();
        Instance {
            model_type: TypeId::of::<M>(),
            logger,
            core: Core::new(interface),
            values,
            model,
            fmu_states: HashSet::new(),
            resource_location,
            face: Face::Fmi2,
            event_mode_used: false,
            early_return_allowed: false,
            slopes_pending: false,
            access: Access::of(M::description()),
        }
    }

    pub fn interface(&self) -> Interface {
        self.core.interface
    }

    /// FMI 3 co-simulation as a master in this process asks for it (`earlyReturnAllowed`): steps end at
    /// the model's event instants (see `do_step_until_event`).
    pub fn allow_early_return(&mut self, allowed: bool) {
        self.early_return_allowed = allowed;
    }

    /// FMI 3 co-simulation with `eventModeUsed`: the master handles events in Event Mode.
    pub fn use_event_mode(&mut self, used: bool) {
        self.event_mode_used = used;
    }

    pub fn state(&self) -> State {
        self.core.state
    }

    pub fn time(&self) -> f64 {
        self.core.time
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<(), Failure> {
        if !start.is_finite() {
            return Err(Failure::error(format!("start time {} is not finite", number(start))));
        }
        if let Some(tol) = tolerance
            && !(tol.is_finite() && tol > 0.0)
        {
            return Err(Failure::error(format!("tolerance {} is not a positive finite number", number(tol))));
        }
        if let Some(stop) = stop
            && (!stop.is_finite() || stop < start)
        {
            return Err(Failure::error(format!(
                "stop time {} is not a finite time at or after the start time {}",
                number(stop),
                number(start)
            )));
        }
        self.core.start_time = start;
        self.core.stop_time = stop;
        self.core.time = start;
        self.core.last_successful_time = start;
        self.core.stale = true;
        Ok(())
    }

    pub fn enter_initialization(&mut self) -> Result<(), Failure> {
        self.core.state = State::InitializationMode;
        self.core.stale = true;
        Ok(())
    }

    pub fn exit_initialization(&mut self) -> Result<(), Failure> {
        self.core.stale = true;
        self.refresh()?;
        self.core.state = match self.core.interface {
            Interface::CoSimulation if self.event_mode_used => State::EventMode,
            Interface::CoSimulation => State::StepComplete,
            Interface::ModelExchange => State::EventMode,
        };
        self.core.stale = true;
        self.logger.event(&format!("initialized at t = {}", number(self.core.time)));
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), Failure> {
        self.core.state = State::Terminated;
        Ok(())
    }

    pub fn reset(&mut self) -> Result<(), Failure> {
        let generation = self.values.parameter_generation + 1;
        self.values = Values::from_start(M::description());
        self.values.parameter_generation = generation;
        self.model = M::new(&self.values);
        self.core = Core::new(self.core.interface);
        self.slopes_pending = false;
        Ok(())
    }

    /// Lets the model compute what follows from changed knowns before anything is read.
    fn refresh(&mut self) -> Result<(), Failure> {
        if !self.core.stale {
            return Ok(());
        }
        let phase = match self.core.state {
            State::Instantiated | State::InitializationMode => Phase::Initialization,
            State::StepComplete | State::EventMode | State::ContinuousTimeMode => Phase::Simulation,
            _ => return Ok(()),
        };
        let mut ctx = Context {
            values: &mut self.values,
            time: self.core.time,
            start_time: self.core.start_time,
            stop_time: self.core.stop_time,
            logger: &self.logger,
        };
        self.model.calculate(&mut ctx, phase)?;
        self.core.stale = false;
        Ok(())
    }

    fn variable(&self, vr: u32, base: BaseType) -> Result<&'static Variable, Failure> {
        let description = M::description();
        let v = description.variable(vr).ok_or_else(|| {
            Failure::error(format!(
                "unknown value reference {vr} ({} has value references 0 to {})",
                description.info.model_identifier,
                description.variables.len() - 1
            ))
        })?;
        if v.kind.base_type() != base {
            return Err(Failure::error(format!(
                "value reference {vr} is '{}', of type {}, not {}",
                v.name,
                type_name(&v.kind),
                base.as_str()
            )));
        }
        Ok(v)
    }

    /// Reads values after the model has brought its outputs up to date.
    pub fn get<T: Copy>(
        &mut self,
        base: BaseType,
        vrs: &[u32],
        out: &mut [T],
        pick: impl Fn(&Values, usize) -> T,
    ) -> Result<(), Failure> {
        if !self.access.all_of(base, vrs) {
            for &vr in vrs {
                self.variable(vr, base)?;
            }
        }
        self.copy_refreshed(vrs, out, pick)
    }

    /// `get` once its references are known to be of its type: the model computes what is stale, then
    /// the values are copied.
    #[inline]
    fn copy_refreshed<T: Copy>(
        &mut self,
        vrs: &[u32],
        out: &mut [T],
        pick: impl Fn(&Values, usize) -> T,
    ) -> Result<(), Failure> {
        self.refresh()?;
        for (slot, &vr) in out.iter_mut().zip(vrs) {
            *slot = pick(&self.values, vr as usize);
        }
        Ok(())
    }

    pub fn string_pointers(&mut self, vrs: &[u32], out: &mut [*const std::ffi::c_char]) -> Result<(), Failure> {
        self.get(BaseType::String, vrs, out, |v, i| v.strings[i].as_ptr())
    }

    fn check_settable(&self, v: &Variable) -> Result<(), Failure> {
        let state = self.core.state;
        let refuse = |why: &str| {
            Err(Failure::error(format!(
                "'{}' ({} {}) cannot be set {why}",
                v.name,
                v.variability.as_str(),
                v.causality.as_str()
            )))
        };
        match v.causality {
            Causality::Input => Ok(()),
            Causality::Parameter => match v.variability {
                Variability::Tunable if state == State::ContinuousTimeMode => {
                    refuse("in ContinuousTimeMode: tunable parameters change at events (fmi2EnterEventMode first)")
                }
                Variability::Tunable => Ok(()),
                Variability::Fixed if matches!(state, State::Instantiated | State::InitializationMode) => Ok(()),
                _ => refuse(&format!("in state {}: it is fixed once initialization ends", state.name())),
            },
            Causality::CalculatedParameter | Causality::Output | Causality::Local => {
                refuse("at all: the FMU computes it")
            }
        }
    }

    fn note_parameters(&mut self, vrs: &[u32]) {
        let description = M::description();
        if vrs.iter().any(|&vr| description.variables[vr as usize].causality == Causality::Parameter) {
            self.values.parameter_generation += 1;
        }
    }

    fn check_bounds(v: &Variable, x: f64) -> Result<(), Failure> {
        if v.min.is_some_and(|min| x < min) || v.max.is_some_and(|max| x > max) {
            return Err(Failure::error(format!(
                "{} is outside the range [{}, {}] of '{}'",
                number(x),
                v.min.map_or("-inf".into(), number),
                v.max.map_or("inf".into(), number),
                v.name
            )));
        }
        Ok(())
    }

    /// An integer within the declared range and, for an enumeration, one of its items: what a call may
    /// set and a restored state may hold.
    fn check_integer(v: &Variable, k: i32) -> Result<(), Failure> {
        Self::check_bounds(v, k as f64)?;
        if let Kind::Enumeration(t) = v.kind
            && !t.items.iter().any(|item| item.value == k)
        {
            let items: Vec<String> = t.items.iter().map(|i| format!("{} = {}", i.value, i.name)).collect();
            return Err(Failure::error(format!("{k} is no item of '{}' ({})", v.name, items.join(", "))));
        }
        Ok(())
    }

    /// Checks every value before any is taken, so that a refused call changes nothing.
    pub fn set_reals(&mut self, vrs: &[u32], xs: &[f64]) -> Result<(), Failure> {
        if self.set_real_inputs(vrs, xs) {
            return Ok(());
        }
        for (&vr, &x) in vrs.iter().zip(xs) {
            let v = self.variable(vr, BaseType::Real)?;
            self.check_settable(v)?;
            if !x.is_finite() {
                return Err(Failure::error(format!("'{}' cannot take the non-finite value {x}", v.name)));
            }
            Self::check_bounds(v, x)?;
        }
        for (&vr, &x) in vrs.iter().zip(xs) {
            self.values.reals[vr as usize] = x;
        }
        self.note_parameters(vrs);
        self.core.stale = true;
        Ok(())
    }

    /// Real inputs, each finite and within its range, what a master sets at every step: taken with one
    /// look-up each, and nothing else can go wrong. False, with nothing taken, where `set_reals` must check
    /// one by one; inputs are settable in every state that allows setting.
    #[inline]
    pub(crate) fn set_real_inputs(&mut self, vrs: &[u32], xs: &[f64]) -> bool {
        if !self.access.settable_inputs(vrs, xs) {
            return false;
        }
        for (&vr, &x) in vrs.iter().zip(xs) {
            // The table has a slot for every reference settable_inputs found in it.
            if let Some(slot) = self.values.reals.get_mut(vr as usize) {
                *slot = x;
            }
        }
        self.core.stale = true;
        true
    }

    /// Every value reference is of a Real variable of the table.
    #[inline]
    pub(crate) fn all_reals(&self, vrs: &[u32]) -> bool {
        self.access.all_of(BaseType::Real, vrs)
    }

    /// `get` of Reals of the table, their references already checked (`all_reals`).
    #[inline]
    pub(crate) fn get_table_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), Failure> {
        self.copy_refreshed(vrs, out, |v, i| v.reals[i])
    }

    /// Real values already computed (none stale), copied out with no model code run: what a master gets
    /// at every step, with nothing that can go wrong. False, with `out` perhaps partly written, where `get`
    /// must run (a value to compute, a reference that is no Real).
    #[inline]
    pub(crate) fn copy_computed_reals(&self, vrs: &[u32], out: &mut [f64]) -> bool {
        if self.core.stale {
            return false;
        }
        // One pass: a reference that is no Real ends it, and the whole way then says so.
        for (slot, &vr) in out.iter_mut().zip(vrs) {
            match (self.access.base.get(vr as usize), self.values.reals.get(vr as usize)) {
                (Some(BaseType::Real), Some(&x)) => *slot = x,
                _ => return false,
            }
        }
        true
    }

    pub fn set_integers(&mut self, vrs: &[u32], ks: &[i32]) -> Result<(), Failure> {
        for (&vr, &k) in vrs.iter().zip(ks) {
            let v = self.variable(vr, BaseType::Integer)?;
            self.check_settable(v)?;
            Self::check_integer(v, k)?;
        }
        for (&vr, &k) in vrs.iter().zip(ks) {
            self.values.integers[vr as usize] = k;
        }
        self.note_parameters(vrs);
        self.core.stale = true;
        Ok(())
    }

    pub fn set_booleans(&mut self, vrs: &[u32], bs: &[bool]) -> Result<(), Failure> {
        for &vr in vrs {
            let v = self.variable(vr, BaseType::Boolean)?;
            self.check_settable(v)?;
        }
        for (&vr, &b) in vrs.iter().zip(bs) {
            self.values.booleans[vr as usize] = b;
        }
        self.note_parameters(vrs);
        self.core.stale = true;
        Ok(())
    }

    pub fn set_strings(&mut self, vrs: &[u32], texts: Vec<CString>) -> Result<(), Failure> {
        for &vr in vrs {
            let v = self.variable(vr, BaseType::String)?;
            self.check_settable(v)?;
        }
        for (&vr, text) in vrs.iter().zip(texts) {
            self.values.strings[vr as usize] = text;
        }
        self.note_parameters(vrs);
        self.core.stale = true;
        Ok(())
    }

    #[inline]
    pub fn do_step(&mut self, current: f64, step: f64) -> Result<(), Failure> {
        // A positive step below infinity: no NaN passes a comparison.
        if !(current.is_finite() && step > 0.0 && step <= f64::MAX) {
            return Err(Failure::error(format!(
                "communication point {} and step {}: the point must be finite and the step positive and finite",
                number(current),
                number(step)
            )));
        }
        let time = self.core.time;
        // The tolerances only where the times are not the same or the step ends past the stop time.
        if current != time && (current - time).abs() > time_tolerance(time, step) {
            return Err(Failure::error(format!(
                "communication point {} is not where the last step ended ({})",
                number(current),
                number(time)
            )));
        }
        if let Some(stop) = self.core.stop_time
            && current + step > stop
            && current + step > stop + time_tolerance(stop, step)
        {
            return Err(Failure::error(format!(
                "the step from {} by {} ends at {} past the stop time {}",
                number(current),
                number(step),
                number(current + step),
                number(stop)
            )));
        }
        if M::STEP_READS_CALCULATED {
            self.refresh()?;
        }
        let checked = if self.slopes_pending { self.check_interpolated_inputs(step) } else { Ok(()) };
        let outcome = checked.and_then(|()| {
            let mut ctx = Context {
                values: &mut self.values,
                time: current,
                start_time: self.core.start_time,
                stop_time: self.core.stop_time,
                logger: &self.logger,
            };
            self.model.do_step(&mut ctx, step)
        });
        self.core.stale = true;
        match outcome {
            Err(failure) if failure.status != fmi2Status::Warning => {
                if failure.status == fmi2Status::Discard {
                    self.core.state = State::StepFailed;
                    self.core.last_step_status = fmi2Status::Discard;
                }
                Err(failure)
            }
            // Done, or done with a warning for the master: committed alike, the warning then returned.
            done => {
                // An input followed its slope over the step; it holds the value reached until set again.
                if std::mem::take(&mut self.slopes_pending) {
                    for (i, _) in crate::model::real_inputs(M::description()) {
                        let slope = std::mem::take(&mut self.values.input_slopes[i]);
                        self.values.reals[i] += slope * step;
                    }
                } else if M::STEP_LEAVES_CALCULATED {
                    self.core.stale = false;
                }
                self.core.time = current + step;
                self.core.last_successful_time = self.core.time;
                self.core.last_step_status = fmi2Status::OK;
                done
            }
        }
    }

    /// FMI 3's step: where the master allows early return and the model has an event instant inside the
    /// step, the step ends there, exactly at that instant. How it ended comes with every outcome but an
    /// error: after a warning the step is done, after a discard the time is the last successful one.
    pub fn do_step_until_event(&mut self, current: f64, step: f64) -> (Option<StepEnd>, Result<(), Failure>) {
        let start = self.core.start_time;
        let mut end = StepEnd { time: current + step, early_return: false, event_handling_needed: false };
        let mut taken = step;
        // Only an FMU that declares instants of its own (mightReturnEarlyFromDoStep) returns early.
        if self.early_return_allowed
            && M::description().info.capabilities.internal_instants.is_some()
            && current.is_finite()
            && step.is_finite()
            && let Some(instant) = self.model.next_event_time(current, start)
            && instant > current
            && instant < current + step - time_tolerance(instant, step)
        {
            taken = instant - current;
            end = StepEnd { time: instant, early_return: true, event_handling_needed: false };
        }
        let outcome = self.do_step(current, taken);
        let status = outcome.as_ref().err().map_or(fmi2Status::OK, |f| f.status);
        let reached = match status {
            fmi2Status::OK | fmi2Status::Warning => {
                // current + (instant - current) may differ from the instant by an ulp: the instant is the time.
                self.core.time = end.time;
                self.core.last_successful_time = end.time;
                if end.early_return {
                    // What a step left calculated is for current + taken, which may miss the instant by an ulp.
                    self.core.stale = true;
                }
                end.event_handling_needed = self.event_mode_used && self.model.at_event(end.time, start);
                Some(end)
            }
            fmi2Status::Discard => Some(StepEnd {
                time: self.core.last_successful_time,
                early_return: false,
                event_handling_needed: false,
            }),
            _ => None,
        };
        (reached, outcome)
    }

    /// FMI 3: the discrete states are updated where the master asks, in Event Mode; the next event is the
    /// model's next instant.
    pub fn update_discrete_states(&mut self) -> Result<Option<f64>, Failure> {
        self.refresh()?;
        Ok(self.model.next_event_time(self.core.time, self.core.start_time))
    }

    pub fn enter_step_mode(&mut self) -> Result<(), Failure> {
        self.core.state = State::StepComplete;
        Ok(())
    }

    /// Whether a Real input may carry this slope: zero always (it agrees with holding the input), another
    /// only where the FMU interpolates inputs and the model follows this one.
    pub(crate) fn may_follow(vr: u32, slope: f64) -> bool {
        slope == 0.0 || (M::description().info.capabilities.can_interpolate_inputs && M::interpolates_input(vr))
    }

    /// An input following its slope ends the step at u + u' h, which it then holds: that value must be
    /// finite and within the input's declared range, or the step is discarded.
    fn check_interpolated_inputs(&self, step: f64) -> Result<(), Failure> {
        for (i, v) in crate::model::real_inputs(M::description()) {
            let slope = self.values.input_slopes[i];
            if slope == 0.0 {
                continue;
            }
            let end = self.values.reals[i] + slope * step;
            if !end.is_finite() {
                return Err(Failure::discard(format!(
                    "'{}' would end the step at {} + {} * {}, which is not finite",
                    v.name,
                    number(self.values.reals[i]),
                    number(slope),
                    number(step)
                )));
            }
            Self::check_bounds(v, end)
                .map_err(|f| Failure::discard(format!("at the end of the step {}", f.message)))?;
        }
        Ok(())
    }

    pub fn snapshot(&self) -> Snapshot<M> {
        Snapshot { core: self.core.clone(), values: self.values.clone(), model: self.model.clone() }
    }

    /// Co-simulation has an Event Mode only in FMI 3, for an instance made with eventModeUsed: a state
    /// taken there fits no other instance.
    pub(crate) fn check_restorable(&self, snapshot: &Snapshot<M>) -> Result<(), Failure> {
        if snapshot.core.state != State::EventMode
            || snapshot.core.interface != Interface::CoSimulation
            || self.event_mode_used
        {
            return Ok(());
        }
        Err(Failure::error(match self.face {
            Face::Fmi2 => "state EventMode does not exist in co-simulation",
            Face::Fmi3 => {
                "the FMU state was taken in co-simulation's Event Mode, which this instance does not use (eventModeUsed)"
            }
        }))
    }

    pub fn restore(&mut self, snapshot: &Snapshot<M>) -> Result<(), Failure> {
        if snapshot.core.interface != self.core.interface {
            return Err(Failure::error(format!(
                "the FMU state was taken from a {} instance; this one runs {}",
                snapshot.core.interface.name(),
                self.core.interface.name()
            )));
        }
        self.check_restorable(snapshot)?;
        self.core = snapshot.core.clone();
        self.core.stale = true;
        let generation = self.values.parameter_generation + 1;
        self.values = snapshot.values.clone();
        self.values.parameter_generation = generation;
        self.slopes_pending = self.values.input_slopes.iter().any(|&slope| slope != 0.0);
        self.model = snapshot.model.clone();
        Ok(())
    }

    /// Every value of a restored state is one a call could have set or the model computed: finite reals,
    /// within the declared range, enumerations among their items.
    fn check_values(values: &Values) -> Result<(), String> {
        for (i, v) in M::description().variables.iter().enumerate() {
            match v.kind.base_type() {
                BaseType::Real => {
                    let x = values.reals[i];
                    if !x.is_finite() {
                        return Err(format!("'{}' holds the non-finite value {x}", v.name));
                    }
                    Self::check_bounds(v, x).map_err(|f| f.message)?;
                }
                BaseType::Integer => Self::check_integer(v, values.integers[i]).map_err(|f| f.message)?,
                BaseType::Boolean | BaseType::String => {}
            }
        }
        for (i, v) in crate::model::real_inputs(M::description()) {
            let slope = values.input_slopes[i];
            if !slope.is_finite() || !Self::may_follow(i as u32, slope) {
                return Err(format!("'{}' holds an input derivative {} it cannot have", v.name, number(slope)));
            }
        }
        Ok(())
    }

    /// Once initialized, the calculated parameters are what the model computes from the parameters:
    /// recomputed here and compared bit for bit.
    fn check_calculated(core: &Core, values: &Values) -> Result<(), String> {
        let mut recomputed = values.clone();
        let mut model = M::new(&recomputed);
        let silent = Logger::new(None, std::ptr::null_mut(), "", false, &[]);
        let mut ctx = Context {
            values: &mut recomputed,
            time: core.time,
            start_time: core.start_time,
            stop_time: core.stop_time,
            logger: &silent,
        };
        model
            .calculate(&mut ctx, Phase::Initialization)
            .map_err(|f| format!("its parameters are refused: {}", f.message))?;
        for (i, v) in M::description().variables.iter().enumerate() {
            if v.causality != Causality::CalculatedParameter {
                continue;
            }
            let same = match v.kind.base_type() {
                BaseType::Real => values.reals[i].to_bits() == recomputed.reals[i].to_bits(),
                BaseType::Integer => values.integers[i] == recomputed.integers[i],
                BaseType::Boolean => values.booleans[i] == recomputed.booleans[i],
                BaseType::String => values.strings[i] == recomputed.strings[i],
            };
            if !same {
                return Err(format!("the calculated parameter '{}' does not follow from the parameters", v.name));
            }
        }
        Ok(())
    }

    pub fn serialize(snapshot: &Snapshot<M>) -> Vec<u8> {
        let description = M::description();
        let mut w = StateWriter::new();
        snapshot.core.write(&mut w);
        snapshot.values.write(description, &mut w);
        let ctx = StateContext {
            values: &snapshot.values,
            start_time: snapshot.core.start_time,
            stop_time: snapshot.core.stop_time,
        };
        snapshot.model.write_state(&ctx, &mut w);
        snapshot::seal(description.info.model_identifier, description.guid(), &w.into_bytes())
    }

    pub fn deserialize(bytes: &[u8]) -> Result<Snapshot<M>, String> {
        let description = M::description();
        let payload = snapshot::unseal(description.info.model_identifier, description.guid(), bytes)?;
        let mut r = StateReader::new(payload);
        let core = Core::read(&mut r)?;
        let values = Values::read(description, &mut r)?;
        Self::check_values(&values)?;
        if matches!(core.state, State::StepComplete | State::StepFailed | State::Terminated) {
            Self::check_calculated(&core, &values)?;
        }
        let mut model = M::new(&values);
        let ctx = StateContext { values: &values, start_time: core.start_time, stop_time: core.stop_time };
        model.read_state(&ctx, &mut r)?;
        r.finish()?;
        Ok(Snapshot { core, values, model })
    }
}

#[cfg(test)]
mod tests {
    use super::{Core, time_tolerance, type_name};
    use crate::snapshot::{StateReader, StateWriter};
    use crate::state::{Interface, State};
    use crate::types::fmi2Status;
    use model_description::{EnumType, Kind};

    /// The tolerance is the clamped formula it states, written with f64::max and min: the same bits for
    /// every time and step, the special ones included.
    #[test]
    fn the_time_tolerance_is_its_clamped_formula() {
        let clamped = |t: f64, step: f64| {
            let scale = t.abs().max(1.0);
            (1e-9 * scale).min(1e-6 * step.abs()).max(64.0 * f64::EPSILON * scale)
        };
        let special = [0.0, -0.0, 1.0, -1.0, 1e-3, 0.1, 0.30000000000000004, 1e3, 1e300, f64::MIN_POSITIVE, 5e-324];
        let mut values: Vec<f64> = special.iter().flat_map(|&x| [x, -x]).collect();
        values.extend([f64::INFINITY, f64::NEG_INFINITY, f64::NAN, f64::MAX]);
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..10_000 {
            // xorshift: any bit pattern, so every exponent and sign.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            values.push(f64::from_bits(state));
        }
        for (i, &t) in values.iter().enumerate() {
            for &step in values.iter().skip(i % 97).step_by(97) {
                let (got, want) = (time_tolerance(t, step), clamped(t, step));
                assert!(got.to_bits() == want.to_bits(), "t = {t:e}, step = {step:e}: {got:e} against {want:e}");
            }
        }
    }

    /// A co-simulation core after a step, written and read back as an FMU state holds it.
    fn restored(start: f64, stop: Option<f64>, time: f64, last_successful: f64) -> Result<Core, String> {
        let core = Core {
            state: State::StepComplete,
            interface: Interface::CoSimulation,
            start_time: start,
            stop_time: stop,
            time,
            last_successful_time: last_successful,
            last_step_status: fmi2Status::OK,
            stale: true,
        };
        let mut w = StateWriter::new();
        core.write(&mut w);
        let bytes = w.into_bytes();
        Core::read(&mut StateReader::new(&bytes))
    }

    /// A restored state's times may be out of order by the time tolerance, and not by more. Start at 1,
    /// where the tolerance is 64 ulps = 2^-46 and every boundary below is an exact double.
    #[test]
    fn restored_times_are_checked_to_the_tolerance_and_no_further() {
        let tol = time_tolerance(1.0, 0.0);
        assert_eq!(tol, 2f64.powi(-46));
        let accepted = [
            (1.0, None, 1.0, 1.0),
            (1.0, None, 1.0 - tol, 1.0 - tol), // current time at the start, less the tolerance
            (1.0, None, 1.5, 1.0 - tol),       // last successful time likewise
            (1.0, None, 1.5, 1.5 + time_tolerance(1.5, 0.0)), // last successful after the current time
            (1.0, Some(1.0), 1.0, 1.0),        // the stop time at the start
            (1.0, Some(2.0), 2.0, 2.0),        // the current time at the stop time
            (1.0, Some(2.0), 2.0 + time_tolerance(2.0, 0.0), 2.0), // or past it by the tolerance
        ];
        for (start, stop, time, last) in accepted {
            let core =
                restored(start, stop, time, last).unwrap_or_else(|e| panic!("{start} {stop:?} {time} {last}: {e}"));
            assert_eq!(
                (core.start_time, core.stop_time, core.time, core.last_successful_time),
                (start, stop, time, last)
            );
        }
        let refused = [
            (1.0, None, 1.0 - 2.0 * tol, 1.0 - 2.0 * tol, "times out of order"),
            (1.0, None, 1.5, 1.0 - 2.0 * tol, "times out of order"),
            (1.0, None, 1.5, 1.5 + 2.0 * time_tolerance(1.5, 0.0), "times out of order"),
            (1.0, Some(0.5), 1.0, 1.0, "before the start"),
            (1.0, Some(2.0), 2.0 + 2.0 * time_tolerance(2.0, 0.0), 2.0, "the current time"),
        ];
        for (start, stop, time, last, why) in refused {
            let e = restored(start, stop, time, last).expect_err(&format!("{start} {stop:?} {time} {last}"));
            assert!(e.contains(why), "{e}");
        }
    }

    /// 1e-9 relative to the time, but at most a millionth of the step, and never below 64 ulps of the time.
    #[test]
    fn the_time_tolerance_follows_its_three_limits() {
        for (t, step, expected) in [
            (1.0, 1e-4, 1e-10),
            (1e6, 1.0, 1e-6),
            (0.5, 1.0, 1e-9),
            (1.0, 0.0, 64.0 * f64::EPSILON),
            (-2e3, 1e-3, 1e-9),
            (1e6, 1e-12, 64.0 * f64::EPSILON * 1e6),
        ] {
            let got = time_tolerance(t, step);
            assert!((got / expected - 1.0).abs() < 1e-12, "t {t}, step {step}: {got:e} vs {expected:e}");
        }
    }

    #[test]
    fn messages_name_the_declared_type() {
        static MODES: EnumType = EnumType { name: "Mode", items: &[] };
        assert_eq!(type_name(&Kind::Enumeration(&MODES)), "Enumeration");
        assert_eq!(type_name(&Kind::Real { unit: "1" }), "Real");
        assert_eq!(type_name(&Kind::Boolean), "Boolean");
    }
}
