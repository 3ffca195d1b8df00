//! Property tests (hand-rolled, seeded by irfront-testkit's SplitMix64): every writer's
//! output reads back to the same value for many random inputs, and no random corruption
//! of a valid file makes a reader panic.

use std::path::Path;

use irfront_core::Image;
use irfront_core::rig::SurfaceSpec;
use irfront_testkit::rng::{Generator, SplitMix64};

use crate::frames_csv::{FrameRow, frames_csv_text, parse_frames_csv};
use crate::pgm::{decode_pgm16_into, encode_pgm16};
use crate::plates_csv::{PlateRow, parse_plates_csv, plates_csv_text};
use crate::rig_toml::{parse_rig, rig_to_toml, tests::example_rig};
use crate::tiff::{decode_tiff16_into, encode_tiff16};

/// Any finite f64, from a random bit pattern (subnormals, huge exponents, -0.0 included).
fn any_finite(rng: &mut SplitMix64) -> f64 {
    loop {
        let v = f64::from_bits(rng.next_u64());
        if v.is_finite() {
            return v;
        }
    }
}

/// A `w × h` image of random samples.
fn image(rng: &mut SplitMix64, w: usize, h: usize) -> Image<u16> {
    let data = (0..w * h).map(|_| rng.next_u64() as u16).collect();
    Image::from_vec(w, h, data).unwrap()
}

#[test]
fn pgm_round_trips_any_image() {
    let mut rng = SplitMix64::new(1);
    let mut bytes = Vec::new();
    for _ in 0..200 {
        let (w, h) = (1 + rng.below(40), 1 + rng.below(40));
        let img = image(&mut rng, w, h);
        encode_pgm16(&img, &mut bytes);
        let mut back = Image::new(w, h, 0u16);
        decode_pgm16_into(&bytes, Path::new("x.pgm"), &mut back).unwrap();
        assert_eq!(back, img);
    }
}

#[test]
fn pgm_header_layouts_per_netpbm() {
    let mut rng = SplitMix64::new(2);
    let ws = [" ", "\t", "\n", "\r\n", "  \n", " # a comment\n", "\n#c\r"];
    for _ in 0..200 {
        let (w, h) = (1 + rng.below(9), 1 + rng.below(9));
        let img = image(&mut rng, w, h);
        let mut pick = || ws[rng.below(ws.len())];
        let mut bytes = format!("P5{}{w}{}{h}{}65535", pick(), pick(), pick()).into_bytes();
        bytes.push(b"\n \t\r"[(w + h) % 4]);
        for v in img.as_slice() {
            bytes.extend_from_slice(&v.to_be_bytes());
        }
        let mut back = Image::new(w, h, 0u16);
        decode_pgm16_into(&bytes, Path::new("x.pgm"), &mut back).unwrap();
        assert_eq!(back, img, "{:?}", String::from_utf8_lossy(&bytes[..12]));
    }
}

#[test]
fn tiff_round_trips_any_image() {
    let mut rng = SplitMix64::new(3);
    let (mut bytes, mut scratch) = (Vec::new(), Vec::new());
    for _ in 0..40 {
        let (w, h) = (1 + rng.below(40), 1 + rng.below(40));
        let img = image(&mut rng, w, h);
        encode_tiff16(&img, &mut bytes, Path::new("x.tif")).unwrap();
        let mut back = Image::new(w, h, 0u16);
        decode_tiff16_into(&bytes, Path::new("x.tif"), &mut back, &mut scratch).unwrap();
        assert_eq!(back, img);
    }
}

#[test]
fn corrupted_frames_never_panic() {
    let mut rng = SplitMix64::new(4);
    let img = image(&mut rng, 12, 9);
    let (mut pgm, mut tif) = (Vec::new(), Vec::new());
    encode_pgm16(&img, &mut pgm);
    encode_tiff16(&img, &mut tif, Path::new("x.tif")).unwrap();
    let mut dst = Image::new(12, 9, 0u16);
    let mut scratch = Vec::new();
    for _ in 0..2000 {
        for (src, tiff) in [(&pgm, false), (&tif, true)] {
            let mut b = src.clone();
            match rng.below(3) {
                0 => b.truncate(rng.below(b.len())),
                1 => {
                    for _ in 0..1 + rng.below(4) {
                        let i = rng.below(b.len().min(64));
                        b[i] = rng.next_u64() as u8;
                    }
                }
                _ => {
                    let i = rng.below(b.len());
                    b[i] ^= 1 << rng.below(8);
                }
            }
            let r = if tiff {
                decode_tiff16_into(&b, Path::new("x.tif"), &mut dst, &mut scratch)
            } else {
                decode_pgm16_into(&b, Path::new("x.pgm"), &mut dst)
            };
            if let Err(e) = r {
                assert!(!e.to_string().contains('\n'), "{e}");
            }
        }
    }
}

#[test]
fn csvs_round_trip_any_finite_numbers() {
    let mut rng = SplitMix64::new(5);
    let path = Path::new("frames.csv");
    for _ in 0..50 {
        let n = 1 + rng.below(20);
        let mut t = rng.uniform() * 100.0;
        let mut burst = rng.below(1000) as i64 - 500;
        let rows: Vec<FrameRow> = (0..n)
            .map(|i| {
                t += rng.uniform();
                if rng.below(4) == 0 {
                    burst += 1;
                }
                FrameRow {
                    file: format!("frames/run {i} é.pgm"),
                    t_s: t,
                    burst,
                    freestream_c: any_finite(&mut rng),
                }
            })
            .collect();
        let text = frames_csv_text(&rows, path).unwrap();
        let back: Vec<FrameRow> = parse_frames_csv(&text, path)
            .unwrap()
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        assert_eq!(back, rows);
        for (a, b) in back.iter().zip(&rows) {
            assert_eq!(a.freestream_c.to_bits(), b.freestream_c.to_bits());
        }
        let plates: Vec<PlateRow> = (0..n)
            .map(|i| PlateRow {
                file: format!("calibration/p{i}.pgm"),
                temp_c: -273.15 + rng.uniform() * 1000.0,
            })
            .collect();
        let text = plates_csv_text(&plates, path).unwrap();
        let back: Vec<PlateRow> = parse_plates_csv(&text, path)
            .unwrap()
            .into_iter()
            .map(|(_, r)| r)
            .collect();
        assert_eq!(back, plates);
    }
}

#[test]
fn csv_garbage_never_panics() {
    let mut rng = SplitMix64::new(6);
    let alphabet = b"file,t_s,burst,freestream_c\r\n 0123456789.-e\"#";
    for _ in 0..3000 {
        let n = rng.below(80);
        let s: String = (0..n)
            .map(|_| alphabet[rng.below(alphabet.len())] as char)
            .collect();
        let s = format!("file,t_s,burst,freestream_c\n{s}");
        if let Err(e) = parse_frames_csv(&s, Path::new("frames.csv")) {
            assert!(!e.to_string().contains('\n'), "{e}");
        }
    }
}

#[test]
fn rigs_round_trip() {
    let mut rng = SplitMix64::new(7);
    let path = Path::new("rig.toml");
    for _ in 0..100 {
        let mut rig = example_rig();
        rig.camera.fx = 100.0 + rng.uniform() * 5000.0;
        rig.camera.fy = rig.camera.fx * (0.9 + 0.2 * rng.uniform());
        rig.camera.cx = rng.uniform() * 1023.0;
        rig.camera.cy = rng.uniform() * 1023.0;
        for d in &mut rig.camera.dist {
            *d = (rng.uniform() - 0.5) * 10f64.powi(-(rng.below(8) as i32));
        }
        let (dx, dz) = ((rng.uniform() - 0.5) * 50.0, (rng.uniform() - 0.5) * 50.0);
        for f in &mut rig.fiducial {
            for c in &mut f.corners_mm {
                c[0] += dx;
                c[1] = (rng.uniform() - 0.5) * 3.0;
                c[2] += dz;
            }
        }
        rig.model.chord_mm = 100.0 + rng.uniform() * 3000.0;
        rig.model.le_dxdz = rng.uniform() - 0.5;
        if rng.below(2) == 0 {
            let nx = 1 + rng.below(5);
            let nz = 1 + rng.below(4);
            rig.model.surface = Some(SurfaceSpec {
                x_mm: (0..nx).map(|i| i as f64 * 333.3 + rng.uniform()).collect(),
                z_mm: (0..nz).map(|i| i as f64 * 150.0 - 300.0).collect(),
                y_mm: (0..nz)
                    .map(|_| (0..nx).map(|_| (rng.uniform() - 0.5) * 10.0).collect())
                    .collect(),
            });
        }
        rig.detection.angles_deg = (0..1 + rng.below(4))
            .map(|_| (rng.uniform() - 0.5) * 180.0)
            .collect();
        let text = rig_to_toml(&rig, path).unwrap();
        assert_eq!(parse_rig(&text, path).unwrap(), rig, "{text}");
    }
}
