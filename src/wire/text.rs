//! ASCII lines of numbers, as Arduino/ESP32 sketches print them: the decoder and the encoder.
//!
//! A line is numbers separated by any mix of commas, semicolons, spaces and tabs (repeats
//! allowed, so `1, 2,,3` is three fields), ended by `\n` or `\r\n`. Which number is which comes
//! from a column spec such as `t,ax,ay,az,gx,gy,gz` ([`TextConfig::parse`], in
//! [`columns`](super::columns), re-exported here).
//!
//! # Invariants
//!
//! - A line becomes a sample only if it has exactly one field per column and every field that is
//!   not an ignored (`_`) column is a finite number with nothing glued to it (`12abc` is not a
//!   number). Anything else (banners like `MPU9250 ready`, header lines like `ax,ay,az`, torn
//!   lines) is skipped and counted in [`DecodeStats::skipped_lines`]; blank lines are skipped
//!   without being counted, since sketches print them harmlessly.
//! - The magnetometer (`mx,my,mz` in the spec) usually runs slower than the accelerometer, so
//!   most lines carry no reading of it. A line whose three magnetometer fields are each `_` is a
//!   sample with [`WireSample::mag`] `None`; so is a line that lacks exactly those three fields
//!   when they are the spec's last columns ([`TextConfig::mag_last`]). Magnetometer fields that
//!   are partly `_` and partly numbers make the line a skipped one.
//! - A line holds at most [`MAX_LINE_BYTES`] bytes before its `\n` (a `\r` counts). A longer
//!   line is dropped up to the next `\n` and counted once in [`DecodeStats::overlong_lines`], so
//!   a device that never sends a newline costs bounded memory and the decoder recovers at the
//!   first newline.
//! - The decoder buffers only a line that started in an earlier `feed` (at most
//!   [`MAX_LINE_BYTES`] bytes); complete lines inside one `feed` are parsed in place, and numbers
//!   are parsed without allocating.
//! - A line without its `\n` is held until the newline arrives, so output is the same however
//!   the stream is split; the last line of a stream that never ends in `\n` is never emitted.

use std::io::Write as _;

pub use super::columns::{Column, TextConfig, TimeUnit, WireConfigError, MAX_LINE_BYTES};
use super::decode::{DecodeStats, Decoder, WireSample};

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
    let mut mag = [0.0; 3];
    // Magnetometer fields that were numbers, and that were the `_` placeholder.
    let (mut mag_numbers, mut mag_placeholders) = (0usize, 0usize);
    let mut roles = config.columns().iter();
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
        let end = rest
            .iter()
            .position(|&b| is_separator(b))
            .unwrap_or(rest.len());
        if role == Column::Ignore {
            rest = rest.get(end..).unwrap_or_default();
            continue;
        }
        if role.is_mag() && rest.get(..end) == Some(b"_") {
            mag_placeholders += 1;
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
            Column::Time => sample.device_time_s = Some(config.time_unit().to_seconds(value)),
            Column::Ax => sample.acc[0] = value,
            Column::Ay => sample.acc[1] = value,
            Column::Az => sample.acc[2] = value,
            Column::Gx => sample.gyr[0] = value,
            Column::Gy => sample.gyr[1] = value,
            Column::Gz => sample.gyr[2] = value,
            Column::Mx | Column::My | Column::Mz => {
                if let Some(k) = role.mag_axis() {
                    mag[k] = value;
                    mag_numbers += 1;
                }
            }
            Column::Temperature => sample.temperature_c = Some(value),
            Column::Ignore => {}
        }
    }
    if fields == 0 {
        // Blank line: sketches print them; not worth a counter.
        return;
    }
    let missing = roles.len();
    // A line may stop short of exactly the magnetometer's columns when they come last: the
    // device printed no reading on it.
    let short_of_mag = missing == Column::MAG.len() && config.mag_last();
    if missing > 0 && !short_of_mag {
        stats.skipped_lines += 1;
        return;
    }
    match (mag_numbers, mag_placeholders) {
        (3, 0) => sample.mag = Some(mag),
        (0, _) => {}
        // Half a reading: neither a reading nor clearly none.
        _ => {
            stats.skipped_lines += 1;
            return;
        }
    }
    stats.samples += 1;
    out.push(sample);
}

/// Parse a finite number at the start of `s`: (value, bytes used). `None` if `s` does not start
/// with a number or the number is not finite (`nan`, `inf`, `1e999`).
pub(crate) fn parse_number(s: &[u8]) -> Option<(f64, usize)> {
    match crate::io::number::parse_partial(s) {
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
/// given (0 when none), ignored columns as `0`, the magnetometer's columns as the reading or,
/// for a sample without one, `_` each. For the simulator and tests: decoding the line gives the
/// sample back exactly, except for the time, which goes through the unit conversion.
pub fn encode_text_line(config: &TextConfig, sample: &WireSample, out: &mut Vec<u8>) {
    for (i, column) in config.columns().iter().enumerate() {
        if i > 0 {
            out.push(b',');
        }
        let value = match column {
            Column::Time => config
                .time_unit()
                .from_seconds(sample.device_time_s.unwrap_or(0.0)),
            Column::Ax => sample.acc[0],
            Column::Ay => sample.acc[1],
            Column::Az => sample.acc[2],
            Column::Gx => sample.gyr[0],
            Column::Gy => sample.gyr[1],
            Column::Gz => sample.gyr[2],
            Column::Mx | Column::My | Column::Mz => match (sample.mag, column.mag_axis()) {
                (Some(m), Some(k)) => m[k],
                _ => {
                    out.push(b'_');
                    continue;
                }
            },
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

    fn nine_axis() -> Result<TextConfig, WireConfigError> {
        TextConfig::parse("t,ax,ay,az,gx,gy,gz,mx,my,mz", TimeUnit::Ms)
    }

    fn with_mag(t_ms: f64, mag: Option<[f64; 3]>) -> WireSample {
        WireSample {
            device_time_s: Some(t_ms / 1e3),
            mag,
            ..ONE_TO_SIX
        }
    }

    #[test]
    fn magnetometer_fields_a_reading_a_placeholder_or_left_out_at_the_end() -> TestResult {
        let (out, stats) = decode(
            &nine_axis()?,
            b"1000,1,2,3,4,5,6,10,-20.5,30\n\
              1010,1,2,3,4,5,6,_,_,_\r\n\
              1020;1;2;3;4;5;6\n\
              1030 1 2 3 4 5 6  _ _ _\n",
        );
        assert_eq!(
            out,
            vec![
                with_mag(1000.0, Some([10.0, -20.5, 30.0])),
                with_mag(1010.0, None),
                with_mag(1020.0, None),
                with_mag(1030.0, None),
            ]
        );
        assert_eq!((stats.samples, stats.skipped_lines), (4, 0));
        Ok(())
    }

    #[test]
    fn malformed_magnetometer_fields_skip_the_line() -> TestResult {
        let (out, stats) = decode(
            &nine_axis()?,
            b"1000,1,2,3,4,5,6,_,2,3\n\
              1000,1,2,3,4,5,6,1,_,_\n\
              1000,1,2,3,4,5,6,1,2\n\
              1000,1,2,3,4,5,6,1\n\
              1000,1,2,3,4,5\n\
              1000,1,2,3,4,5,6,x,y,z\n\
              1000,1,2,3,4,5,6,__,_,_\n\
              1000,1,2,3,4,5,6,1,2,3,4\n\
              _,1,2,3,4,5,6,1,2,3\n\
              1000,1,2,3,4,5,_,1,2,3\n\
              1000,1,2,3,4,5,6,nan,2,3\n\
              1040,1,2,3,4,5,6,7,8,9\n",
        );
        assert_eq!(out, vec![with_mag(1040.0, Some([7.0, 8.0, 9.0]))]);
        assert_eq!(stats.skipped_lines, 11);
        Ok(())
    }

    #[test]
    fn magnetometer_columns_inside_the_line_cannot_be_left_out() -> TestResult {
        let cfg = TextConfig::parse("t,mx,my,mz,ax,ay,az,gx,gy,gz", TimeUnit::Ms)?;
        let (out, stats) = decode(&cfg, b"1000,_,_,_,1,2,3,4,5,6\n1000,1,2,3,4,5,6\n");
        assert_eq!(out, vec![with_mag(1000.0, None)]);
        assert_eq!(stats.skipped_lines, 1);
        // Without magnetometer columns a `_` is no number, as before.
        let (out, stats) = decode(&six()?, b"1,2,3,4,5,_\n");
        assert_eq!((out.len(), stats.skipped_lines), (0, 1));
        Ok(())
    }

    #[test]
    fn encoder_writes_the_reading_or_placeholders() -> TestResult {
        let cfg = nine_axis()?;
        for (sample, text) in [
            (
                with_mag(1500.0, Some([-12.0, 0.25, 4096.0])),
                "1500,1,2,3,4,5,6,-12,0.25,4096\n",
            ),
            (with_mag(1510.0, None), "1510,1,2,3,4,5,6,_,_,_\n"),
        ] {
            let mut line = Vec::new();
            encode_text_line(&cfg, &sample, &mut line);
            assert_eq!(String::from_utf8_lossy(&line), text);
            assert_eq!(decode(&cfg, &line).0, vec![sample]);
        }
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

    /// One line of `t,ax,ay,az,gx,gy,gz,mx,my,mz` (ms): a reading, placeholders, a line without
    /// the magnetometer's fields, or a malformed one; with the sample it must decode to.
    fn nine_axis_line() -> impl Strategy<Value = (Vec<u8>, Option<WireSample>)> {
        (
            0u32..1_000_000,
            any::<[i16; 6]>(),
            any::<[i16; 3]>(),
            0u8..5,
            any::<bool>(),
        )
            .prop_map(|(t, imu, m, kind, crlf)| {
                let acc = [imu[0], imu[1], imu[2]].map(f64::from);
                let gyr = [imu[3], imu[4], imu[5]].map(f64::from);
                let mag = m.map(f64::from);
                let sample = WireSample {
                    device_time_s: Some(TimeUnit::Ms.to_seconds(f64::from(t))),
                    acc,
                    gyr,
                    temperature_c: None,
                    mag: (kind == 0).then_some(mag),
                };
                let mut line = Vec::new();
                let cfg =
                    TextConfig::parse("t,ax,ay,az,gx,gy,gz,mx,my,mz", TimeUnit::Ms).expect("spec");
                encode_text_line(&cfg, &sample, &mut line);
                line.pop();
                let want = match kind {
                    // Without the three magnetometer fields (`,_,_,_`).
                    2 => {
                        line.truncate(line.len() - 6);
                        Some(sample)
                    }
                    // Half a reading.
                    3 => {
                        line.truncate(line.len() - 6);
                        line.extend_from_slice(b",7,_,_");
                        None
                    }
                    // A letter glued to the time.
                    4 => {
                        line.insert(1, b'k');
                        None
                    }
                    _ => Some(sample),
                };
                line.extend_from_slice(if crlf { b"\r\n" } else { b"\n" });
                (line, want)
            })
    }

    proptest! {
        /// Lines with and without readings, cut anywhere: the same samples and counters as the
        /// whole stream, each counter only growing from one feed to the next, and exactly the
        /// lines that are samples delivered.
        #[test]
        fn magnetometer_lines_split_anywhere(
            lines in prop::collection::vec(nine_axis_line(), 1..40),
            cuts in prop::collection::vec(0usize..200, 0..10),
        ) {
            let cfg = nine_axis().map_err(|e| TestCaseError::fail(e.to_string()))?;
            let input: Vec<u8> = lines.iter().flat_map(|(l, _)| l.clone()).collect();
            let want: Vec<WireSample> = lines.iter().filter_map(|(_, s)| *s).collect();
            let (whole, whole_stats) = decode(&cfg, &input);
            prop_assert_eq!(&whole, &want);
            prop_assert_eq!(
                whole_stats.skipped_lines,
                lines.iter().filter(|(_, s)| s.is_none()).count() as u64
            );
            let mut d = TextDecoder::new(cfg);
            let mut out = Vec::new();
            let mut rest = &input[..];
            let mut before = d.stats().clone();
            for &cut in cuts.iter().chain(std::iter::once(&usize::MAX)) {
                let (a, b) = rest.split_at(cut.min(rest.len()));
                d.feed(a, &mut out);
                rest = b;
                let now = d.stats().clone();
                prop_assert!(now.samples >= before.samples && now.bytes >= before.bytes);
                prop_assert!(now.skipped_lines >= before.skipped_lines);
                prop_assert!(now.overlong_lines >= before.overlong_lines);
                before = now;
            }
            prop_assert_eq!(&out, &whole);
            prop_assert_eq!(d.stats(), &whole_stats);
        }

        #[test]
        fn arbitrary_bytes_never_panic_with_magnetometer_columns(
            input in prop::collection::vec(
                prop_oneof![any::<u8>(), prop::sample::select(b"0123456789_,;. \n-".to_vec())],
                0..2000,
            ),
            cuts in prop::collection::vec(0usize..400, 0..8),
        ) {
            for spec in ["t,ax,ay,az,gx,gy,gz,mx,my,mz", "mx,ax,ay,az,my,gx,gy,gz,mz"] {
                let cfg = TextConfig::parse(spec, TimeUnit::Us)
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                let mut d = TextDecoder::new(cfg);
                let out = feed_in_chunks(&mut d, &input, &cuts);
                prop_assert_eq!(d.stats().bytes, input.len() as u64);
                prop_assert_eq!(d.stats().samples, out.len() as u64);
                prop_assert!(out
                    .iter()
                    .filter_map(|s| s.mag)
                    .all(|m| m.iter().all(|v| v.is_finite())));
            }
        }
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
