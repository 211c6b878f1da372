//! What the path given names, and reading its files in order: a rosbag2 folder (or its
//! metadata.yaml) lists the files of a possibly split bag; a file is told by its magic bytes
//! (MCAP, SQLite, ROS 1 bag 2.0, or any of them zstd-compressed whole).
//!
//! rosbag2's file-mode compression (`x.mcap.zstd`) is decompressed as it is read; SQLite needs
//! a real file, so `x.db3.zstd` is decompressed (streaming) into a temporary file in the
//! system's temporary folder (`$TMPDIR`), removed when read. Message-mode compression is
//! undone per message ([`super::ros2::decode_cdr_imu`]).
//!
//! Invariant: a file is read through a fixed buffer, never held whole or mapped.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Cursor, Read};
use std::path::{Path, PathBuf};

use super::error::BagError;
use super::metadata;
use super::select::Visit;
use super::{ros1, ros2};

const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
const ZSTD_MAGIC: &[u8] = &[0x28, 0xb5, 0x2f, 0xfd];
const BUFFER: usize = 256 << 10;

/// The files of the bag `path` names, in order.
pub fn files(path: &Path) -> Result<Vec<PathBuf>, BagError> {
    let dir = if path.is_dir() {
        Some(path)
    } else if path.file_name().is_some_and(|n| n == "metadata.yaml") {
        Some(path.parent().unwrap_or(Path::new(".")))
    } else {
        None
    };
    match dir {
        Some(dir) => Ok(metadata::read(dir)?.files),
        None => Ok(vec![path.to_path_buf()]),
    }
}

/// Read every file of the bag, in order, into `v`.
pub fn read_all(path: &Path, v: &mut dyn Visit) -> Result<(), BagError> {
    for f in files(path)? {
        v.start_file(&f);
        read_file(&f, v)?;
    }
    Ok(())
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Mcap,
    Sqlite,
    Ros1,
    Zstd,
}

fn kind(head: &[u8]) -> Option<Kind> {
    [
        (MCAP_MAGIC, Kind::Mcap),
        (SQLITE_MAGIC, Kind::Sqlite),
        (ros1::MAGIC, Kind::Ros1),
        (ZSTD_MAGIC, Kind::Zstd),
    ]
    .into_iter()
    .find(|(m, _)| head.starts_with(m))
    .map(|(_, k)| k)
}

fn not_a_bag(path: &Path, head: &[u8]) -> BagError {
    let found = if head.is_empty() {
        "the file is empty".to_owned()
    } else {
        let shown: String = head
            .iter()
            .take(16)
            .map(|&b| if b.is_ascii_graphic() { b as char } else { '.' })
            .collect();
        format!("it starts with `{shown}`")
    };
    BagError::NotABag {
        path: path.to_path_buf(),
        found,
    }
}

/// A stream with the bytes already peeked at put back in front.
type Peeked<R> = io::Chain<Cursor<Vec<u8>>, R>;

/// The first bytes of `r` (up to 16), and `r` with them put back in front.
fn peek<R: Read>(mut r: R) -> io::Result<(Vec<u8>, Peeked<R>)> {
    let mut head = Vec::with_capacity(16);
    (&mut r).take(16).read_to_end(&mut head)?;
    Ok((head.clone(), Cursor::new(head).chain(r)))
}

/// A zstd stream whose errors say that it is the compression that failed (a file cut short
/// ends in an incomplete frame), whoever reads it.
struct Zstd<R: BufRead>(zstd::stream::read::Decoder<'static, R>);

impl<R: BufRead> Read for Zstd<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.0.read(buf).map_err(|e| {
            io::Error::new(
                io::ErrorKind::InvalidData,
                format!("the zstd-compressed file is cut short or damaged ({e})"),
            )
        })
    }
}

fn read_file(path: &Path, v: &mut dyn Visit) -> Result<(), BagError> {
    let io_err = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = BufReader::with_capacity(BUFFER, File::open(path).map_err(io_err)?);
    let head = file.fill_buf().map_err(io_err)?.to_vec();
    match kind(&head) {
        Some(Kind::Mcap) => ros2::mcap::read(path, file, v),
        Some(Kind::Ros1) => ros1::read(path, file, v),
        Some(Kind::Sqlite) => {
            drop(file);
            ros2::sqlite::read(path, path, v)
        }
        Some(Kind::Zstd) => {
            let zerr = |source| BagError::Decompress {
                path: path.to_path_buf(),
                what: "the zstd-compressed file".into(),
                source,
            };
            let decoder = Zstd(zstd::stream::read::Decoder::with_buffer(file).map_err(zerr)?);
            let (inner_head, mut stream) = peek(decoder).map_err(zerr)?;
            match kind(&inner_head) {
                Some(Kind::Mcap) => ros2::mcap::read(path, stream, v),
                Some(Kind::Ros1) => ros1::read(path, stream, v),
                Some(Kind::Sqlite) => {
                    let tmp = tempfile::Builder::new()
                        .prefix("imu-dumper-bag-")
                        .suffix(".db3")
                        .tempfile()
                        .map_err(|source| BagError::Io {
                            path: std::env::temp_dir(),
                            source,
                        })?;
                    tracing::info!(
                        "{}: decompressing into {} for SQLite, which needs a file",
                        path.display(),
                        tmp.path().display()
                    );
                    let tmp_err = |source| BagError::Io {
                        path: tmp.path().to_path_buf(),
                        source,
                    };
                    // Read and write errors apart: a full $TMPDIR is not a damaged bag.
                    let mut out = io::BufWriter::new(tmp.as_file());
                    let mut buf = vec![0u8; 64 << 10];
                    loop {
                        let n = match stream.read(&mut buf) {
                            Ok(0) => break,
                            Ok(n) => n,
                            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                            Err(e) => return Err(io_err(e)),
                        };
                        io::Write::write_all(&mut out, buf.get(..n).unwrap_or(&[]))
                            .map_err(tmp_err)?;
                    }
                    io::Write::flush(&mut out).map_err(tmp_err)?;
                    drop(out);
                    ros2::sqlite::read(tmp.path(), path, v)
                }
                _ => Err(not_a_bag(path, &inner_head)),
            }
        }
        None => Err(not_a_bag(path, &head)),
    }
}
