//! The `FosmcStcController` FMU model: the sampled-data FOSMC / FOSMC+STC law of the paper, sections III-V.

pub mod law;
mod powers;

use fmi2_framework::model_description::{
    DefaultExperiment, EnumItem, EnumType, InternalInstants, ModelDescription, Unit, Variable,
};
use fmi2_framework::types::number;
use fmi2_framework::{
    Context, Failure, LibraryStatic, Model, Phase, StateContext, StateReader, StateWriter, Values, variable_table,
};
use fractional::{MemoryChoice, MemoryFactory, SoeMethod};
use gyroscope_dynamics::{Coefficients, PhysicalParameters, paper};
use law::{Gains, Law, Measurement, Mode, Reference, Sample, Settings};
use nalgebra::Vector2;
use std::sync::Mutex;

pub const MODEL_IDENTIFIER: &str = "FosmcStcController";

pub static CONTROL_LAW: EnumType = EnumType {
    name: "ControlLaw",
    items: &[
        EnumItem { name: "FOSMC", value: 1, description: "Fractional-order sliding mode control, eq. (15)" },
        EnumItem { name: "FOSMC_STC", value: 2, description: "FOSMC plus super-twisting control, eqs. (22)-(23)" },
    ],
};

pub static MEMORY_KIND: EnumType = EnumType {
    name: "FractionalMemory",
    items: &[
        EnumItem {
            name: "FullGl",
            value: 1,
            description: "Full-memory Grunwald-Letnikov: the definition, O(n) per step",
        },
        EnumItem {
            name: "SoeGl",
            value: 2,
            description: "Exact recent lags + sum of exponentials within memory_tolerance: O(1) per step",
        },
        EnumItem {
            name: "ShortMemory",
            value: 3,
            description: "Podlubny's window of memory_length samples: a different law",
        },
        EnumItem {
            name: "SoeGlBalanced",
            value: 4,
            description: "SoeGl whose design is reduced by balanced truncation: fewer modes for the same memory_tolerance",
        },
    ],
};

const G: Gains = Gains::PAPER;
const R: Reference = Reference::PAPER;

fn nominal_plant() -> Coefficients {
    PhysicalParameters::PAPER.nondimensional()
}

variable_table! {
    pub enum Var {
        ControlMode => Variable::enumeration_parameter("mode", &CONTROL_LAW, Mode::FosmcStc as i32)
            .described("Control law: 1 = FOSMC (eq. 15), 2 = FOSMC+STC (eq. 22)"),
        Alpha => Variable::parameter("alpha", "1", G.alpha).described("Sliding-surface gain of D^(mu-1) e, eq. (11)").bounded(Some(0.0), Some(MAX_GAIN)),
        Beta => Variable::parameter("beta", "1", G.beta).described("Sliding-surface gain of D^(mu-2) e, eq. (11)").bounded(Some(0.0), Some(MAX_GAIN)),
        Gamma => Variable::parameter("gamma", "1", G.gamma).described("Sliding-surface gain of the integral of sig(e)^(r/m), eq. (11)").bounded(Some(0.0), Some(MAX_GAIN)),
        Ks => Variable::parameter("K_s", "1", G.k_s).described("Reaching-law gain, eq. (16)").bounded(Some(0.0), Some(MAX_GAIN)),
        Mu => Variable::parameter("mu", "1", G.mu).described("Fractional order of the surface, 2 < mu < 3").bounded(Some(2.000001), Some(2.999999)),
        ExponentR => Variable::parameter("exponent_r", "1", G.exponent_r).described("Numerator of the exponent r/m of sig(e)^(r/m)").bounded(Some(0.01), Some(100.0)),
        ExponentM => Variable::parameter("exponent_m", "1", G.exponent_m).described("Denominator of the exponent r/m of sig(e)^(r/m)").bounded(Some(0.01), Some(100.0)),
        K1 => Variable::parameter("k_1", "1", G.k_1).described("Super-twisting proportional gain, eq. (23)").bounded(Some(0.0), Some(MAX_GAIN)),
        K2 => Variable::parameter("k_2", "1", G.k_2).described("Super-twisting integral gain, eq. (23)").bounded(Some(0.0), Some(MAX_GAIN)),
        XdAmplitude => Variable::parameter("x_d_amplitude", "1", R.x_amplitude).described("Amplitude of x_d = A sin(w t)").bounded(Some(-1e6), Some(1e6)),
        XdFrequency => Variable::parameter("x_d_frequency", "1", R.x_frequency).described("Angular frequency of x_d (per unit of model time)").bounded(Some(-1e6), Some(1e6)),
        YdAmplitude => Variable::parameter("y_d_amplitude", "1", R.y_amplitude).described("Amplitude of y_d = A sin(w t)").bounded(Some(-1e6), Some(1e6)),
        YdFrequency => Variable::parameter("y_d_frequency", "1", R.y_frequency).described("Angular frequency of y_d (per unit of model time)").bounded(Some(-1e6), Some(1e6)),
        NominalOmegaX2 => Variable::parameter("nominal_omega_x2", "1", nominal_plant().omega_x2).described("Nominal plant: omega_x^2 used by u_eq and the prediction").bounded(Some(-1e6), Some(1e6)),
        NominalOmegaY2 => Variable::parameter("nominal_omega_y2", "1", nominal_plant().omega_y2).described("Nominal plant: omega_y^2").bounded(Some(-1e6), Some(1e6)),
        NominalOmegaXy => Variable::parameter("nominal_omega_xy", "1", nominal_plant().omega_xy).described("Nominal plant: omega_xy").bounded(Some(-1e6), Some(1e6)),
        NominalDxx => Variable::parameter("nominal_d_xx", "1", nominal_plant().d_xx).described("Nominal plant: nondimensional d_xx").bounded(Some(-1e3), Some(1e6)),
        NominalDyy => Variable::parameter("nominal_d_yy", "1", nominal_plant().d_yy).described("Nominal plant: nondimensional d_yy").bounded(Some(-1e3), Some(1e6)),
        NominalDxy => Variable::parameter("nominal_d_xy", "1", nominal_plant().d_xy).described("Nominal plant: nondimensional d_xy").bounded(Some(-1e3), Some(1e3)),
        NominalOmegaZ => Variable::parameter("nominal_Omega_z", "1", paper::OMEGA_Z).described("Nominal nondimensional angular rate in M = D + 2 Omega").bounded(Some(-1e6), Some(1e6)),
        SamplePeriod => Variable::parameter("sample_period", "1", paper::SAMPLE_PERIOD).described("Sample period of the law: it samples at t_start + k sample_period whatever steps the master takes").bounded(Some(1e-12), Some(10.0)),
        Implicit => Variable::boolean_parameter("implicit_top_order", true)
            .described("Solve the top-order term D^mu e implicitly with the nominal model (true), or from past samples only (false: diverges)"),
        MemoryMode => Variable::enumeration_parameter("memory", &MEMORY_KIND, 2)
            .described("Memory of the fractional operators: 1 = FullGl, 2 = SoeGl (default), 3 = ShortMemory, 4 = SoeGlBalanced"),
        MemoryTolerance => Variable::parameter("memory_tolerance", "1", 1e-9).bounded(Some(1e-12), Some(1e-2))
            .described("SoeGl, SoeGlBalanced: l1 error of the GL weights over the horizon, which bounds |D - D_full| by h^-alpha tolerance max|input|"),
        MemoryHorizon => Variable::integer_parameter("memory_horizon", 1_000_000).bounded(Some(1.0), Some(MAX_DESIGN_HORIZON as f64))
            .described("SoeGl, SoeGlBalanced: samples the design covers when fmi2SetupExperiment defines no stop time"),
        MemoryLength => Variable::integer_parameter("memory_length", 10_000).bounded(Some(1.0), Some(MAX_SHORT_LENGTH as f64))
            .described("ShortMemory: window in samples"),
        MemoryModes => Variable::calculated_integer("memory_modes")
            .described("SoeGl, SoeGlBalanced: number K of exponential modes of the design (0 for the other memories)")
            .initially_from(&[Mu.into(), SamplePeriod.into(), MemoryMode.into(), MemoryTolerance.into(), MemoryHorizon.into()]),
        MemoryWeightError => Variable::calculated("memory_weight_error", "1")
            .described("SoeGl, SoeGlBalanced: measured l1 error of the GL weights over the horizon (0 for the other memories)")
            .initially_from(&[Mu.into(), SamplePeriod.into(), MemoryMode.into(), MemoryTolerance.into(), MemoryHorizon.into()]),
        Qx => Variable::input("x", "1", 0.5).described("Measured x position of the plant"),
        Qy => Variable::input("y", "1", 0.5).described("Measured y position of the plant"),
        Vx => Variable::input("v_x", "1", 0.0).described("Measured x velocity of the plant"),
        Vy => Variable::input("v_y", "1", 0.0).described("Measured y velocity of the plant"),
        EHatX => Variable::input("E_hat_x", "1", 0.0).described("Disturbance estimate for the -E term of u_eq along x (0: E unknown)"),
        EHatY => Variable::input("E_hat_y", "1", 0.0).described("Disturbance estimate for the -E term of u_eq along y (0: E unknown)"),
        Ux => Variable::output("u_x", "1").described("Control force along x (nondimensional)")
            .depends_on(&[Qx.into(), Qy.into(), Vx.into(), Vy.into(), EHatX.into(), EHatY.into()])
            .initially_from(&[Qx.into(), Qy.into(), Vx.into(), Vy.into(), EHatX.into(), EHatY.into()]),
        Uy => Variable::output("u_y", "1").described("Control force along y (nondimensional)")
            .depends_on(&[Qx.into(), Qy.into(), Vx.into(), Vy.into(), EHatX.into(), EHatY.into()])
            .initially_from(&[Qx.into(), Qy.into(), Vx.into(), Vy.into(), EHatX.into(), EHatY.into()]),
        Xd => Variable::output("x_d", "1").described("Desired x position").depends_on(&[]).initially_from(&[XdAmplitude.into(), XdFrequency.into()]),
        Yd => Variable::output("y_d", "1").described("Desired y position").depends_on(&[]).initially_from(&[YdAmplitude.into(), YdFrequency.into()]),
        ErrorX => Variable::output("e_x", "1").described("Tracking error x - x_d, eq. (12)").depends_on(&[Qx.into()]).initially_from(&[Qx.into(), XdAmplitude.into(), XdFrequency.into()]),
        ErrorY => Variable::output("e_y", "1").described("Tracking error y - y_d, eq. (12)").depends_on(&[Qy.into()]).initially_from(&[Qy.into(), YdAmplitude.into(), YdFrequency.into()]),
        Sx => Variable::output("s_x", "1").described("Sliding variable along x, eq. (11)").depends_on(&[Qx.into(), Vx.into()]).initially_from(&[Vx.into(), XdAmplitude.into(), XdFrequency.into()]),
        Sy => Variable::output("s_y", "1").described("Sliding variable along y, eq. (11)").depends_on(&[Qy.into(), Vy.into()]).initially_from(&[Vy.into(), YdAmplitude.into(), YdFrequency.into()]),
    }
}

const EQUATIONS: &str = r#"<p>The compound law of Rahmani (eqs. 11-23), with e = q - q_d and w = de/dt:</p>
<pre>s = w + alpha D^(mu-1) e + beta D^(mu-2) e + gamma &int; sig(e)^(r/m) dt                      (11)
u_FOSMC = M q' + N q - E_hat + q_d'' - alpha D^mu e - beta D^(mu-1) e - gamma sig(e)^(r/m) - K_s s   (15)
u_STC = -k_1 |e|^(r/(2m)) sign(e) - k_2 &int; sign(e) dt                                   (23)
u = u_FOSMC (mode 1) or u_FOSMC + u_STC (mode 2)                                         (22)</pre>
<p>Sampled-data evaluation at t_k = t_0 + k h, h = sample_period: Gr&uuml;nwald-Letnikov sums of order
mu - 2 over f = e - e(0) - w(0)(t - t_0), f' = w - w(0) and the acceleration error (a Caputo-type start),
with the memory the <code>memory</code> parameter chooses (full memory, or the exponential-sum memory within
<code>memory_tolerance</code>, the default, or Podlubny's short memory). D^mu e contains
the current acceleration, which depends on u: it is predicted with the nominal plant over one sample period
(exact zero-order hold), corrected by the last observed one-step prediction error, and the 2x2 system is
solved for u. u therefore depends directly on the inputs at t_k (direct feedthrough); fmi2DoStep commits the
sample. Integrals use the trapezoid rule. sig(e)^p = sign(e)|e|^p.</p>
<p>The grid t_k belongs to the controller, whatever steps the master takes: a communication point within 1 %
of a period of t_k is that sample; between grid instants the outputs hold; a step that passes grid instants
takes their samples with the inputs held since the step began (the first such step returns fmi2Warning, once); a step shorter
than the tolerance changes nothing.</p>
<h2>In other tools</h2>
<p>Connect it Gauss-Seidel in the order ModelStructure declares: u_x, u_y depend directly on x, y, v_x, v_y
and E_hat_x, E_hat_y, so at each communication point read the plant, set its outputs here, read u, set u on
the plant, then step both. A Jacobi master works with a one-sample delay in the loop. A fixed-step master
that sums t += h and clamps its last step to the stop time gives the exact-grid results (e within 1.5e-11
over T = 10 at h = 1e-4); steps of half a period move e by 1.4e-8 over T = 1; random steps of 0.3 to 3
periods by 2.5e-3; steps of 10 periods are a different law, and with the paper's gains the loop diverges at
t = 0.019; the first step that takes more than one sample returns fmi2Warning with the reason, once per
instance. Measured by packaging/tests/any_master.rs. Without a stop time the memory is designed for
memory_horizon samples. Co-simulation only: there is no Model Exchange interface for a sampled law.</p>"#;

pub fn description() -> &'static ModelDescription {
    static DESCRIPTION: fmi2_framework::LibraryStatic<ModelDescription> = fmi2_framework::LibraryStatic::new();
    DESCRIPTION.get_or_init(|| {
        let info = fmi2_framework::model_info!(
            identifier: MODEL_IDENTIFIER,
            description: "Fractional-order sliding mode (FOSMC) and FOSMC + super-twisting controller of a MEMS gyroscope (Rahmani, eqs. 11-23), sampled data",
            variable_steps: true,
            units: vec![Unit::si("1", 0, 0, 0, 0)],
            experiment: DefaultExperiment::fixed_step(paper::STOP_TIME, paper::SAMPLE_PERIOD),
            equations: EQUATIONS,
        );
        let mut info = info;
        // FMI 3: a step may return early at the law's sample instants, and the master may take them in
        // Event Mode; their spacing is sample_period.
        info.capabilities.internal_instants = Some(InternalInstants { spacing_variable: "sample_period" });
        ModelDescription::new(info, Var::table()).expect("the controller's variable table follows the FMI rules")
    })
}

/// The longest horizon, in samples, that an exponential-sum design covers. The design measures its
/// weight error at every lag, about 50 ns a lag, so that no design takes more than about half a second;
/// a longer experiment runs on, with the accuracy bound stated up to this horizon only.
pub const MAX_DESIGN_HORIZON: usize = 10_000_000;
/// FullGl keeps every sample and sums them all at every step: at this many samples a step costs about
/// 1 ms and the six memories hold about 150 MB. A longer experiment is refused; SoeGl has no such limit.
pub const MAX_FULL_SAMPLES: usize = 1_000_000;
/// ShortMemory keeps its window and the window's weights: six memories of this length hold about 100 MB.
pub const MAX_SHORT_LENGTH: usize = 1_000_000;

/// The largest gain declared: with the other settings at their defaults u stays far from overflowing.
pub const MAX_GAIN: f64 = 1e12;

/// The samples from the start to the stop time, counted in f64 so that no size overflows.
fn experiment_samples(h: f64, start: f64, stop: f64) -> f64 {
    ((stop - start) / h).ceil() + 2.0
}

/// The memory for the settings; the SoeGl horizon is the experiment's length when a stop time is
/// defined, at most [`MAX_DESIGN_HORIZON`].
pub fn memory_choice(v: &Values, start: f64, stop: Option<f64>) -> Result<MemoryChoice, String> {
    let h = v.real(Var::SamplePeriod);
    let samples = stop.map(|stop| experiment_samples(h, start, stop));
    match v.integer(Var::MemoryMode) {
        1 => match samples {
            Some(n) if n > MAX_FULL_SAMPLES as f64 => Err(format!(
                "memory = 1 (FullGl) keeps every sample, at most {MAX_FULL_SAMPLES}; the experiment from {} to the stop time {} \
                 at sample_period = {} has {}: use memory = 2 (SoeGl)",
                number(start),
                number(stop.unwrap_or(start)),
                number(h),
                number(n)
            )),
            _ => Ok(MemoryChoice::Full),
        },
        mode @ (2 | 4) => {
            let horizon = match samples {
                Some(n) => n.min(MAX_DESIGN_HORIZON as f64) as usize,
                None => v.integer(Var::MemoryHorizon) as usize,
            };
            let method = if mode == 2 { SoeMethod::Trapezoidal } else { SoeMethod::Balanced };
            Ok(MemoryChoice::SumOfExponentials { tolerance: v.real(Var::MemoryTolerance), horizon, method })
        }
        3 => Ok(MemoryChoice::Short { length: v.integer(Var::MemoryLength) as usize }),
        other => Err(format!("memory {other} is not 1 (FullGl), 2 (SoeGl), 3 (ShortMemory) or 4 (SoeGlBalanced)")),
    }
}

/// The memory factories made so far in this library, newest last: a design is computed once per
/// distinct order and memory setting and then shared by every instance, initialization and restore.
static FACTORIES: LibraryStatic<Mutex<Vec<MemoryFactory>>> = LibraryStatic::new();
const CACHED_FACTORIES: usize = 16;

/// Whether a memory factory was designed by this call or taken from the library's cache.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Provenance {
    Designed,
    Reused,
}

pub fn memory_factory(settings: &Settings) -> Result<(MemoryFactory, Provenance), String> {
    let order = settings.gains.mu - 2.0;
    let cache = FACTORIES.get_or_init(|| Mutex::new(Vec::new()));
    let lock = || cache.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let fits = |f: &MemoryFactory| f.order.to_bits() == order.to_bits() && f.choice == settings.memory;
    if let Some(found) = lock().iter().find(|f| fits(f)) {
        return Ok((found.clone(), Provenance::Reused));
    }
    let made = Law::factory(settings)?;
    let mut factories = lock();
    if !factories.iter().any(fits) {
        if factories.len() == CACHED_FACTORIES {
            factories.remove(0);
        }
        factories.push(made.clone());
    }
    Ok((made, Provenance::Designed))
}

pub fn settings(v: &Values, start: f64, stop: Option<f64>) -> Result<Settings, String> {
    let mode = match v.integer(Var::ControlMode) {
        1 => Mode::Fosmc,
        2 => Mode::FosmcStc,
        other => return Err(format!("mode {other} is neither 1 (FOSMC) nor 2 (FOSMC+STC)")),
    };
    Ok(Settings {
        mode,
        gains: Gains {
            alpha: v.real(Var::Alpha),
            beta: v.real(Var::Beta),
            gamma: v.real(Var::Gamma),
            k_s: v.real(Var::Ks),
            mu: v.real(Var::Mu),
            exponent_r: v.real(Var::ExponentR),
            exponent_m: v.real(Var::ExponentM),
            k_1: v.real(Var::K1),
            k_2: v.real(Var::K2),
        },
        reference: Reference {
            x_amplitude: v.real(Var::XdAmplitude),
            x_frequency: v.real(Var::XdFrequency),
            y_amplitude: v.real(Var::YdAmplitude),
            y_frequency: v.real(Var::YdFrequency),
        },
        nominal: Coefficients {
            omega_x2: v.real(Var::NominalOmegaX2),
            omega_y2: v.real(Var::NominalOmegaY2),
            omega_xy: v.real(Var::NominalOmegaXy),
            d_xx: v.real(Var::NominalDxx),
            d_yy: v.real(Var::NominalDyy),
            d_xy: v.real(Var::NominalDxy),
        },
        nominal_omega_z: v.real(Var::NominalOmegaZ),
        sample_period: v.real(Var::SamplePeriod),
        implicit: v.boolean(Var::Implicit),
        memory: memory_choice(v, start, stop)?,
    })
}

fn measurement(v: &Values) -> Measurement {
    let [qx, qy, vx, vy, ex, ey] = v.reals_of([Var::Qx, Var::Qy, Var::Vx, Var::Vy, Var::EHatX, Var::EHatY]);
    Measurement { q: Vector2::new(qx, qy), v: Vector2::new(vx, vy), disturbance: Vector2::new(ex, ey) }
}

#[derive(Clone, Debug)]
pub struct FosmcStcController {
    law: Option<Law>,
    /// The sample evaluated at grid instant k with the current inputs, committed by the next fmi2DoStep.
    pending: Option<(u64, Sample)>,
    /// Whether the master's stepping off the grid has been logged.
    coarse_logged: bool,
}

/// How far a communication point may be from a grid instant and still be that instant, relative to the
/// sample period: a master that sums a step of 1e-4 for 1e7 steps drifts by 1.8e-3 periods (measured),
/// five times less, and a master's clamped last step (9e-14 at stop 1) is far below it.
pub const GRID_TOLERANCE: f64 = 0.01;

/// The most samples one fmi2DoStep takes (about 0.1 s of work with SoeGl): a longer step is discarded.
pub const MAX_SAMPLES_PER_STEP: u64 = 1_000_000;

/// The law's k-th sample time t_0 + k h: the grid is the controller's, whatever steps the master takes.
fn grid_instant(start: f64, k: u64, h: f64) -> f64 {
    start + k as f64 * h
}

fn on_grid(time: f64, instant: f64, h: f64) -> bool {
    (time - instant).abs() <= GRID_TOLERANCE * h
}

/// What the experiment asks of the memory beyond its design: the time from which its bound is no
/// longer guaranteed, for the log.
fn horizon_note(settings: &Settings, start: f64, stop: Option<f64>) -> Option<String> {
    let MemoryChoice::SumOfExponentials { horizon, .. } = settings.memory else { return None };
    let h = settings.sample_period;
    let covered = start + horizon as f64 * h;
    match stop {
        Some(stop) if experiment_samples(h, start, stop) <= horizon as f64 => None,
        Some(stop) => Some(format!(
            "the experiment to the stop time {} is longer than the longest design ({MAX_DESIGN_HORIZON} samples): \
             the memory's error bound holds to t = {} only",
            number(stop),
            number(covered)
        )),
        None => Some(format!(
            "no stop time: the memory is designed for memory_horizon = {horizon} samples; its error bound holds to t = {} only",
            number(covered)
        )),
    }
}

impl FosmcStcController {
    /// The law, made on first use. Of the field, not of `self`, so that `do_step` can read the pending
    /// sample beside it. Inline: at every sample but the first the law is there.
    #[inline]
    fn law_in<'a>(law: &'a mut Option<Law>, ctx: &Context) -> Result<&'a mut Law, Failure> {
        match law {
            Some(made) => Ok(made),
            none => Self::make_law(none, ctx),
        }
    }

    #[cold]
    fn make_law<'a>(law: &'a mut Option<Law>, ctx: &Context) -> Result<&'a mut Law, Failure> {
        // No parameter is tunable: the settings change only before the end of initialization, where
        // `calculate` starts the law anew, and with an FMU state, which brings its own law.
        let wanted = settings(ctx.values, ctx.start_time, ctx.stop_time)?;
        let (factory, provenance) = memory_factory(&wanted)?;
        let how = match provenance {
            Provenance::Designed => "designed now",
            Provenance::Reused => "reused: designed once for these settings in this process",
        };
        ctx.log_event(&format!("{} ({how})", factory.describe(wanted.sample_period)));
        if let Some(note) = horizon_note(&wanted, ctx.start_time, ctx.stop_time) {
            ctx.log_event(&note);
        }
        let capacity = match (wanted.memory, ctx.stop_time) {
            (MemoryChoice::Full, Some(stop)) => experiment_samples(wanted.sample_period, ctx.start_time, stop) as usize,
            _ => 0,
        };
        Ok(law.insert(Law::new(wanted, factory, capacity)?))
    }

    /// Takes every grid instant from the current time up to the end of the step (the end excluded: its
    /// sample follows the inputs set there). The instant at the current time uses the sample evaluated
    /// with the inputs set there; the others, which a coarse or off-grid step passes, the inputs held since
    /// the step began.
    fn take_samples(&mut self, ctx: &mut Context, step: f64) -> Result<(), Failure> {
        let held = measurement(ctx.values);
        let (time, start) = (ctx.time, ctx.start_time);
        let end = time + step;
        let law = Self::law_in(&mut self.law, ctx)?;
        let pending = &self.pending;
        let h = law.settings.sample_period;
        let passed = (end - grid_instant(start, law.samples(), h)) / h;
        if passed > MAX_SAMPLES_PER_STEP as f64 {
            return Err(Failure::discard(format!(
                "the step from {} by {} passes {} sample instants of sample_period = {}, more than {MAX_SAMPLES_PER_STEP} in one call: \
                 take shorter steps",
                number(time),
                number(step),
                number(passed.floor()),
                number(h)
            )));
        }
        let mut taken = 0u64;
        let mut held_samples = 0u64;
        loop {
            let k = law.samples();
            let instant = grid_instant(start, k, h);
            if instant >= end - GRID_TOLERANCE * h {
                break;
            }
            let evaluated;
            let sample = match pending {
                Some((j, sample)) if *j == k && on_grid(time, instant, h) => sample,
                _ => {
                    held_samples += 1;
                    evaluated = law.evaluate(instant, &held);
                    Self::check(&evaluated, instant)?;
                    &evaluated
                }
            };
            if law.settings.memory == MemoryChoice::Full && k >= MAX_FULL_SAMPLES as u64 {
                return Err(Failure::discard(format!(
                    "memory = 1 (FullGl) holds its limit of {MAX_FULL_SAMPLES} samples; use memory = 2 (SoeGl) for longer runs"
                )));
            }
            law.commit(sample);
            Self::write_outputs(ctx.values, sample);
            taken += 1;
            if let MemoryChoice::SumOfExponentials { horizon, .. } = law.settings.memory
                && law.samples() == horizon as u64 + 1
            {
                ctx.log_event(&format!(
                        "t = {}: past the memory design's horizon of {horizon} samples; its error bound is no longer guaranteed",
                        number(instant)
                    ));
            }
        }
        if taken > 1 && !self.coarse_logged {
            // A master that exchanges data less often than the law samples opens the loop for the samples
            // in between: the first such step says so, once, as a warning every tool shows. (A step from
            // off the grid that passes one instant holds the measurement for less than a period: no warning.)
            self.coarse_logged = true;
            return Err(Failure::warning(format!(
                "the step from {} by {} takes {taken} samples of sample_period = {}, {held_samples} of them with the \
                 measurement held since the step began: the loop is open between communication points. Step at \
                 sample_period, or set sample_period to the communication step (warned once)",
                number(time),
                number(step),
                number(h)
            )));
        }
        Ok(())
    }

    /// Refuses a sample with an output that is not a finite number. By reference: a Sample is some
    /// 200 bytes, which a move would copy at every step.
    fn check(sample: &Sample, time: f64) -> Result<(), Failure> {
        for (name, x) in [("u", sample.u), ("s", sample.s), ("e", sample.e), ("q_d", sample.q_d)] {
            if !x.iter().all(|c| c.is_finite()) {
                return Err(Failure::error(format!("{name} left the finite numbers at t = {}", number(time))));
            }
        }
        Ok(())
    }

    fn write_outputs(v: &mut Values, sample: &Sample) {
        v.set_reals([
            (Var::Ux, sample.u[0]),
            (Var::Uy, sample.u[1]),
            (Var::Xd, sample.q_d[0]),
            (Var::Yd, sample.q_d[1]),
            (Var::ErrorX, sample.e[0]),
            (Var::ErrorY, sample.e[1]),
            (Var::Sx, sample.s[0]),
            (Var::Sy, sample.s[1]),
        ]);
    }
}

impl Model for FosmcStcController {
    fn description() -> &'static ModelDescription {
        description()
    }

    fn new(_values: &Values) -> Self {
        FosmcStcController { law: None, pending: None, coarse_logged: false }
    }

    fn calculate(&mut self, ctx: &mut Context, phase: Phase) -> Result<(), Failure> {
        if phase == Phase::Initialization {
            // The settings are final only at the end of initialization: start from an empty memory.
            self.law = None;
            self.coarse_logged = false;
        }
        let m = measurement(ctx.values);
        let (time, start) = (ctx.time, ctx.start_time);
        let law = Self::law_in(&mut self.law, ctx)?;
        let (modes, weight_error) = (law.memory().modes(), law.memory().weight_error());
        let k = law.samples();
        let instant = grid_instant(start, k, law.settings.sample_period);
        if phase == Phase::Simulation && !on_grid(time, instant, law.settings.sample_period) {
            // Between grid instants the outputs hold those of the last sample.
            return Ok(());
        }
        // Evaluated where it is kept until the step commits it: a Sample moved there would be copied.
        let (_, sample) = self.pending.insert((k, law.evaluate(instant, &m)));
        if let Err(failure) = Self::check(sample, instant) {
            self.pending = None;
            return Err(failure);
        }
        let v = &mut *ctx.values;
        Self::write_outputs(v, sample);
        v.set_integer(Var::MemoryModes, modes as i32);
        v.set_real(Var::MemoryWeightError, weight_error);
        Ok(())
    }

    fn do_step(&mut self, ctx: &mut Context, step: f64) -> Result<(), Failure> {
        let outcome = self.take_samples(ctx, step);
        // Taken or not, it was evaluated for the inputs of this step's start.
        self.pending = None;
        outcome
    }

    /// The next sample instant after `time`: one within the grid tolerance of `time` is `time` itself.
    fn next_event_time(&self, time: f64, start_time: f64) -> Option<f64> {
        let law = self.law.as_ref()?;
        let h = law.settings.sample_period;
        // The instants before `time` are taken; at most two more are looked at.
        let mut k = law.samples().max(((time - start_time) / h).floor().max(0.0) as u64);
        while grid_instant(start_time, k, h) <= time + GRID_TOLERANCE * h {
            k += 1;
        }
        Some(grid_instant(start_time, k, h))
    }

    fn at_event(&self, time: f64, start_time: f64) -> bool {
        self.law.as_ref().is_some_and(|law| {
            let h = law.settings.sample_period;
            on_grid(time, grid_instant(start_time, ((time - start_time) / h).round().max(0.0) as u64, h), h)
        })
    }

    fn write_state(&self, _ctx: &StateContext, out: &mut StateWriter) {
        match &self.law {
            None => out.bool(false),
            Some(law) => {
                out.bool(true);
                law.write_state(out);
            }
        }
    }

    fn read_state(&mut self, ctx: &StateContext, input: &mut StateReader) -> Result<(), String> {
        self.pending = None;
        if !input.bool()? {
            self.law = None;
            return Ok(());
        }
        let wanted = settings(ctx.values, ctx.start_time, ctx.stop_time)?;
        let (factory, _) = memory_factory(&wanted)?;
        let mut law = Law::new(wanted, factory, 0)?;
        law.read_state(input)?;
        self.law = Some(law);
        Ok(())
    }
}

fmi2_framework::export_fmi2!(FosmcStcController);
fmi2_framework::export_fmi3!(FosmcStcController);

#[cfg(test)]
mod tests;
