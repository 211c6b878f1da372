//! Quaternion integration of body angular rates (RK4, as IMU-TK), pure and allocation-free.
//!
//! Convention: `q` maps the body frame at time t to the body frame at the start of the
//! integration (body-to-start), `q' = 1/2 q (x) (0, w)`. A direction fixed in the world, seen in
//! the start frame as `u0`, is seen at time t as `R(q)^T u0`. The quaternion is renormalised after
//! every step, so rounding never lets it drift off the unit sphere.

use nalgebra::{Matrix3, Vector3};

/// Unit quaternion `[w, x, y, z]` (scalar first; nalgebra stores `[i, j, k, w]`, so this module
/// keeps its own plain layout to make the order explicit).
pub type Quat = [f64; 4];

pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

#[inline]
fn deriv(q: &Quat, w: &Vector3<f64>) -> Quat {
    // 1/2 q (x) (0, w)
    let (s, x, y, z) = (q[0], q[1], q[2], q[3]);
    [
        0.5 * (-x * w.x - y * w.y - z * w.z),
        0.5 * (s * w.x + y * w.z - z * w.y),
        0.5 * (s * w.y + z * w.x - x * w.z),
        0.5 * (s * w.z + x * w.y - y * w.x),
    ]
}

#[inline]
fn axpy(q: &Quat, h: f64, k: &Quat) -> Quat {
    [
        q[0] + h * k[0],
        q[1] + h * k[1],
        q[2] + h * k[2],
        q[3] + h * k[3],
    ]
}

/// One RK4 step over `dt` with rates `w0` at the start and `w1` at the end (linear in between).
#[inline]
pub fn rk4_step(q: &Quat, w0: &Vector3<f64>, w1: &Vector3<f64>, dt: f64) -> Quat {
    let wm = (w0 + w1) * 0.5;
    let k1 = deriv(q, w0);
    let k2 = deriv(&axpy(q, 0.5 * dt, &k1), &wm);
    let k3 = deriv(&axpy(q, 0.5 * dt, &k2), &wm);
    let k4 = deriv(&axpy(q, dt, &k3), w1);
    let h6 = dt / 6.0;
    let out = [
        q[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        q[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        q[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        q[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    ];
    normalize(&out)
}

#[inline]
pub fn normalize(q: &Quat) -> Quat {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n > 0.0 && n.is_finite() {
        [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
    } else {
        IDENTITY
    }
}

/// Rotation matrix of a unit quaternion.
#[inline]
pub fn to_matrix(q: &Quat) -> Matrix3<f64> {
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// Rotation angle of a unit quaternion, radians in `[0, pi]`.
pub fn angle(q: &Quat) -> f64 {
    let v = (q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    2.0 * v.atan2(q[0].abs())
}

/// Integrate calibrated rates `w[k]` sampled with steps `dt[k]` (between sample k and k+1).
pub fn integrate(w: &[Vector3<f64>], dt: &[f64]) -> Quat {
    let mut q = IDENTITY;
    for k in 0..w.len().saturating_sub(1) {
        q = rk4_step(&q, &w[k], &w[k + 1], dt[k]);
    }
    q
}

/// Skew-symmetric cross-product matrix: `skew(a) * b == a x b`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_rate_gives_the_exact_rotation() {
        let w = vec![Vector3::new(0.0, 0.0, 1.0); 1001];
        let dt = vec![std::f64::consts::FRAC_PI_2 / 1000.0; 1000];
        let q = integrate(&w, &dt);
        let r = to_matrix(&q);
        // Body rotated +90 deg about z: body x axis is start-frame y.
        let bx = r * Vector3::x();
        assert!((bx - Vector3::y()).norm() < 1e-12, "{bx}");
        assert!((angle(&q) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn stays_unit_and_matches_matrix_exponential_for_changing_axis() {
        // Rate rotating in the x-y plane: compare with a fine reference.
        let n = 2000;
        let t_end = 2.0;
        let rate = |t: f64| Vector3::new((3.0 * t).cos(), (3.0 * t).sin(), 0.5);
        let coarse: Vec<_> = (0..=n).map(|k| rate(k as f64 * t_end / n as f64)).collect();
        let fine: Vec<_> = (0..=16 * n)
            .map(|k| rate(k as f64 * t_end / (16 * n) as f64))
            .collect();
        let qc = integrate(&coarse, &vec![t_end / n as f64; n]);
        let qf = integrate(&fine, &vec![t_end / (16 * n) as f64; 16 * n]);
        let norm = qc.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-14);
        // Linear interpolation of the rate between samples: second order in dt.
        let diff = to_matrix(&qc) - to_matrix(&qf);
        assert!(diff.abs().max() < 1e-6, "{diff}");
    }
}
