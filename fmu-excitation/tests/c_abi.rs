//! The built `GyroscopeExcitation` binary driven through its C ABI: the framework's rules.

use fmi2_conformance::{Subject, built_library};
use fmi2_host::Binary;
use fmu_excitation::{Var, description};

fn subject() -> Subject {
    Subject {
        binary: Binary::load(&built_library("fmu-excitation")).expect("the excitation cdylib is built with the tests"),
        guid: description().guid().to_string(),
        // A tunable parameter stands for the input a source FMU does not have.
        input: (Var::OmegaZOffset.into(), 0.3),
        output: Var::OmegaZ.into(),
        fixed_parameter: (Var::ExFrequency.into(), 2.0),
        calculated: None,
        integer: Some(Var::ExShape.into()),
        boolean: None,
        unknown: Var::ALL.len() as u32,
        step: 1e-3,
    }
}

fmi2_conformance::conformance_tests!(subject, steps = 200);
