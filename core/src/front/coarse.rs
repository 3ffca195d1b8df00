//! The coarse pass and the per-row decision: how the detector knows when it cannot see.
//!
//! **Why.** The paper's chain low-passes at a 2 mm cutoff wavelength (σ ≈ 0.37 mm): right
//! for a well-heated wing, where it keeps the crossflow teeth sharp, but at a weak
//! laminar–turbulent step (contrast-to-noise ratio, step / NETD, below ~8) the noise
//! gradient of one row beats the front's and the iterative selection accepts noise as
//! confidently as a front (simulator sweep, `tests/tests/front_cnr.rs`: at CNR 6 the
//! per-frame median error went from 0.5 mm on half the sweep's seeds to 120 mm on others,
//! every row "decided").
//!
//! **Coarse pass.** The same chain (equalisation, median, low-pass, Sobel on the
//! characteristic angles, wedge-penalised selection) on the grid decimated 2 × 2 with a
//! low-pass of σ = [`COARSE_SIGMA_MM`]: about 25 sensor-pixel samples per decision
//! instead of one, so a step of CNR 3 stands well clear of its noise, at the price of
//! a blunter tooth tip.
//!
//! **Confidence.** For each row and either scale, the feature at the selected point
//! divided by the row's mean feature (the feature is a rectified gradient: in noise its
//! mean is its scale; the front occupies a few cells of a row of hundreds, so it hardly
//! moves the mean). A ratio of [`CONFIDENT_RATIO`] is beyond what the largest of a
//! row's noise maxima reach only in a few per cent of rows (measured on the sweep at
//! CNR 0.5, where the front is invisible: 3 % of rows pass the ratio alone, 0.5 % with the
//! support test below). The ratio is compressed by the equalisation (median 5 at CNR 3,
//! 8 at CNR 12 on the coarse pass), so it is a gate, not a measure of the CNR.
//!
//! "Confident" also needs support along the span ([`supported`]): a front is a line,
//! noise maxima are not.
//!
//! **Decision per grid row.**
//! 1. the fine point confident at [`FINE_ALONE_RATIO`] with support → the fine point,
//!    whatever the coarse pass says (narrow teeth the coarse pass cannot resolve);
//! 2. coarse point confident, the fine point within [`WINDOW_MM`] of the coarse front
//!    (of the interval between the two coarse rows either side: along a steep tooth edge
//!    they differ by several mm) and confident → the fine point;
//! 3. coarse point confident otherwise → the strongest fine local maximum within that
//!    window if it is confident, else the coarse front interpolated at the row (coarse
//!    precision, still the front);
//! 4. otherwise the row is **undecided**: no point, counted, never a guess.
//!
//! A span-wise median of the decided points then removes isolated outliers, as the
//! selection's own. A frame with fewer than [`MIN_ROWS_DECIDED`] of its rows decided
//! has no front (it does not count as used in the burst).

use rayon::prelude::*;

use crate::image::Image;

/// Low-pass σ of the coarse pass, mm (on the 2 × 2-decimated grid).
pub const COARSE_SIGMA_MM: f64 = 1.5;

/// Feature at the point over the row's mean feature at which a point is confident.
pub const CONFIDENT_RATIO: f32 = 4.5;

/// A fine point without a confident coarse point must reach this ratio.
pub const FINE_ALONE_RATIO: f32 = 5.0;

/// A frame with fewer of its rows (with data) decided than this fraction shows no
/// front at all: a handful of points is no basis for a location (on pure noise the
/// support test still lets ~0.5 % of rows through, mostly on spar-band edges).
pub const MIN_ROWS_DECIDED: f64 = 0.1;

/// Half-width of the window about the coarse point in which fine points are kept, mm.
pub const WINDOW_MM: f64 = 3.0;

/// Neighbouring rows (either side) looked at by [`supported`].
pub const SUPPORT_ROWS: usize = 4;

/// Whether point `pos[k]` is supported by its neighbours: at least [`SUPPORT_ROWS`] of
/// the rows within ±[`SUPPORT_ROWS`] hold a point inside the cone `|Δx| ≤ margin +
/// slope·|Δrow|` that a front segment along the characteristics can reach. An isolated
/// noise maximum, however strong, has none.
pub fn supported(pos: &[f32], k: usize, slope: f32, margin: f32) -> bool {
    let x = pos[k];
    if !x.is_finite() {
        return false;
    }
    let lo = k.saturating_sub(SUPPORT_ROWS);
    let hi = (k + SUPPORT_ROWS + 1).min(pos.len());
    let mut n = 0;
    for (j, &v) in pos.iter().enumerate().take(hi).skip(lo) {
        if j != k && v.is_finite() && (v - x).abs() <= margin + slope * k.abs_diff(j) as f32 {
            n += 1;
        }
    }
    n >= SUPPORT_ROWS
}

/// Decimates `src` by 2 × 2 block means into `dst` (`dst` is `⌊w/2⌋ × ⌊h/2⌋`); a block
/// with any NaN is NaN (the mask stays conservative). Rows in parallel.
pub fn decimate2(src: &Image<f32>, dst: &mut Image<f32>) {
    let (w2, h2) = dst.size();
    if w2 == 0 || h2 == 0 {
        return;
    }
    dst.as_mut_slice()
        .par_chunks_mut(w2)
        .enumerate()
        .for_each(|(i, o)| {
            let (ra, rb) = (src.row(2 * i), src.row(2 * i + 1));
            for (j, v) in o.iter_mut().enumerate() {
                *v = 0.25 * (ra[2 * j] + ra[2 * j + 1] + rb[2 * j] + rb[2 * j + 1]);
            }
        });
}

/// Lanes of [`row_mean`]'s accumulators (a vector's worth: the loop vectorises).
const LANES: usize = 8;

/// The mean of the positive values of `row` (the feature is 0 outside the valid mask:
/// only cells that hold one count), 0 for an empty row. Branch-free lane sums.
fn row_mean(row: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    let mut cnt = [0u32; LANES];
    let chunks = row.chunks_exact(LANES);
    let rest = chunks.remainder();
    for ch in chunks {
        for l in 0..LANES {
            acc[l] += ch[l];
            cnt[l] += u32::from(ch[l] > 0.0);
        }
    }
    let mut s: f32 = acc.iter().sum();
    let mut n: u32 = cnt.iter().sum();
    for &v in rest {
        s += v;
        n += u32::from(v > 0.0);
    }
    if n > 0 { s / n as f32 } else { 0.0 }
}

/// Per row, the mean of the feature over the cells that hold one (0 where the row is
/// empty). Rows in parallel.
pub fn row_means(feature: &Image<f32>, out: &mut [f32]) {
    let h = feature.height().min(out.len());
    out[..h]
        .par_iter_mut()
        .enumerate()
        .for_each(|(i, m)| *m = row_mean(feature.row(i)));
}

/// The feature at fractional column `x` of row `i` (nearest cell), 0 outside.
#[inline]
pub fn feature_at(feature: &Image<f32>, x: f32, i: usize) -> f32 {
    if !x.is_finite() || x < 0.0 {
        return 0.0;
    }
    let j = (x + 0.5) as usize;
    if j >= feature.width() || i >= feature.height() {
        return 0.0;
    }
    feature.row(i)[j]
}

/// The confidence of point `x` on row `i`: the feature there over the row's mean
/// feature `noise[i]` (0 where there is neither).
#[inline]
pub fn confidence(feature: &Image<f32>, noise: &[f32], x: f32, i: usize) -> f32 {
    feature_at(feature, x, i) / noise[i].max(f32::MIN_POSITIVE)
}

/// The strongest local maximum of row `i` of `feature` in columns `[lo, hi]`,
/// sub-cell by a parabola: `(column, strength)`, or `None` if there is none.
pub fn window_peak(feature: &Image<f32>, i: usize, lo: f32, hi: f32) -> Option<(f32, f32)> {
    let w = feature.width();
    if w < 3 || !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let a = (lo.floor().max(1.0)) as usize;
    let b = (hi.ceil() as usize).min(w - 2);
    let row = feature.row(i);
    let mut best: Option<(usize, f32)> = None;
    for j in a..=b.max(a.min(w - 2)) {
        if j > b {
            break;
        }
        let v = row[j];
        if v > 0.0 && v > row[j - 1] && v >= row[j + 1] && best.is_none_or(|(_, s)| v > s) {
            best = Some((j, v));
        }
    }
    let (j, v) = best?;
    let (l, r) = (row[j - 1], row[j + 1]);
    let den = l - 2.0 * v + r;
    let off = if den < 0.0 {
        (0.5 * (l - r) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Some((j as f32 + off, v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimate_averages_blocks_and_keeps_nan() {
        let mut s = Image::new(5, 4, 1.0f32);
        s.set(0, 0, 5.0);
        s.set(3, 2, f32::NAN);
        let mut d = Image::new(2, 2, 0.0f32);
        decimate2(&s, &mut d);
        assert_eq!(d.get(0, 0), 2.0);
        assert_eq!(d.get(1, 0), 1.0);
        assert!(d.get(1, 1).is_nan());
        assert_eq!(d.get(0, 1), 1.0);
    }

    #[test]
    fn window_peak_finds_the_local_maximum_inside() {
        let mut f = Image::new(20, 1, 0.1f32);
        f.set(4, 0, 5.0);
        f.set(11, 0, 1.0);
        f.set(12, 0, 2.0);
        f.set(13, 0, 1.0);
        let (x, s) = window_peak(&f, 0, 8.0, 16.0).unwrap();
        assert!((x - 12.0).abs() < 1e-6 && s == 2.0);
        assert!(window_peak(&f, 0, 15.0, 18.0).is_none());
        let mut m = [0.0f32];
        row_means(&f, &mut m);
        assert!(m[0] > 0.1 && m[0] < 1.0);
    }

    #[test]
    fn support_needs_a_consistent_neighbourhood() {
        let nan = f32::NAN;
        let line = [10.0, 10.5, 11.0, 11.0, 30.0, 11.5, 12.0, 12.0, 12.5];
        assert!(supported(&line, 3, 0.5, 1.0));
        assert!(!supported(&line, 4, 0.5, 1.0));
        let sparse = [nan, nan, 10.0, nan, 10.0, nan, nan, nan, nan];
        assert!(!supported(&sparse, 4, 0.5, 1.0));
    }
}
