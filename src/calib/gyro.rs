//! Gyroscope stage: bias (and optionally `G`) in closed form, then scale and misalignment from the
//! rotations between consecutive still poses.
//!
//! The solver works on `M = T K` (nine free entries, row-major), which makes the calibrated rate
//! `w = M r'` linear in the parameters (`r' = r - b - G a_cal`); `T` and `K` are split off at the
//! end. For each pose pair the residual is `R^T u0 - u1`, with `R` the RK4 integral of the
//! calibrated rate over the span between the two poses.
//!
//! Jacobian: the first-order variation of the integrated rotation is
//! `phi = R(T)^T * integral R(t) dw(t) dt` (right perturbation, `R -> R Exp(phi)`); it is
//! evaluated with the trapezoid rule on the samples, in the same pass as the integration. It
//! differs from the exact derivative of the discrete RK4 map by terms of order `(|w| dt)^2`, which
//! only affects the solver's step, never the minimum it converges to.
//!
//! Intervals: the accelerometer detector labels the slow beginning and end of hand rotations as
//! static. Integrating only from the end of one such interval to the start of the next misses part
//! of every rotation and biases the scale high. Here every interval is first reduced to its still
//! core (gyroscope consistent with no rotation, [`super::detect::still_core`]); the gravity
//! direction comes from the core and the integration spans from the end of one core to the start
//! of the next, so the whole rotation is integrated. `legacy_spans` restores IMU-TK's spans for
//! comparison.

use nalgebra::{DVector, Matrix3, Matrix4, Matrix4x3, Vector3, Vector4};
use rayon::prelude::*;

use super::detect::Interval;
use super::lm::{self, NormalEquations, Problem, SolveReport};
use super::model::TriadParams;
use super::rotation::{self, Quat};

/// One pose change: integrate the gyroscope from sample `start` to sample `end` and compare the
/// gravity directions `u0` (at `start`) and `u1` (at `end`), unit vectors in the body frame.
#[derive(Debug, Clone)]
pub struct PosePair {
    pub u0: Vector3<f64>,
    pub u1: Vector3<f64>,
    pub start: usize,
    pub end: usize,
    /// Corrected raw rates `r - b - G a_cal` over `start..=end`.
    pub rates: Vec<Vector3<f64>>,
    /// Step between consecutive samples of the span (`rates.len() - 1` entries).
    pub dts: Vec<f64>,
}

/// The gyroscope least-squares problem over pose pairs.
pub struct GyroProblem<'a> {
    pub pairs: &'a [PosePair],
}

/// `M` from the solver vector (row-major).
pub fn m_from(x: &DVector<f64>) -> Matrix3<f64> {
    Matrix3::new(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7], x[8])
}

/// Solver vector from `M` (row-major).
pub fn vec_from(m: &Matrix3<f64>) -> DVector<f64> {
    DVector::from_vec((0..9).map(|i| m[(i / 3, i % 3)]).collect())
}

/// Integrate one pair with calibration matrix `m`; with `jac`, also return `d phi / d vec(M)`.
pub fn integrate_pair(
    m: &Matrix3<f64>,
    pair: &PosePair,
    jac: bool,
) -> (Quat, Option<[[f64; 9]; 3]>) {
    integrate(m, pair, jac, None)
}

/// [`integrate_pair`]; with `jac` and `pint`, also the trapezoid integral of the rotation over
/// the span (added to `pint`), in the same pass.
fn integrate(
    m: &Matrix3<f64>,
    pair: &PosePair,
    jac: bool,
    mut pint: Option<&mut Matrix3<f64>>,
) -> (Quat, Option<[[f64; 9]; 3]>) {
    let n = pair.rates.len();
    let mut q = rotation::IDENTITY;
    if n < 2 {
        return (q, jac.then_some([[0.0; 9]; 3]));
    }
    let mut p = [[0.0f64; 9]; 3];
    let mut w_prev = m * pair.rates[0];
    for k in 0..n {
        if jac {
            let wk = trapezoid_weight(&pair.dts, k);
            let rmat = rotation::to_matrix(&q);
            if let Some(pint) = pint.as_deref_mut() {
                *pint += rmat * wk;
            }
            let rp = pair.rates[k] * wk;
            for a in 0..3 {
                for b in 0..3 {
                    let s = rp[b];
                    for (row, acc) in p.iter_mut().enumerate() {
                        acc[3 * a + b] += rmat[(row, a)] * s;
                    }
                }
            }
        }
        if k + 1 < n {
            let w_next = m * pair.rates[k + 1];
            q = rotation::rk4_step(&q, &w_prev, &w_next, pair.dts[k]);
            w_prev = w_next;
        }
    }
    if !jac {
        return (q, None);
    }
    // phi = R^T P
    let rt = rotation::to_matrix(&q).transpose();
    let mut out = [[0.0f64; 9]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = rt[(i, 0)] * p[0][c] + rt[(i, 1)] * p[1][c] + rt[(i, 2)] * p[2][c];
        }
    }
    (q, Some(out))
}

/// Everything the uncertainty of the stage needs from one pair, in one integration pass: the
/// residual `e = R^T u0 - u1`, the rotation `R`, the Jacobian rows `d e / d vec(M)`, and
/// `d e / d b`, the residual's derivative by the gyroscope bias.
///
/// A bias larger by `db` lowers the calibrated rate by `M db` all along the span, so
/// `d phi / d b = -R^T (integral R(t) dt) M` (same right perturbation and trapezoid rule as the
/// Jacobian by `M`, [`integrate_pair`]), and `d e / d b = [v]x d phi / d b` with `v = R^T u0`.
pub fn pair_sensitivities(m: &Matrix3<f64>, pair: &PosePair) -> PairSensitivity {
    let mut pint = Matrix3::<f64>::zeros();
    let (q, dphi) = integrate(m, pair, true, Some(&mut pint));
    let (e, r, rows) = residual_of(&q, dphi, pair);
    let rt = r.transpose();
    let s = rotation::skew(&(rt * pair.u0));
    let de_db = -(s * rt * pint * m);
    PairSensitivity {
        q,
        e,
        r,
        rows: rows.unwrap_or([[0.0; 9]; 3]),
        de_db,
    }
}

/// One pair's [`pair_sensitivities`]: computed once after the solve, for the quality report
/// (the rotation) and the uncertainty (the rest), which would otherwise integrate it again.
#[derive(Debug, Clone)]
pub struct PairSensitivity {
    /// The integrated rotation (as [`integrate_pair`] gives it) and its matrix `R`.
    pub q: Quat,
    pub r: Matrix3<f64>,
    /// The residual `R^T u0 - u1`.
    pub e: Vector3<f64>,
    /// `d e_i / d vec(M)`.
    pub rows: [[f64; 9]; 3],
    /// `d e / d b`.
    pub de_db: Matrix3<f64>,
}

#[inline]
fn trapezoid_weight(dts: &[f64], k: usize) -> f64 {
    let left = if k > 0 { dts[k - 1] } else { 0.0 };
    let right = dts.get(k).copied().unwrap_or(0.0);
    0.5 * (left + right)
}

/// The residual `R^T u0 - u1` of one pair with calibration matrix `m`, the integrated rotation
/// `R`, and with `jac` the residual's Jacobian rows `d e_i / d vec(M)`.
pub fn pair_residual(
    m: &Matrix3<f64>,
    pair: &PosePair,
    jac: bool,
) -> (Vector3<f64>, Matrix3<f64>, Option<[[f64; 9]; 3]>) {
    let (q, dphi) = integrate_pair(m, pair, jac);
    residual_of(&q, dphi, pair)
}

/// The residual, the rotation and (given `d phi / d vec(M)`) the Jacobian rows of a pair
/// integrated to `q`.
fn residual_of(
    q: &Quat,
    dphi: Option<[[f64; 9]; 3]>,
    pair: &PosePair,
) -> (Vector3<f64>, Matrix3<f64>, Option<[[f64; 9]; 3]>) {
    let r = rotation::to_matrix(q);
    let v = r.transpose() * pair.u0;
    let e = v - pair.u1;
    let rows = dphi.map(|d| {
        // de/dphi = [v]x
        let s = rotation::skew(&v);
        let mut rows = [[0.0; 9]; 3];
        for (i, row) in rows.iter_mut().enumerate() {
            for (c, rv) in row.iter_mut().enumerate() {
                *rv = s[(i, 0)] * d[0][c] + s[(i, 1)] * d[1][c] + s[(i, 2)] * d[2][c];
            }
        }
        rows
    });
    (e, r, rows)
}

impl GyroProblem<'_> {
    fn pair_equations(&self, m: &Matrix3<f64>, pair: &PosePair, jac: bool) -> NormalEquations {
        let mut ne = NormalEquations::new(9);
        let (e, _, rows) = pair_residual(m, pair, jac);
        match rows {
            Some(rows) => {
                for (i, row) in rows.iter().enumerate() {
                    ne.add_row(e[i], row);
                }
            }
            None => {
                for i in 0..3 {
                    ne.add_residual_only(e[i]);
                }
            }
        }
        ne
    }

    /// Residual vector (3 per pair), for tests and reports.
    pub fn residuals(&self, m: &Matrix3<f64>) -> Vec<Vector3<f64>> {
        self.pairs
            .par_iter()
            .map(|p| {
                let (q, _) = integrate_pair(m, p, false);
                rotation::to_matrix(&q).transpose() * p.u0 - p.u1
            })
            .collect()
    }
}

impl Problem for GyroProblem<'_> {
    fn n_params(&self) -> usize {
        9
    }

    fn evaluate(&self, x: &DVector<f64>, with_jacobian: bool) -> Option<NormalEquations> {
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let m = m_from(x);
        let ne = NormalEquations::sum_in_order(
            self.pairs
                .par_iter()
                .with_min_len(4)
                .map(|p| self.pair_equations(&m, p, with_jacobian))
                .collect(),
        )?;
        ne.cost.is_finite().then_some(ne)
    }

    // The Jacobian by `M` is accumulated along the same integration (module docs).
    fn jacobian_in_same_pass(&self) -> bool {
        true
    }
}

/// Bias and `G` from still samples: least squares of `gyr = b + G a_cal` (or `gyr = b`).
#[derive(Debug, Clone)]
pub struct BiasFit {
    pub bias: Vector3<f64>,
    pub g: Matrix3<f64>,
    pub n_samples: usize,
    /// Smallest eigenvalue of the (centred) scatter of the accelerations used for `G`, (m/s^2)^2:
    /// near zero means `G` is not determined by these poses.
    pub g_excitation: Option<f64>,
}

/// Closed-form bias (and `G`) over the still samples in `cores`.
pub fn fit_bias(
    gyr: &[Vector3<f64>],
    acc_cal: impl Fn(usize) -> Vector3<f64>,
    cores: &[Interval],
    with_g: bool,
) -> Option<BiasFit> {
    let n: usize = cores.iter().map(|c| c.len()).sum();
    if n == 0 {
        return None;
    }
    if !with_g {
        // Centre on the first sample to keep precision with large raw offsets.
        let r0 = gyr[cores[0].start];
        let mut s = Vector3::zeros();
        for c in cores {
            for g in &gyr[c.start..=c.end] {
                s += g - r0;
            }
        }
        return Some(BiasFit {
            bias: s / n as f64 + r0,
            g: Matrix3::zeros(),
            n_samples: n,
            g_excitation: None,
        });
    }
    let r0 = gyr[cores[0].start];
    let mut ztz = Matrix4::<f64>::zeros();
    let mut zty = Matrix4x3::<f64>::zeros();
    let mut a_sum = Vector3::zeros();
    let mut aat = Matrix3::zeros();
    for c in cores {
        for (i, g) in gyr.iter().enumerate().take(c.end + 1).skip(c.start) {
            let a = acc_cal(i);
            let z = Vector4::new(1.0, a.x, a.y, a.z);
            ztz += z * z.transpose();
            zty += z * (g - r0).transpose();
            a_sum += a;
            aat += a * a.transpose();
        }
    }
    let mean = a_sum / n as f64;
    let scatter = aat / n as f64 - mean * mean.transpose();
    let excitation = scatter.symmetric_eigenvalues().min();
    let sol = ztz.cholesky()?.solve(&zty); // 4x3: first row bias, then G^T
    let bias = Vector3::new(sol[(0, 0)], sol[(0, 1)], sol[(0, 2)]) + r0;
    let mut g = Matrix3::zeros();
    for r in 0..3 {
        for c in 0..3 {
            g[(r, c)] = sol[(c + 1, r)];
        }
    }
    Some(BiasFit {
        bias,
        g,
        n_samples: n,
        g_excitation: Some(excitation),
    })
}

/// Isotropic scale from the data. The angle between two gravity directions bounds the rotation
/// between them from below, and equals it when the rotation axis is horizontal; so a high quantile
/// of the ratio (observed angle / integrated raw angle) is within a few percent of the scale:
/// close enough for the solver, and it costs no integration pass.
pub fn data_scale_start(pairs: &[PosePair]) -> Option<f64> {
    let mut ratios: Vec<f64> = pairs
        .iter()
        .filter_map(|p| {
            let obs = p.u0.dot(&p.u1).clamp(-1.0, 1.0).acos();
            let mut v = Vector3::zeros();
            for k in 0..p.rates.len().saturating_sub(1) {
                v += (p.rates[k] + p.rates[k + 1]) * (0.5 * p.dts[k]);
            }
            let raw = v.norm();
            (obs > 0.2 && raw > 0.0).then(|| obs / raw)
        })
        .collect();
    if ratios.len() < 3 {
        return None;
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    let s0 = ratios[(ratios.len() * 9).div_ceil(10) - 1];
    (s0.is_finite() && s0 > 0.0).then_some(s0)
}

/// Result of the scale/misalignment solve.
#[derive(Debug, Clone)]
pub struct ScaleFit {
    pub m: Matrix3<f64>,
    pub report: SolveReport,
    pub start: String,
}

/// Solve from the starts in order; the next start runs only when the earlier ones gave nothing
/// plausible, and the lowest usable cost wins.
pub fn fit_scale(
    pairs: &[PosePair],
    starts: &[(String, f64)],
    opts: &lm::Options,
) -> (Option<ScaleFit>, Vec<SolveReport>) {
    let problem = GyroProblem { pairs };
    // Lowest initial cost first: fewer iterations, and usually the only solve needed. (One
    // start needs no ordering, nor the integration of every pair it costs.)
    let mut ordered: Vec<(f64, &(String, f64))> = starts
        .iter()
        .map(|st| {
            if starts.len() == 1 {
                return (0.0, st);
            }
            let x0 = vec_from(&(Matrix3::identity() * st.1));
            let c = problem
                .evaluate(&x0, false)
                .map_or(f64::INFINITY, |ne| ne.cost);
            (c, st)
        })
        .collect();
    ordered.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best: Option<ScaleFit> = None;
    let mut all = Vec::new();
    for (_, (name, s)) in ordered {
        let x0 = vec_from(&(Matrix3::identity() * *s));
        let rep = lm::solve(&problem, x0, opts);
        let m = m_from(&rep.x);
        let ok = rep.is_usable() && TriadParams::from_tk(&m, Vector3::zeros()).is_some();
        if ok
            && best
                .as_ref()
                .is_none_or(|b| rep.final_cost < b.report.final_cost)
        {
            let rms = (2.0 * rep.final_cost / rep.n_residuals.max(1) as f64).sqrt();
            let plausible = TriadParams::from_tk(&m, Vector3::zeros()).is_some_and(|p| {
                super::quality::implausibility("gyroscope", &p, rms, super::quality::MAX_GYR_RMS)
                    .is_none()
            });
            best = Some(ScaleFit {
                m,
                report: rep.clone(),
                start: name.clone(),
            });
            all.push(rep);
            if plausible {
                break;
            }
            continue;
        }
        all.push(rep);
    }
    (best, all)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair_from_rate(
        m_true: &Matrix3<f64>,
        u0: Vector3<f64>,
        rate: impl Fn(f64) -> Vector3<f64>,
        n: usize,
        dt: f64,
    ) -> PosePair {
        let inv = m_true.try_inverse().expect("invertible");
        let rates: Vec<_> = (0..n).map(|k| inv * rate(k as f64 * dt)).collect();
        let dts = vec![dt; n - 1];
        let mut p = PosePair {
            u0,
            u1: u0,
            start: 0,
            end: n - 1,
            rates,
            dts,
        };
        let (q, _) = integrate_pair(m_true, &p, false);
        p.u1 = rotation::to_matrix(&q).transpose() * u0;
        p
    }

    fn m_true() -> Matrix3<f64> {
        Matrix3::new(
            2.1e-4, 1.3e-6, -2.2e-6, -0.9e-6, 2.05e-4, 3.1e-6, 1.7e-6, -2.6e-6, 2.12e-4,
        )
    }

    fn pairs() -> Vec<PosePair> {
        let axes = [
            Vector3::new(1.0, 0.2, 0.1),
            Vector3::new(0.1, 1.0, -0.3),
            Vector3::new(-0.2, 0.3, 1.0),
            Vector3::new(1.0, -1.0, 0.5),
            Vector3::new(0.4, 1.0, 1.0),
            Vector3::new(-1.0, 0.2, 0.8),
        ];
        let ups = [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.6, 0.0, 0.8),
        ];
        let mut out = Vec::new();
        for (i, ax) in axes.iter().enumerate() {
            for (j, u) in ups.iter().enumerate() {
                let axis = ax.normalize();
                let amp = 1.2 + 0.1 * (i + j) as f64;
                let dur = 1.5;
                out.push(pair_from_rate(
                    &m_true(),
                    *u,
                    |t| {
                        let s = t / dur;
                        axis * (amp / dur * 30.0 * s * s * (1.0 - s) * (1.0 - s))
                            + Vector3::new(0.0, 0.2 * (6.0 * t).sin(), 0.0)
                    },
                    301,
                    dur / 300.0,
                ));
            }
        }
        out
    }

    #[test]
    fn jacobian_matches_finite_differences_to_discretisation_order() {
        let ps = pairs();
        let prob = GyroProblem { pairs: &ps[..3] };
        let x = vec_from(&(m_true() * 1.02));
        let f = |x: &DVector<f64>| {
            let r = prob.residuals(&m_from(x));
            Some(DVector::from_iterator(
                r.len() * 3,
                r.iter().flat_map(|e| [e.x, e.y, e.z]),
            ))
        };
        let jn = lm::numeric_jacobian(f, &x, 1e-6).expect("jacobian");
        let ne = prob.evaluate(&x, true).expect("finite");
        let jtj_n = jn.transpose() * &jn;
        // Trapezoid vs RK4: relative agreement of order (|w| dt)^2 ~ (1.2 rad/s * 5 ms)^2 < 1e-4.
        for r in 0..9 {
            for c in 0..9 {
                let scale = (jtj_n[(r, r)] * jtj_n[(c, c)]).sqrt();
                assert!(
                    (ne.jtj[(r, c)] - jtj_n[(r, c)]).abs() <= 2e-3 * scale,
                    "JtJ[{r},{c}] analytic {} numeric {}",
                    ne.jtj[(r, c)],
                    jtj_n[(r, c)]
                );
            }
        }
    }

    #[test]
    fn recovers_m_from_noise_free_pairs() {
        let ps = pairs();
        let s = data_scale_start(&ps).expect("scale start");
        assert!((s / 2.09e-4 - 1.0).abs() < 0.03, "{s}");
        let (fit, _) = fit_scale(&ps, &[("data".into(), s)], &lm::Options::default());
        let fit = fit.expect("fit");
        let rel = (fit.m - m_true()).abs().max() / 2.1e-4;
        assert!(rel < 1e-7, "relative error {rel}\n{}", fit.m);
    }

    #[test]
    fn bias_and_g_closed_form_recover_truth() {
        let g_true = Matrix3::new(0.5, -0.2, 0.1, 0.05, 0.3, -0.4, 0.2, 0.1, -0.3);
        let b_true = Vector3::new(32777.0, 32459.0, 32511.0);
        let accs = [
            Vector3::new(0.0, 0.0, 9.8),
            Vector3::new(9.8, 0.0, 0.0),
            Vector3::new(0.0, 9.8, 0.0),
            Vector3::new(0.0, 0.0, -9.8),
            Vector3::new(-6.0, 6.0, 4.0),
        ];
        let mut gyr = Vec::new();
        let mut acc = Vec::new();
        for a in accs {
            for _ in 0..10 {
                gyr.push(b_true + g_true * a);
                acc.push(a);
            }
        }
        let cores = [Interval {
            start: 0,
            end: gyr.len() - 1,
        }];
        let fit = fit_bias(&gyr, |i| acc[i], &cores, true).expect("fit");
        assert!((fit.bias - b_true).abs().max() < 1e-8);
        assert!((fit.g - g_true).abs().max() < 1e-10, "{}", fit.g);
        // The model sign: subtracting b + G a leaves nothing.
        assert!((gyr[7] - fit.bias - fit.g * acc[7]).norm() < 1e-8);
    }
}
