//! `run` end to end: rendered boards written as 8-bit PGM, 16-bit PGM, 8- and 16-bit
//! PNG (and one image without a board), calibrated, written as `[camera]` TOML and
//! read back.

#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use irfront_calib::intrinsics::synth::{BoardRender, render_board};
use irfront_calib::intrinsics::{IntrinsicsError, load_image, run, write_camera_toml};
use irfront_core::Image;
use irfront_core::camera::CameraModel;
use irfront_core::rig::CameraSpec;

mod common;
use common::pose;

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("irfront-intrinsics-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn camera() -> CameraModel {
    CameraModel {
        fx: 600.0,
        fy: 600.0,
        cx: 320.0,
        cy: 256.0,
        dist: [-0.1, 0.03, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        width: 640,
        height: 512,
    }
}

fn to_u8(img: &Image<f32>) -> Vec<u8> {
    img.as_slice()
        .iter()
        .map(|v| (v * 255.0).round().clamp(0.0, 255.0) as u8)
        .collect()
}
fn to_u16(img: &Image<f32>) -> Image<u16> {
    let px = img
        .as_slice()
        .iter()
        .map(|v| (v * 20000.0 + 10000.0).round() as u16)
        .collect();
    Image::from_vec(img.width(), img.height(), px).unwrap()
}

fn write_pgm8(p: &Path, img: &Image<f32>) {
    let mut b = format!("P5\n# test\n{} {}\n255\n", img.width(), img.height()).into_bytes();
    b.extend(to_u8(img));
    std::fs::write(p, b).unwrap();
}

fn write_png(p: &Path, img: &Image<f32>, sixteen: bool) {
    let f = std::io::BufWriter::new(std::fs::File::create(p).unwrap());
    let mut e = png::Encoder::new(f, img.width() as u32, img.height() as u32);
    e.set_color(png::ColorType::Grayscale);
    let data: Vec<u8> = if sixteen {
        e.set_depth(png::BitDepth::Sixteen);
        to_u16(img)
            .as_slice()
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect()
    } else {
        e.set_depth(png::BitDepth::Eight);
        to_u8(img)
    };
    let mut w = e.write_header().unwrap();
    w.write_image_data(&data).unwrap();
}

#[test]
fn run_reads_all_formats_skips_boardless_images_and_writes_toml() {
    let dir = tmp_dir("run");
    let cam = camera();
    let r = BoardRender {
        blur_sigma: 0.8,
        noise_sigma: 0.01,
        ..BoardRender::default()
    };
    let poses = [
        (10.0, 20.0, -15.0, [-120.0, -80.0, 560.0]),
        (100.0, -25.0, 20.0, [130.0, -90.0, 580.0]),
        (220.0, 30.0, 25.0, [120.0, 100.0, 600.0]),
        (300.0, -20.0, -30.0, [-130.0, 90.0, 570.0]),
        (45.0, 0.0, 30.0, [0.0, 0.0, 540.0]),
        (160.0, 35.0, 0.0, [0.0, -60.0, 620.0]),
    ];
    let mut paths = Vec::new();
    for (k, &(roll, ax, ay, at)) in poses.iter().enumerate() {
        let img = render_board(
            &cam,
            &pose(&r, roll, ax, ay, at),
            &BoardRender {
                seed: k as u64 + 3,
                ..r
            },
        );
        let p = match k % 4 {
            0 => {
                let p = dir.join(format!("v{k}.pgm"));
                write_pgm8(&p, &img);
                p
            }
            1 => {
                let p = dir.join(format!("v{k}.pgm"));
                irfront_bundle::write_pgm16(&p, &to_u16(&img)).unwrap();
                p
            }
            2 => {
                let p = dir.join(format!("v{k}.png"));
                write_png(&p, &img, false);
                p
            }
            _ => {
                let p = dir.join(format!("v{k}.png"));
                write_png(&p, &img, true);
                p
            }
        };
        paths.push(p);
    }
    let blank = dir.join("blank.pgm");
    write_pgm8(&blank, &Image::new(640, 512, 0.5f32));
    paths.insert(2, blank.clone());

    let loaded = load_image(&paths[1]).unwrap();
    assert_eq!(loaded.size(), (640, 512));

    let res = run(&paths, r.cols, r.rows, r.square_mm).unwrap();
    assert_eq!(res.n_views, 6);
    // One image skipped, named; the trust warnings (six views leave the sensor's
    // corners uncovered) come after it.
    let skipped: Vec<&String> = res
        .warnings
        .iter()
        .filter(|w| w.starts_with("skipped"))
        .collect();
    assert_eq!(skipped.len(), 1, "{:?}", res.warnings);
    assert!(skipped[0].contains("blank.pgm"), "{}", skipped[0]);
    let c = &res.camera;
    eprintln!("{c:?} rms {}", res.rms_px);
    assert!(res.rms_px < 0.1);
    assert!((c.fx / cam.fx - 1.0).abs() < 0.005 && (c.fy / cam.fy - 1.0).abs() < 0.005);
    assert!((c.cx - cam.cx).abs() < 1.5 && (c.cy - cam.cy).abs() < 1.5);

    let out = dir.join("camera.toml");
    write_camera_toml(&out, c).unwrap();
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        camera: CameraSpec,
    }
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.starts_with("[camera]\nwidth = 640\nheight = 512\nfx = "),
        "{text}"
    );
    let back: Doc = toml::from_str(&text).unwrap();
    assert_eq!(&back.camera, c);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn too_few_views_and_unreadable_images_are_errors_naming_the_file() {
    let dir = tmp_dir("errs");
    let blank = dir.join("empty.pgm");
    write_pgm8(&blank, &Image::new(64, 48, 0.5f32));
    let e = run(&[blank.clone(), blank.clone(), blank.clone()], 9, 6, 25.0).unwrap_err();
    assert!(
        matches!(e, IntrinsicsError::TooFewViews { need: 3, got: 0 }),
        "{e}"
    );
    let missing = dir.join("missing.png");
    let e = run(&[missing], 9, 6, 25.0).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("missing.png") && !msg.contains('\n'), "{msg}");
    let bad = dir.join("bad.pgm");
    std::fs::write(&bad, b"P5\n10 10\n255\nshort").unwrap();
    let msg = load_image(&bad).unwrap_err().to_string();
    assert!(
        msg.contains("bad.pgm") && msg.contains("truncated"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
