//! Speed and peak memory of `imu-dumper calibrate --bag` on a 1 kHz, 10-minute recording
//! (about 600,000 sensor_msgs/Imu messages) in every bag format, against the same samples as a
//! one-file text log (`--imu-file`), through the real binary.
//!
//! `cargo bench --bench bags` (optionally `-- RUNS`, default 3). The bags are written here: MCAP
//! with the `mcap` crate's writer (chunks uncompressed, zstd, lz4), rosbag2 SQLite with
//! rusqlite (rosbag2's tables), and ROS 1 bags 2.0 with the small writer below (chunks none,
//! lz4, bz2; the index records at the end are left out, the reader does not use them). That the
//! reader reads what other tools write is tests/bags.rs's job, on committed fixtures.
//!
//! Printed per case: the median wall time of the whole process and of its read-and-pair phase
//! (`--timing`), the largest peak resident set of a run (`VmHWM`, reported by the binary), that
//! per sample, and the bag's size. `BAGS_BENCH_DIR=path` writes the bags there and keeps them.

mod common;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");
const TOPIC: &str = "/imu/data_raw";
const EPOCH_NS: i64 = 1_700_000_000_000_000_000;

struct Sample {
    t_ns: i64,
    acc: [f64; 3],
    gyr: [f64; 3],
}

/// The simulated session (raw counts) in SI units, stamped from an epoch.
fn samples(dir: &Path) -> Vec<Sample> {
    let csv = dir.join("counts.csv");
    let st = Command::new(BIN)
        .args([
            "simulate", "--rate", "1000", "--poses", "122", "--seed", "3",
        ])
        .arg("--imu-file")
        .arg(&csv)
        .output()
        .expect("simulate");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("read the simulation");
    std::fs::remove_file(&csv).ok();
    let num = |s: &str| s.parse::<f64>().expect("a number");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let acc = [num(f[1]), num(f[2]), num(f[3])].map(|v| v * 9.805622 / 8192.0);
            let gyr = [num(f[4]), num(f[5]), num(f[6])].map(|v| v * 5.3e-4);
            Sample {
                t_ns: EPOCH_NS + (num(f[0]) * 1e9).round() as i64,
                acc,
                gyr,
            }
        })
        .collect()
}

fn write_text(path: &Path, s: &[Sample]) {
    let mut w = BufWriter::new(File::create(path).expect("create"));
    writeln!(w, "t,ax,ay,az,gx,gy,gz").unwrap();
    for x in s {
        writeln!(
            w,
            "{}.{:09},{:?},{:?},{:?},{:?},{:?},{:?}",
            x.t_ns / 1_000_000_000,
            x.t_ns % 1_000_000_000,
            x.acc[0],
            x.acc[1],
            x.acc[2],
            x.gyr[0],
            x.gyr[1],
            x.gyr[2]
        )
        .unwrap();
    }
    w.flush().unwrap();
}

/// The doubles after the header, the same in both encodings: orientation, angular velocity,
/// linear acceleration, each with its covariance.
fn body(x: &Sample) -> Vec<f64> {
    let mut d = vec![0.0, 0.0, 0.0, 1.0];
    d.extend([0.0; 9]);
    d.extend(x.gyr);
    d.extend([0.0; 9]);
    d.extend(x.acc);
    d.extend([0.0; 9]);
    d
}

/// CDR, little endian, frame id "imu_link" (9 bytes with its NUL: the doubles start aligned
/// after 3 bytes of padding).
fn cdr(x: &Sample) -> Vec<u8> {
    let mut v = vec![0, 1, 0, 0];
    v.extend(((x.t_ns / 1_000_000_000) as i32).to_le_bytes());
    v.extend(((x.t_ns % 1_000_000_000) as u32).to_le_bytes());
    v.extend(9u32.to_le_bytes());
    v.extend(b"imu_link\0");
    while (v.len() - 4) % 8 != 0 {
        v.push(0);
    }
    for d in body(x) {
        v.extend(d.to_le_bytes());
    }
    v
}

fn ros1_payload(seq: u32, x: &Sample) -> Vec<u8> {
    let mut v = Vec::with_capacity(320);
    v.extend(seq.to_le_bytes());
    v.extend(((x.t_ns / 1_000_000_000) as u32).to_le_bytes());
    v.extend(((x.t_ns % 1_000_000_000) as u32).to_le_bytes());
    v.extend(8u32.to_le_bytes());
    v.extend(b"imu_link");
    for d in body(x) {
        v.extend(d.to_le_bytes());
    }
    v
}

fn write_mcap(path: &Path, s: &[Sample], compression: Option<mcap::Compression>) {
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .create(BufWriter::new(File::create(path).expect("create")))
        .expect("mcap writer");
    let schema = w
        .add_schema("sensor_msgs/msg/Imu", "ros2msg", b"")
        .expect("schema");
    let ch = w
        .add_channel(schema, TOPIC, "cdr", &BTreeMap::new())
        .expect("channel");
    for (i, x) in s.iter().enumerate() {
        let t = (x.t_ns + 300_000) as u64;
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: t,
            publish_time: t,
        };
        w.write_to_known_channel(&header, &cdr(x)).expect("write");
    }
    w.finish().expect("finish");
}

fn write_sqlite(path: &Path, s: &[Sample]) {
    let mut db = rusqlite::Connection::open(path).expect("sqlite");
    db.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL); \
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
         timestamp INTEGER NOT NULL, data BLOB NOT NULL); \
         CREATE INDEX timestamp_idx ON messages (timestamp ASC); \
         INSERT INTO topics VALUES (1, '/imu/data_raw', 'sensor_msgs/msg/Imu', 'cdr', '');",
    )
    .expect("schema");
    let tx = db.transaction().expect("transaction");
    {
        let mut q = tx
            .prepare("INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, ?2)")
            .expect("insert");
        for x in s {
            q.execute(rusqlite::params![x.t_ns + 300_000, cdr(x)])
                .expect("row");
        }
    }
    tx.commit().expect("commit");
}

/// A ROS 1 record: header fields, then data.
fn ros1_record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let mut h = Vec::new();
    for (name, value) in fields {
        h.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        h.extend(name.as_bytes());
        h.push(b'=');
        h.extend(*value);
    }
    out.extend((h.len() as u32).to_le_bytes());
    out.extend(h);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
}

fn ros1_time(ns: i64) -> [u8; 8] {
    let mut t = [0u8; 8];
    t[..4].copy_from_slice(&((ns / 1_000_000_000) as u32).to_le_bytes());
    t[4..].copy_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
    t
}

fn write_ros1(path: &Path, s: &[Sample], compression: &str) {
    let mut f = BufWriter::new(File::create(path).expect("create"));
    f.write_all(b"#ROSBAG V2.0\n").unwrap();
    let mut head = Vec::new();
    ros1_record(
        &mut head,
        &[
            ("op", &[0x03]),
            ("index_pos", &0u64.to_le_bytes()),
            ("conn_count", &1u32.to_le_bytes()),
            ("chunk_count", &0u32.to_le_bytes()),
        ],
        &[b' '; 4096 - 77],
    );
    f.write_all(&head).unwrap();
    let mut conn_data = Vec::new();
    for (k, v) in [
        ("topic", TOPIC.as_bytes()),
        ("type", b"sensor_msgs/Imu".as_slice()),
        ("md5sum", b"6a62c6daae103f4ff57a132d6f95cec2".as_slice()),
    ] {
        conn_data.extend(((k.len() + 1 + v.len()) as u32).to_le_bytes());
        conn_data.extend(k.as_bytes());
        conn_data.push(b'=');
        conn_data.extend(v);
    }
    let conn = 0u32.to_le_bytes();
    for (c, part) in s.chunks(2500).enumerate() {
        let mut chunk = Vec::with_capacity(2500 * 360);
        if c == 0 {
            ros1_record(
                &mut chunk,
                &[
                    ("op", &[0x07]),
                    ("conn", &conn),
                    ("topic", TOPIC.as_bytes()),
                ],
                &conn_data,
            );
        }
        for (i, x) in part.iter().enumerate() {
            ros1_record(
                &mut chunk,
                &[
                    ("op", &[0x02]),
                    ("conn", &conn),
                    ("time", &ros1_time(x.t_ns + 300_000)),
                ],
                &ros1_payload((c * 2500 + i) as u32, x),
            );
        }
        let packed = match compression {
            "none" => chunk.clone(),
            "lz4" => {
                let mut e = lz4_flex::frame::FrameEncoder::new(Vec::new());
                e.write_all(&chunk).unwrap();
                e.finish().unwrap()
            }
            "bz2" => {
                let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
                e.write_all(&chunk).unwrap();
                e.finish().unwrap()
            }
            other => panic!("{other}"),
        };
        let mut rec = Vec::new();
        ros1_record(
            &mut rec,
            &[
                ("op", &[0x05]),
                ("compression", compression.as_bytes()),
                ("size", &(chunk.len() as u32).to_le_bytes()),
            ],
            &packed,
        );
        f.write_all(&rec).unwrap();
    }
    f.flush().unwrap();
}

/// Median wall time, median read-and-pair time and largest peak RSS of `calibrate` runs.
fn measure(args: &[String], out: &Path, runs: usize) -> (f64, f64, u64) {
    let (mut walls, mut reads, mut rss) = (Vec::new(), Vec::new(), 0u64);
    for _ in 0..runs {
        let t = Instant::now();
        let o = Command::new(BIN)
            .arg("calibrate")
            .args(args)
            .arg("--out-dir")
            .arg(out)
            .args(["--verbose=false", "--timing"])
            .stdout(Stdio::null())
            .output()
            .expect("run imu-dumper");
        walls.push(t.elapsed().as_secs_f64());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "calibrate {args:?} failed: {err}");
        rss = rss.max(common::reported_peak_rss_kb(&err) * 1024);
        let read_ms = err
            .split("read and pair ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN);
        reads.push(read_ms);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    (median(&mut walls), median(&mut reads), rss)
}

fn main() {
    let runs = common::runs_arg(3);
    let dir = tempfile::tempdir().expect("temp dir");
    // BAGS_BENCH_DIR=path keeps the bags there (for profiling one case).
    let kept = std::env::var_os("BAGS_BENCH_DIR").map(PathBuf::from);
    if let Some(k) = &kept {
        std::fs::create_dir_all(k).expect("BAGS_BENCH_DIR");
    }
    let d = kept.as_deref().unwrap_or(dir.path());
    let s = samples(d);
    let n = s.len();
    let text = d.join("imu.csv");
    write_text(&text, &s);
    let bag = |name: &str| -> PathBuf { d.join(name) };
    write_mcap(&bag("none.mcap"), &s, None);
    write_mcap(&bag("zstd.mcap"), &s, Some(mcap::Compression::Zstd));
    write_mcap(&bag("lz4.mcap"), &s, Some(mcap::Compression::Lz4));
    write_sqlite(&bag("imu.db3"), &s);
    for c in ["none", "lz4", "bz2"] {
        write_ros1(&bag(&format!("{c}.bag")), &s, c);
    }
    drop(s);

    println!("imu-dumper calibrate, {n} samples (1 kHz, 10 min), median of {runs} runs");
    println!(
        "{:<26} {:>10} {:>10} {:>9} {:>10} {:>9}",
        "input", "wall ms", "read ms", "peak MB", "B/sample", "file MB"
    );
    let opt = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let text_args = [
        "--imu-file",
        text.to_str().unwrap(),
        "--nominal-1g-norm",
        "9.805622",
        "--init-gyr-scale",
        "1",
    ];
    let cases: Vec<(String, Vec<String>, PathBuf)> = [(
        "text (--imu-file)".to_string(),
        opt(&text_args),
        text.clone(),
    )]
    .into_iter()
    .chain(
        [
            ("MCAP, uncompressed", "none.mcap"),
            ("MCAP, zstd chunks", "zstd.mcap"),
            ("MCAP, lz4 chunks", "lz4.mcap"),
            ("SQLite (.db3)", "imu.db3"),
            ("ROS 1, uncompressed", "none.bag"),
            ("ROS 1, lz4 chunks", "lz4.bag"),
            ("ROS 1, bz2 chunks", "bz2.bag"),
        ]
        .into_iter()
        .map(|(name, f)| {
            let p = bag(f);
            (name.to_string(), opt(&["--bag", p.to_str().unwrap()]), p)
        }),
    )
    .collect();
    for (name, args, file) in cases {
        let (wall, read, rss) = measure(&args, d, runs);
        let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
        println!(
            "{:<26} {:>10.0} {:>10.0} {:>9.1} {:>10.0} {:>9.1}",
            name,
            wall * 1e3,
            read,
            rss as f64 / 1e6,
            rss as f64 / n as f64,
            size as f64 / 1e6
        );
    }
}
