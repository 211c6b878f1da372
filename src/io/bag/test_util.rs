//! Helpers for the readers' tests: a visitor that records what it is handed, and small bag
//! writers (ROS 1 records, MCAP through the `mcap` crate's writer).

use std::io::Write;
use std::path::Path;

use super::error::BagError;
use super::select::{Connection, Visit};

/// Everything a reader handed over.
#[derive(Default, Debug)]
pub struct Recorder {
    /// Only this connection's payloads are wanted (all when `None`).
    pub only: Option<u32>,
    pub connections: Vec<(u32, String, String, Option<String>)>,
    pub messages: Vec<(u32, i64, Vec<u8>)>,
}

impl Visit for Recorder {
    fn start_file(&mut self, _path: &Path) {}
    fn connection(&mut self, c: &Connection<'_>) -> Result<(), BagError> {
        self.connections.push((
            c.id,
            c.topic.to_owned(),
            c.type_name.to_owned(),
            c.md5.map(str::to_owned),
        ));
        Ok(())
    }
    fn wants(&self, id: u32) -> bool {
        self.only.is_none_or(|o| o == id)
    }
    fn message(&mut self, id: u32, receive_ns: i64, data: &[u8]) -> Result<(), BagError> {
        self.messages.push((id, receive_ns, data.to_vec()));
        Ok(())
    }
}

pub fn ros1_record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let mut h = Vec::new();
    for (name, value) in fields {
        h.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        h.extend(name.as_bytes());
        h.push(b'=');
        h.extend(*value);
    }
    out.extend((h.len() as u32).to_le_bytes());
    out.extend(h);
    out.extend((data.len() as u32).to_le_bytes());
    out.extend(data);
}

/// A ROS 1 bag with one connection and `payloads` as its messages (times 1 s apart), in one
/// chunk compressed as `compression` says.
pub fn ros1_bag(compression: &str, payloads: &[Vec<u8>]) -> Vec<u8> {
    let mut bag = b"#ROSBAG V2.0\n".to_vec();
    ros1_record(
        &mut bag,
        &[("op", &[0x03]), ("index_pos", &0u64.to_le_bytes())],
        &[b' '; 100],
    );
    let mut conn = Vec::new();
    for (k, v) in [
        ("topic", b"/imu".as_slice()),
        ("type", b"sensor_msgs/Imu".as_slice()),
        ("md5sum", super::ros1::IMU_MD5.as_bytes()),
    ] {
        conn.extend(((k.len() + 1 + v.len()) as u32).to_le_bytes());
        conn.extend(k.as_bytes());
        conn.push(b'=');
        conn.extend(v);
    }
    let mut chunk = Vec::new();
    ros1_record(
        &mut chunk,
        &[
            ("op", &[0x07]),
            ("conn", &5u32.to_le_bytes()),
            ("topic", b"/imu"),
        ],
        &conn,
    );
    for (i, p) in payloads.iter().enumerate() {
        let mut t = (i as u32 + 1).to_le_bytes().to_vec();
        t.extend(7u32.to_le_bytes());
        ros1_record(
            &mut chunk,
            &[("op", &[0x02]), ("conn", &5u32.to_le_bytes()), ("time", &t)],
            p,
        );
    }
    let packed = match compression {
        "none" => chunk.clone(),
        "bz2" => {
            let mut e = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::fast());
            e.write_all(&chunk).unwrap();
            e.finish().unwrap()
        }
        "lz4" => {
            let mut e = lz4_flex::frame::FrameEncoder::new(Vec::new());
            e.write_all(&chunk).unwrap();
            e.finish().unwrap()
        }
        other => panic!("{other}"),
    };
    ros1_record(
        &mut bag,
        &[
            ("op", &[0x05]),
            ("compression", compression.as_bytes()),
            ("size", &(chunk.len() as u32).to_le_bytes()),
        ],
        &packed,
    );
    // The index part: a connection record again, as rosbag writes it.
    ros1_record(
        &mut bag,
        &[
            ("op", &[0x07]),
            ("conn", &5u32.to_le_bytes()),
            ("topic", b"/imu"),
        ],
        &conn,
    );
    bag
}

/// An MCAP with one `cdr` Imu channel and `payloads` as its messages.
pub fn mcap_file(compression: Option<mcap::Compression>, payloads: &[Vec<u8>]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(compression)
        .chunk_size(Some(2048))
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let schema = w.add_schema("sensor_msgs/msg/Imu", "ros2msg", b"").unwrap();
    let ch = w
        .add_channel(schema, "/imu", "cdr", &Default::default())
        .unwrap();
    for (i, p) in payloads.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: i as u32,
            log_time: (i as u64 + 1) * 1_000_000,
            publish_time: 0,
        };
        w.write_to_known_channel(&header, p).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}
