//! What a master needs to know of the models it may run in-process: a catalog of FMU crates, handed to
//! it by the crate that links them (the workspace's composition root, `packaging`). The master itself
//! links no model.

use crate::unit::{Direct, Fmi3Options, Unit};
use fmi2_framework::Model;
use fmi2_framework::model_description::ModelDescription;

/// Makes a unit of a model called in-process, named, as its FMI 2 or (with options) FMI 3 archive.
pub type DirectUnit = fn(&str, Option<Fmi3Options>) -> Result<Box<dyn Unit>, String>;

pub struct Entry {
    /// The cargo package that builds the FMU's cdylib.
    pub package: &'static str,
    pub description: fn() -> &'static ModelDescription,
    /// A fresh instance of the model, called directly: as its FMI 2 archive describes it, or with FMI 3
    /// options as its FMI 3 archive does.
    pub direct: DirectUnit,
}

impl Entry {
    pub const fn of<M: Model>(package: &'static str) -> Entry {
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

fn direct<M: Model>(name: &str, fmi3: Option<Fmi3Options>) -> Result<Box<dyn Unit>, String> {
    Ok(Box::new(Direct::<M>::new(name, fmi3)?))
}

/// The FMUs a program links, by model identifier.
#[derive(Clone, Copy)]
pub struct Catalog(pub &'static [Entry]);

impl Catalog {
    pub fn entries(&self) -> &'static [Entry] {
        self.0
    }

    pub fn identifiers(&self) -> Vec<&'static str> {
        self.0.iter().map(Entry::identifier).collect()
    }

    pub fn by_identifier(&self, identifier: &str) -> Result<&'static Entry, String> {
        self.0.iter().find(|e| e.identifier() == identifier).ok_or_else(|| {
            format!("no FMU '{identifier}' in this program's catalog (known: {})", self.identifiers().join(", "))
        })
    }

    /// The model descriptions of the given identifiers, in their order.
    pub fn descriptions<'a>(
        &self,
        identifiers: impl IntoIterator<Item = &'a str>,
    ) -> Result<Vec<&'static ModelDescription>, String> {
        identifiers.into_iter().map(|id| self.by_identifier(id).map(|e| (e.description)())).collect()
    }
}

impl std::fmt::Debug for Catalog {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("Catalog").field(&self.identifiers()).finish()
    }
}

/// Two catalogs are the same when they list the same models in the same order.
impl PartialEq for Catalog {
    fn eq(&self, other: &Catalog) -> bool {
        self.identifiers() == other.identifiers()
    }
}

impl Eq for Catalog {}
