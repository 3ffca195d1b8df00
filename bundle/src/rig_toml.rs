//! `rig.toml` (FORMAT.md §2): parsed with serde (`deny_unknown_fields` on every table,
//! so a typo is an error, never a silent default), then checked by
//! [`Rig::validate`](irfront_core::Rig::validate).
//!
//! Integers are accepted wherever a number is expected (`fy = 2800`,
//! `dist = [0, 0, 0, 0, 0, 0, 0, 0]`, `corners_mm = [[120, 0, 150], ...]`): serde's `f64`
//! visitor takes TOML integers as they are.

use std::path::Path;

use irfront_core::{CoreError, Rig};

use crate::error::{BundleError, io_err, one_line};

/// Parses and validates `rig.toml` text; `path` is only used in error messages.
pub fn parse_rig(text: &str, path: &Path) -> Result<Rig, BundleError> {
    let rig: Rig = toml::from_str(text).map_err(|e| {
        let (line, column) = e
            .span()
            .map(|s| line_column(text, s.start))
            .unwrap_or((0, 0));
        let message = one_line(e.message());
        let message = match key_at(text, line) {
            Some(key) => format!("{key}: {message}"),
            None => message,
        };
        BundleError::RigSyntax {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    })?;
    rig.validate().map_err(|e| core_to_bundle(path, e))?;
    Ok(rig)
}

/// Reads and validates a `rig.toml`.
pub fn read_rig(path: &Path) -> Result<Rig, BundleError> {
    read_rig_named(path, path)
}

/// Reads `fs_path`, naming it `shown` in errors (the bundle passes `rig.toml`).
pub(crate) fn read_rig_named(fs_path: &Path, shown: &Path) -> Result<Rig, BundleError> {
    let text = std::fs::read_to_string(fs_path).map_err(|e| io_err(shown, e))?;
    parse_rig(&text, shown)
}

/// Serialises a rig to `rig.toml` text that [`parse_rig`] reads back to an equal value.
/// The rig is validated first: an invalid rig is never written.
pub fn rig_to_toml(rig: &Rig, path: &Path) -> Result<String, BundleError> {
    rig.validate().map_err(|e| core_to_bundle(path, e))?;
    let body = toml::to_string(rig).map_err(|e| BundleError::Unwritable {
        path: path.to_path_buf(),
        reason: one_line(&e.to_string()),
    })?;
    Ok(format!(
        "# irfront rig (FORMAT.md §2). Units: mm, degrees; camera in pixels.\n\n{body}"
    ))
}

/// Writes a `rig.toml` that `read_rig` reads back to the same value.
pub fn write_rig(path: &Path, rig: &Rig) -> Result<(), BundleError> {
    let text = rig_to_toml(rig, path)?;
    std::fs::write(path, text).map_err(|e| io_err(path, e))
}

/// Maps a validation error of the core crate to a bundle error naming the file.
fn core_to_bundle(path: &Path, e: CoreError) -> BundleError {
    match e {
        CoreError::InvalidRig { key, reason } => BundleError::InvalidRig {
            path: path.to_path_buf(),
            key,
            reason,
        },
        other => BundleError::InvalidRig {
            path: path.to_path_buf(),
            key: "rig".into(),
            reason: other.to_string(),
        },
    }
}

/// The dotted key (`camera.width`, `fiducial[1].corners_mm`) whose value holds 1-based
/// line `line`, found by scanning back to the nearest `key =` line and the table header
/// above it. A best effort for error messages: `None` where the layout is unusual
/// (quoted or dotted keys, inline tables) or the line is a table header.
fn key_at(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().take(line).collect();
    let mut found = None;
    for (i, l) in lines.iter().enumerate().rev() {
        if header(l).is_some() {
            break;
        }
        if let Some((k, _)) = l.split_once('=') {
            let k = k.trim();
            if is_bare(k) {
                found = Some((i, k));
                break;
            }
        }
        // Otherwise a continuation line of a multi-line array: keep looking up.
    }
    let (at, key) = found?;
    let mut table = String::new();
    let mut counts: Vec<(&str, usize)> = Vec::new();
    for l in &lines[..at] {
        match header(l) {
            Some((true, name)) => {
                let n = match counts.iter_mut().find(|(k, _)| *k == name) {
                    Some((_, n)) => {
                        *n += 1;
                        *n
                    }
                    None => {
                        counts.push((name, 0));
                        0
                    }
                };
                table = format!("{name}[{n}]");
            }
            Some((false, name)) => table = name.to_string(),
            None => {}
        }
    }
    Some(if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    })
}

/// A bare TOML key: letters, digits, `_`, `-`.
fn is_bare(k: &str) -> bool {
    !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// `Some((is_array_of_tables, name))` when `l` is a `[name]` or `[[name]]` header.
fn header(l: &str) -> Option<(bool, &str)> {
    let l = l.split('#').next().unwrap_or("").trim();
    let (array, inner) = if let Some(r) = l.strip_prefix("[[") {
        (true, r.strip_suffix("]]")?)
    } else {
        (false, l.strip_prefix('[')?.strip_suffix(']')?)
    };
    let inner = inner.trim();
    inner
        .split('.')
        .all(|p| is_bare(p.trim()))
        .then_some((array, inner))
}

/// 1-based line and column (in characters) of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use irfront_core::rig::{Polarity, SurfaceSpec};

    /// FORMAT.md §2's example rig with the two elided fiducials filled in, written with
    /// integers where numbers are expected.
    pub(crate) const EXAMPLE: &str = r#"
[camera]
width = 1024
height = 1024
fx = 2800
fy = 2800.0
cx = 511.5
cy = 511.5
dist = [0, 0, 0.0, 0, 0, 0, 0, 0]   # k1 k2 p1 p2 k3 k4 k5 k6

[model]
chord_mm = 1372
le_x0_mm = 0.0
le_dxdz = 0

[[fiducial]]
corners_mm = [[120, 0, 150], [171.0, 0.0, 150.0],
              [171.0, 0.0, 201.0], [120.0, 0.0, 201.0]]
[[fiducial]]
corners_mm = [[120.0, 0.0, -201.0], [171.0, 0.0, -201.0], [171.0, 0.0, -150.0], [120.0, 0.0, -150.0]]
[[fiducial]]
corners_mm = [[1060.0, 0.0, -25.0], [1111.0, 0.0, -25.0], [1111.0, 0.0, 26.0], [1060.0, 0.0, 26.0]]

[grid]
x_min_mm = 205.0
x_max_mm = 1029.0
z_min_mm = -203
z_max_mm = 203.0
pitch_mm = 0.5
"#;

    pub(crate) fn example_rig() -> Rig {
        parse_rig(EXAMPLE, Path::new("rig.toml")).unwrap()
    }

    fn err(text: &str) -> String {
        let e = parse_rig(text, Path::new("rig.toml"))
            .unwrap_err()
            .to_string();
        assert!(!e.contains('\n'), "multi-line error: {e}");
        assert!(e.starts_with("rig.toml"), "{e}");
        e
    }

    #[test]
    fn integers_are_numbers() {
        let rig = example_rig();
        assert_eq!(rig.camera.fx, 2800.0);
        assert_eq!(rig.camera.dist, [0.0; 8]);
        assert_eq!(rig.fiducial[0].corners_mm[0], [120.0, 0.0, 150.0]);
        assert_eq!(rig.model.chord_mm, 1372.0);
        assert_eq!(rig.grid.z_min_mm, -203.0);
        assert_eq!(rig.fiducials.polarity, Polarity::Bright);
        assert_eq!(rig.detection.angles_deg, vec![10.0, -10.0]);
    }

    #[test]
    fn round_trip_with_every_optional_table() {
        let mut rig = example_rig();
        rig.camera.dist = [-0.12, 0.034, 1e-4, -2.5e-5, 0.001, 0.1, -0.2, 0.3];
        rig.camera.cx = 511.123456789;
        rig.model.surface = Some(SurfaceSpec {
            x_mm: vec![0.0, 700.0, 1400.0],
            z_mm: vec![-300.0, 300.0],
            y_mm: vec![vec![0.0, -4.0, 0.1], vec![0.0, -4.25, 1.0 / 3.0]],
        });
        rig.fiducials.polarity = Polarity::Dark;
        rig.detection.angles_deg = vec![90.0];
        rig.processing.lanczos_a = 2;
        rig.processing.min_heating_k = 0.07;
        let text = rig_to_toml(&rig, Path::new("rig.toml")).unwrap();
        let back = parse_rig(&text, Path::new("rig.toml")).unwrap();
        assert_eq!(back, rig, "{text}");

        let dir = crate::test_dir::TestDir::new("rig_round_trip");
        let p = dir.path().join("rig.toml");
        write_rig(&p, &rig).unwrap();
        assert_eq!(read_rig(&p).unwrap(), rig);
    }

    #[test]
    fn unknown_key_is_an_error_with_position() {
        let text = EXAMPLE.replace("[camera]\n", "[camera]\nfoo = 1\n");
        let e = err(&text);
        assert!(
            e.starts_with("rig.toml line 3, column 1: camera.foo: unknown field `foo`"),
            "{e}"
        );
    }

    #[test]
    fn unknown_table_is_an_error() {
        let e = err(&format!("{EXAMPLE}\n[cameras]\nwidth = 3\n"));
        assert!(e.contains("unknown field `cameras`"), "{e}");
    }

    #[test]
    fn toml_syntax_error_has_position() {
        let text = EXAMPLE.replace("fy = 2800.0", "fy = = 2800.0");
        let e = err(&text);
        assert!(e.starts_with("rig.toml line 6, column "), "{e}");
    }

    #[test]
    fn wrong_type_is_an_error() {
        let e = err(&EXAMPLE.replace("width = 1024", "width = \"wide\""));
        assert!(e.contains("line 3"), "{e}");
    }

    #[test]
    fn missing_fiducial_names_the_key() {
        let cut = EXAMPLE.rfind("[[fiducial]]").unwrap();
        let grid = EXAMPLE.find("[grid]").unwrap();
        let text = format!("{}{}", &EXAMPLE[..cut], &EXAMPLE[grid..]);
        let e = err(&text);
        assert_eq!(
            e,
            "rig.toml: fiducial: exactly three [[fiducial]] tables are required, found 2"
        );
    }

    #[test]
    fn no_fiducial_at_all() {
        let first = EXAMPLE.find("[[fiducial]]").unwrap();
        let grid = EXAMPLE.find("[grid]").unwrap();
        let e = err(&format!("{}{}", &EXAMPLE[..first], &EXAMPLE[grid..]));
        assert!(e.contains("found 0"), "{e}");
    }

    #[test]
    fn three_corners_is_an_error() {
        let text = EXAMPLE.replace(
            "[[120.0, 0.0, -201.0], [171.0, 0.0, -201.0], [171.0, 0.0, -150.0], [120.0, 0.0, -150.0]]",
            "[[120.0, 0.0, -201.0], [171.0, 0.0, -201.0], [171.0, 0.0, -150.0]]",
        );
        assert_eq!(
            err(&text),
            "rig.toml: fiducial[1].corners_mm: needs four corners, found 3"
        );
    }

    #[test]
    fn clockwise_fiducial_is_an_error() {
        let text = EXAMPLE.replace(
            "[[1060.0, 0.0, -25.0], [1111.0, 0.0, -25.0], [1111.0, 0.0, 26.0], [1060.0, 0.0, 26.0]]",
            "[[1060.0, 0.0, -25.0], [1060.0, 0.0, 26.0], [1111.0, 0.0, 26.0], [1111.0, 0.0, -25.0]]",
        );
        let e = err(&text);
        assert!(e.starts_with("rig.toml: fiducial[2].corners_mm: "), "{e}");
        assert!(e.contains("counterclockwise"), "{e}");
    }

    #[test]
    fn clockwise_fiducial_order_is_an_error() {
        let mut rig = example_rig();
        rig.fiducial.swap(0, 2);
        let text = toml::to_string(&rig).unwrap();
        let e = err(&text);
        assert!(e.starts_with("rig.toml: fiducial: "), "{e}");
        assert!(e.contains("about their common centroid"), "{e}");
    }

    #[test]
    fn bad_grid_and_camera_name_the_key() {
        let e = err(&EXAMPLE.replace("pitch_mm = 0.5", "pitch_mm = 0"));
        assert!(e.starts_with("rig.toml: grid.pitch_mm: "), "{e}");
        let e = err(&EXAMPLE.replace("fx = 2800\n", "fx = -1\n"));
        assert!(e.starts_with("rig.toml: camera.fx: "), "{e}");
        let e = err(&EXAMPLE.replace("x_max_mm = 1029.0", "x_max_mm = 100.0"));
        assert!(e.starts_with("rig.toml: grid.x_max_mm: "), "{e}");
    }

    #[test]
    fn surface_shape_is_checked() {
        let text = EXAMPLE.replace(
            "le_dxdz = 0\n",
            "le_dxdz = 0\n[model.surface]\nx_mm = [0, 700, 1400]\nz_mm = [-300, 300]\ny_mm = [[0, -4, 0], [0, -4]]\n",
        );
        let e = err(&text);
        assert_eq!(
            e,
            "rig.toml: model.surface.y_mm[1]: needs one value per x knot (3), found 2"
        );
    }

    #[test]
    fn bad_polarity_is_an_error() {
        let e = err(&format!("{EXAMPLE}\n[fiducials]\npolarity = \"hot\"\n"));
        assert!(e.contains("polarity") || e.contains("hot"), "{e}");
    }

    #[test]
    fn missing_camera_is_an_error() {
        let start = EXAMPLE.find("[model]").unwrap();
        let e = err(&EXAMPLE[start..]);
        assert!(e.contains("missing field `camera`"), "{e}");
    }

    #[test]
    fn invalid_rig_is_not_written() {
        let mut rig = example_rig();
        rig.fiducial.pop();
        let e = rig_to_toml(&rig, Path::new("out/rig.toml")).unwrap_err();
        assert!(e.to_string().starts_with("out/rig.toml: fiducial: "), "{e}");
    }

    #[test]
    fn serde_errors_name_the_key() {
        let text = EXAMPLE.replace("[[120, 0, 150], [171.0", "[[120, 0], [171.0");
        assert_eq!(
            err(&text),
            "rig.toml line 17, column 15: fiducial[0].corners_mm: invalid length 2, expected an array of length 3"
        );
        // The key of a multi-line array is found on its first line.
        let text = EXAMPLE.replace(
            "[171.0, 0.0, 201.0], [120.0, 0.0, 201.0]]",
            "[171.0, 0.0], [120.0, 0.0, 201.0]]",
        );
        let e = err(&text);
        assert!(e.starts_with("rig.toml line 18, column "), "{e}");
        assert!(
            e.contains(": fiducial[0].corners_mm: invalid length 2"),
            "{e}"
        );
        let text = EXAMPLE.replace(
            "corners_mm = [[1060.0, 0.0, -25.0]",
            "corners_mm = [[1060.0, \"a\", -25.0]",
        );
        let e = err(&text);
        assert!(e.contains(": fiducial[2].corners_mm: invalid type"), "{e}");
        let e = err(&EXAMPLE.replace("pitch_mm = 0.5", "pitch_mm = true"));
        assert!(e.contains(": grid.pitch_mm: invalid type: boolean"), "{e}");
        let e = err(&EXAMPLE.replace("dist = [0, 0, 0.0, 0, 0, 0, 0, 0]", "dist = [0, 0]"));
        assert!(e.contains(": camera.dist: invalid length 2"), "{e}");
    }

    /// FORMAT.md §2's example, verbatim (comments and all), plus the two fiducial tables
    /// it elides.
    const FORMAT_EXAMPLE: &str = r#"[camera]
width = 1024
height = 1024
fx = 2800.0
fy = 2800.0
cx = 511.5
cy = 511.5
dist = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # k1 k2 p1 p2 k3 k4 k5 k6

[model]
chord_mm = 1372.0
le_x0_mm = 0.0
le_dxdz = 0.0
# Optional surface height table: Y(x, z) in mm, bilinear between the knots,
# y_mm[iz][ix]. Without it the surface is the plane Y = 0.
# [model.surface]
# x_mm = [0.0, 700.0, 1400.0]
# z_mm = [-300.0, 300.0]
# y_mm = [[0.0, -4.0, 0.0], [0.0, -4.0, 0.0]]

[[fiducial]]                 # exactly three; corners counterclockwise as seen
corners_mm = [[120.0, 0.0, 150.0], [171.0, 0.0, 150.0],   # from the camera
              [171.0, 0.0, 201.0], [120.0, 0.0, 201.0]]   # (+X right, +Z up)
# ... two more [[fiducial]] tables; the three are listed counterclockwise
# about their common centroid, in the same sense
[[fiducial]]
corners_mm = [[120.0, 0.0, -201.0], [171.0, 0.0, -201.0], [171.0, 0.0, -150.0], [120.0, 0.0, -150.0]]
[[fiducial]]
corners_mm = [[1060.0, 0.0, -25.0], [1111.0, 0.0, -25.0], [1111.0, 0.0, 26.0], [1060.0, 0.0, 26.0]]

[fiducials]
polarity = "bright"          # "bright" or "dark": fiducials look hotter or colder

[grid]
x_min_mm = 205.0
x_max_mm = 1029.0
z_min_mm = -203.0
z_max_mm = 203.0
pitch_mm = 0.5

[detection]
angles_deg = [10.0, -10.0]   # characteristic transition propagation directions,
                             # degrees from +X toward +Z; 90 selects T-S fronts
"#;

    #[test]
    fn format_example_verbatim() {
        let rig = parse_rig(FORMAT_EXAMPLE, Path::new("rig.toml")).unwrap();
        assert_eq!(rig, example_rig());
        // With its surface table switched on.
        let text = FORMAT_EXAMPLE
            .replace("# [model.surface]", "[model.surface]")
            .replace("# x_mm =", "x_mm =")
            .replace("# z_mm =", "z_mm =")
            .replace("# y_mm =", "y_mm =");
        let rig = parse_rig(&text, Path::new("rig.toml")).unwrap();
        let s = rig.model.surface.unwrap();
        assert_eq!(s.y_mm, vec![vec![0.0, -4.0, 0.0], vec![0.0, -4.0, 0.0]]);
        // Polarity dark; an unknown polarity is an error naming the key.
        let dark = FORMAT_EXAMPLE.replace("polarity = \"bright\"", "polarity = \"dark\"");
        assert_eq!(
            parse_rig(&dark, Path::new("rig.toml"))
                .unwrap()
                .fiducials
                .polarity,
            Polarity::Dark
        );
        let e = err(&FORMAT_EXAMPLE.replace("polarity = \"bright\"", "polarity = \"warm\""));
        assert!(
            e.contains("fiducials.polarity: unknown variant `warm`"),
            "{e}"
        );
    }

    #[test]
    fn line_column_counts_characters() {
        assert_eq!(line_column("ab\ncé d", 7), (2, 4));
        assert_eq!(line_column("x", 0), (1, 1));
    }
}
