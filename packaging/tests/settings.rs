//! Every setting reaches the model: a test generated from each FMU's variable table (the table that
//! writes the XML). For every parameter and input of every FMU of the catalog, set alone to another valid
//! value through the C ABI, the outputs of a short run change, by what an independent computation
//! predicts where there is one (the plant against a Runge-Kutta integration of eqs. 5-10 written here, the
//! excitation against its closed forms, the controller's reference against x_d = A sin(w t)), or they do
//! not change where the model says the variable has no effect in that configuration, with the reason. A
//! variable of a table without a case here fails the test, and so does a case for a variable that is gone.

use fmi2_conformance::built_library;
use fmi2_conformance::reference::rk4;
use fmi2_host::{Binary, Slave};
use fmi2_types::fmi2Status;
use model_description::{Causality, Kind, ModelDescription, Start, Variable};

/// What changing a variable alone must do to the outputs.
enum Expect {
    /// Some output changes, and each listed one equals the prediction at every point.
    Changes(Option<Predict>),
    /// Nothing changes, for this reason.
    Nothing(&'static str),
}

/// What predicts the outputs, and the predicted outputs (by name) at time t from the run's settings.
type Predict = (&'static str, fn(&dyn Fn(&str) -> f64, f64) -> Vec<(&'static str, f64)>);

struct Case {
    model: &'static str,
    variable: &'static str,
    /// The other valid value (None: the start value times 1.1, or plus 0.1 at 0, or another item).
    value: Option<f64>,
    /// Settings made first, so that the variable has an effect (a Sine for a frequency, say).
    base: &'static [(&'static str, f64)],
    expect: Expect,
}

const fn case(model: &'static str, variable: &'static str, expect: Expect) -> Case {
    Case { model, variable, value: None, base: &[], expect }
}

const PLANT: &str = "GyroscopePlant";
const CONTROLLER: &str = "FosmcStcController";
const EXCITATION: &str = "GyroscopeExcitation";
const STEP: f64 = 1e-4;
const STEPS: usize = 400;

/// The plant by eqs. (5)-(10) from its physical parameters, integrated by classic Runge-Kutta with 20
/// substeps a step: x, y, v_x, v_y at t (inputs held as set).
fn plant_reference(s: &dyn Fn(&str) -> f64, t: f64) -> Vec<(&'static str, f64)> {
    let (m, w0) = (s("m"), s("omega_0"));
    let (kx, ky, kxy) = (s("k_xx") / (m * w0 * w0), s("k_yy") / (m * w0 * w0), s("k_xy") / (m * w0 * w0));
    let (dx, dy, dxy) = (s("d_xx") / (m * w0), s("d_yy") / (m * w0), s("d_xy") / (m * w0));
    let (fx, fy, om) = (s("u_x") + s("E_x"), s("u_y") + s("E_y"), s("Omega_z"));
    let f = |z: [f64; 4]| {
        let [x, y, vx, vy] = z;
        [
            vx,
            vy,
            -dx * vx - (dxy - 2.0 * om) * vy - kx * x - kxy * y + fx,
            -(dxy + 2.0 * om) * vx - dy * vy - kxy * x - ky * y + fy,
        ]
    };
    let n = (t / STEP).round() as usize * 20;
    let z = rk4(|_, z| f(*z), 0.0, [s("x0"), s("y0"), s("v_x0"), s("v_y0")], t / n.max(1) as f64, n);
    vec![("x", z[0]), ("y", z[1]), ("v_x", z[2]), ("v_y", z[3])]
}

/// A signal of the excitation by its closed form: Constant, Step, Sine (Noise has none).
fn signal(s: &dyn Fn(&str) -> f64, name: &'static str, t: f64) -> (&'static str, f64) {
    let p = |what: &str| s(&format!("{name}_{what}"));
    let value = match p("shape") as i32 {
        1 => p("offset"),
        2 => p("offset") + if t >= p("start_time") { p("amplitude") } else { 0.0 },
        3 => p("offset") + p("amplitude") * (p("frequency") * t + p("phase")).sin(),
        shape => panic!("no closed form for shape {shape}"),
    };
    (name, value)
}

fn excitation_reference(s: &dyn Fn(&str) -> f64, t: f64) -> Vec<(&'static str, f64)> {
    vec![signal(s, "Omega_z", t), signal(s, "E_x", t), signal(s, "E_y", t)]
}

/// The law's reference and tracking error by hand: x_d = A sin(w t_k) at the last sample instant t_k, and
/// e = q - q_d with the measurement held as set (eq. 11's error).
fn reference_and_error(s: &dyn Fn(&str) -> f64, t: f64) -> Vec<(&'static str, f64)> {
    let tk = (t / s("sample_period") + 1e-9).floor() * s("sample_period");
    let (x_d, y_d) =
        (s("x_d_amplitude") * (s("x_d_frequency") * tk).sin(), s("y_d_amplitude") * (s("y_d_frequency") * tk).sin());
    vec![("x_d", x_d), ("y_d", y_d), ("e_x", s("x") - x_d), ("e_y", s("y") - y_d)]
}

const CHANGES: Expect = Expect::Changes(None);
const RK: Expect = Expect::Changes(Some(("a Runge-Kutta integration of eqs. (5)-(10)", plant_reference)));
const CLOSED: Expect = Expect::Changes(Some(("the signal's closed form", excitation_reference)));

fn cases() -> Vec<Case> {
    let mut all = Vec::new();
    for v in ["m", "k_xx", "k_yy", "k_xy", "d_xx", "d_yy", "d_xy", "omega_0", "x0", "y0", "v_x0", "v_y0"] {
        all.push(case(PLANT, v, RK));
    }
    // The plant at rest from (0.5, 0.5) with no input moves slowly: the initial velocities and the inputs
    // start from zero, so the alternative is 0.1 (a start of 0).
    for v in ["u_x", "u_y", "E_x", "E_y", "Omega_z"] {
        all.push(case(PLANT, v, RK));
    }
    all.push(case(
        PLANT,
        "q_0",
        Expect::Nothing(
            "positions are in units of q_0: the nondimensional dynamics do not contain it, only force_scale does",
        ),
    ));
    for v in [
        "mode",
        "alpha",
        "beta",
        "gamma",
        "K_s",
        "mu",
        "exponent_r",
        "exponent_m",
        "k_1",
        "k_2",
        "nominal_omega_x2",
        "nominal_omega_y2",
        "nominal_omega_xy",
        "nominal_d_xx",
        "nominal_d_yy",
        "nominal_d_xy",
        "nominal_Omega_z",
        "sample_period",
        "implicit_top_order",
        "memory",
        "v_x",
        "v_y",
        "E_hat_x",
        "E_hat_y",
    ] {
        all.push(case(CONTROLLER, v, CHANGES));
    }
    for v in ["x", "y", "x_d_amplitude", "x_d_frequency", "y_d_amplitude", "y_d_frequency"] {
        all.push(case(
            CONTROLLER,
            v,
            Expect::Changes(Some(("x_d = A sin(w t_k) and e = q - x_d", reference_and_error))),
        ));
    }
    // A looser tolerance gives a design of fewer modes.
    all.push(Case { value: Some(1e-6), ..case(CONTROLLER, "memory_tolerance", CHANGES) });
    all.push(case(
        CONTROLLER,
        "memory_horizon",
        Expect::Nothing("a stop time is announced: the SoeGl design covers the run, not memory_horizon samples"),
    ));
    all.push(case(
        CONTROLLER,
        "memory_length",
        Expect::Nothing("memory = 2 (SoeGl): memory_length sizes ShortMemory only"),
    ));
    all.push(Case { base: &[("memory", 3.0)], value: Some(50.0), ..case(CONTROLLER, "memory_length", CHANGES) });
    for s in ["Omega_z", "E_x", "E_y"] {
        let name = |what: &str| -> &'static str { Box::leak(format!("{s}_{what}").into_boxed_str()) };
        all.push(case(EXCITATION, name("offset"), CLOSED));
        for what in ["amplitude", "frequency", "phase", "start_time", "seed"] {
            all.push(case(
                EXCITATION,
                name(what),
                Expect::Nothing("the shape is Constant (1), the default: only the offset counts"),
            ));
        }
        all.push(case(
            EXCITATION,
            name("shape"),
            Expect::Nothing("the amplitude is 0, the default: every shape is the offset"),
        ));
        let sine: &'static [(&'static str, f64)] =
            Box::leak(vec![(name("shape"), 3.0), (name("amplitude"), 0.3)].into_boxed_slice());
        let step: &'static [(&'static str, f64)] = Box::leak(
            vec![(name("shape"), 2.0), (name("amplitude"), 0.3), (name("start_time"), 0.01)].into_boxed_slice(),
        );
        let noise: &'static [(&'static str, f64)] =
            Box::leak(vec![(name("shape"), 4.0), (name("amplitude"), 0.3)].into_boxed_slice());
        all.push(Case { base: sine, ..case(EXCITATION, name("amplitude"), CLOSED) });
        all.push(Case { base: sine, ..case(EXCITATION, name("frequency"), CLOSED) });
        all.push(Case { base: sine, value: Some(0.7), ..case(EXCITATION, name("phase"), CLOSED) });
        all.push(Case { base: step, value: Some(0.02), ..case(EXCITATION, name("start_time"), CLOSED) });
        all.push(Case { base: noise, value: Some(2.0), ..case(EXCITATION, name("seed"), CHANGES) });
        all.push(Case {
            base: &[],
            value: Some(3.0),
            ..case(
                EXCITATION,
                name("shape"),
                Expect::Nothing("the amplitude is 0: a Sine of amplitude 0 is the offset"),
            )
        });
        all.push(Case {
            base: Box::leak(vec![(name("amplitude"), 0.3)].into_boxed_slice()),
            value: Some(3.0),
            ..case(EXCITATION, name("shape"), CLOSED)
        });
    }
    all
}

/// The value a case sets: its own, or the start value moved within the variable's declared range.
fn other_value(v: &Variable, case: &Case) -> f64 {
    if let Some(x) = case.value {
        return x;
    }
    match (&v.kind, &v.start) {
        (Kind::Boolean, Some(Start::Boolean(b))) => f64::from(!*b as u8),
        (Kind::Enumeration(t), Some(Start::Integer(k))) => {
            t.items.iter().map(|i| i.value).find(|&i| i != *k).expect("an enumeration of two items or more") as f64
        }
        (Kind::Integer, Some(Start::Integer(k))) => (*k + 1) as f64,
        (_, Some(Start::Real(x))) if *x == 0.0 => 0.1,
        (_, Some(Start::Real(x))) => {
            let y = x * 1.1;
            if v.max.is_some_and(|max| y > max) { x * 0.9 } else { y }
        }
        _ => panic!("{}: no start value to move", v.name),
    }
}

fn set(s: &Slave, d: &ModelDescription, name: &str, value: f64) {
    let v = d.by_name(name).unwrap_or_else(|| panic!("{} has no variable {name}", d.info.model_identifier));
    let vr = [v.value_reference];
    let status = match v.kind {
        Kind::Real { .. } => s.set_real(&vr, &[value]),
        Kind::Integer | Kind::Enumeration(_) => s.set_integer(&vr, &[value as i32]),
        Kind::Boolean => s.set_boolean(&vr, &[value as i32]),
        Kind::String => panic!("{name}: no String settings here"),
    };
    assert_eq!(status, fmi2Status::OK, "setting {name} = {value}: {}", s.last_message());
}

/// The Real outputs (by name) at each communication point of a run with the given settings.
fn run(binary: &std::sync::Arc<Binary>, d: &ModelDescription, settings: &[(&str, f64)]) -> Vec<(f64, Vec<f64>)> {
    let s = Slave::instantiate(binary, "settings", d.guid(), None, false).unwrap();
    assert_eq!(s.setup_experiment(0.0, Some(STEP * STEPS as f64)), fmi2Status::OK);
    assert_eq!(s.enter_initialization_mode(), fmi2Status::OK);
    for &(name, value) in settings {
        set(&s, d, name, value);
    }
    assert_eq!(s.exit_initialization_mode(), fmi2Status::OK, "{settings:?}: {}", s.last_message());
    let outputs: Vec<u32> = d
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Output && matches!(v.kind, Kind::Real { .. }))
        .map(|v| v.value_reference)
        .collect();
    let mut trace = Vec::new();
    for k in 0..=STEPS {
        let mut out = vec![0.0; outputs.len()];
        assert_eq!(s.get_real(&outputs, &mut out), fmi2Status::OK);
        trace.push((k as f64 * STEP, out));
        if k < STEPS {
            assert_eq!(s.do_step(k as f64 * STEP, STEP), fmi2Status::OK, "{settings:?}: {}", s.last_message());
        }
    }
    trace
}

const PAGE: &str = "docs/MUTATION.md";
const START: &str = "<!-- settings of the FMUs -->";
const END: &str = "<!-- end of settings of the FMUs -->";

/// The section of docs/MUTATION.md that lists what this test checks of each variable.
fn coverage(rows: &[(String, &str, f64, &Case)]) -> String {
    let mut md = String::from(
        "\nThrough each FMU's C ABI (`packaging/tests/settings.rs`):\n\n| FMU | variable | set to | after | the outputs |\n|---|---|---|---|---|\n",
    );
    for (model, variable, value, c) in rows {
        let base: Vec<String> = c.base.iter().map(|(n, x)| format!("{n} = {x}")).collect();
        let expect = match &c.expect {
            Expect::Nothing(reason) => format!("do not change: {reason}"),
            Expect::Changes(None) => "change".to_string(),
            Expect::Changes(Some((by, _))) => format!("change as {by} predicts"),
        };
        md.push_str(&format!(
            "| {model} | `{variable}` | {} | {} | {expect} |\n",
            fmi2_types::number(*value),
            base.join(", ")
        ));
    }
    md
}

/// Writes the section when the page's differs, and then fails, so that the page in the repository is
/// always what the test checks.
fn check_page(section: &str) {
    let page = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().join(PAGE);
    let text = std::fs::read_to_string(&page).unwrap();
    let (Some(a), Some(b)) = (text.find(START), text.find(END)) else { panic!("{PAGE} has no {START} ... {END}") };
    let current = &text[a + START.len()..b];
    if current != section {
        let fresh = format!("{}{START}{section}{}", &text[..a], &text[b..]);
        std::fs::write(&page, fresh).unwrap();
        panic!("{PAGE}'s settings of the FMUs were out of date and are rewritten: commit the page");
    }
}

#[test]
fn every_parameter_and_input_of_every_fmu_reaches_its_outputs() {
    let cases = cases();
    let mut rows = Vec::new();
    for entry in packaging::CATALOG.entries() {
        let d = (entry.description)();
        let model = d.info.model_identifier;
        let settable: Vec<&Variable> =
            d.variables.iter().filter(|v| matches!(v.causality, Causality::Parameter | Causality::Input)).collect();
        for v in &settable {
            assert!(cases.iter().any(|c| c.model == model && c.variable == v.name), "{model}.{}: no case", v.name);
        }
        let binary = Binary::load(&built_library(entry.package)).unwrap();
        let names: Vec<&str> = d
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output && matches!(v.kind, Kind::Real { .. }))
            .map(|v| v.name)
            .collect();
        for c in cases.iter().filter(|c| c.model == model) {
            let v = settable
                .iter()
                .find(|v| v.name == c.variable)
                .unwrap_or_else(|| panic!("{model}.{}: no such variable", c.variable));
            let value = other_value(v, c);
            rows.push((model.to_string(), c.variable, value, c));
            let base = run(&binary, d, c.base);
            let mut settings = c.base.to_vec();
            settings.push((c.variable, value));
            let changed = run(&binary, d, &settings);
            let what = format!("{model}.{} = {value} (after {:?})", c.variable, c.base);
            match &c.expect {
                Expect::Nothing(reason) => assert!(
                    base.iter().zip(&changed).all(|(a, b)| a
                        .1
                        .iter()
                        .zip(&b.1)
                        .all(|(x, y)| x.to_bits() == y.to_bits())),
                    "{what}: the outputs changed, but {reason}"
                ),
                Expect::Changes(predict) => {
                    assert!(base != changed, "{what}: no output changed");
                    let Some((_, predict)) = predict else { continue };
                    let setting = |name: &str| {
                        settings.iter().rev().find(|(n, _)| *n == name).map(|&(_, x)| x).unwrap_or_else(|| {
                            match d.by_name(name).and_then(|v| v.start.clone()) {
                                Some(Start::Real(x)) => x,
                                Some(Start::Integer(k)) => k as f64,
                                Some(Start::Boolean(b)) => f64::from(b as u8),
                                _ => panic!("{name}: no start value"),
                            }
                        })
                    };
                    for (t, out) in changed.iter().step_by(20) {
                        for (name, expected) in predict(&setting, *t) {
                            let got = out[names.iter().position(|n| *n == name).unwrap()];
                            assert!(
                                (got - expected).abs() <= 1e-9 * expected.abs().max(1.0),
                                "{what}: {name}({t}) = {got}, predicted {expected}"
                            );
                        }
                    }
                }
            }
        }
    }
    check_page(&coverage(&rows));
}
