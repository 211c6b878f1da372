//! Writing an encoded simulated session to a serial port or pseudo-terminal in real time (or
//! faster), for `simulate --port/--pty` and the `demo`'s simulated IMU.
//!
//! Invariant: a stop request ends the writing within [`STOP_CHECK`] (plus one write's timeout),
//! whether or not anyone reads the other end: no wait, neither for a chunk's send time nor for a
//! reader to make room, is longer than that without looking at the stop flag.

use std::io::Write;
use std::time::{Duration, Instant};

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
fn write_fully(
    w: &mut dyn Write,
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
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                        | std::io::ErrorKind::WouldBlock
                ) && Instant::now() < deadline =>
            {
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => return Err(e),
        }
    }
    Ok(true)
}
