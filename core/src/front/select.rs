//! Iterative selection of the front from the feature image (paper §6), with
//! turbulent-wedge suppression and a span-wise median.
//!
//! Each grid row keeps its [`MAX_CANDIDATES_PER_ROW`] strongest local maxima of the
//! feature along x (sub-pixel by a parabola). Then, repeatedly, the strongest remaining
//! candidate over all undecided rows is accepted as its row's front point, and every
//! other row is told where the characteristic lines cast by that point run: from an
//! accepted point (x₀, z₀), the region between the lines at ±α upstream and downstream,
//! `|x − x₀| > |z − z₀| / tan α`, is a turbulent wedge (downstream) or must be laminar
//! (upstream), so a front point there is unlikely. The admissible band of each row is
//! the intersection of these bands (an interval, updated in O(rows) per acceptance);
//! candidates outside it are scaled by [`SelectConfig::penalty`]. Selection goes on at
//! successively lower (penalised) intensities until every row is decided or the raw
//! strength of its best candidate is below the noise floor, which leaves the row
//! without a front. A mild
//! median along the span then removes isolated outliers.

use rayon::prelude::*;

use crate::image::Image;

/// Candidates kept per grid row.
pub const MAX_CANDIDATES_PER_ROW: usize = 8;

/// Longest span-wise median window (rows).
pub const MAX_MEDIAN_WINDOW: usize = 33;

/// Selection parameters, in grid pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SelectConfig {
    /// Admissible |dx/dz| between a row and an accepted point: `slack / tan α`.
    pub slope_limit: f32,
    /// Extra admissible |dx| (grid pixels) on top of the slope.
    pub margin_px: f32,
    /// Factor applied to a candidate outside its row's admissible band.
    pub penalty: f32,
    /// Noise floor as a fraction of the 75th percentile of the per-row maxima.
    pub floor_fraction: f32,
    /// Half-width (rows) of the span-wise median.
    pub median_half: usize,
}

#[derive(Debug, Clone, Copy, Default)]
struct Cand {
    x: f32,
    s: f32,
}

/// The selection stage; owns fixed per-row storage.
#[derive(Debug, Clone)]
pub struct Selector {
    cfg: SelectConfig,
    cands: Vec<[Cand; MAX_CANDIDATES_PER_ROW]>,
    ncand: Vec<u8>,
    lo: Vec<f32>,
    hi: Vec<f32>,
    best: Vec<f32>,
    best_x: Vec<f32>,
    best_raw: Vec<f32>,
    decided: Vec<bool>,
    tmp: Vec<f32>,
    front: Vec<f32>,
    /// Tests only: update every row's band per accepted point (the original rule).
    full_rescan: bool,
    /// Max tree over rows of (key, row): key = penalised best strength of a decidable
    /// row, −1 otherwise; leftmost row wins ties (as the linear scan it replaces).
    tree: Vec<(f32, u32)>,
    leaves: usize,
    floor: f32,
}

/// The larger key, the left one on ties.
#[inline]
fn pick(a: (f32, u32), b: (f32, u32)) -> (f32, u32) {
    if b.0 > a.0 { b } else { a }
}

/// What the selection did on one frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SelectOutcome {
    /// Rows that received a front point (before the span median).
    pub decided: usize,
    /// Accept iterations run.
    pub iterations: usize,
    /// The noise floor used (feature units, per mm).
    pub noise_floor: f32,
}

impl Selector {
    /// For a grid of `rows` rows.
    pub fn new(rows: usize, cfg: SelectConfig) -> Self {
        Self {
            cfg,
            cands: vec![[Cand::default(); MAX_CANDIDATES_PER_ROW]; rows],
            ncand: vec![0; rows],
            lo: vec![0.0; rows],
            hi: vec![0.0; rows],
            best: vec![0.0; rows],
            best_x: vec![0.0; rows],
            best_raw: vec![0.0; rows],
            decided: vec![false; rows],
            tmp: vec![0.0; rows],
            front: vec![f32::NAN; rows],
            full_rescan: false,
            tree: vec![(-1.0, 0); 2 * rows.next_power_of_two().max(1)],
            leaves: rows.next_power_of_two().max(1),
            floor: 0.0,
        }
    }

    /// Bytes of storage held.
    pub fn scratch_bytes(&self) -> usize {
        let r = self.ncand.len();
        r * (std::mem::size_of::<[Cand; MAX_CANDIDATES_PER_ROW]>() + 1 + 7 * 4 + 1)
            + self.tree.capacity() * std::mem::size_of::<(f32, u32)>()
    }

    /// The selected front, fractional column per row (NaN = none), after [`Self::run`].
    pub fn front_columns(&self) -> &[f32] {
        &self.front
    }

    /// Collects the candidates of every row from the feature image.
    fn find_candidates(&mut self, feature: &Image<f32>) {
        let w = feature.width();
        self.cands
            .par_iter_mut()
            .zip(self.ncand.par_iter_mut())
            .enumerate()
            .for_each(|(i, (c, n))| {
                let row = feature.row(i);
                let mut k = 0usize;
                // Blocks of 64: a branch-free (vectorised) pre-filter of local maxima
                // above the current admission threshold, then the exact test on the
                // few flagged pixels. The threshold only rises, so a stale one flags a
                // superset: same candidates as the plain scan.
                let end = w.saturating_sub(1);
                let mut j0 = 1;
                while j0 < end {
                    let nb = 64.min(end - j0);
                    let thr = if k == MAX_CANDIDATES_PER_ROW {
                        c[k - 1].s
                    } else {
                        0.0
                    };
                    let (ra, rb, rd) = (
                        &row[j0 - 1..j0 - 1 + nb],
                        &row[j0..j0 + nb],
                        &row[j0 + 1..j0 + 1 + nb],
                    );
                    // Flags as bytes (`&`, not `&&`: compares and ands in lanes); a
                    // bit-per-pixel mask built by shifts compiled to scalar code.
                    let mut flags = [0u8; 64];
                    for t in 0..nb {
                        flags[t] = ((rb[t] > thr) & (rb[t] > ra[t]) & (rb[t] >= rd[t])) as u8;
                    }
                    let mut mask = 0u64;
                    for (g, ch) in flags.chunks_exact(8).enumerate() {
                        let mut word = 0u64;
                        for (b, &f) in ch.iter().enumerate() {
                            word |= u64::from(f) << (8 * b);
                        }
                        // One bit per flagged pixel, in column order.
                        while word != 0 {
                            let b = word.trailing_zeros() as usize / 8;
                            word &= !(0xFFu64 << (8 * b));
                            mask |= 1u64 << (8 * g + b);
                        }
                    }
                    while mask != 0 {
                        let t = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let j = j0 + t;
                        let (a, b, d) = (row[j - 1], row[j], row[j + 1]);
                        if k == MAX_CANDIDATES_PER_ROW && b <= c[k - 1].s {
                            continue;
                        }
                        let den = a - 2.0 * b + d;
                        let off = if den < 0.0 {
                            (0.5 * (a - d) / den).clamp(-0.5, 0.5)
                        } else {
                            0.0
                        };
                        let cand = Cand {
                            x: j as f32 + off,
                            s: b,
                        };
                        // Insert keeping c[..k] sorted by decreasing strength.
                        let mut p = k.min(MAX_CANDIDATES_PER_ROW - 1);
                        if k < MAX_CANDIDATES_PER_ROW {
                            k += 1;
                        }
                        while p > 0 && c[p - 1].s < b {
                            c[p] = c[p - 1];
                            p -= 1;
                        }
                        c[p] = cand;
                    }
                    j0 += nb;
                }
                *n = k as u8;
            });
    }

    fn refresh_best(&mut self, i: usize) {
        let (lo, hi) = (self.lo[i], self.hi[i]);
        let mut best = 0.0f32;
        let mut bx = f32::NAN;
        let mut raw = 0.0f32;
        for c in &self.cands[i][..self.ncand[i] as usize] {
            let s = if c.x >= lo && c.x <= hi {
                c.s
            } else {
                c.s * self.cfg.penalty
            };
            if s > best {
                best = s;
                bx = c.x;
                raw = c.s;
            }
        }
        self.best[i] = best;
        self.best_x[i] = bx;
        self.best_raw[i] = raw;
        self.update_tree(i);
    }

    /// Re-keys row `i` in the max tree (O(log rows)).
    fn update_tree(&mut self, i: usize) {
        let ok = !self.decided[i] && self.best_raw[i] >= self.floor && self.best[i] > 0.0;
        let mut k = self.leaves + i;
        self.tree[k] = (if ok { self.best[i] } else { -1.0 }, i as u32);
        while k > 1 {
            k /= 2;
            self.tree[k] = pick(self.tree[2 * k], self.tree[2 * k + 1]);
        }
    }

    /// Runs candidate search, selection and the span median on `feature`.
    pub fn run(&mut self, feature: &Image<f32>) -> SelectOutcome {
        let rows = self.ncand.len();
        self.find_candidates(feature);
        // Noise floor from the per-row maxima.
        for i in 0..rows {
            self.tmp[i] = if self.ncand[i] > 0 {
                self.cands[i][0].s
            } else {
                0.0
            };
        }
        let q = (rows * 3) / 4;
        let (_, q75, _) = self
            .tmp
            .select_nth_unstable_by(q.min(rows - 1), f32::total_cmp);
        let floor = *q75 * self.cfg.floor_fraction;
        self.floor = floor;
        self.tree.fill((-1.0, 0));
        for i in 0..rows {
            self.lo[i] = f32::NEG_INFINITY;
            self.hi[i] = f32::INFINITY;
            self.decided[i] = false;
            self.front[i] = f32::NAN;
            self.refresh_best(i);
        }
        let mut out = SelectOutcome {
            noise_floor: floor,
            ..Default::default()
        };
        loop {
            // The strongest remaining candidate over the undecided rows.
            // Ordered by penalised strength; a row is decidable while its best
            // candidate's own (unpenalised) strength clears the noise floor.
            // (A max tree replaces the O(rows) scan per iteration.)
            let (key, r) = self.tree[1];
            if key <= 0.0 {
                break;
            }
            let r = r as usize;
            out.iterations += 1;
            out.decided += 1;
            let x0 = self.best_x[r];
            self.decided[r] = true;
            self.front[r] = x0;
            self.update_tree(r);
            self.tighten(r, x0);
        }
        self.span_median();
        out
    }

    /// Tightens the bands of the rows around `r` by the point `x0` accepted there.
    ///
    /// Walks outward from `r` and stops at the first row whose band it no longer
    /// tightens on either side: every band edge is a maximum (lower) / minimum (upper)
    /// of cones `x_k ∓ (|i − k|·slope + margin)`, so it moves by at most `slope` per row,
    /// while the new cone moves by exactly `slope` — once it is inside the band it stays
    /// inside further out. Bands of decided rows are kept up to date (never read) so
    /// that this holds for every row. This replaces a full O(rows) rescan per accepted
    /// point. Its cost, with the max tree and the block pre-filter of candidates, is in
    /// docs/bench.md ("Figures moved from source comments").
    fn tighten(&mut self, r: usize, x0: f32) {
        let rows = self.ncand.len();
        let (slope, margin) = (self.cfg.slope_limit, self.cfg.margin_px);
        let update = |sel: &mut Self, i: usize| -> bool {
            let dz = (i as f32 - r as f32).abs();
            let reach = dz * slope + margin;
            let (lo, hi) = (x0 - reach, x0 + reach);
            if lo > sel.lo[i] || hi < sel.hi[i] {
                sel.lo[i] = sel.lo[i].max(lo);
                sel.hi[i] = sel.hi[i].min(hi);
                if !sel.decided[i] {
                    sel.refresh_best(i);
                }
                true
            } else {
                false
            }
        };
        if self.full_rescan {
            for i in 0..rows {
                update(self, i);
            }
            return;
        }
        update(self, r);
        for i in r + 1..rows {
            if !update(self, i) {
                break;
            }
        }
        for i in (0..r).rev() {
            if !update(self, i) {
                break;
            }
        }
    }

    /// Median over finite neighbours within ±`median_half` rows (see [`span_median`]).
    fn span_median(&mut self) {
        span_median(&mut self.front, &mut self.tmp, self.cfg.median_half);
    }

    /// The selection parameters.
    pub fn config(&self) -> &SelectConfig {
        &self.cfg
    }

    /// Forgets the last front (every row without one).
    pub fn clear(&mut self) {
        self.front.fill(f32::NAN);
    }
}

/// Median of `front` over the finite neighbours within ±`half` rows (at most
/// [`MAX_MEDIAN_WINDOW`]), in place; rows without a front stay without one. `tmp` is
/// scratch of the same length.
pub fn span_median(front: &mut [f32], tmp: &mut [f32], half: usize) {
    let rows = front.len().min(tmp.len());
    let h = half.min(MAX_MEDIAN_WINDOW / 2);
    tmp[..rows].copy_from_slice(&front[..rows]);
    let mut win = [0.0f32; MAX_MEDIAN_WINDOW];
    for i in 0..rows {
        if !tmp[i].is_finite() {
            continue;
        }
        let mut n = 0;
        for &v in &tmp[i.saturating_sub(h)..(i + h + 1).min(rows)] {
            if v.is_finite() {
                win[n] = v;
                n += 1;
            }
        }
        let s = &mut win[..n];
        s.sort_unstable_by(f32::total_cmp);
        front[i] = if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, XorShift64};

    fn cfg() -> SelectConfig {
        SelectConfig {
            slope_limit: 1.0,
            margin_px: 2.0,
            penalty: 0.3,
            floor_fraction: 0.25,
            median_half: 1,
        }
    }

    #[test]
    fn wedge_suppression_prefers_the_consistent_candidate() {
        // 20 rows: a front at column 30, plus in rows 8..12 a stronger spurious
        // feature at column 80 (far downstream, inside the wedge of the true points).
        let mut f = Image::new(120, 20, 0.0f32);
        for i in 0..20 {
            f.set(29, i, 0.5);
            f.set(30, i, 1.0);
            f.set(31, i, 0.5);
            if (8..12).contains(&i) {
                f.set(80, i, 0.9);
            }
        }
        // A row that lost its front: its penalised spurious point is taken (above the
        // floor) and then removed by the span median.
        f.set(29, 15, 0.0);
        f.set(30, 15, 0.0);
        f.set(31, 15, 0.0);
        f.set(80, 15, 0.9);
        let mut s = Selector::new(20, cfg());
        let o = s.run(&f);
        assert_eq!(o.decided, 20);
        for (i, &x) in s.front_columns().iter().enumerate() {
            assert!((x - 30.0).abs() < 0.01, "row {i}: {x}");
        }
    }

    /// The outward walk gives the same front as updating every row, on random
    /// features with many competing candidates.
    #[test]
    fn local_band_update_equals_full_rescan() {
        let (w, h) = (200, 300);
        let mut rng = XorShift64::new(0x9e37_79b9_7f4a_7c15);
        let mut rnd = || rng.uniform_f32();
        for trial in 0..4 {
            let mut f = Image::new(w, h, 0.0f32);
            for i in 0..h {
                let x0 = 60.0 + 30.0 * ((i as f32) * 0.05).sin();
                for j in 0..w {
                    let d = j as f32 - x0;
                    let v = (-(d * d) / 8.0).exp() * (0.5 + rnd()) + 0.8 * rnd() * rnd();
                    f.set(j, i, v);
                }
            }
            let c = SelectConfig {
                slope_limit: 0.5 + trial as f32,
                ..cfg()
            };
            let (mut a, mut b) = (Selector::new(h, c), Selector::new(h, c));
            b.full_rescan = true;
            let (oa, ob) = (a.run(&f), b.run(&f));
            assert_eq!(oa, ob);
            for (x, y) in a.front_columns().iter().zip(b.front_columns()) {
                assert!(x == y || (x.is_nan() && y.is_nan()), "{x} vs {y}");
            }
        }
    }

    #[test]
    fn rows_without_signal_stay_empty() {
        let mut f = Image::new(50, 10, 0.0f32);
        for i in 0..6 {
            f.set(20, i, 1.0);
        }
        f.set(40, 8, 0.01);
        let mut s = Selector::new(10, cfg());
        let o = s.run(&f);
        assert_eq!(o.decided, 6);
        assert!(s.front_columns()[8].is_nan());
    }
}
