//! The warnings a calibration carries, and their summary for a terminal.
//!
//! Every warning keeps its own sentence: the JSON report lists each one, worded as it was found.
//! A person at a terminal needs less: 29 lines of "pose change at t = ... s: N gyroscope samples
//! clipped" hide the one warning that matters. [`summarize`] gives one line per kind, with how many, the worst case and
//! where it is.

/// What a warning is about. Warnings of one kind are summarised together.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WarningKind {
    /// The gravity directions of the poses cover the sphere poorly.
    LowCoverage,
    /// Fewer static intervals than recommended.
    FewIntervals,
    /// Static intervals without a gyroscope-still part.
    NoStillCore,
    /// A pose change dropped because of a gap in the data; `value` is the gap in ms.
    DroppedForGap,
    /// A pose change dropped because it took too long; `value` is its duration in s.
    DroppedTooLong,
    /// Samples that look clipped (saturated), anywhere; given once, with the counts.
    Clipped,
    /// A parameter the poses do not determine ([`super::determined`]).
    Undetermined,
    /// A pose change with clipped gyroscope samples, whose integrated rotation is therefore
    /// wrong; `value` is the number of clipped samples in it.
    ClippedRotation,
    /// A pose left out of the magnetometer's fit: its field differs from the others' (iron
    /// nearby); `value` is how far its field's norm is off, percent.
    MagDisturbed,
    /// The field directions of the poses cover the sphere poorly.
    MagLowCoverage,
    /// The field's norm varies between poses beyond the readings' noise.
    MagNormVaries,
    /// Poses left out of the magnetometer's fit for clipped (saturated) readings; `value` is the
    /// number of clipped readings.
    MagClipped,
}

/// One warning: its sentence, and for the summary, where it is and how bad.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    pub kind: WarningKind,
    /// The full sentence, as the report keeps it.
    pub text: String,
    /// Where it is, seconds from the first sample.
    pub at_s: Option<f64>,
    /// How bad, in the unit its kind names; the summary quotes the largest.
    pub value: Option<f64>,
}

impl Warning {
    /// A warning that stands alone (no place in the recording, nothing to rank).
    pub fn plain(kind: WarningKind, text: String) -> Self {
        Self {
            kind,
            text,
            at_s: None,
            value: None,
        }
    }

    /// A warning about one place of the recording.
    pub fn at(kind: WarningKind, text: String, at_s: f64, value: f64) -> Self {
        Self {
            kind,
            text,
            at_s: Some(at_s),
            value: Some(value),
        }
    }
}

/// One line per kind, in the order the kinds first occur. A kind that occurs once keeps its own
/// sentence; several of a kind become one line with the count, the worst case and where it is.
/// `pose_changes` is the number of pose changes the gyroscope stage integrated (the base of the
/// clipped pose changes' count).
pub fn summarize(warnings: &[Warning], pose_changes: usize) -> Vec<String> {
    let mut kinds: Vec<WarningKind> = Vec::new();
    for w in warnings {
        if !kinds.contains(&w.kind) {
            kinds.push(w.kind);
        }
    }
    kinds
        .into_iter()
        .map(|kind| {
            let group: Vec<&Warning> = warnings.iter().filter(|w| w.kind == kind).collect();
            match group.as_slice() {
                [one] => one.text.clone(),
                many => summary_line(kind, many, pose_changes),
            }
        })
        .collect()
}

/// The line for several warnings of one kind.
fn summary_line(kind: WarningKind, group: &[&Warning], pose_changes: usize) -> String {
    let n = group.len();
    let worst = group
        .iter()
        .filter_map(|w| Some((w.value?, w.at_s?)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let worst_at = |unit: &str, digits: usize| match worst {
        Some((v, t)) => format!(" ({} {v:.digits$} {unit} at t = {t:.1} s)", largest(kind)),
        None => String::new(),
    };
    match kind {
        WarningKind::ClippedRotation => format!(
            "{n} of {} pose changes have clipped (saturated) gyroscope samples{}, which spoil their integrated rotations ({}): turn more slowly or use a larger gyroscope range",
            pose_changes.max(n),
            worst_at("samples", 0),
            super::quality::CLIPPING_COST
        ),
        WarningKind::DroppedForGap => format!(
            "{n} pose changes dropped for gaps in the data{}: the gyroscope is never integrated across a gap",
            worst_at("ms", 1)
        ),
        WarningKind::DroppedTooLong => format!(
            "{n} pose changes dropped because they took too long{}: keep rotations short",
            worst_at("s", 1)
        ),
        // The sentences name parameter, value, sigma and poses; the line only the parameters.
        WarningKind::Undetermined => format!(
            "{n} parameters are not determined by the poses ({}): add poses (the report's quality.undetermined names the poses for each)",
            group
                .iter()
                .map(|w| w.text.split(" = ").next().unwrap_or(&w.text))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        WarningKind::MagDisturbed => format!(
            "{n} poses left out of the magnetometer's fit: their field differs from the other poses'{}, as near iron (a steel table, a motor); hold those poses away from it",
            worst_at("% of the norm", 1)
        ),
        WarningKind::MagClipped => format!(
            "{n} poses left out of the magnetometer's fit for clipped (saturated) readings{}: move the IMU away from strong magnets or use a larger magnetometer range",
            worst_at("readings", 0)
        ),
        // Kinds the engine gives at most once; should one repeat, every sentence is kept.
        WarningKind::LowCoverage
        | WarningKind::MagLowCoverage
        | WarningKind::MagNormVaries
        | WarningKind::FewIntervals
        | WarningKind::NoStillCore
        | WarningKind::Clipped => group
            .iter()
            .map(|w| w.text.as_str())
            .collect::<Vec<_>>()
            .join("; "),
    }
}

fn largest(kind: WarningKind) -> &'static str {
    match kind {
        WarningKind::DroppedForGap | WarningKind::DroppedTooLong => "longest",
        _ => "largest",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clipped(k: usize, t: f64) -> Warning {
        Warning::at(
            WarningKind::ClippedRotation,
            format!("pose change at t = {t:.1} s: {k} gyroscope samples clipped (saturated), so its integrated rotation is wrong: turn more slowly or use a larger gyroscope range"),
            t,
            k as f64,
        )
    }

    #[test]
    fn many_of_a_kind_become_one_line_with_the_worst_case() {
        let mut w = vec![Warning::plain(
            WarningKind::FewIntervals,
            "30 static intervals: fewer than the recommended 36".into(),
        )];
        w.extend([clipped(12, 10.0), clipped(41, 147.7), clipped(3, 200.0)]);
        w.push(Warning::at(
            WarningKind::DroppedForGap,
            "pose change at t = 50.00 s dropped: a gap of 45.0 ms in the data (never integrated across)".into(),
            50.0,
            45.0,
        ));
        let lines = summarize(&w, 37);
        assert_eq!(
            lines,
            vec![
                "30 static intervals: fewer than the recommended 36".to_string(),
                "3 of 37 pose changes have clipped (saturated) gyroscope samples (largest 41 samples at t = 147.7 s), which spoil their integrated rotations (in simulation 1 or 2 such pose changes of 40 cost 100 to 1300 ppm of gyroscope scale): turn more slowly or use a larger gyroscope range".to_string(),
                "pose change at t = 50.00 s dropped: a gap of 45.0 ms in the data (never integrated across)".to_string(),
            ]
        );
    }

    #[test]
    fn undetermined_parameters_become_one_line_naming_them() {
        let u = |p: &str| {
            Warning::plain(
                WarningKind::Undetermined,
                format!("accelerometer {p} = 0.00120 is not determined by the poses (no sigma (too few poses to state one)): add poses with X pointing up and with X pointing down"),
            )
        };
        let lines = summarize(&[u("scale[0]"), u("misalignment[0][1]")], 10);
        assert_eq!(
            lines,
            ["2 parameters are not determined by the poses (accelerometer scale[0], accelerometer misalignment[0][1]): add poses (the report's quality.undetermined names the poses for each)"]
        );
        // One alone keeps its whole sentence.
        assert!(summarize(&[u("scale[2]")], 10)[0].contains("X pointing up"));
    }

    #[test]
    fn a_single_warning_keeps_its_sentence_and_nothing_gives_nothing() {
        assert_eq!(
            summarize(&[clipped(7, 3.0)], 20),
            vec![clipped(7, 3.0).text]
        );
        assert!(summarize(&[], 20).is_empty());
    }

    #[test]
    fn dropped_pose_changes_name_the_longest() {
        let w: Vec<Warning> = [(2.5, 30.0), (4.0, 80.0)]
            .iter()
            .map(|&(d, t)| Warning::at(WarningKind::DroppedTooLong, format!("took {d}"), t, d))
            .collect();
        assert_eq!(
            summarize(&w, 10),
            vec!["2 pose changes dropped because they took too long (longest 4.0 s at t = 80.0 s): keep rotations short"]
        );
    }
}
