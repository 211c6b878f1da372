//! The real `imu-dumper record` on the slave side of a pseudo-terminal, fed recorded byte
//! streams by the test on the master side, stopped with real signals.

use std::fs;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::read_recording;
use imu_dumper::io::params::load_calibration;
use imu_dumper::sim::stream::{self, Damage, StreamFormat};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use serialport::SerialPort;

mod common;
use common::{
    assert_all_valid_samples, calibration_session, pty, signal, spawn_record, wait_journal_quiet,
    write_fully,
};

/// Wait until the journal holds records: the recorder is up and reading.
fn wait_journal_growing(dir: &Path) {
    let j = dir.join("acc.txt.journal");
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        if fs::metadata(&j).map(|m| m.len()).unwrap_or(0) > 64 * 1024 {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("the recorder never started writing its journal");
}

fn text_format() -> TextConfig {
    TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns")
}

#[test]
fn sigint_writes_every_valid_sample_and_calibrates() {
    let sim = calibration_session(11);
    let cfg = text_format();
    let damage = Damage {
        banner: true,
        corrupt_every: Some(97),
        garbage_every: Some(53),
    };
    let s = stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &damage,
        0.05,
        3.25,
        25.0,
        None,
    );
    let (mut master, slave) = pty();
    let slave_name = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let child = spawn_record(&slave_name, dir.path(), &["--time-unit", "us"]);
    for c in &s.chunks {
        write_fully(&mut master, &c.bytes);
    }
    // The recorder must have started reading (the journal grows), but the tail of the stream
    // may still sit in the tty buffer when the signal comes: a clean stop drains it.
    wait_journal_growing(dir.path());
    signal(&child, "-INT");
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{err}", out.status);
    assert_all_valid_samples(dir.path(), &sim, &s.valid);
    assert!(
        !dir.path().join("acc.txt.journal").exists(),
        "journal removed after a clean stop"
    );
    let cal = load_calibration(
        &dir.path().join("acc.txt.params"),
        &dir.path().join("gyr.txt.params"),
    )
    .expect("calibration outputs");
    let e_acc = imu_dumper::eval::triad_errors(&cal.acc, &sim.truth.acc);
    let e_gyr = imu_dumper::eval::triad_errors(&cal.gyr, &sim.truth.gyr);
    // Single seed, a few lost (corrupted) samples: the targets with a margin.
    assert!(e_acc.max_scale_ppm() < 300.0, "{e_acc:?}");
    assert!(e_gyr.max_scale_ppm() < 800.0, "{e_gyr:?}");
    let report = fs::read_to_string(dir.path().join("acc.txt.params.json")).expect("report");
    assert!(
        report.contains("\"provenance\""),
        "the report records provenance"
    );
    drop(slave);
}

#[test]
fn sigterm_stops_a_witmotion_recording_without_losing_samples() {
    // Host-time format: streamed in real time, a short stretch is enough to check the data.
    let sim = calibration_session(12);
    let n = 600; // 3 s at 200 Hz
    let mut rec = sim.recording.clone();
    rec.t_s.truncate(n);
    rec.acc_raw.truncate(n);
    rec.gyr_raw.truncate(n);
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
        None,
    );
    let (mut master, slave) = pty();
    let slave_name = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let child = spawn_record(
        &slave_name,
        dir.path(),
        &["--format", "witmotion", "--no-calibrate"],
    );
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
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (got, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    assert_eq!(got.len(), s.valid.len());
    for (k, &i) in s.valid.iter().enumerate() {
        assert_eq!(got.acc_raw[k], rec.acc_raw[i]);
        assert_eq!(got.gyr_raw[k], rec.gyr_raw[i]);
    }
    // Host-time stamps: strictly increasing, about 5 ms apart on average.
    assert!(got.t_s.windows(2).all(|w| w[1] > w[0]));
    let mean_dt = got.duration_s() / (got.len() - 1) as f64;
    assert!((mean_dt - 0.005).abs() < 0.0015, "mean step {mean_dt}");
    drop(slave);
}

#[test]
fn kill_9_loses_at_most_a_second_once_recovered() {
    let sim = calibration_session(13);
    let cfg = text_format();
    let s = stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.05,
        1.0,
        25.0,
        None,
    );
    let (mut master, slave) = pty();
    let slave_name = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut child = spawn_record(
        &slave_name,
        dir.path(),
        &["--time-unit", "us", "--no-calibrate"],
    );
    // Send the first half, let it be read, kill -9.
    let half = s.chunks.len() / 2;
    for c in &s.chunks[..half] {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(dir.path(), Duration::from_millis(1500));
    child.kill().expect("SIGKILL");
    let _ = child.wait();
    assert!(
        !dir.path().join("acc.txt").exists(),
        "no final files after a kill"
    );
    let st = Command::new(env!("CARGO_BIN_EXE_imu-dumper"))
        .arg("recover")
        .arg("--acc-file")
        .arg(dir.path().join("acc.txt"))
        .output()
        .expect("recover");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let (got, _) =
        read_recording(&dir.path().join("acc.txt"), &dir.path().join("gyr.txt")).expect("files");
    // Everything sent before the kill, except at most one second of sample time.
    let sent = s.chunks[..half]
        .iter()
        .map(|c| c.bytes.iter().filter(|b| **b == b'\n').count())
        .sum::<usize>();
    let lost = sent - got.len();
    assert!(
        lost as f64 <= 200.0,
        "lost {lost} samples (> 1 s at 200 Hz)"
    );
    for k in 0..got.len() {
        assert_eq!(got.acc_raw[k], sim.recording.acc_raw[k]);
    }
    drop(slave);
}

#[test]
fn unplug_and_replug_at_the_same_path_loses_nothing_recorded() {
    use std::os::unix::fs::symlink;
    let sim = calibration_session(14);
    let cfg = text_format();
    let s = stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.05,
        5.0,
        25.0,
        None,
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let link = dir.path().join("imu");
    let (mut master1, slave1) = pty();
    symlink(slave1.name().expect("name"), &link).expect("symlink");
    let link_s = link.to_string_lossy().into_owned();
    let child = spawn_record(
        &link_s,
        dir.path(),
        &["--time-unit", "us", "--no-calibrate"],
    );
    let half = s.chunks.len() / 2;
    for c in &s.chunks[..half] {
        write_fully(&mut master1, &c.bytes);
    }
    wait_journal_quiet(dir.path(), Duration::from_millis(800));
    // Unplug: the pty disappears; a /dev/pts/N never comes back, so the "device" reappears as
    // a new pty behind the same stable path.
    drop(master1);
    drop(slave1);
    std::thread::sleep(Duration::from_millis(300));
    let (mut master2, slave2) = pty();
    let tmp = dir.path().join("imu.new");
    symlink(slave2.name().expect("name"), &tmp).expect("symlink");
    fs::rename(&tmp, &link).expect("re-point");
    // Give the reader time to reopen (back-off up to 2 s) before the rest arrives.
    std::thread::sleep(Duration::from_millis(2500));
    for c in &s.chunks[half..] {
        write_fully(&mut master2, &c.bytes);
    }
    wait_journal_quiet(dir.path(), Duration::from_millis(1500));
    signal(&child, "-INT");
    let out = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("unplugged"),
        "the unplug is shown: {stdout}"
    );
    assert!(stdout.contains("1 disconnects"), "{stdout}");
    let all: Vec<usize> = (0..sim.recording.len()).collect();
    assert_all_valid_samples(dir.path(), &sim, &all);
    drop(slave2);
}
