//! The crash journal on the reader thread's side of the pipeline: every sample and
//! magnetometer reading appended as it is recorded, synced at least once per second of sample
//! time, and what happens when the storage refuses.
//!
//! Invariants:
//! - A journal write that fails never stops the recording: crash protection is off (said once
//!   as [`Progress::JournalDown`], again every minute while it lasts) and the
//!   samples stay in the recorder's memory ([`Recorded`]).
//! - While it is off, nothing is appended as it comes; the journal is retried with back-off
//!   and catches up from memory in bounded steps (64 Ki samples), so the reader
//!   thread is never held up for long; once it holds everything,
//!   [`Progress::JournalRestored`] says so.
//! - The journal holds exactly a prefix of what is in memory (the writer forgets what did not
//!   reach the file), so a catch-up never writes a record twice.

use std::time::{Duration, Instant};

use nalgebra::Vector3;
use tokio::sync::mpsc;

use crate::io::journal::{JournalError, JournalWriter};
use crate::recorder::progress::Progress;
use crate::recorder::store::Recorded;
use crate::sample::Sample;

/// First wait before the journal is tried again after a failed write.
const JOURNAL_RETRY_FIRST: Duration = Duration::from_secs(1);
/// Longest wait between two tries of the journal.
const JOURNAL_RETRY_MAX: Duration = Duration::from_secs(10);
/// A journal that stays down is reported again after this long.
const JOURNAL_WARN_EVERY: Duration = Duration::from_secs(60);
/// Records a catch-up writes while holding the pipeline (4 MB): the reader thread waits for the
/// lock meanwhile, so it must stay short; at 16 MB/s of storage, about a quarter second.
const CATCH_UP_PER_TRY: usize = 65_536;

/// `e` and its sources, `: `-separated, as `{:#}` prints an anyhow chain.
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s.push_str(": ");
        s.push_str(&c.to_string());
        cause = c.source();
    }
    s
}

/// The innermost source of `e`: usually the operating system's reason.
fn root_cause(e: &dyn std::error::Error) -> String {
    let mut last: &dyn std::error::Error = e;
    while let Some(c) = last.source() {
        last = c;
    }
    last.to_string()
}

/// A journal that failed: since when, why, and when to try again.
struct JournalDown {
    since: Instant,
    error: String,
    next_try: Instant,
    delay: Duration,
    warned: Instant,
}

/// The journal of a recording and whether it works; see the module doc.
pub(super) struct Journaling {
    journal: Option<JournalWriter>,
    /// Set while the journal cannot be written; records are then appended only by catch-ups.
    down: Option<JournalDown>,
}

impl Journaling {
    pub(super) fn new(journal: JournalWriter) -> Self {
        Self {
            journal: Some(journal),
            down: None,
        }
    }

    /// Append a sample just recorded (the last one of `rec`), with its magnetometer reading
    /// when it carried one, and sync when a second of sample time has passed. Does nothing
    /// while the journal is down: the catch-up appends from `rec` then.
    pub(super) fn append(
        &mut self,
        s: &Sample,
        mag: Option<&Vector3<f64>>,
        rec: &Recorded,
        tx: &mpsc::UnboundedSender<Progress>,
    ) {
        if self.down.is_some() {
            return;
        }
        let Some(j) = self.journal.as_mut() else {
            return;
        };
        let r = (|| {
            j.append(s)?;
            if let Some(m) = mag {
                j.append_mag(s.t_s, m)?;
            }
            j.sync_if_due(s.t_s).map(|_| ())
        })();
        if let Err(e) = r {
            self.failed(e, rec, tx);
        }
    }

    /// Sample time does not advance without samples: sync what is buffered when the stream
    /// stalls or the device goes away, so a crash then loses nothing.
    pub(super) fn sync(&mut self, rec: &Recorded, tx: &mpsc::UnboundedSender<Progress>) {
        if self.down.is_none() {
            if let Some(Err(e)) = self.journal.as_mut().map(JournalWriter::sync_now) {
                self.failed(e, rec, tx);
            }
        }
    }

    /// A journal write failed: keep the writer (it forgets what did not reach the file), go on
    /// in memory, and say so now and every [`JOURNAL_WARN_EVERY`] while it lasts.
    fn failed(&mut self, e: JournalError, rec: &Recorded, tx: &mpsc::UnboundedSender<Progress>) {
        let now = Instant::now();
        let held = self.journal.as_mut().map_or(0, |j| {
            j.drop_unwritten();
            j.stats().written_records
        });
        let error = error_chain(&e);
        let reason = root_cause(&e);
        match self.down.as_mut() {
            None => {
                tracing::warn!(
                    "journal: {error}: crash protection is off until it can be written again \
                     (retrying); every sample is kept in memory and written at the stop"
                );
                let _ = tx.send(Progress::JournalDown {
                    reason,
                    detail: error.clone(),
                });
                self.down = Some(JournalDown {
                    since: now,
                    error,
                    next_try: now + JOURNAL_RETRY_FIRST,
                    delay: JOURNAL_RETRY_FIRST,
                    warned: now,
                });
            }
            Some(d) => {
                d.delay = (d.delay * 2).min(JOURNAL_RETRY_MAX);
                d.next_try = now + d.delay;
                d.error = error;
                if now.duration_since(d.warned) >= JOURNAL_WARN_EVERY {
                    d.warned = now;
                    let behind = (rec.samples.len() as u64).saturating_sub(held);
                    tracing::warn!(
                        "journal still failing after {:.0} s ({}): crash protection is off; \
                         {behind} samples are only in memory",
                        now.duration_since(d.since).as_secs_f64(),
                        d.error
                    );
                    let _ = tx.send(Progress::JournalDown {
                        reason,
                        detail: d.error.clone(),
                    });
                }
            }
        }
    }

    /// Whether a retry of the failed journal is due (and, if so, none is due again until this
    /// one ran).
    pub(super) fn retry_due(&mut self) -> bool {
        match self.down.as_mut() {
            Some(d) if Instant::now() >= d.next_try => {
                d.next_try = Instant::now() + Duration::from_secs(3600);
                true
            }
            _ => false,
        }
    }

    /// One bounded step of catching the journal up from what is in memory.
    pub(super) fn retry(&mut self, rec: &Recorded, tx: &mpsc::UnboundedSender<Progress>) {
        let Some(j) = self.journal.as_mut() else {
            return;
        };
        let before = j.stats().written_records;
        match j.catch_up(&rec.samples, &rec.mag, CATCH_UP_PER_TRY) {
            Ok(true) => {
                let caught_up = j.stats().written_records.saturating_sub(before);
                if let Some(d) = self.down.take() {
                    tracing::info!(
                        "journal: written again after {:.0} s; it holds every sample, crash \
                         protection is back",
                        d.since.elapsed().as_secs_f64()
                    );
                }
                let _ = tx.send(Progress::JournalRestored { caught_up });
            }
            // More to write: the next tick goes on.
            Ok(false) => {
                if let Some(d) = self.down.as_mut() {
                    d.next_try = Instant::now();
                }
            }
            Err(e) => self.failed(e, rec, tx),
        }
    }

    /// The writer for the stop, and whether it was working (a journal that failed is not
    /// caught up before the files: it would take the room they need).
    pub(super) fn take(&mut self) -> (Option<JournalWriter>, bool) {
        (self.journal.take(), self.down.is_none())
    }
}
