//! What can be wrong with a bag, as one typed error: the file, the topic, the message number,
//! the field and what was expected, so a message can be acted on without opening the bag.

use std::fmt;
use std::path::PathBuf;

/// An IMU topic of a bag, for the messages that make the user choose one.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicSummary {
    pub topic: String,
    pub type_name: String,
    pub messages: u64,
    /// Messages per second of record time; `None` with fewer than two messages.
    pub rate_hz: Option<f64>,
}

impl fmt::Display for TopicSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({} messages", self.topic, self.messages)?;
        match self.rate_hz {
            Some(r) => write!(f, ", {r:.1} Hz)"),
            None => f.write_str(")"),
        }
    }
}

/// The topics of a list, comma separated, or "none".
pub struct List<'a, T>(pub &'a [T]);

impl<T: fmt::Display> fmt::Display for List<'_, T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("none");
        }
        for (i, t) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{t}")?;
        }
        Ok(())
    }
}

/// Nanoseconds shown as seconds with all nine decimals, exactly.
pub struct Stamp(pub i64);

impl fmt::Display for Stamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (s, ns) = (
            self.0.div_euclid(1_000_000_000),
            self.0.rem_euclid(1_000_000_000),
        );
        write!(f, "{s}.{ns:09}")
    }
}

/// A topic and its type, for the message of a bag without IMU topic.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicType {
    pub topic: String,
    pub type_name: String,
}

impl fmt::Display for TopicType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.topic, self.type_name)
    }
}

/// Everything that can be wrong with a bag or with the topic asked of it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// The operating system refused to read the file.
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// The file is none of the bag formats read here.
    #[error(
        "{}: not a ROS bag (expected an MCAP file, a rosbag2 SQLite file, a ROS 1 bag 2.0, \
         one of them zstd-compressed, or a rosbag2 folder with metadata.yaml): {found}",
        path.display()
    )]
    NotABag { path: PathBuf, found: String },

    /// The file ends inside a record or a chunk.
    #[error("{}: the bag is cut short: {what}", path.display())]
    Truncated { path: PathBuf, what: String },

    /// A record of the container is not what the format says.
    #[error("{}: at byte {offset}: {what}", path.display())]
    Malformed {
        path: PathBuf,
        offset: u64,
        what: String,
    },

    /// A message refers to a connection (channel, topic id) that no record declares.
    #[error(
        "{}: a message of connection {id}, which no connection (channel, topic) record declares",
        path.display()
    )]
    UnknownConnection { path: PathBuf, id: u32 },

    /// A compressed part cannot be decompressed.
    #[error("{}: {what} cannot be decompressed", path.display())]
    Decompress {
        path: PathBuf,
        what: String,
        #[source]
        source: std::io::Error,
    },

    /// The MCAP reader refused the file.
    #[error("{}: not a readable MCAP file", path.display())]
    Mcap {
        path: PathBuf,
        #[source]
        source: mcap::McapError,
    },

    /// SQLite refused the file or its rosbag2 tables.
    #[error("{}: not a readable rosbag2 SQLite file ({what})", path.display())]
    Sqlite {
        path: PathBuf,
        what: &'static str,
        #[source]
        source: rusqlite::Error,
    },

    /// metadata.yaml cannot be used.
    #[error("{}: {what}", path.display())]
    Metadata { path: PathBuf, what: String },

    /// A message of the IMU topic is not a `sensor_msgs/Imu` as its encoding lays it out.
    #[error(
        "{} topic {topic}, message {message}: {field}: expected {expected}",
        path.display()
    )]
    Payload {
        path: PathBuf,
        topic: String,
        /// 1-based, counted on the topic.
        message: u64,
        field: &'static str,
        expected: String,
    },

    /// The topic's connection says Imu but its definition is another one.
    #[error(
        "{} topic {topic}: the connection's md5sum is {found}, not sensor_msgs/Imu's {expected}",
        path.display()
    )]
    Md5 {
        path: PathBuf,
        topic: String,
        found: String,
        expected: &'static str,
    },

    /// No topic of the bag holds `sensor_msgs/Imu` messages.
    #[error(
        "{}: no sensor_msgs/msg/Imu topic; the bag has: {}",
        path.display(),
        List(topics)
    )]
    NoImuTopic {
        path: PathBuf,
        topics: Vec<TopicType>,
    },

    /// More than one IMU topic and no `--topic`.
    #[error(
        "{}: several sensor_msgs/msg/Imu topics, choose one with --topic: {}",
        path.display(),
        List(imu_topics)
    )]
    SeveralImuTopics {
        path: PathBuf,
        imu_topics: Vec<TopicSummary>,
    },

    /// `--topic` names a topic the bag does not have.
    #[error(
        "{}: no topic {topic}; the sensor_msgs/msg/Imu topics are: {}",
        path.display(),
        List(imu_topics)
    )]
    NoSuchTopic {
        path: PathBuf,
        topic: String,
        imu_topics: Vec<TopicSummary>,
    },

    /// `--topic` names a topic of another type.
    #[error(
        "{}: topic {topic} is of type {found}, not sensor_msgs/msg/Imu; the Imu topics are: {}",
        path.display(),
        List(imu_topics)
    )]
    WrongType {
        path: PathBuf,
        topic: String,
        found: String,
        imu_topics: Vec<TopicSummary>,
    },

    /// The topic's messages are in an encoding read here neither as CDR nor as ROS 1's.
    #[error(
        "{} topic {topic}: messages encoded as `{encoding}`, expected cdr (ROS 2) or ros1",
        path.display()
    )]
    Encoding {
        path: PathBuf,
        topic: String,
        encoding: String,
    },

    /// Every header stamp of the topic is the same (a driver that does not stamp).
    #[error(
        "{} topic {topic}: all {messages} header stamps are {} s: the driver does not stamp its \
         messages; use --stamp receive (the time the bag recorded each message)",
        path.display(),
        Stamp(*stamp_ns)
    )]
    ConstantStamps {
        path: PathBuf,
        topic: String,
        messages: u64,
        stamp_ns: i64,
    },

    /// The topic is there but has no message.
    #[error("{} topic {topic}: no messages", path.display())]
    NoMessages { path: PathBuf, topic: String },

    /// A stamp is earlier than one already passed on, more messages back than the window
    /// that re-sorts them holds.
    #[error(
        "{} topic {topic}, message {message}: stamp {} s is earlier than {} s of message \
         {prev_message}, more than {window} messages out of order; the header stamps are not \
         usable as they are: try --stamp receive (the time the bag recorded each message)",
        path.display(),
        Stamp(*stamp_ns),
        Stamp(*prev_ns)
    )]
    OutOfOrder {
        path: PathBuf,
        topic: String,
        message: u64,
        stamp_ns: i64,
        prev_message: u64,
        prev_ns: i64,
        window: usize,
    },
}
