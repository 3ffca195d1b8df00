//! The transition feature: the image gradient projected onto the characteristic
//! directions.
//!
//! **Sign.** On the %-variation image `ΔT/L − 1` the turbulent side is *lower* for a
//! heated and for a cooled model alike (higher convection shrinks |ΔT|, and the ratio
//! to the low-pass keeps the sign): the signal rises as the front is approached and drops
//! sharply across it (paper §7). Equalisation is monotone, so across the front the
//! equalised image falls from the laminar side to the turbulent side. The feature is
//! therefore the *descent* `−∇I` projected on the unit normal of the front line that
//! points to the turbulent (downstream, +x) side.
//!
//! **Directions.** An angle θ (degrees from +X toward +Z) is the direction of a front
//! segment; its turbulent-side normal is `n = (sin|θ|, −sgn(θ)·cos θ)` in (x, z): 90°
//! (T–S, a spanwise front) gives the pure streamwise descent; +10° a segment whose
//! turbulent side lies below it. Grid rows run down in z, so `∂/∂z = −∂/∂row`.
//! Several angles combine as the polar function `max_θ max(0, n_θ·(−∇I))`; for a ±θ
//! pair this equals `sinθ·(−∂I/∂x) + cosθ·|∂I/∂z|`, the paper's |z-gradient| form.
//! The result is per millimetre (gradients divided by the pitch), so thresholds do not
//! depend on the grid pitch.

use rayon::prelude::*;

use crate::CoreError;
use crate::image::{Image, check_same_size};
use crate::kernels::dispatch::{Detected, Isa};

/// At most this many characteristic directions.
pub const MAX_DIRECTIONS: usize = 16;

/// Rows per rayon task for the per-pixel passes (sized from the per-row time in
/// docs/bench.md).
const ROWS_PER_TASK: usize = 16;

/// Unit normals `(n_x, n_z)` of the characteristic directions.
#[derive(Debug, Clone, PartialEq)]
pub struct Directions {
    normals: heapless::Vec<[f32; 2], MAX_DIRECTIONS>,
}

impl Directions {
    /// From angles in degrees (each in [−90, 90]).
    pub fn from_angles(angles_deg: &[f64]) -> Result<Self, CoreError> {
        let mut normals = heapless::Vec::new();
        if angles_deg.is_empty() || angles_deg.len() > MAX_DIRECTIONS {
            return Err(CoreError::InvalidRig {
                key: "detection.angles_deg".into(),
                reason: format!(
                    "needs 1..={MAX_DIRECTIONS} angles, got {}",
                    angles_deg.len()
                ),
            });
        }
        for &a in angles_deg {
            let t = a.to_radians();
            let sgn = if a < 0.0 { -1.0 } else { 1.0 };
            let n = [t.sin().abs() as f32, (-sgn * t.cos()) as f32];
            // Duplicates are harmless; capacity was checked above.
            let _ = normals.push(n);
        }
        Ok(Self { normals })
    }

    /// The directions the detector uses: the rig's angles plus 90° (the pure
    /// streamwise descent) when it is not among them — the paper's polar function
    /// "selecting for both 90° and ±θ". Without it a spanwise segment of a crossflow
    /// front (between teeth) weighs only sin θ ≈ 0.17 and loses to equalised noise in
    /// the turbulent region (seen on the simulator's `flight` frames: half the rows
    /// picked downstream noise).
    pub fn for_detection(angles_deg: &[f64]) -> Result<Self, CoreError> {
        let mut all: heapless::Vec<f64, MAX_DIRECTIONS> = heapless::Vec::new();
        for &a in angles_deg {
            if all.push(a).is_err() {
                return Self::from_angles(angles_deg);
            }
        }
        if !angles_deg.iter().any(|a| (a.abs() - 90.0).abs() < 1e-9) && all.push(90.0).is_err() {
            return Self::from_angles(angles_deg);
        }
        Self::from_angles(&all)
    }

    /// The unit normals.
    pub fn normals(&self) -> &[[f32; 2]] {
        &self.normals
    }
}

/// `out = max_θ max(0, n_θ·(−∇I))` per mm, from Sobel gradients `gx` (per column) and
/// `grow` (per row), zero where `valid` is 0 or a gradient is not finite.
pub fn project(
    gx: &Image<f32>,
    grow: &Image<f32>,
    valid: &[u8],
    dirs: &Directions,
    pitch_mm: f64,
    out: &mut Image<f32>,
) -> Result<(), CoreError> {
    check_same_size("front::project gx/out", gx, out)?;
    check_same_size("front::project gy/out", grow, out)?;
    let w = out.width();
    let inv_p = (1.0 / pitch_mm) as f32;
    let normals = dirs.normals();
    out.as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, rows)| {
            let off = c * w * ROWS_PER_TASK;
            let n = rows.len();
            let gxs = &gx.as_slice()[off..off + n];
            let gys = &grow.as_slice()[off..off + n];
            let vs = &valid[off..off + n];
            for (k, o) in rows.iter_mut().enumerate() {
                // −∇I = (−∂I/∂x, −∂I/∂z) = (−gx, +grow) / pitch.
                let (dx, dz) = (-gxs[k] * inv_p, gys[k] * inv_p);
                let mut best = 0.0f32;
                for nrm in normals {
                    best = best.max(nrm[0] * dx + nrm[1] * dz);
                }
                *o = if vs[k] != 0 && best.is_finite() {
                    best
                } else {
                    0.0
                };
            }
        });
    Ok(())
}

/// Pixels per block of the fused pass (gradients of a block live on the stack).
const BLOCK: usize = 64;

/// [`crate::kernels::sobel()`] of `src` then [`project`], fused in one row-parallel pass
/// without the two gradient images; identical results (same arithmetic in the same
/// order). Fused so the two gradient images are neither written nor read back; the
/// measured gain is in docs/bench.md ("Figures moved from source comments").
pub fn sobel_project(
    src: &Image<f32>,
    valid: &[u8],
    dirs: &Directions,
    pitch_mm: f64,
    out: &mut Image<f32>,
) -> Result<(), CoreError> {
    sobel_project_with(Isa::detect(), src, valid, dirs, pitch_mm, out)
}

/// [`sobel_project`] with the row code compiled for `isa` (every copy gives the same
/// bits; session 7: the AVX copies run by default).
fn sobel_project_with(
    isa: Detected,
    src: &Image<f32>,
    valid: &[u8],
    dirs: &Directions,
    pitch_mm: f64,
    out: &mut Image<f32>,
) -> Result<(), CoreError> {
    check_same_size("front::sobel_project src/out", src, out)?;
    let (w, h) = out.size();
    if w == 0 || h == 0 || valid.len() < w * h {
        return Ok(());
    }
    let inv_p = (1.0 / pitch_mm) as f32;
    let normals = dirs.normals();
    out.as_mut_slice()
        .par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, rows)| {
            for (k, o) in rows.chunks_mut(w).enumerate() {
                let y = c * ROWS_PER_TASK + k;
                let (ra, rb, rc) = (
                    src.row(y.saturating_sub(1)),
                    src.row(y),
                    src.row((y + 1).min(h - 1)),
                );
                let vs = &valid[y * w..(y + 1) * w];
                sobel_project_row_with(isa, [ra, rb, rc], vs, normals, inv_p, o);
            }
        });
    Ok(())
}

/// [`sobel_project_row`] with the chosen instruction set's copy of the code.
#[allow(unsafe_code)]
#[inline]
fn sobel_project_row_with(
    isa: Detected,
    [a, b, c]: [&[f32]; 3],
    vs: &[u8],
    normals: &[[f32; 2]],
    inv_p: f32,
    o: &mut [f32],
) {
    match isa.isa() {
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => {
            // SAFETY: a `Detected` of `Avx2` is only made by `Isa::check` after
            // `is_x86_feature_detected!` found avx2 and fma, all this copy enables.
            unsafe { sobel_project_row_avx2(a, b, c, vs, normals, inv_p, o) }
        }
        #[cfg(target_arch = "x86_64")]
        Isa::Avx512 => {
            // SAFETY: a `Detected` of `Avx512` is only made by `Isa::check` after
            // avx512f, avx512bw, avx2 and fma were detected, all this copy enables.
            unsafe { sobel_project_row_avx512(a, b, c, vs, normals, inv_p, o) }
        }
        _ => sobel_project_row(a, b, c, vs, normals, inv_p, o),
    }
}

/// [`sobel_project_row_body`] at the target's baseline (SSE2 / NEON).
fn sobel_project_row(
    a: &[f32],
    b: &[f32],
    c: &[f32],
    vs: &[u8],
    normals: &[[f32; 2]],
    inv_p: f32,
    o: &mut [f32],
) {
    sobel_project_row_body(a, b, c, vs, normals, inv_p, o);
}

/// [`sobel_project_row_body`] compiled with AVX2 + FMA (no FMA contraction: the same
/// bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sobel_project_row_avx2(
    a: &[f32],
    b: &[f32],
    c: &[f32],
    vs: &[u8],
    normals: &[[f32; 2]],
    inv_p: f32,
    o: &mut [f32],
) {
    sobel_project_row_body(a, b, c, vs, normals, inv_p, o);
}

/// [`sobel_project_row_body`] compiled with AVX-512 F/BW.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx2,fma")]
fn sobel_project_row_avx512(
    a: &[f32],
    b: &[f32],
    c: &[f32],
    vs: &[u8],
    normals: &[[f32; 2]],
    inv_p: f32,
    o: &mut [f32],
) {
    sobel_project_row_body(a, b, c, vs, normals, inv_p, o);
}

/// One output row of [`sobel_project`] from source rows `a`, `b`, `c` (above, at,
/// below; edges replicated by the caller).
#[inline(always)]
fn sobel_project_row_body(
    a: &[f32],
    b: &[f32],
    c: &[f32],
    vs: &[u8],
    normals: &[[f32; 2]],
    inv_p: f32,
    o: &mut [f32],
) {
    let w = o.len();
    let mut dx = [0.0f32; BLOCK];
    let mut dz = [0.0f32; BLOCK];
    let mut best = [0.0f32; BLOCK];
    let mut x0 = 0;
    while x0 < w {
        // The two edge columns alone (clamped neighbours), every other column in
        // interior blocks: a whole edge block on the clamped path cost ~8 % of the pass.
        let n = if x0 == 0 || x0 + 1 >= w {
            1
        } else {
            BLOCK.min(w - 1 - x0)
        };
        let interior = x0 >= 1 && x0 + n < w;
        if interior {
            let (am, a0, ap) = (
                &a[x0 - 1..x0 - 1 + n],
                &a[x0..x0 + n],
                &a[x0 + 1..x0 + 1 + n],
            );
            let (bm, bp) = (&b[x0 - 1..x0 - 1 + n], &b[x0 + 1..x0 + 1 + n]);
            let (cm, c0, cp) = (
                &c[x0 - 1..x0 - 1 + n],
                &c[x0..x0 + n],
                &c[x0 + 1..x0 + 1 + n],
            );
            for i in 0..n {
                let gx = ((ap[i] + 2.0 * bp[i] + cp[i]) - (am[i] + 2.0 * bm[i] + cm[i])) / 8.0;
                let gy = ((cm[i] + 2.0 * c0[i] + cp[i]) - (am[i] + 2.0 * a0[i] + ap[i])) / 8.0;
                dx[i] = -gx * inv_p;
                dz[i] = gy * inv_p;
            }
        } else {
            for i in 0..n {
                let x = x0 + i;
                let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
                let gx = ((a[xp] + 2.0 * b[xp] + c[xp]) - (a[xm] + 2.0 * b[xm] + c[xm])) / 8.0;
                let gy = ((c[xm] + 2.0 * c[x] + c[xp]) - (a[xm] + 2.0 * a[x] + a[xp])) / 8.0;
                dx[i] = -gx * inv_p;
                dz[i] = gy * inv_p;
            }
        }
        best.fill(0.0);
        // Maximum and finite test as selects (`f32::max`/`is_finite` kept these loops
        // scalar); same results: a NaN projection never wins the comparison, as
        // `f32::max` ignores NaN.
        for nrm in normals {
            for i in 0..BLOCK {
                let p = nrm[0] * dx[i] + nrm[1] * dz[i];
                best[i] = if p > best[i] { p } else { best[i] };
            }
        }
        let (o, v) = (&mut o[x0..x0 + n], &vs[x0..x0 + n]);
        for i in 0..n {
            let ok = (v[i] != 0) & (best[i] * 0.0 == 0.0);
            o[i] = if ok { best[i] } else { 0.0 };
        }
        x0 += n;
    }
}

/// `valid = 1` where every pixel of `src` within a (2r+1)² box is finite, else 0
/// (separable box minimum, both passes row-parallel; `tmp` is scratch of the image's
/// length); `holes[y]` is set to whether row `y` holds a non-finite pixel. Rows without
/// holes (and output rows whose whole window has none) are filled without the scan.
pub fn eroded_finite_mask(
    src: &Image<f32>,
    r: usize,
    tmp: &mut [u8],
    valid: &mut [u8],
    holes: &mut [bool],
) {
    let (w, h) = src.size();
    if w == 0 || h == 0 {
        return;
    }
    let r = r as isize;
    // Horizontal pass, a few rows per task.
    tmp.par_chunks_mut(w * ROWS_PER_TASK)
        .zip(holes.par_chunks_mut(ROWS_PER_TASK))
        .enumerate()
        .for_each(|(c, (ts, hs))| {
            for (k, (t, hole)) in ts.chunks_mut(w).zip(hs.iter_mut()).enumerate() {
                let row = src.row(c * ROWS_PER_TASK + k);
                *hole = !row.iter().fold(true, |a, v| a & v.is_finite());
                if !*hole {
                    t.fill(1);
                    continue;
                }
                let mut last_bad = -r - 1;
                for x in 0..w {
                    if !row[x].is_finite() {
                        last_bad = x as isize;
                    }
                    t[x] = ((x as isize - last_bad) > r) as u8;
                }
                let mut next_bad = w as isize + r + 1;
                for x in (0..w).rev() {
                    if !row[x].is_finite() {
                        next_bad = x as isize;
                    }
                    if next_bad - (x as isize) <= r {
                        t[x] = 0;
                    }
                }
            }
        });
    // Vertical pass: a row is valid where its 2r+1 neighbouring rows of the horizontal
    // result all are (rows beyond the image do not count); a u8 minimum over rows,
    // contiguous and parallel over output rows.
    let h_i = h as isize;
    let (tmp, holes): (&[u8], &[bool]) = (tmp, holes);
    valid
        .par_chunks_mut(w * ROWS_PER_TASK)
        .enumerate()
        .for_each(|(c, vs)| {
            for (k, v) in vs.chunks_mut(w).enumerate() {
                let y = (c * ROWS_PER_TASK + k) as isize;
                let (y0, y1) = ((y - r).max(0) as usize, (y + r + 1).min(h_i) as usize);
                v.fill(1);
                if !holes[y0..y1].iter().any(|&b| b) {
                    continue;
                }
                for yy in y0..y1 {
                    let t = &tmp[yy * w..(yy + 1) * w];
                    for (v, &t) in v.iter_mut().zip(t) {
                        *v &= t;
                    }
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_point_to_the_turbulent_side() {
        let d = Directions::from_angles(&[90.0, 10.0, -10.0]).expect("test");
        let n = d.normals();
        assert!((n[0][0] - 1.0).abs() < 1e-6 && n[0][1].abs() < 1e-6);
        assert!(n[1][0] > 0.0 && n[1][1] < -0.9);
        assert!(n[2][0] > 0.0 && n[2][1] > 0.9);
    }

    #[test]
    fn descending_step_in_x_gives_positive_feature() {
        // I falls along +x: gx < 0 → feature = −gx/pitch for 90°.
        let gx = Image::new(4, 3, -0.2f32);
        let gy = Image::new(4, 3, 0.0f32);
        let mut out = Image::new(4, 3, 0.0f32);
        let d = Directions::from_angles(&[90.0]).expect("test");
        project(&gx, &gy, &[1; 12], &d, 0.5, &mut out).expect("test");
        assert!((out.get(1, 1) - 0.4).abs() < 1e-6);
        let gx = Image::new(4, 3, 0.2f32);
        project(&gx, &gy, &[1; 12], &d, 0.5, &mut out).expect("test");
        assert_eq!(out.get(1, 1), 0.0);
    }

    #[test]
    fn fused_equals_sobel_then_project() {
        let (w, h) = (131, 37);
        let mut src = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                src.set(x, y, (((x * 37 + y * 101) % 53) as f32 * 0.07).sin());
            }
        }
        src.set(60, 20, f32::NAN);
        let valid: Vec<u8> = (0..w * h).map(|i| (i % 17 != 3) as u8).collect();
        let d = Directions::for_detection(&[10.0, -10.0]).expect("test");
        let (mut gx, mut gy) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        crate::kernels::sobel(&src, &mut gx, &mut gy).expect("test");
        let (mut a, mut b) = (Image::new(w, h, 0.0), Image::new(w, h, 0.0));
        project(&gx, &gy, &valid, &d, 0.5, &mut a).expect("test");
        sobel_project(&src, &valid, &d, 0.5, &mut b).expect("test");
        assert_eq!(a, b);
        // Every compiled copy of the fused row code, bit for bit.
        let bits = |im: &Image<f32>| {
            im.as_slice()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        for isa in Isa::available() {
            let mut c = Image::new(w, h, 0.0);
            sobel_project_with(isa, &src, &valid, &d, 0.5, &mut c).expect("test");
            assert_eq!(bits(&c), bits(&a), "{:?}", isa.isa());
        }
    }

    /// The row-parallel erosion (with its hole-free row shortcuts) against a direct
    /// box test, on scattered holes and radii 1–4.
    #[test]
    fn erosion_equals_box_reference() {
        let (w, h) = (53, 41);
        let mut src = Image::new(w, h, 1.0f32);
        for &(x, y) in &[
            (0usize, 0usize),
            (10, 5),
            (52, 17),
            (30, 20),
            (31, 20),
            (7, 40),
        ] {
            src.set(x, y, f32::NAN);
        }
        for r in 1..=4usize {
            let (mut t, mut v, mut hs) = (vec![0u8; w * h], vec![0u8; w * h], vec![false; h]);
            eroded_finite_mask(&src, r, &mut t, &mut v, &mut hs);
            for y in 0..h {
                assert_eq!(hs[y], src.row(y).iter().any(|v| !v.is_finite()), "row {y}");
                for x in 0..w {
                    let mut ok = true;
                    for yy in y.saturating_sub(r)..(y + r + 1).min(h) {
                        for xx in x.saturating_sub(r)..(x + r + 1).min(w) {
                            ok &= src.get(xx, yy).is_finite();
                        }
                    }
                    assert_eq!(v[y * w + x] == 1, ok, "r {r} at {x},{y}");
                }
            }
        }
    }

    #[test]
    fn erosion_box() {
        let mut src = Image::new(9, 7, 1.0f32);
        src.set(4, 3, f32::NAN);
        let (mut t, mut v, mut hs) = ([0u8; 63], [0u8; 63], [false; 7]);
        eroded_finite_mask(&src, 1, &mut t, &mut v, &mut hs);
        assert_eq!(hs, [false, false, false, true, false, false, false]);
        for y in 0..7 {
            for x in 0..9 {
                let bad = (3..=5).contains(&x) && (2..=4).contains(&y);
                assert_eq!(v[y * 9 + x] == 0, bad, "{x},{y}");
            }
        }
    }
}
