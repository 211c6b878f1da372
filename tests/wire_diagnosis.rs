//! Wrong wire settings through the real binary: `imu-dumper simulate --pty` streams a simulated
//! IMU, `imu-dumper record` reads it with the wrong `--format` (or `--columns`, or garbage as a
//! wrong baud rate gives) and must say so within about a second of the first bytes, in its log
//! (no terminal) and in systemd's STATUS=, and end with a stop message in plain words.
//! `--format auto` must record every valid sample of both formats.

use std::io::{BufRead, BufReader, Read};
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::read_recording;
use imu_dumper::sim::stream::{self, Damage, StreamFormat};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use serialport::SerialPort;

mod common;
use common::{calibration_session, pty, signal, wait_journal_quiet, write_until, BIN};

/// Lines of a child's output as they arrive, with their arrival time.
#[derive(Clone, Default)]
struct Lines(Arc<Mutex<Vec<(Instant, String)>>>);

impl Lines {
    fn collect(r: impl Read + Send + 'static) -> Lines {
        let lines = Lines::default();
        let got = Arc::clone(&lines.0);
        std::thread::spawn(move || {
            for line in BufReader::new(r).lines() {
                let Ok(line) = line else { return };
                got.lock().expect("lock").push((Instant::now(), line));
            }
        });
        lines
    }

    fn all(&self) -> Vec<(Instant, String)> {
        self.0.lock().expect("lock").clone()
    }

    fn text(&self) -> String {
        self.all()
            .into_iter()
            .map(|(_, l)| l + "\n")
            .collect::<String>()
    }

    /// The first line containing `what`, waiting up to `limit` for it.
    fn wait_for(&self, what: &str, limit: Duration) -> (Instant, String) {
        let deadline = Instant::now() + limit;
        loop {
            if let Some(found) = self.all().into_iter().find(|(_, l)| l.contains(what)) {
                return found;
            }
            assert!(
                Instant::now() < deadline,
                "no line with {what:?} within {limit:?}; got:\n{}",
                self.text()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// `imu-dumper simulate --pty`: the child and the pty it streams to.
fn simulate_pty(args: &[&str]) -> (Child, String) {
    let mut child = Command::new(BIN)
        .args([
            "simulate",
            "--pty",
            "--session",
            "still",
            "--duration",
            "60",
        ])
        .args(args)
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start imu-dumper simulate");
    let stdout = child.stdout.take().expect("stdout");
    let mut path = String::new();
    BufReader::new(stdout)
        .read_line(&mut path)
        .expect("the pty path");
    let path = path.trim().to_owned();
    assert!(path.starts_with("/dev/"), "simulate printed {path:?}");
    (child, path)
}

fn spawn_record(port: &str, dir: &Path, extra: &[&str], notify: Option<&Path>) -> Child {
    let mut cmd = Command::new(BIN);
    cmd.arg("record")
        .args(["--port", port])
        .arg("--acc-file")
        .arg(dir.join("acc.txt"))
        .arg("--gyr-file")
        .arg(dir.join("gyr.txt"))
        .args(["--recover", "never", "--no-calibrate"])
        .args(extra)
        .env("NO_COLOR", "1")
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .env_remove("NOTIFY_SOCKET")
        .env_remove("JOURNAL_STREAM")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if let Some(sock) = notify {
        cmd.env("NOTIFY_SOCKET", sock);
    }
    cmd.spawn().expect("start imu-dumper record")
}

/// What a service manager would receive on `NOTIFY_SOCKET`.
fn notify_socket(path: &Path) -> Lines {
    let sock = UnixDatagram::bind(path).expect("bind the notify socket");
    sock.set_read_timeout(Some(Duration::from_millis(100)))
        .expect("timeout");
    let lines = Lines::default();
    let got = Arc::clone(&lines.0);
    std::thread::spawn(move || {
        let mut buf = vec![0u8; 4096];
        loop {
            match sock.recv(&mut buf) {
                Ok(n) => {
                    let text = String::from_utf8_lossy(&buf[..n]).into_owned();
                    let mut g = got.lock().expect("lock");
                    for l in text.lines().filter(|l| !l.is_empty()) {
                        g.push((Instant::now(), l.to_owned()));
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => return,
            }
        }
    });
    lines
}

/// The seconds the recorder reports in `no sample in the first 1.0 s of the stream (...)`.
fn reported_seconds(line: &str) -> f64 {
    let rest = line
        .split("no sample in the first ")
        .nth(1)
        .unwrap_or_else(|| panic!("not a first diagnosis: {line}"));
    rest.split(' ')
        .next()
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no seconds in {line}"))
}

/// Diagnosis test: `record extra...` on the stream `simulate sim_args...` sends, until the
/// first diagnosis; then SIGINT. Returns (the diagnosis line, the stop message, STATUS= lines).
fn diagnose(sim_args: &[&str], extra: &[&str]) -> (String, String, Vec<String>) {
    let (mut sim, port) = simulate_pty(sim_args);
    let dir = tempfile::tempdir().expect("temp dir");
    let sock = dir.path().join("notify.sock");
    let manager = notify_socket(&sock);
    let mut rec = spawn_record(&port, dir.path(), extra, Some(&sock));
    let stderr = Lines::collect(rec.stderr.take().expect("stderr"));
    let _stdout = Lines::collect(rec.stdout.take().expect("stdout"));
    let (opened, _) = stderr.wait_for("recording from", Duration::from_secs(30));
    let (said, line) = stderr.wait_for("no sample in the first", Duration::from_secs(30));
    // The recorder's own timing: within 2 s of the first bytes (it says 1.0 s and a read).
    let s = reported_seconds(&line);
    assert!((1.0..=2.0).contains(&s), "{line}");
    // And by the wall clock, with a wide margin for a busy machine.
    assert!(
        said - opened < Duration::from_secs(10),
        "{:?} after the port opened",
        said - opened
    );
    assert!(line.contains("WARN"), "a warning: {line}");
    let status_wanted = "STATUS=no sample: ";
    manager.wait_for(status_wanted, Duration::from_secs(10));
    signal(&rec, "-INT");
    let deadline = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(st) = rec.try_wait().expect("wait") {
            break st;
        }
        assert!(Instant::now() < deadline, "record did not stop");
        std::thread::sleep(Duration::from_millis(50));
    };
    let _ = sim.kill();
    let _ = sim.wait();
    // Let the reader threads drain the pipes.
    std::thread::sleep(Duration::from_millis(200));
    assert!(!status.success(), "nothing recorded is a failure");
    let (_, stop) = stderr.wait_for("no sample was recorded", Duration::from_secs(5));
    assert!(
        !dir.path().join("acc.txt").exists() && !dir.path().join("acc.txt.journal").exists(),
        "no files for nothing"
    );
    let statuses = manager
        .all()
        .into_iter()
        .filter_map(|(_, l)| l.strip_prefix("STATUS=").map(str::to_owned))
        .collect();
    (line, stop, statuses)
}

/// A stop message in plain words: counts and advice, no Rust debug output.
fn assert_plain(stop: &str) {
    for debug in ["DecodeStats", "{", "}", "skipped_lines", "Some("] {
        assert!(!stop.contains(debug), "debug output in {stop:?}");
    }
    assert!(stop.contains(" bytes received, "), "{stop}");
}

#[test]
fn text_read_as_witmotion_is_diagnosed_within_two_seconds() {
    let (line, stop, statuses) = diagnose(
        &["--format", "text", "--columns", "t,ax,ay,az,gx,gy,gz"],
        &["--format", "witmotion"],
    );
    let advice = "the stream looks like text lines (7 numbers a line): try --format text \
                  --columns t,ax,ay,az,gx,gy,gz";
    assert!(line.ends_with(advice), "{line}");
    assert!(
        statuses
            .iter()
            .any(|s| s == &format!("no sample: {advice}")),
        "{statuses:?}"
    );
    assert_plain(&stop);
    assert!(
        stop.contains("valid WitMotion frames")
            && stop.contains(
                "; the stream looked like text lines (7 numbers a line): try --format text"
            ),
        "{stop}"
    );
    // The last status says how it ended, in the same words.
    let last = statuses.last().expect("a last status");
    assert!(
        last.starts_with("failed: no sample was recorded: "),
        "{last}"
    );
}

#[test]
fn witmotion_read_as_text_is_diagnosed() {
    let (line, stop, _) = diagnose(&["--format", "witmotion"], &["--format", "text"]);
    assert!(
        line.ends_with("the stream looks like WitMotion frames: try --format witmotion"),
        "{line}"
    );
    assert_plain(&stop);
    assert!(
        stop.contains("lines that were not a sample of --columns t,ax,ay,az,gx,gy,gz")
            && stop.ends_with("the stream looked like WitMotion frames: try --format witmotion"),
        "{stop}"
    );
}

#[test]
fn a_wrong_column_count_shows_a_line() {
    let (line, stop, _) = diagnose(
        &[
            "--format",
            "text",
            "--columns",
            "t,ax,ay,az,gx,gy,gz,temp,_",
        ],
        &["--format", "text", "--columns", "t,ax,ay,az,gx,gy,gz"],
    );
    let what = "a line has 9 numbers but --columns names 7: `";
    let shown = line
        .split(what)
        .nth(1)
        .and_then(|r| r.split('`').next())
        .unwrap_or_else(|| panic!("{line}"));
    // The line as sent: nine numbers, the temperature (25) and the ignored column (0) last.
    let numbers: Vec<f64> = shown
        .split(',')
        .map(|f| f.parse().unwrap_or_else(|_| panic!("{shown}")))
        .collect();
    assert_eq!(numbers.len(), 9, "{shown}");
    assert_eq!(&numbers[7..], &[25.0, 0.0], "{shown}");
    assert!(
        line.ends_with(
            "name 9 columns in the order the device prints them, e.g. --columns \
             t,ax,ay,az,gx,gy,gz,_,_"
        ),
        "{line}"
    );
    assert_plain(&stop);
    assert!(
        stop.contains("a line had 9 numbers but --columns names 7"),
        "{stop}"
    );
}

#[test]
fn bytes_that_fit_no_format_ask_for_another_baud_rate() {
    // What a UART reading too fast makes of a stream: mostly empty bytes with high bits.
    let (mut master, slave) = pty();
    let port = slave.name().expect("slave name");
    let dir = tempfile::tempdir().expect("temp dir");
    let mut rec = spawn_record(&port, dir.path(), &["--format", "auto"], None);
    let stderr = Lines::collect(rec.stderr.take().expect("stderr"));
    let _stdout = Lines::collect(rec.stdout.take().expect("stdout"));
    stderr.wait_for("recording from", Duration::from_secs(30));
    let stop = Arc::new(AtomicBool::new(false));
    let writer_stop = Arc::clone(&stop);
    let writer = std::thread::spawn(move || {
        let pattern = [0x00u8, 0x80, 0xf8, 0x00, 0xe0, 0xfe, 0x80, 0x00, 0x1c, 0xf0];
        for _ in 0..400 {
            let chunk: Vec<u8> = pattern.iter().cycle().take(230).copied().collect();
            if !write_until(&mut master, &chunk, &writer_stop) {
                break;
            }
            std::thread::sleep(Duration::from_millis(25));
        }
        master
    });
    let (_, line) = stderr.wait_for("no sample in the first", Duration::from_secs(30));
    let s = reported_seconds(&line);
    assert!((1.0..=2.0).contains(&s), "{line}");
    assert!(
        line.ends_with(
            "the bytes look like neither text nor binary frames (100% unprintable): try \
             another --baud (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)"
        ),
        "{line}"
    );
    signal(&rec, "-INT");
    let out = rec.wait().expect("wait");
    stop.store(true, Ordering::Relaxed);
    let _master = writer.join().expect("writer");
    assert!(!out.success());
    let (_, msg) = stderr.wait_for("no sample was recorded", Duration::from_secs(5));
    assert_plain(&msg);
    assert!(
        msg.contains("wire format not recognised (--format auto); the bytes looked like neither"),
        "{msg}"
    );
    drop(slave);
}

fn files(dir: &Path) -> (PathBuf, PathBuf) {
    (dir.join("acc.txt"), dir.join("gyr.txt"))
}

#[test]
fn auto_records_every_valid_sample_of_both_formats() {
    let sim = calibration_session(31);
    // 4 s at 200 Hz: the WitMotion stream is stamped by host time and so sent in real time.
    let n = 800;
    let mut rec = sim.recording.clone();
    rec.t_s.truncate(n);
    rec.acc_raw.truncate(n);
    rec.gyr_raw.truncate(n);
    let damage = Damage {
        banner: true,
        corrupt_every: Some(29),
        garbage_every: Some(13),
    };
    let text = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns");
    for (format, said) in [
        (
            StreamFormat::Text(text),
            "wire format: text lines of 7 numbers (auto)",
        ),
        (
            StreamFormat::Witmotion,
            "wire format: WitMotion frames (auto)",
        ),
    ] {
        let s = stream::encode(&rec, &format, &damage, 0.01, 2.5, 24.0, None);
        let (mut master, slave) = pty();
        let port = slave.name().expect("slave name");
        let dir = tempfile::tempdir().expect("temp dir");
        let mut child = spawn_record(&port, dir.path(), &["--format", "auto"], None);
        let stderr = Lines::collect(child.stderr.take().expect("stderr"));
        let stdout = Lines::collect(child.stdout.take().expect("stdout"));
        stderr.wait_for("recording from", Duration::from_secs(30));
        let start = Instant::now();
        let never = AtomicBool::new(false);
        for c in &s.chunks {
            let due = Duration::from_secs_f64(c.send_s);
            if let Some(w) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(w);
            }
            assert!(write_until(&mut master, &c.bytes, &never));
        }
        stderr.wait_for(said, Duration::from_secs(30));
        wait_journal_quiet(dir.path(), Duration::from_millis(1500));
        signal(&child, "-INT");
        let status = child.wait().expect("wait");
        std::thread::sleep(Duration::from_millis(200));
        assert!(status.success(), "{said}:\n{}", stderr.text());
        let log = stderr.text();
        assert!(!log.contains("no sample in"), "no false alarm:\n{log}");
        let (acc, gyr) = files(dir.path());
        let (got, _) = read_recording(&acc, &gyr).expect("files");
        assert_eq!(got.len(), s.valid.len(), "{said}: every valid sample");
        for (k, &i) in s.valid.iter().enumerate() {
            assert_eq!(got.acc_raw[k], rec.acc_raw[i], "{said}: acc of sample {i}");
            assert_eq!(got.gyr_raw[k], rec.gyr_raw[i], "{said}: gyr of sample {i}");
        }
        assert!(
            stdout
                .text()
                .contains(&format!("recording: {} samples", s.valid.len())),
            "{}",
            stdout.text()
        );
        drop(slave);
    }
}
