//! Grid-structure recovery: grow a lattice from a seed X-junction by predicting each
//! neighbour from the local step vectors (linear extrapolation along grid lines,
//! which follows perspective and moderate distortion), then label the full
//! rectangle in the documented order (see [`order`]).

use std::collections::{HashMap, VecDeque};

use super::saddle::Candidate;

/// Search radius for a predicted neighbour, as a fraction of the local step.
const SEARCH_FRACTION: f64 = 0.3;
/// Maximum angle between a neighbour and a seed line direction, degrees.
const SEED_ANGLE_DEG: f64 = 20.0;

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}
fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// The nearest candidate (not in `used`) along `±dir` from `p`, within the cone.
fn nearest_along(c: &[Candidate], used: &[bool], p: [f64; 2], dir: [f64; 2]) -> Option<usize> {
    let cos_max = SEED_ANGLE_DEG.to_radians().cos();
    let mut best: Option<(usize, f64)> = None;
    for (k, q) in c.iter().enumerate() {
        if used[k] {
            continue;
        }
        let d = sub(q.p, p);
        let n = norm(d);
        if n < 3.0 {
            continue;
        }
        let cs = (d[0] * dir[0] + d[1] * dir[1]) / n;
        if cs >= cos_max && best.is_none_or(|(_, bn)| n < bn) {
            best = Some((k, n));
        }
    }
    best.map(|(k, _)| k)
}

/// The nearest unused candidate within `radius` of `pred`.
fn nearest_to(c: &[Candidate], used: &[bool], pred: [f64; 2], radius: f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, q) in c.iter().enumerate() {
        if used[k] {
            continue;
        }
        let n = norm(sub(q.p, pred));
        if n <= radius && best.is_none_or(|(_, bn)| n < bn) {
            best = Some((k, n));
        }
    }
    best.map(|(k, _)| k)
}

/// Lattice labels `(i, j) → candidate index` grown from `seed`.
pub(crate) fn grow(c: &[Candidate], seed: usize) -> HashMap<(i32, i32), usize> {
    let mut used = vec![false; c.len()];
    let mut grid = HashMap::new();
    used[seed] = true;
    let p0 = c[seed].p;
    // Step vectors along the seed's two lines: the nearest neighbour either way.
    let mut steps = [[0.0; 2]; 2];
    for (s, d) in steps.iter_mut().zip(c[seed].dirs) {
        let fwd = nearest_along(c, &used, p0, d);
        let back = nearest_along(c, &used, p0, [-d[0], -d[1]]);
        let pick = match (fwd, back) {
            (Some(f), Some(b)) => {
                if norm(sub(c[f].p, p0)) <= norm(sub(c[b].p, p0)) {
                    sub(c[f].p, p0)
                } else {
                    sub(p0, c[b].p)
                }
            }
            (Some(f), None) => sub(c[f].p, p0),
            (None, Some(b)) => sub(p0, c[b].p),
            (None, None) => return grid,
        };
        *s = pick;
    }
    grid.insert((0, 0), seed);
    // Per node: its step vectors (a along i, b along j).
    let mut node_steps: HashMap<(i32, i32), [[f64; 2]; 2]> = HashMap::new();
    node_steps.insert((0, 0), steps);
    let mut queue = VecDeque::from([(0i32, 0i32)]);
    while let Some((i, j)) = queue.pop_front() {
        let p = c[grid[&(i, j)]].p;
        let st = node_steps[&(i, j)];
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let t = (i + di, j + dj);
            if grid.contains_key(&t) {
                continue;
            }
            let axis = if di != 0 { 0 } else { 1 };
            let sgn = (di + dj) as f64;
            let step = match grid.get(&(i - di, j - dj)) {
                Some(&k) => sub(p, c[k].p),
                None => [sgn * st[axis][0], sgn * st[axis][1]],
            };
            let pred = [p[0] + step[0], p[1] + step[1]];
            let Some(k) = nearest_to(c, &used, pred, SEARCH_FRACTION * norm(step)) else {
                continue;
            };
            used[k] = true;
            grid.insert(t, k);
            let mut ns = st;
            let d = sub(c[k].p, p);
            ns[axis] = [sgn * d[0], sgn * d[1]];
            node_steps.insert(t, ns);
            queue.push_back(t);
        }
    }
    grid
}

/// A position `(i, j)` in the found lattice's own coordinates.
type LatticePos = (i64, i64);
/// A placement of a found lattice on the board: a turn (quarter turns) and the
/// offset `(oc, or)` of its corner on the board.
type Placement = (usize, i64, i64);

/// Labels a lattice that is part of a `cols × rows` board (a board partly outside
/// the image, or with corners hidden): for each board corner, row-major as in
/// [`order`], the candidate found there or `None`.
///
/// The found corners are their own lattice; its handedness is fixed as in
/// [`order`], and every placement of it on the board (a turn by a multiple of 90°
/// that keeps the board's extent, then an offset) is tested against the image: the
/// corners a placement leaves out beyond the found lattice, extrapolated by the
/// lattice's homography, must lie outside the image or within `band` px of its
/// border (else they would have been found). Placements that are one another's
/// half-turn (the board is symmetric in that but for its colours, which do not
/// matter to calibration) count once; of the two, corner 0 nearest the image's
/// top-left wins, as in [`order`]. Exactly one placement left: the labelling;
/// otherwise the reason, in words.
pub(crate) fn order_partial(
    c: &[Candidate],
    grid: &HashMap<(i32, i32), usize>,
    cols: usize,
    rows: usize,
    size: (usize, usize),
    band: f64,
) -> Result<Vec<Option<usize>>, String> {
    let n = cols * rows;
    let found = grid.len();
    if found < (n / 2).max(4) {
        return Err(format!(
            "the largest corner lattice has {found} of its {n} corners (a partial board needs half)"
        ));
    }
    let i0 = grid.keys().map(|k| k.0).min().unwrap_or(0);
    let j0 = grid.keys().map(|k| k.1).min().unwrap_or(0);
    let ni = (grid.keys().map(|k| k.0).max().unwrap_or(0) - i0 + 1) as i64;
    let nj = (grid.keys().map(|k| k.1).max().unwrap_or(0) - j0 + 1) as i64;
    let get = |i: i64, j: i64| grid.get(&((i as i32) + i0, (j as i32) + j0)).copied();
    if ni < 2 || nj < 2 {
        return Err(format!(
            "the largest corner lattice ({ni}x{nj}) is one line"
        ));
    }
    let mut cross = 0.0;
    for ((i, j), &k) in grid.iter() {
        if let (Some(&a), Some(&b)) = (grid.get(&(i + 1, *j)), grid.get(&(*i, j + 1))) {
            let (u, v) = (sub(c[a].p, c[k].p), sub(c[b].p, c[k].p));
            cross += u[0] * v[1] - u[1] * v[0];
        }
    }
    let flip = cross < 0.0;
    // The found lattice in local coordinates (handedness fixed).
    let local = |i: i64, j: i64| if flip { get(i, nj - 1 - j) } else { get(i, j) };
    let (mut obj, mut img) = (Vec::new(), Vec::new());
    for i in 0..ni {
        for j in 0..nj {
            if let Some(k) = local(i, j) {
                obj.push([i as f64, j as f64]);
                img.push(c[k].p);
            }
        }
    }
    let Some(hm) = super::zhang::homography(&obj, &img) else {
        return Err("the found corners do not define a homography".into());
    };
    let project = |i: i64, j: i64| {
        let q = hm * nalgebra::Vector3::new(i as f64, j as f64, 1.0);
        [q.x / q.z, q.y / q.z]
    };
    let (w, h) = (size.0 as f64, size.1 as f64);
    let detectable = |p: [f64; 2]| p[0].min(p[1]).min(w - 1.0 - p[0]).min(h - 1.0 - p[1]) > band;
    // Board corner (cc, r) → local (i, j) under turn `rot` and offset (oc, or).
    let to_local = |rot: usize, oc: i64, or: i64, cc: i64, r: i64| {
        let (a, b) = (cc - oc, r - or);
        match rot {
            0 => (a, b),
            1 => (ni - 1 - b, a),
            2 => (ni - 1 - a, nj - 1 - b),
            _ => (b, nj - 1 - a),
        }
    };
    let (cols_i, rows_i) = (cols as i64, rows as i64);
    // Valid placements, keyed by the set of local positions they cover.
    let mut classes: Vec<(Vec<LatticePos>, Vec<Placement>)> = Vec::new();
    for rot in 0..4 {
        let (nc, nr) = if rot % 2 == 0 { (ni, nj) } else { (nj, ni) };
        if nc > cols_i || nr > rows_i {
            continue;
        }
        for oc in 0..=cols_i - nc {
            for or in 0..=rows_i - nr {
                let mut cover = Vec::with_capacity(n);
                let mut ok = true;
                for r in 0..rows_i {
                    for cc in 0..cols_i {
                        let (i, j) = to_local(rot, oc, or, cc, r);
                        let outside = i < 0 || j < 0 || i >= ni || j >= nj;
                        if outside && detectable(project(i, j)) {
                            ok = false;
                        }
                        cover.push((i, j));
                    }
                }
                if !ok {
                    continue;
                }
                cover.sort_unstable();
                match classes.iter_mut().find(|(cv, _)| *cv == cover) {
                    Some((_, ps)) => ps.push((rot, oc, or)),
                    None => classes.push((cover, vec![(rot, oc, or)])),
                }
            }
        }
    }
    match classes.len() {
        0 => {
            return Err(format!(
                "the largest corner lattice ({found} corners, {ni}x{nj}) does not fit a {cols}x{rows} board whose missing corners are outside the image"
            ));
        }
        1 => {}
        k => {
            return Err(format!(
                "partial board ambiguous: the {found} corners found fit the {cols}x{rows} board in {k} places with the rest outside the image"
            ));
        }
    }
    let mut best: Option<(f64, Vec<Option<usize>>)> = None;
    for &(rot, oc, or) in &classes[0].1 {
        let mut idx = Vec::with_capacity(n);
        for r in 0..rows_i {
            for cc in 0..cols_i {
                let (i, j) = to_local(rot, oc, or, cc, r);
                idx.push(local(i, j));
            }
        }
        let (i, j) = to_local(rot, oc, or, 0, 0);
        let p = project(i, j);
        let score = p[0] + p[1];
        if best.as_ref().is_none_or(|(s, _)| score < *s - 1e-9) {
            best = Some((score, idx));
        }
    }
    best.map(|(_, v)| v)
        .ok_or_else(|| "no placement of the partial board".into())
}

/// Orders a complete `ni × nj` lattice as a `cols × rows` board, row-major.
///
/// The order: corner `k = r·cols + c` has board coordinates `(c·S, r·S, 0)`; the
/// board's first axis (c) turned toward its second (r) is clockwise in the image
/// (x right, y down), so the board's +Z points away from the camera, as in OpenCV's
/// usual result; of the labellings that satisfy this (two for a non-square board,
/// four for a square one) the one whose first corner is nearest the image's top-left
/// (smallest u + v) is chosen. `None` if the lattice is not a full `cols × rows`
/// rectangle.
pub(crate) fn order(
    c: &[Candidate],
    grid: &HashMap<(i32, i32), usize>,
    cols: usize,
    rows: usize,
) -> Option<Vec<usize>> {
    let i0 = grid.keys().map(|k| k.0).min()?;
    let j0 = grid.keys().map(|k| k.1).min()?;
    let ni = (grid.keys().map(|k| k.0).max()? - i0 + 1) as usize;
    let nj = (grid.keys().map(|k| k.1).max()? - j0 + 1) as usize;
    if ni * nj != grid.len() || ni * nj != cols * rows {
        return None;
    }
    let at = |i: usize, j: usize| grid[&(i as i32 + i0, j as i32 + j0)];
    // Handedness from the summed cross products of adjacent steps.
    let mut cross = 0.0;
    for j in 0..nj - 1 {
        for i in 0..ni - 1 {
            let a = sub(c[at(i + 1, j)].p, c[at(i, j)].p);
            let b = sub(c[at(i, j + 1)].p, c[at(i, j)].p);
            cross += a[0] * b[1] - a[1] * b[0];
        }
    }
    let flip = cross < 0.0;
    let lab = |i: usize, j: usize| if flip { at(i, nj - 1 - j) } else { at(i, j) };
    let mut best: Option<(f64, Vec<usize>)> = None;
    for rot in 0..4 {
        let (nc, nr) = if rot % 2 == 0 { (ni, nj) } else { (nj, ni) };
        if nc != cols || nr != rows {
            continue;
        }
        let mut idx = Vec::with_capacity(cols * rows);
        for r in 0..rows {
            for cc in 0..cols {
                let (i, j) = match rot {
                    0 => (cc, r),
                    1 => (ni - 1 - r, cc),
                    2 => (ni - 1 - cc, nj - 1 - r),
                    _ => (r, nj - 1 - cc),
                };
                idx.push(lab(i, j));
            }
        }
        let p = c[idx[0]].p;
        let score = p[0] + p[1];
        if best.as_ref().is_none_or(|(s, _)| score < *s - 1e-9) {
            best = Some((score, idx));
        }
    }
    best.map(|(_, v)| v)
}
