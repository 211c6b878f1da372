//! One recorder per device, through the real binary on pseudo-terminals: the UUCP lock file
//! `LCK..pts_N` that `record` holds for its session (in a per-test `--lock-dir`, so that tests
//! running in parallel, and pty numbers reused between them, never meet in /run/lock).
//!
//! - a second `record` on the same pty exits 75 at once, naming the port and the first one's
//!   PID, without taking a byte from the first, whose recording is complete;
//! - a symlink to the pty and the pty itself are one lock;
//! - stale lock files (a dead PID, garbage, a `kill -9`ed recorder's) are taken over;
//! - a lock file of a live process that is not imu-dumper (a `sleep`) means busy, naming it;
//! - the lock file is gone after a clean stop and after an error once the lock was taken;
//! - with `--wait-device`, the lock is taken when the path first resolves.
#![cfg(unix)]

use std::ffi::OsStr;
use std::fs;
use std::io::Read;
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use imu_dumper::serial::lock::{hdb_content, lock_file_name, parse_hdb};
use imu_dumper::sim::stream::{self};
use imu_dumper::sim::SimOutput;
use serialport::{SerialPort, TTYPort};

mod common;
use common::{
    assert_all_valid_samples, calibration_session, pty, signal, text_stream, wait_journal_quiet,
    write_fully,
};

/// The documented exit code of a busy port.
const PORT_BUSY: i32 = 75;
/// The longest a second recorder may take to give up.
const BUSY_WITHIN: Duration = Duration::from_secs(5);

/// A running recorder, killed if the test fails before it ended: an orphan would go on
/// reopening its `/dev/pts/N`, which a later test may have been given, and steal its bytes.
struct Rec(Option<Child>);

impl Rec {
    fn id(&self) -> u32 {
        self.0.as_ref().map_or(0, Child::id)
    }

    fn child(&mut self) -> &mut Child {
        self.0.as_mut().expect("the recorder is there until taken")
    }

    fn take(mut self) -> Child {
        self.0.take().expect("the recorder is there until taken")
    }
}

impl Drop for Rec {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// `imu-dumper record` on `port`, locking in `locks`, with `args` saying where it records.
fn spawn_record_with(port: &Path, locks: &Path, args: &[&OsStr]) -> Rec {
    let child = Command::new(env!("CARGO_BIN_EXE_imu-dumper"))
        .arg("record")
        .arg("--port")
        .arg(port)
        .arg("--lock-dir")
        .arg(locks)
        .args(["--time-unit", "us", "--no-calibrate"])
        .args(args)
        .env("NO_COLOR", "1")
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .env_remove("RUST_LOG")
        .env_remove("NOTIFY_SOCKET")
        .env_remove("STATE_DIRECTORY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start imu-dumper record");
    Rec(Some(child))
}

/// `imu-dumper record` on `port`, recording into `out` (acc.txt, gyr.txt), locking in `locks`.
fn spawn_record(port: &Path, out: &Path, locks: &Path, extra: &[&str]) -> Rec {
    let (acc, gyr) = (out.join("acc.txt"), out.join("gyr.txt"));
    let mut args: Vec<&OsStr> = vec![
        OsStr::new("--acc-file"),
        acc.as_os_str(),
        OsStr::new("--gyr-file"),
        gyr.as_os_str(),
        OsStr::new("--recover"),
        OsStr::new("never"),
    ];
    args.extend(extra.iter().map(OsStr::new));
    spawn_record_with(port, locks, &args)
}

struct Exit {
    code: Option<i32>,
    took: Duration,
    stdout: String,
    stderr: String,
}

/// Wait for the recorder to end, at most `limit` (then it is killed and the test fails).
fn wait_exit(rec: Rec, limit: Duration) -> Exit {
    let mut child = rec.take();
    let start = Instant::now();
    loop {
        match child.try_wait().expect("try_wait") {
            Some(status) => {
                let took = start.elapsed();
                let mut stdout = String::new();
                let mut stderr = String::new();
                if let Some(mut o) = child.stdout.take() {
                    o.read_to_string(&mut stdout).expect("stdout");
                }
                if let Some(mut e) = child.stderr.take() {
                    e.read_to_string(&mut stderr).expect("stderr");
                }
                return Exit {
                    code: status.code(),
                    took,
                    stdout,
                    stderr,
                };
            }
            None if start.elapsed() > limit => {
                let _ = child.kill();
                let out = child.wait_with_output().expect("wait");
                panic!(
                    "still running after {limit:?}:\n{}{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            None => std::thread::sleep(Duration::from_millis(10)),
        }
    }
}

/// Stop a recorder with SIGINT and wait for its clean exit.
fn stop(mut rec: Rec) -> Exit {
    signal(rec.child(), "-INT");
    let e = wait_exit(rec, Duration::from_secs(60));
    assert_eq!(e.code, Some(0), "{}{}", e.stdout, e.stderr);
    e
}

/// The lock file of the device `port` resolves to, in `locks`.
fn lock_file(locks: &Path, port: &Path) -> PathBuf {
    let device = fs::canonicalize(port).expect("the port resolves");
    locks.join(lock_file_name(&device).expect("a lock name"))
}

/// Wait until `file` names `pid` (the recorder holds its lock); a recorder that ended first
/// fails the test.
fn wait_lock_of(file: &Path, pid: u32, rec: &mut Rec) {
    let child = rec.child();
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        if fs::read(file).ok().and_then(|c| parse_hdb(&c)) == Some(pid) {
            return;
        }
        if let Some(st) = child.try_wait().expect("try_wait") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                let _ = e.read_to_string(&mut err);
            }
            panic!(
                "the recorder ended ({st}) before it held {}:\n{err}",
                file.display()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("{} never named PID {pid}", file.display());
}

/// The first `n` samples of a session, as a short stream.
fn short_stream(seed: u64, n: usize) -> (SimOutput, stream::Stream) {
    let mut sim = calibration_session(seed);
    sim.recording.t_s.truncate(n);
    sim.recording.acc_raw.truncate(n);
    sim.recording.gyr_raw.truncate(n);
    let s = text_stream(&sim, 2.0);
    (sim, s)
}

/// Feed a recorder writing into `out` a second of samples and wait until it has read them, so
/// that its session can end cleanly.
fn record_some(master: &mut TTYPort, out: &Path) {
    let (_, s) = short_stream(30, 200);
    for c in &s.chunks {
        write_fully(master, &c.bytes);
    }
    wait_journal_quiet(out, Duration::from_millis(800));
}

fn slave_path(slave: &TTYPort) -> PathBuf {
    PathBuf::from(slave.name().expect("slave name"))
}

/// A second recorder must have been refused: exit 75 within [`BUSY_WITHIN`], saying why and
/// naming `port`, `holder` and the lock file; it created no recording.
fn assert_busy(e: &Exit, port: &Path, holder: u32, file: &Path, out: &Path) {
    let all = format!("{}{}", e.stdout, e.stderr);
    assert_eq!(e.code, Some(PORT_BUSY), "{all}");
    assert!(e.took < BUSY_WITHIN, "took {:?}: {all}", e.took);
    assert!(all.contains("is busy"), "{all}");
    assert!(all.contains(&port.display().to_string()), "{all}");
    assert!(all.contains(&format!("PID {holder}")), "{all}");
    assert!(all.contains(&file.display().to_string()), "{all}");
    assert!(
        !out.join("acc.txt.journal").exists() && !out.join("acc.txt").exists(),
        "the refused recorder wrote a recording"
    );
}

#[test]
fn a_second_recorder_exits_6_at_once_and_the_first_records_everything() {
    let sim = calibration_session(21);
    let s = text_stream(&sim, 2.0);
    let (mut master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let (first_out, second_out, locks) = (
        tmp.path().join("first"),
        tmp.path().join("second"),
        tmp.path().join("locks"),
    );
    fs::create_dir_all(&locks).expect("lock dir");
    let file = lock_file(&locks, &port);
    assert!(
        file.to_string_lossy().contains("LCK..pts_"),
        "{}",
        file.display()
    );

    let mut first = spawn_record(&port, &first_out, &locks, &[]);
    wait_lock_of(&file, first.id(), &mut first);
    let mode = fs::metadata(&file).expect("lock").permissions();
    assert_eq!(
        std::os::unix::fs::PermissionsExt::mode(&mode) & 0o777,
        0o644
    );
    assert_eq!(
        fs::read(&file).expect("lock"),
        hdb_content(first.id()).as_bytes(),
        "HDB format: %10d\\n"
    );
    let half = s.chunks.len() / 2;
    for c in &s.chunks[..half] {
        write_fully(&mut master, &c.bytes);
    }

    // Mid-recording: a second recorder, even one told to wait for its device, gives up at once.
    let second = spawn_record(&port, &second_out, &locks, &["--wait-device", "30"]);
    let e = wait_exit(second, Duration::from_secs(20));
    assert_busy(&e, &port, first.id(), &file, &second_out);
    assert!(
        e.stderr
            .contains(&format!("PID {} (imu-dumper)", first.id())),
        "names the program: {}",
        e.stderr
    );
    eprintln!(
        "second recorder: exit {:?} after {:?}\n{}",
        e.code, e.took, e.stderr
    );

    for c in &s.chunks[half..] {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(&first_out, Duration::from_millis(1500));
    stop(first);
    assert_all_valid_samples(&first_out, &sim, &s.valid);
    assert!(
        !file.exists(),
        "the lock file is removed after a clean stop"
    );
    assert_eq!(
        fs::read_dir(&locks).expect("locks").count(),
        0,
        "nothing left"
    );
    drop(slave);
}

/// Two recorders sharing a sessions folder (the service's, and someone's `record --config
/// /etc/imu-dumper/config.toml`): the second stops before it touches any session, so it never
/// takes the first one's live journal for an interrupted session's.
#[test]
fn a_second_recorder_into_the_same_sessions_folder_leaves_the_live_session_alone() {
    let (sim, s) = short_stream(24, 1200);
    let (mut master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let (sessions, locks) = (tmp.path().join("sessions"), tmp.path().join("locks"));
    fs::create_dir_all(&locks).expect("lock dir");
    let file = lock_file(&locks, &port);
    let args = [
        OsStr::new("--sessions-dir"),
        sessions.as_os_str(),
        OsStr::new("--recover"),
        OsStr::new("auto"),
    ];
    let mut first = spawn_record_with(&port, &locks, &args);
    wait_lock_of(&file, first.id(), &mut first);
    let half = s.chunks.len() / 2;
    for c in &s.chunks[..half] {
        write_fully(&mut master, &c.bytes);
    }
    let session_dirs = || -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = fs::read_dir(&sessions)
            .map(|r| r.filter_map(Result::ok).map(|e| e.path()).collect())
            .unwrap_or_default();
        v.retain(|p| p.is_dir());
        v
    };
    let deadline = Instant::now() + Duration::from_secs(30);
    while session_dirs().len() != 1 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let dirs = session_dirs();
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    let live = dirs[0].clone();
    wait_journal_quiet(&live, Duration::from_millis(800));

    let e = wait_exit(
        spawn_record_with(&port, &locks, &args),
        Duration::from_secs(20),
    );
    assert_busy(&e, &port, first.id(), &file, &tmp.path().join("none"));
    // It did not even look at the sessions (the journal writer's own lock would have kept it
    // from recovering the live one, with an error in the log).
    assert!(
        !e.stderr.contains("recover") && !e.stderr.contains("interrupted"),
        "{}",
        e.stderr
    );
    assert_eq!(
        session_dirs(),
        std::slice::from_ref(&live),
        "no second session folder"
    );
    assert!(
        live.join("acc.txt.journal").exists(),
        "the live journal is untouched"
    );

    for c in &s.chunks[half..] {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(&live, Duration::from_millis(1000));
    stop(first);
    assert_all_valid_samples(&live, &sim, &s.valid);
    assert!(!file.exists());
    drop(slave);
}

#[test]
fn a_symlink_and_the_pty_itself_are_one_lock() {
    let (mut master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let locks = tmp.path().join("locks");
    fs::create_dir_all(&locks).expect("lock dir");
    let (imu0, by_id) = (tmp.path().join("imu0"), tmp.path().join("usb-IMU-if00"));
    symlink(&port, &imu0).expect("symlink");
    symlink(&imu0, &by_id).expect("symlink to the symlink");
    let file = lock_file(&locks, &port);
    assert_eq!(lock_file(&locks, &by_id), file);

    let mut first = spawn_record(&imu0, &tmp.path().join("a"), &locks, &[]);
    wait_lock_of(&file, first.id(), &mut first);
    // The pty path itself, and another name of it, both hit the lock the symlink took.
    let e = wait_exit(
        spawn_record(&port, &tmp.path().join("b"), &locks, &[]),
        Duration::from_secs(20),
    );
    assert_busy(&e, &port, first.id(), &file, &tmp.path().join("b"));
    let e = wait_exit(
        spawn_record(&by_id, &tmp.path().join("c"), &locks, &[]),
        Duration::from_secs(20),
    );
    assert_busy(&e, &by_id, first.id(), &file, &tmp.path().join("c"));
    assert!(
        e.stderr
            .contains(&format!("(resolved: {})", port.display())),
        "names the resolved device: {}",
        e.stderr
    );
    record_some(&mut master, &tmp.path().join("a"));
    stop(first);
    assert!(!file.exists());

    // And the other way round: the pty path first, a symlink second.
    let mut first = spawn_record(&port, &tmp.path().join("d"), &locks, &[]);
    wait_lock_of(&file, first.id(), &mut first);
    let e = wait_exit(
        spawn_record(&imu0, &tmp.path().join("e"), &locks, &[]),
        Duration::from_secs(20),
    );
    assert_busy(&e, &imu0, first.id(), &file, &tmp.path().join("e"));
    record_some(&mut master, &tmp.path().join("d"));
    stop(first);
    assert!(!file.exists());
    drop(slave);
}

/// A PID that certainly does not run: a child that has ended and been reaped.
fn dead_pid() -> u32 {
    let mut child = Command::new("true").spawn().expect("true");
    let pid = child.id();
    child.wait().expect("reaped");
    pid
}

#[test]
fn stale_lock_files_are_taken_over() {
    let (sim, s) = short_stream(22, 400);
    let tmp = tempfile::tempdir().expect("temp dir");
    let locks = tmp.path().join("locks");
    fs::create_dir_all(&locks).expect("lock dir");
    let old = SystemTime::now() - Duration::from_secs(60);
    for (k, (content, what)) in [
        (hdb_content(dead_pid()).into_bytes(), "a dead PID"),
        (b"garbage, no PID\n".to_vec(), "garbage"),
        (Vec::new(), "an empty file"),
    ]
    .into_iter()
    .enumerate()
    {
        let (mut master, slave) = pty();
        let port = slave_path(&slave);
        let file = lock_file(&locks, &port);
        fs::write(&file, &content).expect("stale lock");
        // Garbage counts as stale once it is older than a second (younger: a tool may be
        // about to write its PID).
        fs::File::options()
            .write(true)
            .open(&file)
            .and_then(|f| f.set_modified(old))
            .expect("age the file");
        let out = tmp.path().join(format!("rec{k}"));
        let mut rec = spawn_record(&port, &out, &locks, &[]);
        wait_lock_of(&file, rec.id(), &mut rec);
        for c in &s.chunks {
            write_fully(&mut master, &c.bytes);
        }
        wait_journal_quiet(&out, Duration::from_millis(1000));
        let e = stop(rec);
        assert!(
            e.stderr.contains("took over the stale lock file"),
            "{what}: {}",
            e.stderr
        );
        assert_all_valid_samples(&out, &sim, &s.valid);
        assert!(!file.exists(), "{what}: released");
        drop(slave);
    }
}

#[test]
fn kill_9_leaves_a_stale_lock_that_the_next_session_takes_over() {
    let (mut master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let locks = tmp.path().join("locks");
    fs::create_dir_all(&locks).expect("lock dir");
    let file = lock_file(&locks, &port);
    let mut first = spawn_record(&port, &tmp.path().join("a"), &locks, &[]);
    let killed = first.id();
    wait_lock_of(&file, killed, &mut first);
    first.child().kill().expect("SIGKILL");
    first.child().wait().expect("reaped");
    assert_eq!(
        fs::read(&file).ok().and_then(|c| parse_hdb(&c)),
        Some(killed),
        "a kill -9 leaves the lock file"
    );
    let mut next = spawn_record(&port, &tmp.path().join("b"), &locks, &[]);
    wait_lock_of(&file, next.id(), &mut next);
    record_some(&mut master, &tmp.path().join("b"));
    let e = stop(next);
    assert!(
        e.stderr
            .contains(&format!("PID {killed}, which no longer runs")),
        "{}",
        e.stderr
    );
    assert!(!file.exists());
    drop(slave);
}

#[test]
fn a_lock_of_a_live_process_that_is_not_imu_dumper_means_busy() {
    let (mut master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let locks = tmp.path().join("locks");
    fs::create_dir_all(&locks).expect("lock dir");
    let file = lock_file(&locks, &port);
    // What minicom or picocom leave while they have the port: their PID, HDB-formatted.
    let mut holder = Command::new("sleep").arg("60").spawn().expect("sleep");
    fs::write(&file, hdb_content(holder.id())).expect("foreign lock");
    let out = tmp.path().join("rec");
    let e = wait_exit(
        spawn_record(&port, &out, &locks, &["--wait-device", "30"]),
        Duration::from_secs(20),
    );
    assert_busy(&e, &port, holder.id(), &file, &out);
    assert!(
        e.stderr.contains(&format!("PID {} (sleep)", holder.id())),
        "names the program: {}",
        e.stderr
    );
    assert_eq!(
        fs::read(&file).expect("kept"),
        hdb_content(holder.id()).as_bytes(),
        "someone else's lock is left alone"
    );
    let _ = holder.kill();
    let _ = holder.wait();
    // Once that process is gone, its lock is stale and recording works.
    let mut rec = spawn_record(&port, &out, &locks, &[]);
    wait_lock_of(&file, rec.id(), &mut rec);
    record_some(&mut master, &out);
    stop(rec);
    assert!(!file.exists());
    drop(slave);
}

#[test]
fn the_lock_is_released_after_an_error_once_it_was_taken() {
    let (_master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let locks = tmp.path().join("locks");
    fs::create_dir_all(&locks).expect("lock dir");
    let file = lock_file(&locks, &port);
    // A stale lock to take over, so that the session's own lock file is the one to look for.
    fs::write(&file, hdb_content(dead_pid())).expect("stale lock");
    // The output folder is a regular file: the recording cannot start, after the port opened.
    let not_a_dir = tmp.path().join("not-a-folder");
    fs::write(&not_a_dir, b"x").expect("file");
    let e = wait_exit(
        spawn_record(&port, &not_a_dir, &locks, &[]),
        Duration::from_secs(30),
    );
    assert!(
        e.code.is_some_and(|c| c != 0 && c != PORT_BUSY),
        "{:?}: {}",
        e.code,
        e.stderr
    );
    assert!(
        e.stderr.contains("took over the stale lock file"),
        "the lock was taken: {}",
        e.stderr
    );
    assert!(
        e.stderr.contains("recording from"),
        "the port was open: {}",
        e.stderr
    );
    assert!(!file.exists(), "the lock file is removed after the error");
    assert_eq!(fs::read_dir(&locks).expect("locks").count(), 0);
    drop(slave);
}

#[test]
fn with_wait_device_the_lock_is_taken_when_the_path_first_resolves() {
    let (sim, s) = short_stream(23, 300);
    let tmp = tempfile::tempdir().expect("temp dir");
    let locks = tmp.path().join("locks");
    fs::create_dir_all(&locks).expect("lock dir");
    let link = tmp.path().join("imu0");
    let out = tmp.path().join("rec");
    let mut rec = spawn_record(&link, &out, &locks, &["--wait-device", "30"]);
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        rec.child().try_wait().expect("try_wait").is_none(),
        "it waits"
    );
    assert_eq!(
        fs::read_dir(&locks).expect("locks").count(),
        0,
        "no lock while the path does not resolve"
    );
    // The device appears (udev creates the name): locked under its real name, then recorded.
    let (mut master, slave) = pty();
    let port = slave_path(&slave);
    symlink(&port, &link).expect("symlink");
    let file = lock_file(&locks, &port);
    wait_lock_of(&file, rec.id(), &mut rec);
    for c in &s.chunks {
        write_fully(&mut master, &c.bytes);
    }
    wait_journal_quiet(&out, Duration::from_millis(1000));
    stop(rec);
    assert_all_valid_samples(&out, &sim, &s.valid);
    assert!(!file.exists());
    drop(slave);
}

#[test]
fn a_missing_lock_folder_is_an_error_naming_it_before_the_port_opens() {
    let (_master, slave) = pty();
    let port = slave_path(&slave);
    let tmp = tempfile::tempdir().expect("temp dir");
    let missing = tmp.path().join("no-such-lock-folder");
    let e = wait_exit(
        spawn_record(
            &port,
            &tmp.path().join("rec"),
            &missing,
            &["--wait-device", "30"],
        ),
        Duration::from_secs(20),
    );
    assert_eq!(e.code, Some(1), "{}", e.stderr);
    assert!(e.took < BUSY_WITHIN, "not waited for: {:?}", e.took);
    assert!(
        e.stderr.contains(&missing.display().to_string()) && e.stderr.contains("--lock-dir"),
        "{}",
        e.stderr
    );
    assert!(!e.stderr.contains("recording from"), "{}", e.stderr);
    drop(slave);
}
