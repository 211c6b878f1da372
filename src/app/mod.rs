//! The binary's commands: one module per command or family, the helpers they share, and the
//! dispatch from the parsed command line to them.
//!
//! # Layout
//!
//! - [`args`]: the clap definitions of every command and option.
//! - Commands: [`calibrate`] (`calibrate`, `apply`), [`simulate`] (files, or a stream to a port
//!   or pty), [`record`] (`record`, `recover`, `ports`, `demo`), [`evaluate`], [`noise`],
//!   [`config`] (record's configuration file and `check-config`), [`install`] (`udev-rule`,
//!   `completions`, and the hidden `man` that writes the packaged man pages).
//! - Helpers: [`errors`] (exit codes and the errors that choose them), [`summary`] (what a
//!   calibration prints), [`wire`] (the wire options as decoder, clock or stream encoding),
//!   [`stream`] (paced writes of a simulated stream), [`inputs`] (the two-file or one-file
//!   recording a command reads, and the names of its outputs), [`logging`], [`progress`] (what a
//!   recording shows while it runs), [`port`] (the session's port lock and the open that waits for
//!   a late device).
//!
//! A command module imports only `args` and helpers, never another command, and no module here
//! imports this one: what they share lives in a helper, so there is no circle of imports.

pub mod args;
pub mod calibrate;
pub mod config;
pub mod errors;
pub mod evaluate;
pub mod guided;
pub mod inputs;
pub mod install;
pub mod logging;
pub mod noise;
pub mod port;
pub mod progress;
pub mod record;
pub mod simulate;
pub mod stream;
pub mod summary;
pub mod wire;

use anyhow::Result;

use imu_dumper::calib::CalibError;
use imu_dumper::io::dumper::LayoutProblem;
use imu_dumper::io::FormatError;
use imu_dumper::noise::figures::KalibrRefused;
use imu_dumper::recorder::{RecordError, SaveError};
use imu_dumper::serial::ports::UdevRuleError;
use imu_dumper::shutdown::Shutdown;

use args::{Cli, Command};
use errors::{exit, CalibFailed, ConfigError, DeviceMissing, InvalidOption, PortBusy};

/// Run the command `cli` names; `shutdown` counts the stop requests of the signal handler.
pub fn run(cli: Cli, shutdown: Shutdown) -> Result<()> {
    match cli.command {
        Command::Calibrate(a) => calibrate::calibrate(&a),
        Command::Apply(a) => calibrate::apply(&a),
        Command::Simulate(a) => match (&a.port, a.pty) {
            (None, false) => simulate::simulate(&a),
            _ => simulate::simulate_stream(&a, shutdown),
        },
        Command::Record(a) => record::record(&a, shutdown),
        Command::Recover(a) => record::recover(&a),
        Command::Ports => record::ports(),
        Command::Demo(a) => record::demo(&a, shutdown),
        Command::Evaluate(a) => evaluate::evaluate(&a),
        Command::Noise(a) => noise::noise(&a),
        Command::CheckConfig(a) => config::check_config(&a),
        Command::UdevRule(a) => install::udev_rule(&a),
        Command::Completions(a) => install::completions(&a),
        Command::Man(a) => install::man_pages(&a),
    }
}

/// Map an error chain to the documented exit codes.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    for cause in e.chain() {
        if let Some(c) = cause.downcast_ref::<ConfigError>() {
            return match c {
                ConfigError::Options { .. } => exit::USAGE,
                _ => exit::CONFIG,
            };
        }
        if cause.downcast_ref::<InvalidOption>().is_some()
            || cause.downcast_ref::<UdevRuleError>().is_some()
        {
            return exit::USAGE;
        }
        if cause.downcast_ref::<DeviceMissing>().is_some() {
            return exit::DEVICE_MISSING;
        }
        if cause.downcast_ref::<PortBusy>().is_some() {
            return exit::PORT_BUSY;
        }
        if cause.downcast_ref::<CalibFailed>().is_some()
            || cause.downcast_ref::<KalibrRefused>().is_some()
        {
            return exit::NOT_POSSIBLE;
        }
        if let Some(RecordError::Save(e)) = cause.downcast_ref::<RecordError>() {
            match e.as_ref() {
                SaveError::Fallback { .. } => return exit::WRITTEN_TO_FALLBACK,
                SaveError::Lost { .. } => return exit::SAMPLES_LOST,
                SaveError::Refused(_) | SaveError::Task(_) => {}
            }
        }
        if let Some(c) = cause.downcast_ref::<CalibError>() {
            return match c {
                CalibError::Cancelled => exit::CANCELLED,
                CalibError::InvalidOptions(_) => exit::USAGE,
                _ => exit::NOT_POSSIBLE,
            };
        }
        if let Some(f) = cause.downcast_ref::<FormatError>() {
            return match f {
                FormatError::Io { .. } | FormatError::Write { .. } => exit::FAILURE,
                // `--rate` missing, or given for a file with a time column: the options, not
                // the data, are to change.
                FormatError::Layout {
                    problem:
                        LayoutProblem::NoTime { .. }
                        | LayoutProblem::RateWithTime { .. }
                        | LayoutProblem::BadRate { .. },
                    ..
                } => exit::USAGE,
                _ => exit::DATA_ERR,
            };
        }
    }
    exit::FAILURE
}
