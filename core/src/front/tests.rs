//! End-to-end tests of the detector on synthetic fields.

use super::synth::{FrontShape, Synth};
use super::*;
use crate::records::FrontLine;

/// (median |error| mm over rows outside wedges, fraction of those rows decided).
pub(crate) fn score(s: &Synth, front: &FrontLine) -> (f64, f64) {
    let g = s.grid();
    let mut errs = Vec::new();
    let mut rows = 0usize;
    for i in 0..g.height {
        let z = g.z(i);
        if s.in_wedge(z) {
            continue;
        }
        rows += 1;
        let x = front.x_mm[i];
        if x.is_finite() {
            errs.push((x as f64 - s.front_x(z)).abs());
        }
    }
    errs.sort_by(f64::total_cmp);
    (errs[errs.len() / 2], errs.len() as f64 / rows as f64)
}

pub(crate) fn sawtooth() -> Synth {
    Synth {
        pitch: 0.5,
        x_range: (300.0, 700.0),
        z_half: 60.0,
        front: FrontShape::Sawtooth(500.0),
        wedge: None,
        noise: 0.01,
        seed: 1,
    }
}

fn run(s: &Synth, angles: &[f64]) -> (FrontLine, FrontStats) {
    let rig = s.rig(angles);
    let mut det = FrontDetector::new(&rig.to_valid().unwrap()).expect("test");
    let img = s.field();
    let mut front = FrontLine::new(s.grid().height);
    let st = det.detect(&img, &mut front).expect("test");
    (front, st)
}

#[test]
fn sawtooth_crossflow_front() {
    let s = sawtooth();
    let (front, st) = run(&s, &[10.0, -10.0]);
    let (med, frac) = score(&s, &front);
    eprintln!("median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(
        med <= 2.0 && frac >= 0.9,
        "median {med} mm, decided {frac}, {st:?}"
    );
}

#[test]
fn straight_ts_front() {
    let s = Synth {
        front: FrontShape::Straight(480.0),
        ..sawtooth()
    };
    let (front, st) = run(&s, &[90.0]);
    let (med, frac) = score(&s, &front);
    eprintln!("median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(
        med <= 2.0 && frac >= 0.9,
        "median {med} mm, decided {frac}, {st:?}"
    );
}

#[test]
fn sawtooth_with_wedge() {
    let s = Synth {
        wedge: Some((420.0, 10.0)),
        ..sawtooth()
    };
    let (front, st) = run(&s, &[10.0, -10.0]);
    let (med, frac) = score(&s, &front);
    eprintln!("median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(
        med <= 2.0 && frac >= 0.9,
        "median {med} mm, decided {frac}, {st:?}"
    );
}

/// Per-frame statistics of the detected front and of the true front on the same rows.
fn stats_pair(
    s: &Synth,
    angles: &[f64],
) -> (crate::stats::FrameSummary, crate::stats::FrameSummary) {
    let rig = s.rig(angles);
    let (front, _) = run(s, angles);
    let g = s.grid();
    let mut truth = FrontLine::new(g.height);
    for i in 0..g.height {
        let x = s.front_x(g.z(i));
        truth.x_mm[i] = x as f32;
        truth.xc[i] = rig.xc(x, g.z(i)) as f32;
    }
    let mut fs = crate::stats::FrameStats::for_rig(&rig).expect("test");
    let d = fs.compute(&front);
    let t = fs.compute(&truth);
    (d, t)
}

#[test]
fn dominant_matches_truth() {
    for (s, angles) in [
        (sawtooth(), vec![10.0, -10.0]),
        (
            Synth {
                front: FrontShape::Straight(480.0),
                ..sawtooth()
            },
            vec![90.0],
        ),
    ] {
        let (d, t) = stats_pair(&s, &angles);
        eprintln!("detected {d:?}\ntruth    {t:?}");
        assert!(
            (d.dominant_xc - t.dominant_xc).abs() <= 0.003,
            "{d:?} vs {t:?}"
        );
    }
}

#[test]
fn bugstrike_moves_mean_and_median_not_dominant() {
    let clean = sawtooth();
    let hit = Synth {
        wedge: Some((400.0, 0.0)),
        ..clean
    };
    let (c, _) = stats_pair(&clean, &[10.0, -10.0]);
    let (b, _) = stats_pair(&hit, &[10.0, -10.0]);
    eprintln!("clean {c:?}\nhit   {b:?}");
    assert!((b.dominant_xc - c.dominant_xc).abs() <= 0.003);
    assert!(b.mean_xc < c.mean_xc - 0.005 && b.median_xc < c.median_xc - 0.002);
}

#[test]
fn statistics_do_not_depend_on_pitch() {
    let coarse = Synth {
        x_range: (400.0, 600.0),
        z_half: 40.0,
        ..sawtooth()
    };
    let fine = Synth {
        pitch: 0.25,
        ..coarse
    };
    let (a, _) = stats_pair(&coarse, &[10.0, -10.0]);
    let (b, _) = stats_pair(&fine, &[10.0, -10.0]);
    eprintln!("0.5 mm {a:?}\n0.25 mm {b:?}");
    assert!(
        (a.dominant_xc - b.dominant_xc).abs() <= 0.001,
        "{a:?} vs {b:?}"
    );
}

/// The whole on-aircraft path for this piece: a sensor image (1 mm/px, NaN off the
/// painted region) → map build → Lanczos remap onto the 0.5 mm grid → detection.
#[test]
fn sensor_to_grid_to_front() {
    use crate::camera::CameraModel;
    use crate::image::Image;
    use crate::resample::{GridMap, Lanczos};
    use crate::surface::Surface;
    use crate::transform::Pose;

    let s = sawtooth();
    let rig = s.rig(&[10.0, -10.0]);
    let g = s.grid();
    let field = s.field();
    let cam = CameraModel::from(&rig.camera);
    // u = x + 11.5, v = 511.5 − z: sensor pixels sit on every other grid cell.
    let r = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let pose = Pose::from_rt(&r, nalgebra::Vector3::new(-500.0, 0.0, 2800.0));
    let mut sensor = Image::new(1024, 1024, f32::NAN);
    for v in 0..1024 {
        for u in 0..1024 {
            let (x, z) = (u as f64 - 11.5, 511.5 - v as f64);
            let (j, i) = (g.col_of(x).round(), g.row_of(z).round());
            if j >= 0.0 && i >= 0.0 && (j as usize) < g.width && (i as usize) < g.height {
                sensor.set(u, v, field.get(j as usize, i as usize));
            }
        }
    }
    let mut map = GridMap::new(&rig);
    map.build(&cam, &pose, &Surface::plane());
    assert_eq!(map.valid_count(), g.width * g.height);
    let mut grid_img = Image::new(g.width, g.height, 0.0f32);
    Lanczos::new(3)
        .expect("test")
        .remap(&sensor, &map, &mut grid_img)
        .expect("test");
    let mut det = FrontDetector::new(&rig.to_valid().unwrap()).expect("test");
    let mut front = FrontLine::new(g.height);
    let st = det.detect(&grid_img, &mut front).expect("test");
    let (med, frac) = score(&s, &front);
    eprintln!("sensor path: median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(med <= 2.0 && frac >= 0.9, "median {med} mm, decided {frac}");
}

/// Rayon over rows must not change a bit of the result.
#[test]
fn parallel_equals_serial() {
    let s = Synth {
        x_range: (400.0, 600.0),
        z_half: 30.0,
        ..sawtooth()
    };
    let run_in = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("test");
        pool.install(|| run(&s, &[10.0, -10.0]).0)
    };
    let (a, b) = (run_in(1), run_in(2));
    assert_eq!(a.x_mm.len(), b.x_mm.len());
    for (x, y) in a.x_mm.iter().zip(&b.x_mm) {
        assert!(x.to_bits() == y.to_bits(), "{x} vs {y}");
    }
}

/// Changing σ in place gives bit for bit what a detector built for that σ gives.
#[test]
fn set_lowpass_sigma_equals_rebuild() {
    let s = Synth {
        x_range: (400.0, 600.0),
        z_half: 30.0,
        ..sawtooth()
    };
    let rig = s.rig(&[10.0, -10.0]).into_valid().expect("test");
    let img = s.field();
    let sigma = 6.5;
    let mut rebuilt = FrontDetector::with_lowpass_sigma(&rig, sigma).expect("test");
    let mut changed = FrontDetector::new(&rig).expect("test");
    changed.set_lowpass_sigma(sigma).expect("test");
    assert_eq!(changed.lowpass_sigma_px(), rebuilt.lowpass_sigma_px());
    let (mut a, mut b) = (
        FrontLine::new(s.grid().height),
        FrontLine::new(s.grid().height),
    );
    rebuilt.detect(&img, &mut a).expect("test");
    changed.detect(&img, &mut b).expect("test");
    for (x, y) in a.x_mm.iter().zip(&b.x_mm) {
        assert!(x.to_bits() == y.to_bits(), "{x} vs {y}");
    }
}

/// Degenerate inputs give no front and no panic.
#[test]
fn empty_and_flat_images_have_no_front() {
    let s = Synth {
        x_range: (400.0, 500.0),
        z_half: 20.0,
        ..sawtooth()
    };
    let rig = s.rig(&[10.0, -10.0]);
    let g = s.grid();
    let mut det = FrontDetector::new(&rig.to_valid().unwrap()).expect("test");
    let mut front = FrontLine::new(g.height);
    for fill in [f32::NAN, 0.25] {
        let img = crate::image::Image::new(g.width, g.height, fill);
        let st = det.detect(&img, &mut front).expect("test");
        assert_eq!(st.rows_with_front, 0, "fill {fill}");
        assert_eq!(front.n_valid(), 0);
    }
    let wrong = crate::image::Image::new(g.width + 1, g.height, 0.0f32);
    assert!(det.detect(&wrong, &mut front).is_err());
}

/// Every instruction set the CPU runs gives the same front (the median's copies are
/// bit-identical), forced through `set_isa`; an unavailable one is refused.
#[test]
fn forced_isa_gives_the_same_front() {
    let s = sawtooth();
    let rig = s.rig(&[10.0, -10.0]);
    let img = s.field();
    let mut want: Option<FrontLine> = None;
    for isa in crate::kernels::Isa::available() {
        let mut det = FrontDetector::new(&rig.to_valid().unwrap()).expect("test");
        det.set_isa(isa.isa()).expect("test");
        assert_eq!(det.isa(), isa.isa());
        let mut front = FrontLine::new(s.grid().height);
        det.detect(&img, &mut front).expect("test");
        assert_eq!(det.coarse_failures(), 0);
        match &want {
            None => want = Some(front),
            Some(w) => {
                for (a, b) in w.x_mm.iter().zip(&front.x_mm) {
                    assert!(a == b || (a.is_nan() && b.is_nan()), "{isa:?}: {a} vs {b}");
                }
            }
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        let mut det = FrontDetector::new(&rig.to_valid().unwrap()).expect("test");
        assert!(det.set_isa(crate::kernels::Isa::Neon).is_err());
    }
}
