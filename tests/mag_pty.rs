//! The magnetometer through the real `imu-dumper record` on a pseudo-terminal: 9-axis text
//! lines (`mx,my,mz`, `_` on the lines without a reading) and WitMotion streams with `0x54`
//! frames, each recognised by `--format auto`, stopped with a signal or killed and recovered.
//! Every reading sent must be in `mag.txt` beside the accelerometer file, with the timestamp of
//! the sample it came with and the value sent.

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::{read_recording, read_triad_file, written_timestamp};
use imu_dumper::sample::{MagRecording, Recording};
use imu_dumper::sim::stream::{self, Damage, Stream, StreamFormat};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use nalgebra::Vector3;
use serialport::SerialPort;

mod common;
use common::{
    assert_all_valid_samples, calibration_session, pty, signal, spawn_record, wait_journal_quiet,
    write_fully, BIN,
};

const NINE_AXIS: &str = "t,ax,ay,az,gx,gy,gz,mx,my,mz";

/// A magnetometer at a quarter of the IMU's rate, each reading a millisecond after a sample
/// (so it rides on the next one), in raw counts that fit a WitMotion frame.
fn magnetometer(rec: &Recording) -> MagRecording {
    let mut m = MagRecording::default();
    for (k, &t) in rec.t_s.iter().enumerate().step_by(4) {
        let k = k as f64;
        m.push(
            t + 0.001,
            Vector3::new(k % 997.0 - 480.0, -312.0 + (k % 50.0), 1200.0 - k % 301.0),
        );
    }
    m
}

/// `(t, x, y, z)` of every line of `path`.
fn triad(path: &Path) -> Vec<(f64, Vector3<f64>)> {
    let f = read_triad_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    f.t_s.into_iter().zip(f.xyz).collect()
}

/// Every reading the stream delivers is in `dir/mag.txt`, in order, with the value sent (as
/// the format carries it: `sent`) and exactly the timestamp of the accelerometer line of the
/// sample it came with.
fn assert_mag_file(
    dir: &Path,
    s: &Stream,
    m: &MagRecording,
    sent: impl Fn(&Vector3<f64>) -> Vector3<f64>,
) {
    let (acc, _) = read_recording(&dir.join("acc.txt"), &dir.join("gyr.txt")).expect("files");
    let got = triad(&dir.join("mag.txt"));
    assert_eq!(got.len(), s.mag_valid.len(), "readings in mag.txt vs sent");
    assert!(got.len() > 50, "{} readings", got.len());
    for (k, &(j, i)) in s.mag_valid.iter().enumerate() {
        let row = s
            .valid
            .iter()
            .position(|&v| v == i)
            .expect("a valid sample");
        assert_eq!(got[k].1, sent(&m.mag_raw[j]), "reading {j}");
        assert_eq!(got[k].0, acc.t_s[row], "time of reading {j} (sample {i})");
    }
}

#[test]
fn nine_axis_text_lines_write_every_reading_to_mag_txt() {
    let sim = calibration_session(21);
    let rec = sim.recording.prefix(4000);
    let m = magnetometer(&rec);
    let cfg = TextConfig::parse(NINE_AXIS, TimeUnit::Us).expect("columns");
    let damage = Damage {
        banner: true,
        corrupt_every: Some(89),
        garbage_every: Some(41),
    };
    let s = stream::encode(
        &rec,
        &StreamFormat::Text(cfg),
        &damage,
        0.05,
        7.5,
        25.0,
        Some(&m),
    );
    let (mut master, slave) = pty();
    let port = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    // `--format auto`, the default: lines with `_` placeholders are text too.
    let child = spawn_record(
        &port,
        dir.path(),
        &[
            "--columns",
            NINE_AXIS,
            "--time-unit",
            "us",
            "--no-calibrate",
        ],
    );
    for c in &s.chunks {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(dir.path(), Duration::from_millis(1500));
    signal(&child, "-INT");
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    // `rec` is a prefix of the session: its indices are the session's.
    assert_all_valid_samples(dir.path(), &sim, &s.valid);
    assert_mag_file(dir.path(), &s, &m, |v| *v);
    // Device time: the reading's time is its sample's, from t = 0 at the first sample.
    let t0 = rec.t_s[s.valid[0]];
    let got = triad(&dir.path().join("mag.txt"));
    for (k, &(_, i)) in s.mag_valid.iter().enumerate() {
        assert!((got[k].0 - written_timestamp(rec.t_s[i] - t0)).abs() <= 2e-6);
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = format!(
        ", {} magnetometer readings in {}",
        s.mag_valid.len(),
        dir.path().join("mag.txt").display()
    );
    assert!(
        stdout.contains(&line),
        "the summary names the file: {stdout}"
    );
    assert!(!dir.path().join("acc.txt.journal").exists());
    drop(slave);
}

#[test]
fn witmotion_mag_frames_ride_on_their_samples_into_mag_txt() {
    // Host-time stamps: streamed in real time, a short stretch is enough.
    let sim = calibration_session(22);
    let rec = sim.recording.prefix(600);
    let m = magnetometer(&rec);
    let damage = Damage {
        banner: true,
        corrupt_every: Some(31),
        garbage_every: Some(17),
    };
    let s = stream::encode(
        &rec,
        &StreamFormat::Witmotion,
        &damage,
        0.01,
        0.0,
        24.5,
        Some(&m),
    );
    let (mut master, slave) = pty();
    let port = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    // `--format auto`: WitMotion is recognised with the 0x54 frames among the pairs.
    let child = spawn_record(&port, dir.path(), &["--no-calibrate"]);
    let start = Instant::now();
    for c in &s.chunks {
        let due = Duration::from_secs_f64(c.send_s);
        if let Some(w) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(w);
        }
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(dir.path(), Duration::from_millis(1500));
    signal(&child, "-TERM");
    let out = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("WitMotion frames (auto)"), "{stderr}");
    let (got, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    assert_eq!(got.len(), s.valid.len());
    // Raw int16 counts, as the frames carry them.
    assert_mag_file(dir.path(), &s, &m, |v| v.map(|x| x.round()));
    drop(slave);
}

#[test]
fn kill_9_then_recover_restores_the_mag_file() {
    let sim = calibration_session(23);
    let rec = sim.recording.prefix(6000);
    let m = magnetometer(&rec);
    let cfg = TextConfig::parse(NINE_AXIS, TimeUnit::Us).expect("columns");
    let s = stream::encode(
        &rec,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.05,
        1.0,
        25.0,
        Some(&m),
    );
    let (mut master, slave) = pty();
    let port = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut child = spawn_record(
        &port,
        dir.path(),
        &[
            "--format",
            "text",
            "--columns",
            NINE_AXIS,
            "--time-unit",
            "us",
            "--no-calibrate",
        ],
    );
    let half = s.chunks.len() / 2;
    for c in &s.chunks[..half] {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(dir.path(), Duration::from_millis(1500));
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    let mag_path = dir.path().join("mag.txt");
    assert!(!mag_path.exists(), "no final files after a kill");
    let st = Command::new(BIN)
        .arg("recover")
        .arg("--acc-file")
        .arg(dir.path().join("acc.txt"))
        .output()
        .expect("recover");
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (acc, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    let got = triad(&mag_path);
    // What the journal held: a reading is written after its sample, so the readings of the
    // samples recovered, but perhaps the last one's.
    let due: Vec<(usize, usize)> = s
        .mag_valid
        .iter()
        .copied()
        .filter(|&(_, i)| i < acc.len())
        .collect();
    assert!(
        got.len() == due.len() || got.len() + 1 == due.len(),
        "{} readings recovered, {} due",
        got.len(),
        due.len()
    );
    assert!(got.len() > 100, "{} readings", got.len());
    for (k, &(j, i)) in due.iter().take(got.len()).enumerate() {
        assert_eq!(got[k].1, m.mag_raw[j], "reading {j}");
        assert_eq!(got[k].0, acc.t_s[i], "time of reading {j}");
    }
    assert!(
        stdout.contains(&format!(
            ", {} magnetometer readings into {}",
            got.len(),
            mag_path.display()
        )),
        "{stdout}"
    );
    drop(slave);
}
