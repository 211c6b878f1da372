//! Accuracy of the magnetometer's calibration on simulated sessions with known truth: a
//! calibration session (with or without poses near iron) and a closed-loop test of the same
//! unit, shared by the accuracy tests and the accuracy benchmark.
//!
//! The magnetometer's noise alone costs about a degree of heading per reading, so the
//! calibration is judged against the true parameters applied to the same readings: the RMS
//! difference of their heading errors on the test recording ([`heading::rms_difference`]),
//! the rotation to the accelerometer's frame against the truth's, and the spread of the
//! calibrated norm against the truth's.

use serde::Serialize;

use super::closed_loop::EvalOptions;
use super::heading;
use crate::calib::{self, mag, CalibOptions};
use crate::sim::{self, SensorSpec, SessionConfig, SessionKind};

/// One simulated magnetometer configuration.
#[derive(Debug, Clone)]
pub struct MagCase {
    pub name: &'static str,
    /// IMU rate, Hz (the magnetometer runs at its preset's 100 Hz).
    pub rate_hz: f64,
    pub n_poses: usize,
    /// Holds with iron nearby (a steel table under the pose).
    pub disturbed_holds: usize,
}

/// The cases the targets are stated for: 40 poses at 100 Hz magnetometer rate, AK8963-like
/// noise and hard iron of 1-3 times the field, without and with three poses near iron.
pub fn mag_cases() -> Vec<MagCase> {
    vec![
        MagCase {
            name: "40 poses",
            rate_hz: 200.0,
            n_poses: 40,
            disturbed_holds: 0,
        },
        MagCase {
            name: "40 poses, 3 near iron",
            rate_hz: 200.0,
            n_poses: 40,
            disturbed_holds: 3,
        },
    ]
}

/// What one seed of one case gave.
#[derive(Debug, Clone, Serialize)]
pub struct MagCaseResult {
    pub case: String,
    pub seed: u64,
    /// Angle of the estimated rotation against the true one, degrees.
    pub rotation_error_deg: f64,
    /// RMS difference of the heading errors of the estimate and of the true parameters on
    /// the test recording, degrees.
    pub heading_vs_truth_deg: f64,
    /// Heading error RMS of the true parameters (the noise floor) and uncalibrated, degrees.
    pub heading_truth_rms_deg: f64,
    pub heading_uncalibrated_rms_deg: f64,
    /// Spread of the calibrated norm on the test recording, percent, of the estimate and of
    /// the true parameters.
    pub norm_spread_percent: f64,
    pub norm_spread_truth_percent: f64,
    /// Poses left out, and of them those inside a disturbed hold; disturbed holds.
    pub left_out: usize,
    pub left_out_disturbed: usize,
    pub disturbed: usize,
    pub error: Option<String>,
}

impl MagCaseResult {
    fn failed(case: &MagCase, seed: u64, e: String) -> Self {
        Self {
            case: case.name.into(),
            seed,
            rotation_error_deg: f64::NAN,
            heading_vs_truth_deg: f64::NAN,
            heading_truth_rms_deg: f64::NAN,
            heading_uncalibrated_rms_deg: f64::NAN,
            norm_spread_percent: f64::NAN,
            norm_spread_truth_percent: f64::NAN,
            left_out: 0,
            left_out_disturbed: 0,
            disturbed: case.disturbed_holds,
            error: Some(e),
        }
    }
}

/// Simulate, calibrate all three sensors, and score one seed of one case.
pub fn run_mag_case(case: &MagCase, seed: u64) -> MagCaseResult {
    let spec = SensorSpec::mpu9250_like();
    let mut cfg = SessionConfig::calibration(case.rate_hz, seed);
    cfg.n_poses = case.n_poses;
    cfg.mag_disturbed_holds = case.disturbed_holds;
    let fail = |e: String| MagCaseResult::failed(case, seed, e);
    let session = match sim::simulate(&cfg, &spec, SessionKind::Calibration) {
        Ok(s) => s,
        Err(e) => return fail(e.to_string()),
    };
    let tcfg = SessionConfig::closed_loop_test(case.rate_hz, seed.wrapping_add(1000));
    let test =
        match sim::simulate_with_unit(&tcfg, &spec, &session.unit, SessionKind::ClosedLoopTest) {
            Ok(s) => s,
            Err(e) => return fail(e.to_string()),
        };
    let (Some(smag), Some(tmag)) = (&session.mag, &test.mag) else {
        return fail("the simulated unit has no magnetometer".into());
    };
    let outcome = match calib::calibrate(&session.recording, &CalibOptions::default()) {
        Ok(o) => o,
        Err(e) => return fail(e.to_string()),
    };
    let m = match mag::calibrate(
        &session.recording,
        &outcome,
        &smag.recording,
        &mag::MagOptions::default(),
    ) {
        Ok(m) => m,
        Err(e) => return fail(e.to_string()),
    };
    let truth = &smag.truth;
    let r = m.params.rotation * truth.rotation.transpose();
    let rotation_error_deg = ((r.trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    let opts = EvalOptions {
        discard_s: tcfg.t_init_s - 1.0,
        ..EvalOptions::default()
    };
    let ours = heading::heading_errors(
        &outcome.calibration,
        &m.params,
        &test.recording,
        &tmag.recording,
        &opts,
    );
    let theirs = heading::heading_errors(
        &session.truth,
        truth,
        &test.recording,
        &tmag.recording,
        &opts,
    );
    let (Some(ours), Some(theirs)) = (ours, theirs) else {
        return fail("no magnetometer reading after the test's still period".into());
    };
    let score = |cal, p| heading::score(cal, p, &test.recording, &tmag.recording, &opts);
    let (Some(s_ours), Some(s_truth)) = (
        score(&outcome.calibration, &m.params),
        score(&session.truth, truth),
    ) else {
        return fail("no magnetometer reading to score".into());
    };
    let raw = score(&session.truth, &heading::uncalibrated(truth.field_norm));
    let t0 = session.recording.t_s.first().copied().unwrap_or(0.0);
    let left: Vec<f64> = m.report.left_out.iter().map(|l| l.at_s + t0).collect();
    let in_disturbed = |t: &f64| smag.disturbed_spans_s.iter().any(|(a, b)| a <= t && t <= b);
    MagCaseResult {
        case: case.name.into(),
        seed,
        rotation_error_deg,
        heading_vs_truth_deg: heading::rms_difference(&ours, &theirs).unwrap_or(f64::NAN),
        heading_truth_rms_deg: s_truth.heading_rms_deg,
        heading_uncalibrated_rms_deg: raw.map_or(f64::NAN, |r| r.heading_rms_deg),
        norm_spread_percent: s_ours.norm_spread_percent,
        norm_spread_truth_percent: s_truth.norm_spread_percent,
        left_out: left.len(),
        left_out_disturbed: left.iter().filter(|t| in_disturbed(t)).count(),
        disturbed: smag.disturbed_spans_s.len(),
        error: None,
    }
}
