//! End-to-end checks of the simulator on small sensors.
#![allow(clippy::unwrap_used)]

use std::time::Instant;

use irfront_core::Image;
use irfront_core::camera::CameraModel;
use irfront_sim::render::Region;
use irfront_sim::scenario::ScenarioKind;
use irfront_sim::{SimCamera, SimOptions, write_bundle};

fn opts(px: usize) -> SimOptions {
    SimOptions {
        seed: 7,
        bursts: 2,
        frames_per_burst: 2,
        sensor_px: Some(px),
        occlude_fiducial: None,
        truth_samples: 64,
        ..SimOptions::default()
    }
}

#[test]
fn every_scenario_renders_with_corners_on_sensor() {
    for kind in ScenarioKind::ALL {
        let mut cam = SimCamera::new(kind.name(), opts(256)).unwrap();
        let cm = CameraModel::from(&cam.rig().camera);
        let mut a = Image::new(256, 256, 0u16);
        let mut b = Image::new(256, 256, 0u16);
        let ia = cam.render_frame(0, &mut a);
        let ib = cam.render_frame(2, &mut b);
        assert_eq!((ia.burst, ib.burst), (0, 1));
        assert!(ib.t_s > ia.t_s);
        assert!(a.as_slice().iter().all(|&p| p <= 16383));
        assert_ne!(a, b);
        for f in &cam.truth().frames {
            assert_eq!(f.corners_px.len(), 12);
            for c in &f.corners_px {
                assert!(
                    cm.contains(*c, 2.0),
                    "{}: corner {c:?} off the sensor",
                    kind.name()
                );
            }
        }
        // The front position differs between bursts.
        let t = cam.truth();
        assert_ne!(t.bursts[0].xc_set, t.bursts[1].xc_set);
        let rendered = &t.frames[0].samples;
        assert_eq!(rendered.len(), 64);
        assert!(rendered.iter().any(|s| s.region == Region::Model));
    }
}

#[test]
fn frames_are_reproducible_in_any_order() {
    let mut a = SimCamera::new("bugstrike", opts(128)).unwrap();
    let mut b = SimCamera::new("bugstrike", opts(128)).unwrap();
    let mut x = Image::new(128, 128, 0u16);
    let mut y = Image::new(128, 128, 0u16);
    a.render_frame(3, &mut x);
    a.render_frame(1, &mut x);
    b.render_frame(1, &mut y);
    assert_eq!(x, y);
    a.render_frame(3, &mut x);
    b.render_frame(0, &mut y);
    b.render_frame(3, &mut y);
    assert_eq!(x, y);
    // Another seed: another flight.
    let mut c = SimCamera::new(
        "bugstrike",
        SimOptions {
            seed: 8,
            ..opts(128)
        },
    )
    .unwrap();
    c.render_frame(3, &mut y);
    assert_ne!(x, y);
}

#[test]
fn dominant_xc_is_what_was_set() {
    for kind in ScenarioKind::ALL {
        let cam = SimCamera::new(
            kind.name(),
            SimOptions {
                bursts: 4,
                ..opts(128)
            },
        )
        .unwrap();
        for b in &cam.truth().bursts {
            let d = b.dominant_xc.unwrap();
            assert!(
                (d - b.xc_set).abs() < 1e-9,
                "{}: {d} vs {}",
                kind.name(),
                b.xc_set
            );
            assert!((0.2..=0.5).contains(&d));
            let valid = b.front_x_mm.iter().flatten().count();
            assert!(valid > b.front_x_mm.len() / 2, "{}", kind.name());
        }
    }
}

#[test]
fn bugstrike_has_wedges_and_flight_has_none() {
    let cam = SimCamera::new("bugstrike", opts(128)).unwrap();
    for b in &cam.truth().bursts {
        assert!(!b.wedges.is_empty() && b.wedges.len() <= 2);
        assert_eq!(b.wedge_z_intervals.len(), b.wedges.len());
        let nulls = b.front_x_mm.iter().filter(|x| x.is_none()).count();
        assert!(nulls > 20, "{nulls}");
        for iv in &b.wedge_z_intervals {
            assert!(iv[0] <= iv[1]);
            // Rows inside a wedge interval have no front.
            let t = cam.truth();
            for (i, z) in t.grid_z_mm.iter().enumerate() {
                if *z > iv[0] && *z < iv[1] {
                    assert!(b.front_x_mm[i].is_none());
                }
            }
        }
    }
    let flight = SimCamera::new("flight", opts(128)).unwrap();
    for b in &flight.truth().bursts {
        assert!(b.wedges.is_empty() && b.wedge_z_intervals.is_empty());
    }
}

#[test]
fn occluded_fiducial_is_hidden() {
    let px = 256;
    let mut seen = SimCamera::new("flight", opts(px)).unwrap();
    let mut hid = SimCamera::new(
        "flight",
        SimOptions {
            occlude_fiducial: Some(1),
            ..opts(px)
        },
    )
    .unwrap();
    assert_eq!(hid.truth().fiducial_visible, [true, false, true]);
    let mut a = Image::new(px, px, 0u16);
    let mut b = Image::new(px, px, 0u16);
    seen.render_frame(0, &mut a);
    let ideal_seen = seen.ideal_counts().to_vec();
    hid.render_frame(0, &mut b);
    let ideal_hid = hid.ideal_counts();
    let c = &seen.truth().frames[0].corners_px[4..8];
    let (u, v) = (
        (c.iter().map(|p| p[0]).sum::<f64>() / 4.0).round() as usize,
        (c.iter().map(|p| p[1]).sum::<f64>() / 4.0).round() as usize,
    );
    let i = v * px + u;
    // Bright fiducial vs a patch at freestream (colder than the heated wall).
    assert!(ideal_seen[i] > ideal_hid[i] + 500.0);
    let fs = hid.truth().frames[0].freestream_c;
    let t = irfront_sim::sensor::CURVE.temperature_k(ideal_hid[i] as f64) - 273.15;
    assert!((t - fs).abs() < 0.01, "{t} vs {fs}");
    assert!(
        SimCamera::new(
            "flight",
            SimOptions {
                occlude_fiducial: Some(3),
                ..opts(px)
            }
        )
        .is_err()
    );
}

#[test]
fn plates_span_the_range_through_the_same_sensor() {
    let mut cam = SimCamera::new("flight", opts(64)).unwrap();
    let plates = cam.plates();
    let px = 64;
    assert!(plates.len() >= 3);
    let mut prev = 0.0;
    for (t, frames) in &plates {
        assert!(frames.len() >= 8);
        let mean = frames[0].as_slice().iter().map(|&p| p as f64).sum::<f64>() / (px * px) as f64;
        assert!(mean > prev, "plate {t}");
        prev = mean;
        assert_ne!(frames[0], frames[1]);
    }
    // Dead and stuck pixels hold the same value on every plate.
    let bad = &cam.truth().bad_pixels;
    for b in bad.iter().filter(|b| b.kind == "dead" || b.kind == "stuck") {
        let i = b.v * px + b.u;
        assert_eq!(plates[0].1[0].as_slice()[i], plates[2].1[3].as_slice()[i]);
    }
}

#[test]
fn true_temperatures_are_consistent() {
    let mut cam = SimCamera::new(
        "flight",
        SimOptions {
            truth_samples: 300,
            ..opts(256)
        },
    )
    .unwrap();
    let mut img = Image::new(256, 256, 0u16);
    cam.render_frame(0, &mut img);
    let f = &cam.truth().frames[0];
    let fs = f.freestream_c;
    let (mut n, mut close) = (0, 0);
    for s in &f.samples {
        if s.region == Region::Model {
            // Heated wall: 0.3..8 K above freestream; the pixel's mean close to its
            // centre ray's except at edges (fiducials, front, model outline).
            assert!(s.t_center_c > fs + 0.3 && s.t_center_c < fs + 8.0, "{s:?}");
            n += 1;
            if (s.t_pixel_c - s.t_center_c).abs() < 0.2 {
                close += 1;
            }
        }
    }
    assert!(n > 150, "{n}");
    assert!(close as f64 > 0.9 * n as f64, "{close} of {n}");
}

#[test]
fn bundle_round_trips() {
    let dir = std::env::temp_dir().join(format!("irfront-sim-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = SimOptions {
        bursts: 2,
        frames_per_burst: 2,
        sensor_px: Some(96),
        ..opts(96)
    };
    let truth = write_bundle("ts", &o, &dir).unwrap();
    let b = irfront_bundle::Bundle::open(&dir).unwrap();
    assert_eq!(b.frames.len(), 4);
    assert_eq!(b.plates.len(), 30);
    assert_eq!(b.rig.detection.angles_deg, vec![90.0]);
    assert_eq!(b.rig.camera.width, 96);
    let img = irfront_bundle::read_frame(&b.frame_path(3)).unwrap();
    let mut cam = SimCamera::new("ts", o).unwrap();
    assert_eq!(b.rig, *cam.rig());
    let mut again = Image::new(96, 96, 0u16);
    cam.render_frame(3, &mut again);
    assert_eq!(img, again);
    let text = std::fs::read_to_string(dir.join("truth.json")).unwrap();
    let back: irfront_sim::Truth = serde_json::from_str(&text).unwrap();
    assert_eq!(back.frames.len(), truth.frames.len());
    assert_eq!(back.frames[3].burst, b.frames[3].burst);
    for (p, q) in back.frames[3]
        .corners_px
        .iter()
        .zip(&truth.frames[3].corners_px)
    {
        assert!((p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-9);
    }
    assert_eq!(
        back.bursts[1].front_x_mm.len(),
        truth.bursts[1].front_x_mm.len()
    );
    assert!(
        (back.bursts[1].dominant_xc.unwrap() - truth.bursts[1].dominant_xc.unwrap()).abs() < 1e-12
    );
    assert_eq!(back.frames[3].samples.len(), 64);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn small_frame_renders_fast() {
    let mut cam = SimCamera::new("flight", opts(256)).unwrap();
    let mut img = Image::new(256, 256, 0u16);
    cam.render_frame(0, &mut img);
    let t = Instant::now();
    cam.render_frame(1, &mut img);
    let dt = t.elapsed().as_secs_f64();
    assert!(dt < 1.0, "256x256 frame took {dt:.3} s");
}

#[test]
#[ignore = "timing report; run with --ignored --nocapture"]
fn timing_report() {
    for px in [256usize, 1024] {
        for name in ["flight", "tunnel"] {
            let t0 = Instant::now();
            let mut cam = SimCamera::new(name, opts(px)).unwrap();
            let t_new = t0.elapsed().as_secs_f64();
            let mut img = Image::new(px, px, 0u16);
            let t1 = Instant::now();
            cam.render_frame(0, &mut img);
            let t_first = t1.elapsed().as_secs_f64();
            let t2 = Instant::now();
            cam.render_frame(1, &mut img);
            let t_frame = t2.elapsed().as_secs_f64();
            eprintln!(
                "{name} {px}: new {t_new:.3} s, first frame (raster) {t_first:.3} s, next frame {t_frame:.3} s"
            );
        }
    }
}
