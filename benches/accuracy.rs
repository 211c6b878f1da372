//! Accuracy of the calibration on simulated sessions with known truth, against the targets, and
//! of imu_tk2's behaviour (its sample counts and gyroscope spans) on the same data.
//!
//! `cargo bench --bench accuracy` (optionally `-- SEEDS`, default 5).

use imu_dumper::calib::CalibOptions;
use imu_dumper::eval::accuracy::{
    imu_tk2_like, rate_range_cases, run_case, standard_cases, CaseResult,
};
use rayon::prelude::*;

fn main() {
    let seeds: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(5);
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
