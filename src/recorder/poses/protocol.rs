//! The pose tracker's state machine, [`Session`]: the phases and their countdowns, the capture
//! of each pose, its orientation and the coverage so far, all from the samples' own timestamps.
//!
//! Invariants: nothing here reads a clock or drops or changes a sample; a pose is captured
//! only when its hold passes the calibrator's still test ([`still`](super::still)) and lasts
//! `t_wait_s`; events come out in sample order (at most one per sample, except when the
//! samples buffered while the rate is measured are replayed).
//!
//! # Orientation
//!
//! The gravity direction of a pose is the mean accelerometer reading of its hold, minus the
//! offset (`acc_offset_counts`, or zero when the scale guess says the readings are signed
//! counts around zero), or, once nine poses are in, from the axis-aligned ellipsoid fit the
//! calibrator starts from (which also handles unsigned counts). Without any of these,
//! orientation checks wait for the ellipsoid. The rotation between poses is the gyroscope,
//! bias-corrected with the initial interval's mean and scaled with `gyr_scale`, integrated with
//! RK4 (`calib::rotation`); without a gyroscope scale it is the angle between the gravity
//! directions (a lower bound). Both are approximate and shown as such. Each pose also carries
//! the rotation vector of its turn ([`Pose::turn_body`], body frame), from the same integrated
//! gyroscope; without a gyroscope scale guess it is `None` rather than an axis of unknown
//! angle, since the gravity change cannot tell the rotation about gravity.
//!
//! # Warnings about a rotation
//!
//! The size of a rotation gets no warning: turns of up to 180 deg cost the calibration nothing
//! (`calib::quality`'s module docs have the figures). A gyroscope reading at a 16-bit
//! full-scale value during the rotation does ([`Warning::ClippedRotation`]): the calibrator
//! cannot integrate that pose change correctly. Only full-scale readings are caught here; the
//! calibrator also finds flat runs at a range it does not know.

use std::collections::VecDeque;

use nalgebra::Vector3;

use super::config::SessionConfig;
use super::coverage::{coverage, Coverage};
use super::report::{AngleSource, Event, Phase, Pose, Rotation, Status, Step, Warning};
use super::still::{
    Detector, HoldRun, InitRun, Initial, Moments, SlidingVariance, DETECTOR_MULTIPLIER,
    INITIAL_QUIET_FACTOR, MAX_QUIET_STD_MPS2,
};
use crate::calib::acc::ellipsoid_start;
use crate::calib::quality::at_full_scale;
use crate::calib::rotation::{self, Quat};
use crate::sample::Sample;

/// A pose whose gravity direction is within this of an earlier pose repeats it, degrees.
pub const REPEAT_DEG: f64 = 15.0;
/// A hold within this of the previous pose (gravity, and the gyroscope when known) is the same
/// pose after a bump: not counted, degrees.
pub const SAME_POSE_DEG: f64 = 5.0;
/// A step longer than this many periods is a gap: the rotation across it is not known (the
/// calibrator drops that pose change).
pub const GAP_PERIODS: f64 = 4.0;
/// A full-scale gyroscope reading counts as clipped only this far from the initial still
/// period's reading, counts: half of a 16-bit range either side.
const FULL_SCALE_FROM_BIAS: f64 = 16384.0;
/// Poses (with the initial one) before the ellipsoid fit is tried.
pub const ELLIPSOID_MIN_POSES: usize = 9;
/// Steps measured before the detector window is set.
const RATE_PROBE_STEPS: usize = 64;
/// A restart of the initial countdown after less stillness than this is not reported as an
/// event (it still counts in [`Status::initial_restarts`]).
const RESTART_REPORT_S: f64 = 1.0;
/// A hold interrupted after less than this is not reported as an event.
const INTERRUPT_REPORT_S: f64 = 0.5;

/// How gravity directions are obtained from raw means.
#[derive(Debug, Clone, Copy)]
enum Directions {
    /// Not known (no offset, no plausible scale): wait for the ellipsoid.
    Unknown,
    /// Raw mean minus this offset, per-axis scales.
    Known {
        offset: Vector3<f64>,
        scale: Vector3<f64>,
    },
}

/// The pose tracker. Feed it every sample in order with [`Session::push`].
///
/// ```
/// use imu_dumper::sample::Sample;
/// use imu_dumper::recorder::poses::{Phase, Session, SessionConfig};
/// use nalgebra::Vector3;
/// let mut s = Session::new(SessionConfig { t_init_s: 5.0, ..SessionConfig::default() });
/// for k in 0..2000 {
///     let noise = if k % 2 == 0 { 3.0 } else { -3.0 };
///     s.push(&Sample {
///         t_s: k as f64 * 0.005,
///         acc_raw: Vector3::new(noise, -noise, 16384.0),
///         gyr_raw: Vector3::zeros(),
///     });
/// }
/// assert_eq!(s.status().phase, Phase::Poses);
/// assert_eq!(s.status().summary(), "pose 1/40: rotate to a new orientation");
/// ```
#[derive(Debug, Clone)]
pub struct Session {
    cfg: SessionConfig,
    /// Pending events (normally at most one per sample).
    events: VecDeque<Event>,
    /// Samples buffered while the rate is measured.
    probe: Vec<Sample>,
    det: Option<Detector>,
    var: Option<SlidingVariance>,
    /// The newest `win` samples.
    ring: VecDeque<Sample>,
    /// Samples processed.
    n: u64,
    t_first: Option<f64>,
    t_last: f64,
    phase: Phase,
    /// Lowest window variance so far (for the initial quiet test).
    floor: f64,
    init_run: Option<InitRun>,
    initial: Option<Initial>,
    initial_restarts: u32,
    still_now: Option<bool>,
    hold: Option<HoldRun>,
    /// Rotation since the last captured pose (body at that pose to body now).
    q: Quat,
    /// Last calibrated gyroscope rate, for the RK4 step.
    w_prev: Option<Vector3<f64>>,
    /// Longest step during the current rotation, s (when it was a gap).
    rotation_gap_s: Option<f64>,
    /// Gyroscope samples at a full-scale value since the last captured pose.
    rotation_clipped: usize,
    /// Raw acc means: the initial interval first, then every counted pose.
    means: Vec<Vector3<f64>>,
    dirs: Directions,
    /// From the ellipsoid fit (not a guess).
    dirs_fitted: bool,
    poses: usize,
    last_pose: Option<Pose>,
    coverage: Option<Coverage>,
    warnings_total: usize,
    done: bool,
}

impl Session {
    pub fn new(cfg: SessionConfig) -> Self {
        let phase = if cfg.warmup_s > 0.0 {
            Phase::Warmup
        } else {
            Phase::InitialStill
        };
        Self {
            cfg,
            events: VecDeque::new(),
            probe: Vec::with_capacity(RATE_PROBE_STEPS + 1),
            det: None,
            var: None,
            ring: VecDeque::new(),
            n: 0,
            t_first: None,
            t_last: 0.0,
            phase,
            floor: f64::INFINITY,
            init_run: None,
            initial: None,
            initial_restarts: 0,
            still_now: None,
            hold: None,
            q: rotation::IDENTITY,
            w_prev: None,
            rotation_gap_s: None,
            rotation_clipped: 0,
            means: Vec::new(),
            dirs: Directions::Unknown,
            dirs_fitted: false,
            poses: 0,
            last_pose: None,
            coverage: None,
            warnings_total: 0,
            done: false,
        }
    }

    pub fn config(&self) -> &SessionConfig {
        &self.cfg
    }

    /// Feed the next sample (timestamps increasing). Returns the first event it caused;
    /// [`Session::poll_event`] returns any further ones (only after the rate probe, when the
    /// buffered samples are replayed, can one sample cause several).
    pub fn push(&mut self, s: &Sample) -> Option<Event> {
        let finite = s.t_s.is_finite()
            && s.acc_raw.iter().all(|v| v.is_finite())
            && s.gyr_raw.iter().all(|v| v.is_finite());
        if !finite {
            return self.events.pop_front();
        }
        if self.t_first.is_none() {
            self.t_first = Some(s.t_s);
            if self.phase == Phase::InitialStill {
                self.events.push_back(Event::InitialStarted {
                    t_init_s: self.cfg.t_init_s,
                });
            }
        }
        if self.det.is_none() {
            // Phases move on when the buffered samples are replayed, in order.
            self.probe.push(*s);
            self.t_last = s.t_s;
            if self.probe.len() > RATE_PROBE_STEPS {
                self.start_detector();
            }
        } else {
            self.step(s);
        }
        self.events.pop_front()
    }

    /// Further events of the last [`Session::push`].
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// The current state for display.
    pub fn status(&self) -> Status {
        let seconds_left = match self.phase {
            Phase::Warmup => Some(
                (self.t_first.unwrap_or(self.t_last) + self.cfg.warmup_s - self.t_last).max(0.0),
            ),
            Phase::InitialStill => match (self.init_run, self.det) {
                (Some(r), Some(det)) => Some(self.initial_left(&r, det).max(0.0)),
                _ => None,
            },
            Phase::Poses | Phase::Done => self.hold_left(),
        };
        let step = match self.hold {
            Some(h) if !h.consumed => Step::Hold,
            _ => Step::Rotate,
        };
        Status {
            t_s: self.t_last,
            phase: self.phase,
            step,
            seconds_left,
            t_init_s: self.cfg.t_init_s,
            poses: self.poses,
            target: self.cfg.target_poses,
            done_poses: self.cfg.done_poses(),
            still_now: self.still_now,
            initial_restarts: self.initial_restarts,
            rotation_now_deg: (self.initial.is_some() && self.cfg.gyr_scale.is_some())
                .then(|| rotation::angle(&self.q).to_degrees()),
            last_pose: self.last_pose.clone(),
            coverage: self.coverage,
            warnings_total: self.warnings_total,
            rate_hz: self.det.map(|d| 1.0 / d.period_s),
            done: self.done,
            should_stop: self.done && self.cfg.auto_stop,
        }
    }

    /// Detector window and minimum interval, samples (once the rate is measured).
    pub fn detector_samples(&self) -> Option<(usize, usize)> {
        self.det.map(|d| (d.win, d.interval_n))
    }

    /// Gravity directions of the counted poses (the initial period first), when known.
    pub fn gravity_directions(&self) -> Vec<Vector3<f64>> {
        match self.dirs {
            Directions::Unknown => Vec::new(),
            Directions::Known { .. } => self
                .means
                .iter()
                .filter_map(|m| self.direction(m))
                .collect(),
        }
    }

    // -----------------------------------------------------------------------------------------

    fn start_detector(&mut self) {
        let probe = std::mem::take(&mut self.probe);
        let steps = probe.windows(2).map(|w| w[1].t_s - w[0].t_s);
        let mut dts: Vec<f64> = steps.filter(|d| *d > 0.0 && d.is_finite()).collect();
        let period_s = if dts.is_empty() {
            0.01
        } else {
            let mid = dts.len() / 2;
            *dts.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1
        };
        let derived = self.cfg.detector_options().derive(period_s);
        let det = Detector {
            period_s,
            win: derived.win_n_samples,
            interval_n: derived.interval_n_samples,
        };
        self.det = Some(det);
        self.var = Some(SlidingVariance::new(det.win));
        self.ring = VecDeque::with_capacity(det.win + 1);
        for s in &probe {
            self.step(s);
        }
    }

    fn update_warmup(&mut self, t: f64) {
        self.t_last = t;
        if self.phase == Phase::Warmup {
            let t0 = self.t_first.unwrap_or(t);
            if t - t0 >= self.cfg.warmup_s {
                self.phase = Phase::InitialStill;
                self.events.push_back(Event::InitialStarted {
                    t_init_s: self.cfg.t_init_s,
                });
            }
        }
    }

    /// Time of the centre of the newest full window.
    fn centre_t(&self) -> Option<f64> {
        let det = self.det?;
        (self.ring.len() == det.win).then(|| self.ring[det.win / 2].t_s)
    }

    fn step(&mut self, s: &Sample) {
        let Some(det) = self.det else { return };
        let dt = s.t_s - self.t_last;
        let had_prev = self.n > 0;
        if had_prev && dt > GAP_PERIODS * det.period_s {
            match self.phase {
                Phase::InitialStill => self.initial_gap(dt, det),
                Phase::Poses => self.hold_gap(dt, det),
                Phase::Warmup | Phase::Done => {}
            }
        }
        self.n += 1;
        self.update_warmup(s.t_s);
        if self.ring.len() == det.win {
            self.ring.pop_front();
        }
        self.ring.push_back(*s);
        let var = self.var.as_mut().and_then(|v| v.push(s.acc_raw));
        match self.phase {
            Phase::Warmup => {
                if let Some(v) = var {
                    self.lower_floor(v, &s.acc_raw);
                }
            }
            Phase::InitialStill => {
                if let Some(v) = var {
                    self.lower_floor(v, &s.acc_raw);
                    self.initial_step(v, s, det);
                }
            }
            Phase::Poses | Phase::Done => {
                self.integrate(s, if had_prev { dt } else { 0.0 }, det);
                if let Some(v) = var {
                    self.pose_step(v, s, det);
                }
            }
        }
    }

    fn lower_floor(&mut self, v: f64, acc: &Vector3<f64>) {
        // The calibrator's floor for noise-free data: far below any real noise.
        let tiny = (1e-9 * acc.norm()).powi(2).max(f64::MIN_POSITIVE);
        self.floor = self.floor.min(v.max(tiny));
    }

    fn quiet(&self, v: f64) -> bool {
        let mut ok = v < INITIAL_QUIET_FACTOR * self.floor;
        if let Some(scale) = self.cfg.acc_scale {
            ok &= v.sqrt() * scale <= MAX_QUIET_STD_MPS2;
        }
        ok
    }

    fn initial_step(&mut self, v: f64, s: &Sample, det: Detector) {
        let quiet = self.quiet(v);
        let floor_limit = INITIAL_QUIET_FACTOR * self.floor;
        match self.init_run.take() {
            Some(mut run) if quiet && run.max_var < floor_limit => {
                run.max_var = run.max_var.max(v);
                run.acc.add(&s.acc_raw);
                run.gyr.add(&s.gyr_raw);
                self.init_run = Some(run);
            }
            Some(run) => {
                // Moved, or the floor fell below what the run accepted: start again.
                self.initial_restarts += 1;
                let centre_t = self.centre_t().unwrap_or(s.t_s);
                let still_for_s = (centre_t - run.centre_t).max(0.0);
                if still_for_s >= RESTART_REPORT_S {
                    self.events.push_back(Event::InitialRestarted {
                        still_for_s,
                        t_init_s: self.cfg.t_init_s,
                    });
                }
                if quiet {
                    self.begin_init_run(v);
                }
            }
            None if quiet => self.begin_init_run(v),
            None => {}
        }
        self.still_now = Some(quiet);
        let Some(run) = self.init_run else { return };
        if self.initial_left(&run, det) <= 0.0 {
            self.complete_initial(run, s.t_s, det);
        }
    }

    /// The detector's window starts again with the next sample: no window spans a gap.
    fn restart_window(&mut self, det: Detector) {
        self.ring.clear();
        self.var = Some(SlidingVariance::new(det.win));
        self.still_now = None;
    }

    /// A gap in the initial still period: the run so far ends, and the detector's window starts
    /// again after the gap, so that no still stretch (and no gyroscope bias) spans it.
    fn initial_gap(&mut self, gap_s: f64, det: Detector) {
        self.restart_window(det);
        if let Some(run) = self.init_run.take() {
            self.initial_restarts += 1;
            self.events.push_back(Event::InitialGap {
                gap_s,
                still_for_s: (self.t_last - run.start_t).max(0.0),
                t_init_s: self.cfg.t_init_s,
            });
        }
    }

    /// A gap during the poses: the detector's window starts again after it, and a hold not yet
    /// captured ends (its time so far is not known to be still). A captured pose's hold is kept
    /// as it is: the IMU after the gap is at that pose or has turned, which the next hold and the
    /// rotation (marked as crossing a gap by `integrate`) tell.
    fn hold_gap(&mut self, gap_s: f64, det: Detector) {
        self.restart_window(det);
        if let Some(h) = self.hold.filter(|h| !h.consumed) {
            self.hold = None;
            let held_s = (self.t_last - h.start_t + det.period_s).max(0.0);
            if held_s >= INTERRUPT_REPORT_S {
                self.events.push_back(Event::HoldGap {
                    gap_s,
                    held_s,
                    need_s: self.hold_need_s(det),
                    pose: self.poses + 1,
                });
            }
        }
    }

    /// Seconds the initial run still needs (half a period of slack for timestamp rounding).
    fn initial_left(&self, run: &InitRun, det: Detector) -> f64 {
        let done_s = if run.at_start {
            self.t_last - run.start_t + det.period_s
        } else {
            self.centre_t().unwrap_or(run.centre_t) - run.centre_t
        };
        self.cfg.t_init_s - 0.5 * det.period_s - done_s
    }

    fn begin_init_run(&mut self, v: f64) {
        let Some(det) = self.det else { return };
        let Some(first) = self.ring.front() else {
            return;
        };
        let mut acc = Moments::new(first.acc_raw);
        let mut gyr = Moments::new(first.gyr_raw);
        for r in &self.ring {
            acc.add(&r.acc_raw);
            gyr.add(&r.gyr_raw);
        }
        self.init_run = Some(InitRun {
            centre_t: self.ring[det.win / 2].t_s,
            start_t: first.t_s,
            at_start: self.t_first == Some(first.t_s),
            max_var: v,
            acc,
            gyr,
        });
    }

    fn complete_initial(&mut self, run: InitRun, t_s: f64, det: Detector) {
        let acc_mean = run.acc.mean();
        let s0 = run.acc.variance().norm();
        // The calibrator's floor on the threshold (noise-free data).
        let base = s0
            .max((1e-9 * acc_mean.norm()).powi(2))
            .max(f64::MIN_POSITIVE);
        self.initial = Some(Initial {
            threshold: DETECTOR_MULTIPLIER * base,
            gyr_bias: run.gyr.mean(),
        });
        self.init_run = None;
        self.phase = Phase::Poses;
        self.q = rotation::IDENTITY;
        self.w_prev = None;
        self.rotation_gap_s = None;
        self.rotation_clipped = 0;
        self.means.push(acc_mean);
        self.dirs = self.initial_directions(&acc_mean);
        self.update_directions();
        // The initial period's samples are still: they form the first (consumed) hold, so the
        // first pose needs a rotation.
        self.hold = Some(HoldRun {
            start_t: t_s,
            len: det.interval_n,
            acc: Moments::new(acc_mean),
            consumed: true,
        });
        let noise = s0.sqrt();
        self.events.push_back(Event::InitialDone {
            t_s,
            acc_noise_counts: noise,
            acc_noise_mps2: self.cfg.acc_scale.map(|k| k * noise),
            rate_hz: 1.0 / det.period_s,
        });
    }

    /// Directions before any fit: from the offset guess, or zero offset when the scale guess
    /// says the readings are signed counts (the initial mean then has about the norm of 1 g).
    fn initial_directions(&self, m0: &Vector3<f64>) -> Directions {
        let scale = self.cfg.acc_scale.unwrap_or(1.0);
        if let Some(o) = self.cfg.acc_offset_counts {
            return Directions::Known {
                offset: Vector3::repeat(o),
                scale: Vector3::repeat(scale),
            };
        }
        match self.cfg.acc_scale {
            Some(k) if ((m0.norm() * k) / self.cfg.g_mag - 1.0).abs() < 0.2 => Directions::Known {
                offset: Vector3::zeros(),
                scale: Vector3::repeat(k),
            },
            _ => Directions::Unknown,
        }
    }

    fn direction(&self, mean: &Vector3<f64>) -> Option<Vector3<f64>> {
        match self.dirs {
            Directions::Unknown => None,
            Directions::Known { offset, scale } => {
                let d = (mean - offset).component_mul(&scale);
                let n = d.norm();
                (n > 0.0 && n.is_finite()).then(|| d / n)
            }
        }
    }

    /// Try the ellipsoid fit and recompute the coverage.
    fn update_directions(&mut self) {
        if self.means.len() >= ELLIPSOID_MIN_POSES {
            if let Some(p) = ellipsoid_start(&self.means, self.cfg.g_mag) {
                let ratio = p.scale.max() / p.scale.min();
                let norms_ok = self.means.iter().all(|m| {
                    let n = (m - p.bias).component_mul(&p.scale).norm();
                    (n / self.cfg.g_mag - 1.0).abs() < 0.05
                });
                let scale_ok = self
                    .cfg
                    .acc_scale
                    .is_none_or(|k| p.scale.iter().all(|s| (s / k - 1.0).abs() < 0.3));
                if ratio <= crate::calib::quality::MAX_SCALE_RATIO && norms_ok && scale_ok {
                    self.dirs = Directions::Known {
                        offset: p.bias,
                        scale: p.scale,
                    };
                    self.dirs_fitted = true;
                }
            }
        }
        let dirs = self.gravity_directions();
        self.coverage = (!dirs.is_empty()).then(|| coverage(&dirs));
    }

    fn integrate(&mut self, s: &Sample, dt: f64, det: Detector) {
        let Some(initial) = self.initial else { return };
        if dt > GAP_PERIODS * det.period_s {
            self.rotation_gap_s = Some(self.rotation_gap_s.unwrap_or(0.0).max(dt));
        }
        // Far from the still reading too: unsigned counts are centred at 32768, where 32767 is
        // a rate of one count.
        let clipped = s
            .gyr_raw
            .iter()
            .zip(initial.gyr_bias.iter())
            .any(|(v, b)| at_full_scale(*v) && (v - b).abs() > FULL_SCALE_FROM_BIAS);
        if clipped {
            self.rotation_clipped += 1;
        }
        let Some(scale) = self.cfg.gyr_scale else {
            return;
        };
        let w = (s.gyr_raw - initial.gyr_bias) * scale;
        if let Some(w0) = self.w_prev {
            if dt > 0.0 && dt <= GAP_PERIODS * det.period_s {
                self.q = rotation::rk4_step(&self.q, &w0, &w, dt);
            }
        }
        self.w_prev = Some(w);
    }

    /// Seconds the current hold still needs, or `None` when not holding.
    fn hold_left(&self) -> Option<f64> {
        let det = self.det?;
        let h = self.hold?;
        if h.consumed {
            return None;
        }
        let held = self.t_last - h.start_t + det.period_s;
        let detector_left = (det.interval_n.saturating_sub(h.len)) as f64 * det.period_s;
        Some((self.cfg.t_wait_s - held).max(detector_left).max(0.0))
    }

    /// The hold a pose needs at this rate, s.
    fn hold_need_s(&self, det: Detector) -> f64 {
        self.cfg
            .t_wait_s
            .max((det.win + det.interval_n - 1) as f64 * det.period_s)
    }

    fn pose_step(&mut self, v: f64, s: &Sample, det: Detector) {
        let Some(initial) = self.initial else { return };
        let still = v < initial.threshold;
        self.still_now = Some(still);
        if !still {
            if let Some(h) = self.hold.take() {
                let held_s = s.t_s - h.start_t;
                if !h.consumed && held_s >= INTERRUPT_REPORT_S {
                    self.events.push_back(Event::HoldInterrupted {
                        held_s,
                        need_s: self.hold_need_s(det),
                        pose: self.poses + 1,
                    });
                }
            }
            return;
        }
        match self.hold.as_mut() {
            Some(h) => {
                h.len += 1;
                h.acc.add(&s.acc_raw);
            }
            None => {
                let Some(first) = self.ring.front() else {
                    return;
                };
                let mut acc = Moments::new(first.acc_raw);
                for r in &self.ring {
                    acc.add(&r.acc_raw);
                }
                self.hold = Some(HoldRun {
                    start_t: first.t_s,
                    len: 1,
                    acc,
                    consumed: false,
                });
            }
        }
        let Some(h) = self.hold else { return };
        let held = s.t_s - h.start_t + det.period_s;
        // Half a period of slack for timestamp rounding.
        if !h.consumed && h.len >= det.interval_n && held >= self.cfg.t_wait_s - 0.5 * det.period_s
        {
            self.capture(h, s.t_s, held);
        }
    }

    fn capture(&mut self, h: HoldRun, t_s: f64, held: f64) {
        if let Some(hh) = self.hold.as_mut() {
            hh.consumed = true;
        }
        let mean = h.acc.mean();
        let dir = self.direction(&mean);
        let prev_dir = self.means.last().and_then(|m| self.direction(m));
        let gyro = self
            .cfg
            .gyr_scale
            .map(|_| rotation::angle(&self.q).to_degrees());
        let gravity = match (dir, prev_dir) {
            (Some(a), Some(b)) => Some(a.angle(&b).to_degrees()),
            _ => None,
        };
        // A bump: the hold is at the previous pose's orientation.
        let same = match (gravity, gyro) {
            (Some(g), Some(w)) => g < SAME_POSE_DEG && w < SAME_POSE_DEG,
            (Some(g), None) => g < SAME_POSE_DEG,
            (None, Some(w)) => w < SAME_POSE_DEG,
            (None, None) => false,
        };
        if same && self.rotation_gap_s.is_none() {
            self.events.push_back(Event::SameOrientation {
                pose: self.poses,
                deg: gravity.or(gyro).unwrap_or(0.0),
            });
            return;
        }
        let rotation = match (gyro, gravity) {
            (Some(deg), _) if self.rotation_gap_s.is_none() => Some(Rotation {
                deg,
                source: AngleSource::Gyroscope,
            }),
            (_, Some(deg)) => Some(Rotation {
                deg,
                source: AngleSource::Gravity,
            }),
            _ => None,
        };
        let turn_body = match self.cfg.gyr_scale {
            Some(_) if self.rotation_gap_s.is_none() => Some(rotation_vector(&self.q)),
            _ => None,
        };
        let mut warnings = Vec::new();
        if let Some(gap_s) = self.rotation_gap_s {
            warnings.push(Warning::GapInRotation { gap_s });
        }
        if self.rotation_clipped > 0 {
            warnings.push(Warning::ClippedRotation {
                samples: self.rotation_clipped,
            });
        }
        if let Some(d) = dir {
            let closest = self
                .means
                .iter()
                .enumerate()
                .filter_map(|(k, m)| self.direction(m).map(|u| (k, u.angle(&d).to_degrees())))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((pose, deg)) = closest.filter(|c| c.1 < REPEAT_DEG) {
                warnings.push(Warning::RepeatedOrientation { pose, deg });
            }
        }
        self.poses += 1;
        self.means.push(mean);
        self.update_directions();
        let coverage_good = self.coverage.is_some_and(|c| c.is_good());
        let done_now = !self.done && self.poses >= self.cfg.done_poses() && coverage_good;
        if done_now {
            self.done = true;
            self.phase = Phase::Done;
        }
        self.warnings_total += warnings.len();
        let pose = Pose {
            number: self.poses,
            target: self.cfg.target_poses,
            t_s,
            hold_s: held,
            gravity_dir: self.direction(&mean),
            rotation,
            turn_body,
            warnings,
            done: done_now,
        };
        self.last_pose = Some(pose.clone());
        self.q = rotation::IDENTITY;
        self.rotation_gap_s = None;
        self.rotation_clipped = 0;
        self.events.push_back(Event::PoseCaptured(pose));
    }
}

/// Rotation vector (axis times angle, radians, angle in `[0, pi]`) of a unit quaternion. The
/// tracker's `q` maps the body at the current instant to the body at the last pose, so its axis
/// is the turn's axis in the body frame (the same in both: the axis is fixed by the rotation).
fn rotation_vector(q: &Quat) -> Vector3<f64> {
    let v = Vector3::new(q[1], q[2], q[3]);
    let n = v.norm();
    if !(n > 0.0 && n.is_finite()) {
        return Vector3::zeros();
    }
    // q and -q are the same rotation: take the half with w >= 0 so the angle is at most pi.
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    v * (sign * rotation::angle(q) / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{self, SensorSpec, SessionKind};
    use nalgebra::{Unit, UnitQuaternion};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    /// A hand-made session: an IMU with 8192 counts per g (signed), 32.8 counts per deg/s,
    /// 200 Hz, white noise of 40 counts on the accelerometer and 2 counts on the gyroscope.
    struct Script {
        rng: ChaCha8Rng,
        t: f64,
        /// Body to world.
        q: UnitQuaternion<f64>,
        out: Vec<Sample>,
        acc_noise: Normal<f64>,
        gyr_noise: Normal<f64>,
    }

    const RATE: f64 = 200.0;
    const ACC_CPG: f64 = 8192.0;
    const GYR_CPR: f64 = 32.8 * 180.0 / std::f64::consts::PI;
    const GYR_BIAS: [f64; 3] = [12.0, -7.0, 3.0];

    impl Script {
        fn new(seed: u64) -> Self {
            Self {
                rng: ChaCha8Rng::seed_from_u64(seed),
                t: 0.0,
                q: UnitQuaternion::identity(),
                out: Vec::new(),
                acc_noise: Normal::new(0.0, 40.0).unwrap(),
                gyr_noise: Normal::new(0.0, 2.0).unwrap(),
            }
        }

        fn sample(&mut self, w_body: Vector3<f64>) {
            let g_body = self.q.inverse() * Vector3::new(0.0, 0.0, 1.0);
            let n = |d: &Normal<f64>, r: &mut ChaCha8Rng| d.sample(r);
            let acc = g_body * ACC_CPG
                + Vector3::new(
                    n(&self.acc_noise, &mut self.rng),
                    n(&self.acc_noise, &mut self.rng),
                    n(&self.acc_noise, &mut self.rng),
                );
            // Clipped at the int16 range as a real part's readings are.
            let gyr = (w_body * GYR_CPR
                + Vector3::from(GYR_BIAS)
                + Vector3::new(
                    n(&self.gyr_noise, &mut self.rng),
                    n(&self.gyr_noise, &mut self.rng),
                    n(&self.gyr_noise, &mut self.rng),
                ))
            .map(|v| v.clamp(-32768.0, 32767.0));
            self.out.push(Sample {
                t_s: self.t,
                acc_raw: acc,
                gyr_raw: gyr,
            });
            self.t += 1.0 / RATE;
        }

        /// No sample for `dur_s` (an unplug): the clock jumps on.
        fn gap(&mut self, dur_s: f64) -> &mut Self {
            self.t += dur_s;
            self
        }

        fn still(&mut self, dur_s: f64) -> &mut Self {
            for _ in 0..(dur_s * RATE).round() as usize {
                self.sample(Vector3::zeros());
            }
            self
        }

        /// Rotate by `deg` about the body axis `axis` in `dur_s`, with a smooth (sin^2) rate.
        fn rotate(&mut self, axis: Vector3<f64>, deg: f64, dur_s: f64) -> &mut Self {
            let axis = Unit::new_normalize(axis);
            let n = (dur_s * RATE).round() as usize;
            let total = deg.to_radians();
            for k in 0..n {
                let tau = (k as f64 + 0.5) / n as f64;
                let rate = total / dur_s * 2.0 * (std::f64::consts::PI * tau).sin().powi(2);
                let w = axis.into_inner() * rate;
                self.sample(w);
                self.q *= UnitQuaternion::from_scaled_axis(w / RATE);
            }
            self
        }
    }

    fn config() -> SessionConfig {
        SessionConfig {
            t_init_s: 10.0,
            acc_scale: Some(9.80665 / ACC_CPG),
            gyr_scale: Some(1.0 / GYR_CPR),
            ..SessionConfig::default()
        }
    }

    fn run(cfg: SessionConfig, samples: &[Sample]) -> (Session, Vec<Event>) {
        let mut s = Session::new(cfg);
        let mut events = Vec::new();
        for x in samples {
            events.extend(s.push(x));
            while let Some(e) = s.poll_event() {
                events.push(e);
            }
        }
        (s, events)
    }

    fn poses(events: &[Event]) -> Vec<&Pose> {
        events
            .iter()
            .filter_map(|e| match e {
                Event::PoseCaptured(p) => Some(p),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_simulated_40_pose_session_is_tracked_to_40_poses_and_done() {
        for seed in [1, 2] {
            let out = sim::simulate(
                &sim::SessionConfig::calibration(200.0, seed),
                &SensorSpec::mpu9250_like(),
                SessionKind::Calibration,
            )
            .expect("simulate");
            let spec = SensorSpec::mpu9250_like();
            let cfg = SessionConfig {
                target_poses: 38,
                extra_poses: 2,
                acc_scale: Some(1.0 / spec.acc.counts_per_unit),
                gyr_scale: Some(1.0 / spec.gyr.counts_per_unit),
                auto_stop: true,
                ..SessionConfig::default()
            };
            let rec = &out.recording;
            let samples: Vec<Sample> = (0..rec.len()).map(|i| rec.get(i)).collect();
            let (s, events) = run(cfg, &samples);
            let p = poses(&events);
            assert!(
                (39..=41).contains(&p.len()),
                "seed {seed}: {} poses",
                p.len()
            );
            let st = s.status();
            assert!(st.done && st.should_stop, "seed {seed}: {st:?}");
            assert_eq!(st.phase, Phase::Done);
            assert_eq!(st.summary(), format!("done: {} poses", p.len()));
            // The simulated rotations are 60..85 deg: the gyroscope angles agree to a few
            // degrees (scale and misalignment errors of the unit, about 1.5 %).
            for pose in &p {
                let r = pose.rotation.expect("rotation");
                assert_eq!(r.source, AngleSource::Gyroscope);
                assert!(
                    (55.0..=90.0).contains(&r.deg),
                    "pose {}: {r:?}",
                    pose.number
                );
                assert!(pose
                    .warnings
                    .iter()
                    .all(|w| matches!(w, Warning::RepeatedOrientation { .. })));
            }
            assert!(st.coverage.expect("coverage").is_good());
            assert_eq!(s.detector_samples(), Some((201, 200)));
        }
    }

    #[test]
    fn unsigned_counts_without_guesses_get_directions_from_the_ellipsoid() {
        let out = sim::simulate(
            &sim::SessionConfig::calibration(100.0, 5),
            &SensorSpec::xsens_like(),
            SessionKind::Calibration,
        )
        .expect("simulate");
        let rec = &out.recording;
        let samples: Vec<Sample> = (0..rec.len()).map(|i| rec.get(i)).collect();
        let mut s = Session::new(SessionConfig::default());
        let mut first_coverage_at = None;
        let mut n = 0;
        for x in &samples {
            if let Some(Event::PoseCaptured(p)) = s.push(x) {
                n = p.number;
                if first_coverage_at.is_none() && s.status().coverage.is_some() {
                    first_coverage_at = Some(p.number);
                }
                // Without a gyroscope scale or directions there is no angle before the fit.
                if p.number < ELLIPSOID_MIN_POSES - 1 {
                    assert!(p.rotation.is_none());
                    assert!(p.warnings.is_empty());
                }
            }
        }
        assert!((39..=41).contains(&n), "{n} poses");
        // The ellipsoid is tried from nine means (the initial one and eight poses) and adopted
        // once it fits them.
        let first = first_coverage_at.expect("directions from the ellipsoid");
        assert!((ELLIPSOID_MIN_POSES - 1..=15).contains(&first), "{first}");
        let st = s.status();
        assert!(st.coverage.expect("coverage").is_good());
        let r = st.last_pose.expect("pose").rotation.expect("angle");
        assert_eq!(r.source, AngleSource::Gravity);
    }

    #[test]
    fn moving_during_the_initial_period_restarts_it() {
        let mut sc = Script::new(1);
        sc.still(4.0)
            .rotate(Vector3::x(), 30.0, 1.0)
            .still(6.0)
            .rotate(Vector3::y(), 20.0, 1.0)
            .still(12.0);
        let (s, events) = run(config(), &sc.out);
        let restarts: Vec<_> = events
            .iter()
            .filter(|e| matches!(e, Event::InitialRestarted { .. }))
            .collect();
        assert_eq!(restarts.len(), 2, "{events:?}");
        assert!(restarts[0].to_string().starts_with("moved after 3."));
        let done_at = events
            .iter()
            .find_map(|e| match e {
                Event::InitialDone { t_s, .. } => Some(*t_s),
                _ => None,
            })
            .expect("initial done");
        // The last still stretch starts at 12 s: 10 s of window centres need 11 s of samples.
        assert!((22.5..23.5).contains(&done_at), "{done_at}");
        assert!(s.status().initial_restarts >= 2);
        assert_eq!(s.status().phase, Phase::Poses);
    }

    /// An unplug in the initial still period (the finding of a real systemd: 11 s still, a 45 s
    /// gap, and the period was "done" right after the replug): the period starts again after
    /// the gap, and its bias comes from samples after it only.
    #[test]
    fn a_gap_in_the_initial_period_restarts_it() {
        let mut sc = Script::new(7);
        sc.still(6.0).gap(45.0).still(12.0);
        let (s, events) = run(config(), &sc.out);
        let gaps: Vec<_> = events
            .iter()
            .filter(|e| matches!(e, Event::InitialGap { .. }))
            .collect();
        assert_eq!(gaps.len(), 1, "{events:?}");
        let line = gaps[0].to_string();
        assert!(
            line.starts_with(
                "no samples for 45.0 s after 6.0 s of stillness: initial still period restarted"
            ),
            "{line}"
        );
        let done_at = events
            .iter()
            .find_map(|e| match e {
                Event::InitialDone { t_s, .. } => Some(*t_s),
                _ => None,
            })
            .expect("initial done after the gap");
        // Samples resume at 51 s; 10 s of window centres need 11 s of samples after that.
        assert!((61.5..62.5).contains(&done_at), "{done_at}");
        assert!(s.status().initial_restarts >= 1);

        // A gap shorter than the rule (a few periods) is no gap: the period goes on.
        let mut sc = Script::new(8);
        sc.still(6.0).gap(GAP_PERIODS * 0.5 / RATE).still(5.0);
        let (_, events) = run(config(), &sc.out);
        assert!(
            !events.iter().any(|e| matches!(e, Event::InitialGap { .. })),
            "{events:?}"
        );
        assert!(
            events
                .iter()
                .any(|e| matches!(e, Event::InitialDone { .. })),
            "{events:?}"
        );
    }

    /// A gap in a hold ends it: the time before the gap does not count, the pose is captured
    /// only after a full hold after it.
    #[test]
    fn a_gap_in_a_hold_ends_it() {
        let mut sc = Script::new(9);
        sc.still(12.0)
            .rotate(Vector3::x(), 60.0, 1.0)
            .still(1.5)
            .gap(5.0)
            .still(2.5);
        let (_, events) = run(config(), &sc.out);
        let gaps: Vec<String> = events
            .iter()
            .filter(|e| matches!(e, Event::HoldGap { .. }))
            .map(ToString::to_string)
            .collect();
        assert_eq!(gaps.len(), 1, "{events:?}");
        assert!(
            gaps[0].starts_with("pose 1: no samples for 5.0 s after 1."),
            "{}",
            gaps[0]
        );
        // 2.5 s after the gap is less than the 3 s hold: not captured yet.
        assert!(poses(&events).is_empty(), "{events:?}");
        sc.still(2.0);
        let (_, events) = run(config(), &sc.out);
        let p = poses(&events);
        assert_eq!(p.len(), 1, "{events:?}");
        // Captured a full hold after the gap (samples resume at 19.5 s).
        assert!(p[0].t_s > 19.5 + 3.0 - 0.1, "{}", p[0].t_s);
    }

    #[test]
    fn the_initial_countdown_and_its_restart_show_in_the_status() {
        let mut sc = Script::new(2);
        sc.still(9.0);
        let (s, _) = run(config(), &sc.out);
        let st = s.status();
        assert_eq!(st.phase, Phase::InitialStill);
        assert_eq!(st.still_now, Some(true));
        // Still from the first sample: 9 s of the 10 are done.
        assert_eq!(st.summary(), "initial still period: 1 s left");
        sc.rotate(Vector3::x(), 40.0, 0.5);
        let (s, _) = run(config(), &sc.out);
        let st = s.status();
        assert_eq!(st.still_now, Some(false));
        assert_eq!(st.seconds_left, None);
        assert_eq!(
            st.summary(),
            "initial still period: moving, hold still for 10 s"
        );
    }

    #[test]
    fn a_hold_shorter_than_needed_is_not_counted() {
        let mut sc = Script::new(3);
        sc.still(12.0)
            .rotate(Vector3::x(), 60.0, 1.0)
            // The slow ends of each rotation look still too (about 0.4 s in all).
            .still(1.2) // shorter than the detector needs (2 s)
            .rotate(Vector3::y(), 60.0, 1.0)
            .still(2.2) // long enough for the detector, shorter than t_wait (3 s)
            .rotate(Vector3::x(), -60.0, 1.0)
            .still(3.5);
        let (s, events) = run(config(), &sc.out);
        let p = poses(&events);
        assert_eq!(p.len(), 1, "{events:?}");
        let interrupted: Vec<_> = events
            .iter()
            .filter_map(|e| match e {
                Event::HoldInterrupted { held_s, .. } => Some(*held_s),
                _ => None,
            })
            .collect();
        assert_eq!(interrupted.len(), 2, "{events:?}");
        assert!(interrupted[0] < 2.0, "{interrupted:?}");
        assert!(
            interrupted[1] > 2.0 && interrupted[1] < 3.0,
            "{interrupted:?}"
        );
        // The pose rotated 60 (y), then -60 (x) plus the uncounted first 60 (x): the angle
        // since the last counted pose is that of the composed rotation.
        assert_eq!(s.status().poses, 1);
        assert_eq!(s.status().step, Step::Rotate);
    }

    #[test]
    fn turns_are_rotation_vectors_in_the_body_frame() {
        let mut sc = Script::new(11);
        sc.still(12.0)
            .rotate(Vector3::x(), 70.0, 1.0)
            .still(3.5)
            .rotate(Vector3::z(), -50.0, 1.0)
            .still(3.5);
        let (_, events) = run(config(), &sc.out);
        let p = poses(&events);
        assert_eq!(p.len(), 2);
        let t1 = p[0].turn_body.expect("turn");
        let t2 = p[1].turn_body.expect("turn");
        assert!(
            (t1 - Vector3::x() * 70f64.to_radians()).norm() < 0.01,
            "{t1}"
        );
        assert!(
            (t2 + Vector3::z() * 50f64.to_radians()).norm() < 0.01,
            "{t2}"
        );
    }

    #[test]
    fn turns_follow_the_simulated_rotations() {
        let spec = SensorSpec::mpu9250_like();
        let out = sim::simulate(
            &sim::SessionConfig::calibration(200.0, 3),
            &spec,
            SessionKind::Calibration,
        )
        .expect("simulate");
        let cfg = SessionConfig {
            acc_scale: Some(1.0 / spec.acc.counts_per_unit),
            gyr_scale: Some(1.0 / spec.gyr.counts_per_unit),
            ..SessionConfig::default()
        };
        let rec = &out.recording;
        let mut s = Session::new(cfg);
        // The truth of the body's turn between two capture instants, in the earlier body
        // frame: q_prev^-1 q_now (orientations are body to world).
        let mut prev: Option<usize> = None;
        let mut checked = 0;
        for i in 0..rec.len() {
            let mut evs: Vec<Event> = s.push(&rec.get(i)).into_iter().collect();
            evs.extend(std::iter::from_fn(|| s.poll_event()));
            for e in evs {
                match e {
                    Event::InitialDone { .. } => prev = Some(i),
                    Event::PoseCaptured(p) => {
                        let Some(j) = prev else { continue };
                        let q = out.true_orientation[j].inverse() * out.true_orientation[i];
                        let truth = q.scaled_axis();
                        let t = p.turn_body.expect("turn");
                        let axis_deg = t.angle(&truth).to_degrees();
                        // The unit's scale and misalignment errors are about 1.5 %.
                        assert!(axis_deg < 2.0, "pose {}: {t} vs {truth}", p.number);
                        assert!(
                            (t.norm() / truth.norm() - 1.0).abs() < 0.03,
                            "pose {}: {t} vs {truth}",
                            p.number
                        );
                        checked += 1;
                        prev = Some(i);
                    }
                    _ => {}
                }
            }
        }
        assert!(checked >= 38, "{checked} poses");
    }

    #[test]
    fn a_turn_of_180_degrees_does_not_warn_but_a_clipped_one_does() {
        let mut sc = Script::new(4);
        sc.still(12.0)
            .rotate(Vector3::x(), 175.0, 1.5)
            .still(3.5)
            // 100 deg in 0.15 s peaks at 1333 deg/s: beyond the +-1000 deg/s of 32.8 counts
            // per deg/s, so the script clips it at 32767 counts.
            .rotate(Vector3::y(), 100.0, 0.15)
            .still(3.5);
        let (_, events) = run(config(), &sc.out);
        let p = poses(&events);
        assert_eq!(p.len(), 2);
        let r = p[0].rotation.expect("rotation");
        assert!((r.deg - 175.0).abs() < 2.0, "{r:?}");
        assert!(p[0].warnings.is_empty(), "{:?}", p[0].warnings);
        let clipped = sc
            .out
            .iter()
            .filter(|s| s.gyr_raw.iter().any(|v| v.abs() >= 32767.0))
            .count();
        assert!(clipped >= 5, "{clipped}");
        assert_eq!(
            p[1].warnings[..],
            [Warning::ClippedRotation { samples: clipped }]
        );
        assert!(events.iter().any(|e| e.to_string().contains(&format!(
            "the gyroscope clipped during the rotation ({clipped} samples at full scale)"
        ))));
    }

    #[test]
    fn a_repeated_orientation_warns() {
        let mut sc = Script::new(5);
        sc.still(12.0)
            .rotate(Vector3::x(), 70.0, 1.0)
            .still(3.5)
            .rotate(Vector3::y(), 70.0, 1.0)
            .still(3.5)
            // Back to pose 1.
            .rotate(Vector3::y(), -70.0, 1.0)
            .still(3.5)
            // Back to the initial orientation.
            .rotate(Vector3::x(), -70.0, 1.0)
            .still(3.5);
        let (_, events) = run(config(), &sc.out);
        let p = poses(&events);
        assert_eq!(p.len(), 4);
        assert!(p[0].warnings.is_empty() && p[1].warnings.is_empty());
        assert!(
            matches!(
                p[2].warnings[..],
                [Warning::RepeatedOrientation { pose: 1, .. }]
            ),
            "{:?}",
            p[2].warnings
        );
        assert!(
            matches!(
                p[3].warnings[..],
                [Warning::RepeatedOrientation { pose: 0, .. }]
            ),
            "{:?}",
            p[3].warnings
        );
        assert!(events.iter().any(|e| e
            .to_string()
            .contains("same orientation as the initial still period")));
    }

    #[test]
    fn a_bump_during_a_hold_is_not_a_new_pose() {
        let mut sc = Script::new(6);
        sc.still(12.0)
            .rotate(Vector3::x(), 70.0, 1.0)
            .still(3.5)
            // A short knock: 4 deg there and back.
            .rotate(Vector3::z(), 4.0, 0.15)
            .rotate(Vector3::z(), -4.0, 0.15)
            .still(3.5);
        let (s, events) = run(config(), &sc.out);
        assert_eq!(poses(&events).len(), 1);
        assert!(events
            .iter()
            .any(|e| matches!(e, Event::SameOrientation { pose: 1, .. })));
        assert_eq!(s.status().poses, 1);
    }

    #[test]
    fn coverage_grows_with_the_poses() {
        let mut sc = Script::new(7);
        sc.still(12.0);
        // Gravity (in the body frame) from +z to one y direction, -z, the other y, then about
        // z through both x directions, and a diagonal.
        let moves = [
            (Vector3::x(), 85.0),
            (Vector3::x(), 85.0),
            (Vector3::x(), 85.0),
            (Vector3::z(), 85.0),
            (Vector3::z(), 85.0),
            (Vector3::z(), 85.0),
            (Vector3::new(1.0, 1.0, 0.0), 60.0),
        ];
        for (axis, deg) in moves {
            sc.rotate(axis, deg, 1.2).still(3.5);
        }
        let mut s = Session::new(SessionConfig {
            target_poses: 5,
            extra_poses: 1,
            ..config()
        });
        let mut history = Vec::new();
        for x in &sc.out {
            if let Some(Event::PoseCaptured(_)) = s.push(x) {
                history.push(s.status().coverage.expect("coverage"));
            }
        }
        assert_eq!(history.len(), 7);
        let axes: Vec<usize> = history.iter().map(|c| c.axes_visited()).collect();
        assert!(axes.windows(2).all(|w| w[1] >= w[0]), "{axes:?}");
        assert_eq!(axes.last(), Some(&6));
        assert!(history[0].eigenvalues[2] > 0.0);
        assert!(history.last().unwrap().eigenvalues[0] > history[1].eigenvalues[0]);
        let st = s.status();
        assert!(st.coverage.unwrap().is_good(), "{:?}", st.coverage);
        assert!(st.done);
        assert!(!st.should_stop, "auto_stop is off");
        assert_eq!(st.summary(), "done: 7 poses");
    }

    #[test]
    fn without_a_gyroscope_scale_the_angle_comes_from_gravity() {
        let mut sc = Script::new(8);
        sc.still(12.0).rotate(Vector3::x(), 70.0, 1.0).still(3.5);
        let cfg = SessionConfig {
            gyr_scale: None,
            ..config()
        };
        let (s, events) = run(cfg, &sc.out);
        let r = poses(&events)[0].rotation.expect("rotation");
        assert_eq!(r.source, AngleSource::Gravity);
        assert!((r.deg - 70.0).abs() < 2.0, "{r:?}");
        assert_eq!(r.to_string(), format!("~{:.0} deg (from gravity)", r.deg));
        assert_eq!(s.status().rotation_now_deg, None);
        assert_eq!(poses(&events)[0].turn_body, None);
    }

    #[test]
    fn a_gap_during_a_rotation_is_reported() {
        let mut sc = Script::new(9);
        sc.still(12.0).rotate(Vector3::x(), 70.0, 1.0);
        // 100 ms of samples lost at the end of the rotation.
        let cut = sc.out.len() - 20;
        sc.out.drain(cut..);
        sc.still(3.5);
        let (_, events) = run(config(), &sc.out);
        let p = poses(&events);
        assert_eq!(p.len(), 1);
        assert!(p[0]
            .warnings
            .iter()
            .any(|w| matches!(w, Warning::GapInRotation { .. })));
        assert_eq!(p[0].rotation.expect("angle").source, AngleSource::Gravity);
    }

    #[test]
    fn warmup_comes_first_and_the_statuses_read_as_documented() {
        let mut sc = Script::new(10);
        sc.still(2.0);
        let cfg = SessionConfig {
            warmup_s: 5.0,
            ..config()
        };
        let (s, events) = run(cfg.clone(), &sc.out);
        assert!(events.is_empty());
        let st = s.status();
        assert_eq!(st.phase, Phase::Warmup);
        assert_eq!(st.summary(), "warm-up: 4 s left");
        sc.still(30.0).rotate(Vector3::x(), 60.0, 1.0).still(1.3);
        let (s, events) = run(cfg, &sc.out);
        assert!(matches!(events[0], Event::InitialStarted { t_init_s } if t_init_s == 10.0));
        assert!(matches!(events[1], Event::InitialDone { .. }));
        let st = s.status();
        assert_eq!(st.step, Step::Hold);
        let left = st.seconds_left.expect("countdown");
        assert_eq!(st.summary(), format!("pose 1/40: hold {left:.1} s"));
        // 1.3 s into the hold (the detector needs 2 s, t_wait is 3 s); the slow end of the
        // rotation may already count as still.
        assert!((left - 1.7).abs() < 0.2, "{left}");
    }

    #[test]
    fn non_finite_samples_are_ignored() {
        let mut s = Session::new(config());
        s.push(&Sample {
            t_s: f64::NAN,
            acc_raw: Vector3::zeros(),
            gyr_raw: Vector3::zeros(),
        });
        assert_eq!(s.status().t_s, 0.0);
    }

    use proptest::prelude::*;

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config::with_cases(32))]

        #[test]
        fn any_stream_is_tracked_without_panicking(
            steps in proptest::collection::vec(
                (
                    prop_oneof![8 => 0.0f64..0.02, 1 => -1.0f64..0.0, 1 => 0.5f64..5.0],
                    prop_oneof![
                        4 => Just(0.0f64),
                        2 => -1e6f64..1e6,
                        1 => Just(f64::NAN),
                    ],
                    -1e6f64..1e6,
                ),
                0..3000,
            ),
            t_init in 0.1f64..3.0,
            warmup in 0.0f64..1.0,
            scales in any::<bool>(),
        ) {
            let cfg = SessionConfig {
                t_init_s: t_init,
                t_wait_s: 0.5,
                warmup_s: warmup,
                acc_scale: scales.then_some(1e-3),
                gyr_scale: scales.then_some(1e-3),
                ..SessionConfig::default()
            };
            let mut s = Session::new(cfg);
            let mut t = 0.0;
            for (dt, a, g) in steps {
                t += dt;
                let sample = Sample {
                    t_s: t,
                    acc_raw: Vector3::new(a, 0.5 * a, 1000.0),
                    gyr_raw: Vector3::new(g, -g, 0.0),
                };
                let _ = s.push(&sample);
                while s.poll_event().is_some() {}
                let st = s.status();
                prop_assert!(!st.summary().is_empty());
            }
        }
    }
}
