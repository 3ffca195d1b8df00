//! `calib intrinsics --report DIR`: residual pictures (PNG) and a text report.
//!
//! - `residuals_sensor.png`: every corner of every view on the sensor, its residual
//!   (`projected − observed`) drawn as a line magnified by the gain stated in the
//!   report, one colour per view; the [`super::trust::COVERAGE_CELLS`]² cells that
//!   hold no corner are shaded darker (where the distortion is extrapolated).
//! - `residuals_view_NN.png`: the same for view `NN` alone, with the board's
//!   outline.
//! - `report.txt`: the camera, each parameter with its standard deviation, the
//!   model and the held-out RMS of every candidate, RMS per view, coverage, the
//!   warnings, and the pictures' gain.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::trust::COVERAGE_CELLS;
use super::{IntrinsicsError, IntrinsicsResult};

/// Length on the picture of the largest residual (99th percentile), pixels.
pub const ARROW_PX: f64 = 30.0;
/// View colours, cycled.
const PALETTE: [[u8; 3]; 8] = [
    [230, 25, 75],
    [60, 180, 75],
    [0, 130, 200],
    [245, 130, 48],
    [145, 30, 180],
    [70, 240, 240],
    [240, 50, 230],
    [128, 128, 0],
];

/// An RGB canvas.
struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize, grey: u8) -> Self {
        Self {
            w,
            h,
            px: vec![grey; w * h * 3],
        }
    }

    fn set(&mut self, x: i64, y: i64, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let o = 3 * (y as usize * self.w + x as usize);
            self.px[o..o + 3].copy_from_slice(&c);
        }
    }

    fn line(&mut self, a: [f64; 2], b: [f64; 2], c: [u8; 3]) {
        let n = (b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let (x, y) = (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]));
            self.set(x.round() as i64, y.round() as i64, c);
        }
    }

    fn dot(&mut self, p: [f64; 2], c: [u8; 3]) {
        let (x, y) = (p[0].round() as i64, p[1].round() as i64);
        for (dx, dy) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
            self.set(x + dx, y + dy, c);
        }
    }

    fn write(&self, path: &Path) -> Result<(), IntrinsicsError> {
        let werr = |e: String| IntrinsicsError::Write {
            path: path.to_path_buf(),
            reason: e,
        };
        let f = std::fs::File::create(path).map_err(|e| werr(e.to_string()))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(f), self.w as u32, self.h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| werr(e.to_string()))?;
        wr.write_image_data(&self.px)
            .map_err(|e| werr(e.to_string()))?;
        wr.finish().map_err(|e| werr(e.to_string()))
    }
}

/// The magnification of the residual lines: the 99th-percentile residual is drawn
/// [`ARROW_PX`] long.
pub fn residual_gain(r: &IntrinsicsResult) -> f64 {
    let mut m: Vec<f64> = r
        .residuals
        .iter()
        .flatten()
        .filter(|e| !super::is_missing(e))
        .map(|e| e[0].hypot(e[1]))
        .collect();
    if m.is_empty() {
        return 1.0;
    }
    m.sort_by(f64::total_cmp);
    let p99 = m[((m.len() - 1) as f64 * 0.99) as usize].max(1e-6);
    ARROW_PX / p99
}

fn draw_view(c: &mut Canvas, r: &IntrinsicsResult, v: usize, gain: f64, col: [u8; 3]) {
    for (p, e) in r.image_points[v].iter().zip(&r.residuals[v]) {
        if super::is_missing(p) {
            continue;
        }
        c.dot(*p, [40, 40, 40]);
        c.line(*p, [p[0] + gain * e[0], p[1] + gain * e[1]], col);
    }
}

/// The text report.
pub fn report_text(r: &IntrinsicsResult, gain: f64) -> String {
    let c = &r.camera;
    let s = &r.sigma;
    let mut t = String::from("irfront calib intrinsics report\n\n");
    let _ = writeln!(
        t,
        "sensor {}x{}, {} views, model {}",
        c.width,
        c.height,
        r.n_views,
        r.model.name()
    );
    let _ = writeln!(t, "RMS reprojection error {:.4} px", r.rms_px);
    let _ = writeln!(t, "\nparameter      value              sigma");
    for (n, v, sd) in [
        ("fx", c.fx, s.fx),
        ("fy", c.fy, s.fy),
        ("cx", c.cx, s.cx),
        ("cy", c.cy, s.cy),
    ] {
        let _ = writeln!(t, "{n:<8} {v:>18.6} {sd:>14.6}");
    }
    for (k, n) in ["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"]
        .iter()
        .enumerate()
    {
        let _ = writeln!(t, "{n:<8} {:>18.9} {:>14.9}", c.dist[k], s.dist[k]);
    }
    let _ = writeln!(t, "(sigma 0: the term is fixed at zero by the model)");
    if r.degenerate > 0 {
        let _ = writeln!(
            t,
            "({} combination(s) of the parameters are not determined by these views and are left out of sigma: the distortion coefficients trade off each other; the distortion itself is what the residuals and the warnings judge)",
            r.degenerate
        );
    }
    if !r.held_out_rms_px.is_empty() {
        let _ = writeln!(
            t,
            "\nmodel chosen by held-out RMS (views fitted without them), px:"
        );
        for (m, e) in &r.held_out_rms_px {
            let mark = if *m == r.model { "  <- chosen" } else { "" };
            let _ = writeln!(t, "  {:<10} {e:.5}{mark}", m.name());
        }
    }
    let _ = writeln!(t, "\nview RMS, px:");
    for (k, e) in r.per_view_rms_px.iter().enumerate() {
        let name = r.view_names.get(k).map_or("?", String::as_str);
        let _ = writeln!(t, "  {k:>3} {e:.4}  {name}");
    }
    let _ = writeln!(
        t,
        "\ncoverage: {:.0} % of the sensor's {COVERAGE_CELLS}x{COVERAGE_CELLS} cells hold corners",
        100.0 * r.coverage
    );
    let _ = writeln!(
        t,
        "pictures: residual lines magnified {gain:.0}x (a line {ARROW_PX:.0} px long is a residual of {:.4} px)",
        ARROW_PX / gain
    );
    if r.warnings.is_empty() {
        let _ = writeln!(t, "\nwarnings: none");
    } else {
        let _ = writeln!(t, "\nwarnings:");
        for w in &r.warnings {
            let _ = writeln!(t, "  {w}");
        }
    }
    t
}

/// Writes the report into `dir` (created if needed); returns the files written.
pub fn write_report(r: &IntrinsicsResult, dir: &Path) -> Result<Vec<PathBuf>, IntrinsicsError> {
    std::fs::create_dir_all(dir).map_err(|e| IntrinsicsError::Write {
        path: dir.to_path_buf(),
        reason: e.to_string(),
    })?;
    let (w, h) = (r.camera.width, r.camera.height);
    let gain = residual_gain(r);
    let mut out = Vec::new();
    // Whole sensor: empty coverage cells darker.
    let mut c = Canvas::new(w, h, 235);
    let n = COVERAGE_CELLS;
    let mut hit = vec![false; n * n];
    for p in r.image_points.iter().flatten() {
        let i = ((p[0] + 0.5) / w as f64 * n as f64).floor();
        let j = ((p[1] + 0.5) / h as f64 * n as f64).floor();
        if (0.0..n as f64).contains(&i) && (0.0..n as f64).contains(&j) {
            hit[j as usize * n + i as usize] = true;
        }
    }
    for y in 0..h {
        for x in 0..w {
            let (i, j) = (x * n / w, y * n / h);
            if !hit[j * n + i] {
                c.set(x as i64, y as i64, [200, 200, 200]);
            }
        }
    }
    for v in 0..r.image_points.len() {
        draw_view(&mut c, r, v, gain, PALETTE[v % PALETTE.len()]);
    }
    let p = dir.join("residuals_sensor.png");
    c.write(&p)?;
    out.push(p);
    for v in 0..r.image_points.len() {
        let mut c = Canvas::new(w, h, 235);
        // Board outline through the outer corners.
        let pts = &r.image_points[v];
        let (cols, rows) = r.board;
        if cols >= 2 && rows >= 2 && pts.len() == cols * rows {
            let ring = [0, cols - 1, pts.len() - 1, (rows - 1) * cols, 0];
            for q in ring.windows(2) {
                if super::is_missing(&pts[q[0]]) || super::is_missing(&pts[q[1]]) {
                    continue;
                }
                c.line(pts[q[0]], pts[q[1]], [150, 150, 150]);
            }
        }
        draw_view(&mut c, r, v, gain, [220, 20, 20]);
        let p = dir.join(format!("residuals_view_{v:02}.png"));
        c.write(&p)?;
        out.push(p);
    }
    let p = dir.join("report.txt");
    super::write_text(&p, &report_text(r, gain))?;
    out.push(p);
    Ok(out)
}
