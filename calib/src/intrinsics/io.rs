//! Image loading (16-bit PGM/TIFF through `irfront-bundle`, 8-bit PGM, PNG 8/16-bit),
//! the `[camera]` TOML writer and [`run`], the whole `calib intrinsics` command
//! minus argument parsing.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use irfront_core::Image;
use irfront_core::rig::CameraSpec;

use super::calibrate::calibrate_named;
use super::{
    DistortionModel, IntrinsicsError, IntrinsicsResult, find_chessboard_corners_partial,
    object_points, select_model,
};

fn read_err(path: &Path, reason: impl std::fmt::Display) -> IntrinsicsError {
    IntrinsicsError::ImageRead {
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Parses an 8-bit binary PGM (`P5`, maxval ≤ 255). `None` when the bytes are a
/// PGM with a larger maxval (left to the 16-bit reader).
fn parse_pgm8(bytes: &[u8], path: &Path) -> Result<Option<Image<f32>>, IntrinsicsError> {
    // Header: "P5" then width, height, maxval, separated by whitespace/comments,
    // then exactly one whitespace byte.
    let mut pos = 2;
    let mut fields = [0usize; 3];
    for f in fields.iter_mut() {
        loop {
            match bytes.get(pos) {
                Some(b'#') => {
                    while bytes.get(pos).is_some_and(|&c| c != b'\n') {
                        pos += 1;
                    }
                }
                Some(c) if c.is_ascii_whitespace() => pos += 1,
                Some(_) => break,
                None => return Err(read_err(path, "truncated PGM header")),
            }
        }
        let start = pos;
        while bytes.get(pos).is_some_and(u8::is_ascii_digit) {
            pos += 1;
        }
        *f = std::str::from_utf8(&bytes[start..pos])
            .ok()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| read_err(path, "bad number in PGM header"))?;
    }
    let [w, h, maxval] = fields;
    if maxval > 255 {
        return Ok(None);
    }
    if maxval == 0 || w == 0 || h == 0 {
        return Err(read_err(
            path,
            format!("bad PGM header {w}x{h} maxval {maxval}"),
        ));
    }
    pos += 1;
    let n = w
        .checked_mul(h)
        .ok_or_else(|| read_err(path, "PGM too large"))?;
    let data = bytes
        .get(pos..pos + n)
        .ok_or_else(|| read_err(path, format!("PGM data truncated: need {n} bytes")))?;
    let px = data.iter().map(|&b| b as f32).collect();
    Image::from_vec(w, h, px)
        .map(Some)
        .map_err(|e| read_err(path, e))
}

fn read_png(path: &Path) -> Result<Image<f32>, IntrinsicsError> {
    let f = std::fs::File::open(path).map_err(|e| read_err(path, e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(f));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| read_err(path, e))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| read_err(path, "PNG too large"))?;
    let mut buf = vec![0u8; size];
    let info = reader.next_frame(&mut buf).map_err(|e| read_err(path, e))?;
    let (w, h) = (info.width as usize, info.height as usize);
    let ch = info.color_type.samples();
    let bps = match info.bit_depth {
        png::BitDepth::Sixteen => 2,
        _ => 1,
    };
    let stride = info.line_size;
    // Colour channels are averaged; alpha is ignored.
    let colour = match info.color_type {
        png::ColorType::Rgb | png::ColorType::Rgba => 3,
        _ => 1,
    };
    let mut px = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &buf[y * stride..];
        for x in 0..w {
            let mut acc = 0.0f32;
            for c in 0..colour {
                let o = (x * ch + c) * bps;
                acc += if bps == 2 {
                    u16::from_be_bytes([row[o], row[o + 1]]) as f32
                } else {
                    row[o] as f32
                };
            }
            px.push(acc / colour as f32);
        }
    }
    Image::from_vec(w, h, px).map_err(|e| read_err(path, e))
}

/// Reads a chessboard image as `f32` grey levels: 16-bit PGM or TIFF (through
/// [`irfront_bundle::read_frame`]), 8-bit PGM (`P5`, maxval ≤ 255), or PNG (grey or
/// colour, 8 or 16 bit; colour is averaged). The format is told by magic bytes.
pub fn load_image(path: &Path) -> Result<Image<f32>, IntrinsicsError> {
    let bytes = std::fs::read(path).map_err(|e| read_err(path, e))?;
    if bytes.starts_with(b"\x89PNG") {
        return read_png(path);
    }
    if bytes.starts_with(b"P5")
        && let Some(img) = parse_pgm8(&bytes, path)?
    {
        return Ok(img);
    }
    let img = irfront_bundle::read_frame(path).map_err(|e| read_err(path, e))?;
    let (w, h) = img.size();
    let px = img.as_slice().iter().map(|&v| v as f32).collect();
    Image::from_vec(w, h, px).map_err(|e| read_err(path, e))
}

/// Parses the CLI's `--board COLSxROWS` (inner corners, e.g. `9x6`; `X` accepted).
pub fn parse_board_size(s: &str) -> Result<(usize, usize), IntrinsicsError> {
    let bad = || {
        IntrinsicsError::InvalidArgument(format!(
            "--board must be COLSxROWS inner corners, each at least 2 (e.g. 9x6), got {s:?}"
        ))
    };
    let (c, r) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    let c: usize = c.trim().parse().map_err(|_| bad())?;
    let r: usize = r.trim().parse().map_err(|_| bad())?;
    if c < 2 || r < 2 {
        return Err(bad());
    }
    Ok((c, r))
}

/// The `[camera]` table of FORMAT.md §2 for `cam` (keys width, height, fx, fy, cx,
/// cy, dist in that order; floats in Rust's shortest round-trip form).
pub fn camera_toml(cam: &CameraSpec) -> String {
    let f = |v: f64| {
        let s = format!("{v:?}");
        if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
            s
        } else {
            format!("{s}.0")
        }
    };
    let mut s = String::from("[camera]\n");
    let _ = writeln!(s, "width = {}", cam.width);
    let _ = writeln!(s, "height = {}", cam.height);
    let _ = writeln!(s, "fx = {}", f(cam.fx));
    let _ = writeln!(s, "fy = {}", f(cam.fy));
    let _ = writeln!(s, "cx = {}", f(cam.cx));
    let _ = writeln!(s, "cy = {}", f(cam.cy));
    let d: Vec<String> = cam.dist.iter().map(|&v| f(v)).collect();
    let _ = writeln!(s, "dist = [{}]   # k1 k2 p1 p2 k3 k4 k5 k6", d.join(", "));
    s
}

/// Writes [`camera_toml`] to `path`.
pub fn write_camera_toml(path: &Path, cam: &CameraSpec) -> Result<(), IntrinsicsError> {
    std::fs::write(path, camera_toml(cam)).map_err(|e| IntrinsicsError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// `calib intrinsics`: reads every image ([`load_image`]), finds the `cols × rows`
/// board in it ([`super::find_chessboard_corners_partial`]: a board partly outside
/// the image is used when its corners can be placed on the board in one way; an
/// image where the board is not found is skipped, with a warning naming it and the
/// reason in [`IntrinsicsResult::warnings`]), chooses the distortion model
/// by held-out residual ([`select_model`] among [`DistortionModel::candidates`];
/// from 6 views, below that [`DistortionModel::default_for`]) and calibrates.
///
/// Errors: an unreadable image or one of a different size, fewer than
/// [`super::MIN_VIEWS`] views found, degenerate views.
pub fn run(
    paths: &[PathBuf],
    cols: usize,
    rows: usize,
    square_mm: f64,
) -> Result<IntrinsicsResult, IntrinsicsError> {
    run_with_model(paths, cols, rows, square_mm, None)
}

/// Views from which [`run`] chooses the model by held-out residual.
pub const SELECT_MIN_VIEWS: usize = 6;

/// [`run`] with the distortion model forced (`None`: chosen as [`run`] does).
pub fn run_with_model(
    paths: &[PathBuf],
    cols: usize,
    rows: usize,
    square_mm: f64,
    model: Option<DistortionModel>,
) -> Result<IntrinsicsResult, IntrinsicsError> {
    let mut views = Vec::new();
    let mut names = Vec::new();
    let mut warnings = Vec::new();
    let mut size: Option<(usize, usize)> = None;
    for p in paths {
        let img = load_image(p)?;
        let (w, h) = img.size();
        match size {
            None => size = Some((w, h)),
            Some((sw, sh)) if (sw, sh) != (w, h) => {
                return Err(IntrinsicsError::SizeMismatch {
                    path: p.clone(),
                    got_w: w,
                    got_h: h,
                    want_w: sw,
                    want_h: sh,
                });
            }
            Some(_) => {}
        }
        match find_chessboard_corners_partial(&img, cols, rows) {
            Ok(c) => {
                views.push(c);
                names.push(p.display().to_string());
            }
            Err(e @ IntrinsicsError::BoardNotFound { .. }) => {
                warnings.push(format!("skipped {}", e.with_path(p)));
            }
            Err(e) => return Err(e),
        }
    }
    let (w, h) = size.unwrap_or((0, 0));
    if views.len() < super::MIN_VIEWS {
        return Err(IntrinsicsError::TooFewViews {
            need: super::MIN_VIEWS,
            got: views.len(),
        });
    }
    let obj = object_points(cols, rows, square_mm);
    let (model, held_out) = match model {
        Some(m) => (m, Vec::new()),
        None if views.len() >= SELECT_MIN_VIEWS => {
            select_model(&obj, &views, w, h, DistortionModel::candidates(views.len()))?
        }
        None => (DistortionModel::default_for(views.len()), Vec::new()),
    };
    let mut res = calibrate_named(&views, &names, cols, rows, square_mm, w, h, model)?;
    res.held_out_rms_px = held_out;
    warnings.append(&mut res.warnings);
    res.warnings = warnings;
    Ok(res)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_toml_has_the_format_md_keys_in_order() {
        let cam = CameraSpec {
            width: 1024,
            height: 1024,
            fx: 2800.0,
            fy: 2800.5,
            cx: 511.5,
            cy: 511.5,
            dist: [-0.1, 0.0, 1e-4, 0.0, 0.0, 0.0, 0.0, 0.0],
        };
        let s = camera_toml(&cam);
        assert_eq!(
            s,
            "[camera]\nwidth = 1024\nheight = 1024\nfx = 2800.0\nfy = 2800.5\ncx = 511.5\n\
             cy = 511.5\ndist = [-0.1, 0.0, 0.0001, 0.0, 0.0, 0.0, 0.0, 0.0]   \
             # k1 k2 p1 p2 k3 k4 k5 k6\n"
        );
    }

    #[test]
    fn board_size_parses() {
        assert_eq!(parse_board_size("9x6").unwrap(), (9, 6));
        assert_eq!(parse_board_size("7X5").unwrap(), (7, 5));
        for bad in ["9", "9x", "x6", "1x6", "9x6x2", "a x b", ""] {
            assert!(parse_board_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn pgm8_parses_with_comments_and_defers_16_bit() {
        let mut b = b"P5 # c\n3 2\n# more\n255\n".to_vec();
        b.extend([0, 1, 2, 3, 4, 255]);
        let img = parse_pgm8(&b, Path::new("x.pgm")).unwrap().unwrap();
        assert_eq!(img.size(), (3, 2));
        assert_eq!(img.as_slice(), &[0.0, 1.0, 2.0, 3.0, 4.0, 255.0]);
        let b16 = b"P5\n1 1\n65535\n\0\0".to_vec();
        assert!(parse_pgm8(&b16, Path::new("y.pgm")).unwrap().is_none());
    }
}
