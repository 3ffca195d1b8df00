//! Chessboard-corner candidates: a saddle response (negative Hessian determinant of
//! the smoothed image), non-maximum suppression, and a ring test that keeps only
//! X-junctions (exactly four bright/dark transitions on a circle, the two bright
//! arcs roughly opposite) and measures the two grid-line directions through them.
//! All of it is rotation invariant.

use irfront_core::Image;

use super::filter::bilinear;

/// A candidate X-junction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Candidate {
    /// Position, pixels (centres at integers).
    pub p: [f64; 2],
    /// Saddle response (larger is stronger).
    pub response: f32,
    /// Unit directions of the two lines through the junction.
    pub dirs: [[f64; 2]; 2],
}

/// Non-maximum-suppression radius, pixels.
const NMS_RADIUS: usize = 3;
/// Ring radius of the X-junction test, pixels.
const RING_RADIUS: f64 = 4.5;
/// Samples on the ring.
const RING_SAMPLES: usize = 64;

/// Saddle response `Ixy² − Ixx·Iyy` of the (already smoothed) image.
pub(crate) fn saddle_response(b: &Image<f32>) -> Image<f32> {
    let (w, h) = b.size();
    let mut r = Image::new(w, h, 0.0f32);
    if w < 3 || h < 3 {
        return r;
    }
    for y in 1..h - 1 {
        let (up, mid, dn) = (b.row(y - 1), b.row(y), b.row(y + 1));
        let out = r.row_mut(y);
        for x in 1..w - 1 {
            let ixx = mid[x + 1] - 2.0 * mid[x] + mid[x - 1];
            let iyy = dn[x] - 2.0 * mid[x] + up[x];
            let ixy = 0.25 * (dn[x + 1] - dn[x - 1] - up[x + 1] + up[x - 1]);
            out[x] = ixy * ixy - ixx * iyy;
        }
    }
    r
}

/// Local maxima of `r` (strictly greater than earlier neighbours, not less than
/// later ones, so plateaus give one point), positive, away from the border.
/// Sorted strongest first.
pub(crate) fn local_maxima(r: &Image<f32>, border: usize) -> Vec<([usize; 2], f32)> {
    let (w, h) = r.size();
    let rad = NMS_RADIUS;
    let b = border.max(rad);
    let mut out = Vec::new();
    if w <= 2 * b || h <= 2 * b {
        return out;
    }
    for y in b..h - b {
        for x in b..w - b {
            let v = r.get(x, y);
            if v <= 0.0 {
                continue;
            }
            let mut is_max = true;
            'win: for yy in y - rad..=y + rad {
                let row = r.row(yy);
                for (xx, &u) in row.iter().enumerate().take(x + rad + 1).skip(x - rad) {
                    let earlier = (yy, xx) < (y, x);
                    if u > v || (earlier && u == v) {
                        is_max = false;
                        break 'win;
                    }
                }
            }
            if is_max {
                out.push(([x, y], v));
            }
        }
    }
    out.sort_by(|a, b| b.1.total_cmp(&a.1));
    out
}

/// The ring test at `p` on the smoothed image: `Some(line directions)` for an
/// X-junction, `None` otherwise.
pub(crate) fn ring_test(b: &Image<f32>, p: [f64; 2]) -> Option<[[f64; 2]; 2]> {
    let n = RING_SAMPLES;
    let mut v = [0.0f32; RING_SAMPLES];
    for (k, s) in v.iter_mut().enumerate() {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        *s = bilinear(
            b,
            p[0] + RING_RADIUS * a.cos(),
            p[1] + RING_RADIUS * a.sin(),
        );
    }
    let (lo, hi) = v
        .iter()
        .fold((f32::MAX, f32::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    if hi - lo <= 0.0 {
        return None;
    }
    let mid = 0.5 * (lo + hi);
    // Transition angles (linear interpolation between samples).
    let mut trans = [0.0f64; 4];
    let mut nt = 0;
    for k in 0..n {
        let (a, c) = (v[k] - mid, v[(k + 1) % n] - mid);
        if (a > 0.0) != (c > 0.0) {
            if nt == 4 {
                return None;
            }
            let f = (a / (a - c)) as f64;
            trans[nt] = std::f64::consts::TAU * (k as f64 + f) / n as f64;
            nt += 1;
        }
    }
    if nt != 4 {
        return None;
    }
    // Each arc at least 1/10 of the ring; opposite transitions roughly opposite.
    let pi = std::f64::consts::PI;
    for k in 0..4 {
        let d = (trans[(k + 1) % 4] - trans[k]).rem_euclid(std::f64::consts::TAU);
        if d < std::f64::consts::TAU / 10.0 {
            return None;
        }
    }
    let mut dirs = [[0.0; 2]; 2];
    for (k, d) in dirs.iter_mut().enumerate() {
        let opp = (trans[k + 2] - trans[k]).rem_euclid(std::f64::consts::TAU);
        if (opp - pi).abs() > pi / 4.0 {
            return None;
        }
        // Mean direction of the two half-lines (doubled-angle average).
        let (a1, a2) = (trans[k], trans[k + 2] - pi);
        let (s, c) = (
            (2.0 * a1).sin() + (2.0 * a2).sin(),
            (2.0 * a1).cos() + (2.0 * a2).cos(),
        );
        let a = 0.5 * s.atan2(c);
        *d = [a.cos(), a.sin()];
    }
    Some(dirs)
}

/// Candidates on the smoothed image `b`: local maxima of the saddle response above
/// a fraction of the typical strong response that pass the ring test, strongest
/// first, at most `max_out`. `expected` is the number of corners sought.
pub(crate) fn candidates(b: &Image<f32>, expected: usize, max_out: usize) -> Vec<Candidate> {
    let r = saddle_response(b);
    let border = RING_RADIUS.ceil() as usize + 2;
    let maxima = local_maxima(&r, border);
    if maxima.is_empty() {
        return Vec::new();
    }
    let k = (expected / 2).clamp(1, maxima.len()) - 1;
    let thresh = 0.08 * maxima[k].1;
    let mut out = Vec::new();
    for &([x, y], resp) in &maxima {
        if resp < thresh || out.len() >= max_out {
            break;
        }
        let p = [x as f64, y as f64];
        if let Some(dirs) = ring_test(b, p) {
            out.push(Candidate {
                p,
                response: resp,
                dirs,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An ideal X-junction at (20.3, 19.6), rotated by 30°.
    fn x_junction() -> Image<f32> {
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let mut img = Image::new(40, 40, 0.0f32);
        for y in 0..40 {
            for x in 0..40 {
                let (dx, dy) = (x as f64 - 20.3, y as f64 - 19.6);
                let (u, v) = (c * dx + s * dy, -s * dx + c * dy);
                img.set(x, y, if (u > 0.0) == (v > 0.0) { 1.0 } else { 0.0 });
            }
        }
        super::super::filter::gaussian_blur(&img, 1.5)
    }

    #[test]
    fn finds_rotated_junction_and_its_lines() {
        let b = x_junction();
        let c = candidates(&b, 1, 10);
        assert_eq!(c.len(), 1, "{c:?}");
        assert!((c[0].p[0] - 20.3).abs() <= 1.0 && (c[0].p[1] - 19.6).abs() <= 1.0);
        for d in c[0].dirs {
            let a = d[1].atan2(d[0]).to_degrees().rem_euclid(90.0);
            assert!((a - 30.0).abs() < 4.0, "{a}");
        }
    }

    #[test]
    fn rejects_l_corner() {
        let mut img = Image::new(40, 40, 0.0f32);
        for y in 20..40 {
            for x in 20..40 {
                img.set(x, y, 1.0);
            }
        }
        let b = super::super::filter::gaussian_blur(&img, 1.5);
        assert!(ring_test(&b, [19.5, 19.5]).is_none());
    }
}
