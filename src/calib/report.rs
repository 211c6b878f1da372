//! The JSON quality report of a calibration: parameters, options, per-stage solver reports and
//! quality figures. Field names carry units.

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::acc::{AccStage, MultiplierTrial};
use super::detect::InitialInterval;
use super::determined::Undetermined;
use super::gyro::{BiasFit, ScaleFit};
use super::lm::SolveReport;
use super::model::{rows, TriadParams, TriadParamsJson};
use super::options::{CalibOptions, Derived};
use crate::sample::Recording;

/// What `G` means, stated in every report (method doc, section 10).
pub const G_CONVENTION: &str = "w = T K (r - b - G a), a = calibrated accelerometer reading in m/s^2, G in raw gyroscope counts per m/s^2";

#[derive(Debug, Clone, Serialize)]
pub struct Report {
    pub tool: Tool,
    pub input: Input,
    pub options: OptionsJson,
    pub derived: Derived,
    pub initial_interval: InitialJson,
    pub accelerometer: AccJson,
    pub gyroscope: GyrJson,
    pub quality: QualityJson,
    /// Filled in by the recorder (device, rate, temperature); absent for offline calibrations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub provenance: Option<serde_json::Value>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Tool {
    pub name: &'static str,
    pub version: &'static str,
    pub model: &'static str,
    pub g_convention: &'static str,
}

#[derive(Debug, Clone, Serialize)]
pub struct Input {
    pub n_samples: usize,
    pub duration_s: f64,
    pub first_timestamp_s: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct OptionsJson {
    pub g_mag: f64,
    pub init_interval_duration: f64,
    pub gyr_dt: f64,
    pub nominal_1g_norm: Option<f64>,
    pub min_num_intervals: usize,
    pub interval_n_samples: Option<usize>,
    pub win_n_samples: Option<usize>,
    pub max_iter: usize,
    pub acc_use_means: bool,
    pub opt_gyr_b: bool,
    pub use_gyr_g: bool,
    pub init_acc_bias: Option<f64>,
    pub init_gyr_scale: Option<f64>,
    pub acc_bias_bound: bool,
    pub legacy_spans: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct InitialJson {
    pub start_s: f64,
    pub end_s: f64,
    pub at_start: bool,
    pub acc_variance_norm_counts2: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct SolveJson {
    pub termination: String,
    pub iterations: usize,
    pub initial_cost: f64,
    pub final_cost: f64,
    pub n_residuals: usize,
    pub condition_number: f64,
    pub start: String,
}

impl SolveJson {
    pub(crate) fn new(r: &SolveReport, start: &str) -> Self {
        Self {
            termination: r.termination.to_string(),
            iterations: r.iterations,
            initial_cost: r.initial_cost,
            final_cost: r.final_cost,
            n_residuals: r.n_residuals,
            condition_number: r.condition_number,
            start: start.to_string(),
        }
    }
}

/// Standard deviations (1 sigma) in the layout of the parameters; `None` marks an undetermined
/// parameter. They come from [`super::uncertainty`] (shared errors within a pose and inherited
/// ones included), or from the textbook independent-residual covariance when that cannot be
/// computed.
#[derive(Debug, Clone, Serialize)]
pub struct StdDevJson {
    pub misalignment_rows: [[Option<f64>; 3]; 3],
    pub scale: [Option<f64>; 3],
    pub bias_counts: [Option<f64>; 3],
}

impl super::determined::Sigmas for StdDevJson {
    fn scale(&self) -> [Option<f64>; 3] {
        self.scale
    }
    fn misalignment_rows(&self) -> [[Option<f64>; 3]; 3] {
        self.misalignment_rows
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct AccJson {
    pub params: TriadParamsJson,
    pub std_dev: StdDevJson,
    pub threshold_multiplier: u32,
    pub n_intervals: usize,
    pub residual_rms_mps2: f64,
    pub solve: SolveJson,
    pub trials: Vec<MultiplierTrial>,
    pub bias_bound_counts: Option<f64>,
    pub bias_at_bound: bool,
    /// Still cores the final accelerometer fit used (0: the static intervals themselves).
    pub refined_on_still_cores: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct PairReport {
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub angle_deg: f64,
    pub residual: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct GyrJson {
    pub params: TriadParamsJson,
    pub g_rows_counts_per_mps2: [[f64; 3]; 3],
    pub std_dev: StdDevJson,
    pub bias_source: String,
    pub bias_samples: usize,
    pub n_pose_pairs: usize,
    pub residual_rms: f64,
    pub solve: SolveJson,
    pub pose_pairs: Vec<PairReport>,
}

#[derive(Debug, Clone, Serialize)]
pub struct QualityJson {
    pub coverage_eigenvalues: [f64; 3],
    pub still_cores: usize,
    pub clipped_acc_samples: usize,
    pub clipped_gyr_samples: usize,
    pub max_rotation_deg: f64,
    pub warnings: Vec<String>,
    /// Parameters the poses do not determine, with the poses that would ([`super::determined`]).
    pub undetermined: Vec<Undetermined>,
}

pub(crate) struct Parts<'a> {
    pub rec: &'a Recording,
    pub opts: &'a CalibOptions,
    pub derived: &'a Derived,
    pub init: &'a InitialInterval,
    pub acc: &'a AccStage,
    /// Standard deviations of the accelerometer's solver vector ([`super::uncertainty`]).
    pub acc_std_dev: &'a [Option<f64>],
    pub acc_rms: f64,
    pub gyr: &'a ScaleFit,
    /// Standard deviations of `vec(M)`, row-major ([`super::uncertainty`]).
    pub gyr_std_dev: &'a [Option<f64>],
    pub gyr_params: &'a TriadParams,
    pub gyr_g: &'a Matrix3<f64>,
    pub gyr_rms: f64,
    pub bias_source: &'a str,
    pub bias_fit: &'a BiasFit,
    pub pairs: Vec<PairReport>,
    pub n_cores: usize,
    pub coverage: [f64; 3],
    pub clipped_acc: usize,
    pub clipped_gyr: usize,
    pub undetermined: Vec<Undetermined>,
    pub warnings: Vec<String>,
}

/// The accelerometer's standard deviations from those of its solver vector (see
/// [`super::acc::AccProblem`] for the layout).
pub(crate) fn acc_std(sd: &[Option<f64>]) -> StdDevJson {
    let s = |i: usize| sd.get(i).copied().flatten();
    StdDevJson {
        misalignment_rows: [
            [Some(0.0), s(0), s(1)],
            [Some(0.0), Some(0.0), s(2)],
            [Some(0.0), Some(0.0), Some(0.0)],
        ],
        scale: [s(3), s(4), s(5)],
        bias_counts: [s(6), s(7), s(8)],
    }
}

/// Standard deviations of `T` and `K` from those of `M = T K` (first order: `T_ij = M_ij / K_j`).
pub(crate) fn gyr_std(sd: &[Option<f64>], scale: &Vector3<f64>) -> StdDevJson {
    let s = |i: usize| sd.get(i).copied().flatten();
    let mut mis = [[Some(0.0); 3]; 3];
    for (a, row) in mis.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            if a != b {
                *v = s(3 * a + b).map(|x| x / scale[b].abs());
            }
        }
    }
    StdDevJson {
        misalignment_rows: mis,
        scale: [s(0), s(4), s(8)],
        bias_counts: [None, None, None],
    }
}

pub(crate) fn build(p: Parts<'_>) -> Report {
    let o = p.opts;
    let t0 = p.rec.t_s.first().copied().unwrap_or(0.0);
    let max_rotation_deg = p.pairs.iter().map(|x| x.angle_deg).fold(0.0, f64::max);
    Report {
        tool: Tool {
            name: env!("CARGO_PKG_NAME"),
            version: env!("CARGO_PKG_VERSION"),
            model: "x = T K (r - b); T unit diagonal (accelerometer: upper triangular), K diagonal",
            g_convention: G_CONVENTION,
        },
        input: Input {
            n_samples: p.rec.len(),
            duration_s: p.rec.duration_s(),
            first_timestamp_s: t0,
        },
        options: OptionsJson {
            g_mag: o.g_mag,
            init_interval_duration: o.init_interval_duration_s,
            gyr_dt: o.gyr_dt_s.unwrap_or(-1.0),
            nominal_1g_norm: o.nominal_1g_norm,
            min_num_intervals: o.min_num_intervals,
            interval_n_samples: o.interval_n_samples,
            win_n_samples: o.win_n_samples,
            max_iter: o.max_iter,
            acc_use_means: o.acc_use_means,
            opt_gyr_b: o.opt_gyr_b,
            use_gyr_g: o.use_gyr_g,
            init_acc_bias: o.init_acc_bias,
            init_gyr_scale: o.init_gyr_scale,
            acc_bias_bound: o.acc_bias_bound,
            legacy_spans: o.legacy_spans,
        },
        derived: p.derived.clone(),
        initial_interval: InitialJson {
            start_s: p.rec.t_s[p.init.interval.start] - t0,
            end_s: p.rec.t_s[p.init.interval.end] - t0,
            at_start: p.init.at_start,
            acc_variance_norm_counts2: p.init.acc_variance_norm,
        },
        accelerometer: AccJson {
            params: (&p.acc.params).into(),
            std_dev: acc_std(p.acc_std_dev),
            threshold_multiplier: p.acc.multiplier,
            n_intervals: p.acc.intervals.len(),
            residual_rms_mps2: p.acc_rms,
            solve: SolveJson::new(&p.acc.report, &p.acc.start),
            trials: p.acc.trials.clone(),
            bias_bound_counts: p.acc.bias_bound.map(|b| b.0),
            bias_at_bound: p.acc.bias_bound.is_some_and(|b| b.1),
            refined_on_still_cores: p.acc.refined_on_cores,
        },
        gyroscope: GyrJson {
            params: p.gyr_params.into(),
            g_rows_counts_per_mps2: rows(p.gyr_g),
            std_dev: gyr_std(p.gyr_std_dev, &p.gyr_params.scale),
            bias_source: p.bias_source.to_string(),
            bias_samples: p.bias_fit.n_samples,
            n_pose_pairs: p.pairs.len(),
            residual_rms: p.gyr_rms,
            solve: SolveJson::new(&p.gyr.report, &p.gyr.start),
            pose_pairs: p.pairs,
        },
        quality: QualityJson {
            coverage_eigenvalues: p.coverage,
            still_cores: p.n_cores,
            clipped_acc_samples: p.clipped_acc,
            clipped_gyr_samples: p.clipped_gyr,
            max_rotation_deg,
            warnings: p.warnings,
            undetermined: p.undetermined,
        },
        provenance: None,
    }
}
