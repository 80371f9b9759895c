//! A host for FMI 2.0 binaries: loads the shared library, resolves all 34 co-simulation functions (and
//! the 10 Model Exchange ones where the binary has them) and wraps an instance. It records what the FMU
//! logs.

pub mod fmi3;

use fmi2_types::*;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

/// Every function FMI 2.0 requires of a co-simulation binary.
pub const FUNCTION_NAMES: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// The functions FMI 2.0 adds for Model Exchange.
pub const MODEL_EXCHANGE_FUNCTION_NAMES: [&str; 10] = [
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
];

/// A platform an FMU archive carries a binary for: the folder under `binaries/` (FMI 2.0, section 2.3),
/// the Rust target that builds it and the file names of its shared libraries.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Platform {
    Linux64,
    Win64,
    /// FMI 3 archives only (`aarch64-linux`): FMI 2's `linux64` means x86_64.
    Aarch64Linux,
}

impl Platform {
    pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Aarch64Linux];

    /// The platform this host runs on.
    pub const fn native() -> Platform {
        if cfg!(windows) {
            Platform::Win64
        } else if cfg!(target_arch = "aarch64") {
            Platform::Aarch64Linux
        } else {
            Platform::Linux64
        }
    }

    /// Whether FMI 2.0 has a platform folder for it (section 2.3 knows win32/64, linux32/64, darwin32/64).
    pub const fn in_fmi2(self) -> bool {
        !matches!(self, Platform::Aarch64Linux)
    }

    pub const fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Aarch64Linux => "aarch64-linux",
        }
    }

    pub const fn rust_target(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-unknown-linux-gnu",
            Platform::Win64 => "x86_64-pc-windows-gnu",
            Platform::Aarch64Linux => "aarch64-unknown-linux-gnu",
        }
    }

    const fn suffix(self) -> &'static str {
        match self {
            Platform::Linux64 | Platform::Aarch64Linux => ".so",
            Platform::Win64 => ".dll",
        }
    }

    /// The binary's path inside an FMU archive.
    pub fn binary_in_archive(self, model_identifier: &str) -> String {
        format!("binaries/{}/{model_identifier}{}", self.folder(), self.suffix())
    }

    /// The folder under `binaries/` in an FMI 3.0 archive (its platform tuple, section 2.5.1.1).
    pub const fn fmi3_folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "x86_64-linux",
            Platform::Win64 => "x86_64-windows",
            Platform::Aarch64Linux => "aarch64-linux",
        }
    }

    /// The binary's path inside an FMI 3.0 archive.
    pub fn binary_in_fmi3_archive(self, model_identifier: &str) -> String {
        format!("binaries/{}/{model_identifier}{}", self.fmi3_folder(), self.suffix())
    }

    /// The file cargo writes for a package's cdylib.
    pub fn cargo_library(self, package: &str) -> String {
        let prefix = match self {
            Platform::Linux64 | Platform::Aarch64Linux => "lib",
            Platform::Win64 => "",
        };
        format!("{prefix}{}{}", package.replace('-', "_"), self.suffix())
    }
}

/// The `fmuResourceLocation` URI of a folder: `file:///` and the absolute path, percent-encoded, with
/// forward slashes (`file:///C:/dir/` on Windows).
pub fn file_uri(folder: &Path) -> Result<String, String> {
    const PATH_SET: &percent_encoding::AsciiSet = &percent_encoding::NON_ALPHANUMERIC
        .remove(b'/')
        .remove(b'-')
        .remove(b'_')
        .remove(b'.')
        .remove(b'~')
        .remove(b':');
    let absolute = std::path::absolute(folder).map_err(|e| format!("{}: {e}", folder.display()))?;
    let text = absolute.to_str().ok_or_else(|| format!("{} is not UTF-8", absolute.display()))?.replace('\\', "/");
    // A Windows drive path (C:/dir) gets the root slash of a URI path; a UNC path (//server/share) its host.
    let (host, path) = match text.strip_prefix("//") {
        Some(unc) => unc
            .split_once('/')
            .map(|(host, path)| (host.to_string(), format!("/{path}")))
            .unwrap_or((unc.to_string(), "/".into())),
        None if text.starts_with('/') => (String::new(), text),
        None => (String::new(), format!("/{text}")),
    };
    Ok(format!("file://{host}{}", percent_encoding::utf8_percent_encode(&path, PATH_SET)))
}

type Vr = fmi2ValueReference;

macro_rules! functions {
    ($name:ident { $($field:ident : $symbol:literal => $ty:ty),* $(,)? }) => {
        /// The binary's functions, resolved once.
        pub struct $name { $(pub $field: $ty),* }

        impl $name {
            unsafe fn resolve(library: &libloading::Library) -> Result<$name, String> {
                Ok($name { $($field: unsafe {
                    *library.get::<$ty>(concat!($symbol, "\0").as_bytes())
                        .map_err(|e| format!("{} is not exported: {e}", $symbol))?
                }),* })
            }
        }
    };
}

functions! { Functions {
    get_types_platform: "fmi2GetTypesPlatform" => unsafe extern "C" fn() -> fmi2String,
    get_version: "fmi2GetVersion" => unsafe extern "C" fn() -> fmi2String,
    set_debug_logging: "fmi2SetDebugLogging" => unsafe extern "C" fn(fmi2Component, fmi2Boolean, size_t, *const fmi2String) -> fmi2Status,
    instantiate: "fmi2Instantiate" => unsafe extern "C" fn(fmi2String, fmi2Type, fmi2String, fmi2String, *const fmi2CallbackFunctions, fmi2Boolean, fmi2Boolean) -> fmi2Component,
    free_instance: "fmi2FreeInstance" => unsafe extern "C" fn(fmi2Component),
    setup_experiment: "fmi2SetupExperiment" => unsafe extern "C" fn(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status,
    enter_initialization_mode: "fmi2EnterInitializationMode" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    exit_initialization_mode: "fmi2ExitInitializationMode" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    terminate: "fmi2Terminate" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    reset: "fmi2Reset" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    get_real: "fmi2GetReal" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *mut fmi2Real) -> fmi2Status,
    get_integer: "fmi2GetInteger" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *mut fmi2Integer) -> fmi2Status,
    get_boolean: "fmi2GetBoolean" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *mut fmi2Boolean) -> fmi2Status,
    get_string: "fmi2GetString" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *mut fmi2String) -> fmi2Status,
    set_real: "fmi2SetReal" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const fmi2Real) -> fmi2Status,
    set_integer: "fmi2SetInteger" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const fmi2Integer) -> fmi2Status,
    set_boolean: "fmi2SetBoolean" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const fmi2Boolean) -> fmi2Status,
    set_string: "fmi2SetString" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const fmi2String) -> fmi2Status,
    get_fmu_state: "fmi2GetFMUstate" => unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    set_fmu_state: "fmi2SetFMUstate" => unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status,
    free_fmu_state: "fmi2FreeFMUstate" => unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize" => unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut size_t) -> fmi2Status,
    serialize_fmu_state: "fmi2SerializeFMUstate" => unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, size_t) -> fmi2Status,
    deserialize_fmu_state: "fmi2DeSerializeFMUstate" => unsafe extern "C" fn(fmi2Component, *const fmi2Byte, size_t, *mut fmi2FMUstate) -> fmi2Status,
    get_directional_derivative: "fmi2GetDirectionalDerivative" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const Vr, size_t, *const fmi2Real, *mut fmi2Real) -> fmi2Status,
    set_real_input_derivatives: "fmi2SetRealInputDerivatives" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const fmi2Integer, *const fmi2Real) -> fmi2Status,
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives" => unsafe extern "C" fn(fmi2Component, *const Vr, size_t, *const fmi2Integer, *mut fmi2Real) -> fmi2Status,
    do_step: "fmi2DoStep" => unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
    cancel_step: "fmi2CancelStep" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    get_status: "fmi2GetStatus" => unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Status) -> fmi2Status,
    get_real_status: "fmi2GetRealStatus" => unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2Status,
    get_integer_status: "fmi2GetIntegerStatus" => unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Integer) -> fmi2Status,
    get_boolean_status: "fmi2GetBooleanStatus" => unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Boolean) -> fmi2Status,
    get_string_status: "fmi2GetStringStatus" => unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2String) -> fmi2Status,
} }

functions! { ModelExchangeFunctions {
    enter_event_mode: "fmi2EnterEventMode" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    new_discrete_states: "fmi2NewDiscreteStates" => unsafe extern "C" fn(fmi2Component, *mut fmi2EventInfo) -> fmi2Status,
    enter_continuous_time_mode: "fmi2EnterContinuousTimeMode" => unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    completed_integrator_step: "fmi2CompletedIntegratorStep" => unsafe extern "C" fn(fmi2Component, fmi2Boolean, *mut fmi2Boolean, *mut fmi2Boolean) -> fmi2Status,
    set_time: "fmi2SetTime" => unsafe extern "C" fn(fmi2Component, fmi2Real) -> fmi2Status,
    set_continuous_states: "fmi2SetContinuousStates" => unsafe extern "C" fn(fmi2Component, *const fmi2Real, size_t) -> fmi2Status,
    get_derivatives: "fmi2GetDerivatives" => unsafe extern "C" fn(fmi2Component, *mut fmi2Real, size_t) -> fmi2Status,
    get_event_indicators: "fmi2GetEventIndicators" => unsafe extern "C" fn(fmi2Component, *mut fmi2Real, size_t) -> fmi2Status,
    get_continuous_states: "fmi2GetContinuousStates" => unsafe extern "C" fn(fmi2Component, *mut fmi2Real, size_t) -> fmi2Status,
    get_nominals_of_continuous_states: "fmi2GetNominalsOfContinuousStates" => unsafe extern "C" fn(fmi2Component, *mut fmi2Real, size_t) -> fmi2Status,
} }

/// A loaded binary.
pub struct Binary {
    pub functions: Functions,
    /// Present when the binary exports every Model Exchange function.
    pub model_exchange: Option<ModelExchangeFunctions>,
    pub path: std::path::PathBuf,
    _library: libloading::Library,
}

impl Binary {
    pub fn load(path: &Path) -> Result<Arc<Binary>, String> {
        // SAFETY: loading runs the library's initializers; an FMU binary has no others than Rust's.
        let library =
            unsafe { libloading::Library::new(path) }.map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        let functions = unsafe { Functions::resolve(&library)? };
        let model_exchange = unsafe { ModelExchangeFunctions::resolve(&library) }.ok();
        Ok(Arc::new(Binary { functions, model_exchange, path: path.to_path_buf(), _library: library }))
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct LogMessage {
    pub instance: String,
    pub status: c_int,
    pub category: String,
    pub text: String,
}

type Log = Mutex<Vec<LogMessage>>;

unsafe extern "C" {
    fn fmi2_host_logger(
        environment: *mut c_void,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
}

/// A C string the FMU passed, NULL shown as such (for both faces' log callbacks).
pub(crate) fn lossy(p: *const c_char) -> String {
    if p.is_null() {
        String::from("(NULL)")
    } else {
        // SAFETY: non-NULL and NUL-terminated, from the FMU's logger call.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

#[unsafe(no_mangle)]
extern "C" fn fmi2_host_record(
    environment: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    text: *const c_char,
) {
    if environment.is_null() {
        return;
    }
    // SAFETY: the environment is the `Log` box of a live `Slave`.
    let log = unsafe { &*(environment as *const Log) };
    let message = LogMessage { instance: lossy(instance), status, category: lossy(category), text: lossy(text) };
    if std::env::var_os("FMI2_HOST_ECHO").is_some() {
        eprintln!("[{}] {} {}: {}", message.instance, message.status, message.category, message.text);
    }
    log.lock().unwrap_or_else(|p| p.into_inner()).push(message);
}

/// The callbacks every instance of this host receives; `environment` is the instance's log.
pub fn callbacks(log: *const c_void) -> fmi2CallbackFunctions {
    // SAFETY: the variadic C logger has the exact signature of fmi2CallbackLogger.
    let logger: unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...) =
        fmi2_host_logger;
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: log as *mut c_void,
    }
}

/// One co-simulation instance; freed on drop.
pub struct Slave {
    pub binary: Arc<Binary>,
    pub component: fmi2Component,
    log: Box<Log>,
    _callbacks: Box<fmi2CallbackFunctions>,
}

// SAFETY: an instance may be moved to another thread between calls: FMI 2.0 asks only that one instance
// is not called from two threads at once, which `&self` methods on one thread at a time respect.
unsafe impl Send for Slave {}

impl Slave {
    pub fn instantiate(
        binary: &Arc<Binary>,
        name: &str,
        guid: &str,
        resources: Option<&str>,
        logging_on: bool,
    ) -> Result<Slave, String> {
        Self::instantiate_as(binary, FMI2_CO_SIMULATION, name, guid, resources, logging_on)
    }

    /// An instance of either interface (`fmi2ModelExchange` or `fmi2CoSimulation`).
    pub fn instantiate_as(
        binary: &Arc<Binary>,
        fmu_type: fmi2Type,
        name: &str,
        guid: &str,
        resources: Option<&str>,
        logging_on: bool,
    ) -> Result<Slave, String> {
        let log: Box<Log> = Box::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(callbacks(&*log as *const Log as *const c_void));
        let name_c = CString::new(name).map_err(|e| e.to_string())?;
        let guid_c = CString::new(guid).map_err(|e| e.to_string())?;
        let resources_c = resources.map(|r| CString::new(r).expect("no NUL in the resource URI"));
        // SAFETY: valid C strings and callbacks that outlive the instance.
        let component = unsafe {
            (binary.functions.instantiate)(
                name_c.as_ptr(),
                fmu_type,
                guid_c.as_ptr(),
                resources_c.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                FMI2_FALSE,
                logging_on as fmi2Boolean,
            )
        };
        if component.is_null() {
            let messages: Vec<String> = log.lock().unwrap().iter().map(|m| m.text.clone()).collect();
            return Err(format!("fmi2Instantiate returned NULL: {}", messages.join("; ")));
        }
        Ok(Slave { binary: binary.clone(), component, log, _callbacks: callbacks })
    }

    pub fn f(&self) -> &Functions {
        &self.binary.functions
    }

    /// The Model Exchange functions; panics for a binary without them (a test's precondition).
    pub fn me(&self) -> &ModelExchangeFunctions {
        self.binary.model_exchange.as_ref().expect("the binary exports the Model Exchange functions")
    }

    pub fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seeds: &[f64],
        out: &mut [f64],
    ) -> fmi2Status {
        assert!(knowns.len() == seeds.len() && unknowns.len() == out.len());
        unsafe {
            (self.f().get_directional_derivative)(
                self.component,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seeds.as_ptr(),
                out.as_mut_ptr(),
            )
        }
    }

    pub fn set_input_derivatives(&self, vrs: &[u32], orders: &[i32], values: &[f64]) -> fmi2Status {
        assert!(vrs.len() == orders.len() && vrs.len() == values.len());
        unsafe {
            (self.f().set_real_input_derivatives)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                values.as_ptr(),
            )
        }
    }

    pub fn output_derivatives(&self, vrs: &[u32], orders: &[i32], out: &mut [f64]) -> fmi2Status {
        assert!(vrs.len() == orders.len() && vrs.len() == out.len());
        unsafe {
            (self.f().get_real_output_derivatives)(
                self.component,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                out.as_mut_ptr(),
            )
        }
    }

    pub fn set_time(&self, t: f64) -> fmi2Status {
        unsafe { (self.me().set_time)(self.component, t) }
    }

    pub fn set_continuous_states(&self, x: &[f64]) -> fmi2Status {
        unsafe { (self.me().set_continuous_states)(self.component, x.as_ptr(), x.len()) }
    }

    pub fn continuous_states(&self, out: &mut [f64]) -> fmi2Status {
        unsafe { (self.me().get_continuous_states)(self.component, out.as_mut_ptr(), out.len()) }
    }

    pub fn derivatives(&self, out: &mut [f64]) -> fmi2Status {
        unsafe { (self.me().get_derivatives)(self.component, out.as_mut_ptr(), out.len()) }
    }

    pub fn enter_event_mode(&self) -> fmi2Status {
        unsafe { (self.me().enter_event_mode)(self.component) }
    }

    pub fn new_discrete_states(&self, info: &mut fmi2EventInfo) -> fmi2Status {
        unsafe { (self.me().new_discrete_states)(self.component, info) }
    }

    pub fn enter_continuous_time_mode(&self) -> fmi2Status {
        unsafe { (self.me().enter_continuous_time_mode)(self.component) }
    }

    pub fn completed_integrator_step(&self) -> Result<(bool, bool), fmi2Status> {
        let (mut enter, mut terminate) = (FMI2_TRUE, FMI2_TRUE);
        match unsafe { (self.me().completed_integrator_step)(self.component, FMI2_TRUE, &mut enter, &mut terminate) } {
            fmi2Status::OK => Ok((enter != FMI2_FALSE, terminate != FMI2_FALSE)),
            status => Err(status),
        }
    }

    pub fn messages(&self) -> Vec<LogMessage> {
        self.log.lock().unwrap().clone()
    }

    pub fn last_message(&self) -> String {
        self.log.lock().unwrap().last().map(|m| m.text.clone()).unwrap_or_default()
    }

    pub fn clear_messages(&self) {
        self.log.lock().unwrap().clear();
    }

    pub fn setup_experiment(&self, start: f64, stop: Option<f64>) -> fmi2Status {
        unsafe {
            (self.f().setup_experiment)(
                self.component,
                FMI2_FALSE,
                0.0,
                start,
                stop.is_some() as fmi2Boolean,
                stop.unwrap_or(0.0),
            )
        }
    }

    pub fn enter_initialization_mode(&self) -> fmi2Status {
        unsafe { (self.f().enter_initialization_mode)(self.component) }
    }

    pub fn exit_initialization_mode(&self) -> fmi2Status {
        unsafe { (self.f().exit_initialization_mode)(self.component) }
    }

    /// Setup, initialization mode with the given parameter values, and exit: ready to step.
    pub fn initialize(&self, start: f64, stop: Option<f64>, reals: &[(u32, f64)]) -> Result<(), String> {
        let (vrs, xs): (Vec<u32>, Vec<f64>) = reals.iter().copied().unzip();
        for (what, status) in [
            ("fmi2SetupExperiment", self.setup_experiment(start, stop)),
            ("fmi2EnterInitializationMode", self.enter_initialization_mode()),
            ("fmi2SetReal", self.set_real(&vrs, &xs)),
            ("fmi2ExitInitializationMode", self.exit_initialization_mode()),
        ] {
            if status != fmi2Status::OK {
                return Err(format!("{what} returned {}: {}", status.name(), self.last_message()));
            }
        }
        Ok(())
    }

    pub fn terminate(&self) -> fmi2Status {
        unsafe { (self.f().terminate)(self.component) }
    }

    pub fn reset(&self) -> fmi2Status {
        unsafe { (self.f().reset)(self.component) }
    }

    /// Inline: a master's call at every step.
    #[inline]
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> fmi2Status {
        assert_eq!(vrs.len(), out.len());
        unsafe { (self.f().get_real)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    /// Inline: a master's call at every step.
    #[inline]
    pub fn set_real(&self, vrs: &[u32], xs: &[f64]) -> fmi2Status {
        assert_eq!(vrs.len(), xs.len());
        unsafe { (self.f().set_real)(self.component, vrs.as_ptr(), vrs.len(), xs.as_ptr()) }
    }

    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> fmi2Status {
        assert_eq!(vrs.len(), out.len());
        unsafe { (self.f().get_integer)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    pub fn set_integer(&self, vrs: &[u32], xs: &[i32]) -> fmi2Status {
        assert_eq!(vrs.len(), xs.len());
        unsafe { (self.f().set_integer)(self.component, vrs.as_ptr(), vrs.len(), xs.as_ptr()) }
    }

    pub fn get_boolean(&self, vrs: &[u32], out: &mut [i32]) -> fmi2Status {
        assert_eq!(vrs.len(), out.len());
        unsafe { (self.f().get_boolean)(self.component, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }
    }

    pub fn set_boolean(&self, vrs: &[u32], xs: &[i32]) -> fmi2Status {
        assert_eq!(vrs.len(), xs.len());
        unsafe { (self.f().set_boolean)(self.component, vrs.as_ptr(), vrs.len(), xs.as_ptr()) }
    }

    /// Inline: a master's call at every step.
    #[inline]
    pub fn do_step(&self, current: f64, step: f64) -> fmi2Status {
        unsafe { (self.f().do_step)(self.component, current, step, FMI2_TRUE) }
    }

    pub fn get_fmu_state(&self, state: &mut fmi2FMUstate) -> fmi2Status {
        unsafe { (self.f().get_fmu_state)(self.component, state) }
    }

    // The state is handed to the FMU, not dereferenced here: checking it is the FMU's job, and the
    // conformance tests pass foreign and freed states on purpose.
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn set_fmu_state(&self, state: fmi2FMUstate) -> fmi2Status {
        unsafe { (self.f().set_fmu_state)(self.component, state) }
    }

    pub fn free_fmu_state(&self, state: &mut fmi2FMUstate) -> fmi2Status {
        unsafe { (self.f().free_fmu_state)(self.component, state) }
    }

    // The state is handed to the FMU, not dereferenced here: checking it is the FMU's job, and the
    // conformance tests pass foreign and freed states on purpose.
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn serialize(&self, state: fmi2FMUstate) -> Result<Vec<u8>, fmi2Status> {
        let mut size: size_t = 0;
        let status = unsafe { (self.f().serialized_fmu_state_size)(self.component, state, &mut size) };
        if status != fmi2Status::OK {
            return Err(status);
        }
        let mut bytes = vec![0u8; size];
        let status =
            unsafe { (self.f().serialize_fmu_state)(self.component, state, bytes.as_mut_ptr() as *mut fmi2Byte, size) };
        if status != fmi2Status::OK {
            return Err(status);
        }
        Ok(bytes)
    }

    pub fn deserialize(&self, bytes: &[u8], state: &mut fmi2FMUstate) -> fmi2Status {
        unsafe {
            (self.f().deserialize_fmu_state)(self.component, bytes.as_ptr() as *const fmi2Byte, bytes.len(), state)
        }
    }
}

impl Drop for Slave {
    fn drop(&mut self) {
        unsafe { (self.f().free_instance)(self.component) }
    }
}

/// The bytes the C heap holds, from glibc's allocator statistics (a Rust FMU allocates through malloc):
/// the blocks in its arenas and those it maps apart because they are large. None where the C library
/// keeps no such counters (Windows).
pub fn heap_in_use() -> Option<usize> {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: mallinfo2 only reads the allocator's counters.
        let info = unsafe { libc::mallinfo2() };
        Some(info.uordblks + info.hblkhd)
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    None
}
