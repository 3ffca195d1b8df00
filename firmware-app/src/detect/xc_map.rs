//! `MAP.csv` of `irfront detect` (FORMAT.md §3): header `px,xc`, one knot per line,
//! mapping an image column position (pixel centres at integers) to the chord fraction
//! x/c, piecewise linear between the knots.
//!
//! The knots' `px` must be strictly increasing (at least two knots, every number
//! finite); `xc` need not be monotone. Nothing is extrapolated: a position outside the
//! first..last knot has no x/c, and `irfront detect` searches only the image columns
//! inside the knots.

use std::path::{Path, PathBuf};

use super::DetectError;

/// The header `MAP.csv` must start with.
pub const MAP_HEADER: &str = "px,xc";

/// A validated pixel → x/c map.
#[derive(Debug, Clone, PartialEq)]
pub struct XcMap {
    px: Vec<f64>,
    xc: Vec<f64>,
}

fn map_err(path: &Path, line: Option<usize>, reason: impl Into<String>) -> DetectError {
    DetectError::Map {
        path: PathBuf::from(path),
        line,
        reason: reason.into(),
    }
}

impl XcMap {
    /// Reads and validates `path`.
    pub fn read(path: &Path) -> Result<Self, DetectError> {
        let text = std::fs::read(path).map_err(|e| map_err(path, None, e.to_string()))?;
        let text = std::str::from_utf8(&text).map_err(|_| map_err(path, None, "not UTF-8 text"))?;
        Self::parse(text, path)
    }

    /// Parses `MAP.csv` text; `path` names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, DetectError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().enumerate();
        match lines.next() {
            Some((_, h)) if h.trim() == MAP_HEADER => {}
            Some((_, h)) => {
                return Err(map_err(
                    path,
                    Some(1),
                    format!("header must be {MAP_HEADER:?}, found {:?}", h.trim()),
                ));
            }
            None => return Err(map_err(path, None, "empty file (no px,xc header)")),
        }
        let (mut px, mut xc) = (Vec::new(), Vec::new());
        for (i, raw) in lines {
            let n = i + 1;
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != 2 {
                return Err(map_err(
                    path,
                    Some(n),
                    format!("expected 2 fields (px,xc), found {}", fields.len()),
                ));
            }
            let mut v = [0.0f64; 2];
            for (k, (name, s)) in ["px", "xc"].iter().zip(&fields).enumerate() {
                v[k] = s
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| {
                        map_err(
                            path,
                            Some(n),
                            format!("field {name}: {s:?} is not a finite number"),
                        )
                    })?;
            }
            if let Some(&last) = px.last()
                && v[0] <= last
            {
                return Err(map_err(
                    path,
                    Some(n),
                    format!(
                        "field px: {} does not increase (previous knot {last})",
                        v[0]
                    ),
                ));
            }
            px.push(v[0]);
            xc.push(v[1]);
        }
        if px.len() < 2 {
            return Err(map_err(
                path,
                None,
                format!("needs at least two knots, found {}", px.len()),
            ));
        }
        Ok(Self { px, xc })
    }

    /// The knots `(px, xc)`.
    pub fn knots(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.px.iter().copied().zip(self.xc.iter().copied())
    }

    /// First and last knot position, px.
    pub fn px_range(&self) -> (f64, f64) {
        (self.px[0], self.px[self.px.len() - 1])
    }

    /// Smallest and largest x/c of the knots (the range the map can produce).
    pub fn xc_range(&self) -> (f64, f64) {
        self.xc
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// x/c at column position `px`, linear between the two knots around it; `None`
    /// outside the knots or for a non-finite `px`.
    pub fn xc_at(&self, px: f64) -> Option<f64> {
        let (lo, hi) = self.px_range();
        if !(px >= lo && px <= hi) {
            return None;
        }
        // First knot strictly above px (at least 1: px >= px[0]); the last knot itself
        // falls in the last segment.
        let k = self
            .px
            .partition_point(|&p| p <= px)
            .clamp(1, self.px.len() - 1);
        let (p0, p1) = (self.px[k - 1], self.px[k]);
        let (x0, x1) = (self.xc[k - 1], self.xc[k]);
        Some(x0 + (x1 - x0) * (px - p0) / (p1 - p0))
    }

    /// The image columns inside the knots of an image `width` wide: the first and last
    /// integer column `c` with `px_first <= c <= px_last` and `0 <= c < width`, or
    /// `None` when there is none.
    pub fn columns(&self, width: usize) -> Option<(usize, usize)> {
        let (lo, hi) = self.px_range();
        let first = lo.ceil().max(0.0);
        let last = hi.floor().min(width as f64 - 1.0);
        (width > 0 && first <= last).then_some((first as usize, last as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(t: &str) -> Result<XcMap, DetectError> {
        XcMap::parse(t, Path::new("m.csv"))
    }

    #[test]
    fn piecewise_linear_inside_the_knots_only() {
        let m = parse("px,xc\n10,0.0\n20,0.5\n\n40,0.7\n").unwrap();
        assert_eq!(m.xc_at(10.0), Some(0.0));
        assert!((m.xc_at(15.0).unwrap() - 0.25).abs() < 1e-12);
        assert!((m.xc_at(20.0).unwrap() - 0.5).abs() < 1e-12);
        assert!((m.xc_at(30.0).unwrap() - 0.6).abs() < 1e-12);
        assert!((m.xc_at(40.0).unwrap() - 0.7).abs() < 1e-12);
        assert_eq!(m.xc_at(9.999), None);
        assert_eq!(m.xc_at(40.001), None);
        assert_eq!(m.xc_at(f64::NAN), None);
        assert_eq!(m.xc_range(), (0.0, 0.7));
        assert_eq!(m.columns(100), Some((10, 40)));
        assert_eq!(m.columns(31), Some((10, 30)));
        assert_eq!(m.columns(5), None);
        let m = parse("\u{feff}px,xc\r\n-3.5,0.1\r\n7.2,0.05\r\n").unwrap();
        assert_eq!(m.columns(100), Some((0, 7)));
        assert_eq!(m.xc_range(), (0.05, 0.1));
    }

    #[test]
    fn the_real_map_parses() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../bundle/tests/fixtures/infradet-ltt/aoa10_xc_map.csv");
        let m = XcMap::read(&p).unwrap();
        assert_eq!(m.knots().count(), 10);
        assert_eq!(m.columns(480), Some((123, 360)));
        assert!((m.xc_at(128.687).unwrap() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn malformed_maps_name_line_and_field() {
        for (text, want) in [
            ("", "m.csv: empty file"),
            ("x,y\n1,2\n", "m.csv line 1: header must be"),
            ("px,xc\n1,0.1\n", "m.csv: needs at least two knots, found 1"),
            ("px,xc\n1,0.1\n2\n", "m.csv line 3: expected 2 fields"),
            (
                "px,xc\n1,0.1\n2,abc\n",
                "m.csv line 3: field xc: \"abc\" is not a finite",
            ),
            ("px,xc\nNaN,0.1\n2,0.2\n", "m.csv line 2: field px"),
            (
                "px,xc\n1,0.1\n1,0.2\n",
                "m.csv line 3: field px: 1 does not increase",
            ),
            (
                "px,xc\n1,0.1\n2,0.2,3\n",
                "m.csv line 3: expected 2 fields (px,xc), found 3",
            ),
        ] {
            let e = parse(text).unwrap_err().to_string();
            assert!(e.starts_with(want), "{e:?} should start with {want:?}");
            assert!(!e.contains('\n'));
        }
        let e = XcMap::read(Path::new("/nonexistent/m.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("/nonexistent/m.csv: "), "{e}");
    }
}
