#!/usr/bin/env python3
"""The method of Crawford et al. (2015) chained from OpenCV primitives, end to end on a
FORMAT.md bundle: the reference `irfront-bench --replay` sets against `irfront replay`.

Usage: opencv_chain.py BUNDLE --frames 4,16 --threads 1,2

Per frame (timed): read the 16-bit PGM (cv2.imread), two-point non-uniformity
correction, bad-pixel replacement by a 5x5 median, counts -> degC by a 65 536-entry
table, sigma-24 GaussianBlur low-pass (variation = T - low-pass), a 16-threshold
findContours fiducial search (approxPolyDP 4-gons, cornerSubPix), association of the
found corners with the model's by the previous pose, solvePnP (iterative, previous
pose as the guess), a coarse projectPoints map (every 8th grid cell) upsampled to the
grid by cv2.resize, remap Lanczos-4 onto the grid, float histogram equalisation by
ranks (numpy argsort), medianBlur 5, GaussianBlur (the rig's front low-pass), Sobel
dx/dy, projection of the gradient on the characteristic angles, per-row argmax ->
front x/c.

Untimed set-up (cancelled by the difference anyway): parsing rig.toml, frames.csv and
plates.csv, the NUC gain/offset and bad-pixel map from the coldest and warmest plates,
the counts -> degC table from all plates, and the pose lock: the first frame's pose
guess is the simulator's truth.json pose (our pipeline finds it by a full search).

Each run length N processes the first N frames of frames.csv in a fresh pass; the wall
time of the pass (time.perf_counter) is reported per N and thread count
(cv2.setNumThreads); with --repeats R the fastest of R passes. Prints one JSON object on stdout:
{"version", "numpy", "runs": {T: {N: ms}}, "posed": fraction of frames,
"fronts_decided": fraction of rows, "median_front_xc": median front x/c of the last run}.
"""

import argparse
import csv
import json
import math
import os
import sys
import time

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib

import cv2
import numpy as np

COARSE = 8  # grid cells between projectPoints samples
THRESHOLDS = 16


def read_pgm(path):
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise SystemExit(f"cannot read {path}")
    return img


class Setup:
    """Everything computed once per bundle (untimed)."""

    def __init__(self, bundle):
        self.bundle = bundle
        with open(os.path.join(bundle, "rig.toml"), "rb") as f:
            rig = tomllib.load(f)
        cam = rig["camera"]
        self.K = np.array(
            [[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1]], np.float64
        )
        self.dist = np.array(cam["dist"], np.float64).reshape(1, -1)
        self.obj = np.array(
            [c for fid in rig["fiducial"] for c in fid["corners_mm"]], np.float64
        ).reshape(-1, 3)
        g = rig["grid"]
        pitch = g["pitch_mm"]
        gw = int(round((g["x_max_mm"] - g["x_min_mm"]) / pitch)) + 1
        gh = int(round((g["z_max_mm"] - g["z_min_mm"]) / pitch)) + 1
        self.grid = (gw, gh)
        proc = rig.get("processing", {})
        self.lowpass_sigma = float(proc.get("lowpass_sigma_px", 24.0))
        self.front_sigma = float(proc.get("front_lowpass_mm", 2.0)) / pitch
        model = rig["model"]
        xs = g["x_min_mm"] + pitch * np.arange(gw)
        self.xc = (xs - model["le_x0_mm"]) / model["chord_mm"]  # le_dxdz ignored
        angles = rig.get("detection", {}).get("angles_deg", [10.0, -10.0])
        self.angles = [math.radians(a) for a in angles]
        # Coarse grid points on the plane Y = 0 (the optional surface table is ignored).
        cj = np.arange(0, gw + COARSE - 1, COARSE).clip(max=gw - 1)
        ci = np.arange(0, gh + COARSE - 1, COARSE).clip(max=gh - 1)
        jj, ii = np.meshgrid(cj, ci)
        self.coarse_shape = jj.shape
        X = g["x_min_mm"] + pitch * jj
        Z = g["z_max_mm"] - pitch * ii
        self.coarse_pts = np.stack([X, np.zeros_like(X), Z], -1).reshape(-1, 3)

        with open(os.path.join(bundle, "frames.csv")) as f:
            self.frames = [r["file"] for r in csv.DictReader(f)]
        self.nuc(bundle)
        self.first_pose = self.truth_pose(bundle)
        proj, _ = cv2.projectPoints(self.obj, *self.first_pose, self.K, self.dist)
        proj = proj.reshape(-1, 2)
        areas = [quad_area(proj[4 * q : 4 * q + 4]) for q in range(len(proj) // 4)]
        self.area_range = (0.4 * min(areas), 2.5 * max(areas))
        self.wide_gate = 0.02 * float(cam["fx"])  # px; 0.75 deg of rotation is 0.013 fx

    def nuc(self, bundle):
        plates = {}
        with open(os.path.join(bundle, "calibration", "plates.csv")) as f:
            for r in csv.DictReader(f):
                plates.setdefault(float(r["temp_c"]), []).append(r["file"])
        temps = sorted(plates)
        stacks = {
            t: np.stack([read_pgm(os.path.join(bundle, p)).astype(np.float32) for p in plates[t]])
            for t in temps
        }
        cold, hot = stacks[temps[0]].mean(0), stacks[temps[-1]].mean(0)
        span = hot - cold
        med = float(np.median(span))
        noise = np.maximum(stacks[temps[0]].std(0), stacks[temps[-1]].std(0))
        self.bad = (
            (np.abs(span - med) > 0.3 * abs(med))
            | (noise > 5.0 * float(np.median(noise)) + 1e-3)
        )
        span = np.where(self.bad | (np.abs(span) < 1e-3), med, span)
        self.gain = (med / span).astype(np.float32)
        self.cold = cold.astype(np.float32)
        self.cold_mean = np.float32(np.median(cold))
        # counts -> degC: quadratic through every plate's mean corrected counts.
        c = [
            float(np.median(self.correct(stacks[t].mean(0))))
            for t in temps
        ]
        coef = np.polyfit(c, temps, 2 if len(temps) > 2 else 1)
        self.lut = np.polyval(coef, np.arange(65536, dtype=np.float64)).astype(np.float32)

    def correct(self, raw):
        return (raw.astype(np.float32) - self.cold) * self.gain + self.cold_mean

    def truth_pose(self, bundle):
        with open(os.path.join(bundle, "truth.json")) as f:
            t = json.load(f)["frames"][0]
        return (
            np.array(t["rvec"], np.float64).reshape(3, 1),
            np.array(t["t"], np.float64).reshape(3, 1),
        )


def quad_area(c):
    x, y = c[:, 0], c[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))


def fiducial_corners(temp, area_range):
    """16-threshold findContours search for convex 4-gons; cornerSubPix on their
    corners; returns the quads, (Q, 4, 2)."""
    t8 = cv2.normalize(temp, None, 0, 255, cv2.NORM_MINMAX, cv2.CV_8U)
    quads = []
    for level in np.linspace(16, 240, THRESHOLDS):
        _, bw = cv2.threshold(t8, float(level), 255, cv2.THRESH_BINARY)
        contours, _ = cv2.findContours(bw, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
        for c in contours:
            a = cv2.contourArea(c)
            if a < area_range[0] or a > area_range[1]:
                continue
            approx = cv2.approxPolyDP(c, 0.04 * cv2.arcLength(c, True), True)
            if len(approx) == 4 and cv2.isContourConvex(approx):
                quads.append(approx.reshape(4, 2).astype(np.float32))
    if not quads:
        return np.zeros((0, 4, 2), np.float32)
    pts = np.ascontiguousarray(np.concatenate(quads)).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.001)
    pts = cv2.cornerSubPix(t8, pts, (5, 5), (-1, -1), crit)
    return pts.reshape(-1, 4, 2)


def process(s, raw, pose):
    """One frame through the chain; returns (pose, front x/c per row or None)."""
    corr = s.correct(raw)
    med = cv2.medianBlur(corr, 5)
    corr[s.bad] = med[s.bad]
    temp = s.lut[np.clip(corr, 0, 65535).astype(np.uint16)]
    low = cv2.GaussianBlur(temp, (0, 0), s.lowpass_sigma, borderType=cv2.BORDER_REPLICATE)
    var = temp - low

    quads = fiducial_corners(temp, s.area_range)
    proj, _ = cv2.projectPoints(s.obj, *pose, s.K, s.dist)
    proj = proj.reshape(-1, 4, 2)
    if len(quads) == 0:
        return pose, None
    # Identification by the previous pose: each fiducial takes the found quad whose
    # centroid is nearest its projected centroid (vibration moves the image by tens of
    # px, more than a fiducial's size on a small sensor), then each corner the nearest
    # of that quad's corners after removing the centroid offset.
    qc = quads.mean(1)
    obj_idx, img = [], []
    for f in range(len(proj)):
        pc = proj[f].mean(0)
        d = ((qc - pc) ** 2).sum(-1)
        q = int(d.argmin())
        if d[q] > s.wide_gate**2:
            continue
        shifted = proj[f] + (qc[q] - pc)
        for c in range(4):
            e = ((quads[q] - shifted[c]) ** 2).sum(-1)
            if e.min() < 25.0:
                obj_idx.append(4 * f + c)
                img.append(quads[q][int(e.argmin())])
    if len(img) < 6:
        return pose, None
    img_pts = np.array(img, np.float64).reshape(-1, 1, 2)
    good, rvec, tvec = cv2.solvePnP(
        s.obj[obj_idx], img_pts, s.K, s.dist, pose[0].copy(), pose[1].copy(),
        useExtrinsicGuess=True, flags=cv2.SOLVEPNP_ITERATIVE,
    )
    if not good:
        return pose, None
    pose = (rvec, tvec)

    uv, _ = cv2.projectPoints(s.coarse_pts, rvec, tvec, s.K, s.dist)
    uv = uv.reshape(*s.coarse_shape, 2).astype(np.float32)
    gw, gh = s.grid
    cw, ch = s.coarse_shape[1], s.coarse_shape[0]
    # Coarse samples sit at every COARSE-th cell: upsample to the (padded) grid, crop.
    full = cv2.resize(uv, ((cw - 1) * COARSE + 1, (ch - 1) * COARSE + 1), interpolation=cv2.INTER_LINEAR)
    mx = np.ascontiguousarray(full[:gh, :gw, 0])
    my = np.ascontiguousarray(full[:gh, :gw, 1])
    g = cv2.remap(var, mx, my, cv2.INTER_LANCZOS4, borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"))

    valid = np.isfinite(g)
    v = g[valid]
    eq = np.full(g.shape, 0.5, np.float32)
    if v.size:
        ranks = np.empty(v.size, np.float32)
        ranks[np.argsort(v, kind="stable")] = np.arange(v.size, dtype=np.float32) / v.size
        eq[valid] = ranks
    eq = cv2.medianBlur(eq, 5)
    eq = cv2.GaussianBlur(eq, (0, 0), s.front_sigma, borderType=cv2.BORDER_REPLICATE)
    gx = cv2.Sobel(eq, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(eq, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    # Laminar (bright) -> turbulent (dark) downstream: the front is the strongest
    # negative gradient along the characteristic directions (+x toward +z = -row).
    score = None
    for a in s.angles:
        p = -(gx * math.cos(a) - gy * math.sin(a))
        score = p if score is None else np.maximum(score, p)
    score[~valid] = -np.inf
    col = score.argmax(1)
    xc = np.where(np.isfinite(score.max(1)), s.xc[col], np.nan)
    return pose, xc


def run(s, n):
    pose = s.first_pose
    posed = decided = rows = 0
    xcs = []
    t0 = time.perf_counter()
    for k in range(n):
        raw = read_pgm(os.path.join(s.bundle, s.frames[k]))
        pose, xc = process(s, raw, pose)
        if xc is not None:
            posed += 1
            decided += int(np.isfinite(xc).sum())
            rows += xc.size
            xcs.append(xc)
    ms = (time.perf_counter() - t0) * 1e3
    med = float(np.nanmedian(np.concatenate(xcs))) if xcs else None
    return ms, posed / max(n, 1), decided / max(rows, 1), med


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bundle")
    ap.add_argument("--frames", default="4,16", help="run lengths, comma-separated")
    ap.add_argument("--threads", default="1,2", help="cv2.setNumThreads values")
    ap.add_argument("--repeats", type=int, default=1, help="runs per length; the fastest is kept")
    a = ap.parse_args()
    lengths = [int(x) for x in a.frames.split(",")]
    threads = [int(x) for x in a.threads.split(",")]
    s = Setup(a.bundle)
    if max(lengths) > len(s.frames):
        raise SystemExit(f"run length {max(lengths)} > {len(s.frames)} frames in the bundle")
    runs, posed, decided, med = {}, 1.0, 1.0, None
    for t in threads:
        cv2.setNumThreads(t)
        run(s, 1)  # warm-up: OpenCV's and numpy's first-call costs
        per = {}
        for n in lengths:
            ms = math.inf
            for _ in range(max(1, a.repeats)):
                m, p, d, med = run(s, n)
                ms = min(ms, m)
            per[str(n)] = ms
            posed, decided = min(posed, p), min(decided, d)
        runs[str(t)] = per
    print(json.dumps({
        "version": cv2.__version__,
        "numpy": np.__version__,
        "runs": runs,
        "posed": posed,
        "fronts_decided": decided,
        "median_front_xc": med,
    }))


if __name__ == "__main__":
    sys.exit(main())
