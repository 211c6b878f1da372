//! The IMUCalibDumper sample files: one file for the accelerometer, one for the gyroscope, one
//! sample a line, columns `timestamp_s x y z`.
//!
//! # Reading
//!
//! Accepted: any mix of spaces and tabs (and `\r`, so `\r\n` files work), leading whitespace,
//! plain or scientific numbers (`33108`, `3.3108000e+04`, `-1.5E-3`), blank lines, lines whose
//! first non-blank character is `#`, and a UTF-8 byte-order mark. Anything else that is not
//! exactly four finite numbers is a [`FormatError::Parse`] naming the line and the field; the C++
//! tools skip such lines silently, which hides truncated or corrupted recordings.
//!
//! The file (plain or gzip, [`super::input`]) is read in line-aligned blocks of a few MB and
//! each block is parsed as it arrives, so the text is never resident whole: only the parsed
//! samples stay. A block is cut into chunks parsed in parallel, each writing straight into its
//! own slice of the growing columns (sized by a newline count), so there is no per-line
//! allocation. Line numbers are not stored per sample: [`TriadFile::line_of`] recovers them from
//! a list of the places where the mapping from sample to line jumps (blank or comment lines),
//! which is empty-ish for ordinary files.
//!
//! # Pairing
//!
//! [`pair`] checks that timestamps never decrease, drops exact duplicates (keeping the first) and
//! matches accelerometer and gyroscope samples by timestamp within a tolerance of
//! `max(1e-3 * median period, 1 us)`. A matched sample takes the accelerometer's timestamp, so
//! the [`Recording`]'s `t_s` increases strictly and is exactly as in the files (not shifted to
//! zero: the calibrator owns the time origin). [`pair_owned`] and [`read_recording`] do the same
//! without copying the samples, so only the `Recording` stays in memory.
//!
//! # Writing
//!
//! The IMUCalibDumper layout: every value preceded by a tab, one sample a line, `\n`.
//! - Timestamps: fixed notation, exactly 6 decimals (`\t511.718000`), i.e. rounded to the nearest
//!   microsecond (ties to even). Microsecond resolution holds at any duration, unlike C++'s
//!   default 6 significant digits. [`written_timestamp`] returns the value a reader gets back, so
//!   a caller can calibrate on exactly what the files hold.
//! - Values: scientific notation that reads back bit for bit, spelled like Rust's `{:e}`
//!   (`3.3108e4`, `-1.5e-3`, `0e0`). Integers (the usual raw counts) and any value whose shortest
//!   round-trip form has at most 15 significant digits (what a device prints) are written in that
//!   shortest form, identical to `{:e}`; other values get 17 correctly rounded significant digits
//!   (`{:e}` might need only 16). IMU-TK's reader (C++ `>>`) and numpy accept all of it.
//!
//! Values and timestamps are formatted by hand (exact integer arithmetic, checked against `std`
//! by property tests), because `std`'s float formatting costs about 100 ns a value; values
//! outside `[1e-16, 1e16)` fall back to `std`. Lines are formatted in parallel into reused block
//! buffers, then written in order.

use std::cmp::Ordering;
use std::io::{self, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rayon::prelude::*;

use super::input::{count_newlines, Block, LineBlocks};
use super::{Field, FormatError};
use crate::sample::Recording;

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
        })
    }

    /// No samples yet; [`parse_into`] appends to it.
    fn empty(path: &Path) -> Self {
        Self {
            path: path.to_path_buf(),
            t_s: Vec::new(),
            xyz: Vec::new(),
            line_runs: Vec::new(),
        }
    }

    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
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

/// Read and parse one sample file, plain or gzip ([`super::input`]), streaming: the text is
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
const MIN_CHUNK_BYTES: usize = 64 * 1024;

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
fn block_text<'a>(block: &Block<'a>) -> &'a [u8] {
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
fn line_aligned_chunks(bytes: &[u8], target: usize) -> Vec<Range<usize>> {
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
fn count_lines(chunk: &[u8]) -> usize {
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
            let parsed = fast_float2::parse_partial::<f64, _>(&chunk[pos..]);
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

/// What [`pair`] did besides matching.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairReport {
    /// Samples in the [`Recording`].
    pub matched: usize,
    /// Accelerometer samples (after dropping duplicates) without a gyroscope sample.
    pub acc_only: usize,
    /// Gyroscope samples (after dropping duplicates) without an accelerometer sample.
    pub gyr_only: usize,
    /// Accelerometer samples dropped because their timestamp equals the previous one.
    pub duplicates_acc: usize,
    /// Gyroscope samples dropped because their timestamp equals the previous one.
    pub duplicates_gyr: usize,
    /// Timestamps at most this far apart were matched, in seconds:
    /// `max(1e-3 * median period, 1e-6)`.
    pub tolerance_s: f64,
}

impl PairReport {
    /// True when every sample of both files made it into the recording.
    pub fn is_clean(&self) -> bool {
        self.acc_only == 0
            && self.gyr_only == 0
            && self.duplicates_acc == 0
            && self.duplicates_gyr == 0
    }
}

/// Match the samples of an accelerometer file and a gyroscope file by timestamp.
///
/// Errors: an empty file, a decreasing timestamp (naming file, line and both values), or no
/// matching timestamp at all. Duplicates and unmatched samples are dropped, counted in the
/// report, and logged. [`pair_owned`] does the same without copying the samples.
pub fn pair(acc: &TriadFile, gyr: &TriadFile) -> Result<(Recording, PairReport), FormatError> {
    let pre = prepare(acc, gyr)?;
    let n = acc.len().min(gyr.len());
    let mut t_s = acc.t_s.clone();
    let (mut acc_raw, mut gyr_raw) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let counts = merge_in_place(&mut t_s, &gyr.t_s, pre.tolerance_s, |_, i, j| {
        acc_raw.push(acc.xyz[i]);
        gyr_raw.push(gyr.xyz[j]);
    });
    let rec = Recording {
        t_s,
        acc_raw,
        gyr_raw,
    };
    finish(rec, counts, pre, acc, gyr)
}

/// [`pair`], consuming the files: the matched samples are compacted in place and the columns
/// become the [`Recording`], so no second copy of the data is ever alive.
pub fn pair_owned(
    mut acc: TriadFile,
    mut gyr: TriadFile,
) -> Result<(Recording, PairReport), FormatError> {
    let pre = prepare(&acc, &gyr)?;
    // Writes go to index `w`, never ahead of the reads at `i` and `j` (w <= i, w <= j).
    let counts = merge_in_place(&mut acc.t_s, &gyr.t_s, pre.tolerance_s, |w, i, j| {
        acc.xyz[w] = acc.xyz[i];
        gyr.xyz[w] = gyr.xyz[j];
    });
    acc.xyz.truncate(counts.matched);
    gyr.xyz.truncate(counts.matched);
    let rec = Recording {
        t_s: std::mem::take(&mut acc.t_s),
        acc_raw: std::mem::take(&mut acc.xyz),
        gyr_raw: std::mem::take(&mut gyr.xyz),
    };
    finish(rec, counts, pre, &acc, &gyr)
}

/// Read both files and pair them, keeping only the [`Recording`]: the calibrator's entry point.
pub fn read_recording(acc: &Path, gyr: &Path) -> Result<(Recording, PairReport), FormatError> {
    let (a, g) = read_pair(acc, gyr)?;
    pair_owned(a, g)
}

/// What [`pair`] knows before matching.
struct Prepared {
    duplicates_acc: usize,
    duplicates_gyr: usize,
    tolerance_s: f64,
    /// First and last timestamps of each file, for the no-match message.
    acc_span: (f64, f64),
    gyr_span: (f64, f64),
}

fn prepare(acc: &TriadFile, gyr: &TriadFile) -> Result<Prepared, FormatError> {
    let mut spans = [(0.0, 0.0); 2];
    for (f, span) in [acc, gyr].into_iter().zip(&mut spans) {
        match (f.t_s.first(), f.t_s.last()) {
            (Some(&a), Some(&b)) if f.t_s.len() == f.xyz.len() => *span = (a, b),
            _ => {
                return Err(FormatError::Empty {
                    path: f.path.clone(),
                })
            }
        }
    }
    let duplicates_acc = check_order(acc)?;
    let duplicates_gyr = check_order(gyr)?;
    let period = median_period(&acc.t_s)
        .or_else(|| median_period(&gyr.t_s))
        .unwrap_or(0.0);
    Ok(Prepared {
        duplicates_acc,
        duplicates_gyr,
        tolerance_s: (1e-3 * period).max(1e-6),
        acc_span: spans[0],
        gyr_span: spans[1],
    })
}

struct MergeCounts {
    matched: usize,
    acc_only: usize,
    gyr_only: usize,
}

/// Walk both sorted timestamp columns, skipping duplicates. For the `w`-th match of `ta[i]` with
/// `tg[j]`, `ta[w] = ta[i]` (the accelerometer's timestamp is kept) and `on_match(w, i, j)` moves
/// the values; `ta` is truncated to the matches.
fn merge_in_place(
    ta: &mut Vec<f64>,
    tg: &[f64],
    tolerance_s: f64,
    mut on_match: impl FnMut(usize, usize, usize),
) -> MergeCounts {
    let (mut acc_only, mut gyr_only) = (0, 0);
    let (mut i, mut j, mut w) = (0, 0, 0);
    while i < ta.len() && j < tg.len() {
        if (ta[i] - tg[j]).abs() <= tolerance_s {
            let next_i = next_distinct(ta, i);
            ta[w] = ta[i];
            on_match(w, i, j);
            w += 1;
            i = next_i;
            j = next_distinct(tg, j);
        } else if ta[i] < tg[j] {
            acc_only += 1;
            i = next_distinct(ta, i);
        } else {
            gyr_only += 1;
            j = next_distinct(tg, j);
        }
    }
    acc_only += distinct_from(ta, i);
    gyr_only += distinct_from(tg, j);
    ta.truncate(w);
    MergeCounts {
        matched: w,
        acc_only,
        gyr_only,
    }
}

fn finish(
    rec: Recording,
    counts: MergeCounts,
    pre: Prepared,
    acc: &TriadFile,
    gyr: &TriadFile,
) -> Result<(Recording, PairReport), FormatError> {
    if rec.is_empty() {
        return Err(FormatError::NoMatchedSamples {
            acc: acc.path.clone(),
            gyr: gyr.path.clone(),
            tolerance_s: pre.tolerance_s,
            acc_first_s: pre.acc_span.0,
            acc_last_s: pre.acc_span.1,
            gyr_first_s: pre.gyr_span.0,
            gyr_last_s: pre.gyr_span.1,
        });
    }
    if counts.acc_only + counts.gyr_only > 0 {
        tracing::warn!(
            acc = %acc.path.display(),
            gyr = %gyr.path.display(),
            acc_only = counts.acc_only,
            gyr_only = counts.gyr_only,
            matched = counts.matched,
            "samples without a partner in the other file were dropped"
        );
    }
    let report = PairReport {
        matched: counts.matched,
        acc_only: counts.acc_only,
        gyr_only: counts.gyr_only,
        duplicates_acc: pre.duplicates_acc,
        duplicates_gyr: pre.duplicates_gyr,
        tolerance_s: pre.tolerance_s,
    };
    Ok((rec, report))
}

/// Fail on a decreasing (or NaN) timestamp; count and log exact duplicates.
fn check_order(f: &TriadFile) -> Result<usize, FormatError> {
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
    if let Some(i) = first_dup {
        tracing::warn!(
            file = %f.path.display(),
            first_line = f.line_of(i),
            count = dups,
            "duplicate timestamps: kept the first sample of each"
        );
    }
    Ok(dups)
}

/// Median of the positive timestamp steps, on at most ~64k of them (enough for a tolerance).
fn median_period(t: &[f64]) -> Option<f64> {
    let stride = (t.len() / 65_536).max(1);
    let mut steps: Vec<f64> = t
        .windows(2)
        .step_by(stride)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return None;
    }
    let mid = steps.len() / 2;
    let (_, m, _) = steps.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// Index of the next sample whose timestamp differs from `t[i]` (skipping duplicates).
#[inline]
fn next_distinct(t: &[f64], i: usize) -> usize {
    let mut k = i + 1;
    while k < t.len() && t[k] == t[i] {
        k += 1;
    }
    k
}

/// Distinct timestamps in `t[i..]` (already known to be sorted).
fn distinct_from(t: &[f64], i: usize) -> usize {
    match t.get(i..) {
        Some(rest) if !rest.is_empty() => 1 + rest.windows(2).filter(|w| w[1] != w[0]).count(),
        _ => 0,
    }
}

/// Append one sample in the IMUCalibDumper layout (`\t<t>\t<x>\t<y>\t<z>\n`).
///
/// Values are written as they are; [`write_triad`] checks them for NaN and infinity first.
pub fn format_line(buf: &mut Vec<u8>, t_s: f64, xyz: &Vector3<f64>) {
    buf.push(b'\t');
    push_timestamp(buf, t_s);
    for v in xyz.iter() {
        buf.push(b'\t');
        push_value(buf, *v);
    }
    buf.push(b'\n');
}

/// The timestamp a reader gets back from the file for `t_s` (rounded to the microsecond).
pub fn written_timestamp(t_s: f64) -> f64 {
    let mut buf = Vec::with_capacity(32);
    push_timestamp(&mut buf, t_s);
    // Our own output always parses; the fallback only keeps this free of a panic path.
    fast_float2::parse::<f64, _>(&buf).unwrap_or(t_s)
}

/// Below this `t * 1e6 < 2^52`, where adding and subtracting 2^52 rounds to an integer (ties to
/// even) exactly; 4e9 s is 126 years.
const FAST_TIMESTAMP_LIMIT_S: f64 = 4.0e9;
const TWO_POW_52: f64 = 4_503_599_627_370_496.0;

/// `{:.6}`: microseconds by integer arithmetic, falling back to `std` for huge or odd values.
fn push_timestamp(buf: &mut Vec<u8>, t: f64) {
    if !t.is_finite() || t.abs() >= FAST_TIMESTAMP_LIMIT_S {
        // Writing to a Vec cannot fail.
        let _ = write!(buf, "{t:.6}");
        return;
    }
    // `round_ties_even` would be a libm call on baseline x86-64; this is two additions.
    let us = ((t.abs() * 1e6 + TWO_POW_52) - TWO_POW_52) as u64;
    if t < 0.0 {
        buf.push(b'-');
    }
    let secs = us / 1_000_000;
    if secs == 0 {
        buf.push(b'0');
    } else if secs < 100_000_000 {
        let w = digits8(secs as u32);
        let leading_zeros = w.trailing_zeros() as usize / 8; // first digits are the low bytes
        push_word(
            buf,
            (w | ASCII_ZEROS) >> (8 * leading_zeros),
            8 - leading_zeros,
        );
    } else {
        let _ = write!(buf, "{secs}");
    }
    // 8 digits of the microseconds: drop the two leading zeros, put the point in front.
    let frac = (digits8((us % 1_000_000) as u32) | ASCII_ZEROS) >> 16;
    push_word(buf, (frac << 8) | u64::from(b'.'), 7);
}

/// Integers up to 2^53 are exact in f64 and get the hand-made path.
const EXACT_INT_LIMIT: f64 = 9_007_199_254_740_992.0;

/// Scientific notation that reads back bit for bit (see the module doc for which digits).
fn push_value(buf: &mut Vec<u8>, v: f64) {
    let a = v.abs();
    // `a.fract() == 0.0` would be a libm call; the truncating cast is one instruction.
    if a < EXACT_INT_LIMIT && (a as u64) as f64 == a {
        push_int_as_exp(buf, v.is_sign_negative(), a as u64);
    } else if !push_float_exact(buf, v) {
        let _ = write!(buf, "{v:e}");
    }
}

/// `5^p` for `p <= 32`; `5^32 * 2^53 < 2^128`, so `m * 5^p` never overflows below.
const POW5: [u128; 33] = {
    let mut t = [1u128; 33];
    let mut i = 1;
    while i < 33 {
        t[i] = t[i - 1] * 5;
        i += 1;
    }
    t
};

/// `10^q` for `q <= 22`: exactly representable, so one multiplication or division by it is
/// correctly rounded.
const POW10_F64: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// `round_half_even(m * 2^e * 10^p)` computed exactly (`0 <= p <= 32`); `None` on overflow.
fn scaled_round(m: u64, e: i32, p: i32) -> Option<u64> {
    let n = u128::from(m) * POW5.get(usize::try_from(p).ok()?)?;
    let shift = p + e;
    let x = if shift >= 0 {
        let s = u32::try_from(shift).ok()?;
        if s >= 128 || n.leading_zeros() < s {
            return None;
        }
        n << s
    } else {
        let s = shift.unsigned_abs();
        if s >= 128 {
            0
        } else {
            let q = n >> s;
            let r = n & ((1u128 << s) - 1);
            let half = 1u128 << (s - 1);
            q + u128::from(r > half || (r == half && q & 1 == 1))
        }
    };
    u64::try_from(x).ok()
}

/// Exact scientific form of a non-integer `v` with `1e-16 <= |v| < 1e16`: the shortest
/// round-trip digits when at most 15 are needed (as `{:e}` spells them), else 17 correctly
/// rounded digits.
/// Returns false, writing nothing, for values it does not handle.
///
/// Why this and not `{:e}`: `std`'s shortest-digit search costs ~100 ns a value, which made
/// float-valued 1 kHz recordings too slow to write; this costs a few u128 operations.
fn push_float_exact(buf: &mut Vec<u8>, v: f64) -> bool {
    let a = v.abs();
    if !(1e-16..1e16).contains(&a) {
        return false;
    }
    let bits = a.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let m = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
    let e = biased - 1075; // a = m * 2^e
                           // floor(log10 a), possibly one too small (corrected below by the digit count), from the
                           // binary exponent: floor(x log10 2) = (x * 78913) >> 18 for |x| < 1650 (arithmetic shift).
                           // At least -16 since a >= 1e-16, which keeps 10^(16 - k) within the table.
    let mut k = (((biased - 1023) * 78_913) >> 18).max(-16);
    let mut d17 = None;
    for _ in 0..3 {
        let Some(d) = scaled_round(m, e, 16 - k) else {
            return false;
        };
        if d >= TEN_POW[17] {
            k += 1;
        } else if d < TEN_POW[16] {
            k -= 1;
        } else {
            d17 = Some(d);
            break;
        }
    }
    let Some(d17) = d17 else {
        return false;
    };

    if v.is_sign_negative() {
        buf.push(b'-');
    }
    // Any decimal of at most 15 digits that reads back as `a` is within half an ulp of it, so it
    // is the 15-digit rounding of `a` (possibly with trailing zeros): one candidate to test.
    // The test is exact: d15 < 2^53 and 10^|q| (|q| <= 22) are exact, and one IEEE operation
    // rounds correctly, as a correct parser does.
    // Below 1e-8, 10^q is not exact in f64; those rare values are checked by parsing instead.
    // Such a decimal is also within 11.1 units of the 17th digit (half an ulp is below 2^-53 a,
    // and a < 10^(k+1)), so d17 is at most 11 away from a multiple of 100: otherwise skip the
    // test. That spares most full-precision values the second rounding and a division.
    let q = k - 14;
    let near_short = !(12..=88).contains(&(d17 % 100));
    if k <= 14 && near_short {
        if let Some(d15) = scaled_round(m, e, 14 - k) {
            if let Some(&p10) = POW10_F64.get(q.unsigned_abs() as usize) {
                let back = if q >= 0 {
                    d15 as f64 * p10
                } else {
                    d15 as f64 / p10
                };
                if back == a {
                    push_sci15(buf, d15, k);
                    return true;
                }
            } else {
                let start = buf.len();
                push_sci15(buf, d15, k);
                if fast_float2::parse::<f64, _>(&buf[start..]).is_ok_and(|b| b == a) {
                    return true;
                }
                buf.truncate(start);
            }
        }
    }
    push_sig17(buf, d17, k);
    true
}

/// Write a 15-digit rounding `d * 10^(k - 14)`; rounding up may have made it 10^15.
fn push_sci15(buf: &mut Vec<u8>, d: u64, k: i32) {
    let d = d * 100;
    if d >= TEN_POW[17] {
        push_sig17(buf, d / 10, k + 1);
    } else {
        push_sig17(buf, d, k);
    }
}

/// `{:e}` of an integer: `33108` -> `3.3108e4`, `0` -> `0e0`, `100` -> `1e2`.
fn push_int_as_exp(buf: &mut Vec<u8>, negative: bool, m: u64) {
    if negative {
        buf.push(b'-');
    }
    if m == 0 {
        buf.extend_from_slice(b"0e0");
    } else if m < TEN_POW[8] {
        // Raw counts: one word of digits. Shift out the leading zero digits (low bytes); the
        // trailing zero digits are then high zero bytes, like the unused ones.
        let w = digits8(m as u32);
        let leading = w.trailing_zeros() as usize / 8;
        let w = w >> (8 * leading);
        let sig = 8 - w.leading_zeros() as usize / 8;
        let start = buf.len();
        buf.extend_from_slice(&[(w as u8) | b'0', b'.']);
        push_word(buf, (w >> 8) | ASCII_ZEROS, sig - 1);
        if sig == 1 {
            buf.truncate(start + 1); // `1e2`, not `1.e2`
        }
        let exponent = (7 - leading) as u64; // digits - 1
        push_word(buf, u64::from(b'e') | ((exponent | 0x30) << 8), 2);
    } else {
        // m < 2^53 < 10^16, so k <= 15 and the scaled value has 17 digits.
        let k = m.ilog10();
        push_sig17(buf, m * TEN_POW[(16 - k) as usize], k as i32);
    }
}

/// `10^i` for `i <= 17`.
const TEN_POW: [u64; 18] = {
    let mut t = [1u64; 18];
    let mut i = 1;
    while i < 18 {
        t[i] = t[i - 1] * 10;
        i += 1;
    }
    t
};

const ASCII_ZEROS: u64 = 0x3030_3030_3030_3030;

/// The 8 decimal digits of `n < 10^8` as byte values 0..=9, first digit in the lowest byte
/// (so `to_le_bytes` gives them in reading order).
///
/// Computed in one register, lanes of 32, then 16, then 8 bits: a digit loop is a chain of 17
/// dependent divisions, and digits stored piecewise and reloaded as one block stall the CPU's
/// store forwarding; both showed up as most of the write time.
#[inline]
fn digits8(n: u32) -> u64 {
    let n = u64::from(n);
    let x = (n / 10_000) | ((n % 10_000) << 32); // [abcd][efgh]
                                                 // x / 100 per 32-bit lane: exact for lanes below 43699.
    let hundreds = ((x * 5243) >> 19) & 0x0000_007F_0000_007F; // [ab][ef]
    let y = hundreds | ((x - hundreds * 100) << 16); // [ab][cd][ef][gh]
                                                     // y / 10 per 16-bit lane: exact for lanes below 179.
    let tens = ((y * 103) >> 10) & 0x000F_000F_000F_000F; // [a][c][e][g]
    tens | ((y - tens * 10) << 8) // [a][b][c][d][e][f][g][h]
}

/// Append the low `n` bytes of `w`. A fixed 8-byte copy plus a truncation is cheaper than a
/// variable-length copy (which calls `memmove`).
#[inline]
fn push_word(buf: &mut Vec<u8>, w: u64, n: usize) {
    let len = buf.len();
    buf.extend_from_slice(&w.to_le_bytes());
    buf.truncate(len + n);
}

/// Write `d * 10^(exp10 - 16)`, where `10^16 <= d < 10^17`, as `D.DDDe<exp10>` without trailing
/// zeros (and without the point when nothing follows it, as `{:e}` does: `1e0`).
fn push_sig17(buf: &mut Vec<u8>, d: u64, exp10: i32) {
    let lead = (d / TEN_POW[16]) as u8;
    let rest = d % TEN_POW[16];
    let hi = digits8((rest / TEN_POW[8]) as u32);
    let lo = digits8((rest % TEN_POW[8]) as u32);
    // Trailing zero digits are the high zero bytes of the last non-zero word.
    let frac_len = if lo != 0 {
        16 - lo.leading_zeros() as usize / 8
    } else if hi != 0 {
        8 - hi.leading_zeros() as usize / 8
    } else {
        0
    };
    let start = buf.len();
    buf.extend_from_slice(&[b'0' + lead, b'.']);
    buf.extend_from_slice(&(hi | ASCII_ZEROS).to_le_bytes());
    buf.extend_from_slice(&(lo | ASCII_ZEROS).to_le_bytes());
    buf.truncate(start + if frac_len == 0 { 1 } else { 2 + frac_len });

    let a = u64::from(exp10.unsigned_abs()); // at most 324
    let (digits, nd) = if a < 10 {
        (a | 0x30, 1)
    } else if a < 100 {
        (((a / 10) | 0x30) | (((a % 10) | 0x30) << 8), 2)
    } else {
        let (h, r) = (a / 100, a % 100);
        (
            (h | 0x30) | (((r / 10) | 0x30) << 8) | (((r % 10) | 0x30) << 16),
            3,
        )
    };
    let (sign, ns) = if exp10 < 0 {
        (u64::from(b'-') << 8, 2)
    } else {
        (0, 1)
    };
    push_word(buf, u64::from(b'e') | sign | (digits << (8 * ns)), ns + nd);
}

/// Lines formatted by one rayon task before the blocks are written in order.
const BLOCK_LINES: usize = 2048;
/// Blocks formatted per round, per thread. Several per thread let work-stealing even out a
/// thread that the OS delays; with one or two each round waited for the slowest and, on a busy
/// machine, took as long as formatting on one thread.
const BLOCKS_PER_THREAD: usize = 8;
/// Bound on the blocks of one round (~140 kB each), so memory does not grow with the core count.
const MAX_BLOCKS: usize = 32;

/// Write samples in the IMUCalibDumper layout.
///
/// Fails with [`io::ErrorKind::InvalidInput`] (before writing anything) when the columns differ in
/// length or a value is NaN or infinite, since such a file could not be read back. The writer is
/// not flushed: the caller owns it (and a `BufWriter` around it gains nothing, as blocks of
/// thousands of lines are written at once).
pub fn write_triad<W: Write>(mut w: W, t_s: &[f64], xyz: &[Vector3<f64>]) -> io::Result<()> {
    if t_s.len() != xyz.len() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} timestamps but {} samples", t_s.len(), xyz.len()),
        ));
    }
    let bad = t_s
        .iter()
        .zip(xyz)
        .position(|(t, v)| !t.is_finite() || !v.iter().all(|x| x.is_finite()));
    if let Some(i) = bad {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "sample {i} (t = {} s) has a NaN or infinite value: {} {} {}",
                t_s[i], xyz[i].x, xyz[i].y, xyz[i].z
            ),
        ));
    }

    let n = t_s.len();
    let tasks = (rayon::current_num_threads().max(1) * BLOCKS_PER_THREAD).min(MAX_BLOCKS);
    let mut blocks: Vec<Vec<u8>> = vec![Vec::new(); tasks.min(n.div_ceil(BLOCK_LINES)).max(1)];
    let group = BLOCK_LINES * blocks.len();
    let mut start = 0;
    while start < n {
        blocks.par_iter_mut().enumerate().for_each(|(k, buf)| {
            buf.clear();
            let lo = (start + k * BLOCK_LINES).min(n);
            let hi = (lo + BLOCK_LINES).min(n);
            for i in lo..hi {
                format_line(buf, t_s[i], &xyz[i]);
            }
        });
        for b in &blocks {
            w.write_all(b)?;
        }
        start += group;
    }
    Ok(())
}

/// Write a recording as the two IMUCalibDumper files (plain writes; no temporary file, no fsync).
pub fn write_recording_files(
    acc_path: &Path,
    gyr_path: &Path,
    rec: &Recording,
) -> Result<(), FormatError> {
    let write_one = |path: &Path, xyz: &[Vector3<f64>]| -> Result<(), FormatError> {
        let io_err = |source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut f = std::fs::File::create(path).map_err(io_err)?;
        write_triad(&mut f, &rec.t_s, xyz).map_err(io_err)?;
        f.flush().map_err(io_err)
    };
    let (a, g) = rayon::join(
        || write_one(acc_path, &rec.acc_raw),
        || write_one(gyr_path, &rec.gyr_raw),
    );
    a.and(g)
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

    fn triad(name: &str, t: &[f64]) -> TriadFile {
        let xyz = t.iter().map(|&t| Vector3::new(t, -t, 1.0)).collect();
        TriadFile::from_samples(PathBuf::from(name), t.to_vec(), xyz).unwrap()
    }

    #[test]
    fn pairs_identical_timestamps() {
        let t: Vec<f64> = (0..100).map(|i| 0.03 + i as f64 * 0.01).collect();
        let (rec, rep) = pair(&triad("a", &t), &triad("g", &t)).unwrap();
        assert_eq!(rec.t_s, t, "timestamps must not be shifted");
        assert_eq!(rep.matched, 100);
        assert!(rep.is_clean());
    }

    #[test]
    fn drops_duplicates_and_unmatched_samples() {
        let a = triad("a", &[0.0, 0.01, 0.01, 0.02, 0.03, 0.05, 0.06]);
        // gyro misses 0.02, has an extra 0.04, a jittered 0.05 and a duplicate 0.06
        let g = triad(
            "g",
            &[0.0, 0.01, 0.03, 0.04, 0.050_000_005, 0.06, 0.06, 0.07],
        );
        let (rec, rep) = pair(&a, &g).unwrap();
        assert_eq!(rec.t_s, vec![0.0, 0.01, 0.03, 0.05, 0.06]);
        assert_eq!(rec.acc_raw[1].x, 0.01);
        assert_eq!(
            rec.gyr_raw[3].x, 0.050_000_005,
            "gyro value paired, acc timestamp kept"
        );
        assert_eq!(
            rep,
            PairReport {
                matched: 5,
                acc_only: 1,
                gyr_only: 2,
                duplicates_acc: 1,
                duplicates_gyr: 1,
                tolerance_s: 1e-5,
            }
        );
        assert!(rec.t_s.windows(2).all(|w| w[1] > w[0]));
    }

    #[test]
    fn pair_owned_gives_what_pair_gives() {
        let a = triad("a", &[0.0, 0.01, 0.01, 0.02, 0.03, 0.05, 0.06, 0.08]);
        let g = triad(
            "g",
            &[0.0, 0.01, 0.03, 0.04, 0.050_000_005, 0.06, 0.06, 0.07],
        );
        let by_ref = pair(&a, &g).unwrap();
        assert_eq!(pair_owned(a.clone(), g.clone()).unwrap(), by_ref);
        // and the reverse roles, where the gyroscope has the extra samples
        assert_eq!(
            pair_owned(g.clone(), a.clone()).unwrap(),
            pair(&g, &a).unwrap()
        );
    }

    #[test]
    fn unsorted_timestamp_names_file_line_and_values() {
        let text = "0.0 1 2 3\n\n0.02 1 2 3\n0.01 1 2 3\n";
        let a = parse_str(text).unwrap();
        let e = pair(&a, &a).unwrap_err().to_string();
        assert_eq!(
            e,
            "test.txt:4: timestamp 0.01 s is earlier than 0.02 s on line 3; timestamps must not decrease"
        );
    }

    #[test]
    fn no_match_is_an_error() {
        let a = triad("a", &[0.0, 0.01]);
        let g = triad("g", &[100.0, 100.01]);
        assert!(matches!(
            pair(&a, &g),
            Err(FormatError::NoMatchedSamples { .. })
        ));
        let e = triad("e", &[]);
        assert!(matches!(pair(&e, &g), Err(FormatError::Empty { .. })));
    }

    #[test]
    fn line_format_is_the_dumper_layout() {
        let mut buf = Vec::new();
        format_line(&mut buf, 511.718, &Vector3::new(33108.0, -1.5e-3, 0.0));
        assert_eq!(
            std::str::from_utf8(&buf).unwrap(),
            "\t511.718000\t3.3108e4\t-1.5e-3\t0e0\n"
        );
        buf.clear();
        format_line(&mut buf, 0.02984, &Vector3::new(-0.0, 1e300, 4.0e15));
        assert_eq!(
            std::str::from_utf8(&buf).unwrap(),
            "\t0.029840\t-0e0\t1e300\t4e15\n"
        );
    }

    /// The layout as a whole: tabs, 6-decimal timestamps, value spellings, `\n` endings.
    #[test]
    fn writer_output_matches_golden() {
        let t = [0.02984, 0.039857, 1.5, 511.718, 3600.0000004, 7200.9999996];
        let xyz = [
            Vector3::new(33108.0, 33329.0, 36429.0),
            Vector3::new(-1.0, 0.0, -0.0),
            Vector3::new(0.0024, -1.5e-3, 9.81),
            Vector3::new(1.0 / 3.0, 0.1 + 0.2, 1e-300),
            Vector3::new(65535.0, 1e15, 123456.789),
            Vector3::new(-32768.0, 2.5e-9, 4.9e-324),
        ];
        let mut out = Vec::new();
        write_triad(&mut out, &t, &xyz).unwrap();
        let text = String::from_utf8(out).unwrap();
        crate::io::golden::assert_golden("triad.txt", &text);
        let back = parse_triad(text.as_bytes(), &p()).unwrap();
        assert_eq!(back.xyz, xyz.to_vec());
    }

    #[test]
    fn writer_rejects_what_could_not_be_read_back() {
        let mut out = Vec::new();
        let e = write_triad(
            &mut out,
            &[0.0, 1.0],
            &[Vector3::zeros(), Vector3::new(0.0, f64::NAN, 0.0)],
        );
        assert_eq!(e.unwrap_err().kind(), io::ErrorKind::InvalidInput);
        assert!(out.is_empty(), "nothing written before the check");
        assert!(write_triad(&mut out, &[0.0], &[]).is_err());
    }

    #[test]
    fn written_timestamp_is_what_the_reader_sees() {
        for t in [0.0, 0.02984, 511.718, 3600.0000004, 1e13, -2.5e-7] {
            let mut buf = Vec::new();
            format_line(&mut buf, t, &Vector3::zeros());
            let f = parse_triad(&buf, &p()).unwrap();
            assert_eq!(f.t_s[0], written_timestamp(t), "{t}");
        }
    }

    /// Values near the 2^53 edge and plain integers must match std's `{:e}` exactly.
    #[test]
    fn integer_fast_path_equals_std() {
        for v in [
            0.0,
            -0.0,
            1.0,
            10.0,
            100.0,
            33108.0,
            -65535.0,
            1e15,
            9007199254740991.0,
            9007199254740992.0,
            123456789.0,
        ] {
            let mut buf = Vec::new();
            push_value(&mut buf, v);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v:e}"), "{v}");
        }
    }

    fn value_text(v: f64) -> String {
        let mut buf = Vec::new();
        push_value(&mut buf, v);
        String::from_utf8(buf).unwrap()
    }

    /// Significant digits of a `{:e}` string.
    fn sig_digits(s: &str) -> usize {
        let mantissa = s.trim_start_matches('-').split('e').next().unwrap_or("");
        mantissa.bytes().filter(u8::is_ascii_digit).count()
    }

    #[test]
    fn float_values_match_std_when_short_and_are_exact_otherwise() {
        for v in [
            0.0024,
            -1.5e-3,
            0.1,
            0.3,
            9.81,
            33108.5,
            1e-16,
            1e16f64.next_down(),
            0.5,
            2.5e-8,
            1.0 / 3.0,
            std::f64::consts::PI,
            1e15 + 0.5,
            0.1 + 0.2,
            123456789.123456,
            -0.000123456789012345,
        ] {
            let ours = value_text(v);
            assert_eq!(
                ours.parse::<f64>().unwrap().to_bits(),
                v.to_bits(),
                "{v}: {ours}"
            );
            let std = format!("{v:e}");
            if sig_digits(&std) <= 15 {
                assert_eq!(ours, std, "{v}");
            } else {
                assert!(sig_digits(&ours) <= 17, "{v}: {ours}");
            }
        }
        assert_eq!(value_text(1.0 / 3.0), "3.3333333333333331e-1");
        assert_eq!(value_text(0.1 + 0.2), "3.0000000000000004e-1");
    }

    proptest! {
        /// Every finite double reads back bit for bit; short ones are spelled as std spells them.
        /// Half the cases have exponents around the hand-made path's range [1e-16, 1e16).
        #[test]
        fn float_formatting_round_trips(
            bits in prop_oneof![
                any::<u64>(),
                (any::<u64>(), 960u64..1080).prop_map(|(b, ex)| (b & !(0x7ffu64 << 52)) | (ex << 52)),
            ]
        ) {
            let v = f64::from_bits(bits);
            prop_assume!(v.is_finite());
            let ours = value_text(v);
            let back: f64 = ours.parse().unwrap();
            prop_assert_eq!(back.to_bits(), v.to_bits(), "{} -> {}", v, ours);
            let std = format!("{v:e}");
            if sig_digits(&std) <= 15 || !(1e-16..1e16).contains(&v.abs()) {
                prop_assert_eq!(ours, std);
            } else {
                prop_assert!(sig_digits(&ours) <= 17, "{}", ours);
            }
        }

        /// Values a device prints (up to 15 significant digits) come out as they went in.
        #[test]
        fn short_decimals_keep_their_spelling(m in 1i64..1_000_000_000_000_000, exp in -20i32..20) {
            let text = format!("{m}e{exp}");
            let v: f64 = text.parse().unwrap();
            prop_assert_eq!(value_text(v), format!("{v:e}"));
            prop_assert_eq!(value_text(-v), format!("{:e}", -v));
        }

        /// Raw counts (below 10^8 take their own path).
        #[test]
        fn small_integers_equal_std(m in -200_000_000i64..200_000_000) {
            let v = m as f64;
            prop_assert_eq!(value_text(v), format!("{v:e}"));
        }

        #[test]
        fn integer_fast_path_equals_std_everywhere(m in -(1i64 << 53)..(1i64 << 53)) {
            let v = m as f64;
            let mut buf = Vec::new();
            push_value(&mut buf, v);
            prop_assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v:e}"));
        }

        #[test]
        fn timestamp_fast_path_agrees_with_std(t in -1e7f64..1e7) {
            let mut buf = Vec::new();
            push_timestamp(&mut buf, t);
            let ours = std::str::from_utf8(&buf).unwrap().to_owned();
            let back: f64 = ours.parse().unwrap();
            // Only near-ties may round differently from std (both within half a microsecond).
            prop_assert!((back - t).abs() <= 5e-7 * (1.0 + 1e-9) + t.abs() * 1e-15, "{t} -> {ours}");
            prop_assert_eq!(ours.split('.').nth(1).map(str::len), Some(6));
            let x = t.abs() * 1e6;
            if (x - x.floor() - 0.5).abs() > 1e-3 {
                prop_assert_eq!(ours, format!("{t:.6}"));
            }
        }

        /// write -> parse gives the values bit for bit and the timestamps to a microsecond.
        #[test]
        fn write_then_parse_round_trips(
            samples in prop::collection::vec(
                (0.0f64..1e6, prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
                 -1e6f64..1e6, (-70000i32..70000).prop_map(f64::from)),
                1..200,
            )
        ) {
            let t: Vec<f64> = samples.iter().map(|s| s.0).collect();
            let xyz: Vec<Vector3<f64>> = samples.iter().map(|s| Vector3::new(s.1, s.2, s.3)).collect();
            let mut out = Vec::new();
            write_triad(&mut out, &t, &xyz).unwrap();
            let back = parse_triad(&out, &p()).unwrap();
            prop_assert_eq!(back.len(), t.len());
            for i in 0..t.len() {
                prop_assert!((back.t_s[i] - t[i]).abs() <= 1e-6, "{} vs {}", back.t_s[i], t[i]);
                for (got, want) in back.xyz[i].iter().zip(xyz[i].iter()) {
                    prop_assert_eq!(got.to_bits(), want.to_bits());
                }
            }
        }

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
