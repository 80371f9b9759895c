//! The FMI 2.0 functions (25 common, 9 co-simulation, 10 Model Exchange) as generic Rust functions over
//! a `Model`. `export_fmi2!` gives each its C name in the FMU's cdylib. Every pointer is checked here; every call runs under
//! `catch_unwind`, so no panic crosses into the master.

use crate::instance::{Instance, Snapshot};
use crate::logger::Logger;
use crate::model::{Failure, Model};
use crate::state::{self, Face, Interface, State, States};
use crate::types::*;
use model_description::BaseType;
use std::any::TypeId;
use std::ffi::{CStr, CString};

/// Runs `body` on a checked instance in an allowed state and turns its result into a status, logging
/// every failure with the function's name.
fn call<M: Model>(
    c: fmi2Component,
    function: &'static str,
    allowed: States,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi2Status {
    call_in::<M>(Face::Fmi2, c, function, allowed, body)
}

/// `call` for the functions of either face: an instance made through the other face is refused.
pub(crate) fn call_in<M: Model>(
    face: Face,
    c: fmi2Component,
    function: &'static str,
    allowed: States,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi2Status {
    if !crate::library::is_registered::<M>(c as usize) {
        // No instance, so no logger: the status is all that can be said.
        return fmi2Status::Error;
    }
    // SAFETY: the registry holds only pointers made by `Box::into_raw` of an `Instance<M>` not yet freed.
    let instance = unsafe { &mut *(c as *mut Instance<M>) };
    if instance.face != face {
        let made_by = match instance.face {
            Face::Fmi2 => "fmi2Instantiate",
            Face::Fmi3 => "an fmi3Instantiate function",
        };
        instance.logger.error(&format!("{function}: the instance was made by {made_by}; call that face's functions"));
        return fmi2Status::Error;
    }
    let state = instance.state();
    if !allowed.contains(state) {
        let message = format!("{function}: not allowed in state {}", state.name_in(face));
        instance.logger.error(&message);
        if state != State::Fatal {
            instance.core.state = State::Error;
        }
        return fmi2Status::Error;
    }
    if instance.logger.wants_trace() {
        instance.logger.trace(&format!("{function} in state {}", state.name()));
    }
    run(instance, function, body)
}

/// Runs `body` on an instance whose call has passed its checks, under the panic guard; a failure is
/// logged with the function's name and moves the state machine, out of the way of the calls that pass.
#[inline(always)]
pub(crate) fn run<M: Model>(
    instance: &mut Instance<M>,
    function: &'static str,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi2Status {
    match crate::library::guarded(|| body(&mut *instance)) {
        Ok(Ok(())) => fmi2Status::OK,
        Ok(Err(failure)) => failed(instance, function, failure),
        Err(panic) => failed(instance, function, Failure::error(panic)),
    }
}

#[cold]
#[inline(never)]
fn failed<M: Model>(instance: &mut Instance<M>, function: &'static str, failure: Failure) -> fmi2Status {
    let message = format!("{function}: {}", failure.message);
    match failure.status {
        fmi2Status::Warning => instance.logger.log(fmi2Status::Warning, crate::logger::CATEGORY_WARNING, &message),
        fmi2Status::Discard => instance.logger.log(fmi2Status::Discard, crate::logger::CATEGORY_WARNING, &message),
        fmi2Status::Fatal => {
            instance.logger.log(fmi2Status::Fatal, crate::logger::CATEGORY_ERROR, &message);
            instance.core.state = State::Fatal;
        }
        _ => {
            instance.logger.error(&message);
            instance.core.state = State::Error;
        }
    }
    failure.status
}

/// `call` for a function of one interface: refused, with the reason, on an instance of the other.
fn call_for<M: Model>(
    c: fmi2Component,
    function: &'static str,
    interface: Interface,
    allowed: States,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi2Status {
    call_for_in::<M>(Face::Fmi2, c, function, interface, allowed, body)
}

pub(crate) fn call_for_in<M: Model>(
    face: Face,
    c: fmi2Component,
    function: &'static str,
    interface: Interface,
    allowed: States,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi2Status {
    call_in::<M>(face, c, function, States::ALL, |inst| {
        if inst.interface() != interface {
            return Err(Failure::error(format!(
                "a {} function, but the instance was instantiated for {}",
                interface.name(),
                inst.interface().name()
            )));
        }
        if !allowed.contains(inst.state()) {
            return Err(Failure::error(format!("not allowed in state {}", inst.state().name_in(face))));
        }
        body(inst)
    })
}

/// The refusal of a NULL array of `n` announced values, out of the way of the calls that pass.
#[cold]
fn null_array(what: &str, n: size_t) -> Failure {
    Failure::error(format!("{what} is NULL but {n} values were announced"))
}

/// The slice behind a C array, refusing NULL with a non-zero count.
pub(crate) unsafe fn slice<'a, T>(ptr: *const T, n: size_t, what: &str) -> Result<&'a [T], Failure> {
    // SAFETY: passed on from the caller.
    unsafe { array(ptr, n) }.ok_or_else(|| null_array(what, n))
}

pub(crate) unsafe fn slice_mut<'a, T>(ptr: *mut T, n: size_t, what: &str) -> Result<&'a mut [T], Failure> {
    // SAFETY: passed on from the caller.
    unsafe { array_mut(ptr, n) }.ok_or_else(|| null_array(what, n))
}

/// The slice behind a C array; None for NULL with a non-zero count.
#[inline(always)]
unsafe fn array<'a, T>(ptr: *const T, n: size_t) -> Option<&'a [T]> {
    match n {
        0 => Some(&[]),
        _ if ptr.is_null() => None,
        // SAFETY: non-NULL, and the master promises `n` elements.
        _ => Some(unsafe { std::slice::from_raw_parts(ptr, n) }),
    }
}

#[inline(always)]
unsafe fn array_mut<'a, T>(ptr: *mut T, n: size_t) -> Option<&'a mut [T]> {
    match n {
        0 => Some(&mut []),
        _ if ptr.is_null() => None,
        // SAFETY: non-NULL, and the master promises `n` writable elements.
        _ => Some(unsafe { std::slice::from_raw_parts_mut(ptr, n) }),
    }
}

/// The instance behind `c` where a call may take its short way, which runs no model code and so needs no
/// panic guard: a live instance of this model, made by this face, in a state that allows the call, not
/// tracing calls. Anything else goes through `call_in`, which says what is wrong.
#[inline(always)]
fn ready<'a, M: Model>(face: Face, c: fmi2Component, allowed: States) -> Option<&'a mut Instance<M>> {
    if !crate::library::is_registered::<M>(c as usize) {
        return None;
    }
    // SAFETY: the registry holds only pointers made by `Box::into_raw` of an `Instance<M>` not yet freed.
    let instance = unsafe { &mut *(c as *mut Instance<M>) };
    (instance.face == face && allowed.contains(instance.state()) && !instance.logger.wants_trace()).then_some(instance)
}

/// The whole way of a call that has a short way: out of line, so that the short way keeps a light frame.
#[cold]
#[inline(never)]
pub(crate) fn whole_way<T>(call: impl FnOnce() -> T) -> T {
    call()
}

/// A co-simulation step (fmi2DoStep, fmi3DoStep): where `ready` lets it, `body` runs with no other
/// check before it; anything else goes the whole way, which says what is wrong.
#[inline(always)]
pub(crate) fn step_call<M: Model>(
    face: Face,
    c: fmi2Component,
    function: &'static str,
    body: impl FnOnce(&mut Instance<M>) -> Result<(), Failure>,
) -> fmi2Status {
    if let Some(instance) = ready::<M>(face, c, state::DO_STEP)
        && instance.interface() == Interface::CoSimulation
    {
        return run(instance, function, body);
    }
    whole_way(move || call_for_in::<M>(face, c, function, Interface::CoSimulation, state::DO_STEP, body))
}

/// The short way of a get of Reals (fmi2GetReal, fmi3GetFloat64) of Real variables of the table: the
/// values already computed are copied with no model code run, and stale ones computed first under the
/// panic guard. None where the call must go the whole way.
///
/// # Safety
/// `vr` and `value` must be NULL or hold `n` elements.
#[inline(always)]
pub(crate) unsafe fn get_table_reals<M: Model>(
    face: Face,
    c: fmi2Component,
    function: &'static str,
    vr: *const fmi2ValueReference,
    n: size_t,
    value: *mut fmi2Real,
) -> Option<fmi2Status> {
    // SAFETY: passed on from the caller.
    let arrays = unsafe { (array(vr, n), array_mut(value, n)) };
    let (Some(instance), (Some(vrs), Some(out))) = (ready::<M>(face, c, state::GET_VALUES), arrays) else {
        return None;
    };
    if instance.copy_computed_reals(vrs, out) {
        return Some(fmi2Status::OK);
    }
    if !instance.all_reals(vrs) {
        return None;
    }
    Some(run(instance, function, |inst| inst.get_table_reals(vrs, out)))
}

/// The short way of a set of Reals (fmi2SetReal, fmi3SetFloat64): inputs, each within its range.
/// False, with nothing set, where the call must go the whole way.
///
/// # Safety
/// `vr` and `value` must be NULL or hold `n` elements.
#[inline(always)]
pub(crate) unsafe fn set_real_inputs<M: Model>(
    face: Face,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: size_t,
    value: *const fmi2Real,
) -> bool {
    // SAFETY: passed on from the caller.
    let arrays = unsafe { (array(vr, n), array(value, n)) };
    match (ready::<M>(face, c, state::SET_VALUES), arrays) {
        (Some(instance), (Some(vrs), Some(xs))) => instance.set_real_inputs(vrs, xs),
        _ => false,
    }
}

pub(crate) unsafe fn text(ptr: fmi2String) -> Option<String> {
    // SAFETY: a non-NULL fmi2String is a NUL-terminated C string.
    (!ptr.is_null()).then(|| unsafe { CStr::from_ptr(ptr) }.to_string_lossy().into_owned())
}

pub fn get_types_platform() -> fmi2String {
    c"default".as_ptr()
}

pub fn get_version() -> fmi2String {
    c"2.0".as_ptr()
}

/// Turns `fmuResourceLocation` (`file:///path`, `file:/path`, `file://localhost/path`, percent-encoded;
/// on Windows also `file:///C:/path` and `file://server/share/path`) into a path of this platform.
pub fn resource_path(uri: &str) -> Result<String, String> {
    file_uri_path(uri, cfg!(windows))
}

/// The path a file URI names, as Windows (`C:/dir`, `//server/share/dir`) or as a POSIX system (`/dir`)
/// writes it.
pub fn file_uri_path(uri: &str, windows: bool) -> Result<String, String> {
    let not_file = || format!("resource location '{uri}' is not a file:/ or file:/// URI");
    let rest =
        uri.get(..5).filter(|scheme| scheme.eq_ignore_ascii_case("file:")).map(|_| &uri[5..]).ok_or_else(not_file)?;
    // file://host/path (an empty host or localhost is this machine), or file:/path without authority.
    let (host, encoded_path) = match rest.strip_prefix("//") {
        Some(authority_and_path) => {
            let slash = authority_and_path.find('/').ok_or_else(not_file)?;
            let host = &authority_and_path[..slash];
            (Some(host).filter(|h| !h.is_empty() && !h.eq_ignore_ascii_case("localhost")), &authority_and_path[slash..])
        }
        None if rest.starts_with('/') => (None, rest),
        None => return Err(not_file()),
    };
    let encoded = encoded_path.as_bytes();
    let escapes_are_hex = encoded
        .iter()
        .enumerate()
        .filter(|(_, b)| **b == b'%')
        .all(|(i, _)| encoded.get(i + 1..i + 3).is_some_and(|hex| hex.iter().all(u8::is_ascii_hexdigit)));
    if !escapes_are_hex {
        return Err(format!("resource location '{uri}' has a bad percent escape"));
    }
    let path = percent_encoding::percent_decode_str(encoded_path)
        .decode_utf8()
        .map_err(|_| format!("resource location '{uri}' does not decode to UTF-8"))?;
    match (host, windows) {
        (None, false) => Ok(path.into_owned()),
        (Some(host), false) => {
            Err(format!("resource location '{uri}' names the host {host}: only local files can be read here"))
        }
        (None, true) => {
            // "/C:/dir" is the drive path "C:/dir"; a path without a drive stays rooted on the current one.
            let drive = path.len() >= 3 && path.as_bytes()[1].is_ascii_alphabetic() && path.as_bytes()[2] == b':';
            Ok(if drive { path[1..].to_string() } else { path.into_owned() })
        }
        (Some(host), true) => Ok(format!("//{host}{path}")),
    }
}

/// # Safety
/// The pointers must be NULL or what FMI 2.0 says they point to.
pub unsafe fn instantiate<M: Model>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let outcome = crate::library::guarded(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL; the master passes an fmi2CallbackFunctions.
        let callbacks = unsafe { *functions };
        if callbacks.logger.is_none() {
            return std::ptr::null_mut();
        }
        let description = M::description();
        // SAFETY: NULL or NUL-terminated strings.
        let name = unsafe { text(instance_name) };
        let logger = Logger::new(
            callbacks.logger,
            callbacks.componentEnvironment,
            name.as_deref().unwrap_or(""),
            logging_on != FMI2_FALSE,
            &description.info.log_categories,
        );
        let refuse = |why: String| {
            logger.error(&format!("fmi2Instantiate: {why}"));
            std::ptr::null_mut()
        };
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            return refuse("the instance name is NULL or empty".into());
        };
        let model_exchange = description.info.capabilities.model_exchange;
        let interface = match fmu_type {
            FMI2_CO_SIMULATION => Interface::CoSimulation,
            FMI2_MODEL_EXCHANGE if model_exchange => Interface::ModelExchange,
            _ if model_exchange => {
                return refuse(format!(
                    "'{name}': fmuType {fmu_type} requested; {} offers fmi2ModelExchange = {FMI2_MODEL_EXCHANGE} and fmi2CoSimulation = {FMI2_CO_SIMULATION}",
                    description.info.model_identifier
                ));
            }
            _ => {
                return refuse(format!(
                    "'{name}': fmuType {fmu_type} requested, but {} supports co-simulation (fmi2CoSimulation = {FMI2_CO_SIMULATION}) only",
                    description.info.model_identifier
                ));
            }
        };
        // SAFETY: NULL or a NUL-terminated string.
        let Some(given) = (unsafe { text(guid) }) else { return refuse("the GUID is NULL".into()) };
        if given != description.guid() {
            return refuse(format!(
                "GUID '{given}' does not match this binary's '{}': the modelDescription.xml belongs to another build",
                description.guid()
            ));
        }
        // SAFETY: NULL or a NUL-terminated string.
        let resources = match unsafe { text(resource_location) } {
            None => None,
            Some(uri) if uri.is_empty() => None,
            Some(uri) => match resource_path(&uri) {
                Ok(path) => Some(path),
                Err(why) => return refuse(why),
            },
        };
        let instance = Box::new(Instance::<M>::new(logger, resources, interface));
        instance.logger.event(&format!("fmi2Instantiate: '{name}' instantiated"));
        let pointer = Box::into_raw(instance) as fmi2Component;
        crate::library::register(pointer as usize);
        pointer
    });
    outcome.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` must be NULL or a component; anything else that was never instantiated is ignored.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    if crate::library::unregister(c as usize, TypeId::of::<M>()) {
        let _ = crate::library::guarded(|| {
            // SAFETY: the registry held this pointer from `Box::into_raw`; it is now removed.
            let instance = unsafe { Box::from_raw(c as *mut Instance<M>) };
            for &pointer in &instance.fmu_states {
                // SAFETY: every registered FMU state came from `Box::into_raw` of a `Snapshot<M>`.
                drop(unsafe { Box::from_raw(pointer as *mut Snapshot<M>) });
            }
        });
    }
}

/// # Safety
/// As `fmi2SetDebugLogging`.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n: size_t,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe { set_debug_logging_in::<M>(Face::Fmi2, "fmi2SetDebugLogging", c, logging_on != FMI2_FALSE, n, categories) }
}

/// # Safety
/// As `set_debug_logging`, for either face.
pub(crate) unsafe fn set_debug_logging_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    logging_on: bool,
    n: size_t,
    categories: *const fmi2String,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::SET_DEBUG_LOGGING, |inst| {
        // SAFETY: checked for NULL; the master promises n entries.
        let pointers = unsafe { slice(categories, n, "categories") }?;
        let mut names = Vec::with_capacity(n);
        for &p in pointers {
            // SAFETY: NULL or a NUL-terminated string.
            names.push(unsafe { text(p) }.ok_or_else(|| Failure::error("a category name is NULL"))?);
        }
        inst.logger.set_debug_logging(logging_on, &names).map_err(Failure::error)
    })
}

pub fn setup_experiment<M: Model>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    call::<M>(c, "fmi2SetupExperiment", state::SETUP_EXPERIMENT, |inst| {
        inst.setup_experiment(
            (tolerance_defined != FMI2_FALSE).then_some(tolerance),
            start_time,
            (stop_time_defined != FMI2_FALSE).then_some(stop_time),
        )
    })
}

pub fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    call::<M>(c, "fmi2EnterInitializationMode", state::ENTER_INITIALIZATION, |inst| inst.enter_initialization())
}

pub fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    call::<M>(c, "fmi2ExitInitializationMode", state::EXIT_INITIALIZATION, |inst| inst.exit_initialization())
}

pub fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    call::<M>(c, "fmi2Terminate", state::TERMINATE, |inst| inst.terminate())
}

pub fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    call::<M>(c, "fmi2Reset", state::RESET, |inst| inst.reset())
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements.
pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *mut fmi2Real,
) -> fmi2Status {
    // SAFETY: passed on from the caller.
    if let Some(status) = unsafe { get_table_reals::<M>(Face::Fmi2, c, "fmi2GetReal", vr, nvr, value) } {
        return status;
    }
    whole_way(move || {
        call::<M>(c, "fmi2GetReal", state::GET_VALUES, |inst| {
            let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
            inst.get(BaseType::Real, vrs, out, |v, i| v.reals[i])
        })
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements.
pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *mut fmi2Integer,
) -> fmi2Status {
    call::<M>(c, "fmi2GetInteger", state::GET_VALUES, |inst| {
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        inst.get(BaseType::Integer, vrs, out, |v, i| v.integers[i])
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements.
pub unsafe fn get_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    call::<M>(c, "fmi2GetBoolean", state::GET_VALUES, |inst| {
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        inst.get(BaseType::Boolean, vrs, out, |v, i| v.booleans[i] as fmi2Boolean)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements. The strings stay valid until the next call.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *mut fmi2String,
) -> fmi2Status {
    call::<M>(c, "fmi2GetString", state::GET_VALUES, |inst| {
        let (vrs, out) = unsafe { (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?) };
        inst.string_pointers(vrs, out)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements.
pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *const fmi2Real,
) -> fmi2Status {
    // SAFETY: passed on from the caller.
    if unsafe { set_real_inputs::<M>(Face::Fmi2, c, vr, nvr, value) } {
        return fmi2Status::OK;
    }
    whole_way(move || {
        call::<M>(c, "fmi2SetReal", state::SET_VALUES, |inst| {
            let (vrs, xs) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
            inst.set_reals(vrs, xs)
        })
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements.
pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *const fmi2Integer,
) -> fmi2Status {
    call::<M>(c, "fmi2SetInteger", state::SET_VALUES, |inst| {
        let (vrs, ks) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        inst.set_integers(vrs, ks)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements.
pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *const fmi2Boolean,
) -> fmi2Status {
    call::<M>(c, "fmi2SetBoolean", state::SET_VALUES, |inst| {
        let (vrs, bs) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        let bs: Vec<bool> = bs.iter().map(|&b| b != FMI2_FALSE).collect();
        inst.set_booleans(vrs, &bs)
    })
}

/// # Safety
/// `vr` and `value` must be NULL or hold `nvr` elements; each string NULL or NUL-terminated.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: size_t,
    value: *const fmi2String,
) -> fmi2Status {
    call::<M>(c, "fmi2SetString", state::SET_VALUES, |inst| {
        let (vrs, pointers) = unsafe { (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?) };
        let mut texts = Vec::with_capacity(nvr);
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

fn known_state<M: Model>(inst: &Instance<M>, state: fmi2FMUstate) -> Result<&'static mut Snapshot<M>, Failure> {
    if state.is_null() || !inst.fmu_states.contains(&(state as usize)) {
        return Err(Failure::error(format!("{state:p} is not an FMU state of this instance")));
    }
    // SAFETY: registered pointers come from `Box::into_raw` of a `Snapshot<M>` and are not yet freed.
    Ok(unsafe { &mut *(state as *mut Snapshot<M>) })
}

fn hand_out<M: Model>(inst: &mut Instance<M>, snapshot: Snapshot<M>) -> fmi2FMUstate {
    let pointer = Box::into_raw(Box::new(snapshot)) as fmi2FMUstate;
    inst.fmu_states.insert(pointer as usize);
    pointer
}

/// # Safety
/// `state` must be NULL or point to an `fmi2FMUstate`.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe { get_fmu_state_in::<M>(Face::Fmi2, "fmi2GetFMUstate", c, state) }
}

/// # Safety
/// As `get_fmu_state`, for either face.
pub(crate) unsafe fn get_fmu_state_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::FMU_STATE, |inst| {
        if state.is_null() {
            return Err(Failure::error("FMUstate is NULL"));
        }
        let snapshot = inst.snapshot();
        // SAFETY: non-NULL pointer to an fmi2FMUstate.
        let existing = unsafe { *state };
        if existing.is_null() {
            unsafe { *state = hand_out(inst, snapshot) };
        } else {
            *known_state(inst, existing)? = snapshot;
        }
        Ok(())
    })
}

pub fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    set_fmu_state_in::<M>(Face::Fmi2, "fmi2SetFMUstate", c, state)
}

pub(crate) fn set_fmu_state_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    state: fmi2FMUstate,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::FMU_STATE, |inst| {
        let snapshot = known_state(inst, state)?.clone();
        inst.restore(&snapshot)
    })
}

/// # Safety
/// `state` must be NULL or point to an `fmi2FMUstate`.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe { free_fmu_state_in::<M>(Face::Fmi2, "fmi2FreeFMUstate", c, state) }
}

/// # Safety
/// As `free_fmu_state`, for either face.
pub(crate) unsafe fn free_fmu_state_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::FMU_STATE, |inst| {
        if state.is_null() {
            return Err(Failure::error("FMUstate is NULL"));
        }
        // SAFETY: non-NULL pointer to an fmi2FMUstate.
        let pointer = unsafe { *state };
        if pointer.is_null() {
            return Ok(());
        }
        known_state(inst, pointer)?;
        inst.fmu_states.remove(&(pointer as usize));
        // SAFETY: it was registered, so it came from `Box::into_raw`; it is now unregistered.
        drop(unsafe { Box::from_raw(pointer as *mut Snapshot<M>) });
        unsafe { *state = std::ptr::null_mut() };
        Ok(())
    })
}

/// # Safety
/// `size` must be NULL or point to a `size_t`.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut size_t,
) -> fmi2Status {
    unsafe { serialized_fmu_state_size_in::<M>(Face::Fmi2, "fmi2SerializedFMUstateSize", c, state, size) }
}

/// # Safety
/// As `serialized_fmu_state_size`, for either face.
pub(crate) unsafe fn serialized_fmu_state_size_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut size_t,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::FMU_STATE, |inst| {
        if size.is_null() {
            return Err(Failure::error("size is NULL"));
        }
        let bytes = Instance::serialize(known_state(inst, state)?);
        unsafe { *size = bytes.len() };
        Ok(())
    })
}

/// # Safety
/// `bytes` must be NULL or hold `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: size_t,
) -> fmi2Status {
    unsafe { serialize_fmu_state_in::<M>(Face::Fmi2, "fmi2SerializeFMUstate", c, state, bytes as *mut u8, size) }
}

/// # Safety
/// As `serialize_fmu_state`, for either face.
pub(crate) unsafe fn serialize_fmu_state_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut u8,
    size: size_t,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::FMU_STATE, |inst| {
        let serialized = Instance::serialize(known_state(inst, state)?);
        if size < serialized.len() {
            return Err(Failure::error(format!(
                "the buffer holds {size} bytes; the state needs {} (ask {})",
                serialized.len(),
                match face {
                    Face::Fmi2 => "fmi2SerializedFMUstateSize",
                    Face::Fmi3 => "fmi3SerializedFMUStateSize",
                }
            )));
        }
        let out = unsafe { slice_mut(bytes, size, "serializedState")? };
        out[..serialized.len()].copy_from_slice(&serialized);
        Ok(())
    })
}

/// # Safety
/// `bytes` must be NULL or hold `size` bytes; `state` NULL or point to an `fmi2FMUstate`.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: size_t,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe { deserialize_fmu_state_in::<M>(Face::Fmi2, "fmi2DeSerializeFMUstate", c, bytes as *const u8, size, state) }
}

/// # Safety
/// As `deserialize_fmu_state`, for either face.
pub(crate) unsafe fn deserialize_fmu_state_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    bytes: *const u8,
    size: size_t,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    call_in::<M>(face, c, function, state::FMU_STATE, |inst| {
        if state.is_null() {
            return Err(Failure::error("FMUstate is NULL"));
        }
        let input = unsafe { slice(bytes, size, "serializedState")? };
        let snapshot =
            Instance::<M>::deserialize(input).map_err(|why| Failure::error(format!("cannot read the state: {why}")))?;
        inst.check_restorable(&snapshot)
            .map_err(|f| Failure::error(format!("cannot read the state: {}", f.message)))?;
        let existing = unsafe { *state };
        if existing.is_null() {
            unsafe { *state = hand_out(inst, snapshot) };
        } else {
            *known_state(inst, existing)? = snapshot;
        }
        Ok(())
    })
}

fn unsupported<M: Model>(c: fmi2Component, function: &'static str, allowed: States, why: &'static str) -> fmi2Status {
    call::<M>(c, function, allowed, |_| Err(Failure::error(why)))
}

/// # Safety
/// Each array must be NULL or hold the announced number of elements.
pub unsafe fn get_directional_derivative<M: Model>(
    c: fmi2Component,
    unknown: *const fmi2ValueReference,
    n_unknown: size_t,
    known: *const fmi2ValueReference,
    n_known: size_t,
    dv_known: *const fmi2Real,
    dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    call::<M>(c, "fmi2GetDirectionalDerivative", state::DIRECTIONAL_DERIVATIVE, |inst| {
        let unknowns = unsafe { slice(unknown, n_unknown, "vUnknown_ref")? };
        let knowns = unsafe { slice(known, n_known, "vKnown_ref")? };
        let seeds = unsafe { slice(dv_known, n_known, "dvKnown")? };
        let out = unsafe { slice_mut(dv_unknown, n_unknown, "dvUnknown")? };
        inst.directional_derivative(unknowns, knowns, seeds, out)
    })
}

/// # Safety
/// Each array must be NULL or hold `n` elements.
pub unsafe fn set_real_input_derivatives<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: size_t,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    call_for::<M>(c, "fmi2SetRealInputDerivatives", Interface::CoSimulation, state::INPUT_DERIVATIVES, |inst| {
        let (vrs, orders, slopes) =
            unsafe { (slice(vr, n, "vr")?, slice(order, n, "order")?, slice(value, n, "value")?) };
        inst.set_input_derivatives(vrs, orders, slopes)
    })
}

/// # Safety
/// Each array must be NULL or hold `n` elements.
pub unsafe fn get_real_output_derivatives<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: size_t,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    call_for::<M>(c, "fmi2GetRealOutputDerivatives", Interface::CoSimulation, state::OUTPUT_DERIVATIVES, |inst| {
        let (vrs, orders, out) =
            unsafe { (slice(vr, n, "vr")?, slice(order, n, "order")?, slice_mut(value, n, "value")?) };
        inst.output_derivatives(vrs, orders, out)
    })
}

pub fn cancel_step<M: Model>(c: fmi2Component) -> fmi2Status {
    unsupported::<M>(
        c,
        "fmi2CancelStep",
        state::CANCEL_STEP,
        "steps run synchronously (canRunAsynchronuously=\"false\")",
    )
}

pub fn do_step<M: Model>(
    c: fmi2Component,
    current: fmi2Real,
    step: fmi2Real,
    _no_set_prior: fmi2Boolean,
) -> fmi2Status {
    step_call::<M>(Face::Fmi2, c, "fmi2DoStep", |inst| inst.do_step(current, step))
}

/// # Safety
/// `value` must be NULL or point to an `fmi2Status`.
pub unsafe fn get_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status {
    call_for::<M>(c, "fmi2GetStatus", Interface::CoSimulation, state::GET_STATUS, |inst| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        match kind {
            FMI2_DO_STEP_STATUS => unsafe { *value = inst.core.last_step_status },
            _ => {
                return Err(Failure::discard(format!(
                    "status kind {kind} has no fmi2Status answer (fmi2DoStepStatus = 0 has)"
                )));
            }
        }
        Ok(())
    })
}

/// # Safety
/// `value` must be NULL or point to an `fmi2Real`.
pub unsafe fn get_real_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    call_for::<M>(c, "fmi2GetRealStatus", Interface::CoSimulation, state::GET_STATUS, |inst| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        match kind {
            FMI2_LAST_SUCCESSFUL_TIME => unsafe { *value = inst.core.last_successful_time },
            _ => {
                return Err(Failure::discard(format!(
                    "status kind {kind} has no real answer (fmi2LastSuccessfulTime = 2 has)"
                )));
            }
        }
        Ok(())
    })
}

pub fn get_integer_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind) -> fmi2Status {
    call_for::<M>(c, "fmi2GetIntegerStatus", Interface::CoSimulation, state::GET_STATUS, |_| {
        Err(Failure::discard(format!("status kind {kind}: FMI 2.0 defines no integer status")))
    })
}

/// # Safety
/// `value` must be NULL or point to an `fmi2Boolean`.
pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    call_for::<M>(c, "fmi2GetBooleanStatus", Interface::CoSimulation, state::GET_STATUS, |inst| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        match kind {
            FMI2_TERMINATED => {
                let terminated = inst.state() == State::Terminated
                    || inst
                        .core
                        .stop_time
                        .is_some_and(|stop| inst.time() >= stop - crate::instance::time_tolerance(stop, 0.0));
                unsafe { *value = terminated as fmi2Boolean }
            }
            _ => {
                return Err(Failure::discard(format!(
                    "status kind {kind} has no boolean answer (fmi2Terminated = 3 has)"
                )));
            }
        }
        Ok(())
    })
}

pub fn get_string_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind) -> fmi2Status {
    call_for::<M>(c, "fmi2GetStringStatus", Interface::CoSimulation, state::GET_STATUS, |_| {
        Err(Failure::discard(format!("status kind {kind}: no pending asynchronous step to describe")))
    })
}

// Model Exchange.

pub fn enter_event_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    call_for::<M>(c, "fmi2EnterEventMode", Interface::ModelExchange, state::ENTER_EVENT_MODE, |inst| {
        inst.enter_event_mode()
    })
}

/// # Safety
/// `info` must be NULL or point to an `fmi2EventInfo`.
pub unsafe fn new_discrete_states<M: Model>(c: fmi2Component, info: *mut fmi2EventInfo) -> fmi2Status {
    call_for::<M>(c, "fmi2NewDiscreteStates", Interface::ModelExchange, state::NEW_DISCRETE_STATES, |inst| {
        if info.is_null() {
            return Err(Failure::error("fmi2EventInfo is NULL"));
        }
        let event = inst.new_discrete_states()?;
        let flag = |b: bool| if b { FMI2_TRUE } else { FMI2_FALSE };
        // SAFETY: non-NULL pointer to an fmi2EventInfo.
        unsafe {
            *info = fmi2EventInfo {
                newDiscreteStatesNeeded: flag(event.new_discrete_states_needed),
                terminateSimulation: flag(event.terminate_simulation),
                nominalsOfContinuousStatesChanged: flag(event.nominals_of_continuous_states_changed),
                valuesOfContinuousStatesChanged: flag(event.values_of_continuous_states_changed),
                nextEventTimeDefined: flag(event.next_event_time.is_some()),
                nextEventTime: event.next_event_time.unwrap_or(0.0),
            }
        };
        Ok(())
    })
}

pub fn enter_continuous_time_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    enter_continuous_time_mode_in::<M>(Face::Fmi2, "fmi2EnterContinuousTimeMode", c)
}

pub(crate) fn enter_continuous_time_mode_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::ENTER_CONTINUOUS_TIME_MODE, |inst| {
        inst.enter_continuous_time_mode()
    })
}

/// # Safety
/// `enter_event_mode` and `terminate_simulation` must be NULL or point to an `fmi2Boolean`.
pub unsafe fn completed_integrator_step<M: Model>(
    c: fmi2Component,
    _no_set_prior: fmi2Boolean,
    enter_event_mode: *mut fmi2Boolean,
    terminate_simulation: *mut fmi2Boolean,
) -> fmi2Status {
    call_for::<M>(c, "fmi2CompletedIntegratorStep", Interface::ModelExchange, state::COMPLETED_INTEGRATOR_STEP, |_| {
        if enter_event_mode.is_null() || terminate_simulation.is_null() {
            return Err(Failure::error("enterEventMode or terminateSimulation is NULL"));
        }
        // SAFETY: non-NULL pointers to fmi2Booleans.
        unsafe {
            *enter_event_mode = FMI2_FALSE;
            *terminate_simulation = FMI2_FALSE;
        }
        Ok(())
    })
}

pub fn set_time<M: Model>(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    set_time_in::<M>(Face::Fmi2, "fmi2SetTime", c, time)
}

pub(crate) fn set_time_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    time: fmi2Real,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::SET_TIME, |inst| inst.set_time(time))
}

/// # Safety
/// `x` must be NULL or hold `nx` elements.
pub unsafe fn set_continuous_states<M: Model>(c: fmi2Component, x: *const fmi2Real, nx: size_t) -> fmi2Status {
    unsafe { set_continuous_states_in::<M>(Face::Fmi2, "fmi2SetContinuousStates", c, x, nx) }
}

/// # Safety
/// As `set_continuous_states`, for either face.
pub(crate) unsafe fn set_continuous_states_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    x: *const fmi2Real,
    nx: size_t,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::SET_CONTINUOUS_STATES, |inst| {
        let values = unsafe { slice(x, nx, "x")? };
        inst.set_continuous_states(values)
    })
}

/// # Safety
/// `derivatives` must be NULL or hold `nx` elements.
pub unsafe fn get_derivatives<M: Model>(c: fmi2Component, derivatives: *mut fmi2Real, nx: size_t) -> fmi2Status {
    unsafe { get_derivatives_in::<M>(Face::Fmi2, "fmi2GetDerivatives", c, derivatives, nx) }
}

/// # Safety
/// As `get_derivatives`, for either face.
pub(crate) unsafe fn get_derivatives_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: size_t,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::GET_DERIVATIVES, |inst| {
        let out = unsafe { slice_mut(derivatives, nx, "derivatives")? };
        inst.derivatives(out)
    })
}

/// # Safety
/// `indicators` must be NULL or hold `ni` elements.
pub unsafe fn get_event_indicators<M: Model>(c: fmi2Component, indicators: *mut fmi2Real, ni: size_t) -> fmi2Status {
    unsafe { get_event_indicators_in::<M>(Face::Fmi2, "fmi2GetEventIndicators", c, indicators, ni) }
}

/// # Safety
/// As `get_event_indicators`, for either face.
pub(crate) unsafe fn get_event_indicators_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    indicators: *mut fmi2Real,
    ni: size_t,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::GET_EVENT_INDICATORS, |inst| {
        unsafe { slice_mut(indicators, ni, "eventIndicators")? };
        inst.event_indicators(ni)
    })
}

/// # Safety
/// `x` must be NULL or hold `nx` elements.
pub unsafe fn get_continuous_states<M: Model>(c: fmi2Component, x: *mut fmi2Real, nx: size_t) -> fmi2Status {
    unsafe { get_continuous_states_in::<M>(Face::Fmi2, "fmi2GetContinuousStates", c, x, nx) }
}

/// # Safety
/// As `get_continuous_states`, for either face.
pub(crate) unsafe fn get_continuous_states_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: size_t,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::GET_CONTINUOUS_STATES, |inst| {
        let out = unsafe { slice_mut(x, nx, "x")? };
        inst.continuous_states(out)
    })
}

/// # Safety
/// `x_nominal` must be NULL or hold `nx` elements.
pub unsafe fn get_nominals_of_continuous_states<M: Model>(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: size_t,
) -> fmi2Status {
    unsafe {
        get_nominals_of_continuous_states_in::<M>(Face::Fmi2, "fmi2GetNominalsOfContinuousStates", c, x_nominal, nx)
    }
}

/// # Safety
/// As `get_nominals_of_continuous_states`, for either face.
pub(crate) unsafe fn get_nominals_of_continuous_states_in<M: Model>(
    face: Face,
    function: &'static str,
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: size_t,
) -> fmi2Status {
    call_for_in::<M>(face, c, function, Interface::ModelExchange, state::GET_NOMINALS, |inst| {
        let out = unsafe { slice_mut(x_nominal, nx, "x_nominal")? };
        inst.nominals(out)
    })
}

#[cfg(test)]
mod tests {
    use super::file_uri_path;

    #[test]
    fn posix_file_uris() {
        for (uri, path) in [
            ("file:///tmp/some%20dir/resources", "/tmp/some dir/resources"),
            ("file:/tmp/resources", "/tmp/resources"),
            ("file://localhost/tmp/x", "/tmp/x"),
            ("file:///tmp/%C3%A9t%C3%A9/", "/tmp/\u{e9}t\u{e9}/"),
        ] {
            assert_eq!(file_uri_path(uri, false).as_deref(), Ok(path), "{uri}");
        }
        assert!(file_uri_path("file://server/share/x", false).unwrap_err().contains("names the host server"));
    }

    /// The case: `file:///C:/tmp/` was turned into `/C:/tmp/`, which Windows cannot open.
    #[test]
    fn windows_file_uris() {
        for (uri, path) in [
            ("file:///C:/tmp/", "C:/tmp/"),
            ("file:///c:/Program%20Files/FMU/resources", "c:/Program Files/FMU/resources"),
            ("file://localhost/D:/x", "D:/x"),
            ("file:/C:/tmp", "C:/tmp"),
            ("file://server/share/fmus/resources", "//server/share/fmus/resources"),
            ("file:///tmp/resources", "/tmp/resources"),
        ] {
            assert_eq!(file_uri_path(uri, true).as_deref(), Ok(path), "{uri}");
        }
    }

    /// The URIs a host of this project gives (fmi2_host::file_uri) name the folder they were made from.
    #[test]
    fn a_hosts_uri_names_its_folder() {
        let folder = std::env::temp_dir().join("fmu resources").join("\u{e9}t\u{e9} 100%");
        let uri = fmi2_host::file_uri(&folder).unwrap();
        assert!(uri.starts_with("file:///") && !uri.contains(' '), "{uri}");
        let path = file_uri_path(&uri, cfg!(windows)).unwrap();
        assert_eq!(std::path::PathBuf::from(path), std::path::absolute(&folder).unwrap(), "{uri}");
    }

    #[test]
    fn what_is_not_a_file_uri_is_refused() {
        for uri in [
            "http://example/x",
            "file:///bad%zz",
            "file:///bad%4",
            "/tmp/plain path",
            "file:///%FF",
            "file:tmp/relative",
            "file://host",
        ] {
            assert!(file_uri_path(uri, false).is_err(), "{uri}");
            assert!(file_uri_path(uri, true).is_err(), "{uri}");
        }
    }
}
