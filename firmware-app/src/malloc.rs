//! The C allocator's tuning for the memory budget of docs/memory.md.
//!
//! glibc serves a block of at least `M_MMAP_THRESHOLD` bytes (128 KiB at start) by a
//! fresh `mmap` and returns it to the system at `free`. Its threshold is dynamic: each
//! `free` of such a block raises it to that block's size (up to 32 MiB). The
//! calibration fit frees plate-sized f64 vectors (8 MiB at 1024²), after which every
//! later image plane (2–5 MiB) comes from the heap instead: recycled heap pages are
//! resident before they are written, and freed burst-phase buffers stay resident as
//! fragmentation. Pinned at 1 MiB, `irfront replay` at the rig's sizes peaked
//! 7.1 MiB lower (docs/memory.md); the frame loop allocates nothing, so its speed
//! does not change.

/// The mmap threshold set by [`pin_mmap_threshold`], bytes.
pub const MMAP_THRESHOLD_BYTES: usize = 1 << 20;

/// Fixes glibc's mmap threshold at [`MMAP_THRESHOLD_BYTES`] (which also switches its
/// dynamic adjustment off). Call first thing in `main`. Returns whether it was set
/// (`false` on a C library other than glibc, where nothing is done).
#[allow(unsafe_code)]
pub fn pin_mmap_threshold() -> bool {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        // SAFETY: `mallopt` takes two plain integers and only changes glibc's malloc
        // parameters under glibc's own arena lock (thread-safe); it reads or writes no
        // memory owned by Rust code, and `M_MMAP_THRESHOLD` with a value below the
        // 32 MiB maximum is a documented, valid request. No invariant of ours is at
        // stake: later allocations keep their contract whichever way they are served.
        let r =
            unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES as libc::c_int) };
        r == 1
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_is_set_on_glibc() {
        let set = pin_mmap_threshold();
        assert_eq!(set, cfg!(all(target_os = "linux", target_env = "gnu")));
    }
}
