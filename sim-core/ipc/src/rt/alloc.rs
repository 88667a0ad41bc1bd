//! The solver process's global allocator: small allocations made on a marked real-time
//! thread are served from a preallocated static pool; everything else goes to the system
//! allocator, and every call into the system allocator from a marked thread is counted.
//!
//! # Why a pool, and not publishing from another thread
//!
//! iceoryx2 0.10's `Publisher::loan_uninit` allocates one `Rc` per sample on the publishing
//! thread (`SampleMutUninit::new` -> `ChunkMutSharedState::new` -> `Rc::new`, ~64 bytes) and
//! frees it when the sample is sent. There were two ways to keep the solver thread off the
//! system allocator:
//!
//! 1. publish from a non-real-time thread, handing each state over through a lock-free
//!    single slot. Every state then waits for that thread to wake up: either it spins (one of
//!    the two cores of this machine lost for good) or it sleeps and is woken through a futex
//!    (a syscall on the solver thread, and a scheduler wake-up of tens of µs here, where the
//!    raw iceoryx2 one-way latency is ~1 µs). The command -> state path would no longer be
//!    within a few µs of raw iceoryx2.
//! 2. serve the solver thread's small allocations from memory that exists before the loop
//!    starts. This keeps the zero-copy publish on the solver thread (loan, write in place,
//!    send) and costs a compare-and-swap per sample.
//!
//! This module is option 2. The pool is a static arena of [`POOL_BLOCKS`] blocks of
//! [`POOL_BLOCK_BYTES`] bytes (aligned to [`POOL_BLOCK_ALIGN`]) with one atomic bitmap
//! word per 64 blocks: allocation is a bit search and one CAS, a free is one `fetch_and`; no
//! lock, no syscall, and a block freed on another thread returns safely. The arena lives in
//! `.bss`: `mlockall(MCL_CURRENT)` (or [`prefault_pool`]) makes it resident before the loop.
//!
//! Counted on marked threads ([`heap_stats`]): pool allocations, and every call that still
//! reaches the system allocator (an allocation too large or too aligned for a block, the
//! pool exhausted, a reallocation of system memory, or a free of system memory). The solver
//! publishes the latter as `DiagnosticsMsg::solver_allocations`; it must stay 0.
//!
//! Install it in a binary with
//! `#[global_allocator] static GLOBAL: sim_ipc::rt::RtAllocator = sim_ipc::rt::RtAllocator;`
//! and mark the real-time thread with [`mark_current_thread`] once its set-up is done.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, UnsafeCell};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Bytes of one pool block: the largest allocation the pool serves.
pub const POOL_BLOCK_BYTES: usize = 256;
/// Alignment of every pool block: the largest alignment the pool serves.
pub const POOL_BLOCK_ALIGN: usize = 64;
const WORDS: usize = 4;
/// Blocks in the pool (64 KiB in all).
pub const POOL_BLOCKS: usize = 64 * WORDS;

#[repr(C, align(64))]
struct Block([u8; POOL_BLOCK_BYTES]);

struct Arena(UnsafeCell<[Block; POOL_BLOCKS]>);

// SAFETY: a block is handed to one owner at a time through the atomic bitmap below.
unsafe impl Sync for Arena {}

static ARENA: Arena = Arena(UnsafeCell::new(
    [const { Block([0; POOL_BLOCK_BYTES]) }; POOL_BLOCKS],
));
static USED: [AtomicU64; WORDS] = [const { AtomicU64::new(0) }; WORDS];

static INSTALLED: AtomicBool = AtomicBool::new(false);
static POOL_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static POOL_FREES: AtomicU64 = AtomicU64::new(0);
static POOL_EXHAUSTED: AtomicU64 = AtomicU64::new(0);
static SYSTEM_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static SYSTEM_FREES: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // `const` and without `Drop`: a plain TLS slot, no lazy registration, readable at any
    // point of the thread's life (including from inside the allocator).
    static RT_THREAD: Cell<bool> = const { Cell::new(false) };
}

fn on_rt_thread() -> bool {
    RT_THREAD.try_with(Cell::get).unwrap_or(false)
}

fn arena_start() -> usize {
    ARENA.0.get() as usize
}

fn in_pool(ptr: *mut u8) -> bool {
    let p = ptr as usize;
    let start = arena_start();
    p >= start && p < start + POOL_BLOCKS * POOL_BLOCK_BYTES
}

fn fits(layout: &Layout) -> bool {
    layout.size() <= POOL_BLOCK_BYTES && layout.align() <= POOL_BLOCK_ALIGN
}

fn pool_alloc() -> Option<*mut u8> {
    for (w, word) in USED.iter().enumerate() {
        let mut cur = word.load(Ordering::Relaxed);
        while cur != u64::MAX {
            let bit = (!cur).trailing_zeros() as usize;
            match word.compare_exchange_weak(
                cur,
                cur | (1 << bit),
                Ordering::Acquire,
                Ordering::Relaxed,
            ) {
                Ok(_) => {
                    let index = w * 64 + bit;
                    POOL_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
                    return Some((arena_start() + index * POOL_BLOCK_BYTES) as *mut u8);
                }
                Err(now) => cur = now,
            }
        }
    }
    POOL_EXHAUSTED.fetch_add(1, Ordering::Relaxed);
    None
}

fn pool_free(ptr: *mut u8) {
    let index = (ptr as usize - arena_start()) / POOL_BLOCK_BYTES;
    USED[index / 64].fetch_and(!(1 << (index % 64)), Ordering::Release);
    POOL_FREES.fetch_add(1, Ordering::Relaxed);
}

/// The global allocator; see the module docs.
#[derive(Debug, Clone, Copy, Default)]
pub struct RtAllocator;

// SAFETY: pool blocks are exclusive through the bitmap, sized and aligned for every layout
// they serve; everything else is the system allocator's.
unsafe impl GlobalAlloc for RtAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if !INSTALLED.load(Ordering::Relaxed) {
            INSTALLED.store(true, Ordering::Relaxed);
        }
        if on_rt_thread() {
            if fits(&layout)
                && let Some(p) = pool_alloc()
            {
                return p;
            }
            SYSTEM_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if on_rt_thread() {
            // SAFETY: same contract as `alloc`.
            let p = unsafe { self.alloc(layout) };
            if !p.is_null() && in_pool(p) {
                // SAFETY: the block holds at least `layout.size()` bytes.
                unsafe { p.write_bytes(0, layout.size()) };
            } else if !p.is_null() {
                // System memory from `alloc` (already counted): zero it here too.
                // SAFETY: as above.
                unsafe { p.write_bytes(0, layout.size()) };
            }
            return p;
        }
        // SAFETY: forwarded with the caller's layout.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if in_pool(ptr) {
            pool_free(ptr);
            return;
        }
        if on_rt_thread() {
            SYSTEM_FREES.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: not a pool block, so it came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if in_pool(ptr) {
            if new_size <= POOL_BLOCK_BYTES {
                return ptr;
            }
            // SAFETY: `new_size` with the old alignment is a valid layout (GlobalAlloc's
            // realloc contract).
            let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
            // SAFETY: as for `alloc`.
            let p = unsafe { self.alloc(new_layout) };
            if !p.is_null() {
                // SAFETY: both blocks hold at least `layout.size()` bytes and do not overlap.
                unsafe { std::ptr::copy_nonoverlapping(ptr, p, layout.size()) };
                pool_free(ptr);
            }
            return p;
        }
        if on_rt_thread() {
            SYSTEM_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: not a pool block, so it came from `System` with this layout.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Heap calls seen since the process started, summed over every marked thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HeapStats {
    /// Allocations served by the pool.
    pub pool_allocations: u64,
    /// Pool blocks returned (from any thread).
    pub pool_frees: u64,
    /// Times a fitting allocation found the pool full (then counted in
    /// `system_allocations`).
    pub pool_exhausted: u64,
    /// Allocations and reallocations on a marked thread that went to the system allocator.
    pub system_allocations: u64,
    /// Frees of system memory on a marked thread.
    pub system_frees: u64,
}

impl HeapStats {
    /// Calls into the system allocator on marked threads: what must stay 0 on the solver
    /// thread after start-up.
    pub fn system_calls(&self) -> u64 {
        self.system_allocations + self.system_frees
    }

    /// Pool blocks currently handed out.
    pub fn pool_in_use(&self) -> u64 {
        self.pool_allocations.saturating_sub(self.pool_frees)
    }

    /// `self - earlier`, counter by counter.
    pub fn since(&self, earlier: &HeapStats) -> HeapStats {
        HeapStats {
            pool_allocations: self.pool_allocations - earlier.pool_allocations,
            pool_frees: self.pool_frees - earlier.pool_frees,
            pool_exhausted: self.pool_exhausted - earlier.pool_exhausted,
            system_allocations: self.system_allocations - earlier.system_allocations,
            system_frees: self.system_frees - earlier.system_frees,
        }
    }
}

/// The counters now. Reading them allocates nothing.
pub fn heap_stats() -> HeapStats {
    HeapStats {
        pool_allocations: POOL_ALLOCATIONS.load(Ordering::Relaxed),
        pool_frees: POOL_FREES.load(Ordering::Relaxed),
        pool_exhausted: POOL_EXHAUSTED.load(Ordering::Relaxed),
        system_allocations: SYSTEM_ALLOCATIONS.load(Ordering::Relaxed),
        system_frees: SYSTEM_FREES.load(Ordering::Relaxed),
    }
}

/// [`RtAllocator`] is this process's global allocator (it has served an allocation). When
/// it is not, nothing is pooled or counted and [`heap_stats`] stays zero.
pub fn installed() -> bool {
    INSTALLED.load(Ordering::Relaxed)
}

/// While alive, the thread that created it is a real-time thread for [`RtAllocator`].
#[derive(Debug)]
pub struct RtThreadMark {
    // Not Send: the mark belongs to the thread it was made on.
    _not_send: std::marker::PhantomData<*const ()>,
}

/// Marks the calling thread as real-time until the returned guard is dropped.
pub fn mark_current_thread() -> RtThreadMark {
    RT_THREAD.with(|c| c.set(true));
    RtThreadMark {
        _not_send: std::marker::PhantomData,
    }
}

impl Drop for RtThreadMark {
    fn drop(&mut self) {
        let _ = RT_THREAD.try_with(|c| c.set(false));
    }
}

/// The calling thread is marked.
pub fn is_marked() -> bool {
    on_rt_thread()
}

/// Touches every page of the pool so that its first use takes no page fault (with
/// `mlockall(MCL_FUTURE)` in force the pages then stay resident).
pub fn prefault_pool() {
    let base = arena_start() as *const u8;
    for off in (0..POOL_BLOCKS * POOL_BLOCK_BYTES).step_by(4096) {
        // SAFETY: within the arena; a volatile read of a byte another thread may own is a
        // read of plain bytes, never used.
        unsafe { std::ptr::read_volatile(base.add(off)) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // One test: the counters are process-wide.
    #[test]
    fn marked_thread_is_served_by_the_pool_and_system_calls_are_counted() {
        let a = RtAllocator;
        let small = Layout::from_size_align(64, 8).unwrap();
        let big = Layout::from_size_align(4096, 8).unwrap();
        let before = heap_stats();

        // Unmarked: everything is the system's and nothing is counted.
        unsafe {
            let p = a.alloc(small);
            assert!(!in_pool(p));
            a.dealloc(p, small);
        }
        assert_eq!(heap_stats().since(&before), HeapStats::default());

        std::thread::spawn(move || {
            let mark = mark_current_thread();
            assert!(is_marked());
            let before = heap_stats();
            let p = unsafe { a.alloc(small) };
            assert!(in_pool(p));
            assert_eq!(p as usize % POOL_BLOCK_ALIGN, 0);
            unsafe { p.write_bytes(0xab, 64) };
            // Growing within the block keeps it; beyond moves it to the system's memory.
            let p = unsafe { a.realloc(p, small, 200) };
            assert!(in_pool(p));
            let grown = unsafe { a.realloc(p, Layout::from_size_align(200, 8).unwrap(), 1000) };
            assert!(!in_pool(grown));
            assert_eq!(unsafe { *grown.add(63) }, 0xab);
            unsafe { a.dealloc(grown, Layout::from_size_align(1000, 8).unwrap()) };
            let z = unsafe { a.alloc_zeroed(small) };
            assert!(in_pool(z) && unsafe { *z.add(10) } == 0);
            let s = heap_stats().since(&before);
            assert_eq!(s.pool_allocations, 2, "{s:?}");
            assert_eq!(s.system_allocations, 1, "{s:?}");
            assert_eq!(s.system_frees, 1, "{s:?}");
            // A pool block freed on another thread goes back to the pool (spawning allocates:
            // done unmarked).
            let addr = z as usize;
            drop(mark);
            std::thread::spawn(move || unsafe { a.dealloc(addr as *mut u8, small) })
                .join()
                .unwrap();
            let mark = mark_current_thread();
            // Too big for a block: counted.
            let b = unsafe { a.alloc(big) };
            assert!(!in_pool(b));
            unsafe { a.dealloc(b, big) };
            let s = heap_stats().since(&before);
            assert_eq!(s.system_calls(), 4, "{s:?}");
            assert_eq!(s.pool_in_use(), 0, "{s:?}");

            // Exhaustion falls back to the system and says so.
            let held: Vec<usize> = (0..POOL_BLOCKS)
                .map(|_| unsafe { a.alloc(small) } as usize)
                .collect();
            let mid = heap_stats();
            let extra = unsafe { a.alloc(small) };
            assert!(!in_pool(extra));
            let s = heap_stats().since(&mid);
            assert_eq!((s.pool_exhausted, s.system_allocations), (1, 1), "{s:?}");
            unsafe { a.dealloc(extra, small) };
            drop(mark);
            assert!(!is_marked());
            for p in held {
                unsafe { a.dealloc(p as *mut u8, small) };
            }
        })
        .join()
        .unwrap();
        prefault_pool();
    }
}
