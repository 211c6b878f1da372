//! The accelerometer's covariance: the clustered sandwich over its static intervals plus its
//! bias drift, a random walk whose rate comes from the holds' mean residuals by restricted
//! maximum likelihood (items 1 and 2 of the [parent module](super)'s model).
//!
//! Invariants: one cluster per interval of the final fit, in time order; the drift term is
//! taken as known in the degrees of freedom (the sandwich's own degrees of freedom carry the
//! uncertainty of a session this short).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use rayon::prelude::*;

use super::small_sample;
use super::{sandwich, Cluster, Covariance};
use crate::calib::acc::{self, AccInputs, AccProblem};
use crate::calib::detect::Interval;
use crate::calib::lm::{self, Problem};

/// What one accelerometer cluster contributes besides its normal equations: the sum of its
/// residuals and the derivative of its score by a shift of its raw readings (9 x 3).
struct AccCluster {
    ne: lm::NormalEquations,
    residual_sum: f64,
    dscore_dshift: DMatrix<f64>,
    /// The mean Jacobian row `d r_mean / d x` and the mean `d r / d a` (per count).
    mean_row: SVector<f64, 9>,
    mean_dr_da: Vector3<f64>,
}

fn acc_cluster(inp: &AccInputs<'_>, iv: &Interval, x: &DVector<f64>) -> Option<AccCluster> {
    let samples = acc::residual_samples(inp, std::slice::from_ref(iv));
    let problem = AccProblem {
        samples: &samples,
        g_mag: inp.g_mag,
        bias_bound: inp.bias_bound,
    };
    let ne = problem.evaluate(x, true)?;
    let p = problem.params(x);
    let db = problem.bias_slope(x);
    let (mut residual_sum, mut mean_row, mut mean_dr_da) =
        (0.0, SVector::<f64, 9>::zeros(), Vector3::zeros());
    for a in &samples {
        let (r, row, dr_da) = problem.linearise(x, &p, &db, a);
        residual_sum += r;
        mean_row += SVector::<f64, 9>::from_column_slice(&row);
        mean_dr_da += dr_da;
    }
    let n = samples.len().max(1) as f64;
    mean_row /= n;
    mean_dr_da /= n;
    // A shift of a ten-thousandth of the reading: linear, and far above rounding.
    let level = samples.first().map_or(0.0, |a| (a - p.bias).abs().max());
    let h = 1e-4 * level;
    let mut dscore_dshift = DMatrix::zeros(9, 3);
    if h > 0.0 && h.is_finite() {
        for a in 0..3 {
            let shifted = |sign: f64| {
                let moved: Vec<Vector3<f64>> = samples
                    .iter()
                    .map(|v| {
                        let mut v = *v;
                        v[a] += sign * h;
                        v
                    })
                    .collect();
                AccProblem {
                    samples: &moved,
                    g_mag: inp.g_mag,
                    bias_bound: inp.bias_bound,
                }
                .evaluate(x, true)
                .map(|ne| ne.jtr)
            };
            let d = (shifted(1.0)? - shifted(-1.0)?) / (2.0 * h);
            dscore_dshift.set_column(a, &d);
        }
    }
    Some(AccCluster {
        ne,
        residual_sum,
        dscore_dshift,
        mean_row,
        mean_dr_da,
    })
}

/// The accelerometer's covariance over its solver vector `x`: the clustered sandwich with one
/// cluster per interval of `intervals` (those its final fit used, in time order, with their mid
/// times `mid_s`), plus its bias drift (module doc).
pub fn acc_covariance(
    inp: &AccInputs<'_>,
    intervals: &[Interval],
    mid_s: &[f64],
    x: &DVector<f64>,
    rel_eps: f64,
) -> Option<Covariance> {
    if mid_s.len() != intervals.len() {
        return None;
    }
    let parts: Vec<AccCluster> = intervals
        .par_iter()
        .map(|iv| acc_cluster(inp, iv, x))
        .collect::<Option<Vec<_>>>()?;
    let clusters: Vec<Cluster> = parts
        .iter()
        .map(|c| Cluster {
            jtj: c.ne.jtj.clone(),
            score: c.ne.jtr.clone(),
        })
        .collect();
    let mut total = lm::NormalEquations::new(9);
    for c in &parts {
        total.merge(&c.ne);
    }
    if !total.is_finite() {
        return None;
    }
    let (pinv, undetermined) = lm::pseudo_inverse(&total.jtj, rel_eps)?;
    let sw = sandwich(&pinv, &clusters)?;
    let mut cov = sw.cov.clone();

    // Drift: an isotropic random walk of the bias, rate q per s, seen by each cluster's
    // residuals as u . w(t). Its rate by moments (module doc, item 2).
    let k = AccProblem {
        samples: &[],
        g_mag: inp.g_mag,
        bias_bound: inp.bias_bound,
    }
    .params(x)
    .scale;
    // Per unit rate, in raw counts (the walk is in the residuals' unit, m/s^2).
    let per_unit = Matrix3::from_diagonal(&Vector3::from_fn(|a, _| 1.0 / (k[a] * k[a])));
    let s_b: Vec<SMatrix<f64, 9, 3>> = parts
        .iter()
        .map(|c| {
            let m = -(&pinv * &c.dscore_dshift);
            SMatrix::<f64, 9, 3>::from_fn(|r, col| m[(r, col)])
        })
        .collect();
    let q = acc_drift_rate(&parts, mid_s, &per_unit);
    if q > 0.0 {
        add_walk(&mut cov, &s_b, &(per_unit * q), |i, j| {
            mid_s[i].min(mid_s[j])
        });
    }
    let dof = (0..9)
        .map(|i| {
            let first = sw.cov[(i, i)];
            small_sample::combine(&[(first, sw.dof[i]), (cov[(i, i)] - first, f64::INFINITY)])
        })
        .collect();
    cov.iter().all(|v| v.is_finite()).then_some(Covariance {
        cov,
        undetermined,
        dof,
    })
}

/// The accelerometer's drift rate `q` ((m/s^2)^2 per s) by restricted maximum likelihood
/// (module doc, item 2), from the clusters' mean residuals `m_c`. To first order at the
/// solution they follow the linear model `m_c = j_c . dx + g_c . w(t_c) + e_c`: `j_c` the
/// cluster's mean Jacobian row, `g_c` its `d r / d a` (a walk `w` in counts shifts its raw
/// readings), `e_c` white noise of variance `sigma^2 / n_c` (`sigma^2` pooled from the scatter
/// within the clusters, which a walk hardly moves). So `m` has covariance
/// `W + q K`, `W = diag(sigma^2 / n_c)`, `K_cc' = min(t_c, t_c') g_c^T D g_c'` (`D` the walk
/// per unit rate in counts), and a mean in the span of the `j_c` that the fit removes. The
/// likelihood of what the fit leaves (REML) is maximised over `q >= 0`. Unlike a plain sum of
/// squares it weighs the slow shapes a walk takes, across many holds, above the white noise
/// that every shape sees alike: at the noise levels of these parts a sum of squares could not
/// tell the walk from the noise in one session. 0 when the clusters show no drift.
fn acc_drift_rate(parts: &[AccCluster], mid_s: &[f64], per_unit: &Matrix3<f64>) -> f64 {
    let (mut within, mut dof) = (0.0, 0usize);
    for c in parts {
        let n = c.ne.n_residuals;
        if n >= 2 {
            let mean = c.residual_sum / n as f64;
            within += (2.0 * c.ne.cost - n as f64 * mean * mean).max(0.0);
            dof += n - 1;
        }
    }
    let nc = parts.len();
    if dof == 0 || nc < 11 || within <= 0.0 {
        return 0.0;
    }
    let white = within / dof as f64;
    // Whitened: everything divided by the white noise's standard deviation of each mean.
    let inv_sd: Vec<f64> = parts
        .iter()
        .map(|c| (c.ne.n_residuals.max(1) as f64 / white).sqrt())
        .collect();
    let dg: Vec<Vector3<f64>> = parts.iter().map(|c| per_unit * c.mean_dr_da).collect();
    let k = DMatrix::from_fn(nc, nc, |i, j| {
        mid_s[i].min(mid_s[j]) * parts[i].mean_dr_da.dot(&dg[j]) * inv_sd[i] * inv_sd[j]
    });
    let eig = k.symmetric_eigen();
    let lambda: Vec<f64> = eig.eigenvalues.iter().map(|l| l.max(0.0)).collect();
    let lmax = lambda.iter().cloned().fold(0.0, f64::max);
    if !(lmax > 0.0 && lmax.is_finite()) {
        return 0.0;
    }
    // An orthonormal basis of the fitted directions (whitened), in the eigenbasis.
    let x = DMatrix::from_fn(nc, 9, |i, c| parts[i].mean_row[c] * inv_sd[i]);
    let svd = x.svd(true, false);
    let Some(u) = svd.u else {
        return 0.0;
    };
    let smax = svd.singular_values.max();
    let cols: Vec<usize> = (0..svd.singular_values.len())
        .filter(|&i| svd.singular_values[i] > 1e-9 * smax)
        .collect();
    if cols.is_empty() || cols.len() + 2 > nc {
        return 0.0;
    }
    let basis = DMatrix::from_fn(nc, cols.len(), |i, c| u[(i, cols[c])]);
    let xt = eig.eigenvectors.transpose() * basis;
    let m = DVector::from_fn(nc, |i, _| {
        parts[i].residual_sum / parts[i].ne.n_residuals.max(1) as f64 * inv_sd[i]
    });
    let mt = eig.eigenvectors.transpose() * m;
    // -2 log of the restricted likelihood, up to a constant.
    let deviance = |q: f64| -> f64 {
        let d: Vec<f64> = lambda.iter().map(|l| 1.0 / (1.0 + q * l)).collect();
        let logdet: f64 = lambda.iter().map(|l| (1.0 + q * l).ln()).sum();
        let xdx = DMatrix::from_fn(xt.ncols(), xt.ncols(), |a, b| {
            (0..nc).map(|i| xt[(i, a)] * d[i] * xt[(i, b)]).sum()
        });
        let xdm = DVector::from_fn(xt.ncols(), |a, _| {
            (0..nc).map(|i| xt[(i, a)] * d[i] * mt[i]).sum()
        });
        let mdm: f64 = (0..nc).map(|i| mt[i] * d[i] * mt[i]).sum();
        let Some(ch) = xdx.cholesky() else {
            return f64::INFINITY;
        };
        let logdet_x: f64 = ch.l().diagonal().iter().map(|v: &f64| 2.0 * v.ln()).sum();
        let fit = xdm.dot(&ch.solve(&xdm));
        logdet + logdet_x + mdm - fit
    };
    // A grid over eight decades below and two above the rate at which the walk's largest shape
    // equals the white noise, then golden-section refinement around the best point.
    let grid: Vec<f64> = (-64..=16)
        .map(|i| 10f64.powf(i as f64 / 8.0) / lmax)
        .collect();
    let (mut best_q, mut best) = (0.0, deviance(0.0));
    let mut best_i = None;
    for (i, &q) in grid.iter().enumerate() {
        let d = deviance(q);
        if d < best {
            (best_q, best, best_i) = (q, d, Some(i));
        }
    }
    let q_hat = match best_i {
        None => 0.0,
        Some(i) => {
            let (mut lo, mut hi) = (
                grid[i.saturating_sub(1)].ln(),
                grid[(i + 1).min(grid.len() - 1)].ln(),
            );
            let phi = 0.5 * (5f64.sqrt() - 1.0);
            for _ in 0..30 {
                let a = hi - phi * (hi - lo);
                let b = lo + phi * (hi - lo);
                if deviance(a.exp()) < deviance(b.exp()) {
                    hi = b;
                } else {
                    lo = a;
                }
            }
            let q = (0.5 * (lo + hi)).exp();
            if deviance(q) < best {
                q
            } else {
                best_q
            }
        }
    };
    // The point estimate, not the upper end of its likelihood interval (an earlier version):
    // the upper end put a floor under the sigma of sessions that do not drift (21 % above
    // the independent-residual sigma at 40 poses), and the small-sample rule now carries
    // what one session cannot pin down (pooled 2-sigma coverage of the accelerometer's
    // scales 96.1 % at 24-40 poses with the point estimate).
    let q = q_hat;
    if q.is_finite() {
        q
    } else {
        0.0
    }
}

/// Add a random walk's share to `cov`: `sum_c sum_c' S_c Q S_c'^T K(c, c')`, with `S_c` the
/// sensitivities of the parameters to the walk at cluster `c`, `Q` its rate per axis and
/// `kernel` the walk's covariance between two clusters per unit rate. In fixed-size products,
/// since the double sum runs over every pair of clusters, and in cluster order (deterministic).
fn add_walk(
    cov: &mut DMatrix<f64>,
    s: &[SMatrix<f64, 9, 3>],
    q: &Matrix3<f64>,
    kernel: impl Fn(usize, usize) -> f64,
) {
    let mut drift = SMatrix::<f64, 9, 9>::zeros();
    for (c, sc) in s.iter().enumerate() {
        // sum_c' S_c' K(c, c'), then one product with S_c Q.
        let mut weighted = SMatrix::<f64, 9, 3>::zeros();
        for (c2, sc2) in s.iter().enumerate() {
            weighted += sc2 * kernel(c, c2);
        }
        drift += sc * q * weighted.transpose();
    }
    for r in 0..9 {
        for c in 0..9 {
            cov[(r, c)] += drift[(r, c)];
        }
    }
}
