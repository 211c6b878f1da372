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
            ..base
        },
    ]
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

/// Simulate a calibration session and a separate closed-loop test of the same unit, calibrate
/// with `opts` (plus `use_gyr_G` when the case has a `G`), and compare.
pub fn run_case(case: &Case, seed: u64, opts: &CalibOptions) -> CaseResult {
    let mut spec = SensorSpec::mpu9250_like();
    spec.gyr_g_counts_per_mps2 = case.gyr_g;
    let mut cfg = SessionConfig::calibration(case.rate_hz, seed);
    cfg.jitter_s = case.jitter_s;
    cfg.drop_prob = case.drop_prob;
    cfg.drop_bursts = case.drop_bursts;
    cfg.drop_burst_max_samples = case.drop_burst_max_samples;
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
    let mut opts = opts.clone();
    if case.gyr_g != Matrix3::zeros() {
        opts.use_gyr_g = true;
        opts.opt_gyr_b = true;
    }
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
