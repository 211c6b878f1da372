//! Opening a sample file for reading, plain or gzip-compressed, and cutting it into line-aligned
//! blocks as it is read.
//!
//! A file is gzip when it starts with the gzip magic bytes (`1f 8b`), whatever its name: an
//! archived `acc.mat.gz` and a compressed file renamed to `acc.txt` read the same. Concatenated
//! gzip members (what `cat a.gz b.gz` or `pigz` give) are one stream.
//!
//! Invariant: [`LineBlocks`] never holds more than about one block of text (plus the part of a
//! line that straddles its end), whatever the length of the file, so a reader that keeps only
//! parsed samples needs no memory for the text. Every block ends just after a `\n` (the last one
//! at the end of the file), and each knows how many lines came before it, so errors inside it
//! can name the line of the whole file.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use flate2::read::MultiGzDecoder;

use super::FormatError;

/// The first two bytes of every gzip member (RFC 1952).
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// `path` without a final `.gz` (any case): the name a compressed input stands for, which the
/// outputs are named after (`acc.mat.gz` gives `acc.mat.params`).
pub fn without_gz(path: &Path) -> PathBuf {
    match path.file_name().and_then(|n| n.to_str()) {
        Some(name) if name.len() > 3 && name[name.len() - 3..].eq_ignore_ascii_case(".gz") => {
            path.with_file_name(&name[..name.len() - 3])
        }
        _ => path.to_path_buf(),
    }
}

/// A sample file opened for reading, decompressing on the fly when it is gzip.
pub struct Input {
    reader: Box<dyn Read + Send>,
    gzip: bool,
}

impl Input {
    /// Open `path` and look at its first bytes to tell gzip from plain text.
    pub fn open(path: &Path) -> Result<Self, FormatError> {
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io_err)?;
        let mut buffered = BufReader::with_capacity(64 * 1024, file);
        let gzip = buffered
            .fill_buf()
            .map_err(io_err)?
            .starts_with(&GZIP_MAGIC);
        let reader: Box<dyn Read + Send> = if gzip {
            Box::new(MultiGzDecoder::new(buffered))
        } else {
            Box::new(buffered)
        };
        Ok(Self { reader, gzip })
    }

    /// True when the file is gzip-compressed.
    pub fn is_gzip(&self) -> bool {
        self.gzip
    }
}

/// The decompressed text (the file itself when it is plain).
impl Read for Input {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.reader.read(buf)
    }
}

/// One block of whole lines.
pub struct Block<'a> {
    /// The text, ending just after a `\n` (or at the end of the file).
    pub bytes: &'a [u8],
    /// Lines of the file before this block: its first line is `lines_before + 1`.
    pub lines_before: usize,
    /// True for the first block of the file (where a byte-order mark may stand).
    pub first: bool,
}

/// Line-aligned blocks of about `block_bytes` read from an [`Input`], in file order.
pub struct LineBlocks {
    input: Input,
    path: PathBuf,
    block_bytes: usize,
    buf: Vec<u8>,
    /// Bytes at the front of `buf` handed out by the last block, dropped by the next call.
    consumed: usize,
    lines_before: usize,
    blocks: usize,
    eof: bool,
}

impl LineBlocks {
    /// Open `path` (plain or gzip) for reading in blocks of about `block_bytes` (at least 4 KiB).
    pub fn open(path: &Path, block_bytes: usize) -> Result<Self, FormatError> {
        let input = Input::open(path)?;
        let block_bytes = block_bytes.max(4096);
        Ok(Self {
            input,
            path: path.to_path_buf(),
            block_bytes,
            buf: Vec::with_capacity(block_bytes + 4096),
            consumed: 0,
            lines_before: 0,
            blocks: 0,
            eof: false,
        })
    }

    /// True when the file is gzip-compressed.
    pub fn is_gzip(&self) -> bool {
        self.input.is_gzip()
    }

    /// The next block, `None` after the last one.
    ///
    /// Errors: the file cannot be read ([`FormatError::Io`]), or its gzip data are damaged or
    /// cut short ([`FormatError::Decompress`], naming the last whole line that was read).
    pub fn next_block(&mut self) -> Result<Option<Block<'_>>, FormatError> {
        if self.consumed > 0 {
            self.lines_before += count_newlines(&self.buf[..self.consumed]);
            self.buf.drain(..self.consumed);
            self.consumed = 0;
        }
        // Fill up to a block (a short read is not the end of the file), and past it until a
        // newline arrives, so that a block always ends on a whole line.
        let mut searched = 0;
        let cut = loop {
            if self.buf.len() >= self.block_bytes || self.eof {
                if let Some(p) = self.buf[searched..].iter().rposition(|&b| b == b'\n') {
                    break searched + p + 1;
                }
                if self.eof {
                    break self.buf.len();
                }
                searched = self.buf.len();
            }
            self.fill()?;
        };
        if cut == 0 {
            return Ok(None);
        }
        self.consumed = cut;
        let first = self.blocks == 0;
        self.blocks += 1;
        Ok(Some(Block {
            bytes: &self.buf[..cut],
            lines_before: self.lines_before,
            first,
        }))
    }

    /// One read into the free end of `buf`; sets `eof` when the input is exhausted.
    fn fill(&mut self) -> Result<(), FormatError> {
        let start = self.buf.len();
        // Up to a block in all; past it (a line longer than a block) in small steps, so the
        // buffer stays about one block.
        let want = self.block_bytes.saturating_sub(start).max(4096);
        self.buf.resize(start + want, 0);
        let got = loop {
            match self.input.read(&mut self.buf[start..]) {
                Ok(n) => break Ok(n),
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(e) => break Err(e),
            }
        };
        match got {
            Ok(n) => {
                self.buf.truncate(start + n);
                self.eof = n == 0;
                Ok(())
            }
            Err(source) => {
                self.buf.truncate(start);
                Err(if self.input.is_gzip() {
                    FormatError::Decompress {
                        path: self.path.clone(),
                        after_line: self.lines_before + count_newlines(&self.buf),
                        source,
                    }
                } else {
                    FormatError::Io {
                        path: self.path.clone(),
                        source,
                    }
                })
            }
        }
    }
}

/// Newlines in `bytes`.
pub(crate) fn count_newlines(bytes: &[u8]) -> usize {
    // A byte-wide counter per 64-byte block lets the compiler keep 16 or 32 lanes per vector;
    // a plain `filter().count()` widens every byte to 64 bits and was a quarter of parse time.
    let mut blocks = bytes.chunks_exact(64);
    let mut newlines = 0;
    for block in &mut blocks {
        let mut c = 0u8;
        for &b in block {
            c += u8::from(b == b'\n');
        }
        newlines += usize::from(c);
    }
    newlines + blocks.remainder().iter().filter(|&&b| b == b'\n').count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::write::GzEncoder;
    use flate2::Compression;
    use std::io::Write;

    fn gz(bytes: &[u8]) -> Vec<u8> {
        let mut e = GzEncoder::new(Vec::new(), Compression::fast());
        e.write_all(bytes).unwrap();
        e.finish().unwrap()
    }

    /// All blocks of a file, with their line offsets.
    fn blocks_of(path: &Path, block_bytes: usize) -> Result<Vec<(Vec<u8>, usize)>, FormatError> {
        let mut lb = LineBlocks::open(path, block_bytes)?;
        let mut out = Vec::new();
        while let Some(b) = lb.next_block()? {
            out.push((b.bytes.to_vec(), b.lines_before));
        }
        Ok(out)
    }

    fn text(lines: usize) -> Vec<u8> {
        let mut s = Vec::new();
        for i in 0..lines {
            // Lines of varying length, so block ends fall everywhere inside lines.
            writeln!(s, "{} {} {}", i, "x".repeat(i % 97), i * 7).unwrap();
        }
        s
    }

    #[test]
    fn blocks_are_whole_lines_and_count_the_lines_before_them() {
        let dir = tempfile::tempdir().unwrap();
        let mut body = text(3000);
        body.extend_from_slice(b"last line without newline");
        for (name, bytes) in [("plain.txt", body.clone()), ("packed.txt", gz(&body))] {
            let p = dir.path().join(name);
            std::fs::write(&p, &bytes).unwrap();
            let blocks = blocks_of(&p, 4096).unwrap();
            assert!(blocks.len() > 10, "{name}: {} blocks", blocks.len());
            let mut joined = Vec::new();
            let mut lines = 0;
            for (i, (b, before)) in blocks.iter().enumerate() {
                assert_eq!(*before, lines, "{name}: block {i}");
                if i + 1 < blocks.len() {
                    assert_eq!(b.last(), Some(&b'\n'), "{name}: block {i} ends a line");
                }
                lines += count_newlines(b);
                joined.extend_from_slice(b);
            }
            assert_eq!(joined, body, "{name}: the blocks are the file");
        }
    }

    #[test]
    fn a_line_longer_than_a_block_stays_whole() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("long.txt");
        let long = format!("1 {}\n2 3\n", "9".repeat(20_000));
        std::fs::write(&p, &long).unwrap();
        let blocks = blocks_of(&p, 4096).unwrap();
        // The block grows until the long line is complete (the short one may come along).
        assert!(blocks[0]
            .0
            .starts_with(long.lines().next().unwrap().as_bytes()));
        assert_eq!(blocks[0].0.last(), Some(&b'\n'));
        let joined: Vec<u8> = blocks.into_iter().flat_map(|(b, _)| b).collect();
        assert_eq!(joined, long.as_bytes());
    }

    #[test]
    fn gzip_is_recognised_by_its_magic_bytes_and_members_concatenate() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no_gz_suffix.txt");
        let mut two = gz(b"1 2\n3 4\n");
        two.extend(gz(b"5 6\n"));
        std::fs::write(&p, &two).unwrap();
        assert!(Input::open(&p).unwrap().is_gzip());
        let blocks = blocks_of(&p, 4096).unwrap();
        let joined: Vec<u8> = blocks.into_iter().flat_map(|(b, _)| b).collect();
        assert_eq!(joined, b"1 2\n3 4\n5 6\n");

        let plain = dir.path().join("plain.gz");
        std::fs::write(&plain, b"1 2\n").unwrap();
        assert!(
            !Input::open(&plain).unwrap().is_gzip(),
            "the name does not decide"
        );
    }

    #[test]
    fn damaged_or_truncated_gzip_names_the_file_and_the_last_whole_line() {
        let dir = tempfile::tempdir().unwrap();
        let body = text(20_000);
        let packed = gz(&body);

        let cut = dir.path().join("cut.gz");
        std::fs::write(&cut, &packed[..packed.len() / 2]).unwrap();
        let e = blocks_of(&cut, 4096).unwrap_err();
        let FormatError::Decompress {
            ref path,
            after_line,
            ..
        } = e
        else {
            panic!("{e:?}");
        };
        assert_eq!(path, &cut);
        assert!(after_line > 0 && after_line < 20_000, "{after_line}");
        let msg = e.to_string();
        assert!(msg.starts_with(&format!("{}:", cut.display())), "{msg}");
        assert!(msg.contains(&format!("after line {after_line}")), "{msg}");

        let mut bad_crc = packed.clone();
        let n = bad_crc.len();
        bad_crc[n - 8] ^= 0xff; // the CRC-32 of the trailer
        let crc = dir.path().join("crc.gz");
        std::fs::write(&crc, &bad_crc).unwrap();
        assert!(matches!(
            blocks_of(&crc, 4096),
            Err(FormatError::Decompress { .. })
        ));
    }

    #[test]
    fn output_names_drop_a_gz_suffix_only() {
        assert_eq!(
            without_gz(Path::new("d/acc.mat.gz")),
            Path::new("d/acc.mat")
        );
        assert_eq!(without_gz(Path::new("acc.GZ")), Path::new("acc"));
        assert_eq!(without_gz(Path::new("acc.txt")), Path::new("acc.txt"));
        assert_eq!(without_gz(Path::new(".gz")), Path::new(".gz"));
        assert_eq!(without_gz(Path::new("acc.tgz")), Path::new("acc.tgz"));
    }
}
