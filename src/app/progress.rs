//! What a recording shows while it runs: the pose tracker and the terminal timer (or plain log
//! lines without a terminal), the service manager's status, the wire-format notices, and the
//! summary at the end. The recorder's `Progress` messages drive it; nothing here touches the
//! port or the files.

use std::path::Path;
use std::time::Instant;

use anyhow::Result;

use imu_dumper::calib::{live, CalibError};
use imu_dumper::daemon::notify::Service;
use imu_dumper::recorder::poses::{Event, Session, SessionConfig};
use imu_dumper::recorder::target::{self, Targets, Verdict};
use imu_dumper::recorder::wirecheck::WireNotice;
use imu_dumper::recorder::{display, timebase, Progress, RecordOutcome};
use imu_dumper::shutdown::Shutdown;
use imu_dumper::wire::diagnose::grouped;

use super::errors::CalibFailed;
use super::guided::Guide;
use super::summary::{print_summary, print_warnings};

/// A wire notice as a log line: the format `--format auto` chose, the diagnosis of bytes that
/// decode to nothing (a warning), samples arriving after that.
pub(super) fn log_wire(n: &WireNotice) {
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
pub(super) fn with_nominal(mut cfg: SessionConfig, scales: Option<(f64, f64)>) -> SessionConfig {
    if let Some((acc, gyr)) = scales {
        cfg.acc_scale = Some(acc);
        cfg.gyr_scale = Some(gyr);
        cfg.acc_offset_counts = Some(0.0);
    }
    cfg
}

/// Progress as log lines (the terminal timer builds on the same messages).
pub(super) fn log_progress() -> impl FnMut(&Progress) {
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

/// The summary after a recording: samples, decode counts, the calibration (or why not).
pub(super) fn report(outcome: &RecordOutcome, acc: &Path, gyr: &Path) -> Result<()> {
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

/// After a calibrated session: a warning naming each accuracy target the final calibration
/// misses (the session ended at the most poses, or was stopped early). It is not an error: the
/// parameters are written and the exit code is 0.
pub(super) fn warn_targets(outcome: &RecordOutcome, targets: &Targets) {
    if let Some(Ok(o)) = &outcome.calibration {
        let figures = live::of_outcome(o);
        let missed = target::unmet(&figures, targets);
        // The figure that counts is the final calibration's, on every sample recorded: the
        // live one that stopped the session covered the samples up to its pose (with the
        // same times and values, so the same figure), not those recorded after it.
        tracing::info!(
            "final calibration: {}",
            target::accuracy_text(&figures, targets)
        );
        if !missed.is_empty() {
            tracing::warn!(
                "accuracy targets not met after {} poses: {}; record a longer session (--poses) or relax the targets (--target-acc-ppm, --target-gyr-ppm)",
                o.report.accelerometer.n_intervals.saturating_sub(1),
                missed.join(", ")
            );
        }
    }
}

/// Progress through the pose tracker and the terminal timer (or plain lines without a
/// terminal), with the live calibration and the stop rule of `guide`, mirrored to the service
/// manager's status; with `auto_stop`, a complete session stops the recording as Ctrl-C would.
pub(super) fn tracker_progress(
    cfg: SessionConfig,
    mut guide: Guide,
    bell: bool,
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
    let mut events = Vec::new();
    let status_line = |alert: &Option<String>, summary: String, guide: &Guide| {
        let mut line = match alert {
            Some(a) => format!("{a} | {summary}"),
            None => summary,
        };
        for part in guide
            .status_text()
            .iter()
            .map(String::as_str)
            .chain(guide.next())
        {
            line.push_str(" | ");
            line.push_str(part);
        }
        line
    };
    move |p| match p {
        Progress::FirstSample => {
            tracing::info!("receiving samples");
            service.status(&session.status().summary());
        }
        Progress::Samples(batch) => {
            guide.samples(batch);
            for s in batch {
                events.extend(session.push(s));
                while let Some(ev) = session.poll_event() {
                    events.push(ev);
                }
            }
            for ev in events.drain(..) {
                display.event(&ev);
                let planned = match &ev {
                    Event::InitialDone { .. } => {
                        guide.initial_done(&session.gravity_directions());
                        true
                    }
                    Event::PoseCaptured(pose) => {
                        guide.pose_captured(pose, &session.gravity_directions());
                        if bell {
                            display.bell();
                        }
                        true
                    }
                    _ => false,
                };
                if planned && !display.is_terminal() {
                    if let Some(next) = guide.next() {
                        tracing::info!("{next}");
                    }
                }
            }
            let st = session.status();
            if let Some(hz) = st
                .rate_hz
                .filter(|hz| timebase::below_min_rate(*hz, timebase::DEFAULT_MIN_RATE_HZ))
            {
                if !rate_warned {
                    rate_warned = true;
                    display.message(&format!(
                        "{hz:.1} Hz: set the module to at least {:.0} Hz for a calibration",
                        timebase::DEFAULT_MIN_RATE_HZ
                    ));
                }
            }
            let said = guide.poll(&st);
            if let Some(line) = &said.figures {
                // On a terminal the live lines show it; log lines would break the redraw.
                if !display.is_terminal() {
                    tracing::info!("live calibration: {line}");
                }
            }
            if let Some((verdict, words)) = &said.verdict {
                let line = match (verdict, auto_stop) {
                    (_, true) => format!("{words}: stopping"),
                    (Verdict::Met, false) => {
                        format!("{words}: stop with Ctrl-C, or add more poses")
                    }
                    (_, false) => format!("{words}: stop with Ctrl-C"),
                };
                display.message(&line);
                if auto_stop && !stopping {
                    stopping = true;
                    shutdown.trigger();
                }
            }
            display.set_guide(guide.lines());
            display.update(&st, Instant::now());
            service.status(&status_line(&alert, st.summary(), &guide));
        }
        Progress::Disconnected(why) => {
            let line = format!("device unplugged ({why}), waiting: everything recorded is kept");
            display.message(&line);
            service.status_now("device unplugged, waiting");
        }
        Progress::Reconnected => {
            display.message("device back: recording continues");
            service.status_now(&status_line(&alert, session.status().summary(), &guide));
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
            service.status_now(&status_line(&alert, session.status().summary(), &guide));
        }
        Progress::JournalRestored { .. } => {
            alert = None;
            display.set_alert(None);
            display.message("journal written again: crash protection is back");
            service.status_now(&status_line(&alert, session.status().summary(), &guide));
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
