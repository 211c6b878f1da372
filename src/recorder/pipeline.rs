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
//! - A magnetometer reading takes the timestamp of the sample it came with (the same clock) and
//!   goes everywhere that sample goes: the journal, after the sample's record; memory
//!   ([`Recorded::mag`]); the magnetometer file at the stop, beside the other two.
//! - A journal write that fails never stops the recording ([`super::journaling`]): crash
//!   protection is off while every sample stays in memory, and the journal catches up from
//!   that copy once the storage works again.
//! - Stop order: stop the reader, join it, stamp what is still waiting, then catch the journal
//!   up, write the files (temporary, sync, rename, folder sync), remove the journal. A storage
//!   fault there keeps the samples and retries, then writes them to the fallback folder
//!   ([`super::saving`]). A second stop request after the files cancels the calibration.
//! - The calibration runs on a blocking thread, on the values exactly as written to the files;
//!   the magnetometer readings as written ([`RecordOutcome::mag`]) are on the same time origin.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError, TryLockError};
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

use nalgebra::Vector3;

use crate::calib::mag::{MagError, MagOutcome};
use crate::calib::{self, CalibError, CalibOptions, Outcome};
use crate::daemon::notify::Beats;
use crate::io::durable::{self, DurableError};
use crate::io::journal::{JournalError, JournalWriter};
use crate::io::outputs::{self, OutputError, OutputPlan};
use crate::recorder::journaling::Journaling;
use crate::recorder::link::{Link, LinkNotice};
use crate::recorder::progress::Progress;
use crate::recorder::saving::{self, SaveError, SavePolicy};
use crate::recorder::store::{DiskStore, Recorded, SessionPaths};
use crate::recorder::timebase::{Stamped, Stamper};
use crate::recorder::wirecheck::{WireCheck, WireNotice};
use crate::sample::{MagRecording, Recording};
use crate::serial::reader::{spawn_reader_writing, ByteSource, Outbox, ReaderEvent, ReaderExit};
use crate::shutdown::Shutdown;
use crate::wire::{self, DecodeStats, Diagnosis, WireFormat};

/// Everything a recording needs besides its byte source.
pub struct RecordOptions {
    pub acc_file: PathBuf,
    pub gyr_file: PathBuf,
    /// Where magnetometer readings go, should the stream carry any (no file without them).
    pub mag_file: PathBuf,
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
    /// Replace existing acc/gyr/mag files (a new recording to the same names).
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

/// How a recording ended.
#[derive(Debug)]
pub struct RecordOutcome {
    pub samples: usize,
    /// The magnetometer readings exactly as written to [`RecordOutcome::mag_file`], on the time
    /// origin of the recording the calibration got (the files' t = 0); `None` when none
    /// arrived. For the magnetometer's calibration.
    pub mag: Option<MagRecording>,
    /// The magnetometer file written, when readings arrived.
    pub mag_file: Option<PathBuf>,
    pub decode: DecodeStats,
    pub temperature_range_c: Option<(f64, f64)>,
    pub reader_exit: Option<ReaderExit>,
    pub disconnects: u64,
    /// The calibration, when one was asked for.
    pub calibration: Option<Result<Outcome, CalibError>>,
    /// The magnetometer's, when readings arrived and the calibration succeeded.
    pub mag_calibration: Option<Result<MagOutcome, MagError>>,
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

/// State owned by the reader thread's sink; the async side takes it after the thread ended.
struct Pipeline {
    decoder: Box<dyn wire::Decoder>,
    stamper: Stamper,
    journal: Journaling,
    /// Every sample and magnetometer reading so far.
    recorded: Recorded,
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

    /// Sync the journal now (a stalled stream, a lost device: sample time stands still).
    fn sync_journal(&mut self) {
        self.journal.sync(&self.recorded, &self.tx);
        self.synced_since_stall = true;
    }

    fn take_stamped(&mut self) {
        if self.stamped.is_empty() {
            return;
        }
        let mut batch = Vec::with_capacity(self.stamped.len());
        let mut mag_batch = MagRecording::default();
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
            // The reading takes its sample's time: the same clock, the same origin.
            let mag = st.sample.mag.map(Vector3::from);
            self.recorded.samples.push(s);
            if let Some(m) = mag {
                self.recorded.mag.push(s.t_s, m);
                mag_batch.push(s.t_s, m);
            }
            self.journal
                .append(&s, mag.as_ref(), &self.recorded, &self.tx);
            batch.push(s);
        }
        self.stamped = stamped;
        self.last_sample_at = Instant::now();
        self.synced_since_stall = false;
        // The progress side may be gone at shutdown; the samples are kept here regardless.
        if !mag_batch.is_empty() {
            let _ = self.tx.send(Progress::MagReadings(mag_batch));
        }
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
        // The magnetometer file too: found only at the stop, it would refuse the whole write.
        for f in [&opts.acc_file, &opts.gyr_file, &opts.mag_file] {
            if f.exists() {
                return Err(RecordError::Exists(f.clone()));
            }
        }
    }
    let provenance = opts.provenance.to_string();
    let journal = JournalWriter::create_with_mag(
        &opts.acc_file,
        &opts.gyr_file,
        Some(&opts.mag_file),
        &provenance,
    )?;
    let (tx, mut rx) = mpsc::unbounded_channel();
    let outbox = Outbox::default();
    let pipeline = Arc::new(Mutex::new(Pipeline {
        decoder: wire::decoder(&opts.format),
        stamper: opts.stamper.clone(),
        journal: Journaling::new(journal),
        recorded: Recorded::default(),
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
                let retry = p.journal.retry_due();
                if sync || retry {
                    // An fsync may take milliseconds, a catch-up more: off the async workers.
                    drop(p);
                    let pl = Arc::clone(&pipeline);
                    tokio::task::spawn_blocking(move || {
                        let mut p = pl.lock().unwrap_or_else(PoisonError::into_inner);
                        if retry {
                            let p = &mut *p;
                            p.journal.retry(&p.recorded, &p.tx);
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
    let (recorded, (journal, journal_working), decode, temp, disconnects) = {
        let mut p = pipeline.lock().unwrap_or_else(PoisonError::into_inner);
        let mut stamped = std::mem::take(&mut p.stamped);
        p.stamper.flush(&mut stamped);
        p.stamped = stamped;
        p.take_stamped();
        (
            std::mem::take(&mut p.recorded),
            p.journal.take(),
            p.decoder.stats().clone(),
            p.temp,
            p.disconnects,
        )
    };
    while let Ok(m) = rx.try_recv() {
        on_progress(&m);
    }
    if recorded.samples.is_empty() {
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
    let paths = SessionPaths {
        acc: opts.acc_file.clone(),
        gyr: opts.gyr_file.clone(),
        mag: opts.mag_file.clone(),
    };
    let store = DiskStore::new(paths, opts.overwrite, journal, journal_working);
    let Recorded { samples, mag } =
        saving::save(store, recorded, &opts.save, &shutdown, stop_requests, |t| {
            on_progress(&Progress::WriteTrouble(t.clone()))
        })
        .await?;
    let mag_file = (!mag.is_empty()).then(|| opts.mag_file.clone());
    match &mag_file {
        Some(m) => tracing::info!(
            "recorded {} samples to {} and {}, {} magnetometer readings to {}",
            samples.len(),
            opts.acc_file.display(),
            opts.gyr_file.display(),
            mag.len(),
            m.display()
        ),
        None => tracing::info!(
            "recorded {} samples to {} and {}",
            samples.len(),
            opts.acc_file.display(),
            opts.gyr_file.display()
        ),
    }
    // As written, like the samples the calibration gets (the file holds them so).
    let mag = match mag_file {
        Some(_) => Some(
            tokio::task::spawn_blocking(move || durable::mag_as_written(&mag))
                .await
                .map_err(|e| RecordError::Reader(e.to_string()))??,
        ),
        None => None,
    };

    let mut outcome = RecordOutcome {
        samples: samples.len(),
        mag,
        mag_file,
        decode,
        temperature_range_c: temp,
        reader_exit,
        disconnects,
        calibration: None,
        mag_calibration: None,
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
        let mag = outcome.mag.clone().filter(|m| !m.is_empty());
        let (result, mag_result) =
            tokio::task::spawn_blocking(move || -> Result<_, RecordError> {
                // The values exactly as written: `calibrate` on the files gives the same result.
                let rec: Recording = durable::session_samples_as_written(&samples)?;
                let mut res = calib::calibrate(&rec, &copts);
                let mut mag_res = None;
                if let Ok(o) = &mut res {
                    o.report.provenance = Some(provenance);
                    mag_res = mag.map(|m| {
                        let mopts = calib::mag::MagOptions {
                            field_ut: None,
                            live: false,
                            cancel: copts.cancel.clone(),
                        };
                        calib::mag::calibrate(&rec, o, &m, &mopts)
                    });
                    if let Some(plan) = &plan {
                        let m = mag_res.as_ref().and_then(|r| r.as_ref().ok());
                        let files =
                            outputs::render_with_mag(plan, o, m, &rec, copts.g_mag, &title)?;
                        outputs::write_all_atomic(&files)?;
                    }
                }
                Ok((res, mag_res))
            })
            .await
            .map_err(|e| RecordError::Reader(e.to_string()))??;
        outcome.calibration = Some(result);
        outcome.mag_calibration = mag_result;
    }
    Ok(outcome)
}
