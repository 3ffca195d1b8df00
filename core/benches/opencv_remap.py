#!/usr/bin/env python3
"""cv2.remap(INTER_LANCZOS4) with the same map as `cargo bench --bench resample`.

Run the Rust bench first (it writes $TMPDIR/irfront_remap_{mapx,mapy,src}.f32), then
`python3 core/benches/opencv_remap.py`. Times 1 and 2 threads (cv2.setNumThreads).
"""
import os
import tempfile
import time

import cv2
import numpy as np

W, H = 1649, 813
d = tempfile.gettempdir()
mx = np.fromfile(os.path.join(d, "irfront_remap_mapx.f32"), dtype="<f4").reshape(H, W)
my = np.fromfile(os.path.join(d, "irfront_remap_mapy.f32"), dtype="<f4").reshape(H, W)
src = np.fromfile(os.path.join(d, "irfront_remap_src.f32"), dtype="<f4").reshape(1024, 1024)

for threads in (1, 2):
    cv2.setNumThreads(threads)
    for name, interp in (("LANCZOS4", cv2.INTER_LANCZOS4), ("CUBIC", cv2.INTER_CUBIC)):
        cv2.remap(src, mx, my, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
        n = 20
        t = time.perf_counter()
        best = float("inf")
        for _ in range(n):
            c = time.thread_time()
            out = cv2.remap(src, mx, my, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
            best = min(best, time.thread_time() - c)
        ms = (time.perf_counter() - t) * 1e3 / n
        # thread_time is the calling thread's CPU: the 1-thread figure (with 2 threads
        # OpenCV's worker runs part of the rows elsewhere). The minimum over the calls is
        # the least-disturbed figure on a loaded machine, as in the Rust bench.
        print(f"cv2.remap {name} 1024² → {W}x{H}, {threads} thread(s): {ms:.2f} ms wall, {best * 1e3:.2f} ms min CPU of calling thread")
    # Maps converted to the fixed-point form OpenCV prefers (its fastest path).
    m1, m2 = cv2.convertMaps(mx, my, cv2.CV_16SC2)
    n = 10
    t = time.perf_counter()
    for _ in range(n):
        cv2.remap(src, m1, m2, cv2.INTER_LANCZOS4)
    ms = (time.perf_counter() - t) * 1e3 / n
    print(f"cv2.remap LANCZOS4 (CV_16SC2 fixed-point maps), {threads} thread(s): {ms:.2f} ms")
