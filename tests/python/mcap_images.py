#!/usr/bin/env python3
"""The burst images of an irfront MCAP log, read with the reference Python `mcap`
reader and mcap-protobuf-support, for the `irfront-log export` test. Prints one JSON
object: {"average": [[width, height, sha256 of the 32FC1 rows (width*4 bytes each),
NaN count], ...], "image": [[sha256 of the PNG bytes], ...], "summary": [burst ids]}
in log order. With --exported DIR it also reads DIR/burst_<ID>_average.tiff and
DIR/burst_<ID>_image.png with OpenCV (IMREAD_UNCHANGED) and adds {"exported": [[ID,
tiff width, height, dtype, sha256 of the float32 rows, png width, height, dtype,
sha256 of the PNG file], ...]}.
"""
import argparse
import hashlib
import os
import json
import math
import struct
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def exported(d, ids):
    import cv2
    import numpy as np
    rows = []
    for i in ids:
        t = cv2.imread(os.path.join(d, f"burst_{i}_average.tiff"), cv2.IMREAD_UNCHANGED)
        pp = os.path.join(d, f"burst_{i}_image.png")
        p = cv2.imread(pp, cv2.IMREAD_UNCHANGED)
        with open(pp, "rb") as f:
            ph = hashlib.sha256(f.read()).hexdigest()
        th = hashlib.sha256(np.ascontiguousarray(t, dtype="<f4").tobytes()).hexdigest()
        rows.append([i, t.shape[1], t.shape[0], str(t.dtype), th,
                     p.shape[1], p.shape[0], str(p.dtype), ph])
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mcap")
    ap.add_argument("--exported", default=None)
    a = ap.parse_args()
    out = {"average": [], "image": [], "summary": []}
    with open(a.mcap, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message in r.iter_messages(topics=["/irfront/burst/summary"]):
            out["summary"].append(json.loads(message.data)["burst"])
        for schema, channel, message, decoded in r.iter_decoded_messages(
                topics=["/irfront/burst/average", "/irfront/burst/image"]):
            if channel.topic == "/irfront/burst/average":
                w, h, step = decoded.width, decoded.height, decoded.step
                rows = b"".join(decoded.data[i * step:i * step + 4 * w] for i in range(h))
                vals = struct.unpack("<%df" % (w * h), rows)
                nan = sum(1 for v in vals if math.isnan(v))
                out["average"].append([w, h, hashlib.sha256(rows).hexdigest(), nan])
            else:
                out["image"].append([hashlib.sha256(decoded.data).hexdigest()])
    if a.exported:
        out["exported"] = exported(a.exported, out["summary"])
    print(json.dumps(out))


if __name__ == "__main__":
    main()
