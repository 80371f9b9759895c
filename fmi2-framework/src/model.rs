use crate::logger::Logger;
use crate::snapshot::{StateReader, StateWriter};
use crate::types::fmi2Status;
use model_description::{BaseType, ModelDescription, Start};
use std::ffi::CString;

/// The current value of every variable, indexed by value reference (one slot per variable in each
/// array, so that the index is the value reference whatever the type).
#[derive(Clone, Debug, PartialEq)]
pub struct Values {
    pub reals: Vec<f64>,
    pub integers: Vec<i32>,
    pub booleans: Vec<bool>,
    pub strings: Vec<CString>,
    /// The first time derivative of each Real input over the coming communication step, set by
    /// fmi2SetRealInputDerivatives (zero otherwise), indexed like `reals`.
    pub input_slopes: Vec<f64>,
    /// Counts the calls that set a parameter: a model may keep what it derived from its parameters
    /// while this stays the same.
    pub parameter_generation: u64,
}

impl Values {
    pub fn from_start(description: &ModelDescription) -> Self {
        let n = description.variables.len();
        let mut values = Values {
            reals: vec![0.0; n],
            integers: vec![0; n],
            booleans: vec![false; n],
            strings: vec![CString::default(); n],
            input_slopes: vec![0.0; n],
            parameter_generation: 0,
        };
        for (i, v) in description.variables.iter().enumerate() {
            match &v.start {
                Some(Start::Real(x)) => values.reals[i] = *x,
                Some(Start::Integer(k)) => values.integers[i] = *k,
                Some(Start::Boolean(b)) => values.booleans[i] = *b,
                Some(Start::String(s)) => values.strings[i] = CString::new(*s).expect("start strings hold no NUL"),
                None => {}
            }
        }
        values
    }

    pub fn real(&self, vr: impl Into<u32>) -> f64 {
        self.reals[vr.into() as usize]
    }

    pub fn set_real(&mut self, vr: impl Into<u32>, x: f64) {
        self.reals[vr.into() as usize] = x;
    }

    /// Several Reals at once, read as `real` reads one: the array is looked up once, not at each.
    pub fn reals_of<V: Into<u32>, const N: usize>(&self, vrs: [V; N]) -> [f64; N] {
        let reals = &self.reals[..];
        vrs.map(|vr| reals[vr.into() as usize])
    }

    /// Several Reals set at once, as `set_real` sets one: a model writes its outputs so, and the array
    /// is looked up once (through the model's context, each store could otherwise move it).
    pub fn set_reals<V: Into<u32>, const N: usize>(&mut self, pairs: [(V, f64); N]) {
        let reals = &mut self.reals[..];
        for (vr, x) in pairs {
            reals[vr.into() as usize] = x;
        }
    }

    /// The slope of a Real input over the coming step (zero unless the master set one).
    pub fn input_slope(&self, vr: impl Into<u32>) -> f64 {
        self.input_slopes[vr.into() as usize]
    }

    pub fn set_integer(&mut self, vr: impl Into<u32>, k: i32) {
        self.integers[vr.into() as usize] = k;
    }

    pub fn integer(&self, vr: impl Into<u32>) -> i32 {
        self.integers[vr.into() as usize]
    }

    pub fn boolean(&self, vr: impl Into<u32>) -> bool {
        self.booleans[vr.into() as usize]
    }

    pub(crate) fn write(&self, description: &ModelDescription, w: &mut StateWriter) {
        for (i, v) in description.variables.iter().enumerate() {
            match v.kind.base_type() {
                BaseType::Real => w.f64(self.reals[i]),
                BaseType::Integer => w.i32(self.integers[i]),
                BaseType::Boolean => w.bool(self.booleans[i]),
                BaseType::String => w.bytes(self.strings[i].as_bytes()),
            }
        }
        for (i, _) in real_inputs(description) {
            w.f64(self.input_slopes[i]);
        }
    }

    pub(crate) fn read(description: &ModelDescription, r: &mut StateReader) -> Result<Self, String> {
        let mut values = Values::from_start(description);
        for (i, v) in description.variables.iter().enumerate() {
            match v.kind.base_type() {
                BaseType::Real => values.reals[i] = r.f64()?,
                BaseType::Integer => values.integers[i] = r.i32()?,
                BaseType::Boolean => values.booleans[i] = r.bool()?,
                BaseType::String => {
                    values.strings[i] = CString::new(r.bytes()?.to_vec())
                        .map_err(|_| format!("string '{}' holds a NUL byte", v.name))?
                }
            }
        }
        for (i, _) in real_inputs(description) {
            values.input_slopes[i] = r.f64()?;
        }
        Ok(values)
    }
}

/// The Real inputs with their index, the variables that can carry an input slope.
pub(crate) fn real_inputs(
    description: &ModelDescription,
) -> impl Iterator<Item = (usize, &model_description::Variable)> {
    description
        .variables
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == model_description::Causality::Input && v.kind.base_type() == BaseType::Real)
}

/// A failed call: the status to return and the reason, which the framework logs.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    pub status: fmi2Status,
    pub message: String,
}

impl Failure {
    pub fn error(message: impl Into<String>) -> Self {
        Failure { status: fmi2Status::Error, message: message.into() }
    }

    /// The step could not be completed; the instance stays usable for inspection (`StepFailed`).
    pub fn discard(message: impl Into<String>) -> Self {
        Failure { status: fmi2Status::Discard, message: message.into() }
    }

    /// The call did its work, and the master should know something about it: from `do_step`, the step is
    /// done (the time advances) and fmi2Warning returns with the message under `logStatusWarning`.
    pub fn warning(message: impl Into<String>) -> Self {
        Failure { status: fmi2Status::Warning, message: message.into() }
    }
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Failure::error(message)
    }
}

impl From<&str> for Failure {
    fn from(message: &str) -> Self {
        Failure::error(message)
    }
}

/// Whether the knowns are still being set up (initialization mode) or the simulation runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Initialization,
    Simulation,
}

/// What a model sees of its instance during a call.
pub struct Context<'a> {
    pub values: &'a mut Values,
    /// The current communication point.
    pub time: f64,
    /// The start and (if defined) stop time of fmi2SetupExperiment.
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub(crate) logger: &'a Logger,
}

impl Context<'_> {
    /// An informational message under the `logEvents` category.
    pub fn log_event(&self, message: &str) {
        self.logger.event(message);
    }
}

/// What a model's internal state is written and read against: the variable values and the experiment of
/// the same FMU state, already restored when the model reads.
pub struct StateContext<'a> {
    pub values: &'a Values,
    pub start_time: f64,
    pub stop_time: Option<f64>,
}

/// The physics or control law of one FMU; the framework owns everything else.
pub trait Model: Clone + 'static {
    fn description() -> &'static ModelDescription;

    /// The model as it is after instantiation or reset, with the start values in `values`.
    fn new(values: &Values) -> Self;

    /// Computes the calculated parameters and the outputs that follow from the current knowns. Called
    /// before values are read when an input or parameter changed, and on leaving initialization mode.
    /// In `Phase::Initialization` the outputs are the initial ones; in `Phase::Simulation` only outputs
    /// with direct feedthrough need computing.
    fn calculate(&mut self, ctx: &mut Context, phase: Phase) -> Result<(), Failure>;

    /// Advances from `ctx.time` by `step`, with the inputs held at their current values, or following
    /// `values.input_slopes` if the model interpolates inputs (`can_interpolate_inputs`).
    fn do_step(&mut self, ctx: &mut Context, step: f64) -> Result<(), Failure>;

    /// Whether `do_step` reads what `calculate` computes. A model whose step reads only inputs,
    /// parameters and states says false, and the framework then skips the calculation a step would
    /// otherwise begin with after an input changed.
    const STEP_READS_CALCULATED: bool = true;

    /// Whether a step leaves every variable `calculate` computes in `Phase::Simulation` as it would
    /// compute it at the step's end, when no input followed a slope: the framework then does not
    /// calculate again before the next read.
    const STEP_LEAVES_CALCULATED: bool = false;

    /// The exact partial derivative of `unknown` (an output or a state derivative) with respect to
    /// `known` (an input or a continuous state) at the current values, for fmi2GetDirectionalDerivative.
    /// Called only if the description says `provides_directional_derivative`.
    fn partial_derivative(&self, _values: &Values, _unknown: u32, _known: u32) -> Result<f64, Failure> {
        Err(Failure::error("this model provides no partial derivatives"))
    }

    /// Whether a step follows the slope of this Real input, for a model that interpolates inputs. One
    /// that it holds constant (for example one entering the step map itself) refuses a derivative.
    fn interpolates_input(_vr: u32) -> bool {
        true
    }

    /// The first instant after `time` at which the model acts by itself (a sample instant of a sampled
    /// law), for a master that lets a step return early there (FMI 3). `None`: the model has no such
    /// instants. Instants within the model's own tolerance of `time` are `time` itself, not the next.
    fn next_event_time(&self, _time: f64, _start_time: f64) -> Option<f64> {
        None
    }

    /// Whether `time` is, within the model's tolerance, one of those instants.
    fn at_event(&self, _time: f64, _start_time: f64) -> bool {
        false
    }

    /// Writes the internal state that `values` does not hold (memories, integrals), in a layout the model
    /// owns.
    fn write_state(&self, ctx: &StateContext, out: &mut StateWriter);

    /// Reads what `write_state` wrote with the same context, checking every length and value.
    fn read_state(&mut self, ctx: &StateContext, input: &mut StateReader) -> Result<(), String>;
}
