//! The four views of a session's one state ([`View`]): the terminal display (or plain lines
//! without a terminal), the log, the service manager's `STATUS=`, and the watch socket.
//!
//! Nothing here decides what to say: the tracker sets the view and says the notes; this draws
//! and sends them, each view in its own form, so the views cannot disagree.
//!
//! Invariants: every note goes to the socket iff it goes to a terminal, in the same order, and
//! every live state drawn on the terminal is the one the socket sends (the terminal display and
//! `watch` render the same `lines`, `guide` and `alert`). Nothing here blocks: the display
//! switches itself off on a write error, the socket hands off to its own threads.

use std::io::Stdout;
use std::time::Instant;

use super::socket::{End, Publisher};
use super::view::{Device, Note, Plain, Stage, View};
use crate::daemon::notify::Service;
use crate::recorder::display::{self, Display};

/// Where a session's state goes.
pub struct Outlets {
    display: Display<Stdout>,
    service: Service,
    socket: Option<Publisher>,
    view: View,
    /// Ring the terminal's bell when a hold is complete.
    bell: bool,
    /// Without a terminal: the stage whose summary was last written.
    logged: Option<Stage>,
}

impl Outlets {
    /// On standard output (a terminal or not), `service` and, when it could be opened,
    /// `socket`.
    pub fn new(service: Service, socket: Option<Publisher>, bell: bool) -> Self {
        Self {
            display: Display::stdout(),
            service,
            socket,
            view: View::starting(""),
            bell,
            logged: None,
        }
    }

    pub fn view_mut(&mut self) -> &mut View {
        &mut self.view
    }

    pub fn service(&self) -> &Service {
        &self.service
    }

    /// The session's instance name and socket, when it publishes one.
    pub fn watch_socket(&self) -> Option<(&str, &std::path::Path)> {
        self.socket.as_ref().map(|s| (s.instance(), s.path()))
    }

    /// A status line sent at once ("opening /dev/imu0", "device unplugged, waiting").
    pub fn status_now(&mut self, status: &str) {
        self.view.status = status.to_string();
        self.service.status_now(status);
        self.send_view();
    }

    /// Waiting for the device: `headline` ("waiting for /dev/imu0 to appear") is the status,
    /// `why` the open's last word on it.
    pub fn waiting(&mut self, headline: &str, why: &str) {
        self.view.stage = Stage::Waiting;
        self.view.device = Device::NotOpen;
        self.view.lines = vec![headline.to_string(), why.to_string()];
        self.view.status = headline.to_string();
        self.service.status_now(headline);
        self.send_view();
    }

    /// The port is open.
    pub fn opened(&mut self) {
        self.view.device = Device::Open;
        self.send_view();
    }

    /// A permanent line.
    pub fn note(&mut self, n: Note) {
        if self.display.is_terminal() {
            if n.terminal {
                self.display.message(&n.text);
            }
        } else {
            match n.plain {
                Plain::Stdout => self.display.message(&n.text),
                Plain::Info => tracing::info!("{}", n.text),
                Plain::Warn => tracing::warn!("{}", n.text),
                Plain::Nothing => {}
            }
        }
        if n.terminal {
            if let Some(s) = &self.socket {
                s.line(&n.text);
            }
        }
    }

    /// Hold `pose` is complete: the bell, when asked for, and the watchers' bells.
    pub fn hold_complete(&mut self, pose: usize) {
        if self.bell {
            self.display.bell();
        }
        if let Some(s) = &self.socket {
            s.hold_complete(pose);
        }
    }

    /// Draw the view: on a terminal its lines; otherwise `summary` as a line when the stage
    /// changed. `STATUS=` at once with `now_status`, else paced by the service.
    pub fn show(&mut self, summary: &str, now: Instant, now_status: bool) {
        let v = &self.view;
        if self.display.is_terminal() {
            self.display.set_guide(v.guide.clone());
            self.display.set_alert(v.alert.as_deref());
            self.display.show(&v.lines, now);
        } else if self.logged != Some(v.stage)
            && !matches!(v.stage, Stage::Starting | Stage::Waiting | Stage::NoSample)
        {
            self.logged = Some(v.stage);
            self.display.message(summary);
        }
        if now_status {
            self.service.status_now(&v.status);
        } else {
            self.service.status(&v.status);
        }
        self.send_view();
    }

    /// The status line alone (the display unchanged).
    pub fn status(&mut self, status: &str) {
        self.view.status = status.to_string();
        self.service.status(status);
        self.send_view();
    }

    /// Redraw what the terminal's pacing held back, at the terminal's current width, and send
    /// the watchers a view their pacing held back.
    pub fn tick(&mut self, now: Instant) {
        if let Some(s) = &self.socket {
            s.flush();
        }
        if self.display.is_terminal() {
            if let Some(c) = display::terminal_columns() {
                self.display.set_columns(c);
            }
            self.display.tick(now);
        }
    }

    /// The stop: `STOPPING=1` (once) with `status`.
    pub fn stopping(&mut self, stage: Stage, status: &str) {
        self.view.stage = stage;
        self.view.status = status.to_string();
        self.service.stopping(status);
        self.send_view();
    }

    /// End the terminal's live lines (the summary follows below them).
    pub fn finish_display(&mut self) {
        self.display.finish();
    }

    /// The session is over: the final status, and the end to every watcher.
    pub fn end(mut self, status: &str, end: End) {
        self.display.finish();
        self.service.status_now(status);
        self.view.status = status.to_string();
        self.send_view();
        if let Some(s) = self.socket.take() {
            s.end(end);
        }
    }

    fn send_view(&self) {
        if let Some(s) = &self.socket {
            s.view(&self.view);
        }
    }
}
