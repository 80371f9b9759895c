//! Steady-state stepping of the loop allocates nothing: a counting global allocator watches the master,
//! the framework's get/set/doStep paths and the three models (called directly) after a warm-up.

mod common;

use cosim_master::{Options, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations_in_steady_state(memory: i32) -> usize {
    let mut options = Options::new(packaging::DIRECT).with_sets(&["fosmc_stc", "disturbance"]);
    options.stop = Some(1.0);
    options.overrides.push(("controller.memory".into(), memory.to_string()));
    let mut lp = Simulation::new(&mut common::open(), &options).unwrap();
    let mut row = vec![0.0; lp.columns().len()];
    for _ in 0..100 {
        lp.advance(&mut row).unwrap();
    }
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    for _ in 0..5000 {
        lp.advance(&mut row).unwrap();
    }
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCATIONS.load(Ordering::SeqCst)
}

#[test]
fn stepping_does_not_allocate() {
    // One test, so that no other test allocates while counting is on. First, the counter counts:
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let probe: Vec<u8> = Vec::with_capacity(16);
    COUNTING.store(false, Ordering::SeqCst);
    drop(probe);
    assert_eq!(ALLOCATIONS.load(Ordering::SeqCst), 1);
    assert_eq!(allocations_in_steady_state(2), 0, "SoeGl memory");
    assert_eq!(allocations_in_steady_state(1), 0, "FullGl memory, reserved for the stop time");
    assert_eq!(allocations_in_steady_state(3), 0, "ShortMemory");
}
