#!/usr/bin/env python3
"""Ground side of the irfront telemetry tests (pymavlink on the other end of the link).

Listens on DEVICE (a serial device or pty) for irfront's HEARTBEATs and the per-burst
NAMED_VALUE_FLOAT XTR_XC / XTR_UNC; with --capture N it first sends
MAV_CMD_IMAGE_START_CAPTURE for N images and expects COMMAND_ACK and N
CAMERA_IMAGE_CAPTURED; with --statustext TEXT it also waits for a STATUSTEXT
containing TEXT. Prints one JSON object with what it saw and exits 0 when the
expectations (--bursts, --capture) were met before --timeout, 1 otherwise.
"""
import argparse
import json
import os
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("device")
    ap.add_argument("--baud", type=int, default=57600)
    ap.add_argument("--bursts", type=int, default=1, help="XTR pairs to wait for")
    ap.add_argument("--capture", type=int, default=0, help="images to request")
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--signing-key", default=None, help="64 hex digits")
    ap.add_argument("--unsigned-probe", action="store_true",
                    help="send one unsigned command first (must be rejected)")
    ap.add_argument("--statustext", default=None,
                    help="wait for a STATUSTEXT containing this text")
    ap.add_argument("--ready", default=None, help="file to create once listening")
    a = ap.parse_args()

    m = mavutil.mavlink_connection(a.device, baud=a.baud, source_system=255,
                                   source_component=190)
    if a.ready:
        open(a.ready, "w").close()
    if a.unsigned_probe:
        m.mav.command_long_send(1, 100, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE,
                                0, 262, 0, 0, 0, 0, 0, 0)
    if a.signing_key:
        m.setup_signing(bytes.fromhex(a.signing_key), sign_outgoing=True, link_id=1)

    seen = {"heartbeats": 0, "heartbeat_src": None, "named": [], "acks": [],
            "captured": 0, "capture_status": 0, "statustext": [], "probe_answered": False}
    t0 = time.time()
    sent_capture = False
    while time.time() - t0 < a.timeout:
        msg = m.recv_match(blocking=True, timeout=0.2)
        if a.capture and not sent_capture and seen["heartbeats"] > 0:
            m.mav.command_long_send(1, 100, mavutil.mavlink.MAV_CMD_IMAGE_START_CAPTURE,
                                    0, 0, 0, a.capture, 0, 0, 0, 0)
            sent_capture = True
        if msg is None:
            continue
        t = msg.get_type()
        if t == "HEARTBEAT" and msg.get_srcComponent() == 100:
            seen["heartbeats"] += 1
            seen["heartbeat_src"] = [msg.get_srcSystem(), msg.get_srcComponent(), msg.type]
        elif t == "NAMED_VALUE_FLOAT":
            name = msg.name if isinstance(msg.name, str) else msg.name.decode()
            seen["named"].append([name.rstrip("\x00"), msg.value, msg.time_boot_ms])
        elif t == "COMMAND_ACK":
            seen["acks"].append([msg.command, msg.result])
            if msg.command == mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE:
                seen["probe_answered"] = True
        elif t == "CAMERA_IMAGE_CAPTURED":
            seen["captured"] += 1
        elif t == "CAMERA_CAPTURE_STATUS":
            seen["capture_status"] += 1
        elif t == "STATUSTEXT":
            seen["statustext"].append(msg.text)
        xc = sum(1 for n in seen["named"] if n[0] == "XTR_XC")
        unc = sum(1 for n in seen["named"] if n[0] == "XTR_UNC")
        done = xc >= a.bursts and unc >= a.bursts and seen["heartbeats"] > 0
        if a.capture:
            done = done and seen["captured"] >= a.capture and seen["acks"]
        if a.statustext:
            done = done and any(a.statustext in t for t in seen["statustext"])
        if done:
            break
    # NaN is not JSON: the stub pipeline yields NaN numbers.
    for n in seen["named"]:
        if n[1] != n[1]:
            n[1] = None
    print(json.dumps(seen))
    xc = sum(1 for n in seen["named"] if n[0] == "XTR_XC")
    ok = xc >= a.bursts and seen["heartbeats"] > 0
    if a.capture:
        ok = ok and seen["captured"] >= a.capture and any(
            ack[0] == mavutil.mavlink.MAV_CMD_IMAGE_START_CAPTURE and ack[1] == 0
            for ack in seen["acks"])
    if a.statustext:
        ok = ok and any(a.statustext in t for t in seen["statustext"])
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
