//! The real Xsens recording shipped with IMU-TK, calibrated through the command line with the
//! options of IMU-TK's own example, against what imu_tk2's C++ `test_imu_calib` gives on it
//! (`tests/data/xsens/README.md`). The files are read as vendored, gzip-compressed; the outputs
//! are named for the files without `.gz`.

// Matrix entries are compared by (row, column): index loops say that most plainly.
#![allow(clippy::needless_range_loop)]

use std::path::PathBuf;
use std::process::Command;

use imu_dumper::io::params::load_calibration;

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/xsens")
}

const ARGS: [&str; 8] = [
    "--g_mag=9.81744",
    "--init_interval_duration=50",
    "--gyr_dt=-1",
    "--nominal_1g_norm=4062",
    "--min_num_intervals=12",
    "--interval_n_samples=100",
    "--max_iter=500",
    "--init_acc_bias=32768",
];

/// Run `calibrate` on the Xsens files with `args` into a temporary folder; returns the folder
/// (kept alive by the caller) and the calibration read back from the parameter files.
fn calibrate_xsens(args: &[&str]) -> (tempfile::TempDir, imu_dumper::calib::Calibration) {
    let (dir, cal, _) = calibrate_xsens_logged(args);
    (dir, cal)
}

/// [`calibrate_xsens`], with what the run printed on stderr.
fn calibrate_xsens_logged(
    args: &[&str],
) -> (tempfile::TempDir, imu_dumper::calib::Calibration, String) {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = Command::new(env!("CARGO_BIN_EXE_imu-dumper"))
        .arg("calibrate")
        .arg(format!(
            "--acc_file={}",
            data_dir().join("xsens_acc.mat.gz").display()
        ))
        .arg(format!(
            "--gyr_file={}",
            data_dir().join("xsens_gyro.mat.gz").display()
        ))
        .args(args)
        .arg("--out-dir")
        .arg(dir.path())
        .arg("--verbose=false")
        .output()
        .expect("run imu-dumper");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cal = load_calibration(
        &dir.path().join("xsens_acc.mat.params"),
        &dir.path().join("xsens_gyro.mat.params"),
    )
    .expect("parameter files");
    (dir, cal, String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn accelerometer_matches_the_cpp_reference_and_gyroscope_is_close() {
    let mut args = ARGS.to_vec();
    args.push("--init_gyr_scale=0.00015979546180888463");
    let (_dir, cal) = calibrate_xsens(&args);

    // imu_tk2 (Ceres 2.1): threshold multiplier 6, 38 intervals.
    let t_ref = [
        [1.0, -0.003359299033, -0.008906394743],
        [0.0, 1.0, -0.02133411939],
        [0.0, 0.0, 1.0],
    ];
    let k_ref = [0.002412784628, 0.002427122796, 0.002411680276];
    let b_ref = [33124.18256, 33275.17943, 32364.41565];
    for r in 0..3 {
        for c in 0..3 {
            let d = (cal.acc.t[(r, c)] - t_ref[r][c]).abs();
            assert!(
                d <= 0.001,
                "acc T[{r}][{c}] {} vs {}",
                cal.acc.t[(r, c)],
                t_ref[r][c]
            );
        }
        let rel = (cal.acc.scale[r] / k_ref[r] - 1.0).abs();
        assert!(
            rel <= 5e-4,
            "acc scale {r}: {} vs {} ({rel:e})",
            cal.acc.scale[r],
            k_ref[r]
        );
        let db = (cal.acc.bias[r] - b_ref[r]).abs();
        assert!(
            db <= 2.0,
            "acc bias {r}: {} vs {}",
            cal.acc.bias[r],
            b_ref[r]
        );
    }

    // The gyroscope bias is the mean of the same initial interval: equal to every printed digit.
    let bg_ref = [32777.13994, 32459.80288, 32511.84746];
    let kg_ref = [0.0002092945259, 0.0002098985397, 0.0002094829842];
    for a in 0..3 {
        assert!((cal.gyr.bias[a] - bg_ref[a]).abs() < 1e-4, "gyr bias {a}");
        // Scale and misalignment come from the refined spans (whole rotations integrated, gravity
        // from the whole still part of each pose) and the bias followed over the holds (imu_tk2
        // keeps the initial interval's): within 0.2 % of imu_tk2 on this recording (measured:
        // up to 0.14 %, about 2 of the reported sigmas, with an 18 % lower residual than the
        // constant bias gives, 0.00365 against 0.00444).
        let rel = (cal.gyr.scale[a] / kg_ref[a] - 1.0).abs();
        assert!(
            rel <= 2e-3,
            "gyr scale {a}: {} vs {} ({rel:e})",
            cal.gyr.scale[a],
            kg_ref[a]
        );
    }
}

fn gyro_residual_rms(extra: &[&str]) -> f64 {
    let mut args = ARGS.to_vec();
    args.extend_from_slice(extra);
    let (dir, _) = calibrate_xsens(&args);
    let text =
        std::fs::read_to_string(dir.path().join("xsens_acc.mat.params.json")).expect("report");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["gyroscope"]["residual_rms"]
        .as_f64()
        .expect("residual_rms")
}

#[test]
fn refined_spans_fit_the_real_rotations_better_than_imu_tk2_spans() {
    // Same 37 pose changes: the gravity directions from the still cores and the whole rotations
    // integrated agree with each other better than imu_tk2's (measured: 0.0044 vs 0.0053).
    let refined = gyro_residual_rms(&[]);
    let legacy = gyro_residual_rms(&["--legacy-spans=true"]);
    assert!(
        refined < 0.9 * legacy,
        "refined {refined} vs imu_tk2 spans {legacy}"
    );
}

#[test]
fn datasheet_free_defaults_calibrate_the_unsigned_counts() {
    // imu_tk2 with its defaults (16384 counts per g, bias 1) fails on this data; here the initial
    // guesses come from the data.
    let (_dir, cal) = calibrate_xsens(&["--g_mag=9.81744"]);
    // Close to the reference with acc_use_means (same physics, all samples of each pose), and
    // the gyroscope to imu_tk2's figures (the first test) within 0.2 %.
    let k_ref = [2.41302e-3, 2.42700e-3, 2.41184e-3];
    let kg_ref = [0.0002092945259, 0.0002098985397, 0.0002094829842];
    for a in 0..3 {
        assert!(
            (cal.acc.scale[a] / k_ref[a] - 1.0).abs() < 2e-4,
            "acc scale {a}"
        );
        assert!(
            (cal.gyr.scale[a] / kg_ref[a] - 1.0).abs() < 2e-3,
            "gyr scale {a}"
        );
    }
}

#[test]
fn turns_of_up_to_179_degrees_are_not_warned_about() {
    // IMU-TK's authors turned the unit by up to 179 deg between poses: 30 of the 37 pose changes
    // exceed imu_tk2's advice of 90 deg, which used to give as many warnings. The whole
    // rotation is integrated and on the simulator such turns cost nothing (`calib::quality`),
    // so none is warned about, on the terminal or in the report, which still lists the angles.
    let (dir, _, stderr) = calibrate_xsens_logged(&["--g_mag=9.81744"]);
    let warn_lines: Vec<&str> = stderr.lines().filter(|l| l.contains("WARN")).collect();
    assert!(warn_lines.iter().all(|l| !l.contains("rotat")), "{stderr}");

    let text =
        std::fs::read_to_string(dir.path().join("xsens_acc.mat.params.json")).expect("report");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let warnings: Vec<&str> = v["quality"]["warnings"]
        .as_array()
        .expect("warnings")
        .iter()
        .filter_map(|w| w.as_str())
        .collect();
    assert!(
        warnings.iter().all(|w| !w.contains("rotat")),
        "{warnings:?}"
    );
    let angles: Vec<f64> = v["gyroscope"]["pose_pairs"]
        .as_array()
        .expect("pose pairs")
        .iter()
        .filter_map(|p| p["angle_deg"].as_f64())
        .collect();
    assert_eq!(angles.len(), 37);
    assert_eq!(
        angles.iter().filter(|a| **a > 90.0).count(),
        30,
        "{angles:?}"
    );
    let max = v["quality"]["max_rotation_deg"]
        .as_f64()
        .expect("max rotation");
    assert!((max - 179.0).abs() < 1.0, "{max}");
}

/// The options of [`ARGS`], for calibrating in process.
fn xsens_options() -> imu_dumper::calib::CalibOptions {
    imu_dumper::calib::CalibOptions {
        g_mag: 9.81744,
        init_interval_duration_s: 50.0,
        gyr_dt_s: None,
        nominal_1g_norm: Some(4062.0),
        min_num_intervals: 12,
        interval_n_samples: Some(100),
        max_iter: 500,
        init_acc_bias: Some(32768.0),
        ..Default::default()
    }
}

/// The recording up to the end of its `n`-th static interval (1-based, the initial one first),
/// as the full calibration found them: the same session as if the recording had stopped there.
fn cut_after_interval(
    rec: &imu_dumper::sample::Recording,
    intervals_s: &[(f64, f64)],
    n: usize,
) -> imu_dumper::sample::Recording {
    let (_, end_s) = intervals_s[n - 1];
    let t_end = rec.t_s[0] + end_s;
    rec.prefix(rec.t_s.partition_point(|t| *t <= t_end))
}

#[test]
fn the_first_24_poses_agree_with_all_of_them_within_3_of_their_sigmas() {
    let (rec, _) = imu_dumper::io::dumper::read_recording(
        &data_dir().join("xsens_acc.mat.gz"),
        &data_dir().join("xsens_gyro.mat.gz"),
    )
    .expect("read the Xsens files");
    let opts = xsens_options();
    let full = imu_dumper::calib::calibrate(&rec, &opts).expect("full calibration");
    assert!(full.static_intervals_s.len() > 25);
    // The initial interval and 24 poses.
    let early_rec = cut_after_interval(&rec, &full.static_intervals_s, 25);
    let early = imu_dumper::calib::calibrate(&early_rec, &opts).expect("calibration of 24 poses");
    let worst = largest_normalised_difference(
        &early,
        &full,
        [
            &early.report.accelerometer.std_dev,
            &early.report.gyroscope.std_dev,
        ],
    );
    // The textbook sigmas (independent residuals), for the record: about 2-3.
    let iid = largest_normalised_difference(
        &early,
        &full,
        [&early.iid_std_dev[0], &early.iid_std_dev[1]],
    );
    eprintln!(
        "largest |early - full| / sigma_early: {:.2} ({}); with the independent-residual sigmas {:.2} ({})",
        worst.0, worst.1, iid.0, iid.1
    );
    assert!(worst.0 < 3.0, "{} differs by {:.2} sigma", worst.1, worst.0);
}

/// The largest `|early - full| / sigma` over the scale and free misalignment entries of both
/// triads, and which entry it is.
fn largest_normalised_difference(
    early: &imu_dumper::calib::Outcome,
    full: &imu_dumper::calib::Outcome,
    sds: [&imu_dumper::calib::report::StdDevJson; 2],
) -> (f64, String) {
    let mut worst = (0.0f64, String::new());
    let triads = [
        (
            "accelerometer",
            &early.calibration.acc,
            &full.calibration.acc,
            sds[0],
        ),
        (
            "gyroscope",
            &early.calibration.gyr,
            &full.calibration.gyr,
            sds[1],
        ),
    ];
    for (name, e, f, sd) in triads {
        for a in 0..3 {
            let s = sd.scale[a].expect("scale sigma");
            let z = (e.scale[a] - f.scale[a]) / s;
            if z.abs() > worst.0 {
                worst = (z.abs(), format!("{name} scale {a}"));
            }
        }
        for r in 0..3 {
            for c in 0..3 {
                let Some(s) = sd.misalignment_rows[r][c].filter(|s| *s > 0.0) else {
                    continue;
                };
                let z = (e.t[(r, c)] - f.t[(r, c)]) / s;
                if z.abs() > worst.0 {
                    worst = (z.abs(), format!("{name} misalignment [{r}][{c}]"));
                }
            }
        }
    }
    worst
}
