//! The recorder's side of a MAVLink link: what it says about the IMU messages that arrive, and,
//! with `--mavlink-rate`, asking the autopilot for the IMU message at a rate.
//!
//! A pure state machine like [`wirecheck`](super::wirecheck): fed the decoder's
//! [`LinkEvent`]s, the samples taken and the clock (seconds on the recorder's monotonic clock),
//! it returns frames to send and [`LinkNotice`]s to say; the pipeline owns the port.
//!
//! # The rate request
//!
//! - The target is the first system whose `HEARTBEAT` is an autopilot's (not a ground
//!   station's); the message asked for is `--mavlink-message`, else the one already arriving
//!   for the IMU, else the one the autopilot's kind sends (PX4: `HIGHRES_IMU`; others
//!   `RAW_IMU`).
//! - `MAV_CMD_SET_MESSAGE_INTERVAL` goes in a `COMMAND_LONG`; without a `COMMAND_ACK` within
//!   [`ACK_WAIT_S`] it is sent again (confirmation counting up), at most [`TRIES`] times; then
//!   the autopilot is said not to answer. An answer is said as it is (accepted, or the result
//!   it gave).
//! - While a rate is asked for, the recorder sends a ground station's `HEARTBEAT` once a second:
//!   some autopilots only stream to, and only answer, a link that has one.
//! - The rate received is measured over [`RATE_WINDOW_S`] of samples after the answer (or the
//!   first sample when nothing is asked) and said once, with what was asked.
//! - At the stop, a rate that was asked for is given back: interval 0 (the default) for the
//!   same message, [`Link::stop`].
//!
//! The recorder's own frames come from system 255, component 190 (a ground station's ids).

use mavlink::dialects::common::{
    MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult, MavState, MavType, COMMAND_LONG_DATA,
    HEARTBEAT_DATA,
};
use mavlink::MavlinkVersion;

use crate::wire::mavlink::{encode, ImuMessage, LinkEvent, MavlinkConfig, Origin};

/// Seconds to wait for a `COMMAND_ACK` before asking again.
pub const ACK_WAIT_S: f64 = 1.0;
/// Requests sent before the autopilot is said not to answer.
pub const TRIES: u32 = 3;
/// Seconds of samples the rate received is measured over.
pub const RATE_WINDOW_S: f64 = 2.0;
/// Seconds to wait for a heartbeat before saying that none came.
pub const HEARTBEAT_WAIT_S: f64 = 5.0;

/// The recorder's system and component ids.
pub const US: Origin = Origin {
    system: 255,
    component: 190,
};

/// What the link says.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkNotice {
    /// The request went out.
    Asked { name: String, hz: f64, to: Origin },
    /// The autopilot's answer.
    Answer { name: String, result: MavResult },
    /// No answer after [`TRIES`] requests.
    NoAnswer { name: String },
    /// No autopilot heartbeat within [`HEARTBEAT_WAIT_S`]: nothing to ask.
    NoHeartbeat,
    /// The rate the IMU message arrives at, and what was asked.
    Rate {
        name: String,
        hz: f64,
        asked_hz: Option<f64>,
        /// The autopilot accepted the rate asked for.
        accepted: bool,
    },
    /// At the stop: the default rate asked back.
    Restored { name: String },
    /// Another IMU message kind arrives for the IMU; the first one stays followed.
    AlsoArrives { kind: String, followed: String },
}

impl std::fmt::Display for LinkNotice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinkNotice::Asked { name, hz, to } => write!(
                f,
                "asked the autopilot (system {}, component {}) for {name} at {hz} Hz",
                to.system, to.component
            ),
            LinkNotice::Answer { name, result } => match result {
                MavResult::MAV_RESULT_ACCEPTED => {
                    write!(f, "the autopilot accepted the {name} rate")
                }
                r => write!(
                    f,
                    "the autopilot refused the {name} rate ({r:?}): recording the rate it sends"
                ),
            },
            LinkNotice::NoAnswer { name } => write!(
                f,
                "the autopilot did not answer {TRIES} requests for the {name} rate: recording \
                 the rate it sends"
            ),
            LinkNotice::NoHeartbeat => write!(
                f,
                "no autopilot HEARTBEAT in {HEARTBEAT_WAIT_S:.0} s: cannot ask for a rate \
                 (recording what arrives)"
            ),
            LinkNotice::Rate {
                name,
                hz,
                asked_hz: Some(a),
                accepted,
            } => {
                write!(f, "{name} arrives at {hz:.1} Hz (asked {a} Hz)")?;
                if *accepted && *hz < 0.9 * a {
                    f.write_str(": less than asked (the autopilot's loop or the baud rate)")?;
                }
                Ok(())
            }
            LinkNotice::Rate {
                name,
                hz,
                asked_hz: None,
                ..
            } => write!(
                f,
                "{name} arrives at {hz:.1} Hz (--mavlink-rate HZ asks the autopilot for another)"
            ),
            LinkNotice::Restored { name } => {
                write!(f, "asked the autopilot for its default {name} rate again")
            }
            LinkNotice::AlsoArrives { kind, followed } => write!(
                f,
                "{kind} arrives for the same IMU too: {followed} is recorded, the first to \
                 arrive (--mavlink-message {kind} takes the other)"
            ),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Ask {
    /// Nothing asked (no `--mavlink-rate`), or nothing more to do.
    Idle,
    /// Waiting for an autopilot's heartbeat (since the first tick).
    Heartbeat { since_s: Option<f64> },
    /// Sent `tries` times, the last at `at_s`.
    Waiting { at_s: f64, tries: u32 },
    /// Answered, or given up.
    Done,
}

/// The state machine; see the module docs.
#[derive(Debug, Clone)]
pub struct Link {
    cfg: MavlinkConfig,
    want_hz: Option<f64>,
    ask: Ask,
    target: Option<Origin>,
    /// The message asked for, and its id.
    asked: Option<(ImuMessage, u32)>,
    /// The kind followed, once known.
    kind: Option<ImuMessage>,
    /// The autopilot's answer, once it gave one.
    answer: Option<MavResult>,
    seq: u8,
    next_heartbeat_s: f64,
    /// Start of the rate window and the samples in it; `None` once said.
    window: Option<(Option<f64>, u64)>,
}

impl Link {
    /// A link reading `cfg`'s IMU, asking for `want_hz` when given.
    pub fn new(cfg: MavlinkConfig, want_hz: Option<f64>) -> Self {
        Link {
            cfg,
            want_hz,
            ask: match want_hz {
                Some(_) => Ask::Heartbeat { since_s: None },
                None => Ask::Idle,
            },
            target: None,
            asked: None,
            kind: cfg.message,
            answer: None,
            seq: 0,
            next_heartbeat_s: 0.0,
            window: Some((None, 0)),
        }
    }

    fn frame(&mut self, msg: &MavMessage) -> Vec<u8> {
        let f = encode(msg, MavlinkVersion::V2, self.seq, US);
        self.seq = self.seq.wrapping_add(1);
        f
    }

    fn interval_frame(&mut self, id: u32, interval_us: f32, confirmation: u8) -> Vec<u8> {
        let to = self.target.unwrap_or(Origin {
            system: 1,
            component: 1,
        });
        self.frame(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: id as f32,
            param2: interval_us,
            command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            target_system: to.system,
            target_component: to.component,
            confirmation,
            ..COMMAND_LONG_DATA::default()
        }))
    }

    fn send_request(&mut self, now_s: f64, tries: u32, out: &mut Vec<Vec<u8>>) {
        let (Some(hz), Some((_, id))) = (self.want_hz, self.asked) else {
            return;
        };
        let f = self.interval_frame(id, (1e6 / hz) as f32, tries.min(255) as u8);
        out.push(f);
        self.ask = Ask::Waiting {
            at_s: now_s,
            tries: tries + 1,
        };
    }

    fn asked_name(&self) -> String {
        self.asked
            .map(|(k, _)| k.name_for(self.cfg.imu_index))
            .unwrap_or_default()
    }

    /// What the decoder heard, at `now_s`.
    pub fn on_events(
        &mut self,
        now_s: f64,
        events: Vec<LinkEvent>,
        out: &mut Vec<Vec<u8>>,
        notices: &mut Vec<LinkNotice>,
    ) {
        for e in events {
            match e {
                LinkEvent::Heartbeat {
                    from,
                    autopilot,
                    mav_type,
                } => {
                    let is_autopilot = mav_type != MavType::MAV_TYPE_GCS
                        && autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID;
                    if !is_autopilot || !matches!(self.ask, Ask::Heartbeat { .. }) {
                        continue;
                    }
                    self.target = Some(from);
                    let kind = self.kind.unwrap_or(match autopilot {
                        MavAutopilot::MAV_AUTOPILOT_PX4 => ImuMessage::Highres,
                        _ => ImuMessage::Raw,
                    });
                    let Some(id) = kind.message_id(self.cfg.imu_index) else {
                        self.ask = Ask::Done;
                        continue;
                    };
                    self.asked = Some((kind, id));
                    self.send_request(now_s, 0, out);
                    notices.push(LinkNotice::Asked {
                        name: self.asked_name(),
                        hz: self.want_hz.unwrap_or_default(),
                        to: from,
                    });
                }
                LinkEvent::CommandAck {
                    command: MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
                    result,
                    ..
                } if matches!(self.ask, Ask::Waiting { .. }) => {
                    if result == MavResult::MAV_RESULT_IN_PROGRESS {
                        continue;
                    }
                    self.ask = Ask::Done;
                    self.answer = Some(result);
                    // The rate is measured from the answer on.
                    self.window = Some((None, 0));
                    notices.push(LinkNotice::Answer {
                        name: self.asked_name(),
                        result,
                    });
                }
                LinkEvent::CommandAck { .. } => {}
                LinkEvent::AlsoArrives { kind, followed } => {
                    notices.push(LinkNotice::AlsoArrives {
                        kind: kind.name_for(self.cfg.imu_index),
                        followed: followed.name_for(self.cfg.imu_index),
                    })
                }
            }
        }
    }

    /// `n` samples of `kind` were taken at `now_s`.
    pub fn on_samples(
        &mut self,
        now_s: f64,
        n: usize,
        kind: Option<ImuMessage>,
        notices: &mut Vec<LinkNotice>,
    ) {
        if kind.is_some() {
            self.kind = kind;
        }
        // While a request is under way, the rate is not the one to say yet.
        if n == 0 || matches!(self.ask, Ask::Heartbeat { .. } | Ask::Waiting { .. }) {
            return;
        }
        let Some((start, count)) = self.window.as_mut() else {
            return;
        };
        // The first read's samples open the window: they arrived before it.
        let t0 = *start.get_or_insert(now_s);
        if now_s > t0 {
            *count += n as u64;
        }
        if now_s - t0 >= RATE_WINDOW_S {
            let hz = *count as f64 / (now_s - t0);
            let name = self
                .kind
                .map(|k| k.name_for(self.cfg.imu_index))
                .unwrap_or_else(|| "the IMU message".to_owned());
            let asked_hz = self.asked.and(self.want_hz);
            let accepted = self.answer == Some(MavResult::MAV_RESULT_ACCEPTED);
            notices.push(LinkNotice::Rate {
                name,
                hz,
                asked_hz,
                accepted,
            });
            self.window = None;
        }
    }

    /// The clock turned: heartbeats, retries, the wait for a heartbeat.
    pub fn tick(&mut self, now_s: f64, out: &mut Vec<Vec<u8>>, notices: &mut Vec<LinkNotice>) {
        if self.want_hz.is_none() {
            return;
        }
        if let Ask::Heartbeat { since_s } = &mut self.ask {
            since_s.get_or_insert(now_s);
        }
        if now_s >= self.next_heartbeat_s {
            self.next_heartbeat_s = now_s + 1.0;
            let hb = self.frame(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_GCS,
                autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_ACTIVE,
                mavlink_version: 3,
            }));
            out.push(hb);
        }
        match self.ask {
            Ask::Heartbeat {
                since_s: Some(since_s),
            } if now_s - since_s >= HEARTBEAT_WAIT_S => {
                self.ask = Ask::Done;
                notices.push(LinkNotice::NoHeartbeat);
            }
            Ask::Waiting { at_s, tries } if now_s - at_s >= ACK_WAIT_S => {
                if tries >= TRIES {
                    self.ask = Ask::Done;
                    self.window = Some((None, 0));
                    notices.push(LinkNotice::NoAnswer {
                        name: self.asked_name(),
                    });
                } else {
                    self.send_request(now_s, tries, out);
                }
            }
            _ => {}
        }
    }

    /// At the stop: the frame that gives the autopilot its default rate back, when one was
    /// asked for and not refused (no answer may still have changed it).
    pub fn stop(&mut self) -> Option<Vec<u8>> {
        let (_, id) = self.asked?;
        self.want_hz?;
        if self
            .answer
            .is_some_and(|r| r != MavResult::MAV_RESULT_ACCEPTED)
        {
            return None;
        }
        Some(self.interval_frame(id, 0.0, 0))
    }

    /// The message asked for, when one was.
    pub fn asked(&self) -> Option<ImuMessage> {
        self.asked.map(|(k, _)| k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::autopilot::{Answer, Autopilot, AutopilotConfig};
    use crate::wire::mavlink::MavlinkDecoder;
    use crate::wire::Decoder;
    use nalgebra::Vector3;

    /// The recorder's link and a simulated autopilot (200 Hz sensor, 50 Hz by default) side by
    /// side for `secs` seconds, in 10 ms steps; what the link said, and the samples per second
    /// in the last second.
    fn run(
        answer: Answer,
        want_hz: Option<f64>,
        secs: f64,
    ) -> (Vec<LinkNotice>, usize, Autopilot, Link) {
        let cfg = AutopilotConfig {
            default_rate_hz: Some(50.0),
            answer,
            ..AutopilotConfig::raw_counts()
        };
        let mut ap = Autopilot::new(cfg, 200.0);
        let mut link = Link::new(MavlinkConfig::default(), want_hz);
        let mut dec = MavlinkDecoder::new(MavlinkConfig::default());
        let mut notices = Vec::new();
        let mut last_second = 0;
        let steps = (secs * 100.0) as usize;
        let mut k = 0usize;
        for step in 0..steps {
            let now = step as f64 * 0.01;
            for _ in 0..2 {
                ap.sample(
                    k as f64 / 200.0,
                    &Vector3::new(0.0, 0.0, 8192.0),
                    &Vector3::zeros(),
                    25.0,
                );
                k += 1;
            }
            let mut samples = Vec::new();
            dec.feed(&ap.take(), &mut samples);
            if now >= secs - 1.0 {
                last_second += samples.len();
            }
            let mut out = Vec::new();
            link.on_events(now, dec.link_events(), &mut out, &mut notices);
            link.on_samples(now, samples.len(), dec.chosen(), &mut notices);
            link.tick(now, &mut out, &mut notices);
            for f in out {
                ap.hear(&f);
            }
        }
        (notices, last_second, ap, link)
    }

    #[test]
    fn an_accepted_request_changes_the_rate_and_is_given_back_at_the_stop() {
        let (notices, last, mut ap, mut link) = run(Answer::Accept, Some(200.0), 5.0);
        let said: Vec<String> = notices.iter().map(ToString::to_string).collect();
        assert_eq!(
            said[0],
            "asked the autopilot (system 1, component 1) for RAW_IMU at 200 Hz"
        );
        assert_eq!(said[1], "the autopilot accepted the RAW_IMU rate");
        let LinkNotice::Rate { hz, asked_hz, .. } = &notices[2] else {
            panic!("{said:?}");
        };
        assert!(
            (hz - 200.0).abs() < 2.0 && *asked_hz == Some(200.0),
            "{said:?}"
        );
        assert!(said[2].ends_with("(asked 200 Hz)"), "{said:?}");
        assert_eq!(said.len(), 3, "{said:?}");
        assert!((198..=202).contains(&last), "{last}");
        assert_eq!(ap.requests, [(27, 5000.0)], "one request, answered at once");
        ap.hear(&link.stop().expect("a rate was asked for"));
        assert_eq!(ap.rate_hz(), 50.0, "the default again");
    }

    #[test]
    fn a_refusal_or_silence_is_said_and_the_stream_rate_recorded() {
        let (notices, last, ap, mut link) = run(Answer::Refuse, Some(200.0), 5.0);
        assert_eq!(link.stop(), None, "refused: nothing to give back");
        let said: Vec<String> = notices.iter().map(ToString::to_string).collect();
        assert!(
            said[1].starts_with("the autopilot refused the RAW_IMU rate (MAV_RESULT_DENIED)"),
            "{said:?}"
        );
        assert_eq!(said[2], "RAW_IMU arrives at 50.0 Hz (asked 200 Hz)");
        assert_eq!((last, ap.requests.len()), (50, 1));

        let (notices, _, ap, mut link) = run(Answer::Silent, Some(200.0), 6.0);
        assert!(link.stop().is_some(), "unanswered: it may have changed it");
        let said: Vec<String> = notices.iter().map(ToString::to_string).collect();
        assert_eq!(
            ap.requests.len(),
            TRIES as usize,
            "asked again, then given up"
        );
        assert_eq!(said[1], "the autopilot did not answer 3 requests for the RAW_IMU rate: recording the rate it sends");
        assert!(
            said[2].starts_with("RAW_IMU arrives at 50.0 Hz"),
            "{said:?}"
        );
    }

    /// The recorder's heartbeat, request and restore, byte for byte as pymavlink writes them
    /// (tests/data/mavlink/make_link_frames.py).
    #[test]
    fn the_frames_sent_are_pymavlinks() {
        let mut link = Link::new(MavlinkConfig::default(), Some(200.0));
        let (mut out, mut notices) = (Vec::new(), Vec::new());
        link.tick(0.0, &mut out, &mut notices);
        link.on_events(
            0.1,
            vec![LinkEvent::Heartbeat {
                from: Origin {
                    system: 1,
                    component: 1,
                },
                autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                mav_type: MavType::MAV_TYPE_QUADROTOR,
            }],
            &mut out,
            &mut notices,
        );
        out.extend(link.stop());
        let sent: Vec<u8> = out.concat();
        assert_eq!(
            sent,
            include_bytes!("../../tests/data/mavlink/link_frames.bin"),
            "{sent:02x?}"
        );
    }

    #[test]
    fn without_a_rate_the_rate_is_said_and_nothing_is_sent() {
        let (notices, _, ap, mut link) = run(Answer::Accept, None, 3.0);
        let said: Vec<String> = notices.iter().map(ToString::to_string).collect();
        assert_eq!(
            said,
            ["RAW_IMU arrives at 50.0 Hz (--mavlink-rate HZ asks the autopilot for another)"]
        );
        assert!(ap.requests.is_empty());
        assert_eq!(link.stop(), None);
    }
}
