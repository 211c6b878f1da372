//! The options of the calibration commands: the method's options (imu_tk2's spellings as
//! aliases), the one-file table layout, `calibrate` and `apply`.

use std::path::PathBuf;

use clap::Args;

use imu_dumper::calib::CalibOptions;

use super::parse::parse_bool;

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

/// Which messages of a ROS bag to read (`--bag`). Each requires a bag input (the arg or group
/// `bag`).
#[derive(Debug, Args, Clone)]
pub struct BagArgs {
    /// The bag's sensor_msgs/Imu topic to read. Default: its only Imu topic (with several, the
    /// error lists them with their message counts and rates).
    #[arg(long, value_name = "NAME", requires = "bag")]
    pub topic: Option<String>,
    /// The time of a sample: the message's header stamp, or the time the bag received it (for
    /// drivers whose stamps are unusable).
    #[arg(long, value_enum, default_value_t = StampArg::Header, requires = "bag")]
    pub stamp: StampArg,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StampArg {
    /// header.stamp of each message.
    Header,
    /// The receive (record) time the bag stores with each message.
    Receive,
}

/// The magnetometer of the session (`calibrate`).
#[derive(Debug, Args, Clone)]
pub struct MagArgs {
    /// The session's magnetometer file (`t mx my mz` a line, the clock of the acc and gyr
    /// files): also calibrate the magnetometer (hard and soft iron, its rotation to the
    /// accelerometer's frame, the field's norm and dip). Output: <FILE>.<suffix>.
    #[arg(
        long = "mag-file",
        visible_alias = "mag_file",
        value_name = "FILE",
        conflicts_with = "bag"
    )]
    pub mag_file: Option<PathBuf>,
    /// The field's strength at the site in µT (e.g. from the World Magnetic Model): the
    /// report and `apply` give the field in µT; without it, in the magnetometer's raw units.
    #[arg(long = "mag-field-ut", value_name = "UT", value_parser = positive_ut)]
    pub field_ut: Option<f64>,
}

fn positive_ut(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v < 1000.0 => Ok(v),
        _ => Err(format!(
            "expected the field's strength in µT, a number between 0 and 1000 (the Earth's is 22 to 67), found `{s}`"
        )),
    }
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
    /// A ROS bag instead of text files: a ROS 2 bag (its folder, its metadata.yaml, or one
    /// .mcap/.db3 file, zstd-compressed or not) or a ROS 1 .bag; sensor_msgs/Imu in SI units,
    /// so the nominal scales are 1 (m/s^2, rad/s) unless given. Outputs: <BAG>.acc.<suffix>,
    /// <BAG>.gyr.<suffix>, <BAG>.<suffix>.json.
    #[arg(long, value_name = "PATH", conflicts_with_all = ["acc_file", "gyr_file", "imu_file"])]
    pub bag: Option<PathBuf>,
    #[command(flatten)]
    pub bag_args: BagArgs,
    #[command(flatten)]
    pub mag: MagArgs,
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
    /// The accelerometer and gyroscope parameter files (IMU-TK layout), and the
    /// magnetometer's (with --mag-file).
    #[arg(long, num_args = 2..=3, value_names = ["ACC_PARAMS", "GYR_PARAMS", "MAG_PARAMS"], required = true)]
    pub params: Vec<PathBuf>,
    /// The magnetometer file to calibrate with the third parameter file: writes <PREFIX>mag,
    /// the field in the accelerometer's frame (µT with --mag-field-ut, else raw units).
    #[arg(long = "mag-file", visible_alias = "mag_file", value_name = "FILE")]
    pub mag_file: Option<PathBuf>,
    /// The field's strength at the site in µT: <PREFIX>mag is scaled to it.
    #[arg(long = "mag-field-ut", value_name = "UT", value_parser = positive_ut, requires = "mag_file")]
    pub field_ut: Option<f64>,
    /// Accelerometer file of the recording (IMUCalibDumper format).
    #[arg(
        long = "acc-file",
        visible_alias = "acc_file",
        required_unless_present_any = ["imu_file", "bag"]
    )]
    pub acc_file: Option<PathBuf>,
    /// Gyroscope file of the recording.
    #[arg(
        long = "gyr-file",
        visible_alias = "gyr_file",
        required_unless_present_any = ["imu_file", "bag"]
    )]
    pub gyr_file: Option<PathBuf>,
    /// One file with both sensors instead of --acc-file and --gyr-file (as for calibrate):
    /// writes <PREFIX>imu in its layout, the triads calibrated and everything else as it was.
    #[arg(long = "imu-file", visible_alias = "imu_file", value_name = "FILE", conflicts_with_all = ["acc_file", "gyr_file"])]
    pub imu_file: Option<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    /// Not read by apply: a calibrated bag is not written. Calibrate with --bag, then apply the
    /// parameters in your ROS pipeline (or to a text export of the bag).
    #[arg(long, value_name = "PATH", hide = true)]
    pub bag: Option<PathBuf>,
    /// Output prefix: writes <PREFIX>acc and <PREFIX>gyr (with --imu-file: <PREFIX>imu; a
    /// trailing `/` makes it a folder).
    #[arg(long)]
    pub out: PathBuf,
}
