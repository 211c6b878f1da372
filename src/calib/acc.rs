//! Accelerometer stage: for every threshold multiplier, detect static intervals and fit
//! `T K (a - b)` so that static readings have the norm of gravity; keep the best multiplier.
//!
//! Parameter vector: `[T01, T02, T12, Kx, Ky, Kz, bx, by, bz]` (the accelerometer's `T` is upper
//! triangular with a unit diagonal; method doc, section 1). With the bias bound active the last
//! three entries are angles `p` with `b = B sin(p)`, which keeps `|b| <= B` without a constrained
//! solver.

use nalgebra::{DVector, Matrix3, Vector3};
use rayon::prelude::*;

use super::detect::{self, Interval, RunningStats, Sliding};
use super::lm::{self, NormalEquations, Problem, SolveReport};
use super::model::TriadParams;
use super::options::Derived;
use super::quality;
use super::{CalibError, CalibOptions};

/// Residual sets above this size are accumulated in parallel chunks.
const PARALLEL_MIN: usize = 20_000;

/// The accelerometer least-squares problem on a set of raw static readings.
pub struct AccProblem<'a> {
    pub samples: &'a [Vector3<f64>],
    pub g_mag: f64,
    /// `Some(B)`: biases parametrised as `B sin(p)`.
    pub bias_bound: Option<f64>,
}

impl AccProblem<'_> {
    /// Parameters from a solver vector.
    pub fn params(&self, x: &DVector<f64>) -> TriadParams {
        let mut t = Matrix3::identity();
        t[(0, 1)] = x[0];
        t[(0, 2)] = x[1];
        t[(1, 2)] = x[2];
        let bias = match self.bias_bound {
            None => Vector3::new(x[6], x[7], x[8]),
            Some(b) => Vector3::new(b * x[6].sin(), b * x[7].sin(), b * x[8].sin()),
        };
        TriadParams {
            t,
            scale: Vector3::new(x[3], x[4], x[5]),
            bias,
        }
    }

    /// Solver vector from parameters (inverse of [`AccProblem::params`]).
    pub fn vector(&self, p: &TriadParams) -> DVector<f64> {
        let b = match self.bias_bound {
            None => p.bias,
            Some(bound) => p.bias.map(|v| (v / bound).clamp(-1.0, 1.0).asin()),
        };
        DVector::from_vec(vec![
            p.t[(0, 1)],
            p.t[(0, 2)],
            p.t[(1, 2)],
            p.scale.x,
            p.scale.y,
            p.scale.z,
            b.x,
            b.y,
            b.z,
        ])
    }

    /// The residual of one raw reading `a` at `x`, its Jacobian row by `x` and its derivative by
    /// `a` itself (`d r / d a`, per count): what a shift of the reading, such as a bias drift,
    /// does to it. `db` is `d b / d x` of the bias coordinates ([`AccProblem::bias_slope`]).
    pub fn linearise(
        &self,
        x: &DVector<f64>,
        p: &TriadParams,
        db: &Vector3<f64>,
        a: &Vector3<f64>,
    ) -> (f64, [f64; 9], Vector3<f64>) {
        let (t01, t02, t12) = (x[0], x[1], x[2]);
        let k = p.scale;
        let d = a - p.bias;
        let y = k.component_mul(&d);
        let z = Vector3::new(y.x + t01 * y.y + t02 * y.z, y.y + t12 * y.z, y.z);
        let nz = z.norm();
        let r = self.g_mag - nz;
        // dr/dz = -z/|z|
        let u = if nz > 0.0 { -z / nz } else { Vector3::zeros() };
        // Columns of T: (1,0,0), (t01,1,0), (t02,t12,1).
        let tc1 = u.x * t01 + u.y;
        let tc2 = u.x * t02 + u.y * t12 + u.z;
        let row = [
            u.x * y.y,
            u.x * y.z,
            u.y * y.z,
            u.x * d.x,
            tc1 * d.y,
            tc2 * d.z,
            -u.x * k.x * db.x,
            -tc1 * k.y * db.y,
            -tc2 * k.z * db.z,
        ];
        (r, row, Vector3::new(u.x * k.x, tc1 * k.y, tc2 * k.z))
    }

    /// `d b / d x` of the three bias coordinates of `x` (ones unless the bias is bounded).
    pub fn bias_slope(&self, x: &DVector<f64>) -> Vector3<f64> {
        match self.bias_bound {
            None => Vector3::new(1.0, 1.0, 1.0),
            Some(b) => Vector3::new(b * x[6].cos(), b * x[7].cos(), b * x[8].cos()),
        }
    }

    fn accumulate(&self, x: &DVector<f64>, samples: &[Vector3<f64>], jac: bool) -> NormalEquations {
        let p = self.params(x);
        let db = self.bias_slope(x);
        let mut ne = NormalEquations::new(9);
        for a in samples {
            // The row costs a dozen products more than the residual: not worth a second copy
            // of the model for the residual-only evaluations.
            let (r, row, _) = self.linearise(x, &p, &db, a);
            if jac {
                ne.add_row(r, &row);
            } else {
                ne.add_residual_only(r);
            }
        }
        ne
    }
}

impl Problem for AccProblem<'_> {
    fn n_params(&self) -> usize {
        9
    }

    fn evaluate(&self, x: &DVector<f64>, with_jacobian: bool) -> Option<NormalEquations> {
        if x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let ne = if self.samples.len() >= PARALLEL_MIN {
            NormalEquations::sum_in_order(
                self.samples
                    .par_chunks(PARALLEL_MIN / 2)
                    .map(|c| self.accumulate(x, c, with_jacobian))
                    .collect(),
            )?
        } else {
            self.accumulate(x, self.samples, with_jacobian)
        };
        ne.cost.is_finite().then_some(ne)
    }

    // `linearise` gives each row with its residual; only adding it to `J^T J` is extra.
    fn jacobian_in_same_pass(&self) -> bool {
        true
    }
}

/// Closed-form axis-aligned ellipsoid fit of raw static means: bias and scale (per axis) such that
/// `sum_a (K_a (m_a - b_a))^2 = g^2`. `None` when the means do not determine an ellipsoid.
pub fn ellipsoid_start(means: &[Vector3<f64>], g_mag: f64) -> Option<TriadParams> {
    if means.len() < 6 {
        return None;
    }
    // Centre the data so the normal equations stay well conditioned with large raw offsets.
    let c = means.iter().sum::<Vector3<f64>>() / means.len() as f64;
    let spread = means
        .iter()
        .map(|m| (m - c).abs().max())
        .fold(0.0_f64, f64::max)
        .max(f64::MIN_POSITIVE);
    // Unknowns p: p0 x^2 + p1 y^2 + p2 z^2 + p3 x + p4 y + p5 z = 1 (x, y, z centred and scaled).
    let mut ata = nalgebra::Matrix6::<f64>::zeros();
    let mut atb = nalgebra::Vector6::<f64>::zeros();
    for m in means {
        let v = (m - c) / spread;
        let row = nalgebra::Vector6::new(v.x * v.x, v.y * v.y, v.z * v.z, v.x, v.y, v.z);
        ata += row * row.transpose();
        atb += row;
    }
    let p = ata.cholesky()?.solve(&atb);
    let mut centre = Vector3::zeros();
    let mut d = 1.0;
    for a in 0..3 {
        if p[a] <= 0.0 || !p[a].is_finite() {
            return None;
        }
        centre[a] = -p[a + 3] / (2.0 * p[a]);
        d += p[a] * centre[a] * centre[a];
    }
    if d <= 0.0 {
        return None;
    }
    let mut scale = Vector3::zeros();
    for a in 0..3 {
        // Semi-axis in scaled units: sqrt(d / p_a); in raw counts times `spread`.
        let semi = (d / p[a]).sqrt() * spread;
        scale[a] = g_mag / semi;
    }
    let bias = c + centre * spread;
    let out = TriadParams {
        t: Matrix3::identity(),
        scale,
        bias,
    };
    out.is_finite().then_some(out)
}

/// One threshold multiplier's trial, for the report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MultiplierTrial {
    pub multiplier: u32,
    /// Usable intervals (long enough).
    pub n_intervals: usize,
    pub n_residuals: usize,
    /// Final cost `1/2 sum r^2` of the best start, when a solve ran.
    pub cost: Option<f64>,
    pub termination: Option<String>,
    /// Which initial guess won: "user" or "ellipsoid".
    pub start: Option<String>,
    pub usable: bool,
}

/// The winning multiplier and everything the later stages need.
#[derive(Debug, Clone)]
pub struct AccStage {
    pub params: TriadParams,
    pub report: SolveReport,
    pub multiplier: u32,
    /// Usable static intervals at the winning multiplier, in time order.
    pub intervals: Vec<Interval>,
    pub trials: Vec<MultiplierTrial>,
    pub start: String,
    /// The bias bound when it was active, and whether the solution reached it.
    pub bias_bound: Option<(f64, bool)>,
    pub n_residuals: usize,
    /// Number of still cores the final fit used (0: the winning multiplier's intervals).
    pub refined_on_cores: usize,
}

/// Inputs of the accelerometer stage that do not depend on the multiplier.
pub struct AccInputs<'a> {
    pub acc: &'a [Vector3<f64>],
    pub stats: &'a RunningStats<'a>,
    pub var_norms: &'a [f64],
    pub base_threshold: f64,
    pub interval_n_samples: usize,
    pub use_whole_intervals: bool,
    /// Samples per block mean in the time-derived default mode.
    pub block_n: usize,
    pub use_means: bool,
    pub min_intervals: usize,
    pub g_mag: f64,
    pub user_start: Option<TriadParams>,
    pub bias_bound: Option<f64>,
    pub lm: lm::Options,
}

/// The residual samples of one interval set.
///
/// - `use_means`: one mean per interval;
/// - a user-set `interval_n_samples` (imu_tk2's meaning): the first `n` raw samples of each
///   interval, one residual each;
/// - otherwise (time-derived default): means of consecutive blocks of `block_n` samples (0.1 s).
///   The norm of a noisy reading is biased high by about `sigma^2 / g` (which would bias every
///   scale low in proportion to the sample rate: about 100 ppm at 1 kHz for 300 ug/sqrt(Hz));
///   block means shrink that bias below 1 ppm at any rate and keep each pose weighted by its
///   duration.
pub fn residual_samples(inp: &AccInputs<'_>, intervals: &[Interval]) -> Vec<Vector3<f64>> {
    if inp.use_means {
        return intervals
            .iter()
            .map(|iv| {
                let sel = if inp.use_whole_intervals {
                    *iv
                } else {
                    iv.first(inp.interval_n_samples)
                };
                inp.stats.mean(sel)
            })
            .collect();
    }
    let mut out = Vec::new();
    let mut blocks = Sliding::new(inp.stats);
    for iv in intervals {
        if !inp.use_whole_intervals {
            let p = iv.first(inp.interval_n_samples);
            out.extend_from_slice(&inp.acc[p.start..=p.end]);
            continue;
        }
        let b = inp.block_n.max(1);
        let mut s = iv.start;
        while s <= iv.end {
            let e = (s + b - 1).min(iv.end);
            // A short tail block is noisier: keep it only when it holds at least half a block.
            if e + 1 - s >= b.div_ceil(2) {
                out.push(blocks.mean(Interval { start: s, end: e }));
            }
            s = e + 1;
        }
    }
    out
}

/// A usable solve of one multiplier: parameters, report, intervals, name of the winning start.
type Winner = (TriadParams, SolveReport, Vec<Interval>, String);

/// Run multiplier `k`: detect, extract, solve from every start, keep the best usable solve.
fn trial(inp: &AccInputs<'_>, k: u32) -> (MultiplierTrial, Option<Winner>) {
    let intervals: Vec<Interval> =
        detect::static_intervals(inp.var_norms, k as f64 * inp.base_threshold)
            .into_iter()
            .filter(|iv| iv.len() >= inp.interval_n_samples)
            .collect();
    let mut t = MultiplierTrial {
        multiplier: k,
        n_intervals: intervals.len(),
        n_residuals: 0,
        cost: None,
        termination: None,
        start: None,
        usable: false,
    };
    if intervals.len() < inp.min_intervals {
        return (t, None);
    }
    let samples = residual_samples(inp, &intervals);
    t.n_residuals = samples.len();
    let problem = AccProblem {
        samples: &samples,
        g_mag: inp.g_mag,
        bias_bound: inp.bias_bound,
    };
    let means: Vec<Vector3<f64>> = intervals.iter().map(|iv| inp.stats.mean(*iv)).collect();
    let mut starts: Vec<(String, TriadParams)> = Vec::new();
    if let Some(u) = inp.user_start {
        starts.push(("user".into(), u));
    }
    if let Some(e) = ellipsoid_start(&means, inp.g_mag) {
        starts.push(("ellipsoid".into(), e));
    }
    // The start with the lower initial cost goes first (fewer iterations); a later one runs only
    // when the earlier ones gave nothing plausible (each solve costs as much as the detection).
    let start_cost = |p: &TriadParams| {
        problem
            .evaluate(&problem.vector(p), false)
            .map_or(f64::INFINITY, |ne| ne.cost)
    };
    starts.sort_by(|a, b| start_cost(&a.1).total_cmp(&start_cost(&b.1)));
    let mut best: Option<(TriadParams, SolveReport, String)> = None;
    let mut last: Option<SolveReport> = None;
    for (name, s) in starts {
        let rep = lm::solve(&problem, problem.vector(&s), &inp.lm);
        if rep.is_usable()
            && best
                .as_ref()
                .is_none_or(|(_, b, _)| rep.final_cost < b.final_cost)
        {
            let p = problem.params(&rep.x);
            let rms = (2.0 * rep.final_cost / rep.n_residuals.max(1) as f64).sqrt();
            let plausible = quality::implausibility(
                "accelerometer",
                &p,
                rms,
                quality::MAX_ACC_RMS_FRACTION_OF_G * inp.g_mag,
            )
            .is_none();
            best = Some((p, rep, name));
            if plausible {
                break;
            }
        } else {
            last = Some(rep);
        }
    }
    match best {
        Some((p, rep, name)) => {
            t.cost = Some(rep.final_cost);
            t.termination = Some(rep.termination.to_string());
            t.start = Some(name.clone());
            t.usable = p.is_finite() && p.scale.iter().all(|s| *s > 0.0);
            if t.usable {
                (t, Some((p, rep, intervals, name)))
            } else {
                (t, None)
            }
        }
        None => {
            t.termination = last.map(|r| r.termination.to_string());
            (t, None)
        }
    }
}

/// Sweep multipliers 2..=10 in parallel; the winner has the lowest cost per residual (which is
/// imu_tk2's total cost whenever the trials have equal residual counts, and stays fair when they
/// do not).
pub fn run(inp: &AccInputs<'_>) -> (Vec<MultiplierTrial>, Option<AccStage>) {
    let results: Vec<_> = (2u32..=10).into_par_iter().map(|k| trial(inp, k)).collect();
    let mut trials = Vec::with_capacity(results.len());
    let mut best: Option<(u32, TriadParams, SolveReport, Vec<Interval>, String)> = None;
    for (t, r) in results {
        if let Some((p, rep, ivs, name)) = r {
            let per = rep.final_cost / rep.n_residuals.max(1) as f64;
            let better = best
                .as_ref()
                .is_none_or(|(_, _, b, _, _)| per < b.final_cost / b.n_residuals.max(1) as f64);
            if better {
                best = Some((t.multiplier, p, rep, ivs, name));
            }
        }
        trials.push(t);
    }
    let stage = best.map(|(k, params, report, intervals, start)| {
        let bias_bound = inp.bias_bound.map(|b| {
            let at = params.bias.iter().any(|v| v.abs() > 0.999 * b);
            (b, at)
        });
        AccStage {
            params,
            n_residuals: report.n_residuals,
            report,
            multiplier: k,
            intervals,
            trials: trials.clone(),
            start,
            bias_bound,
            refined_on_cores: 0,
        }
    });
    (trials, stage)
}

/// Why no threshold multiplier gave an accelerometer solution: too few static intervals at the
/// best one (with the hold that would give enough), or every solve's termination, with a hint
/// on the initial guess.
pub fn failure(
    trials: &[MultiplierTrial],
    opts: &CalibOptions,
    derived: &Derived,
    period: f64,
) -> CalibError {
    let found = trials.iter().map(|t| t.n_intervals).max().unwrap_or(0);
    if found < opts.min_num_intervals {
        return CalibError::TooFewIntervals {
            found,
            min_s: derived.interval_n_samples as f64 * period,
            min_samples: derived.interval_n_samples,
            need: opts.min_num_intervals,
            hint_s: (derived.interval_n_samples as f64 * period
                + derived.win_n_samples as f64 * period)
                .max(3.0),
        };
    }
    let detail = trials
        .iter()
        .map(|t| {
            format!(
                "k={}: {} intervals, {}",
                t.multiplier,
                t.n_intervals,
                t.termination.as_deref().unwrap_or("no solve")
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let hint = if opts.nominal_1g_norm.is_none() && opts.init_acc_bias.is_none() {
        ": the data-derived initial guess did not converge; set --nominal_1g_norm (raw reading of 1 g) and --init_acc_bias (raw reading of 0 g)".to_string()
    } else {
        ": check --nominal_1g_norm and --init_acc_bias (raw reading of 0 g, e.g. 32768 for unsigned counts)".to_string()
    };
    CalibError::AccSolveFailed { detail, hint }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth() -> TriadParams {
        let mut t = Matrix3::identity();
        t[(0, 1)] = -0.0031;
        t[(0, 2)] = 0.0087;
        t[(1, 2)] = -0.021;
        TriadParams {
            t,
            scale: Vector3::new(2.41e-3, 2.43e-3, 2.40e-3),
            bias: Vector3::new(33124.0, 33275.0, 32364.0),
        }
    }

    /// Raw readings of gravity in `n` well-spread directions, noise-free.
    fn readings(p: &TriadParams, g: f64, n: usize) -> Vec<Vector3<f64>> {
        let inv = p.tk().try_inverse().expect("invertible");
        (0..n)
            .map(|i| {
                // Fibonacci sphere.
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = i as f64 * 2.399963229728653;
                let x = Vector3::new(r * phi.cos(), r * phi.sin(), z) * g;
                inv * x + p.bias
            })
            .collect()
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let p = truth();
        let samples = readings(&p, 9.81, 30);
        let prob = AccProblem {
            samples: &samples,
            g_mag: 9.81,
            bias_bound: None,
        };
        let mut x = prob.vector(&p);
        x[3] *= 1.01;
        x[7] += 20.0;
        let ne = prob.evaluate(&x, true).expect("finite");
        let f = |x: &DVector<f64>| {
            let p = prob.params(x);
            Some(DVector::from_iterator(
                samples.len(),
                samples.iter().map(|a| 9.81 - p.apply(a).norm()),
            ))
        };
        let j = lm::numeric_jacobian(f, &x, 1e-6).expect("jacobian");
        let jtj = j.transpose() * &j;
        for r in 0..9 {
            for c in 0..9 {
                let scale = (jtj[(r, r)] * jtj[(c, c)]).sqrt();
                assert!(
                    (ne.jtj[(r, c)] - jtj[(r, c)]).abs() <= 1e-5 * scale,
                    "JtJ[{r},{c}] analytic {} numeric {}",
                    ne.jtj[(r, c)],
                    jtj[(r, c)]
                );
            }
        }
    }

    #[test]
    fn recovers_noise_free_truth_from_the_ellipsoid_start() {
        let p = truth();
        let samples = readings(&p, 9.81, 40);
        let start = ellipsoid_start(&samples, 9.81).expect("ellipsoid");
        // An axis-aligned fit ignores misalignment, so it is close but not exact.
        assert!((start.scale - p.scale).abs().max() < 1e-4);
        let prob = AccProblem {
            samples: &samples,
            g_mag: 9.81,
            bias_bound: None,
        };
        let rep = lm::solve(&prob, prob.vector(&start), &lm::Options::default());
        assert!(rep.converged(), "{:?}", rep.termination);
        let got = prob.params(&rep.x);
        assert!((got.t - p.t).abs().max() < 1e-7, "{}", got.t);
        assert!(((got.scale - p.scale).component_div(&p.scale)).abs().max() < 1e-7);
        assert!((got.bias - p.bias).abs().max() < 1e-3);
    }

    #[test]
    fn bounded_bias_stays_inside_the_bound() {
        let p = truth();
        let samples = readings(&p, 9.81, 40);
        let prob = AccProblem {
            samples: &samples,
            g_mag: 9.81,
            bias_bound: Some(1000.0),
        };
        let start = TriadParams::nominal(9.81 / 4062.0, Vector3::new(1.0, 1.0, 1.0));
        let rep = lm::solve(&prob, prob.vector(&start), &lm::Options::default());
        let got = prob.params(&rep.x);
        assert!(got.bias.iter().all(|b| b.abs() <= 1000.0 + 1e-9));
    }
}
