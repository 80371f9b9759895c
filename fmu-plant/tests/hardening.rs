//! Values the plant accepts never hang it: a step whose exact map the matrix exponential cannot compute
//! is discarded with the reason, through the C ABI of the built binary.

use fmi2_conformance::built_library;
use fmi2_conformance::hardening::{HANG, StateBytes, returns_within};
use fmi2_host::{Binary, Slave};
use fmi2_types::fmi2Status;
use fmu_plant::{Var, description};

fn slave() -> Slave {
    let binary = Binary::load(&built_library("fmu-plant")).unwrap();
    Slave::instantiate(&binary, "hardening", description().guid(), None, false).unwrap()
}

/// One step of h from the default state with the given parameters and Omega_z: the status and message.
fn step_with(parameters: Vec<(Var, f64)>, omega_z: f64, h: f64) -> (fmi2Status, String) {
    returns_within(HANG, "fmi2DoStep", move || {
        let s = slave();
        let reals: Vec<(u32, f64)> = parameters.iter().map(|&(v, x)| (v.into(), x)).collect();
        s.initialize(0.0, None, &reals).unwrap();
        assert_eq!(s.set_real(&[Var::OmegaZ.into()], &[omega_z]), fmi2Status::OK);
        let status = s.do_step(0.0, h);
        (status, s.last_message())
    })
}

#[test]
fn huge_angular_rates_are_discarded_not_hung() {
    // 1e48 to 5e62 hung: the norm estimate overflowed and the squarings never ended.
    for exponent in (40..=70).step_by(2) {
        let omega_z = 10f64.powi(exponent);
        let (status, message) = step_with(vec![], omega_z, 1e-4);
        assert_eq!(status, fmi2Status::Discard, "Omega_z = {omega_z:e}: {message}");
        assert!(
            message.contains("||A h||_1")
                && message.contains("exceeds 1000000")
                && message.contains(&format!("Omega_z = {omega_z:e}")),
            "{message}"
        );
        assert!(message.len() < 400, "numbers print short: {message}");
    }
    let (status, message) = step_with(vec![], 5e62, 1e-4);
    assert_eq!(status, fmi2Status::Discard, "{message}");
}

/// d_xx = 1e45 hung the step. It is outside the declared range now; within it, the most damping on a long
/// step is discarded with the reason, not hung.
#[test]
fn huge_damping_is_discarded_not_hung() {
    let s = slave();
    assert_eq!(s.set_real(&[Var::Dxx.into()], &[1e45]), fmi2Status::Error);
    assert!(s.last_message().contains("of 'd_xx'"), "{}", s.last_message());
    let (status, message) = step_with(vec![(Var::Dxx, 1e3)], 0.1, 100.0);
    assert_eq!(status, fmi2Status::Discard, "{message}");
    assert!(message.contains("largest coefficient 5555555.5"), "{message}");
}

/// A stiffness that overflows the scales is outside the declared range, when set and in an FMU state.
#[test]
fn a_parameter_that_overflows_the_scales_is_refused() {
    let s = slave();
    assert_eq!(s.set_real(&[Var::Kxx.into()], &[1.7e308]), fmi2Status::Error);
    assert!(
        s.last_message().contains("1.7e308 is outside the range [-100000000, 100000000] of 'k_xx'"),
        "{}",
        s.last_message()
    );
    let s = slave();
    s.initialize(0.0, None, &[]).unwrap();
    let mut state = std::ptr::null_mut();
    assert_eq!(s.get_fmu_state(&mut state), fmi2Status::OK);
    let bytes = s.serialize(state).unwrap();
    let crafted = StateBytes::open(description(), &bytes).set_real(Var::Kxx.into(), 1.7e308).seal();
    let mut restored = std::ptr::null_mut();
    assert_eq!(s.deserialize(&crafted, &mut restored), fmi2Status::Error);
    assert!(s.last_message().contains("of 'k_xx'"), "{}", s.last_message());
}

/// Below the norm limit the map is computed and right: one step of h equals 64 steps of h / 64 (the
/// semigroup property of the exact map), at ||A h||_1 near 1e5.
#[test]
fn long_steps_below_the_limit_are_exact() {
    let run = |steps: usize, h: f64| {
        let s = slave();
        s.initialize(0.0, None, &[]).unwrap();
        assert_eq!(s.set_real(&[Var::OmegaZ.into()], &[300.0]), fmi2Status::OK);
        for k in 0..steps {
            assert_eq!(s.do_step(k as f64 * h, h), fmi2Status::OK, "{}", s.last_message());
        }
        let mut z = [0.0; 4];
        assert_eq!(
            s.get_real(&[Var::X.into(), Var::Y.into(), Var::Vx.into(), Var::Vy.into()], &mut z),
            fmi2_types::fmi2Status::OK
        );
        z
    };
    let one = run(1, 100.0);
    let many = run(64, 100.0 / 64.0);
    for (a, b) in one.iter().zip(&many) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{one:?} vs {many:?}");
    }
}

/// An FMU state with a valid checksum and such an Omega_z is accepted (the value is finite and the
/// input has no declared range) and its next step is discarded, not hung.
#[test]
fn a_state_with_a_huge_angular_rate_does_not_hang_the_next_step() {
    let (status, message) = returns_within(HANG, "a restored state's step", || {
        let s = slave();
        s.initialize(0.0, None, &[]).unwrap();
        let mut state = std::ptr::null_mut();
        assert_eq!(s.get_fmu_state(&mut state), fmi2Status::OK);
        let bytes = s.serialize(state).unwrap();
        let crafted = StateBytes::open(description(), &bytes).set_real(Var::OmegaZ.into(), 1e50).seal();
        let mut restored = std::ptr::null_mut();
        assert_eq!(s.deserialize(&crafted, &mut restored), fmi2Status::OK, "{}", s.last_message());
        assert_eq!(s.set_fmu_state(restored), fmi2Status::OK);
        (s.do_step(0.0, 1e-4), s.last_message())
    });
    assert_eq!(status, fmi2Status::Discard, "{message}");
}

/// Finite seeds whose product overflows: the directional derivative is discarded with the reason, as
/// fmi2GetDerivatives discards a non-finite result, and the output array is left as it was.
#[test]
fn a_directional_derivative_that_overflows_is_discarded() {
    let s = slave();
    s.initialize(0.0, None, &[]).unwrap();
    let unknowns = [Var::Vx.into(), Var::Vy.into()];
    let mut answer = [7.0, 7.0];
    // d(der v_x)/d(u_x) = 1: two seeds of 1e308 on u_x, each finite, sum to infinity.
    let status = s.directional_derivative(
        &[Var::DerVx.into(), Var::DerVy.into()],
        &[Var::Ux.into(), Var::Ux.into()],
        &[1e308, 1e308],
        &mut answer,
    );
    assert_eq!(status, fmi2Status::Discard, "{}", s.last_message());
    assert!(s.last_message().contains("not finite"), "{}", s.last_message());
    assert_eq!(answer, [7.0, 7.0], "a discarded call changes nothing");
    let status = s.directional_derivative(&unknowns, &[Var::Ux.into()], &[1.0], &mut answer);
    assert_eq!(status, fmi2Status::OK, "{}", s.last_message());
}
