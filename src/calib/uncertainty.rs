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
//!    moments: the scatter of the hold means of the residuals beyond the white noise (pooled
//!    within-hold scatter), over the variance a walk gives them after the constant bias is
//!    fitted. The fit absorbs much of a walk, so this `q` is low (about 1/8 of the simulated
//!    walk's in a spot check): the term is a floor, not the whole drift.
//! 3. **Propagation into the gyroscope stage** through its sensitivities
//!    `d theta_g / d z = -P sum_c J_c^T d r_c / d z` (first order, at the solution):
//!    - `z` = the accelerometer's solver vector: `d r_c / d z` by central differences of the
//!      pairs' gravity directions (the integrated rotations do not depend on it); adds
//!      `S_a Cov_a S_a^T` with `Cov_a` the accelerometer's covariance (items 1 and 2);
//!    - `z` = the gyroscope bias, per pair (`d r_c / d b` by central differences of the pair's
//!      integral with shifted rates): the white-noise error of the bias estimate
//!      (`sigma^2 / n` per axis) is common to all pairs; its drift is a random walk `w(t)` with
//!      rate `q` per axis, and the stage sees `d(t) = w(t) - (mean of w over the bias samples)`,
//!      whose covariance between times `t`, `t'` is
//!      `q (min(t, t') - m(t) - m(t') + E min(T, T'))`, `m(t) = E min(t, T)`, `T` a bias
//!      sample's time (closed forms over the sample spans, uniform within each).
//!      `q` is estimated by moments from the still cores: each core's mean gyroscope reading
//!      minus `b + G a` has variance `q V_j + sigma^2 / n_j`, so
//!      `q = max(0, sum_j (d_j^2 - sigma^2/n_j)) / sum_j V_j` (with the degrees of freedom of
//!      a bias fitted on those cores taken out). The Earth's rate (about 7e-5 rad/s, in the body
//!      frame a different offset in every pose) is not subtracted: the integration does not
//!      model it either, so it is a bias error of the stage and belongs in `q`.
//!      A pair's own share of the drift is also in its residual (item 1): counted twice, which
//!      keeps the sum positive semi-definite and makes the gyroscope's sigmas slightly
//!      conservative (measured: 98.3 % of the entries within 2 sigma).
//!
//! Left out, as smaller than the terms kept: the dependence of `G a_cal` on the accelerometer's
//! parameters and the white-noise error of a fitted `G`.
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

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};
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
    let tk = p.tk();
    let residual_sum: f64 = samples
        .iter()
        .map(|a| inp.g_mag - (tk * (a - p.bias)).norm())
        .sum();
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
    // residuals as u . w(t). Its rate by moments: the scatter of the cluster means beyond their
    // white noise (pooled within-cluster scatter), over the variance a walk gives them after a
    // constant bias is fitted.
    let (mut within, mut dof) = (0.0, 0usize);
    for c in &parts {
        let n = c.ne.n_residuals;
        if n >= 2 {
            let mean = c.residual_sum / n as f64;
            within += (2.0 * c.ne.cost - n as f64 * mean * mean).max(0.0);
            dof += n - 1;
        }
    }
    let p = undetermined.iter().filter(|u| !**u).count();
    let nc = parts.len();
    if dof > 0 && nc > p {
        let white = within / dof as f64;
        let walk = BiasModel {
            noise_var: Vector3::zeros(),
            sources: intervals
                .iter()
                .zip(mid_s)
                .map(|(_, t)| (*t, *t, 1))
                .collect(),
            holds: Vec::new(),
            fitted_per_axis: 0,
        };
        let mm = walk.mm();
        let mut excess = 0.0;
        let mut v = 0.0;
        for (c, t) in parts.iter().zip(mid_s) {
            let n = c.ne.n_residuals.max(1) as f64;
            let mean = c.residual_sum / n;
            excess += mean * mean - white / n;
            v += walk.kernel(*t, *t, mm).max(0.0);
        }
        let v = v * (nc - p) as f64 / nc as f64;
        let q = if v > 0.0 { (excess / v).max(0.0) } else { 0.0 };
        if q.is_finite() && q > 0.0 {
            // The walk is in the residuals' unit (m/s^2); the shifts in raw counts.
            let k = AccProblem {
                samples: &[],
                g_mag: inp.g_mag,
                bias_bound: inp.bias_bound,
            }
            .params(x)
            .scale;
            let qd = Matrix3::from_diagonal(&Vector3::from_fn(|a, _| q / (k[a] * k[a])));
            let s_b: Vec<SMatrix<f64, 9, 3>> = parts
                .iter()
                .map(|c| {
                    let m = -(&pinv * &c.dscore_dshift);
                    SMatrix::<f64, 9, 3>::from_fn(|r, col| m[(r, col)])
                })
                .collect();
            add_walk(&mut cov, &s_b, &qd, |i, j| mid_s[i].min(mid_s[j]));
        }
    }
    cov.iter()
        .all(|v| v.is_finite())
        .then_some(Covariance { cov, undetermined })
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

/// Everything the gyroscope's covariance needs besides the pairs.
pub struct GyroInputs<'a> {
    pub pairs: &'a [PosePair],
    /// The solution `M = T K`.
    pub m: &'a Matrix3<f64>,
    /// Raw accelerometer means that gave each pair's `u0` and `u1`.
    pub pose_means: &'a [(Vector3<f64>, Vector3<f64>)],
    /// Mid time of each pair's span, s from the first sample.
    pub pair_mid_s: &'a [f64],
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
    if g.pose_means.len() != n_pairs || g.pair_mid_s.len() != n_pairs {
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

    // Bias: per-pair sensitivities.
    let s_b: Vec<DMatrix<f64>> = terms
        .iter()
        .map(|t| -(&pinv * (t.j.transpose() * &t.dr_db)))
        .collect();
    let mut s_total = DMatrix::<f64>::zeros(9, 3);
    for s in &s_b {
        s_total += s;
    }
    let noise = DMatrix::from_diagonal(&DVector::from_column_slice(g.bias.noise_var.as_slice()));
    cov += &s_total * noise * s_total.transpose();
    let q = g.bias.drift_rate();
    if q.iter().any(|v| *v > 0.0) {
        let mm = g.bias.mm();
        let ms: Vec<f64> = g.pair_mid_s.iter().map(|t| g.bias.m(*t)).collect();
        // Fixed-size products: this double sum runs over every pair of pose pairs.
        let fixed: Vec<SMatrix<f64, 9, 3>> = s_b
            .iter()
            .map(|m| SMatrix::<f64, 9, 3>::from_fn(|r, c| m[(r, c)]))
            .collect();
        let qd = Matrix3::from_diagonal(&q);
        add_walk(&mut cov, &fixed, &qd, |c, c2| {
            g.pair_mid_s[c].min(g.pair_mid_s[c2]) - ms[c] - ms[c2] + mm
        });
    }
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
