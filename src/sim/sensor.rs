//! Physical sensor model of the simulated IMU.
//!
//! Each raw axis `i` of a triad measures the projection of the physical quantity `x` (specific
//! force in m/s^2 or angular rate in rad/s, body frame) on its own sensitive axis `n_i`, scaled by
//! its own gain `s_i` (counts per SI unit):
//!
//! ```text
//! r_i = s_i (n_i . x) + b_i + d_i(t) + s_i sigma e_i            accelerometer
//! r_i = s_i (n_i . w) + b_i + d_i(t) + (G f)_i + s_i sigma e_i   gyroscope
//! ```
//!
//! with a turn-on bias `b_i` (counts, including the `offset` of the count scale), a bias random
//! walk `d_i(t)` starting at zero, white noise `e_i ~ N(0, 1)` with `sigma = density *
//! sqrt(rate_hz / 2)`, then rounding to integer counts and clipping at the
//! full-scale range. `G` (counts per m/s^2) multiplies the true specific force.
//!
//! The density is the one-sided amplitude spectral density, as datasheets quote it (the
//! MPU-9250's 0.01 deg/s/sqrt(Hz) and its 0.1 deg/s RMS at a 92 Hz bandwidth are the same
//! figure), and the noise is band-limited at the Nyquist frequency as an anti-aliased sensor's
//! is, so the per-sample variance is `density^2 * rate_hz / 2`. The Allan-deviation white-noise
//! coefficient (Kalibr's `noise_density`, `sigma(tau) = N / sqrt(tau)`) of such a sensor is
//! `density / sqrt(2)`.
//!
//! This is *not* the calibrator's `T K (r - b)` model run backwards: the truth is derived from it.
//! With `N` the matrix whose rows are the `n_i` and `S = diag(s_i)`, the noise-free reading is
//! `r = S N x + b`, so the exact calibration is `T K = (S N)^-1`, split into unit-diagonal `T` and
//! diagonal `K` by [`TriadParams::from_tk`].
//!
//! Invariants:
//! - the accelerometer's sensitive axes define the body frame: `n_z = (0, 0, 1)`, `n_y` lies in
//!   the body y-z plane, `n_x` is free, so `N` (and therefore the true `T`) is upper triangular;
//! - the gyroscope's axes are non-orthogonal and the whole triad is also slightly rotated with
//!   respect to the body frame, so its true `T` is a full matrix;
//! - the truth's bias is the turn-on bias (the random walk starts at zero at the first instant).
//!
//! A part with a magnetometer ([`SensorSpec::mag`]) carries its spec here and its drawn errors in
//! [`SensorUnit::mag`]; its physics is `magnetometer`'s, and nothing of it reaches the triads.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;

use super::config::{check, SimError};
use super::magnetometer::{MagSpec, MagUnit};
use crate::calib::model::{Calibration, TriadParams};

/// Standard gravity, used only to express datasheet values given in g (not the simulated local
/// gravity, which is `SessionConfig::g_mag`).
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// Ranges from which one unit's errors are drawn, and the noise of one triad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadSpec {
    /// Nominal gain: counts per m/s^2 (accelerometer) or per rad/s (gyroscope).
    pub counts_per_unit: f64,
    /// Each axis' gain is `counts_per_unit * (1 + e)`, `e` uniform in `[-max, max]` (fraction).
    pub max_gain_error: f64,
    /// Each off-axis component of a sensitive axis is `tan(a)`, `a` uniform in `[-max, max]`, rad
    /// (the non-orthogonality).
    pub max_axis_tilt_rad: f64,
    /// Turn-on bias per axis, uniform in `[-max, max]` counts around `offset_counts`.
    pub max_bias_counts: f64,
    /// White-noise density, SI unit per sqrt(Hz) (m/s^2/sqrt(Hz) or rad/s/sqrt(Hz)).
    pub noise_density: f64,
    /// Bias random walk, SI unit per sqrt(s): the bias drifts by `rw * sqrt(t)` (one sigma).
    pub bias_random_walk: f64,
    /// Zero of the count scale: 0 for signed counts, 32768 for unsigned 16-bit counts.
    pub offset_counts: f64,
    /// Readings are clipped to `[offset - full_scale, offset + full_scale - 1]`.
    pub full_scale_counts: f64,
}

/// The sensor type: error ranges, noise, quantisation and range of both triads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSpec {
    pub acc: TriadSpec,
    pub gyr: TriadSpec,
    /// Rotation of the gyroscope triad relative to the body frame: each rotation-vector component
    /// uniform in `[-max, max]`, rad.
    pub gyr_max_misalignment_rad: f64,
    /// True acceleration-sensitive gyroscope bias, counts per m/s^2 (applied to every unit).
    pub gyr_g_counts_per_mps2: Matrix3<f64>,
    /// Quadratic nonlinearity of the accelerometer, per m/s^2: each body-frame component `f_i`
    /// of the specific force is sensed as `f_i (1 + k f_i)` (applied to every unit). The
    /// calibration's model has no such term, so it is an error of each pose that no
    /// parameter absorbs: what the sigmas must cover when the model is not the truth.
    pub acc_nonlinearity_per_mps2: f64,
    /// Round readings to integer counts.
    pub quantize: bool,
    /// The magnetometer, when the part has one.
    pub mag: Option<MagSpec>,
}

/// The drawn (or given) parameters of one triad of one unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadUnit {
    /// Rows are the unit sensitive axes `n_i`, body frame.
    pub axes: Matrix3<f64>,
    /// Gains `s_i`, counts per SI unit.
    pub gains: Vector3<f64>,
    /// Turn-on bias, counts (including the offset of the count scale).
    pub bias_counts: Vector3<f64>,
}

impl TriadUnit {
    /// `S N`: SI value to bias-free counts.
    pub fn response(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.gains) * self.axes
    }

    /// The exact calibration of this triad: `T K = (S N)^-1`, bias as is.
    pub fn truth(&self, triad: &'static str) -> Result<TriadParams, SimError> {
        let tk = self
            .response()
            .try_inverse()
            .ok_or(SimError::DegenerateSensor { triad })?;
        let mut p = TriadParams::from_tk(&tk, self.bias_counts)
            .ok_or(SimError::DegenerateSensor { triad })?;
        // The inverse leaves -0.0 in the structural zeros; written reports should show 0.
        p.t = p.t.map(|v| if v == 0.0 { 0.0 } else { v });
        Ok(p)
    }
}

/// One simulated unit: both triads, its `G`, and its magnetometer's errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorUnit {
    pub acc: TriadUnit,
    pub gyr: TriadUnit,
    /// Counts per m/s^2 of true specific force.
    pub gyr_g_counts_per_mps2: Matrix3<f64>,
    /// [`SensorSpec::acc_nonlinearity_per_mps2`].
    pub acc_nonlinearity_per_mps2: f64,
    /// The magnetometer's hard iron, soft iron and mounting (with a [`SensorSpec::mag`]).
    pub mag: Option<MagUnit>,
}

impl SensorUnit {
    /// The exact calibration of this unit in the `T K (r - b)` form of `calib::model`.
    pub fn truth(&self) -> Result<Calibration, SimError> {
        Ok(Calibration {
            acc: self.acc.truth("accelerometer")?,
            gyr: self.gyr.truth("gyroscope")?,
            gyr_g: self.gyr_g_counts_per_mps2,
        })
    }

    /// Noise-free, unquantised, unclipped raw readings for specific force `f` and rate `w`.
    pub fn ideal_raw(&self, f: &Vector3<f64>, w: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let sensed = f + f.component_mul(f) * self.acc_nonlinearity_per_mps2;
        let acc = self.acc.response() * sensed + self.acc.bias_counts;
        let gyr = self.gyr.response() * w + self.gyr.bias_counts + self.gyr_g_counts_per_mps2 * f;
        (acc, gyr)
    }
}

fn uniform_sym(rng: &mut impl Rng, max: f64) -> f64 {
    max * (2.0 * rng.random::<f64>() - 1.0)
}

/// Largest accepted axis tilt or gyro misalignment: beyond ~10 degrees a part is not "slightly"
/// non-orthogonal and the small-angle draws stop meaning what their names say.
const MAX_ANGLE_ERROR_RAD: f64 = 0.175;

impl TriadSpec {
    fn validate(&self, triad: &str) -> Result<(), SimError> {
        let n = |f: &str| format!("{triad}.{f}");
        check(
            &n("counts_per_unit"),
            self.counts_per_unit,
            self.counts_per_unit > 0.0,
            "a positive number",
        )?;
        check(
            &n("max_gain_error"),
            self.max_gain_error,
            (0.0..=0.2).contains(&self.max_gain_error),
            "a fraction in [0, 0.2]",
        )?;
        check(
            &n("max_axis_tilt_rad"),
            self.max_axis_tilt_rad,
            (0.0..=MAX_ANGLE_ERROR_RAD).contains(&self.max_axis_tilt_rad),
            "an angle in [0, 0.175] rad",
        )?;
        check(
            &n("max_bias_counts"),
            self.max_bias_counts,
            self.max_bias_counts >= 0.0,
            "zero or more counts",
        )?;
        check(
            &n("noise_density"),
            self.noise_density,
            self.noise_density >= 0.0,
            "zero or more",
        )?;
        check(
            &n("bias_random_walk"),
            self.bias_random_walk,
            self.bias_random_walk >= 0.0,
            "zero or more",
        )?;
        check(
            &n("offset_counts"),
            self.offset_counts,
            true,
            "a finite count",
        )?;
        check(
            &n("full_scale_counts"),
            self.full_scale_counts,
            self.full_scale_counts >= 1.0,
            "at least 1 count",
        )
    }

    /// Clip range `[lo, hi]` in counts.
    pub fn range_counts(&self) -> (f64, f64) {
        (
            self.offset_counts - self.full_scale_counts,
            self.offset_counts + self.full_scale_counts - 1.0,
        )
    }

    fn draw_gains_bias(&self, rng: &mut impl Rng) -> (Vector3<f64>, Vector3<f64>) {
        let gains = Vector3::from_fn(|_, _| {
            self.counts_per_unit * (1.0 + uniform_sym(rng, self.max_gain_error))
        });
        let bias =
            Vector3::from_fn(|_, _| self.offset_counts + uniform_sym(rng, self.max_bias_counts));
        (gains, bias)
    }
}

impl SensorSpec {
    /// An InvenSense MPU-9250-like part (datasheet values where it gives them):
    ///
    /// - accelerometer: +-4 g range (int16, 8192 counts per g nominal = 835.4 counts per m/s^2),
    ///   gain errors up to +-1.5 %, axis tilts up to +-0.5 deg per component, turn-on bias up to
    ///   +-250 counts (+-31 mg), noise 300 ug/sqrt(Hz) (datasheet), bias random walk
    ///   10 ug/sqrt(s) (the datasheet gives none: a 4-minute session then drifts by about
    ///   150 ug, several times the tens-of-ug bias instability of this class of part);
    /// - gyroscope: +-1000 deg/s range (int16, 32.8 counts per deg/s = 1879.3 counts per rad/s),
    ///   gain errors up to +-1.5 %, axis tilts up to +-0.5 deg per component plus a triad
    ///   rotation up to +-0.5 deg per component (about 1 deg in total), turn-on bias up to
    ///   +-2 deg/s (+-65.6 counts), noise 0.01 deg/s/sqrt(Hz) (datasheet), bias random walk
    ///   0.001 deg/s/sqrt(s);
    /// - `G` zero, readings quantised;
    /// - its AK8963 magnetometer: [`MagSpec::ak8963_like`].
    pub fn mpu9250_like() -> Self {
        let acc_cpu = 8192.0 / STANDARD_GRAVITY_MPS2;
        let gyr_cpu = 32.8 / 1f64.to_radians();
        Self {
            acc: TriadSpec {
                counts_per_unit: acc_cpu,
                max_gain_error: 0.015,
                max_axis_tilt_rad: 0.5f64.to_radians(),
                max_bias_counts: 250.0,
                noise_density: 300e-6 * STANDARD_GRAVITY_MPS2,
                bias_random_walk: 10e-6 * STANDARD_GRAVITY_MPS2,
                offset_counts: 0.0,
                full_scale_counts: 32768.0,
            },
            gyr: TriadSpec {
                counts_per_unit: gyr_cpu,
                max_gain_error: 0.015,
                max_axis_tilt_rad: 0.5f64.to_radians(),
                max_bias_counts: 2.0 * 32.8,
                noise_density: 0.01f64.to_radians(),
                bias_random_walk: 0.001f64.to_radians(),
                offset_counts: 0.0,
                full_scale_counts: 32768.0,
            },
            gyr_max_misalignment_rad: 0.5f64.to_radians(),
            gyr_g_counts_per_mps2: Matrix3::zeros(),
            acc_nonlinearity_per_mps2: 0.0,
            quantize: true,
            mag: Some(MagSpec::ak8963_like()),
        }
    }

    /// An Xsens-MTi-like part as in IMU-TK's reference recording: unsigned 16-bit counts centred
    /// at 32768 (clipped to 0..=65535):
    ///
    /// - accelerometer: 4060 counts per g (414.0 counts per m/s^2, so about +-8 g of range),
    ///   gain errors up to +-1 %, axis tilts up to +-1 deg, turn-on bias up to +-500 counts,
    ///   noise 1.13e-3 m/s^2/sqrt(Hz) (115 ug/sqrt(Hz): the 3.3-count standard deviation at 100 Hz
    ///   of the reference recording's initial still), bias random walk 1e-4 m/s^2/sqrt(s);
    /// - gyroscope: 4775 counts per rad/s (about +-393 deg/s of range), gain errors up to
    ///   +-1 %, axis tilts up to +-1 deg plus a triad rotation up to +-1.5 deg, turn-on bias up
    ///   to +-350 counts, noise 7.85e-4 rad/s/sqrt(Hz) (the reference's 26.5 counts at 100 Hz),
    ///   bias random walk 1e-5 rad/s/sqrt(s);
    /// - `G` zero, readings quantised;
    /// - no magnetometer (the reference recording has none).
    pub fn xsens_like() -> Self {
        Self {
            acc: TriadSpec {
                counts_per_unit: 4060.0 / STANDARD_GRAVITY_MPS2,
                max_gain_error: 0.01,
                max_axis_tilt_rad: 1f64.to_radians(),
                max_bias_counts: 500.0,
                noise_density: 1.13e-3,
                bias_random_walk: 1e-4,
                offset_counts: 32768.0,
                full_scale_counts: 32768.0,
            },
            gyr: TriadSpec {
                counts_per_unit: 4775.0,
                max_gain_error: 0.01,
                max_axis_tilt_rad: 1f64.to_radians(),
                max_bias_counts: 350.0,
                noise_density: 7.85e-4,
                bias_random_walk: 1e-5,
                offset_counts: 32768.0,
                full_scale_counts: 32768.0,
            },
            gyr_max_misalignment_rad: 1.5f64.to_radians(),
            gyr_g_counts_per_mps2: Matrix3::zeros(),
            acc_nonlinearity_per_mps2: 0.0,
            quantize: true,
            mag: None,
        }
    }

    /// The same part without noise, drift or quantisation (range clipping stays: it is part of
    /// the physics, and the presets' ranges are not reached by the default sessions); its
    /// magnetometer too ([`MagSpec::noise_free`]).
    pub fn noise_free(mut self) -> Self {
        for t in [&mut self.acc, &mut self.gyr] {
            t.noise_density = 0.0;
            t.bias_random_walk = 0.0;
        }
        self.quantize = false;
        self.mag = self.mag.map(MagSpec::noise_free);
        self
    }

    /// Check every field; errors name the field.
    pub fn validate(&self) -> Result<(), SimError> {
        self.acc.validate("acc")?;
        self.gyr.validate("gyr")?;
        check(
            "gyr_max_misalignment_rad",
            self.gyr_max_misalignment_rad,
            (0.0..=MAX_ANGLE_ERROR_RAD).contains(&self.gyr_max_misalignment_rad),
            "an angle in [0, 0.175] rad",
        )?;
        for v in self.gyr_g_counts_per_mps2.iter() {
            check("gyr_g_counts_per_mps2", *v, true, "finite entries")?;
        }
        check(
            "acc_nonlinearity_per_mps2",
            self.acc_nonlinearity_per_mps2,
            self.acc_nonlinearity_per_mps2.abs() <= 1e-3,
            "at most 1e-3 per m/s^2 in size",
        )?;
        self.mag.as_ref().map_or(Ok(()), MagSpec::validate)
    }

    /// Draw one unit's errors. The accelerometer's axes are upper triangular by construction
    /// (they define the body frame); the gyroscope's are tilted and then rotated as a whole.
    /// The magnetometer's (with a [`SensorSpec::mag`]) come from the draws after the triads',
    /// so the triads are the same with or without it; `session::unit_of_seed` draws it from a
    /// stream of its own instead.
    pub fn draw_unit(&self, rng: &mut impl Rng) -> SensorUnit {
        let at = self.acc.max_axis_tilt_rad;
        let mut tan = |max: f64| uniform_sym(rng, max).tan();
        let n_x = Vector3::new(1.0, tan(at), tan(at)).normalize();
        let n_y = Vector3::new(0.0, 1.0, tan(at)).normalize();
        let n_z = Vector3::z();
        let acc_axes = Matrix3::from_rows(&[n_x.transpose(), n_y.transpose(), n_z.transpose()]);

        let gt = self.gyr.max_axis_tilt_rad;
        let g_x = Vector3::new(1.0, tan(gt), tan(gt)).normalize();
        let g_y = Vector3::new(tan(gt), 1.0, tan(gt)).normalize();
        let g_z = Vector3::new(tan(gt), tan(gt), 1.0).normalize();
        let gm = self.gyr_max_misalignment_rad;
        let rot = UnitQuaternion::from_scaled_axis(Vector3::new(
            uniform_sym(rng, gm),
            uniform_sym(rng, gm),
            uniform_sym(rng, gm),
        ));
        let gyr_axes = Matrix3::from_rows(&[
            (rot * g_x).transpose(),
            (rot * g_y).transpose(),
            (rot * g_z).transpose(),
        ]);

        let (acc_gains, acc_bias) = self.acc.draw_gains_bias(rng);
        let (gyr_gains, gyr_bias) = self.gyr.draw_gains_bias(rng);
        SensorUnit {
            acc: TriadUnit {
                axes: acc_axes,
                gains: acc_gains,
                bias_counts: acc_bias,
            },
            gyr: TriadUnit {
                axes: gyr_axes,
                gains: gyr_gains,
                bias_counts: gyr_bias,
            },
            gyr_g_counts_per_mps2: self.gyr_g_counts_per_mps2,
            acc_nonlinearity_per_mps2: self.acc_nonlinearity_per_mps2,
            mag: self.mag.map(|m| m.draw_unit(rng)),
        }
    }
}

/// One raw reading of both triads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    pub acc_raw: Vector3<f64>,
    pub gyr_raw: Vector3<f64>,
    /// Some axis of either triad hit the full-scale range.
    pub clipped: bool,
}

/// Per-triad running state: noise levels in counts and the drifting bias.
#[derive(Debug, Clone, Copy, PartialEq)]
struct TriadState {
    response: Matrix3<f64>,
    bias: Vector3<f64>,
    noise_std_counts: Vector3<f64>,
    drift_step_counts: Vector3<f64>,
    drift_counts: Vector3<f64>,
    range: (f64, f64),
}

impl TriadState {
    fn new(spec: &TriadSpec, unit: &TriadUnit, rate_hz: f64) -> Self {
        // Noise and drift act on the sensing element of each axis, in SI units, so they reach
        // the counts through that axis' own gain.
        Self {
            response: unit.response(),
            bias: unit.bias_counts,
            noise_std_counts: unit.gains * (spec.noise_density * (0.5 * rate_hz).sqrt()),
            drift_step_counts: unit.gains * (spec.bias_random_walk / rate_hz.sqrt()),
            drift_counts: Vector3::zeros(),
            range: spec.range_counts(),
        }
    }

    /// Noisy, drifting reading before quantisation and clipping; advances the drift.
    fn read(&mut self, x: &Vector3<f64>, extra: &Vector3<f64>, rng: &mut impl Rng) -> Vector3<f64> {
        let noise = Vector3::from_fn(|i, _| {
            self.noise_std_counts[i] * rng.sample::<f64, _>(StandardNormal)
        });
        let r = self.response * x + self.bias + self.drift_counts + extra + noise;
        // Drawn even when the walk is zero, so that the noise stream does not depend on it.
        let step = Vector3::from_fn(|i, _| {
            self.drift_step_counts[i] * rng.sample::<f64, _>(StandardNormal)
        });
        self.drift_counts += step;
        r
    }
}

/// A running sensor: a unit plus its noise, drift, quantisation and range, at one sample rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    acc: TriadState,
    gyr: TriadState,
    gyr_g: Matrix3<f64>,
    acc_nonlinearity: f64,
    quantize: bool,
}

impl Sensor {
    /// `rate_hz` must be positive (the session validates it).
    pub fn new(spec: &SensorSpec, unit: &SensorUnit, rate_hz: f64) -> Self {
        Self {
            acc: TriadState::new(&spec.acc, &unit.acc, rate_hz),
            gyr: TriadState::new(&spec.gyr, &unit.gyr, rate_hz),
            gyr_g: unit.gyr_g_counts_per_mps2,
            acc_nonlinearity: unit.acc_nonlinearity_per_mps2,
            quantize: spec.quantize,
        }
    }

    /// Read specific force `f` (m/s^2) and angular rate `w` (rad/s), both body frame, at the
    /// next sample instant. Uses a fixed number of draws from `rng` per call.
    pub fn read(&mut self, f: &Vector3<f64>, w: &Vector3<f64>, rng: &mut impl Rng) -> Reading {
        let sensed = f + f.component_mul(f) * self.acc_nonlinearity;
        let acc = self.acc.read(&sensed, &Vector3::zeros(), rng);
        let gyr = self.gyr.read(w, &(self.gyr_g * f), rng);
        let (acc_raw, c1) = self.finish(acc, self.acc.range);
        let (gyr_raw, c2) = self.finish(gyr, self.gyr.range);
        Reading {
            acc_raw,
            gyr_raw,
            clipped: c1 || c2,
        }
    }

    fn finish(&self, r: Vector3<f64>, (lo, hi): (f64, f64)) -> (Vector3<f64>, bool) {
        let r = if self.quantize { r.map(f64::round) } else { r };
        let clipped = r.iter().any(|v| *v < lo || *v > hi);
        (r.map(|v| v.clamp(lo, hi)), clipped)
    }

    /// Current bias drift of (accelerometer, gyroscope), counts.
    pub fn drift_counts(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.acc.drift_counts, self.gyr.drift_counts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn random_vec(rng: &mut ChaCha8Rng, scale: f64) -> Vector3<f64> {
        Vector3::from_fn(|_, _| uniform_sym(rng, scale))
    }

    #[test]
    fn accelerometer_truth_is_upper_triangular_and_gyro_truth_is_not() {
        for seed in 0..20 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for spec in [SensorSpec::mpu9250_like(), SensorSpec::xsens_like()] {
                let unit = spec.draw_unit(&mut rng);
                let truth = unit.truth().expect("well-conditioned unit");
                let t = truth.acc.t;
                assert_eq!(t[(1, 0)], 0.0);
                assert_eq!(t[(2, 0)], 0.0);
                assert_eq!(t[(2, 1)], 0.0);
                for i in 0..3 {
                    assert!((t[(i, i)] - 1.0).abs() < 1e-15);
                    assert!((truth.gyr.t[(i, i)] - 1.0).abs() < 1e-15);
                }
                // The upper entries are the non-orthogonality: non-zero, below the draw range.
                assert!(t[(0, 1)] != 0.0 && t[(0, 2)] != 0.0 && t[(1, 2)] != 0.0);
                let lower = truth.gyr.t[(1, 0)].abs() + truth.gyr.t[(2, 0)].abs();
                assert!(lower > 0.0, "gyro T has free lower entries");
                assert!(truth.gyr.t.abs().max() <= 1.0);
            }
        }
    }

    #[test]
    fn truth_inverts_the_noise_free_physics_including_g() {
        let mut spec = SensorSpec::mpu9250_like();
        spec.gyr_g_counts_per_mps2 = Matrix3::new(0.8, -0.3, 0.1, 0.2, 0.5, -0.6, -0.4, 0.05, 1.1);
        let spec = spec.noise_free();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let unit = spec.draw_unit(&mut rng);
        let truth = unit.truth().expect("truth");
        assert_eq!(truth.gyr_g, spec.gyr_g_counts_per_mps2);
        let mut sensor = Sensor::new(&spec, &unit, 200.0);
        for _ in 0..1000 {
            let f = random_vec(&mut rng, 30.0);
            let w = random_vec(&mut rng, 10.0);
            let r = sensor.read(&f, &w, &mut rng);
            assert!(!r.clipped);
            let a = truth.apply_acc(&r.acc_raw);
            assert!((a - f).norm() < 1e-9, "acc {a} vs {f}");
            let g = truth.apply_gyr(&r.gyr_raw, &a);
            assert!((g - w).norm() < 1e-9, "gyr {g} vs {w}");
        }
    }

    #[test]
    fn raw_readings_are_integers_and_clip_at_full_scale() {
        let spec = SensorSpec::mpu9250_like();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let unit = spec.draw_unit(&mut rng);
        let mut sensor = Sensor::new(&spec, &unit, 200.0);
        let r = sensor.read(&Vector3::new(0.0, 0.0, 9.8), &Vector3::zeros(), &mut rng);
        assert!(!r.clipped);
        assert!(r
            .acc_raw
            .iter()
            .chain(r.gyr_raw.iter())
            .all(|v| v.fract() == 0.0));
        assert!((r.acc_raw.z - 8192.0).abs() < 8192.0 * 0.02 + 300.0);
        // 6 g on x exceeds the +-4 g range.
        let r = sensor.read(&Vector3::new(60.0, 0.0, 0.0), &Vector3::zeros(), &mut rng);
        assert!(r.clipped);
        assert_eq!(r.acc_raw.x, 32767.0);
        let r = sensor.read(&Vector3::zeros(), &Vector3::new(0.0, -30.0, 0.0), &mut rng);
        assert!(r.clipped);
        assert_eq!(r.gyr_raw.y, -32768.0);
    }

    #[test]
    fn xsens_like_counts_are_unsigned_around_32768() {
        let spec = SensorSpec::xsens_like();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let unit = spec.draw_unit(&mut rng);
        let mut sensor = Sensor::new(&spec, &unit, 100.0);
        let r = sensor.read(&Vector3::new(0.0, 0.0, 9.81), &Vector3::zeros(), &mut rng);
        assert!((r.acc_raw.x - 32768.0).abs() < 600.0);
        assert!((r.acc_raw.z - 32768.0 - 4060.0).abs() < 4060.0 * 0.02 + 600.0);
        assert!((r.gyr_raw - Vector3::repeat(32768.0)).abs().max() < 450.0);
        let r = sensor.read(&Vector3::new(-200.0, 0.0, 0.0), &Vector3::zeros(), &mut rng);
        assert!(r.clipped && r.acc_raw.x == 0.0);
        assert_eq!(spec.acc.range_counts(), (0.0, 65535.0));
    }

    #[test]
    fn the_magnetometer_s_draws_come_after_the_triads() {
        let with = SensorSpec::mpu9250_like();
        let without = SensorSpec { mag: None, ..with };
        let a = with.draw_unit(&mut ChaCha8Rng::seed_from_u64(4));
        let b = without.draw_unit(&mut ChaCha8Rng::seed_from_u64(4));
        assert!(a.mag.is_some() && b.mag.is_none());
        assert_eq!(SensorUnit { mag: None, ..a }, b);
        assert!(SensorSpec::xsens_like().mag.is_none());
    }

    #[test]
    fn validation_names_the_bad_field() {
        let mut spec = SensorSpec::mpu9250_like();
        spec.gyr.noise_density = -1.0;
        match spec.validate() {
            Err(SimError::InvalidSetting { name, .. }) => assert_eq!(name, "gyr.noise_density"),
            other => panic!("unexpected {other:?}"),
        }
        let mut spec = SensorSpec::xsens_like();
        spec.acc.counts_per_unit = f64::NAN;
        assert!(spec.validate().is_err());
        assert!(SensorSpec::mpu9250_like().validate().is_ok());
        assert!(SensorSpec::xsens_like().validate().is_ok());
        let mut spec = SensorSpec::mpu9250_like();
        if let Some(m) = &mut spec.mag {
            m.noise_ut = -1.0;
        }
        assert!(spec.validate().is_err());
    }
}
