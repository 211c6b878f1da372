//! A session as log lines only: for a recording without the pose tracker (the demo into a
//! pipe), and the words of the wire notices that every view without a terminal logs.

use crate::recorder::wirecheck::WireNotice;
use crate::recorder::Progress;
use crate::wire::diagnose::grouped;
use crate::wire::{Detected, WireFormat};

/// A wire notice as a log line: the format `--format auto` chose, the diagnosis of bytes that
/// decode to nothing (a warning), samples arriving after that.
pub fn log_wire(n: &WireNotice) {
    match n {
        WireNotice::Chosen { .. } => tracing::info!("{}", chosen_text(n)),
        WireNotice::NoSamples { .. } => tracing::warn!("{}", no_samples_text(n)),
        WireNotice::Flowing { .. } => tracing::info!("{}", flowing_text(n)),
        WireNotice::Link(l) => tracing::info!("{l}"),
    }
}

/// The format or MAVLink message chosen from the bytes, and why.
pub fn chosen_text(n: &WireNotice) -> String {
    match n {
        WireNotice::Chosen {
            detected: Detected::Mavlink(Some(kind)),
            format: WireFormat::Mavlink(c),
        } => format!(
            "wire format: MAVLink, {} of IMU {}: the first IMU message to arrive for it \
             (--mavlink-message picks another)",
            kind.name_for(c.imu_index),
            c.imu_index
        ),
        WireNotice::Chosen { detected, .. } => format!("wire format: {detected} (auto)"),
        _ => String::new(),
    }
}

/// The warning for bytes without a sample, as the log says it.
pub fn no_samples_text(n: &WireNotice) -> String {
    match n {
        WireNotice::NoSamples {
            diagnosis,
            for_s,
            bytes,
            repeat: false,
        } => format!(
            "no sample in the first {for_s:.1} s of the stream ({} bytes): {diagnosis}",
            grouped(*bytes)
        ),
        WireNotice::NoSamples {
            diagnosis,
            for_s,
            bytes,
            repeat: true,
        } => format!(
            "still no sample after {for_s:.0} s of the stream ({} bytes): {diagnosis}",
            grouped(*bytes)
        ),
        _ => String::new(),
    }
}

/// Samples arriving after bytes without one, as the log says it.
pub fn flowing_text(n: &WireNotice) -> String {
    match n {
        WireNotice::Flowing { after_s } => {
            format!("samples are arriving now (after {after_s:.1} s of bytes without one)")
        }
        _ => String::new(),
    }
}

/// Progress as log lines (the terminal timer builds on the same messages).
pub fn log_progress() -> impl FnMut(&Progress) {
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
        Progress::FirstSample
        | Progress::MagReadings(_)
        | Progress::Stopping
        | Progress::Calibrating
        | Progress::Tick => {}
    }
}
