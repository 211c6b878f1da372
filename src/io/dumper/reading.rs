//! Reading one IMUCalibDumper sample file: a streamed, block-by-block parallel parse into a
//! [`TriadFile`], the map from samples back to source lines, and [`for_each_sample`], which
//! hands the samples on without keeping them.
//!
//! Accepted: any mix of spaces and tabs (and `\r`, so `\r\n` files work), leading whitespace,
//! plain or scientific numbers (`33108`, `3.3108000e+04`, `-1.5E-3`), blank lines, lines whose
//! first non-blank character is `#`, and a UTF-8 byte-order mark. Anything else that is not
//! exactly four finite numbers is a [`FormatError::Parse`] naming the line and the field; the C++
//! tools skip such lines silently, which hides truncated or corrupted recordings.
//!
//! The file (plain or gzip, [`crate::io::input`]) is read in line-aligned blocks of a few MB and
//! each block is parsed as it arrives, so the text is never resident whole: only the parsed
//! samples stay. A block is cut into chunks parsed in parallel, each writing straight into its
//! own slice of the growing columns (sized by a newline count), so there is no per-line
//! allocation. Line numbers are not stored per sample: [`TriadFile::line_of`] recovers them from
//! a list of the places where the mapping from sample to line jumps (blank or comment lines),
//! which is empty-ish for ordinary files.
//!
//! Invariants: errors are the first malformed line in file order, with its line number in the
//! whole file, whichever block and chunk it lands in; the order check of one file
//! ([`check_order`]) lives here because [`for_each_sample`] applies it block by block, and the
//! pairing uses it too (so pairing depends on reading, never the reverse).

use std::cmp::Ordering;
use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::io::input::{count_newlines, Block, LineBlocks};
use crate::io::{Field, FormatError};

/// One sample file as parsed: timestamps and `x y z` in file order (not yet checked for order).
#[derive(Debug, Clone, PartialEq)]
pub struct TriadFile {
    /// Where the samples came from, for messages.
    pub path: PathBuf,
    /// Timestamps in seconds, as written in the file.
    pub t_s: Vec<f64>,
    /// The three values of each sample, in the file's units.
    pub xyz: Vec<Vector3<f64>>,
    /// Sorted by `first_sample`; the first entry is for sample 0. Between two entries, sample
    /// `i` sits on line `first_line + (i - first_sample)`. Refers to the samples as parsed:
    /// editing `t_s`/`xyz` does not update it.
    line_runs: Vec<LineRun>,
    /// What a "line" of the map is, for messages: `line`, or `message` for a ROS bag (whose
    /// samples are numbered by their message on the topic).
    unit: &'static str,
}

/// Start of a run of samples on consecutive lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LineRun {
    first_sample: usize,
    /// 1-based.
    first_line: usize,
}

impl TriadFile {
    /// A file made in memory (tests, simulations): sample `i` is said to be on line `i + 1`.
    /// Returns `None` when the two columns differ in length.
    pub fn from_samples(path: PathBuf, t_s: Vec<f64>, xyz: Vec<Vector3<f64>>) -> Option<Self> {
        if t_s.len() != xyz.len() {
            return None;
        }
        Some(Self {
            path,
            t_s,
            xyz,
            line_runs: vec![LineRun {
                first_sample: 0,
                first_line: 1,
            }],
            unit: "line",
        })
    }

    /// No samples yet; [`parse_into`] (or [`TriadFile::push_sample`]) appends to it.
    pub(crate) fn empty(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            t_s: Vec::new(),
            xyz: Vec::new(),
            line_runs: Vec::new(),
            unit: "line",
        }
    }

    /// Number the samples as messages (a ROS bag's, on their topic) rather than lines.
    pub(crate) fn numbered_as_messages(&mut self) {
        self.unit = "message";
    }

    /// `line`, or `message` for a bag's samples: what [`TriadFile::line_of`] counts.
    pub fn unit(&self) -> &'static str {
        self.unit
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Append one sample read from the 1-based `line` (after the lines of the samples before
    /// it): the line map notes where the lines jump.
    pub(crate) fn push_sample(&mut self, t_s: f64, xyz: Vector3<f64>, line: usize) {
        let continues = self
            .line_runs
            .last()
            .is_some_and(|last| last.first_line + (self.t_s.len() - last.first_sample) == line);
        if !continues {
            self.line_runs.push(LineRun {
                first_sample: self.t_s.len(),
                first_line: line,
            });
        }
        self.t_s.push(t_s);
        self.xyz.push(xyz);
    }

    /// Remove the samples `drop` (0-based, strictly increasing, each `< len()`), keeping every
    /// other sample's source line: the line map is rebuilt for the samples that stay.
    pub(super) fn drop_samples(&mut self, drop: &[usize]) {
        if drop.is_empty() {
            return;
        }
        let n = self.len();
        let mut runs = Vec::with_capacity(self.line_runs.len() + drop.len());
        let (mut k, mut d, mut w) = (0usize, 0usize, 0usize);
        let mut prev_line: Option<usize> = None;
        for i in 0..n {
            if drop.get(d) == Some(&i) {
                d += 1;
                continue;
            }
            // The runs are sorted and `i` only grows, so the run of `i` is found by walking.
            while self
                .line_runs
                .get(k + 1)
                .is_some_and(|r| r.first_sample <= i)
            {
                k += 1;
            }
            let line = match self.line_runs.get(k) {
                Some(r) if r.first_sample <= i => r.first_line + (i - r.first_sample),
                _ => i + 1,
            };
            if prev_line.is_none_or(|p| p + 1 != line) {
                runs.push(LineRun {
                    first_sample: w,
                    first_line: line,
                });
            }
            prev_line = Some(line);
            self.t_s[w] = self.t_s[i];
            self.xyz[w] = self.xyz[i];
            w += 1;
        }
        self.t_s.truncate(w);
        self.xyz.truncate(w);
        self.line_runs = runs;
    }

    /// The 1-based source line of sample `i`.
    pub fn line_of(&self, i: usize) -> usize {
        let k = self.line_runs.partition_point(|r| r.first_sample <= i);
        match k.checked_sub(1).and_then(|k| self.line_runs.get(k)) {
            Some(r) => r.first_line + (i - r.first_sample),
            None => i + 1,
        }
    }
}

/// Text read and parsed at a time: large enough that the parallel parse of a block keeps every
/// core busy (16 chunks of 64 KB), small enough that the text is never resident whole (about a
/// MB per file, whatever its length).
const BLOCK_BYTES: usize = 1 << 20;

/// Read and parse one sample file, plain or gzip ([`crate::io::input`]), streaming: the text is
/// parsed block by block as it is read, so only the parsed samples stay in memory.
pub fn read_triad_file(path: &Path) -> Result<TriadFile, FormatError> {
    let mut blocks = LineBlocks::open(path, BLOCK_BYTES)?;
    let mut out = TriadFile::empty(path);
    while let Some(block) = blocks.next_block()? {
        parse_into(&mut out, block_text(&block), block.lines_before)?;
    }
    if out.is_empty() {
        return Err(FormatError::Empty {
            path: path.to_path_buf(),
        });
    }
    // Whole-block growth leaves at most a block of spare room; worth giving back only when
    // comment or blank lines left much more.
    if out.t_s.capacity() - out.len() > out.len() / 4 {
        out.t_s.shrink_to_fit();
        out.xyz.shrink_to_fit();
    }
    Ok(out)
}

/// Read both files of a recording, in parallel.
/// When both fail, the accelerometer's error is returned.
pub fn read_pair(acc: &Path, gyr: &Path) -> Result<(TriadFile, TriadFile), FormatError> {
    let (a, g) = rayon::join(|| read_triad_file(acc), || read_triad_file(gyr));
    Ok((a?, g?))
}

/// Smallest chunk worth a rayon task; below it the split costs more than it gains.
pub(super) const MIN_CHUNK_BYTES: usize = 64 * 1024;

/// Parse the contents of a sample file held in memory; `path` is only used in messages.
///
/// Errors: the first malformed line in file order, or [`FormatError::Empty`] when no line holds
/// a sample.
pub fn parse_triad(bytes: &[u8], path: &Path) -> Result<TriadFile, FormatError> {
    let mut out = TriadFile::empty(path);
    parse_into(&mut out, strip_bom(bytes), 0)?;
    if out.is_empty() {
        return Err(FormatError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(out)
}

fn strip_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// A block's text, without the byte-order mark a file may start with.
pub(super) fn block_text<'a>(block: &Block<'a>) -> &'a [u8] {
    if block.first {
        strip_bom(block.bytes)
    } else {
        block.bytes
    }
}

/// Parse whole lines that follow `lines_before` lines of the same file, appending their samples
/// to `out` (whose line map continues across calls). The lines are cut into chunks parsed in
/// parallel, each writing straight into its own slice of `out`'s columns.
///
/// Errors: the first malformed line in file order, with its line number in the whole file.
fn parse_into(out: &mut TriadFile, bytes: &[u8], lines_before: usize) -> Result<(), FormatError> {
    let tasks = rayon::current_num_threads().max(1) * 8;
    let target = (bytes.len() / tasks).max(MIN_CHUNK_BYTES);
    let chunks = line_aligned_chunks(bytes, target);

    // A line holds at most one sample, so a chunk's line count bounds its samples: counting
    // newlines first lets every chunk write into its own disjoint slice of the columns.
    let line_counts: Vec<usize> = chunks
        .par_iter()
        .map(|r| count_lines(&bytes[r.clone()]))
        .collect();
    let total_lines: usize = line_counts.iter().sum();

    let base = out.len();
    out.t_s.resize(base + total_lines, 0.0);
    out.xyz.resize(base + total_lines, Vector3::zeros());
    let mut jobs = Vec::with_capacity(chunks.len());
    {
        let mut t_rest = &mut out.t_s[base..];
        let mut xyz_rest = &mut out.xyz[base..];
        for (r, &n) in chunks.iter().zip(&line_counts) {
            let (t_here, t_next) = t_rest.split_at_mut(n);
            let (x_here, x_next) = xyz_rest.split_at_mut(n);
            t_rest = t_next;
            xyz_rest = x_next;
            jobs.push((&bytes[r.clone()], t_here, x_here));
        }
    }
    let results: Vec<Result<ChunkOut, LineError>> = jobs
        .into_par_iter()
        .map(|(chunk, t, x)| parse_chunk(chunk, t, x))
        .collect();

    // Compact the chunks' samples down over the gaps left by blank lines, in file order.
    let mut line_base = lines_before;
    let mut slot_base = base;
    let mut n_samples = base;
    for (res, &n_lines) in results.into_iter().zip(&line_counts) {
        let chunk = match res {
            Ok(chunk) => chunk,
            Err(e) => {
                out.t_s.truncate(n_samples);
                out.xyz.truncate(n_samples);
                return Err(FormatError::Parse {
                    path: out.path.clone(),
                    line: line_base + e.line + 1,
                    field: e.field,
                    found: e.found,
                    expected: e.expected,
                });
            }
        };
        out.t_s
            .copy_within(slot_base..slot_base + chunk.samples, n_samples);
        out.xyz
            .copy_within(slot_base..slot_base + chunk.samples, n_samples);
        for run in chunk.runs {
            let global = LineRun {
                first_sample: n_samples + run.first_sample,
                first_line: line_base + run.first_line + 1,
            };
            // Each chunk starts a run; drop it when it just continues the previous chunk's.
            let continues = out.line_runs.last().is_some_and(|last| {
                last.first_line + (global.first_sample - last.first_sample) == global.first_line
            });
            if !continues {
                out.line_runs.push(global);
            }
        }
        n_samples += chunk.samples;
        line_base += n_lines;
        slot_base += n_lines;
    }
    out.t_s.truncate(n_samples);
    out.xyz.truncate(n_samples);
    Ok(())
}

/// Ranges of about `target` bytes, each ending just after a `\n` (the last at the end).
pub(super) fn line_aligned_chunks(bytes: &[u8], target: usize) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    while start < bytes.len() {
        let nominal = start.saturating_add(target).min(bytes.len());
        let end = match bytes[nominal..].iter().position(|&b| b == b'\n') {
            Some(p) => nominal + p + 1,
            None => bytes.len(),
        };
        out.push(start..end);
        start = end;
    }
    out
}

/// Lines in a chunk: its newlines, plus one for a final line without a newline.
pub(super) fn count_lines(chunk: &[u8]) -> usize {
    count_newlines(chunk) + usize::from(chunk.last().is_some_and(|&b| b != b'\n'))
}

struct ChunkOut {
    samples: usize,
    /// Chunk-local: `first_sample` counts this chunk's samples, `first_line` is 0-based.
    runs: Vec<LineRun>,
}

/// A parse error with a chunk-local, 0-based line number.
struct LineError {
    line: usize,
    field: Field,
    found: String,
    expected: &'static str,
}

/// Horizontal whitespace. `\r` counts, so `\r\n` endings need no special case.
#[inline]
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

/// Parse one chunk into `t`/`xyz` (which have room for one sample per line).
fn parse_chunk(
    chunk: &[u8],
    t: &mut [f64],
    xyz: &mut [Vector3<f64>],
) -> Result<ChunkOut, LineError> {
    let n = chunk.len();
    let mut pos = 0;
    let mut line = 0;
    let mut samples = 0;
    let mut runs = Vec::new();
    let mut prev_sample_line: Option<usize> = None;

    while pos < n {
        while pos < n && is_blank(chunk[pos]) {
            pos += 1;
        }
        if pos == n {
            break;
        }
        if chunk[pos] == b'\n' {
            pos += 1;
            line += 1;
            continue;
        }
        if chunk[pos] == b'#' {
            pos = match chunk[pos..].iter().position(|&b| b == b'\n') {
                Some(p) => pos + p + 1,
                None => n,
            };
            line += 1;
            continue;
        }

        let mut vals = [0.0f64; 4];
        for (col, v) in vals.iter_mut().enumerate() {
            while pos < n && is_blank(chunk[pos]) {
                pos += 1;
            }
            if pos == n || chunk[pos] == b'\n' {
                return Err(LineError {
                    line,
                    field: Field::from_column(col),
                    found: "the end of the line".to_owned(),
                    expected: "4 numbers `timestamp x y z`",
                });
            }
            let parsed = crate::io::number::parse_partial(&chunk[pos..]);
            match parsed {
                Ok((x, used))
                    if used > 0
                        && chunk
                            .get(pos + used)
                            .is_none_or(|&b| b == b'\n' || is_blank(b)) =>
                {
                    if !x.is_finite() {
                        return Err(LineError {
                            line,
                            field: Field::from_column(col),
                            found: quote_token(&chunk[pos..]),
                            expected: "a finite number",
                        });
                    }
                    *v = x;
                    pos += used;
                }
                _ => {
                    return Err(LineError {
                        line,
                        field: Field::from_column(col),
                        found: quote_token(&chunk[pos..]),
                        expected: "a number",
                    })
                }
            }
        }
        while pos < n && is_blank(chunk[pos]) {
            pos += 1;
        }
        if pos < n && chunk[pos] != b'\n' {
            return Err(LineError {
                line,
                field: Field::Extra(5),
                found: quote_token(&chunk[pos..]),
                expected: "the end of the line (4 fields: timestamp x y z)",
            });
        }
        pos += 1; // the newline, or past the end

        // Cannot overflow: the caller sized the slices by this chunk's line count.
        t[samples] = vals[0];
        xyz[samples] = Vector3::new(vals[1], vals[2], vals[3]);
        if prev_sample_line.is_none_or(|p| p + 1 != line) {
            runs.push(LineRun {
                first_sample: samples,
                first_line: line,
            });
        }
        prev_sample_line = Some(line);
        samples += 1;
        line += 1;
    }
    Ok(ChunkOut { samples, runs })
}

/// The token starting at `rest`, backticked for a message, shortened if a garbage line is long.
fn quote_token(rest: &[u8]) -> String {
    const MAX: usize = 40;
    let end = rest
        .iter()
        .position(|&b| b == b'\n' || is_blank(b))
        .unwrap_or(rest.len());
    let tok = &rest[..end];
    if tok.len() > MAX {
        format!("`{}...`", String::from_utf8_lossy(&tok[..MAX]))
    } else {
        format!("`{}`", String::from_utf8_lossy(tok))
    }
}

/// Fail on a decreasing (or NaN) timestamp; count and log exact duplicates.
pub(super) fn check_order(f: &TriadFile) -> Result<usize, FormatError> {
    let (dups, first) = order_and_duplicates(f)?;
    log_duplicates(f, dups, first);
    Ok(dups)
}

/// [`check_order`] without the log line: the duplicate count and the first duplicate's sample.
pub(super) fn order_and_duplicates(f: &TriadFile) -> Result<(usize, Option<usize>), FormatError> {
    let mut dups = 0;
    let mut first_dup = None;
    for (i, w) in f.t_s.windows(2).enumerate() {
        let (prev, this) = (w[0], w[1]);
        match this.partial_cmp(&prev) {
            Some(Ordering::Greater) => {}
            Some(Ordering::Equal) => {
                dups += 1;
                first_dup.get_or_insert(i + 1);
            }
            // Smaller, or NaN (only possible in a `TriadFile` built by hand).
            _ => {
                return Err(FormatError::Unsorted {
                    path: f.path.clone(),
                    line: f.line_of(i + 1),
                    prev_line: f.line_of(i),
                    prev_s: prev,
                    this_s: this,
                })
            }
        }
    }
    Ok((dups, first_dup))
}

/// The warning for `dups` duplicate timestamps, the first at sample `first`.
pub(super) fn log_duplicates(f: &TriadFile, dups: usize, first: Option<usize>) {
    if let Some(i) = first {
        tracing::warn!(
            file = %f.path.display(),
            first_line = f.line_of(i),
            count = dups,
            "duplicate timestamps: kept the first sample of each"
        );
    }
}

/// Read a sample file (plain or gzip) in line-aligned blocks of about `chunk_bytes`, handing
/// every sample to `f(t_s, xyz)` in file order, without holding the file: memory is one block
/// whatever the length (hours of 1 kHz data). Errors name the file and the line as
/// [`read_triad_file`]'s do, including timestamps that decrease across a block boundary.
/// Returns the samples read.
pub fn for_each_sample(
    path: &Path,
    chunk_bytes: usize,
    mut f: impl FnMut(f64, &Vector3<f64>),
) -> Result<usize, FormatError> {
    let mut blocks = LineBlocks::open(path, chunk_bytes)?;
    // One block's samples, reused: its line map gives lines of the whole file.
    let mut part = TriadFile::empty(path);
    let mut samples = 0usize;
    let mut prev: Option<(f64, usize)> = None;
    while let Some(block) = blocks.next_block()? {
        part.t_s.clear();
        part.xyz.clear();
        part.line_runs.clear();
        parse_into(&mut part, block_text(&block), block.lines_before)?;
        let (Some(&first), Some(&last)) = (part.t_s.first(), part.t_s.last()) else {
            // Blank and comment lines only; a file without any sample is reported below.
            continue;
        };
        check_order(&part)?;
        if let Some((pt, pl)) = prev {
            if first < pt {
                return Err(FormatError::Unsorted {
                    path: path.to_path_buf(),
                    line: part.line_of(0),
                    prev_line: pl,
                    this_s: first,
                    prev_s: pt,
                });
            }
        }
        for (t, v) in part.t_s.iter().zip(&part.xyz) {
            f(*t, v);
        }
        prev = Some((last, part.line_of(part.len() - 1)));
        samples += part.len();
    }
    if samples == 0 {
        return Err(FormatError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p() -> PathBuf {
        PathBuf::from("test.txt")
    }

    fn parse_str(s: &str) -> Result<TriadFile, FormatError> {
        parse_triad(s.as_bytes(), &p())
    }

    fn err_text(s: &str) -> String {
        match parse_str(s) {
            Ok(f) => panic!("expected an error, parsed {} samples", f.len()),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn reads_every_accepted_spelling() {
        let text = "\u{feff}# header\n\
                    \t2.9840000e-02\t3.3108000e+04  33329 \t-1.5E-3\r\n\
                    \n   \t\n\
                    0.04 +1 .5 5.\n\
                    \x20  # indented comment\n\
                    0.05 1e0 2 3";
        let f = parse_str(text).unwrap();
        assert_eq!(f.t_s, vec![0.02984, 0.04, 0.05]);
        assert_eq!(f.xyz[0], Vector3::new(33108.0, 33329.0, -1.5e-3));
        assert_eq!(f.xyz[1], Vector3::new(1.0, 0.5, 5.0));
        assert_eq!(f.xyz[2], Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(
            (0..3).map(|i| f.line_of(i)).collect::<Vec<_>>(),
            vec![2, 5, 7]
        );
    }

    #[test]
    fn errors_name_line_field_and_token() {
        let good = "0 1 2 3\n";
        let cases = [
            ("0 1 3.31O8e4 3\n", 2, "field `y`: expected a number, found `3.31O8e4`"),
            ("0 1 2\n", 2, "field `z`: expected 4 numbers `timestamp x y z`, found the end of the line"),
            ("0 1 2 3 4\n", 2, "extra field 5: expected the end of the line (4 fields: timestamp x y z), found `4`"),
            ("x 1 2 3\n", 2, "field `timestamp`: expected a number, found `x`"),
            ("0 nan 2 3\n", 2, "field `x`: expected a finite number, found `nan`"),
            ("0 1 -inf 3\n", 2, "field `y`: expected a finite number, found `-inf`"),
            ("0 1 2 1e400\n", 2, "field `z`: expected a finite number, found `1e400`"),
            ("0 1,5 2 3\n", 2, "field `x`: expected a number, found `1,5`"),
            ("0 1 2 3 # trailing comment\n", 2, "extra field 5"),
        ];
        for (bad, line, msg) in cases {
            let text = format!("{good}{bad}{good}");
            let e = err_text(&text);
            assert!(
                e.starts_with(&format!("test.txt:{line}: {msg}")),
                "{bad:?}: {e}"
            );
        }
    }

    #[test]
    fn long_garbage_is_shortened_in_the_message() {
        let e = err_text(&format!("0 {} 2 3\n", "z".repeat(1000)));
        assert!(e.len() < 150, "{e}");
        assert!(e.contains("..."), "{e}");
    }

    #[test]
    fn empty_and_comment_only_files_are_errors() {
        for text in ["", "\n\n", "# nothing\n  \n"] {
            assert!(
                matches!(parse_str(text), Err(FormatError::Empty { .. })),
                "{text:?}"
            );
        }
    }

    /// Errors and line numbers must be right whichever chunk a line lands in.
    #[test]
    fn line_numbers_survive_chunking() {
        let mut text = String::new();
        let mut expected_lines = Vec::new();
        let mut line = 0;
        for i in 0..60_000 {
            if i % 7_001 == 0 {
                text.push_str("# comment\n\n");
                line += 2;
            }
            line += 1;
            expected_lines.push(line);
            text.push_str(&format!("{}.5 {i} 2 3\n", i));
        }
        assert!(text.len() > 4 * MIN_CHUNK_BYTES);
        let f = parse_str(&text).unwrap();
        assert_eq!(f.len(), 60_000);
        for (i, &l) in expected_lines.iter().enumerate() {
            assert_eq!(f.line_of(i), l, "sample {i}");
            assert_eq!(f.xyz[i].x, i as f64);
        }
        // Break a line deep inside: the error must carry its global line number.
        let bad_at = 45_123;
        let lines: Vec<&str> = text.lines().collect();
        let mut broken = lines.clone();
        broken[bad_at - 1] = "1 2 3 oops";
        let e = err_text(&broken.join("\n"));
        assert!(
            e.starts_with(&format!("test.txt:{bad_at}: field `z`")),
            "{e}"
        );
    }

    #[test]
    fn first_error_in_file_order_wins() {
        let mut text = String::new();
        for i in 0..50_000 {
            text.push_str(&format!("{i} 1 2 3\n"));
        }
        let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
        lines[10_000] = "bad".into();
        lines[40_000] = "1 bad".into();
        let e = err_text(&lines.join("\n"));
        assert!(e.starts_with("test.txt:10001: field `timestamp`"), "{e}");
    }

    proptest! {
        /// Garbage never panics, and an error always names a line inside the input.
        #[test]
        fn garbage_never_panics(bytes in prop::collection::vec(
            prop::sample::select(b"0123456789.eE+- \t\r\n#xn".to_vec()), 0..400)
        ) {
            match parse_triad(&bytes, &p()) {
                Ok(f) => prop_assert!(f.len() <= bytes.len()),
                Err(FormatError::Parse { line, .. }) => {
                    prop_assert!(line >= 1 && line <= bytes.iter().filter(|&&b| b == b'\n').count() + 1)
                }
                Err(FormatError::Empty { .. }) => {}
                Err(e) => prop_assert!(false, "unexpected error {e}"),
            }
        }
    }
}
