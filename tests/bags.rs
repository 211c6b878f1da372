//! ROS bags through the real binary, on bags written by other tools (tests/data/bags/, made by
//! make_bags.py there with rosbags, the mcap packages and the ROS 1 rosbag library): each
//! format gives the same calibration, or the same noise figures, as the same samples read from
//! text, and every problem with a bag or a topic is an error that says what to do.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::BIN;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/bags")
        .join(name)
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("RUST_LOG", "info")
        .output()
        .expect("running imu-dumper")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The numbers of a parameter file, in order.
fn numbers(path: &Path) -> Vec<f64> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.split_whitespace()
        .filter_map(|t| t.parse::<f64>().ok())
        .collect()
}

fn assert_close(want: &[f64], got: &[f64], what: &str) {
    assert_eq!(want.len(), got.len(), "{what}: number count");
    assert!(want.len() >= 12, "{what}: a parameter file has T, K and b");
    for (i, (w, g)) in want.iter().zip(got).enumerate() {
        let tol = 1e-9 * w.abs().max(1.0);
        assert!(
            (w - g).abs() <= tol,
            "{what}: number {i}: {w} from text, {g} from the bag"
        );
    }
}

/// Calibrate `input_args` into `dir`; the acc and gyr parameter files named by `stem`.
fn calibrate(dir: &Path, input: &[&str], stem: &str) -> (Vec<f64>, Vec<f64>) {
    let mut args = vec!["calibrate", "--init-interval-duration", "10", "--out-dir"];
    let d = dir.to_str().unwrap();
    args.push(d);
    args.extend_from_slice(input);
    let o = run(&args);
    assert!(
        o.status.success(),
        "calibrate {input:?} failed: {}",
        stderr(&o)
    );
    (
        numbers(&dir.join(format!("{stem}.acc.params"))),
        numbers(&dir.join(format!("{stem}.gyr.params"))),
    )
}

#[test]
fn every_format_calibrates_as_the_same_samples_from_text() {
    let dir = tempfile::tempdir().unwrap();
    let text = data("calib.csv.gz");
    // A bag is in SI units, so its nominal scales are 1: the text is given the same.
    let (acc, gyr) = calibrate(
        dir.path(),
        &[
            "--imu-file",
            text.to_str().unwrap(),
            "--nominal-1g-norm",
            "9.805622",
            "--init-gyr-scale",
            "1",
        ],
        "calib.csv",
    );
    for (bag, stem) in [
        ("calib_zstd.mcap", "calib_zstd.mcap"),
        ("calib_lz4.mcap", "calib_lz4.mcap"),
        ("calib_mcap_file_zstd", "calib_mcap_file_zstd"),
        (
            "calib_mcap_file_zstd/calib_mcap_file_zstd.mcap.zstd",
            "calib_mcap_file_zstd.mcap.zstd",
        ),
        ("calib_db3_file_zstd", "calib_db3_file_zstd"),
        ("calib_bz2.bag", "calib_bz2.bag"),
        ("calib_lz4.bag", "calib_lz4.bag"),
    ] {
        let path = data(bag);
        let (a, g) = calibrate(dir.path(), &["--bag", path.to_str().unwrap()], stem);
        assert_close(&acc, &a, &format!("{bag} accelerometer"));
        assert_close(&gyr, &g, &format!("{bag} gyroscope"));
    }
}

/// `noise` on a bag: its stdout (the figures of every axis, from every sample) and stderr.
fn noise(input: &[&str]) -> (String, String) {
    let mut args = vec!["noise"];
    args.extend_from_slice(input);
    let o = run(&args);
    assert!(o.status.success(), "noise {input:?} failed: {}", stderr(&o));
    (stdout(&o), stderr(&o))
}

fn noise_text(file: &str) -> String {
    let f = data(file);
    noise(&[
        "--imu-file",
        f.to_str().unwrap(),
        "--acc-scale",
        "1",
        "--gyr-scale",
        "1",
    ])
    .0
}

#[test]
fn every_storage_and_layout_reads_the_same_samples_as_text() {
    let want = noise_text("still.csv");
    assert!(want.contains("accelerometer: 100 samples"), "{want}");
    for bag in [
        "still_none.mcap",
        "still_db3",
        "still_db3/still_db3.db3",
        "still_db3/metadata.yaml",
        "still_split",
        "still_db3_message_zstd",
        "still_db3_message_zstd/still_db3_message_zstd.db3",
        "still_none.bag",
    ] {
        let p = data(bag);
        let (got, log) = noise(&["--bag", p.to_str().unwrap()]);
        assert_eq!(got, want, "{bag}");
        assert!(
            log.contains(
                "reading topic /imu/data_raw, the only sensor_msgs/msg/Imu topic (100 messages)"
            ),
            "{bag}: {log}"
        );
    }
}

#[test]
fn receive_stamps_are_the_bag_times_in_the_bag_order() {
    // jitter.mcap's messages are stored out of stamp order, its receive times in order: by
    // receive time they stay as stored, which changes the Allan deviation's figures.
    let want = noise_text("jitter_receive.csv.gz");
    let p = data("jitter.mcap");
    let (got, _) = noise(&["--bag", p.to_str().unwrap(), "--stamp", "receive"]);
    assert_eq!(got, want);
    assert_ne!(
        got,
        noise_text("jitter.csv.gz"),
        "the order must matter here"
    );
}

#[test]
fn stamps_a_little_out_of_order_are_sorted() {
    let want = noise_text("jitter.csv.gz");
    let p = data("jitter.mcap");
    let (got, _) = noise(&["--bag", p.to_str().unwrap()]);
    assert_eq!(got, want);
    assert!(got.contains("700 samples"), "{got}");
}

#[test]
fn a_stamp_beyond_the_window_names_the_message_and_suggests_receive_stamps() {
    let p = data("late.mcap");
    let o = run(&["noise", "--bag", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains(
            "late.mcap topic /imu/data_raw, message 651: stamp 1700000000.200000000 s is earlier \
             than 1700000001.370000000 s of message 138, more than 512 messages out of order"
        ),
        "{e}"
    );
    assert!(e.contains("try --stamp receive"), "{e}");
    // The bag's receive times are in order: with them the bag reads.
    let (got, _) = noise(&["--bag", p.to_str().unwrap(), "--stamp", "receive"]);
    assert!(got.contains("accelerometer: 700 samples"), "{got}");
}

#[test]
fn several_imu_topics_are_listed_with_counts_and_rates_and_topic_picks_one() {
    let p = data("two_imu.mcap");
    let o = run(&["noise", "--bag", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(64), "--topic is to change");
    let e = stderr(&o);
    assert!(
        e.contains(
            "several sensor_msgs/msg/Imu topics, choose one with --topic: /imu/a (100 messages, \
             100.0 Hz), /imu/b (50 messages, 50.0 Hz)"
        ),
        "{e}"
    );
    let (got, _) = noise(&["--bag", p.to_str().unwrap(), "--topic", "/imu/b"]);
    assert!(
        got.contains("accelerometer: 50 samples, 1.0 s at 50.00 Hz"),
        "{got}"
    );
    let (got, _) = noise(&["--bag", p.to_str().unwrap(), "--topic", "/imu/a"]);
    assert_eq!(got, noise_text("still.csv"));
}

#[test]
fn a_missing_topic_a_wrong_type_and_no_imu_topic_are_explained() {
    let p = data("two_imu.mcap");
    let imu = "/imu/a (100 messages, 100.0 Hz), /imu/b (50 messages, 50.0 Hz)";
    let o = run(&["noise", "--bag", p.to_str().unwrap(), "--topic", "/imu"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(64), "{e}");
    assert!(
        e.contains(&format!(
            "no topic /imu; the sensor_msgs/msg/Imu topics are: {imu}"
        )),
        "{e}"
    );
    let o = run(&[
        "calibrate",
        "--bag",
        p.to_str().unwrap(),
        "--topic",
        "/temperature",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(64), "{e}");
    assert!(
        e.contains(&format!(
            "topic /temperature is of type sensor_msgs/msg/Temperature, not sensor_msgs/msg/Imu; \
             the Imu topics are: {imu}"
        )),
        "{e}"
    );
    let p = data("no_imu.mcap");
    let o = run(&["noise", "--bag", p.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(!o.status.success());
    assert!(
        e.contains(
            "no sensor_msgs/msg/Imu topic; the bag has: /temperature (sensor_msgs/msg/Temperature)"
        ),
        "{e}"
    );
}

#[test]
fn truncated_bags_and_other_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (file, phrase) in [
        (
            "truncated.mcap",
            "truncated.mcap: the bag is cut short: the MCAP file ends in the middle of a record",
        ),
        (
            "truncated.bag",
            "truncated.bag: the bag is cut short: the record at byte 0 of the bz2-compressed chunk",
        ),
        ("calib.csv.gz", "calib.csv.gz: not a ROS bag"),
        (
            "truncated.db3",
            "truncated.db3: not a readable rosbag2 SQLite file",
        ),
        ("make_bags.py", "make_bags.py: not a ROS bag"),
    ] {
        let p = match file {
            // SQLite's file, cut short.
            "truncated.db3" => {
                let bytes = std::fs::read(data("still_db3/still_db3.db3")).unwrap();
                let p = dir.path().join("truncated.db3");
                std::fs::write(&p, &bytes[..30000]).unwrap();
                p
            }
            _ => data(file),
        };
        let o = run(&["calibrate", "--bag", p.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(65), "{file}: {e}");
        assert!(e.contains(phrase), "{file}: {e}");
        assert!(!e.contains("panicked"), "{file}: {e}");
    }
}

#[test]
fn a_bag_that_cannot_be_opened_is_a_failure_naming_it() {
    let o = run(&["calibrate", "--bag", "/nonexistent/rec.mcap"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("/nonexistent/rec.mcap: No such file"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn compressed_files_cut_short_are_data_errors() {
    let dir = tempfile::tempdir().unwrap();
    for f in [
        "calib_mcap_file_zstd/calib_mcap_file_zstd.mcap.zstd",
        "calib_db3_file_zstd/calib_db3_file_zstd.db3.zstd",
    ] {
        let bytes = std::fs::read(data(f)).unwrap();
        let cut = dir.path().join(Path::new(f).file_name().unwrap());
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let o = run(&["noise", "--bag", cut.to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(65), "{f}: {e}");
        assert!(
            e.contains("the zstd-compressed file is cut short or damaged"),
            "{f}: {e}"
        );
    }
}

#[test]
fn outputs_are_named_beside_the_bag_file_or_folder() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("session");
    std::fs::create_dir(&bag).unwrap();
    for f in ["metadata.yaml", "calib_mcap_file_zstd.mcap.zstd"] {
        std::fs::copy(data("calib_mcap_file_zstd").join(f), bag.join(f)).unwrap();
    }
    let with_slash = format!("{}/", bag.display());
    let o = run(&[
        "calibrate",
        "--bag",
        &with_slash,
        "--init-interval-duration",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in [
        "session.acc.params",
        "session.gyr.params",
        "session.params.json",
    ] {
        assert!(dir.path().join(name).is_file(), "{name}: {}", stdout(&o));
    }
}

#[test]
fn bag_options_need_a_bag_and_apply_refuses_one() {
    let o = run(&["noise", "--imu-file", "x.csv", "--topic", "/imu"]);
    assert_eq!(o.status.code(), Some(64), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--topic reads a ROS bag: give --bag"),
        "{}",
        stderr(&o)
    );
    let p = data("calib_zstd.mcap");
    let o = run(&[
        "apply",
        "--params",
        "a",
        "g",
        "--bag",
        p.to_str().unwrap(),
        "--out",
        "x",
    ]);
    assert_eq!(o.status.code(), Some(64), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("apply does not write bags"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn evaluate_takes_bags_as_calibration_and_test_recordings() {
    let p = data("calib_zstd.mcap");
    let t = data("calib.csv.gz");
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("eval.json");
    let o = run(&[
        "evaluate",
        "--calib-bag",
        p.to_str().unwrap(),
        "--calib-imu",
        t.to_str().unwrap(),
        "--test-bag",
        p.to_str().unwrap(),
        "--option-sets",
        "base",
        "--init-interval-duration",
        "10",
        "--discard",
        "5",
        "--still",
        "5",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("calib_zstd"), "{out}");
    // Only bags to test: the uncalibrated baseline takes their SI values as they are.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let b = &report["baseline"];
    let scale = |k: &str| b[k].as_f64().unwrap_or(f64::NAN);
    assert!((scale("acc_scale") - 1.0).abs() < 1e-12, "{b}");
    assert!((scale("gyr_scale") - 1.0).abs() < 1e-12, "{b}");
}

#[test]
fn a_driver_that_does_not_stamp_is_told_to_use_receive_stamps() {
    let p = data("zero_stamps.mcap");
    let o = run(&["noise", "--bag", p.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains(
            "zero_stamps.mcap topic /imu/data_raw: all 100 header stamps are 0.000000000 s: the \
             driver does not stamp its messages; use --stamp receive"
        ),
        "{e}"
    );
    let (got, _) = noise(&["--bag", p.to_str().unwrap(), "--stamp", "receive"]);
    assert_eq!(got, noise_text("still.csv"));
}

#[test]
fn a_message_recorded_twice_is_dropped_and_named_by_its_message_number() {
    let p = data("repeated.mcap");
    let dir = tempfile::tempdir().unwrap();
    // The still recording has no poses: calibrate fails after the reading, which is enough.
    let o = run(&[
        "calibrate",
        "--bag",
        p.to_str().unwrap(),
        "--out-dir",
        dir.path().to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert!(
        e.contains(
            "repeated.mcap topic /imu/data_raw: 1 repeated message dropped (duplicates of the \
             message before: the same stamp and values, written twice), the first on message 42"
        ),
        "{e}"
    );
}
