//! The live sample rate from the output times, and whether it is enough for a calibration:
//! [`RateCheck`] and its [`RateVerdict`].
//!
//! The rate is the median of the recent steps, so gaps and bursts do not move it; memory is
//! bounded by the ring of recent steps.

use std::collections::VecDeque;
use std::fmt;

use super::shared::median;

/// Below this rate a calibration recording is too coarse (the accuracy figures of the README
/// start at 100 Hz; hand rotations are badly integrated below).
pub const DEFAULT_MIN_RATE_HZ: f64 = 100.0;
/// How far below its minimum a rate may measure and still count as that rate: a module set to
/// 100 Hz whose clock runs a little slow (crystals are good to a few hundred ppm, RC clocks to a
/// percent or two; a host clock measures its own error too) measures 99.99 Hz, which is 100 Hz,
/// not too slow.
pub const RATE_TOLERANCE: f64 = 0.02;

/// Whether `rate_hz` is too slow for a calibration at `min_rate_hz` (with [`RATE_TOLERANCE`]).
pub fn below_min_rate(rate_hz: f64, min_rate_hz: f64) -> bool {
    rate_hz < min_rate_hz * (1.0 - RATE_TOLERANCE)
}

/// Steps kept for the live rate estimate.
const RATE_RING: usize = 255;

/// Live sample rate from the output times, and whether it is enough for a calibration.
///
/// ```
/// use imu_dumper::recorder::timebase::RateCheck;
/// let mut r = RateCheck::new(100.0);
/// for k in 0..50 {
///     r.push(f64::from(k) * 0.1);
/// }
/// assert_eq!(r.verdict().to_string(), "10.0 Hz: set the module to at least 100 Hz");
/// ```
#[derive(Debug, Clone)]
pub struct RateCheck {
    min_rate_hz: f64,
    /// Recent steps, seconds.
    steps: VecDeque<f64>,
    last_t: Option<f64>,
}

/// What the rate check says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RateVerdict {
    /// Fewer than 16 steps seen.
    Measuring,
    /// Fast enough.
    Ok { rate_hz: f64 },
    /// Fast enough, but more than 2 % of the samples are missing (steps longer than 1.5
    /// periods).
    Dropping { rate_hz: f64, missing_percent: f64 },
    /// Too slow for a calibration.
    TooSlow { rate_hz: f64, min_rate_hz: f64 },
}

impl RateVerdict {
    pub fn is_too_slow(&self) -> bool {
        matches!(self, RateVerdict::TooSlow { .. })
    }
}

impl fmt::Display for RateVerdict {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RateVerdict::Measuring => write!(f, "measuring the sample rate"),
            RateVerdict::Ok { rate_hz } => write!(f, "{rate_hz:.1} Hz"),
            RateVerdict::Dropping {
                rate_hz,
                missing_percent,
            } => write!(
                f,
                "{rate_hz:.1} Hz, {missing_percent:.0} % of the samples missing"
            ),
            RateVerdict::TooSlow {
                rate_hz,
                min_rate_hz,
            } => write!(
                f,
                "{rate_hz:.1} Hz: set the module to at least {min_rate_hz:.0} Hz"
            ),
        }
    }
}

impl RateCheck {
    pub fn new(min_rate_hz: f64) -> Self {
        Self {
            min_rate_hz,
            steps: VecDeque::with_capacity(RATE_RING),
            last_t: None,
        }
    }

    pub fn min_rate_hz(&self) -> f64 {
        self.min_rate_hz
    }

    pub fn push(&mut self, t_s: f64) {
        if let Some(last) = self.last_t {
            let dt = t_s - last;
            if dt.is_finite() && dt > 0.0 {
                if self.steps.len() == RATE_RING {
                    self.steps.pop_front();
                }
                self.steps.push_back(dt);
            }
        }
        if t_s.is_finite() {
            self.last_t = Some(t_s);
        }
    }

    /// Rate from the median of the recent steps (robust to gaps), Hz.
    pub fn rate_hz(&self) -> Option<f64> {
        if self.steps.len() < 16 {
            return None;
        }
        median(self.steps.iter().copied()).map(|p| 1.0 / p)
    }

    /// The verdict on the recent steps (a sort of at most 255 values: call it for a status
    /// line, not for every sample).
    pub fn verdict(&self) -> RateVerdict {
        let Some(rate_hz) = self.rate_hz() else {
            return RateVerdict::Measuring;
        };
        if below_min_rate(rate_hz, self.min_rate_hz) {
            return RateVerdict::TooSlow {
                rate_hz,
                min_rate_hz: self.min_rate_hz,
            };
        }
        let p = 1.0 / rate_hz;
        let span: f64 = self.steps.iter().sum();
        let slots = (span / p).round().max(1.0);
        let missing = (slots - self.steps.len() as f64).max(0.0);
        let missing_percent = 100.0 * missing / slots;
        if missing_percent > 2.0 {
            RateVerdict::Dropping {
                rate_hz,
                missing_percent,
            }
        } else {
            RateVerdict::Ok { rate_hz }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_check_messages() {
        let mut slow = RateCheck::new(DEFAULT_MIN_RATE_HZ);
        assert_eq!(slow.verdict(), RateVerdict::Measuring);
        assert_eq!(slow.verdict().to_string(), "measuring the sample rate");
        for k in 0..40 {
            slow.push(k as f64 * 0.1);
        }
        assert!(slow.verdict().is_too_slow());
        assert_eq!(
            slow.verdict().to_string(),
            "10.0 Hz: set the module to at least 100 Hz"
        );
        let mut ok = RateCheck::new(DEFAULT_MIN_RATE_HZ);
        for k in 0..400 {
            ok.push(k as f64 * 0.005);
        }
        assert_eq!(ok.verdict().to_string(), "200.0 Hz");
        let mut dropping = RateCheck::new(DEFAULT_MIN_RATE_HZ);
        for k in (0..400).filter(|k| k % 10 != 0) {
            dropping.push(k as f64 * 0.005);
        }
        assert_eq!(
            dropping.verdict().to_string(),
            "200.0 Hz, 10 % of the samples missing"
        );
    }

    #[test]
    fn a_nominal_rate_on_a_slightly_slow_clock_is_not_too_slow() {
        for (period_s, too_slow) in [(0.010_001, false), (0.0101, false), (0.0103, true)] {
            let mut r = RateCheck::new(DEFAULT_MIN_RATE_HZ);
            for k in 0..50 {
                r.push(f64::from(k) * period_s);
            }
            assert_eq!(r.verdict().is_too_slow(), too_slow, "{}", r.verdict());
        }
    }
}
