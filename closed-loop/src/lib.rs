//! The closed loop of plant and controller with the models called directly through the framework's
//! safe `Instance` API (no C ABI, no FMI master): the independent cross-check of the fmpy co-simulation.

use fmi2_framework::Instance;
use fmi2_framework::logger::Logger;
use fmi2_framework::model_description::BaseType;
use fosmc_controller::{FosmcStcController, Var as C};
use gyroscope_plant::{GyroscopePlant, Var as P};

/// How the two units exchange values at a communication point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Coupling {
    /// Plant outputs to controller, controller's u to plant, then both step: u_k uses q_k.
    GaussSeidel,
    /// All outputs read first, then all inputs set, then both step: u_k uses q_(k-1).
    Jacobi,
}

#[derive(Clone, Debug)]
pub struct Scenario {
    pub mode: i32,
    pub step: f64,
    pub stop: f64,
    /// E = amplitude [sin t, cos t] through the plant's E inputs.
    pub disturbance_amplitude: f64,
    /// Factors on the plant's stiffnesses and dampings (the controller keeps its nominal model).
    pub stiffness_scale: f64,
    pub damping_scale: f64,
    pub coupling: Coupling,
    /// Further controller parameters by name.
    pub controller_reals: Vec<(String, f64)>,
    pub implicit: bool,
    /// The controller's `memory` (1 FullGl, 2 SoeGl, 3 ShortMemory); None keeps its default.
    pub memory: Option<i32>,
    /// The window of ShortMemory in samples; None keeps the default.
    pub memory_length: Option<i32>,
}

impl Scenario {
    pub fn paper(mode: i32, step: f64, stop: f64) -> Scenario {
        Scenario {
            mode,
            step,
            stop,
            disturbance_amplitude: 0.0,
            stiffness_scale: 1.0,
            damping_scale: 1.0,
            coupling: Coupling::GaussSeidel,
            controller_reals: Vec::new(),
            implicit: true,
            memory: None,
            memory_length: None,
        }
    }
}

/// One row per communication point.
pub const COLUMNS: [&str; 13] = ["time", "x", "y", "v_x", "v_y", "u_x", "u_y", "x_d", "y_d", "e_x", "e_y", "s_x", "s_y"];

pub struct Trace {
    pub rows: Vec<[f64; 13]>,
}

impl Trace {
    pub fn csv(&self) -> String {
        let mut text = COLUMNS.join(",");
        text.push('\n');
        for row in &self.rows {
            let cells: Vec<String> = row.iter().map(|x| format!("{x:e}")).collect();
            text.push_str(&cells.join(","));
            text.push('\n');
        }
        text
    }
}

fn silent<M: fmi2_framework::Model>() -> Instance<M> {
    let logger = Logger::new(None, std::ptr::null_mut(), "closed-loop", false, &M::description().info.log_categories);
    Instance::new(logger, None)
}

fn reals<M: fmi2_framework::Model>(i: &mut Instance<M>, vrs: &[u32]) -> Result<Vec<f64>, String> {
    let mut out = vec![0.0; vrs.len()];
    i.get(BaseType::Real, vrs, &mut out, |v, k| v.reals[k]).map_err(|f| f.message)?;
    Ok(out)
}

fn by_name(name: &str) -> Result<u32, String> {
    fosmc_controller::description()
        .by_name(name)
        .map(|v| v.value_reference)
        .ok_or_else(|| format!("the controller has no variable '{name}'"))
}

pub fn run(s: &Scenario) -> Result<Trace, String> {
    let mut plant = silent::<GyroscopePlant>();
    let mut controller = silent::<FosmcStcController>();
    let fail = |f: fmi2_framework::Failure| f.message;
    for instance_setup in [plant.setup_experiment(None, 0.0, Some(s.stop)), controller.setup_experiment(None, 0.0, Some(s.stop))] {
        instance_setup.map_err(fail)?;
    }
    plant.enter_initialization().map_err(fail)?;
    controller.enter_initialization().map_err(fail)?;
    let physical = gyroscope_plant::dynamics::PhysicalParameters::PAPER;
    plant
        .set_reals(
            &[P::Kxx.into(), P::Kyy.into(), P::Kxy.into(), P::Dxx.into(), P::Dyy.into(), P::Dxy.into()],
            &[
                physical.k_xx * s.stiffness_scale,
                physical.k_yy * s.stiffness_scale,
                physical.k_xy * s.stiffness_scale,
                physical.d_xx * s.damping_scale,
                physical.d_yy * s.damping_scale,
                physical.d_xy * s.damping_scale,
            ],
        )
        .map_err(fail)?;
    controller.set_integers(&[C::ControlMode.into()], &[s.mode]).map_err(fail)?;
    controller.set_booleans(&[C::Implicit.into()], &[s.implicit]).map_err(fail)?;
    for (var, value) in [(C::MemoryMode, s.memory), (C::MemoryLength, s.memory_length)] {
        if let Some(value) = value {
            controller.set_integers(&[var.into()], &[value]).map_err(fail)?;
        }
    }
    let mut vrs = vec![C::SamplePeriod.into()];
    let mut xs = vec![s.step];
    for (name, x) in &s.controller_reals {
        vrs.push(by_name(name)?);
        xs.push(*x);
    }
    controller.set_reals(&vrs, &xs).map_err(fail)?;
    plant.exit_initialization().map_err(fail)?;
    controller.exit_initialization().map_err(fail)?;

    let plant_out: [u32; 4] = [P::X.into(), P::Y.into(), P::Vx.into(), P::Vy.into()];
    let controller_in: [u32; 4] = [C::Qx.into(), C::Qy.into(), C::Vx.into(), C::Vy.into()];
    let controller_out: Vec<u32> = [C::Ux, C::Uy, C::Xd, C::Yd, C::Ex, C::Ey, C::Sx, C::Sy].into_iter().map(u32::from).collect();
    let plant_in: [u32; 4] = [P::Ux.into(), P::Uy.into(), P::Ex.into(), P::Ey.into()];

    let n = (s.stop / s.step).round() as usize;
    let mut rows = Vec::with_capacity(n + 1);
    for k in 0..=n {
        let t = k as f64 * s.step;
        let q = reals(&mut plant, &plant_out)?;
        let c = match s.coupling {
            Coupling::GaussSeidel => {
                controller.set_reals(&controller_in, &q).map_err(fail)?;
                reals(&mut controller, &controller_out)?
            }
            Coupling::Jacobi => {
                let c = reals(&mut controller, &controller_out)?;
                controller.set_reals(&controller_in, &q).map_err(fail)?;
                c
            }
        };
        let mut row = [0.0; 13];
        row[0] = t;
        row[1..5].copy_from_slice(&q);
        row[5..13].copy_from_slice(&c);
        rows.push(row);
        if k == n {
            break;
        }
        let e = [s.disturbance_amplitude * t.sin(), s.disturbance_amplitude * t.cos()];
        plant.set_reals(&plant_in, &[c[0], c[1], e[0], e[1]]).map_err(fail)?;
        plant.do_step(t, s.step).map_err(fail)?;
        controller.do_step(t, s.step).map_err(fail)?;
    }
    Ok(Trace { rows })
}
