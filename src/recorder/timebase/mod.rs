//! Sample timestamps for the recorder: device clocks unwrapped and smoothed, or host receive
//! times fitted online.
//!
//! Pure and synchronous: nothing here reads a clock. Device times come from the wire format's
//! time column, host times are passed in by the caller (seconds of a monotonic clock, one value
//! per chunk of samples as they arrive).
//!
//! # The two clocks
//!
//! - [`DeviceClock`]: the device's own timestamps. Counters that wrap (Arduino `micros()` every
//!   2^32 us = 71.6 min) are unwrapped; a board reset (a big backwards jump, e.g. when the port is
//!   reopened) continues the time axis from the last time plus one nominal period, or plus the
//!   host time that passed when the caller gives host times; a single corrupt stamp is recognised
//!   by a one-sample look-ahead and replaced, so it cannot fake a reset or a gap. Coarse clocks
//!   (`millis()` at 500 Hz, duplicate stamps) are smoothed by a local least-squares line over
//!   about +-50 ms of samples.
//! - [`HostClock`]: no device time. Samples are taken at a steady rate and arrive in bursts with
//!   a latency that is never negative, so the sample times lie on the *lower envelope* of the
//!   receive times of the last sample of each chunk. The envelope is sampled as the lowest point
//!   of every 2 s block and a least-squares line through the lows of the last 60 s gives rate
//!   and offset (before the first 8 s: the lower convex hull and the lowest residual). A gap
//!   shows as receive times far above the envelope that stay there for 0.1 s: a short one
//!   (dropped samples) moves the samples after it on by a whole number of periods, a long one
//!   (a replug) or [`HostClock::reconnected`] starts a segment with its own offset, so nothing
//!   after a gap is shifted and the gap is not smeared. Each sample is emitted `latency_s`
//!   (0.25 s) after it arrived.
//!
//! [`Stamper`] wraps either clock with the queue of samples waiting for their time, so the
//! recorder feeds decoded [`WireSample`]s with their receive time and gets [`Stamped`] samples
//! back in order. [`RateCheck`] estimates the live rate and says when it is too slow.
//!
//! # Invariants
//!
//! - Output times start at exactly 0 for the first sample emitted (method doc, section 10) and
//!   increase strictly (each step is at least a quarter of the period estimate).
//! - Times come out in sample order, one per sample pushed, with bounded delay: a device clock
//!   holds at most one sample (plus about 50 ms of samples on a coarse clock, 100 ms at the start
//!   of a segment; with `Smoothing::Auto` and no resolution, the first 16 samples until it
//!   decides), a host clock
//!   holds samples for `latency_s` of host time after their arrival (also when no further data
//!   arrives, if the caller calls [`HostClock::advance`]). `flush` emits everything at once with
//!   the estimate at hand; it never waits for more data or runs a global fit.
//! - Memory is bounded by the windows (seconds of chunk points), never by the recording length.
//! - Nothing panics on any input: non-finite values are treated as missing stamps.
//!
//! # Parts
//!
//! - [`device`]: [`DeviceClock`] and its settings.
//! - [`host`]: [`HostClock`] and its settings, the gap and segment decisions; its envelope fit
//!   (segments, block lows, robust line, lower hull) is the private `envelope`.
//! - [`stamper`]: [`Stamper`], either clock plus the samples waiting for their time.
//! - [`rate`]: [`RateCheck`], the live rate and its verdict.
//! - The private `shared`: what both clocks use: the output end that keeps the first two
//!   invariants, the repair counters ([`ClockStats`]), the gap rule ([`GAP_PERIODS`]), the
//!   median.
//!
//! Imports run one way: [`stamper`] uses [`device`], [`host`] and [`rate`]; [`host`] uses
//! `envelope`; all of them use `shared`, which uses none. This file only declares and
//! re-exports.
//!
//! [`WireSample`]: crate::wire::WireSample

pub mod device;
mod envelope;
pub mod host;
pub mod rate;
mod shared;
pub mod stamper;

pub use device::{DeviceClock, DeviceClockConfig, Smoothing, MICROS_WRAP_S, MILLIS_WRAP_S};
pub use host::{HostClock, HostClockConfig};
pub use rate::{below_min_rate, RateCheck, RateVerdict, DEFAULT_MIN_RATE_HZ};
pub use shared::{ClockStats, GAP_PERIODS};
pub use stamper::{Clock, Stamped, Stamper};
