//! The run's threads as the kernel sees them: their names (`top -H`, `/proc`), the
//! writer's lower priority, and the CPU time each thread used ([`ThreadCpu`], printed
//! by `irfront replay` with `IRFRONT_REPORT_THREADS` set; read by `irfront-bench`).
//!
//! On two cores the pipeline's parallel loops wait for their slowest part: a writer
//! compressing a burst's images (zstd, PNG) on the core a worker needs stalls the
//! frame. The writer therefore runs at [`WRITER_NICE`]: the scheduler gives it the
//! cores only when the frame loop leaves them idle (between frames, in the pipeline's
//! serial parts), and a waking pipeline thread preempts it at once. A writer that
//! falls behind fills its bounded queue; the processing thread then waits for it (a
//! file source) or the ring fills and a live camera's newest frames are dropped and
//! counted — nothing queues without bound.

use std::ffi::CStr;
use std::time::Duration;

/// Nice value of the writer thread (the frame loop's threads stay at the process's).
pub const WRITER_NICE: i32 = 19;

/// Environment variable overriding [`WRITER_NICE`] (0: the writer competes with the
/// frame loop as before; for comparisons, `docs/bench.md`).
pub const WRITER_NICE_ENV: &str = "IRFRONT_WRITER_NICE";

/// Environment variable overriding the frame loop's pool size: `N` workers in all
/// (acquisition and processing included), or `+K` for K more than the CPUs (`+2` is
/// the pool before session 6); for comparisons, `docs/bench.md`.
pub const POOL_WORKERS_ENV: &str = "IRFRONT_POOL_WORKERS";

/// The writer's nice value: [`WRITER_NICE`] unless [`WRITER_NICE_ENV`] says otherwise.
pub fn writer_nice() -> i32 {
    env_number(WRITER_NICE_ENV).unwrap_or(WRITER_NICE)
}

/// The pool size asked for by [`POOL_WORKERS_ENV`] on `cpus` CPUs, if any (at least 2).
pub fn pool_workers_override(cpus: usize) -> Option<usize> {
    parse_pool_workers(&std::env::var(POOL_WORKERS_ENV).ok()?, cpus)
}

/// `N` → N, `+K` → cpus + K; at least 2 (acquisition and processing).
pub fn parse_pool_workers(v: &str, cpus: usize) -> Option<usize> {
    let v = v.trim();
    let n = match v.strip_prefix('+') {
        Some(k) => cpus + k.parse::<usize>().ok()?,
        None => v.parse().ok()?,
    };
    Some(n.max(2))
}

fn env_number<T: std::str::FromStr>(name: &str) -> Option<T> {
    std::env::var(name).ok()?.trim().parse().ok()
}

/// Environment variable that makes `irfront replay` print each thread's CPU time.
pub const THREADS_ENV: &str = "IRFRONT_REPORT_THREADS";

/// Names the calling thread (15 bytes at most are kept). Best effort: the name is only
/// for the operator's tools.
pub fn name_current(name: &CStr) {
    let _ = rustix::thread::set_name(name);
}

/// Adds `nice` to the calling thread's nice value (Linux: per thread). Best effort:
/// returns false when the kernel refused.
pub fn lower_current_priority(nice: i32) -> bool {
    if nice <= 0 {
        return true;
    }
    let tid = rustix::thread::gettid();
    let now = rustix::process::getpriority_process(Some(tid)).unwrap_or(0);
    rustix::process::setpriority_process(Some(tid), (now + nice).min(19)).is_ok()
}

/// The calling thread's nice value (`None` if unreadable).
pub fn current_nice() -> Option<i32> {
    rustix::process::getpriority_process(Some(rustix::thread::gettid())).ok()
}

/// CPU time (user + system) of the calling thread so far (`/proc/thread-self/stat`;
/// allocates: read once, at the thread's end).
pub fn current_thread_cpu() -> Option<Duration> {
    stat_cpu("/proc/thread-self/stat")
}

/// CPU time of the whole process so far, exited threads included (`/proc/self/stat`).
pub fn process_cpu() -> Option<Duration> {
    stat_cpu("/proc/self/stat")
}

fn stat_cpu(path: &str) -> Option<Duration> {
    let stat = std::fs::read_to_string(path).ok()?;
    let (_, ticks) = parse_task_stat(&stat)?;
    Some(Duration::from_secs_f64(ticks as f64 / CLOCK_TICKS_PER_S))
}

/// CPU time of the run's threads, ms (0 where unreadable).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ThreadCpu {
    /// The acquisition thread (reading and decoding frames).
    pub acquisition_ms: f64,
    /// The processing thread (the pipeline, its share of the parallel loops).
    pub processing_ms: f64,
    /// The writer thread (sinks: JSON, zstd, PNG, CSV, MAVLink).
    pub writer_ms: f64,
    /// The whole process at the end of the run: the above, the pool's other workers
    /// (the parallel loops) and the start-up on the calling thread.
    pub process_ms: f64,
}

impl ThreadCpu {
    /// `cpu ms: acquisition A, processing P, writer W, rest R, process T` (stderr line).
    pub fn describe(&self) -> String {
        let rest = self.process_ms - self.acquisition_ms - self.processing_ms - self.writer_ms;
        format!(
            "cpu ms: acquisition {:.0}, processing {:.0}, writer {:.0}, rest {:.0}, process {:.0}",
            self.acquisition_ms,
            self.processing_ms,
            self.writer_ms,
            rest.max(0.0),
            self.process_ms
        )
    }
}

/// Milliseconds of `d` (0 for `None`).
pub fn ms(d: Option<Duration>) -> f64 {
    d.map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

/// Name (`comm`) and utime + stime ticks from one `/proc/<pid>/task/<tid>/stat` line.
pub fn parse_task_stat(stat: &str) -> Option<(&str, u64)> {
    // The name is in parentheses and may itself contain spaces or ')'.
    let open = stat.find('(')?;
    let close = stat.rfind(')')?;
    let name = stat.get(open + 1..close)?;
    // After ") ": state is field 3; utime and stime are fields 14 and 15.
    let mut f = stat.get(close + 2..)?.split_whitespace().skip(11);
    let utime: u64 = f.next()?.parse().ok()?;
    let stime: u64 = f.next()?.parse().ok()?;
    Some((name, utime + stime))
}

/// `sysconf(_SC_CLK_TCK)`: the kernel's USER_HZ, 100 on every Linux this runs on.
const CLOCK_TICKS_PER_S: f64 = 100.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pool_size_override() {
        assert_eq!(parse_pool_workers("+2", 2), Some(4));
        assert_eq!(parse_pool_workers(" 3 ", 2), Some(3));
        assert_eq!(parse_pool_workers("1", 2), Some(2));
        assert_eq!(parse_pool_workers("x", 2), None);
    }

    #[test]
    fn task_stat_fields() {
        let s = "4242 (irfront-w 1) S 1 2 3 4 5 6 7 8 9 10 250 31 0 0 20 0 4 0";
        assert_eq!(parse_task_stat(s), Some(("irfront-w 1", 281)));
        assert_eq!(parse_task_stat("garbage"), None);
    }

    #[test]
    fn the_writer_priority_lowers_only_its_own_thread() {
        let before = current_nice();
        let inside = std::thread::spawn(|| {
            name_current(c"irfront-test");
            (lower_current_priority(WRITER_NICE), current_nice())
        })
        .join()
        .unwrap();
        assert!(inside.0);
        assert_eq!(inside.1, Some(19));
        assert_eq!(current_nice(), before);
        assert!(current_thread_cpu().is_some());
        let c = ThreadCpu {
            acquisition_ms: 1.0,
            processing_ms: 2.0,
            writer_ms: 3.0,
            process_ms: ms(process_cpu()).max(10.0),
        };
        assert!(
            c.describe()
                .starts_with("cpu ms: acquisition 1, processing 2, writer 3, rest ")
        );
    }
}
