#!/usr/bin/env python3
"""Side-by-side for core/benches/pose.rs: times cv2.solvePnP(SOLVEPNP_ITERATIVE) on the
same 12 fiducial corners (core/tests/fixtures/pnp.json). Note that OpenCV is handed the
correspondences already identified, while the Rust bench also identifies them.

Run: python3 core/benches/opencv_pose.py   (pip install opencv-python-headless numpy)
"""
import json
import os
import time

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPS = 300


def main():
    with open(os.path.join(HERE, "..", "tests", "fixtures", "pnp.json")) as f:
        cases = json.load(f)["cases"]
    cpu = {}
    times = {"ITERATIVE": [], "ITERATIVE+guess(LM only)": [], "SQPNP": [], "IPPE": []}
    for c in cases:
        cam = c["camera"]
        K = np.array([[cam["fx"], 0, cam["cx"]], [0, cam["fy"], cam["cy"]], [0, 0, 1.0]])
        D = np.array(cam["dist"])
        obj = np.array(c["fiducials"], dtype=np.float64).reshape(12, 3)
        img = np.array(c["image_points"], dtype=np.float64)
        r0 = np.array(c["cv2_rvec"]) + 0.01
        t0 = np.array(c["cv2_tvec"]) + 5.0
        for name, call in (
            ("ITERATIVE", lambda: cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_ITERATIVE)),
            ("ITERATIVE+guess(LM only)", lambda: cv2.solvePnP(
                obj, img, K, D, r0.copy(), t0.copy(), True, flags=cv2.SOLVEPNP_ITERATIVE)),
            ("SQPNP", lambda: cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_SQPNP)),
            ("IPPE", lambda: cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_IPPE)),
        ):
            if name == "IPPE" and c["name"] != "flight":
                continue  # IPPE needs exactly coplanar points
            call()
            t = time.perf_counter()
            c0 = time.process_time()
            for _ in range(REPS):
                call()
            times[name].append((time.perf_counter() - t) / REPS * 1e6)
            cpu[name] = cpu.get(name, 0.0) + (time.process_time() - c0) / REPS * 1e6
    print(f"OpenCV {cv2.__version__}, threads {cv2.getNumThreads()}")
    for name, us in times.items():
        us = sorted(us)
        print(f"cv2.solvePnP {name}: median {us[len(us) // 2]:.1f} us, max {us[-1]:.1f} us over "
              f"{len(us)} cases; mean CPU time {cpu[name] / len(us):.1f} us")


if __name__ == "__main__":
    main()
