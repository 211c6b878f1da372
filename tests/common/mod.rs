//! Helpers shared by the integration tests that drive the real binary on pseudo-terminals.
//! Each test crate uses a different subset, hence the `dead_code` allowance.
#![allow(dead_code)]

pub mod manager;

use std::io::Write;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use imu_dumper::sim::stream::{self, Damage, Stream, StreamFormat};
use imu_dumper::sim::{simulate, SensorSpec, SessionConfig, SessionKind, SimOutput};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use serialport::TTYPort;

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");

/// A pty pair with both ends close-on-exec: serialport opens ptys without it, and a child that
/// inherited the master would keep the "device" alive after the test closed it.
pub fn pty() -> (TTYPort, TTYPort) {
    use std::os::fd::AsRawFd;
    let (m, s) = TTYPort::pair().expect("pty");
    for p in [&m, &s] {
        // SAFETY: fcntl on a descriptor we own, setting only FD_CLOEXEC.
        let rc = unsafe { libc::fcntl(p.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
        assert_eq!(rc, 0, "fcntl(FD_CLOEXEC)");
    }
    (m, s)
}

/// `imu-dumper record` on `port`, writing `dir/acc.txt` and `dir/gyr.txt`, with its port lock
/// and watch socket in `dir` (pty numbers are reused between parallel tests, and /run/lock is
/// shared), no configuration file, and `extra` options; stdout and stderr piped.
pub fn spawn_record(port: &str, dir: &Path, extra: &[&str]) -> Child {
    Command::new(BIN)
        .arg("record")
        .args(["--port", port])
        .arg("--acc-file")
        .arg(dir.join("acc.txt"))
        .arg("--gyr-file")
        .arg(dir.join("gyr.txt"))
        .args(["--recover", "never"])
        .arg("--lock-dir")
        .arg(dir)
        .args(extra)
        .env("NO_COLOR", "1")
        .env("IMU_DUMPER_CONFIG", "/dev/null")
        .env("IMU_DUMPER_RUNTIME_DIR", dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start imu-dumper record")
}

/// A duplicate of the terminal `slave` to hand to a child as its standard output.
pub fn stdout_on(slave: &TTYPort) -> std::process::Stdio {
    use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
    // SAFETY: dup of a descriptor the caller owns; the new descriptor is owned by the result.
    let fd = unsafe { libc::dup(slave.as_raw_fd()) };
    assert!(fd >= 0, "dup of the terminal");
    // SAFETY: `fd` is a fresh descriptor nothing else owns.
    std::process::Stdio::from(unsafe { OwnedFd::from_raw_fd(fd) })
}

/// Everything written to the terminal `master` until the child's side closes.
pub fn read_terminal(mut master: TTYPort) -> std::thread::JoinHandle<String> {
    use std::io::Read;
    std::thread::spawn(move || {
        let mut all = Vec::new();
        let mut buf = [0u8; 4096];
        loop {
            match master.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => all.extend_from_slice(&buf[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                // EIO: the last writer closed the slave.
                Err(_) => break,
            }
        }
        String::from_utf8_lossy(&all).into_owned()
    })
}

/// Write all of `data` to the master, retrying while the reader is behind; false when `stop`
/// was set first (the recorder ended and reads no more).
pub fn write_until(master: &mut TTYPort, mut data: &[u8], stop: &AtomicBool) -> bool {
    let deadline = Instant::now() + Duration::from_secs(60);
    while !data.is_empty() {
        if stop.load(Ordering::Relaxed) {
            return false;
        }
        match master.write(&data[..data.len().min(4096)]) {
            Ok(n) => data = &data[n..],
            Err(e) if Instant::now() < deadline && e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("writing to the pty master: {e}"),
        }
    }
    true
}

/// Write all of `data` to the master.
pub fn write_fully(master: &mut TTYPort, data: &[u8]) {
    write_until(master, data, &AtomicBool::new(false));
}

/// Send `sig` (`-INT`, `-TERM`, `-KILL`) to the child.
pub fn signal(child: &Child, sig: &str) {
    let st = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(st.success());
}

/// A 200 Hz calibration session of the simulated MPU-9250.
pub fn calibration_session(seed: u64) -> SimOutput {
    simulate(
        &SessionConfig::calibration(200.0, seed),
        &SensorSpec::mpu9250_like(),
        SessionKind::Calibration,
    )
    .expect("simulated session")
}

/// Run the binary to success, returning its output.
pub fn run_ok(args: &[&str]) -> std::process::Output {
    let out = Command::new(BIN)
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run imu-dumper");
    assert!(
        out.status.success(),
        "imu-dumper {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `sim` as an undamaged text stream `t,ax,ay,az,gx,gy,gz` with device time in microseconds
/// (starting at `device_time_offset_s`), in 50 ms chunks: every recording of it writes the same
/// bytes.
pub fn text_stream(sim: &SimOutput, device_time_offset_s: f64) -> Stream {
    let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns");
    stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.05,
        device_time_offset_s,
        25.0,
        None,
    )
}

/// Write chunks paced at `speed` times their send times, until `stop`.
pub fn stream_until(master: &mut TTYPort, chunks: &[stream::Chunk], speed: f64, stop: &AtomicBool) {
    let Some(first) = chunks.first() else { return };
    let start = Instant::now();
    for c in chunks {
        let due = Duration::from_secs_f64(((c.send_s - first.send_s) / speed).max(0.0));
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        if !write_until(master, &c.bytes, stop) {
            return;
        }
    }
}

/// Write every chunk paced at `speed` times their send times.
pub fn stream_paced(master: &mut TTYPort, chunks: &[stream::Chunk], speed: f64) {
    stream_until(master, chunks, speed, &AtomicBool::new(false));
}

/// A path as a command-line argument.
pub fn arg(path: &Path) -> String {
    path.display().to_string()
}

/// Wait until `dir/acc.txt.journal` has stopped growing for `quiet`: the recorder has read
/// everything sent so far.
pub fn wait_journal_quiet(dir: &Path, quiet: Duration) {
    let j = dir.join("acc.txt.journal");
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut last = (0u64, Instant::now());
    while Instant::now() < deadline {
        let len = std::fs::metadata(&j).map(|m| m.len()).unwrap_or(0);
        if len != last.0 {
            last = (len, Instant::now());
        } else if len > 0 && last.1.elapsed() >= quiet {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("the journal {} never settled", j.display());
}

/// Every valid sample sent is in `dir/acc.txt` and `dir/gyr.txt`, in order, with the values
/// sent, and timestamps from the device clock (t = 0 at the first sample written).
pub fn assert_all_valid_samples(dir: &Path, sim: &SimOutput, valid: &[usize]) {
    use imu_dumper::io::dumper::{read_recording, written_timestamp};
    let (rec, _) = read_recording(&dir.join("acc.txt"), &dir.join("gyr.txt")).expect("files");
    assert_eq!(
        rec.len(),
        valid.len(),
        "samples in the files vs valid samples sent"
    );
    let t0 = sim.recording.t_s[valid[0]];
    for (k, &i) in valid.iter().enumerate() {
        assert_eq!(
            rec.acc_raw[k], sim.recording.acc_raw[i],
            "acc of sample {i}"
        );
        assert_eq!(
            rec.gyr_raw[k], sim.recording.gyr_raw[i],
            "gyr of sample {i}"
        );
        let want = written_timestamp(sim.recording.t_s[i] - t0);
        assert!(
            (rec.t_s[k] - want).abs() <= 2e-6,
            "t of sample {i}: {} vs {want}",
            rec.t_s[k]
        );
    }
}
