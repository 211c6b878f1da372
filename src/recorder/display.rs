//! The terminal display of a recording session: pure rendering of a [`Status`] and a thin
//! writer that redraws it in place.
//!
//! # On a terminal
//!
//! Two status lines, and below them the guided session's lines ([`Display::set_guide`]: the
//! live accuracy, the next pose) and a lasting alert, are redrawn in place, at most every
//! [`REDRAW_INTERVAL`] (the wall clock passed to
//! [`Display::update`] only paces redraws; nothing else here reads a clock). The terminal stays
//! in its normal (cooked) mode, so Ctrl-C remains a signal: the redraw uses only a carriage
//! return, cursor-up (`ESC [ n A`) and clear-to-end-of-screen (`ESC [ J`). Lines are cut to the
//! terminal width (default 80 columns) so that nothing wraps, which would break cursor-up. The
//! cursor is never hidden. [`Display::event`] prints a permanent line (a captured pose, a
//! warning) above the live lines. Before the first sample, [`Display::show`] draws other live
//! lines in the same place: [`no_sample_lines`], the diagnosis of bytes that decode to nothing
//! (what they look like on the first line, the option to try on the second).
//!
//! # Not a terminal (a pipe, a file, the journal)
//!
//! No escape codes and no redraws: a line when the phase changes, and a line per event.
//! [`Display::show`] draws nothing there: the caller logs the diagnosis as one line. Under
//! systemd, `Status::summary()` is the `STATUS=` string.
//!
//! # Failure
//!
//! Any write error (EIO from a terminal closed after SIGHUP, EPIPE from a pipe into `head`)
//! switches the display off silently: every later call does nothing, nothing is returned to the
//! caller, nothing panics, and the recording goes on. [`Display::finish`] (also run on drop)
//! ends the live lines with a newline so the shell prompt starts on a fresh line.

use std::fmt::Write as _;
use std::io::{self, IsTerminal, Write};
use std::time::{Duration, Instant};

use crate::recorder::poses::{Event, Phase, Status, Step};
use crate::wire::diagnose::grouped;
use crate::wire::Diagnosis;

/// Shortest time between two redraws of the live lines.
pub const REDRAW_INTERVAL: Duration = Duration::from_millis(100);
/// Terminal width assumed unless told otherwise.
pub const DEFAULT_COLUMNS: usize = 80;

/// The prompt: what to do now.
pub fn headline(status: &Status) -> String {
    match status.phase {
        Phase::Warmup => status.summary(),
        Phase::InitialStill => match status.seconds_left {
            Some(s) => format!("hold still: {:.0} s left", s.ceil()),
            None if status.initial_restarts > 0 => format!(
                "moved: hold still, the {:.0} s start again",
                status.t_init_s
            ),
            None => format!("hold still for {:.0} s", status.t_init_s),
        },
        Phase::Poses => match (status.step, status.seconds_left) {
            (Step::Hold, Some(_)) => status.summary(),
            _ => {
                // Any angle: turns of up to 180 deg cost the calibration nothing (the figures
                // are in `calib::quality`'s module docs); only a clipped gyroscope does, and
                // the pose's warning says so.
                let mut s = format!(
                    "pose {}/{}: rotate to a new orientation (any angle)",
                    status.current_pose(),
                    status.target
                );
                if let Some(deg) = status.rotation_now_deg.filter(|d| *d >= 5.0) {
                    let _ = write!(s, ", ~{deg:.0} deg so far");
                }
                s
            }
        },
        Phase::Done if status.should_stop => format!("done: {} poses, stopping", status.poses),
        Phase::Done => format!(
            "done: {} poses: stop with Ctrl-C, or add more",
            status.poses
        ),
    }
}

/// The detail line: still or moving, the last pose, coverage, the last warning.
pub fn detail(status: &Status) -> String {
    let mut parts: Vec<String> = Vec::new();
    parts.push(
        match status.still_now {
            Some(true) => "still",
            Some(false) => "moving",
            None => "measuring",
        }
        .to_string(),
    );
    if let Some(r) = status.rate_hz {
        parts.push(format!("{r:.0} Hz"));
    }
    if matches!(status.phase, Phase::Poses | Phase::Done) {
        if let Some(p) = &status.last_pose {
            match p.rotation {
                Some(r) => parts.push(format!("pose {}: {r}", p.number)),
                None => parts.push(format!("pose {} captured", p.number)),
            }
        }
        match status.coverage {
            Some(c) => parts.push(c.to_string()),
            None => parts.push("coverage: known after a few poses".to_string()),
        }
        if let Some(w) = status.last_pose.as_ref().and_then(|p| p.warnings.first()) {
            parts.push(format!("warning: {w}"));
        }
    }
    parts.join(" | ")
}

/// The lines drawn on a terminal.
pub fn terminal_lines(status: &Status) -> [String; 2] {
    [headline(status), detail(status)]
}

/// The live lines while bytes arrive for `for_s` seconds (`bytes` of them) and none is a sample:
/// what they look like, then what to try and, when it fits in [`DEFAULT_COLUMNS`], how long it
/// has been.
///
/// ```
/// use imu_dumper::recorder::display::no_sample_lines;
/// use imu_dumper::wire::{decoder, sniff::Sniffer, Diagnosis, WireFormat, WitmotionConfig};
/// let format = WireFormat::Witmotion(WitmotionConfig::default());
/// let bytes = "5,1,2,3,4,5,6\n".repeat(100);
/// let mut s = Sniffer::new();
/// s.feed(bytes.as_bytes());
/// let mut d = decoder(&format);
/// d.feed(bytes.as_bytes(), &mut Vec::new());
/// let why = Diagnosis::new(&format, d.stats(), &s);
/// assert_eq!(
///     no_sample_lines(&why, 1.04, 1400),
///     [
///         "the stream looks like text lines (7 numbers a line)",
///         "try --format text --columns ax,ay,az,gx,gy,gz,_ | no sample in 1 s, 1,400 bytes",
///     ]
/// );
/// ```
pub fn no_sample_lines(diagnosis: &Diagnosis, for_s: f64, bytes: u64) -> [String; 2] {
    let waited = format!("no sample in {for_s:.0} s, {} bytes", grouped(bytes));
    let second = match diagnosis.advice() {
        Some(a) if a.chars().count() + 3 + waited.len() < DEFAULT_COLUMNS => {
            format!("{a} | {waited}")
        }
        Some(a) => a,
        None => waited,
    };
    [diagnosis.finding(), second]
}

/// Cut `line` to at most `columns - 1` characters (the last column is left free: writing into
/// it makes some terminals wrap).
fn fit(line: &str, columns: usize) -> &str {
    let max = columns.max(2) - 1;
    match line.char_indices().nth(max) {
        Some((i, _)) => &line[..i],
        None => line,
    }
}

/// A status display on any writer: redrawn in place on a terminal, log lines otherwise.
///
/// ```
/// use imu_dumper::recorder::display::Display;
/// let mut out = Vec::new();
/// {
///     let mut d = Display::new(&mut out, false);
///     d.message("port opened");
/// }
/// assert_eq!(out, b"port opened\n");
/// ```
pub struct Display<W: Write> {
    out: W,
    /// Redraw in place (else: plain log lines).
    terminal: bool,
    /// Off after the first write error.
    active: bool,
    columns: usize,
    /// Wall time of the last redraw.
    last_draw: Option<Instant>,
    /// Live lines on screen now (0: none).
    drawn: usize,
    /// The lines on screen, to skip identical redraws and to redraw after an event.
    shown: Vec<String>,
    /// Lines held back by the rate limit, drawn by the next redraw or `finish`.
    pending: Option<Vec<String>>,
    /// Plain mode: the phase last logged.
    logged_phase: Option<Phase>,
    /// A fault that lasts (crash protection off, ...): a live line on a terminal until
    /// cleared, below all others. Plain mode has the log for it.
    alert: Option<String>,
    /// The guided session's lines (the live accuracy, the next pose, the gravity map), below
    /// the two status lines on a terminal until replaced. Plain mode: the caller logs them.
    guide: Vec<String>,
    finished: bool,
}

impl Display<io::Stdout> {
    /// On standard output, redrawing in place when it is a terminal, cut to its width.
    pub fn stdout() -> Self {
        let out = io::stdout();
        let terminal = out.is_terminal();
        let d = Display::new(out, terminal);
        match terminal_columns() {
            Some(c) if terminal => d.with_columns(c),
            _ => d,
        }
    }
}

/// The width of the terminal on standard output, when it is one and says.
pub fn terminal_columns() -> Option<usize> {
    use std::os::fd::AsRawFd;
    let mut ws = nix::libc::winsize {
        ws_row: 0,
        ws_col: 0,
        ws_xpixel: 0,
        ws_ypixel: 0,
    };
    // SAFETY: TIOCGWINSZ writes one `winsize` into the struct we pass, on our own descriptor;
    // nothing else is read or written.
    let r = unsafe {
        nix::libc::ioctl(
            io::stdout().as_raw_fd(),
            nix::libc::TIOCGWINSZ,
            &mut ws as *mut nix::libc::winsize,
        )
    };
    (r == 0 && ws.ws_col > 0).then_some(usize::from(ws.ws_col))
}

impl<W: Write> Display<W> {
    pub fn new(out: W, is_terminal: bool) -> Self {
        Self {
            out,
            terminal: is_terminal,
            active: true,
            columns: DEFAULT_COLUMNS,
            last_draw: None,
            drawn: 0,
            shown: Vec::new(),
            pending: None,
            logged_phase: None,
            alert: None,
            guide: Vec::new(),
            finished: false,
        }
    }

    /// Show `alert` below the live lines until it is cleared with `None` (a terminal only; the
    /// next redraw shows the change).
    pub fn set_alert(&mut self, alert: Option<&str>) {
        if self.alert.as_deref() != alert {
            self.alert = alert.map(str::to_owned);
            // The next update redraws at once (its lines differ from those shown).
            self.last_draw = None;
        }
    }

    /// Show `lines` below the two status lines (a terminal only; the next redraw shows them).
    pub fn set_guide(&mut self, lines: Vec<String>) {
        if lines != self.guide {
            self.guide = lines;
            self.last_draw = None;
        }
    }

    /// The terminal bell (a terminal only): time to turn to the next pose.
    pub fn bell(&mut self) {
        if self.active && self.terminal {
            self.write_str("\x07");
        }
    }

    /// The terminal's width, when known.
    pub fn with_columns(mut self, columns: usize) -> Self {
        self.set_columns(columns);
        self
    }

    /// The terminal's width changed (a resized window): the next redraw cuts to it.
    pub fn set_columns(&mut self, columns: usize) {
        let columns = columns.max(20);
        if columns != self.columns {
            self.columns = columns;
            self.last_draw = None;
            // Held-back lines were cut to the old width; the next update replaces them.
            self.pending = None;
        }
    }

    /// Draw what the pacing held back, once [`REDRAW_INTERVAL`] has passed since the last
    /// redraw (a quiet stream: no update would come to draw it).
    pub fn tick(&mut self, now: Instant) {
        if !self.active || !self.terminal {
            return;
        }
        let due = self.last_draw.is_none_or(|t| {
            now.checked_duration_since(t)
                .is_none_or(|d| d >= REDRAW_INTERVAL)
        });
        if !due {
            return;
        }
        if let Some(lines) = self.pending.take() {
            self.last_draw = Some(now);
            if self.drawn > 0 && lines == self.shown {
                return;
            }
            let mut buf = self.home();
            buf.push_str(&lines.join("\n"));
            self.shown = lines;
            if self.write_str(&buf) {
                self.drawn = self.shown.len();
            }
        }
    }

    /// False once a write failed: the display is off for good.
    pub fn is_active(&self) -> bool {
        self.active
    }

    pub fn is_terminal(&self) -> bool {
        self.terminal
    }

    pub fn get_ref(&self) -> &W {
        &self.out
    }

    /// Show `status`. On a terminal: redraw if `REDRAW_INTERVAL` has passed since the last
    /// redraw (otherwise it is kept for the next one). Otherwise: a line when the phase changed.
    pub fn update(&mut self, status: &Status, now: Instant) {
        if !self.active {
            return;
        }
        self.finished = false;
        if !self.terminal {
            if self.logged_phase != Some(status.phase) {
                self.logged_phase = Some(status.phase);
                let line = status.summary();
                self.write_str(&format!("{line}\n"));
            }
            return;
        }
        self.draw_live(&terminal_lines(status), now);
    }

    /// Show `lines` as the live lines on a terminal, paced and redrawn as [`Display::update`]
    /// does (the next `update` replaces them). Nothing without a terminal: the caller logs.
    pub fn show(&mut self, lines: &[String], now: Instant) {
        if !self.active || !self.terminal {
            return;
        }
        self.finished = false;
        self.draw_live(lines, now);
    }

    fn draw_live(&mut self, lines: &[String], now: Instant) {
        let lines: Vec<String> = lines
            .iter()
            .chain(&self.guide)
            .chain(self.alert.as_ref())
            .map(|l| fit(l, self.columns).to_string())
            .collect();
        let due = self.last_draw.is_none_or(|t| {
            now.checked_duration_since(t)
                .is_none_or(|d| d >= REDRAW_INTERVAL)
        });
        if !due {
            self.pending = Some(lines);
            return;
        }
        self.pending = None;
        self.last_draw = Some(now);
        if self.drawn > 0 && lines == self.shown {
            return;
        }
        let mut buf = self.home();
        buf.push_str(&lines.join("\n"));
        self.shown = lines;
        if self.write_str(&buf) {
            self.drawn = self.shown.len();
        }
    }

    /// A permanent line: an event (a captured pose, a restart, a warning).
    pub fn event(&mut self, event: &Event) {
        self.message(&event.to_string());
    }

    /// A permanent line of any text (e.g. "device unplugged, waiting"). On a terminal it goes
    /// above the live lines, which are redrawn below it.
    pub fn message(&mut self, line: &str) {
        if !self.active {
            return;
        }
        if !self.terminal {
            self.write_str(&format!("{line}\n"));
            return;
        }
        let mut buf = self.home();
        buf.push_str(line);
        buf.push('\n');
        if let Some(p) = self.pending.take() {
            self.shown = p;
        }
        let live = self.shown.join("\n");
        buf.push_str(&live);
        let had = !self.shown.is_empty();
        if self.write_str(&buf) {
            self.drawn = if had { self.shown.len() } else { 0 };
        }
    }

    /// Leave the terminal as it was: draw what the rate limit held back, end the live lines with
    /// a newline, flush. Safe to call more than once; also run on drop.
    pub fn finish(&mut self) {
        if self.finished || !self.active {
            self.finished = true;
            return;
        }
        self.finished = true;
        if self.terminal {
            if let Some(lines) = self.pending.take() {
                if lines != self.shown || self.drawn == 0 {
                    let mut buf = self.home();
                    buf.push_str(&lines.join("\n"));
                    self.shown = lines;
                    if self.write_str(&buf) {
                        self.drawn = self.shown.len();
                    }
                }
            }
            if self.drawn > 0 {
                self.drawn = 0;
                self.write_str("\n");
            }
        } else {
            self.write_str("");
        }
    }

    /// Escape sequence that moves to the start of the first live line and clears to the end of
    /// the screen.
    fn home(&self) -> String {
        let mut s = String::new();
        if self.drawn > 1 {
            let _ = write!(s, "\x1b[{}A", self.drawn - 1);
        }
        s.push_str("\r\x1b[J");
        s
    }

    /// Write and flush; on any error switch off for good. Returns whether it worked.
    fn write_str(&mut self, s: &str) -> bool {
        if !self.active {
            return false;
        }
        let res = self
            .out
            .write_all(s.as_bytes())
            .and_then(|()| self.out.flush());
        if res.is_err() {
            self.active = false;
            self.drawn = 0;
        }
        res.is_ok()
    }
}

impl<W: Write> Drop for Display<W> {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::poses::{AngleSource, Coverage, Pose, Rotation, Warning};
    use std::cell::RefCell;
    use std::rc::Rc;

    fn status(phase: Phase) -> Status {
        Status {
            t_s: 12.0,
            phase,
            step: Step::Rotate,
            seconds_left: None,
            t_init_s: 50.0,
            poses: 0,
            target: 40,
            done_poses: 42,
            still_now: Some(true),
            initial_restarts: 0,
            rotation_now_deg: None,
            last_pose: None,
            coverage: None,
            warnings_total: 0,
            rate_hz: Some(200.0),
            done: false,
            should_stop: false,
        }
    }

    fn pose(number: usize, deg: f64, warnings: Vec<Warning>) -> Pose {
        Pose {
            number,
            target: 40,
            t_s: 100.0,
            hold_s: 3.0,
            gravity_dir: None,
            rotation: Some(Rotation {
                deg,
                source: AngleSource::Gyroscope,
            }),
            turn_body: None,
            warnings,
            done: false,
        }
    }

    fn coverage(axes: [bool; 6], min_eig: f64) -> Coverage {
        Coverage {
            eigenvalues: [min_eig, 0.3, 0.4],
            axes,
        }
    }

    #[test]
    fn each_phase_renders_as_documented() {
        let mut st = status(Phase::Warmup);
        st.seconds_left = Some(11.2);
        assert_eq!(
            terminal_lines(&st),
            ["warm-up: 12 s left", "still | 200 Hz"]
        );
        assert_eq!(st.summary(), "warm-up: 12 s left");

        let mut st = status(Phase::InitialStill);
        st.seconds_left = Some(41.3);
        assert_eq!(
            terminal_lines(&st),
            ["hold still: 42 s left", "still | 200 Hz"]
        );
        assert_eq!(st.summary(), "initial still period: 42 s left");
        st.seconds_left = None;
        st.still_now = Some(false);
        st.initial_restarts = 1;
        assert_eq!(
            terminal_lines(&st),
            ["moved: hold still, the 50 s start again", "moving | 200 Hz"]
        );
        assert_eq!(
            st.summary(),
            "initial still period: moving, hold still for 50 s"
        );

        let mut st = status(Phase::Poses);
        st.poses = 16;
        st.still_now = Some(false);
        st.rotation_now_deg = Some(35.4);
        st.last_pose = Some(pose(16, 72.2, vec![]));
        st.coverage = Some(coverage([true, true, true, true, true, false], 0.21));
        assert_eq!(
            terminal_lines(&st),
            [
                "pose 17/40: rotate to a new orientation (any angle), ~35 deg so far",
                "moving | 200 Hz | pose 16: ~72 deg | 5/6 axes up, spread 0.21 (still to point up: -z)"
            ]
        );
        assert_eq!(st.summary(), "pose 17/40: rotate to a new orientation");
        st.step = Step::Hold;
        st.seconds_left = Some(2.14);
        st.still_now = Some(true);
        st.rotation_now_deg = Some(101.0);
        st.last_pose = Some(pose(
            16,
            101.0,
            vec![Warning::ClippedRotation { samples: 14 }],
        ));
        assert_eq!(
            terminal_lines(&st),
            [
                "pose 17/40: hold 2.1 s",
                "still | 200 Hz | pose 16: ~101 deg | 5/6 axes up, spread 0.21 (still to point up: -z) | warning: the gyroscope clipped during the rotation (14 samples at full scale), so this turn cannot be measured: turn more slowly or use a larger gyroscope range"
            ]
        );
        assert_eq!(st.summary(), "pose 17/40: hold 2.1 s");

        let mut st = status(Phase::Done);
        st.poses = 42;
        st.done = true;
        st.last_pose = Some(pose(42, 64.0, vec![]));
        st.coverage = Some(coverage([true; 6], 0.29));
        assert_eq!(
            terminal_lines(&st),
            [
                "done: 42 poses: stop with Ctrl-C, or add more",
                "still | 200 Hz | pose 42: ~64 deg | 6/6 axes up, spread 0.29"
            ]
        );
        st.should_stop = true;
        assert_eq!(headline(&st), "done: 42 poses, stopping");
        assert_eq!(st.summary(), "done: 42 poses");
    }

    #[test]
    fn a_terminal_is_redrawn_in_place_without_raw_mode_tricks() {
        let t0 = Instant::now();
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            let mut st = status(Phase::InitialStill);
            st.seconds_left = Some(41.3);
            d.update(&st, t0);
            st.seconds_left = Some(40.3);
            d.update(&st, t0 + Duration::from_millis(1000));
        }
        let s = String::from_utf8(out).expect("utf8");
        assert_eq!(
            s,
            "\r\x1b[Jhold still: 42 s left\nstill | 200 Hz\
             \x1b[1A\r\x1b[Jhold still: 41 s left\nstill | 200 Hz\n"
        );
        // No cursor hiding, no alternate screen, no mode changes.
        assert!(!s.contains("?25l") && !s.contains("?1049"));
    }

    #[test]
    fn plain_output_logs_phase_changes_and_events_only() {
        let t0 = Instant::now();
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, false);
            let mut st = status(Phase::InitialStill);
            for k in 0..50 {
                st.seconds_left = Some(50.0 - k as f64);
                d.update(&st, t0 + Duration::from_secs(k));
            }
            let mut st = status(Phase::Poses);
            d.update(&st, t0);
            d.event(&Event::PoseCaptured(pose(1, 70.0, vec![])));
            st.poses = 1;
            st.step = Step::Hold;
            st.seconds_left = Some(1.0);
            d.update(&st, t0);
        }
        let s = String::from_utf8(out).expect("utf8");
        assert_eq!(
            s,
            "initial still period: 50 s left\n\
             pose 1/40: rotate to a new orientation\n\
             pose 1/40 captured, rotated ~70 deg\n"
        );
        assert!(!s.contains('\x1b') && !s.contains('\r'));
    }

    #[test]
    fn guide_lines_go_below_the_status_and_the_bell_rings_on_a_terminal_only() {
        let t0 = Instant::now();
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            let st = status(Phase::Poses);
            d.set_guide(vec!["acc scale ±62 ppm (target 150)".into()]);
            d.update(&st, t0);
            d.bell();
            // A new guide line is drawn at once, without waiting for the redraw interval.
            d.set_guide(vec!["acc scale ±58 ppm (target 150)".into()]);
            d.update(&st, t0 + Duration::from_millis(1));
        }
        let s = String::from_utf8(out).expect("utf8");
        let live = "pose 1/40: rotate to a new orientation (any angle)\n\
                    still | 200 Hz | coverage: known after a few poses";
        assert_eq!(
            s,
            format!(
                "\r\x1b[J{live}\nacc scale ±62 ppm (target 150)\x07\
                 \x1b[2A\r\x1b[J{live}\nacc scale ±58 ppm (target 150)\n"
            )
        );
        let mut plain = Vec::new();
        Display::new(&mut plain, false).bell();
        assert!(plain.is_empty(), "no bell into a pipe or the journal");
    }

    #[test]
    fn events_go_above_the_live_lines() {
        let t0 = Instant::now();
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            d.update(&status(Phase::Poses), t0);
            d.message("device unplugged, waiting");
        }
        let s = String::from_utf8(out).expect("utf8");
        let live = "pose 1/40: rotate to a new orientation (any angle)\n\
                    still | 200 Hz | coverage: known after a few poses";
        assert_eq!(
            s,
            format!("\r\x1b[J{live}\x1b[1A\r\x1b[Jdevice unplugged, waiting\n{live}\n")
        );
    }

    #[test]
    fn redraws_are_paced_by_the_wall_clock_and_the_last_one_is_not_lost() {
        let t0 = Instant::now();
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            let mut st = status(Phase::InitialStill);
            // 1000 updates within 99 ms: one redraw.
            for k in 0..1000 {
                st.seconds_left = Some(50.0 - k as f64 * 0.001);
                d.update(&st, t0 + Duration::from_micros(99 * k));
            }
            st.seconds_left = Some(30.0);
            d.update(&st, t0 + Duration::from_millis(99));
            // Held back, then drawn by finish.
            d.finish();
            d.finish();
        }
        let s = String::from_utf8(out).expect("utf8");
        assert_eq!(s.matches("\r\x1b[J").count(), 2, "{s:?}");
        assert!(s.contains("hold still: 50 s left"));
        assert!(
            s.ends_with("hold still: 30 s left\nstill | 200 Hz\n"),
            "{s:?}"
        );

        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            let st = status(Phase::InitialStill);
            d.update(&st, t0);
            d.update(&st, t0 + Duration::from_millis(100));
            d.update(&st, t0 + Duration::from_millis(250));
        }
        // Unchanged lines are not redrawn at all.
        assert_eq!(
            String::from_utf8(out).unwrap().matches("\r\x1b[J").count(),
            1
        );
    }

    #[test]
    fn a_tick_draws_what_the_pacing_held_back_once_it_is_due() {
        let t0 = Instant::now();
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            let mut st = status(Phase::InitialStill);
            st.seconds_left = Some(41.3);
            d.update(&st, t0);
            st.seconds_left = Some(40.3);
            // Held back: 50 ms after the last redraw.
            d.update(&st, t0 + Duration::from_millis(50));
            // A tick before the interval keeps it; the next one draws it (a quiet stream).
            d.tick(t0 + Duration::from_millis(60));
            assert!(!String::from_utf8_lossy(d.get_ref()).contains("41 s left"));
            d.tick(t0 + Duration::from_millis(110));
            assert!(String::from_utf8_lossy(d.get_ref()).contains("41 s left"));
            let drawn = d.get_ref().len();
            d.tick(t0 + Duration::from_millis(300));
            assert_eq!(d.get_ref().len(), drawn, "nothing new, nothing drawn");
        }
    }

    fn text_read_as_witmotion() -> Diagnosis {
        use crate::wire::{decoder, sniff::Sniffer, WireFormat, WitmotionConfig};
        let format = WireFormat::Witmotion(WitmotionConfig::default());
        let bytes: String = (0..50)
            .map(|i| format!("{},12,-5,16384,1,2,3\r\n", 1000 * i))
            .collect();
        let mut s = Sniffer::new();
        s.feed(bytes.as_bytes());
        let mut d = decoder(&format);
        d.feed(bytes.as_bytes(), &mut Vec::new());
        Diagnosis::new(&format, d.stats(), &s)
    }

    #[test]
    fn the_diagnosis_takes_the_live_lines_until_the_tracker_has_samples() {
        let t0 = Instant::now();
        let why = text_read_as_witmotion();
        let lines = no_sample_lines(&why, 1.2, 8412);
        assert_eq!(
            lines,
            [
                "the stream looks like text lines (7 numbers a line)",
                "try --format text --columns t,ax,ay,az,gx,gy,gz | no sample in 1 s, 8,412 bytes",
            ]
        );
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            d.show(&lines, t0);
            d.message("samples are arriving now");
            let mut st = status(Phase::InitialStill);
            st.seconds_left = Some(49.0);
            d.update(&st, t0 + Duration::from_millis(500));
        }
        let s = String::from_utf8(out).expect("utf8");
        let live = lines.join("\n");
        assert_eq!(
            s,
            format!(
                "\r\x1b[J{live}\x1b[1A\r\x1b[Jsamples are arriving now\n{live}\
                 \x1b[1A\r\x1b[Jhold still: 49 s left\nstill | 200 Hz\n"
            )
        );
        // Without a terminal the caller logs it: the display writes nothing.
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, false);
            d.show(&lines, t0);
        }
        assert!(out.is_empty());
    }

    #[test]
    fn long_lines_are_cut_to_the_terminal_width() {
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true).with_columns(30);
            let mut st = status(Phase::Poses);
            st.coverage = Some(coverage([false; 6], 0.0));
            d.update(&st, Instant::now());
        }
        let s = String::from_utf8(out).unwrap();
        for line in s.trim_end_matches('\n').split('\n') {
            let visible = line
                .trim_start_matches("\x1b[1A")
                .trim_start_matches("\r\x1b[J");
            assert!(visible.chars().count() <= 29, "{visible:?}");
        }
    }

    /// A writer that fails every write with `err` after `ok` successful ones, counting calls.
    struct Failing {
        ok: usize,
        err: fn() -> io::Error,
        calls: Rc<RefCell<usize>>,
    }

    impl Write for Failing {
        fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
            *self.calls.borrow_mut() += 1;
            if self.ok == 0 {
                return Err((self.err)());
            }
            self.ok -= 1;
            Ok(buf.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn epipe_and_eio_switch_the_display_off_without_panicking() {
        let errors: [fn() -> io::Error; 3] = [
            || io::Error::from(io::ErrorKind::BrokenPipe),
            || io::Error::from_raw_os_error(32), // EPIPE
            || io::Error::from_raw_os_error(5),  // EIO
        ];
        for err in errors {
            for terminal in [true, false] {
                let calls = Rc::new(RefCell::new(0));
                let mut d = Display::new(
                    Failing {
                        ok: 1,
                        err,
                        calls: calls.clone(),
                    },
                    terminal,
                );
                let t0 = Instant::now();
                let mut st = status(Phase::InitialStill);
                for k in 0..20u64 {
                    st.seconds_left = Some(50.0 - k as f64);
                    st.phase = if k < 10 {
                        Phase::InitialStill
                    } else {
                        Phase::Poses
                    };
                    d.update(&st, t0 + Duration::from_secs(k));
                    d.message("a line");
                }
                assert!(!d.is_active());
                let after = *calls.borrow();
                d.update(&st, t0 + Duration::from_secs(100));
                d.event(&Event::PoseCaptured(pose(1, 70.0, vec![])));
                d.finish();
                drop(d);
                assert_eq!(*calls.borrow(), after, "no writes once off");
                assert_eq!(after, 2, "one good write, one failed, then silence");
            }
        }
    }

    #[test]
    fn drop_ends_the_live_lines() {
        let mut out = Vec::new();
        {
            let mut d = Display::new(&mut out, true);
            d.update(&status(Phase::Warmup), Instant::now());
        }
        assert!(out.ends_with(b"\n"));
        let mut out = Vec::new();
        {
            let _d = Display::new(&mut out, true);
        }
        assert!(out.is_empty(), "nothing drawn, nothing to restore");
    }
}
