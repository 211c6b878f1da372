//! The session's side of the watch socket: a listener on a Unix socket that hands every
//! watcher the session's state and lines ([`protocol`](super::protocol)).
//!
//! Invariants:
//! - The recorder never waits for a watcher. Its calls ([`Publisher::view`],
//!   [`Publisher::line`], ...) only replace or append under a lock held for the copy. One
//!   thread accepts watchers; one thread (the broadcaster) writes to all of them, without ever
//!   blocking: each watcher's socket is non-blocking, and what does not fit waits in the
//!   watcher's own queue.
//! - Each queue is bounded ([`QUEUE_BYTES`]): a watcher that reads slowly, or never, loses the
//!   messages that do not fit and, once it reads again, gets a fresh full state (with the
//!   count of lines it missed) in their place. The session keeps its newest [`KEPT_EVENTS`]
//!   lines and notices, serialised once for every watcher, for watchers that attach late.
//! - The live view goes out at most every [`REDRAW_INTERVAL`], serialised once for all
//!   watchers: [`Publisher::view`] keeps the newest and publishes it when the interval has
//!   passed, [`Publisher::flush`] (the recorder's tick) publishes one held back, so the last
//!   state of a stream that went quiet reaches every watcher within two intervals. The
//!   broadcaster wakes only for something to send (and to retry a full socket, or once a second
//!   to see whether idle watchers are still there).
//! - At most [`MAX_WATCHERS`] watchers at once; the next one is told so and closed.
//! - Watchers only read: whatever a watcher sends is read and dropped, to notice a closed peer.
//! - The socket file is mode 0660 (set explicitly: the service's `UMask=0027` would give 0750,
//!   and connecting needs write permission); it is removed when the publisher is dropped.

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::os::unix::fs::PermissionsExt;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::protocol::{End, Hello, Line, Message};
use crate::recorder::display::REDRAW_INTERVAL;
use crate::session::view::View;

/// The most watchers at once.
pub const MAX_WATCHERS: usize = 16;
/// Lines and notices kept for watchers that attach late or fall behind.
pub const KEPT_EVENTS: usize = 64;
/// What may wait for one watcher beyond its socket's buffer; more is dropped and replaced by a
/// fresh full state.
pub const QUEUE_BYTES: usize = 64 * 1024;
/// How long the end waits for watchers to take the summary.
const END_FLUSH: Duration = Duration::from_secs(2);
/// How often the broadcaster retries a watcher whose socket was full.
const RETRY: Duration = Duration::from_millis(50);
/// How often an idle broadcaster looks whether its watchers are still there.
const IDLE_CHECK: Duration = Duration::from_secs(1);

struct Inner {
    hello: Hello,
    view: View,
    view_seq: u64,
    /// The newest view published to the watchers, `(view_seq, its line)`, and when.
    published: Option<(u64, Arc<str>)>,
    published_at: Option<Instant>,
    /// `(event number, the line of its message, the line's seq for a line)`, oldest first.
    events: VecDeque<(u64, Arc<str>, Option<Line>)>,
    next_event: u64,
    next_line: u64,
    /// Connected watchers, those waiting in `arrived` included.
    watchers: usize,
    /// Accepted, not yet taken by the broadcaster.
    arrived: Vec<UnixStream>,
    end: Option<End>,
    /// Something changed since the broadcaster last looked.
    dirty: bool,
    /// The session is gone: the threads stop at once.
    closed: bool,
}

impl Inner {
    /// Publish the newest view when it is not yet and `force` or the interval passed; whether
    /// it did (the broadcaster is to be woken).
    fn publish_view(&mut self, force: bool) -> bool {
        let behind = self
            .published
            .as_ref()
            .is_none_or(|(seq, _)| *seq < self.view_seq);
        let due = force
            || self
                .published_at
                .is_none_or(|t| t.elapsed() >= REDRAW_INTERVAL);
        if !behind || !due || self.watchers == 0 {
            return false;
        }
        let line = Message::View {
            view: self.view.clone(),
        }
        .to_line();
        self.published = Some((self.view_seq, Arc::from(line)));
        self.published_at = Some(Instant::now());
        self.dirty = true;
        true
    }

    fn first_event(&self) -> u64 {
        self.events.front().map_or(self.next_event, |(n, _, _)| *n)
    }

    fn kept_lines(&self) -> Vec<Line> {
        self.events
            .iter()
            .filter_map(|(_, _, l)| l.clone())
            .collect()
    }

    fn push(&mut self, msg: Message) {
        let line = match &msg {
            Message::Line(l) => Some(l.clone()),
            _ => None,
        };
        self.events
            .push_back((self.next_event, Arc::from(msg.to_line()), line));
        self.next_event += 1;
        while self.events.len() > KEPT_EVENTS {
            self.events.pop_front();
        }
        self.dirty = true;
    }

    /// The whole state for a watcher that has had the lines up to `known` (0: none).
    fn state(&self, known: u64) -> Message {
        let lines = self.kept_lines();
        let first_kept = lines.first().map_or(self.next_line, |l| l.seq);
        Message::State {
            view: self.view.clone(),
            lines,
            missed: first_kept.saturating_sub(known + 1),
        }
    }
}

struct Shared {
    inner: Mutex<Inner>,
    wake: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// A session's watch socket.
pub struct Publisher {
    shared: Arc<Shared>,
    path: PathBuf,
    instance: String,
    accept: Option<JoinHandle<()>>,
    broadcast: Option<JoinHandle<()>>,
}

impl Publisher {
    /// Listen on `path` (a socket left there by a session that ended without removing it is
    /// replaced; a live one is an `AddrInUse` error) with `hello` as the session's greeting.
    pub fn bind(path: &Path, hello: Hello) -> io::Result<Self> {
        let listener = match UnixListener::bind(path) {
            Ok(l) => l,
            Err(e) if e.kind() == io::ErrorKind::AddrInUse => {
                if UnixStream::connect(path).is_ok() {
                    return Err(e);
                }
                std::fs::remove_file(path)?;
                UnixListener::bind(path)?
            }
            Err(e) => return Err(e),
        };
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660))?;
        let instance = hello.instance.clone();
        let shared = Arc::new(Shared {
            inner: Mutex::new(Inner {
                hello,
                view: View::starting(""),
                view_seq: 0,
                published: None,
                published_at: None,
                events: VecDeque::new(),
                next_event: 0,
                next_line: 1,
                watchers: 0,
                arrived: Vec::new(),
                end: None,
                dirty: false,
                closed: false,
            }),
            wake: Condvar::new(),
        });
        let s = Arc::clone(&shared);
        let broadcast = std::thread::Builder::new()
            .name("watch-send".into())
            .spawn(move || broadcast(&s))?;
        let s = Arc::clone(&shared);
        let accept = std::thread::Builder::new()
            .name("watch-accept".into())
            .spawn(move || accept_loop(&listener, &s))?;
        Ok(Self {
            shared,
            path: path.to_path_buf(),
            instance,
            accept: Some(accept),
            broadcast: Some(broadcast),
        })
    }

    /// The socket's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The session's instance name.
    pub fn instance(&self) -> &str {
        &self.instance
    }

    /// Watchers connected now.
    pub fn watchers(&self) -> usize {
        self.shared.lock().watchers
    }

    /// The live state is now `view` (published now, or by a later call or [`Self::flush`]
    /// once the interval has passed).
    pub fn view(&self, view: &View) {
        let mut g = self.shared.lock();
        if g.view != *view {
            g.view = view.clone();
            g.view_seq += 1;
        }
        if g.publish_view(false) {
            self.shared.wake.notify_all();
        }
    }

    /// Publish a view held back by the interval, once it has passed (the recorder calls this
    /// on its clock's tick, samples or not).
    pub fn flush(&self) {
        let mut g = self.shared.lock();
        if g.publish_view(false) {
            self.shared.wake.notify_all();
        }
    }

    /// A permanent line.
    pub fn line(&self, text: &str) {
        let mut g = self.shared.lock();
        let seq = g.next_line;
        g.next_line += 1;
        g.push(Message::Line(Line {
            seq,
            text: text.to_string(),
        }));
        self.shared.wake.notify_all();
    }

    /// Hold `pose` is complete.
    pub fn hold_complete(&self, pose: usize) {
        let mut g = self.shared.lock();
        g.push(Message::HoldComplete { pose });
        self.shared.wake.notify_all();
    }

    /// The session ended: every watcher gets what it has not had yet, then `end`, then the
    /// socket closes. Waits up to two seconds for the watchers to take it (one that does not
    /// read is left behind).
    pub fn end(mut self, end: End) {
        {
            let mut g = self.shared.lock();
            g.publish_view(true);
            g.end = Some(end);
            g.dirty = true;
            self.shared.wake.notify_all();
        }
        let deadline = Instant::now() + END_FLUSH;
        let mut g = self.shared.lock();
        while g.watchers > 0 {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            g = self
                .shared
                .wake
                .wait_timeout(g, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
        drop(g);
        self.close();
    }

    fn close(&mut self) {
        self.shared.lock().closed = true;
        self.shared.wake.notify_all();
        // The accept thread waits in accept(): a connection wakes it, and it sees `closed`. When
        // none can be made (the file was removed under us), the thread is left waiting rather
        // than waited for.
        let woke = UnixStream::connect(&self.path).is_ok();
        let _ = std::fs::remove_file(&self.path);
        if let Some(t) = self.accept.take() {
            if woke {
                let _ = t.join();
            }
        }
        if let Some(t) = self.broadcast.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        if !self.shared.lock().closed {
            self.close();
        }
    }
}

fn accept_loop(listener: &UnixListener, shared: &Shared) {
    for conn in listener.incoming() {
        if shared.lock().closed {
            return;
        }
        match conn {
            Ok(stream) => admit(stream, shared),
            Err(e) => {
                // Out of descriptors, say: try again later rather than spin.
                tracing::debug!("watch socket: accept: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

fn admit(mut stream: UnixStream, shared: &Shared) {
    // Never wait for a watcher: every write to it is non-blocking.
    if stream.set_nonblocking(true).is_err() {
        return;
    }
    let mut g = shared.lock();
    if g.watchers >= MAX_WATCHERS {
        drop(g);
        let m = Message::Refused {
            reason: format!(
                "{MAX_WATCHERS} watchers already follow this session, the most it takes: close one of them"
            ),
        };
        // A short line into an empty socket buffer: it fits.
        let _ = stream.write_all(m.to_line().as_bytes());
        return;
    }
    g.watchers += 1;
    g.arrived.push(stream);
    g.dirty = true;
    shared.wake.notify_all();
}

/// One watcher, as the broadcaster follows it.
struct Watcher {
    stream: UnixStream,
    /// Lines waiting for room in the socket, each with the last permanent line it carries
    /// (`None`: none), the first one written up to `offset`.
    queue: VecDeque<(Arc<str>, Option<u64>)>,
    offset: usize,
    queued: usize,
    /// Messages were dropped from the queue: a fresh state is due.
    dropped: bool,
    event: u64,
    view: u64,
    /// The last permanent line queued (what the watcher will have once the queue is out).
    line: u64,
    /// The last permanent line written.
    written: u64,
    /// The end is queued: the watcher is done once its queue is empty.
    ending: bool,
}

impl Watcher {
    fn enqueue(&mut self, msg: Arc<str>, carries: Option<u64>) {
        if self.dropped {
            return;
        }
        if self.queued + msg.len() > QUEUE_BYTES && self.queue.len() > 1 {
            // Keep the message being written (its start is on the wire), drop the rest: the
            // watcher has the lines up to that one, and a fresh state follows.
            let keep = self.queue.pop_front();
            self.queue.clear();
            self.queue.extend(keep);
            self.queued = self.queue.iter().map(|(m, _)| m.len()).sum();
            self.line = self.written;
            if let Some(&(_, Some(seq))) = self.queue.front() {
                self.line = self.line.max(seq);
            }
            self.dropped = true;
            return;
        }
        if let Some(seq) = carries {
            self.line = self.line.max(seq);
        }
        self.queued += msg.len();
        self.queue.push_back((msg, carries));
    }

    /// Queue what the session said since this watcher's last turn.
    fn catch_up(&mut self, g: &Inner) {
        if (self.dropped && self.queue.len() <= 1) || self.event < g.first_event() {
            // Fell behind: a fresh full state in place of what was dropped.
            self.dropped = false;
            let known = self.line;
            self.enqueue(Arc::from(g.state(known).to_line()), Some(g.next_line - 1));
            self.view = g.view_seq;
            self.event = g.next_event;
        } else if !self.dropped {
            let from = self.event;
            for (_, msg, line) in g.events.iter().filter(|(n, _, _)| *n >= from) {
                self.enqueue(Arc::clone(msg), line.as_ref().map(|l| l.seq));
            }
            if let Some((seq, msg)) = g.published.as_ref().filter(|(seq, _)| *seq > self.view) {
                self.enqueue(Arc::clone(msg), None);
                self.view = *seq;
            }
            if !self.dropped {
                self.event = g.next_event;
            }
        }
        if let (Some(end), false, false) = (&g.end, self.ending, self.dropped) {
            self.enqueue(Arc::from(Message::End(end.clone()).to_line()), None);
            // Dropped with the rest when the queue was full: queued again after the fresh state.
            self.ending = !self.dropped;
        }
    }

    /// Write what fits without waiting; false when the watcher is gone (or done).
    fn send(&mut self) -> bool {
        while let Some((front, carries)) = self.queue.front() {
            match (&self.stream).write(&front.as_bytes()[self.offset..]) {
                Ok(0) => return false,
                Ok(n) => {
                    self.offset += n;
                    if self.offset == front.len() {
                        self.queued -= front.len();
                        if let Some(seq) = carries {
                            self.written = self.written.max(*seq);
                        }
                        self.queue.pop_front();
                        self.offset = 0;
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return true,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(_) => return false,
            }
        }
        !self.ending
    }

    /// Whether the watcher closed its end (what it sent, if anything, is dropped).
    fn gone(&self) -> bool {
        let mut buf = [0u8; 256];
        loop {
            match (&self.stream).read(&mut buf) {
                Ok(0) => return true,
                Ok(_) => continue,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return false,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => return true,
            }
        }
    }
}

/// The broadcaster: every watcher's writes, none of them blocking.
fn broadcast(shared: &Shared) {
    let mut ws: Vec<Watcher> = Vec::new();
    let mut last_check = Instant::now();
    loop {
        let mut g = shared.lock();
        // Sleep until there is something to send, or a full socket to retry.
        let retry = ws.iter().any(|w| !w.queue.is_empty());
        while !g.dirty && !g.closed {
            let wait = if retry { RETRY } else { IDLE_CHECK };
            let (g2, t) = shared
                .wake
                .wait_timeout(g, wait)
                .unwrap_or_else(PoisonError::into_inner);
            g = g2;
            if t.timed_out() {
                break;
            }
        }
        if g.closed {
            return;
        }
        g.dirty = false;
        for stream in g.arrived.drain(..).collect::<Vec<_>>() {
            let mut w = Watcher {
                stream,
                queue: VecDeque::new(),
                offset: 0,
                queued: 0,
                dropped: false,
                event: g.next_event,
                view: g.view_seq,
                line: 0,
                written: 0,
                ending: false,
            };
            w.enqueue(Arc::from(Message::Hello(g.hello.clone()).to_line()), None);
            w.enqueue(Arc::from(g.state(0).to_line()), Some(g.next_line - 1));
            ws.push(w);
        }
        for w in &mut ws {
            w.catch_up(&g);
        }
        drop(g);
        let check = last_check.elapsed() >= IDLE_CHECK;
        if check {
            last_check = Instant::now();
        }
        let before = ws.len();
        ws.retain_mut(|w| w.send() && !(check && w.gone()));
        if ws.len() != before {
            let mut g = shared.lock();
            g.watchers -= before - ws.len();
            shared.wake.notify_all();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::socket::client::{Connection, Next};
    use crate::session::socket::WatchError;
    use std::os::unix::fs::PermissionsExt;

    fn publisher(dir: &Path) -> Publisher {
        Publisher::bind(&dir.join("watch.sock"), Hello::new("imu0", "/dev/imu0", 7)).expect("bind")
    }

    /// Messages until (and with) the first one `stop` accepts.
    fn read_until(c: &mut Connection, stop: impl Fn(&Message) -> bool) -> Vec<Message> {
        let mut got = Vec::new();
        loop {
            match c.read().expect("read") {
                Next::Message(m, _) => {
                    let done = stop(&m);
                    got.push(*m);
                    if done {
                        return got;
                    }
                }
                Next::Quiet => {}
                Next::Closed => panic!(
                    "closed before the end, after {} messages, the last {:?}",
                    got.len(),
                    got.last()
                ),
            }
        }
    }

    /// Every line in order, or a fresh state that counts the ones missed: never a silent gap.
    /// The last line's number, and how many times lines were missed.
    fn no_silent_gap(got: &[Message]) -> (u64, usize) {
        let (mut seq, mut resyncs) = (0, 0);
        for m in got {
            match m {
                Message::Line(l) => {
                    assert_eq!(l.seq, seq + 1, "lines in order");
                    seq = l.seq;
                }
                Message::State { lines, missed, .. } => {
                    let first = lines.first().map_or(seq + 1, |l| l.seq.max(seq + 1));
                    assert_eq!(*missed, first - seq - 1, "the count of lines not sent");
                    resyncs += usize::from(*missed > 0);
                    seq = lines.last().map_or(seq, |l| l.seq.max(seq));
                }
                _ => {}
            }
        }
        (seq, resyncs)
    }

    fn view(status: &str) -> View {
        View::starting(status)
    }

    #[test]
    fn a_watcher_gets_the_state_then_lines_views_and_the_end_in_order() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = publisher(dir.path());
        let mode = std::fs::metadata(p.path())
            .expect("socket")
            .permissions()
            .mode();
        assert_eq!(mode & 0o777, 0o660, "group members must be able to connect");
        p.view(&view("opening /dev/imu0"));
        p.line("before the watcher");
        let mut c = Connection::open(p.path()).expect("connect");
        assert_eq!(c.hello.instance, "imu0");
        assert_eq!(c.hello.port, "/dev/imu0");
        // Attaching mid-session: the whole current state at once.
        match c.read().expect("state") {
            Next::Message(m, _) => match *m {
                Message::State {
                    view,
                    lines,
                    missed,
                } => {
                    assert_eq!(view.status, "opening /dev/imu0");
                    assert_eq!(
                        lines,
                        [Line {
                            seq: 1,
                            text: "before the watcher".into()
                        }]
                    );
                    assert_eq!(missed, 0);
                }
                other => panic!("expected the state, got {other:?}"),
            },
            other => panic!("expected the state, got {other:?}"),
        }
        p.line("pose 1/40 captured");
        p.hold_complete(1);
        p.view(&view("pose 2/40"));
        p.line("pose 2/40 captured");
        let path = p.path().to_path_buf();
        let ender = std::thread::spawn(move || {
            p.end(End {
                summary: vec!["recording: 12 samples".into()],
                exit_status: 0,
                error: None,
            })
        });
        let got = read_until(&mut c, |m| matches!(m, Message::End(_)));
        ender.join().expect("end");
        let lines: Vec<&str> = got
            .iter()
            .filter_map(|m| match m {
                Message::Line(l) => Some(l.text.as_str()),
                _ => None,
            })
            .collect();
        assert_eq!(lines, ["pose 1/40 captured", "pose 2/40 captured"]);
        assert!(got.contains(&Message::HoldComplete { pose: 1 }));
        // The newest view reaches the watcher before the end, however soon the end comes.
        let last_view = got.iter().rev().find_map(|m| match m {
            Message::View { view } => Some(view.status.clone()),
            _ => None,
        });
        assert_eq!(last_view.as_deref(), Some("pose 2/40"));
        assert!(
            matches!(got.last(), Some(Message::End(e)) if e.summary == ["recording: 12 samples"])
        );
        assert!(matches!(c.read().expect("eof"), Next::Closed));
        assert!(!path.exists(), "the socket is removed at the end");
    }

    #[test]
    fn a_live_socket_is_not_taken_over_and_a_dead_one_is() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = publisher(dir.path());
        let e = Publisher::bind(p.path(), Hello::new("imu0", "/dev/imu0", 7))
            .err()
            .expect("a second session on a live socket");
        assert_eq!(e.kind(), io::ErrorKind::AddrInUse);
        // A socket file nobody listens on (a session killed with SIGKILL leaves one).
        let stale = dir.path().join("stale.sock");
        drop(UnixListener::bind(&stale).expect("bind"));
        assert!(stale.exists());
        let q = Publisher::bind(&stale, Hello::new("imu1", "/dev/imu1", 7)).expect("replaced");
        let c = Connection::open(q.path()).expect("connect");
        assert_eq!(c.hello.instance, "imu1");
    }

    #[test]
    fn the_watcher_after_the_most_is_refused_with_a_reason() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = publisher(dir.path());
        let mut held = Vec::new();
        for _ in 0..MAX_WATCHERS {
            held.push(Connection::open(p.path()).expect("room"));
        }
        match Connection::open(p.path()) {
            Err(WatchError::Refused { reason, .. }) => {
                assert!(reason.contains("16 watchers"), "{reason}")
            }
            Err(e) => panic!("expected a refusal, got {e}"),
            Ok(_) => panic!("expected a refusal, got a connection"),
        }
        // A watcher that leaves makes room (its thread notices within a second).
        held.pop();
        let mut admitted = None;
        for _ in 0..50 {
            match Connection::open(p.path()) {
                Ok(c) => {
                    admitted = Some(c);
                    break;
                }
                Err(WatchError::Refused { .. }) => std::thread::sleep(Duration::from_millis(100)),
                Err(e) => panic!("{e}"),
            }
        }
        assert!(
            admitted.is_some(),
            "the slot of a watcher that left is free again"
        );
        assert!(p.watchers() <= MAX_WATCHERS);
    }

    #[test]
    fn a_watcher_that_never_reads_holds_nothing_up_and_gets_a_fresh_state_later() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = publisher(dir.path());
        let mut stuck = Connection::open(p.path()).expect("connect");
        let mut reading = Connection::open(p.path()).expect("connect");
        // Far more than a socket buffer holds: the publisher's calls return all the same.
        let long = "x".repeat(200);
        let n: u64 = 5_000;
        let reader =
            std::thread::spawn(move || read_until(&mut reading, |m| matches!(m, Message::End(_))));
        for k in 0..n {
            p.line(&format!("{k} {long}"));
            p.view(&view(&format!("view {k}")));
        }
        let ender = std::thread::spawn(move || {
            p.end(End {
                summary: Vec::new(),
                exit_status: 0,
                error: None,
            })
        });
        // The stuck watcher reads now: what its socket buffer held, then fresh full states in
        // place of what it fell behind by, then the newest lines and the end.
        let stuck_got = read_until(&mut stuck, |m| matches!(m, Message::End(_)));
        ender.join().expect("end");
        let (last, resyncs) = no_silent_gap(&stuck_got);
        assert_eq!(last, n, "the stuck watcher ends with the last line");
        assert!(resyncs > 0, "it fell behind and was told so");
        let (last, _) = no_silent_gap(&reader.join().expect("reader"));
        assert_eq!(last, n, "the reading watcher ends with the last line");
    }
}
