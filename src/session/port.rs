//! The port of a recording session: the device's lock (one recorder per device), held from the
//! first time the path resolves to the end of the session, and the open that waits for a late
//! device. File and device work runs on blocking threads, never on the async workers.
//!
//! Errors are [`PortError`]: a device another process holds ([`PortBusy`], with what to do
//! about it), a device that never appeared within the wait ([`DeviceMissing`]), a lock folder
//! that cannot be used. The binary maps them to exit codes.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::heartbeat::Beat;
use crate::serial::lock::{Holder, LockError, PortLock};
use crate::serial::reader::SerialSource;
use crate::serial::{PortSettings, SerialError};
use crate::shutdown::Shutdown;

use super::outlets::Outlets;

/// Why a session could not lock or open its port.
#[derive(Debug, thiserror::Error)]
pub enum PortError {
    #[error(transparent)]
    Busy(#[from] PortBusy),
    #[error(transparent)]
    Missing(#[from] DeviceMissing),
    #[error(transparent)]
    Lock(LockError),
    #[error(transparent)]
    Serial(#[from] SerialError),
    #[error("a blocking task failed: {0}")]
    Task(#[from] tokio::task::JoinError),
}

/// The device did not appear within the wait (exit 69: not worth
/// restarting for).
#[derive(Debug, thiserror::Error)]
#[error("{path}: no device after {waited_s:.0} s ({last})")]
pub struct DeviceMissing {
    pub path: String,
    pub waited_s: f64,
    pub last: String,
}

/// The device is locked by another live process (exit 75): the library's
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

/// A session's lock error: [`PortError::Busy`] (exit 75) when busy.
pub fn lock_failed(error: LockError) -> PortError {
    match PortBusy::from_lock(error) {
        Ok(busy) => PortError::Busy(busy),
        Err(other) => PortError::Lock(other),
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

/// Make `held` the lock of the device `port` resolves to now: kept when it already is that
/// device's, else released and the new device locked (until the port first opens, the lock
/// follows the path: the real device is known only once the path resolves). `Ok(Err(message))`:
/// the path does not resolve, the device is not there (yet); `held` is kept then.
pub fn relock(
    port: &Path,
    dir: &Path,
    held: &mut Option<PortLock>,
) -> Result<Result<(), String>, LockError> {
    let device = match std::fs::canonicalize(port) {
        Ok(d) => d,
        // Said as the open would say it, so the wait reads the same either way.
        Err(e) => {
            let port = port.to_path_buf();
            return Ok(Err(match e.kind() {
                std::io::ErrorKind::NotFound => SerialError::NotFound { port }.to_string(),
                std::io::ErrorKind::PermissionDenied => {
                    SerialError::PermissionDenied { port }.to_string()
                }
                _ => LockError::Unresolved { port, source: e }.to_string(),
            }));
        }
    };
    if held.as_ref().is_some_and(|l| l.device() == device) {
        return Ok(Ok(()));
    }
    if let Some(old) = held.take() {
        tracing::debug!(
            "{} now resolves to {}: moving the lock",
            port.display(),
            device.display()
        );
        old.release()?;
    }
    let lock = PortLock::acquire_device(port, &device, dir)?;
    match lock.took_over() {
        Some(why) => tracing::warn!(
            "took over the stale lock file {} ({why})",
            lock.lock_file().display()
        ),
        None => tracing::debug!(
            "locked {} ({})",
            device.display(),
            lock.lock_file().display()
        ),
    }
    *held = Some(lock);
    Ok(Ok(()))
}

/// [`relock`] on a blocking thread: `Ok(Err(message))` when the path does not resolve yet; a
/// busy device is [`PortError::Busy`] (exit 75).
pub async fn relock_async(
    port: &Path,
    dir: &Path,
    lock: &mut Option<PortLock>,
) -> Result<Result<(), String>, PortError> {
    let (port, dir, mut held) = (port.to_path_buf(), dir.to_path_buf(), lock.take());
    let (held, r) = blocking(move || {
        let r = relock(&port, &dir, &mut held);
        (held, r)
    })
    .await?;
    *lock = held;
    r.map_err(lock_failed)
}

/// Release the session's port lock (if it holds one), saying so when that fails.
pub fn release_lock(lock: Option<PortLock>) {
    if let Some(l) = lock {
        let file = l.lock_file().to_path_buf();
        match l.release() {
            Ok(()) => tracing::debug!("released {}", file.display()),
            Err(e) => tracing::warn!("releasing the port lock: {e}"),
        }
    }
}

/// How often a wait for the device that goes on is logged again.
const WAIT_LOG_EVERY: Duration = Duration::from_secs(60);

/// Lock the device and open the port, waiting up to `wait` (`None`: as long as it takes) for it
/// to appear, polled every half second; `None` when a stop was requested first. Each turn stamps
/// `beat` (the watchdog follows it while waiting). The wait is an info line when it starts and
/// at most one a minute after: an absent device is not an error until the wait runs out. The
/// device is locked in `lock_dir` before every open, into `lock`, which the session keeps
/// (reopens after a replug included); a device another process holds is an error at once
/// ([`PortError::Busy`], exit 75), never waited for.
pub async fn open_when_present(
    settings: &PortSettings,
    wait: Option<Duration>,
    shutdown: &Shutdown,
    outlets: &mut Outlets,
    beat: &Beat,
    lock_dir: &Path,
    lock: &mut Option<PortLock>,
) -> Result<Option<SerialSource>, PortError> {
    let start = Instant::now();
    let mut said_at: Option<Instant> = None;
    let path = settings.path.display();
    loop {
        beat.beat();
        let attempt = match relock_async(&settings.path, lock_dir, lock).await? {
            Err(not_there) => Err(not_there),
            Ok(()) => {
                let s = settings.clone();
                blocking(move || SerialSource::open(s))
                    .await?
                    .map_err(|e| e.to_string())
            }
        };
        match attempt {
            Ok(s) => {
                if said_at.is_some() {
                    tracing::info!(
                        "{path} appeared after {:.0} s",
                        start.elapsed().as_secs_f64()
                    );
                }
                return Ok(Some(s));
            }
            Err(msg) => {
                if wait.is_some_and(|w| start.elapsed() >= w) {
                    return Err(DeviceMissing {
                        path: path.to_string(),
                        waited_s: start.elapsed().as_secs_f64(),
                        last: msg,
                    }
                    .into());
                }
                match said_at {
                    None => {
                        let limit = match wait {
                            Some(w) => format!("up to {:.0} s", w.as_secs_f64()),
                            None => "with no time limit".to_owned(),
                        };
                        tracing::info!("waiting {limit} for the device: {msg}");
                        outlets.waiting(&format!("waiting for {path} to appear"), &msg);
                        said_at = Some(Instant::now());
                    }
                    Some(t) if t.elapsed() >= WAIT_LOG_EVERY => {
                        tracing::info!(
                            "still waiting for the device after {:.0} min: {msg}",
                            start.elapsed().as_secs_f64() / 60.0
                        );
                        said_at = Some(Instant::now());
                    }
                    Some(_) => {}
                }
            }
        }
        tokio::select! {
            _ = shutdown.requested(1) => return Ok(None),
            _ = tokio::time::sleep(Duration::from_millis(500)) => {}
        }
    }
}

/// Run file-system or device work that ends on a blocking thread, never on an async worker.
pub async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T, tokio::task::JoinError> {
    tokio::task::spawn_blocking(f).await
}
