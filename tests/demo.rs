//! `imu-dumper demo`, the README's first command, through the real binary: the simulated IMU
//! on a pseudo-terminal, recorded and calibrated in process, with every sample kept, the
//! parameter files written, the recovered parameters near the simulated truth, and the end of
//! the stream never taken for a pulled cable. On a terminal it shows `record`'s live display.

use std::fs;
use std::path::Path;
use std::process::{Command, Output, Stdio};

mod common;
use common::{pty, read_terminal, stdout_on, BIN};

/// `demo` replayed at `speed` times real time.
fn demo(dir: &Path, stdout: Stdio, speed: &str) -> Output {
    Command::new(BIN)
        .args(["demo", "--speed", speed])
        .arg("--out-dir")
        .arg(dir)
        .arg("--lock-dir")
        .arg(dir)
        .env("NO_COLOR", "1")
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .stdout(stdout)
        .stderr(Stdio::piped())
        .output()
        .expect("run imu-dumper demo")
}

/// The three numbers of the line starting with `prefix` (`acc error: scale a b c ppm, ...`).
fn scale_errors_ppm(stdout: &str, prefix: &str) -> Vec<f64> {
    let line = stdout
        .lines()
        .find_map(|l| l.trim().strip_prefix(prefix))
        .unwrap_or_else(|| panic!("no line `{prefix}`:\n{stdout}"));
    let numbers = line.split(" ppm").next().unwrap_or_default();
    let v: Vec<f64> = numbers
        .split_whitespace()
        .map(|x| {
            x.parse()
                .unwrap_or_else(|_| panic!("not a number in `{line}`"))
        })
        .collect();
    assert_eq!(v.len(), 3, "{line}");
    v
}

#[test]
fn demo_records_every_sample_and_recovers_the_simulated_unit() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = demo(dir.path(), Stdio::piped(), "200");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "exit {:?}\n{stdout}\n{stderr}",
        out.status
    );
    // "demo: simulated IMU on /dev/pts/N (46301 samples, ...)": the clean stop keeps them all.
    let sent: usize = stdout
        .lines()
        .find_map(|l| l.strip_prefix("demo: simulated IMU on "))
        .and_then(|l| l.split_once(" ("))
        .and_then(|(_, r)| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no sample count:\n{stdout}"));
    for file in ["acc.txt", "gyr.txt"] {
        let text = fs::read_to_string(dir.path().join(file)).expect(file);
        assert_eq!(text.lines().count(), sent, "{file}");
    }
    for file in ["acc.txt.params", "gyr.txt.params", "acc.txt.params.json"] {
        let len = fs::metadata(dir.path().join(file)).map_or(0, |m| m.len());
        assert!(len > 0, "{file} missing or empty");
    }
    // The end of the replay is a stop, not a pulled cable.
    assert!(
        stdout.contains(", 0 disconnects)") && !stderr.contains("unplugged"),
        "{stdout}\n{stderr}"
    );
    // The accuracy bench's targets (tests/accuracy.rs asserts them over seeds).
    for e in scale_errors_ppm(&stdout, "acc error: scale ") {
        assert!(e.abs() <= 170.0, "acc scale error {e} ppm\n{stdout}");
    }
    for e in scale_errors_ppm(&stdout, "gyr error: scale ") {
        assert!(e.abs() <= 500.0, "gyr scale error {e} ppm\n{stdout}");
    }
    // Without a terminal, progress goes to the log.
    assert!(
        stderr.contains(&format!("recorded {sent} samples to ")),
        "{stderr}"
    );
}

#[test]
fn demo_on_a_terminal_shows_the_guided_display() {
    let dir = tempfile::tempdir().expect("temp dir");
    let (term_master, term_slave) = pty();
    let reader = read_terminal(term_master);
    // 50x, not 200x: the live figures come from a calibration after each pose (of a debug
    // build, on a machine the other tests load), which falls behind poses 25 ms apart and would
    // show no figures before the end; a person's session is 1x.
    let out = demo(dir.path(), stdout_on(&term_slave), "50");
    drop(term_slave);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{stderr}", out.status);
    let screen = reader.join().expect("terminal reader");
    // The redraw moves the cursor up over the live lines: it is the terminal display.
    assert!(screen.contains("\x1b[J"), "{screen}");
    assert!(screen.contains("\nnext: turn about "), "{screen}");
    assert!(
        screen.contains("acc scale ±") && screen.contains("ppm (target 150)"),
        "{screen}"
    );
    assert!(screen.contains("gyro scale ±"), "{screen}");
    assert!(screen.contains("up: +X ["), "{screen}");
    assert!(!screen.contains("unplugged"), "{screen}");
    assert!(screen.contains("recovered vs simulated truth:"), "{screen}");
}
