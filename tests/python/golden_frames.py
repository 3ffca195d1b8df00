#!/usr/bin/env python3
"""Prints the MAVLink 2 frames pymavlink builds for the messages whose bytes
firmware-app/src/telemetry/frames.rs checks (golden values for the byte-for-byte test)."""
import os

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mav  # noqa: E402


class Sink:
    def write(self, b):
        pass


m = mav.MAVLink(Sink(), srcSystem=1, srcComponent=100)
hb = mav.MAVLink_heartbeat_message(
    mav.MAV_TYPE_CAMERA, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE, 3
)
print("heartbeat", hb.pack(m).hex())
m.seq = 1
nv = mav.MAVLink_named_value_float_message(1234, b"XTR_XC", 0.4)
print("xtr_xc", nv.pack(m).hex())
