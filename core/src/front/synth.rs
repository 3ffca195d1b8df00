//! Synthetic %-variation grid images with a known front, for tests and benches.
//!
//! The field follows the heated-wing physics the pipeline sees: wall
//! `ΔT = q / h`, laminar `h ∝ x^−½`, turbulent `h` 2.5× higher with a short overshoot,
//! a 3 mm transitional ramp, stationary crossflow streaks along ±10° growing toward the
//! front, then `var = ΔT / L − 1` with L a wide low-pass (≈ 24 mm, three box passes) and
//! additive Gaussian noise.

use irfront_testkit::rng::{Fmix64Weyl, GOLDEN_GAMMA, Generator, fmix64, unit};

use crate::grid::Grid;
use crate::image::Image;
use crate::rig::{
    CameraSpec, DetectionSpec, FiducialSpec, FiducialsSpec, GridSpec, ModelSpec, ProcessingSpec,
    Rig,
};

/// The front's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrontShape {
    /// A straight spanwise (T–S) front at this x, mm.
    Straight(f64),
    /// A crossflow sawtooth: teeth of pseudo-random span 2–10 mm pointing upstream
    /// along ±10°, roots on `x_root + 5 mm · sin(2π z / 300 mm)`.
    Sawtooth(f64),
}

/// A synthetic case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Synth {
    /// Grid pitch, mm.
    pub pitch: f64,
    /// Grid x range, mm.
    pub x_range: (f64, f64),
    /// Grid spans z ∈ [−z_half, z_half], mm.
    pub z_half: f64,
    /// The front.
    pub front: FrontShape,
    /// Optional turbulent wedge apex (x, z), mm, half-angle 10°.
    pub wedge: Option<(f64, f64)>,
    /// Noise σ in %-variation units (fraction).
    pub noise: f64,
    /// PRNG seed.
    pub seed: u64,
}

/// Chord of the synthetic model, mm (leading edge at x = 0, unswept).
pub const CHORD_MM: f64 = 1372.0;

impl Synth {
    /// A rig for this case (flight-like camera; fiducials of FORMAT.md's example).
    pub fn rig(&self, angles_deg: &[f64]) -> Rig {
        let fid = |x: f64, z: f64| FiducialSpec {
            corners_mm: vec![
                [x, 0.0, z],
                [x + 51.0, 0.0, z],
                [x + 51.0, 0.0, z + 51.0],
                [x, 0.0, z + 51.0],
            ],
        };
        Rig {
            camera: CameraSpec {
                width: 1024,
                height: 1024,
                fx: 2800.0,
                fy: 2800.0,
                cx: 511.5,
                cy: 511.5,
                dist: [0.0; 8],
            },
            model: ModelSpec {
                chord_mm: CHORD_MM,
                le_x0_mm: 0.0,
                le_dxdz: 0.0,
                surface: None,
            },
            fiducial: vec![fid(120.0, 150.0), fid(120.0, -201.0), fid(1060.0, -25.0)],
            fiducials: FiducialsSpec::default(),
            grid: GridSpec {
                x_min_mm: self.x_range.0,
                x_max_mm: self.x_range.1,
                z_min_mm: -self.z_half,
                z_max_mm: self.z_half,
                pitch_mm: self.pitch,
            },
            detection: DetectionSpec {
                angles_deg: angles_deg.to_vec(),
            },
            processing: ProcessingSpec::default(),
        }
    }

    /// The true front x at span z, mm (the wedge included).
    pub fn front_x(&self, z: f64) -> f64 {
        let t = 10f64.to_radians().tan();
        let base = match self.front {
            FrontShape::Straight(x) => x,
            FrontShape::Sawtooth(root) => {
                let root = root + 5.0 * (2.0 * std::f64::consts::PI * z / 300.0).sin();
                // Teeth: walk tooth boundaries from a fixed origin with a hash-chosen span.
                let mut z0 = -1000.0;
                let mut k = 0u64;
                loop {
                    let span = 2.0 + 8.0 * unit(fmix64(k.wrapping_mul(GOLDEN_GAMMA) ^ 77));
                    if z < z0 + span {
                        let d = (span / 2.0 - (z - z0 - span / 2.0).abs()) / t;
                        break root - d;
                    }
                    z0 += span;
                    k += 1;
                }
            }
        };
        match self.wedge {
            Some((xa, za)) => base.min(xa + (z - za).abs() / t),
            None => base,
        }
    }

    /// Whether row z is affected by the wedge (its wedge line lies upstream of the front).
    pub fn in_wedge(&self, z: f64) -> bool {
        match self.wedge {
            Some((xa, za)) => {
                let t = 10f64.to_radians().tan();
                xa + (z - za).abs() / t < self.front_without_wedge(z) + 3.0
            }
            None => false,
        }
    }

    fn front_without_wedge(&self, z: f64) -> f64 {
        Self {
            wedge: None,
            ..*self
        }
        .front_x(z)
    }

    /// The grid of this case.
    pub fn grid(&self) -> Grid {
        Grid::from(&self.rig(&[10.0, -10.0]).grid)
    }

    /// The %-variation field on the grid.
    pub fn field(&self) -> Image<f32> {
        let g = self.grid();
        let (w, h) = (g.width, g.height);
        let mut dt = Image::new(w, h, 0.0f32);
        let t10 = 10f64.to_radians().tan();
        let lam_s = 7.0;
        for i in 0..h {
            let z = g.z(i);
            let xf = self.front_x(z);
            let row = dt.row_mut(i);
            for (j, v) in row.iter_mut().enumerate() {
                let x = g.x(j);
                let hl = (x / 200.0).powf(-0.5);
                let s = ((x - xf) / 3.0).clamp(-0.5, 0.5) + 0.5;
                let ramp = s * s * (3.0 - 2.0 * s);
                let overshoot = if x > xf {
                    0.3 * (-(x - xf) / 15.0).exp()
                } else {
                    0.0
                };
                let mut hh = hl * (1.0 + (1.5 + overshoot) * ramp);
                // Streaks grow toward the front in the laminar region.
                let grow = (0.06 * (-(xf - x).max(0.0) / 80.0).exp()) * (1.0 - ramp);
                let ph = 2.0 * std::f64::consts::PI / lam_s;
                hh *= 1.0
                    + grow * 0.5 * ((ph * (z - x * t10)).sin() + (ph * (z + x * t10) + 1.0).sin());
                *v = (3.0 / hh) as f32;
            }
        }
        // L: ≈ Gaussian σ = 24 mm by three box passes (box width ≈ σ·√(12/3)).
        let mut l = dt.clone();
        let r = ((24.0 / g.pitch) * (12.0f64 / 3.0).sqrt() / 2.0).round() as usize;
        let mut tmp = vec![0.0f64; w.max(h)];
        for _ in 0..3 {
            box_rows(&mut l, r, &mut tmp);
            box_cols(&mut l, r, &mut tmp);
        }
        let mut rng = Fmix64Weyl::new(self.seed.wrapping_add(0x1234_5678));
        let mut out = Image::new(w, h, 0.0f32);
        for ((o, &d), &lv) in out
            .as_mut_slice()
            .iter_mut()
            .zip(dt.as_slice())
            .zip(l.as_slice())
        {
            *o = (d as f64 / lv as f64 - 1.0 + self.noise * rng.normal()) as f32;
        }
        out
    }
}

fn box_line(get: impl Fn(usize) -> f32, n: usize, r: usize, tmp: &mut [f64]) {
    // Running sum with edge clamping; result in tmp[..n].
    let at = |k: isize| get(k.clamp(0, n as isize - 1) as usize) as f64;
    let mut s: f64 = (-(r as isize)..=r as isize).map(at).sum();
    let inv = 1.0 / (2 * r + 1) as f64;
    for (k, t) in tmp.iter_mut().enumerate().take(n) {
        *t = s * inv;
        let k = k as isize;
        s += at(k + r as isize + 1) - at(k - r as isize);
    }
}

fn box_rows(im: &mut Image<f32>, r: usize, tmp: &mut [f64]) {
    let (w, h) = im.size();
    for y in 0..h {
        box_line(|k| im.get(k, y), w, r, tmp);
        for (x, &t) in tmp.iter().enumerate().take(w) {
            im.set(x, y, t as f32);
        }
    }
}

fn box_cols(im: &mut Image<f32>, r: usize, tmp: &mut [f64]) {
    let (w, h) = im.size();
    for x in 0..w {
        box_line(|k| im.get(x, k), h, r, tmp);
        for (y, &t) in tmp.iter().enumerate().take(h) {
            im.set(x, y, t as f32);
        }
    }
}
