//! GigE Vision / USB3 Vision cameras through libaravis (feature `aravis`).
//!
//! Opens a camera by id, sets the region to the rig's sensor size and Mono16 (or Mono14
//! in 16 bits, shifted to nothing: counts stay raw), free-running or triggered
//! (software / hardware line), and streams into a fixed set of driver buffers that are
//! pushed back after each copy (the recycled ring). A lost camera is reported as
//! [`SourceError::Lost`]; [`FrameSource::reconnect`] reopens it (the settings are
//! applied again: a power-cycled camera has forgotten them). Until a reconnect
//! succeeds every frame request fails at once, and the frame clock carries on across
//! the outage (the camera's own timestamps restart with it).

use crate::config::Trigger;
use std::time::Instant;

use aravis::prelude::*;
use aravis::{Buffer, BufferStatus, Camera, PixelFormat, Stream};
use irfront_core::Image;
use irfront_core::pipeline::FrameMeta;

use super::{FrameSource, SourceError};

/// Camera settings.
#[derive(Debug, Clone, PartialEq)]
pub struct AravisOptions {
    /// Device id (`None`: the first camera found).
    pub device_id: Option<String>,
    /// Sensor width, px (the rig's).
    pub width: usize,
    /// Sensor height, px.
    pub height: usize,
    /// Mono16, or Mono14 in 16-bit words.
    pub pixel_format: crate::config::PixelFormat,
    /// Free-running, software or hardware trigger.
    pub trigger: Trigger,
    /// Frame rate, Hz (free-running).
    pub fps: f64,
    /// Driver buffers.
    pub buffers: usize,
}

/// An open Aravis camera.
pub struct AravisSource {
    opts: AravisOptions,
    cam: Camera,
    stream: Stream,
    /// False after a failed reconnect: the old stream is dead.
    connected: bool,
    index: u64,
    /// Camera timestamp of the first frame since (re)connecting.
    t0_ns: Option<u64>,
    /// `t_s` of that first frame.
    t_base_s: f64,
    /// `t_s` and wall-clock time of the latest frame.
    last: Option<(f64, Instant)>,
}

impl std::fmt::Debug for AravisSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AravisSource")
            .field("opts", &self.opts)
            .finish_non_exhaustive()
    }
}

fn lost(what: &str, e: impl std::fmt::Display) -> SourceError {
    SourceError::Lost {
        reason: format!("{what}: {e}"),
    }
}

fn open_camera(o: &AravisOptions) -> Result<(Camera, Stream), SourceError> {
    let cam = Camera::new(o.device_id.as_deref()).map_err(|e| lost("open", e))?;
    cam.set_region(0, 0, o.width as i32, o.height as i32)
        .map_err(|e| lost("region", e))?;
    let fmt = match o.pixel_format {
        crate::config::PixelFormat::Mono14 => PixelFormat::MONO_14,
        crate::config::PixelFormat::Mono16 => PixelFormat::MONO_16,
    };
    cam.set_pixel_format(fmt)
        .map_err(|e| lost("pixel format", e))?;
    match o.trigger {
        Trigger::Software => cam
            .set_trigger("Software")
            .map_err(|e| lost("trigger", e))?,
        Trigger::Hardware => cam.set_trigger("Line1").map_err(|e| lost("trigger", e))?,
        Trigger::Free => cam
            .set_frame_rate(o.fps)
            .map_err(|e| lost("frame rate", e))?,
    }
    let payload = cam.payload().map_err(|e| lost("payload", e))? as usize;
    let stream = cam.create_stream().map_err(|e| lost("stream", e))?;
    for _ in 0..o.buffers.max(2) {
        stream.push_buffer(Buffer::new_allocate(payload));
    }
    cam.start_acquisition().map_err(|e| lost("start", e))?;
    Ok((cam, stream))
}

impl AravisSource {
    /// Opens and starts the camera.
    pub fn open(opts: AravisOptions) -> Result<Self, SourceError> {
        let (cam, stream) = open_camera(&opts).map_err(|e| SourceError::Fatal {
            what: format!("aravis camera {:?}", opts.device_id),
            reason: e.to_string(),
        })?;
        Ok(Self {
            opts,
            cam,
            stream,
            connected: true,
            index: 0,
            t0_ns: None,
            t_base_s: 0.0,
            last: None,
        })
    }
}

impl FrameSource for AravisSource {
    fn size(&self) -> (usize, usize) {
        (self.opts.width, self.opts.height)
    }

    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        if !self.connected {
            return Err(lost("camera", "not reconnected yet"));
        }
        if self.opts.trigger == Trigger::Software {
            self.cam
                .software_trigger()
                .map_err(|e| lost("software trigger", e))?;
        }
        let Some(buf) = self.stream.timeout_pop_buffer(2_000_000) else {
            return Err(lost("stream", "no buffer within 2 s"));
        };
        let index = self.index;
        self.index += 1;
        let ok = buf.status() == BufferStatus::Success;
        let ts = buf.timestamp();
        let (ptr, len) = buf.data();
        let need = dst.width() * dst.height() * 2;
        let copied = ok && len >= need && !ptr.is_null();
        if copied {
            // SAFETY: `ptr` points to the buffer's `len` bytes, owned by `buf`, which
            // is alive (and not pushed back to the stream) for the whole block; the
            // bytes are only read.
            #[allow(unsafe_code)]
            let bytes = unsafe { std::slice::from_raw_parts(ptr as *const u8, len) };
            for (d, s) in dst.as_mut_slice().iter_mut().zip(bytes.chunks_exact(2)) {
                *d = u16::from_le_bytes([s[0], s[1]]);
            }
        }
        self.stream.push_buffer(buf);
        if !copied {
            return Err(SourceError::CorruptFrame {
                index,
                path: "aravis".into(),
                reason: format!("buffer incomplete ({len} of {need} bytes)"),
            });
        }
        let t0 = match self.t0_ns {
            Some(t0) => t0,
            None => {
                // First frame since (re)connecting: continue the clock from the last
                // frame before the outage, plus the outage's wall time.
                self.t_base_s = self
                    .last
                    .map_or(0.0, |(t, at)| t + at.elapsed().as_secs_f64());
                self.t0_ns = Some(ts);
                ts
            }
        };
        let t_s = self.t_base_s + ts.saturating_sub(t0) as f64 * 1e-9;
        self.last = Some((t_s, Instant::now()));
        Ok(Some(FrameMeta {
            index,
            t_s,
            burst: 0,
            freestream_c: f64::NAN,
        }))
    }

    fn is_live(&self) -> bool {
        true
    }

    fn reconnect(&mut self) -> Result<(), SourceError> {
        if self.connected {
            let _ = self.cam.stop_acquisition();
        }
        self.connected = false;
        let (cam, stream) = open_camera(&self.opts)?;
        self.cam = cam;
        self.stream = stream;
        self.connected = true;
        self.t0_ns = None;
        Ok(())
    }
}
