//! What machine a run was on: CPU model, SIMD level, cores and load, for the table's
//! header (a ratio is only worth quoting with these beside it).

use serde::Serialize;

/// The machine, as far as this process can see it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    /// `model name` (x86) or `CPU part`/`Hardware` (ARM) from `/proc/cpuinfo`.
    pub cpu_model: String,
    /// Widest SIMD the CPU reports: `AVX-512`, `AVX2`, `SSE4.2`, `NEON`, or `scalar`.
    pub simd: &'static str,
    /// Logical CPUs this process may run on.
    pub cores: usize,
}

impl Machine {
    /// Reads `/proc/cpuinfo` and the process's CPU affinity.
    pub fn detect() -> Self {
        let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
        Self {
            cpu_model: cpu_model(&info),
            simd: simd_level(),
            cores: std::thread::available_parallelism().map_or(0, |n| n.get()),
        }
    }
}

fn cpu_model(info: &str) -> String {
    for key in ["model name", "Hardware", "CPU part"] {
        if let Some(v) = info
            .lines()
            .filter_map(|l| l.split_once(':'))
            .find(|(k, _)| k.trim() == key)
            .map(|(_, v)| v.trim().to_owned())
        {
            return v;
        }
    }
    std::env::consts::ARCH.to_owned()
}

#[cfg(target_arch = "x86_64")]
fn simd_level() -> &'static str {
    if std::arch::is_x86_feature_detected!("avx512f") {
        "AVX-512"
    } else if std::arch::is_x86_feature_detected!("avx2") {
        "AVX2"
    } else if std::arch::is_x86_feature_detected!("sse4.2") {
        "SSE4.2"
    } else {
        "scalar"
    }
}

#[cfg(target_arch = "aarch64")]
fn simd_level() -> &'static str {
    if std::arch::is_aarch64_feature_detected!("neon") {
        "NEON"
    } else {
        "scalar"
    }
}

#[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
fn simd_level() -> &'static str {
    "scalar"
}

/// `/proc/loadavg` (empty where unavailable).
pub fn loadavg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.trim().to_owned())
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cpu_model_from_cpuinfo() {
        let x86 = "processor\t: 0\nmodel name\t: AMD EPYC 9B14\nflags\t: avx2\n";
        assert_eq!(cpu_model(x86), "AMD EPYC 9B14");
        let arm = "processor\t: 0\nCPU part\t: 0xd0c\n";
        assert_eq!(cpu_model(arm), "0xd0c");
        assert!(!Machine::detect().simd.is_empty());
    }
}
