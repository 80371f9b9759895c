//! The FMI 2.0 co-simulation framework shared by the project's FMUs.
//!
//! A model implements [`Model`] (its physics or control law and its variable table); the framework owns
//! the C ABI, the instance state machine, the argument checks, logging and FMU state. An FMU crate ends
//! with `fmi2_framework::export_fmi2!(MyModel);`, which exports all 34 functions under their C names.

pub mod ffi;
pub mod ffi3;
pub mod instance;
pub mod library;
pub mod logger;
pub mod model;
pub mod snapshot;
pub mod state;
pub use dtor;
pub use fmi2_types as types;
pub use fmi3_types as types3;

pub use instance::{EventInfo, Instance, Snapshot, time_tolerance};
pub use library::LibraryStatic;
pub use model::{Context, Failure, Model, Phase, StateContext, Values};
pub use model_description;
pub use snapshot::{StateReader, StateWriter};
pub use state::{Face, Interface, State};

/// Declares a model's variables once: an enum whose discriminants are the value references, and
/// `table()`, the list of `model_description::Variable`s in the same order.
#[macro_export]
macro_rules! variable_table {
    ($vis:vis enum $name:ident { $($variant:ident => $definition:expr),* $(,)? }) => {
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(u32)]
        $vis enum $name { $($variant),* }

        impl From<$name> for u32 {
            fn from(v: $name) -> u32 { v as u32 }
        }

        impl $name {
            pub const ALL: &'static [$name] = &[$($name::$variant),*];

            pub fn table() -> Vec<$crate::model_description::Variable> {
                use $name::*;
                let mut variables: Vec<$crate::model_description::Variable> = vec![$($definition),*];
                for (v, id) in variables.iter_mut().zip(Self::ALL) {
                    v.value_reference = *id as u32;
                }
                variables
            }
        }
    };
}

/// The `ModelInfo` of an FMU of this framework: author and version from the calling crate's Cargo
/// manifest, the FMU-state capabilities the framework provides, and its log categories.
#[macro_export]
macro_rules! model_info {
    (identifier: $identifier:expr, description: $description:expr, variable_steps: $variable_steps:expr,
     units: $units:expr, experiment: $experiment:expr, equations: $equations:expr $(,)?) => {
        $crate::model_description::ModelInfo {
            model_name: $identifier,
            model_identifier: $identifier,
            description: $description,
            author: env!("CARGO_PKG_AUTHORS"),
            version: env!("CARGO_PKG_VERSION"),
            capabilities: $crate::model_description::Capabilities::co_simulation($variable_steps),
            units: $units,
            log_categories: $crate::logger::categories(),
            default_experiment: $experiment,
            equations_html: $equations,
        }
    };
}

/// Exports the 25 common and 9 co-simulation functions of FMI 2.0 for `$model`; with `model_exchange`,
/// also the 10 Model Exchange functions (the description must then declare that interface).
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty, model_exchange) => {
        $crate::export_fmi2!($model);
        mod fmi2_model_exchange_exports {
            use super::*;
            use $crate::ffi;
            use $crate::types::*;
            type M = $model;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
                ffi::enter_event_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2NewDiscreteStates(c: fmi2Component, info: *mut fmi2EventInfo) -> fmi2Status {
                unsafe { ffi::new_discrete_states::<M>(c, info) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
                ffi::enter_continuous_time_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
                c: fmi2Component,
                no_prior: fmi2Boolean,
                enter_event_mode: *mut fmi2Boolean,
                terminate_simulation: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { ffi::completed_integrator_step::<M>(c, no_prior, enter_event_mode, terminate_simulation) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
                ffi::set_time::<M>(c, time)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetContinuousStates(
                c: fmi2Component,
                x: *const fmi2Real,
                nx: size_t,
            ) -> fmi2Status {
                unsafe { ffi::set_continuous_states::<M>(c, x, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDerivatives(
                c: fmi2Component,
                derivatives: *mut fmi2Real,
                nx: size_t,
            ) -> fmi2Status {
                unsafe { ffi::get_derivatives::<M>(c, derivatives, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetEventIndicators(
                c: fmi2Component,
                indicators: *mut fmi2Real,
                ni: size_t,
            ) -> fmi2Status {
                unsafe { ffi::get_event_indicators::<M>(c, indicators, ni) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetContinuousStates(
                c: fmi2Component,
                x: *mut fmi2Real,
                nx: size_t,
            ) -> fmi2Status {
                unsafe { ffi::get_continuous_states::<M>(c, x, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
                c: fmi2Component,
                x_nominal: *mut fmi2Real,
                nx: size_t,
            ) -> fmi2Status {
                unsafe { ffi::get_nominals_of_continuous_states::<M>(c, x_nominal, nx) }
            }
        }
    };
    ($model:ty) => {
        mod fmi2_exports {
            use super::*;
            use $crate::ffi;
            use $crate::types::*;
            type M = $model;

            /// Frees what the library keeps when it is unloaded (see `fmi2_framework::library`).
            #[$crate::dtor::dtor(unsafe, method = unload, crate_path = $crate::dtor)]
            fn release_library() {
                unsafe { $crate::library::release_at_unload() }
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
                ffi::get_types_platform()
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> fmi2String {
                ffi::get_version()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: size_t,
                categories: *const fmi2String,
            ) -> fmi2Status {
                unsafe { ffi::set_debug_logging::<M>(c, on, n, categories) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                fmu_type: fmi2Type,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging_on: fmi2Boolean,
            ) -> fmi2Component {
                unsafe { ffi::instantiate::<M>(name, fmu_type, guid, resources, functions, visible, logging_on) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                unsafe { ffi::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tolerance_defined: fmi2Boolean,
                tolerance: fmi2Real,
                start: fmi2Real,
                stop_defined: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                ffi::setup_experiment::<M>(c, tolerance_defined, tolerance, start, stop_defined, stop)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                ffi::enter_initialization_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                ffi::exit_initialization_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                ffi::terminate::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                ffi::reset::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { ffi::get_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                unsafe { ffi::get_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { ffi::get_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *mut fmi2String,
            ) -> fmi2Status {
                unsafe { ffi::get_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *const fmi2Real,
            ) -> fmi2Status {
                unsafe { ffi::set_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                unsafe { ffi::set_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *const fmi2Boolean,
            ) -> fmi2Status {
                unsafe { ffi::set_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                v: *const fmi2String,
            ) -> fmi2Status {
                unsafe { ffi::set_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
                unsafe { ffi::get_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2SetFMUstate(c: fmi2Component, s: fmi2FMUstate) -> fmi2Status {
                ffi::set_fmu_state::<M>(c, s)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, s: *mut fmi2FMUstate) -> fmi2Status {
                unsafe { ffi::free_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut size_t,
            ) -> fmi2Status {
                unsafe { ffi::serialized_fmu_state_size::<M>(c, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                bytes: *mut fmi2Byte,
                size: size_t,
            ) -> fmi2Status {
                unsafe { ffi::serialize_fmu_state::<M>(c, s, bytes, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                bytes: *const fmi2Byte,
                size: size_t,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                unsafe { ffi::deserialize_fmu_state::<M>(c, bytes, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                unknown: *const fmi2ValueReference,
                n_unknown: size_t,
                known: *const fmi2ValueReference,
                n_known: size_t,
                dv_known: *const fmi2Real,
                dv_unknown: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe {
                    ffi::get_directional_derivative::<M>(c, unknown, n_unknown, known, n_known, dv_known, dv_unknown)
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                order: *const fmi2Integer,
                value: *const fmi2Real,
            ) -> fmi2Status {
                unsafe { ffi::set_real_input_derivatives::<M>(c, vr, n, order, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: size_t,
                order: *const fmi2Integer,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { ffi::get_real_output_derivatives::<M>(c, vr, n, order, value) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2DoStep(
                c: fmi2Component,
                current: fmi2Real,
                step: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                ffi::do_step::<M>(c, current, step, no_prior)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                ffi::cancel_step::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Status,
            ) -> fmi2Status {
                unsafe { ffi::get_status::<M>(c, kind, value) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Real,
            ) -> fmi2Status {
                unsafe { ffi::get_real_status::<M>(c, kind, value) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _value: *mut fmi2Integer,
            ) -> fmi2Status {
                ffi::get_integer_status::<M>(c, kind)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                value: *mut fmi2Boolean,
            ) -> fmi2Status {
                unsafe { ffi::get_boolean_status::<M>(c, kind, value) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _value: *mut fmi2String,
            ) -> fmi2Status {
                ffi::get_string_status::<M>(c, kind)
            }
        }
    };
}

/// Exports the 75 functions of FMI 3.0 for `$model` under their C names, beside `export_fmi2!`'s (one
/// binary serves both archives; an instance answers only the face it was made through). Model Exchange
/// is offered where the description declares it; scheduled execution, clocks and configuration mode are
/// refused with the reason.
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod fmi3_exports {
            use super::*;
            use $crate::ffi3;
            use $crate::state::{self, States};
            use $crate::types3::*;
            type M = $model;

            $crate::__fmi3_no_variables_of!(M; fmi3GetFloat32, fmi3SetFloat32, fmi3Float32, "Float32");
            $crate::__fmi3_no_variables_of!(M; fmi3GetInt8, fmi3SetInt8, fmi3Int8, "Int8");
            $crate::__fmi3_no_variables_of!(M; fmi3GetUInt8, fmi3SetUInt8, fmi3UInt8, "UInt8");
            $crate::__fmi3_no_variables_of!(M; fmi3GetInt16, fmi3SetInt16, fmi3Int16, "Int16");
            $crate::__fmi3_no_variables_of!(M; fmi3GetUInt16, fmi3SetUInt16, fmi3UInt16, "UInt16");
            $crate::__fmi3_no_variables_of!(M; fmi3GetUInt32, fmi3SetUInt32, fmi3UInt32, "UInt32");
            $crate::__fmi3_no_variables_of!(M; fmi3GetUInt64, fmi3SetUInt64, fmi3UInt64, "UInt64");


            $crate::__fmi3_not_provided!(M; fmi3EnterConfigurationMode(), "the FMU has no structural parameters (no Configuration Mode)");
            $crate::__fmi3_not_provided!(M; fmi3ExitConfigurationMode(), "the FMU has no structural parameters (no Configuration Mode)");
            $crate::__fmi3_not_provided!(M; fmi3GetIntervalDecimal(vr: *const fmi3ValueReference, n: size_t, i: *mut fmi3Float64, q: *mut fmi3IntervalQualifier), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3GetIntervalFraction(vr: *const fmi3ValueReference, n: size_t, c2: *mut fmi3UInt64, r: *mut fmi3UInt64, q: *mut fmi3IntervalQualifier), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3GetShiftDecimal(vr: *const fmi3ValueReference, n: size_t, s: *mut fmi3Float64), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3GetShiftFraction(vr: *const fmi3ValueReference, n: size_t, c2: *mut fmi3UInt64, r: *mut fmi3UInt64), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3SetIntervalDecimal(vr: *const fmi3ValueReference, n: size_t, i: *const fmi3Float64), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3SetIntervalFraction(vr: *const fmi3ValueReference, n: size_t, c2: *const fmi3UInt64, r: *const fmi3UInt64), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3SetShiftDecimal(vr: *const fmi3ValueReference, n: size_t, s: *const fmi3Float64), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3SetShiftFraction(vr: *const fmi3ValueReference, n: size_t, c2: *const fmi3UInt64, r: *const fmi3UInt64), "the FMU has no clocks");
            $crate::__fmi3_not_provided!(M; fmi3EvaluateDiscreteStates(), "not provided (providesEvaluateDiscreteStates=\"false\")");
            $crate::__fmi3_not_provided!(M; fmi3ActivateModelPartition(clock: fmi3ValueReference, time: fmi3Float64), "the FMU offers no scheduled execution");


            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                _sizes: *mut size_t,
                _values: *mut fmi3Binary,
                _n_values: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::no_variable_of_type::<M>(c, "fmi3GetBinary", state::GET_VALUES, vr, n, "Binary") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                _sizes: *const size_t,
                _values: *const fmi3Binary,
                _n_values: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::no_variable_of_type::<M>(c, "fmi3SetBinary", state::SET_VALUES, vr, n, "Binary") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetClock(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                _values: *mut fmi3Clock,
            ) -> fmi3Status {
                unsafe { ffi3::no_variable_of_type::<M>(c, "fmi3GetClock", States::ALL, vr, n, "Clock") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetClock(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                _values: *const fmi3Clock,
            ) -> fmi3Status {
                unsafe { ffi3::no_variable_of_type::<M>(c, "fmi3SetClock", States::ALL, vr, n, "Clock") }
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> fmi3String {
                ffi3::get_version()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                c: fmi3Instance,
                on: fmi3Boolean,
                n: size_t,
                categories: *const fmi3String,
            ) -> fmi3Status {
                unsafe { ffi3::set_debug_logging::<M>(c, on, n, categories) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                environment: fmi3InstanceEnvironment,
                log_message: fmi3LogMessageCallback,
            ) -> fmi3Instance {
                unsafe {
                    ffi3::instantiate_model_exchange::<M>(
                        name, token, resources, visible, logging_on, environment, log_message,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                event_mode_used: fmi3Boolean,
                early_return_allowed: fmi3Boolean,
                required: *const fmi3ValueReference,
                n_required: size_t,
                environment: fmi3InstanceEnvironment,
                log_message: fmi3LogMessageCallback,
                intermediate_update: fmi3IntermediateUpdateCallback,
            ) -> fmi3Instance {
                unsafe {
                    ffi3::instantiate_co_simulation::<M>(
                        name,
                        token,
                        resources,
                        visible,
                        logging_on,
                        event_mode_used,
                        early_return_allowed,
                        required,
                        n_required,
                        environment,
                        log_message,
                        intermediate_update,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                name: fmi3String,
                token: fmi3String,
                resources: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                environment: fmi3InstanceEnvironment,
                log_message: fmi3LogMessageCallback,
                clock_update: fmi3ClockUpdateCallback,
                lock: fmi3LockPreemptionCallback,
                unlock: fmi3UnlockPreemptionCallback,
            ) -> fmi3Instance {
                unsafe {
                    ffi3::instantiate_scheduled_execution::<M>(
                        name, token, resources, visible, logging_on, environment, log_message, clock_update, lock, unlock,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(c: fmi3Instance) {
                unsafe { ffi3::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterInitializationMode(
                c: fmi3Instance,
                tolerance_defined: fmi3Boolean,
                tolerance: fmi3Float64,
                start: fmi3Float64,
                stop_defined: fmi3Boolean,
                stop: fmi3Float64,
            ) -> fmi3Status {
                ffi3::enter_initialization_mode::<M>(c, tolerance_defined, tolerance, start, stop_defined, stop)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3ExitInitializationMode(c: fmi3Instance) -> fmi3Status {
                ffi3::exit_initialization_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterEventMode(c: fmi3Instance) -> fmi3Status {
                ffi3::enter_event_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3Terminate(c: fmi3Instance) -> fmi3Status {
                ffi3::terminate::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3Reset(c: fmi3Instance) -> fmi3Status {
                ffi3::reset::<M>(c)
            }

            $crate::__fmi3_values!(M; fmi3GetFloat64, fmi3SetFloat64, fmi3Float64, get_float64, set_float64);
            $crate::__fmi3_values!(M; fmi3GetInt32, fmi3SetInt32, fmi3Int32, get_int32, set_int32);
            $crate::__fmi3_values!(M; fmi3GetInt64, fmi3SetInt64, fmi3Int64, get_int64, set_int64);
            $crate::__fmi3_values!(M; fmi3GetBoolean, fmi3SetBoolean, fmi3Boolean, get_boolean, set_boolean);
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetString(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                values: *mut fmi3String,
                n_values: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_string::<M>(c, vr, n, values, n_values) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetString(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                values: *const fmi3String,
                n_values: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::set_string::<M>(c, vr, n, values, n_values) }
            }

            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
                c: fmi3Instance,
                vr: fmi3ValueReference,
                n: *mut size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_number_of_variable_dependencies::<M>(c, vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                c: fmi3Instance,
                dependent: fmi3ValueReference,
                element_indices_of_dependent: *mut size_t,
                independents: *mut fmi3ValueReference,
                element_indices_of_independents: *mut size_t,
                kinds: *mut fmi3DependencyKind,
                n: size_t,
            ) -> fmi3Status {
                unsafe {
                    ffi3::get_variable_dependencies::<M>(
                        c,
                        dependent,
                        element_indices_of_dependent,
                        independents,
                        element_indices_of_independents,
                        kinds,
                        n,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
                unsafe { ffi3::get_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3SetFMUState(c: fmi3Instance, s: fmi3FMUState) -> fmi3Status {
                ffi3::set_fmu_state::<M>(c, s)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: fmi3Instance, s: *mut fmi3FMUState) -> fmi3Status {
                unsafe { ffi3::free_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                c: fmi3Instance,
                s: fmi3FMUState,
                size: *mut size_t,
            ) -> fmi3Status {
                unsafe { ffi3::serialized_fmu_state_size::<M>(c, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                c: fmi3Instance,
                s: fmi3FMUState,
                bytes: *mut fmi3Byte,
                size: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::serialize_fmu_state::<M>(c, s, bytes, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                c: fmi3Instance,
                bytes: *const fmi3Byte,
                size: size_t,
                s: *mut fmi3FMUState,
            ) -> fmi3Status {
                unsafe { ffi3::deserialize_fmu_state::<M>(c, bytes, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
                c: fmi3Instance,
                unknowns: *const fmi3ValueReference,
                n_unknowns: size_t,
                knowns: *const fmi3ValueReference,
                n_knowns: size_t,
                seed: *const fmi3Float64,
                n_seed: size_t,
                sensitivity: *mut fmi3Float64,
                n_sensitivity: size_t,
            ) -> fmi3Status {
                unsafe {
                    ffi3::derivative_product::<M>(
                        ffi3::Product::Directional,
                        c,
                        unknowns,
                        n_unknowns,
                        knowns,
                        n_knowns,
                        seed,
                        n_seed,
                        sensitivity,
                        n_sensitivity,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(
                c: fmi3Instance,
                unknowns: *const fmi3ValueReference,
                n_unknowns: size_t,
                knowns: *const fmi3ValueReference,
                n_knowns: size_t,
                seed: *const fmi3Float64,
                n_seed: size_t,
                sensitivity: *mut fmi3Float64,
                n_sensitivity: size_t,
            ) -> fmi3Status {
                unsafe {
                    ffi3::derivative_product::<M>(
                        ffi3::Product::Adjoint,
                        c,
                        unknowns,
                        n_unknowns,
                        knowns,
                        n_knowns,
                        seed,
                        n_seed,
                        sensitivity,
                        n_sensitivity,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
                c: fmi3Instance,
                discrete_states_need_update: *mut fmi3Boolean,
                terminate_simulation: *mut fmi3Boolean,
                nominals_changed: *mut fmi3Boolean,
                values_changed: *mut fmi3Boolean,
                next_event_time_defined: *mut fmi3Boolean,
                next_event_time: *mut fmi3Float64,
            ) -> fmi3Status {
                unsafe {
                    ffi3::update_discrete_states::<M>(
                        c,
                        discrete_states_need_update,
                        terminate_simulation,
                        nominals_changed,
                        values_changed,
                        next_event_time_defined,
                        next_event_time,
                    )
                }
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterContinuousTimeMode(c: fmi3Instance) -> fmi3Status {
                ffi3::enter_continuous_time_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
                c: fmi3Instance,
                no_prior: fmi3Boolean,
                enter_event_mode: *mut fmi3Boolean,
                terminate_simulation: *mut fmi3Boolean,
            ) -> fmi3Status {
                unsafe { ffi3::completed_integrator_step::<M>(c, no_prior, enter_event_mode, terminate_simulation) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3SetTime(c: fmi3Instance, time: fmi3Float64) -> fmi3Status {
                ffi3::set_time::<M>(c, time)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetContinuousStates(
                c: fmi3Instance,
                x: *const fmi3Float64,
                nx: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::set_continuous_states::<M>(c, x, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
                c: fmi3Instance,
                derivatives: *mut fmi3Float64,
                nx: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_continuous_state_derivatives::<M>(c, derivatives, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetEventIndicators(
                c: fmi3Instance,
                indicators: *mut fmi3Float64,
                ni: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_event_indicators::<M>(c, indicators, ni) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStates(
                c: fmi3Instance,
                x: *mut fmi3Float64,
                nx: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_continuous_states::<M>(c, x, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
                c: fmi3Instance,
                nominals: *mut fmi3Float64,
                nx: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_nominals_of_continuous_states::<M>(c, nominals, nx) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: fmi3Instance, n: *mut size_t) -> fmi3Status {
                unsafe { ffi3::get_number_of_event_indicators::<M>(c, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: fmi3Instance, n: *mut size_t) -> fmi3Status {
                unsafe { ffi3::get_number_of_continuous_states::<M>(c, n) }
            }

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3EnterStepMode(c: fmi3Instance) -> fmi3Status {
                ffi3::enter_step_mode::<M>(c)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(
                c: fmi3Instance,
                vr: *const fmi3ValueReference,
                n: size_t,
                orders: *const fmi3Int32,
                values: *mut fmi3Float64,
                n_values: size_t,
            ) -> fmi3Status {
                unsafe { ffi3::get_output_derivatives::<M>(c, vr, n, orders, values, n_values) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(
                c: fmi3Instance,
                current: fmi3Float64,
                step: fmi3Float64,
                no_prior: fmi3Boolean,
                event_handling_needed: *mut fmi3Boolean,
                terminate_simulation: *mut fmi3Boolean,
                early_return: *mut fmi3Boolean,
                last_successful_time: *mut fmi3Float64,
            ) -> fmi3Status {
                unsafe {
                    ffi3::do_step::<M>(
                        c,
                        current,
                        step,
                        no_prior,
                        event_handling_needed,
                        terminate_simulation,
                        early_return,
                        last_successful_time,
                    )
                }
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_no_variables_of {
    ($m:ty; $get:ident, $set:ident, $t:ty, $name:literal) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: size_t,
            _values: *mut $t,
            _n_values: size_t,
        ) -> fmi3Status {
            unsafe {
                $crate::ffi3::no_variable_of_type::<$m>(c, stringify!($get), $crate::state::GET_VALUES, vr, n, $name)
            }
        }
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: size_t,
            _values: *const $t,
            _n_values: size_t,
        ) -> fmi3Status {
            unsafe {
                $crate::ffi3::no_variable_of_type::<$m>(c, stringify!($set), $crate::state::SET_VALUES, vr, n, $name)
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_not_provided {
    ($m:ty; $name:ident ($($arg:ident : $t:ty),*), $why:literal) => {
        #[unsafe(no_mangle)]
        pub extern "C" fn $name(c: fmi3Instance, $($arg: $t),*) -> fmi3Status {
            $(let _ = $arg;)*
            $crate::ffi3::not_provided::<$m>(c, stringify!($name), $why)
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_values {
    ($m:ty; $get:ident, $set:ident, $t:ty, $get_fn:ident, $set_fn:ident) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: size_t,
            values: *mut $t,
            n_values: size_t,
        ) -> fmi3Status {
            unsafe { $crate::ffi3::$get_fn::<$m>(c, vr, n, values, n_values) }
        }
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: fmi3Instance,
            vr: *const fmi3ValueReference,
            n: size_t,
            values: *const $t,
            n_values: size_t,
        ) -> fmi3Status {
            unsafe { $crate::ffi3::$set_fn::<$m>(c, vr, n, values, n_values) }
        }
    };
}
