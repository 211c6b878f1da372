//! The port of a recording session: the device's lock (one recorder per device), held from the
//! first time the path resolves to the end of the session, and the open that waits for a late
//! device. File and device work runs on blocking threads, never on the async workers.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use imu_dumper::daemon::notify::Service;
use imu_dumper::heartbeat::Beat;
use imu_dumper::serial::lock::{LockError, PortLock};
use imu_dumper::serial::reader::SerialSource;
use imu_dumper::serial::{PortSettings, SerialError};
use imu_dumper::shutdown::Shutdown;

use super::errors::{lock_failed, DeviceMissing};

/// Make `held` the lock of the device `port` resolves to now: kept when it already is that
/// device's, else released and the new device locked (until the port first opens, the lock
/// follows the path: the real device is known only once the path resolves). `Ok(Err(message))`:
/// the path does not resolve, the device is not there (yet); `held` is kept then.
pub(super) fn relock(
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
/// busy device is [`PortBusy`](super::errors::PortBusy) (exit 75).
pub(super) async fn relock_async(
    port: &Path,
    dir: &Path,
    lock: &mut Option<PortLock>,
) -> Result<Result<(), String>> {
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
pub(super) fn release_lock(lock: Option<PortLock>) {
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
/// ([`PortBusy`](super::errors::PortBusy), exit 75), never waited for.
pub(super) async fn open_when_present(
    settings: &PortSettings,
    wait: Option<Duration>,
    shutdown: &Shutdown,
    service: &Service,
    beat: &Beat,
    lock_dir: &Path,
    lock: &mut Option<PortLock>,
) -> Result<Option<SerialSource>> {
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
                        service.status_now(&format!("waiting for {path} to appear"));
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
pub(super) async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> T + Send + 'static,
) -> Result<T> {
    tokio::task::spawn_blocking(f)
        .await
        .context("a blocking task failed")
}
