//! The `simulate` command: a simulated session (calibration, closed-loop test or still) written
//! to acc/gyr files or one file with both (`--imu-file`, with or without its time column), and
//! the magnetometer's samples to their own file (`--mag-file`), or streamed in a wire format to
//! a serial port or a new pseudo-terminal (`--port` / `--pty`, without the magnetometer), paced
//! at `--speed`.

use std::fs;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use serialport::SerialPort;

use imu_dumper::io::outputs::with_suffix;
use imu_dumper::io::{dumper, params};
use imu_dumper::serial::PortSettings;
use imu_dumper::shutdown::Shutdown;
use imu_dumper::sim::autopilot::{Answer, Autopilot, AutopilotConfig};
use imu_dumper::sim::stream::{self, Damage, StreamFormat};
use imu_dumper::sim::{self, SessionKind, SimChoice};

use super::args::{AnswerArg, SessionArg, SimulateArgs};
use super::errors::InvalidOption;
use super::stream::{pace, pace_autopilot};
use super::wire::stream_format;

pub fn simulate(a: &SimulateArgs) -> Result<()> {
    let mut out = simulated_session_of(a)?;
    // One file (`--imu-file`) or the dumper's two.
    let files: Vec<&PathBuf> = match (&a.imu_file, &a.acc_file, &a.gyr_file) {
        (Some(imu), _, _) => vec![imu],
        (None, Some(acc), Some(gyr)) => vec![acc, gyr],
        _ => anyhow::bail!(
            "simulate: give --acc-file and --gyr-file, or --imu-file (or --port / --pty to stream)"
        ),
    };
    // The simulated part (an MPU-9250) always has its magnetometer; refused before anything
    // is written should that change.
    let mut mag = match (&a.mag_file, out.mag.as_mut()) {
        (Some(path), Some(mag)) => Some((path, &mut mag.recording)),
        (Some(_), None) => {
            anyhow::bail!("simulate --mag-file: the simulated part has no magnetometer")
        }
        (None, _) => None,
    };
    for p in files.iter().copied().chain(mag.as_ref().map(|(p, _)| *p)) {
        if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    }
    if let Some(res) = a.stamp_resolution {
        if !(res.is_finite() && res >= 1e-6) {
            return Err(InvalidOption(format!(
                "--stamp-resolution {res}: a resolution of at least 1e-6 s is expected"
            ))
            .into());
        }
        // In whole microseconds, the written timestamps' unit, so that truncation is exact.
        let res_us = (res * 1e6).round() as u64;
        let mag_t = mag.iter_mut().flat_map(|(_, m)| m.t_s.iter_mut());
        for t in out.recording.t_s.iter_mut().chain(mag_t) {
            let us = (*t * 1e6).round().max(0.0) as u64;
            *t = (us / res_us * res_us) as f64 * 1e-6;
        }
    }
    if let Some((path, m)) = &mag {
        let write = || -> std::io::Result<()> {
            let mut f = std::io::BufWriter::new(fs::File::create(path)?);
            dumper::write_triad(&mut f, &m.t_s, &m.mag_raw)?;
            f.flush()
        };
        write().with_context(|| format!("writing {}", path.display()))?;
    }
    let (truth_acc, truth_gyr) = match (files.as_slice(), &a.imu_file) {
        ([acc, gyr], None) => {
            dumper::write_recording_files(acc, gyr, &out.recording)?;
            (with_suffix(acc, "truth"), with_suffix(gyr, "truth"))
        }
        (_, Some(imu)) => {
            let write = || -> std::io::Result<()> {
                let mut f = std::io::BufWriter::new(fs::File::create(imu)?);
                dumper::write_imu_table(&mut f, &out.recording, !a.no_time)
                    .map_err(std::io::Error::other)?;
                f.flush()
            };
            write().with_context(|| format!("writing {}", imu.display()))?;
            (with_suffix(imu, "acc.truth"), with_suffix(imu, "gyr.truth"))
        }
        (_, None) => anyhow::bail!("simulate: give --acc-file and --gyr-file, or --imu-file"),
    };
    if a.truth {
        params::save_calibration(&truth_acc, &truth_gyr, &out.truth)?;
    }
    println!(
        "simulated {} samples ({:.1} s at {} Hz): {}",
        out.recording.len(),
        out.recording.duration_s(),
        a.rate,
        files
            .iter()
            .copied()
            .chain(mag.as_ref().map(|(p, _)| *p))
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(" and ")
    );
    Ok(())
}

/// The session `simulate` describes.
pub fn simulated_session_of(a: &SimulateArgs) -> Result<sim::SimOutput> {
    let session = match a.session {
        SessionArg::Calibration => SessionKind::Calibration,
        SessionArg::Test => SessionKind::ClosedLoopTest,
        SessionArg::Still => SessionKind::Still,
    };
    sim::simulated_session(&SimChoice {
        session,
        rate: a.rate,
        seed: a.seed,
        poses: a.poses,
        noise_scale: a.noise_scale,
        error_scale: a.error_scale,
        unit_seed: a.unit_seed,
        duration_s: a.duration,
        noise_density: [a.acc_noise_density, a.gyr_noise_density],
        random_walk: [a.acc_random_walk, a.gyr_random_walk],
        mag_disturbed_holds: a.mag_disturbed_holds,
    })
    .context("setting up the simulation")
}

pub fn simulate_stream(a: &SimulateArgs, shutdown: Shutdown) -> Result<()> {
    let out = simulated_session_of(a)?;
    let fmt = stream_format(&a.wire)?;
    if let StreamFormat::Mavlink(cfg) = fmt {
        return simulate_autopilot(a, &out.recording, cfg, shutdown);
    }
    let s = stream::encode(
        &out.recording,
        &fmt,
        &Damage::default(),
        0.01,
        12.345,
        25.0,
        None,
    );
    let stop = || shutdown.count() > 0;
    if a.pty {
        let (mut master, slave) =
            serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
        let name = slave.name().unwrap_or_default();
        println!("{name}");
        let _ = std::io::stdout().flush();
        pace(&mut master, &s, a.speed, &stop).context("writing to the pseudo-terminal")?;
        // Keep the pty open a moment so the reader drains it before the slave closes.
        std::thread::sleep(Duration::from_millis(500));
        drop(slave);
    } else if let Some(port) = &a.port {
        let mut p = imu_dumper::serial::open_port(&PortSettings::new(port))?;
        pace(&mut p, &s, a.speed, &stop)
            .with_context(|| format!("writing to {}", port.display()))?;
    }
    tracing::info!(
        "streamed {} samples ({} bytes)",
        out.recording.len(),
        s.total_bytes()
    );
    Ok(())
}

/// `simulate --format mavlink --pty/--port`: a simulated autopilot that streams the session and
/// answers rate requests as `--autopilot-answer` says.
fn simulate_autopilot(
    a: &SimulateArgs,
    rec: &imu_dumper::sample::Recording,
    cfg: AutopilotConfig,
    shutdown: Shutdown,
) -> Result<()> {
    if let Some(r) = a.stream_rate.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(InvalidOption(format!("--stream-rate {r}: expected a rate > 0 Hz")).into());
    }
    let cfg = AutopilotConfig {
        default_rate_hz: a.stream_rate,
        answer: match a.autopilot_answer {
            AnswerArg::Accept => Answer::Accept,
            AnswerArg::Refuse => Answer::Refuse,
            AnswerArg::Silent => Answer::Silent,
        },
        ..cfg
    };
    let mut ap = Autopilot::new(cfg, a.rate);
    let stop = || shutdown.count() > 0;
    let poll = Duration::from_millis(2);
    if a.pty {
        let (mut master, slave) =
            serialport::TTYPort::pair().context("creating a pseudo-terminal")?;
        master.set_timeout(poll)?;
        println!("{}", slave.name().unwrap_or_default());
        let _ = std::io::stdout().flush();
        pace_autopilot(&mut master, rec, &mut ap, 12.345, a.speed, &stop)
            .context("writing to the pseudo-terminal")?;
        std::thread::sleep(Duration::from_millis(500));
        drop(slave);
    } else if let Some(port) = &a.port {
        let mut p = imu_dumper::serial::open_port(&PortSettings::new(port))?;
        p.set_timeout(poll)?;
        pace_autopilot(&mut p, rec, &mut ap, 12.345, a.speed, &stop)
            .with_context(|| format!("writing to {}", port.display()))?;
    }
    tracing::info!(
        "streamed {} samples as a simulated autopilot; rate requests heard: {:?}",
        rec.len(),
        ap.requests
    );
    Ok(())
}
