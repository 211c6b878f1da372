//! The watch socket: every recording session publishes its state on a Unix socket (never a
//! network port), and `imu-dumper watch` and `status` read it.
//!
//! - [`protocol`]: the messages, one JSON object per line, with the protocol's version.
//! - [`publisher`]: the session's side: a listener and a thread per watcher; the recorder
//!   never waits for a watcher.
//! - [`place`]: where the sockets live (the service's runtime directory, the user's runtime
//!   folder) and how they are found.
//! - [`client`]: the watcher's side: find, connect, read, and the errors that say what to do.
//!
//! `protocol` and `place` use nothing of the others; `publisher` and `client` use `protocol`,
//! `client` also `place`.

pub mod client;
pub mod place;
pub mod protocol;
pub mod publisher;

pub use client::{Connection, Next, WatchError};
pub use protocol::{End, Hello, Line, Message, SCHEMA, VERSION};
pub use publisher::{Publisher, MAX_WATCHERS};

use std::io;
use std::path::{Path, PathBuf};

/// Why a session has no watch socket.
#[derive(Debug, thiserror::Error)]
#[error("{}: {error}", path.display())]
pub struct PublishError {
    pub path: PathBuf,
    pub error: io::Error,
}

/// Publish the session on `port` in its folder ([`place::session_folder`]), as `name` or the
/// folder's name; when a live session already has that name, as `<name>-<pid>`.
pub fn publish(
    port: &Path,
    name: Option<&str>,
    started_unix_s: u64,
) -> Result<Publisher, PublishError> {
    let (mut dir, mut instance) = place::session_folder(port);
    if let Some(n) = name {
        dir = place::user_root().join(n);
        instance = n.to_string();
    }
    for attempt in 0..2 {
        if attempt == 1 {
            instance = format!("{instance}-{}", std::process::id());
            dir = place::user_root().join(&instance);
        }
        let err = |error| PublishError {
            path: dir.clone(),
            error,
        };
        place::prepare(&dir).map_err(err)?;
        let path = dir.join(place::SOCKET);
        let hello = Hello::new(&instance, &port.display().to_string(), started_unix_s);
        match Publisher::bind(&path, hello) {
            Ok(p) => return Ok(p),
            Err(e) if e.kind() == io::ErrorKind::AddrInUse && attempt == 0 => continue,
            Err(error) => return Err(PublishError { path, error }),
        }
    }
    Err(PublishError {
        path: dir,
        error: io::Error::from(io::ErrorKind::AddrInUse),
    })
}
