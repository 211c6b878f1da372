//! Whole-process speed and peak memory of `imu-dumper calibrate` (file parsing included), on
//! the Xsens reference recording (`tests/data/xsens/`, decompressed to plain files as the C++
//! tool reads them, and as vendored, gzip) and on a simulated 10-minute 1 kHz recording (plain
//! and gzip).
//!
//! `cargo bench --bench speed` (optionally `-- RUNS`, default 15). Wall times are the median of
//! the runs; peak memory is the largest resident set of any run (`VmHWM`, reported by
//! `--timing`), also per sample of the recording.
//!
//! `-- --baseline REV` (a git revision of this repository, or the path of an `imu-dumper`
//! binary) compares a previous build with this one: the revision is exported with `git
//! archive` and built in release under `target/speed-baseline/`, then each case runs both
//! binaries in turns, alternating which goes first, so that a machine that slows down or speeds
//! up in the middle weighs on both alike. It prints the medians side by side and their ratio,
//! the peak memory of both, and, for the live calibration (a 1 kHz session of 40 poses, which
//! the worker calibrates whole after its last pose), the in-process `calibrate` time both
//! report: the live worker does that part only.
//! Figures to compare against, from the same machine class: imu_tk2's C++ tool takes about 0.63 s
//! and 78 MB on the Xsens recording (0.31 s with acc_use_means).

mod common;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");

fn vendored_xsens() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/xsens")
}

/// Decompress `gz` into `plain`.
fn unpack(gz: &Path, plain: &Path) {
    let mut input = imu_dumper::io::input::Input::open(gz).expect("open the vendored file");
    let mut out = std::fs::File::create(plain).expect("create the plain copy");
    std::io::copy(&mut input, &mut out).expect("decompress");
}

/// Compress `plain` into `gz` with gzip's default level, as an archive would be.
fn pack(plain: &Path, gz: &Path) {
    use flate2::{write::GzEncoder, Compression};
    let mut input = std::fs::File::open(plain).expect("open");
    let mut e = GzEncoder::new(
        std::fs::File::create(gz).expect("create"),
        Compression::default(),
    );
    std::io::copy(&mut input, &mut e).expect("compress");
    e.finish().expect("finish");
}

/// `imu-dumper simulate ARGS` into `acc` and `gyr`.
fn simulate(args: &[&str], acc: &Path, gyr: &Path) {
    let st = Command::new(BIN)
        .arg("simulate")
        .args(args)
        .arg("--acc-file")
        .arg(acc)
        .arg("--gyr-file")
        .arg(gyr)
        .output()
        .expect("simulate");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
}

fn lines_of(path: &Path) -> usize {
    std::fs::read(path)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

/// One run of `calibrate --timing`: wall seconds, the in-process `calibrate` part (ms) and the
/// peak RSS in bytes, as the process itself reports it (rusage of a spawned child would include
/// the spawning process's own memory).
fn run_once(bin: &Path, args: &[String], out_dir: &Path) -> (f64, f64, u64) {
    let t = Instant::now();
    let out = Command::new(bin)
        .arg("calibrate")
        .args(args)
        .arg("--out-dir")
        .arg(out_dir)
        .arg("--verbose=false")
        .arg("--timing")
        .stdout(Stdio::null())
        .output()
        .expect("run imu-dumper");
    let wall = t.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{} calibrate {args:?} failed: {err}",
        bin.display()
    );
    // From the `--timing` line only: a warning above it may say "calibrate" too.
    let calibrate_ms = err
        .lines()
        .find_map(|l| l.trim_start().strip_prefix("timing: "))
        .and_then(|l| l.split(", calibrate ").nth(1))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(f64::NAN);
    (
        wall,
        calibrate_ms,
        common::reported_peak_rss_kb(&err) * 1024,
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Run `calibrate --timing` `runs` times; returns (median wall s, largest peak RSS of a run in
/// bytes).
fn measure(args: &[String], out_dir: &Path, runs: usize) -> (f64, u64) {
    let mut times = Vec::with_capacity(runs);
    let mut rss = 0;
    for _ in 0..runs {
        let (wall, _, r) = run_once(Path::new(BIN), args, out_dir);
        times.push(wall);
        rss = rss.max(r);
    }
    (median(times), rss)
}

/// Medians of wall s and in-process calibrate ms, and the largest peak RSS, of each binary.
struct Side {
    wall: f64,
    calibrate_ms: f64,
    rss: u64,
}

/// `runs` runs of each binary in turns, the first of each turn alternating.
fn compare(bins: [&Path; 2], args: &[String], out_dir: &Path, runs: usize) -> [Side; 2] {
    let mut walls = [Vec::new(), Vec::new()];
    let mut cals = [Vec::new(), Vec::new()];
    let mut rss = [0u64; 2];
    for i in 0..runs {
        let order = if i % 2 == 0 { [0, 1] } else { [1, 0] };
        for k in order {
            let (w, c, r) = run_once(bins[k], args, out_dir);
            walls[k].push(w);
            cals[k].push(c);
            rss[k] = rss[k].max(r);
        }
    }
    let [w0, w1] = walls;
    let [c0, c1] = cals;
    [
        Side {
            wall: median(w0),
            calibrate_ms: median(c0),
            rss: rss[0],
        },
        Side {
            wall: median(w1),
            calibrate_ms: median(c1),
            rss: rss[1],
        },
    ]
}

/// The `--baseline` argument: a binary as it is, or a revision built under
/// `target/speed-baseline/`.
fn baseline_binary(spec: &str) -> PathBuf {
    let as_path = Path::new(spec);
    if as_path.is_file() {
        return as_path.to_path_buf();
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let git = |args: &[&str]| {
        let out = Command::new("git")
            .arg("-C")
            .arg(root)
            .args(args)
            .output()
            .expect("run git");
        assert!(
            out.status.success(),
            "git {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.stdout
    };
    let rev = String::from_utf8_lossy(&git(&[
        "rev-parse",
        "--verify",
        &format!("{spec}^{{commit}}"),
    ]))
    .trim()
    .to_string();
    let base = root.join("target/speed-baseline");
    let src = base.join(&rev);
    let bin = src.join("imu-dumper");
    if bin.is_file() {
        return bin;
    }
    std::fs::create_dir_all(&src).expect("create the baseline's folder");
    let tar = git(&["archive", "--format=tar", &rev]);
    let mut untar = Command::new("tar")
        .arg("-x")
        .arg("-C")
        .arg(&src)
        .stdin(Stdio::piped())
        .spawn()
        .expect("run tar");
    std::io::Write::write_all(untar.stdin.as_mut().expect("tar's input"), &tar).expect("feed tar");
    assert!(untar.wait().expect("tar").success(), "tar failed");
    eprintln!(
        "building the baseline {rev} (release) in {}",
        base.display()
    );
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let st = Command::new(cargo)
        .args([
            "build",
            "--release",
            "--bin",
            "imu-dumper",
            "--manifest-path",
        ])
        .arg(src.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(base.join("target"))
        .status()
        .expect("run cargo");
    assert!(st.success(), "building the baseline {rev} failed");
    std::fs::copy(base.join("target/release/imu-dumper"), &bin).expect("keep the baseline");
    bin
}

fn main() {
    let runs = common::runs_arg(15);
    let argv: Vec<String> = std::env::args().collect();
    let baseline = argv
        .iter()
        .position(|a| a == "--baseline")
        .map(|i| argv.get(i + 1).expect("--baseline REV or PATH"))
        .map(|spec| (spec.clone(), baseline_binary(spec)));
    let dir = tempfile::tempdir().expect("temp dir");
    let x = vendored_xsens();
    let xsens_acc = dir.path().join("xsens_acc.mat");
    let xsens_gyr = dir.path().join("xsens_gyro.mat");
    unpack(&x.join("xsens_acc.mat.gz"), &xsens_acc);
    unpack(&x.join("xsens_gyro.mat.gz"), &xsens_gyr);
    let xsens_lines = lines_of(&xsens_acc);
    let options: Vec<String> = vec![
        "--g_mag=9.81744".into(),
        "--init_interval_duration=50".into(),
        "--gyr_dt=-1".into(),
        "--nominal_1g_norm=4062".into(),
        "--min_num_intervals=12".into(),
        "--interval_n_samples=100".into(),
        "--max_iter=500".into(),
        "--init_acc_bias=32768".into(),
        "--init_gyr_scale=0.00015979546180888463".into(),
    ];
    let files = |a: &Path, g: &Path| -> Vec<String> {
        vec![
            format!("--acc_file={}", a.display()),
            format!("--gyr_file={}", g.display()),
        ]
    };
    let xsens = [files(&xsens_acc, &xsens_gyr), options.clone()].concat();
    let xsens_gz = [
        files(&x.join("xsens_acc.mat.gz"), &x.join("xsens_gyro.mat.gz")),
        options,
    ]
    .concat();
    let mut xsens_means = xsens.clone();
    xsens_means.push("--acc_use_means=true".into());

    // A 10-minute 1 kHz session: 50 s still and 122 poses (about 600,000 samples).
    let acc = dir.path().join("sim_acc.txt");
    let gyr = dir.path().join("sim_gyr.txt");
    simulate(
        &["--rate", "1000", "--poses", "122", "--seed", "3"],
        &acc,
        &gyr,
    );
    let sim_lines = lines_of(&acc);
    let sim = files(&acc, &gyr);
    let (acc_gz, gyr_gz) = (
        dir.path().join("sim_acc.txt.gz"),
        dir.path().join("sim_gyr.txt.gz"),
    );
    pack(&acc, &acc_gz);
    pack(&gyr, &gyr_gz);
    let sim_gz = files(&acc_gz, &gyr_gz);

    // The live calibration after pose 40: a 1 kHz session of 40 poses, calibrated whole, is
    // what the worker calibrates after its last pose.
    let (live_acc, live_gyr) = (
        dir.path().join("live_acc.txt"),
        dir.path().join("live_gyr.txt"),
    );
    simulate(
        &["--rate", "1000", "--poses", "40", "--seed", "3"],
        &live_acc,
        &live_gyr,
    );
    let live_lines = lines_of(&live_acc);
    let live = files(&live_acc, &live_gyr);

    if let Some((spec, base)) = &baseline {
        println!(
            "imu-dumper calibrate, whole process, median of {runs} runs of each build in turns: {spec} ({}) against this build",
            base.display()
        );
        println!(
            "{:<44} {:>10} {:>10} {:>7} {:>9} {:>9} {:>9}",
            "case", "base ms", "this ms", "ratio", "base MB", "this MB", "B/sample"
        );
        let cases: [(&str, &Vec<String>, usize); 4] = [
            ("xsens, IMU-TK example options", &xsens, xsens_lines),
            (
                "xsens, datasheet-free defaults",
                &xsens[..3].to_vec(),
                xsens_lines,
            ),
            ("simulated 1 kHz, 10 min", &sim, sim_lines),
            ("live calibration after pose 40 (1 kHz)", &live, live_lines),
        ];
        for (name, args, samples) in cases {
            let [b, c] = compare([base.as_path(), Path::new(BIN)], args, dir.path(), runs);
            println!(
                "{:<44} {:>10.1} {:>10.1} {:>7.3} {:>9.1} {:>9.1} {:>9.0}",
                name,
                b.wall * 1e3,
                c.wall * 1e3,
                c.wall / b.wall,
                b.rss as f64 / 1e6,
                c.rss as f64 / 1e6,
                c.rss as f64 / samples.max(1) as f64,
            );
            if name.starts_with("live") {
                println!(
                    "{:<44} {:>10.1} {:>10.1} {:>7.3}   (in-process calibrate ms: the worker's part)",
                    "",
                    b.calibrate_ms,
                    c.calibrate_ms,
                    c.calibrate_ms / b.calibrate_ms
                );
            }
        }
        println!("samples per file: xsens {xsens_lines}, simulated {sim_lines}, live {live_lines}");
        return;
    }

    println!("imu-dumper calibrate, whole process, median of {runs} runs");
    println!(
        "{:<44} {:>10} {:>10} {:>12} {:>22}",
        "case", "wall ms", "peak MB", "B/sample", "target"
    );
    let cases: [(&str, &Vec<String>, usize, &str); 6] = [
        (
            "xsens, IMU-TK example options",
            &xsens,
            xsens_lines,
            "25 ms, 20 MB",
        ),
        ("xsens, the same from .gz", &xsens_gz, xsens_lines, "-"),
        (
            "xsens, acc_use_means",
            &xsens_means,
            xsens_lines,
            "25 ms, 20 MB",
        ),
        (
            "xsens, datasheet-free defaults",
            &xsens[..3].to_vec(),
            xsens_lines,
            "25 ms, 20 MB",
        ),
        (
            "simulated 1 kHz, 10 min",
            &sim,
            sim_lines,
            "250 ms, 100 B/sample",
        ),
        ("simulated 1 kHz, 10 min, from .gz", &sim_gz, sim_lines, "-"),
    ];
    for (name, args, samples, target) in cases {
        let (wall, rss) = measure(args, dir.path(), runs);
        println!(
            "{:<44} {:>10.1} {:>10.1} {:>12.0} {:>22}",
            name,
            wall * 1e3,
            rss as f64 / 1e6,
            rss as f64 / samples.max(1) as f64,
            target
        );
    }
    println!("samples per file: xsens {xsens_lines}, simulated {sim_lines}");
}
