//! Replaying a flight-data bundle (FORMAT.md §2) frame by frame, at the recorded pace or
//! as fast as the pipeline takes it. A frame that cannot be read is returned as
//! [`SourceError::CorruptFrame`] and the next call moves on to the following frame.

use std::path::PathBuf;

use irfront_bundle::Bundle;
use irfront_core::Image;
use irfront_core::pipeline::FrameMeta;

use super::pace::{Pace, Pacer};
use super::{FrameSource, SourceError};

/// Frames of an opened bundle, in `frames.csv` order.
#[derive(Debug)]
pub struct ReplaySource {
    size: (usize, usize),
    /// Absolute frame paths, built once (no path allocation per frame).
    paths: Vec<PathBuf>,
    meta: Vec<FrameMeta>,
    next: usize,
    pacer: Pacer,
}

impl ReplaySource {
    /// A source over every frame of `bundle`.
    pub fn new(bundle: &Bundle, pace: Pace) -> Self {
        let paths = (0..bundle.frames.len())
            .map(|i| bundle.frame_path(i))
            .collect();
        let meta = bundle
            .frames
            .iter()
            .enumerate()
            .map(|(i, r)| FrameMeta {
                index: i as u64,
                t_s: r.t_s,
                burst: r.burst,
                freestream_c: r.freestream_c,
            })
            .collect();
        Self {
            size: (bundle.rig.camera.width, bundle.rig.camera.height),
            paths,
            meta,
            next: 0,
            pacer: Pacer::new(pace),
        }
    }

    /// Number of frames in the bundle.
    pub fn len(&self) -> usize {
        self.meta.len()
    }

    /// True for a bundle without frames.
    pub fn is_empty(&self) -> bool {
        self.meta.is_empty()
    }
}

impl FrameSource for ReplaySource {
    fn size(&self) -> (usize, usize) {
        self.size
    }

    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        let i = self.next;
        let Some(&meta) = self.meta.get(i) else {
            return Ok(None);
        };
        self.next += 1;
        self.pacer.wait_for(meta.t_s);
        match irfront_bundle::read_frame_into(&self.paths[i], dst) {
            Ok(()) => Ok(Some(meta)),
            Err(e) => Err(SourceError::CorruptFrame {
                index: meta.index,
                path: self.paths[i].clone(),
                reason: e.to_string(),
            }),
        }
    }

    fn is_live(&self) -> bool {
        false
    }
}
