//! The guided session's part of the progress: where to turn next (`recorder::guide`), the live
//! calibration after each pose, its accuracy next to the targets, and the stop rule
//! (`recorder::target`).
//!
//! The tracker says when a pose is captured; this asks the planner for the next pose (from the
//! tracker's gravity directions and turn vectors, so a person who did something else is guided
//! on from where they are), hands the recording so far to the live calibration worker
//! (`recorder::live`, its own thread) and, as results come back, says how precise the
//! calibration already is and whether the session is complete. Nothing here waits for the
//! worker: results are polled with every batch of samples.
//!
//! With a magnetometer, its readings go to the worker too; its live figures add a line below
//! the other sensors' and the field's directions a line to the map. The stop rule does not
//! wait for them.

use nalgebra::Vector3;

use crate::calib::live::MagFigures;
use crate::calib::CalibOptions;
use crate::recorder::guide::{field_line, gravity_map, Planner, Wanted};
use crate::recorder::live::{LiveCalibrator, LiveResult};
use crate::recorder::poses::{Pose, Status, ELLIPSOID_MIN_POSES};
use crate::recorder::target::{self, Targets, Verdict};
use crate::sample::{MagRecording, Sample};

/// What the guide has to say after a batch.
#[derive(Debug, Default)]
pub struct Said {
    /// New live figures arrived: the line for the log (and `STATUS=`).
    pub figures: Option<String>,
    /// The verdict changed to this, with the words for it.
    pub verdict: Option<(Verdict, String)>,
}

/// The live calibration and the stop rule of one session.
pub struct Guide {
    targets: Targets,
    /// `None`: no calibration (`--no-calibrate`) or the worker could not start.
    live: Option<LiveCalibrator>,
    latest: Option<LiveResult>,
    verdict: Verdict,
    /// The turn to each pose (pose 1 first), for the planner.
    turns: Vec<Option<Vector3<f64>>>,
    /// The `next:` line, once the initial still period is done.
    next: Option<String>,
    /// The gravity map below it.
    map: Vec<String>,
}

impl Guide {
    /// With `calib` (the final calibration's options) the live calibration runs; without, only
    /// the maximum of poses applies.
    pub fn new(targets: Targets, calib: Option<CalibOptions>) -> Self {
        let live = calib.and_then(|opts| match LiveCalibrator::start(opts) {
            Ok(l) => Some(l),
            Err(e) => {
                tracing::warn!("no live calibration (cannot start its thread: {e}): the session ends at {} poses", targets.max_poses);
                None
            }
        });
        Self {
            targets,
            live,
            latest: None,
            verdict: Verdict::Continue,
            turns: Vec::new(),
            next: None,
            map: Vec::new(),
        }
    }

    /// The initial still period is done: the first suggestion (`dirs`: the tracker's gravity
    /// directions, empty while unknown).
    pub fn initial_done(&mut self, dirs: &[Vector3<f64>]) {
        self.turns.clear();
        self.plan(dirs);
    }

    /// `pose` was captured (`dirs`: the tracker's gravity directions now, the initial still
    /// period first): plan the next one and calibrate what is recorded so far.
    pub fn pose_captured(&mut self, pose: &Pose, dirs: &[Vector3<f64>]) {
        self.turns.resize(pose.number.saturating_sub(1), None);
        self.turns.push(pose.turn_body);
        self.plan(dirs);
        if let Some(l) = &self.live {
            l.request(pose.number);
        }
    }

    /// The newest live calibration, when one came back.
    pub fn latest(&self) -> Option<&LiveResult> {
        self.latest.as_ref()
    }

    /// The session's targets.
    pub fn targets(&self) -> &Targets {
        &self.targets
    }

    /// The `next:` line, for the log and `STATUS=`.
    pub fn next(&self) -> Option<&str> {
        self.next.as_deref()
    }

    /// Rebuild the planner from the tracker's directions: they all change once the ellipsoid
    /// fit replaces the first guess, so nothing of an earlier plan is kept.
    fn plan(&mut self, dirs: &[Vector3<f64>]) {
        let Some((first, rest)) = dirs.split_first() else {
            // Without a scale guess (--nominal_1g_norm) the directions come from the
            // ellipsoid fit, after a few poses; until then any new face will do.
            self.next = Some(format!(
                "next: any new face, turned 45-85 deg (suggestions from pose {} on)",
                ELLIPSOID_MIN_POSES
            ));
            self.map.clear();
            return;
        };
        let mut planner = Planner::new();
        if let Some(r) = &self.latest {
            planner.set_wanted(
                r.figures
                    .undetermined
                    .iter()
                    .filter_map(Wanted::of)
                    .collect(),
            );
        }
        planner.add_pose(*first, None);
        for (k, d) in rest.iter().enumerate() {
            planner.add_pose(*d, self.turns.get(k).copied().flatten());
        }
        let suggestion = planner.suggest();
        self.next = suggestion.as_ref().map(ToString::to_string);
        self.map = gravity_map(dirs, suggestion.as_ref().map(|s| &s.target_up));
    }

    /// The progress side's copies of the samples, in order.
    pub fn samples(&self, batch: &[Sample]) {
        if let Some(l) = &self.live {
            l.extend(batch);
        }
    }

    /// The progress side's copies of the magnetometer readings (before their samples).
    pub fn mag_readings(&self, readings: &MagRecording) {
        if let Some(l) = &self.live {
            l.extend_mag(readings);
        }
    }

    /// The lines for the terminal: the accuracy (a line per sensor), the `next:` line and the
    /// gravity map (with the field's line when the magnetometer is calibrated).
    pub fn lines(&self) -> Vec<String> {
        let mut lines = match &self.latest {
            Some(r) => {
                let mut l = target::accuracy_lines(&r.figures, &self.targets).to_vec();
                l.extend(r.mag.as_ref().map(mag_text));
                l
            }
            None if self.live.is_some() => {
                vec!["accuracy: after the first poses (live calibration)".to_string()]
            }
            None => Vec::new(),
        };
        lines.extend(self.next.clone());
        let mut map = self.map.clone();
        if let Some(Some(Ok(m))) = self.latest.as_ref().map(|r| &r.mag) {
            map.insert(map.len().min(1), field_line(&m.field_dirs));
        }
        lines.extend(map);
        lines
    }

    /// The accuracy on one line, for `STATUS=` (`None` before the first result).
    pub fn status_text(&self) -> Option<String> {
        self.latest
            .as_ref()
            .map(|r| target::accuracy_text(&r.figures, &self.targets))
    }

    /// Take new results and apply the stop rule to `status`.
    pub fn poll(&mut self, status: &Status) -> Said {
        let mut said = Said::default();
        if let Some(r) = self.live.as_ref().and_then(LiveCalibrator::try_take) {
            let mag = r.mag.as_ref().map(|m| format!(" | {}", mag_text(m)));
            said.figures = Some(format!(
                "pose {}: {}{}",
                r.poses,
                target::accuracy_text(&r.figures, &self.targets),
                mag.unwrap_or_default()
            ));
            self.latest = Some(r);
        }
        let good = status.coverage.is_some_and(|c| c.is_good());
        let v = target::decide(
            status.poses,
            good,
            self.latest.as_ref().map(|r| (r.poses, &r.figures)),
            &self.targets,
        );
        if v != self.verdict && self.verdict != Verdict::Met {
            self.verdict = v;
            let words = match v {
                Verdict::Met => format!(
                    "accuracy targets met at pose {}",
                    self.latest.as_ref().map_or(status.poses, |r| r.poses)
                ),
                Verdict::MaxReached => match self.unmet().as_slice() {
                    [] => format!("{} poses, the most of a session", status.poses),
                    u => format!(
                        "{} poses, the most of a session, before the targets: {}",
                        status.poses,
                        u.join(", ")
                    ),
                },
                Verdict::Continue => String::new(),
            };
            if v != Verdict::Continue {
                said.verdict = Some((v, words));
            }
        }
        said
    }

    /// The targets the newest live figures miss (all of them before the first result).
    pub fn unmet(&self) -> Vec<String> {
        match &self.latest {
            Some(r) => target::unmet(&r.figures, &self.targets),
            None => vec!["no live calibration yet".to_string()],
        }
    }
}

/// The magnetometer's live figures on one line: `mag rotation ±0.012 deg, field coverage
/// 0.214 (uniform 0.333), 16 poses`, or why not yet.
fn mag_text(m: &MagFigures) -> String {
    match m {
        Ok(m) => {
            let rot = match m.rotation_deg {
                Some(d) => format!("±{d:.3} deg"),
                None => "undetermined".to_string(),
            };
            let poses = match m.left_out {
                0 => format!("{} poses", m.poses),
                n => format!(
                    "{} of {} poses (near iron or clipped: {n})",
                    m.poses - n,
                    m.poses
                ),
            };
            format!(
                "mag rotation {rot}, field coverage {:.3} (uniform 0.333), {poses}",
                m.coverage
            )
        }
        Err(why) => format!("mag: not yet ({why})"),
    }
}
