//! What a byte stream looks like: text lines of numbers, WitMotion frames, MAVLink frames, or
//! none of them. A pure,
//! sans-I/O sniffer: bytes in, a [`Detected`] verdict out once it has seen enough, and a
//! [`Look`] at any time for the diagnosis of a stream that decodes to nothing.
//!
//! # The rule
//!
//! Bytes are looked at one at a time, in two ways at once:
//!
//! - **As text**: everything up to the first `\n` is skipped (the stream may start in the middle
//!   of a line). Every later line is *blank*, *binary* (a byte outside printable ASCII, tab and
//!   CR), a *number line* (every field, split at the text decoder's separators, is a finite
//!   number with nothing glued to it: the text decoder's own test), or *other text*. A field
//!   that is `_` alone is the placeholder of a magnetometer reading the line does not carry
//!   (as the text encoder writes it): a line of at least [`MIN_FIELDS`] numbers whose other
//!   fields are placeholders is a number line too, its field count counting them. Lines
//!   longer than [`MAX_LINE_BYTES`] are overlong and count as nothing.
//! - **As WitMotion frames**: the decoder's own greedy scan: at a `0x55` followed by a frame type
//!   (`0x50..=0x5F`), 11 bytes whose checksum matches are a frame and the scan goes on after it;
//!   otherwise one byte further. Frames that follow each other without a byte in between form a
//!   *run*.
//! - **As MAVLink frames**: the MAVLink decoder's own scan ([`FrameScan`]): a start byte, a
//!   length, and a checksum that matches with the message's CRC extra byte.
//!
//! The verdict:
//!
//! - [`Detected::TextLines`] once [`TEXT_LINES_NEEDED`] number lines of at least [`MIN_FIELDS`]
//!   numbers have been seen (the count reported is the most common one among them) and no two
//!   frames have followed each other;
//! - [`Detected::Witmotion`] once a run of [`FRAMES_NEEDED`] frames has been seen and no number
//!   line of at least [`MIN_FIELDS`] numbers;
//! - [`Detected::Mavlink`] once a run of [`FRAMES_NEEDED`] MAVLink frames has been seen and no
//!   number line of at least [`MIN_FIELDS`] numbers (a MAVLink frame needs a 16-bit checksum to
//!   match: three in a row by chance about 1 in 2^48);
//! - otherwise none yet. The verdict is taken at the byte that completes the evidence and never
//!   changes afterwards.
//!
//! # How much is enough
//!
//! Text: the rest of the first line and three lines of numbers: about 150 to 250 bytes for
//! lines of seven numbers (15 ms of a 200 Hz stream). WitMotion: at most 10 bytes of a torn first
//! frame and three frames, 43 bytes, plus any garbage in front.
//!
//! # Why it is not wrong
//!
//! - A number line of six numbers has at least 11 bytes between its newlines. In a stream of
//!   WitMotion frames sent back to back, any 11 bytes in a row hold a frame's `0x55`, which is
//!   `U` and in no number, so such a stream never shows a single number line of six numbers.
//! - A frame needs a `0x55`, one of 16 type bytes and a matching checksum (about 1 in 2^20 for
//!   random bytes at a given position); three in a row about 1 in 2^60. Text would also have to
//!   be printable in all 33 bytes.
//! - Random bytes (a wrong baud rate) hold a number line of six numbers with odds far below
//!   either: every one of at least 11 bytes must be a digit, sign, point, exponent or separator.
//!
//! - A placeholder `_` changes none of this: a line with one still needs six numbers, so at
//!   least 11 bytes without a `U`.
//!
//! So on a stream that is neither (or both), the verdict stays undecided rather than wrong.
//!
//! # What the count of fields means
//!
//! Nothing beyond the count: lines of 9 or 10 numbers may be a magnetometer's
//! (`t,ax,ay,az,gx,gy,gz,mx,my,mz`) or anything else a sketch prints (a temperature, a
//! counter), and `auto` decodes text with `--columns` whatever the count. Only placeholders
//! say more: a group whose lines have `_` in exactly their last three fields is marked
//! ([`Look::NumberLines::mag_last`]), and the diagnosis then suggests `mx,my,mz` for them.
//!
//! # Guarantees
//!
//! - The verdict, the position at which it is taken and the [`Look`] depend only on the bytes,
//!   not on how they were cut into `feed` calls.
//! - Memory is bounded: one line of at most [`MAX_LINE_BYTES`], one example line per field count
//!   (at most [`MAX_LINE_BYTES`] / 2 + 1 counts), 11 bytes of frame window, one MAVLink frame.
//! - Never panics, whatever the bytes.

use super::decode::Detected;
use super::mavlink::scan::FrameScan;
use super::mavlink::ImuMessage;
use super::text::{is_separator, parse_number, MAX_LINE_BYTES};
use super::witmotion::{checksum, is_frame_type, FRAME_LEN, SYNC, TYPE_ACC, TYPE_GYR};

/// The fewest numbers a line can have to be a sample: ax, ay, az, gx, gy, gz.
pub const MIN_FIELDS: usize = 6;
/// Number lines of at least [`MIN_FIELDS`] numbers needed to decide on text.
pub const TEXT_LINES_NEEDED: u64 = 3;
/// Frames in a row needed to decide on WitMotion.
pub const FRAMES_NEEDED: usize = 3;
/// With fewer bytes than this and nothing recognised, a stream is too short to be called
/// neither format.
pub const MIN_JUDGE_BYTES: u64 = 64;
/// Lines whose first number must all rise before it is taken for a device clock (noise rises
/// five times in a row once in 120).
pub const RISING_LINES: u64 = 6;
/// Characters of a line shown in a diagnosis before it is cut with `...`.
pub const EXAMPLE_CHARS: usize = 60;

/// Printable ASCII, tab, CR and LF.
fn is_printable(b: u8) -> bool {
    (0x20..=0x7E).contains(&b) || matches!(b, b'\t' | b'\r' | b'\n')
}

/// Number lines that had one count of numbers.
#[derive(Debug, Clone)]
struct FieldGroup {
    fields: usize,
    lines: u64,
    /// The first such line, as received.
    example: Vec<u8>,
    /// The first number of the last such line.
    last_first: Option<f64>,
    /// Whether the first numbers so far are strictly increasing (a device clock).
    first_rising: bool,
    /// Some line of the group had placeholders in exactly its last three fields: a
    /// magnetometer's, sent without a reading.
    mag_last: bool,
}

/// The sniffer; see the module docs.
///
/// ```
/// use imu_dumper::wire::sniff::{Look, Sniffer};
/// use imu_dumper::wire::Detected;
/// let mut s = Sniffer::new();
/// // The middle of a line, then whole lines.
/// s.feed(b"0,-3,16390,1,2,3\r\n1000,12,-5,16384,1,2,3\r\n2000,13,-4,16385,1,2,");
/// assert_eq!(s.verdict(), None);
/// s.feed(b"3\r\n3000,11,-6,16383,2,2,3\r\n");
/// assert_eq!(s.verdict(), Some(Detected::TextLines { fields: 7 }));
/// assert!(matches!(s.look(), Look::NumberLines { fields: 7, lines: 3, .. }));
/// ```
#[derive(Debug, Clone, Default)]
pub struct Sniffer {
    bytes: u64,
    printable: u64,
    // As text.
    past_first_line: bool,
    line: Vec<u8>,
    /// Bytes of the current line, including any beyond the kept [`MAX_LINE_BYTES`].
    line_len: u64,
    groups: Vec<FieldGroup>,
    other_lines: u64,
    /// The first other-text line and its field count.
    other_example: Option<(Vec<u8>, usize)>,
    binary_lines: u64,
    overlong_lines: u64,
    /// Bytes of complete lines (with their newline), and of those that were text: blank,
    /// number or other text lines.
    line_bytes: u64,
    textlike_line_bytes: u64,
    // As WitMotion frames.
    window: [u8; FRAME_LEN],
    /// The first position at which a frame may start (after the last one accepted).
    next_start: u64,
    /// End of the last frame accepted.
    last_end: Option<u64>,
    run: usize,
    max_run: usize,
    frames: u64,
    /// Bit `t - 0x50` set for every frame type `t` seen.
    types: u16,
    acc_waiting: bool,
    pairs: u64,
    // As MAVLink frames.
    mav: FrameScan,
    verdict: Option<Detected>,
}

/// What the bytes seen so far look like, for a diagnosis.
#[derive(Debug, Clone, PartialEq)]
pub enum Look {
    /// No byte at all.
    Nothing,
    /// Too few bytes, and nothing recognised in them, to tell.
    TooFew {
        /// Bytes seen.
        bytes: u64,
    },
    /// Text lines of numbers.
    NumberLines {
        /// The most common count of numbers a line (among lines of at least [`MIN_FIELDS`]
        /// numbers when there are any).
        fields: usize,
        /// Lines with that count.
        lines: u64,
        /// One of them, shortened for display ([`EXAMPLE_CHARS`]).
        example: String,
        /// The first number rose on every line (of at least [`RISING_LINES`]): a device clock.
        first_rising: bool,
        /// Some of them had the placeholder `_` in exactly their last three fields: the
        /// magnetometer's `mx,my,mz` without a reading.
        mag_last: bool,
    },
    /// WitMotion frames with valid checksums.
    Witmotion {
        /// Frames seen.
        frames: u64,
        /// Acceleration frames (`0x51`) followed by an angular-rate frame (`0x52`).
        pairs: u64,
        /// The frame types seen, ascending.
        types: Vec<u8>,
        /// Enough frames in a row for the verdict.
        sure: bool,
    },
    /// MAVLink frames with valid checksums.
    Mavlink {
        /// Frames seen.
        frames: u64,
        /// The messages seen, the most frequent first: `HEARTBEAT (12)`.
        messages: Vec<String>,
        /// The IMU messages seen: kind and IMU index, in the order first seen.
        imus: Vec<(ImuMessage, u8)>,
        /// Enough frames in a row for the verdict.
        sure: bool,
    },
    /// Printable text lines, but none is a line of numbers only.
    TextLines {
        /// Such lines.
        lines: u64,
        /// The first one, shortened for display.
        example: String,
        /// Fields in it.
        fields: usize,
    },
    /// Printable text whose lines are longer than [`MAX_LINE_BYTES`], or most of them.
    LongLines {
        /// Such lines.
        lines: u64,
    },
    /// Neither text lines nor WitMotion or MAVLink frames (what a wrong baud rate gives).
    Neither {
        /// Bytes seen.
        bytes: u64,
        /// Share of them outside printable ASCII, tab, CR and LF, in percent.
        outside_printable_pct: f64,
        /// Whether any line ended (a `\n` after the first one).
        line_ends: bool,
    },
}

impl Sniffer {
    /// A sniffer that has seen nothing.
    pub fn new() -> Sniffer {
        Sniffer::default()
    }

    /// Look at `bytes`.
    pub fn feed(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.push(b);
        }
    }

    /// Look at `bytes` up to the one at which the verdict is taken, if it is taken in them;
    /// returns how many were looked at (all of them when there is no verdict yet, none when
    /// there was one already).
    pub fn feed_until_decided(&mut self, bytes: &[u8]) -> usize {
        for (i, &b) in bytes.iter().enumerate() {
            if self.verdict.is_some() {
                return i;
            }
            self.push(b);
        }
        bytes.len()
    }

    /// The verdict, once taken.
    pub fn verdict(&self) -> Option<Detected> {
        self.verdict
    }

    /// Bytes looked at.
    pub fn bytes(&self) -> u64 {
        self.bytes
    }

    /// WitMotion frames with a valid checksum, as the WitMotion decoder finds them.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// MAVLink frames with a valid checksum, as the MAVLink decoder finds them.
    pub fn mavlink_frames(&self) -> u64 {
        self.mav.frames
    }

    fn push(&mut self, b: u8) {
        let pos = self.bytes;
        self.bytes += 1;
        if is_printable(b) {
            self.printable += 1;
        }
        self.text_byte(b);
        self.frame_byte(pos, b);
        let frames = self.mav.frames;
        self.mav.push(b);
        if self.mav.frames > frames {
            self.decide();
        }
    }

    fn text_byte(&mut self, b: u8) {
        if b == b'\n' {
            if self.past_first_line {
                self.end_line();
            }
            self.past_first_line = true;
            self.line.clear();
            self.line_len = 0;
            return;
        }
        if !self.past_first_line {
            return;
        }
        self.line_len += 1;
        if self.line.len() < MAX_LINE_BYTES {
            self.line.push(b);
        }
    }

    fn end_line(&mut self) {
        let len = self.line_len + 1;
        self.line_bytes += len;
        if self.line_len > MAX_LINE_BYTES as u64 {
            self.overlong_lines += 1;
            return;
        }
        let line = std::mem::take(&mut self.line);
        if line.iter().all(|&b| is_separator(b)) {
            self.textlike_line_bytes += len;
        } else if !line.iter().all(|&b| is_printable(b)) {
            self.binary_lines += 1;
        } else {
            self.textlike_line_bytes += len;
            let mut fields = 0usize;
            let mut numbers = 0usize;
            let mut others = 0usize;
            // Bit k set: field k from the end is a placeholder (the last 64 fields).
            let mut placeholders = 0u64;
            let mut first = None;
            for f in line.split(|&b| is_separator(b)).filter(|f| !f.is_empty()) {
                fields += 1;
                placeholders <<= 1;
                match parse_number(f) {
                    Some((v, used)) if used == f.len() => {
                        numbers += 1;
                        first.get_or_insert(v);
                    }
                    _ if f == b"_" => placeholders |= 1,
                    _ => others += 1,
                }
            }
            let placeheld = fields - numbers - others;
            // Placeholders only beside a whole IMU sample of numbers.
            let number_line = others == 0 && (placeheld == 0 || numbers >= MIN_FIELDS);
            let mag_last = placeheld == 3 && placeholders == 0b111;
            match first.filter(|_| number_line) {
                Some(first) => self.number_line(&line, fields, first, mag_last),
                None => {
                    self.other_lines += 1;
                    if self.other_example.is_none() {
                        self.other_example = Some((line.clone(), fields));
                    }
                }
            }
        }
        // Keep the allocation for the next line.
        self.line = line;
    }

    fn number_line(&mut self, line: &[u8], fields: usize, first: f64, mag_last: bool) {
        let i = match self.groups.iter().position(|g| g.fields == fields) {
            Some(i) => i,
            None => {
                self.groups.push(FieldGroup {
                    fields,
                    lines: 0,
                    example: line.to_vec(),
                    last_first: None,
                    first_rising: true,
                    mag_last: false,
                });
                self.groups.len() - 1
            }
        };
        let g = &mut self.groups[i];
        g.lines += 1;
        if g.last_first.is_some_and(|prev| first <= prev) {
            g.first_rising = false;
        }
        g.last_first = Some(first);
        g.mag_last |= mag_last;
        self.decide();
    }

    fn frame_byte(&mut self, pos: u64, b: u8) {
        self.window.copy_within(1.., 0);
        self.window[FRAME_LEN - 1] = b;
        let Some(start) = (pos + 1).checked_sub(FRAME_LEN as u64) else {
            return;
        };
        let w = &self.window;
        if start < self.next_start
            || w[0] != SYNC
            || !is_frame_type(w[1])
            || checksum(&w[..FRAME_LEN - 1]) != w[FRAME_LEN - 1]
        {
            return;
        }
        let kind = w[1];
        self.frames += 1;
        self.types |= 1 << (kind - 0x50);
        self.run = if self.last_end == Some(start) {
            self.run + 1
        } else {
            1
        };
        self.max_run = self.max_run.max(self.run);
        self.last_end = Some(start + FRAME_LEN as u64);
        self.next_start = start + FRAME_LEN as u64;
        match kind {
            TYPE_ACC => self.acc_waiting = true,
            TYPE_GYR => {
                self.pairs += u64::from(self.acc_waiting);
                self.acc_waiting = false;
            }
            _ => {}
        }
        self.decide();
    }

    /// Number lines of at least [`MIN_FIELDS`] numbers.
    fn sample_lines(&self) -> u64 {
        self.groups
            .iter()
            .filter(|g| g.fields >= MIN_FIELDS)
            .map(|g| g.lines)
            .sum()
    }

    /// The most common group (among those of at least [`MIN_FIELDS`] numbers, if any); ties go
    /// to the group seen first.
    fn main_group(&self) -> Option<&FieldGroup> {
        let wide = self.groups.iter().any(|g| g.fields >= MIN_FIELDS);
        self.groups
            .iter()
            .filter(|g| !wide || g.fields >= MIN_FIELDS)
            .fold(None, |best: Option<&FieldGroup>, g| match best {
                Some(b) if b.lines >= g.lines => Some(b),
                _ => Some(g),
            })
    }

    fn decide(&mut self) {
        if self.verdict.is_some() {
            return;
        }
        if self.sample_lines() >= TEXT_LINES_NEEDED && self.max_run < 2 {
            if let Some(g) = self.main_group() {
                self.verdict = Some(Detected::TextLines { fields: g.fields });
            }
        } else if self.mav.max_run >= FRAMES_NEEDED && self.sample_lines() == 0 {
            self.verdict = Some(Detected::Mavlink(None));
        } else if self.max_run >= FRAMES_NEEDED && self.sample_lines() == 0 {
            self.verdict = Some(Detected::Witmotion);
        }
    }

    /// What the bytes so far look like.
    pub fn look(&self) -> Look {
        if self.bytes == 0 {
            return Look::Nothing;
        }
        let witmotion = |sure| Look::Witmotion {
            frames: self.frames,
            pairs: self.pairs,
            types: (0..16u8)
                .filter(|t| self.types & (1 << t) != 0)
                .map(|t| 0x50 + t)
                .collect(),
            sure,
        };
        let mavlink = |sure| {
            let mut names = self.mav.names.clone();
            names.sort_by_key(|n| std::cmp::Reverse(n.1));
            Look::Mavlink {
                frames: self.mav.frames,
                messages: names.iter().map(|(n, c)| format!("{n} ({c})")).collect(),
                imus: self.mav.imus.clone(),
                sure,
            }
        };
        match self.verdict {
            Some(Detected::Witmotion) => return witmotion(true),
            Some(Detected::Mavlink(_)) => return mavlink(true),
            Some(Detected::TextLines { .. }) => {}
            None if self.mav.max_run >= 2 => return mavlink(false),
            None if self.max_run >= 2 => return witmotion(false),
            None => {}
        }
        // Text-like: nine bytes in ten printable, and four fifths of the line bytes in text lines.
        let textlike = self.printable * 10 >= self.bytes * 9
            && self.line_bytes > 0
            && self.textlike_line_bytes * 5 >= self.line_bytes * 4;
        if textlike || self.verdict.is_some() {
            if let Some(g) = self.main_group() {
                return Look::NumberLines {
                    fields: g.fields,
                    lines: g.lines,
                    example: shown(&g.example),
                    first_rising: g.first_rising && g.lines >= RISING_LINES,
                    mag_last: g.mag_last,
                };
            }
            if let Some((line, fields)) = &self.other_example {
                return Look::TextLines {
                    lines: self.other_lines,
                    example: shown(line),
                    fields: *fields,
                };
            }
        }
        if self.overlong_lines > 0
            && self.printable * 10 >= self.bytes * 9
            && self.textlike_line_bytes * 2 < self.line_bytes
        {
            return Look::LongLines {
                lines: self.overlong_lines,
            };
        }
        if self.bytes < MIN_JUDGE_BYTES {
            return Look::TooFew { bytes: self.bytes };
        }
        Look::Neither {
            bytes: self.bytes,
            outside_printable_pct: 100.0 * (self.bytes - self.printable) as f64 / self.bytes as f64,
            line_ends: self.line_bytes > 0,
        }
    }
}

/// A line for display: without its CR, bytes outside printable ASCII as `\xNN`, cut after
/// [`EXAMPLE_CHARS`] characters with `...`.
pub fn shown(line: &[u8]) -> String {
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    let mut out = String::new();
    for (n, &b) in line.iter().enumerate() {
        if n == EXAMPLE_CHARS {
            out.push_str("...");
            break;
        }
        if (0x20..=0x7E).contains(&b) {
            out.push(char::from(b));
        } else {
            out.push_str(&format!("\\x{b:02x}"));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::text::{encode_text_line, TextConfig, TimeUnit};
    use crate::wire::witmotion::{
        encode_witmotion_frame, encode_witmotion_mag_frame, encode_witmotion_pair,
    };
    use crate::wire::WireSample;
    use proptest::prelude::*;

    fn sniff(bytes: &[u8]) -> Sniffer {
        let mut s = Sniffer::new();
        s.feed(bytes);
        s
    }

    /// Lines of `spec` with the time in whole seconds from 1000 (so that it prints exactly).
    fn text_stream(spec: &str, n: usize) -> Vec<u8> {
        let cfg = TextConfig::parse(spec, TimeUnit::S).expect("spec");
        let mut out = Vec::new();
        for i in 0..n {
            let k = i as f64;
            let s = WireSample {
                device_time_s: Some(1000.0 + k),
                acc: [k, -2.0 * k, 16384.0 - k],
                gyr: [3.0, -k, 17.5],
                temperature_c: Some(24.5),
                mag: None,
            };
            encode_text_line(&cfg, &s, &mut out);
        }
        out
    }

    fn witmotion_stream(n: usize) -> Vec<u8> {
        let mut out = Vec::new();
        for i in 0..n {
            let k = i as i16;
            out.extend_from_slice(&encode_witmotion_pair([k, -k, 2048], [1, 2, k], 2500));
            out.extend_from_slice(&encode_witmotion_frame(0x53, [k, 0, 0, 0]));
        }
        out
    }

    #[test]
    fn text_is_decided_on_the_third_number_line_after_the_first_newline() {
        let s = text_stream("t,ax,ay,az,gx,gy,gz", 10);
        let ends: Vec<usize> = s
            .iter()
            .enumerate()
            .filter(|(_, &b)| b == b'\n')
            .map(|(i, _)| i)
            .collect();
        let mut sn = Sniffer::new();
        let used = sn.feed_until_decided(&s);
        // The first line is taken for a torn one; lines 2, 3 and 4 decide.
        assert_eq!(used, ends[3] + 1);
        assert_eq!(sn.verdict(), Some(Detected::TextLines { fields: 7 }));
        assert!(used < 200, "{used} bytes");
        assert_eq!(sn.feed_until_decided(b"more"), 0);
    }

    #[test]
    fn witmotion_is_decided_on_the_third_frame_in_a_row() {
        let s = witmotion_stream(4);
        let mut sn = Sniffer::new();
        // Start inside a frame: the torn bytes are skipped; the 0x52, 0x53 and the next 0x51
        // frames are three in a row.
        let used = sn.feed_until_decided(&s[5..]);
        assert_eq!(sn.verdict(), Some(Detected::Witmotion));
        assert_eq!(used, 44 - 5);
        sn.feed(&s[5 + used..]);
        let Look::Witmotion {
            pairs, types, sure, ..
        } = sn.look()
        else {
            panic!("{:?}", sn.look());
        };
        assert!(sure);
        // The first 0x51 was torn: three whole pairs.
        assert_eq!(pairs, 3);
        assert_eq!(types, vec![0x51, 0x52, 0x53]);
    }

    #[test]
    fn looks_of_each_kind() {
        assert_eq!(sniff(b"").look(), Look::Nothing);
        assert_eq!(sniff(b"\x00\xff").look(), Look::TooFew { bytes: 2 });
        let s = sniff(&text_stream("t,ax,ay,az,gx,gy,gz,temp,_", 20));
        let Look::NumberLines {
            fields,
            example,
            first_rising,
            ..
        } = s.look()
        else {
            panic!("{:?}", s.look());
        };
        assert_eq!((fields, first_rising), (9, true));
        // The first line is taken for a torn one.
        assert_eq!(example, "1001,1,-2,16383,3,-1,17.5,24.5,0");
        let s = sniff(b"boot\nax:12 ay:-5 az:16384\nax:12 ay:-5 az:16384\n");
        assert_eq!(
            s.look(),
            Look::TextLines {
                lines: 2,
                example: "ax:12 ay:-5 az:16384".into(),
                fields: 3
            }
        );
        let long = format!("{}\n", "1,".repeat(200)).repeat(5);
        assert_eq!(sniff(long.as_bytes()).look(), Look::LongLines { lines: 4 });
        let noise: Vec<u8> = (0..500u32).map(|i| (i * 37 % 97) as u8 | 0x80).collect();
        let Look::Neither {
            outside_printable_pct,
            line_ends,
            ..
        } = sniff(&noise).look()
        else {
            panic!();
        };
        assert_eq!((outside_printable_pct, line_ends), (100.0, false));
        assert_eq!(sniff(&noise).verdict(), None);
    }

    #[test]
    fn magnetometer_placeholders_make_number_lines_of_the_whole_count() {
        let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz,mx,my,mz", TimeUnit::S).expect("spec");
        let mut b = Vec::new();
        for i in 0..12 {
            let s = WireSample {
                device_time_s: Some(1000.0 + i as f64),
                acc: [1.0, 2.0, 3.0],
                gyr: [4.0, 5.0, 6.0],
                temperature_c: None,
                mag: (i % 6 == 0).then_some([10.0, -20.0, 30.0]),
            };
            encode_text_line(&cfg, &s, &mut b);
        }
        let ends: Vec<usize> = (0..b.len()).filter(|&i| b[i] == b'\n').collect();
        let mut sn = Sniffer::new();
        // Placeholder lines count: decided on the fourth line as for any text.
        assert_eq!(sn.feed_until_decided(&b), ends[3] + 1);
        assert_eq!(sn.verdict(), Some(Detected::TextLines { fields: 10 }));
        sn.feed(&b[ends[3] + 1..]);
        let Look::NumberLines {
            fields,
            lines,
            mag_last,
            first_rising,
            ..
        } = sn.look()
        else {
            panic!("{:?}", sn.look());
        };
        assert_eq!(
            (fields, lines, mag_last, first_rising),
            (10, 11, true, true)
        );
        // Placeholders elsewhere, or beside too few numbers: not a magnetometer's.
        let s = sniff(b"x\n1,2,3,4,5,6,_,7,8,9\n1,2,3,4,5,6,_,7,8,9\n1,2,3,4,5,6,_,7,8,9\n");
        assert!(
            matches!(
                s.look(),
                Look::NumberLines {
                    mag_last: false,
                    ..
                }
            ),
            "{:?}",
            s.look()
        );
        let s = sniff(b"x\n1,2,_,_,_,_\n1,2,_,_,_,_\n1,2,_,_,_,_\n1,2,_,_,_,_\n");
        assert_eq!(s.verdict(), None);
        assert!(matches!(s.look(), Look::TextLines { .. }), "{:?}", s.look());
    }

    #[test]
    fn shown_lines_are_escaped_and_cut() {
        assert_eq!(shown(b"1,2\r"), "1,2");
        assert_eq!(shown(b"a\x01b"), "a\\x01b");
        let long = vec![b'7'; 100];
        assert_eq!(shown(&long), format!("{}...", "7".repeat(EXAMPLE_CHARS)));
    }

    #[test]
    fn short_number_lines_inside_witmotion_data_do_not_make_text() {
        // Data words holding "\n1,2\n": a line of two numbers inside every frame, as a still
        // device repeats it.
        let frame = encode_witmotion_frame(0x51, [0x310a, 0x322c, 0x0a0a, 0]);
        let gyr = encode_witmotion_frame(0x52, [0x310a, 0x322c, 0x0a0a, 0]);
        let s: Vec<u8> = (0..50).flat_map(|_| [frame, gyr].concat()).collect();
        let sn = sniff(&s);
        assert_eq!(sn.verdict(), Some(Detected::Witmotion));
    }

    /// What a UART receiver at `rx_baud` reads from `bytes` sent at `tx_baud` (8N1, idle line
    /// between bytes every `gap` bytes): the wrong-baud-rate model. A byte with a broken stop
    /// bit is delivered as 0x00, as Linux does without PARMRK.
    fn at_wrong_baud(bytes: &[u8], tx_baud: f64, rx_baud: f64, gap: usize) -> Vec<u8> {
        // The line level over time, in tx bit slots.
        let mut bits = vec![true; 20];
        for (i, &b) in bytes.iter().enumerate() {
            bits.push(false);
            bits.extend((0..8).map(|k| b & (1 << k) != 0));
            bits.push(true);
            if gap > 0 && i % gap == gap - 1 {
                bits.extend([true; 7]);
            }
        }
        bits.extend([true; 20]);
        let ratio = tx_baud / rx_baud; // tx bits per rx bit
        let level = |t: f64| bits.get(t as usize).copied().unwrap_or(true);
        let mut out = Vec::new();
        let step = 1.0 / 16.0; // the receiver samples 16 times a bit
        let mut t = 0.0;
        let end = bits.len() as f64;
        while t < end {
            if level(t) {
                t += step * ratio;
                continue;
            }
            // A falling edge: sample the middle of each rx bit.
            let mut byte = 0u8;
            for k in 0..8 {
                if level(t + (1.5 + k as f64) * ratio) {
                    byte |= 1 << k;
                }
            }
            let stop = level(t + 9.5 * ratio);
            out.push(if stop { byte } else { 0 });
            t += 9.5 * ratio;
            // Wait for the line to go idle (high) again before the next start bit.
            while t < end && !level(t) {
                t += step * ratio;
            }
        }
        out
    }

    #[test]
    fn mavlink_is_decided_on_the_third_frame_in_a_row() {
        use crate::wire::mavlink::encode_v2;
        use mavlink::dialects::common::{MavMessage, HEARTBEAT_DATA, RAW_IMU_DATA};
        let hb = encode_v2(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()), 0);
        let imu = encode_v2(&MavMessage::RAW_IMU(RAW_IMU_DATA::default()), 1);
        // A torn frame first, then garbage, then frames back to back.
        let mut b = imu[5..].to_vec();
        b.extend(b"\x00\x01");
        b.extend(&hb);
        b.extend(&imu);
        let third = b.len() + imu.len();
        b.extend(&imu);
        b.extend(&hb);
        let mut s = Sniffer::new();
        assert_eq!(s.feed_until_decided(&b), third);
        assert_eq!(s.verdict(), Some(Detected::Mavlink(None)));
        let Look::Mavlink {
            frames, imus, sure, ..
        } = s.look()
        else {
            panic!("{:?}", s.look());
        };
        assert_eq!((frames, sure), (3, true));
        assert_eq!(imus, [(ImuMessage::Raw, 0)]);
    }

    #[test]
    fn wrong_baud_rates_look_like_neither_and_decide_nothing() {
        let text = text_stream("t,ax,ay,az,gx,gy,gz", 400);
        let wit = witmotion_stream(400);
        let rates = [
            9600.0, 19200.0, 38400.0, 57600.0, 115_200.0, 230_400.0, 460_800.0, 921_600.0,
        ];
        for (name, src) in [("text", &text), ("witmotion", &wit)] {
            for &tx in &rates {
                for &rx in &rates {
                    if tx == rx {
                        continue;
                    }
                    let got = at_wrong_baud(src, tx, rx, 3);
                    let s = sniff(&got);
                    assert_eq!(s.verdict(), None, "{name} sent at {tx} read at {rx}");
                    // Reading faster than sent splits every byte into several mostly empty ones
                    // (0x00, 0x80, 0xf8...); slower merges bytes. Either way: neither.
                    if got.len() as u64 >= MIN_JUDGE_BYTES {
                        assert!(
                            matches!(s.look(), Look::Neither { .. }),
                            "{name} sent at {tx} read at {rx}: {:?}",
                            s.look()
                        );
                    }
                }
            }
            // The model itself: at the right rate the bytes come through.
            assert_eq!(&at_wrong_baud(src, 115_200.0, 115_200.0, 3), src);
        }
    }

    /// A text stream: a partial first line, optional banner and noise lines, number lines of
    /// `spec`, as (bytes, field count).
    fn arb_text() -> impl Strategy<Value = (Vec<u8>, usize)> {
        let specs = prop::sample::select(vec![
            "ax,ay,az,gx,gy,gz",
            "t,ax,ay,az,gx,gy,gz",
            "t,ax,ay,az,gx,gy,gz,temp",
            "ax,ay,az,gx,gy,gz,_,_,_",
            "t,gx,gy,gz,ax,ay,az,_,_,_,temp",
            "t,ax,ay,az,gx,gy,gz,mx,my,mz",
        ]);
        (
            specs,
            prop::collection::vec(
                (any::<i16>(), any::<i16>(), -1000.0f64..1000.0, any::<u32>()),
                4..30,
            ),
            0usize..60,
            any::<bool>(),
            prop::collection::vec(0usize..30, 0..4),
            prop::sample::select(vec!["\n", "\r\n"]),
        )
            .prop_map(|(spec, rows, cut, banner, noise_at, eol)| {
                let cfg = TextConfig::parse(spec, TimeUnit::Us).expect("spec");
                let mut body = Vec::new();
                if banner {
                    body.extend_from_slice(b"MPU9250 ready\r\nax,ay,az,gx,gy,gz\r\n");
                }
                for (i, (a, b, c, t)) in rows.iter().enumerate() {
                    if noise_at.contains(&i) {
                        body.extend_from_slice(b"\x13#!\xaa\x7f\n");
                    }
                    let s = WireSample {
                        device_time_s: Some(f64::from(*t) * 1e-6),
                        acc: [f64::from(*a), f64::from(*b), *c],
                        gyr: [*c, f64::from(*a), -1.0],
                        temperature_c: Some(21.0),
                        // A slower magnetometer: a reading on some lines, `_` on the others.
                        mag: (i % 4 == 0).then_some([f64::from(*b), -1.5, 3.0]),
                    };
                    let mut line = Vec::new();
                    encode_text_line(&cfg, &s, &mut line);
                    if eol == "\r\n" {
                        line.insert(line.len() - 1, b'\r');
                    }
                    body.extend_from_slice(&line);
                }
                // Start somewhere inside the first line.
                let cut = cut.min(body.iter().position(|&b| b == b'\n').unwrap_or(0));
                (body[cut..].to_vec(), cfg.columns().len())
            })
    }

    /// A WitMotion stream: a torn first frame, pairs with other frame types and garbage.
    fn arb_witmotion() -> impl Strategy<Value = Vec<u8>> {
        (
            prop::collection::vec(
                (
                    any::<[i16; 3]>(),
                    any::<[i16; 3]>(),
                    any::<bool>(),
                    prop::collection::vec(any::<u8>(), 0..8),
                ),
                3..20,
            ),
            0usize..11,
        )
            .prop_map(|(pairs, cut)| {
                let mut s = Vec::new();
                for (i, (a, g, angle, garbage)) in pairs.iter().enumerate() {
                    // Garbage between some samples (any bytes: they may hold 0x55).
                    if i % 4 == 3 {
                        s.extend_from_slice(garbage);
                    }
                    // A 9-axis model's magnetic-field frame before some pairs.
                    if i % 3 == 1 {
                        s.extend_from_slice(&encode_witmotion_mag_frame([a[1], g[0], -9], 2500));
                    }
                    s.extend_from_slice(&encode_witmotion_pair(*a, *g, 2500));
                    if *angle {
                        s.extend_from_slice(&encode_witmotion_frame(0x53, [1, 2, 3, 0]));
                    }
                }
                s[cut..].to_vec()
            })
    }

    fn cut_feed(bytes: &[u8], cuts: &[usize]) -> (Option<Detected>, Look, u64) {
        let mut s = Sniffer::new();
        let mut rest = bytes;
        let mut at = None;
        for &c in cuts {
            let (a, b) = rest.split_at(c.min(rest.len()));
            let before = s.bytes();
            let used = s.feed_until_decided(a);
            if s.verdict().is_some() && at.is_none() {
                at = Some(before + used as u64);
            }
            s.feed(&a[used..]);
            rest = b;
        }
        let before = s.bytes();
        let used = s.feed_until_decided(rest);
        if s.verdict().is_some() && at.is_none() {
            at = Some(before + used as u64);
        }
        s.feed(&rest[used..]);
        (s.verdict(), s.look(), at.unwrap_or(0))
    }

    /// MAVLink frames (v1 and v2, IMU and other messages) after a torn frame and garbage.
    fn arb_mavlink() -> impl Strategy<Value = Vec<u8>> {
        use crate::wire::mavlink::{encode_v1, encode_v2};
        use mavlink::dialects::common::{MavMessage, ATTITUDE_DATA, RAW_IMU_DATA};
        (
            prop::collection::vec((any::<[i16; 3]>(), any::<bool>(), any::<bool>()), 6..20),
            0usize..30,
            prop::collection::vec(
                any::<u8>().prop_filter("no start byte", |b| *b < 0xFD),
                0..9,
            ),
        )
            .prop_map(|(rows, cut, garbage)| {
                let mut s = Vec::new();
                for (i, (a, v1, imu)) in rows.iter().enumerate() {
                    let msg = if *imu {
                        MavMessage::RAW_IMU(RAW_IMU_DATA {
                            xacc: a[0],
                            yacc: a[1],
                            zacc: a[2],
                            ..RAW_IMU_DATA::default()
                        })
                    } else {
                        MavMessage::ATTITUDE(ATTITUDE_DATA {
                            roll: f32::from(a[0]),
                            ..ATTITUDE_DATA::default()
                        })
                    };
                    s.extend(if *v1 {
                        encode_v1(&msg, i as u8)
                    } else {
                        encode_v2(&msg, i as u8)
                    });
                }
                // Frames enough after the torn start that a false start byte in it (whose
                // length claims up to a whole frame) is resolved, as it is on a live stream.
                let tail = encode_v2(&MavMessage::ATTITUDE(ATTITUDE_DATA::default()), 0);
                while s.len() < 2 * crate::wire::mavlink::MAX_FRAME + cut {
                    s.extend_from_slice(&tail);
                }
                let mut out = garbage;
                out.extend_from_slice(&s[cut.min(s.len())..]);
                out
            })
    }

    proptest! {
        /// A MAVLink stream is MAVLink, wherever it is cut and wherever it starts.
        #[test]
        fn mavlink_streams_are_mavlink_at_every_split(
            bytes in arb_mavlink(),
            cuts in prop::collection::vec(0usize..600, 0..6),
        ) {
            let whole = cut_feed(&bytes, &[]);
            let (verdict, look, at) = cut_feed(&bytes, &cuts);
            prop_assert_eq!((verdict, &look, at), (whole.0, &whole.1, whole.2));
            // The shortest frame is 13 bytes: past a cut of under 30, at least three of the six
            // or more whole frames follow each other, and a false start in the torn part is
            // resolved within the frames after it.
            prop_assert_eq!(whole.0, Some(Detected::Mavlink(None)));
        }

        #[test]
        fn text_streams_are_text_at_every_split(
            (stream, fields) in arb_text(),
            cuts in prop::collection::vec(0usize..80, 0..12),
        ) {
            let whole = sniff(&stream);
            let (verdict, look, at) = cut_feed(&stream, &cuts);
            prop_assert_eq!(verdict, whole.verdict());
            prop_assert_eq!(&look, &whole.look());
            // Four lines or more after the torn one, and noise lines at most three: decided,
            // and on the right count.
            prop_assert_eq!(verdict, Some(Detected::TextLines { fields }));
            prop_assert!(at > 0 && at <= stream.len() as u64);
            prop_assert_eq!(at, cut_feed(&stream, &[]).2);
        }

        #[test]
        fn witmotion_streams_are_witmotion_at_every_split(
            stream in arb_witmotion(),
            cuts in prop::collection::vec(0usize..40, 0..12),
        ) {
            let whole = sniff(&stream);
            let (verdict, look, at) = cut_feed(&stream, &cuts);
            prop_assert_eq!(verdict, whole.verdict());
            prop_assert_eq!(&look, &whole.look());
            prop_assert_eq!(verdict, Some(Detected::Witmotion));
            prop_assert_eq!(at, cut_feed(&stream, &[]).2);
        }

        /// Random bytes of any value never decide, whatever the split.
        #[test]
        fn random_bytes_decide_nothing(
            bytes in prop::collection::vec(any::<u8>(), 0..4000),
            cuts in prop::collection::vec(0usize..200, 0..8),
        ) {
            let (verdict, look, _) = cut_feed(&bytes, &cuts);
            prop_assert_eq!(verdict, None);
            prop_assert_eq!(look, sniff(&bytes).look());
        }

        /// Bytes rich in frame starts, types and newlines and digits: still never a verdict
        /// (the text needs three lines of six numbers, the frames three checksums in a row).
        #[test]
        fn adversarial_bytes_decide_nothing(
            bytes in prop::collection::vec(
                prop_oneof![
                    3 => any::<u8>(),
                    1 => Just(SYNC),
                    1 => prop::sample::select(vec![0x50u8, 0x51, 0x52, 0x53]),
                    1 => prop::sample::select(b"0123456789,\n-.".to_vec()),
                ],
                0..3000,
            ),
        ) {
            prop_assert_eq!(sniff(&bytes).verdict(), None);
        }

        /// Text first and WitMotion after it (or the other way round): the first format to show
        /// its evidence wins, and the verdict never flips.
        #[test]
        fn the_verdict_never_changes(
            (text, fields) in arb_text(),
            wit in arb_witmotion(),
        ) {
            let mut s = Sniffer::new();
            s.feed(&text);
            s.feed(&wit);
            prop_assert_eq!(s.verdict(), Some(Detected::TextLines { fields }));
            let mut s = Sniffer::new();
            s.feed(&wit);
            s.feed(&text);
            prop_assert_eq!(s.verdict(), Some(Detected::Witmotion));
        }
    }
}
