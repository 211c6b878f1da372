//! When a session is good enough: the accuracy targets, the stop rule, and the words for how
//! far the live calibration ([`super::live`]) is from them.
//!
//! The rule ([`decide`]): a session is complete once the live calibration of the recording up
//! to a pose has every scale standard deviation of both sensors at or below its target, the
//! coverage of gravity directions is good, and at least `min_poses` poses are in; it ends
//! anyway at `max_poses` (`--poses`), then with the targets not met named ([`unmet`]). Only
//! the scales are held to targets: they are what the gyroscope needs most poses for, and the
//! misalignments are shown beside them.
//!
//! Pure: figures in, words and a verdict out.

use crate::calib::live::{Figures, LiveFigures, SensorSigma};

/// Default target of the accelerometer's largest scale standard deviation, ppm: the engine's
/// accuracy target on simulated sessions (`cargo bench --bench accuracy`, 170 ppm) with room.
pub const DEFAULT_TARGET_ACC_PPM: f64 = 150.0;
/// Default target of the gyroscope's largest scale standard deviation, ppm (the accuracy
/// bench's target, 500 ppm).
pub const DEFAULT_TARGET_GYR_PPM: f64 = 500.0;
/// Default least number of poses before the targets can end a session.
pub const DEFAULT_MIN_POSES: usize = 18;

/// What a session aims at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Targets {
    pub acc_scale_ppm: f64,
    pub gyr_scale_ppm: f64,
    /// Poses before the targets count.
    pub min_poses: usize,
    /// The session ends here, targets met or not.
    pub max_poses: usize,
}

impl Default for Targets {
    fn default() -> Self {
        Self {
            acc_scale_ppm: DEFAULT_TARGET_ACC_PPM,
            gyr_scale_ppm: DEFAULT_TARGET_GYR_PPM,
            min_poses: DEFAULT_MIN_POSES,
            max_poses: 40,
        }
    }
}

/// Where a session stands against its targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Go on.
    Continue,
    /// Every target is met with enough poses and good coverage.
    Met,
    /// The maximum of poses is in.
    MaxReached,
}

/// Whether both sensors' scale sigmas are at or below their targets.
pub fn scales_met(f: &LiveFigures, t: &Targets) -> bool {
    let ok = |fig: &Figures, target: f64| matches!(fig, Ok(SensorSigma { scale_ppm: Some(p), .. }) if *p <= target);
    ok(&f.acc, t.acc_scale_ppm) && ok(&f.gyr, t.gyr_scale_ppm)
}

/// The verdict with `poses` captured and `coverage_good`, given the newest live figures and the
/// poses they were computed for.
pub fn decide(
    poses: usize,
    coverage_good: bool,
    latest: Option<(usize, &LiveFigures)>,
    t: &Targets,
) -> Verdict {
    if let Some((at, f)) = latest {
        if at >= t.min_poses && coverage_good && scales_met(f, t) {
            return Verdict::Met;
        }
    }
    if poses >= t.max_poses {
        Verdict::MaxReached
    } else {
        Verdict::Continue
    }
}

/// One sensor, e.g. `acc scale ±62 ppm (target 150), misalignment ±0.004 deg`, or why it is not
/// known yet: `gyro: not yet (3 of 8 pose changes)`.
pub fn sensor_text(name: &str, fig: &Figures, target_ppm: f64) -> String {
    match fig {
        Ok(s) => {
            let scale = match s.scale_ppm {
                Some(p) => format!("±{p:.0} ppm"),
                None => "undetermined".to_string(),
            };
            let mis = match s.misalignment_deg {
                Some(d) => format!(", misalignment ±{d:.3} deg"),
                None => String::new(),
            };
            format!("{name} scale {scale} (target {target_ppm:.0}){mis}")
        }
        Err(why) => format!("{name}: not yet ({why})"),
    }
}

/// Both sensors on one line, as for `STATUS=` and the log:
/// `acc scale ±62 ppm (target 150), ... | gyro scale ±240 ppm (target 500), ...`.
pub fn accuracy_text(f: &LiveFigures, t: &Targets) -> String {
    accuracy_lines(f, t).join(" | ")
}

/// Both sensors, a line each (the terminal display).
pub fn accuracy_lines(f: &LiveFigures, t: &Targets) -> [String; 2] {
    [
        sensor_text("acc", &f.acc, t.acc_scale_ppm),
        sensor_text("gyro", &f.gyr, t.gyr_scale_ppm),
    ]
}

/// The targets `f` does not meet, in words (`gyro scale ±620 ppm (target 500)`); empty when all
/// are met.
pub fn unmet(f: &LiveFigures, t: &Targets) -> Vec<String> {
    let mut out = Vec::new();
    for (name, fig, target) in [
        ("acc", &f.acc, t.acc_scale_ppm),
        ("gyro", &f.gyr, t.gyr_scale_ppm),
    ] {
        match fig {
            Ok(SensorSigma {
                scale_ppm: Some(p), ..
            }) if *p <= target => {}
            Ok(SensorSigma {
                scale_ppm: Some(p), ..
            }) => out.push(format!("{name} scale ±{p:.0} ppm (target {target:.0})")),
            Ok(_) => out.push(format!("{name} scale undetermined (target {target:.0})")),
            Err(why) => out.push(format!("{name} not determined ({why})")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig(acc: Option<f64>, gyr: Option<f64>) -> LiveFigures {
        let s = |p: Option<f64>| match p {
            Some(p) => Ok(SensorSigma {
                scale_ppm: Some(p),
                misalignment_deg: Some(0.004),
            }),
            None => Err("3 of 8 pose changes".to_string()),
        };
        LiveFigures {
            acc: s(acc),
            gyr: s(gyr),
            undetermined: Vec::new(),
        }
    }

    #[test]
    fn the_session_is_complete_when_every_target_is_met_with_enough_poses_and_coverage() {
        let t = Targets {
            max_poses: 30,
            ..Targets::default()
        };
        let good = fig(Some(62.0), Some(240.0));
        assert_eq!(decide(20, true, Some((20, &good)), &t), Verdict::Met);
        // Met, but computed at too few poses, or with poor coverage: go on.
        assert_eq!(decide(20, true, Some((17, &good)), &t), Verdict::Continue);
        assert_eq!(decide(20, false, Some((20, &good)), &t), Verdict::Continue);
        // One target missed, or a stage undetermined.
        let gyro_short = fig(Some(62.0), Some(501.0));
        assert_eq!(
            decide(20, true, Some((20, &gyro_short)), &t),
            Verdict::Continue
        );
        assert_eq!(
            decide(20, true, Some((20, &fig(Some(62.0), None))), &t),
            Verdict::Continue
        );
        assert_eq!(decide(20, true, None, &t), Verdict::Continue);
        // Exactly at the target counts as met.
        let edge = fig(Some(150.0), Some(500.0));
        assert_eq!(decide(18, true, Some((18, &edge)), &t), Verdict::Met);
        // The maximum ends it either way.
        assert_eq!(
            decide(30, false, Some((29, &gyro_short)), &t),
            Verdict::MaxReached
        );
    }

    #[test]
    fn words_name_the_figures_and_what_is_missing() {
        let t = Targets::default();
        assert_eq!(
            accuracy_text(&fig(Some(62.4), Some(240.0)), &t),
            "acc scale ±62 ppm (target 150), misalignment ±0.004 deg | gyro scale ±240 ppm (target 500), misalignment ±0.004 deg"
        );
        assert_eq!(
            accuracy_lines(&fig(Some(62.0), None), &t)[1],
            "gyro: not yet (3 of 8 pose changes)"
        );
        assert_eq!(
            unmet(&fig(Some(62.0), Some(620.0)), &t),
            vec!["gyro scale ±620 ppm (target 500)".to_string()]
        );
        assert!(unmet(&fig(Some(62.0), Some(240.0)), &t).is_empty());
    }
}
