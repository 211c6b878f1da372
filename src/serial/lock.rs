//! The session lock of a serial device: one recorder per device, in the UUCP lock-file
//! convention that minicom, picocom and screen follow, so that they and other `imu-dumper`
//! instances stay off a port that is being recorded (two readers of one tty each get part of the
//! bytes, and both recordings are silently corrupt).
//!
//! # What it owns
//!
//! A [`PortLock`] owns the lock file `<lock dir>/LCK..<name>` of one device from
//! [`PortLock::acquire`] until it is released ([`PortLock::release`], or dropped): it is the only
//! code that creates, replaces or removes lock files, and it never touches the device itself
//! (the port is opened elsewhere, with the `serialport` crate's own shared `flock` on the
//! device, which an exclusive `flock` on the device through another descriptor of the same
//! process would conflict with).
//!
//! # Naming
//!
//! The lock is on the real device: the port's path with every symlink resolved
//! (`std::fs::canonicalize`), so `/dev/imu0`, `/dev/serial/by-id/usb-...` and `/dev/ttyUSB0` are
//! one lock. `<name>` is that path without its leading `/dev/` and with every further `/`
//! replaced by `_`, the rule of picocom (and of ser2net/gensio): `/dev/ttyUSB0` ->
//! `LCK..ttyUSB0`, `/dev/pts/3` -> `LCK..pts_3` ([`lock_file_name`]). A device outside `/dev`
//! loses only its leading `/`. The folder is [`DEFAULT_LOCK_DIR`], or [`FALLBACK_LOCK_DIR`] where
//! that does not exist ([`default_lock_dir`]), unless the caller names another.
//!
//! # Content
//!
//! The HDB UUCP format: the PID of the holder in ASCII as `printf("%10d\n")` (11 bytes,
//! [`hdb_content`]). Reading accepts any decimal PID with surrounding white space (picocom writes
//! `%04d\n`) and the old 4-byte binary PID ([`parse_hdb`]).
//!
//! # Taking the lock, and the races
//!
//! - The file is never visible without its PID: a temporary file `LTMP.<pid>.<n>` in the lock
//!   folder gets the PID (mode 0644 whatever the umask, so that every tool can read it) and an
//!   exclusive `flock`, and is then published under the lock name with `link()`, which fails
//!   when the name exists. Of two instances creating the lock at once, exactly one link
//!   succeeds.
//! - For the whole session the holder keeps that exclusive `flock` on the lock file (not on the
//!   device). So an `imu-dumper` that finds the file and cannot get the `flock` knows a live
//!   instance holds it, whatever the file says.
//! - A file that is there is judged only by whoever holds its `flock`, after checking that the
//!   name still refers to the inode it locked (a lock released or replaced meanwhile is looked
//!   at again). A stale one is replaced with `rename()` of a new temporary file over it, still
//!   holding the old file's `flock`: there is never a moment without a lock file, and of two
//!   instances finding the same stale lock only the one holding its `flock` can replace it; the
//!   other then finds the winner's file, with the winner's live PID.
//! - Release removes the name while still holding the `flock`, then closes the file; a file at
//!   the name that is no longer this lock's inode is left alone.
//!
//! Tools that do not `flock` (minicom, picocom) may still race with a takeover of a stale lock
//! (they read, unlink and create without any lock): that is the convention's own limit, and it
//! only matters when both start within the same instant on a stale file.
//!
//! # Stale locks
//!
//! A lock file nobody `flock`s is stale when its PID does not run (`kill(pid, 0)` fails with
//! `ESRCH`; `EPERM` means it runs under another user), when it is this process's own PID (this
//! process writes no lock it does not hold: a leftover of an earlier process with the same PID,
//! e.g. in a container), or when it holds no valid PID and was last written at least
//! [`GARBAGE_GRACE`] ago (younger, it may be a tool between creating the file and writing its
//! PID). A live PID means busy, whoever it is: the convention cannot tell a reused PID from the
//! holder. `kill(pid, 0)` is used rather than `/proc/<pid>`, which `ProtectProc=invisible` (the
//! service's sandbox) hides for other users' processes, which would make a live minicom look
//! dead.
//!
//! # Invariants
//!
//! - A [`PortLock`] exists only while this process holds the `flock` on the file at its name.
//! - Nothing here panics on what a user, another program or a device controls; every error
//!   names the port or the file.
//! - `kill` is never called with a PID <= 0 (which would address process groups).
//! - [`PortLock::acquire`] gives up within about [`SETTLE_TIMEOUT`] (plus the file system's own
//!   latency): a busy port is reported, never waited for.

use std::ffi::OsString;
use std::fmt;
use std::fs::{self, File, OpenOptions, TryLockError};
use std::io::{self, Read, Write};
use std::os::unix::ffi::{OsStrExt, OsStringExt};
use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant, SystemTime};

use nix::errno::Errno;
use nix::sys::signal::kill;
use nix::unistd::Pid;

/// The lock folder of the Filesystem Hierarchy Standard 3.0, where minicom, picocom and screen
/// look.
pub const DEFAULT_LOCK_DIR: &str = "/run/lock";
/// The older name, used where [`DEFAULT_LOCK_DIR`] does not exist.
pub const FALLBACK_LOCK_DIR: &str = "/var/lock";
/// The prefix of every UUCP lock file name.
pub const LOCK_PREFIX: &str = "LCK..";
/// The prefix of the temporary files a lock is built in before it is published.
const TEMP_PREFIX: &str = "LTMP.";
/// How long a lock file without a valid PID is given to get one before it counts as stale.
pub const GARBAGE_GRACE: Duration = Duration::from_secs(1);
/// How long [`PortLock::acquire`] waits for a lock in flux (being written, taken over or
/// released by someone else) to settle before it reports the port busy.
pub const SETTLE_TIMEOUT: Duration = Duration::from_secs(2);
/// Pause between two looks at a lock in flux.
const RETRY_PAUSE: Duration = Duration::from_millis(25);
/// Longest content read from a lock file (a PID is 11 bytes).
const MAX_CONTENT: u64 = 64;

/// [`DEFAULT_LOCK_DIR`] when it is a folder, else [`FALLBACK_LOCK_DIR`].
pub fn default_lock_dir() -> PathBuf {
    let run = Path::new(DEFAULT_LOCK_DIR);
    if run.is_dir() {
        run.to_path_buf()
    } else {
        PathBuf::from(FALLBACK_LOCK_DIR)
    }
}

/// The lock file name of a device path (symlinks already resolved): `LCK..` and the path
/// without `/dev/` (or, outside `/dev`, without its leading `/`), each further `/` as `_`.
/// `None` for a path that leaves no name (`/dev/`, `/`, empty).
pub fn lock_file_name(device: &Path) -> Option<OsString> {
    let bytes = device.as_os_str().as_bytes();
    let rest = bytes
        .strip_prefix(b"/dev/")
        .or_else(|| bytes.strip_prefix(b"/"))
        .unwrap_or(bytes);
    let rest: &[u8] = {
        let mut r = rest;
        while let Some(s) = r.strip_suffix(b"/") {
            r = s;
        }
        r
    };
    if rest.is_empty() || rest == b"." || rest == b".." {
        return None;
    }
    let mut name = LOCK_PREFIX.as_bytes().to_vec();
    name.extend(rest.iter().map(|&b| if b == b'/' { b'_' } else { b }));
    Some(OsString::from_vec(name))
}

/// The HDB content for `pid`: `printf("%10d\n", pid)`.
pub fn hdb_content(pid: u32) -> String {
    format!("{pid:>10}\n")
}

/// The PID a lock file holds: a decimal number with optional white space around it (HDB's
/// `%10d\n`, picocom's `%04d\n`), or exactly four bytes of a binary `int` (the old convention;
/// four bytes of text are text).
/// `None` for anything else, and for PIDs <= 0 or above `i32::MAX`, which no process has.
pub fn parse_hdb(content: &[u8]) -> Option<u32> {
    let text = content.trim_ascii();
    if !text.is_empty() && text.iter().all(u8::is_ascii_digit) {
        return std::str::from_utf8(text)
            .ok()?
            .parse::<u32>()
            .ok()
            .filter(|&p| p > 0 && i32::try_from(p).is_ok());
    }
    // Four bytes of text ("   \n", "abc\n") are text, not a binary PID.
    let text_like = |b: &u8| b.is_ascii_graphic() || b.is_ascii_whitespace();
    if content.iter().all(text_like) {
        return None;
    }
    let raw: [u8; 4] = content.try_into().ok()?;
    u32::try_from(i32::from_ne_bytes(raw))
        .ok()
        .filter(|&p| p > 0)
}

/// Whether a process with this PID runs: `kill(pid, 0)` succeeds or fails with `EPERM` (it
/// runs under another user). Only `ESRCH` means it does not; PIDs that cannot exist (0, above
/// `i32::MAX`) do not run either.
pub fn process_alive(pid: u32) -> bool {
    match i32::try_from(pid) {
        Ok(raw) if raw > 0 => !matches!(kill(Pid::from_raw(raw), None), Err(Errno::ESRCH)),
        _ => false,
    }
}

/// Who holds a lock: the PID in the file and, where `/proc` shows them, its program name and
/// the systemd system service it runs in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Holder {
    /// The PID the lock file names.
    pub pid: u32,
    /// `/proc/<pid>/comm` (e.g. `minicom`, `imu-dumper`), where readable.
    pub program: Option<String>,
    /// The system service the process belongs to (e.g. `imu-dumper.service`), from
    /// `/proc/<pid>/cgroup`, where readable.
    pub unit: Option<String>,
}

impl Holder {
    /// What `/proc` says about `pid`; unknown parts stay `None` (another user's process under
    /// `ProtectProc=invisible`, or a process that just ended).
    pub fn of(pid: u32) -> Self {
        let proc_dir = PathBuf::from(format!("/proc/{pid}"));
        let program = fs::read_to_string(proc_dir.join("comm"))
            .ok()
            .map(|s| s.trim().to_owned())
            .filter(|s| !s.is_empty());
        let unit = fs::read_to_string(proc_dir.join("cgroup"))
            .ok()
            .and_then(|c| system_service(&c));
        Self { pid, program, unit }
    }
}

/// The system service in the contents of a `/proc/<pid>/cgroup` file: the last `*.service`
/// part of a path under `/system.slice/` (`imu-dumper.service`, or
/// `imu-dumper@imu0.service` under `system-imu\x2ddumper.slice`). A user's services
/// (`user@1000.service`) are not system services and give `None`.
pub fn system_service(cgroup: &str) -> Option<String> {
    cgroup.lines().find_map(|line| {
        let path = line.rsplit(':').next()?;
        let under = path.strip_prefix("/system.slice/")?;
        under
            .split('/')
            .rev()
            .find(|p| p.ends_with(".service"))
            .map(str::to_owned)
    })
}

impl fmt::Display for Holder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "PID {}", self.pid)?;
        match (&self.program, &self.unit) {
            (Some(p), Some(u)) => write!(f, " ({p}, in {u})"),
            (Some(p), None) => write!(f, " ({p})"),
            (None, Some(u)) => write!(f, " (in {u})"),
            (None, None) => Ok(()),
        }
    }
}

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

/// Why a stale lock file was taken over.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Stale {
    /// It named a process that no longer runs.
    DeadPid(u32),
    /// It named this very process, which holds no such lock: a leftover of an earlier process
    /// with the same PID.
    OwnPid(u32),
    /// It held no valid PID (and was older than [`GARBAGE_GRACE`]).
    NoPid,
}

impl fmt::Display for Stale {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::DeadPid(p) => write!(f, "PID {p}, which no longer runs"),
            Self::OwnPid(p) => write!(f, "PID {p}, this process's own, left by an earlier one"),
            Self::NoPid => f.write_str("no valid PID"),
        }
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

fn io_err<'a>(
    lock_file: &'a Path,
    action: &'static str,
) -> impl FnOnce(io::Error) -> LockError + 'a {
    move |source| LockError::Io {
        lock_file: lock_file.to_path_buf(),
        action,
        source,
    }
}

/// A temporary file holding this process's PID and its `flock`, removed when dropped unless it
/// was published under the lock name.
struct Temp {
    path: PathBuf,
    file: Option<File>,
    /// The name is gone already (renamed over the lock name).
    renamed: bool,
}

impl Temp {
    fn create(dir: &Path) -> Result<Temp, LockError> {
        static SEQ: AtomicU64 = AtomicU64::new(0);
        let pid = std::process::id();
        loop {
            let n = SEQ.fetch_add(1, Ordering::Relaxed);
            let path = dir.join(format!("{TEMP_PREFIX}{pid}.{n}"));
            let opened = OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o644)
                .custom_flags(nix::libc::O_NOFOLLOW)
                .open(&path);
            let file = match opened {
                Ok(f) => f,
                // A leftover of a killed process with our PID: take the next number.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && n < u64::from(u16::MAX) => {
                    continue
                }
                Err(source)
                    if matches!(
                        source.kind(),
                        io::ErrorKind::PermissionDenied | io::ErrorKind::ReadOnlyFilesystem
                    ) =>
                {
                    return Err(LockError::LockDir {
                        dir: dir.to_path_buf(),
                        source,
                    })
                }
                Err(source) => return Err(io_err(&path, "creating a temporary lock file")(source)),
            };
            // From here on the file is removed on every error.
            let mut temp = Temp {
                path,
                file: Some(file),
                renamed: false,
            };
            temp.fill(pid)?;
            return Ok(temp);
        }
    }

    fn fill(&mut self, pid: u32) -> Result<(), LockError> {
        let path = self.path.clone();
        let file = self.file.as_mut().ok_or_else(|| LockError::Io {
            lock_file: path.clone(),
            action: "filling the temporary lock file",
            source: io::Error::other("already published"),
        })?;
        // Readable by every tool whatever the umask (the service's is 0027).
        file.set_permissions(fs::Permissions::from_mode(0o644))
            .map_err(io_err(&path, "setting the mode of the temporary lock file"))?;
        file.write_all(hdb_content(pid).as_bytes())
            .map_err(io_err(&path, "writing the temporary lock file"))?;
        match file.try_lock() {
            Ok(()) => Ok(()),
            Err(TryLockError::WouldBlock) => Err(LockError::Io {
                lock_file: path,
                action: "locking the new temporary lock file",
                source: io::Error::from(io::ErrorKind::WouldBlock),
            }),
            Err(TryLockError::Error(e)) => Err(io_err(&path, "locking the temporary lock file")(e)),
        }
    }

    /// The file, for the lock to keep; the name is removed on drop unless renamed.
    fn take_file(&mut self) -> Option<File> {
        self.file.take()
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        if !self.renamed {
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// What is at the lock name right now.
enum Seen {
    Absent,
    Present(File, fs::Metadata),
}

/// Opens the file at `lock_file` for reading, without following a symlink or blocking on a
/// FIFO; anything but a regular file is an error.
fn look(lock_file: &Path) -> Result<Seen, LockError> {
    match fs::symlink_metadata(lock_file) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Seen::Absent),
        Err(e) => return Err(io_err(lock_file, "reading the lock file's metadata")(e)),
        Ok(m) if !m.file_type().is_file() => {
            let what = if m.file_type().is_symlink() {
                "a symlink"
            } else if m.is_dir() {
                "a folder"
            } else {
                "a special file"
            };
            return Err(LockError::NotALockFile {
                lock_file: lock_file.to_path_buf(),
                what: what.to_owned(),
            });
        }
        Ok(_) => {}
    }
    let opened = OpenOptions::new()
        .read(true)
        .custom_flags(nix::libc::O_NOFOLLOW | nix::libc::O_NONBLOCK)
        .open(lock_file);
    match opened {
        // Removed between the two looks: look again.
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(Seen::Absent),
        Err(e) => Err(io_err(lock_file, "opening the lock file")(e)),
        Ok(f) => {
            let m = f
                .metadata()
                .map_err(io_err(lock_file, "reading the lock file's metadata"))?;
            if !m.file_type().is_file() {
                return Err(LockError::NotALockFile {
                    lock_file: lock_file.to_path_buf(),
                    what: "not a regular file".to_owned(),
                });
            }
            Ok(Seen::Present(f, m))
        }
    }
}

/// Whether the name still refers to the inode of `held`.
fn still_at_name(lock_file: &Path, held: &fs::Metadata) -> Result<bool, LockError> {
    match fs::symlink_metadata(lock_file) {
        Ok(m) => Ok(m.dev() == held.dev() && m.ino() == held.ino()),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io_err(lock_file, "reading the lock file's metadata")(e)),
    }
}

fn read_content(file: &File, lock_file: &Path) -> Result<Vec<u8>, LockError> {
    let mut buf = Vec::new();
    // A fresh descriptor reads from the start.
    file.take(MAX_CONTENT)
        .read_to_end(&mut buf)
        .map_err(io_err(lock_file, "reading the lock file"))?;
    Ok(buf)
}

/// What a lock file nobody `flock`s means.
#[derive(Debug, PartialEq, Eq)]
enum Verdict {
    /// A live process holds it.
    Busy(u32),
    /// No PID yet, and recently written: maybe a tool about to write its PID.
    Settling,
    Stale(Stale),
}

/// Judges a lock file nobody `flock`s from its content and age; `alive` is the liveness test
/// (a parameter for the tests).
fn judge(content: &[u8], age: Option<Duration>, own: u32, alive: impl Fn(u32) -> bool) -> Verdict {
    match parse_hdb(content) {
        Some(pid) if pid == own => Verdict::Stale(Stale::OwnPid(pid)),
        Some(pid) if alive(pid) => Verdict::Busy(pid),
        Some(pid) => Verdict::Stale(Stale::DeadPid(pid)),
        // An mtime in the future (`None`) is no reason to wait.
        None if age.is_some_and(|a| a < GARBAGE_GRACE) => Verdict::Settling,
        None => Verdict::Stale(Stale::NoPid),
    }
}

/// The lock folder must be an existing folder.
fn check_dir(lock_dir: &Path) -> Result<(), LockError> {
    match fs::metadata(lock_dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(LockError::NoLockDir {
            dir: lock_dir.to_path_buf(),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Err(LockError::NoLockDir {
            dir: lock_dir.to_path_buf(),
        }),
        Err(source) => Err(LockError::LockDir {
            dir: lock_dir.to_path_buf(),
            source,
        }),
    }
}

/// The outcome of one look at the lock name.
enum Step {
    /// This process holds the lock now (the file, with its `flock`), having replaced a stale
    /// one or not.
    Locked(File, Option<Stale>),
    /// A live process holds it.
    Busy(u32),
    /// In flux (being written, taken over, released, or gone meanwhile): look again. The PID
    /// the file showed, if any.
    Again(Option<u32>),
}

/// The temporary file, created on first need (and kept across attempts).
fn temp_in<'a>(temp: &'a mut Option<Temp>, dir: &Path) -> Result<&'a mut Temp, LockError> {
    match temp {
        Some(t) => Ok(t),
        None => Ok(temp.insert(Temp::create(dir)?)),
    }
}

/// The published temporary file's descriptor, which holds the `flock`.
fn published(t: &mut Temp, lock_file: &Path) -> Result<File, LockError> {
    t.take_file().ok_or_else(|| LockError::Io {
        lock_file: lock_file.to_path_buf(),
        action: "publishing the lock file",
        source: io::Error::other("the temporary file was already used"),
    })
}

/// One look at the lock name: create the lock if there is none, else judge the file there if
/// nobody `flock`s it (and it is still the file at the name), replacing it if stale.
fn attempt(
    lock_file: &Path,
    lock_dir: &Path,
    own: u32,
    temp: &mut Option<Temp>,
) -> Result<Step, LockError> {
    let (file, meta) = match look(lock_file)? {
        Seen::Absent => {
            let t = temp_in(temp, lock_dir)?;
            return match fs::hard_link(&t.path, lock_file) {
                // The temporary name goes when `temp` is dropped; the inode stays, locked.
                Ok(()) => Ok(Step::Locked(published(t, lock_file)?, None)),
                // Someone was faster: look at theirs.
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Ok(Step::Again(None)),
                Err(e) => Err(io_err(lock_file, "creating the lock file")(e)),
            };
        }
        Seen::Present(file, meta) => (file, meta),
    };
    match file.try_lock() {
        Ok(()) => {}
        // A live instance holds it; only its content may still be in flux (a takeover in
        // progress shows the stale PID for an instant).
        Err(TryLockError::WouldBlock) => {
            let pid = parse_hdb(&read_content(&file, lock_file)?);
            return Ok(match pid.filter(|p| process_alive(*p)) {
                Some(pid) => Step::Busy(pid),
                None => Step::Again(pid),
            });
        }
        Err(TryLockError::Error(e)) => return Err(io_err(lock_file, "locking the lock file")(e)),
    }
    // Ours to judge, if it is still the file at the name.
    if !still_at_name(lock_file, &meta)? {
        return Ok(Step::Again(None));
    }
    let content = read_content(&file, lock_file)?;
    let age = meta
        .modified()
        .ok()
        .and_then(|t| SystemTime::now().duration_since(t).ok());
    let why = match judge(&content, age, own, process_alive) {
        Verdict::Busy(pid) => return Ok(Step::Busy(pid)),
        Verdict::Settling => return Ok(Step::Again(None)),
        Verdict::Stale(why) => why,
    };
    // Replaced while `file` still holds the old inode's flock: nobody else can judge it now.
    let t = temp_in(temp, lock_dir)?;
    if let Err(source) = fs::rename(&t.path, lock_file) {
        return Err(if source.kind() == io::ErrorKind::PermissionDenied {
            LockError::StaleNotReplaceable {
                lock_file: lock_file.to_path_buf(),
                why,
                source,
            }
        } else {
            io_err(lock_file, "replacing the stale lock file")(source)
        });
    }
    t.renamed = true;
    let new = published(t, lock_file)?;
    drop(file);
    Ok(Step::Locked(new, Some(why)))
}

/// The session lock of one serial device; see the module docs. Released when dropped.
#[derive(Debug)]
pub struct PortLock {
    /// The lock file, with this process's exclusive `flock`; `None` once released.
    file: Option<File>,
    lock_file: PathBuf,
    port: PathBuf,
    device: PathBuf,
    took_over: Option<Stale>,
}

impl PortLock {
    /// Locks the device `port` resolves to (every symlink followed), in `lock_dir`.
    ///
    /// # Errors
    ///
    /// [`LockError::Busy`] when a live process holds the lock (within about
    /// [`SETTLE_TIMEOUT`]: never waits for it to go); [`LockError::Unresolved`] when the path
    /// does not resolve; folder and file-system errors naming the folder or file.
    pub fn acquire(port: &Path, lock_dir: &Path) -> Result<PortLock, LockError> {
        let device = fs::canonicalize(port).map_err(|source| LockError::Unresolved {
            port: port.to_path_buf(),
            source,
        })?;
        Self::acquire_device(port, &device, lock_dir)
    }

    /// Locks `device` (a path already resolved: it names the lock file) for the port `port`
    /// (the path as given, for messages).
    ///
    /// # Errors
    ///
    /// As [`acquire`](Self::acquire), without resolving.
    pub fn acquire_device(
        port: &Path,
        device: &Path,
        lock_dir: &Path,
    ) -> Result<PortLock, LockError> {
        let name = lock_file_name(device).ok_or_else(|| LockError::InvalidDevice {
            port: port.to_path_buf(),
            device: device.to_path_buf(),
        })?;
        check_dir(lock_dir)?;
        let lock_file = lock_dir.join(name);
        let own = std::process::id();
        let busy = |pid: Option<u32>| LockError::Busy {
            port: port.to_path_buf(),
            device: device.to_path_buf(),
            lock_file: lock_file.clone(),
            holder: pid.map(|pid| Box::new(Holder::of(pid))),
        };
        let mut temp: Option<Temp> = None;
        let deadline = Instant::now() + SETTLE_TIMEOUT;
        loop {
            let seen = match attempt(&lock_file, lock_dir, own, &mut temp)? {
                Step::Locked(file, took_over) => {
                    return Ok(PortLock {
                        file: Some(file),
                        lock_file,
                        port: port.to_path_buf(),
                        device: device.to_path_buf(),
                        took_over,
                    })
                }
                Step::Busy(pid) => return Err(busy(Some(pid))),
                Step::Again(pid) => pid,
            };
            if Instant::now() >= deadline {
                return Err(busy(seen));
            }
            std::thread::sleep(RETRY_PAUSE);
        }
    }

    /// The lock file.
    pub fn lock_file(&self) -> &Path {
        &self.lock_file
    }

    /// The port as given.
    pub fn port(&self) -> &Path {
        &self.port
    }

    /// The device the lock is on (the port with its symlinks resolved).
    pub fn device(&self) -> &Path {
        &self.device
    }

    /// The stale lock this one replaced, if any.
    pub fn took_over(&self) -> Option<&Stale> {
        self.took_over.as_ref()
    }

    /// Removes the lock file (if it is still this lock's) and drops the `flock`.
    ///
    /// # Errors
    ///
    /// [`LockError::Io`] when the file cannot be looked at or removed; the `flock` is dropped
    /// anyway.
    pub fn release(mut self) -> Result<(), LockError> {
        self.release_inner()
    }

    fn release_inner(&mut self) -> Result<(), LockError> {
        let Some(file) = self.file.take() else {
            return Ok(());
        };
        let held = file
            .metadata()
            .map_err(io_err(&self.lock_file, "reading the lock file's metadata"))?;
        let r = if still_at_name(&self.lock_file, &held)? {
            // Removed while the flock is still held, so nobody judges it in between.
            match fs::remove_file(&self.lock_file) {
                Err(e) if e.kind() != io::ErrorKind::NotFound => {
                    Err(io_err(&self.lock_file, "removing the lock file")(e))
                }
                _ => Ok(()),
            }
        } else {
            tracing::warn!(
                "{}: the lock file was removed or replaced by another program during the session; \
                 left as it is",
                self.lock_file.display()
            );
            Ok(())
        };
        drop(file);
        r
    }
}

impl Drop for PortLock {
    fn drop(&mut self) {
        if let Err(e) = self.release_inner() {
            tracing::warn!("releasing the port lock: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Barrier};

    /// A PID no process can have (Linux's pid_max is at most 2^22).
    const NO_SUCH_PID: u32 = i32::MAX as u32;

    fn lock_dir() -> tempfile::TempDir {
        tempfile::tempdir().expect("temp dir")
    }

    /// A stand-in "device": any existing file resolves and names a lock.
    fn device(dir: &Path, name: &str) -> PathBuf {
        let p = dir.join(name);
        fs::write(&p, b"").expect("device file");
        fs::canonicalize(&p).expect("canonical")
    }

    fn lock_path(locks: &Path, device: &Path) -> PathBuf {
        locks.join(lock_file_name(device).expect("a name"))
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .expect("read dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    fn age(path: &Path, by: Duration) {
        let f = File::options().write(true).open(path).expect("open");
        f.set_modified(SystemTime::now() - by).expect("set mtime");
    }

    #[test]
    fn names_follow_picocom() {
        let n = |p: &str| lock_file_name(Path::new(p)).map(|s| s.to_string_lossy().into_owned());
        assert_eq!(n("/dev/ttyUSB0").as_deref(), Some("LCK..ttyUSB0"));
        assert_eq!(n("/dev/ttyACM3").as_deref(), Some("LCK..ttyACM3"));
        assert_eq!(n("/dev/pts/3").as_deref(), Some("LCK..pts_3"));
        assert_eq!(
            n("/dev/serial/by-id/usb-X-if00").as_deref(),
            Some("LCK..serial_by-id_usb-X-if00")
        );
        assert_eq!(n("/tmp/x/fake").as_deref(), Some("LCK..tmp_x_fake"));
        assert_eq!(n("/dev/ttyS1/").as_deref(), Some("LCK..ttyS1"));
        for none in ["/dev/", "/", "", "/dev/.."] {
            assert_eq!(n(none), None, "{none:?}");
        }
    }

    #[test]
    fn hdb_is_ten_columns_and_a_newline() {
        assert_eq!(hdb_content(1234), "      1234\n");
        assert_eq!(hdb_content(1234).len(), 11);
        assert_eq!(hdb_content(4_194_304), "   4194304\n");
    }

    #[test]
    fn hdb_parsing() {
        assert_eq!(parse_hdb(b"      1234\n"), Some(1234));
        assert_eq!(parse_hdb(hdb_content(77).as_bytes()), Some(77));
        assert_eq!(parse_hdb(b"0042\n"), Some(42), "picocom's %04d");
        assert_eq!(parse_hdb(b"99"), Some(99));
        assert_eq!(parse_hdb(&1234i32.to_ne_bytes()), Some(1234), "binary");
        for garbage in [
            &b""[..],
            b"\n",
            b"   \n",
            b"not a pid\n",
            b"12ab\n",
            b"-5\n",
            b"+5\n",
            b"0\n",
            b"          0\n",
            b"2147483648\n",
            b"99999999999999999999\n",
            b"12 34\n",
            b"abc\n",
            b"    ",
        ] {
            assert_eq!(
                parse_hdb(garbage),
                None,
                "{:?}",
                String::from_utf8_lossy(garbage)
            );
        }
        assert_eq!(parse_hdb(&(-7i32).to_ne_bytes()), None);
        assert_eq!(parse_hdb(&0i32.to_ne_bytes()), None);
    }

    #[test]
    fn liveness() {
        assert!(process_alive(std::process::id()));
        assert!(process_alive(std::os::unix::process::parent_id()));
        assert!(!process_alive(0));
        assert!(!process_alive(NO_SUCH_PID));
        assert!(!process_alive(u32::MAX), "never kill(-1, 0)");
        let mut child = std::process::Command::new("true").spawn().expect("true");
        let pid = child.id();
        child.wait().expect("reaped");
        assert!(!process_alive(pid), "a reaped child");
    }

    #[test]
    fn stale_detection() {
        let alive = |p: u32| p == 100;
        let own = 7;
        let old = Some(Duration::from_secs(5));
        let young = Some(Duration::from_millis(100));
        assert_eq!(judge(b"       100\n", old, own, alive), Verdict::Busy(100));
        assert_eq!(
            judge(b"       100\n", young, own, alive),
            Verdict::Busy(100)
        );
        assert_eq!(
            judge(b"       101\n", young, own, alive),
            Verdict::Stale(Stale::DeadPid(101))
        );
        assert_eq!(
            judge(b"         7\n", old, own, |_| true),
            Verdict::Stale(Stale::OwnPid(7))
        );
        assert_eq!(judge(b"garbage", young, own, alive), Verdict::Settling);
        assert_eq!(judge(b"", young, own, alive), Verdict::Settling);
        assert_eq!(
            judge(b"garbage", old, own, alive),
            Verdict::Stale(Stale::NoPid)
        );
        assert_eq!(
            judge(b"", None, own, alive),
            Verdict::Stale(Stale::NoPid),
            "an mtime in the future"
        );
    }

    #[test]
    fn cgroup_names_system_services_only() {
        assert_eq!(
            system_service("0::/system.slice/imu-dumper.service\n").as_deref(),
            Some("imu-dumper.service")
        );
        assert_eq!(
            system_service("0::/system.slice/system-imu\\x2ddumper.slice/imu-dumper@imu0.service")
                .as_deref(),
            Some("imu-dumper@imu0.service")
        );
        assert_eq!(
            system_service("0::/user.slice/user-1000.slice/user@1000.service/app.slice/x.scope"),
            None
        );
        assert_eq!(
            system_service("0::/user.slice/user-1000.slice/session-2.scope"),
            None
        );
        assert_eq!(system_service("garbage"), None);
    }

    #[test]
    fn acquire_writes_hdb_with_mode_0644_and_release_removes_it() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE0");
        let lock = PortLock::acquire(&dev, locks.path())?;
        let path = lock_path(locks.path(), &dev);
        assert_eq!(lock.lock_file(), path);
        assert_eq!(lock.device(), dev);
        assert_eq!(lock.took_over(), None);
        let content = fs::read(&path).expect("lock file");
        assert_eq!(content, hdb_content(std::process::id()).as_bytes());
        let mode = fs::metadata(&path).expect("meta").permissions().mode() & 0o777;
        assert_eq!(mode, 0o644);
        let name = lock_file_name(&dev)
            .expect("name")
            .to_string_lossy()
            .into_owned();
        assert_eq!(entries(locks.path()), [name], "no temporary file left");
        lock.release()?;
        assert!(entries(locks.path()).is_empty(), "released: removed");

        // Dropping releases too.
        let lock = PortLock::acquire(&dev, locks.path())?;
        assert!(path.exists());
        drop(lock);
        assert!(!path.exists());
        Ok(())
    }

    #[test]
    fn a_held_lock_is_busy_naming_this_pid_and_a_symlink_is_the_same_lock() -> Result<(), LockError>
    {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE1");
        let link = devs.path().join("imu0");
        std::os::unix::fs::symlink(&dev, &link).expect("symlink");
        let held = PortLock::acquire(&dev, locks.path())?;
        let start = Instant::now();
        match PortLock::acquire(&link, locks.path()) {
            Err(e @ LockError::Busy { .. }) => {
                let m = e.to_string();
                assert!(m.contains(&link.display().to_string()), "{m}");
                assert!(m.contains(&dev.display().to_string()), "{m}");
                assert!(m.contains(&format!("PID {}", std::process::id())), "{m}");
                let file = lock_path(locks.path(), &dev);
                assert!(m.contains(&file.display().to_string()), "{m}");
            }
            other => panic!("expected Busy, got {other:?}"),
        }
        assert!(
            start.elapsed() < Duration::from_secs(1),
            "busy is reported at once"
        );
        // Another device is another lock.
        let other = PortLock::acquire(&device(devs.path(), "ttyFAKE2"), locks.path())?;
        drop(held);
        let again = PortLock::acquire(&link, locks.path())?;
        assert_eq!(again.device(), dev);
        drop((other, again));
        assert!(entries(locks.path()).is_empty());
        Ok(())
    }

    #[test]
    fn stale_locks_are_taken_over() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE3");
        let path = lock_path(locks.path(), &dev);
        let own = std::process::id();
        for (content, aged, want) in [
            (hdb_content(NO_SUCH_PID), false, Stale::DeadPid(NO_SUCH_PID)),
            (hdb_content(own), false, Stale::OwnPid(own)),
            ("garbage\n".to_owned(), true, Stale::NoPid),
            (String::new(), true, Stale::NoPid),
        ] {
            fs::write(&path, &content).expect("stale file");
            if aged {
                age(&path, Duration::from_secs(10));
            }
            let lock = PortLock::acquire(&dev, locks.path())?;
            assert_eq!(lock.took_over(), Some(&want), "{content:?}");
            assert_eq!(fs::read(&path).expect("lock"), hdb_content(own).as_bytes());
            drop(lock);
            assert!(entries(locks.path()).is_empty(), "{content:?}");
        }
        Ok(())
    }

    #[test]
    fn fresh_garbage_gets_its_grace_then_is_taken_over() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE4");
        let path = lock_path(locks.path(), &dev);
        fs::write(&path, b"").expect("a file still being written");
        let start = Instant::now();
        let lock = PortLock::acquire(&dev, locks.path())?;
        let waited = start.elapsed();
        assert_eq!(lock.took_over(), Some(&Stale::NoPid));
        assert!(
            waited >= GARBAGE_GRACE - Duration::from_millis(100),
            "waited only {waited:?}"
        );
        assert!(
            waited < SETTLE_TIMEOUT + Duration::from_secs(1),
            "{waited:?}"
        );
        Ok(())
    }

    #[test]
    fn a_live_foreign_pid_is_busy_and_its_file_is_left_alone() {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE5");
        let path = lock_path(locks.path(), &dev);
        let foreign = std::os::unix::process::parent_id();
        fs::write(&path, hdb_content(foreign)).expect("foreign lock");
        match PortLock::acquire(&dev, locks.path()) {
            Err(LockError::Busy { holder, .. }) => {
                assert_eq!(holder.map(|h| h.pid), Some(foreign))
            }
            other => panic!("expected Busy, got {other:?}"),
        }
        assert_eq!(
            fs::read(&path).expect("kept"),
            hdb_content(foreign).as_bytes()
        );
        assert_eq!(entries(locks.path()).len(), 1, "no temporary file left");
    }

    #[test]
    fn a_replaced_file_is_not_removed_on_release() -> Result<(), LockError> {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE6");
        let path = lock_path(locks.path(), &dev);
        let lock = PortLock::acquire(&dev, locks.path())?;
        fs::remove_file(&path).expect("remove");
        fs::write(&path, hdb_content(1)).expect("someone else's");
        lock.release()?;
        assert_eq!(fs::read(&path).expect("kept"), hdb_content(1).as_bytes());
        Ok(())
    }

    /// The guard of both races: a lock file judged through an old descriptor is judged only if
    /// the name still refers to it.
    #[test]
    fn a_descriptor_is_at_the_name_until_the_name_is_replaced_or_removed() {
        let dir = lock_dir();
        let name = dir.path().join("LCK..x");
        fs::write(&name, hdb_content(NO_SUCH_PID)).expect("file");
        let Ok(Seen::Present(_old, old_meta)) = look(&name) else {
            panic!("the file is there")
        };
        assert!(still_at_name(&name, &old_meta).expect("stat"));
        let tmp = dir.path().join("LTMP.x");
        fs::write(&tmp, hdb_content(1)).expect("new file");
        fs::rename(&tmp, &name).expect("replace");
        assert!(!still_at_name(&name, &old_meta).expect("stat"), "replaced");
        let Ok(Seen::Present(_new, new_meta)) = look(&name) else {
            panic!("the new file is there")
        };
        assert!(still_at_name(&name, &new_meta).expect("stat"));
        fs::remove_file(&name).expect("remove");
        assert!(!still_at_name(&name, &new_meta).expect("stat"), "removed");
        assert!(matches!(look(&name), Ok(Seen::Absent)));
    }

    #[test]
    fn folder_and_name_errors() {
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE7");
        let missing = devs.path().join("no-such-folder");
        assert!(matches!(
            PortLock::acquire(&dev, &missing),
            Err(LockError::NoLockDir { .. })
        ));
        assert!(matches!(
            PortLock::acquire(&dev, &dev),
            Err(LockError::NoLockDir { .. })
        ));
        let gone = devs.path().join("unplugged");
        match PortLock::acquire(&gone, devs.path()) {
            Err(e @ LockError::Unresolved { .. }) => {
                assert!(e.to_string().contains("unplugged"), "{e}")
            }
            other => panic!("expected Unresolved, got {other:?}"),
        }
        assert!(matches!(
            PortLock::acquire_device(Path::new("/dev/"), Path::new("/dev/"), devs.path()),
            Err(LockError::InvalidDevice { .. })
        ));
        // A symlink (or anything but a regular file) at the name is not judged.
        let locks = lock_dir();
        let path = lock_path(locks.path(), &dev);
        std::os::unix::fs::symlink("/etc/passwd", &path).expect("symlink");
        assert!(matches!(
            PortLock::acquire(&dev, locks.path()),
            Err(LockError::NotALockFile { .. })
        ));
    }

    /// Many instances at once on a free device, and on one with a stale lock: exactly one gets
    /// it each round, every other one is told the port is busy by this PID.
    #[test]
    fn creation_and_takeover_races_have_one_winner() {
        let locks = lock_dir();
        let devs = lock_dir();
        let dev = device(devs.path(), "ttyFAKE8");
        let path = lock_path(locks.path(), &dev);
        let threads = 8;
        for round in 0..20 {
            let stale = round % 2 == 1;
            if stale {
                fs::write(&path, hdb_content(NO_SUCH_PID)).expect("stale file");
            }
            let barrier = Arc::new(Barrier::new(threads));
            let hold = Arc::new(Barrier::new(threads));
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    let (barrier, hold) = (Arc::clone(&barrier), Arc::clone(&hold));
                    let (dev, dir) = (dev.clone(), locks.path().to_path_buf());
                    std::thread::spawn(move || {
                        barrier.wait();
                        let r = PortLock::acquire(&dev, &dir);
                        // Every thread has its answer before the winner lets go.
                        hold.wait();
                        r.map(|l| l.took_over().cloned())
                    })
                })
                .collect();
            let results: Vec<_> = handles
                .into_iter()
                .map(|h| h.join().expect("thread"))
                .collect();
            let winners: Vec<_> = results.iter().filter_map(|r| r.as_ref().ok()).collect();
            assert_eq!(winners.len(), 1, "round {round}: {results:?}");
            let want = stale.then_some(Stale::DeadPid(NO_SUCH_PID));
            assert_eq!(winners[0], &want, "round {round}");
            for r in &results {
                if let Err(e) = r {
                    match e {
                        LockError::Busy {
                            holder: Some(h), ..
                        } => assert_eq!(h.pid, std::process::id(), "round {round}"),
                        other => panic!("round {round}: {other:?}"),
                    }
                }
            }
            assert!(
                entries(locks.path()).is_empty(),
                "round {round}: {:?}",
                entries(locks.path())
            );
        }
    }
}
