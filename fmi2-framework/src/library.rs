//! What an FMU library keeps between calls (its model description, caches, the panic hook), and the
//! release of all of it when the library is unloaded, so that a master that loads and unloads an FMU
//! many times loses no memory.
//!
//! Statics of a Rust library are never dropped: after `dlclose` the heap blocks they pointed to are lost.
//! Every such value therefore lives in a [`LibraryStatic`], which `export_fmi2!` releases from a
//! destructor that runs when the library unloads, and only when no instance is alive.

use crate::model::Model;
use std::any::TypeId;
use std::cell::{Cell, UnsafeCell};
use std::collections::BTreeSet;
use std::panic::{AssertUnwindSafe, PanicHookInfo, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

trait Releasable: Sync {
    /// # Safety
    /// No reference handed out by the value may be used afterwards.
    unsafe fn release(&self);
}

/// A value made on first use and kept for the library's lifetime.
pub struct LibraryStatic<T> {
    cell: UnsafeCell<OnceLock<T>>,
}

// SAFETY: the cell is only read through `OnceLock`'s synchronized API, except by `release`, which the
// unload destructor calls when no other thread may run the library's code.
unsafe impl<T: Send + Sync> Sync for LibraryStatic<T> {}

static REGISTERED: Mutex<Vec<&'static (dyn Releasable + 'static)>> = Mutex::new(Vec::new());
static LIVE_INSTANCES: AtomicUsize = AtomicUsize::new(0);

impl<T: Send + Sync + 'static> LibraryStatic<T> {
    pub const fn new() -> Self {
        LibraryStatic { cell: UnsafeCell::new(OnceLock::new()) }
    }

    pub fn get_or_init(&'static self, init: impl FnOnce() -> T) -> &'static T {
        // SAFETY: a shared reference to the OnceLock; see the Sync impl.
        let cell = unsafe { &*self.cell.get() };
        if let Some(value) = cell.get() {
            return value;
        }
        let mut made = false;
        let value = cell.get_or_init(|| {
            made = true;
            init()
        });
        if made {
            REGISTERED.lock().unwrap_or_else(|p| p.into_inner()).push(self);
        }
        value
    }
}

impl<T: Send + Sync + 'static> Default for LibraryStatic<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Send + Sync> Releasable for LibraryStatic<T> {
    unsafe fn release(&self) {
        // SAFETY: by the caller's contract nothing else uses the cell now.
        drop(unsafe { (*self.cell.get()).take() });
    }
}

/// The instances alive in this process: a pointer the framework did not hand out or one already freed
/// is refused instead of dereferenced, and one of another model after its type is read. It lives as long
/// as the library, and is emptied when the library unloads.
static INSTANCES: Mutex<BTreeSet<usize>> = Mutex::new(BTreeSet::new());

fn instances() -> std::sync::MutexGuard<'static, BTreeSet<usize>> {
    INSTANCES.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Records a component handed out to the master.
pub(crate) fn register(component: usize) {
    instances().insert(component);
}

/// The model type of a component.
///
/// # Safety
/// `component` is registered: a live `Instance` of some model, `repr(C)` with its model's `TypeId`
/// first (offset 0 whatever the model), so that its first bytes are a `TypeId`.
unsafe fn model_of(component: usize) -> TypeId {
    // SAFETY: by the caller's contract.
    unsafe { std::ptr::read(component as *const TypeId) }
}

/// The component whose call last found it registered: a master calls one instance many times in a row,
/// and this answers those calls with one load instead of the registry's lock. It only ever holds a
/// registered component: stored under the registry's lock when found there, cleared under it before
/// that component is freed.
static LAST_REGISTERED: AtomicUsize = AtomicUsize::new(0);

/// Whether `component` was handed out as an `Instance<M>` and not freed since.
#[inline]
pub(crate) fn is_registered<M: Model>(component: usize) -> bool {
    if component != 0 && LAST_REGISTERED.load(Ordering::Acquire) == component {
        // SAFETY: LAST_REGISTERED holds only a registered component.
        return unsafe { model_of(component) } == TypeId::of::<M>();
    }
    look_up(component, TypeId::of::<M>())
}

/// `is_registered` from the registry itself, remembered for the next call.
#[cold]
fn look_up(component: usize, model: TypeId) -> bool {
    let instances = instances();
    // SAFETY: model_of is read only of a component the registry holds.
    let registered = instances.contains(&component) && unsafe { model_of(component) } == model;
    if registered {
        LAST_REGISTERED.store(component, Ordering::Release);
    }
    registered
}

/// Forgets `component` if it is an instance of `model`; true if it was.
pub(crate) fn unregister(component: usize, model: TypeId) -> bool {
    let mut instances = instances();
    // SAFETY: as in `look_up`.
    let forgotten =
        instances.contains(&component) && unsafe { model_of(component) } == model && instances.remove(&component);
    if forgotten {
        // Under the lock, before the instance is freed.
        let _ = LAST_REGISTERED.compare_exchange(component, 0, Ordering::AcqRel, Ordering::Relaxed);
    }
    forgotten
}

/// Counts the instances alive, so that the library keeps its statics while any of them may use them.
pub(crate) fn instance_created() {
    LIVE_INSTANCES.fetch_add(1, Ordering::SeqCst);
}

pub(crate) fn instance_dropped() {
    LIVE_INSTANCES.fetch_sub(1, Ordering::SeqCst);
}

pub fn live_instances() -> usize {
    LIVE_INSTANCES.load(Ordering::SeqCst)
}

/// Frees every [`LibraryStatic`] and restores the panic hook. Does nothing while an instance is alive:
/// a master that unloads a library with live instances keeps its memory rather than losing its process.
///
/// # Safety
/// Called by the library's unload destructor only, when no thread runs the library's code.
pub unsafe fn release_at_unload() {
    if live_instances() != 0 {
        return;
    }
    let mut instances = instances();
    instances.clear();
    LAST_REGISTERED.store(0, Ordering::Release);
    drop(instances);
    restore_panic_hook();
    let registered = std::mem::take(&mut *REGISTERED.lock().unwrap_or_else(|p| p.into_inner()));
    for value in registered {
        // SAFETY: no instance is alive and the library is being unloaded.
        unsafe { value.release() };
    }
}

/// How long a file name of a panic location is kept (longer ones are cut at the front).
const PLACE_BYTES: usize = 160;

thread_local! {
    /// Whether this thread is inside a call of the FMU's functions, where a panic is caught and logged.
    static IN_CALL: Cell<bool> = const { Cell::new(false) };
    /// Where the last panic inside a call happened: file name bytes, their length, the line. Plain
    /// bytes, so that the thread-local needs no destructor (one would keep the library from unloading).
    static PANIC_PLACE: Cell<([u8; PLACE_BYTES], usize, u32)> = const { Cell::new(([0; PLACE_BYTES], 0, 0)) };
}

type Hook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

static HOOK_INSTALLED: AtomicBool = AtomicBool::new(false);
static PREVIOUS_HOOK: Mutex<Option<Hook>> = Mutex::new(None);

/// A panic inside an FMU call reaches the master through its logger, never the host's stderr; a panic
/// elsewhere in the process (when the model is linked into a Rust host) goes to the hook there was.
#[inline(always)]
fn install_panic_hook() {
    // A plain load, inline, at every call; the swap (a locked instruction) and the rest only before the first.
    if !HOOK_INSTALLED.load(Ordering::Acquire) {
        install_panic_hook_now();
    }
}

#[cold]
fn install_panic_hook_now() {
    if HOOK_INSTALLED.swap(true, Ordering::SeqCst) {
        return;
    }
    let previous = std::panic::take_hook();
    *PREVIOUS_HOOK.lock().unwrap_or_else(|p| p.into_inner()) = Some(previous);
    std::panic::set_hook(Box::new(|info| {
        if IN_CALL.get() {
            let (file, line) = info.location().map_or(("", 0), |l| (l.file(), l.line()));
            let bytes = file.as_bytes();
            let kept = &bytes[bytes.len().saturating_sub(PLACE_BYTES)..];
            let mut place = [0; PLACE_BYTES];
            place[..kept.len()].copy_from_slice(kept);
            PANIC_PLACE.set((place, kept.len(), line));
        } else if let Some(previous) = PREVIOUS_HOOK.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
            previous(info);
        }
    }));
}

fn restore_panic_hook() {
    if !HOOK_INSTALLED.swap(false, Ordering::SeqCst) {
        return;
    }
    drop(std::panic::take_hook());
    if let Some(previous) = PREVIOUS_HOOK.lock().unwrap_or_else(|p| p.into_inner()).take() {
        std::panic::set_hook(previous);
    }
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    let message = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without message".into());
    let (place, length, line) = PANIC_PLACE.get();
    if length == 0 {
        return message;
    }
    format!("{message} (at {}:{line})", String::from_utf8_lossy(&place[..length]))
}

/// Runs `body` as one call of the FMU's functions: a panic in it comes back as its message and place,
/// and prints nothing.
#[inline(always)]
pub fn guarded<T>(body: impl FnOnce() -> T) -> Result<T, String> {
    install_panic_hook();
    let outer = IN_CALL.replace(true);
    let outcome = catch_unwind(AssertUnwindSafe(body));
    IN_CALL.set(outer);
    outcome.map_err(|payload| format!("internal error (panic): {}", panic_text(&*payload)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The remembered component is one the registry holds: remembered when found, forgotten when freed.
    #[test]
    fn the_remembered_component_is_forgotten_with_it() {
        // Only its first bytes are read as an instance's: its model's type.
        let component = Box::into_raw(Box::new(TypeId::of::<u8>())) as usize;
        register(component);
        assert!(!look_up(component, TypeId::of::<u16>()), "registered for another model");
        assert!(look_up(component, TypeId::of::<u8>()));
        assert_eq!(LAST_REGISTERED.load(Ordering::SeqCst), component);
        assert!(!unregister(component, TypeId::of::<u16>()), "not for another model");
        assert_eq!(LAST_REGISTERED.load(Ordering::SeqCst), component);
        assert!(unregister(component, TypeId::of::<u8>()));
        assert_eq!(LAST_REGISTERED.load(Ordering::SeqCst), 0, "forgotten before it is freed");
        assert!(!look_up(component, TypeId::of::<u8>()));
        // SAFETY: made by Box::into_raw above, no longer registered.
        drop(unsafe { Box::from_raw(component as *mut TypeId) });
    }
}
