#!/usr/bin/env python3
"""Writes session_stream.bin.gz: a whole simulated calibration session as the MAVLink stream of
a flight controller, every frame made by pymavlink (the reference implementation), for the
end-to-end test in tests/mavlink_pty.rs; and session.acc.truth / session.gyr.truth, the
session's true parameters, which the test holds the calibration to.

Run from this folder (pip install pymavlink==2.4.50):

    imu-dumper simulate --rate 100 --poses 14 --seed 5 --imu-file /tmp/session.csv --truth
    python3 make_session_stream.py /tmp/session.csv

The stream: RAW_IMU (MAVLink 2, IMU id 0) of each sample's counts, time_usec = the sample time
plus 5 s of boot; an ATTITUDE after every fifth sample and a HEARTBEAT every second, as an
autopilot interleaves them. session_stream.txt says how many RAW_IMU frames there are."""
import csv
import gzip
import os
import shutil
import sys

os.environ["MAVLINK20"] = "1"
from pymavlink.dialects.v20 import common as mav2  # noqa: E402


class Sink:
    def __init__(self):
        self.data = bytearray()

    def write(self, b):
        self.data += b


src = sys.argv[1]
out = Sink()
m = mav2.MAVLink(out, srcSystem=1, srcComponent=1)
n = 0
with open(src) as f:
    rows = csv.reader(f)
    next(rows)
    for i, row in enumerate(rows):
        t, ax, ay, az, gx, gy, gz = (float(v) for v in row)
        if i % 100 == 0:
            m.heartbeat_send(mav2.MAV_TYPE_QUADROTOR, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0)
        us = int(round(t * 1e6)) + 5_000_000
        acc = [int(round(v)) for v in (ax, ay, az)]
        gyr = [int(round(v)) for v in (gx, gy, gz)]
        m.raw_imu_send(us, *acc, *gyr, 0, 0, 0, 0, 2500)
        n += 1
        if i % 5 == 4:
            m.attitude_send(us // 1000, 0.1, -0.2, 0.3, 0.0, 0.0, 0.0)
with gzip.open("session_stream.bin.gz", "wb", compresslevel=9) as g:
    g.write(bytes(out.data))
with open("session_stream.txt", "w") as f:
    f.write(f"{n} RAW_IMU frames from {os.path.basename(src)}\n")
shutil.copy(src + ".acc.truth", "session.acc.truth")
shutil.copy(src + ".gyr.truth", "session.gyr.truth")
