//! Writing an encoded simulated session to a serial port or pseudo-terminal in real time (or
//! faster), for `simulate --port/--pty` and the `demo`'s simulated IMU; and running a simulated
//! autopilot there, which also listens ([`pace_autopilot`]).
//!
//! Invariant: a stop request ends the writing within [`STOP_CHECK`] (plus one write's timeout),
//! whether or not anyone reads the other end: no wait, neither for a chunk's send time nor for a
//! reader to make room, is longer than that without looking at the stop flag.

use std::io::Write;
use std::time::{Duration, Instant};

use imu_dumper::sample::Recording;
use imu_dumper::sim::autopilot::Autopilot;
use imu_dumper::sim::stream;

/// The longest sleep between two looks at the stop flag.
const STOP_CHECK: Duration = Duration::from_millis(100);

/// Write `chunks` to `w`, paced at `speed` times their send times; stops early on `stop`.
pub fn pace(
    w: &mut dyn Write,
    s: &stream::Stream,
    speed: f64,
    stop: &dyn Fn() -> bool,
) -> std::io::Result<()> {
    let start = Instant::now();
    for c in &s.chunks {
        if stop() {
            break;
        }
        let due = Duration::from_secs_f64((c.send_s / speed.max(1e-3)).max(0.0));
        while let Some(wait) = due.checked_sub(start.elapsed()) {
            if stop() {
                return Ok(());
            }
            std::thread::sleep(wait.min(STOP_CHECK));
        }
        if !write_fully(w, &c.bytes, stop)? {
            return Ok(());
        }
    }
    w.flush()
}

/// A pty or port write may time out while the reader is behind: retry until written (`true`),
/// or until a stop is requested (`false`). A reader that takes nothing for 30 s is an error.
fn write_fully<W: Write + ?Sized>(
    w: &mut W,
    mut data: &[u8],
    stop: &dyn Fn() -> bool,
) -> std::io::Result<bool> {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !data.is_empty() {
        if stop() {
            return Ok(false);
        }
        match w.write(data) {
            Ok(0) => return Err(std::io::ErrorKind::WriteZero.into()),
            Ok(n) => data = &data[n..],
            Err(e) if is_transient(&e) && Instant::now() < deadline => {
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => return Err(e),
        }
    }
    Ok(true)
}

/// Run `ap` on `port` over `rec` (raw counts), paced at `speed`: its frames go out as the
/// samples fall due, and what the other end writes (the recorder's rate requests) is heard
/// between them. `port` reads with a short timeout. Stops early on `stop`.
pub fn pace_autopilot<P: std::io::Read + Write + ?Sized>(
    port: &mut P,
    rec: &Recording,
    ap: &mut Autopilot,
    device_time_offset_s: f64,
    speed: f64,
    stop: &dyn Fn() -> bool,
) -> std::io::Result<()> {
    let start = Instant::now();
    let t0 = rec.t_s.first().copied().unwrap_or(0.0);
    let mut buf = [0u8; 1024];
    let mut i = 0;
    while i < rec.len() {
        if stop() {
            return Ok(());
        }
        let now = start.elapsed().as_secs_f64() * speed.max(1e-3);
        while i < rec.len() && rec.t_s[i] - t0 <= now {
            ap.sample(
                rec.t_s[i] - t0 + device_time_offset_s,
                &rec.acc_raw[i],
                &rec.gyr_raw[i],
                25.0,
            );
            i += 1;
        }
        let out = ap.take();
        if !out.is_empty() && !write_fully(port, &out, stop)? {
            return Ok(());
        }
        match port.read(&mut buf) {
            Ok(n) => ap.hear(&buf[..n.min(buf.len())]),
            Err(e) if is_transient(&e) => {}
            Err(e) => return Err(e),
        }
    }
    port.flush()
}

/// A port's "nothing now": a timeout, a signal, a non-blocking descriptor.
fn is_transient(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::TimedOut
            | std::io::ErrorKind::Interrupted
            | std::io::ErrorKind::WouldBlock
    )
}
