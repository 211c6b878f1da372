//! Guided against unguided calibration sessions on the simulator: how many poses a session
//! needs until the live figures ([`calib::live::assess`]) meet their targets, when a simulated
//! [`Person`] follows the pose guide ([`Planner`]) or turns at random as today's protocol
//! does, and how far the calibration at that stop is from the truth.
//!
//! The guided session is closed-loop, as on the recorder: the simulated samples go through the
//! real pose tracker ([`poses::Session`]); each captured pose's gravity direction and turn
//! ([`poses::Pose::gravity_dir`], [`poses::Pose::turn_body`]) feed the planner, whose
//! suggestion the person answers with the next move. The session grows move by move: the
//! whole trajectory is simulated again and only the new samples are fed (the prefix is
//! bit-identical, `sim::simulate_trajectory`). When a hold was not captured in its 3 s (the
//! tracker's hold starts when its window is still), the person holds on in steps of 0.5 s, as
//! a person would until the display says so, for at most 3 s more; then moves on.
//!
//! Invariants: deterministic for a seed; the unit is `sim::unit_of_seed(spec, seed)` in both
//! kinds of session, so guided and unguided calibrate the same IMU; the truth is used only to
//! score, except for the documented fallback of a pose whose gravity direction the tracker
//! does not know (counted in [`SessionResult::truth_fallbacks`]).

use nalgebra::Vector3;
use serde::Serialize;

use super::truth::{triad_errors, TriadErrors};
use crate::calib::live::{self, LiveFigures};
use crate::calib::{self, CalibOptions};
use crate::recorder::guide::{Planner, PlannerOptions};
use crate::recorder::poses::{self, coverage, Event};
use crate::recorder::target::{self, Targets, Verdict};
use crate::sample::Recording;
use crate::sim::trajectory::gravity_direction_body;
use crate::sim::{self, Move, Person, PersonSpec, SensorSpec, SessionKind, SimOutput, Trajectory};

/// Poses before the first live assessment (the figures are rarely determined before).
pub const FIRST_ASSESS: usize = 10;

/// Extra hold steps when a pose is not captured yet, seconds, and how many.
const HOLD_MORE_S: f64 = 0.5;
const HOLD_MORE_STEPS: usize = 6;
/// Sample rate of the sessions, Hz.
pub const RATE_HZ: f64 = 200.0;

/// What stopped a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Stop {
    /// The live figures met the targets.
    TargetsMet,
    /// `max_poses` or the end of the recording (unguided, 40 poses) came first.
    OutOfPoses,
    /// Only coverage was asked for ([`GuidedRun::coverage_only`]) and it is good.
    CoverageGood,
}

/// One session's figures at its stop.
#[derive(Debug, Clone, Serialize)]
pub struct SessionResult {
    pub seed: u64,
    /// Poses captured (the initial still period not counted).
    pub poses: usize,
    /// Session length at the stop, s.
    pub session_s: f64,
    pub stop: Stop,
    /// The live figures at the stop (largest scale sigma, ppm), when determined.
    pub acc_sigma_ppm: Option<f64>,
    pub gyr_sigma_ppm: Option<f64>,
    /// The same figures from the report of the calibration of the same samples.
    pub report_acc_sigma_ppm: Option<f64>,
    pub report_gyr_sigma_ppm: Option<f64>,
    /// The calibration at the stop against the truth (`None`: it failed, see `error`).
    pub acc: Option<TriadErrors>,
    pub gyr: Option<TriadErrors>,
    pub error: Option<String>,
    /// Poses when the tracker's coverage first was good.
    pub coverage_good_at: Option<usize>,
    /// Poses where the person followed the suggestion (guided only).
    pub followed: usize,
    /// Poses whose gravity direction came from the truth (the tracker had none).
    pub truth_fallbacks: usize,
}

impl SessionResult {
    fn new(seed: u64) -> Self {
        Self {
            seed,
            poses: 0,
            session_s: 0.0,
            stop: Stop::OutOfPoses,
            acc_sigma_ppm: None,
            gyr_sigma_ppm: None,
            report_acc_sigma_ppm: None,
            report_gyr_sigma_ppm: None,
            acc: None,
            gyr: None,
            error: None,
            coverage_good_at: None,
            followed: 0,
            truth_fallbacks: 0,
        }
    }

    /// Largest true scale error of the accelerometer and gyroscope, ppm (`NaN` when failed).
    pub fn scale_errors_ppm(&self) -> (f64, f64) {
        (
            self.acc.map_or(f64::NAN, |e| e.max_scale_ppm()),
            self.gyr.map_or(f64::NAN, |e| e.max_scale_ppm()),
        )
    }

    /// The truth within the targets' scale errors.
    pub fn truth_within(&self, t: &Targets) -> bool {
        let (a, g) = self.scale_errors_ppm();
        a <= t.acc_scale_ppm && g <= t.gyr_scale_ppm
    }

    fn score(&mut self, rec: &Recording, truth: &calib::model::Calibration, opts: &CalibOptions) {
        match calib::calibrate(rec, opts) {
            Ok(o) => {
                self.acc = Some(triad_errors(&o.calibration.acc, &truth.acc));
                self.gyr = Some(triad_errors(&o.calibration.gyr, &truth.gyr));
                let f = live::of_outcome(&o);
                let ppm = |s: &live::Figures| s.as_ref().ok().and_then(|s| s.scale_ppm);
                self.report_acc_sigma_ppm = ppm(&f.acc);
                self.report_gyr_sigma_ppm = ppm(&f.gyr);
            }
            Err(e) => self.error = Some(e.to_string()),
        }
    }
}

/// The live figures of a recording and its (acc, gyr) largest scale sigma, ppm.
fn sigmas(rec: &Recording, opts: &CalibOptions) -> (LiveFigures, (Option<f64>, Option<f64>)) {
    let f = live::assess(rec, opts);
    let ppm = |s: &live::Figures| s.as_ref().ok().and_then(|s| s.scale_ppm);
    let s = (ppm(&f.acc), ppm(&f.gyr));
    (f, s)
}

/// The recorder's stop rule (`recorder::target::decide`) at `poses`.
fn met(t: &Targets, poses: usize, coverage_good: bool, f: &LiveFigures) -> bool {
    target::decide(poses, coverage_good, Some((poses, f)), t) == Verdict::Met
}

/// How a guided session is run.
#[derive(Debug, Clone)]
pub struct GuidedRun {
    pub spec: SensorSpec,
    pub person: PersonSpec,
    pub planner: PlannerOptions,
    pub opts: CalibOptions,
    pub targets: Targets,
    /// Stop when the tracker's coverage is good, without assessing or calibrating (fast).
    pub coverage_only: bool,
}

impl Default for GuidedRun {
    fn default() -> Self {
        Self {
            spec: SensorSpec::mpu9250_like(),
            person: PersonSpec::default(),
            planner: PlannerOptions::default(),
            opts: CalibOptions::default(),
            targets: Targets {
                max_poses: 60,
                ..Targets::default()
            },
            coverage_only: false,
        }
    }
}

/// The tracker's settings: the calibrator's, with the spec's nominal scales as the guesses.
fn tracker_config(spec: &SensorSpec, opts: &CalibOptions) -> poses::SessionConfig {
    poses::SessionConfig {
        acc_scale: Some(1.0 / spec.acc.counts_per_unit),
        gyr_scale: Some(1.0 / spec.gyr.counts_per_unit),
        ..poses::SessionConfig::from_calib_options(opts)
    }
}

/// A guided session of `seed`; see the module docs.
pub fn run_guided(run: &GuidedRun, seed: u64) -> SessionResult {
    let mut res = SessionResult::new(seed);
    let unit = sim::unit_of_seed(&run.spec, seed);
    let mut cfg = sim::SessionConfig::calibration(RATE_HZ, seed);
    cfg.t_init_s = run.opts.init_interval_duration_s;
    cfg.t_end_s = 0.0;
    let mut person = Person::new(run.person.clone(), seed);
    let mut tracker = poses::Session::new(tracker_config(&run.spec, &run.opts));
    let mut planner = Planner::with_options(run.planner);
    let mut moves: Vec<Move> = Vec::new();
    let mut fed = 0usize;
    let mut out: Option<SimOutput> = None;
    let mut captured: Vec<Vector3<f64>> = Vec::new();
    let t = run.targets;
    loop {
        // Simulate the session so far and feed the new samples, holding on until the pose
        // (or the initial period) is captured.
        let mut got = false;
        for _ in 0..=HOLD_MORE_STEPS {
            let traj = match Trajectory::from_moves(&cfg, &moves) {
                Ok(t) => t,
                Err(e) => {
                    res.error = Some(e.to_string());
                    return res;
                }
            };
            let o = match sim::simulate_trajectory(&cfg, &run.spec, &unit, traj) {
                Ok(o) => o,
                Err(e) => {
                    res.error = Some(e.to_string());
                    return res;
                }
            };
            for i in fed..o.recording.len() {
                let first = tracker.push(&o.recording.get(i));
                let events: Vec<Event> = first
                    .into_iter()
                    .chain(std::iter::from_fn(|| tracker.poll_event()))
                    .collect();
                for e in events {
                    let truth_up = || gravity_direction_body(&o.true_orientation[i]);
                    match e {
                        Event::InitialDone { .. } => {
                            let up = tracker.gravity_directions().first().copied();
                            let up = up.unwrap_or_else(|| {
                                res.truth_fallbacks += 1;
                                truth_up()
                            });
                            planner.add_pose(up, None);
                            captured.push(up);
                            got = true;
                        }
                        Event::PoseCaptured(p) => {
                            let up = p.gravity_dir.unwrap_or_else(|| {
                                res.truth_fallbacks += 1;
                                truth_up()
                            });
                            planner.add_pose(up, p.turn_body);
                            captured.push(up);
                            res.poses = p.number;
                            got = true;
                        }
                        _ => {}
                    }
                }
            }
            fed = o.recording.len();
            res.session_s = o.recording.t_s.last().copied().unwrap_or(0.0);
            out = Some(o);
            if got {
                break;
            }
            match moves.last_mut() {
                Some(m) => m.hold_s += HOLD_MORE_S,
                None => cfg.t_init_s += HOLD_MORE_S,
            }
        }
        let Some(o) = out.as_ref() else {
            return res;
        };
        if res.coverage_good_at.is_none() && coverage(&captured).is_good() {
            res.coverage_good_at = Some(res.poses);
            if run.coverage_only {
                res.stop = Stop::CoverageGood;
                return res;
            }
        }
        if got && !run.coverage_only && res.poses >= FIRST_ASSESS {
            let (f, s) = sigmas(&o.recording, &run.opts);
            (res.acc_sigma_ppm, res.gyr_sigma_ppm) = s;
            if met(&t, res.poses, coverage(&captured).is_good(), &f) {
                res.stop = Stop::TargetsMet;
                break;
            }
        }
        if res.poses >= t.max_poses || moves.len() >= 2 * t.max_poses {
            break;
        }
        let request = planner.suggest().map(|s| (s.axis.unit(), s.angle_deg));
        let (m, followed) = person.respond(request);
        res.followed += usize::from(followed);
        moves.push(m);
    }
    if let Some(o) = out.as_ref() {
        if !run.coverage_only {
            res.score(&o.recording, &o.truth, &run.opts);
        }
    }
    res
}

/// Today's random-pose protocol (`sim::SessionConfig::calibration`, 40 poses) of `seed`: the
/// stop by the same rule (the recording cut after each hold and assessed), and the whole
/// session. With `coverage_only`, only the pose count at good coverage is filled in (of both).
pub fn run_unguided(run: &GuidedRun, seed: u64) -> (SessionResult, SessionResult) {
    let mut stop = SessionResult::new(seed);
    let mut full = SessionResult::new(seed);
    let cfg = sim::SessionConfig::calibration(RATE_HZ, seed);
    let out = match sim::simulate(&cfg, &run.spec, SessionKind::Calibration) {
        Ok(o) => o,
        Err(e) => {
            stop.error = Some(e.to_string());
            full.error = stop.error.clone();
            return (stop, full);
        }
    };
    let rec = &out.recording;
    // Coverage as the tracker sees it.
    let mut tracker = poses::Session::new(tracker_config(&run.spec, &run.opts));
    for i in 0..rec.len() {
        let first = tracker.push(&rec.get(i));
        let captured = first
            .into_iter()
            .chain(std::iter::from_fn(|| tracker.poll_event()))
            .any(|e| matches!(e, Event::PoseCaptured(_)));
        if captured && stop.coverage_good_at.is_none() {
            let st = tracker.status();
            if st.coverage.is_some_and(|c| c.is_good()) {
                stop.coverage_good_at = Some(st.poses);
            }
        }
    }
    full.coverage_good_at = stop.coverage_good_at;
    let holds: Vec<f64> = out
        .segments
        .iter()
        .filter(|s| s.kind == sim::SegmentKind::Hold)
        .map(|s| s.end_s)
        .collect();
    full.poses = holds.len();
    full.session_s = rec.duration_s();
    if run.coverage_only {
        return (stop, full);
    }
    let t = run.targets;
    stop.stop = Stop::OutOfPoses;
    // The recording as it was at the stop; the whole of it when neither rule ended it.
    let mut at_stop = None;
    for (k, end) in holds.iter().enumerate() {
        let poses = k + 1;
        if poses < FIRST_ASSESS {
            continue;
        }
        let n = rec.t_s.partition_point(|x| *x <= *end);
        let cut = rec.prefix(n);
        let (f, s) = sigmas(&cut, &run.opts);
        (stop.acc_sigma_ppm, stop.gyr_sigma_ppm) = s;
        stop.poses = poses;
        stop.session_s = *end;
        let covered = stop.coverage_good_at.is_some_and(|at| poses >= at);
        if met(&t, poses, covered, &f) {
            stop.stop = Stop::TargetsMet;
        }
        // The same rule as the guided session: also out of poses at `max_poses`.
        if stop.stop == Stop::TargetsMet || poses >= t.max_poses {
            at_stop = Some(cut);
            break;
        }
    }
    stop.score(at_stop.as_ref().unwrap_or(rec), &out.truth, &run.opts);
    let (f, s) = sigmas(rec, &run.opts);
    (full.acc_sigma_ppm, full.gyr_sigma_ppm) = s;
    let covered = full.coverage_good_at.is_some();
    full.stop = if met(&t, full.poses, covered, &f) {
        Stop::TargetsMet
    } else {
        Stop::OutOfPoses
    };
    full.score(rec, &out.truth, &run.opts);
    (stop, full)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_person_following_the_guide_covers_the_sphere_sooner_than_random_poses() {
        let run = GuidedRun {
            coverage_only: true,
            ..GuidedRun::default()
        };
        // Today's random protocol picks the best of 24 random poses each time, with arbitrary
        // axes no hand can follow; the guide, with turns about board axes and a person who
        // misses by ~20 deg and ignores 15 % of the advice, is still to do at least as well.
        let mut guided_total = 0;
        let mut random_total = 0;
        for seed in [1, 2, 3, 4, 5, 6] {
            let g = run_guided(&run, seed);
            assert_eq!(g.stop, Stop::CoverageGood, "{g:?}");
            assert_eq!(g.truth_fallbacks, 0);
            let gp = g.coverage_good_at.expect("guided coverage");
            let (u, _) = run_unguided(&run, seed);
            let up = u.coverage_good_at.expect("random coverage");
            assert!(gp <= 12, "seed {seed}: guided {gp} poses");
            guided_total += gp;
            random_total += up;
        }
        assert!(
            guided_total < random_total,
            "guided {guided_total} vs random {random_total} poses"
        );
    }
}
