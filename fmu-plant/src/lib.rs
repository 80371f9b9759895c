//! The `GyroscopePlant` FMU model: the z-axis MEMS vibratory gyroscope of the paper, section II.

use fmi2_framework::model_description::{DefaultExperiment, ModelDescription, Unit, Variable};
use fmi2_framework::{Context, Failure, Model, Phase, StateContext, StateReader, StateWriter, Values, variable_table};
use gyroscope_dynamics::{Coefficients, Discretization, PhysicalParameters, RampResponse, paper};
use nalgebra::{Vector2, Vector4};

pub const MODEL_IDENTIFIER: &str = "GyroscopePlant";

const P: PhysicalParameters = PhysicalParameters::PAPER;

variable_table! {
    pub enum Var {
        Mass => Variable::parameter("m", "kg", P.mass).described("Proof mass").bounded(Some(1e-12), Some(1e3)),
        Kxx => Variable::parameter("k_xx", "N/m", P.k_xx).described("Spring constant of the x axis").bounded(Some(-1e8), Some(1e8)),
        Kyy => Variable::parameter("k_yy", "N/m", P.k_yy).described("Spring constant of the y axis").bounded(Some(-1e8), Some(1e8)),
        Kxy => Variable::parameter("k_xy", "N/m", P.k_xy).described("Cross-coupling spring constant (fabrication imperfection)").bounded(Some(-1e8), Some(1e8)),
        Dxx => Variable::parameter("d_xx", "N.s/m", P.d_xx).described("Damping of the x axis").bounded(Some(-10.0), Some(1e3)),
        Dyy => Variable::parameter("d_yy", "N.s/m", P.d_yy).described("Damping of the y axis").bounded(Some(-10.0), Some(1e3)),
        Dxy => Variable::parameter("d_xy", "N.s/m", P.d_xy).described("Cross-coupling damping (fabrication imperfection)").bounded(Some(-10.0), Some(10.0)),
        Omega0 => Variable::parameter("omega_0", "rad/s", P.omega_0).described("Reference frequency: model time is omega_0 times physical time").bounded(Some(1.0), Some(1e9)),
        Q0 => Variable::parameter("q_0", "m", P.q_0).described("Reference length: positions are in units of q_0").bounded(Some(1e-15), Some(1.0)),
        X0 => Variable::parameter("x0", "1", 0.5).described("Initial x position (nondimensional)").bounded(Some(-1e6), Some(1e6)),
        Y0 => Variable::parameter("y0", "1", 0.5).described("Initial y position (nondimensional)").bounded(Some(-1e6), Some(1e6)),
        Vx0 => Variable::parameter("v_x0", "1", 0.0).described("Initial x velocity (nondimensional)").bounded(Some(-1e6), Some(1e6)),
        Vy0 => Variable::parameter("v_y0", "1", 0.0).described("Initial y velocity (nondimensional)").bounded(Some(-1e6), Some(1e6)),
        OmegaX2 => Variable::calculated("omega_x2", "1").described("omega_x^2 = k_xx / (m omega_0^2), eq. (7)")
            .initially_from(&[Mass.into(), Kxx.into(), Omega0.into()]),
        OmegaY2 => Variable::calculated("omega_y2", "1").described("omega_y^2 = k_yy / (m omega_0^2), eq. (7)")
            .initially_from(&[Mass.into(), Kyy.into(), Omega0.into()]),
        OmegaXy => Variable::calculated("omega_xy", "1").described("omega_xy = k_xy / (m omega_0^2), eq. (7)")
            .initially_from(&[Mass.into(), Kxy.into(), Omega0.into()]),
        DnXx => Variable::calculated("dn_xx", "1").described("Nondimensional damping d_xx / (m omega_0), eq. (5)")
            .initially_from(&[Mass.into(), Dxx.into(), Omega0.into()]),
        DnYy => Variable::calculated("dn_yy", "1").described("Nondimensional damping d_yy / (m omega_0), eq. (5)")
            .initially_from(&[Mass.into(), Dyy.into(), Omega0.into()]),
        DnXy => Variable::calculated("dn_xy", "1").described("Nondimensional damping d_xy / (m omega_0), eq. (5)")
            .initially_from(&[Mass.into(), Dxy.into(), Omega0.into()]),
        ForceScale => Variable::calculated("force_scale", "N").described("Force of one unit of u or E: m omega_0^2 q_0, eq. (6)")
            .initially_from(&[Mass.into(), Omega0.into(), Q0.into()]),
        Ux => Variable::input("u_x", "1", 0.0).described("Control force along x (nondimensional, eq. 6)"),
        Uy => Variable::input("u_y", "1", 0.0).described("Control force along y (nondimensional, eq. 6)"),
        DisturbanceX => Variable::input("E_x", "1", 0.0).described("External disturbance along x (nondimensional)"),
        DisturbanceY => Variable::input("E_y", "1", 0.0).described("External disturbance along y (nondimensional)"),
        OmegaZ => Variable::input("Omega_z", "1", paper::OMEGA_Z).described("Angular rate about z divided by omega_0 (eq. 5)"),
        // The outputs are the continuous states: each depends on itself and on no input.
        X => Variable::output("x", "1").described("Position along x divided by q_0")
            .depends_on(&[X.into()]).initially_from(&[X0.into()]),
        Y => Variable::output("y", "1").described("Position along y divided by q_0")
            .depends_on(&[Y.into()]).initially_from(&[Y0.into()]),
        Vx => Variable::output("v_x", "1").described("Velocity along x, d x / d(omega_0 t)")
            .depends_on(&[Vx.into()]).initially_from(&[Vx0.into()]),
        Vy => Variable::output("v_y", "1").described("Velocity along y, d y / d(omega_0 t)")
            .depends_on(&[Vy.into()]).initially_from(&[Vy0.into()]),
        DerX => Variable::derivative("der(x)", "1", X.into()).described("d x / d(omega_0 t) = v_x")
            .depends_on(&[Vx.into()]).initially_from(&[Vx0.into()]),
        DerY => Variable::derivative("der(y)", "1", Y.into()).described("d y / d(omega_0 t) = v_y")
            .depends_on(&[Vy.into()]).initially_from(&[Vy0.into()]),
        DerVx => Variable::derivative("der(v_x)", "1", Vx.into()).described("Acceleration along x, eq. (10)")
            .depends_on(&[X.into(), Y.into(), Vx.into(), Vy.into(), Ux.into(), DisturbanceX.into(), OmegaZ.into()])
            .initially_from(&ACCELERATION_KNOWNS_X),
        DerVy => Variable::derivative("der(v_y)", "1", Vy.into()).described("Acceleration along y, eq. (10)")
            .depends_on(&[X.into(), Y.into(), Vx.into(), Vy.into(), Uy.into(), DisturbanceY.into(), OmegaZ.into()])
            .initially_from(&ACCELERATION_KNOWNS_Y),
    }
}

/// What the initial accelerations follow from: the parameters of K_b and D, the initial state, the
/// force along the axis and Omega_z.
const ACCELERATION_PARAMETERS: [Var; 12] = [
    Var::Mass,
    Var::Kxx,
    Var::Kyy,
    Var::Kxy,
    Var::Dxx,
    Var::Dyy,
    Var::Dxy,
    Var::Omega0,
    Var::X0,
    Var::Y0,
    Var::Vx0,
    Var::Vy0,
];
const ACCELERATION_KNOWNS_X: [u32; 15] = knowns(ACCELERATION_PARAMETERS, [Var::Ux, Var::DisturbanceX, Var::OmegaZ]);
const ACCELERATION_KNOWNS_Y: [u32; 15] = knowns(ACCELERATION_PARAMETERS, [Var::Uy, Var::DisturbanceY, Var::OmegaZ]);

const fn knowns(parameters: [Var; 12], inputs: [Var; 3]) -> [u32; 15] {
    let mut all = [0; 15];
    let mut i = 0;
    while i < 12 {
        all[i] = parameters[i] as u32;
        i += 1;
    }
    while i < 15 {
        all[i] = inputs[i - 12] as u32;
        i += 1;
    }
    all
}

const STATES: [Var; 4] = [Var::X, Var::Y, Var::Vx, Var::Vy];
const DERIVATIVES: [Var; 4] = [Var::DerX, Var::DerY, Var::DerVx, Var::DerVy];

const EQUATIONS: &str = r#"<p>Nondimensional dynamics (eqs. 8-10 of Rahmani, <i>New compound fractional sliding mode control and
super-twisting control of a MEMS gyroscope</i>), with time scaled by &omega;<sub>0</sub> and position by q<sub>0</sub>:</p>
<pre>q'' = -(D + 2 &Omega;) q' - K<sub>b</sub> q + u + E,   q = [x, y]
K<sub>b</sub> = [[omega_x2, omega_xy], [omega_xy, omega_y2]],  D = [[dn_xx, dn_xy], [dn_xy, dn_yy]],  &Omega; = [[0, -Omega_z], [Omega_z, 0]]
omega_x2 = k_xx/(m omega_0^2), omega_xy = k_xy/(m omega_0^2), dn_xx = d_xx/(m omega_0), u = u*/(m omega_0^2 q_0)</pre>
<p>Each communication step is integrated exactly for inputs held constant over the step (zero-order hold):
z(t+h) = &Phi;(h) z(t) + &Gamma;(h) (u + E) with [&Phi; &Gamma;; 0 I] = exp([[A, B], [0, 0]] h), z = [x, y, v_x, v_y].
The matrix exponential is recomputed only when h, Omega_z or a parameter changes. Any positive step, variable steps included.</p>
<p>Input interpolation (canInterpolateInputs): a first derivative set by fmi2SetRealInputDerivatives on u_x, u_y, E_x or E_y
applies over the next communication step, u(t<sub>c</sub> + s) = u(t<sub>c</sub>) + u' s, and is integrated exactly
(a first-order hold: z(t+h) gains &Psi;<sub>2</sub> B (u' + E'), &Psi;<sub>2</sub> = &int;<sub>0</sub><sup>h</sup> e<sup>A(h-s)</sup> s ds).
At the end of the step the input holds the value it reached, u + u' h, and its derivative is zero until set again.
Omega_z enters A itself and is always held: a derivative on it is refused.
fmi2GetRealOutputDerivatives gives the first derivatives of x, y, v_x, v_y at the communication point: v_x, v_y and eq. (10).</p>
<p>Model Exchange: the continuous states are x, y, v_x, v_y with derivatives der(x), der(y), der(v_x), der(v_y); no events.
fmi2GetDirectionalDerivative gives the exact Jacobian in both interfaces: A and B of eq. (10), and the Omega_z column
d der(v_x)/d Omega_z = 2 v_y, d der(v_y)/d Omega_z = -2 v_x.</p>
<p>Time in this FMU is the nondimensional time &omega;<sub>0</sub>t: one unit is 1/&omega;<sub>0</sub> = 1 ms at the default &omega;<sub>0</sub>.</p>"#;

pub fn description() -> &'static ModelDescription {
    static DESCRIPTION: fmi2_framework::LibraryStatic<ModelDescription> = fmi2_framework::LibraryStatic::new();
    DESCRIPTION.get_or_init(|| {
        let mut info = fmi2_framework::model_info!(
            identifier: MODEL_IDENTIFIER,
            description: "Z-axis MEMS vibratory gyroscope (Rahmani, eqs. 1-10), nondimensional, exact zero-order-hold integration",
            variable_steps: true,
            units: vec![
                Unit::si("1", 0, 0, 0, 0),
                Unit::si("kg", 1, 0, 0, 0),
                Unit::si("m", 0, 1, 0, 0),
                Unit::si("N", 1, 1, -2, 0),
                Unit::si("N/m", 1, 0, -2, 0),
                Unit::si("N.s/m", 1, 0, -1, 0),
                Unit::si("rad/s", 0, 0, -1, 1),
            ],
            experiment: DefaultExperiment::fixed_step(paper::STOP_TIME, paper::SAMPLE_PERIOD),
            equations: EQUATIONS,
        );
        info.capabilities.model_exchange = true;
        info.capabilities.can_interpolate_inputs = true;
        info.capabilities.max_output_derivative_order = 1;
        info.capabilities.provides_directional_derivative = true;
        ModelDescription::new(info, Var::table()).expect("the plant's variable table follows the FMI rules")
    })
}

#[derive(Clone, Debug)]
pub struct GyroscopePlant {
    /// The last zero-order-hold map, kept while step, Omega_z and parameters stay the same.
    discretization: Option<Discretization>,
    /// The last first-order-hold term, likewise, computed only once an input has a slope.
    ramp: Option<RampResponse>,
}

pub fn physical_parameters(v: &Values) -> PhysicalParameters {
    PhysicalParameters {
        mass: v.real(Var::Mass),
        k_xx: v.real(Var::Kxx),
        k_yy: v.real(Var::Kyy),
        k_xy: v.real(Var::Kxy),
        d_xx: v.real(Var::Dxx),
        d_yy: v.real(Var::Dyy),
        d_xy: v.real(Var::Dxy),
        omega_0: v.real(Var::Omega0),
        q_0: v.real(Var::Q0),
    }
}

fn coefficients(v: &Values) -> Coefficients {
    let [omega_x2, omega_y2, omega_xy, d_xx, d_yy, d_xy] =
        v.reals_of([Var::OmegaX2, Var::OmegaY2, Var::OmegaXy, Var::DnXx, Var::DnYy, Var::DnXy]);
    Coefficients { omega_x2, omega_y2, omega_xy, d_xx, d_yy, d_xy }
}

pub fn state_vector(v: &Values) -> Vector4<f64> {
    Vector4::from(v.reals_of(STATES))
}

/// u + E now, and its slope over the coming step.
fn force_and_slope(v: &Values) -> (Vector2<f64>, Vector2<f64>) {
    let [ux, uy, dx, dy] = v.reals_of([Var::Ux, Var::Uy, Var::DisturbanceX, Var::DisturbanceY]);
    let force = Vector2::new(ux + dx, uy + dy);
    let slope = Vector2::new(
        v.input_slope(Var::Ux) + v.input_slope(Var::DisturbanceX),
        v.input_slope(Var::Uy) + v.input_slope(Var::DisturbanceY),
    );
    (force, slope)
}

/// The acceleration of eq. (10) at state z under a force, refused (as a discarded step or call) where it
/// leaves the finite numbers: a state that large is one the model cannot continue from.
fn acceleration_at(
    v: &Values,
    c: &Coefficients,
    z: &Vector4<f64>,
    force: &Vector2<f64>,
) -> Result<Vector2<f64>, Failure> {
    let omega_z = v.real(Var::OmegaZ);
    let acceleration =
        c.acceleration(omega_z, z.fixed_rows::<2>(0).into_owned(), z.fixed_rows::<2>(2).into_owned(), *force);
    if !acceleration.iter().all(|a| a.is_finite()) {
        return Err(Failure::discard(format!(
            "the acceleration is not finite at x = {}, y = {}, v_x = {}, v_y = {} (Omega_z = {})",
            fmi2_framework::types::number(z[0]),
            fmi2_framework::types::number(z[1]),
            fmi2_framework::types::number(z[2]),
            fmi2_framework::types::number(z[3]),
            fmi2_framework::types::number(omega_z)
        )));
    }
    Ok(acceleration)
}

/// z' = A z + B (u + E): the state derivatives at the current state and inputs.
fn set_derivatives(v: &mut Values) -> Result<(), Failure> {
    let z = state_vector(v);
    let (force, _) = force_and_slope(v);
    let acceleration = acceleration_at(v, &coefficients(v), &z, &force)?;
    write_derivatives(v, &z, &acceleration);
    Ok(())
}

fn write_derivatives(v: &mut Values, z: &Vector4<f64>, acceleration: &Vector2<f64>) {
    let [dx, dy, dvx, dvy] = DERIVATIVES;
    v.set_reals([(dx, z[2]), (dy, z[3]), (dvx, acceleration[0]), (dvy, acceleration[1])]);
}

fn var_of(vr: u32) -> Option<Var> {
    Var::ALL.get(vr as usize).copied()
}

impl Model for GyroscopePlant {
    fn description() -> &'static ModelDescription {
        description()
    }

    fn new(_values: &Values) -> Self {
        GyroscopePlant { discretization: None, ramp: None }
    }

    fn calculate(&mut self, ctx: &mut Context, phase: Phase) -> Result<(), Failure> {
        if phase == Phase::Simulation {
            return set_derivatives(ctx.values);
        }
        let v = &mut *ctx.values;
        let physical = physical_parameters(v);
        physical.check()?;
        let c = physical.nondimensional();
        c.check_finite()?;
        let force_scale = physical.force_scale();
        if !force_scale.is_finite() {
            return Err(Failure::error(format!(
                "force_scale = m omega_0^2 q_0 = {} is not finite",
                fmi2_framework::types::number(force_scale)
            )));
        }
        for (var, x) in [
            (Var::OmegaX2, c.omega_x2),
            (Var::OmegaY2, c.omega_y2),
            (Var::OmegaXy, c.omega_xy),
            (Var::DnXx, c.d_xx),
            (Var::DnYy, c.d_yy),
            (Var::DnXy, c.d_xy),
            (Var::ForceScale, force_scale),
            (Var::X, v.real(Var::X0)),
            (Var::Y, v.real(Var::Y0)),
            (Var::Vx, v.real(Var::Vx0)),
            (Var::Vy, v.real(Var::Vy0)),
        ] {
            v.set_real(var, x);
        }
        set_derivatives(v).map_err(|f| Failure::error(f.message))
    }

    // A step reads inputs, parameters and the state, and writes the state and its derivatives: all that
    // `calculate` computes in simulation.
    const STEP_READS_CALCULATED: bool = false;
    const STEP_LEAVES_CALCULATED: bool = true;

    fn do_step(&mut self, ctx: &mut Context, step: f64) -> Result<(), Failure> {
        let v = &mut *ctx.values;
        let c = coefficients(v);
        let omega_z = v.real(Var::OmegaZ);
        // The maps are kept in place and borrowed, not copied: a step reuses them while nothing changed.
        let d = match &mut self.discretization {
            Some(d) if d.fits(&c, omega_z, step) => d,
            // A step the exact map cannot take leaves the state as it was: the master may retry shorter.
            kept => kept.insert(Discretization::new(c, omega_z, step).map_err(Failure::discard)?),
        };
        let (force, slope) = force_and_slope(v);
        let held = slope == Vector2::zeros();
        let mut z = d.advance(&state_vector(v), &force);
        if !held {
            let ramp = match &mut self.ramp {
                Some(r) if r.fits(&c, omega_z, step) => r,
                kept => kept.insert(RampResponse::new(c, omega_z, step).map_err(Failure::discard)?),
            };
            z += ramp.gain * slope;
        }
        if !z.iter().all(|x| x.is_finite()) {
            return Err(Failure::discard(format!(
                "the state left the finite numbers at t = {}",
                fmi2_framework::types::number(ctx.time + step)
            )));
        }
        // The state derivatives at the end of the step must exist too, with the inputs where they end.
        let acceleration = acceleration_at(v, &c, &z, &if held { force } else { force + slope * step })?;
        let [x, y, vx, vy] = STATES;
        v.set_reals([(x, z[0]), (y, z[1]), (vx, z[2]), (vy, z[3])]);
        // Held inputs end where they began, so these are what `calculate` would write now (STEP_LEAVES_CALCULATED).
        write_derivatives(v, &z, &acceleration);
        Ok(())
    }

    /// Eq. (10) differentiated: A and B, and the Coriolis column of Omega_z. The framework has checked
    /// that `unknown` is an output or a state derivative and `known` an input or a state.
    fn partial_derivative(&self, values: &Values, unknown: u32, known: u32) -> Result<f64, Failure> {
        let (Some(unknown_var), Some(known_var)) = (var_of(unknown), var_of(known)) else {
            return Err(Failure::error(format!("no partial derivative of value reference {unknown} by {known}")));
        };
        if let Some(row) = STATES.iter().position(|&s| s == unknown_var) {
            return Ok(if known_var == STATES[row] { 1.0 } else { 0.0 });
        }
        let row = DERIVATIVES.iter().position(|&d| d == unknown_var).ok_or_else(|| {
            Failure::error(format!("'{}' is no unknown of the plant", description().variables[unknown as usize].name))
        })?;
        if let Some(column) = STATES.iter().position(|&s| s == known_var) {
            return Ok(coefficients(values).state_matrix(values.real(Var::OmegaZ))[(row, column)]);
        }
        let force_row = match known_var {
            Var::Ux | Var::DisturbanceX => 2,
            Var::Uy | Var::DisturbanceY => 3,
            Var::OmegaZ => {
                return Ok(match row {
                    2 => 2.0 * values.real(Var::Vy),
                    3 => -2.0 * values.real(Var::Vx),
                    _ => 0.0,
                });
            }
            _ => {
                return Err(Failure::error(format!(
                    "'{}' is no known of the plant",
                    description().variables[known as usize].name
                )));
            }
        };
        Ok(if row == force_row { 1.0 } else { 0.0 })
    }

    fn interpolates_input(vr: u32) -> bool {
        vr != Var::OmegaZ as u32
    }

    /// The plant's whole state is in its variables; the cached discretization is rebuilt on demand.
    fn write_state(&self, _ctx: &StateContext, _out: &mut StateWriter) {}

    fn read_state(&mut self, _ctx: &StateContext, _input: &mut StateReader) -> Result<(), String> {
        Ok(())
    }
}

fmi2_framework::export_fmi2!(GyroscopePlant, model_exchange);
fmi2_framework::export_fmi3!(GyroscopePlant);

#[cfg(test)]
mod tests;
