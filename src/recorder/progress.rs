//! [`Progress`]: what the recorder tells the side that follows it (the display, the log, the
//! service status, the watch socket), one message at a time, in the order things happened.
//!
//! Only data: the pipeline sends these; the session's views (above the recorder) turn them
//! into words.

use std::time::Duration;

use crate::recorder::saving::WriteTrouble;
use crate::recorder::wirecheck::WireNotice;
use crate::sample::{MagRecording, Sample};
use crate::serial::reader::ReaderExit;

/// What the progress side is told.
#[derive(Debug, Clone)]
pub enum Progress {
    /// The first valid sample was decoded (sent once, before its `Samples`).
    FirstSample,
    Samples(Vec<Sample>),
    /// The magnetometer readings that came with the next `Samples` (their samples' times),
    /// sent before it; none when the batch has none.
    MagReadings(MagRecording),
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
