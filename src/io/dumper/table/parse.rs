//! Reading the sample lines into the two triads, streaming: one line into its time and both
//! triads (`parse_line`, which also gives where each triad value's text is, for the rewrite), a
//! block of lines in parallel line-aligned chunks (`parse_block`), the file block by block with
//! the layout found from the lines before its first sample line (`drive`, shared with the
//! rewrite), and the readers on top: [`read_imu_file`], [`read_imu_recording`] and
//! [`for_each_imu_sample`].
//!
//! Invariants: the file is read in blocks of whole lines and never held whole (only the parsed
//! samples stay, and [`for_each_imu_sample`] keeps none); the error is the first bad line in file
//! order, named by file, 1-based line, column number and name; after the first sample line,
//! blank and `#` comment lines are the only lines not read; a file without a time column gives
//! sample `i` the time `i / rate`.

use std::path::Path;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::fields::{parse_number, parse_time, quote_field, trim, Fields};
use super::layout::{is_header, resolve_layout, Preamble, TableLayout, TableOptions};
use super::names::Role;
use crate::io::dumper::pairing::{pair_one_file, PairReport};
use crate::io::dumper::reading::{
    block_text, count_lines, line_aligned_chunks, TriadFile, MIN_CHUNK_BYTES,
};
use crate::io::input::LineBlocks;
use crate::io::FormatError;
use crate::sample::Recording;
use crate::wire::text::TimeUnit;

/// Text read and parsed at a time, as for the two-file reader.
pub(super) const BLOCK_BYTES: usize = 1 << 20;

/// A field error on a chunk-local line (0-based).
struct LineError {
    line: usize,
    /// 0-based field index.
    column: usize,
    found: String,
    expected: String,
}

/// The values of one sample line and where the triads' fields are in it.
pub(super) struct LineValues {
    pub(super) t: f64,
    pub(super) acc: Vector3<f64>,
    pub(super) gyr: Vector3<f64>,
    /// Byte ranges of the `ax..gz` fields in the line.
    pub(super) spans: [(usize, usize); 6],
}

/// What [`parse_line`] needs of the layout, precomputed.
pub(super) struct LineSpec<'a> {
    pub(super) layout: &'a TableLayout,
    pub(super) time_unit: TimeUnit,
}

/// Parse a sample line (without its `\n`; not blank, not a comment). The time is NaN when the
/// layout has none.
pub(super) fn parse_line(
    line: &[u8],
    spec: &LineSpec<'_>,
) -> Result<LineValues, (usize, String, String)> {
    let roles = &spec.layout.roles;
    let mut v = LineValues {
        t: f64::NAN,
        acc: Vector3::zeros(),
        gyr: Vector3::zeros(),
        spans: [(0, 0); 6],
    };
    let mut count = 0;
    for (k, (a, b)) in Fields::new(line, spec.layout.separator).enumerate() {
        count = k + 1;
        let Some(&role) = roles.get(k) else {
            return Err((
                k,
                quote_field(&line[a..b]),
                format!(
                    "the end of the line ({} {} separated fields)",
                    roles.len(),
                    spec.layout.separator
                ),
            ));
        };
        if !role.is_read() {
            continue;
        }
        let field = &line[a..b];
        let parsed = if role == Role::Time {
            parse_time(field, spec.time_unit)
        } else {
            parse_number(field)
        };
        let x = parsed.map_err(|e| (k, quote_field(field), e.to_owned()))?;
        match role {
            Role::Time => v.t = x,
            Role::Acc(i) => {
                v.acc[i] = x;
                v.spans[i] = (a, b);
            }
            Role::Gyr(i) => {
                v.gyr[i] = x;
                v.spans[3 + i] = (a, b);
            }
            Role::Temperature | Role::Skip => {}
        }
    }
    if count < roles.len() {
        return Err((
            count,
            "the end of the line".to_owned(),
            format!("{} {} separated fields", roles.len(), spec.layout.separator),
        ));
    }
    Ok(v)
}

/// A line's kind: blank, `#` comment, or a sample line.
pub(super) fn is_sample_line(line: &[u8]) -> bool {
    let t = trim(line);
    !t.is_empty() && t[0] != b'#'
}

/// The samples of one chunk: per sample its time (NaN without a time column), both triads and
/// its chunk-local 0-based line.
#[derive(Default)]
struct Parsed {
    t: Vec<f64>,
    acc: Vec<Vector3<f64>>,
    gyr: Vec<Vector3<f64>>,
    line: Vec<usize>,
}

impl Parsed {
    fn clear(&mut self) {
        self.t.clear();
        self.acc.clear();
        self.gyr.clear();
        self.line.clear();
    }
}

fn parse_chunk(chunk: &[u8], spec: &LineSpec<'_>) -> Result<Parsed, LineError> {
    let mut out = Parsed::default();
    for (i, line) in chunk.split(|&b| b == b'\n').enumerate() {
        if !is_sample_line(line) {
            continue;
        }
        let v = parse_line(line, spec).map_err(|(column, found, expected)| LineError {
            line: i,
            column,
            found,
            expected,
        })?;
        out.t.push(v.t);
        out.acc.push(v.acc);
        out.gyr.push(v.gyr);
        out.line.push(i);
    }
    Ok(out)
}

/// Parse the sample lines of `bytes` (whole lines after `lines_before` lines of the file) in
/// parallel chunks into `out`, lines made 1-based in the whole file. Errors: the first bad
/// line in file order.
fn parse_block(
    path: &Path,
    layout: &TableLayout,
    bytes: &[u8],
    lines_before: usize,
    out: &mut Parsed,
) -> Result<(), FormatError> {
    out.clear();
    let tasks = rayon::current_num_threads().max(1) * 8;
    let chunks = line_aligned_chunks(bytes, (bytes.len() / tasks).max(MIN_CHUNK_BYTES));
    let spec = LineSpec {
        layout,
        time_unit: layout.time_unit,
    };
    let results: Vec<Result<Parsed, LineError>> = chunks
        .par_iter()
        .map(|r| parse_chunk(&bytes[r.clone()], &spec))
        .collect();
    let mut line_base = lines_before;
    for (res, r) in results.into_iter().zip(&chunks) {
        match res {
            Ok(p) => {
                out.t.extend_from_slice(&p.t);
                out.acc.extend_from_slice(&p.acc);
                out.gyr.extend_from_slice(&p.gyr);
                out.line.extend(p.line.iter().map(|l| line_base + l + 1));
            }
            Err(e) => {
                return Err(FormatError::Column {
                    path: path.to_path_buf(),
                    line: line_base + e.line + 1,
                    column: e.column + 1,
                    name: layout
                        .names
                        .get(e.column)
                        .cloned()
                        .unwrap_or_else(|| "extra".to_owned()),
                    found: e.found,
                    expected: e.expected,
                })
            }
        }
        line_base += count_lines(&bytes[r.clone()]);
    }
    Ok(())
}

/// Read `path` block by block: find the layout from the lines before the first sample line,
/// then hand `on_block(layout, preamble, lines, lines_before)` the text from that line on, one
/// block at a time (`preamble`: the lines before it, with the first block of samples, when
/// `keep_preamble`; else empty). Errors: [`FormatError::Empty`] without a sample line.
pub(super) fn drive(
    path: &Path,
    opts: &TableOptions,
    block_bytes: usize,
    keep_preamble: bool,
    mut on_block: impl FnMut(&TableLayout, &[u8], &[u8], usize) -> Result<(), FormatError>,
) -> Result<TableLayout, FormatError> {
    let mut blocks = LineBlocks::open(path, block_bytes)?;
    let mut layout: Option<TableLayout> = None;
    let mut pre = Preamble::default();
    let mut kept: Vec<u8> = Vec::new();
    while let Some(block) = blocks.next_block()? {
        let text = block_text(&block);
        if let Some(l) = &layout {
            on_block(l, &[], text, block.lines_before)?;
            continue;
        }
        let mut pos = 0;
        let mut line_no = block.lines_before;
        while pos < text.len() {
            let end = text[pos..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(text.len(), |p| pos + p);
            let line = trim(&text[pos..end]);
            line_no += 1;
            if line.is_empty() {
            } else if line[0] == b'#' {
                pre.last_comment = Some((line_no, String::from_utf8_lossy(line).into_owned()));
            } else if pre.header.is_none() && is_header(line, opts.columns.as_deref()) {
                pre.header = Some((line_no, String::from_utf8_lossy(line).into_owned()));
            } else {
                let l = resolve_layout(path, opts, &pre, line, line_no)?;
                if keep_preamble {
                    kept.extend_from_slice(&text[..pos]);
                }
                on_block(&l, &kept, &text[pos..], line_no - 1)?;
                layout = Some(l);
                break;
            }
            pos = end + 1;
        }
        if layout.is_none() && keep_preamble {
            kept.extend_from_slice(text);
        }
    }
    layout.ok_or_else(|| FormatError::Empty {
        path: path.to_path_buf(),
    })
}

/// A one-file log as read: one [`TriadFile`] per triad (the same stamps and line map, both
/// named for the file) and its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct ImuFile {
    pub acc: TriadFile,
    pub gyr: TriadFile,
    pub layout: TableLayout,
}

/// The time of the `n`-th sample (0-based): its stamp, or `n / rate` without a time column.
fn sample_time(layout: &TableLayout, stamp: f64, n: usize) -> f64 {
    match layout.rate_hz {
        Some(r) => n as f64 / r,
        None => stamp,
    }
}

/// Warn once when the time steps are far longer than any IMU's period: a unit mistaken.
fn check_time_unit(path: &Path, layout: &TableLayout, t: &[f64]) {
    if !layout.has_time() {
        return;
    }
    let mut steps: Vec<f64> = t
        .windows(2)
        .take(1000)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return;
    }
    let mid = steps.len() / 2;
    let (_, m, _) = steps.select_nth_unstable_by(mid, f64::total_cmp);
    if *m > 1.0 {
        tracing::warn!(
            "{}: the time column steps by {:.4e} s a sample, read as {}: an IMU samples faster \
             than once a second; is the time in ms, us or ns? (--time-unit)",
            path.display(),
            *m,
            layout.time_unit
        );
    }
}

/// Read a one-file log (plain or gzip) into its two triads, streaming: the text is parsed
/// block by block, in parallel, as it is read.
///
/// Errors: the layout ([`FormatError::Layout`]), a bad field ([`FormatError::Column`]), no
/// sample ([`FormatError::Empty`]), or the file ([`FormatError::Io`],
/// [`FormatError::Decompress`]). Order and duplicates are the pairing's to judge.
pub fn read_imu_file(path: &Path, opts: &TableOptions) -> Result<ImuFile, FormatError> {
    let mut acc = TriadFile::empty(path);
    let mut gyr = TriadFile::empty(path);
    let mut part = Parsed::default();
    let mut first = true;
    let layout = drive(path, opts, BLOCK_BYTES, false, |layout, _, text, before| {
        parse_block(path, layout, text, before, &mut part)?;
        if first && !part.t.is_empty() {
            check_time_unit(path, layout, &part.t);
            first = false;
        }
        for i in 0..part.t.len() {
            let t = sample_time(layout, part.t[i], acc.len());
            acc.push_sample(t, part.acc[i], part.line[i]);
            gyr.push_sample(t, part.gyr[i], part.line[i]);
        }
        Ok(())
    })?;
    if acc.is_empty() {
        return Err(FormatError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(ImuFile { acc, gyr, layout })
}

/// Read a one-file log and pair its triads into a [`Recording`], as
/// [`read_recording`](super::super::read_recording) does for two files: the same repeated-line,
/// coarse-stamp and duplicate handling, each warning given once for the one file.
pub fn read_imu_recording(
    path: &Path,
    opts: &TableOptions,
) -> Result<(Recording, PairReport, TableLayout), FormatError> {
    let f = read_imu_file(path, opts)?;
    let (rec, report) = pair_one_file(f.acc, f.gyr)?;
    Ok((rec, report, f.layout))
}

/// Stream a one-file log, handing every sample to `f(t_s, acc, gyr)` in file order without
/// keeping them (memory: one block whatever the length), as
/// [`for_each_sample`](super::super::for_each_sample) does for one triad file; a decreasing time is
/// an error naming both lines. Returns the samples read and the layout.
pub fn for_each_imu_sample(
    path: &Path,
    opts: &TableOptions,
    chunk_bytes: usize,
    mut f: impl FnMut(f64, &Vector3<f64>, &Vector3<f64>),
) -> Result<(usize, TableLayout), FormatError> {
    let mut part = Parsed::default();
    let mut n = 0usize;
    let mut prev: Option<(f64, usize)> = None;
    let layout = drive(path, opts, chunk_bytes, false, |layout, _, text, before| {
        parse_block(path, layout, text, before, &mut part)?;
        if n == 0 && !part.t.is_empty() {
            check_time_unit(path, layout, &part.t);
        }
        for i in 0..part.t.len() {
            let t = sample_time(layout, part.t[i], n);
            if let Some((pt, pl)) = prev {
                // Not `t < pt`: a NaN must fail too.
                if t.partial_cmp(&pt).is_none_or(|o| o.is_lt()) {
                    return Err(FormatError::Unsorted {
                        path: path.to_path_buf(),
                        line: part.line[i],
                        prev_line: pl,
                        prev_s: pt,
                        this_s: t,
                    });
                }
            }
            f(t, &part.acc[i], &part.gyr[i]);
            prev = Some((t, part.line[i]));
            n += 1;
        }
        Ok(())
    })?;
    if n == 0 {
        return Err(FormatError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok((n, layout))
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{err, file, no_opts, read, v};
    use super::super::{write_imu_table, Separator};
    use super::*;
    use crate::io::dumper::{parse_triad, read_recording, write_recording_files};
    use proptest::prelude::*;
    use std::io::Write;

    #[test]
    fn a_bad_field_names_line_column_and_expectation() {
        let head = "t,ax,ay,az,gx,gy,gz\n0,1,2,3,4,5,6\n";
        let cases = [
            ("0.01,1,2,x3,4,5,6\n", "imu.csv:3: column 4 `az`: expected a number, found `x3`"),
            ("0.01,1,2,3,4,5\n", "imu.csv:3: column 7 `gz`: expected 7 comma separated fields, found the end of the line"),
            ("0.01,1,2,3,4,5,6,7\n", "imu.csv:3: column 8 `extra`: expected the end of the line (7 comma separated fields), found `7`"),
            ("0.01,1,,3,4,5,6\n", "imu.csv:3: column 3 `ay`: expected a number, found an empty field"),
            ("0.01,1,2,3,inf,5,6\n", "imu.csv:3: column 5 `gx`: expected a finite number, found `inf`"),
            ("now,1,2,3,4,5,6\n", "imu.csv:3: column 1 `t`: expected a number, found `now`"),
        ];
        for (bad, want) in cases {
            let e = err(&format!("{head}{bad}0.02,1,2,3,4,5,6\n"), &no_opts());
            assert_eq!(e, want, "{bad:?}");
        }
        // With a header's names.
        let e = err(
            "time [s];acc_x;acc_y;acc_z;gyr_x;gyr_y;gyr_z\n0;1;2;3;4;5;six\n",
            &no_opts(),
        );
        assert_eq!(
            e,
            "imu.csv:2: column 7 `gyr_z`: expected a number, found `six`"
        );
    }

    /// Simulated-looking samples with coarse stamps (two a 10 ms stamp), a few lines written
    /// twice and one duplicate stamp with other values.
    fn coarse_session(n: usize) -> Recording {
        let mut rec = Recording::with_capacity(n);
        for k in 0..n {
            let t = 1_700_000_000.0 + ((k as u64 * 5) / 10 * 10) as f64 * 1e-3;
            let s = k as f64;
            rec.push(crate::sample::Sample {
                t_s: t,
                acc_raw: v(
                    100.0 + (s * 0.7).sin().round(),
                    -5.0 + s % 3.0,
                    16_000.0 + s % 7.0,
                ),
                gyr_raw: v(s % 5.0, -(s % 11.0), 2.0),
            });
        }
        rec
    }

    /// The same samples in two dumper files and in one file give the same recording, report
    /// and line numbers: coarse stamps rebuilt, repeated lines dropped, duplicates dropped.
    #[test]
    fn one_file_reads_as_the_two_files_do() {
        let mut rec = coarse_session(3_000);
        // Lines written twice, as a logger repeats them.
        for at in [700, 1_500, 2_222] {
            rec.t_s.insert(at, rec.t_s[at - 1]);
            rec.acc_raw.insert(at, rec.acc_raw[at - 1]);
            rec.gyr_raw.insert(at, rec.gyr_raw[at - 1]);
        }
        let dir = tempfile::tempdir().unwrap();
        let (a, g, one) = (
            dir.path().join("acc"),
            dir.path().join("gyr"),
            dir.path().join("imu.csv"),
        );
        write_recording_files(&a, &g, &rec).unwrap();
        let mut text = Vec::new();
        write_imu_table(&mut text, &rec, true).unwrap();
        std::fs::write(&one, &text).unwrap();

        let (two_rec, two_rep) = read_recording(&a, &g).unwrap();
        let (one_rec, one_rep, layout) = read_imu_recording(&one, &no_opts()).unwrap();
        assert_eq!(layout.spec(), "t,ax,ay,az,gx,gy,gz");
        assert_eq!(one_rec, two_rec);
        assert_eq!(one_rep, two_rep);
        assert_eq!((one_rep.repeated_acc, one_rep.repeated_gyr), (3, 3));
        assert_eq!(one_rec.len(), 3_000, "every real sample kept");
        assert!(one_rep.rebuilt[0].is_some(), "{one_rep:?}");
        assert!(one_rec
            .t_s
            .windows(2)
            .all(|w| (w[1] - w[0] - 0.005).abs() < 1e-6));
        // Line numbers: one header line more.
        let f = read_imu_file(&one, &no_opts()).unwrap();
        let two = parse_triad(&std::fs::read(&a).unwrap(), &a).unwrap();
        for i in [0, 699, 700, 701, 2_999] {
            assert_eq!(f.acc.line_of(i), two.line_of(i) + 1, "sample {i}");
        }
    }

    /// One line of a one-file log is repeated only when all six values repeat: a line whose
    /// gyroscope differs is a duplicate stamp (fine stamps: dropped as one).
    #[test]
    fn a_line_is_repeated_only_when_both_triads_repeat() {
        let mut text = String::from("t,ax,ay,az,gx,gy,gz\n");
        for k in 0..300 {
            let t = k as f64 * 0.005;
            text.push_str(&format!("{t},{k},1,2,3,4,5\n"));
            if k == 100 {
                text.push_str(&format!("{t},{k},1,2,3,4,5\n"));
            }
            if k == 200 {
                text.push_str(&format!("{t},{k},1,2,3,4,99\n"));
            }
        }
        let (_d, p) = file("imu.csv", &text);
        let (rec, rep, _) = read_imu_recording(&p, &no_opts()).unwrap();
        assert_eq!(rec.len(), 300);
        assert_eq!((rep.repeated_acc, rep.repeated_gyr), (1, 1), "{rep:?}");
        assert_eq!((rep.duplicates_acc, rep.duplicates_gyr), (1, 1), "{rep:?}");
        assert_eq!(
            rec.gyr_raw[200].z, 5.0,
            "the first of a duplicate stamp is kept"
        );
    }

    #[test]
    fn streaming_gives_every_sample_in_order_and_refuses_a_decrease() {
        let mut text = String::from("ax,ay,az,gx,gy,gz\n");
        for k in 0..5_000 {
            text.push_str(&format!("{k},0,1,2,3,4\n"));
        }
        let (_d, p) = file("imu.csv", &text);
        let opts = TableOptions {
            rate_hz: Some(100.0),
            ..no_opts()
        };
        let mut got = Vec::new();
        let (n, layout) =
            for_each_imu_sample(&p, &opts, 4096, |t, a, g| got.push((t, a.x, g.z))).unwrap();
        assert_eq!((n, layout.rate_hz), (5_000, Some(100.0)));
        assert_eq!(got[4_321], (43.21, 4_321.0, 4.0));
        let whole = read_imu_file(&p, &opts).unwrap();
        assert!(got.iter().zip(&whole.acc.t_s).all(|(g, t)| g.0 == *t));

        let (_d2, p2) = file(
            "imu.csv",
            "t,ax,ay,az,gx,gy,gz\n0.2,1,2,3,4,5,6\n# c\n0.1,1,2,3,4,5,6\n",
        );
        let e = for_each_imu_sample(&p2, &no_opts(), 4096, |_, _, _| {}).unwrap_err();
        assert_eq!(
            e.to_string(),
            "imu.csv:4: timestamp 0.1 s is earlier than 0.2 s on line 2; timestamps must not decrease"
                .replace("imu.csv", &p2.display().to_string())
        );
    }

    #[test]
    fn gzip_is_read_as_it_is_decompressed() {
        use flate2::write::GzEncoder;
        let text = "t,ax,ay,az,gx,gy,gz\n0,1,2,3,4,5,6\n0.01,1,2,3,4,5,7\n";
        let mut e = GzEncoder::new(Vec::new(), flate2::Compression::fast());
        e.write_all(text.as_bytes()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("imu.csv.gz");
        std::fs::write(&p, e.finish().unwrap()).unwrap();
        let f = read_imu_file(&p, &no_opts()).unwrap();
        assert_eq!(f.gyr.xyz[1], v(4.0, 5.0, 7.0));
    }

    /// A sample line of a random layout: header or not, separator, extra columns.
    #[derive(Debug, Clone)]
    struct Layout {
        sep: Separator,
        header: bool,
        time: bool,
        /// Extra columns: (position among the fields, text or number).
        extras: Vec<(usize, bool)>,
        /// Header spellings: 0 short (`ax`), 1 `acc_x`, 2 ROS (`linear_acceleration.x`).
        style: usize,
    }

    fn layout_strategy() -> impl Strategy<Value = Layout> {
        (
            prop::sample::select(vec![
                Separator::Comma,
                Separator::Semicolon,
                Separator::Tab,
                Separator::Spaces,
            ]),
            any::<bool>(),
            any::<bool>(),
            prop::collection::vec((0usize..9, any::<bool>()), 0..4),
            0usize..3,
        )
            .prop_map(|(sep, header, time, extras, style)| Layout {
                sep,
                header,
                time,
                extras,
                style,
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Whatever the separator, header and extra columns, the samples read back are the
        /// samples written.
        #[test]
        fn one_file_round_trip(
            layout in layout_strategy(),
            samples in prop::collection::vec(
                (0.0f64..1e-2, prop::array::uniform6(-1e5f64..1e5)), 1..60),
        ) {
            // Without a header, only trailing numeric extras keep the default layout.
            let header = layout.header || !layout.time;
            let names = |k: usize| -> String {
                let axes = ["x", "y", "z"];
                let (s, a) = (k / 3, axes[k % 3]);
                match (layout.style, s) {
                    (0, 0) => format!("a{a}"),
                    (0, _) => format!("g{a}"),
                    (1, 0) => format!("acc_{a} [m/s^2]"),
                    (1, _) => format!("gyro_{a} [rad/s]"),
                    (_, 0) => format!("field.linear_acceleration.{a}"),
                    (_, _) => format!("field.angular_velocity.{a}"),
                }
            };
            // The fields in order: Some(k) for value k (6: the time), None for an extra.
            let mut order: Vec<Option<usize>> = Vec::new();
            if layout.time {
                order.push(Some(6));
            }
            order.extend((0..6).map(Some));
            let mut extras = Vec::new();
            for (i, (at, text)) in layout.extras.iter().enumerate() {
                let at = if header { (*at).min(order.len()) } else { order.len() };
                let text = *text && header;
                order.insert(at, None);
                extras.push((i, text));
            }
            let sep = match layout.sep {
                Separator::Comma => ",",
                Separator::Semicolon => ";",
                Separator::Tab => "\t",
                Separator::Spaces => "  ",
            };
            let mut out = String::new();
            if header {
                let mut extra_no = 0;
                let hdr: Vec<String> = order.iter().map(|c| match c {
                    Some(6) => if layout.style == 2 { "field.header.stamp".to_owned() } else { "time".to_owned() },
                    Some(k) => names(*k),
                    None => { extra_no += 1; format!("m{extra_no}x") }
                }).collect();
                let hdr = if layout.sep == Separator::Spaces {
                    hdr.iter().map(|h| h.replace(' ', "")).collect::<Vec<_>>()
                } else {
                    hdr
                };
                out.push_str(&hdr.join(sep));
                out.push('\n');
            }
            let mut t = 0.0;
            let mut times = Vec::new();
            for (dt, vals) in &samples {
                t += dt + 1e-6;
                times.push(t);
                let mut extra_no = 0;
                let fields: Vec<String> = order.iter().map(|c| match c {
                    Some(6) => format!("{t}"),
                    Some(k) => format!("{}", vals[*k]),
                    None => {
                        extra_no += 1;
                        if extras[extra_no - 1].1 { "text".to_owned() } else { format!("{}", extra_no as f64 * 0.5) }
                    }
                }).collect();
                out.push_str(&fields.join(sep));
                out.push('\n');
            }
            let opts = TableOptions {
                rate_hz: (!layout.time).then_some(50.0),
                time_unit: (layout.time && layout.style == 2).then_some(TimeUnit::S),
                ..TableOptions::default()
            };
            let f = read(&out, &opts).map_err(|e| TestCaseError::fail(format!("{e}\n{out}")))?;
            prop_assert_eq!(f.acc.len(), samples.len());
            for (i, (_, vals)) in samples.iter().enumerate() {
                prop_assert_eq!(f.acc.xyz[i], v(vals[0], vals[1], vals[2]));
                prop_assert_eq!(f.gyr.xyz[i], v(vals[3], vals[4], vals[5]));
                let want_t = if layout.time { times[i] } else { i as f64 / 50.0 };
                prop_assert_eq!(f.acc.t_s[i], want_t);
                prop_assert_eq!(f.acc.line_of(i), i + 1 + usize::from(header));
            }
        }
    }
}
