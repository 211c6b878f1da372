//! The journal's format, sans-I/O: the header, the 64-byte record, their CRC-32, and encoding
//! and decoding of both. Nothing here touches a file.
//!
//! Invariants: a record decodes only when its CRC-32 and its sequence number are right, so a
//! torn or garbled record is never taken for a sample; a header decodes only when every field
//! is in bounds and its CRC-32 matches; encoding and decoding round-trip bit for bit (tested).
//!
//! # Format (version 2, little-endian; version 1 is read too)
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
//! |  | 4 + n | magnetometer target path, the same way; length 0: none (version 2 only) |
//! |  | 4 + n | provenance: u32 length, then UTF-8 (free-form; JSON by convention) |
//! |  |  | zero padding up to `H - 4` |
//! | H - 4 | 4 | CRC-32 of bytes `0 .. H - 4` |
//!
//! Then records of 64 bytes each, record `i` at `H + 64 i` (records never straddle a 4 KiB
//! page, so a torn page write damages whole records). A record is an IMU sample or, in
//! version 2, a magnetometer reading (at the time of the sample it came with, written after
//! that sample's record):
//!
//! | offset | bytes | IMU sample | magnetometer reading |
//! | --- | --- | --- | --- |
//! | 0 | 8 | `t_s`, f64 bits | `t_s`, f64 bits |
//! | 8 | 24 | accelerometer x, y, z, f64 bits | magnetometer x, y, z, f64 bits |
//! | 32 | 24 | gyroscope x, y, z, f64 bits | zero |
//! | 56 | 4 | sequence word: `i` modulo 2^31 (version 1: modulo 2^32), u32 | `i` modulo 2^31, plus 2^31 |
//! | 60 | 4 | CRC-32 of bytes 0 .. 60 | the same |
//!
//! The sequence number counts every record, of either kind, so a record out of place is caught
//! whatever its kind; the kind bit is under the CRC like everything else.
//!
//! CRC-32 is the IEEE polynomial (as zlib, PNG and Ethernet; `crc32("123456789") = 0xCBF43926`).

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use crate::sample::Sample;

/// The first 8 bytes of every journal.
pub const MAGIC: [u8; 8] = *b"IMUDJRNL";
/// The format version this build writes (it reads [`FORMAT_VERSION_1`] too).
pub const FORMAT_VERSION: u32 = 2;
/// The first version: IMU samples only, no magnetometer path in the header.
pub const FORMAT_VERSION_1: u32 = 1;
/// Bytes per record.
pub const RECORD_BYTES: usize = 64;
/// Upper bound on the provenance text.
pub const MAX_PROVENANCE_BYTES: usize = 1 << 20;

/// Fixed part of the header before the variable fields.
const FIXED_HEADER: usize = 32;
/// Payload bytes of a record covered by its CRC (everything but the CRC).
const RECORD_PAYLOAD: usize = RECORD_BYTES - 4;
/// Header lengths above this are treated as garbage rather than allocated.
const MAX_HEADER_BYTES: usize = 64 << 20;
/// The sequence word's bit that marks a magnetometer record (version 2).
const MAG_KIND: u32 = 1 << 31;

/// What a journal's header says.
#[derive(Debug, Clone, PartialEq)]
pub struct JournalHeader {
    pub format_version: u32,
    /// Where the recorder was going to write the accelerometer file (absolute).
    pub acc_path: PathBuf,
    /// Where the recorder was going to write the gyroscope file (absolute).
    pub gyr_path: PathBuf,
    /// Where the recorder was going to write the magnetometer file, should readings arrive
    /// (absolute); `None` for a recording without one, and in version 1.
    pub mag_path: Option<PathBuf>,
    /// When the journal was created, nanoseconds since the Unix epoch (UTC).
    pub start_unix_ns: i64,
    /// Free-form text from the recorder (device, wire format, options; JSON by convention).
    pub provenance: String,
}

/// One record of a journal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Record {
    /// An IMU sample.
    Imu(Sample),
    /// A magnetometer reading, at the time of the sample it came with.
    Mag { t_s: f64, mag_raw: Vector3<f64> },
}

/// What is wrong with the first record that was not returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DamageKind {
    /// The file ends inside the record (a torn last write).
    Incomplete,
    /// The record's CRC-32 does not match.
    Checksum,
    /// The CRC matches but the sequence number is not the record's index (both modulo the
    /// version's range).
    Sequence { found: u32, expected: u32 },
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

/// A record of `vals` with the sequence word `word`, CRC included.
fn encode_words(vals: [f64; 7], word: u32) -> [u8; RECORD_BYTES] {
    let mut r = [0u8; RECORD_BYTES];
    for (dst, v) in r.chunks_exact_mut(8).zip(vals) {
        dst.copy_from_slice(&v.to_bits().to_le_bytes());
    }
    r[56..60].copy_from_slice(&word.to_le_bytes());
    let crc = crc32(&r[..RECORD_PAYLOAD]);
    r[60..64].copy_from_slice(&crc.to_le_bytes());
    r
}

/// The sequence number `seq` as a version 2 record stores it: modulo 2^31 (the top bit is the
/// kind).
fn seq_word(seq: u64) -> u32 {
    // Truncation intended: the index modulo 2^31.
    (seq as u32) & !MAG_KIND
}

/// One IMU sample's record, at position `seq` among all records, as written.
pub fn encode_record(seq: u64, s: &Sample) -> [u8; RECORD_BYTES] {
    let vals = [
        s.t_s,
        s.acc_raw.x,
        s.acc_raw.y,
        s.acc_raw.z,
        s.gyr_raw.x,
        s.gyr_raw.y,
        s.gyr_raw.z,
    ];
    encode_words(vals, seq_word(seq))
}

/// One magnetometer reading's record (version 2), at position `seq` among all records.
pub fn encode_mag_record(seq: u64, t_s: f64, mag_raw: &Vector3<f64>) -> [u8; RECORD_BYTES] {
    let vals = [t_s, mag_raw.x, mag_raw.y, mag_raw.z, 0.0, 0.0, 0.0];
    encode_words(vals, seq_word(seq) | MAG_KIND)
}

/// Decode record `seq` of a journal of format `version`, or say what is wrong with it.
pub(super) fn decode_record(version: u32, seq: u64, r: &[u8]) -> Result<Record, DamageKind> {
    let Ok(r) = <&[u8; RECORD_BYTES]>::try_from(r) else {
        return Err(DamageKind::Incomplete);
    };
    let stored = u32::from_le_bytes([r[60], r[61], r[62], r[63]]);
    if crc32(&r[..RECORD_PAYLOAD]) != stored {
        return Err(DamageKind::Checksum);
    }
    let word = u32::from_le_bytes([r[56], r[57], r[58], r[59]]);
    let (found, expected, mag) = if version == FORMAT_VERSION_1 {
        // Truncation intended: version 1 numbers records modulo 2^32.
        (word, seq as u32, false)
    } else {
        (word & !MAG_KIND, seq_word(seq), word & MAG_KIND != 0)
    };
    if found != expected {
        return Err(DamageKind::Sequence { found, expected });
    }
    let f = |k: usize| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&r[8 * k..8 * k + 8]);
        f64::from_bits(u64::from_le_bytes(b))
    };
    Ok(if mag {
        Record::Mag {
            t_s: f(0),
            mag_raw: Vector3::new(f(1), f(2), f(3)),
        }
    } else {
        Record::Imu(Sample {
            t_s: f(0),
            acc_raw: Vector3::new(f(1), f(2), f(3)),
            gyr_raw: Vector3::new(f(4), f(5), f(6)),
        })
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

/// The header bytes of a journal (its length is a multiple of [`RECORD_BYTES`]), in the layout
/// of `h.format_version` (a version 1 header has no magnetometer path).
pub fn encode_header(h: &JournalHeader) -> Vec<u8> {
    let acc = path_bytes(&h.acc_path);
    let gyr = path_bytes(&h.gyr_path);
    let mag = h.mag_path.as_deref().map(path_bytes).unwrap_or_default();
    let prov = h.provenance.as_bytes();
    let mut fields: Vec<&[u8]> = vec![&acc, &gyr];
    if h.format_version != FORMAT_VERSION_1 {
        fields.push(&mag);
    }
    fields.push(prov);
    let body = FIXED_HEADER + fields.iter().map(|f| 4 + f.len()).sum::<usize>() + 4;
    let total = body.div_ceil(RECORD_BYTES) * RECORD_BYTES;

    let mut b = Vec::with_capacity(total);
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&h.format_version.to_le_bytes());
    b.extend_from_slice(&(total as u32).to_le_bytes());
    b.extend_from_slice(&(RECORD_BYTES as u32).to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&h.start_unix_ns.to_le_bytes());
    for field in fields {
        b.extend_from_slice(&(field.len() as u32).to_le_bytes());
        b.extend_from_slice(field);
    }
    b.resize(total - 4, 0);
    let crc = crc32(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    b
}

/// Parse the header at the start of `bytes`; returns it and its length.
pub(super) fn decode_header(bytes: &[u8]) -> Result<(JournalHeader, usize), String> {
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
    if version != FORMAT_VERSION && version != FORMAT_VERSION_1 {
        return Err(format!(
            "journal format version {version}; this build reads versions {FORMAT_VERSION_1} \
             and {FORMAT_VERSION}"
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
    let mag_path = match version {
        FORMAT_VERSION_1 => None,
        _ => match field("magnetometer path")? {
            [] => None,
            m => Some(
                path_from_bytes(m)
                    .ok_or_else(|| "journal header: magnetometer path is not UTF-8".to_owned())?,
            ),
        },
    };
    let provenance = std::str::from_utf8(field("provenance")?)
        .map_err(|e| format!("journal header: the provenance is not UTF-8 ({e})"))?
        .to_owned();
    Ok((
        JournalHeader {
            format_version: version,
            acc_path,
            gyr_path,
            mag_path,
            start_unix_ns,
            provenance,
        },
        header_len,
    ))
}

#[cfg(test)]
pub(super) mod tests {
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
    }

    pub(in crate::io::journal) fn header() -> JournalHeader {
        JournalHeader {
            format_version: FORMAT_VERSION,
            acc_path: PathBuf::from("/data/run 1/acc.txt"),
            gyr_path: PathBuf::from("/data/run 1/gyr.txt"),
            mag_path: Some(PathBuf::from("/data/run 1/mag.txt")),
            start_unix_ns: 1_767_225_600_123_456_789,
            provenance: r#"{"device":"/dev/ttyUSB0","format":"witmotion","µ":1}"#.to_owned(),
        }
    }

    pub(in crate::io::journal) fn sample(i: usize) -> Sample {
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
        // Without a magnetometer, and in version 1 (which has no place for one).
        for (version, mag) in [(FORMAT_VERSION, None), (FORMAT_VERSION_1, None)] {
            let h = JournalHeader {
                format_version: version,
                mag_path: mag,
                ..header()
            };
            let (back, _) = decode_header(&encode_header(&h)).unwrap();
            assert_eq!(back, h);
        }
        let v1 = encode_header(&JournalHeader {
            format_version: FORMAT_VERSION_1,
            ..header()
        });
        assert_eq!(
            decode_header(&v1).unwrap().0.mag_path,
            None,
            "not written in version 1"
        );
    }

    #[test]
    fn record_round_trips_bit_for_bit() {
        for i in [0usize, 1, 77, (1 << 32) + 5] {
            let s = sample(i);
            let r = encode_record(i as u64, &s);
            let Ok(Record::Imu(back)) = decode_record(FORMAT_VERSION, i as u64, &r) else {
                panic!("record {i}");
            };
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
        let mag = encode_mag_record(3, 0.5, &Vector3::new(1.0, -2.0, 3.0));
        for r in [encode_record(3, &sample(3)), mag] {
            for pos in 0..RECORD_BYTES {
                for bit in 0..8 {
                    let mut bad = r;
                    bad[pos] ^= 1 << bit;
                    assert!(
                        decode_record(FORMAT_VERSION, 3, &bad).is_err(),
                        "byte {pos} bit {bit}"
                    );
                }
            }
            // A valid record at the wrong place (swapped or duplicated writes).
            assert_eq!(
                decode_record(FORMAT_VERSION, 4, &r).unwrap_err(),
                DamageKind::Sequence {
                    found: 3,
                    expected: 4
                }
            );
        }
    }

    #[test]
    fn magnetometer_records_round_trip_and_share_the_sequence() {
        let m = Vector3::new(-0.0, 412.5, f64::MIN_POSITIVE);
        for seq in [0u64, 7, (1 << 31) - 1, 1 << 31, (1 << 32) + 9] {
            let r = encode_mag_record(seq, 12.25, &m);
            match decode_record(FORMAT_VERSION, seq, &r) {
                Ok(Record::Mag { t_s, mag_raw }) => {
                    assert_eq!(t_s, 12.25);
                    for (a, b) in mag_raw.iter().zip(m.iter()) {
                        assert_eq!(a.to_bits(), b.to_bits());
                    }
                }
                other => panic!("seq {seq}: {other:?}"),
            }
            let imu = encode_record(seq, &sample(1));
            assert!(matches!(
                decode_record(FORMAT_VERSION, seq, &imu),
                Ok(Record::Imu(_))
            ));
        }
        // A version 1 journal knows no kind: its sequence word is the whole index.
        let r = encode_record(5, &sample(5));
        assert!(matches!(
            decode_record(FORMAT_VERSION_1, 5, &r),
            Ok(Record::Imu(_))
        ));
        let mag = encode_mag_record(5, 0.0, &m);
        assert!(matches!(
            decode_record(FORMAT_VERSION_1, 5, &mag),
            Err(DamageKind::Sequence { .. })
        ));
    }
}
