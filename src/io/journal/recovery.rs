//! Recovery: turning the journal of an unfinished recording back into its files.
//!
//! [`recover`] turns a journal back into the two files (three with magnetometer readings: the
//! magnetometer file the journal's header names), byte for byte what a clean stop would have
//! written (it calls [`write_session_files_with_mag`] with the journal's records), never
//! overwriting a file, then removes the journal. A target that already holds exactly those
//! bytes (a clean stop killed between its two file moves) counts as done, so such a recording
//! is not stuck. The writer holds an exclusive lock on its journal for as long as it lives (the
//! kernel drops it with the process, kill -9 included), and [`recover`] refuses a locked
//! journal ([`JournalError::InUse`]).
//!
//! Invariants: recovery never overwrites a file, never touches a journal a running recorder
//! holds, and removes the journal only once the files are durable; a journal with intact
//! records after its damage is kept as `<journal>.damaged` rather than removed.
//!
//! [`write_session_files_with_mag`]: crate::io::durable::write_session_files_with_mag

use std::fs::{self, File};
use std::path::{Path, PathBuf};

use super::error::{io_err, JournalError};
use super::read::{read_journal, Damage};
use super::record::JournalHeader;
use super::writer::{find_journal, journal_path, lock};
use crate::io::durable::{
    self, fsync_dir, parent_dir, write_session_files_with, DurableError, Existing, MagFile, Step,
};
use crate::sample::{MagRecording, Sample};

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
    /// through [`session_samples_as_written`](crate::io::durable::session_samples_as_written)).
    pub samples: Vec<Sample>,
    /// Bytes dropped after the last intact record.
    pub torn_bytes: u64,
    pub damage: Option<Damage>,
    /// Per target (acc, gyr): it was already there with exactly these bytes (a commit that was
    /// interrupted after moving it into place), so it was left alone.
    pub already_in_place: [bool; 2],
    /// The magnetometer file written (or found in place), when the journal held readings.
    pub mag_path: Option<PathBuf>,
    /// The recovered magnetometer readings, as in the journal (for an in-process use, pass
    /// them through [`mag_as_written`](crate::io::durable::mag_as_written)).
    pub mag: MagRecording,
    /// The magnetometer file was already there with exactly these bytes.
    pub mag_already_in_place: bool,
    pub journal: JournalFate,
}

/// Turn the journal of an unfinished recording back into its files, byte for byte what a
/// clean stop with the same samples (and magnetometer readings) would have written, then
/// remove the journal.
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
    recover_with_mag(journal_or_acc_path, targets, None)
}

/// [`recover`], with the magnetometer readings going to `mag_target` instead of the file the
/// journal's header names.
pub fn recover_with_mag(
    journal_or_acc_path: &Path,
    targets: Option<(&Path, &Path)>,
    mag_target: Option<&Path>,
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
    let mag_path = match (mag_target, &contents.header.mag_path) {
        _ if contents.mag.is_empty() => None,
        (Some(m), _) => Some(m.to_path_buf()),
        (None, Some(m)) => Some(m.clone()),
        (None, None) => {
            // Only a journal written by hand gets here: the writer refuses readings then.
            tracing::warn!(
                journal = %journal.display(),
                readings = contents.mag.len(),
                "magnetometer readings but no magnetometer file named: not recovered"
            );
            None
        }
    };
    let mag_file = mag_path.as_deref().map(|path| MagFile {
        path,
        readings: &contents.mag,
    });
    let [acc_kept, gyr_kept, mag_kept] = write_session_files_with(
        &acc_path,
        &gyr_path,
        &contents.samples,
        mag_file,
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
        already_in_place: [acc_kept, gyr_kept],
        mag_path,
        mag: contents.mag,
        mag_already_in_place: mag_kept,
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
