//! Where a journal lives and the recorder's side of it, [`JournalWriter`]: create, append
//! samples and magnetometer readings, sync, commit.
//!
//! # Where
//!
//! `<acc file name>.journal` in the accelerometer file's folder ([`journal_path`]): recording to
//! `run1/acc.txt` journals to `run1/acc.txt.journal`. One journal per recording; a journal that
//! is present when a recording starts belongs to a recording that did not finish.
//!
//! # Invariants
//!
//! - A journal never exists with a partial header: it is written to a temporary file, synced,
//!   then linked into place.
//! - The file holds the header and whole records only: a failed write is cut back to the last
//!   whole record and its records stay buffered for the next write.
//! - Records are numbered in the order they are appended, samples and magnetometer readings in
//!   one sequence; a magnetometer reading is appended after the sample it came with (a
//!   catch-up may write it later), so the two kinds are counted apart ([`JournalStats`]).
//! - The writer holds an exclusive lock on its journal for as long as it lives (the kernel drops
//!   it with the process, kill -9 included).

use std::fs::{self, File};
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use super::error::{io_err, JournalError};
use nalgebra::Vector3;

use super::record::{
    encode_header, encode_mag_record, encode_record, JournalHeader, FORMAT_VERSION,
    MAX_PROVENANCE_BYTES, RECORD_BYTES,
};
use crate::io::durable::{
    self, create_dir_all_durable, fsync_dir, parent_dir, write_session_files, DurableError, Step,
};
use crate::sample::{MagRecording, Sample};

/// Records the writer buffers before handing them to the kernel (16 KiB).
pub const FLUSH_RECORDS: usize = 256;
/// Sample time after which the oldest unsynced sample is synced, seconds.
pub const SYNC_INTERVAL_S: f64 = 1.0;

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
    /// Magnetometer readings appended.
    pub mag_records: u64,
    /// Magnetometer readings handed to the kernel.
    pub written_mag_records: u64,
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
/// [`recover`]: super::recover
#[derive(Debug)]
pub struct JournalWriter {
    /// The journal, open for writing, locked.
    file: File,
    /// Its path, for messages and removal.
    path: PathBuf,
    /// The targets as the caller gave them (for [`JournalWriter::commit`]).
    acc_path: PathBuf,
    gyr_path: PathBuf,
    /// Whether the header names a magnetometer file (readings may be appended).
    has_mag_file: bool,
    /// Encoded records not yet handed to the kernel.
    buf: Vec<u8>,
    /// Of them, magnetometer readings.
    buf_mag: u64,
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
    /// Fails with [`JournalError::Exists`] when a journal is already there. A journal made
    /// here holds no magnetometer reading ([`JournalWriter::create_with_mag`] does).
    pub fn create(
        acc_path: &Path,
        gyr_path: &Path,
        provenance: &str,
    ) -> Result<Self, JournalError> {
        Self::create_with_mag(acc_path, gyr_path, None, provenance)
    }

    /// [`JournalWriter::create`], with the header also naming the magnetometer file
    /// (`mag_path`, made absolute) that recovery writes when readings were appended
    /// ([`JournalWriter::append_mag`]).
    pub fn create_with_mag(
        acc_path: &Path,
        gyr_path: &Path,
        mag_path: Option<&Path>,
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
            mag_path: mag_path
                .map(|m| std::path::absolute(m).map_err(io_err(Step::Open, m)))
                .transpose()?,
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
            has_mag_file: mag_path.is_some(),
            buf: Vec::with_capacity(FLUSH_RECORDS * RECORD_BYTES),
            buf_mag: 0,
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
            .extend_from_slice(&encode_record(self.next_seq(), s));
        self.stats.records += 1;
        self.appended(s.t_s)
    }

    /// Append one magnetometer reading at `t_s` (the time of the sample it came with, which
    /// should be appended first), buffered like the samples.
    ///
    /// Refused for a journal created without a magnetometer file ([`JournalError::NoMagFile`])
    /// and for a NaN or infinite value ([`JournalError::MagNotFinite`]).
    pub fn append_mag(&mut self, t_s: f64, mag_raw: &Vector3<f64>) -> Result<(), JournalError> {
        if !self.has_mag_file {
            return Err(JournalError::NoMagFile {
                path: self.path.clone(),
            });
        }
        if !(t_s.is_finite() && mag_raw.iter().all(|v| v.is_finite())) {
            return Err(JournalError::MagNotFinite {
                index: self.stats.mag_records,
                t_s,
            });
        }
        self.buf
            .extend_from_slice(&encode_mag_record(self.next_seq(), t_s, mag_raw));
        self.stats.mag_records += 1;
        self.buf_mag += 1;
        self.appended(t_s)
    }

    /// The position of the next record: every record appended so far, of either kind.
    fn next_seq(&self) -> u64 {
        self.stats.records + self.stats.mag_records
    }

    /// After a record went into the buffer: note its time, hand the buffer over when full.
    fn appended(&mut self, t_s: f64) -> Result<(), JournalError> {
        self.oldest_unsynced_s.get_or_insert(t_s);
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
                let records = (self.buf.len() / RECORD_BYTES) as u64;
                self.stats.written_records += records - self.buf_mag;
                self.stats.written_mag_records += self.buf_mag;
                self.buf.clear();
                self.buf_mag = 0;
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

    /// Forget the records that a failed write left buffered: the journal then holds (and counts)
    /// only what reached the file. The recorder keeps every sample in memory, so nothing is lost
    /// here: [`JournalWriter::catch_up`] writes the missing ones from that copy once the storage
    /// works again, instead of the buffer growing with the whole session.
    pub fn drop_unwritten(&mut self) {
        self.buf.clear();
        self.buf_mag = 0;
        self.stats.records = self.stats.written_records;
        self.stats.mag_records = self.stats.written_mag_records;
        self.flush_at = FLUSH_RECORDS * RECORD_BYTES;
    }

    /// Append `samples[records..]` (the part of the recorder's copy the journal does not hold
    /// yet), at most `max` of them, and the magnetometer readings the journal lacks up to the
    /// last of those samples (a reading has its sample's time), then sync once everything is
    /// in. Returns whether the journal now holds all of `samples` and `mag`. Both must start
    /// with what was appended so far.
    ///
    /// On error the unwritten part is dropped again ([`JournalWriter::drop_unwritten`]), so a
    /// later call starts from what the file really holds.
    pub fn catch_up(
        &mut self,
        samples: &[Sample],
        mag: &MagRecording,
        max: usize,
    ) -> Result<bool, JournalError> {
        let from = usize::try_from(self.stats.records).unwrap_or(usize::MAX);
        let to = from.saturating_add(max).min(samples.len());
        let mag_from = usize::try_from(self.stats.mag_records).unwrap_or(usize::MAX);
        let mag_to = if to == samples.len() {
            mag.len()
        } else {
            match to.checked_sub(1).and_then(|i| samples.get(i)) {
                Some(last) => mag.t_s.partition_point(|t| *t <= last.t_s),
                None => 0,
            }
        }
        .max(mag_from.min(mag.len()));
        let done = to == samples.len() && mag_to == mag.len();
        let res = (|| {
            for s in samples.get(from..to).unwrap_or(&[]) {
                self.append(s)?;
            }
            let readings = mag.t_s.iter().zip(&mag.mag_raw);
            for (t, m) in readings.take(mag_to).skip(mag_from) {
                self.append_mag(*t, m)?;
            }
            if done {
                self.sync_now()?;
            } else {
                self.flush()?;
            }
            Ok(done)
        })();
        if res.is_err() {
            self.drop_unwritten();
        }
        res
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
    /// On error the journal stays, complete, for [`recover`](super::recover). For a recording
    /// without magnetometer readings: the recorder writes those with
    /// [`write_session_files_with_mag`](crate::io::durable::write_session_files_with_mag).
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
pub(super) fn lock(file: &File, path: &Path) -> Result<(), JournalError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::journal::read_journal;
    use nalgebra::Vector3;

    fn samples(n: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| Sample {
                t_s: i as f64 * 0.001,
                acc_raw: Vector3::new(i as f64, 2.0, 3.0),
                gyr_raw: Vector3::new(4.0, 5.0, -(i as f64)),
            })
            .collect()
    }

    /// A reading with every tenth sample, at its time.
    fn readings(all: &[Sample]) -> MagRecording {
        let mut m = MagRecording::default();
        for s in all.iter().step_by(10) {
            m.push(s.t_s, Vector3::new(s.t_s, -1.0, 2.0));
        }
        m
    }

    #[test]
    fn a_journal_that_lost_its_buffer_catches_up_from_the_samples_in_memory() {
        let dir = tempfile::tempdir().unwrap();
        let (acc, gyr) = (dir.path().join("acc.txt"), dir.path().join("gyr.txt"));
        let all = samples(1000);
        let mag = readings(&all);
        let mag_path = dir.path().join("mag.txt");
        let mut j = JournalWriter::create_with_mag(&acc, &gyr, Some(&mag_path), "{}").unwrap();
        for (i, s) in all[..600].iter().enumerate() {
            j.append(s).unwrap();
            if i % 10 == 0 {
                j.append_mag(mag.t_s[i / 10], &mag.mag_raw[i / 10]).unwrap();
            }
        }
        // As after a failed write: what did not reach the file is forgotten, not buffered.
        let written = j.stats().written_records;
        assert!(written > 0 && written < 600, "{written}");
        j.drop_unwritten();
        assert_eq!(j.stats().records, written);
        assert_eq!(j.stats().mag_records, j.stats().written_mag_records);
        // Bounded steps, then the rest; only a complete journal is synced.
        assert!(!j.catch_up(&all, &mag, 100).unwrap());
        assert_eq!(j.stats().records, written + 100);
        // The readings up to the last sample caught up, none beyond.
        let upto = usize::try_from(written + 100).unwrap();
        assert_eq!(j.stats().mag_records as usize, (upto - 1) / 10 + 1);
        assert!(j.catch_up(&all, &mag, usize::MAX).unwrap());
        assert_eq!(j.stats().synced_records, 1000);
        assert!(
            j.catch_up(&all, &mag, usize::MAX).unwrap(),
            "nothing left to do"
        );
        let back = read_journal(j.path()).unwrap();
        assert_eq!(back.samples, all, "every sample once, in order");
        assert_eq!(back.mag, mag, "every reading once, in order");
        assert_eq!(back.header.mag_path.as_deref(), Some(mag_path.as_path()));
        assert!(back.damage.is_none());
    }

    #[test]
    fn magnetometer_readings_need_a_file_and_finite_values() {
        let dir = tempfile::tempdir().unwrap();
        let (acc, gyr) = (dir.path().join("acc.txt"), dir.path().join("gyr.txt"));
        let mut j = JournalWriter::create(&acc, &gyr, "").unwrap();
        let e = j.append_mag(0.0, &Vector3::new(1.0, 2.0, 3.0)).unwrap_err();
        assert!(matches!(e, JournalError::NoMagFile { .. }), "{e}");
        j.finish_and_remove().unwrap();
        let mag = dir.path().join("mag.txt");
        let mut j = JournalWriter::create_with_mag(&acc, &gyr, Some(&mag), "").unwrap();
        let e = j
            .append_mag(0.0, &Vector3::new(1.0, f64::NAN, 3.0))
            .unwrap_err();
        assert!(
            matches!(e, JournalError::MagNotFinite { index: 0, .. }),
            "{e}"
        );
        assert_eq!(j.stats().mag_records, 0);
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
