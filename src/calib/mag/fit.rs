//! The magnetometer's fit over a set of poses: a start from the ellipsoid and a linear
//! solve for the rotation, then a weighted least-squares fit of the hard iron, the correction
//! matrix `M = R S / |h|` and the sine of the dip.
//!
//! Residuals (`h_k = M (m_k - o)`, the field of pose `k` in its body frame, norm 1):
//! - the norm, `|h_k| - 1`: the field's strength is the same in every pose;
//! - the dip, `-up_k . h_k - sin(dip)`: its angle to gravity is the same in every pose;
//! - the turns, `h_j - T_ij h_i` between consecutive poses of a chain: the field stays fixed in
//!   the world while the board turns by the gyroscope's rotation `T_ij`.
//!
//! Each residual is divided by its standard deviation: the pose mean's noise (from the
//! readings' own scatter) times one factor per kind of residual, re-estimated from the fit's
//! residuals, so that each kind weighs by how well it really fits (the turns carry the
//! gyroscope's error too). The parameters' covariance is the weighted fit's inverse normal
//! matrix, which is honest when the factors are.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::ellipsoid;
use super::model::{polar, MagParams};
use super::poses::{turn, MagPose};
use crate::calib::lm::{self, NormalEquations, Problem, SolveReport};

/// Parameters: hard iron (3), `M` row-major (9), sine of the dip (1).
pub const N_PARAMS: usize = 13;

/// Residual kinds, in the order of [`Fit::factors`].
pub const NORM: usize = 0;
pub const DIP: usize = 1;
pub const TURN: usize = 2;

/// The field of a pose in its body frame under parameters `x`.
fn field(x: &DVector<f64>, p: &MagPose) -> Vector3<f64> {
    m_of(x) * (p.mean_raw - o_of(x))
}

pub fn o_of(x: &DVector<f64>) -> Vector3<f64> {
    Vector3::new(x[0], x[1], x[2])
}

pub fn m_of(x: &DVector<f64>) -> Matrix3<f64> {
    Matrix3::from_row_slice(&x.as_slice()[3..12])
}

/// The parameters of `x` as a [`MagParams`] (`None` when `M` is singular).
pub fn params_of(x: &DVector<f64>) -> Option<MagParams> {
    let dip = x[12].clamp(-1.0, 1.0).asin();
    MagParams::from_correction(&m_of(x), o_of(x), 1.0, dip)
}

/// One fit over the poses marked `used`.
#[derive(Debug, Clone)]
pub struct Fit {
    pub x: DVector<f64>,
    pub params: MagParams,
    pub solve: SolveReport,
    /// Covariance of `x`.
    pub cov: DMatrix<f64>,
    /// How much each kind of residual exceeds the poses' noise (norm, dip, turn).
    pub factors: [f64; 3],
    /// The poses' relative noise (the mean reading's standard deviation over the field).
    pub sigma_rel: Vec<f64>,
    /// Pairs `(i, j)` of poses whose turn was a residual.
    pub turns: Vec<(usize, usize)>,
}

struct MagProblem<'a> {
    poses: &'a [MagPose],
    used: &'a [usize],
    turns: &'a [(usize, usize, Matrix3<f64>)],
    sigma_rel: &'a [f64],
    factors: [f64; 3],
}

/// One weighted residual row and what moves it: the row of the Jacobian, the derivatives by
/// the mean readings of the poses it involves, and by the turn's rotation error.
struct Row {
    r: f64,
    jac: [f64; N_PARAMS],
    by_mean: [(usize, Vector3<f64>); 2],
    by_turn: Option<(usize, Vector3<f64>)>,
}

impl MagProblem<'_> {
    /// Visit every weighted residual row at `x`; `false` when the model cannot be evaluated.
    fn rows(&self, x: &DVector<f64>, mut visit: impl FnMut(&Row)) -> bool {
        let m = m_of(x);
        let o = o_of(x);
        for &k in self.used {
            let p = &self.poses[k];
            let d = p.mean_raw - o;
            let h = m * d;
            let nh = h.norm();
            if !(nh > 0.0 && nh.is_finite()) {
                return false;
            }
            let w_norm = 1.0 / (self.sigma_rel[k] * self.factors[NORM]);
            let w_dip = 1.0 / (self.sigma_rel[k] * self.factors[DIP]);
            // Both rows are g^T h for a gradient g of the residual in h.
            for (g, r, w, ds) in [
                (h / nh, nh - 1.0, w_norm, 0.0),
                (-p.up, -p.up.dot(&h) - x[12], w_dip, -1.0),
            ] {
                let mut jac = [0.0; N_PARAMS];
                let by_mean = m.transpose() * g * w;
                for c in 0..3 {
                    jac[c] = -by_mean[c];
                }
                for r in 0..3 {
                    for c in 0..3 {
                        jac[3 + 3 * r + c] = g[r] * d[c] * w;
                    }
                }
                jac[12] = ds * w;
                visit(&Row {
                    r: r * w,
                    jac,
                    by_mean: [(k, by_mean), (k, Vector3::zeros())],
                    by_turn: None,
                });
            }
        }
        for (n, &(i, j, t)) in self.turns.iter().enumerate() {
            let (pi, pj) = (&self.poses[i], &self.poses[j]);
            let (di, dj) = (pi.mean_raw - o, pj.mean_raw - o);
            let hi = m * di;
            let r = m * dj - t * hi;
            let s = (self.sigma_rel[i].powi(2) + self.sigma_rel[j].powi(2)).sqrt();
            let w = 1.0 / (s * self.factors[TURN]);
            let tm = t * m;
            // r = h_j - T exp([e]x) h_i: by the rotation error e, T [h_i]x.
            let by_e = t * crate::calib::rotation::skew(&hi);
            for a in 0..3 {
                let mut jac = [0.0; N_PARAMS];
                let (by_j, by_i) = (m.row(a).transpose() * w, -tm.row(a).transpose() * w);
                for c in 0..3 {
                    jac[c] = -(by_j[c] + by_i[c]);
                }
                for rr in 0..3 {
                    for c in 0..3 {
                        let e = if rr == a { dj[c] } else { 0.0 };
                        jac[3 + 3 * rr + c] = (e - t[(a, rr)] * di[c]) * w;
                    }
                }
                visit(&Row {
                    r: r[a] * w,
                    jac,
                    by_mean: [(j, by_j), (i, by_i)],
                    by_turn: Some((n, by_e.row(a).transpose() * w)),
                });
            }
        }
        true
    }

    /// The covariance of the weighted fit's estimate at `x`: the inverse normal matrix
    /// around the covariance of the residuals themselves, which share the poses' noise (a
    /// pose's mean moves its norm, its dip and both its turns) and carry the gyroscope's
    /// error of each turn (`turn_var`, rad^2 per axis).
    fn covariance(&self, x: &DVector<f64>, rel_eps: f64, turn_var: f64) -> Option<DMatrix<f64>> {
        type Col = nalgebra::SMatrix<f64, N_PARAMS, 3>;
        let mut ne = NormalEquations::new(N_PARAMS);
        let mut a = vec![Col::zeros(); self.poses.len()];
        let mut c = vec![Col::zeros(); self.turns.len()];
        let ok = self.rows(x, |row| {
            ne.add_row(row.r, &row.jac);
            let j = nalgebra::SVector::<f64, N_PARAMS>::from_row_slice(&row.jac);
            for (k, g) in row.by_mean {
                a[k] += j * g.transpose();
            }
            if let Some((t, g)) = row.by_turn {
                c[t] += j * g.transpose();
            }
        });
        if !ok {
            return None;
        }
        let (bread, _) = lm::pseudo_inverse(&ne.finished().jtj, rel_eps)?;
        let mut meat = nalgebra::SMatrix::<f64, N_PARAMS, N_PARAMS>::zeros();
        for (k, ak) in a.iter().enumerate() {
            let var = self.poses[k].var_raw.map(|v| v.max(1.0 / 12.0)) / self.poses[k].n as f64;
            meat += ak * Matrix3::from_diagonal(&var) * ak.transpose();
        }
        for ct in &c {
            meat += ct * ct.transpose() * turn_var;
        }
        let meat = DMatrix::from_column_slice(N_PARAMS, N_PARAMS, meat.as_slice());
        Some(&bread * meat * &bread)
    }
}

impl Problem for MagProblem<'_> {
    fn n_params(&self) -> usize {
        N_PARAMS
    }

    fn evaluate(&self, x: &DVector<f64>, with_jacobian: bool) -> Option<NormalEquations> {
        let mut ne = NormalEquations::new(N_PARAMS);
        let ok = self.rows(x, |row| {
            if with_jacobian {
                ne.add_row(row.r, &row.jac);
            } else {
                ne.add_residual_only(row.r);
            }
        });
        ok.then(|| ne.finished())
    }
}

/// The turns between consecutive used poses of one chain.
fn turns_of(poses: &[MagPose], used: &[usize]) -> Vec<(usize, usize, Matrix3<f64>)> {
    used.windows(2)
        .filter(|w| poses[w[0]].chain == poses[w[1]].chain)
        .map(|w| (w[0], w[1], turn(poses, w[0], w[1])))
        .collect()
}

/// The start: the ellipsoid of the used poses' means, then the rotation that makes the
/// normalised fields agree with the turns and keep one angle to gravity (a homogeneous linear
/// system in the nine entries of the rotation, solved by its smallest singular vector and
/// projected onto the rotations).
pub fn start(poses: &[MagPose], used: &[usize]) -> Option<DVector<f64>> {
    let pts: Vec<_> = used.iter().map(|&k| poses[k].mean_raw).collect();
    let e = ellipsoid::fit(&pts)?;
    let z: Vec<Vector3<f64>> = used
        .iter()
        .map(|&k| e.shape * (poses[k].mean_raw - e.centre))
        .collect();
    let turns = turns_of(poses, used);
    let pos = |k: usize| used.iter().position(|u| *u == k);
    let mut rows: Vec<[f64; 9]> = Vec::new();
    for &(i, j, t) in &turns {
        let (zi, zj) = (z[pos(i)?], z[pos(j)?]);
        for a in 0..3 {
            let mut row = [0.0; 9];
            for s in 0..3 {
                for c in 0..3 {
                    let e = if s == a { zj[c] } else { 0.0 };
                    row[3 * s + c] = e - t[(a, s)] * zi[c];
                }
            }
            rows.push(row);
        }
    }
    for w in used.windows(2) {
        let (ui, uj) = (poses[w[0]].up, poses[w[1]].up);
        let (zi, zj) = (z[pos(w[0])?], z[pos(w[1])?]);
        let mut row = [0.0; 9];
        for s in 0..3 {
            for c in 0..3 {
                row[3 * s + c] = ui[s] * zi[c] - uj[s] * zj[c];
            }
        }
        rows.push(row);
    }
    let mut ata = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for r in &rows {
        let v = nalgebra::SVector::<f64, 9>::from_row_slice(r);
        ata += v * v.transpose();
    }
    let eig = ata.symmetric_eigen();
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let x = Matrix3::from_row_slice(eig.eigenvectors.column(imin).as_slice());
    let x = if x.determinant() < 0.0 { -x } else { x };
    let (rot, _) = polar(&x)?;
    let m = rot * e.shape;
    let sin_dip = used
        .iter()
        .map(|&k| -poses[k].up.dot(&(m * (poses[k].mean_raw - e.centre))))
        .sum::<f64>()
        / used.len() as f64;
    let mut x0 = DVector::zeros(N_PARAMS);
    x0.as_mut_slice()[..3].copy_from_slice(e.centre.as_slice());
    for r in 0..3 {
        for c in 0..3 {
            x0[3 + 3 * r + c] = m[(r, c)];
        }
    }
    x0[12] = sin_dip;
    Some(x0)
}

/// The residuals of every pose under `x` (also the unused ones): norm, dip (both relative to
/// the field) and the turn residuals' norm of each turn.
pub fn residuals(
    poses: &[MagPose],
    x: &DVector<f64>,
    turns: &[(usize, usize)],
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let h: Vec<_> = poses.iter().map(|p| field(x, p)).collect();
    let norm = h.iter().map(|h| h.norm() - 1.0).collect();
    let dip = poses
        .iter()
        .zip(&h)
        .map(|(p, h)| -p.up.dot(h) - x[12])
        .collect();
    let t = turns
        .iter()
        .map(|&(i, j)| (h[j] - turn(poses, i, j) * h[i]).norm())
        .collect();
    (norm, dip, t)
}

/// The relative noise of each pose's mean (its readings' scatter through `M`).
fn sigma_rel(poses: &[MagPose], x: &DVector<f64>) -> Vec<f64> {
    let m = m_of(x);
    let gain = (m.norm_squared() / 3.0).sqrt();
    poses
        .iter()
        .map(|p| {
            let var = p.var_raw.sum() / 3.0;
            // A quantised, nearly noise-free reading still has half a count of uncertainty.
            let s = (var.max(1.0 / 12.0) / p.n as f64).sqrt() * gain;
            s.max(1e-9)
        })
        .collect()
}

/// The gyroscope's error of a turn, rad^2 per axis: what the turns' residuals hold beyond the
/// poses' noise (a unit field turned by an error `e` moves by `e x h`, two thirds of `|e|^2`
/// over three components).
fn turn_var(
    poses: &[MagPose],
    x: &DVector<f64>,
    turns: &[(usize, usize, Matrix3<f64>)],
    sig: &[f64],
) -> f64 {
    if turns.is_empty() {
        return 0.0;
    }
    let pairs: Vec<_> = turns.iter().map(|&(i, j, _)| (i, j)).collect();
    let (_, _, rt) = residuals(poses, x, &pairs);
    let n = turns.len() as f64;
    let observed = rt.iter().map(|r| r * r / 3.0).sum::<f64>() / n;
    let noise = pairs
        .iter()
        .map(|&(i, j)| sig[i].powi(2) + sig[j].powi(2))
        .sum::<f64>()
        / n;
    1.5 * (observed - noise).max(0.0)
}

/// Fit the poses `used` (time order, at least [`ellipsoid::MIN_POINTS`]).
pub fn fit(poses: &[MagPose], used: &[usize], opts: &lm::Options) -> Option<Fit> {
    let mut x = start(poses, used)?;
    let turns = turns_of(poses, used);
    let mut factors = [1.0; 3];
    let mut solve = None;
    let mut sig = sigma_rel(poses, &x);
    // Twice: the second pass weighs each kind of residual by how well the first fitted it.
    for _ in 0..2 {
        let problem = MagProblem {
            poses,
            used,
            turns: &turns,
            sigma_rel: &sig,
            factors,
        };
        let s = lm::solve(&problem, x.clone(), opts);
        if !s.is_usable() {
            return None;
        }
        x = s.x.clone();
        sig = sigma_rel(poses, &x);
        let pairs: Vec<_> = turns.iter().map(|&(i, j, _)| (i, j)).collect();
        let (rn, rd, rt) = residuals(poses, &x, &pairs);
        let rms = |it: &mut dyn Iterator<Item = f64>| {
            let v: Vec<f64> = it.collect();
            (v.iter().map(|r| r * r).sum::<f64>() / v.len().max(1) as f64).sqrt()
        };
        let fit_dof = (used.len() * 2 + 3 * turns.len()) as f64;
        let dof = (fit_dof / (fit_dof - N_PARAMS as f64).max(1.0)).sqrt();
        factors[NORM] = dof * rms(&mut used.iter().map(|&k| rn[k] / sig[k])).max(1e-3);
        factors[DIP] = dof * rms(&mut used.iter().map(|&k| rd[k] / sig[k])).max(1e-3);
        if !turns.is_empty() {
            factors[TURN] = dof
                * rms(&mut turns.iter().zip(&rt).map(|(&(i, j, _), r)| {
                    r / ((sig[i].powi(2) + sig[j].powi(2)).sqrt() * 3f64.sqrt())
                }))
                .max(1e-3);
        }
        solve = Some(s);
    }
    let solve = solve?;
    let problem = MagProblem {
        poses,
        used,
        turns: &turns,
        sigma_rel: &sig,
        factors,
    };
    let cov = problem.covariance(
        &x,
        opts.undetermined_rel_eps,
        turn_var(poses, &x, &turns, &sig),
    )?;
    Some(Fit {
        params: params_of(&x)?,
        x,
        solve,
        cov,
        factors,
        sigma_rel: sig,
        turns: turns.iter().map(|&(i, j, _)| (i, j)).collect(),
    })
}
