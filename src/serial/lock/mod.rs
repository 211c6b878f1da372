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
//! # Parts
//!
//! - `names`: where lock files live and what they are called and hold: [`DEFAULT_LOCK_DIR`],
//!   [`FALLBACK_LOCK_DIR`], [`LOCK_PREFIX`], [`default_lock_dir`], [`lock_file_name`],
//!   [`hdb_content`], [`parse_hdb`].
//! - `holder`: who holds a lock and whether it is stale: [`process_alive`], [`Holder`],
//!   [`system_service`], [`Stale`], [`GARBAGE_GRACE`] and the verdict on a file nobody `flock`s.
//! - `error`: [`LockError`] and the helpers of its messages.
//! - `port_lock`: [`PortLock`] and the acquire, takeover and release protocol
//!   ([`SETTLE_TIMEOUT`], the temporary file, one look at the lock name).
//!
//! Dependencies go one way: `holder` uses `names`; `error` uses `holder`; `port_lock` uses all
//! three. This file only declares the parts and re-exports their public items, so every
//! `imu_dumper::serial::lock::X` path names the item wherever it lives.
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

mod error;
mod holder;
mod names;
mod port_lock;

pub use error::LockError;
pub use holder::{process_alive, system_service, Holder, Stale, GARBAGE_GRACE};
pub use names::{
    default_lock_dir, hdb_content, lock_file_name, parse_hdb, DEFAULT_LOCK_DIR, FALLBACK_LOCK_DIR,
    LOCK_PREFIX,
};
pub use port_lock::{PortLock, SETTLE_TIMEOUT};
