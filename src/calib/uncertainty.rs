//! Honest uncertainties: the standard deviations of the report, computed so that a parameter's
//! true error lies within 2 of them about 95 % of the time.
//!
//! The textbook covariance `sigma^2 (J^T J)^-1` of the final Jacobian treats every residual as
//! an independent draw of one noise. Neither stage fits that:
//!
//! - accelerometer: the residuals of one static interval share its pose's error (the bias drift
//!   and any model error are the same for every block of a hold), so a hold counts as one
//!   observation, not as its 30 blocks;
//! - gyroscope: the three components of a pose pair's residual are one rotation error (rank 2),
//!   and the stage inherits errors it does not fit: the gravity directions come from the
//!   accelerometer's parameters (their error is common to every pair), and the bias is fixed
//!   beforehand (the error of its estimate is common to every pair, its drift over the session
//!   is shared by neighbouring pairs).
//!
//! # Model
//!
//! 1. **Clustered sandwich** per stage: `Cov = P (sum_c t_c t_c^T) P` with `P` the
//!    pseudo-inverse of `J^T J` ([`super::lm::pseudo_inverse`]) and `t_c` the score
//!    `J_c^T r_c` of cluster `c` at the solution, corrected for the cluster's leverage (CR2,
//!    see `sandwich`). Clusters: the static intervals the accelerometer's final fit used; the
//!    pose pairs of the gyroscope. The correction matters: the accelerometer's long initial
//!    interval has a leverage near 1, its fitted residual is almost nothing, and the plain
//!    sandwich (with the usual `c/(c-1) (n-1)/(n-p)` factor) gave smaller accelerometer sigmas
//!    than the textbook ones.
//! 2. **Accelerometer bias drift**: an isotropic random walk `w(t)` (rate `q`, (m/s^2)^2 per s)
//!    moves each hold's residuals by `u . w(t)`; with `S_c = -P d t_c / d shift_c` (central
//!    differences of the cluster's score by a shift of its raw readings) it adds
//!    `sum_c sum_c' S_c Q S_c'^T min(t_c, t_c')`, `Q = diag(q / K_a^2)` in counts. `q` by
//!    restricted maximum likelihood over the holds' mean residuals (`acc_drift_rate`), taken at
//!    the upper end of its likelihood interval (deviance one above its minimum): one session
//!    rarely pins the rate, and the point estimate alone is 0 in about a fifth of simulated
//!    sessions whose part does drift. (A plain sum of squares of the hold means, the first
//!    version, found about 1/8 of the simulated walk: the fit absorbs most of it.)
//! 3. **Propagation into the gyroscope stage** through its sensitivities
//!    `d theta_g / d z = -P sum_c J_c^T d r_c / d z` (first order, at the solution):
//!    - `z` = the accelerometer's solver vector: `d r_c / d z` by central differences of the
//!      pairs' gravity directions (the integrated rotations do not depend on it); adds
//!      `S_a Cov_a S_a^T` with `Cov_a` the accelerometer's covariance (items 1 and 2);
//!    - `z` = the gyroscope bias, per pair (`d r_c / d b` by central differences of the pair's
//!      integral with shifted rates): the white-noise error of the bias estimate
//!      (`sigma^2 / n` per axis) is common to all pairs.
//! 4. **Gyroscope bias drift** is followed, not only allowed for: every hold measures the bias
//!    (its mean reading minus `b + G a`), and [`track_drift`] smooths those measurements as a
//!    random walk (rate `q` per axis by moments: each core's mean minus `b + G a` has variance
//!    `q V_j + sigma^2 / n_j`, with the degrees of freedom of a bias fitted on those cores taken
//!    out). The pairs are integrated with the followed bias, so what is left of the drift is the
//!    smoother's error, local to each pair, and shows in the pair's own residual, which item 1
//!    counts. An earlier version kept the constant bias and added the walk's full double sum
//!    over the pairs: it counted each pair's own drift twice (98.3-99.1 % of the entries within
//!    2 sigma instead of at most 98 %), and the followed bias is also more accurate (module doc
//!    of [`super`]). The Earth's rate (about 7e-5 rad/s, a different offset in every pose) is
//!    not subtracted: the integration does not model it either, so the holds see it as drift.
//!
//! Left out, as smaller than the terms kept: the dependence of `G a_cal` on the accelerometer's
//! parameters, the white-noise error of a fitted `G`, and the smoother's error of the followed
//! bias beyond what the pairs' residuals show.
//!
//! # Invariants
//!
//! - Deterministic: clusters are evaluated in parallel but every sum runs in cluster order.
//! - Cost: one Jacobian pass and six integration passes over the pose pairs, three
//!   accumulations over the accelerometer's residuals, and 9 x 9 algebra per cluster and per
//!   pair of clusters. Measured on a simulated 10-minute 1 kHz session (600k samples, 122 pose
//!   changes): about 3 ms for the accelerometer and 15-19 ms for the gyroscope, of an engine
//!   time near 180 ms (the gyroscope's share is one more pass like a solver iteration's).
//! - Never panics and never reports NaN: a failure gives `None`, and the caller keeps the
//!   textbook figures.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, SVector, Vector3};
use rayon::prelude::*;

use super::acc::{self, AccInputs, AccProblem};
use super::detect::Interval;
use super::gyro::{self, PosePair};
use super::lm::{self, Problem};

/// A covariance over a solver vector, with the parameters it leaves undetermined.
#[derive(Debug, Clone)]
pub struct Covariance {
    pub cov: DMatrix<f64>,
    pub undetermined: Vec<bool>,
}

impl Covariance {
    /// One standard deviation per parameter; `None` for undetermined ones.
    pub fn std_dev(&self) -> Vec<Option<f64>> {
        (0..self.cov.nrows())
            .map(|i| {
                let v = self.cov[(i, i)];
                (!self.undetermined[i] && v.is_finite() && v >= 0.0).then(|| v.sqrt())
            })
            .collect()
    }
}

/// How far above its minimum the restricted deviance of the accelerometer's drift rate may rise
/// at the rate used (1: about one standard error above the estimate).
const Q_RISE: f64 = 1.0;

/// Leverages above this are clamped: a cluster that alone pins a direction would otherwise get
/// an unbounded weight from a residual that is zero by construction.
const MAX_LEVERAGE: f64 = 0.99;

/// One cluster of a sandwich: its `J_c^T J_c` and its score `J_c^T r_c` at the solution.
pub struct Cluster {
    pub jtj: DMatrix<f64>,
    pub score: DVector<f64>,
}

/// The clustered sandwich `P (sum_c t_c t_c^T) P` (module doc, item 1), with each cluster's
/// score corrected for its leverage (Bell and McCaffrey's CR2):
/// `t_c = J_c^T (I - H_cc)^-1/2 r_c`, `H_cc = J_c P J_c^T`. A fitted residual is smaller than
/// the error behind it by its leverage, and a cluster of high leverage (the long initial
/// interval of the accelerometer) has a fitted residual of almost nothing; uncorrected, the
/// sandwich would miss exactly the clusters that weigh most.
///
/// With `G = J_c P^1/2` and `G^T G = P^1/2 A_c P^1/2 = W L W^T` (`A_c = J_c^T J_c`), the
/// correction is `t_c = s_c + A_c P^1/2 W D W^T P^1/2 s_c`, `D = ((1 - l)^-1/2 - 1) / l`: all
/// 9 x 9, whatever the cluster's size.
fn sandwich(pinv: &DMatrix<f64>, clusters: &[Cluster]) -> Option<DMatrix<f64>> {
    let n_par = pinv.nrows();
    if clusters.len() < 2 {
        return None;
    }
    let eig = nalgebra::SymmetricEigen::try_new(pinv.clone(), f64::EPSILON, 10_000)?;
    let half_ev = eig.eigenvalues.map(|v| v.max(0.0).sqrt());
    let p_half =
        &eig.eigenvectors * DMatrix::from_diagonal(&half_ev) * eig.eigenvectors.transpose();
    let mut meat = DMatrix::<f64>::zeros(n_par, n_par);
    for c in clusters {
        let g = &p_half * &c.jtj * &p_half;
        let e = nalgebra::SymmetricEigen::try_new(g, f64::EPSILON, 10_000)?;
        let d = e.eigenvalues.map(|l| {
            let l = l.clamp(0.0, MAX_LEVERAGE);
            if l < 1e-12 {
                0.5
            } else {
                ((1.0 - l).powf(-0.5) - 1.0) / l
            }
        });
        let w = &e.eigenvectors;
        let corr = &c.jtj * &p_half * w * DMatrix::from_diagonal(&d) * w.transpose() * &p_half;
        let t = &c.score + corr * &c.score;
        meat += &t * t.transpose();
    }
    let cov = pinv * meat * pinv;
    cov.iter().all(|v| v.is_finite()).then_some(cov)
}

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
    let mut cov = sandwich(&pinv, &clusters)?;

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
    cov.iter()
        .all(|v| v.is_finite())
        .then_some(Covariance { cov, undetermined })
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
                best = deviance(q);
                q
            } else {
                best_q
            }
        }
    };
    // The upper end of the likelihood interval: the q above q_hat at which the deviance is
    // Q_RISE above its minimum. One session rarely pins the rate (the point estimate is 0 in
    // about a fifth of the simulated sessions whose parts all drift), and a sigma built on
    // the point estimate alone then misses the drift it cannot see.
    let target = best + Q_RISE;
    let q = match grid.iter().position(|&g| g > q_hat && deviance(g) > target) {
        Some(j) => {
            let mut lo = if j == 0 {
                q_hat.max(0.1 * grid[0])
            } else {
                grid[j - 1].max(q_hat)
            };
            let mut hi = grid[j];
            for _ in 0..40 {
                let mid = (lo * hi).sqrt();
                if deviance(mid) > target {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            (lo * hi).sqrt()
        }
        None => grid.last().copied().unwrap_or(q_hat),
    };
    if q.is_finite() {
        q
    } else {
        0.0
    }
}

/// The gyroscope bias as the gyroscope stage used it, and what is known of its error.
#[derive(Debug, Clone)]
pub struct BiasModel {
    /// White-noise variance of the estimate per axis, counts^2 (`sigma^2 / n`).
    pub noise_var: Vector3<f64>,
    /// Time spans (s from the first sample) of the samples the bias was averaged over, with
    /// their sample counts.
    pub sources: Vec<(f64, f64, usize)>,
    /// Per still core: its mid time (s), its mean reading minus `b + G a` (counts), and the
    /// white-noise variance of that mean per axis (counts^2).
    pub holds: Vec<(f64, Vector3<f64>, Vector3<f64>)>,
    /// Parameters per axis fitted on the holds themselves (0: initial interval only; 1: bias
    /// from all cores; 4: bias and `G`).
    pub fitted_per_axis: usize,
}

impl BiasModel {
    /// `E min(t, T)` for a bias sample's time `T`.
    fn m(&self, t: f64) -> f64 {
        let n: usize = self.sources.iter().map(|s| s.2).sum();
        if n == 0 {
            return 0.0;
        }
        let mut acc = 0.0;
        for &(a, b, k) in &self.sources {
            let e = if t <= a {
                t
            } else if t >= b || b <= a {
                0.5 * (a + b)
            } else {
                (0.5 * (t * t - a * a) + t * (b - t)) / (b - a)
            };
            acc += k as f64 * e;
        }
        acc / n as f64
    }

    /// `E min(T, T')` for two independent bias sample times.
    fn mm(&self) -> f64 {
        let n: usize = self.sources.iter().map(|s| s.2).sum();
        if n == 0 {
            return 0.0;
        }
        let mut acc = 0.0;
        for (i, &(a, b, k)) in self.sources.iter().enumerate() {
            for (j, &(a2, b2, k2)) in self.sources.iter().enumerate() {
                let e = if i == j {
                    a + (b - a) / 3.0
                } else if b <= a2 {
                    0.5 * (a + b)
                } else {
                    0.5 * (a2 + b2)
                };
                acc += (k * k2) as f64 * e;
            }
        }
        acc / (n as f64 * n as f64)
    }

    /// Covariance kernel of the drift seen by the stage, per unit rate `q`.
    fn kernel(&self, t: f64, t2: f64, mm: f64) -> f64 {
        t.min(t2) - self.m(t) - self.m(t2) + mm
    }

    /// The drift rate `q` per axis, counts^2 per s (module doc).
    pub fn drift_rate(&self) -> Vector3<f64> {
        let mm = self.mm();
        let nh = self.holds.len();
        if nh <= self.fitted_per_axis {
            return Vector3::zeros();
        }
        let dof = nh as f64 / (nh - self.fitted_per_axis) as f64;
        let v: f64 = self
            .holds
            .iter()
            .map(|h| self.kernel(h.0, h.0, mm).max(0.0))
            .sum();
        if v.is_nan() || v <= 0.0 {
            return Vector3::zeros();
        }
        let mut excess = Vector3::zeros();
        for (_, d, nv) in &self.holds {
            excess += d.component_mul(d) * dof - nv;
        }
        (excess / v).map(|e| if e.is_finite() { e.max(0.0) } else { 0.0 })
    }
}

/// The bias's drift at each hold (time, counts), by a random-walk smoother (Rauch-Tung-Striebel)
/// over the holds' means minus `b + G a`, with the bias's own sources as one observation of
/// zero drift at their mean time. Empty without holds.
pub fn track_drift(bias: &BiasModel) -> Vec<(f64, Vector3<f64>)> {
    let q = bias.drift_rate();
    let mut obs: Vec<(f64, Vector3<f64>, Vector3<f64>)> = bias.holds.clone();
    if bias.fitted_per_axis == 0 {
        let n: usize = bias.sources.iter().map(|s| s.2).sum();
        let t = bias
            .sources
            .iter()
            .map(|s| 0.5 * (s.0 + s.1) * s.2 as f64)
            .sum::<f64>()
            / n.max(1) as f64;
        obs.push((t, Vector3::zeros(), bias.noise_var));
    }
    obs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = obs.len();
    if n == 0 {
        return Vec::new();
    }
    let mut out = vec![(0.0, Vector3::zeros()); n];
    for ax in 0..3 {
        let (mut xf, mut pf, mut pp) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let (mut x, mut p) = (0.0, 1e12);
        let mut t_prev = obs.first().map_or(0.0, |o| o.0);
        for (k, o) in obs.iter().enumerate() {
            p += q[ax] * (o.0 - t_prev).max(0.0);
            pp[k] = p;
            let r = o.2[ax].max(1e-18);
            let g = p / (p + r);
            x += g * (o.1[ax] - x);
            p *= 1.0 - g;
            xf[k] = x;
            pf[k] = p;
            t_prev = o.0;
        }
        let mut xs = xf[n - 1];
        out[n - 1].1[ax] = xs;
        for k in (0..n - 1).rev() {
            let c = if pp[k + 1] > 0.0 {
                pf[k] / pp[k + 1]
            } else {
                0.0
            };
            xs = xf[k] + c * (xs - xf[k]);
            out[k].1[ax] = xs;
        }
    }
    for (o, r) in out.iter_mut().zip(&obs) {
        o.0 = r.0;
    }
    out
}

/// Everything the gyroscope's covariance needs besides the pairs.
pub struct GyroInputs<'a> {
    pub pairs: &'a [PosePair],
    /// The solution `M = T K`.
    pub m: &'a Matrix3<f64>,
    /// Raw accelerometer means that gave each pair's `u0` and `u1`.
    pub pose_means: &'a [(Vector3<f64>, Vector3<f64>)],
    /// The accelerometer's solver vector, its problem's parametrisation and its covariance.
    pub acc_x: &'a DVector<f64>,
    pub acc_problem: &'a AccProblem<'a>,
    pub acc_cov: &'a Covariance,
    pub bias: &'a BiasModel,
    pub rel_eps: f64,
}

/// What one pair contributes: Jacobian rows, score, and the derivatives of its residual by the
/// accelerometer's parameters (3 x 9) and by the bias (3 x 3).
struct PairTerms {
    j: DMatrix<f64>,
    score: DVector<f64>,
    dr_da: DMatrix<f64>,
    dr_db: DMatrix<f64>,
}

fn pair_terms(g: &GyroInputs<'_>, k: usize, acc_steps: &[Option<f64>]) -> Option<PairTerms> {
    let pair = &g.pairs[k];
    let (e, rot, rows, de_db) = gyro::pair_sensitivities(g.m, pair);
    let j = DMatrix::from_fn(3, 9, |i, c| rows[i][c]);
    let ev = DVector::from_column_slice(e.as_slice());
    let score = j.transpose() * &ev;
    // Accelerometer parameters: only the gravity directions move.
    let (m0, m1) = g.pose_means.get(k)?;
    let dir = |x: &DVector<f64>, raw: &Vector3<f64>| {
        let p = g.acc_problem.params(x);
        (p.tk() * (raw - p.bias)).normalize()
    };
    let mut dr_da = DMatrix::zeros(3, 9);
    let mut xp = g.acc_x.clone();
    for (i, h) in acc_steps.iter().enumerate() {
        let Some(h) = *h else { continue };
        let xi = g.acc_x[i];
        xp[i] = xi + h;
        let ep = rot.transpose() * dir(&xp, m0) - dir(&xp, m1);
        xp[i] = xi - h;
        let em = rot.transpose() * dir(&xp, m0) - dir(&xp, m1);
        xp[i] = xi;
        let d = (ep - em) / (2.0 * h);
        for r in 0..3 {
            dr_da[(r, i)] = d[r];
        }
    }
    let dr_db = DMatrix::from_fn(3, 3, |r, c| de_db[(r, c)]);
    let ok = [&j, &dr_da, &dr_db]
        .iter()
        .all(|m| m.iter().all(|v| v.is_finite()))
        && score.iter().all(|v| v.is_finite());
    ok.then_some(PairTerms {
        j,
        score,
        dr_da,
        dr_db,
    })
}

/// The gyroscope's covariance over `vec(M)` (row-major), by the model of the module doc.
pub fn gyro_covariance(g: &GyroInputs<'_>) -> Option<Covariance> {
    let n_pairs = g.pairs.len();
    if g.pose_means.len() != n_pairs {
        return None;
    }
    let acc_sd = g.acc_cov.std_dev();
    // Central-difference steps of one hundredth of a standard deviation: small against the
    // curvature, large against rounding. Undetermined parameters are not propagated.
    let acc_steps: Vec<Option<f64>> = acc_sd
        .iter()
        .map(|s| s.filter(|v| *v > 0.0).map(|v| 0.01 * v))
        .collect();
    let terms: Vec<PairTerms> = (0..n_pairs)
        .into_par_iter()
        .map(|k| pair_terms(g, k, &acc_steps))
        .collect::<Option<Vec<_>>>()?;
    let mut jtj = DMatrix::<f64>::zeros(9, 9);
    for t in &terms {
        jtj += t.j.transpose() * &t.j;
    }
    let (pinv, undetermined) = lm::pseudo_inverse(&jtj, g.rel_eps)?;
    let clusters: Vec<Cluster> = terms
        .iter()
        .map(|t| Cluster {
            jtj: t.j.transpose() * &t.j,
            score: t.score.clone(),
        })
        .collect();
    let mut cov = sandwich(&pinv, &clusters)?;

    // Accelerometer parameters.
    let mut jt_da = DMatrix::<f64>::zeros(9, 9);
    for t in &terms {
        jt_da += t.j.transpose() * &t.dr_da;
    }
    let s_a = -(&pinv * jt_da);
    let mut cov_a = g.acc_cov.cov.clone();
    for (i, st) in acc_steps.iter().enumerate() {
        if st.is_none() {
            // Not propagated: keep its undefined variance out of the product.
            cov_a.row_mut(i).fill(0.0);
            cov_a.column_mut(i).fill(0.0);
        }
    }
    cov += &s_a * cov_a * s_a.transpose();

    // Bias: the white-noise error of its estimate, common to every pair. Its drift is followed
    // over the holds before the pairs are integrated (`track_drift`); what is left of it is
    // local to each pair and shows in the pair's own residual, which the sandwich counts.
    let mut s_total = DMatrix::<f64>::zeros(9, 3);
    for t in &terms {
        s_total -= &pinv * (t.j.transpose() * &t.dr_db);
    }
    let noise = DMatrix::from_diagonal(&DVector::from_column_slice(g.bias.noise_var.as_slice()));
    cov += &s_total * noise * s_total.transpose();
    cov.iter()
        .all(|v| v.is_finite())
        .then_some(Covariance { cov, undetermined })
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
