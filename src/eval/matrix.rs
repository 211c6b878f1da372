//! The report's experiment matrix: calibrations (given, or computed from calibration recordings
//! under several option sets) x test recordings x the two gyroscope bias policies, always with
//! the uncalibrated baseline, scored in parallel.
//!
//! Invariants: rows come out in a fixed order (trial, option set, test, policy) whatever the
//! thread scheduling, so CSV and JSON outputs are reproducible; a calibration that failed is
//! reported as such and scores nothing.

use rayon::prelude::*;
use serde::Serialize;

use super::closed_loop::{score, Baseline, BiasPolicy, EvalOptions};
use crate::calib::model::Calibration;
use crate::calib::{self, CalibOptions};
use crate::sample::Recording;

/// The name of the baseline's option set, drawn first and in black.
pub const UNCALIBRATED: &str = "uncalibrated";

/// The report's option sets, by name.
pub const OPTION_SETS: [&str; 5] = [
    "base",
    "opt_gyr_b",
    "acc_use_means",
    "acc_use_means+opt_gyr_b",
    "opt_gyr_b+use_gyr_G",
];

/// `base` with the named set's flags switched on; `None` for an unknown name. A name is a
/// `+`-joined list of `opt_gyr_b`, `acc_use_means`, `use_gyr_G` (or `base` alone).
pub fn option_set(base: &CalibOptions, name: &str) -> Option<CalibOptions> {
    let mut o = base.clone();
    if name == "base" {
        return Some(o);
    }
    for flag in name.split('+') {
        match flag {
            "opt_gyr_b" => o.opt_gyr_b = true,
            "acc_use_means" => o.acc_use_means = true,
            "use_gyr_G" => {
                o.use_gyr_g = true;
                o.opt_gyr_b = true;
            }
            _ => return None,
        }
    }
    Some(o)
}

/// One calibration to score.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The calibration recording (or parameter files) it came from.
    pub trial: String,
    /// The option set (or "given" for parameter files).
    pub option_set: String,
    pub calibration: Result<Calibration, String>,
}

/// Calibrate every recording under every option set, in parallel.
pub fn calibrate_all(
    recordings: &[(String, Recording)],
    sets: &[(String, CalibOptions)],
) -> Vec<Candidate> {
    let jobs: Vec<(usize, usize)> = (0..recordings.len())
        .flat_map(|r| (0..sets.len()).map(move |s| (r, s)))
        .collect();
    jobs.par_iter()
        .map(|&(r, s)| {
            let (trial, rec) = &recordings[r];
            let (name, opts) = &sets[s];
            Candidate {
                trial: trial.clone(),
                option_set: name.clone(),
                calibration: calib::calibrate(rec, opts)
                    .map(|o| o.calibration)
                    .map_err(|e| e.to_string()),
            }
        })
        .collect()
}

/// One scored (calibration, test, policy).
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub trial: String,
    pub option_set: String,
    pub test: String,
    pub bias_policy: BiasPolicy,
    pub orientation_error_deg: f64,
    pub velocity_error_mps: f64,
}

/// Score every candidate and the baseline on every test under both bias policies.
pub fn run(
    candidates: &[Candidate],
    tests: &[(String, Recording)],
    baseline: &Baseline,
    opts: &EvalOptions,
) -> Vec<Row> {
    const POLICIES: [BiasPolicy; 2] = [BiasPolicy::Calibration, BiasPolicy::TestInitialStill];
    // The baseline first: one row pair per test, trial "-".
    let base_jobs: Vec<usize> = (0..tests.len()).collect();
    let mut rows: Vec<Row> = base_jobs
        .par_iter()
        .flat_map_iter(|&t| {
            let (name, rec) = &tests[t];
            // Its bias already comes from the test's initial still period, so both policies
            // give the same score: computed once, reported under each.
            let cal = baseline.calibration(rec, opts.still_s);
            let s = score(&cal, rec, BiasPolicy::Calibration, opts);
            POLICIES.iter().map(move |&p| Row {
                trial: "-".into(),
                option_set: UNCALIBRATED.into(),
                test: name.clone(),
                bias_policy: p,
                orientation_error_deg: s.orientation_error_deg,
                velocity_error_mps: s.velocity_error_mps,
            })
        })
        .collect();
    let jobs: Vec<(usize, usize, usize)> = candidates
        .iter()
        .enumerate()
        .filter(|(_, c)| c.calibration.is_ok())
        .flat_map(|(c, _)| (0..tests.len()).flat_map(move |t| (0..2).map(move |p| (c, t, p))))
        .collect();
    let scored: Vec<Row> = jobs
        .par_iter()
        .filter_map(|&(c, t, p)| {
            let cand = &candidates[c];
            let cal = cand.calibration.as_ref().ok()?;
            let (name, rec) = &tests[t];
            let s = score(cal, rec, POLICIES[p], opts);
            Some(Row {
                trial: cand.trial.clone(),
                option_set: cand.option_set.clone(),
                test: name.clone(),
                bias_policy: POLICIES[p],
                orientation_error_deg: s.orientation_error_deg,
                velocity_error_mps: s.velocity_error_mps,
            })
        })
        .collect();
    rows.extend(scored);
    rows
}

/// Median of the finite values (NaN when there are none).
pub fn median(values: impl IntoIterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{simulate, SensorSpec, SessionConfig, SessionKind};

    #[test]
    fn option_sets_switch_the_flags_and_unknown_names_are_refused() {
        let base = CalibOptions::default();
        for name in OPTION_SETS {
            assert!(option_set(&base, name).is_some(), "{name}");
        }
        let g = option_set(&base, "opt_gyr_b+use_gyr_G").unwrap();
        assert!(g.opt_gyr_b && g.use_gyr_g && !g.acc_use_means);
        let m = option_set(&base, "acc_use_means+opt_gyr_b").unwrap();
        assert!(m.acc_use_means && m.opt_gyr_b && !m.use_gyr_g);
        assert!(option_set(&base, "opt_gyr_c").is_none());
    }

    #[test]
    fn the_matrix_ranks_truth_above_a_wrong_calibration_and_the_baseline_is_first() {
        let spec = SensorSpec::mpu9250_like();
        let tests: Vec<(String, Recording)> = (1..=2)
            .map(|s| {
                let sim = simulate(
                    &SessionConfig::closed_loop_test(200.0, 40 + s),
                    &spec,
                    SessionKind::ClosedLoopTest,
                )
                .unwrap();
                (format!("test{s}"), sim.recording)
            })
            .collect();
        // Same unit for all (simulate draws the unit from the seed; use the truth of test 1's
        // unit by re-simulating it).
        let sim = simulate(
            &SessionConfig::closed_loop_test(200.0, 41),
            &spec,
            SessionKind::ClosedLoopTest,
        )
        .unwrap();
        let mut wrong = sim.truth;
        wrong.gyr.scale.x *= 0.98;
        let cands = vec![
            Candidate {
                trial: "truth".into(),
                option_set: "given".into(),
                calibration: Ok(sim.truth),
            },
            Candidate {
                trial: "wrong".into(),
                option_set: "given".into(),
                calibration: Ok(wrong),
            },
            Candidate {
                trial: "failed".into(),
                option_set: "given".into(),
                calibration: Err("too few poses".into()),
            },
        ];
        let rows = run(
            &cands,
            &tests[..1],
            &Baseline::imu_tk2(9.805622),
            &EvalOptions::default(),
        );
        // Baseline x 2 policies, then 2 good candidates x 1 test x 2 policies.
        assert_eq!(rows.len(), 6);
        assert_eq!(rows[0].option_set, UNCALIBRATED);
        assert_eq!(rows[1].option_set, UNCALIBRATED);
        let err = |trial: &str| {
            rows.iter()
                .find(|r| r.trial == trial && r.bias_policy == BiasPolicy::Calibration)
                .unwrap()
                .orientation_error_deg
        };
        assert!(err("wrong") > 5.0 * err("truth"), "{rows:?}");
        assert!(!rows.iter().any(|r| r.trial == "failed"));
    }

    #[test]
    fn median_ignores_nan() {
        assert_eq!(median([3.0, 1.0, f64::NAN, 2.0]), 2.0);
        assert_eq!(median([4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median([f64::NAN]).is_nan());
    }
}
