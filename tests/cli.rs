//! Integration tests that run the real `imu-dumper` binary: imu_tk2 option spellings, output
//! names, accuracy on simulated sessions, exit codes and messages, the JSON report, `--ini`,
//! `--plot`, `apply`, `--help` and reproducibility.
//!
//! Fixtures are made at test time with `imu-dumper simulate` (a 200 Hz calibration session,
//! about 0.1 s to write and well under a second to calibrate) or written by hand inside the
//! test. Golden files live in `tests/golden/cli_*`; `UPDATE_GOLDEN=1 cargo test --test cli`
//! rewrites them (review the change before committing it).

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use imu_dumper::io::params::load_calibration;
use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");
/// The default `g_mag` (imu_tk2's).
const G_DEFAULT: f64 = 9.805622;
/// Exit codes documented in `src/app/errors.rs`. 2 is clap's (an unknown option, a value that
/// does not parse); the others are the binary's, in the sysexits range.
const EXIT_CLAP_USAGE: i32 = 2;
/// EX_USAGE: an option value that parses but cannot be used.
const EXIT_USAGE: i32 = 64;
/// EX_DATAERR: a malformed or inconsistent data or parameter file.
const EXIT_DATA_ERR: i32 = 65;
/// EX_DATAERR as well: the data cannot support a calibration.
const EXIT_NOT_POSSIBLE: i32 = 65;
/// EX_CONFIG: the configuration file of `record` cannot be used.
const EXIT_CONFIG: i32 = 78;

/// What a run of the binary produced.
#[derive(Debug)]
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

impl Run {
    fn ok(&self) -> bool {
        self.code == Some(0)
    }

    /// Panic with both streams unless the run succeeded.
    fn expect_ok(self, what: &str) -> Self {
        assert!(self.ok(), "{what}: expected exit 0\n{self}");
        self
    }
}

impl std::fmt::Display for Run {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "exit code: {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.code, self.stdout, self.stderr
        )
    }
}

/// Run the binary in `dir` with `args` and extra environment variables. Logging is made
/// deterministic: no `RUST_LOG` from the caller, no colours.
fn run_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Run {
    let mut cmd = Command::new(BIN);
    cmd.args(args)
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .env("NO_COLOR", "1");
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("running {BIN}: {e}"));
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Run the binary in `dir` with `args`.
fn run(dir: &Path, args: &[&str]) -> Run {
    run_env(dir, args, &[])
}

/// `imu-dumper simulate` a 200 Hz calibration session into `dir/<acc>` and `dir/<gyr>` (with the
/// `.truth` files). `poses: None` keeps the simulator's default (40).
fn simulate_named(dir: &Path, seed: u64, poses: Option<usize>, acc: &str, gyr: &str) {
    let seed = seed.to_string();
    let poses = poses.map(|p| p.to_string());
    let mut args = vec![
        "simulate",
        "--session",
        "calibration",
        "--rate",
        "200",
        "--seed",
        &seed,
        "--acc-file",
        acc,
        "--gyr-file",
        gyr,
        "--truth",
    ];
    if let Some(p) = &poses {
        args.extend(["--poses", p.as_str()]);
    }
    run(dir, &args).expect_ok("simulate");
}

/// [`simulate_named`] into `dir/acc` and `dir/gyr`.
fn simulate(dir: &Path, seed: u64) {
    simulate_named(dir, seed, None, "acc", "gyr");
}

fn tempdir() -> tempfile::TempDir {
    tempfile::tempdir().expect("creating a temporary directory")
}

fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn read_bytes(path: &Path) -> Vec<u8> {
    fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn write(path: &Path, text: &str) {
    fs::write(path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Every file and folder under `dir` (relative paths), to check that a failed run left nothing
/// behind (no result, no temporary file).
fn listing(dir: &Path) -> BTreeSet<PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<PathBuf>) {
        for e in fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let p = e.expect("directory entry").path();
            out.insert(p.strip_prefix(root).expect("under root").to_path_buf());
            if p.is_dir() {
                walk(root, &p, out);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out
}

/// Run a command that must fail with `code` (any non-zero code for `None`) and must leave `dir`
/// exactly as it was.
fn expect_failure_without_output(dir: &Path, args: &[&str], code: Option<i32>, what: &str) -> Run {
    let before = listing(dir);
    let r = run(dir, args);
    match code {
        Some(c) => assert_eq!(r.code, Some(c), "{what}: wrong exit code\n{r}"),
        None => assert!(
            r.code.is_some_and(|c| c != 0),
            "{what}: expected a failure\n{r}"
        ),
    }
    let after = listing(dir);
    let new: Vec<_> = after.difference(&before).collect();
    assert!(new.is_empty(), "{what}: a failed run wrote {new:?}\n{r}");
    r
}

/// The lines of an IMUCalibDumper file, split into their (at most 4) fields.
fn fields(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .map(|v| v.parse().unwrap_or_else(|_| panic!("bad number in {l:?}")))
                .collect()
        })
        .collect()
}

/// A hand-made IMUCalibDumper file: `n` samples at 100 Hz with plausible raw counts.
fn handmade(n: usize) -> Vec<String> {
    (0..n)
        .map(|i| {
            format!(
                "\t{:.6}\t{}\t{}\t{}",
                i as f64 * 0.01,
                100 + i,
                -200 + (i % 7) as i64,
                16000 - (i % 3) as i64
            )
        })
        .collect()
}

fn join_lines(lines: &[String]) -> String {
    let mut s = lines.join("\n");
    s.push('\n');
    s
}

/// A minimal line diff with 1-based line numbers; changed lines shown with `{:?}` so that tabs
/// and trailing spaces are visible.
fn line_diff(want: &str, got: &str) -> String {
    let w: Vec<&str> = want.split('\n').collect();
    let g: Vec<&str> = got.split('\n').collect();
    let mut out = String::new();
    for i in 0..w.len().max(g.len()) {
        match (w.get(i), g.get(i)) {
            (Some(a), Some(b)) if a == b => {
                let _ = writeln!(out, "  {:4} {a}", i + 1);
            }
            (a, b) => {
                if let Some(a) = a {
                    let _ = writeln!(out, "- {:4} {a:?}", i + 1);
                }
                if let Some(b) = b {
                    let _ = writeln!(out, "+ {:4} {b:?}", i + 1);
                }
            }
        }
    }
    out
}

/// Compare `got` with `tests/golden/<name>`; `UPDATE_GOLDEN=1` rewrites the file instead.
fn assert_golden(name: &str, got: &str) {
    assert!(
        name.starts_with("cli_"),
        "this file owns only cli_* golden files"
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        write(&path, got);
        return;
    }
    let want = fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (UPDATE_GOLDEN=1 creates it)", path.display()));
    if want != got {
        panic!(
            "{} differs (- golden, + got; UPDATE_GOLDEN=1 rewrites it):\n{}",
            path.display(),
            line_diff(&want, got)
        );
    }
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn num(v: &Value, what: &str) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("{what}: expected a number, found {v}"))
}

/// `v` as three numbers.
fn vec3(v: &Value, what: &str) -> [f64; 3] {
    let a = v
        .as_array()
        .unwrap_or_else(|| panic!("{what}: expected an array, found {v}"));
    assert_eq!(a.len(), 3, "{what}: {v}");
    [num(&a[0], what), num(&a[1], what), num(&a[2], what)]
}

/// `v` as three rows of three numbers.
fn mat3(v: &Value, what: &str) -> [[f64; 3]; 3] {
    let a = v
        .as_array()
        .unwrap_or_else(|| panic!("{what}: expected an array of rows, found {v}"));
    assert_eq!(a.len(), 3, "{what}: {v}");
    [vec3(&a[0], what), vec3(&a[1], what), vec3(&a[2], what)]
}

fn assert_rel(got: f64, want: f64, rel: f64, what: &str) {
    let tol = rel * want.abs().max(f64::MIN_POSITIVE);
    assert!(
        (got - want).abs() <= tol,
        "{what}: {got:e} differs from {want:e} by more than {rel:e} relative"
    );
}

/// Row-major copy of a nalgebra matrix.
fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = m[(i, j)];
        }
    }
    r
}

/// True when `stderr` names line `line` (as `path:line:` or `line N`).
fn names_line(stderr: &str, line: usize) -> bool {
    stderr.contains(&format!(":{line}:")) || stderr.contains(&format!("line {line}"))
}

/// True when `stderr` names the column `field` of a sample line.
fn names_field(stderr: &str, field: &str) -> bool {
    stderr.contains(&format!("`{field}`"))
        || stderr.contains(&format!("field {field}"))
        || stderr.contains(&format!("column {field}"))
}

/// Mean of the Euclidean norm of the samples with `t < t_max`.
fn mean_norm_before(samples: &[Vec<f64>], t_max: f64) -> f64 {
    let norms: Vec<f64> = samples
        .iter()
        .filter(|s| s[0] < t_max)
        .map(|s| (s[1] * s[1] + s[2] * s[2] + s[3] * s[3]).sqrt())
        .collect();
    assert!(!norms.is_empty(), "no sample before {t_max} s");
    norms.iter().sum::<f64>() / norms.len() as f64
}

// ---------------------------------------------------------------------------------------------
// 1. imu_tk2 spellings and output names
// ---------------------------------------------------------------------------------------------

#[test]
fn imu_tk2_command_line_works_and_outputs_land_next_to_the_input() {
    let dir = tempdir();
    let d = dir.path();
    fs::create_dir(d.join("sub")).unwrap();
    simulate_named(d, 11, None, "sub/acc.mat", "sub/gyro.mat");

    let before = listing(d);
    let r = run(
        d,
        &[
            "calibrate",
            "--acc_file=sub/acc.mat",
            "--gyr_file=sub/gyro.mat",
            "--acc_use_means=true",
            "--opt_gyr_b=1",
            "--gyr_dt=-1",
            "--verbose=false",
            "--suffix=x",
        ],
    )
    .expect_ok("imu_tk2 spelling");
    // Exactly the three outputs, appended to the full input names, next to the inputs.
    let new: BTreeSet<PathBuf> = listing(d).difference(&before).cloned().collect();
    let want: BTreeSet<PathBuf> = ["sub/acc.mat.x", "sub/gyro.mat.x", "sub/acc.mat.x.json"]
        .iter()
        .map(PathBuf::from)
        .collect();
    assert_eq!(new, want, "{r}");
    let rep = json(&d.join("sub/acc.mat.x.json"));
    let o = &rep["options"];
    assert_eq!(o["acc_use_means"], Value::Bool(true), "{o}");
    assert_eq!(o["opt_gyr_b"], Value::Bool(true), "{o}");
    assert_eq!(num(&o["gyr_dt"], "gyr_dt"), -1.0);
    // The parameter files parse back.
    load_calibration(&d.join("sub/acc.mat.x"), &d.join("sub/gyro.mat.x"))
        .expect("the written parameter files read back");

    // --verbose=false prints less than the default (imu_tk2's verbose=true).
    let loud = run(
        d,
        &[
            "calibrate",
            "--acc_file=sub/acc.mat",
            "--gyr_file=sub/gyro.mat",
            "--suffix=loud",
        ],
    )
    .expect_ok("default verbosity");
    assert!(
        r.stdout.lines().count() < loud.stdout.lines().count(),
        "--verbose=false did not reduce the output:\n{r}\n{loud}"
    );

    // --out-dir: the same names inside D (created), nothing next to the input.
    let before = listing(d);
    run(
        d,
        &[
            "calibrate",
            "--acc_file=sub/acc.mat",
            "--gyr_file=sub/gyro.mat",
            "--verbose=false",
            "--suffix=y",
            "--out-dir",
            "D/e",
        ],
    )
    .expect_ok("--out-dir");
    let new: BTreeSet<PathBuf> = listing(d).difference(&before).cloned().collect();
    let want: BTreeSet<PathBuf> = [
        "D",
        "D/e",
        "D/e/acc.mat.y",
        "D/e/gyro.mat.y",
        "D/e/acc.mat.y.json",
    ]
    .iter()
    .map(PathBuf::from)
    .collect();
    assert_eq!(new, want);
}

#[test]
fn alternative_spellings_parse_and_do_what_they_say() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 12);
    let base = ["calibrate", "--verbose=false"];
    let calib = |extra: &[&str], suffix: &str| -> Value {
        let sfx = format!("--suffix={suffix}");
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        args.push(&sfx);
        run(d, &args).expect_ok(&format!("{extra:?}"));
        json(&d.join(format!("acc.{suffix}.json")))
    };

    // Our spelling, space-separated values.
    let reference = calib(&["--acc-file", "acc", "--gyr-file", "gyr"], "ref");
    assert_eq!(reference["options"]["opt_gyr_b"], Value::Bool(false));
    // imu_tk2's names with space-separated values, a negative number among them.
    let r = calib(
        &["--acc_file", "acc", "--gyr_file", "gyr", "--gyr_dt", "-1"],
        "neg",
    );
    assert_eq!(num(&r["options"]["gyr_dt"], "gyr_dt"), -1.0);
    // A positive fixed period really is taken.
    let r = calib(
        &[
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--gyr_dt",
            "0.005",
        ],
        "dt",
    );
    assert_eq!(num(&r["options"]["gyr_dt"], "gyr_dt"), 0.005);
    // A bare boolean flag means true, also when another option follows.
    let r = calib(
        &["--opt_gyr_b", "--acc-file", "acc", "--gyr-file", "gyr"],
        "bare",
    );
    assert_eq!(r["options"]["opt_gyr_b"], Value::Bool(true));
    // `--flag false` (space-separated boolean).
    let r = calib(
        &[
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--acc_use_means",
            "false",
        ],
        "spacebool",
    );
    assert_eq!(r["options"]["acc_use_means"], Value::Bool(false));
    // g_mag reaches the calibration.
    let r = calib(
        &["--acc-file", "acc", "--gyr-file", "gyr", "--g_mag=9.81"],
        "g",
    );
    assert_eq!(num(&r["options"]["g_mag"], "g_mag"), 9.81);

    // alpha and use_acc_G are accepted and change nothing.
    calib(
        &[
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--use_acc_G=true",
            "--alpha=0.5",
        ],
        "unused",
    );
    calib(
        &[
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--use_acc_G",
            "--alpha",
            "-0.5",
        ],
        "unused2",
    );
    for s in ["unused", "unused2"] {
        for f in ["acc", "gyr"] {
            assert_eq!(
                read_bytes(&d.join(format!("{f}.{s}"))),
                read_bytes(&d.join(format!("{f}.ref"))),
                "{f}.{s}: alpha/use_acc_G changed the result"
            );
        }
    }

    // A boolean that is not one: usage error naming the value, nothing written.
    let r = expect_failure_without_output(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--acc_use_means=maybe",
        ],
        Some(EXIT_CLAP_USAGE),
        "--acc_use_means=maybe",
    );
    assert!(r.stderr.contains("maybe"), "{r}");
}

// ---------------------------------------------------------------------------------------------
// 2. Accuracy through the binary
// ---------------------------------------------------------------------------------------------

#[test]
fn calibration_of_a_simulated_session_recovers_the_true_parameters() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 21);
    run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
        ],
    )
    .expect_ok("calibrate");
    let est = load_calibration(&d.join("acc.params"), &d.join("gyr.params")).expect("estimate");
    let truth = load_calibration(&d.join("acc.truth"), &d.join("gyr.truth")).expect("truth");

    let check = |name: &str,
                 est: &imu_dumper::calib::TriadParams,
                 truth: &imu_dumper::calib::TriadParams,
                 max_ppm: f64,
                 max_deg: f64| {
        for i in 0..3 {
            let ppm = (est.scale[i] / truth.scale[i] - 1.0) * 1e6;
            assert!(
                ppm.abs() < max_ppm,
                "{name} scale {i}: {ppm:.0} ppm from the truth (limit {max_ppm}): {} vs {}",
                est.scale[i],
                truth.scale[i]
            );
            for j in 0..3 {
                if i != j {
                    let deg = (est.t[(i, j)] - truth.t[(i, j)]).to_degrees();
                    assert!(
                        deg.abs() < max_deg,
                        "{name} misalignment ({i},{j}): {deg:.4} deg from the truth (limit {max_deg}): {} vs {}",
                        est.t[(i, j)],
                        truth.t[(i, j)]
                    );
                }
            }
        }
    };
    check("accelerometer", &est.acc, &truth.acc, 300.0, 0.05);
    check("gyroscope", &est.gyr, &truth.gyr, 800.0, 0.1);
    // Without use_gyr_G the written G is zero.
    assert_eq!(rows(&est.gyr_g), [[0.0; 3]; 3]);
}

// ---------------------------------------------------------------------------------------------
// 3. Exit codes and messages
// ---------------------------------------------------------------------------------------------

/// Write `acc_name` (from `acc`) and a clean hand-made `gyr` into `d`; return the arguments of a
/// calibrate run on them.
fn bad_acc_case(d: &Path, acc_name: &str, acc: &str) -> Vec<String> {
    write(&d.join(acc_name), acc);
    write(&d.join("gyr"), &join_lines(&handmade(20)));
    ["calibrate", "--acc-file", acc_name, "--gyr-file", "gyr"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

fn as_strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn malformed_number_is_bad_input_naming_file_line_and_field() {
    let dir = tempdir();
    let d = dir.path();
    let mut lines = handmade(20);
    lines[4] = "1.0 2.0 abc 4.0".into();
    let args = bad_acc_case(d, "acc_bad", &join_lines(&lines));
    let r = expect_failure_without_output(d, &as_strs(&args), Some(EXIT_DATA_ERR), "abc on line 5");
    assert!(r.stderr.contains("acc_bad"), "file not named\n{r}");
    assert!(names_line(&r.stderr, 5), "line 5 not named\n{r}");
    assert!(names_field(&r.stderr, "y"), "field y not named\n{r}");
    assert!(r.stderr.contains("abc"), "the bad token not shown\n{r}");
}

#[test]
fn nan_value_is_bad_input_naming_the_field() {
    let dir = tempdir();
    let d = dir.path();
    let mut lines = handmade(20);
    lines[6] = "\t0.060000\t1.0e2\t-2.0e2\tNaN".into();
    let args = bad_acc_case(d, "acc_nan", &join_lines(&lines));
    let r = expect_failure_without_output(d, &as_strs(&args), Some(EXIT_DATA_ERR), "NaN");
    assert!(r.stderr.contains("acc_nan"), "file not named\n{r}");
    assert!(names_line(&r.stderr, 7), "line 7 not named\n{r}");
    assert!(names_field(&r.stderr, "z"), "field z not named\n{r}");

    // The same in the gyroscope file, in the timestamp column.
    let mut g = handmade(20);
    g[2] = "\tnan\t1\t2\t3".into();
    write(&d.join("acc_ok"), &join_lines(&handmade(20)));
    write(&d.join("gyr_nan"), &join_lines(&g));
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--acc-file", "acc_ok", "--gyr-file", "gyr_nan"],
        Some(EXIT_DATA_ERR),
        "NaN timestamp",
    );
    assert!(r.stderr.contains("gyr_nan"), "file not named\n{r}");
    assert!(names_line(&r.stderr, 3), "line 3 not named\n{r}");
    assert!(names_field(&r.stderr, "timestamp"), "field not named\n{r}");
}

#[test]
fn unsorted_timestamps_are_bad_input_naming_the_line() {
    let dir = tempdir();
    let d = dir.path();
    let mut lines = handmade(20);
    lines.swap(6, 7); // line 8 now holds an earlier time than line 7
    let args = bad_acc_case(d, "acc_unsorted", &join_lines(&lines));
    let r = expect_failure_without_output(d, &as_strs(&args), Some(EXIT_DATA_ERR), "unsorted");
    assert!(r.stderr.contains("acc_unsorted"), "file not named\n{r}");
    assert!(names_line(&r.stderr, 8), "line 8 not named\n{r}");
}

#[test]
fn empty_file_is_bad_input() {
    let dir = tempdir();
    let d = dir.path();
    for (name, text) in [("acc_empty", ""), ("acc_blank", "\n\n# only a comment\n\n")] {
        let args = bad_acc_case(d, name, text);
        let r = expect_failure_without_output(d, &as_strs(&args), Some(EXIT_DATA_ERR), name);
        assert!(r.stderr.contains(name), "file not named\n{r}");
    }
}

/// What used to be one "bad input" code is three sysexits codes, by what is wrong: an option
/// value (64, EX_USAGE), a data file (65, EX_DATAERR) or the configuration file (78, EX_CONFIG).
#[test]
fn an_unusable_option_a_bad_data_file_and_a_bad_config_file_have_their_own_codes() {
    let dir = tempdir();
    let d = dir.path();
    write(&d.join("acc"), &join_lines(&handmade(20)));
    write(&d.join("gyr"), &join_lines(&handmade(20)));
    let mut bad_acc = handmade(20);
    bad_acc[4] = "1.0 2.0 abc 4.0".into();
    write(&d.join("acc_bad"), &join_lines(&bad_acc));
    write(&d.join("bad.toml"), "[port]\nbaud = 9600\nbad_key = 1\n");
    let no_config = [("IMU_DUMPER_CONFIG", "/dev/null")];

    // 64: values that parse but cannot be used, from `calibrate`, `noise` and `record`.
    for args in [
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--win_n_samples",
            "10",
        ][..],
        &["noise", "--acc-file", "acc", "--gyr-file", "gyr"][..],
        &["record", "--port", "/dev/nonexistent-imu", "--poses", "0"][..],
    ] {
        let r = run_env(d, args, &no_config);
        assert_eq!(r.code, Some(EXIT_USAGE), "{args:?}\n{r}");
    }
    // 65: a malformed acc file, and a malformed parameter file.
    expect_failure_without_output(
        d,
        &["calibrate", "--acc-file", "acc_bad", "--gyr-file", "gyr"],
        Some(EXIT_DATA_ERR),
        "a malformed acc file",
    );
    write(&d.join("bad.params"), "1 0 0\n0 1\n");
    let r = run(
        d,
        &[
            "apply",
            "--params",
            "bad.params",
            "bad.params",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--out",
            "o/cal_",
        ],
    );
    assert_eq!(r.code, Some(EXIT_DATA_ERR), "a malformed params file\n{r}");
    // 78: a bad configuration file, from `record --config`, `IMU_DUMPER_CONFIG` and `check-config`.
    for (args, env) in [
        (&["record", "--config", "bad.toml"][..], &no_config[..]),
        (&["record"][..], &[("IMU_DUMPER_CONFIG", "bad.toml")][..]),
        (&["check-config", "bad.toml"][..], &no_config[..]),
    ] {
        let r = run_env(d, args, env);
        assert_eq!(r.code, Some(EXIT_CONFIG), "{args:?}\n{r}");
        assert!(r.stderr.contains("bad_key"), "{args:?}\n{r}");
    }
}

#[test]
fn missing_file_fails_naming_the_path() {
    let dir = tempdir();
    let d = dir.path();
    write(&d.join("acc"), &join_lines(&handmade(20)));
    for args in [
        [
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "no_such_gyr",
        ],
        [
            "calibrate",
            "--acc-file",
            "no_such_acc",
            "--gyr-file",
            "acc",
        ],
    ] {
        let before = listing(d);
        let r = run(d, &args);
        assert!(r.code.is_some_and(|c| c != 0), "{args:?}\n{r}");
        let missing = if args[2].starts_with("no_such") {
            args[2]
        } else {
            args[4]
        };
        assert!(
            r.stderr.contains(missing),
            "the missing path is not named\n{r}"
        );
        assert_eq!(listing(d), before, "a failed run wrote something\n{r}");
    }
}

#[test]

fn missing_file_message_states_the_os_error_once() {
    let dir = tempdir();
    let d = dir.path();
    write(&d.join("acc"), &join_lines(&handmade(20)));
    let r = run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "no_such_gyr",
        ],
    );
    assert_ne!(r.code, Some(0));
    let line = r
        .stderr
        .lines()
        .find(|l| l.contains("no_such_gyr"))
        .unwrap_or_else(|| panic!("path not named\n{r}"));
    // `ERROR no_such_gyr: <os error>`: no part of the message may repeat the one before it.
    let parts: Vec<&str> = line.split(": ").map(str::trim).collect();
    assert!(
        parts.windows(2).all(|w| w[0] != w[1]),
        "the message repeats itself: {line}"
    );
}

#[test]
fn recording_without_a_still_start_is_not_possible_and_says_what_to_change() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 31);
    // Drop the first 45 s: the recording starts 5 s before the end of the initial still period.
    for f in ["acc", "gyr"] {
        let text = read(&d.join(f));
        let kept: Vec<&str> = text.lines().skip(45 * 200).collect();
        write(&d.join(format!("{f}_late")), &(kept.join("\n") + "\n"));
    }
    let r = expect_failure_without_output(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc_late",
            "--gyr-file",
            "gyr_late",
        ],
        Some(EXIT_NOT_POSSIBLE),
        "no 50 s still start",
    );
    assert!(
        r.stderr.contains("hold") || r.stderr.contains("init_interval_duration"),
        "the message does not say what to change\n{r}"
    );
    assert!(
        r.stderr.contains("50"),
        "the needed duration is not named\n{r}"
    );

    // A 20 s recording: `too_short_recording_says_what_to_change`.
    // Three samples: not possible either (exit 65), not a crash.
    write(&d.join("acc3"), &join_lines(&handmade(3)));
    write(&d.join("gyr3"), &join_lines(&handmade(3)));
    expect_failure_without_output(
        d,
        &["calibrate", "--acc-file", "acc3", "--gyr-file", "gyr3"],
        Some(EXIT_NOT_POSSIBLE),
        "3 samples",
    );
}

#[test]
fn too_short_recording_says_what_to_change() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 32);
    for f in ["acc", "gyr"] {
        let text = read(&d.join(f));
        let kept: Vec<&str> = text.lines().take(20 * 200).collect();
        write(&d.join(format!("{f}_short")), &(kept.join("\n") + "\n"));
    }
    let r = expect_failure_without_output(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc_short",
            "--gyr-file",
            "gyr_short",
        ],
        Some(EXIT_NOT_POSSIBLE),
        "20 s recording",
    );
    assert!(
        r.stderr.contains("hold") || r.stderr.contains("init_interval_duration"),
        "the message does not say what to change\n{r}"
    );
}

#[test]
fn five_poses_are_not_enough_and_the_message_counts_intervals() {
    let dir = tempdir();
    let d = dir.path();
    simulate_named(d, 33, Some(5), "acc", "gyr");
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"],
        Some(EXIT_NOT_POSSIBLE),
        "5 poses",
    );
    // "found N static intervals ...; need 9"
    let found: usize = r
        .stderr
        .split("found ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no `found N` in the message\n{r}"));
    assert!(
        (5..9).contains(&found),
        "found {found} intervals for 5 poses"
    );
    assert!(
        r.stderr.contains("need 9"),
        "the needed count is not named\n{r}"
    );
    assert!(r.stderr.contains("static interval"), "{r}");
}

#[test]

fn failing_plot_leaves_no_parameter_files() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 34);
    let before = listing(d);
    let r = run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
            "--plot",
            "no_such_dir/p.svg",
        ],
    );
    if !r.ok() {
        let new: Vec<_> = listing(d).difference(&before).cloned().collect();
        assert!(
            new.is_empty(),
            "failed run (exit {:?}) wrote {new:?}",
            r.code
        );
    }
}

#[test]

fn out_dir_never_writes_both_triads_to_one_file() {
    let dir = tempdir();
    let d = dir.path();
    fs::create_dir(d.join("a")).unwrap();
    fs::create_dir(d.join("g")).unwrap();
    simulate_named(d, 35, None, "a/imu.txt", "g/imu.txt");
    let r = run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "a/imu.txt",
            "--gyr-file",
            "g/imu.txt",
            "--out-dir",
            "out",
            "--verbose=false",
        ],
    );
    if r.ok() {
        let params: Vec<_> = fs::read_dir(d.join("out"))
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| !n.to_string_lossy().ends_with(".json"))
            .collect();
        assert_eq!(
            params.len(),
            2,
            "exit 0 with the parameter files {params:?}\n{r}"
        );
    }
}

#[test]

fn stderr_has_no_colour_codes_when_redirected() {
    let dir = tempdir();
    let d = dir.path();
    let mut cmd = Command::new(BIN);
    cmd.args(["calibrate", "--acc-file", "none_a", "--gyr-file", "none_g"])
        .current_dir(d)
        .env_remove("RUST_LOG")
        .env_remove("NO_COLOR");
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        !stderr.contains('\u{1b}'),
        "escape codes in redirected stderr: {stderr:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// 4. Duplicate timestamps and files of different lengths
// ---------------------------------------------------------------------------------------------

#[test]
fn duplicates_and_missing_lines_calibrate_with_a_warning() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 41);
    let acc = read(&d.join("acc"));
    let gyr = read(&d.join("gyr"));
    let n = acc.lines().count();
    assert_eq!(n, gyr.lines().count());

    // Line 1000 of the accelerometer file twice.
    let mut dup: Vec<&str> = acc.lines().collect();
    dup.insert(1000, dup[999]);
    write(&d.join("acc_dup"), &(dup.join("\n") + "\n"));
    let r = run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc_dup",
            "--gyr-file",
            "gyr",
            "--verbose=false",
        ],
    )
    .expect_ok("duplicate line");
    assert!(
        r.stderr
            .lines()
            .any(|l| l.contains("WARN") && l.to_lowercase().contains("duplicate")),
        "no warning about the duplicate\n{r}"
    );
    let rep = json(&d.join("acc_dup.params.json"));
    assert_eq!(rep["input"]["n_samples"].as_u64(), Some(n as u64));

    // 100 lines dropped from the middle of the gyroscope file only.
    let mut short: Vec<&str> = gyr.lines().collect();
    short.drain(20_000..20_100);
    write(&d.join("gyr_short"), &(short.join("\n") + "\n"));
    let r = run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr_short",
            "--verbose=false",
        ],
    )
    .expect_ok("100 gyroscope lines missing");
    assert!(
        r.stderr
            .lines()
            .any(|l| l.contains("WARN") && l.contains("100")),
        "no warning about the 100 unmatched samples\n{r}"
    );
    let rep = json(&d.join("acc.params.json"));
    assert_eq!(
        rep["input"]["n_samples"].as_u64(),
        Some(n as u64 - 100),
        "samples not matched by timestamp"
    );
    // Matched by timestamp, not by line: the result stays close to the clean one.
    let est = load_calibration(&d.join("acc.params"), &d.join("gyr_short.params")).unwrap();
    let truth = load_calibration(&d.join("acc.truth"), &d.join("gyr.truth")).unwrap();
    for i in 0..3 {
        let ppm = (est.gyr.scale[i] / truth.gyr.scale[i] - 1.0) * 1e6;
        assert!(ppm.abs() < 2000.0, "gyroscope scale {i}: {ppm:.0} ppm");
    }
}

// ---------------------------------------------------------------------------------------------
// 5. JSON report
// ---------------------------------------------------------------------------------------------

#[test]
fn json_report_carries_parameters_options_solver_reports_and_quality() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 51);
    run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
            "--max_iter=60",
            "--g_mag=9.80665",
            "--opt_gyr_b",
            "--out-dir",
            "out",
        ],
    )
    .expect_ok("calibrate");
    let rep = json(&d.join("out/acc.params.json"));
    let cal = load_calibration(&d.join("out/acc.params"), &d.join("out/gyr.params")).unwrap();

    // Parameters equal to those of the IMU-TK files.
    for (name, key, p) in [
        ("accelerometer", "accelerometer", &cal.acc),
        ("gyroscope", "gyroscope", &cal.gyr),
    ] {
        let j = &rep[key]["params"];
        let t = mat3(&j["misalignment_rows"], name);
        let want_t = rows(&p.t);
        let s = vec3(&j["scale"], name);
        let b = vec3(&j["bias_counts"], name);
        for i in 0..3 {
            for k in 0..3 {
                let (g, w) = (t[i][k], want_t[i][k]);
                if w == 0.0 {
                    assert_eq!(g, 0.0, "{name} T[{i}][{k}]");
                } else {
                    assert_rel(g, w, 1e-12, &format!("{name} T[{i}][{k}]"));
                }
            }
            assert_rel(s[i], p.scale[i], 1e-12, &format!("{name} scale[{i}]"));
            assert_rel(b[i], p.bias[i], 1e-12, &format!("{name} bias[{i}]"));
        }
    }
    let g = mat3(&rep["gyroscope"]["g_rows_counts_per_mps2"], "G");
    assert_eq!(g, rows(&cal.gyr_g), "G in the report and the file");

    // Options as given.
    let o = &rep["options"];
    assert_eq!(num(&o["max_iter"], "max_iter"), 60.0);
    assert_eq!(num(&o["g_mag"], "g_mag"), 9.80665);
    assert_eq!(o["opt_gyr_b"], Value::Bool(true));
    assert_eq!(o["use_gyr_g"], Value::Bool(false));
    assert_eq!(num(&o["min_num_intervals"], "min_num_intervals"), 9.0);
    assert_eq!(num(&o["init_interval_duration"], "init"), 50.0);

    // Tool and conventions.
    assert_eq!(
        rep["tool"]["version"].as_str(),
        Some(env!("CARGO_PKG_VERSION"))
    );
    assert_eq!(rep["tool"]["name"].as_str(), Some("imu-dumper"));
    let conv = rep["tool"]["g_convention"]
        .as_str()
        .expect("tool.g_convention is a string");
    for needle in ["G", "calibrated", "m/s^2", "counts"] {
        assert!(
            conv.contains(needle),
            "G convention {conv:?} lacks {needle:?}"
        );
    }

    // Per-stage solver reports.
    for stage in ["accelerometer", "gyroscope"] {
        let s = &rep[stage]["solve"];
        let term = s["termination"].as_str().unwrap_or_default();
        assert!(!term.is_empty(), "{stage}: no termination: {s}");
        let it = s["iterations"]
            .as_u64()
            .unwrap_or_else(|| panic!("{stage}: iterations: {s}"));
        assert!(
            (1..=60).contains(&it),
            "{stage}: {it} iterations with max_iter 60"
        );
        let c0 = num(&s["initial_cost"], "initial_cost");
        let c1 = num(&s["final_cost"], "final_cost");
        assert!(
            c1.is_finite() && c1 >= 0.0 && c1 <= c0,
            "{stage}: costs {c0} -> {c1}"
        );
        assert!(s["n_residuals"].as_u64().unwrap_or(0) > 0, "{stage}: {s}");
    }
    assert!(rep["accelerometer"]["n_intervals"].as_u64().unwrap_or(0) >= 36);
    assert_eq!(
        rep["gyroscope"]["pose_pairs"].as_array().map(Vec::len),
        rep["gyroscope"]["n_pose_pairs"]
            .as_u64()
            .map(|n| n as usize)
    );

    // Quality figures: eigenvalues of the covariance of unit vectors, ascending; they sum to
    // 1 - |mean|^2, close to 1 for poses spread over the sphere.
    let q = &rep["quality"];
    let ev = vec3(&q["coverage_eigenvalues"], "coverage_eigenvalues");
    assert!(ev[0] <= ev[1] && ev[1] <= ev[2], "{ev:?}");
    assert!(
        ev[0] > 0.15,
        "a 40-pose simulated session covers the sphere: {ev:?}"
    );
    let sum = ev.iter().sum::<f64>();
    assert!(sum <= 1.0 + 1e-9 && sum > 0.8, "{ev:?}");
    let warnings = q["warnings"]
        .as_array()
        .expect("quality.warnings is a list");
    assert!(warnings.iter().all(Value::is_string), "{warnings:?}");
}

// ---------------------------------------------------------------------------------------------
// 6. --ini
// ---------------------------------------------------------------------------------------------

/// Parse `KEY (v v v)` lines.
fn ini_lines(text: &str) -> Vec<(String, Vec<String>)> {
    text.lines()
        .map(|l| {
            let (key, rest) = l
                .split_once(" (")
                .unwrap_or_else(|| panic!("not `KEY (...)`: {l:?}"));
            let vals = rest
                .strip_suffix(')')
                .unwrap_or_else(|| panic!("no closing parenthesis: {l:?}"));
            (
                key.to_string(),
                vals.split(' ').map(str::to_string).collect(),
            )
        })
        .collect()
}

fn check_ini_values(key: &str, vals: &[String], want: &[f64]) {
    assert_eq!(vals.len(), want.len(), "{key}: {vals:?}");
    for (v, w) in vals.iter().zip(want) {
        let decimals = v.split_once('.').map(|(_, d)| d.len());
        assert_eq!(decimals, Some(8), "{key}: {v} does not have 8 decimals");
        let x: f64 = v.parse().unwrap_or_else(|_| panic!("{key}: {v}"));
        assert!((x - w).abs() <= 1e-8, "{key}: {v} against {w:e}");
    }
}

#[test]
fn ini_has_the_six_lines_and_refuses_g_unless_allowed() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 61);
    run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
            "--ini",
            "calib.ini",
        ],
    )
    .expect_ok("--ini");
    let cal = load_calibration(&d.join("acc.params"), &d.join("gyr.params")).unwrap();
    let lines = ini_lines(&read(&d.join("calib.ini")));
    let keys: Vec<&str> = lines.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        ["ACC_BIAS", "ACC_GAIN", "ACC_SKEW", "GYR_BIAS", "GYR_GAIN", "GYR_SKEW"]
    );
    let flat = |m: &nalgebra::Matrix3<f64>| rows(m).concat();
    for (i, p) in [&cal.acc, &cal.gyr].into_iter().enumerate() {
        check_ini_values(&lines[3 * i].0, &lines[3 * i].1, p.bias.as_slice());
        check_ini_values(&lines[3 * i + 1].0, &lines[3 * i + 1].1, p.scale.as_slice());
        check_ini_values(&lines[3 * i + 2].0, &lines[3 * i + 2].1, &flat(&p.t));
    }

    // With G: refused (nothing written at all) unless --ini-g-line.
    let r = expect_failure_without_output(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
            "--use_gyr_G=true",
            "--suffix",
            "g",
            "--ini",
            "g.ini",
        ],
        None,
        "--ini with G",
    );
    assert!(
        r.stderr.contains('G'),
        "the message does not mention G\n{r}"
    );
    assert!(
        r.stderr.contains("ini-g-line"),
        "the way out is not named\n{r}"
    );

    run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
            "--use_gyr_G=true",
            "--suffix",
            "g",
            "--ini",
            "g.ini",
            "--ini-g-line",
        ],
    )
    .expect_ok("--ini-g-line");
    let cal = load_calibration(&d.join("acc.g"), &d.join("gyr.g")).unwrap();
    assert_ne!(rows(&cal.gyr_g), [[0.0; 3]; 3], "use_gyr_G gave a zero G");
    // The report states the same G, and that use_gyr_G implies opt_gyr_b.
    let rep = json(&d.join("acc.g.json"));
    assert_eq!(rep["options"]["use_gyr_g"], Value::Bool(true));
    assert_eq!(rep["options"]["opt_gyr_b"], Value::Bool(true));
    let g_json = mat3(&rep["gyroscope"]["g_rows_counts_per_mps2"], "G");
    for (i, row) in rows(&cal.gyr_g).iter().enumerate() {
        for (k, w) in row.iter().enumerate() {
            assert_rel(g_json[i][k], *w, 1e-12, &format!("G[{i}][{k}]"));
        }
    }
    let lines = ini_lines(&read(&d.join("g.ini")));
    let keys: Vec<&str> = lines.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "ACC_BIAS",
            "ACC_GAIN",
            "ACC_SKEW",
            "GYR_BIAS",
            "GYR_GAIN",
            "GYR_SKEW",
            "GYR_ACC_SENS"
        ]
    );
    check_ini_values("GYR_BIAS", &lines[3].1, cal.gyr.bias.as_slice());
    check_ini_values("GYR_ACC_SENS", &lines[6].1, &flat(&cal.gyr_g));
}

// ---------------------------------------------------------------------------------------------
// 7. --plot
// ---------------------------------------------------------------------------------------------

#[test]
fn plot_is_a_small_svg_with_one_shaded_rect_per_static_interval() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 71);
    run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--verbose=false",
            "--plot",
            "norm.svg",
        ],
    )
    .expect_ok("--plot");
    let svg = read(&d.join("norm.svg"));
    assert!(
        svg.starts_with("<svg") || svg.starts_with("<?xml"),
        "{:?}",
        &svg[..svg.len().min(80)]
    );
    assert!(svg.trim_end().ends_with("</svg>"), "the SVG is not closed");
    assert!(svg.len() < 300_000, "{} bytes", svg.len());
    let rep = json(&d.join("acc.params.json"));
    let n = rep["accelerometer"]["n_intervals"]
        .as_u64()
        .expect("accelerometer.n_intervals") as usize;
    assert!(n >= 36, "{n} static intervals");
    assert_eq!(svg.matches(r#"class="static""#).count(), n);
}

// ---------------------------------------------------------------------------------------------
// 8. apply
// ---------------------------------------------------------------------------------------------

#[test]
fn apply_with_the_true_parameters_gives_gravity_and_no_rotation_at_rest() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 81);
    run(
        d,
        &[
            "apply",
            "--params",
            "acc.truth",
            "gyr.truth",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--out",
            "DIR/cal_",
        ],
    )
    .expect_ok("apply");
    let acc_in = read(&d.join("acc"));
    for f in ["DIR/cal_acc", "DIR/cal_gyr"] {
        let text = read(&d.join(f));
        assert_eq!(text.lines().count(), acc_in.lines().count(), "{f}");
        // IMUCalibDumper layout: every value preceded by a tab, 4 values, timestamps as input.
        for (l, inp) in text.lines().zip(acc_in.lines()) {
            assert!(l.starts_with('\t'), "{f}: {l:?}");
            let v: Vec<&str> = l[1..].split('\t').collect();
            assert_eq!(v.len(), 4, "{f}: {l:?}");
            assert_eq!(
                v[0].parse::<f64>().ok(),
                inp.split_whitespace().next().and_then(|t| t.parse().ok()),
                "{f}: timestamp of {l:?}"
            );
        }
        imu_dumper::io::dumper::read_triad_file(&d.join(f)).expect("the reader takes it");
    }
    let acc = fields(&read(&d.join("DIR/cal_acc")));
    let gyr = fields(&read(&d.join("DIR/cal_gyr")));
    let a = mean_norm_before(&acc, 40.0);
    let w = mean_norm_before(&gyr, 40.0);
    assert!((a - G_DEFAULT).abs() < 0.01, "mean |a| at rest {a}");
    assert!(w < 0.005, "mean |w| at rest {w} rad/s");
}

#[test]
fn apply_rejects_a_malformed_params_file_naming_file_and_line() {
    let dir = tempdir();
    let d = dir.path();
    write(&d.join("acc"), &join_lines(&handmade(10)));
    write(&d.join("gyr"), &join_lines(&handmade(10)));
    write(
        &d.join("good.params"),
        "1 0 0\n0 1 0\n0 0 1\n\n1 0 0\n0 1 0\n0 0 1\n\n0\n0\n0\n\n",
    );
    // Line 6: the 2nd row of K has only two numbers.
    write(
        &d.join("bad.params"),
        "1 0 0\n0 1 0\n0 0 1\n\n1 0 0\n0 1\n0 0 1\n\n0\n0\n0\n\n",
    );
    for args in [
        ["apply", "--params", "bad.params", "good.params"],
        ["apply", "--params", "good.params", "bad.params"],
    ] {
        let mut a = args.to_vec();
        a.extend(["--acc-file", "acc", "--gyr-file", "gyr", "--out", "o/cal_"]);
        let r = expect_failure_without_output(d, &a, Some(EXIT_DATA_ERR), "malformed params");
        assert!(r.stderr.contains("bad.params"), "file not named\n{r}");
        assert!(names_line(&r.stderr, 6), "line 6 not named\n{r}");
    }
    // The well-formed identity file works on the same data (the failure above is the file's).
    run(
        d,
        &[
            "apply",
            "--params",
            "good.params",
            "good.params",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--out",
            "o/cal_",
        ],
    )
    .expect_ok("identity parameters");
}

#[test]
fn apply_output_matches_the_model_and_the_golden_layout() {
    let dir = tempdir();
    let d = dir.path();
    let raw_acc = [
        [0.0, 120.0, -340.0, 16500.0],
        [0.01, 130.5, -320.25, 16480.0],
        [0.02, -16000.0, 15.0, 210.0],
        [0.03, 0.0, 0.0, 0.0],
    ];
    let raw_gyr = [
        [0.0, 10.0, -20.0, 30.0],
        [0.01, 1000.0, 0.5, -2000.0],
        [0.02, -33.0, -30.0, -2.5],
        [0.03, 0.0, 0.0, 0.0],
    ];
    let dumper = |rows: &[[f64; 4]]| -> String {
        rows.iter()
            .map(|r| format!("\t{:.6}\t{}\t{}\t{}\n", r[0], r[1], r[2], r[3]))
            .collect()
    };
    write(&d.join("acc"), &dumper(&raw_acc));
    write(&d.join("gyr"), &dumper(&raw_gyr));
    let t_a = [[1.0, -0.01, 0.02], [0.0, 1.0, 0.03], [0.0, 0.0, 1.0]];
    let k_a = [0.001, 0.002, 0.0005];
    let b_a = [100.0, -200.0, 50.0];
    let t_g = [
        [1.0, -0.004, -0.015],
        [0.005, 1.0, 0.0075],
        [0.009, -0.01, 1.0],
    ];
    let k_g = [5e-4, 5.5e-4, 5.25e-4];
    let b_g = [-33.0, -30.0, -2.5];
    let g_g = [[0.1, 0.0, -0.2], [0.0, 0.3, 0.0], [0.05, 0.0, 0.0]];
    let params = |t: &[[f64; 3]; 3], k: &[f64; 3], b: &[f64; 3], g: Option<&[[f64; 3]; 3]>| {
        let mut s = String::new();
        for r in t {
            let _ = writeln!(s, "{} {} {}", r[0], r[1], r[2]);
        }
        s.push('\n');
        for (i, ki) in k.iter().enumerate() {
            let mut row = [0.0; 3];
            row[i] = *ki;
            let _ = writeln!(s, "{} {} {}", row[0], row[1], row[2]);
        }
        s.push('\n');
        for v in b {
            let _ = writeln!(s, "{v}");
        }
        s.push('\n');
        if let Some(g) = g {
            for r in g {
                let _ = writeln!(s, "{} {} {}", r[0], r[1], r[2]);
            }
            s.push('\n');
        }
        s
    };
    write(&d.join("a.params"), &params(&t_a, &k_a, &b_a, None));
    write(&d.join("g.params"), &params(&t_g, &k_g, &b_g, Some(&g_g)));
    run(
        d,
        &[
            "apply",
            "--params",
            "a.params",
            "g.params",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--out",
            "out/",
        ],
    )
    .expect_ok("apply");
    let acc_txt = read(&d.join("out/acc"));
    let gyr_txt = read(&d.join("out/gyr"));

    // The model, computed here: a = T K (r - b); w = T K (r - b - G a).
    let tk = |t: &[[f64; 3]; 3], k: &[f64; 3], v: [f64; 3]| -> [f64; 3] {
        let mut out = [0.0; 3];
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..3).map(|j| t[i][j] * k[j] * v[j]).sum();
        }
        out
    };
    let acc_out = fields(&acc_txt);
    let gyr_out = fields(&gyr_txt);
    assert_eq!((acc_out.len(), gyr_out.len()), (4, 4));
    for i in 0..4 {
        let r = &raw_acc[i];
        let a = tk(&t_a, &k_a, [r[1] - b_a[0], r[2] - b_a[1], r[3] - b_a[2]]);
        let rg = &raw_gyr[i];
        let ga: Vec<f64> = (0..3)
            .map(|j| (0..3).map(|c| g_g[j][c] * a[c]).sum())
            .collect();
        let w = tk(
            &t_g,
            &k_g,
            [
                rg[1] - b_g[0] - ga[0],
                rg[2] - b_g[1] - ga[1],
                rg[3] - b_g[2] - ga[2],
            ],
        );
        assert_eq!(acc_out[i][0], r[0]);
        assert_eq!(gyr_out[i][0], r[0]);
        for c in 0..3 {
            let tol = 1e-12 * a[c].abs().max(1e-3);
            assert!(
                (acc_out[i][c + 1] - a[c]).abs() <= tol,
                "acc {i},{c}: {acc_txt}"
            );
            let tol = 1e-12 * w[c].abs().max(1e-3);
            assert!(
                (gyr_out[i][c + 1] - w[c]).abs() <= tol,
                "gyr {i},{c}: {gyr_txt}"
            );
        }
    }
    assert_golden("cli_apply_acc.txt", &acc_txt);
    assert_golden("cli_apply_gyr.txt", &gyr_txt);
}

// ---------------------------------------------------------------------------------------------
// 9. --help
// ---------------------------------------------------------------------------------------------

/// The entries of clap's long help: (normalised option name, full text of the entry).
fn help_entries(help: &str) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    for line in help.lines() {
        let t = line.trim_start();
        if let Some(rest) = t.strip_prefix("--").filter(|_| line.starts_with("  ")) {
            let name = rest
                .split(|c: char| c.is_whitespace() || c == '=' || c == '[' || c == '<')
                .next()
                .unwrap_or_default();
            out.push((name.replace('-', "_").to_lowercase(), String::new()));
        } else if t.starts_with("-h, --help") {
            out.push(("help".into(), String::new()));
        } else if let Some((_, text)) = out.last_mut() {
            text.push_str(t);
            text.push('\n');
        }
    }
    out
}

#[test]
fn calibrate_help_documents_every_imu_tk2_option_with_units() {
    let dir = tempdir();
    let r = run(dir.path(), &["calibrate", "--help"]).expect_ok("calibrate --help");
    let entries = help_entries(&r.stdout);
    let find = |name: &str| -> String {
        entries
            .iter()
            .find(|(n, _)| n == &name.to_lowercase())
            .map(|(_, t)| t.clone())
            .unwrap_or_else(|| panic!("--help does not document {name}:\n{}", r.stdout))
    };
    // (option, a unit its entry must state, if it has one)
    let options: [(&str, Option<&str>); 16] = [
        ("acc_file", None),
        ("gyr_file", None),
        ("g_mag", Some("m/s^2")),
        ("init_interval_duration", Some("[s]")),
        ("gyr_dt", Some("[s]")),
        ("nominal_1g_norm", Some("counts")),
        ("min_num_intervals", None),
        ("interval_n_samples", Some("samples")),
        ("max_iter", None),
        ("acc_use_means", None),
        ("opt_gyr_b", None),
        ("use_gyr_G", None),
        ("init_acc_bias", Some("counts")),
        ("init_gyr_scale", Some("rad/s")),
        ("suffix", None),
        ("verbose", None),
    ];
    for (name, unit) in options {
        let text = find(name);
        assert!(!text.trim().is_empty(), "{name}: no description");
        if let Some(unit) = unit {
            assert!(text.contains(unit), "{name}: no unit {unit:?} in {text:?}");
        }
    }
    // G's convention is stated where G is switched on.
    let g = find("use_gyr_G");
    assert!(g.contains("calibrated") && g.contains("m/s^2"), "{g:?}");
    for name in ["alpha", "use_acc_G"] {
        let text = find(name).to_lowercase();
        assert!(
            text.contains("unused"),
            "{name} not documented as unused: {text:?}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 10. Reproducibility
// ---------------------------------------------------------------------------------------------

#[test]
fn calibrating_the_same_files_twice_gives_identical_bytes() {
    let dir = tempdir();
    let d = dir.path();
    simulate(d, 101);
    let outputs = ["acc.params", "gyr.params", "acc.params.json"];
    let mut first: Option<Vec<Vec<u8>>> = None;
    // The default thread pool twice, then one thread and an odd count.
    for threads in [None, None, Some("1"), Some("3")] {
        let env: Vec<(&str, &str)> = threads
            .map(|t| ("RAYON_NUM_THREADS", t))
            .into_iter()
            .collect();
        run_env(
            d,
            &[
                "calibrate",
                "--acc-file",
                "acc",
                "--gyr-file",
                "gyr",
                "--verbose=false",
            ],
            &env,
        )
        .expect_ok("calibrate");
        let got: Vec<Vec<u8>> = outputs.iter().map(|f| read_bytes(&d.join(f))).collect();
        match &first {
            None => first = Some(got),
            Some(want) => {
                for (i, f) in outputs.iter().enumerate() {
                    assert!(
                        got[i] == want[i],
                        "{f} differs with RAYON_NUM_THREADS={threads:?}:\n{}",
                        line_diff(
                            &String::from_utf8_lossy(&want[i]),
                            &String::from_utf8_lossy(&got[i])
                        )
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Compressed input
// ---------------------------------------------------------------------------------------------

/// `path` compressed with gzip into `dest`.
fn gzip(path: &Path, dest: &Path) {
    use flate2::{write::GzEncoder, Compression};
    use std::io::Write;
    let mut e = GzEncoder::new(Vec::new(), Compression::default());
    e.write_all(&read_bytes(path)).expect("compress");
    fs::write(dest, e.finish().expect("compress")).expect("write the .gz");
}

/// A JSON document without the entries that name input or output files.
fn without_paths(mut v: Value) -> Value {
    match &mut v {
        Value::Object(map) => {
            map.retain(|k, _| !k.contains("file") && !k.contains("path") && k != "params");
            for x in map.values_mut() {
                *x = without_paths(x.take());
            }
        }
        Value::Array(items) => {
            for x in items.iter_mut() {
                *x = without_paths(x.take());
            }
        }
        _ => {}
    }
    v
}

#[test]
fn compressed_inputs_give_what_the_plain_files_give_in_every_command() {
    let tmp = tempdir();
    let d = tmp.path();
    simulate_named(d, 31, None, "acc.txt", "gyr.txt");
    gzip(&d.join("acc.txt"), &d.join("acc.txt.gz"));
    // Recognised by its first bytes, not by its name.
    gzip(&d.join("gyr.txt"), &d.join("gyr_packed.txt"));
    let (acc_gz, gyr_gz) = ("acc.txt.gz", "gyr_packed.txt");

    // calibrate: the same bytes, named for the file without `.gz`.
    for (out, a, g) in [("plain", "acc.txt", "gyr.txt"), ("gz", acc_gz, gyr_gz)] {
        run(
            d,
            &[
                "calibrate",
                "--acc-file",
                a,
                "--gyr-file",
                g,
                "--out-dir",
                out,
            ],
        )
        .expect_ok("calibrate");
    }
    assert_eq!(
        read_bytes(&d.join("plain/acc.txt.params")),
        read_bytes(&d.join("gz/acc.txt.params"))
    );
    assert_eq!(
        read_bytes(&d.join("plain/gyr.txt.params")),
        read_bytes(&d.join("gz/gyr_packed.txt.params"))
    );
    assert!(!d.join("gz/acc.txt.gz.params").exists());

    // apply: the same calibrated files.
    let params = ["--params", "plain/acc.txt.params", "plain/gyr.txt.params"];
    for (out, a, g) in [
        ("a_plain_", "acc.txt", "gyr.txt"),
        ("a_gz_", acc_gz, gyr_gz),
    ] {
        let mut args = vec!["apply"];
        args.extend(params);
        args.extend(["--acc-file", a, "--gyr-file", g, "--out", out]);
        run(d, &args).expect_ok("apply");
    }
    assert_eq!(
        read_bytes(&d.join("a_plain_acc")),
        read_bytes(&d.join("a_gz_acc"))
    );
    assert_eq!(
        read_bytes(&d.join("a_plain_gyr")),
        read_bytes(&d.join("a_gz_gyr"))
    );

    // noise: the same figures.
    for (json, a, g) in [
        ("n_plain.json", "acc.txt", "gyr.txt"),
        ("n_gz.json", acc_gz, gyr_gz),
    ] {
        let mut args = vec!["noise", "--acc-file", a, "--gyr-file", g];
        args.extend(params);
        args.extend(["--json", json]);
        run(d, &args).expect_ok("noise");
    }
    let (n_plain, n_gz) = (json(&d.join("n_plain.json")), json(&d.join("n_gz.json")));
    assert!(n_plain["gyroscope"].is_object(), "{n_plain}");
    assert_eq!(without_paths(n_plain), without_paths(n_gz));

    // evaluate: the same scores.
    for (json, a, g) in [
        ("e_plain.json", "acc.txt", "gyr.txt"),
        ("e_gz.json", acc_gz, gyr_gz),
    ] {
        let mut args = vec!["evaluate"];
        args.extend(params);
        args.extend(["--test", a, g, "--json", json]);
        run(d, &args).expect_ok("evaluate");
    }
    let (e_plain, e_gz) = (json(&d.join("e_plain.json")), json(&d.join("e_gz.json")));
    assert_eq!(without_paths(e_plain), without_paths(e_gz));
}

#[test]
fn cut_short_gzip_is_bad_input_naming_the_file_and_the_line() {
    let tmp = tempdir();
    let d = tmp.path();
    simulate(d, 32);
    gzip(&d.join("acc"), &d.join("acc.gz"));
    let packed = read_bytes(&d.join("acc.gz"));
    fs::write(d.join("cut.gz"), &packed[..packed.len() / 2]).expect("write");
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--acc-file", "cut.gz", "--gyr-file", "gyr"],
        Some(EXIT_DATA_ERR),
        "a gzip file cut in the middle",
    );
    assert!(
        r.stderr
            .contains("cut.gz: the gzip data are damaged or cut short after line "),
        "{r}"
    );
}

/// A logger whose stamps are coarser than its sample period (a RealSense log: epoch seconds to
/// 10 ms at 200 Hz): `calibrate` rebuilds the sample times, keeps every sample (the repeats were
/// dropped as duplicates before, half the data) and finds what the fine stamps give.
#[test]
fn coarse_epoch_stamps_keep_every_sample_and_the_same_calibration() {
    let dir = tempdir();
    simulate(dir.path(), 31);
    for f in ["acc", "gyr"] {
        // Truncated to 10 ms in integer arithmetic, as a logger's clock does.
        let coarse: String = read(&dir.path().join(f))
            .lines()
            .map(|l| {
                let mut cols = l.split_whitespace();
                let t: f64 = cols.next().and_then(|t| t.parse().ok()).expect("a time");
                let ticks = ((t * 1e6).round() as u64 + 1_700_000_000_000_000) / 10_000;
                let rest: Vec<&str> = cols.collect();
                format!(
                    "\t{}.{:02}\t{}\n",
                    ticks / 100,
                    ticks % 100,
                    rest.join("\t")
                )
            })
            .collect();
        write(&dir.path().join(format!("{f}_coarse")), &coarse);
    }
    let fine = run(
        dir.path(),
        &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"],
    )
    .expect_ok("calibrate the fine stamps");
    let coarse = run(
        dir.path(),
        &[
            "calibrate",
            "--acc-file",
            "acc_coarse",
            "--gyr-file",
            "gyr_coarse",
        ],
    )
    .expect_ok("calibrate the coarse stamps");
    assert!(
        coarse
            .stderr
            .contains("timestamps coarser than the sample period (10.000 ms stamps")
            && coarse.stderr.contains("200.000 Hz rate"),
        "{coarse}"
    );
    assert!(!coarse.stderr.contains("duplicate timestamps"), "{coarse}");
    let a = load_calibration(
        &dir.path().join("acc.params"),
        &dir.path().join("gyr.params"),
    )
    .expect("fine parameters");
    let b = load_calibration(
        &dir.path().join("acc_coarse.params"),
        &dir.path().join("gyr_coarse.params"),
    )
    .expect("coarse parameters");
    // The rebuilt times differ from the true ones by a constant (at most one resolution): the
    // calibration sees the same periods, and the results agree far inside their sigma.
    for (x, y) in [(a.acc.scale, b.acc.scale), (a.gyr.scale, b.gyr.scale)] {
        for k in 0..3 {
            assert!((x[k] / y[k] - 1.0).abs() < 1e-6, "{x} vs {y}\n{fine}");
        }
    }
}

/// `simulate --stamp-resolution` writes the coarse stamps of such a logger (two samples a 10 ms
/// stamp at 200 Hz), and `calibrate` keeps every sample of them; an unusable resolution is an
/// unusable option (64).
#[test]
fn simulate_writes_coarse_stamps_that_calibrate_rebuilds() {
    let dir = tempdir();
    run(
        dir.path(),
        &[
            "simulate",
            "--rate",
            "200",
            "--seed",
            "32",
            "--acc-file",
            "acc",
            "--gyr-file",
            "gyr",
            "--stamp-resolution",
            "0.01",
        ],
    )
    .expect_ok("simulate");
    let t: Vec<f64> = fields(&read(&dir.path().join("acc")))
        .iter()
        .map(|r| r[0])
        .collect();
    let repeated = t.windows(2).filter(|w| w[1] == w[0]).count();
    assert_eq!(repeated, t.len() / 2, "two samples a stamp");
    assert!(t
        .iter()
        .all(|t| ((t * 100.0).round() - t * 100.0).abs() < 1e-6));
    let cal = run(
        dir.path(),
        &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"],
    )
    .expect_ok("calibrate");
    // Every stamp rebuilt, none dropped as a duplicate.
    assert!(
        cal.stderr
            .contains(&format!("{repeated} of {} repeated)", t.len()))
            && !cal.stderr.contains("duplicate timestamps"),
        "{cal}"
    );
    let bad = run(
        dir.path(),
        &[
            "simulate",
            "--acc-file",
            "a2",
            "--gyr-file",
            "g2",
            "--stamp-resolution",
            "0",
        ],
    );
    assert_eq!(bad.code, Some(64), "{bad}");
}

/// `simulate --mag-file` writes the magnetometer's samples in the acc/gyr files' layout and on
/// their clock, at the magnetometer's own 100 Hz: the library's session, sample for sample.
#[test]
fn simulate_writes_the_magnetometer_beside_the_acc_gyr_files() {
    use imu_dumper::io::dumper::written_timestamp;
    use imu_dumper::sim::{simulated_session, SimChoice};
    let dir = tempdir();
    let args = [
        "simulate",
        "--rate",
        "200",
        "--seed",
        "5",
        "--poses",
        "6",
        "--acc-file",
        "acc",
        "--gyr-file",
        "gyr",
        "--mag-file",
        "out/mag",
        "--mag-disturbed-holds",
        "2",
    ];
    run(dir.path(), &args).expect_ok("simulate --mag-file");
    let mag = fields(&read(&dir.path().join("out/mag")));
    let acc = fields(&read(&dir.path().join("acc")));
    let sim = simulated_session(&SimChoice {
        poses: 6,
        mag_disturbed_holds: 2,
        ..SimChoice::calibration(200.0, 5)
    })
    .expect("simulated session");
    let want = sim.mag.expect("a magnetometer").recording;
    assert_eq!(mag.len(), want.len());
    for (line, (t, m)) in mag.iter().zip(want.t_s.iter().zip(&want.mag_raw)) {
        assert_eq!(line.len(), 4, "t x y z");
        assert_eq!(line[0], written_timestamp(*t));
        assert_eq!(&line[1..], m.as_slice());
    }
    // Both clocks start at the first IMU sample and end together; 100 Hz, not 200.
    let (t_mag, t_acc) = (mag[mag.len() - 1][0], acc[acc.len() - 1][0]);
    assert_eq!((mag[0][0], acc[0][0]), (0.0, 0.0));
    assert!((t_acc - t_mag).abs() < 0.01 + 1e-9, "{t_mag} vs {t_acc}");
    assert!((mag.len() as f64 - t_mag * 100.0 - 1.0).abs() < 1e-6);
}

// ---------------------------------------------------------------------------------------------
// One-file input (--imu-file) and repeated lines
// ---------------------------------------------------------------------------------------------

/// `simulate` of the seed into `dir/<name>` as one file (`extra`: more options).
fn simulate_one(dir: &Path, seed: u64, name: &str, extra: &[&str]) {
    let seed = seed.to_string();
    let mut args = vec![
        "simulate",
        "--rate",
        "200",
        "--seed",
        &seed,
        "--imu-file",
        name,
    ];
    args.extend(extra);
    run(dir, &args).expect_ok("simulate --imu-file");
}

/// The two parameter files of a calibration, as bytes.
fn params_bytes(dir: &Path, acc: &str, gyr: &str) -> (Vec<u8>, Vec<u8>) {
    (read_bytes(&dir.join(acc)), read_bytes(&dir.join(gyr)))
}

/// The same session as one file (with a time column, without one and `--rate`, gzip) and as
/// the dumper's two files calibrates to the same parameter files, byte for byte.
#[test]
fn one_file_calibrates_as_the_two_files_do() {
    let tmp = tempdir();
    let d = tmp.path();
    simulate(d, 61);
    simulate_one(d, 61, "imu.csv", &["--truth"]);
    simulate_one(d, 61, "imu6.csv", &["--no-time"]);
    assert!(read(&d.join("imu.csv")).starts_with("t,ax,ay,az,gx,gy,gz\n0.000000,"));
    assert!(read(&d.join("imu6.csv")).starts_with("ax,ay,az,gx,gy,gz\n"));
    assert_eq!(
        read(&d.join("imu.csv.acc.truth")),
        read(&d.join("acc.truth"))
    );
    gzip(&d.join("imu.csv"), &d.join("imu.csv.gz"));

    run(d, &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"]).expect_ok("two files");
    let want = params_bytes(d, "acc.params", "gyr.params");
    let one = run(d, &["calibrate", "--imu-file", "imu.csv"]).expect_ok("one file");
    assert!(one.stdout.contains("imu.csv.acc.params"), "{one}");
    assert!(
        one.stderr
            .contains("comma separated columns t,ax,ay,az,gx,gy,gz (from the header on line 1)"),
        "{one}"
    );
    assert_eq!(
        params_bytes(d, "imu.csv.acc.params", "imu.csv.gyr.params"),
        want
    );
    let (a, b) = (
        json(&d.join("acc.params.json")),
        json(&d.join("imu.csv.params.json")),
    );
    assert_eq!(without_paths(a), without_paths(b), "the same report");

    run(d, &["calibrate", "--imu-file", "imu6.csv", "--rate", "200"]).expect_ok("no time");
    assert_eq!(
        params_bytes(d, "imu6.csv.acc.params", "imu6.csv.gyr.params"),
        want
    );

    run(
        d,
        &["calibrate", "--imu-file", "imu.csv.gz", "--out-dir", "gz"],
    )
    .expect_ok("gzip");
    assert_eq!(
        params_bytes(d, "gz/imu.csv.acc.params", "gz/imu.csv.gyr.params"),
        want
    );
}

/// The one-file options are checked: a file without time needs `--rate` (64, saying so), a
/// file with time refuses it, and clap refuses both input forms at once, or none for `apply`.
#[test]
fn one_file_options_are_checked() {
    let tmp = tempdir();
    let d = tmp.path();
    simulate_one(d, 62, "imu6.csv", &["--no-time", "--poses", "9"]);
    simulate_one(d, 62, "imu.csv", &["--poses", "9"]);
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--imu-file", "imu6.csv"],
        Some(EXIT_USAGE),
        "no time column, no --rate",
    );
    assert!(
        r.stderr
            .contains("imu6.csv:1: no time column (columns ax,ay,az,gx,gy,gz): pass --rate HZ"),
        "{r}"
    );
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--imu-file", "imu.csv", "--rate", "200"],
        Some(EXIT_USAGE),
        "--rate with a time column",
    );
    assert!(
        r.stderr.contains("--rate is only for a file without one"),
        "{r}"
    );
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--imu-file", "imu.csv", "--acc-file", "acc"],
        Some(EXIT_CLAP_USAGE),
        "both forms",
    );
    assert!(r.stderr.contains("cannot be used with"), "{r}");
    let r = expect_failure_without_output(
        d,
        &["apply", "--params", "a", "g", "--out", "x_"],
        Some(EXIT_CLAP_USAGE),
        "neither form",
    );
    assert!(
        r.stderr.contains("--acc-file") && r.stderr.contains("--gyr-file"),
        "{r}"
    );
    let r = expect_failure_without_output(
        d,
        &[
            "noise",
            "--acc-file",
            "a",
            "--gyr-file",
            "g",
            "--rate",
            "200",
        ],
        Some(EXIT_USAGE),
        "--rate for the two-file form",
    );
    assert!(r.stderr.contains("--rate reads --imu-file"), "{r}");
    let r = expect_failure_without_output(
        d,
        &[
            "calibrate",
            "--imu-file",
            "imu.csv",
            "--columns",
            "t,ax,ay,az,gx,gy",
        ],
        Some(EXIT_USAGE),
        "a column spec without gz",
    );
    assert!(
        r.stderr.contains("--columns") && r.stderr.contains("lacks gz"),
        "{r}"
    );
}

/// A header without a column the calibration needs is bad input naming the file, the header
/// line and the column; two columns for one role name both.
#[test]
fn one_file_missing_column_names_the_file_and_the_column() {
    let tmp = tempdir();
    let d = tmp.path();
    let mut text = String::from("# logger 1.0\ntime [s],acc_x,acc_y,acc_z,gyro_x,gyro_y,temp\n");
    for i in 0..100 {
        let _ = writeln!(text, "{},1,2,3,4,5,25", f64::from(i) * 0.01);
    }
    write(&d.join("log.csv"), &text);
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--imu-file", "log.csv"],
        Some(EXIT_DATA_ERR),
        "no gyroscope z",
    );
    assert!(
        r.stderr
            .contains("log.csv:2: no column for gz in the header `time [s],acc_x"),
        "{r}"
    );
    assert!(
        r.stderr.contains("gyro_x") && r.stderr.contains("--columns"),
        "{r}"
    );

    write(
        &d.join("two.csv"),
        "t,ax,ay,az,gx,gy,gz,accel_z\n0,1,2,3,4,5,6,7\n",
    );
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--imu-file", "two.csv"],
        Some(EXIT_DATA_ERR),
        "two columns for az",
    );
    assert!(
        r.stderr.contains("two.csv:1: columns `az` and `accel_z`"),
        "{r}"
    );

    // A bad field names the line and the column by its header name.
    text.clear();
    text.push_str("t;ax;ay;az;gx;gy;gz\n");
    for i in 0..50 {
        let _ = writeln!(text, "{};1;2;3;4;5;6", f64::from(i) * 0.01);
    }
    text.push_str("0.5;1;2;3;4;five;6\n");
    write(&d.join("bad.csv"), &text);
    let r = expect_failure_without_output(
        d,
        &["calibrate", "--imu-file", "bad.csv"],
        Some(EXIT_DATA_ERR),
        "a bad field",
    );
    assert!(
        r.stderr
            .contains("bad.csv:52: column 6 `gy`: expected a number, found `five`"),
        "{r}"
    );
}

/// `apply --imu-file` writes `<PREFIX>imu` in the input's layout: the comment and the header,
/// the time, the other columns and the separator as they were, the triads calibrated exactly
/// as `apply` calibrates the two files.
#[test]
fn apply_one_file_keeps_the_layout_and_calibrates_as_two_files() {
    let tmp = tempdir();
    let d = tmp.path();
    simulate(d, 63);
    run(d, &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"]).expect_ok("calibrate");
    let params = ["--params", "acc.params", "gyr.params"];
    let mut args = vec!["apply"];
    args.extend(params);
    args.extend(["--acc-file", "acc", "--gyr-file", "gyr", "--out", "two_"]);
    run(d, &args).expect_ok("apply two files");

    // The same samples as a logger might write them: a comment, a header with units, the
    // gyroscope first, a temperature and a text column, semicolons.
    let (acc, gyr) = (read(&d.join("acc")), read(&d.join("gyr")));
    let mut text = String::from(
        "# bench log\ntime [s]; temp; gyro_x; gyro_y; gyro_z; acc_x; acc_y; acc_z; state\n",
    );
    let mut raw_lines = Vec::new();
    for (i, (a, g)) in acc.lines().zip(gyr.lines()).enumerate() {
        let (a, g): (Vec<&str>, Vec<&str>) = (
            a.split_whitespace().collect(),
            g.split_whitespace().collect(),
        );
        let line = format!(
            "{}; {}; {}; {}; {}; {}; {}; {}; {}",
            a[0],
            25 + i % 3,
            g[1],
            g[2],
            g[3],
            a[1],
            a[2],
            a[3],
            if i % 2 == 0 { "still" } else { "\"moving\"" }
        );
        raw_lines.push(line.clone());
        text.push_str(&line);
        text.push('\n');
    }
    write(&d.join("log.csv"), &text);
    let mut args = vec!["apply"];
    args.extend(params);
    args.extend(["--imu-file", "log.csv", "--out", "one_"]);
    let r = run(d, &args).expect_ok("apply one file");
    assert!(r.stdout.contains("one_imu"), "{r}");

    let out = read(&d.join("one_imu"));
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "# bench log");
    assert_eq!(
        lines[1],
        "time [s]; temp; gyro_x; gyro_y; gyro_z; acc_x; acc_y; acc_z; state"
    );
    let (cal_acc, cal_gyr) = (read(&d.join("two_acc")), read(&d.join("two_gyr")));
    let (cal_acc, cal_gyr): (Vec<&str>, Vec<&str>) =
        (cal_acc.lines().collect(), cal_gyr.lines().collect());
    assert_eq!(lines.len() - 2, cal_acc.len());
    for (i, line) in lines[2..].iter().enumerate() {
        let f: Vec<&str> = line.split("; ").collect();
        let raw: Vec<&str> = raw_lines[i].split("; ").collect();
        let a: Vec<&str> = cal_acc[i].split_whitespace().collect();
        let g: Vec<&str> = cal_gyr[i].split_whitespace().collect();
        assert_eq!(f.len(), 9, "line {}: {line}", i + 3);
        assert_eq!(
            (f[0], f[1], f[8]),
            (raw[0], raw[1], raw[8]),
            "passed through"
        );
        assert_eq!(&f[2..5], &g[1..4], "line {}: gyroscope", i + 3);
        assert_eq!(&f[5..8], &a[1..4], "line {}: accelerometer", i + 3);
    }
}

/// Lines written twice (the same stamp and values) are dropped with one warning per file that
/// names the count and the first line, and the calibration is the clean one.
#[test]
fn repeated_lines_are_dropped_with_one_warning_per_file() {
    let tmp = tempdir();
    let d = tmp.path();
    simulate(d, 64);
    run(d, &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"]).expect_ok("clean");
    let want = params_bytes(d, "acc.params", "gyr.params");
    let repeat = |name: &str, at: &[usize]| {
        let text = read(&d.join(name));
        let mut lines: Vec<&str> = text.lines().collect();
        for &i in at.iter().rev() {
            lines.insert(i, lines[i - 1]);
        }
        write(&d.join(format!("{name}_rep")), &(lines.join("\n") + "\n"));
    };
    repeat("acc", &[1_000, 20_000]);
    repeat("gyr", &[5_000]);
    let r = run(
        d,
        &[
            "calibrate",
            "--acc-file",
            "acc_rep",
            "--gyr-file",
            "gyr_rep",
        ],
    )
    .expect_ok("repeated lines");
    assert!(
        r.stderr
            .contains("acc_rep: 2 repeated lines dropped (duplicates of the line before")
            && r.stderr.contains("the first on line 1001"),
        "{r}"
    );
    assert!(
        r.stderr.contains("gyr_rep: 1 repeated line dropped") && r.stderr.contains("line 5001"),
        "{r}"
    );
    assert_eq!(params_bytes(d, "acc_rep.params", "gyr_rep.params"), want);
}

/// A one-file log with coarse stamps (10 ms at 200 Hz) and lines written twice: the repeats
/// are dropped, every real sample kept and its time rebuilt, and the calibration is what the
/// two coarse files without repeats give.
#[test]
fn one_file_with_coarse_stamps_and_repeated_lines() {
    let tmp = tempdir();
    let d = tmp.path();
    let coarse = ["--stamp-resolution", "0.01"];
    let mut args = vec![
        "simulate",
        "--rate",
        "200",
        "--seed",
        "65",
        "--acc-file",
        "acc",
        "--gyr-file",
        "gyr",
    ];
    args.extend(coarse);
    run(d, &args).expect_ok("simulate two files");
    simulate_one(d, 65, "imu.csv", &coarse);
    let text = read(&d.join("imu.csv"));
    let mut lines: Vec<&str> = text.lines().collect();
    for i in [30_001, 9_001, 777] {
        lines.insert(i, lines[i - 1]);
    }
    write(&d.join("rep.csv"), &(lines.join("\n") + "\n"));

    run(d, &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"]).expect_ok("two files");
    let r = run(d, &["calibrate", "--imu-file", "rep.csv"]).expect_ok("one file");
    assert!(
        r.stderr.contains("rep.csv: 3 repeated lines dropped")
            && r.stderr.contains("the first on line 778"),
        "{r}"
    );
    assert_eq!(
        r.stderr.matches("repeated lines dropped").count(),
        1,
        "one warning for the one file\n{r}"
    );
    assert!(
        r.stderr
            .contains("timestamps coarser than the sample period (10.000 ms stamps")
            && !r.stderr.contains("duplicate timestamps"),
        "{r}"
    );
    assert_eq!(
        params_bytes(d, "rep.csv.acc.params", "rep.csv.gyr.params"),
        params_bytes(d, "acc.params", "gyr.params")
    );
}

/// `noise` and `evaluate` read the one file as they read the two.
#[test]
fn noise_and_evaluate_read_the_one_file_as_the_two_files() {
    let tmp = tempdir();
    let d = tmp.path();
    let still = ["--session", "still", "--duration", "300", "--seed", "66"];
    let mut args = vec!["simulate", "--acc-file", "sa", "--gyr-file", "sg"];
    args.extend(still);
    run(d, &args).expect_ok("still, two files");
    let mut args = vec!["simulate", "--imu-file", "still.csv"];
    args.extend(still);
    run(d, &args).expect_ok("still, one file");
    let scales = ["--acc-scale", "0.0006", "--gyr-scale", "0.00013"];
    for (json_out, input) in [
        ("n_two.json", vec!["--acc-file", "sa", "--gyr-file", "sg"]),
        ("n_one.json", vec!["--imu-file", "still.csv"]),
    ] {
        let mut args = vec!["noise", "--json", json_out];
        args.extend(input);
        args.extend(scales);
        run(d, &args).expect_ok("noise");
    }
    let (two, one) = (json(&d.join("n_two.json")), json(&d.join("n_one.json")));
    assert!(
        two["accelerometer"]["samples"].as_u64() > Some(50_000),
        "{two}"
    );
    assert_eq!(without_paths(two), without_paths(one));

    simulate(d, 67);
    run(d, &["calibrate", "--acc-file", "acc", "--gyr-file", "gyr"]).expect_ok("calibrate");
    let test = ["--session", "test", "--seed", "68", "--unit-seed", "67"];
    let mut args = vec!["simulate", "--acc-file", "ta", "--gyr-file", "tg"];
    args.extend(test);
    run(d, &args).expect_ok("test, two files");
    let mut args = vec!["simulate", "--imu-file", "test.csv"];
    args.extend(test);
    run(d, &args).expect_ok("test, one file");
    for (json_out, input) in [
        ("e_two.json", vec!["--test", "ta", "tg"]),
        ("e_one.json", vec!["--test-imu", "test.csv"]),
    ] {
        let mut args = vec![
            "evaluate",
            "--params",
            "acc.params",
            "gyr.params",
            "--json",
            json_out,
        ];
        args.extend(input);
        run(d, &args).expect_ok("evaluate");
    }
    let rows = |p: &str| -> Vec<(f64, f64)> {
        json(&d.join(p))["rows"]
            .as_array()
            .expect("rows")
            .iter()
            .map(|r| {
                (
                    num(&r["orientation_error_deg"], "orientation"),
                    num(&r["velocity_error_mps"], "velocity"),
                )
            })
            .collect()
    };
    let two = rows("e_two.json");
    assert_eq!(
        two.len(),
        4,
        "baseline and the calibration, two bias policies"
    );
    assert_eq!(two, rows("e_one.json"));
}
