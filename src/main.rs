//! The `imu-dumper` binary: parse the command line, set up logging, dispatch, and map errors to
//! exit codes. The work itself lives in the library.

mod cli;
mod commands;
mod config;
mod evaluate;
mod live;
mod logging;
mod noise_command;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches};

/// Exit codes, documented in the README.
pub mod exit {
    /// Anything else (I/O errors, internal errors).
    pub const FAILURE: u8 = 1;
    /// Bad input: a malformed or inconsistent data or parameter file.
    pub const BAD_INPUT: u8 = 3;
    /// The data cannot support a calibration (too few poses, poor coverage, solver failure,
    /// implausible result), or a figure of Kalibr's imu.yaml (`noise --kalibr`).
    pub const NOT_POSSIBLE: u8 = 4;
    /// The serial device did not appear within the wait (`--wait-device`): a service should not
    /// be restarted for it.
    pub const DEVICE_MISSING: u8 = 5;
    /// Cancelled by a signal.
    pub const CANCELLED: u8 = 130;
}

fn main() -> ExitCode {
    let matches = cli::Cli::command().get_matches();
    let cli = match cli::Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    // The configuration file sets record's log level, so it is read before logging starts.
    let command = match (cli.command, matches.subcommand()) {
        (cli::Command::Record(a), Some((_, m))) => match config::resolve_record(*a, m) {
            Ok(a) => cli::Command::Record(Box::new(a)),
            Err(e) => {
                logging::init("info");
                tracing::error!("{e:#}");
                return ExitCode::from(commands::exit_code(&e));
            }
        },
        (c, _) => c,
    };
    let cli = cli::Cli { command };
    match &cli.command {
        cli::Command::Calibrate(a) => logging::init(if a.verbose { "info" } else { "warn" }),
        cli::Command::Record(a) => {
            logging::init(&a.log_level);
            tracing::debug!("settings: {}", config::describe_source(a));
        }
        _ => logging::init("info"),
    }
    // The one signal handler of the process: Ctrl-C, SIGTERM and SIGHUP only count a stop
    // request; the library decides what a request means at each moment.
    let shutdown = imu_dumper::shutdown::Shutdown::new();
    let handler = shutdown.clone();
    if let Err(e) = ctrlc::set_handler(move || handler.trigger()) {
        tracing::warn!("cannot install the signal handler: {e}");
    }
    match commands::run(cli, shutdown) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::from(commands::exit_code(&e))
        }
    }
}
