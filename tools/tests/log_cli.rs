//! `irfront-log` against real logs: a simulated flight replayed by the real `irfront
//! replay` (its summary.csv is the reference), read back by the Python `mcap` reader
//! and OpenCV (the exported images), and logs cut short at many offsets (`recover`).
#![allow(clippy::unwrap_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use common::{csv_rows, run_ok, scratch};

/// A replayed flight: 3 bursts of 3 frames on the 256 px camera.
struct Flight {
    dir: PathBuf,
    mcap: PathBuf,
    summary_csv: String,
}

fn flight() -> &'static Flight {
    static F: OnceLock<Flight> = OnceLock::new();
    F.get_or_init(|| {
        let dir = scratch("log-flight");
        let bundle = dir.join("bundle");
        run_ok(
            Command::new(env!("CARGO_BIN_EXE_irfront-sim"))
                .args(["flight"])
                .arg(&bundle)
                .args([
                    "--bursts",
                    "3",
                    "--frames-per-burst",
                    "3",
                    "--sensor",
                    "256",
                ])
                .args(["--truth-samples", "4"]),
        );
        let mcap = dir.join("run.mcap");
        let summary = dir.join("summary.csv");
        run_ok(
            Command::new(common::irfront_bin())
                .arg("replay")
                .arg(&bundle)
                .arg("--output")
                .arg(&mcap)
                .arg("--summary")
                .arg(&summary),
        );
        Flight {
            summary_csv: std::fs::read_to_string(&summary).unwrap(),
            dir,
            mcap,
        }
    })
}

fn log_cmd() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irfront-log"))
}

fn python_json(script: &str, args: &[&Path], extra: &[&str]) -> Vec<serde_json::Value> {
    let out = run_ok(
        Command::new("python3")
            .arg(common::python_dir().join(script))
            .args(args)
            .args(extra),
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn summary_csv_equals_the_replays_summary_csv() {
    let f = flight();
    let out = run_ok(log_cmd().args(["summary", "--csv"]).arg(&f.mcap));
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text, f.summary_csv, "same text, same numbers");
    let (header, rows) = csv_rows(&text);
    assert_eq!(header.len(), 15);
    assert_eq!(rows.len(), 3, "{text}");
    // info names the bursts and frames.
    let out = run_ok(log_cmd().arg("info").arg(&f.mcap));
    let info = String::from_utf8_lossy(&out.stdout);
    assert!(info.contains("frames: 9 processed"), "{info}");
    assert!(info.contains("bursts: 3"), "{info}");
    assert!(info.contains("0 dropped"), "{info}");
    let dom: f64 = rows[1][3].parse().unwrap();
    assert!(info.contains(&format!("x/c {dom:.4}")), "{info}");
}

#[test]
fn export_has_the_grid_size_the_logs_values_and_a_pdf_at_the_dominant_xc() {
    if !common::peers_or_skip(&["python3"]) {
        return;
    }
    let f = flight();
    let out_dir = f.dir.join("export");
    run_ok(
        log_cmd()
            .arg("export")
            .arg("--out")
            .arg(&out_dir)
            .arg(&f.mcap),
    );
    let v = &python_json(
        "mcap_images.py",
        &[&f.mcap],
        &["--exported", out_dir.to_str().unwrap()],
    )[0];
    let (_, rows) = csv_rows(&f.summary_csv);
    assert_eq!(v["summary"].as_array().unwrap().len(), 3);
    for (k, e) in v["exported"].as_array().unwrap().iter().enumerate() {
        let avg = &v["average"][k];
        // [id, tiff w, h, dtype, sha, png w, h, dtype, sha]
        assert_eq!(e[1], avg[0], "TIFF width = grid width");
        assert_eq!(e[2], avg[1], "TIFF height = grid height");
        assert_eq!(e[3], "float32");
        assert_eq!(
            e[4], avg[2],
            "TIFF values = the MCAP's 32FC1 average, bit for bit"
        );
        assert_eq!((&e[5], &e[6]), (&avg[0], &avg[1]), "PNG on the grid");
        assert_eq!(e[7], "uint16", "16-bit PNG");
        assert_eq!(e[8], v["image"][k][0], "PNG = the MCAP's image bytes");
        // The PDF peaks at the summary's dominant x/c (within one bin: the dominant
        // is refined between bins by a parabola).
        let id = &rows[k][0];
        let pdf = std::fs::read_to_string(out_dir.join(format!("burst_{id}_pdf.csv"))).unwrap();
        let (h, bins) = csv_rows(&pdf);
        assert_eq!(h, ["xc", "density"]);
        let pts: Vec<(f64, f64)> = bins
            .iter()
            .map(|b| (b[0].parse().unwrap(), b[1].parse().unwrap()))
            .collect();
        let step = pts[1].0 - pts[0].0;
        let peak = pts
            .iter()
            .copied()
            .fold((f64::NAN, -1.0), |a, p| if p.1 > a.1 { p } else { a });
        let dominant: f64 = rows[k][3].parse().unwrap();
        assert!(
            (peak.0 - dominant).abs() <= step,
            "burst {id}: PDF peak {} vs dominant {dominant} (bin {step})",
            peak.0
        );
        let area: f64 = pts.iter().map(|p| p.1 * step).sum();
        assert!((area - 1.0).abs() < 1e-3, "PDF integrates to {area}");
        // The front: one point per decided row, at the x of its x/c.
        let front = std::fs::read_to_string(out_dir.join(format!("burst_{id}_front.csv"))).unwrap();
        let (h, pts) = csv_rows(&front);
        assert_eq!(h, ["z_mm", "x_mm", "xc"]);
        assert!(pts.len() > 100, "{} front rows", pts.len());
        let median: f64 = rows[k][7].parse().unwrap();
        let mut xcs: Vec<f64> = pts.iter().map(|p| p[2].parse().unwrap()).collect();
        xcs.sort_by(f64::total_cmp);
        let mid = xcs[xcs.len() / 2];
        assert!(
            (mid - median).abs() < 0.01,
            "front median x/c {mid} vs {median}"
        );
    }
}

fn png_of(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size().unwrap()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    let px = buf[..info.buffer_size()]
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

fn count(px: &[[u8; 3]], f: impl Fn(&[u8; 3]) -> bool) -> usize {
    px.iter().filter(|p| f(p)).count()
}

#[test]
fn plots_are_non_blank_pngs_of_the_stated_size() {
    let f = flight();
    let dir = f.dir.join("figs");
    run_ok(log_cmd().arg("plot").arg("--out").arg(&dir).arg(&f.mcap));
    let red = |p: &[u8; 3]| p[0] > 200 && p[1] < 60 && p[2] < 60;
    let (_, rows) = csv_rows(&f.summary_csv);
    for r in &rows {
        let id = &r[0];
        let (w, h, px) = png_of(&dir.join(format!("burst_{id}.png")));
        assert_eq!((w, h), (1200, 800));
        let grey = count(&px, |p| {
            p[0] == p[1] && p[1] == p[2] && p[0] > 20 && p[0] < 235
        });
        assert!(
            grey > 200_000,
            "the image fills the plot: {grey} grey pixels"
        );
        assert!(count(&px, red) > 500, "the front is drawn");
        let yellow = count(&px, |p| p[0] > 200 && p[1] > 200 && p[2] < 60);
        assert!(yellow > 300, "the dominant line is drawn: {yellow}");
        let (w, h, px) = png_of(&dir.join(format!("burst_{id}_pdf.png")));
        assert_eq!((w, h), (1000, 600));
        assert!(count(&px, |p| p == &[0, 0, 0]) > 1000, "the PDF curve");
        assert!(count(&px, red) > 300, "dominant marked");
        assert!(count(&px, |p| p == &[30, 90, 220]) > 300, "mean marked");
        assert!(count(&px, |p| p == &[20, 150, 60]) > 300, "median marked");
    }
    let (w, h, px) = png_of(&dir.join("timeline.png"));
    assert_eq!((w, h), (1200, 600));
    assert!(
        count(&px, |p| p == &[30, 90, 220]) > 3 * 40,
        "three bursts plotted"
    );
}

/// A small log with every topic: the demo on the 128 px camera (no poses: NaN images
/// compress to a few kB).
fn small_log(dir: &Path) -> PathBuf {
    let mcap = dir.join("small.mcap");
    run_ok(
        Command::new(common::irfront_bin())
            .args([
                "demo",
                "--sensor-px",
                "128",
                "--bursts",
                "3",
                "--frames-per-burst",
                "3",
            ])
            .arg("--output")
            .arg(&mcap),
    );
    mcap
}

#[test]
fn recover_keeps_every_message_before_the_cut_at_50_offsets() {
    if !common::peers_or_skip(&["python3"]) {
        return;
    }
    let dir = scratch("log-recover");
    let log = small_log(&dir);
    let bytes = std::fs::read(&log).unwrap();
    let n = bytes.len();
    let mut cut = Vec::new();
    let mut fixed = Vec::new();
    for k in 0..50 {
        // From inside the header to just short of the end, spread evenly.
        let at = 9 + (n - 10) * k / 49;
        let c = dir.join(format!("cut_{k}.mcap"));
        std::fs::write(&c, &bytes[..at]).unwrap();
        let r = dir.join(format!("fixed_{k}.mcap"));
        let out = log_cmd().arg("recover").arg(&c).arg(&r).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        if at < 8 + 9 {
            // Not even a header record: an error, not a panic.
            assert!(!out.status.success() || text.contains("kept 0"), "{text}");
            continue;
        }
        assert!(
            out.status.success(),
            "cut at {at}: {text} {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(text.contains("kept "), "{text}");
        cut.push(c);
        fixed.push(r);
    }
    let whole = &python_json("mcap_counts.py", &[&log], &[])[0];
    let total = whole["indexed"].as_u64().unwrap();
    let paths: Vec<&Path> = cut.iter().chain(&fixed).map(PathBuf::as_path).collect();
    let counts = python_json("mcap_counts.py", &paths, &[]);
    let (c, r) = counts.split_at(cut.len());
    let mut last = 0;
    for (c, r) in c.iter().zip(r) {
        let before = c["streamed"].as_u64().unwrap();
        let kept = r["indexed"]
            .as_u64()
            .unwrap_or_else(|| panic!("Python cannot read the recovered file: {r}"));
        assert!(r["error"].is_null(), "recovered file reads cleanly: {r}");
        assert_eq!(r["streamed"], r["indexed"], "{r}");
        // Every message of the chunks complete before the cut, and those of the cut
        // chunk that decompress whole (the Python stream reader drops the cut chunk);
        // all of them the log's own messages, in order.
        assert!(kept >= before, "every message before the cut: {c} vs {r}");
        assert_eq!(
            r["digests"].as_array().unwrap()[..],
            whole["digests"].as_array().unwrap()[..kept as usize],
            "the recovered messages are the log's first {kept}"
        );
        assert!(kept >= last && kept <= total, "monotone in the cut offset");
        last = kept;
        if kept > 0 {
            let meta = r["metadata"].as_array().unwrap();
            assert!(meta.iter().any(|m| m == "irfront.rig"), "{r}");
        }
    }
    assert!(
        last > total / 2,
        "late cuts keep most of the log: {last} of {total}"
    );
    // info on a cut file says so instead of failing.
    let out = run_ok(log_cmd().arg("info").arg(&cut[cut.len() / 2]));
    assert!(String::from_utf8_lossy(&out.stdout).contains("CUT SHORT"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Copies `src` to `dst` without the topics in `drop` (an older log's shape), keeping
/// schemas, channels and metadata.
fn without_topics(src: &Path, dst: &Path, drop: &[&str]) {
    copy_filtered(src, dst, |topic, _| !drop.contains(&topic));
}

/// Copies the messages of `src` for which `keep(topic, log_time)` holds into `dst`, with
/// every schema, channel and metadata record (a rotated file's shape).
fn copy_filtered(src: &Path, dst: &Path, keep: impl Fn(&str, u64) -> bool) {
    use mcap::records::Record;
    let buf = std::fs::read(src).unwrap();
    let mut w =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(dst).unwrap())).unwrap();
    let mut schemas = std::collections::HashMap::new();
    let mut channels = std::collections::HashMap::new();
    for r in mcap::read::ChunkFlattener::new(&buf).unwrap() {
        match r.unwrap() {
            Record::Schema { header, data } => {
                schemas.entry(header.id).or_insert_with(|| {
                    w.add_schema(&header.name, &header.encoding, &data).unwrap()
                });
            }
            Record::Channel(c) if !channels.contains_key(&c.id) => {
                let id = w
                    .add_channel(
                        schemas[&c.schema_id],
                        &c.topic,
                        &c.message_encoding,
                        &c.metadata,
                    )
                    .unwrap();
                channels.insert(c.id, (id, c.topic.clone()));
            }
            Record::Message { header, data } => {
                let id = channels
                    .get(&header.channel_id)
                    .filter(|(_, topic)| keep(topic, header.log_time))
                    .map(|(id, _)| *id);
                if let Some(id) = id {
                    let h = mcap::records::MessageHeader {
                        channel_id: id,
                        ..header
                    };
                    w.write_to_known_channel(&h, &data).unwrap();
                }
            }
            Record::Metadata(m) => w.write_metadata(&m).unwrap(),
            _ => {}
        }
    }
    w.finish().unwrap();
}

#[test]
fn logs_without_the_burst_front_and_pdf_still_export_with_a_clear_message() {
    let f = flight();
    let old = f.dir.join("old.mcap");
    without_topics(
        &f.mcap,
        &old,
        &["/irfront/burst/front", "/irfront/burst/pdf"],
    );
    let out_dir = f.dir.join("old-export");
    let out = run_ok(log_cmd().arg("export").arg("--out").arg(&out_dir).arg(&old));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no burst front"), "{err}");
    assert!(err.contains("no transition PDF"), "{err}");
    assert!(out_dir.join("burst_0_average.tiff").exists());
    assert!(!out_dir.join("burst_0_pdf.csv").exists());
    let s = run_ok(log_cmd().args(["summary", "--csv"]).arg(&old));
    assert_eq!(String::from_utf8_lossy(&s.stdout), f.summary_csv);
    let out = run_ok(
        log_cmd()
            .arg("plot")
            .arg("--out")
            .arg(f.dir.join("old-figs"))
            .arg(&old),
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("no transition PDF"));
    assert!(f.dir.join("old-figs/timeline.png").exists());
    // Not an MCAP at all: one line, non-zero, no panic.
    let junk = f.dir.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let out = log_cmd().arg("info").arg(&junk).output().unwrap();
    assert!(!out.status.success());
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

/// Every `/irfront/...` path of the Foxglove layout, split into (topic, field).
fn layout_paths(v: &serde_json::Value, out: &mut Vec<(String, Option<String>)>) {
    match v {
        serde_json::Value::String(s) if s.starts_with("/irfront/") => {
            let (topic, field) = match s.find('.') {
                Some(i) => (
                    &s[..i],
                    Some(s[i + 1..].trim_end_matches("[:]").to_string()),
                ),
                None => (s.as_str(), None),
            };
            out.push((topic.to_string(), field));
        }
        serde_json::Value::Array(a) => a.iter().for_each(|x| layout_paths(x, out)),
        serde_json::Value::Object(o) => o.values().for_each(|x| layout_paths(x, out)),
        _ => {}
    }
}

fn layout_panels(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Object(o) => {
            for k in ["first", "second"] {
                if let Some(x) = o.get(k) {
                    layout_panels(x, out);
                }
            }
        }
        _ => {}
    }
}

#[test]
fn foxglove_layout_shows_topics_and_fields_the_log_has() {
    let f = flight();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("foxglove/irfront-layout.json"),
    )
    .unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut panels = Vec::new();
    layout_panels(&layout["layout"], &mut panels);
    assert!(panels.len() >= 6, "{panels:?}");
    for p in &panels {
        assert!(
            layout["configById"].get(p).is_some(),
            "panel {p} has no config"
        );
    }
    let mut paths = Vec::new();
    layout_paths(&layout["configById"], &mut paths);
    // One JSON message of every JSON topic, and the topics the log has.
    let buf = std::fs::read(&f.mcap).unwrap();
    let mut first: std::collections::HashMap<String, Option<serde_json::Value>> =
        std::collections::HashMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        let m = m.unwrap();
        first.entry(m.channel.topic.clone()).or_insert_with(|| {
            (m.channel.message_encoding == "json").then(|| serde_json::from_slice(&m.data).unwrap())
        });
    }
    for topic in [
        "/irfront/burst/image",
        "/irfront/burst/average",
        "/irfront/burst/front",
    ] {
        assert!(
            paths.iter().any(|p| p.0 == topic),
            "the layout shows {topic}"
        );
    }
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    let channels: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    for (topic, field) in &paths {
        assert!(
            channels.contains(&topic.as_str()),
            "the layout names {topic}, the log has no such channel"
        );
        if let (Some(field), Some(Some(msg))) = (field, first.get(topic)) {
            assert!(msg.get(field).is_some(), "{topic} has no field {field}");
        }
    }
}

#[test]
fn rotated_files_are_read_in_time_order_whatever_order_they_are_given() {
    let f = flight();
    // Split the log after the first burst's records, as rotation does.
    let (_, rows) = csv_rows(&f.summary_csv);
    let t_split = (rows[0][9].parse::<f64>().unwrap() * 1e9) as u64;
    let first = f.dir.join("rot-0000.mcap");
    let second = f.dir.join("rot-0001.mcap");
    copy_filtered(&f.mcap, &first, |_, t| t <= t_split);
    copy_filtered(&f.mcap, &second, |_, t| t > t_split);
    // Named so that the shell would sort them the wrong way round.
    let (a, b) = (f.dir.join("z-early.mcap"), f.dir.join("a-late.mcap"));
    std::fs::rename(&first, &a).unwrap();
    std::fs::rename(&second, &b).unwrap();
    let out = run_ok(log_cmd().args(["summary", "--csv"]).arg(&b).arg(&a));
    assert_eq!(String::from_utf8_lossy(&out.stdout), f.summary_csv);
    let out = run_ok(log_cmd().arg("info").arg(&b).arg(&a));
    let info = String::from_utf8_lossy(&out.stdout);
    let (ia, ib) = (
        info.find("z-early.mcap").unwrap(),
        info.find("a-late.mcap").unwrap(),
    );
    assert!(ia < ib, "files listed in time order: {info}");
    assert!(info.contains("frames: 9 processed"), "{info}");
}
