//! The wall-temperature field of one burst (paper §2, §4): `T = T_fs + q''/h` with
//! heating-wire ripple and structural bands in q'', laminar h ∝ s^−½ from the leading
//! edge, turbulent h ~2.5× with a short overshoot, a short transitional ramp at the
//! front, crossflow streaks growing toward it, and optional bugstrike wedges.
//!
//! The front position `x_tr(z)` is the *middle* of the transitional ramp (where the
//! intermittency is ½): that is what the truth reports.

use std::f64::consts::TAU;

use super::rng::{Rng, Stream};
use super::scenario::{FrontShape, Nuisance, Scenario};

/// Length of the transitional ramp (intermittency 0 → 1), mm.
pub const RAMP_MM: f64 = 4.0;
/// e-folding length of the streak amplitude growth toward the front, mm.
const STREAK_GROWTH_MM: f64 = 80.0;

/// A bugstrike turbulent wedge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wedge {
    /// Apex x, mm.
    pub apex_x: f64,
    /// Apex z, mm.
    pub apex_z: f64,
    /// Half-angle, degrees.
    pub half_angle_deg: f64,
    tan_half: f64,
}

impl Wedge {
    /// Signed spanwise depth of (x, z) inside the wedge, mm (positive inside).
    #[inline]
    pub fn depth(&self, x: f64, z: f64) -> f64 {
        (x - self.apex_x) * self.tan_half - (z - self.apex_z).abs()
    }
}

#[derive(Debug, Clone, Copy)]
struct Tooth {
    z: f64,
    x: f64,
}

#[derive(Debug, Clone, Copy)]
struct Bump {
    z: f64,
    depth: f64,
    width: f64,
}

/// The scene of one burst.
#[derive(Debug, Clone)]
pub struct BurstScene {
    /// Burst number.
    pub burst: usize,
    /// Freestream temperature of the burst, °C.
    pub freestream_c: f64,
    /// The x/c set for the straight part of the front (a 0.001-bin centre).
    pub xc_set: f64,
    /// Bugstrike wedges.
    pub wedges: Vec<Wedge>,
    teeth: Vec<Tooth>,
    bumps: Vec<Bump>,
    wiggle_phase: f64,
    cot_pos: f64,
    cot_neg: f64,
    chord: f64,
    le_x0: f64,
    le_dxdz: f64,
    heating: f64,
    ratio: f64,
    s_ref: f64,
    streak_tan: f64,
    streak_k: f64,
    streak_amp: f64,
    streak_phase: f64,
    rib_z: f64,
    nuisance: Nuisance,
    ripple_kx: f64,
    ripple_kz: f64,
    ripple_phase: f64,
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl BurstScene {
    /// The scene of burst `burst` of scenario `sc` with `seed`.
    pub fn new(sc: &Scenario, seed: u64, burst: usize) -> Self {
        let mut rng = Rng::new(seed, Stream::Burst, burst as u64);
        // Bursts differ: a deterministic, never-repeating-neighbour step of 0.002 x/c,
        // which keeps the set value on a 0.001-bin centre.
        let step = ((burst * 5) % 7) as f64 - 3.0;
        let xc_set = sc.xc + 0.002 * step;
        let chord = sc.rig.model.chord_mm;
        let angles = &sc.rig.detection.angles_deg;
        let pos = angles
            .iter()
            .copied()
            .filter(|a| *a > 0.0 && *a < 89.0)
            .fold(f64::NAN, f64::max);
        let neg = angles
            .iter()
            .copied()
            .filter(|a| *a < 0.0 && *a > -89.0)
            .fold(f64::NAN, f64::min);
        let cot = |a: f64| {
            if a.is_finite() {
                1.0 / a.abs().to_radians().tan()
            } else {
                f64::NAN
            }
        };
        let (cot_pos, cot_neg) = (cot(pos), cot(neg));
        let mut teeth = Vec::new();
        let mut bumps = Vec::new();
        let zmax = sc.half_span_mm;
        match sc.front {
            FrontShape::Crossflow if cot_pos.is_finite() || cot_neg.is_finite() => {
                let mut z = -zmax + rng.range(0.0, 40.0);
                while z < zmax {
                    teeth.push(Tooth {
                        z,
                        x: -rng.range(10.0, 55.0),
                    });
                    z += rng.range(28.0, 75.0);
                }
            }
            _ => {
                let n = 2 + (rng.next_u64() % 2) as usize;
                for _ in 0..n {
                    bumps.push(Bump {
                        z: rng.range(-zmax, zmax),
                        depth: rng.range(2.0, 5.0),
                        width: rng.range(8.0, 20.0),
                    });
                }
            }
        }
        let mut wedges = Vec::new();
        for k in 0..sc.n_wedges {
            // Apexes spread over the span, clear of each other and of the grid's edges.
            let g = &sc.rig.grid;
            let span = g.z_max_mm - g.z_min_mm;
            let base = g.z_min_mm + span * (0.3 + 0.45 * k as f64);
            let apex_z = base + rng.range(-0.08, 0.08) * span;
            let apex_xc = xc_set - rng.range(0.06, 0.11);
            let half = rng.range(9.0, 11.0);
            wedges.push(Wedge {
                apex_x: sc.rig.le_x(apex_z) + apex_xc * chord,
                apex_z,
                half_angle_deg: half,
                tan_half: half.to_radians().tan(),
            });
        }
        let fs_jitter = rng.range(-0.5, 0.5);
        Self {
            burst,
            freestream_c: sc.freestream_c + fs_jitter,
            xc_set,
            wedges,
            teeth,
            bumps,
            wiggle_phase: rng.range(0.0, TAU),
            cot_pos,
            cot_neg,
            chord,
            le_x0: sc.rig.model.le_x0_mm,
            le_dxdz: sc.rig.model.le_dxdz,
            heating: sc.heating_k,
            ratio: sc.turb_ratio,
            s_ref: sc.xc * chord,
            streak_tan: sc.streak_deg.to_radians().tan(),
            streak_k: TAU / sc.streak_lambda_mm,
            streak_amp: sc.streak_amp,
            streak_phase: rng.range(0.0, TAU),
            rib_z: rng.range(-0.6, -0.4) * zmax,
            nuisance: sc.nuisance,
            // Stripes at `ripple_angle_deg` off the span: the phase advances along
            // the stripes' normal.
            ripple_kx: TAU / sc.nuisance.ripple_period_mm
                * sc.nuisance.ripple_angle_deg.to_radians().sin(),
            ripple_kz: TAU / sc.nuisance.ripple_period_mm
                * sc.nuisance.ripple_angle_deg.to_radians().cos(),
            ripple_phase: rng.range(0.0, TAU),
        }
    }

    /// The median of [`Self::contrast_k`] over the grid rows whose front is on the
    /// grid and outside every wedge, K (NaN if there is none).
    pub fn median_contrast_k(&self, rig: &irfront_core::Rig) -> f64 {
        let grid = irfront_core::grid::Grid::from(&rig.grid);
        let x_max = grid.x(grid.width - 1);
        let mut v: Vec<f64> = (0..grid.height)
            .map(|i| grid.z(i))
            .filter(|&z| {
                let x = self.front_x(z);
                self.in_wedge(x, z).is_none() && x >= grid.x_min && x <= x_max
            })
            .map(|z| self.contrast_k(z))
            .collect();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }

    /// The laminar-minus-turbulent wall temperature step just either side of the
    /// front at span station `z` (before conduction), K: ΔT at `x_tr − d` minus ΔT
    /// at `x_tr + d` with `d` = [`irfront_core::stats::CONTRAST_OFFSET_MM`], the same
    /// offset the processor measures at.
    pub fn contrast_k(&self, z: f64) -> f64 {
        let row = self.row(z);
        let d = irfront_core::stats::CONTRAST_OFFSET_MM;
        self.delta_t(row.x_front - d, &row) - self.delta_t(row.x_front + d, &row)
    }

    #[inline]
    fn le_x(&self, z: f64) -> f64 {
        self.le_x0 + self.le_dxdz * z
    }

    /// The front `x_tr(z)`, mm, ignoring wedges.
    pub fn front_x(&self, z: f64) -> f64 {
        // A tiny spanwise wiggle (±0.15 mm, inside one 0.001 x/c bin) so no row is
        // exactly straight.
        let base = self.le_x(z)
            + self.xc_set * self.chord
            + 0.15 * (z * TAU / 37.0 + self.wiggle_phase).sin();
        let mut x = base;
        for t in &self.teeth {
            let dz = z - t.z;
            let c = if dz >= 0.0 {
                self.cot_pos
            } else {
                self.cot_neg
            };
            if c.is_finite() {
                x = x.min(base + t.x + dz.abs() * c);
            }
        }
        for b in &self.bumps {
            let d = (z - b.z) / b.width;
            if d.abs() < 4.0 {
                x -= b.depth * (-0.5 * d * d).exp();
            }
        }
        x
    }

    /// Whether (x, z) lies inside a wedge (depth > 0).
    pub fn in_wedge(&self, x: f64, z: f64) -> Option<usize> {
        self.wedges.iter().position(|w| w.depth(x, z) > 0.0)
    }

    /// The z-only part of the field on span station `z` (hoisted out of row sweeps).
    pub fn row(&self, z: f64) -> RowCtx {
        RowCtx {
            z,
            x_front: self.front_x(z),
            le: self.le_x(z),
            q_z: 1.0 - 0.05 * (-0.5 * ((z - self.rib_z) / 15.0).powi(2)).exp(),
        }
    }

    /// Wall temperature above freestream, K, before lateral conduction, at (x, z).
    pub fn delta_t_at(&self, x: f64, z: f64) -> f64 {
        self.delta_t(x, &self.row(z))
    }

    /// Wall temperature above freestream, K, before lateral conduction, at x on the
    /// span station of `row`.
    pub fn delta_t(&self, x: f64, row: &RowCtx) -> f64 {
        let (z, le, x_front) = (row.z, row.le, row.x_front);
        let s = (x - le).max(10.0);
        let sn = s / self.s_ref;
        // Flux: heater-wire ripple (stripes at an angle off the span) and structure
        // (a chordwise rib in `row.q_z`, two spanwise spar bands here: flat bands of
        // `spar_width_mm` with 4 mm soft edges).
        let n = &self.nuisance;
        let ripple =
            n.ripple_amp * (x * self.ripple_kx + z * self.ripple_kz + self.ripple_phase).cos();
        let mut q = row.q_z + ripple;
        if n.spar_drop > 0.0 {
            let hw = 0.5 * n.spar_width_mm;
            for c in n.spar_xc {
                let d = x - (le + c * self.chord);
                q -= n.spar_drop * 0.5 * (((d + hw) / 4.0).tanh() - ((d - hw) / 4.0).tanh());
            }
        }
        // Intermittency: front ramp and wedges.
        let g_front = smoothstep((x - x_front) / RAMP_MM + 0.5);
        let mut g_wedge: f64 = 0.0;
        for w in &self.wedges {
            g_wedge = g_wedge.max(smoothstep(w.depth(x, z) / (0.5 * RAMP_MM) + 0.5));
        }
        let gamma = g_front.max(g_wedge);
        let h_lam = 1.0 / sn.sqrt();
        let streak = if self.streak_amp > 0.0 && x < x_front {
            let a = self.streak_amp * (-(x_front - x) / STREAK_GROWTH_MM).exp();
            1.0 + a * ((z - (x - le) * self.streak_tan) * self.streak_k + self.streak_phase).cos()
        } else {
            1.0
        };
        let h = if gamma > 0.0 {
            let overshoot =
                1.0 + n.overshoot * g_front * (-(x - x_front).max(0.0) / n.overshoot_mm).exp();
            let h_turb = self.ratio * h_lam * sn.powf(0.3) * overshoot;
            (1.0 - gamma) * h_lam * streak + gamma * h_turb
        } else {
            h_lam * streak
        };
        self.heating * q / h
    }
}

/// The z-only quantities of one span station.
#[derive(Debug, Clone, Copy)]
pub struct RowCtx {
    /// Span station, mm.
    pub z: f64,
    /// Front x there, mm.
    pub x_front: f64,
    /// Leading-edge x there, mm.
    pub le: f64,
    /// The z-only part of the heat flux (wire ripple, rib).
    pub q_z: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioKind;

    #[test]
    fn turbulent_is_colder_and_front_is_mostly_straight() {
        let sc = Scenario::new(ScenarioKind::Flight, Some(256)).unwrap();
        let b = BurstScene::new(&sc, 1, 0);
        let xf = b.front_x(0.0);
        assert!(b.delta_t_at(xf - 20.0, 0.0) > 1.5 * b.delta_t_at(xf + 20.0, 0.0));
        let straight = (0..800)
            .filter(|i| {
                let z = -200.0 + *i as f64 * 0.5;
                (b.front_x(z) - b.xc_set * 1372.0).abs() < 0.2
            })
            .count();
        assert!(straight > 500, "{straight}");
    }
}
