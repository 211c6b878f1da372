//! The stop request: how a signal handler in `main` reaches the library.
//!
//! `main` installs one handler (ctrlc with its `termination` feature: SIGINT, SIGTERM, SIGHUP)
//! that calls [`Shutdown::trigger`]; the library only ever sees this token, so tests stop a
//! recording by triggering it themselves. The count matters: the first request stops the
//! recording (the files are always written in full), a second one while or after the files are
//! written cancels the calibration that follows.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use tokio::sync::watch;

/// A cloneable stop token counting the requests received.
#[derive(Debug, Clone)]
pub struct Shutdown {
    tx: Arc<watch::Sender<u32>>,
    /// Set from the second request on: the flag the calibration's solver checks.
    hurry: Arc<AtomicBool>,
}

impl Default for Shutdown {
    fn default() -> Self {
        Self::new()
    }
}

impl Shutdown {
    pub fn new() -> Self {
        let (tx, _rx) = watch::channel(0u32);
        Self {
            tx: Arc::new(tx),
            hurry: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Count one stop request. Safe to call from any thread, including a signal-handling one.
    pub fn trigger(&self) {
        let mut n = 0;
        self.tx.send_modify(|c| {
            *c = c.saturating_add(1);
            n = *c;
        });
        if n >= 2 {
            self.hurry.store(true, Ordering::SeqCst);
        }
    }

    /// Requests so far.
    pub fn count(&self) -> u32 {
        *self.tx.borrow()
    }

    /// Resolves once at least `n` requests were made.
    pub async fn requested(&self, n: u32) {
        let mut rx = self.tx.subscribe();
        // An error means every sender is gone, which cannot happen while `self` holds one.
        let _ = rx.wait_for(|c| *c >= n).await;
    }

    /// The cancel flag for work after the files (set by the second request).
    pub fn hurry_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.hurry)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn first_request_stops_second_hurries() {
        let s = Shutdown::new();
        let waiter = {
            let s = s.clone();
            tokio::spawn(async move { s.requested(1).await })
        };
        assert!(!s.hurry_flag().load(Ordering::SeqCst));
        let t = s.clone();
        std::thread::spawn(move || t.trigger())
            .join()
            .expect("trigger thread");
        tokio::time::timeout(std::time::Duration::from_secs(2), waiter)
            .await
            .expect("woken")
            .expect("task");
        assert!(!s.hurry_flag().load(Ordering::SeqCst));
        s.trigger();
        assert_eq!(s.count(), 2);
        assert!(s.hurry_flag().load(Ordering::SeqCst));
    }
}
