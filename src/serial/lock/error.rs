//! Why a port could not be locked: [`LockError`], each variant naming the port, the folder or
//! the file and what to do, with the helpers its messages are built from (the port with what it
//! resolves to, the holder or the lack of a readable PID) and `io_err`, the short way for the
//! lock protocol to turn a file-system error into [`LockError::Io`].

use std::io;
use std::path::{Path, PathBuf};

use super::holder::{Holder, Stale};

fn holder_text(holder: &Option<Box<Holder>>) -> String {
    match holder {
        Some(h) => h.to_string(),
        None => "another process (its PID is not readable yet)".to_owned(),
    }
}

fn port_text(port: &Path, device: &Path) -> String {
    if port == device {
        port.display().to_string()
    } else {
        format!("{} (resolved: {})", port.display(), device.display())
    }
}

/// Why a port could not be locked, naming the port or the file and what to do.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another live process holds the device's lock.
    #[error(
        "serial port {} is busy: {} holds its lock file {}",
        port_text(.port, .device), holder_text(.holder), .lock_file.display()
    )]
    Busy {
        /// The port as given.
        port: PathBuf,
        /// The device it resolves to.
        device: PathBuf,
        /// The lock file.
        lock_file: PathBuf,
        /// Who holds it, when its PID could be read (boxed: errors stay small).
        holder: Option<Box<Holder>>,
    },
    /// The port's path does not resolve to anything (yet).
    #[error("cannot lock serial port {}: the path does not resolve ({source})", .port.display())]
    Unresolved {
        /// The port as given.
        port: PathBuf,
        /// What resolving said.
        source: io::Error,
    },
    /// The resolved path leaves no lock file name.
    #[error(
        "cannot lock serial port {}: {} is not a device path a lock file can be named after",
        .port.display(), .device.display()
    )]
    InvalidDevice {
        /// The port as given.
        port: PathBuf,
        /// What it resolved to.
        device: PathBuf,
    },
    /// The lock folder does not exist or is not a folder.
    #[error(
        "the lock folder {} does not exist (or is not a folder): create it, or choose the one \
         the other programs on this port use (--lock-dir, port.lock_dir)",
        .dir.display()
    )]
    NoLockDir {
        /// The folder.
        dir: PathBuf,
    },
    /// Lock files cannot be created in the lock folder.
    #[error(
        "cannot create lock files in {} ({source}): give this user write access to it (on some \
         systems: membership of the group `lock` or `uucp`), or, for the systemd service, \
         ReadWritePaths= it; or choose another folder that every program on the port uses \
         (--lock-dir, port.lock_dir)",
        .dir.display()
    )]
    LockDir {
        /// The folder.
        dir: PathBuf,
        /// What the system said.
        source: io::Error,
    },
    /// A stale lock file that this user may not replace (in a sticky folder such as
    /// `/run/lock`, only its owner and root may).
    #[error(
        "the lock file {} is stale ({why}) but belongs to another user, and this one may not \
         replace it ({source}): remove it (`sudo rm {}`) and start again",
        .lock_file.display(), .lock_file.display()
    )]
    StaleNotReplaceable {
        /// The lock file.
        lock_file: PathBuf,
        /// Why it is stale.
        why: Stale,
        /// What the system said.
        source: io::Error,
    },
    /// Something other than a regular file is at the lock name.
    #[error(
        "{} is not a lock file ({what}): remove it if no program is using the port",
        .lock_file.display()
    )]
    NotALockFile {
        /// The path.
        lock_file: PathBuf,
        /// What it is instead.
        what: String,
    },
    /// Any other file-system error on the lock file.
    #[error("lock file {}: {action}: {source}", .lock_file.display())]
    Io {
        /// The lock file (or its temporary file).
        lock_file: PathBuf,
        /// What was being done.
        action: &'static str,
        /// What the system said.
        source: io::Error,
    },
}

pub(super) fn io_err<'a>(
    lock_file: &'a Path,
    action: &'static str,
) -> impl FnOnce(io::Error) -> LockError + 'a {
    move |source| LockError::Io {
        lock_file: lock_file.to_path_buf(),
        action,
        source,
    }
}
