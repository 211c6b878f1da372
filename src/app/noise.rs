//! The `noise` command: stream both files of a still recording (or its one file with both
//! sensors, or its ROS bag, once) through the Allan deviation,
//! print the noise figures with their units, and write the JSON, the plot and Kalibr's imu.yaml.
//!
//! imu.yaml takes one figure per sensor: the largest of the axes that show it. An axis without
//! the slope is named on the terminal and in the file rather than blocking the others; only a
//! sensor with no axis showing a figure stops the file, with an estimate of how much longer to
//! record when the missing figure is the random walk.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::{Context, Result};
use nalgebra::Matrix3;

use imu_dumper::io::bag;
use imu_dumper::io::kalibr::{imu_yaml_with_notes, NoiseModel, NoiseNotes};
use imu_dumper::io::params;
use imu_dumper::noise::figures::{KalibrRefused, MissingFigure};
use imu_dumper::noise::{self, longer_recording, Figure, NoiseOptions, SensorFigure, TriadNoise};
use imu_dumper::plot::{allan_svg, AllanPanel};

use super::args::NoiseArgs;
use super::errors::InvalidOption;
use super::inputs::{self, Source};
use super::logging::peak_rss_kb;

fn scales(a: &NoiseArgs) -> Result<(Matrix3<f64>, Matrix3<f64>)> {
    if a.bag.is_some() && a.params.is_empty() {
        // sensor_msgs/Imu is in SI units already: the scales are 1 unless given.
        let (sa, sg) = (a.acc_scale.unwrap_or(1.0), a.gyr_scale.unwrap_or(1.0));
        if !(sa.is_finite() && sg.is_finite() && sa > 0.0 && sg > 0.0) {
            return Err(
                InvalidOption("--acc-scale and --gyr-scale must be finite and > 0".into()).into(),
            );
        }
        return Ok((noise::isotropic(sa), noise::isotropic(sg)));
    }
    if let [acc, gyr] = a.params.as_slice() {
        let cal = params::load_calibration(acc, gyr)
            .with_context(|| format!("reading {} and {}", acc.display(), gyr.display()))?;
        return Ok((cal.acc.tk(), cal.gyr.tk()));
    }
    match (a.acc_scale, a.gyr_scale) {
        (Some(sa), Some(sg)) if sa.is_finite() && sg.is_finite() && sa > 0.0 && sg > 0.0 => {
            Ok((noise::isotropic(sa), noise::isotropic(sg)))
        }
        (Some(_), Some(_)) => Err(InvalidOption(
            "--acc-scale and --gyr-scale must be finite and > 0".into(),
        )
        .into()),
        _ => Err(InvalidOption(
            "raw counts have no SI scale of their own: pass --params ACC GYR (a calibration) or both --acc-scale and --gyr-scale".into(),
        )
        .into()),
    }
}

fn fmt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.4e}"))
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "".to_owned(), |v| format!(" (+-{:.2} %)", 100.0 * v))
}

/// The figures of one sensor, a line per axis, units spelled out.
fn table(name: &str, unit: &str, r: &TriadNoise) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{name}: {} samples, {:.1} s at {:.2} Hz{}",
        r.samples,
        r.duration_s,
        r.rate_hz,
        if r.gaps > 0 {
            format!(", {} gaps (the estimator assumes uniform sampling)", r.gaps)
        } else {
            String::new()
        }
    );
    let _ = writeln!(
        s,
        "  axis  white noise N [{unit}/sqrt(Hz)]      bias random walk K [{unit}/s/sqrt(Hz)]   bias instability B [{unit}] at tau [s]"
    );
    for (axis, f) in ["x", "y", "z"].iter().zip(&r.fits) {
        let _ = writeln!(
            s,
            "  {axis:<4}  {:<32}  {:<36}  {} at {}",
            format!("{}{}", fmt(f.white), pct(f.white_rel_sigma)),
            match f.random_walk {
                Some(_) => format!("{}{}", fmt(f.random_walk), pct(f.random_walk_rel_sigma)),
                None => "- (no +1/2 slope: record longer)".to_owned(),
            },
            fmt(f.instability),
            f.instability_tau_s
                .map_or_else(|| "-".to_owned(), |t| format!("{t:.3}"))
        );
    }
    s
}

/// A figure of imu.yaml: its key, sensor, unit and what the axes show.
struct KalibrEntry<'a> {
    key: &'static str,
    sensor: &'static str,
    unit: &'static str,
    figure: SensorFigure,
    triad: &'a TriadNoise,
}

impl KalibrEntry<'_> {
    fn missing(&self, opts: &NoiseOptions) -> Option<MissingFigure> {
        if self.figure.value.is_some() {
            return None;
        }
        let sensor = self.sensor;
        Some(match self.figure.figure {
            Figure::WhiteNoise => MissingFigure::WhiteNoise { sensor },
            Figure::RandomWalk => MissingFigure::RandomWalk {
                sensor,
                longer: longer_recording(self.triad, opts),
            },
        })
    }

    fn json(&self, opts: &NoiseOptions) -> serde_json::Value {
        let mut v = serde_json::json!({
            "value": self.figure.value,
            "axes": self.figure.axes(true),
            "missing": self.figure.axes(false),
            "note": self.figure.note(),
        });
        if let Some(MissingFigure::RandomWalk {
            longer: Some(l), ..
        }) = self.missing(opts)
        {
            v["record_longer"] = serde_json::json!(l);
        }
        v
    }
}

fn kalibr_entries<'a>(acc: &'a TriadNoise, gyr: &'a TriadNoise) -> [KalibrEntry<'a>; 4] {
    let entry = |key, sensor, unit, triad: &'a TriadNoise, figure| KalibrEntry {
        key,
        sensor,
        unit,
        figure: SensorFigure::of(&triad.fits, figure),
        triad,
    };
    [
        entry(
            "accelerometer_noise_density",
            "accelerometer",
            "m/s^2/sqrt(Hz)",
            acc,
            Figure::WhiteNoise,
        ),
        entry(
            "accelerometer_random_walk",
            "accelerometer",
            "m/s^3/sqrt(Hz)",
            acc,
            Figure::RandomWalk,
        ),
        entry(
            "gyroscope_noise_density",
            "gyroscope",
            "rad/s/sqrt(Hz)",
            gyr,
            Figure::WhiteNoise,
        ),
        entry(
            "gyroscope_random_walk",
            "gyroscope",
            "rad/s^2/sqrt(Hz)",
            gyr,
            Figure::RandomWalk,
        ),
    ]
}

fn panel(title: &str, unit: &str, r: &TriadNoise) -> AllanPanel {
    AllanPanel {
        title: title.to_owned(),
        unit: unit.to_owned(),
        points: r.curve.iter().map(|p| (p.tau_s, p.adev)).collect(),
        white: r.fits.map(|f| f.white),
        random_walk: r.fits.map(|f| f.random_walk),
        instability: r.fits.map(|f| f.instability),
    }
}

pub fn noise(a: &NoiseArgs) -> Result<()> {
    let t0 = Instant::now();
    let source = match &a.bag {
        Some(b) => Source::Bag(b, inputs::bag_options(&a.bag_args)),
        None => {
            inputs::no_bag_options(&a.bag_args)?;
            inputs::source(
                a.acc_file.as_deref(),
                a.gyr_file.as_deref(),
                a.imu_file.as_deref(),
                &a.table,
            )?
        }
    };
    let (acc_tk, gyr_tk) = scales(a)?;
    let opts = NoiseOptions {
        per_decade: a.per_decade.max(1),
        max_tau_s: a.max_tau,
        ..NoiseOptions::default()
    };
    let (acc, gyr) = match &source {
        Source::Pair(acc_file, gyr_file) => {
            let (acc, gyr) = rayon::join(
                || noise::analyze_file(acc_file, &acc_tk, &opts),
                || noise::analyze_file(gyr_file, &gyr_tk, &opts),
            );
            (
                acc.with_context(|| format!("reading {}", acc_file.display()))?,
                gyr.with_context(|| format!("reading {}", gyr_file.display()))?,
            )
        }
        Source::One(file, table) => noise::analyze_imu_file(file, table, &acc_tk, &gyr_tk, &opts)
            .with_context(|| format!("reading {}", file.display()))?,
        Source::Bag(file, bag_opts) => noise::analyze_imu_stream(&acc_tk, &gyr_tk, &opts, |f| {
            bag::for_each_bag_sample(file, bag_opts, f).map(|_| ())
        })
        .with_context(|| format!("reading {}", file.display()))?,
    };
    tracing::info!(
        "Allan deviation of {} + {} samples in {:.2} s ({} + {} bytes of estimator state, peak RSS {})",
        acc.samples,
        gyr.samples,
        t0.elapsed().as_secs_f64(),
        acc.memory_bytes,
        gyr.memory_bytes,
        peak_rss_kb().map_or("unknown".to_owned(), |kb| format!("{kb} kB"))
    );
    print!("{}", table("accelerometer", "m/s^2", &acc));
    print!("{}", table("gyroscope", "rad/s", &gyr));
    println!(
        "N: white-noise density read at tau = 1 s on the -1/2 slope (continuous time; Kalibr's noise_density).\n\
         K: bias random walk from the +1/2 slope (Kalibr's random_walk). B: the flat minimum / 0.664.\n\
         (+-): 1-sigma statistical uncertainty of the curve where it was read."
    );
    if let Some(p) = &a.json {
        let doc = serde_json::json!({
            "units": {
                "accelerometer": {"white": "m/s^2/sqrt(Hz)", "random_walk": "m/s^3/sqrt(Hz)", "instability": "m/s^2", "adev": "m/s^2"},
                "gyroscope": {"white": "rad/s/sqrt(Hz)", "random_walk": "rad/s^2/sqrt(Hz)", "instability": "rad/s", "adev": "rad/s"},
            },
            "options": opts,
            "accelerometer": acc,
            "gyroscope": gyr,
            "kalibr": kalibr_entries(&acc, &gyr)
                .iter()
                .map(|e| (e.key.to_owned(), e.json(&opts)))
                .collect::<serde_json::Map<_, _>>(),
        });
        let text = serde_json::to_string_pretty(&doc).context("encoding the JSON")?;
        std::fs::write(p, text).with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &a.plot {
        let svg = allan_svg(
            "Allan deviation (still recording)",
            &[
                panel("gyroscope", "rad/s", &gyr),
                panel("accelerometer", "m/s^2", &acc),
            ],
        );
        std::fs::write(p, svg).with_context(|| format!("writing {}", p.display()))?;
    }
    if let Some(p) = &a.kalibr {
        let entries = kalibr_entries(&acc, &gyr);
        let [an, ak, gn, gk] = &entries;
        let (Some(acc_n), Some(acc_k), Some(gyr_n), Some(gyr_k)) = (
            an.figure.value,
            ak.figure.value,
            gn.figure.value,
            gk.figure.value,
        ) else {
            let missing = entries.iter().filter_map(|e| e.missing(&opts)).collect();
            return Err(KalibrRefused(missing).into());
        };
        let notes = entries.each_ref().map(|e| e.figure.note());
        if notes.iter().any(Option::is_some) {
            println!("imu.yaml: one figure per sensor, the largest of the axes that show it:");
            for (e, note) in entries.iter().zip(&notes) {
                if let Some(note) = note {
                    println!("  {} = {} {}: {note}", e.key, fmt(e.figure.value), e.unit);
                }
            }
        }
        let model = NoiseModel {
            acc_noise_density: acc_n,
            acc_random_walk: acc_k,
            gyr_noise_density: gyr_n,
            gyr_random_walk: gyr_k,
            update_rate_hz: gyr.rate_hz,
            rostopic: a.rostopic.clone(),
        };
        let [acc_noise_density, acc_random_walk, gyr_noise_density, gyr_random_walk] = notes;
        let notes = NoiseNotes {
            acc_noise_density,
            acc_random_walk,
            gyr_noise_density,
            gyr_random_walk,
        };
        std::fs::write(p, imu_yaml_with_notes(&model, &notes))
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
