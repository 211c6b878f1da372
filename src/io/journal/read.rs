//! Reading a journal back: the header strictly, the records tolerantly.
//!
//! [`read_journal`] is strict about the header (any defect is [`JournalError::BadHeader`] naming
//! the file) and tolerant of the records: it returns every record up to the first one that is
//! incomplete, fails its CRC or carries the wrong sequence number, and reports the bytes from
//! there on as `torn_bytes` with a [`Damage`] description. It never skips a bad record to
//! return the ones after it. When intact records follow the bad one (a flipped bit in the
//! middle, or out-of-order writeback before a power cut) [`Damage::intact_records_after`] says
//! how many, and [`recover`] keeps the journal as `<journal>.damaged` instead of removing it.
//!
//! [`recover`]: super::recover
//!
//! Invariant: a sample (or a magnetometer reading) is returned only from a record that decodes
//! (CRC and sequence number right) and that follows only such records.

use std::fs;
use std::path::Path;

use super::error::{io_err, JournalError};
use super::record::{
    decode_header, decode_record, DamageKind, JournalHeader, Record, RECORD_BYTES,
};
use crate::io::durable::Step;
use crate::sample::{MagRecording, Sample};

/// Where a journal's records stop being trustworthy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Damage {
    /// Index of the first record not returned (= the number of records returned: samples and
    /// magnetometer readings).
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
    /// The magnetometer readings among those records, in order (empty in a version 1 journal
    /// and for a recording without a magnetometer).
    pub mag: MagRecording,
    /// Bytes after the last returned record (0 for an intact journal).
    pub torn_bytes: u64,
    /// `None` when every byte after the header belongs to an intact record.
    pub damage: Option<Damage>,
}

/// Decode a whole journal held in memory; `path` is only used in messages. See the module doc
/// for what is tolerated.
pub fn decode_journal(bytes: &[u8], path: &Path) -> Result<JournalContents, JournalError> {
    let (header, header_len) = decode_header(bytes).map_err(|reason| JournalError::BadHeader {
        path: path.to_path_buf(),
        reason,
    })?;
    let body = &bytes[header_len..];
    let version = header.format_version;
    let mut samples = Vec::with_capacity(body.len() / RECORD_BYTES);
    let mut mag = MagRecording::default();
    let mut records = 0usize;
    let mut damage = None;
    for (i, r) in body.chunks(RECORD_BYTES).enumerate() {
        let seq = i as u64;
        match decode_record(version, seq, r) {
            Ok(Record::Imu(s)) => samples.push(s),
            Ok(Record::Mag { t_s, mag_raw }) => mag.push(t_s, mag_raw),
            Err(kind) => {
                let after = body.get((i + 1) * RECORD_BYTES..).unwrap_or(&[]);
                let intact_records_after = after
                    .chunks_exact(RECORD_BYTES)
                    .enumerate()
                    .filter(|(k, r)| decode_record(version, seq + 1 + *k as u64, r).is_ok())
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
        records += 1;
    }
    let torn_bytes = (body.len() - records * RECORD_BYTES) as u64;
    Ok(JournalContents {
        header,
        samples,
        mag,
        torn_bytes,
        damage,
    })
}

/// Read a journal: strict on the header, tolerant of a torn or damaged tail (module doc).
pub fn read_journal(path: &Path) -> Result<JournalContents, JournalError> {
    let bytes = fs::read(path).map_err(io_err(Step::Read, path))?;
    decode_journal(&bytes, path)
}

#[cfg(test)]
mod tests {
    use super::super::record::tests::{header, sample};
    use super::super::record::{encode_header, encode_mag_record, encode_record, MAGIC};
    use super::*;
    use proptest::prelude::*;

    proptest! {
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
                bytes.len() - encode_header(&h).len() - (c.samples.len() + c.mag.len()) * RECORD_BYTES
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
        // Magnetometer readings among the samples: each cut keeps a prefix of both.
        let mut bytes = h.clone();
        let mut seq = 0u64;
        for i in 0..6usize {
            let s = sample(i);
            bytes.extend_from_slice(&encode_record(seq, &s));
            seq += 1;
            if i % 2 == 0 {
                bytes.extend_from_slice(&encode_mag_record(seq, s.t_s, &s.acc_raw));
                seq += 1;
            }
        }
        let whole = decode_journal(&bytes, Path::new("j")).unwrap();
        assert_eq!((whole.samples.len(), whole.mag.len()), (6, 3));
        assert_eq!(whole.mag.t_s, [sample(0).t_s, sample(2).t_s, sample(4).t_s]);
        assert_eq!(whole.mag.mag_raw[1], sample(2).acc_raw);
        for cut in h.len()..=bytes.len() {
            let c = decode_journal(&bytes[..cut], Path::new("j")).unwrap();
            let records = (cut - h.len()) / RECORD_BYTES;
            assert_eq!(c.samples.len() + c.mag.len(), records, "cut {cut}");
            assert_eq!(c.samples[..], whole.samples[..c.samples.len()]);
            assert_eq!(c.mag.t_s[..], whole.mag.t_s[..c.mag.len()]);
        }
        // Cut inside the header: strict.
        for cut in 0..h.len() {
            assert!(matches!(
                decode_journal(&bytes[..cut], Path::new("j")),
                Err(JournalError::BadHeader { .. })
            ));
        }
    }
}
