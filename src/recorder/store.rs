//! The writes of a stop, behind [`Store`] so that [`saving`](super::saving) can be tested with
//! every error: the files where they were asked for (then the journal goes), the files in a
//! fallback folder, what the journal still holds. [`DiskStore`] is the real one.
//!
//! Also what those writes write: [`Recorded`], every sample and magnetometer reading the
//! recorder holds in memory, and [`SessionPaths`], where they go.
//!
//! Invariants: the journal is removed only once every file is durable; the magnetometer file
//! is written with the other two, in the same durable steps, and only when there are readings.

use std::path::{Path, PathBuf};

use crate::daemon::sessions::MAG_FILE;
use crate::io::durable::{self, DurableError, MagFile};
use crate::io::journal::JournalWriter;
use crate::sample::{MagRecording, Sample};

/// What the recorder holds in memory: every sample, and every magnetometer reading at the time
/// of the sample it came with (so `mag`'s times are some of `samples`' times).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recorded {
    pub samples: Vec<Sample>,
    pub mag: MagRecording,
}

impl Recorded {
    /// The magnetometer file to write beside the others: `None` without readings.
    fn mag_file<'a>(&'a self, path: &'a Path) -> Option<MagFile<'a>> {
        (!self.mag.is_empty()).then_some(MagFile {
            path,
            readings: &self.mag,
        })
    }
}

/// Where a recording goes: the accelerometer, gyroscope and magnetometer files (the last only
/// written when readings arrived).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SessionPaths {
    pub acc: PathBuf,
    pub gyr: PathBuf,
    pub mag: PathBuf,
}

impl SessionPaths {
    /// The accelerometer and gyroscope files, and the magnetometer's: `mag` as given, else
    /// [`MAG_FILE`] beside the accelerometer file (or, should the accelerometer or the gyroscope
    /// file have that name, `<acc file name>.mag.txt`).
    pub fn new(acc: PathBuf, gyr: PathBuf, mag: Option<PathBuf>) -> Self {
        let mag = mag.unwrap_or_else(|| {
            let dir = acc.parent().unwrap_or(Path::new(""));
            let beside = dir.join(MAG_FILE);
            if beside == acc || beside == gyr {
                let mut name = acc.file_name().unwrap_or_default().to_os_string();
                name.push(".mag.txt");
                dir.join(name)
            } else {
                beside
            }
        });
        Self { acc, gyr, mag }
    }
}

/// Where a fallback write put the files.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FallbackFiles {
    pub acc: PathBuf,
    pub gyr: PathBuf,
    /// `None` without magnetometer readings.
    pub mag: Option<PathBuf>,
}

/// What the journal would keep if the process ended now.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JournalHolds {
    pub path: PathBuf,
    pub samples: u64,
    pub mag_readings: u64,
}

/// The writes of a stop. [`DiskStore`] is the real one; tests inject failures.
pub trait Store: Send + 'static {
    /// Write the files at the place asked for; the journal goes once they are durable.
    fn write_intended(&mut self, rec: &Recorded) -> Result<(), DurableError>;
    /// Write them into the folder `dir` (made by the caller); returns where they went.
    fn write_fallback(&mut self, rec: &Recorded, dir: &Path)
        -> Result<FallbackFiles, DurableError>;
    /// The journal and what it would keep if the process ended now.
    fn journal_holds(&self) -> Option<JournalHolds>;
    /// After a fallback: remove the journal (every sample is in the fallback files); a note on
    /// what became of it when that failed.
    fn drop_journal(&mut self) -> Option<String>;
    /// The place asked for.
    fn intended(&self) -> SessionPaths;
}

/// The files on disk and the journal of the recording.
pub struct DiskStore {
    paths: SessionPaths,
    overwrite: bool,
    journal: Option<JournalWriter>,
    /// Catch the journal up before writing the files: only when it was working. A journal that
    /// failed (usually for lack of room) would take the room the files need, and the files are
    /// what the stop is for; it keeps what it holds meanwhile.
    catch_up: bool,
}

impl DiskStore {
    pub fn new(
        paths: SessionPaths,
        overwrite: bool,
        journal: Option<JournalWriter>,
        journal_working: bool,
    ) -> Self {
        Self {
            paths,
            overwrite,
            journal,
            catch_up: journal_working,
        }
    }
}

impl Store for DiskStore {
    fn write_intended(&mut self, rec: &Recorded) -> Result<(), DurableError> {
        if let Some(j) = self.journal.as_mut().filter(|_| self.catch_up) {
            // With every record in the journal a crash now loses nothing; if this fails, the
            // files still come first.
            if let Err(e) = j.catch_up(&rec.samples, &rec.mag, usize::MAX) {
                tracing::debug!("journal not caught up before writing the files: {e}");
                self.catch_up = false;
            }
            if j.stats().records != rec.samples.len() as u64 {
                tracing::debug!(
                    journal = %j.path().display(),
                    holds = j.stats().written_records,
                    samples = rec.samples.len(),
                    "writing the files while the journal is behind"
                );
            }
        }
        let p = &self.paths;
        durable::write_session_files_with_mag(
            &p.acc,
            &p.gyr,
            &rec.samples,
            rec.mag_file(&p.mag),
            self.overwrite,
        )?;
        if let Some(j) = self.journal.take() {
            let path = j.path().to_path_buf();
            // The files are durable: a journal that cannot be removed is only in the way.
            if let Err(e) = j.finish_and_remove() {
                tracing::warn!(
                    "the recording is written, but its journal {} could not be removed ({e}): \
                     delete it, or `imu-dumper recover` will refuse to touch the written files",
                    path.display()
                );
            }
        }
        Ok(())
    }

    fn write_fallback(
        &mut self,
        rec: &Recorded,
        dir: &Path,
    ) -> Result<FallbackFiles, DurableError> {
        let name = |p: &Path, default: &str| {
            dir.join(
                p.file_name()
                    .map_or_else(|| default.into(), |n| n.to_owned()),
            )
        };
        let p = &self.paths;
        let (acc, gyr, mag) = (
            name(&p.acc, "acc.txt"),
            name(&p.gyr, "gyr.txt"),
            name(&p.mag, "mag.txt"),
        );
        durable::write_session_files_with_mag(&acc, &gyr, &rec.samples, rec.mag_file(&mag), false)?;
        Ok(FallbackFiles {
            acc,
            gyr,
            mag: (!rec.mag.is_empty()).then_some(mag),
        })
    }

    fn journal_holds(&self) -> Option<JournalHolds> {
        self.journal.as_ref().map(|j| JournalHolds {
            path: j.path().to_path_buf(),
            samples: j.stats().written_records,
            mag_readings: j.stats().written_mag_records,
        })
    }

    fn drop_journal(&mut self) -> Option<String> {
        let j = self.journal.take()?;
        let path = j.path().to_path_buf();
        match j.finish_and_remove() {
            Ok(()) => None,
            Err(e) => Some(format!(
                "; the journal {} could not be removed ({e}): delete it, the fallback files hold \
                 every sample",
                path.display()
            )),
        }
    }

    fn intended(&self) -> SessionPaths {
        self.paths.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_magnetometer_file_defaults_to_mag_txt_beside_the_acc_file() {
        let p = |s: &str| PathBuf::from(s);
        let paths = SessionPaths::new(p("run/a.txt"), p("other/g.txt"), None);
        assert_eq!(paths.mag, p("run/mag.txt"));
        assert_eq!(SessionPaths::new(p("a"), p("g"), None).mag, p("mag.txt"));
        let given = SessionPaths::new(p("run/a.txt"), p("run/g.txt"), Some(p("/m/compass")));
        assert_eq!(given.mag, p("/m/compass"));
        // Never one of the other two.
        let taken = SessionPaths::new(p("run/mag.txt"), p("run/g.txt"), None);
        assert_eq!(taken.mag, p("run/mag.txt.mag.txt"));
        let taken = SessionPaths::new(p("run/a.txt"), p("run/mag.txt"), None);
        assert_eq!(taken.mag, p("run/a.txt.mag.txt"));
    }
}
