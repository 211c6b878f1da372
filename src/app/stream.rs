//! Writing an encoded simulated session to a serial port or pseudo-terminal in real time (or
//! faster), for `simulate --port/--pty` and the `demo`'s simulated IMU.

use std::io::Write;
use std::time::{Duration, Instant};

use imu_dumper::sim::stream;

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
        if let Some(wait) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(wait);
        }
        write_fully(w, &c.bytes)?;
    }
    w.flush()
}

/// A pty or port write may time out while the reader is behind: retry until written.
fn write_fully(w: &mut dyn Write, mut data: &[u8]) -> std::io::Result<()> {
    let deadline = Instant::now() + Duration::from_secs(30);
    while !data.is_empty() {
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
    Ok(())
}
