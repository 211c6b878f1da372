//! Command-line definitions.
//!
//! Every option of imu_tk2's `test_imu_calib` is accepted both in this tool's spelling
//! (`--acc-file PATH`) and in imu_tk2's own (`--acc_file=PATH`), so existing scripts run
//! unchanged. Booleans take `--flag`, `--flag=true|false|1|0` or `--flag true`; numbers may be
//! negative (`--gyr_dt=-1`, `--gyr_dt -1`).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use imu_dumper::calib::CalibOptions;
use imu_dumper::recorder::target;

/// What `imu-dumper --version` prints after the name: the package version and the git commit
/// the binary was built from (`unknown` outside a git checkout; see build.rs).
pub const VERSION: &str = concat!(
    env!("CARGO_PKG_VERSION"),
    " (commit ",
    env!("IMU_DUMPER_COMMIT"),
    ")"
);

#[derive(Debug, Parser)]
#[command(
    name = "imu-dumper",
    version = VERSION,
    about = "Record a MEMS IMU and calibrate it without special equipment (IMU-TK / imu_tk2 multi-position method)",
    long_about = None
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Calibrate accelerometer and gyroscope from IMUCalibDumper files (drop-in for imu_tk2's
    /// test_imu_calib).
    Calibrate(CalibrateArgs),
    /// Apply a calibration to acc/gyr files, writing calibrated m/s^2 and rad/s.
    Apply(ApplyArgs),
    /// Write a simulated recording with known sensor errors to files, a serial port or a new
    /// pseudo-terminal (the simulated IMU).
    Simulate(SimulateArgs),
    /// Record an IMU over a serial link until Ctrl-C / SIGTERM / SIGHUP, write the acc/gyr files
    /// losslessly, then calibrate.
    Record(Box<RecordArgs>),
    /// Turn the crash journal of an interrupted recording back into its acc/gyr files.
    Recover(RecoverArgs),
    /// List serial ports with USB ids, serial numbers and stable /dev/serial/by-id names.
    Ports,
    /// Simulated IMU + recorder + calibration end to end on a pseudo-terminal: no hardware needed.
    Demo(DemoArgs),
    /// Judge calibrations on closed-loop test recordings (start and end still, same
    /// orientation): final orientation and velocity errors, against the uncalibrated baseline.
    Evaluate(Box<EvaluateArgs>),
    /// Noise model of a long still recording: overlapping Allan deviation per axis, white-noise
    /// density, bias random walk and bias instability in SI units, a log-log plot, and Kalibr's
    /// imu.yaml.
    Noise(NoiseArgs),
    /// Check a configuration file of `record` and print the settings `record` would use (exit
    /// 78 when it is not valid).
    CheckConfig(CheckConfigArgs),
    /// Print the udev rule that gives the USB serial adapter at --port a stable name (/dev/imu0),
    /// for /etc/udev/rules.d/99-imu-dumper.rules.
    UdevRule(UdevRuleArgs),
    /// Print the shell completions of imu-dumper (for a shell without the package's).
    Completions(CompletionsArgs),
    /// Write the man pages (imu-dumper.1 and one page per command) into a folder (for a system
    /// without the package's).
    Man(ManArgs),
}

#[derive(Debug, Args)]
pub struct UdevRuleArgs {
    /// The adapter's serial port (/dev/ttyUSB0, a /dev/serial/by-id/ name, ...), plugged in.
    #[arg(long, value_name = "PATH")]
    pub port: PathBuf,
    /// The stable name the rule gives it: /dev/<NAME> (imu-dumper.service reads /dev/imu0; the
    /// template imu-dumper@NAME.service reads /dev/NAME).
    #[arg(long, default_value = "imu0")]
    pub name: String,
}

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell: bash (save as ~/.local/share/bash-completion/completions/imu-dumper), zsh (as
    /// _imu-dumper in a folder of $fpath), fish (as ~/.config/fish/completions/imu-dumper.fish),
    /// elvish or powershell.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, Args)]
pub struct ManArgs {
    /// The folder to write the pages into (created when missing).
    #[arg(long = "out-dir", value_name = "DIR")]
    pub out_dir: PathBuf,
}

#[derive(Debug, Args)]
pub struct CheckConfigArgs {
    /// The file to check. Default: the one `record` would read ($IMU_DUMPER_CONFIG, else
    /// /etc/imu-dumper/config.toml when it exists, else none: built-in defaults).
    #[arg(value_name = "FILE", env = "IMU_DUMPER_CONFIG")]
    pub file: Option<PathBuf>,
}

#[derive(Debug, Args, Clone)]
pub struct WireArgs {
    /// Wire format of the IMU stream. `auto` recognises text lines or WitMotion frames from the
    /// first bytes (three lines of at least six numbers, or three frames in a row) and says
    /// which; text then uses --columns and --time-unit. Bytes that decode to nothing are
    /// diagnosed within about a second, with the option to try.
    #[arg(long, value_enum, default_value_t = FormatArg::Auto)]
    pub format: FormatArg,
    /// Text format: column order, e.g. `t,ax,ay,az,gx,gy,gz` or `ax,ay,az,gx,gy,gz,_` (`_`
    /// ignores a column, `t` is the device time, `temp` a temperature in deg C).
    #[arg(long, default_value = "t,ax,ay,az,gx,gy,gz")]
    pub columns: String,
    /// Text format: unit of the `t` column.
    #[arg(long = "time-unit", default_value = "us")]
    pub time_unit: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// Text lines or WitMotion frames, recognised from the first bytes.
    Auto,
    /// ASCII lines of numbers (Arduino/ESP32 sketches).
    Text,
    /// WitMotion / HiWonder 11-byte binary frames (raw int16 counts).
    Witmotion,
}

/// The wire options of a simulated IMU: the format it sends.
#[derive(Debug, Args, Clone)]
pub struct SimWireArgs {
    /// Wire format to send.
    #[arg(long, value_enum, default_value_t = SendFormatArg::Text)]
    pub format: SendFormatArg,
    /// Text format: column order, e.g. `t,ax,ay,az,gx,gy,gz` or `ax,ay,az,gx,gy,gz,_` (`_`
    /// sends 0, `t` is the device time, `temp` the temperature in deg C).
    #[arg(long, default_value = "t,ax,ay,az,gx,gy,gz")]
    pub columns: String,
    /// Text format: unit of the `t` column.
    #[arg(long = "time-unit", default_value = "us")]
    pub time_unit: String,
}

/// A wire format a simulated IMU sends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SendFormatArg {
    /// ASCII lines of numbers, as an Arduino/ESP32 sketch prints them.
    Text,
    /// WitMotion / HiWonder 11-byte binary frames (raw int16 counts).
    Witmotion,
}

#[derive(Debug, Args, Clone)]
pub struct PortArgs {
    /// Serial device, preferably a stable name (/dev/serial/by-id/..., or a udev symlink).
    /// Required here or as `port.path` in the configuration file.
    #[arg(long)]
    pub port: Option<PathBuf>,
    /// Line rate [bit/s] (ignored by pseudo-terminals).
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Data bits: 5, 6, 7 or 8.
    #[arg(long = "data-bits", default_value = "8")]
    pub data_bits: String,
    /// Parity: none, odd or even.
    #[arg(long, default_value = "none")]
    pub parity: String,
    /// Stop bits: 1 or 2.
    #[arg(long = "stop-bits", default_value = "1")]
    pub stop_bits: String,
    /// Flow control: none, software or hardware.
    #[arg(long, default_value = "none")]
    pub flow: String,
    /// Wait up to this long [s] for the device to appear before giving up (0: fail at once; inf:
    /// as long as it takes). A service started at boot may come up before the IMU is plugged in.
    #[arg(long = "wait-device", default_value_t = 0.0)]
    pub wait_device: f64,
    /// A device unplugged for longer than this [s] ends the session: everything recorded is
    /// written and calibrated (0: wait for it forever).
    #[arg(long = "unplugged-timeout", default_value_t = 300.0)]
    pub unplugged_timeout: f64,
    /// Folder of the UUCP lock files (LCK..ttyUSB0) that keep a second recorder, and serial
    /// tools such as minicom, picocom and screen, off the device while it is recorded (a busy
    /// device: exit 75). Default: /run/lock (/var/lock where /run/lock does not exist).
    #[arg(long = "lock-dir", value_name = "DIR")]
    pub lock_dir: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RecoverPolicy {
    /// Recover a journal left by an interrupted recording before starting.
    Auto,
    /// Refuse to start while such a journal exists.
    Never,
    /// Ask on a terminal (like `never` without one).
    Ask,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// Configuration file (TOML; see config/imu-dumper.toml). Default:
    /// /etc/imu-dumper/config.toml when it exists. Options given here override the file.
    #[arg(long, env = "IMU_DUMPER_CONFIG")]
    pub config: Option<PathBuf>,
    #[command(flatten)]
    pub port: PortArgs,
    #[command(flatten)]
    pub wire: WireArgs,
    /// Accelerometer output file (IMUCalibDumper format); parent folders are created. Without
    /// it (and --gyr-file), the session goes into a timestamped folder of --sessions-dir.
    #[arg(long = "acc-file", visible_alias = "acc_file", requires = "gyr_file")]
    pub acc_file: Option<PathBuf>,
    /// Gyroscope output file.
    #[arg(long = "gyr-file", visible_alias = "gyr_file", requires = "acc_file")]
    pub gyr_file: Option<PathBuf>,
    /// Write each session into a new timestamped folder here (acc.txt, gyr.txt, parameters,
    /// report, plot) and, after a successful calibration, point the `latest` link at it.
    /// Default: $STATE_DIRECTORY when systemd sets it.
    #[arg(long = "sessions-dir")]
    pub sessions_dir: Option<PathBuf>,
    /// Replace existing acc/gyr files.
    #[arg(long, num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub overwrite: bool,
    /// When the files cannot be written at the stop (a full disk, a read-only or failing file
    /// system, a lost permission), keep every sample in memory and retry for this long [s]
    /// before writing them into --fallback-dir (a second Ctrl-C does that at once).
    #[arg(long = "write-retry-timeout", default_value_t = 600.0)]
    pub write_retry_timeout: f64,
    /// Where the recording goes when its files cannot be written (a new folder per session).
    /// Best on another file system than the recording's. Default: the temporary folder
    /// ($TMPDIR, else /tmp) /imu-dumper-fallback.
    #[arg(long = "fallback-dir")]
    pub fallback_dir: Option<PathBuf>,
    /// What to do with a crash journal of an earlier recording to the same files (with
    /// --sessions-dir: of earlier sessions in that folder).
    #[arg(long, value_enum, default_value_t = RecoverPolicy::Ask)]
    pub recover: RecoverPolicy,
    /// Only record: skip the calibration.
    #[arg(long = "no-calibrate", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub no_calibrate: bool,
    #[command(flatten)]
    pub calib: CalibOptionArgs,
    /// Suffix of the calibration outputs.
    #[arg(long, default_value = "params")]
    pub suffix: String,
    /// SVG plot of the calibrated accelerometer norm (relative paths: in the session folder with
    /// --sessions-dir).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write the robotology event-driven ini (relative paths as for --plot).
    #[arg(long)]
    pub ini: Option<PathBuf>,
    /// With --ini and a non-zero G: add the extra line GYR_ACC_SENS (...) instead of failing.
    #[arg(long = "ini-g-line", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub ini_g_line: bool,
    /// Hold time of each pose [s] (the initial still period is --init_interval_duration).
    #[arg(long = "t-wait", visible_alias = "t_wait", default_value_t = 3.0)]
    pub t_wait: f64,
    /// Most poses to collect: the session ends here, accuracy targets met or not.
    #[arg(long, default_value_t = 40)]
    pub poses: usize,
    /// Target of the accelerometer's largest scale standard deviation [ppm] in the live
    /// calibration.
    #[arg(long = "target-acc-ppm", default_value_t = target::DEFAULT_TARGET_ACC_PPM)]
    pub target_acc_ppm: f64,
    /// Target of the gyroscope's largest scale standard deviation [ppm] in the live calibration.
    #[arg(long = "target-gyr-ppm", default_value_t = target::DEFAULT_TARGET_GYR_PPM)]
    pub target_gyr_ppm: f64,
    /// Least number of poses before the accuracy targets can end the session (at most
    /// --poses).
    #[arg(long = "min-poses", default_value_t = target::DEFAULT_MIN_POSES)]
    pub min_poses: usize,
    /// Ring the terminal bell when a hold is complete and it is time to turn [true|false].
    #[arg(long, num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub bell: bool,
    /// Wait this long [s] before the initial still period starts (sensor warm-up).
    #[arg(long, default_value_t = 0.0)]
    pub warmup: f64,
    /// Stop by itself once the live calibration meets both accuracy targets with at least
    /// --min-poses poses and good coverage, or at --poses [true|false].
    #[arg(long = "auto-stop", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub auto_stop: bool,
    /// Log level (error, warn, info, debug, trace); RUST_LOG, when set, wins.
    #[arg(long = "log-level", default_value = "info")]
    pub log_level: String,
}

#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The accelerometer file of the interrupted recording (its journal is `<acc-file>.journal`).
    #[arg(long = "acc-file", visible_alias = "acc_file")]
    pub acc_file: PathBuf,
    /// The gyroscope file to write (default: the one the journal names).
    #[arg(long = "gyr-file", visible_alias = "gyr_file")]
    pub gyr_file: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Where the recording and the calibration go.
    #[arg(long = "out-dir", default_value = "out/demo")]
    pub out_dir: PathBuf,
    /// Replay speed (times real time): the session carries device timestamps.
    #[arg(long, default_value_t = 25.0)]
    pub speed: f64,
    /// Random seed of the simulated unit and session.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Wire format the simulated IMU sends (t,ax,ay,az,gx,gy,gz text lines in us, or WitMotion
    /// frames); the recorder recognises it as `record --format auto` does.
    #[arg(long, value_enum, default_value_t = SendFormatArg::Text)]
    pub format: SendFormatArg,
    /// Folder of the UUCP lock file of the demo's pseudo-terminal, as for `record`. Default:
    /// /run/lock (/var/lock where /run/lock does not exist).
    #[arg(long = "lock-dir", value_name = "DIR")]
    pub lock_dir: Option<PathBuf>,
}

/// Parse imu_tk2-style booleans.
pub fn parse_bool(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "true" | "1" | "yes" | "on" => Ok(true),
        "false" | "0" | "no" | "off" => Ok(false),
        _ => Err(format!("expected true, false, 1 or 0, found `{s}`")),
    }
}

#[derive(Debug, Args, Clone)]
pub struct CalibOptionArgs {
    /// Local gravity magnitude [m/s^2].
    #[arg(
        long = "g-mag",
        visible_alias = "g_mag",
        default_value_t = 9.805622,
        allow_negative_numbers = true
    )]
    pub g_mag: f64,
    /// Duration of the initial still interval t_init [s]. The calibrator uses the first still
    /// stretch at least this long.
    #[arg(
        long = "init-interval-duration",
        visible_alias = "init_interval_duration",
        default_value_t = 50.0,
        allow_negative_numbers = true
    )]
    pub init_interval_duration: f64,
    /// Fixed gyroscope sample period [s]; -1 (or any value <= 0): from the timestamps.
    #[arg(long = "gyr-dt", visible_alias = "gyr_dt", default_value_t = -1.0, allow_negative_numbers = true)]
    pub gyr_dt: f64,
    /// Raw accelerometer norm of 1 g [counts] (datasheet), used as an initial guess.
    /// Default: derived from the data (ellipsoid fit of the poses); imu_tk2's default is 16384.
    #[arg(
        long = "nominal-1g-norm",
        visible_alias = "nominal_1g_norm",
        allow_negative_numbers = true
    )]
    pub nominal_1g_norm: Option<f64>,
    /// Unused (accepted for imu_tk2 compatibility).
    #[arg(long, allow_negative_numbers = true, hide_short_help = true)]
    pub alpha: Option<f64>,
    /// Minimum number of usable static intervals (hard limit; below 36 the result carries a
    /// warning).
    #[arg(
        long = "min-num-intervals",
        visible_alias = "min_num_intervals",
        default_value_t = 9
    )]
    pub min_num_intervals: usize,
    /// Minimum samples per static interval [samples]; when set, the first N samples of each
    /// interval are used, as imu_tk2 does. Default: 1 s of samples at the measured rate, and all
    /// samples of each interval used (as 0.1 s block means).
    #[arg(long = "interval-n-samples", visible_alias = "interval_n_samples")]
    pub interval_n_samples: Option<usize>,
    /// Static-detector window [samples, odd, >= 11]. Default: 1 s at the measured rate (101 at
    /// 100 Hz, IMU-TK's fixed value).
    #[arg(long = "win-n-samples", visible_alias = "win_n_samples")]
    pub win_n_samples: Option<usize>,
    /// Solver iteration limit per solve.
    #[arg(long = "max-iter", visible_alias = "max_iter", default_value_t = 100)]
    pub max_iter: usize,
    /// Use one mean residual per static interval in the accelerometer stage [true|false].
    #[arg(long = "acc-use-means", visible_alias = "acc_use_means", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub acc_use_means: bool,
    /// Estimate the gyroscope bias from all static intervals (closed form) instead of the initial
    /// interval [true|false].
    #[arg(long = "opt-gyr-b", visible_alias = "opt_gyr_b", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub opt_gyr_b: bool,
    /// Unused (accepted for imu_tk2 compatibility).
    #[arg(long = "use-acc-G", visible_alias = "use_acc_G", num_args = 0..=1, default_missing_value = "true", value_parser = parse_bool, hide_short_help = true)]
    pub use_acc_g: Option<bool>,
    /// Estimate the acceleration-sensitive gyroscope bias G (implies opt_gyr_b): w = T K (r - b - G a),
    /// a = calibrated accelerometer reading [m/s^2], G in raw gyro counts per m/s^2 [true|false].
    #[arg(long = "use-gyr-G", visible_alias = "use_gyr_G", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub use_gyr_g: bool,
    /// Initial accelerometer bias, every axis [counts]. Default: derived from the data
    /// (imu_tk2's default is 1).
    #[arg(
        long = "init-acc-bias",
        visible_alias = "init_acc_bias",
        allow_negative_numbers = true
    )]
    pub init_acc_bias: Option<f64>,
    /// Initial gyroscope scale [rad/s per count]. Default: derived from the data (imu_tk2's
    /// default is 250*pi/(2*180*16384)).
    #[arg(
        long = "init-gyr-scale",
        visible_alias = "init_gyr_scale",
        allow_negative_numbers = true
    )]
    pub init_gyr_scale: Option<f64>,
    /// Bound each accelerometer bias to +-2*| ||mean(initial interval)|| - nominal_1g_norm | as
    /// imu_tk2's C++ code does [true|false].
    #[arg(long = "acc-bias-bound", visible_alias = "acc_bias_bound", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub acc_bias_bound: bool,
    /// IMU-TK's gyroscope integration spans and constant bias (for comparison only: biased scale
    /// on hand-held data) [true|false].
    #[arg(long = "legacy-spans", visible_alias = "legacy_spans", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool, hide_short_help = true)]
    pub legacy_spans: bool,
}

impl CalibOptionArgs {
    pub fn to_options(&self) -> CalibOptions {
        CalibOptions {
            g_mag: self.g_mag,
            init_interval_duration_s: self.init_interval_duration,
            gyr_dt_s: (self.gyr_dt > 0.0).then_some(self.gyr_dt),
            nominal_1g_norm: self.nominal_1g_norm,
            min_num_intervals: self.min_num_intervals,
            interval_n_samples: self.interval_n_samples,
            win_n_samples: self.win_n_samples,
            max_iter: self.max_iter,
            acc_use_means: self.acc_use_means,
            opt_gyr_b: self.opt_gyr_b || self.use_gyr_g,
            use_gyr_g: self.use_gyr_g,
            init_acc_bias: self.init_acc_bias,
            init_gyr_scale: self.init_gyr_scale,
            acc_bias_bound: self.acc_bias_bound,
            legacy_spans: self.legacy_spans,
            cancel: None,
        }
    }
}

/// How to read a one-file log (`--imu-file`): its columns, the unit of its time, or its rate
/// when it has no time column. Each requires the one-file input (the arg or group `imu_file`).
#[derive(Debug, Args, Clone)]
pub struct TableArgs {
    /// Columns of the one-file log in order, with record's names: t, ax, ay, az, gx, gy, gz,
    /// temp, or _ to skip one (t,ax,ay,az,gx,gy,gz,_). Default: from its header line (names such
    /// as timestamp, acc_x, gyro_x, field.linear_acceleration.x are recognised), else
    /// t,ax,ay,az,gx,gy,gz for 7 or more numbers a line and ax,ay,az,gx,gy,gz (no time) for 6.
    #[arg(long, value_name = "SPEC", requires = "imu_file")]
    pub columns: Option<String>,
    /// Unit of the one-file log's time column: s, ms, us or ns. Default: the unit its header
    /// names (`time [ms]`, timestamp_ns; ROS's %time and field.header.stamp: ns), else s.
    #[arg(long = "time-unit", value_name = "UNIT", requires = "imu_file")]
    pub time_unit: Option<String>,
    /// Sample rate [Hz] of a one-file log without a time column: sample i is at i/HZ s. Refused
    /// with a time column. Unlike --gyr-dt, which only fixes the gyroscope's integration step,
    /// this gives every sample its time.
    #[arg(long, value_name = "HZ", requires = "imu_file")]
    pub rate: Option<f64>,
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Accelerometer file (IMUCalibDumper format: `t x y z` per line).
    #[arg(long = "acc-file", visible_alias = "acc_file", default_value = "acc")]
    pub acc_file: PathBuf,
    /// Gyroscope file (same format and timestamps).
    #[arg(long = "gyr-file", visible_alias = "gyr_file", default_value = "gyr")]
    pub gyr_file: PathBuf,
    /// One file with both sensors instead of --acc-file and --gyr-file: a line per sample
    /// (t,ax,ay,az,gx,gy,gz; comma, semicolon, tab or space separated; a header line, extra
    /// columns and gzip allowed). Outputs: <FILE>.acc.<suffix>, <FILE>.gyr.<suffix>,
    /// <FILE>.<suffix>.json.
    #[arg(long = "imu-file", visible_alias = "imu_file", value_name = "FILE", conflicts_with_all = ["acc_file", "gyr_file"])]
    pub imu_file: Option<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    #[command(flatten)]
    pub calib: CalibOptionArgs,
    /// Suffix of the output files: <acc_file>.<suffix>, <gyr_file>.<suffix>, <acc_file>.<suffix>.json.
    #[arg(long, default_value = "params")]
    pub suffix: String,
    /// Write the outputs into this folder instead of next to the input files (the file names stay
    /// <acc file name>.<suffix> and so on).
    #[arg(long = "out-dir")]
    pub out_dir: Option<PathBuf>,
    /// Also write the robotology event-driven ini (ACC_BIAS, ACC_GAIN, ...) to this path.
    #[arg(long)]
    pub ini: Option<PathBuf>,
    /// With --ini and a non-zero G: add the extra line GYR_ACC_SENS (...) instead of failing.
    #[arg(long = "ini-g-line", num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub ini_g_line: bool,
    /// Write an SVG plot of the calibrated accelerometer norm with the static intervals shaded.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Also write the intrinsics in the form of Kalibr's scale-misalignment IMU model (M, A,
    /// C_gyro_i and biases, in Kalibr's results layout) to this YAML file. Kalibr's measurements
    /// are in SI units: the file relates true values to raw counts times a nominal scale (the
    /// mean calibrated scale, m/s^2 and rad/s per count), written into the file.
    #[arg(long = "intrinsics-yaml", value_name = "PATH")]
    pub intrinsics_yaml: Option<PathBuf>,
    /// Print solver progress and stage details [true|false] (imu_tk2's default: true).
    #[arg(long, num_args = 0..=1, default_value = "true", default_missing_value = "true", value_parser = parse_bool)]
    pub verbose: bool,
    /// Print the time spent in each phase to stderr.
    #[arg(long)]
    pub timing: bool,
}

#[derive(Debug, Args)]
pub struct ApplyArgs {
    /// The accelerometer and gyroscope parameter files (IMU-TK layout).
    #[arg(long, num_args = 2, value_names = ["ACC_PARAMS", "GYR_PARAMS"], required = true)]
    pub params: Vec<PathBuf>,
    /// Accelerometer file of the recording (IMUCalibDumper format).
    #[arg(
        long = "acc-file",
        visible_alias = "acc_file",
        required_unless_present = "imu_file"
    )]
    pub acc_file: Option<PathBuf>,
    /// Gyroscope file of the recording.
    #[arg(
        long = "gyr-file",
        visible_alias = "gyr_file",
        required_unless_present = "imu_file"
    )]
    pub gyr_file: Option<PathBuf>,
    /// One file with both sensors instead of --acc-file and --gyr-file (as for calibrate):
    /// writes <PREFIX>imu in its layout, the triads calibrated and everything else as it was.
    #[arg(long = "imu-file", visible_alias = "imu_file", value_name = "FILE", conflicts_with_all = ["acc_file", "gyr_file"])]
    pub imu_file: Option<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    /// Output prefix: writes <PREFIX>acc and <PREFIX>gyr (with --imu-file: <PREFIX>imu; a
    /// trailing `/` makes it a folder).
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// What to record: a calibration session, a closed-loop test recording, or a still one.
    #[arg(long, value_enum, default_value_t = SessionArg::Calibration)]
    pub session: SessionArg,
    /// Sample rate [Hz].
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    /// Random seed (everything is reproducible from it).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of poses (calibration session).
    #[arg(long, default_value_t = 40)]
    pub poses: usize,
    /// Output accelerometer file.
    #[arg(long = "acc-file", visible_alias = "acc_file", required_unless_present_any = ["port", "pty", "imu_file"])]
    pub acc_file: Option<PathBuf>,
    /// Output gyroscope file.
    #[arg(long = "gyr-file", visible_alias = "gyr_file", required_unless_present_any = ["port", "pty", "imu_file"])]
    pub gyr_file: Option<PathBuf>,
    /// Write one file with both sensors instead of --acc-file and --gyr-file: a header line,
    /// then t,ax,ay,az,gx,gy,gz comma separated (the truth, with --truth, in
    /// <FILE>.acc.truth and <FILE>.gyr.truth).
    #[arg(long = "imu-file", visible_alias = "imu_file", value_name = "FILE", conflicts_with_all = ["acc_file", "gyr_file", "port", "pty"])]
    pub imu_file: Option<PathBuf>,
    /// With --imu-file: no time column (ax,ay,az,gx,gy,gz); read it back with --rate.
    #[arg(
        long = "no-time",
        requires = "imu_file",
        conflicts_with = "stamp_resolution"
    )]
    pub no_time: bool,
    /// Length of a still recording (--session still) [s].
    #[arg(long, default_value_t = 3600.0)]
    pub duration: f64,
    /// Accelerometer white noise, as the Allan white-noise coefficient (Kalibr's
    /// accelerometer_noise_density) [m/s^2/sqrt(Hz)]; replaces the simulated part's.
    #[arg(long = "acc-noise-density")]
    pub acc_noise_density: Option<f64>,
    /// Accelerometer bias random walk (Kalibr's accelerometer_random_walk) [m/s^3/sqrt(Hz)].
    #[arg(long = "acc-random-walk")]
    pub acc_random_walk: Option<f64>,
    /// Gyroscope white noise (Kalibr's gyroscope_noise_density) [rad/s/sqrt(Hz)].
    #[arg(long = "gyr-noise-density")]
    pub gyr_noise_density: Option<f64>,
    /// Gyroscope bias random walk (Kalibr's gyroscope_random_walk) [rad/s^2/sqrt(Hz)].
    #[arg(long = "gyr-random-walk")]
    pub gyr_random_walk: Option<f64>,
    /// Seed of the simulated unit (its scale, misalignment and bias errors), default --seed:
    /// sessions with the same unit seed and different --seed are one IMU recorded several times
    /// (calibration trials and test recordings for `evaluate`).
    #[arg(long = "unit-seed")]
    pub unit_seed: Option<u64>,
    /// Also write the true parameters as <acc_file>.truth and <gyr_file>.truth (IMU-TK layout).
    #[arg(long)]
    pub truth: bool,
    /// Write the timestamps truncated to this resolution [s], as a logger with a coarse clock
    /// does (10 ms stamps at 200 Hz: two samples a stamp); `calibrate` rebuilds the sample times.
    #[arg(long = "stamp-resolution", value_name = "S")]
    pub stamp_resolution: Option<f64>,
    /// Stream to this serial port (or pty slave) instead of writing files.
    #[arg(long, conflicts_with = "pty")]
    pub port: Option<PathBuf>,
    /// Create a pseudo-terminal, print its path, and stream to it.
    #[arg(long)]
    pub pty: bool,
    /// Replay speed when streaming (times real time).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Multiply the simulated noise densities and bias random walks (0: noise-free).
    #[arg(long = "noise-scale", default_value_t = 1.0)]
    pub noise_scale: f64,
    /// Multiply the simulated unit's error ranges (gain errors, axis tilts, biases).
    #[arg(long = "error-scale", default_value_t = 1.0)]
    pub error_scale: f64,
    #[command(flatten)]
    pub wire: SimWireArgs,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum SessionArg {
    /// A calibration session: t_init still, then the poses.
    Calibration,
    /// A closed-loop test recording for `evaluate`: still, six full turns, still.
    Test,
    /// A level IMU lying still for --duration seconds, for `noise`.
    Still,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("imu_file").args(["calib_imu", "test_imu"]).multiple(true)))]
pub struct EvaluateArgs {
    /// A calibration to judge: accelerometer and gyroscope parameter files (IMU-TK layout).
    /// Repeatable.
    #[arg(long, num_args = 2, value_names = ["ACC_PARAMS", "GYR_PARAMS"], action = clap::ArgAction::Append)]
    pub params: Vec<PathBuf>,
    /// A calibration recording (acc and gyr files), calibrated here under each --option-sets
    /// entry. Repeatable.
    #[arg(long, num_args = 2, value_names = ["ACC", "GYR"], action = clap::ArgAction::Append)]
    pub calib: Vec<PathBuf>,
    /// A calibration recording in one file with both sensors (as calibrate's --imu-file; read
    /// with --columns, --time-unit and --rate). Repeatable; listed after the --calib ones.
    #[arg(long = "calib-imu", value_name = "FILE", action = clap::ArgAction::Append)]
    pub calib_imu: Vec<PathBuf>,
    /// Option sets for --calib, comma-separated: base, opt_gyr_b, acc_use_means,
    /// acc_use_means+opt_gyr_b, opt_gyr_b+use_gyr_G (the report's five, the default), or any
    /// `+`-joined combination of opt_gyr_b, acc_use_means and use_gyr_G. `base` is the
    /// calibration options given here (defaults otherwise).
    #[arg(
        long = "option-sets",
        value_delimiter = ',',
        default_value = "base,opt_gyr_b,acc_use_means,acc_use_means+opt_gyr_b,opt_gyr_b+use_gyr_G"
    )]
    pub option_sets: Vec<String>,
    /// A closed-loop test recording (acc and gyr files). Repeatable; at least one (or
    /// --test-imu).
    #[arg(long, num_args = 2, value_names = ["ACC", "GYR"], action = clap::ArgAction::Append, required_unless_present = "test_imu")]
    pub test: Vec<PathBuf>,
    /// A closed-loop test recording in one file with both sensors. Repeatable; listed after the
    /// --test ones.
    #[arg(long = "test-imu", value_name = "FILE", action = clap::ArgAction::Append)]
    pub test_imu: Vec<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    #[command(flatten)]
    pub calib_options: CalibOptionArgs,
    /// Madgwick filter gain [rad/s].
    #[arg(long, default_value_t = 0.05)]
    pub beta: f64,
    /// Gravity removed from the world-frame acceleration [m/s^2].
    #[arg(long = "g", default_value_t = 9.805622)]
    pub g: f64,
    /// Seconds at the start of each test given to the filter to converge (the IMU is still);
    /// velocity is integrated after them.
    #[arg(long, default_value_t = 20.0)]
    pub discard: f64,
    /// Length [s] of each test's initial still period, for the re-estimated gyroscope bias.
    #[arg(long, default_value_t = 10.0)]
    pub still: f64,
    /// Uncalibrated baseline: accelerometer datasheet sensitivity [counts per g].
    #[arg(long = "baseline-acc-counts-per-g", default_value_t = 16384.0)]
    pub baseline_acc_counts_per_g: f64,
    /// Uncalibrated baseline: gyroscope datasheet full scale [deg/s for 32768 counts].
    #[arg(long = "baseline-gyr-full-scale-dps", default_value_t = 250.0)]
    pub baseline_gyr_full_scale_dps: f64,
    /// Uncalibrated baseline: accelerometer zero offset [counts] (32768 for unsigned counts).
    #[arg(
        long = "baseline-acc-offset",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub baseline_acc_offset: f64,
    /// Write every row (calibration, test, bias policy, both errors) and the parameters as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write every row as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the SVG plots into this folder: errors per trial and per option set (box plots,
    /// uncalibrated first) and the dispersion of every parameter across trials (histograms).
    #[arg(long)]
    pub plots: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct NoiseArgs {
    /// Accelerometer file of a still recording (IMUCalibDumper format; streamed, never held).
    #[arg(
        long = "acc-file",
        visible_alias = "acc_file",
        required_unless_present = "imu_file"
    )]
    pub acc_file: Option<PathBuf>,
    /// Gyroscope file of the same recording.
    #[arg(
        long = "gyr-file",
        visible_alias = "gyr_file",
        required_unless_present = "imu_file"
    )]
    pub gyr_file: Option<PathBuf>,
    /// One file with both sensors instead of --acc-file and --gyr-file (as for calibrate;
    /// streamed once for both).
    #[arg(long = "imu-file", visible_alias = "imu_file", value_name = "FILE", conflicts_with_all = ["acc_file", "gyr_file"])]
    pub imu_file: Option<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    /// Calibration giving the SI scale of the raw counts (T K; biases do not matter here).
    #[arg(long, num_args = 2, value_names = ["ACC_PARAMS", "GYR_PARAMS"], conflicts_with_all = ["acc_scale", "gyr_scale"])]
    pub params: Vec<PathBuf>,
    /// Or explicit scales: accelerometer [m/s^2 per count] (1 when the file is already in SI).
    #[arg(long = "acc-scale")]
    pub acc_scale: Option<f64>,
    /// Gyroscope [rad/s per count].
    #[arg(long = "gyr-scale")]
    pub gyr_scale: Option<f64>,
    /// Averaging times per decade of tau.
    #[arg(long = "per-decade", default_value_t = 10)]
    pub per_decade: usize,
    /// Longest averaging time [s] (default: a ninth of the recording, at least 8 independent
    /// clusters).
    #[arg(long = "max-tau")]
    pub max_tau: Option<f64>,
    /// Write the curves and figures as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a log-log SVG plot of both sensors with the fitted lines.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write Kalibr's imu.yaml: each figure of a sensor is the largest of the axes that show it
    /// (refused when none does).
    #[arg(long)]
    pub kalibr: Option<PathBuf>,
    /// The IMU topic written into imu.yaml.
    #[arg(long, default_value = "/imu0")]
    pub rostopic: String,
}
