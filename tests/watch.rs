//! `imu-dumper watch` and `status`, on real sessions: `record` on a pseudo-terminal in tmux
//! with `watch` in a second tmux window of the same size (their screens compared), a JSON
//! watcher whose every line is checked against docs/watch.schema.json, and the errors a person
//! meets: no session (with what the last one gave), a socket of a group they are not in, a
//! session with no room for another watcher, a session of another protocol version.

use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::os::unix::fs::PermissionsExt;
use std::os::unix::net::UnixListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use imu_dumper::session::socket::{Hello, Publisher, MAX_WATCHERS};
use imu_dumper::session::View;
use serialport::SerialPort;

mod common;
use common::{calibration_session, pty, signal, stream_until, text_stream, BIN};

/// docs/watch.schema.json, compiled.
fn schema() -> jsonschema::Validator {
    let text = fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/docs/watch.schema.json"
    ))
    .expect("docs/watch.schema.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("the schema is JSON");
    jsonschema::validator_for(&v).expect("a valid JSON schema")
}

fn assert_valid(schema: &jsonschema::Validator, line: &str) -> serde_json::Value {
    let v: serde_json::Value =
        serde_json::from_str(line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"));
    let errors: Vec<String> = schema.iter_errors(&v).map(|e| e.to_string()).collect();
    assert!(
        errors.is_empty(),
        "{line}\ndoes not fit the schema: {errors:?}"
    );
    v
}

/// A tmux server of this test's own, killed at the end.
struct Tmux {
    socket: String,
}

static SERVERS: AtomicUsize = AtomicUsize::new(0);

impl Tmux {
    fn new() -> Self {
        let n = SERVERS.fetch_add(1, Ordering::Relaxed);
        Self {
            socket: format!("imu-dumper-test-{}-{n}", std::process::id()),
        }
    }

    fn tmux(&self, args: &[&str]) -> Output {
        Command::new("tmux")
            .args(["-L", &self.socket])
            .args(args)
            .output()
            .expect("tmux (install it: apt-get install tmux)")
    }

    /// Run `command` (a shell line) in a new detached window of 100x40 named `name`.
    fn start(&self, name: &str, command: &str) {
        let out = self.tmux(&[
            "new-session",
            "-d",
            "-s",
            name,
            "-x",
            "100",
            "-y",
            "40",
            command,
        ]);
        assert!(
            out.status.success(),
            "tmux: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }

    /// The visible screen of window `name`, trailing blanks removed.
    fn screen(&self, name: &str) -> Vec<String> {
        let out = self.tmux(&["capture-pane", "-p", "-t", name]);
        let mut lines: Vec<String> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| l.trim_end().to_string())
            .collect();
        while lines.last().is_some_and(String::is_empty) {
            lines.pop();
        }
        lines
    }
}

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = self.tmux(&["kill-server"]);
    }
}

/// A shell word.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn until<T>(what: &str, limit: Duration, mut f: impl FnMut() -> Option<T>) -> T {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(v) = f() {
            return v;
        }
        assert!(Instant::now() < deadline, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// The JSON lines a watcher printed so far.
fn json_lines(path: &Path) -> Vec<String> {
    fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(str::to_string)
        .collect()
}

fn last_view(lines: &[String]) -> Option<View> {
    lines.iter().rev().find_map(|l| {
        let v: serde_json::Value = serde_json::from_str(l).ok()?;
        matches!(v["type"].as_str(), Some("view" | "state"))
            .then(|| serde_json::from_value(v["view"].clone()).ok())
            .flatten()
    })
}

fn watch_json(runtime: &Path, out: &Path, extra: &[&str]) -> Child {
    Command::new(BIN)
        .arg("watch")
        .args(extra)
        .env("IMU_DUMPER_RUNTIME_DIR", runtime)
        .stdout(fs::File::create(out).expect("json output"))
        .stderr(Stdio::piped())
        .spawn()
        .expect("imu-dumper watch")
}

#[test]
fn watch_draws_what_record_draws_and_follows_the_session_to_its_end() {
    let dir = tempfile::tempdir().expect("tempdir");
    let runtime = dir.path().join("run");
    let schema = schema();
    // A script's watcher, waiting for the session before it starts.
    let json_out = dir.path().join("watch.jsonl");
    let mut scripted = watch_json(&runtime, &json_out, &["--wait", "--json"]);

    let sim = calibration_session(5);
    let s = text_stream(&sim, 2.0);
    let (mut master, slave) = pty();
    let port = slave.name().expect("slave name");
    let tmux = Tmux::new();
    let env = format!(
        "env IMU_DUMPER_RUNTIME_DIR={} IMU_DUMPER_CONFIG=/dev/null NO_COLOR=1",
        quote(&runtime.display().to_string())
    );
    let d = |name: &str| quote(&dir.path().join(name).display().to_string());
    tmux.start(
        "rec",
        &format!(
            "{env} {} record --port {} --acc-file {} --gyr-file {} --recover never --time-unit us --lock-dir {}; echo $? > {}; sleep 600",
            quote(BIN),
            quote(&port),
            d("acc.txt"),
            d("gyr.txt"),
            d(""),
            d("record.exit")
        ),
    );
    // Stream up to 130 s of the session (mid-poses), pause, then the rest when told.
    let pause_at = s
        .chunks
        .iter()
        .position(|c| c.send_s >= 130.0)
        .expect("a long session");
    let paused = Arc::new(AtomicBool::new(false));
    let resume = Arc::new(AtomicBool::new(false));
    let (p, r) = (Arc::clone(&paused), Arc::clone(&resume));
    let writer = std::thread::spawn(move || {
        let stop = AtomicBool::new(false);
        stream_until(&mut master, &s.chunks[..pause_at], 20.0, &stop);
        p.store(true, Ordering::SeqCst);
        while !r.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(20));
        }
        stream_until(&mut master, &s.chunks[pause_at..], 20.0, &stop);
        master
    });
    // Attach a terminal watcher mid-session, once poses are being taken.
    until("the session's poses", Duration::from_secs(60), || {
        last_view(&json_lines(&json_out)).filter(|v| v.poses >= 3)
    });
    tmux.start(
        "watch",
        &format!("{env} {} watch; echo exit=$?; sleep 600", quote(BIN)),
    );
    until("the pause", Duration::from_secs(120), || {
        paused.load(Ordering::SeqCst).then_some(())
    });
    // Both redraw what their pacing held back within a tenth of a second; give them plenty.
    std::thread::sleep(Duration::from_millis(1500));
    let view = last_view(&json_lines(&json_out)).expect("a view");
    let live = view.lines.len() + view.guide.len() + usize::from(view.alert.is_some());
    assert!(live >= 4, "status lines and the guide: {view:?}");
    let (rec, watched) = (tmux.screen("rec"), tmux.screen("watch"));
    // The live lines and the permanent lines above them.
    let tail = |s: &[String]| s[s.len().saturating_sub(live + 3)..].to_vec();
    assert_eq!(
        tail(&rec),
        tail(&watched),
        "watch draws what record draws\nrecord:\n{}\nwatch:\n{}",
        rec.join("\n"),
        watched.join("\n")
    );
    assert!(
        tail(&rec)
            .iter()
            .any(|l| l.starts_with("pose ") && l.contains("captured")),
        "{rec:?}"
    );
    assert!(
        tail(&rec).iter().any(|l| l.starts_with("next: ")),
        "{rec:?}"
    );
    // Attached mid-session: it said what came before it at once.
    assert!(
        watched.iter().any(|l| l.starts_with("pose 1/")),
        "{watched:?}"
    );
    // The live lines are cut to the terminal's width (permanent lines wrap, as in record's).
    assert!(
        tail(&watched).iter().all(|l| l.chars().count() < 100),
        "{watched:?}"
    );

    // `status`: the same lines, once.
    let status = Command::new(BIN)
        .arg("status")
        .env("IMU_DUMPER_RUNTIME_DIR", &runtime)
        .output()
        .expect("status");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let text = String::from_utf8_lossy(&status.stdout);
    let printed: Vec<&str> = text.lines().skip(1).collect();
    let expected: Vec<String> = view
        .lines
        .iter()
        .chain(&view.guide)
        .map(|l| l.chars().take(79).collect())
        .collect();
    assert_eq!(printed, expected, "{text}");
    assert!(
        text.starts_with(&format!(
            "session {}",
            Path::new(&port)
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("")
        )),
        "{text}"
    );
    let status_json = Command::new(BIN)
        .args(["status", "--json"])
        .env("IMU_DUMPER_RUNTIME_DIR", &runtime)
        .output()
        .expect("status --json");
    let lines: Vec<String> = String::from_utf8_lossy(&status_json.stdout)
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    assert_eq!(assert_valid(&schema, &lines[0])["type"], "hello");
    assert_eq!(assert_valid(&schema, &lines[1])["type"], "state");

    // The rest of the session, then Ctrl-C as a person would.
    resume.store(true, Ordering::SeqCst);
    let master = writer.join().expect("writer");
    std::thread::sleep(Duration::from_millis(700));
    let pid = assert_valid(&schema, &json_lines(&json_out)[0])["pid"]
        .as_u64()
        .expect("the recorder's pid");
    let kill = Command::new("kill")
        .args(["-INT", &pid.to_string()])
        .status()
        .expect("kill");
    assert!(kill.success());
    let code = until("record's exit", Duration::from_secs(120), || {
        fs::read_to_string(dir.path().join("record.exit"))
            .ok()
            .filter(|s| !s.trim().is_empty())
    });
    assert_eq!(code.trim(), "0", "record: {:?}", tmux.screen("rec"));
    drop(master);
    drop(slave);
    let watched = until("watch's end", Duration::from_secs(30), || {
        let s = tmux.screen("watch");
        s.iter().any(|l| l.starts_with("exit=")).then_some(s)
    });
    let n = watched.len();
    assert_eq!(watched[n - 1], "exit=0", "{watched:?}");
    assert!(
        watched[n - 2].starts_with("session ")
            && watched[n - 2].ends_with("ended: exit status 0 (a complete session)"),
        "{watched:?}"
    );
    // The summary `record` printed, the same lines.
    let rec = tmux.screen("rec");
    let recording = rec
        .iter()
        .find(|l| l.starts_with("recording: "))
        .expect("record's summary");
    assert!(watched.iter().any(|l| l == recording), "{watched:?}");
    assert!(
        watched.iter().any(|l| l.starts_with("  K  ")),
        "{watched:?}"
    );

    // The script's watcher: every line fits the schema, in the documented order.
    let out = scripted.wait().expect("scripted watcher");
    assert!(out.success());
    let lines = json_lines(&json_out);
    let values: Vec<serde_json::Value> = lines.iter().map(|l| assert_valid(&schema, l)).collect();
    assert_eq!(values[0]["type"], "hello");
    assert_eq!(values[1]["type"], "state");
    let end = values.last().expect("lines");
    assert_eq!(end["type"], "end");
    assert_eq!(end["exit_status"], 0);
    // Lines come numbered without a gap: in the first state (those said before the watcher
    // came), then one by one.
    let mut seq = 0;
    for v in &values {
        match v["type"].as_str() {
            Some("state") => {
                assert_eq!(v["missed"], 0, "a watcher from the start misses nothing");
                for l in v["lines"].as_array().expect("lines") {
                    assert_eq!(l["seq"].as_u64(), Some(seq + 1));
                    seq += 1;
                }
            }
            Some("line") => {
                assert_eq!(
                    v["seq"].as_u64(),
                    Some(seq + 1),
                    "lines are numbered without a gap"
                );
                seq += 1;
            }
            _ => {}
        }
    }
    assert!(seq > 20, "the session's pose lines");
    assert!(values.iter().any(|v| v["type"] == "hold_complete"));
    let stages: Vec<&str> = values
        .iter()
        .filter_map(|v| v["view"]["stage"].as_str())
        .collect();
    for stage in ["initial_still", "poses", "calibrating"] {
        assert!(stages.contains(&stage), "{stage} in {stages:?}");
    }
    // The socket is gone with its session.
    assert!(!runtime
        .join(Path::new(&port).file_name().expect("name"))
        .join("watch.sock")
        .exists());
}

#[test]
fn without_a_session_watch_says_so_and_what_the_last_one_gave() {
    let dir = tempfile::tempdir().expect("tempdir");
    let runtime = dir.path().join("run");
    fs::create_dir(&runtime).expect("runtime");
    // A service's sessions folder with a calibrated session behind `latest`.
    let state = dir.path().join("state");
    let session = state.join("2026-12-25T08-00-00Z");
    fs::create_dir_all(&session).expect("session");
    for f in ["acc.txt.params", "gyr.txt.params"] {
        fs::write(session.join(f), "1 0 0\n").expect("params");
    }
    std::os::unix::fs::symlink("2026-12-25T08-00-00Z", state.join("latest")).expect("latest");
    // A socket left by a session that was killed: not a session.
    fs::create_dir(runtime.join("imu0")).expect("folder");
    drop(UnixListener::bind(runtime.join("imu0/watch.sock")).expect("bind"));
    for command in ["watch", "status"] {
        let started = Instant::now();
        let out = Command::new(BIN)
            .arg(command)
            .arg("--sessions-dir")
            .arg(&state)
            .env("IMU_DUMPER_RUNTIME_DIR", &runtime)
            .output()
            .expect("run");
        assert_eq!(out.status.code(), Some(69), "{command}");
        assert!(
            started.elapsed() < Duration::from_secs(10),
            "at once, not after a wait"
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("no imu-dumper session is running"), "{err}");
        assert!(err.contains(&runtime.display().to_string()), "{err}");
        assert!(
            err.contains(&format!("{}", session.join("acc.txt.params").display())),
            "what the last session gave: {err}"
        );
    }
    // Asked for by name: the message says which sessions do run.
    let out = Command::new(BIN)
        .args(["watch", "imu7"])
        .env("IMU_DUMPER_RUNTIME_DIR", &runtime)
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(69));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no session named imu7 is running"));
}

/// A session of this test's own (the library's publisher) in a folder anyone may enter.
fn open_session(dir: &Path, name: &str) -> (Publisher, PathBuf) {
    let folder = dir.join(name);
    fs::create_dir_all(&folder).expect("folder");
    for d in [dir, &folder] {
        fs::set_permissions(d, fs::Permissions::from_mode(0o755)).expect("chmod");
    }
    let socket = folder.join("watch.sock");
    let p = Publisher::bind(&socket, Hello::new(name, "/dev/imu0", 1)).expect("publish");
    (p, socket)
}

/// `imu-dumper watch --socket SOCKET`: its exit code and what it said.
fn watch_socket(socket: &Path) -> (Option<i32>, String) {
    let out = Command::new(BIN)
        .arg("watch")
        .arg("--socket")
        .arg(socket)
        .output()
        .expect("run");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_full_session_refuses_the_next_watcher_and_says_why() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (p, socket) = open_session(dir.path(), "imu0");
    let held: Vec<_> = (0..MAX_WATCHERS)
        .map(|_| imu_dumper::session::socket::Connection::open(&socket).expect("room"))
        .collect();
    let (code, err) = watch_socket(&socket);
    assert_eq!(code, Some(75), "{err}");
    assert!(
        err.contains("refused") && err.contains("16 watchers"),
        "{err}"
    );
    drop(held);
    drop(p);
}

#[test]
fn a_session_of_another_protocol_version_is_named_with_both_versions() {
    let dir = tempfile::tempdir().expect("tempdir");
    let socket = dir.path().join("watch.sock");
    let listener = UnixListener::bind(&socket).expect("bind");
    let server = std::thread::spawn(move || {
        let (mut s, _) = listener.accept().expect("accept");
        let hello = r#"{"type":"hello","schema":"imu-dumper-watch","version":2,"tool_version":"0.9.0","instance":"imu0","pid":1,"port":"/dev/imu0","started_unix_s":1}"#;
        writeln!(s, "{hello}").expect("write");
        // Held open until the watcher gives up.
        let _ = BufReader::new(s).lines().count();
    });
    let (code, err) = watch_socket(&socket);
    assert_eq!(code, Some(76), "{err}");
    assert!(
        err.contains("watch protocol version 2 (imu-dumper 0.9.0)") && err.contains("speaks 1"),
        "{err}"
    );
    server.join().expect("server");
}

/// The socket is the group's: someone outside it is told which group to join.
#[test]
fn a_socket_of_a_group_one_is_not_in_names_the_group_to_join() {
    if !nix_is_root() {
        eprintln!("skipped: needs root to run the watcher as another user (CI runs as root)");
        return;
    }
    if Command::new("setpriv").arg("--version").output().is_err() {
        eprintln!("skipped: no setpriv (util-linux)");
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let (p, socket) = open_session(dir.path(), "imu0");
    // The binary, where an unprivileged user can run it.
    let bin = dir.path().join("imu-dumper");
    fs::copy(BIN, &bin).expect("copy the binary");
    fs::set_permissions(&bin, fs::Permissions::from_mode(0o755)).expect("chmod");
    let out = Command::new("setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
        .arg(&bin)
        .arg("watch")
        .arg("--socket")
        .arg(&socket)
        .output()
        .expect("setpriv");
    assert_eq!(out.status.code(), Some(77), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("permission denied") && err.contains("sudo usermod -aG root $USER"),
        "{err}"
    );
    drop(p);
}

fn nix_is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

/// A watcher that never reads, on a 1 kHz session for a minute: every sample is written and
/// the watchdog is petted on time throughout.
#[test]
fn a_watcher_that_never_reads_slows_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let runtime = dir.path().join("run");
    let sim = imu_dumper::sim::simulate(
        &imu_dumper::sim::SessionConfig::calibration(1000.0, 8),
        &imu_dumper::sim::SensorSpec::mpu9250_like(),
        imu_dumper::sim::SessionKind::Calibration,
    )
    .expect("simulated session");
    let s = text_stream(&sim, 2.0);
    let end = s
        .chunks
        .iter()
        .position(|c| c.send_s >= 60.0)
        .expect("a minute");
    let (mut master, slave) = pty();
    let port = slave.name().expect("slave name");
    let notify = dir.path().join("notify");
    let manager = common::manager::Manager::bind(&notify);
    let child = Command::new(BIN)
        .arg("record")
        .args([
            "--port",
            &port,
            "--time-unit",
            "us",
            "--recover",
            "never",
            "--no-calibrate",
        ])
        .arg("--acc-file")
        .arg(dir.path().join("acc.txt"))
        .arg("--gyr-file")
        .arg(dir.path().join("gyr.txt"))
        .arg("--lock-dir")
        .arg(dir.path())
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .env("IMU_DUMPER_RUNTIME_DIR", &runtime)
        .env("NOTIFY_SOCKET", &notify)
        .env("WATCHDOG_USEC", "1000000")
        .env_remove("WATCHDOG_PID")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("record");
    let socket = runtime
        .join(Path::new(&port).file_name().expect("name"))
        .join("watch.sock");
    until("the watch socket", Duration::from_secs(30), || {
        socket.exists().then_some(())
    });
    // Connected, and never read from.
    let stuck = std::os::unix::net::UnixStream::connect(&socket).expect("connect");
    let chunks = s.chunks[..end].to_vec();
    let writer = std::thread::spawn(move || {
        stream_until(&mut master, &chunks, 1.0, &AtomicBool::new(false));
        master
    });
    let master = writer.join().expect("writer");
    std::thread::sleep(Duration::from_millis(700));
    signal(&child, "-INT");
    let out = child.wait_with_output().expect("record");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    drop((master, slave, stuck));
    let (rec, _) = imu_dumper::io::dumper::read_recording(
        &dir.path().join("acc.txt"),
        &dir.path().join("gyr.txt"),
    )
    .expect("files");
    // One text line a sample.
    let sent: usize = s.chunks[..end]
        .iter()
        .map(|c| c.bytes.iter().filter(|b| **b == b'\n').count())
        .sum();
    assert!(
        rec.len() >= sent,
        "no sample lost: {} written, {sent} sent",
        rec.len()
    );
    let pets: Vec<Instant> = manager
        .messages()
        .into_iter()
        .filter(|(_, l)| l == "WATCHDOG=1")
        .map(|(t, _)| t)
        .collect();
    assert!(pets.len() >= 60, "{} pets in a minute", pets.len());
    let worst = pets.windows(2).map(|w| w[1] - w[0]).max().expect("pets");
    assert!(
        worst < Duration::from_millis(1000),
        "a heartbeat came late: {worst:?} between two"
    );
}
