//! Sample times from host receive times: [`HostClock`] and its settings.
//!
//! Samples are taken at a steady rate and arrive in bursts with a latency that is never
//! negative, so the sample times lie on the *lower envelope* of the receive times of the last
//! sample of each chunk (fitted by the private `envelope`). A gap shows as receive times far
//! above the envelope that stay there for 0.1 s: a short one (dropped samples) moves the
//! samples after it on by a whole number of periods, a long one (a replug) or
//! [`HostClock::reconnected`] starts a segment with its own offset, so nothing after a gap is
//! shifted and the gap is not smeared.
//!
//! Invariants: one time out per sample pushed, in order, each emitted `latency_s` (0.25 s) of
//! host time after it arrived (also when no further data arrives, if the caller calls
//! [`HostClock::advance`]); `flush` emits everything at once with the fit at hand, without
//! waiting or fitting globally.

use std::collections::VecDeque;

use super::envelope::{hull_slope, seg_add, Point, Refine, Segment};
use super::shared::{ClockStats, Output, FALLBACK_PERIOD_S, GAP_PERIODS, MIN_STEP_PERIODS};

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

/// Gaps shorter than this are whole numbers of missing samples on the same sample clock: the
/// samples after them continue the segment, shifted by that many periods. Longer ones (a
/// replug) start a segment of their own.
const SNAP_MAX_S: f64 = 1.0;
/// After a gap is snapped, the number of missing samples is re-estimated for this long.
const REFINE_S: f64 = 2.0;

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
/// use imu_dumper::recorder::timebase::{HostClock, HostClockConfig};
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::timebase::shared::median;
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
