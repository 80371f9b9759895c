//! The FMU as the conformance checks see it, shared by the integration tests.

use fmi2_conformance::{Subject, built_library};
use fmi2_host::Binary;
use fmu_controller::{Var, description};

pub fn subject() -> Subject {
    Subject {
        binary: Binary::load(&built_library("fmu-controller")).expect("the controller cdylib is built with the tests"),
        guid: description().guid().to_string(),
        description: description(),
        input: (Var::Qx.into(), 0.6),
        output: Var::Ux.into(),
        fixed_parameter: (Var::Alpha.into(), 30.0),
        calculated: Some(Var::MemoryWeightError.into()),
        integer: Some(Var::ControlMode.into()),
        boolean: Some(Var::Implicit.into()),
        unknown: Var::ALL.len() as u32,
        step: 1e-4,
        step_parameter: Some(Var::SamplePeriod.into()),
    }
}
