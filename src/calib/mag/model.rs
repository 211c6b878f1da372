//! The magnetometer model `h = R S (m - o)` and its parameters.
//!
//! A magnetometer reads `m = D R^T h + o + noise`: the field `h` in the accelerometer's (body)
//! frame, turned into the magnetometer's own frame by `R^T`, distorted by the soft iron and the
//! sensor's gains `D`, offset by the hard iron `o`. The calibration inverts it.
//!
//! Invariants kept here:
//! - `R` is a proper rotation (det +1) from the magnetometer's frame to the accelerometer's:
//!   both frames are right-handed, which is what tells the calibration from its negative (the
//!   readings alone cannot: `-h` fits them as well);
//! - `S` is symmetric positive definite with det 1: it corrects the shape, not the size; the
//!   size is the field's norm `field_norm`, in the magnetometer's raw units;
//! - the dip angle is positive when the field points below the horizon (northern hemisphere).

use nalgebra::{Matrix3, Vector3};

/// The calibration of a magnetometer against the accelerometer's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagParams {
    /// Hard-iron offset `o`, raw units.
    pub hard_iron: Vector3<f64>,
    /// Soft-iron correction `S`: symmetric positive definite, det 1, in the magnetometer's frame.
    pub soft_iron: Matrix3<f64>,
    /// Rotation `R` from the magnetometer's frame to the accelerometer's, det +1.
    pub rotation: Matrix3<f64>,
    /// The field's norm after the soft-iron correction, raw units.
    pub field_norm: f64,
    /// The field's dip below the horizontal, radians.
    pub dip_rad: f64,
}

impl MagParams {
    /// `R S`: bias-corrected readings to the field in the accelerometer's frame.
    pub fn correction(&self) -> Matrix3<f64> {
        self.rotation * self.soft_iron
    }

    /// The field in the accelerometer's frame, raw units (its norm is about `field_norm`).
    pub fn apply(&self, raw: &Vector3<f64>) -> Vector3<f64> {
        self.correction() * (raw - self.hard_iron)
    }

    /// The field in the accelerometer's frame scaled so that its norm is `field` on average
    /// (`field_ut`, for example from a geomagnetic model for the site), or in raw units.
    pub fn apply_scaled(&self, raw: &Vector3<f64>, field: Option<f64>) -> Vector3<f64> {
        let h = self.apply(raw);
        match field {
            Some(f) if self.field_norm > 0.0 => h * (f / self.field_norm),
            _ => h,
        }
    }

    /// Split a general correction `M` (bias-corrected readings to a field of norm `norm`) into
    /// `R`, `S` and the norm, choosing the sign that makes `R` proper. `None` when `M` is
    /// singular or not finite.
    pub fn from_correction(
        m: &Matrix3<f64>,
        hard_iron: Vector3<f64>,
        norm: f64,
        dip_rad: f64,
    ) -> Option<Self> {
        if !m.iter().all(|v| v.is_finite()) || !norm.is_finite() || norm <= 0.0 {
            return None;
        }
        // The data fit `M` and `-M` alike; right-handed frames pick the one with det > 0,
        // and the field (and so its dip) turns with it.
        let det = m.determinant();
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let (m, dip_rad) = if det < 0.0 {
            (-m, -dip_rad)
        } else {
            (*m, dip_rad)
        };
        let (rotation, p) = polar(&m)?;
        let c = p.determinant().cbrt();
        if c <= 0.0 || !c.is_finite() {
            return None;
        }
        Some(Self {
            hard_iron,
            soft_iron: p / c,
            rotation,
            field_norm: norm / c,
            dip_rad,
        })
    }

    /// True when every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.hard_iron.iter().all(|v| v.is_finite())
            && self.soft_iron.iter().all(|v| v.is_finite())
            && self.rotation.iter().all(|v| v.is_finite())
            && self.field_norm.is_finite()
            && self.dip_rad.is_finite()
    }
}

/// Polar decomposition `M = U P` of a matrix with det > 0: `U` a proper rotation, `P`
/// symmetric positive definite.
pub fn polar(m: &Matrix3<f64>) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    if svd
        .singular_values
        .iter()
        .any(|s| *s <= 0.0 || !s.is_finite())
    {
        return None;
    }
    let rot = u * vt;
    if rot.determinant() <= 0.0 {
        return None;
    }
    let p = vt.transpose() * Matrix3::from_diagonal(&svd.singular_values) * vt;
    Some((rot, 0.5 * (p + p.transpose())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn ak8963_axes() -> Matrix3<f64> {
        // Acc to mag frame of an MPU-9250: x and y swapped, z reversed (a proper rotation).
        Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
    }

    #[test]
    fn split_recovers_rotation_shape_and_norm() {
        let r_am = Rotation3::from_euler_angles(0.01, -0.02, 0.015).into_inner() * ak8963_axes();
        let d = Matrix3::new(1.05, 0.02, -0.01, 0.02, 0.97, 0.03, -0.01, 0.03, 1.1) * 6.67;
        // Readings m = D R^T h; so M = (D R^T)^-1 = R D^-1, field norm 50.
        let m = (d * r_am.transpose()).try_inverse().unwrap();
        let p = MagParams::from_correction(&m, Vector3::new(1.0, 2.0, 3.0), 50.0, 1.0).unwrap();
        assert!((p.rotation - r_am).norm() < 1e-9, "{}", p.rotation);
        assert!((p.soft_iron.determinant() - 1.0).abs() < 1e-12);
        assert!((p.soft_iron - p.soft_iron.transpose()).norm() < 1e-12);
        // The corrected field of a raw reading is the true field scaled by one constant.
        let h = Vector3::new(20.0, -5.0, -40.0);
        let raw = d * r_am.transpose() * h + p.hard_iron;
        let back = p.apply(&raw);
        let k = back.norm() / h.norm();
        assert!((back - h * k).norm() < 1e-9 * h.norm());
        assert!((p.field_norm - 50.0 * k).abs() < 1e-9);
        assert_eq!(p.dip_rad, 1.0);
    }

    #[test]
    fn the_negative_is_resolved_by_the_frames() {
        let m = Rotation3::from_euler_angles(0.3, 0.2, 0.1).into_inner() * 0.02;
        let p = MagParams::from_correction(&-m, Vector3::zeros(), 1.0, 0.9).unwrap();
        assert!(p.rotation.determinant() > 0.0);
        assert!((p.rotation - m / 0.02).norm() < 1e-9);
        assert_eq!(p.dip_rad, -0.9);
    }

    #[test]
    fn singular_or_non_finite_is_refused() {
        let z = Vector3::zeros();
        assert!(MagParams::from_correction(&Matrix3::zeros(), z, 1.0, 0.0).is_none());
        let mut m = Matrix3::identity();
        m[(0, 1)] = f64::NAN;
        assert!(MagParams::from_correction(&m, z, 1.0, 0.0).is_none());
        assert!(MagParams::from_correction(&Matrix3::identity(), z, 0.0, 0.0).is_none());
    }

    #[test]
    fn scaled_output_has_the_given_norm() {
        let p =
            MagParams::from_correction(&Matrix3::identity(), Vector3::zeros(), 300.0, 0.0).unwrap();
        let h = p.apply_scaled(&Vector3::new(0.0, 300.0, 0.0), Some(48.5));
        assert!((h.norm() - 48.5).abs() < 1e-12);
    }
}
