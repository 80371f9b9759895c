//! The built `GyroscopePlant` binary driven through its C ABI, as a simulator drives it.

mod common;
use common::subject;

use fmi2_host::{FUNCTION_NAMES, MODEL_EXCHANGE_FUNCTION_NAMES};
use fmu_plant::Var;

#[test]
fn exports_all_44_functions() {
    assert_eq!(FUNCTION_NAMES.len() + MODEL_EXCHANGE_FUNCTION_NAMES.len(), 44);
    // Binary::load resolves every co-simulation name or fails, and the Model Exchange ones where all exist.
    assert!(subject().binary.model_exchange.is_some(), "the plant exports the 10 Model Exchange functions");
}

fmi2_conformance::conformance_tests!(subject, steps = 200);
fmi2_conformance::conformance_tests_fmi3!(subject, steps = 200);

/// A state that overflows makes the step fail (fmi2Discard, StepFailed): still readable and terminable.
#[test]
fn overflow_fails_the_step_without_crashing() {
    use fmi2_types::fmi2Status;
    let s = subject().slave();
    // A negative stiffness makes the x axis unstable: x grows like exp(18.8 t) until it overflows.
    s.initialize(0.0, None, &[(Var::Kxx.into(), -63.955)]).unwrap();
    let mut t = 0.0;
    let status = loop {
        let status = s.do_step(t, 1.0);
        t += 1.0;
        if status != fmi2Status::OK || t > 1e3 {
            break status;
        }
    };
    assert_eq!(status, fmi2Status::Discard, "{}", s.last_message());
    assert!(s.last_message().contains("finite"));
    // StepFailed: the status functions answer, the state is readable, and the step can be terminated.
    unsafe {
        let mut step_status = fmi2Status::OK;
        assert_eq!((s.f().get_status)(s.component, fmi2_types::FMI2_DO_STEP_STATUS, &mut step_status), fmi2Status::OK);
        assert_eq!(step_status, fmi2Status::Discard);
        let mut last = 0.0;
        assert_eq!(
            (s.f().get_real_status)(s.component, fmi2_types::FMI2_LAST_SUCCESSFUL_TIME, &mut last),
            fmi2Status::OK
        );
        assert_eq!(last, t - 1.0, "the last successful step ended where the failed one began");
    }
    assert_eq!(s.get_real(&[Var::X.into()], &mut [0.0]), fmi2Status::OK);
    assert_eq!(s.do_step(t, 1.0), fmi2Status::Error, "no step after a failed one");
    assert_eq!(s.get_real(&[Var::X.into()], &mut [0.0]), fmi2Status::OK);
}

/// The same free response through the C ABI as the matrix exponential gives directly.
#[test]
fn outputs_follow_the_discretized_model() {
    use gyroscope_dynamics::{Discretization, PhysicalParameters};
    let s = subject().slave();
    s.initialize(0.0, None, &[(Var::X0.into(), 0.2), (Var::Vy0.into(), -1.0)]).unwrap();
    let d = Discretization::new(PhysicalParameters::PAPER.nondimensional(), 0.1, 0.01).unwrap();
    let mut z = nalgebra::Vector4::new(0.2, 0.5, 0.0, -1.0);
    for k in 0..100 {
        assert_eq!(s.do_step(k as f64 * 0.01, 0.01), fmi2_types::fmi2Status::OK);
        z = d.advance(&z, &nalgebra::Vector2::zeros());
    }
    let mut out = [0.0; 4];
    assert_eq!(
        s.get_real(&[Var::X.into(), Var::Y.into(), Var::Vx.into(), Var::Vy.into()], &mut out),
        fmi2_types::fmi2Status::OK
    );
    for (got, expected) in out.iter().zip(z.iter()) {
        assert!((got - expected).abs() <= 1e-12 * expected.abs().max(1.0), "{got} vs {expected}");
    }
}

fmi2_conformance::model_exchange_tests!(
    subject,
    states = [0.3, -0.2, 1.5, -2.5],
    inputs = [
        (Var::Ux.into(), 4.0),
        (Var::Uy.into(), -1.0),
        (Var::DisturbanceX.into(), 0.5),
        (Var::DisturbanceY.into(), 0.25),
        (Var::OmegaZ.into(), 0.7)
    ]
);

/// FMI 3 Model Exchange: the Jacobian of the state derivatives through fmi3GetDirectionalDerivative is
/// the FMI 2 face's, and fmi3GetAdjointDerivative with a unit seed on one unknown gives that unknown's
/// row of it (sensitivity = J^T seed), value for value.
#[test]
fn fmi3_jacobian_and_adjoint_match_the_fmi2_directional_derivative() {
    use fmi2_host::fmi3::Instance3;
    let subject = subject();
    let description = fmu_plant::description();
    let unknowns: Vec<u32> = description.derivatives().map(|v| v.value_reference).collect();
    let mut knowns: Vec<u32> = description.continuous_states().to_vec();
    knowns.extend([Var::Ux, Var::Uy, Var::DisturbanceX, Var::OmegaZ].map(u32::from));
    // The FMI 2 Jacobian, column by column, in Model Exchange at the initial point.
    let fmi2 = subject.me_slave();
    fmi2.initialize(0.0, None, &[(Var::X0.into(), 0.3), (Var::Vy0.into(), -0.2)]).unwrap();
    let mut jacobian = vec![vec![0.0; knowns.len()]; unknowns.len()];
    for (j, &known) in knowns.iter().enumerate() {
        let mut column = vec![0.0; unknowns.len()];
        assert_eq!(fmi2.directional_derivative(&unknowns, &[known], &[1.0], &mut column), fmi2_types::fmi2Status::OK);
        for (i, x) in column.into_iter().enumerate() {
            jacobian[i][j] = x;
        }
    }
    let fmi3 = Instance3::model_exchange(&subject.binary3(), "jacobian", subject.token(), false).unwrap();
    fmi3.enter_initialization_mode(0.0, None).unwrap();
    fmi3.set_float64(&[Var::X0.into(), Var::Vy0.into()], &[0.3, -0.2]).unwrap();
    fmi3.exit_initialization_mode().unwrap();
    let f = &fmi3.binary.functions;
    for (j, &known) in knowns.iter().enumerate() {
        let mut column = vec![0.0; unknowns.len()];
        let status = unsafe {
            (f.get_directional_derivative)(
                fmi3.instance,
                unknowns.as_ptr(),
                unknowns.len(),
                &known,
                1,
                &1.0,
                1,
                column.as_mut_ptr(),
                column.len(),
            )
        };
        assert_eq!(status, fmi3_types::fmi3Status::OK, "{}", fmi3.last_message());
        let expected: Vec<f64> = jacobian.iter().map(|row| row[j]).collect();
        assert_eq!(column, expected, "column of value reference {known}");
    }
    assert!(jacobian.iter().flatten().any(|&x| x != 0.0 && x != 1.0), "a Jacobian with entries of the model");
    for (i, &unknown) in unknowns.iter().enumerate() {
        let mut row = vec![0.0; knowns.len()];
        let status = unsafe {
            (f.get_adjoint_derivative)(
                fmi3.instance,
                &unknown,
                1,
                knowns.as_ptr(),
                knowns.len(),
                &1.0,
                1,
                row.as_mut_ptr(),
                row.len(),
            )
        };
        assert_eq!(status, fmi3_types::fmi3Status::OK, "{}", fmi3.last_message());
        assert_eq!(row, jacobian[i], "row of value reference {unknown}");
    }
}
