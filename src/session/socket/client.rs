//! The watcher's side of the watch socket: find the session, connect, read its messages.
//!
//! Errors say what to do: a socket of a group we are not in names the group to join, a
//! session speaking another protocol version names both versions, several sessions name them
//! all so that one can be chosen.

use std::io::{self, BufRead, BufReader};
use std::os::unix::fs::MetadataExt;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::place::{self, Found, Search};
use super::protocol::{Hello, Message, SCHEMA, VERSION};

/// Why no session could be followed.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error("no imu-dumper session is running (looked in {})", list(.searched))]
    NoSession { searched: Vec<PathBuf> },
    #[error("no session named {name} is running{}", running_list(.running))]
    NoSuchInstance { name: String, running: Vec<String> },
    #[error(
        "{} sessions are running ({}): name one (`imu-dumper watch {}`) or pass --socket",
        .0.len(),
        .0.join(", "),
        .0.first().map_or("NAME", String::as_str)
    )]
    Several(Vec<String>),
    #[error(
        "permission denied: {} is for {owner} and the members of group {group}; join the group \
         (`sudo usermod -aG {group} $USER`, then log in again) or run as root",
        path.display()
    )]
    PermissionDenied {
        path: PathBuf,
        owner: String,
        group: String,
    },
    #[error("no session is listening on {} ({why})", path.display())]
    NotListening { path: PathBuf, why: String },
    #[error(
        "{}: the session speaks watch protocol {theirs} (imu-dumper {tool}), this imu-dumper speaks \
         {ours}: watch it with the imu-dumper that records it (the same version), or update \
         this one",
        path.display()
    )]
    Version {
        path: PathBuf,
        theirs: String,
        ours: u32,
        tool: String,
    },
    #[error("{}: refused: {reason}", path.display())]
    Refused { path: PathBuf, reason: String },
    #[error("{}: line {line}: not a watch message ({why})", path.display())]
    Protocol {
        path: PathBuf,
        line: u64,
        why: String,
    },
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: io::Error },
}

fn list(p: &[PathBuf]) -> String {
    p.iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn running_list(r: &[String]) -> String {
    if r.is_empty() {
        String::new()
    } else {
        format!(" (running: {})", r.join(", "))
    }
}

/// Who may connect to `path`, for the permission error: owner and group names.
fn permission_error(path: &Path) -> WatchError {
    // The socket's own mode and group, else its folder's (which we could not enter).
    let meta = std::fs::metadata(path)
        .or_else(|_| std::fs::metadata(path.parent().unwrap_or(path)))
        .ok();
    let (owner, group) = match meta {
        Some(m) => (user_name(m.uid()), place::group_name(m.gid())),
        None => ("its owner".to_string(), "imu-dumper".to_string()),
    };
    WatchError::PermissionDenied {
        path: path.to_path_buf(),
        owner,
        group,
    }
}

fn user_name(uid: u32) -> String {
    place::name_in("/etc/passwd", uid).unwrap_or_else(|| format!("user {uid}"))
}

/// The socket of the session to follow: `instance` by name, else the only one running.
/// Folders whose socket nobody listens on (a session killed before it could remove it) are
/// skipped.
pub fn find(instance: Option<&str>, search: &Search) -> Result<PathBuf, WatchError> {
    let mut live_ones: Vec<&Found> = Vec::new();
    let mut denied: Vec<PathBuf> = search.denied.clone();
    for f in &search.found {
        match UnixStream::connect(&f.socket) {
            Ok(_) => live_ones.push(f),
            Err(e) if e.kind() == io::ErrorKind::PermissionDenied => {
                denied.push(f.socket.clone());
                live_ones.push(f);
            }
            Err(_) => {}
        }
    }
    let names = || live_ones.iter().map(|f| f.instance.clone()).collect();
    match instance {
        Some(name) => {
            if let Some(f) = live_ones.iter().find(|f| f.instance == name) {
                return Ok(f.socket.clone());
            }
            if let Some(d) = denied
                .iter()
                .find(|d| d.iter().any(|c| c.to_str() == Some(name)))
            {
                return Err(permission_error(d));
            }
            Err(WatchError::NoSuchInstance {
                name: name.to_string(),
                running: names(),
            })
        }
        None => match live_ones.as_slice() {
            [one] => Ok(one.socket.clone()),
            [] => match denied.first() {
                Some(d) => Err(permission_error(d)),
                None => Err(WatchError::NoSession {
                    searched: search.roots.clone(),
                }),
            },
            _ => Err(WatchError::Several(names())),
        },
    }
}

/// A connection to a session, past its hello.
pub struct Connection {
    path: PathBuf,
    reader: BufReader<UnixStream>,
    /// A line read in part before a timeout.
    pending: Vec<u8>,
    line_no: u64,
    pub hello: Hello,
    /// The hello as received, for `--json`.
    pub hello_line: String,
}

impl Connection {
    /// Connect to `path` and read the hello: a refusal, another protocol version or no
    /// session are errors.
    pub fn open(path: &Path) -> Result<Self, WatchError> {
        let stream = UnixStream::connect(path).map_err(|e| match e.kind() {
            io::ErrorKind::PermissionDenied => permission_error(path),
            io::ErrorKind::NotFound | io::ErrorKind::ConnectionRefused => {
                WatchError::NotListening {
                    path: path.to_path_buf(),
                    why: match e.kind() {
                        io::ErrorKind::NotFound => "no such socket".to_string(),
                        _ => "the session that made it has ended".to_string(),
                    },
                }
            }
            _ => WatchError::Io {
                path: path.to_path_buf(),
                error: e,
            },
        })?;
        // A session answers at once; one that says nothing for this long is not one.
        let io_err = |error| WatchError::Io {
            path: path.to_path_buf(),
            error,
        };
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .map_err(io_err)?;
        let mut reader = BufReader::new(stream);
        let mut first = String::new();
        reader
            .read_line(&mut first)
            .map_err(|error| WatchError::Io {
                path: path.to_path_buf(),
                error,
            })?;
        let bad = |why: String| WatchError::Protocol {
            path: path.to_path_buf(),
            line: 1,
            why,
        };
        let v: serde_json::Value = serde_json::from_str(&first).map_err(|e| bad(e.to_string()))?;
        match v["type"].as_str() {
            Some("refused") => {
                return Err(WatchError::Refused {
                    path: path.to_path_buf(),
                    reason: v["reason"]
                        .as_str()
                        .unwrap_or("no reason given")
                        .to_string(),
                })
            }
            Some("hello") => {}
            other => return Err(bad(format!("expected a hello, got {other:?}"))),
        }
        if v["schema"].as_str() != Some(SCHEMA) || v["version"].as_u64() != Some(VERSION.into()) {
            return Err(WatchError::Version {
                path: path.to_path_buf(),
                theirs: match (v["schema"].as_str(), &v["version"]) {
                    (Some(SCHEMA), n) => format!("version {n}"),
                    (s, n) => format!("{} version {n}", s.unwrap_or("(unnamed)")),
                },
                ours: VERSION,
                tool: v["tool_version"].as_str().unwrap_or("unknown").to_string(),
            });
        }
        let hello: Hello = serde_json::from_value(v).map_err(|e| bad(e.to_string()))?;
        // From here on the session may be quiet for long (a device that never comes).
        reader.get_ref().set_read_timeout(None).map_err(io_err)?;
        Ok(Self {
            path: path.to_path_buf(),
            reader,
            pending: Vec::new(),
            line_no: 1,
            hello,
            hello_line: first.trim_end().to_string(),
        })
    }

    /// Wake up after `timeout` without a message (`None`: wait as long as it takes).
    pub fn set_timeout(&self, timeout: Option<Duration>) -> Result<(), WatchError> {
        self.reader
            .get_ref()
            .set_read_timeout(timeout)
            .map_err(|error| WatchError::Io {
                path: self.path.clone(),
                error,
            })
    }

    /// The next message and its line as received; `Ok(None)` when the session closed the
    /// socket, [`Next::Quiet`] when the timeout passed.
    pub fn read(&mut self) -> Result<Next, WatchError> {
        match self.reader.read_until(b'\n', &mut self.pending) {
            Ok(_) if !self.pending.ends_with(b"\n") => return Ok(Next::Closed),
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) =>
            {
                // What was read of the line stays in `pending` for the next call.
                return Ok(Next::Quiet);
            }
            Err(e) if e.kind() == io::ErrorKind::ConnectionReset => return Ok(Next::Closed),
            Err(error) => {
                return Err(WatchError::Io {
                    path: self.path.clone(),
                    error,
                })
            }
        }
        self.line_no += 1;
        let line = String::from_utf8_lossy(&std::mem::take(&mut self.pending)).into_owned();
        let msg: Message = serde_json::from_str(&line).map_err(|e| WatchError::Protocol {
            path: self.path.clone(),
            line: self.line_no,
            why: e.to_string(),
        })?;
        Ok(Next::Message(Box::new(msg), line.trim_end().to_string()))
    }
}

/// What [`Connection::read`] read.
#[derive(Debug)]
pub enum Next {
    /// The message, and its line as received (for `--json`).
    Message(Box<Message>, String),
    /// The timeout passed without a whole message.
    Quiet,
    /// The session closed the socket.
    Closed,
}
