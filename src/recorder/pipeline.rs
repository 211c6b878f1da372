//! The live recorder: reader thread -> decoder -> timestamps -> journal and recording, with the
//! progress on the async side, a lossless stop, and the hand-off to the calibration.
//!
//! Invariants:
//! - Everything a sample goes through before it is safe on disk happens on the reader thread,
//!   in order: decode, stamp, append to the journal (synced at least once per second of sample
//!   time), keep in memory. Nothing between the port and the journal can block on the async
//!   side, so a slow terminal never makes the kernel's tty buffer overflow.
//! - The async side only watches: it gets copies of the samples over an unbounded channel for
//!   the progress display, and the stop request.
//! - A journal write that fails never stops the recording: crash protection is off (said on the
//!   status line, in `STATUS=` and in the log, again every minute) while every sample stays in
//!   memory, and the journal is retried with back-off, catching up from that copy in bounded
//!   steps (so the reader thread is never held up for long) once the storage works again.
//! - Stop order: stop the reader, join it, stamp what is still waiting, then catch the journal
//!   up, write both files (temporary, sync, rename, folder sync), remove the journal. A storage
//!   fault there keeps the samples and retries, then writes them to the fallback folder
//!   ([`super::saving`]). A second stop request after the files cancels the calibration.
//! - The calibration runs on a blocking thread, on the values exactly as written to the files.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError, TryLockError};
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use crate::calib::{self, CalibError, CalibOptions, Outcome};
use crate::daemon::notify::Beats;
use crate::io::durable::{self, DurableError};
use crate::io::journal::{JournalError, JournalWriter};
use crate::io::outputs::{self, OutputError, OutputPlan};
use crate::recorder::link::{Link, LinkNotice};
use crate::recorder::saving::{self, DiskStore, SaveError, SavePolicy, WriteTrouble};
use crate::recorder::timebase::{Stamped, Stamper};
use crate::recorder::wirecheck::{WireCheck, WireNotice};
use crate::sample::{Recording, Sample};
use crate::serial::reader::{spawn_reader_writing, ByteSource, Outbox, ReaderEvent, ReaderExit};
use crate::shutdown::Shutdown;
use crate::wire::{self, DecodeStats, Diagnosis, WireFormat};

/// Everything a recording needs besides its byte source.
pub struct RecordOptions {
    pub acc_file: PathBuf,
    pub gyr_file: PathBuf,
    pub format: WireFormat,
    /// The clock that stamps samples (device time or smoothed host time). With
    /// [`WireFormat::Auto`], [`Stamper::for_format`] of the format chosen replaces it when the
    /// choice is made, before the first sample.
    pub stamper: Stamper,
    /// `None`: `--no-calibrate`.
    pub calibrate: Option<CalibOptions>,
    /// Where the calibration's files go.
    pub outputs: Option<OutputPlan>,
    /// Free-form provenance (device, format, date, tool version) for the journal and report.
    pub provenance: serde_json::Value,
    /// Replace existing acc/gyr files (a new recording to the same names).
    pub overwrite: bool,
    /// End the recording (written and calibrated as at a stop) when the device stays unplugged
    /// this long; `None`: wait for it forever.
    pub unplugged_timeout: Option<Duration>,
    /// Stamped by the reader thread and by the async loop, for a watchdog supervisor.
    pub beats: Beats,
    /// What the stop does when the files cannot be written.
    pub save: SavePolicy,
    /// MAVLink: the IMU message rate to ask the autopilot for (`--mavlink-rate`).
    pub mavlink_rate_hz: Option<f64>,
}

/// What the progress side is told.
#[derive(Debug, Clone)]
pub enum Progress {
    /// The first valid sample was decoded (sent once, before its `Samples`).
    FirstSample,
    Samples(Vec<Sample>),
    Disconnected(String),
    Reconnected,
    Ended(ReaderExit),
    /// The device stayed unplugged longer than the timeout: the recording ends.
    GaveUp(Duration),
    /// The stop began: the reader is being stopped and the files written.
    Stopping,
    /// The files are durable; the calibration runs.
    Calibrating,
    /// The journal cannot be written: crash protection is off, the recording goes on in memory.
    /// Sent when it starts and again every minute while it lasts. `reason` is the system's
    /// word for it ("No space left on device (os error 28)"), `detail` the whole chain.
    JournalDown {
        reason: String,
        detail: String,
    },
    /// The journal works again: it holds every sample, crash protection is back.
    JournalRestored {
        caught_up: u64,
    },
    /// The stop cannot write the files yet: what is wrong, and when it tries again.
    WriteTrouble(WriteTrouble),
    /// About the wire settings: the format `--format auto` chose, bytes that decode to nothing
    /// (with the diagnosis), samples arriving after that.
    Wire(WireNotice),
    /// The recorder's clock turned (every 100 ms, samples or not): a display can draw what its
    /// pacing held back.
    Tick,
}

/// How a recording ended.
#[derive(Debug)]
pub struct RecordOutcome {
    pub samples: usize,
    pub decode: DecodeStats,
    pub temperature_range_c: Option<(f64, f64)>,
    pub reader_exit: Option<ReaderExit>,
    pub disconnects: u64,
    /// The calibration, when one was asked for.
    pub calibration: Option<Result<Outcome, CalibError>>,
}

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("journal")]
    Journal(#[from] JournalError),
    #[error("writing the recording")]
    Durable(#[from] DurableError),
    #[error("writing the calibration")]
    Outputs(#[from] OutputError),
    #[error("the reader thread failed: {0}")]
    Reader(String),
    #[error("{}: the file exists (pass --overwrite to replace it, or choose another name)", .0.display())]
    Exists(PathBuf),
    #[error("no sample was recorded: {}", .diagnosis.summary())]
    Nothing {
        decode: DecodeStats,
        /// What the bytes were and what to try, in words.
        diagnosis: Box<Diagnosis>,
    },
    /// Boxed: it carries paths and messages, and every other result would pay for its size.
    #[error(transparent)]
    Save(Box<SaveError>),
}

impl From<SaveError> for RecordError {
    fn from(e: SaveError) -> Self {
        RecordError::Save(Box::new(e))
    }
}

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

/// First wait before the journal is tried again after a failed write.
const JOURNAL_RETRY_FIRST: Duration = Duration::from_secs(1);
/// Longest wait between two tries of the journal.
const JOURNAL_RETRY_MAX: Duration = Duration::from_secs(10);
/// A journal that stays down is reported again after this long.
const JOURNAL_WARN_EVERY: Duration = Duration::from_secs(60);
/// Records a catch-up writes while holding the pipeline (4 MB): the reader thread waits for the
/// lock meanwhile, so it must stay short; at 16 MB/s of storage, about a quarter second.
const CATCH_UP_PER_TRY: usize = 65_536;

/// A journal that failed: since when, why, and when to try again.
struct JournalDown {
    since: Instant,
    error: String,
    next_try: Instant,
    delay: Duration,
    warned: Instant,
}

/// State owned by the reader thread's sink; the async side takes it after the thread ended.
struct Pipeline {
    decoder: Box<dyn wire::Decoder>,
    stamper: Stamper,
    journal: Option<JournalWriter>,
    /// Set while the journal cannot be written; samples are then appended only by catch-ups.
    journal_down: Option<JournalDown>,
    samples: Vec<Sample>,
    temp: Option<(f64, f64)>,
    decoded: Vec<wire::WireSample>,
    stamped: Vec<Stamped>,
    epoch: Instant,
    tx: mpsc::UnboundedSender<Progress>,
    disconnects: u64,
    /// When the last sample arrived: a stalled stream still gets its journal synced.
    last_sample_at: Instant,
    synced_since_stall: bool,
    first_decoded: bool,
    /// Whether the wire settings fit the bytes (and what `--format auto` chose).
    wire_check: WireCheck,
    /// The MAVLink link, when the format is or may become MAVLink.
    link: Option<Link>,
    /// Frames for the device, written by the reader thread.
    outbox: Outbox,
}

impl Pipeline {
    /// The link's frames to the outbox, its notices to the progress side.
    fn link_said(&mut self, out: Vec<Vec<u8>>, notices: Vec<LinkNotice>) {
        for f in out {
            self.outbox.send(f);
        }
        for n in notices {
            let _ = self.tx.send(Progress::Wire(WireNotice::Link(n)));
        }
    }

    /// What the decoder heard from the link, and the samples of the IMU followed.
    fn link_heard(&mut self, now_s: f64) {
        let Some(link) = self.link.as_mut() else {
            return;
        };
        let (mut out, mut notices) = (Vec::new(), Vec::new());
        link.on_events(now_s, self.decoder.link_events(), &mut out, &mut notices);
        if let WireFormat::Mavlink(c) = self.wire_check.format() {
            link.on_samples(now_s, self.decoded.len(), c.message, &mut notices);
        }
        self.link_said(out, notices);
    }

    fn link_tick(&mut self, now_s: f64) {
        let Some(link) = self.link.as_mut() else {
            return;
        };
        let (mut out, mut notices) = (Vec::new(), Vec::new());
        link.tick(now_s, &mut out, &mut notices);
        self.link_said(out, notices);
    }

    /// Sample time does not advance without samples: sync what is buffered when the stream
    /// stalls or the device goes away, so a crash then loses nothing.
    fn sync_journal(&mut self) {
        if self.journal_down.is_none() {
            if let Some(Err(e)) = self.journal.as_mut().map(JournalWriter::sync_now) {
                self.journal_failed(e);
            }
        }
        self.synced_since_stall = true;
    }

    /// A journal write failed: keep the writer (it forgets what did not reach the file), go on
    /// in memory, and say so now and every [`JOURNAL_WARN_EVERY`] while it lasts.
    fn journal_failed(&mut self, e: JournalError) {
        let now = Instant::now();
        let held = self.journal.as_mut().map_or(0, |j| {
            j.drop_unwritten();
            j.stats().written_records
        });
        let error = error_chain(&e);
        let reason = root_cause(&e);
        match self.journal_down.as_mut() {
            None => {
                tracing::warn!(
                    "journal: {error}: crash protection is off until it can be written again \
                     (retrying); every sample is kept in memory and written at the stop"
                );
                let _ = self.tx.send(Progress::JournalDown {
                    reason,
                    detail: error.clone(),
                });
                self.journal_down = Some(JournalDown {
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
                    let behind = (self.samples.len() as u64).saturating_sub(held);
                    tracing::warn!(
                        "journal still failing after {:.0} s ({}): crash protection is off; \
                         {behind} samples are only in memory",
                        now.duration_since(d.since).as_secs_f64(),
                        d.error
                    );
                    let _ = self.tx.send(Progress::JournalDown {
                        reason,
                        detail: d.error.clone(),
                    });
                }
            }
        }
    }

    /// Whether a retry of the failed journal is due (and, if so, none is due again until this
    /// one ran).
    fn journal_retry_due(&mut self) -> bool {
        match self.journal_down.as_mut() {
            Some(d) if Instant::now() >= d.next_try => {
                d.next_try = Instant::now() + Duration::from_secs(3600);
                true
            }
            _ => false,
        }
    }

    /// One bounded step of catching the journal up from the samples in memory.
    fn retry_journal(&mut self) {
        let Some(j) = self.journal.as_mut() else {
            return;
        };
        let before = j.stats().written_records;
        match j.catch_up(&self.samples, CATCH_UP_PER_TRY) {
            Ok(true) => {
                let caught_up = j.stats().written_records.saturating_sub(before);
                if let Some(d) = self.journal_down.take() {
                    tracing::info!(
                        "journal: written again after {:.0} s; it holds every sample, crash \
                         protection is back",
                        d.since.elapsed().as_secs_f64()
                    );
                }
                let _ = self.tx.send(Progress::JournalRestored { caught_up });
            }
            // More to write: the next tick goes on.
            Ok(false) => {
                if let Some(d) = self.journal_down.as_mut() {
                    d.next_try = Instant::now();
                }
            }
            Err(e) => self.journal_failed(e),
        }
    }

    fn take_stamped(&mut self) {
        if self.stamped.is_empty() {
            return;
        }
        let mut batch = Vec::with_capacity(self.stamped.len());
        // Taken out (and handed back empty, keeping its room) so a failure can borrow `self`.
        let mut stamped = std::mem::take(&mut self.stamped);
        for st in stamped.drain(..) {
            let s = st.to_sample();
            if let Some(t) = st.sample.temperature_c {
                self.temp = Some(match self.temp {
                    Some((lo, hi)) => (lo.min(t), hi.max(t)),
                    None => (t, t),
                });
            }
            // While the journal is down, catch-ups append from `samples` instead.
            if self.journal_down.is_none() {
                let r = self
                    .journal
                    .as_mut()
                    .map(|j| j.append(&s).and_then(|()| j.sync_if_due(s.t_s).map(|_| ())));
                if let Some(Err(e)) = r {
                    self.samples.push(s);
                    batch.push(s);
                    self.journal_failed(e);
                    continue;
                }
            }
            self.samples.push(s);
            batch.push(s);
        }
        self.stamped = stamped;
        self.last_sample_at = Instant::now();
        self.synced_since_stall = false;
        // The progress side may be gone at shutdown; the samples are kept here regardless.
        let _ = self.tx.send(Progress::Samples(batch));
    }

    fn on_event(&mut self, ev: ReaderEvent) {
        match ev {
            ReaderEvent::Bytes(chunk) => {
                self.decoded.clear();
                self.decoder.feed(&chunk.data, &mut self.decoded);
                let now_s = chunk
                    .received_at
                    .saturating_duration_since(self.epoch)
                    .as_secs_f64();
                let decoder = self.decoder.as_ref();
                for n in self
                    .wire_check
                    .observe(now_s, &chunk.data, self.decoded.len(), decoder)
                {
                    if let WireNotice::Chosen { format, .. } = &n {
                        // Before the first sample: the chosen format's clock stamps them all.
                        self.stamper = Stamper::for_format(format);
                    }
                    let _ = self.tx.send(Progress::Wire(n));
                }
                self.link_heard(now_s);
                if !self.first_decoded && !self.decoded.is_empty() {
                    self.first_decoded = true;
                    let _ = self.tx.send(Progress::FirstSample);
                }
                let host_s = chunk
                    .received_at
                    .saturating_duration_since(self.epoch)
                    .as_secs_f64();
                let decoded = std::mem::take(&mut self.decoded);
                self.stamper.push(&decoded, host_s, &mut self.stamped);
                self.decoded = decoded;
                self.take_stamped();
            }
            ReaderEvent::Disconnected { reason } => {
                self.disconnects += 1;
                self.sync_journal();
                let _ = self.tx.send(Progress::Disconnected(reason));
            }
            ReaderEvent::Reconnected { .. } => {
                // Host times after a replug start a new segment; device clocks see the reset.
                self.stamper.reconnected();
                let _ = self.tx.send(Progress::Reconnected);
            }
            ReaderEvent::ReconnectFailed { .. } => {}
            ReaderEvent::Ended { exit, .. } => {
                self.stamper.flush(&mut self.stamped);
                self.take_stamped();
                let _ = self.tx.send(Progress::Ended(exit));
            }
        }
    }
}

/// Record from `source` until `shutdown` is requested (or a non-reopenable source ends), then
/// write the files and, if asked, calibrate. `on_progress` runs on the async side for every
/// progress message (the display, the service status); it must not block for long.
pub async fn record(
    source: impl ByteSource + 'static,
    opts: RecordOptions,
    shutdown: Shutdown,
    mut on_progress: impl FnMut(&Progress),
) -> Result<RecordOutcome, RecordError> {
    if !opts.overwrite {
        for f in [&opts.acc_file, &opts.gyr_file] {
            if f.exists() {
                return Err(RecordError::Exists(f.clone()));
            }
        }
    }
    let provenance = opts.provenance.to_string();
    let journal = JournalWriter::create(&opts.acc_file, &opts.gyr_file, &provenance)?;
    let (tx, mut rx) = mpsc::unbounded_channel();
    let outbox = Outbox::default();
    let pipeline = Arc::new(Mutex::new(Pipeline {
        decoder: wire::decoder(&opts.format),
        stamper: opts.stamper.clone(),
        journal: Some(journal),
        journal_down: None,
        samples: Vec::new(),
        temp: None,
        decoded: Vec::new(),
        stamped: Vec::new(),
        epoch: Instant::now(),
        tx,
        disconnects: 0,
        last_sample_at: Instant::now(),
        synced_since_stall: true,
        first_decoded: false,
        wire_check: WireCheck::new(opts.format.clone()),
        link: match &opts.format {
            WireFormat::Mavlink(c) => Some(Link::new(*c, opts.mavlink_rate_hz)),
            WireFormat::Auto(a) => Some(Link::new(a.mavlink, opts.mavlink_rate_hz)),
            _ => None,
        },
        outbox: outbox.clone(),
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let sink_state = Arc::clone(&pipeline);
    let reader = spawn_reader_writing(
        source,
        Arc::clone(&stop),
        opts.beats.reader.clone(),
        outbox,
        move |ev| {
            // A poisoned lock means a panic elsewhere; keep the data flowing all the same.
            let mut p = sink_state.lock().unwrap_or_else(PoisonError::into_inner);
            p.on_event(ev);
        },
    );

    // Host-time clocks emit samples only some time after they arrive: drive them while the
    // stream is quiet too.
    let mut tick = tokio::time::interval(Duration::from_millis(100));
    let mut reader_exit = None;
    let mut unplugged_since: Option<Instant> = None;
    loop {
        tokio::select! {
            _ = shutdown.requested(1) => break,
            msg = rx.recv() => match msg {
                Some(Progress::Ended(exit)) => {
                    on_progress(&Progress::Ended(exit.clone()));
                    reader_exit = Some(exit);
                    break;
                }
                Some(m) => {
                    match m {
                        Progress::Disconnected(_) => {
                            unplugged_since.get_or_insert_with(Instant::now);
                        }
                        Progress::Reconnected => unplugged_since = None,
                        _ => {}
                    }
                    on_progress(&m);
                }
                None => break,
            },
            _ = tick.tick() => {
                on_progress(&Progress::Tick);
                if let (Some(since), Some(limit)) = (unplugged_since, opts.unplugged_timeout) {
                    if since.elapsed() >= limit {
                        on_progress(&Progress::GaveUp(limit));
                        break;
                    }
                }
                // Never wait on the async side: the reader thread holds the lock while it syncs
                // the journal, and a busy reader needs no clock advance anyway. A reader stuck
                // holding it leaves the pipeline beat stale, which is what the watchdog checks.
                let mut p = match pipeline.try_lock() {
                    Ok(p) => p,
                    Err(TryLockError::Poisoned(e)) => e.into_inner(),
                    Err(TryLockError::WouldBlock) => continue,
                };
                opts.beats.pipeline.beat();
                let now = p.epoch.elapsed().as_secs_f64();
                p.link_tick(now);
                let mut stamped = std::mem::take(&mut p.stamped);
                p.stamper.advance(now, &mut stamped);
                p.stamped = stamped;
                p.take_stamped();
                let sync = !p.synced_since_stall
                    && p.last_sample_at.elapsed() >= Duration::from_secs(1);
                if sync {
                    p.synced_since_stall = true;
                }
                let retry = p.journal_retry_due();
                if sync || retry {
                    // An fsync may take milliseconds, a catch-up more: off the async workers.
                    drop(p);
                    let pl = Arc::clone(&pipeline);
                    tokio::task::spawn_blocking(move || {
                        let mut p = pl.lock().unwrap_or_else(PoisonError::into_inner);
                        if retry {
                            p.retry_journal();
                        }
                        if sync {
                            p.sync_journal();
                        }
                    });
                }
            }
        }
    }

    // The stop: nothing below is interrupted by further requests, but for a storage fault,
    // where one more request means "write it to the fallback folder now".
    let stop_requests = shutdown.count();
    on_progress(&Progress::Stopping);
    {
        // The reader writes this before it ends: the autopilot's default rate back.
        let mut p = pipeline.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(frame) = p.link.as_mut().and_then(Link::stop) {
            let name = p.link.as_ref().and_then(Link::asked).map(|k| k.to_string());
            p.outbox.send(frame);
            on_progress(&Progress::Wire(WireNotice::Link(LinkNotice::Restored {
                name: name.unwrap_or_default(),
            })));
        }
    }
    stop.store(true, Ordering::SeqCst);
    let joined = tokio::task::spawn_blocking(move || reader.join())
        .await
        .map_err(|e| RecordError::Reader(e.to_string()))?;
    if let Ok(exit) = joined {
        reader_exit.get_or_insert(exit);
    }
    while let Ok(m) = rx.try_recv() {
        on_progress(&m);
    }
    let (samples, journal, journal_working, decode, temp, disconnects) = {
        let mut p = pipeline.lock().unwrap_or_else(PoisonError::into_inner);
        let mut stamped = std::mem::take(&mut p.stamped);
        p.stamper.flush(&mut stamped);
        p.stamped = stamped;
        p.take_stamped();
        (
            std::mem::take(&mut p.samples),
            p.journal.take(),
            p.journal_down.is_none(),
            p.decoder.stats().clone(),
            p.temp,
            p.disconnects,
        )
    };
    while let Ok(m) = rx.try_recv() {
        on_progress(&m);
    }
    if samples.is_empty() {
        if let Some(j) = journal {
            // Nothing to keep: an empty journal is not a recording.
            let _ = j.finish_and_remove();
        }
        let diagnosis = (pipeline.lock().unwrap_or_else(PoisonError::into_inner))
            .wire_check
            .diagnosis(&decode);
        return Err(RecordError::Nothing {
            decode,
            diagnosis: Box::new(diagnosis),
        });
    }
    let store = DiskStore::new(
        opts.acc_file.clone(),
        opts.gyr_file.clone(),
        opts.overwrite,
        journal,
        journal_working,
    );
    let samples = saving::save(store, samples, &opts.save, &shutdown, stop_requests, |t| {
        on_progress(&Progress::WriteTrouble(t.clone()))
    })
    .await?;
    tracing::info!(
        "recorded {} samples to {} and {}",
        samples.len(),
        opts.acc_file.display(),
        opts.gyr_file.display()
    );

    let mut outcome = RecordOutcome {
        samples: samples.len(),
        decode,
        temperature_range_c: temp,
        reader_exit,
        disconnects,
        calibration: None,
    };
    if let Some(mut copts) = opts.calibrate {
        on_progress(&Progress::Calibrating);
        copts.cancel = Some(shutdown.hurry_flag());
        let plan = opts.outputs.clone();
        let title = format!("{}: calibrated accelerometer norm", opts.acc_file.display());
        let mut provenance = opts.provenance.clone();
        if let Some(obj) = provenance.as_object_mut() {
            let rate = Recording {
                t_s: samples.iter().map(|s| s.t_s).collect(),
                ..Recording::default()
            }
            .median_period_s()
            .map(|p| 1.0 / p);
            obj.insert("measured_rate_hz".into(), serde_json::json!(rate));
            obj.insert(
                "temperature_range_c".into(),
                serde_json::json!(temp.map(|(lo, hi)| [lo, hi])),
            );
            obj.insert("samples".into(), serde_json::json!(samples.len()));
            obj.insert("disconnects".into(), serde_json::json!(disconnects));
        }
        let result = tokio::task::spawn_blocking(
            move || -> Result<Result<Outcome, CalibError>, RecordError> {
                // The values exactly as written: `calibrate` on the files gives the same result.
                let rec: Recording = durable::session_samples_as_written(&samples)?;
                let mut res = calib::calibrate(&rec, &copts);
                if let (Ok(o), Some(plan)) = (&mut res, &plan) {
                    o.report.provenance = Some(provenance);
                    let files = outputs::render(plan, o, &rec, copts.g_mag, &title)?;
                    outputs::write_all_atomic(&files)?;
                }
                Ok(res)
            },
        )
        .await
        .map_err(|e| RecordError::Reader(e.to_string()))??;
        outcome.calibration = Some(result);
    }
    Ok(outcome)
}
