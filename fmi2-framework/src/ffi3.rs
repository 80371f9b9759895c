//! The FMI 3.0 face: its 75 functions as generic Rust functions over a `Model`, on the same instance
//! core as the FMI 2 face (`ffi`). `export_fmi3!` gives each its C name. What an FMU of this framework
//! does not have (scheduled execution, clocks, configuration mode, the types its variables do not use)
//! returns fmi3Error with the reason; nothing panics across the boundary.

use crate::ffi::{self, call_for_in, call_in, slice, slice_mut, text};
use crate::instance::Instance;
use crate::logger::{Logger, Sink, fmi3_status};
use crate::model::{Failure, Model};
use crate::state::{self, Face, Interface, State, States};
use fmi3_types::*;
use model_description::{BaseType, Causality, Kind};
use std::ffi::{CStr, CString};

const FACE: Face = Face::Fmi3;

fn call<M: Model>(
    c: fmi3Instance,
    function: &'static str,
    allowed: States,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi3Status {
    fmi3_status(call_in::<M>(FACE, c, function, allowed, body))
}

fn call_for<M: Model>(
    c: fmi3Instance,
    function: &'static str,
    interface: Interface,
    allowed: States,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi3Status {
    fmi3_status(call_for_in::<M>(FACE, c, function, interface, allowed, body))
}

fn flag(b: bool) -> fmi3Boolean {
    if b { FMI3_TRUE } else { FMI3_FALSE }
}

/// Writes through an out-pointer the standard requires, refusing NULL.
unsafe fn put<T>(pointer: *mut T, value: T, what: &str) -> Result<(), Failure> {
    if pointer.is_null() {
        return Err(Failure::error(format!("{what} is NULL")));
    }
    // SAFETY: non-NULL; the master passes a pointer to a T.
    unsafe { pointer.write(value) };
    Ok(())
}

/// Writes through an out-pointer that the master may leave NULL when it does not want the value.
unsafe fn put_if_wanted<T>(pointer: *mut T, value: T) {
    if !pointer.is_null() {
        // SAFETY: non-NULL; the master passes a pointer to a T.
        unsafe { pointer.write(value) };
    }
}

pub fn get_version() -> fmi3String {
    c"3.0".as_ptr()
}

/// What every fmi3Instantiate function shares: the callbacks, the name, the token and the interface.
#[allow(clippy::too_many_arguments)]
unsafe fn instantiate<M: Model>(
    function: &'static str,
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    interface: Option<Interface>,
    configure: impl FnOnce(&mut Instance<M>) -> Result<(), String>,
) -> fmi3Instance {
    let outcome = crate::library::guarded(|| {
        let description = M::description();
        // SAFETY: NULL or NUL-terminated strings.
        let name = unsafe { text(instance_name) };
        let logger = Logger::to_sink(
            Sink::Fmi3(log_message),
            environment,
            name.as_deref().unwrap_or(""),
            logging_on != FMI3_FALSE,
            &description.info.log_categories,
        );
        let refuse = |why: String| {
            logger.error(&format!("{function}: {why}"));
            std::ptr::null_mut()
        };
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            return refuse("the instance name is NULL or empty".into());
        };
        let identifier = description.info.model_identifier;
        let Some(interface) = interface else {
            return refuse(format!("'{name}': {identifier} offers no scheduled execution"));
        };
        if interface == Interface::ModelExchange && !description.fmi3_model_exchange() {
            return refuse(format!("'{name}': {identifier} offers co-simulation only, no Model Exchange"));
        }
        // SAFETY: NULL or a NUL-terminated string.
        let Some(given) = (unsafe { text(instantiation_token) }) else {
            return refuse("the instantiation token is NULL".into());
        };
        let token = description.instantiation_token();
        if given != token {
            return refuse(format!(
                "instantiation token '{given}' does not match this binary's '{token}': the modelDescription.xml belongs to another build"
            ));
        }
        // FMI 3 passes the resources folder as a native path (not a URI); it may be absent.
        // SAFETY: NULL or a NUL-terminated string.
        let resources = unsafe { text(resource_path) }.filter(|p| !p.is_empty());
        let mut instance = Box::new(Instance::<M>::new(logger, resources, interface));
        instance.face = FACE;
        if let Err(why) = configure(&mut instance) {
            instance.logger.error(&format!("{function}: '{name}': {why}"));
            return std::ptr::null_mut();
        }
        instance.logger.event(&format!("{function}: '{name}' instantiated"));
        let pointer = Box::into_raw(instance) as fmi3Instance;
        crate::library::register(pointer as usize);
        pointer
    });
    outcome.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// The pointers must be NULL or what FMI 3.0 says they point to.
pub unsafe fn instantiate_model_exchange<M: Model>(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    unsafe {
        instantiate::<M>(
            "fmi3InstantiateModelExchange",
            instance_name,
            instantiation_token,
            resource_path,
            logging_on,
            environment,
            log_message,
            Some(Interface::ModelExchange),
            |_| Ok(()),
        )
    }
}

/// # Safety
/// The pointers must be NULL or what FMI 3.0 says they point to.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    early_return_allowed: fmi3Boolean,
    _required_intermediate_variables: *const fmi3ValueReference,
    n_required_intermediate_variables: size_t,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    unsafe {
        instantiate::<M>(
            "fmi3InstantiateCoSimulation",
            instance_name,
            instantiation_token,
            resource_path,
            logging_on,
            environment,
            log_message,
            Some(Interface::CoSimulation),
            |inst| {
                if n_required_intermediate_variables != 0 {
                    return Err(format!(
                        "{n_required_intermediate_variables} intermediate variables required, but the FMU provides no \
                         intermediate update (providesIntermediateUpdate=\"false\")"
                    ));
                }
                // Accepted from every FMU (fmpy passes it whatever hasEventMode says): one without instants of
                // its own then just never asks for Event Mode after a step.
                inst.event_mode_used = event_mode_used != FMI3_FALSE;
                inst.early_return_allowed = early_return_allowed != FMI3_FALSE;
                Ok(())
            },
        )
    }
}

/// # Safety
/// The pointers must be NULL or what FMI 3.0 says they point to.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_scheduled_execution<M: Model>(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _clock_update: fmi3ClockUpdateCallback,
    _lock_preemption: fmi3LockPreemptionCallback,
    _unlock_preemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    unsafe {
        instantiate::<M>(
            "fmi3InstantiateScheduledExecution",
            instance_name,
            instantiation_token,
            resource_path,
            logging_on,
            environment,
            log_message,
            None,
            |_| Ok(()),
        )
    }
}

/// # Safety
/// `c` must be NULL or an instance; anything else that was never instantiated is ignored.
pub unsafe fn free_instance<M: Model>(c: fmi3Instance) {
    // The registry tells instances of either face apart by their model only; the face is the instance's.
    unsafe { ffi::free_instance::<M>(c) }
}

/// # Safety
/// As `fmi3SetDebugLogging`.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi3Instance,
    logging_on: fmi3Boolean,
    n: size_t,
    categories: *const fmi3String,
) -> fmi3Status {
    fmi3_status(unsafe {
        ffi::set_debug_logging_in::<M>(FACE, "fmi3SetDebugLogging", c, logging_on != FMI3_FALSE, n, categories)
    })
}

pub fn enter_initialization_mode<M: Model>(
    c: fmi3Instance,
    tolerance_defined: fmi3Boolean,
    tolerance: fmi3Float64,
    start_time: fmi3Float64,
    stop_time_defined: fmi3Boolean,
    stop_time: fmi3Float64,
) -> fmi3Status {
    call::<M>(c, "fmi3EnterInitializationMode", state::FMI3_ENTER_INITIALIZATION, |inst| {
        inst.setup_experiment(
            (tolerance_defined != FMI3_FALSE).then_some(tolerance),
            start_time,
            (stop_time_defined != FMI3_FALSE).then_some(stop_time),
        )?;
        inst.enter_initialization()
    })
}

pub fn exit_initialization_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    call::<M>(c, "fmi3ExitInitializationMode", state::EXIT_INITIALIZATION, |inst| inst.exit_initialization())
}

pub fn enter_event_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    call::<M>(c, "fmi3EnterEventMode", state::FMI3_ENTER_EVENT_MODE, |inst| {
        let step_mode = inst.state() == State::StepComplete;
        if step_mode && !inst.event_mode_used {
            return Err(Failure::error("the instance was made without eventModeUsed: co-simulation has no Event Mode"));
        }
        if !step_mode && inst.interface() == Interface::CoSimulation {
            return Err(Failure::error(format!("not allowed in state {}", inst.state().name_in(FACE))));
        }
        inst.enter_event_mode()
    })
}

pub fn terminate<M: Model>(c: fmi3Instance) -> fmi3Status {
    call::<M>(c, "fmi3Terminate", state::TERMINATE, |inst| inst.terminate())
}

pub fn reset<M: Model>(c: fmi3Instance) -> fmi3Status {
    call::<M>(c, "fmi3Reset", state::RESET, |inst| inst.reset())
}

/// FMI 3's value arrays carry their own length: for scalar variables it is the number of references.
fn check_counts(n_vr: size_t, n_values: size_t) -> Result<(), Failure> {
    if n_vr != n_values {
        return Err(Failure::error(format!(
            "{n_values} values for {n_vr} value references: every variable of this FMU is a scalar"
        )));
    }
    Ok(())
}

/// The independent variable `time` is the last value reference, after the table's variables.
fn time_reference<M: Model>() -> u32 {
    M::description().time_value_reference()
}

/// FMI 3 reads enumerations through Int64 and Int32 variables through Int32: the table's Integer kind
/// covers both, so the face checks which one a reference names.
fn check_integer_kind<M: Model>(vrs: &[u32], enumeration: bool, type_name: &str) -> Result<(), Failure> {
    for &vr in vrs {
        if let Some(v) = M::description().variable(vr)
            && v.kind.base_type() == BaseType::Integer
            && matches!(v.kind, Kind::Enumeration(_)) != enumeration
        {
            let declared = if enumeration { "Int32" } else { "Enumeration (read and set through Int64)" };
            return Err(Failure::error(format!(
                "value reference {vr} is '{}', of type {declared}, not {type_name}",
                v.name
            )));
        }
    }
    Ok(())
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn get_float64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *mut fmi3Float64,
    n_values: size_t,
) -> fmi3Status {
    // SAFETY: passed on from the caller. `time` is no variable of the table, so it goes the whole way.
    if n_vr == n_values
        && let Some(status) = unsafe { ffi::get_table_reals::<M>(FACE, c, "fmi3GetFloat64", vr, n_vr, value) }
    {
        return fmi3_status(status);
    }
    ffi::whole_way(move || {
        call::<M>(c, "fmi3GetFloat64", state::GET_VALUES, |inst| {
            check_counts(n_vr, n_values)?;
            let (vrs, out) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice_mut(value, n_vr, "values")?) };
            let time = time_reference::<M>();
            if !vrs.contains(&time) {
                return inst.get(BaseType::Real, vrs, out, |v, i| v.reals[i]);
            }
            let others: Vec<u32> = vrs.iter().copied().filter(|&r| r != time).collect();
            let mut got = vec![0.0; others.len()];
            inst.get(BaseType::Real, &others, &mut got, |v, i| v.reals[i])?;
            let mut got = got.into_iter();
            for (slot, &r) in out.iter_mut().zip(vrs) {
                *slot = if r == time { inst.time() } else { got.next().expect("one value per other reference") };
            }
            Ok(())
        })
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn get_int32<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *mut fmi3Int32,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3GetInt32", state::GET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, out) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice_mut(value, n_vr, "values")?) };
        check_integer_kind::<M>(vrs, false, "Int32")?;
        inst.get(BaseType::Integer, vrs, out, |v, i| v.integers[i])
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn get_int64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *mut fmi3Int64,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3GetInt64", state::GET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, out) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice_mut(value, n_vr, "values")?) };
        check_integer_kind::<M>(vrs, true, "Int64")?;
        inst.get(BaseType::Integer, vrs, out, |v, i| v.integers[i] as i64)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn get_boolean<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *mut fmi3Boolean,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3GetBoolean", state::GET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, out) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice_mut(value, n_vr, "values")?) };
        inst.get(BaseType::Boolean, vrs, out, |v, i| flag(v.booleans[i]))
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements. The strings stay valid until
/// the next call.
pub unsafe fn get_string<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *mut fmi3String,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3GetString", state::GET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, out) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice_mut(value, n_vr, "values")?) };
        inst.string_pointers(vrs, out)
    })
}

/// The independent variable is never set: the master gives time through the step or fmi3SetTime.
fn refuse_time<M: Model>(vrs: &[u32]) -> Result<(), Failure> {
    if vrs.contains(&time_reference::<M>()) {
        return Err(Failure::error(
            "'time' is the independent variable: it is set by fmi3EnterInitializationMode, fmi3DoStep or fmi3SetTime",
        ));
    }
    Ok(())
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn set_float64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *const fmi3Float64,
    n_values: size_t,
) -> fmi3Status {
    // SAFETY: passed on from the caller. `time` is no input of the table, so it goes the whole way.
    if n_vr == n_values && unsafe { ffi::set_real_inputs::<M>(FACE, c, vr, n_vr, value) } {
        return fmi3Status::OK;
    }
    ffi::whole_way(move || {
        call::<M>(c, "fmi3SetFloat64", state::SET_VALUES, |inst| {
            check_counts(n_vr, n_values)?;
            let (vrs, xs) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice(value, n_vr, "values")?) };
            refuse_time::<M>(vrs)?;
            inst.set_reals(vrs, xs)
        })
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn set_int32<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *const fmi3Int32,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3SetInt32", state::SET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, ks) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice(value, n_vr, "values")?) };
        check_integer_kind::<M>(vrs, false, "Int32")?;
        inst.set_integers(vrs, ks)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn set_int64<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *const fmi3Int64,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3SetInt64", state::SET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, ks) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice(value, n_vr, "values")?) };
        check_integer_kind::<M>(vrs, true, "Int64")?;
        let mut narrowed = Vec::with_capacity(ks.len());
        for (&k, &r) in ks.iter().zip(vrs) {
            // No enumeration of this framework has an item beyond the 32-bit range.
            narrowed.push(i32::try_from(k).map_err(|_| {
                Failure::error(format!("{k} is no item of value reference {r}: its items are 32-bit values"))
            })?);
        }
        inst.set_integers(vrs, &narrowed)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements.
pub unsafe fn set_boolean<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *const fmi3Boolean,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3SetBoolean", state::SET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, bs) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice(value, n_vr, "values")?) };
        let bs: Vec<bool> = bs.iter().map(|&b| b != FMI3_FALSE).collect();
        inst.set_booleans(vrs, &bs)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold the announced number of elements; each string NULL or
/// NUL-terminated.
pub unsafe fn set_string<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    value: *const fmi3String,
    n_values: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3SetString", state::SET_VALUES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, pointers) = unsafe { (slice(vr, n_vr, "valueReferences")?, slice(value, n_vr, "values")?) };
        let mut texts = Vec::with_capacity(n_vr);
        for (&p, &r) in pointers.iter().zip(vrs) {
            if p.is_null() {
                return Err(Failure::error(format!("the string for value reference {r} is NULL")));
            }
            // SAFETY: non-NULL and NUL-terminated.
            texts.push(CString::from(unsafe { CStr::from_ptr(p) }));
        }
        inst.set_strings(vrs, texts)
    })
}

/// The get and set functions of a type no variable of the FMU has: no reference is valid, so any call
/// that names one is refused with the variable's real type.
///
/// # Safety
/// `vr` must be NULL or hold `n_vr` elements.
pub unsafe fn no_variable_of_type<M: Model>(
    c: fmi3Instance,
    function: &'static str,
    allowed: States,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    type_name: &'static str,
) -> fmi3Status {
    call::<M>(c, function, allowed, |_| {
        let vrs = unsafe { slice(vr, n_vr, "valueReferences")? };
        let Some(&first) = vrs.first() else { return Ok(()) };
        let description = M::description();
        let declared = match description.variable(first) {
            Some(v) => format!("'{}', of type {}", v.name, fmi3_type_name(&v.kind)),
            None if first == description.time_value_reference() => "'time', of type Float64".into(),
            None => format!("unknown (the value references are 0 to {})", description.time_value_reference()),
        };
        Err(Failure::error(format!("value reference {first} is {declared}: the FMU has no {type_name} variable")))
    })
}

fn fmi3_type_name(kind: &Kind) -> &'static str {
    match kind {
        Kind::Real { .. } => "Float64",
        Kind::Integer => "Int32",
        Kind::Enumeration(_) => "Enumeration",
        Kind::Boolean => "Boolean",
        Kind::String => "String",
    }
}

/// A function of a feature the FMU does not have: refused in every state with the reason.
pub fn not_provided<M: Model>(c: fmi3Instance, function: &'static str, why: &'static str) -> fmi3Status {
    call::<M>(c, function, States::ALL, |_| Err(Failure::error(why)))
}

/// # Safety
/// `n` must be NULL or point to a `size_t`.
pub unsafe fn get_number_of_variable_dependencies<M: Model>(
    c: fmi3Instance,
    vr: fmi3ValueReference,
    n: *mut size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3GetNumberOfVariableDependencies", States::ALL, |_| {
        let count = dependencies_of::<M>(vr)?.len();
        unsafe { put(n, count, "nDependencies") }
    })
}

/// The direct dependencies of an output or state derivative, as the model structure lists them.
fn dependencies_of<M: Model>(vr: fmi3ValueReference) -> Result<&'static [u32], Failure> {
    let description = M::description();
    let v = description.variable(vr).ok_or_else(|| Failure::error(format!("unknown value reference {vr}")))?;
    if v.causality != Causality::Output && v.derivative_of.is_none() {
        return Err(Failure::error(format!(
            "'{}' is neither an output nor a state derivative: the model structure lists no dependencies for it",
            v.name
        )));
    }
    Ok(&v.dependencies)
}

/// # Safety
/// Each array must be NULL or hold `n` elements.
pub unsafe fn get_variable_dependencies<M: Model>(
    c: fmi3Instance,
    dependent: fmi3ValueReference,
    element_indices_of_dependent: *mut size_t,
    independents: *mut fmi3ValueReference,
    element_indices_of_independents: *mut size_t,
    dependency_kinds: *mut fmi3DependencyKind,
    n: size_t,
) -> fmi3Status {
    call::<M>(c, "fmi3GetVariableDependencies", States::ALL, |_| {
        let dependencies = dependencies_of::<M>(dependent)?;
        if n != dependencies.len() {
            return Err(Failure::error(format!(
                "{n} dependencies asked for, value reference {dependent} has {} (fmi3GetNumberOfVariableDependencies)",
                dependencies.len()
            )));
        }
        let (own, others, other_elements, kinds) = unsafe {
            (
                slice_mut(element_indices_of_dependent, n, "elementIndicesOfDependent")?,
                slice_mut(independents, n, "independents")?,
                slice_mut(element_indices_of_independents, n, "elementIndicesOfIndependents")?,
                slice_mut(dependency_kinds, n, "dependencyKinds")?,
            )
        };
        for (i, &d) in dependencies.iter().enumerate() {
            // Scalars: element index 0; the model structure gives no finer kind than "dependent".
            (own[i], others[i], other_elements[i], kinds[i]) = (0, d, 0, FMI3_DEPENDENT);
        }
        Ok(())
    })
}

/// # Safety
/// `state` must be NULL or point to an `fmi3FMUState`.
pub unsafe fn get_fmu_state<M: Model>(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    fmi3_status(unsafe { ffi::get_fmu_state_in::<M>(FACE, "fmi3GetFMUState", c, state) })
}

pub fn set_fmu_state<M: Model>(c: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    fmi3_status(ffi::set_fmu_state_in::<M>(FACE, "fmi3SetFMUState", c, state))
}

/// # Safety
/// `state` must be NULL or point to an `fmi3FMUState`.
pub unsafe fn free_fmu_state<M: Model>(c: fmi3Instance, state: *mut fmi3FMUState) -> fmi3Status {
    fmi3_status(unsafe { ffi::free_fmu_state_in::<M>(FACE, "fmi3FreeFMUState", c, state) })
}

/// # Safety
/// `size` must be NULL or point to a `size_t`.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi3Instance,
    state: fmi3FMUState,
    size: *mut size_t,
) -> fmi3Status {
    fmi3_status(unsafe { ffi::serialized_fmu_state_size_in::<M>(FACE, "fmi3SerializedFMUStateSize", c, state, size) })
}

/// # Safety
/// `bytes` must be NULL or hold `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi3Instance,
    state: fmi3FMUState,
    bytes: *mut fmi3Byte,
    size: size_t,
) -> fmi3Status {
    fmi3_status(unsafe { ffi::serialize_fmu_state_in::<M>(FACE, "fmi3SerializeFMUState", c, state, bytes, size) })
}

/// # Safety
/// `bytes` must be NULL or hold `size` bytes; `state` NULL or point to an `fmi3FMUState`.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi3Instance,
    bytes: *const fmi3Byte,
    size: size_t,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    fmi3_status(unsafe { ffi::deserialize_fmu_state_in::<M>(FACE, "fmi3DeserializeFMUState", c, bytes, size, state) })
}

fn check_derivative_counts(
    n_seed: size_t,
    n_seeded: size_t,
    n_sensitivity: size_t,
    n_answered: size_t,
) -> Result<(), Failure> {
    if n_seed != n_seeded || n_sensitivity != n_answered {
        return Err(Failure::error(format!(
            "{n_seed} seeds and {n_sensitivity} sensitivities for {n_seeded} and {n_answered} scalar variables"
        )));
    }
    Ok(())
}

/// Which product of the Jacobian J a derivative call asks for: J seed (seeds per known) or J^T seed
/// (seeds per unknown).
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Product {
    Directional,
    Adjoint,
}

/// # Safety
/// Each array must be NULL or hold the announced number of elements.
#[allow(clippy::too_many_arguments)]
pub unsafe fn derivative_product<M: Model>(
    product: Product,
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
    let (function, seeded, answered) = match product {
        Product::Directional => ("fmi3GetDirectionalDerivative", n_knowns, n_unknowns),
        Product::Adjoint => ("fmi3GetAdjointDerivative", n_unknowns, n_knowns),
    };
    call::<M>(c, function, state::DIRECTIONAL_DERIVATIVE, |inst| {
        check_derivative_counts(n_seed, seeded, n_sensitivity, answered)?;
        let unknowns = unsafe { slice(unknowns, n_unknowns, "unknowns")? };
        let knowns = unsafe { slice(knowns, n_knowns, "knowns")? };
        let seeds = unsafe { slice(seed, seeded, "seed")? };
        let out = unsafe { slice_mut(sensitivity, answered, "sensitivity")? };
        match product {
            Product::Directional => inst.directional_derivative(unknowns, knowns, seeds, out),
            Product::Adjoint => inst.adjoint_derivative(unknowns, knowns, seeds, out),
        }
    })
}

/// # Safety
/// Each pointer must be NULL or point to its type.
pub unsafe fn update_discrete_states<M: Model>(
    c: fmi3Instance,
    discrete_states_need_update: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    nominals_changed: *mut fmi3Boolean,
    values_changed: *mut fmi3Boolean,
    next_event_time_defined: *mut fmi3Boolean,
    next_event_time: *mut fmi3Float64,
) -> fmi3Status {
    call::<M>(c, "fmi3UpdateDiscreteStates", state::FMI3_UPDATE_DISCRETE_STATES, |inst| {
        let next = inst.update_discrete_states()?;
        // The models' discrete states settle at once: no iteration, no change to continuous states.
        unsafe {
            put_if_wanted(discrete_states_need_update, FMI3_FALSE);
            put_if_wanted(terminate_simulation, FMI3_FALSE);
            put_if_wanted(nominals_changed, FMI3_FALSE);
            put_if_wanted(values_changed, FMI3_FALSE);
            put_if_wanted(next_event_time_defined, flag(next.is_some()));
            put_if_wanted(next_event_time, next.unwrap_or(0.0));
        }
        Ok(())
    })
}

// Model Exchange.

pub fn enter_continuous_time_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    fmi3_status(ffi::enter_continuous_time_mode_in::<M>(FACE, "fmi3EnterContinuousTimeMode", c))
}

/// # Safety
/// `enter_event_mode` and `terminate_simulation` must be NULL or point to an `fmi3Boolean`.
pub unsafe fn completed_integrator_step<M: Model>(
    c: fmi3Instance,
    _no_set_prior: fmi3Boolean,
    enter_event_mode: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
) -> fmi3Status {
    call_for::<M>(c, "fmi3CompletedIntegratorStep", Interface::ModelExchange, state::COMPLETED_INTEGRATOR_STEP, |_| {
        if enter_event_mode.is_null() || terminate_simulation.is_null() {
            return Err(Failure::error("enterEventMode or terminateSimulation is NULL"));
        }
        // SAFETY: both checked for NULL above, together, so that a refused call writes neither.
        unsafe {
            enter_event_mode.write(FMI3_FALSE);
            terminate_simulation.write(FMI3_FALSE);
        }
        Ok(())
    })
}

pub fn set_time<M: Model>(c: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    fmi3_status(ffi::set_time_in::<M>(FACE, "fmi3SetTime", c, time))
}

/// # Safety
/// `x` must be NULL or hold `nx` elements.
pub unsafe fn set_continuous_states<M: Model>(c: fmi3Instance, x: *const fmi3Float64, nx: size_t) -> fmi3Status {
    fmi3_status(unsafe { ffi::set_continuous_states_in::<M>(FACE, "fmi3SetContinuousStates", c, x, nx) })
}

/// # Safety
/// `derivatives` must be NULL or hold `nx` elements.
pub unsafe fn get_continuous_state_derivatives<M: Model>(
    c: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nx: size_t,
) -> fmi3Status {
    fmi3_status(unsafe { ffi::get_derivatives_in::<M>(FACE, "fmi3GetContinuousStateDerivatives", c, derivatives, nx) })
}

/// # Safety
/// `indicators` must be NULL or hold `ni` elements.
pub unsafe fn get_event_indicators<M: Model>(c: fmi3Instance, indicators: *mut fmi3Float64, ni: size_t) -> fmi3Status {
    fmi3_status(unsafe { ffi::get_event_indicators_in::<M>(FACE, "fmi3GetEventIndicators", c, indicators, ni) })
}

/// # Safety
/// `x` must be NULL or hold `nx` elements.
pub unsafe fn get_continuous_states<M: Model>(c: fmi3Instance, x: *mut fmi3Float64, nx: size_t) -> fmi3Status {
    fmi3_status(unsafe { ffi::get_continuous_states_in::<M>(FACE, "fmi3GetContinuousStates", c, x, nx) })
}

/// # Safety
/// `nominals` must be NULL or hold `nx` elements.
pub unsafe fn get_nominals_of_continuous_states<M: Model>(
    c: fmi3Instance,
    nominals: *mut fmi3Float64,
    nx: size_t,
) -> fmi3Status {
    fmi3_status(unsafe {
        ffi::get_nominals_of_continuous_states_in::<M>(FACE, "fmi3GetNominalsOfContinuousStates", c, nominals, nx)
    })
}

/// # Safety
/// `n` must be NULL or point to a `size_t`.
pub unsafe fn get_number_of_event_indicators<M: Model>(c: fmi3Instance, n: *mut size_t) -> fmi3Status {
    call::<M>(c, "fmi3GetNumberOfEventIndicators", States::ALL, |_| unsafe { put(n, 0, "nEventIndicators") })
}

/// # Safety
/// `n` must be NULL or point to a `size_t`.
pub unsafe fn get_number_of_continuous_states<M: Model>(c: fmi3Instance, n: *mut size_t) -> fmi3Status {
    call::<M>(c, "fmi3GetNumberOfContinuousStates", States::ALL, |_| unsafe {
        put(n, M::description().continuous_states().len(), "nContinuousStates")
    })
}

// Co-simulation.

pub fn enter_step_mode<M: Model>(c: fmi3Instance) -> fmi3Status {
    call_for::<M>(c, "fmi3EnterStepMode", Interface::CoSimulation, state::FMI3_ENTER_STEP_MODE, |inst| {
        inst.enter_step_mode()
    })
}

/// # Safety
/// Each array must be NULL or hold the announced number of elements.
pub unsafe fn get_output_derivatives<M: Model>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: size_t,
    order: *const fmi3Int32,
    value: *mut fmi3Float64,
    n_values: size_t,
) -> fmi3Status {
    call_for::<M>(c, "fmi3GetOutputDerivatives", Interface::CoSimulation, state::OUTPUT_DERIVATIVES, |inst| {
        check_counts(n_vr, n_values)?;
        let (vrs, orders, out) = unsafe {
            (slice(vr, n_vr, "valueReferences")?, slice(order, n_vr, "orders")?, slice_mut(value, n_vr, "values")?)
        };
        inst.output_derivatives(vrs, orders, out)
    })
}

/// # Safety
/// Each out-pointer must be NULL or point to its type.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    c: fmi3Instance,
    current: fmi3Float64,
    step: fmi3Float64,
    _no_set_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    fmi3_status(ffi::step_call::<M>(FACE, c, "fmi3DoStep", |inst| {
        if event_handling_needed.is_null()
            || terminate_simulation.is_null()
            || early_return.is_null()
            || last_successful_time.is_null()
        {
            return Err(Failure::error(
                "eventHandlingNeeded, terminateSimulation, earlyReturn or lastSuccessfulTime is NULL",
            ));
        }
        let (end, outcome) = inst.do_step_until_event(current, step);
        // Written before any warning or discard returns: the master reads them with either status.
        if let Some(end) = end {
            // SAFETY: all four checked for NULL above.
            unsafe {
                event_handling_needed.write(flag(end.event_handling_needed));
                terminate_simulation.write(FMI3_FALSE);
                early_return.write(flag(end.early_return));
                last_successful_time.write(end.time);
            }
        }
        outcome
    }))
}
