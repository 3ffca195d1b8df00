#!/usr/bin/env python3
"""OpenCV side-by-side for core/benches/kernels.rs: same sizes (1024² float32), same
borders (replicate), ms per call (best of runs) on 1 and 2 threads.

    python3 core/benches/opencv_kernels.py

equalizeHist only exists for 8-bit images in OpenCV; it is timed on uint8 (a cheaper
problem than the f32 full-precision equalisation it is compared with).
"""
import time

import cv2
import numpy as np

N = 1024


def best_ms(f, min_runs=5, budget_s=0.4):
    f()
    best = float("inf")
    t0 = time.perf_counter()
    runs = 0
    while runs < min_runs or (time.perf_counter() - t0 < budget_s and runs < 200):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
        runs += 1
    return best * 1e3


def main():
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:N, 0:N].astype(np.float32)
    img = (20 + 5 * np.sin(x * 0.01) * np.cos(y * 0.013) + rng.random((N, N))).astype(np.float32)
    u8 = cv2.normalize(img, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    rep = cv2.BORDER_REPLICATE
    cases = [
        (f"GaussianBlur sigma {s}", lambda s=s: cv2.GaussianBlur(img, (0, 0), s, borderType=rep))
        for s in (2, 8, 24)
    ] + [
        ("medianBlur 3x3", lambda: cv2.medianBlur(img, 3)),
        ("medianBlur 5x5", lambda: cv2.medianBlur(img, 5)),
        ("Sobel dx+dy", lambda: (cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, scale=0.125, borderType=rep),
                                 cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, scale=0.125, borderType=rep))),
        ("equalizeHist (u8)", lambda: cv2.equalizeHist(u8)),
    ]
    print(f"OpenCV {cv2.__version__}, {N}x{N} float32, ms per call (best of runs)")
    print(f"{'kernel':<28} {'1T':>9} {'2T':>9}")
    for name, f in cases:
        res = []
        for nt in (1, 2):
            cv2.setNumThreads(nt)
            res.append(best_ms(f))
        print(f"{name:<28} {res[0]:9.3f} {res[1]:9.3f}")


if __name__ == "__main__":
    main()
