//! Opening a serial port: [`open_port`] with a [`READ_TIMEOUT`] read timeout and shared (not
//! exclusive) access, and [`SerialError`], why a port could not be opened, naming the port and
//! what to do about it.
//!
//! Invariants: the read timeout is never the crate's 0 ms default (which turns every read into a
//! busy spin); a port is opened in raw mode, with a shared `flock` and no `TIOCEXCL` on Unix (see
//! "Shared access" in the [`serial`](super) module doc); every error names the port.

use std::io;
use std::path::Path;
use std::path::PathBuf;
use std::time::Duration;

use super::settings::PortSettings;

/// Read timeout of every port [`open_port`] opens: how long a read waits for the first byte
/// before it returns `TimedOut`, and so the longest the reader thread goes without looking at
/// its stop flag. Bytes are returned as soon as they arrive, whatever the timeout.
pub const READ_TIMEOUT: Duration = Duration::from_millis(50);

/// Why a serial port could not be opened, naming the port and what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum SerialError {
    /// Nothing at that path.
    #[error(
        "serial port {} does not exist: check the path and the cable; \
         `imu-dumper ports` lists the serial ports of this machine",
        .port.display()
    )]
    NotFound {
        /// The path as given.
        port: PathBuf,
    },
    /// The path exists but the device behind it is gone or not ready (ENXIO, ENODEV, EIO).
    #[error(
        "serial port {} is not available ({detail}): check that the device is plugged in and \
         powered; `imu-dumper ports` lists the serial ports of this machine",
        .port.display()
    )]
    Unavailable {
        /// The path as given.
        port: PathBuf,
        /// What the system said.
        detail: String,
    },
    /// No permission to open the device node.
    #[error(
        "permission denied opening serial port {}: add your user to the dialout group \
         (`sudo usermod -aG dialout $USER`, then log out and in again), or give the service \
         `SupplementaryGroups=dialout`",
        .port.display()
    )]
    PermissionDenied {
        /// The path as given.
        port: PathBuf,
    },
    /// Another program holds the port exclusively.
    #[error(
        "serial port {} is in use by another program: close it (serial monitor, ModemManager; \
         `fuser -v {}` names it) and try again",
        .port.display(), .port.display()
    )]
    Busy {
        /// The path as given.
        port: PathBuf,
    },
    /// The port refused the settings.
    #[error(
        "serial port {} does not accept the settings ({detail}): choose a baud rate, data bits, \
         parity and stop bits the device supports",
        .port.display()
    )]
    InvalidSettings {
        /// The path as given.
        port: PathBuf,
        /// What was wrong.
        detail: String,
    },
    /// The serial library takes UTF-8 paths only.
    #[error(
        "serial port path {} is not valid UTF-8: use a path without such characters \
         (a udev symlink, for example)",
        .port.display()
    )]
    NonUtf8Path {
        /// The path as given.
        port: PathBuf,
    },
    /// Anything else that went wrong while opening.
    #[error("cannot open serial port {}: {source}", .port.display())]
    Open {
        /// The path as given.
        port: PathBuf,
        /// What the serial library said.
        source: serialport::Error,
    },
}

impl SerialError {
    /// The port the error is about.
    pub fn port(&self) -> &Path {
        match self {
            Self::NotFound { port }
            | Self::Unavailable { port, .. }
            | Self::PermissionDenied { port }
            | Self::Busy { port }
            | Self::InvalidSettings { port, .. }
            | Self::NonUtf8Path { port }
            | Self::Open { port, .. } => port,
        }
    }

    /// The closest `std::io` error kind, for callers that carry this error as an `io::Error`
    /// (the reader's reopen does).
    pub fn io_kind(&self) -> io::ErrorKind {
        match self {
            Self::NotFound { .. } => io::ErrorKind::NotFound,
            Self::Unavailable { .. } => io::ErrorKind::NotConnected,
            Self::PermissionDenied { .. } => io::ErrorKind::PermissionDenied,
            Self::Busy { .. } => io::ErrorKind::ResourceBusy,
            Self::InvalidSettings { .. } | Self::NonUtf8Path { .. } => io::ErrorKind::InvalidInput,
            Self::Open { source, .. } => match source.kind() {
                serialport::ErrorKind::Io(kind) => kind,
                _ => io::ErrorKind::Other,
            },
        }
    }

    /// Classifies what `serialport` said when opening `port`. The crate keeps only an error kind
    /// and the system's message (no errno), so ENXIO/ENODEV/EIO are recognised by that message.
    fn from_open(port: &Path, source: serialport::Error) -> Self {
        let port = port.to_path_buf();
        match source.kind() {
            serialport::ErrorKind::NoDevice => Self::Busy { port },
            serialport::ErrorKind::InvalidInput => Self::InvalidSettings {
                port,
                detail: source.description,
            },
            serialport::ErrorKind::Io(io::ErrorKind::NotFound) => Self::NotFound { port },
            serialport::ErrorKind::Io(io::ErrorKind::PermissionDenied) => {
                Self::PermissionDenied { port }
            }
            serialport::ErrorKind::Unknown if is_gone_message(&source.description) => {
                Self::Unavailable {
                    port,
                    detail: source.description,
                }
            }
            _ => Self::Open { port, source },
        }
    }
}

/// Whether a system message is ENXIO's, ENODEV's or EIO's (strerror text, as nix reports it).
fn is_gone_message(message: &str) -> bool {
    let m = message.to_ascii_lowercase();
    m.contains("no such device") || m.contains("i/o error") || m.contains("input/output error")
}

/// Opens `settings.path` with the settings and a [`READ_TIMEOUT`] read timeout.
///
/// The port is opened in raw mode (every byte passes unchanged) and **not exclusively**: on Unix
/// it takes a shared `flock` and no `TIOCEXCL`, so the same path can be opened again while this
/// port is open (a test may open a pty twice; a reopen after a replug never trips over the old
/// descriptor). Nothing else should read the port meanwhile; see the module docs.
///
/// # Errors
///
/// [`SerialError`] naming the port and what to do: missing path, no permission (dialout
/// group), held by another program, settings the port refuses, baud rate 0.
pub fn open_port(settings: &PortSettings) -> Result<Box<dyn serialport::SerialPort>, SerialError> {
    let port = &settings.path;
    let Some(name) = port.to_str() else {
        return Err(SerialError::NonUtf8Path { port: port.clone() });
    };
    if settings.baud == 0 {
        return Err(SerialError::InvalidSettings {
            port: port.clone(),
            detail: "baud rate 0 hangs the line up".to_owned(),
        });
    }
    let builder = serialport::new(name, settings.baud)
        .data_bits(settings.data_bits.into())
        .parity(settings.parity.into())
        .stop_bits(settings.stop_bits.into())
        .flow_control(settings.flow_control.into())
        .timeout(READ_TIMEOUT);
    #[cfg(unix)]
    let builder = builder.exclusive(false);
    builder
        .open()
        .map_err(|source| SerialError::from_open(port, source))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opening_a_missing_port_names_it_and_points_at_the_port_list() {
        let settings = PortSettings::new("/dev/imu-dumper-test-no-such-port");
        match open_port(&settings) {
            Err(e @ SerialError::NotFound { .. }) => {
                let m = e.to_string();
                assert!(m.contains("/dev/imu-dumper-test-no-such-port"), "{m}");
                assert!(m.contains("imu-dumper ports"), "{m}");
                assert_eq!(e.io_kind(), io::ErrorKind::NotFound);
                assert_eq!(e.port(), settings.path);
            }
            Err(e) => panic!("expected NotFound, got {e:?}"),
            Ok(_) => panic!("opened a port that does not exist"),
        }
    }

    #[test]
    fn opening_a_regular_file_is_an_error_not_a_panic() -> std::io::Result<()> {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("not-a-tty");
        std::fs::write(&path, b"x")?;
        match open_port(&PortSettings::new(&path)) {
            Err(e) => assert!(e.to_string().contains("not-a-tty"), "{e}"),
            Ok(_) => panic!("a regular file opened as a serial port"),
        }
        Ok(())
    }

    #[test]
    fn baud_zero_is_refused() {
        let settings = PortSettings {
            baud: 0,
            ..PortSettings::new("/dev/ttyUSB0")
        };
        match open_port(&settings) {
            Err(SerialError::InvalidSettings { detail, .. }) => {
                assert!(detail.contains("baud rate 0"))
            }
            other => panic!("expected InvalidSettings, got {:?}", other.map(|_| ())),
        }
    }

    #[test]
    fn open_errors_map_to_advice() {
        let port = Path::new("/dev/ttyUSB3");
        let denied = SerialError::from_open(
            port,
            serialport::Error::new(
                serialport::ErrorKind::Io(io::ErrorKind::PermissionDenied),
                "Permission denied",
            ),
        );
        assert!(matches!(denied, SerialError::PermissionDenied { .. }));
        let m = denied.to_string();
        assert!(m.contains("/dev/ttyUSB3") && m.contains("dialout"), "{m}");

        let busy = SerialError::from_open(
            port,
            serialport::Error::new(
                serialport::ErrorKind::NoDevice,
                "Unable to acquire shared lock on serial port",
            ),
        );
        assert!(matches!(busy, SerialError::Busy { .. }));
        assert!(busy.to_string().contains("in use by another program"));
        assert_eq!(busy.io_kind(), io::ErrorKind::ResourceBusy);

        let gone = SerialError::from_open(
            port,
            serialport::Error::new(serialport::ErrorKind::Unknown, "No such device or address"),
        );
        assert!(matches!(gone, SerialError::Unavailable { .. }));
        assert!(gone.to_string().contains("plugged in"));

        let settings = SerialError::from_open(
            port,
            serialport::Error::new(serialport::ErrorKind::InvalidInput, "bad baud"),
        );
        assert!(matches!(settings, SerialError::InvalidSettings { .. }));

        let other = SerialError::from_open(
            port,
            serialport::Error::new(serialport::ErrorKind::Unknown, "Settings did not apply"),
        );
        assert!(matches!(other, SerialError::Open { .. }));
        assert!(other.to_string().contains("Settings did not apply"));
    }
}
