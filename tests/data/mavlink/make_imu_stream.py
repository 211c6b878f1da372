#!/usr/bin/env python3
"""Writes imu_stream.bin: MAVLink frames made by pymavlink (the reference implementation), for
the decoder's test in src/wire/mavlink/mod.rs and tests/mavlink_pty.rs. Run: pip install
pymavlink==2.4.50, then
python3 make_imu_stream.py (from this folder). The expected values are in the test.

The stream: a HEARTBEAT, then for k = 0..9 a RAW_IMU (v2, IMU id 0), a SCALED_IMU2 (v2) and a
HIGHRES_IMU (v2, id 0), with three bytes of garbage after every fifth RAW_IMU; then two RAW_IMU
as MAVLink 1 frames, and one v2 RAW_IMU signed with a key of 32 zero bytes."""
import os

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mav2  # noqa: E402
from pymavlink.dialects.v10 import common as mav1  # noqa: E402


class Sink:
    def __init__(self):
        self.data = bytearray()

    def write(self, b):
        self.data += b


out = Sink()
m = mav2.MAVLink(out, srcSystem=1, srcComponent=1)
m.heartbeat_send(mav2.MAV_TYPE_QUADROTOR, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0)
for k in range(10):
    m.raw_imu_send(1000 * k, k, -k, 1000, 2 * k, -3, 4, 0, 0, 0, 0, 2500 + k)
    m.scaled_imu2_send(10 * k, 5 + k, 6, -1000, 7, 8, 9, 0, 0, 0, 0)
    m.highres_imu_send(1000 * k + 500, 0.5 * k, 0.0, -9.75, 0.01 * k, 0.0, 0.0,
                       0, 0, 0, 0, 0, 0, 30.5, 0, 0)
    if k % 5 == 4:
        out.write(b"\x00\x55\xAA")
v1 = mav1.MAVLink(out, srcSystem=1, srcComponent=1)
for k in (100, 101):
    v1.raw_imu_send(1000 * k, k, -k, 1000, 2 * k, -3, 4, 0, 0, 0, 0)
m.signing.secret_key = bytes(32)
m.signing.link_id = 0
m.signing.timestamp = 1
m.signing.sign_outgoing = True
m.raw_imu_send(7_000_000, 70, -70, 1000, 140, -3, 4, 0, 0, 0, 0, 2600)
with open("imu_stream.bin", "wb") as f:
    f.write(out.data)
print(len(out.data), "bytes")
