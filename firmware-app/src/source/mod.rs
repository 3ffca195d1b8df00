//! Frame sources: one trait, [`FrameSource`], that fills a caller-owned slot.
//!
//! A source never allocates per frame: the runtime hands it a preallocated
//! `Image<u16>` of the rig's sensor size and the source writes the raw counts into it.

pub mod pace;
pub mod pattern;
pub mod replay;
#[cfg(feature = "sim")]
pub mod sim;
pub mod uvc;

#[cfg(feature = "aravis")]
pub mod aravis;
#[cfg(feature = "v4l")]
pub mod v4l;

use std::path::PathBuf;

use irfront_core::Image;
use irfront_core::pipeline::FrameMeta;
use thiserror::Error;

/// Why a source could not deliver a frame.
#[derive(Debug, Error)]
pub enum SourceError {
    /// One frame is unreadable; the source moves on to the next one.
    #[error("frame {index} ({path}): {reason}")]
    CorruptFrame {
        /// The frame's index.
        index: u64,
        /// Its file (or device).
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The camera went away; the runtime retries with backoff.
    #[error("camera lost: {reason}")]
    Lost {
        /// Why.
        reason: String,
    },
    /// The source cannot go on.
    #[error("{what}: {reason}")]
    Fatal {
        /// What failed.
        what: String,
        /// Why.
        reason: String,
    },
}

impl SourceError {
    /// True when the runtime should count the error and carry on.
    pub fn is_recoverable(&self) -> bool {
        !matches!(self, Self::Fatal { .. })
    }
}

/// A camera, a bundle or a simulator delivering raw 16-bit frames.
pub trait FrameSource: Send {
    /// Sensor size `(width, height)`; every `dst` handed to [`Self::next_frame`] has it.
    fn size(&self) -> (usize, usize);

    /// Fills `dst` with the next frame and returns its metadata; `Ok(None)` at the end of
    /// a finite source. Must not allocate on success.
    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError>;

    /// True for a live camera: when the ring is full its newest frame is dropped.
    /// False for files and the fast simulator: the runtime waits for a free slot.
    fn is_live(&self) -> bool;

    /// Tries to get the camera back after [`SourceError::Lost`]. The default does nothing.
    fn reconnect(&mut self) -> Result<(), SourceError> {
        Ok(())
    }
}
