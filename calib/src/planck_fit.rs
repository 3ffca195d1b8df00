//! Counts → temperature: `S = R / (exp(B/T) − F) + O` fitted through all plates by
//! Levenberg–Marquardt.
//!
//! Hand-written (4 parameters at most, a few plates): nalgebra solves the damped normal
//! equations; a general LM crate would add a dependency for ~60 lines.
//!
//! R, B, F, O are strongly correlated over a plate range of ~60 K, so `F` is held at 1
//! (the exact Planck form) unless there are at least [`MIN_PLATES_FREE_F`] plates: with
//! 3 plates the 3-parameter fit is exactly determined and well conditioned, whereas the
//! 4-parameter one is underdetermined. The start is found by a 1-D search over B (R and
//! O are then linear), so no prior guess of the sensor constants is needed.

use irfront_core::radiometry::PlanckCurve;
use nalgebra::{DMatrix, DVector};

use crate::error::CalibError;

/// Plates needed before `F` is fitted instead of held at 1.
pub const MIN_PLATES_FREE_F: usize = 5;
/// Most LM iterations.
const MAX_ITER: usize = 500;

/// Model value and Jacobian row for `[R, B, O]` or `[R, B, F, O]`.
fn model(theta: &[f64], t: f64, free_f: bool) -> (f64, [f64; 4]) {
    let (r, b) = (theta[0], theta[1]);
    let (f, o) = if free_f {
        (theta[2], theta[3])
    } else {
        (1.0, theta[2])
    };
    let e = (b / t).exp();
    let den = e - f;
    let s = r / den + o;
    let jr = 1.0 / den;
    let jb = -r * e / (t * den * den);
    let jf = r / (den * den);
    if free_f {
        (s, [jr, jb, jf, 1.0])
    } else {
        (s, [jr, jb, 1.0, 0.0])
    }
}

fn sse(theta: &[f64], t: &[f64], s: &[f64], free_f: bool) -> f64 {
    t.iter()
        .zip(s)
        .map(|(&t, &s)| (model(theta, t, free_f).0 - s).powi(2))
        .sum()
}

/// Best (R, O) for a given B with F = 1 (linear least squares) and its SSE.
fn linear_ro(b: f64, t: &[f64], s: &[f64]) -> (f64, f64, f64) {
    let g: Vec<f64> = t.iter().map(|&t| 1.0 / ((b / t).exp() - 1.0)).collect();
    let n = t.len() as f64;
    let (sg, ss) = (g.iter().sum::<f64>(), s.iter().sum::<f64>());
    let sgg: f64 = g.iter().map(|g| g * g).sum();
    let sgs: f64 = g.iter().zip(s).map(|(g, s)| g * s).sum();
    let det = n * sgg - sg * sg;
    if det.abs() < 1e-300 {
        return (f64::NAN, f64::NAN, f64::INFINITY);
    }
    let r = (n * sgs - sg * ss) / det;
    let o = (ss - r * sg) / n;
    let e = sse(&[r, b, o], t, s, false);
    (r, o, if e.is_finite() { e } else { f64::INFINITY })
}

/// Fits the curve to plate temperatures `t_k` (kelvin) and array-mean corrected counts `s`.
pub fn fit_planck(t_k: &[f64], s: &[f64]) -> Result<PlanckCurve, CalibError> {
    if t_k.len() < 3 || t_k.len() != s.len() {
        return Err(CalibError::NotEnoughData {
            need: "at least 3 plates at distinct temperatures",
            got: format!("{}", t_k.len()),
        });
    }
    let free_f = t_k.len() >= MIN_PLATES_FREE_F;
    // Start: log-spaced search over B, then refine around the best.
    let mut best = (f64::INFINITY, 0.0, 0.0, 0.0);
    for k in 0..=600 {
        let b = 50.0 * (1000.0f64).powf(k as f64 / 600.0); // 50 K … 50 000 K
        let (r, o, e) = linear_ro(b, t_k, s);
        if e < best.0 {
            best = (e, r, b, o);
        }
    }
    if !best.0.is_finite() {
        return Err(CalibError::CurveFit {
            reason: "no starting point".into(),
        });
    }
    let mut theta: Vec<f64> = if free_f {
        vec![best.1, best.2, 1.0, best.3]
    } else {
        vec![best.1, best.2, best.3]
    };
    let np = theta.len();
    let scale = s.iter().map(|v| v * v).sum::<f64>().max(1.0);
    let mut cur = sse(&theta, t_k, s, free_f);
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITER {
        if cur <= 1e-24 * scale {
            break;
        }
        let mut jac = DMatrix::<f64>::zeros(t_k.len(), np);
        let mut res = DVector::<f64>::zeros(t_k.len());
        for (p, (&t, &sv)) in t_k.iter().zip(s).enumerate() {
            let (m, j) = model(&theta, t, free_f);
            res[p] = m - sv;
            for c in 0..np {
                jac[(p, c)] = j[c];
            }
        }
        let a = jac.transpose() * &jac;
        let g = jac.transpose() * &res;
        let mut improved = false;
        while lambda < 1e20 {
            let mut damped = a.clone();
            for c in 0..np {
                damped[(c, c)] += lambda * a[(c, c)].max(1e-300);
            }
            let Some(delta) = damped.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let trial: Vec<f64> = theta.iter().zip(delta.iter()).map(|(t, d)| t + d).collect();
            let e = sse(&trial, t_k, s, free_f);
            if e.is_finite() && e < cur {
                let small = delta
                    .iter()
                    .zip(&theta)
                    .all(|(d, t)| d.abs() <= 1e-13 * t.abs().max(1e-9));
                theta = trial;
                cur = e;
                lambda = (lambda / 10.0).max(1e-12);
                improved = !small;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    let (r, b) = (theta[0], theta[1]);
    let (f, o) = if free_f {
        (theta[2], theta[3])
    } else {
        (1.0, theta[2])
    };
    let curve = PlanckCurve { r, b, f, o };
    if ![r, b, f, o].iter().all(|v| v.is_finite()) || b <= 0.0 {
        return Err(CalibError::CurveFit {
            reason: format!("non-physical parameters {curve:?}"),
        });
    }
    Ok(curve)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn recovers_three_and_six_plates() {
        let truth = PlanckCurve {
            r: 1.46e6,
            b: 1500.0,
            f: 1.0,
            o: -1336.0,
        };
        let t3 = [253.15, 283.15, 313.15];
        let s3: Vec<f64> = t3.iter().map(|&t| truth.counts(t)).collect();
        let c = fit_planck(&t3, &s3).unwrap();
        for t in [240.0, 260.0, 300.0, 330.0] {
            assert!((c.temperature_k(truth.counts(t)) - t).abs() < 1e-6, "{c:?}");
        }
        let truth = PlanckCurve { f: 0.9, ..truth };
        let t6 = [243.15, 258.15, 273.15, 288.15, 303.15, 318.15];
        let s6: Vec<f64> = t6.iter().map(|&t| truth.counts(t)).collect();
        let c = fit_planck(&t6, &s6).unwrap();
        for t in [245.0, 280.0, 315.0] {
            assert!((c.temperature_k(truth.counts(t)) - t).abs() < 1e-3, "{c:?}");
        }
        assert!(fit_planck(&t3[..2], &s3[..2]).is_err());
    }
}
