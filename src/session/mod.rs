//! A recording session as a person follows it: one state, built from the recorder's progress,
//! and its views.
//!
//! - [`view`]: the state ([`View`]: the live lines, the `STATUS=` line, the same facts as
//!   numbers) and the permanent lines ([`Note`]).
//! - [`tracker`]: builds the state from the recorder's [`Progress`](crate::recorder::Progress):
//!   the pose tracker, the guide, alerts, notices; triggers the stop of a complete session.
//! - [`guide`]: the guided part: the next pose, the live calibration, the stop rule.
//! - [`outlets`]: the views: the terminal display (or plain lines), the log, `STATUS=`, the
//!   watch socket.
//! - [`socket`]: the watch socket: protocol, publisher, where sockets live, the watcher's
//!   client.
//! - [`port`]: the session's port: the device's lock and the open that waits for it.
//! - [`summary`]: what a session says at its end, as lines.
//! - [`log`]: log lines of a session without the tracker, and the words of the wire notices.
//!
//! Layering: this layer uses `recorder`, `daemon`, `serial` and `calib`, none of which knows it.
//! Inside, `tracker` uses `guide`, `outlets`, `view` and `log`; `outlets` uses `view` and
//! `socket`; `socket` uses `view` (the state it sends); `port` uses `outlets` (to say it
//! waits). `view`, `guide`, `summary` and `log` use nothing of this folder but `view`.

pub mod guide;
pub mod log;
pub mod outlets;
pub mod port;
pub mod socket;
pub mod summary;
pub mod tracker;
pub mod view;

pub use outlets::Outlets;
pub use tracker::Tracker;
pub use view::{Note, View};
