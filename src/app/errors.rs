//! The exit codes and the binary's own error types that choose one.
//!
//! These live apart from the commands that raise them so that `exit_code` (in the dispatcher)
//! and every command can name them without the commands importing one another. The library's
//! errors that choose an exit code (`CalibError`, `FormatError`, `KalibrRefused`) stay in the
//! library.

use std::path::PathBuf;

use imu_dumper::serial::lock::{Holder, LockError};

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

/// The device did not appear within the wait ([`exit::DEVICE_MISSING`], 69: not worth
/// restarting for).
#[derive(Debug, thiserror::Error)]
#[error("{path}: no device after {waited_s:.0} s ({last})")]
pub struct DeviceMissing {
    pub path: String,
    pub waited_s: f64,
    pub last: String,
}

/// The device is locked by another live process ([`exit::PORT_BUSY`], 75): the library's
/// [`LockError::Busy`], and what to do about it.
#[derive(Debug, thiserror::Error)]
#[error(
    "{error}. Not recording: two readers of one port each get part of its bytes, which would \
     corrupt both recordings. {}",
    advice(.error)
)]
pub struct PortBusy {
    /// Always a [`LockError::Busy`] (see [`PortBusy::from_lock`]).
    pub error: LockError,
}

impl PortBusy {
    /// `Ok(PortBusy)` for a busy port, the error unchanged otherwise.
    pub fn from_lock(error: LockError) -> Result<PortBusy, LockError> {
        match error {
            LockError::Busy { .. } => Ok(PortBusy { error }),
            other => Err(other),
        }
    }
}

/// A session's lock error as an `anyhow` error: [`PortBusy`] (exit 75) when busy.
pub fn lock_failed(error: LockError) -> anyhow::Error {
    match PortBusy::from_lock(error) {
        Ok(busy) => busy.into(),
        Err(other) => other.into(),
    }
}

/// What to do, as far as the holder is known.
fn advice(error: &LockError) -> String {
    const AGAIN: &str = "then start again";
    let holder = match error {
        LockError::Busy { holder, .. } => holder.as_deref(),
        _ => None,
    };
    match holder {
        Some(Holder {
            unit: Some(unit), ..
        }) => format!(
            "It is the system service {unit}: `sudo systemctl stop {unit}` (or let its session \
             end), {AGAIN}."
        ),
        Some(Holder {
            pid,
            program: Some(program),
            ..
        }) if program == "imu-dumper" => format!(
            "It is another imu-dumper recording: stop it (Ctrl-C where it runs, or `kill {pid}`), \
             {AGAIN}."
        ),
        Some(Holder {
            pid,
            program: Some(program),
            ..
        }) => format!("Quit {program} (PID {pid}), which has the port, {AGAIN}."),
        Some(Holder { pid, .. }) => format!(
            "Stop PID {pid} first: the service (`sudo systemctl stop imu-dumper`, or \
             imu-dumper@NAME for an instance), another `imu-dumper record`, or a serial monitor \
             (minicom, picocom, screen); {AGAIN}."
        ),
        None => format!(
            "Stop the other program first: the service (`sudo systemctl stop imu-dumper`), \
             another `imu-dumper record`, or a serial monitor (minicom, picocom, screen); \
             {AGAIN}. A lock file left by a process that has ended is taken over by itself."
        ),
    }
}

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
