//! `simulate --pty`, the simulated IMU that scripts and the systemd scenarios plug in as a
//! device, stops on SIGINT and SIGTERM at once, whether or not anyone reads the
//! pseudo-terminal: a writer blocked on a full pty buffer still looks at the stop request. The
//! `demo`, which streams the same way into its own recorder, stops at once too.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{signal, BIN};

/// Start `simulate --pty` (a long session at real time, so it is still streaming when the
/// signal comes), wait until it named its pseudo-terminal, leave it unread for `unread`, then
/// send `sig`: the exit status and how long the stop took.
fn stop_after(sig: &str, unread: Duration) -> (std::process::ExitStatus, Duration, String) {
    let mut child = Command::new(BIN)
        .args(["simulate", "--pty", "--rate", "1000", "--speed", "50"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start simulate --pty");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let mut name = String::new();
    stdout.read_line(&mut name).expect("the pty's name");
    assert!(name.starts_with("/dev/"), "first line {name:?}");
    // 50x real time at 1 kHz fills a pty buffer nobody reads within a fraction of a second.
    std::thread::sleep(unread);
    assert!(
        child.try_wait().expect("try_wait").is_none(),
        "simulate ended before the signal"
    );
    signal_and_wait(child, sig)
}

/// Send `sig` to `child` and wait for it: its exit status, how long it took, its stderr.
fn signal_and_wait(mut child: Child, sig: &str) -> (std::process::ExitStatus, Duration, String) {
    let sent = Instant::now();
    signal(&child, sig);
    let status = child.wait().expect("wait");
    let took = sent.elapsed();
    let mut stderr = String::new();
    if let Some(mut e) = child.stderr.take() {
        std::io::Read::read_to_string(&mut e, &mut stderr).ok();
    }
    (status, took, stderr)
}

#[test]
fn simulate_pty_stops_on_sigterm_and_sigint_though_nobody_reads() {
    for sig in ["-TERM", "-INT"] {
        let (status, took, stderr) = stop_after(sig, Duration::from_secs(2));
        assert!(status.success(), "{sig}: {status:?}\n{stderr}");
        assert!(
            !stderr.contains("timed out"),
            "{sig}: the writer waited for a reader\n{stderr}"
        );
        // Bound far above the ~0.6 s a stop takes (0.5 s of it the drain pause) and far below
        // the 30 s a writer waiting for a reader took: noisy machines pass, the bug does not.
        assert!(
            took < Duration::from_secs(10),
            "{sig}: took {took:?}\n{stderr}"
        );
    }
}

/// `demo` on SIGTERM in the middle of its session: the simulated IMU stops at once, the
/// recorder keeps what it has, and the too-short recording ends in exit 65 (not possible),
/// long before the replay would have ended.
#[test]
fn demo_stops_on_sigterm_and_keeps_the_recording() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mut child = Command::new(BIN)
        .args(["demo", "--speed", "5"])
        .arg("--out-dir")
        .arg(dir.path())
        .arg("--lock-dir")
        .arg(dir.path())
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start demo");
    let mut stdout = BufReader::new(child.stdout.take().expect("stdout"));
    let mut first = String::new();
    stdout.read_line(&mut first).expect("the demo's first line");
    assert!(first.starts_with("demo: simulated IMU on "), "{first:?}");
    // The replay takes 232 s / 5 = 46 s: a second in, it is streaming.
    std::thread::sleep(Duration::from_secs(1));
    let (status, took, stderr) = signal_and_wait(child, "-TERM");
    assert_eq!(status.code(), Some(65), "{stderr}");
    assert!(stderr.contains("the recording is kept"), "{stderr}");
    let acc = std::fs::read_to_string(dir.path().join("acc.txt")).expect("acc.txt");
    assert!(
        acc.lines().filter(|l| !l.starts_with('#')).count() > 100,
        "the samples of the first second are kept"
    );
    // Generous: the stop takes about 0.1 s; the replay would take 45 s more.
    assert!(took < Duration::from_secs(10), "took {took:?}\n{stderr}");
}
