//! The calibration of a session that is still being recorded: how good the result already is.
//!
//! After each captured pose the recorder calibrates what it has so far, with the options the
//! final calibration will use, and shows how precise each sensor's parameters already are. The
//! final calibration's refusals for poor coverage or implausible figures do not apply here: with
//! a few poses they only mean "not enough poses yet". A stage that the data cannot determine yet
//! (too few static intervals for the accelerometer, too few pose changes for the gyroscope) is
//! reported as undetermined, with the reason, and the accelerometer's figures are given even
//! when the gyroscope's stage cannot be solved yet.
//!
//! The figures are the largest of each sensor's standard deviations: of the three scales
//! relative to the scale (ppm) and of the misalignment entries (degrees, small-angle). They are
//! what a stop rule compares with its targets.
//!
//! A magnetometer recorded with the session is calibrated on the live accelerometer and
//! gyroscope calibration ([`assess_with_mag`]), its poor-coverage refusal lifted likewise: its
//! figures ([`MagLive`]) say which way the field has pointed in the board's frame, for the
//! guide's map, and how precise its rotation already is. They are not part of the stop rule.

use super::determined::Undetermined;
use super::mag::{self, MagError, MagOptions};
use super::report::StdDevJson;
use super::{run, CalibError, CalibOptions, Outcome};
use crate::sample::{MagRecording, Recording};
use nalgebra::Vector3;

/// How precisely one sensor's parameters are known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSigma {
    /// Largest standard deviation of the three scales, relative, in ppm; `None` when one of them
    /// is undetermined.
    pub scale_ppm: Option<f64>,
    /// Largest standard deviation of the misalignment entries, degrees; `None` when one is
    /// undetermined.
    pub misalignment_deg: Option<f64>,
}

impl SensorSigma {
    /// From a stage's standard deviations and its scales.
    pub fn from_std(std: &StdDevJson, scale: &Vector3<f64>) -> Self {
        let scale_ppm = (0..3)
            .map(|a| {
                let s = scale[a].abs();
                std.scale[a].filter(|_| s > 0.0).map(|sd| sd / s * 1e6)
            })
            .collect::<Option<Vec<f64>>>()
            .map(|v| v.into_iter().fold(0.0, f64::max));
        let misalignment_deg = std
            .misalignment_rows
            .iter()
            .flatten()
            .copied()
            .collect::<Option<Vec<f64>>>()
            .map(|v| v.into_iter().fold(0.0, f64::max).atan().to_degrees());
        Self {
            scale_ppm,
            misalignment_deg,
        }
    }

    /// Both figures known.
    pub fn is_determined(&self) -> bool {
        self.scale_ppm.is_some() && self.misalignment_deg.is_some()
    }
}

/// A sensor's figures, or why the data do not determine them yet.
pub type Figures = Result<SensorSigma, String>;

/// The live figures of both sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveFigures {
    pub acc: Figures,
    pub gyr: Figures,
    /// The parameters the poses so far leave undetermined ([`crate::calib::determined`]), for
    /// the planner to ask for the poses that would determine them.
    pub undetermined: Vec<Undetermined>,
}

/// The magnetometer's live figures.
#[derive(Debug, Clone, PartialEq)]
pub struct MagLive {
    /// Poses with magnetometer readings, and how many of them the fit left out (near iron,
    /// clipped).
    pub poses: usize,
    pub left_out: usize,
    /// The field's direction in each pose the fit used (unit, the accelerometer's frame).
    pub field_dirs: Vec<Vector3<f64>>,
    /// Smallest coverage eigenvalue of those directions (uniform 1/3; the final calibration
    /// refuses below [`super::quality::MIN_COVERAGE_EIGENVALUE`]).
    pub coverage: f64,
    /// Largest standard deviation of the rotation to the accelerometer's frame, degrees
    /// (`None` while undetermined).
    pub rotation_deg: Option<f64>,
}

/// The magnetometer's live figures, or why the poses do not determine them yet.
pub type MagFigures = Result<MagLive, String>;

/// Calibrate `rec` (the session so far) with `opts` and say how precise each sensor already is.
/// Never refuses: what cannot be determined yet is an `Err` with the reason in words.
pub fn assess(rec: &Recording, opts: &CalibOptions) -> LiveFigures {
    assess_with_mag(rec, None, opts).0
}

/// [`assess`], and the magnetometer's figures when `mag` (its readings so far, on `rec`'s
/// clock) holds any: `None` without readings.
pub fn assess_with_mag(
    rec: &Recording,
    mag: Option<&MagRecording>,
    opts: &CalibOptions,
) -> (LiveFigures, Option<MagFigures>) {
    let mag = mag.filter(|m| !m.is_empty());
    match run(rec, opts, true) {
        Ok(o) => {
            let m = mag.map(|m| mag_figures(rec, &o, m, opts));
            (of_outcome(&o), m)
        }
        Err(h) => {
            let why = reason(&h.error);
            let figures = LiveFigures {
                acc: h
                    .acc
                    .as_deref()
                    .map(|(std, scale)| SensorSigma::from_std(std, scale))
                    .ok_or_else(|| why.clone()),
                gyr: Err(why),
                undetermined: Vec::new(),
            };
            let m = mag.map(|_| Err("after the accelerometer and gyroscope".to_string()));
            (figures, m)
        }
    }
}

fn mag_figures(rec: &Recording, o: &Outcome, m: &MagRecording, opts: &CalibOptions) -> MagFigures {
    let mopts = MagOptions {
        field_ut: None,
        live: true,
        cancel: opts.cancel.clone(),
    };
    match mag::calibrate(rec, o, m, &mopts) {
        Ok(out) => {
            let field_dirs = out
                .used
                .iter()
                .map(|&k| out.params.apply(&out.poses[k].mean_raw))
                .filter_map(|h| h.try_normalize(0.0))
                .collect();
            let rotation_deg = out
                .std_dev
                .rotation_deg
                .iter()
                .copied()
                .collect::<Option<Vec<f64>>>()
                .map(|v| v.into_iter().fold(0.0, f64::max));
            Ok(MagLive {
                poses: out.poses.len(),
                left_out: out.poses.len() - out.used.len(),
                field_dirs,
                coverage: out.report.coverage_eigenvalues[0],
                rotation_deg,
            })
        }
        Err(MagError::TooFewPoses { found, need }) => Err(format!("{found} of {need} poses")),
        Err(e) => Err(e.to_string()),
    }
}

/// The figures of a finished calibration.
pub fn of_outcome(o: &Outcome) -> LiveFigures {
    let sigma =
        |std: &StdDevJson, scale: [f64; 3]| SensorSigma::from_std(std, &Vector3::from(scale));
    let r = &o.report;
    LiveFigures {
        acc: Ok(sigma(
            &r.accelerometer.std_dev,
            r.accelerometer.params.scale,
        )),
        gyr: Ok(sigma(&r.gyroscope.std_dev, r.gyroscope.params.scale)),
        undetermined: r.quality.undetermined.clone(),
    }
}

/// A short reason for an undetermined stage.
fn reason(e: &CalibError) -> String {
    match e {
        CalibError::TooFewIntervals { found, need, .. } => {
            format!("{found} of {need} poses")
        }
        CalibError::TooFewPosePairs { found, need, .. } => {
            format!("{found} of {need} pose changes")
        }
        CalibError::TooShort { .. } => "initial still period not complete".to_string(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, SensorSpec, SessionConfig, SessionKind};

    fn cut(rec: &Recording, t_end_s: f64) -> Recording {
        rec.prefix(rec.t_s.partition_point(|t| *t <= t_end_s))
    }

    #[test]
    fn figures_grow_from_undetermined_to_the_final_calibrations() {
        let out = simulate(
            &SessionConfig::calibration(200.0, 4),
            &SensorSpec::mpu9250_like(),
            SessionKind::Calibration,
        )
        .unwrap();
        let rec = &out.recording;
        let opts = CalibOptions::default();
        // Inside the initial period nothing is determined, and nothing is refused either.
        let early = assess(&cut(rec, 40.0), &opts);
        assert!(early.acc.is_err() && early.gyr.is_err(), "{early:?}");
        // After a dozen poses the accelerometer is, with poor coverage let through.
        let t12 = out
            .trajectory
            .segments()
            .iter()
            .filter(|s| s.kind == crate::sim::SegmentKind::Hold)
            .nth(11)
            .map(|s| s.end_s)
            .unwrap();
        let mid = assess(&cut(rec, t12), &opts);
        let acc = mid.acc.as_ref().expect("accelerometer determined");
        assert!(
            acc.scale_ppm.is_some_and(|p| p > 0.0 && p < 5_000.0),
            "{mid:?}"
        );
        // The whole session: the figures are those of the final calibration.
        let full = assess(rec, &opts);
        let fin = of_outcome(&crate::calib::calibrate(rec, &opts).unwrap());
        assert_eq!(full, fin);
        let (a, g) = (full.acc.unwrap(), full.gyr.unwrap());
        assert!(
            a.scale_ppm.unwrap() < acc.scale_ppm.unwrap(),
            "more poses, smaller sigma"
        );
        assert!(g.is_determined());
    }

    #[test]
    fn the_magnetometer_follows_once_the_accelerometer_and_gyroscope_are_determined() {
        let out = simulate(
            &SessionConfig::calibration(100.0, 9),
            &SensorSpec::mpu9250_like(),
            SessionKind::Calibration,
        )
        .unwrap();
        let (rec, smag) = (&out.recording, &out.mag.as_ref().unwrap().recording);
        let opts = CalibOptions::default();
        let holds: Vec<f64> = out
            .trajectory
            .segments()
            .iter()
            .filter(|s| s.kind == crate::sim::SegmentKind::Hold)
            .map(|s| s.end_s)
            .collect();
        let mag_cut = |t: f64| smag.up_to(t);
        // No readings, no figures; before the other sensors, the reason.
        assert_eq!(assess_with_mag(rec, None, &opts).1, None);
        let (_, early) = assess_with_mag(&cut(rec, 40.0), Some(&mag_cut(40.0)), &opts);
        assert!(early.unwrap().unwrap_err().contains("accelerometer"));
        // Past the gyroscope's fewest pose changes but short of the magnetometer's fewest poses.
        let t = holds[9];
        let (f, few) = assess_with_mag(&cut(rec, t), Some(&mag_cut(t)), &opts);
        assert!(f.gyr.is_ok(), "{f:?}");
        let need = crate::calib::mag::MIN_POSES;
        assert!(few
            .unwrap()
            .unwrap_err()
            .ends_with(&format!("of {need} poses")));
        // The whole session: the final calibration's directions, in the accelerometer's frame.
        let (f, all) = assess_with_mag(rec, Some(smag), &opts);
        let live = all.expect("readings").expect("determined");
        let o = crate::calib::calibrate(rec, &opts).unwrap();
        assert_eq!(f, of_outcome(&o));
        let fin = mag::calibrate(rec, &o, smag, &MagOptions::default()).unwrap();
        assert_eq!(live.poses, fin.poses.len());
        assert_eq!(live.field_dirs.len(), fin.used.len());
        assert_eq!(live.left_out, 0);
        assert!((live.coverage - fin.report.coverage_eigenvalues[0]).abs() < 1e-12);
        // The true field in the body frame (µT) of each pose's middle agrees with the live
        // direction to well within the readings' noise (0.5 µT of ~50 µT a reading, averaged).
        let sm = out.mag.as_ref().unwrap();
        for (&k, d) in fin.used.iter().zip(&live.field_dirs) {
            let at = fin.poses[k].at_s() + rec.t_s[0];
            let i = sm
                .true_t_s
                .partition_point(|x| *x < at)
                .min(sm.true_t_s.len() - 1);
            let truth = sm.true_field_body_ut[i].normalize();
            let deg = d.angle(&truth).to_degrees();
            assert!(deg < 0.5, "pose {k}: {deg} deg from the true field");
        }
        assert!(
            live.rotation_deg.is_some_and(|r| r > 0.0 && r < 0.1),
            "{live:?}"
        );
    }

    #[test]
    fn sigmas_read_as_ppm_and_degrees() {
        let std = StdDevJson {
            misalignment_rows: [
                [Some(0.0), Some(1e-4), Some(2e-4)],
                [Some(0.0), Some(0.0), Some(5e-5)],
                [Some(0.0), Some(0.0), Some(0.0)],
            ],
            scale: [Some(1e-7), Some(3e-7), Some(2e-7)],
            bias_counts: [None, None, None],
        };
        let s = SensorSigma::from_std(&std, &Vector3::new(1e-3, 1e-3, 1e-3));
        assert!((s.scale_ppm.unwrap() - 300.0).abs() < 1e-9);
        assert!((s.misalignment_deg.unwrap() - 2e-4f64.atan().to_degrees()).abs() < 1e-12);
        let mut undetermined = std.clone();
        undetermined.scale[1] = None;
        assert_eq!(
            SensorSigma::from_std(&undetermined, &Vector3::repeat(1e-3)).scale_ppm,
            None
        );
    }
}
