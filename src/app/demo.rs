//! The `demo` command: a simulated IMU (with its magnetometer) streamed through a
//! pseudo-terminal into the real recorder, the calibration, and the recovered parameters
//! against the simulated truth.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use serialport::SerialPort;

use imu_dumper::calib::CalibOptions;
use imu_dumper::daemon::notify::{Beats, Service};
use imu_dumper::daemon::sessions;
use imu_dumper::io::outputs::OutputPlan;
use imu_dumper::recorder::poses::SessionConfig;
use imu_dumper::recorder::target;
use imu_dumper::recorder::{RecordOptions, SavePolicy};
use imu_dumper::serial::lock::{default_lock_dir, PortLock};
use imu_dumper::serial::reader::SerialSource;
use imu_dumper::serial::PortSettings;
use imu_dumper::session::guide::Guide;
use imu_dumper::session::log::log_progress;
use imu_dumper::session::port::{lock_failed, release_lock};
use imu_dumper::session::tracker::Tracker;
use imu_dumper::session::Outlets;
use imu_dumper::shutdown::Shutdown;
use imu_dumper::sim::stream::{self, Damage};
use imu_dumper::sim::{simulated_session, SegmentKind, SimChoice};

use super::args::{DemoArgs, FormatArg, SimWireArgs, WireArgs};
use super::stream::pace;
use super::wire::{stream_format, wire_format};

use super::record::{end_of, publish, record_with, report, utc_now, warn_targets};

pub fn demo(a: &DemoArgs, shutdown: Shutdown) -> Result<()> {
    let rate = 200.0;
    let out = simulated_session(&SimChoice::calibration(rate, a.seed))
        .context("setting up the simulation")?;
    // The simulated MPU-9250's magnetometer rides on the text lines and WitMotion frames.
    let columns = "t,ax,ay,az,gx,gy,gz,mx,my,mz";
    let fmt = stream_format(&SimWireArgs {
        format: a.format,
        columns: columns.into(),
        time_unit: "us".into(),
    })?;
    // The recorder is told nothing but the columns: it recognises the format as `record` does
    // by default.
    let wire = WireArgs {
        format: FormatArg::Auto,
        columns: columns.into(),
        time_unit: "us".into(),
        imu_index: 0,
        mavlink_message: None,
        mavlink_rate: None,
    };
    let s = stream::encode(
        &out.recording,
        &fmt,
        &Damage::default(),
        0.01,
        12.345,
        25.0,
        out.mag.as_ref().map(|m| &m.recording),
    );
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
        mag_file: a.out_dir.join(sessions::MAG_FILE),
        format,
        stamper,
        calibrate: Some(CalibOptions::default()),
        outputs: Some(OutputPlan {
            mag_params: Some(a.out_dir.join(format!("{}.params", sessions::MAG_FILE))),
            ..OutputPlan::beside(&acc, &gyr, "params", None)
        }),
        unplugged_timeout: None,
        beats: Beats::default(),
        provenance: serde_json::json!({"device": slave_path.display().to_string(), "simulated": true, "seed": a.seed, "date_utc": utc_now(), "tool_version": env!("CARGO_PKG_VERSION")}),
        overwrite: true,
        mavlink_rate_hz: None,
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
    let writer = std::thread::spawn(move || {
        let r = pace(&mut master, &s, speed, &|| writer_stop.count() > 0);
        // At the end of the stream, let the recorder drain what is in flight, then stop it as
        // Ctrl-C would (a stop request already stops it: no pause then). Both ends of the
        // pseudo-terminal stay open until the recorder has stopped (they are dropped after the
        // join): closing them first would look like a pulled cable.
        if writer_stop.count() == 0 {
            std::thread::sleep(Duration::from_millis(700));
            trigger.trigger();
        }
        (r, master, slave)
    });
    // On a terminal, the display `record` shows (with the live calibration); else log lines.
    let mut said = Vec::new();
    let (outcome, outlets) = if std::io::stdout().is_terminal() {
        let goal = target::Targets {
            max_poses: out
                .trajectory
                .segments()
                .iter()
                .filter(|s| s.kind == SegmentKind::Hold)
                .count(),
            ..target::Targets::default()
        };
        let scfg = SessionConfig {
            target_poses: goal.max_poses,
            ..SessionConfig::from_calib_options(&CalibOptions::default())
        };
        let guide = Guide::new(goal, Some(CalibOptions::default()));
        // Published as "demo": `imu-dumper watch demo` follows it from another terminal.
        let watch = publish(&slave_path, Some("demo"));
        let mut outlets = Outlets::new(Service::from_env(), watch, false);
        let mut tracker = Tracker::new(scfg, guide, shutdown.clone(), &mut outlets);
        let o = record_with(source, opts, shutdown, |p| tracker.on(p))?;
        drop(tracker);
        outlets.finish_display();
        warn_targets(&o, &goal, &mut said);
        (o, Some(outlets))
    } else {
        (record_with(source, opts, shutdown, log_progress())?, None)
    };
    let (streamed, master, slave) = writer
        .join()
        .map_err(|_| anyhow::anyhow!("the simulated IMU thread failed"))?;
    drop((master, slave));
    streamed.context("streaming the simulated session")?;
    release_lock(Some(lock));
    let reported = report(&outcome, &acc, &gyr, &mut said);
    if let Some(outlets) = outlets {
        outlets.end("demo done", end_of(said, reported.as_ref().map(|_| ())));
    }
    reported?;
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
    if let (Some(Ok(m)), Some(sim)) = (&outcome.mag_calibration, &out.mag) {
        let (est, truth) = (m.params, sim.truth);
        let r = est.rotation * truth.rotation.transpose();
        let angle = ((r.trace() - 1.0) / 2.0)
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees();
        println!(
            "  mag hard iron {:>9.2} {:>9.2} {:>9.2} counts
  mag truth     {:>9.2} {:>9.2} {:>9.2} counts",
            est.hard_iron.x,
            est.hard_iron.y,
            est.hard_iron.z,
            truth.hard_iron.x,
            truth.hard_iron.y,
            truth.hard_iron.z
        );
        println!(
            "  mag error: rotation {angle:.4} deg, soft iron up to {:.2e}, dip {:+.4} deg, norm {:+.1} ppm",
            (est.soft_iron - truth.soft_iron).abs().max(),
            (est.dip_rad - truth.dip_rad).to_degrees(),
            (est.field_norm / truth.field_norm - 1.0) * 1e6
        );
    }
    Ok(())
}
