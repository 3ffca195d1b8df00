//! [`find_chessboard_corners`]: X-junction candidates → lattice growing → ordering →
//! sub-pixel refinement.

use std::collections::HashMap;
use std::path::PathBuf;

use irfront_core::Image;

use super::IntrinsicsError;
use super::filter::gaussian_blur;
use super::lattice::{grow, order, order_partial};
use super::saddle::candidates;
use super::subpix::{gradients, refine};
use super::symmetry::refine_symmetric;

/// Smoothing before the saddle response and ring test, pixels.
const RESPONSE_SIGMA: f64 = 1.5;
/// Smoothing before the sub-pixel gradients, pixels.
const SUBPIX_SIGMA: f64 = 1.0;
/// Whether the point-symmetry stage runs after gradient orthogonality.
const USE_SYMMETRY: bool = true;
/// Seeds tried, strongest first.
const MAX_SEEDS: usize = 12;
/// Band along the image border where no candidate is detected (ring radius + 2),
/// pixels.
const BORDER_BAND_PX: f64 = 7.0;
/// Farthest the gradient-orthogonality stage may move a saddle candidate, pixels.
const MAX_STAGE_ONE_WALK_PX: f64 = 2.0;

/// Whether the lattice `grid` (of at least 4 corners) would continue past the
/// image border: some corner is closer to the border than one lattice step plus
/// the band where no candidate can be detected.
fn reaches_border(
    cand: &[super::saddle::Candidate],
    grid: &HashMap<(i32, i32), usize>,
    w: usize,
    h: usize,
) -> bool {
    if grid.len() < 4 {
        return false;
    }
    grid.iter().any(|(&(i, j), &k)| {
        let p = cand[k].p;
        let step = [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .filter_map(|&(di, dj)| grid.get(&(i + di, j + dj)))
            .map(|&q| (cand[q].p[0] - p[0]).hypot(cand[q].p[1] - p[1]))
            .fold(f64::MAX, f64::min);
        if step == f64::MAX {
            return false;
        }
        let border = p[0]
            .min(p[1])
            .min(w as f64 - 1.0 - p[0])
            .min(h as f64 - 1.0 - p[1]);
        border < step + BORDER_BAND_PX
    })
}

/// The refinement window's half-size at corner `k` of the ordered lattice `pts`:
/// half the smallest height of the four parallelograms (squares) around it, so the
/// window holds the two edges through the corner and nothing of the squares'
/// far sides, however foreshortened or acute the squares are; 2..=16 px.
fn window_half(pts: &[[f64; 2]], cols: usize, rows: usize, k: usize) -> usize {
    let (r, c) = ((k / cols) as i64, (k % cols) as i64);
    let p = pts[k];
    let at = |rr: i64, cc: i64| {
        (rr >= 0 && cc >= 0 && (rr as usize) < rows && (cc as usize) < cols)
            .then(|| pts[rr as usize * cols + cc as usize])
            .filter(|q| !super::is_missing(q))
    };
    let mut h = f64::MAX;
    for (dr, dc) in [(0i64, 1i64), (0, -1), (1, 0), (-1, 0)] {
        // The step along one axis and the two steps along the other around it.
        let Some(a) = at(r + dr, c + dc) else {
            continue;
        };
        let a = [a[0] - p[0], a[1] - p[1]];
        let la = a[0].hypot(a[1]);
        h = h.min(la);
        for (er, ec) in [(dc, dr), (-dc, -dr)] {
            if let Some(b) = at(r + er, c + ec) {
                let b = [b[0] - p[0], b[1] - p[1]];
                let area = (a[0] * b[1] - a[1] * b[0]).abs();
                h = h.min(area / la.max(1e-9));
            }
        }
    }
    ((0.5 * h).round() as usize).clamp(2, 16)
}

fn not_found(cols: usize, rows: usize, reason: String) -> IntrinsicsError {
    IntrinsicsError::BoardNotFound {
        path: PathBuf::from("<image>"),
        cols,
        rows,
        reason,
    }
}

/// Finds the `cols × rows` inner corners of a chessboard in `img`, to sub-pixel
/// accuracy, in pixel coordinates with pixel centres at integers (FORMAT.md §1).
///
/// Order: row-major, corner `k = r·cols + c` at board coordinates `(c·S, r·S, 0)`
/// (what [`super::calibrate`] assumes); the board's first axis turned toward its
/// second is clockwise in the image, and corner 0 is, of the labellings allowed by
/// that, the one nearest the image's top-left (smallest u + v). The intensity scale
/// does not matter; either square colour may come first. Works at any in-plane
/// rotation; tested down to 8 px squares, and with uneven heating (a shading
/// ramp), blur σ 2.5 px, tilts of 50° and SNR 10.
///
/// Errors: [`IntrinsicsError::BoardNotFound`] (path `<image>`; see
/// [`IntrinsicsError::with_path`]), also for a board partly outside the image
/// (see [`find_chessboard_corners_partial`]).
pub fn find_chessboard_corners(
    img: &Image<f32>,
    cols: usize,
    rows: usize,
) -> Result<Vec<[f64; 2]>, IntrinsicsError> {
    detect(img, cols, rows, false)
}

/// [`find_chessboard_corners`], and a board partly outside the image too (its
/// largest lattice reaching the image border; corners missing inside the lattice's
/// extent are allowed): when the corners found form one lattice of at least half
/// the board that can be placed on the `cols × rows` board in only one way with
/// every other corner outside the image (see `order_partial` in `lattice.rs`),
/// the corners not found are [`super::MISSING`] and the rest are labelled and
/// refined as on a whole board. Otherwise `BoardNotFound` with the reason.
pub fn find_chessboard_corners_partial(
    img: &Image<f32>,
    cols: usize,
    rows: usize,
) -> Result<Vec<[f64; 2]>, IntrinsicsError> {
    detect(img, cols, rows, true)
}

fn detect(
    img: &Image<f32>,
    cols: usize,
    rows: usize,
    allow_partial: bool,
) -> Result<Vec<[f64; 2]>, IntrinsicsError> {
    if cols < 2 || rows < 2 {
        return Err(IntrinsicsError::InvalidArgument(format!(
            "board must have at least 2x2 inner corners, got {cols}x{rows}"
        )));
    }
    let n = cols * rows;
    let b = gaussian_blur(img, RESPONSE_SIGMA);
    let cand = candidates(&b, n, 6 * n + 100);
    let mut best: HashMap<(i32, i32), usize> = HashMap::new();
    let mut ordered = None;
    for seed in 0..cand.len().min(MAX_SEEDS) {
        let grid = grow(&cand, seed);
        if cand.len() >= n
            && let Some(idx) = order(&cand, &grid, cols, rows)
        {
            ordered = Some(idx.into_iter().map(Some).collect::<Vec<_>>());
            break;
        }
        if grid.len() > best.len() {
            best = grid;
        }
    }
    let (w, h) = img.size();
    let mut partial_reason = None;
    if ordered.is_none() && allow_partial && reaches_border(&cand, &best, w, h) {
        match order_partial(&cand, &best, cols, rows, (w, h), BORDER_BAND_PX) {
            Ok(idx) => ordered = Some(idx),
            Err(r) => partial_reason = Some(r),
        }
    }
    let Some(idx) = ordered else {
        let reason = if let Some(r) = partial_reason {
            format!("board partly outside the image, not used: {r}")
        } else if reaches_border(&cand, &best, w, h) {
            format!(
                "board partly outside the image: the largest corner lattice has {} of its {n} corners and reaches the image border (find_chessboard_corners_partial may use it)",
                best.len()
            )
        } else if cand.len() < n {
            format!(
                "only {} corner candidates, need {n} (board hidden, too small or too blurred?)",
                cand.len()
            )
        } else {
            format!(
                "largest corner lattice has {} corners, not a {cols}x{rows} grid",
                best.len()
            )
        };
        return Err(not_found(cols, rows, reason));
    };
    // Window half-size from the local spacing: large for noise averaging, but well
    // inside the neighbouring squares.
    let sm = gaussian_blur(img, SUBPIX_SIGMA);
    let (gx, gy) = gradients(&sm);
    let pts: Vec<[f64; 2]> = idx
        .iter()
        .map(|k| k.map_or(super::MISSING, |k| cand[k].p))
        .collect();
    let mut out = Vec::with_capacity(n);
    for (k, &p) in pts.iter().enumerate() {
        if super::is_missing(&p) {
            out.push(p);
            continue;
        }
        let half = window_half(&pts, cols, rows, k);
        // Stage one, gradient orthogonality, may slide along an edge where the
        // squares are thin and acute (a board tilted 60°): the saddle candidate is
        // within ~1 px, so a longer walk is discarded.
        let q = refine(&gx, &gy, p, half)
            .filter(|q| (q[0] - p[0]).hypot(q[1] - p[1]) <= MAX_STAGE_ONE_WALK_PX)
            .unwrap_or(p);
        // Stage two: point symmetry (lower noise); keep stage one if it fails.
        let q = if USE_SYMMETRY {
            refine_symmetric(&sm, &gx, &gy, q, half).unwrap_or(q)
        } else {
            q
        };
        out.push(q);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_constant_and_noise_images_are_not_found_without_panicking() {
        for (w, h) in [(1, 1), (2, 3), (7, 7), (64, 48)] {
            let img = Image::new(w, h, 0.5f32);
            let e = find_chessboard_corners(&img, 4, 3).unwrap_err();
            assert!(matches!(e, IntrinsicsError::BoardNotFound { .. }), "{e}");
        }
        // Pseudo-random texture: no lattice.
        let mut s = 7u32;
        let px = (0..128 * 96)
            .map(|_| {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (s >> 8) as f32 / (1 << 24) as f32
            })
            .collect();
        let img = Image::from_vec(128, 96, px).unwrap();
        assert!(find_chessboard_corners(&img, 7, 5).is_err());
        assert!(matches!(
            find_chessboard_corners(&img, 1, 5),
            Err(IntrinsicsError::InvalidArgument(_))
        ));
    }
}
