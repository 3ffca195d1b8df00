//! What the simulator knows: the `truth.json` written beside a bundle.

use irfront_core::grid::Grid;
use irfront_core::radiometry::BadPixel;
use serde::{Deserialize, Serialize};

use super::render::Region;
use super::scenario::Scenario;
use super::scene::BurstScene;

/// Histogram bin of the dominant x/c.
pub const XC_BIN: f64 = 0.001;

/// Everything true about a simulated flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Truth {
    /// Scenario name.
    pub scenario: String,
    /// RNG seed.
    pub seed: u64,
    /// Sensor width, px.
    pub width: usize,
    /// Sensor height, px.
    pub height: usize,
    /// Chord, mm.
    pub chord_mm: f64,
    /// Grid rows' z, mm, in row order (`front_x_mm` is indexed like this).
    pub grid_z_mm: Vec<f64>,
    /// Which fiducials are visible (`false`: painted over by a cold patch).
    pub fiducial_visible: [bool; 3],
    /// Counts → temperature curve of the array average, and the NETD.
    pub sensor: SensorTruth,
    /// Per burst.
    pub bursts: Vec<BurstTruth>,
    /// Per frame, in acquisition order.
    pub frames: Vec<FrameTruth>,
    /// Injected bad pixels.
    pub bad_pixels: Vec<BadPixelTruth>,
}

/// The sensor's array-average response.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorTruth {
    /// Planck R.
    pub r: f64,
    /// Planck B, K.
    pub b: f64,
    /// Planck F.
    pub f: f64,
    /// Planck O, counts.
    pub o: f64,
    /// NETD, K.
    pub netd_k: f64,
}

/// One bad pixel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BadPixelTruth {
    /// Column.
    pub u: usize,
    /// Row.
    pub v: usize,
    /// `dead`, `stuck` or `flickering`.
    pub kind: String,
}

/// A bugstrike wedge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WedgeTruth {
    /// Apex x, mm.
    pub apex_x_mm: f64,
    /// Apex z, mm.
    pub apex_z_mm: f64,
    /// Half-angle, degrees.
    pub half_angle_deg: f64,
}

/// One burst's truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurstTruth {
    /// Burst number (as in frames.csv).
    pub burst: i64,
    /// Freestream, °C.
    pub freestream_c: f64,
    /// The x/c the straight part of the front was set to.
    pub xc_set: f64,
    /// Reflected environment temperature the fiducials show, °C.
    pub fiducial_env_c: f64,
    /// Fiducial emissivity (their apparent radiance is `ε·wall + (1 − ε)·environment`).
    pub fiducial_emissivity: f64,
    /// Off-model background temperature, °C.
    pub background_c: f64,
    /// Mode of the true front's x/c over the grid rows outside any wedge (histogram
    /// of bin 0.001 x/c, the bin centre of the maximum; ties → the lower bin).
    pub dominant_xc: Option<f64>,
    /// True front x (middle of the transitional ramp) on every grid row; `null` where
    /// the front is outside the grid or the row is inside a wedge.
    pub front_x_mm: Vec<Option<f64>>,
    /// z-intervals `[z_lo, z_hi]` (mm) of the grid rows whose front lies in a wedge.
    pub wedge_z_intervals: Vec<[f64; 2]>,
    /// The wedges.
    pub wedges: Vec<WedgeTruth>,
    /// Laminar minus turbulent wall temperature either side of the front, K (median
    /// over the rows outside wedges; `BurstScene::contrast_k`).
    #[serde(default)]
    pub contrast_k: f64,
    /// `contrast_k` over the sensor's NETD.
    #[serde(default)]
    pub cnr: f64,
    /// Fraction of the grid's span whose front lies in a wedge.
    #[serde(default)]
    pub span_lost: f64,
}

/// A true temperature at one pixel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleTruth {
    /// Column.
    pub u: usize,
    /// Row.
    pub v: usize,
    /// `model`, `fiducial`, `background` or `patch`.
    pub region: Region,
    /// Model point of the pixel centre's ray, mm (`null` for the sky).
    pub xz_mm: Option<[f64; 2]>,
    /// Apparent temperature along the pixel centre's ray, °C.
    pub t_center_c: f64,
    /// Temperature equivalent of the pixel's mean radiance (what a perfect radiometric
    /// chain recovers from the pixel), °C.
    pub t_pixel_c: f64,
}

/// One frame's truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameTruth {
    /// Zero-based frame index (row of frames.csv).
    pub index: usize,
    /// Burst number.
    pub burst: i64,
    /// Acquisition time, s.
    pub t_s: f64,
    /// Freestream, °C.
    pub freestream_c: f64,
    /// True pose: Rodrigues vector.
    pub rvec: [f64; 3],
    /// True pose: translation, mm.
    pub t: [f64; 3],
    /// Projected fiducial corners (12 points, rig order: fiducial-major), px.
    pub corners_px: Vec<[f64; 2]>,
    /// True temperatures at sample pixels (filled once the frame is rendered).
    pub samples: Vec<SampleTruth>,
}

/// The mode of `xcs` by a histogram of bin [`XC_BIN`]: the centre of the fullest bin.
pub fn dominant_xc(xcs: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut bins = std::collections::BTreeMap::<i64, usize>::new();
    for xc in xcs {
        if xc.is_finite() {
            *bins.entry((xc / XC_BIN).floor() as i64).or_default() += 1;
        }
    }
    let mut best: Option<(i64, usize)> = None;
    for (&k, &n) in &bins {
        if best.is_none_or(|(_, bn)| n > bn) {
            best = Some((k, n));
        }
    }
    // (2k + 1) / 2000 rather than (k + ½)·0.001: the correctly rounded bin centre.
    best.map(|(k, _)| (2 * k + 1) as f64 * (0.5 * XC_BIN))
}

/// The truth of one burst of scenario `sc` on its grid.
pub fn burst_truth(scene: &BurstScene, sc: &Scenario) -> BurstTruth {
    let grid = &Grid::from(&sc.rig.grid);
    let m = &sc.rig.model;
    let mut front = Vec::with_capacity(grid.height);
    let mut in_wedge_rows = Vec::new();
    let x_max = grid.x(grid.width - 1);
    for i in 0..grid.height {
        let z = grid.z(i);
        let x = scene.front_x(z);
        if scene.in_wedge(x, z).is_some() {
            front.push(None);
            in_wedge_rows.push(i);
        } else if x < grid.x_min || x > x_max {
            front.push(None);
        } else {
            front.push(Some(x));
        }
    }
    let mut intervals: Vec<[f64; 2]> = Vec::new();
    let mut prev: Option<usize> = None;
    for &i in &in_wedge_rows {
        let z = grid.z(i);
        match (prev, intervals.last_mut()) {
            (Some(p), Some(last)) if p + 1 == i => last[0] = z,
            _ => intervals.push([z, z]),
        }
        prev = Some(i);
    }
    intervals.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let xcs = front
        .iter()
        .enumerate()
        .filter_map(|(i, x)| x.map(|x| m.xc(x, grid.z(i))));
    let contrast_k = scene.median_contrast_k(&sc.rig);
    BurstTruth {
        contrast_k,
        cnr: contrast_k / sc.netd_k,
        span_lost: in_wedge_rows.len() as f64 / grid.height as f64,
        burst: scene.burst as i64,
        freestream_c: scene.freestream_c,
        xc_set: scene.xc_set,
        fiducial_env_c: sc.fiducial_env_c(scene.freestream_c),
        fiducial_emissivity: sc.fid_emissivity,
        background_c: scene.freestream_c + sc.background_dk,
        dominant_xc: dominant_xc(xcs),
        front_x_mm: front,
        wedge_z_intervals: intervals,
        wedges: scene
            .wedges
            .iter()
            .map(|w| WedgeTruth {
                apex_x_mm: w.apex_x,
                apex_z_mm: w.apex_z,
                half_angle_deg: w.half_angle_deg,
            })
            .collect(),
    }
}

/// The name of a bad-pixel kind in `truth.json`.
pub fn bad_name(b: BadPixel) -> &'static str {
    match b {
        BadPixel::Good => "good",
        BadPixel::Dead => "dead",
        BadPixel::Stuck => "stuck",
        BadPixel::Flickering => "flickering",
        BadPixel::OutOfFamily => "out-of-family",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominant_is_the_fullest_bin_centre() {
        let v = [0.3504, 0.3501, 0.3509, 0.2, 0.31, 0.31];
        assert!((dominant_xc(v).unwrap() - 0.3505).abs() < 1e-12);
        assert_eq!(dominant_xc([]), None);
    }
}
