//! The service flow: the real `imu-dumper record` as systemd would run it, on a pseudo-terminal,
//! with the test as the service manager (a Unix datagram socket bound as `NOTIFY_SOCKET`, a
//! `WATCHDOG_USEC`, `STATE_DIRECTORY`, the unit's `UMask=0027`), and session folders with their
//! `latest` link.

use std::fs;
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::read_recording;
use imu_dumper::io::params::load_calibration;
use imu_dumper::sim::SimOutput;
use serialport::{SerialPort, TTYPort};

mod common;
use common::manager::Manager;
use common::{calibration_session, pty, signal, stream_paced, stream_until, text_stream};

/// One service test at a time: pty numbers are reused as soon as a master closes, so a name left
/// pointing at a closed pty could reach another test's device.
static SERIAL: Mutex<()> = Mutex::new(());

fn one_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Unplug: the pty goes away and, as udev does, its stable name with it.
fn unplug(link: &Path, master: TTYPort, slave: TTYPort) {
    fs::remove_file(link).expect("remove the device name");
    drop(master);
    drop(slave);
}

/// A stable device name (as a udev rule gives) pointing at the slave of a pty.
fn point(link: &Path, slave: &TTYPort) {
    let tmp = link.with_extension("new");
    let _ = fs::remove_file(&tmp);
    std::os::unix::fs::symlink(slave.name().expect("slave name"), &tmp).expect("symlink");
    fs::rename(&tmp, link).expect("re-point the device name");
}

/// A test's temporary tree: the state directory and the bound notify socket.
struct Rig {
    tmp: tempfile::TempDir,
    state: PathBuf,
    sock: PathBuf,
    manager: Manager,
}

fn rig() -> Rig {
    let tmp = tempfile::tempdir().expect("temp dir");
    let state = tmp.path().join("state");
    let sock = tmp.path().join("notify.sock");
    let manager = Manager::bind(&sock);
    Rig {
        tmp,
        state,
        sock,
        manager,
    }
}

/// `imu-dumper record` as the unit runs it: state directory from the environment, the unit's
/// umask, a notify socket and a watchdog.
fn spawn_service(port: &Path, state: &Path, notify: &Path, extra: &[&str]) -> Child {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_imu-dumper"));
    cmd.arg("record")
        .arg("--port")
        .arg(port)
        .args(["--time-unit", "us"])
        // The port lock in the test's own folder (next to the state directory), not /run/lock.
        .arg("--lock-dir")
        .arg(
            state
                .parent()
                .expect("the state directory is in the test's folder"),
        )
        .args(extra)
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .env("STATE_DIRECTORY", state)
        .env("NOTIFY_SOCKET", notify)
        .env("WATCHDOG_USEC", "1000000")
        .env("NO_COLOR", "1")
        .env_remove("WATCHDOG_PID")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // SAFETY: umask is async-signal-safe and touches only the child's own state.
    unsafe {
        cmd.pre_exec(|| {
            libc::umask(0o027);
            Ok(())
        });
    }
    cmd.spawn().expect("start imu-dumper record")
}

/// Wait for the child's exit and output; a recorder that has not ended after `limit` is killed
/// so a failing test fails instead of hanging.
fn finish(child: Child, limit: Duration) -> std::process::Output {
    let pid = child.id().to_string();
    let done = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&done);
    std::thread::spawn(move || {
        let deadline = Instant::now() + limit;
        while Instant::now() < deadline {
            if flag.load(Ordering::Relaxed) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = Command::new("kill").args(["-KILL", &pid]).status();
    });
    let out = child.wait_with_output().expect("wait");
    done.store(true, Ordering::Relaxed);
    out
}

/// The session folders under `state` (not the `latest` link).
fn session_dirs(state: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = fs::read_dir(state)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// `YYYYMMDDTHHMMSSZ`, optionally with a `-N` suffix.
fn is_session_name(name: &str) -> bool {
    let b = name.as_bytes();
    b.len() >= 16
        && b[..8].iter().all(u8::is_ascii_digit)
        && b[8] == b'T'
        && b[9..15].iter().all(u8::is_ascii_digit)
        && b[15] == b'Z'
        && (b.len() == 16 || (b[16] == b'-' && b[17..].iter().all(u8::is_ascii_digit)))
}

/// A member of the owning group can read every file and enter every folder; others cannot.
fn assert_group_readable(dir: &Path) {
    let gid = unsafe { libc::getgid() };
    for e in fs::read_dir(dir).expect("read session folder") {
        let e = e.expect("entry");
        let md = fs::metadata(e.path()).expect("metadata");
        let mode = md.permissions().mode();
        assert_eq!(
            md.gid(),
            gid,
            "{} belongs to the service's group",
            e.path().display()
        );
        assert!(
            mode & 0o040 != 0,
            "{} readable by the group: {mode:o}",
            e.path().display()
        );
        assert!(
            mode & 0o007 == 0,
            "{} closed to others: {mode:o}",
            e.path().display()
        );
    }
    let mode = fs::metadata(dir).expect("metadata").permissions().mode();
    assert!(
        mode & 0o050 == 0o050,
        "{} open to the group: {mode:o}",
        dir.display()
    );
    assert!(
        mode & 0o007 == 0,
        "{} closed to others: {mode:o}",
        dir.display()
    );
}

/// The files hold the samples sent, in order (all of them, or with auto-stop a prefix), and a
/// real calibration.
fn assert_session_complete(dir: &Path, sim: &SimOutput, all: bool) {
    for f in [
        "acc.txt",
        "gyr.txt",
        "acc.txt.params",
        "gyr.txt.params",
        "acc.txt.params.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} in {}", dir.display());
    }
    assert!(
        !dir.join("acc.txt.journal").exists(),
        "the journal is removed after the files are durable"
    );
    let (rec, _) = read_recording(&dir.join("acc.txt"), &dir.join("gyr.txt")).expect("files");
    if all {
        assert_eq!(
            rec.len(),
            sim.recording.len(),
            "every sample sent is recorded"
        );
    } else {
        assert!(rec.len() > sim.recording.len() / 2, "{} samples", rec.len());
    }
    for k in 0..rec.len() {
        assert_eq!(
            rec.acc_raw[k], sim.recording.acc_raw[k],
            "acc of sample {k}"
        );
        assert_eq!(
            rec.gyr_raw[k], sim.recording.gyr_raw[k],
            "gyr of sample {k}"
        );
    }
    let cal = load_calibration(&dir.join("acc.txt.params"), &dir.join("gyr.txt.params"))
        .expect("parameters");
    let e = imu_dumper::eval::triad_errors(&cal.gyr, &sim.truth.gyr);
    assert!(e.max_scale_ppm() < 800.0, "a real calibration: {e:?}");
}

#[test]
fn notify_protocol_in_order_with_ready_before_the_device_streams_and_auto_stop() {
    let _serial = one_at_a_time();
    let sim = calibration_session(21);
    let s = text_stream(&sim, 5.0);
    let Rig {
        tmp,
        state,
        sock,
        manager,
    } = rig();
    let (mut master, slave) = pty();
    let dev = tmp.path().join("imu0");
    point(&dev, &slave);
    let child = spawn_service(
        &dev,
        &state,
        &sock,
        &["--auto-stop", "--poses", "30", "--plot", "acc_norm.svg"],
    );
    // The port is open but silent: the service is ready all the same (a start job, and so the
    // boot, never waits for the IMU), and its status says it waits for samples.
    manager.wait_for("READY=1", |l| l == "READY=1", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1500));
    let silent = manager.lines();
    assert!(
        !silent.iter().any(|l| l.starts_with("STATUS=failed")),
        "a silent port is no failure: {silent:?}"
    );
    // Auto-stop ends the recording before the stream does: the writer stops with it.
    let done = Arc::new(AtomicBool::new(false));
    let writer_done = Arc::clone(&done);
    let writer = std::thread::spawn(move || {
        stream_until(&mut master, &s.chunks, 25.0, &writer_done);
        master
    });
    let out = finish(child, Duration::from_secs(120));
    done.store(true, Ordering::Relaxed);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{err}", out.status);
    let _master = writer.join().expect("writer");

    let lines = manager.lines();
    let idx = |pred: &dyn Fn(&str) -> bool| lines.iter().position(|l| pred(l));
    let ready_i = idx(&|l| l == "READY=1").expect("READY");
    let stopping_i = idx(&|l| l == "STOPPING=1").expect("STOPPING=1");
    let extend_i = idx(&|l| l.starts_with("EXTEND_TIMEOUT_USEC=")).expect("EXTEND_TIMEOUT_USEC");
    let pet_i = idx(&|l| l == "WATCHDOG=1").expect("WATCHDOG=1");
    assert!(ready_i < pet_i, "no watchdog before READY: {lines:?}");
    assert!(ready_i < stopping_i && stopping_i < extend_i, "{lines:?}");
    assert!(
        lines[..ready_i].iter().all(|l| l.starts_with("STATUS=")),
        "only status lines may come before READY: {lines:?}"
    );
    assert_eq!(lines.iter().filter(|l| *l == "READY=1").count(), 1);
    assert_eq!(lines.iter().filter(|l| *l == "STOPPING=1").count(), 1);
    let status: Vec<&str> = lines
        .iter()
        .filter_map(|l| l.strip_prefix("STATUS="))
        .collect();
    assert!(
        status.iter().any(|s| s.starts_with("initial still period")),
        "{status:?}"
    );
    assert!(
        status
            .iter()
            .any(|s| s.starts_with("pose ") && s.contains("/30")),
        "{status:?}"
    );
    // The live calibration's accuracy, next to the targets.
    assert!(
        status.iter().any(|s| s.starts_with("pose ")
            && s.contains(" | acc scale ±")
            && s.contains("(target 150)")
            && s.contains(" | gyro scale ±")
            && s.contains(" | next: turn about ")),
        "{status:?}"
    );
    let calibrating = lines
        .iter()
        .position(|l| l == "STATUS=calibrating")
        .expect("calibrating");
    assert!(calibrating > stopping_i);
    let last = status.last().expect("a last status");
    assert!(last.starts_with("done: parameters in "), "{last}");
    // The watchdog keeps being petted through the session (1 s interval, petted at half).
    let pets = lines.iter().filter(|l| *l == "WATCHDOG=1").count();
    assert!(pets >= 5, "{pets} pets: {lines:?}");

    // One session folder, `latest` pointing at it, everything in it readable by the group.
    let dirs = session_dirs(&state);
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    let name = dirs[0].file_name().and_then(|n| n.to_str()).expect("name");
    assert!(is_session_name(name), "{name}");
    assert_eq!(
        fs::read_link(state.join("latest")).expect("latest link"),
        PathBuf::from(name),
        "a relative link to the session"
    );
    assert!(
        dirs[0].join("acc_norm.svg").is_file(),
        "the plot is in the session"
    );
    assert!(
        last.contains(&dirs[0].join("acc.txt.params").display().to_string()),
        "{last}"
    );
    assert_session_complete(&state.join("latest"), &sim, false);
    assert_group_readable(&dirs[0]);
    drop(slave);
}

#[test]
fn sigterm_mid_session_after_an_unplug_and_replug_flushes_and_calibrates() {
    let _serial = one_at_a_time();
    let sim = calibration_session(22);
    let s = text_stream(&sim, 5.0);
    let Rig {
        tmp,
        state,
        sock,
        manager,
    } = rig();
    let dev = tmp.path().join("imu0");
    let (mut master1, slave1) = pty();
    point(&dev, &slave1);
    let child = spawn_service(&dev, &state, &sock, &[]);
    let half = s.chunks.len() / 2;
    stream_paced(&mut master1, &s.chunks[..half], 1000.0);
    manager.wait_for("READY=1", |l| l == "READY=1", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(800));
    // Unplug: this pty never comes back; the device reappears as a new one behind its name.
    unplug(&dev, master1, slave1);
    let unplugged = manager.wait_for(
        "the unplugged status",
        |l| l == "STATUS=device unplugged, waiting",
        Duration::from_secs(5),
    );
    std::thread::sleep(Duration::from_millis(2500));
    // The watchdog is petted on the reader's loop, not on data: it goes on while unplugged.
    let pets_while_unplugged = manager
        .messages()
        .iter()
        .filter(|(t, l)| *t > unplugged && l == "WATCHDOG=1")
        .count();
    assert!(pets_while_unplugged >= 3, "{:?}", manager.lines());
    let (mut master2, slave2) = pty();
    point(&dev, &slave2);
    std::thread::sleep(Duration::from_millis(2500));
    stream_paced(&mut master2, &s.chunks[half..], 1000.0);
    std::thread::sleep(Duration::from_millis(1500));
    // `systemctl stop`: SIGTERM, before any auto-stop.
    signal(&child, "-TERM");
    let out = finish(child, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{err}", out.status);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("1 disconnects"), "{stdout}");
    let dirs = session_dirs(&state);
    assert_eq!(
        dirs.len(),
        1,
        "the replug continues the same session: {dirs:?}"
    );
    assert_session_complete(&dirs[0], &sim, true);
    assert_eq!(
        fs::canonicalize(state.join("latest")).expect("latest"),
        fs::canonicalize(&dirs[0]).expect("session")
    );
    let lines = manager.lines();
    let back = lines
        .iter()
        .rposition(|l| l == "STATUS=device unplugged, waiting")
        .expect("unplugged");
    assert!(
        lines[back + 1..]
            .iter()
            .any(|l| l.starts_with("STATUS=pose ")),
        "progress resumes after the replug: {lines:?}"
    );
    drop(slave2);
}

#[test]
fn a_device_that_never_returns_ends_the_session_with_everything_written() {
    let _serial = one_at_a_time();
    let sim = calibration_session(23);
    let s = text_stream(&sim, 5.0);
    let Rig {
        tmp,
        state,
        sock,
        manager,
    } = rig();
    let dev = tmp.path().join("imu0");
    let (mut master, slave) = pty();
    point(&dev, &slave);
    let child = spawn_service(&dev, &state, &sock, &["--unplugged-timeout", "2"]);
    stream_paced(&mut master, &s.chunks, 1000.0);
    manager.wait_for("READY=1", |l| l == "READY=1", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1500));
    let unplugged = Instant::now();
    unplug(&dev, master, slave);
    let out = finish(child, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{err}", out.status);
    assert!(
        unplugged.elapsed() >= Duration::from_secs(2),
        "it waited for the device first"
    );
    assert!(
        err.contains("unplugged for 2 s")
            || String::from_utf8_lossy(&out.stdout).contains("unplugged for 2 s")
    );
    let dirs = session_dirs(&state);
    assert_eq!(dirs.len(), 1, "{dirs:?}");
    assert_session_complete(&dirs[0], &sim, true);
    assert!(state.join("latest").exists());
}

#[test]
fn a_late_device_is_waited_for_and_a_missing_one_is_exit_code_69() {
    let _serial = one_at_a_time();
    let tmp = tempfile::tempdir().expect("temp dir");
    let sock = tmp.path().join("notify.sock");
    let manager = Manager::bind(&sock);

    // Never plugged in: a clear error, no session folder, and an exit code the unit does not
    // restart on.
    let state = tmp.path().join("state-missing");
    let dev = tmp.path().join("imu-missing");
    let child = spawn_service(&dev, &state, &sock, &["--wait-device", "1"]);
    let out = finish(child, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(69), "{err}");
    assert!(
        err.contains(&dev.display().to_string()) && err.contains("no device"),
        "{err}"
    );
    assert!(
        session_dirs(&state).is_empty(),
        "no empty session folder is left"
    );
    assert!(
        manager
            .lines()
            .iter()
            .any(|l| l.starts_with("STATUS=waiting for ")),
        "{:?}",
        manager.lines()
    );

    // Plugged in 1.5 s after the start: recorded.
    let sim = calibration_session(24);
    let s = text_stream(&sim, 5.0);
    let state = tmp.path().join("state-late");
    let dev = tmp.path().join("imu-late");
    let child = spawn_service(
        &dev,
        &state,
        &sock,
        &["--wait-device", "30", "--no-calibrate"],
    );
    std::thread::sleep(Duration::from_millis(1500));
    let (mut master, slave) = pty();
    point(&dev, &slave);
    std::thread::sleep(Duration::from_millis(800));
    stream_paced(&mut master, &s.chunks, 1000.0);
    std::thread::sleep(Duration::from_millis(1500));
    signal(&child, "-TERM");
    let out = finish(child, Duration::from_secs(120));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}\n{err}", out.status);
    let dirs = session_dirs(&state);
    assert_eq!(dirs.len(), 1);
    let (rec, _) =
        read_recording(&dirs[0].join("acc.txt"), &dirs[0].join("gyr.txt")).expect("files");
    assert_eq!(rec.len(), sim.recording.len());
    // Not calibrated: `latest` only ever names calibrated sessions.
    assert!(!state.join("latest").exists());
    drop(slave);
}

#[test]
fn under_journald_log_lines_carry_their_syslog_priority_and_no_timestamps() {
    use std::io::Read;
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    let _serial = one_at_a_time();
    let mut fds = [0; 2];
    // SAFETY: pipe() fills two new descriptors that we then own.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
    let (r, w) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    let md = fs::metadata(format!("/proc/self/fd/{}", w.as_raw_fd())).expect("fstat");
    let tmp = tempfile::tempdir().expect("temp dir");
    let mut child = Command::new(env!("CARGO_BIN_EXE_imu-dumper"))
        .arg("record")
        .arg("--port")
        .arg(tmp.path().join("no-such-device"))
        .arg("--sessions-dir")
        .arg(tmp.path().join("state"))
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .env("JOURNAL_STREAM", format!("{}:{}", md.dev(), md.ino()))
        .stdout(Stdio::null())
        .stderr(Stdio::from(w))
        .spawn()
        .expect("start");
    let status = child.wait().expect("wait");
    let mut err = String::new();
    fs::File::from(r).read_to_string(&mut err).expect("read");
    assert_eq!(status.code(), Some(69), "{err}");
    let first = err.lines().next().expect("a log line");
    assert!(first.starts_with("<3>"), "error priority prefix: {err}");
    assert!(first.contains("no-such-device"), "{err}");
    assert!(
        !first.contains("ERROR") && !first[3..].starts_with("20"),
        "no level word or timestamp of our own: {first}"
    );
}
