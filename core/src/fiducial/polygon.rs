//! From a traced border to a coarse quadrilateral: closed Ramer–Douglas–Peucker, the
//! peeled-corner repair (a pentagon with one short side becomes the quad of its four
//! long sides), and the acceptance tests of §5.1 (fit error, concavity — a square
//! always projects to a *convex* quad, so concave ones are rejected —, skew, size).

use heapless::Vec as HVec;

use super::config::FiducialConfig;

/// Most polygon vertices RDP may produce before the contour is given up on.
pub const MAX_POLY: usize = 8;

/// Why a contour did not become a quad (counted in the detector's statistics).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reject {
    /// Not four sides (after the peeled-corner repair).
    NotQuad,
    /// Not convex.
    Concave,
    /// A side outside the size limits.
    Size,
    /// An angle or side ratio too extreme.
    Skew,
    /// The contour strays too far from the quad.
    FitError,
}

fn dist_to_line(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = (dx * dx + dy * dy).sqrt();
    if l < 1e-12 {
        return ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2)).sqrt();
    }
    ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / l
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 < 1e-12 {
        0.0
    } else {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    };
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

fn pt(p: [i32; 2]) -> [f64; 2] {
    [p[0] as f64, p[1] as f64]
}

fn farthest_from(pts: &[[i32; 2]], a: [i32; 2]) -> usize {
    let mut best = (0, -1i64);
    for (i, p) in pts.iter().enumerate() {
        let d = (p[0] - a[0]) as i64 * (p[0] - a[0]) as i64
            + (p[1] - a[1]) as i64 * (p[1] - a[1]) as i64;
        if d > best.1 {
            best = (i, d);
        }
    }
    best.0
}

/// Closed Ramer–Douglas–Peucker with tolerance `eps` px. The split starts from the
/// contour's two mutually far points (hull vertices, so corners of a quad). Returns
/// `false` if more than [`MAX_POLY`] vertices would be needed.
pub fn rdp_closed(pts: &[[i32; 2]], eps: f64, out: &mut HVec<[f64; 2], MAX_POLY>) -> bool {
    out.clear();
    let n = pts.len();
    if n < 4 {
        return false;
    }
    let a = farthest_from(pts, pts[0]);
    let b = farthest_from(pts, pts[a]);
    // Work in indices relative to `a`, so the loop is [0, n) with 0 ≡ n.
    let at = |k: usize| pt(pts[(a + k) % n]);
    let rb = (b + n - a) % n;
    if rb == 0 {
        return false;
    }
    let mut keep: HVec<usize, MAX_POLY> = HVec::new();
    let mut stack: HVec<(usize, usize), 32> = HVec::new();
    if keep.push(0).is_err() || keep.push(rb).is_err() {
        return false;
    }
    let _ = stack.push((0, rb));
    let _ = stack.push((rb, n));
    while let Some((i, j)) = stack.pop() {
        if j <= i + 1 {
            continue;
        }
        let (pa, pb) = (at(i), at(j));
        let mut best = (i, 0.0f64);
        for k in i + 1..j {
            let d = dist_to_line(at(k), pa, pb);
            if d > best.1 {
                best = (k, d);
            }
        }
        if best.1 > eps {
            if keep.push(best.0).is_err() {
                return false;
            }
            if stack.push((i, best.0)).is_err() || stack.push((best.0, j)).is_err() {
                return false;
            }
        }
    }
    keep.sort_unstable();
    for &k in &keep {
        let _ = out.push(at(k));
    }
    true
}

fn intersect(a0: [f64; 2], a1: [f64; 2], b0: [f64; 2], b1: [f64; 2]) -> Option<[f64; 2]> {
    let (rx, ry) = (a1[0] - a0[0], a1[1] - a0[1]);
    let (sx, sy) = (b1[0] - b0[0], b1[1] - b0[1]);
    let den = rx * sy - ry * sx;
    if den.abs() < 1e-9 * (rx * rx + ry * ry).max(1e-12) {
        return None;
    }
    let t = ((b0[0] - a0[0]) * sy - (b0[1] - a0[1]) * sx) / den;
    Some([a0[0] + t * rx, a0[1] + t * ry])
}

/// Four corners from an RDP polygon: four vertices as they are; five when one side is
/// much shorter than the others (a peeled or clipped corner) by extending its two
/// neighbours to their intersection.
pub fn to_quad(poly: &[[f64; 2]]) -> Option<[[f64; 2]; 4]> {
    match poly.len() {
        4 => Some([poly[0], poly[1], poly[2], poly[3]]),
        5 => {
            let len = |i: usize| {
                let (p, q) = (poly[i], poly[(i + 1) % 5]);
                ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
            };
            let (mut short, mut total) = (0, 0.0);
            for i in 0..5 {
                total += len(i);
                if len(i) < len(short) {
                    short = i;
                }
            }
            if len(short) > 0.2 * total {
                return None;
            }
            // Side `short` runs poly[s] → poly[s+1]; replace both by the intersection
            // of sides s−1 and s+1.
            let s = short;
            let p = |k: usize| poly[(s + k) % 5];
            let c = intersect(p(4), p(0), p(1), p(2))?;
            Some([c, p(2), p(3), p(4)])
        }
        _ => None,
    }
}

/// Signed area on `(u, −v)` (positive = counterclockwise as displayed).
pub fn signed_area_displayed(q: &[[f64; 2]; 4]) -> f64 {
    let mut a = 0.0;
    for i in 0..4 {
        let (p, r) = (q[i], q[(i + 1) % 4]);
        a += p[0] * (-r[1]) - r[0] * (-p[1]);
    }
    0.5 * a
}

/// Puts the corners counterclockwise as displayed.
pub fn orient_ccw_displayed(q: &mut [[f64; 2]; 4]) {
    if signed_area_displayed(q) < 0.0 {
        q.swap(1, 3);
    }
}

/// Checks convexity, size and skew of a quad (any orientation).
pub fn check_shape(q: &[[f64; 2]; 4], cfg: &FiducialConfig) -> Result<(), Reject> {
    let mut sign = 0.0f64;
    let mut sides = [0.0f64; 4];
    for i in 0..4 {
        let (a, b, c) = (q[i], q[(i + 1) % 4], q[(i + 2) % 4]);
        let (e0, e1) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        let cross = e0[0] * e1[1] - e0[1] * e1[0];
        if cross == 0.0 || (sign != 0.0 && cross.signum() != sign) {
            return Err(Reject::Concave);
        }
        sign = cross.signum();
        sides[i] = (e0[0] * e0[0] + e0[1] * e0[1]).sqrt();
    }
    let (mn, mx) = sides
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
    if mn < cfg.min_side_px || mx > cfg.max_side_px {
        return Err(Reject::Size);
    }
    if mx > cfg.max_aspect * mn {
        return Err(Reject::Skew);
    }
    let cos_max = cfg.min_angle_deg.to_radians().cos();
    for i in 0..4 {
        let (a, b, c) = (q[(i + 3) % 4], q[i], q[(i + 1) % 4]);
        let (u, v) = ([a[0] - b[0], a[1] - b[1]], [c[0] - b[0], c[1] - b[1]]);
        let cos = (u[0] * v[0] + u[1] * v[1]) / (sides[(i + 3) % 4] * sides[i]);
        if cos.abs() > cos_max {
            return Err(Reject::Skew);
        }
    }
    Ok(())
}

/// RMS distance of the contour pixels from the quad's sides, px.
pub fn fit_rms(pts: &[[i32; 2]], q: &[[f64; 2]; 4]) -> f64 {
    if pts.is_empty() {
        return f64::INFINITY;
    }
    let mut s = 0.0;
    for &p in pts {
        let p = pt(p);
        let d = (0..4)
            .map(|i| dist_to_segment(p, q[i], q[(i + 1) % 4]))
            .fold(f64::INFINITY, f64::min);
        s += d * d;
    }
    (s / pts.len() as f64).sqrt()
}

/// Mean side length, px.
pub fn mean_side(q: &[[f64; 2]; 4]) -> f64 {
    (0..4)
        .map(|i| {
            let (p, r) = (q[i], q[(i + 1) % 4]);
            ((p[0] - r[0]).powi(2) + (p[1] - r[1]).powi(2)).sqrt()
        })
        .sum::<f64>()
        / 4.0
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::rig::Polarity;

    fn square_contour(x0: i32, y0: i32, s: i32) -> std::vec::Vec<[i32; 2]> {
        let mut v = std::vec::Vec::new();
        for x in x0..x0 + s {
            v.push([x, y0]);
        }
        for y in y0..y0 + s {
            v.push([x0 + s, y]);
        }
        for x in (x0 + 1..=x0 + s).rev() {
            v.push([x, y0 + s]);
        }
        for y in (y0 + 1..=y0 + s).rev() {
            v.push([x0, y]);
        }
        v
    }

    #[test]
    fn square_reduces_to_four_corners() {
        let c = square_contour(10, 20, 30);
        let mut poly = HVec::new();
        assert!(rdp_closed(&c, 1.5, &mut poly));
        let mut q = to_quad(&poly).unwrap();
        orient_ccw_displayed(&mut q);
        assert!(signed_area_displayed(&q) > 0.0);
        let cfg = FiducialConfig::with_expected_side(Polarity::Bright, 30.0, 200, 200);
        assert_eq!(check_shape(&q, &cfg), Ok(()));
        assert!(fit_rms(&c, &q) < 0.1);
        for corner in [[10.0, 20.0], [40.0, 20.0], [40.0, 50.0], [10.0, 50.0]] {
            assert!(q.iter().any(|p| p == &corner), "{q:?}");
        }
    }

    #[test]
    fn concave_and_skewed_are_rejected() {
        let cfg = FiducialConfig::with_expected_side(Polarity::Bright, 30.0, 200, 200);
        let dart = [[0.0, 0.0], [40.0, 20.0], [0.0, 40.0], [12.0, 20.0]];
        assert_eq!(check_shape(&dart, &cfg), Err(Reject::Concave));
        let sliver = [[0.0, 0.0], [60.0, 0.0], [70.0, 10.0], [10.0, 10.0]];
        assert_eq!(check_shape(&sliver, &cfg), Err(Reject::Skew));
        let tiny = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]];
        assert_eq!(check_shape(&tiny, &cfg), Err(Reject::Size));
    }

    #[test]
    fn pentagon_with_short_side_is_repaired() {
        let poly = [
            [0.0, 0.0],
            [30.0, 0.0],
            [40.0, 10.0],
            [40.0, 40.0],
            [0.0, 40.0],
        ];
        let q = to_quad(&poly).unwrap();
        assert!(
            q.iter()
                .any(|p| (p[0] - 40.0).abs() < 1e-9 && p[1].abs() < 1e-9)
        );
    }
}
