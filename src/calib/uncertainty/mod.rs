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
//!    restricted maximum likelihood over the holds' mean residuals (`acc_drift_rate`), its
//!    point estimate. (The upper end of its likelihood interval, an earlier choice, gave
//!    sessions without drift a sigma 21 % above the independent-residual one at 40 poses, and
//!    a floor that a tight target could not pass; a plain sum of squares of the hold means,
//!    the first version, found about 1/8 of the simulated walk: the fit absorbs most of it.)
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
//! 5. **Small samples** ([`small_sample`]): each variance has Bell and McCaffrey's degrees of
//!    freedom (the sandwich's; terms added to it combine by Satterthwaite), and the reported
//!    sigma is the first-order one times the factor that makes 2 and 3 sigma the 95 % and
//!    99 % intervals of a t with that many. Below two degrees of freedom it is not reported.
//!    With 40 poses the factor is within a few per cent of 1; at 10 it is what keeps the
//!    coverage (an AHRS recording cut to its first 10 intervals moved by 9.4 of its
//!    first-order sigma).
//!
//! The parts: [`acc_drift`] (items 1-2 for the accelerometer), [`gyro_bias`] (items 1, 3 and
//! 4 for the gyroscope), [`small_sample`] (item 5); here, what they share.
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

use nalgebra::{DMatrix, DVector};

mod acc_drift;
mod gyro_bias;
pub mod small_sample;

pub use acc_drift::acc_covariance;
pub use gyro_bias::{gyro_covariance, track_drift, BiasModel, GyroInputs};

use small_sample::ClusterDof;

/// A covariance over a solver vector, with the parameters it leaves undetermined and the
/// degrees of freedom of each variance ([`small_sample`]).
#[derive(Debug, Clone)]
pub struct Covariance {
    /// First order: what the data give without the small-sample factor.
    pub cov: DMatrix<f64>,
    pub undetermined: Vec<bool>,
    pub dof: Vec<f64>,
}

impl Covariance {
    /// The reported standard deviation of each parameter: the first-order one times the
    /// small-sample factor of its degrees of freedom; `None` for a parameter the data leave
    /// undetermined or whose variance has too few degrees of freedom to be stated.
    pub fn std_dev(&self) -> Vec<Option<f64>> {
        self.first_order_std_dev()
            .into_iter()
            .zip(&self.dof)
            .map(|(s, d)| Some(s? * small_sample::inflation(*d)?))
            .collect()
    }

    /// The first-order standard deviations (steps of central differences, propagation).
    pub fn first_order_std_dev(&self) -> Vec<Option<f64>> {
        (0..self.cov.nrows())
            .map(|i| {
                let v = self.cov[(i, i)];
                (!self.undetermined[i] && v.is_finite() && v >= 0.0).then(|| v.sqrt())
            })
            .collect()
    }

    /// The smallest degrees of freedom over `indices` (the scales of a triad, say).
    pub fn min_dof(&self, indices: impl IntoIterator<Item = usize>) -> f64 {
        indices
            .into_iter()
            .filter_map(|i| self.dof.get(i).copied())
            .fold(f64::INFINITY, f64::min)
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

/// A clustered sandwich and the degrees of freedom of each of its variances.
struct Sandwich {
    cov: DMatrix<f64>,
    dof: Vec<f64>,
}

/// The clustered sandwich `P (sum_c t_c t_c^T) P` (module doc, item 1), with each cluster's
/// score corrected for its leverage (Bell and McCaffrey's CR2):
/// `t_c = J_c^T (I - H_cc)^-1/2 r_c`, `H_cc = J_c P J_c^T`. A fitted residual is smaller than
/// the error behind it by its leverage, and a cluster of high leverage (the long initial
/// interval of the accelerometer) has a fitted residual of almost nothing; uncorrected, the
/// sandwich would miss exactly the clusters that weigh most.
///
/// With `G = J_c P^1/2` and `G^T G = P^1/2 A_c P^1/2 = W L W^T` (`A_c = J_c^T J_c`), the
/// correction is `t_c = s_c + A_c P^1/2 W D W^T P^1/2 s_c`, `D = ((1 - l)^-1/2 - 1) / l`, and
/// the pieces of the degrees of freedom ([`small_sample::bell_mccaffrey`]) are, for the
/// contrasts `v = P^1/2 e_k` of all parameters at once, `n = sum_i (W^T v)_i^2 l_i / (1 - l_i)`
/// and `s = A_c P^1/2 W (1 - L)^-1/2 W^T v`: all 9 x 9, whatever the cluster's size.
fn sandwich(pinv: &DMatrix<f64>, clusters: &[Cluster]) -> Option<Sandwich> {
    let n_par = pinv.nrows();
    if clusters.len() < 2 {
        return None;
    }
    let eig = nalgebra::SymmetricEigen::try_new(pinv.clone(), f64::EPSILON, 10_000)?;
    let half_ev = eig.eigenvalues.map(|v| v.max(0.0).sqrt());
    let p_half =
        &eig.eigenvectors * DMatrix::from_diagonal(&half_ev) * eig.eigenvectors.transpose();
    let mut meat = DMatrix::<f64>::zeros(n_par, n_par);
    let mut pieces = Vec::with_capacity(clusters.len());
    for c in clusters {
        let g = &p_half * &c.jtj * &p_half;
        let e = nalgebra::SymmetricEigen::try_new(g, f64::EPSILON, 10_000)?;
        let l = e.eigenvalues.map(|l| l.clamp(0.0, MAX_LEVERAGE));
        let d = l.map(|l| {
            if l < 1e-12 {
                0.5
            } else {
                ((1.0 - l).powf(-0.5) - 1.0) / l
            }
        });
        let w = &e.eigenvectors;
        let a_ph_w = &c.jtj * &p_half * w;
        let corr = &a_ph_w * DMatrix::from_diagonal(&d) * w.transpose() * &p_half;
        let t = &c.score + corr * &c.score;
        meat += &t * t.transpose();
        // Contrasts of every parameter: the columns of W^T P^1/2.
        let wv = w.transpose() * &p_half;
        let n = DVector::from_fn(n_par, |k, _| {
            (0..n_par)
                .map(|i| wv[(i, k)].powi(2) * l[i] / (1.0 - l[i]))
                .sum()
        });
        let s = a_ph_w * DMatrix::from_diagonal(&l.map(|l| (1.0 - l).powf(-0.5))) * wv;
        pieces.push(ClusterDof { n, s });
    }
    let cov = pinv * meat * pinv;
    let dof = small_sample::bell_mccaffrey(pinv, &pieces);
    cov.iter()
        .all(|v| v.is_finite())
        .then_some(Sandwich { cov, dof })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A mean of `n` observations, one per cluster: the CR2 sandwich is then the HC2 variance
    /// `sum_i r_i^2 / (1 - 1/n) / n^2`, and its degrees of freedom those of the t test of a
    /// mean, `n - 1`, whatever the observations.
    #[test]
    fn the_sandwich_of_a_mean_is_hc2_with_n_minus_1_degrees_of_freedom() {
        let ys = [0.3, -1.2, 0.7, 2.1, -0.4, 0.9];
        let n = ys.len() as f64;
        let mean = ys.iter().sum::<f64>() / n;
        let clusters: Vec<Cluster> = ys
            .iter()
            .map(|y| Cluster {
                jtj: DMatrix::from_element(1, 1, 1.0),
                // Score J^T r with J = 1 and r = fit - y at the solution.
                score: DVector::from_element(1, mean - y),
            })
            .collect();
        let pinv = DMatrix::from_element(1, 1, 1.0 / n);
        let sw = sandwich(&pinv, &clusters).expect("sandwich");
        let hc2: f64 =
            ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / (1.0 - 1.0 / n) / (n * n);
        assert!(
            (sw.cov[(0, 0)] - hc2).abs() < 1e-12 * hc2,
            "{} vs {hc2}",
            sw.cov[(0, 0)]
        );
        assert!((sw.dof[0] - (n - 1.0)).abs() < 1e-9, "{}", sw.dof[0]);
    }

    /// One cluster cannot give a clustered variance.
    #[test]
    fn a_single_cluster_gives_none() {
        let c = Cluster {
            jtj: DMatrix::from_element(1, 1, 1.0),
            score: DVector::from_element(1, 0.5),
        };
        assert!(sandwich(&DMatrix::from_element(1, 1, 1.0), &[c]).is_none());
    }

    #[test]
    fn the_reported_sigma_is_the_first_order_one_times_its_factor() {
        let c = Covariance {
            cov: DMatrix::from_diagonal(&DVector::from_vec(vec![4.0, 4.0, 4.0, 4.0])),
            undetermined: vec![false, false, false, true],
            dof: vec![f64::INFINITY, 3.0, 1.0, f64::INFINITY],
        };
        let sd = c.std_dev();
        assert_eq!(sd[0], Some(2.0));
        let f3 = small_sample::inflation(3.0).expect("3 degrees of freedom");
        assert!((sd[1].expect("stated") - 2.0 * f3).abs() < 1e-12);
        assert_eq!(sd[2], None, "one degree of freedom is not enough");
        assert_eq!(sd[3], None, "undetermined");
        assert_eq!(c.first_order_std_dev()[2], Some(2.0));
        assert_eq!(c.min_dof(0..4), 1.0);
    }
}
