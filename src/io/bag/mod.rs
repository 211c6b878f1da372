//! ROS bags as recordings: `sensor_msgs/Imu` messages of one topic, read from
//!
//! - ROS 2 bags (rosbag2): MCAP storage ([`ros2::mcap`]: chunks uncompressed, zstd or lz4) and
//!   SQLite storage ([`ros2::sqlite`], `.db3`); the file itself or the bag folder with its
//!   metadata.yaml ([`metadata`]), split bags read file after file; rosbag2's zstd compression
//!   of whole files (`x.mcap.zstd`, `x.db3.zstd`) and of each message. Payloads are CDR
//!   ([`ros2::cdr`]).
//! - ROS 1 bags, format 2.0 ([`ros1`]): chunks uncompressed, bz2 or lz4, ROS 1's serialisation
//!   ([`ros1::imu`]).
//!
//! Which topic ([`BagOptions::topic`], or the only Imu topic) and which time
//! ([`StampSource`]: the header stamp, or the time the bag recorded the message) are chosen in
//! [`select`]; stamps a little out of order are re-sorted within a window ([`order`]). The
//! samples then take the path of a one-file text log ([`read_bag_recording`]: two
//! [`TriadFile`]s with the same stamps, paired by the same code, so the coarse-stamp rebuild,
//! repeated-message handling and warnings are shared), or are streamed
//! ([`for_each_bag_sample`], for `noise`). Units are SI (m/s^2, rad/s); orientation and
//! covariances are ignored.
//!
//! Invariants: every file is streamed through a bounded buffer, never held whole or mapped;
//! memory is the samples kept (by the caller) plus the re-sorting window; nothing from a file
//! can panic the reader: every malformed part is a [`BagError`] naming the file, the topic, the
//! message (its 1-based number on the topic) or the byte offset, and what was expected.

mod error;
mod imu;
mod metadata;
mod open;
mod order;
pub mod ros1;
pub mod ros2;
mod select;
#[cfg(test)]
mod test_util;

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

pub use error::{BagError, TopicSummary, TopicType};
pub use imu::{Imu, PayloadError};
pub use order::WINDOW;
pub use select::is_imu_type;

use crate::io::dumper::{pair_one_file, PairReport, TriadFile};
use crate::io::FormatError;
use crate::sample::Recording;

/// Which time a sample takes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum StampSource {
    /// The message's header stamp (the driver's time of the measurement).
    #[default]
    Header,
    /// The time the bag recorded the message (for drivers that stamp badly).
    Receive,
}

/// How to read a bag.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct BagOptions {
    /// The topic to read; `None`: the bag's only `sensor_msgs/Imu` topic.
    pub topic: Option<String>,
    pub stamp: StampSource,
}

/// What was read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BagRead {
    pub topic: String,
    /// Messages on the topic.
    pub messages: u64,
}

/// The name warnings and errors give the samples of a topic: `bag.mcap topic /imu/data_raw`.
pub fn sample_source(path: &Path, topic: &str) -> PathBuf {
    PathBuf::from(format!("{} topic {topic}", path.display()))
}

/// Stream the samples of the bag's IMU topic to `f(t_s, acc, gyr)` in time order, without
/// keeping them. Returns the samples passed on and what was read.
pub fn for_each_bag_sample(
    path: &Path,
    opts: &BagOptions,
    mut f: impl FnMut(f64, &Vector3<f64>, &Vector3<f64>),
) -> Result<(usize, BagRead), BagError> {
    let mut n = 0usize;
    let mut sink = |t: f64, _msg: u64, imu: &Imu| {
        n += 1;
        f(t, &imu.acc, &imu.gyr);
    };
    let read = run(path, opts, &mut sink)?;
    Ok((n, read))
}

fn run(path: &Path, opts: &BagOptions, sink: &mut select::Sink<'_>) -> Result<BagRead, BagError> {
    let mut sel = select::Selector::new(path, opts.topic.as_deref(), opts.stamp, sink);
    open::read_all(path, &mut sel)?;
    let (topic, messages) = sel.finish()?;
    Ok(BagRead { topic, messages })
}

/// Read the bag's IMU topic and pair its triads into a [`Recording`], as a one-file text log
/// is ([`crate::io::dumper::read_imu_recording`]); a sample's "line" in the warnings is its
/// message number on the topic.
pub fn read_bag_recording(
    path: &Path,
    opts: &BagOptions,
) -> Result<(Recording, PairReport, BagRead), FormatError> {
    let mut acc = TriadFile::empty(path);
    let mut gyr = TriadFile::empty(path);
    acc.numbered_as_messages();
    gyr.numbered_as_messages();
    let mut sink = |t: f64, msg: u64, imu: &Imu| {
        let line = usize::try_from(msg).unwrap_or(usize::MAX);
        acc.push_sample(t, imu.acc, line);
        gyr.push_sample(t, imu.gyr, line);
    };
    let read = run(path, opts, &mut sink)?;
    let name = sample_source(path, &read.topic);
    acc.path = name.clone();
    gyr.path = name;
    let (rec, report) = pair_one_file(acc, gyr)?;
    Ok((rec, report, read))
}
