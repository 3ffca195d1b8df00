#!/usr/bin/env python3
"""OpenCV's own chessboard calibration of a simulated set (issue 12's peer test).

Usage: opencv_calibrate.py DIR COLS ROWS SQUARE_MM

Reads DIR/view_*.pgm (16-bit PGM, sorted by name) and DIR/truth.json (the true
corners per view, null where outside the image), and does what a careful OpenCV user
does: a percentile stretch to 8 bit, cv2.findChessboardCorners (adaptive threshold,
normalise) falling back to cv2.findChessboardCornersSB, cv2.cornerSubPix on the raw
counts as float32 (winSize 5x5, no zero zone, 100 iterations / eps 1e-4; for SB
corners too), then cv2.calibrateCamera(..., flags=cv2.CALIB_RATIONAL_MODEL) (as
cv2.calibrateCameraExtended, for the standard deviations) on every
board found (criteria 1000 iterations / eps 1e-15, so OpenCV is not stopped early).

Prints one JSON object: per view `found`, `detector`, `corner_rms_px` (vs the truth,
nearest-neighbour matched); overall `corner_rms_px`, `rms_px`, `K` (fx, fy, cx, cy),
`dist` (8), `per_view_rms_px`, `views_used` (indices, after the second pass),
`K_sigma` (OpenCV's standard deviations of fx, fy, cx, cy from
cv2.calibrateCameraExtended, which is calibrateCamera with them).
Needs: pip install opencv-python-headless numpy
"""
import glob
import json
import os
import sys

import cv2
import numpy as np


def read_pgm16(path):
    img = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16:
        raise SystemExit(f"{path}: not a 16-bit PGM")
    return img


def to8(img):
    lo, hi = np.percentile(img, [0.5, 99.5])
    return np.clip((img.astype(np.float64) - lo) * 255.0 / max(hi - lo, 1.0), 0, 255).astype(np.uint8)


def main():
    d, cols, rows, square = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
    truth = json.load(open(os.path.join(d, "truth.json")))
    paths = sorted(glob.glob(os.path.join(d, "view_*.pgm")))
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    crit_sub = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    views, objs, imgs, used = [], [], [], []
    size = None
    sq_all, n_all = 0.0, 0
    for k, p in enumerate(paths):
        raw = read_pgm16(p)
        size = (raw.shape[1], raw.shape[0])
        img8 = to8(raw)
        flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
        ok, c = cv2.findChessboardCorners(img8, (cols, rows), flags=flags)
        det = "classic"
        if not ok:
            ok, c = cv2.findChessboardCornersSB(img8, (cols, rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
            det = "sb"
        v = {"file": os.path.basename(p), "found": bool(ok), "detector": det if ok else None}
        if ok:
            c = cv2.cornerSubPix(raw.astype(np.float32), c.astype(np.float32), (5, 5), (-1, -1), crit_sub)
            t = np.array([q for q in truth["views"][k]["corners"] if q is not None])
            pts = c.reshape(-1, 2)
            e2 = ((pts[:, None, :] - t[None, :, :]) ** 2).sum(-1).min(1)
            v["corner_rms_px"] = float(np.sqrt(e2.mean()))
            sq_all += float(e2.sum())
            n_all += len(e2)
            objs.append(obj)
            imgs.append(c)
            used.append(k)
        views.append(v)
    out = {"views": views, "views_used": used,
           "corner_rms_px": (sq_all / n_all) ** 0.5 if n_all else None}
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 1000, 1e-15)

    def calibrate(objs, imgs):
        rms, K, dist, rvecs, tvecs, sd_intr, _, _ = cv2.calibrateCameraExtended(
            objs, imgs, size, None, None, flags=cv2.CALIB_RATIONAL_MODEL, criteria=crit)
        per_view = []
        for o, i, r, t in zip(objs, imgs, rvecs, tvecs):
            pr, _ = cv2.projectPoints(o, r, t, K, dist)
            per_view.append(float(np.sqrt(((pr.reshape(-1, 2) - i.reshape(-1, 2)) ** 2).sum(1).mean())))
        return rms, K, dist, per_view, sd_intr.ravel()

    if len(imgs) >= 3:
        rms, K, dist, per_view, sd = calibrate(objs, imgs)
        # The careful user's second pass: drop views whose RMS is over 3x the
        # median (a corner that cornerSubPix walked off), calibrate again.
        med = float(np.median(per_view))
        keep = [j for j, e in enumerate(per_view) if e <= 3.0 * med]
        if 3 <= len(keep) < len(per_view):
            out["dropped_views"] = [used[j] for j in range(len(used)) if j not in keep]
            objs, imgs, used = [objs[j] for j in keep], [imgs[j] for j in keep], [used[j] for j in keep]
            out["views_used"] = used
            out["corner_rms_px"] = float(np.sqrt(np.mean(
                [views[k]["corner_rms_px"] ** 2 for k in used])))
            rms, K, dist, per_view, sd = calibrate(objs, imgs)
        d8 = list(dist.ravel()[:8]) + [0.0] * max(0, 8 - dist.size)
        out.update({"rms_px": float(rms), "K": [K[0, 0], K[1, 1], K[0, 2], K[1, 2]],
                    "dist": [float(x) for x in d8], "per_view_rms_px": per_view,
                    "K_sigma": [float(x) for x in sd[:4]]})
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main()
