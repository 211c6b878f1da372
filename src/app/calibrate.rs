//! The `calibrate` and `apply` commands: calibrate a recording (two dumper files, one file
//! with both sensors, or a ROS bag) and write the parameter files, the report and the optional ini, plot and
//! Kalibr-form intrinsics; apply a calibration to a recording, in the layout it came in.
//! Context on every error (anyhow at the edge of the program).

use std::fs;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use imu_dumper::calib;
use imu_dumper::io::outputs::{self, OutputPlan};
use imu_dumper::io::{dumper, mag_params, params};

use super::args::{ApplyArgs, CalibrateArgs};
use super::inputs::{self, Source};
use super::logging::peak_rss_kb;
use super::summary::{print_summary, print_warnings};
use imu_dumper::session::summary;

/// `calibrate`: read and pair the two files, calibrate, write every output atomically, print
/// where they went.
pub fn calibrate(a: &CalibrateArgs) -> Result<()> {
    let t_start = Instant::now();
    let source = match &a.bag {
        Some(b) => Source::Bag(b, inputs::bag_options(&a.bag_args)),
        None => {
            inputs::no_bag_options(&a.bag_args)?;
            inputs::source(
                Some(&a.acc_file),
                Some(&a.gyr_file),
                a.imu_file.as_deref(),
                &a.table,
            )?
        }
    };
    let (rec, pairing) = source.read()?;
    if !pairing.is_clean() {
        tracing::warn!("{}", pairing_summary(&pairing, source.is_one()));
    }
    let t_read = t_start.elapsed();
    let mut opts = a.calib.to_options();
    if let Source::Bag(..) = &source {
        // sensor_msgs/Imu is in SI units: a count is 1 m/s^2 or 1 rad/s, so 1 g reads g_mag.
        opts.nominal_1g_norm.get_or_insert(opts.g_mag);
        opts.init_gyr_scale.get_or_insert(1.0);
    }
    if a.calib.alpha.is_some() || a.calib.use_acc_g.is_some() {
        tracing::info!("alpha and use_acc_G are accepted for imu_tk2 compatibility and unused");
    }
    let outcome = calib::calibrate(&rec, &opts)
        .with_context(|| format!("calibrating {}", source.describe()))?;
    let t_calib = t_start.elapsed();
    let r = &outcome.report;

    let mut plan = OutputPlan::beside(&a.acc_file, &a.gyr_file, &a.suffix, a.out_dir.as_deref());
    if let Source::One(file, _) = &source {
        // imu_tk2's names take the sensor from the file's name; one file names both.
        let out_dir = a.out_dir.as_deref();
        plan.acc_params = inputs::beside_one(file, &format!("acc.{}", a.suffix), out_dir);
        plan.gyr_params = inputs::beside_one(file, &format!("gyr.{}", a.suffix), out_dir);
        plan.report = inputs::beside_one(file, &format!("{}.json", a.suffix), out_dir);
    }
    if let Source::Bag(bag, _) = &source {
        let out_dir = a.out_dir.as_deref();
        plan.acc_params = inputs::beside_bag(bag, &format!("acc.{}", a.suffix), out_dir);
        plan.gyr_params = inputs::beside_bag(bag, &format!("gyr.{}", a.suffix), out_dir);
        plan.report = inputs::beside_bag(bag, &format!("{}.json", a.suffix), out_dir);
    }
    plan.ini = a.ini.clone();
    plan.ini_g_line = a.ini_g_line;
    plan.plot = a.plot.clone();
    plan.intrinsics_yaml = a.intrinsics_yaml.clone();
    let mag = match &a.mag.mag_file {
        Some(path) => {
            plan.mag_params = Some(outputs::beside_input(path, &a.suffix, a.out_dir.as_deref()));
            Some(calibrate_mag(
                &rec,
                &outcome,
                path,
                &a.mag,
                opts.cancel.clone(),
            ))
        }
        None => None,
    };
    let mag_ok = mag.as_ref().and_then(|m| m.as_ref().ok());
    let title = format!("{}: calibrated accelerometer norm", source.main().display());
    let files = outputs::render_with_mag(&plan, &outcome, mag_ok, &rec, opts.g_mag, &title)?;
    if let Some(dir) = &a.out_dir {
        fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    outputs::write_all_atomic(&files)?;
    let (acc_out, gyr_out, json_out) = (plan.acc_params, plan.gyr_params, plan.report);
    let t_done = t_start.elapsed();

    print_warnings(&outcome);
    if a.verbose {
        print_summary(r);
    }
    println!("accelerometer parameters: {}", acc_out.display());
    println!("gyroscope parameters:     {}", gyr_out.display());
    println!("report:                   {}", json_out.display());
    if let Some(p) = &a.intrinsics_yaml {
        println!("Kalibr-form intrinsics:   {}", p.display());
    }
    if let (Some(m), Some(p)) = (mag_ok, &plan.mag_params) {
        for line in summary::warning_lines_of(&m.warnings) {
            tracing::warn!("{line}");
        }
        if a.verbose {
            for line in summary::mag_lines(m, a.mag.field_ut) {
                println!("{line}");
            }
        }
        println!("magnetometer parameters:  {}", p.display());
    }
    if a.timing {
        eprintln!(
            "timing: read and pair {:.1} ms, calibrate {:.1} ms, write {:.1} ms, total {:.1} ms, peak RSS {}",
            ms(t_read),
            ms(t_calib - t_read),
            ms(t_done - t_calib),
            ms(t_done),
            peak_rss_kb().map_or("unknown".to_string(), |kb| format!("{kb} kB"))
        );
    }
    // The accelerometer and gyroscope results are written; a magnetometer that could not be
    // calibrated still fails the command, so that a script sees it.
    if let Some(Err(e)) = mag {
        return Err(e);
    }
    Ok(())
}

/// Read the magnetometer file and calibrate it against the session's calibrated poses.
fn calibrate_mag(
    rec: &imu_dumper::sample::Recording,
    outcome: &calib::Outcome,
    path: &std::path::Path,
    a: &super::args::MagArgs,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
) -> Result<calib::mag::MagOutcome> {
    let (mag, repeats) = dumper::read_mag_file(path)?;
    if repeats > 0 {
        tracing::warn!("{}: {repeats} repeated timestamps dropped", path.display());
    }
    let opts = calib::mag::MagOptions {
        field_ut: a.field_ut,
        live: false,
        cancel,
    };
    calib::mag::calibrate(rec, outcome, &mag, &opts)
        .with_context(|| format!("calibrating the magnetometer of {}", path.display()))
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// `apply`: the calibrated samples of a recording, in SI units, as a new acc/gyr pair.
pub fn apply(a: &ApplyArgs) -> Result<()> {
    if let Some(b) = &a.bag {
        return Err(super::errors::InvalidOption(format!(
            "apply does not write bags ({}): calibrate with --bag, then apply the parameter files \
             where the bag's messages are used, or to a text export of the bag (--imu-file)",
            b.display()
        ))
        .into());
    }
    let (acc_p, gyr_p, mag_p) = match a.params.as_slice() {
        [acc, gyr] => (acc, gyr, None),
        [acc, gyr, mag] => (acc, gyr, Some(mag)),
        _ => anyhow::bail!("--params takes two or three files: ACC_PARAMS GYR_PARAMS [MAG_PARAMS]"),
    };
    let cal = params::load_calibration(acc_p, gyr_p)?;
    let mag = match (mag_p, &a.mag_file) {
        (Some(p), Some(f)) => Some((mag_params::load(p)?, f)),
        (None, None) => None,
        (Some(p), None) => {
            return Err(super::errors::InvalidOption(format!(
            "{} is a third parameter file: give the magnetometer file to calibrate with --mag-file",
            p.display()
        ))
            .into())
        }
        (None, Some(f)) => {
            return Err(super::errors::InvalidOption(format!(
                "--mag-file {} needs the magnetometer's parameter file as the third of --params",
                f.display()
            ))
            .into())
        }
    };
    let prefix = a.out.as_os_str().to_string_lossy().into_owned();
    if let Some((p, file)) = &mag {
        let (m, _) = dumper::read_mag_file(file)?;
        let h: Vec<_> = m
            .mag_raw
            .iter()
            .map(|r| p.apply_scaled(r, a.field_ut))
            .collect();
        let mag_out = PathBuf::from(format!("{prefix}mag"));
        if let Some(dir) = mag_out.parent().filter(|p| !p.as_os_str().is_empty()) {
            fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let mut buf = Vec::new();
        dumper::write_triad(&mut buf, &m.t_s, &h).context("formatting")?;
        outputs::write_all_atomic(&[(mag_out.clone(), buf)])?;
        let unit = if a.field_ut.is_some() {
            "µT"
        } else {
            "raw units, norm about the estimated field's"
        };
        println!(
            "calibrated magnetometer [{unit}], accelerometer frame: {}",
            mag_out.display()
        );
    }
    let source = inputs::source(
        a.acc_file.as_deref(),
        a.gyr_file.as_deref(),
        a.imu_file.as_deref(),
        &a.table,
    )?;
    if let Source::One(file, opts) = &source {
        // Line by line: the calibrated triads in place of the raw ones, every other byte (the
        // header, the time, the other columns) as it was.
        let out = dumper::rewrite_imu_file(file, opts, |acc, gyr| {
            let a = cal.apply_acc(acc);
            (a, cal.apply_gyr(gyr, &a))
        })?;
        let imu_out = PathBuf::from(format!("{prefix}imu"));
        outputs::write_all_atomic(&[(imu_out.clone(), out.bytes)])?;
        println!(
            "calibrated IMU [m/s^2, rad/s], {} samples in the layout {}: {}",
            out.samples,
            out.layout.spec(),
            imu_out.display()
        );
        return Ok(());
    }
    let (rec, pairing) = source.read()?;
    if !pairing.is_clean() {
        tracing::warn!("{}", pairing_summary(&pairing, source.is_one()));
    }
    let (acc_cal, gyr_cal) = calib::apply_recording(&cal, &rec);
    let acc_out = PathBuf::from(format!("{prefix}acc"));
    let gyr_out = PathBuf::from(format!("{prefix}gyr"));
    if let Some(dir) = acc_out.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut acc_buf = Vec::new();
    dumper::write_triad(&mut acc_buf, &rec.t_s, &acc_cal).context("formatting")?;
    let mut gyr_buf = Vec::new();
    dumper::write_triad(&mut gyr_buf, &rec.t_s, &gyr_cal).context("formatting")?;
    outputs::write_all_atomic(&[(acc_out.clone(), acc_buf), (gyr_out.clone(), gyr_buf)])?;
    println!("calibrated accelerometer [m/s^2]: {}", acc_out.display());
    println!("calibrated gyroscope [rad/s]:     {}", gyr_out.display());
    Ok(())
}

/// What pairing dropped, the counts that are not zero (one count per kind for a one-file log,
/// whose triads lose the same lines).
fn pairing_summary(p: &dumper::PairReport, one_file: bool) -> String {
    let both = |what: &str, a: usize, g: usize| match (a, g, one_file) {
        (0, 0, _) => None,
        (a, _, true) => Some(format!("{a} {what}")),
        (a, g, false) => Some(format!("{a} and {g} {what}")),
    };
    let parts: Vec<String> = [
        (p.acc_only > 0).then(|| format!("{} accelerometer-only samples", p.acc_only)),
        (p.gyr_only > 0).then(|| format!("{} gyroscope-only samples", p.gyr_only)),
        both("duplicate timestamps", p.duplicates_acc, p.duplicates_gyr),
        both("repeated lines", p.repeated_acc, p.repeated_gyr),
    ]
    .into_iter()
    .flatten()
    .collect();
    format!(
        "{} samples{}; dropped {}",
        p.matched,
        if one_file {
            ""
        } else {
            " matched by timestamp"
        },
        parts.join(", ")
    )
}
