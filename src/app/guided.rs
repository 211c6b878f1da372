//! The guided session's part of the progress: the live calibration after each pose, its
//! accuracy next to the targets, and the stop rule (`recorder::target`).
//!
//! The tracker says when a pose is captured; this hands the recording so far to the live
//! calibration worker (`recorder::live`, its own thread) and, as results come back, says how
//! precise the calibration already is and whether the session is complete. Nothing here waits
//! for the worker: results are polled with every batch of samples.

use imu_dumper::calib::CalibOptions;
use imu_dumper::recorder::live::{LiveCalibrator, LiveResult};
use imu_dumper::recorder::poses::Status;
use imu_dumper::recorder::target::{self, Targets, Verdict};
use imu_dumper::sample::Sample;

/// What the guide has to say after a batch.
#[derive(Debug, Default)]
pub(super) struct Said {
    /// New live figures arrived: the line for the log (and `STATUS=`).
    pub figures: Option<String>,
    /// The verdict changed to this, with the words for it.
    pub verdict: Option<(Verdict, String)>,
}

/// The live calibration and the stop rule of one session.
pub(super) struct Guide {
    targets: Targets,
    /// `None`: no calibration (`--no-calibrate`) or the worker could not start.
    live: Option<LiveCalibrator>,
    latest: Option<LiveResult>,
    verdict: Verdict,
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
        }
    }

    /// The progress side's copies of the samples, in order.
    pub fn samples(&self, batch: &[Sample]) {
        if let Some(l) = &self.live {
            l.extend(batch);
        }
    }

    /// Pose `number` was captured: calibrate what is recorded so far.
    pub fn pose_captured(&self, number: usize) {
        if let Some(l) = &self.live {
            l.request(number);
        }
    }

    /// The accuracy lines for the terminal (empty before the first result).
    pub fn lines(&self) -> Vec<String> {
        match &self.latest {
            Some(r) => target::accuracy_lines(&r.figures, &self.targets).to_vec(),
            None if self.live.is_some() => {
                vec!["accuracy: after the first poses (live calibration)".to_string()]
            }
            None => Vec::new(),
        }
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
            said.figures = Some(format!(
                "pose {}: {}",
                r.poses,
                target::accuracy_text(&r.figures, &self.targets)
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
