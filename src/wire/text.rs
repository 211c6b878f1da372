//! ASCII lines of numbers, as Arduino/ESP32 sketches print them.
//!
//! A line is numbers separated by any mix of commas, semicolons, spaces and tabs (repeats
//! allowed, so `1, 2,,3` is three fields), ended by `\n` or `\r\n`. Which number is which comes
//! from a column spec such as `t,ax,ay,az,gx,gy,gz` ([`TextConfig::parse`]).
//!
//! # Invariants
//!
//! - A line becomes a sample only if it has exactly one field per column and every field that is
//!   not an ignored (`_`) column is a finite number with nothing glued to it (`12abc` is not a
//!   number). Anything else (banners like `MPU9250 ready`, header lines like `ax,ay,az`, torn
//!   lines) is skipped and counted in [`DecodeStats::skipped_lines`]; blank lines are skipped
//!   without being counted, since sketches print them harmlessly.
//! - A line holds at most [`MAX_LINE_BYTES`] bytes before its `\n` (a `\r` counts). A longer
//!   line is dropped up to the next `\n` and counted once in [`DecodeStats::overlong_lines`], so
//!   a device that never sends a newline costs bounded memory and the decoder recovers at the
//!   first newline.
//! - The decoder buffers only a line that started in an earlier `feed` (at most
//!   [`MAX_LINE_BYTES`] bytes); complete lines inside one `feed` are parsed in place, and numbers
//!   are parsed without allocating.
//! - A line without its `\n` is held until the newline arrives, so output is the same however
//!   the stream is split; the last line of a stream that never ends in `\n` is never emitted.

use std::fmt;
use std::io::Write as _;
use std::str::FromStr;

use super::decode::{DecodeStats, Decoder, WireSample};

/// The most bytes a line may hold before its `\n` (a trailing `\r` counts).
///
/// Realistic lines are well under 100 bytes; 256 leaves room for long float formats while
/// keeping the buffer for a line torn across reads small.
pub const MAX_LINE_BYTES: usize = 256;

/// The most columns a line within [`MAX_LINE_BYTES`] can carry: one-byte fields, one separator
/// between each. A spec with more could never match a line.
const MAX_COLUMNS: usize = MAX_LINE_BYTES.div_ceil(2);

/// A wire format option that cannot work, with what to write instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireConfigError {
    /// The column spec has no names at all.
    #[error("empty column spec: name the columns in order, e.g. `t,ax,ay,az,gx,gy,gz`")]
    EmptyColumns,
    /// Two commas in a row, or a leading/trailing comma.
    #[error(
        "empty column name at position {position} in `{spec}`: \
         use `_` for a column to ignore"
    )]
    EmptyColumnName {
        /// 1-based position of the empty name.
        position: usize,
        /// The spec as given.
        spec: String,
    },
    /// A name that is not a column.
    #[error(
        "unknown column `{name}` at position {position} in `{spec}`: \
         expected t, ax, ay, az, gx, gy, gz, temp or _"
    )]
    UnknownColumn {
        /// The name as given.
        name: String,
        /// 1-based position of the name.
        position: usize,
        /// The spec as given.
        spec: String,
    },
    /// A column other than `_` named twice.
    #[error("column `{name}` appears more than once in `{spec}`: each column may appear once")]
    DuplicateColumn {
        /// The repeated column.
        name: &'static str,
        /// The spec as given.
        spec: String,
    },
    /// Some of ax..gz are missing.
    #[error(
        "column spec `{spec}` lacks {missing}: ax, ay, az, gx, gy and gz must each appear once"
    )]
    MissingColumns {
        /// The missing names, comma separated.
        missing: String,
        /// The spec as given.
        spec: String,
    },
    /// More columns than a line within the length bound can hold.
    #[error(
        "column spec `{spec}` has {count} columns, more than the {max} that fit in a \
         {line_bytes}-byte line"
    )]
    TooManyColumns {
        /// Columns in the spec.
        count: usize,
        /// The most a line can carry.
        max: usize,
        /// The line length bound.
        line_bytes: usize,
        /// The spec as given.
        spec: String,
    },
    /// A time unit other than s, ms, us or ns.
    #[error("unknown time unit `{0}`: expected s, ms, us or ns")]
    UnknownTimeUnit(String),
}

/// The unit of the `t` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds (Arduino `millis()`).
    Ms,
    /// Microseconds (Arduino `micros()`).
    Us,
    /// Nanoseconds (ROS stamps, `rostopic echo -p`).
    Ns,
}

impl TimeUnit {
    /// `value` in this unit, in seconds.
    ///
    /// Divides rather than multiplying by 1e-3, so whole milliseconds give the closest `f64` to
    /// the true number of seconds.
    pub fn to_seconds(self, value: f64) -> f64 {
        match self {
            TimeUnit::S => value,
            TimeUnit::Ms => value / 1e3,
            TimeUnit::Us => value / 1e6,
            TimeUnit::Ns => value / 1e9,
        }
    }

    /// `seconds` in this unit (the inverse of [`TimeUnit::to_seconds`], up to rounding).
    pub fn from_seconds(self, seconds: f64) -> f64 {
        match self {
            TimeUnit::S => seconds,
            TimeUnit::Ms => seconds * 1e3,
            TimeUnit::Us => seconds * 1e6,
            TimeUnit::Ns => seconds * 1e9,
        }
    }
}

impl FromStr for TimeUnit {
    type Err = WireConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "s" => Ok(TimeUnit::S),
            "ms" => Ok(TimeUnit::Ms),
            "us" => Ok(TimeUnit::Us),
            "ns" => Ok(TimeUnit::Ns),
            other => Err(WireConfigError::UnknownTimeUnit(other.to_owned())),
        }
    }
}

impl fmt::Display for TimeUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        })
    }
}

/// What one field of a line holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Device time, in the config's [`TimeUnit`] (`t`).
    Time,
    /// Accelerometer x (`ax`).
    Ax,
    /// Accelerometer y (`ay`).
    Ay,
    /// Accelerometer z (`az`).
    Az,
    /// Gyroscope x (`gx`).
    Gx,
    /// Gyroscope y (`gy`).
    Gy,
    /// Gyroscope z (`gz`).
    Gz,
    /// Temperature in degrees Celsius (`temp`).
    Temperature,
    /// A field to ignore, whatever it holds (`_`); it need not be a number.
    Ignore,
}

impl Column {
    /// The six columns every spec must name exactly once.
    const REQUIRED: [Column; 6] = [
        Column::Ax,
        Column::Ay,
        Column::Az,
        Column::Gx,
        Column::Gy,
        Column::Gz,
    ];

    /// The spec name of this column.
    pub fn name(self) -> &'static str {
        match self {
            Column::Time => "t",
            Column::Ax => "ax",
            Column::Ay => "ay",
            Column::Az => "az",
            Column::Gx => "gx",
            Column::Gy => "gy",
            Column::Gz => "gz",
            Column::Temperature => "temp",
            Column::Ignore => "_",
        }
    }

    fn from_name(name: &str) -> Option<Column> {
        [
            Column::Time,
            Column::Ax,
            Column::Ay,
            Column::Az,
            Column::Gx,
            Column::Gy,
            Column::Gz,
            Column::Temperature,
            Column::Ignore,
        ]
        .into_iter()
        .find(|c| c.name().eq_ignore_ascii_case(name))
    }
}

/// A validated column layout for [`TextDecoder`]: each of ax..gz exactly once, `t` and `temp`
/// at most once, any number of `_`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextConfig {
    /// Field roles in line order.
    columns: Vec<Column>,
    /// Unit of the `t` column (unused without one).
    time_unit: TimeUnit,
}

impl TextConfig {
    /// Parse a comma-separated column spec such as `t,ax,ay,az,gx,gy,gz` or
    /// `ax,ay,az,gx,gy,gz,_`. Names are case-insensitive; spaces around them are ignored.
    pub fn parse(columns: &str, time_unit: TimeUnit) -> Result<TextConfig, WireConfigError> {
        if columns.trim().is_empty() {
            return Err(WireConfigError::EmptyColumns);
        }
        let mut parsed: Vec<Column> = Vec::new();
        for (i, raw) in columns.split(',').enumerate() {
            let name = raw.trim();
            if name.is_empty() {
                return Err(WireConfigError::EmptyColumnName {
                    position: i + 1,
                    spec: columns.to_owned(),
                });
            }
            let column = Column::from_name(name).ok_or_else(|| WireConfigError::UnknownColumn {
                name: name.to_owned(),
                position: i + 1,
                spec: columns.to_owned(),
            })?;
            if column != Column::Ignore && parsed.contains(&column) {
                return Err(WireConfigError::DuplicateColumn {
                    name: column.name(),
                    spec: columns.to_owned(),
                });
            }
            parsed.push(column);
        }
        let missing: Vec<&str> = Column::REQUIRED
            .iter()
            .filter(|c| !parsed.contains(c))
            .map(|c| c.name())
            .collect();
        if !missing.is_empty() {
            return Err(WireConfigError::MissingColumns {
                missing: missing.join(", "),
                spec: columns.to_owned(),
            });
        }
        if parsed.len() > MAX_COLUMNS {
            return Err(WireConfigError::TooManyColumns {
                count: parsed.len(),
                max: MAX_COLUMNS,
                line_bytes: MAX_LINE_BYTES,
                spec: columns.to_owned(),
            });
        }
        Ok(TextConfig {
            columns: parsed,
            time_unit,
        })
    }

    /// Field roles in line order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Unit of the `t` column.
    pub fn time_unit(&self) -> TimeUnit {
        self.time_unit
    }

    /// Whether lines carry a device timestamp.
    pub fn has_time(&self) -> bool {
        self.columns.contains(&Column::Time)
    }
}

/// The spec string, which [`TextConfig::parse`] reads back to the same columns.
impl fmt::Display for TextConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            f.write_str(c.name())?;
        }
        Ok(())
    }
}

/// Decoder for ASCII lines; see the module docs for what it accepts.
#[derive(Debug, Clone)]
pub struct TextDecoder {
    /// Column layout.
    config: TextConfig,
    /// The start of a line that began in an earlier `feed` and has no `\n` yet; never longer
    /// than [`MAX_LINE_BYTES`]. Empty while lines arrive whole, which is the fast path.
    partial: Vec<u8>,
    /// Set while dropping the rest of an overlong line: everything up to the next `\n` goes.
    discarding: bool,
    /// Counters.
    stats: DecodeStats,
}

impl TextDecoder {
    /// A decoder for lines laid out as `config` says.
    pub fn new(config: TextConfig) -> TextDecoder {
        TextDecoder {
            config,
            partial: Vec::with_capacity(MAX_LINE_BYTES),
            discarding: false,
            stats: DecodeStats::default(),
        }
    }

    /// The column layout.
    pub fn config(&self) -> &TextConfig {
        &self.config
    }
}

impl Decoder for TextDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<WireSample>) {
        self.stats.bytes += bytes.len() as u64;
        let mut rest = bytes;
        while !rest.is_empty() {
            let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
                // No newline: the line continues in a later feed. Keep it if it can still be
                // valid; otherwise count it now and drop bytes until the newline comes.
                if !self.discarding {
                    if self.partial.len() + rest.len() > MAX_LINE_BYTES {
                        self.stats.overlong_lines += 1;
                        self.partial.clear();
                        self.discarding = true;
                    } else {
                        self.partial.extend_from_slice(rest);
                    }
                }
                return;
            };
            let (line, tail) = match (rest.get(..nl), rest.get(nl + 1..)) {
                (Some(line), Some(tail)) => (line, tail),
                // Unreachable: `nl` is an index into `rest`. Dropping the input is still the
                // safe answer if it ever were reached.
                _ => return,
            };
            rest = tail;
            if self.discarding {
                // This newline ends an overlong line that was already counted.
                self.discarding = false;
            } else if self.partial.len() + line.len() > MAX_LINE_BYTES {
                self.stats.overlong_lines += 1;
                self.partial.clear();
            } else if self.partial.is_empty() {
                parse_line(&self.config, line, &mut self.stats, out);
            } else {
                self.partial.extend_from_slice(line);
                parse_line(&self.config, &self.partial, &mut self.stats, out);
                self.partial.clear();
            }
        }
    }

    fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    fn name(&self) -> &'static str {
        "text"
    }
}

/// Field separators. `\r` is one so that a CRLF line needs no special case.
pub(crate) fn is_separator(b: u8) -> bool {
    matches!(b, b',' | b';' | b' ' | b'\t' | b'\r')
}

/// Parse one line (without its `\n`) and push a sample or count a skipped line.
fn parse_line(
    config: &TextConfig,
    line: &[u8],
    stats: &mut DecodeStats,
    out: &mut Vec<WireSample>,
) {
    let mut sample = WireSample::default();
    let mut roles = config.columns.iter();
    let mut fields = 0usize;
    let mut rest = line;
    loop {
        let start = rest
            .iter()
            .position(|&b| !is_separator(b))
            .unwrap_or(rest.len());
        rest = rest.get(start..).unwrap_or_default();
        if rest.is_empty() {
            break;
        }
        fields += 1;
        let Some(&role) = roles.next() else {
            // More fields than columns.
            stats.skipped_lines += 1;
            return;
        };
        if role == Column::Ignore {
            let end = rest
                .iter()
                .position(|&b| is_separator(b))
                .unwrap_or(rest.len());
            rest = rest.get(end..).unwrap_or_default();
            continue;
        }
        let Some((value, used)) = parse_number(rest) else {
            stats.skipped_lines += 1;
            return;
        };
        rest = rest.get(used..).unwrap_or_default();
        match rest.first() {
            Some(&b) if !is_separator(b) => {
                // Something glued to the number ("12abc", "1.5e"): not a number field.
                stats.skipped_lines += 1;
                return;
            }
            _ => {}
        }
        match role {
            Column::Time => sample.device_time_s = Some(config.time_unit.to_seconds(value)),
            Column::Ax => sample.acc[0] = value,
            Column::Ay => sample.acc[1] = value,
            Column::Az => sample.acc[2] = value,
            Column::Gx => sample.gyr[0] = value,
            Column::Gy => sample.gyr[1] = value,
            Column::Gz => sample.gyr[2] = value,
            Column::Temperature => sample.temperature_c = Some(value),
            Column::Ignore => {}
        }
    }
    if fields == 0 {
        // Blank line: sketches print them; not worth a counter.
        return;
    }
    if roles.next().is_some() {
        // Fewer fields than columns.
        stats.skipped_lines += 1;
        return;
    }
    stats.samples += 1;
    out.push(sample);
}

/// Parse a finite number at the start of `s`: (value, bytes used). `None` if `s` does not start
/// with a number or the number is not finite (`nan`, `inf`, `1e999`).
pub(crate) fn parse_number(s: &[u8]) -> Option<(f64, usize)> {
    match fast_float2::parse_partial::<f64, _>(s) {
        Ok((value, used)) if value.is_finite() && used > 0 => Some((value, used)),
        _ => None,
    }
}

/// Append `value` the way a sketch prints it: whole numbers without a decimal point, others in
/// the shortest form that reads back to the same `f64`. Non-finite values come out as `NaN` or
/// `inf`, which the decoder skips.
fn push_number(out: &mut Vec<u8>, value: f64) {
    // Writing into a Vec cannot fail, so the io::Result carries nothing.
    if value.fract() == 0.0 && value.abs() < 1e15 {
        // Exact: |value| < 2^53, so the conversion loses nothing.
        let _ = write!(out, "{}", value as i64);
    } else {
        let _ = write!(out, "{value:?}");
    }
}

/// Append one line for `sample` in `config`'s column order, comma separated, ended by `\n`.
///
/// The time is written in the config's unit (0 when the sample has none), the temperature as
/// given (0 when none), ignored columns as `0`. For the simulator and tests: decoding the line
/// gives the sample back exactly, except for the time, which goes through the unit conversion.
pub fn encode_text_line(config: &TextConfig, sample: &WireSample, out: &mut Vec<u8>) {
    for (i, column) in config.columns.iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        let value = match column {
            Column::Time => config
                .time_unit
                .from_seconds(sample.device_time_s.unwrap_or(0.0)),
            Column::Ax => sample.acc[0],
            Column::Ay => sample.acc[1],
            Column::Az => sample.acc[2],
            Column::Gx => sample.gyr[0],
            Column::Gy => sample.gyr[1],
            Column::Gz => sample.gyr[2],
            Column::Temperature => sample.temperature_c.unwrap_or(0.0),
            Column::Ignore => 0.0,
        };
        push_number(out, value);
    }
    out.push(b'\n');
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    type TestResult = Result<(), WireConfigError>;

    fn six() -> Result<TextConfig, WireConfigError> {
        TextConfig::parse("ax,ay,az,gx,gy,gz", TimeUnit::S)
    }

    fn decode(config: &TextConfig, input: &[u8]) -> (Vec<WireSample>, DecodeStats) {
        let mut d = TextDecoder::new(config.clone());
        let mut out = Vec::new();
        d.feed(input, &mut out);
        (out, d.stats().clone())
    }

    fn raw(acc: [f64; 3], gyr: [f64; 3]) -> WireSample {
        WireSample {
            device_time_s: None,
            acc,
            gyr,
            temperature_c: None,
            mag: None,
        }
    }

    const ONE_TO_SIX: WireSample = WireSample {
        device_time_s: None,
        acc: [1.0, 2.0, 3.0],
        gyr: [4.0, 5.0, 6.0],
        temperature_c: None,
        mag: None,
    };

    #[test]
    fn every_separator_and_mixes_of_them() -> TestResult {
        let cfg = six()?;
        for line in [
            &b"1,2,3,4,5,6\n"[..],
            b"1;2;3;4;5;6\n",
            b"1 2 3 4 5 6\n",
            b"1\t2\t3\t4\t5\t6\n",
            b"1, 2;\t3  4,,5 ;6\n",
            b"  1,2,3,4,5,6,  \n",
            b";1;2;3;4;5;6;\n",
        ] {
            let (out, stats) = decode(&cfg, line);
            assert_eq!(
                out,
                vec![ONE_TO_SIX],
                "line {:?}",
                String::from_utf8_lossy(line)
            );
            assert_eq!(stats.skipped_lines, 0);
        }
        Ok(())
    }

    #[test]
    fn crlf_and_lf_endings() -> TestResult {
        let (out, stats) = decode(&six()?, b"1,2,3,4,5,6\r\n1,2,3,4,5,6\n1,2,3,4,5,6\r\n");
        assert_eq!(out, vec![ONE_TO_SIX; 3]);
        assert_eq!(stats.skipped_lines, 0);
        assert_eq!(stats.samples, 3);
        Ok(())
    }

    #[test]
    fn number_forms_parse() -> TestResult {
        let (out, _) = decode(&six()?, b"-1,+2,0.5,-.25,1e3,-2.5E-1\n");
        assert_eq!(out, vec![raw([-1.0, 2.0, 0.5], [-0.25, 1000.0, -0.25])]);
        Ok(())
    }

    #[test]
    fn banner_and_header_lines_skipped_and_counted() -> TestResult {
        let input = b"MPU9250 ready\r\nax,ay,az,gx,gy,gz\r\n1,2,3,4,5,6\r\nCalibrating...\n";
        let (out, stats) = decode(&six()?, input);
        assert_eq!(out, vec![ONE_TO_SIX]);
        assert_eq!(stats.skipped_lines, 3);
        assert_eq!(stats.samples, 1);
        assert_eq!(stats.bytes, input.len() as u64);
        Ok(())
    }

    #[test]
    fn blank_lines_are_not_counted() -> TestResult {
        let (out, stats) = decode(&six()?, b"\n\r\n  \t\n1,2,3,4,5,6\n,,,\n");
        assert_eq!(out, vec![ONE_TO_SIX]);
        assert_eq!(stats.skipped_lines, 0);
        Ok(())
    }

    #[test]
    fn wrong_field_counts_skipped() -> TestResult {
        let (out, stats) = decode(&six()?, b"1,2,3,4,5\n1,2,3,4,5,6,7\n1\n1,2,3,4,5,6\n");
        assert_eq!(out, vec![ONE_TO_SIX]);
        assert_eq!(stats.skipped_lines, 3);
        Ok(())
    }

    #[test]
    fn non_numbers_and_glued_text_skipped() -> TestResult {
        let (out, stats) = decode(
            &six()?,
            b"1,2,x,4,5,6\n1,2,3e,4,5,6\n1,2,3,4,5,6abc\n0x10,2,3,4,5,6\n1,2,-,4,5,6\n1,2,3,4,5,6\n",
        );
        assert_eq!(out, vec![ONE_TO_SIX]);
        assert_eq!(stats.skipped_lines, 5);
        // Two numbers glued together must not pass for two fields.
        let (out, stats) = decode(&six()?, b"1,2,3,4,5-6\n1,2,3,4,5.5.5\n1,2,3,4,1e2e3\n");
        assert_eq!(out, vec![]);
        assert_eq!(stats.skipped_lines, 3);
        Ok(())
    }

    #[test]
    fn non_finite_numbers_skipped() -> TestResult {
        let (out, stats) = decode(
            &six()?,
            b"nan,2,3,4,5,6\n1,inf,3,4,5,6\n1,2,-infinity,4,5,6\n1,2,3,1e999,5,6\n1,2,3,4,5,6\n",
        );
        assert_eq!(out, vec![ONE_TO_SIX]);
        assert_eq!(stats.skipped_lines, 4);
        Ok(())
    }

    #[test]
    fn ignored_columns_take_anything() -> TestResult {
        let cfg = TextConfig::parse("_,ax,ay,az,_,gx,gy,gz,_", TimeUnit::S)?;
        let (out, stats) = decode(&cfg, b"IMU,1,2,3,nan,4,5,6,ok\n9,1,2,3,9,4,5,6\n");
        assert_eq!(out, vec![ONE_TO_SIX]);
        // The second line lacks the last `_` field.
        assert_eq!(stats.skipped_lines, 1);
        Ok(())
    }

    #[test]
    fn time_units_convert_to_seconds() -> TestResult {
        for (unit, text, expected_s) in [
            (TimeUnit::S, "1.5", 1.5),
            (TimeUnit::Ms, "1500", 1.5),
            (TimeUnit::Ms, "12345", 12.345),
            (TimeUnit::Us, "1500000", 1.5),
            (TimeUnit::Us, "250", 0.000_25),
        ] {
            let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", unit)?;
            let line = format!("{text},1,2,3,4,5,6\n");
            let (out, _) = decode(&cfg, line.as_bytes());
            assert_eq!(out.len(), 1, "{unit} {text}");
            assert_eq!(out[0].device_time_s, Some(expected_s), "{unit} {text}");
            assert_eq!(out[0].acc, [1.0, 2.0, 3.0]);
        }
        Ok(())
    }

    #[test]
    fn temperature_column() -> TestResult {
        let cfg = TextConfig::parse("gx,gy,gz,ax,ay,az,temp", TimeUnit::S)?;
        let (out, _) = decode(&cfg, b"4,5,6,1,2,3,36.5\n");
        assert_eq!(
            out,
            vec![WireSample {
                temperature_c: Some(36.5),
                ..ONE_TO_SIX
            }]
        );
        Ok(())
    }

    #[test]
    fn line_length_bound_is_exact() -> TestResult {
        let cfg = six()?;
        let mut at_bound = b"1,2,3,4,5,6".to_vec();
        at_bound.resize(MAX_LINE_BYTES, b' ');
        let mut over = at_bound.clone();
        over.push(b' ');
        let mut input = at_bound.clone();
        input.push(b'\n');
        input.extend_from_slice(&over);
        input.push(b'\n');
        let (out, stats) = decode(&cfg, &input);
        assert_eq!(out, vec![ONE_TO_SIX]);
        assert_eq!(stats.overlong_lines, 1);
        assert_eq!(stats.skipped_lines, 0);
        Ok(())
    }

    #[test]
    fn overlong_line_dropped_up_to_newline_and_counted_once() -> TestResult {
        let cfg = six()?;
        let mut input = b"1,2,3,4,5,6\n".to_vec();
        input.extend(std::iter::repeat_n(b'7', 3000));
        input.extend_from_slice(b",1,2,3,4,5,6\n1,2,3,4,5,6\n");
        let (out, stats) = decode(&cfg, &input);
        assert_eq!(out, vec![ONE_TO_SIX; 2]);
        assert_eq!(stats.overlong_lines, 1);
        // Fed in small pieces, the same line is still one overlong line, and memory stays
        // bounded while it streams in.
        let mut d = TextDecoder::new(cfg);
        let mut out = Vec::new();
        for chunk in input.chunks(7) {
            d.feed(chunk, &mut out);
            assert!(d.partial.len() <= MAX_LINE_BYTES);
        }
        assert_eq!(out, vec![ONE_TO_SIX; 2]);
        assert_eq!(d.stats().overlong_lines, 1);
        Ok(())
    }

    #[test]
    fn unterminated_last_line_is_held_not_emitted() -> TestResult {
        let mut d = TextDecoder::new(six()?);
        let mut out = Vec::new();
        d.feed(b"1,2,3,4,5,6\n1,2,3,4,5", &mut out);
        assert_eq!(out.len(), 1);
        d.feed(b",6\n", &mut out);
        assert_eq!(out, vec![ONE_TO_SIX; 2]);
        Ok(())
    }

    /// A stream with every kind of line, for the split tests.
    fn mixed_stream() -> Vec<u8> {
        let mut s = Vec::new();
        s.extend_from_slice(b"MPU9250 ready\r\n");
        s.extend_from_slice(b"t,ax,ay,az,gx,gy,gz,temp\n");
        s.extend_from_slice(b"1000,1,2,3,4,5,6,25.5\r\n");
        s.extend_from_slice(b"\n");
        s.extend_from_slice(b"1010;-1;-2;-3;-4;-5;-6;25.6\n");
        s.extend(std::iter::repeat_n(b'9', MAX_LINE_BYTES + 5));
        s.extend_from_slice(b"\n");
        s.extend_from_slice(b"1020 1.5 2.5 3.5 4.5 5.5 6.5\n"); // one field short
        s.extend_from_slice(b"1030\t16384\t-1234\t12\t-5\t3\t0\t26\r\n");
        s.extend_from_slice(b"1040,1,2,3,4,5,6,nan\n");
        s.extend_from_slice(b"1050,1e2,2,3,4,5,6,27\n");
        s.extend_from_slice(b"1060,1,2,3,4,5,6,27"); // held back: no newline
        s
    }

    fn mixed_config() -> Result<TextConfig, WireConfigError> {
        TextConfig::parse("t,ax,ay,az,gx,gy,gz,temp", TimeUnit::Ms)
    }

    #[test]
    fn mixed_stream_whole() -> TestResult {
        let (out, stats) = decode(&mixed_config()?, &mixed_stream());
        assert_eq!(out.len(), 4);
        assert_eq!(out[0].device_time_s, Some(1.0));
        assert_eq!(out[1].acc, [-1.0, -2.0, -3.0]);
        assert_eq!(out[2].acc, [16384.0, -1234.0, 12.0]);
        assert_eq!(out[3].acc, [100.0, 2.0, 3.0]);
        assert_eq!(
            stats,
            DecodeStats {
                samples: 4,
                bytes: mixed_stream().len() as u64,
                skipped_lines: 4,
                overlong_lines: 1,
                ..DecodeStats::default()
            }
        );
        Ok(())
    }

    #[test]
    fn every_split_point_gives_identical_output() -> TestResult {
        let cfg = mixed_config()?;
        let input = mixed_stream();
        let (whole, whole_stats) = decode(&cfg, &input);
        for split in 0..=input.len() {
            let (a, b) = input.split_at(split);
            let mut d = TextDecoder::new(cfg.clone());
            let mut out = Vec::new();
            d.feed(a, &mut out);
            d.feed(b, &mut out);
            assert_eq!(out, whole, "split at {split}");
            assert_eq!(d.stats(), &whole_stats, "split at {split}");
        }
        Ok(())
    }

    #[test]
    fn one_byte_at_a_time_gives_identical_output() -> TestResult {
        let cfg = mixed_config()?;
        let input = mixed_stream();
        let (whole, whole_stats) = decode(&cfg, &input);
        let mut d = TextDecoder::new(cfg);
        let mut out = Vec::new();
        for b in &input {
            d.feed(std::slice::from_ref(b), &mut out);
        }
        d.feed(&[], &mut out);
        assert_eq!(out, whole);
        assert_eq!(d.stats(), &whole_stats);
        Ok(())
    }

    #[test]
    fn config_accepts_valid_specs() -> TestResult {
        let cfg = TextConfig::parse(" T , ax,ay,az,gx,gy,gz,_,_,temp ", TimeUnit::Ms)?;
        assert_eq!(cfg.columns().len(), 10);
        assert_eq!(cfg.columns()[0], Column::Time);
        assert!(cfg.has_time());
        assert_eq!(cfg.time_unit(), TimeUnit::Ms);
        assert_eq!(cfg.to_string(), "t,ax,ay,az,gx,gy,gz,_,_,temp");
        assert_eq!(TextConfig::parse(&cfg.to_string(), TimeUnit::Ms)?, cfg);
        assert!(!six()?.has_time());
        Ok(())
    }

    #[test]
    fn config_rejects_bad_specs_with_named_problems() {
        let cases: [(&str, &str); 8] = [
            ("", "empty column spec"),
            ("ax,ay,,az,gx,gy,gz", "empty column name at position 3"),
            ("ax,ay,az,gx,gy,gz,", "empty column name at position 7"),
            ("ax,ay,az,gx,gy,gz,mx", "unknown column `mx` at position 7"),
            ("ax,ay,az,ax,gx,gy,gz", "column `ax` appears more than once"),
            ("t,ax,ay,az,gx,gy,gz,t", "column `t` appears more than once"),
            (
                "temp,ax,ay,az,gx,gy,gz,temp",
                "column `temp` appears more than once",
            ),
            ("t,ax,az,gx", "lacks ay, gy, gz"),
        ];
        for (spec, message) in cases {
            match TextConfig::parse(spec, TimeUnit::S) {
                Ok(cfg) => panic!("`{spec}` accepted as {cfg}"),
                Err(e) => assert!(
                    e.to_string().contains(message),
                    "`{spec}`: `{e}` lacks `{message}`"
                ),
            }
        }
        let many = format!("ax,ay,az,gx,gy,gz{}", ",_".repeat(MAX_COLUMNS));
        assert!(matches!(
            TextConfig::parse(&many, TimeUnit::S),
            Err(WireConfigError::TooManyColumns { .. })
        ));
    }

    #[test]
    fn time_unit_from_str() {
        assert_eq!("s".parse::<TimeUnit>(), Ok(TimeUnit::S));
        assert_eq!("ms".parse::<TimeUnit>(), Ok(TimeUnit::Ms));
        assert_eq!("us".parse::<TimeUnit>(), Ok(TimeUnit::Us));
        assert_eq!("ns".parse::<TimeUnit>(), Ok(TimeUnit::Ns));
        for unit in [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns] {
            assert_eq!(unit.to_string().parse::<TimeUnit>(), Ok(unit));
        }
        let err = "min".parse::<TimeUnit>();
        assert_eq!(err, Err(WireConfigError::UnknownTimeUnit("min".into())));
        if let Err(e) = err {
            assert!(e.to_string().contains("expected s, ms, us or ns"));
        }
    }

    #[test]
    fn encoder_output_decodes_to_the_sample() -> TestResult {
        let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz,temp,_", TimeUnit::S)?;
        let sample = WireSample {
            device_time_s: Some(12.345),
            acc: [12345.0, -1234.0, 16384.0],
            gyr: [0.1, -1e-7, 3.5e20],
            temperature_c: Some(-40.25),
            mag: None,
        };
        let mut line = Vec::new();
        encode_text_line(&cfg, &sample, &mut line);
        assert!(
            line.starts_with(b"12.345,12345,-1234,16384,0.1,"),
            "{line:?}"
        );
        assert!(line.ends_with(b",-40.25,0\n"));
        let (out, _) = decode(&cfg, &line);
        assert_eq!(out, vec![sample]);
        Ok(())
    }

    /// A finite value as a sketch might print it: mostly integer counts, sometimes floats.
    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            (-40_000i32..40_000).prop_map(f64::from),
            -1e4f64..1e4,
            prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO,
        ]
    }

    /// A separator run between fields.
    fn separator() -> impl Strategy<Value = Vec<u8>> {
        prop::collection::vec(prop::sample::select(vec![b',', b';', b' ', b'\t']), 1..3)
    }

    /// One valid line for `t,ax,ay,az,_,gx,gy,gz,temp` (ms) and the sample it must decode to.
    fn valid_line() -> impl Strategy<Value = (Vec<u8>, WireSample)> {
        (
            prop::collection::vec(value(), 8),
            prop::collection::vec(separator(), 8),
            any::<bool>(),
        )
            .prop_map(|(values, seps, crlf)| {
                let mut line = Vec::new();
                let mut fields = values.iter();
                let mut next = || fields.next().copied().unwrap_or(0.0);
                let (t, acc, gyr, temp) = (
                    next(),
                    [next(), next(), next()],
                    [next(), next(), next()],
                    next(),
                );
                for (i, v) in [t, acc[0], acc[1], acc[2]].iter().enumerate() {
                    push_number(&mut line, *v);
                    line.extend_from_slice(&seps[i]);
                }
                line.extend_from_slice(b"ignored");
                line.extend_from_slice(&seps[4]);
                for (i, v) in [gyr[0], gyr[1], gyr[2]].iter().enumerate() {
                    push_number(&mut line, *v);
                    line.extend_from_slice(&seps[5 + i]);
                }
                push_number(&mut line, temp);
                line.extend_from_slice(if crlf { b"\r\n" } else { b"\n" });
                let sample = WireSample {
                    device_time_s: Some(TimeUnit::Ms.to_seconds(t)),
                    acc,
                    gyr,
                    temperature_c: Some(temp),
                    mag: None,
                };
                (line, sample)
            })
    }

    fn feed_in_chunks(d: &mut TextDecoder, input: &[u8], cuts: &[usize]) -> Vec<WireSample> {
        let mut out = Vec::new();
        let mut rest = input;
        for &cut in cuts {
            let (a, b) = rest.split_at(cut.min(rest.len()));
            d.feed(a, &mut out);
            rest = b;
        }
        d.feed(rest, &mut out);
        out
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(
            input in prop::collection::vec(any::<u8>(), 0..2000),
            cuts in prop::collection::vec(0usize..400, 0..8),
        ) {
            let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz,temp", TimeUnit::Us)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let mut d = TextDecoder::new(cfg);
            let out = feed_in_chunks(&mut d, &input, &cuts);
            prop_assert_eq!(d.stats().bytes, input.len() as u64);
            prop_assert_eq!(d.stats().samples, out.len() as u64);
            prop_assert!(d.partial.len() <= MAX_LINE_BYTES);
            prop_assert!(out.iter().all(|s| s.acc.iter().chain(&s.gyr).all(|v| v.is_finite())));
        }

        #[test]
        fn valid_lines_after_garbage_are_all_recovered(
            // Mostly line-ish bytes so that garbage sometimes nearly parses.
            garbage in prop::collection::vec(
                prop_oneof![any::<u8>(), prop::sample::select(b"0123456789,;. \t\r\n-e".to_vec())],
                0..700,
            ),
            lines in prop::collection::vec(valid_line(), 1..20),
            cuts in prop::collection::vec(0usize..300, 0..8),
        ) {
            let cfg = TextConfig::parse("t,ax,ay,az,_,gx,gy,gz,temp", TimeUnit::Ms)
                .map_err(|e| TestCaseError::fail(e.to_string()))?;
            let mut input = garbage.clone();
            input.push(b'\n');
            for (line, _) in &lines {
                input.extend_from_slice(line);
            }
            let mut d = TextDecoder::new(cfg);
            let out = feed_in_chunks(&mut d, &input, &cuts);
            let expected: Vec<WireSample> = lines.iter().map(|(_, s)| *s).collect();
            // Garbage may itself contain valid lines; the real ones are the last samples.
            prop_assert!(out.len() >= expected.len());
            prop_assert_eq!(&out[out.len() - expected.len()..], &expected[..]);
        }
    }
}
