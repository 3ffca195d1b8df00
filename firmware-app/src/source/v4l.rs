//! UVC Y16 cameras through V4L2 (feature `v4l`): the [`UvcDevice`] implementation over
//! the `v4l` crate's memory-mapped stream. Format negotiation, unpacking and buffer
//! accounting live in [`super::uvc`] and are unit-tested there; this file is the thin
//! device layer (no `/dev/video*` exists on the build machines, so it is only built).

use std::path::Path;

use v4l::buffer::Type;
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

use super::SourceError;
use super::uvc::{Dequeued, FourCc, Negotiated, UvcDevice, UvcSource};

fn fatal(what: &str, e: impl std::fmt::Display) -> SourceError {
    SourceError::Fatal {
        what: format!("v4l {what}"),
        reason: e.to_string(),
    }
}

/// A V4L2 capture device with a memory-mapped stream. The v4l stream re-queues a
/// buffer when the next one is dequeued, so the frame is copied once into `last`
/// (preallocated at negotiation) and [`UvcDevice::queue`] is a no-op.
pub struct V4lDevice {
    dev: Device,
    stream: Option<Stream<'static>>,
    last: Vec<u8>,
    seq: u64,
}

impl std::fmt::Debug for V4lDevice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("V4lDevice").finish_non_exhaustive()
    }
}

impl UvcDevice for V4lDevice {
    fn offered(&mut self) -> Result<Vec<FourCc>, SourceError> {
        let f = self.dev.enum_formats().map_err(|e| fatal("formats", e))?;
        Ok(f.iter().map(|d| FourCc(d.fourcc.repr)).collect())
    }

    fn set_format(
        &mut self,
        fourcc: FourCc,
        width: usize,
        height: usize,
    ) -> Result<Negotiated, SourceError> {
        let mut fmt = self.dev.format().map_err(|e| fatal("format", e))?;
        fmt.width = width as u32;
        fmt.height = height as u32;
        fmt.fourcc = FourCC::new(&fourcc.0);
        let got = self
            .dev
            .set_format(&fmt)
            .map_err(|e| fatal("set format", e))?;
        self.last = vec![0; got.size as usize];
        let stream = Stream::with_buffers(&self.dev, Type::VideoCapture, 4)
            .map_err(|e| fatal("stream", e))?;
        self.stream = Some(stream);
        Ok(Negotiated {
            fourcc: FourCc(got.fourcc.repr),
            width: got.width as usize,
            height: got.height as usize,
            stride: got.stride as usize,
        })
    }

    fn dequeue(&mut self) -> Result<Dequeued, SourceError> {
        let stream = self
            .stream
            .as_mut()
            .ok_or_else(|| fatal("stream", "not started"))?;
        let (buf, meta) = stream.next().map_err(|e| SourceError::Lost {
            reason: format!("v4l dequeue: {e}"),
        })?;
        let n = buf.len().min(self.last.len()).min(meta.bytesused as usize);
        self.last[..n].copy_from_slice(&buf[..n]);
        self.seq += 1;
        Ok(Dequeued {
            index: 0,
            bytes_used: n,
            sequence: u64::from(meta.sequence),
            t_s: meta.timestamp.sec as f64 + meta.timestamp.usec as f64 * 1e-6,
        })
    }

    fn buffer(&self, _index: usize) -> &[u8] {
        &self.last
    }

    fn queue(&mut self, _index: usize) -> Result<(), SourceError> {
        Ok(())
    }
}

/// Opens `device` and negotiates Y16 at `width × height`.
pub fn open(
    device: &Path,
    width: usize,
    height: usize,
    shift: u32,
) -> Result<UvcSource<V4lDevice>, SourceError> {
    let dev = Device::with_path(device).map_err(|e| fatal("open", e))?;
    UvcSource::new(
        V4lDevice {
            dev,
            stream: None,
            last: Vec::new(),
            seq: 0,
        },
        width,
        height,
        shift,
    )
}
