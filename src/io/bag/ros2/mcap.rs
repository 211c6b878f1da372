//! MCAP files (rosbag2's default storage, and any MCAP with `cdr` or `ros1` messages), read
//! front to back with the `mcap` crate's sans-I/O [`LinearReader`]: this module owns the I/O,
//! a fixed read buffer's worth at a time, so a file is streamed (and a zstd-compressed one,
//! `x.mcap.zstd`, is decompressed as it is read) and never held whole or mapped.
//!
//! Chunks compressed with zstd or lz4 are decompressed by the reader as it walks them.
//! Invariants: the reader's buffering is bounded by [`RECORD_LIMIT`] (a record or chunk claiming
//! more is an error, not an allocation); a schema or channel record precedes the messages that
//! use it, as the format requires.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use mcap::records::{op, Record};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::super::error::BagError;
use super::super::select::{Connection, Encoding, Visit};

/// The largest record (or compressed chunk buffer) the reader may hold: rosbag2 writes chunks
/// of a few MB; a file claiming more than this is refused rather than allocated.
const RECORD_LIMIT: usize = 256 << 20;

/// Read every record of an MCAP stream, handing schemas, channels and messages to `v`.
pub fn read(path: &Path, mut input: impl Read, v: &mut dyn Visit) -> Result<(), BagError> {
    let opts = LinearReaderOptions::default().with_record_length_limit(RECORD_LIMIT);
    let mut reader = LinearReader::new_with_options(opts);
    let mut schemas: HashMap<u16, String> = HashMap::new();
    let mcap_err = |source| match source {
        mcap::McapError::UnexpectedEof => BagError::Truncated {
            path: path.to_path_buf(),
            what: "the MCAP file ends in the middle of a record".into(),
        },
        source => BagError::Mcap {
            path: path.to_path_buf(),
            source,
        },
    };
    let mut read_bytes = 0u64;
    while let Some(event) = reader.next_event() {
        match event.map_err(mcap_err)? {
            LinearReadEvent::ReadRequest(need) => {
                let buf = reader.insert(need.clamp(1, 1 << 20));
                let n = read_some(&mut input, buf).map_err(|source| BagError::Io {
                    path: path.to_path_buf(),
                    source,
                })?;
                read_bytes += n as u64;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                if !matches!(opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
                    continue;
                }
                match mcap::parse_record(opcode, data).map_err(mcap_err)? {
                    Record::Schema { header, .. } => {
                        schemas.insert(header.id, header.name);
                    }
                    Record::Channel(c) => {
                        let type_name = schemas.get(&c.schema_id).map_or("", String::as_str);
                        let encoding = match c.message_encoding.as_str() {
                            "cdr" => Encoding::Cdr,
                            "ros1" => Encoding::Ros1,
                            _ => Encoding::Other,
                        };
                        v.connection(&Connection {
                            id: u32::from(c.id),
                            topic: &c.topic,
                            type_name,
                            encoding,
                            encoding_name: &c.message_encoding,
                            md5: c.metadata.get("md5sum").map(String::as_str),
                        })?;
                    }
                    Record::Message { header, data } => {
                        let id = u32::from(header.channel_id);
                        let receive = i64::try_from(header.log_time).unwrap_or(i64::MAX);
                        let data: &[u8] = if v.wants(id) { &data } else { &[] };
                        v.message(id, receive, data)?;
                    }
                    _ => {}
                }
            }
        }
    }
    if read_bytes == 0 {
        return Err(BagError::Truncated {
            path: path.to_path_buf(),
            what: "the file is empty".into(),
        });
    }
    Ok(())
}

/// `read`, retried when interrupted.
fn read_some(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    loop {
        match input.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            r => return r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::test_util::{mcap_file, Recorder};
    use super::*;
    use proptest::prelude::*;

    fn payloads() -> Vec<Vec<u8>> {
        (0..40)
            .map(|i| super::super::cdr::tests::encode(false, i, 0, "imu", [0.5; 3], [1.5; 3]))
            .collect()
    }

    fn read_bytes(b: &[u8]) -> Result<Recorder, BagError> {
        let mut r = Recorder::default();
        read(Path::new("t.mcap"), b, &mut r)?;
        Ok(r)
    }

    #[test]
    fn every_chunk_compression_reads_all_messages() {
        for c in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            let r = read_bytes(&mcap_file(c, &payloads())).unwrap();
            assert_eq!(r.connections[0].1, "/imu");
            assert_eq!(r.connections[0].2, "sensor_msgs/msg/Imu");
            assert_eq!(r.messages.len(), 40, "{c:?}");
            assert_eq!(r.messages[39].1, 40_000_000);
            assert_eq!(r.messages[39].2, payloads()[39]);
        }
    }

    #[test]
    fn a_cut_file_is_cut_short() {
        let f = mcap_file(Some(mcap::Compression::Zstd), &payloads());
        let e = read_bytes(&f[..f.len() / 2]).unwrap_err().to_string();
        assert!(e.contains("cut short"), "{e}");
        assert!(read_bytes(&[])
            .unwrap_err()
            .to_string()
            .contains("cut short"));
    }

    proptest! {
        #[test]
        fn truncated_or_damaged_files_never_panic(cut in 0usize..6000, pos in 0usize..6000, byte in any::<u8>(), c in 0usize..3) {
            let comp = [None, Some(mcap::Compression::Zstd), Some(mcap::Compression::Lz4)][c];
            let mut f = mcap_file(comp, &payloads());
            let pos = pos.min(f.len() - 1);
            f[pos] = byte;
            let cut = cut.min(f.len());
            let _ = read_bytes(&f[..cut]);
        }
    }
}
