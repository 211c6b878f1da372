//! The subcommands, with context on every error (anyhow at the edge of the program).

use std::fs;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};

use imu_dumper::calib::{self, CalibError};
use imu_dumper::io::outputs::{self, with_suffix, OutputPlan};
use imu_dumper::io::{dumper, params, FormatError};
use imu_dumper::sim::{self, SensorSpec, SessionConfig, SessionKind};

use crate::cli::{ApplyArgs, CalibrateArgs, Cli, Command, SessionArg, SimulateArgs};
use crate::exit;
use imu_dumper::shutdown::Shutdown;

pub fn run(cli: Cli, shutdown: Shutdown) -> Result<()> {
    match cli.command {
        Command::Calibrate(a) => calibrate(&a),
        Command::Apply(a) => apply(&a),
        Command::Simulate(a) => match (&a.port, a.pty) {
            (None, false) => simulate(&a),
            _ => crate::live::simulate_stream(&a, shutdown),
        },
        Command::Record(a) => crate::live::record(&a, shutdown),
        Command::Recover(a) => crate::live::recover(&a),
        Command::Ports => crate::live::ports(),
        Command::Demo(a) => crate::live::demo(&a, shutdown),
        Command::Evaluate(a) => crate::evaluate::evaluate(&a),
        Command::Noise(a) => crate::noise_command::noise(&a),
        Command::CheckConfig(a) => crate::config::check_config(&a),
    }
}

/// An option value that cannot be used (exit code 3, like other bad input).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct InvalidOption(pub String);

/// Map an error chain to the documented exit codes.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    for cause in e.chain() {
        if cause.downcast_ref::<crate::config::ConfigError>().is_some() {
            return exit::BAD_INPUT;
        }
        if cause.downcast_ref::<InvalidOption>().is_some() {
            return exit::BAD_INPUT;
        }
        if cause.downcast_ref::<crate::live::DeviceMissing>().is_some() {
            return exit::DEVICE_MISSING;
        }
        if cause.downcast_ref::<crate::live::CalibFailed>().is_some()
            || cause
                .downcast_ref::<crate::noise_command::KalibrRefused>()
                .is_some()
        {
            return exit::NOT_POSSIBLE;
        }
        if let Some(c) = cause.downcast_ref::<CalibError>() {
            return match c {
                CalibError::Cancelled => exit::CANCELLED,
                CalibError::InvalidOptions(_) => exit::BAD_INPUT,
                _ => exit::NOT_POSSIBLE,
            };
        }
        if let Some(f) = cause.downcast_ref::<FormatError>() {
            return match f {
                FormatError::Io { .. } | FormatError::Write { .. } => exit::FAILURE,
                _ => exit::BAD_INPUT,
            };
        }
    }
    exit::FAILURE
}

fn calibrate(a: &CalibrateArgs) -> Result<()> {
    let t_start = Instant::now();
    let (rec, pairing) = dumper::read_recording(&a.acc_file, &a.gyr_file)?;
    if !pairing.is_clean() {
        tracing::warn!("{}", pairing_summary(&pairing));
    }
    let t_read = t_start.elapsed();
    let opts = a.calib.to_options();
    if a.calib.alpha.is_some() || a.calib.use_acc_g.is_some() {
        tracing::info!("alpha and use_acc_G are accepted for imu_tk2 compatibility and unused");
    }
    let outcome = calib::calibrate(&rec, &opts).with_context(|| {
        format!(
            "calibrating {} and {}",
            a.acc_file.display(),
            a.gyr_file.display()
        )
    })?;
    let t_calib = t_start.elapsed();
    let r = &outcome.report;

    let mut plan = OutputPlan::beside(&a.acc_file, &a.gyr_file, &a.suffix, a.out_dir.as_deref());
    plan.ini = a.ini.clone();
    plan.ini_g_line = a.ini_g_line;
    plan.plot = a.plot.clone();
    plan.intrinsics_yaml = a.intrinsics_yaml.clone();
    let title = format!("{}: calibrated accelerometer norm", a.acc_file.display());
    let files = outputs::render(&plan, &outcome, &rec, opts.g_mag, &title)?;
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
    Ok(())
}

/// This process's peak resident set (`VmHWM`), from procfs on Linux.
pub fn peak_rss_kb() -> Option<u64> {
    let status = fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn ms(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// The calibration's warnings, one line per kind (the JSON report keeps every one).
pub fn print_warnings(outcome: &calib::Outcome) {
    let pose_changes = outcome.report.gyroscope.n_pose_pairs;
    for line in calib::warning::summarize(&outcome.warnings, pose_changes) {
        tracing::warn!("{line}");
    }
}

pub fn print_summary(r: &calib::Report) {
    let a = &r.accelerometer;
    let g = &r.gyroscope;
    println!(
        "accelerometer: multiplier {}, {} static intervals, residual RMS {:.5} m/s^2, {} after {} iterations",
        a.threshold_multiplier, a.n_intervals, a.residual_rms_mps2, a.solve.termination, a.solve.iterations
    );
    print_triad(&a.params);
    println!(
        "gyroscope: {} pose changes, residual RMS {:.5}, bias from {}, {} after {} iterations",
        g.n_pose_pairs, g.residual_rms, g.bias_source, g.solve.termination, g.solve.iterations
    );
    print_triad(&g.params);
    println!(
        "coverage of gravity directions (eigenvalues, uniform 0.333): {:.3} {:.3} {:.3}",
        r.quality.coverage_eigenvalues[0],
        r.quality.coverage_eigenvalues[1],
        r.quality.coverage_eigenvalues[2]
    );
}

fn print_triad(p: &calib::model::TriadParamsJson) {
    for row in &p.misalignment_rows {
        println!("  T  {:>14.9} {:>14.9} {:>14.9}", row[0], row[1], row[2]);
    }
    println!(
        "  K  {:>14.9e} {:>14.9e} {:>14.9e}",
        p.scale[0], p.scale[1], p.scale[2]
    );
    println!(
        "  b  {:>14.6} {:>14.6} {:>14.6}",
        p.bias_counts[0], p.bias_counts[1], p.bias_counts[2]
    );
}

fn apply(a: &ApplyArgs) -> Result<()> {
    let [acc_p, gyr_p] = a.params.as_slice() else {
        anyhow::bail!("--params takes two files: ACC_PARAMS GYR_PARAMS");
    };
    let cal = params::load_calibration(acc_p, gyr_p)?;
    let (rec, pairing) = dumper::read_recording(&a.acc_file, &a.gyr_file)?;
    if !pairing.is_clean() {
        tracing::warn!("{}", pairing_summary(&pairing));
    }
    let (acc_cal, gyr_cal) = calib::apply_recording(&cal, &rec);
    let prefix = a.out.as_os_str().to_string_lossy().into_owned();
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

/// What to simulate: the session kind and the knobs of `simulate`.
#[derive(Debug, Clone)]
pub struct SimChoice {
    pub session: SessionArg,
    pub rate: f64,
    pub seed: u64,
    pub poses: usize,
    pub noise_scale: f64,
    pub error_scale: f64,
    /// Seed of the unit; `None`: `seed`.
    pub unit_seed: Option<u64>,
    /// Length of a still recording [s].
    pub duration_s: f64,
    /// Allan white-noise coefficients (acc, gyr) replacing the part's, SI per sqrt(Hz).
    pub noise_density: [Option<f64>; 2],
    /// Bias random walks (acc, gyr) replacing the part's, SI per sqrt(s).
    pub random_walk: [Option<f64>; 2],
}

impl SimChoice {
    pub fn calibration(rate: f64, seed: u64) -> Self {
        Self {
            session: SessionArg::Calibration,
            rate,
            seed,
            poses: 40,
            noise_scale: 1.0,
            error_scale: 1.0,
            unit_seed: None,
            duration_s: 3600.0,
            noise_density: [None; 2],
            random_walk: [None; 2],
        }
    }
}

/// The simulated session `simulate` and `demo` use: an MPU-9250-like unit.
pub fn simulated_session(c: &SimChoice) -> Result<sim::SimOutput> {
    let mut spec = SensorSpec::mpu9250_like();
    for (i, t) in [&mut spec.acc, &mut spec.gyr].into_iter().enumerate() {
        t.noise_density *= c.noise_scale;
        t.bias_random_walk *= c.noise_scale;
        // The simulator's density is the one-sided datasheet figure D, whose Allan white-noise
        // coefficient is D / sqrt(2) (see sim::sensor): the option gives the Allan figure.
        if let Some(n) = c.noise_density[i] {
            t.noise_density = n * std::f64::consts::SQRT_2;
        }
        if let Some(k) = c.random_walk[i] {
            t.bias_random_walk = k;
        }
        t.max_gain_error *= c.error_scale;
        t.max_axis_tilt_rad *= c.error_scale;
        t.max_bias_counts *= c.error_scale;
    }
    spec.gyr_max_misalignment_rad *= c.error_scale;
    let (cfg, kind) = match c.session {
        SessionArg::Calibration => {
            let mut cfg = SessionConfig::calibration(c.rate, c.seed);
            cfg.n_poses = c.poses;
            (cfg, SessionKind::Calibration)
        }
        SessionArg::Test => (
            SessionConfig::closed_loop_test(c.rate, c.seed),
            SessionKind::ClosedLoopTest,
        ),
        SessionArg::Still => (
            SessionConfig {
                t_init_s: c.duration_s,
                ..SessionConfig::calibration(c.rate, c.seed)
            },
            SessionKind::Still,
        ),
    };
    spec.validate().context("setting up the simulation")?;
    let unit = sim::unit_of_seed(&spec, c.unit_seed.unwrap_or(c.seed));
    sim::simulate_with_unit(&cfg, &spec, &unit, kind).context("setting up the simulation")
}

/// The session `simulate` describes.
pub fn simulated_session_of(a: &SimulateArgs) -> Result<sim::SimOutput> {
    simulated_session(&SimChoice {
        session: a.session,
        rate: a.rate,
        seed: a.seed,
        poses: a.poses,
        noise_scale: a.noise_scale,
        error_scale: a.error_scale,
        unit_seed: a.unit_seed,
        duration_s: a.duration,
        noise_density: [a.acc_noise_density, a.gyr_noise_density],
        random_walk: [a.acc_random_walk, a.gyr_random_walk],
    })
}

fn simulate(a: &SimulateArgs) -> Result<()> {
    let out = simulated_session_of(a)?;
    let (Some(acc_file), Some(gyr_file)) = (&a.acc_file, &a.gyr_file) else {
        anyhow::bail!("simulate: give --acc-file and --gyr-file (or --port / --pty to stream)");
    };
    for p in [acc_file, gyr_file] {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    dumper::write_recording_files(acc_file, gyr_file, &out.recording)?;
    if a.truth {
        params::save_calibration(
            &with_suffix(acc_file, "truth"),
            &with_suffix(gyr_file, "truth"),
            &out.truth,
        )?;
    }
    println!(
        "simulated {} samples ({:.1} s at {} Hz): {} and {}",
        out.recording.len(),
        out.recording.duration_s(),
        a.rate,
        acc_file.display(),
        gyr_file.display()
    );
    Ok(())
}

fn pairing_summary(p: &dumper::PairReport) -> String {
    format!(
        "{} samples matched by timestamp; dropped {} accelerometer-only and {} gyroscope-only samples, {} and {} duplicate timestamps",
        p.matched, p.acc_only, p.gyr_only, p.duplicates_acc, p.duplicates_gyr
    )
}
