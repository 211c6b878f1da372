//! The accuracy targets, on simulated sessions with known truth (5 seeds per configuration, at
//! 100 Hz, 200 Hz, 1 kHz and 2 kHz with the same default options):
//! accelerometer scale <= 170 ppm and misalignment <= 0.02 deg, gyroscope scale <= 500 ppm and
//! misalignment <= 0.05 deg, and a closed-loop orientation error within 2.5x of what the true
//! parameters give. The simulated noise is MPU-9250-like (300 ug/sqrt(Hz), 0.01 deg/s/sqrt(Hz));
//! these bounds are the targets themselves, about 1.5 to 3 times the errors that noise alone
//! gives on these sessions (see `cargo bench --bench accuracy`).

use imu_dumper::calib::CalibOptions;
use imu_dumper::eval::accuracy::{
    imu_tk2_like, rate_range_cases, run_case, standard_cases, CaseResult,
};
use rayon::prelude::*;

const SEEDS: u64 = 5;

fn run_all(opts: &CalibOptions) -> Vec<CaseResult> {
    let cases: Vec<_> = standard_cases()
        .into_iter()
        .chain(rate_range_cases())
        .collect();
    let jobs: Vec<_> = cases
        .iter()
        .flat_map(|c| (1..=SEEDS).map(move |s| (c, s)))
        .collect();
    jobs.par_iter()
        .map(|(c, s)| run_case(c, *s, opts))
        .collect()
}

#[test]
fn calibration_meets_the_accuracy_targets_on_every_case_and_seed() {
    let results = run_all(&CalibOptions::default());
    assert_eq!(
        results.len(),
        (standard_cases().len() + rate_range_cases().len()) * SEEDS as usize
    );
    let mut failures = Vec::new();
    for r in &results {
        let id = format!("{} seed {}", r.case, r.seed);
        if let Some(e) = &r.error {
            failures.push(format!("{id}: calibration failed: {e}"));
            continue;
        }
        let checks = [
            ("accelerometer scale ppm", r.acc.max_scale_ppm(), 170.0),
            (
                "accelerometer misalignment deg",
                r.acc.max_misalignment_deg,
                0.02,
            ),
            ("gyroscope scale ppm", r.gyr.max_scale_ppm(), 500.0),
            (
                "gyroscope misalignment deg",
                r.gyr.max_misalignment_deg,
                0.05,
            ),
            (
                "orientation error / true-parameter error",
                r.orientation_deg / r.orientation_truth_deg,
                2.5,
            ),
        ];
        for (what, got, limit) in checks {
            if got.is_nan() || got > limit {
                failures.push(format!("{id}: {what} {got:.4} > {limit}"));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The reason for the refined gyroscope spans: with imu_tk2's spans and sample counts the same
/// sessions miss the gyroscope target at 200 Hz and give nonsense at 1 kHz. If this ever stops failing the old way, the simulator no longer exercises the problem
/// and the test above proves less.
#[test]
fn imu_tk2_spans_are_clearly_worse_on_the_same_sessions() {
    let cases = standard_cases();
    let mut worst_200 = 0.0f64;
    let mut worst_1k = 0.0f64;
    for case in cases.iter().take(2) {
        let rs: Vec<CaseResult> = (1..=3u64)
            .into_par_iter()
            .map(|s| run_case(case, s, &imu_tk2_like()))
            .collect();
        for r in rs.iter().filter(|r| r.error.is_none()) {
            if case.rate_hz < 500.0 {
                worst_200 = worst_200.max(r.gyr.max_scale_ppm());
            } else {
                worst_1k = worst_1k.max(r.gyr.max_scale_ppm());
            }
        }
    }
    assert!(
        worst_200 > 500.0,
        "imu_tk2-like 200 Hz gyro scale error {worst_200:.0} ppm"
    );
    assert!(
        worst_1k > 10_000.0,
        "imu_tk2-like 1 kHz gyro scale error {worst_1k:.0} ppm"
    );
}

#[test]
fn g_is_recovered_with_the_model_sign() {
    let case = standard_cases()
        .into_iter()
        .find(|c| c.gyr_g.abs().max() > 0.0)
        .expect("a G case");
    let r = run_case(&case, 1, &CalibOptions::default());
    assert!(r.error.is_none(), "{:?}", r.error);
    // G entries are 0.05..0.35 counts per m/s^2. The error floor is the gyroscope bias drift
    // over the session (about 0.5 counts in 4 minutes) spread over the poses: about 0.03. A
    // flipped sign would be off by up to 0.7.
    let largest = case.gyr_g.abs().max();
    assert!(
        r.gyr_g_error < 0.25 * largest,
        "G error {} (largest entry {largest})",
        r.gyr_g_error
    );
}

#[test]
fn a_drifting_gyroscope_bias_is_followed_and_its_sigma_covers_the_rest() {
    // Two seeds of the drifting-bias case (five times the preset's gyroscope bias random walk).
    // With the constant bias of the initial interval their z-scale errors were 3.28 and 3.19 of
    // the independent-residual sigmas, and the case's largest scale error over 20 seeds was
    // 1181 ppm; with the bias followed over the holds it is 215 ppm (these two: 101 and 37).
    // What is left is within 3 of the report's sigmas.
    use imu_dumper::eval::accuracy::{coverage_cases, normalised_errors, Entry, Sensor};
    let case = coverage_cases()
        .into_iter()
        .find(|c| c.gyr_drift_factor > 1.0)
        .expect("a drift case");
    for seed in [8, 23] {
        let r = run_case(&case, seed, &CalibOptions::default());
        assert!(r.error.is_none(), "seed {seed}: {:?}", r.error);
        let ppm = r.gyr.max_scale_ppm();
        assert!(
            ppm < 300.0,
            "seed {seed}: gyroscope scale error {ppm:.0} ppm"
        );
        let zs = normalised_errors(&case, seed, &CalibOptions::default()).expect("calibration");
        for z in zs
            .iter()
            .filter(|z| z.sensor == Sensor::Gyr && z.entry == Entry::Scale)
        {
            assert!(
                z.z.abs() < 3.0,
                "seed {seed}: axis {} scale error is {:.2} of its sigma",
                z.index,
                z.z
            );
        }
    }
}

#[test]
fn the_magnetometer_meets_its_targets_with_and_without_poses_near_iron() {
    use imu_dumper::eval::mag_accuracy::{mag_cases, run_mag_case};
    // The targets, judged against the true parameters on the same readings (the
    // accuracy bench gives the figures over 20 seeds: at most 0.14 deg of heading and 0.03 deg
    // of rotation).
    let runs: Vec<_> = mag_cases()
        .into_iter()
        .flat_map(|c| (1..=3).map(move |s| (c.clone(), s)))
        .collect();
    let results: Vec<_> = runs.par_iter().map(|(c, s)| run_mag_case(c, *s)).collect();
    for r in &results {
        assert!(r.error.is_none(), "{}/{}: {:?}", r.case, r.seed, r.error);
        let heading_limit = if r.disturbed > 0 { 0.7 } else { 0.5 };
        assert!(r.heading_vs_truth_deg <= heading_limit, "{r:?}");
        assert!(r.rotation_error_deg <= 0.2, "{r:?}");
        assert!(
            (r.norm_spread_percent - r.norm_spread_truth_percent).abs() <= 0.3,
            "{r:?}"
        );
        // Every pose near iron found, and no other left out.
        assert_eq!(
            (r.left_out_disturbed, r.left_out),
            (r.disturbed, r.disturbed),
            "{r:?}"
        );
        // Uncalibrated, the heading is off by tens of degrees.
        assert!(r.heading_uncalibrated_rms_deg > 10.0, "{r:?}");
    }
}
