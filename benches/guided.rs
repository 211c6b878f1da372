//! Guided against unguided calibration sessions on the simulator (`eval::guided`): poses and
//! session time until the live figures meet their targets, and the true errors at that stop.
//!
//! `cargo bench --bench guided` (optionally `-- SEEDS`, default 10; seeds 1..=SEEDS; and
//! `lndet` for the planner's all-parameter accelerometer term, `info`, `balance` or `off` for its
//! gyroscope term, `w=WEIGHT` for its weight, `min=POSES`, `max=POSES`, `acc=PPM`, `gyr=PPM`
//! for the stop rule, `perfect` for a person who follows every suggestion exactly, to compare).
//!
//! Guided: 50 s still, then a simulated person follows the pose guide (through the real pose
//! tracker), 3 s holds; from the 10th pose on the session so far is assessed after each pose
//! (`calib::live::assess`, default options) and it stops when both sensors' largest scale
//! sigma are within the targets with at least `min_poses` poses, or at `max_poses`. Unguided:
//! today's 40 random poses, cut after each hold and assessed by the same rule, and in full.
//! The goal lines are printed, not asserted: the sigmas are stop criteria whose honesty is
//! being improved separately, so the figures are reported as they are.

use imu_dumper::eval::guided::{
    run_guided, run_unguided, GuidedRun, SessionResult, Stop, FIRST_ASSESS,
};
use imu_dumper::recorder::guide::{AccTerm, GyroTerm};
use imu_dumper::recorder::target::Targets;
use rayon::prelude::*;

fn opt(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.0}"))
}

fn stop_mark(r: &SessionResult) -> &'static str {
    match r.stop {
        Stop::TargetsMet => "met",
        Stop::OutOfPoses => "out",
        Stop::CoverageGood => "cov",
    }
}

fn main() {
    let seeds: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(10);
    let mut run = GuidedRun::default();
    for a in std::env::args().skip(1) {
        match a.as_str() {
            "balance" => run.planner.gyro = GyroTerm::Balance,
            "off" => run.planner.gyro = GyroTerm::Off,
            "info" => run.planner.gyro = GyroTerm::Information,
            "lndet" => run.planner.acc = AccTerm::LnDet,
            "perfect" => {
                run.person.ignore_prob = 0.0;
                run.person.axis_tilt_deg = 0.0;
                run.person.angle_sd_deg = 0.0;
            }
            m if m.starts_with("max=") => {
                if let Ok(v) = m[4..].parse() {
                    run.targets.max_poses = v;
                }
            }
            m if m.starts_with("min=") => {
                if let Ok(v) = m[4..].parse() {
                    run.targets.min_poses = v;
                }
            }
            a if a.starts_with("acc=") => {
                if let Ok(v) = a[4..].parse() {
                    run.targets.acc_scale_ppm = v;
                }
            }
            g if g.starts_with("gyr=") => {
                if let Ok(v) = g[4..].parse() {
                    run.targets.gyr_scale_ppm = v;
                }
            }
            w if w.starts_with("w=") => {
                if let Ok(v) = w[2..].parse() {
                    run.planner.gyro_weight = v;
                }
            }
            _ => {}
        }
    }
    println!("planner: {:?}", run.planner);
    println!("person: {:?}", run.person);
    let t: Targets = run.targets;
    println!(
        "guided vs unguided over seeds 1..={seeds}, {} Hz, MPU-9250-like units (sim::unit_of_seed)",
        imu_dumper::eval::guided::RATE_HZ
    );
    println!(
        "targets: acc scale sigma <= {:.0} ppm, gyr scale sigma <= {:.0} ppm, at least {} poses, at most {} (assessed from pose {})",
        t.acc_scale_ppm, t.gyr_scale_ppm, t.min_poses, t.max_poses, FIRST_ASSESS
    );
    let rows: Vec<(SessionResult, SessionResult, SessionResult)> = (1..=seeds)
        .into_par_iter()
        .map(|s| {
            let g = run_guided(&run, s);
            let (u, f) = run_unguided(&run, s);
            (g, u, f)
        })
        .collect();
    println!(
        "{:>4} | {:>5} {:>6} {:>4} {:>6} {:>6} {:>7} {:>7} {:>4} | {:>5} {:>6} {:>4} {:>6} {:>6} {:>7} {:>7} | {:>7} {:>7}",
        "seed", "poses", "time", "stop", "sa", "sg", "acc ppm", "gyr ppm", "foll",
        "poses", "time", "stop", "sa", "sg", "acc ppm", "gyr ppm", "acc 40", "gyr 40"
    );
    println!(
        "{:>4} | {:^55} | {:^48} | {:^15}",
        "", "guided", "unguided, same stop rule", "unguided 40"
    );
    for (g, u, f) in &rows {
        let (ga, gg) = g.scale_errors_ppm();
        let (ua, ug) = u.scale_errors_ppm();
        let (fa, fg) = f.scale_errors_ppm();
        println!(
            "{:>4} | {:>5} {:>6.0} {:>4} {:>6} {:>6} {:>7.0} {:>7.0} {:>4} | {:>5} {:>6.0} {:>4} {:>6} {:>6} {:>7.0} {:>7.0} | {:>7.0} {:>7.0}",
            g.seed, g.poses, g.session_s, stop_mark(g), opt(g.acc_sigma_ppm), opt(g.gyr_sigma_ppm), ga, gg, g.followed,
            u.poses, u.session_s, stop_mark(u), opt(u.acc_sigma_ppm), opt(u.gyr_sigma_ppm), ua, ug,
            fa, fg
        );
        for (name, r) in [("guided", g), ("unguided", u), ("unguided 40", f)] {
            if let Some(e) = &r.error {
                println!("     seed {}: {name}: calibration failed: {e}", r.seed);
            }
            if r.truth_fallbacks > 0 {
                println!(
                    "     seed {}: {name}: {} gravity directions from the truth",
                    r.seed, r.truth_fallbacks
                );
            }
        }
    }
    println!("(sa, sg: largest scale sigma of acc / gyr at the stop, ppm; acc/gyr ppm: largest true scale error of the calibration at the stop; foll: poses where the person followed the advice; stop: met = targets met, out = out of poses)");
    let n = rows.len().max(1) as f64;
    let mean = |f: &dyn Fn(&(SessionResult, SessionResult, SessionResult)) -> f64| {
        rows.iter().map(f).sum::<f64>() / n
    };
    let worst = |f: &dyn Fn(&(SessionResult, SessionResult, SessionResult)) -> f64| {
        // NaN (a failed calibration) counts as the worst.
        rows.iter().map(f).fold(
            0.0,
            |m: f64, v| if v.is_nan() { f64::INFINITY } else { m.max(v) },
        )
    };
    let g_poses = mean(&|r| r.0.poses as f64);
    let u_poses = mean(&|r| r.1.poses as f64);
    println!("summary:");
    println!(
        "  poses until stop: guided mean {:.1} (max {:.0}), unguided mean {:.1} (max {:.0}); guided / 40 = {:.2}",
        g_poses,
        worst(&|r| r.0.poses as f64),
        u_poses,
        worst(&|r| r.1.poses as f64),
        g_poses / 40.0
    );
    println!(
        "  session time until stop: guided mean {:.0} s, unguided mean {:.0} s; unguided 40 poses: {:.0} s",
        mean(&|r| r.0.session_s),
        mean(&|r| r.1.session_s),
        mean(&|r| r.2.session_s)
    );
    println!(
        "  targets met: guided {} of {}, unguided (within 40 poses) {} of {}",
        rows.iter().filter(|r| r.0.stop == Stop::TargetsMet).count(),
        rows.len(),
        rows.iter().filter(|r| r.1.stop == Stop::TargetsMet).count(),
        rows.len()
    );
    let (gwa, gwg) = (
        worst(&|r| r.0.scale_errors_ppm().0),
        worst(&|r| r.0.scale_errors_ppm().1),
    );
    let (uwa, uwg) = (
        worst(&|r| r.1.scale_errors_ppm().0),
        worst(&|r| r.1.scale_errors_ppm().1),
    );
    let (fwa, fwg) = (
        worst(&|r| r.2.scale_errors_ppm().0),
        worst(&|r| r.2.scale_errors_ppm().1),
    );
    println!("  largest true scale error over seeds, acc / gyr ppm: guided at stop {gwa:.0} / {gwg:.0}, unguided at stop {uwa:.0} / {uwg:.0}, unguided 40 poses {fwa:.0} / {fwg:.0}");
    let rms = |f: &dyn Fn(&(SessionResult, SessionResult, SessionResult)) -> f64| {
        (rows.iter().map(|r| f(r).powi(2)).sum::<f64>() / n).sqrt()
    };
    println!(
        "  rms over seeds of the largest true scale error, acc / gyr ppm: guided at stop {:.0} / {:.0}, unguided at stop {:.0} / {:.0}, unguided 40 poses {:.0} / {:.0}",
        rms(&|r| r.0.scale_errors_ppm().0),
        rms(&|r| r.0.scale_errors_ppm().1),
        rms(&|r| r.1.scale_errors_ppm().0),
        rms(&|r| r.1.scale_errors_ppm().1),
        rms(&|r| r.2.scale_errors_ppm().0),
        rms(&|r| r.2.scale_errors_ppm().1)
    );
    let within_g = rows.iter().filter(|r| r.0.truth_within(&t)).count();
    let within_u = rows.iter().filter(|r| r.1.truth_within(&t)).count();
    let within_f = rows.iter().filter(|r| r.2.truth_within(&t)).count();
    println!(
        "  truth within targets (acc <= {:.0}, gyr <= {:.0} ppm): guided {within_g} of {}, unguided at stop {within_u}, unguided 40 poses {within_f}",
        t.acc_scale_ppm, t.gyr_scale_ppm, rows.len()
    );
    let pass = |ok: bool| if ok { "PASS" } else { "FAIL" };
    // One figure for the stop and the report: the live sigma that stopped a session against
    // the report's for the same samples.
    let gap = rows
        .iter()
        .filter(|r| r.0.stop == Stop::TargetsMet)
        .flat_map(|r| {
            [
                (r.0.acc_sigma_ppm, r.0.report_acc_sigma_ppm),
                (r.0.gyr_sigma_ppm, r.0.report_gyr_sigma_ppm),
            ]
        })
        .map(|(a, b)| match (a, b) {
            (Some(a), Some(b)) => (a - b).abs(),
            _ => f64::INFINITY,
        })
        .fold(0.0, f64::max);
    println!(
        "{} the stop's sigma is the report's for the same samples (largest difference {gap:.3} ppm)",
        pass(gap <= 1e-6)
    );
    let stopped = rows.iter().filter(|r| r.0.stop == Stop::TargetsMet).count();
    let need_stop = (rows.len() * 9).div_ceil(10);
    println!(
        "{} guided sessions stopped by the targets before the most poses ({}): {stopped} of {} (>= {need_stop})",
        pass(stopped >= need_stop),
        t.max_poses,
        rows.len()
    );
    let within_twice = rows
        .iter()
        .filter(|r| {
            let (a, g) = r.0.scale_errors_ppm();
            a <= 2.0 * t.acc_scale_ppm && g <= 2.0 * t.gyr_scale_ppm
        })
        .count();
    let need_twice = rows.len().saturating_sub(rows.len().div_ceil(20));
    println!(
        "{} guided largest true scale error within twice the targets on {within_twice} of {} seeds (>= {need_twice})",
        pass(within_twice >= need_twice),
        rows.len()
    );
    println!(
        "{} guided largest true scale error at the stop <= unguided 40 poses (acc {gwa:.0} <= {fwa:.0}, gyr {gwg:.0} <= {fwg:.0})",
        pass(gwa <= fwa && gwg <= fwg)
    );
    let max_poses = worst(&|r| r.0.poses as f64);
    println!(
        "{} guided poses <= 60 % of 40 (mean {g_poses:.1}, max {max_poses:.0} <= 24)",
        pass(max_poses <= 24.0)
    );
    let need = (rows.len() * 9).div_ceil(10);
    println!(
        "{} guided truth within targets on >= {need} of {} seeds ({within_g})",
        pass(within_g >= need),
        rows.len()
    );
}
