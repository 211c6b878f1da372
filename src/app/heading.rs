//! The magnetometer's part of `evaluate`: each test recording's compass heading against the
//! gyroscope's and the field's spread (`imu_dumper::eval::heading`), for the uncalibrated
//! baseline and every given calibration with a magnetometer parameter file.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use serde::Serialize;

use imu_dumper::calib::mag::MagParams;
use imu_dumper::calib::model::Calibration;
use imu_dumper::eval::closed_loop::{Baseline, EvalOptions};
use imu_dumper::eval::heading::{self, HeadingScore};
use imu_dumper::io::{dumper, mag_params};
use imu_dumper::sample::Recording;

use super::errors::InvalidOption;

/// One score: a test, a calibration (or the baseline), what it gave.
#[derive(Debug, Serialize)]
pub struct MagRow {
    pub test: String,
    pub calibration: String,
    pub score: Option<HeadingScore>,
}

/// Score every test with a magnetometer file (`mag_files[i]` belongs to `tests[i]`) under the
/// baseline and each `(name, calibration, magnetometer parameter file)`.
pub fn score(
    tests: &[(String, Recording)],
    mag_files: &[PathBuf],
    given: &[(String, Calibration, PathBuf)],
    baseline: &Baseline,
    opts: &EvalOptions,
) -> Result<Vec<MagRow>> {
    if mag_files.len() > tests.len() {
        return Err(InvalidOption(format!(
            "{} --test-mag files for {} test recordings: give one for each of the first tests, in order",
            mag_files.len(),
            tests.len()
        ))
        .into());
    }
    let mags: Vec<(String, MagParams)> = given
        .iter()
        .map(|(name, _, p)| Ok((name.clone(), mag_params::load(p)?)))
        .collect::<Result<_>>()?;
    let mut rows = Vec::new();
    for ((test, rec), file) in tests.iter().zip(mag_files) {
        let (readings, _) = dumper::read_mag_file(file)
            .with_context(|| format!("reading the magnetometer of test {test}"))?;
        let base = baseline.calibration(rec, opts.still_s);
        rows.push(MagRow {
            test: test.clone(),
            calibration: "uncalibrated".into(),
            score: heading::score(&base, &heading::uncalibrated(1.0), rec, &readings, opts),
        });
        for ((name, cal, _), (_, mag)) in given.iter().zip(&mags) {
            rows.push(MagRow {
                test: test.clone(),
                calibration: name.clone(),
                score: heading::score(cal, mag, rec, &readings, opts),
            });
        }
    }
    Ok(rows)
}

/// The table `evaluate` prints.
pub fn table(rows: &[MagRow], discard_s: f64) -> String {
    let mut s = format!(
        "magnetometer: compass heading against the gyroscope's after {discard_s} s, and the field's spread\n{:<16} {:<16} {:>12} {:>10} {:>12} {:>11}\n",
        "test", "calibration", "heading rms", "max", "norm spread", "dip spread"
    );
    for r in rows {
        match &r.score {
            Some(h) => {
                let _ = writeln!(
                    s,
                    "{:<16} {:<16} {:>8.2} deg {:>6.2} deg {:>10.2} % {:>7.2} deg",
                    r.test,
                    r.calibration,
                    h.heading_rms_deg,
                    h.heading_max_deg,
                    h.norm_spread_percent,
                    h.dip_spread_deg
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "{:<16} {:<16} no magnetometer reading after {discard_s} s",
                    r.test, r.calibration
                );
            }
        }
    }
    s
}
