//! The rig: camera, model, fiducials, output grid and detection settings, exactly as
//! `rig.toml` holds them (FORMAT.md §2), plus irfront's optional `[processing]` table.
//!
//! These are plain serde types with `deny_unknown_fields`; parsing text lives in
//! `irfront-bundle`, validation ([`Rig::validate`]) here. [`Rig::into_valid`] checks
//! once and returns a [`ValidRig`], the only form the stages
//! ([`crate::pipeline::Pipeline::new`], [`crate::pose::PoseSolver::new`],
//! [`crate::front::FrontDetector::new`]) accept, so none of them checks again.

use std::ops::Deref;

use serde::{Deserialize, Serialize};

use crate::CoreError;

/// The whole rig description.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    /// Camera intrinsics and sensor size.
    pub camera: CameraSpec,
    /// The model (wing) geometry.
    pub model: ModelSpec,
    /// Exactly three fiducials, listed counterclockwise about their common centroid.
    /// (Defaulted to empty when absent so that [`Rig::validate`] reports the count.)
    #[serde(default)]
    pub fiducial: Vec<FiducialSpec>,
    /// Fiducial appearance.
    #[serde(default)]
    pub fiducials: FiducialsSpec,
    /// The output grid on the model.
    pub grid: GridSpec,
    /// Front-detection settings.
    #[serde(default)]
    pub detection: DetectionSpec,
    /// irfront extension: processing parameters, all optional with documented defaults.
    #[serde(default)]
    pub processing: ProcessingSpec,
}

/// `[camera]`: OpenCV rational model, FORMAT.md §1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Sensor width in pixels.
    pub width: usize,
    /// Sensor height in pixels.
    pub height: usize,
    /// Focal length in x, pixels.
    pub fx: f64,
    /// Focal length in y, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Distortion in OpenCV order `[k1, k2, p1, p2, k3, k4, k5, k6]`.
    #[serde(default)]
    pub dist: [f64; 8],
}

/// `[model]`: chord, leading edge and optional surface height table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Chord length, mm.
    pub chord_mm: f64,
    /// Leading-edge x at z = 0, mm.
    pub le_x0_mm: f64,
    /// Leading-edge sweep: dx/dz.
    pub le_dxdz: f64,
    /// Optional surface height table; without it the surface is the plane Y = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceSpec>,
}

impl ModelSpec {
    /// Leading-edge x at span station z, mm.
    pub fn le_x(&self, z_mm: f64) -> f64 {
        self.le_x0_mm + self.le_dxdz * z_mm
    }

    /// Chord fraction of the point (x, z): `(x − x_le(z)) / chord`.
    pub fn xc(&self, x_mm: f64, z_mm: f64) -> f64 {
        (x_mm - self.le_x(z_mm)) / self.chord_mm
    }

    /// x (mm) of chord fraction `xc` at span station z: the inverse of [`Self::xc`].
    pub fn x_of_xc(&self, xc: f64, z_mm: f64) -> f64 {
        self.le_x(z_mm) + xc * self.chord_mm
    }
}

/// `[model.surface]`: Y(x, z) in mm, bilinear between knots, `y_mm[iz][ix]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSpec {
    /// Streamwise knots, strictly increasing, mm.
    pub x_mm: Vec<f64>,
    /// Spanwise knots, strictly increasing, mm.
    pub z_mm: Vec<f64>,
    /// Heights, `y_mm[iz][ix]`, mm.
    pub y_mm: Vec<Vec<f64>>,
}

/// One `[[fiducial]]`: its four corners in the model frame, counterclockwise as seen
/// from the camera (+X right, +Z up).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiducialSpec {
    /// Four corners `[X, Y, Z]`, mm.
    pub corners_mm: Vec<[f64; 3]>,
}

/// Whether fiducials look hotter or colder than the painted surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Polarity {
    /// Fiducials look hotter (they reflect a warm environment).
    #[default]
    Bright,
    /// Fiducials look colder.
    Dark,
}

/// `[fiducials]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct FiducialsSpec {
    /// Default `"bright"`.
    #[serde(default)]
    pub polarity: Polarity,
}

/// `[grid]`: the uniform output grid in model coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// First column's x, mm.
    pub x_min_mm: f64,
    /// Last column's x, mm.
    pub x_max_mm: f64,
    /// Bottom row's z, mm.
    pub z_min_mm: f64,
    /// Top row's z, mm.
    pub z_max_mm: f64,
    /// Grid pitch, mm.
    pub pitch_mm: f64,
}

/// `[detection]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionSpec {
    /// Characteristic transition directions, degrees from +X toward +Z. Default `[10, -10]`.
    #[serde(default = "default_angles")]
    pub angles_deg: Vec<f64>,
}

fn default_angles() -> Vec<f64> {
    vec![10.0, -10.0]
}

impl Default for DetectionSpec {
    fn default() -> Self {
        Self {
            angles_deg: default_angles(),
        }
    }
}

/// `[processing]` (irfront extension; every key optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProcessingSpec {
    /// Gaussian low-pass sigma for the %-variation normalisation, sensor pixels. Default 24.
    pub lowpass_sigma_px: f64,
    /// Heating guard: where |low-passed (T − T_freestream)| is below this many kelvin the
    /// %-variation pixel is flagged invalid instead of amplifying noise. Default 0.05 K.
    pub min_heating_k: f64,
    /// Lanczos kernel half-width `a` for resampling onto the grid. Default 3.
    pub lanczos_a: usize,
    /// Low-pass cutoff wavelength for front detection, mm. Default 2.
    pub front_lowpass_mm: f64,
    /// A pose whose fiducial-corner reprojection RMS exceeds this is rejected. Default 1.5 px.
    pub max_reproj_rms_px: f64,
    /// Super-resolved burst average (paper §7) on the grid refined by this factor (2 =
    /// half the pitch); 0 = off. Default 0: it remaps every posed frame a second time,
    /// onto factor² as many cells (about 4× the resample's time at 2), so it is meant
    /// for post-flight `irfront replay`, not the aircraft's frame budget. 0..=4.
    pub superres_factor: usize,
}

impl Default for ProcessingSpec {
    fn default() -> Self {
        Self {
            lowpass_sigma_px: 24.0,
            min_heating_k: 0.05,
            lanczos_a: 3,
            front_lowpass_mm: 2.0,
            max_reproj_rms_px: 1.5,
            superres_factor: 0,
        }
    }
}

fn invalid(key: impl Into<String>, reason: impl Into<String>) -> CoreError {
    CoreError::InvalidRig {
        key: key.into(),
        reason: reason.into(),
    }
}

/// Signed area of a polygon in the (X, Z) plane; positive when counterclockwise as seen
/// from the camera (+X right, +Z up).
pub fn signed_area_xz(pts: &[[f64; 3]]) -> f64 {
    let n = pts.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = pts[i];
        let q = pts[(i + 1) % n];
        a += p[0] * q[2] - q[0] * p[2];
    }
    0.5 * a
}

impl Rig {
    /// Checks every constraint of FORMAT.md §2; the error names the key and the reason.
    pub fn validate(&self) -> Result<(), CoreError> {
        let c = &self.camera;
        if c.width < 8 || c.height < 8 || c.width > 16384 || c.height > 16384 {
            return Err(invalid(
                "camera.width/height",
                format!("{}x{} is not a plausible sensor size", c.width, c.height),
            ));
        }
        for (k, v) in [("camera.fx", c.fx), ("camera.fy", c.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(k, format!("must be a positive number, got {v}")));
            }
        }
        for (k, v, n) in [("camera.cx", c.cx, c.width), ("camera.cy", c.cy, c.height)] {
            if !(v.is_finite() && v >= -0.5 && v <= n as f64 - 0.5) {
                return Err(invalid(
                    k,
                    format!(
                        "must lie on the sensor (-0.5..={}), got {v}",
                        n as f64 - 0.5
                    ),
                ));
            }
        }
        if let Some(i) = c.dist.iter().position(|d| !d.is_finite()) {
            return Err(invalid(format!("camera.dist[{i}]"), "must be finite"));
        }
        let m = &self.model;
        if !(m.chord_mm.is_finite() && m.chord_mm > 0.0) {
            return Err(invalid(
                "model.chord_mm",
                format!("must be positive, got {}", m.chord_mm),
            ));
        }
        if !m.le_x0_mm.is_finite() || !m.le_dxdz.is_finite() {
            return Err(invalid("model.le_x0_mm/le_dxdz", "must be finite"));
        }
        if let Some(s) = &m.surface {
            validate_surface(s)?;
        }
        if self.fiducial.len() != 3 {
            return Err(invalid(
                "fiducial",
                format!(
                    "exactly three [[fiducial]] tables are required, found {}",
                    self.fiducial.len()
                ),
            ));
        }
        let mut centroids = [[0.0f64; 3]; 3];
        for (i, f) in self.fiducial.iter().enumerate() {
            let key = format!("fiducial[{i}].corners_mm");
            if f.corners_mm.len() != 4 {
                return Err(invalid(
                    key,
                    format!("needs four corners, found {}", f.corners_mm.len()),
                ));
            }
            if f.corners_mm.iter().flatten().any(|v| !v.is_finite()) {
                return Err(invalid(key, "corners must be finite"));
            }
            if let Some((j, k)) = duplicate_corner(&f.corners_mm) {
                return Err(invalid(
                    key,
                    format!("corners {j} and {k} coincide in (X, Z)"),
                ));
            }
            let a = signed_area_xz(&f.corners_mm);
            if a <= 0.0 {
                return Err(invalid(
                    key,
                    format!(
                        "corners must be counterclockwise as seen from the camera (+X right, +Z up); signed area is {a:.3} mm²"
                    ),
                ));
            }
            if let Some(j) = reflex_corner(&f.corners_mm) {
                return Err(invalid(
                    key,
                    format!(
                        "the corners must form a convex quadrilateral, listed counterclockwise; corner {j} turns clockwise"
                    ),
                ));
            }
            for p in &f.corners_mm {
                for d in 0..3 {
                    centroids[i][d] += p[d] / 4.0;
                }
            }
        }
        let tri = signed_area_xz(&centroids);
        if tri <= 0.0 {
            return Err(invalid(
                "fiducial",
                format!(
                    "the three fiducials must be listed counterclockwise about their common centroid; signed area is {tri:.3} mm²"
                ),
            ));
        }
        let g = &self.grid;
        for (k, v) in [
            ("grid.x_min_mm", g.x_min_mm),
            ("grid.x_max_mm", g.x_max_mm),
            ("grid.z_min_mm", g.z_min_mm),
            ("grid.z_max_mm", g.z_max_mm),
        ] {
            if !v.is_finite() {
                return Err(invalid(k, "must be finite"));
            }
        }
        if !(g.pitch_mm.is_finite() && g.pitch_mm > 0.0) {
            return Err(invalid(
                "grid.pitch_mm",
                format!("must be positive, got {}", g.pitch_mm),
            ));
        }
        if g.x_max_mm <= g.x_min_mm {
            return Err(invalid(
                "grid.x_max_mm",
                format!("must exceed x_min_mm ({} <= {})", g.x_max_mm, g.x_min_mm),
            ));
        }
        if g.z_max_mm <= g.z_min_mm {
            return Err(invalid(
                "grid.z_max_mm",
                format!("must exceed z_min_mm ({} <= {})", g.z_max_mm, g.z_min_mm),
            ));
        }
        let w = ((g.x_max_mm - g.x_min_mm) / g.pitch_mm).round() + 1.0;
        let h = ((g.z_max_mm - g.z_min_mm) / g.pitch_mm).round() + 1.0;
        if w * h > 64.0e6 || w < 8.0 || h < 8.0 {
            return Err(invalid(
                "grid",
                format!("grid of {w}x{h} cells is not plausible (8..64 M cells)"),
            ));
        }
        if self.detection.angles_deg.is_empty() {
            return Err(invalid("detection.angles_deg", "needs at least one angle"));
        }
        if let Some(a) = self
            .detection
            .angles_deg
            .iter()
            .find(|a| !a.is_finite() || a.abs() > 90.0)
        {
            return Err(invalid(
                "detection.angles_deg",
                format!("angles must lie in [-90, 90] degrees, got {a}"),
            ));
        }
        let p = &self.processing;
        if !(p.lowpass_sigma_px.is_finite() && p.lowpass_sigma_px >= 1.0) {
            return Err(invalid("processing.lowpass_sigma_px", "must be >= 1"));
        }
        if !(p.min_heating_k.is_finite() && p.min_heating_k >= 0.0) {
            return Err(invalid("processing.min_heating_k", "must be >= 0"));
        }
        if !(1..=8).contains(&p.lanczos_a) {
            return Err(invalid("processing.lanczos_a", "must be 1..=8"));
        }
        if !(p.front_lowpass_mm.is_finite() && p.front_lowpass_mm > 0.0) {
            return Err(invalid("processing.front_lowpass_mm", "must be positive"));
        }
        if !(p.max_reproj_rms_px.is_finite() && p.max_reproj_rms_px > 0.0) {
            return Err(invalid("processing.max_reproj_rms_px", "must be positive"));
        }
        if p.superres_factor > 4 {
            return Err(invalid(
                "processing.superres_factor",
                "must be 0 (off) or 1..=4",
            ));
        }
        Ok(())
    }

    /// Checks the rig ([`Rig::validate`]) and returns it as a [`ValidRig`].
    pub fn into_valid(self) -> Result<ValidRig, CoreError> {
        self.validate()?;
        Ok(ValidRig(self))
    }

    /// [`Rig::into_valid`] on a copy.
    pub fn to_valid(&self) -> Result<ValidRig, CoreError> {
        self.clone().into_valid()
    }

    /// Leading-edge x at span station z, mm ([`ModelSpec::le_x`]).
    pub fn le_x(&self, z_mm: f64) -> f64 {
        self.model.le_x(z_mm)
    }

    /// Chord fraction of the point (x, z): `(x − x_le(z)) / chord` ([`ModelSpec::xc`]).
    pub fn xc(&self, x_mm: f64, z_mm: f64) -> f64 {
        self.model.xc(x_mm, z_mm)
    }

    /// x (mm) of chord fraction `xc` at span station z ([`ModelSpec::x_of_xc`]).
    pub fn x_of_xc(&self, xc: f64, z_mm: f64) -> f64 {
        self.model.x_of_xc(xc, z_mm)
    }
}

/// A rig that passed [`Rig::validate`]; only [`Rig::into_valid`] (or `TryFrom`) makes
/// one, and it derefs to the [`Rig`] for reading. The stages take this instead of
/// checking the rig again.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct ValidRig(Rig);

impl ValidRig {
    /// The rig.
    pub fn rig(&self) -> &Rig {
        &self.0
    }

    /// The rig, for editing (it must then be validated again).
    pub fn into_rig(self) -> Rig {
        self.0
    }
}

impl Deref for ValidRig {
    type Target = Rig;
    fn deref(&self) -> &Rig {
        &self.0
    }
}

impl TryFrom<Rig> for ValidRig {
    type Error = CoreError;
    fn try_from(rig: Rig) -> Result<Self, CoreError> {
        rig.into_valid()
    }
}

/// The first pair of corners that coincide in (X, Z), if any.
fn duplicate_corner(pts: &[[f64; 3]]) -> Option<(usize, usize)> {
    (0..pts.len()).find_map(|j| {
        (j + 1..pts.len())
            .find(|&k| pts[j][0] == pts[k][0] && pts[j][2] == pts[k][2])
            .map(|k| (j, k))
    })
}

/// The first corner where the (X, Z) outline does not turn counterclockwise (a reflex
/// or self-intersecting quadrilateral), if any. Call after the signed area is positive.
fn reflex_corner(pts: &[[f64; 3]]) -> Option<usize> {
    let n = pts.len();
    (0..n).find(|&j| {
        let a = pts[(j + n - 1) % n];
        let b = pts[j];
        let c = pts[(j + 1) % n];
        let cross = (b[0] - a[0]) * (c[2] - b[2]) - (b[2] - a[2]) * (c[0] - b[0]);
        cross <= 0.0
    })
}

fn validate_surface(s: &SurfaceSpec) -> Result<(), CoreError> {
    let inc = |v: &[f64]| v.windows(2).all(|w| w[1] > w[0]) && v.iter().all(|x| x.is_finite());
    if s.x_mm.is_empty() || !inc(&s.x_mm) {
        return Err(invalid(
            "model.surface.x_mm",
            "needs at least one knot, strictly increasing",
        ));
    }
    if s.z_mm.is_empty() || !inc(&s.z_mm) {
        return Err(invalid(
            "model.surface.z_mm",
            "needs at least one knot, strictly increasing",
        ));
    }
    if s.y_mm.len() != s.z_mm.len() {
        return Err(invalid(
            "model.surface.y_mm",
            format!(
                "needs one row per z knot ({}), found {}",
                s.z_mm.len(),
                s.y_mm.len()
            ),
        ));
    }
    for (iz, row) in s.y_mm.iter().enumerate() {
        if row.len() != s.x_mm.len() {
            return Err(invalid(
                format!("model.surface.y_mm[{iz}]"),
                format!(
                    "needs one value per x knot ({}), found {}",
                    s.x_mm.len(),
                    row.len()
                ),
            ));
        }
        if row.iter().any(|v| !v.is_finite()) {
            return Err(invalid(
                format!("model.surface.y_mm[{iz}]"),
                "values must be finite",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
pub(crate) mod tests {
    use super::*;

    /// The example rig of FORMAT.md §2 (with the two fiducials it elides filled in).
    pub(crate) const EXAMPLE: &str = r#"
[camera]
width = 1024
height = 1024
fx = 2800.0
fy = 2800
cx = 511.5
cy = 511.5
dist = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

[model]
chord_mm = 1372.0
le_x0_mm = 0.0
le_dxdz = 0.0

[[fiducial]]
corners_mm = [[120.0, 0.0, 150.0], [171.0, 0.0, 150.0], [171.0, 0.0, 201.0], [120.0, 0.0, 201.0]]
[[fiducial]]
corners_mm = [[120.0, 0.0, -201.0], [171.0, 0.0, -201.0], [171.0, 0.0, -150.0], [120.0, 0.0, -150.0]]
[[fiducial]]
corners_mm = [[1060.0, 0.0, -25.0], [1111.0, 0.0, -25.0], [1111.0, 0.0, 26.0], [1060.0, 0.0, 26.0]]

[grid]
x_min_mm = 205.0
x_max_mm = 1029.0
z_min_mm = -203.0
z_max_mm = 203.0
pitch_mm = 0.5
"#;

    #[test]
    fn example_parses_with_defaults() {
        let rig: Rig = toml::from_str(EXAMPLE).unwrap();
        rig.validate().unwrap();
        assert_eq!(rig.fiducials.polarity, Polarity::Bright);
        assert_eq!(rig.detection.angles_deg, vec![10.0, -10.0]);
        assert_eq!(rig.camera.fy, 2800.0);
    }

    #[test]
    fn superres_factor_parses_and_is_bounded() {
        let rig: Rig =
            toml::from_str(&format!("{EXAMPLE}\n[processing]\nsuperres_factor = 2\n")).unwrap();
        rig.validate().unwrap();
        assert_eq!(rig.processing.superres_factor, 2);
        let bad: Rig =
            toml::from_str(&format!("{EXAMPLE}\n[processing]\nsuperres_factor = 5\n")).unwrap();
        let e = bad.validate().unwrap_err().to_string();
        assert!(e.contains("processing.superres_factor"), "{e}");
    }

    #[test]
    fn clockwise_fiducial_is_rejected() {
        let mut rig: Rig = toml::from_str(EXAMPLE).unwrap();
        rig.fiducial[0].corners_mm.reverse();
        let e = rig.validate().unwrap_err().to_string();
        assert!(e.contains("fiducial[0].corners_mm"), "{e}");
    }

    #[test]
    fn missing_fiducials_default_to_none_and_are_counted() {
        let cut = EXAMPLE.find("[[fiducial]]").unwrap();
        let grid = EXAMPLE.find("[grid]").unwrap();
        let text = format!("{}{}", &EXAMPLE[..cut], &EXAMPLE[grid..]);
        let rig: Rig = toml::from_str(&text).unwrap();
        let e = rig.validate().unwrap_err().to_string();
        assert!(e.contains("found 0"), "{e}");
    }

    #[test]
    fn bow_tie_and_degenerate_fiducials_are_rejected() {
        let mut rig: Rig = toml::from_str(EXAMPLE).unwrap();
        // A reflex ("arrowhead") quadrilateral with positive area.
        rig.fiducial[1].corners_mm[2] = [130.0, 0.0, -190.0];
        let e = rig.validate().unwrap_err().to_string();
        assert!(
            e.contains("fiducial[1].corners_mm") && e.contains("convex"),
            "{e}"
        );
        let mut rig: Rig = toml::from_str(EXAMPLE).unwrap();
        rig.fiducial[2].corners_mm[3] = rig.fiducial[2].corners_mm[0];
        let e = rig.validate().unwrap_err().to_string();
        assert!(
            e.contains("fiducial[2].corners_mm") && e.contains("coincide"),
            "{e}"
        );
    }

    #[test]
    fn principal_point_must_be_on_the_sensor() {
        let mut rig: Rig = toml::from_str(EXAMPLE).unwrap();
        rig.camera.cx = 2000.0;
        let e = rig.validate().unwrap_err().to_string();
        assert!(e.contains("camera.cx"), "{e}");
    }

    #[test]
    fn valid_rig_is_only_made_by_validation() {
        let rig: Rig = toml::from_str(EXAMPLE).unwrap();
        let v = rig.to_valid().unwrap();
        assert_eq!(v.rig(), &rig);
        assert_eq!(v.camera.width, 1024, "derefs to the rig");
        assert_eq!(toml::to_string(&v).unwrap(), toml::to_string(&rig).unwrap());
        let mut bad = rig;
        bad.camera.fx = -1.0;
        let e = ValidRig::try_from(bad).unwrap_err().to_string();
        assert!(e.contains("camera.fx"), "{e}");
    }

    #[test]
    fn fiducial_order_is_checked() {
        let mut rig: Rig = toml::from_str(EXAMPLE).unwrap();
        rig.fiducial.swap(0, 1);
        assert!(rig.validate().is_err());
    }
}
