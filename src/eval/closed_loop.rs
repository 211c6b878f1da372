//! Scoring a calibration on a closed-loop test recording (the imu_tk2 report's section 5): the
//! recording starts and ends still, in the same orientation, so whatever the integration says
//! moved between the two ends is error.
//!
//! - Orientation: the calibrated gyroscope integrated (RK4) from the first to the last sample;
//!   the error is the angle of the final rotation.
//! - Velocity: a Madgwick filter tracks the attitude from the first sample; from `discard_s` on
//!   (while it converged the IMU was still) the calibrated acceleration is rotated into the world
//!   frame, gravity removed, and integrated; the error is the norm of the final velocity.
//!
//! Pure: a calibration and a recording in, two numbers out.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::madgwick::Madgwick;
use crate::calib::detect::{self, Interval};
use crate::calib::model::{Calibration, TriadParams};
use crate::calib::rotation;
use crate::sample::Recording;

/// How the gyroscope bias is taken when integrating a test recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum BiasPolicy {
    /// The calibration's own bias.
    Calibration,
    /// Re-estimated from the test's initial still period (the bias changes at every power-on).
    TestInitialStill,
}

/// Integrate the whole recording's calibrated gyroscope into the final orientation relative to
/// the start; returns its rotation angle in degrees (the closed-loop error, since the recording
/// ends in its starting orientation). `still_s` is the length of the initial still period used by
/// [`BiasPolicy::TestInitialStill`].
pub fn closed_loop_error_deg(
    cal: &Calibration,
    rec: &Recording,
    policy: BiasPolicy,
    still_s: f64,
) -> f64 {
    let opts = EvalOptions {
        still_s,
        ..EvalOptions::default()
    };
    score(cal, rec, policy, &opts).orientation_error_deg
}

/// Same-orientation check used by tests: the rotation between two attitude matrices, degrees.
pub fn rotation_between_deg(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let r = a.transpose() * b;
    (((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0))
        .acos()
        .to_degrees()
}

/// Settings of the scoring.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EvalOptions {
    /// Madgwick gain [rad/s].
    pub beta: f64,
    /// Local gravity [m/s^2], removed from the world-frame acceleration.
    pub g_mag: f64,
    /// Seconds at the start during which the filter converges and velocity is not integrated.
    pub discard_s: f64,
    /// Length of the initial still period (s) that re-estimated gyroscope biases come from.
    pub still_s: f64,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            beta: 0.05,
            g_mag: 9.805622,
            discard_s: 20.0,
            still_s: 10.0,
        }
    }
}

/// The two closed-loop errors of one calibration on one test recording.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    pub orientation_error_deg: f64,
    pub velocity_error_mps: f64,
}

/// The samples of the first `still_s` seconds.
fn initial_still(rec: &Recording, still_s: f64) -> Interval {
    Interval {
        start: 0,
        end: detect::end_after(&rec.t_s, 0, still_s),
    }
}

/// `cal` with its gyroscope bias taken as `policy` says.
pub fn with_bias_policy(
    cal: &Calibration,
    rec: &Recording,
    policy: BiasPolicy,
    still_s: f64,
) -> Calibration {
    let mut cal = *cal;
    if policy == BiasPolicy::TestInitialStill && !rec.is_empty() {
        let iv = initial_still(rec, still_s);
        let mut s = Vector3::zeros();
        for k in iv.start..=iv.end {
            let a = cal.apply_acc(&rec.acc_raw[k]);
            s += rec.gyr_raw[k] - cal.gyr_g * a;
        }
        cal.gyr.bias = s / iv.len() as f64;
    }
    cal
}

/// Score `cal` (its bias taken per `policy`) on the closed-loop recording `rec`.
pub fn score(cal: &Calibration, rec: &Recording, policy: BiasPolicy, opts: &EvalOptions) -> Score {
    if rec.len() < 2 {
        return Score {
            orientation_error_deg: 0.0,
            velocity_error_mps: 0.0,
        };
    }
    let cal = with_bias_policy(cal, rec, policy, opts.still_s);
    let t0 = rec.t_s[0];
    let a0 = cal.apply_acc(&rec.acc_raw[0]);
    let mut w_prev = cal.apply_gyr(&rec.gyr_raw[0], &a0);
    let mut q = rotation::IDENTITY;
    let mut filter = Madgwick::levelled(opts.beta, &a0).starting_rate(&w_prev);
    let up = Vector3::new(0.0, 0.0, opts.g_mag);
    let mut lin_prev: Option<Vector3<f64>> = None;
    let mut v = Vector3::zeros();
    for k in 1..rec.len() {
        let dt = rec.t_s[k] - rec.t_s[k - 1];
        let a = cal.apply_acc(&rec.acc_raw[k]);
        let w = cal.apply_gyr(&rec.gyr_raw[k], &a);
        q = rotation::rk4_step(&q, &w_prev, &w, dt);
        filter.update(&w, &a, dt);
        if rec.t_s[k] - t0 >= opts.discard_s {
            let lin = filter.to_world(&a) - up;
            if let Some(p) = lin_prev {
                v += (p + lin) * (0.5 * dt);
            }
            lin_prev = Some(lin);
        }
        w_prev = w;
    }
    Score {
        orientation_error_deg: rotation::angle(&q).to_degrees(),
        velocity_error_mps: v.norm(),
    }
}

/// The uncalibrated reading of a test, as the report's baseline: datasheet scales, no
/// misalignment, a fixed accelerometer offset, and the gyroscope bias from the test's own
/// initial still period (whatever the policy: there is no calibration to take it from).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Baseline {
    /// Accelerometer datasheet scale [m/s^2 per count].
    pub acc_scale: f64,
    /// Gyroscope datasheet scale [rad/s per count].
    pub gyr_scale: f64,
    /// Accelerometer zero offset (counts) (0 for signed counts, 32768 for unsigned ones).
    pub acc_offset: f64,
}

impl Baseline {
    /// imu_tk2's nominal values: 16384 counts per g, 250 deg/s full scale of int16.
    pub fn imu_tk2(g_mag: f64) -> Self {
        Self {
            acc_scale: g_mag / 16384.0,
            gyr_scale: 250.0_f64.to_radians() / 32768.0,
            acc_offset: 0.0,
        }
    }

    /// The baseline calibration for one test recording.
    pub fn calibration(&self, rec: &Recording, still_s: f64) -> Calibration {
        let mut cal = Calibration {
            acc: TriadParams::nominal(self.acc_scale, Vector3::repeat(self.acc_offset)),
            gyr: TriadParams::nominal(self.gyr_scale, Vector3::zeros()),
            gyr_g: nalgebra::Matrix3::zeros(),
        };
        cal = with_bias_policy(&cal, rec, BiasPolicy::TestInitialStill, still_s);
        cal
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, SensorSpec, SessionConfig, SessionKind};

    fn test_session(seed: u64) -> crate::sim::SimOutput {
        simulate(
            &SessionConfig::closed_loop_test(200.0, seed),
            &SensorSpec::mpu9250_like(),
            SessionKind::ClosedLoopTest,
        )
        .expect("simulated test")
    }

    #[test]
    fn the_truth_scores_at_the_noise_floor_and_a_2_percent_gyro_scale_error_does_not() {
        let sim = test_session(5);
        let opts = EvalOptions::default();
        let truth = score(&sim.truth, &sim.recording, BiasPolicy::Calibration, &opts);
        // Noise floor: without noise the truth integrates to 1e-10 deg; the simulated MPU-9250's
        // white noise and bias random walk leave 0.27-0.90 deg over seeds 1-8 of this 96 s test.
        assert!(truth.orientation_error_deg < 1.5, "{truth:?}");
        let mut off = sim.truth;
        off.gyr.scale.z *= 1.02;
        let bad = score(&off, &sim.recording, BiasPolicy::Calibration, &opts);
        // Two full turns about z with 2 % too much scale: about 14 degrees.
        assert!(bad.orientation_error_deg > 5.0, "{bad:?}");
        assert!(
            bad.orientation_error_deg > 5.0 * truth.orientation_error_deg,
            "{bad:?} vs {truth:?}"
        );
    }

    #[test]
    fn without_noise_the_truth_integrates_to_rounding_error() {
        // The scoring itself adds no error: readings of the true unit without noise, drift or
        // quantisation, attitude from the gyroscope alone (beta = 0).
        let sim = simulate(
            &SessionConfig::closed_loop_test(200.0, 9),
            &SensorSpec::mpu9250_like().noise_free(),
            SessionKind::ClosedLoopTest,
        )
        .expect("simulated test");
        let opts = EvalOptions {
            beta: 0.0,
            ..EvalOptions::default()
        };
        let s = score(&sim.truth, &sim.recording, BiasPolicy::Calibration, &opts);
        assert!(s.orientation_error_deg < 1e-6, "{s:?}");
        assert!(s.velocity_error_mps < 1e-6, "{s:?}");
    }

    #[test]
    fn velocity_error_grows_with_an_accelerometer_error() {
        let sim = test_session(6);
        let opts = EvalOptions::default();
        let truth = score(&sim.truth, &sim.recording, BiasPolicy::Calibration, &opts);
        let mut off = sim.truth;
        off.acc.scale *= 1.01;
        let bad = score(&off, &sim.recording, BiasPolicy::Calibration, &opts);
        // 1 % of g for the ~70 s after the discarded start is several m/s; the truth integrates
        // only noise and the filter's tilt error (0.02-0.05 m/s over seeds 1-8; exactly 0
        // without noise and with beta = 0).
        assert!(truth.velocity_error_mps < 0.1, "{truth:?}");
        assert!(bad.velocity_error_mps > 3.0, "{bad:?}");
        assert!(
            bad.velocity_error_mps > 5.0 * truth.velocity_error_mps,
            "{bad:?} vs {truth:?}"
        );
    }

    #[test]
    fn the_test_bias_policy_absorbs_a_power_on_bias_change() {
        let sim = test_session(7);
        let opts = EvalOptions::default();
        let mut shifted = sim.truth;
        // A bias from another power-on: 0.5 deg/s off on every axis.
        shifted.gyr.bias += Vector3::repeat(0.5_f64.to_radians() / sim.truth.gyr.scale.x);
        let own = score(&shifted, &sim.recording, BiasPolicy::Calibration, &opts);
        let test = score(
            &shifted,
            &sim.recording,
            BiasPolicy::TestInitialStill,
            &opts,
        );
        assert!(own.orientation_error_deg > 10.0, "{own:?}");
        assert!(test.orientation_error_deg < 0.5, "{test:?}");
    }

    #[test]
    fn the_baseline_uses_datasheet_scales_and_the_tests_still_bias() {
        let sim = test_session(8);
        let b = Baseline::imu_tk2(9.805622);
        let cal = b.calibration(&sim.recording, 10.0);
        assert_eq!(cal.acc.scale.x, 9.805622 / 16384.0);
        let iv = initial_still(&sim.recording, 10.0);
        let mean_x: f64 = sim.recording.gyr_raw[iv.start..=iv.end]
            .iter()
            .map(|g| g.x)
            .sum::<f64>()
            / iv.len() as f64;
        assert!((cal.gyr.bias.x - mean_x).abs() < 1e-9);
    }
}
