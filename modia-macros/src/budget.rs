//! Time and memory bounds for tests of the compiler: the test binary's
//! global allocator counts the bytes that one measured thread holds, and
//! [`run`] runs a compilation in such a thread with a deadline and a
//! ceiling, so that a hang or a runaway allocation fails the test with the
//! case that caused it instead of freezing or killing the machine.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, AtomicIsize, AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError, mpsc};
use std::time::{Duration, Instant};

/// The system allocator, counting what the measured thread holds.
struct Counting;

#[global_allocator]
static ALLOCATOR: Counting = Counting;

thread_local! {
    /// Whether this thread is the one [`run`] measures.
    static MEASURED: Cell<bool> = const { Cell::new(false) };
}

/// Bytes the measured thread holds (negative if it frees what it was given).
static LIVE: AtomicIsize = AtomicIsize::new(0);
/// Allocations and reallocations the measured thread made: a
/// count of work that, unlike time, is the same on every run.
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);
/// The most [`LIVE`] has been during the current run.
static PEAK: AtomicIsize = AtomicIsize::new(0);
/// The ceiling of the current run.
static LIMIT: AtomicIsize = AtomicIsize::new(isize::MAX);
/// Set when the measured thread reached [`LIMIT`] and was stopped.
static OVER: AtomicBool = AtomicBool::new(false);
/// One measured run at a time: the counters are global.
static RUNS: Mutex<()> = Mutex::new(());

fn measured() -> bool {
    MEASURED.try_with(Cell::get).unwrap_or(false)
}

fn count(delta: isize) {
    ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    let live = LIVE.fetch_add(delta, Ordering::Relaxed) + delta;
    PEAK.fetch_max(live, Ordering::Relaxed);
    if live > LIMIT.load(Ordering::Relaxed) {
        // Stop the thread here, holding no more than the ceiling; `run`
        // reports it. (Failing the allocation would abort the process.)
        OVER.store(true, Ordering::SeqCst);
        loop {
            std::thread::sleep(Duration::from_secs(3600));
        }
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if measured() {
            count(layout.size() as isize);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if measured() {
            count(layout.size() as isize);
        }
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if measured() {
            LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        }
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if measured() {
            count(new_size as isize - layout.size() as isize);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// How a measured run ended.
#[derive(Debug)]
pub enum Failure {
    /// It panicked, with this message.
    Panicked(String),
    /// It was still running at the deadline.
    TimedOut,
    /// It tried to hold more than the ceiling.
    OutOfMemory,
}

/// A measured run: its result, the most heap it held and how long it took.
#[derive(Debug)]
pub struct Outcome<R> {
    /// What `f` returned, or how it failed.
    pub result: Result<R, Failure>,
    /// The most bytes of heap the run's thread held at once.
    pub peak: usize,
    /// How many allocations and reallocations the run's thread made.
    pub allocations: usize,
    /// The wall-clock time until it ended or was given up.
    pub time: Duration,
}

/// Runs `f` in a thread of its own, giving up at `deadline` or when it
/// holds more than `ceiling` bytes of heap. A run given up leaves its
/// thread behind (stopped at the ceiling, or still running), which is why
/// a test fails on it.
pub fn run<R: Send + 'static>(
    deadline: Duration,
    ceiling: usize,
    f: impl FnOnce() -> R + Send + 'static,
) -> Outcome<R> {
    let _one_at_a_time = RUNS.lock().unwrap_or_else(PoisonError::into_inner);
    LIVE.store(0, Ordering::SeqCst);
    PEAK.store(0, Ordering::SeqCst);
    ALLOCATIONS.store(0, Ordering::SeqCst);
    LIMIT.store(ceiling as isize, Ordering::SeqCst);
    OVER.store(false, Ordering::SeqCst);
    let (done, result) = mpsc::channel();
    let start = Instant::now();
    std::thread::Builder::new()
        .name("measured".into())
        .spawn(move || {
            MEASURED.with(|m| m.set(true));
            let result = catch_unwind(AssertUnwindSafe(f)).map_err(|panic| {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()));
                Failure::Panicked(message.unwrap_or_else(|| "a panic".to_owned()))
            });
            MEASURED.with(|m| m.set(false));
            let _ = done.send(result);
        })
        .expect("a thread for the run");
    let result = loop {
        match result.recv_timeout(Duration::from_millis(5)) {
            Ok(result) => break result,
            Err(_) if OVER.load(Ordering::SeqCst) => break Err(Failure::OutOfMemory),
            Err(_) if start.elapsed() > deadline => break Err(Failure::TimedOut),
            Err(_) => {}
        }
    };
    Outcome {
        result,
        peak: PEAK.load(Ordering::SeqCst).max(0) as usize,
        allocations: ALLOCATIONS.load(Ordering::SeqCst),
        time: start.elapsed(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_the_heap_and_stops_runaways() {
        let ok = run(Duration::from_secs(10), 64 << 20, || {
            vec![1u8; 10 << 20].len()
        });
        assert_eq!(ok.result.unwrap(), 10 << 20);
        assert_eq!(ok.allocations, 1);
        assert!((10 << 20..11 << 20).contains(&ok.peak), "{}", ok.peak);
        let runaway = run(Duration::from_secs(10), 64 << 20, || {
            let mut v: Vec<Vec<u8>> = Vec::new();
            loop {
                v.push(vec![0; 1 << 20]);
            }
        });
        assert!(matches!(runaway.result, Err(Failure::OutOfMemory)));
        let panics = run(Duration::from_secs(10), 64 << 20, || panic!("boom"));
        assert!(matches!(panics.result, Err(Failure::Panicked(m)) if m == "boom"));
        let hangs = run(Duration::from_millis(50), 64 << 20, || {
            loop {
                std::thread::sleep(Duration::from_millis(10));
            }
        });
        assert!(matches!(hangs.result, Err(Failure::TimedOut)));
    }
}
