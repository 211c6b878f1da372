//! The service side of the systemd notify protocol, and the supervisor that pets the watchdog.
//!
//! Invariants:
//! - `READY=1` is sent once, by [`Service::ready`], when the process has checked its settings
//!   and dealt with interrupted sessions, and before it waits for the device: a start job (and
//!   so the boot) never waits for an IMU that is absent or sends nothing decodable. `STATUS=`
//!   says from then on what the session waits for.
//! - `STOPPING=1` is sent once, before the first `EXTEND_TIMEOUT_USEC`; from then on the
//!   supervisor re-sends `EXTEND_TIMEOUT_USEC` every [`EXTEND_EVERY`], each covering
//!   [`EXTEND_BY`] from the moment it is sent, until the process exits.
//! - `WATCHDOG=1` is sent only while every beat the current phase depends on is fresh: the wait
//!   loop while waiting for the device, the reader thread and the pipeline while recording (an
//!   unplugged device still has a looping reader), the supervisor itself while starting, writing
//!   and calibrating (that work ends by itself).
//! - A loop that stopped turning is logged at error priority once, when its beat goes stale, and
//!   once more when it turns again; nothing is logged while every loop turns.
//! - The environment is never unset: later messages must still reach the manager.
//! - `STATUS=` is sent when its text changes, at most once a second, the last one always.

use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use sd_notify::NotifyState;

use crate::heartbeat::Beat;

/// How far each `EXTEND_TIMEOUT_USEC` reaches past the moment it is sent.
pub const EXTEND_BY: Duration = Duration::from_secs(20);
/// How often it is re-sent while stopping (well inside [`EXTEND_BY`]).
pub const EXTEND_EVERY: Duration = Duration::from_secs(5);
/// A recording beat older than this means the loop is stuck.
pub const STALE_AFTER: Duration = Duration::from_secs(5);
/// Shortest gap between two STATUS messages.
const STATUS_EVERY: Duration = Duration::from_secs(1);

/// Where the service is, as far as the watchdog is concerned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Checking the settings and recovering interrupted sessions: bounded work, before READY.
    Starting,
    /// READY was sent; waiting for the device to appear: the wait loop must keep turning.
    Waiting,
    /// The port is open: the reader and the pipeline must both be alive.
    Recording,
    /// Writing the files and calibrating: bounded work on blocking threads.
    Stopping,
}

/// The beats the supervisor checks.
#[derive(Debug, Clone, Default)]
pub struct Beats {
    /// Stamped by the loop that waits for the device, on every turn.
    pub waiting: Beat,
    /// Stamped by the serial reader thread on every turn of its loop.
    pub reader: Beat,
    /// Stamped by the recorder's async loop after it got hold of the pipeline.
    pub pipeline: Beat,
}

#[derive(Debug)]
struct State {
    phase: Phase,
    ready_sent: bool,
    stopping_sent: bool,
    status: String,
    status_sent: String,
    status_at: Option<Instant>,
    /// A beat was stale at the last supervisor turn (said once, not every turn).
    stale: bool,
}

/// The notify protocol for one process. Cloning shares the state.
#[derive(Debug, Clone)]
pub struct Service {
    enabled: bool,
    state: Arc<Mutex<State>>,
    /// What would have been sent, when disabled: for tests of the order.
    sent: Arc<Mutex<Vec<String>>>,
    stale_after: Duration,
}

impl Service {
    /// Speaks the protocol when `NOTIFY_SOCKET` is set, and is silent otherwise.
    pub fn from_env() -> Self {
        Self::new(std::env::var_os("NOTIFY_SOCKET").is_some())
    }

    /// `enabled = false` records what would be sent without sending it.
    pub fn new(enabled: bool) -> Self {
        Self {
            enabled,
            state: Arc::new(Mutex::new(State {
                phase: Phase::Starting,
                ready_sent: false,
                stopping_sent: false,
                status: String::new(),
                status_sent: String::new(),
                status_at: None,
                stale: false,
            })),
            sent: Arc::new(Mutex::new(Vec::new())),
            stale_after: STALE_AFTER,
        }
    }

    /// A different threshold for stuck loops (tests use milliseconds).
    pub fn with_stale_after(mut self, d: Duration) -> Self {
        self.stale_after = d;
        self
    }

    /// Whether a service manager listens.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn send(&self, states: &[NotifyState]) {
        let text: Vec<String> = states.iter().map(ToString::to_string).collect();
        tracing::debug!("notify: {}", text.join(" "));
        if !self.enabled {
            // Kept only when nothing listens (tests read it); a service runs for hours.
            self.sent
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .extend(text);
        } else {
            if let Err(e) = sd_notify::notify(states) {
                // The manager may be gone at shutdown; the recording does not depend on it.
                tracing::debug!("notify socket: {e}");
            }
        }
    }

    /// Every message so far, in order (`READY=1`, `STATUS=...`, ...), when not enabled.
    pub fn sent(&self) -> Vec<String> {
        self.sent
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.lock().phase
    }

    /// Set up and about to wait for the device: `READY=1` (once) with the current status. The
    /// wait loop's beat is stamped, since it is what the watchdog follows from now on.
    pub fn ready(&self, beats: &Beats) {
        beats.waiting.beat();
        let mut st = self.lock();
        if st.ready_sent {
            return;
        }
        st.ready_sent = true;
        if st.phase == Phase::Starting {
            st.phase = Phase::Waiting;
        }
        let status = st.status.clone();
        if !status.is_empty() {
            st.status_sent = status.clone();
            st.status_at = Some(Instant::now());
        }
        drop(st);
        if status.is_empty() {
            self.send(&[NotifyState::Ready]);
        } else {
            self.send(&[NotifyState::Ready, NotifyState::Status(&status)]);
        }
    }

    /// The port is open: from now on the reader thread and the pipeline must keep turning.
    /// Both beats are stamped here, since neither loop has run yet.
    pub fn recording(&self, beats: &Beats) {
        beats.reader.beat();
        beats.pipeline.beat();
        let mut st = self.lock();
        if matches!(st.phase, Phase::Starting | Phase::Waiting) {
            st.phase = Phase::Recording;
        }
    }

    /// A new status line; sent now unless one went out less than a second ago (the supervisor
    /// sends the latest one then).
    pub fn status(&self, text: &str) {
        let mut st = self.lock();
        if st.status == text {
            return;
        }
        st.status = text.to_owned();
        let due = st.status_at.is_none_or(|t| t.elapsed() >= STATUS_EVERY);
        if due {
            st.status_sent = text.to_owned();
            st.status_at = Some(Instant::now());
            drop(st);
            self.send(&[NotifyState::Status(text)]);
        }
    }

    /// The status line now, sent at once whatever the rate (phase changes, the final line).
    pub fn status_now(&self, text: &str) {
        let mut st = self.lock();
        st.status = text.to_owned();
        st.status_sent = text.to_owned();
        st.status_at = Some(Instant::now());
        drop(st);
        self.send(&[NotifyState::Status(text)]);
    }

    /// The stop began: `STOPPING=1` (once) and the first timeout extension.
    pub fn stopping(&self, status: &str) {
        let mut st = self.lock();
        st.phase = Phase::Stopping;
        let first = !st.stopping_sent;
        st.stopping_sent = true;
        st.status = status.to_owned();
        st.status_sent = status.to_owned();
        st.status_at = Some(Instant::now());
        drop(st);
        if first {
            self.send(&[NotifyState::Stopping, NotifyState::Status(status)]);
            self.extend();
        } else {
            self.send(&[NotifyState::Status(status)]);
        }
    }

    fn extend(&self) {
        let usec = u32::try_from(EXTEND_BY.as_micros()).unwrap_or(u32::MAX);
        self.send(&[NotifyState::ExtendTimeoutUsec(usec)]);
    }

    /// One supervisor turn: pets the watchdog when alive, extends the stop timeout while
    /// stopping, and sends a status that was held back by the rate limit. Returns whether the
    /// watchdog was petted.
    pub fn supervise_once(&self, beats: &Beats, extend_due: bool) -> bool {
        let (phase, ready, pending) = {
            let mut st = self.lock();
            let pending = (st.status != st.status_sent
                && st.status_at.is_none_or(|t| t.elapsed() >= STATUS_EVERY))
            .then(|| {
                st.status_sent = st.status.clone();
                st.status_at = Some(Instant::now());
                st.status.clone()
            });
            (st.phase, st.ready_sent, pending)
        };
        if let Some(s) = pending {
            self.send(&[NotifyState::Status(&s)]);
        }
        let stale: Vec<(&str, Duration)> = match phase {
            Phase::Starting | Phase::Stopping => Vec::new(),
            Phase::Waiting => vec![("device wait loop", beats.waiting.age())],
            Phase::Recording => vec![
                ("reader", beats.reader.age()),
                ("pipeline", beats.pipeline.age()),
            ],
        }
        .into_iter()
        .filter(|(_, age)| *age >= self.stale_after)
        .collect();
        let alive = stale.is_empty();
        if phase == Phase::Stopping && extend_due {
            self.extend();
        }
        // The manager arms the watchdog at READY; before it there is nothing to pet.
        let pet = alive && (ready || phase == Phase::Stopping);
        if pet {
            self.send(&[NotifyState::Watchdog]);
        }
        let was_stale = std::mem::replace(&mut self.lock().stale, !alive);
        if !alive && !was_stale {
            let what: Vec<String> = stale
                .iter()
                .map(|(name, age)| format!("{name} beat {:.1} s ago", age.as_secs_f64()))
                .collect();
            let doing = match phase {
                Phase::Waiting => "waiting for the device",
                _ => "recording",
            };
            tracing::error!(
                "watchdog not petted while {doing}: {} (a loop is stuck)",
                what.join(", ")
            );
        } else if alive && was_stale {
            tracing::info!("watchdog petted again: every loop turns");
        }
        pet
    }

    /// The supervisor loop: runs until the returned future is dropped (at the end of the
    /// process's work). `watchdog` is the manager's interval (`WATCHDOG_USEC`); the loop turns
    /// at half of it, and at least once a second for the status and the timeout extensions.
    pub async fn supervise(self, beats: Beats, watchdog: Option<Duration>) {
        let period = watchdog
            .map(|w| (w / 2).min(Duration::from_secs(1)))
            .unwrap_or(Duration::from_secs(1))
            .max(Duration::from_millis(10));
        let mut tick = tokio::time::interval(period);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut last_extend = Instant::now();
        loop {
            tick.tick().await;
            let due = last_extend.elapsed() >= EXTEND_EVERY;
            if due && self.phase() == Phase::Stopping {
                last_extend = Instant::now();
            }
            self.supervise_once(&beats, due);
        }
    }
}

/// The manager's watchdog interval, when it set one for this process.
pub fn watchdog_interval() -> Option<Duration> {
    sd_notify::watchdog_enabled()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ready_comes_once_and_carries_the_status() {
        let s = Service::new(false);
        let beats = Beats::default();
        s.status("waiting for /dev/imu0 to appear");
        s.ready(&beats);
        s.ready(&beats);
        let sent = s.sent();
        assert_eq!(sent[0], "STATUS=waiting for /dev/imu0 to appear");
        assert_eq!(
            &sent[1..],
            ["READY=1", "STATUS=waiting for /dev/imu0 to appear"]
        );
        assert_eq!(s.phase(), Phase::Waiting);
        s.recording(&beats);
        assert_eq!(s.phase(), Phase::Recording);
    }

    #[test]
    fn statuses_are_rate_limited_and_the_latest_is_sent_later() {
        let s = Service::new(false);
        let beats = Beats::default();
        s.ready(&beats);
        s.status("pose 1/40");
        s.status("pose 2/40");
        s.status("pose 3/40");
        assert_eq!(s.sent(), ["READY=1", "STATUS=pose 1/40"]);
        // Within the second the held-back status waits.
        s.supervise_once(&beats, false);
        assert!(!s.sent().iter().any(|m| m == "STATUS=pose 3/40"));
        std::thread::sleep(STATUS_EVERY + Duration::from_millis(20));
        beats.waiting.beat();
        s.supervise_once(&beats, false);
        let sent = s.sent();
        assert!(sent.iter().any(|m| m == "STATUS=pose 3/40"), "{sent:?}");
        assert!(!sent.iter().any(|m| m == "STATUS=pose 2/40"), "{sent:?}");
    }

    #[test]
    fn the_watchdog_follows_the_beats_of_the_phase_not_the_data() {
        let stale = Duration::from_millis(40);
        let s = Service::new(false).with_stale_after(stale);
        let beats = Beats::default();
        // Not READY yet: nothing to pet, and nothing is stale while setting up.
        std::thread::sleep(stale + Duration::from_millis(10));
        assert!(!s.supervise_once(&beats, false));
        assert!(!s.lock().stale);
        // Waiting for the device: only the wait loop counts (no reader exists yet).
        s.ready(&beats);
        assert!(s.supervise_once(&beats, false));
        for _ in 0..3 {
            std::thread::sleep(Duration::from_millis(25));
            beats.waiting.beat();
            assert!(s.supervise_once(&beats, false));
        }
        std::thread::sleep(stale + Duration::from_millis(10));
        assert!(!s.supervise_once(&beats, false), "a stuck wait loop");
        // The port opens: the reader and the pipeline count, the wait loop no longer does.
        s.recording(&beats);
        assert!(s.supervise_once(&beats, false));
        for _ in 0..3 {
            std::thread::sleep(Duration::from_millis(25));
            beats.reader.beat();
            beats.pipeline.beat();
            assert!(s.supervise_once(&beats, false));
        }
        // A reader that stopped turning is not petted for, even with a live pipeline.
        std::thread::sleep(stale + Duration::from_millis(10));
        beats.pipeline.beat();
        assert!(!s.supervise_once(&beats, false));
        assert!(s.lock().stale);
        beats.reader.beat();
        assert!(s.supervise_once(&beats, false));
        assert!(!s.lock().stale);
        // While stopping the recording beats no longer matter.
        s.stopping("calibrating");
        std::thread::sleep(stale + Duration::from_millis(10));
        assert!(s.supervise_once(&beats, false));
        let pets = s.sent().iter().filter(|m| *m == "WATCHDOG=1").count();
        assert_eq!(pets, 10);
    }

    #[test]
    fn stopping_comes_before_any_extension_and_only_once() {
        let s = Service::new(false);
        let beats = Beats::default();
        s.ready(&beats);
        s.stopping("stopping: writing the files");
        s.stopping("calibrating");
        // Stopping: petted whatever the recording beats say, and extended when due.
        assert!(s.supervise_once(&beats, true));
        let sent = s.sent();
        let stop = sent.iter().position(|m| m == "STOPPING=1").unwrap();
        let first_ext = sent
            .iter()
            .position(|m| m.starts_with("EXTEND_TIMEOUT_USEC="))
            .unwrap();
        assert!(stop < first_ext, "{sent:?}");
        assert_eq!(sent.iter().filter(|m| *m == "STOPPING=1").count(), 1);
        assert_eq!(
            sent.iter()
                .filter(|m| m.starts_with("EXTEND_TIMEOUT_USEC="))
                .count(),
            2
        );
        assert!(sent.contains(&format!("EXTEND_TIMEOUT_USEC={}", EXTEND_BY.as_micros())));
    }
}
