//! Storage faults through the real binary: a recording into a real, small file system (a tmpfs
//! the test mounts) that is full. The journal fails early and the recording goes on; the stop
//! keeps every sample in memory and waits; freeing the space lets it finish as a clean stop
//! does, a second signal writes the recording into the fallback folder instead (exit 73), and a
//! fallback that cannot be written either counts the lost samples (exit 74).
//!
//! Mounting needs root (CI runs as root); elsewhere each test says why it is skipped.

use std::fs;
use std::io::{BufRead, BufReader};
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use imu_dumper::io::journal::read_journal;
use imu_dumper::sample::MagRecording;
use imu_dumper::sim::stream::{self, Damage, Stream, StreamFormat};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use serialport::SerialPort;

mod common;
use common::{calibration_session, pty, signal, text_stream, write_fully, BIN};

/// A tmpfs of `size_kb` at a new folder, unmounted on drop.
struct Tmpfs {
    _dir: tempfile::TempDir,
    mnt: PathBuf,
}

impl Tmpfs {
    /// `None` (with the reason printed) where the test cannot mount.
    fn mount(size_kb: u64) -> Option<Self> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            eprintln!("skipped: mounting a tmpfs needs root (CI runs as root)");
            return None;
        }
        let dir = tempfile::tempdir().expect("temp dir");
        let mnt = dir.path().join("mnt");
        fs::create_dir(&mnt).expect("mount point");
        let st = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size_kb}k"), "tmpfs"])
            .arg(&mnt)
            .status();
        match st {
            Ok(s) if s.success() => Some(Self { _dir: dir, mnt }),
            other => {
                eprintln!("skipped: cannot mount a tmpfs here ({other:?})");
                None
            }
        }
    }

    /// Fill it up to `leave_kb` of free room.
    fn fill_leaving(&self, leave_kb: u64) -> PathBuf {
        let out = Command::new("df")
            .args(["-k", "--output=avail"])
            .arg(&self.mnt)
            .output()
            .expect("df");
        let avail: u64 = String::from_utf8_lossy(&out.stdout)
            .lines()
            .nth(1)
            .and_then(|l| l.trim().parse().ok())
            .expect("df avail");
        let filler = self.mnt.join("filler");
        fs::write(&filler, vec![0u8; ((avail - leave_kb) * 1024) as usize]).expect("filler");
        filler
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.mnt).status();
    }
}

/// A recorder on a new pty; its stderr is collected line by line.
struct Recorder {
    child: Child,
    master: serialport::TTYPort,
    _slave: serialport::TTYPort,
    stderr: Arc<Mutex<String>>,
}

impl Recorder {
    fn start(acc: &Path, gyr: &Path, extra: &[&str]) -> Self {
        Self::start_with_env(acc, gyr, extra, &[])
    }

    fn start_with_env(acc: &Path, gyr: &Path, extra: &[&str], env: &[(&str, &Path)]) -> Self {
        let (master, slave) = pty();
        let name = slave.name().expect("slave name");
        let mut child = Command::new(BIN)
            .arg("record")
            .args(["--port", &name])
            .arg("--acc-file")
            .arg(acc)
            .arg("--gyr-file")
            .arg(gyr)
            .args(["--recover", "never", "--time-unit", "us"])
            .args(extra)
            .env("NO_COLOR", "1")
            .env("IMU_DUMPER_CONFIG", "/dev/null")
            .envs(env.iter().copied())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start imu-dumper record");
        let stderr = Arc::new(Mutex::new(String::new()));
        let pipe = child.stderr.take().expect("stderr");
        let sink = Arc::clone(&stderr);
        std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut s = sink.lock().expect("stderr lock");
                s.push_str(&line);
                s.push('\n');
            }
        });
        Self {
            child,
            master,
            _slave: slave,
            stderr,
        }
    }

    fn feed(&mut self, s: &Stream) {
        for c in &s.chunks {
            write_fully(&mut self.master, &c.bytes);
        }
    }

    fn stderr(&self) -> String {
        self.stderr.lock().expect("stderr lock").clone()
    }

    /// Wait until stderr contains `text`.
    fn wait_for(&self, text: &str) {
        let deadline = Instant::now() + Duration::from_secs(60);
        while Instant::now() < deadline {
            if self.stderr().contains(text) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        panic!("no {text:?} within 60 s:\n{}", self.stderr());
    }

    /// The exit code, waiting at most a minute.
    fn exit_code(&mut self) -> Option<i32> {
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            if let Some(st) = self.child.try_wait().expect("wait") {
                // Let the stderr thread see the last lines.
                std::thread::sleep(Duration::from_millis(200));
                return st.code();
            }
            if Instant::now() > deadline {
                let _ = self.child.kill();
                panic!("the recorder did not end:\n{}", self.stderr());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

/// The simulated session as a text stream with device timestamps, so that every recording of
/// it writes the same bytes.
fn session_stream() -> Stream {
    text_stream(&calibration_session(21), 7.5)
}

/// The files a clean stop writes for `s`: recorded into an ordinary folder.
fn clean_stop_files(s: &Stream) -> (Vec<u8>, Vec<u8>) {
    let dir = tempfile::tempdir().expect("temp dir");
    let (acc, gyr) = (dir.path().join("acc.txt"), dir.path().join("gyr.txt"));
    let mut r = Recorder::start(&acc, &gyr, &["--no-calibrate"]);
    r.feed(s);
    r.wait_for("receiving samples");
    signal(&r.child, "-INT");
    assert_eq!(r.exit_code(), Some(0), "{}", r.stderr());
    (fs::read(&acc).expect("acc"), fs::read(&gyr).expect("gyr"))
}

fn lines(bytes: &[u8]) -> usize {
    bytes.iter().filter(|&&b| b == b'\n').count()
}

#[test]
fn a_full_disk_waits_at_the_stop_and_freeing_it_writes_every_sample() {
    let Some(fs_) = Tmpfs::mount(8 * 1024) else {
        return;
    };
    let s = session_stream();
    let (want_acc, want_gyr) = clean_stop_files(&s);
    assert_eq!(lines(&want_acc), s.valid.len());

    // Room for about 16,000 journal records: the journal fails a third of the way in.
    let filler = fs_.fill_leaving(1024);
    let (acc, gyr) = (fs_.mnt.join("s/acc.txt"), fs_.mnt.join("s/gyr.txt"));
    // As a service: the test is the service manager.
    let sock_dir = tempfile::tempdir().expect("socket dir");
    let sock = sock_dir.path().join("notify.sock");
    let manager = UnixDatagram::bind(&sock).expect("notify socket");
    manager
        .set_read_timeout(Some(Duration::from_millis(100)))
        .expect("timeout");
    let mut r = Recorder::start_with_env(&acc, &gyr, &[], &[("NOTIFY_SOCKET", &sock)]);
    r.feed(&s);
    r.wait_for("crash protection is off");
    signal(&r.child, "-INT");
    r.wait_for("cannot write the recording: no space left on the file system of");
    let err = r.stderr();
    assert!(err.contains("the files need "), "{err}");
    // Held full for two and a half stop-timeout extensions: the shutdown keeps being extended
    // while it waits, and the status says why.
    let mut got: Vec<(Instant, String)> = Vec::new();
    let until = Instant::now() + Duration::from_secs(12);
    let mut buf = vec![0u8; 4096];
    while Instant::now() < until {
        if let Ok(n) = manager.recv(&mut buf) {
            let now = Instant::now();
            for l in String::from_utf8_lossy(&buf[..n]).lines() {
                got.push((now, l.to_owned()));
            }
        }
    }
    assert!(r.child.try_wait().expect("wait").is_none(), "it waits");
    let status = got
        .iter()
        .filter(|(_, l)| l.starts_with("STATUS=cannot write the recording: no space left"))
        .count();
    assert!(
        status >= 2,
        "STATUS= names the problem at every try: {got:?}"
    );
    let extends = got
        .iter()
        .filter(|(_, l)| l.starts_with("EXTEND_TIMEOUT_USEC="))
        .count();
    assert!(
        extends >= 2,
        "the stop timeout keeps being extended: {got:?}"
    );
    fs::remove_file(&filler).expect("free the space");
    assert_eq!(r.exit_code(), Some(0), "{}", r.stderr());

    assert!(
        fs::read(&acc).expect("acc") == want_acc,
        "acc differs from a clean stop's"
    );
    assert!(
        fs::read(&gyr).expect("gyr") == want_gyr,
        "gyr differs from a clean stop's"
    );
    assert!(
        !fs_.mnt.join("s/acc.txt.journal").exists(),
        "journal removed"
    );
    // The session ended as a clean stop does: calibrated.
    assert!(fs_.mnt.join("s/acc.txt.params").exists(), "{}", r.stderr());
}

#[test]
fn a_second_signal_while_waiting_writes_everything_to_the_fallback() {
    let Some(fs_) = Tmpfs::mount(8 * 1024) else {
        return;
    };
    let s = session_stream();
    let (want_acc, want_gyr) = clean_stop_files(&s);
    fs_.fill_leaving(1024);
    let fallback = tempfile::tempdir().expect("fallback");
    let (acc, gyr) = (fs_.mnt.join("s/acc.txt"), fs_.mnt.join("s/gyr.txt"));
    let fb = fallback.path().display().to_string();
    let mut r = Recorder::start(&acc, &gyr, &["--no-calibrate", "--fallback-dir", &fb]);
    r.feed(&s);
    r.wait_for("crash protection is off");
    signal(&r.child, "-INT");
    r.wait_for("cannot write the recording");
    signal(&r.child, "-INT");
    assert_eq!(r.exit_code(), Some(73), "{}", r.stderr());

    let sessions: Vec<PathBuf> = fs::read_dir(fallback.path())
        .expect("fallback folder")
        .map(|e| e.expect("entry").path())
        .collect();
    assert_eq!(sessions.len(), 1, "{sessions:?}");
    let got_acc = fs::read(sessions[0].join("acc.txt")).expect("fallback acc");
    let got_gyr = fs::read(sessions[0].join("gyr.txt")).expect("fallback gyr");
    assert!(
        got_acc == want_acc && got_gyr == want_gyr,
        "fallback differs from a clean stop's"
    );
    let err = r.stderr();
    let said = format!(
        "all {} samples were written to {}",
        s.valid.len(),
        sessions[0].join("acc.txt").display()
    );
    assert!(err.contains(&said), "{err}");
    // Every sample is in the fallback: the partial journal would only mislead a recovery.
    assert!(!fs_.mnt.join("s/acc.txt.journal").exists());
}

#[test]
fn when_the_fallback_fails_too_the_lost_samples_are_counted() {
    let Some(fs_) = Tmpfs::mount(8 * 1024) else {
        return;
    };
    let s = session_stream();
    fs_.fill_leaving(1024);
    // A fallback under a regular file cannot be made.
    let blocker = tempfile::NamedTempFile::new().expect("file");
    let fb = blocker.path().join("fallback").display().to_string();
    let (acc, gyr) = (fs_.mnt.join("s/acc.txt"), fs_.mnt.join("s/gyr.txt"));
    let mut r = Recorder::start(
        &acc,
        &gyr,
        &[
            "--no-calibrate",
            "--fallback-dir",
            &fb,
            "--write-retry-timeout",
            "2",
        ],
    );
    r.feed(&s);
    r.wait_for("crash protection is off");
    signal(&r.child, "-INT");
    assert_eq!(r.exit_code(), Some(74), "{}", r.stderr());

    let kept = read_journal(&fs_.mnt.join("s/acc.txt.journal"))
        .expect("the journal stays")
        .samples
        .len();
    assert!(kept > 1000 && kept < s.valid.len(), "{kept}");
    let err = r.stderr();
    let lost = s.valid.len() - kept;
    assert!(
        err.contains(&format!("{lost} of {} samples are lost", s.valid.len())),
        "{err}"
    );
    assert!(err.contains(&format!("holds the first {kept}")), "{err}");
}

const NINE_AXIS: &str = "t,ax,ay,az,gx,gy,gz,mx,my,mz";

/// The simulated session as 9-axis text lines: a magnetometer reading on every fourth line.
fn nine_axis_stream() -> Stream {
    let sim = calibration_session(21);
    let mut m = MagRecording::default();
    for (k, &t) in sim.recording.t_s.iter().enumerate().step_by(4) {
        let k = k as f64;
        m.push(t, nalgebra::Vector3::new(k % 613.0, -250.5, 1e3 - k % 97.0));
    }
    let cfg = TextConfig::parse(NINE_AXIS, TimeUnit::Us).expect("columns");
    stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.05,
        7.5,
        25.0,
        Some(&m),
    )
}

#[test]
fn the_fallback_holds_the_magnetometer_file_too_and_the_lost_count_names_it() {
    let Some(fs_) = Tmpfs::mount(8 * 1024) else {
        return;
    };
    let s = nine_axis_stream();
    let nine = ["--no-calibrate", "--columns", NINE_AXIS];
    // A clean stop's magnetometer file.
    let dir = tempfile::tempdir().expect("temp dir");
    let mut r = Recorder::start(
        &dir.path().join("acc.txt"),
        &dir.path().join("gyr.txt"),
        &nine,
    );
    r.feed(&s);
    r.wait_for("receiving samples");
    signal(&r.child, "-INT");
    assert_eq!(r.exit_code(), Some(0), "{}", r.stderr());
    let want_mag = fs::read(dir.path().join("mag.txt")).expect("mag");
    assert_eq!(lines(&want_mag), s.mag_valid.len());

    // A full disk, then a second signal: all three files in the fallback folder.
    let filler = fs_.fill_leaving(1024);
    let fallback = tempfile::tempdir().expect("fallback");
    let fb = fallback.path().display().to_string();
    let (acc, gyr) = (fs_.mnt.join("s/acc.txt"), fs_.mnt.join("s/gyr.txt"));
    let mut args = nine.to_vec();
    args.extend(["--fallback-dir", &fb]);
    let mut r = Recorder::start(&acc, &gyr, &args);
    r.feed(&s);
    r.wait_for("crash protection is off");
    signal(&r.child, "-INT");
    r.wait_for("cannot write the recording");
    signal(&r.child, "-INT");
    assert_eq!(r.exit_code(), Some(73), "{}", r.stderr());
    let sessions: Vec<PathBuf> = fs::read_dir(fallback.path())
        .expect("fallback folder")
        .map(|e| e.expect("entry").path())
        .collect();
    assert_eq!(sessions.len(), 1, "{sessions:?}");
    let got_mag = fs::read(sessions[0].join("mag.txt")).expect("fallback mag");
    assert!(
        got_mag == want_mag,
        "fallback mag.txt differs from a clean stop's"
    );
    let said = format!(
        "(and {} magnetometer readings to {})",
        s.mag_valid.len(),
        sessions[0].join("mag.txt").display()
    );
    assert!(r.stderr().contains(&said), "{}", r.stderr());
    fs::remove_file(&filler).expect("free the space");
    let _ = fs::remove_dir_all(fs_.mnt.join("s"));

    // Nowhere to write: what is lost counts the readings too.
    fs_.fill_leaving(1024);
    let blocker = tempfile::NamedTempFile::new().expect("file");
    let fb = blocker.path().join("fallback").display().to_string();
    let mut args = nine.to_vec();
    args.extend(["--fallback-dir", &fb, "--write-retry-timeout", "2"]);
    let mut r = Recorder::start(&acc, &gyr, &args);
    r.feed(&s);
    r.wait_for("crash protection is off");
    signal(&r.child, "-INT");
    assert_eq!(r.exit_code(), Some(74), "{}", r.stderr());
    let kept = read_journal(&fs_.mnt.join("s/acc.txt.journal")).expect("the journal stays");
    let lost_mag = s.mag_valid.len() - kept.mag.len();
    assert!(kept.mag.len() > 100 && lost_mag > 0, "{}", kept.mag.len());
    let said = format!(
        "(and {lost_mag} of {} magnetometer readings) are lost",
        s.mag_valid.len()
    );
    assert!(r.stderr().contains(&said), "{}", r.stderr());
}
