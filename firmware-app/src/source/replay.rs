//! Replaying a flight-data bundle (FORMAT.md §2) frame by frame, at the recorded pace or
//! as fast as the pipeline takes it. A frame that cannot be read — missing, unreadable,
//! malformed — is returned as [`SourceError::CorruptFrame`] naming the file relative to
//! the bundle, and the next call moves on to the following frame.

use std::path::PathBuf;

use irfront_bundle::{Bundle, FrameReader};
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
    /// The same, relative to the bundle (as `frames.csv` names them), for errors.
    shown: Vec<PathBuf>,
    reader: FrameReader,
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
        let shown = bundle
            .frames
            .iter()
            .map(|r| PathBuf::from(&r.file))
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
            shown,
            reader: FrameReader::new(),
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
        let shown = &self.shown[i];
        match self.reader.read_named(&self.paths[i], shown, dst) {
            Ok(()) => Ok(Some(meta)),
            Err(e) => {
                // The error starts with the file's name; say it once.
                let text = e.to_string();
                let prefix = format!("{}: ", shown.display());
                Err(SourceError::CorruptFrame {
                    index: meta.index,
                    path: shown.clone(),
                    reason: text.strip_prefix(&prefix).unwrap_or(&text).to_string(),
                })
            }
        }
    }

    fn is_live(&self) -> bool {
        false
    }
}
