//! `irfront-log plot`: the figures of a test report, as PNG (plotters' bitmap back-end):
//!
//! - `burst_<ID>.png` ([`BURST_SIZE`]): the human-readable image on the model grid
//!   (x streamwise to the right, z up, mm) with the burst's median front (red) and the
//!   line of the dominant x/c (yellow, dashed);
//! - `burst_<ID>_pdf.png` ([`PDF_SIZE`]): the aggregate transition PDF over x/c with
//!   the mean, median and dominant x/c marked (the paper's Fig. 11–12) and the dominant
//!   x/c's uncertainty band;
//! - `timeline.png` ([`TIMELINE_SIZE`]): dominant x/c ± uncertainty of every burst over
//!   the flight time.

use std::path::Path;
use std::sync::Once;

use irfront_core::Rig;
use irfront_core::grid::Grid;
use plotters::coord::ReverseCoordTranslate;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::LogError;
use super::read::Burst;
use super::records::Summary;

/// Size of `burst_<ID>.png`, px.
pub const BURST_SIZE: (u32, u32) = (1200, 800);
/// Size of `burst_<ID>_pdf.png`, px.
pub const PDF_SIZE: (u32, u32) = (1000, 600);
/// Size of `timeline.png`, px.
pub const TIMELINE_SIZE: (u32, u32) = (1200, 600);

const FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static FONT_ONCE: Once = Once::new();

fn register_font() {
    FONT_ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn draw_err(path: &Path) -> impl Fn(String) -> LogError + '_ {
    move |reason| LogError::Encode {
        path: path.into(),
        reason,
    }
}

/// Maps any plotters error to our error.
fn de<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Decodes the log's 16-bit greyscale PNG.
pub fn decode_png16(bytes: &[u8]) -> Result<(usize, usize, Vec<u16>), String> {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut r = dec.read_info().map_err(|e| e.to_string())?;
    let size = r.output_buffer_size().ok_or("PNG too large")?;
    let mut buf = vec![0u8; size];
    let info = r.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let (w, h) = (info.width as usize, info.height as usize);
    let px = match (info.color_type, info.bit_depth) {
        (png::ColorType::Grayscale, png::BitDepth::Sixteen) => buf[..w * h * 2]
            .chunks_exact(2)
            .map(|b| u16::from_be_bytes([b[0], b[1]]))
            .collect(),
        (png::ColorType::Grayscale, png::BitDepth::Eight) => {
            buf[..w * h].iter().map(|&v| u16::from(v) * 257).collect()
        }
        other => return Err(format!("unexpected PNG {other:?}")),
    };
    Ok((w, h, px))
}

/// Model-grid geometry a figure needs: the grid and the leading edge and chord.
#[derive(Debug, Clone)]
pub struct Geometry {
    /// The grid.
    pub grid: Grid,
    /// The rig (leading edge, chord).
    pub rig: Rig,
}

impl Geometry {
    /// From the rig TOML the log stores (metadata `irfront.rig`).
    pub fn from_rig_toml(text: &str) -> Result<Self, String> {
        let rig: Rig = toml::from_str(text).map_err(|e| e.to_string())?;
        Ok(Self {
            grid: Grid::from(&rig.grid),
            rig,
        })
    }

    /// x (mm) of chord fraction `xc` at span station `z` (mm).
    pub fn x_of_xc(&self, xc: f64, z: f64) -> f64 {
        self.rig.x_of_xc(xc, z)
    }
}

/// `burst_<ID>.png`: the human-readable image with the front and the dominant x/c line.
pub fn plot_burst_image(path: &Path, b: &Burst, geo: &Geometry) -> Result<(), LogError> {
    register_font();
    let err = draw_err(path);
    let png = b.human_png.as_ref().ok_or_else(|| LogError::Missing {
        what: format!(
            "burst {}: no human-readable image in the log",
            b.summary.burst
        ),
    })?;
    let (w, h, px) = decode_png16(png).map_err(&err)?;
    let g = &geo.grid;
    if (w, h) != (g.width, g.height) {
        return Err(err(format!(
            "image is {w}×{h}, the rig's grid {}×{}",
            g.width, g.height
        )));
    }
    let (x0, x1) = (g.x(0), g.x(g.width - 1));
    let (z_top, z_bot) = (g.z(0), g.z(g.height - 1));
    let root = BitMapBackend::new(path, BURST_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(de).map_err(&err)?;
    let s = &b.summary;
    let title = format!(
        "Burst {}: dominant x/c = {:.4} ± {:.4} ({} of {} frames)",
        s.burst, s.dominant_xc, s.uncertainty_xc, s.n_used, s.n_frames
    );
    // Equal scale on both axes: widen the shorter range.
    let (aw, ah) = (BURST_SIZE.0 as f64 - 110.0, BURST_SIZE.1 as f64 - 130.0);
    let (xs, zs) = (x1 - x0, z_top - z_bot);
    let scale = (xs / aw).max(zs / ah);
    let (xc_mid, zc_mid) = ((x0 + x1) / 2.0, (z_top + z_bot) / 2.0);
    let (xr, zr) = (scale * aw / 2.0, scale * ah / 2.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(xc_mid - xr..xc_mid + xr, zc_mid - zr..zc_mid + zr)
        .map_err(de)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x, mm (flow →)")
        .y_desc("z, mm")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(de)
        .map_err(&err)?;
    // The image: every plot pixel takes the nearest grid cell.
    {
        let area = chart.plotting_area();
        let (prx, pry) = area.get_pixel_range();
        let spec = area.as_coord_spec();
        let flat = area.strip_coord_spec();
        for py in pry.clone() {
            for pxl in prx.clone() {
                let Some((x, z)) = spec.reverse_translate((pxl, py)) else {
                    continue;
                };
                let j = ((x - g.x_min) / g.pitch).round();
                let i = ((g.z_max - z) / g.pitch).round();
                if j < 0.0 || i < 0.0 || j >= g.width as f64 || i >= g.height as f64 {
                    continue;
                }
                let v = (px[i as usize * w + j as usize] >> 8) as u8;
                flat.draw_pixel((pxl - prx.start, py - pry.start), &RGBColor(v, v, v))
                    .map_err(de)
                    .map_err(&err)?;
            }
        }
    }
    if let Some(front) = &b.front {
        // One polyline per run of rows with a front.
        let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
        for (z, x) in front.z_mm.iter().zip(&front.x_mm) {
            if x.is_finite() {
                if let Some(r) = runs.last_mut() {
                    r.push((*x, *z));
                }
            } else if runs.last().is_some_and(|r| !r.is_empty()) {
                runs.push(Vec::new());
            }
        }
        let mut first = true;
        for r in runs.into_iter().filter(|r| r.len() > 1) {
            let series = chart
                .draw_series(LineSeries::new(r, RED.stroke_width(3)))
                .map_err(de)
                .map_err(&err)?;
            if first {
                series
                    .label("burst front (median)")
                    .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED.stroke_width(3)));
                first = false;
            }
        }
    }
    if s.dominant_xc.is_finite() {
        let line: Vec<(f64, f64)> = [z_bot, z_top]
            .iter()
            .map(|&z| (geo.x_of_xc(s.dominant_xc, z), z))
            .collect();
        chart
            .draw_series(DashedLineSeries::new(line, 12, 8, YELLOW.stroke_width(3)))
            .map_err(de)
            .map_err(&err)?
            .label(format!("dominant x/c {:.4}", s.dominant_xc))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], YELLOW.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(de)
        .map_err(&err)?;
    root.present().map_err(de).map_err(&err)
}

fn vline(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    x: f64,
    top: f64,
    color: RGBColor,
    label: String,
) -> Result<(), String> {
    if !x.is_finite() {
        return Ok(());
    }
    chart
        .draw_series(LineSeries::new([(x, 0.0), (x, top)], color.stroke_width(2)))
        .map_err(de)?
        .label(label)
        .legend(move |(a, b)| PathElement::new([(a, b), (a + 20, b)], color.stroke_width(2)));
    Ok(())
}

/// `burst_<ID>_pdf.png`: the transition PDF with mean, median and dominant x/c.
pub fn plot_burst_pdf(path: &Path, b: &Burst) -> Result<(), LogError> {
    register_font();
    let err = draw_err(path);
    let s = &b.summary;
    let pdf = b.pdf.as_ref().ok_or_else(|| LogError::Missing {
        what: format!(
            "burst {}: no transition PDF in the log (/irfront/burst/pdf; logs before it was recorded lack it)",
            s.burst
        ),
    })?;
    let peak = pdf
        .density
        .iter()
        .copied()
        .filter(|d| d.is_finite())
        .fold(0.0f64, f64::max);
    // Show where the density is above 0.1 % of its peak, padded.
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (k, &d) in pdf.density.iter().enumerate() {
        if d.is_finite() && d > peak * 1e-3 {
            lo = lo.min(pdf.xc(k));
            hi = hi.max(pdf.xc(k));
        }
    }
    for v in [s.mean_xc, s.median_xc, s.dominant_xc] {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        lo = 0.0;
        hi = 1.0;
    }
    let pad = ((hi - lo) * 0.1).max(0.005);
    let (lo, hi) = (lo - pad, hi + pad);
    let top = if peak > 0.0 { peak * 1.15 } else { 1.0 };
    let root = BitMapBackend::new(path, PDF_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(de).map_err(&err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Burst {}: transition PDF ({} frames used)",
                s.burst, s.n_used
            ),
            ("sans-serif", 24),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(de)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("x/c")
        .y_desc("probability density")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(de)
        .map_err(&err)?;
    let u = s.uncertainty_xc;
    if s.dominant_xc.is_finite() && u.is_finite() && u > 0.0 {
        let band = RGBColor(255, 200, 200);
        chart
            .draw_series([Rectangle::new(
                [(s.dominant_xc - u, 0.0), (s.dominant_xc + u, top)],
                band.filled(),
            )])
            .map_err(de)
            .map_err(&err)?
            .label(format!("± uncertainty {u:.4}"))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], band.filled()));
    }
    let pts = pdf
        .density
        .iter()
        .enumerate()
        .map(|(k, &d)| (pdf.xc(k), if d.is_finite() { d } else { 0.0 }))
        .filter(|(x, _)| *x >= lo && *x <= hi);
    chart
        .draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))
        .map_err(de)
        .map_err(&err)?
        .label("PDF")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    let blue = RGBColor(30, 90, 220);
    let green = RGBColor(20, 150, 60);
    vline(
        &mut chart,
        s.mean_xc,
        top,
        blue,
        format!("mean {:.4}", s.mean_xc),
    )
    .map_err(&err)?;
    vline(
        &mut chart,
        s.median_xc,
        top,
        green,
        format!("median {:.4}", s.median_xc),
    )
    .map_err(&err)?;
    vline(
        &mut chart,
        s.dominant_xc,
        top,
        RED,
        format!("dominant {:.4}", s.dominant_xc),
    )
    .map_err(&err)?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(de)
        .map_err(&err)?;
    root.present().map_err(de).map_err(&err)
}

/// `timeline.png`: dominant x/c ± uncertainty of every burst over the flight.
pub fn plot_timeline(path: &Path, bursts: &[Summary]) -> Result<(), LogError> {
    register_font();
    let err = draw_err(path);
    let pts: Vec<(f64, f64, f64, i64)> = bursts
        .iter()
        .filter(|s| s.dominant_xc.is_finite())
        .map(|s| {
            let t = if s.t_start_s.is_finite() && s.t_end_s.is_finite() {
                (s.t_start_s + s.t_end_s) / 2.0
            } else {
                s.t_end_s
            };
            let u = if s.uncertainty_xc.is_finite() {
                s.uncertainty_xc
            } else {
                0.0
            };
            (t, s.dominant_xc, u, s.burst)
        })
        .filter(|p| p.0.is_finite())
        .collect();
    let (mut t0, mut t1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(t, y, u, _) in &pts {
        t0 = t0.min(t);
        t1 = t1.max(t);
        y0 = y0.min(y - u);
        y1 = y1.max(y + u);
    }
    if pts.is_empty() {
        (t0, t1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let tp = ((t1 - t0) * 0.05).max(1.0);
    let yp = ((y1 - y0) * 0.15).max(0.01);
    let root = BitMapBackend::new(path, TIMELINE_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(de).map_err(&err)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Dominant x/c over the flight ({} bursts)", pts.len()),
            ("sans-serif", 24),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(t0 - tp..t1 + tp, y0 - yp..y1 + yp)
        .map_err(de)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("time, s")
        .y_desc("dominant x/c")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(de)
        .map_err(&err)?;
    let blue = RGBColor(30, 90, 220);
    chart
        .draw_series(pts.iter().map(|&(t, y, u, _)| {
            ErrorBar::new_vertical(t, y - u, y, y + u, blue.filled().stroke_width(2), 12)
        }))
        .map_err(de)
        .map_err(&err)?
        .label("dominant x/c ± uncertainty")
        .legend(move |(x, y)| Circle::new((x + 10, y), 4, blue.filled()));
    chart
        .draw_series(
            pts.iter()
                .map(|&(t, y, _, _)| Circle::new((t, y), 4, blue.filled())),
        )
        .map_err(de)
        .map_err(&err)?;
    if pts.len() <= 40 {
        chart
            .draw_series(pts.iter().map(|&(t, y, u, id)| {
                EmptyElement::at((t, y + u))
                    + Text::new(
                        format!("burst {id}"),
                        (6, -18),
                        ("sans-serif", 14).into_font().color(&BLACK),
                    )
            }))
            .map_err(de)
            .map_err(&err)?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 16))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(de)
        .map_err(&err)?;
    root.present().map_err(de).map_err(&err)
}
