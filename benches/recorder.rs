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

/// Write the chunks of `s` sent before `until_s`, in real time; the seconds it took.
fn stream_real_time(master: &mut TTYPort, s: &stream::Stream, until_s: f64) -> f64 {
    let t0 = Instant::now();
    for c in s.chunks.iter().take_while(|c| c.send_s < until_s) {
        let due = Duration::from_secs_f64(c.send_s);
        if let Some(w) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(w);
        }
        write_fully(master, &c.bytes);
    }
    t0.elapsed().as_secs_f64()
}

/// `n` watchers of the session on `socket`, each a thread that reads everything until the
/// session ends; their count of messages, and the last view, when joined.
fn watchers(
    socket: &Path,
    n: usize,
) -> Vec<std::thread::JoinHandle<(u64, Option<imu_dumper::session::View>)>> {
    use imu_dumper::session::socket::Message;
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
                let (mut got, mut last) = (0, None);
                while let Ok(next) = c.read() {
                    match next {
                        Next::Message(m, _) => {
                            got += 1;
                            if let Message::View { view } = *m {
                                last = Some(view);
                            }
                        }
                        Next::Quiet => {}
                        Next::Closed => break,
                    }
                }
                (got, last)
            })
        })
        .collect()
}

/// CPU time, seconds, of the threads of `pid` named one of `names` (`/proc/<pid>/task/*`:
/// `comm`, and `schedstat`'s time on CPU, in nanoseconds).
fn threads_cpu_s(pid: u32, names: &[&str]) -> f64 {
    let mut ns = 0u64;
    for t in fs::read_dir(format!("/proc/{pid}/task"))
        .into_iter()
        .flatten()
        .flatten()
    {
        let comm = fs::read_to_string(t.path().join("comm")).unwrap_or_default();
        if names.contains(&comm.trim()) {
            let sched = fs::read_to_string(t.path().join("schedstat")).unwrap_or_default();
            ns += sched
                .split_whitespace()
                .next()
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(0);
        }
    }
    ns as f64 * 1e-9
}

/// Wait for `child` and its CPU time, seconds: user + system from `wait4`'s rusage, to the
/// microsecond (`/proc/<pid>/stat` counts in 10 ms ticks, too coarse for 0.2 % of 20 s).
fn wait_cpu_s(child: Child) -> f64 {
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to overwrite.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child and writes only into `status` and `ru`.
    let r = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut ru) };
    assert_eq!(r, child.id() as libc::pid_t, "wait4");
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

/// A recorder with `n` watchers, the first 20 s of `s` streamed in real time.
struct WatchedRun {
    /// The whole process, start and stop included, over the 20 s of stream: % of one core.
    cpu_pct: f64,
    /// The watch socket's threads (accept, broadcast) over the same 20 s: % of one core.
    watcher_threads_pct: f64,
    /// At the end of the stream, kB.
    rss_kb: u64,
    /// The fewest messages a watcher got.
    got: u64,
    /// The views the session published (what a watcher got of them).
    views: u64,
    last_view: Option<imu_dumper::session::View>,
}

fn with_watchers(s: &stream::Stream, n: usize) -> WatchedRun {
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
    let wall = stream_real_time(&mut master, s, 20.0);
    let rss = rss_kb(child.id());
    let watcher_threads = threads_cpu_s(child.id(), &["watch-send", "watch-accept"]);
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let cpu = wait_cpu_s(child);
    let got: Vec<(u64, Option<imu_dumper::session::View>)> =
        readers.into_iter().filter_map(|r| r.join().ok()).collect();
    drop(slave);
    WatchedRun {
        cpu_pct: 100.0 * cpu / wall,
        watcher_threads_pct: 100.0 * watcher_threads / wall,
        rss_kb: rss,
        got: got.iter().map(|g| g.0).min().unwrap_or(0),
        views: got.iter().map(|g| g.0).max().unwrap_or(0),
        last_view: got.into_iter().find_map(|g| g.1),
    }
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
        None,
    );
    let n = sim.recording.len();

    // 1. CPU at 1 kHz in real time, over 20 s of stream.
    let dir = tempfile::tempdir().expect("dir");
    let (mut master, slave) = pty();
    let child = spawn(&slave.name().expect("name"), dir.path());
    std::thread::sleep(Duration::from_millis(300));
    let cpu0 = cpu_s(child.id());
    let wall = stream_real_time(&mut master, &s, 20.0);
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

    // 4. The cost of watchers: 0, 1 and 10 at 1 kHz, each case three times, turn about. The
    //    whole process's CPU varies by a few tenths of a percent from run to run whatever the
    //    watchers, so the cost is also measured where it is spent: the watchers' threads (to
    //    the nanosecond, from schedstat) and the view's serialisation on the recorder's thread
    //    (timed here on the session's own last view, times the views it published).
    let mut runs: Vec<(usize, WatchedRun)> = Vec::new();
    for _ in 0..3 {
        for w in [0, 1, 10] {
            let r = with_watchers(&s, w);
            eprintln!(
                "  {w:>2} watchers: {:.3} % of one core, watcher threads {:.4} %, RSS {} kB",
                r.cpu_pct, r.watcher_threads_pct, r.rss_kb
            );
            runs.push((w, r));
        }
    }
    let of = |w: usize| runs.iter().filter(move |r| r.0 == w).map(|r| &r.1);
    let mean =
        |w: usize, f: &dyn Fn(&WatchedRun) -> f64| of(w).map(f).sum::<f64>() / of(w).count() as f64;
    // One view's serialisation, as the publisher does it once per interval for all watchers.
    let view = runs
        .iter()
        .find_map(|r| r.1.last_view.clone())
        .expect("a watcher got a view");
    let line = imu_dumper::session::socket::Message::View { view: view.clone() };
    let k = 20_000;
    let t = Instant::now();
    let mut bytes = 0;
    for _ in 0..k {
        bytes += std::hint::black_box(&line).to_line().len();
    }
    let serialise_s = t.elapsed().as_secs_f64() / k as f64;
    let cpu0 = mean(0, &|r| r.cpu_pct);
    let rss0 = mean(0, &|r| r.rss_kb as f64);
    for w in [0, 1, 10] {
        let cpu = mean(w, &|r| r.cpu_pct);
        let rss = mean(w, &|r| r.rss_kb as f64);
        let threads = mean(w, &|r| r.watcher_threads_pct);
        let views = mean(w, &|r| r.views as f64);
        // Serialised only while a watcher is attached.
        let serial = if w > 0 {
            100.0 * views * serialise_s / 20.0
        } else {
            0.0
        };
        println!(
            "recorder at 1 kHz with {w:>2} watchers: process {cpu:.2} % of one core ({:+.2} % against none, run-to-run noise included), RSS {rss:.0} kB ({:+.0} kB); watcher threads {threads:.3} % + view serialisation {serial:.4} % = {:.3} % of a core{}",
            cpu - cpu0,
            rss - rss0,
            threads + serial,
            if w > 0 {
                format!(
                    " (each watcher got {} messages or more in 20 s)",
                    of(w).map(|r| r.got).min().unwrap_or(0)
                )
            } else {
                String::new()
            }
        );
    }
    let cost10 = mean(10, &|r| r.watcher_threads_pct)
        + 100.0 * mean(10, &|r| r.views as f64) * serialise_s / 20.0;
    println!(
        "10 watchers cost {cost10:.3} % of a core (their threads and the view's serialisation, {:.1} us a view of {} bytes) and {:.0} kB (targets 0.2 % and 1024 kB)",
        serialise_s * 1e6,
        bytes / k,
        mean(10, &|r| r.rss_kb as f64) - rss0
    );
}
