use super::*;
use nalgebra::DMatrix;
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
