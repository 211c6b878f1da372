//! The live recorder and the parts it is built from: sample timestamps, the pose tracker, the
//! terminal display, and the pipeline that ties them to the serial port and the files.
//!
//! - [`timebase`]: sample timestamps from device clocks (unwrapped) or smoothed host time.
//! - [`poses`]: the pose tracker, a pure state machine driven by sample timestamps.
//! - [`guide`]: which pose to take next, as a turn a person can follow, and a text map of the
//!   gravity directions so far; pure.
//! - [`display`]: the terminal display of the tracker (in-place redraw, plain log fallback).
//! - [`wirecheck`]: whether the wire settings fit the bytes, said while the person waits (the
//!   diagnosis of a stream that decodes to nothing, the choice of `--format auto`); pure.
//! - [`link`]: the recorder's side of a MAVLink link: the rate request, its answer, the rate
//!   received, other IMU messages; pure.
//! - [`pipeline`]: the recorder itself ([`record`]): reader thread, decoder, timestamps,
//!   lossless stop, calibration hand-off.
//! - [`progress`]: [`Progress`], what the pipeline tells the side that follows it.
//! - [`journaling`]: the crash journal on the reader thread (appends, syncs, failure, catch-up).
//! - [`store`]: the writes of a stop behind a trait ([`store::Store`]): the files where asked,
//!   the fallback files, what the journal holds; and what they write ([`store::Recorded`]:
//!   samples and magnetometer readings).
//! - [`saving`]: the stop's write when the storage fails: retries, the fallback folder, and the
//!   count of what was lost when nothing works.
//! - [`live`]: the live calibration of the session so far, after each pose, on a worker thread.
//! - [`target`]: the accuracy targets, the stop rule and the words for the live figures; pure.
//!
//! Layering: this folder uses the lower layers (`wire`, `serial`, `io`, `calib`, `daemon`) and
//! none of them knows it. Inside, [`pipeline`] uses [`timebase`], [`wirecheck`], [`link`],
//! [`journaling`], [`store`] and [`saving`]; [`journaling`] uses [`progress`] and [`store`];
//! [`saving`] uses [`store`]; [`progress`] carries [`saving`]'s and [`wirecheck`]'s messages;
//! [`display`] uses [`poses`] and [`wirecheck`]; [`wirecheck`]'s notices carry [`link`]'s;
//! [`live`] uses only `calib`, [`target`] only `calib::live`. [`timebase`], [`poses`],
//! [`guide`], [`target`], [`wirecheck`] and [`link`] are pure (no port, no clock, no terminal)
//! and otherwise use nothing of each other, so each is tested and replayed on its own. The
//! binary drives the tracker and the display from the pipeline's [`Progress`] messages. This
//! file only declares and re-exports.

pub mod display;
pub mod guide;
pub mod journaling;
pub mod link;
pub mod live;
pub mod pipeline;
pub mod poses;
pub mod progress;
pub mod saving;
pub mod store;
pub mod target;
pub mod timebase;
pub mod wirecheck;

pub use pipeline::{record, RecordError, RecordOptions, RecordOutcome};
pub use progress::Progress;
pub use saving::{SaveError, SavePolicy, WriteTrouble};
pub use store::{Recorded, SessionPaths};
