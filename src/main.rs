//! The `imu-dumper` binary: parse the command line, set up logging, install the signal handler,
//! dispatch to the commands in [`app`], and map errors to exit codes. The work itself lives in
//! the library.

mod app;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches};

use app::{args, config, logging};

fn main() -> ExitCode {
    let matches = args::Cli::command().get_matches();
    let cli = match args::Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    // The configuration file sets record's log level, so it is read before logging starts.
    let command = match (cli.command, matches.subcommand()) {
        (args::Command::Record(a), Some((_, m))) => match config::resolve_record(*a, m) {
            Ok(a) => args::Command::Record(Box::new(a)),
            Err(e) => {
                logging::init("info");
                tracing::error!("{e:#}");
                return ExitCode::from(app::exit_code(&e));
            }
        },
        (c, _) => c,
    };
    let cli = args::Cli { command };
    match &cli.command {
        args::Command::Calibrate(a) => logging::init(if a.verbose { "info" } else { "warn" }),
        args::Command::Record(a) => {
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
    match app::run(cli, shutdown) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::from(app::exit_code(&e))
        }
    }
}
