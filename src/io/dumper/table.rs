//! One-file IMU logs: a line per sample holding both triads (`t,ax,ay,az,gx,gy,gz`, often with
//! a header line, more columns, or no time column), as most loggers write them.
//!
//! Reading gives what the two-file dumper format gives after reading: a [`TriadFile`] per triad,
//! both named for the one file and mapping every sample to its line, so that pairing, the
//! coarse-stamp rebuild ([`super::stamps`]), duplicate and repeated-line handling and every
//! warning are shared ([`read_imu_recording`] pairs them with `pair_one_file`).
//!
//! # The layout
//!
//! - Columns: [`TableOptions::columns`] (`record`'s `--columns` names: `t`, `ax`..`gz`, `temp`,
//!   `_`; a first line where a column they read is not a number is a header, not read), else a
//!   header line (the first line that is not numbers only) whose names are recognised ([`role_of`]: case-insensitive,
//!   quotes, surrounding blanks and a unit in brackets or parentheses ignored), else, with a
//!   first line of numbers only, `t,ax,ay,az,gx,gy,gz` for 7 or more fields (the others skipped)
//!   and `ax,ay,az,gx,gy,gz` (no time) for exactly 6. A `#` comment line just before the first
//!   sample (EuRoC's `#timestamp [ns],w_RS_S_x [rad s^-1],...`) is the header when its names
//!   give every column. Columns whose names are not recognised are skipped (they need not be
//!   numbers) and listed in one warning; a column the calibration needs that is missing, or
//!   two columns that claim one role, is a [`LayoutProblem`] naming the header line.
//! - Separator: comma, semicolon, tab or spaces, from the first sample line (a comma if it has
//!   one, else a semicolon, else a tab, else spaces), the same on every line. Runs of spaces,
//!   and runs of tabs, are one separator; comma and semicolon fields are trimmed, and a field in
//!   double quotes is read without them.
//! - Time: in [`TableOptions::time_unit`], default the unit the time column's header names
//!   (`time [ms]`, `timestamp_ns`; ROS's `%time` and `field.header.stamp` are nanoseconds), else
//!   seconds. Integer nanoseconds are split exactly before they become seconds. A file without a
//!   time column takes [`TableOptions::rate_hz`]: sample `i` is at `i / rate` s; a rate with a
//!   time column is refused, since it would contradict the stamps.
//! - Blank lines and `#` comment lines are skipped; gzip is read as it is decompressed
//!   ([`crate::io::input`]).
//!
//! Invariants: the file is read in line-aligned blocks ([`LineBlocks`]) and never held whole
//! (only the parsed samples stay); every error names the file and the 1-based line, and a field
//! error names the column by number and name and what was expected ([`FormatError::Column`]);
//! nothing that is not a blank or comment line is skipped silently.
//!
//! Writing: [`write_imu_table`] writes a recording as `t,ax,ay,az,gx,gy,gz` with a header
//! (the simulator's one-file output), with the dumper's number spellings, so a file read back
//! gives the same values bit for bit; [`rewrite_imu_file`] replaces the triads of every sample
//! line of a log and passes every other byte through (`apply`).

use std::fmt;
use std::io::Write;
use std::path::Path;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::pairing::{pair_one_file, PairReport};
use super::reading::{block_text, count_lines, line_aligned_chunks, TriadFile, MIN_CHUNK_BYTES};
use super::writing::{push_timestamp, push_value};
use crate::io::input::LineBlocks;
use crate::io::FormatError;
use crate::sample::Recording;
use crate::wire::text::{Column, TimeUnit};

/// Text read and parsed at a time, as for the two-file reader.
const BLOCK_BYTES: usize = 1 << 20;

/// How the fields of a line are separated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Separator {
    Comma,
    Semicolon,
    /// One or more tabs.
    Tab,
    /// One or more spaces (or tabs, in a file whose first sample line has none).
    Spaces,
}

impl Separator {
    /// From a sample line: a comma if it has one, else a semicolon, else a tab, else spaces.
    fn detect(line: &[u8]) -> Self {
        if line.contains(&b',') {
            Separator::Comma
        } else if line.contains(&b';') {
            Separator::Semicolon
        } else if line.contains(&b'\t') {
            Separator::Tab
        } else {
            Separator::Spaces
        }
    }

    /// The byte written between fields.
    pub fn byte(self) -> u8 {
        match self {
            Separator::Comma => b',',
            Separator::Semicolon => b';',
            Separator::Tab => b'\t',
            Separator::Spaces => b' ',
        }
    }
}

impl fmt::Display for Separator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Separator::Comma => "comma",
            Separator::Semicolon => "semicolon",
            Separator::Tab => "tab",
            Separator::Spaces => "space",
        })
    }
}

/// What a field of a line holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The sample's time.
    Time,
    /// Accelerometer axis 0, 1 or 2 (x, y, z).
    Acc(usize),
    /// Gyroscope axis 0, 1 or 2.
    Gyr(usize),
    /// A temperature: passed through, not read.
    Temperature,
    /// Anything else: not read (it need not be a number).
    Skip,
}

impl Role {
    /// `record`'s column name of the role (`_` for a skipped one).
    pub fn name(self) -> &'static str {
        match self {
            Role::Time => "t",
            Role::Acc(0) => "ax",
            Role::Acc(1) => "ay",
            Role::Acc(_) => "az",
            Role::Gyr(0) => "gx",
            Role::Gyr(1) => "gy",
            Role::Gyr(_) => "gz",
            Role::Temperature => "temp",
            Role::Skip => "_",
        }
    }

    fn of_column(c: Column) -> Self {
        match c {
            Column::Time => Role::Time,
            Column::Ax => Role::Acc(0),
            Column::Ay => Role::Acc(1),
            Column::Az => Role::Acc(2),
            Column::Gx => Role::Gyr(0),
            Column::Gy => Role::Gyr(1),
            Column::Gz => Role::Gyr(2),
            Column::Temperature => Role::Temperature,
            Column::Ignore => Role::Skip,
        }
    }

    /// Whether the reader parses the field.
    fn is_read(self) -> bool {
        matches!(self, Role::Time | Role::Acc(_) | Role::Gyr(_))
    }
}

/// The six roles every layout must have, in `ax..gz` order.
const TRIAD_ROLES: [Role; 6] = [
    Role::Acc(0),
    Role::Acc(1),
    Role::Acc(2),
    Role::Gyr(0),
    Role::Gyr(1),
    Role::Gyr(2),
];

/// How to read a one-file log; every field may be left unset.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TableOptions {
    /// The roles of the fields in line order (`--columns`); `None`: from the header line, or
    /// the default layout.
    pub columns: Option<Vec<Column>>,
    /// The unit of the time column; `None`: the unit its header names, else seconds.
    pub time_unit: Option<TimeUnit>,
    /// The sample rate of a file without a time column, Hz.
    pub rate_hz: Option<f64>,
}

/// Where a [`TableLayout`]'s columns came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayoutSource {
    /// [`TableOptions::columns`].
    Columns,
    /// The header line (its 1-based number).
    Header(usize),
    /// Neither: assumed from the field count of the first sample line.
    Default,
}

/// The layout of a one-file log, as found.
#[derive(Debug, Clone, PartialEq)]
pub struct TableLayout {
    pub separator: Separator,
    /// The role of every field, in line order; a line has exactly this many fields.
    pub roles: Vec<Role>,
    /// The name of every field for messages: the header's, else the role's.
    pub names: Vec<String>,
    pub source: LayoutSource,
    /// The unit of the time column (seconds when there is none).
    pub time_unit: TimeUnit,
    /// The sample rate of a file without a time column.
    pub rate_hz: Option<f64>,
}

impl TableLayout {
    pub fn has_time(&self) -> bool {
        self.roles.contains(&Role::Time)
    }

    /// The roles as a `--columns` spec (`t,ax,ay,az,gx,gy,gz,_`).
    pub fn spec(&self) -> String {
        self.roles
            .iter()
            .map(|r| r.name())
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// Why the columns of a one-file log cannot be told. The [`FormatError::Layout`] that carries
/// it names the file and the line (the header's, or the first sample line's).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutProblem {
    /// Columns the calibration needs are not in the header.
    #[error(
        "no column for {missing} in the header `{header}` (read as {found}); {RECOGNISED}; or \
         name the columns with --columns (`_` skips one)"
    )]
    Missing {
        /// The roles, comma separated (`gx, gy`).
        missing: String,
        /// The header line as written.
        header: String,
        /// What each recognised name was read as (`time=t, ax=acc_x, ...`).
        found: String,
    },
    /// Two columns claim the same role.
    #[error(
        "columns `{first}` and `{second}` of the header `{header}` both read as {role}: name \
         the columns with --columns (`_` skips one)"
    )]
    Ambiguous {
        role: &'static str,
        first: String,
        second: String,
        header: String,
    },
    /// The header and the first sample line do not have the same number of fields.
    #[error(
        "the header `{header}` has {names} {separator}-separated names but the first sample \
         line (line {data_line}) has {fields} fields"
    )]
    HeaderFields {
        header: String,
        names: usize,
        fields: usize,
        data_line: usize,
        separator: Separator,
    },
    /// Without a header or `--columns`, a line with fewer than six fields.
    #[error(
        "{fields} fields and no header line: an IMU line needs 6 (ax,ay,az,gx,gy,gz) or 7 or \
         more (t,ax,ay,az,gx,gy,gz,...); name the columns with --columns"
    )]
    TooFewFields { fields: usize },
    /// No time column and no rate.
    #[error(
        "no time column (columns {columns}): pass --rate HZ, the sample rate (sample i is at \
         i/HZ s)"
    )]
    NoTime { columns: String },
    /// A rate for a file whose time column gives the times.
    #[error(
        "the time column `{column}` gives the samples their times: --rate is only for a file \
         without one (--gyr-dt fixes the gyroscope's integration step instead)"
    )]
    RateWithTime { column: String },
    /// A rate that is not a finite positive number.
    #[error("--rate {rate_hz}: expected a sample rate > 0 Hz")]
    BadRate { rate_hz: f64 },
}

/// What the header names are matched against, for the messages.
const RECOGNISED: &str = "names recognised (any case, quotes and a unit in [] or () ignored): \
     time: t, time, timestamp, stamp, ts, header.stamp, field.header.stamp, %time, __time, \
     with _s/_ms/_us/_ns or not (time_s, t_ms, timestamp_ns); \
     accelerometer: a stem of a, acc, accel, accl, accelerometer, acceleration, \
     linear_acceleration, lin_acc or a_rs_s, then x, y or z after _, ., -, a space or nothing \
     (ax, acc_x, accel.x, field.linear_acceleration.x, a_x); \
     gyroscope: the same after g, gyr, gyro, gyroscope, w, omega, angular_velocity, ang_vel or \
     w_rs_s (gx, gyro_x, angular_velocity.x, w_x, omega_x); temperature: temp, temperature";

const ACC_STEMS: &[&str] = &[
    "a",
    "acc",
    "accel",
    "accl",
    "accelerometer",
    "acceleration",
    "linear_acceleration",
    "lin_acc",
    "a_rs_s",
];
const GYR_STEMS: &[&str] = &[
    "g",
    "gyr",
    "gyro",
    "gyroscope",
    "w",
    "omega",
    "angular_velocity",
    "ang_vel",
    "w_rs_s",
];
const TIME_BASES: &[&str] = &["t", "time", "timestamp", "stamp", "ts"];

/// A header name without quotes, surrounding blanks, a leading `#` and a unit in brackets or
/// parentheses, lower case; and the unit.
fn normalise(raw: &str) -> (String, Option<String>) {
    let mut s = raw.trim();
    for q in ['"', '\''] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            s = s[1..s.len() - 1].trim();
        }
    }
    s = s.trim_start_matches('#').trim();
    let mut unit = None;
    for (open, close) in [('[', ']'), ('(', ')')] {
        if s.ends_with(close) {
            if let Some(p) = s.rfind(open) {
                unit = Some(s[p + 1..s.len() - 1].trim().to_lowercase());
                s = s[..p].trim();
            }
        }
    }
    (s.to_lowercase(), unit)
}

/// The time unit a unit text or a name suffix names.
fn unit_of(text: &str) -> Option<TimeUnit> {
    match text {
        "s" | "sec" | "secs" | "seconds" => Some(TimeUnit::S),
        "ms" | "msec" => Some(TimeUnit::Ms),
        "us" | "µs" | "μs" | "usec" => Some(TimeUnit::Us),
        "ns" | "nsec" => Some(TimeUnit::Ns),
        _ => None,
    }
}

/// What a header name says a column holds: the role, a rank among time columns (0: the
/// sample's stamp, 1: ROS's receipt time `%time`, which loses to a stamp), and the time unit
/// the name implies.
pub fn role_of(raw: &str) -> Option<(Role, u8, Option<TimeUnit>)> {
    let (name, unit) = normalise(raw);
    let named_unit = unit.as_deref().and_then(unit_of);
    // rostopic echo -p writes integer nanoseconds.
    match name.as_str() {
        "%time" => return Some((Role::Time, 1, named_unit.or(Some(TimeUnit::Ns)))),
        "field.header.stamp" | "header.stamp" => {
            return Some((Role::Time, 0, named_unit.or(Some(TimeUnit::Ns))))
        }
        "__time" => return Some((Role::Time, 0, named_unit)),
        "temp" | "temperature" => return Some((Role::Temperature, 0, None)),
        _ => {}
    }
    for base in TIME_BASES {
        if name == *base {
            return Some((Role::Time, 0, named_unit));
        }
        if let Some(suffix) = name
            .strip_prefix(base)
            .and_then(|rest| rest.strip_prefix('_'))
        {
            if let Some(u) = unit_of(suffix) {
                return Some((Role::Time, 0, named_unit.or(Some(u))));
            }
        }
    }
    let axis = match name.as_bytes().last()? {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    let rest = name[..name.len() - 1].trim_end_matches(['_', '.', '-', ' ', '/']);
    // `field.linear_acceleration`, `/imu/angular_velocity`: the last part names the sensor.
    let stem = rest.rsplit(['.', '/']).next().unwrap_or(rest);
    if ACC_STEMS.contains(&stem) {
        Some((Role::Acc(axis), 0, None))
    } else if GYR_STEMS.contains(&stem) {
        Some((Role::Gyr(axis), 0, None))
    } else {
        None
    }
}

/// The roles of a header's names, with the time unit they imply and the unknown names.
struct Resolved {
    roles: Vec<Role>,
    unit: Option<TimeUnit>,
    unknown: Vec<String>,
}

/// Give every header name its role: each of `ax..gz` must be claimed by exactly one name, the
/// time by at most one of the best rank.
fn resolve_names(names: &[String], header: &str) -> Result<Resolved, LayoutProblem> {
    let found: Vec<Option<(Role, u8, Option<TimeUnit>)>> =
        names.iter().map(|n| role_of(n)).collect();
    let mut roles = vec![Role::Skip; names.len()];
    let best_time = found
        .iter()
        .flatten()
        .filter(|(r, _, _)| *r == Role::Time)
        .map(|(_, rank, _)| *rank)
        .min();
    let mut unit = None;
    for (k, f) in found.iter().enumerate() {
        let Some((role, rank, u)) = *f else { continue };
        if role == Role::Time && Some(rank) != best_time {
            continue;
        }
        if role != Role::Temperature {
            if let Some(j) = roles[..k].iter().position(|r| *r == role) {
                return Err(LayoutProblem::Ambiguous {
                    role: role.name(),
                    first: names[j].trim().to_owned(),
                    second: names[k].trim().to_owned(),
                    header: header.to_owned(),
                });
            }
        }
        if role == Role::Time {
            unit = u;
        }
        roles[k] = role;
    }
    let missing: Vec<&str> = TRIAD_ROLES
        .iter()
        .filter(|r| !roles.contains(r))
        .map(|r| r.name())
        .collect();
    if !missing.is_empty() {
        let found = roles
            .iter()
            .zip(names)
            .filter(|(r, _)| **r != Role::Skip)
            .map(|(r, n)| format!("{}=`{}`", r.name(), n.trim()))
            .collect::<Vec<_>>();
        return Err(LayoutProblem::Missing {
            missing: missing.join(", "),
            header: header.to_owned(),
            found: if found.is_empty() {
                "nothing recognised".to_owned()
            } else {
                found.join(", ")
            },
        });
    }
    let unknown = roles
        .iter()
        .zip(names)
        .filter(|(r, _)| **r == Role::Skip)
        .map(|(_, n)| n.trim().to_owned())
        .collect();
    Ok(Resolved {
        roles,
        unit,
        unknown,
    })
}

/// Horizontal whitespace (`\r` counts, so `\r\n` endings need no special case).
#[inline]
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

fn trim(mut s: &[u8]) -> &[u8] {
    while let [first, rest @ ..] = s {
        if !is_blank(*first) {
            break;
        }
        s = rest;
    }
    while let [rest @ .., last] = s {
        if !is_blank(*last) {
            break;
        }
        s = rest;
    }
    s
}

/// The fields of `line` (without its `\n`) as byte ranges of their text, trimmed (and for
/// comma and semicolon fields possibly empty).
struct Fields<'a> {
    line: &'a [u8],
    pos: usize,
    sep: Separator,
    done: bool,
}

impl<'a> Fields<'a> {
    fn new(line: &'a [u8], sep: Separator) -> Self {
        Self {
            line,
            pos: 0,
            sep,
            done: false,
        }
    }
}

impl Iterator for Fields<'_> {
    type Item = (usize, usize);

    fn next(&mut self) -> Option<(usize, usize)> {
        let (line, n) = (self.line, self.line.len());
        match self.sep {
            Separator::Comma | Separator::Semicolon => {
                if self.done {
                    return None;
                }
                let sep = self.sep.byte();
                let end = line[self.pos..]
                    .iter()
                    .position(|&b| b == sep)
                    .map_or(n, |p| self.pos + p);
                let (mut a, mut b) = (self.pos, end);
                while a < b && is_blank(line[a]) {
                    a += 1;
                }
                while b > a && is_blank(line[b - 1]) {
                    b -= 1;
                }
                if end == n {
                    self.done = true;
                } else {
                    self.pos = end + 1;
                }
                Some((a, b))
            }
            Separator::Tab | Separator::Spaces => {
                let is_sep = |b: u8| match self.sep {
                    Separator::Tab => b == b'\t',
                    _ => is_blank(b),
                };
                // Skip separators and blanks to the next field.
                while self.pos < n && (is_sep(line[self.pos]) || is_blank(line[self.pos])) {
                    self.pos += 1;
                }
                if self.pos >= n {
                    return None;
                }
                let a = self.pos;
                while self.pos < n && !is_sep(line[self.pos]) {
                    self.pos += 1;
                }
                let mut b = self.pos;
                while b > a && is_blank(line[b - 1]) {
                    b -= 1;
                }
                Some((a, b))
            }
        }
    }
}

/// A field without the double quotes around it.
fn unquote(f: &[u8]) -> &[u8] {
    match f {
        [b'"', inner @ .., b'"'] => trim(inner),
        _ => f,
    }
}

/// A finite number filling the whole field.
fn parse_number(field: &[u8]) -> Result<f64, &'static str> {
    let f = unquote(field);
    if f.is_empty() {
        return Err("a number");
    }
    match fast_float2::parse::<f64, _>(f) {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err("a finite number"),
        Err(_) => Err("a number"),
    }
}

/// A time field in seconds. Integer nanoseconds (ROS stamps, 19 digits) are split into whole
/// seconds and the rest before either becomes an `f64`, so the seconds are rounded once.
fn parse_time(field: &[u8], unit: TimeUnit) -> Result<f64, &'static str> {
    let f = unquote(field);
    if unit == TimeUnit::Ns && !f.is_empty() && f.len() <= 19 && f.iter().all(u8::is_ascii_digit) {
        let ns = f.iter().fold(0u64, |acc, d| acc * 10 + u64::from(d - b'0'));
        return Ok((ns / 1_000_000_000) as f64 + (ns % 1_000_000_000) as f64 / 1e9);
    }
    parse_number(f).map(|v| unit.to_seconds(v))
}

/// A field's text, backticked for a message (shortened when long).
fn quote_field(f: &[u8]) -> String {
    const MAX: usize = 40;
    if f.is_empty() {
        return "an empty field".to_owned();
    }
    if f.len() > MAX {
        format!("`{}...`", String::from_utf8_lossy(&f[..MAX]))
    } else {
        format!("`{}`", String::from_utf8_lossy(f))
    }
}

/// A field error on a chunk-local line (0-based).
struct LineError {
    line: usize,
    /// 0-based field index.
    column: usize,
    found: String,
    expected: String,
}

/// The values of one sample line and where the triads' fields are in it.
struct LineValues {
    t: f64,
    acc: Vector3<f64>,
    gyr: Vector3<f64>,
    /// Byte ranges of the `ax..gz` fields in the line.
    spans: [(usize, usize); 6],
}

/// What [`parse_line`] needs of the layout, precomputed.
struct LineSpec<'a> {
    layout: &'a TableLayout,
    time_unit: TimeUnit,
}

/// Parse a sample line (without its `\n`; not blank, not a comment). The time is NaN when the
/// layout has none.
fn parse_line(line: &[u8], spec: &LineSpec<'_>) -> Result<LineValues, (usize, String, String)> {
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
fn is_sample_line(line: &[u8]) -> bool {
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

/// What the lines before the first sample line held.
#[derive(Default)]
struct Preamble {
    /// The first line that is neither blank, a comment nor numbers only: 1-based line, text.
    header: Option<(usize, String)>,
    /// The last comment line before the first sample line.
    last_comment: Option<(usize, String)>,
}

/// Whether `line` (the first that is neither blank nor a comment) is a header rather than a
/// sample: with `--columns`, when a field the columns read is not a number (the other fields
/// may be text in a sample too); else when any field is not a number.
fn is_header(line: &[u8], columns: Option<&[Column]>) -> bool {
    let sep = Separator::detect(line);
    let mut fields = Fields::new(line, sep);
    match columns {
        Some(cols) => cols
            .iter()
            .zip(&mut fields)
            .any(|(c, (a, b))| Role::of_column(*c).is_read() && parse_number(&line[a..b]).is_err()),
        None => fields.any(|(a, b)| parse_number(&line[a..b]).is_err()),
    }
}

/// The names of a header split with `sep`.
fn header_names(text: &str, sep: Separator) -> Vec<String> {
    Fields::new(text.as_bytes(), sep)
        .map(|(a, b)| text[a..b].to_owned())
        .collect()
}

/// Decide the layout from the options, the lines before the first sample line and that line.
fn resolve_layout(
    path: &Path,
    opts: &TableOptions,
    pre: &Preamble,
    first: &[u8],
    first_line: usize,
) -> Result<TableLayout, FormatError> {
    let err = |line: usize, problem: LayoutProblem| FormatError::Layout {
        path: path.to_path_buf(),
        line,
        problem,
    };
    let separator = Separator::detect(first);
    let fields = Fields::new(first, separator).count();
    let mut unknown = Vec::new();
    let (roles, names, source, named_unit) = if let Some(cols) = &opts.columns {
        if let Some((line, _)) = &pre.header {
            tracing::info!(
                "{}: the header on line {line} is not read: --columns names the columns",
                path.display()
            );
        }
        let roles: Vec<Role> = cols.iter().map(|c| Role::of_column(*c)).collect();
        let names = roles.iter().map(|r| r.name().to_owned()).collect();
        (roles, names, LayoutSource::Columns, None)
    } else if let Some((line, text)) = &pre.header {
        let names = header_names(text, separator);
        if names.len() != fields {
            return Err(err(
                *line,
                LayoutProblem::HeaderFields {
                    header: text.clone(),
                    names: names.len(),
                    fields,
                    data_line: first_line,
                    separator,
                },
            ));
        }
        let r = resolve_names(&names, text).map_err(|p| err(*line, p))?;
        unknown = r.unknown;
        (r.roles, names, LayoutSource::Header(*line), r.unit)
    } else if let Some(r) = pre.last_comment.as_ref().and_then(|(line, text)| {
        // A comment is the header only when its names give every column.
        let text = text.trim_start_matches('#').trim_start();
        let names = header_names(text, separator);
        let r = (names.len() == fields)
            .then(|| resolve_names(&names, text).ok())
            .flatten()?;
        Some((*line, names, r))
    }) {
        let (line, names, r) = r;
        unknown = r.unknown;
        (r.roles, names, LayoutSource::Header(line), r.unit)
    } else {
        let roles: Vec<Role> = match fields {
            6 => TRIAD_ROLES.to_vec(),
            n if n >= 7 => std::iter::once(Role::Time)
                .chain(TRIAD_ROLES)
                .chain(std::iter::repeat_n(Role::Skip, n - 7))
                .collect(),
            n => return Err(err(first_line, LayoutProblem::TooFewFields { fields: n })),
        };
        let names = roles.iter().map(|r| r.name().to_owned()).collect();
        tracing::info!(
            "{}: no header line and no --columns: {fields} {separator}-separated numbers on \
             line {first_line}, assumed {}",
            path.display(),
            if fields == 6 {
                "ax,ay,az,gx,gy,gz (no time column)".to_owned()
            } else if fields == 7 {
                "t,ax,ay,az,gx,gy,gz".to_owned()
            } else {
                format!("t,ax,ay,az,gx,gy,gz and the other {} skipped", fields - 7)
            }
        );
        (roles, names, LayoutSource::Default, None)
    };
    let line = match source {
        LayoutSource::Header(l) => l,
        _ => first_line,
    };
    let time_at = roles.iter().position(|r| *r == Role::Time);
    match (time_at, opts.rate_hz) {
        (Some(k), Some(_)) => {
            return Err(err(
                line,
                LayoutProblem::RateWithTime {
                    column: names[k].trim().to_owned(),
                },
            ))
        }
        (None, None) => {
            return Err(err(
                line,
                LayoutProblem::NoTime {
                    columns: roles.iter().map(|r| r.name()).collect::<Vec<_>>().join(","),
                },
            ))
        }
        (None, Some(r)) if !(r.is_finite() && r > 0.0) => {
            return Err(err(line, LayoutProblem::BadRate { rate_hz: r }))
        }
        (None, Some(_)) if opts.time_unit.is_some() => tracing::warn!(
            "{}: no time column: --time-unit is not used (the times come from --rate)",
            path.display()
        ),
        _ => {}
    }
    let time_unit = match (opts.time_unit, named_unit) {
        (Some(given), Some(named)) if given != named => {
            tracing::warn!(
                "{}: the time column's header says {named}, --time-unit says {given}: read as \
                 {given}",
                path.display()
            );
            given
        }
        (Some(given), _) => given,
        (None, named) => named.unwrap_or(TimeUnit::S),
    };
    unknown.retain(|n| !n.is_empty());
    if !unknown.is_empty() {
        let listed: Vec<String> = unknown.iter().map(|n| format!("`{n}`")).collect();
        tracing::warn!(
            "{}:{line}: {} columns not recognised, skipped (apply passes them through): {}",
            path.display(),
            unknown.len(),
            listed.join(", ")
        );
    }
    let layout = TableLayout {
        separator,
        roles,
        names,
        source,
        time_unit,
        rate_hz: if time_at.is_some() {
            None
        } else {
            opts.rate_hz
        },
    };
    tracing::info!(
        "{}: {} separated columns {} ({}), {}",
        path.display(),
        layout.separator,
        layout.spec(),
        match source {
            LayoutSource::Columns => "from --columns".to_owned(),
            LayoutSource::Header(l) => format!("from the header on line {l}"),
            LayoutSource::Default => "assumed".to_owned(),
        },
        match layout.rate_hz {
            Some(r) => format!("no time column: sample i at i/{r} s"),
            None => format!("time in {}", layout.time_unit),
        }
    );
    Ok(layout)
}

/// Read `path` block by block: find the layout from the lines before the first sample line,
/// then hand `on_block(layout, preamble, lines, lines_before)` the text from that line on, one
/// block at a time (`preamble`: the lines before it, with the first block of samples, when
/// `keep_preamble`; else empty). Errors: [`FormatError::Empty`] without a sample line.
fn drive(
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
/// [`read_recording`](super::read_recording) does for two files: the same repeated-line,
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
/// [`for_each_sample`](super::for_each_sample) does for one triad file; a decreasing time is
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

/// Write a recording as a one-file log: a header line, then one comma-separated line a
/// sample, `t,ax,ay,az,gx,gy,gz` (without `t` when `with_time` is false), the time with 6
/// decimals and the values spelled as the dumper files spell them (read back bit for bit).
///
/// Errors: [`FormatError::Write`] when `w` fails, or a NaN or infinite value (nothing written).
pub fn write_imu_table<W: Write>(
    mut w: W,
    rec: &Recording,
    with_time: bool,
) -> Result<(), FormatError> {
    let werr = |source| FormatError::Write {
        what: "the one-file log",
        source,
    };
    let bad = (0..rec.len()).find(|&i| {
        !rec.t_s[i].is_finite()
            || !rec.acc_raw[i]
                .iter()
                .chain(rec.gyr_raw[i].iter())
                .all(|v| v.is_finite())
    });
    if let Some(i) = bad {
        return Err(werr(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "sample {i} (t = {} s) has a NaN or infinite value",
                rec.t_s[i]
            ),
        )));
    }
    let mut buf = Vec::with_capacity(1 << 20);
    buf.extend_from_slice(if with_time {
        b"t,ax,ay,az,gx,gy,gz\n"
    } else {
        b"ax,ay,az,gx,gy,gz\n"
    });
    for i in 0..rec.len() {
        if with_time {
            push_timestamp(&mut buf, rec.t_s[i]);
            buf.push(b',');
        }
        for (k, v) in rec.acc_raw[i]
            .iter()
            .chain(rec.gyr_raw[i].iter())
            .enumerate()
        {
            if k > 0 {
                buf.push(b',');
            }
            push_value(&mut buf, *v);
        }
        buf.push(b'\n');
        if buf.len() >= 1 << 20 {
            w.write_all(&buf).map_err(werr)?;
            buf.clear();
        }
    }
    w.write_all(&buf).map_err(werr)
}

/// What [`rewrite_imu_file`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Rewritten {
    /// The new text.
    pub bytes: Vec<u8>,
    /// Sample lines rewritten.
    pub samples: usize,
    pub layout: TableLayout,
}

/// A one-file log with the triads of every sample line replaced by `f(acc, gyr)`, streaming
/// through the file: every other byte (the header, comments, blank lines, the time, the other
/// columns, the separators and line ends) is passed through as it is. The new values are
/// spelled as the dumper files spell them. Every sample line is rewritten, repeated lines and
/// duplicate stamps included: this applies values, it does not judge the timing.
///
/// Errors: as [`read_imu_file`]'s.
pub fn rewrite_imu_file(
    path: &Path,
    opts: &TableOptions,
    mut f: impl FnMut(&Vector3<f64>, &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>),
) -> Result<Rewritten, FormatError> {
    let mut out = Vec::new();
    let mut samples = 0;
    let layout = drive(
        path,
        opts,
        BLOCK_BYTES,
        true,
        |layout, pre, text, before| {
            out.extend_from_slice(pre);
            let spec = LineSpec {
                layout,
                time_unit: layout.time_unit,
            };
            let mut pos = 0;
            let mut line_no = before;
            while pos < text.len() {
                let end = text[pos..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(text.len(), |p| pos + p);
                let line = &text[pos..end];
                line_no += 1;
                if is_sample_line(line) {
                    let v = parse_line(line, &spec).map_err(|(column, found, expected)| {
                        FormatError::Column {
                            path: path.to_path_buf(),
                            line: line_no,
                            column: column + 1,
                            name: layout
                                .names
                                .get(column)
                                .cloned()
                                .unwrap_or_else(|| "extra".to_owned()),
                            found,
                            expected,
                        }
                    })?;
                    let (a, g) = f(&v.acc, &v.gyr);
                    let new = [a.x, a.y, a.z, g.x, g.y, g.z];
                    // The fields in line order, each replaced by its new value.
                    let mut order: Vec<usize> = (0..6).collect();
                    order.sort_by_key(|&k| v.spans[k].0);
                    let mut at = 0;
                    for k in order {
                        let (s, e) = v.spans[k];
                        out.extend_from_slice(&line[at..s]);
                        push_value(&mut out, new[k]);
                        at = e;
                    }
                    out.extend_from_slice(&line[at..]);
                    samples += 1;
                } else {
                    out.extend_from_slice(line);
                }
                if end < text.len() {
                    out.push(b'\n');
                }
                pos = end + 1;
            }
            Ok(())
        },
    )?;
    Ok(Rewritten {
        bytes: out,
        samples,
        layout,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::dumper::{parse_triad, read_recording, write_recording_files};
    use proptest::prelude::*;
    use std::path::PathBuf;

    /// `text` written to `name` in a fresh folder (kept alive by the returned guard).
    fn file(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    fn read(text: &str, opts: &TableOptions) -> Result<ImuFile, FormatError> {
        let (_d, p) = file("imu.csv", text);
        read_imu_file(&p, opts)
    }

    /// The error reading `text` gives, with the file named `imu.csv` (no folder).
    fn err(text: &str, opts: &TableOptions) -> String {
        let (d, p) = file("imu.csv", text);
        match read_imu_file(&p, opts) {
            Ok(f) => panic!("expected an error, read {} samples", f.acc.len()),
            Err(e) => e
                .to_string()
                .replace(&format!("{}/", d.path().display()), ""),
        }
    }

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn no_opts() -> TableOptions {
        TableOptions::default()
    }

    #[test]
    fn header_names_of_every_style_are_recognised() {
        let cases: &[(&str, Option<Role>)] = &[
            ("t", Some(Role::Time)),
            ("Timestamp", Some(Role::Time)),
            ("\"time [s]\"", Some(Role::Time)),
            ("time_ns", Some(Role::Time)),
            ("%time", Some(Role::Time)),
            ("field.header.stamp", Some(Role::Time)),
            ("ax", Some(Role::Acc(0))),
            ("acc_y", Some(Role::Acc(1))),
            ("ACCEL_Z", Some(Role::Acc(2))),
            ("accX", Some(Role::Acc(0))),
            ("acc.y", Some(Role::Acc(1))),
            ("a_z", Some(Role::Acc(2))),
            ("acc_x(g)", Some(Role::Acc(0))),
            ("ax [m/s^2]", Some(Role::Acc(0))),
            ("Acceleration x (m/s^2)", Some(Role::Acc(0))),
            ("linear_acceleration.y", Some(Role::Acc(1))),
            ("field.linear_acceleration.z", Some(Role::Acc(2))),
            ("/imu/linear_acceleration/x", Some(Role::Acc(0))),
            ("a_RS_S_x [m s^-2]", Some(Role::Acc(0))),
            ("gx", Some(Role::Gyr(0))),
            ("gyro_y", Some(Role::Gyr(1))),
            ("gyr_z", Some(Role::Gyr(2))),
            ("gyrx", Some(Role::Gyr(0))),
            ("angular_velocity.y", Some(Role::Gyr(1))),
            ("field.angular_velocity.z", Some(Role::Gyr(2))),
            ("w_x", Some(Role::Gyr(0))),
            ("wy", Some(Role::Gyr(1))),
            ("omega_z", Some(Role::Gyr(2))),
            ("w_RS_S_x [rad s^-1]", Some(Role::Gyr(0))),
            ("temp", Some(Role::Temperature)),
            ("mx", None),
            ("field.orientation.x", None),
            ("field.header.frame_id", None),
            ("field.angular_velocity_covariance0", None),
            ("x", None),
            ("", None),
        ];
        for (name, want) in cases {
            assert_eq!(role_of(name).map(|r| r.0), *want, "{name:?}");
        }
        assert_eq!(role_of("time [ms]").and_then(|r| r.2), Some(TimeUnit::Ms));
        assert_eq!(
            role_of("timestamp_us").and_then(|r| r.2),
            Some(TimeUnit::Us)
        );
        assert_eq!(
            role_of("%time").map(|r| (r.1, r.2)),
            Some((1, Some(TimeUnit::Ns)))
        );
        assert_eq!(role_of("t").and_then(|r| r.2), None);
    }

    #[test]
    fn a_plain_csv_header_is_read() {
        let f = read(
            "timestamp,ax,ay,az,gx,gy,gz\n0.01,1,2,3,4,5,6\n0.02,1.5,-2,3e1,4,5,6.25\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.separator, Separator::Comma);
        assert_eq!(f.layout.source, LayoutSource::Header(1));
        assert_eq!(f.acc.t_s, vec![0.01, 0.02]);
        assert_eq!(f.gyr.t_s, f.acc.t_s);
        assert_eq!(f.acc.xyz, vec![v(1.0, 2.0, 3.0), v(1.5, -2.0, 30.0)]);
        assert_eq!(f.gyr.xyz, vec![v(4.0, 5.0, 6.0), v(4.0, 5.0, 6.25)]);
        assert_eq!((f.acc.line_of(0), f.acc.line_of(1)), (2, 3));
        assert_eq!(f.acc.path, f.gyr.path);
    }

    /// `rostopic echo -p /imu > imu.csv`: `%time` (receipt) and the stamp, both nanoseconds,
    /// a text frame id, orientation and covariances, the gyroscope before the accelerometer.
    #[test]
    fn rostopic_csv_takes_the_header_stamp_in_nanoseconds() {
        let cov = |p: &str| {
            (0..9)
                .map(|i| format!(",field.{p}_covariance{i}"))
                .collect::<String>()
        };
        let header = format!(
            "%time,field.header.seq,field.header.stamp,field.header.frame_id,\
             field.orientation.x,field.orientation.y,field.orientation.z,field.orientation.w{}\
             ,field.angular_velocity.x,field.angular_velocity.y,field.angular_velocity.z{}\
             ,field.linear_acceleration.x,field.linear_acceleration.y,field.linear_acceleration.z{}",
            cov("orientation"),
            cov("angular_velocity"),
            cov("linear_acceleration")
        );
        let zeros = ",0".repeat(9);
        let line = |recv: u64, seq: u32, stamp: u64, w: [f64; 3], a: [f64; 3]| {
            format!(
                "{recv},{seq},{stamp},imu_link,0,0,0,1{zeros},{},{},{}{zeros},{},{},{}{zeros}\n",
                w[0], w[1], w[2], a[0], a[1], a[2]
            )
        };
        let text = format!(
            "{header}\n{}{}",
            line(
                1_700_000_000_123_456_789,
                1,
                1_700_000_000_100_000_001,
                [0.1, 0.2, 0.3],
                [9.8, 0.1, -0.2]
            ),
            line(
                1_700_000_000_128_456_789,
                2,
                1_700_000_000_105_000_001,
                [0.4, 0.5, 0.6],
                [9.7, 0.2, -0.3]
            )
        );
        let f = read(&text, &no_opts()).unwrap();
        assert_eq!(f.layout.time_unit, TimeUnit::Ns);
        assert_eq!(f.layout.names[2], "field.header.stamp");
        assert_eq!(f.layout.roles[2], Role::Time);
        assert_eq!(
            f.layout.roles[0],
            Role::Skip,
            "receipt time loses to the stamp"
        );
        assert_eq!(f.gyr.xyz[1], v(0.4, 0.5, 0.6));
        assert_eq!(f.acc.xyz[0], v(9.8, 0.1, -0.2));
        // Integer nanoseconds are split exactly: 1 ns after the 100 ms.
        assert_eq!(f.acc.t_s[0], 1_700_000_000.0 + 100_000_001.0 / 1e9);
        assert!((f.acc.t_s[1] - f.acc.t_s[0] - 0.005).abs() < 1e-6);
    }

    #[test]
    fn a_semicolon_header_with_units_is_read() {
        let f = read(
            "time [s]; acc_x [m/s^2]; acc_y [m/s^2]; acc_z [m/s^2]; gyr_x [rad/s]; gyr_y [rad/s]; gyr_z [rad/s]\n\
             0.000; 0.1; 0.2; 9.8; 0.01; 0.02; 0.03\r\n\
             0.005; 0.1; 0.2; 9.7; 0.01; 0.02; 0.04\r\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.separator, Separator::Semicolon);
        assert_eq!(f.layout.time_unit, TimeUnit::S);
        assert_eq!(f.acc.t_s, vec![0.0, 0.005]);
        assert_eq!(f.gyr.xyz[1], v(0.01, 0.02, 0.04));
    }

    #[test]
    fn tab_separated_with_extra_columns_skips_them() {
        let f = read(
            "time_ms\ttemp\tax\tay\taz\tmx\tmy\tmz\tgx\tgy\tgz\n\
             10\t25.5\t1\t2\t3\t-40\t12\t300\t4\t5\t6\n\
             15\t25.6\t1\t2\t4\tn/a\t12\t300\t4\t5\t7\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.separator, Separator::Tab);
        assert_eq!(f.layout.time_unit, TimeUnit::Ms, "the name says ms");
        assert_eq!(f.layout.spec(), "t,temp,ax,ay,az,_,_,_,gx,gy,gz");
        assert_eq!(f.acc.t_s, vec![0.01, 0.015]);
        assert_eq!(f.gyr.xyz[1], v(4.0, 5.0, 7.0));
    }

    #[test]
    fn euroc_comment_header_names_the_columns() {
        let f = read(
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],\
             a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n\
             1403636579758555392,-0.099,0.142,0.025,8.13,-0.374,-2.44\n\
             1403636579763555584,-0.099,0.139,0.024,8.03,-0.383,-2.44\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.source, LayoutSource::Header(1));
        assert_eq!(f.layout.time_unit, TimeUnit::Ns);
        assert_eq!(f.gyr.xyz[0], v(-0.099, 0.142, 0.025));
        assert_eq!(f.acc.xyz[1], v(8.03, -0.383, -2.44));
        // Seconds since 1970 in an f64 keep 0.24 us.
        assert!((f.acc.t_s[1] - f.acc.t_s[0] - 0.005_000_192).abs() < 3e-7);
    }

    #[test]
    fn without_header_seven_fields_have_a_time_and_six_do_not() {
        let f = read("0.0 1 2 3 4 5 6 99\n0.01 1 2 3 4 5 6 98\n", &no_opts()).unwrap();
        assert_eq!(f.layout.source, LayoutSource::Default);
        assert_eq!(f.layout.separator, Separator::Spaces);
        assert_eq!(f.layout.spec(), "t,ax,ay,az,gx,gy,gz,_");
        assert_eq!(f.acc.t_s, vec![0.0, 0.01]);

        let six = "1,2,3,4,5,6\n1,2,3,4,5,7\n1,2,3,4,5,8\n";
        let e = err(six, &no_opts());
        assert!(
            e.starts_with("imu.csv:1: no time column (columns ax,ay,az,gx,gy,gz): pass --rate"),
            "{e}"
        );
        let rate = TableOptions {
            rate_hz: Some(200.0),
            ..no_opts()
        };
        let f = read(six, &rate).unwrap();
        assert_eq!(f.acc.t_s, vec![0.0, 1.0 / 200.0, 2.0 / 200.0]);
        assert_eq!(f.gyr.xyz[2], v(4.0, 5.0, 8.0));

        let e = err("0.0 1 2 3 4 5 6\n", &rate);
        assert!(
            e.contains("the time column `t` gives the samples their times: --rate is only"),
            "{e}"
        );
        let e = err("1 2 3 4 5\n", &no_opts());
        assert!(
            e.starts_with("imu.csv:1: 5 fields and no header line"),
            "{e}"
        );
    }

    #[test]
    fn columns_option_wins_over_the_header() {
        let opts = TableOptions {
            columns: Some(vec![
                Column::Gx,
                Column::Gy,
                Column::Gz,
                Column::Ax,
                Column::Ay,
                Column::Az,
                Column::Ignore,
                Column::Time,
            ]),
            time_unit: Some(TimeUnit::Us),
            rate_hz: None,
        };
        let f = read("a,b,c,d,e,f,g,h\n4,5,6,1,2,3,text,1500\n", &opts).unwrap();
        assert_eq!(f.layout.source, LayoutSource::Columns);
        assert_eq!(f.acc.xyz[0], v(1.0, 2.0, 3.0));
        assert_eq!(f.gyr.xyz[0], v(4.0, 5.0, 6.0));
        assert_eq!(f.acc.t_s[0], 0.0015);
        // Without a header, a first sample line with text in a skipped column is a sample.
        let f = read(
            "4,5,6,1,2,3,imu_link,1500\n4,5,6,1,2,4,imu_link,1600\n",
            &opts,
        )
        .unwrap();
        assert_eq!(f.acc.t_s, vec![0.0015, 0.0016]);
        assert_eq!(f.acc.line_of(0), 1);
    }

    #[test]
    fn a_missing_or_doubled_column_names_file_line_and_column() {
        let e = err(
            "# logger v2\ntime,ax,ay,az,gx,gy\n0,1,2,3,4,5\n",
            &no_opts(),
        );
        assert!(
            e.starts_with("imu.csv:2: no column for gz in the header `time,ax,ay,az,gx,gy`"),
            "{e}"
        );
        assert!(e.contains("read as t=`time`, ax=`ax`"), "{e}");
        assert!(
            e.contains("names recognised") && e.contains("gyro_x"),
            "{e}"
        );
        assert!(e.contains("--columns"), "{e}");

        let e = err("t,ax,ay,az,acc_x,gx,gy,gz\n0,1,2,3,4,5,6,7\n", &no_opts());
        assert!(
            e.starts_with("imu.csv:1: columns `ax` and `acc_x` of the header `t,ax,ay,az,acc_x,gx,gy,gz` both read as ax"),
            "{e}"
        );
        let e = err("t,time,ax,ay,az,gx,gy,gz\n0,0,1,2,3,4,5,6\n", &no_opts());
        assert!(e.contains("columns `t` and `time`"), "{e}");

        let e = err("t,ax,ay,az,gx,gy,gz\n0,1,2,3,4,5\n", &no_opts());
        assert!(e.starts_with("imu.csv:1: the header `t,ax,ay,az,gx,gy,gz` has 7 comma-separated names but the first sample line (line 2) has 6 fields"), "{e}");
    }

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

    #[test]
    fn separators_blank_and_comment_lines() {
        let want_acc = vec![v(1.0, 2.0, 3.0), v(1.0, 2.0, 4.0)];
        for text in [
            "t, ax, ay, az, gx, gy, gz\n0.5, 1, 2, 3, 4, 5, 6\n0.6,1,2,4,4,5,6",
            "t;ax;ay;az;gx;gy;gz\n0.5;1;2;3;4;5;6\n0.6;1;2;4;4;5;6\n",
            "t\tax\tay\taz\tgx\tgy\tgz\n0.5\t1\t2\t3\t4\t5\t6\n0.6\t\t1\t2\t4\t4\t5\t6\n",
            "  t   ax ay  az gx gy gz\n  0.5   1  2  3  4  5  6\n0.6 1 2 4 4 5 6   \n",
            "\u{feff}\"t\",\"ax\",\"ay\",\"az\",\"gx\",\"gy\",\"gz\"\r\n\"0.5\",\"1\",\"2\",\"3\",\"4\",\"5\",\"6\"\r\n0.6,1,2,4,4,5,6\r\n",
        ] {
            let f = read(text, &no_opts()).unwrap_or_else(|e| panic!("{text:?}: {e}"));
            assert_eq!(f.acc.t_s, vec![0.5, 0.6], "{text:?}");
            assert_eq!(f.acc.xyz, want_acc, "{text:?}");
        }
        let f = read(
            "# exported by logger 1.2\n\nt,ax,ay,az,gx,gy,gz\n# still\n0,1,2,3,4,5,6\n\n  \n#moved\n1,1,2,3,4,5,6\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.source, LayoutSource::Header(3));
        assert_eq!((f.acc.line_of(0), f.acc.line_of(1)), (5, 9));
        assert!(matches!(
            read("# only comments\n\nt,ax,ay,az,gx,gy,gz\n", &no_opts()),
            Err(FormatError::Empty { .. })
        ));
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

    /// `apply`'s rewrite: the triads replaced in place, every other byte kept.
    #[test]
    fn rewrite_replaces_the_triads_and_keeps_everything_else() {
        let text = "# log\ntime;temp;gx;gy;gz;ax;ay;az;label\n\
                    0.000; 25.5;1;2;3;10;20;30;still\r\n\n\
                    0.005; 25.5;1;2;3;10;20;31;\"moving\"\r\n";
        let (_d, p) = file("imu.csv", text);
        let r = rewrite_imu_file(&p, &no_opts(), |a, g| (a * 0.5, g * 2.0)).unwrap();
        assert_eq!(r.samples, 2);
        assert_eq!(
            String::from_utf8(r.bytes).unwrap(),
            "# log\ntime;temp;gx;gy;gz;ax;ay;az;label\n\
             0.000; 25.5;2e0;4e0;6e0;5e0;1e1;1.5e1;still\r\n\n\
             0.005; 25.5;2e0;4e0;6e0;5e0;1e1;1.55e1;\"moving\"\r\n"
        );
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
