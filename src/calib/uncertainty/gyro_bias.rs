//! The gyroscope's side: the bias model (what the stage's bias estimate is made of and how it
//! drifts), the smoother that follows the drift over the holds, and the gyroscope's
//! covariance with the accelerometer's and the bias's errors propagated into it (items 1, 3
//! and 4 of the [parent module](super)'s model).
//!
//! Invariants: pairs in time order, every sum in that order (deterministic under parallel
//! evaluation); the propagated accelerometer covariance brings the accelerometer's degrees
//! of freedom, the bias's white-noise error is taken as known.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rayon::prelude::*;

use super::small_sample;
use super::{sandwich, Cluster, Covariance};
use crate::calib::acc::AccProblem;
use crate::calib::gyro::{self, PosePair};
use crate::calib::lm;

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
    /// [`gyro::pair_sensitivities`] of each pair at `m`, in the order of `pairs`.
    pub sensitivities: &'a [gyro::PairSensitivity],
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
    let gyro::PairSensitivity {
        e,
        r: rot,
        rows,
        de_db,
        ..
    } = g.sensitivities.get(k)?;
    let (e, rot, rows, de_db) = (*e, *rot, rows, *de_db);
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
    let acc_sd = g.acc_cov.first_order_std_dev();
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
    let sw = sandwich(&pinv, &clusters)?;
    let mut cov = sw.cov.clone();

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
    let from_acc = &s_a * cov_a * s_a.transpose();
    cov += &from_acc;

    // Bias: the white-noise error of its estimate, common to every pair. Its drift is followed
    // over the holds before the pairs are integrated (`track_drift`); what is left of it is
    // local to each pair and shows in the pair's own residual, which the sandwich counts.
    let mut s_total = DMatrix::<f64>::zeros(9, 3);
    for t in &terms {
        s_total -= &pinv * (t.j.transpose() * &t.dr_db);
    }
    let noise = DMatrix::from_diagonal(&DVector::from_column_slice(g.bias.noise_var.as_slice()));
    let from_bias = &s_total * noise * s_total.transpose();
    cov += &from_bias;
    // The accelerometer's share is as uncertain as the least determined of its parameters.
    let acc_dof = g.acc_cov.min_dof(0..g.acc_cov.dof.len());
    let dof = (0..9)
        .map(|i| {
            small_sample::combine(&[
                (sw.cov[(i, i)], sw.dof[i]),
                (from_acc[(i, i)], acc_dof),
                (from_bias[(i, i)], f64::INFINITY),
            ])
        })
        .collect();
    cov.iter().all(|v| v.is_finite()).then_some(Covariance {
        cov,
        undetermined,
        dof,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Holds every 10 s over 400 s, each 3 s long with 600 samples, reading `d(t)` beyond the
    /// fitted bias with white-noise variance `nv` per axis.
    fn model(d: impl Fn(f64) -> Vector3<f64>, nv: f64) -> BiasModel {
        let times: Vec<f64> = (0..40).map(|k| 10.0 * k as f64 + 1.5).collect();
        BiasModel {
            noise_var: Vector3::repeat(nv / 40.0),
            sources: times.iter().map(|t| (t - 1.5, t + 1.5, 600)).collect(),
            holds: times
                .iter()
                .map(|&t| (t, d(t), Vector3::repeat(nv)))
                .collect(),
            fitted_per_axis: 1,
        }
    }

    #[test]
    fn holds_that_agree_with_the_bias_show_no_drift_and_a_flat_track() {
        let m = model(|_| Vector3::zeros(), 1e-4);
        assert_eq!(m.drift_rate(), Vector3::zeros());
        let track = track_drift(&m);
        assert_eq!(track.len(), 40);
        assert!(track.iter().all(|(_, x)| x.norm() < 1e-9), "{track:?}");
    }

    #[test]
    fn a_drift_far_above_the_noise_is_followed_hold_by_hold() {
        // 0.01 counts per s on x, the other way on z: 4 counts over the session, against a
        // noise of 1e-3 counts on each hold's mean.
        let d = |t: f64| Vector3::new(0.01 * t - 2.0, 0.0, 2.0 - 0.01 * t);
        let m = model(d, 1e-6);
        let q = m.drift_rate();
        assert!(q.x > 0.0 && q.z > 0.0, "{q:?}");
        for (t, x) in track_drift(&m) {
            assert!(
                (x - d(t)).norm() < 0.02,
                "at {t} s: {x:?} against {:?}",
                d(t)
            );
        }
    }
}
