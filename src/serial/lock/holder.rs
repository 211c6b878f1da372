//! Who holds a lock file and whether it is stale: [`process_alive`] (`kill(pid, 0)`), the
//! [`Holder`] a busy port is reported with (PID, program and system service from `/proc`,
//! [`system_service`]), why a stale lock was taken over ([`Stale`]), and the verdict on a lock
//! file nobody `flock`s (`judge`, from its content and age, with [`GARBAGE_GRACE`]).

use std::fmt;
use std::fs;
use std::path::PathBuf;
use std::time::Duration;

use nix::errno::Errno;
use nix::sys::signal::kill;
use nix::unistd::Pid;

use super::names::parse_hdb;

/// How long a lock file without a valid PID is given to get one before it counts as stale.
pub const GARBAGE_GRACE: Duration = Duration::from_secs(1);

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

/// What a lock file nobody `flock`s means.
#[derive(Debug, PartialEq, Eq)]
pub(super) enum Verdict {
    /// A live process holds it.
    Busy(u32),
    /// No PID yet, and recently written: maybe a tool about to write its PID.
    Settling,
    Stale(Stale),
}

/// Judges a lock file nobody `flock`s from its content and age; `alive` is the liveness test
/// (a parameter for the tests).
pub(super) fn judge(
    content: &[u8],
    age: Option<Duration>,
    own: u32,
    alive: impl Fn(u32) -> bool,
) -> Verdict {
    match parse_hdb(content) {
        Some(pid) if pid == own => Verdict::Stale(Stale::OwnPid(pid)),
        Some(pid) if alive(pid) => Verdict::Busy(pid),
        Some(pid) => Verdict::Stale(Stale::DeadPid(pid)),
        // An mtime in the future (`None`) is no reason to wait.
        None if age.is_some_and(|a| a < GARBAGE_GRACE) => Verdict::Settling,
        None => Verdict::Stale(Stale::NoPid),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PID no process can have (Linux's pid_max is at most 2^22).
    const NO_SUCH_PID: u32 = i32::MAX as u32;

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
}
