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
//!   spec such as `t,ax,ay,az,gx,gy,gz` or, with a magnetometer, `t,ax,ay,az,gx,gy,gz,mx,my,mz`
//!   ([`TextConfig`]).
//! - [`witmotion`]: WitMotion / HiWonder 11-byte binary frames, a `0x51` acceleration frame and
//!   a `0x52` angular-rate frame making one sample, a `0x54` magnetic-field frame attached to
//!   the next ([`WitmotionConfig`]).
//! - [`mavlink`]: MAVLink v1/v2 frames of a flight controller and their IMU messages
//!   ([`mavlink::MavlinkConfig`]), with the link events the recorder's rate request hears
//!   ([`mavlink::LinkEvent`]).
//! - [`auto`]: any of them, recognised from the first bytes ([`AutoConfig`]): `--format auto`.
//!
//! # Layout
//!
//! - [`decode`]: what every decoder shares: the [`Decoder`] trait, [`WireSample`] and
//!   [`DecodeStats`].
//! - [`columns`]: the column layout of text lines ([`TextConfig`], [`Column`], [`TimeUnit`]),
//!   pure configuration; it depends on nothing here.
//! - [`text`], [`witmotion`] and [`mavlink`] (its framing, its IMU messages, its scan for the
//!   sniffer): one decoder (and encoder, for tests and the simulator) each; they depend on
//!   [`decode`] only (and [`text`] on [`columns`]).
//! - [`sniff`]: what a byte stream looks like (text lines, WitMotion frames, MAVLink frames,
//!   none), from the rules of [`text`], [`witmotion`] and [`mavlink`]; the verdict `auto` acts
//!   on.
//! - [`auto`]: the decoder that holds the first bytes until [`sniff`] decides, then decodes them
//!   as [`text`], [`witmotion`] or [`mavlink`] would.
//! - [`factory`]: [`WireFormat`] and [`decoder`], the one place that knows every format.
//! - [`diagnose`]: why bytes decode to nothing, in plain words with the option to try
//!   ([`Diagnosis`]), from a [`WireFormat`], the counters and a [`sniff::Sniffer`].
//!
//! This file only declares the parts and re-exports their main items.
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
//!   at most), whatever the input; `auto` holds at most [`auto::HOLD_LIMIT`] bytes until it has
//!   chosen.
//! - **Raw units**: values are what the device sent (counts or SI, per format); scaling belongs to
//!   the calibration, which may start from [`Decoder::nominal_scales`]. The same holds for a
//!   magnetometer reading ([`WireSample::mag`]), which rides on the IMU sample it came with (or,
//!   sent in a message of its own, the next one) and is delivered once.
//! - **Honest counters**: [`DecodeStats::bytes`] is every byte fed, [`DecodeStats::samples`] every
//!   sample pushed; counters only grow.

pub mod auto;
pub mod columns;
pub mod decode;
pub mod diagnose;
pub mod factory;
pub mod mavlink;
pub mod sniff;
pub mod text;
pub mod witmotion;

pub use auto::{AutoConfig, AutoDecoder};
pub use decode::{DecodeStats, Decoder, Detected, WireSample};
pub use diagnose::Diagnosis;
pub use factory::{decoder, WireFormat};
pub use text::{
    encode_text_line, Column, TextConfig, TextDecoder, TimeUnit, WireConfigError, MAX_LINE_BYTES,
};
pub use witmotion::{
    encode_witmotion_frame, encode_witmotion_mag_frame, encode_witmotion_pair, WitmotionConfig,
    WitmotionDecoder,
};
