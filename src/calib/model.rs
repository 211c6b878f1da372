//! The sensor model `x = T * K * (r - b)` and the parameter types that carry it.
//!
//! Invariants kept here (method doc, section 10):
//! - the model order is misalignment times scale, `T * K`, applied to the bias-corrected raw reading;
//! - `T` has ones on its diagonal; for the accelerometer it is upper triangular (the body frame is
//!   the one in which the accelerometer's `T` is upper triangular);
//! - `K` is diagonal and carries the unit conversion (m/s^2 or rad/s per raw count);
//! - `G` is stored in raw gyroscope counts per m/s^2 and multiplies the *calibrated* accelerometer
//!   reading: `w = T K (r - b - G a_cal)`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::sample::Recording;

/// Scale, misalignment and bias of one triad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriadParams {
    /// Misalignment matrix, unit diagonal.
    pub t: Matrix3<f64>,
    /// Diagonal of the scale matrix `K`: physical units per raw count.
    pub scale: Vector3<f64>,
    /// Bias in raw counts.
    pub bias: Vector3<f64>,
}

impl TriadParams {
    /// The identity calibration for raw data already in physical units.
    pub fn identity() -> Self {
        Self {
            t: Matrix3::identity(),
            scale: Vector3::new(1.0, 1.0, 1.0),
            bias: Vector3::zeros(),
        }
    }

    /// Isotropic scale, no misalignment, given bias.
    pub fn nominal(scale: f64, bias: Vector3<f64>) -> Self {
        Self {
            t: Matrix3::identity(),
            scale: Vector3::new(scale, scale, scale),
            bias,
        }
    }

    /// `K` as a matrix.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&self.scale)
    }

    /// `T * K`, the matrix that maps bias-corrected counts to physical units.
    pub fn tk(&self) -> Matrix3<f64> {
        self.t * self.k()
    }

    /// Split a general matrix `M = T K` into unit-diagonal `T` and diagonal `K`.
    /// Returns `None` when a diagonal entry of `M` is zero or not finite.
    pub fn from_tk(m: &Matrix3<f64>, bias: Vector3<f64>) -> Option<Self> {
        let scale = Vector3::new(m[(0, 0)], m[(1, 1)], m[(2, 2)]);
        if scale.iter().any(|s| !s.is_finite() || *s == 0.0) {
            return None;
        }
        let mut t = *m;
        for c in 0..3 {
            for r in 0..3 {
                t[(r, c)] = m[(r, c)] / scale[c];
            }
        }
        Some(Self { t, scale, bias })
    }

    /// Calibrated value of one raw reading.
    pub fn apply(&self, raw: &Vector3<f64>) -> Vector3<f64> {
        self.tk() * (raw - self.bias)
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.t.iter().all(|v| v.is_finite())
            && self.scale.iter().all(|v| v.is_finite())
            && self.bias.iter().all(|v| v.is_finite())
    }
}

/// A complete IMU calibration: both triads and the acceleration-sensitive gyroscope bias.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    pub acc: TriadParams,
    pub gyr: TriadParams,
    /// Raw gyroscope counts per m/s^2 of calibrated acceleration (zero unless estimated).
    pub gyr_g: Matrix3<f64>,
}

impl Calibration {
    /// Calibrated acceleration in m/s^2.
    pub fn apply_acc(&self, acc_raw: &Vector3<f64>) -> Vector3<f64> {
        self.acc.apply(acc_raw)
    }

    /// Calibrated angular rate in rad/s; `acc_mps2` is the calibrated acceleration of the same
    /// instant (only used when `G` is non-zero).
    pub fn apply_gyr(&self, gyr_raw: &Vector3<f64>, acc_mps2: &Vector3<f64>) -> Vector3<f64> {
        self.gyr.tk() * (gyr_raw - self.gyr.bias - self.gyr_g * acc_mps2)
    }
}

/// Plain-array form of the parameters for the JSON report (row-major matrices).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TriadParamsJson {
    pub misalignment_rows: [[f64; 3]; 3],
    pub scale: [f64; 3],
    pub bias_counts: [f64; 3],
}

impl From<&TriadParams> for TriadParamsJson {
    fn from(p: &TriadParams) -> Self {
        Self {
            misalignment_rows: rows(&p.t),
            scale: [p.scale.x, p.scale.y, p.scale.z],
            bias_counts: [p.bias.x, p.bias.y, p.bias.z],
        }
    }
}

/// Row-major copy of a matrix (nalgebra iterates columns: writers must not iterate directly).
pub fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

/// Matrix from row-major arrays.
pub fn from_rows(r: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
    )
}

/// Calibrated samples of a whole recording (m/s^2, rad/s), `G` applied with the calibrated
/// acceleration of the same sample.
pub fn apply_recording(
    cal: &Calibration,
    rec: &Recording,
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>) {
    let acc: Vec<Vector3<f64>> = rec.acc_raw.iter().map(|a| cal.apply_acc(a)).collect();
    let gyr = rec
        .gyr_raw
        .iter()
        .zip(&acc)
        .map(|(g, a)| cal.apply_gyr(g, a))
        .collect();
    (acc, gyr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tk_split_roundtrips_an_asymmetric_matrix() {
        let t = Matrix3::new(1.0, -0.01, 0.02, 0.003, 1.0, -0.004, -0.005, 0.006, 1.0);
        let p = TriadParams {
            t,
            scale: Vector3::new(2.0e-3, 2.1e-3, 2.2e-3),
            bias: Vector3::new(1.0, 2.0, 3.0),
        };
        let back = TriadParams::from_tk(&p.tk(), p.bias).expect("finite diagonal");
        assert!((back.t - t).abs().max() < 1e-15);
        assert!((back.scale - p.scale).abs().max() < 1e-18);
    }

    #[test]
    fn rows_are_rows_not_columns() {
        let m = Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0);
        assert_eq!(rows(&m)[0], [1.0, 2.0, 3.0]);
        assert_eq!(from_rows(&rows(&m)), m);
    }

    #[test]
    fn gyro_g_term_is_subtracted_with_the_model_sign() {
        let mut cal = Calibration {
            acc: TriadParams::identity(),
            gyr: TriadParams::identity(),
            gyr_g: Matrix3::zeros(),
        };
        cal.gyr_g[(0, 2)] = 0.5;
        let a = Vector3::new(0.0, 0.0, 2.0);
        // raw = b + G a  ->  calibrated rate 0
        let w = cal.apply_gyr(&Vector3::new(1.0, 0.0, 0.0), &a);
        assert!(w.norm() < 1e-15);
    }
}
