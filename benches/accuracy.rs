//! Accuracy of the calibration on simulated sessions with known truth, against the targets, and
//! of imu_tk2's behaviour (its sample counts and gyroscope spans) on the same data.
//!
//! `cargo bench --bench accuracy` (optionally `-- SEEDS`, default 20).
//!
//! `cargo bench --bench accuracy -- coverage [SEEDS]` (default 100) runs only the coverage
//! sweep instead: seeds 1..=SEEDS of every case of `coverage_cases` and `few_pose_cases`, and
//! for every scale and free misalignment entry of both triads the fraction whose true error
//! lies within 2 and within 3 of its reported standard deviations (targets: 90-98 % and at
//! least 99 %), beside the same fractions for the textbook independent-residual sigmas, pooled
//! over the cases of 24-40 poses, over those of 10-15, and per case.
//!
//! `cargo bench --bench accuracy -- magnetometer [SEEDS]` (default 20; the default run prints
//! it too) runs the magnetometer's cases (`mag_cases`: 40 poses, AK8963-like, without and with
//! three poses near iron): per case the largest and median over the seeds of the heading's
//! RMS difference from the true parameters' on a test recording, of the rotation error, and of
//! the calibrated norm's spread over the truth's; the true parameters' and the uncalibrated
//! heading RMS; and the disturbed poses found.
//!
//! `cargo bench --bench accuracy -- rotation [SEEDS]` (default 20) runs only the sweep of the
//! rotation size between poses (`rotation_cases`): per case its move speed (the fastest true
//! rate of the session), the largest errors over the seeds as in the default table, the median
//! of the largest gyroscope scale error with a 95 % interval of the median (order statistics),
//! that median over the one of its reference (same rate and gyroscope, 60-85 deg poses, 1-2 s
//! moves), the clipped samples and the seeds whose calibration warned of clipping.

use imu_dumper::calib::CalibOptions;
use imu_dumper::eval::accuracy::{
    coverage_cases, few_pose_cases, imu_tk2_like, normalised_errors, rate_range_cases,
    rotation_cases, rotation_reference, run_case, standard_cases, CaseResult, Entry, Normalised,
    Sensor,
};
use imu_dumper::eval::mag_accuracy::{mag_cases, run_mag_case, MagCaseResult};
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = args.iter().find_map(|a| a.parse::<u64>().ok());
    if args.iter().any(|a| a == "coverage") {
        coverage(number.unwrap_or(100));
    } else if args.iter().any(|a| a == "rotation") {
        rotation(number.unwrap_or(20));
    } else if args.iter().any(|a| a == "magnetometer") {
        magnetometer(number.unwrap_or(20));
    } else {
        accuracy(number.unwrap_or(20));
        magnetometer(number.unwrap_or(20));
    }
}

fn magnetometer(seeds: u64) {
    println!("magnetometer over seeds 1..={seeds}: largest (median) over the seeds");
    println!(
        "{:<24} {:>17} {:>17} {:>17} {:>11} {:>9} {:>11} {:>7}",
        "case",
        "heading vs truth",
        "rotation err",
        "norm spread diff",
        "truth rms",
        "uncal",
        "left out",
        "failed"
    );
    for case in mag_cases() {
        let results: Vec<MagCaseResult> = (1..=seeds)
            .into_par_iter()
            .map(|s| run_mag_case(&case, s))
            .collect();
        let ok: Vec<&MagCaseResult> = results.iter().filter(|r| r.error.is_none()).collect();
        let stat = |f: &dyn Fn(&MagCaseResult) -> f64| {
            let mut v: Vec<f64> = ok.iter().map(|r| f(r)).collect();
            v.sort_by(f64::total_cmp);
            let max = v.last().copied().unwrap_or(f64::NAN);
            let med = v.get(v.len() / 2).copied().unwrap_or(f64::NAN);
            (max, med)
        };
        let h = stat(&|r| r.heading_vs_truth_deg);
        let rot = stat(&|r| r.rotation_error_deg);
        let n = stat(&|r| (r.norm_spread_percent - r.norm_spread_truth_percent).abs());
        let truth = stat(&|r| r.heading_truth_rms_deg);
        let raw = stat(&|r| r.heading_uncalibrated_rms_deg);
        let found: usize = ok.iter().map(|r| r.left_out_disturbed).sum();
        let left: usize = ok.iter().map(|r| r.left_out).sum();
        let disturbed: usize = ok.iter().map(|r| r.disturbed).sum();
        println!(
            "{:<24} {:>7.3} ({:.3}) deg {:>7.3} ({:.3}) deg {:>8.3} ({:.3}) % {:>7.2} deg {:>5.1} deg {:>4}/{:<3}{:>3} {:>7}",
            case.name,
            h.0,
            h.1,
            rot.0,
            rot.1,
            n.0,
            n.1,
            truth.1,
            raw.1,
            found,
            disturbed,
            left - found,
            results.len() - ok.len()
        );
        for r in results.iter().filter(|r| r.error.is_some()) {
            println!("  seed {}: {}", r.seed, r.error.as_deref().unwrap_or(""));
        }
    }
    println!("targets: heading vs truth <= 0.5 deg rms (<= 0.7 with poses near iron), rotation <= 0.2 deg, norm spread within 0.3 % of the truth's");
    println!("(truth rms: median heading error RMS of the true parameters, the noise and the gyroscope's drift; uncal: median uncalibrated; left out: disturbed poses found / disturbed, then undisturbed poses left out)");
}

fn accuracy(seeds: u64) {
    println!("accuracy over seeds 1..={seeds}, maximum over seeds and axes");
    println!(
        "{:<26} {:<10} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>8}",
        "case", "method", "acc ppm", "acc deg", "gyr ppm", "gyr deg", "G err", "orient x", "failed"
    );
    for case in standard_cases().into_iter().chain(rate_range_cases()) {
        for (method, opts) in [
            ("ours", CalibOptions::default()),
            ("imu_tk2", imu_tk2_like()),
        ] {
            let results: Vec<CaseResult> = (1..=seeds)
                .into_par_iter()
                .map(|s| run_case(&case, s, &opts))
                .collect();
            let ok: Vec<&CaseResult> = results.iter().filter(|r| r.error.is_none()).collect();
            let max = |f: &dyn Fn(&CaseResult) -> f64| ok.iter().map(|r| f(r)).fold(0.0, f64::max);
            println!(
                "{:<26} {:<10} {:>9.0} {:>9.4} {:>9.0} {:>9.4} {:>9.4} {:>10.2} {:>8}",
                case.name,
                method,
                max(&|r| r.acc.max_scale_ppm()),
                max(&|r| r.acc.max_misalignment_deg),
                max(&|r| r.gyr.max_scale_ppm()),
                max(&|r| r.gyr.max_misalignment_deg),
                max(&|r| r.gyr_g_error),
                max(&|r| r.orientation_deg / r.orientation_truth_deg),
                results.len() - ok.len()
            );
        }
    }
    println!("targets: acc <= 170 ppm, <= 0.02 deg; gyr <= 500 ppm, <= 0.05 deg; orientation <= 2.5x truth");
    println!("(G err: largest entry error of G, gyro counts per m/s^2; orient x: closed-loop orientation error over that of the true parameters)");
}

/// The median of `v` and a distribution-free interval of about 95 % for it: the order
/// statistics `k` and `n + 1 - k` with `k` the largest such that `P(Bin(n, 1/2) < k) <= 2.5 %`.
fn median_interval(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    // Binomial(n, 1/2) cumulative probabilities, from the exact terms.
    let mut cdf = 0.0;
    let mut term = 0.5f64.powi(n as i32);
    let mut k = 0;
    for i in 0..n {
        cdf += term;
        if cdf > 0.025 {
            break;
        }
        k = i + 1;
        term *= (n - i) as f64 / (i + 1) as f64;
    }
    let k = k.max(1);
    (med, v[k - 1], v[n - k])
}

fn rotation(seeds: u64) {
    let cases = rotation_cases();
    let jobs: Vec<(usize, u64)> = (0..cases.len())
        .flat_map(|c| (1..=seeds).map(move |s| (c, s)))
        .collect();
    let results: Vec<CaseResult> = jobs
        .par_iter()
        .map(|&(c, s)| run_case(&cases[c], s, &CalibOptions::default()))
        .collect();
    let of_case = |c: usize| -> Vec<&CaseResult> {
        results.iter().filter(|r| r.case == cases[c].name).collect()
    };
    let median_gyr = |c: usize| {
        let ok: Vec<f64> = of_case(c)
            .iter()
            .filter(|r| r.error.is_none())
            .map(|r| r.gyr.max_scale_ppm())
            .collect();
        median_interval(ok)
    };
    println!("rotation size between poses over seeds 1..={seeds}: maximum over seeds and axes, median of the largest gyro scale error");
    println!(
        "{:<36} {:>6} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>13} {:>6} {:>8} {:>6} {:>6}",
        "case",
        "rate",
        "angles",
        "peak d/s",
        "acc ppm",
        "acc deg",
        "gyr ppm",
        "gyr deg",
        "gyr med ppm",
        "x ref",
        "clipped",
        "warned",
        "failed"
    );
    for (ci, case) in cases.iter().enumerate() {
        let rs = of_case(ci);
        let ok: Vec<&&CaseResult> = rs.iter().filter(|r| r.error.is_none()).collect();
        let max = |f: &dyn Fn(&CaseResult) -> f64| ok.iter().map(|r| f(r)).fold(0.0, f64::max);
        let (med, lo, hi) = median_gyr(ci);
        let ratio = rotation_reference(&cases, case)
            .and_then(|r| cases.iter().position(|c| c.name == r.name))
            .map_or(f64::NAN, |r| med / median_gyr(r).0);
        let warned = ok
            .iter()
            .filter(|r| r.warnings.iter().any(|w| w.contains("clipped")))
            .count();
        println!(
            "{:<36} {:>6.0} {:>9} {:>8.0} {:>8.0} {:>8.4} {:>8.0} {:>8.4} {:>4.0} {:>8} {:>6.2} {:>8} {:>6} {:>6}",
            case.name,
            case.rate_hz,
            format!("{:.0}-{:.0}", case.min_angle_deg, case.max_angle_deg),
            rs.iter().map(|r| r.peak_rate_dps).fold(0.0, f64::max),
            max(&|r| r.acc.max_scale_ppm()),
            max(&|r| r.acc.max_misalignment_deg),
            max(&|r| r.gyr.max_scale_ppm()),
            max(&|r| r.gyr.max_misalignment_deg),
            med,
            format!("[{lo:.0}-{hi:.0}]"),
            ratio,
            rs.iter().map(|r| r.clipped_samples).sum::<usize>(),
            warned,
            rs.len() - ok.len()
        );
    }
    println!("(peak d/s: fastest true rate over the seeds; gyr med ppm [95 % interval of the median]; x ref: median over its reference's, same rate and gyroscope with 60-85 deg poses and 1-2 s moves; clipped: samples over all seeds; warned: seeds whose calibration warned of clipping)");
    for r in results.iter().filter(|r| r.error.is_some()) {
        println!(
            "failed: {} seed {}: {}",
            r.case,
            r.seed,
            r.error.as_deref().unwrap_or("")
        );
    }
}

/// One row of the coverage table: entries, fractions within 2 and 3 sigma (report's and
/// independent-residual sigmas), the largest normalised error, the median ratio of the
/// report's sigma to the independent-residual one, and the entries the report leaves without
/// a sigma (too few degrees of freedom).
fn row(label: &str, zs: &[&Normalised]) {
    let stated: Vec<&&Normalised> = zs.iter().filter(|z| z.z.is_finite()).collect();
    let n = stated.len().max(1) as f64;
    let frac = |k: f64| 100.0 * stated.iter().filter(|z| z.z.abs() <= k).count() as f64 / n;
    let max = stated.iter().map(|z| z.z.abs()).fold(0.0, f64::max);
    let rms = (stated.iter().map(|z| z.z * z.z).sum::<f64>() / n).sqrt();
    let ni = zs.len().max(1) as f64;
    let frac_iid = |k: f64| 100.0 * zs.iter().filter(|z| z.z_iid.abs() <= k).count() as f64 / ni;
    let rms_iid = (zs.iter().map(|z| z.z_iid * z.z_iid).sum::<f64>() / ni).sqrt();
    let first: Vec<&&Normalised> = zs.iter().filter(|z| z.z_first.is_finite()).collect();
    let nf = first.len().max(1) as f64;
    let frac_first =
        |k: f64| 100.0 * first.iter().filter(|z| z.z_first.abs() <= k).count() as f64 / nf;
    let mut ratios: Vec<f64> = stated
        .iter()
        .filter(|z| z.z != 0.0)
        .map(|z| z.z_iid / z.z)
        .collect();
    ratios.sort_by(f64::total_cmp);
    let ratio = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    println!(
        "{:<40} {:>5} {:>7.1} {:>7.1} {:>6.2} {:>6.1} {:>7.2} {:>6} | {:>7.1} {:>7.1} | {:>7.1} {:>7.1} {:>6.2}",
        label,
        stated.len(),
        frac(2.0),
        frac(3.0),
        rms,
        max,
        ratio,
        zs.len() - stated.len(),
        frac_first(2.0),
        frac_first(3.0),
        frac_iid(2.0),
        frac_iid(3.0),
        rms_iid,
    );
}

fn coverage(per_case: u64) {
    let main_cases = coverage_cases();
    let few = few_pose_cases();
    let n_main = main_cases.len();
    let cases: Vec<_> = main_cases.into_iter().chain(few).collect();
    let jobs: Vec<(usize, u64)> = (0..cases.len())
        .flat_map(|c| (1..=per_case).map(move |s| (c, s)))
        .collect();
    let results: Vec<(usize, u64, Result<Vec<Normalised>, String>)> = jobs
        .par_iter()
        .map(|&(c, s)| {
            (
                c,
                s,
                normalised_errors(&cases[c], s, &CalibOptions::default()),
            )
        })
        .collect();
    println!(
        "coverage over seeds 1..={per_case} of each of {} cases: |true error| / sigma per entry",
        cases.len()
    );
    println!(
        "{:<40} {:>5} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6} | {:>7} {:>7} | {:>7} {:>7} {:>6}",
        "group",
        "n",
        "<=2s %",
        "<=3s %",
        "rms z",
        "max z",
        "s/iid",
        "undet",
        "1st 2s",
        "1st 3s",
        "iid 2s",
        "iid 3s",
        "rms"
    );
    let all: Vec<(usize, &Normalised)> = results
        .iter()
        .filter_map(|(c, _, r)| r.as_ref().ok().map(|v| (*c, v)))
        .flat_map(|(c, v)| v.iter().map(move |z| (c, z)))
        .collect();
    let groups = [
        (Sensor::Acc, Entry::Scale, "acc scale"),
        (Sensor::Acc, Entry::Misalignment, "acc misalignment"),
        (Sensor::Gyr, Entry::Scale, "gyr scale"),
        (Sensor::Gyr, Entry::Misalignment, "gyr misalignment"),
    ];
    let pooled = |label: &str, in_pool: &dyn Fn(usize) -> bool| {
        for (sensor, entry, what) in groups {
            let zs: Vec<&Normalised> = all
                .iter()
                .filter(|(c, z)| in_pool(*c) && z.sensor == sensor && z.entry == entry)
                .map(|(_, z)| *z)
                .collect();
            row(&format!("{label}: {what}"), &zs);
        }
    };
    pooled(&format!("{n_main} cases of 24-40 poses"), &|c| c < n_main);
    pooled("10-15 poses", &|c| c >= n_main);
    for (ci, case) in cases.iter().enumerate() {
        pooled(case.name, &|c| c == ci);
    }
    println!("targets: within 2 sigma 90-98 %, within 3 sigma >= 99 % (left: report's sigmas; 1st: the same before the small-sample factor; right: independent residuals)");
    println!("(s/iid: median of the report's sigma over the independent-residual one; undet: entries the report gives no sigma)");
    let mut worst: Vec<(f64, String)> = results
        .iter()
        .filter_map(|(c, s, r)| r.as_ref().ok().map(|v| (cases[*c].name, s, v)))
        .flat_map(|(name, s, v)| {
            v.iter().filter(|z| z.z.is_finite()).map(move |z| {
                (
                    z.z.abs(),
                    format!(
                        "{} seed {s}: {:?} {:?} z = {:.2} (iid {:.2})",
                        name, z.sensor, z.entry, z.z, z.z_iid
                    ),
                )
            })
        })
        .collect();
    worst.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (_, w) in worst.iter().take(8) {
        println!("largest: {w}");
    }
    let mut failed = vec![0usize; cases.len()];
    for (c, _, r) in &results {
        if r.is_err() {
            failed[*c] += 1;
        }
    }
    for (case, f) in cases.iter().zip(&failed) {
        if *f > 0 {
            let first = results
                .iter()
                .find_map(|(c, s, r)| {
                    (cases[*c].name == case.name)
                        .then(|| r.as_ref().err().map(|e| format!("seed {s}: {e}")))
                        .flatten()
                })
                .unwrap_or_default();
            println!(
                "failed: {} of {per_case} sessions of {} (first: {first})",
                f, case.name
            );
        }
    }
}
