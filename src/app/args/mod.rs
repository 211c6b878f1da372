//! Command-line definitions.
//!
//! Every option of imu_tk2's `test_imu_calib` is accepted both in this tool's spelling
//! (`--acc-file PATH`) and in imu_tk2's own (`--acc_file=PATH`), so existing scripts run
//! unchanged. Booleans take `--flag`, `--flag=true|false|1|0` or `--flag true`; numbers may be
//! negative (`--gyr_dt=-1`, `--gyr_dt -1`).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

mod calib;
mod live;
mod offline;
mod parse;

pub use calib::*;
pub use live::*;
pub use offline::*;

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
    /// Follow a running recording session from any terminal (over SSH too): the live display
    /// `record` draws, then its summary; JSON lines without a terminal or with --json.
    Watch(WatchArgs),
    /// Print the current state of a running recording session once (or say that none runs).
    Status(StatusArgs),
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
