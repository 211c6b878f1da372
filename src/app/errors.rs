//! The exit codes and the binary's own error types that choose one.
//!
//! These live apart from the commands that raise them so that `exit_code` (in the dispatcher)
//! and every command can name them without the commands importing one another. The library's
//! errors that choose an exit code (`CalibError`, `FormatError`, `KalibrRefused`) stay in the
//! library.

use std::path::{Path, PathBuf};

use imu_dumper::serial::lock::{Holder, LockError};

/// Exit codes, documented in docs/options-and-formats.md.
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
    /// The serial device is locked by another live process (another recorder, the service, a
    /// serial monitor): worth a later restart, since the other one may end.
    pub const PORT_BUSY: u8 = 6;
    /// The recording could not be written where it was asked to go (a storage fault that did
    /// not clear in time, or a second stop request while retrying): every sample is in the
    /// fallback folder instead. Not worth a restart: the files want moving first.
    pub const WRITTEN_TO_FALLBACK: u8 = 7;
    /// Not even the fallback folder could be written: samples are lost (the message says how
    /// many, and what the journal still holds).
    pub const SAMPLES_LOST: u8 = 8;
    /// Cancelled by a signal.
    pub const CANCELLED: u8 = 130;
}

/// An option value that cannot be used (exit code 3, like other bad input).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InvalidOption(pub String);

/// A failed calibration after a kept recording (exit code 4).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct CalibFailed(pub String);

/// The device did not appear within the wait (exit code 5: not worth restarting for).
#[derive(Debug, thiserror::Error)]
#[error("{path}: no device after {waited_s:.0} s ({last})")]
pub struct DeviceMissing {
    pub path: String,
    pub waited_s: f64,
    pub last: String,
}

/// The device is locked by another live process (exit code 6): the library's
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

/// A session's lock error as an `anyhow` error: [`PortBusy`] (exit 6) when busy.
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

/// A configuration of `record` that cannot be used (exit code 3); the `config` module raises
/// it.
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
    /// The merged settings are inconsistent or out of range.
    #[error("invalid settings ({}): {message}", origin(file.as_deref()))]
    Invalid {
        /// The file merged in, if any.
        file: Option<PathBuf>,
        message: String,
    },
}

fn at(position: Option<(usize, usize)>) -> String {
    position.map_or(String::new(), |(l, c)| format!(", line {l}, column {c}"))
}

fn origin(file: Option<&Path>) -> String {
    match file {
        Some(p) => format!("command line, then {}, then built-in defaults", p.display()),
        None => "command line, then built-in defaults".to_owned(),
    }
}
