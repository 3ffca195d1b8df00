//! [`calibrate`]: Zhang initialisation then joint LM over intrinsics, distortion and
//! board poses.

use irfront_core::camera::CameraModel;
use irfront_core::rig::CameraSpec;
use irfront_core::transform::Pose;

use super::IntrinsicsError;
use super::lm::{Problem, Solution, State};
use super::zhang::{focal_with_centre, homography, intrinsics_closed_form, pose_from_homography};

/// Fewest views [`calibrate`] accepts.
pub const MIN_VIEWS: usize = 3;
/// Fewest corners found in a view of a partial board for [`calibrate`] to use it.
pub const MIN_CORNERS_PER_VIEW: usize = 8;
/// Views from which [`DistortionModel::default_for`] picks the rational model.
pub const RATIONAL_MIN_VIEWS: usize = 10;

/// Which distortion terms are fitted (the others stay zero).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DistortionModel {
    /// k1, k2, p1, p2 (k3..k6 fixed at zero: OpenCV's `CALIB_FIX_K3`).
    Standard4,
    /// k1, k2, p1, p2, k3 (OpenCV's default).
    Standard5,
    /// k1, k2, p1, p2, k4, k5 (the rational model with its sixth-order terms k3,
    /// k6 fixed at zero: `CALIB_RATIONAL_MODEL | CALIB_FIX_K3 | CALIB_FIX_K6`).
    Rational6,
    /// k1, k2, p1, p2, k3, k4, k5, k6 (OpenCV's `CALIB_RATIONAL_MODEL`).
    Rational8,
}

impl DistortionModel {
    /// The default for `n_views` views: [`Rational8`](Self::Rational8) from
    /// [`RATIONAL_MIN_VIEWS`] views on (the three extra terms are poorly
    /// constrained by fewer), else [`Standard5`](Self::Standard5).
    pub fn default_for(n_views: usize) -> Self {
        if n_views >= RATIONAL_MIN_VIEWS {
            Self::Rational8
        } else {
            Self::Standard5
        }
    }

    /// The models [`super::run`] chooses among for `n_views` views, simplest first:
    /// all four from [`RATIONAL_MIN_VIEWS`] on, else the two without rational terms.
    pub fn candidates(n_views: usize) -> &'static [DistortionModel] {
        if n_views >= RATIONAL_MIN_VIEWS {
            &[
                Self::Standard4,
                Self::Standard5,
                Self::Rational6,
                Self::Rational8,
            ]
        } else {
            &[Self::Standard4, Self::Standard5]
        }
    }

    /// The free intrinsics: fx, fy, cx, cy and these distortion slots (indices in
    /// the order of [`super::lm::N_INTR`]).
    pub(crate) fn free_params(self) -> &'static [usize] {
        match self {
            Self::Standard4 => &[0, 1, 2, 3, 4, 5, 6, 7],
            Self::Standard5 => &[0, 1, 2, 3, 4, 5, 6, 7, 8],
            Self::Rational6 => &[0, 1, 2, 3, 4, 5, 6, 7, 9, 10],
            Self::Rational8 => &[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11],
        }
    }

    /// The name used in reports (`standard4`, `standard5`, `rational6`, `rational8`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Standard4 => "standard4",
            Self::Standard5 => "standard5",
            Self::Rational6 => "rational6",
            Self::Rational8 => "rational8",
        }
    }
}

/// Standard deviations of the fitted intrinsics (zero for fixed terms), from the
/// LM covariance `σ² (JᵀJ)⁻¹` with `σ²` the residual variance per coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IntrinsicsSigma {
    /// σ(fx), pixels.
    pub fx: f64,
    /// σ(fy), pixels.
    pub fy: f64,
    /// σ(cx), pixels.
    pub cx: f64,
    /// σ(cy), pixels.
    pub cy: f64,
    /// σ of `[k1, k2, p1, p2, k3, k4, k5, k6]`.
    pub dist: [f64; 8],
}

/// The outcome of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct IntrinsicsResult {
    /// The fitted camera, ready for `[camera]` in rig.toml.
    pub camera: CameraSpec,
    /// The distortion terms that were fitted.
    pub model: DistortionModel,
    /// Per-parameter standard deviations.
    pub sigma: IntrinsicsSigma,
    /// RMS reprojection error over all corners, pixels:
    /// `sqrt(Σ |p̂ − p|² / N)` (OpenCV's definition).
    pub rms_px: f64,
    /// The same per view, in view order.
    pub per_view_rms_px: Vec<f64>,
    /// Views used.
    pub n_views: usize,
    /// Fitted board poses (board → camera, mm), in view order.
    pub poses: Vec<Pose>,
    /// The board's inner corners, (cols, rows).
    pub board: (usize, usize),
    /// The corners of each view that were fitted (order of [`object_points`];
    /// [`super::MISSING`] where a partial board's corner was not found).
    pub image_points: Vec<Vec<[f64; 2]>>,
    /// Residual `projected − observed` of every corner, pixels, per view.
    pub residuals: Vec<Vec<[f64; 2]>>,
    /// Names of the views (the image files for [`super::run`], `view K` otherwise).
    pub view_names: Vec<String>,
    /// Held-out RMS of each candidate model when the model was chosen by
    /// [`super::select_model`] (empty otherwise), pixels.
    pub held_out_rms_px: Vec<(DistortionModel, f64)>,
    /// Parameter combinations the views do not determine (left out of σ; see the
    /// report): typically k1..k6 of the rational model trading off each other,
    /// which leaves the distortion itself determined.
    pub degenerate: usize,
    /// Fraction of the sensor (in 8 × 8 cells) that holds corners.
    pub coverage: f64,
    /// Warnings: images skipped by [`super::run`] because the board was not found
    /// (one line each, naming the file), and the reasons the calibration cannot be
    /// trusted (RMS, worst view, coverage, parameter σ; see [`super::trust`]).
    pub warnings: Vec<String>,
}

impl IntrinsicsResult {
    /// One line for the terminal, e.g.
    /// `RMS reprojection error 0.0312 px over 12 views (worst view 3: 0.0450 px)`.
    pub fn summary(&self) -> String {
        let (worst, w_rms) = self
            .per_view_rms_px
            .iter()
            .copied()
            .enumerate()
            .fold((0, 0.0), |b, (i, e)| if e > b.1 { (i, e) } else { b });
        format!(
            "RMS reprojection error {:.4} px over {} views (worst view {worst}: {w_rms:.4} px)",
            self.rms_px, self.n_views
        )
    }
}

/// Board coordinates (mm, Z = 0) of the inner corners in the order of
/// [`super::find_chessboard_corners`]: `k = r·cols + c` → `(c·S, r·S)`.
pub fn object_points(cols: usize, rows: usize, square_mm: f64) -> Vec<[f64; 2]> {
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| [c as f64 * square_mm, r as f64 * square_mm]))
        .collect()
}

/// The checks every entry point makes on its arguments.
fn check_args(
    image_points: &[Vec<[f64; 2]>],
    cols: usize,
    rows: usize,
    square_mm: f64,
    width: usize,
    height: usize,
) -> Result<(), IntrinsicsError> {
    if cols < 2 || rows < 2 || cols * rows < 4 {
        return Err(IntrinsicsError::InvalidArgument(format!(
            "board must have at least 2x2 inner corners, got {cols}x{rows}"
        )));
    }
    if !(square_mm.is_finite() && square_mm > 0.0) {
        return Err(IntrinsicsError::InvalidArgument(format!(
            "square size must be positive, got {square_mm} mm"
        )));
    }
    if width == 0 || height == 0 {
        return Err(IntrinsicsError::InvalidArgument(format!(
            "image size must be positive, got {width}x{height}"
        )));
    }
    if image_points.len() < MIN_VIEWS {
        return Err(IntrinsicsError::TooFewViews {
            need: MIN_VIEWS,
            got: image_points.len(),
        });
    }
    for (v, pts) in image_points.iter().enumerate() {
        if pts.len() != cols * rows {
            return Err(IntrinsicsError::WrongCornerCount {
                view: v,
                got: pts.len(),
                cols,
                rows,
            });
        }
        if pts
            .iter()
            .any(|p| !(super::is_missing(p) || p[0].is_finite() && p[1].is_finite()))
        {
            return Err(IntrinsicsError::Degenerate {
                reason: format!("view {v} has a non-finite corner"),
            });
        }
        let found = pts.iter().filter(|p| !super::is_missing(p)).count();
        if found < MIN_CORNERS_PER_VIEW.min(cols * rows) {
            return Err(IntrinsicsError::Degenerate {
                reason: format!(
                    "view {v} has only {found} corners (a partial board needs {MIN_CORNERS_PER_VIEW})"
                ),
            });
        }
    }
    Ok(())
}

/// A fit: the LM solution for `model` from Zhang's start.
pub(crate) fn fit(
    obj: &[[f64; 2]],
    image_points: &[Vec<[f64; 2]>],
    width: usize,
    height: usize,
    model: DistortionModel,
) -> Result<Solution, IntrinsicsError> {
    let mut hs = Vec::with_capacity(image_points.len());
    for (v, pts) in image_points.iter().enumerate() {
        let (o, p) = super::present(obj, pts);
        hs.push(
            homography(&o, &p).ok_or_else(|| IntrinsicsError::Degenerate {
                reason: format!("view {v}: corners do not define a homography (collinear?)"),
            })?,
        );
    }
    let (w, h) = (width as f64, height as f64);
    let (cx0, cy0) = (0.5 * (w - 1.0), 0.5 * (h - 1.0));
    let plausible = |k: &[f64; 4]| {
        k[0] > 0.05 * w
            && k[1] > 0.05 * w
            && k[0] < 100.0 * w
            && k[1] < 100.0 * w
            && {
                let r = k[0] / k[1];
                (0.5..2.0).contains(&r)
            }
            && k[2] > 0.0
            && k[2] < w
            && k[3] > 0.0
            && k[3] < h
    };
    let k0 = intrinsics_closed_form(&hs)
        .filter(plausible)
        .or_else(|| focal_with_centre(&hs, cx0, cy0).filter(plausible))
        .ok_or_else(|| IntrinsicsError::Degenerate {
            reason: "the views do not determine the focal length (all fronto-parallel or parallel to each other?); tilt the board more".into(),
        })?;
    let mut poses = Vec::with_capacity(hs.len());
    for (v, hm) in hs.iter().enumerate() {
        poses.push(
            pose_from_homography(hm, k0).ok_or_else(|| IntrinsicsError::Degenerate {
                reason: format!("view {v}: no pose from the homography"),
            })?,
        );
    }
    let cam = CameraModel {
        fx: k0[0],
        fy: k0[1],
        cx: k0[2],
        cy: k0[3],
        dist: [0.0; 8],
        width,
        height,
    };
    let problem = Problem {
        obj,
        views: image_points,
        free: model.free_params(),
    };
    // A pinhole pass settles the poses, then k1 alone (the strongest term, so that
    // the higher orders start near their basin), then the model.
    let pinhole = Problem {
        free: &[0, 1, 2, 3],
        ..problem
    };
    let k1_only = Problem {
        free: &[0, 1, 2, 3, 4],
        ..problem
    };
    let s = pinhole.solve(State { cam, poses }).state;
    let s = k1_only.solve(s).state;
    let sol = problem.solve(s);
    let res = problem.residuals(&sol.state);
    let found = image_points
        .iter()
        .flatten()
        .filter(|p| !super::is_missing(p))
        .count();
    let rms = (res.iter().map(|x| x * x).sum::<f64>() / found.max(1) as f64).sqrt();
    if !(rms.is_finite() && sol.state.cam.fx > 0.0 && sol.state.cam.fy > 0.0) {
        return Err(IntrinsicsError::Degenerate {
            reason: format!("the optimisation diverged (rms {rms} px)"),
        });
    }
    Ok(sol)
}

/// Calibrates a camera from the corners of `image_points.len()` views of a
/// `cols × rows` board with `square_mm` squares on a `width × height` sensor.
///
/// Zhang's closed form (zero skew) initialises fx, fy, cx, cy (falling back to the
/// image centre as principal point when the closed form is ill-posed), the poses come
/// from the homographies, and a joint Levenberg–Marquardt (analytic Jacobian, scaled
/// parameters) refines fx, fy, cx, cy, the distortion terms of `model` and all
/// poses. Skew is zero and fx, fy are independent, as in OpenCV's `calibrateCamera`
/// without flags. A corner of a partial board that was not found is
/// [`super::MISSING`] and left out (of the fit, the RMS, σ and the warnings; its
/// residual is `MISSING` too); each view needs [`MIN_CORNERS_PER_VIEW`] corners. The result carries each parameter's σ, the residuals and the
/// trust warnings of [`super::trust::assess`].
pub fn calibrate(
    image_points: &[Vec<[f64; 2]>],
    cols: usize,
    rows: usize,
    square_mm: f64,
    width: usize,
    height: usize,
    model: DistortionModel,
) -> Result<IntrinsicsResult, IntrinsicsError> {
    let names: Vec<String> = (0..image_points.len())
        .map(|v| format!("view {v}"))
        .collect();
    calibrate_named(
        image_points,
        &names,
        cols,
        rows,
        square_mm,
        width,
        height,
        model,
    )
}

/// [`calibrate`] with the views named (in the warnings and the result).
#[allow(clippy::too_many_arguments)]
pub(crate) fn calibrate_named(
    image_points: &[Vec<[f64; 2]>],
    names: &[String],
    cols: usize,
    rows: usize,
    square_mm: f64,
    width: usize,
    height: usize,
    model: DistortionModel,
) -> Result<IntrinsicsResult, IntrinsicsError> {
    check_args(image_points, cols, rows, square_mm, width, height)?;
    let obj = object_points(cols, rows, square_mm);
    let sol = fit(&obj, image_points, width, height, model)?;
    let s = &sol.state;
    let problem = Problem {
        obj: &obj,
        views: image_points,
        free: model.free_params(),
    };
    let res = problem.residuals(s);
    // Residuals per corner; a missing corner's is MISSING too.
    let residuals: Vec<Vec<[f64; 2]>> = res
        .chunks(2 * obj.len())
        .zip(image_points)
        .map(|(c, pts)| {
            c.chunks(2)
                .zip(pts)
                .map(|(e, p)| {
                    if super::is_missing(p) {
                        super::MISSING
                    } else {
                        [e[0], e[1]]
                    }
                })
                .collect()
        })
        .collect();
    let sq = |v: &Vec<[f64; 2]>| {
        let f: Vec<&[f64; 2]> = v.iter().filter(|e| !super::is_missing(e)).collect();
        (
            f.iter().map(|e| e[0] * e[0] + e[1] * e[1]).sum::<f64>(),
            f.len(),
        )
    };
    let per_view: Vec<f64> = residuals
        .iter()
        .map(|v| {
            let (s, n) = sq(v);
            (s / n.max(1) as f64).sqrt()
        })
        .collect();
    let (s_all, n_all) = residuals
        .iter()
        .map(sq)
        .fold((0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let rms = (s_all / n_all.max(1) as f64).sqrt();
    let mut sigma = IntrinsicsSigma::default();
    if let Some(c) = &sol.covariance {
        for (k, &i) in model.free_params().iter().enumerate() {
            let sd = c[(k, k)].max(0.0).sqrt();
            match i {
                0 => sigma.fx = sd,
                1 => sigma.fy = sd,
                2 => sigma.cx = sd,
                3 => sigma.cy = sd,
                _ => sigma.dist[i - 4] = sd,
            }
        }
    }
    let mut out = IntrinsicsResult {
        camera: CameraSpec {
            width,
            height,
            fx: s.cam.fx,
            fy: s.cam.fy,
            cx: s.cam.cx,
            cy: s.cam.cy,
            dist: s.cam.dist,
        },
        model,
        sigma,
        rms_px: rms,
        per_view_rms_px: per_view,
        n_views: image_points.len(),
        poses: s.poses.clone(),
        board: (cols, rows),
        image_points: image_points.to_vec(),
        residuals,
        view_names: names.to_vec(),
        held_out_rms_px: Vec::new(),
        degenerate: sol.degenerate,
        coverage: 0.0,
        warnings: Vec::new(),
    };
    out.coverage = super::trust::coverage(&out);
    out.warnings = super::trust::assess(&out, sol.covariance.as_ref());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argument_and_view_errors() {
        let v = vec![object_points(3, 3, 1.0); 2];
        let e = calibrate(&v, 3, 3, 10.0, 100, 100, DistortionModel::Standard5).unwrap_err();
        assert!(
            matches!(e, IntrinsicsError::TooFewViews { need: 3, got: 2 }),
            "{e}"
        );
        let mut v = vec![object_points(3, 3, 1.0); 3];
        v[1].pop();
        let e = calibrate(&v, 3, 3, 10.0, 100, 100, DistortionModel::Standard5).unwrap_err();
        assert!(
            matches!(
                e,
                IntrinsicsError::WrongCornerCount {
                    view: 1,
                    got: 8,
                    ..
                }
            ),
            "{e}"
        );
        let v = vec![object_points(3, 3, 1.0); 3];
        let e = calibrate(&v, 3, 3, -1.0, 100, 100, DistortionModel::Standard5).unwrap_err();
        assert!(matches!(e, IntrinsicsError::InvalidArgument(_)), "{e}");
    }

    #[test]
    fn identical_fronto_parallel_views_are_degenerate() {
        // The same affine (fronto-parallel) view three times: no focal length.
        let v: Vec<Vec<[f64; 2]>> = (0..3)
            .map(|_| {
                object_points(9, 6, 25.0)
                    .iter()
                    .map(|p| [100.0 + 2.0 * p[0], 80.0 + 2.0 * p[1]])
                    .collect()
            })
            .collect();
        let e = calibrate(&v, 9, 6, 25.0, 640, 512, DistortionModel::Standard5).unwrap_err();
        assert!(matches!(e, IntrinsicsError::Degenerate { .. }), "{e}");
        assert!(!e.to_string().contains('\n'));
    }

    #[test]
    fn default_model_by_view_count() {
        assert_eq!(DistortionModel::default_for(9), DistortionModel::Standard5);
        assert_eq!(DistortionModel::default_for(10), DistortionModel::Rational8);
    }

    #[test]
    fn summary_names_rms_and_worst_view() {
        let r = IntrinsicsResult {
            camera: CameraSpec {
                width: 1,
                height: 1,
                fx: 1.0,
                fy: 1.0,
                cx: 0.0,
                cy: 0.0,
                dist: [0.0; 8],
            },
            model: DistortionModel::Standard5,
            sigma: IntrinsicsSigma::default(),
            rms_px: 0.03125,
            per_view_rms_px: vec![0.01, 0.05, 0.02],
            n_views: 3,
            poses: Vec::new(),
            board: (3, 1),
            image_points: Vec::new(),
            residuals: Vec::new(),
            view_names: Vec::new(),
            held_out_rms_px: Vec::new(),
            degenerate: 0,
            coverage: 0.0,
            warnings: Vec::new(),
        };
        assert_eq!(
            r.summary(),
            "RMS reprojection error 0.0312 px over 3 views (worst view 1: 0.0500 px)"
        );
    }
}
