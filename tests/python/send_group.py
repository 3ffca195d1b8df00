#!/usr/bin/env python3
"""Plays the aircraft for the irfront-ground tests with pymavlink (an encoder
independent of irfront's): sends on DEVICE a HEARTBEAT from system 1 / component 100,
then for every --group BURST,XC,UNC,CNR,WDG,LOST the six NAMED_VALUE_FLOATs of
FORMAT.md §4 (XTR_BURST first, XTR_XC last, one time_boot_ms) and, for each --warn
TEXT, a STATUSTEXT of severity WARNING after the first group.
"""
import argparse
import os
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("device")
    ap.add_argument("--group", action="append", default=[])
    ap.add_argument("--warn", action="append", default=[])
    ap.add_argument("--time-boot-ms", type=int, default=1000)
    a = ap.parse_args()
    m = mavutil.mavlink_connection(a.device, baud=57600, source_system=1,
                                   source_component=100)
    m.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_CAMERA,
                         mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                         mavutil.mavlink.MAV_STATE_ACTIVE)
    t = a.time_boot_ms
    for k, g in enumerate(a.group):
        burst, xc, unc, cnr, wdg, lost = (float(v) for v in g.split(","))
        for name, v in (("XTR_BURST", burst), ("XTR_CNR", cnr), ("XTR_WDG", wdg),
                        ("XTR_LOST", lost), ("XTR_UNC", unc), ("XTR_XC", xc)):
            m.mav.named_value_float_send(t, name.encode(), v)
        if k == 0:
            for w in a.warn:
                m.mav.statustext_send(mavutil.mavlink.MAV_SEVERITY_WARNING, w.encode())
        t += 1000
    time.sleep(0.3)


if __name__ == "__main__":
    main()
