//! The online still detector: when samples are still as the calibrator will see it, and the
//! runs of still samples the pose tracker counts (the initial countdown, a pose's hold).
//!
//! # Still, as the calibrator sees it
//!
//! The calibrator (`calib::detect`) calls a sample static when the norm of the per-axis
//! variance of the accelerometer over a centred window of `w` samples is below `k * s0`, with
//! `s0` the variance norm over the initial interval and `k` swept over 2..=10, and uses runs of
//! at least `interval_n_samples` such samples. Here the same window variance is computed
//! online ([`SlidingVariance`], O(1) per sample) over the newest `w` samples, which is the
//! centred window of the sample `w / 2` back; the threshold is the strictest, `k = 2`; `w` and
//! `interval_n_samples` come from [`CalibOptions::derive`] for the measured rate (1 s each by
//! default). So a pose counts only if the calibrator would accept it at every multiplier, and
//! the hold it needs is about `w + interval_n_samples` samples (2 s by default), or `t_wait_s`
//! if that is longer.
//!
//! During the initial period `s0` is not known yet: a window is quiet when its variance is
//! below 10 times the lowest window variance seen so far (the calibrator's rule for finding the
//! initial interval uses 10 times a low percentile), and, when the accelerometer scale is
//! known, its standard deviation is below 0.2 m/s^2. The countdown completes as the calibrator
//! finds the interval: when the recording starts still, once its first `t_init_s` seconds are
//! quiet (imu_tk2's `[t0, t0 + t_init]`); after a restart, once the run of quiet window centres
//! spans `t_init_s` (about one window, 1 s, longer).
//!
//! The state machine that applies these rules sample by sample is
//! [`Session`](super::Session); this file holds the measures and the runs it keeps.
//!
//! [`CalibOptions::derive`]: crate::calib::CalibOptions::derive

use std::collections::VecDeque;

use nalgebra::Vector3;

/// The strictest threshold multiplier of the calibrator's sweep (2..=10).
pub const DETECTOR_MULTIPLIER: f64 = 2.0;
/// A window is quiet during the initial period when its variance is below this many times the
/// lowest seen (the factor the calibrator passes to `detect::find_initial_interval`).
pub const INITIAL_QUIET_FACTOR: f64 = 10.0;
/// With a known accelerometer scale, no window with a larger standard deviation is quiet,
/// m/s^2 (hand motion is far above, sensor noise far below).
pub const MAX_QUIET_STD_MPS2: f64 = 0.2;

/// Norm of the per-axis unbiased variance over a sliding window of `win` samples, O(1) per
/// sample: running sums re-centred on the window mean every `win` samples, so large raw offsets
/// and long recordings cost no precision. Equal (to rounding) to
/// `calib::detect::window_variance_norms` at the window's centre sample.
#[derive(Debug, Clone)]
pub struct SlidingVariance {
    win: usize,
    ring: VecDeque<Vector3<f64>>,
    reference: Vector3<f64>,
    sum: Vector3<f64>,
    sum_sq: Vector3<f64>,
    since_refresh: usize,
}

impl SlidingVariance {
    /// A window of `win` samples (at least 2).
    pub fn new(win: usize) -> Self {
        let win = win.max(2);
        Self {
            win,
            ring: VecDeque::with_capacity(win + 1),
            reference: Vector3::zeros(),
            sum: Vector3::zeros(),
            sum_sq: Vector3::zeros(),
            since_refresh: 0,
        }
    }

    pub fn win(&self) -> usize {
        self.win
    }

    /// Add a sample; the variance norm of the newest `win` samples once there are that many.
    pub fn push(&mut self, v: Vector3<f64>) -> Option<f64> {
        if self.ring.is_empty() {
            self.reference = v;
        }
        if self.ring.len() == self.win {
            if let Some(old) = self.ring.pop_front() {
                let d = old - self.reference;
                self.sum -= d;
                self.sum_sq -= d.component_mul(&d);
            }
        }
        self.ring.push_back(v);
        let d = v - self.reference;
        self.sum += d;
        self.sum_sq += d.component_mul(&d);
        self.since_refresh += 1;
        if self.since_refresh >= self.win {
            self.refresh();
        }
        (self.ring.len() == self.win).then(|| self.variance().norm())
    }

    /// Mean of the samples in the window.
    pub fn mean(&self) -> Vector3<f64> {
        let n = self.ring.len().max(1) as f64;
        self.sum / n + self.reference
    }

    fn variance(&self) -> Vector3<f64> {
        let n = self.ring.len() as f64;
        if n < 2.0 {
            return Vector3::zeros();
        }
        let mut var = (self.sum_sq - self.sum.component_mul(&self.sum) / n) / (n - 1.0);
        var.apply(|x| *x = x.max(0.0));
        var
    }

    fn refresh(&mut self) {
        self.since_refresh = 0;
        let n = self.ring.len().max(1) as f64;
        self.reference = self.ring.iter().sum::<Vector3<f64>>() / n;
        self.sum = Vector3::zeros();
        self.sum_sq = Vector3::zeros();
        for v in &self.ring {
            let d = v - self.reference;
            self.sum += d;
            self.sum_sq += d.component_mul(&d);
        }
    }
}

// What follows is the working state of the tracker's state machine (`protocol`): visible to
// the tracker's files, not part of the public API.

/// Running mean and variance of a 3-vector stream, centred on its first value.
#[derive(Debug, Clone, Copy)]
pub(super) struct Moments {
    n: f64,
    reference: Vector3<f64>,
    sum: Vector3<f64>,
    sum_sq: Vector3<f64>,
}

impl Moments {
    pub(super) fn new(reference: Vector3<f64>) -> Self {
        Self {
            n: 0.0,
            reference,
            sum: Vector3::zeros(),
            sum_sq: Vector3::zeros(),
        }
    }

    pub(super) fn add(&mut self, v: &Vector3<f64>) {
        let d = v - self.reference;
        self.n += 1.0;
        self.sum += d;
        self.sum_sq += d.component_mul(&d);
    }

    pub(super) fn mean(&self) -> Vector3<f64> {
        self.sum / self.n.max(1.0) + self.reference
    }

    pub(super) fn variance(&self) -> Vector3<f64> {
        if self.n < 2.0 {
            return Vector3::zeros();
        }
        let mut v = (self.sum_sq - self.sum.component_mul(&self.sum) / self.n) / (self.n - 1.0);
        v.apply(|x| *x = x.max(0.0));
        v
    }
}

/// The detector's settings for the measured rate.
#[derive(Debug, Clone, Copy)]
pub(super) struct Detector {
    pub(super) period_s: f64,
    pub(super) win: usize,
    pub(super) interval_n: usize,
}

/// The running initial countdown.
#[derive(Debug, Clone, Copy)]
pub(super) struct InitRun {
    /// Time of the first quiet window centre.
    pub(super) centre_t: f64,
    /// Time of the first sample of the first quiet window.
    pub(super) start_t: f64,
    /// The run began at the recording's first sample: the calibrator then takes the first
    /// `t_init` seconds as they are (imu_tk2's `[t0, t0 + t_init]`) when they are quiet on the
    /// whole; otherwise it needs a run of quiet window centres lasting `t_init`.
    pub(super) at_start: bool,
    /// Largest window variance seen during the run (checked against the falling floor).
    pub(super) max_var: f64,
    pub(super) acc: Moments,
    pub(super) gyr: Moments,
}

/// What the initial period measured.
#[derive(Debug, Clone, Copy)]
pub(super) struct Initial {
    /// Pose-detector threshold, counts^2.
    pub(super) threshold: f64,
    pub(super) gyr_bias: Vector3<f64>,
}

/// A run of static window centres in the pose phase.
#[derive(Debug, Clone, Copy)]
pub(super) struct HoldRun {
    /// Time of the first still sample (the start of the first still window).
    pub(super) start_t: f64,
    /// Static centres so far.
    pub(super) len: usize,
    pub(super) acc: Moments,
    /// Already captured (or judged the same pose): a new pose needs motion first.
    pub(super) consumed: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::detect::{window_variance_norms, RunningStats};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn sliding_variance_matches_the_calibrators_window_variances() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 30.0).unwrap();
        let vals: Vec<Vector3<f64>> = (0..3000)
            .map(|i| {
                let drift = if (1000..1400).contains(&i) {
                    5000.0
                } else {
                    0.0
                };
                Vector3::new(
                    32768.0 + noise.sample(&mut rng) + drift,
                    -16384.0 + noise.sample(&mut rng),
                    1e5 + noise.sample(&mut rng),
                )
            })
            .collect();
        let win = 101;
        let reference = window_variance_norms(&RunningStats::new(&vals), vals.len(), win);
        let mut sv = SlidingVariance::new(win);
        for (i, v) in vals.iter().enumerate() {
            let got = sv.push(*v);
            if i + 1 < win {
                assert!(got.is_none());
                continue;
            }
            let want = reference[i - win / 2];
            let got = got.expect("window full");
            assert!(
                (got - want).abs() <= 1e-9 * want.max(1.0),
                "sample {i}: {got} vs {want}"
            );
        }
    }
}
