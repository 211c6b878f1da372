//! The crash journal: an append-only binary file the recorder writes while it records, so that a
//! kill -9, a crash or a power cut loses at most the last second of samples.
//!
//! # Where
//!
//! `<acc file name>.journal` in the accelerometer file's folder ([`journal_path`]): recording to
//! `run1/acc.txt` journals to `run1/acc.txt.journal`. One journal per recording; a journal that
//! is present when a recording starts belongs to a recording that did not finish.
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
//! [`recover`] turns a journal back into the two files, byte for byte what a clean stop would
//! have written (it calls [`write_session_files`] with the journal's samples), never
//! overwriting a file, then removes the journal. A target that already holds exactly those
//! bytes (a clean stop killed between its two file moves) counts as done, so such a recording
//! is not stuck. The writer holds an exclusive lock on its journal for as long as it lives (the
//! kernel drops it with the process, kill -9 included), and [`recover`] refuses a locked
//! journal ([`JournalError::InUse`]).
//!
//! # Format (version 1, little-endian)
//!
//! Header, created complete (written to a temporary file, synced, then linked into place, so a
//! journal never exists with a partial header):
//!
//! | offset | bytes | field |
//! | --- | --- | --- |
//! | 0 | 8 | magic `IMUDJRNL` |
//! | 8 | 4 | format version, u32 (1) |
//! | 12 | 4 | header length `H` in bytes, u32: the offset of the first record, a multiple of 64 |
//! | 16 | 4 | record length, u32 (64) |
//! | 20 | 4 | flags, u32 (0) |
//! | 24 | 8 | start wall time, i64 nanoseconds since the Unix epoch (UTC) |
//! | 32 | 4 + n | accelerometer target path: u32 length, then the bytes (absolute) |
//! |  | 4 + n | gyroscope target path, the same way |
//! |  | 4 + n | provenance: u32 length, then UTF-8 (free-form; JSON by convention) |
//! |  |  | zero padding up to `H - 4` |
//! | H - 4 | 4 | CRC-32 of bytes `0 .. H - 4` |
//!
//! Then records of 64 bytes each, record `i` at `H + 64 i` (records never straddle a 4 KiB
//! page, so a torn page write damages whole records):
//!
//! | offset | bytes | field |
//! | --- | --- | --- |
//! | 0 | 8 | `t_s`, f64 bits |
//! | 8 | 24 | accelerometer x, y, z, f64 bits |
//! | 32 | 24 | gyroscope x, y, z, f64 bits |
//! | 56 | 4 | sequence number: `i` modulo 2^32, u32 |
//! | 60 | 4 | CRC-32 of bytes 0 .. 60 |
//!
//! CRC-32 is the IEEE polynomial (as zlib, PNG and Ethernet; `crc32("123456789") = 0xCBF43926`).
//!
//! # Reading a damaged journal
//!
//! [`read_journal`] is strict about the header (any defect is [`JournalError::BadHeader`] naming
//! the file) and tolerant of the records: it returns every record up to the first one that is
//! incomplete, fails its CRC or carries the wrong sequence number, and reports the bytes from
//! there on as `torn_bytes` with a [`Damage`] description. It never skips a bad record to
//! return the ones after it. When intact records follow the bad one (a flipped bit in the
//! middle, or out-of-order writeback before a power cut) [`Damage::intact_records_after`] says
//! how many, and [`recover`] keeps the journal as `<journal>.damaged` instead of removing it.

use std::fs::{self, File};
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use nalgebra::Vector3;

use super::durable::{
    self, create_dir_all_durable, fsync_dir, parent_dir, write_session_files,
    write_session_files_with, DurableError, Existing, Step,
};
use crate::sample::Sample;

/// The first 8 bytes of every journal.
pub const MAGIC: [u8; 8] = *b"IMUDJRNL";
/// The format version this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Bytes per record.
pub const RECORD_BYTES: usize = 64;
/// Records the writer buffers before handing them to the kernel (16 KiB).
pub const FLUSH_RECORDS: usize = 256;
/// Sample time after which the oldest unsynced sample is synced, seconds.
pub const SYNC_INTERVAL_S: f64 = 1.0;
/// Upper bound on the provenance text.
pub const MAX_PROVENANCE_BYTES: usize = 1 << 20;

/// Fixed part of the header before the variable fields.
const FIXED_HEADER: usize = 32;
/// Payload bytes of a record covered by its CRC (everything but the CRC).
const RECORD_PAYLOAD: usize = RECORD_BYTES - 4;
/// Header lengths above this are treated as garbage rather than allocated.
const MAX_HEADER_BYTES: usize = 64 << 20;

/// Everything that can go wrong with a journal.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JournalError {
    /// The operating system refused a step; the reason is the `source`.
    #[error("{step} {}", path.display())]
    Io {
        step: Step,
        path: PathBuf,
        #[source]
        source: io::Error,
    },

    /// A journal is already there when a recording starts.
    #[error(
        "{}: a journal exists: an earlier recording did not finish; recover it \
         (`imu-dumper recover`) or move it away",
        path.display()
    )]
    Exists { path: PathBuf },

    /// The file is not a journal this build can read. Never tolerated: without a header the
    /// records cannot be trusted.
    #[error("{}: {reason}", path.display())]
    BadHeader { path: PathBuf, reason: String },

    /// Another process (a running recorder) holds the journal.
    #[error("{}: the journal is in use by a running recorder", path.display())]
    InUse { path: PathBuf },

    /// [`recover`] found no journal.
    #[error("no journal for {} (looked for {})", given.display(), looked_for.display())]
    NoJournal { given: PathBuf, looked_for: PathBuf },

    /// A sample the files could not hold; refused at `append` rather than at shutdown.
    #[error(
        "sample {index} (t = {t_s} s) has a NaN or infinite value, which the files cannot hold"
    )]
    NotFinite { index: u64, t_s: f64 },

    /// The provenance text is unreasonably long.
    #[error("the provenance is {len} bytes; at most {MAX_PROVENANCE_BYTES} are allowed")]
    ProvenanceTooLong { len: usize },

    /// Writing the final files failed (the journal is kept).
    #[error(transparent)]
    Files(#[from] DurableError),
}

fn io_err(step: Step, path: &Path) -> impl FnOnce(io::Error) -> JournalError + '_ {
    move |source| JournalError::Io {
        step,
        path: path.to_path_buf(),
        source,
    }
}

/// The journal of the recording whose accelerometer file is `acc_path`:
/// `<acc file name>.journal` in the same folder.
pub fn journal_path(acc_path: &Path) -> PathBuf {
    let mut name = acc_path.file_name().unwrap_or_default().to_os_string();
    name.push(".journal");
    parent_dir(acc_path).join(name)
}

/// The journal of the recording whose accelerometer file is `acc_path`, if there is one.
pub fn find_journal(acc_path: &Path) -> Option<PathBuf> {
    let p = journal_path(acc_path);
    durable::exists(&p).then_some(p)
}

/// What a journal's header says.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalHeader {
    pub format_version: u32,
    /// Where the recorder was going to write the accelerometer file (absolute).
    pub acc_path: PathBuf,
    /// Where the recorder was going to write the gyroscope file (absolute).
    pub gyr_path: PathBuf,
    /// When the journal was created, nanoseconds since the Unix epoch (UTC).
    pub start_unix_ns: i64,
    /// Free-form text from the recorder (device, wire format, options; JSON by convention).
    pub provenance: String,
}

/// What is wrong with the first record that was not returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DamageKind {
    /// The file ends inside the record (a torn last write).
    Incomplete,
    /// The record's CRC-32 does not match.
    Checksum,
    /// The CRC matches but the sequence number is not the record's index.
    Sequence { found: u32, expected: u32 },
}

/// Where a journal's records stop being trustworthy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Damage {
    /// Index of the first record not returned (= the number of samples returned).
    pub record: u64,
    /// Its byte offset in the file.
    pub offset: u64,
    pub kind: DamageKind,
    /// Complete records after it that pass their checks (not returned). Zero for an ordinary
    /// torn tail; more means damage in the middle.
    pub intact_records_after: u64,
}

/// A journal as read: the header, every trustworthy sample, and what was dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalContents {
    pub header: JournalHeader,
    /// The samples of all records before the first damaged one, in order.
    pub samples: Vec<Sample>,
    /// Bytes after the last returned record (0 for an intact journal).
    pub torn_bytes: u64,
    /// `None` when every byte after the header belongs to an intact record.
    pub damage: Option<Damage>,
}

// ---------------------------------------------------------------------------------------------
// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), slicing-by-8.

const fn crc_tables() -> [[u32; 256]; 8] {
    let mut t = [[0u32; 256]; 8];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[0][i] = c;
        i += 1;
    }
    // t[s][i]: the CRC of byte i followed by s zero bytes.
    let mut s = 1;
    while s < 8 {
        let mut i = 0;
        while i < 256 {
            let prev = t[s - 1][i];
            t[s][i] = (prev >> 8) ^ t[0][(prev & 0xff) as usize];
            i += 1;
        }
        s += 1;
    }
    t
}

static CRC_TABLES: [[u32; 256]; 8] = crc_tables();

/// CRC-32 (IEEE) of `data`, as zlib's `crc32`.
pub fn crc32(data: &[u8]) -> u32 {
    let t = &CRC_TABLES;
    let mut c = !0u32;
    let mut words = data.chunks_exact(8);
    for w in &mut words {
        let lo = c ^ u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
        let hi = u32::from_le_bytes([w[4], w[5], w[6], w[7]]);
        c = t[7][(lo & 0xff) as usize]
            ^ t[6][((lo >> 8) & 0xff) as usize]
            ^ t[5][((lo >> 16) & 0xff) as usize]
            ^ t[4][(lo >> 24) as usize]
            ^ t[3][(hi & 0xff) as usize]
            ^ t[2][((hi >> 8) & 0xff) as usize]
            ^ t[1][((hi >> 16) & 0xff) as usize]
            ^ t[0][(hi >> 24) as usize];
    }
    for &b in words.remainder() {
        c = t[0][((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

// ---------------------------------------------------------------------------------------------
// Encoding (sans-I/O)

/// One record, as written.
pub fn encode_record(seq: u64, s: &Sample) -> [u8; RECORD_BYTES] {
    let mut r = [0u8; RECORD_BYTES];
    let vals = [
        s.t_s,
        s.acc_raw.x,
        s.acc_raw.y,
        s.acc_raw.z,
        s.gyr_raw.x,
        s.gyr_raw.y,
        s.gyr_raw.z,
    ];
    for (dst, v) in r.chunks_exact_mut(8).zip(vals) {
        dst.copy_from_slice(&v.to_bits().to_le_bytes());
    }
    // Truncation intended: the sequence number is the index modulo 2^32.
    r[56..60].copy_from_slice(&(seq as u32).to_le_bytes());
    let crc = crc32(&r[..RECORD_PAYLOAD]);
    r[60..64].copy_from_slice(&crc.to_le_bytes());
    r
}

/// Decode record `seq`, or say what is wrong with it.
fn decode_record(seq: u64, r: &[u8]) -> Result<Sample, DamageKind> {
    let Ok(r) = <&[u8; RECORD_BYTES]>::try_from(r) else {
        return Err(DamageKind::Incomplete);
    };
    let stored = u32::from_le_bytes([r[60], r[61], r[62], r[63]]);
    if crc32(&r[..RECORD_PAYLOAD]) != stored {
        return Err(DamageKind::Checksum);
    }
    let found = u32::from_le_bytes([r[56], r[57], r[58], r[59]]);
    let expected = seq as u32;
    if found != expected {
        return Err(DamageKind::Sequence { found, expected });
    }
    let f = |k: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&r[8 * k..8 * k + 8]);
        f64::from_bits(u64::from_le_bytes(b))
    };
    Ok(Sample {
        t_s: f(0),
        acc_raw: Vector3::new(f(1), f(2), f(3)),
        gyr_raw: Vector3::new(f(4), f(5), f(6)),
    })
}

#[cfg(unix)]
fn path_bytes(p: &Path) -> Vec<u8> {
    use std::os::unix::ffi::OsStrExt;
    p.as_os_str().as_bytes().to_vec()
}

#[cfg(not(unix))]
fn path_bytes(p: &Path) -> Vec<u8> {
    p.to_string_lossy().into_owned().into_bytes()
}

#[cfg(unix)]
fn path_from_bytes(b: &[u8]) -> Option<PathBuf> {
    use std::os::unix::ffi::OsStrExt;
    Some(PathBuf::from(std::ffi::OsStr::from_bytes(b)))
}

#[cfg(not(unix))]
fn path_from_bytes(b: &[u8]) -> Option<PathBuf> {
    std::str::from_utf8(b).ok().map(PathBuf::from)
}

/// The header bytes of a journal (its length is a multiple of [`RECORD_BYTES`]).
pub fn encode_header(h: &JournalHeader) -> Vec<u8> {
    let acc = path_bytes(&h.acc_path);
    let gyr = path_bytes(&h.gyr_path);
    let prov = h.provenance.as_bytes();
    let body = FIXED_HEADER + 12 + acc.len() + gyr.len() + prov.len() + 4;
    let total = body.div_ceil(RECORD_BYTES) * RECORD_BYTES;

    let mut b = Vec::with_capacity(total);
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&h.format_version.to_le_bytes());
    b.extend_from_slice(&(total as u32).to_le_bytes());
    b.extend_from_slice(&(RECORD_BYTES as u32).to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&h.start_unix_ns.to_le_bytes());
    for field in [&acc[..], &gyr[..], prov] {
        b.extend_from_slice(&(field.len() as u32).to_le_bytes());
        b.extend_from_slice(field);
    }
    b.resize(total - 4, 0);
    let crc = crc32(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Parse the header at the start of `bytes`; returns it and its length.
fn decode_header(bytes: &[u8]) -> Result<(JournalHeader, usize), String> {
    let u32_at = |o: usize| -> Option<u32> {
        bytes
            .get(o..o + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    };
    if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
        let what = if bytes.is_empty() {
            "the file is empty".to_owned()
        } else {
            "the file does not start with `IMUDJRNL`".to_owned()
        };
        return Err(format!("not an imu-dumper journal ({what})"));
    }
    if bytes.len() < FIXED_HEADER {
        return Err(format!(
            "truncated journal header: {} bytes, at least {FIXED_HEADER} needed",
            bytes.len()
        ));
    }
    let version = u32_at(8).unwrap_or(0);
    if version != FORMAT_VERSION {
        return Err(format!(
            "journal format version {version}; this build reads version {FORMAT_VERSION}"
        ));
    }
    let header_len = u32_at(12).unwrap_or(0) as usize;
    if header_len < FIXED_HEADER + 16
        || !header_len.is_multiple_of(RECORD_BYTES)
        || header_len > MAX_HEADER_BYTES
    {
        return Err(format!(
            "corrupt journal header: header length {header_len}"
        ));
    }
    if bytes.len() < header_len {
        return Err(format!(
            "truncated journal header: {} bytes, the header says {header_len}",
            bytes.len()
        ));
    }
    let stored_crc = u32_at(header_len - 4).unwrap_or(0);
    if crc32(&bytes[..header_len - 4]) != stored_crc {
        return Err("corrupt journal header: checksum mismatch".to_owned());
    }
    let record_len = u32_at(16).unwrap_or(0);
    if record_len as usize != RECORD_BYTES {
        return Err(format!(
            "journal records of {record_len} bytes; this build reads {RECORD_BYTES}"
        ));
    }
    let mut ts = [0u8; 8];
    ts.copy_from_slice(&bytes[24..32]);
    let start_unix_ns = i64::from_le_bytes(ts);

    let end = header_len - 4;
    let mut pos = FIXED_HEADER;
    let mut field = |name: &str| -> Result<&[u8], String> {
        let len = u32_at(pos)
            .filter(|_| pos + 4 <= end)
            .ok_or_else(|| format!("corrupt journal header: no room for the {name}"))?
            as usize;
        let start = pos + 4;
        if len > end - start {
            return Err(format!(
                "corrupt journal header: the {name} ({len} bytes) runs past the header"
            ));
        }
        pos = start + len;
        Ok(&bytes[start..pos])
    };
    let acc = field("accelerometer path")?;
    let acc_path = path_from_bytes(acc)
        .ok_or_else(|| "journal header: accelerometer path is not UTF-8".to_owned())?;
    let gyr = field("gyroscope path")?;
    let gyr_path = path_from_bytes(gyr)
        .ok_or_else(|| "journal header: gyroscope path is not UTF-8".to_owned())?;
    let provenance = std::str::from_utf8(field("provenance")?)
        .map_err(|e| format!("journal header: the provenance is not UTF-8 ({e})"))?
        .to_owned();
    Ok((
        JournalHeader {
            format_version: version,
            acc_path,
            gyr_path,
            start_unix_ns,
            provenance,
        },
        header_len,
    ))
}

/// Decode a whole journal held in memory; `path` is only used in messages. See the module doc
/// for what is tolerated.
pub fn decode_journal(bytes: &[u8], path: &Path) -> Result<JournalContents, JournalError> {
    let (header, header_len) = decode_header(bytes).map_err(|reason| JournalError::BadHeader {
        path: path.to_path_buf(),
        reason,
    })?;
    let body = &bytes[header_len..];
    let mut samples = Vec::with_capacity(body.len() / RECORD_BYTES);
    let mut damage = None;
    for (i, r) in body.chunks(RECORD_BYTES).enumerate() {
        let seq = i as u64;
        match decode_record(seq, r) {
            Ok(s) => samples.push(s),
            Err(kind) => {
                let after = body.get((i + 1) * RECORD_BYTES..).unwrap_or(&[]);
                let intact_records_after = after
                    .chunks_exact(RECORD_BYTES)
                    .enumerate()
                    .filter(|(k, r)| decode_record(seq + 1 + *k as u64, r).is_ok())
                    .count() as u64;
                damage = Some(Damage {
                    record: seq,
                    offset: (header_len + i * RECORD_BYTES) as u64,
                    kind,
                    intact_records_after,
                });
                break;
            }
        }
    }
    let torn_bytes = (body.len() - samples.len() * RECORD_BYTES) as u64;
    Ok(JournalContents {
        header,
        samples,
        torn_bytes,
        damage,
    })
}

/// Read a journal: strict on the header, tolerant of a torn or damaged tail (module doc).
pub fn read_journal(path: &Path) -> Result<JournalContents, JournalError> {
    let bytes = fs::read(path).map_err(io_err(Step::Read, path))?;
    decode_journal(&bytes, path)
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Counters of a [`JournalWriter`], for tests, the status line and the closing report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct JournalStats {
    /// Samples appended.
    pub records: u64,
    /// Samples handed to the kernel (survive a kill -9).
    pub written_records: u64,
    /// Samples fdatasync'ed (survive a power cut).
    pub synced_records: u64,
    /// fdatasync calls made.
    pub syncs: u64,
}

/// The recorder's side of the journal: create it when recording starts, [`append`] every
/// sample, call [`sync_if_due`] after each, and [`commit`] at a clean stop.
///
/// Holds an exclusive lock on the journal while it lives, so [`recover`] refuses to touch the
/// journal of a running recorder (the lock goes with the process, kill -9 included).
///
/// [`append`]: JournalWriter::append
/// [`sync_if_due`]: JournalWriter::sync_if_due
/// [`commit`]: JournalWriter::commit
#[derive(Debug)]
pub struct JournalWriter {
    /// The journal, open for writing, locked.
    file: File,
    /// Its path, for messages and removal.
    path: PathBuf,
    /// The targets as the caller gave them (for [`JournalWriter::commit`]).
    acc_path: PathBuf,
    gyr_path: PathBuf,
    /// Encoded records not yet handed to the kernel.
    buf: Vec<u8>,
    /// Bytes of the file known to be written (header plus whole records); writes start here.
    file_len: u64,
    /// Hand `buf` to the kernel once it holds this many bytes (raised after a failed write, so
    /// a full disk is not retried on every sample).
    flush_at: usize,
    /// Sample time of the oldest sample not yet synced; `None` when everything is synced.
    oldest_unsynced_s: Option<f64>,
    stats: JournalStats,
    /// Set by `finish_and_remove`: nothing left to flush on drop.
    finished: bool,
}

impl JournalWriter {
    /// Create the journal of a recording to `acc_path` and `gyr_path` ([`journal_path`]),
    /// creating the folder if needed. The header records both target paths (made absolute),
    /// the wall time now and `provenance`. The journal is durable (synced, folder synced) when
    /// this returns.
    ///
    /// Fails with [`JournalError::Exists`] when a journal is already there.
    pub fn create(
        acc_path: &Path,
        gyr_path: &Path,
        provenance: &str,
    ) -> Result<Self, JournalError> {
        if provenance.len() > MAX_PROVENANCE_BYTES {
            return Err(JournalError::ProvenanceTooLong {
                len: provenance.len(),
            });
        }
        let path = journal_path(acc_path);
        if durable::exists(&path) {
            return Err(JournalError::Exists { path });
        }
        let dir = parent_dir(&path);
        create_dir_all_durable(&dir)?;
        let header = JournalHeader {
            format_version: FORMAT_VERSION,
            acc_path: std::path::absolute(acc_path).map_err(io_err(Step::Open, acc_path))?,
            gyr_path: std::path::absolute(gyr_path).map_err(io_err(Step::Open, gyr_path))?,
            start_unix_ns: unix_now_ns(),
            provenance: provenance.to_owned(),
        };
        let bytes = encode_header(&header);

        let (tmp, mut file) = durable::create_temp(&path)?;
        let made = (|| -> Result<(), JournalError> {
            lock(&file, &tmp)?;
            file.write_all(&bytes).map_err(io_err(Step::Write, &tmp))?;
            file.sync_all().map_err(io_err(Step::Sync, &tmp))?;
            durable::place_no_clobber(&tmp, &path).map_err(|e| match e {
                DurableError::Exists { path } => JournalError::Exists { path },
                e => e.into(),
            })
        })();
        if let Err(e) = made {
            let _ = fs::remove_file(&tmp);
            return Err(e);
        }
        fsync_dir(&dir)?;
        Ok(Self {
            file,
            path,
            acc_path: acc_path.to_path_buf(),
            gyr_path: gyr_path.to_path_buf(),
            buf: Vec::with_capacity(FLUSH_RECORDS * RECORD_BYTES),
            file_len: bytes.len() as u64,
            flush_at: FLUSH_RECORDS * RECORD_BYTES,
            oldest_unsynced_s: None,
            stats: JournalStats::default(),
            finished: false,
        })
    }

    /// The journal's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn stats(&self) -> JournalStats {
        self.stats
    }

    /// Append one sample (buffered; handed to the kernel every [`FLUSH_RECORDS`] samples).
    ///
    /// A NaN or infinite value is refused ([`JournalError::NotFinite`]) because the final files
    /// could not hold it. A failed write is reported here; the samples stay buffered and are
    /// written with the next successful write.
    pub fn append(&mut self, s: &Sample) -> Result<(), JournalError> {
        let finite = s.t_s.is_finite()
            && s.acc_raw.iter().all(|v| v.is_finite())
            && s.gyr_raw.iter().all(|v| v.is_finite());
        if !finite {
            return Err(JournalError::NotFinite {
                index: self.stats.records,
                t_s: s.t_s,
            });
        }
        self.buf
            .extend_from_slice(&encode_record(self.stats.records, s));
        self.stats.records += 1;
        self.oldest_unsynced_s.get_or_insert(s.t_s);
        if self.buf.len() >= self.flush_at {
            self.flush()?;
        }
        Ok(())
    }

    /// fdatasync when the oldest unsynced sample is at least [`SYNC_INTERVAL_S`] of sample time
    /// older than `sample_time_s` (normally the time of the sample just appended). Returns
    /// whether it synced. A time that went backwards or is NaN syncs too (when in doubt, sync).
    pub fn sync_if_due(&mut self, sample_time_s: f64) -> Result<bool, JournalError> {
        let Some(oldest) = self.oldest_unsynced_s else {
            return Ok(false);
        };
        // The nanosecond of slack keeps a time that is a sum of periods
        // (2.001 - 1.001 = 0.9999999999999998) from waiting one sample longer.
        let elapsed_s = sample_time_s - oldest;
        let due = match elapsed_s.partial_cmp(&(SYNC_INTERVAL_S - 1e-9)) {
            Some(std::cmp::Ordering::Less) => elapsed_s < 0.0,
            _ => true, // due, or NaN
        };
        if due {
            self.sync_now()?;
        }
        Ok(due)
    }

    /// Hand everything to the kernel and fdatasync: every sample appended so far survives a
    /// power cut once this returns. Blocks for the storage's flush latency (a few ms on an
    /// SSD, up to hundreds on an SD card).
    pub fn sync_now(&mut self) -> Result<(), JournalError> {
        self.flush()?;
        self.file
            .sync_data()
            .map_err(io_err(Step::Sync, &self.path))?;
        self.stats.syncs += 1;
        self.stats.synced_records = self.stats.written_records;
        self.oldest_unsynced_s = None;
        Ok(())
    }

    /// Write the buffer at the end of the known-good part of the file. On failure, cut off
    /// whatever part of it reached the file (so records stay aligned) and keep the buffer.
    fn flush(&mut self) -> Result<(), JournalError> {
        if self.buf.is_empty() {
            return Ok(());
        }
        let res = self
            .file
            .seek(SeekFrom::Start(self.file_len))
            .and_then(|_| self.file.write_all(&self.buf));
        match res {
            Ok(()) => {
                self.file_len += self.buf.len() as u64;
                self.stats.written_records += (self.buf.len() / RECORD_BYTES) as u64;
                self.buf.clear();
                self.flush_at = FLUSH_RECORDS * RECORD_BYTES;
                Ok(())
            }
            Err(e) => {
                let _ = self.file.set_len(self.file_len);
                self.flush_at = self.buf.len() + FLUSH_RECORDS * RECORD_BYTES;
                Err(io_err(Step::Write, &self.path)(e))
            }
        }
    }

    /// Delete the journal and fsync its folder. Call only once the final files are durable
    /// (after [`write_session_files`] succeeded); [`JournalWriter::commit`] does both in order.
    pub fn finish_and_remove(mut self) -> Result<(), JournalError> {
        self.finished = true;
        fs::remove_file(&self.path).map_err(io_err(Step::Remove, &self.path))?;
        fsync_dir(&parent_dir(&self.path))?;
        Ok(())
    }

    /// The clean stop, in its fixed order: sync the journal (so that it holds every sample should
    /// the next step fail), write the final files durably from `samples` (the recorder's own
    /// copy, which must be what was appended), then remove the journal.
    ///
    /// On error the journal stays, complete, for [`recover`].
    pub fn commit(mut self, samples: &[Sample], overwrite: bool) -> Result<(), JournalError> {
        self.sync_now()?;
        if samples.len() as u64 != self.stats.records {
            tracing::warn!(
                journal = %self.path.display(),
                appended = self.stats.records,
                writing = samples.len(),
                "the files get other samples than the journal holds: a recovery would differ"
            );
        }
        write_session_files(&self.acc_path, &self.gyr_path, samples, overwrite)?;
        self.finish_and_remove()
    }
}

impl Drop for JournalWriter {
    /// Hand buffered records to the kernel (a panic that unwinds then loses nothing). Errors are
    /// ignored here: the reader checks every record anyway.
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.flush();
        }
    }
}

fn unix_now_ns() -> i64 {
    match SystemTime::now().duration_since(UNIX_EPOCH) {
        Ok(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
        Err(e) => -i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX),
    }
}

/// Take the journal's exclusive lock; a file system without locks is tolerated.
fn lock(file: &File, path: &Path) -> Result<(), JournalError> {
    match file.try_lock() {
        Ok(()) => Ok(()),
        Err(fs::TryLockError::WouldBlock) => Err(JournalError::InUse {
            path: path.to_path_buf(),
        }),
        Err(fs::TryLockError::Error(e)) if e.kind() == io::ErrorKind::Unsupported => {
            tracing::warn!(journal = %path.display(), "no file locks here: not locking the journal");
            Ok(())
        }
        Err(fs::TryLockError::Error(e)) => Err(io_err(Step::Lock, path)(e)),
    }
}

// ---------------------------------------------------------------------------------------------
// Recovery

/// What happened to the journal after [`recover`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum JournalFate {
    /// Removed (its folder fsync'ed).
    Removed,
    /// Intact records followed a damaged one, so it was kept under this name for inspection.
    KeptAs(PathBuf),
}

/// The outcome of [`recover`].
#[derive(Debug, Clone, PartialEq)]
pub struct Recovered {
    pub journal_path: PathBuf,
    pub acc_path: PathBuf,
    pub gyr_path: PathBuf,
    pub header: JournalHeader,
    /// The recovered samples, as in the journal (for an in-process calibration, pass them
    /// through [`session_samples_as_written`](super::durable::session_samples_as_written)).
    pub samples: Vec<Sample>,
    /// Bytes dropped after the last intact record.
    pub torn_bytes: u64,
    pub damage: Option<Damage>,
    /// Per target (acc, gyr): it was already there with exactly these bytes (a commit that was
    /// interrupted after moving it into place), so it was left alone.
    pub already_in_place: [bool; 2],
    pub journal: JournalFate,
}

/// Turn the journal of an unfinished recording back into its two files, byte for byte what a
/// clean stop with the same samples would have written, then remove the journal.
///
/// `journal_or_acc_path` is the journal itself or the accelerometer file it belongs to.
/// `targets` (acc, gyr) default to the paths in the journal's header.
///
/// Never overwrites: a target that exists fails with [`DurableError::Exists`] (journal kept),
/// except one holding exactly the bytes recovery would write, which an interrupted commit left
/// and which is kept as it is. Refuses a journal locked by a running recorder.
pub fn recover(
    journal_or_acc_path: &Path,
    targets: Option<(&Path, &Path)>,
) -> Result<Recovered, JournalError> {
    let journal = resolve_journal(journal_or_acc_path)?;
    // Held until the end, so a recorder cannot start on it and a second recovery cannot race.
    let lock_file = File::open(&journal).map_err(io_err(Step::Open, &journal))?;
    lock(&lock_file, &journal)?;
    let contents = read_journal(&journal)?;
    let (acc_path, gyr_path) = match targets {
        Some((a, g)) => (a.to_path_buf(), g.to_path_buf()),
        None => (
            contents.header.acc_path.clone(),
            contents.header.gyr_path.clone(),
        ),
    };
    if let Some(d) = &contents.damage {
        tracing::warn!(
            journal = %journal.display(),
            record = d.record,
            offset = d.offset,
            kind = ?d.kind,
            intact_records_after = d.intact_records_after,
            torn_bytes = contents.torn_bytes,
            "journal damaged: recovering the samples before the damage"
        );
    }
    let already_in_place = write_session_files_with(
        &acc_path,
        &gyr_path,
        &contents.samples,
        Existing::KeepIfIdentical,
    )?;

    let dir = parent_dir(&journal);
    let fate = match contents.damage {
        Some(d) if d.intact_records_after > 0 => {
            let kept = keep_damaged(&journal)?;
            JournalFate::KeptAs(kept)
        }
        _ => {
            fs::remove_file(&journal).map_err(io_err(Step::Remove, &journal))?;
            JournalFate::Removed
        }
    };
    fsync_dir(&dir)?;
    drop(lock_file);
    Ok(Recovered {
        journal_path: journal,
        acc_path,
        gyr_path,
        header: contents.header,
        samples: contents.samples,
        torn_bytes: contents.torn_bytes,
        damage: contents.damage,
        already_in_place,
        journal: fate,
    })
}

/// The journal for `p`: `p`'s journal when there is one, else `p` itself when it exists and is
/// named `*.journal`.
fn resolve_journal(p: &Path) -> Result<PathBuf, JournalError> {
    if let Some(j) = find_journal(p) {
        return Ok(j);
    }
    let is_journal_name = p
        .file_name()
        .is_some_and(|n| n.to_string_lossy().ends_with(".journal"));
    if is_journal_name && p.is_file() {
        return Ok(p.to_path_buf());
    }
    Err(JournalError::NoJournal {
        given: p.to_path_buf(),
        looked_for: journal_path(p),
    })
}

/// Move a damaged journal out of the way (`.damaged`, `.damaged.2`, ...), never replacing a file.
fn keep_damaged(journal: &Path) -> Result<PathBuf, JournalError> {
    let name = journal.file_name().unwrap_or_default().to_os_string();
    for k in 1.. {
        let mut n = name.clone();
        n.push(if k == 1 {
            ".damaged".to_owned()
        } else {
            format!(".damaged.{k}")
        });
        let target = parent_dir(journal).join(n);
        match durable::place_no_clobber(journal, &target) {
            Ok(()) => return Ok(target),
            Err(DurableError::Exists { .. }) if k < 1000 => continue,
            Err(e) => return Err(e.into()),
        }
    }
    unreachable!("the loop returns")
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn crc32_bitwise(data: &[u8]) -> u32 {
        let mut c = !0u32;
        for &b in data {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    }

    #[test]
    fn crc32_known_values() {
        assert_eq!(crc32(b""), 0);
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b"a"), 0xE8B7_BE43);
        assert_eq!(
            crc32(b"The quick brown fox jumps over the lazy dog"),
            0x414F_A339
        );
        assert_eq!(crc32(&[0u8; 32]), 0x190A_55AD);
    }

    proptest! {
        #[test]
        fn crc32_slicing_equals_bitwise(data in prop::collection::vec(any::<u8>(), 0..200)) {
            prop_assert_eq!(crc32(&data), crc32_bitwise(&data));
        }

        /// Any bytes after a valid header: no panic, and every returned sample is one that a
        /// valid record at that position encodes (never a wrong sample).
        #[test]
        fn garbage_records_never_panic_nor_lie(
            body in prop::collection::vec(any::<u8>(), 0..700),
            keep in 0usize..5,
        ) {
            let h = header();
            let mut bytes = encode_header(&h);
            let good: Vec<Sample> = (0..keep).map(sample).collect();
            for (i, s) in good.iter().enumerate() {
                bytes.extend_from_slice(&encode_record(i as u64, s));
            }
            bytes.extend_from_slice(&body);
            let c = decode_journal(&bytes, Path::new("j")).unwrap();
            prop_assert!(c.samples.len() >= keep);
            prop_assert_eq!(&c.samples[..keep], &good[..]);
            prop_assert_eq!(
                c.torn_bytes as usize,
                bytes.len() - encode_header(&h).len() - c.samples.len() * RECORD_BYTES
            );
        }

        /// Garbage where the header should be is an error naming the file, never a panic.
        #[test]
        fn garbage_headers_are_errors(mut bytes in prop::collection::vec(any::<u8>(), 0..300), magic in any::<bool>()) {
            if magic && bytes.len() >= 8 {
                bytes[..8].copy_from_slice(&MAGIC);
            }
            match decode_journal(&bytes, Path::new("dir/x.journal")) {
                Err(e @ JournalError::BadHeader { .. }) => {
                    prop_assert!(e.to_string().starts_with("dir/x.journal: "), "{}", e)
                }
                other => prop_assert!(false, "{:?}", other),
            }
        }
    }

    fn header() -> JournalHeader {
        JournalHeader {
            format_version: FORMAT_VERSION,
            acc_path: PathBuf::from("/data/run 1/acc.txt"),
            gyr_path: PathBuf::from("/data/run 1/gyr.txt"),
            start_unix_ns: 1_767_225_600_123_456_789,
            provenance: r#"{"device":"/dev/ttyUSB0","format":"witmotion","µ":1}"#.to_owned(),
        }
    }

    fn sample(i: usize) -> Sample {
        let f = i as f64;
        Sample {
            t_s: f * 0.005,
            acc_raw: Vector3::new(f, -0.0, 1.0 / 3.0),
            gyr_raw: Vector3::new(f64::MIN_POSITIVE, f64::MAX, -f),
        }
    }

    #[test]
    fn header_round_trips_and_is_aligned() {
        let h = header();
        let b = encode_header(&h);
        assert_eq!(b.len() % RECORD_BYTES, 0);
        assert_eq!(&b[..8], b"IMUDJRNL");
        let (back, len) = decode_header(&b).unwrap();
        assert_eq!(back, h);
        assert_eq!(len, b.len());
    }

    #[test]
    fn record_round_trips_bit_for_bit() {
        for i in [0usize, 1, 77, (1 << 32) + 5] {
            let s = sample(i);
            let r = encode_record(i as u64, &s);
            let back = decode_record(i as u64, &r).unwrap();
            assert_eq!(back.t_s.to_bits(), s.t_s.to_bits());
            for (a, b) in back
                .acc_raw
                .iter()
                .chain(back.gyr_raw.iter())
                .zip(s.acc_raw.iter().chain(s.gyr_raw.iter()))
            {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
    }

    #[test]
    fn every_single_byte_error_in_a_record_is_caught() {
        let r = encode_record(3, &sample(3));
        for pos in 0..RECORD_BYTES {
            for bit in 0..8 {
                let mut bad = r;
                bad[pos] ^= 1 << bit;
                assert!(decode_record(3, &bad).is_err(), "byte {pos} bit {bit}");
            }
        }
        // A valid record at the wrong place (swapped or duplicated writes).
        assert_eq!(
            decode_record(4, &r).unwrap_err(),
            DamageKind::Sequence {
                found: 3,
                expected: 4
            }
        );
    }

    #[test]
    fn every_truncation_is_a_clean_prefix() {
        let h = encode_header(&header());
        let mut bytes = h.clone();
        for i in 0..4 {
            bytes.extend_from_slice(&encode_record(i, &sample(i as usize)));
        }
        for cut in h.len()..=bytes.len() {
            let c = decode_journal(&bytes[..cut], Path::new("j")).unwrap();
            let whole = (cut - h.len()) / RECORD_BYTES;
            assert_eq!(c.samples.len(), whole, "cut {cut}");
            assert_eq!(c.torn_bytes as usize, (cut - h.len()) % RECORD_BYTES);
            assert_eq!(c.damage.is_some(), c.torn_bytes > 0);
            if let Some(d) = c.damage {
                assert_eq!(d.kind, DamageKind::Incomplete);
                assert_eq!(d.intact_records_after, 0);
            }
        }
        // Cut inside the header: strict.
        for cut in 0..h.len() {
            assert!(matches!(
                decode_journal(&bytes[..cut], Path::new("j")),
                Err(JournalError::BadHeader { .. })
            ));
        }
    }

    #[test]
    fn journal_path_is_beside_the_acc_file() {
        assert_eq!(
            journal_path(Path::new("run1/acc.txt")),
            PathBuf::from("run1/acc.txt.journal")
        );
        assert_eq!(
            journal_path(Path::new("acc")),
            PathBuf::from("./acc.journal")
        );
    }
}
