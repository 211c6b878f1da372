//! The live calibration of a session while it is recorded: after each captured pose, the
//! recording so far is calibrated on a worker thread of its own, and the figures
//! ([`calib::live`](crate::calib::live)) come back to the progress side.
//!
//! Invariants:
//! - Nothing here is on the sample path: the reader thread and the journal never wait for it.
//!   The progress side appends its copies of the samples to a shared [`Recording`] under a lock
//!   held only for the append; the worker holds the same lock only while it copies the prefix
//!   it was asked for, so the copy, not the solve, is all the two ever contend on.
//! - One request is pending at most: a newer one replaces it (the newer recording holds the
//!   older one), so a slow solve never builds a queue.
//! - The solve runs on its own thread, never on the async runtime, with a cancel flag that
//!   dropping the [`LiveCalibrator`] sets; the drop then joins the thread (a cancelled solve
//!   stops within a phase of the engine, milliseconds).
//! - The options are those of the final calibration; only its refusals for too few poses or
//!   poor coverage are lifted ([`calib::live::assess`](crate::calib::live::assess)).

use std::io;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::calib::live::{self, LiveFigures, MagFigures};
use crate::calib::CalibOptions;
use crate::io::dumper::written_timestamp;
use crate::sample::{MagRecording, Recording, Sample};

/// The figures of the recording up to a pose.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveResult {
    /// Poses captured (the initial still period not counted) when it was asked for.
    pub poses: usize,
    /// Samples it used (the recording's first `samples`).
    pub samples: usize,
    pub figures: LiveFigures,
    /// The magnetometer's, when readings arrived.
    pub mag: Option<MagFigures>,
    /// How long the calibration took.
    pub took: Duration,
}

struct Request {
    poses: usize,
    samples: usize,
}

#[derive(Default)]
struct Slot {
    pending: Option<Request>,
    closed: bool,
}

struct Shared {
    slot: Mutex<Slot>,
    wake: Condvar,
    recording: Mutex<Recording>,
    mag: Mutex<MagRecording>,
}

/// A worker that calibrates the recording so far on request.
pub struct LiveCalibrator {
    shared: Arc<Shared>,
    results: mpsc::Receiver<LiveResult>,
    cancel: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LiveCalibrator {
    /// Start the worker; `opts` are the final calibration's (its own cancel flag is replaced by
    /// the worker's).
    pub fn start(mut opts: CalibOptions) -> io::Result<Self> {
        let shared = Arc::new(Shared {
            slot: Mutex::new(Slot::default()),
            wake: Condvar::new(),
            recording: Mutex::new(Recording::default()),
            mag: Mutex::new(MagRecording::default()),
        });
        let cancel = Arc::new(AtomicBool::new(false));
        opts.cancel = Some(Arc::clone(&cancel));
        let (tx, results) = mpsc::channel();
        let worker = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("live-calibration".into())
            .spawn(move || work(&worker, &opts, &tx))?;
        Ok(Self {
            shared,
            results,
            cancel,
            thread: Some(thread),
        })
    }

    /// Append samples (the progress side's copies, in order).
    pub fn extend(&self, batch: &[Sample]) {
        let mut rec = lock(&self.shared.recording);
        for s in batch {
            // The times exactly as the files will hold them, a repeat of the last one left out
            // (`io::durable::session_samples_as_written`): the live figures of a prefix are
            // then the final calibration's for the same samples, digit for digit.
            let t_s = written_timestamp(s.t_s);
            if rec.t_s.last().is_some_and(|&p| t_s <= p) {
                continue;
            }
            rec.push(Sample { t_s, ..*s });
        }
    }

    /// Append magnetometer readings (their samples' times, in order; before those samples).
    pub fn extend_mag(&self, readings: &MagRecording) {
        let mut mag = lock(&self.shared.mag);
        for (&t, m) in readings.t_s.iter().zip(&readings.mag_raw) {
            // As the magnetometer file will hold them (`io::durable`'s read-back).
            let t_s = written_timestamp(t);
            if mag.t_s.last().is_some_and(|&p| t_s <= p) {
                continue;
            }
            mag.push(t_s, *m);
        }
    }

    /// Samples appended so far.
    pub fn len(&self) -> usize {
        lock(&self.shared.recording).len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Calibrate everything appended so far, labelled with `poses`; replaces a request that is
    /// still waiting.
    pub fn request(&self, poses: usize) {
        let samples = self.len();
        let mut slot = lock(&self.shared.slot);
        slot.pending = Some(Request { poses, samples });
        self.shared.wake.notify_one();
    }

    /// The newest result that arrived since the last call, if any.
    pub fn try_take(&self) -> Option<LiveResult> {
        self.results.try_iter().last()
    }

    /// Wait up to `timeout` for the next result (tests and the end of a replay).
    pub fn wait(&self, timeout: Duration) -> Option<LiveResult> {
        self.results.recv_timeout(timeout).ok()
    }
}

impl Drop for LiveCalibrator {
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::SeqCst);
        lock(&self.shared.slot).closed = true;
        self.shared.wake.notify_one();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A poisoned lock only means a panic elsewhere; the data are still whole.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

fn work(shared: &Shared, opts: &CalibOptions, tx: &mpsc::Sender<LiveResult>) {
    loop {
        let req = {
            let mut slot = lock(&shared.slot);
            loop {
                if slot.closed {
                    return;
                }
                if let Some(r) = slot.pending.take() {
                    break r;
                }
                slot = shared
                    .wake
                    .wait(slot)
                    .unwrap_or_else(PoisonError::into_inner);
            }
        };
        let rec = lock(&shared.recording).prefix(req.samples);
        // The readings up to the prefix's last sample: those of later samples may be in.
        let end = rec.t_s.last().copied().unwrap_or(f64::NEG_INFINITY);
        let mag = lock(&shared.mag).up_to(end);
        let started = Instant::now();
        let (figures, mag) = live::assess_with_mag(&rec, Some(&mag), opts);
        if opts
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::SeqCst))
        {
            return;
        }
        let result = LiveResult {
            poses: req.poses,
            samples: rec.len(),
            figures,
            mag,
            took: started.elapsed(),
        };
        tracing::debug!(
            "live calibration of {} poses ({} samples) in {:.1} ms",
            result.poses,
            result.samples,
            result.took.as_secs_f64() * 1e3
        );
        if tx.send(result).is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::calibrate;
    use crate::sim::{simulate, SensorSpec, SessionConfig, SessionKind};

    #[test]
    fn the_worker_calibrates_what_was_appended_and_the_newest_request_wins() {
        let out = simulate(
            &SessionConfig::calibration(100.0, 7),
            &SensorSpec::mpu9250_like(),
            SessionKind::Calibration,
        )
        .unwrap();
        let rec = &out.recording;
        let live = LiveCalibrator::start(CalibOptions::default()).unwrap();
        let samples: Vec<Sample> = (0..rec.len()).map(|i| rec.get(i)).collect();
        let half = samples.len() / 2;
        live.extend(&samples[..half]);
        // Two requests before the worker can take the first: at most the newer one runs.
        {
            let mut slot = lock(&live.shared.slot);
            slot.pending = Some(Request {
                poses: 1,
                samples: 10,
            });
        }
        live.request(20);
        let r = live.wait(Duration::from_secs(60)).expect("a result");
        assert_eq!((r.poses, r.samples), (20, half));
        live.extend(&samples[half..]);
        live.request(40);
        let r = live.wait(Duration::from_secs(60)).expect("a result");
        assert_eq!(r.samples, rec.len());
        let fin = live::of_outcome(&calibrate(rec, &CalibOptions::default()).unwrap());
        assert_eq!(
            r.figures, fin,
            "the whole session gives the final calibration's figures"
        );
        assert!(live.try_take().is_none());
    }

    #[test]
    fn the_magnetometer_is_calibrated_on_the_readings_up_to_the_prefix() {
        let out = simulate(
            &SessionConfig::calibration(100.0, 9),
            &SensorSpec::mpu9250_like(),
            SessionKind::Calibration,
        )
        .unwrap();
        let (rec, mag) = (&out.recording, &out.mag.as_ref().unwrap().recording);
        let live = LiveCalibrator::start(CalibOptions::default()).unwrap();
        let samples: Vec<Sample> = (0..rec.len()).map(|i| rec.get(i)).collect();
        live.extend(&samples);
        live.request(0);
        let r = live.wait(Duration::from_secs(60)).expect("a result");
        assert_eq!(r.mag, None, "no readings, no magnetometer figures");
        // All readings, and a repeat of the last one (left out as the file's read-back does).
        live.extend_mag(mag);
        let n = mag.len();
        live.extend_mag(&MagRecording {
            t_s: vec![mag.t_s[n - 1]],
            mag_raw: vec![mag.mag_raw[n - 1] * 2.0],
        });
        live.request(40);
        let r = live.wait(Duration::from_secs(60)).expect("a result");
        let (_, expected) = live::assess_with_mag(rec, Some(mag), &CalibOptions::default());
        assert_eq!(r.mag, expected);
        assert!(matches!(r.mag, Some(Ok(_))), "{:?}", r.mag);
    }

    #[test]
    fn dropping_the_worker_ends_its_thread() {
        let live = LiveCalibrator::start(CalibOptions::default()).unwrap();
        live.request(0);
        drop(live);
    }
}
