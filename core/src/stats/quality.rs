//! Signal-quality and contamination figures of a burst (FORMAT.md §3 quality columns):
//! rows decided, contrast, contrast-to-noise ratio, turbulent wedges and the span they
//! cut off.
//!
//! **Contrast.** For every decided row of every used frame, the corrected temperature
//! image is read (bilinearly, at the sensor position the grid map gives) at
//! [`super::CONTRAST_OFFSET_MM`] upstream and downstream of the row's front point; the
//! burst's contrast is the absolute value of the median of the differences (a median of
//! a signal plus symmetric noise is unbiased; the sign is dropped so cooled models read
//! the same).
//!
//! **Noise (NETD).** Measured on the frames, not configured: on a sparse set of sensor
//! pixels that the grid maps onto the model (every [`NETD_STRIDE`]-th cell along
//! both axes), the residual of the temperature against the mean of its four neighbours,
//! `r = T − ¼ΣT_nb`; for white pixel noise of σ, `var r = 1.25 σ²`, so
//! `σ = 1.4826 · MAD(r) / √1.25`. The wall is smooth at the pixel scale (conduction),
//! the front's ramp spans several pixels, and the MAD ignores the few edges left. The
//! burst's NETD is the median of the frames' values; CNR = contrast / NETD.
//!
//! **Wedges.** On the burst's median front: per row the depth `d = x_ref − x`, where
//! `x_ref` is the median front over ±[`WEDGE_REFERENCE_MM`] of span. A turbulent
//! wedge (bugstrike, roughness) pulls the front upstream in a V whose apex lies far
//! upstream of the front; the crossflow saw-teeth of a clean front are V's too, along
//! the same characteristics, but shallow. A wedge is a run of rows whose depth exceeds
//! [`WEDGE_MIN_DEPTH_XC`] of the chord (teeth reach ~0.04 c on the simulator's crossflow
//! fronts, bugstrike apexes 0.06–0.11 c); the span it cuts off is the run widened while
//! the depth stays above [`WEDGE_EDGE_MM`].

use crate::grid::Grid;
use crate::image::Image;
use crate::records::{BurstQuality, FrontLine};
use crate::resample::GridMap;

/// Grid cells between NETD sample pixels, along both axes.
pub const NETD_STRIDE: usize = 8;

/// Span half-window of the wedge reference front, mm.
pub const WEDGE_REFERENCE_MM: f64 = 100.0;

/// Least depth of a wedge's apex below the reference front, chord fractions.
pub const WEDGE_MIN_DEPTH_XC: f64 = 0.045;

/// A wedge's span ends where its depth falls below this, mm.
pub const WEDGE_EDGE_MM: f64 = 3.0;

/// Per-burst accumulator of the quality figures; every buffer sized at construction.
#[derive(Debug, Clone)]
pub struct QualityStats {
    grid: Grid,
    chord_mm: f64,
    max_frames: usize,
    contrast: Vec<f32>,
    netd: Vec<f64>,
    decided_sum: f64,
    used: usize,
    reference: Vec<f32>,
    window: Vec<f32>,
}

/// The frame's NETD from its temperature image and grid map (module docs), with its
/// sample buffer sized once for the grid. Runs on the frame's own map, in the
/// registration half of the pipeline; the figure then travels with the frame to
/// [`QualityStats::add_frame`].
#[derive(Debug, Clone)]
pub struct NetdProbe {
    residuals: Vec<f32>,
}

impl NetdProbe {
    /// For maps of `grid`.
    pub fn new(grid: Grid) -> Self {
        let samples = grid.width.div_ceil(NETD_STRIDE) * grid.height.div_ceil(NETD_STRIDE);
        Self {
            residuals: Vec::with_capacity(samples),
        }
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        4 * self.residuals.capacity()
    }

    /// σ of the pixel noise of `temp` on the model pixels `map` samples, or `None`
    /// with fewer than 32 samples. Allocation-free.
    pub fn measure(&mut self, temp: &Image<f32>, map: &GridMap) -> Option<f64> {
        let g = map.grid();
        self.residuals.clear();
        let (w, h) = temp.size();
        for i in (0..g.height).step_by(NETD_STRIDE) {
            for p in map.row(i).iter().step_by(NETD_STRIDE) {
                if !p[0].is_finite() {
                    continue;
                }
                let (u, v) = (p[0].round() as isize, p[1].round() as isize);
                if u < 1 || v < 1 || u as usize + 1 >= w || v as usize + 1 >= h {
                    continue;
                }
                let (u, v) = (u as usize, v as usize);
                let c = temp.row(v)[u];
                let nb = temp.row(v)[u - 1]
                    + temp.row(v)[u + 1]
                    + temp.row(v - 1)[u]
                    + temp.row(v + 1)[u];
                let r = c - 0.25 * nb;
                if r.is_finite() && self.residuals.len() < self.residuals.capacity() {
                    self.residuals.push(r);
                }
            }
        }
        if self.residuals.len() < 32 {
            return None;
        }
        let m = median_f32(&mut self.residuals) as f32;
        for r in self.residuals.iter_mut() {
            *r = (*r - m).abs();
        }
        let mad = median_f32(&mut self.residuals);
        Some(1.4826 * mad / 1.25f64.sqrt())
    }
}

/// Bilinear read of `img` at `(u, v)` (pixel centres at integers), NaN outside.
fn bilinear(img: &Image<f32>, u: f32, v: f32) -> f32 {
    let (w, h) = img.size();
    if !(u >= 0.0 && v >= 0.0) {
        return f32::NAN;
    }
    let (j, i) = (u as usize, v as usize);
    if j + 1 >= w || i + 1 >= h {
        return f32::NAN;
    }
    let (tx, ty) = (u - j as f32, v - i as f32);
    let (r0, r1) = (img.row(i), img.row(i + 1));
    let a = r0[j] * (1.0 - tx) + r0[j + 1] * tx;
    let b = r1[j] * (1.0 - tx) + r1[j + 1] * tx;
    a * (1.0 - ty) + b * ty
}

fn median_f32(v: &mut [f32]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(k, f32::total_cmp);
    *m as f64
}

impl QualityStats {
    /// For `grid`, a chord of `chord_mm`, and bursts of up to `max_frames` used frames.
    pub fn new(grid: Grid, chord_mm: f64, max_frames: usize) -> Self {
        let half = (WEDGE_REFERENCE_MM / grid.pitch).round() as usize;
        Self {
            grid,
            chord_mm,
            max_frames,
            contrast: Vec::with_capacity(grid.height * max_frames),
            netd: Vec::with_capacity(max_frames),
            decided_sum: 0.0,
            used: 0,
            reference: vec![f32::NAN; grid.height],
            window: Vec::with_capacity(2 * half + 1),
        }
    }

    /// Bytes held.
    pub fn scratch_bytes(&self) -> usize {
        4 * (self.contrast.capacity() + self.reference.capacity() + self.window.capacity())
            + 8 * self.netd.capacity()
    }

    /// Starts a new burst.
    pub fn reset(&mut self) {
        self.contrast.clear();
        self.netd.clear();
        self.decided_sum = 0.0;
        self.used = 0;
    }

    /// Adds one used frame: its temperature image (sensor, °C or K), the sensor
    /// position of a grid cell under the frame's pose (`at(column, row)`, `None` off
    /// the sensor: [`crate::resample::CellProjector::at`]), its front, and its NETD as
    /// [`NetdProbe::measure`] gave it. Allocation-free; frames past `max_frames` are
    /// ignored.
    pub fn add_frame(
        &mut self,
        temp: &Image<f32>,
        at: impl Fn(usize, usize) -> Option<[f32; 2]>,
        front: &FrontLine,
        netd: Option<f64>,
    ) {
        if self.used >= self.max_frames {
            return;
        }
        self.used += 1;
        let g = self.grid;
        let decided = front.x_mm.iter().filter(|x| x.is_finite()).count();
        self.decided_sum += decided as f64 / g.height.max(1) as f64;
        // Contrast either side of every decided row's front point.
        let off = super::CONTRAST_OFFSET_MM;
        for (i, &x) in front.x_mm.iter().enumerate().take(g.height) {
            if !x.is_finite() {
                continue;
            }
            let sample = |xm: f64| -> f32 {
                let c = g.col_of(xm).round();
                if c < 0.0 || c >= g.width as f64 {
                    return f32::NAN;
                }
                at(c as usize, i).map_or(f32::NAN, |p| bilinear(temp, p[0], p[1]))
            };
            let d = sample(x as f64 - off) - sample(x as f64 + off);
            if d.is_finite() {
                self.contrast.push(d);
            }
        }
        if let Some(n) = netd {
            self.netd.push(n);
        }
    }

    /// The burst's figures, with the wedges located on `burst_front` (the burst's median
    /// front). NaN where the burst had no used frame or no decided row.
    pub fn finish(&mut self, burst_front: &FrontLine) -> BurstQuality {
        let (wedges, span_lost) = self.wedges(burst_front);
        let contrast_k = median_f32(&mut self.contrast).abs();
        let netd = {
            let n = self.netd.len();
            if n == 0 {
                f64::NAN
            } else {
                self.netd.sort_by(f64::total_cmp);
                self.netd[n / 2]
            }
        };
        BurstQuality {
            rows_decided: if self.used > 0 {
                self.decided_sum / self.used as f64
            } else {
                f64::NAN
            },
            contrast_k,
            cnr: contrast_k / netd,
            wedges,
            span_lost,
        }
    }

    /// Turbulent wedges on `front` and the fraction of the span they cut off.
    fn wedges(&mut self, front: &FrontLine) -> (u32, f64) {
        let g = self.grid;
        let h = g.height.min(front.x_mm.len());
        let x = &front.x_mm[..h];
        if x.iter().all(|v| !v.is_finite()) {
            return (0, f64::NAN);
        }
        let half = self.window.capacity() / 2;
        for i in 0..h {
            self.window.clear();
            for &v in &x[i.saturating_sub(half)..(i + half + 1).min(h)] {
                if v.is_finite() {
                    self.window.push(v);
                }
            }
            self.reference[i] = median_f32(&mut self.window) as f32;
        }
        let depth = |i: usize| -> f64 { (self.reference[i] - x[i]) as f64 };
        let min_depth = WEDGE_MIN_DEPTH_XC * self.chord_mm;
        let (mut wedges, mut lost) = (0u32, 0usize);
        let mut i = 0;
        while i < h {
            if depth(i).partial_cmp(&min_depth) != Some(std::cmp::Ordering::Greater) {
                i += 1;
                continue;
            }
            // The wedge's core run (undecided rows inside it do not end it), then its
            // edges widened while the front stays pulled upstream.
            let mut j = i;
            while j + 1 < h && (depth(j + 1) > min_depth || !x[j + 1].is_finite()) {
                j += 1;
            }
            let mut lo = i;
            while lo > 0 && depth(lo - 1) > WEDGE_EDGE_MM {
                lo -= 1;
            }
            let mut hi = j;
            while hi + 1 < h && depth(hi + 1) > WEDGE_EDGE_MM {
                hi += 1;
            }
            wedges += 1;
            lost += hi - lo + 1;
            i = hi + 1;
        }
        (wedges, lost as f64 / g.height as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use irfront_testkit::rng::{Generator, XorShift64};

    fn grid(h: usize) -> Grid {
        Grid {
            x_min: 0.0,
            z_max: h as f64 * 0.25,
            pitch: 0.5,
            width: 2000,
            height: h,
        }
    }

    #[test]
    fn a_deep_v_is_a_wedge_and_shallow_teeth_are_not() {
        let h = 800;
        let mut q = QualityStats::new(grid(h), 1000.0, 4);
        let mut f = FrontLine::new(h);
        let slope = 1.0 / 10f64.to_radians().tan();
        for i in 0..h {
            let z = i as f64 * 0.5;
            let mut x = 500.0;
            // Teeth 30 mm deep every 60 mm.
            let t = (z % 60.0) - 30.0;
            x = f64::min(x, 470.0 + t.abs() * slope);
            // One wedge, apex 100 mm upstream at z = 200 mm.
            x = x.min(400.0 + (z - 200.0).abs() * slope);
            f.x_mm[i] = x as f32;
        }
        let (n, lost) = q.wedges(&f);
        assert_eq!(n, 1);
        // The V is 2·100·tan 10° ≈ 35 mm wide at the front: 0.0882 of 200 mm... of the
        // 400 mm span here.
        let want = 2.0 * 100.0 * 10f64.to_radians().tan() / 400.0;
        assert!((lost - want).abs() < 0.02, "{lost} vs {want}");
        for i in 0..h {
            let z = i as f64 * 0.5;
            let t = (z % 60.0) - 30.0;
            f.x_mm[i] = f64::min(500.0, 470.0 + t.abs() * slope) as f32;
        }
        assert_eq!(q.wedges(&f).0, 0);
    }

    #[test]
    fn netd_from_white_noise() {
        let (w, h) = (256, 256);
        let mut rng = XorShift64::new(0x1234_5678_9abc_def0);
        let mut gauss = || {
            let mut s = 0.0;
            for _ in 0..12 {
                s += rng.uniform();
            }
            (s - 6.0) as f32
        };
        let mut t = Image::new(w, h, 0.0f32);
        for v in t.as_mut_slice() {
            *v = 20.0 + 0.06 * gauss();
        }
        let g = Grid {
            x_min: 0.0,
            z_max: 0.0,
            pitch: 1.0,
            width: 200,
            height: 200,
        };
        let mut map = GridMap::for_grid(g);
        map.set_positions_for_test(|j, i| [j as f32 + 20.0, i as f32 + 20.0]);
        let netd = NetdProbe::new(g).measure(&t, &map).expect("enough samples");
        assert!((netd / 0.06 - 1.0).abs() < 0.1, "{netd}");
    }
}
