//! Accuracy of the calibration on simulated sessions with known truth: the configurations the
//! targets are stated for, shared by the accuracy tests and the accuracy benchmark.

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
    pub error: Option<String>,
}

/// The simulated unit and the calibration session of one case and seed.
fn setup(case: &Case, seed: u64) -> (SensorSpec, SessionConfig) {
    let mut spec = SensorSpec::mpu9250_like();
    spec.gyr_g_counts_per_mps2 = case.gyr_g;
    spec.gyr.bias_random_walk *= case.gyr_drift_factor;
    spec.acc.bias_random_walk *= case.acc_drift_factor;
    spec.acc_nonlinearity_per_mps2 = case.acc_nonlinearity;
    let mut cfg = SessionConfig::calibration(case.rate_hz, seed);
    cfg.jitter_s = case.jitter_s;
    cfg.drop_prob = case.drop_prob;
    cfg.drop_bursts = case.drop_bursts;
    cfg.drop_burst_max_samples = case.drop_burst_max_samples;
    cfg.n_poses = case.n_poses;
    cfg.min_angle_deg = case.min_angle_deg;
    cfg.max_angle_deg = case.max_angle_deg;
    (spec, cfg)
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
        error: None,
    };
    let session = match sim::simulate(&cfg, &spec, SessionKind::Calibration) {
        Ok(s) => s,
        Err(e) => {
            result.error = Some(e.to_string());
            return result;
        }
    };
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
