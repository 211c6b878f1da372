//! [`JournalError`]: everything that can go wrong with a journal, for the reader, the writer and
//! the recovery alike. Every variant names the file (or the sample) it is about.

use std::io;
use std::path::{Path, PathBuf};

use super::record::MAX_PROVENANCE_BYTES;
use crate::io::durable::{DurableError, Step};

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

    /// [`recover`](super::recover) found no journal.
    #[error("no journal for {} (looked for {})", given.display(), looked_for.display())]
    NoJournal { given: PathBuf, looked_for: PathBuf },

    /// A sample the files could not hold; refused at `append` rather than at shutdown.
    #[error(
        "sample {index} (t = {t_s} s) has a NaN or infinite value, which the files cannot hold"
    )]
    NotFinite { index: u64, t_s: f64 },

    /// A magnetometer reading the files could not hold; refused at `append_mag`.
    #[error(
        "magnetometer reading {index} (t = {t_s} s) has a NaN or infinite value, which the \
         files cannot hold"
    )]
    MagNotFinite { index: u64, t_s: f64 },

    /// A magnetometer reading for a journal created without a magnetometer file: recovery
    /// would have nowhere to put it.
    #[error(
        "{}: the journal was created without a magnetometer file, so it cannot hold a \
         magnetometer reading",
        path.display()
    )]
    NoMagFile { path: PathBuf },

    /// The provenance text is unreasonably long.
    #[error("the provenance is {len} bytes; at most {MAX_PROVENANCE_BYTES} are allowed")]
    ProvenanceTooLong { len: usize },

    /// Writing the final files failed (the journal is kept).
    #[error(transparent)]
    Files(#[from] DurableError),
}

pub(super) fn io_err(step: Step, path: &Path) -> impl FnOnce(io::Error) -> JournalError + '_ {
    move |source| JournalError::Io {
        step,
        path: path.to_path_buf(),
        source,
    }
}
