//! The three camera-file forms of FORMAT.md §3 and the conversions among them
//! (`calib intrinsics --opencv-yaml/--ros-yaml`, `calib convert`):
//!
//! - **toml**: the `[camera]` table of rig.toml ([`super::camera_toml`]);
//! - **opencv**: OpenCV's FileStorage YAML (`%YAML:1.0`, `image_width`,
//!   `image_height`, `camera_matrix` and `distortion_coefficients` 1×8 as
//!   `!!opencv-matrix`), as `cv2.FileStorage` reads and writes it;
//! - **ros**: a ROS `sensor_msgs/CameraInfo` as YAML (`height`, `width`,
//!   `distortion_model: rational_polynomial`, `D` of 8, `K`, `R`, `P`).
//!
//! Reading accepts what those tools write for this model: OpenCV's matrices with
//! their `data` over several lines, 4, 5 or 8 coefficients (more only when the
//! thin-prism and tilt terms are zero); ROS `plumb_bob` (5) or
//! `rational_polynomial` (8), and also the `camera_calibration_parsers` file form
//! (`image_width`, `camera_matrix: {data}`, `distortion_coefficients: {data}`). The
//! YAML is read by a small reader of exactly these keys: OpenCV's `%YAML:1.0`
//! directive and `!!opencv-matrix` tags are not YAML 1.2, which general YAML
//! crates reject.

use std::fmt::Write as _;
use std::path::Path;

use irfront_core::rig::CameraSpec;

use super::{IntrinsicsError, camera_toml};

/// A camera-file form.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CameraFileForm {
    /// The `[camera]` TOML table.
    Toml,
    /// OpenCV FileStorage YAML.
    OpenCv,
    /// ROS `camera_info` YAML.
    Ros,
}

impl std::str::FromStr for CameraFileForm {
    type Err = IntrinsicsError;
    /// `toml`, `opencv` or `ros`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "toml" => Ok(Self::Toml),
            "opencv" => Ok(Self::OpenCv),
            "ros" => Ok(Self::Ros),
            _ => Err(IntrinsicsError::InvalidArgument(format!(
                "--to must be toml, opencv or ros, got {s:?}"
            ))),
        }
    }
}

/// Floats in Rust's shortest round-trip form, always with a `.` or exponent.
fn num(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'i', 'N']) {
        s
    } else {
        format!("{s}.0")
    }
}

fn list(v: &[f64]) -> String {
    v.iter().map(|&x| num(x)).collect::<Vec<_>>().join(", ")
}

/// OpenCV FileStorage YAML of `cam`.
pub fn opencv_yaml(cam: &CameraSpec) -> String {
    let k = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0];
    let mut s = String::from("%YAML:1.0\n---\n");
    let _ = writeln!(s, "image_width: {}", cam.width);
    let _ = writeln!(s, "image_height: {}", cam.height);
    let _ = writeln!(
        s,
        "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {} ]",
        list(&k)
    );
    let _ = writeln!(
        s,
        "distortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 8\n   dt: d\n   data: [ {} ]",
        list(&cam.dist)
    );
    s
}

/// ROS `sensor_msgs/CameraInfo` YAML of `cam` (`R` identity, `P = [K | 0]`).
pub fn ros_yaml(cam: &CameraSpec) -> String {
    let k = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0];
    let r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let p = [
        cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
    ];
    let mut s = String::from("header:\n  frame_id: camera\n");
    let _ = writeln!(s, "height: {}", cam.height);
    let _ = writeln!(s, "width: {}", cam.width);
    s.push_str("distortion_model: rational_polynomial\n");
    let _ = writeln!(s, "D: [{}]", list(&cam.dist));
    let _ = writeln!(s, "K: [{}]", list(&k));
    let _ = writeln!(s, "R: [{}]", list(&r));
    let _ = writeln!(s, "P: [{}]", list(&p));
    s.push_str("binning_x: 0\nbinning_y: 0\n");
    s.push_str(
        "roi:\n  x_offset: 0\n  y_offset: 0\n  height: 0\n  width: 0\n  do_rectify: false\n",
    );
    s
}

/// `cam` in `form`.
pub fn camera_file(cam: &CameraSpec, form: CameraFileForm) -> String {
    match form {
        CameraFileForm::Toml => camera_toml(cam),
        CameraFileForm::OpenCv => opencv_yaml(cam),
        CameraFileForm::Ros => ros_yaml(cam),
    }
}

/// The form of `text`: TOML if it has a `[camera]` table, OpenCV if it has the
/// `%YAML:1.0` directive or an `!!opencv-matrix`, ROS if it has a
/// `distortion_model`.
pub fn detect_form(text: &str) -> Option<CameraFileForm> {
    if text.lines().any(|l| l.trim() == "[camera]") {
        Some(CameraFileForm::Toml)
    } else if text.trim_start().starts_with("%YAML:1.0") || text.contains("!!opencv-matrix") {
        Some(CameraFileForm::OpenCv)
    } else if text
        .lines()
        .any(|l| l.trim_start().starts_with("distortion_model:"))
    {
        Some(CameraFileForm::Ros)
    } else {
        None
    }
}

/// The value text after `key:` on the first unindented line that starts with it
/// (top-level keys only: a ROS `roi` has a `width` of its own).
fn scalar<'a>(text: &'a str, key: &str) -> Option<&'a str> {
    text.lines().find_map(|l| {
        let rest = l.strip_prefix(key)?.strip_prefix(':')?;
        Some(rest.trim())
    })
}

/// The numbers of the flow list `[a, b, …]` that starts after the first
/// unindented `key:` (possibly as that mapping's `data:`), over as many lines as
/// it takes.
fn numbers(text: &str, key: &str) -> Result<Vec<f64>, String> {
    let start = text
        .lines()
        .scan(0usize, |off, l| {
            let o = *off;
            *off += l.len() + 1;
            Some((o, l))
        })
        .find(|(_, l)| l.strip_prefix(key).is_some_and(|r| r.starts_with(':')))
        .map(|(o, _)| o)
        .ok_or_else(|| format!("no `{key}`"))?;
    let after = &text[start..];
    let open = after
        .find('[')
        .ok_or_else(|| format!("`{key}` has no [ list ]"))?;
    let close = after[open..]
        .find(']')
        .ok_or_else(|| format!("`{key}`: unterminated list"))?;
    after[open + 1..open + close]
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| format!("`{key}`: {t:?} is not a number"))
        })
        .collect()
}

fn int(text: &str, keys: &[&str]) -> Result<usize, String> {
    for k in keys {
        if let Some(v) = scalar(text, k) {
            return v
                .parse()
                .map_err(|_| format!("`{k}`: {v:?} is not a whole number"));
        }
    }
    Err(format!("no `{}`", keys.join("` or `")))
}

/// The 8 coefficients of OpenCV's order from `d` (4, 5, 8, or more with the
/// extra terms zero).
fn dist8(d: &[f64]) -> Result<[f64; 8], String> {
    if !matches!(d.len(), 4 | 5 | 8 | 12 | 14) {
        return Err(format!(
            "{} distortion coefficients (want 4, 5 or 8)",
            d.len()
        ));
    }
    if d.iter().skip(8).any(|&v| v != 0.0) {
        return Err("thin-prism or tilt distortion terms are not zero (the camera model has k1..k6, p1, p2 only)".into());
    }
    let mut out = [0.0; 8];
    for (o, v) in out.iter_mut().zip(d) {
        *o = *v;
    }
    Ok(out)
}

fn from_k(k: &[f64], dist: [f64; 8], width: usize, height: usize) -> Result<CameraSpec, String> {
    if k.len() != 9 {
        return Err(format!("camera matrix has {} numbers, want 9", k.len()));
    }
    if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(
            "camera matrix is not [fx 0 cx; 0 fy cy; 0 0 1] (skew is not supported)".into(),
        );
    }
    Ok(CameraSpec {
        width,
        height,
        fx: k[0],
        fy: k[4],
        cx: k[2],
        cy: k[5],
        dist,
    })
}

fn parse_opencv(text: &str) -> Result<CameraSpec, String> {
    let w = int(text, &["image_width"])?;
    let h = int(text, &["image_height"])?;
    let k = numbers(text, "camera_matrix")?;
    let d = dist8(&numbers(text, "distortion_coefficients")?)?;
    from_k(&k, d, w, h)
}

fn parse_ros(text: &str) -> Result<CameraSpec, String> {
    let model = scalar(text, "distortion_model")
        .unwrap_or("")
        .trim_matches(['"', '\'']);
    if !matches!(model, "rational_polynomial" | "plumb_bob") {
        return Err(format!(
            "distortion_model {model:?} (want rational_polynomial or plumb_bob)"
        ));
    }
    let w = int(text, &["width", "image_width"])?;
    let h = int(text, &["height", "image_height"])?;
    // The message form (K, D) or the camera_calibration_parsers file form.
    let k = numbers(text, "K").or_else(|_| numbers(text, "camera_matrix"))?;
    let d = numbers(text, "D").or_else(|_| numbers(text, "distortion_coefficients"))?;
    from_k(&k, dist8(&d)?, w, h)
}

fn parse_toml(text: &str) -> Result<CameraSpec, String> {
    #[derive(serde::Deserialize)]
    struct Doc {
        camera: CameraSpec,
    }
    toml::from_str::<Doc>(text)
        .map(|d| d.camera)
        .map_err(|e| e.message().to_string())
}

/// Parses a camera file of any of the three forms (told by [`detect_form`]);
/// `path` names it in the error.
pub fn parse_camera_file(text: &str, path: &Path) -> Result<CameraSpec, IntrinsicsError> {
    let err = |reason: String| IntrinsicsError::CameraFile {
        path: path.to_path_buf(),
        reason,
    };
    let form = detect_form(text).ok_or_else(|| {
        err("not a camera file: no [camera] table, no %YAML:1.0 / !!opencv-matrix, no distortion_model".into())
    })?;
    let cam = match form {
        CameraFileForm::Toml => parse_toml(text),
        CameraFileForm::OpenCv => parse_opencv(text),
        CameraFileForm::Ros => parse_ros(text),
    }
    .map_err(err)?;
    let ok = cam.width > 0
        && cam.height > 0
        && [cam.fx, cam.fy, cam.cx, cam.cy]
            .iter()
            .all(|v| v.is_finite())
        && cam.fx > 0.0
        && cam.fy > 0.0
        && cam.dist.iter().all(|v| v.is_finite());
    if !ok {
        return Err(err(format!(
            "implausible camera {}x{} fx {} fy {}",
            cam.width, cam.height, cam.fx, cam.fy
        )));
    }
    Ok(cam)
}

/// Writes `text` to `path`.
pub fn write_text(path: &Path, text: &str) -> Result<(), IntrinsicsError> {
    std::fs::write(path, text).map_err(|e| IntrinsicsError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// `calib convert`: reads `input` (any form), writes it to `output` in `to`.
pub fn convert(
    input: &Path,
    output: &Path,
    to: CameraFileForm,
) -> Result<CameraSpec, IntrinsicsError> {
    let text = std::fs::read_to_string(input).map_err(|e| IntrinsicsError::CameraFile {
        path: input.to_path_buf(),
        reason: e.to_string(),
    })?;
    let cam = parse_camera_file(&text, input)?;
    write_text(output, &camera_file(&cam, to))?;
    Ok(cam)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> CameraSpec {
        CameraSpec {
            width: 640,
            height: 512,
            fx: 1003.25,
            fy: 1001.5,
            cx: 327.4,
            cy: 250.6,
            dist: [-0.35, 0.16, 6e-4, -4e-4, -0.04, 0.05, 0.02, 0.0],
        }
    }

    #[test]
    fn every_form_round_trips_exactly() {
        for form in [
            CameraFileForm::Toml,
            CameraFileForm::OpenCv,
            CameraFileForm::Ros,
        ] {
            let t = camera_file(&cam(), form);
            assert_eq!(detect_form(&t), Some(form), "{t}");
            assert_eq!(parse_camera_file(&t, Path::new("x")).unwrap(), cam(), "{t}");
        }
    }

    #[test]
    fn opencv_written_multiline_and_five_terms_parse() {
        // As cv2.FileStorage writes it: data over several lines, 5 coefficients.
        let t = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 512\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1.0032500000000000e+03, 0., 3.2740000000000001e+02, 0.,\n       1.0015000000000000e+03, 2.5060000000000002e+02, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ -3.5e-01, 1.6e-01, 6.0e-04, -4.0e-04,\n       -4.0e-02 ]\n";
        let c = parse_camera_file(t, Path::new("x")).unwrap();
        assert_eq!(c.fx, 1003.25);
        assert!((c.cy - 250.6).abs() < 1e-12);
        assert_eq!(c.dist, [-0.35, 0.16, 6e-4, -4e-4, -0.04, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn bad_files_name_the_reason() {
        let p = Path::new("cam.yaml");
        for (t, want) in [
            ("hello", "not a camera file"),
            ("%YAML:1.0\nimage_width: 640\n", "image_height"),
            (
                "distortion_model: equidistant\nwidth: 1\nheight: 1\nK: [1,0,0,0,1,0,0,0,1]\nD: [0,0,0,0]\n",
                "equidistant",
            ),
            (
                "distortion_model: plumb_bob\nwidth: 4\nheight: 4\nK: [1,0.5,0,0,1,0,0,0,1]\nD: [0,0,0,0,0]\n",
                "skew",
            ),
            (
                "distortion_model: plumb_bob\nwidth: 4\nheight: 4\nK: [1,0,0,0,1,0,0,0,1]\nD: [0,0,0]\n",
                "3 distortion",
            ),
        ] {
            let e = parse_camera_file(t, p).unwrap_err().to_string();
            assert!(e.contains(want) && e.contains("cam.yaml"), "{e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }
}
