//! The options of the live commands: the wire format, the serial port, `record`, `recover`,
//! `demo`, `watch` and `status`.

use std::path::PathBuf;

use clap::Args;

use imu_dumper::recorder::target;

use super::calib::CalibOptionArgs;
use super::parse::parse_bool;

#[derive(Debug, Args, Clone)]
pub struct WireArgs {
    /// Wire format of the IMU stream. `auto` recognises text lines, WitMotion frames or MAVLink
    /// frames from the first bytes (three lines of at least six numbers, or three frames in a
    /// row) and says which; text then uses --columns and --time-unit, MAVLink --imu-index and
    /// --mavlink-message. Bytes that decode to nothing are diagnosed within about a second,
    /// with the option to try.
    #[arg(long, value_enum, default_value_t = FormatArg::Auto)]
    pub format: FormatArg,
    /// Text format: column order, e.g. `t,ax,ay,az,gx,gy,gz` or `ax,ay,az,gx,gy,gz,_` (`_`
    /// ignores a column, `t` is the device time, `temp` a temperature in deg C, `mx,my,mz` a
    /// magnetometer: `_` in all three, or the three left off at the end of a line, is a line
    /// without a reading).
    #[arg(long, default_value = "t,ax,ay,az,gx,gy,gz")]
    pub columns: String,
    /// Text format: unit of the `t` column.
    #[arg(long = "time-unit", default_value = "us")]
    pub time_unit: String,
    /// MAVLink: the IMU to record: the `id` field of RAW_IMU and HIGHRES_IMU; for SCALED_IMU
    /// 0, for SCALED_IMU2 1, for SCALED_IMU3 2.
    #[arg(long = "imu-index", default_value_t = 0, value_name = "N")]
    pub imu_index: u8,
    /// MAVLink: the IMU message to record (RAW_IMU, SCALED_IMU or HIGHRES_IMU). Default: the
    /// first that arrives for the IMU (said, with the others that arrive too).
    #[arg(long = "mavlink-message", value_name = "NAME")]
    pub mavlink_message: Option<String>,
    /// MAVLink: ask the autopilot for the IMU message at this rate [Hz]
    /// (MAV_CMD_SET_MESSAGE_INTERVAL to the system of its HEARTBEAT); the rate received and
    /// its answer are reported, and its default interval is restored at the stop. Without it,
    /// the rate the autopilot sends is taken and said.
    #[arg(long = "mavlink-rate", value_name = "HZ")]
    pub mavlink_rate: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// Text lines, WitMotion frames or MAVLink frames, recognised from the first bytes.
    Auto,
    /// ASCII lines of numbers (Arduino/ESP32 sketches).
    Text,
    /// WitMotion / HiWonder 11-byte binary frames (raw int16 counts).
    Witmotion,
    /// MAVLink v1/v2 frames of a flight controller (PX4, ArduPilot): RAW_IMU, SCALED_IMU,
    /// SCALED_IMU2, SCALED_IMU3 or HIGHRES_IMU.
    Mavlink,
}

/// The wire options of a simulated IMU: the format it sends.
#[derive(Debug, Args, Clone)]
pub struct SimWireArgs {
    /// Wire format to send.
    #[arg(long, value_enum, default_value_t = SendFormatArg::Text)]
    pub format: SendFormatArg,
    /// Text format: column order, e.g. `t,ax,ay,az,gx,gy,gz` or `ax,ay,az,gx,gy,gz,_` (`_`
    /// sends 0, `t` is the device time, `temp` the temperature in deg C, `mx,my,mz` sends `_`:
    /// the simulated IMU has no magnetometer).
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
    /// MAVLink v2 RAW_IMU messages of the raw counts and a heartbeat a second, from a
    /// simulated autopilot that answers rate requests.
    Mavlink,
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
    /// Magnetometer output file (IMUCalibDumper format, `t mx my mz` at the times of the
    /// samples the readings came with), written only when the stream carries readings (text
    /// columns mx,my,mz, WitMotion 0x54 frames, MAVLink xmag..zmag). Default: mag.txt beside
    /// the accelerometer file (in the session folder with --sessions-dir, where a relative path
    /// goes too).
    #[arg(long = "mag-file", visible_alias = "mag_file", value_name = "PATH")]
    pub mag_file: Option<PathBuf>,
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
    /// The magnetometer file to write, when the journal holds readings (default: the one the
    /// journal names).
    #[arg(long = "mag-file", visible_alias = "mag_file", value_name = "PATH")]
    pub mag_file: Option<PathBuf>,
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

/// Which session `watch` and `status` follow.
#[derive(Debug, Args, Clone)]
pub struct SessionChoice {
    /// The session: the service instance (imu0 for imu-dumper@imu0, default for
    /// imu-dumper.service) or, for a `record` run by hand, the device's name (ttyUSB0).
    /// Default: the only one running.
    #[arg(value_name = "NAME")]
    pub instance: Option<String>,
    /// The session's socket, instead of looking for it (/run/imu-dumper/NAME/watch.sock for the
    /// service).
    #[arg(long, value_name = "PATH", conflicts_with = "instance")]
    pub socket: Option<PathBuf>,
    /// One JSON object per line (docs/watch.md); the default when standard output is not a
    /// terminal.
    #[arg(long)]
    pub json: bool,
    /// Where the service keeps its sessions, for what the last one gave when none runs.
    #[arg(
        long = "sessions-dir",
        value_name = "DIR",
        default_value = "/var/lib/imu-dumper"
    )]
    pub sessions_dir: PathBuf,
}

#[derive(Debug, Args)]
pub struct WatchArgs {
    #[command(flatten)]
    pub session: SessionChoice,
    /// Ring the terminal's bell when a hold is complete (time to turn to the next pose).
    #[arg(long, num_args = 0..=1, default_value = "false", default_missing_value = "true", value_parser = parse_bool)]
    pub bell: bool,
    /// When no session runs, wait for the next one instead of exiting 69 at once.
    #[arg(long)]
    pub wait: bool,
}

#[derive(Debug, Args)]
pub struct StatusArgs {
    #[command(flatten)]
    pub session: SessionChoice,
}
