//! The live commands: `record`, `recover`, `ports` and `demo` (a simulated IMU on a
//! pseudo-terminal, recorded and calibrated as `record` would).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};

use imu_dumper::calib::CalibError;
use imu_dumper::daemon::notify::{self, Beats, Service};
use imu_dumper::daemon::sessions;
use imu_dumper::io::journal;
use imu_dumper::io::outputs::{self, OutputPlan};
use imu_dumper::recorder::poses::SessionConfig;
use imu_dumper::recorder::target;
use imu_dumper::recorder::{
    self, Progress, RecordOptions, RecordOutcome, SavePolicy, SessionPaths,
};
use imu_dumper::serial::lock::{default_lock_dir, PortLock};
use imu_dumper::serial::reader::ByteSource;
use imu_dumper::serial::{ports::list_ports, PortSettings};
use imu_dumper::session::guide::Guide;
use imu_dumper::session::port::{blocking, open_when_present, release_lock, relock_async};
use imu_dumper::session::socket::{self, End};
use imu_dumper::session::tracker::{with_nominal, Tracker};
use imu_dumper::session::{summary, Outlets};
use imu_dumper::shutdown::Shutdown;

use super::args::{FormatArg, PortArgs, RecordArgs, RecoverArgs, RecoverPolicy};
use super::errors::{exit_code, CalibFailed};
use super::wire::wire_format;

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
pub(super) fn utc_now() -> String {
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
        "recovered {} samples of the interrupted recording into {} and {}{}",
        r.samples.len(),
        r.acc_path.display(),
        r.gyr_path.display(),
        recovered_mag(&r)
    );
    Ok(())
}

/// `, 12 magnetometer readings into M` after a recovery that wrote them (else nothing).
fn recovered_mag(r: &journal::Recovered) -> String {
    match &r.mag_path {
        Some(m) => format!(
            ", {} magnetometer readings into {}",
            r.mag.len(),
            m.display()
        ),
        None => String::new(),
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

/// Where a recording goes: files named on the command line, or a new session folder.
struct Targets {
    acc: PathBuf,
    gyr: PathBuf,
    /// Written only when magnetometer readings arrive.
    mag: PathBuf,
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
                "recovered {} samples{} of the interrupted session {} (calibrate it with `imu-dumper calibrate --acc-file {} --gyr-file {}`)",
                r.samples.len(),
                recovered_mag(&r),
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

pub(super) fn record_with(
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
    let watch = a.port.port.as_deref().and_then(|p| publish(p, None));
    let mut outlets = Outlets::new(service.clone(), watch, a.bell);
    // What the session says at its end, for its watchers too.
    let mut said = Vec::new();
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
        let r = record_session(
            a,
            shutdown,
            &mut outlets,
            &mut said,
            beats,
            &lock_dir,
            &mut lock,
        )
        .await;
        supervisor.abort();
        r
    });
    release_lock(lock);
    let last = match &r {
        Ok(Some(line)) => line.clone(),
        Ok(None) => "stopped before the device appeared".to_owned(),
        Err(e) => format!("failed: {e:#}"),
    };
    said.push(last.clone());
    outlets.end(&last, end_of(said, r.as_ref().map(|_| ())));
    r.map(|_| ())
}

/// How a session ended, for its watchers: what it said, and its exit status and error.
pub(super) fn end_of(summary: Vec<String>, r: Result<(), &anyhow::Error>) -> End {
    match r {
        Ok(()) => End {
            summary,
            exit_status: 0,
            error: None,
        },
        Err(e) => End {
            summary,
            exit_status: exit_code(e),
            error: Some(format!("{e:#}")),
        },
    }
}

/// The session's watch socket, when one can be opened (a session without one still records).
pub(super) fn publish(port: &Path, name: Option<&str>) -> Option<socket::Publisher> {
    let started = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    match socket::publish(port, name, started) {
        Ok(p) => {
            tracing::debug!("watch socket {}", p.path().display());
            Some(p)
        }
        Err(e) => {
            tracing::warn!("no watch socket, `imu-dumper watch` cannot follow this session: {e}");
            None
        }
    }
}

/// The summary after a recording: samples, decode counts, the calibration (or why not),
/// printed and kept in `said`.
pub(super) fn report(
    outcome: &RecordOutcome,
    acc: &Path,
    gyr: &Path,
    said: &mut Vec<String>,
) -> Result<()> {
    let line = summary::recording_line(outcome, acc, gyr);
    println!("{line}");
    said.push(line);
    match &outcome.calibration {
        None => Ok(()),
        Some(Ok(o)) => {
            for w in summary::warning_lines(o) {
                tracing::warn!("{w}");
                said.push(format!("warning: {w}"));
            }
            for l in summary::calibration_lines(&o.report) {
                println!("{l}");
                said.push(l);
            }
            report_mag(outcome, said);
            Ok(())
        }
        // A cancel (a second stop signal) stays a cancel: exit 130, not "not possible".
        Some(Err(CalibError::Cancelled)) => {
            Err(anyhow::Error::new(CalibError::Cancelled).context(format!(
                "the recording is kept in {} and {}; the calibration was cancelled",
                acc.display(),
                gyr.display()
            )))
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

/// The magnetometer's calibration, when the session had readings: its warnings and lines, or
/// why it could not be made (the acc/gyr result stands; the readings stay in their file for
/// `calibrate --mag-file` later).
fn report_mag(outcome: &RecordOutcome, said: &mut Vec<String>) {
    match &outcome.mag_calibration {
        None => {}
        Some(Ok(m)) => {
            for w in summary::warning_lines_of(&m.warnings) {
                tracing::warn!("{w}");
                said.push(format!("warning: {w}"));
            }
            for l in summary::mag_lines(m, None) {
                println!("{l}");
                said.push(l);
            }
        }
        Some(Err(e)) => {
            let file = outcome.mag_file.as_ref().map_or(String::new(), |p| {
                format!(" (the readings are kept in {})", p.display())
            });
            let line = format!("the magnetometer could not be calibrated: {e}{file}");
            tracing::warn!("{line}");
            said.push(format!("warning: {line}"));
        }
    }
}

/// The final calibration against the targets: logged, and kept in `said`.
pub(super) fn warn_targets(
    outcome: &RecordOutcome,
    goal: &target::Targets,
    said: &mut Vec<String>,
) {
    if let Some((info, warn)) = summary::target_lines(outcome, goal) {
        tracing::info!("{info}");
        said.push(info);
        if let Some(w) = warn {
            tracing::warn!("{w}");
            said.push(format!("warning: {w}"));
        }
    }
}

/// One session; the final status line on success.
async fn record_session(
    a: &RecordArgs,
    shutdown: Shutdown,
    outlets: &mut Outlets,
    said: &mut Vec<String>,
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
    // Set up: from here on nothing a start job should wait for remains (the device may never
    // come), so the service is ready; STATUS= says what it waits for.
    outlets.status_now(&format!("opening {}", settings.path.display()));
    outlets.service().ready(&beats);
    // Validated with the configuration: finite and >= 0, or infinite for "no limit".
    let wait = a
        .port
        .wait_device
        .is_finite()
        .then(|| Duration::from_secs_f64(a.port.wait_device.max(0.0)));
    let Some(source) = open_when_present(
        &settings,
        wait,
        &shutdown,
        outlets,
        &beats.waiting,
        lock_dir,
        lock,
    )
    .await?
    else {
        return Ok(None);
    };
    outlets.service().recording(&beats);
    outlets.opened();
    tracing::info!("recording from {}", source.describe());
    if let Some((name, path)) = outlets.watch_socket() {
        tracing::info!(
            "watch this session from any terminal: imu-dumper watch {name} (socket {})",
            path.display()
        );
    }
    let targets = match dest {
        Dest::Files(acc, gyr) => {
            let paths = SessionPaths::new(acc, gyr, a.mag_file.clone());
            Targets {
                acc: paths.acc,
                gyr: paths.gyr,
                mag: paths.mag,
                session: None,
            }
        }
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
            let mut t = Targets {
                acc: dir.join(sessions::ACC_FILE),
                gyr: dir.join(sessions::GYR_FILE),
                mag: dir.join(sessions::MAG_FILE),
                session: Some((root, dir)),
            };
            if let Some(m) = in_session(&a.mag_file, &t) {
                t.mag = m;
            }
            t
        }
    };
    // Datasheet scales the format implies (WitMotion): the tracker's initial guesses.
    let nominal = imu_dumper::wire::decoder(&format).nominal_scales();
    let fmt_name = match a.wire.format {
        FormatArg::Text => format!("text ({})", a.wire.columns),
        FormatArg::Witmotion => "witmotion".to_string(),
        FormatArg::Mavlink => format!("mavlink (IMU {})", a.wire.imu_index),
        FormatArg::Auto => format!("auto: text ({}), witmotion or mavlink", a.wire.columns),
    };
    let mut plan = OutputPlan::beside(&targets.acc, &targets.gyr, &a.suffix, None);
    plan.mag_params = Some(outputs::with_suffix(&targets.mag, &a.suffix));
    plan.plot = in_session(&a.plot, &targets);
    plan.ini = in_session(&a.ini, &targets);
    plan.ini_g_line = a.ini_g_line;
    let opts = RecordOptions {
        acc_file: targets.acc.clone(),
        gyr_file: targets.gyr.clone(),
        mag_file: targets.mag.clone(),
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
        mavlink_rate_hz: a.wire.mavlink_rate,
    };
    let calib_opts = a.calib.to_options();
    let mut scfg = SessionConfig::from_calib_options(&calib_opts);
    scfg.t_wait_s = a.t_wait;
    scfg.target_poses = a.poses;
    scfg.warmup_s = a.warmup;
    scfg.auto_stop = a.auto_stop;
    let scfg = with_nominal(scfg, nominal);
    let goal = target::Targets {
        acc_scale_ppm: a.target_acc_ppm,
        gyr_scale_ppm: a.target_gyr_ppm,
        // `--poses 10` alone is a short session, not a contradiction with the default 18.
        min_poses: a.min_poses.min(a.poses),
        max_poses: a.poses,
    };
    let guide = Guide::new(goal, (!a.no_calibrate).then_some(calib_opts));
    let mut tracker = Tracker::new(scfg, guide, shutdown.clone(), outlets)
        .with_rate_request(a.wire.mavlink_rate.is_some());
    let out = recorder::record(source, opts, shutdown, |p| tracker.on(p)).await?;
    drop(tracker);
    report(&out, &targets.acc, &targets.gyr, said)?;
    warn_targets(&out, &goal, said);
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
    let r = journal::recover_with_mag(&a.acc_file, targets, a.mag_file.as_deref())
        .context("recovering")?;
    println!(
        "recovered {} samples into {} and {}{} ({} torn bytes dropped)",
        r.samples.len(),
        r.acc_path.display(),
        r.gyr_path.display(),
        recovered_mag(&r),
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
