//! The session state, built from the recorder's [`Progress`] messages: the pose tracker, the
//! guide (next pose, live calibration, stop rule), the alerts and notices, into one [`View`]
//! and its [`Note`]s, which [`Outlets`] renders. Nothing here touches the port or the files.
//!
//! With `auto_stop`, a complete session (targets met, or the most poses) stops the recording
//! as Ctrl-C would.

use std::time::Instant;

use mavlink::dialects::common::MavResult;

use super::guide::Guide;
use super::log::{flowing_text, no_samples_text};
use super::outlets::Outlets;
use super::view::{Accuracy, Device, Note, Plain, Stage};

use crate::recorder::link::LinkNotice;
use crate::recorder::poses::{Event, Phase, Session, SessionConfig};
use crate::recorder::target::Verdict;
use crate::recorder::wirecheck::WireNotice;
use crate::recorder::{display, timebase, Progress};
use crate::shutdown::Shutdown;

/// The pose tracker's settings with the datasheet scales a wire format implies (WitMotion) as
/// its initial guesses.
pub fn with_nominal(mut cfg: SessionConfig, scales: Option<(f64, f64)>) -> SessionConfig {
    if let Some((acc, gyr)) = scales {
        cfg.acc_scale = Some(acc);
        cfg.gyr_scale = Some(gyr);
        cfg.acc_offset_counts = Some(0.0);
    }
    cfg
}

/// One session's state, fed by the recorder's progress.
pub struct Tracker<'a> {
    cfg: SessionConfig,
    session: Session,
    guide: Guide,
    outlets: &'a mut Outlets,
    shutdown: Shutdown,
    stopping: bool,
    rate_warned: bool,
    /// A MAVLink rate request is under way: the rate seen so far is the one being changed.
    rate_pending: bool,
    /// A lasting fault shown on the terminal and prefixed to `STATUS=` until it clears.
    alert: Option<String>,
    trouble_said: Option<String>,
    events: Vec<Event>,
}

impl<'a> Tracker<'a> {
    pub fn new(
        cfg: SessionConfig,
        guide: Guide,
        shutdown: Shutdown,
        outlets: &'a mut Outlets,
    ) -> Self {
        Self {
            session: Session::new(cfg.clone()),
            cfg,
            guide,
            outlets,
            shutdown,
            stopping: false,
            rate_warned: false,
            rate_pending: false,
            alert: None,
            trouble_said: None,
            events: Vec::new(),
        }
    }

    /// `--mavlink-rate` asks the autopilot for another rate: the rate is judged once it is
    /// measured after the answer.
    pub fn with_rate_request(mut self, asked: bool) -> Self {
        self.rate_pending = asked;
        self
    }

    /// The tracker's status with the guide's and the alert's parts, drawn.
    fn refresh(&mut self, now_status: bool) {
        let st = self.session.status();
        let v = self.outlets.view_mut();
        v.set_tracker(&st);
        v.guide = self.guide.lines();
        v.alert = self.alert.clone();
        v.accuracy = self
            .guide
            .latest()
            .map(|r| Accuracy::of(r.poses, &r.figures, r.mag.as_ref(), self.guide.targets()));
        v.next = self.guide.next().map(str::to_string);
        let accuracy = self.guide.status_text();
        let parts: Vec<&str> = accuracy
            .iter()
            .map(String::as_str)
            .chain(self.guide.next())
            .collect();
        v.compose_status(&st.summary(), &parts);
        self.outlets.show(&st.summary(), Instant::now(), now_status);
    }

    /// Take one progress message.
    pub fn on(&mut self, p: &Progress) {
        match p {
            Progress::FirstSample => {
                tracing::info!("receiving samples");
                self.outlets.view_mut().device = Device::Open;
                let summary = self.session.status().summary();
                self.outlets.status(&summary);
            }
            Progress::Samples(batch) => self.samples(batch),
            Progress::MagReadings(m) => self.guide.mag_readings(m),
            Progress::Disconnected(why) => {
                self.outlets.note(Note::line(format!(
                    "device unplugged ({why}), waiting: everything recorded is kept"
                )));
                let v = self.outlets.view_mut();
                v.device = Device::Unplugged;
                self.outlets.status_now("device unplugged, waiting");
            }
            Progress::Reconnected => {
                self.outlets
                    .note(Note::line("device back: recording continues"));
                self.outlets.view_mut().device = Device::Open;
                self.refresh(true);
            }
            Progress::GaveUp(after) => self.outlets.note(Note::line(format!(
                "the device stayed unplugged for {:.0} s: ending the session",
                after.as_secs_f64()
            ))),
            Progress::Ended(_) => self.outlets.finish_display(),
            Progress::Stopping => {
                self.outlets.finish_display();
                self.outlets
                    .stopping(Stage::Stopping, "stopping: writing the recording");
            }
            Progress::Calibrating => self.outlets.stopping(Stage::Calibrating, "calibrating"),
            Progress::JournalDown { reason, .. } => {
                self.alert = Some(format!("CRASH PROTECTION OFF, journal: {reason}"));
                self.refresh(true);
            }
            Progress::JournalRestored { .. } => {
                self.alert = None;
                self.outlets.note(Note::line(
                    "journal written again: crash protection is back",
                ));
                self.refresh(true);
            }
            Progress::WriteTrouble(t) => {
                // Each new problem once on the terminal (the log repeats it); every try in
                // STATUS=.
                if self.trouble_said.as_deref() != Some(t.problem.as_str()) {
                    self.outlets.note(Note::line(t.to_string()));
                    self.trouble_said = Some(t.problem.clone());
                }
                self.outlets.stopping(
                    Stage::Stopping,
                    &format!(
                        "cannot write the recording: {}; retrying, fallback in {:.0} s",
                        t.problem,
                        t.fallback_in.as_secs_f64()
                    ),
                );
            }
            Progress::Wire(n) => self.wire(n),
            Progress::Tick => self.outlets.tick(Instant::now()),
        }
    }

    fn samples(&mut self, batch: &[crate::sample::Sample]) {
        self.guide.samples(batch);
        for s in batch {
            self.events.extend(self.session.push(s));
            while let Some(ev) = self.session.poll_event() {
                self.events.push(ev);
            }
        }
        self.outlets.view_mut().samples += batch.len() as u64;
        for ev in std::mem::take(&mut self.events) {
            self.outlets.note(Note::line(ev.to_string()));
            let planned = match &ev {
                Event::InitialDone { .. } => {
                    self.guide.initial_done(&self.session.gravity_directions());
                    true
                }
                Event::PoseCaptured(pose) => {
                    self.guide
                        .pose_captured(pose, &self.session.gravity_directions());
                    self.outlets.hold_complete(pose.number);
                    true
                }
                _ => false,
            };
            if planned {
                // On a terminal the guide's lines show it.
                if let Some(next) = self.guide.next() {
                    self.outlets.note(Note::plain_only(next, Plain::Info));
                }
            }
        }
        let st = self.session.status();
        if let Some(hz) = st
            .rate_hz
            .filter(|hz| timebase::below_min_rate(*hz, timebase::DEFAULT_MIN_RATE_HZ))
        {
            if !self.rate_warned && !self.rate_pending {
                self.rate_warned = true;
                self.outlets.note(Note::line(format!(
                    "{hz:.1} Hz: set the module to at least {:.0} Hz for a calibration",
                    timebase::DEFAULT_MIN_RATE_HZ
                )));
            }
        }
        let said = self.guide.poll(&st);
        if let Some(line) = &said.figures {
            // On a terminal the live lines show it; log lines would break the redraw.
            self.outlets.note(Note::plain_only(
                format!("live calibration: {line}"),
                Plain::Info,
            ));
        }
        if let Some((verdict, words)) = &said.verdict {
            let line = match (verdict, self.cfg.auto_stop) {
                (_, true) => format!("{words}: stopping"),
                (Verdict::Met, false) => format!("{words}: stop with Ctrl-C, or add more poses"),
                (_, false) => format!("{words}: stop with Ctrl-C"),
            };
            self.outlets.note(Note::line(line));
            if self.cfg.auto_stop && !self.stopping {
                self.stopping = true;
                self.shutdown.trigger();
            }
        }
        self.refresh(false);
    }

    // On a terminal the display says it (log lines would break its redraw); otherwise the log
    // does. The service status says it either way.
    fn wire(&mut self, n: &WireNotice) {
        match n {
            WireNotice::Chosen { format, .. } => {
                self.outlets
                    .note(Note::logged(super::log::chosen_text(n), Plain::Info));
                // Nothing was tracked yet: the tracker starts again with the format's scales.
                let scales = crate::wire::decoder(format).nominal_scales();
                if scales.is_some() {
                    self.cfg = with_nominal(self.cfg.clone(), scales);
                    self.session = Session::new(self.cfg.clone());
                }
            }
            WireNotice::NoSamples {
                diagnosis,
                for_s,
                bytes,
                ..
            } => {
                self.outlets
                    .note(Note::plain_only(no_samples_text(n), Plain::Warn));
                let v = self.outlets.view_mut();
                v.stage = Stage::NoSample;
                v.lines = display::no_sample_lines(diagnosis, *for_s, *bytes).to_vec();
                v.status = format!("no sample: {diagnosis}");
                let summary = v.status.clone();
                self.outlets.show(&summary, Instant::now(), true);
            }
            WireNotice::Link(l) => {
                match l {
                    // The tracker sized its detector for the rate before: it starts again at
                    // the new one, while it is still in the initial still period (the files
                    // keep every sample either way).
                    LinkNotice::Answer {
                        result: MavResult::MAV_RESULT_ACCEPTED,
                        ..
                    } if matches!(
                        self.session.status().phase,
                        Phase::Warmup | Phase::InitialStill
                    ) =>
                    {
                        self.session = Session::new(self.cfg.clone());
                    }
                    // Measured after the change: the slower samples before it are not the
                    // session's rate.
                    LinkNotice::Rate { hz, .. } => {
                        self.rate_pending = false;
                        if !timebase::below_min_rate(*hz, timebase::DEFAULT_MIN_RATE_HZ) {
                            self.rate_warned = true;
                        }
                    }
                    LinkNotice::NoHeartbeat => self.rate_pending = false,
                    _ => {}
                }
                self.outlets.note(Note::logged(l.to_string(), Plain::Info));
            }
            WireNotice::Flowing { .. } => {
                self.outlets
                    .note(Note::logged("samples are arriving now", Plain::Nothing));
                self.outlets
                    .note(Note::plain_only(flowing_text(n), Plain::Info));
            }
        }
    }
}
