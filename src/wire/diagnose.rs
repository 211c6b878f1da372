//! Why bytes decode to nothing, in plain words, with the option to try: the wire format read
//! against what the [`Sniffer`] saw in the bytes.
//!
//! [`Diagnosis`] is pure data with its wording; when to say it (how long to wait, how often to
//! repeat) is the recorder's business. The wording names command-line options (`--format`,
//! `--columns`, `--baud`), as the recorder's other errors do.
//!
//! | decoding as | the bytes look like | finding and advice |
//! |---|---|---|
//! | witmotion | text lines of N numbers | `the stream looks like text lines (N numbers a line): try --format text --columns ...` |
//! | text | WitMotion frames | `the stream looks like WitMotion frames: try --format witmotion` |
//! | text | lines of N numbers, M columns | `a line has N numbers but --columns names M: <the line>` |
//! | any | neither (a wrong baud rate) | `the bytes look like neither text nor binary frames (97% unprintable): try another --baud (9600, ...)` |
//! | witmotion | frames, no 0x51 + 0x52 pair | `WitMotion frames arrive (types 0x53), but no 0x51 + 0x52 pair: turn on ...` |
//! | text | text, no line of numbers | `a line has a field that is not a number: <the line>` |
//! | text, witmotion | MAVLink frames | `the stream looks like MAVLink frames: try --format mavlink` |
//! | mavlink, auto | MAVLink frames, no IMU message | `MAVLink frames arrive (HEARTBEAT (3), ...), but no IMU message: ask the autopilot for them: --mavlink-rate 200` |
//! | mavlink | IMU messages of another IMU | `MAVLink IMU messages arrive (SCALED_IMU2), but none of IMU 0: try --imu-index 1` |

use std::fmt;

use super::decode::DecodeStats;
use super::factory::WireFormat;
use super::mavlink::{ImuMessage, MavlinkConfig};
use super::sniff::{Look, Sniffer, MIN_FIELDS, TEXT_LINES_NEEDED};
use super::text::MAX_LINE_BYTES;

/// Baud rates to suggest when the bytes fit no format.
pub const COMMON_BAUDS: &str = "9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600";

// The wording keeps a finding and an advice within about 79 characters where it can (the
// terminal display shows each on a line of its own); only a quoted line may make one longer.

/// What was decoding the bytes.
#[derive(Debug, Clone, PartialEq)]
enum Reading {
    Text {
        spec: String,
        columns: usize,
    },
    Witmotion,
    Mavlink(MavlinkConfig),
    /// `--format auto`, not decided yet.
    Auto {
        spec: String,
        columns: usize,
        mavlink: MavlinkConfig,
    },
}

impl Reading {
    /// The IMU followed, when MAVLink is read (or may be: `auto`).
    fn mavlink(&self) -> Option<&MavlinkConfig> {
        match self {
            Reading::Mavlink(c) | Reading::Auto { mavlink: c, .. } => Some(c),
            _ => None,
        }
    }
}

/// `RAW_IMU of IMU 1`, `SCALED_IMU2`.
fn imu_names(imus: &[(ImuMessage, u8)]) -> String {
    let names: Vec<String> = imus
        .iter()
        .map(|(k, i)| match k {
            ImuMessage::Scaled => k.name_for(*i),
            _ => format!("{k} of IMU {i}"),
        })
        .collect();
    names.join(", ")
}

/// Why a stream decodes to nothing; see the module docs.
///
/// ```
/// use imu_dumper::wire::diagnose::Diagnosis;
/// use imu_dumper::wire::sniff::Sniffer;
/// use imu_dumper::wire::{decoder, WireFormat, WitmotionConfig};
/// let format = WireFormat::Witmotion(WitmotionConfig::default());
/// // Lines whose first number rises: a device clock.
/// let bytes: String = (10..20).map(|t| format!("{t},1,2,3,4,5,6\n")).collect();
/// let mut d = decoder(&format);
/// d.feed(bytes.as_bytes(), &mut Vec::new());
/// let mut s = Sniffer::new();
/// s.feed(bytes.as_bytes());
/// let why = Diagnosis::new(&format, d.stats(), &s);
/// assert_eq!(
///     why.to_string(),
///     "the stream looks like text lines (7 numbers a line): try --format text --columns t,ax,ay,az,gx,gy,gz"
/// );
/// assert_eq!(
///     why.summary(),
///     "150 bytes received, 0 valid WitMotion frames, 0 checksum errors; the stream looked like \
///      text lines (7 numbers a line): try --format text --columns t,ax,ay,az,gx,gy,gz"
/// );
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Diagnosis {
    reading: Reading,
    stats: DecodeStats,
    frames: u64,
    mav_frames: u64,
    look: Look,
}

impl Diagnosis {
    /// The diagnosis of bytes read as `format` (for `--format auto`, the format it chose, if
    /// it chose one), with the decoder's counters and a sniffer that saw the bytes in question.
    pub fn new(format: &WireFormat, stats: &DecodeStats, sniffer: &Sniffer) -> Diagnosis {
        let reading = match format {
            WireFormat::Text(c) => Reading::Text {
                spec: c.to_string(),
                columns: c.columns().len(),
            },
            WireFormat::Witmotion(_) => Reading::Witmotion,
            WireFormat::Mavlink(c) => Reading::Mavlink(*c),
            WireFormat::Auto(c) => Reading::Auto {
                spec: c.text.to_string(),
                columns: c.text.columns().len(),
                mavlink: c.mavlink,
            },
        };
        Diagnosis {
            reading,
            stats: stats.clone(),
            frames: sniffer.frames(),
            mav_frames: sniffer.mavlink_frames(),
            look: sniffer.look(),
        }
    }

    /// What the bytes look like to the sniffer.
    pub fn look(&self) -> &Look {
        &self.look
    }

    /// What is wrong, in the present tense ("the stream looks like WitMotion frames").
    pub fn finding(&self) -> String {
        self.finding_in(false)
    }

    /// What to do about it ("try --format witmotion"), when there is something to do.
    pub fn advice(&self) -> Option<String> {
        // Placeholders in the last three fields are a magnetometer's (the sniffer marks them);
        // other fields beyond the IMU's are not guessed at.
        let suggest = |fields: usize, rising: bool, mag_last: bool| {
            let (imu, mag) = match fields.checked_sub(3) {
                Some(imu) if mag_last && imu >= MIN_FIELDS => (imu, ",mx,my,mz"),
                _ => (fields, ""),
            };
            let (named, rest) = if rising && imu > MIN_FIELDS {
                ("t,ax,ay,az,gx,gy,gz", imu - MIN_FIELDS - 1)
            } else {
                ("ax,ay,az,gx,gy,gz", imu.saturating_sub(MIN_FIELDS))
            };
            format!("{named}{}{mag}", ",_".repeat(rest))
        };
        let too_few = "a sample needs at least 6 numbers a line (ax, ay, az, gx, gy, gz): \
                       check what the device prints";
        Some(match (&self.reading, &self.look) {
            (_, Look::Nothing) => {
                "check that the IMU is powered and streaming, and that --port names it".into()
            }
            (_, Look::TooFew { .. }) => return None,
            (
                Reading::Text { columns, .. },
                Look::NumberLines {
                    fields,
                    first_rising,
                    mag_last,
                    ..
                },
            ) => {
                if fields == columns {
                    return None;
                }
                if *fields < MIN_FIELDS {
                    too_few.into()
                } else {
                    format!(
                        "name {fields} columns in the order the device prints them, e.g. \
                         --columns {}",
                        suggest(*fields, *first_rising, *mag_last)
                    )
                }
            }
            (
                Reading::Witmotion | Reading::Mavlink(_),
                Look::NumberLines {
                    fields,
                    first_rising,
                    mag_last,
                    ..
                },
            ) => {
                if *fields < MIN_FIELDS {
                    format!("try --format text; {too_few}")
                } else {
                    format!(
                        "try --format text --columns {}",
                        suggest(*fields, *first_rising, *mag_last)
                    )
                }
            }
            (
                Reading::Auto { .. },
                Look::NumberLines {
                    fields,
                    first_rising,
                    mag_last,
                    ..
                },
            ) => {
                if *fields < MIN_FIELDS {
                    too_few.into()
                } else {
                    format!(
                        "--format auto chooses text after {TEXT_LINES_NEEDED} such lines; or \
                         pass --format text --columns {}",
                        suggest(*fields, *first_rising, *mag_last)
                    )
                }
            }
            (Reading::Witmotion, Look::Witmotion { pairs: 0, .. }) => {
                "turn on its acceleration (0x51) and angular-rate (0x52) outputs (WitMotion's \
                 software)"
                    .into()
            }
            (Reading::Witmotion, Look::Witmotion { .. }) => return None,
            (_, Look::Witmotion { .. }) => "try --format witmotion".into(),
            (r, Look::Mavlink { imus, sure, .. }) => match r.mavlink() {
                Some(_) if imus.is_empty() && (*sure || matches!(r, Reading::Mavlink(_))) => {
                    "ask the autopilot for them: --mavlink-rate 200".into()
                }
                Some(c) if !imus.is_empty() => {
                    let (kind, index) = imus[0];
                    let mut a = String::from("try");
                    if index != c.imu_index {
                        a.push_str(&format!(" --imu-index {index}"));
                    }
                    if c.message.is_some_and(|m| m != kind) {
                        a.push_str(&format!(" --mavlink-message {kind}"));
                    }
                    if a == "try" {
                        return None;
                    }
                    a
                }
                _ => "try --format mavlink".into(),
            },
            (Reading::Text { .. }, Look::TextLines { .. }) => {
                "the device must print numbers separated by commas, semicolons, spaces or tabs, \
                 one sample a line; `_` in --columns skips a field that is not a number"
                    .into()
            }
            (_, Look::TextLines { .. }) => {
                "for numbers among other text, try --format text with a `_` in --columns for \
                 each field to skip"
                    .into()
            }
            (_, Look::LongLines { .. }) => {
                format!("print at most {MAX_LINE_BYTES} bytes a line: fewer digits or fields")
            }
            (_, Look::Neither { .. }) => format!("try another --baud ({COMMON_BAUDS})"),
        })
    }

    /// What the decoder made of the bytes, counted ("48,213 bytes received, 0 valid WitMotion
    /// frames, 1,203 checksum errors").
    pub fn counts(&self) -> String {
        let s = &self.stats;
        if s.bytes == 0 {
            return "no byte received".into();
        }
        let bytes = grouped(s.bytes);
        match &self.reading {
            Reading::Witmotion => format!(
                "{bytes} bytes received, {} valid WitMotion frames, {} checksum errors",
                grouped(self.frames),
                grouped(s.checksum_errors)
            ),
            Reading::Text { spec, .. } => {
                let mut out = format!(
                    "{bytes} bytes received, {} lines that were not a sample of --columns {spec}",
                    grouped(s.skipped_lines)
                );
                if s.overlong_lines > 0 {
                    out.push_str(&format!(", {} lines too long", grouped(s.overlong_lines)));
                }
                out
            }
            Reading::Mavlink(c) => format!(
                "{bytes} bytes received, {} valid MAVLink frames, {} checksum errors, no IMU \
                 message of IMU {}",
                grouped(self.mav_frames),
                grouped(s.checksum_errors),
                c.imu_index
            ),
            Reading::Auto { .. } => {
                format!("{bytes} bytes received, wire format not recognised (--format auto)")
            }
        }
    }

    /// The whole story after the fact, for the stop message: counts, finding (past tense) and
    /// advice.
    pub fn summary(&self) -> String {
        if self.stats.bytes == 0 {
            return "no byte was received: check that the IMU is powered and streaming, and \
                    that --port names it"
                .into();
        }
        let mut out = format!("{}; {}", self.counts(), self.finding_in(true));
        if let Some(a) = self.advice() {
            out.push_str(": ");
            out.push_str(&a);
        }
        out
    }

    fn finding_in(&self, past: bool) -> String {
        let [looks, look, has, is, arrive] = if past {
            ["looked", "looked", "had", "was", "arrived"]
        } else {
            ["looks", "look", "has", "is", "arrive"]
        };
        match (&self.reading, &self.look) {
            (_, Look::Nothing) => {
                if past {
                    "no byte arrived".into()
                } else {
                    "no byte has arrived".into()
                }
            }
            (_, Look::TooFew { bytes }) => {
                if past {
                    format!("only {bytes} bytes arrived, too few to tell what they were")
                } else {
                    format!("only {bytes} bytes so far, too few to tell what they are")
                }
            }
            (
                Reading::Text { columns, spec },
                Look::NumberLines {
                    fields, example, ..
                },
            ) => {
                if fields == columns {
                    format!(
                        "lines of {fields} numbers {arrive}, but none {is} a sample of \
                         --columns {spec}: `{example}`"
                    )
                } else {
                    format!(
                        "a line {has} {fields} numbers but --columns names {columns}: `{example}`"
                    )
                }
            }
            (_, Look::NumberLines { fields, .. }) => {
                format!("the stream {looks} like text lines ({fields} numbers a line)")
            }
            (Reading::Witmotion, Look::Witmotion { pairs, types, .. }) => {
                let types: Vec<String> = types.iter().map(|t| format!("0x{t:02x}")).collect();
                if *pairs == 0 {
                    format!(
                        "WitMotion frames {arrive} (types {}), but no 0x51 + 0x52 pair",
                        types.join(", ")
                    )
                } else {
                    format!(
                        "WitMotion frames {arrive} (types {}), but no sample {is} decoded",
                        types.join(", ")
                    )
                }
            }
            (_, Look::Witmotion { .. }) => format!("the stream {looks} like WitMotion frames"),
            (
                r,
                Look::Mavlink {
                    messages,
                    imus,
                    sure,
                    ..
                },
            ) => match r.mavlink() {
                Some(_) if imus.is_empty() && (*sure || matches!(r, Reading::Mavlink(_))) => {
                    let shown: Vec<&str> = messages.iter().take(4).map(String::as_str).collect();
                    format!(
                        "MAVLink frames {arrive} ({}), but no IMU message",
                        shown.join(", ")
                    )
                }
                Some(c) if !imus.is_empty() => {
                    let which = match c.message {
                        Some(m) => m.name_for(c.imu_index),
                        None => format!("IMU {}", c.imu_index),
                    };
                    format!(
                        "MAVLink IMU messages {arrive} ({}), but none of {which}",
                        imu_names(imus)
                    )
                }
                _ => format!("the stream {looks} like MAVLink frames"),
            },
            (
                Reading::Text { columns, .. },
                Look::TextLines {
                    example, fields, ..
                },
            ) => {
                if fields != columns {
                    format!(
                        "a line {has} {fields} fields but --columns names {columns}: `{example}`"
                    )
                } else {
                    format!("a line {has} a field that {is} not a number: `{example}`")
                }
            }
            (_, Look::TextLines { example, .. }) => {
                format!(
                    "the stream {looks} like text, but no line {is} a line of numbers: `{example}`"
                )
            }
            (_, Look::LongLines { lines }) => {
                format!(
                    "{} text lines {arrive}, longer than the {MAX_LINE_BYTES} bytes a line may \
                     hold",
                    grouped(*lines)
                )
            }
            (
                _,
                Look::Neither {
                    bytes,
                    outside_printable_pct,
                    line_ends,
                },
            ) => {
                let mut why = if *outside_printable_pct >= 10.0 {
                    format!("{outside_printable_pct:.0}% unprintable")
                } else if !line_ends {
                    format!("no line end in {} bytes", grouped(*bytes))
                } else {
                    "no line of numbers".to_owned()
                };
                if self.frames > 0 {
                    why.push_str(&format!(", {} stray frames", self.frames));
                }
                format!("the bytes {look} like neither text nor binary frames ({why})")
            }
        }
    }
}

/// The finding and, when there is one, the advice: `finding: advice`.
impl fmt::Display for Diagnosis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.finding())?;
        if let Some(a) = self.advice() {
            write!(f, ": {a}")?;
        }
        Ok(())
    }
}

/// `48213` as `48,213`.
pub fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::text::{TextConfig, TimeUnit};
    use crate::wire::witmotion::{encode_witmotion_frame, encode_witmotion_pair};
    use crate::wire::{decoder, AutoConfig, WitmotionConfig};

    fn text(spec: &str) -> WireFormat {
        WireFormat::Text(TextConfig::parse(spec, TimeUnit::Us).expect("spec"))
    }

    fn wit() -> WireFormat {
        WireFormat::Witmotion(WitmotionConfig::default())
    }

    fn diagnose(format: &WireFormat, bytes: &[u8]) -> Diagnosis {
        let mut d = decoder(format);
        let mut out = Vec::new();
        d.feed(bytes, &mut out);
        assert!(out.is_empty(), "the case must decode to nothing");
        let mut s = Sniffer::new();
        s.feed(bytes);
        Diagnosis::new(format, d.stats(), &s)
    }

    fn lines(n: usize, f: impl Fn(usize) -> String) -> Vec<u8> {
        (0..n).flat_map(|i| (f(i) + "\r\n").into_bytes()).collect()
    }

    /// A flight controller's stream: heartbeats and attitude, and SCALED_IMU2 when `imu`.
    fn mavlink_stream(imu: bool) -> Vec<u8> {
        use crate::wire::mavlink::encode_v2;
        use mavlink::dialects::common::{
            MavMessage, ATTITUDE_DATA, HEARTBEAT_DATA, SCALED_IMU2_DATA,
        };
        let mut b = Vec::new();
        for k in 0..20u8 {
            b.extend(encode_v2(
                &MavMessage::ATTITUDE(ATTITUDE_DATA::default()),
                k,
            ));
            if k % 10 == 0 {
                b.extend(encode_v2(
                    &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
                    k,
                ));
            }
            if imu {
                b.extend(encode_v2(
                    &MavMessage::SCALED_IMU2(SCALED_IMU2_DATA::default()),
                    k,
                ));
            }
        }
        b
    }

    #[test]
    fn mavlink_without_the_imu_followed() {
        use crate::wire::mavlink::MavlinkConfig;
        let mav = WireFormat::Mavlink(MavlinkConfig::default());
        let d = diagnose(&mav, &mavlink_stream(false));
        assert_eq!(
            d.to_string(),
            "MAVLink frames arrive (ATTITUDE (20), HEARTBEAT (2)), but no IMU message: ask the \
             autopilot for them: --mavlink-rate 200"
        );
        assert!(
            d.counts().contains("22 valid MAVLink frames"),
            "{}",
            d.counts()
        );
        let d = diagnose(&mav, &mavlink_stream(true));
        assert_eq!(
            d.to_string(),
            "MAVLink IMU messages arrive (SCALED_IMU2), but none of IMU 0: try --imu-index 1"
        );
        // Read as another format, or not recognised yet by auto: try MAVLink.
        for f in [wit(), text("ax,ay,az,gx,gy,gz")] {
            assert_eq!(
                diagnose(&f, &mavlink_stream(false)).to_string(),
                "the stream looks like MAVLink frames: try --format mavlink"
            );
        }
        let auto = WireFormat::Auto(AutoConfig::new(
            TextConfig::parse("ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("spec"),
        ));
        assert!(
            diagnose(&auto, &mavlink_stream(false))
                .to_string()
                .ends_with("but no IMU message: ask the autopilot for them: --mavlink-rate 200"),
            "auto has chosen MAVLink and waits for an IMU message"
        );
    }

    #[test]
    fn text_read_as_witmotion() {
        let b = lines(50, |i| format!("{},{i},-3,16384,1,2,3", 1000 * i));
        let d = diagnose(&wit(), &b);
        assert_eq!(
            d.to_string(),
            "the stream looks like text lines (7 numbers a line): try --format text --columns \
             t,ax,ay,az,gx,gy,gz"
        );
        assert!(d.summary().starts_with("1,"), "{}", d.summary());
        assert!(d
            .summary()
            .contains("bytes received, 0 valid WitMotion frames"));
        assert!(d.summary().contains("; the stream looked like text lines"));
        // Nine numbers without a clock: the columns say so.
        let b = lines(50, |i| format!("{},-3,16384,1,2,3,7,8,9", i % 4));
        let d = diagnose(&wit(), &b);
        assert_eq!(
            d.advice().as_deref(),
            Some("try --format text --columns ax,ay,az,gx,gy,gz,_,_,_")
        );
    }

    #[test]
    fn witmotion_read_as_text() {
        let b: Vec<u8> = (0..40)
            .flat_map(|k| encode_witmotion_pair([k, 1, 2048], [3, -k, 5], 2400))
            .collect();
        let d = diagnose(&text("t,ax,ay,az,gx,gy,gz"), &b);
        assert_eq!(
            d.to_string(),
            "the stream looks like WitMotion frames: try --format witmotion"
        );
        assert!(
            d.summary().starts_with("880 bytes received, "),
            "{}",
            d.summary()
        );
    }

    #[test]
    fn a_wrong_column_count_shows_the_line() {
        let b = lines(20, |i| format!("{},{i},-3,16384,1,2,3,25.5,0", 1000 * i));
        let d = diagnose(&text("t,ax,ay,az,gx,gy,gz"), &b);
        assert_eq!(
            d.finding(),
            "a line has 9 numbers but --columns names 7: `1000,1,-3,16384,1,2,3,25.5,0`"
        );
        assert_eq!(
            d.advice().as_deref(),
            Some(
                "name 9 columns in the order the device prints them, e.g. --columns \
                 t,ax,ay,az,gx,gy,gz,_,_"
            )
        );
        assert!(
            d.summary().contains("a line had 9 numbers"),
            "{}",
            d.summary()
        );
        // Long lines are cut.
        let b = lines(5, |i| format!("{i}{}", ",123456.125".repeat(8)));
        let d = diagnose(&text("t,ax,ay,az,gx,gy,gz"), &b);
        assert!(d.finding().ends_with("...`"), "{}", d.finding());
    }

    #[test]
    fn a_magnetometer_sent_without_its_columns_is_suggested_as_mx_my_mz() {
        // A 9-axis device: a reading on every fifth line, placeholders on the others.
        let nine = |i: usize| {
            let mag = if i.is_multiple_of(5) {
                "12,-40,-310"
            } else {
                "_,_,_"
            };
            format!("{},{i},-3,16384,1,2,3,{mag}", 1000 * i)
        };
        let d = diagnose(&text("t,ax,ay,az,gx,gy,gz"), &lines(20, nine));
        assert_eq!(
            d.finding(),
            "a line has 10 numbers but --columns names 7: `1000,1,-3,16384,1,2,3,_,_,_`"
        );
        assert_eq!(
            d.advice().as_deref(),
            Some(
                "name 10 columns in the order the device prints them, e.g. --columns \
                 t,ax,ay,az,gx,gy,gz,mx,my,mz"
            )
        );
        // Read as WitMotion: text, with the magnetometer's columns.
        assert_eq!(
            diagnose(&wit(), &lines(20, nine)).advice().as_deref(),
            Some("try --format text --columns t,ax,ay,az,gx,gy,gz,mx,my,mz")
        );
        // Ten numbers on every line say nothing of a magnetometer: no guess.
        let ten = lines(20, |i| {
            format!("{},{i},-3,16384,1,2,3,12,-40,-310", 1000 * i)
        });
        assert_eq!(
            diagnose(&text("t,ax,ay,az,gx,gy,gz"), &ten)
                .advice()
                .as_deref(),
            Some(
                "name 10 columns in the order the device prints them, e.g. --columns \
                 t,ax,ay,az,gx,gy,gz,_,_,_"
            )
        );
    }

    #[test]
    fn garbage_asks_for_another_baud_rate() {
        let b: Vec<u8> = (0..3000u32)
            .map(|i| [0x00, 0x80, 0xf8, 0xe0, 0xfe][i as usize % 5] ^ (i % 3) as u8)
            .collect();
        for f in [wit(), text("ax,ay,az,gx,gy,gz")] {
            let d = diagnose(&f, &b);
            assert!(
                d.finding()
                    == "the bytes look like neither text nor binary frames (100% unprintable)",
                "{}",
                d.finding()
            );
            assert_eq!(
                d.advice().as_deref(),
                Some(
                    "try another --baud (9600, 19200, 38400, 57600, 115200, 230400, 460800, \
                     921600)"
                )
            );
            assert!(d.finding().len() < 80 && d.advice().unwrap_or_default().len() < 80);
        }
    }

    #[test]
    fn witmotion_without_pairs_and_text_without_numbers() {
        let b: Vec<u8> = (0..30)
            .flat_map(|k| encode_witmotion_frame(0x53, [k, 0, 0, 0]))
            .collect();
        let d = diagnose(&wit(), &b);
        assert_eq!(
            d.to_string(),
            "WitMotion frames arrive (types 0x53), but no 0x51 + 0x52 pair: turn on its \
             acceleration (0x51) and angular-rate (0x52) outputs (WitMotion's software)"
        );
        let b = lines(10, |i| format!("ax={i} ay=2 az=3 gx=4 gy=5 gz=6 t={i}"));
        let d = diagnose(&text("t,ax,ay,az,gx,gy,gz"), &b);
        assert_eq!(
            d.finding(),
            "a line has a field that is not a number: `ax=1 ay=2 az=3 gx=4 gy=5 gz=6 t=1`"
        );
        let d = diagnose(&text("ax,ay,az,gx,gy,gz"), &b);
        assert!(d
            .finding()
            .starts_with("a line has 7 fields but --columns names 6"));
    }

    #[test]
    fn auto_undecided_and_nothing_at_all() {
        let auto = WireFormat::Auto(AutoConfig::new(
            TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("spec"),
        ));
        let b = lines(10, |i| format!("{i},2,3"));
        let d = diagnose(&auto, &b);
        assert_eq!(
            d.to_string(),
            "the stream looks like text lines (3 numbers a line): a sample needs at least 6 \
             numbers a line (ax, ay, az, gx, gy, gz): check what the device prints"
        );
        assert!(d
            .summary()
            .contains("wire format not recognised (--format auto)"));
        let d = diagnose(&auto, b"");
        assert_eq!(
            d.summary(),
            "no byte was received: check that the IMU is powered and streaming, and that \
             --port names it"
        );
        let d = diagnose(&auto, b"\x00\x01");
        assert_eq!(
            d.finding(),
            "only 2 bytes so far, too few to tell what they are"
        );
    }

    #[test]
    fn overlong_lines_are_named() {
        let b = lines(8, |i| format!("{i}{}", ",1234.5678".repeat(30)));
        let d = diagnose(&text("t,ax,ay,az,gx,gy,gz"), &b);
        assert_eq!(
            d.to_string(),
            "7 text lines arrive, longer than the 256 bytes a line may hold: print at most 256 \
             bytes a line: fewer digits or fields"
        );
        assert!(
            d.summary().contains(", 8 lines too long;"),
            "{}",
            d.summary()
        );
    }

    #[test]
    fn numbers_are_grouped_by_thousands() {
        assert_eq!(grouped(0), "0");
        assert_eq!(grouped(999), "999");
        assert_eq!(grouped(1000), "1,000");
        assert_eq!(grouped(48_213), "48,213");
        assert_eq!(grouped(1_234_567), "1,234,567");
    }
}
