#!/usr/bin/env python3
"""Independent steepest-descent reading of a front on an image already on the model.

Usage: steepest_descent.py IMAGE MAP.csv R0 R1 SIGMA_PX

Reads IMAGE with OpenCV (first channel of a colour image whose channels are equal, as
the InfraDet-LTT image), Gaussian-blurs it by SIGMA_PX (cv2.GaussianBlur), and per row
R0..R1-1 takes the steepest grey-level drop between neighbouring columns inside the
map's knots (the drop between columns j and j+1 sits at j + 0.5). Prints JSON:
{"rows": [...], "x_px": [...], "xc": [...], "median_xc": m} with x/c through the map,
piecewise linear (numpy.interp). Used by firmware-app/tests/detect.rs as the
reference reading of the real image.
"""
import json
import math
import sys

import cv2
import numpy as np


def main():
    image, map_csv, r0, r1, sigma = sys.argv[1:6]
    r0, r1, sigma = int(r0), int(r1), float(sigma)
    img = cv2.imread(image, cv2.IMREAD_UNCHANGED)
    if img is None:
        sys.exit(f"cannot read {image}")
    if img.ndim == 3:
        img = img[:, :, 0]
    knots = np.loadtxt(map_csv, delimiter=",", skiprows=1)
    px, xc = knots[:, 0], knots[:, 1]
    c0 = max(0, math.ceil(px[0]))
    c1 = min(img.shape[1] - 1, math.floor(px[-1]))
    g = img.astype(np.float64)
    if sigma > 0:
        g = cv2.GaussianBlur(g, (0, 0), sigma)
    win = g[r0:r1, c0 : c1 + 1]
    drop = np.diff(win, axis=1)
    x = c0 + np.argmin(drop, axis=1) + 0.5
    v = np.interp(x, px, xc)
    print(
        json.dumps(
            {
                "rows": list(range(r0, r1)),
                "x_px": x.tolist(),
                "xc": v.tolist(),
                "median_xc": float(np.median(v)),
            }
        )
    )


if __name__ == "__main__":
    main()
