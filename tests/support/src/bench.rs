//! Timing helpers for the plain-binary benches (criterion is not a dependency).

/// On-CPU time of the calling thread, ns, from Linux's `/proc/thread-self/schedstat`
/// (0 where that file does not exist). On a loaded shared machine this is the fair
/// single-thread figure: unlike wall time it does not grow when the thread is
/// preempted. Differences of two calls bracket the work between them.
pub fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_cpu_time_advances_with_work() {
        let t0 = thread_cpu_ns();
        let mut x = 0u64;
        for i in 0..20_000_000u64 {
            x = std::hint::black_box(x.wrapping_add(i));
        }
        let t1 = thread_cpu_ns();
        if cfg!(target_os = "linux") {
            assert!(t1 > t0, "{t0} {t1}");
        }
    }
}
