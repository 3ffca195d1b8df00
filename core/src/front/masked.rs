//! NaN-aware Gaussian blur: `blur(v·m) / blur(m)` with m the finite-pixel mask.
//!
//! Large σ: two plain [`GaussianBlur`]s until `GaussianBlur::process_masked` lands in
//! the kernels (only [`MaskedBlur::process`] changes when it does).
//!
//! Small σ (≤ [`DIRECT_MAX_SIGMA`], e.g. the front low-pass at σ = 0.75–1.2 grid px):
//! **one** row-parallel pass with the exact 3σ-truncated kernel, edges replicated, no
//! scratch images. Per output row and per block of [`BLOCK`] columns on the stack: the
//! vertical taps (symmetric pairs added first), then the horizontal taps, both as
//! shifted-slice loops that vectorise. A row whose vertical window holds no hole (per-row
//! flags, [`row_holes`]) is a plain blur of the values; only rows near holes do the
//! normalised convolution `Σk·(v·m) / Σk·m` (two accumulators and a division).
//! [`MaskedBlur::process_filled`] takes an image whose holes were already filled (the
//! median's output) plus the image that says where the holes are, so the detector needs
//! no restore pass after the median. Tested against a scalar 2-D reference (1e-5).
//! Measured on the rig's grid image (1649×813, σ 1.2; `irfront-bench` row `front:
//! low-pass`, 1 thread, median, shared machine at load 10–14): 26 ms → 5–7.6 ms (was
//! four passes: mask split, H, V, divide); 2.4 ms at load 3.7.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::GaussianBlur;

/// Cells per rayon task for the element-wise passes (64 k cells ≈ 30 µs).
const CELLS_PER_TASK: usize = 1 << 16;

/// Largest σ (px) for the direct separable path.
pub const DIRECT_MAX_SIGMA: f32 = 2.0;

/// Below this blurred-mask weight the output is NaN (too little valid support).
pub const MIN_MASK_WEIGHT: f32 = 1e-3;

/// A NaN-aware Gaussian blur of fixed σ and size; owns its scratch.
#[derive(Debug, Clone)]
pub struct MaskedBlur {
    blur: GaussianBlur,
    vm: Image<f32>,
    m: Image<f32>,
    bm: Image<f32>,
    /// Direct path: the normalised kernel (empty for large σ).
    kernel: Vec<f32>,
    /// Direct path: per row, whether it holds a hole (for [`Self::process`]).
    holes: Vec<bool>,
    /// `(width, height)` built for.
    size: (usize, usize),
}

impl MaskedBlur {
    /// For `width × height` images, σ in pixels.
    pub fn new(width: usize, height: usize, sigma: f32) -> Result<Self, CoreError> {
        let direct = sigma <= DIRECT_MAX_SIGMA;
        let kernel = if direct {
            let r = (3.0 * sigma).ceil().max(1.0) as usize;
            let k: Vec<f32> = (0..=2 * r)
                .map(|i| {
                    let d = i as f32 - r as f32;
                    (-0.5 * d * d / (sigma * sigma)).exp()
                })
                .collect();
            let sum: f32 = k.iter().sum();
            k.iter().map(|v| v / sum).collect()
        } else {
            Vec::new()
        };
        // The direct path needs no image scratch.
        let (sw, sh) = if direct { (0, 0) } else { (width, height) };
        Ok(Self {
            blur: GaussianBlur::new(width, height, sigma)?,
            vm: Image::new(sw, sh, 0.0),
            m: Image::new(sw, sh, 0.0),
            bm: Image::new(sw, sh, 0.0),
            kernel,
            holes: vec![false; height],
            size: (width, height),
        })
    }

    /// The image size this blur was built for.
    fn check_size(&self, img: &Image<f32>) -> Result<(), CoreError> {
        if img.size() == self.size {
            return Ok(());
        }
        Err(CoreError::SizeMismatch {
            what: "MaskedBlur image vs built size",
            expected_w: self.size.0,
            expected_h: self.size.1,
            got_w: img.width(),
            got_h: img.height(),
        })
    }

    /// σ in pixels.
    pub fn sigma(&self) -> f32 {
        self.blur.sigma()
    }

    /// Bytes of scratch held.
    pub fn scratch_bytes(&self) -> usize {
        self.blur.scratch_bytes()
            + self.vm.bytes()
            + self.m.bytes()
            + self.bm.bytes()
            + self.holes.capacity()
            + self.kernel.capacity() * 4
    }

    /// Blurs the finite pixels of `src` into `dst`; a pixel whose neighbourhood holds too
    /// little valid weight is NaN. With `keep_holes`, pixels NaN in `src` stay NaN.
    pub fn process(
        &mut self,
        src: &Image<f32>,
        dst: &mut Image<f32>,
        keep_holes: bool,
    ) -> Result<(), CoreError> {
        check_same_size("MaskedBlur src/dst", src, dst)?;
        self.check_size(src)?;
        if !self.kernel.is_empty() {
            let mut holes = std::mem::take(&mut self.holes);
            row_holes(src, &mut holes);
            self.direct(src, src, &holes, keep_holes, dst);
            self.holes = holes;
            return Ok(());
        }
        self.two_blurs(src, src, keep_holes, dst)
    }

    /// Large σ: `blur(v·m) / blur(m)` with two plain blurs (`m` = finiteness of
    /// `mask`, `v` = `src` where `m`).
    fn two_blurs(
        &mut self,
        src: &Image<f32>,
        mask: &Image<f32>,
        keep_holes: bool,
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        self.vm
            .as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.m.as_mut_slice().par_chunks_mut(CELLS_PER_TASK))
            .zip(src.as_slice().par_chunks(CELLS_PER_TASK))
            .zip(mask.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|(((vm, m), s), g)| {
                for (((vm, m), &s), &g) in vm.iter_mut().zip(m.iter_mut()).zip(s).zip(g) {
                    let ok = g.is_finite();
                    *vm = if ok { s } else { 0.0 };
                    *m = if ok { 1.0 } else { 0.0 };
                }
            });
        self.blur.process(&self.vm, dst)?;
        self.blur.process(&self.m, &mut self.bm)?;
        dst.as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.bm.as_slice().par_chunks(CELLS_PER_TASK))
            .zip(mask.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|((d, bm), g)| {
                for ((d, &bm), &g) in d.iter_mut().zip(bm).zip(g) {
                    *d = if bm < MIN_MASK_WEIGHT || (keep_holes && !g.is_finite()) {
                        f32::NAN
                    } else {
                        *d / bm
                    };
                }
            });
        Ok(())
    }
}

/// Column pixels per stack block of the direct path.
const BLOCK: usize = 256;
/// Largest kernel radius of the direct path (`⌈3 · DIRECT_MAX_SIGMA⌉`).
const MAX_R: usize = 6;
/// Output rows per rayon task of the direct path (~13 k cells for the rig's grid).
const ROWS_PER_TASK: usize = 8;

/// `true` where row `y` of `img` holds a non-finite pixel.
pub fn row_holes(img: &Image<f32>, holes: &mut [bool]) {
    let w = img.width();
    if w == 0 {
        holes.fill(false);
        return;
    }
    holes
        .par_chunks_mut(ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, hs)| {
            for (k, hv) in hs.iter_mut().enumerate() {
                *hv = !img
                    .row(c * ROWS_PER_TASK + k)
                    .iter()
                    .fold(true, |a, v| a & v.is_finite());
            }
        });
}

/// One output row of the direct path where no row of the vertical window has a hole:
/// a plain separable blur of `src`, vertical then horizontal, symmetric taps paired.
fn clean_row(src: &Image<f32>, y: usize, k: &[f32], o: &mut [f32]) {
    let (w, h) = src.size();
    let r = k.len() / 2;
    let rows: [&[f32]; 2 * MAX_R + 1] =
        std::array::from_fn(|t| src.row((y + t.min(2 * r)).saturating_sub(r).min(h - 1)));
    let mut acc = [0.0f32; BLOCK + 2 * MAX_R];
    let mut x0 = 0;
    while x0 < w {
        let nb = BLOCK.min(w - x0);
        let a = x0.saturating_sub(r);
        let b = (x0 + nb + r).min(w);
        let lead = r - (x0 - a);
        let n = b - a;
        {
            let dst = &mut acc[lead..lead + n];
            for (d, &m) in dst.iter_mut().zip(&rows[r][a..b]) {
                *d = k[r] * m;
            }
            for t in 0..r {
                let (p, q) = (&rows[t][a..b], &rows[2 * r - t][a..b]);
                for ((d, &p), &q) in dst.iter_mut().zip(p).zip(q) {
                    *d += k[t] * (p + q);
                }
            }
        }
        replicate(&mut acc, lead, n, nb + 2 * r);
        let o = &mut o[x0..x0 + nb];
        for (d, &m) in o.iter_mut().zip(&acc[r..r + nb]) {
            *d = k[r] * m;
        }
        for t in 0..r {
            let (p, q) = (&acc[t..t + nb], &acc[2 * r - t..2 * r - t + nb]);
            for ((d, &p), &q) in o.iter_mut().zip(p).zip(q) {
                *d += k[t] * (p + q);
            }
        }
        x0 += nb;
    }
}

/// Edge replication inside a block: `acc[..lead]` and `acc[lead + n..len]` copy the
/// nearest computed column (the image edge).
#[inline]
fn replicate(acc: &mut [f32], lead: usize, n: usize, len: usize) {
    let (first, last) = (acc[lead], acc[lead + n - 1]);
    acc[..lead].fill(first);
    acc[lead + n..len].fill(last);
}

/// One output row of the direct path near holes: normalised convolution
/// `Σ k·(v·m) / Σ k·m` with `m` = finiteness of `mask`, `v` = `src` (only read where
/// `m`); NaN where the weight is below [`MIN_MASK_WEIGHT`] or (with `keep_holes`) where
/// `mask` is not finite.
fn masked_row(
    src: &Image<f32>,
    mask: &Image<f32>,
    y: usize,
    k: &[f32],
    keep_holes: bool,
    o: &mut [f32],
) {
    let (w, h) = src.size();
    let r = k.len() / 2;
    let mut av = [0.0f32; BLOCK + 2 * MAX_R];
    let mut am = [0.0f32; BLOCK + 2 * MAX_R];
    let mut hv = [0.0f32; BLOCK];
    let mut hm = [0.0f32; BLOCK];
    let mut x0 = 0;
    while x0 < w {
        let nb = BLOCK.min(w - x0);
        let a = x0.saturating_sub(r);
        let b = (x0 + nb + r).min(w);
        let lead = r - (x0 - a);
        let n = b - a;
        {
            let (dv, dm) = (&mut av[lead..lead + n], &mut am[lead..lead + n]);
            dv.fill(0.0);
            dm.fill(0.0);
            for (t, &kt) in k.iter().enumerate() {
                let yy = (y + t).saturating_sub(r).min(h - 1);
                let (sv, sm) = (&src.row(yy)[a..b], &mask.row(yy)[a..b]);
                for (((dv, dm), &v), &m) in dv.iter_mut().zip(dm.iter_mut()).zip(sv).zip(sm) {
                    let ok = m.is_finite();
                    *dv += if ok { kt * v } else { 0.0 };
                    *dm += if ok { kt } else { 0.0 };
                }
            }
        }
        replicate(&mut av, lead, n, nb + 2 * r);
        replicate(&mut am, lead, n, nb + 2 * r);
        let (hv, hm) = (&mut hv[..nb], &mut hm[..nb]);
        hv.fill(0.0);
        hm.fill(0.0);
        for (t, &kt) in k.iter().enumerate() {
            let (p, q) = (&av[t..t + nb], &am[t..t + nb]);
            for (((dv, dm), &p), &q) in hv.iter_mut().zip(hm.iter_mut()).zip(p).zip(q) {
                *dv += kt * p;
                *dm += kt * q;
            }
        }
        let o = &mut o[x0..x0 + nb];
        let g = &mask.row(y)[x0..x0 + nb];
        for (((d, &v), &m), &g) in o.iter_mut().zip(hv.iter()).zip(hm.iter()).zip(g) {
            *d = if m < MIN_MASK_WEIGHT || (keep_holes && !g.is_finite()) {
                f32::NAN
            } else {
                v / m
            };
        }
        x0 += nb;
    }
}

impl MaskedBlur {
    /// [`Self::process`] with `keep_holes`, for an input whose holes were already filled
    /// with finite values: blurs `filled` where `mask` is finite, NaN where it is not.
    /// `holes[y]` must be `true` where row `y` of `mask` holds a non-finite pixel
    /// ([`row_holes`]); rows whose whole vertical window is hole-free take a plain
    /// blur without the mask. Saves the restore pass after a median and the mask
    /// split. Same results as `process` up to f32 rounding.
    pub fn process_filled(
        &mut self,
        filled: &Image<f32>,
        mask: &Image<f32>,
        holes: &[bool],
        dst: &mut Image<f32>,
    ) -> Result<(), CoreError> {
        check_same_size("MaskedBlur filled/dst", filled, dst)?;
        check_same_size("MaskedBlur mask/dst", mask, dst)?;
        self.check_size(filled)?;
        if holes.len() != dst.height() {
            return Err(CoreError::SizeMismatch {
                what: "MaskedBlur holes/rows",
                expected_w: 1,
                expected_h: dst.height(),
                got_w: 1,
                got_h: holes.len(),
            });
        }
        if !self.kernel.is_empty() {
            self.direct(filled, mask, holes, true, dst);
            return Ok(());
        }
        self.two_blurs(filled, mask, true, dst)
    }

    /// The direct separable path: per output row, vertical then horizontal taps over
    /// column blocks on the stack; plain where the window has no hole, normalised
    /// convolution otherwise. One pass, no scratch images.
    fn direct(
        &self,
        src: &Image<f32>,
        mask: &Image<f32>,
        holes: &[bool],
        keep_holes: bool,
        dst: &mut Image<f32>,
    ) {
        let (w, h) = dst.size();
        if w == 0 || h == 0 {
            return;
        }
        let k = &self.kernel[..];
        let r = k.len() / 2;
        dst.as_mut_slice()
            .par_chunks_mut(w * ROWS_PER_TASK)
            .enumerate()
            .for_each(|(c, rows)| {
                for (j, o) in rows.chunks_mut(w).enumerate() {
                    let y = c * ROWS_PER_TASK + j;
                    let win = &holes[y.saturating_sub(r)..(y + r + 1).min(h)];
                    if win.iter().any(|&b| b) {
                        masked_row(src, mask, y, k, keep_holes, o);
                    } else {
                        clean_row(src, y, k, o);
                    }
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct path against two reference blurs (edges replicated in both).
    #[test]
    fn direct_matches_two_blurs() {
        let (w, h) = (37, 23);
        let mut src = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                src.set(x, y, ((x * 7 + y * 13) % 11) as f32 * 0.1);
            }
        }
        src.set(5, 5, f32::NAN);
        src.set(0, 10, f32::NAN);
        let mut a = Image::new(w, h, 0.0);
        MaskedBlur::new(w, h, 0.75)
            .expect("test")
            .process(&src, &mut a, false)
            .expect("test");
        // Reference: blur(v·m)/blur(m) with the kernels' blur.
        let mut vm = src.clone();
        let mut m = src.clone();
        for (v, mm) in vm.as_mut_slice().iter_mut().zip(m.as_mut_slice()) {
            let ok = v.is_finite();
            *mm = if ok { 1.0 } else { 0.0 };
            if !ok {
                *v = 0.0;
            }
        }
        let mut g = GaussianBlur::new(w, h, 0.75).expect("test");
        let (mut bv, mut bm) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        g.process(&vm, &mut bv).expect("test");
        g.process(&m, &mut bm).expect("test");
        for i in 0..w * h {
            let r = bv.as_slice()[i] / bm.as_slice()[i];
            assert!(
                (a.as_slice()[i] - r).abs() < 2e-3,
                "{i}: {} vs {r}",
                a.as_slice()[i]
            );
        }
    }

    /// Scalar reference of the direct path: the 2-D normalised convolution with the
    /// same truncated kernel, coordinates clamped (edges replicated).
    fn reference(src: &Image<f32>, sigma: f32, keep_holes: bool) -> Image<f32> {
        let (w, h) = src.size();
        let r = (3.0 * sigma).ceil().max(1.0) as isize;
        let k: Vec<f64> = (-r..=r)
            .map(|d| (-0.5 * (d * d) as f64 / (sigma as f64 * sigma as f64)).exp())
            .collect();
        let ks: f64 = k.iter().sum();
        let mut out = Image::new(w, h, 0.0f32);
        for y in 0..h as isize {
            for x in 0..w as isize {
                let (mut sv, mut sm) = (0.0f64, 0.0f64);
                for j in -r..=r {
                    for i in -r..=r {
                        let xx = (x + i).clamp(0, w as isize - 1) as usize;
                        let yy = (y + j).clamp(0, h as isize - 1) as usize;
                        let v = src.get(xx, yy);
                        if v.is_finite() {
                            let kk = k[(i + r) as usize] * k[(j + r) as usize] / (ks * ks);
                            sv += kk * v as f64;
                            sm += kk;
                        }
                    }
                }
                let hole = !src.get(x as usize, y as usize).is_finite();
                out.set(
                    x as usize,
                    y as usize,
                    if sm < MIN_MASK_WEIGHT as f64 || (keep_holes && hole) {
                        f32::NAN
                    } else {
                        (sv / sm) as f32
                    },
                );
            }
        }
        out
    }

    /// The fused direct path (clean rows, rows near holes, block edges, image edges)
    /// against the scalar reference, through `process` and `process_filled`.
    #[test]
    fn direct_matches_scalar_reference() {
        for &(w, h, sigma) in &[(600usize, 40usize, 0.75f32), (300, 31, 1.6), (5, 9, 2.0)] {
            let mut src = Image::new(w, h, 0.0f32);
            for y in 0..h {
                for x in 0..w {
                    src.set(x, y, (((x * 7 + y * 13) % 11) as f32 * 0.1).sin());
                }
            }
            // Holes in a few rows only (rows far from them take the clean path).
            for &(x, y) in &[(3usize, 2usize), (0, 20), (257, 25), (599, 26), (1, 30)] {
                if x < w && y < h {
                    src.set(x, y, f32::NAN);
                }
            }
            for y in 0..h {
                if y % 13 == 5 {
                    src.set(w - 1, y, f32::NAN);
                }
            }
            let mut mb = MaskedBlur::new(w, h, sigma).expect("test");
            for keep in [true, false] {
                let mut a = Image::new(w, h, 0.0);
                mb.process(&src, &mut a, keep).expect("test");
                let want = reference(&src, sigma, keep);
                for (i, (x, y)) in a.as_slice().iter().zip(want.as_slice()).enumerate() {
                    assert_eq!(x.is_nan(), y.is_nan(), "{w}x{h} {i}");
                    if !x.is_nan() {
                        assert!((x - y).abs() < 1e-5, "{w}x{h} {i}: {x} vs {y}");
                    }
                }
            }
            // Holes filled with an arbitrary finite value: same output.
            let mut filled = src.clone();
            for v in filled.as_mut_slice() {
                if !v.is_finite() {
                    *v = 123.0;
                }
            }
            let mut holes = vec![false; h];
            row_holes(&src, &mut holes);
            let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
            mb.process(&src, &mut a, true).expect("test");
            mb.process_filled(&filled, &src, &holes, &mut b)
                .expect("test");
            for (x, y) in a.as_slice().iter().zip(b.as_slice()) {
                assert!(x == y || (x.is_nan() && y.is_nan()), "{x} vs {y}");
            }
        }
    }

    #[test]
    fn nan_holes_do_not_leak() {
        let mut src = Image::new(30, 20, 2.0f32);
        for y in 0..20 {
            for x in 0..10 {
                src.set(x, y, f32::NAN);
            }
        }
        let mut dst = Image::new(30, 20, 0.0);
        let mut mb = MaskedBlur::new(30, 20, 2.0).expect("test");
        mb.process(&src, &mut dst, true).expect("test");
        assert!(dst.get(5, 5).is_nan());
        assert!((dst.get(10, 5) - 2.0).abs() < 1e-5);
        mb.process(&src, &mut dst, false).expect("test");
        assert!((dst.get(9, 5) - 2.0).abs() < 1e-5);
    }
}
