//! The magnetometer through the real binary: `calibrate --mag-file` on a simulated session
//! (parameters against the truth, the report's section, the summary), `apply` with the third
//! parameter file, the errors for bad input, and the parameter file's layout against its
//! golden file (`tests/golden/mag_*`; `UPDATE_GOLDEN=1 cargo test --test magnetometer`
//! rewrites them).

mod common;

use std::path::Path;
use std::process::Command;

use imu_dumper::io::{dumper, mag_params};
use imu_dumper::sim::SimOutput;

use common::{arg, calibration_session, run_ok, BIN};

fn assert_golden(name: &str, got: &str) {
    assert!(
        name.starts_with("mag_"),
        "this file owns only mag_* golden files"
    );
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    if std::env::var_os("UPDATE_GOLDEN").is_some() {
        std::fs::write(&path, got).expect("write golden");
        return;
    }
    let want = std::fs::read_to_string(&path).expect("golden file");
    assert_eq!(
        want,
        got,
        "{} differs (UPDATE_GOLDEN=1 rewrites it)",
        path.display()
    );
}

/// The session's three files in `dir`.
fn write_session(sim: &SimOutput, dir: &Path) {
    let w = |name: &str, t: &[f64], v: &[nalgebra::Vector3<f64>]| {
        let mut buf = Vec::new();
        dumper::write_triad(&mut buf, t, v).expect("format");
        std::fs::write(dir.join(name), buf).expect("write");
    };
    let rec = &sim.recording;
    w("acc.txt", &rec.t_s, &rec.acc_raw);
    w("gyr.txt", &rec.t_s, &rec.gyr_raw);
    let mag = &sim
        .mag
        .as_ref()
        .expect("the MPU-9250 preset has a magnetometer")
        .recording;
    w("mag.txt", &mag.t_s, &mag.mag_raw);
}

fn angle_deg(a: &nalgebra::Matrix3<f64>, b: &nalgebra::Matrix3<f64>) -> f64 {
    let r = a * b.transpose();
    ((r.trace() - 1.0) / 2.0)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

#[test]
fn calibrate_finds_the_simulated_magnetometer_and_apply_gives_the_field() {
    let sim = calibration_session(7);
    let truth = sim.mag.as_ref().unwrap().truth;
    let dir = tempfile::tempdir().unwrap();
    write_session(&sim, dir.path());
    let p = |n: &str| arg(&dir.path().join(n));
    let out = run_ok(&[
        "calibrate",
        "--acc-file",
        &p("acc.txt"),
        "--gyr-file",
        &p("gyr.txt"),
        "--mag-file",
        &p("mag.txt"),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("magnetometer parameters:"), "{stdout}");
    // The MPU-9250's AK8963: x and y swapped, z reversed, found by itself.
    assert!(
        stdout.contains("axes: x_acc = +y_mag, y_acc = +x_mag, z_acc = -z_mag"),
        "{stdout}"
    );
    let est = mag_params::load(&dir.path().join("mag.txt.params")).unwrap();
    // 40 poses of 300 readings at 3.3 counts of noise put the rotation within about 0.02 deg
    // (the accuracy bench: 0.021 deg at most over 20 seeds); 0.2 deg is the target.
    assert!(angle_deg(&est.rotation, &truth.rotation) < 0.2);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("acc.txt.params.json")).unwrap())
            .unwrap();
    let m = &report["magnetometer"];
    assert_eq!(m["n_used"], m["n_poses"], "{m}");
    for a in 0..3 {
        let sd = m["std_dev"]["hard_iron"][a].as_f64().unwrap();
        let err = est.hard_iron[a] - truth.hard_iron[a];
        assert!(
            err.abs() < 5.0 * sd,
            "hard iron {a}: {err} counts, sigma {sd}"
        );
    }
    let dip_sd = m["std_dev"]["dip_deg"].as_f64().unwrap();
    assert!((est.dip_rad - truth.dip_rad).to_degrees().abs() < 5.0 * dip_sd);

    let out = run_ok(&[
        "apply",
        "--params",
        &p("acc.txt.params"),
        &p("gyr.txt.params"),
        &p("mag.txt.params"),
        "--acc-file",
        &p("acc.txt"),
        "--gyr-file",
        &p("gyr.txt"),
        "--mag-file",
        &p("mag.txt"),
        "--mag-field-ut",
        "48.5",
        "--out",
        &format!("{}/cal_", dir.path().display()),
    ]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("cal_mag"));
    let (field, _) = dumper::read_mag_file(&dir.path().join("cal_mag")).unwrap();
    assert_eq!(field.len(), sim.mag.as_ref().unwrap().recording.len());
    let norms: Vec<f64> = field.mag_raw.iter().map(|h| h.norm()).collect();
    let mean = norms.iter().sum::<f64>() / norms.len() as f64;
    // 0.5 uT of noise a reading on 50 uT: each norm within 1 %, their mean within 0.1 %.
    assert!((mean - 48.5).abs() < 0.05 * 0.5, "mean norm {mean}");
}

#[test]
fn bad_magnetometer_input_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let sim = calibration_session(8);
    write_session(&sim, dir.path());
    let mag = dir.path().join("mag.txt");
    let text = std::fs::read_to_string(&mag).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(100, 101);
    std::fs::write(&mag, lines.join("\n")).unwrap();
    let p = |n: &str| arg(&dir.path().join(n));
    let out = Command::new(BIN)
        .args([
            "calibrate",
            "--acc-file",
            &p("acc.txt"),
            "--gyr-file",
            &p("gyr.txt"),
            "--mag-file",
            &p("mag.txt"),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("mag.txt:102") && err.contains("must not decrease"),
        "{err}"
    );
    // The accelerometer and gyroscope results are written all the same.
    assert!(dir.path().join("acc.txt.params").exists());

    let out = Command::new(BIN)
        .args([
            "apply",
            "--params",
            &p("acc.txt.params"),
            &p("gyr.txt.params"),
            &p("acc.txt.params"),
            "--acc-file",
            &p("acc.txt"),
            "--gyr-file",
            &p("gyr.txt"),
            "--out",
            &p("x_"),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err.contains("--mag-file"), "{err}");
}

#[test]
fn the_parameter_file_layout_is_the_golden_one() {
    let sim = calibration_session(1);
    let truth = sim.mag.as_ref().unwrap().truth;
    let text = mag_params::text(&truth).unwrap();
    assert_golden("mag_params.txt", &text);
    let back = mag_params::parse(&text, Path::new("mag_params.txt")).unwrap();
    assert_eq!(back.rotation, truth.rotation);
}
