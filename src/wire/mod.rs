//! Sans-I/O decoders for the serial wire formats an IMU speaks.
//!
//! The recorder reads bytes from a serial port (or a pty, or a file) on its own thread and hands
//! them to a [`Decoder`]; the decoder turns them into [`WireSample`]s and counts what it had to
//! throw away in [`DecodeStats`]. Decoders never read, write, sleep or look at a clock, so tests
//! drive them with plain byte slices, and supporting a new format means adding one file here and
//! one variant to [`WireFormat`].
//!
//! # Formats
//!
//! - [`text`]: ASCII lines of numbers as Arduino/ESP32 sketches print them, columns named by a
//!   spec such as `t,ax,ay,az,gx,gy,gz` ([`TextConfig`]).
//! - [`witmotion`]: WitMotion / HiWonder 11-byte binary frames, a `0x51` acceleration frame and
//!   a `0x52` angular-rate frame making one sample ([`WitmotionConfig`]).
//!
//! # Use
//!
//! ```
//! use imu_dumper::wire::{decoder, TextConfig, TimeUnit, WireFormat};
//! # fn main() -> Result<(), imu_dumper::wire::WireConfigError> {
//! let format = WireFormat::Text(TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Ms)?);
//! let mut d = decoder(&format);
//! let mut samples = Vec::new();
//! // A banner, then a line torn across two reads.
//! d.feed(b"MPU9250 ready\r\n1000,12,-5,16384,", &mut samples);
//! d.feed(b"1,2,3\r\n", &mut samples);
//! assert_eq!(samples.len(), 1);
//! assert_eq!(samples[0].device_time_s, Some(1.0));
//! assert_eq!(samples[0].acc, [12.0, -5.0, 16384.0]);
//! assert_eq!(d.stats().skipped_lines, 1);
//! # Ok(())
//! # }
//! ```
//!
//! # Invariants every decoder keeps
//!
//! - **Never panics**, whatever the bytes: corrupt input is skipped and counted, never fatal.
//! - **Split invariance**: the samples and the counters after feeding a byte stream depend only
//!   on the concatenated bytes, not on how they were cut into `feed` calls. Bytes that may still
//!   become part of a sample (a line without its newline, a frame without its tail) are held back
//!   until the next `feed`; nothing is flushed or counted on a guess.
//! - **Bounded memory**: a decoder holds at most one unfinished line or frame (a few hundred bytes
//!   at most), whatever the input.
//! - **Raw units**: values are what the device sent (counts or SI, per format); scaling belongs to
//!   the calibration, which may start from [`Decoder::nominal_scales`].
//! - **Honest counters**: [`DecodeStats::bytes`] is every byte fed, [`DecodeStats::samples`] every
//!   sample pushed; counters only grow.

pub mod text;
pub mod witmotion;

pub use text::{encode_text_line, Column, TextConfig, TextDecoder, TimeUnit, MAX_LINE_BYTES};
pub use witmotion::{
    encode_witmotion_frame, encode_witmotion_pair, WitmotionConfig, WitmotionDecoder,
};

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
}

/// Which wire format to decode, with its options.
#[derive(Debug, Clone, PartialEq)]
pub enum WireFormat {
    /// ASCII lines of numbers.
    Text(TextConfig),
    /// WitMotion / HiWonder binary frames.
    Witmotion(WitmotionConfig),
}

/// A fresh decoder for `format`.
pub fn decoder(format: &WireFormat) -> Box<dyn Decoder> {
    match format {
        WireFormat::Text(config) => Box::new(TextDecoder::new(config.clone())),
        WireFormat::Witmotion(config) => Box::new(WitmotionDecoder::new(config.clone())),
    }
}

/// A wire format option that cannot work, with what to write instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireConfigError {
    /// The column spec has no names at all.
    #[error("empty column spec: name the columns in order, e.g. `t,ax,ay,az,gx,gy,gz`")]
    EmptyColumns,
    /// Two commas in a row, or a leading/trailing comma.
    #[error(
        "empty column name at position {position} in `{spec}`: \
         use `_` for a column to ignore"
    )]
    EmptyColumnName {
        /// 1-based position of the empty name.
        position: usize,
        /// The spec as given.
        spec: String,
    },
    /// A name that is not a column.
    #[error(
        "unknown column `{name}` at position {position} in `{spec}`: \
         expected t, ax, ay, az, gx, gy, gz, temp or _"
    )]
    UnknownColumn {
        /// The name as given.
        name: String,
        /// 1-based position of the name.
        position: usize,
        /// The spec as given.
        spec: String,
    },
    /// A column other than `_` named twice.
    #[error("column `{name}` appears more than once in `{spec}`: each column may appear once")]
    DuplicateColumn {
        /// The repeated column.
        name: &'static str,
        /// The spec as given.
        spec: String,
    },
    /// Some of ax..gz are missing.
    #[error(
        "column spec `{spec}` lacks {missing}: ax, ay, az, gx, gy and gz must each appear once"
    )]
    MissingColumns {
        /// The missing names, comma separated.
        missing: String,
        /// The spec as given.
        spec: String,
    },
    /// More columns than a line within the length bound can hold.
    #[error(
        "column spec `{spec}` has {count} columns, more than the {max} that fit in a \
         {line_bytes}-byte line"
    )]
    TooManyColumns {
        /// Columns in the spec.
        count: usize,
        /// The most a line can carry.
        max: usize,
        /// The line length bound.
        line_bytes: usize,
        /// The spec as given.
        spec: String,
    },
    /// A time unit other than s, ms or us.
    #[error("unknown time unit `{0}`: expected s, ms or us")]
    UnknownTimeUnit(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factory_builds_each_format() -> Result<(), WireConfigError> {
        let text = decoder(&WireFormat::Text(TextConfig::parse(
            "ax,ay,az,gx,gy,gz",
            TimeUnit::S,
        )?));
        assert_eq!(text.name(), "text");
        assert_eq!(text.nominal_scales(), None);
        let wit = decoder(&WireFormat::Witmotion(WitmotionConfig::default()));
        assert_eq!(wit.name(), "witmotion");
        assert!(wit.nominal_scales().is_some());
        Ok(())
    }

    #[test]
    fn boxed_decoder_decodes_through_the_trait() -> Result<(), WireConfigError> {
        let mut d = decoder(&WireFormat::Text(TextConfig::parse(
            "ax,ay,az,gx,gy,gz",
            TimeUnit::S,
        )?));
        let mut out = Vec::new();
        d.feed(b"1,2,3,4,5,6\n", &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(d.stats().samples, 1);
        assert_eq!(d.stats().bytes, 12);
        Ok(())
    }

    #[test]
    fn decoders_are_send() {
        fn is_send<T: Send>() {}
        is_send::<Box<dyn Decoder>>();
        is_send::<TextDecoder>();
        is_send::<WitmotionDecoder>();
    }
}
