//! Whole-process speed and peak memory of `imu-dumper calibrate` (file parsing included), on
//! the Xsens reference recording (`tests/data/xsens/`, decompressed to plain files as the C++
//! tool reads them, and as vendored, gzip) and on a simulated 10-minute 1 kHz recording (plain
//! and gzip).
//!
//! `cargo bench --bench speed` (optionally `-- RUNS`, default 15). Wall times are the median of
//! the runs; peak memory is the largest resident set of any run (`VmHWM`, reported by
//! `--timing`), also per sample of the recording.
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

fn lines_of(path: &Path) -> usize {
    std::fs::read(path)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count())
        .unwrap_or(0)
}

/// Run `calibrate --timing` `runs` times; returns (median wall s, largest peak RSS of a run in
/// bytes, as the process itself reports it: rusage of a spawned child would include the
/// spawning process's own memory).
fn measure(args: &[String], out_dir: &Path, runs: usize) -> (f64, u64) {
    let mut times = Vec::with_capacity(runs);
    let mut rss = 0;
    for _ in 0..runs {
        let t = Instant::now();
        let out = Command::new(BIN)
            .arg("calibrate")
            .args(args)
            .arg("--out-dir")
            .arg(out_dir)
            .arg("--verbose=false")
            .arg("--timing")
            .stdout(Stdio::null())
            .output()
            .expect("run imu-dumper");
        times.push(t.elapsed().as_secs_f64());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "imu-dumper calibrate {args:?} failed: {err}"
        );
        let kb = common::reported_peak_rss_kb(&err);
        rss = rss.max(kb * 1024);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    (times[times.len() / 2], rss)
}

fn main() {
    let runs = common::runs_arg(15);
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
    let st = Command::new(BIN)
        .args([
            "simulate", "--rate", "1000", "--poses", "122", "--seed", "3",
        ])
        .arg("--acc-file")
        .arg(&acc)
        .arg("--gyr-file")
        .arg(&gyr)
        .output()
        .expect("simulate");
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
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
