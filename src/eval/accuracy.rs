//! Accuracy of the calibration on simulated sessions with known truth: the configurations the
//! targets are stated for, shared by the accuracy tests and the accuracy benchmark.
//!
//! Invariant: a [`Case`] field left at the `standard_cases` base value simulates exactly what it
//! did before the field existed (`None` keeps the session's and the preset's own settings), so
//! adding a sweep never changes the figures of the existing tables.

use nalgebra::Matrix3;
use serde::Serialize;

use super::closed_loop::{closed_loop_error_deg, BiasPolicy};
use super::truth::{triad_errors, TriadErrors};
use crate::calib::{self, CalibOptions};
use crate::sim::{self, SensorSpec, SessionConfig, SessionKind};

/// One simulated configuration.
#[derive(Debug, Clone)]
pub struct Case {
    pub name: &'static str,
    pub rate_hz: f64,
    /// Timestamp jitter, s.
    pub jitter_s: f64,
    /// Per-sample drop probability and bursts of consecutive drops.
    pub drop_prob: f64,
    pub drop_bursts: usize,
    pub drop_burst_max_samples: usize,
    /// Acceleration-sensitive gyroscope bias of the simulated unit, counts per m/s^2.
    pub gyr_g: Matrix3<f64>,
    /// Number of poses and the range of the pose rotation angles, degrees.
    pub n_poses: usize,
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
    /// Gyroscope bias random walk relative to the MPU-9250-like preset's (1: the preset).
    pub gyr_drift_factor: f64,
    /// Accelerometer bias random walk relative to the preset's (1: the preset).
    pub acc_drift_factor: f64,
    /// Accelerometer nonlinearity the model does not have (`SensorSpec`), per m/s^2.
    pub acc_nonlinearity: f64,
    /// Durations of the moves by `min_angle_deg` and by `max_angle_deg`, seconds (linear in
    /// the angle in between); `None`: the session's 1-2 s.
    pub move_s: Option<(f64, f64)>,
    /// Gyroscope gain, counts per deg/s (the range is 32768 counts either way); `None`: the
    /// preset's 32.8 (+-1000 deg/s). Its turn-on bias range stays the same in deg/s.
    pub gyr_counts_per_dps: Option<f64>,
}

/// The ends of the supported rate range (100 Hz and 2 kHz), with the same defaults: no option
/// depends on the rate.
pub fn rate_range_cases() -> Vec<Case> {
    let base = &standard_cases()[0];
    vec![
        Case {
            name: "100 Hz",
            rate_hz: 100.0,
            ..base.clone()
        },
        Case {
            name: "2 kHz",
            rate_hz: 2000.0,
            ..base.clone()
        },
    ]
}

/// The configurations of the accuracy targets: 200 Hz and 1 kHz; timestamp jitter with dropped
/// samples; a non-zero `G`.
pub fn standard_cases() -> Vec<Case> {
    let base = Case {
        name: "200 Hz",
        rate_hz: 200.0,
        jitter_s: 0.0,
        drop_prob: 0.0,
        drop_bursts: 0,
        drop_burst_max_samples: 1,
        gyr_g: Matrix3::zeros(),
        n_poses: 40,
        min_angle_deg: 60.0,
        max_angle_deg: 85.0,
        gyr_drift_factor: 1.0,
        acc_drift_factor: 1.0,
        acc_nonlinearity: 0.0,
        move_s: None,
        gyr_counts_per_dps: None,
    };
    vec![
        base.clone(),
        Case {
            name: "1 kHz",
            rate_hz: 1000.0,
            ..base.clone()
        },
        Case {
            name: "200 Hz, jitter + drops",
            // 0.25 ms of jitter, 0.2 % single drops and 6 bursts of up to 10 samples (50 ms).
            jitter_s: 0.25e-3,
            drop_prob: 0.002,
            drop_bursts: 6,
            drop_burst_max_samples: 10,
            ..base.clone()
        },
        Case {
            name: "200 Hz, G",
            // About 0.1 deg/s per g on the largest entries (32.8 counts per deg/s).
            gyr_g: Matrix3::new(0.30, -0.12, 0.05, 0.08, -0.25, 0.15, -0.10, 0.20, 0.35),
            ..base.clone()
        },
        Case {
            name: "200 Hz, full G",
            gyr_g: full_g(),
            ..base
        },
    ]
}

/// A g-sensitivity matrix whose off-diagonal entries are as large as its diagonal ones, up to
/// about 2e-4 (rad/s) per m/s^2 (0.376 counts of the preset's 32.8 counts per deg/s): what a
/// field unit showed, and where the fitted `G`'s own error shows in the gyroscope's scales.
pub fn full_g() -> Matrix3<f64> {
    Matrix3::new(0.37, -0.35, 0.31, 0.33, -0.36, 0.28, -0.30, 0.34, 0.37)
}

/// What one seed of one case gave.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    pub case: String,
    pub seed: u64,
    pub acc: TriadErrors,
    pub gyr: TriadErrors,
    /// Largest `|G_est - G_true|`, counts per m/s^2 (zero when `G` is not estimated).
    pub gyr_g_error: f64,
    /// Closed-loop orientation error of the estimate and of the true parameters, degrees, with
    /// the gyroscope bias re-estimated from the test's initial still period.
    pub orientation_deg: f64,
    pub orientation_truth_deg: f64,
    /// Calibration-session samples in which some axis hit the full-scale range (simulator).
    pub clipped_samples: usize,
    /// Largest true angular rate of the calibration session, deg/s (the fastest move).
    pub peak_rate_dps: f64,
    /// The calibration's warnings, as the report words them.
    pub warnings: Vec<String>,
    pub error: Option<String>,
}

/// The simulated unit and the calibration session of one case and seed.
fn setup(case: &Case, seed: u64) -> (SensorSpec, SessionConfig) {
    let mut spec = SensorSpec::mpu9250_like();
    spec.gyr_g_counts_per_mps2 = case.gyr_g;
    spec.gyr.bias_random_walk *= case.gyr_drift_factor;
    spec.acc.bias_random_walk *= case.acc_drift_factor;
    spec.acc_nonlinearity_per_mps2 = case.acc_nonlinearity;
    if let Some(cpd) = case.gyr_counts_per_dps {
        // The preset's bias range is 2 deg/s at its 32.8 counts per deg/s.
        spec.gyr.max_bias_counts *= cpd / 32.8;
        spec.gyr.counts_per_unit = cpd / 1f64.to_radians();
    }
    let mut cfg = SessionConfig::calibration(case.rate_hz, seed);
    cfg.jitter_s = case.jitter_s;
    cfg.drop_prob = case.drop_prob;
    cfg.drop_bursts = case.drop_bursts;
    cfg.drop_burst_max_samples = case.drop_burst_max_samples;
    cfg.n_poses = case.n_poses;
    cfg.min_angle_deg = case.min_angle_deg;
    cfg.max_angle_deg = case.max_angle_deg;
    if let Some((min_s, max_s)) = case.move_s {
        cfg.min_move_s = min_s;
        cfg.max_move_s = max_s;
    }
    (spec, cfg)
}

/// The calibration session of one case and seed, with its truth (what [`run_case`] calibrates).
pub fn calibration_session(case: &Case, seed: u64) -> Result<sim::SimOutput, sim::SimError> {
    let (spec, cfg) = setup(case, seed);
    sim::simulate(&cfg, &spec, SessionKind::Calibration)
}

/// Options of a case: `opts` plus `use_gyr_G` (with the bias from all static intervals) when
/// the simulated unit has a `G`.
fn case_options(case: &Case, opts: &CalibOptions) -> CalibOptions {
    let mut opts = opts.clone();
    if case.gyr_g != Matrix3::zeros() {
        opts.use_gyr_g = true;
        opts.opt_gyr_b = true;
    }
    opts
}

/// Simulate a calibration session and a separate closed-loop test of the same unit, calibrate
/// with `opts` (plus `use_gyr_G` when the case has a `G`), and compare.
pub fn run_case(case: &Case, seed: u64, opts: &CalibOptions) -> CaseResult {
    let (spec, cfg) = setup(case, seed);
    let mut result = CaseResult {
        case: case.name.to_string(),
        seed,
        acc: zero_errors(),
        gyr: zero_errors(),
        gyr_g_error: 0.0,
        orientation_deg: f64::NAN,
        orientation_truth_deg: f64::NAN,
        clipped_samples: 0,
        peak_rate_dps: 0.0,
        warnings: Vec::new(),
        error: None,
    };
    let session = match sim::simulate(&cfg, &spec, SessionKind::Calibration) {
        Ok(s) => s,
        Err(e) => {
            result.error = Some(e.to_string());
            return result;
        }
    };
    result.clipped_samples = session.clipped_samples;
    result.peak_rate_dps = session
        .true_angular_velocity_rads
        .iter()
        .map(|w| w.norm())
        .fold(0.0, f64::max)
        .to_degrees();
    let mut tcfg = SessionConfig::closed_loop_test(case.rate_hz, seed.wrapping_add(1000));
    tcfg.jitter_s = case.jitter_s;
    let test =
        match sim::simulate_with_unit(&tcfg, &spec, &session.unit, SessionKind::ClosedLoopTest) {
            Ok(s) => s,
            Err(e) => {
                result.error = Some(e.to_string());
                return result;
            }
        };
    let opts = case_options(case, opts);
    match calib::calibrate(&session.recording, &opts) {
        Ok(o) => {
            result.warnings = o.warnings.iter().map(|w| w.text.clone()).collect();
            let c = o.calibration;
            result.acc = triad_errors(&c.acc, &session.truth.acc);
            result.gyr = triad_errors(&c.gyr, &session.truth.gyr);
            result.gyr_g_error = (c.gyr_g - session.truth.gyr_g).abs().max();
            let still = tcfg.t_init_s - 1.0;
            result.orientation_deg =
                closed_loop_error_deg(&c, &test.recording, BiasPolicy::TestInitialStill, still);
            result.orientation_truth_deg = closed_loop_error_deg(
                &session.truth,
                &test.recording,
                BiasPolicy::TestInitialStill,
                still,
            );
        }
        Err(e) => result.error = Some(e.to_string()),
    }
    result
}

fn zero_errors() -> TriadErrors {
    TriadErrors {
        scale_ppm: [0.0; 3],
        max_misalignment_deg: 0.0,
        bias_counts: [0.0; 3],
    }
}

/// imu_tk2's behaviour on the same data: its fixed sample counts (101-sample window, 300-sample
/// intervals) and its gyroscope spans, for comparison.
pub fn imu_tk2_like() -> CalibOptions {
    CalibOptions {
        win_n_samples: Some(101),
        interval_n_samples: Some(300),
        legacy_spans: true,
        ..CalibOptions::default()
    }
}

/// The configurations of the coverage sweep (does every reported standard deviation cover the
/// true error as often as a 1-sigma should?): the rate range, short sessions with small and large
/// steps, jitter with drops at 1 kHz, a non-zero `G` with `use_gyr_G`, and a gyroscope bias that
/// drifts five times faster than the preset's.
pub fn coverage_cases() -> Vec<Case> {
    let std = standard_cases();
    let base = std[0].clone();
    vec![
        Case {
            name: "100 Hz",
            rate_hz: 100.0,
            ..base.clone()
        },
        Case {
            name: "2 kHz",
            rate_hz: 2000.0,
            ..base.clone()
        },
        Case {
            name: "24 poses, 20..85 deg",
            n_poses: 24,
            min_angle_deg: 20.0,
            ..base.clone()
        },
        Case {
            name: "1 kHz, jitter + drops",
            rate_hz: 1000.0,
            jitter_s: 0.05e-3,
            drop_prob: 0.002,
            drop_bursts: 6,
            drop_burst_max_samples: 10,
            ..base.clone()
        },
        Case {
            name: "200 Hz, G",
            ..std[3].clone()
        },
        Case {
            name: "200 Hz, 5x gyro drift",
            gyr_drift_factor: 5.0,
            ..base.clone()
        },
        Case {
            name: "200 Hz, full G",
            ..std[4].clone()
        },
        Case {
            name: "200 Hz, acc model error",
            acc_nonlinearity: MODEL_ERROR_NONLINEARITY,
            ..base.clone()
        },
        Case {
            name: "200 Hz, no bias drift",
            gyr_drift_factor: 0.0,
            acc_drift_factor: 0.0,
            ..base.clone()
        },
    ]
}

/// Few poses: 10, 12 and 15 (the initial still period not counted), where the degrees of
/// freedom of the sigmas decide the coverage; each without and with an accelerometer error
/// the model does not have ([`MODEL_ERROR_NONLINEARITY`]), which only the clustered sigmas
/// see and which their few degrees of freedom make hard to see.
pub fn few_pose_cases() -> Vec<Case> {
    let base = standard_cases()[0].clone();
    [
        (10, 0.0, "10 poses"),
        (12, 0.0, "12 poses"),
        (15, 0.0, "15 poses"),
        (10, MODEL_ERROR_NONLINEARITY, "10 poses, model error"),
        (12, MODEL_ERROR_NONLINEARITY, "12 poses, model error"),
        (15, MODEL_ERROR_NONLINEARITY, "15 poses, model error"),
    ]
    .into_iter()
    .map(|(n, k, name)| Case {
        name,
        n_poses: n,
        acc_nonlinearity: k,
        ..base.clone()
    })
    .collect()
}

/// An accelerometer nonlinearity of 0.02 % of the reading per g: an error of up to 0.2 mg in
/// a pose, about the noise of a 3 s hold's mean at 200 Hz (0.12 mg), so the fit's residuals
/// carry it without a warning.
pub const MODEL_ERROR_NONLINEARITY: f64 = 2e-4 / STANDARD_GRAVITY;
const STANDARD_GRAVITY: f64 = 9.80665;
/// Fast moves of [`rotation_cases`]: a move by the smallest angle of the range takes 0.3 s, one
/// by the largest 0.6 s (a quick flip; the minimum-jerk profile peaks at 1.875 times the mean
/// rate, so 135 deg in 0.3 s peaks near 850 deg/s, inside the preset's +-1000 deg/s).
pub const FAST_MOVE_S: (f64, f64) = (0.3, 0.6);

/// A +-250 deg/s gyroscope (32768 counts at 250 deg/s), as many MPU-6050/9250 setups use.
pub const GYR_250_COUNTS_PER_DPS: f64 = 131.0;

/// A +-234 deg/s gyroscope: the 1-2 s turns of 135-180 deg (peaks up to about 250 deg/s) clip
/// it in a few pose changes of some sessions, the cost of a little clipping.
pub const GYR_234_COUNTS_PER_DPS: f64 = 140.0;

/// The sweep of the rotation size between poses (`cargo bench --bench accuracy -- rotation`):
/// at 100 Hz, 200 Hz and 1 kHz, poses of 60-85 deg (the standard session, the reference),
/// 90-135 deg and 135-180 deg, each with the standard 1-2 s moves ("slow") and with
/// [`FAST_MOVE_S`] ("fast"); then at 200 Hz a +-250 deg/s gyroscope with 60-85 deg slow poses
/// (its reference) and 135-180 deg flips, slow and fast (the fast ones clip it), and a
/// +-234 deg/s one with slow 135-180 deg flips (a few clip).
pub fn rotation_cases() -> Vec<Case> {
    let base = standard_cases()[0].clone();
    let slow = None;
    let fast = Some(FAST_MOVE_S);
    let small = (60.0, 85.0);
    let mid = (90.0, 135.0);
    let large = (135.0, 180.0);
    type Row = (
        &'static str,
        f64,
        (f64, f64),
        Option<(f64, f64)>,
        Option<f64>,
    );
    let g250 = Some(GYR_250_COUNTS_PER_DPS);
    let g234 = Some(GYR_234_COUNTS_PER_DPS);
    let rows: [Row; 23] = [
        ("100 Hz, 60-85 deg, slow", 100.0, small, slow, None),
        ("100 Hz, 60-85 deg, fast", 100.0, small, fast, None),
        ("100 Hz, 90-135 deg, slow", 100.0, mid, slow, None),
        ("100 Hz, 90-135 deg, fast", 100.0, mid, fast, None),
        ("100 Hz, 135-180 deg, slow", 100.0, large, slow, None),
        ("100 Hz, 135-180 deg, fast", 100.0, large, fast, None),
        ("200 Hz, 60-85 deg, slow", 200.0, small, slow, None),
        ("200 Hz, 60-85 deg, fast", 200.0, small, fast, None),
        ("200 Hz, 90-135 deg, slow", 200.0, mid, slow, None),
        ("200 Hz, 90-135 deg, fast", 200.0, mid, fast, None),
        ("200 Hz, 135-180 deg, slow", 200.0, large, slow, None),
        ("200 Hz, 135-180 deg, fast", 200.0, large, fast, None),
        ("1 kHz, 60-85 deg, slow", 1000.0, small, slow, None),
        ("1 kHz, 60-85 deg, fast", 1000.0, small, fast, None),
        ("1 kHz, 90-135 deg, slow", 1000.0, mid, slow, None),
        ("1 kHz, 90-135 deg, fast", 1000.0, mid, fast, None),
        ("1 kHz, 135-180 deg, slow", 1000.0, large, slow, None),
        ("1 kHz, 135-180 deg, fast", 1000.0, large, fast, None),
        ("200 Hz, 250 dps, 60-85 deg, slow", 200.0, small, slow, g250),
        (
            "200 Hz, 250 dps, 135-180 deg, slow",
            200.0,
            large,
            slow,
            g250,
        ),
        (
            "200 Hz, 250 dps, 135-180 deg, fast",
            200.0,
            large,
            fast,
            g250,
        ),
        ("200 Hz, 234 dps, 60-85 deg, slow", 200.0, small, slow, g234),
        (
            "200 Hz, 234 dps, 135-180 deg, slow",
            200.0,
            large,
            slow,
            g234,
        ),
    ];
    rows.iter()
        .map(
            |&(name, rate_hz, (lo, hi), move_s, gyr_counts_per_dps)| Case {
                name,
                rate_hz,
                min_angle_deg: lo,
                max_angle_deg: hi,
                move_s,
                gyr_counts_per_dps,
                ..base.clone()
            },
        )
        .collect()
}

/// The reference of a [`rotation_cases`] case: the case of the same rate and gyroscope with
/// the standard 60-85 deg poses and 1-2 s moves (itself for a reference).
pub fn rotation_reference<'a>(cases: &'a [Case], case: &Case) -> Option<&'a Case> {
    cases.iter().find(|c| {
        c.rate_hz == case.rate_hz
            && c.gyr_counts_per_dps == case.gyr_counts_per_dps
            && c.min_angle_deg == 60.0
            && c.max_angle_deg == 85.0
            && c.move_s.is_none()
    })
}

/// Which triad and which kind of parameter a coverage entry is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Sensor {
    Acc,
    Gyr,
}

/// A scale or an off-diagonal misalignment entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Entry {
    Scale,
    Misalignment,
}

/// One parameter entry of one calibration: its true error over its reported standard deviation,
/// for the sigmas of the report and for the textbook ones (independent residuals).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Normalised {
    pub sensor: Sensor,
    pub entry: Entry,
    /// Which one: the axis of a scale, `3 row + column` of a misalignment.
    pub index: usize,
    /// `(estimate - truth) / sigma` with the report's sigma; NaN when the report gives none
    /// (too few degrees of freedom, `calib::uncertainty::small_sample`).
    pub z: f64,
    /// The same with the independent-residual sigma.
    pub z_iid: f64,
    /// The same with the report's sigma before its small-sample factor.
    pub z_first: f64,
}

/// Normalised errors of every scale and free misalignment entry of both triads of one case and
/// seed, or why the simulation or the calibration failed. Entries without even a textbook
/// sigma are left out.
pub fn normalised_errors(
    case: &Case,
    seed: u64,
    opts: &CalibOptions,
) -> Result<Vec<Normalised>, String> {
    let (spec, cfg) = setup(case, seed);
    let session =
        sim::simulate(&cfg, &spec, SessionKind::Calibration).map_err(|e| e.to_string())?;
    let opts = case_options(case, opts);
    let o = calib::calibrate(&session.recording, &opts).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    let triads = [
        (
            Sensor::Acc,
            &o.calibration.acc,
            &session.truth.acc,
            &o.report.accelerometer.std_dev,
            &o.iid_std_dev[0],
            &o.first_order_std_dev[0],
        ),
        (
            Sensor::Gyr,
            &o.calibration.gyr,
            &session.truth.gyr,
            &o.report.gyroscope.std_dev,
            &o.iid_std_dev[1],
            &o.first_order_std_dev[1],
        ),
    ];
    for (sensor, est, truth, sd, iid, first) in triads {
        let mut push = |entry, index, err: f64, s: [Option<f64>; 3]| {
            let z = |s: Option<f64>| s.filter(|v| *v > 0.0).map_or(f64::NAN, |s| err / s);
            if s[1].is_some_and(|v| v > 0.0) {
                out.push(Normalised {
                    sensor,
                    entry,
                    index,
                    z: z(s[0]),
                    z_iid: z(s[1]),
                    z_first: z(s[2]),
                });
            }
        };
        for a in 0..3 {
            push(
                Entry::Scale,
                a,
                est.scale[a] - truth.scale[a],
                [sd.scale[a], iid.scale[a], first.scale[a]],
            );
        }
        for r in 0..3 {
            for c in 0..3 {
                // The accelerometer's T is upper triangular by definition: only r < c is free.
                let free = match sensor {
                    Sensor::Acc => r < c,
                    Sensor::Gyr => r != c,
                };
                if free {
                    push(
                        Entry::Misalignment,
                        3 * r + c,
                        est.t[(r, c)] - truth.t[(r, c)],
                        [
                            sd.misalignment_rows[r][c],
                            iid.misalignment_rows[r][c],
                            first.misalignment_rows[r][c],
                        ],
                    );
                }
            }
        }
    }
    Ok(out)
}
