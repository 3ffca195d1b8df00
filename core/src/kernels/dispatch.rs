//! Run-time choice of the instruction set the kernels' fast paths are compiled for.
//!
//! Every fast path is one body of safe, portable Rust (`#[inline(always)]`), compiled
//! more than once: as the target's baseline (SSE2 on x86_64, NEON on aarch64) and, on
//! x86_64, again inside `#[target_feature(enable = "avx2,fma")]` and
//! `#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]` wrappers, so LLVM
//! vectorises the same code on 8 or 16 f32 lanes. No intrinsics: the copies compute
//! the same operations in the same order. Rust never contracts `a * b + c` into an FMA
//! by itself, so enabling FMA changes no result bit: the copies are bit-identical
//! (tested per kernel against its scalar reference).
//!
//! The instruction set is chosen once per process ([`Isa::detect`]: the best this CPU
//! runs, or the `IRFRONT_ISA` environment variable's choice — `scalar`, `sse2`,
//! `avx2`, `avx512`, `neon` — if the CPU runs that one), stored as a [`Detected`] in the
//! stages that have fast paths ([`crate::resample::Lanczos`],
//! [`crate::resample::GridMap`]; the median's free functions use [`Isa::detect`]) and
//! forcible in tests and benches (`set_isa`, [`super::median::median3_with`]), as
//! fast_image_resize's `CpuExtensions` are.
//!
//! `Scalar`, `Sse2` and `Neon` all run the baseline copy: on x86_64 SSE2 is part of the
//! baseline, on aarch64 NEON is, and Rust cannot switch a baseline feature off inside
//! one function. `Scalar` is the name of that copy on any other architecture.

use std::sync::OnceLock;

use crate::CoreError;

/// An instruction set a fast path can be compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Isa {
    /// The portable code at the target's baseline (every CPU).
    Scalar,
    /// x86_64 baseline: 4 f32 lanes (the same copy as `Scalar` there).
    Sse2,
    /// x86_64 with AVX2 and FMA: 8 f32 lanes.
    Avx2,
    /// x86_64 with AVX-512 F and BW (and AVX2, FMA): 16 f32 lanes.
    Avx512,
    /// aarch64 baseline: 4 f32 lanes (the same copy as `Scalar` there).
    Neon,
}

/// An [`Isa`] that this CPU has been checked to run. Only [`Isa::check`] makes one, so
/// holding a `Detected` is the proof the `unsafe` calls of the `target_feature`
/// copies rely on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Detected(Isa);

impl Detected {
    /// The instruction set.
    #[inline]
    pub fn isa(self) -> Isa {
        self.0
    }
}

impl Default for Detected {
    /// The process-wide choice, [`Isa::detect`].
    fn default() -> Self {
        Isa::detect()
    }
}

impl Isa {
    /// Every instruction set, slowest first.
    pub const ALL: [Isa; 5] = [Isa::Scalar, Isa::Sse2, Isa::Neon, Isa::Avx2, Isa::Avx512];

    /// The lower-case name (`IRFRONT_ISA`'s spelling).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Scalar => "scalar",
            Isa::Sse2 => "sse2",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
            Isa::Neon => "neon",
        }
    }

    /// The instruction set named `s` (case-insensitive), if any.
    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|i| i.name().eq_ignore_ascii_case(s.trim()))
    }

    /// Whether this CPU runs this instruction set's copy of the code.
    pub fn is_available(self) -> bool {
        match self {
            Isa::Scalar => true,
            Isa::Sse2 => cfg!(target_arch = "x86_64"),
            Isa::Neon => cfg!(target_arch = "aarch64"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                Isa::Avx2.is_available()
                    && std::is_x86_feature_detected!("avx512f")
                    && std::is_x86_feature_detected!("avx512bw")
            }
            #[cfg(not(target_arch = "x86_64"))]
            Isa::Avx2 | Isa::Avx512 => false,
        }
    }

    /// This instruction set as a [`Detected`] if this CPU runs it.
    pub fn check(self) -> Option<Detected> {
        self.is_available().then_some(Detected(self))
    }

    /// [`Self::check`], as the stages' `set_isa` report it.
    pub fn require(self) -> Result<Detected, CoreError> {
        self.check().ok_or(CoreError::InvalidParameter {
            name: "isa",
            value: self as u8 as f64,
            reason: "instruction set not available on this CPU",
        })
    }

    /// The fastest instruction set this CPU runs (no override).
    pub fn best() -> Detected {
        let isa = Self::ALL
            .into_iter()
            .rev()
            .find(|i| i.is_available())
            .unwrap_or(Isa::Scalar);
        Detected(isa)
    }

    /// Every instruction set this CPU runs, slowest first (for tests and benches).
    pub fn available() -> impl Iterator<Item = Detected> {
        Self::ALL.into_iter().filter_map(Isa::check)
    }

    /// The process-wide choice, made once: `IRFRONT_ISA` if set to an instruction set
    /// this CPU runs, else [`Self::best`].
    pub fn detect() -> Detected {
        static CHOSEN: OnceLock<Detected> = OnceLock::new();
        *CHOSEN.get_or_init(|| {
            std::env::var("IRFRONT_ISA")
                .ok()
                .and_then(|s| Isa::from_name(&s))
                .and_then(Isa::check)
                .unwrap_or_else(Isa::best)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_scalar_is_always_there() {
        for isa in Isa::ALL {
            assert_eq!(Isa::from_name(isa.name()), Some(isa));
        }
        assert_eq!(Isa::from_name(" AVX2 "), Some(Isa::Avx2));
        assert_eq!(Isa::from_name("mmx"), None);
        assert!(Isa::Scalar.is_available());
        assert!(Isa::available().any(|d| d.isa() == Isa::Scalar));
        assert!(Isa::detect().isa().is_available());
        assert!(Isa::best().isa().is_available());
    }

    #[test]
    fn unavailable_isa_is_refused() {
        #[cfg(target_arch = "x86_64")]
        assert!(Isa::Neon.require().is_err());
        #[cfg(target_arch = "aarch64")]
        assert!(Isa::Avx2.require().is_err());
        assert!(Isa::Scalar.require().is_ok());
    }

    /// On x86_64 the best is AVX-512 when the CPU has it (this dev machine does).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn best_follows_cpu_features() {
        let best = Isa::best().isa();
        if Isa::Avx512.is_available() {
            assert_eq!(best, Isa::Avx512);
        } else if Isa::Avx2.is_available() {
            assert_eq!(best, Isa::Avx2);
        } else {
            assert_eq!(best, Isa::Sse2);
        }
    }
}
