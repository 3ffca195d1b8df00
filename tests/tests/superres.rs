#![allow(clippy::unwrap_used)]
//! The optional super-resolved burst average (`[processing] superres_factor`) through
//! the whole pipeline on simulator frames: off by default; when on, the burst products
//! carry an average on the refined grid that equals the plain burst average at the grid
//! nodes both share (the same sensor positions, the same Lanczos taps), covers the same
//! part of the model, and has its own samples in between.

use irfront_core::Image;
use irfront_core::pipeline::Pipeline;
use irfront_sim::{SimCamera, SimOptions};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
fn superres_average_agrees_with_the_burst_average_on_the_shared_nodes() {
    let opts = SimOptions {
        seed: 5,
        bursts: 1,
        frames_per_burst: 6,
        sensor_px: Some(384),
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new("flight", opts).unwrap();
    let mut rig = cam.rig().clone();
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    assert_eq!(rig.processing.superres_factor, 0, "off by default");
    assert!(
        Pipeline::new(&rig.to_valid().unwrap(), &calib)
            .unwrap()
            .superres_grid()
            .is_none()
    );
    rig.processing.superres_factor = 5;
    assert!(rig.to_valid().is_err(), "factor 5 is rejected");
    rig.processing.superres_factor = 2;
    let mut pipe = Pipeline::new(&rig.to_valid().unwrap(), &calib).unwrap();
    let grid = pipe.grid();
    let fine = pipe.superres_grid().unwrap();
    assert_eq!(fine, grid.refined(2));

    let mut raw = Image::new(rig.camera.width, rig.camera.height, 0u16);
    for i in 0..cam.n_frames() {
        let info = cam.render_frame(i, &mut raw);
        let meta = info.meta(i);
        let o = pipe.process_frame(&raw, meta).unwrap();
        assert!(o.pose.is_ok(), "frame {i} posed");
        assert!(o.timings.superres > std::time::Duration::ZERO);
    }
    let p = pipe.finish_burst().unwrap();
    let (sr, g) = p.superres.unwrap();
    assert_eq!(g, fine);
    assert_eq!(sr.size(), (fine.width, fine.height));
    let avg = p.average;

    // Shared nodes: fine (2j, 2i) is coarse (j, i).
    let (mut diffs, mut both, mut only_one) = (Vec::new(), 0usize, 0usize);
    let (mut sa, mut sb, mut saa, mut sbb, mut sab) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..grid.height {
        for j in 0..grid.width {
            let (a, b) = (avg.get(j, i) as f64, sr.get(2 * j, 2 * i) as f64);
            match (a.is_finite(), b.is_finite()) {
                (true, true) => {
                    both += 1;
                    diffs.push((a - b).abs());
                    sa += a;
                    sb += b;
                    saa += a * a;
                    sbb += b * b;
                    sab += a * b;
                }
                (false, false) => {}
                _ => only_one += 1,
            }
        }
    }
    let n = both as f64;
    let cov = sab / n - sa / n * sb / n;
    let (va, vb) = (saa / n - (sa / n).powi(2), sbb / n - (sb / n).powi(2));
    let corr = cov / (va * vb).sqrt();
    let med = median(&mut diffs);
    eprintln!(
        "shared nodes: {both} both finite, {only_one} in one only; corr {corr:.4}; \
         median |diff| {med:.3e} vs std {:.3e}",
        va.sqrt()
    );
    assert!(
        both > grid.width * grid.height / 2,
        "most of the grid is seen"
    );
    assert!(
        (only_one as f64) < 0.02 * n,
        "same coverage: {only_one} of {both}"
    );
    assert!(corr > 0.98, "correlation {corr}");
    assert!(med < 0.1 * va.sqrt(), "median |diff| {med}");

    // The new nodes between them (fine (2j+1, 2i+1)) are their own samples, not
    // copies: close to the mean of the four coarse neighbours, but not equal to it.
    let mut d = Vec::new();
    for i in 0..grid.height - 1 {
        for j in 0..grid.width - 1 {
            let q = [
                avg.get(j, i),
                avg.get(j + 1, i),
                avg.get(j, i + 1),
                avg.get(j + 1, i + 1),
            ];
            let b = sr.get(2 * j + 1, 2 * i + 1);
            if b.is_finite() && q.iter().all(|v| v.is_finite()) {
                d.push((b - q.iter().sum::<f32>() / 4.0).abs() as f64);
            }
        }
    }
    let med_mid = median(&mut d);
    eprintln!("between nodes: median |fine − mean of 4 coarse| {med_mid:.3e}");
    assert!(med_mid > 0.0 && med_mid < 0.2 * va.sqrt(), "{med_mid}");
}
