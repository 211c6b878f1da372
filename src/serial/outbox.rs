//! Bytes for the device: the one way the recorder talks back to what it reads (the MAVLink rate
//! request). The queue is filled on any thread and emptied by the reader thread
//! ([`spawn_reader_writing`](super::reader::spawn_reader_writing)), which writes to the
//! connection of the moment.

use std::sync::{Arc, Mutex, PoisonError};

/// Writes kept while nothing takes them.
pub const OUTBOX_FRAMES: usize = 32;

/// Bytes to write to the device, taken by the reader thread before its next read (and before
/// it ends at a stop), so that writes go to the connection of the moment and never race a
/// reopen. Only the MAVLink rate request fills it (a frame a second, a few more when it asks);
/// while the device is away nothing is taken, so it keeps the newest [`OUTBOX_FRAMES`].
#[derive(Debug, Clone, Default)]
pub struct Outbox(Arc<Mutex<Vec<Vec<u8>>>>);

impl Outbox {
    /// Queue `bytes` for the device (dropping the oldest beyond [`OUTBOX_FRAMES`]).
    pub fn send(&self, bytes: Vec<u8>) {
        let mut q = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if q.len() >= OUTBOX_FRAMES {
            q.remove(0);
        }
        q.push(bytes);
    }

    pub(super) fn take(&self) -> Vec<Vec<u8>> {
        std::mem::take(&mut *self.0.lock().unwrap_or_else(PoisonError::into_inner))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_newest_writes_are_kept_in_order() {
        let o = Outbox::default();
        for k in 0..(OUTBOX_FRAMES + 5) {
            o.clone().send(vec![k as u8]);
        }
        let got = o.take();
        assert_eq!(got.len(), OUTBOX_FRAMES);
        assert_eq!(got[0], [5]);
        assert_eq!(got[OUTBOX_FRAMES - 1], [(OUTBOX_FRAMES + 4) as u8]);
        assert!(o.take().is_empty());
    }
}
