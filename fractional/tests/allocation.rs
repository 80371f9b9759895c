//! A full memory made for n samples steps through them without allocating, and one that grows does so
//! in amortized doublings. Allocations are counted per thread, so that parallel tests do not mix.

use fractional::{FullGl, Memory};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

fn allocations_of<T>(f: impl FnOnce() -> T) -> usize {
    let before = ALLOCATIONS.with(Cell::get);
    std::hint::black_box(f());
    ALLOCATIONS.with(Cell::get) - before
}

fn step_through(memory: &mut FullGl, n: usize) -> f64 {
    let mut sum = 0.0;
    for k in 0..n {
        sum += memory.lagged_sum() + memory.lagged_sum_after(k as f64);
        memory.push(k as f64);
    }
    sum
}

#[test]
fn a_memory_made_for_n_samples_does_not_allocate_for_them() {
    for n in [1usize, 2, 7, 100] {
        let mut made = FullGl::with_capacity(0.5, n);
        assert_eq!(allocations_of(|| step_through(&mut made, n)), 0, "with_capacity({n})");
        for held in [0usize, 3] {
            let mut rebuilt = FullGl::from_history(0.5, vec![0.5; held]);
            rebuilt.reserve(held + n);
            assert_eq!(
                allocations_of(|| step_through(&mut rebuilt, n)),
                0,
                "reserve({}) after {held} samples",
                held + n
            );
        }
    }
}

#[test]
fn a_growing_memory_allocates_in_doublings() {
    let n = 1 << 14;
    let mut memory = FullGl::new(0.5);
    let count = allocations_of(|| step_through(&mut memory, n));
    // The history and the weights each double about log2(n) = 14 times.
    assert!((2..=40).contains(&count), "{count} allocations for {n} samples");
}
