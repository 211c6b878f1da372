#!/usr/bin/env python3
"""Write the ROS bag fixtures of tests/bags.rs with bag writers that are not imu-dumper's.

Packages (the versions the committed files were written with):
  - rosbags 0.11.9            (pip install rosbags): ROS 1 .bag, rosbag2 SQLite and MCAP
                              storage, rosbag2's zstd compression in file and message mode
  - mcap 1.6.0, mcap-ros2-support 0.6.0
                              (pip install mcap mcap-ros2-support): MCAP with zstd, lz4 or no
                              chunk compression
  - python3-rosbag 1.15.15, python3-sensor-msgs 1.13.1
                              (apt-get install python3-rosbag python3-sensor-msgs): the ROS 1
                              library itself, for the bz2 and lz4 chunked ROS 1 bags; run
                              by Debian's /usr/bin/python3 (this script calls it with --ros1-lib)

Run from the repository root, after `cargo build --release`:
    python3 tests/data/bags/make_bags.py
It simulates two recordings with `imu-dumper simulate` (a calibration session, decimated to
25 Hz to keep the files small, and a short still one), converts the raw counts to SI units by
powers of two (so the values are exact binary fractions and compress well), writes each as text
(calib.csv, still.csv: the reference the bags are compared with) and as bags in every format,
and prints the files and their sizes. The output is deterministic apart from the writers' own
metadata (times of writing).
"""

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent.parent
BIN = Path(os.environ.get("IMU_DUMPER", ROOT / "target" / "release" / "imu-dumper"))

EPOCH_S = 1_700_000_000
RECEIVE_DELAY_NS = 3_000_000  # the bag records each message 3 ms after its stamp
ACC_SCALE = 2.0**-10  # m/s^2 per count: 8192 counts/g read 8 m/s^2, a 20 % gain error
GYR_SCALE = 2.0**-11  # rad/s per count
TOPIC = "/imu/data_raw"


def simulate(args, out):
    subprocess.run([str(BIN), "simulate", *args, "--imu-file", str(out)], check=True)
    with open(out) as f:
        rows = list(csv.reader(f))[1:]
    out.unlink()
    return rows


def samples(rows, every=1, cut=None):
    """(stamp_ns, acc, gyr) in SI units from simulated counts; `cut` = (from_s, to_s) drops
    that stretch of the initial still interval and moves what follows back."""
    out = []
    for i, r in enumerate(rows):
        if i % every:
            continue
        t_s = float(r[0])
        if cut and cut[0] <= t_s < cut[1]:
            continue
        if cut and t_s >= cut[1]:
            t_s -= cut[1] - cut[0]
        t_ns = EPOCH_S * 10**9 + round(t_s * 1e9)
        acc = [float(v) * ACC_SCALE for v in r[1:4]]
        gyr = [float(v) * GYR_SCALE for v in r[4:7]]
        out.append((t_ns, acc, gyr))
    return out


def write_text(path, s):
    import gzip
    import io

    if str(path).endswith(".gz"):
        # mtime 0: the same samples give the same bytes.
        f = io.TextIOWrapper(gzip.GzipFile(path, "wb", compresslevel=9, mtime=0))
    else:
        f = open(path, "w")
    with f:
        f.write("t,ax,ay,az,gx,gy,gz\n")
        for t, a, g in s:
            f.write(f"{t // 10**9}.{t % 10**9:09d}," + ",".join(repr(v) for v in a + g) + "\n")


# --- ROS 2 (rosbags, mcap) -------------------------------------------------------------------


def ros2_types():
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    return ts


def ros2_imu(ts, t_ns, acc, gyr, frame="imu_link"):
    T = ts.types
    Imu = T["sensor_msgs/msg/Imu"]
    Header = T["std_msgs/msg/Header"]
    Time = T["builtin_interfaces/msg/Time"]
    Q = T["geometry_msgs/msg/Quaternion"]
    V = T["geometry_msgs/msg/Vector3"]
    import numpy as np

    cov = np.zeros(9, dtype=np.float64)
    msg = Imu(
        header=Header(stamp=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9), frame_id=frame),
        orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.full(9, -1.0),
        angular_velocity=V(x=gyr[0], y=gyr[1], z=gyr[2]),
        angular_velocity_covariance=cov,
        linear_acceleration=V(x=acc[0], y=acc[1], z=acc[2]),
        linear_acceleration_covariance=cov,
    )
    return ts.serialize_cdr(msg, "sensor_msgs/msg/Imu")


def rosbag2(path, s, storage, compression=None, topics=None):
    """A rosbag2 folder written by rosbags: `topics` is [(topic, samples)] (default: TOPIC)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    ts = ros2_types()
    if path.exists():
        shutil.rmtree(path)
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    w = Writer(path, version=9, storage_plugin=plugin)
    if compression:
        w.set_compression(getattr(CompressionMode, compression), CompressionFormat.ZSTD)
    with w:
        for topic, samp in topics or [(TOPIC, s)]:
            c = w.add_connection(topic, "sensor_msgs/msg/Imu", typestore=ts)
            for t, a, g in samp:
                w.write(c, t + RECEIVE_DELAY_NS, ros2_imu(ts, t, a, g))


def mcap_file(path, streams, compression):
    """An MCAP written by the mcap packages: `streams` is [(topic, type, [(receive_ns, msg)])],
    with messages written in receive order across topics."""
    from mcap.writer import CompressionType
    from mcap_ros2.writer import Writer

    comp = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
    ts = ros2_types()
    defs = {
        "sensor_msgs/msg/Imu": IMU_MSGDEF,
        "sensor_msgs/msg/Temperature": TEMPERATURE_MSGDEF,
    }
    with open(path, "wb") as f:
        w = Writer(f, compression=comp[compression], chunk_size=64 * 1024)
        schemas = {t: w.register_msgdef(t, defs[t]) for _, t, _ in streams}
        events = []
        for topic, typ, msgs in streams:
            for recv, m in msgs:
                events.append((recv, topic, typ, m))
        events.sort(key=lambda e: e[0])
        for recv, topic, typ, m in events:
            w.write_message(topic=topic, schema=schemas[typ], message=m, log_time=recv, publish_time=recv)
        w.finish()


def mcap_imu_msgs(s, stamps=None, receive=None):
    out = []
    for i, (t, a, g) in enumerate(s):
        st = stamps[i] if stamps else t
        out.append(
            (
                receive[i] if receive else t + RECEIVE_DELAY_NS,
                {
                    "header": {"stamp": {"sec": st // 10**9, "nanosec": st % 10**9}, "frame_id": "imu_link"},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                    "orientation_covariance": [-1.0] + [0.0] * 8,
                    "angular_velocity": {"x": g[0], "y": g[1], "z": g[2]},
                    "angular_velocity_covariance": [0.0] * 9,
                    "linear_acceleration": {"x": a[0], "y": a[1], "z": a[2]},
                    "linear_acceleration_covariance": [0.0] * 9,
                },
            )
        )
    return out


IMU_MSGDEF = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z"""

TEMPERATURE_MSGDEF = """std_msgs/Header header
float64 temperature
float64 variance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec"""


def temperature_msgs(n, t0, period_ns):
    return [
        (
            t0 + i * period_ns,
            {
                "header": {"stamp": {"sec": (t0 + i * period_ns) // 10**9, "nanosec": (t0 + i * period_ns) % 10**9}, "frame_id": "imu_link"},
                "temperature": 25.0,
                "variance": 0.0,
            },
        )
        for i in range(n)
    ]


# --- ROS 1 -----------------------------------------------------------------------------------


def ros1_rosbags(path, s, compression=None):
    """A ROS 1 bag written by rosbags."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    import numpy as np

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    if path.exists():
        path.unlink()
    w = Writer(path)
    if compression:
        w.set_compression(getattr(Writer.CompressionFormat, compression))
    with w:
        c = w.add_connection(TOPIC, "sensor_msgs/msg/Imu", typestore=ts)
        for i, (t, a, g) in enumerate(s):
            msg = T["sensor_msgs/msg/Imu"](
                header=T["std_msgs/msg/Header"](
                    seq=i, stamp=T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9), frame_id="imu_link"
                ),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.full(9, -1.0),
                angular_velocity=T["geometry_msgs/msg/Vector3"](x=g[0], y=g[1], z=g[2]),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=T["geometry_msgs/msg/Vector3"](x=a[0], y=a[1], z=a[2]),
                linear_acceleration_covariance=np.zeros(9),
            )
            w.write(c, t + RECEIVE_DELAY_NS, ts.serialize_ros1(msg, "sensor_msgs/msg/Imu"))


def ros1_lib_main(spec_path):
    """Run by /usr/bin/python3: ROS 1 bags written by the ROS 1 rosbag library."""
    import rosbag
    import rospy
    from sensor_msgs.msg import Imu

    spec = json.loads(Path(spec_path).read_text())
    for out, comp in spec["bags"]:
        with rosbag.Bag(out, "w", compression=comp, chunk_threshold=64 * 1024) as b:
            for i, (t, a, g) in enumerate(spec["samples"]):
                m = Imu()
                m.header.seq = i
                m.header.stamp = rospy.Time(t // 10**9, t % 10**9)
                m.header.frame_id = "imu_link"
                m.orientation.w = 1.0
                m.orientation_covariance[0] = -1.0
                m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = g
                m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = a
                r = t + spec["delay"]
                b.write(spec["topic"], m, rospy.Time(r // 10**9, r % 10**9))


# --- the fixtures ----------------------------------------------------------------------------


def main():
    out = HERE
    for p in out.iterdir():
        if p.name != Path(__file__).name:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
    # The session's 55 s initial still interval cut to 17 s (calibrate with
    # --init-interval-duration 10), every second sample kept: 25 Hz.
    calib = samples(
        simulate(["--rate", "50", "--poses", "10", "--seed", "3"], out / "tmp.csv"), every=2, cut=(12.0, 50.0)
    )
    still = samples(
        simulate(["--session", "still", "--rate", "100", "--duration", "3", "--seed", "4"], out / "tmp.csv")
    )[:100]
    write_text(out / "calib.csv.gz", calib)
    write_text(out / "still.csv", still)

    # ROS 2, the calibration session in the compressed formats.
    mcap_file(out / "calib_zstd.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(calib))], "zstd")
    mcap_file(out / "calib_lz4.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(calib))], "lz4")
    rosbag2(out / "calib_mcap_file_zstd", calib, "mcap", "FILE")
    rosbag2(out / "calib_db3_file_zstd", calib, "sqlite3", "FILE")
    rosbag2(out / "still_db3_message_zstd", still, "sqlite3", "MESSAGE")
    # ROS 2, the short still recording uncompressed.
    mcap_file(out / "still_none.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(still))], "none")
    rosbag2(out / "still_db3", still, "sqlite3")
    # A split bag: two rosbags-written SQLite bags of the halves, under one metadata.yaml that
    # lists both files in order (as rosbag2 writes it when it splits by size or duration).
    half = len(still) // 2
    rosbag2(out / "tmp_a", still[:half], "sqlite3")
    rosbag2(out / "tmp_b", still[half:], "sqlite3")
    split = out / "still_split"
    split.mkdir()
    shutil.move(out / "tmp_a" / "tmp_a.db3", split / "still_split_0.db3")
    shutil.move(out / "tmp_b" / "tmp_b.db3", split / "still_split_1.db3")
    meta = (out / "tmp_a" / "metadata.yaml").read_text()
    meta = meta.replace("- tmp_a.db3", "- still_split_0.db3\n  - still_split_1.db3")
    meta = meta.replace("path: tmp_a.db3", "path: still_split_0.db3")
    meta = meta.replace("message_count: %d" % half, "message_count: %d" % len(still))
    (split / "metadata.yaml").write_text(meta)
    shutil.rmtree(out / "tmp_a")
    shutil.rmtree(out / "tmp_b")

    # Two Imu topics (and a temperature topic): the error lists both, --topic picks one.
    b = still[: len(still) // 2]
    mcap_file(
        out / "two_imu.mcap",
        [
            ("/imu/a", "sensor_msgs/msg/Imu", mcap_imu_msgs(still)),
            ("/imu/b", "sensor_msgs/msg/Imu", mcap_imu_msgs([(t, a, g) for (t, a, g) in still[::2]])),
            ("/temperature", "sensor_msgs/msg/Temperature", temperature_msgs(20, still[0][0], 100_000_000)),
        ],
        "zstd",
    )
    del b
    mcap_file(
        out / "no_imu.mcap",
        [("/temperature", "sensor_msgs/msg/Temperature", temperature_msgs(20, still[0][0], 100_000_000))],
        "none",
    )
    # Stamps out of order: messages published in the wrong order, neighbours swapped (within
    # the window), and one stamp 600 messages late (beyond it); the receive times stay in order.
    long = samples(
        simulate(["--session", "still", "--rate", "100", "--duration", "8", "--seed", "5"], out / "tmp.csv")
    )[:700]
    swapped = list(long)
    for i in range(10, len(swapped) - 1, 7):
        swapped[i], swapped[i + 1] = swapped[i + 1], swapped[i]
    in_order = [t + RECEIVE_DELAY_NS for t, _, _ in long]
    mcap_file(
        out / "jitter.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(swapped, receive=in_order))], "zstd"
    )
    write_text(out / "jitter.csv.gz", long)
    late = [t for t, _, _ in long]
    late[650] = late[20]
    mcap_file(out / "late.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(long, late))], "zstd")
    # jitter.mcap by its receive times: the messages in the order the bag has them.
    write_text(out / "jitter_receive.csv.gz", [(r, a, g) for r, (_, a, g) in zip(in_order, swapped)])

    # A driver that does not stamp (every header stamp zero), and a message recorded twice.
    mcap_file(
        out / "zero_stamps.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(still, [0] * len(still)))], "zstd"
    )
    twice = still[:41] + [still[40]] + still[41:]
    mcap_file(out / "repeated.mcap", [(TOPIC, "sensor_msgs/msg/Imu", mcap_imu_msgs(twice))], "zstd")

    # ROS 1: rosbags uncompressed (still), the ROS 1 library bz2 and lz4 (calibration).
    ros1_rosbags(out / "still_none.bag", still)
    spec = out / "tmp_spec.json"
    spec.write_text(
        json.dumps(
            {
                "samples": calib,
                "topic": TOPIC,
                "delay": RECEIVE_DELAY_NS,
                "bags": [[str(out / "calib_bz2.bag"), "bz2"], [str(out / "calib_lz4.bag"), "lz4"]],
            }
        )
    )
    subprocess.run(["/usr/bin/python3", __file__, "--ros1-lib", str(spec)], check=True)
    spec.unlink()

    # Truncated bags: the first 16 KiB of a file.
    for src, dst in [("calib_zstd.mcap", "truncated.mcap"), ("calib_bz2.bag", "truncated.bag")]:
        data = (out / src).read_bytes()
        (out / dst).write_bytes(data[:16384])

    total = 0
    for p in sorted(out.rglob("*")):
        if p.is_file() and p.name != Path(__file__).name:
            total += p.stat().st_size
            print(f"{p.stat().st_size:8d} {p.relative_to(out)}")
    print(f"{total:8d} in all")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--ros1-lib":
        ros1_lib_main(sys.argv[2])
    else:
        main()
