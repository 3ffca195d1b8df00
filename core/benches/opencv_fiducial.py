#!/usr/bin/env python3
"""OpenCV equivalent of irfront's fiducial detector, for a side-by-side with
`cargo bench -p irfront-core --bench fiducial` on the very same synthetic 1024² frame.

Run the Rust bench first: it writes /tmp/irfront_fiducial_1024.f32 (raw little-endian
float32, row-major, deg C) and .json (size, true corners, detector settings). Then:

    python3 core/benches/opencv_fiducial.py [/tmp/irfront_fiducial_1024]

Pipeline (same settings as the Rust detector): high-pass (image minus three box passes
approximating a Gaussian of the same sigma), 3x3 median, sigma=1 Gaussian; at the same threshold levels: threshold ->
findContours(RETR_EXTERNAL) -> approxPolyDP -> 4 vertices and convex -> merge by
centroid -> cornerSubPix on the filtered image. "Tracked" runs the same on 108x108
windows around the previous corners (mean high-pass, as irfront does in windows).
"""
import json
import sys
import time

import cv2
import numpy as np


def filtered(img, sigma_hp, sigma_s, mean_hp=False):
    if mean_hp:
        hp = img - img.mean()
    else:
        # Three box passes of the radius irfront's BoxBlur3 uses (a Gaussian of this
        # sigma in cv2.GaussianBlur takes ~3 s on 1024², so it would not be a fair match).
        target = sigma_hp ** 2 / 3.0
        r = max(1, round((-1.0 + (1.0 + 12.0 * target) ** 0.5) / 2.0))
        lp = img
        for _ in range(3):
            lp = cv2.blur(lp, (2 * r + 1, 2 * r + 1), borderType=cv2.BORDER_REPLICATE)
        hp = img - lp
    m = cv2.medianBlur(hp.astype(np.float32), 3)
    return cv2.GaussianBlur(m, (0, 0), sigma_s, borderType=cv2.BORDER_REPLICATE)


def detect(f, cfg, offset=(0.0, 0.0)):
    peak = float(f.max())
    lo, hi = cfg["level_range"]
    n = cfg["n_levels"]
    quads = []
    for i in range(n):
        level = peak * (lo + (hi - lo) * i / (n - 1))
        binary = (f > level).astype(np.uint8)
        contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        for c in contours:
            if len(c) < 40 or len(c) > 2000:
                continue
            eps = max(1.5, cfg["rdp_frac"] * len(c))
            p = cv2.approxPolyDP(c, eps, True)
            if len(p) != 4 or not cv2.isContourConvex(p):
                continue
            area = cv2.contourArea(p)
            if area < 100 or area > 40000:
                continue
            q = p.reshape(4, 2).astype(np.float32)
            cen = q.mean(axis=0)
            if any(np.hypot(*(cen - e.mean(axis=0))) < 10 for e in quads):
                continue
            quads.append(q)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.001)
    out = []
    for q in quads:
        pts = q.reshape(-1, 1, 2).copy()
        cv2.cornerSubPix(f, pts, (5, 5), (-1, -1), crit)
        out.append(pts.reshape(4, 2).astype(np.float64) + np.array(offset))
    return out


def corner_rms(found, truth):
    errs = []
    for t in truth:
        t = np.array(t)
        c = t.mean(axis=0)
        cand = [q for q in found if np.hypot(*(q.mean(axis=0) - c)) < 10]
        if not cand:
            continue
        q = cand[0]
        best = min(
            np.mean(np.sum((np.roll(q, -s, axis=0) - t) ** 2, axis=1)) for s in range(4)
        )
        errs.append(best)
    return len(errs), float(np.sqrt(np.mean(errs))) if errs else float("nan")


def timed(fn, runs):
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        r = fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return r, ts[0], ts[len(ts) // 2]


def main():
    base = sys.argv[1] if len(sys.argv) > 1 else "/tmp/irfront_fiducial_1024"
    cfg = json.load(open(base + ".json"))
    w, h = cfg["width"], cfg["height"]
    img = np.fromfile(base + ".f32", dtype="<f4").reshape(h, w)
    truth = cfg["corners"]

    def full():
        f = filtered(img, cfg["highpass_sigma_px"], cfg["smooth_sigma_px"])
        return detect(f, cfg)

    found, fmin, fmed = timed(full, 5)
    n, rms = corner_rms(found, truth)
    print(f"opencv {cv2.__version__} 1024²: full search    min {fmin*1e3:8.3f} ms median {fmed*1e3:8.3f} ms"
          f"  ({n}/3 found, corner RMS {rms:.4f} px, {len(found)} candidates)")

    s = 108

    def tracked():
        out = []
        for q in found:
            c = q.mean(axis=0)
            u0 = int(np.clip(round(c[0] - s / 2), 0, w - s))
            v0 = int(np.clip(round(c[1] - s / 2), 0, h - s))
            win = np.ascontiguousarray(img[v0:v0 + s, u0:u0 + s])
            f = filtered(win, cfg["highpass_sigma_px"], cfg["smooth_sigma_px"], mean_hp=True)
            out += detect(f, cfg, (u0, v0))
        return out

    tfound, tmin, tmed = timed(tracked, 30)
    n, rms = corner_rms(tfound, truth)
    print(f"opencv {cv2.__version__} 1024²: tracked        min {tmin*1e3:8.3f} ms median {tmed*1e3:8.3f} ms"
          f"  ({n}/3 found, corner RMS {rms:.4f} px)")


if __name__ == "__main__":
    main()
