//! `irfront detect` (FORMAT.md §3) through the real binary: the real InfraDet-LTT
//! wind-tunnel image against the steepest-descent reading (and OpenCV's, row by row),
//! rendered step images with a known front on a curved map in every image kind,
//! `--rows`, a burst of several images, and bad inputs.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use irfront_testkit::rng::{Generator, Lcg};

/// The steepest-descent reading of the real image's front (fixture README): x/c.
const REAL_READING_XC: f64 = 0.188;
/// InfraDet-LTT's own figure for the same image (straight-line map, smoothed gradient).
const INFRADET_LTT_XC: f64 = 0.1644;
/// Allowed distance of irfront's dominant x/c from [`REAL_READING_XC`] (the issue's).
const REAL_TOLERANCE_XC: f64 = 0.01;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../bundle/tests/fixtures/infradet-ltt")
        .join(name)
}

fn irfront(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args(args)
        .output()
        .unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The `dominant_xc = X` line of a successful run.
fn dominant(out: &Output) -> f64 {
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "irfront detect failed: {}{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("dominant_xc = "))
        .unwrap_or_else(|| panic!("no dominant_xc line in {stdout:?}"))
        .parse()
        .unwrap()
}

/// The rows of a CSV file after its header, split on commas; checks the header.
fn csv_rows(path: &Path, header: &str) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(header), "{}", path.display());
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

const SUMMARY_HEADER: &str = "burst,n_frames,n_used,dominant_xc,uncertainty_xc,sem_xc,mean_xc,median_xc,t_start_s,t_end_s,rows_decided,contrast_k,cnr,wedges,span_lost";
const FRONTS_HEADER: &str = "frame,row,x_px,xc";

/// A piecewise-linear map written independently of irfront's reader.
struct Map {
    knots: Vec<(f64, f64)>,
}

impl Map {
    fn read(path: &Path) -> Self {
        let knots = csv_rows(path, "px,xc")
            .iter()
            .map(|r| (r[0].parse().unwrap(), r[1].parse().unwrap()))
            .collect();
        Self { knots }
    }

    fn xc(&self, px: f64) -> f64 {
        for w in self.knots.windows(2) {
            let ((p0, x0), (p1, x1)) = (w[0], w[1]);
            if px >= p0 && px <= p1 {
                return x0 + (x1 - x0) * (px - p0) / (p1 - p0);
            }
        }
        f64::NAN
    }

    fn write(&self, path: &Path) {
        let mut t = String::from("px,xc\n");
        for (p, x) in &self.knots {
            t.push_str(&format!("{p},{x}\n"));
        }
        std::fs::write(path, t).unwrap();
    }
}

/// Checks `summary.csv` (one row, burst 1, 15 columns) and returns its fields.
fn summary_fields(path: &Path, n_images: usize) -> Vec<String> {
    let rows = csv_rows(path, SUMMARY_HEADER);
    assert_eq!(rows.len(), 1, "one row: {rows:?}");
    let r = rows[0].clone();
    assert_eq!(r.len(), 15);
    assert_eq!(r[0], "1", "burst 1");
    assert_eq!(r[1], n_images.to_string(), "n_frames");
    // Grey levels are not kelvin: no contrast, no CNR.
    assert_eq!((r[11].as_str(), r[12].as_str()), ("NaN", "NaN"));
    r
}

#[test]
fn real_infradet_image_front_within_0_01_of_the_steepest_descent_reading() {
    let dir = common::scratch("detect-real");
    let (img, map) = (fixture("aoa10_corrected.tiff"), fixture("aoa10_xc_map.csv"));
    let (sum, fr) = (dir.join("summary.csv"), dir.join("fronts.csv"));
    let out = irfront(&[
        "detect",
        s(&img),
        "--xc-map",
        s(&map),
        "--rows",
        "100:560",
        "--summary",
        s(&sum),
        "--fronts",
        s(&fr),
    ]);
    let d = dominant(&out);
    println!(
        "InfraDet-LTT aoa10: irfront dominant x/c {d:.4} | InfraDet-LTT {INFRADET_LTT_XC:.4} \
         (straight-line map, smoothed peak) | steepest-descent reading 0.187-0.189"
    );
    assert!(
        (d - REAL_READING_XC).abs() <= REAL_TOLERANCE_XC,
        "dominant {d} vs {REAL_READING_XC}"
    );
    // InfraDet-LTT's figure is outside irfront's tolerance: the map matters.
    assert!((INFRADET_LTT_XC - REAL_READING_XC).abs() > REAL_TOLERANCE_XC);

    let r = summary_fields(&sum, 1);
    assert_eq!(r[2], "1", "n_used");
    assert_eq!(r[3].parse::<f64>().unwrap(), d, "printed = summary");
    // One image: no SEM, so no uncertainty (core's BurstStats, documented).
    assert_eq!((r[4].as_str(), r[5].as_str()), ("NaN", "NaN"));
    let median: f64 = r[7].parse().unwrap();
    assert!(
        (median - REAL_READING_XC).abs() < REAL_TOLERANCE_XC,
        "{median}"
    );
    let decided: f64 = r[10].parse().unwrap();
    assert!(decided > 0.85 && decided <= 1.0, "rows_decided {decided}");

    // fronts.csv: rows of the model only, columns inside the knots, x/c = map(x_px).
    let m = Map::read(&map);
    let pts = csv_rows(&fr, FRONTS_HEADER);
    assert_eq!(
        pts.len() as f64,
        (decided * 460.0).round(),
        "one point per decided row"
    );
    let mut rows_seen = std::collections::BTreeSet::new();
    let mut near = 0;
    for p in &pts {
        assert_eq!(p[0], "0");
        let row: usize = p[1].parse().unwrap();
        assert!((100..560).contains(&row), "{row}");
        assert!(rows_seen.insert(row), "one point per row");
        let (x, xc): (f64, f64) = (p[2].parse().unwrap(), p[3].parse().unwrap());
        assert!((123.0..=360.0).contains(&x), "{x}");
        assert!((xc - m.xc(x)).abs() < 1e-5, "{x} -> {xc} vs {}", m.xc(x));
        near += usize::from((xc - d).abs() < 0.02);
    }
    assert!(
        near * 10 >= pts.len() * 8,
        "{near} of {} near the dominant",
        pts.len()
    );

    // OpenCV's steepest drop of the same image, row by row (tests/python).
    if common::peers_or_skip(&[]) {
        let py = Command::new("python3")
            .arg(common::python_dir().join("steepest_descent.py"))
            .args([s(&img), s(&map), "100", "560", "1.5"])
            .output()
            .unwrap();
        assert!(
            py.status.success(),
            "steepest_descent.py (python3 with cv2, numpy): {}",
            String::from_utf8_lossy(&py.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&py.stdout).unwrap();
        let cv_x: Vec<f64> = v["x_px"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let mut diffs: Vec<f64> = pts
            .iter()
            .map(|p| {
                let row: usize = p[1].parse().unwrap();
                (p[2].parse::<f64>().unwrap() - cv_x[row - 100]).abs()
            })
            .collect();
        diffs.sort_by(f64::total_cmp);
        let within_1px = diffs.iter().filter(|&&d| d <= 1.0).count();
        println!(
            "vs OpenCV steepest drop (σ 1.5 px): median |Δx| {:.2} px, {within_1px} of {} rows within 1 px; OpenCV median x/c {:.4}",
            diffs[diffs.len() / 2],
            diffs.len(),
            v["median_xc"].as_f64().unwrap()
        );
        assert!(
            diffs[diffs.len() / 2] <= 0.5,
            "median |Δx| {}",
            diffs[diffs.len() / 2]
        );
        assert!(within_1px * 10 >= diffs.len() * 8);
    }
}

#[test]
fn real_image_dominant_is_stable_over_the_lowpass_and_angles() {
    let (img, map) = (fixture("aoa10_corrected.tiff"), fixture("aoa10_xc_map.csv"));
    for extra in [
        &["--lowpass-px", "0.75"][..],
        &["--lowpass-px", "3"][..],
        &["--angles", "90"][..],
        &["--angles", "-15,15"][..],
    ] {
        let mut args = vec!["detect", s(&img), "--xc-map", s(&map), "--rows", "100:560"];
        args.extend_from_slice(extra);
        let d = dominant(&irfront(&args));
        println!("{extra:?}: dominant x/c {d:.4}");
        assert!(
            (d - REAL_READING_XC).abs() <= REAL_TOLERANCE_XC,
            "{extra:?}: {d}"
        );
    }
}

/// Grey level of the rendered model at column position `x` of a row whose front is
/// at `xf`: the laminar side brightening toward the front (as on the real image), a
/// logistic drop of scale 0.6 px, the turbulent side recovering over ~20 px. A
/// two-level step would not do: the detector's histogram equalisation weights the
/// gradient by the grey-level density, and on two flat levels a soft edge's tail
/// (below the noise, but above the flat level) moves the equalised drop ~2.5 px.
fn profile(x: f64, xf: f64) -> f64 {
    let laminar = 0.5 + 0.25 * ((x - 10.0) / (xf - 10.0)).max(0.0);
    let turbulent = 0.30 + 0.25 * (1.0 - (-(x - xf).max(0.0) / 20.0).exp());
    let t = 1.0 / (1.0 + (-(x - xf) / 0.6).exp());
    laminar * (1.0 - t) + turbulent * t
}

/// The steepest drop of [`profile`] near `xf`, found on a 0.001 px lattice: the true
/// front position the detector should report.
fn steepest_drop(xf: f64) -> f64 {
    let mut best = (f64::INFINITY, xf);
    for k in -3000..3000 {
        let x = xf + k as f64 * 0.001;
        let d = profile(x + 0.0005, xf) - profile(x - 0.0005, xf);
        if d < best.0 {
            best = (d, x);
        }
    }
    best.1
}

/// A `w × h` rendering, row `r`'s front at `front_px(r)`, with uniform noise of
/// ±`noise` (values in 0..=1, scaled by the writers).
fn render(w: usize, h: usize, front_px: impl Fn(usize) -> f64, noise: f64, seed: u64) -> Vec<f64> {
    let mut rng = Lcg::new(seed);
    rng.next_u64(); // the numbers this test was tuned on start one step in
    let mut rnd = || rng.range(-1.0, 1.0);
    let mut v = Vec::with_capacity(w * h);
    for r in 0..h {
        let xf = front_px(r);
        for c in 0..w {
            v.push(profile(c as f64, xf) + noise * rnd());
        }
    }
    v
}

fn q8(v: f64) -> u8 {
    (v * 255.0).round().clamp(0.0, 255.0) as u8
}

fn q16(v: f64) -> u16 {
    (v * 65535.0).round().clamp(0.0, 65535.0) as u16
}

fn write_pgm8(path: &Path, w: usize, h: usize, v: &[f64]) {
    let mut b = format!("P5\n{w} {h}\n255\n").into_bytes();
    b.extend(v.iter().map(|&x| q8(x)));
    std::fs::write(path, b).unwrap();
}

fn write_pgm16(path: &Path, w: usize, h: usize, v: &[f64]) {
    let mut b = format!("P5\n{w} {h}\n65535\n").into_bytes();
    b.extend(v.iter().flat_map(|&x| q16(x).to_be_bytes()));
    std::fs::write(path, b).unwrap();
}

fn write_png(
    path: &Path,
    w: usize,
    h: usize,
    ct: png::ColorType,
    depth: png::BitDepth,
    data: &[u8],
) {
    let f = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(std::io::BufWriter::new(f), w as u32, h as u32);
    e.set_color(ct);
    e.set_depth(depth);
    e.write_header().unwrap().write_image_data(data).unwrap();
}

/// A colour rendering whose BT.601 luma is monotone in the grey level (R = v,
/// G = 0.8 v, B = 0.5 v): a false-colour image that converts back to a grey one.
fn colour8(v: &[f64]) -> Vec<u8> {
    v.iter()
        .flat_map(|&x| [q8(x), q8(0.8 * x), q8(0.5 * x)])
        .collect()
}

/// Every image kind of FORMAT.md §3 for the rendering `v`, plus the dark-laminar
/// (negated) 8-bit PGM: `(file, extra args)`.
fn all_kinds(dir: &Path, w: usize, h: usize, v: &[f64]) -> Vec<(PathBuf, Vec<&'static str>)> {
    use tiff::encoder::{TiffEncoder, colortype};
    let p = |n: &str| dir.join(n);
    write_pgm8(&p("g8.pgm"), w, h, v);
    write_pgm16(&p("g16.pgm"), w, h, v);
    write_png(
        &p("rgb8.png"),
        w,
        h,
        png::ColorType::Rgb,
        png::BitDepth::Eight,
        &colour8(v),
    );
    let g16: Vec<u8> = v.iter().flat_map(|&x| q16(x).to_be_bytes()).collect();
    write_png(
        &p("g16.png"),
        w,
        h,
        png::ColorType::Grayscale,
        png::BitDepth::Sixteen,
        &g16,
    );
    let t16: Vec<u16> = v.iter().map(|&x| q16(x)).collect();
    let f = std::fs::File::create(p("g16.tiff")).unwrap();
    TiffEncoder::new(f)
        .unwrap()
        .write_image::<colortype::Gray16>(w as u32, h as u32, &t16)
        .unwrap();
    let f = std::fs::File::create(p("rgb8.tiff")).unwrap();
    TiffEncoder::new(f)
        .unwrap()
        .write_image::<colortype::RGB8>(w as u32, h as u32, &colour8(v))
        .unwrap();
    let dark: Vec<f64> = v.iter().map(|&x| 1.0 - x).collect();
    write_pgm8(&p("dark8.pgm"), w, h, &dark);
    let mut out: Vec<(PathBuf, Vec<&'static str>)> = [
        "g8.pgm",
        "g16.pgm",
        "rgb8.png",
        "g16.png",
        "g16.tiff",
        "rgb8.tiff",
    ]
    .iter()
    .map(|n| (p(n), vec![]))
    .collect();
    out.push((p("dark8.pgm"), vec!["--laminar", "dark"]));
    out
}

/// A curved map like the real one: compressed near the leading edge
/// (x/c = 0.9·((px − 10)/140)², knots every 10 px from 10 to 150).
fn curved_map() -> Map {
    Map {
        knots: (0..=14)
            .map(|k| {
                let px = 10.0 + 10.0 * k as f64;
                (px, 0.9 * ((px - 10.0) / 140.0).powi(2))
            })
            .collect(),
    }
}

#[test]
fn synthetic_step_on_a_curved_map_in_every_image_kind() {
    let dir = common::scratch("detect-synth");
    let (w, h) = (170, 48);
    let xf = 70.3;
    let v = render(w, h, |_| xf, 0.01, 1);
    let map = curved_map();
    let map_path = dir.join("map.csv");
    map.write(&map_path);
    let true_px = steepest_drop(xf);
    assert!((true_px - xf).abs() < 0.05, "{true_px}");
    let truth = map.xc(true_px);
    // Half a pixel of the map's local slope.
    let tol = 0.5 * (map.xc(xf + 1.0) - map.xc(xf));
    for (file, extra) in all_kinds(&dir, w, h, &v) {
        let fr = dir.join("fronts.csv");
        let mut args = vec![
            "detect",
            s(&file),
            "--xc-map",
            s(&map_path),
            "--fronts",
            s(&fr),
        ];
        args.extend_from_slice(&extra);
        let d = dominant(&irfront(&args));
        assert!(
            (d - truth).abs() <= tol,
            "{}: dominant {d} vs truth {truth} (±{tol})",
            file.display()
        );
        let pts = csv_rows(&fr, FRONTS_HEADER);
        assert!(
            pts.len() >= h * 9 / 10,
            "{}: {} points",
            file.display(),
            pts.len()
        );
        for p in &pts {
            let (x, xc): (f64, f64) = (p[2].parse().unwrap(), p[3].parse().unwrap());
            assert!(
                (x - true_px).abs() < 0.5,
                "{}: row {} at {x}",
                file.display(),
                p[1]
            );
            assert!((xc - map.xc(x)).abs() < 1e-5);
        }
    }
}

#[test]
fn synthetic_rows_option_searches_only_those_rows() {
    let dir = common::scratch("detect-rows");
    let (w, h) = (170, 64);
    // Rows 20..44 hold the model's front at 70.3; the "end plates" above and below a
    // stronger step at 120.
    let v = render(
        w,
        h,
        |r| if (20..44).contains(&r) { 70.3 } else { 120.0 },
        0.01,
        2,
    );
    let img = dir.join("plates.pgm");
    write_pgm16(&img, w, h, &v);
    let map = curved_map();
    let mp = dir.join("map.csv");
    map.write(&mp);
    let (sum, fr) = (dir.join("s.csv"), dir.join("f.csv"));
    let d = dominant(&irfront(&[
        "detect",
        s(&img),
        "--xc-map",
        s(&mp),
        "--rows",
        "20:44",
        "--summary",
        s(&sum),
        "--fronts",
        s(&fr),
    ]));
    assert!((d - map.xc(70.3)).abs() < 0.003, "{d}");
    let pts = csv_rows(&fr, FRONTS_HEADER);
    assert!(pts.len() >= 22);
    assert!(
        pts.iter()
            .all(|p| (20..44).contains(&p[1].parse::<usize>().unwrap()))
    );
    let r = summary_fields(&sum, 1);
    let decided: f64 = r[10].parse().unwrap();
    assert!(
        (decided - pts.len() as f64 / 24.0).abs() < 1e-9,
        "{decided}"
    );
    // Without --rows the plates' step (40 rows of 64) is found too.
    let d_all = dominant(&irfront(&[
        "detect",
        s(&img),
        "--xc-map",
        s(&mp),
        "--fronts",
        s(&fr),
    ]));
    let at_plates = csv_rows(&fr, FRONTS_HEADER)
        .iter()
        .filter(|p| (p[2].parse::<f64>().unwrap() - 120.0).abs() < 1.0)
        .count();
    assert!(at_plates > 20, "{at_plates} plate rows; dominant {d_all}");
}

#[test]
fn synthetic_burst_of_three_images_has_sem_and_uncertainty() {
    let dir = common::scratch("detect-burst");
    let (w, h) = (170, 48);
    let map = curved_map();
    let mp = dir.join("map.csv");
    map.write(&mp);
    let fronts_px = [69.0, 70.5, 72.0];
    let files: Vec<PathBuf> = fronts_px
        .iter()
        .enumerate()
        .map(|(k, &xf)| {
            let f = dir.join(format!("f{k}.png"));
            let v = render(w, h, |_| xf, 0.01, 10 + k as u64);
            let g: Vec<u8> = v.iter().map(|&x| q8(x)).collect();
            write_png(
                &f,
                w,
                h,
                png::ColorType::Grayscale,
                png::BitDepth::Eight,
                &g,
            );
            f
        })
        .collect();
    let (sum, fr) = (dir.join("s.csv"), dir.join("f.csv"));
    let mut args = vec!["detect"];
    args.extend(files.iter().map(|f| s(f)));
    args.extend(["--xc-map", s(&mp), "--summary", s(&sum), "--fronts", s(&fr)]);
    dominant(&irfront(&args));
    let r = summary_fields(&sum, 3);
    assert_eq!(r[2], "3");
    let truths: Vec<f64> = fronts_px.iter().map(|&x| map.xc(x)).collect();
    let mean = truths.iter().sum::<f64>() / 3.0;
    let sd = (truths.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / 2.0).sqrt();
    let sem: f64 = r[5].parse().unwrap();
    let unc: f64 = r[4].parse().unwrap();
    assert!(
        (sem - sd / 3f64.sqrt()).abs() < 0.3 * sd / 3f64.sqrt(),
        "sem {sem}"
    );
    assert!(unc >= sem && unc.is_finite());
    for (k, p) in csv_rows(&fr, FRONTS_HEADER).iter().enumerate() {
        let f: usize = p[0].parse().unwrap();
        let x: f64 = p[2].parse().unwrap();
        assert!(
            (x - fronts_px[f]).abs() < 0.75,
            "point {k}: frame {f} at {x}"
        );
    }
}

/// Runs a bad call: non-zero exit, one stderr line naming `want`, no panic.
fn refused(args: &[&str], want: &str) {
    let out = irfront(args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.starts_with("irfront: ") && err.contains(want),
        "{args:?}: {err:?} lacks {want:?}"
    );
}

#[test]
fn bad_inputs_give_one_line_errors() {
    let dir = common::scratch("detect-bad");
    let (w, h) = (170, 48);
    let v = render(w, h, |_| 70.3, 0.01, 3);
    let good = dir.join("good.pgm");
    write_pgm8(&good, w, h, &v);
    let small = dir.join("small.pgm");
    write_pgm8(&small, 100, h, &v[..100 * h]);
    let mp = dir.join("map.csv");
    curved_map().write(&mp);
    let p = |n: &str, bytes: &[u8]| {
        let f = dir.join(n);
        std::fs::write(&f, bytes).unwrap();
        f
    };
    let text = p("notes.png.txt", b"hello\n");
    let mut t = b"P5\n170 48\n255\n".to_vec();
    t.extend(vec![7u8; 100]);
    let trunc = p("trunc.pgm", &t);
    let huge = p("huge.pgm", b"P5\n1000000 1000000\n255\n\0\0");
    let ascii = p("ascii.pgm", b"P2\n2 2\n255\n0 1 2 3\n");
    let badpng = p("bad.png", b"\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR garbage");
    let badtiff = p("bad.tiff", b"II*\0\xff\xff\xff\x7f");
    let map_bad = p("m1.csv", b"px,xc\n10,0\n20,zz\n");
    let map_head = p("m2.csv", b"x,y\n10,0\n20,1\n");
    let map_out = p("m3.csv", b"px,xc\n500,0\n600,1\n");
    let map_narrow = p("m4.csv", b"px,xc\n10,0\n14,1\n");
    let map_desc = p("m5.csv", b"px,xc\n10,0\n30,0.5\n30,0.6\n");
    let (g, m) = (s(&good), s(&mp));
    let missing = dir.join("missing.tiff");
    refused(&["detect", s(&missing), "--xc-map", m], "missing.tiff");
    refused(
        &["detect", s(&text), "--xc-map", m],
        "not a PGM, PNG or TIFF",
    );
    refused(&["detect", s(&trunc), "--xc-map", m], "truncated");
    refused(&["detect", s(&huge), "--xc-map", m], "larger than");
    refused(&["detect", s(&ascii), "--xc-map", m], "ASCII PGM");
    refused(&["detect", s(&badpng), "--xc-map", m], "bad.png: PNG");
    refused(&["detect", s(&badtiff), "--xc-map", m], "bad.tiff");
    refused(&["detect", s(&dir), "--xc-map", m], "detect-bad");
    refused(&["detect", g, s(&small), "--xc-map", m], "differs from");
    refused(
        &["detect", g, "--xc-map", s(&map_bad)],
        "m1.csv line 3: field xc",
    );
    refused(
        &["detect", g, "--xc-map", s(&map_head)],
        "m2.csv line 1: header",
    );
    refused(
        &["detect", g, "--xc-map", s(&map_out)],
        "--xc-map: its knots",
    );
    refused(&["detect", g, "--xc-map", s(&map_narrow)], "at least 8");
    refused(
        &["detect", g, "--xc-map", s(&map_desc)],
        "m5.csv line 4: field px",
    );
    refused(
        &["detect", g, "--xc-map", s(&dir.join("nomap.csv"))],
        "nomap.csv",
    );
    refused(
        &["detect", g, "--xc-map", m, "--rows", "0:49"],
        "--rows: 0:49",
    );
    refused(
        &["detect", g, "--xc-map", m, "--rows", "0:4"],
        "--rows: 0:4 holds 4 rows",
    );
    refused(&["detect", g, "--xc-map", m, "--angles", "120"], "--angles");
    refused(
        &["detect", g, "--xc-map", m, "--lowpass-px", "0"],
        "--lowpass-px",
    );
    let unwritable = dir.join("no/such/dir/s.csv");
    refused(
        &["detect", g, "--xc-map", m, "--summary", s(&unwritable)],
        "s.csv",
    );
    // Malformed command lines are clap's (usage on stderr), never a panic.
    for args in [
        &["detect", g][..],
        &["detect", "--xc-map", m][..],
        &["detect", g, "--xc-map", m, "--rows", "5:2"][..],
        &["detect", g, "--xc-map", m, "--angles", "a,b"][..],
    ] {
        let out = irfront(args);
        assert!(!out.status.success(), "{args:?}");
        assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
    }
    // An image without any front is processed: no point, dominant NaN, exit 0.
    let flat = dir.join("flat.pgm");
    write_pgm8(&flat, w, h, &vec![0.5; w * h]);
    let sum = dir.join("flat.csv");
    let d = dominant(&irfront(&[
        "detect",
        s(&flat),
        "--xc-map",
        m,
        "--summary",
        s(&sum),
    ]));
    assert!(d.is_nan(), "{d}");
    let r = summary_fields(&sum, 1);
    assert_eq!(r[2], "0");
}
