//! `imu-dumper evaluate` end to end, without hardware: `simulate` writes calibration and
//! closed-loop test recordings of one simulated unit (`--unit-seed`) with its true parameters,
//! and the evaluation must rank the truth at the noise floor, a deliberately wrong calibration
//! clearly worse, and a real calibration close to the truth.

use std::path::Path;
use std::process::Command;

use imu_dumper::io::params::{load_calibration, save_calibration};

mod common;
use common::{arg as p, run_ok as run, BIN};

fn simulate(dir: &Path, name: &str, session: &str, seed: u64) {
    let d = dir.join(name);
    run(&[
        "simulate",
        "--session",
        session,
        "--seed",
        &seed.to_string(),
        "--unit-seed",
        "5",
        "--truth",
        "--acc-file",
        &p(&d.join("acc.txt")),
        "--gyr-file",
        &p(&d.join("gyr.txt")),
    ]);
}

#[test]
fn truth_scores_at_the_noise_floor_a_2_percent_gyro_error_clearly_worse() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let dir = tmp.path();
    simulate(dir, "test1", "test", 11);
    simulate(dir, "test2", "test", 12);
    simulate(dir, "trial1", "calibration", 21);
    // The same unit throughout: every truth file is the same calibration.
    let truth = load_calibration(
        &dir.join("test1/acc.txt.truth"),
        &dir.join("test1/gyr.txt.truth"),
    )
    .expect("truth");
    let truth2 = load_calibration(
        &dir.join("trial1/acc.txt.truth"),
        &dir.join("trial1/gyr.txt.truth"),
    )
    .expect("truth");
    assert_eq!(truth.gyr.scale, truth2.gyr.scale, "one simulated unit");
    let mut wrong = truth;
    wrong.gyr.scale.z *= 1.02;
    std::fs::create_dir_all(dir.join("wrong")).expect("mkdir");
    save_calibration(
        &dir.join("wrong/acc.params"),
        &dir.join("wrong/gyr.params"),
        &wrong,
    )
    .expect("save");
    std::fs::create_dir_all(dir.join("truth")).expect("mkdir");
    save_calibration(
        &dir.join("truth/acc.params"),
        &dir.join("truth/gyr.params"),
        &truth,
    )
    .expect("save");
    let json = dir.join("eval.json");
    let csv = dir.join("eval.csv");
    let plots = dir.join("plots");
    let out = run(&[
        "evaluate",
        "--params",
        &p(&dir.join("truth/acc.params")),
        &p(&dir.join("truth/gyr.params")),
        "--params",
        &p(&dir.join("wrong/acc.params")),
        &p(&dir.join("wrong/gyr.params")),
        "--calib",
        &p(&dir.join("trial1/acc.txt")),
        &p(&dir.join("trial1/gyr.txt")),
        "--option-sets",
        "base,opt_gyr_b",
        "--test",
        &p(&dir.join("test1/acc.txt")),
        &p(&dir.join("test1/gyr.txt")),
        "--test",
        &p(&dir.join("test2/acc.txt")),
        &p(&dir.join("test2/gyr.txt")),
        "--json",
        &p(&json),
        "--csv",
        &p(&csv),
        "--plots",
        &p(&plots),
        // The simulated MPU-9250's datasheet: +-4 g, +-1000 deg/s.
        "--baseline-acc-counts-per-g",
        "8192",
        "--baseline-gyr-full-scale-dps",
        "1000",
    ]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("uncalibrated") && table.contains("opt_gyr_b"),
        "{table}"
    );

    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    let rows = doc["rows"].as_array().expect("rows");
    // (2 given + 1 trial x 2 option sets) x 2 tests x 2 policies, plus the baseline's 2 x 2.
    assert_eq!(rows.len(), 4 * 2 * 2 + 2 * 2);
    assert_eq!(
        rows[0]["option_set"], "uncalibrated",
        "the baseline comes first"
    );
    let errs = |trial: &str, set: &str, key: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| r["trial"] == trial && r["option_set"] == set)
            .map(|r| r[key].as_f64().expect("number"))
            .collect()
    };
    let max = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::max);
    let min = |v: &[f64]| v.iter().copied().fold(f64::NAN, f64::min);
    let truth_o = errs("truth", "given", "orientation_error_deg");
    let wrong_o = errs("wrong", "given", "orientation_error_deg");
    let cal_o = errs("trial1", "base", "orientation_error_deg");
    let base_o = errs("-", "uncalibrated", "orientation_error_deg");
    assert_eq!(truth_o.len(), 4);
    // Noise floor of the simulated MPU-9250 over a 96 s test: 0.3-0.9 deg (see
    // eval::closed_loop's tests); 2 % on z over two z turns: about 14 deg.
    assert!(max(&truth_o) < 1.5, "truth {truth_o:?}");
    assert!(
        min(&wrong_o) > 5.0 * max(&truth_o),
        "wrong {wrong_o:?} vs truth {truth_o:?}"
    );
    // A real calibration (gyro scale within a few hundred ppm) stays near the truth...
    assert!(max(&cal_o) < max(&truth_o) + 1.0, "calibrated {cal_o:?}");
    // ... and the datasheet baseline (gain errors up to 1.5 %, axis tilts) does not.
    assert!(
        min(&base_o) > max(&cal_o),
        "baseline {base_o:?} vs calibrated {cal_o:?}"
    );
    let truth_v = errs("truth", "given", "velocity_error_mps");
    let base_v = errs("-", "uncalibrated", "velocity_error_mps");
    assert!(max(&truth_v) < 0.2, "{truth_v:?}");
    assert!(
        min(&base_v) > 10.0 * max(&truth_v),
        "{base_v:?} vs {truth_v:?}"
    );
    // Both bias policies for every row.
    for policy in ["Calibration", "TestInitialStill"] {
        assert_eq!(
            rows.iter().filter(|r| r["bias_policy"] == policy).count(),
            10
        );
    }

    let csv_text = std::fs::read_to_string(&csv).expect("csv");
    assert_eq!(csv_text.lines().count(), rows.len() + 1);
    assert!(csv_text.starts_with("trial,option_set,test,bias_policy,"));
    for f in [
        "errors_by_trial_calibration_bias.svg",
        "errors_by_trial_test_bias.svg",
        "errors_by_option_set_calibration_bias.svg",
        "errors_by_option_set_test_bias.svg",
        "parameters.svg",
    ] {
        let svg = std::fs::read_to_string(plots.join(f)).expect(f);
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{f}"
        );
        assert!(!svg.contains("NaN"), "{f}");
    }
}

#[test]
fn an_unknown_option_set_is_named() {
    let tmp = tempfile::tempdir().expect("temp dir");
    simulate(tmp.path(), "t", "test", 1);
    let acc = p(&tmp.path().join("t/acc.txt"));
    let gyr = p(&tmp.path().join("t/gyr.txt"));
    let out = Command::new(BIN)
        .args([
            "evaluate",
            "--calib",
            &acc,
            &gyr,
            "--option-sets",
            "base,opt_gyr_c",
            "--test",
            &acc,
            &gyr,
        ])
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(64),
        "an invalid option value is a usage error (EX_USAGE)"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("opt_gyr_c"), "{err}");
}
