//! One co-simulation unit as the master drives it, whether its model is called directly in this process
//! or its FMU binary is loaded through the C ABI: both give the same calls and the same numbers.

use crate::archive::{self, Limits, TemporaryFolder};
use fmi2_framework::logger::Logger;
use fmi2_framework::model_description::{BaseType, ParsedDescription, parse_description};
use fmi2_framework::{Failure, Instance, Model};
use fmi2_host::{Binary, Slave};
use fmi2_types::fmi2Status;
use std::path::Path;

/// fmi2Warning: the call did its work; the master goes on and tells its user, on standard error.
fn warn(element: &str, call: &str, message: &str) {
    eprintln!("warning: {element}: {call}: {message}");
}

/// The FMI calls a master makes, with failures as messages that name the unit and the call.
pub trait Unit {
    /// The unit's model description, as a master reads it from `modelDescription.xml`.
    fn description(&self) -> &ParsedDescription;
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), String>;
    fn enter_initialization(&mut self) -> Result<(), String>;
    fn exit_initialization(&mut self) -> Result<(), String>;
    fn set_reals(&mut self, vrs: &[u32], xs: &[f64]) -> Result<(), String>;
    fn set_integers(&mut self, vrs: &[u32], ks: &[i32]) -> Result<(), String>;
    fn set_booleans(&mut self, vrs: &[u32], bs: &[bool]) -> Result<(), String>;
    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), String>;
    fn do_step(&mut self, current: f64, step: f64) -> Result<(), String>;
    fn terminate(&mut self) -> Result<(), String>;
}

/// A model of this workspace called through the framework's safe `Instance` API: no C ABI, no FMI
/// binary, the same code path below it.
pub struct Direct<M: Model> {
    name: String,
    instance: Instance<M>,
    description: ParsedDescription,
}

impl<M: Model> Direct<M> {
    pub fn new(name: &str) -> Result<Direct<M>, String> {
        let table = M::description();
        let logger = Logger::new(None, std::ptr::null_mut(), name, false, &table.info.log_categories);
        Ok(Direct {
            name: name.to_string(),
            instance: Instance::new(logger, None, fmi2_framework::Interface::CoSimulation),
            description: parse_description(&table.xml())?,
        })
    }

    fn check(&self, call: &str, outcome: Result<(), Failure>) -> Result<(), String> {
        match outcome {
            Err(f) if f.status == fmi2_framework::types::fmi2Status::Warning => {
                warn(&self.name, call, &f.message);
                Ok(())
            }
            other => other.map_err(|f| format!("{}: {call} returned {}: {}", self.name, f.status.name(), f.message)),
        }
    }
}

impl<M: Model> Unit for Direct<M> {
    fn description(&self) -> &ParsedDescription {
        &self.description
    }

    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), String> {
        let outcome = self.instance.setup_experiment(None, start, stop);
        self.check("fmi2SetupExperiment", outcome)
    }

    fn enter_initialization(&mut self) -> Result<(), String> {
        let outcome = self.instance.enter_initialization();
        self.check("fmi2EnterInitializationMode", outcome)
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let outcome = self.instance.exit_initialization();
        self.check("fmi2ExitInitializationMode", outcome)
    }

    fn set_reals(&mut self, vrs: &[u32], xs: &[f64]) -> Result<(), String> {
        let outcome = self.instance.set_reals(vrs, xs);
        self.check("fmi2SetReal", outcome)
    }

    fn set_integers(&mut self, vrs: &[u32], ks: &[i32]) -> Result<(), String> {
        let outcome = self.instance.set_integers(vrs, ks);
        self.check("fmi2SetInteger", outcome)
    }

    fn set_booleans(&mut self, vrs: &[u32], bs: &[bool]) -> Result<(), String> {
        let outcome = self.instance.set_booleans(vrs, bs);
        self.check("fmi2SetBoolean", outcome)
    }

    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), String> {
        let outcome = self.instance.get(BaseType::Real, vrs, out, |v, i| v.reals[i]);
        self.check("fmi2GetReal", outcome)
    }

    fn do_step(&mut self, current: f64, step: f64) -> Result<(), String> {
        let outcome = self.instance.do_step(current, step);
        self.check("fmi2DoStep", outcome)
    }

    fn terminate(&mut self) -> Result<(), String> {
        let outcome = self.instance.terminate();
        self.check("fmi2Terminate", outcome)
    }
}

/// The `modelDescription.xml` of an `.fmu` archive, read without unpacking the archive.
pub fn archive_description<R: std::io::Read + std::io::Seek>(
    reader: R,
    label: &str,
    limits: &Limits,
) -> Result<ParsedDescription, String> {
    let mut zip = archive::open(reader, label, limits)?;
    description_of(&mut zip, label, limits)
}

fn description_of<R: std::io::Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    label: &str,
    limits: &Limits,
) -> Result<ParsedDescription, String> {
    let xml = archive::read_entry(zip, "modelDescription.xml", limits.max_xml_bytes, label)?;
    let xml = String::from_utf8(xml).map_err(|_| format!("{label}: modelDescription.xml is not UTF-8"))?;
    let description = parse_description(&xml).map_err(|e| format!("{label}: {e}"))?;
    // The identifier names the binary's file: it must not be a path.
    if !archive::is_plain_name(&description.model_identifier) {
        return Err(format!(
            "{label}: modelIdentifier '{}' is not a plain name (letters, digits, _ - .)",
            description.model_identifier
        ));
    }
    Ok(description)
}

/// An unpacked `.fmu` archive with its binary loaded, as any simulator loads it.
pub struct Fmu {
    pub folder: TemporaryFolder,
    pub description: ParsedDescription,
    pub binary: std::sync::Arc<Binary>,
}

impl Fmu {
    pub fn open(archive: &Path) -> Result<Fmu, String> {
        let file = std::fs::File::open(archive).map_err(|e| format!("cannot open {}: {e}", archive.display()))?;
        Fmu::unpack(file, &archive.display().to_string())
    }

    /// Unpacks an archive from any reader (a file, or an entry of an SSP), with the default limits.
    pub fn unpack<R: std::io::Read + std::io::Seek>(reader: R, label: &str) -> Result<Fmu, String> {
        Fmu::unpack_within(reader, label, &Limits::DEFAULT)
    }

    /// Unpacks an untrusted archive into a fresh private folder (see [`archive`]) and loads its binary.
    pub fn unpack_within<R: std::io::Read + std::io::Seek>(
        reader: R,
        label: &str,
        limits: &Limits,
    ) -> Result<Fmu, String> {
        let mut zip = archive::open(reader, label, limits)?;
        let description = description_of(&mut zip, label, limits)?;
        let folder = TemporaryFolder::new("fmu")?;
        archive::unpack(&mut zip, folder.path(), label, limits)?;
        let library =
            folder.path().join(fmi2_host::Platform::native().binary_in_archive(&description.model_identifier));
        // A plain file of the archive: what unpack wrote, never a link to elsewhere.
        match std::fs::symlink_metadata(&library) {
            Ok(m) if m.file_type().is_file() => {}
            _ => {
                return Err(format!(
                    "{label}: no binary {} for this platform",
                    fmi2_host::Platform::native().binary_in_archive(&description.model_identifier)
                ));
            }
        }
        let binary = Binary::load(&library)?;
        Ok(Fmu { folder, description, binary })
    }

    pub fn instantiate(&self, name: &str) -> Result<Slave, String> {
        let resources = fmi2_host::file_uri(&self.folder.path().join("resources"))?;
        Slave::instantiate(&self.binary, name, &self.description.guid, Some(&resources), false)
    }
}

/// An instance of an FMU binary, driven through its C functions.
pub struct Loaded {
    name: String,
    slave: Slave,
    description: ParsedDescription,
    /// Kept so that the unpacked binary outlives the instance.
    _fmu: std::rc::Rc<Fmu>,
}

impl Loaded {
    pub fn new(fmu: std::rc::Rc<Fmu>, name: &str) -> Result<Loaded, String> {
        Ok(Loaded {
            name: name.to_string(),
            slave: fmu.instantiate(name)?,
            description: fmu.description.clone(),
            _fmu: fmu,
        })
    }

    fn check(&self, call: &str, status: fmi2Status) -> Result<(), String> {
        match status {
            fmi2Status::OK => Ok(()),
            fmi2Status::Warning => {
                warn(&self.name, call, &self.slave.last_message());
                Ok(())
            }
            _ => Err(format!("{}: {call} returned {}: {}", self.name, status.name(), self.slave.last_message())),
        }
    }
}

impl Unit for Loaded {
    fn description(&self) -> &ParsedDescription {
        &self.description
    }

    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), String> {
        self.check("fmi2SetupExperiment", self.slave.setup_experiment(start, stop))
    }

    fn enter_initialization(&mut self) -> Result<(), String> {
        self.check("fmi2EnterInitializationMode", self.slave.enter_initialization_mode())
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        self.check("fmi2ExitInitializationMode", self.slave.exit_initialization_mode())
    }

    fn set_reals(&mut self, vrs: &[u32], xs: &[f64]) -> Result<(), String> {
        self.check("fmi2SetReal", self.slave.set_real(vrs, xs))
    }

    fn set_integers(&mut self, vrs: &[u32], ks: &[i32]) -> Result<(), String> {
        self.check("fmi2SetInteger", self.slave.set_integer(vrs, ks))
    }

    fn set_booleans(&mut self, vrs: &[u32], bs: &[bool]) -> Result<(), String> {
        let values: Vec<i32> = bs.iter().map(|&b| b as i32).collect();
        self.check("fmi2SetBoolean", self.slave.set_boolean(vrs, &values))
    }

    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), String> {
        self.check("fmi2GetReal", self.slave.get_real(vrs, out))
    }

    fn do_step(&mut self, current: f64, step: f64) -> Result<(), String> {
        self.check("fmi2DoStep", self.slave.do_step(current, step))
    }

    fn terminate(&mut self) -> Result<(), String> {
        self.check("fmi2Terminate", self.slave.terminate())
    }
}
