//! Accuracy of the calibration on simulated sessions with known truth, against the targets, and
//! of imu_tk2's behaviour (its sample counts and gyroscope spans) on the same data.
//!
//! `cargo bench --bench accuracy` (optionally `-- SEEDS`, default 5).
//!
//! `cargo bench --bench accuracy -- coverage [SEEDS]` (default 30) runs only the coverage sweep
//! instead: seeds 1..=SEEDS spread round-robin over the cases of `coverage_cases`, and for every
//! scale and free misalignment entry of both triads the fraction whose true error lies within 2
//! and within 3 of its reported standard deviations (targets: 90-98 % and at least 99 %), beside
//! the same fractions for the textbook independent-residual sigmas.

use imu_dumper::calib::CalibOptions;
use imu_dumper::eval::accuracy::{
    coverage_cases, imu_tk2_like, normalised_errors, rate_range_cases, run_case, standard_cases,
    CaseResult, Entry, Normalised, Sensor,
};
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let number = args.iter().find_map(|a| a.parse::<u64>().ok());
    if args.iter().any(|a| a == "coverage") {
        coverage(number.unwrap_or(30));
    } else {
        accuracy(number.unwrap_or(5));
    }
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

/// One row of the coverage table: entries, fractions within 2 and 3 sigma (report's and
/// independent-residual sigmas) and the largest normalised error.
fn row(label: &str, zs: &[&Normalised]) {
    let n = zs.len().max(1) as f64;
    let frac = |f: &dyn Fn(&Normalised) -> f64, k: f64| {
        100.0 * zs.iter().filter(|z| f(z).abs() <= k).count() as f64 / n
    };
    let max = |f: &dyn Fn(&Normalised) -> f64| zs.iter().map(|z| f(z).abs()).fold(0.0, f64::max);
    let rms =
        |f: &dyn Fn(&Normalised) -> f64| (zs.iter().map(|z| f(z) * f(z)).sum::<f64>() / n).sqrt();
    let new = |z: &Normalised| z.z;
    let iid = |z: &Normalised| z.z_iid;
    println!(
        "{:<40} {:>5} {:>7.1} {:>7.1} {:>6.2} {:>6.1} | {:>7.1} {:>7.1} {:>6.2} {:>6.1}",
        label,
        zs.len(),
        frac(&new, 2.0),
        frac(&new, 3.0),
        rms(&new),
        max(&new),
        frac(&iid, 2.0),
        frac(&iid, 3.0),
        rms(&iid),
        max(&iid),
    );
}

fn coverage(seeds: u64) {
    let cases = coverage_cases();
    let n_cases = cases.len() as u64;
    let jobs: Vec<(usize, u64)> = (1..=seeds)
        .map(|s| (((s - 1) % n_cases) as usize, s))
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
        "coverage over seeds 1..={seeds} spread over {n_cases} cases: |true error| / sigma per entry"
    );
    println!(
        "{:<40} {:>5} {:>7} {:>7} {:>6} {:>6} | {:>7} {:>7} {:>6} {:>6}",
        "group", "n", "<=2s %", "<=3s %", "rms z", "max z", "iid 2s", "iid 3s", "rms", "max"
    );
    let failed: Vec<String> = results
        .iter()
        .filter_map(|(c, s, r)| {
            r.as_ref()
                .err()
                .map(|e| format!("{} seed {s}: {e}", cases[*c].name))
        })
        .collect();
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
    for (sensor, entry, label) in groups {
        let zs: Vec<&Normalised> = all
            .iter()
            .filter(|(_, z)| z.sensor == sensor && z.entry == entry)
            .map(|(_, z)| *z)
            .collect();
        row(&format!("all cases: {label}"), &zs);
    }
    for (ci, case) in cases.iter().enumerate() {
        for (sensor, entry, label) in groups {
            let zs: Vec<&Normalised> = all
                .iter()
                .filter(|(c, z)| *c == ci && z.sensor == sensor && z.entry == entry)
                .map(|(_, z)| *z)
                .collect();
            row(&format!("{}: {label}", case.name), &zs);
        }
    }
    println!("targets: within 2 sigma 90-98 %, within 3 sigma >= 99 % (left: report's sigmas; right: independent residuals)");
    let mut worst: Vec<(f64, String)> = results
        .iter()
        .filter_map(|(c, s, r)| r.as_ref().ok().map(|v| (cases[*c].name, s, v)))
        .flat_map(|(name, s, v)| {
            v.iter().map(move |z| {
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
    for f in &failed {
        println!("failed: {f}");
    }
}
