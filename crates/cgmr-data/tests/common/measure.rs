//! A counting allocator (install it in a test binary with `#[global_allocator]`) and a
//! hang detector.
//!
//! The counts are process-wide, so a binary that measures serialises its tests with
//! [`serial`].

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering::Relaxed};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// The system allocator, counting the bytes currently allocated and their peak.
pub struct CountingAllocator;

static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(bytes: usize) {
    let now = CURRENT.fetch_add(bytes, Relaxed) + bytes;
    PEAK.fetch_max(now, Relaxed);
}

// SAFETY: every call is forwarded to `System` unchanged; only counters are added.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as the caller guarantees for `GlobalAlloc::alloc`.
        let pointer = unsafe { System.alloc(layout) };
        if !pointer.is_null() {
            grew(layout.size());
        }
        pointer
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as the caller guarantees for `GlobalAlloc::alloc_zeroed`.
        let pointer = unsafe { System.alloc_zeroed(layout) };
        if !pointer.is_null() {
            grew(layout.size());
        }
        pointer
    }

    unsafe fn dealloc(&self, pointer: *mut u8, layout: Layout) {
        // SAFETY: as the caller guarantees for `GlobalAlloc::dealloc`.
        unsafe { System.dealloc(pointer, layout) };
        CURRENT.fetch_sub(layout.size(), Relaxed);
    }

    unsafe fn realloc(&self, pointer: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: as the caller guarantees for `GlobalAlloc::realloc`.
        let moved = unsafe { System.realloc(pointer, layout, new_size) };
        if !moved.is_null() {
            if new_size >= layout.size() {
                grew(new_size - layout.size());
            } else {
                CURRENT.fetch_sub(layout.size() - new_size, Relaxed);
            }
        }
        moved
    }
}

static SERIAL: Mutex<()> = Mutex::new(());

/// Holds the other measuring tests of this binary off until dropped.
pub fn serial() -> MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Runs `f` and returns its result with the peak bytes allocated above what was allocated
/// when it started (counted process-wide: hold [`serial`]).
pub fn peak_bytes<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let base = CURRENT.load(Relaxed);
    PEAK.store(base, Relaxed);
    let result = f();
    (result, PEAK.load(Relaxed).saturating_sub(base))
}

const IDLE: u64 = u64::MAX;

/// Runs `run(0..cases)` on a worker thread and fails (naming the case) if any one case
/// takes longer than `limit`: a hang detector, not a timing assertion. `limit` is chosen
/// about 1000 times above the normal time of a case, so load on the machine cannot trip
/// it. The worker's panics are the test's.
pub fn each_within(limit: Duration, cases: usize, run: impl Fn(usize) + Send + 'static) {
    let started = Instant::now();
    let state = Arc::new((AtomicU64::new(IDLE), AtomicUsize::new(0)));
    let worker_state = Arc::clone(&state);
    let worker = std::thread::spawn(move || {
        for case in 0..cases {
            worker_state.1.store(case, Relaxed);
            worker_state
                .0
                .store(started.elapsed().as_micros() as u64, Relaxed);
            run(case);
            worker_state.0.store(IDLE, Relaxed);
        }
    });
    loop {
        if worker.is_finished() {
            if let Err(panic) = worker.join() {
                std::panic::resume_unwind(panic);
            }
            return;
        }
        let since = state.0.load(Relaxed);
        if since != IDLE {
            let running = started
                .elapsed()
                .saturating_sub(Duration::from_micros(since));
            assert!(
                running <= limit,
                "case {} has run for {running:?}, more than {limit:?}: it hangs",
                state.1.load(Relaxed)
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Runs `f` once under [`each_within`].
pub fn within<T: Send + 'static>(limit: Duration, f: impl FnOnce() -> T + Send + 'static) -> T {
    let slot = Arc::new(Mutex::new((Some(f), None)));
    let worker_slot = Arc::clone(&slot);
    each_within(limit, 1, move |_| {
        let mut guard = worker_slot.lock().unwrap();
        let f = guard.0.take().unwrap();
        guard.1 = Some(f());
    });
    let mut guard = slot.lock().unwrap();
    guard.1.take().unwrap()
}
