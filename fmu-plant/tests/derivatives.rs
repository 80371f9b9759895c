//! The plant's Jacobian, Model Exchange integration, input interpolation and output derivatives through
//! the C ABI, each against a reference written here from eq. (10): a Runge-Kutta integration of the
//! hand-written acceleration, and the hand-written A and B.

mod common;
use common::subject;

use fmi2_types::{FMI2_MODEL_EXCHANGE, fmi2EventInfo, fmi2Status};
use fmu_plant::Var;
use gyroscope_dynamics::{Coefficients, PhysicalParameters};

const OK: fmi2Status = fmi2Status::OK;
const STATES: [Var; 4] = [Var::X, Var::Y, Var::Vx, Var::Vy];
const DERIVATIVES: [Var; 4] = [Var::DerX, Var::DerY, Var::DerVx, Var::DerVy];

fn vrs(vars: &[Var]) -> Vec<u32> {
    vars.iter().map(|&v| v.into()).collect()
}

fn paper() -> Coefficients {
    PhysicalParameters::PAPER.nondimensional()
}

/// Eq. (10) written out: x'' = -dn_xx v_x - dn_xy v_y + 2 Omega_z v_y - omega_x2 x - omega_xy y + f_x, and
/// y'' = -dn_xy v_x - dn_yy v_y - 2 Omega_z v_x - omega_xy x - omega_y2 y + f_y.
fn field(c: &Coefficients, omega_z: f64, z: [f64; 4], f: [f64; 2]) -> [f64; 4] {
    let [x, y, vx, vy] = z;
    [
        vx,
        vy,
        -c.d_xx * vx - c.d_xy * vy + 2.0 * omega_z * vy - c.omega_x2 * x - c.omega_xy * y + f[0],
        -c.d_xy * vx - c.d_yy * vy - 2.0 * omega_z * vx - c.omega_xy * x - c.omega_y2 * y + f[1],
    ]
}

/// The hand-written Jacobian of `field`: d(field)/d[x, y, v_x, v_y, f_x, f_y, Omega_z].
fn jacobian(c: &Coefficients, omega_z: f64, z: [f64; 4]) -> [[f64; 7]; 4] {
    [
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [-c.omega_x2, -c.omega_xy, -c.d_xx, -c.d_xy + 2.0 * omega_z, 1.0, 0.0, 2.0 * z[3]],
        [-c.omega_xy, -c.omega_y2, -c.d_xy - 2.0 * omega_z, -c.d_yy, 0.0, 1.0, -2.0 * z[2]],
    ]
}

/// Classic Runge-Kutta over [0, t_end] with the force a function of time.
fn rk4(c: &Coefficients, omega_z: f64, z: [f64; 4], force: impl Fn(f64) -> [f64; 2], t_end: f64, h: f64) -> [f64; 4] {
    let n = (t_end / h).round() as usize;
    fmi2_conformance::reference::rk4(|t, z| field(c, omega_z, *z, force(t)), 0.0, z, h, n)
}

fn assert_close(got: &[f64], expected: &[f64], tolerance: f64, what: &str) {
    for (i, (g, e)) in got.iter().zip(expected).enumerate() {
        assert!((g - e).abs() <= tolerance * (1.0 + e.abs()), "{what}[{i}]: {g} against {e} (tolerance {tolerance})");
    }
}

/// Directional derivatives are A, B and the Omega_z column, in both interfaces, and the outputs'
/// rows are the identity on the states and zero on the inputs.
#[test]
fn the_jacobian_is_a_and_b() {
    let subject = subject();
    let z = [0.3, -0.2, 1.5, -2.5];
    let omega_z = 0.7;
    let inputs =
        [(Var::Ux, 4.0), (Var::Uy, -1.0), (Var::DisturbanceX, 0.5), (Var::DisturbanceY, 0.25), (Var::OmegaZ, omega_z)];
    let me = subject.me_slave_in(fmi2_conformance::model_exchange::MeReached::ContinuousTimeMode);
    assert_eq!(me.set_continuous_states(&z), OK);
    for (var, value) in inputs {
        assert_eq!(me.set_real(&[var.into()], &[value]), OK);
    }
    let expected = jacobian(&paper(), omega_z, z);
    // Knowns in the columns' order; u and E drive the same column of B.
    let knowns = [
        (Var::X, 0),
        (Var::Y, 1),
        (Var::Vx, 2),
        (Var::Vy, 3),
        (Var::Ux, 4),
        (Var::DisturbanceX, 4),
        (Var::Uy, 5),
        (Var::DisturbanceY, 5),
        (Var::OmegaZ, 6),
    ];
    for (known, column) in knowns {
        let mut out = [0.0; 4];
        assert_eq!(
            me.directional_derivative(&vrs(&DERIVATIVES), &[known.into()], &[1.0], &mut out),
            OK,
            "{}",
            me.last_message()
        );
        let reference: Vec<f64> = expected.iter().map(|row| row[column]).collect();
        assert_close(&out, &reference, 1e-14, &format!("d der / d {known:?}"));
        let mut outputs = [0.0; 4];
        assert_eq!(me.directional_derivative(&vrs(&STATES), &[known.into()], &[1.0], &mut outputs), OK);
        let identity: Vec<f64> = STATES.iter().map(|&s| if s == known { 1.0 } else { 0.0 }).collect();
        assert_eq!(outputs.to_vec(), identity, "d outputs / d {known:?}");
    }

    // The co-simulation instance at a communication point answers the same.
    let cs = subject.slave();
    let start: Vec<(u32, f64)> = [(Var::X0, z[0]), (Var::Y0, z[1]), (Var::Vx0, z[2]), (Var::Vy0, z[3])]
        .iter()
        .map(|&(v, x)| (v.into(), x))
        .collect();
    cs.initialize(0.0, None, &start).unwrap();
    for (var, value) in inputs {
        assert_eq!(cs.set_real(&[var.into()], &[value]), OK);
    }
    let mut out = [0.0; 4];
    assert_eq!(
        cs.directional_derivative(&vrs(&DERIVATIVES), &[Var::OmegaZ.into(), Var::Vy.into()], &[1.0, 2.0], &mut out),
        OK
    );
    let reference: Vec<f64> = expected.iter().map(|row| row[6] + 2.0 * row[3]).collect();
    assert_close(&out, &reference, 1e-14, "co-simulation J [Omega_z + 2 v_y]");
}

/// Model Exchange integrated by the master (Runge-Kutta through fmi2SetContinuousStates and
/// fmi2GetDerivatives over T = 2) agrees with the exact co-simulation steps. The gap is RK4's own error:
/// measured 1.7e-6, 1.1e-7 and 6.7e-9 in v_y at h = 1e-3, 5e-4 and 2.5e-4 (fourth order), so about 4e-10
/// at the h = 1.25e-4 used here.
#[test]
fn model_exchange_integrates_to_the_exact_steps() {
    let subject = subject();
    let force = [0.8, -0.3];
    let start = [0.5, 0.5, 0.0, 0.0];
    let me = fmi2_host::Slave::instantiate_as(&subject.binary, FMI2_MODEL_EXCHANGE, "me", &subject.guid, None, false)
        .unwrap();
    assert_eq!(me.setup_experiment(0.0, Some(2.0)), OK);
    assert_eq!(me.enter_initialization_mode(), OK);
    assert_eq!(me.set_real(&vrs(&[Var::Ux, Var::Uy]), &force), OK);
    assert_eq!(me.exit_initialization_mode(), OK);
    assert_eq!(me.new_discrete_states(&mut fmi2EventInfo::default()), OK);
    assert_eq!(me.enter_continuous_time_mode(), OK);
    let mut z = [0.0; 4];
    assert_eq!(me.continuous_states(&mut z), OK);
    assert_eq!(z, start, "the initial states are x0, y0, v_x0, v_y0");
    let derivative_at = |t: f64, z: &[f64; 4]| {
        assert_eq!(me.set_time(t), OK);
        assert_eq!(me.set_continuous_states(z), OK);
        let mut d = [0.0; 4];
        assert_eq!(me.derivatives(&mut d), OK);
        d
    };
    let h = 1.25e-4;
    for i in 0..16000 {
        z = fmi2_conformance::reference::rk4_step(derivative_at, i as f64 * h, &z, h);
        assert_eq!(me.set_continuous_states(&z), OK);
        assert_eq!(me.completed_integrator_step(), Ok((false, false)));
    }
    assert_eq!(me.terminate(), OK);

    let cs = subject.slave();
    cs.initialize(0.0, Some(2.0), &[]).unwrap();
    assert_eq!(cs.set_real(&vrs(&[Var::Ux, Var::Uy]), &force), OK);
    for k in 0..20 {
        assert_eq!(cs.do_step(k as f64 * 0.1, 0.1), OK);
    }
    let mut exact = [0.0; 4];
    assert_eq!(cs.get_real(&vrs(&STATES), &mut exact), OK);
    assert_close(&z, &exact, 1e-9, "Model Exchange against co-simulation at t = 2");
}

/// A ramp input set with fmi2SetRealInputDerivatives is integrated exactly over coarse steps (h = 0.05):
/// against a Runge-Kutta integration of the ramped force at h = 1e-4 to 1e-10, where the zero-order hold of
/// the same values misses by far more.
#[test]
fn ramp_inputs_are_integrated_exactly() {
    let subject = subject();
    let c = paper();
    let omega_z = 0.1;
    let ramp = |t: f64| [0.4 + 3.0 * t, -0.2 - 1.5 * t];
    let disturbance = |t: f64| [0.0, 0.1 + 0.5 * t];
    let total = |t: f64| {
        let (u, e) = (ramp(t), disturbance(t));
        [u[0] + e[0], u[1] + e[1]]
    };
    let run = |interpolate: bool| {
        let s = subject.slave();
        s.initialize(0.0, Some(1.0), &[]).unwrap();
        let h = 0.05;
        for k in 0..20 {
            let t = k as f64 * h;
            let (u, e) = (ramp(t), disturbance(t));
            assert_eq!(s.set_real(&vrs(&[Var::Ux, Var::Uy, Var::DisturbanceY]), &[u[0], u[1], e[1]]), OK);
            if interpolate {
                let status = s.set_input_derivatives(
                    &vrs(&[Var::Ux, Var::Uy, Var::DisturbanceY]),
                    &[1, 1, 1],
                    &[3.0, -1.5, 0.5],
                );
                assert_eq!(status, OK, "{}", s.last_message());
            }
            assert_eq!(s.do_step(t, h), OK);
        }
        let mut z = [0.0; 4];
        assert_eq!(s.get_real(&vrs(&STATES), &mut z), OK);
        z
    };
    let reference = rk4(&c, omega_z, [0.5, 0.5, 0.0, 0.0], total, 1.0, 1e-4);
    let interpolated = run(true);
    assert_close(&interpolated, &reference, 1e-10, "first-order hold against RK4");
    let held = run(false);
    let miss = held.iter().zip(&reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(miss > 1e-3, "the zero-order hold misses by {miss}: the test tells the two apart");
}

/// How long a derivative applies: over the next step only. The input ends the step at the value it
/// reached and holds it until set again; an FMU state keeps a pending derivative.
#[test]
fn a_derivative_applies_to_the_next_step() {
    let subject = subject();
    let s = subject.slave();
    s.initialize(0.0, None, &[]).unwrap();
    let ux: u32 = Var::Ux.into();
    assert_eq!(s.set_real(&[ux], &[1.0]), OK);
    assert_eq!(s.set_input_derivatives(&[ux], &[1], &[2.0]), OK);
    let mut pending: fmi2_types::fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(s.get_fmu_state(&mut pending), OK);
    let bytes = s.serialize(pending).unwrap();
    assert_eq!(s.do_step(0.0, 0.25), OK);
    let mut u = [0.0];
    assert_eq!(s.get_real(&[ux], &mut u), OK);
    assert_eq!(u[0], 1.5, "u + u' h at the end of the step");
    let mut after_one = [0.0; 4];
    assert_eq!(s.get_real(&vrs(&STATES), &mut after_one), OK);
    assert_eq!(s.do_step(0.25, 0.25), OK);
    assert_eq!(s.get_real(&[ux], &mut u), OK);
    assert_eq!(u[0], 1.5, "held over a step without a derivative");
    // The saved state, serialized and restored, carries the pending derivative.
    let other = subject.slave();
    other.initialize(0.0, None, &[]).unwrap();
    let mut restored: fmi2_types::fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(other.deserialize(&bytes, &mut restored), OK);
    assert_eq!(other.set_fmu_state(restored), OK);
    assert_eq!(other.do_step(0.0, 0.25), OK);
    let mut z = [0.0; 4];
    assert_eq!(other.get_real(&vrs(&STATES), &mut z), OK);
    assert_eq!(z, after_one, "the restored state ramps as the original did");

    // Omega_z enters A itself: a non-zero derivative on it is refused, as are orders other than 1 and
    // non-inputs.
    for (vr, order, reason) in
        [(Var::OmegaZ.into(), 1, "held constant"), (ux, 2, "order 2"), (Var::X.into(), 1, "no input")]
    {
        assert_eq!(s.set_input_derivatives(&[vr], &[order], &[1.0]), fmi2Status::Error, "{reason}");
        assert!(s.last_message().contains(reason), "'{}'", s.last_message());
        assert_eq!(s.reset(), OK);
        s.initialize(0.0, None, &[]).unwrap();
    }
    assert_eq!(s.set_input_derivatives(&[ux], &[1], &[f64::NAN]), fmi2Status::Error);
    assert_eq!(s.reset(), OK);
    s.initialize(0.0, None, &[]).unwrap();
    assert_eq!(
        s.set_input_derivatives(&[Var::OmegaZ.into()], &[1], &[0.0]),
        OK,
        "a zero derivative agrees with the hold"
    );
}

/// fmi2GetRealOutputDerivatives: order 1 of x, y, v_x, v_y is v_x, v_y and eq. (10) at the communication
/// point, with the ramped input at its end value.
#[test]
fn output_derivatives_are_the_state_derivatives() {
    let subject = subject();
    let s = subject.slave();
    s.initialize(0.0, None, &[(Var::Vx0.into(), 0.7)]).unwrap();
    assert_eq!(s.set_real(&vrs(&[Var::Ux, Var::DisturbanceY]), &[2.0, -0.5]), OK);
    assert_eq!(s.set_input_derivatives(&vrs(&[Var::Ux]), &[1], &[4.0]), OK);
    assert_eq!(s.do_step(0.0, 0.5), OK);
    let mut z = [0.0; 4];
    assert_eq!(s.get_real(&vrs(&STATES), &mut z), OK);
    let mut derivatives = [0.0; 4];
    assert_eq!(s.output_derivatives(&vrs(&STATES), &[1; 4], &mut derivatives), OK, "{}", s.last_message());
    let expected = field(&paper(), 0.1, z, [2.0 + 4.0 * 0.5, -0.5]);
    assert_close(&derivatives, &expected, 1e-14, "output derivatives");
    let mut locals = [0.0; 4];
    assert_eq!(s.get_real(&vrs(&DERIVATIVES), &mut locals), OK);
    assert_eq!(locals, derivatives, "the same as the der() variables");
    assert_eq!(
        s.output_derivatives(&vrs(&[Var::X]), &[2], &mut [0.0]),
        fmi2Status::Error,
        "maxOutputDerivativeOrder is 1"
    );
    assert!(s.last_message().contains("maxOutputDerivativeOrder"), "'{}'", s.last_message());
    let s = subject.slave();
    s.initialize(0.0, None, &[]).unwrap();
    assert_eq!(
        s.output_derivatives(&vrs(&[Var::Ux]), &[1], &mut [0.0]),
        fmi2Status::Error,
        "an input has no output derivative"
    );
}

/// States so large that eq. (10) overflows get fmi2Discard with the reason, not an infinite derivative
/// (the fuzzer found such derivatives written into FMU states, which then did not read back); the
/// instance stays usable. A time past the stop time is taken, as variable-step solvers evaluate there
/// (CVode does at the end of a run), and the FMU state taken there reads back.
#[test]
fn derivatives_that_overflow_are_discarded() {
    let subject = subject();
    let me = subject.me_slave_in(fmi2_conformance::model_exchange::MeReached::ContinuousTimeMode);
    assert_eq!(me.set_continuous_states(&[1e307, 0.0, 0.0, 0.0]), OK);
    let mut d = [0.0; 4];
    assert_eq!(me.derivatives(&mut d), fmi2Status::Discard);
    assert!(me.last_message().contains("acceleration is not finite"), "'{}'", me.last_message());
    assert_eq!(me.set_continuous_states(&[0.5, 0.5, 0.0, 0.0]), OK);
    assert_eq!(me.derivatives(&mut d), OK, "usable again: {}", me.last_message());
    let mut state: fmi2_types::fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(me.get_fmu_state(&mut state), OK);
    assert!(me.serialize(state).is_ok());
    assert_eq!(me.free_fmu_state(&mut state), OK);

    let timed =
        fmi2_host::Slave::instantiate_as(&subject.binary, FMI2_MODEL_EXCHANGE, "me", &subject.guid, None, false)
            .unwrap();
    assert_eq!(timed.setup_experiment(0.0, Some(1.0)), OK);
    assert_eq!(timed.enter_initialization_mode(), OK);
    assert_eq!(timed.exit_initialization_mode(), OK);
    assert_eq!(timed.set_time(1.0), OK);
    assert_eq!(timed.set_time(1.0011), OK, "{}", timed.last_message());
    let mut past: fmi2_types::fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(timed.get_fmu_state(&mut past), OK);
    let bytes = timed.serialize(past).unwrap();
    let mut restored: fmi2_types::fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(timed.deserialize(&bytes, &mut restored), OK, "{}", timed.last_message());
    assert_eq!(timed.set_fmu_state(restored), OK);
    assert_eq!(timed.set_time(f64::NAN), fmi2Status::Error);
}

/// The slopes of u and E add: u_x' = 1 with E_x' = 2 gives the bits of u_x' = 3 alone, and not those of
/// u_x' = 1 alone.
#[test]
fn slopes_of_control_and_disturbance_add() {
    let subject = subject();
    let run = |slopes: &[(Var, f64)]| {
        let s = subject.slave();
        s.initialize(0.0, None, &[]).unwrap();
        let (vars, values): (Vec<Var>, Vec<f64>) = slopes.iter().copied().unzip();
        assert_eq!(s.set_input_derivatives(&vrs(&vars), &vec![1; vars.len()], &values), OK, "{}", s.last_message());
        assert_eq!(s.do_step(0.0, 0.1), OK);
        let mut z = [0.0; 4];
        assert_eq!(s.get_real(&vrs(&STATES), &mut z), OK);
        z.map(f64::to_bits)
    };
    assert_eq!(run(&[(Var::Ux, 1.0), (Var::DisturbanceX, 2.0)]), run(&[(Var::Ux, 3.0)]));
    assert_eq!(run(&[(Var::Uy, -1.0), (Var::DisturbanceY, 0.5)]), run(&[(Var::Uy, -0.5)]));
    assert_ne!(run(&[(Var::Ux, 1.0), (Var::DisturbanceX, 2.0)]), run(&[(Var::Ux, 1.0)]));
}

/// A ramp whose end value leaves the finite numbers discards the step (StepFailed) and leaves the input
/// as it was: the input would otherwise hold infinity, which no FMU state can hold. A ramp that ends
/// finite but with an acceleration that overflows is discarded too.
#[test]
fn a_ramp_that_overflows_is_discarded() {
    let subject = subject();
    let s = subject.slave();
    s.initialize(0.0, None, &[]).unwrap();
    // u + E = 0, so the state stays small; u alone would end the step at 1.7e308 + 1e308 * 0.2 = inf.
    assert_eq!(s.set_real(&vrs(&[Var::Ux, Var::DisturbanceX]), &[1.7e308, -1.7e308]), OK);
    assert_eq!(s.set_input_derivatives(&vrs(&[Var::Ux]), &[1], &[1e308]), OK);
    assert_eq!(s.do_step(0.0, 0.2), fmi2Status::Discard);
    assert!(s.last_message().contains("'u_x' would end the step"), "'{}'", s.last_message());
    let mut u = [0.0];
    assert_eq!(s.get_real(&vrs(&[Var::Ux]), &mut u), OK);
    assert_eq!(u[0], 1.7e308);
    assert_eq!(s.do_step(0.0, 0.2), fmi2Status::Error, "StepFailed: no step after a discarded one");
    // The framework's check is of u + u' h itself, with E cancelling u so that the force stays zero:
    // 1e200 + 1e200 * 1e-3 ends finite (u * u' h would not), 0 + 1e308 * 1.9 does not (u + u' + h would).
    for (u, slope, h, taken) in [(1e200, 1e200, 1e-3, true), (0.0, 1e308, 1.9, false)] {
        let s = subject.slave();
        s.initialize(0.0, None, &[]).unwrap();
        assert_eq!(s.set_real(&vrs(&[Var::Ux, Var::DisturbanceX]), &[u, -u]), OK);
        assert_eq!(s.set_input_derivatives(&vrs(&[Var::Ux, Var::DisturbanceX]), &[1, 1], &[slope, -slope]), OK);
        let status = s.do_step(0.0, h);
        if taken {
            assert_eq!(status, OK, "{}", s.last_message());
        } else {
            assert_eq!(status, fmi2Status::Discard);
            assert!(s.last_message().contains("'u_x' would end the step"), "'{}'", s.last_message());
        }
    }

    // Each input ends finite, but the force at the end does not, while the state and A z stay finite:
    // the end force is u + E + (u' + E') h. Two cases, each failing one wrong form of that sum.
    // (a) Large u held, E ramping: 1.7e308 + 1.5e308 * 0.07 overflows (u + E - E' h would not).
    let s = subject.slave();
    s.initialize(0.0, None, &[]).unwrap();
    assert_eq!(s.set_real(&vrs(&[Var::Ux]), &[1.7e308]), OK);
    assert_eq!(s.set_input_derivatives(&vrs(&[Var::DisturbanceX]), &[1], &[1.5e308]), OK);
    assert_eq!(s.do_step(0.0, 0.07), fmi2Status::Discard);
    assert!(s.last_message().contains("acceleration is not finite"), "'{}'", s.last_message());
    // (b) A free x axis (no stiffness) ramped from zero by u' = E' = 6e307 over h = 1.6: the velocity
    // reaches 1.5e308, the end force 1.2e308 * 1.6 overflows (the slope divided by h would not).
    let s = subject.slave();
    s.initialize(0.0, None, &[(Var::Kxx.into(), 0.0), (Var::Kxy.into(), 0.0)]).unwrap();
    assert_eq!(s.set_input_derivatives(&vrs(&[Var::Ux, Var::DisturbanceX]), &[1, 1], &[6e307, 6e307]), OK);
    assert_eq!(s.do_step(0.0, 1.6), fmi2Status::Discard);
    assert!(s.last_message().contains("acceleration is not finite"), "'{}'", s.last_message());
    // The same ramp over a shorter step ends finite and is taken.
    let s = subject.slave();
    s.initialize(0.0, None, &[(Var::Kxx.into(), 0.0), (Var::Kxy.into(), 0.0)]).unwrap();
    assert_eq!(s.set_input_derivatives(&vrs(&[Var::Ux, Var::DisturbanceX]), &[1, 1], &[6e307, 6e307]), OK);
    assert_eq!(s.do_step(0.0, 1.0), OK, "{}", s.last_message());
}
