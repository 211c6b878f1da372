//! The live commands: `record`, `recover`, `ports` and `demo` (a simulated IMU on a
//! pseudo-terminal, recorded and calibrated as `record` would).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};
use serialport::SerialPort;

use imu_dumper::calib::CalibOptions;
use imu_dumper::daemon::notify::{self, Beats, Service};
use imu_dumper::daemon::sessions;
use imu_dumper::io::journal;
use imu_dumper::io::outputs::OutputPlan;
use imu_dumper::recorder::poses::{Session, SessionConfig};
use imu_dumper::recorder::wirecheck::WireNotice;
use imu_dumper::recorder::{
    self, display, timebase, Progress, RecordOptions, RecordOutcome, SavePolicy,
};
use imu_dumper::serial::lock::{default_lock_dir, LockError, PortLock};
use imu_dumper::serial::reader::{ByteSource, SerialSource};
use imu_dumper::serial::{ports::list_ports, PortSettings, SerialError};
use imu_dumper::shutdown::Shutdown;
use imu_dumper::sim::stream::{self, Damage};
use imu_dumper::sim::{simulated_session, SimChoice};
use imu_dumper::wire::diagnose::grouped;

use super::args::{
    DemoArgs, FormatArg, PortArgs, RecordArgs, RecoverArgs, RecoverPolicy, SimWireArgs, WireArgs,
};
use super::errors::{lock_failed, CalibFailed, DeviceMissing};
use super::stream::pace;
use super::summary::{print_summary, print_warnings};
use super::wire::{stream_format, wire_format};

fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the async runtime")
}

fn port_settings(p: &PortArgs) -> Result<PortSettings> {
    let path = p.port.as_ref().ok_or_else(|| {
        anyhow::anyhow!("no serial port: pass --port or set port.path in the configuration file")
    })?;
    let mut s = PortSettings::new(path);
    s.baud = p.baud;
    s.data_bits = p.data_bits.parse().context("--data-bits")?;
    s.parity = p.parity.parse().context("--parity")?;
    s.stop_bits = p.stop_bits.parse().context("--stop-bits")?;
    s.flow_control = p.flow.parse().context("--flow")?;
    Ok(s)
}

/// Now as `YYYY-MM-DDTHH:MM:SSZ`.
fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    let (y, m, d, h, mi, s) = sessions::civil_utc(secs);
    format!("{y:04}-{m:02}-{d:02}T{h:02}:{mi:02}:{s:02}Z")
}

/// Device path, by-id name and USB serial number where the system knows them.
fn provenance(port: &Path, format: &str) -> serde_json::Value {
    let canon = std::fs::canonicalize(port).unwrap_or_else(|_| port.to_path_buf());
    let info = list_ports()
        .into_iter()
        .find(|p| p.path == canon || p.by_id.as_deref() == Some(port));
    serde_json::json!({
        "device": port.display().to_string(),
        "device_resolved": canon.display().to_string(),
        "by_id": info.as_ref().and_then(|i| i.by_id.as_ref()).map(|p| p.display().to_string()),
        "usb_serial_number": info.as_ref().and_then(|i| i.serial_number.clone()),
        "wire_format": format,
        "date_utc": utc_now(),
        "tool_version": env!("CARGO_PKG_VERSION"),
    })
}

/// A wire notice as a log line: the format `--format auto` chose, the diagnosis of bytes that
/// decode to nothing (a warning), samples arriving after that.
fn log_wire(n: &WireNotice) {
    match n {
        WireNotice::Chosen { detected, .. } => tracing::info!("wire format: {detected} (auto)"),
        WireNotice::NoSamples {
            diagnosis,
            for_s,
            bytes,
            repeat: false,
        } => tracing::warn!(
            "no sample in the first {for_s:.1} s of the stream ({} bytes): {diagnosis}",
            grouped(*bytes)
        ),
        WireNotice::NoSamples {
            diagnosis,
            for_s,
            bytes,
            repeat: true,
        } => tracing::warn!(
            "still no sample after {for_s:.0} s of the stream ({} bytes): {diagnosis}",
            grouped(*bytes)
        ),
        WireNotice::Flowing { after_s } => {
            tracing::info!("samples are arriving now (after {after_s:.1} s of bytes without one)")
        }
    }
}

/// The pose tracker's settings with the datasheet scales a wire format implies (WitMotion) as
/// its initial guesses.
fn with_nominal(mut cfg: SessionConfig, scales: Option<(f64, f64)>) -> SessionConfig {
    if let Some((acc, gyr)) = scales {
        cfg.acc_scale = Some(acc);
        cfg.gyr_scale = Some(gyr);
        cfg.acc_offset_counts = Some(0.0);
    }
    cfg
}

/// Progress as log lines (the terminal timer builds on the same messages).
fn log_progress() -> impl FnMut(&Progress) {
    let mut n: usize = 0;
    let mut last_t = f64::NEG_INFINITY;
    let mut first = true;
    move |p| match p {
        Progress::Samples(s) => {
            if first && !s.is_empty() {
                tracing::info!("receiving samples");
                first = false;
            }
            n += s.len();
            if let Some(last) = s.last() {
                if last.t_s - last_t >= 10.0 {
                    tracing::info!("{n} samples, t = {:.1} s", last.t_s);
                    last_t = last.t_s;
                }
            }
        }
        Progress::Disconnected(why) => {
            tracing::warn!("device unplugged ({why}): waiting for it, everything recorded is kept")
        }
        Progress::Reconnected => tracing::info!("device back: recording continues"),
        Progress::Ended(exit) => tracing::info!("input ended: {exit:?}"),
        Progress::GaveUp(after) => tracing::warn!(
            "the device stayed unplugged for {:.0} s: ending the session",
            after.as_secs_f64()
        ),
        // The recorder logs these itself.
        Progress::JournalDown { .. }
        | Progress::JournalRestored { .. }
        | Progress::WriteTrouble(_) => {}
        Progress::Wire(w) => log_wire(w),
        Progress::FirstSample | Progress::Stopping | Progress::Calibrating => {}
    }
}

fn handle_journal(acc: &Path, gyr: &Path, policy: RecoverPolicy) -> Result<()> {
    let Some(j) = journal::find_journal(acc) else {
        return Ok(());
    };
    let ask = policy == RecoverPolicy::Ask && std::io::stdin().is_terminal();
    let go = match policy {
        RecoverPolicy::Auto => true,
        RecoverPolicy::Never => false,
        RecoverPolicy::Ask if ask => {
            eprint!(
                "{} holds an interrupted recording. Recover it into {} and {} first? [y/N] ",
                j.display(),
                acc.display(),
                gyr.display()
            );
            let _ = std::io::stderr().flush();
            let mut line = String::new();
            std::io::stdin().read_line(&mut line).is_ok() && line.trim().eq_ignore_ascii_case("y")
        }
        RecoverPolicy::Ask => false,
    };
    if !go {
        anyhow::bail!(
            "{} holds an interrupted recording: run `imu-dumper recover --acc-file {}` or pass --recover=auto",
            j.display(),
            acc.display()
        );
    }
    let r = journal::recover(&j, None).context("recovering the interrupted recording")?;
    tracing::info!(
        "recovered {} samples of the interrupted recording into {} and {}",
        r.samples.len(),
        r.acc_path.display(),
        r.gyr_path.display()
    );
    Ok(())
}

fn report(outcome: &RecordOutcome, acc: &Path, gyr: &Path) -> Result<()> {
    println!(
        "recording: {} samples in {} and {} ({} checksum errors, {} skipped lines, {} disconnects)",
        outcome.samples,
        acc.display(),
        gyr.display(),
        outcome.decode.checksum_errors,
        outcome.decode.skipped_lines,
        outcome.disconnects
    );
    match &outcome.calibration {
        None => Ok(()),
        Some(Ok(o)) => {
            print_warnings(o);
            print_summary(&o.report);
            Ok(())
        }
        Some(Err(e)) => Err(
            anyhow::Error::new(CalibFailed(e.to_string())).context(format!(
                "the recording is kept in {} and {}; the calibration failed",
                acc.display(),
                gyr.display()
            )),
        ),
    }
}

/// Progress through the pose tracker and the terminal timer (or plain lines without a
/// terminal), mirrored to the service manager's status; with `auto_stop`, a finished session
/// stops the recording as Ctrl-C would.
fn tracker_progress(
    cfg: SessionConfig,
    shutdown: Shutdown,
    service: Service,
) -> impl FnMut(&Progress) {
    let auto_stop = cfg.auto_stop;
    let mut session = Session::new(cfg.clone());
    let mut display = display::Display::stdout();
    let mut stopping = false;
    let mut rate_warned = false;
    // A lasting fault shown on the terminal and prefixed to `STATUS=` until it clears.
    let mut alert: Option<String> = None;
    let mut trouble_said: Option<String> = None;
    let status_line = |alert: &Option<String>, summary: String| match alert {
        Some(a) => format!("{a} | {summary}"),
        None => summary,
    };
    move |p| match p {
        Progress::FirstSample => {
            tracing::info!("receiving samples");
            service.status(&session.status().summary());
            service.first_sample();
        }
        Progress::Samples(batch) => {
            for s in batch {
                if let Some(ev) = session.push(s) {
                    display.event(&ev);
                }
                while let Some(ev) = session.poll_event() {
                    display.event(&ev);
                }
            }
            let st = session.status();
            if let Some(hz) = st.rate_hz.filter(|hz| *hz < timebase::DEFAULT_MIN_RATE_HZ) {
                if !rate_warned {
                    rate_warned = true;
                    display.message(&format!(
                        "{hz:.1} Hz: set the module to at least {:.0} Hz for a calibration",
                        timebase::DEFAULT_MIN_RATE_HZ
                    ));
                }
            }
            display.update(&st, Instant::now());
            service.status(&status_line(&alert, st.summary()));
            if auto_stop && st.should_stop && !stopping {
                stopping = true;
                display.message("enough poses with good coverage: stopping");
                shutdown.trigger();
            }
        }
        Progress::Disconnected(why) => {
            let line = format!("device unplugged ({why}), waiting: everything recorded is kept");
            display.message(&line);
            service.status_now("device unplugged, waiting");
        }
        Progress::Reconnected => {
            display.message("device back: recording continues");
            service.status_now(&session.status().summary());
        }
        Progress::GaveUp(after) => display.message(&format!(
            "the device stayed unplugged for {:.0} s: ending the session",
            after.as_secs_f64()
        )),
        Progress::Ended(_) => display.finish(),
        Progress::Stopping => {
            display.finish();
            service.stopping("stopping: writing the recording");
        }
        Progress::Calibrating => service.stopping("calibrating"),
        Progress::JournalDown { reason, .. } => {
            let a = format!("CRASH PROTECTION OFF, journal: {reason}");
            display.set_alert(Some(&a));
            display.update(&session.status(), Instant::now());
            alert = Some(a);
            service.status_now(&status_line(&alert, session.status().summary()));
        }
        Progress::JournalRestored { .. } => {
            alert = None;
            display.set_alert(None);
            display.message("journal written again: crash protection is back");
            service.status_now(&session.status().summary());
        }
        Progress::WriteTrouble(t) => {
            // Each new problem once on the terminal (the log repeats it); every try in STATUS=.
            if trouble_said.as_deref() != Some(t.problem.as_str()) {
                display.message(&t.to_string());
                trouble_said = Some(t.problem.clone());
            }
            service.stopping(&format!(
                "cannot write the recording: {}; retrying, fallback in {:.0} s",
                t.problem,
                t.fallback_in.as_secs_f64()
            ));
        }
        // On a terminal the display says it (log lines would break its redraw); otherwise the
        // log does. The service status says it either way.
        Progress::Wire(n) => match n {
            WireNotice::Chosen { detected, format } => {
                if display.is_terminal() {
                    display.message(&format!("wire format: {detected} (auto)"));
                } else {
                    log_wire(n);
                }
                // Nothing was tracked yet: the tracker starts again with the format's scales.
                let scales = imu_dumper::wire::decoder(format).nominal_scales();
                if scales.is_some() {
                    session = Session::new(with_nominal(cfg.clone(), scales));
                }
            }
            WireNotice::NoSamples {
                diagnosis,
                for_s,
                bytes,
                ..
            } => {
                if display.is_terminal() {
                    let lines = display::no_sample_lines(diagnosis, *for_s, *bytes);
                    display.show(lines, Instant::now());
                } else {
                    log_wire(n);
                }
                service.status_now(&format!("no sample: {diagnosis}"));
            }
            WireNotice::Flowing { .. } => {
                if display.is_terminal() {
                    display.message("samples are arriving now");
                } else {
                    log_wire(n);
                }
            }
        },
    }
}

/// Make `held` the lock of the device `port` resolves to now: kept when it already is that
/// device's, else released and the new device locked (until the port first opens, the lock
/// follows the path: the real device is known only once the path resolves). `Ok(Err(message))`:
/// the path does not resolve, the device is not there (yet); `held` is kept then.
fn relock(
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
/// busy device is [`PortBusy`](super::errors::PortBusy) (exit 6).
async fn relock_async(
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
fn release_lock(lock: Option<PortLock>) {
    if let Some(l) = lock {
        let file = l.lock_file().to_path_buf();
        match l.release() {
            Ok(()) => tracing::debug!("released {}", file.display()),
            Err(e) => tracing::warn!("releasing the port lock: {e}"),
        }
    }
}

/// Lock the device and open the port, waiting up to `wait` for it to appear (polled every half
/// second); `None` when a stop was requested first. The device is locked in `lock_dir` before
/// every open, into `lock`, which the session keeps (reopens after a replug included); a device
/// another process holds is an error at once ([`PortBusy`](super::errors::PortBusy), exit 6),
/// never waited for.
async fn open_when_present(
    settings: &PortSettings,
    wait: Duration,
    shutdown: &Shutdown,
    service: &Service,
    lock_dir: &Path,
    lock: &mut Option<PortLock>,
) -> Result<Option<SerialSource>> {
    let start = Instant::now();
    let mut said: Option<String> = None;
    loop {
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
            Ok(s) => return Ok(Some(s)),
            Err(msg) => {
                if start.elapsed() >= wait {
                    return Err(DeviceMissing {
                        path: settings.path.display().to_string(),
                        waited_s: start.elapsed().as_secs_f64(),
                        last: msg,
                    }
                    .into());
                }
                if said.as_deref() != Some(msg.as_str()) {
                    tracing::warn!(
                        "waiting up to {:.0} s for the device: {msg}",
                        wait.as_secs_f64()
                    );
                    service.status_now(&format!(
                        "waiting for {} to appear",
                        settings.path.display()
                    ));
                    said = Some(msg);
                }
            }
        }
        tokio::select! {
            _ = shutdown.requested(1) => return Ok(None),
            _ = tokio::time::sleep(Duration::from_millis(500)) => {}
        }
    }
}

/// What the stop does when the files cannot be written (`--write-retry-timeout`,
/// `--fallback-dir`).
fn save_policy(a: &RecordArgs) -> SavePolicy {
    SavePolicy {
        // Validated finite and >= 0 with the configuration.
        retry_timeout: Duration::from_secs_f64(a.write_retry_timeout.max(0.0)),
        fallback_dir: a
            .fallback_dir
            .clone()
            .unwrap_or_else(|| std::env::temp_dir().join("imu-dumper-fallback")),
    }
}

/// Where `record` was told to record: two named files, or session folders under a root.
#[derive(Debug, Clone)]
enum Dest {
    Files(PathBuf, PathBuf),
    Sessions(PathBuf),
}

/// Run file-system or device work that ends on a blocking thread, never on an async worker.
async fn blocking<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> Result<T> {
    tokio::task::spawn_blocking(f)
        .await
        .context("a blocking task failed")
}

/// Where a recording goes: files named on the command line, or a new session folder.
struct Targets {
    acc: PathBuf,
    gyr: PathBuf,
    /// `(root, session folder)` in sessions mode.
    session: Option<(PathBuf, PathBuf)>,
}

/// The sessions root: `--sessions-dir`, else systemd's `$STATE_DIRECTORY` (the first, when
/// several are listed).
fn sessions_root(a: &RecordArgs) -> Option<PathBuf> {
    a.sessions_dir.clone().or_else(|| {
        std::env::var_os("STATE_DIRECTORY")
            .and_then(|v| std::env::split_paths(&v).next())
            .filter(|p| !p.as_os_str().is_empty())
    })
}

/// Recover the journals that interrupted sessions left in `root` (a crash, a kill -9, a power
/// cut): their files are written as a clean stop would have written them.
fn recover_sessions(root: &Path, policy: RecoverPolicy) {
    for dir in sessions::interrupted_sessions(root) {
        let acc = dir.join(sessions::ACC_FILE);
        if policy != RecoverPolicy::Auto {
            tracing::warn!(
                "{} holds an interrupted session: run `imu-dumper recover --acc-file {}`",
                dir.display(),
                acc.display()
            );
            continue;
        }
        let Some(j) = journal::find_journal(&acc) else {
            continue;
        };
        match journal::recover(&j, None) {
            Ok(r) => tracing::info!(
                "recovered {} samples of the interrupted session {} (calibrate it with `imu-dumper calibrate --acc-file {} --gyr-file {}`)",
                r.samples.len(),
                dir.display(),
                r.acc_path.display(),
                r.gyr_path.display()
            ),
            Err(e) => tracing::error!(
                "cannot recover the interrupted session {}: {e:#}",
                dir.display()
            ),
        }
    }
}

/// Relative output paths live in the session folder in sessions mode.
fn in_session(p: &Option<PathBuf>, t: &Targets) -> Option<PathBuf> {
    p.as_ref().map(|p| match &t.session {
        Some((_, dir)) if p.is_relative() => dir.join(p),
        _ => p.clone(),
    })
}

fn record_with(
    source: impl ByteSource + 'static,
    opts: RecordOptions,
    shutdown: Shutdown,
    on_progress: impl FnMut(&Progress),
) -> Result<RecordOutcome> {
    let rt = runtime()?;
    let out = rt.block_on(recorder::record(source, opts, shutdown, on_progress))?;
    Ok(out)
}

pub fn record(a: &RecordArgs, shutdown: Shutdown) -> Result<()> {
    let service = Service::from_env();
    let lock_dir = a.port.lock_dir.clone().unwrap_or_else(default_lock_dir);
    let rt = runtime()?;
    // The session's port lock: taken by record_session, released here once the runtime is done
    // with it (on every way out of the session, errors included).
    let mut lock: Option<PortLock> = None;
    let r = rt.block_on(async {
        let beats = Beats::default();
        let supervisor = tokio::spawn(
            service
                .clone()
                .supervise(beats.clone(), notify::watchdog_interval()),
        );
        let r = record_session(a, shutdown, &service, beats, &lock_dir, &mut lock).await;
        let last = match &r {
            Ok(Some(line)) => line.clone(),
            Ok(None) => "stopped before the device appeared".to_owned(),
            Err(e) => format!("failed: {e:#}"),
        };
        service.status_now(&last);
        supervisor.abort();
        r.map(|_| ())
    });
    release_lock(lock);
    r
}

/// One session; the final status line on success.
async fn record_session(
    a: &RecordArgs,
    shutdown: Shutdown,
    service: &Service,
    beats: Beats,
    lock_dir: &Path,
    lock: &mut Option<PortLock>,
) -> Result<Option<String>> {
    let settings = port_settings(&a.port)?;
    let (format, stamper) = wire_format(&a.wire)?;
    let dest = match (&a.acc_file, &a.gyr_file) {
        (Some(acc), Some(gyr)) => Dest::Files(acc.clone(), gyr.clone()),
        _ => Dest::Sessions(sessions_root(a).ok_or_else(|| {
            anyhow::anyhow!(
                "nowhere to record: pass --acc-file and --gyr-file, or --sessions-dir (output.sessions_dir in the configuration file)"
            )
        })?),
    };
    // A device that is there already is locked first: a second recorder then stops before it
    // touches any file (it would look at the first one's live journal as an interrupted
    // session's). One that is not there yet is locked when it appears (below).
    if let Err(not_there) = relock_async(&settings.path, lock_dir, lock).await? {
        tracing::debug!("not locked yet: {not_there}");
    }
    // File system work (journal recovery may rewrite whole recordings, a terminal prompt may
    // wait for an answer) stays off the async workers.
    let (prep_dest, policy) = (dest.clone(), a.recover);
    blocking(move || match &prep_dest {
        Dest::Sessions(root) => {
            recover_sessions(root, policy);
            Ok(())
        }
        Dest::Files(acc, gyr) => handle_journal(acc, gyr, policy),
    })
    .await??;
    let wait = Duration::from_secs_f64(a.port.wait_device.max(0.0));
    let Some(source) =
        open_when_present(&settings, wait, &shutdown, service, lock_dir, lock).await?
    else {
        return Ok(None);
    };
    tracing::info!("recording from {}", source.describe());
    let targets = match dest {
        Dest::Files(acc, gyr) => Targets {
            acc,
            gyr,
            session: None,
        },
        Dest::Sessions(root) => {
            let now = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .map(|d| d.as_secs() as i64)
                .unwrap_or(0);
            let r = root.clone();
            let dir = blocking(move || sessions::create_session(&r, now))
                .await?
                .with_context(|| format!("creating a session folder in {}", root.display()))?;
            tracing::info!("session folder {}", dir.display());
            Targets {
                acc: dir.join(sessions::ACC_FILE),
                gyr: dir.join(sessions::GYR_FILE),
                session: Some((root, dir)),
            }
        }
    };
    // Datasheet scales the format implies (WitMotion): the tracker's initial guesses.
    let nominal = imu_dumper::wire::decoder(&format).nominal_scales();
    let fmt_name = match a.wire.format {
        FormatArg::Text => format!("text ({})", a.wire.columns),
        FormatArg::Witmotion => "witmotion".to_string(),
        FormatArg::Auto => format!("auto: text ({}) or witmotion", a.wire.columns),
    };
    let mut plan = OutputPlan::beside(&targets.acc, &targets.gyr, &a.suffix, None);
    plan.plot = in_session(&a.plot, &targets);
    plan.ini = in_session(&a.ini, &targets);
    plan.ini_g_line = a.ini_g_line;
    let opts = RecordOptions {
        acc_file: targets.acc.clone(),
        gyr_file: targets.gyr.clone(),
        format,
        stamper,
        calibrate: (!a.no_calibrate).then(|| a.calib.to_options()),
        outputs: Some(plan.clone()),
        provenance: {
            // Reads sysfs and /dev/serial/by-id.
            let path = settings.path.clone();
            blocking(move || provenance(&path, &fmt_name)).await?
        },
        overwrite: a.overwrite,
        unplugged_timeout: (a.port.unplugged_timeout > 0.0)
            .then(|| Duration::from_secs_f64(a.port.unplugged_timeout)),
        beats,
        save: save_policy(a),
    };
    let calib_opts = a.calib.to_options();
    let mut scfg = SessionConfig::from_calib_options(&calib_opts);
    scfg.t_wait_s = a.t_wait;
    scfg.target_poses = a.poses;
    scfg.warmup_s = a.warmup;
    scfg.auto_stop = a.auto_stop;
    let scfg = with_nominal(scfg, nominal);
    let progress = tracker_progress(scfg, shutdown.clone(), service.clone());
    let out = recorder::record(source, opts, shutdown, progress).await?;
    report(&out, &targets.acc, &targets.gyr)?;
    if out.calibration.is_none() {
        return Ok(Some(format!(
            "done: recording in {} (not calibrated)",
            targets.acc.display()
        )));
    }
    let (acc_params, gyr_params) = (&plan.acc_params, &plan.gyr_params);
    if let Some((root, dir)) = &targets.session {
        let (r, d) = (root.clone(), dir.clone());
        blocking(move || sessions::point_latest(&r, &d))
            .await?
            .with_context(|| format!("pointing {}/latest at {}", root.display(), dir.display()))?;
        tracing::info!("{}/latest -> {}", root.display(), dir.display());
    }
    Ok(Some(format!(
        "done: parameters in {} and {}",
        acc_params.display(),
        gyr_params.display()
    )))
}

pub fn recover(a: &RecoverArgs) -> Result<()> {
    let targets = a.gyr_file.as_deref().map(|g| (a.acc_file.as_path(), g));
    let r = journal::recover(&a.acc_file, targets).context("recovering")?;
    println!(
        "recovered {} samples into {} and {} ({} torn bytes dropped)",
        r.samples.len(),
        r.acc_path.display(),
        r.gyr_path.display(),
        r.torn_bytes
    );
    Ok(())
}

pub fn ports() -> Result<()> {
    let ports = list_ports();
    if ports.is_empty() {
        println!("no serial ports found");
    }
    for p in ports {
        println!("{p}");
    }
    Ok(())
}

pub fn demo(a: &DemoArgs, shutdown: Shutdown) -> Result<()> {
    let rate = 200.0;
    let out = simulated_session(&SimChoice::calibration(rate, a.seed))
        .context("setting up the simulation")?;
    let fmt = stream_format(&SimWireArgs {
        format: a.format,
        columns: "t,ax,ay,az,gx,gy,gz".into(),
        time_unit: "us".into(),
    })?;
    // The recorder is told nothing of it: it recognises the format as `record` does by default.
    let wire = WireArgs {
        format: FormatArg::Auto,
        columns: "t,ax,ay,az,gx,gy,gz".into(),
        time_unit: "us".into(),
    };
    let s = stream::encode(&out.recording, &fmt, &Damage::default(), 0.01, 12.345, 25.0);
    let (mut master, slave) = serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
    let slave_path = PathBuf::from(slave.name().unwrap_or_default());
    std::fs::create_dir_all(&a.out_dir)
        .with_context(|| format!("creating {}", a.out_dir.display()))?;
    let acc = a.out_dir.join("acc.txt");
    let gyr = a.out_dir.join("gyr.txt");
    let duration = out.recording.duration_s();
    println!(
        "demo: simulated IMU on {} ({} samples, {:.0} s of session replayed at {}x)",
        slave_path.display(),
        out.recording.len(),
        duration,
        a.speed
    );
    let (format, stamper) = wire_format(&wire)?;
    let opts = RecordOptions {
        acc_file: acc.clone(),
        gyr_file: gyr.clone(),
        format,
        stamper,
        calibrate: Some(CalibOptions::default()),
        outputs: Some(OutputPlan::beside(&acc, &gyr, "params", None)),
        unplugged_timeout: None,
        beats: Beats::default(),
        provenance: serde_json::json!({"device": slave_path.display().to_string(), "simulated": true, "seed": a.seed, "date_utc": utc_now(), "tool_version": env!("CARGO_PKG_VERSION")}),
        overwrite: true,
        save: SavePolicy {
            retry_timeout: Duration::from_secs(600),
            fallback_dir: std::env::temp_dir().join("imu-dumper-fallback"),
        },
    };
    // One recorder per device, as for `record` (held to the end of the demo).
    let lock_dir = a.lock_dir.clone().unwrap_or_else(default_lock_dir);
    let lock = PortLock::acquire(&slave_path, &lock_dir).map_err(lock_failed)?;
    let source = SerialSource::open(PortSettings::new(&slave_path))?;
    let speed = a.speed;
    let writer_stop = shutdown.clone();
    let trigger = shutdown.clone();
    let writer = std::thread::spawn(move || -> std::io::Result<()> {
        let r = pace(&mut master, &s, speed, &|| writer_stop.count() > 0);
        // Let the recorder drain what is in flight, then stop it as Ctrl-C would.
        std::thread::sleep(Duration::from_millis(700));
        trigger.trigger();
        drop(slave);
        r
    });
    let outcome = record_with(source, opts, shutdown, log_progress())?;
    writer
        .join()
        .map_err(|_| anyhow::anyhow!("the simulated IMU thread failed"))?
        .context("streaming the simulated session")?;
    release_lock(Some(lock));
    report(&outcome, &acc, &gyr)?;
    if let Some(Ok(o)) = &outcome.calibration {
        let est = o.calibration;
        let truth = out.truth;
        println!("\nrecovered vs simulated truth:");
        for (name, e, t) in [("acc", est.acc, truth.acc), ("gyr", est.gyr, truth.gyr)] {
            println!(
                "  {name} scale  {:>12.6e} {:>12.6e} {:>12.6e}\n  {name} truth  {:>12.6e} {:>12.6e} {:>12.6e}",
                e.scale.x, e.scale.y, e.scale.z, t.scale.x, t.scale.y, t.scale.z
            );
            let errs = imu_dumper::eval::triad_errors(&e, &t);
            println!(
                "  {name} error: scale {:.0} {:.0} {:.0} ppm, misalignment up to {:.4} deg",
                errs.scale_ppm[0], errs.scale_ppm[1], errs.scale_ppm[2], errs.max_misalignment_deg
            );
        }
    }
    Ok(())
}
