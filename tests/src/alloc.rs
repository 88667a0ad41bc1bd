//! A counting global allocator for the allocation tests: it counts the allocations and
//! reallocations that the *current thread* makes while it watches ([`watched`]), so tests
//! running in parallel threads of one test binary do not see each other's allocations, and
//! the allocations of threads the test did not ask about (iceoryx2's, the test harness's)
//! are not counted. Frees are not counted.
//!
//! A test binary installs it at its root:
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: sim_testkit::alloc::Counting = sim_testkit::alloc::Counting;
//! ```
//!
//! Without that line nothing is counted: a test checks first that an allocation under
//! watch is seen.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting what a watching thread allocates.
pub struct Counting;

thread_local! {
    static WATCHING: Cell<bool> = const { Cell::new(false) };
    // Per thread: the tests run in parallel, each counts only its own allocations.
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: the allocator may be called while a thread's locals are torn down.
    if WATCHING.try_with(|w| w.get()).unwrap_or(false) {
        let _ = ALLOCATIONS.try_with(|a| a.set(a.get() + 1));
    }
}

// SAFETY: every call is forwarded to `System` unchanged; the counting touches only
// const-initialised thread-locals without destructors (no allocation, no reentrancy).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract is `System.alloc`'s.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: as `alloc`.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with `layout` (every allocation here does).
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as `dealloc`; the caller's contract is `System.realloc`'s.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` watching this thread; returns its result and the allocations and
/// reallocations this thread made meanwhile (0 when [`Counting`] is not the global
/// allocator). Nested calls count into both.
pub fn watched<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = ALLOCATIONS.with(|a| a.get());
    let was = WATCHING.with(|w| w.replace(true));
    let r = f();
    WATCHING.with(|w| w.set(was));
    (r, ALLOCATIONS.with(|a| a.get()) - before)
}
