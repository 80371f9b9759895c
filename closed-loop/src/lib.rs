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

fn by_name(name: &str) -> Result<u32, String> {
    fosmc_controller::description()
        .by_name(name)
        .map(|v| v.value_reference)
        .ok_or_else(|| format!("the controller has no variable '{name}'"))
}

/// Plant and controller, initialized and connected, stepped one communication point at a time.
pub struct Loop {
    scenario: Scenario,
    plant: Instance<GyroscopePlant>,
    controller: Instance<FosmcStcController>,
    k: usize,
    q: [f64; 4],
    c: [f64; 8],
}

const PLANT_OUT: [P; 4] = [P::X, P::Y, P::Vx, P::Vy];
const CONTROLLER_IN: [C; 4] = [C::Qx, C::Qy, C::Vx, C::Vy];
const CONTROLLER_OUT: [C; 8] = [C::Ux, C::Uy, C::Xd, C::Yd, C::Ex, C::Ey, C::Sx, C::Sy];
const PLANT_IN: [P; 4] = [P::Ux, P::Uy, P::Ex, P::Ey];

fn vrs<const N: usize, V: Into<u32> + Copy>(vars: [V; N]) -> [u32; N] {
    vars.map(Into::into)
}

impl Loop {
    pub fn new(s: &Scenario) -> Result<Loop, String> {
        let mut plant = silent::<GyroscopePlant>();
        let mut controller = silent::<FosmcStcController>();
        let fail = |f: fmi2_framework::Failure| f.message;
        plant.setup_experiment(None, 0.0, Some(s.stop)).map_err(fail)?;
        controller.setup_experiment(None, 0.0, Some(s.stop)).map_err(fail)?;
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
        let mut names = vec![C::SamplePeriod.into()];
        let mut values = vec![s.step];
        for (name, x) in &s.controller_reals {
            names.push(by_name(name)?);
            values.push(*x);
        }
        controller.set_reals(&names, &values).map_err(fail)?;
        plant.exit_initialization().map_err(fail)?;
        controller.exit_initialization().map_err(fail)?;
        Ok(Loop { scenario: s.clone(), plant, controller, k: 0, q: [0.0; 4], c: [0.0; 8] })
    }

    pub fn steps(&self) -> usize {
        (self.scenario.stop / self.scenario.step).round() as usize
    }

    /// Exchanges the values at the current communication point and returns its row; then, unless it is
    /// the last point, steps both units.
    pub fn advance(&mut self) -> Result<[f64; 13], String> {
        let fail = |f: fmi2_framework::Failure| f.message;
        let s = &self.scenario;
        let t = self.k as f64 * s.step;
        read(&mut self.plant, &vrs(PLANT_OUT), &mut self.q)?;
        match s.coupling {
            Coupling::GaussSeidel => {
                self.controller.set_reals(&vrs(CONTROLLER_IN), &self.q).map_err(fail)?;
                read(&mut self.controller, &vrs(CONTROLLER_OUT), &mut self.c)?;
            }
            Coupling::Jacobi => {
                read(&mut self.controller, &vrs(CONTROLLER_OUT), &mut self.c)?;
                self.controller.set_reals(&vrs(CONTROLLER_IN), &self.q).map_err(fail)?;
            }
        }
        let mut row = [0.0; 13];
        row[0] = t;
        row[1..5].copy_from_slice(&self.q);
        row[5..13].copy_from_slice(&self.c);
        if self.k < self.steps() {
            let e = [s.disturbance_amplitude * t.sin(), s.disturbance_amplitude * t.cos()];
            self.plant.set_reals(&vrs(PLANT_IN), &[self.c[0], self.c[1], e[0], e[1]]).map_err(fail)?;
            self.plant.do_step(t, s.step).map_err(fail)?;
            self.controller.do_step(t, s.step).map_err(fail)?;
        }
        self.k += 1;
        Ok(row)
    }
}

fn read<M: fmi2_framework::Model>(i: &mut Instance<M>, vrs: &[u32], out: &mut [f64]) -> Result<(), String> {
    i.get(BaseType::Real, vrs, out, |v, k| v.reals[k]).map_err(|f| f.message)
}

pub fn run(s: &Scenario) -> Result<Trace, String> {
    let mut lp = Loop::new(s)?;
    let n = lp.steps();
    let mut rows = Vec::with_capacity(n + 1);
    for _ in 0..=n {
        rows.push(lp.advance()?);
    }
    Ok(Trace { rows })
}
