//! One-file IMU logs: a line per sample holding both triads (`t,ax,ay,az,gx,gy,gz`, often with
//! a header line, more columns, or no time column), as most loggers write them.
//!
//! Reading gives what the two-file dumper format gives after reading: a
//! [`TriadFile`](super::TriadFile) per triad, both named for the one file and mapping every
//! sample to its line, so that pairing, the coarse-stamp rebuild ([`super::stamps`]), duplicate
//! and repeated-line handling and every warning are shared ([`read_imu_recording`] pairs them
//! with `pair_one_file`).
//!
//! # The layout
//!
//! - Columns: [`TableOptions::columns`] (`record`'s `--columns` names: `t`, `ax`..`gz`, `temp`,
//!   `_`; a first line where a column they read is not a number is a header, not read), else a
//!   header line (the first line that is not numbers only) whose names are recognised ([`role_of`]: case-insensitive,
//!   quotes, surrounding blanks and a unit in brackets or parentheses ignored), else, with a
//!   first line of numbers only, `t,ax,ay,az,gx,gy,gz` for 7 or more fields (the others skipped)
//!   and `ax,ay,az,gx,gy,gz` (no time) for exactly 6. A `#` comment line just before the first
//!   sample (EuRoC's `#timestamp [ns],w_RS_S_x [rad s^-1],...`) is the header when its names
//!   give every column. Columns whose names are not recognised are skipped (they need not be
//!   numbers) and listed in one warning; a column the calibration needs that is missing, or
//!   two columns that claim one role, is a [`LayoutProblem`] naming the header line.
//! - Separator: comma, semicolon, tab or spaces, from the first sample line (a comma if it has
//!   one, else a semicolon, else a tab, else spaces), the same on every line. Runs of spaces,
//!   and runs of tabs, are one separator; comma and semicolon fields are trimmed, and a field in
//!   double quotes is read without them.
//! - Time: in [`TableOptions::time_unit`], default the unit the time column's header names
//!   (`time [ms]`, `timestamp_ns`; ROS's `%time` and `field.header.stamp` are nanoseconds), else
//!   seconds. Integer nanoseconds are split exactly before they become seconds. A file without a
//!   time column takes [`TableOptions::rate_hz`]: sample `i` is at `i / rate` s; a rate with a
//!   time column is refused, since it would contradict the stamps.
//! - Blank lines and `#` comment lines are skipped; gzip is read as it is decompressed
//!   ([`crate::io::input`]).
//!
//! Invariants: the file is read in line-aligned blocks
//! ([`LineBlocks`](crate::io::input::LineBlocks)) and never held whole (only the parsed samples
//! stay); every error names the file and the 1-based line, and a field error names the column
//! by number and name and what was expected
//! ([`FormatError::Column`](crate::io::FormatError::Column)); nothing that is not a blank or
//! comment line is skipped silently.
//!
//! Writing: [`write_imu_table`] writes a recording as `t,ax,ay,az,gx,gy,gz` with a header
//! (the simulator's one-file output), with the dumper's number spellings, so a file read back
//! gives the same values bit for bit; [`rewrite_imu_file`] replaces the triads of every sample
//! line of a log and passes every other byte through (`apply`).
//!
//! # Parts
//!
//! - `fields`: the text of one line: [`Separator`], the fields as trimmed byte ranges, a field
//!   read as a number or a time (quotes dropped, integer nanoseconds split exactly).
//! - `names`: what a column holds ([`Role`]) and what a header name says it holds
//!   ([`role_of`]), with the list of recognised names the messages quote.
//! - `layout`: [`TableOptions`], [`TableLayout`], [`LayoutSource`], [`LayoutProblem`], and the
//!   decision from `--columns`, a header line, a comment header or the field count.
//! - `parse`: sample lines into the two triads, block by block in parallel, and the readers
//!   [`read_imu_file`] ([`ImuFile`]), [`read_imu_recording`] and [`for_each_imu_sample`].
//! - `write`: [`write_imu_table`] (the simulator) and [`rewrite_imu_file`] ([`Rewritten`],
//!   `apply`).
//!
//! Dependencies go one way: `layout` uses `fields` and `names`; `parse` uses all three; `write`
//! uses `parse` (its line parser and block driver, so the rewrite reads a line exactly as the
//! reader does) and `layout`. This file only declares the parts and re-exports their public
//! items, so every `imu_dumper::io::dumper::table::X` path names the item wherever it lives.

mod fields;
mod layout;
mod names;
mod parse;
#[cfg(test)]
mod test_util;
mod write;

pub use fields::Separator;
pub use layout::{LayoutProblem, LayoutSource, TableLayout, TableOptions};
pub use names::{role_of, Role};
pub use parse::{for_each_imu_sample, read_imu_file, read_imu_recording, ImuFile};
pub use write::{rewrite_imu_file, write_imu_table, Rewritten};
