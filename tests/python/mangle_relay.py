#!/usr/bin/env python3
"""A bad radio link for the irfront-ground tests: copies bytes from IN (one end of a
pty pair the aircraft writes into) to OUT (one end of the pty pair irfront-ground
reads), dropping and corrupting bytes on the way.

Every --every-th byte (counting from a seeded random start) is mangled: alternately
dropped, or XORed with a non-zero value, or replaced by a burst of garbage bytes
(including 0xFD, the MAVLink 2 start byte). With --every 0 the bytes pass unchanged.

With --drop-bursts 2,5 it drops whole MAVLink frames instead: the NAMED_VALUE_FLOAT
group (XTR_BURST .. XTR_XC) of those burst ids the first time each goes by (a radio
losing packets while both serial ports stay up); a group sent again passes. With
--drop-every K the same for every burst id with id % K == K - 1. Bytes the
ground writes into OUT go back to IN unchanged (its requests for missed bursts), in
either mode.

Prints one JSON object at the end (bytes in/out, dropped, flipped, garbage inserted,
groups dropped, bytes sent back) and exits after --timeout seconds, on SIGTERM or when
IN hangs up.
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
    ap.add_argument("--drop-bursts", default="")
    ap.add_argument("--drop-every", type=int, default=0)
    ap.add_argument("--stats", default=None, help="also rewrite this JSON file every 5 s")
    a = ap.parse_args()
    if a.drop_bursts or a.drop_every:
        stats = {"in": 0, "out": 0, "groups_dropped": [], "frames_dropped": 0, "back": 0}
        relay(a, stats, group_dropper(a, stats))
    else:
        stats = {"in": 0, "out": 0, "dropped": 0, "flipped": 0, "garbage": 0, "back": 0}
        relay(a, stats, mangler(a, stats))


def mangler(a, stats):
    """Every --every-th byte dropped, flipped or followed by garbage, in turn."""
    rng = random.Random(a.seed)
    st = {"countdown": rng.randint(1, a.every) if a.every else -1, "kind": 0}

    def f(data):
        out = bytearray()
        for b in data:
            if st["countdown"] > 0:
                st["countdown"] -= 1
            if st["countdown"] == 0:
                st["countdown"] = a.every
                st["kind"] = (st["kind"] + 1) % 3
                if st["kind"] == 0:
                    stats["dropped"] += 1
                    continue
                if st["kind"] == 1:
                    stats["flipped"] += 1
                    out.append(b ^ rng.randint(1, 255))
                    continue
                junk = bytes([0xFD, rng.randint(0, 255), 0, 0]) + os.urandom(rng.randint(1, 12))
                stats["garbage"] += len(junk)
                out += junk
            out.append(b)
        return bytes(out)

    return f


def group_dropper(a, stats):
    """Whole burst groups dropped the first time each chosen id goes by."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink.dialects.v20 import common as mav

    drop = {int(x) for x in a.drop_bursts.split(",") if x}
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    st = {"dropping": False, "done": set()}

    def f(data):
        out = bytearray()
        for m in parser.parse_buffer(data) or []:
            if m.get_type() == "NAMED_VALUE_FLOAT":
                name = m.name if isinstance(m.name, str) else m.name.decode()
                name = name.rstrip("\x00")
                if name == "XTR_BURST":
                    b = int(m.value)
                    hit = b in drop or (a.drop_every > 0 and b % a.drop_every == a.drop_every - 1)
                    st["dropping"] = hit and b not in st["done"]
                    if st["dropping"]:
                        st["done"].add(b)
                        stats["groups_dropped"].append(b)
                if st["dropping"]:
                    stats["frames_dropped"] += 1
                    if name == "XTR_XC":
                        st["dropping"] = False
                    continue
            out += bytes(m.get_msgbuf())
        return bytes(out)

    return f


def dump(path, stats):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(stats, f)
    os.replace(tmp, path)


def relay(a, stats, transform):
    """Copies IN to OUT through `transform`, OUT back to IN unchanged, until the timeout,
    SIGTERM or IN hanging up; prints the statistics."""
    fi = os.open(a.inp, os.O_RDWR | os.O_NOCTTY)
    fo = os.open(a.out, os.O_RDWR | os.O_NOCTTY)
    raw(fi)
    raw(fo)
    if a.ready:
        open(a.ready, "w").close()
    t0, last_dump = time.time(), 0.0
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    while time.time() - t0 < a.timeout and not stop:
        try:
            r, _, _ = select.select([fi, fo], [], [], 0.2)
        except InterruptedError:
            continue
        if fo in r:
            try:
                back = os.read(fo, 4096)
            except OSError:
                back = b""
            if back:
                os.write(fi, back)
                stats["back"] += len(back)
        if fi in r:
            try:
                data = os.read(fi, 4096)
            except OSError:
                break
            if not data:
                break
            stats["in"] += len(data)
            out = transform(data)
            if out:
                os.write(fo, out)
                stats["out"] += len(out)
        if a.stats and time.time() - last_dump > 5:
            dump(a.stats, stats)
            last_dump = time.time()
    if a.stats:
        dump(a.stats, stats)
    print(json.dumps(stats))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
