//! One co-simulation unit as the master drives it, whether its model is called directly in this process
//! or its FMU binary is loaded through the C ABI: both give the same calls and the same numbers.

use crate::archive::{self, Limits, TemporaryFolder};
use fmi2_framework::logger::Logger;
use fmi2_framework::model_description::{BaseType, ParsedDescription, parse_description};
use fmi2_framework::{Failure, Instance, Model};
use fmi2_host::fmi3::{Binary3, CoSimulationOptions, Instance3};
use fmi2_host::{Binary, Slave};
use fmi2_types::fmi2Status;
use fmi3_types::fmi3Status;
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
    /// Steps from `current` by `step`; `Some(t)` when the unit returned early at t (FMI 3, where the
    /// master allowed it), `None` when it reached the end of the step.
    fn do_step(&mut self, current: f64, step: f64) -> Result<Option<f64>, String>;
    fn terminate(&mut self) -> Result<(), String>;
}

/// A model of this workspace called through the framework's safe `Instance` API: no C ABI, no FMI
/// binary, the same code path below it.
pub struct Direct<M: Model> {
    name: String,
    instance: Instance<M>,
    description: ParsedDescription,
    fmi3: bool,
}

/// How a master instantiates an FMI 3 co-simulation unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Fmi3Options {
    pub early_return_allowed: bool,
}

impl<M: Model> Direct<M> {
    /// The model as its FMI 2 archive or, with `fmi3`, as its FMI 3 archive describes it (there, with
    /// early return allowed where the master asks for it).
    pub fn new(name: &str, fmi3: Option<Fmi3Options>) -> Result<Direct<M>, String> {
        let table = M::description();
        let logger = Logger::new(None, std::ptr::null_mut(), name, false, &table.info.log_categories);
        let mut instance = Instance::new(logger, None, fmi2_framework::Interface::CoSimulation);
        instance.allow_early_return(fmi3.is_some_and(|o| o.early_return_allowed));
        let xml = if fmi3.is_some() { table.xml3() } else { table.xml() };
        Ok(Direct { name: name.to_string(), instance, description: parse_description(&xml)?, fmi3: fmi3.is_some() })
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

    fn do_step(&mut self, current: f64, step: f64) -> Result<Option<f64>, String> {
        if !self.fmi3 {
            let outcome = self.instance.do_step(current, step);
            return self.check("fmi2DoStep", outcome).map(|()| None);
        }
        let (end, outcome) = self.instance.do_step_until_event(current, step);
        self.check("fmi3DoStep", outcome)?;
        Ok(end.filter(|e| e.early_return).map(|e| e.time))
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

/// Unpacks an untrusted archive of the given FMI version into a fresh private folder (see [`archive`]);
/// returns the folder, the description and the path of this platform's binary, a plain file of the
/// archive (what unpack wrote, never a link to elsewhere).
fn unpack_for_this_platform<R: std::io::Read + std::io::Seek>(
    reader: R,
    label: &str,
    limits: &Limits,
    fmi_version: u8,
) -> Result<(TemporaryFolder, ParsedDescription, std::path::PathBuf), String> {
    let mut zip = archive::open(reader, label, limits)?;
    let description = description_of(&mut zip, label, limits)?;
    if description.fmi_version != fmi_version {
        return Err(format!("{label}: an FMI {}.0 archive, not FMI {fmi_version}.0", description.fmi_version));
    }
    let platform = fmi2_host::Platform::native();
    let (inside, binaries) = match fmi_version {
        3 => (platform.binary_in_fmi3_archive(&description.model_identifier), platform.fmi3_folder()),
        _ => (platform.binary_in_archive(&description.model_identifier), platform.folder()),
    };
    // The other platforms' binaries are most of an archive's bytes (the Windows DLLs with their runtime)
    // and nothing here loads them: only this platform's folder is written.
    let this_platform = format!("binaries/{binaries}/");
    let wanted = |name: &str| !name.starts_with("binaries/") || name == "binaries/" || name.starts_with(&this_platform);
    let folder = TemporaryFolder::new("fmu")?;
    archive::unpack(&mut zip, folder.path(), label, limits, wanted)?;
    let library = folder.path().join(&inside);
    match std::fs::symlink_metadata(&library) {
        Ok(m) if m.file_type().is_file() => Ok((folder, description, library)),
        _ => Err(format!("{label}: no binary {inside} for this platform")),
    }
}

/// The archives a thread has unpacked and loaded, with their bytes, newest last.
pub(crate) type Unpacked<F> = std::cell::RefCell<Vec<(Vec<u8>, std::rc::Rc<F>)>>;

thread_local! {
    /// A process that runs loops one after another (a sweep's worker, a benchmark) unpacks and loads each
    /// archive once, as FMI tools load an FMU once for its instances; its library then keeps what it
    /// computed once (the controller's memory designs) for the next run. Freed when the thread ends.
    pub(crate) static UNPACKED: Unpacked<Fmu> = const { std::cell::RefCell::new(Vec::new()) };
    pub(crate) static UNPACKED3: Unpacked<Fmu3> = const { std::cell::RefCell::new(Vec::new()) };
}

/// How many archives a thread keeps loaded.
const KEPT_ARCHIVES: usize = 8;

/// An unpacked archive, as far as the cache needs to know.
pub(crate) trait Unpackable {
    fn description(&self) -> &ParsedDescription;
}

impl Unpackable for Fmu {
    fn description(&self) -> &ParsedDescription {
        &self.description
    }
}

impl Unpackable for Fmu3 {
    fn description(&self) -> &ParsedDescription {
        &self.description
    }
}

/// The archive of these bytes as this thread unpacked it before, or unpacked now by `unpack` (and kept,
/// unless it may be instantiated only once per process: such an FMU gets a fresh copy, and with it a
/// library of its own, every time).
pub(crate) fn unpacked<F: Unpackable>(
    cache: &'static std::thread::LocalKey<Unpacked<F>>,
    bytes: Vec<u8>,
    unpack: impl FnOnce(&[u8]) -> Result<F, String>,
) -> Result<std::rc::Rc<F>, String> {
    if let Some(found) = cache.with_borrow(|kept| kept.iter().find(|(b, _)| *b == bytes).map(|(_, f)| f.clone())) {
        return Ok(found);
    }
    let fmu = std::rc::Rc::new(unpack(&bytes)?);
    if !fmu.description().once_per_process {
        cache.with_borrow_mut(|kept| {
            if kept.len() == KEPT_ARCHIVES {
                kept.remove(0);
            }
            kept.push((bytes, fmu.clone()));
        });
    }
    Ok(fmu)
}

/// Forgets the archives this thread keeps: their folders go once no instance holds them.
pub fn forget_unpacked() {
    UNPACKED.with_borrow_mut(Vec::clear);
    UNPACKED3.with_borrow_mut(Vec::clear);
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
        let (folder, description, library) = unpack_for_this_platform(reader, label, limits, 2)?;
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

    /// OK inline, as at nearly every call; the rest out of the way.
    #[inline]
    fn check(&self, call: &str, status: fmi2Status) -> Result<(), String> {
        if status == fmi2Status::OK { Ok(()) } else { self.check_not_ok(call, status) }
    }

    #[cold]
    fn check_not_ok(&self, call: &str, status: fmi2Status) -> Result<(), String> {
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

    fn do_step(&mut self, current: f64, step: f64) -> Result<Option<f64>, String> {
        self.check("fmi2DoStep", self.slave.do_step(current, step)).map(|()| None)
    }

    fn terminate(&mut self) -> Result<(), String> {
        self.check("fmi2Terminate", self.slave.terminate())
    }
}

/// An unpacked FMI 3 archive with its binary (`binaries/<tuple>/`) loaded.
pub struct Fmu3 {
    pub folder: TemporaryFolder,
    pub description: ParsedDescription,
    pub binary: std::sync::Arc<Binary3>,
}

impl Fmu3 {
    pub fn open(archive: &Path) -> Result<Fmu3, String> {
        let file = std::fs::File::open(archive).map_err(|e| format!("cannot open {}: {e}", archive.display()))?;
        Fmu3::unpack_within(file, &archive.display().to_string(), &Limits::DEFAULT)
    }

    /// Unpacks an untrusted archive into a fresh private folder (see [`archive`]) and loads its binary.
    pub fn unpack_within<R: std::io::Read + std::io::Seek>(
        reader: R,
        label: &str,
        limits: &Limits,
    ) -> Result<Fmu3, String> {
        let (folder, description, library) = unpack_for_this_platform(reader, label, limits, 3)?;
        let binary = Binary3::load(&library)?;
        Ok(Fmu3 { folder, description, binary })
    }
}

/// An instance of an FMI 3 binary in co-simulation, driven through its C functions.
pub struct Loaded3 {
    name: String,
    instance: Instance3,
    description: ParsedDescription,
    start: f64,
    stop: Option<f64>,
    /// The log messages already looked at for warnings.
    told: usize,
    _fmu: std::rc::Rc<Fmu3>,
}

impl Loaded3 {
    pub fn new(fmu: std::rc::Rc<Fmu3>, name: &str, options: Fmi3Options) -> Result<Loaded3, String> {
        let resources = fmu.folder.path().join("resources");
        let resources = format!("{}{}", resources.display(), std::path::MAIN_SEPARATOR);
        let instance = Instance3::co_simulation(
            &fmu.binary,
            name,
            &fmu.description.guid,
            Some(&resources),
            CoSimulationOptions { early_return_allowed: options.early_return_allowed, ..Default::default() },
        )?;
        Ok(Loaded3 {
            name: name.to_string(),
            instance,
            description: fmu.description.clone(),
            start: 0.0,
            stop: None,
            told: 0,
            _fmu: fmu,
        })
    }

    /// The FMI 3 host's errors name the call; warnings went to the log, and are told here once.
    fn check<T>(&mut self, outcome: Result<T, String>) -> Result<T, String> {
        let messages = self.instance.messages();
        for message in messages[self.told.min(messages.len())..].iter().filter(|m| m.status == fmi3Status::Warning) {
            warn(&self.name, &message.category, &message.text);
        }
        self.told = messages.len();
        outcome.map_err(|e| format!("{}: {e}", self.name))
    }
}

impl Unit for Loaded3 {
    fn description(&self) -> &ParsedDescription {
        &self.description
    }

    /// FMI 3 sets the experiment up on entering initialization.
    fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), String> {
        (self.start, self.stop) = (start, stop);
        Ok(())
    }

    fn enter_initialization(&mut self) -> Result<(), String> {
        let outcome = self.instance.enter_initialization_mode(self.start, self.stop);
        self.check(outcome)
    }

    fn exit_initialization(&mut self) -> Result<(), String> {
        let outcome = self.instance.exit_initialization_mode();
        self.check(outcome)
    }

    fn set_reals(&mut self, vrs: &[u32], xs: &[f64]) -> Result<(), String> {
        let outcome = self.instance.set_float64(vrs, xs);
        self.check(outcome)
    }

    /// The master's integers are FMI 2's: Int32 variables, and enumerations, which FMI 3 sets as Int64.
    fn set_integers(&mut self, vrs: &[u32], ks: &[i32]) -> Result<(), String> {
        for (&vr, &k) in vrs.iter().zip(ks) {
            let enumeration =
                self.description.variables.iter().any(|v| v.value_reference == vr && v.type_name == "Enumeration");
            let outcome = if enumeration {
                self.instance.set_int64(&[vr], &[k as i64])
            } else {
                self.instance.set_int32(&[vr], &[k])
            };
            self.check(outcome)?;
        }
        Ok(())
    }

    fn set_booleans(&mut self, vrs: &[u32], bs: &[bool]) -> Result<(), String> {
        let outcome = self.instance.set_boolean(vrs, bs);
        self.check(outcome)
    }

    fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<(), String> {
        let values = self.instance.get_float64(vrs).map_err(|e| format!("{}: {e}", self.name))?;
        out.copy_from_slice(&values);
        Ok(())
    }

    fn do_step(&mut self, current: f64, step: f64) -> Result<Option<f64>, String> {
        let step3 = self.instance.do_step(current, step);
        let step3 = self.check(step3)?;
        if step3.status == fmi3Status::Discard {
            return Err(format!(
                "{}: fmi3DoStep from {current} by {step} returned fmi3Discard at {}",
                self.name, step3.last_successful_time
            ));
        }
        Ok(step3.early_return.then_some(step3.last_successful_time))
    }

    fn terminate(&mut self) -> Result<(), String> {
        let outcome = self.instance.terminate();
        self.check(outcome)
    }
}
