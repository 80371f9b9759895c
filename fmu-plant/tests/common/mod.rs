//! The FMU as the conformance checks see it, shared by the integration tests.

use fmi2_conformance::{Subject, built_library};
use fmi2_host::Binary;
use fmu_plant::{Var, description};

pub fn subject() -> Subject {
    Subject {
        binary: Binary::load(&built_library("fmu-plant")).expect("the plant cdylib is built with the tests"),
        guid: description().guid().to_string(),
        description: description(),
        input: (Var::Ux.into(), 2.0),
        output: Var::X.into(),
        fixed_parameter: (Var::Kxx.into(), 60.0),
        calculated: Some(Var::OmegaX2.into()),
        integer: None,
        boolean: None,
        unknown: Var::ALL.len() as u32,
        step: 1e-3,
        step_parameter: None,
    }
}
