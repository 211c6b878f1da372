//! What every decoder shares: the sans-I/O [`Decoder`] trait, the [`WireSample`] it produces and
//! the [`DecodeStats`] it keeps.
//!
//! The invariants every decoder keeps (never panics, split invariance, bounded memory, raw units,
//! counters that only grow) are listed in the [`wire`](super) module doc; this file is their
//! contract in types.

use std::fmt;

use super::mavlink::event::LinkEvent;
use super::mavlink::kind::ImuMessage;

/// One decoded reading in raw sensor units (whatever the device sends: counts or SI), with the
/// device timestamp when the format carries one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WireSample {
    /// Device clock in seconds, converted from the format's unit; `None` when the format has no
    /// timestamp (the recorder then stamps samples with its own clock).
    pub device_time_s: Option<f64>,
    /// Accelerometer x, y, z as sent.
    pub acc: [f64; 3],
    /// Gyroscope x, y, z as sent.
    pub gyr: [f64; 3],
    /// Sensor temperature in degrees Celsius, when the format carries one.
    pub temperature_c: Option<f64>,
    /// Magnetometer x, y, z as sent, when this sample carries a reading. Magnetometers often
    /// run slower than the accelerometer: formats that send them in frames of their own attach
    /// each reading to the next IMU sample, whose timestamp it takes; a text line without the
    /// magnetometer columns (or with `_` in them) has `None`.
    pub mag: Option<[f64; 3]>,
}

/// What a decoder has seen so far; every field counts up from zero and never goes down.
#[derive(Default, Debug, Clone, PartialEq, Eq)]
pub struct DecodeStats {
    /// Samples pushed to `out`.
    pub samples: u64,
    /// Bytes fed, whatever became of them.
    pub bytes: u64,
    /// Text lines that were not a sample: banners, header lines, corrupt lines, wrong field
    /// counts, non-numbers, non-finite numbers. Blank lines are not counted.
    pub skipped_lines: u64,
    /// Text lines longer than the bound, dropped up to their newline.
    pub overlong_lines: u64,
    /// Binary frames whose header looked right but whose checksum did not match.
    pub checksum_errors: u64,
    /// Garbage bytes skipped while searching for a frame start.
    pub resync_bytes: u64,
    /// Halves of a sample that never found their other half (e.g. `0x51` without `0x52`).
    pub incomplete_pairs: u64,
    /// Binary frames of messages the format's definitions do not know (another MAVLink
    /// dialect), skipped whole.
    pub other_frames: u64,
}

/// What a decoder that chooses its format from the bytes (`--format auto`) recognised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detected {
    /// ASCII lines of numbers; `fields` is the most common count of numbers a line.
    TextLines {
        /// Numbers a line.
        fields: usize,
    },
    /// WitMotion binary frames.
    Witmotion,
    /// MAVLink frames; with the IMU message followed once one has arrived (the sniffer tells
    /// the framing only: `None`).
    Mavlink(Option<ImuMessage>),
}

/// `text lines of 7 numbers`, `WitMotion frames`, `MAVLink RAW_IMU messages`.
impl fmt::Display for Detected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Detected::TextLines { fields } => write!(f, "text lines of {fields} numbers"),
            Detected::Witmotion => f.write_str("WitMotion frames"),
            Detected::Mavlink(None) => f.write_str("MAVLink frames"),
            Detected::Mavlink(Some(k)) => write!(f, "MAVLink {k} messages"),
        }
    }
}

/// A sans-I/O decoder: bytes in, samples and counted errors out.
pub trait Decoder: Send {
    /// Feed bytes; push every completed sample to `out`. Never panics, whatever the bytes.
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<WireSample>);
    /// Counters so far.
    fn stats(&self) -> &DecodeStats;
    /// Short name for logs and reports ("text", "witmotion").
    fn name(&self) -> &'static str;
    /// Datasheet scales as initial guesses for the calibration, if the format implies them:
    /// (acc SI per count, gyr rad/s per count).
    fn nominal_scales(&self) -> Option<(f64, f64)> {
        None
    }
    /// For a decoder that chooses its format from the bytes: what it chose, once it has (it never
    /// changes its mind). `None` before that, and always for a decoder of one fixed format.
    fn detected(&self) -> Option<Detected> {
        None
    }
    /// What a two-way link (MAVLink) said besides samples since the last call, for the
    /// recorder's rate request; always empty for a stream that only sends samples.
    fn link_events(&mut self) -> Vec<LinkEvent> {
        Vec::new()
    }
}
