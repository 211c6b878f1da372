//! What the final `J^T J` says about the parameters: their standard deviations
//! ([`covariance_std_dev`], undetermined directions reported as `None`), the pseudo-inverse
//! that the sandwich covariances use ([`pseudo_inverse`]), and [`numeric_jacobian`], the
//! central differences that check analytic Jacobians.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Eigenvector components above this magnitude tie a parameter to an undetermined direction.
const UNDETERMINED_COMPONENT: f64 = 1e-3;

/// The Jacobi-scaled eigen decomposition `V L V^T` of `D^-1/2 JtJ D^-1/2` (only the upper
/// triangle of `jtj` read) that [`covariance_std_dev`] and [`pseudo_inverse`] share: the
/// scale `s_i = 1 / sqrt(jtj_ii)` (0 for zero curvature), the eigenvalues and vectors, the
/// threshold `rel_eps * max` at or below which a direction is undetermined, and the flag per
/// parameter with a component above [`UNDETERMINED_COMPONENT`] along such a direction.
struct ScaledEigen {
    s: Vec<f64>,
    evals: DVector<f64>,
    vecs: DMatrix<f64>,
    threshold: f64,
    undetermined: Vec<bool>,
}

/// `None` when `jtj` is not square, not finite, has no positive eigenvalue or its decomposition
/// fails.
fn scaled_eigen(jtj: &DMatrix<f64>, rel_eps: f64) -> Option<ScaledEigen> {
    let n = jtj.nrows();
    if jtj.ncols() != n {
        return None;
    }
    let upper = |i: usize, j: usize| jtj[(i.min(j), i.max(j))];
    let s: Vec<f64> = (0..n)
        .map(|i| {
            let d = jtj[(i, i)];
            if d > 0.0 {
                1.0 / d.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let scaled = DMatrix::from_fn(n, n, |i, j| s[i] * s[j] * upper(i, j));
    if !scaled.iter().all(|v| v.is_finite()) || !(0..n).all(|i| jtj[(i, i)].is_finite()) {
        return None;
    }
    let eig = SymmetricEigen::try_new(scaled, f64::EPSILON, 10_000)?;
    let evals = eig.eigenvalues;
    let max_ev = evals.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
    if !evals.iter().all(|v| v.is_finite()) || max_ev <= 0.0 {
        return None;
    }
    let rel_eps = if rel_eps.is_finite() && rel_eps > 0.0 {
        rel_eps
    } else {
        0.0
    };
    let threshold = rel_eps * max_ev;
    let vecs = eig.eigenvectors;
    let mut undetermined: Vec<bool> = s.iter().map(|&si| si == 0.0).collect();
    for (k, &ev) in evals.iter().enumerate() {
        if ev <= threshold {
            for (i, u) in undetermined.iter_mut().enumerate() {
                if vecs[(i, k)].abs() > UNDETERMINED_COMPONENT {
                    *u = true;
                }
            }
        }
    }
    Some(ScaledEigen {
        s,
        evals,
        vecs,
        threshold,
        undetermined,
    })
}

/// Per-parameter standard deviations `sqrt(diag(sigma2 * (J^T J)^-1))` and the condition number
/// of `J^T J` after Jacobi scaling to unit diagonal.
///
/// Only the upper triangle of `jtj` is read, so a hand-filled upper triangle suffices.
/// The scaling `D^-1/2 JtJ D^-1/2` keeps parameters of very different magnitudes from looking
/// ill-conditioned. Eigenvalues of the scaled matrix at or below `rel_eps * max_eigenvalue` are
/// undetermined directions: every parameter with a component above 1e-3 along one of them gets
/// `None`; a parameter with zero curvature (`jtj[(i,i)] <= 0`) is always `None`. The remaining
/// parameters use the pseudo-inverse over the determined directions.
///
/// Returns all `None` when `sigma2` is negative or non-finite (the condition number is still
/// computed), and all `None` with an infinite condition number when `jtj` is not square, not
/// finite, or its eigen decomposition fails. The condition number is `f64::INFINITY` when the
/// smallest scaled eigenvalue is `<= 0`, and 1 for an empty matrix. Never returns NaN.
pub fn covariance_std_dev(
    jtj: &DMatrix<f64>,
    sigma2: f64,
    rel_eps: f64,
) -> (Vec<Option<f64>>, f64) {
    let n = jtj.nrows();
    let failed = || (vec![None; n], f64::INFINITY);
    if jtj.ncols() != n {
        return failed();
    }
    if n == 0 {
        return (Vec::new(), 1.0);
    }
    let Some(ScaledEigen {
        s,
        evals,
        vecs,
        threshold,
        undetermined,
    }) = scaled_eigen(jtj, rel_eps)
    else {
        return failed();
    };
    let max_ev = evals.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v));
    let min_ev = evals.iter().fold(f64::INFINITY, |m, &v| m.min(v));
    let condition_number = if min_ev > 0.0 {
        max_ev / min_ev
    } else {
        f64::INFINITY
    };
    if !(sigma2.is_finite() && sigma2 >= 0.0) {
        return (vec![None; n], condition_number);
    }
    let std_dev = (0..n)
        .map(|i| {
            if undetermined[i] {
                return None;
            }
            let scaled_var: f64 = evals
                .iter()
                .enumerate()
                .filter(|&(_, &ev)| ev > threshold)
                .map(|(k, &ev)| vecs[(i, k)] * vecs[(i, k)] / ev)
                .sum();
            let sd = s[i] * (sigma2 * scaled_var).sqrt();
            sd.is_finite().then_some(sd)
        })
        .collect();
    (std_dev, condition_number)
}

/// The pseudo-inverse of `J^T J` over its determined directions, with the same scaling and
/// the same test for undetermined parameters as [`covariance_std_dev`]: the matrix
/// `D^-1/2 V L^+ V^T D^-1/2` of the Jacobi-scaled decomposition `V L V^T`, where `L^+` inverts
/// only the eigenvalues above `rel_eps * max`, and a flag per parameter that is `true` when it is
/// undetermined. It is the "bread" of a sandwich covariance ([`crate::calib::uncertainty`]).
///
/// Only the upper triangle of `jtj` is read. `None` when `jtj` is not square, not finite, has no
/// positive eigenvalue or its decomposition fails; never NaN otherwise.
pub fn pseudo_inverse(jtj: &DMatrix<f64>, rel_eps: f64) -> Option<(DMatrix<f64>, Vec<bool>)> {
    let n = jtj.nrows();
    if jtj.ncols() != n {
        return None;
    }
    let ScaledEigen {
        s,
        evals,
        vecs,
        threshold,
        undetermined,
    } = scaled_eigen(jtj, rel_eps)?;
    let mut pinv = DMatrix::<f64>::zeros(n, n);
    for (k, &ev) in evals.iter().enumerate() {
        if ev > threshold {
            for i in 0..n {
                for j in 0..n {
                    pinv[(i, j)] += s[i] * vecs[(i, k)] * vecs[(j, k)] * s[j] / ev;
                }
            }
        }
    }
    pinv.iter()
        .all(|v| v.is_finite())
        .then_some((pinv, undetermined))
}

/// Step floor for [`numeric_jacobian`]: parameters near zero are stepped as if they had
/// magnitude 1, since a step relative to a value of (nearly) zero would drown in rounding.
const NUMERIC_STEP_FLOOR: f64 = 1.0;

/// Central-difference Jacobian (`m x n`, row = residual) of `f` at `x`, for checking analytic
/// Jacobians in tests.
///
/// Parameter `i` is stepped by `rel_step * max(|x_i|, 1)` in both directions (the floor of 1
/// keeps zero-valued parameters from getting a step lost in rounding); the actually representable
/// step is used as divisor. `rel_step` around 1e-6 suits smooth `f64` models. Returns `None` if
/// `rel_step` is not positive and finite, `x` is not finite, or any evaluation of `f` fails,
/// changes length or yields a non-finite difference quotient.
pub fn numeric_jacobian<F: Fn(&DVector<f64>) -> Option<DVector<f64>>>(
    f: F,
    x: &DVector<f64>,
    rel_step: f64,
) -> Option<DMatrix<f64>> {
    let usable_step = rel_step.is_finite() && rel_step > 0.0;
    if !usable_step || !x.iter().all(|v| v.is_finite()) {
        return None;
    }
    let m = f(x)?.len();
    let mut jac = DMatrix::zeros(m, x.len());
    let mut xp = x.clone();
    for (i, mut col) in jac.column_iter_mut().enumerate() {
        let xi = x[i];
        let h = rel_step * xi.abs().max(NUMERIC_STEP_FLOOR);
        let (hi, lo) = (xi + h, xi - h);
        let denom = hi - lo;
        if !(denom > 0.0 && denom.is_finite()) {
            return None;
        }
        xp[i] = hi;
        let fp = f(&xp)?;
        xp[i] = lo;
        let fm = f(&xp)?;
        xp[i] = xi;
        if fp.len() != m || fm.len() != m {
            return None;
        }
        for ((c, p), q) in col.iter_mut().zip(fp.iter()).zip(fm.iter()) {
            *c = (p - q) / denom;
            if !c.is_finite() {
                return None;
            }
        }
    }
    Some(jac)
}
