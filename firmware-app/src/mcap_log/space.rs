//! Free space on the log's file system, and the low-water policy built on it.
//!
//! Below the low-water mark the MCAP sink stops writing images (burst averages,
//! super-resolved averages, human-readable images) and keeps writing the compact
//! records (fronts, poses, burst summaries, diagnostics, log lines), so a card filled
//! by images still holds every burst summary of the flight.

use std::io;
use std::os::fd::AsFd;
use std::path::Path;

/// Bytes available to an unprivileged writer on the file system holding `fd`.
pub fn free_bytes_fd(fd: impl AsFd) -> io::Result<u64> {
    let s = rustix::fs::fstatvfs(fd)?;
    Ok(s.f_bavail.saturating_mul(s.f_frsize))
}

/// Bytes available to an unprivileged writer on the file system holding `path`.
pub fn free_bytes(path: &Path) -> io::Result<u64> {
    let s = rustix::fs::statvfs(path)?;
    Ok(s.f_bavail.saturating_mul(s.f_frsize))
}

/// A closed log reopens once at least this much is free (or the low-water mark, if
/// lower): enough for a new file's schemas, metadata and a few chunks of records.
pub const REOPEN_FREE_BYTES: u64 = 1 << 20;

/// The low-water policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpacePolicy {
    /// Images are written only while this much stays free after them; 0 = always.
    pub low_water_bytes: u64,
}

impl SpacePolicy {
    /// True when an image of `image_bytes` may be written with `free` bytes free and
    /// `pending` bytes not yet on disk. Once images are off (`off`), they come back only
    /// when twice the low-water mark stays free, so a large image skipped and a small
    /// one written do not switch them off and on burst after burst.
    pub fn image_fits(&self, free: u64, pending: u64, image_bytes: u64, off: bool) -> bool {
        let mark = if off {
            self.low_water_bytes.saturating_mul(2)
        } else {
            self.low_water_bytes
        };
        self.low_water_bytes == 0
            || free.saturating_sub(pending) >= mark.saturating_add(image_bytes)
    }

    /// True when a closed log may be reopened with `free` bytes free.
    pub fn may_reopen(&self, free: u64) -> bool {
        free >= self.low_water_bytes.clamp(64 << 10, REOPEN_FREE_BYTES)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_stop_below_the_low_water_mark() {
        let p = SpacePolicy {
            low_water_bytes: 1 << 20,
        };
        assert!(p.image_fits(3 << 20, 0, 1 << 20, false));
        assert!(!p.image_fits(3 << 20, 1 << 20, (1 << 20) + 1, false));
        assert!(!p.image_fits(1 << 20, 0, 1, false));
        // Hysteresis: once off, twice the mark must stay free.
        assert!(!p.image_fits((3 << 20) - 1, 0, 1 << 20, true));
        assert!(p.image_fits(3 << 20, 0, 1 << 20, false));
        assert!(p.image_fits(3 << 20, 0, 1 << 20, true));
        assert!(p.image_fits((2 << 20) + 1, 0, 1 << 20, false));
        let none = SpacePolicy { low_water_bytes: 0 };
        assert!(none.image_fits(0, 5, 100, true));
    }

    #[test]
    fn reopen_threshold() {
        let p = SpacePolicy {
            low_water_bytes: 64 << 20,
        };
        assert!(!p.may_reopen((1 << 20) - 1));
        assert!(p.may_reopen(1 << 20));
        let small = SpacePolicy {
            low_water_bytes: 100 << 10,
        };
        assert!(small.may_reopen(100 << 10));
        assert!(!small.may_reopen(99 << 10));
    }

    #[test]
    fn free_space_of_this_directory() {
        let d = std::env::temp_dir();
        let a = free_bytes(&d).unwrap();
        let f = std::fs::File::open(&d).unwrap();
        let b = free_bytes_fd(&f).unwrap();
        // Same file system, read twice: close (other writers may run meanwhile).
        assert!(a.abs_diff(b) < 1 << 30, "{a} vs {b}");
    }
}
