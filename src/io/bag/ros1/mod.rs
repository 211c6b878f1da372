//! ROS 1 bags (format 2.0), streamed: records are read one at a time from the file, and a chunk
//! is decompressed (none, bz2, lz4 frame) as its records are read, so neither the file nor a
//! chunk is ever held whole.
//!
//! A bag is `#ROSBAG V2.0\n`, a bag header record, then chunks (each followed by its index
//! records) and, at the end, the connection and chunk-info records of the index. Connection
//! records also come inside the chunks, before the first message that uses them, so one pass
//! from the front sees every connection before its messages; the index is not needed.
//!
//! Invariants: no allocation by a length the file states beyond the bytes actually there (a
//! record's data is read as it arrives; a header is at most [`MAX_HEADER`]); a chunk's records
//! end exactly at the size its header declares, else the chunk is reported.

pub mod imu;
pub mod record;

use std::io::{self, Read};
use std::path::Path;

pub use imu::IMU_MD5;
use record::{op, Fields};

use super::error::BagError;
use super::select::{Connection, Encoding, Visit};

pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

/// Record headers are a few fields; a larger one is damage, not a header.
const MAX_HEADER: u32 = 1 << 20;

/// The data held of one record: a connection's definition, or a message of the topic read (an
/// Imu is about 300 bytes). Larger is damage; it is refused before it is read.
const MAX_DATA: u64 = 16 << 20;

/// Counts the bytes read, for the offsets errors name.
struct Counted<R> {
    inner: R,
    pos: u64,
}

impl<R: Read> Read for Counted<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.pos += n as u64;
        Ok(n)
    }
}

/// Where the records being read are: the file, or the uncompressed content of a chunk.
#[derive(Clone, Copy)]
enum Place {
    File,
    Chunk { at: u64, compression: Compression },
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Compression {
    None,
    Bz2,
    Lz4,
}

impl Compression {
    fn name(self) -> &'static str {
        match self {
            Compression::None => "none",
            Compression::Bz2 => "bz2",
            Compression::Lz4 => "lz4",
        }
    }
}

struct Reader<'v> {
    path: std::path::PathBuf,
    visit: &'v mut dyn Visit,
    /// Reused for message payloads.
    buf: Vec<u8>,
}

/// Read a ROS 1 bag from `input` (positioned at its start), handing every connection and
/// message to `v`.
pub fn read(path: &Path, input: impl Read, v: &mut dyn Visit) -> Result<(), BagError> {
    let mut r = Counted {
        inner: input,
        pos: 0,
    };
    let mut magic = [0u8; 13];
    let mut reader = Reader {
        path: path.to_path_buf(),
        visit: v,
        buf: Vec::new(),
    };
    let got = read_full(&mut r, &mut magic).map_err(|e| reader.io(e))?;
    if got < MAGIC.len() || magic != MAGIC {
        return Err(BagError::NotABag {
            path: path.to_path_buf(),
            found: "no `#ROSBAG V2.0` line at the start".into(),
        });
    }
    reader.records(&mut r, Place::File, None)
}

/// Read into `buf` until it is full or the input ends; the bytes read.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

impl Reader<'_> {
    fn io(&self, source: io::Error) -> BagError {
        BagError::Io {
            path: self.path.clone(),
            source,
        }
    }

    fn where_(place: Place, pos: u64) -> String {
        match place {
            Place::File => format!("the record at byte {pos}"),
            Place::Chunk { at, compression } => format!(
                "the record at byte {pos} of the {}-compressed chunk at byte {at}",
                compression.name()
            ),
        }
    }

    /// A read error inside a compressed chunk is the decompressor's; elsewhere the file's.
    fn read_error(&self, place: Place, pos: u64, e: io::Error) -> BagError {
        match place {
            Place::Chunk {
                at,
                compression: c @ (Compression::Bz2 | Compression::Lz4),
            } if e.kind() != io::ErrorKind::UnexpectedEof => BagError::Decompress {
                path: self.path.clone(),
                what: format!(
                    "the {}-compressed chunk at byte {at} (at byte {pos} of its content)",
                    c.name()
                ),
                source: e,
            },
            _ if e.kind() == io::ErrorKind::UnexpectedEof => BagError::Truncated {
                path: self.path.clone(),
                what: format!("{} ends early", Self::where_(place, pos)),
            },
            _ => self.io(e),
        }
    }

    fn malformed(&self, place: Place, pos: u64, what: String) -> BagError {
        let offset = match place {
            Place::File => pos,
            Place::Chunk { at, .. } => at,
        };
        BagError::Malformed {
            path: self.path.clone(),
            offset,
            what: match place {
                Place::File => what,
                Place::Chunk { .. } => format!("{}: {what}", Self::where_(place, pos)),
            },
        }
    }

    /// Read records until the input ends (`limit` None: the file) or exactly `limit` bytes
    /// (a chunk's declared size).
    fn records<R: Read>(
        &mut self,
        r: &mut Counted<R>,
        place: Place,
        limit: Option<u64>,
    ) -> Result<(), BagError> {
        let mut header = Vec::new();
        loop {
            let start = r.pos;
            if limit.is_some_and(|l| start >= l) {
                return Ok(());
            }
            let mut len4 = [0u8; 4];
            let got = read_full(r, &mut len4).map_err(|e| self.read_error(place, start, e))?;
            if got == 0 && limit.is_none() {
                return Ok(());
            }
            if got < 4 {
                return Err(self.read_error(place, start, io::ErrorKind::UnexpectedEof.into()));
            }
            let header_len = u32::from_le_bytes(len4);
            if header_len > MAX_HEADER {
                return Err(self.malformed(
                    place,
                    start,
                    format!(
                        "a record header of at most {MAX_HEADER} bytes, found one of {header_len}"
                    ),
                ));
            }
            header.clear();
            let got = r
                .by_ref()
                .take(u64::from(header_len))
                .read_to_end(&mut header)
                .map_err(|e| self.read_error(place, start, e))?;
            let mut len4 = [0u8; 4];
            if got < header_len as usize
                || read_full(r, &mut len4).map_err(|e| self.read_error(place, start, e))? < 4
            {
                return Err(self.read_error(place, start, io::ErrorKind::UnexpectedEof.into()));
            }
            let data_len = u64::from(u32::from_le_bytes(len4));
            if let Some(l) = limit {
                if r.pos + data_len > l {
                    return Err(self.malformed(
                        place,
                        start,
                        format!("data of {data_len} bytes, past the end of the chunk ({l} bytes)"),
                    ));
                }
            }
            let fields = Fields::parse(&header).map_err(|w| self.malformed(place, start, w))?;
            let opcode = fields.op().map_err(|w| self.malformed(place, start, w))?;
            match opcode {
                op::CHUNK if matches!(place, Place::File) => {
                    self.chunk(r, &fields, start, data_len)?;
                }
                // A message of a topic not read (a camera's, say) is skipped unbuffered: only
                // the read topic's payloads are held, one at a time.
                op::MSG_DATA if !self.wanted(&fields) => {
                    self.message(&fields, &[]).map_err(|e| match e {
                        Err2::Field(w) => self.malformed(place, start, w),
                        Err2::Bag(b) => b,
                    })?;
                    let skipped = io::copy(&mut r.by_ref().take(data_len), &mut io::sink())
                        .map_err(|e| self.read_error(place, start, e))?;
                    if skipped < data_len {
                        return Err(self.read_error(
                            place,
                            start,
                            io::ErrorKind::UnexpectedEof.into(),
                        ));
                    }
                }
                op::CONNECTION | op::MSG_DATA if data_len > MAX_DATA => {
                    return Err(self.malformed(
                        place,
                        start,
                        format!(
                            "a connection or IMU message of at most {MAX_DATA} bytes, found one of \
                             {data_len}"
                        ),
                    ));
                }
                op::CONNECTION | op::MSG_DATA => {
                    self.buf.clear();
                    let got = r
                        .by_ref()
                        .take(data_len)
                        .read_to_end(&mut self.buf)
                        .map_err(|e| self.read_error(place, start, e))?;
                    if (got as u64) < data_len {
                        return Err(self.read_error(
                            place,
                            start,
                            io::ErrorKind::UnexpectedEof.into(),
                        ));
                    }
                    let data = std::mem::take(&mut self.buf);
                    let res = if opcode == op::CONNECTION {
                        self.connection(&fields, &data)
                    } else {
                        self.message(&fields, &data)
                    };
                    self.buf = data;
                    res.map_err(|e| match e {
                        Err2::Field(w) => self.malformed(place, start, w),
                        Err2::Bag(b) => b,
                    })?;
                }
                // The bag header, the index records, and anything newer: not needed.
                _ => {
                    let skipped = io::copy(&mut r.by_ref().take(data_len), &mut io::sink())
                        .map_err(|e| self.read_error(place, start, e))?;
                    if skipped < data_len {
                        return Err(self.read_error(
                            place,
                            start,
                            io::ErrorKind::UnexpectedEof.into(),
                        ));
                    }
                }
            }
        }
    }

    /// A chunk: its records, decompressed as they are read.
    fn chunk<R: Read>(
        &mut self,
        r: &mut Counted<R>,
        fields: &Fields<'_>,
        at: u64,
        data_len: u64,
    ) -> Result<(), BagError> {
        let place = Place::File;
        let compression = match fields
            .need("compression")
            .map_err(|w| self.malformed(place, at, w))?
        {
            b"none" => Compression::None,
            b"bz2" => Compression::Bz2,
            b"lz4" => Compression::Lz4,
            other => {
                return Err(self.malformed(
                    place,
                    at,
                    format!(
                        "chunk compression none, bz2 or lz4, found `{}`",
                        String::from_utf8_lossy(other)
                    ),
                ))
            }
        };
        let size = u64::from(
            fields
                .u32("size")
                .map_err(|w| self.malformed(place, at, w))?,
        );
        let data_start = r.pos;
        let mut raw = r.by_ref().take(data_len);
        let inner: Box<dyn Read + '_> = match compression {
            Compression::None => Box::new(&mut raw),
            Compression::Bz2 => Box::new(bzip2::read::BzDecoder::new(&mut raw)),
            Compression::Lz4 => Box::new(lz4_flex::frame::FrameDecoder::new(&mut raw)),
        };
        let mut content = Counted { inner, pos: 0 };
        let chunk_place = Place::Chunk { at, compression };
        self.records(&mut content, chunk_place, Some(size))?;
        drop(content);
        // Whatever follows the records in the compressed data (an lz4 end mark) is passed.
        io::copy(&mut raw, &mut io::sink()).map_err(|e| self.read_error(place, at, e))?;
        if r.pos - data_start < data_len {
            return Err(BagError::Truncated {
                path: self.path.clone(),
                what: format!(
                    "the chunk at byte {at} ends after {} of its {data_len} bytes",
                    r.pos - data_start
                ),
            });
        }
        Ok(())
    }

    fn connection(&mut self, header: &Fields<'_>, data: &[u8]) -> Result<(), Err2> {
        let id = header.u32("conn").map_err(Err2::Field)?;
        let topic = header.text("topic").map_err(Err2::Field)?;
        let info = Fields::parse(data).map_err(|w| Err2::Field(format!("connection {id}: {w}")))?;
        let type_name = info.text("type").map_err(Err2::Field)?;
        let md5 = info.text("md5sum").ok();
        self.visit
            .connection(&Connection {
                id,
                topic: &topic,
                type_name: &type_name,
                encoding: Encoding::Ros1,
                encoding_name: "ros1",
                md5: md5.as_deref(),
            })
            .map_err(Err2::Bag)
    }

    /// Whether the message with this header is of the topic read (a header without a usable
    /// `conn` is left to [`Reader::message`] to report).
    fn wanted(&self, header: &Fields<'_>) -> bool {
        header.u32("conn").map_or(true, |id| self.visit.wants(id))
    }

    fn message(&mut self, header: &Fields<'_>, data: &[u8]) -> Result<(), Err2> {
        let id = header.u32("conn").map_err(Err2::Field)?;
        let t = header.time_ns("time").map_err(Err2::Field)?;
        let data = if self.visit.wants(id) { data } else { &[] };
        self.visit.message(id, t, data).map_err(Err2::Bag)
    }
}

/// A record's field problem (placed by the caller) or the visitor's own error.
enum Err2 {
    Field(String),
    Bag(BagError),
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{ros1_bag, ros1_record, Recorder};
    use super::*;
    use proptest::prelude::*;

    fn read_bytes(bytes: &[u8]) -> Result<Recorder, BagError> {
        let mut r = Recorder::default();
        read(Path::new("t.bag"), bytes, &mut r)?;
        Ok(r)
    }

    fn payloads() -> Vec<Vec<u8>> {
        (0..20u32)
            .map(|i| imu::tests::encode(i, 100 + i, 5, "imu", [0.1; 3], [9.8; 3]))
            .collect()
    }

    #[test]
    fn every_chunk_compression_gives_the_connection_and_the_messages() {
        for c in ["none", "bz2", "lz4"] {
            let r = read_bytes(&ros1_bag(c, &payloads())).unwrap();
            // Once in the chunk, once in the index.
            assert_eq!(r.connections.len(), 2, "{c}");
            assert_eq!(
                r.connections[0],
                (
                    5,
                    "/imu".into(),
                    "sensor_msgs/Imu".into(),
                    Some(IMU_MD5.into())
                )
            );
            assert_eq!(r.messages.len(), 20, "{c}");
            assert_eq!(r.messages[3].1, 4_000_000_007);
            assert_eq!(r.messages[3].2, payloads()[3]);
        }
    }

    #[test]
    fn a_chunk_that_lies_about_its_size_is_reported() {
        let mut bag = b"#ROSBAG V2.0\n".to_vec();
        let mut inner = Vec::new();
        ros1_record(&mut inner, &[("op", &[0x04])], &[0; 10]);
        // Declares 1000 bytes of records, holds 28.
        ros1_record(
            &mut bag,
            &[
                ("op", &[0x05]),
                ("compression", b"none"),
                ("size", &1000u32.to_le_bytes()),
            ],
            &inner,
        );
        let e = read_bytes(&bag).unwrap_err().to_string();
        assert!(
            e.contains("cut short") && e.contains("chunk at byte 13"),
            "{e}"
        );
        let mut bag = b"#ROSBAG V2.0\n".to_vec();
        ros1_record(
            &mut bag,
            &[
                ("op", &[0x05]),
                ("compression", b"zip"),
                ("size", &0u32.to_le_bytes()),
            ],
            &[],
        );
        let e = read_bytes(&bag).unwrap_err().to_string();
        assert!(
            e.contains("chunk compression none, bz2 or lz4, found `zip`"),
            "{e}"
        );
    }

    #[test]
    fn a_huge_header_length_is_refused_without_allocating_it() {
        let mut bag = b"#ROSBAG V2.0\n".to_vec();
        bag.extend(u32::MAX.to_le_bytes());
        let e = read_bytes(&bag).unwrap_err().to_string();
        assert!(e.contains("a record header of at most"), "{e}");
        assert!(read_bytes(b"#ROSBAG V1.2\n")
            .unwrap_err()
            .to_string()
            .contains("not a ROS bag"));
    }

    #[test]
    fn a_large_message_of_another_topic_is_skipped_and_one_of_the_topic_refused() {
        let mut bag = ros1_bag("none", &payloads());
        let big = vec![7u8; (MAX_DATA + 1) as usize];
        let mut t = 99u32.to_le_bytes().to_vec();
        t.extend(0u32.to_le_bytes());
        ros1_record(
            &mut bag,
            &[("op", &[0x02]), ("conn", &6u32.to_le_bytes()), ("time", &t)],
            &big,
        );
        let mut r = Recorder {
            only: Some(5),
            ..Recorder::default()
        };
        read(Path::new("t.bag"), bag.as_slice(), &mut r).unwrap();
        assert_eq!(r.messages.len(), 21);
        assert!(r.messages[20].2.is_empty(), "not buffered");
        let e = read_bytes(&bag).unwrap_err().to_string();
        assert!(e.contains("IMU message of at most 16777216 bytes"), "{e}");
    }

    proptest! {
        #[test]
        fn every_truncation_is_an_error_never_a_panic(cut in 13usize..4000, c in 0usize..3) {
            let bag = ros1_bag(["none", "bz2", "lz4"][c], &payloads());
            let cut = cut.min(bag.len() - 1);
            // A cut exactly between records reads what is there; anything else is an error.
            if let Ok(r) = read_bytes(&bag[..cut]) {
                prop_assert!(r.messages.len() <= 20);
            }
        }

        #[test]
        fn arbitrary_bytes_after_the_magic_never_panic(tail in proptest::collection::vec(any::<u8>(), 0..600)) {
            let mut bag = b"#ROSBAG V2.0\n".to_vec();
            bag.extend(tail);
            let _ = read_bytes(&bag);
        }

        #[test]
        fn damaged_bytes_in_a_bag_never_panic(pos in 13usize..3000, byte in any::<u8>(), c in 0usize..3) {
            let mut bag = ros1_bag(["none", "bz2", "lz4"][c], &payloads());
            let pos = pos.min(bag.len() - 1);
            bag[pos] = byte;
            let _ = read_bytes(&bag);
        }
    }
}
