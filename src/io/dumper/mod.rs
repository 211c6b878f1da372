//! The IMUCalibDumper sample files: one file for the accelerometer, one for the gyroscope, one
//! sample a line, columns `timestamp_s x y z`.
//!
//! - Reading (`reading`): [`read_triad_file`], [`parse_triad`] and [`read_pair`] parse a file
//!   block by block, in parallel, into a [`TriadFile`] that maps every sample back to its source
//!   line; [`for_each_sample`] streams the samples without keeping them. Anything that is not
//!   four finite numbers is a [`FormatError::Parse`](crate::io::FormatError::Parse) naming the
//!   line and the field: nothing is skipped silently.
//! - Pairing (`pairing`): [`pair`], [`pair_owned`] and [`read_recording`] match the two files by
//!   timestamp into a [`Recording`](crate::sample::Recording), reporting what was dropped in a
//!   [`PairReport`].
//! - Coarse stamps ([`stamps`]): a logger whose stamps are coarser than its sample period
//!   (runs of equal stamps) gets its sample times rebuilt from the index and a fitted rate,
//!   before pairing would drop the repeats.
//! - One-file logs ([`table`]): a line per sample with both triads (`t,ax,ay,az,gx,gy,gz`, a
//!   header line, comma, semicolon, tab or space separated, extra columns, no time column),
//!   read into the two [`TriadFile`]s the two files give and paired as they are
//!   ([`read_imu_recording`]); written by the simulator, rewritten in place by `apply`.
//! - The magnetometer's file (`mag`): [`read_mag_file`], the same layout into a
//!   [`MagRecording`](crate::sample::MagRecording) (not paired: a magnetometer runs at its own
//!   rate).
//! - Writing (`writing`): [`write_triad`], [`format_line`] and [`write_recording_files`] write
//!   the layout (`\t<t>\t<x>\t<y>\t<z>\n`, 6-decimal timestamps, values that read back bit for
//!   bit) with hand-made number formatting; [`written_timestamp`] is what a reader gets back.
//!
//! Dependencies go one way: pairing uses reading and stamps; table uses reading, pairing and
//! writing; stamps and writing use neither (its tests read back what it wrote). This file only declares the parts and re-exports their public items, so every
//! `imu_dumper::io::dumper::X` path names the item wherever it lives.

mod mag;
mod pairing;
mod reading;
pub mod stamps;
pub mod table;
mod writing;

pub use mag::read_mag_file;
pub(crate) use pairing::pair_one_file;
pub use pairing::{pair, pair_owned, read_recording, PairReport, StampRebuild};
pub use reading::{for_each_sample, parse_triad, read_pair, read_triad_file, TriadFile};
pub use table::{
    for_each_imu_sample, read_imu_file, read_imu_recording, rewrite_imu_file, write_imu_table,
    ImuFile, LayoutProblem, TableLayout, TableOptions,
};
pub use writing::{format_line, write_recording_files, write_triad, written_timestamp};
