//! Corrected counts → kelvin through the Planck curve, by a precomputed table.
//!
//! The table spans the corrected counts a 14-bit raw value can produce on any good pixel
//! (`gain · [0, 16383] + offset`) with [`LUT_SIZE`] knots and linear interpolation.
//! Outside it the exact inverse is evaluated. 4096 knots (16 KiB, so the gather stays in
//! L1; the earlier 65 536 knots were 256 KiB, an L2 gather per pixel, and measured
//! slower) keep the interpolation error near 1e-5 K over the whole 14-bit range for the
//! curves we fly (test `lut_matches_exact`; 2500× below a 25 mK NETD); the lookup is
//! cheaper than `ln` in f64 (`core/benches/kernels.rs`, "radiometry LUT vs exact";
//! figures in `docs/bench.md`, § Figures moved from source comments).

use super::calibration::PlanckCurve;

/// Knots of the table.
pub const LUT_SIZE: usize = 1 << 12;
/// The largest raw value of the 14-bit sensor.
pub const RAW_MAX_14BIT: f32 = 16383.0;

/// A counts → kelvin table for one curve.
#[derive(Debug, Clone)]
pub struct PlanckLut {
    curve: PlanckCurve,
    s0: f32,
    inv_step: f32,
    table: Vec<f32>,
}

impl PlanckLut {
    /// A table covering corrected counts `[s_lo, s_hi]`.
    pub fn new(curve: PlanckCurve, s_lo: f32, s_hi: f32) -> Self {
        let (s_lo, s_hi) = if s_hi > s_lo {
            (s_lo, s_hi)
        } else {
            (s_lo, s_lo + 1.0)
        };
        let step = (s_hi as f64 - s_lo as f64) / (LUT_SIZE - 1) as f64;
        let table = (0..LUT_SIZE + 1)
            .map(|i| curve.temperature_k(s_lo as f64 + i as f64 * step) as f32)
            .collect();
        Self {
            curve,
            s0: s_lo,
            inv_step: (1.0 / step) as f32,
            table,
        }
    }

    /// Kelvin for corrected counts `s` (NaN outside the curve's domain).
    #[inline(always)]
    pub fn kelvin(&self, s: f32) -> f32 {
        let u = (s - self.s0) * self.inv_step;
        if u >= 0.0 && u < (LUT_SIZE - 1) as f32 {
            // i32 conversion: one instruction (u is in range), unlike the saturating usize one.
            let ki = u as i32;
            let (k, f) = (ki as usize, u - ki as f32);
            let (a, b) = (self.table[k], self.table[k + 1]);
            a + f * (b - a)
        } else {
            self.exact(s)
        }
    }

    /// [`Self::kelvin`] of every lane of `s`, in place, bit for bit: the table lookup
    /// as lane operations (the range test as a select, the knot index by an exact
    /// magic-number floor instead of a saturating `as i32`, a masked index, so LLVM
    /// vectorises all but the two table loads), then the exact curve for the lanes
    /// outside the table, if any. `kelvin`'s branch per pixel kept its caller's loop
    /// scalar.
    #[inline(always)]
    pub fn kelvin_lanes<const N: usize>(&self, s: &mut [f32; N]) {
        let Ok(table) = <&[f32; LUT_SIZE + 1]>::try_from(self.table.as_slice()) else {
            for v in s.iter_mut() {
                *v = self.kelvin(*v);
            }
            return;
        };
        const MAGIC: f32 = 8_388_608.0; // 2^23
        let top = (LUT_SIZE - 1) as f32;
        let mut inside = [false; N];
        let mut out = [0.0f32; N];
        for l in 0..N {
            let u = (s[l] - self.s0) * self.inv_step;
            inside[l] = u >= 0.0 && u < top;
            let uc = if inside[l] { u } else { 0.0 };
            // ⌊uc⌋ for uc ∈ [0, 4095): `uc + 2^23` holds the nearest integer in its low
            // mantissa bits, one compare steps it down; what `uc as i32` gives there.
            let m = uc + MAGIC;
            let r = m - MAGIC;
            let down = r > uc;
            let k = m
                .to_bits()
                .wrapping_sub(MAGIC.to_bits())
                .wrapping_sub(down as u32);
            let fl = if down { r - 1.0 } else { r };
            let f = uc - fl;
            let k = (k as usize) & (LUT_SIZE - 1);
            let (a, b) = (table[k], table[k + 1]);
            out[l] = a + f * (b - a);
        }
        let mut all = true;
        for &i in &inside {
            all &= i;
        }
        if all {
            *s = out;
        } else {
            for l in 0..N {
                s[l] = if inside[l] { out[l] } else { self.exact(s[l]) };
            }
        }
    }

    #[cold]
    fn exact(&self, s: f32) -> f32 {
        self.curve.temperature_k(s as f64) as f32
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.table.capacity() * 4
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn lut_matches_exact() {
        let c = PlanckCurve {
            r: 4.2e6,
            b: 1500.0,
            f: 1.0,
            o: -2000.0,
        };
        let lut = PlanckLut::new(c, c.counts(230.0) as f32, c.counts(340.0) as f32);
        let mut worst = 0.0f64;
        for i in 0..10_000 {
            let t = 230.0 + 110.0 * i as f64 / 10_000.0;
            let s = c.counts(t) as f32;
            worst = worst.max((lut.kelvin(s) as f64 - c.temperature_k(s as f64)).abs());
        }
        assert!(worst < 1e-4, "worst {worst} K");
        // Outside the table: exact.
        assert!((lut.kelvin(c.counts(400.0) as f32) - 400.0).abs() < 1e-2);
        assert!(lut.kelvin(-3000.0).is_nan());
    }

    /// The lane version equals the per-pixel lookup bit for bit, in the table, at its
    /// ends, outside it on both sides, and for NaN and infinities.
    #[test]
    fn kelvin_lanes_equals_kelvin() {
        let c = PlanckCurve {
            r: 4.2e6,
            b: 1500.0,
            f: 1.0,
            o: -2000.0,
        };
        let (lo, hi) = (c.counts(230.0) as f32, c.counts(340.0) as f32);
        let lut = PlanckLut::new(c, lo, hi);
        let mut vals: Vec<f32> = (0..20_000)
            .map(|i| lo - 500.0 + (hi - lo + 1000.0) * i as f32 / 20_000.0)
            .collect();
        let step = (hi - lo) / (LUT_SIZE - 1) as f32;
        for k in [0usize, 1, 2047, 4094, 4095, 4096] {
            let s = lo + k as f32 * step;
            vals.extend([s, s.next_up(), s.next_down()]);
        }
        vals.extend([
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -3000.0,
            0.0,
            hi,
            lo,
        ]);
        while vals.len() % 8 != 0 {
            vals.push(lo);
        }
        for group in vals.chunks_exact(8) {
            let mut lanes: [f32; 8] = group.try_into().unwrap();
            lut.kelvin_lanes(&mut lanes);
            for (g, &s) in lanes.iter().zip(group) {
                assert_eq!(g.to_bits(), lut.kelvin(s).to_bits(), "s = {s}");
            }
        }
    }
}
