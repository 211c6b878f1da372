//! What both clocks share: the output end (origin, strict increase, the queue of emitted
//! times), the counters of what a clock had to repair, the gap rule and the median.
//!
//! The output end is where the first two invariants of the clocks are kept: whatever a clock
//! computes, the first time emitted is exactly 0 and every later one is at least the minimum
//! step after the one before (a time that would break this is moved, and counted).

use std::collections::VecDeque;

/// A step longer than this many periods is a gap (the calibrator's rule: it never integrates
/// the gyroscope across one).
pub const GAP_PERIODS: f64 = 4.0;
/// Smallest output step, as a fraction of the period estimate.
pub(super) const MIN_STEP_PERIODS: f64 = 0.25;
/// Period assumed before any step was seen and none is configured (only for the first samples).
pub(super) const FALLBACK_PERIOD_S: f64 = 0.01;

/// Counters of what a clock had to repair; they only grow.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ClockStats {
    /// Samples pushed.
    pub samples: u64,
    /// Counter wraps unwrapped.
    pub wraps: u64,
    /// Backwards jumps taken as a reset of the device (time continued).
    pub resets: u64,
    /// Gaps kept as gaps (forward jumps, host time far ahead of the fit).
    pub gaps: u64,
    /// Single stamps that fit neither their neighbours nor a jump, replaced.
    pub outliers: u64,
    /// Stamps equal to the previous one.
    pub duplicates: u64,
    /// Samples without a usable stamp (missing or not finite), interpolated.
    pub missing: u64,
    /// Output times pushed forward to keep the times strictly increasing.
    pub clamped: u64,
}

/// The output end shared by both clocks: origin, strict increase, queue.
#[derive(Debug, Clone, Default)]
pub(super) struct Output {
    /// Absolute time of the first sample emitted; output times are relative to it.
    pub(super) origin: Option<f64>,
    /// Absolute time of the last sample emitted.
    pub(super) last: Option<f64>,
    /// Times waiting to be popped, relative to the origin.
    pub(super) queue: VecDeque<f64>,
}

impl Output {
    /// Emit absolute time `t_abs`, at least `min_step` after the previous one. Returns whether
    /// the time had to be moved.
    pub(super) fn emit(&mut self, t_abs: f64, min_step: f64) -> bool {
        let mut clamped = false;
        let t = match self.last {
            Some(last) if t_abs.is_nan() || t_abs < last + min_step => {
                clamped = true;
                last + min_step
            }
            Some(_) => t_abs,
            None if t_abs.is_finite() => t_abs,
            None => 0.0,
        };
        self.last = Some(t);
        let origin = *self.origin.get_or_insert(t);
        self.queue.push_back(t - origin);
        clamped
    }
}

/// Median of the finite values (`None` when there are none).
pub(super) fn median(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}
