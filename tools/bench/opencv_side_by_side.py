#!/usr/bin/env python3
"""OpenCV side of `irfront-bench`: times the OpenCV equivalents of our kernels on the
very inputs our kernels ran on, and prints one JSON object on stdout.

Usage: opencv_side_by_side.py DIR   (DIR as written by irfront-bench: meta.json,
temp_K.npy, var_K.npy, raw_K.npy, map_K.npy, corners_K.npy, true_corners_K.npy,
camera_matrix.npy, dist.npy, object_points.npy).

Every kernel is called once untimed (warm-up), then `samples` times cycling over the
frames; each call is timed with time.perf_counter() (wall time), at every thread count
set with cv2.setNumThreads(T).
"""

import json
import os
import sys
import time

import cv2
import numpy as np


def load(d, name):
    return np.load(os.path.join(d, name))


def fiducials_cv(temp, area_range):
    """threshold + findContours + approxPolyDP + cornerSubPix on an 8-bit image.

    The °C image is scaled to 8 bits (min..max) inside the timed call. One Otsu
    level separates the sky from the wall; a second Otsu level over the pixels above
    it separates the fiducials from the wall. Both polarities of that mask are
    searched (fiducials may be brighter or darker than the wall)."""
    t8 = cv2.normalize(temp, None, 0, 255, cv2.NORM_MINMAX, cv2.CV_8U)
    o1, _ = cv2.threshold(t8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    upper = t8[t8 > o1].reshape(-1, 1)
    level = o1
    if upper.size > 0:
        level, _ = cv2.threshold(upper, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    _, bw = cv2.threshold(t8, level, 255, cv2.THRESH_BINARY)
    quads = []
    for img in (bw, cv2.bitwise_not(bw)):
        contours, _ = cv2.findContours(img, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
        for c in contours:
            a = cv2.contourArea(c)
            if a < area_range[0] or a > area_range[1]:
                continue
            approx = cv2.approxPolyDP(c, 0.04 * cv2.arcLength(c, True), True)
            if len(approx) == 4 and cv2.isContourConvex(approx):
                quads.append(approx.reshape(4, 2).astype(np.float32))
    if not quads:
        return np.zeros((0, 2), np.float32)
    pts = np.ascontiguousarray(np.concatenate(quads)).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.001)
    pts = cv2.cornerSubPix(t8, pts, (5, 5), (-1, -1), crit)
    return pts.reshape(-1, 2)


def quad_area(c):
    x, y = c[:, 0], c[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))


def corner_rms(found, truth, gate=3.0):
    """RMS distance of each true corner to its nearest detected corner (within gate)."""
    d2 = []
    for t in truth:
        if not np.all(np.isfinite(t)) or len(found) == 0:
            continue
        e = np.min(np.sum((found - t) ** 2, axis=1))
        if e <= gate * gate:
            d2.append(e)
    return d2


def main():
    d = sys.argv[1]
    with open(os.path.join(d, "meta.json")) as f:
        meta = json.load(f)
    n = meta["frames"]
    samples = max(1, int(meta["samples"]))
    temps = [load(d, f"temp_{k}.npy") for k in range(n)]
    vars_ = [load(d, f"var_{k}.npy") for k in range(n)]
    raws = [load(d, f"raw_{k}.npy") for k in range(n)]
    # 14-bit counts → 8 bits (equalizeHist takes 8-bit only); done outside the timing.
    raw8 = [np.clip(r >> 6, 0, 255).astype(np.uint8) for r in raws]
    maps = []
    for k in range(n):
        m = load(d, f"map_{k}.npy")
        # Invalid cells are NaN; send them far outside so BORDER_CONSTANT applies.
        m = np.nan_to_num(m, nan=-1.0e4)
        maps.append((np.ascontiguousarray(m[:, :, 0]), np.ascontiguousarray(m[:, :, 1])))
    corners = [load(d, f"corners_{k}.npy") for k in range(n)]
    truth = [load(d, f"true_corners_{k}.npy") for k in range(n)]
    K = load(d, "camera_matrix.npy")
    dist = load(d, "dist.npy")
    obj = load(d, "object_points.npy")
    areas = [quad_area(t[4 * q : 4 * q + 4]) for t in truth for q in range(3)]
    areas = [a for a in areas if np.isfinite(a)]
    area_range = (0.4 * min(areas), 2.5 * max(areas)) if areas else (50.0, 1e5)

    rep = cv2.BORDER_REPLICATE
    kernels = {
        "gauss_s2": lambda k: cv2.GaussianBlur(temps[k], (0, 0), 2.0, borderType=rep),
        "gauss_s8": lambda k: cv2.GaussianBlur(temps[k], (0, 0), 8.0, borderType=rep),
        "gauss_s24": lambda k: cv2.GaussianBlur(temps[k], (0, 0), 24.0, borderType=rep),
        "median3": lambda k: cv2.medianBlur(temps[k], 3),
        "median5": lambda k: cv2.medianBlur(temps[k], 5),
        "sobel": lambda k: (
            cv2.Sobel(temps[k], cv2.CV_32F, 1, 0, ksize=3, borderType=rep),
            cv2.Sobel(temps[k], cv2.CV_32F, 0, 1, ksize=3, borderType=rep),
        ),
        "equalize_hist_8u": lambda k: cv2.equalizeHist(raw8[k]),
        "remap_lanczos4": lambda k: cv2.remap(
            vars_[k], maps[k][0], maps[k][1], cv2.INTER_LANCZOS4,
            borderMode=cv2.BORDER_CONSTANT, borderValue=float("nan"),
        ),
        "solvepnp_iterative": lambda k: cv2.solvePnP(
            obj, corners[k].reshape(-1, 1, 2), K, dist, flags=cv2.SOLVEPNP_ITERATIVE
        ),
        "fiducial_contours": lambda k: fiducials_cv(temps[k], area_range),
    }
    have_pnp = [k for k in range(n) if np.all(np.isfinite(corners[k]))]
    timings = {}
    for t in meta["threads"]:
        cv2.setNumThreads(int(t))
        per = {}
        for name, fn in kernels.items():
            frames = have_pnp if name == "solvepnp_iterative" else list(range(n))
            if not frames:
                continue
            fn(frames[0])
            ms = []
            for s in range(samples):
                k = frames[s % len(frames)]
                t0 = time.perf_counter()
                fn(k)
                ms.append((time.perf_counter() - t0) * 1e3)
            per[name] = ms
        timings[str(t)] = per

    # Accuracy of the OpenCV fiducial detection (same frames, vs the simulator truth).
    d2, found_total, matched = [], 0, 0
    for k in range(n):
        f = fiducials_cv(temps[k], area_range)
        found_total += len(f)
        e = corner_rms(f, truth[k])
        matched += len(e)
        d2 += e
    acc = {
        "fiducial_corner_rms_px": float(np.sqrt(np.mean(d2))) if d2 else None,
        "fiducial_corners_matched": f"{matched}/{12 * n} (nearest within 3 px; {found_total} corners found)",
    }
    notes = {
        "equalize_hist_8u": "cv2.equalizeHist on the raw frame >> 6 (8-bit); ours runs on f32 / u16",
        "fiducial_contours": "includes the f32→8-bit normalize; area gate from the true corners; two nested Otsu levels, both polarities of the mask",
        "solvepnp_iterative": "on our 12 identified corners, no initial guess; ours also identifies the fiducials",
        "remap_lanczos4": "NaN map cells → -1e4 before timing; a=4 (ours: rig lanczos_a)",
    }
    print(json.dumps({"version": cv2.__version__, "timings": timings, "accuracy": acc, "notes": notes}))


if __name__ == "__main__":
    main()
