//! The FMU as the conformance checks see it, shared by the integration tests.

use fmi2_conformance::{Subject, built_library};
use fmi2_host::Binary;
use fmu_excitation::{Var, description};

pub fn subject() -> Subject {
    Subject {
        binary: Binary::load(&built_library("fmu-excitation")).expect("the excitation cdylib is built with the tests"),
        guid: description().guid().to_string(),
        description: description(),
        // A tunable parameter stands for the input a source FMU does not have.
        input: (Var::OmegaZOffset.into(), 0.3),
        output: Var::OmegaZ.into(),
        fixed_parameter: (Var::ExFrequency.into(), 2.0),
        calculated: None,
        integer: Some(Var::ExShape.into()),
        boolean: None,
        unknown: Var::ALL.len() as u32,
        step: 1e-3,
        step_parameter: None,
    }
}
