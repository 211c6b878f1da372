//! The magnetometer's calibration from the same multi-position session: hard iron, soft iron,
//! the rotation from the magnetometer's frame to the accelerometer's, the field's norm and its
//! dip, after (and from) the accelerometer and gyroscope calibration.
//!
//! The still poses give the magnetometer's mean reading and, from the calibrated
//! accelerometer, the direction of gravity: the field keeps one strength and one angle to
//! gravity (its dip) in every pose. The calibrated gyroscope gives the rotation between poses:
//! the field stays fixed in the world while the board turns. A weighted least-squares fit of
//! these three kinds of residual ([`fit`]), started from an ellipsoid fit and a linear solve
//! for the rotation, estimates everything at once, and finds the axes' permutation and signs by
//! itself. Poses whose field disagrees with the others (iron nearby) are left out one at a
//! time, worst first, while one stands out beyond [`OUTLIER_LIMIT`] robust standard deviations.
//!
//! - [`model`]: the model `h = R S (m - o)` and its parameters;
//! - [`poses`]: the poses and rotations read off a calibrated session;
//! - [`ellipsoid`]: the algebraic ellipsoid fit that starts the fit;
//! - [`fit`]: the fit over a set of poses and its covariance;
//! - [`report`]: the `magnetometer` section of the JSON report.
//!
//! Pure and synchronous, like the rest of `calib`.

pub mod ellipsoid;
pub mod fit;
pub mod model;
pub mod poses;
pub mod report;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

use super::lm;
use super::quality::{self, MIN_COVERAGE_EIGENVALUE, WARN_COVERAGE_EIGENVALUE};
use super::warning::{Warning, WarningKind};
use super::Outcome;
use crate::sample::{MagRecording, Recording};
pub use model::MagParams;
use poses::MagPose;
pub use report::{MagJson, MagStdDev};

/// Fewest poses the magnetometer's fit takes (its 13 parameters need well more than the
/// ellipsoid's nine).
pub const MIN_POSES: usize = 12;
/// A pose whose residual exceeds this many robust standard deviations is left out (Gaussian
/// noise alone does so about once in 10^8 poses).
pub const OUTLIER_LIMIT: f64 = 6.0;
/// At most this fraction of the poses is left out; beyond it the session itself is suspect.
const MAX_LEFT_OUT: f64 = 0.25;
/// The norm varies "beyond the noise" when its residuals exceed the noise this many times and
/// [`NORM_VARIES_PERCENT`].
const NORM_VARIES_FACTOR: f64 = 3.0;
const NORM_VARIES_PERCENT: f64 = 0.5;

/// Why the magnetometer could not be calibrated. Every message says what to change.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MagError {
    #[error("{found} still poses have magnetometer readings; the magnetometer's calibration needs at least {need}: record more poses (and check that the magnetometer file covers the session)")]
    TooFewPoses { found: usize, need: usize },
    #[error("{clipped} of {poses} poses have clipped (saturated) magnetometer readings, leaving {left}: move the IMU away from strong magnets or use a larger magnetometer range")]
    Saturated {
        clipped: usize,
        poses: usize,
        left: usize,
    },
    #[error("the poses' magnetometer readings do not lie on an ellipsoid (the field directions are too poorly spread, or the field changes between poses): turn the IMU through more directions, away from iron")]
    NoEllipsoid,
    #[error("the field directions of the poses cover the sphere poorly (smallest coverage eigenvalue {min_eigenvalue:.3}, limit {limit}; uniform 0.333): turn the IMU through more directions")]
    PoorCoverage { min_eigenvalue: f64, limit: f64 },
    #[error("the magnetometer's fit failed ({0}): the poses' fields disagree; check for iron near the IMU")]
    SolveFailed(String),
    #[error("cancelled")]
    Cancelled,
}

/// Settings of the magnetometer's calibration.
#[derive(Debug, Clone, Default)]
pub struct MagOptions {
    /// The field's strength at the site, µT (e.g. from a geomagnetic model); only for the
    /// report's figures in µT.
    pub field_ut: Option<f64>,
    /// A session still being recorded (`calib::live`): poor coverage of field directions is
    /// not refused (with few poses it only means "not enough poses yet"), the warning stays.
    pub live: bool,
    pub cancel: Option<Arc<AtomicBool>>,
}

/// How much the field's norm and dip vary over the poses under some parameters: the
/// truth-free figure of a magnetometer calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// RMS of the poses' norms about their mean, percent of the mean.
    pub norm_percent: f64,
    /// RMS of the poses' dips about their mean, degrees.
    pub dip_deg: f64,
}

/// A finished magnetometer calibration.
#[derive(Debug, Clone)]
pub struct MagOutcome {
    pub params: MagParams,
    pub std_dev: MagStdDev,
    pub report: MagJson,
    pub warnings: Vec<Warning>,
    /// The poses read off the session, and which the fit used.
    pub poses: Vec<MagPose>,
    pub used: Vec<usize>,
    pub spread: Spread,
}

/// Calibrate the magnetometer of a session whose accelerometer and gyroscope `outcome`
/// calibrated; `mag` is on `rec`'s clock (the files' stamps: the outcome's spans count from
/// the recording's first sample).
pub fn calibrate(
    rec: &Recording,
    outcome: &Outcome,
    mag: &MagRecording,
    opts: &MagOptions,
) -> Result<MagOutcome, MagError> {
    let t0 = rec.t_s.first().copied().unwrap_or(0.0);
    let cores: Vec<(f64, f64)> = outcome
        .still_cores_s
        .iter()
        .map(|(a, b)| (a + t0, b + t0))
        .collect();
    let mut poses = poses::extract(rec, &outcome.calibration, &cores, mag);
    // Places in warnings and the report count from the first sample, as the other sensors'.
    for p in &mut poses {
        p.span_s = (p.span_s.0 - t0, p.span_s.1 - t0);
    }
    calibrate_poses(poses, opts)
}

/// [`calibrate`] from poses already read off the session.
pub fn calibrate_poses(poses: Vec<MagPose>, opts: &MagOptions) -> Result<MagOutcome, MagError> {
    if poses.len() < MIN_POSES {
        return Err(MagError::TooFewPoses {
            found: poses.len(),
            need: MIN_POSES,
        });
    }
    let mut warnings = Vec::new();
    let mut used: Vec<usize> = (0..poses.len())
        .filter(|&k| poses[k].clipped == 0)
        .collect();
    for (k, p) in poses.iter().enumerate().filter(|(_, p)| p.clipped > 0) {
        warnings.push(Warning::at(
            WarningKind::MagClipped,
            format!(
                "pose {} at t = {:.1} s left out of the magnetometer's fit: {} of its {} readings are clipped (saturated)",
                k + 1,
                p.at_s(),
                p.clipped,
                p.n
            ),
            p.at_s(),
            p.clipped as f64,
        ));
    }
    if used.len() < MIN_POSES {
        return Err(MagError::Saturated {
            clipped: poses.len() - used.len(),
            poses: poses.len(),
            left: used.len(),
        });
    }
    let lm_opts = lm::Options {
        cancel: opts.cancel.clone(),
        ..lm::Options::default()
    };
    let max_left_out = (poses.len() as f64 * MAX_LEFT_OUT) as usize;
    let mut left_out = Vec::new();
    let fit = loop {
        if lm_opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
        {
            return Err(MagError::Cancelled);
        }
        let Some(f) = fit::fit(&poses, &used, &lm_opts) else {
            return Err(if left_out.is_empty() {
                MagError::NoEllipsoid
            } else {
                MagError::SolveFailed(format!("after leaving out {} poses", left_out.len()))
            });
        };
        if f.solve.termination == lm::Termination::Cancelled {
            return Err(MagError::Cancelled);
        }
        match worst_pose(&poses, &used, &f) {
            Some((k, score)) if score > OUTLIER_LIMIT && left_out.len() < max_left_out => {
                used.retain(|u| *u != k);
                left_out.push(k);
                if used.len() < MIN_POSES {
                    return Err(MagError::SolveFailed(format!(
                        "{} poses left out as disturbed, {} left",
                        left_out.len(),
                        used.len()
                    )));
                }
            }
            _ => break f,
        }
    };
    let (rn, rd, _) = fit::residuals(&poses, &fit.x, &fit.turns);
    left_out.sort_unstable();
    for &k in &left_out {
        let p = &poses[k];
        warnings.push(Warning::at(
            WarningKind::MagDisturbed,
            format!(
                "pose {} at t = {:.1} s left out of the magnetometer's fit: its field differs from the other poses' (norm {:+.1} %, dip {:+.2} deg), as near iron (a steel table, a motor)",
                k + 1,
                p.at_s(),
                rn[k] * 100.0,
                dip_deviation_deg(rd[k], fit.x[12]),
            ),
            p.at_s(),
            rn[k].abs() * 100.0,
        ));
    }
    let dirs: Vec<Vector3<f64>> = used
        .iter()
        .map(|&k| fit::m_of(&fit.x) * (poses[k].mean_raw - fit::o_of(&fit.x)))
        .collect();
    let coverage = quality::coverage_eigenvalues(&dirs);
    if coverage[0] < MIN_COVERAGE_EIGENVALUE && !opts.live {
        return Err(MagError::PoorCoverage {
            min_eigenvalue: coverage[0],
            limit: MIN_COVERAGE_EIGENVALUE,
        });
    }
    if coverage[0] < WARN_COVERAGE_EIGENVALUE {
        warnings.push(Warning::plain(
            WarningKind::MagLowCoverage,
            format!(
                "the field directions of the poses cover the sphere poorly (smallest coverage eigenvalue {:.3}, uniform 0.333): the soft iron is poorly determined; turn the IMU through more directions",
                coverage[0]
            ),
        ));
    }
    let spread = spread(&fit.params, &poses, &used);
    let noise_percent = 100.0
        * (used.iter().map(|&k| fit.sigma_rel[k].powi(2)).sum::<f64>() / used.len() as f64).sqrt();
    if fit.factors[fit::NORM] > NORM_VARIES_FACTOR && spread.norm_percent > NORM_VARIES_PERCENT {
        warnings.push(Warning::plain(
            WarningKind::MagNormVaries,
            format!(
                "the field's norm varies by {:.2} % between poses after calibration, {:.0} times what the readings' noise explains: iron near the IMU, or iron that moves with it but is not rigidly fixed; the heading will be off by as much",
                spread.norm_percent, fit.factors[fit::NORM]
            ),
        ));
    }
    let std_dev = std_dev(&fit);
    let report = report::build(
        &fit,
        &std_dev,
        &poses,
        &used,
        &left_out,
        coverage,
        spread,
        noise_percent,
        opts,
    );
    Ok(MagOutcome {
        params: fit.params,
        std_dev,
        report,
        warnings,
        poses,
        used,
        spread,
    })
}

/// The dip's deviation in degrees of a dip residual `r` (of `-up . h - sin(dip)`).
fn dip_deviation_deg(r: f64, sin_dip: f64) -> f64 {
    let s = sin_dip.clamp(-1.0, 1.0);
    ((s + r).clamp(-1.0, 1.0).asin() - s.asin()).to_degrees()
}

/// The used pose that disagrees most with the fit, and by how many robust standard deviations:
/// the largest of its norm and dip residuals, and of the smaller of its two turns (a disturbed
/// pose spoils both turns that touch it; its neighbours only one each).
fn worst_pose(poses: &[MagPose], used: &[usize], f: &fit::Fit) -> Option<(usize, f64)> {
    let (rn, rd, rt) = fit::residuals(poses, &f.x, &f.turns);
    let sig = &f.sigma_rel;
    let zn: Vec<f64> = used.iter().map(|&k| (rn[k] / sig[k]).abs()).collect();
    let zd: Vec<f64> = used.iter().map(|&k| (rd[k] / sig[k]).abs()).collect();
    let zt: Vec<f64> = f
        .turns
        .iter()
        .zip(&rt)
        .map(|(&(i, j), r)| r / ((sig[i].powi(2) + sig[j].powi(2)).sqrt() * 3f64.sqrt()))
        .collect();
    let (sn, sd, st) = (robust_scale(&zn), robust_scale(&zd), robust_scale(&zt));
    used.iter()
        .enumerate()
        .map(|(u, &k)| {
            let into = f.turns.iter().position(|&(_, j)| j == k).map(|t| zt[t]);
            let out_of = f.turns.iter().position(|&(i, _)| i == k).map(|t| zt[t]);
            let turn = match (into, out_of) {
                (Some(a), Some(b)) => a.min(b) / st,
                _ => 0.0,
            };
            (k, (zn[u] / sn).max(zd[u] / sd).max(turn))
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// 1.4826 times the median of absolute values (the standard deviation of Gaussian values),
/// never below 1: the noise the readings' scatter predicts is the floor.
fn robust_scale(abs: &[f64]) -> f64 {
    if abs.is_empty() {
        return 1.0;
    }
    let mut v = abs.to_vec();
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    (1.4826 * *m).max(1.0)
}

/// How much the norm and dip of the poses `used` vary under `params`.
pub fn spread(params: &MagParams, poses: &[MagPose], used: &[usize]) -> Spread {
    let (mut norms, mut dips) = (Vec::new(), Vec::new());
    for &k in used {
        let h = params.apply(&poses[k].mean_raw);
        let n = h.norm();
        if n > 0.0 {
            norms.push(n);
            dips.push(
                (-poses[k].up.dot(&h) / n)
                    .clamp(-1.0, 1.0)
                    .asin()
                    .to_degrees(),
            );
        }
    }
    let rms_about_mean = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        let r = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt();
        (m, r)
    };
    let (mn, rn) = rms_about_mean(&norms);
    let (_, rd) = rms_about_mean(&dips);
    Spread {
        norm_percent: if mn > 0.0 { 100.0 * rn / mn } else { f64::NAN },
        dip_deg: rd,
    }
}

/// The derived parameters of `x`: hard iron (3), soft iron row-major (9), the rotation's
/// deviation from `r_ref` as a rotation vector in degrees (3), field norm, dip in degrees.
fn derived(x: &DVector<f64>, r_ref: &Matrix3<f64>) -> Option<DVector<f64>> {
    let p = fit::params_of(x)?;
    let dr = Rotation3::from_matrix_unchecked(p.rotation * r_ref.transpose()).scaled_axis();
    let mut v = Vec::with_capacity(17);
    v.extend(p.hard_iron.iter());
    for r in 0..3 {
        for c in 0..3 {
            v.push(p.soft_iron[(r, c)]);
        }
    }
    v.extend(dr.iter().map(|a| a.to_degrees()));
    v.push(p.field_norm);
    v.push(p.dip_rad.to_degrees());
    Some(DVector::from_vec(v))
}

/// Standard deviations of the derived parameters, through their Jacobian.
fn std_dev(f: &fit::Fit) -> MagStdDev {
    let r_ref = f.params.rotation;
    let Some(j) = lm::numeric_jacobian(|x| derived(x, &r_ref), &f.x, 1e-6) else {
        return MagStdDev::default();
    };
    let cov = &j * &f.cov * j.transpose();
    let sd: Vec<Option<f64>> = (0..cov.nrows())
        .map(|i| {
            let v = cov[(i, i)];
            (v.is_finite() && v >= 0.0).then(|| v.sqrt())
        })
        .collect();
    MagStdDev::from_flat(&sd)
}

#[cfg(test)]
mod tests;
