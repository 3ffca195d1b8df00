#!/usr/bin/env python3
"""A bad radio link for the irfront-ground tests: copies bytes from IN (one end of a
pty pair the aircraft writes into) to OUT (one end of the pty pair irfront-ground
reads), dropping and corrupting bytes on the way.

Every --every-th byte (counting from a seeded random start) is mangled: alternately
dropped, or XORed with a non-zero value, or replaced by a burst of garbage bytes
(including 0xFD, the MAVLink 2 start byte). With --every 0 the bytes pass unchanged.
Prints one JSON object at the end (bytes in/out, dropped, flipped, garbage inserted)
and exits after --timeout seconds, on SIGTERM or when IN hangs up.
"""
import argparse
import json
import os
import random
import select
import signal
import sys
import termios
import time
import tty


def raw(fd):
    try:
        tty.setraw(fd)
    except termios.error:
        pass


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("inp")
    ap.add_argument("out")
    ap.add_argument("--every", type=int, default=97)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--ready", default=None)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    fi = os.open(a.inp, os.O_RDONLY | os.O_NOCTTY)
    fo = os.open(a.out, os.O_WRONLY | os.O_NOCTTY)
    raw(fi)
    raw(fo)
    if a.ready:
        open(a.ready, "w").close()
    stats = {"in": 0, "out": 0, "dropped": 0, "flipped": 0, "garbage": 0}
    countdown = rng.randint(1, a.every) if a.every else -1
    kind = 0
    t0 = time.time()
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    while time.time() - t0 < a.timeout and not stop:
        try:
            r, _, _ = select.select([fi], [], [], 0.2)
        except InterruptedError:
            continue
        if not r:
            continue
        try:
            data = os.read(fi, 4096)
        except OSError:
            break
        if not data:
            break
        stats["in"] += len(data)
        out = bytearray()
        for b in data:
            if countdown > 0:
                countdown -= 1
            if countdown == 0:
                countdown = a.every
                kind = (kind + 1) % 3
                if kind == 0:
                    stats["dropped"] += 1
                    continue
                if kind == 1:
                    stats["flipped"] += 1
                    out.append(b ^ rng.randint(1, 255))
                    continue
                junk = bytes([0xFD, rng.randint(0, 255), 0, 0]) + os.urandom(rng.randint(1, 12))
                stats["garbage"] += len(junk)
                out += junk
            out.append(b)
        os.write(fo, bytes(out))
        stats["out"] += len(out)
    print(json.dumps(stats))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
