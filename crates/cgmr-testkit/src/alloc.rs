//! A counting global allocator for tests that check allocation-freedom or memory bounds.
//!
//! Install it in a test binary with
//! `#[global_allocator] static GLOBAL: cgmr_testkit::CountingAllocator = cgmr_testkit::CountingAllocator;`
//! and read the counters of the current thread: tests run on several threads, and each
//! measures only its own allocations, so a neighbour test cannot make a measurement flaky.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// Forwards every call to the system allocator and counts, per thread, the allocations,
/// the bytes allocated in all, the bytes held and the most bytes held.
pub struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
    static ALLOCATED: Cell<usize> = const { Cell::new(0) };
    static HELD: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

/// Books one call: `new_bytes` requested (0 for a free), `delta` the change of bytes held.
fn record(new_bytes: usize, delta: isize) {
    // `try_with`: never panic inside the allocator, even while a thread shuts down. The
    // counters are const-initialised `Cell`s, which never allocate.
    if new_bytes > 0 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get().saturating_add(1)));
        let _ = ALLOCATED.try_with(|c| c.set(c.get().saturating_add(new_bytes)));
    }
    let _ = HELD.try_with(|held| {
        let now = held.get().saturating_add(delta);
        held.set(now);
        let _ = PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

// SAFETY: every call is forwarded to the system allocator unchanged; the bookkeeping only
// touches thread-local counters.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is the system allocator's.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            record(layout.size(), layout.size() as isize);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            record(layout.size(), layout.size() as isize);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) };
        record(0, -(layout.size() as isize));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as above.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            record(new_size.max(1), new_size as isize - layout.size() as isize);
        }
        p
    }
}

/// Allocations (and reallocations) made on this thread so far.
pub fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Bytes requested by allocations and reallocations on this thread so far.
pub fn allocated_bytes() -> usize {
    ALLOCATED.with(Cell::get)
}

/// Runs `f` and returns its result with the most bytes it held at once on this thread,
/// above what the thread held before.
pub fn peak_bytes_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let start = HELD.with(Cell::get);
    PEAK.with(|p| p.set(start));
    let value = f();
    let peak = PEAK.with(Cell::get) - start;
    (value, peak.max(0) as usize)
}
