//! The host clock's envelope fit: segments of chunk points, their block lows, the robust line
//! through them and the lower convex hull.
//!
//! The samples of a chunk were all taken before it arrived, the last one most recently, so
//! only the last sample of each chunk is informative: its receive time is its true time plus a
//! latency that is never negative. These points lie above a line (a steady sample clock seen
//! through the host clock), their lower envelope; a segment samples it as the lowest point of
//! each block and fits a least-squares line through the lows, dropping the lows of blocks whose
//! every read was late; before it has enough blocks, the slope of the lower convex hull gives
//! the rate. A segment also keeps the sliding minimum and maximum of the residuals that the
//! host clock judges gaps by.
//!
//! Invariant: memory is bounded by the fit window (points older than it are trimmed), never by
//! the recording length. The decisions (gaps, snapping, which segment) are the host clock's.

use std::collections::VecDeque;

use super::shared::median;

// Everything here is the host clock's working state (`pub(super)`), not part of the public
// API: the clock's behaviour is specified on `HostClock`.

/// Fewest complete blocks for the envelope line; before that the offset is the lowest
/// residual with the rate of the lower hull.
pub(super) const MIN_BLOCKS: usize = 4;

/// The last sample of a chunk and the host time the chunk arrived at.
#[derive(Debug, Clone, Copy)]
pub(super) struct Point {
    /// Slot of the sample: its index plus the missing samples before it in its segment.
    pub(super) x: f64,
    /// Host time, seconds.
    pub(super) h: f64,
}

/// Re-estimation of the samples missing at the latest snapped gap.
#[derive(Debug, Clone, Copy)]
pub(super) struct Refine {
    /// Index in `breaks`.
    pub(super) brk: usize,
    /// Host time until which it runs.
    pub(super) until_h: f64,
    /// Lowest residual before the gap.
    pub(super) pre_min: f64,
    /// Lowest residual after it (in the current slots).
    pub(super) post_min: f64,
    /// Slot of the first sample after the gap.
    pub(super) from_x: f64,
}

/// A run of samples on one time axis, between two long gaps.
#[derive(Debug, Clone)]
pub(super) struct Segment {
    /// First sample index.
    pub(super) start: u64,
    /// Host time of the segment's first point (block ids count from it).
    pub(super) h0: f64,
    /// Snapped gaps: (first sample index after the gap, slot shift from then on), ascending.
    pub(super) breaks: Vec<(u64, f64)>,
    /// Chunk points, trimmed to the fit window.
    pub(super) points: VecDeque<Point>,
    /// Block of the newest point (a refit runs when a block closes).
    pub(super) open_block: i64,
    /// Envelope line `h = a + beta x` through the block lows, once there are enough.
    pub(super) line: Option<(f64, f64)>,
    /// Monotonic deques of (x, residual h - b x) for the sliding minimum and maximum over the
    /// detection window, built for `built_b`.
    pub(super) mins: VecDeque<(f64, f64)>,
    pub(super) maxs: VecDeque<(f64, f64)>,
    pub(super) built_b: f64,
    /// Left edge (slot) of the detection window.
    pub(super) left: f64,
    /// Started by a short gap: may still join the segment before it.
    pub(super) snap_pending: bool,
    pub(super) refine: Option<Refine>,
}

impl Segment {
    pub(super) fn new(start: u64, h0: f64, snap_pending: bool) -> Self {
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

    pub(super) fn shift_at(&self, i: u64) -> f64 {
        self.breaks
            .iter()
            .rev()
            .find(|b| i >= b.0)
            .map_or(0.0, |b| b.1)
    }

    pub(super) fn slot(&self, i: u64) -> f64 {
        i as f64 + self.shift_at(i)
    }

    /// Add a point; returns true when it opened a new block (the previous one is complete).
    pub(super) fn add(&mut self, p: Point, block_s: f64) -> bool {
        self.points.push_back(p);
        if self.built_b.is_finite() {
            self.push_deques(p, self.built_b);
        }
        let id = ((p.h - self.h0) / block_s).floor() as i64;
        let opened = id != self.open_block;
        self.open_block = id;
        opened
    }

    pub(super) fn push_deques(&mut self, p: Point, b: f64) {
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

    pub(super) fn rebuild(&mut self, b: f64) {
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

    pub(super) fn set_left(&mut self, left: f64) {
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

    pub(super) fn min_r(&self) -> Option<f64> {
        self.mins.front().map(|m| m.1)
    }

    pub(super) fn spread(&self) -> f64 {
        match (self.mins.front(), self.maxs.front()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => 0.0,
        }
    }

    pub(super) fn host_span(&self) -> f64 {
        match (self.points.front(), self.points.back()) {
            (Some(a), Some(b)) => b.h - a.h,
            _ => 0.0,
        }
    }

    /// Drop points older than `window_s` before `now`.
    pub(super) fn trim(&mut self, now: f64, window_s: f64) {
        while self.points.len() > 2 && self.points.front().is_some_and(|p| p.h < now - window_s) {
            self.points.pop_front();
        }
    }

    /// The lowest point (residual under rate `b`) of every complete block.
    pub(super) fn block_lows(&self, b: f64, block_s: f64) -> Vec<Point> {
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
    pub(super) fn refit(&mut self, b: f64, block_s: f64) {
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
    pub(super) fn move_points(&mut self, from_x: f64, d: f64) {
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
pub(super) fn robust_line(pts: &[Point]) -> Option<(f64, f64)> {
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

/// Add a point to a segment and refit its line when a block closed.
pub(super) fn seg_add(seg: &mut Segment, p: Point, block_s: f64, b: Option<f64>) {
    if seg.add(p, block_s) {
        let rate = b.or(seg.line.map(|l| l.1)).unwrap_or(seg.built_b);
        if rate.is_finite() {
            seg.refit(rate, block_s);
        }
    }
}

/// Slope of the lower convex hull of `points` (x increasing) at the middle of their x range.
pub(super) fn hull_slope(points: &VecDeque<Point>) -> Option<f64> {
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
