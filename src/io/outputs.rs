//! The files a calibration writes: IMU-TK parameter files, the JSON report, optionally the
//! event-driven ini, the SVG plot and the Kalibr-form intrinsics ([`crate::io::kalibr`]). Shared
//! by `calibrate` and the recorder's hand-off.
//!
//! Invariant: all-or-nothing. Every output is formatted in memory first; then each goes to a
//! temporary file beside its target and is synced, and only when all are written are they
//! renamed into place. A failure leaves no partial result behind.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::calib::mag::MagOutcome;
use crate::calib::{self, Outcome};
use crate::io::{input, kalibr, mag_params, params};
use crate::plot;
use crate::sample::Recording;

/// Why the outputs could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("two outputs would be written to {}: give the accelerometer and gyroscope files different names", .0.display())]
    Clash(PathBuf),
    #[error("{}: the event-driven ini has no place for G (use --ini-g-line)", .0.display())]
    IniHasG(PathBuf),
    #[error("{}: {step}", path.display())]
    Io {
        path: PathBuf,
        step: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("formatting {what}")]
    Format {
        what: &'static str,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Where the outputs go and which ones are wanted.
#[derive(Debug, Clone)]
pub struct OutputPlan {
    pub acc_params: PathBuf,
    pub gyr_params: PathBuf,
    pub report: PathBuf,
    pub ini: Option<PathBuf>,
    pub ini_g_line: bool,
    pub plot: Option<PathBuf>,
    /// The intrinsics in the form of Kalibr's `scale-misalignment` model, with the mean
    /// calibrated scales as the nominal scales ([`kalibr::NominalScales::from_calibration`]).
    pub intrinsics_yaml: Option<PathBuf>,
    /// The magnetometer's parameter file ([`crate::io::mag_params`]), written when the
    /// session's magnetometer was calibrated.
    pub mag_params: Option<PathBuf>,
}

/// `<path>.<suffix>` (appending, as imu_tk2 does: `acc.mat` -> `acc.mat.params`).
pub fn with_suffix(path: &Path, suffix: &str) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".");
    s.push(suffix);
    PathBuf::from(s)
}

/// `<input>.<suffix>` next to the input (named for what a compressed input holds) or inside
/// `out_dir`.
pub fn beside_input(input_file: &Path, suffix: &str, out_dir: Option<&Path>) -> PathBuf {
    let p = input::without_gz(input_file);
    let placed = match out_dir {
        Some(dir) => dir.join(p.file_name().unwrap_or(p.as_os_str())),
        None => p,
    };
    with_suffix(&placed, suffix)
}

impl OutputPlan {
    /// imu_tk2's names: `<acc_file>.<suffix>`, `<gyr_file>.<suffix>`, `<acc_file>.<suffix>.json`,
    /// next to the inputs or inside `out_dir`. A compressed input is named for what it holds:
    /// `acc.mat.gz` gives `acc.mat.params`.
    pub fn beside(acc_file: &Path, gyr_file: &Path, suffix: &str, out_dir: Option<&Path>) -> Self {
        let acc_params = beside_input(acc_file, suffix, out_dir);
        let gyr_params = beside_input(gyr_file, suffix, out_dir);
        let report = with_suffix(&acc_params, "json");
        Self {
            acc_params,
            gyr_params,
            report,
            ini: None,
            ini_g_line: false,
            plot: None,
            intrinsics_yaml: None,
            mag_params: None,
        }
    }
}

/// Format every planned output of `outcome` (computed from `rec`).
pub fn render(
    plan: &OutputPlan,
    outcome: &Outcome,
    rec: &Recording,
    g_mag: f64,
    title: &str,
) -> Result<Vec<(PathBuf, Vec<u8>)>, OutputError> {
    render_with_mag(plan, outcome, None, rec, g_mag, title)
}

/// [`render`], with the magnetometer's calibration when the session had one: its parameter
/// file (at `plan.mag_params`) and the report's `magnetometer` section.
pub fn render_with_mag(
    plan: &OutputPlan,
    outcome: &Outcome,
    mag: Option<&MagOutcome>,
    rec: &Recording,
    g_mag: f64,
    title: &str,
) -> Result<Vec<(PathBuf, Vec<u8>)>, OutputError> {
    let cal = &outcome.calibration;
    let fmt_err = |what: &'static str| {
        move |e: std::io::Error| OutputError::Format {
            what,
            source: Box::new(e),
        }
    };
    let mut out = Vec::new();
    let mut acc_txt = Vec::new();
    params::write_imutk_acc(&mut acc_txt, &cal.acc).map_err(fmt_err("accelerometer parameters"))?;
    out.push((plan.acc_params.clone(), acc_txt));
    let mut gyr_txt = Vec::new();
    params::write_imutk_gyr(&mut gyr_txt, &cal.gyr, &cal.gyr_g)
        .map_err(fmt_err("gyroscope parameters"))?;
    out.push((plan.gyr_params.clone(), gyr_txt));
    let json_err = |e: serde_json::Error| OutputError::Format {
        what: "the report",
        source: Box::new(e),
    };
    let mut report = serde_json::to_value(&outcome.report).map_err(json_err)?;
    if let (Some(m), serde_json::Value::Object(fields)) = (mag, &mut report) {
        fields.insert(
            "magnetometer".to_owned(),
            serde_json::to_value(&m.report).map_err(json_err)?,
        );
    }
    let json = serde_json::to_vec_pretty(&report).map_err(json_err)?;
    if let (Some(m), Some(path)) = (mag, &plan.mag_params) {
        let txt = mag_params::text(&m.params).map_err(|e| OutputError::Format {
            what: "magnetometer parameters",
            source: Box::new(e),
        })?;
        out.push((path.clone(), txt.into_bytes()));
    }
    out.push((plan.report.clone(), json));
    if let Some(ini) = &plan.ini {
        let mut txt = Vec::new();
        params::write_ini(&mut txt, cal, plan.ini_g_line)
            .map_err(|_| OutputError::IniHasG(ini.clone()))?;
        out.push((ini.clone(), txt));
    }
    if let Some(path) = &plan.intrinsics_yaml {
        let nominal = kalibr::NominalScales::from_calibration(cal);
        let yaml = kalibr::intrinsics_yaml(cal, &nominal).map_err(|e| OutputError::Format {
            what: "the Kalibr intrinsics",
            source: Box::new(e),
        })?;
        out.push((path.clone(), yaml.into_bytes()));
    }
    if let Some(svg_path) = &plan.plot {
        let (acc_cal, _) = calib::apply_recording(cal, rec);
        let t0 = rec.t_s.first().copied().unwrap_or(0.0);
        let t: Vec<f64> = rec.t_s.iter().map(|t| t - t0).collect();
        let norm: Vec<f64> = acc_cal.iter().map(|v| v.norm()).collect();
        let svg = plot::acc_norm_svg(&t, &norm, &outcome.static_intervals_s, g_mag, title);
        out.push((svg_path.clone(), svg.into_bytes()));
    }
    Ok(out)
}

/// Write files all-or-nothing (see the module doc). Two outputs with the same path are refused
/// before anything is written.
pub fn write_all_atomic(files: &[(PathBuf, Vec<u8>)]) -> Result<(), OutputError> {
    for (i, (p, _)) in files.iter().enumerate() {
        if files[..i].iter().any(|(q, _)| q == p) {
            return Err(OutputError::Clash(p.clone()));
        }
    }
    let io_err = |path: &Path, step: &'static str| {
        let path = path.to_path_buf();
        move |source| OutputError::Io { path, step, source }
    };
    let mut temps: Vec<PathBuf> = Vec::with_capacity(files.len());
    let result = (|| -> Result<(), OutputError> {
        for (path, bytes) in files {
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                fs::create_dir_all(dir).map_err(io_err(dir, "creating the folder"))?;
            }
            let tmp = temp_path(path);
            temps.push(tmp.clone());
            let mut f = fs::File::create(&tmp).map_err(io_err(&tmp, "creating"))?;
            f.write_all(bytes)
                .and_then(|()| f.sync_all())
                .map_err(io_err(&tmp, "writing"))?;
        }
        for ((path, _), tmp) in files.iter().zip(&temps) {
            fs::rename(tmp, path).map_err(io_err(path, "renaming into place"))?;
        }
        Ok(())
    })();
    if result.is_err() {
        for t in &temps {
            // Best effort: a temporary that was never created is not an error here.
            let _ = fs::remove_file(t);
        }
    }
    result
}

/// `.<name>.tmp` beside `path`.
fn temp_path(path: &Path) -> PathBuf {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(path.file_name().unwrap_or(path.as_os_str()));
    tmp_name.push(".tmp");
    dir.join(tmp_name)
}
