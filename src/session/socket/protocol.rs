//! The watch protocol: what a session says on its socket, one JSON object per line.
//!
//! A watcher connects and reads; it never writes (anything it sends is read and dropped). The
//! session says, in order:
//!
//! 1. [`Message::Hello`]: the schema name and [`VERSION`], who the session is;
//! 2. [`Message::State`]: the whole current state (the [`View`] and the newest permanent lines),
//!    so a watcher that attaches mid-session sees everything at once;
//! 3. then, as they happen: [`Message::Line`] (a permanent line, numbered), [`Message::View`]
//!    (the live state, at most every 100 ms), [`Message::HoldComplete`];
//!    a watcher that fell behind by more than the session keeps gets a fresh `State` instead of
//!    what it missed, with the count of lines it missed;
//! 4. [`Message::End`]: the summary and the exit status; the session then closes the socket.
//!
//! A session that has no room for another watcher says [`Message::Refused`] and closes.
//!
//! Invariants: every message is one line of JSON with a `type` field; `seq` of lines rises by
//! one; [`VERSION`] changes whenever a field changes meaning or goes away (new fields may be
//! added within a version, and readers ignore fields they do not know). The schema is
//! docs/watch.schema.json; tests/watch.rs checks real sessions' output against it.

use serde::{Deserialize, Serialize};

use crate::session::view::View;

/// The protocol's name, in every hello.
pub const SCHEMA: &str = "imu-dumper-watch";
/// The protocol's version, in every hello.
pub const VERSION: u32 = 1;

/// Who the session is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// [`SCHEMA`].
    pub schema: String,
    /// [`VERSION`].
    pub version: u32,
    /// The recorder's version (`imu-dumper --version`).
    pub tool_version: String,
    /// The session's name: the service instance (`imu0` for `imu-dumper@imu0`), or the
    /// device's name for a `record` run by hand.
    pub instance: String,
    pub pid: u32,
    /// The serial port as given.
    pub port: String,
    /// When the session started, seconds since 1970 (UTC).
    pub started_unix_s: u64,
}

impl Hello {
    pub fn new(instance: &str, port: &str, started_unix_s: u64) -> Self {
        Self {
            schema: SCHEMA.to_string(),
            version: VERSION,
            tool_version: env!("CARGO_PKG_VERSION").to_string(),
            instance: instance.to_string(),
            pid: std::process::id(),
            port: port.to_string(),
            started_unix_s,
        }
    }
}

/// A permanent line of the session.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Line {
    /// 1 for the session's first line, then one more each.
    pub seq: u64,
    pub text: String,
}

/// How the session ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct End {
    /// What `record` prints at its end: samples and files, the calibration's figures, the
    /// targets missed.
    pub summary: Vec<String>,
    /// The recorder's exit status (0: a complete session; docs/options-and-formats.md lists
    /// the others).
    pub exit_status: u8,
    /// The error that ended it, when one did.
    pub error: Option<String>,
}

/// One line of the protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Message {
    Hello(Hello),
    /// No room for another watcher; the socket closes.
    Refused {
        reason: String,
    },
    /// The whole current state: the live view and the newest permanent lines (oldest first).
    State {
        view: View,
        lines: Vec<Line>,
        /// Lines this watcher did not get (it fell behind, or attached after them and they are
        /// older than those kept).
        missed: u64,
    },
    /// The live state changed.
    View {
        view: View,
    },
    Line(Line),
    /// A hold is complete: time to turn to the next pose.
    HoldComplete {
        pose: usize,
    },
    End(End),
}

impl Message {
    /// The line to send: JSON and a newline.
    pub fn to_line(&self) -> String {
        // A message holds only strings, numbers and options: serialising cannot fail.
        let mut s = serde_json::to_string(self).unwrap_or_default();
        s.push('\n');
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/watch.schema.json, which documents the protocol.
    fn schema() -> jsonschema::Validator {
        let text = include_str!("../../../docs/watch.schema.json");
        let v: serde_json::Value = serde_json::from_str(text).expect("the schema is JSON");
        jsonschema::validator_for(&v).expect("a valid schema")
    }

    /// States with the live accuracy: with the magnetometer's figures, and before them.
    fn with_accuracy() -> Vec<Message> {
        use crate::calib::live::{LiveFigures, MagLive, SensorSigma};
        use crate::session::view::Accuracy;
        let f = LiveFigures {
            acc: Ok(SensorSigma {
                scale_ppm: Some(62.0),
                misalignment_deg: Some(0.004),
            }),
            gyr: Err("3 of 8 pose changes".into()),
            undetermined: Vec::new(),
        };
        let mag = MagLive {
            poses: 16,
            left_out: 2,
            field_dirs: Vec::new(),
            coverage: 0.21,
            rotation_deg: Some(0.012),
        };
        [Some(Ok(mag)), Some(Err("9 of 12 poses".to_string())), None]
            .into_iter()
            .map(|m| {
                let mut view = View::starting("");
                let t = crate::recorder::target::Targets::default();
                view.accuracy = Some(Accuracy::of(14, &f, m.as_ref(), &t));
                Message::State {
                    view,
                    lines: Vec::new(),
                    missed: 0,
                }
            })
            .collect()
    }

    #[test]
    fn each_message_is_one_line_with_its_type_and_fits_the_schema() {
        let msgs = [
            Message::Hello(Hello::new("imu0", "/dev/imu0", 1_766_000_000)),
            Message::Refused {
                reason: "16 watchers".into(),
            },
            Message::State {
                view: View::starting("opening /dev/imu0"),
                lines: vec![Line {
                    seq: 1,
                    text: "pose 1/40 captured\nwith a newline".into(),
                }],
                missed: 0,
            },
            Message::HoldComplete { pose: 3 },
            Message::End(End {
                summary: vec!["recording: 10 samples".into()],
                exit_status: 0,
                error: None,
            }),
            Message::End(End {
                summary: Vec::new(),
                exit_status: 69,
                error: Some("/dev/imu0: no device after 5 s".into()),
            }),
            Message::Line(Line {
                seq: 2,
                text: "device unplugged".into(),
            }),
        ];
        let validator = schema();
        for m in msgs.into_iter().chain(with_accuracy()) {
            let line = m.to_line();
            let errors: Vec<String> = validator
                .iter_errors(&serde_json::from_str(&line).expect("json"))
                .map(|e| e.to_string())
                .collect();
            assert!(errors.is_empty(), "{line}: {errors:?}");
            assert_eq!(line.matches('\n').count(), 1, "{line}");
            assert!(line.ends_with('\n'));
            let v: serde_json::Value = serde_json::from_str(&line).expect("json");
            assert!(v["type"].is_string());
            let back: Message = serde_json::from_str(&line).expect("parse");
            assert_eq!(back, m);
        }
        // A session from before the magnetometer's figures: read as without a magnetometer.
        let Some(Message::State { view, .. }) = with_accuracy().into_iter().next() else {
            unreachable!()
        };
        let mut v = serde_json::to_value(&view).expect("json");
        v["accuracy"]
            .as_object_mut()
            .expect("accuracy")
            .remove("mag");
        assert!(validator
            .is_valid(&serde_json::json!({"type": "state", "view": v, "lines": [], "missed": 0})));
        let back: View = serde_json::from_value(v).expect("an older view");
        assert_eq!(back.accuracy.and_then(|a| a.mag), None);
        let hello = Message::Hello(Hello::new("imu0", "/dev/imu0", 5)).to_line();
        let mut v: serde_json::Value = serde_json::from_str(&hello).expect("json");
        v["version"] = serde_json::json!(VERSION + 1);
        assert!(
            !validator.is_valid(&v),
            "the schema is of this version only"
        );
        let v: serde_json::Value = serde_json::from_str(&hello).expect("json");
        assert_eq!(v["type"], "hello");
        assert_eq!(v["schema"], SCHEMA);
        assert_eq!(v["version"], VERSION);
    }
}
