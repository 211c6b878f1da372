//! The crash journal: an append-only binary file the recorder writes while it records, so that a
//! kill -9, a crash or a power cut loses at most the last second of samples.
//!
//! # Parts
//!
//! - `record`: the format, sans-I/O: the header, the 64-byte record, CRC-32, encoding and
//!   decoding ([`encode_header`], [`encode_record`], [`crc32`]).
//! - `read`: [`read_journal`] and [`decode_journal`], strict about the header and tolerant of a
//!   torn or damaged tail ([`JournalContents`], [`Damage`]).
//! - `writer`: where a journal lives ([`journal_path`]) and the recorder's [`JournalWriter`],
//!   which buffers, syncs and commits.
//! - `recovery`: [`recover`] turns the journal of an unfinished recording back into its files.
//! - `error`: [`JournalError`], shared by all of them.
//!
//! Dependencies go one way: `record` needs none of the others; `read` and `writer` build on it;
//! `recovery` uses `read` and the writer's path and lock. This file only declares the parts and
//! re-exports their public items, so every `imu_dumper::io::journal::X` path names the item
//! wherever it lives.
//!
//! # Durability contract
//!
//! - A clean stop loses nothing: the recorder writes the final files from its own samples
//!   ([`JournalWriter::commit`], or [`write_session_files`] then
//!   [`JournalWriter::finish_and_remove`]); the journal is removed only once they are durable.
//! - A kill -9 or crash of the recorder loses at most the samples still in the writer's buffer:
//!   fewer than [`FLUSH_RECORDS`] samples, and never more than one second of sample time, since
//!   [`JournalWriter::sync_if_due`] also hands the buffer to the kernel. (A panic that unwinds
//!   loses nothing: dropping the writer hands the buffer to the kernel.)
//! - A power cut or kernel crash loses at most the samples after the last fdatasync, which
//!   [`JournalWriter::sync_if_due`] does once the oldest unsynced sample is one second of *sample*
//!   time old. So at most about 1 s of samples (plus one sample period) is lost, however fast the
//!   samples arrive (a replay may run faster than real time). If the stream stalls, call
//!   [`JournalWriter::sync_now`]: sample time does not advance without samples.
//! - Whatever survives is checked: a record is returned only when its CRC-32 and its sequence
//!   number are right, so a torn or garbled tail is dropped and reported, never returned as a
//!   sample.
//!
//! - [`recover`] turns a journal back into the two files (and the magnetometer file when it
//!   holds readings), byte for byte what a clean stop would have written, never overwriting a
//!   file, and refuses the journal of a running recorder ([`JournalError::InUse`]).
//! - Magnetometer readings get the same guarantees: they are records of the same journal
//!   ([`JournalWriter::append_mag`]), synced with the samples.
//!
//! [`write_session_files`]: crate::io::durable::write_session_files

mod error;
mod read;
mod record;
mod recovery;
mod writer;

pub use error::JournalError;
pub use read::{decode_journal, read_journal, Damage, JournalContents};
pub use record::{
    crc32, encode_header, encode_mag_record, encode_record, DamageKind, JournalHeader, Record,
    FORMAT_VERSION, FORMAT_VERSION_1, MAGIC, MAX_PROVENANCE_BYTES, RECORD_BYTES,
};
pub use recovery::{recover, recover_with_mag, JournalFate, Recovered};
pub use writer::{
    find_journal, journal_path, JournalStats, JournalWriter, FLUSH_RECORDS, SYNC_INTERVAL_S,
};
