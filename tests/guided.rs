//! The guided session through the real binary: the live calibration's accuracy on the terminal
//! and in the log, the stop once the accuracy targets are met, and the end at the most poses
//! with the missed target named; a magnetometer's live line and its field directions on the map.
//! The IMU is a simulated session streamed into a pseudo-terminal; the display's terminal is a
//! second one.

use std::fs;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use imu_dumper::sim::stream::{self, Damage, StreamFormat};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use serialport::SerialPort;

mod common;
use common::{calibration_session, pty, read_terminal, stdout_on, stream_until, text_stream, BIN};

fn spawn_record(port: &str, dir: &Path, extra: &[&str], stdout: Stdio) -> Child {
    Command::new(BIN)
        .arg("record")
        .args(["--port", port])
        .arg("--acc-file")
        .arg(dir.join("acc.txt"))
        .arg("--gyr-file")
        .arg(dir.join("gyr.txt"))
        .args(["--recover", "never", "--time-unit", "us"])
        .arg("--lock-dir")
        .arg(dir)
        .args(extra)
        .env("NO_COLOR", "1")
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .expect("start imu-dumper record")
}

/// Stream simulated session `seed` at 25x into `record` with `extra` until it exits.
fn session(seed: u64, extra: &[&str], stdout: Stdio, dir: &Path) -> Output {
    let sim = calibration_session(seed);
    stream_session(text_stream(&sim, 2.0), extra, stdout, dir)
}

/// Stream `s` at 25x into `record` with `extra` until it exits.
fn stream_session(s: stream::Stream, extra: &[&str], stdout: Stdio, dir: &Path) -> Output {
    let (mut master, slave) = pty();
    let name = slave.name().expect("slave name");
    let child = spawn_record(&name, dir, extra, stdout);
    let done = Arc::new(AtomicBool::new(false));
    let stop = Arc::clone(&done);
    let writer = std::thread::spawn(move || {
        stream_until(&mut master, &s.chunks, 25.0, &stop);
        master
    });
    let out = wait(child, Duration::from_secs(120));
    done.store(true, Ordering::Relaxed);
    let _master = writer.join().expect("writer");
    drop(slave);
    out
}

/// Wait for `child`, killing it after `limit`.
fn wait(mut child: Child, limit: Duration) -> Output {
    let deadline = Instant::now() + limit;
    while Instant::now() < deadline {
        if child.try_wait().expect("try_wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let out = child.wait_with_output().expect("output");
    panic!(
        "record did not end in {limit:?}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Standard output and error of a run that must have exited 0.
fn succeeded(out: &Output) -> (String, String) {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    (String::from_utf8_lossy(&out.stdout).into_owned(), stderr)
}

/// The captured poses of the final calibration (static intervals but the initial one) and the
/// largest scale sigma of each sensor, ppm, from the JSON report.
fn final_figures(dir: &Path) -> (usize, f64, f64) {
    let text = fs::read_to_string(dir.join("acc.txt.params.json")).expect("report");
    let r: serde_json::Value = serde_json::from_str(&text).expect("json");
    let largest = |sensor: &str| {
        let scale = &r[sensor]["params"]["scale"];
        let sd = &r[sensor]["std_dev"]["scale"];
        (0..3)
            .map(|i| {
                sd[i].as_f64().expect("a scale sigma") / scale[i].as_f64().expect("a scale").abs()
                    * 1e6
            })
            .fold(0.0, f64::max)
    };
    let n = r["accelerometer"]["n_intervals"]
        .as_u64()
        .expect("n_intervals") as usize;
    (n - 1, largest("accelerometer"), largest("gyroscope"))
}

#[test]
fn auto_stop_ends_the_session_once_the_targets_are_met() {
    let dir = tempfile::tempdir().expect("temp dir");
    // Targets a dozen poses of this session reach: the 40 poses it has are not all needed.
    let out = session(
        31,
        &[
            "--auto-stop",
            "--min-poses",
            "12",
            "--target-acc-ppm",
            "300",
            "--target-gyr-ppm",
            "1500",
        ],
        Stdio::piped(),
        dir.path(),
    );
    let (stdout, stderr) = succeeded(&out);
    let met = stdout
        .lines()
        .find_map(|l| {
            l.strip_prefix("accuracy targets met at pose ")
                .and_then(|r| r.strip_suffix(": stopping"))
        })
        .unwrap_or_else(|| panic!("no stop by target:\n{stdout}\n{stderr}"));
    let at: usize = met.parse().expect("a pose number");
    assert!((12..40).contains(&at), "stopped at pose {at}");
    // Without a terminal, the live figures are log lines.
    assert!(
        stderr.contains("live calibration: pose ") && stderr.contains("(target 1500)"),
        "{stderr}"
    );
    let (poses, acc_ppm, gyr_ppm) = final_figures(dir.path());
    assert!(
        poses >= at && poses < 40,
        "{poses} poses in the final calibration"
    );
    assert!(
        acc_ppm <= 300.0 && gyr_ppm <= 1500.0,
        "final sigmas {acc_ppm} {gyr_ppm} ppm"
    );
    assert!(!stderr.contains("accuracy targets not met"), "{stderr}");
}

#[test]
fn the_most_poses_end_the_session_with_the_missed_target_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = session(
        32,
        &[
            "--auto-stop",
            "--poses",
            "14",
            "--min-poses",
            "10",
            // Only the gyroscope's target is out of reach: at 14 poses the accelerometer's
            // sigma (about 190 ppm with its small-sample factor) misses the default too.
            "--target-acc-ppm",
            "1000",
            "--target-gyr-ppm",
            "1",
        ],
        Stdio::piped(),
        dir.path(),
    );
    let (stdout, stderr) = succeeded(&out);
    assert!(
        stdout.contains("14 poses, the most of a session, before the targets: gyro scale ±"),
        "{stdout}"
    );
    // What the stream delivered while the recorder stopped is kept: a pose or two more.
    let (poses, _, _) = final_figures(dir.path());
    assert!((14..=17).contains(&poses), "{poses} poses");
    let warning = stderr
        .lines()
        .find(|l| l.contains("accuracy targets not met after"))
        .unwrap_or_else(|| panic!("no warning:\n{stderr}"));
    assert!(
        warning.contains(&format!("after {poses} poses: gyro scale ±"))
            && warning.contains("(target 1);"),
        "{warning}"
    );
    assert!(
        !warning.contains("acc scale"),
        "the accelerometer met its target: {warning}"
    );
}

#[test]
fn the_terminal_shows_the_live_accuracy_next_to_the_targets() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (term_master, term_slave) = pty();
    let screen = read_terminal(term_master);
    let out = session(33, &["--auto-stop"], stdout_on(&term_slave), dir.path());
    drop(term_slave);
    let (_, stderr) = succeeded(&out);
    let screen = screen.join().expect("terminal reader");
    // The redraw moves the cursor up over the live lines: it is a terminal display.
    assert!(screen.contains("\x1b[J"), "{screen}");
    let acc = screen
        .find("acc scale ±")
        .unwrap_or_else(|| panic!("no accuracy line:\n{screen}"));
    assert!(
        screen[acc..].contains("ppm (target 150), misalignment ±"),
        "{screen}"
    );
    assert!(
        screen.contains("gyro scale ±") && screen.contains("(target 500)"),
        "{screen}"
    );
    assert!(screen.contains("accuracy targets met at pose "), "{screen}");
    // On a terminal, the figures are not repeated as log lines.
    assert!(!stderr.contains("live calibration: pose"), "{stderr}");
}

/// The faces' counts of a map line (`field: +X [3] -X [ ] ...`), `*` read as 10.
fn face_counts(line: &str) -> Vec<usize> {
    line.split('[')
        .skip(1)
        .map(|f| match f.chars().next() {
            Some(c @ '1'..='9') => (c as u8 - b'0') as usize,
            Some('*') => 10,
            _ => 0,
        })
        .collect()
}

#[test]
fn a_magnetometer_adds_its_live_line_and_the_fields_directions_to_the_map() {
    const NINE_AXIS: &str = "t,ax,ay,az,gx,gy,gz,mx,my,mz";
    let sim = calibration_session(34);
    let mag = &sim
        .mag
        .as_ref()
        .expect("a simulated magnetometer")
        .recording;
    let cfg = TextConfig::parse(NINE_AXIS, TimeUnit::Us).expect("columns");
    let s = stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.05,
        2.0,
        25.0,
        Some(mag),
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let (term_master, term_slave) = pty();
    let screen = read_terminal(term_master);
    let out = stream_session(
        s,
        &["--columns", NINE_AXIS, "--auto-stop", "--poses", "24"],
        stdout_on(&term_slave),
        dir.path(),
    );
    drop(term_slave);
    let (_, stderr) = succeeded(&out);
    let screen = screen.join().expect("terminal reader");
    // Before its fewest poses the magnetometer's line says what it waits for.
    let need = imu_dumper::calib::mag::MIN_POSES;
    assert!(screen.contains("mag: not yet ("), "{screen}");
    assert!(screen.contains(&format!(" of {need} poses)")), "{screen}");
    let mag_line = screen
        .rfind("mag rotation ±")
        .map(|i| screen[i..].lines().next().unwrap_or(""))
        .unwrap_or_else(|| panic!("no magnetometer line:\n{screen}"));
    assert!(
        mag_line.contains(" deg, field coverage 0.") && mag_line.contains("(uniform 0.333), "),
        "{mag_line}"
    );
    // The map's field line, below its up line; the newest counts every pose the fit used
    // (the session's poses turn the field through several faces).
    let field = screen
        .rfind("field: +X [")
        .map(|i| screen[i..].lines().next().unwrap_or(""))
        .unwrap_or_else(|| panic!("no field line:\n{screen}"));
    let counts = face_counts(field);
    assert_eq!(counts.len(), 6, "{field}");
    let used: usize = mag_line
        .split(", ")
        .last()
        .and_then(|p| p.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("poses in {mag_line}"));
    assert!(used >= need, "{mag_line}");
    // Each used pose counts once (`*`, ten or more, read as ten).
    let sum: usize = counts.iter().sum();
    if counts.contains(&10) {
        assert!(sum <= used, "{field} vs {mag_line}");
    } else {
        assert_eq!(sum, used, "{field} vs {mag_line}");
    }
    assert!(counts.iter().filter(|c| **c > 0).count() >= 3, "{field}");
    let up = screen[..screen.rfind("field: +X [").unwrap_or(0)]
        .rfind("up: +X [")
        .expect("the up line above it");
    assert!(screen[up..]
        .lines()
        .nth(1)
        .is_some_and(|l| l.starts_with("field:")));
    // The stop's calibration wrote the magnetometer's parameters beside the others.
    assert!(dir.path().join("mag.txt.params").exists(), "{stderr}");
}
