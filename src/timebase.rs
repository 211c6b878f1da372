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

use std::collections::VecDeque;
use std::fmt;

use nalgebra::Vector3;

use crate::sample::Sample;
use crate::wire::{TimeUnit, WireSample};

/// A step longer than this many periods is a gap (the calibrator's rule: it never integrates
/// the gyroscope across one).
pub const GAP_PERIODS: f64 = 4.0;
/// Wrap period of a 32-bit microsecond counter (Arduino `micros()`), seconds.
pub const MICROS_WRAP_S: f64 = 4_294.967_296;
/// Wrap period of a 32-bit millisecond counter (Arduino `millis()`), seconds.
pub const MILLIS_WRAP_S: f64 = 4_294_967.296;
/// Below this rate a calibration recording is too coarse (the accuracy figures of the README
/// start at 100 Hz; hand rotations are badly integrated below).
pub const DEFAULT_MIN_RATE_HZ: f64 = 100.0;
/// Smallest output step, as a fraction of the period estimate.
const MIN_STEP_PERIODS: f64 = 0.25;
/// Normal steps kept for the period estimate.
const PERIOD_RING: usize = 63;
/// Period assumed before any step was seen and none is configured (only for the first samples).
const FALLBACK_PERIOD_S: f64 = 0.01;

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
struct Output {
    /// Absolute time of the first sample emitted; output times are relative to it.
    origin: Option<f64>,
    /// Absolute time of the last sample emitted.
    last: Option<f64>,
    /// Times waiting to be popped, relative to the origin.
    queue: VecDeque<f64>,
}

impl Output {
    /// Emit absolute time `t_abs`, at least `min_step` after the previous one. Returns whether
    /// the time had to be moved.
    fn emit(&mut self, t_abs: f64, min_step: f64) -> bool {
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

/// Median of recent normal steps, or the configured period.
#[derive(Debug, Clone)]
struct PeriodEstimate {
    nominal: Option<f64>,
    ring: VecDeque<f64>,
    median: Option<f64>,
    since_update: usize,
}

impl PeriodEstimate {
    fn new(nominal: Option<f64>) -> Self {
        Self {
            nominal: nominal.filter(|p| p.is_finite() && *p > 0.0),
            ring: VecDeque::with_capacity(PERIOD_RING),
            median: None,
            since_update: 0,
        }
    }

    fn push(&mut self, dt: f64) {
        if !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        if self.ring.len() == PERIOD_RING {
            self.ring.pop_front();
        }
        self.ring.push_back(dt);
        self.since_update += 1;
        // The median is refreshed every 16 steps (and while it is young): cheap at any rate.
        if self.median.is_none() || self.ring.len() < 16 || self.since_update >= 16 {
            self.since_update = 0;
            self.median = median(self.ring.iter().copied());
        }
    }

    fn get(&self) -> Option<f64> {
        self.nominal.or(self.median)
    }

    /// Spread of the recent steps: median absolute deviation over median.
    fn relative_spread(&self) -> Option<f64> {
        let m = median(self.ring.iter().copied())?;
        let mad = median(self.ring.iter().map(|d| (d - m).abs()))?;
        (m > 0.0).then_some(mad / m)
    }
}

fn median(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}

// ---------------------------------------------------------------------------------------------
// Device clock
// ---------------------------------------------------------------------------------------------

/// Whether a device clock's stamps are smoothed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Smoothing {
    /// Smooth when the clock is coarse: its resolution is more than a tenth of the period, or
    /// (resolution unknown) duplicate stamps appear or the steps scatter by more than 10 %.
    /// Once on, it stays on.
    #[default]
    Auto,
    /// Use the stamps as they are (only unwrapped, reset-continued and made increasing).
    Off,
    /// Always smooth.
    On,
}

/// How to read a device's time column.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceClockConfig {
    /// The counter wraps after this many seconds (`None`: it never does).
    pub wrap_period_s: Option<f64>,
    /// One tick of the counter, seconds (`None`: unknown).
    pub resolution_s: Option<f64>,
    /// The device's sample period, seconds (`None`: the median of recent steps).
    pub nominal_period_s: Option<f64>,
    /// Smoothing of coarse stamps.
    pub smoothing: Smoothing,
}

impl Default for DeviceClockConfig {
    fn default() -> Self {
        Self {
            wrap_period_s: None,
            resolution_s: None,
            nominal_period_s: None,
            smoothing: Smoothing::Auto,
        }
    }
}

impl DeviceClockConfig {
    /// Arduino `micros()`: 1 us ticks, wraps every 2^32 us.
    pub fn micros() -> Self {
        Self {
            wrap_period_s: Some(MICROS_WRAP_S),
            resolution_s: Some(1e-6),
            ..Self::default()
        }
    }

    /// Arduino `millis()`: 1 ms ticks, wraps every 2^32 ms.
    pub fn millis() -> Self {
        Self {
            wrap_period_s: Some(MILLIS_WRAP_S),
            resolution_s: Some(1e-3),
            ..Self::default()
        }
    }

    /// The usual reading of a text format's time column: `us` as `micros()`, `ms` as
    /// `millis()`, `s` as a clock of unknown resolution that does not wrap.
    pub fn for_unit(unit: TimeUnit) -> Self {
        match unit {
            TimeUnit::Us => Self::micros(),
            TimeUnit::Ms => Self::millis(),
            TimeUnit::S => Self::default(),
        }
    }
}

/// One unwrapped stamp waiting in the smoothing window.
#[derive(Debug, Clone, Copy)]
struct Stage {
    /// Continuous device time, seconds.
    u: f64,
    /// Segment: stamps of different segments are never smoothed together.
    seg: u64,
}

/// How a raw step relates to the previous stamp.
enum StepKind {
    /// A plausible step (including duplicates and small jitter): continue by `dt`.
    Normal(f64),
    /// A jump (backwards: reset or corrupt; forward beyond [`GAP_PERIODS`]: gap or corrupt).
    Jump,
}

/// Device timestamps made continuous, increasing and (when coarse) smooth.
///
/// ```
/// use imu_dumper::timebase::{DeviceClock, DeviceClockConfig};
/// let mut clock = DeviceClock::new(DeviceClockConfig::micros());
/// // micros() near its wrap, then wrapped.
/// for raw_us in [4_294_960_000.0, 4_294_965_000.0, 2_704.0, 7_704.0] {
///     clock.push(Some(raw_us / 1e6), None);
/// }
/// clock.flush();
/// let t: Vec<f64> = std::iter::from_fn(|| clock.pop()).collect();
/// assert_eq!(t.len(), 4);
/// assert!((t[3] - 0.015).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct DeviceClock {
    cfg: DeviceClockConfig,
    /// Last accepted raw stamp (the reference for the next step).
    last_raw: Option<f64>,
    /// Continuous time of the last accepted stamp.
    last_u: f64,
    /// Host time that came with the last accepted stamp, to size a reset's gap.
    last_host: Option<f64>,
    /// A stamp that jumped, held until the next stamp says whether it was real.
    suspect: Option<(f64, Option<f64>)>,
    /// Samples without a stamp before the first stamp.
    leading_missing: usize,
    period: PeriodEstimate,
    /// Current segment id (a new one after every reset or gap).
    seg: u64,
    /// Smoothing is on (sticky).
    coarse: bool,
    /// Whether smoothing has been decided (`Auto` holds the first stamps until the period is
    /// known, so that a coarse clock is smoothed from its first stamp).
    decided: bool,
    /// Smoothing window: already emitted stamps (left context) and waiting ones.
    stage: VecDeque<Stage>,
    /// Index in `stage` of the next stamp to emit.
    next: usize,
    out: Output,
    stats: ClockStats,
}

impl DeviceClock {
    pub fn new(cfg: DeviceClockConfig) -> Self {
        let period = PeriodEstimate::new(cfg.nominal_period_s);
        let coarse = cfg.smoothing == Smoothing::On;
        let decided = cfg.smoothing != Smoothing::Auto;
        Self {
            cfg,
            last_raw: None,
            last_u: 0.0,
            last_host: None,
            suspect: None,
            leading_missing: 0,
            period,
            seg: 0,
            coarse,
            decided,
            stage: VecDeque::new(),
            next: 0,
            out: Output::default(),
            stats: ClockStats::default(),
        }
    }

    /// Push one sample's device time (seconds; `None` or non-finite: missing) and, when known,
    /// the host time it arrived at (only used to size the gap of a reset).
    pub fn push(&mut self, device_time_s: Option<f64>, host_time_s: Option<f64>) {
        self.stats.samples += 1;
        let host = host_time_s.filter(|h| h.is_finite());
        match device_time_s.filter(|t| t.is_finite()) {
            Some(raw) => self.ingest(raw, host),
            None => {
                self.stats.missing += 1;
                if let Some((s_raw, s_host)) = self.suspect.take() {
                    self.commit_jump(s_raw, s_host);
                }
                let p = self.period_or_fallback();
                match self.last_raw.as_mut() {
                    Some(r) => {
                        // One period on; the reference moves with it, so the next real stamp
                        // is a normal step.
                        *r += p;
                        self.last_u += p;
                        let u = self.last_u;
                        self.stage_push(u);
                    }
                    // Nothing to continue from yet: placed before the first real stamp.
                    None => self.leading_missing += 1,
                }
            }
        }
        self.drain(false);
    }

    /// Emit everything still held, with the estimate at hand.
    pub fn flush(&mut self) {
        if self.last_raw.is_none() && self.leading_missing > 0 {
            // No stamp ever came: one period apart from 0.
            let p = self.period_or_fallback();
            for k in 0..std::mem::take(&mut self.leading_missing) {
                self.stage_push(k as f64 * p);
            }
        }
        if let Some((raw, host)) = self.suspect.take() {
            self.commit_jump(raw, host);
        }
        self.drain(true);
    }

    /// The next output time (seconds from the first sample), in sample order.
    pub fn pop(&mut self) -> Option<f64> {
        self.out.queue.pop_front()
    }

    /// Samples pushed whose time has not been emitted yet.
    pub fn held(&self) -> usize {
        (self.stage.len() - self.next) + usize::from(self.suspect.is_some()) + self.leading_missing
    }

    pub fn stats(&self) -> &ClockStats {
        &self.stats
    }

    /// Current period estimate, seconds.
    pub fn period_s(&self) -> Option<f64> {
        self.period.get()
    }

    /// Whether the stamps are being smoothed.
    pub fn is_smoothing(&self) -> bool {
        self.coarse
    }

    fn period_or_fallback(&self) -> f64 {
        self.period.get().unwrap_or(FALLBACK_PERIOD_S)
    }

    fn resolution(&self) -> f64 {
        self.cfg
            .resolution_s
            .filter(|q| q.is_finite() && *q > 0.0)
            .unwrap_or(0.0)
    }

    /// Step from `from` to `to`, wrap-corrected, and whether it wrapped.
    fn raw_step(&self, from: f64, to: f64) -> (f64, bool) {
        let dt = to - from;
        match self.cfg.wrap_period_s.filter(|w| w.is_finite() && *w > 0.0) {
            Some(w) if dt < -0.5 * w => (dt + w, true),
            _ => (dt, false),
        }
    }

    fn classify(&self, dt: f64) -> StepKind {
        let q = self.resolution();
        match self.period.get() {
            Some(p) => {
                let back = (0.5 * p).max(2.0 * q);
                let fwd = (GAP_PERIODS * p).max(p + 2.0 * q);
                if dt < -back || dt > fwd {
                    StepKind::Jump
                } else {
                    StepKind::Normal(dt)
                }
            }
            // No period yet: anything forward within a second is normal.
            None if (-2.0 * q..=1.0).contains(&dt) => StepKind::Normal(dt),
            None => StepKind::Jump,
        }
    }

    fn is_normal(&self, dt: f64) -> bool {
        matches!(self.classify(dt), StepKind::Normal(_))
    }

    fn ingest(&mut self, raw: f64, host: Option<f64>) {
        let Some(last_raw) = self.last_raw else {
            let p = self.period_or_fallback();
            let lead = std::mem::take(&mut self.leading_missing);
            for k in 0..lead {
                self.stage_push(raw - (lead - k) as f64 * p);
            }
            self.accept(raw, raw, host, false);
            return;
        };
        if let Some((s_raw, s_host)) = self.suspect.take() {
            let (dt_old, wrapped_old) = self.raw_step(last_raw, raw);
            let (dt_new, _) = self.raw_step(s_raw, raw);
            let p = self.period_or_fallback();
            // The suspect was an outlier if this stamp continues the old timeline (one slot on
            // from where the outlier should have been); it was a real jump if this stamp
            // continues from it. When both fit, the closer one wins.
            let outlier_ok = self.is_normal(dt_old - p);
            let jump_ok = self.is_normal(dt_new);
            let outlier = match (outlier_ok, jump_ok) {
                (true, false) => true,
                (true, true) => (dt_old - 2.0 * p).abs() < (dt_new - p).abs(),
                _ => false,
            };
            if outlier {
                self.stats.outliers += 1;
                let u = self.last_u + dt_old;
                let mid = 0.5 * (self.last_u + u);
                self.stage_push(mid);
                self.accept(raw, u, host, wrapped_old);
                return;
            }
            self.commit_jump(s_raw, s_host);
        }
        let last_raw = self.last_raw.unwrap_or(raw);
        let (dt, wrapped) = self.raw_step(last_raw, raw);
        match self.classify(dt) {
            StepKind::Normal(dt) => {
                if dt == 0.0 {
                    self.stats.duplicates += 1;
                }
                self.period.push(dt);
                self.update_coarse(dt);
                let u = self.last_u + dt;
                self.accept(raw, u, host, wrapped);
            }
            StepKind::Jump => self.suspect = Some((raw, host)),
        }
    }

    /// Take a held jump as real: a reset (backwards) continues the time axis; a forward jump
    /// is a gap and kept. Both start a new segment.
    fn commit_jump(&mut self, raw: f64, host: Option<f64>) {
        let Some(last_raw) = self.last_raw else {
            self.accept(raw, raw, host, false);
            return;
        };
        let (dt, wrapped) = self.raw_step(last_raw, raw);
        let p = self.period_or_fallback();
        let u = if dt < 0.0 {
            self.stats.resets += 1;
            // The device restarted: continue one period on, or by the host time that passed
            // (so a reconnect keeps its real length and the calibrator sees a gap).
            let host_gap = match (host, self.last_host) {
                (Some(h), Some(lh)) if h - lh > p => h - lh,
                _ => p,
            };
            self.last_u + host_gap
        } else {
            self.stats.gaps += 1;
            self.last_u + dt
        };
        self.seg += 1;
        self.accept(raw, u, host, wrapped && dt >= 0.0);
    }

    fn accept(&mut self, raw: f64, u: f64, host: Option<f64>, wrapped: bool) {
        if wrapped {
            self.stats.wraps += 1;
        }
        self.last_raw = Some(raw);
        self.last_u = u;
        if host.is_some() {
            self.last_host = host;
        }
        self.stage_push(u);
    }

    fn update_coarse(&mut self, dt: f64) {
        if self.cfg.smoothing != Smoothing::Auto {
            return;
        }
        let Some(p) = self.period.get() else { return };
        if self.period.ring.len() >= 16
            || self.period.nominal.is_some()
            || self.cfg.resolution_s.is_some_and(|q| q > 0.0)
        {
            self.decided = true;
        }
        if self.coarse {
            self.decided = true;
            return;
        }
        self.coarse = match self.cfg.resolution_s.filter(|q| *q > 0.0) {
            Some(q) => q > 0.1 * p,
            None => {
                dt == 0.0
                    || (self.period.ring.len() >= 32
                        && self.period.since_update == 0
                        && self.period.relative_spread().is_some_and(|s| s > 0.1))
            }
        };
    }

    fn stage_push(&mut self, u: f64) {
        self.stage.push_back(Stage { u, seg: self.seg });
    }

    /// Half-width of the smoothing window, samples: about 50 ms, 4..=64.
    fn half_window(&self) -> usize {
        let p = self.period_or_fallback();
        ((0.05 / p).round() as usize).clamp(4, 64)
    }

    fn drain(&mut self, final_: bool) {
        let k = self.half_window();
        let p = self.period_or_fallback();
        let min_step = MIN_STEP_PERIODS * p;
        while self.next < self.stage.len() {
            if !self.decided && !final_ {
                break;
            }
            let e = self.stage[self.next];
            let t = if !self.coarse {
                e.u
            } else {
                // A window of 2k + 1 stamps of the segment: centred, or shifted at the segment's
                // ends (so the first and last stamps lie on the same line as their neighbours).
                let before = self
                    .stage
                    .iter()
                    .take(self.next)
                    .rev()
                    .take_while(|s| s.seg == e.seg)
                    .count();
                let need_after = 2 * k - before.min(k);
                let mut same_after = 0;
                let mut seg_ended = false;
                for s in self.stage.iter().skip(self.next + 1).take(need_after) {
                    if s.seg != e.seg {
                        seg_ended = true;
                        break;
                    }
                    same_after += 1;
                }
                if same_after < need_after && !seg_ended && !final_ {
                    break;
                }
                self.smoothed(before, same_after, k, p)
            };
            if self.out.emit(t, min_step) {
                self.stats.clamped += 1;
            }
            self.next += 1;
        }
        // Keep 2k emitted stamps: the left side of a window shifted at a segment's end.
        while self.next > 2 * k {
            self.stage.pop_front();
            self.next -= 1;
        }
    }

    /// Least-squares line through a window of up to `2k + 1` stamps of the next stamp's
    /// segment (`before` of them are available before it, `after` after it), evaluated at the
    /// next stamp; kept within one tick (or period) of the stamp itself.
    fn smoothed(&self, before: usize, after: usize, k: usize, p: f64) -> f64 {
        let i = self.next;
        let e = self.stage[i];
        let lo = i - before.min(k.max(2 * k - after.min(2 * k)));
        let hi = (lo + 2 * k).min(i + after);
        let (mut n, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for j in lo..=hi {
            let x = j as f64 - i as f64;
            let y = self.stage[j].u - e.u;
            n += 1.0;
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        let den = n * sxx - sx * sx;
        let fit = if n >= 3.0 && den > 0.0 {
            let slope = (n * sxy - sx * sy) / den;
            let intercept = (sy - slope * sx) / n;
            e.u + intercept
        } else {
            e.u
        };
        let tol = self.resolution().max(p);
        fit.clamp(e.u - tol, e.u + tol)
    }
}

// ---------------------------------------------------------------------------------------------
// Host clock
// ---------------------------------------------------------------------------------------------

/// Settings of the host receive-time fit.
#[derive(Debug, Clone, PartialEq)]
pub struct HostClockConfig {
    /// The device's rate if known, Hz: only used until the data give a rate.
    pub nominal_rate_hz: Option<f64>,
    /// A sample's time is emitted this long (host time) after it arrived.
    pub latency_s: f64,
    /// The envelope line is fitted over this much of the past (per segment).
    pub fit_window_s: f64,
    /// The envelope is sampled as the lowest point of each block of this length.
    pub block_s: f64,
    /// Gaps are judged against the lowest residual over this much of the past.
    pub detect_window_s: f64,
    /// A jump above the envelope must persist this long to be a gap.
    pub confirm_s: f64,
    /// Smallest gap that is looked for, seconds (it is also at least [`GAP_PERIODS`] periods
    /// and twice the spread of the chunk latencies).
    pub min_gap_s: f64,
}

impl Default for HostClockConfig {
    fn default() -> Self {
        Self {
            nominal_rate_hz: None,
            latency_s: 0.25,
            fit_window_s: 60.0,
            block_s: 2.0,
            detect_window_s: 8.0,
            confirm_s: 0.1,
            min_gap_s: 0.01,
        }
    }
}

/// Fewest complete blocks for the envelope line; before that the offset is the lowest
/// residual with the rate of the lower hull.
const MIN_BLOCKS: usize = 4;
/// Gaps shorter than this are whole numbers of missing samples on the same sample clock: the
/// samples after them continue the segment, shifted by that many periods. Longer ones (a
/// replug) start a segment of their own.
const SNAP_MAX_S: f64 = 1.0;
/// After a gap is snapped, the number of missing samples is re-estimated for this long.
const REFINE_S: f64 = 2.0;

/// The last sample of a chunk and the host time the chunk arrived at.
#[derive(Debug, Clone, Copy)]
struct Point {
    /// Slot of the sample: its index plus the missing samples before it in its segment.
    x: f64,
    /// Host time, seconds.
    h: f64,
}

/// Re-estimation of the samples missing at the latest snapped gap.
#[derive(Debug, Clone, Copy)]
struct Refine {
    /// Index in `breaks`.
    brk: usize,
    /// Host time until which it runs.
    until_h: f64,
    /// Lowest residual before the gap.
    pre_min: f64,
    /// Lowest residual after it (in the current slots).
    post_min: f64,
    /// Slot of the first sample after the gap.
    from_x: f64,
}

/// A run of samples on one time axis, between two long gaps.
#[derive(Debug, Clone)]
struct Segment {
    /// First sample index.
    start: u64,
    /// Host time of the segment's first point (block ids count from it).
    h0: f64,
    /// Snapped gaps: (first sample index after the gap, slot shift from then on), ascending.
    breaks: Vec<(u64, f64)>,
    /// Chunk points, trimmed to the fit window.
    points: VecDeque<Point>,
    /// Block of the newest point (a refit runs when a block closes).
    open_block: i64,
    /// Envelope line `h = a + beta x` through the block lows, once there are enough.
    line: Option<(f64, f64)>,
    /// Monotonic deques of (x, residual h - b x) for the sliding minimum and maximum over the
    /// detection window, built for `built_b`.
    mins: VecDeque<(f64, f64)>,
    maxs: VecDeque<(f64, f64)>,
    built_b: f64,
    /// Left edge (slot) of the detection window.
    left: f64,
    /// Started by a short gap: may still join the segment before it.
    snap_pending: bool,
    refine: Option<Refine>,
}

impl Segment {
    fn new(start: u64, h0: f64, snap_pending: bool) -> Self {
        Self {
            start,
            h0,
            breaks: Vec::new(),
            points: VecDeque::new(),
            open_block: i64::MIN,
            line: None,
            mins: VecDeque::new(),
            maxs: VecDeque::new(),
            built_b: f64::NAN,
            left: f64::NEG_INFINITY,
            snap_pending,
            refine: None,
        }
    }

    fn shift_at(&self, i: u64) -> f64 {
        self.breaks
            .iter()
            .rev()
            .find(|b| i >= b.0)
            .map_or(0.0, |b| b.1)
    }

    fn slot(&self, i: u64) -> f64 {
        i as f64 + self.shift_at(i)
    }

    /// Add a point; returns true when it opened a new block (the previous one is complete).
    fn add(&mut self, p: Point, block_s: f64) -> bool {
        self.points.push_back(p);
        if self.built_b.is_finite() {
            self.push_deques(p, self.built_b);
        }
        let id = ((p.h - self.h0) / block_s).floor() as i64;
        let opened = id != self.open_block;
        self.open_block = id;
        opened
    }

    fn push_deques(&mut self, p: Point, b: f64) {
        let r = p.h - b * p.x;
        while self.mins.back().is_some_and(|m| m.1 >= r) {
            self.mins.pop_back();
        }
        self.mins.push_back((p.x, r));
        while self.maxs.back().is_some_and(|m| m.1 <= r) {
            self.maxs.pop_back();
        }
        self.maxs.push_back((p.x, r));
    }

    fn rebuild(&mut self, b: f64) {
        self.mins.clear();
        self.maxs.clear();
        self.built_b = b;
        let left = self.left;
        let pts: Vec<Point> = self
            .points
            .iter()
            .copied()
            .filter(|p| p.x >= left)
            .collect();
        for p in pts {
            self.push_deques(p, b);
        }
    }

    fn set_left(&mut self, left: f64) {
        if left <= self.left {
            return;
        }
        self.left = left;
        // Keep at least the newest point in each deque.
        while self.mins.len() > 1 && self.mins.front().is_some_and(|m| m.0 < left) {
            self.mins.pop_front();
        }
        while self.maxs.len() > 1 && self.maxs.front().is_some_and(|m| m.0 < left) {
            self.maxs.pop_front();
        }
    }

    fn min_r(&self) -> Option<f64> {
        self.mins.front().map(|m| m.1)
    }

    fn spread(&self) -> f64 {
        match (self.mins.front(), self.maxs.front()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => 0.0,
        }
    }

    fn host_span(&self) -> f64 {
        match (self.points.front(), self.points.back()) {
            (Some(a), Some(b)) => b.h - a.h,
            _ => 0.0,
        }
    }

    /// Drop points older than `window_s` before `now`.
    fn trim(&mut self, now: f64, window_s: f64) {
        while self.points.len() > 2 && self.points.front().is_some_and(|p| p.h < now - window_s) {
            self.points.pop_front();
        }
    }

    /// The lowest point (residual under rate `b`) of every complete block.
    fn block_lows(&self, b: f64, block_s: f64) -> Vec<Point> {
        let mut lows: Vec<Point> = Vec::new();
        let mut cur: Option<(i64, Point, f64)> = None;
        for &p in &self.points {
            let id = ((p.h - self.h0) / block_s).floor() as i64;
            if id == self.open_block {
                break;
            }
            let r = p.h - b * p.x;
            match cur {
                Some((cid, _, cr)) if cid == id => {
                    if r < cr {
                        cur = Some((id, p, r));
                    }
                }
                _ => {
                    if let Some((_, low, _)) = cur {
                        lows.push(low);
                    }
                    cur = Some((id, p, r));
                }
            }
        }
        if let Some((_, low, _)) = cur {
            lows.push(low);
        }
        lows
    }

    /// Refit the envelope line through the block lows, chosen with rate `b` and then again
    /// with the fitted rate; each fit drops the lows far above a first least-squares line (a
    /// block whose every read was late).
    fn refit(&mut self, b: f64, block_s: f64) {
        let mut rate = b;
        let mut line = None;
        for _ in 0..2 {
            let lows = self.block_lows(rate, block_s);
            if lows.len() < MIN_BLOCKS {
                break;
            }
            line = robust_line(&lows);
            match line {
                Some((_, beta)) => rate = beta,
                None => break,
            }
        }
        self.line = line;
    }

    /// Move the slots of the points from `from_x` on by `d` (a re-estimated gap).
    fn move_points(&mut self, from_x: f64, d: f64) {
        for p in self.points.iter_mut().filter(|p| p.x >= from_x) {
            p.x += d;
        }
        if self.built_b.is_finite() {
            let b = self.built_b;
            self.rebuild(b);
        }
    }
}

/// Least squares, then least squares again without the points more than three robust standard
/// deviations above the first line.
fn robust_line(pts: &[Point]) -> Option<(f64, f64)> {
    let first = line_fit(pts)?;
    let res: Vec<f64> = pts.iter().map(|p| p.h - first.0 - first.1 * p.x).collect();
    let med = median(res.iter().copied()).unwrap_or(0.0);
    let mad = median(res.iter().map(|r| (r - med).abs())).unwrap_or(0.0);
    let limit = med + 3.0 * 1.4826 * mad;
    let kept: Vec<Point> = pts
        .iter()
        .zip(&res)
        .filter(|(_, r)| **r <= limit)
        .map(|(p, _)| *p)
        .collect();
    if kept.len() >= MIN_BLOCKS && kept.len() < pts.len() {
        line_fit(&kept).or(Some(first))
    } else {
        Some(first)
    }
}

/// Least-squares line `h = a + beta x` (re-centred for precision).
fn line_fit(pts: &[Point]) -> Option<(f64, f64)> {
    let n = pts.len() as f64;
    if pts.len() < 2 {
        return None;
    }
    let mx = pts.iter().map(|p| p.x).sum::<f64>() / n;
    let mh = pts.iter().map(|p| p.h).sum::<f64>() / n;
    let (mut sxx, mut sxh) = (0.0, 0.0);
    for p in pts {
        sxx += (p.x - mx) * (p.x - mx);
        sxh += (p.x - mx) * (p.h - mh);
    }
    if sxx <= 0.0 {
        return None;
    }
    let beta = sxh / sxx;
    (beta.is_finite() && beta > 0.0).then_some((mh - beta * mx, beta))
}

/// Points far above the envelope, possibly the start of a new segment.
#[derive(Debug, Clone)]
struct Candidate {
    /// First sample index of the chunk that jumped.
    start: u64,
    /// Host time of that chunk.
    h0: f64,
    /// Points since (slots without the jump), all still far above the envelope.
    points: Vec<Point>,
    /// Residual above the old envelope below which the jump is called off.
    cancel_above: f64,
}

/// Sample times from host receive times: a robust online fit of sample index against host time.
///
/// The samples of a chunk were all taken before it arrived, the last one most recently, so
/// only the last sample of each chunk is informative: its receive time is its true time plus a
/// latency that is never negative. The envelope of these points is a line (a steady sample
/// clock seen through the host clock); it is sampled as the lowest point of each 2 s block,
/// and a least-squares line through the lows of the last 60 s gives rate and offset (the lows
/// sit a nearly constant latency above the truth, and a constant offset leaves with the
/// origin). Until a segment has four blocks, the offset is its lowest residual with the rate
/// of the lower convex hull.
///
/// Gaps: a chunk far above the envelope (more than four periods, twice the latency spread and
/// `min_gap_s`) that stays there for `confirm_s` is a gap. A gap under 1 s is a whole number
/// of missing samples of the same clock: the samples after it keep the segment's line, moved
/// on by that many periods (estimated when they are first emitted and re-estimated for 2 s).
/// A longer gap, or [`HostClock::reconnected`], starts a segment with its own offset.
///
/// ```
/// use imu_dumper::timebase::{HostClock, HostClockConfig};
/// let mut clock = HostClock::new(HostClockConfig::default());
/// // 100 Hz, delivered 5 samples at a time, 3 ms after the last one was taken.
/// for k in 0..200u32 {
///     clock.push_chunk(5, 0.05 * f64::from(k) + 0.043);
/// }
/// clock.flush();
/// let t: Vec<f64> = std::iter::from_fn(|| clock.pop()).collect();
/// assert_eq!(t.len(), 1000);
/// assert!((t[999] - 9.99).abs() < 1e-6);
/// ```
#[derive(Debug, Clone)]
pub struct HostClock {
    cfg: HostClockConfig,
    /// Samples received with an arrival time.
    n: u64,
    /// Samples received without a usable arrival time, waiting for the next chunk.
    unstamped: usize,
    /// Latest host time seen.
    now_h: f64,
    /// Chunks not fully emitted: (last sample index, arrival host time).
    pending: VecDeque<(u64, f64)>,
    /// Next sample index to emit.
    next_emit: u64,
    /// Segments still needed (the front one holds the next sample to emit).
    segments: VecDeque<Segment>,
    candidate: Option<Candidate>,
    /// The next chunk starts a segment of its own (the port was reopened).
    reconnect: bool,
    /// Host seconds per sample.
    b: Option<f64>,
    /// Host time of the last rate update from the hull (young first segment only).
    b_updated_h: f64,
    out: Output,
    stats: ClockStats,
}

impl HostClock {
    pub fn new(cfg: HostClockConfig) -> Self {
        let b = cfg
            .nominal_rate_hz
            .filter(|r| r.is_finite() && *r > 0.0)
            .map(|r| 1.0 / r);
        Self {
            cfg,
            n: 0,
            unstamped: 0,
            now_h: f64::NEG_INFINITY,
            pending: VecDeque::new(),
            next_emit: 0,
            segments: VecDeque::new(),
            candidate: None,
            reconnect: false,
            b,
            b_updated_h: f64::NEG_INFINITY,
            out: Output::default(),
            stats: ClockStats::default(),
        }
    }

    /// `n` samples arrived together at host time `host_s` (seconds of a monotonic clock).
    pub fn push_chunk(&mut self, n: usize, host_s: f64) {
        self.stats.samples += n as u64;
        if !host_s.is_finite() {
            // No usable arrival time: the samples arrive with the next chunk that has one (a
            // time too early would pull the envelope down).
            self.stats.missing += n as u64;
            self.unstamped += n;
            return;
        }
        let n = n + std::mem::take(&mut self.unstamped);
        let h = host_s.max(self.now_h);
        if n == 0 {
            self.advance(h);
            return;
        }
        self.ingest(n, h);
    }

    /// The port was reopened: the next chunk starts a segment of its own (a device that was
    /// away for any time, possibly with another clock).
    pub fn reconnected(&mut self) {
        self.reconnect = true;
    }

    fn ingest(&mut self, n: usize, h: f64) {
        self.now_h = h;
        let first = self.n;
        self.n += n as u64;
        let last = self.n - 1;
        self.pending.push_back((last, h));
        if self.segments.is_empty() || std::mem::take(&mut self.reconnect) {
            if self.candidate.is_some() {
                self.resolve_candidate(true);
            }
            if !self.segments.is_empty() {
                self.stats.gaps += 1;
            }
            let mut seg = Segment::new(first, h, false);
            if let Some(b) = self.b {
                seg.rebuild(b);
            }
            self.segments.push_back(seg);
        }
        self.add_point(first, last, h);
        self.resolve_candidate(false);
        self.update_rate();
        self.emit_ready(false);
    }

    /// Host time passed without data: emit what is due, decide a pending gap.
    pub fn advance(&mut self, host_s: f64) {
        if host_s.is_finite() && host_s > self.now_h {
            self.now_h = host_s;
        }
        self.resolve_candidate(false);
        self.emit_ready(false);
    }

    /// Emit everything still held with the current fit (shutdown): no waiting, no global fit.
    pub fn flush(&mut self) {
        if self.unstamped > 0 {
            // Samples that never got an arrival time: they arrived by now at the latest.
            let n = std::mem::take(&mut self.unstamped);
            let h = if self.now_h.is_finite() {
                self.now_h
            } else {
                0.0
            };
            self.ingest(n, h);
        }
        self.resolve_candidate(true);
        self.update_rate();
        self.emit_ready(true);
    }

    /// The next output time (seconds from the first sample), in sample order.
    pub fn pop(&mut self) -> Option<f64> {
        self.out.queue.pop_front()
    }

    /// Samples pushed whose time has not been emitted yet.
    pub fn held(&self) -> usize {
        (self.n - self.next_emit) as usize + self.unstamped
    }

    pub fn stats(&self) -> &ClockStats {
        &self.stats
    }

    /// Current period estimate (host seconds per sample).
    pub fn period_s(&self) -> Option<f64> {
        self.b
    }

    fn add_point(&mut self, first: u64, last: u64, h: f64) {
        let block_s = self.cfg.block_s;
        let min_gap_s = self.cfg.min_gap_s;
        let now = self.now_h;
        let b_now = self.b;
        let Some(seg) = self.segments.back_mut() else {
            return;
        };
        let p = Point {
            x: seg.slot(last),
            h,
        };
        let b = seg.built_b;
        if let Some(mut c) = self.candidate.take() {
            let r = p.h - b * p.x - seg.min_r().unwrap_or(f64::NEG_INFINITY);
            if r > c.cancel_above {
                c.points.push(p);
                self.candidate = Some(c);
            } else {
                // Back on the old envelope: the jump was latency, not a gap.
                for q in c.points {
                    seg_add(seg, q, block_s, b_now);
                }
                seg_add(seg, p, block_s, b_now);
            }
            return;
        }
        if let (true, Some(min_r)) = (b.is_finite(), seg.min_r()) {
            if seg.points.len() >= 3 && first > seg.start {
                let excess = p.h - b * p.x - min_r;
                let threshold = (GAP_PERIODS * b).max(2.0 * seg.spread()).max(min_gap_s);
                if excess > threshold {
                    self.candidate = Some(Candidate {
                        start: first,
                        h0: p.h,
                        points: vec![p],
                        cancel_above: 0.5 * threshold,
                    });
                    return;
                }
            }
        }
        seg_add(seg, p, block_s, b_now);
        // While a snapped gap is re-estimated: move the samples after it if the lowest
        // residual since says another number of samples was missing.
        if let Some(mut rf) = seg.refine.take() {
            if now <= rf.until_h && b.is_finite() && p.x >= rf.from_x {
                rf.post_min = rf.post_min.min(p.h - b * p.x);
                let adj = ((rf.post_min - rf.pre_min) / b + 0.3).floor();
                let shift = seg.breaks[rf.brk].1;
                let prev = if rf.brk > 0 {
                    seg.breaks[rf.brk - 1].1
                } else {
                    0.0
                };
                if adj != 0.0 && shift + adj > prev {
                    seg.breaks[rf.brk].1 += adj;
                    seg.move_points(rf.from_x, adj);
                    rf.from_x += adj;
                    rf.post_min -= adj * b;
                }
                seg.refine = Some(rf);
            } else if now <= rf.until_h {
                seg.refine = Some(rf);
            }
        }
    }

    /// Confirm a candidate that has lasted `confirm_s` (or at once when `force`).
    fn resolve_candidate(&mut self, force: bool) {
        let Some(c) = self.candidate.take() else {
            return;
        };
        if !force && self.now_h < c.h0 + self.cfg.confirm_s {
            self.candidate = Some(c);
            return;
        }
        // The new segment counts its slots from its first sample.
        let shift = self.segments.back().map_or(0.0, |s| s.shift_at(c.start));
        let mut seg = Segment::new(c.start, c.h0, true);
        if let Some(b) = self.b {
            seg.rebuild(b);
        }
        for mut p in c.points {
            p.x -= shift;
            seg_add(&mut seg, p, self.cfg.block_s, self.b);
        }
        self.segments.push_back(seg);
        self.stats.gaps += 1;
    }

    /// A segment started by a short gap joins the one before it, shifted by the number of
    /// samples missing (decided when its first sample is emitted: it then holds `latency_s`
    /// of points).
    fn try_snap(&mut self) {
        if self.segments.len() < 2 || !self.segments[1].snap_pending {
            return;
        }
        let b = self.segments[0].built_b;
        let new = &self.segments[1];
        let old = &self.segments[0];
        let (Some(new_min), Some(old_min)) = (new.min_r(), old.min_r()) else {
            self.segments[1].snap_pending = false;
            return;
        };
        if !(b.is_finite() && (new.built_b - b).abs() <= 1e-9 * b) {
            self.segments[1].snap_pending = false;
            return;
        }
        let s_old = old.shift_at(new.start);
        // Gap in slots, seen from the old envelope (the new lows still carry some latency).
        let g = (new_min - b * s_old - old_min) / b;
        if !(g.is_finite() && g * b < SNAP_MAX_S && g > 0.0) {
            self.segments[1].snap_pending = false;
            return;
        }
        let k = (g + 0.3).floor().max(1.0);
        let Some(mut new) = self.segments.remove(1) else {
            return;
        };
        let old = &mut self.segments[0];
        let shift = s_old + k;
        old.breaks.push((new.start, shift));
        let from_x = new.start as f64 + shift;
        let mut post_min = f64::INFINITY;
        for mut p in new.points.drain(..) {
            p.x += shift;
            post_min = post_min.min(p.h - b * p.x);
            seg_add(old, p, self.cfg.block_s, self.b);
        }
        old.refine = Some(Refine {
            brk: old.breaks.len() - 1,
            until_h: self.now_h + REFINE_S,
            pre_min: old_min,
            post_min,
            from_x,
        });
        // Gap counted once already, at its confirmation.
    }

    /// The rate: from the envelope line of the newest segment once it has one; before that,
    /// for the first segment, from the lower hull of its points (every chunk while it is
    /// younger than 5 s, then every 0.5 s). A later segment keeps the rate of the one before
    /// until its own line exists.
    fn update_rate(&mut self) {
        let window = self.cfg.fit_window_s;
        let now = self.now_h;
        let first_segment = self.segments.len() == 1;
        let Some(seg) = self.segments.back_mut() else {
            return;
        };
        seg.trim(now, window);
        if let Some((_, beta)) = seg.line {
            self.b = Some(beta);
        } else if first_segment || self.b.is_none() {
            let young = seg.host_span() < 5.0;
            if young || now - self.b_updated_h >= 0.5 || self.b.is_none() {
                if let Some(b) = hull_slope(&seg.points) {
                    self.b = Some(b);
                    self.b_updated_h = now;
                }
            }
        }
        if let Some(b) = self.b {
            // The detection deques follow the rate when it moved by more than 1 ppm, so the
            // rebuild is rare once the line has settled.
            for s in self.segments.iter_mut() {
                let moved = ((s.built_b - b) / b).abs();
                if moved.is_nan() || moved >= 1e-6 {
                    s.rebuild(b);
                }
            }
        }
    }

    fn emit_ready(&mut self, final_: bool) {
        let b = self.b.unwrap_or(FALLBACK_PERIOD_S);
        let back = self.cfg.detect_window_s / b;
        while let Some(&(last, h)) = self.pending.front() {
            if !final_ && self.now_h < h + self.cfg.latency_s {
                break;
            }
            while self.next_emit <= last {
                let i = self.next_emit;
                if let Some(c) = &self.candidate {
                    if i >= c.start && !final_ {
                        return;
                    }
                }
                if self.segments.len() > 1 && i >= self.segments[1].start {
                    self.try_snap();
                }
                while self.segments.len() > 1 && i >= self.segments[1].start {
                    self.segments.pop_front();
                }
                let fallback = h - b * (last - i) as f64;
                let t_abs = match self.segments.front_mut() {
                    Some(seg) => {
                        let x = seg.slot(i);
                        seg.set_left(x - back);
                        match seg.line {
                            Some((a, beta)) => a + beta * x,
                            None => seg.min_r().map_or(fallback, |c| c + seg.built_b * x),
                        }
                    }
                    None => fallback,
                };
                if self.out.emit(t_abs, MIN_STEP_PERIODS * b) {
                    self.stats.clamped += 1;
                }
                self.next_emit += 1;
            }
            self.pending.pop_front();
        }
    }
}

/// Add a point to a segment and refit its line when a block closed.
fn seg_add(seg: &mut Segment, p: Point, block_s: f64, b: Option<f64>) {
    if seg.add(p, block_s) {
        let rate = b.or(seg.line.map(|l| l.1)).unwrap_or(seg.built_b);
        if rate.is_finite() {
            seg.refit(rate, block_s);
        }
    }
}

/// Slope of the lower convex hull of `points` (x increasing) at the middle of their x range.
fn hull_slope(points: &VecDeque<Point>) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let mut hull: Vec<Point> = Vec::with_capacity(64);
    for &p in points {
        while hull.len() >= 2 {
            let o = hull[hull.len() - 2];
            let a = hull[hull.len() - 1];
            let cross = (a.x - o.x) * (p.h - o.h) - (a.h - o.h) * (p.x - o.x);
            if cross <= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    let first = points.front()?.x;
    let last = points.back()?.x;
    let mid = 0.5 * (first + last);
    let edge = hull
        .windows(2)
        .find(|w| w[0].x <= mid && mid <= w[1].x)
        .or_else(|| hull.windows(2).last())?;
    let dx = edge[1].x - edge[0].x;
    let slope = (edge[1].h - edge[0].h) / dx;
    (dx > 0.0 && slope.is_finite() && slope > 0.0).then_some(slope)
}

// ---------------------------------------------------------------------------------------------
// Stamper: either clock plus the queue of samples waiting for their time
// ---------------------------------------------------------------------------------------------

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
/// use imu_dumper::timebase::{Clock, HostClock, HostClockConfig, Stamper};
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

// ---------------------------------------------------------------------------------------------
// Rate check
// ---------------------------------------------------------------------------------------------

/// Steps kept for the live rate estimate.
const RATE_RING: usize = 255;

/// Live sample rate from the output times, and whether it is enough for a calibration.
///
/// ```
/// use imu_dumper::timebase::RateCheck;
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
        if rate_hz < self.min_rate_hz {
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
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// USB-like transport: 1 ms after the reader wakes, +-0.1 ms.
    const USB: std::ops::Range<f64> = 0.0009..0.0011;
    /// A harsher transport: anything from 0 to 2 ms per read.
    const HARSH: std::ops::Range<f64> = 0.0..0.002;

    /// Samples taken at `rate_hz` exactly (minus the `dropped` indices), delivered by a reader
    /// that wakes every 1..18 ms and gets everything taken at least `transport` before: bursts of
    /// 0..4 samples at 200 Hz, each sample's latency at most 20 ms. Returns the true times of
    /// the delivered samples and the chunks (count, host time).
    fn bursty(
        rate_hz: f64,
        duration_s: f64,
        dropped: std::ops::Range<usize>,
        seed: u64,
        transport: std::ops::Range<f64>,
    ) -> (Vec<f64>, Vec<(usize, f64)>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let t0 = 1234.5;
        let n = (duration_s * rate_hz) as usize;
        let true_t: Vec<f64> = (0..n)
            .filter(|i| !dropped.contains(i))
            .map(|i| t0 + i as f64 / rate_hz)
            .collect();
        let mut chunks = Vec::new();
        let mut read = t0;
        let mut next = 0;
        while next < true_t.len() {
            read += rng.random_range(0.001..0.018);
            let delay = rng.random_range(transport.clone());
            let start = next;
            while next < true_t.len() && true_t[next] <= read - delay {
                next += 1;
            }
            if next > start {
                chunks.push((next - start, read));
            }
        }
        (true_t, chunks)
    }

    fn run_host(chunks: &[(usize, f64)], cfg: HostClockConfig) -> (Vec<f64>, Vec<f64>) {
        // Returns the times and, per sample, the host time at which it was emitted.
        let mut c = HostClock::new(cfg);
        let mut t = Vec::new();
        let mut emitted_at = Vec::new();
        for &(n, h) in chunks {
            c.push_chunk(n, h);
            while let Some(v) = c.pop() {
                t.push(v);
                emitted_at.push(h);
            }
        }
        c.flush();
        let end = chunks.last().map_or(0.0, |c| c.1);
        while let Some(v) = c.pop() {
            t.push(v);
            emitted_at.push(end);
        }
        (t, emitted_at)
    }

    /// Largest deviation of `t` from the truth (both from their first sample) over `range`,
    /// around the median deviation there (the origin is the first sample's estimate, whose
    /// error is a constant offset of the whole axis).
    fn max_dev(t: &[f64], truth: &[f64], range: std::ops::Range<usize>) -> f64 {
        let dev: Vec<f64> = range
            .clone()
            .map(|i| t[i] - (truth[i] - truth[0]))
            .collect();
        let m = median(dev.iter().copied()).unwrap();
        dev.iter().map(|d| (d - m).abs()).fold(0.0, f64::max)
    }

    #[test]
    fn bursty_host_arrivals_give_times_within_a_tenth_of_a_millisecond() {
        for seed in 0..5 {
            let (truth, chunks) = bursty(200.0, 120.0, 0..0, seed, USB);
            let (t, _) = run_host(&chunks, HostClockConfig::default());
            assert_eq!(t.len(), truth.len());
            assert_eq!(t[0], 0.0);
            assert!(t.windows(2).all(|w| w[1] > w[0]));
            // After a 10 s warm-up (the rate is then fitted over at least 10 s).
            let d = max_dev(&t, &truth, 2000..truth.len());
            assert!(d < 1e-4, "seed {seed}: max deviation {:.3} ms", d * 1e3);
        }
    }

    #[test]
    fn bursty_host_arrivals_with_a_harsh_transport_stay_within_a_quarter_millisecond() {
        // With 0..2 ms of transport delay per read, the latency of the last sample of a chunk
        // (the sum of two uniform delays) has a density that vanishes at its minimum: the lowest
        // of N residuals then sits about sqrt(20/N) ms above the envelope (0.08 ms for the 3000
        // reads of the 30 s window) and moves as the window slides; the rate over 60 s carries
        // a few ppm. Hence a wider bound than for the USB-like transport.
        for seed in 0..5 {
            let (truth, chunks) = bursty(200.0, 120.0, 0..0, seed, HARSH);
            let (t, _) = run_host(&chunks, HostClockConfig::default());
            let d = max_dev(&t, &truth, 2000..truth.len());
            assert!(d < 0.25e-3, "seed {seed}: max deviation {:.3} ms", d * 1e3);
        }
    }

    #[test]
    fn bursty_host_arrivals_at_1_khz() {
        let (truth, chunks) = bursty(1000.0, 60.0, 0..0, 7, USB);
        let (t, _) = run_host(&chunks, HostClockConfig::default());
        let d = max_dev(&t, &truth, 10_000..truth.len());
        assert!(d < 1e-4, "max deviation {:.3} ms", d * 1e3);
    }

    #[test]
    fn host_times_are_emitted_with_bounded_latency() {
        let (_, chunks) = bursty(200.0, 20.0, 0..0, 3, HARSH);
        let cfg = HostClockConfig::default();
        let mut c = HostClock::new(cfg.clone());
        let mut arrival = VecDeque::new();
        for &(n, h) in &chunks {
            for _ in 0..n {
                arrival.push_back(h);
            }
            c.push_chunk(n, h);
            while c.pop().is_some() {
                let a = arrival.pop_front().unwrap();
                // Emitted by the first chunk at least `latency_s` after it arrived: at most one
                // non-empty read (an 18 ms wake-up plus a 5 ms period) later.
                assert!(h - a <= cfg.latency_s + 0.023 + 1e-9, "{} s", h - a);
            }
        }
        assert!(c.held() <= 200 * 3 / 10, "held {}", c.held());
        c.flush();
        assert_eq!(c.held(), 0);
        let mut n = 0;
        while c.pop().is_some() {
            n += 1;
        }
        assert_eq!(n, arrival.len());
    }

    #[test]
    fn a_50_ms_gap_is_kept_as_a_gap() {
        // Samples 6000..6010 are never sent: a 50 ms hole at 30 s.
        let (truth, chunks) = bursty(200.0, 60.0, 6000..6010, 11, USB);
        let (t, _) = run_host(&chunks, HostClockConfig::default());
        assert_eq!(t.len(), truth.len());
        let k = 5999; // last sample before the hole (index in the delivered samples)
        let step = t[k + 1] - t[k];
        assert!((step - 0.055).abs() < 0.5e-3, "step {:.3} ms", step * 1e3);
        // Not smeared: the steps around it are normal, and the samples after it keep their
        // place on the time axis (the same offset as before the gap, within 0.2 ms, once the
        // new segment has settled).
        for j in (k - 400..k).chain(k + 1..k + 400) {
            let s = t[j + 1] - t[j];
            assert!((s - 0.005).abs() < 0.5e-3, "step at {j}: {:.3} ms", s * 1e3);
        }
        let before = max_dev(&t, &truth, 2000..k);
        let all = max_dev(&t, &truth, 2000..truth.len());
        assert!(before < 1e-4, "{before}");
        assert!(
            all < 0.3e-3,
            "deviation over both segments {:.3} ms",
            all * 1e3
        );
    }

    #[test]
    fn a_latency_spike_is_not_a_gap() {
        let (truth, mut chunks) = bursty(200.0, 30.0, 0..0, 5, USB);
        // One read 60 ms late, the next on time: the backlog is delivered at once.
        let k = chunks.len() / 2;
        chunks[k].1 += 0.06;
        let h = chunks[k].1;
        for c in chunks.iter_mut().skip(k + 1) {
            if c.1 < h {
                c.1 = h;
            }
        }
        let mut c = HostClock::new(HostClockConfig::default());
        for &(n, h) in &chunks {
            c.push_chunk(n, h);
        }
        c.flush();
        assert_eq!(c.stats().gaps, 0);
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert!(max_dev(&t, &truth, 2000..truth.len()) < 0.2e-3);
    }

    #[test]
    fn a_replug_after_silence_starts_a_new_segment_without_waiting() {
        let mut c = HostClock::new(HostClockConfig::default());
        let mut n_out = 0;
        // 10 s at 100 Hz in chunks of 2, then 3 s of nothing, then 5 s more.
        for k in 0..500 {
            c.push_chunk(2, 100.0 + 0.02 * k as f64 + 0.001);
        }
        // The timer ticks while the device is away: everything received is emitted.
        c.advance(100.0 + 10.0 + 0.5);
        while c.pop().is_some() {
            n_out += 1;
        }
        assert_eq!(n_out, 1000);
        let mut t = Vec::new();
        for k in 0..250 {
            c.push_chunk(2, 113.0 + 0.02 * k as f64 + 0.001);
            t.extend(std::iter::from_fn(|| c.pop()));
        }
        c.flush();
        t.extend(std::iter::from_fn(|| c.pop()));
        assert_eq!(t.len(), 500);
        assert_eq!(c.stats().gaps, 1);
        // First sample after the replug at 113.0 - 0.01 (two samples per chunk), relative to the
        // first sample at 100.0 - 0.01 + ...: 13.0 s in.
        assert!((t[0] - 13.0).abs() < 2e-3, "{}", t[0]);
    }

    #[test]
    fn micros_wrap_and_board_reset_keep_time_continuous() {
        let mut c = DeviceClock::new(DeviceClockConfig::micros());
        let mut raw_us: Vec<f64> = Vec::new();
        // 200 Hz, starting 1 s before the 2^32 us wrap.
        let start = 4_294_967_296.0 - 1_000_000.0;
        for k in 0..400 {
            raw_us.push((start + 5000.0 * k as f64) % 4_294_967_296.0);
        }
        // The board resets (port reopened): the counter restarts near 0.
        for k in 0..400 {
            raw_us.push(1200.0 + 5000.0 * k as f64);
        }
        for r in &raw_us {
            c.push(Some(r / 1e6), None);
        }
        c.flush();
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert_eq!(t.len(), 800);
        assert!(t.windows(2).all(|w| w[1] > w[0]));
        for (k, w) in t.windows(2).enumerate() {
            assert!(
                (w[1] - w[0] - 0.005).abs() < 1e-9,
                "step {k}: {}",
                w[1] - w[0]
            );
        }
        assert_eq!(c.stats().wraps, 1);
        assert_eq!(c.stats().resets, 1);
    }

    #[test]
    fn a_reset_with_host_times_keeps_the_real_length_of_the_outage() {
        let mut c = DeviceClock::new(DeviceClockConfig::micros());
        for k in 0..200 {
            c.push(Some(10.0 + 0.005 * k as f64), Some(50.0 + 0.005 * k as f64));
        }
        // Unplugged for 2 s; the board restarts from 0.
        for k in 0..200 {
            c.push(
                Some(0.001 + 0.005 * k as f64),
                Some(53.0 + 0.005 * k as f64),
            );
        }
        c.flush();
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        let step = t[200] - t[199];
        assert!((step - 2.005).abs() < 1e-6, "{step}");
        assert!(t.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn a_corrupt_stamp_is_neither_a_reset_nor_a_gap() {
        let mut c = DeviceClock::new(DeviceClockConfig::micros());
        for k in 0..100 {
            let mut v = 1.0 + 0.005 * k as f64;
            if k == 50 {
                v = 91.0; // a digit garbled in transit
            }
            if k == 70 {
                v = 0.3;
            }
            c.push(Some(v), None);
        }
        c.flush();
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert_eq!(t.len(), 100);
        for w in t.windows(2) {
            assert!((w[1] - w[0] - 0.005).abs() < 1e-9);
        }
        assert_eq!(c.stats().outliers, 2);
        assert_eq!(c.stats().resets + c.stats().gaps, 0);
    }

    #[test]
    fn a_forward_gap_in_device_time_is_kept() {
        let mut c = DeviceClock::new(DeviceClockConfig::micros());
        for k in (0..100).chain(110..200) {
            c.push(Some(0.005 * k as f64), None);
        }
        c.flush();
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert!((t[100] - t[99] - 0.055).abs() < 1e-9);
        assert_eq!(c.stats().gaps, 1);
    }

    #[test]
    fn millis_at_500_hz_with_duplicates_gives_increasing_times_near_2_ms() {
        // A 500 Hz sensor whose sketch reads its FIFO every 4 ms and prints both samples at
        // once, stamped with millis() at print time: pairs of equal stamps, then a 4 ms step,
        // with 0.3 ms of loop jitter.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut c = DeviceClock::new(DeviceClockConfig::millis());
        let n = 5000;
        let mut dups = 0;
        let mut last = -1.0;
        for k in 0..n {
            let print_ms =
                7.3 + 4.0 * (k / 2) as f64 + 0.05 * (k % 2) as f64 + rng.random_range(0.0..0.3);
            let ms = print_ms.floor();
            if ms == last {
                dups += 1;
            }
            last = ms;
            c.push(Some(ms / 1e3), None);
        }
        assert!(dups > 0, "the test needs duplicates");
        c.flush();
        assert!(c.is_smoothing());
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert_eq!(t.len(), n);
        for (k, w) in t.windows(2).enumerate() {
            let s = w[1] - w[0];
            assert!((s - 0.002).abs() < 0.25e-3, "step {k}: {:.3} ms", s * 1e3);
        }
    }

    #[test]
    fn device_clock_holds_at_most_the_smoothing_window() {
        let mut c = DeviceClock::new(DeviceClockConfig::millis());
        for k in 0..1000 {
            c.push(Some((2.0 * k as f64 / 1e3 * 1e3).floor() / 1e3), None);
            assert!(c.held() <= 2 * 64 + 1, "{}", c.held());
        }
        let mut exact = DeviceClock::new(DeviceClockConfig::micros());
        for k in 0..1000 {
            exact.push(Some(0.005 * k as f64), None);
            assert!(exact.held() <= 1);
        }
    }

    #[test]
    fn missing_and_non_finite_stamps_are_interpolated() {
        let mut c = DeviceClock::new(DeviceClockConfig::micros());
        for k in 0..50 {
            let v = match k {
                20 => None,
                21 => Some(f64::NAN),
                _ => Some(0.01 * k as f64),
            };
            c.push(v, None);
        }
        c.flush();
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert_eq!(t.len(), 50);
        for w in t.windows(2) {
            assert!((w[1] - w[0] - 0.01).abs() < 1e-9);
        }
        assert_eq!(c.stats().missing, 2);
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
    fn a_reconnect_starts_a_new_segment_at_once() {
        let mut c = HostClock::new(HostClockConfig::default());
        for k in 0..300 {
            c.push_chunk(2, 10.0 + 0.01 * k as f64 + 0.0005);
        }
        // Reopened 0.3 s later: too short to look like a replug by itself at a glance, but
        // the caller knows.
        c.reconnected();
        for k in 0..300 {
            c.push_chunk(2, 13.3 + 0.01 * k as f64 + 0.0005);
        }
        c.flush();
        let t: Vec<f64> = std::iter::from_fn(|| c.pop()).collect();
        assert_eq!(t.len(), 1200);
        assert_eq!(c.stats().gaps, 1);
        assert!(
            (t[600] - t[599] - 0.305).abs() < 1e-3,
            "{}",
            t[600] - t[599]
        );
    }

    use proptest::prelude::*;

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config::with_cases(64))]

        #[test]
        fn device_clock_never_panics_and_keeps_order(
            raw in proptest::collection::vec(
                proptest::prop_oneof![
                    8 => (0.0f64..5000.0).prop_map(Some),
                    1 => proptest::strategy::Just(None),
                    1 => proptest::strategy::Just(Some(f64::NAN)),
                    1 => proptest::strategy::Just(Some(f64::INFINITY)),
                    1 => (-1e12f64..1e12).prop_map(Some),
                ],
                0..400,
            ),
            smoothing in proptest::prop_oneof![
                proptest::strategy::Just(Smoothing::Auto),
                proptest::strategy::Just(Smoothing::On),
                proptest::strategy::Just(Smoothing::Off),
            ],
            wrap in proptest::option::of(1.0f64..5000.0),
        ) {
            let cfg = DeviceClockConfig { wrap_period_s: wrap, smoothing, ..DeviceClockConfig::default() };
            let mut c = DeviceClock::new(cfg);
            let mut t = Vec::new();
            for (k, r) in raw.iter().enumerate() {
                c.push(*r, Some(k as f64 * 0.01));
                t.extend(std::iter::from_fn(|| c.pop()));
            }
            c.flush();
            t.extend(std::iter::from_fn(|| c.pop()));
            prop_assert_eq!(t.len(), raw.len());
            prop_assert!(t.iter().all(|v| v.is_finite()));
            prop_assert!(t.windows(2).all(|w| w[1] > w[0]));
            if let Some(first) = t.first() {
                prop_assert_eq!(*first, 0.0);
            }
        }

        #[test]
        fn host_clock_never_panics_and_keeps_order(
            chunks in proptest::collection::vec(
                (0usize..12, proptest::prop_oneof![
                    8 => 0.0f64..0.05,
                    1 => -1.0f64..0.0,
                    1 => 1.0f64..30.0,
                    1 => proptest::strategy::Just(f64::NAN),
                ]),
                0..300,
            ),
            reconnect_at in proptest::option::of(0usize..300),
        ) {
            let mut c = HostClock::new(HostClockConfig::default());
            let mut h = 1000.0;
            let mut n = 0;
            let mut t = Vec::new();
            for (k, (len, dh)) in chunks.iter().enumerate() {
                if reconnect_at == Some(k) {
                    c.reconnected();
                }
                let host = if dh.is_nan() { f64::NAN } else { h += dh; h };
                c.push_chunk(*len, host);
                n += len;
                if k % 7 == 0 {
                    c.advance(h + 0.3);
                }
                t.extend(std::iter::from_fn(|| c.pop()));
            }
            c.flush();
            t.extend(std::iter::from_fn(|| c.pop()));
            prop_assert_eq!(t.len(), n);
            prop_assert!(t.iter().all(|v| v.is_finite()));
            prop_assert!(t.windows(2).all(|w| w[1] > w[0]));
        }
    }
}
