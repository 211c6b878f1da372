#!/usr/bin/env python3
"""Writes link_frames.bin: the frames the recorder sends to an autopilot with --mavlink-rate 200,
as pymavlink (the reference implementation) writes them, for the test in src/recorder/link.rs
that holds the recorder's own frames to them byte for byte. Run: pip install pymavlink==2.4.50,
then python3 make_link_frames.py (from this folder).

From system 255, component 190 (a ground station), MAVLink 2: a HEARTBEAT (MAV_TYPE_GCS,
MAV_AUTOPILOT_INVALID, state ACTIVE), MAV_CMD_SET_MESSAGE_INTERVAL for RAW_IMU (27) every
5000 us to system 1, component 1, and the same with interval 0 (the default again)."""
import os

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mav2  # noqa: E402


class Sink:
    def __init__(self):
        self.data = bytearray()

    def write(self, b):
        self.data += b


out = Sink()
m = mav2.MAVLink(out, srcSystem=255, srcComponent=190)
m.heartbeat_send(mav2.MAV_TYPE_GCS, mav2.MAV_AUTOPILOT_INVALID, 0, 0, mav2.MAV_STATE_ACTIVE)
m.command_long_send(1, 1, mav2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 27, 5000, 0, 0, 0, 0, 0)
m.command_long_send(1, 1, mav2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 27, 0, 0, 0, 0, 0, 0)
with open("link_frames.bin", "wb") as f:
    f.write(bytes(out.data))
