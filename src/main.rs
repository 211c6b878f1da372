//! The `imu-dumper` binary: parse the command line, set up logging, dispatch, and map errors to
//! exit codes. The work itself lives in the library.

mod cli;
mod commands;
mod live;

use std::process::ExitCode;

use clap::Parser;

/// Exit codes, documented in the README.
pub mod exit {
    /// Anything else (I/O errors, internal errors).
    pub const FAILURE: u8 = 1;
    /// Bad input: a malformed or inconsistent data or parameter file.
    pub const BAD_INPUT: u8 = 3;
    /// The data cannot support a calibration (too few poses, poor coverage, solver failure,
    /// implausible result).
    pub const NOT_POSSIBLE: u8 = 4;
    /// Cancelled by a signal.
    pub const CANCELLED: u8 = 130;
}

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    let verbose = match &cli.command {
        cli::Command::Calibrate(a) => a.verbose,
        _ => true,
    };
    init_logging(verbose);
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

/// Logs go to stderr; `RUST_LOG` overrides the level.
fn init_logging(verbose: bool) {
    use tracing_subscriber::EnvFilter;
    let default = if verbose { "info" } else { "warn" };
    let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default));
    use std::io::IsTerminal;
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none())
        .with_target(false)
        .without_time()
        .init();
}
