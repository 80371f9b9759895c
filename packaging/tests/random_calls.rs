//! Random sequences of FMI calls with random arguments through the C ABI of each FMU (see
//! `fmi2_conformance::random_calls`), with FMU states of another instance and of the other FMUs mixed
//! in: here, where all three models are linked.

use fmi2_conformance::hardening::state_after;
use fmi2_conformance::{Subject, built_library};
use fmi2_host::Binary;
use model_description::{BaseType, Causality, ModelDescription, Start, Variability};

/// What the random calls need of an FMU, read off its description.
fn subject(package: &str, description: &'static ModelDescription, step: f64) -> Subject {
    let find = |causality: Causality| {
        description
            .variables
            .iter()
            .find(|v| v.causality == causality && v.kind.base_type() == BaseType::Real)
            .map(|v| v.value_reference)
    };
    let tunable = description
        .variables
        .iter()
        .find(|v| {
            v.causality == Causality::Parameter
                && v.variability == Variability::Tunable
                && v.kind.base_type() == BaseType::Real
        })
        .map(|v| v.value_reference);
    let input = find(Causality::Input).or(tunable).expect("an input or a tunable parameter");
    let start = match description.variables[input as usize].start {
        Some(Start::Real(x)) => x,
        _ => 0.0,
    };
    let fixed = description
        .variables
        .iter()
        .find(|v| {
            v.causality == Causality::Parameter
                && v.variability == Variability::Fixed
                && v.kind.base_type() == BaseType::Real
        })
        .map(|v| (v.value_reference, 1.0))
        .unwrap_or((input, start));
    let of_type =
        |base: BaseType| description.variables.iter().find(|v| v.kind.base_type() == base).map(|v| v.value_reference);
    Subject {
        binary: Binary::load(&built_library(package)).unwrap(),
        guid: description.guid().to_string(),
        description,
        input: (input, start + 0.5),
        output: find(Causality::Output).expect("an output"),
        fixed_parameter: fixed,
        calculated: find(Causality::CalculatedParameter),
        integer: of_type(BaseType::Integer),
        boolean: of_type(BaseType::Boolean),
        unknown: description.variables.len() as u32,
        step,
        step_parameter: description.variables.iter().find(|v| v.name == "sample_period").map(|v| v.value_reference),
    }
}

fn all() -> Vec<Subject> {
    vec![
        subject("fmu-plant", fmu_plant::description(), 1e-4),
        subject("fmu-controller", fmu_controller::description(), 1e-4),
        subject("fmu-excitation", fmu_excitation::description(), 1e-4),
    ]
}

fn check(index: usize) {
    let subjects = all();
    let mut foreign: Vec<Vec<u8>> = subjects.iter().map(|s| state_after(s, 3)).collect();
    foreign.push(state_after(&subjects[index], 0));
    let chosen = subjects.into_iter().nth(index).unwrap();
    let reached = fmi2_conformance::random_calls::random_call_sequences(chosen, foreign, 2000);
    eprintln!("{reached:?}");
    // The sequences get past initialization: they step, restore states and meet errors.
    assert!(reached.steps > 500 && reached.restores > 1000 && reached.errors > 4000, "{reached:?}");
}

#[test]
fn plant_keeps_the_invariants_under_random_calls() {
    check(0);
}

#[test]
fn controller_keeps_the_invariants_under_random_calls() {
    check(1);
}

#[test]
fn excitation_keeps_the_invariants_under_random_calls() {
    check(2);
}
