//! The FMUs of this workspace: the one list that packaging builds and archives, and that the native
//! master instantiates directly when asked to run the models in-process. Adding an FMU is one line here
//! and its dependency in this crate's manifest.

use crate::unit::{Direct, Unit};
use fmi2_framework::Model;
use fmi2_framework::model_description::ModelDescription;

pub struct Entry {
    /// The cargo package that builds the FMU's cdylib.
    pub package: &'static str,
    pub description: fn() -> &'static ModelDescription,
    /// A fresh instance of the model, called directly.
    pub direct: fn(&str) -> Result<Box<dyn Unit>, String>,
}

impl Entry {
    const fn of<M: Model>(package: &'static str) -> Entry {
        Entry { package, description: M::description, direct: direct::<M> }
    }

    pub fn identifier(&self) -> &'static str {
        (self.description)().info.model_identifier
    }

    /// The file cargo writes for the package's cdylib on a platform.
    pub fn library_file(&self, platform: fmi2_host::Platform) -> String {
        platform.cargo_library(self.package)
    }
}

fn direct<M: Model>(name: &str) -> Result<Box<dyn Unit>, String> {
    Ok(Box::new(Direct::<M>::new(name)?))
}

pub const FMUS: &[Entry] = &[
    Entry::of::<fmu_plant::GyroscopePlant>("fmu-plant"),
    Entry::of::<fmu_controller::FosmcStcController>("fmu-controller"),
    Entry::of::<fmu_excitation::GyroscopeExcitation>("fmu-excitation"),
];

pub fn by_identifier(identifier: &str) -> Result<&'static Entry, String> {
    FMUS.iter().find(|e| e.identifier() == identifier).ok_or_else(|| {
        let known: Vec<&str> = FMUS.iter().map(|e| e.identifier()).collect();
        format!("no FMU '{identifier}' in this workspace (known: {})", known.join(", "))
    })
}
