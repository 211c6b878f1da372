//! The calibration engine: pure, synchronous numerics (no I/O, no async).
//!
//! `calibrate(recording, options)` runs the multi-position method of Tedaldi, Pretto and
//! Menegatti with the imu_tk2 extensions:
//!
//! 1. find the initial still interval and its accelerometer variance (`detect`);
//! 2. for every threshold multiplier 2..=10, detect static intervals and fit the accelerometer
//!    (`acc`), keep the multiplier with the lowest cost per residual;
//! 3. reduce each static interval to its still core with the gyroscope, fit the gyroscope bias
//!    (and `G`) in closed form, follow its drift over the holds (each hold's mean reading
//!    measures it; a random-walk smoother, `uncertainty::track_drift`), then scale and
//!    misalignment from the rotations between poses, integrated with the followed bias (`gyro`,
//!    `rotation`). The bias written to the parameter files stays the closed-form one (imu_tk2's
//!    meaning). On 120 simulated sessions over six configurations the followed bias lowered
//!    the mean largest gyroscope scale error by 15-79 % per configuration and was better on 95
//!    of 120 (most where the bias drifts fastest: 543 -> 114 ppm);
//! 4. check coverage and plausibility (`quality`) and return the parameters with a [`Report`]
//!    and its warnings, each with its kind, place and size (`warning`, which also summarises them
//!    one line per kind for a terminal);
//! 5. the report's standard deviations (`uncertainty`): a sandwich covariance clustered by
//!    static interval (accelerometer) and by pose change (gyroscope), the accelerometer's bias
//!    drift, and what the gyroscope stage inherits (the accelerometer's covariance, the error
//!    of the gyroscope bias) propagated into it. They never change a parameter.
//!
//! A result is returned only when every check passed; otherwise a [`CalibError`] says what to
//! change in the recording or the options.

pub mod acc;
pub mod detect;
pub mod determined;
pub mod gyro;
pub mod live;
pub mod lm;
pub mod mag;
pub mod model;
pub mod options;
pub mod pose_changes;
pub mod quality;
pub mod report;
pub mod rotation;
pub mod uncertainty;
pub mod warning;

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::sample::Recording;
use detect::{Interval, RunningStats};
pub use model::{apply_recording, Calibration, TriadParams};
pub use options::CalibOptions;
pub use report::Report;
use warning::{Warning, WarningKind};

/// Why a calibration could not be made. Every message says what to change.
#[derive(Debug, thiserror::Error)]
pub enum CalibError {
    #[error("invalid option: {0}")]
    InvalidOptions(String),
    #[error("the recording has {n} samples over {duration_s:.1} s: {hint}")]
    TooShort {
        n: usize,
        duration_s: f64,
        hint: String,
    },
    #[error("no still stretch of {need_s} s found (the longest still stretch is {longest_s:.1} s, at t = {at_s:.1} s): hold the IMU still for at least {need_s} s at the start, or lower --init_interval_duration")]
    NoInitialInterval {
        need_s: f64,
        longest_s: f64,
        at_s: f64,
    },
    #[error("found {found} static intervals of at least {min_s:.2} s ({min_samples} samples); need {need}: hold each pose still for at least {hint_s:.0} s and record more poses (the report's recommendation is more than 36)")]
    TooFewIntervals {
        found: usize,
        min_s: f64,
        min_samples: usize,
        need: usize,
        hint_s: f64,
    },
    #[error("the accelerometer fit failed at every threshold ({detail}){hint}")]
    AccSolveFailed { detail: String, hint: String },
    #[error("only {found} usable pose changes for the gyroscope (need {need}): {detail}")]
    TooFewPosePairs {
        found: usize,
        need: usize,
        detail: String,
    },
    #[error("the gyroscope fit failed ({detail}): set --init_gyr_scale to the datasheet value (rad/s per count)")]
    GyroSolveFailed { detail: String },
    #[error("the poses cover the sphere of gravity directions poorly (smallest eigenvalue of their covariance {got:.3}, need at least {need}; uniform cover: 0.333): turn the IMU so that every axis points up and down in some poses")]
    PoorCoverage { got: f64, need: f64 },
    #[error("implausible result: {0}")]
    Implausible(String),
    #[error("use_gyr_G: the poses do not determine G (acceleration scatter {got:.3} (m/s^2)^2): record poses with gravity along every axis")]
    GUndetermined { got: f64 },
    #[error("calibration cancelled")]
    Cancelled,
}

/// A finished calibration.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub calibration: Calibration,
    pub report: Report,
    /// Static intervals (time spans from the first sample, s) found by the accelerometer
    /// detector, for plots.
    pub static_intervals_s: Vec<(f64, f64)>,
    /// The still cores (time spans from the first sample, s) the final fits used.
    pub still_cores_s: Vec<(f64, f64)>,
    /// The report's warnings (same sentences, same order), with their kind, place and size for
    /// [`warning::summarize`].
    pub warnings: Vec<Warning>,
    /// The textbook standard deviations (accelerometer, gyroscope) that treat every residual as
    /// independent and ignore what the gyroscope stage inherits; too small (see
    /// [`uncertainty`]). Kept only to compare against the report's in the accuracy bench.
    pub iid_std_dev: [report::StdDevJson; 2],
    /// The report's standard deviations before the small-sample factor
    /// (`uncertainty::small_sample`), to measure what that factor does.
    pub first_order_std_dev: [report::StdDevJson; 2],
}

fn cancelled(opts: &CalibOptions) -> bool {
    opts.cancel
        .as_ref()
        .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
}

/// Calibrate both triads from one recording.
pub fn calibrate(rec: &Recording, opts: &CalibOptions) -> Result<Outcome, CalibError> {
    run(rec, opts, false).map_err(|h| h.error)
}

/// Why [`run`] stopped, with the accelerometer's figures when its stage got that far.
pub(crate) struct Halt {
    pub error: CalibError,
    /// The accelerometer stage's standard deviations and scales, when it was solved (boxed:
    /// they would make every `Result` of [`run`] several hundred bytes).
    pub acc: Option<Box<(report::StdDevJson, Vector3<f64>)>>,
}

impl From<CalibError> for Halt {
    fn from(error: CalibError) -> Self {
        Halt { error, acc: None }
    }
}

/// The calibration; `live` (a session still being recorded, [`live`]) lets poor coverage and
/// implausible figures through, since they only mean "not enough poses yet", and hands the
/// accelerometer's figures out when the gyroscope stage cannot be solved yet.
pub(crate) fn run(rec: &Recording, opts: &CalibOptions, live: bool) -> Result<Outcome, Halt> {
    opts.validate().map_err(CalibError::InvalidOptions)?;
    let n = rec.len();
    let period =
        rec.median_period_s()
            .filter(|p| *p > 0.0)
            .ok_or_else(|| CalibError::TooShort {
                n,
                duration_s: rec.duration_s(),
                hint: "record at least the initial still period and the poses".into(),
            })?;
    let derived = opts.derive(period);
    let mut warnings: Vec<Warning> = Vec::new();
    if rec.duration_s() < opts.init_interval_duration_s || n < 2 * derived.win_n_samples {
        return Err(CalibError::TooShort {
            n,
            duration_s: rec.duration_s(),
            hint: format!(
                "hold the IMU still for at least {} s at the start (or lower --init_interval_duration), then record at least {} poses held still for 3 s each",
                opts.init_interval_duration_s, opts.min_num_intervals
            ),
        }.into());
    }

    // Phase timings for `RUST_LOG=debug`; the engine reads no clock for anything else.
    let clock = std::time::Instant::now();
    let phase = |name: &str| {
        tracing::debug!(
            "calibrate: {name} done at {:.1} ms",
            clock.elapsed().as_secs_f64() * 1e3
        )
    };
    // 1. Initial interval.
    let ((acc_stats, var_norms), gyr_stats) = rayon::join(
        || {
            let s = RunningStats::new(&rec.acc_raw);
            let mut v = detect::window_variance_norms(&s, n, derived.win_n_samples);
            // The gap rule of the pose changes holds for the still intervals too.
            detect::mask_gaps(
                &mut v,
                &rec.t_s,
                derived.win_n_samples,
                pose_changes::GAP_FACTOR * period,
            );
            (s, v)
        },
        || RunningStats::new(&rec.gyr_raw),
    );
    let init = detect::find_initial_interval(
        &rec.t_s,
        &acc_stats,
        &var_norms,
        opts.init_interval_duration_s,
        10.0,
    )
    .ok_or_else(|| longest_still(rec, &var_norms, opts))?;
    let init_mean = acc_stats.mean(init.interval);
    phase("initial interval");
    // Noise-free data has zero variance; a floor far below any real noise keeps thresholds > 0.
    let base_threshold = init
        .acc_variance_norm
        .max((1e-9 * init_mean.norm()).powi(2))
        .max(f64::MIN_POSITIVE);

    // 2. Accelerometer.
    let lm_opts = lm::Options {
        max_iter: opts.max_iter,
        cancel: opts.cancel.clone(),
        ..Default::default()
    };
    let user_acc_start =
        (opts.nominal_1g_norm.is_some() || opts.init_acc_bias.is_some()).then(|| {
            let nominal = opts.nominal_1g_norm.unwrap_or(16384.0);
            let b = opts.init_acc_bias.unwrap_or(1.0);
            TriadParams::nominal(opts.g_mag / nominal, Vector3::new(b, b, b))
        });
    let bias_bound = opts.acc_bias_bound.then(|| {
        let nominal = opts.nominal_1g_norm.unwrap_or(16384.0);
        (2.0 * (init_mean.norm() - nominal).abs()).max(1.0)
    });
    let acc_inputs = acc::AccInputs {
        acc: &rec.acc_raw,
        stats: &acc_stats,
        var_norms: &var_norms,
        base_threshold,
        interval_n_samples: derived.interval_n_samples,
        use_whole_intervals: derived.use_whole_intervals,
        block_n: derived.acc_block_n_samples,
        use_means: opts.acc_use_means,
        min_intervals: opts.min_num_intervals,
        g_mag: opts.g_mag,
        user_start: user_acc_start,
        bias_bound,
        lm: lm_opts.clone(),
    };
    let (trials, acc_stage) = acc::run(&acc_inputs);
    if cancelled(opts) {
        return Err(CalibError::Cancelled.into());
    }
    phase("accelerometer");
    let mut acc_stage = match acc_stage {
        Some(s) => s,
        None => return Err(acc::failure(&trials, opts, &derived, period).into()),
    };
    // 3. Still cores: the part of each static interval in which the gyroscope is still. Each
    // interval is first widened by half a detector window (the window trims that much off every
    // hold), without reaching into its neighbours.
    let sigma = gyr_stats.variance(init.interval).map(f64::sqrt);
    let sigma = sigma.map(|s| s.max(1e-9));
    let min_core = (derived.gyro_core_win_n_samples).max(derived.interval_n_samples / 4);
    let cores = pose_changes::still_cores(
        &gyr_stats,
        &rec.gyr_raw,
        &acc_stage.intervals,
        &sigma,
        &derived,
        min_core,
        opts.legacy_spans,
    );
    let valid_cores: Vec<Interval> = cores.iter().flatten().copied().collect();
    // In the time-derived default mode the accelerometer is refitted on the still cores: whole
    // holds, nothing of the slow start or end of a rotation.
    if derived.use_whole_intervals
        && !opts.legacy_spans
        && valid_cores.len() >= opts.min_num_intervals
    {
        let samples = acc::residual_samples(&acc_inputs, &valid_cores);
        let problem = acc::AccProblem {
            samples: &samples,
            g_mag: opts.g_mag,
            bias_bound,
        };
        let rep = lm::solve(&problem, problem.vector(&acc_stage.params), &lm_opts);
        if rep.is_usable() {
            acc_stage.params = problem.params(&rep.x);
            acc_stage.report = rep;
            acc_stage.refined_on_cores = valid_cores.len();
        }
    }
    // Coverage, before any plausibility check: an axis that the poses never excite leaves its
    // scale and bias undetermined, and the message should say so rather than "implausible".
    let dirs_for_coverage: Vec<Vector3<f64>> = valid_cores
        .iter()
        .map(|iv| acc_stage.params.tk() * (acc_stats.mean(*iv) - acc_stage.params.bias))
        .collect();
    let cov = quality::coverage_eigenvalues(&dirs_for_coverage);
    if cov[0] < quality::MIN_COVERAGE_EIGENVALUE && !live {
        return Err(CalibError::PoorCoverage {
            got: cov[0],
            need: quality::MIN_COVERAGE_EIGENVALUE,
        }
        .into());
    }
    if cov[0] < quality::WARN_COVERAGE_EIGENVALUE {
        warnings.push(Warning::plain(
            WarningKind::LowCoverage,
            format!(
                "coverage of gravity directions is low (smallest eigenvalue {:.3}, uniform 0.333)",
                cov[0]
            ),
        ));
    }
    let acc_params = acc_stage.params;
    let acc_rms = rms(acc_stage.report.final_cost, acc_stage.report.n_residuals);
    if let Some(why) = quality::implausibility(
        "accelerometer",
        &acc_params,
        acc_rms,
        quality::MAX_ACC_RMS_FRACTION_OF_G * opts.g_mag,
    ) {
        if !live {
            return Err(CalibError::Implausible(why).into());
        }
    }
    // The accelerometer's clustered covariance, one cluster per interval of its final fit
    // (`uncertainty`); the textbook figures only when it cannot be computed.
    let acc_clusters: &[Interval] = if acc_stage.refined_on_cores > 0 {
        &valid_cores
    } else {
        &acc_stage.intervals
    };
    let acc_mid_s: Vec<f64> = acc_clusters
        .iter()
        .map(|iv| 0.5 * (rec.t_s[iv.start] + rec.t_s[iv.end]) - rec.t_s[0])
        .collect();
    phase("accelerometer checks");
    let acc_cov = uncertainty::acc_covariance(
        &acc_inputs,
        acc_clusters,
        &acc_mid_s,
        &acc_stage.report.x,
        lm_opts.undetermined_rel_eps,
    );
    phase("accelerometer uncertainty");
    let acc_std_dev = acc_cov
        .as_ref()
        .map_or_else(|| acc_stage.report.std_dev.clone(), |c| c.std_dev());
    let acc_first_order = acc_cov.as_ref().map_or_else(
        || acc_stage.report.std_dev.clone(),
        |c| c.first_order_std_dev(),
    );
    // From here on a failure still has the accelerometer's figures to give (live sessions).
    let acc_figures = (report::acc_std(&acc_std_dev), acc_params.scale);
    let halt = |error: CalibError| Halt {
        error,
        acc: Some(Box::new(acc_figures.clone())),
    };
    if acc_stage.intervals.len() < options::RECOMMENDED_INTERVALS {
        warnings.push(Warning::plain(
            WarningKind::FewIntervals,
            format!(
                "{} static intervals: fewer than the recommended {}",
                acc_stage.intervals.len(),
                options::RECOMMENDED_INTERVALS
            ),
        ));
    }
    let acc_cal = |i: usize| acc_params.apply(&rec.acc_raw[i]);

    phase("still cores");
    let n_no_core = cores.iter().filter(|c| c.is_none()).count();
    if n_no_core > 0 {
        warnings.push(Warning::plain(
            WarningKind::NoStillCore,
            format!(
                "{n_no_core} static intervals had no gyroscope-still part of {} samples and were not used by the gyroscope stage",
                min_core
            ),
        ));
    }
    let use_g = opts.use_gyr_g;
    let (bias_fit, bias_source) = if opts.opt_gyr_b || use_g {
        let f = gyro::fit_bias(&rec.gyr_raw, acc_cal, &valid_cores, use_g).ok_or_else(|| {
            halt(CalibError::TooFewPosePairs {
                found: 0,
                need: opts.min_num_intervals - 1,
                detail: "no still samples for the gyroscope bias".into(),
            })
        })?;
        let src = if use_g {
            "all static intervals, with G (closed-form least squares)"
        } else {
            "all static intervals (mean, closed form)"
        };
        (f, src)
    } else {
        let f =
            gyro::fit_bias(&rec.gyr_raw, acc_cal, &[init.interval], false).ok_or_else(|| {
                halt(CalibError::TooFewPosePairs {
                    found: 0,
                    need: opts.min_num_intervals - 1,
                    detail: "empty initial interval".into(),
                })
            })?;
        (f, "initial still interval (mean)")
    };
    if let Some(ex) = bias_fit.g_excitation {
        if ex < 1.0 {
            return Err(halt(CalibError::GUndetermined { got: ex }));
        }
    }
    let gyr_bias = bias_fit.bias;
    let gyr_g = bias_fit.g;

    let t_of = |i: usize| rec.t_s[i] - rec.t_s[0];
    let var = sigma.component_mul(&sigma);
    let sources: Vec<Interval> = if opts.opt_gyr_b || use_g {
        valid_cores.clone()
    } else {
        vec![init.interval]
    };
    let bias = uncertainty::BiasModel {
        noise_var: var / bias_fit.n_samples.max(1) as f64,
        sources: sources
            .iter()
            .map(|iv| (t_of(iv.start), t_of(iv.end), iv.len()))
            .collect(),
        holds: valid_cores
            .iter()
            .map(|iv| {
                let a = acc_params.apply(&acc_stats.mean(*iv));
                let d = gyr_stats.mean(*iv) - gyr_bias - gyr_g * a;
                (
                    0.5 * (t_of(iv.start) + t_of(iv.end)),
                    d,
                    var / iv.len() as f64,
                )
            })
            .collect(),
        fitted_per_axis: match (use_g, opts.opt_gyr_b) {
            (true, _) => 4,
            (false, true) => 1,
            (false, false) => 0,
        },
    };
    // The bias drifts over a session; each hold measures it (its mean reading minus `b + G a`).
    // The pairs are integrated with the drift followed over the holds, linear between two (not
    // with `legacy_spans`, imu_tk2's stage); the bias of the parameter files stays the constant
    // one (imu_tk2's meaning).
    let tr = if opts.legacy_spans {
        Vec::new()
    } else {
        uncertainty::track_drift(&bias)
    };
    let t0 = rec.t_s[0];
    let sel = pose_changes::PoseSelect {
        acc_params: &acc_params,
        acc_stats: &acc_stats,
        first: (opts.legacy_spans && !derived.use_whole_intervals)
            .then_some(derived.interval_n_samples),
    };
    let found = pose_changes::pose_pairs(
        rec,
        &cores,
        &sel,
        |i| {
            rec.gyr_raw[i]
                - gyr_bias
                - gyr_g * acc_cal(i)
                - pose_changes::drift_at(&tr, rec.t_s[i] - t0)
        },
        opts.gyr_dt_s,
        period,
    );
    let pose_changes::Pairs {
        pairs,
        dropped,
        means: pose_means,
        ..
    } = &found;
    warnings.extend(dropped.iter().cloned());
    let need_pairs = opts.min_num_intervals - 1;
    if pairs.len() < need_pairs {
        return Err(halt(CalibError::TooFewPosePairs {
            found: pairs.len(),
            need: need_pairs,
            detail: if dropped.is_empty() {
                format!(
                    "{} of {} static intervals have a still part: hold each pose still",
                    valid_cores.len(),
                    acc_stage.intervals.len()
                )
            } else {
                dropped
                    .iter()
                    .map(|w| w.text.as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            },
        }));
    }

    phase("pose pairs");
    // Clipping, before the gyroscope fit: a saturated rate makes the integrated rotation of its
    // pose change short, and the fit then fails as "implausible" or is biased; the message
    // should name the cause. Samples outside the static intervals are the moving ones.
    let (clipped_acc, gyr_clip_mask) =
        quality::clipped_while_moving(&rec.acc_raw, &rec.gyr_raw, &acc_stage.intervals);
    let clipped_gyr = gyr_clip_mask.iter().filter(|c| **c).count();
    // Clipped gyroscope samples of each pose change (0 for most).
    let pair_clipped: Vec<usize> = pairs
        .iter()
        .map(|p| {
            gyr_clip_mask[p.start..=p.end]
                .iter()
                .filter(|c| **c)
                .count()
        })
        .collect();
    let clip_note = pose_changes::clipped_rotation_note(&pair_clipped);
    if let Some(note) = &clip_note {
        tracing::debug!("calibrate: {note}");
    }
    let with_clip_note = |why: String| match &clip_note {
        Some(note) => format!("{why}; {note}"),
        None => why,
    };
    // Scale and misalignment.
    let mut starts = Vec::new();
    if let Some(s) = opts.init_gyr_scale {
        starts.push(("user".to_string(), s));
    }
    if let Some(s) = gyro::data_scale_start(pairs) {
        starts.push(("data".to_string(), s));
    }
    if starts.is_empty() {
        starts.push((
            "imu_tk2 default".to_string(),
            options::IMUTK2_INIT_GYR_SCALE,
        ));
    }
    phase("gyroscope start");
    let (fit, reports) = gyro::fit_scale(pairs, &starts, &lm_opts);
    phase("gyroscope solve");
    if cancelled(opts) {
        return Err(CalibError::Cancelled.into());
    }
    let fit = fit.ok_or_else(|| {
        halt(CalibError::GyroSolveFailed {
            detail: with_clip_note(
                reports
                    .iter()
                    .map(|r| r.termination.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
        })
    })?;
    let gyr_params = TriadParams::from_tk(&fit.m, gyr_bias).ok_or_else(|| {
        halt(CalibError::GyroSolveFailed {
            detail: "a diagonal entry of T K is zero".into(),
        })
    })?;
    let gyr_rms = rms(fit.report.final_cost, fit.report.n_residuals);
    if let Some(why) =
        quality::implausibility("gyroscope", &gyr_params, gyr_rms, quality::MAX_GYR_RMS)
    {
        if !live {
            return Err(CalibError::Implausible(with_clip_note(why)).into());
        }
    }
    // Once, for the report's rotations here and the uncertainty below.
    let sensitivities: Vec<gyro::PairSensitivity> = pairs
        .par_iter()
        .map(|p| gyro::pair_sensitivities(&fit.m, p))
        .collect();
    let integrated: Vec<rotation::Quat> = sensitivities.iter().map(|s| s.q).collect();
    let (pair_reports, clipped_warnings) =
        pose_changes::pair_reports(&found, &integrated, &pair_clipped);
    warnings.extend(clipped_warnings);

    let calibration = Calibration {
        acc: acc_params,
        gyr: gyr_params,
        gyr_g,
    };
    if clipped_acc + clipped_gyr > 0 {
        warnings.push(Warning::plain(
            WarningKind::Clipped,
            format!(
                "{clipped_acc} accelerometer and {clipped_gyr} gyroscope samples look clipped (saturated): rotate more slowly or use a larger full-scale range"
            ),
        ));
    }
    let t0 = rec.t_s[0];
    let static_intervals_s: Vec<(f64, f64)> = acc_stage
        .intervals
        .iter()
        .map(|iv| (rec.t_s[iv.start] - t0, rec.t_s[iv.end] - t0))
        .collect();
    phase("quality");
    let gyr_std_dev = {
        let acc_problem = acc::AccProblem {
            samples: &[],
            g_mag: opts.g_mag,
            bias_bound,
        };
        let gyr_cov = acc_cov.as_ref().and_then(|acc_cov| {
            uncertainty::gyro_covariance(&uncertainty::GyroInputs {
                pairs,
                m: &fit.m,
                sensitivities: &sensitivities,
                pose_means,
                acc_x: &acc_stage.report.x,
                acc_problem: &acc_problem,
                acc_cov,
                bias: &bias,
                rel_eps: lm_opts.undetermined_rel_eps,
            })
        });
        gyr_cov.map_or_else(
            || (fit.report.std_dev.clone(), fit.report.std_dev.clone()),
            |c| (c.std_dev(), c.first_order_std_dev()),
        )
    };
    let (gyr_std_dev, gyr_first_order) = gyr_std_dev;
    phase("uncertainty");
    let iid_std_dev = [
        report::acc_std(&acc_stage.report.std_dev),
        report::gyr_std(&fit.report.std_dev, &gyr_params.scale),
    ];
    // Parameters the poses leave loose: named, with the poses that would pin them.
    let undetermined = determined::find_both(
        (&report::acc_std(&acc_std_dev), &acc_params),
        (
            &report::gyr_std(&gyr_std_dev, &gyr_params.scale),
            &gyr_params,
        ),
    );
    for u in &undetermined {
        warnings.push(Warning::plain(WarningKind::Undetermined, u.sentence()));
    }
    let report = report::build(report::Parts {
        rec,
        opts,
        derived: &derived,
        init: &init,
        acc: &acc_stage,
        acc_std_dev: &acc_std_dev,
        acc_rms,
        gyr: &fit,
        gyr_std_dev: &gyr_std_dev,
        gyr_params: &gyr_params,
        gyr_g: &gyr_g,
        gyr_rms,
        bias_source,
        bias_fit: &bias_fit,
        pairs: pair_reports,
        n_cores: valid_cores.len(),
        coverage: cov,
        clipped_acc,
        clipped_gyr,
        undetermined,
        warnings: warnings.iter().map(|w| w.text.clone()).collect(),
    });
    let still_cores_s = valid_cores
        .iter()
        .map(|iv| (rec.t_s[iv.start] - t0, rec.t_s[iv.end] - t0))
        .collect();
    Ok(Outcome {
        calibration,
        report,
        static_intervals_s,
        still_cores_s,
        warnings,
        iid_std_dev,
        first_order_std_dev: [
            report::acc_std(&acc_first_order),
            report::gyr_std(&gyr_first_order, &gyr_params.scale),
        ],
    })
}

fn rms(cost: f64, n: usize) -> f64 {
    (2.0 * cost / n.max(1) as f64).sqrt()
}

/// The error for a missing initial interval, with the longest quiet stretch found.
fn longest_still(rec: &Recording, var_norms: &[f64], opts: &CalibOptions) -> CalibError {
    let (longest_s, at_s) = detect::longest_quiet(&rec.t_s, var_norms);
    CalibError::NoInitialInterval {
        need_s: opts.init_interval_duration_s,
        longest_s,
        at_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::Sample;

    /// Deterministic standard normal numbers (SplitMix64 + Box-Muller): no test depends on a
    /// random crate's stream.
    struct Noise(u64);
    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let u = self.uniform().max(1e-300);
            let v = self.uniform();
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    /// A session whose rotations are all about the body x axis: gravity stays in the y-z
    /// plane, so the x axis of the accelerometer is never excited.
    fn planar_session() -> Recording {
        let rate = 100.0;
        let dt = 1.0 / rate;
        let g = 9.805622;
        let mut rec = Recording::default();
        let mut noise = Noise(7);
        let mut angle = 0.0f64;
        let mut t = 0.0;
        let mut push = |t: f64, angle: f64, rate_x: f64, noise: &mut Noise| {
            // Gravity in the body frame after rotating by `angle` about x (z up at the start).
            let f = Vector3::new(0.0, g * angle.sin(), g * angle.cos());
            let acc = f * 1000.0
                + Vector3::new(50.0, -20.0, 10.0)
                + Vector3::new(noise.normal(), noise.normal(), noise.normal()) * 3.0;
            let gyr = Vector3::new(rate_x, 0.0, 0.0) * 5000.0
                + Vector3::new(3.0, -4.0, 5.0)
                + Vector3::new(noise.normal(), noise.normal(), noise.normal()) * 2.0;
            rec.push(Sample {
                t_s: t,
                acc_raw: acc,
                gyr_raw: gyr,
            });
        };
        while t < 60.0 {
            push(t, angle, 0.0, &mut noise);
            t += dt;
        }
        for pose in 0..24 {
            let step = if pose % 3 == 2 { -0.9 } else { 0.9 };
            let start = angle;
            let dur = 1.2;
            let t0 = t;
            while t < t0 + dur {
                let s = (t - t0) / dur;
                let prof = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                let dprof = (30.0 * s * s - 60.0 * s.powi(3) + 30.0 * s.powi(4)) / dur;
                push(t, start + step * prof, step * dprof, &mut noise);
                t += dt;
            }
            angle = start + step;
            let t1 = t;
            while t < t1 + 3.0 {
                push(t, angle, 0.0, &mut noise);
                t += dt;
            }
        }
        rec
    }

    #[test]
    fn poses_in_one_plane_are_refused_as_poor_coverage() {
        let err = calibrate(&planar_session(), &CalibOptions::default())
            .expect_err("a planar session must not calibrate");
        assert!(
            matches!(err, CalibError::PoorCoverage { .. }),
            "expected poor coverage, got: {err}"
        );
        assert!(err.to_string().contains("every axis points up and down"));
    }

    /// A case of the accuracy bench's rotation sweep, by name.
    fn rotation_case(name: &str) -> crate::eval::accuracy::Case {
        crate::eval::accuracy::rotation_cases()
            .into_iter()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("no rotation case {name}"))
    }

    #[test]
    fn turns_of_135_to_180_degrees_calibrate_the_gyroscope_as_well_as_smaller_ones() {
        // The conclusion of `quality`'s module docs, cheaply: 200 Hz sessions of 135-180 deg
        // turns, slow (1-2 s, peaks ~250 deg/s) and fast (0.3-0.6 s, ~840 deg/s), meet the
        // gyroscope target of the 60-85 deg sessions (500 ppm, tests/accuracy.rs), carry no
        // warning about their turns, and every scale error is within 3 of its reported sigma
        // (a systematic integration error of large turns would show as a z beyond 3: the
        // sigmas are about 50 ppm per axis here). On 20 seeds their median errors are 0.73
        // and 0.51 of the 60-85 deg case's.
        use crate::eval::accuracy::{normalised_errors, run_case, Entry, Sensor};
        let opts = CalibOptions::default();
        for name in ["200 Hz, 135-180 deg, slow", "200 Hz, 135-180 deg, fast"] {
            let case = rotation_case(name);
            for seed in 1..=4 {
                let r = run_case(&case, seed, &opts);
                assert!(r.error.is_none(), "{name} seed {seed}: {:?}", r.error);
                assert_eq!(r.clipped_samples, 0, "{name} seed {seed}");
                let ppm = r.gyr.max_scale_ppm();
                assert!(ppm < 500.0, "{name} seed {seed}: gyro scale {ppm:.0} ppm");
                assert!(
                    r.warnings
                        .iter()
                        .all(|w| !w.contains("rotat") && !w.contains("clipped")),
                    "{name} seed {seed}: {:?}",
                    r.warnings
                );
                let zs = normalised_errors(&case, seed, &opts).expect("calibration");
                let gyr_scale: Vec<f64> = zs
                    .iter()
                    .filter(|z| z.sensor == Sensor::Gyr && z.entry == Entry::Scale)
                    .map(|z| z.z)
                    .collect();
                assert_eq!(gyr_scale.len(), 3);
                assert!(
                    gyr_scale.iter().all(|z| z.abs() < 3.0),
                    "{name} seed {seed}: gyro scale z {gyr_scale:?}"
                );
            }
        }
    }

    #[test]
    fn fast_flips_that_clip_the_gyroscope_are_named_as_the_cause_of_the_failure() {
        // +-250 deg/s and 135-180 deg flips in 0.3-0.6 s: every pose change clips, and the fit
        // is implausible on every seed of the bench; the error says why and what to do.
        let case = rotation_case("200 Hz, 250 dps, 135-180 deg, fast");
        let r = crate::eval::accuracy::run_case(&case, 1, &CalibOptions::default());
        assert!(r.clipped_samples > 0);
        let err = r.error.expect("a clipped session must not calibrate");
        assert!(err.starts_with("implausible result: gyroscope"), "{err}");
        assert!(
            err.contains("pose changes have clipped (saturated) gyroscope samples")
                && err.contains("turn more slowly or use a larger gyroscope range"),
            "{err}"
        );
    }

    #[test]
    fn clipped_pose_changes_are_warned_one_by_one_and_summarised_in_one_line() {
        // +-234 deg/s with 1-2 s turns of 135-180 deg: on seed 4 the fastest two turns clip
        // (43 samples), and the calibration still passes its plausibility checks, with a
        // gyroscope scale error several times the unclipped sessions'.
        let case = rotation_case("200 Hz, 234 dps, 135-180 deg, slow");
        let session =
            crate::eval::accuracy::calibration_session(&case, 4).expect("simulated session");
        assert!(session.clipped_samples > 0);
        let o = calibrate(&session.recording, &CalibOptions::default()).expect("calibration");
        let clipped: Vec<&Warning> = o
            .warnings
            .iter()
            .filter(|w| w.kind == WarningKind::ClippedRotation)
            .collect();
        assert_eq!(clipped.len(), 2, "{:?}", o.warnings);
        // Every clipped sample the simulator made is found, and all of them in the two pose
        // changes.
        assert_eq!(
            o.report.quality.clipped_gyr_samples,
            session.clipped_samples
        );
        let in_pairs: f64 = clipped.iter().filter_map(|w| w.value).sum();
        assert_eq!(in_pairs, session.clipped_samples as f64);
        for w in &clipped {
            assert!(w.text.starts_with("pose change at t = "), "{}", w.text);
            assert!(
                w.text.contains("gyroscope samples clipped (saturated)"),
                "{}",
                w.text
            );
        }
        let pose_changes = o.report.gyroscope.n_pose_pairs;
        let lines = warning::summarize(&o.warnings, pose_changes);
        let summary: Vec<&String> = lines
            .iter()
            .filter(|l| l.contains("pose changes have clipped"))
            .collect();
        assert_eq!(summary.len(), 1, "{lines:?}");
        assert!(
            summary[0].starts_with(&format!("2 of {pose_changes} pose changes have clipped")),
            "{}",
            summary[0]
        );
    }
}
