//! The recordings the commands read: the dumper's two files (`--acc-file`, `--gyr-file`), one
//! file with both sensors (`--imu-file`, read as `--columns`, `--time-unit` and `--rate` say),
//! or a ROS bag (`--bag`, read as `--topic` and `--stamp` say), and the names of what they
//! write for each.
//!
//! All forms give the same [`Recording`] and [`PairReport`] for the same samples
//! (`imu_dumper::io::dumper::table`, `imu_dumper::io::bag`), so everything after the reading is
//! shared.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use imu_dumper::io::bag::{self, BagOptions, StampSource};
use imu_dumper::io::dumper::{self, PairReport, TableOptions};
use imu_dumper::io::input;
use imu_dumper::sample::Recording;
use imu_dumper::wire::text::{TextConfig, TimeUnit};

use super::args::{BagArgs, StampArg, TableArgs};
use super::errors::InvalidOption;

/// Where a recording is.
#[derive(Debug, Clone)]
pub enum Source<'a> {
    /// The dumper's accelerometer and gyroscope files.
    Pair(&'a Path, &'a Path),
    /// A one-file log and how to read it.
    One(&'a Path, TableOptions),
    /// A ROS bag (a file, or a rosbag2 folder) and which of its messages to read.
    Bag(&'a Path, BagOptions),
}

impl Source<'_> {
    /// The file that names the recording: the accelerometer's, or the one file.
    pub fn main(&self) -> &Path {
        match self {
            Source::Pair(a, _) | Source::One(a, _) | Source::Bag(a, _) => a,
        }
    }

    /// One input holding both triads (a one-file log or a bag): its warnings count once.
    pub fn is_one(&self) -> bool {
        matches!(self, Source::One(..) | Source::Bag(..))
    }

    /// "a and b", or the one file, for messages.
    pub fn describe(&self) -> String {
        match self {
            Source::Pair(a, g) => format!("{} and {}", a.display(), g.display()),
            Source::One(f, _) | Source::Bag(f, _) => f.display().to_string(),
        }
    }

    /// Read and pair the recording, with a warning when samples were dropped.
    pub fn read(&self) -> Result<(Recording, PairReport)> {
        let (rec, report) = match self {
            Source::Pair(a, g) => dumper::read_recording(a, g)?,
            Source::One(f, opts) => {
                let (rec, report, _) = dumper::read_imu_recording(f, opts)?;
                (rec, report)
            }
            Source::Bag(f, opts) => {
                let (rec, report, _) = bag::read_bag_recording(f, opts)?;
                (rec, report)
            }
        };
        Ok((rec, report))
    }
}

/// The one-file options given on the command line, checked: a column spec of `record`'s names,
/// a time unit, a rate > 0 (each an [`InvalidOption`], exit 64, when it cannot be used).
pub fn table_options(a: &TableArgs) -> Result<TableOptions> {
    let bad = |m: String| anyhow::Error::new(InvalidOption(m));
    let time_unit = a
        .time_unit
        .as_deref()
        .map(|u| u.parse::<TimeUnit>())
        .transpose()
        .map_err(|e| bad(format!("--time-unit: {e}")))?;
    let columns = a
        .columns
        .as_deref()
        .map(|spec| TextConfig::parse(spec, time_unit.unwrap_or(TimeUnit::S)))
        .transpose()
        .map_err(|e| bad(format!("--columns: {e}")))?
        .map(|c| c.columns().to_vec());
    if let Some(r) = a.rate {
        if !(r.is_finite() && r > 0.0) {
            return Err(bad(format!("--rate {r}: expected a sample rate > 0 Hz")));
        }
    }
    Ok(TableOptions {
        columns,
        time_unit,
        rate_hz: a.rate,
    })
}

/// The recording of a command's `--acc-file`/`--gyr-file` or `--imu-file` (clap has made sure
/// that exactly one form is given).
pub fn source<'a>(
    acc: Option<&'a Path>,
    gyr: Option<&'a Path>,
    imu: Option<&'a Path>,
    table: &TableArgs,
) -> Result<Source<'a>> {
    // clap's `requires` lets these through beside --acc-file (an arg that conflicts with a
    // present one is never required), so they are refused here.
    let one_file_option = [
        (table.columns.is_some(), "--columns"),
        (table.time_unit.is_some(), "--time-unit"),
        (table.rate.is_some(), "--rate"),
    ]
    .into_iter()
    .find_map(|(given, name)| given.then_some(name));
    if let (None, Some(name)) = (imu, one_file_option) {
        return Err(InvalidOption(format!(
            "{name} reads --imu-file; the --acc-file/--gyr-file format is `t x y z` in seconds"
        ))
        .into());
    }
    match (imu, acc, gyr) {
        (Some(f), _, _) => Ok(Source::One(f, table_options(table)?)),
        (None, Some(a), Some(g)) => Ok(Source::Pair(a, g)),
        _ => Err(InvalidOption("give --acc-file and --gyr-file, or --imu-file".to_owned()).into()),
    }
}

/// Refuse `--topic` and `--stamp receive` without a bag (clap's `requires` lets them through
/// beside --imu-file, which conflicts with --bag).
pub fn no_bag_options(a: &BagArgs) -> Result<()> {
    let given = [
        (a.topic.is_some(), "--topic"),
        (a.stamp != StampArg::Header, "--stamp"),
    ]
    .into_iter()
    .find_map(|(given, name)| given.then_some(name));
    match given {
        Some(name) => Err(InvalidOption(format!("{name} reads a ROS bag: give --bag")).into()),
        None => Ok(()),
    }
}

/// The bag options given on the command line.
pub fn bag_options(a: &BagArgs) -> BagOptions {
    BagOptions {
        topic: a.topic.clone(),
        stamp: match a.stamp {
            StampArg::Header => StampSource::Header,
            StampArg::Receive => StampSource::Receive,
        },
    }
}

/// `<bag>.<suffix>` beside a bag file or folder (a folder's metadata.yaml names the folder):
/// `rec/` with `acc.params` gives `rec.acc.params`, `imu.mcap` gives `imu.mcap.acc.params`.
pub fn beside_bag(bag: &Path, suffix: &str, out_dir: Option<&Path>) -> PathBuf {
    let bag = if bag.file_name().is_some_and(|n| n == "metadata.yaml") {
        bag.parent().unwrap_or(Path::new("."))
    } else {
        bag
    };
    // `rec/` and `rec/.` name the folder `rec`; `.` names the current one.
    let full;
    let bag = match bag.file_name() {
        Some(_) => bag,
        None => {
            full = std::path::absolute(bag).unwrap_or_else(|_| bag.to_path_buf());
            full.as_path()
        }
    };
    let name = bag.file_name().unwrap_or(bag.as_os_str());
    let dir = match out_dir {
        Some(d) => d,
        None => bag.parent().unwrap_or(Path::new("")),
    };
    imu_dumper::io::outputs::with_suffix(&dir.join(name), suffix)
}

/// `<file>.<suffix>` of a one-file log named for what it holds (without `.gz`), beside it or in
/// `out_dir`: `imu.csv.gz` with `acc.params` gives `imu.csv.acc.params`.
pub fn beside_one(file: &Path, suffix: &str, out_dir: Option<&Path>) -> PathBuf {
    let p = input::without_gz(file);
    let p = match out_dir {
        Some(dir) => dir.join(p.file_name().unwrap_or(p.as_os_str())),
        None => p,
    };
    imu_dumper::io::outputs::with_suffix(&p, suffix)
}

/// Read several recordings in parallel, each error naming its files.
pub fn read_all(sources: &[Source<'_>]) -> Result<Vec<Recording>> {
    use rayon::prelude::*;
    sources
        .par_iter()
        .map(|s| {
            s.read()
                .map(|(r, _)| r)
                .with_context(|| format!("reading {}", s.describe()))
        })
        .collect()
}
