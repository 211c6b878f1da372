//! Saving the recording at the stop, when the storage may be failing: retry the place asked for,
//! then a fallback folder, and never give up samples while the process lives.
//!
//! # The rule
//!
//! 1. Write the files where they were asked for (acc, gyr, and mag when readings arrived;
//!    [`Store::write_intended`]: the journal is caught up first, best effort, then the files
//!    are written durably and the journal removed).
//! 2. On a storage fault (a full disk, a quota, a read-only or failing file system, a lost
//!    permission, a removed folder) keep every sample in memory, say what is wrong, where and how
//!    much room the files need ([`crate::io::space::explain`]), and try again with back-off
//!    (0.5 s doubling, at most [`MAX_BACKOFF`]) for up to [`SavePolicy::retry_timeout`]: disks
//!    usually get freed. A success ends the session as a clean stop does.
//! 3. A further stop request while waiting, or the timeout running out, writes the recording into
//!    a new folder under [`SavePolicy::fallback_dir`] ([`SaveError::Fallback`], exit code 73).
//! 4. If even that fails, [`SaveError::Lost`] (exit code 74) says how many samples (and
//!    magnetometer readings) are lost and how many the journal still holds for
//!    `imu-dumper recover`.
//!
//! Problems that no retry can fix (a target that exists, the same path twice, a value the files
//! cannot hold) fail at once ([`SaveError::Refused`]).
//!
//! The writes sit behind [`Store`] ([`super::store`]) so that tests inject every error kind; the
//! waiting runs on the async side (sleeps, the stop request), the writes on blocking threads.
//! The magnetometer file is one of the files throughout: written with the others, counted in
//! the room needed, named where the recording went, counted in what was lost.

use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

// The runtime's clock, so that tests can let minutes of retries pass at once.
use tokio::time::Instant;

use crate::daemon::sessions;
use crate::io::durable::{self, DurableError};
use crate::io::space;
use crate::recorder::store::{FallbackFiles, Recorded, Store};
use crate::shutdown::Shutdown;

/// Longest wait between two tries.
pub const MAX_BACKOFF: Duration = Duration::from_secs(5);
/// First wait after a failed try.
const FIRST_BACKOFF: Duration = Duration::from_millis(500);
/// A failure that keeps its wording is logged again after this long (the status line and
/// `STATUS=` get every try).
const LOG_AGAIN_AFTER: Duration = Duration::from_secs(60);

/// How the stop saves the recording when the storage fails.
#[derive(Debug, Clone, PartialEq)]
pub struct SavePolicy {
    /// Keep retrying the place asked for this long.
    pub retry_timeout: Duration,
    /// Where the recording goes when that place cannot be written in time, or a second stop
    /// request comes while waiting (a new folder per session is made in it).
    pub fallback_dir: PathBuf,
}

/// Why a save is waiting: what the person sees while the stop retries.
#[derive(Debug, Clone, PartialEq)]
pub struct WriteTrouble {
    /// What is wrong and where, e.g. "no space left on the file system of /data: the files need
    /// 39.6 MB, 1.2 MB is free there; free some space there".
    pub problem: String,
    /// The next try comes after this.
    pub retry_in: Duration,
    /// Then the fallback folder is used.
    pub fallback_in: Duration,
    /// Where that is.
    pub fallback_dir: PathBuf,
}

impl std::fmt::Display for WriteTrouble {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "cannot write the recording: {}. Every sample is kept in memory; retrying in {:.1} s, \
             for {:.0} s more, then into {} (a second Ctrl-C writes it there now)",
            self.problem,
            self.retry_in.as_secs_f64(),
            self.fallback_in.as_secs_f64(),
            self.fallback_dir.display()
        )
    }
}

/// Why the fallback was used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FallbackReason {
    /// [`SavePolicy::retry_timeout`] ran out.
    Timeout,
    /// A further stop request came while waiting.
    StopRequest,
}

impl std::fmt::Display for FallbackReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FallbackReason::Timeout => "the retries ran out",
            FallbackReason::StopRequest => "a second stop request came while retrying",
        })
    }
}

/// The recording is not (all) where it was asked to go.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// Every sample is in the fallback folder instead.
    #[error(
        "all {samples} samples were written to {} and {}{} instead of {} and {} ({reason}; \
         {problem}); calibrate them with `imu-dumper calibrate --acc-file {} --gyr-file {}`\
         {journal_note}",
        acc.display(), gyr.display(), mag_note(mag.as_deref(), *mag_readings),
        intended_acc.display(), intended_gyr.display(), acc.display(), gyr.display()
    )]
    Fallback {
        samples: usize,
        acc: PathBuf,
        gyr: PathBuf,
        /// The magnetometer file, when readings arrived.
        mag: Option<PathBuf>,
        mag_readings: usize,
        intended_acc: PathBuf,
        intended_gyr: PathBuf,
        reason: FallbackReason,
        /// The last problem at the intended place.
        problem: String,
        /// Empty, or what became of the journal (e.g. it could not be removed).
        journal_note: String,
    },
    /// Neither the intended place nor the fallback could be written: samples are lost.
    #[error(
        "{lost} of {samples} samples{} are lost: they could not be written to {} ({problem}) \
         nor into the fallback {} ({fallback_problem}); {kept}",
        lost_mag_note(*mag_lost, *mag_readings), intended_acc.display(), fallback_dir.display()
    )]
    Lost {
        samples: usize,
        lost: usize,
        mag_readings: usize,
        mag_lost: usize,
        intended_acc: PathBuf,
        problem: String,
        fallback_dir: PathBuf,
        fallback_problem: String,
        /// Where the rest is, e.g. "the journal X holds the first N: imu-dumper recover ...".
        kept: String,
    },
    /// A problem no retry can fix (the target exists, a value the files cannot hold, ...).
    #[error(transparent)]
    Refused(DurableError),
    /// The thread that writes failed (a bug); the journal, if any, still holds what reached it.
    #[error(
        "the writing task failed ({0}); `imu-dumper recover` turns the journal into the files"
    )]
    Task(String),
}

/// ` and 12 magnetometer readings to M` (empty without readings).
fn mag_note(mag: Option<&Path>, readings: usize) -> String {
    match mag {
        Some(m) if readings > 0 => {
            format!(" (and {readings} magnetometer readings to {})", m.display())
        }
        _ => String::new(),
    }
}

/// ` (and 3 of 12 magnetometer readings)` (empty without readings).
fn lost_mag_note(lost: usize, readings: usize) -> String {
    if readings == 0 {
        String::new()
    } else {
        format!(" (and {lost} of {readings} magnetometer readings)")
    }
}

/// A failed write as the person reads it; `None` for problems no retry can fix.
fn problem_of(e: &DurableError, needed: Option<u64>) -> Option<String> {
    match e {
        DurableError::Io { path, source, .. } => Some(space::explain(
            source,
            path,
            needed,
            space::free_bytes(path),
        )),
        _ => None,
    }
}

/// Save `rec` through `store` by [the rule](self). `stop_requests` is the number of stop
/// requests already made when the stop began: one more while waiting means "write it to the
/// fallback now". `on_trouble` sees every failed try (the status line, `STATUS=`).
///
/// Returns the recording (for the calibration) when it is where it was asked to go.
pub async fn save<S: Store>(
    store: S,
    rec: Recorded,
    policy: &SavePolicy,
    shutdown: &Shutdown,
    stop_requests: u32,
    mut on_trouble: impl FnMut(&WriteTrouble),
) -> Result<Recorded, SaveError> {
    let start = Instant::now();
    let mut backoff = FIRST_BACKOFF;
    let mut needed: Option<u64> = None;
    let mut logged: Option<(String, Instant)> = None;
    let mut store = store;
    let mut rec = rec;
    let (problem, reason) = loop {
        let need = needed;
        let (s, v, res) = blocking(store, rec, move |store, rec| {
            let r = store.write_intended(rec);
            // How much room the files need, once, for the messages that follow.
            let n = match (&r, need) {
                (Err(DurableError::Io { .. }), None) => Some(
                    durable::session_file_bytes(&rec.samples) + durable::mag_file_bytes(&rec.mag),
                ),
                _ => need,
            };
            (r, n)
        })
        .await?;
        store = s;
        rec = v;
        let (res, n) = res;
        needed = n;
        let err = match res {
            Ok(()) => {
                if logged.is_some() {
                    tracing::info!(
                        "the recording is written after all ({:.0} s after the first failure)",
                        start.elapsed().as_secs_f64()
                    );
                }
                return Ok(rec);
            }
            Err(e) => e,
        };
        let Some(problem) = problem_of(&err, needed) else {
            return Err(SaveError::Refused(err));
        };
        let left = policy.retry_timeout.saturating_sub(start.elapsed());
        if left.is_zero() {
            break (problem, FallbackReason::Timeout);
        }
        let wait = backoff.min(left);
        let trouble = WriteTrouble {
            problem: problem.clone(),
            retry_in: wait,
            fallback_in: left,
            fallback_dir: policy.fallback_dir.clone(),
        };
        let again = logged
            .as_ref()
            .is_none_or(|(p, at)| *p != problem || at.elapsed() >= LOG_AGAIN_AFTER);
        if again {
            tracing::error!("{trouble}");
            logged = Some((problem.clone(), Instant::now()));
        }
        on_trouble(&trouble);
        tokio::select! {
            _ = tokio::time::sleep(wait) => {}
            _ = shutdown.requested(stop_requests.saturating_add(1)) => {
                break (problem, FallbackReason::StopRequest);
            }
        }
        backoff = (backoff * 2).min(MAX_BACKOFF);
    };
    fallback(store, rec, policy, problem, reason).await
}

/// Write everything into a new folder under the fallback; report where every sample went.
async fn fallback<S: Store>(
    store: S,
    rec: Recorded,
    policy: &SavePolicy,
    problem: String,
    reason: FallbackReason,
) -> Result<Recorded, SaveError> {
    let root = policy.fallback_dir.clone();
    let unix_s = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_secs()).unwrap_or(i64::MAX));
    tracing::warn!(
        "{reason}: writing the recording into the fallback folder {}",
        root.display()
    );
    let (store, rec, res) = blocking(store, rec, move |store, rec| {
        let written =
            sessions::create_session(&root, unix_s).and_then(|dir| store.write_fallback(rec, &dir));
        let note = written.is_ok().then(|| store.drop_journal()).flatten();
        (written, note)
    })
    .await?;
    let intended = store.intended();
    let (intended_acc, intended_gyr) = (intended.acc, intended.gyr);
    let mag_readings = rec.mag.len();
    match res {
        (Ok(FallbackFiles { acc, gyr, mag }), note) => Err(SaveError::Fallback {
            samples: rec.samples.len(),
            acc,
            gyr,
            mag,
            mag_readings,
            intended_acc,
            intended_gyr,
            reason,
            problem,
            journal_note: note.unwrap_or_default(),
        }),
        (Err(e), _) => {
            let fallback_problem = problem_of(&e, None).unwrap_or_else(|| e.to_string());
            let held = store.journal_holds();
            let count = |n: u64, of: usize| usize::try_from(n).unwrap_or(usize::MAX).min(of);
            let n = rec.samples.len();
            let in_journal = held.as_ref().map_or(0, |h| count(h.samples, n));
            let mag_in_journal = held
                .as_ref()
                .map_or(0, |h| count(h.mag_readings, mag_readings));
            let kept = match held {
                Some(h) if in_journal > 0 => format!(
                    "the journal {} holds the first {in_journal}{}: `imu-dumper recover --acc-file \
                     {}` writes them once the storage works",
                    h.path.display(),
                    if mag_readings > 0 {
                        format!(" (and {mag_in_journal} magnetometer readings)")
                    } else {
                        String::new()
                    },
                    intended_acc.display()
                ),
                _ => "no journal holds any of them".to_string(),
            };
            let lost = n - in_journal;
            Err(SaveError::Lost {
                samples: n,
                lost,
                mag_readings,
                mag_lost: mag_readings - mag_in_journal,
                intended_acc,
                problem,
                fallback_dir: policy.fallback_dir.clone(),
                fallback_problem,
                kept,
            })
        }
    }
}

/// Run `f` on a blocking thread with the store and the recording, and hand both back.
async fn blocking<S: Store, T: Send + 'static>(
    mut store: S,
    rec: Recorded,
    f: impl FnOnce(&mut S, &Recorded) -> T + Send + 'static,
) -> Result<(S, Recorded, T), SaveError> {
    tokio::task::spawn_blocking(move || {
        let out = f(&mut store, &rec);
        (store, rec, out)
    })
    .await
    .map_err(|e| SaveError::Task(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::store::{JournalHolds, SessionPaths};
    use crate::sample::{MagRecording, Sample};
    use nalgebra::Vector3;
    use std::collections::VecDeque;
    use std::io;
    use std::sync::{Arc, Mutex};

    /// A store whose intended writes fail as scripted, then succeed.
    struct Scripted {
        intended: VecDeque<DurableError>,
        fallback_fails: bool,
        journal: Option<JournalHolds>,
        log: Arc<Mutex<Vec<String>>>,
    }

    impl Scripted {
        fn new(errors: Vec<DurableError>) -> (Self, Arc<Mutex<Vec<String>>>) {
            let log = Arc::new(Mutex::new(Vec::new()));
            let s = Self {
                intended: errors.into(),
                fallback_fails: false,
                journal: Some(JournalHolds {
                    path: PathBuf::from("/data/acc.txt.journal"),
                    samples: 2,
                    mag_readings: 1,
                }),
                log: Arc::clone(&log),
            };
            (s, log)
        }
    }

    impl Store for Scripted {
        fn write_intended(&mut self, rec: &Recorded) -> Result<(), DurableError> {
            self.log.lock().unwrap().push(format!(
                "intended {} {}",
                rec.samples.len(),
                rec.mag.len()
            ));
            match self.intended.pop_front() {
                Some(e) => Err(e),
                None => Ok(()),
            }
        }
        fn write_fallback(
            &mut self,
            rec: &Recorded,
            dir: &Path,
        ) -> Result<FallbackFiles, DurableError> {
            self.log.lock().unwrap().push(format!(
                "fallback {} {}",
                rec.samples.len(),
                rec.mag.len()
            ));
            if self.fallback_fails {
                return Err(io_error(5, dir));
            }
            Ok(FallbackFiles {
                acc: dir.join("acc.txt"),
                gyr: dir.join("gyr.txt"),
                mag: (!rec.mag.is_empty()).then(|| dir.join("mag.txt")),
            })
        }
        fn journal_holds(&self) -> Option<JournalHolds> {
            self.journal.clone()
        }
        fn drop_journal(&mut self) -> Option<String> {
            self.log.lock().unwrap().push("drop journal".into());
            self.journal = None;
            None
        }
        fn intended(&self) -> SessionPaths {
            SessionPaths {
                acc: PathBuf::from("/data/acc.txt"),
                gyr: PathBuf::from("/data/gyr.txt"),
                mag: PathBuf::from("/data/mag.txt"),
            }
        }
    }

    fn io_error(code: i32, path: &Path) -> DurableError {
        DurableError::Io {
            step: durable::Step::Write,
            path: path.join("acc.txt"),
            source: io::Error::from_raw_os_error(code),
        }
    }

    /// `n` samples, and a magnetometer reading with every other one.
    fn samples(n: usize) -> Recorded {
        let samples: Vec<Sample> = (0..n)
            .map(|i| Sample {
                t_s: i as f64 * 0.01,
                acc_raw: Vector3::new(1.0, 2.0, 3.0),
                gyr_raw: Vector3::new(4.0, 5.0, 6.0),
            })
            .collect();
        let mut mag = MagRecording::default();
        for s in samples.iter().step_by(2) {
            mag.push(s.t_s, Vector3::new(7.0, 8.0, 9.0));
        }
        Recorded { samples, mag }
    }

    fn policy(timeout_s: u64, fallback: &Path) -> SavePolicy {
        SavePolicy {
            retry_timeout: Duration::from_secs(timeout_s),
            fallback_dir: fallback.to_path_buf(),
        }
    }

    /// Run `save` on paused time; returns its result, every trouble seen, and the time spent.
    async fn run(
        store: Scripted,
        policy: &SavePolicy,
        shutdown: &Shutdown,
        stop_on_first_trouble: bool,
    ) -> (Result<Recorded, SaveError>, Vec<WriteTrouble>, Duration) {
        let start = Instant::now();
        let mut seen = Vec::new();
        let s = shutdown.clone();
        let r = save(store, samples(5), policy, shutdown, 1, |t| {
            seen.push(t.clone());
            if stop_on_first_trouble {
                s.trigger();
            }
        })
        .await;
        (r, seen, start.elapsed())
    }

    #[tokio::test(start_paused = true)]
    async fn a_fault_that_clears_ends_as_a_clean_stop_after_backing_off() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (store, log) = Scripted::new(vec![io_error(28, d), io_error(28, d), io_error(5, d)]);
        let shutdown = Shutdown::new();
        shutdown.trigger();
        let (r, seen, _) = run(store, &policy(600, d), &shutdown, false).await;
        let rec = r.expect("written");
        assert_eq!((rec.samples.len(), rec.mag.len()), (5, 3));
        let waits: Vec<f64> = seen.iter().map(|t| t.retry_in.as_secs_f64()).collect();
        assert_eq!(waits, [0.5, 1.0, 2.0]);
        assert!(
            seen[0].problem.starts_with("no space left"),
            "{}",
            seen[0].problem
        );
        assert!(
            seen[2].problem.contains("storage device is failing"),
            "{}",
            seen[2].problem
        );
        // The room the files need is named (five short lines, a few hundred bytes).
        assert!(
            seen[0].problem.contains("the files need "),
            "{}",
            seen[0].problem
        );
        assert_eq!(
            log.lock().unwrap().len(),
            4,
            "three failures, then the write"
        );
    }

    #[tokio::test(start_paused = true)]
    async fn every_storage_fault_is_retried_with_its_own_words() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for (code, words) in [
            (28, "no space left"),
            (122, "disk quota exceeded"),
            (30, "read-only file system"),
            (5, "I/O error"),
            (13, "no permission to write"),
            (2, "is gone"),
        ] {
            let (store, _) = Scripted::new(vec![io_error(code, d)]);
            let shutdown = Shutdown::new();
            let (r, seen, _) = run(store, &policy(600, d), &shutdown, false).await;
            assert!(r.is_ok(), "errno {code}");
            assert_eq!(seen.len(), 1, "errno {code}");
            assert!(
                seen[0].problem.contains(words),
                "errno {code}: {}",
                seen[0].problem
            );
        }
    }

    #[tokio::test(start_paused = true)]
    async fn a_fault_that_lasts_goes_to_the_fallback_when_the_retries_run_out() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (store, log) = Scripted::new((0..1000).map(|_| io_error(30, d)).collect());
        let shutdown = Shutdown::new();
        let (r, seen, took) = run(store, &policy(20, d), &shutdown, false).await;
        let Err(SaveError::Fallback {
            samples,
            reason,
            acc,
            ..
        }) = r
        else {
            panic!("expected the fallback: {r:?}");
        };
        assert_eq!((samples, reason), (5, FallbackReason::Timeout));
        assert!(acc.starts_with(d), "{}", acc.display());
        assert!(
            took >= Duration::from_secs(20) && took < Duration::from_secs(26),
            "{took:?}"
        );
        // Back-off doubles from 0.5 s and never waits more than 5 s.
        assert!(seen.iter().all(|t| t.retry_in <= MAX_BACKOFF));
        assert_eq!(
            seen[..4]
                .iter()
                .map(|t| t.retry_in.as_millis())
                .collect::<Vec<_>>(),
            [500, 1000, 2000, 4000]
        );
        let log = log.lock().unwrap();
        assert_eq!(log.last().map(String::as_str), Some("drop journal"));
        assert!(log.contains(&"fallback 5 3".to_string()));
    }

    #[tokio::test(start_paused = true)]
    async fn a_second_stop_request_writes_to_the_fallback_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (store, _) = Scripted::new((0..1000).map(|_| io_error(28, d)).collect());
        let shutdown = Shutdown::new();
        shutdown.trigger();
        let (r, seen, took) = run(store, &policy(600, d), &shutdown, true).await;
        assert!(
            matches!(
                r,
                Err(SaveError::Fallback {
                    reason: FallbackReason::StopRequest,
                    ..
                })
            ),
            "{r:?}"
        );
        assert_eq!(seen.len(), 1);
        assert!(took < Duration::from_secs(1), "{took:?}");
        let msg = r.unwrap_err().to_string();
        assert!(msg.starts_with("all 5 samples were written to "), "{msg}");
        assert!(
            msg.contains("/gyr.txt (and 3 magnetometer readings to ") && msg.contains("/mag.txt)"),
            "{msg}"
        );
        assert!(msg.contains("imu-dumper calibrate --acc-file "), "{msg}");
    }

    #[tokio::test(start_paused = true)]
    async fn when_nothing_can_be_written_the_message_counts_the_lost_samples() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let (mut store, _) = Scripted::new((0..1000).map(|_| io_error(28, d)).collect());
        store.fallback_fails = true;
        let shutdown = Shutdown::new();
        let (r, _, _) = run(store, &policy(3, d), &shutdown, false).await;
        let Err(e @ SaveError::Lost { lost, samples, .. }) = r else {
            panic!("expected lost samples: {r:?}");
        };
        // The journal holds the first two of five, and one of three readings.
        assert_eq!((lost, samples), (3, 5));
        let msg = e.to_string();
        assert!(
            msg.starts_with("3 of 5 samples (and 2 of 3 magnetometer readings) are lost"),
            "{msg}"
        );
        assert!(
            msg.contains(
                "holds the first 2 (and 1 magnetometer readings): `imu-dumper recover --acc-file \
                 /data/acc.txt`"
            ),
            "{msg}"
        );
    }

    #[tokio::test(start_paused = true)]
    async fn problems_no_retry_can_fix_fail_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let exists = DurableError::Exists {
            path: dir.path().join("acc.txt"),
        };
        let (store, log) = Scripted::new(vec![exists]);
        let shutdown = Shutdown::new();
        let (r, seen, _) = run(store, &policy(600, dir.path()), &shutdown, false).await;
        assert!(
            matches!(r, Err(SaveError::Refused(DurableError::Exists { .. }))),
            "{r:?}"
        );
        assert!(seen.is_empty());
        assert_eq!(log.lock().unwrap().len(), 1);
    }
}
