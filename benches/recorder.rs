//! The recorder's own costs, measured on the real binary through a pseudo-terminal:
//! CPU while recording a 1 kHz stream in real time, memory per recorded sample, and the time
//! from SIGINT to durable files for a 10-minute 1 kHz recording.
//!
//! `cargo bench --bench recorder`. Targets: at most 2 % of one core at 1 kHz, at most 100 bytes
//! per sample, at most 0.3 s from SIGINT to durable files; with 10 watchers attached
//! (`imu-dumper watch`, here reader threads of the bench), at most 0.2 % of a core and 1 MB
//! more than with none, measured in the same run, turn about.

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
        .env("IMU_DUMPER_RUNTIME_DIR", dir.join("run"))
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

/// `n` watchers of the session on `socket`, each a thread that reads everything until the
/// session ends; their count of messages when joined.
fn watchers(socket: &Path, n: usize) -> Vec<std::thread::JoinHandle<u64>> {
    use imu_dumper::session::socket::{Connection, Next};
    let deadline = Instant::now() + Duration::from_secs(30);
    while !socket.exists() {
        assert!(
            Instant::now() < deadline,
            "no watch socket {}",
            socket.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    (0..n)
        .map(|_| {
            let mut c = Connection::open(socket).expect("watch");
            std::thread::spawn(move || {
                let mut got = 0;
                while let Ok(Next::Message(..) | Next::Quiet) = c.read() {
                    got += 1;
                }
                got
            })
        })
        .collect()
}

/// CPU (% of one core) and RSS (kB, at the end) of a recorder with `n` watchers over the first
/// 20 s of `s`, streamed in real time; and the messages each watcher got.
fn with_watchers(s: &stream::Stream, n: usize) -> (f64, u64, u64) {
    let dir = tempfile::tempdir().expect("dir");
    let (mut master, slave) = pty();
    let name = slave.name().expect("name");
    let child = spawn(&name, dir.path());
    let socket = dir
        .path()
        .join("run")
        .join(Path::new(&name).file_name().expect("pty name"))
        .join("watch.sock");
    let readers = watchers(&socket, n);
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
    let rss = rss_kb(child.id());
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let _ = child.wait_with_output();
    let got: Vec<u64> = readers.into_iter().map(|r| r.join().unwrap_or(0)).collect();
    drop(slave);
    (100.0 * cpu / wall, rss, got.into_iter().min().unwrap_or(0))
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

    // 4. The cost of watchers: 0, 1 and 10 at 1 kHz, each case twice, turn about.
    let mut runs: Vec<(usize, f64, u64, u64)> = Vec::new();
    for _ in 0..2 {
        for w in [0, 1, 10] {
            let (cpu, rss, got) = with_watchers(&s, w);
            runs.push((w, cpu, rss, got));
        }
    }
    let mean = |w: usize| {
        let r: Vec<_> = runs.iter().filter(|r| r.0 == w).collect();
        let k = r.len() as f64;
        (
            r.iter().map(|r| r.1).sum::<f64>() / k,
            r.iter().map(|r| r.2 as f64).sum::<f64>() / k,
            r.iter().map(|r| r.3).min().unwrap_or(0),
        )
    };
    let (cpu0, rss0, _) = mean(0);
    for w in [0, 1, 10] {
        let (cpu, rss, got) = mean(w);
        println!(
            "recorder at 1 kHz with {w:>2} watchers: {cpu:.2} % of one core, RSS {rss:.0} kB; +{:.2} % and {:+.0} kB against none{}",
            cpu - cpu0,
            rss - rss0,
            if w > 0 { format!(" (each watcher got {got} messages or more in 20 s)") } else { String::new() }
        );
    }
    let (cpu10, rss10, _) = mean(10);
    println!(
        "10 watchers cost {:.2} % of a core and {:.0} kB (targets 0.2 % and 1024 kB)",
        cpu10 - cpu0,
        rss10 - rss0
    );
}
