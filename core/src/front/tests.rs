//! End-to-end tests of the detector on synthetic fields.

use super::synth::{FrontShape, Synth};
use super::*;
use crate::records::FrontLine;

/// (median |error| mm over rows outside wedges, fraction of those rows decided).
pub(crate) fn score(s: &Synth, front: &FrontLine) -> (f64, f64) {
    let g = s.grid();
    let mut errs = Vec::new();
    let mut rows = 0usize;
    for i in 0..g.height {
        let z = g.z(i);
        if s.in_wedge(z) {
            continue;
        }
        rows += 1;
        let x = front.x_mm[i];
        if x.is_finite() {
            errs.push((x as f64 - s.front_x(z)).abs());
        }
    }
    errs.sort_by(f64::total_cmp);
    (errs[errs.len() / 2], errs.len() as f64 / rows as f64)
}

pub(crate) fn sawtooth() -> Synth {
    Synth {
        pitch: 0.5,
        x_range: (300.0, 700.0),
        z_half: 60.0,
        front: FrontShape::Sawtooth(500.0),
        wedge: None,
        noise: 0.01,
        seed: 1,
    }
}

fn run(s: &Synth, angles: &[f64]) -> (FrontLine, FrontStats) {
    let rig = s.rig(angles);
    let mut det = FrontDetector::new(&rig).unwrap();
    let img = s.field();
    let mut front = FrontLine::new(s.grid().height);
    let st = det.detect(&img, &mut front).unwrap();
    (front, st)
}

#[test]
fn sawtooth_crossflow_front() {
    let s = sawtooth();
    let (front, st) = run(&s, &[10.0, -10.0]);
    let (med, frac) = score(&s, &front);
    eprintln!("median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(
        med <= 2.0 && frac >= 0.9,
        "median {med} mm, decided {frac}, {st:?}"
    );
}

#[test]
fn straight_ts_front() {
    let s = Synth {
        front: FrontShape::Straight(480.0),
        ..sawtooth()
    };
    let (front, st) = run(&s, &[90.0]);
    let (med, frac) = score(&s, &front);
    eprintln!("median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(
        med <= 2.0 && frac >= 0.9,
        "median {med} mm, decided {frac}, {st:?}"
    );
}

#[test]
fn sawtooth_with_wedge() {
    let s = Synth {
        wedge: Some((420.0, 10.0)),
        ..sawtooth()
    };
    let (front, st) = run(&s, &[10.0, -10.0]);
    let (med, frac) = score(&s, &front);
    eprintln!("median {med:.3} mm, decided {frac:.3}, {st:?}");
    assert!(
        med <= 2.0 && frac >= 0.9,
        "median {med} mm, decided {frac}, {st:?}"
    );
}
