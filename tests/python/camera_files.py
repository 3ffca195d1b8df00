#!/usr/bin/env python3
"""Reads irfront's camera files back with the tools they are written for.

Usage: camera_files.py OPENCV.yaml ROS.yaml

OPENCV.yaml through cv2.FileStorage (image_width, image_height, camera_matrix,
distortion_coefficients), ROS.yaml through PyYAML (yaml.safe_load: height, width,
distortion_model, D, K, R, P). Prints one JSON object {"opencv": {...}, "ros": {...}}
with the numbers as read. Needs: pip install opencv-python-headless numpy pyyaml
"""
import json
import sys

import cv2
import yaml


def main():
    fs = cv2.FileStorage(sys.argv[1], cv2.FILE_STORAGE_READ)
    if not fs.isOpened():
        raise SystemExit(f"{sys.argv[1]}: cv2.FileStorage cannot open it")
    k = fs.getNode("camera_matrix").mat()
    d = fs.getNode("distortion_coefficients").mat()
    cv = {
        "width": int(fs.getNode("image_width").real()),
        "height": int(fs.getNode("image_height").real()),
        "K": [float(x) for x in k.ravel()],
        "dist": [float(x) for x in d.ravel()],
        "dist_shape": list(d.shape),
    }
    fs.release()
    ros = yaml.safe_load(open(sys.argv[2]))
    json.dump({"opencv": cv, "ros": ros}, sys.stdout)
    print()


if __name__ == "__main__":
    main()
