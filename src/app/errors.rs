//! The exit codes and the binary's own error types that choose one.
//!
//! These live apart from the commands that raise them so that `exit_code` (in the dispatcher)
//! and every command can name them without the commands importing one another. The library's
//! errors that choose an exit code (`CalibError`, `FormatError`, `KalibrRefused`, `PortError`,
//! `WatchError`) stay in the library; [`exit_code`] maps them all.

use std::path::PathBuf;

use imu_dumper::calib::CalibError;
use imu_dumper::io::bag::BagError;
use imu_dumper::io::dumper::LayoutProblem;
use imu_dumper::io::FormatError;
use imu_dumper::noise::figures::KalibrRefused;
use imu_dumper::recorder::{RecordError, SaveError};
use imu_dumper::serial::ports::UdevRuleError;
use imu_dumper::session::port::PortError;
use imu_dumper::session::socket::WatchError;

/// Exit codes, documented in docs/options-and-formats.md.
///
/// Ours are in the BSD sysexits range (64-78, `sysexits.h`), which systemd names in the journal
/// (`status=65/DATAERR`); the LSB init-script meanings it gives 2-7 (`status=4/NOPERMISSION`)
/// would be wrong for us. 2 stays clap's usage error (an unknown option, a value that does not
/// parse), which the binary does not choose.
pub mod exit {
    /// Anything else (I/O errors, internal errors). The service restarts for it.
    pub const FAILURE: u8 = 1;
    /// EX_USAGE: an option value that parses but cannot be used (out of range, inconsistent with
    /// another option, a port `udev-rule` cannot name). Running again unchanged cannot help.
    pub const USAGE: u8 = 64;
    /// EX_DATAERR: a malformed or inconsistent data or parameter file (a sample file that does
    /// not parse, unsorted timestamps, a damaged gzip file, a parameter file without the IMU-TK
    /// layout). The message names the file and the line.
    pub const DATA_ERR: u8 = 65;
    /// EX_DATAERR as well ("the input data was incorrect in some way"): the data cannot support a
    /// calibration (too few poses, poor coverage, solver failure, implausible result), or a
    /// figure of Kalibr's imu.yaml (`noise --kalibr`). The same code as [`DATA_ERR`]: a retry
    /// with the same data cannot help either way, and the message says which it is and what to
    /// record differently.
    pub const NOT_POSSIBLE: u8 = DATA_ERR;
    /// EX_UNAVAILABLE: the serial device did not appear within the wait (`--wait-device`). A
    /// service should not be restarted for it: the device is missing, not busy.
    pub const DEVICE_MISSING: u8 = 69;
    /// EX_CANTCREAT: the recording could not be written where it was asked to go (a storage
    /// fault that did not clear in time, or a second stop request while retrying): every sample
    /// is in the fallback folder instead. Not worth a restart: the files want moving first.
    pub const WRITTEN_TO_FALLBACK: u8 = 73;
    /// EX_IOERR: not even the fallback folder could be written, so samples are lost (the message
    /// says how many, and what the journal still holds).
    pub const SAMPLES_LOST: u8 = 74;
    /// EX_TEMPFAIL: the serial device is locked by another live process (another recorder, the
    /// service, a serial monitor). Worth a later restart, since the other one may end: the only
    /// code of ours besides [`FAILURE`] that the service restarts for.
    pub const PORT_BUSY: u8 = 75;
    /// EX_UNAVAILABLE for `watch` and `status`: no session is running (or none of the name
    /// given). The same code as [`DEVICE_MISSING`]: what was asked for is not there.
    pub const UNAVAILABLE: u8 = DEVICE_MISSING;
    /// EX_PROTOCOL: `watch` met a session that speaks another version of the watch protocol
    /// (or something that is not one).
    pub const PROTOCOL: u8 = 76;
    /// EX_NOPERM: `watch` may not connect to the session's socket (a group to join).
    pub const NO_PERMISSION: u8 = 77;
    /// EX_CONFIG: the configuration file of `record` cannot be read or used (not TOML, an
    /// unknown key, a wrong type, a value out of range, an explicitly named file that does not
    /// exist), from `record` and from `check-config`.
    pub const CONFIG: u8 = 78;
    /// Cancelled by a signal (128 + SIGINT, as a shell reports it).
    pub const CANCELLED: u8 = 130;
}

/// An option value that cannot be used ([`exit::USAGE`], 64).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InvalidOption(pub String);

/// A failed calibration after a kept recording ([`exit::NOT_POSSIBLE`], 65).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CalibFailed(pub String);

/// A configuration of `record` that cannot be used; the `config` module raises it. A file that
/// cannot be read or used is [`exit::CONFIG`] (78); settings that the command line gets wrong
/// by itself ([`ConfigError::Options`]) are an option error, [`exit::USAGE`] (64), whatever the
/// file says.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file cannot be read (an explicitly named file that does not exist included).
    #[error("cannot read the configuration file {}: {error}", path.display())]
    Read {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Not TOML, an unknown key, a wrong type or a value that does not parse.
    #[error("configuration file {}{}: {message}", path.display(), at(*position))]
    Parse {
        path: PathBuf,
        /// 1-based line and column, when toml knows where.
        position: Option<(usize, usize)>,
        message: String,
    },
    /// The command line (and environment) with the built-in defaults is already inconsistent or
    /// out of range: an option is at fault, not the file.
    #[error("invalid settings (command line, then built-in defaults): {message}")]
    Options { message: String },
    /// The settings with the file merged in are inconsistent or out of range, and the command
    /// line alone is not: the file is at fault (by itself, or with the command line).
    #[error(
        "invalid settings (command line, then {}, then built-in defaults): {message}",
        file.display()
    )]
    Invalid {
        /// The file merged in.
        file: PathBuf,
        message: String,
    },
}

fn at(position: Option<(usize, usize)>) -> String {
    position.map_or(String::new(), |(l, c)| format!(", line {l}, column {c}"))
}

/// `watch` or `waiting` stopped by Ctrl-C ([`exit::CANCELLED`]).
#[derive(Debug, thiserror::Error)]
#[error("interrupted")]
pub struct Interrupted;

/// The session closed its socket without saying how it ended ([`exit::FAILURE`]).
#[derive(Debug, thiserror::Error)]
#[error(
    "session {instance} (PID {pid}) ended without a summary: its recorder was killed or crashed \
     (the crash journal keeps its samples; see its log: `journalctl -u imu-dumper@{instance}` for \
     a service)"
)]
pub struct SessionLost {
    pub instance: String,
    pub pid: u32,
}

/// What an exit status of `record` means, in a few words (for `watch`).
pub fn meaning(code: u8) -> &'static str {
    match code {
        0 => "a complete session",
        exit::FAILURE => "failed",
        exit::USAGE => "an option that cannot be used",
        exit::DATA_ERR => "the recording cannot support a calibration, or bad input",
        exit::DEVICE_MISSING => "the device never appeared",
        exit::WRITTEN_TO_FALLBACK => "the recording went to the fallback folder",
        exit::SAMPLES_LOST => "samples were lost: the storage failed",
        exit::PORT_BUSY => "the port was busy",
        exit::CONFIG => "a bad configuration file",
        exit::CANCELLED => "cancelled",
        _ => "see docs/options-and-formats.md",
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
        if let Some(p) = cause.downcast_ref::<PortError>() {
            match p {
                PortError::Missing(_) => return exit::DEVICE_MISSING,
                PortError::Busy(_) => return exit::PORT_BUSY,
                _ => {}
            }
        }
        if cause.downcast_ref::<Interrupted>().is_some() {
            return exit::CANCELLED;
        }
        if let Some(w) = cause.downcast_ref::<WatchError>() {
            return match w {
                WatchError::NoSession { .. }
                | WatchError::NoSuchInstance { .. }
                | WatchError::NotListening { .. } => exit::UNAVAILABLE,
                WatchError::Several(_) => exit::USAGE,
                WatchError::PermissionDenied { .. } => exit::NO_PERMISSION,
                WatchError::Version { .. } | WatchError::Protocol { .. } => exit::PROTOCOL,
                WatchError::Refused { .. } => exit::PORT_BUSY,
                WatchError::Io { .. } => exit::FAILURE,
            };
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
                FormatError::Bag(b) => bag_exit(b),
                _ => exit::DATA_ERR,
            };
        }
        if let Some(b) = cause.downcast_ref::<BagError>() {
            return bag_exit(b);
        }
    }
    exit::FAILURE
}

/// A bag that cannot be opened or read fails (1); when the bag is fine and `--topic` is to
/// change, the options are wrong (64); anything else in it (compressed data that does not
/// decompress included) is a data error (65).
fn bag_exit(b: &BagError) -> u8 {
    match b {
        BagError::Io { source, .. } if source.kind() != std::io::ErrorKind::InvalidData => {
            exit::FAILURE
        }
        BagError::SeveralImuTopics { .. }
        | BagError::NoSuchTopic { .. }
        | BagError::WrongType { .. } => exit::USAGE,
        _ => exit::DATA_ERR,
    }
}
