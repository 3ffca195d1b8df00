//! A global allocator that counts allocations and otherwise is [`System`].
//!
//! What counts as an allocation: every `alloc`, `alloc_zeroed` and `realloc` call
//! (a `realloc` is one, whether it grows, shrinks or moves); `dealloc` is not counted.
//! Every call is forwarded to [`System`] unchanged.
//!
//! Three views of the same calls:
//! * [`CountingAllocator::allocations`]: all threads since the program started, with
//!   [`CountingAllocator::count_in`] to measure a closure (a frame loop that fans out to
//!   a rayon pool is measured with every worker's allocations included);
//! * [`CountingAllocator::thread_allocations`]: the calling thread's only, with
//!   [`CountingAllocator::count_in_thread`] (other tests running in parallel threads of
//!   the same binary do not disturb it);
//! * a recording window across all threads ([`CountingAllocator::start_recording`] /
//!   [`CountingAllocator::stop_recording`]), switched on and off from anywhere (e.g. by a
//!   frame source at a fixed frame index), which also keeps the sizes of the first
//!   [`RECORDED_SIZES`] allocations it saw and can print a backtrace of each, to name the
//!   culprit when a test fails.

use std::alloc::{GlobalAlloc, Layout, System};
use std::backtrace::Backtrace;
use std::cell::Cell;
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// How many allocation sizes a recording window keeps (the first ones it counts).
pub const RECORDED_SIZES: usize = 8;

thread_local! {
    /// Allocations made by this thread (through the instance that is the global
    /// allocator: there is only one per program).
    static THREAD_ALLOCS: Cell<usize> = const { Cell::new(0) };
    /// Set while this thread prints a backtrace from inside the allocator: the
    /// printing's own allocations are forwarded without counting or tracing.
    static IN_TRACE: Cell<bool> = const { Cell::new(false) };
}

// Both thread-locals are `const`-initialised and hold types without drop glue, so std
// keeps them as plain thread-local statics: no lazy initialisation, no destructor
// registration, and so no allocation on first access (which would re-enter the
// allocator) and no "destroyed" state in which `try_with` fails. Checked here so that
// changing their type cannot silently void the `GlobalAlloc` proof below.
const _: () = assert!(!std::mem::needs_drop::<Cell<usize>>());
const _: () = assert!(!std::mem::needs_drop::<Cell<bool>>());

/// A counting global allocator: [`System`] plus counters (see the module doc), declared
/// in a test binary as `#[global_allocator] static A: CountingAllocator =
/// CountingAllocator::new();` (the crate doc has a full example).
///
/// All counters are per program; the per-thread count is a thread-local shared by all
/// instances, which is harmless because only the `#[global_allocator]` instance is ever
/// called.
#[derive(Debug)]
pub struct CountingAllocator {
    /// Allocations on all threads since start.
    total: AtomicUsize,
    /// Whether the recording window is open.
    recording: AtomicBool,
    /// Allocations counted while the window was open.
    recorded: AtomicUsize,
    /// Sizes in bytes of the first [`RECORDED_SIZES`] recorded allocations.
    sizes: [AtomicUsize; RECORDED_SIZES],
    /// Whether each recorded allocation prints a backtrace to stderr.
    backtraces: AtomicBool,
}

impl CountingAllocator {
    /// A counter at zero with the recording window closed.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            total: AtomicUsize::new(0),
            recording: AtomicBool::new(false),
            recorded: AtomicUsize::new(0),
            sizes: [const { AtomicUsize::new(0) }; RECORDED_SIZES],
            backtraces: AtomicBool::new(false),
        }
    }

    /// Allocations made on all threads since the program started.
    pub fn allocations(&self) -> usize {
        self.total.load(Ordering::SeqCst)
    }

    /// Allocations made by the calling thread since it started.
    pub fn thread_allocations(&self) -> usize {
        THREAD_ALLOCS.try_with(Cell::get).unwrap_or(0)
    }

    /// Runs `f` and returns its result with the number of allocations made on all
    /// threads meanwhile (the closure's own, its rayon workers', and any other thread's
    /// that happened to allocate at the same time).
    pub fn count_in<R>(&self, f: impl FnOnce() -> R) -> (R, usize) {
        let before = self.allocations();
        let r = f();
        (r, self.allocations() - before)
    }

    /// Runs `f` and returns its result with the number of allocations the calling
    /// thread made meanwhile (work `f` hands to other threads is not seen).
    pub fn count_in_thread<R>(&self, f: impl FnOnce() -> R) -> (R, usize) {
        let before = self.thread_allocations();
        let r = f();
        (r, self.thread_allocations() - before)
    }

    /// Opens the recording window: clears [`Self::recorded`] and
    /// [`Self::recorded_sizes`], then counts every thread's allocations until
    /// [`Self::stop_recording`].
    pub fn start_recording(&self) {
        self.recorded.store(0, Ordering::SeqCst);
        for s in &self.sizes {
            s.store(0, Ordering::SeqCst);
        }
        self.recording.store(true, Ordering::SeqCst);
    }

    /// Closes the recording window (its counts stay readable). Closing a closed window
    /// does nothing.
    pub fn stop_recording(&self) {
        self.recording.store(false, Ordering::SeqCst);
    }

    /// Allocations counted in the last (or the open) recording window.
    pub fn recorded(&self) -> usize {
        self.recorded.load(Ordering::SeqCst)
    }

    /// Sizes in bytes of the first (at most [`RECORDED_SIZES`]) allocations of the last
    /// recording window, in the order they were counted.
    pub fn recorded_sizes(&self) -> Vec<usize> {
        let n = self.recorded().min(RECORDED_SIZES);
        self.sizes[..n]
            .iter()
            .map(|s| s.load(Ordering::SeqCst))
            .collect()
    }

    /// While on, every allocation counted by the recording window prints its size,
    /// thread and a backtrace to stderr (a debugging aid: slow, and the printing's own
    /// allocations are not counted).
    pub fn set_backtraces(&self, on: bool) {
        self.backtraces.store(on, Ordering::SeqCst);
    }

    /// Counts one allocation of `size` bytes. Never allocates (outside the opt-in
    /// backtrace), never panics.
    fn note(&self, size: usize) {
        if IN_TRACE.try_with(Cell::get).unwrap_or(false) {
            return;
        }
        self.total.fetch_add(1, Ordering::Relaxed);
        let _ = THREAD_ALLOCS.try_with(|n| n.set(n.get().wrapping_add(1)));
        if self.recording.load(Ordering::Relaxed) {
            let i = self.recorded.fetch_add(1, Ordering::Relaxed);
            if let Some(s) = self.sizes.get(i) {
                s.store(size, Ordering::Relaxed);
            }
            if self.backtraces.load(Ordering::Relaxed) {
                trace(size);
            }
        }
    }
}

impl Default for CountingAllocator {
    fn default() -> Self {
        Self::new()
    }
}

/// Prints `size`, the thread's name and a backtrace to stderr, with [`IN_TRACE`] set so
/// that the printing's own allocations (which re-enter the allocator) are neither
/// counted nor traced. A panic while printing aborts: nothing may unwind out of a
/// global allocator.
fn trace(size: usize) {
    let _ = IN_TRACE.try_with(|busy| {
        if busy.replace(true) {
            return;
        }
        let printed = std::panic::catch_unwind(|| {
            let bt = Backtrace::force_capture();
            let name = std::thread::current().name().map(str::to_owned);
            let mut err = std::io::stderr();
            // An unwritable stderr is not worth a failure here.
            let _ = writeln!(
                err,
                "irfront-testkit: {size}-byte allocation on {name:?}:\n{bt}"
            );
        });
        busy.set(false);
        if printed.is_err() {
            std::process::abort();
        }
    });
}

// SAFETY: `GlobalAlloc` asks of an implementation that the memory it returns fits the
// layout and stays valid until deallocated, that `dealloc`/`realloc` accept exactly what
// it handed out, and that it never unwinds.
// * Memory: every method calls the same method of `System` with the caller's arguments
//   unchanged and returns its result unchanged, and `System` never sees a pointer it did
//   not hand out; so each pointer, layout and size contract is exactly `System`'s, which
//   the caller's own contract (the same as ours) lets us rely on.
// * The only addition is `note`, run before forwarding: atomic operations on our own
//   fields and `try_with` on two `const`-initialised thread-local `Cell`s of types
//   without drop glue (asserted above), which are plain thread-local statics: none of
//   it allocates (so it does not re-enter the allocator), touches the memory handed
//   out, or panics (`try_with` instead of `with`; a `sizes` slot is taken with `get`).
// * The opt-in backtrace (`trace`) does allocate: that re-enters this allocator, which
//   is allowed; the re-entrant calls see `IN_TRACE` set and go straight to `System`
//   without recursing, and a panic is caught and turned into an abort, so nothing
//   unwinds out of an allocator method.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        self.note(layout.size());
        // SAFETY: forwarded verbatim under the caller's contract (see the impl's comment).
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        self.note(layout.size());
        // SAFETY: forwarded verbatim under the caller's contract.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` through us with this `layout` (the caller's
        // contract), forwarded verbatim.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        self.note(new_size);
        // SAFETY: `ptr` came from `System` through us with this `layout` (the caller's
        // contract), forwarded verbatim.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::hint::black_box;
    use std::sync::Mutex;

    #[global_allocator]
    static A: CountingAllocator = CountingAllocator::new();

    /// The tests share one allocator: they run one at a time so the recording window
    /// of one does not see the others' allocations.
    static SERIAL: Mutex<()> = Mutex::new(());

    fn serial() -> std::sync::MutexGuard<'static, ()> {
        SERIAL
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    #[test]
    fn counts_a_vec_allocation() {
        let _s = serial();
        let (v, n) = A.count_in_thread(|| black_box(Vec::<u64>::with_capacity(10)));
        assert_eq!(v.capacity(), 10);
        assert_eq!(n, 1);
        // Zeroed allocation and a reallocation count too.
        let ((), n) = A.count_in_thread(|| {
            let mut v = black_box(vec![0u8; 32]);
            v.reserve_exact(1000);
            black_box(&v);
        });
        assert_eq!(n, 2);
        // All threads' count includes this thread's.
        let (v, n) = A.count_in(|| black_box(vec![7u8; 100]));
        assert_eq!(v.len(), 100);
        assert!(n >= 1, "{n}");
    }

    #[test]
    fn zero_for_a_closure_that_does_not_allocate() {
        let _s = serial();
        let mut buf = Vec::with_capacity(64);
        let (sum, n) = A.count_in_thread(|| {
            for k in 0..64u32 {
                buf.push(k);
            }
            buf.drain(..).sum::<u32>()
        });
        assert_eq!(sum, 63 * 64 / 2);
        assert_eq!(n, 0);
        // Freeing is not an allocation.
        let v = black_box(vec![1u8; 16]);
        let ((), n) = A.count_in_thread(|| drop(v));
        assert_eq!(n, 0);
    }

    #[test]
    fn per_thread_counts_ignore_other_threads() {
        let _s = serial();
        let go = std::sync::Arc::new(AtomicBool::new(false));
        let done = std::sync::Arc::new(AtomicBool::new(false));
        let (g, d) = (std::sync::Arc::clone(&go), std::sync::Arc::clone(&done));
        let other = std::thread::spawn(move || {
            while !g.load(Ordering::SeqCst) {
                std::thread::yield_now();
            }
            let ((), n) = A.count_in_thread(|| {
                for k in 0..100usize {
                    black_box(vec![0u8; k + 1]);
                }
            });
            d.store(true, Ordering::SeqCst);
            n
        });
        // This thread lets the other one go and waits (without allocating) while it
        // allocates.
        let (((), mine), all) = A.count_in(|| {
            A.count_in_thread(|| {
                go.store(true, Ordering::SeqCst);
                while !done.load(Ordering::SeqCst) {
                    std::thread::yield_now();
                }
            })
        });
        let theirs = other.join().unwrap_or(0);
        assert_eq!(mine, 0);
        assert_eq!(theirs, 100);
        assert!(all >= 100, "{all}");
    }

    #[test]
    fn recording_window_counts_all_threads_and_keeps_sizes() {
        let _s = serial();
        A.start_recording();
        let v = black_box(vec![3u8; 4242]);
        let t = std::thread::spawn(|| black_box(vec![5u8; 4343]).len());
        let len = t.join().unwrap_or(0);
        A.stop_recording();
        let n = A.recorded();
        let sizes = A.recorded_sizes();
        assert_eq!((v.len(), len), (4242, 4343));
        assert!(n >= 2, "{n}");
        assert!(sizes.contains(&4242), "{sizes:?}");
        // Closed: nothing more is recorded.
        black_box(vec![0u8; 8]);
        assert_eq!(A.recorded(), n);
        // Reopening clears the window.
        A.start_recording();
        A.stop_recording();
        assert!(A.recorded() < n, "{} of {n}", A.recorded());
    }

    /// Run in a child process (this test binary again, this test only), so that its
    /// backtraces, and those of other tests' threads starting meanwhile, do not land
    /// in the parent's output.
    #[test]
    fn backtrace_printing_is_not_counted() {
        const CHILD: &str = "IRFRONT_TESTKIT_BACKTRACE_CHILD";
        if std::env::var_os(CHILD).is_none() {
            let out = std::process::Command::new(std::env::current_exe().unwrap())
                .args([
                    "--exact",
                    "counting::tests::backtrace_printing_is_not_counted",
                ])
                .args(["--test-threads=1", "--nocapture"])
                .env(CHILD, "1")
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert!(out.status.success(), "child failed:\n{stderr}");
            assert!(
                stderr.contains("irfront-testkit: 12345-byte allocation"),
                "{stderr}"
            );
            return;
        }
        let _s = serial();
        A.set_backtraces(true);
        A.start_recording();
        let ((), n) = A.count_in_thread(|| {
            black_box(vec![9u8; 12345]);
        });
        A.stop_recording();
        A.set_backtraces(false);
        // The backtrace's capture and printing allocate, but only the vector counts.
        assert_eq!(n, 1);
        assert!(A.recorded_sizes().contains(&12345));
    }
}
