//! Choosing the IMU topic and turning its messages into samples, whatever the container.
//!
//! The readers ([`super::ros2`], [`super::ros1`]) hand every connection and every message to a
//! [`Visit`]; [`Selector`] counts the messages of every topic (for the messages that make the
//! user choose), decodes those of the chosen topic, re-sorts them by the chosen time
//! ([`super::order`]) and passes them on in time order. Which topic is chosen is only final at
//! the end of the bag ([`Selector::finish`]): with no `--topic`, the first IMU topic seen is
//! decoded, and a second one seen later makes the whole read an error.
//!
//! Invariants: memory is the per-topic counts and the re-sorting window; a message is numbered
//! by its 1-based place on its topic in the order the bag stores them, across split files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::error::{BagError, TopicSummary, TopicType};
use super::imu::{Imu, PayloadError};
use super::order::{Reorder, WINDOW};
use super::ros1::imu::{decode_imu, IMU_MD5};
use super::ros2::decode_cdr_imu;
use super::StampSource;

/// How a connection's payloads are serialised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// ROS 2's CDR.
    Cdr,
    /// ROS 1's packed little-endian layout (ROS 1 bags, and MCAP's `ros1` encoding).
    Ros1,
    /// Anything else: the topic can be listed, not read.
    Other,
}

/// A topic as a container declares it.
pub struct Connection<'a> {
    /// The container's id, unique within one file.
    pub id: u32,
    pub topic: &'a str,
    pub type_name: &'a str,
    pub encoding: Encoding,
    /// The encoding as the container names it (`cdr`, `ros1`, `json`...).
    pub encoding_name: &'a str,
    /// ROS 1's md5sum of the definition, when the container has one.
    pub md5: Option<&'a str>,
}

/// What a container reader drives.
pub trait Visit {
    /// A new file of a split bag: its connection ids start afresh.
    fn start_file(&mut self, path: &Path);
    fn connection(&mut self, c: &Connection<'_>) -> Result<(), BagError>;
    /// Whether the payloads of connection `id` are needed (the others are only counted).
    fn wants(&self, id: u32) -> bool;
    /// A message of connection `id`, recorded at `receive_ns`; `data` may be empty when
    /// [`Visit::wants`] said no.
    fn message(&mut self, id: u32, receive_ns: i64, data: &[u8]) -> Result<(), BagError>;
}

/// Seconds of a count of nanoseconds, the whole seconds and the fraction converted apart so an
/// epoch time keeps its nanoseconds as far as an f64 can (a single division would round to
/// 256 ns).
pub fn ns_to_s(ns: i64) -> f64 {
    ns.div_euclid(1_000_000_000) as f64 + ns.rem_euclid(1_000_000_000) as f64 * 1e-9
}

pub fn is_imu_type(t: &str) -> bool {
    t == "sensor_msgs/msg/Imu" || t == "sensor_msgs/Imu"
}

struct Tally {
    topic: String,
    type_name: String,
    encoding: Encoding,
    /// As the container names it, for the message when it cannot be read.
    encoding_name: String,
    messages: u64,
    first_ns: i64,
    last_ns: i64,
}

impl Tally {
    fn summary(&self) -> TopicSummary {
        let span = (self.last_ns - self.first_ns) as f64 * 1e-9;
        TopicSummary {
            topic: self.topic.clone(),
            type_name: self.type_name.clone(),
            messages: self.messages,
            rate_hz: (self.messages > 1 && span > 0.0).then(|| (self.messages - 1) as f64 / span),
        }
    }
}

/// A sample of the chosen topic, in time order: seconds, its message number, the message.
pub type Sink<'s> = dyn FnMut(f64, u64, &Imu) + 's;

pub struct Selector<'s> {
    /// The bag as the user named it, for messages.
    bag: PathBuf,
    wanted: Option<String>,
    stamp: StampSource,
    topics: Vec<Tally>,
    /// Connection id of the current file to its topic.
    ids: HashMap<u32, usize>,
    /// The last id looked up and its topic: nearly every message is of the same connection.
    last_id: Option<(u32, usize)>,
    chosen: Option<usize>,
    order: Reorder<Imu>,
    /// The first header stamp, and whether any later one differs from it.
    first_stamp: Option<i64>,
    stamps_vary: bool,
    sink: &'s mut Sink<'s>,
}

impl<'s> Selector<'s> {
    pub fn new(
        bag: &Path,
        wanted: Option<&str>,
        stamp: StampSource,
        sink: &'s mut Sink<'s>,
    ) -> Self {
        Self {
            bag: bag.to_path_buf(),
            wanted: wanted.map(str::to_owned),
            stamp,
            topics: Vec::new(),
            ids: HashMap::new(),
            last_id: None,
            chosen: None,
            order: Reorder::new(WINDOW),
            first_stamp: None,
            stamps_vary: false,
            sink,
        }
    }

    fn chosen_name(&self) -> String {
        self.chosen
            .and_then(|i| self.topics.get(i))
            .map_or_else(String::new, |t| t.topic.clone())
    }

    fn payload_error(&self, message: u64, e: PayloadError) -> BagError {
        BagError::Payload {
            path: self.bag.clone(),
            topic: self.chosen_name(),
            message,
            field: e.field,
            expected: e.expected,
        }
    }

    fn imu_summaries(&self) -> Vec<TopicSummary> {
        self.topics
            .iter()
            .filter(|t| is_imu_type(&t.type_name))
            .map(Tally::summary)
            .collect()
    }

    /// Pass on what the window still holds and check that the topic chosen is the one: the
    /// name of the topic read and its message count.
    pub fn finish(mut self) -> Result<(String, u64), BagError> {
        let sink = &mut *self.sink;
        self.order
            .finish(&mut |key, seq, imu: Imu| sink(ns_to_s(key), seq, &imu));
        let imu = self.imu_summaries();
        let path = self.bag.clone();
        let topic = match &self.wanted {
            Some(w) => match self.topics.iter().find(|t| &t.topic == w) {
                None => {
                    return Err(BagError::NoSuchTopic {
                        path,
                        topic: w.clone(),
                        imu_topics: imu,
                    })
                }
                Some(t) if !is_imu_type(&t.type_name) => {
                    return Err(BagError::WrongType {
                        path,
                        topic: w.clone(),
                        found: t.type_name.clone(),
                        imu_topics: imu,
                    })
                }
                Some(t) => t,
            },
            None => match imu.len() {
                0 => {
                    return Err(BagError::NoImuTopic {
                        path,
                        topics: self
                            .topics
                            .iter()
                            .map(|t| TopicType {
                                topic: t.topic.clone(),
                                type_name: t.type_name.clone(),
                            })
                            .collect(),
                    })
                }
                1 => {
                    let t = self.chosen.and_then(|i| self.topics.get(i));
                    if let Some(t) = t {
                        tracing::info!(
                            "{}: reading topic {}, the only sensor_msgs/msg/Imu topic ({} messages)",
                            path.display(),
                            t.topic,
                            t.messages
                        );
                    }
                    match t {
                        Some(t) => t,
                        None => {
                            return Err(BagError::NoImuTopic {
                                path,
                                topics: vec![],
                            })
                        }
                    }
                }
                _ => {
                    return Err(BagError::SeveralImuTopics {
                        path,
                        imu_topics: imu,
                    })
                }
            },
        };
        if topic.encoding == Encoding::Other {
            return Err(BagError::Encoding {
                path,
                topic: topic.topic.clone(),
                encoding: topic.encoding_name.clone(),
            });
        }
        if topic.messages == 0 {
            return Err(BagError::NoMessages {
                path,
                topic: topic.topic.clone(),
            });
        }
        if let (StampSource::Header, Some(stamp_ns), false, true) = (
            self.stamp,
            self.first_stamp,
            self.stamps_vary,
            topic.messages > 1,
        ) {
            return Err(BagError::ConstantStamps {
                path,
                topic: topic.topic.clone(),
                messages: topic.messages,
                stamp_ns,
            });
        }
        Ok((topic.topic.clone(), topic.messages))
    }
}

impl Selector<'_> {
    fn topic_of(&self, id: u32) -> Option<usize> {
        match self.last_id {
            Some((i, idx)) if i == id => Some(idx),
            _ => self.ids.get(&id).copied(),
        }
    }
}

impl Visit for Selector<'_> {
    fn start_file(&mut self, _path: &Path) {
        self.ids.clear();
        self.last_id = None;
    }

    fn connection(&mut self, c: &Connection<'_>) -> Result<(), BagError> {
        let idx = match self.topics.iter().position(|t| t.topic == c.topic) {
            Some(i) => i,
            None => {
                self.topics.push(Tally {
                    topic: c.topic.to_owned(),
                    type_name: c.type_name.to_owned(),
                    encoding: c.encoding,
                    encoding_name: c.encoding_name.to_owned(),
                    messages: 0,
                    first_ns: 0,
                    last_ns: 0,
                });
                self.topics.len() - 1
            }
        };
        self.ids.insert(c.id, idx);
        self.last_id = None;
        let imu = is_imu_type(c.type_name);
        let take =
            self.chosen.is_none() && imu && self.wanted.as_deref().is_none_or(|w| w == c.topic);
        if take {
            self.chosen = Some(idx);
        }
        if imu && self.chosen == Some(idx) {
            if let Some(md5) = c.md5.filter(|&m| m != IMU_MD5 && m != "*") {
                return Err(BagError::Md5 {
                    path: self.bag.clone(),
                    topic: c.topic.to_owned(),
                    found: md5.to_owned(),
                    expected: IMU_MD5,
                });
            }
        }
        Ok(())
    }

    fn wants(&self, id: u32) -> bool {
        self.chosen.is_some() && self.topic_of(id) == self.chosen
    }

    fn message(&mut self, id: u32, receive_ns: i64, data: &[u8]) -> Result<(), BagError> {
        let Some(idx) = self.topic_of(id) else {
            return Err(BagError::UnknownConnection {
                path: self.bag.clone(),
                id,
            });
        };
        self.last_id = Some((id, idx));
        let Some(t) = self.topics.get_mut(idx) else {
            return Ok(());
        };
        if t.messages == 0 {
            t.first_ns = receive_ns;
        }
        t.first_ns = t.first_ns.min(receive_ns);
        t.last_ns = t.last_ns.max(receive_ns);
        t.messages += 1;
        let (n, encoding) = (t.messages, t.encoding);
        if self.chosen != Some(idx) {
            return Ok(());
        }
        let imu = match encoding {
            Encoding::Cdr => decode_cdr_imu(data),
            Encoding::Ros1 => decode_imu(data),
            Encoding::Other => return Ok(()),
        }
        .map_err(|e| self.payload_error(n, e))?;
        match self.first_stamp {
            None => self.first_stamp = Some(imu.stamp_ns),
            Some(f) => self.stamps_vary |= f != imu.stamp_ns,
        }
        let key = match self.stamp {
            StampSource::Header => imu.stamp_ns,
            StampSource::Receive => receive_ns,
        };
        let sink = &mut *self.sink;
        self.order
            .push(key, n, imu, &mut |key, seq, imu: Imu| {
                sink(ns_to_s(key), seq, &imu)
            })
            .map_err(|late| BagError::OutOfOrder {
                path: self.bag.clone(),
                topic: self.chosen_name(),
                message: late.seq,
                stamp_ns: late.key,
                prev_message: late.prev_seq,
                prev_ns: late.prev_key,
                window: WINDOW,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::super::ros1;
    use super::*;

    fn conn<'a>(
        id: u32,
        topic: &'a str,
        type_name: &'a str,
        md5: Option<&'a str>,
    ) -> Connection<'a> {
        Connection {
            id,
            topic,
            type_name,
            encoding: Encoding::Ros1,
            encoding_name: "ros1",
            md5,
        }
    }

    fn imu(stamp_s: u32) -> Vec<u8> {
        ros1::imu::tests::encode(0, stamp_s, 0, "", [0.0; 3], [0.0, 0.0, 9.8])
    }

    #[test]
    fn the_first_imu_topic_is_read_and_others_only_counted() {
        let mut got = Vec::new();
        let mut sink = |t: f64, n: u64, _: &Imu| got.push((t, n));
        let mut s = Selector::new(Path::new("b.bag"), None, StampSource::Header, &mut sink);
        s.connection(&conn(
            1,
            "/imu",
            "sensor_msgs/Imu",
            Some(ros1::imu::IMU_MD5),
        ))
        .unwrap();
        s.connection(&conn(2, "/temp", "sensor_msgs/Temperature", None))
            .unwrap();
        for k in 0..3 {
            assert!(s.wants(1) && !s.wants(2));
            s.message(1, k, &imu(10 + k as u32)).unwrap();
            s.message(2, k, &[]).unwrap();
        }
        assert_eq!(s.finish().unwrap(), ("/imu".to_owned(), 3));
        assert_eq!(got, vec![(10.0, 1), (11.0, 2), (12.0, 3)]);
    }

    #[test]
    fn a_wrong_md5sum_and_an_undeclared_connection_are_errors() {
        let mut sink = |_: f64, _: u64, _: &Imu| {};
        let mut s = Selector::new(Path::new("b.bag"), None, StampSource::Header, &mut sink);
        let e = s
            .connection(&conn(1, "/imu", "sensor_msgs/Imu", Some("0123")))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("md5sum is 0123, not sensor_msgs/Imu's 6a62c6daae103f4ff57a132d6f95cec2"),
            "{e}"
        );
        let e = s.message(9, 0, &[]).unwrap_err().to_string();
        assert!(e.contains("connection 9, which no connection"), "{e}");
    }

    #[test]
    fn a_bad_payload_names_topic_message_and_field() {
        let mut sink = |_: f64, _: u64, _: &Imu| {};
        let mut s = Selector::new(
            Path::new("b.bag"),
            Some("/imu"),
            StampSource::Receive,
            &mut sink,
        );
        s.connection(&conn(4, "/imu", "sensor_msgs/Imu", None))
            .unwrap();
        s.message(4, 0, &imu(1)).unwrap();
        let e = s.message(4, 1, &imu(1)[..30]).unwrap_err().to_string();
        assert!(
            e.starts_with("b.bag topic /imu, message 2: orientation: expected"),
            "{e}"
        );
    }
}
