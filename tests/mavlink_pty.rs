//! A flight controller over MAVLink, end to end through a pseudo-terminal: the real
//! `imu-dumper record` on the slave side, fed MAVLink byte streams written by pymavlink (the
//! reference implementation) and by the simulator, and talking to a simulated autopilot that
//! accepts, refuses or ignores its rate request (`simulate --format mavlink --pty`).

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::read_recording;
use imu_dumper::io::params::load_calibration;
use imu_dumper::sim::autopilot::AutopilotConfig;
use imu_dumper::sim::stream::{self, Damage, StreamFormat};
use serialport::SerialPort;

mod common;
use common::{
    assert_all_valid_samples, calibration_session, pty, signal, spawn_record, write_fully, BIN,
};

/// Wait until `dir/acc.txt.journal` holds at least `bytes`.
fn wait_journal(dir: &Path, bytes: u64) {
    let j = dir.join("acc.txt.journal");
    let deadline = Instant::now() + Duration::from_secs(60);
    while Instant::now() < deadline {
        if std::fs::metadata(&j).map(|m| m.len()).unwrap_or(0) >= bytes {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("the recorder never wrote {bytes} bytes of journal");
}

fn stop(child: Child) -> (bool, String) {
    signal(&child, "-INT");
    let out = child.wait_with_output().expect("wait");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The simulator's MAVLink stream of a whole session (RAW_IMU of counts, heartbeats, a
/// banner, corrupted frames and garbage between them), recognised by `--format auto`: every
/// valid sample reaches the files and the calibration meets its targets.
#[test]
fn a_simulated_autopilot_session_is_recorded_whole_and_calibrated() {
    let sim = calibration_session(12);
    let damage = Damage {
        banner: true,
        corrupt_every: Some(97),
        garbage_every: Some(53),
    };
    let s = stream::encode(
        &sim.recording,
        &StreamFormat::Mavlink(AutopilotConfig::raw_counts()),
        &damage,
        0.05,
        3.25,
        25.0,
        None,
    );
    let (mut master, slave) = pty();
    let name = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let child = spawn_record(&name, dir.path(), &[]);
    for c in &s.chunks {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal(dir.path(), 64 * 1024);
    std::thread::sleep(Duration::from_secs(1));
    let (ok, err) = stop(child);
    assert!(ok, "{err}");
    assert!(
        err.contains("wire format: MAVLink, RAW_IMU of IMU 0: the first IMU message to arrive"),
        "{err}"
    );
    assert_all_valid_samples(dir.path(), &sim, &s.valid);
    let cal = load_calibration(
        &dir.path().join("acc.txt.params"),
        &dir.path().join("gyr.txt.params"),
    )
    .expect("calibration outputs");
    let e_acc = imu_dumper::eval::triad_errors(&cal.acc, &sim.truth.acc);
    let e_gyr = imu_dumper::eval::triad_errors(&cal.gyr, &sim.truth.gyr);
    assert!(e_acc.max_scale_ppm() < 300.0, "{e_acc:?}");
    assert!(e_gyr.max_scale_ppm() < 800.0, "{e_gyr:?}");
    drop(slave);
}

/// Frames pymavlink wrote (tests/data/mavlink/make_imu_stream.py): RAW_IMU of IMU 0 in v1 and
/// v2, SCALED_IMU2 and HIGHRES_IMU between them, garbage. `--format mavlink` takes RAW_IMU
/// (the first to arrive), says that HIGHRES_IMU arrives too, and writes exactly its values.
#[test]
fn frames_written_by_pymavlink_are_recorded_through_a_pty() {
    let bytes = include_bytes!("data/mavlink/imu_stream.bin");
    let (mut master, slave) = pty();
    let name = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let child = spawn_record(
        &name,
        dir.path(),
        &["--format", "mavlink", "--no-calibrate"],
    );
    // Torn into odd pieces, as a USB adapter delivers them.
    for piece in bytes.chunks(37) {
        write_fully(&mut master, piece);
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let (ok, err) = stop(child);
    assert!(ok, "{err}");
    assert!(
        err.contains("HIGHRES_IMU arrives for the same IMU too: RAW_IMU is recorded"),
        "{err}"
    );
    let (rec, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    let ks: Vec<f64> = (0..10).chain([100, 101, 70]).map(f64::from).collect();
    assert_eq!(rec.len(), ks.len());
    for (i, k) in ks.iter().enumerate() {
        assert_eq!(
            [rec.acc_raw[i].x, rec.acc_raw[i].y, rec.acc_raw[i].z],
            [*k, -k, 1000.0]
        );
        assert_eq!(
            [rec.gyr_raw[i].x, rec.gyr_raw[i].y, rec.gyr_raw[i].z],
            [2.0 * k, -3.0, 4.0]
        );
    }
    drop(slave);
}

/// `record --mavlink-rate 200` against `simulate --format mavlink --pty` whose autopilot
/// streams RAW_IMU at 50 Hz and answers as `answer` says: what the recorder said, and the
/// requests the autopilot heard (its last log line).
fn rate_session(answer: &str) -> (String, String, Vec<(u32, f32)>) {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut sim = Command::new(BIN)
        .args(["simulate", "--session", "still", "--duration", "9", "--pty"])
        .args(["--format", "mavlink", "--stream-rate", "50"])
        .args(["--autopilot-answer", answer])
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start simulate");
    let mut line = String::new();
    BufReader::new(sim.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("the pty's name");
    let port = line.trim().to_owned();
    assert!(port.starts_with("/dev/"), "{line:?}");
    let rec = spawn_record(
        &port,
        dir.path(),
        &[
            "--format",
            "mavlink",
            "--mavlink-rate",
            "200",
            "--no-calibrate",
        ],
    );
    std::thread::sleep(Duration::from_secs(7));
    let (ok, said) = stop(rec);
    assert!(ok, "{answer}: {said}");
    let status = sim.wait().expect("wait simulate");
    let mut sim_log = String::new();
    sim.stderr
        .take()
        .expect("stderr")
        .read_to_string(&mut sim_log)
        .expect("simulate's log");
    assert!(status.success(), "{sim_log}");
    let heard = sim_log
        .lines()
        .find_map(|l| l.split_once("rate requests heard: "))
        .map(|(_, r)| r.to_owned())
        .unwrap_or_default();
    let requests = heard
        .trim_matches(|c| c == '[' || c == ']')
        .split("), (")
        .filter(|p| !p.is_empty())
        .filter_map(|p| {
            let (id, us) = p.trim_matches(|c| c == '(' || c == ')').split_once(", ")?;
            Some((id.parse().ok()?, us.parse().ok()?))
        })
        .collect();
    let (acc, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    (said, format!("{} samples", acc.len()), requests)
}

/// The rate the recorder said RAW_IMU arrives at (host time: a little jitter).
fn rate_said(said: &str) -> f64 {
    said.lines()
        .find_map(|l| l.split_once("RAW_IMU arrives at "))
        .and_then(|(_, r)| r.split_once(" Hz"))
        .and_then(|(hz, _)| hz.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no rate said: {said}"))
}

#[test]
fn an_autopilot_that_accepts_the_rate_request_sends_at_the_rate_and_gets_its_default_back() {
    let (said, _, requests) = rate_session("accept");
    assert!(
        said.contains("asked the autopilot (system 1, component 1) for RAW_IMU at 200 Hz"),
        "{said}"
    );
    assert!(
        said.contains("the autopilot accepted the RAW_IMU rate"),
        "{said}"
    );
    let rate = rate_said(&said);
    assert!((rate - 200.0).abs() < 10.0, "{rate} Hz\n{said}");
    assert!(!said.contains("set the module to at least"), "{said}");
    // The request, then the default (interval 0) at the stop.
    assert_eq!(requests, [(27, 5000.0), (27, 0.0)], "{said}");
}

#[test]
fn an_autopilot_that_refuses_or_never_answers_is_said_so_and_its_rate_recorded() {
    let (said, _, requests) = rate_session("refuse");
    assert!(
        said.contains("the autopilot refused the RAW_IMU rate (MAV_RESULT_DENIED)"),
        "{said}"
    );
    assert!((rate_said(&said) - 50.0).abs() < 3.0, "{said}");
    assert!(
        said.contains(" Hz (asked 200 Hz)\n"),
        "no 'less than asked' after a refusal: {said}"
    );
    assert_eq!(
        requests,
        [(27, 5000.0)],
        "nothing to give back after a refusal"
    );

    let (said, _, requests) = rate_session("silent");
    assert!(
        said.contains("the autopilot did not answer 3 requests for the RAW_IMU rate"),
        "{said}"
    );
    assert!((rate_said(&said) - 50.0).abs() < 3.0, "{said}");
    assert_eq!(
        requests,
        [(27, 5000.0), (27, 5000.0), (27, 5000.0), (27, 0.0)],
        "three tries, then the default asked back at the stop in case it took effect"
    );
}

/// A whole calibration session as pymavlink wrote it (tests/data/mavlink/
/// make_session_stream.py: RAW_IMU of a simulated session at 100 Hz, ATTITUDE and HEARTBEAT
/// between), through the pty as fast as it goes: every RAW_IMU is recorded, and the
/// calibration after the stop is the session's true one within four of its reported sigmas.
#[test]
fn a_session_written_by_pymavlink_is_recorded_and_calibrated() {
    let gz = include_bytes!("data/mavlink/session_stream.bin.gz");
    let mut bytes = Vec::new();
    flate2::read::GzDecoder::new(&gz[..])
        .read_to_end(&mut bytes)
        .expect("gunzip");
    let frames: usize = include_str!("data/mavlink/session_stream.txt")
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .expect("the frame count");
    let (mut master, slave) = pty();
    let name = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let child = spawn_record(&name, dir.path(), &["--format", "mavlink"]);
    for piece in bytes.chunks(4096) {
        write_fully(&mut master, piece);
    }
    wait_journal(dir.path(), 256 * 1024);
    std::thread::sleep(Duration::from_secs(2));
    let (ok, err) = stop(child);
    assert!(ok, "{err}");
    let (rec, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    assert_eq!(rec.len(), frames, "{err}");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mavlink");
    let truth = load_calibration(
        &data.join("session.acc.truth"),
        &data.join("session.gyr.truth"),
    )
    .expect("truth");
    let cal = load_calibration(
        &dir.path().join("acc.txt.params"),
        &dir.path().join("gyr.txt.params"),
    )
    .expect("calibration outputs");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("acc.txt.params.json")).expect("report"),
    )
    .expect("report JSON");
    for (triad, got, want) in [
        ("accelerometer", &cal.acc, &truth.acc),
        ("gyroscope", &cal.gyr, &truth.gyr),
    ] {
        let e = imu_dumper::eval::triad_errors(got, want);
        let sd = &report[triad]["std_dev"]["scale"];
        let scale = &report[triad]["params"]["scale"];
        for i in 0..3 {
            let (Some(sd), Some(k)) = (sd[i].as_f64(), scale[i].as_f64()) else {
                panic!("{triad}: no scale sigma in the report");
            };
            let sigma_ppm = sd / k * 1e6;
            assert!(
                e.scale_ppm[i].abs() < 4.0 * sigma_ppm,
                "{triad} axis {i}: {:.0} ppm off, sigma {sigma_ppm:.0} ppm",
                e.scale_ppm[i]
            );
        }
    }
    drop(slave);
}
