//! The session's side of the watch socket: a listener on a Unix socket that hands every
//! watcher the session's state and lines ([`protocol`](super::protocol)).
//!
//! Invariants:
//! - The recorder never waits for a watcher. Its calls ([`Publisher::view`],
//!   [`Publisher::line`], ...) only replace or append under a lock held for the copy; the
//!   writing happens on a thread per watcher, and the accepting on a thread of its own.
//! - What a watcher can hold up is bounded: the session keeps the newest [`KEPT_EVENTS`] lines
//!   and notices in one ring shared by all watchers, and the newest view. A watcher's thread
//!   builds its next write from them only once its last write went through, so a watcher that
//!   reads slowly, or never, costs one pending write and its socket buffer; when it falls
//!   further behind than the ring, it gets a fresh full state (and the count of lines it
//!   missed) instead of what it missed.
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
/// How long the end waits for watchers to take the summary.
const END_FLUSH: Duration = Duration::from_secs(2);
/// How long a write to a watcher may block before the thread looks whether the session ended.
const WRITE_SLICE: Duration = Duration::from_secs(1);
/// How often an idle watcher's thread looks whether the watcher is still there.
const IDLE_CHECK: Duration = Duration::from_secs(1);

struct Inner {
    hello: Hello,
    view: View,
    view_seq: u64,
    /// `(event number, message)`, oldest first; lines and notices.
    events: VecDeque<(u64, Message)>,
    next_event: u64,
    next_line: u64,
    watchers: usize,
    end: Option<End>,
    /// The session is gone: watcher threads stop at once.
    closed: bool,
}

impl Inner {
    fn first_event(&self) -> u64 {
        self.events.front().map_or(self.next_event, |(n, _)| *n)
    }

    fn kept_lines(&self) -> Vec<Line> {
        self.events
            .iter()
            .filter_map(|(_, m)| match m {
                Message::Line(l) => Some(l.clone()),
                _ => None,
            })
            .collect()
    }

    fn push(&mut self, msg: Message) {
        self.events.push_back((self.next_event, msg));
        self.next_event += 1;
        while self.events.len() > KEPT_EVENTS {
            self.events.pop_front();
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
                events: VecDeque::new(),
                next_event: 0,
                next_line: 1,
                watchers: 0,
                end: None,
                closed: false,
            }),
            wake: Condvar::new(),
        });
        let s = Arc::clone(&shared);
        let accept = std::thread::Builder::new()
            .name("watch-accept".into())
            .spawn(move || accept_loop(&listener, &s))?;
        Ok(Self {
            shared,
            path: path.to_path_buf(),
            instance,
            accept: Some(accept),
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

    /// The live state is now `view`.
    pub fn view(&self, view: &View) {
        let mut g = self.shared.lock();
        if g.view != *view {
            g.view = view.clone();
            g.view_seq += 1;
            if g.watchers > 0 {
                self.shared.wake.notify_all();
            }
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
            g.end = Some(end);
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
    }
}

impl Drop for Publisher {
    fn drop(&mut self) {
        if !self.shared.lock().closed {
            self.close();
        }
    }
}

fn accept_loop(listener: &UnixListener, shared: &Arc<Shared>) {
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

fn admit(mut stream: UnixStream, shared: &Arc<Shared>) {
    let mut g = shared.lock();
    if g.watchers >= MAX_WATCHERS {
        drop(g);
        let m = Message::Refused {
            reason: format!(
                "{MAX_WATCHERS} watchers already follow this session, the most it takes: close one of them"
            ),
        };
        // A short line into an empty socket buffer: it fits; never wait for this watcher.
        let _ = stream.set_nonblocking(true);
        let _ = stream.write_all(m.to_line().as_bytes());
        return;
    }
    g.watchers += 1;
    drop(g);
    let s = Arc::clone(shared);
    let started = std::thread::Builder::new()
        .name("watcher".into())
        .spawn(move || {
            serve(stream, &s);
            s.lock().watchers -= 1;
            s.wake.notify_all();
        });
    if let Err(e) = started {
        tracing::debug!("watch socket: cannot start a watcher thread: {e}");
        shared.lock().watchers -= 1;
    }
}

/// Where a watcher is.
struct Cursor {
    event: u64,
    view: u64,
    line: u64,
    view_at: Instant,
}

/// Follow the session for one watcher until it ends or the watcher goes.
fn serve(stream: UnixStream, shared: &Shared) {
    let _ = stream.set_write_timeout(Some(WRITE_SLICE));
    let mut out = String::new();
    let mut at = {
        let g = shared.lock();
        out.push_str(&Message::Hello(g.hello.clone()).to_line());
        let at = Cursor {
            event: g.next_event,
            view: g.view_seq,
            line: g.next_line - 1,
            view_at: Instant::now(),
        };
        out.push_str(&state(&g, 0).to_line());
        at
    };
    loop {
        if !write_all(&stream, out.as_bytes(), shared) {
            return;
        }
        out.clear();
        let mut g = shared.lock();
        loop {
            if g.closed {
                return;
            }
            let events = g.next_event > at.event;
            let view = g.view_seq > at.view;
            let due = view && at.view_at.elapsed() >= REDRAW_INTERVAL;
            if events || due || g.end.is_some() {
                break;
            }
            let wait = if view {
                REDRAW_INTERVAL.saturating_sub(at.view_at.elapsed())
            } else {
                IDLE_CHECK
            };
            let (g2, timeout) = shared
                .wake
                .wait_timeout(g, wait)
                .unwrap_or_else(PoisonError::into_inner);
            g = g2;
            if timeout.timed_out() && !view {
                drop(g);
                if gone(&stream) {
                    return;
                }
                g = shared.lock();
            }
        }
        let ending = g.end.is_some();
        if at.event < g.first_event() {
            // Fell behind the ring: a fresh full state instead of what was lost.
            out.push_str(&state(&g, at.line).to_line());
            at.view = g.view_seq;
            at.view_at = Instant::now();
        } else {
            for (_, m) in g.events.iter().filter(|(n, _)| *n >= at.event) {
                out.push_str(&m.to_line());
            }
            if g.view_seq > at.view && (ending || at.view_at.elapsed() >= REDRAW_INTERVAL) {
                out.push_str(
                    &Message::View {
                        view: g.view.clone(),
                    }
                    .to_line(),
                );
                at.view = g.view_seq;
                at.view_at = Instant::now();
            }
        }
        at.event = g.next_event;
        at.line = g.next_line - 1;
        if let Some(end) = &g.end {
            out.push_str(&Message::End(end.clone()).to_line());
            drop(g);
            let _ = write_all(&stream, out.as_bytes(), shared);
            return;
        }
    }
}

/// The whole state for a watcher that has had the lines up to `known` (0: none).
fn state(g: &Inner, known: u64) -> Message {
    let lines = g.kept_lines();
    let first_kept = lines.first().map_or(g.next_line, |l| l.seq);
    Message::State {
        view: g.view.clone(),
        lines,
        missed: first_kept.saturating_sub(known + 1),
    }
}

/// Write all of `buf`, in slices of [`WRITE_SLICE`] so that a closed session is noticed; false
/// when the watcher is gone or the session closed.
fn write_all(mut stream: &UnixStream, mut buf: &[u8], shared: &Shared) -> bool {
    while !buf.is_empty() {
        match stream.write(buf) {
            Ok(0) => return false,
            Ok(n) => buf = &buf[n..],
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                if shared.lock().closed {
                    return false;
                }
            }
            Err(_) => return false,
        }
    }
    true
}

/// Whether the watcher closed its end (what it sent, if anything, is dropped).
fn gone(mut stream: &UnixStream) -> bool {
    if stream.set_nonblocking(true).is_err() {
        return true;
    }
    let mut buf = [0u8; 256];
    let gone = loop {
        match stream.read(&mut buf) {
            Ok(0) => break true,
            Ok(_) => continue,
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => break false,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(_) => break true,
        }
    };
    gone || stream.set_nonblocking(false).is_err()
}
