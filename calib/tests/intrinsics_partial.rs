//! Partial boards (issue 12 item 2): boards of the simulated infrared set
//! ([`ir_set`], `n_partial`) pushed partly outside the image are found, labelled as
//! the board's own lattice and used; the fit with them is no worse than without.

#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth_set::{IrSetConfig, ir_set};
use irfront_calib::intrinsics::{
    DistortionModel, MISSING, calibrate, find_chessboard_corners, find_chessboard_corners_partial,
    is_missing,
};
use irfront_core::Image;

fn to_f32(img: &Image<u16>) -> Image<f32> {
    let (w, h) = img.size();
    Image::from_vec(w, h, img.as_slice().iter().map(|&v| v as f32).collect()).unwrap()
}

/// The labelling of a partial detection is the truth's up to a half-turn of the
/// board: every found corner within `tol` px of the true corner of the same index
/// (or of the index the half-turn maps it to), the same map for all of them.
fn check_labels(det: &[[f64; 2]], truth: &[Option<[f64; 2]>], cols: usize, tol: f64) -> f64 {
    let n = det.len();
    let half_turn = |k: usize| {
        let (c, r) = (k % cols, k / cols);
        (n / cols - 1 - r) * cols + (cols - 1 - c)
    };
    let mut best = f64::INFINITY;
    for map in [
        |k: usize, _: &dyn Fn(usize) -> usize| k,
        |k, h: &dyn Fn(usize) -> usize| h(k),
    ] {
        let mut worst: f64 = 0.0;
        for (k, p) in det.iter().enumerate().filter(|(_, p)| !is_missing(p)) {
            worst = worst.max(match truth[map(k, &half_turn)] {
                Some(t) => (t[0] - p[0]).hypot(t[1] - p[1]),
                None => f64::INFINITY,
            });
        }
        best = best.min(worst);
    }
    assert!(best < tol, "labelling off by {best} px");
    best
}

#[test]
fn partial_boards_are_labelled_and_make_the_fit_no_worse() {
    let (mut err_with, mut err_without, mut used, mut tried) = (0.0f64, 0.0f64, 0usize, 0usize);
    for seed in [1u64, 2, 3] {
        let c = IrSetConfig {
            seed,
            n_partial: 3,
            ..IrSetConfig::default()
        };
        let set = ir_set(&c);
        let n = c.cols * c.rows;
        let (mut full, mut all) = (Vec::new(), Vec::new());
        for (k, v) in set.views.iter().enumerate() {
            let img = to_f32(&v.image);
            let inside = v.corners.iter().filter(|q| q.is_some()).count();
            if k < c.n_views || inside == n {
                let d = find_chessboard_corners(&img, c.cols, c.rows).unwrap();
                full.push(d.clone());
                all.push(d);
                continue;
            }
            tried += 1;
            // The whole-board detector still refuses it, with the reason.
            let e = find_chessboard_corners(&img, c.cols, c.rows).unwrap_err();
            assert!(e.to_string().contains("partly outside"), "{e}");
            match find_chessboard_corners_partial(&img, c.cols, c.rows) {
                Ok(d) => {
                    let found = d.iter().filter(|p| !is_missing(p)).count();
                    let worst = check_labels(&d, &v.corners, c.cols, 0.15);
                    println!(
                        "seed {seed} view {k}: {found} of {inside} corners inside found, worst {worst:.3} px"
                    );
                    assert!(d.iter().all(|p| is_missing(p) || p[0].is_finite()));
                    used += 1;
                    all.push(d);
                }
                Err(e) => println!("seed {seed} view {k}: skipped: {e}"),
            }
        }
        let t = c.camera;
        let fit = |v: &[Vec<[f64; 2]>]| {
            let r = calibrate(
                v,
                c.cols,
                c.rows,
                c.square_mm,
                640,
                512,
                DistortionModel::Rational8,
            )
            .unwrap();
            // Errors in units of σ, summed in square over fx, fy, cx, cy.
            let e = [
                (r.camera.fx - t.fx) / r.sigma.fx,
                (r.camera.fy - t.fy) / r.sigma.fy,
                (r.camera.cx - t.cx) / r.sigma.cx,
                (r.camera.cy - t.cy) / r.sigma.cy,
            ];
            println!(
                "  {} views: rms {:.4} px, fx {:+.3} fy {:+.3} cx {:+.3} cy {:+.3} px, σ fx {:.3} cx {:.3}",
                v.len(),
                r.rms_px,
                r.camera.fx - t.fx,
                r.camera.fy - t.fy,
                r.camera.cx - t.cx,
                r.camera.cy - t.cy,
                r.sigma.fx,
                r.sigma.cx
            );
            (e.iter().map(|x| x * x).sum::<f64>(), r.rms_px, r.sigma.fx)
        };
        let (e0, rms0, s0) = fit(&full);
        let (e1, rms1, s1) = fit(&all);
        err_without += e0;
        err_with += e1;
        // The partial views fit as well as the whole ones.
        assert!(rms1 <= 1.1 * rms0, "seed {seed}: rms {rms1} vs {rms0}");
        println!("  σ fx without {s0:.4}, with {s1:.4} px");
    }
    println!(
        "partial boards used {used} of {tried}; Σ(error/σ)² over fx, fy, cx, cy: with {err_with:.2}, without {err_without:.2}"
    );
    assert!(
        used * 3 >= tried * 2,
        "only {used} of {tried} partial boards used"
    );
    // Not worse: the summed squared normalised error of the 12 parameter
    // estimates (4 per set) stays within its own spread (χ² with 12 degrees of
    // freedom: mean 12, σ ≈ 4.9) of the fit without them.
    assert!(err_with <= err_without + 5.0, "{err_with} vs {err_without}");
    let _ = MISSING;
}
