//! The algebraic ellipsoid fit that starts the magnetometer's calibration: the centre (hard
//! iron) and the shape (soft iron up to a rotation) of the surface the readings lie on.
//!
//! The quadric `y^T A y + 2 b^T y + c = 0` is fitted by the smallest right singular vector of
//! its design matrix, after centring and scaling the points (which keeps the design matrix's
//! columns of one size). It is a start, not the estimate: the maximum-likelihood fit refines
//! it with the gravity directions and the rotations between poses.

use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};

/// Centre `o` and symmetric positive definite `L` with `|L (y - o)| = 1` on the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    pub centre: Vector3<f64>,
    pub shape: Matrix3<f64>,
}

/// Fewest points the fit takes (its ten coefficients are determined up to scale by nine).
pub const MIN_POINTS: usize = 10;

/// Fit an ellipsoid to `points`; `None` when there are too few, they do not lie on an
/// ellipsoid (a plane, a hyperboloid: directions too poorly spread), or the numbers fail.
pub fn fit(points: &[Vector3<f64>]) -> Option<Ellipsoid> {
    if points.len() < MIN_POINTS {
        return None;
    }
    let n = points.len() as f64;
    let mu = points.iter().sum::<Vector3<f64>>() / n;
    let rho = (points.iter().map(|p| (p - mu).norm_squared()).sum::<f64>() / n).sqrt();
    if !(rho > 0.0 && rho.is_finite()) {
        return None;
    }
    let mut d = DMatrix::zeros(points.len(), 10);
    for (r, p) in points.iter().enumerate() {
        let q = (p - mu) / rho;
        let row = [
            q.x * q.x,
            q.y * q.y,
            q.z * q.z,
            2.0 * q.x * q.y,
            2.0 * q.x * q.z,
            2.0 * q.y * q.z,
            2.0 * q.x,
            2.0 * q.y,
            2.0 * q.z,
            1.0,
        ];
        for (c, v) in row.iter().enumerate() {
            d[(r, c)] = *v;
        }
    }
    // The smallest singular vector of D is the smallest eigenvector of D^T D (10 x 10).
    let dtd = d.transpose() * &d;
    let eig = SymmetricEigen::try_new(dtd, 1e-15, 10_000)?;
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let v = eig.eigenvectors.column(imin);
    let a = Matrix3::new(v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2]);
    let b = Vector3::new(v[6], v[7], v[8]);
    let centre_q = -(a.try_inverse()? * b);
    let k = centre_q.dot(&(a * centre_q)) - v[9];
    if !(k.abs() > 0.0 && k.is_finite()) {
        return None;
    }
    let l = a / k;
    let e = SymmetricEigen::try_new(l, 1e-15, 10_000)?;
    if e.eigenvalues
        .iter()
        .any(|ev| !(*ev > 0.0 && ev.is_finite()))
    {
        return None;
    }
    let sqrt = e.eigenvectors
        * Matrix3::from_diagonal(&e.eigenvalues.map(f64::sqrt))
        * e.eigenvectors.transpose();
    Some(Ellipsoid {
        centre: mu + centre_q * rho,
        shape: 0.5 * (sqrt + sqrt.transpose()) / rho,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_points(n: usize) -> Vec<Vector3<f64>> {
        // A Fibonacci lattice: n nearly uniform directions.
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let a = golden * i as f64;
                Vector3::new(r * a.cos(), r * a.sin(), z)
            })
            .collect()
    }

    #[test]
    fn recovers_centre_and_shape_of_an_exact_ellipsoid() {
        let d = Matrix3::new(300.0, 12.0, -5.0, 12.0, 280.0, 9.0, -5.0, 9.0, 330.0);
        let o = Vector3::new(400.0, -900.0, 250.0);
        let pts: Vec<_> = sphere_points(40).iter().map(|u| d * u + o).collect();
        let e = fit(&pts).unwrap();
        assert!((e.centre - o).norm() < 1e-6, "{}", e.centre);
        for p in &pts {
            let r = (e.shape * (p - e.centre)).norm();
            assert!((r - 1.0).abs() < 1e-9, "{r}");
        }
    }

    #[test]
    fn points_on_a_plane_are_no_ellipsoid() {
        let pts: Vec<_> = (0..20)
            .map(|i| {
                let a = i as f64 * 0.3;
                Vector3::new(a.cos(), a.sin(), 0.0) * 50.0
            })
            .collect();
        assert!(fit(&pts).is_none());
        assert!(fit(&sphere_points(9)).is_none(), "too few points");
    }
}
