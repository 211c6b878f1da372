//! The `magnetometer` section of the JSON report: the parameters, their standard deviations,
//! the poses used and left out, the residuals against the readings' noise, and the
//! truth-free spread of the field's norm and dip over the poses.

use serde::Serialize;

use super::fit::{self, Fit};
use super::poses::MagPose;
use super::{MagOptions, Spread};
use crate::calib::model::rows;
use crate::calib::report::SolveJson;

/// Standard deviations of the magnetometer's parameters (`None`: not determined).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct MagStdDev {
    pub hard_iron: [Option<f64>; 3],
    pub soft_iron_rows: [[Option<f64>; 3]; 3],
    /// Of the rotation, about the accelerometer's x, y and z axes, degrees.
    pub rotation_deg: [Option<f64>; 3],
    pub field_norm: Option<f64>,
    pub dip_deg: Option<f64>,
}

impl MagStdDev {
    /// From the flat order of the derived parameters (hard iron, soft iron rows, rotation,
    /// norm, dip).
    pub fn from_flat(v: &[Option<f64>]) -> Self {
        let g = |i: usize| v.get(i).copied().flatten();
        Self {
            hard_iron: [g(0), g(1), g(2)],
            soft_iron_rows: [[g(3), g(4), g(5)], [g(6), g(7), g(8)], [g(9), g(10), g(11)]],
            rotation_deg: [g(12), g(13), g(14)],
            field_norm: g(15),
            dip_deg: g(16),
        }
    }
}

/// A pose the fit left out.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeftOutJson {
    /// 1-based, in time order over the poses with magnetometer readings.
    pub pose: usize,
    pub at_s: f64,
    pub norm_deviation_percent: f64,
    pub dip_deviation_deg: f64,
}

/// The `magnetometer` section.
#[derive(Debug, Clone, Serialize)]
pub struct MagJson {
    pub model: &'static str,
    /// Raw units.
    pub hard_iron: [f64; 3],
    /// Symmetric, det 1, in the magnetometer's frame.
    pub soft_iron_rows: [[f64; 3]; 3],
    /// Magnetometer frame to accelerometer frame.
    pub rotation_rows: [[f64; 3]; 3],
    /// Raw units.
    pub field_norm: f64,
    pub dip_deg: f64,
    /// The strength given for the site, if any: calibrated output is scaled to it.
    pub field_ut: Option<f64>,
    pub std_dev: MagStdDev,
    pub n_poses: usize,
    pub n_used: usize,
    pub left_out: Vec<LeftOutJson>,
    /// Residual RMS of each kind, and what the readings' noise alone predicts.
    pub residual_norm_percent: f64,
    pub residual_dip_deg: f64,
    pub residual_turn_deg: f64,
    pub noise_percent: f64,
    /// How many times the noise each kind of residual is (norm, dip, turn).
    pub residual_factors: [f64; 3],
    /// The truth-free figure: the spread of the norm and the dip over the used poses.
    pub spread_norm_percent: f64,
    pub spread_dip_deg: f64,
    /// Eigenvalues of the covariance of the poses' field directions (uniform 0.333).
    pub coverage_eigenvalues: [f64; 3],
    pub solve: SolveJson,
}

#[allow(clippy::too_many_arguments)] // one call site, each argument a part of the section
pub(super) fn build(
    f: &Fit,
    std_dev: &MagStdDev,
    poses: &[MagPose],
    used: &[usize],
    left_out: &[usize],
    coverage: [f64; 3],
    spread: Spread,
    noise_percent: f64,
    opts: &MagOptions,
) -> MagJson {
    let (rn, rd, rt) = fit::residuals(poses, &f.x, &f.turns);
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = v.collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    let p = &f.params;
    MagJson {
        model: "h = R S (m - o): m raw reading, o hard iron, S soft iron (det 1), R magnetometer to accelerometer frame; |h| = field_norm",
        hard_iron: [p.hard_iron.x, p.hard_iron.y, p.hard_iron.z],
        soft_iron_rows: rows(&p.soft_iron),
        rotation_rows: rows(&p.rotation),
        field_norm: p.field_norm,
        dip_deg: p.dip_rad.to_degrees(),
        field_ut: opts.field_ut,
        std_dev: std_dev.clone(),
        n_poses: poses.len(),
        n_used: used.len(),
        left_out: left_out
            .iter()
            .map(|&k| LeftOutJson {
                pose: k + 1,
                at_s: poses[k].at_s(),
                norm_deviation_percent: rn[k] * 100.0,
                dip_deviation_deg: super::dip_deviation_deg(rd[k], f.x[12]),
            })
            .collect(),
        residual_norm_percent: 100.0 * rms(&mut used.iter().map(|&k| rn[k])),
        residual_dip_deg: rms(&mut used.iter().map(|&k| rd[k])).to_degrees(),
        residual_turn_deg: rms(&mut rt.iter().copied()).to_degrees() / 3f64.sqrt(),
        noise_percent,
        residual_factors: f.factors,
        spread_norm_percent: spread.norm_percent,
        spread_dip_deg: spread.dip_deg,
        coverage_eigenvalues: coverage,
        solve: SolveJson::new(&f.solve, "ellipsoid fit, then the rotation of the turns and dips (linear)"),
    }
}
