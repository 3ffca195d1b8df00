//! NaN-aware Gaussian blur: `blur(v·m) / blur(m)` with m the finite-pixel mask.
//!
//! Large σ: two plain [`GaussianBlur`]s until `GaussianBlur::process_masked` lands in
//! the kernels (only [`MaskedBlur::process`] changes when it does). Small σ (≤
//! [`DIRECT_MAX_SIGMA`], e.g. the front low-pass at σ = 0.75 px): one direct separable
//! pass over both v·m and m with the exact 3σ-truncated kernel, edges replicated
//! (measured faster than two recursive Gaussians at σ = 0.75, whose cost does not
//! shrink with σ: 45 vs 63 ms wall for 1649×813 on the loaded shared dev machine).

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
    /// Direct path: the normalised kernel (empty for large σ) and a second scratch.
    kernel: Vec<f32>,
    h1: Image<f32>,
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
        let (hw, hh) = if direct { (width, height) } else { (0, 0) };
        Ok(Self {
            blur: GaussianBlur::new(width, height, sigma)?,
            vm: Image::new(width, height, 0.0),
            m: Image::new(width, height, 0.0),
            bm: Image::new(width, height, 0.0),
            kernel,
            h1: Image::new(hw, hh, 0.0),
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
            + self.h1.bytes()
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
        check_same_size("MaskedBlur src/scratch", src, &self.vm)?;
        if !self.kernel.is_empty() {
            self.direct(src, dst, keep_holes);
            return Ok(());
        }
        self.vm
            .as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.m.as_mut_slice().par_chunks_mut(CELLS_PER_TASK))
            .zip(src.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|((vm, m), s)| {
                for ((vm, m), &s) in vm.iter_mut().zip(m.iter_mut()).zip(s) {
                    let ok = s.is_finite();
                    *vm = if ok { s } else { 0.0 };
                    *m = if ok { 1.0 } else { 0.0 };
                }
            });
        self.blur.process(&self.vm, dst)?;
        self.blur.process(&self.m, &mut self.bm)?;
        dst.as_mut_slice()
            .par_chunks_mut(CELLS_PER_TASK)
            .zip(self.bm.as_slice().par_chunks(CELLS_PER_TASK))
            .zip(src.as_slice().par_chunks(CELLS_PER_TASK))
            .for_each(|((d, bm), s)| {
                for ((d, &bm), &s) in d.iter_mut().zip(bm).zip(s) {
                    *d = if bm < MIN_MASK_WEIGHT || (keep_holes && !s.is_finite()) {
                        f32::NAN
                    } else {
                        *d / bm
                    };
                }
            });
        Ok(())
    }
}

impl MaskedBlur {
    /// The direct separable path, two fused row-parallel passes: per row, the mask split
    /// `v·m`, `m` and their horizontal blurs (into `h1`, `bm`); then per output row the
    /// vertical blurs of both and the division. Same arithmetic in the same order as
    /// four separate passes (`vm`/`m`, H, V, divide), so identical results. Measured
    /// 1649×813, σ 0.75, 2 threads on the loaded shared machine: 10–11 ms → 9–11 ms,
    /// i.e. no measurable gain (memory-bound under contention); kept for fewer passes.
    fn direct(&mut self, src: &Image<f32>, dst: &mut Image<f32>, keep_holes: bool) {
        let w = dst.width();
        let h = dst.height();
        let k = &self.kernel;
        let r = k.len() / 2;
        // Horizontal: vm, m from src (row scratch), h1 = H(vm), bm = H(m).
        self.h1
            .as_mut_slice()
            .par_chunks_mut(w)
            .zip(self.bm.as_mut_slice().par_chunks_mut(w))
            .zip(self.vm.as_mut_slice().par_chunks_mut(w))
            .zip(self.m.as_mut_slice().par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, (((ha, hb), ra), rb))| {
                for ((a, b), &s) in ra.iter_mut().zip(rb.iter_mut()).zip(src.row(y)) {
                    let ok = s.is_finite();
                    *a = if ok { s } else { 0.0 };
                    *b = if ok { 1.0 } else { 0.0 };
                }
                let (ra, rb) = (&*ra, &*rb);
                // Interior as axpys over x (vectorises); the 2r edge pixels clamp.
                ha.fill(0.0);
                hb.fill(0.0);
                if w > 2 * r {
                    let n = w - 2 * r;
                    for (t, &kt) in k.iter().enumerate() {
                        let (sa, sb) = (&ra[t..t + n], &rb[t..t + n]);
                        let (da, db) = (&mut ha[r..r + n], &mut hb[r..r + n]);
                        for (((a, b), &p), &q) in da.iter_mut().zip(db.iter_mut()).zip(sa).zip(sb) {
                            *a += kt * p;
                            *b += kt * q;
                        }
                    }
                }
                for x in (0..r.min(w)).chain(w.saturating_sub(r).max(r.min(w))..w) {
                    let (mut sa, mut sb) = (0.0f32, 0.0f32);
                    for (t, &kt) in k.iter().enumerate() {
                        let xx = (x + t).saturating_sub(r).min(w - 1);
                        sa += kt * ra[xx];
                        sb += kt * rb[xx];
                    }
                    ha[x] = sa;
                    hb[x] = sb;
                }
            });
        // Vertical: V(h1) into dst, V(bm) into a row of m (scratch), then the division.
        let (h1, bm) = (&self.h1, &self.bm);
        dst.as_mut_slice()
            .par_chunks_mut(w)
            .zip(self.m.as_mut_slice().par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, (da, db))| {
                da.fill(0.0);
                db.fill(0.0);
                for (t, &kt) in k.iter().enumerate() {
                    let yy = (y + t).saturating_sub(r).min(h - 1);
                    let (ra, rb) = (h1.row(yy), bm.row(yy));
                    // Zipped (no bounds checks) so it vectorises.
                    for (((a, b), &p), &q) in da.iter_mut().zip(db.iter_mut()).zip(ra).zip(rb) {
                        *a += kt * p;
                        *b += kt * q;
                    }
                }
                for ((d, &b), &s) in da.iter_mut().zip(db.iter()).zip(src.row(y)) {
                    *d = if b < MIN_MASK_WEIGHT || (keep_holes && !s.is_finite()) {
                        f32::NAN
                    } else {
                        *d / b
                    };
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
