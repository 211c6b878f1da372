//! Levenberg-Marquardt for small dense least-squares problems (at most a few dozen parameters,
//! any number of residuals), with a report for every solve.
//!
//! Problems accumulate the normal equations themselves ([`NormalEquations::add_row`]), so memory
//! does not grow with the number of residuals.
//!
//! Everything here is pure and synchronous: no I/O, no threads of its own, and no panics on any
//! input. Bad input (non-finite values, mismatched lengths) shows up as a rejected step, an
//! `InvalidStart` / `NumericalFailure` termination or a `None` standard deviation, never as a
//! panic or a NaN that looks like a number.
//!
//! The solver ([`solve`]) damps with Marquardt's diagonal scaling, decides on steps with the gain
//! ratio and Nielsen's damping update, and stops on Ceres-style tolerances (see [`Options`]).
//! Its [`SolveReport`] carries per-parameter standard deviations from the final Jacobian
//! ([`covariance_std_dev`]), with parameters the data cannot determine reported as `None`.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use nalgebra::{Cholesky, DMatrix, DVector, SymmetricEigen};

/// Normal equations of a linearised least-squares problem at one point.
///
/// # Contract
///
/// * [`add_row`](Self::add_row), [`add_residual_only`](Self::add_residual_only) and
///   [`merge`](Self::merge) keep `jtj` **fully symmetric** at all times: no finishing step is
///   needed before reading it.
/// * The **upper triangle** (diagonal included) is the authoritative half: [`solve`] and
///   [`covariance_std_dev`] read only it, and [`finish`](Self::finish) mirrors it into the lower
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

/// A least-squares problem `min 1/2 sum r_i(x)^2`.
pub trait Problem: Sync {
    fn n_params(&self) -> usize;
    /// Evaluate the residuals at `x` (and, when `with_jacobian`, their Jacobian) into normal
    /// equations. Returns `None` when the model cannot be evaluated at `x` (non-finite values).
    fn evaluate(&self, x: &DVector<f64>, with_jacobian: bool) -> Option<NormalEquations>;
}

/// Solver settings. Build with `Options { max_iter: 20, ..Options::default() }`.
///
/// Tolerances follow Ceres Solver's definitions and defaults. Non-finite or negative tolerances
/// simply never trigger.
#[derive(Debug, Clone)]
pub struct Options {
    /// Maximum number of iterations; every trial step counts, accepted or not, so this also
    /// bounds the number of evaluations (at most `2 * max_iter + 1`).
    pub max_iter: usize,
    /// Function tolerance (Ceres `function_tolerance`): stop when a step changes the cost by at
    /// most `ftol * cost` (relative cost change).
    pub ftol: f64,
    /// Parameter tolerance (Ceres `parameter_tolerance`): stop when the step satisfies
    /// `|dx| <= xtol * (|x| + xtol)` (Euclidean norms).
    pub xtol: f64,
    /// Gradient tolerance (Ceres `gradient_tolerance`): stop when `max_i |(J^T r)_i| <= gtol`.
    /// Absolute, so it depends on the units of the residuals and parameters.
    pub gtol: f64,
    /// Initial damping `lambda`, relative to the Marquardt scaling `diag(J^T J)`; small values
    /// start close to Gauss-Newton. Non-positive or non-finite values fall back to the default.
    pub initial_lambda: f64,
    /// Eigenvalues of the unit-diagonal-scaled `J^T J` below `undetermined_rel_eps * max` mark
    /// undetermined directions (see [`covariance_std_dev`]).
    pub undetermined_rel_eps: f64,
    /// Cooperative cancellation: when the flag reads `true` before an iteration, the solve stops
    /// with [`Termination::Cancelled`] and reports the best point so far.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            max_iter: 100,
            ftol: 1e-6,
            xtol: 1e-8,
            gtol: 1e-10,
            initial_lambda: 1e-4,
            undetermined_rel_eps: 1e-10,
            cancel: None,
        }
    }
}

/// Why a solve stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Termination {
    /// Relative cost change of a step fell below [`Options::ftol`].
    FunctionTolerance,
    /// Step length fell below [`Options::xtol`] relative to `|x|`.
    ParameterTolerance,
    /// Max-norm of the gradient `J^T r` fell below [`Options::gtol`].
    GradientTolerance,
    /// [`Options::max_iter`] iterations used without meeting a tolerance.
    MaxIterations,
    /// The cancel flag was set.
    Cancelled,
    /// `x0` had the wrong length, was non-finite, or could not be evaluated.
    InvalidStart,
    /// The damping grew beyond any useful value (steps kept failing to factorise or evaluate).
    NumericalFailure,
}

impl Termination {
    /// Stable snake_case name, e.g. for logs and JSON reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Termination::FunctionTolerance => "function_tolerance",
            Termination::ParameterTolerance => "parameter_tolerance",
            Termination::GradientTolerance => "gradient_tolerance",
            Termination::MaxIterations => "max_iterations",
            Termination::Cancelled => "cancelled",
            Termination::InvalidStart => "invalid_start",
            Termination::NumericalFailure => "numerical_failure",
        }
    }

    /// True for the three tolerance terminations.
    pub fn is_convergence(&self) -> bool {
        matches!(
            self,
            Termination::FunctionTolerance
                | Termination::ParameterTolerance
                | Termination::GradientTolerance
        )
    }
}

impl fmt::Display for Termination {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Outcome of [`solve`].
///
/// Except for `InvalidStart`, `x` is always a point the problem evaluated successfully (finite
/// cost and Jacobian), `final_cost` is its cost, and `n_residuals`, `std_dev` and
/// `condition_number` come from the Jacobian at `x` — also for non-converged terminations,
/// where they describe the last accepted point rather than an optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveReport {
    /// Final parameters (`x0` for `InvalidStart`).
    pub x: DVector<f64>,
    pub termination: Termination,
    /// Trial steps taken (accepted or rejected).
    pub iterations: usize,
    /// Cost at `x0` (NaN if it could not be evaluated).
    pub initial_cost: f64,
    /// Cost at `x`.
    pub final_cost: f64,
    /// Residual count of the final evaluation.
    pub n_residuals: usize,
    /// Standard deviation of each parameter; `None` when undetermined or when there are no
    /// more residuals than parameters. Never NaN or infinite.
    pub std_dev: Vec<Option<f64>>,
    /// Condition number of the unit-diagonal-scaled `J^T J` at `x` (`f64::INFINITY` if singular).
    pub condition_number: f64,
    /// Calls to [`Problem::evaluate`].
    pub evaluations: usize,
}

impl SolveReport {
    /// True only for the tolerance terminations.
    pub fn converged(&self) -> bool {
        self.termination.is_convergence()
    }

    /// Converged with a finite cost and finite parameters: safe to use as a result.
    pub fn is_usable(&self) -> bool {
        self.converged() && self.final_cost.is_finite() && self.x.iter().all(|v| v.is_finite())
    }
}

/// Damping bounds, relative to the Marquardt scaling (Ceres' trust-region radius bounds
/// 1e16 and 1e-32, inverted). Below the lower bound damping no longer matters; the upper bound
/// is only reached when steps keep failing to factorise or evaluate.
const MIN_LAMBDA: f64 = 1e-16;
const MAX_LAMBDA: f64 = 1e32;
/// Steps whose actual reduction is below this fraction of the predicted one are rejected
/// (Ceres' `min_relative_decrease`).
const MIN_GAIN_RATIO: f64 = 1e-3;
/// Floor for the Marquardt scaling, relative to the largest diagonal entry: keeps parameters
/// with (near-)zero curvature damped without flattening genuinely small but valid curvatures
/// (scale vs. bias parameters easily differ by 1e9 in `diag(J^T J)`).
const DIAG_FLOOR_REL: f64 = 1e-12;
/// Eigenvector components above this magnitude tie a parameter to an undetermined direction.
const UNDETERMINED_COMPONENT: f64 = 1e-3;

/// Accept only evaluations the solver can trust: right shape, finite cost (and, with the
/// Jacobian, finite `J^T J` and `J^T r`).
fn checked(ne: Option<NormalEquations>, n: usize, with_jacobian: bool) -> Option<NormalEquations> {
    let ne = ne?;
    if with_jacobian {
        if ne.jtr.len() != n || !ne.is_finite() {
            return None;
        }
        Some(ne.finished())
    } else if ne.cost.is_finite() {
        Some(ne)
    } else {
        None
    }
}

/// Solve `(J^T J + lambda * D) h = -J^T r` with `D` the floored diagonal of `J^T J`.
/// Returns the step and `D`, or `None` when the damped matrix is not numerically positive
/// definite or the step is not finite.
fn damped_step(ne: &NormalEquations, lambda: f64) -> Option<(DVector<f64>, DVector<f64>)> {
    let diag = ne.jtj.diagonal();
    let max_diag = diag.iter().fold(0.0_f64, |m, &v| m.max(v));
    let floor = if max_diag > 0.0 {
        (max_diag * DIAG_FLOOR_REL).max(f64::MIN_POSITIVE)
    } else {
        1.0
    };
    let d = diag.map(|v| v.max(floor));
    let mut a = ne.jtj.clone();
    for (i, &di) in d.iter().enumerate() {
        a[(i, i)] += lambda * di;
    }
    let h = Cholesky::new(a)?.solve(&(-&ne.jtr));
    h.iter().all(|v| v.is_finite()).then_some((h, d))
}

/// Minimise `1/2 sum r_i(x)^2` from `x0` with Levenberg-Marquardt.
///
/// Each iteration solves the Marquardt-damped normal equations by Cholesky (a failed
/// factorisation raises the damping), evaluates the trial point cost-only, and accepts it when
/// the gain ratio (actual / predicted reduction) exceeds 1e-3; the Jacobian is then evaluated at
/// the new point. Damping follows Nielsen: `lambda *= max(1/3, 1 - (2 rho - 1)^3)` on accept,
/// `lambda *= nu, nu *= 2` on reject. Evaluations that return `None` or non-finite values are
/// rejections, never accepted. See [`Options`] for the stopping rules and [`SolveReport`] for
/// what is reported.
pub fn solve<P: Problem>(problem: &P, x0: DVector<f64>, opts: &Options) -> SolveReport {
    let n = problem.n_params();
    let invalid_start = |x0: DVector<f64>, summary: Option<(f64, usize)>, evaluations| {
        let (cost, n_residuals) = summary.unwrap_or((f64::NAN, 0));
        SolveReport {
            x: x0,
            termination: Termination::InvalidStart,
            iterations: 0,
            initial_cost: cost,
            final_cost: cost,
            n_residuals,
            std_dev: vec![None; n],
            condition_number: f64::INFINITY,
            evaluations,
        }
    };
    // Evaluating a wrong-length x could panic inside the problem; don't hand it over.
    if x0.len() != n || !x0.iter().all(|v| v.is_finite()) {
        return invalid_start(x0, None, 0);
    }
    let first = problem.evaluate(&x0, true);
    let evaluations_at_start = 1;
    let first_summary = first.as_ref().map(|ne| (ne.cost, ne.n_residuals));
    let Some(mut cur) = checked(first, n, true) else {
        return invalid_start(x0, first_summary, evaluations_at_start);
    };
    let mut evaluations = evaluations_at_start;
    let initial_cost = cur.cost;
    let mut x = x0;
    let mut lambda = if opts.initial_lambda.is_finite() && opts.initial_lambda > 0.0 {
        opts.initial_lambda.clamp(MIN_LAMBDA, MAX_LAMBDA)
    } else {
        Options::default().initial_lambda
    };
    let mut nu = 2.0_f64;
    let mut iterations = 0;

    // Returns false when the damping has run away, i.e. the solve must give up.
    let reject = |lambda: &mut f64, nu: &mut f64| {
        *lambda *= *nu;
        *nu *= 2.0;
        *lambda <= MAX_LAMBDA
    };

    let termination = loop {
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            break Termination::Cancelled;
        }
        let grad_max = cur.jtr.iter().fold(0.0_f64, |m, &g| m.max(g.abs()));
        if grad_max <= opts.gtol {
            break Termination::GradientTolerance;
        }
        if iterations >= opts.max_iter {
            break Termination::MaxIterations;
        }
        iterations += 1;

        let Some((h, d)) = damped_step(&cur, lambda) else {
            if reject(&mut lambda, &mut nu) {
                continue;
            }
            break Termination::NumericalFailure;
        };
        if h.norm() <= opts.xtol * (x.norm() + opts.xtol) {
            break Termination::ParameterTolerance;
        }
        let x_new = &x + &h;
        let trial_cost = if x_new.iter().all(|v| v.is_finite()) {
            evaluations += 1;
            checked(problem.evaluate(&x_new, false), n, false).map(|ne| ne.cost)
        } else {
            None
        };
        let Some(trial_cost) = trial_cost else {
            if reject(&mut lambda, &mut nu) {
                continue;
            }
            break Termination::NumericalFailure;
        };

        // L(0) - L(h) of the linear model, simplified with (J^T J + lambda D) h = -g.
        let predicted = 0.5 * h.dot(&(lambda * d.component_mul(&h) - &cur.jtr));
        let actual = cur.cost - trial_cost;
        let rho = actual / predicted;
        let function_converged = actual.abs() <= opts.ftol * cur.cost;
        let good_step = predicted > 0.0 && rho > MIN_GAIN_RATIO;
        let mut accepted = false;
        if actual > 0.0 && (good_step || function_converged) {
            evaluations += 1;
            // A point whose Jacobian cannot be evaluated is unusable even if its cost was fine.
            if let Some(ne) = checked(problem.evaluate(&x_new, true), n, true) {
                x = x_new;
                cur = ne;
                let factor = if rho.is_finite() {
                    (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0)
                } else {
                    1.0
                };
                lambda = (lambda * factor).clamp(MIN_LAMBDA, MAX_LAMBDA);
                nu = 2.0;
                accepted = true;
            }
        }
        if accepted || (function_converged && actual <= 0.0) {
            if function_converged {
                break Termination::FunctionTolerance;
            }
        } else if !reject(&mut lambda, &mut nu) {
            break Termination::NumericalFailure;
        }
    };

    let m = cur.n_residuals;
    let sigma2 = if m > n {
        2.0 * cur.cost / (m - n) as f64
    } else {
        f64::NAN
    };
    let (std_dev, condition_number) =
        covariance_std_dev(&cur.jtj, sigma2, opts.undetermined_rel_eps);
    SolveReport {
        x,
        termination,
        iterations,
        initial_cost,
        final_cost: cur.cost,
        n_residuals: m,
        std_dev,
        condition_number,
        evaluations,
    }
}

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
/// undetermined. It is the "bread" of a sandwich covariance ([`super::uncertainty`]).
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    /// splitmix64: tiny, seedable, good enough for test data.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.uniform()
        }
        /// Standard normal (Box-Muller).
        fn normal(&mut self) -> f64 {
            let u1 = 1.0 - self.uniform(); // (0, 1], keeps ln finite
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
        }
    }

    /// Residuals with Jacobian rows, as returned by a test model.
    type Rows = Vec<(f64, Vec<f64>)>;

    /// Problem from a closure returning `(r_i, dr_i/dx)` for every residual.
    struct FnProblem<F> {
        n: usize,
        f: F,
    }

    impl<F: Fn(&DVector<f64>) -> Option<Rows> + Sync> Problem for FnProblem<F> {
        fn n_params(&self) -> usize {
            self.n
        }
        fn evaluate(&self, x: &DVector<f64>, with_jacobian: bool) -> Option<NormalEquations> {
            let mut ne = NormalEquations::new(self.n);
            for (r, row) in (self.f)(x)? {
                if with_jacobian {
                    ne.add_row(r, &row);
                } else {
                    ne.add_residual_only(r);
                }
            }
            Some(ne)
        }
    }

    fn rosenbrock_rows(x: &DVector<f64>) -> Option<Rows> {
        Some(vec![
            (10.0 * (x[1] - x[0] * x[0]), vec![-20.0 * x[0], 10.0]),
            (1.0 - x[0], vec![-1.0, 0.0]),
        ])
    }

    fn rosenbrock() -> impl Problem {
        FnProblem {
            n: 2,
            f: rosenbrock_rows,
        }
    }

    fn assert_no_nan(report: &SolveReport) {
        assert!(report.std_dev.iter().flatten().all(|s| s.is_finite()));
        assert!(!report.condition_number.is_nan());
    }

    #[test]
    fn linear_least_squares_matches_closed_form() {
        let mut rng = Rng(1);
        let (m, n) = (100, 3);
        let x_true = [1.5, -2.0, 0.3];
        let a = DMatrix::from_fn(m, n, |_, _| rng.range(-1.0, 1.0));
        let b = DVector::from_fn(m, |i, _| {
            (0..n).map(|j| a[(i, j)] * x_true[j]).sum::<f64>() + 1e-3 * rng.normal()
        });
        let (a2, b2) = (a.clone(), b.clone());
        let problem = FnProblem {
            n,
            f: move |x: &DVector<f64>| {
                let r = &a2 * x - &b2;
                Some(
                    (0..m)
                        .map(|i| (r[i], a2.row(i).iter().copied().collect()))
                        .collect(),
                )
            },
        };
        let opts = Options::default();
        let report = solve(&problem, DVector::zeros(n), &opts);

        let x_star = a.clone().svd(true, true).solve(&b, 1e-14).unwrap();
        let cost_star = 0.5 * (&a * &x_star - &b).norm_squared();
        let ata = a.transpose() * &a;
        let mu_min = ata.symmetric_eigenvalues().min();
        // Error bound implied by whichever stopping rule fired; the ftol one is the loosest.
        // ftol: the last step changed the cost by <= ftol * cost, and on a linear problem an LM
        // step removes a fraction >= 1 - (lambda / (lambda + 1))^2 ~ 1 of the excess cost, so the
        // excess left is <= ~ftol * cost* (2x margin); excess = e^T A^T A e / 2 >= mu_min |e|^2 / 2.
        // xtol: the step not taken (~ the remaining error) was <= xtol * (|x| + xtol) (2x margin).
        // gtol: |e| <= |A^T A e| / mu_min <= sqrt(n) * gtol / mu_min.
        let excess_bound = 2.0 * opts.ftol * cost_star;
        let err_bound = (2.0 * excess_bound / mu_min)
            .sqrt()
            .max(2.0 * opts.xtol * (x_star.norm() + opts.xtol))
            .max((n as f64).sqrt() * opts.gtol / mu_min);
        assert!(report.converged(), "{report:?}");
        assert!(report.is_usable());
        // LM with lambda <= 1e-4 shrinks the error >= 1e4x per step: a handful suffices.
        assert!(report.iterations <= 5, "{} iterations", report.iterations);
        assert!(report.final_cost - cost_star <= excess_bound);
        let err = (&report.x - &x_star).norm();
        assert!(err <= err_bound, "error {err:e} > bound {err_bound:e}");

        // The bound is tight enough to tell: a single step (lambda = 1e-4) is not enough.
        let one_step = solve(
            &problem,
            DVector::zeros(n),
            &Options {
                max_iter: 1,
                ..Options::default()
            },
        );
        assert!((&one_step.x - &x_star).norm() > 10.0 * err_bound);

        // Covariance is exactly sigma^2 (A^T A)^-1 for a linear model.
        assert_eq!(report.n_residuals, m);
        let sigma2 = 2.0 * cost_star / (m - n) as f64;
        let cov = ata.try_inverse().unwrap() * sigma2;
        for (i, sd) in report.std_dev.iter().enumerate() {
            let expected = cov[(i, i)].sqrt();
            let sd = sd.expect("determined");
            assert!(
                (sd - expected).abs() <= 1e-6 * expected,
                "{sd} vs {expected}"
            );
        }
        assert!(report.condition_number.is_finite() && report.condition_number >= 1.0);
    }

    #[test]
    fn rosenbrock_converges_to_minimum() {
        let report = solve(
            &rosenbrock(),
            DVector::from_vec(vec![-1.2, 1.0]),
            &Options::default(),
        );
        assert!(report.is_usable(), "{report:?}");
        assert!((report.x[0] - 1.0).abs() < 1e-6, "{:?}", report.x);
        assert!((report.x[1] - 1.0).abs() < 1e-6, "{:?}", report.x);
        assert!(report.final_cost < 1e-12);
        assert!((report.initial_cost - 0.5 * (4.4f64.powi(2) + 2.2f64.powi(2))).abs() < 1e-12);
        assert!(report.evaluations <= 2 * report.iterations + 1);
    }

    const EXP_A: f64 = 2.5;
    const EXP_B: f64 = -1.3;
    const EXP_SIGMA: f64 = 0.05;
    const EXP_M: usize = 40;

    fn exp_fit(seed: u64) -> SolveReport {
        let mut rng = Rng(seed);
        let t: Vec<f64> = (0..EXP_M)
            .map(|i| 2.0 * i as f64 / (EXP_M - 1) as f64)
            .collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| EXP_A * (EXP_B * t).exp() + EXP_SIGMA * rng.normal())
            .collect();
        let problem = FnProblem {
            n: 2,
            f: move |x: &DVector<f64>| {
                let rows = t
                    .iter()
                    .zip(&y)
                    .map(|(&t, &y)| {
                        let e = (x[1] * t).exp();
                        (x[0] * e - y, vec![e, x[0] * t * e])
                    })
                    .collect();
                Some(rows)
            },
        };
        solve(
            &problem,
            DVector::from_vec(vec![1.0, 0.0]),
            &Options::default(),
        )
    }

    #[test]
    fn exponential_fit_std_dev_matches_monte_carlo() {
        let truth = [EXP_A, EXP_B];
        let single = exp_fit(12345);
        assert!(single.is_usable(), "{single:?}");
        for (k, &p) in truth.iter().enumerate() {
            let sd = single.std_dev[k].expect("determined parameter");
            assert!(
                (single.x[k] - p).abs() <= 4.0 * sd,
                "param {k}: {} vs {p}, sd {sd}",
                single.x[k]
            );
        }

        let runs = 400;
        let mut est = [Vec::new(), Vec::new()];
        let mut reported = [0.0; 2];
        let mut within_1sd = [0usize; 2];
        for seed in 0..runs {
            let r = exp_fit(1000 + seed);
            assert!(r.is_usable(), "seed {seed}: {r:?}");
            for k in 0..2 {
                let sd = r.std_dev[k].expect("determined parameter");
                est[k].push(r.x[k]);
                reported[k] += sd / runs as f64;
                if (r.x[k] - truth[k]).abs() <= sd {
                    within_1sd[k] += 1;
                }
            }
        }
        for k in 0..2 {
            let mean = est[k].iter().sum::<f64>() / runs as f64;
            let var = est[k].iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (runs - 1) as f64;
            let empirical = var.sqrt();
            // 400 runs estimate a std dev to ~3.5 % (1/sqrt(2N)); 30 % is the spec'd tolerance.
            let ratio = reported[k] / empirical;
            assert!(
                (0.7..=1.3).contains(&ratio),
                "param {k}: reported {} vs empirical {empirical}",
                reported[k]
            );
            // Per-fit coverage of +-1 sd should be ~68 %; binomial sd at N=400 is ~2.3 %.
            let coverage = within_1sd[k] as f64 / runs as f64;
            assert!(
                (0.58..=0.78).contains(&coverage),
                "param {k}: coverage {coverage}"
            );
        }
    }

    #[test]
    fn unobservable_parameters_are_none_not_nan() {
        let mut rng = Rng(7);
        let m = 100;
        let t: Vec<f64> = (0..m).map(|_| rng.range(-1.0, 1.0)).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 3.0 * t + 0.5 + 0.01 * rng.normal())
            .collect();
        let (t2, y2) = (t.clone(), y.clone());
        // Only x0 + x1 enters the model; x2 is an ordinary offset.
        let problem = FnProblem {
            n: 3,
            f: move |x: &DVector<f64>| {
                Some(
                    t2.iter()
                        .zip(&y2)
                        .map(|(&t, &y)| ((x[0] + x[1]) * t + x[2] - y, vec![t, t, 1.0]))
                        .collect(),
                )
            },
        };
        let report = solve(&problem, DVector::zeros(3), &Options::default());
        assert!(report.is_usable(), "{report:?}");
        assert_eq!(report.std_dev[0], None);
        assert_eq!(report.std_dev[1], None);
        let sd2 = report.std_dev[2].expect("offset is determined");
        assert!(sd2.is_finite() && sd2 > 0.0);
        assert!(
            report.condition_number > 1e10,
            "{}",
            report.condition_number
        );
        assert_no_nan(&report);

        // The determined combination matches a plain 2-parameter fit.
        let fit2 = FnProblem {
            n: 2,
            f: move |x: &DVector<f64>| {
                Some(
                    t.iter()
                        .zip(&y)
                        .map(|(&t, &y)| (x[0] * t + x[1] - y, vec![t, 1.0]))
                        .collect(),
                )
            },
        };
        let r2 = solve(&fit2, DVector::zeros(2), &Options::default());
        assert!(r2.is_usable());
        assert!((report.x[0] + report.x[1] - r2.x[0]).abs() < 1e-6);
        assert!((report.x[2] - r2.x[1]).abs() < 1e-6);
        // Same Jacobian column space, so the std devs differ only through sigma^2's degrees of
        // freedom: m - n_params = 97 here versus 98 for the 2-parameter fit.
        let expected = r2.std_dev[1].unwrap() * (98.0f64 / 97.0).sqrt();
        assert!((sd2 - expected).abs() < 1e-6 * sd2, "{sd2} vs {expected}");
    }

    /// Minimum of the unconstrained model at (2, 1), but only x0 <= 1.5 evaluates.
    fn walled_problem(kind: u8) -> impl Problem {
        FnProblem {
            n: 2,
            f: move |x: &DVector<f64>| {
                let rows = vec![(x[0] - 2.0, vec![1.0, 0.0]), (x[1] - 1.0, vec![0.0, 1.0])];
                if x[0] <= 1.5 {
                    return Some(rows);
                }
                match kind {
                    0 => None,
                    1 => Some(vec![(f64::NAN, vec![1.0, 0.0])]),
                    // Finite (even lower) cost but a broken Jacobian.
                    _ => Some(vec![(0.0, vec![f64::INFINITY, 0.0])]),
                }
            },
        }
    }

    #[test]
    fn invalid_region_is_never_returned() {
        for kind in 0..3 {
            let problem = walled_problem(kind);
            let report = solve(&problem, DVector::zeros(2), &Options::default());
            assert!(report.x[0] <= 1.5, "kind {kind}: {report:?}");
            assert!(report.final_cost.is_finite(), "kind {kind}: {report:?}");
            // The reported cost belongs to the reported point.
            let check = problem.evaluate(&report.x, false).unwrap();
            assert_eq!(check.cost, report.final_cost, "kind {kind}");
            assert!(report.final_cost < 0.2, "kind {kind}: made no progress");
            assert!(!report.converged() || report.is_usable());
            assert_no_nan(&report);
        }
    }

    #[test]
    fn invalid_start() {
        let problem = walled_problem(0);
        let report = solve(
            &problem,
            DVector::from_vec(vec![3.0, 0.0]),
            &Options::default(),
        );
        assert_eq!(report.termination, Termination::InvalidStart);
        assert!(!report.converged() && !report.is_usable());
        assert_eq!(report.evaluations, 1);
        assert_eq!(report.x, DVector::from_vec(vec![3.0, 0.0]));
        assert_eq!(report.std_dev, vec![None, None]);

        let nan_cost = walled_problem(1);
        let report = solve(
            &nan_cost,
            DVector::from_vec(vec![3.0, 0.0]),
            &Options::default(),
        );
        assert_eq!(report.termination, Termination::InvalidStart);

        // Wrong length or non-finite x0 is refused without calling the problem.
        for x0 in [DVector::zeros(3), DVector::from_vec(vec![f64::NAN, 0.0])] {
            let report = solve(&problem, x0, &Options::default());
            assert_eq!(report.termination, Termination::InvalidStart);
            assert_eq!(report.evaluations, 0);
        }
    }

    #[test]
    fn max_iterations() {
        let opts = Options {
            max_iter: 1,
            ..Options::default()
        };
        let report = solve(&rosenbrock(), DVector::from_vec(vec![-1.2, 1.0]), &opts);
        assert_eq!(report.termination, Termination::MaxIterations);
        assert_eq!(report.iterations, 1);
        assert!(!report.converged() && !report.is_usable());
        assert!(report.final_cost <= report.initial_cost);
    }

    #[test]
    fn cancelled_before_start_and_mid_solve() {
        let flag = Arc::new(AtomicBool::new(true));
        let opts = Options {
            cancel: Some(flag.clone()),
            ..Options::default()
        };
        let x0 = DVector::from_vec(vec![-1.2, 1.0]);
        let report = solve(&rosenbrock(), x0.clone(), &opts);
        assert_eq!(report.termination, Termination::Cancelled);
        assert_eq!(report.iterations, 0);
        assert_eq!(report.x, x0);
        assert!(!report.converged());

        // A problem that raises the flag on its 10th evaluation, after some accepted steps.
        flag.store(false, Ordering::Relaxed);
        let calls = AtomicUsize::new(0);
        let raiser = flag.clone();
        let problem = FnProblem {
            n: 2,
            f: move |x: &DVector<f64>| {
                if calls.fetch_add(1, Ordering::Relaxed) == 9 {
                    raiser.store(true, Ordering::Relaxed);
                }
                rosenbrock_rows(x)
            },
        };
        let report = solve(&problem, x0, &opts);
        assert_eq!(report.termination, Termination::Cancelled);
        assert!(report.iterations >= 1 && report.iterations < 10);
        assert!(report.final_cost < report.initial_cost);
    }

    fn random_rows(rng: &mut Rng, count: usize, n: usize) -> Vec<(f64, Vec<f64>)> {
        (0..count)
            .map(|_| {
                let row = (0..n)
                    .map(|_| {
                        // Some exact zeros to exercise the sparse-row shortcut.
                        if rng.uniform() < 0.2 {
                            0.0
                        } else {
                            rng.range(-3.0, 3.0)
                        }
                    })
                    .collect();
                (rng.normal(), row)
            })
            .collect()
    }

    #[test]
    fn merge_equals_single_accumulation_and_dense_product() {
        let mut rng = Rng(42);
        let n = 5;
        let rows = random_rows(&mut rng, 200, n);
        let extra = [0.7, -1.1];

        let mut all = NormalEquations::new(n);
        for (r, row) in &rows {
            all.add_row(*r, row);
        }
        for &r in &extra {
            all.add_residual_only(r);
        }

        let mut first = NormalEquations::new(n);
        let mut second = NormalEquations::new(n);
        for (r, row) in &rows[..77] {
            first.add_row(*r, row);
        }
        for (r, row) in &rows[77..] {
            second.add_row(*r, row);
        }
        for &r in &extra {
            second.add_residual_only(r);
        }
        first.merge(&second);

        let jac = DMatrix::from_fn(rows.len(), n, |i, j| rows[i].1[j]);
        let res = DVector::from_fn(rows.len(), |i, _| rows[i].0);
        let dense_jtj = jac.transpose() * &jac;
        let dense_jtr = jac.transpose() * &res;
        let dense_cost = 0.5 * (res.norm_squared() + extra.iter().map(|r| r * r).sum::<f64>());

        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()));
        for ne in [&all, &first] {
            assert_eq!(ne.n_residuals, 202);
            assert!(close(ne.cost, dense_cost));
            for i in 0..n {
                assert!(close(ne.jtr[i], dense_jtr[i]));
                for j in 0..n {
                    assert!(close(ne.jtj[(i, j)], dense_jtj[(i, j)]), "({i},{j})");
                }
            }
        }
        for i in 0..n {
            assert!(close(all.jtr[i], first.jtr[i]));
            for j in 0..n {
                assert!(close(all.jtj[(i, j)], first.jtj[(i, j)]));
            }
        }
        assert!(all.is_finite());
    }

    #[test]
    fn add_row_is_exact_for_every_size() {
        // Covers each compile-time specialisation (1..=12) and the run-time fallback.
        let mut rng = Rng(3);
        for n in 1..=14 {
            let rows = random_rows(&mut rng, 30, n);
            let mut ne = NormalEquations::new(n);
            for (r, row) in &rows {
                ne.add_row(*r, row);
            }
            let jac = DMatrix::from_fn(rows.len(), n, |i, j| rows[i].1[j]);
            let res = DVector::from_fn(rows.len(), |i, _| rows[i].0);
            let dense_jtj = jac.transpose() * &jac;
            let dense_jtr = jac.transpose() * &res;
            // Symmetric without finish(): the lower triangle is checked too.
            for i in 0..n {
                assert!((ne.jtr[i] - dense_jtr[i]).abs() <= 1e-12 * (1.0 + dense_jtr[i].abs()));
                for j in 0..n {
                    let d = dense_jtj[(i, j)];
                    assert!(
                        (ne.jtj[(i, j)] - d).abs() <= 1e-12 * (1.0 + d.abs()),
                        "n={n} ({i},{j})"
                    );
                }
            }
            assert_eq!(ne.n_residuals, 30);
        }
    }

    #[test]
    fn finish_mirrors_a_hand_filled_upper_triangle() {
        let mut ne = NormalEquations::new(3);
        ne.jtj = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 2.0, 0.0, 5.0, 3.0, 0.0, 0.0, 6.0]);
        ne.finish();
        assert_eq!(ne.jtj, ne.jtj.transpose());
        assert_eq!(ne.jtj[(2, 0)], 2.0);
        let once = ne.jtj.clone();
        assert_eq!(ne.finished().jtj, once);
    }

    #[test]
    fn shape_mismatches_poison_instead_of_panicking() {
        let mut ne = NormalEquations::new(3);
        ne.add_row(1.0, &[1.0, 2.0]);
        assert!(ne.cost.is_nan() && !ne.is_finite());

        let mut a = NormalEquations::new(3);
        a.merge(&NormalEquations::new(2));
        assert!(a.cost.is_nan());

        // A problem producing such rows is treated as not evaluable.
        let bad = FnProblem {
            n: 2,
            f: |_: &DVector<f64>| Some(vec![(1.0, vec![1.0])]),
        };
        let report = solve(&bad, DVector::zeros(2), &Options::default());
        assert_eq!(report.termination, Termination::InvalidStart);

        // Degenerate but legal: no parameters at all, even with tolerances that never fire.
        let empty = FnProblem {
            n: 0,
            f: |_: &DVector<f64>| Some(vec![(1.0, vec![])]),
        };
        let report = solve(&empty, DVector::zeros(0), &Options::default());
        assert_eq!(report.termination, Termination::GradientTolerance);
        assert_eq!(report.final_cost, 0.5);
        let never = Options {
            ftol: f64::NAN,
            xtol: f64::NAN,
            gtol: -1.0,
            max_iter: 3,
            ..Options::default()
        };
        let report = solve(&empty, DVector::zeros(0), &never);
        assert_eq!(report.termination, Termination::MaxIterations);
        assert!(report.std_dev.is_empty());
    }

    #[test]
    fn covariance_uses_jacobi_scaling() {
        // Diagonal J^T J with entries 1e18 apart: perfectly conditioned after scaling.
        let jtj = DMatrix::from_diagonal(&DVector::from_vec(vec![4e-6, 1.0, 2.5e12]));
        let (sd, cond) = covariance_std_dev(&jtj, 2.0, 1e-10);
        assert!((cond - 1.0).abs() < 1e-12, "{cond}");
        let expect = [
            (2.0 / 4e-6f64).sqrt(),
            2f64.sqrt(),
            (2.0 / 2.5e12f64).sqrt(),
        ];
        for (s, e) in sd.iter().zip(expect) {
            let s = s.expect("determined");
            assert!((s - e).abs() <= 1e-12 * e, "{s} vs {e}");
        }

        // Correlated 2x2 with known inverse, upper triangle only (lower left stale at 0).
        let jtj = DMatrix::from_row_slice(2, 2, &[4.0, 2.0, 0.0, 3.0]);
        let (sd, cond) = covariance_std_dev(&jtj, 1.0, 1e-10);
        // inverse of [[4,2],[2,3]] = [[3,-2],[-2,4]] / 8
        assert!((sd[0].unwrap() - (3.0f64 / 8.0).sqrt()).abs() < 1e-12);
        assert!((sd[1].unwrap() - (4.0f64 / 8.0).sqrt()).abs() < 1e-12);
        let r = 2.0 / 12f64.sqrt(); // scaled matrix [[1,r],[r,1]]
        assert!((cond - (1.0 + r) / (1.0 - r)).abs() < 1e-9);

        // Zero column, non-finite input, bad sigma2, empty and non-square: never NaN.
        let jtj = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 0.0]));
        let (sd, cond) = covariance_std_dev(&jtj, 1.0, 1e-10);
        assert_eq!(sd[1], None);
        assert!(sd[0].is_some());
        assert_eq!(cond, f64::INFINITY);
        let mut nan = DMatrix::identity(2, 2);
        nan[(0, 1)] = f64::NAN;
        assert_eq!(
            covariance_std_dev(&nan, 1.0, 1e-10),
            (vec![None, None], f64::INFINITY)
        );
        let (sd, cond) = covariance_std_dev(&DMatrix::identity(2, 2), f64::NAN, 1e-10);
        assert_eq!((sd, cond), (vec![None, None], 1.0));
        assert_eq!(
            covariance_std_dev(&DMatrix::zeros(0, 0), 1.0, 1e-10),
            (vec![], 1.0)
        );
        assert_eq!(
            covariance_std_dev(&DMatrix::zeros(2, 3), 1.0, 1e-10).1,
            f64::INFINITY
        );
    }

    #[test]
    fn too_few_residuals_gives_no_std_dev() {
        // Two residuals, two parameters: fits exactly, sigma^2 undefined.
        let problem = FnProblem {
            n: 2,
            f: |x: &DVector<f64>| {
                Some(vec![
                    (x[0] + x[1] - 3.0, vec![1.0, 1.0]),
                    (x[0] - x[1] - 1.0, vec![1.0, -1.0]),
                ])
            },
        };
        let report = solve(&problem, DVector::zeros(2), &Options::default());
        assert!(report.is_usable(), "{report:?}");
        // Stops on ParameterTolerance once the next (Gauss-Newton-like) step, which is about the
        // remaining error, drops below xtol * |x| ~ 2.2e-8; 1e-7 leaves margin for that.
        assert!((report.x[0] - 2.0).abs() < 1e-7 && (report.x[1] - 1.0).abs() < 1e-7);
        assert_eq!(report.std_dev, vec![None, None]);
        assert!(report.condition_number.is_finite());
    }

    #[test]
    fn numeric_jacobian_matches_analytic() {
        let f = |x: &DVector<f64>| {
            Some(DVector::from_vec(vec![
                x[0] * x[0] * x[1],
                x[0].sin() + 3.0 * x[2],
                (x[1] * x[2]).exp(),
                1e4 * x[2] * x[2],
            ]))
        };
        // Includes a zero entry and a large one to exercise the step floor.
        let x = DVector::from_vec(vec![0.7_f64, 0.0, -250.0]);
        let analytic = DMatrix::from_row_slice(
            4,
            3,
            &[
                2.0 * x[0] * x[1],
                x[0] * x[0],
                0.0,
                x[0].cos(),
                0.0,
                3.0,
                0.0,
                x[2] * (x[1] * x[2]).exp(),
                x[1] * (x[1] * x[2]).exp(),
                0.0,
                0.0,
                2e4 * x[2],
            ],
        );
        let numeric = numeric_jacobian(f, &x, 1e-6).expect("evaluable");
        assert_eq!(numeric.shape(), (4, 3));
        for (n, a) in numeric.iter().zip(analytic.iter()) {
            assert!((n - a).abs() <= 1e-6 * (1.0 + a.abs()), "{n} vs {a}");
        }
        assert!(numeric_jacobian(f, &x, 0.0).is_none());
        assert!(numeric_jacobian(|_: &DVector<f64>| None, &x, 1e-6).is_none());
    }

    #[test]
    fn termination_names_and_convergence() {
        use Termination::*;
        let all = [
            FunctionTolerance,
            ParameterTolerance,
            GradientTolerance,
            MaxIterations,
            Cancelled,
            InvalidStart,
            NumericalFailure,
        ];
        let converged: Vec<bool> = all.iter().map(|t| t.is_convergence()).collect();
        assert_eq!(converged, [true, true, true, false, false, false, false]);
        assert_eq!(FunctionTolerance.to_string(), "function_tolerance");
        assert_eq!(NumericalFailure.as_str(), "numerical_failure");
        let mut names: Vec<&str> = all.iter().map(|t| t.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), all.len());
    }
}
