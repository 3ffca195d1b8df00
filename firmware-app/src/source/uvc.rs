//! The device-independent half of the UVC (V4L2) source: format negotiation, Y16
//! unpacking and buffer recycling, behind the [`UvcDevice`] trait so that a unit test can
//! drive it without a `/dev/video*` (the real device is `source::v4l`, feature `v4l`).

use irfront_core::Image;
use irfront_core::pipeline::FrameMeta;

use super::{FrameSource, SourceError};

/// A V4L2 pixel format code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FourCc(pub [u8; 4]);

impl FourCc {
    /// `Y16 `: 16-bit little-endian greyscale (UVC thermal cameras).
    pub const Y16: Self = Self(*b"Y16 ");
    /// `YUYV`: what a camera offers when it has no Y16 mode (refused).
    pub const YUYV: Self = Self(*b"YUYV");
}

/// The format a device agreed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Negotiated {
    /// Pixel format.
    pub fourcc: FourCc,
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Bytes per row (≥ 2·width).
    pub stride: usize,
}

/// One dequeued capture buffer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dequeued {
    /// Index of the driver buffer (handed back with [`UvcDevice::queue`]).
    pub index: usize,
    /// Bytes the driver filled.
    pub bytes_used: usize,
    /// Driver sequence number.
    pub sequence: u64,
    /// Capture time, s.
    pub t_s: f64,
}

/// What the runtime needs from a V4L2 capture device.
pub trait UvcDevice: Send {
    /// Pixel formats the device offers at the requested size.
    fn offered(&mut self) -> Result<Vec<FourCc>, SourceError>;
    /// Requests a format; the device answers with what it actually set.
    fn set_format(
        &mut self,
        fourcc: FourCc,
        width: usize,
        height: usize,
    ) -> Result<Negotiated, SourceError>;
    /// Waits for the next filled buffer.
    fn dequeue(&mut self) -> Result<Dequeued, SourceError>;
    /// The bytes of driver buffer `index`.
    fn buffer(&self, index: usize) -> &[u8];
    /// Hands buffer `index` back to the driver.
    fn queue(&mut self, index: usize) -> Result<(), SourceError>;
}

/// Picks Y16 at exactly the rig's size or refuses with the reason.
pub fn negotiate<D: UvcDevice>(
    dev: &mut D,
    width: usize,
    height: usize,
) -> Result<Negotiated, SourceError> {
    let offered = dev.offered()?;
    if !offered.contains(&FourCc::Y16) {
        return Err(SourceError::Fatal {
            what: "v4l format".into(),
            reason: format!(
                "device offers no Y16 mode (offers {:?})",
                offered
                    .iter()
                    .map(|f| String::from_utf8_lossy(&f.0).into_owned())
                    .collect::<Vec<_>>()
            ),
        });
    }
    let n = dev.set_format(FourCc::Y16, width, height)?;
    if n.fourcc != FourCc::Y16 || n.width != width || n.height != height || n.stride < 2 * width {
        return Err(SourceError::Fatal {
            what: "v4l format".into(),
            reason: format!(
                "asked Y16 {width}x{height}, device set {}x{} stride {} {:?}",
                n.width,
                n.height,
                n.stride,
                String::from_utf8_lossy(&n.fourcc.0)
            ),
        });
    }
    Ok(n)
}

/// Unpacks a Y16 buffer (little-endian u16 rows of `stride` bytes) into `dst`, shifting
/// each sample right by `shift` bits (0 for 16-bit, e.g. 2 for a sensor that puts 14 bits
/// in the top of the word).
pub fn unpack_y16(src: &[u8], stride: usize, shift: u32, dst: &mut Image<u16>) -> bool {
    let (w, h) = dst.size();
    if stride < 2 * w || src.len() < stride * (h - 1) + 2 * w {
        return false;
    }
    for y in 0..h {
        let row = &src[y * stride..y * stride + 2 * w];
        for (d, s) in dst.row_mut(y).iter_mut().zip(row.chunks_exact(2)) {
            *d = u16::from_le_bytes([s[0], s[1]]) >> shift;
        }
    }
    true
}

/// A UVC Y16 camera as a frame source.
#[derive(Debug)]
pub struct UvcSource<D: UvcDevice> {
    dev: D,
    fmt: Negotiated,
    shift: u32,
    index: u64,
    burst: i64,
    freestream_c: f64,
}

impl<D: UvcDevice> UvcSource<D> {
    /// Negotiates Y16 at `width × height` on `dev`.
    pub fn new(mut dev: D, width: usize, height: usize, shift: u32) -> Result<Self, SourceError> {
        let fmt = negotiate(&mut dev, width, height)?;
        Ok(Self {
            dev,
            fmt,
            shift,
            index: 0,
            burst: 0,
            freestream_c: f64::NAN,
        })
    }

    /// The negotiated format.
    pub fn format(&self) -> Negotiated {
        self.fmt
    }
}

impl<D: UvcDevice> FrameSource for UvcSource<D> {
    fn size(&self) -> (usize, usize) {
        (self.fmt.width, self.fmt.height)
    }

    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        let d = self.dev.dequeue()?;
        let ok = {
            let buf = self.dev.buffer(d.index);
            let used = &buf[..d.bytes_used.min(buf.len())];
            unpack_y16(used, self.fmt.stride, self.shift, dst)
        };
        // The buffer goes back to the driver whatever its content: the ring never leaks.
        self.dev.queue(d.index)?;
        let index = self.index;
        self.index += 1;
        if !ok {
            return Err(SourceError::CorruptFrame {
                index,
                path: "v4l".into(),
                reason: format!("short Y16 buffer: {} bytes", d.bytes_used),
            });
        }
        Ok(Some(FrameMeta {
            index,
            t_s: d.t_s,
            burst: self.burst,
            freestream_c: self.freestream_c,
        }))
    }

    fn is_live(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fake driver with `n` buffers; frames are `frame_no + x + y` in 16 bits.
    #[derive(Debug)]
    struct Fake {
        offers: Vec<FourCc>,
        bufs: Vec<Vec<u8>>,
        queued: Vec<bool>,
        next: usize,
        seq: u64,
        w: usize,
        h: usize,
        stride: usize,
        short_every: Option<u64>,
    }

    impl Fake {
        fn new(offers: Vec<FourCc>, nbuf: usize) -> Self {
            Self {
                offers,
                bufs: vec![Vec::new(); nbuf],
                queued: vec![true; nbuf],
                next: 0,
                seq: 0,
                w: 0,
                h: 0,
                stride: 0,
                short_every: None,
            }
        }
    }

    impl UvcDevice for Fake {
        fn offered(&mut self) -> Result<Vec<FourCc>, SourceError> {
            Ok(self.offers.clone())
        }
        fn set_format(
            &mut self,
            fourcc: FourCc,
            width: usize,
            height: usize,
        ) -> Result<Negotiated, SourceError> {
            self.w = width;
            self.h = height;
            self.stride = 2 * width + 8; // padded rows
            for b in &mut self.bufs {
                *b = vec![0; self.stride * height];
            }
            Ok(Negotiated {
                fourcc,
                width,
                height,
                stride: self.stride,
            })
        }
        fn dequeue(&mut self) -> Result<Dequeued, SourceError> {
            let i = self.next % self.bufs.len();
            assert!(self.queued[i], "driver buffer {i} was never handed back");
            self.queued[i] = false;
            self.next += 1;
            let s = self.seq;
            self.seq += 1;
            for y in 0..self.h {
                for x in 0..self.w {
                    let v = (s as usize + x + y) as u16;
                    let o = y * self.stride + 2 * x;
                    self.bufs[i][o..o + 2].copy_from_slice(&v.to_le_bytes());
                }
            }
            let short = self.short_every.is_some_and(|k| s % k == k - 1);
            Ok(Dequeued {
                index: i,
                bytes_used: if short { 10 } else { self.stride * self.h },
                sequence: s,
                t_s: s as f64 / 30.0,
            })
        }
        fn buffer(&self, index: usize) -> &[u8] {
            &self.bufs[index]
        }
        fn queue(&mut self, index: usize) -> Result<(), SourceError> {
            self.queued[index] = true;
            Ok(())
        }
    }

    #[test]
    fn refuses_a_camera_without_y16() {
        let e = UvcSource::new(Fake::new(vec![FourCc::YUYV], 2), 8, 4, 0).unwrap_err();
        assert!(e.to_string().contains("no Y16"), "{e}");
    }

    #[test]
    fn unpacks_y16_with_padding_and_recycles_buffers() {
        let mut src =
            UvcSource::new(Fake::new(vec![FourCc::YUYV, FourCc::Y16], 3), 8, 4, 0).unwrap();
        let mut im = Image::new(8, 4, 0u16);
        for k in 0..10u64 {
            let m = src.next_frame(&mut im).unwrap().unwrap();
            assert_eq!(m.index, k);
            assert_eq!(im.get(3, 2), (k + 5) as u16);
        }
    }

    #[test]
    fn short_buffer_is_a_corrupt_frame_and_is_recycled() {
        let mut fake = Fake::new(vec![FourCc::Y16], 2);
        fake.short_every = Some(3);
        let mut src = UvcSource::new(fake, 8, 4, 0).unwrap();
        let mut im = Image::new(8, 4, 0u16);
        let mut corrupt = 0;
        for _ in 0..9 {
            match src.next_frame(&mut im) {
                Ok(Some(_)) => {}
                Err(SourceError::CorruptFrame { .. }) => corrupt += 1,
                other => panic!("{other:?}"),
            }
        }
        assert_eq!(corrupt, 3);
    }

    #[test]
    fn fourteen_bit_shift() {
        let mut im = Image::new(2, 1, 0u16);
        let src = [0xFC, 0xFF, 0x04, 0x00];
        assert!(unpack_y16(&src, 4, 2, &mut im));
        assert_eq!(im.as_slice(), &[0x3FFF, 1]);
        assert!(!unpack_y16(&src[..3], 4, 0, &mut im));
    }
}
