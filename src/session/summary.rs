//! What a session says at its end, as lines: the recording (samples, files, decode counts),
//! the calibration's warnings and fitted parameters, the accuracy targets it missed. `record`
//! prints them and sends them to its watchers; `calibrate` prints the calibration's part.

use std::path::Path;

use crate::calib::{self, live};
use crate::recorder::target::{self, Targets};
use crate::recorder::RecordOutcome;

/// `recording: N samples in ACC and GYR (...)`, with `, K magnetometer readings in MAG` when
/// readings arrived, and the frames of another MAVLink dialect when there were any.
pub fn recording_line(outcome: &RecordOutcome, acc: &Path, gyr: &Path) -> String {
    let other = match outcome.decode.other_frames {
        0 => String::new(),
        n => format!(", {n} frames of messages another MAVLink dialect defines"),
    };
    let mag = match (&outcome.mag_file, &outcome.mag) {
        (Some(path), Some(m)) => {
            format!(", {} magnetometer readings in {}", m.len(), path.display())
        }
        _ => String::new(),
    };
    format!(
        "recording: {} samples in {} and {}{mag} ({} checksum errors, {} skipped lines, {} disconnects{other})",
        outcome.samples,
        acc.display(),
        gyr.display(),
        outcome.decode.checksum_errors,
        outcome.decode.skipped_lines,
        outcome.disconnects
    )
}

/// The calibration's warnings, one line per kind (the JSON report keeps every one).
pub fn warning_lines(outcome: &calib::Outcome) -> Vec<String> {
    calib::warning::summarize(&outcome.warnings, outcome.report.gyroscope.n_pose_pairs)
}

/// The fitted parameters of both sensors and the figures of the fit.
pub fn calibration_lines(r: &calib::Report) -> Vec<String> {
    let a = &r.accelerometer;
    let g = &r.gyroscope;
    let mut out = vec![format!(
        "accelerometer: multiplier {}, {} static intervals, residual RMS {:.5} m/s^2, {} after {} iterations",
        a.threshold_multiplier, a.n_intervals, a.residual_rms_mps2, a.solve.termination, a.solve.iterations
    )];
    triad_lines(&a.params, &mut out);
    out.push(format!(
        "gyroscope: {} pose changes, residual RMS {:.5}, bias from {}, {} after {} iterations",
        g.n_pose_pairs, g.residual_rms, g.bias_source, g.solve.termination, g.solve.iterations
    ));
    triad_lines(&g.params, &mut out);
    out.push(format!(
        "coverage of gravity directions (eigenvalues, uniform 0.333): {:.3} {:.3} {:.3}",
        r.quality.coverage_eigenvalues[0],
        r.quality.coverage_eigenvalues[1],
        r.quality.coverage_eigenvalues[2]
    ));
    out
}

fn triad_lines(p: &calib::model::TriadParamsJson, out: &mut Vec<String>) {
    for row in &p.misalignment_rows {
        out.push(format!(
            "  T  {:>14.9} {:>14.9} {:>14.9}",
            row[0], row[1], row[2]
        ));
    }
    out.push(format!(
        "  K  {:>14.9e} {:>14.9e} {:>14.9e}",
        p.scale[0], p.scale[1], p.scale[2]
    ));
    out.push(format!(
        "  b  {:>14.6} {:>14.6} {:>14.6}",
        p.bias_counts[0], p.bias_counts[1], p.bias_counts[2]
    ));
}

/// After a calibrated session: the final calibration's accuracy (`final calibration: ...`),
/// and a warning naming each target it misses (the session ended at the most poses, or was
/// stopped early). Not an error: the parameters are written and the exit code is 0.
pub fn target_lines(
    outcome: &RecordOutcome,
    targets: &Targets,
) -> Option<(String, Option<String>)> {
    let Some(Ok(o)) = &outcome.calibration else {
        return None;
    };
    let figures = live::of_outcome(o);
    let missed = target::unmet(&figures, targets);
    // The figure that counts is the final calibration's, on every sample recorded: the live one
    // that stopped the session covered the samples up to its pose (with the same times and
    // values, so the same figure), not those recorded after it.
    let info = format!(
        "final calibration: {}",
        target::accuracy_text(&figures, targets)
    );
    let warn = (!missed.is_empty()).then(|| {
        format!(
            "accuracy targets not met after {} poses: {}; record a longer session (--poses) or relax the targets (--target-acc-ppm, --target-gyr-ppm)",
            o.report.accelerometer.n_intervals.saturating_sub(1),
            missed.join(", ")
        )
    });
    Some((info, warn))
}
