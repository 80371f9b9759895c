use super::*;
use fmi2_framework::Instance;
use fmi2_framework::logger::Logger;
use fmi2_framework::model_description::BaseType;

fn plant() -> Instance<GyroscopePlant> {
    let logger = Logger::new(None, std::ptr::null_mut(), "test", false, &description().info.log_categories);
    Instance::new(logger, None, fmi2_framework::Interface::CoSimulation)
}

fn read(instance: &mut Instance<GyroscopePlant>, vars: &[Var]) -> Vec<f64> {
    let vrs: Vec<u32> = vars.iter().map(|&v| v.into()).collect();
    let mut out = vec![0.0; vrs.len()];
    instance.get(BaseType::Real, &vrs, &mut out, |v, i| v.reals[i]).unwrap();
    out
}

fn set(instance: &mut Instance<GyroscopePlant>, pairs: &[(Var, f64)]) {
    let vrs: Vec<u32> = pairs.iter().map(|&(v, _)| v.into()).collect();
    let xs: Vec<f64> = pairs.iter().map(|&(_, x)| x).collect();
    instance.set_reals(&vrs, &xs).unwrap();
}

fn initialized(pairs: &[(Var, f64)]) -> Instance<GyroscopePlant> {
    let mut p = plant();
    p.setup_experiment(None, 0.0, None).unwrap();
    p.enter_initialization().unwrap();
    set(&mut p, pairs);
    p.exit_initialization().unwrap();
    p
}

#[test]
fn nondimensional_coefficients_are_the_papers() {
    let mut p = initialized(&[]);
    let got = read(&mut p, &[Var::OmegaX2, Var::OmegaY2, Var::OmegaXy, Var::DnXx, Var::DnYy, Var::DnXy]);
    // The paper prints them rounded to 4 significant digits.
    for (g, paper) in got.iter().zip([355.3, 532.9, 70.99, 0.01, 0.01, 0.002]) {
        assert!((g - paper).abs() <= 5e-4 * paper, "{g} vs the paper's {paper}");
    }
    let force = read(&mut p, &[Var::ForceScale])[0];
    assert!((force - 1.8e-7).abs() < 1e-20, "m omega_0^2 q_0 = 1.8e-7 N, got {force}");
}

/// Undamped, uncoupled axes without rotation: x = x0 cos(omega_x t) + v0/omega_x sin(omega_x t).
#[test]
fn uncoupled_undamped_axes_match_the_harmonic_oscillator() {
    let mut p = initialized(&[(Var::Kxy, 0.0), (Var::Dxx, 0.0), (Var::Dyy, 0.0), (Var::Dxy, 0.0), (Var::Vy0, 0.3)]);
    set(&mut p, &[(Var::OmegaZ, 0.0)]);
    let c = PhysicalParameters::PAPER.nondimensional();
    let (wx, wy) = (c.omega_x2.sqrt(), c.omega_y2.sqrt());
    let h = 1e-3;
    let mut worst: f64 = 0.0;
    for k in 1..=2000 {
        p.do_step((k - 1) as f64 * h, h).unwrap();
        let t = k as f64 * h;
        let got = read(&mut p, &[Var::X, Var::Y, Var::Vx, Var::Vy]);
        let exact = [
            0.5 * (wx * t).cos(),
            0.5 * (wy * t).cos() + 0.3 / wy * (wy * t).sin(),
            -0.5 * wx * (wx * t).sin(),
            -0.5 * wy * (wy * t).sin() + 0.3 * (wy * t).cos(),
        ];
        for (g, e) in got.iter().zip(exact) {
            worst = worst.max((g - e).abs());
        }
    }
    assert!(worst < 1e-11, "largest deviation from the closed form {worst:e}");
}

/// Constant force on a damped, coupled, rotating plant: the state settles at q = K_b^-1 F, v = 0.
#[test]
fn constant_force_settles_at_the_static_deflection() {
    let mut p = initialized(&[(Var::Dxx, 1.8e-4), (Var::Dyy, 1.8e-4)]);
    set(&mut p, &[(Var::Ux, 3.0), (Var::DisturbanceY, -2.0)]);
    let h = 0.05;
    for k in 0..4000 {
        p.do_step(k as f64 * h, h).unwrap();
    }
    let c = PhysicalParameters::PAPER.nondimensional();
    let expected = c.stiffness().try_inverse().unwrap() * Vector2::new(3.0, -2.0);
    let got = read(&mut p, &[Var::X, Var::Y, Var::Vx, Var::Vy]);
    assert!((got[0] - expected[0]).abs() < 1e-12 && (got[1] - expected[1]).abs() < 1e-12, "{got:?} vs {expected:?}");
    assert!(got[2].abs() < 1e-12 && got[3].abs() < 1e-12);
}

/// Without damping the Coriolis force does no work: 1/2 |v|^2 + 1/2 q' K_b q stays constant.
#[test]
fn coriolis_coupling_conserves_energy_without_damping() {
    let mut p = initialized(&[(Var::Dxx, 0.0), (Var::Dyy, 0.0), (Var::Dxy, 0.0), (Var::Vx0, 1.0)]);
    set(&mut p, &[(Var::OmegaZ, 0.7)]);
    let n = PhysicalParameters::PAPER.nondimensional().stiffness();
    let energy = |s: &[f64]| {
        let q = Vector2::new(s[0], s[1]);
        0.5 * (s[2] * s[2] + s[3] * s[3]) + 0.5 * q.dot(&(n * q))
    };
    let e0 = energy(&read(&mut p, &[Var::X, Var::Y, Var::Vx, Var::Vy]));
    let h = 0.01;
    for k in 0..5000 {
        p.do_step(k as f64 * h, h).unwrap();
    }
    let e1 = energy(&read(&mut p, &[Var::X, Var::Y, Var::Vx, Var::Vy]));
    assert!(((e1 - e0) / e0).abs() < 1e-11, "energy {e0} became {e1}");
}

#[test]
fn one_long_step_equals_many_short_ones() {
    let c = PhysicalParameters::PAPER.nondimensional();
    let z0 = Vector4::new(0.5, 0.5, 0.0, 0.0);
    let f = Vector2::new(1.0, -0.5);
    let long = Discretization::new(c, 0.1, 0.5).unwrap().advance(&z0, &f);
    let short = Discretization::new(c, 0.1, 0.005).unwrap();
    let mut z = z0;
    for _ in 0..100 {
        z = short.advance(&z, &f);
    }
    assert!((z - long).amax() < 1e-12, "difference {:e}", (z - long).amax());
}

#[test]
fn invalid_parameters_are_refused_at_initialization() {
    let mut p = plant();
    p.setup_experiment(None, 0.0, None).unwrap();
    p.enter_initialization().unwrap();
    assert!(p.set_reals(&[Var::Mass.into()], &[-1.0]).is_err(), "a negative mass is outside the declared range");
    let err = p.set_reals(&[Var::Omega0.into()], &[0.0]).unwrap_err();
    assert!(err.message.contains("of 'omega_0'"), "{}", err.message);
    // Within the ranges, the smallest mass with the stiffest spring initializes; the step that its
    // ||A h|| forbids is discarded (see tests/hardening.rs).
    set(&mut p, &[(Var::Mass, 1e-12), (Var::Kxx, 1e8)]);
    p.exit_initialization().unwrap();
    let err = p.do_step(0.0, 1e-4).unwrap_err();
    assert_eq!(err.status, fmi2_framework::types::fmi2Status::Discard, "{}", err.message);
}

#[test]
fn the_table_gives_the_xml_and_reads_back() {
    let d = description();
    let (guid, parsed) = fmi2_framework::model_description::parse_scalar_variables(&d.xml()).unwrap();
    assert_eq!(guid, d.guid());
    assert_eq!(parsed.len(), Var::ALL.len());
    for (p, v) in parsed.iter().zip(Var::ALL) {
        let table = &d.variables[*v as usize];
        assert_eq!((p.name.as_str(), p.value_reference), (table.name, *v as u32));
    }
    let names: Vec<&str> = parsed.iter().map(|p| p.name.as_str()).collect();
    for required in ["u_x", "u_y", "E_x", "E_y", "Omega_z", "x", "y", "v_x", "v_y"] {
        assert!(names.contains(&required), "{required} missing");
    }
}

/// Eqs. (1)-(2) in nondimensional scalar form, integrated by classical Runge-Kutta: a reference written
/// apart from the plant's matrix exponential.
fn runge_kutta(c: &Coefficients, omega_z: f64, force: [f64; 2], z: [f64; 4], h: f64, steps: usize) -> [f64; 4] {
    let f = |z: [f64; 4]| {
        let [x, y, vx, vy] = z;
        let ax = force[0] + 2.0 * omega_z * vy - c.d_xx * vx - c.d_xy * vy - c.omega_x2 * x - c.omega_xy * y;
        let ay = force[1] - 2.0 * omega_z * vx - c.d_xy * vx - c.d_yy * vy - c.omega_xy * x - c.omega_y2 * y;
        [vx, vy, ax, ay]
    };
    fmi2_conformance::reference::rk4(|_, z| f(*z), 0.0, z, h, steps)
}

/// Omega_z, u and E changed during a run each reach the next step (a cached step map that ignored
/// Omega_z moved the state by 3.6 against scipy); checked against the Runge-Kutta reference.
#[test]
fn inputs_changed_mid_run_reach_the_dynamics() {
    let mut p = initialized(&[]);
    let c = PhysicalParameters::PAPER.nondimensional();
    let segments = [(0.1, [0.0, 0.0], [0.0, 0.0]), (1.0, [2.0, -1.0], [0.0, 0.0]), (-0.4, [2.0, -1.0], [0.5, 0.25])];
    let mut z = [0.5, 0.5, 0.0, 0.0];
    let h = 1e-3;
    let mut t = 0.0;
    for (omega_z, u, e) in segments {
        set(
            &mut p,
            &[
                (Var::OmegaZ, omega_z),
                (Var::Ux, u[0]),
                (Var::Uy, u[1]),
                (Var::DisturbanceX, e[0]),
                (Var::DisturbanceY, e[1]),
            ],
        );
        for _ in 0..300 {
            p.do_step(t, h).unwrap();
            t += h;
        }
        z = runge_kutta(&c, omega_z, [u[0] + e[0], u[1] + e[1]], z, 1e-5, 30_000);
        let got = read(&mut p, &[Var::X, Var::Y, Var::Vx, Var::Vy]);
        for i in 0..4 {
            assert!((got[i] - z[i]).abs() <= 1e-9, "Omega_z {omega_z}, component {i}: {} vs {}", got[i], z[i]);
        }
    }
}

/// The initial accelerations depend on the stiffness and damping parameters, the initial state, the
/// force along their own axis and Omega_z: the lists of ModelStructure/InitialUnknowns.
#[test]
fn initial_dependencies_of_the_accelerations() {
    let names = |var: Var| -> Vec<&str> {
        let mut names: Vec<&str> = description().variables[var as usize]
            .initial_dependencies
            .iter()
            .map(|&vr| description().variables[vr as usize].name)
            .collect();
        names.sort_unstable();
        names
    };
    let mut common =
        vec!["m", "k_xx", "k_yy", "k_xy", "d_xx", "d_yy", "d_xy", "omega_0", "x0", "y0", "v_x0", "v_y0", "Omega_z"];
    let mut x = common.clone();
    x.extend(["u_x", "E_x"]);
    x.sort_unstable();
    common.extend(["u_y", "E_y"]);
    common.sort_unstable();
    assert_eq!(names(Var::DerVx), x);
    assert_eq!(names(Var::DerVy), common);
    assert_eq!(names(Var::DerX), vec!["v_x0"]);
}
