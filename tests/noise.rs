//! `imu-dumper noise` on simulated still recordings with configured white noise and bias random
//! walk: both must come back within the statistical uncertainty of the recording length.

use std::path::Path;
use std::process::Command;

mod common;
use common::{arg as p, run_ok as run, BIN};

#[test]
fn white_noise_and_random_walk_are_recovered_and_kalibr_yaml_written() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let acc = tmp.path().join("acc.txt");
    let gyr = tmp.path().join("gyr.txt");
    // One hour at 100 Hz. Crossover of the two noises near sqrt(3) N / K = 17 s (gyro) and
    // 35 s (accelerometer): both slopes are well inside 0.01..400 s.
    let (gn, gk, an, ak) = (1.0e-3, 1.0e-4, 2.0e-3, 1.0e-4);
    run(&[
        "simulate",
        "--session",
        "still",
        "--duration",
        "3600",
        "--rate",
        "100",
        "--seed",
        "4",
        "--gyr-noise-density",
        &gn.to_string(),
        "--gyr-random-walk",
        &gk.to_string(),
        "--acc-noise-density",
        &an.to_string(),
        "--acc-random-walk",
        &ak.to_string(),
        "--truth",
        "--acc-file",
        &p(&acc),
        "--gyr-file",
        &p(&gyr),
    ]);
    let json = tmp.path().join("noise.json");
    let plot = tmp.path().join("allan.svg");
    let kalibr = tmp.path().join("imu.yaml");
    let out = run(&[
        "noise",
        "--acc-file",
        &p(&acc),
        "--gyr-file",
        &p(&gyr),
        "--params",
        &p(&tmp.path().join("acc.txt.truth")),
        &p(&tmp.path().join("gyr.txt.truth")),
        "--json",
        &p(&json),
        "--plot",
        &p(&plot),
        "--kalibr",
        &p(&kalibr),
    ]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("rad/s/sqrt(Hz)") && table.contains("m/s^2/sqrt(Hz)"),
        "{table}"
    );

    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    for (sensor, n_true, k_true) in [("gyroscope", gn, gk), ("accelerometer", an, ak)] {
        let fits = doc[sensor]["fits"].as_array().expect("fits");
        assert_eq!(fits.len(), 3);
        for (axis, f) in fits.iter().enumerate() {
            let n = f["white"].as_f64().expect("white");
            let n_sig = f["white_rel_sigma"].as_f64().expect("sigma");
            let k = f["random_walk"].as_f64().expect("random walk");
            let k_sig = f["random_walk_rel_sigma"].as_f64().expect("sigma");
            // Within 3 sigma of the estimate's own statistical uncertainty (about 1 % for N,
            // about 20 % for K from one hour), plus 2 % for the fit's model error where the
            // two slopes meet.
            assert!(
                (n / n_true - 1.0).abs() < 3.0 * n_sig + 0.02,
                "{sensor} {axis}: N {n} vs {n_true} (+-{n_sig})"
            );
            assert!(
                (k / k_true - 1.0).abs() < 3.0 * k_sig,
                "{sensor} {axis}: K {k} vs {k_true} (+-{k_sig})"
            );
            assert!(k_sig > 0.05 && k_sig < 0.5, "a one-hour recording: {k_sig}");
        }
    }
    let svg = std::fs::read_to_string(&plot).expect("plot");
    assert!(svg.starts_with("<svg") && !svg.contains("NaN"));
    let yaml = std::fs::read_to_string(&kalibr).expect("imu.yaml");
    for key in [
        "accelerometer_noise_density:",
        "accelerometer_random_walk:",
        "gyroscope_noise_density:",
        "gyroscope_random_walk:",
        "rostopic: /imu0",
        "update_rate:",
    ] {
        assert!(yaml.contains(key), "{key} in {yaml}");
    }
    // Every axis shows every figure: nothing to add, on the terminal or in the file.
    assert!(!table.contains("imu.yaml:"), "{table}");
    assert!(!yaml.contains("# accelerometer_") && !yaml.contains("# gyroscope_"));
}

#[test]
fn raw_counts_without_a_scale_are_refused() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let acc = tmp.path().join("acc.txt");
    let gyr = tmp.path().join("gyr.txt");
    run(&[
        "simulate",
        "--session",
        "still",
        "--duration",
        "30",
        "--acc-file",
        &p(&acc),
        "--gyr-file",
        &p(&gyr),
    ]);
    let out = Command::new(BIN)
        .args(["noise", "--acc-file", &p(&acc), "--gyr-file", &p(&gyr)])
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--params") && err.contains("--acc-scale"),
        "{err}"
    );
}

/// A 100 Hz still recording `<name>_acc.txt`, `<name>_gyr.txt` (with truth) in `dir`: white
/// noise at fixed densities and the given random walks.
fn still(dir: &Path, name: &str, seconds: &str, seed: &str, acc_rw: f64, gyr_rw: f64) {
    run(&[
        "simulate",
        "--session",
        "still",
        "--duration",
        seconds,
        "--rate",
        "100",
        "--seed",
        seed,
        "--acc-noise-density",
        "2e-3",
        "--acc-random-walk",
        &acc_rw.to_string(),
        "--gyr-noise-density",
        "1e-3",
        "--gyr-random-walk",
        &gyr_rw.to_string(),
        "--truth",
        "--acc-file",
        &p(&dir.join(format!("{name}_acc.txt"))),
        "--gyr-file",
        &p(&dir.join(format!("{name}_gyr.txt"))),
    ]);
}

/// `imu-dumper noise` of recording `name` with `--json` and `--kalibr` (not required to succeed).
fn noise_kalibr(dir: &Path, name: &str) -> std::process::Output {
    let f = |suffix: &str| p(&dir.join(format!("{name}{suffix}")));
    Command::new(BIN)
        .args([
            "noise",
            "--acc-file",
            &f("_acc.txt"),
            "--gyr-file",
            &f("_gyr.txt"),
        ])
        .args(["--params", &f("_acc.txt.truth"), &f("_gyr.txt.truth")])
        .args(["--json", &f(".json"), "--kalibr", &f(".yaml")])
        .env("NO_COLOR", "1")
        .output()
        .expect("run imu-dumper noise")
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("json")).expect("parse json")
}

/// Each axis' figure from the JSON fits (`None`: the axis shows none).
fn axis_figures(doc: &serde_json::Value, sensor: &str, key: &str) -> Vec<Option<f64>> {
    let fits = doc[sensor]["fits"].as_array().expect("fits");
    fits.iter().map(|f| f[key].as_f64()).collect()
}

/// The number after `key: ` in imu.yaml.
fn yaml_number(yaml: &str, key: &str) -> f64 {
    let prefix = format!("{key}: ");
    let line = yaml
        .lines()
        .find(|l| l.starts_with(&prefix))
        .unwrap_or_else(|| panic!("no {key} in {yaml}"));
    line[prefix.len()..].parse().expect("a number")
}

#[test]
fn an_axis_without_the_random_walk_slope_is_left_out_and_named() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let d = tmp.path();
    // The same unit and seed twice: with a clear accelerometer random walk (crossover near
    // 17 s, the curve runs to 400 s), and without any. The second one's y column, pure white
    // noise of the same level, replaces the first one's: y cannot show a +1/2 slope.
    still(d, "walk", "3600", "5", 2e-4, 1e-4);
    still(d, "white", "3600", "5", 0.0, 1e-4);
    let walk = std::fs::read_to_string(d.join("walk_acc.txt")).expect("walk");
    let white = std::fs::read_to_string(d.join("white_acc.txt")).expect("white");
    let mut spliced = String::new();
    let (mut a, mut b) = (walk.lines(), white.lines());
    for (lw, lb) in (&mut a).zip(&mut b) {
        let (w, n): (Vec<&str>, Vec<&str>) = (
            lw.split_whitespace().collect(),
            lb.split_whitespace().collect(),
        );
        assert_eq!((w.len(), n.len()), (4, 4), "{lw:?} {lb:?}");
        assert_eq!(w[0], n[0], "the same sample times");
        spliced.push_str(&format!("{}\t{}\t{}\t{}\n", w[0], w[1], n[2], w[3]));
    }
    assert!(a.next().is_none() && b.next().is_none(), "the same length");
    let mixed = |s: &str| d.join(format!("mixed{s}"));
    std::fs::write(mixed("_acc.txt"), spliced).expect("write");
    std::fs::copy(d.join("walk_gyr.txt"), mixed("_gyr.txt")).expect("copy");
    std::fs::copy(d.join("walk_acc.txt.truth"), mixed("_acc.txt.truth")).expect("copy");
    std::fs::copy(d.join("walk_gyr.txt.truth"), mixed("_gyr.txt.truth")).expect("copy");

    let out = noise_kalibr(d, "mixed");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc = read_json(&mixed(".json"));
    let acc_k = axis_figures(&doc, "accelerometer", "random_walk");
    assert!(
        acc_k[0].is_some() && acc_k[1].is_none() && acc_k[2].is_some(),
        "the input must show the slope on x and z only: {acc_k:?}"
    );
    let gyr_k = axis_figures(&doc, "gyroscope", "random_walk");
    assert!(gyr_k.iter().all(Option::is_some), "{gyr_k:?}");

    let yaml = std::fs::read_to_string(mixed(".yaml")).expect("imu.yaml is written");
    let max = |v: &[Option<f64>]| {
        v.iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    };
    // Both files write shortest round-trip numbers, but serde_json's default parser may land an
    // ulp off: equal to 1e-15, far below the differences between axes.
    let same = |a: f64, b: f64| assert!((a / b - 1.0).abs() < 1e-15, "{a} vs {b}");
    same(yaml_number(&yaml, "accelerometer_random_walk"), max(&acc_k));
    same(yaml_number(&yaml, "gyroscope_random_walk"), max(&gyr_k));
    for (key, sensor) in [
        ("accelerometer_noise_density", "accelerometer"),
        ("gyroscope_noise_density", "gyroscope"),
    ] {
        let n = axis_figures(&doc, sensor, "white");
        assert!(n.iter().all(Option::is_some), "{n:?}");
        same(yaml_number(&yaml, key), max(&n));
    }
    let kalibr = &doc["kalibr"]["accelerometer_random_walk"];
    assert_eq!(
        kalibr["value"].as_f64(),
        Some(max(&acc_k)),
        "the same JSON parse"
    );
    assert_eq!(kalibr["axes"], serde_json::json!(["x", "z"]));
    assert_eq!(kalibr["missing"], serde_json::json!(["y"]));
    assert_eq!(
        doc["kalibr"]["gyroscope_random_walk"]["missing"],
        serde_json::json!([])
    );

    // The file and the terminal name the axes used and the one left out; nothing else.
    let note = "largest of x, z; y shows no +1/2 slope (the recording is too short for it on \
                that axis)";
    let comment = format!("# accelerometer_random_walk: {note}\naccelerometer_random_walk: ");
    assert!(yaml.contains(&comment), "{yaml}");
    assert!(!yaml.contains("# accelerometer_noise_density") && !yaml.contains("# gyroscope_"));
    let line = format!(
        "  accelerometer_random_walk = {:.4e} m/s^3/sqrt(Hz): {note}\n",
        max(&acc_k)
    );
    assert!(stdout.contains(&line), "{stdout}");
    assert_eq!(stdout.matches(": largest of").count(), 1, "{stdout}");
}

/// `(number, unit)` after `prefix` in `text`, e.g. `about 21 min`.
fn number_after(text: &str, prefix: &str) -> (f64, String) {
    let at = text
        .find(prefix)
        .unwrap_or_else(|| panic!("no {prefix:?} in {text}"));
    let mut words = text[at + prefix.len()..].split_whitespace();
    let v = words.next().expect("a number").parse().expect("a number");
    (v, words.next().expect("a unit").to_owned())
}

#[test]
fn no_axis_with_the_random_walk_slope_refuses_with_an_estimate_of_the_length_needed() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let d = tmp.path();
    // Ten minutes with no random walk at all: no axis of either sensor can show it.
    still(d, "short", "600", "7", 0.0, 0.0);
    let out = noise_kalibr(d, "short");
    let err = String::from_utf8_lossy(&out.stderr);
    // The data cannot give the file (exit 65, EX_DATAERR, as a calibration they cannot
    // support), and no file.
    assert_eq!(out.status.code(), Some(65), "{err}");
    assert!(!d.join("short.yaml").exists());
    assert!(err.contains("imu.yaml not written"), "{err}");
    let doc = read_json(&d.join("short.json"));
    for sensor in ["accelerometer", "gyroscope"] {
        let k = axis_figures(&doc, sensor, "random_walk");
        assert!(k.iter().all(Option::is_none), "{sensor}: {k:?}");
        let at = err
            .find(&format!(
                "{sensor} random walk could not be read off the curve"
            ))
            .unwrap_or_else(|| panic!("no {sensor} in {err}"));
        let msg = &err[at..];
        let msg = &msg[..msg.find(';').unwrap_or(msg.len())];

        let est = &doc["kalibr"][format!("{sensor}_random_walk")]["record_longer"];
        let tau = est["tau_s"].as_f64().expect("tau_s");
        let total = est["duration_s"].as_f64().expect("duration_s");
        let more = est["more_s"].as_f64().expect("more_s");
        let recorded = doc[sensor]["duration_s"].as_f64().expect("duration");
        assert!((total / (9.0 * tau) - 1.0).abs() < 1e-12, "{est}");
        assert!((more - (total - recorded)).abs() < 1e-9, "{est}");
        // The message gives the same estimate: the tau, and the time still to record, rounded
        // up to the minute.
        assert_eq!(number_after(msg, "tau up to "), (tau.round(), "s,".into()));
        assert_eq!(
            number_after(msg, "record at least about "),
            ((more / 60.0).ceil(), "min".into()),
            "{msg}"
        );

        // The rule: with each axis' random walk as large as its curve allows
        // (K^2 tau_end / 3 = sigma_end^2), the model N^2/tau + F^2 + K^2 tau/3 reaches a local
        // slope of 0.4 at the estimate on the earliest axis, and on none before it.
        let curve = doc[sensor]["curve"].as_array().expect("curve");
        let n = axis_figures(&doc, sensor, "white");
        let slopes: Vec<f64> = (0..3)
            .map(|axis| {
                let pts: Vec<(f64, f64)> = curve
                    .iter()
                    .map(|p| {
                        let t = p["tau_s"].as_f64().expect("tau");
                        (t, p["adev"][axis].as_f64().expect("adev"))
                    })
                    .collect();
                let (tau_end, s_end) = *pts.last().expect("points");
                let (tau_min, s_min) = pts
                    .iter()
                    .copied()
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("points");
                let n2 = n[axis].expect("white noise").powi(2);
                let f2 = (s_min * s_min - n2 / tau_min).max(0.0);
                let r = s_end * s_end / tau_end * tau;
                let w = n2 / tau;
                // Beyond an octave past the curve, as the rule also asks.
                assert!(tau >= 2.0 * tau_end * (1.0 - 1e-12), "{tau} vs {tau_end}");
                0.5 * (r - w) / (w + f2 + r)
            })
            .collect();
        let best = slopes.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (best - 0.4).abs() < 1e-9,
            "{sensor}: slopes {slopes:?} at {tau} s"
        );
        // A sanity range for white noise: about 3 to 4 times the longest tau measured, so the
        // recording would have to be about 3 to 4 times as long.
        assert!(total > 2.5 * recorded && total < 4.5 * recorded, "{est}");
    }
}

/// Stamps coarser than the sample period (100 Hz stamped to 20 ms) are no gaps: the rate is
/// the mean one, and the line carries no gap count.
#[test]
fn coarse_stamps_are_not_gaps() {
    let dir = tempfile::tempdir().expect("temp dir");
    still(dir.path(), "s", "120", "5", 1e-4, 1e-5);
    for f in ["s_acc.txt", "s_gyr.txt"] {
        let path = dir.path().join(f);
        let coarse: String = std::fs::read_to_string(&path)
            .expect("recording")
            .lines()
            .map(|l| {
                let mut cols = l.split_whitespace();
                let t: f64 = cols.next().and_then(|t| t.parse().ok()).expect("a time");
                let ticks = (t * 1e6).round() as u64 / 20_000 * 20;
                let rest: Vec<&str> = cols.collect();
                format!(
                    "\t{}.{:03}\t{}\n",
                    ticks / 1000,
                    ticks % 1000,
                    rest.join("\t")
                )
            })
            .collect();
        std::fs::write(&path, coarse).expect("write");
    }
    let out = noise_kalibr(dir.path(), "s");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stdout.contains("gaps"), "{stdout}");
    assert!(stdout.contains("at 100.00 Hz"), "{stdout}");
}
