//! Rebuilding bad pixels from good neighbours.
//!
//! At construction each bad pixel gets a fixed list of up to [`MAX_NEIGHBOURS`] good
//! pixels — the nearest Chebyshev ring (radius ≤ [`MAX_RADIUS`]) that holds any, nearest
//! first — with inverse-square-distance weights summing to 1. Only good pixels are ever
//! read, so a bad pixel's value cannot leak, whatever the order of repair.

use super::calibration::BadPixel;

/// Most good neighbours per bad pixel.
pub const MAX_NEIGHBOURS: usize = 8;
/// Largest search radius, pixels; a bad pixel with no good pixel this close is NaN.
pub const MAX_RADIUS: usize = 6;

/// The repair recipe of one bad pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BadFix {
    /// Index of the bad pixel.
    pub idx: u32,
    /// How many neighbours are used (0 → the pixel is NaN).
    pub n: u8,
    /// Neighbour indices.
    pub nbr: [u32; MAX_NEIGHBOURS],
    /// Weights (sum 1 over the first `n`).
    pub wt: [f32; MAX_NEIGHBOURS],
}

/// Builds the recipes for a `width × height` bad-pixel map.
pub fn build_fixes(width: usize, height: usize, bad: &[BadPixel]) -> Vec<BadFix> {
    let mut out = Vec::new();
    for (i, _) in bad
        .iter()
        .enumerate()
        .filter(|(_, b)| **b != BadPixel::Good)
    {
        let (x0, y0) = ((i % width) as isize, (i / width) as isize);
        let mut cand: heapless::Vec<(u32, u32), 96> = heapless::Vec::new(); // (d², idx)
        for r in 1..=MAX_RADIUS as isize {
            for dy in -r..=r {
                for dx in -r..=r {
                    if dx.abs().max(dy.abs()) != r {
                        continue;
                    }
                    let (x, y) = (x0 + dx, y0 + dy);
                    if x < 0 || y < 0 || x >= width as isize || y >= height as isize {
                        continue;
                    }
                    let j = y as usize * width + x as usize;
                    if bad[j] == BadPixel::Good {
                        // A ring has at most 8r ≤ 48 pixels, within capacity.
                        let _ = cand.push(((dx * dx + dy * dy) as u32, j as u32));
                    }
                }
            }
            if !cand.is_empty() {
                break;
            }
        }
        cand.sort_unstable();
        let mut fix = BadFix {
            idx: i as u32,
            n: 0,
            nbr: [0; MAX_NEIGHBOURS],
            wt: [0.0; MAX_NEIGHBOURS],
        };
        let mut sum = 0.0f32;
        for (k, &(d2, j)) in cand.iter().take(MAX_NEIGHBOURS).enumerate() {
            fix.nbr[k] = j;
            fix.wt[k] = 1.0 / d2 as f32;
            sum += fix.wt[k];
            fix.n += 1;
        }
        for w in &mut fix.wt[..fix.n as usize] {
            *w /= sum;
        }
        out.push(fix);
    }
    out
}

impl BadFix {
    /// The repaired value from `img` (NaN without neighbours).
    #[inline]
    pub fn value(&self, img: &[f32]) -> f32 {
        if self.n == 0 {
            return f32::NAN;
        }
        let n = self.n as usize;
        self.nbr[..n]
            .iter()
            .zip(&self.wt[..n])
            .map(|(&j, &w)| w * img[j as usize])
            .sum()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn cluster_uses_only_good_neighbours() {
        let (w, h) = (10, 8);
        let mut bad = vec![BadPixel::Good; w * h];
        for (x, y) in [(4, 4), (5, 4), (4, 5), (0, 0)] {
            bad[y * w + x] = BadPixel::Dead;
        }
        let fixes = build_fixes(w, h, &bad);
        assert_eq!(fixes.len(), 4);
        for f in &fixes {
            assert!(f.n > 0);
            let s: f32 = f.wt[..f.n as usize].iter().sum();
            assert!((s - 1.0).abs() < 1e-6);
            assert!(
                f.nbr[..f.n as usize]
                    .iter()
                    .all(|&j| bad[j as usize] == BadPixel::Good)
            );
        }
        // The interior cluster is rebuilt from finite neighbours.
        let img: Vec<f32> = (0..w * h)
            .map(|i| (i % w) as f32 * 2.0 + (i / w) as f32)
            .collect();
        let f = fixes.iter().find(|f| f.idx == 4 * w as u32 + 4).unwrap();
        assert!(f.value(&img).is_finite());
        let all_bad = vec![BadPixel::Dead; 4];
        assert_eq!(build_fixes(2, 2, &all_bad)[0].n, 0);
    }
}
