//! The one state of a running session: what a person sees of it now.
//!
//! [`View`] holds the live lines of the terminal display (the two status lines, or the
//! diagnosis of bytes that decode to nothing; the guided session's lines; a lasting alert), the
//! `STATUS=` line, and the same facts as numbers for scripts (phase, pose count, countdown,
//! accuracy against the targets, the device's state). The session's permanent lines (a captured
//! pose, a warning) are not part of it: they are [`Note`]s, said once, in order.
//!
//! Every view of a session is a rendering of this state: the terminal display draws
//! `lines`, `guide` and `alert`; the service manager gets `status`; the watch socket sends the
//! whole `View` as JSON, and `watch` draws it with the same display. Nothing here computes
//! anything a renderer could compute differently: the lines are built once, here.
//!
//! Invariants: `status` is `alert | summary | accuracy | next` with the parts that exist;
//! `lines` has two entries once anything is known (none while starting). Serialised field names
//! are the watch protocol's (docs/watch.schema.json); renaming one is a protocol change.

use serde::{Deserialize, Serialize};

use crate::calib::live::{Figures, LiveFigures, MagFigures};
use crate::recorder::display;
use crate::recorder::poses::{Phase, Status, Step};
use crate::recorder::target::{self, Targets};

/// Where the session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Set up, the port not open yet.
    Starting,
    /// Waiting for the device to appear.
    Waiting,
    /// Bytes arrive, none of them a sample.
    NoSample,
    Warmup,
    InitialStill,
    /// Turning and holding poses.
    Poses,
    /// The most poses are in, or the targets are met.
    Done,
    /// The files are being written.
    Stopping,
    /// The files are written; the calibration runs.
    Calibrating,
}

impl From<Phase> for Stage {
    fn from(p: Phase) -> Self {
        match p {
            Phase::Warmup => Stage::Warmup,
            Phase::InitialStill => Stage::InitialStill,
            Phase::Poses => Stage::Poses,
            Phase::Done => Stage::Done,
        }
    }
}

/// The device as the recorder sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Device {
    /// Not opened yet (absent, or the session is starting).
    NotOpen,
    Open,
    /// Unplugged mid-session; the recorder waits for it, keeping everything recorded.
    Unplugged,
}

/// One sensor's live precision against its target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorAccuracy {
    /// The largest scale standard deviation, ppm; `None` while undetermined or not yet known.
    pub scale_ppm: Option<f64>,
    pub target_scale_ppm: f64,
    /// The largest misalignment standard deviation, degrees.
    pub misalignment_deg: Option<f64>,
    /// Why there is no figure yet, in words (`3 of 8 pose changes`).
    pub not_yet: Option<String>,
}

impl SensorAccuracy {
    fn of(fig: &Figures, target_ppm: f64) -> Self {
        match fig {
            Ok(s) => Self {
                scale_ppm: s.scale_ppm,
                target_scale_ppm: target_ppm,
                misalignment_deg: s.misalignment_deg,
                not_yet: None,
            },
            Err(why) => Self {
                scale_ppm: None,
                target_scale_ppm: target_ppm,
                misalignment_deg: None,
                not_yet: Some(why.clone()),
            },
        }
    }
}

/// The magnetometer's live figures (no target: the stop rule does not wait for them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MagAccuracy {
    /// The largest standard deviation of its rotation to the accelerometer's frame, degrees.
    pub rotation_deg: Option<f64>,
    /// The smallest coverage eigenvalue of the field's directions (uniform 0.333).
    pub coverage: Option<f64>,
    /// Poses with readings, and how many of them the fit left out (near iron, clipped).
    pub poses: usize,
    pub left_out: usize,
    /// Why there are no figures yet, in words (`9 of 12 poses`).
    pub not_yet: Option<String>,
}

impl MagAccuracy {
    fn of(m: &MagFigures) -> Self {
        match m {
            Ok(m) => Self {
                rotation_deg: m.rotation_deg,
                coverage: Some(m.coverage),
                poses: m.poses,
                left_out: m.left_out,
                not_yet: None,
            },
            Err(why) => Self {
                rotation_deg: None,
                coverage: None,
                poses: 0,
                left_out: 0,
                not_yet: Some(why.clone()),
            },
        }
    }
}

/// The newest live calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// The poses it was computed for.
    pub poses: usize,
    pub acc: SensorAccuracy,
    pub gyr: SensorAccuracy,
    /// The magnetometer's, when the session has one (added within version 1: absent from
    /// older sessions' messages).
    #[serde(default)]
    pub mag: Option<MagAccuracy>,
    /// The parameters the poses leave undetermined, a sentence each.
    pub undetermined: Vec<String>,
}

impl Accuracy {
    pub fn of(poses: usize, f: &LiveFigures, mag: Option<&MagFigures>, t: &Targets) -> Self {
        Self {
            poses,
            acc: SensorAccuracy::of(&f.acc, t.acc_scale_ppm),
            gyr: SensorAccuracy::of(&f.gyr, t.gyr_scale_ppm),
            mag: mag.map(MagAccuracy::of),
            undetermined: f.undetermined.iter().map(|u| u.sentence()).collect(),
        }
    }
}

/// What a person sees of a running session now.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct View {
    pub stage: Stage,
    /// `hold` or `rotate` while taking poses.
    pub step: Option<String>,
    /// The two status lines of the terminal display (empty while starting).
    pub lines: Vec<String>,
    /// The guided session's lines below them: accuracy, `next:`, the gravity map.
    pub guide: Vec<String>,
    /// A lasting fault ("CRASH PROTECTION OFF, ..."), shown below everything until it clears.
    pub alert: Option<String>,
    /// The service manager's `STATUS=` line.
    pub status: String,
    pub device: Device,
    /// Samples received so far.
    pub samples: u64,
    /// The newest sample's time, seconds.
    pub t_s: Option<f64>,
    /// Poses captured (the initial still period not counted).
    pub poses: usize,
    /// The most poses of the session.
    pub target_poses: usize,
    /// Seconds left of the current countdown (warm-up, still period, hold).
    pub seconds_left: Option<f64>,
    pub still: Option<bool>,
    pub rate_hz: Option<f64>,
    pub accuracy: Option<Accuracy>,
    /// Where to turn next.
    pub next: Option<String>,
}

impl View {
    /// Before anything is known.
    pub fn starting(status: &str) -> Self {
        Self {
            stage: Stage::Starting,
            step: None,
            lines: Vec::new(),
            guide: Vec::new(),
            alert: None,
            status: status.to_string(),
            device: Device::NotOpen,
            samples: 0,
            t_s: None,
            poses: 0,
            target_poses: 0,
            seconds_left: None,
            still: None,
            rate_hz: None,
            accuracy: None,
            next: None,
        }
    }

    /// The tracker's `status` with the guide's parts: the terminal's two lines, its summary.
    pub fn set_tracker(&mut self, st: &Status) {
        self.stage = st.phase.into();
        self.step = (st.phase == Phase::Poses).then(|| {
            match st.step {
                Step::Hold => "hold",
                Step::Rotate => "rotate",
            }
            .to_string()
        });
        self.lines = display::terminal_lines(st).to_vec();
        self.t_s = Some(st.t_s);
        self.poses = st.poses;
        self.target_poses = st.target;
        self.seconds_left = st.seconds_left;
        self.still = st.still_now;
        self.rate_hz = st.rate_hz;
    }

    /// The `STATUS=` line: the alert, `summary`, and the guide's accuracy and `next:` parts.
    pub fn compose_status(&mut self, summary: &str, parts: &[&str]) {
        let mut line = match &self.alert {
            Some(a) => format!("{a} | {summary}"),
            None => summary.to_string(),
        };
        for part in parts {
            line.push_str(" | ");
            line.push_str(part);
        }
        self.status = line;
    }
}

/// A permanent line of the session (a captured pose, a warning, a notice), in the order said.
///
/// On a terminal (the recorder's and every watcher's) each note is a line above the live lines.
/// Without a terminal the recorder writes it to standard output, logs it, or says it otherwise
/// (`plain`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Note {
    pub text: String,
    /// Shown on a terminal (false: a line only for the log, which a terminal shows in its live
    /// lines instead).
    pub terminal: bool,
    pub plain: Plain,
}

/// Where a note goes without a terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Plain {
    /// A line on standard output, as the terminal would show it.
    Stdout,
    Info,
    Warn,
    /// Said otherwise without a terminal (the log has it already).
    Nothing,
}

impl Note {
    /// A line on a terminal and on standard output.
    pub fn line(text: impl Into<String>) -> Self {
        Self {
            text: text.into(),
            terminal: true,
            plain: Plain::Stdout,
        }
    }

    /// A line on a terminal, logged at `plain` otherwise.
    pub fn logged(text: impl Into<String>, plain: Plain) -> Self {
        Self {
            text: text.into(),
            terminal: true,
            plain,
        }
    }

    /// A log line only when there is no terminal.
    pub fn plain_only(text: impl Into<String>, plain: Plain) -> Self {
        Self {
            text: text.into(),
            terminal: false,
            plain,
        }
    }
}

/// The accuracy on one line, for `STATUS=` and the log.
pub fn accuracy_text(a: &Accuracy) -> String {
    let sensor = |name: &str, s: &SensorAccuracy| {
        let fig: Figures = match &s.not_yet {
            Some(why) => Err(why.clone()),
            None => Ok(crate::calib::live::SensorSigma {
                scale_ppm: s.scale_ppm,
                misalignment_deg: s.misalignment_deg,
            }),
        };
        target::sensor_text(name, &fig, s.target_scale_ppm)
    };
    format!("{} | {}", sensor("acc", &a.acc), sensor("gyro", &a.gyr))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::live::SensorSigma;

    #[test]
    fn the_accuracy_reads_back_as_the_live_calibration_says_it() {
        let t = Targets::default();
        let f = LiveFigures {
            acc: Ok(SensorSigma {
                scale_ppm: Some(62.4),
                misalignment_deg: Some(0.0041),
            }),
            gyr: Err("3 of 8 pose changes".into()),
            undetermined: Vec::new(),
        };
        let a = Accuracy::of(12, &f, None, &t);
        // The JSON's figures give back the words the terminal shows.
        assert_eq!(accuracy_text(&a), target::accuracy_text(&f, &t));
        let json = serde_json::to_value(&a).expect("json");
        assert_eq!(json["acc"]["scale_ppm"], 62.4);
        assert_eq!(json["gyr"]["not_yet"], "3 of 8 pose changes");
    }

    #[test]
    fn the_status_line_puts_the_alert_first() {
        let mut v = View::starting("");
        v.compose_status(
            "pose 3/40: hold 1.0 s",
            &["acc scale ±90 ppm", "next: turn"],
        );
        assert_eq!(
            v.status,
            "pose 3/40: hold 1.0 s | acc scale ±90 ppm | next: turn"
        );
        v.alert = Some("CRASH PROTECTION OFF, journal: No space left".into());
        v.compose_status("pose 3/40", &[]);
        assert_eq!(
            v.status,
            "CRASH PROTECTION OFF, journal: No space left | pose 3/40"
        );
    }
}
