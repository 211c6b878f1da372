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
//!
//! - `normal`: [`NormalEquations`], what a problem accumulates at one point;
//! - this file: the [`Problem`] trait, the [`Options`], the solver and its [`SolveReport`];
//! - `covariance`: the standard deviations and pseudo-inverse of `J^T J`, and
//!   [`numeric_jacobian`] for checking analytic Jacobians.

mod covariance;
mod normal;

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use nalgebra::{Cholesky, DVector};

pub use covariance::{covariance_std_dev, numeric_jacobian, pseudo_inverse};
pub use normal::NormalEquations;

/// A least-squares problem `min 1/2 sum r_i(x)^2`.
pub trait Problem: Sync {
    fn n_params(&self) -> usize;
    /// Evaluate the residuals at `x` (and, when `with_jacobian`, their Jacobian) into normal
    /// equations. Returns `None` when the model cannot be evaluated at `x` (non-finite values).
    fn evaluate(&self, x: &DVector<f64>, with_jacobian: bool) -> Option<NormalEquations>;
    /// The Jacobian costs little beyond the residuals (it comes out of the same pass): the
    /// solver then evaluates each trial step with it, so an accepted step needs no second
    /// evaluation at the same point. The path of the solve is the same either way.
    fn jacobian_in_same_pass(&self) -> bool {
        false
    }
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
        let with_jacobian = problem.jacobian_in_same_pass();
        let mut trial = if x_new.iter().all(|v| v.is_finite()) {
            evaluations += 1;
            checked(problem.evaluate(&x_new, with_jacobian), n, with_jacobian)
        } else {
            None
        };
        let trial_cost = trial.as_ref().map(|ne| ne.cost);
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
            let at_new = match trial.take().filter(|_| with_jacobian) {
                Some(ne) => Some(ne),
                None => {
                    evaluations += 1;
                    // A point whose Jacobian cannot be evaluated is unusable even if its cost
                    // was fine.
                    checked(problem.evaluate(&x_new, true), n, true)
                }
            };
            if let Some(ne) = at_new {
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

#[cfg(test)]
mod tests;
