//! The recorder's own costs, measured on the real binary through a pseudo-terminal:
//! CPU while recording a 1 kHz stream in real time, memory per recorded sample, and the time
//! from SIGINT to durable files for a 10-minute 1 kHz recording.
//!
//! `cargo bench --bench recorder`. Targets: at most 2 % of one core at 1 kHz, at most 100 bytes
//! per sample, at most 0.3 s from SIGINT to durable files.

use std::fs;
use std::io::Write;
use std::os::fd::AsRawFd;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use imu_dumper::sim::stream::{self, Damage, StreamFormat};
use imu_dumper::sim::{simulate, SensorSpec, SessionConfig, SessionKind};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use serialport::{SerialPort, TTYPort};

fn pty() -> (TTYPort, TTYPort) {
    let (m, s) = TTYPort::pair().expect("pty");
    for p in [&m, &s] {
        // SAFETY: fcntl on our own descriptor, only FD_CLOEXEC (serialport does not set it).
        unsafe { libc::fcntl(p.as_raw_fd(), libc::F_SETFD, libc::FD_CLOEXEC) };
    }
    (m, s)
}

fn write_fully(master: &mut TTYPort, mut data: &[u8]) {
    while !data.is_empty() {
        match master.write(&data[..data.len().min(8192)]) {
            Ok(n) => data = &data[n..],
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
            Err(e) => panic!("pty write: {e}"),
        }
    }
}

fn spawn(slave: &str, dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_imu-dumper"))
        .args([
            "record",
            "--port",
            slave,
            "--no-calibrate",
            "--recover",
            "never",
        ])
        .args(["--time-unit", "us"])
        .arg("--acc-file")
        .arg(dir.join("acc.txt"))
        .arg("--gyr-file")
        .arg(dir.join("gyr.txt"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("imu-dumper record")
}

/// utime + stime of a process, seconds (from /proc/<pid>/stat, clock ticks of 100 Hz).
fn cpu_s(pid: u32) -> f64 {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // Fields after the command name, which is in parentheses and may contain spaces.
    let rest = stat.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of stat; `rest` starts at field 3.
    (tick(11) + tick(12)) / 100.0
}

fn rss_kb(pid: u32) -> u64 {
    let status = fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn wait_samples(dir: &Path, n: u64) {
    let j = dir.join("acc.txt.journal");
    let deadline = Instant::now() + Duration::from_secs(120);
    while Instant::now() < deadline {
        if fs::metadata(&j).map(|m| m.len()).unwrap_or(0) >= n * 64 {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("the recorder did not keep up");
}

fn main() {
    let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns");
    // 10 minutes at 1 kHz: 50 s still and 122 poses.
    let mut sc = SessionConfig::calibration(1000.0, 5);
    sc.n_poses = 122;
    let sim = simulate(&sc, &SensorSpec::mpu9250_like(), SessionKind::Calibration).expect("sim");
    let s = stream::encode(
        &sim.recording,
        &StreamFormat::Text(cfg),
        &Damage::default(),
        0.01,
        1.0,
        25.0,
    );
    let n = sim.recording.len();

    // 1. CPU at 1 kHz in real time, over 20 s of stream.
    let dir = tempfile::tempdir().expect("dir");
    let (mut master, slave) = pty();
    let child = spawn(&slave.name().expect("name"), dir.path());
    std::thread::sleep(Duration::from_millis(300));
    let cpu0 = cpu_s(child.id());
    let t0 = Instant::now();
    for c in s.chunks.iter().take_while(|c| c.send_s < 20.0) {
        let due = Duration::from_secs_f64(c.send_s);
        if let Some(w) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(w);
        }
        write_fully(&mut master, &c.bytes);
    }
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_s(child.id()) - cpu0;
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let _ = child.wait_with_output();
    println!(
        "recorder CPU at 1 kHz (text, real time): {:.2} % of one core ({cpu:.2} s over {wall:.1} s; target 2 %)",
        100.0 * cpu / wall
    );
    drop(slave);

    // 2. Memory per sample and 3. SIGINT to durable files, on the whole 10-minute stream
    //    sent as fast as the recorder takes it.
    let dir = tempfile::tempdir().expect("dir");
    let (mut master, slave) = pty();
    let child = spawn(&slave.name().expect("name"), dir.path());
    let first = s.chunks.len() / 20;
    for c in &s.chunks[..first] {
        write_fully(&mut master, &c.bytes);
    }
    std::thread::sleep(Duration::from_millis(500));
    let rss_start = rss_kb(child.id());
    let n_start = fs::metadata(dir.path().join("acc.txt.journal"))
        .map(|m| m.len() / 64)
        .unwrap_or(0);
    for c in &s.chunks[first..] {
        write_fully(&mut master, &c.bytes);
    }
    wait_samples(dir.path(), n as u64);
    let rss_end = rss_kb(child.id());
    let per_sample =
        (rss_end.saturating_sub(rss_start) as f64 * 1024.0) / (n as f64 - n_start as f64);
    println!(
        "memory per recorded sample: {per_sample:.0} bytes (RSS {rss_start} kB -> {rss_end} kB over {} samples; target 100)",
        n as u64 - n_start
    );
    let t = Instant::now();
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let acc = dir.path().join("acc.txt");
    let journal = dir.path().join("acc.txt.journal");
    let durable_now = || acc.exists() && !journal.exists();
    while !durable_now() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(1));
    }
    let durable = t.elapsed().as_secs_f64();
    let _ = child.wait_with_output();
    println!(
        "SIGINT to durable files, {n} samples at 1 kHz: {:.0} ms (target 300 ms)",
        durable * 1e3
    );
    drop(slave);
}
