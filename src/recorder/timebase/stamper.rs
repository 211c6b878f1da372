//! Decoded samples in, time-stamped samples out: [`Stamper`] wraps either clock ([`Clock`])
//! with the queue of samples waiting for their time, and feeds the emitted times to the live
//! rate check.
//!
//! Invariant: every sample pushed comes out exactly once, in order, paired with the time its
//! clock emitted for it (the clocks emit one time per sample, in order, so the pairing is the
//! queue's order).

use std::collections::VecDeque;

use nalgebra::Vector3;

use super::device::{DeviceClock, DeviceClockConfig};
use super::host::{HostClock, HostClockConfig};
use super::rate::{RateCheck, DEFAULT_MIN_RATE_HZ};
use super::shared::ClockStats;
use crate::sample::Sample;
use crate::wire::mavlink::ImuMessage;
use crate::wire::{WireFormat, WireSample};

/// Which clock stamps the samples.
#[derive(Debug, Clone)]
pub enum Clock {
    /// The format carries device time.
    Device(DeviceClock),
    /// Host receive times, smoothed.
    Host(HostClock),
}

/// A decoded sample with its time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stamped {
    /// Seconds since the first sample emitted.
    pub t_s: f64,
    pub sample: WireSample,
}

impl Stamped {
    /// As the calibration's sample type (temperature dropped).
    pub fn to_sample(&self) -> Sample {
        Sample {
            t_s: self.t_s,
            acc_raw: Vector3::from(self.sample.acc),
            gyr_raw: Vector3::from(self.sample.gyr),
        }
    }
}

/// Decoded samples in, time-stamped samples out, in order, with the live rate check.
///
/// ```
/// use imu_dumper::recorder::timebase::{Clock, HostClock, HostClockConfig, Stamper};
/// use imu_dumper::wire::WireSample;
/// let mut st = Stamper::new(Clock::Host(HostClock::new(HostClockConfig::default())));
/// let mut out = Vec::new();
/// for k in 0..100u32 {
///     st.push(&[WireSample::default(); 4], 0.02 * f64::from(k), &mut out);
/// }
/// st.flush(&mut out);
/// assert_eq!(out.len(), 400);
/// assert_eq!(out[0].t_s, 0.0);
/// assert!(out.windows(2).all(|w| w[1].t_s > w[0].t_s));
/// ```
#[derive(Debug, Clone)]
pub struct Stamper {
    clock: Clock,
    /// Samples waiting for their time, oldest first.
    waiting: VecDeque<WireSample>,
    rate: RateCheck,
}

impl Stamper {
    pub fn new(clock: Clock) -> Self {
        Self {
            clock,
            waiting: VecDeque::new(),
            rate: RateCheck::new(DEFAULT_MIN_RATE_HZ),
        }
    }

    /// The clock a format calls for, with default settings: the device's when text lines carry
    /// a `t` column (in their time unit) and for MAVLink's IMU messages (their time field),
    /// else smoothed host time. `--format auto` before its choice, and MAVLink before its IMU
    /// message is known, get host time; the recorder replaces it with the chosen format's
    /// clock before the first sample.
    pub fn for_format(format: &WireFormat) -> Self {
        let clock = match format {
            WireFormat::Text(c) if c.has_time() => {
                Clock::Device(DeviceClock::new(DeviceClockConfig::for_unit(c.time_unit())))
            }
            // SCALED_IMU*'s `time_boot_ms` is a u32 of milliseconds; the others' `time_usec`
            // a u64 of microseconds, which never wraps.
            WireFormat::Mavlink(c) if c.message == Some(ImuMessage::Scaled) => {
                Clock::Device(DeviceClock::new(DeviceClockConfig::millis()))
            }
            WireFormat::Mavlink(c) if c.message.is_some() => {
                Clock::Device(DeviceClock::new(DeviceClockConfig {
                    resolution_s: Some(1e-6),
                    ..DeviceClockConfig::default()
                }))
            }
            WireFormat::Text(_)
            | WireFormat::Witmotion(_)
            | WireFormat::Mavlink(_)
            | WireFormat::Auto(_) => Clock::Host(HostClock::new(HostClockConfig::default())),
        };
        Stamper::new(clock)
    }

    /// With a different rate requirement.
    pub fn with_rate_check(mut self, rate: RateCheck) -> Self {
        self.rate = rate;
        self
    }

    /// Samples decoded from one read, which completed at host time `host_s`; appends every
    /// sample whose time is known to `out`.
    pub fn push(&mut self, samples: &[WireSample], host_s: f64, out: &mut Vec<Stamped>) {
        match &mut self.clock {
            Clock::Device(c) => {
                for s in samples {
                    c.push(s.device_time_s, Some(host_s));
                }
            }
            Clock::Host(c) => c.push_chunk(samples.len(), host_s),
        }
        self.waiting.extend(samples.iter().copied());
        self.collect(out);
    }

    /// Host time passed without data (call it from a timer): a host clock emits what is due.
    pub fn advance(&mut self, host_s: f64, out: &mut Vec<Stamped>) {
        if let Clock::Host(c) = &mut self.clock {
            c.advance(host_s);
        }
        self.collect(out);
    }

    /// The port was reopened. A host clock starts a new segment with the next chunk (whatever
    /// the outage looked like); a device clock needs nothing (a board reset shows as a jump
    /// back, a counter that kept running as a gap).
    pub fn reconnected(&mut self) {
        if let Clock::Host(c) = &mut self.clock {
            c.reconnected();
        }
    }

    /// Shutdown: every waiting sample gets its time now.
    pub fn flush(&mut self, out: &mut Vec<Stamped>) {
        match &mut self.clock {
            Clock::Device(c) => c.flush(),
            Clock::Host(c) => c.flush(),
        }
        self.collect(out);
    }

    /// Samples pushed but not yet emitted.
    pub fn waiting(&self) -> usize {
        self.waiting.len()
    }

    pub fn rate(&self) -> &RateCheck {
        &self.rate
    }

    pub fn clock(&self) -> &Clock {
        &self.clock
    }

    pub fn stats(&self) -> &ClockStats {
        match &self.clock {
            Clock::Device(c) => c.stats(),
            Clock::Host(c) => c.stats(),
        }
    }

    fn collect(&mut self, out: &mut Vec<Stamped>) {
        while !self.waiting.is_empty() {
            let t = match &mut self.clock {
                Clock::Device(c) => c.pop(),
                Clock::Host(c) => c.pop(),
            };
            let Some(t_s) = t else { break };
            let Some(sample) = self.waiting.pop_front() else {
                break;
            };
            self.rate.push(t_s);
            out.push(Stamped { t_s, sample });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::timebase::device::DeviceClockConfig;

    #[test]
    fn each_format_gets_its_clock() {
        use crate::wire::{AutoConfig, TextConfig, TimeUnit, WireFormat, WitmotionConfig};
        let timed = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Ms).expect("spec");
        let untimed = TextConfig::parse("ax,ay,az,gx,gy,gz", TimeUnit::Ms).expect("spec");
        let device = |f: WireFormat| matches!(Stamper::for_format(&f).clock, Clock::Device(_));
        assert!(device(WireFormat::Text(timed.clone())));
        assert!(!device(WireFormat::Text(untimed)));
        assert!(!device(WireFormat::Witmotion(WitmotionConfig::default())));
        // Before its choice `auto` has no device time to go by.
        assert!(!device(WireFormat::Auto(AutoConfig::new(timed))));
    }

    #[test]
    fn stamper_pairs_times_with_samples_in_order() {
        let mut st = Stamper::new(Clock::Device(DeviceClock::new(DeviceClockConfig::micros())));
        let mut out = Vec::new();
        for k in 0..30 {
            let s = WireSample {
                device_time_s: Some(5.0 + 0.01 * k as f64),
                acc: [k as f64, 0.0, 0.0],
                ..Default::default()
            };
            st.push(&[s], 0.0, &mut out);
        }
        st.flush(&mut out);
        assert_eq!(out.len(), 30);
        for (k, s) in out.iter().enumerate() {
            assert_eq!(s.sample.acc[0], k as f64);
            assert!((s.t_s - 0.01 * k as f64).abs() < 1e-9);
        }
        assert_eq!(out[3].to_sample().acc_raw.x, 3.0);
        assert_eq!(st.waiting(), 0);
    }
}
