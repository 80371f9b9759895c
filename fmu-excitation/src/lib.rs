//! The `GyroscopeExcitation` FMU: what the gyroscope loop is subjected to, the angular rate Omega_z(t)
//! and the disturbance E(t) = [E_x(t), E_y(t)] of eq. (9). Each signal is a constant, a step, a sine or
//! seeded band-limited noise, evaluated exactly at every communication point, whatever the step.

use fmi2_framework::model_description::{DefaultExperiment, EnumItem, EnumType, ModelDescription, Unit, Variable};
use fmi2_framework::{Context, Failure, Model, Phase, StateContext, StateReader, StateWriter, Values, variable_table};
use gyroscope_dynamics::paper;
use rand_core::{RngCore, SeedableRng};

pub const MODEL_IDENTIFIER: &str = "GyroscopeExcitation";

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shape {
    Constant = 1,
    Step = 2,
    Sine = 3,
    Noise = 4,
}

pub static SHAPE: EnumType = EnumType {
    name: "SignalShape",
    items: &[
        EnumItem { name: "Constant", value: 1, description: "offset" },
        EnumItem { name: "Step", value: 2, description: "offset, plus amplitude from start_time on" },
        EnumItem { name: "Sine", value: 3, description: "offset + amplitude sin(frequency t + phase)" },
        EnumItem {
            name: "Noise",
            value: 4,
            description: "offset + band-limited noise of RMS amplitude up to frequency, from seed",
        },
    ],
};

/// The number of sinusoids that make up the band-limited noise.
pub const NOISE_COMPONENTS: usize = 64;

fn shape(name: &'static str, description: &'static str) -> Variable {
    Variable::enumeration_parameter(name, &SHAPE, Shape::Constant as i32).described(description)
}

fn real(name: &'static str, start: f64, description: &'static str) -> Variable {
    Variable::parameter(name, "1", start).described(description)
}

/// Offsets and amplitudes may change during a run, as a test bench turns a knob.
fn tunable(name: &'static str, start: f64, description: &'static str) -> Variable {
    real(name, start, description).tunable()
}

fn frequency(name: &'static str, description: &'static str) -> Variable {
    real(name, 1.0, description).bounded(Some(0.0), Some(1e6))
}

fn seed(name: &'static str) -> Variable {
    Variable::integer_parameter(name, 1)
        .described("Noise: seed of the random frequencies and phases; the same seed gives the same signal")
}

variable_table! {
    pub enum Var {
        OmegaZShape => shape("Omega_z_shape", "Shape of Omega_z(t): 1 Constant, 2 Step, 3 Sine, 4 Noise"),
        OmegaZOffset => tunable("Omega_z_offset", paper::OMEGA_Z, "Omega_z: constant part (the paper's 100 rad/s / omega_0 = 0.1)"),
        OmegaZAmplitude => tunable("Omega_z_amplitude", 0.0, "Omega_z: step height, sine amplitude or noise RMS"),
        OmegaZFrequency => frequency("Omega_z_frequency", "Omega_z: sine angular frequency, or noise bandwidth (per unit of model time)"),
        OmegaZPhase => real("Omega_z_phase", 0.0, "Omega_z: sine phase [rad]"),
        OmegaZStartTime => real("Omega_z_start_time", 0.0, "Omega_z: time of the step"),
        OmegaZSeed => seed("Omega_z_seed"),
        ExShape => shape("E_x_shape", "Shape of E_x(t): 1 Constant, 2 Step, 3 Sine, 4 Noise"),
        ExOffset => tunable("E_x_offset", 0.0, "E_x: constant part"),
        ExAmplitude => tunable("E_x_amplitude", 0.0, "E_x: step height, sine amplitude or noise RMS"),
        ExFrequency => frequency("E_x_frequency", "E_x: sine angular frequency, or noise bandwidth (per unit of model time)"),
        ExPhase => real("E_x_phase", 0.0, "E_x: sine phase [rad]"),
        ExStartTime => real("E_x_start_time", 0.0, "E_x: time of the step"),
        ExSeed => seed("E_x_seed"),
        EyShape => shape("E_y_shape", "Shape of E_y(t): 1 Constant, 2 Step, 3 Sine, 4 Noise"),
        EyOffset => tunable("E_y_offset", 0.0, "E_y: constant part"),
        EyAmplitude => tunable("E_y_amplitude", 0.0, "E_y: step height, sine amplitude or noise RMS"),
        EyFrequency => frequency("E_y_frequency", "E_y: sine angular frequency, or noise bandwidth (per unit of model time)"),
        EyPhase => real("E_y_phase", 0.0, "E_y: sine phase [rad]"),
        EyStartTime => real("E_y_start_time", 0.0, "E_y: time of the step"),
        EySeed => seed("E_y_seed"),
        OmegaZ => Variable::output("Omega_z", "1").described("Angular rate about z divided by omega_0 (eq. 5)").depends_on(&[])
            .initially_from(&[OmegaZShape.into(), OmegaZOffset.into(), OmegaZAmplitude.into(), OmegaZFrequency.into(), OmegaZPhase.into(), OmegaZStartTime.into(), OmegaZSeed.into()]),
        Ex => Variable::output("E_x", "1").described("External disturbance along x (nondimensional, eq. 9)").depends_on(&[])
            .initially_from(&[ExShape.into(), ExOffset.into(), ExAmplitude.into(), ExFrequency.into(), ExPhase.into(), ExStartTime.into(), ExSeed.into()]),
        Ey => Variable::output("E_y", "1").described("External disturbance along y (nondimensional, eq. 9)").depends_on(&[])
            .initially_from(&[EyShape.into(), EyOffset.into(), EyAmplitude.into(), EyFrequency.into(), EyPhase.into(), EyStartTime.into(), EySeed.into()]),
    }
}

/// Each output with its seven parameters, in the table's order.
const SIGNALS: [(Var, [Var; 7]); 3] = [
    (
        Var::OmegaZ,
        [
            Var::OmegaZShape,
            Var::OmegaZOffset,
            Var::OmegaZAmplitude,
            Var::OmegaZFrequency,
            Var::OmegaZPhase,
            Var::OmegaZStartTime,
            Var::OmegaZSeed,
        ],
    ),
    (
        Var::Ex,
        [Var::ExShape, Var::ExOffset, Var::ExAmplitude, Var::ExFrequency, Var::ExPhase, Var::ExStartTime, Var::ExSeed],
    ),
    (
        Var::Ey,
        [Var::EyShape, Var::EyOffset, Var::EyAmplitude, Var::EyFrequency, Var::EyPhase, Var::EyStartTime, Var::EySeed],
    ),
];

const EQUATIONS: &str = r#"<p>Three independent signals, Omega_z(t), E_x(t) and E_y(t), each with its own parameters
(<code>&lt;signal&gt;_shape</code>, <code>_offset</code>, <code>_amplitude</code>, <code>_frequency</code>,
<code>_phase</code>, <code>_start_time</code>, <code>_seed</code>):</p>
<pre>Constant: offset
Step:     offset + amplitude (t &gt;= start_time)
Sine:     offset + amplitude sin(frequency t + phase)
Noise:    offset + amplitude sqrt(2/N) sum_i cos(w_i t + phi_i),  N = 64,
          w_i = frequency (i + r_i) / N,  r_i and phi_i / (2 pi) uniform in [0, 1) from a PCG-64 generator seeded with seed</pre>
<p>The noise is band-limited to [0, frequency], has RMS amplitude over long times, and is a smooth function
of t: the same seed gives the same signal whatever the master's steps. Outputs are evaluated at the
communication point itself; there are no inputs.</p>
<h2>In other tools</h2>
<p>Any master and any steps: the signals are functions of the communication time alone, so fixed, variable
and clamped steps give the same values at the same times.</p>"#;

pub fn description() -> &'static ModelDescription {
    static DESCRIPTION: fmi2_framework::LibraryStatic<ModelDescription> = fmi2_framework::LibraryStatic::new();
    DESCRIPTION.get_or_init(|| {
        let info = fmi2_framework::model_info!(
            identifier: MODEL_IDENTIFIER,
            description: "Angular rate Omega_z(t) and disturbance E(t) of the MEMS gyroscope loop: constant, step, sine or seeded band-limited noise",
            variable_steps: true,
            units: vec![Unit::si("1", 0, 0, 0, 0)],
            experiment: DefaultExperiment::fixed_step(paper::STOP_TIME, paper::SAMPLE_PERIOD),
            equations: EQUATIONS,
        );
        let mut info = info;
        // FMI 3 Model Exchange: no continuous states; a step's time is a time event.
        info.capabilities.fmi3_model_exchange = true;
        ModelDescription::new(info, Var::table()).expect("the excitation's variable table follows the FMI rules")
    })
}

/// One signal, ready to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub enum Signal {
    Constant(f64),
    Step { offset: f64, height: f64, at: f64 },
    Sine { offset: f64, amplitude: f64, frequency: f64, phase: f64 },
    Noise { offset: f64, scale: f64, components: Vec<(f64, f64)> },
}

impl Signal {
    pub fn from_values(v: &Values, parameters: &[Var; 7]) -> Result<Signal, String> {
        let [shape, offset, amplitude, frequency, phase, start, seed] = *parameters;
        let (offset, amplitude, frequency) = (v.real(offset), v.real(amplitude), v.real(frequency));
        Ok(match v.integer(shape) {
            1 => Signal::Constant(offset),
            2 => Signal::Step { offset, height: amplitude, at: v.real(start) },
            3 => Signal::Sine { offset, amplitude, frequency, phase: v.real(phase) },
            4 => {
                let mut rng = rand_pcg::Pcg64::seed_from_u64(v.integer(seed) as u32 as u64);
                let mut uniform = || (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
                let n = NOISE_COMPONENTS as f64;
                let components = (0..NOISE_COMPONENTS)
                    .map(|i| (frequency * (i as f64 + uniform()) / n, std::f64::consts::TAU * uniform()))
                    .collect();
                Signal::Noise { offset, scale: amplitude * (2.0 / n).sqrt(), components }
            }
            other => return Err(format!("shape {other} is not 1 (Constant), 2 (Step), 3 (Sine) or 4 (Noise)")),
        })
    }

    pub fn at(&self, t: f64) -> f64 {
        match self {
            Signal::Constant(c) => *c,
            Signal::Step { offset, height, at } => offset + if t >= *at { *height } else { 0.0 },
            Signal::Sine { offset, amplitude, frequency, phase } => {
                offset + amplitude * libm::sin(frequency * t + phase)
            }
            Signal::Noise { offset, scale, components } => {
                offset + scale * components.iter().map(|(w, phi)| libm::cos(w * t + phi)).sum::<f64>()
            }
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct GyroscopeExcitation {
    /// The signals of the parameters of `Values::parameter_generation` `generation`.
    signals: Option<Vec<Signal>>,
    generation: u64,
}

impl GyroscopeExcitation {
    fn signals(&mut self, v: &Values) -> Result<&[Signal], String> {
        if self.generation != v.parameter_generation {
            self.signals = None;
            self.generation = v.parameter_generation;
        }
        if self.signals.is_none() {
            let signals = SIGNALS
                .iter()
                .map(|(output, parameters)| {
                    let name = description().variables[*output as usize].name;
                    Signal::from_values(v, parameters).map_err(|e| format!("{name}: {e}"))
                })
                .collect::<Result<Vec<_>, _>>()?;
            self.signals = Some(signals);
        }
        Ok(self.signals.as_deref().expect("just made"))
    }

    /// Every output at time t.
    fn write_outputs(&mut self, values: &mut Values, t: f64) -> Result<(), Failure> {
        let mut outputs = [0.0; SIGNALS.len()];
        for (x, signal) in outputs.iter_mut().zip(self.signals(values)?) {
            *x = signal.at(t);
        }
        for ((output, _), x) in SIGNALS.iter().zip(outputs) {
            values.set_real(*output, x);
        }
        Ok(())
    }
}

impl Model for GyroscopeExcitation {
    fn description() -> &'static ModelDescription {
        description()
    }

    fn new(_values: &Values) -> Self {
        GyroscopeExcitation::default()
    }

    fn calculate(&mut self, ctx: &mut Context, phase: Phase) -> Result<(), Failure> {
        if phase == Phase::Initialization {
            self.signals = None;
        }
        self.write_outputs(ctx.values, ctx.time)
    }

    // A step computes the outputs where it ends, so the master's read after it runs no model code; it
    // reads nothing calculate computes.
    const STEP_READS_CALCULATED: bool = false;
    const STEP_LEAVES_CALCULATED: bool = true;

    fn do_step(&mut self, ctx: &mut Context, step: f64) -> Result<(), Failure> {
        // The framework's time after the step is this same sum.
        self.write_outputs(ctx.values, ctx.time + step)
    }

    /// The next step time after `time` of a Step signal: a time event in Model Exchange, where the output
    /// jumps (the step takes effect at its time: t >= start_time).
    fn next_event_time(&self, time: f64, _start_time: f64) -> Option<f64> {
        let signals = self.signals.as_deref()?;
        signals
            .iter()
            .filter_map(|s| match s {
                Signal::Step { at, .. } if *at > time => Some(*at),
                _ => None,
            })
            .reduce(f64::min)
    }

    /// The signals follow from the parameters, which the FMU state holds.
    fn write_state(&self, _ctx: &StateContext, _out: &mut StateWriter) {}

    fn read_state(&mut self, ctx: &StateContext, _input: &mut StateReader) -> Result<(), String> {
        self.signals = None;
        self.signals(ctx.values).map(drop)
    }
}

fmi2_framework::export_fmi2!(GyroscopeExcitation);
fmi2_framework::export_fmi3!(GyroscopeExcitation);

#[cfg(test)]
mod tests;
