//! The burst's wall-temperature field sampled on a model-space raster and blurred by
//! lateral conduction (a small Gaussian in model space), then read back bilinearly by
//! the renderer.

use super::rows::for_rows;
use super::scene::BurstScene;
use super::sensor::CURVE;

/// Model-space bounds `[x_min, x_max, z_min, z_max]`, mm.
pub type Bounds = [f64; 4];

/// The wall's ideal counts `S(T_fs + ΔT)` on a uniform (x, z) raster (ΔT sampled,
/// blurred, then converted).
#[derive(Debug, Clone)]
pub struct WallRaster {
    x0: f64,
    z0: f64,
    pitch: f64,
    nx: usize,
    nz: usize,
    data: Vec<f32>,
    tmp: Vec<f32>,
    taps: Vec<f32>,
    freestream_k: f64,
    /// Which burst it holds (`usize::MAX`: none yet).
    pub burst: usize,
}

fn gaussian_taps(sigma_cells: f64) -> Vec<f32> {
    let r = (3.0 * sigma_cells).ceil().max(1.0) as i64;
    let mut w: Vec<f64> = (-r..=r)
        .map(|i| (-0.5 * (i as f64 / sigma_cells).powi(2)).exp())
        .collect();
    let s: f64 = w.iter().sum();
    w.iter_mut().for_each(|v| *v /= s);
    w.into_iter().map(|v| v as f32).collect()
}

impl WallRaster {
    /// An empty raster over `bounds` at `pitch` mm with a lateral-conduction blur of
    /// Gaussian σ `conduction_mm` (allocates all its memory once).
    pub fn new(bounds: Bounds, pitch: f64, conduction_mm: f64) -> Self {
        let nx = ((bounds[1] - bounds[0]) / pitch).ceil() as usize + 1;
        let nz = ((bounds[3] - bounds[2]) / pitch).ceil() as usize + 1;
        Self {
            x0: bounds[0],
            z0: bounds[2],
            pitch,
            nx,
            nz,
            data: vec![0f32; nx * nz],
            tmp: vec![0f32; nx * nz],
            taps: gaussian_taps((conduction_mm / pitch).max(0.3)),
            freestream_k: f64::NAN,
            burst: usize::MAX,
        }
    }

    /// Samples `scene` over `bounds` at `pitch` mm and applies the conduction blur.
    pub fn build(scene: &BurstScene, bounds: Bounds, pitch: f64, conduction_mm: f64) -> Self {
        let mut r = Self::new(bounds, pitch, conduction_mm);
        r.rebuild(scene, true);
        r
    }

    /// Re-samples `scene` in place (no allocation) and applies the conduction blur.
    pub fn rebuild(&mut self, scene: &BurstScene, parallel: bool) {
        let (nx, nz, x0, z0, pitch) = (self.nx, self.nz, self.x0, self.z0, self.pitch);
        for_rows(&mut self.tmp, nx, parallel, |iz, row| {
            let z = z0 + iz as f64 * pitch;
            let ctx = scene.row(z);
            for (ix, v) in row.iter_mut().enumerate() {
                *v = scene.delta_t(x0 + ix as f64 * pitch, &ctx) as f32;
            }
        });
        let taps = &self.taps;
        let r = taps.len() / 2;
        // Horizontal pass: tmp → data.
        let tmp = &self.tmp;
        for_rows(&mut self.data, nx, parallel, |iz, out| {
            let inp = &tmp[iz * nx..(iz + 1) * nx];
            for (i, o) in out.iter_mut().enumerate() {
                let mut acc = 0f32;
                for (k, w) in taps.iter().enumerate() {
                    let j = (i + k).saturating_sub(r).min(nx - 1);
                    acc += w * inp[j];
                }
                *o = acc;
            }
        });
        // Vertical pass data → tmp, output rows in parallel (input rows stay contiguous),
        // then ΔT → ideal counts, so the renderer needs no exp() per sample.
        let data = &self.data;
        let t_fs = scene.freestream_c + 273.15;
        for_rows(&mut self.tmp, nx, parallel, |iz, out| {
            out.fill(0.0);
            for (k, w) in taps.iter().enumerate() {
                let j = (iz + k).saturating_sub(r).min(nz - 1);
                let src = &data[j * nx..(j + 1) * nx];
                for (o, s) in out.iter_mut().zip(src) {
                    *o += w * s;
                }
            }
            for v in out.iter_mut() {
                *v = CURVE.counts(t_fs + *v as f64) as f32;
            }
        });
        std::mem::swap(&mut self.data, &mut self.tmp);
        self.burst = scene.burst;
        self.freestream_k = t_fs;
    }

    /// Wall temperature at (x, z), K (from the interpolated counts).
    pub fn temperature_k(&self, x: f64, z: f64) -> f64 {
        CURVE.temperature_k(self.counts(x, z))
    }

    /// Wall ΔT above freestream at (x, z), K.
    pub fn delta_t(&self, x: f64, z: f64) -> f64 {
        self.temperature_k(x, z) - self.freestream_k
    }

    /// Ideal counts at (x, z) by bilinear interpolation (clamped at the raster's edges).
    #[inline]
    pub fn counts(&self, x: f64, z: f64) -> f64 {
        let fx = ((x - self.x0) / self.pitch).clamp(0.0, (self.nx - 1) as f64);
        let fz = ((z - self.z0) / self.pitch).clamp(0.0, (self.nz - 1) as f64);
        let ix = (fx as usize).min(self.nx - 2);
        let iz = (fz as usize).min(self.nz - 2);
        let tx = fx - ix as f64;
        let tz = fz - iz as f64;
        let i = iz * self.nx + ix;
        let a = self.data[i] as f64 * (1.0 - tx) + self.data[i + 1] as f64 * tx;
        let b = self.data[i + self.nx] as f64 * (1.0 - tx) + self.data[i + self.nx + 1] as f64 * tx;
        a * (1.0 - tz) + b * tz
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.data.len() + self.tmp.len()) * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Scenario, ScenarioKind};

    #[test]
    fn blur_preserves_smooth_field_and_softens_front() {
        let sc = Scenario::new(ScenarioKind::Ts, Some(256)).unwrap();
        let b = BurstScene::new(&sc, 2, 0);
        let xf = b.front_x(0.0);
        let r = WallRaster::build(&b, [xf - 60.0, xf + 60.0, -30.0, 30.0], 0.5, 1.5);
        let far = b.delta_t_at(xf - 50.0, 0.0);
        assert!((r.delta_t(xf - 50.0, 0.0) - far).abs() < 0.02 * far);
        // The blurred ramp still crosses its midpoint at the front.
        let lo = r.delta_t(xf - 15.0, 0.0);
        let hi = r.delta_t(xf + 15.0, 0.0);
        let mid = r.delta_t(xf, 0.0);
        assert!(mid < lo && mid > hi);
    }
}
