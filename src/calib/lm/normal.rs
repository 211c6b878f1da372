//! [`NormalEquations`]: the normal equations of a least-squares problem at one point, which a
//! problem accumulates row by row (so memory does not grow with the residuals) and the solver
//! reads. Shape mismatches never panic: they make the evaluation unusable (a NaN cost).

use nalgebra::{DMatrix, DVector};

/// Normal equations of a linearised least-squares problem at one point.
///
/// # Contract
///
/// * [`add_row`](Self::add_row), [`add_residual_only`](Self::add_residual_only) and
///   [`merge`](Self::merge) keep `jtj` **fully symmetric** at all times: no finishing step is
///   needed before reading it.
/// * The **upper triangle** (diagonal included) is the authoritative half: [`solve`](super::solve) and
///   [`covariance_std_dev`](super::covariance_std_dev) read only it, and [`finish`](Self::finish) mirrors it into the lower
///   one. A problem that fills `jtj` itself may therefore write just the upper triangle; it must
///   then call `finish` before anyone else reads `jtj` directly (`solve` calls it on every
///   evaluation it receives, so the solver itself is safe either way).
/// * Shape mismatches (a Jacobian row of the wrong length, merging equations of different
///   sizes) never panic: they set `cost` to NaN, which makes the evaluation unusable and the
///   solver reject it.
#[derive(Debug, Clone)]
pub struct NormalEquations {
    /// `J^T J` (only meaningful when the Jacobian was requested).
    pub jtj: DMatrix<f64>,
    /// `J^T r`.
    pub jtr: DVector<f64>,
    /// `1/2 * sum r_i^2`.
    pub cost: f64,
    /// Number of scalar residuals added.
    pub n_residuals: usize,
}

impl NormalEquations {
    /// Empty (all-zero) normal equations for `n_params` parameters.
    pub fn new(n_params: usize) -> Self {
        Self {
            jtj: DMatrix::zeros(n_params, n_params),
            jtr: DVector::zeros(n_params),
            cost: 0.0,
            n_residuals: 0,
        }
    }

    /// Number of parameters these equations are for (the length of `jtr`).
    pub fn n_params(&self) -> usize {
        self.jtr.len()
    }

    fn has_consistent_shape(&self) -> bool {
        let n = self.jtr.len();
        self.jtj.nrows() == n && self.jtj.ncols() == n
    }

    /// Add one scalar residual `r` with its Jacobian row `a = dr/dx` (length `n_params`):
    /// `J^T J += a a^T`, `J^T r += a r`, `cost += r^2 / 2`, `n_residuals += 1`.
    ///
    /// Runs in O(n^2) with no allocation; for 1 to 12 parameters the update is specialised to
    /// the size at compile time. A row of the wrong length poisons `cost` with NaN instead of
    /// panicking.
    #[inline]
    pub fn add_row(&mut self, residual: f64, jac_row: &[f64]) {
        self.n_residuals = self.n_residuals.saturating_add(1);
        self.cost += 0.5 * residual * residual;
        if jac_row.len() != self.jtr.len() || !self.has_consistent_shape() {
            self.cost = f64::NAN;
            return;
        }
        let (jtj, jtr) = (self.jtj.as_mut_slice(), self.jtr.as_mut_slice());
        match jac_row.len() {
            1 => rank1_fixed::<1>(jtj, jtr, residual, jac_row),
            2 => rank1_fixed::<2>(jtj, jtr, residual, jac_row),
            3 => rank1_fixed::<3>(jtj, jtr, residual, jac_row),
            4 => rank1_fixed::<4>(jtj, jtr, residual, jac_row),
            5 => rank1_fixed::<5>(jtj, jtr, residual, jac_row),
            6 => rank1_fixed::<6>(jtj, jtr, residual, jac_row),
            7 => rank1_fixed::<7>(jtj, jtr, residual, jac_row),
            8 => rank1_fixed::<8>(jtj, jtr, residual, jac_row),
            9 => rank1_fixed::<9>(jtj, jtr, residual, jac_row),
            10 => rank1_fixed::<10>(jtj, jtr, residual, jac_row),
            11 => rank1_fixed::<11>(jtj, jtr, residual, jac_row),
            12 => rank1_fixed::<12>(jtj, jtr, residual, jac_row),
            _ => rank1_dyn(jtj, jtr, residual, jac_row),
        }
    }

    /// Add one scalar residual without a Jacobian (cost-only evaluations):
    /// `cost += r^2 / 2`, `n_residuals += 1`.
    #[inline]
    pub fn add_residual_only(&mut self, residual: f64) {
        self.n_residuals = self.n_residuals.saturating_add(1);
        self.cost += 0.5 * residual * residual;
    }

    /// The sum of parts evaluated in parallel, added in their order (`None` for no part).
    ///
    /// Always in that order, never as a parallel reduction: rayon's reduction tree follows its
    /// work stealing, so a reduced sum (and the solution) would change in the last digits with
    /// the load of the machine, and a recording calibrated twice could differ.
    pub fn sum_in_order(parts: Vec<NormalEquations>) -> Option<NormalEquations> {
        let mut parts = parts.into_iter();
        let mut total = parts.next()?;
        for p in parts {
            total.merge(&p);
        }
        Some(total)
    }

    /// Add `other` into `self`, e.g. to sum chunks evaluated in parallel
    /// ([`NormalEquations::sum_in_order`]).
    ///
    /// The sum is symmetric when both parts are; if either was filled upper-triangle-only, so
    /// is the sum (see the type-level contract). Equations of different sizes poison `cost` with NaN instead of panicking.
    pub fn merge(&mut self, other: &NormalEquations) {
        self.n_residuals = self.n_residuals.saturating_add(other.n_residuals);
        self.cost += other.cost;
        if !self.has_consistent_shape()
            || !other.has_consistent_shape()
            || self.jtr.len() != other.jtr.len()
        {
            self.cost = f64::NAN;
            return;
        }
        self.jtj += &other.jtj;
        self.jtr += &other.jtr;
    }

    /// Mirror the upper triangle of `jtj` into the lower one, making `jtj` symmetric. Only
    /// needed after writing `jtj` by hand (equations built with `add_row` are already
    /// symmetric). Idempotent; a no-op on a non-square `jtj`.
    pub fn finish(&mut self) {
        let n = self.jtj.nrows();
        if self.jtj.ncols() != n {
            return;
        }
        for j in 0..n {
            for i in (j + 1)..n {
                self.jtj[(i, j)] = self.jtj[(j, i)];
            }
        }
    }

    /// [`finish`](Self::finish) by value, for `problem_eval(..).map(NormalEquations::finished)`.
    pub fn finished(mut self) -> Self {
        self.finish();
        self
    }

    /// Whether the cost, `jtr` and the upper triangle of `jtj` are all finite and the shapes
    /// agree (the lower triangle is not looked at, as it may be stale).
    pub fn is_finite(&self) -> bool {
        if !self.has_consistent_shape() || !self.cost.is_finite() {
            return false;
        }
        let n = self.jtr.len();
        let upper_finite = self
            .jtj
            .as_slice()
            .chunks_exact(n.max(1))
            .enumerate()
            .all(|(j, col)| col[..=j].iter().all(|v| v.is_finite()));
        upper_finite && self.jtr.iter().all(|v| v.is_finite())
    }
}

/// Rank-1 update `jtj += a a^T`, `jtr += a r` for a size known at compile time, so the loops
/// unroll and vectorise: measured 1.5-2x faster than the run-time-sized loop at 9-12 parameters.
/// It updates the whole symmetric matrix because full, equal-length columns vectorise better
/// than the upper triangle alone, which measured no faster despite half the multiplications.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops over arrays unroll better than zip chains
fn rank1_fixed<const N: usize>(jtj: &mut [f64], jtr: &mut [f64], r: f64, row: &[f64]) {
    let (Some(g), Some(a)) = (jtr.first_chunk_mut::<N>(), row.first_chunk::<N>()) else {
        return; // unreachable: add_row dispatches on the checked length
    };
    for i in 0..N {
        g[i] += a[i] * r;
    }
    let (cols, _) = jtj.as_chunks_mut::<N>();
    for (col, &aj) in cols.iter_mut().zip(a) {
        for i in 0..N {
            col[i] += a[i] * aj;
        }
    }
}

/// Run-time-sized fallback of [`rank1_fixed`] (more than 12 parameters).
fn rank1_dyn(jtj: &mut [f64], jtr: &mut [f64], r: f64, row: &[f64]) {
    let n = row.len();
    if n == 0 {
        return; // chunks_exact_mut(0) would panic
    }
    for (g, &a) in jtr.iter_mut().zip(row) {
        *g += a * r;
    }
    for (col, &aj) in jtj.chunks_exact_mut(n).zip(row) {
        for (c, &ai) in col.iter_mut().zip(row) {
            *c += ai * aj;
        }
    }
}
