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

/// Warnings of a stage without pose changes of its own (the magnetometer's), one line per
/// kind.
pub fn warning_lines_of(warnings: &[calib::warning::Warning]) -> Vec<String> {
    calib::warning::summarize(warnings, 0)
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

/// The magnetometer's result: poses, norm, dip and spread, the hard iron, the soft iron, and
/// which accelerometer axis each magnetometer axis is (with the misalignment beyond that).
pub fn mag_lines(m: &calib::mag::MagOutcome, field_ut: Option<f64>) -> Vec<String> {
    let p = &m.params;
    let sd = &m.std_dev;
    let unit = |v: f64| match field_ut {
        Some(f) => format!("{:.2} µT", v * f / p.field_norm),
        None => format!("{v:.2}"),
    };
    let mut out = vec![format!(
        "magnetometer: {} of {} poses, field norm {}{}, dip {:.2} deg (sigma {}), spread over the poses: norm {:.3} %, dip {:.3} deg",
        m.used.len(),
        m.poses.len(),
        format_args!("{:.2}", p.field_norm),
        if field_ut.is_some() { " raw" } else { " (raw units)" },
        p.dip_rad.to_degrees(),
        sd.dip_deg.map_or("-".to_owned(), |s| format!("{s:.3}")),
        m.spread.norm_percent,
        m.spread.dip_deg,
    )];
    out.push(format!(
        "  hard iron {} {} {} (raw units; {} the field)",
        format_args!("{:.2}", p.hard_iron.x),
        format_args!("{:.2}", p.hard_iron.y),
        format_args!("{:.2}", p.hard_iron.z),
        format_args!("{:.2} times", p.hard_iron.norm() / p.field_norm),
    ));
    for r in 0..3 {
        out.push(format!(
            "  S   {:.6} {:.6} {:.6}",
            p.soft_iron[(r, 0)],
            p.soft_iron[(r, 1)],
            p.soft_iron[(r, 2)]
        ));
    }
    let (axes, off_deg) = axis_map(&p.rotation);
    let rot_sd = sd
        .rotation_deg
        .iter()
        .map(|s| s.map_or("-".to_owned(), |s| format!("{s:.3}")))
        .collect::<Vec<_>>()
        .join(" ");
    out.push(format!(
        "  axes: {axes}, misaligned by {off_deg:.3} deg beyond that (sigma {rot_sd} deg about x y z)"
    ));
    if let Some(f) = field_ut {
        out.push(format!(
            "  calibrated output scaled to {f} µT: 1 raw unit = {}",
            unit(1.0)
        ));
    }
    out
}

/// `x_acc = +y_mag, ...`: the signed magnetometer axis nearest each accelerometer axis, and
/// the angle of the rest of the rotation.
fn axis_map(r: &nalgebra::Matrix3<f64>) -> (String, f64) {
    let names = ["x", "y", "z"];
    let mut perm = nalgebra::Matrix3::zeros();
    let mut parts = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let (j, v) = (0..3)
            .map(|j| (j, r[(i, j)]))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .unwrap_or((i, 1.0));
        perm[(i, j)] = v.signum();
        parts.push(format!(
            "{name}_acc = {}{}_mag",
            if v < 0.0 { "-" } else { "+" },
            names[j]
        ));
    }
    let rest = r * perm.transpose();
    let cos = ((rest.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    (parts.join(", "), cos.acos().to_degrees())
}
