//! The device's own timestamps made continuous, increasing and (when coarse) smooth:
//! [`DeviceClock`] and its settings.
//!
//! Counters that wrap (Arduino `micros()` every 2^32 us = 71.6 min) are unwrapped; a board
//! reset (a big backwards jump, e.g. when the port is reopened) continues the time axis from the
//! last time plus one nominal period, or plus the host time that passed when the caller gives
//! host times; a single corrupt stamp is recognised by a one-sample look-ahead and replaced, so
//! it cannot fake a reset or a gap. Coarse clocks (`millis()` at 500 Hz, duplicate stamps) are
//! smoothed by a local least-squares line over about +-50 ms of samples.
//!
//! Invariants: one time out per stamp pushed, in order; the clock holds at most one sample
//! (the look-ahead) plus, on a coarse clock, the smoothing window (about 50 ms of samples,
//! 100 ms at the start of a segment; with `Smoothing::Auto` and no resolution, the first 16
//! samples until it decides); stamps of different segments (split by a reset or a gap) are
//! never smoothed together.

use std::collections::VecDeque;

use super::shared::{median, ClockStats, Output, FALLBACK_PERIOD_S, GAP_PERIODS, MIN_STEP_PERIODS};
use crate::wire::TimeUnit;

/// Wrap period of a 32-bit microsecond counter (Arduino `micros()`), seconds.
pub const MICROS_WRAP_S: f64 = 4_294.967_296;
/// Wrap period of a 32-bit millisecond counter (Arduino `millis()`), seconds.
pub const MILLIS_WRAP_S: f64 = 4_294_967.296;
/// Normal steps kept for the period estimate.
const PERIOD_RING: usize = 63;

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
    /// `millis()`, `ns` as a 64-bit nanosecond clock (it does not wrap in centuries), `s` as a
    /// clock of unknown resolution that does not wrap.
    pub fn for_unit(unit: TimeUnit) -> Self {
        match unit {
            TimeUnit::Us => Self::micros(),
            TimeUnit::Ms => Self::millis(),
            TimeUnit::Ns => Self {
                resolution_s: Some(1e-9),
                ..Self::default()
            },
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
/// use imu_dumper::recorder::timebase::{DeviceClock, DeviceClockConfig};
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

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
    }
}
