//! The pose changes the gyroscope stage integrates: each static interval reduced to its still
//! core ([`still_cores`]), the bias drift followed over the holds ([`drift_at`]), and the pairs
//! of consecutive cores with the corrected rates between them ([`pose_pairs`]), what the fit
//! turns into the report's rows and warnings afterwards ([`pair_reports`]).
//!
//! Invariants: cores never overlap and run forward in time, so a pose change always spans
//! forward from one core's end to the next core's start; no pair is integrated across a gap
//! (a step longer than [`GAP_FACTOR`] median periods) or over more than [`MAX_SPAN_S`]: such
//! pairs are dropped, each with a warning naming its place.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::detect::{self, Interval, RunningStats};
use super::gyro::PosePair;
use super::model::TriadParams;
use super::options::Derived;
use super::quality;
use super::report::PairReport;
use super::rotation::{self, Quat};
use super::warning::{Warning, WarningKind};
use crate::sample::Recording;

/// Chi-square limit (3 degrees of freedom) for the gyroscope still test: p ~ 1.4e-6 per window,
/// so noise alone splits a 50 s core at 1 kHz less than once in ten recordings.
const STILL_CHI2: f64 = 30.0;
/// A step longer than this many median periods is a gap: never integrate across it, and no still
/// interval spans it ([`detect::mask_gaps`]).
pub const GAP_FACTOR: f64 = 4.0;
/// A pose change longer than this is not a hand rotation between poses.
pub const MAX_SPAN_S: f64 = 20.0;

/// The still core of each static interval `ivs` (in order; `None` when it has none of
/// `min_core` samples), the gyroscope's noise `sigma` per axis. Each interval is first widened
/// by half a detector window (the window trims that much off every hold), without reaching
/// into its neighbours. With `legacy` the intervals as they are (IMU-TK's spans).
pub fn still_cores(
    gyr_stats: &RunningStats<'_>,
    gyr: &[Vector3<f64>],
    ivs: &[Interval],
    sigma: &Vector3<f64>,
    derived: &Derived,
    min_core: usize,
    legacy: bool,
) -> Vec<Option<Interval>> {
    if legacy {
        return ivs.iter().map(|iv| Some(*iv)).collect();
    }
    let n = gyr.len();
    let half = derived.win_n_samples / 2;
    (0..ivs.len())
        .into_par_iter()
        .map(|j| {
            let iv = ivs[j];
            // Widened ranges stop at the middle of the gap to a neighbour, so cores never
            // overlap and pose changes always run forward in time.
            let lo = match j {
                0 => iv.start.saturating_sub(half),
                _ => {
                    let mid = ivs[j - 1].end + (iv.start - ivs[j - 1].end) / 2;
                    (mid + 1).max(iv.start.saturating_sub(half)).min(iv.start)
                }
            };
            let hi = match ivs.get(j + 1) {
                Some(next) => {
                    let mid = iv.end + (next.start - iv.end) / 2;
                    mid.min(iv.end + half).max(iv.end)
                }
                None => (iv.end + half).min(n - 1),
            };
            detect::still_core(
                gyr_stats,
                gyr,
                Interval { start: lo, end: hi },
                sigma,
                derived.gyro_core_win_n_samples,
                STILL_CHI2,
                min_core,
            )
        })
        .collect()
}

/// The followed bias drift at time `t` (from the first sample) of a track of `(t, drift)`
/// points: linear between two, held beyond the ends, zero without points.
pub fn drift_at(track: &[(f64, Vector3<f64>)], t: f64) -> Vector3<f64> {
    let k = track.partition_point(|p| p.0 <= t);
    if k == 0 {
        return track.first().map_or(Vector3::zeros(), |p| p.1);
    }
    if k >= track.len() {
        return track.last().map_or(Vector3::zeros(), |p| p.1);
    }
    let (t0, x0) = track[k - 1];
    let (t1, x1) = track[k];
    let f = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    x0 + (x1 - x0) * f
}

/// Which samples of a core give its pose: the whole core, or (`first`, imu_tk2's legacy spans
/// with a sample count) its first samples.
pub struct PoseSelect<'a> {
    pub acc_params: &'a TriadParams,
    pub acc_stats: &'a RunningStats<'a>,
    pub first: Option<usize>,
}

impl PoseSelect<'_> {
    fn span(&self, iv: &Interval) -> Interval {
        match self.first {
            Some(n) => iv.first(n),
            None => *iv,
        }
    }

    /// The raw accelerometer mean of a core.
    pub fn mean(&self, iv: &Interval) -> Vector3<f64> {
        self.acc_stats.mean(self.span(iv))
    }

    /// The calibrated gravity direction of a core (unit, body frame).
    pub fn dir(&self, iv: &Interval) -> Vector3<f64> {
        let p = self.acc_params;
        (p.tk() * (self.mean(iv) - p.bias)).normalize()
    }
}

/// The pose changes between consecutive cores.
pub struct Pairs {
    pub pairs: Vec<PosePair>,
    /// Start and end of each, seconds from the first sample.
    pub times: Vec<(f64, f64)>,
    /// The warnings of the pose changes dropped (a gap, too long).
    pub dropped: Vec<Warning>,
    /// The raw accelerometer means of each pair's two poses.
    pub means: Vec<(Vector3<f64>, Vector3<f64>)>,
}

/// The pose changes of `cores` (consecutive ones, both with a core), each with the corrected
/// rate `rate(i)` of every sample it spans and its steps (`gyr_dt_s`, or the timestamps').
pub fn pose_pairs(
    rec: &Recording,
    cores: &[Option<Interval>],
    sel: &PoseSelect<'_>,
    rate: impl Fn(usize) -> Vector3<f64>,
    gyr_dt_s: Option<f64>,
    period_s: f64,
) -> Pairs {
    let mut out = Pairs {
        pairs: Vec::new(),
        times: Vec::new(),
        dropped: Vec::new(),
        means: Vec::new(),
    };
    let t0 = rec.t_s[0];
    for w in cores.windows(2) {
        let (Some(c0), Some(c1)) = (w[0], w[1]) else {
            continue;
        };
        let (s, e) = (c0.end, c1.start);
        if e <= s {
            continue;
        }
        let span_s = rec.t_s[e] - rec.t_s[s];
        let max_step = rec.t_s[s..=e]
            .windows(2)
            .map(|p| p[1] - p[0])
            .fold(0.0, f64::max);
        let at_s = rec.t_s[s] - t0;
        if max_step > GAP_FACTOR * period_s {
            out.dropped.push(Warning::at(
                WarningKind::DroppedForGap,
                format!(
                    "pose change at t = {at_s:.2} s dropped: a gap of {:.1} ms in the data (never integrated across)",
                    max_step * 1e3
                ),
                at_s,
                max_step * 1e3,
            ));
            continue;
        }
        if span_s > MAX_SPAN_S {
            out.dropped.push(Warning::at(
                WarningKind::DroppedTooLong,
                format!("pose change at t = {at_s:.2} s dropped: it took {span_s:.1} s (keep rotations short)"),
                at_s,
                span_s,
            ));
            continue;
        }
        let rates: Vec<Vector3<f64>> = (s..=e).map(&rate).collect();
        let dts: Vec<f64> = match gyr_dt_s {
            Some(dt) => vec![dt; e - s],
            None => rec.t_s[s..=e].windows(2).map(|p| p[1] - p[0]).collect(),
        };
        let (u0, u1) = (sel.dir(&c0), sel.dir(&c1));
        out.means.push((sel.mean(&c0), sel.mean(&c1)));
        out.pairs.push(PosePair {
            u0,
            u1,
            start: s,
            end: e,
            rates,
            dts,
        });
        out.times.push((rec.t_s[s] - t0, rec.t_s[e] - t0));
    }
    out
}

/// What the clipped gyroscope samples of the pose changes (`clipped[i]`: samples of pose change
/// `i`) mean for the gyroscope stage, when any: how many of the pose changes, the samples in
/// them, and what to do.
pub fn clipped_rotation_note(clipped: &[usize]) -> Option<String> {
    let hit = clipped.iter().filter(|k| **k > 0).count();
    (hit > 0).then(|| {
        format!(
            "{hit} of {} pose changes have clipped (saturated) gyroscope samples ({} in all), which spoil their integrated rotations: turn more slowly or use a larger gyroscope range",
            clipped.len(),
            clipped.iter().sum::<usize>()
        )
    })
}

/// The report's row of each pose change (its rotation `integrated` under the fit) and a warning
/// for each with clipped samples.
pub fn pair_reports(
    p: &Pairs,
    integrated: &[Quat],
    clipped: &[usize],
) -> (Vec<PairReport>, Vec<Warning>) {
    let mut rows = Vec::with_capacity(p.pairs.len());
    let mut warnings = Vec::new();
    // No warning for the size of a rotation: on the simulator turns of up to 180 deg, slow or
    // fast, cost no accuracy (the warning above 90 deg, imu_tk2's advice, went on the figures
    // of `quality`'s module docs). Only a clipped rate does.
    for (((pair, (t0, t1)), q), &k) in p.pairs.iter().zip(&p.times).zip(integrated).zip(clipped) {
        let res = rotation::to_matrix(q).transpose() * pair.u0 - pair.u1;
        let angle_deg = rotation::angle(q).to_degrees();
        if k > 0 {
            warnings.push(Warning::at(
                WarningKind::ClippedRotation,
                format!(
                    "pose change at t = {t0:.1} s: {k} gyroscope samples clipped (saturated), so its integrated rotation is wrong ({}): turn more slowly or use a larger gyroscope range",
                    quality::CLIPPING_COST
                ),
                *t0,
                k as f64,
            ));
        }
        rows.push(PairReport {
            t_start_s: *t0,
            t_end_s: *t1,
            angle_deg,
            residual: res.norm(),
        });
    }
    (rows, warnings)
}
