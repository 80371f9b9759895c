//! An FMI 3.0 host through the C ABI, as a simulator loads an FMU: the functions the project's masters
//! and checks call, resolved once, and the names of all 75 that a binary must export.

use crate::lossy;
use fmi3_types::*;
use std::ffi::{CString, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex};

/// The 75 functions of FMI 3.0 (`fmi3Functions.h`): a binary that lacks one is refused by fmpy and the
/// compliance checkers, whatever interfaces it offers.
pub const FUNCTION_NAMES: [&str; 75] = [
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    "fmi3ActivateModelPartition",
];

type Vr = fmi3ValueReference;

macro_rules! functions3 {
    ($name:ident { $($field:ident : $symbol:literal => $ty:ty),* $(,)? }) => {
        /// The binary's FMI 3 functions that this host calls, resolved once.
        pub struct $name { $(pub $field: $ty),* }

        impl $name {
            unsafe fn resolve(library: &libloading::Library) -> Result<$name, String> {
                for symbol in FUNCTION_NAMES {
                    unsafe { library.get::<*const c_void>(symbol.as_bytes()) }
                        .map_err(|e| format!("{symbol} is not exported: {e}"))?;
                }
                Ok($name { $($field: unsafe {
                    *library.get::<$ty>(concat!($symbol, "\0").as_bytes())
                        .map_err(|e| format!("{} is not exported: {e}", $symbol))?
                }),* })
            }
        }
    };
}

functions3! { Functions3 {
    instantiate_co_simulation: "fmi3InstantiateCoSimulation" => unsafe extern "C" fn(fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3Boolean, fmi3Boolean, *const Vr, size_t, fmi3InstanceEnvironment, fmi3LogMessageCallback, fmi3IntermediateUpdateCallback) -> fmi3Instance,
    instantiate_model_exchange: "fmi3InstantiateModelExchange" => unsafe extern "C" fn(fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3InstanceEnvironment, fmi3LogMessageCallback) -> fmi3Instance,
    free_instance: "fmi3FreeInstance" => unsafe extern "C" fn(fmi3Instance),
    enter_initialization_mode: "fmi3EnterInitializationMode" => unsafe extern "C" fn(fmi3Instance, fmi3Boolean, fmi3Float64, fmi3Float64, fmi3Boolean, fmi3Float64) -> fmi3Status,
    exit_initialization_mode: "fmi3ExitInitializationMode" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    enter_event_mode: "fmi3EnterEventMode" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    update_discrete_states: "fmi3UpdateDiscreteStates" => unsafe extern "C" fn(fmi3Instance, *mut fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean, *mut fmi3Float64) -> fmi3Status,
    enter_step_mode: "fmi3EnterStepMode" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    terminate: "fmi3Terminate" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    get_float64: "fmi3GetFloat64" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3Float64, size_t) -> fmi3Status,
    set_float64: "fmi3SetFloat64" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *const fmi3Float64, size_t) -> fmi3Status,
    get_int32: "fmi3GetInt32" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3Int32, size_t) -> fmi3Status,
    set_int32: "fmi3SetInt32" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *const fmi3Int32, size_t) -> fmi3Status,
    get_int64: "fmi3GetInt64" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3Int64, size_t) -> fmi3Status,
    set_int64: "fmi3SetInt64" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *const fmi3Int64, size_t) -> fmi3Status,
    get_boolean: "fmi3GetBoolean" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3Boolean, size_t) -> fmi3Status,
    set_boolean: "fmi3SetBoolean" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *const fmi3Boolean, size_t) -> fmi3Status,
    do_step: "fmi3DoStep" => unsafe extern "C" fn(fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean, *mut fmi3Float64) -> fmi3Status,
    get_fmu_state: "fmi3GetFMUState" => unsafe extern "C" fn(fmi3Instance, *mut fmi3FMUState) -> fmi3Status,
    set_fmu_state: "fmi3SetFMUState" => unsafe extern "C" fn(fmi3Instance, fmi3FMUState) -> fmi3Status,
    free_fmu_state: "fmi3FreeFMUState" => unsafe extern "C" fn(fmi3Instance, *mut fmi3FMUState) -> fmi3Status,
    get_directional_derivative: "fmi3GetDirectionalDerivative" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *const Vr, size_t, *const fmi3Float64, size_t, *mut fmi3Float64, size_t) -> fmi3Status,
    get_adjoint_derivative: "fmi3GetAdjointDerivative" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *const Vr, size_t, *const fmi3Float64, size_t, *mut fmi3Float64, size_t) -> fmi3Status,
    get_version: "fmi3GetVersion" => unsafe extern "C" fn() -> fmi3String,
    set_debug_logging: "fmi3SetDebugLogging" => unsafe extern "C" fn(fmi3Instance, fmi3Boolean, size_t, *const fmi3String) -> fmi3Status,
    instantiate_scheduled_execution: "fmi3InstantiateScheduledExecution" => unsafe extern "C" fn(fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3InstanceEnvironment, fmi3LogMessageCallback, fmi3ClockUpdateCallback, fmi3LockPreemptionCallback, fmi3UnlockPreemptionCallback) -> fmi3Instance,
    reset: "fmi3Reset" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    get_float32: "fmi3GetFloat32" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3Float32, size_t) -> fmi3Status,
    get_string: "fmi3GetString" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3String, size_t) -> fmi3Status,
    get_clock: "fmi3GetClock" => unsafe extern "C" fn(fmi3Instance, *const Vr, size_t, *mut fmi3Clock) -> fmi3Status,
    enter_configuration_mode: "fmi3EnterConfigurationMode" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    evaluate_discrete_states: "fmi3EvaluateDiscreteStates" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    serialized_fmu_state_size: "fmi3SerializedFMUStateSize" => unsafe extern "C" fn(fmi3Instance, fmi3FMUState, *mut size_t) -> fmi3Status,
    serialize_fmu_state: "fmi3SerializeFMUState" => unsafe extern "C" fn(fmi3Instance, fmi3FMUState, *mut fmi3Byte, size_t) -> fmi3Status,
    deserialize_fmu_state: "fmi3DeserializeFMUState" => unsafe extern "C" fn(fmi3Instance, *const fmi3Byte, size_t, *mut fmi3FMUState) -> fmi3Status,
    get_number_of_continuous_states: "fmi3GetNumberOfContinuousStates" => unsafe extern "C" fn(fmi3Instance, *mut size_t) -> fmi3Status,
    get_number_of_event_indicators: "fmi3GetNumberOfEventIndicators" => unsafe extern "C" fn(fmi3Instance, *mut size_t) -> fmi3Status,
    get_number_of_variable_dependencies: "fmi3GetNumberOfVariableDependencies" => unsafe extern "C" fn(fmi3Instance, Vr, *mut size_t) -> fmi3Status,
    enter_continuous_time_mode: "fmi3EnterContinuousTimeMode" => unsafe extern "C" fn(fmi3Instance) -> fmi3Status,
    set_time: "fmi3SetTime" => unsafe extern "C" fn(fmi3Instance, fmi3Float64) -> fmi3Status,
    set_continuous_states: "fmi3SetContinuousStates" => unsafe extern "C" fn(fmi3Instance, *const fmi3Float64, size_t) -> fmi3Status,
    get_continuous_states: "fmi3GetContinuousStates" => unsafe extern "C" fn(fmi3Instance, *mut fmi3Float64, size_t) -> fmi3Status,
    get_continuous_state_derivatives: "fmi3GetContinuousStateDerivatives" => unsafe extern "C" fn(fmi3Instance, *mut fmi3Float64, size_t) -> fmi3Status,
    completed_integrator_step: "fmi3CompletedIntegratorStep" => unsafe extern "C" fn(fmi3Instance, fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean) -> fmi3Status,
} }

/// A loaded FMI 3 binary.
pub struct Binary3 {
    pub functions: Functions3,
    pub path: std::path::PathBuf,
    _library: libloading::Library,
}

impl Binary3 {
    pub fn load(path: &Path) -> Result<Arc<Binary3>, String> {
        // SAFETY: loading runs the library's initializers; an FMU binary has no others than Rust's.
        let library =
            unsafe { libloading::Library::new(path) }.map_err(|e| format!("cannot load {}: {e}", path.display()))?;
        let functions = unsafe { Functions3::resolve(&library) }.map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Arc::new(Binary3 { functions, path: path.to_path_buf(), _library: library }))
    }
}

/// A message of the FMU, as its log callback passed it.
#[derive(Clone, Debug, PartialEq)]
pub struct LogMessage3 {
    pub status: fmi3Status,
    pub category: String,
    pub text: String,
}

type Log3 = Mutex<Vec<LogMessage3>>;

unsafe extern "C" fn record(
    environment: fmi3InstanceEnvironment,
    status: fmi3Status,
    category: fmi3String,
    text: fmi3String,
) {
    if environment.is_null() {
        return;
    }
    // SAFETY: the environment is the `Log3` box of a live `Instance3`.
    let log = unsafe { &*(environment as *const Log3) };
    let message = LogMessage3 { status, category: lossy(category), text: lossy(text) };
    if std::env::var_os("FMI2_HOST_ECHO").is_some() {
        eprintln!("{} {}: {}", message.status.name(), message.category, message.text);
    }
    log.lock().unwrap_or_else(|p| p.into_inner()).push(message);
}

/// How an FMI 3 step ended, as fmi3DoStep reported it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step3 {
    pub status: fmi3Status,
    pub event_handling_needed: bool,
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

/// One FMI 3 instance (co-simulation or Model Exchange); freed on drop.
pub struct Instance3 {
    pub binary: Arc<Binary3>,
    pub instance: fmi3Instance,
    log: Box<Log3>,
}

// SAFETY: as `Slave`: one instance is called from one thread at a time.
unsafe impl Send for Instance3 {}

/// What a co-simulation instance is made with.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CoSimulationOptions {
    pub event_mode_used: bool,
    pub early_return_allowed: bool,
    pub logging_on: bool,
}

/// Everything the FMU logged, for the message of a failed call.
fn logged(log: &Log3) -> String {
    let messages: Vec<String> = log.lock().unwrap_or_else(|p| p.into_inner()).iter().map(|m| m.text.clone()).collect();
    messages.join(" | ")
}

fn check(status: fmi3Status, what: &str, log: &Log3) -> Result<(), String> {
    if matches!(status, fmi3Status::OK | fmi3Status::Warning) {
        return Ok(());
    }
    Err(format!("{what} returned {}: {}", status.name(), logged(log)))
}

impl Instance3 {
    pub fn co_simulation(
        binary: &Arc<Binary3>,
        name: &str,
        token: &str,
        resources: Option<&str>,
        options: CoSimulationOptions,
    ) -> Result<Instance3, String> {
        let log: Box<Log3> = Box::new(Mutex::new(Vec::new()));
        let (name_c, token_c) =
            (CString::new(name).map_err(|e| e.to_string())?, CString::new(token).map_err(|e| e.to_string())?);
        let resources_c = resources.map(CString::new).transpose().map_err(|e| e.to_string())?;
        let flag = |b: bool| if b { FMI3_TRUE } else { FMI3_FALSE };
        // SAFETY: valid C strings, and a log that outlives the instance.
        let instance = unsafe {
            (binary.functions.instantiate_co_simulation)(
                name_c.as_ptr(),
                token_c.as_ptr(),
                resources_c.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                FMI3_FALSE,
                flag(options.logging_on),
                flag(options.event_mode_used),
                flag(options.early_return_allowed),
                std::ptr::null(),
                0,
                &*log as *const Log3 as *mut c_void,
                Some(record),
                None,
            )
        };
        Self::made(binary, instance, log, name)
    }

    pub fn model_exchange(
        binary: &Arc<Binary3>,
        name: &str,
        token: &str,
        logging_on: bool,
    ) -> Result<Instance3, String> {
        let log: Box<Log3> = Box::new(Mutex::new(Vec::new()));
        let (name_c, token_c) =
            (CString::new(name).map_err(|e| e.to_string())?, CString::new(token).map_err(|e| e.to_string())?);
        let on = if logging_on { FMI3_TRUE } else { FMI3_FALSE };
        // SAFETY: valid C strings, and a log that outlives the instance.
        let instance = unsafe {
            (binary.functions.instantiate_model_exchange)(
                name_c.as_ptr(),
                token_c.as_ptr(),
                std::ptr::null(),
                FMI3_FALSE,
                on,
                &*log as *const Log3 as *mut c_void,
                Some(record),
            )
        };
        Self::made(binary, instance, log, name)
    }

    fn made(binary: &Arc<Binary3>, instance: fmi3Instance, log: Box<Log3>, name: &str) -> Result<Instance3, String> {
        if instance.is_null() {
            return Err(format!("{}: instantiating '{name}' failed: {}", binary.path.display(), logged(&log)));
        }
        Ok(Instance3 { binary: binary.clone(), instance, log })
    }

    pub fn messages(&self) -> Vec<LogMessage3> {
        self.log.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// The text of the last message the FMU logged (empty if none).
    pub fn last_message(&self) -> String {
        self.log.lock().unwrap_or_else(|p| p.into_inner()).last().map(|m| m.text.clone()).unwrap_or_default()
    }

    pub fn clear_messages(&self) {
        self.log.lock().unwrap_or_else(|p| p.into_inner()).clear();
    }

    /// The instance's FMU state, serialized (taken, serialized, freed).
    pub fn serialized_state(&self) -> Result<Vec<u8>, String> {
        let f = self.f();
        let mut state: fmi3FMUState = std::ptr::null_mut();
        check(unsafe { (f.get_fmu_state)(self.instance, &mut state) }, "fmi3GetFMUState", &self.log)?;
        let mut size = 0;
        let sized = check(
            unsafe { (f.serialized_fmu_state_size)(self.instance, state, &mut size) },
            "fmi3SerializedFMUStateSize",
            &self.log,
        );
        let mut bytes = vec![0u8; size];
        let written = sized.and_then(|()| {
            check(
                unsafe { (f.serialize_fmu_state)(self.instance, state, bytes.as_mut_ptr(), size) },
                "fmi3SerializeFMUState",
                &self.log,
            )
        });
        check(unsafe { (f.free_fmu_state)(self.instance, &mut state) }, "fmi3FreeFMUState", &self.log)?;
        written.map(|()| bytes)
    }

    /// Restores a serialized FMU state (deserialized, set, freed).
    pub fn restore_serialized(&self, bytes: &[u8]) -> Result<(), String> {
        let f = self.f();
        let mut state: fmi3FMUState = std::ptr::null_mut();
        check(
            unsafe { (f.deserialize_fmu_state)(self.instance, bytes.as_ptr(), bytes.len(), &mut state) },
            "fmi3DeserializeFMUState",
            &self.log,
        )?;
        let set = check(unsafe { (f.set_fmu_state)(self.instance, state) }, "fmi3SetFMUState", &self.log);
        check(unsafe { (f.free_fmu_state)(self.instance, &mut state) }, "fmi3FreeFMUState", &self.log)?;
        set
    }

    fn f(&self) -> &Functions3 {
        &self.binary.functions
    }

    pub fn enter_initialization_mode(&self, start: f64, stop: Option<f64>) -> Result<(), String> {
        let stop_defined = if stop.is_some() { FMI3_TRUE } else { FMI3_FALSE };
        let status = unsafe {
            (self.f().enter_initialization_mode)(
                self.instance,
                FMI3_FALSE,
                0.0,
                start,
                stop_defined,
                stop.unwrap_or(0.0),
            )
        };
        check(status, "fmi3EnterInitializationMode", &self.log)
    }

    pub fn exit_initialization_mode(&self) -> Result<(), String> {
        check(unsafe { (self.f().exit_initialization_mode)(self.instance) }, "fmi3ExitInitializationMode", &self.log)
    }

    pub fn enter_event_mode(&self) -> Result<(), String> {
        check(unsafe { (self.f().enter_event_mode)(self.instance) }, "fmi3EnterEventMode", &self.log)
    }

    pub fn enter_step_mode(&self) -> Result<(), String> {
        check(unsafe { (self.f().enter_step_mode)(self.instance) }, "fmi3EnterStepMode", &self.log)
    }

    /// Iterates fmi3UpdateDiscreteStates until the FMU needs no more; returns its next event time.
    pub fn update_discrete_states(&self) -> Result<Option<f64>, String> {
        for _ in 0..1000 {
            let (mut again, mut terminate, mut nominals, mut values, mut defined, mut next) = (0, 0, 0, 0, 0, 0.0);
            let status = unsafe {
                (self.f().update_discrete_states)(
                    self.instance,
                    &mut again,
                    &mut terminate,
                    &mut nominals,
                    &mut values,
                    &mut defined,
                    &mut next,
                )
            };
            check(status, "fmi3UpdateDiscreteStates", &self.log)?;
            if again == FMI3_FALSE {
                return Ok((defined != FMI3_FALSE).then_some(next));
            }
        }
        Err("fmi3UpdateDiscreteStates asked for more than 1000 iterations".into())
    }

    pub fn terminate(&self) -> Result<(), String> {
        check(unsafe { (self.f().terminate)(self.instance) }, "fmi3Terminate", &self.log)
    }

    pub fn get_float64(&self, vrs: &[u32]) -> Result<Vec<f64>, String> {
        let mut out = vec![0.0; vrs.len()];
        let status =
            unsafe { (self.f().get_float64)(self.instance, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len()) };
        check(status, "fmi3GetFloat64", &self.log)?;
        Ok(out)
    }

    pub fn set_float64(&self, vrs: &[u32], values: &[f64]) -> Result<(), String> {
        let status =
            unsafe { (self.f().set_float64)(self.instance, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) };
        check(status, "fmi3SetFloat64", &self.log)
    }

    pub fn set_int32(&self, vrs: &[u32], values: &[i32]) -> Result<(), String> {
        let status =
            unsafe { (self.f().set_int32)(self.instance, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) };
        check(status, "fmi3SetInt32", &self.log)
    }

    pub fn set_int64(&self, vrs: &[u32], values: &[i64]) -> Result<(), String> {
        let status =
            unsafe { (self.f().set_int64)(self.instance, vrs.as_ptr(), vrs.len(), values.as_ptr(), values.len()) };
        check(status, "fmi3SetInt64", &self.log)
    }

    pub fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Result<(), String> {
        let bytes: Vec<fmi3Boolean> = values.iter().map(|&b| b as fmi3Boolean).collect();
        let status =
            unsafe { (self.f().set_boolean)(self.instance, vrs.as_ptr(), vrs.len(), bytes.as_ptr(), bytes.len()) };
        check(status, "fmi3SetBoolean", &self.log)
    }

    /// fmi3DoStep with its four results; a status other than OK, Warning or Discard is an error.
    pub fn do_step(&self, current: f64, step: f64) -> Result<Step3, String> {
        let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, f64::NAN);
        let status = unsafe {
            (self.f().do_step)(
                self.instance,
                current,
                step,
                FMI3_TRUE,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        if status != fmi3Status::Discard {
            check(status, "fmi3DoStep", &self.log)?;
        }
        Ok(Step3 {
            status,
            event_handling_needed: event != FMI3_FALSE,
            terminate_simulation: terminate != FMI3_FALSE,
            early_return: early != FMI3_FALSE,
            last_successful_time: last,
        })
    }
}

impl Drop for Instance3 {
    fn drop(&mut self) {
        // SAFETY: made by this binary's instantiate and not freed before.
        unsafe { (self.binary.functions.free_instance)(self.instance) }
    }
}
