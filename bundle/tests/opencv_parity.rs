//! Frames written by OpenCV (`tests/fixtures/opencv/`, see its README) read back to the
//! counts OpenCV was given: PGM, LZW TIFF and uncompressed TIFF, through every reader.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;

use irfront_bundle::{FrameReader, read_frame, read_frame_into};
use irfront_core::Image;

#[test]
fn opencv_written_frames_read_back() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/opencv");
    let raw = std::fs::read(dir.join("cv.bin")).unwrap();
    let want: Vec<u16> = raw
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    let mut reader = FrameReader::new();
    for f in ["cv.pgm", "cv.tif", "cv_raw.tif"] {
        let img = read_frame(&dir.join(f)).unwrap();
        assert_eq!(img.size(), (53, 37), "{f}");
        assert_eq!(img.as_slice(), &want[..], "{f}");
        let mut dst = Image::new(53, 37, 0u16);
        read_frame_into(&dir.join(f), &mut dst).unwrap();
        assert_eq!(dst, img, "{f}");
        dst.fill(0);
        reader.read_into(&dir.join(f), &mut dst).unwrap();
        assert_eq!(dst, img, "{f}");
    }
}
