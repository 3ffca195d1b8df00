//! `irfront replay` end to end on simulator bundles of every scenario, judged from the
//! CSV outputs alone (FORMAT.md §3) against the simulator's `truth.json` values.
#![allow(clippy::unwrap_used)]

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use irfront::csv_out::CsvPaths;
use irfront::source::pace::Pace;
use irfront_sim::truth::Truth;
use irfront_sim::{SimOptions, write_bundle};

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("irfront-replay-csv-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Reads a CSV into its header and rows of fields.
fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    (header, rows)
}

struct Outcome {
    truth: Truth,
    summary: Vec<HashMap<String, String>>,
    fronts: Vec<Vec<String>>,
    poses: Vec<Vec<String>>,
}

fn replay(
    scenario: &str,
    sensor: usize,
    bursts: usize,
    frames: usize,
    seed: u64,
    occlude: Option<usize>,
) -> Outcome {
    let dir = tmp(&format!("{scenario}-{seed}"));
    let bundle = dir.join("bundle");
    let opts = SimOptions {
        seed,
        bursts,
        frames_per_burst: frames,
        sensor_px: Some(sensor),
        occlude_fiducial: occlude,
        ..SimOptions::default()
    };
    let truth = write_bundle(scenario, &opts, &bundle).unwrap();
    let csv = CsvPaths {
        summary: Some(dir.join("summary.csv")),
        fronts: Some(dir.join("fronts.csv")),
        poses: Some(dir.join("poses.csv")),
    };
    irfront::app::replay(&bundle, &dir.join("run.mcap"), &csv, Pace::Fast).unwrap();
    assert!(std::fs::metadata(dir.join("run.mcap")).unwrap().len() > 0);
    let (h, rows) = read_csv(&dir.join("summary.csv"));
    assert_eq!(
        h.join(","),
        "burst,n_frames,n_used,dominant_xc,uncertainty_xc,sem_xc,mean_xc,median_xc,t_start_s,t_end_s,rows_decided,contrast_k,cnr,wedges,span_lost"
    );
    let summary = rows
        .into_iter()
        .map(|r| h.iter().cloned().zip(r).collect())
        .collect();
    let (hf, fronts) = read_csv(&dir.join("fronts.csv"));
    assert_eq!(hf.join(","), "frame,burst,z_mm,x_mm,xc");
    let (hp, poses) = read_csv(&dir.join("poses.csv"));
    assert_eq!(hp.join(","), "frame,rx,ry,rz,tx,ty,tz,reproj_rms_px");
    let _ = std::fs::remove_dir_all(&dir);
    Outcome {
        truth,
        summary,
        fronts,
        poses,
    }
}

fn f(m: &HashMap<String, String>, k: &str) -> f64 {
    m[k].parse().unwrap()
}

/// The accuracy figures of the front issue, from the CSVs.
fn check(o: &Outcome, tol_xc: f64) {
    assert_eq!(o.summary.len(), o.truth.bursts.len());
    assert_eq!(o.poses.len(), o.truth.frames.len(), "every frame posed");
    for (s, bt) in o.summary.iter().zip(&o.truth.bursts) {
        assert_eq!(f(s, "burst") as i64, bt.burst);
        assert_eq!(f(s, "n_used"), f(s, "n_frames"));
        let truth = bt.dominant_xc.unwrap();
        let dom = f(s, "dominant_xc");
        assert!(
            (dom - truth).abs() < tol_xc,
            "burst {}: dominant {dom} vs truth {truth}",
            bt.burst
        );
        assert!(
            (dom - truth).abs() < 3.0 * f(s, "uncertainty_xc"),
            "burst {}: truth outside 3 uncertainties",
            bt.burst
        );
    }
    // Per-frame front error on the rows outside wedges, matched by z.
    let z_index: HashMap<i64, usize> = o
        .truth
        .grid_z_mm
        .iter()
        .enumerate()
        .map(|(i, z)| ((z * 1000.0).round() as i64, i))
        .collect();
    let mut per_frame: HashMap<usize, (Vec<f64>, usize)> = HashMap::new();
    for r in &o.fronts {
        let frame: usize = r[0].parse().unwrap();
        let z: f64 = r[2].parse().unwrap();
        let x: f64 = r[3].parse().unwrap();
        let row = z_index[&((z * 1000.0).round() as i64)];
        let burst = o.truth.frames[frame].burst;
        let bt = o.truth.bursts.iter().find(|b| b.burst == burst).unwrap();
        if let Some(tx) = bt.front_x_mm[row] {
            let e = per_frame.entry(frame).or_default();
            e.0.push((x - tx).abs());
            e.1 += 1;
        }
    }
    for (frame, (mut errs, n)) in per_frame {
        let burst = o.truth.frames[frame].burst;
        let bt = o.truth.bursts.iter().find(|b| b.burst == burst).unwrap();
        let eligible = bt.front_x_mm.iter().filter(|t| t.is_some()).count();
        errs.sort_by(f64::total_cmp);
        let med = errs[errs.len() / 2];
        assert!(med <= 2.0, "frame {frame}: median front error {med} mm");
        assert!(
            n as f64 >= 0.9 * eligible as f64,
            "frame {frame}: {n} of {eligible} rows decided"
        );
    }
}

#[test]
fn replay_flight() {
    check(&replay("flight", 512, 2, 3, 21, None), 0.003);
}

#[test]
fn replay_tunnel() {
    check(&replay("tunnel", 1024, 1, 3, 22, None), 0.003);
}

#[test]
fn replay_weak_heating() {
    check(&replay("weak-heating", 512, 1, 3, 23, None), 0.003);
}

#[test]
fn replay_ts() {
    check(&replay("ts", 512, 1, 3, 24, None), 0.003);
}

#[test]
fn replay_bugstrike() {
    let o = replay("bugstrike", 512, 1, 3, 25, None);
    check(&o, 0.003);
    for s in &o.summary {
        // The wedges drag the mean forward; the dominant stays (paper Fig. 12).
        assert!(f(s, "mean_xc") < f(s, "dominant_xc") - 0.002);
    }
}

#[test]
fn replay_occluded_fiducial_gives_no_pose_not_a_wrong_one() {
    let o = replay("flight", 512, 1, 3, 26, Some(2));
    assert!(
        o.poses.is_empty(),
        "no pose without the third fiducial: {:?}",
        o.poses
    );
    assert!(o.fronts.is_empty());
    assert_eq!(f(&o.summary[0], "n_used"), 0.0);
    assert_eq!(f(&o.summary[0], "n_frames"), 3.0);
}
