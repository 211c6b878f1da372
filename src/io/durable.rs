//! Durable final files: the accelerometer and gyroscope files of a session (and its
//! magnetometer file when it has readings), written so that a crash or power cut at any moment
//! leaves either no file or a complete one, never a partial one.
//!
//! # The order (fixed, every step checked)
//!
//! [`write_session_files`]:
//!
//! 1. Check before touching the disk: the paths differ, every value is finite (the files
//!    could not hold NaN or infinity), and, unless `overwrite`, no file exists.
//! 2. Create the missing parent folders, and fsync the folder above each new one so the new
//!    entries survive a power cut.
//! 3. The files at once (`rayon::join`), each: create a new temporary file
//!    `.<name>.<pid>.<n>.tmp` in the target's folder; format the lines ([`format_line`], the
//!    IMUCalibDumper layout) in rounds of 16 parallel blocks of 4096 lines (about 3 MB per file
//!    in memory at a time, not the whole file) and write each round in order; `sync_all`.
//! 4. Move the accelerometer file into place, then the gyroscope file, then the magnetometer
//!    file ([`write_session_files_with_mag`]; none without readings). Without `overwrite` this
//!    is a hard link, which fails instead of replacing a file that appeared meanwhile, followed by
//!    removing the temporary name; on file systems without hard links (FAT, exFAT) it is an
//!    existence check followed by a rename (a small race, logged once). With `overwrite` it is a
//!    `rename`, which atomically replaces the old file.
//! 5. fsync each target folder (once when they share it): only now are the names durable.
//!
//! On any error the temporary files are removed, and a file this call already moved into place
//! without `overwrite` is removed again, so a failure leaves the targets as they were (with
//! `overwrite`, a failure between the moves can leave a new acc file beside an old gyr file).
//! A crash can leave a temporary file behind; it is never read and may be deleted.
//!
//! # What a reader gets back
//!
//! Values are written so that they read back bit for bit; timestamps are rounded to the
//! microsecond ([`written_timestamp`]). [`session_samples_as_written`] gives the
//! [`Recording`] that [`read_recording`](super::dumper::read_recording) returns for these files,
//! so an in-process calibration computes exactly what `calibrate` on the files computes;
//! [`mag_as_written`] gives the [`MagRecording`] that reading the magnetometer file back gives.
//! The magnetometer file has the same layout and timestamps as the others (`t mx my mz`, a
//! reading at the time of the sample it came with).
//!
//! # Speed
//!
//! 600,000 samples per file (10 minutes at 1 kHz, 2 x 29 MB of float-valued test data) take
//! about 0.12 s of wall time and 0.2 s of CPU on a 2-core machine with ext4 on an SSD, fsyncs
//! included; formatting is most of it (`tests/journal.rs`, the ignored
//! `speed_write_session_files`). Integer raw counts format about twice as fast as floats.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use nalgebra::Vector3;
use rayon::prelude::*;

use super::dumper::{format_line, written_timestamp};
use crate::sample::{MagRecording, Recording, Sample};

/// What was being done when the operating system refused; part of every I/O error message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    CreateFolder,
    CreateTemp,
    Open,
    Read,
    Write,
    Sync,
    /// Moving a finished temporary file to its final name (link or rename).
    Place,
    SyncFolder,
    Remove,
    Lock,
}

impl std::fmt::Display for Step {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Step::CreateFolder => "creating folder",
            Step::CreateTemp => "creating temporary file",
            Step::Open => "opening",
            Step::Read => "reading",
            Step::Write => "writing",
            Step::Sync => "syncing",
            Step::Place => "moving into place",
            Step::SyncFolder => "syncing folder",
            Step::Remove => "removing",
            Step::Lock => "locking",
        })
    }
}

/// Why the session files were not written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DurableError {
    /// The operating system refused a step. The reason is the `source`, so an error chain
    /// printed with `{:#}` names it once.
    #[error("{step} {}", path.display())]
    Io {
        step: Step,
        path: PathBuf,
        #[source]
        source: io::Error,
    },

    /// The target exists and overwriting was not allowed.
    #[error("{}: the file exists; refusing to overwrite it", path.display())]
    Exists { path: PathBuf },

    /// Both targets are the same path: the gyroscope file would replace the accelerometer file.
    #[error("the accelerometer and the gyroscope file are the same path {}", path.display())]
    SamePath { path: PathBuf },

    /// A value the files cannot hold (they could not be read back).
    #[error(
        "sample {index} (t = {t_s} s) has a NaN or infinite value, which the files cannot hold"
    )]
    NotFinite { index: usize, t_s: f64 },

    /// The magnetometer file is also the accelerometer or the gyroscope file.
    #[error("the magnetometer file {} is also the accelerometer or the gyroscope file", path.display())]
    MagSamePath { path: PathBuf },

    /// A magnetometer reading the file cannot hold.
    #[error(
        "magnetometer reading {index} (t = {t_s} s) has a NaN or infinite value, which the \
         files cannot hold"
    )]
    MagNotFinite { index: usize, t_s: f64 },

    /// A written timestamp decreases, so a reader would reject the files (they are still
    /// written by [`write_session_files`]; only [`session_samples_as_written`] fails).
    #[error(
        "sample {index}: written timestamp {this_s} s is earlier than {prev_s} s of the sample \
         before it; a reader of the files would reject them"
    )]
    Unsorted {
        index: usize,
        prev_s: f64,
        this_s: f64,
    },
}

impl DurableError {
    pub(crate) fn io(step: Step, path: &Path) -> impl FnOnce(io::Error) -> Self + '_ {
        move |source| DurableError::Io {
            step,
            path: path.to_path_buf(),
            source,
        }
    }
}

/// What to do when a target file exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Existing {
    /// Fail with [`DurableError::Exists`].
    Refuse,
    /// Replace it (atomically, by rename).
    Overwrite,
    /// Keep it when it holds exactly the bytes that would be written (an interrupted earlier
    /// write of the same samples); fail with [`DurableError::Exists`] otherwise. Used by
    /// recovery, which must never overwrite but must finish an interrupted commit.
    KeepIfIdentical,
}

/// Write the accelerometer and gyroscope files of a session durably (see the module doc for the
/// order of steps). Timestamps are written as given (seconds, t = 0 being the first sample is
/// the caller's choice); `samples` may be empty (two empty files).
///
/// Errors name the path and the step; nothing is left behind on failure.
pub fn write_session_files(
    acc_path: &Path,
    gyr_path: &Path,
    samples: &[Sample],
    overwrite: bool,
) -> Result<(), DurableError> {
    write_session_files_with_mag(acc_path, gyr_path, samples, None, overwrite)
}

/// The magnetometer file of a session: where it goes and the readings it holds (on the time
/// origin of the session's samples).
#[derive(Debug, Clone, Copy)]
pub struct MagFile<'a> {
    pub path: &'a Path,
    pub readings: &'a MagRecording,
}

/// [`write_session_files`], and the magnetometer file with it when `mag` has readings (in the
/// same layout, `t mx my mz`), durably in the same steps: all three files are in place, or
/// none that was not there before.
pub fn write_session_files_with_mag(
    acc_path: &Path,
    gyr_path: &Path,
    samples: &[Sample],
    mag: Option<MagFile<'_>>,
    overwrite: bool,
) -> Result<(), DurableError> {
    let mode = if overwrite {
        Existing::Overwrite
    } else {
        Existing::Refuse
    };
    write_session_files_with(acc_path, gyr_path, samples, mag, mode).map(|_| ())
}

/// The bytes [`write_session_files`] writes for `samples`, both files together: what a full disk
/// must have free for them (formatted in parallel blocks; about 0.1 s for 600,000 samples).
pub fn session_file_bytes(samples: &[Sample]) -> u64 {
    [Triad::Acc, Triad::Gyr]
        .into_iter()
        .map(|t| Lines::Triad(samples, t).bytes())
        .sum()
}

/// The bytes of the magnetometer file of `mag` (0 without readings: no file).
pub fn mag_file_bytes(mag: &MagRecording) -> u64 {
    Lines::Mag(mag).bytes()
}

/// Which triad a file holds.
#[derive(Debug, Clone, Copy)]
enum Triad {
    Acc,
    Gyr,
}

impl Triad {
    #[inline]
    fn of(self, s: &Sample) -> &Vector3<f64> {
        match self {
            Triad::Acc => &s.acc_raw,
            Triad::Gyr => &s.gyr_raw,
        }
    }
}

/// The lines of one file: a triad of the samples, or the magnetometer readings.
#[derive(Debug, Clone, Copy)]
enum Lines<'a> {
    Triad(&'a [Sample], Triad),
    Mag(&'a MagRecording),
}

impl Lines<'_> {
    fn len(&self) -> usize {
        match self {
            Lines::Triad(s, _) => s.len(),
            Lines::Mag(m) => m.len().min(m.mag_raw.len()),
        }
    }

    /// Append line `i` (in bounds: `i < self.len()`).
    #[inline]
    fn push(&self, i: usize, buf: &mut Vec<u8>) {
        match self {
            Lines::Triad(s, t) => format_line(buf, s[i].t_s, t.of(&s[i])),
            Lines::Mag(m) => format_line(buf, m.t_s[i], &m.mag_raw[i]),
        }
    }

    /// The bytes of the whole file.
    fn bytes(&self) -> u64 {
        let n = self.len();
        (0..n.div_ceil(BLOCK_LINES))
            .into_par_iter()
            .map(|k| {
                let mut buf = Vec::with_capacity(96);
                let mut total = 0u64;
                for i in k * BLOCK_LINES..((k + 1) * BLOCK_LINES).min(n) {
                    buf.clear();
                    self.push(i, &mut buf);
                    total += buf.len() as u64;
                }
                total
            })
            .sum()
    }
}

/// A file ready to be moved into place.
enum Staged {
    Temp {
        tmp: PathBuf,
        target: PathBuf,
    },
    /// The target already holds exactly these bytes ([`Existing::KeepIfIdentical`]).
    AlreadyThere,
}

fn same_path(a: &Path, b: &Path) -> bool {
    match (std::path::absolute(a), std::path::absolute(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Per target (acc, gyr, mag): true when it was already in place with identical content (the
/// third is false without a magnetometer file).
pub(crate) fn write_session_files_with(
    acc_path: &Path,
    gyr_path: &Path,
    samples: &[Sample],
    mag: Option<MagFile<'_>>,
    mode: Existing,
) -> Result<[bool; 3], DurableError> {
    if same_path(acc_path, gyr_path) {
        return Err(DurableError::SamePath {
            path: acc_path.to_path_buf(),
        });
    }
    // Without readings, no magnetometer file.
    let mag = mag.filter(|m| !m.readings.is_empty());
    if let Some(m) = mag.filter(|m| same_path(m.path, acc_path) || same_path(m.path, gyr_path)) {
        return Err(DurableError::MagSamePath {
            path: m.path.to_path_buf(),
        });
    }
    check_finite(samples)?;
    if let Some(m) = mag {
        check_mag_finite(m.readings)?;
    }
    let mut targets = vec![
        (acc_path, Lines::Triad(samples, Triad::Acc)),
        (gyr_path, Lines::Triad(samples, Triad::Gyr)),
    ];
    if let Some(m) = mag {
        targets.push((m.path, Lines::Mag(m.readings)));
    }
    if mode == Existing::Refuse {
        if let Some((p, _)) = targets.iter().find(|(p, _)| exists(p)) {
            return Err(DurableError::Exists {
                path: p.to_path_buf(),
            });
        }
    }
    let mut dirs: Vec<PathBuf> = Vec::with_capacity(3);
    for (p, _) in &targets {
        let d = parent_dir(p);
        if !dirs.contains(&d) {
            create_dir_all_durable(&d)?;
            dirs.push(d);
        }
    }

    let results: Vec<Result<Staged, DurableError>> = targets
        .par_iter()
        .map(|(p, lines)| stage(p, *lines, mode))
        .collect();
    let mut staged = Vec::with_capacity(results.len());
    let mut failed = None;
    for r in results {
        match r {
            Ok(s) => staged.push(s),
            Err(e) => {
                failed.get_or_insert(e);
            }
        }
    }
    if let Some(e) = failed {
        for s in &staged {
            discard(s);
        }
        return Err(e);
    }

    let mut placed: Vec<&Path> = Vec::with_capacity(3);
    for (i, s) in staged.iter().enumerate() {
        if let Err(e) = place(s, mode) {
            for s in &staged[i..] {
                discard(s);
            }
            if mode != Existing::Overwrite {
                // Ours alone (linked without replacing anything): undo, so the set stays whole.
                for p in placed {
                    let _ = fs::remove_file(p);
                }
            }
            return Err(e);
        }
        if let Staged::Temp { target, .. } = s {
            placed.push(target);
        }
    }

    for d in &dirs {
        fsync_dir(d)?;
    }
    let there = |i: usize| matches!(staged.get(i), Some(Staged::AlreadyThere));
    Ok([there(0), there(1), there(2)])
}

fn check_finite(samples: &[Sample]) -> Result<(), DurableError> {
    let bad = samples.par_iter().position_first(|s| {
        !(s.t_s.is_finite()
            && s.acc_raw.iter().all(|v| v.is_finite())
            && s.gyr_raw.iter().all(|v| v.is_finite()))
    });
    match bad {
        Some(index) => Err(DurableError::NotFinite {
            index,
            t_s: samples[index].t_s,
        }),
        None => Ok(()),
    }
}

fn check_mag_finite(mag: &MagRecording) -> Result<(), DurableError> {
    let bad = mag
        .t_s
        .iter()
        .zip(&mag.mag_raw)
        .position(|(t, v)| !(t.is_finite() && v.iter().all(|x| x.is_finite())));
    match bad {
        Some(index) => Err(DurableError::MagNotFinite {
            index,
            t_s: mag.t_s[index],
        }),
        None => Ok(()),
    }
}

/// Lines per formatting task: ~200 kB buffers, few enough writes, enough tasks to balance.
const BLOCK_LINES: usize = 4096;
/// Blocks formatted in parallel before they are written in order: ~3 MB per file in memory at
/// a time (not the whole file), and the kernel starts writing back while later rounds format.
const ROUND_BLOCKS: usize = 16;

/// Format the file's lines in rounds of parallel blocks and hand each block, in order, to `f`.
fn for_each_block(
    lines: Lines<'_>,
    mut f: impl FnMut(&[u8]) -> Result<(), DurableError>,
) -> Result<(), DurableError> {
    let n = lines.len();
    // A line is 40-90 bytes; one growth step at most for float-valued data.
    let mut bufs: Vec<Vec<u8>> = (0..ROUND_BLOCKS.min(n.div_ceil(BLOCK_LINES)))
        .map(|_| Vec::with_capacity(BLOCK_LINES * 64))
        .collect();
    let round = BLOCK_LINES * ROUND_BLOCKS;
    for start in (0..n).step_by(round) {
        let end = (start + round).min(n);
        let blocks = (end - start).div_ceil(BLOCK_LINES);
        bufs[..blocks]
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, buf)| {
                buf.clear();
                let lo = start + k * BLOCK_LINES;
                for i in lo..(lo + BLOCK_LINES).min(end) {
                    lines.push(i, buf);
                }
            });
        for b in &bufs[..blocks] {
            f(b)?;
        }
    }
    Ok(())
}

fn stage(target: &Path, lines: Lines<'_>, mode: Existing) -> Result<Staged, DurableError> {
    if mode == Existing::KeepIfIdentical && exists(target) {
        return check_identical(target, lines).map(|()| Staged::AlreadyThere);
    }
    let (tmp, mut file) = create_temp(target)?;
    let written = for_each_block(lines, |b| {
        file.write_all(b)
            .map_err(DurableError::io(Step::Write, &tmp))
    })
    .and_then(|()| file.sync_all().map_err(DurableError::io(Step::Sync, &tmp)));
    match written {
        Ok(()) => Ok(Staged::Temp {
            tmp,
            target: target.to_path_buf(),
        }),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

fn discard(s: &Staged) {
    if let Staged::Temp { tmp, .. } = s {
        let _ = fs::remove_file(tmp);
    }
}

fn place(s: &Staged, mode: Existing) -> Result<(), DurableError> {
    match s {
        Staged::AlreadyThere => Ok(()),
        Staged::Temp { tmp, target } => {
            if mode == Existing::Overwrite {
                fs::rename(tmp, target).map_err(DurableError::io(Step::Place, target))
            } else {
                place_no_clobber(tmp, target)
            }
        }
    }
}

/// Give the file at `tmp` the name `target` without ever replacing an existing `target`, then
/// drop the name `tmp`. The caller fsyncs the folder.
pub(crate) fn place_no_clobber(tmp: &Path, target: &Path) -> Result<(), DurableError> {
    match fs::hard_link(tmp, target) {
        Ok(()) => {
            // Both names point at the file now; failing to drop the temporary one loses nothing.
            let _ = fs::remove_file(tmp);
            Ok(())
        }
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => Err(DurableError::Exists {
            path: target.to_path_buf(),
        }),
        Err(e) => {
            // No hard links here (FAT, exFAT, some network file systems): check, then rename.
            static WARNED: AtomicBool = AtomicBool::new(false);
            if !WARNED.swap(true, Ordering::Relaxed) {
                tracing::warn!(
                    folder = %parent_dir(target).display(),
                    error = %e,
                    "no hard links on this file system: placing files by rename after an \
                     existence check"
                );
            }
            if exists(target) {
                return Err(DurableError::Exists {
                    path: target.to_path_buf(),
                });
            }
            fs::rename(tmp, target).map_err(DurableError::io(Step::Place, target))
        }
    }
}

/// `Ok` when the file at `path` holds exactly the bytes that would be written, else
/// [`DurableError::Exists`] (found at the first difference, without formatting the rest).
fn check_identical(path: &Path, lines: Lines<'_>) -> Result<(), DurableError> {
    let differs = || DurableError::Exists {
        path: path.to_path_buf(),
    };
    let f = File::open(path).map_err(DurableError::io(Step::Open, path))?;
    let mut f = io::BufReader::with_capacity(1 << 20, f);
    let mut have = Vec::new();
    for_each_block(lines, |b| {
        have.resize(b.len(), 0);
        match f.read_exact(&mut have) {
            Ok(()) if have == b => Ok(()),
            Ok(()) => Err(differs()),
            Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => Err(differs()),
            Err(e) => Err(DurableError::io(Step::Read, path)(e)),
        }
    })?;
    // Nothing may follow.
    let mut one = [0u8; 1];
    match f
        .read(&mut one)
        .map_err(DurableError::io(Step::Read, path))?
    {
        0 => Ok(()),
        _ => Err(differs()),
    }
}

/// Distinguishes temporary files of one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A new, empty temporary file `.<name>.<pid>.<n>.tmp` beside `target`.
pub(crate) fn create_temp(target: &Path) -> Result<(PathBuf, File), DurableError> {
    let dir = parent_dir(target);
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "file".to_owned());
    loop {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{}.{n}.tmp", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(source) => {
                return Err(DurableError::Io {
                    step: Step::CreateTemp,
                    path: tmp,
                    source,
                })
            }
        }
    }
}

/// The folder holding `path` (`.` for a bare file name).
pub(crate) fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// True when something (a file, a folder, a dangling symlink) has this name.
pub(crate) fn exists(path: &Path) -> bool {
    fs::symlink_metadata(path).is_ok()
}

/// Create `dir` and its missing ancestors, fsyncing the folder above each created one.
pub fn create_dir_all_durable(dir: &Path) -> Result<(), DurableError> {
    if dir.is_dir() {
        return Ok(());
    }
    let mut missing = Vec::new();
    let mut d = dir;
    while !exists(d) {
        missing.push(d.to_path_buf());
        match d.parent() {
            Some(p) if !p.as_os_str().is_empty() => d = p,
            _ => break,
        }
    }
    fs::create_dir_all(dir).map_err(DurableError::io(Step::CreateFolder, dir))?;
    // Top-most first: each new folder's entry lives in its parent.
    for m in missing.iter().rev() {
        fsync_dir(&parent_dir(m))?;
    }
    Ok(())
}

/// fsync a folder, making the creation, renaming and removal of its entries durable.
pub fn fsync_dir(path: &Path) -> Result<(), DurableError> {
    let d = File::open(path).map_err(DurableError::io(Step::Open, path))?;
    d.sync_all()
        .map_err(DurableError::io(Step::SyncFolder, path))
}

/// The samples exactly as a reader of the files gets them back: what
/// [`read_recording`](super::dumper::read_recording) returns for the files
/// [`write_session_files`] writes from `samples`, bit for bit.
///
/// Timestamps go through [`written_timestamp`] (rounded to the microsecond); values are
/// unchanged (they are written so that they read back exactly). As the reader does, a sample
/// whose written timestamp equals the previous one is dropped (the first is kept).
///
/// Errors where the files could not be read back: a NaN or infinite value, or a written
/// timestamp smaller than the one before it. An empty slice gives an empty recording (the
/// reader would report the files as empty).
pub fn session_samples_as_written(samples: &[Sample]) -> Result<Recording, DurableError> {
    check_finite(samples)?;
    let t: Vec<f64> = samples
        .par_iter()
        .map(|s| written_timestamp(s.t_s))
        .collect();
    let mut rec = Recording::with_capacity(samples.len());
    as_read_back(&t, |i, t_s| rec.push(Sample { t_s, ..samples[i] }))?;
    Ok(rec)
}

/// What a reader keeps of written timestamps `t`, in order: `keep(i, t[i])` for each one,
/// except one equal to the one before it (dropped); a timestamp smaller than the one before
/// it is an error.
fn as_read_back(t: &[f64], mut keep: impl FnMut(usize, f64)) -> Result<(), DurableError> {
    let mut prev: Option<f64> = None;
    for (index, &t_s) in t.iter().enumerate() {
        match prev {
            Some(p) if t_s == p => continue,
            Some(p) if t_s < p => {
                return Err(DurableError::Unsorted {
                    index,
                    prev_s: p,
                    this_s: t_s,
                })
            }
            _ => {}
        }
        prev = Some(t_s);
        keep(index, t_s);
    }
    Ok(())
}

/// The magnetometer readings exactly as a reader of the file [`write_session_files_with_mag`]
/// writes gets them back (what [`read_triad_file`](super::dumper::read_triad_file) of it
/// returns), as [`session_samples_as_written`] does for the samples: timestamps rounded to the
/// microsecond, values unchanged, a reading whose written timestamp equals the one before it
/// dropped.
pub fn mag_as_written(mag: &MagRecording) -> Result<MagRecording, DurableError> {
    check_mag_finite(mag)?;
    let t: Vec<f64> = mag.t_s.iter().map(|t| written_timestamp(*t)).collect();
    let mut out = MagRecording::default();
    as_read_back(&t, |i, t_s| out.push(t_s, mag.mag_raw[i]))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_room_needed_is_what_the_files_take() {
        let dir = tempfile::tempdir().unwrap();
        let samples: Vec<Sample> = (0..10_000)
            .map(|i| Sample {
                t_s: i as f64 * 1e-3,
                acc_raw: Vector3::new(i as f64, -1.5e-3 * i as f64, 32768.0),
                gyr_raw: Vector3::new(0.1, 0.2, i as f64 / 7.0),
            })
            .collect();
        let (a, g) = (dir.path().join("a.txt"), dir.path().join("g.txt"));
        write_session_files(&a, &g, &samples, false).unwrap();
        let on_disk = fs::metadata(&a).unwrap().len() + fs::metadata(&g).unwrap().len();
        assert_eq!(session_file_bytes(&samples), on_disk);
    }
    use crate::io::dumper::read_recording;

    fn samples(n: usize) -> Vec<Sample> {
        (0..n)
            .map(|i| {
                let f = i as f64;
                Sample {
                    t_s: f * 0.001,
                    acc_raw: Vector3::new(f, -f, 16384.0),
                    gyr_raw: Vector3::new(0.5 * f, 1.0 / (f + 3.0), -0.0),
                }
            })
            .collect()
    }

    #[test]
    fn refuses_the_same_path_twice() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        let q = dir.path().join(".").join("a.txt");
        let e = write_session_files(&p, &q, &samples(3), true).unwrap_err();
        assert!(matches!(e, DurableError::SamePath { .. }), "{e}");
        assert!(!exists(&p));
    }

    #[test]
    fn nan_is_refused_before_anything_is_created() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = samples(10);
        s[7].gyr_raw.y = f64::NAN;
        let (a, g) = (dir.path().join("x/acc"), dir.path().join("x/gyr"));
        let e = write_session_files(&a, &g, &s, false).unwrap_err();
        assert!(matches!(e, DurableError::NotFinite { index: 7, .. }), "{e}");
        assert!(!exists(&dir.path().join("x")), "no folder created");
        assert!(matches!(
            session_samples_as_written(&s),
            Err(DurableError::NotFinite { index: 7, .. })
        ));
    }

    #[test]
    fn as_written_drops_what_the_reader_drops() {
        // 0.0000001 s and 0.0000004 s both round to 0.000000: the reader keeps the first.
        let mut s = samples(5);
        s[0].t_s = 1e-7;
        s[1].t_s = 4e-7;
        let rec = session_samples_as_written(&s).unwrap();
        assert_eq!(rec.len(), 4);
        assert_eq!(rec.t_s[0], 0.0);
        assert_eq!(rec.acc_raw[0], s[0].acc_raw);

        let dir = tempfile::tempdir().unwrap();
        let (a, g) = (dir.path().join("acc"), dir.path().join("gyr"));
        write_session_files(&a, &g, &s, false).unwrap();
        let (back, _) = read_recording(&a, &g).unwrap();
        assert_eq!(back, rec);

        s[3].t_s = 0.0015;
        assert!(matches!(
            session_samples_as_written(&s),
            Err(DurableError::Unsorted { index: 3, .. })
        ));
    }

    fn readings(n: usize) -> MagRecording {
        let mut m = MagRecording::default();
        for i in 0..n {
            let k = i as f64;
            m.push(0.04 * k + 1e-7, Vector3::new(k, -412.5, 1.0 / (k + 3.0)));
        }
        m
    }

    #[test]
    fn the_magnetometer_file_is_written_with_the_others_and_reads_back_as_written() {
        let dir = tempfile::tempdir().unwrap();
        let (a, g, m) = (
            dir.path().join("acc.txt"),
            dir.path().join("gyr.txt"),
            dir.path().join("sub/mag.txt"),
        );
        let s = samples(300);
        let mag = readings(40);
        let file = MagFile {
            path: &m,
            readings: &mag,
        };
        write_session_files_with_mag(&a, &g, &s, Some(file), false).unwrap();
        let back = crate::io::dumper::read_triad_file(&m).unwrap();
        let want = mag_as_written(&mag).unwrap();
        assert_eq!(
            (back.t_s.clone(), back.xyz.clone()),
            (want.t_s, want.mag_raw)
        );
        assert_eq!(mag_file_bytes(&mag), fs::metadata(&m).unwrap().len());
        let text = fs::read_to_string(&m).unwrap();
        assert!(
            text.starts_with("\t0.000000\t0e0\t-4.125e2\t3.33333333"),
            "{text}"
        );
        assert_eq!(text.lines().count(), 40);
        // Exists: refused before anything is written; the other two stay as they were.
        let e = write_session_files_with_mag(&a, &g, &s, Some(file), false).unwrap_err();
        assert!(matches!(e, DurableError::Exists { .. }), "{e}");
        fs::remove_file(&a).unwrap();
        fs::remove_file(&g).unwrap();
        let e = write_session_files_with_mag(&a, &g, &s, Some(file), false).unwrap_err();
        assert!(
            matches!(&e, DurableError::Exists { path } if *path == m),
            "{e}"
        );
        assert!(!a.exists() && !g.exists());
        // Recovery's mode: a magnetometer file already in place is kept.
        let kept =
            write_session_files_with(&a, &g, &s, Some(file), Existing::KeepIfIdentical).unwrap();
        assert_eq!(kept, [false, false, true]);
    }

    /// The magnetometer file's layout is the accelerometer's and the gyroscope's: tab, the
    /// time with 6 decimals, the three values in the shortest exact spelling, one reading a
    /// line (tests/golden/mag.txt, `UPDATE_GOLDEN=1` rewrites it).
    #[test]
    fn the_magnetometer_file_matches_the_golden_layout() {
        let dir = tempfile::tempdir().unwrap();
        let (a, g, m) = (
            dir.path().join("acc.txt"),
            dir.path().join("gyr.txt"),
            dir.path().join("mag.txt"),
        );
        // Raw counts of a WitMotion frame, mgauss, gauss, a time that needs rounding.
        let t = [0.0, 0.04, 0.079999, 1.5, 3600.0000004];
        let s: Vec<Sample> = t
            .iter()
            .map(|&t_s| Sample {
                t_s,
                acc_raw: Vector3::new(1.0, 2.0, 3.0),
                gyr_raw: Vector3::new(4.0, 5.0, 6.0),
            })
            .collect();
        let mut mag = MagRecording::default();
        for (&t_s, v) in t.iter().zip([
            [-1203.0, 845.0, 32767.0],
            [-32768.0, 0.0, -0.0],
            [412.5, -180.25, 1e3],
            [0.21875, -0.43359375, 0.1 + 0.2],
            [1e-300, 6.5535e4, 123456.789],
        ]) {
            mag.push(t_s, Vector3::from(v));
        }
        let file = MagFile {
            path: &m,
            readings: &mag,
        };
        write_session_files_with_mag(&a, &g, &s, Some(file), false).unwrap();
        let text = fs::read_to_string(&m).unwrap();
        crate::io::golden::assert_golden("mag.txt", &text);
        // The same timestamps as the samples the readings came with.
        let acc = fs::read_to_string(&a).unwrap();
        let stamp = |l: &str| l.split('\t').nth(1).map(str::to_owned);
        let mag_t: Vec<_> = text.lines().map(stamp).collect();
        let acc_t: Vec<_> = acc.lines().map(stamp).collect();
        assert_eq!(mag_t, acc_t);
    }

    #[test]
    fn no_readings_no_magnetometer_file_and_its_own_errors() {
        let dir = tempfile::tempdir().unwrap();
        let (a, g, m) = (
            dir.path().join("acc"),
            dir.path().join("gyr"),
            dir.path().join("mag"),
        );
        let s = samples(10);
        let empty = MagRecording::default();
        let none = MagFile {
            path: &m,
            readings: &empty,
        };
        write_session_files_with_mag(&a, &g, &s, Some(none), false).unwrap();
        assert!(!m.exists());
        let mag = readings(3);
        let same = MagFile {
            path: &g,
            readings: &mag,
        };
        let e = write_session_files_with_mag(&a, &g, &s, Some(same), true).unwrap_err();
        assert!(matches!(e, DurableError::MagSamePath { .. }), "{e}");
        let mut bad = readings(3);
        bad.mag_raw[1].y = f64::INFINITY;
        let file = MagFile {
            path: &m,
            readings: &bad,
        };
        let e = write_session_files_with_mag(&a, &g, &s, Some(file), true).unwrap_err();
        assert!(
            matches!(e, DurableError::MagNotFinite { index: 1, .. }),
            "{e}"
        );
        assert!(mag_as_written(&bad).is_err());
        assert!(!m.exists());
    }

    #[test]
    fn keep_if_identical_finishes_an_interrupted_write_and_refuses_anything_else() {
        let dir = tempfile::tempdir().unwrap();
        let (a, g) = (dir.path().join("acc"), dir.path().join("gyr"));
        let s = samples(100);
        // As if a crash came between the two moves: acc in place, gyr missing.
        write_session_files(&a, &dir.path().join("other"), &s, false).unwrap();
        let kept = write_session_files_with(&a, &g, &s, None, Existing::KeepIfIdentical).unwrap();
        assert_eq!(kept, [true, false, false]);
        let kept = write_session_files_with(&a, &g, &s, None, Existing::KeepIfIdentical).unwrap();
        assert_eq!(kept, [true, true, false]);

        let e = write_session_files_with(&a, &g, &s[..99], None, Existing::KeepIfIdentical);
        assert!(matches!(e, Err(DurableError::Exists { path }) if path == a));

        // A gyr file that differs: refused, and the acc file staged meanwhile is discarded.
        fs::remove_file(&a).unwrap();
        fs::write(&g, b"different\n").unwrap();
        let e = write_session_files_with(&a, &g, &s, None, Existing::KeepIfIdentical);
        assert!(matches!(e, Err(DurableError::Exists { path }) if path == g));
        let mut left: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        left.sort();
        assert_eq!(left, ["gyr", "other"]);
    }

    #[test]
    fn a_failure_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let (a, g) = (dir.path().join("acc"), dir.path().join("sub"));
        // The gyr target's folder is a file: its temporary file cannot be created.
        fs::write(&g, b"").unwrap();
        let e = write_session_files(&a, &g.join("gyr"), &samples(10), false).unwrap_err();
        assert!(e.to_string().contains("sub"), "{e}");
        assert!(!exists(&a), "acc must not stay without its gyr file");
        let left: Vec<_> = fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "only `sub` remains: {left:?}");
    }

    #[test]
    fn step_names_read_as_a_sentence() {
        let e = DurableError::Io {
            step: Step::SyncFolder,
            path: PathBuf::from("/data/run1"),
            source: io::Error::other("EIO"),
        };
        assert_eq!(e.to_string(), "syncing folder /data/run1");
    }
}
