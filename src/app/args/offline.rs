//! The options of the offline commands: `simulate`, `evaluate` and `noise`.

use std::path::PathBuf;

use clap::Args;

use super::calib::{BagArgs, CalibOptionArgs, TableArgs};
use super::live::SimWireArgs;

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
    /// Also write the magnetometer's samples (the simulated MPU-9250's AK8963: 100 Hz, raw
    /// counts of 0.15 uT) to this file, in the layout and on the clock of the acc/gyr files.
    /// Not streamed with --port / --pty.
    #[arg(long = "mag-file", visible_alias = "mag_file", value_name = "FILE")]
    pub mag_file: Option<PathBuf>,
    /// Number of calibration poses, drawn from the seed, held over nearby iron: the
    /// magnetometer sees 15 % to 40 % of the Earth's field added during those holds.
    #[arg(long = "mag-disturbed-holds", value_name = "N", default_value_t = 0)]
    pub mag_disturbed_holds: usize,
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
    /// --format mavlink: how the simulated autopilot answers a rate request
    /// (MAV_CMD_SET_MESSAGE_INTERVAL) when streaming.
    #[arg(long = "autopilot-answer", value_enum, default_value_t = AnswerArg::Accept)]
    pub autopilot_answer: AnswerArg,
    /// --format mavlink: the simulated autopilot's RAW_IMU rate before any request [Hz]
    /// (every --rate-th sample it rounds to). Default: every sample.
    #[arg(long = "stream-rate", value_name = "HZ")]
    pub stream_rate: Option<f64>,
}

/// How a simulated autopilot answers a rate request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AnswerArg {
    /// MAV_RESULT_ACCEPTED, and the rate changes.
    Accept,
    /// MAV_RESULT_DENIED.
    Refuse,
    /// No answer at all.
    Silent,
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
#[command(group(clap::ArgGroup::new("bag").args(["calib_bag", "test_bag"]).multiple(true)))]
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
    /// A calibration recording in a ROS bag (as calibrate's --bag; read with --topic and
    /// --stamp). Repeatable; listed after the --calib-imu ones.
    #[arg(long = "calib-bag", value_name = "PATH", action = clap::ArgAction::Append)]
    pub calib_bag: Vec<PathBuf>,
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
    #[arg(long, num_args = 2, value_names = ["ACC", "GYR"], action = clap::ArgAction::Append, required_unless_present_any = ["test_imu", "test_bag"])]
    pub test: Vec<PathBuf>,
    /// A closed-loop test recording in one file with both sensors. Repeatable; listed after the
    /// --test ones.
    #[arg(long = "test-imu", value_name = "FILE", action = clap::ArgAction::Append)]
    pub test_imu: Vec<PathBuf>,
    /// A closed-loop test recording in a ROS bag. Repeatable; listed after the --test-imu ones.
    #[arg(long = "test-bag", value_name = "PATH", action = clap::ArgAction::Append)]
    pub test_bag: Vec<PathBuf>,
    /// The magnetometer's parameter file of a --params calibration (the n-th belongs to the
    /// n-th --params). Repeatable.
    #[arg(long = "mag-params", value_name = "MAG_PARAMS", action = clap::ArgAction::Append, requires = "params")]
    pub mag_params: Vec<PathBuf>,
    /// The magnetometer file of a test recording (the n-th belongs to the n-th test, counted
    /// over --test, then --test-imu): scores the compass heading against the gyroscope's and
    /// the field's spread. Repeatable.
    #[arg(long = "test-mag", value_name = "FILE", action = clap::ArgAction::Append)]
    pub test_mag: Vec<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    #[command(flatten)]
    pub bag_args: BagArgs,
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
    /// Uncalibrated baseline: accelerometer datasheet sensitivity [counts per g]. Default
    /// 16384; when every test recording is a bag (SI units), --g (1 count = 1 m/s^2).
    #[arg(long = "baseline-acc-counts-per-g")]
    pub baseline_acc_counts_per_g: Option<f64>,
    /// Uncalibrated baseline: gyroscope datasheet full scale [deg/s for 32768 counts]. Default
    /// 250; when every test recording is a bag (SI units), 32768 rad/s in deg/s (1 count = 1
    /// rad/s).
    #[arg(long = "baseline-gyr-full-scale-dps")]
    pub baseline_gyr_full_scale_dps: Option<f64>,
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
        required_unless_present_any = ["imu_file", "bag"]
    )]
    pub acc_file: Option<PathBuf>,
    /// Gyroscope file of the same recording.
    #[arg(
        long = "gyr-file",
        visible_alias = "gyr_file",
        required_unless_present_any = ["imu_file", "bag"]
    )]
    pub gyr_file: Option<PathBuf>,
    /// One file with both sensors instead of --acc-file and --gyr-file (as for calibrate;
    /// streamed once for both).
    #[arg(long = "imu-file", visible_alias = "imu_file", value_name = "FILE", conflicts_with_all = ["acc_file", "gyr_file"])]
    pub imu_file: Option<PathBuf>,
    #[command(flatten)]
    pub table: TableArgs,
    /// A ROS bag of a still recording instead of text files (as for calibrate; streamed).
    /// Its messages are in SI units: the scales default to 1.
    #[arg(long, value_name = "PATH", conflicts_with_all = ["acc_file", "gyr_file", "imu_file"])]
    pub bag: Option<PathBuf>,
    #[command(flatten)]
    pub bag_args: BagArgs,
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
