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
//!   recording a command reads, and the names of its outputs), [`logging`]. What a recording
//!   shows while it runs, its port lock and its watch socket are the library's
//!   (`imu_dumper::session`); [`watch`] (`watch`, `status`) reads that socket.
//!
//! A command module imports only `args` and helpers, never another command, and no module here
//! imports this one: what they share lives in a helper, so there is no circle of imports.

pub mod args;
pub mod calibrate;
pub mod config;
pub mod demo;
pub mod errors;
pub mod evaluate;
pub mod heading;
pub mod inputs;
pub mod install;
pub mod logging;
pub mod noise;
pub mod record;
pub mod simulate;
pub mod stream;
pub mod summary;
pub mod watch;
pub mod wire;

use anyhow::Result;

use imu_dumper::shutdown::Shutdown;

use args::{Cli, Command};
pub use errors::exit_code;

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
        Command::Demo(a) => demo::demo(&a, shutdown),
        Command::Watch(a) => watch::watch(&a, shutdown),
        Command::Status(a) => watch::status(&a),
        Command::Evaluate(a) => evaluate::evaluate(&a),
        Command::Noise(a) => noise::noise(&a),
        Command::CheckConfig(a) => config::check_config(&a),
        Command::UdevRule(a) => install::udev_rule(&a),
        Command::Completions(a) => install::completions(&a),
        Command::Man(a) => install::man_pages(&a),
    }
}
