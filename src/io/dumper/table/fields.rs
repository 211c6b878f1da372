//! The text of one line: how its fields are separated ([`Separator`], chosen once from the
//! first sample line), where each field is ([`Fields`]: byte ranges of the line, trimmed), and a
//! field read as a number or a time ([`parse_number`], [`parse_time`]).
//!
//! Pure functions of the bytes: nothing here knows what a column holds or which file a line
//! came from. Invariants: a field is a range of the line's own bytes, so the rewrite can
//! replace exactly the text of a value and nothing around it; `\r` is a blank, so `\r\n` line
//! ends need no special case; a number is finite and fills its whole field (double quotes
//! aside); integer nanoseconds are split into whole seconds and the rest before either becomes
//! an `f64`.

use std::fmt;

use crate::wire::text::TimeUnit;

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
    pub(super) fn detect(line: &[u8]) -> Self {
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

/// Horizontal whitespace (`\r` counts, so `\r\n` endings need no special case).
#[inline]
fn is_blank(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

pub(super) fn trim(mut s: &[u8]) -> &[u8] {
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
pub(super) struct Fields<'a> {
    line: &'a [u8],
    pos: usize,
    sep: Separator,
    done: bool,
}

impl<'a> Fields<'a> {
    pub(super) fn new(line: &'a [u8], sep: Separator) -> Self {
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
pub(super) fn parse_number(field: &[u8]) -> Result<f64, &'static str> {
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
pub(super) fn parse_time(field: &[u8], unit: TimeUnit) -> Result<f64, &'static str> {
    let f = unquote(field);
    if unit == TimeUnit::Ns && !f.is_empty() && f.len() <= 19 && f.iter().all(u8::is_ascii_digit) {
        let ns = f.iter().fold(0u64, |acc, d| acc * 10 + u64::from(d - b'0'));
        return Ok((ns / 1_000_000_000) as f64 + (ns % 1_000_000_000) as f64 / 1e9);
    }
    parse_number(f).map(|v| unit.to_seconds(v))
}

/// A field's text, backticked for a message (shortened when long).
pub(super) fn quote_field(f: &[u8]) -> String {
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

#[cfg(test)]
mod tests {
    use super::super::test_util::{no_opts, read, v};
    use super::super::LayoutSource;
    use crate::io::FormatError;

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
}
