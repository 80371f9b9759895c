//! The loop of the paper, described once: plant, controller and the excitation the plant is subjected
//! to, their connections, the experiment and the scenarios of the report as parameter sets. The SSP
//! writer turns it into `GyroscopeLoop.ssp`, which every master reads.

use cosim_master::ssp::{Component, Experiment, LoopDescription, ParameterSet, System, Value, connection};
use fmi2_framework::model_description::ModelDescription;

fn reals(prefix: &str, pairs: &[(&str, f64)]) -> Vec<(String, Value)> {
    pairs.iter().map(|(name, x)| (format!("{prefix}.{name}"), Value::Real(*x))).collect()
}

fn set(name: &str, description: &str, values: Vec<(String, Value)>) -> ParameterSet {
    ParameterSet { name: name.into(), description: description.into(), values }
}

/// The plant's stiffness and damping scaled by a factor, the controller keeping its nominal model.
fn mismatch(name: &str, factor: f64) -> ParameterSet {
    let p = gyroscope_dynamics::PhysicalParameters::PAPER;
    let scaled =
        [("k_xx", p.k_xx), ("k_yy", p.k_yy), ("k_xy", p.k_xy), ("d_xx", p.d_xx), ("d_yy", p.d_yy), ("d_xy", p.d_xy)]
            .map(|(n, x)| (n, x * factor));
    let percent = (factor - 1.0) * 100.0;
    set(
        name,
        &format!("Plant stiffness and damping {percent:+.0} % off the controller's nominal model"),
        reals("plant", &scaled),
    )
}

/// The closed loop with the paper's parameters bound, and every scenario of the report.
pub fn gyroscope_loop() -> LoopDescription {
    use fmu_controller::law::Gains;
    let g = Gains::PAPER;
    let component = |name: &str, model: &ModelDescription| Component {
        name: name.into(),
        model_identifier: model.info.model_identifier.into(),
    };
    let mut connections = Vec::new();
    for q in ["x", "y", "v_x", "v_y"] {
        connections.push(connection("plant", q, "controller", q));
    }
    for u in ["u_x", "u_y"] {
        connections.push(connection("controller", u, "plant", u));
    }
    for signal in ["Omega_z", "E_x", "E_y"] {
        connections.push(connection("excitation", signal, "plant", signal));
    }
    let system = System {
        name: "GyroscopeLoop".into(),
        description: "MEMS gyroscope (Rahmani, eqs. 1-10) under FOSMC / FOSMC+STC (eqs. 11-23), with its angular rate and disturbance".into(),
        components: vec![
            component("plant", fmu_plant::description()),
            component("controller", fmu_controller::description()),
            component("excitation", fmu_excitation::description()),
        ],
        connections,
        experiment: Experiment {
            start_time: 0.0,
            stop_time: gyroscope_dynamics::paper::STOP_TIME,
            step: gyroscope_dynamics::paper::SAMPLE_PERIOD,
            step_parameter: Some("controller.sample_period".into()),
        },
        bound: vec!["paper".into()],
    };
    let parameter_sets = vec![
        set("paper", "The parameters of section V of the paper: the controller gains and the angular rate", {
            let mut v = reals(
                "controller",
                &[
                    ("alpha", g.alpha),
                    ("beta", g.beta),
                    ("gamma", g.gamma),
                    ("K_s", g.k_s),
                    ("mu", g.mu),
                    ("exponent_r", g.exponent_r),
                    ("exponent_m", g.exponent_m),
                    ("k_1", g.k_1),
                    ("k_2", g.k_2),
                ],
            );
            v.extend(reals("excitation", &[("Omega_z_offset", gyroscope_dynamics::paper::OMEGA_Z)]));
            v
        }),
        set("fosmc", "Control law FOSMC, eq. (15)", vec![("controller.mode".into(), Value::Integer(1))]),
        set("fosmc_stc", "Control law FOSMC+STC, eq. (22)", vec![("controller.mode".into(), Value::Integer(2))]),
        set(
            "alternative_gains",
            "Surface gains chosen with the gain analysis for a faster slow mode (docs/REPRODUCTION.md)",
            reals("controller", &[("alpha", 0.05), ("beta", 10.0), ("gamma", 2000.0)]),
        ),
        mismatch("plant_plus10", 1.1),
        mismatch("plant_minus10", 0.9),
        set("disturbance", "E = 0.5 [sin t, cos t], unknown to the controller", {
            let mut v = vec![
                ("excitation.E_x_shape".to_string(), Value::Integer(fmu_excitation::Shape::Sine as i32)),
                ("excitation.E_y_shape".to_string(), Value::Integer(fmu_excitation::Shape::Sine as i32)),
            ];
            v.extend(reals(
                "excitation",
                &[
                    ("E_x_amplitude", 0.5),
                    ("E_x_frequency", 1.0),
                    ("E_x_phase", 0.0),
                    ("E_y_amplitude", 0.5),
                    ("E_y_frequency", 1.0),
                    ("E_y_phase", std::f64::consts::FRAC_PI_2),
                ],
            ));
            v
        }),
    ];
    LoopDescription { system, parameter_sets }
}
