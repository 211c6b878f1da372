//! `watch` and `status`: follow a running recording session from any terminal, through the
//! session's watch socket (`imu_dumper::session::socket`).
//!
//! On a terminal `watch` draws what `record` draws on its own (the same display, fed the same
//! state), cut to this terminal's width, and ends with the session's summary and exit status.
//! Without a terminal, or with `--json`, it prints the session's messages as they come, one
//! JSON object per line (docs/watch.md).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};

use imu_dumper::daemon::sessions;
use imu_dumper::recorder::display::{self, Display};
use imu_dumper::session::socket::client::{self, Connection, Next};
use imu_dumper::session::socket::place;
use imu_dumper::session::socket::{Message, WatchError};
use imu_dumper::session::View;
use imu_dumper::shutdown::Shutdown;

use super::args::{SessionChoice, StatusArgs, WatchArgs};
use super::errors::{meaning, Interrupted, SessionLost};

/// How often a quiet connection wakes up: to draw what the display's pacing held back, to
/// follow a resized terminal, to notice Ctrl-C.
const WAKE: Duration = Duration::from_millis(100);

/// The socket `choice` names, or the only session running.
fn locate(choice: &SessionChoice) -> Result<PathBuf, WatchError> {
    if let Some(s) = &choice.socket {
        return Ok(s.clone());
    }
    let search = place::search(&place::roots());
    client::find(choice.instance.as_deref(), &search)
}

/// "No session": what the last session gave, from the `latest` links under `root`.
fn last_sessions(root: &Path, instance: Option<&str>) -> Vec<String> {
    let mut roots = vec![root.to_path_buf()];
    match instance {
        Some(i) => roots.insert(0, root.join(i)),
        None => {
            if let Ok(entries) = std::fs::read_dir(root) {
                let mut subs: Vec<PathBuf> = entries
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.join(sessions::LATEST).exists())
                    .collect();
                subs.sort();
                roots.extend(subs);
            }
        }
    }
    roots
        .iter()
        .filter_map(|r| sessions::latest(r).map(|dir| (r, dir)))
        .map(|(r, dir)| {
            let params: Vec<String> = [sessions::ACC_FILE, sessions::GYR_FILE]
                .iter()
                .map(|f| dir.join(format!("{f}.params")))
                .filter(|p| p.exists())
                .map(|p| p.display().to_string())
                .collect();
            let what = if params.is_empty() {
                "no parameters".to_string()
            } else {
                format!("parameters in {}", params.join(" and "))
            };
            format!(
                "the last calibrated session in {}: {} ({what})",
                r.display(),
                dir.display()
            )
        })
        .collect()
}

/// The error for no session, with what the last one gave (logged before it).
fn not_running(e: WatchError, choice: &SessionChoice) -> anyhow::Error {
    if matches!(
        e,
        WatchError::NoSession { .. } | WatchError::NoSuchInstance { .. }
    ) {
        for line in last_sessions(&choice.sessions_dir, choice.instance.as_deref()) {
            tracing::info!("{line}");
        }
    }
    anyhow::Error::new(e)
}

/// The session's connection: found, or waited for with `wait`.
fn connect(choice: &SessionChoice, wait: bool, shutdown: &Shutdown) -> Result<Connection> {
    let mut said = false;
    loop {
        match locate(choice).and_then(|p| Connection::open(&p)) {
            Ok(c) => return Ok(c),
            Err(
                WatchError::NoSession { .. }
                | WatchError::NoSuchInstance { .. }
                | WatchError::NotListening { .. },
            ) if wait => {
                if !said {
                    tracing::info!(
                        "no session is running: waiting for the next one (Ctrl-C to stop)"
                    );
                    said = true;
                }
                if shutdown.count() > 0 {
                    return Err(Interrupted.into());
                }
                std::thread::sleep(Duration::from_millis(250));
            }
            Err(e) => return Err(not_running(e, choice)),
        }
    }
}

/// Draw `view` as `record` draws it.
fn draw(d: &mut Display<std::io::Stdout>, view: &View) {
    d.set_guide(view.guide.clone());
    d.set_alert(view.alert.as_deref());
    if view.lines.is_empty() {
        d.show(std::slice::from_ref(&view.status), Instant::now());
    } else {
        d.show(&view.lines, Instant::now());
    }
}

pub fn watch(a: &WatchArgs, shutdown: Shutdown) -> Result<()> {
    let mut conn = connect(&a.session, a.wait, &shutdown)?;
    let json = a.session.json || !std::io::stdout().is_terminal();
    let mut out = std::io::stdout();
    if json {
        emit(&mut out, &conn.hello_line)?;
    }
    let mut d = Display::stdout();
    // The newest line drawn, so that a fresh full state repeats none.
    let mut seen: u64 = 0;
    conn.set_timeout(Some(WAKE))?;
    loop {
        if shutdown.count() > 0 {
            d.finish();
            return Err(Interrupted.into());
        }
        let next = conn.read()?;
        let (msg, raw) = match next {
            Next::Quiet => {
                if let Some(c) = display::terminal_columns() {
                    d.set_columns(c);
                }
                d.tick(Instant::now());
                continue;
            }
            Next::Closed => {
                d.finish();
                return Err(SessionLost {
                    instance: conn.hello.instance.clone(),
                    pid: conn.hello.pid,
                }
                .into());
            }
            Next::Message(m, raw) => (*m, raw),
        };
        if json {
            emit(&mut out, &raw)?;
            if matches!(msg, Message::End(_)) {
                return Ok(());
            }
            continue;
        }
        match msg {
            Message::State {
                view,
                lines,
                missed,
            } => {
                if missed > 0 && seen == 0 {
                    d.message(&format!(
                        "({missed} earlier lines of this session not shown)"
                    ));
                } else if missed > 0 {
                    d.message(&format!(
                        "({missed} lines missed: this terminal fell behind)"
                    ));
                }
                for l in &lines {
                    if l.seq > seen {
                        d.message(&l.text);
                        seen = l.seq;
                    }
                }
                draw(&mut d, &view);
            }
            Message::View { view } => draw(&mut d, &view),
            Message::Line(l) => {
                if l.seq > seen {
                    d.message(&l.text);
                    seen = l.seq;
                }
            }
            Message::HoldComplete { .. } => {
                if a.bell {
                    d.bell();
                }
            }
            Message::End(e) => {
                d.finish();
                drop(d);
                for line in &e.summary {
                    println!("{line}");
                }
                if let Some(err) = &e.error {
                    println!("error: {err}");
                }
                println!(
                    "session {} ended: exit status {} ({})",
                    conn.hello.instance,
                    e.exit_status,
                    meaning(e.exit_status)
                );
                return Ok(());
            }
            Message::Hello(_) | Message::Refused { .. } => {}
        }
    }
}

fn emit(out: &mut std::io::Stdout, line: &str) -> Result<()> {
    writeln!(out, "{line}")
        .and_then(|()| out.flush())
        .context("writing to standard output")
}

pub fn status(a: &StatusArgs) -> Result<()> {
    let choice = &a.session;
    let path = locate(choice).map_err(|e| not_running(e, choice))?;
    let mut conn = Connection::open(&path).map_err(|e| not_running(e, choice))?;
    let json = choice.json;
    let (msg, raw) = loop {
        match conn.read()? {
            Next::Message(m, raw) if matches!(*m, Message::State { .. }) => break (*m, raw),
            Next::Message(..) | Next::Quiet => {}
            Next::Closed => {
                return Err(SessionLost {
                    instance: conn.hello.instance.clone(),
                    pid: conn.hello.pid,
                }
                .into())
            }
        }
    };
    let mut out = std::io::stdout();
    if json {
        emit(&mut out, &conn.hello_line)?;
        return emit(&mut out, &raw);
    }
    let Message::State { view, .. } = msg else {
        return Ok(());
    };
    let h = &conn.hello;
    println!(
        "session {} (imu-dumper {}, PID {}, port {}): {} samples",
        h.instance, h.tool_version, h.pid, h.port, view.samples
    );
    let columns = display::terminal_columns().unwrap_or(display::DEFAULT_COLUMNS);
    let lines = if view.lines.is_empty() {
        vec![view.status.clone()]
    } else {
        view.lines.clone()
    };
    for l in lines.iter().chain(&view.guide).chain(view.alert.iter()) {
        let cut: String = l.chars().take(columns.max(2) - 1).collect();
        println!("{cut}");
    }
    Ok(())
}
