//! Writing one-file logs: [`write_imu_table`], the simulator's output (`t,ax,ay,az,gx,gy,gz`
//! with a header line), and [`rewrite_imu_file`], `apply`'s rewrite of a log someone else wrote.
//!
//! Invariants: values are spelled as the dumper files spell them, so a file read back gives the
//! same values bit for bit; nothing is written for a recording with a NaN or infinite value; the
//! rewrite changes only the text of the six triad values of each sample line (found by the
//! reader's own `parse_line`) and passes every other byte through as it is.

use std::io::Write;
use std::path::Path;

use nalgebra::Vector3;

use super::layout::{TableLayout, TableOptions};
use super::parse::{drive, is_sample_line, parse_line, LineSpec, BLOCK_BYTES};
use crate::io::dumper::writing::{push_timestamp, push_value};
use crate::io::FormatError;
use crate::sample::Recording;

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
/// Errors: as [`read_imu_file`](super::read_imu_file)'s.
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
    use super::super::test_util::{file, no_opts};
    use super::*;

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
}
