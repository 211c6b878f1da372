//! Whether the wire settings fit the bytes, said while the person waits: a pure state machine
//! fed each read's bytes, its receive time and how many samples the decoder made of it.
//!
//! # What it says, and when
//!
//! - [`WireNotice::Chosen`] once, when `--format auto` has recognised the format (before the
//!   first sample of it).
//! - [`WireNotice::NoSamples`] when bytes have been arriving for [`FIRST_REPORT_S`] without a
//!   single sample (measured from the receive time of the first read that gave none), with the
//!   [`Diagnosis`] of those bytes; again while it persists, after 10, 20, 40 s and then every
//!   [`MAX_REPEAT_S`]. A read that gives nothing, followed by a pause and then samples (a
//!   banner, then a sketch that waits before streaming) is no trouble: only a read that still
//!   gives nothing after [`FIRST_REPORT_S`] is.
//! - [`WireNotice::Flowing`] once when samples arrive after a `NoSamples`.
//!
//! Nothing here reads a clock or the port: times are passed in (seconds on the recorder's
//! monotonic clock), so the pacing is tested without waiting. Only the bytes of the current
//! stretch without samples are sniffed, so a healthy stream costs next to nothing.

use crate::recorder::link::LinkNotice;
use crate::wire::sniff::Sniffer;
use crate::wire::{DecodeStats, Decoder, Detected, Diagnosis, WireFormat};

/// Seconds of bytes without a sample before the first diagnosis.
pub const FIRST_REPORT_S: f64 = 1.0;
/// The first gap between repeats; each gap doubles up to [`MAX_REPEAT_S`].
pub const FIRST_REPEAT_S: f64 = 10.0;
/// The longest gap between repeats.
pub const MAX_REPEAT_S: f64 = 60.0;

/// What the recorder tells the person about the wire.
#[derive(Debug, Clone, PartialEq)]
pub enum WireNotice {
    /// `--format auto` chose `format` (what it recognised: `detected`).
    Chosen {
        detected: Detected,
        format: WireFormat,
    },
    /// Bytes have arrived for `for_s` seconds (`bytes` of them) and none became a sample.
    NoSamples {
        diagnosis: Diagnosis,
        for_s: f64,
        bytes: u64,
        /// Whether this repeats an earlier notice of the same stretch.
        repeat: bool,
    },
    /// Samples arrive again, `after_s` seconds after the stretch without them began.
    Flowing { after_s: f64 },
    /// What the MAVLink link says: the rate request and its answer, the rate received, other
    /// IMU messages ([`crate::recorder::link`]).
    Link(LinkNotice),
}

/// The state machine; see the module docs.
#[derive(Debug, Clone)]
pub struct WireCheck {
    /// The format read: as configured, then, for `auto`, the one chosen.
    format: WireFormat,
    chosen_said: bool,
    /// The bytes of the current stretch without samples.
    sniffer: Sniffer,
    /// Receive time of the first read of that stretch.
    quiet_since: Option<f64>,
    /// When the last `NoSamples` of the stretch was said, and how many were.
    said: Option<(f64, u32)>,
}

impl WireCheck {
    /// A check of bytes read as `format`.
    pub fn new(format: WireFormat) -> Self {
        Self {
            format,
            chosen_said: false,
            sniffer: Sniffer::new(),
            quiet_since: None,
            said: None,
        }
    }

    /// The format read (for `auto`: the one chosen, once chosen).
    pub fn format(&self) -> &WireFormat {
        &self.format
    }

    /// One read: `bytes` received at `now_s`, after `decoder` was fed them and gave `decoded`
    /// samples. Returns what to tell, in order (usually nothing).
    pub fn observe(
        &mut self,
        now_s: f64,
        bytes: &[u8],
        decoded: usize,
        decoder: &dyn Decoder,
    ) -> Vec<WireNotice> {
        let mut out = Vec::new();
        if !self.chosen_said {
            if let Some(d) = decoder.detected() {
                self.chosen_said = true;
                self.format = self.format.resolve(d);
                out.push(WireNotice::Chosen {
                    detected: d,
                    format: self.format.clone(),
                });
            }
        }
        if decoded > 0 {
            if let (Some(since), Some(_)) = (self.quiet_since, self.said) {
                out.push(WireNotice::Flowing {
                    after_s: now_s - since,
                });
            }
            self.quiet_since = None;
            self.said = None;
            if self.sniffer.bytes() > 0 {
                self.sniffer = Sniffer::new();
            }
            return out;
        }
        let since = *self.quiet_since.get_or_insert(now_s);
        self.sniffer.feed(bytes);
        let due = match self.said {
            None => now_s - since >= FIRST_REPORT_S,
            Some((at, n)) => now_s - at >= repeat_gap(n),
        };
        if due {
            let n = self.said.map_or(0, |(_, n)| n);
            self.said = Some((now_s, n + 1));
            out.push(WireNotice::NoSamples {
                diagnosis: Diagnosis::new(&self.format, decoder.stats(), &self.sniffer),
                for_s: now_s - since,
                bytes: self.sniffer.bytes(),
                repeat: n > 0,
            });
        }
        out
    }

    /// The diagnosis of everything since the last sample (the whole stream when there was
    /// none), for the stop with nothing recorded.
    pub fn diagnosis(&self, stats: &DecodeStats) -> Diagnosis {
        Diagnosis::new(&self.format, stats, &self.sniffer)
    }
}

/// The gap after the `n`-th notice (1-based): 10, 20, 40, then 60 s.
fn repeat_gap(n: u32) -> f64 {
    (FIRST_REPEAT_S * 2f64.powi(n.saturating_sub(1).min(8) as i32)).min(MAX_REPEAT_S)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::text::{encode_text_line, TextConfig, TimeUnit};
    use crate::wire::{decoder, AutoConfig, WireSample, WitmotionConfig};

    fn text_line(k: usize) -> Vec<u8> {
        let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("spec");
        let mut out = Vec::new();
        let s = WireSample {
            device_time_s: Some(k as f64 * 0.005),
            acc: [1.0, 2.0, 3.0],
            gyr: [4.0, 5.0, k as f64],
            temperature_c: None,
            mag: None,
        };
        encode_text_line(&cfg, &s, &mut out);
        out
    }

    /// Feed `reads` (time, bytes) through a decoder of `format` and the check.
    fn drive(format: WireFormat, reads: &[(f64, Vec<u8>)]) -> Vec<(f64, WireNotice)> {
        let mut d = decoder(&format);
        let mut c = WireCheck::new(format);
        let mut said = Vec::new();
        for (t, b) in reads {
            let mut out = Vec::new();
            d.feed(b, &mut out);
            for n in c.observe(*t, b, out.len(), d.as_ref()) {
                said.push((*t, n));
            }
        }
        said
    }

    /// 20 reads a second of `per_read` lines from `start_s` to `end_s`.
    fn text_reads(start_s: f64, end_s: f64, per_read: usize) -> Vec<(f64, Vec<u8>)> {
        let mut k = 0;
        let mut reads = Vec::new();
        let mut t = start_s;
        while t < end_s {
            let mut b = Vec::new();
            for _ in 0..per_read {
                b.extend(text_line(k));
                k += 1;
            }
            reads.push((t, b));
            t += 0.05;
        }
        reads
    }

    #[test]
    fn text_read_as_witmotion_is_said_after_a_second_then_repeated_sparingly() {
        let said = drive(
            WireFormat::Witmotion(WitmotionConfig::default()),
            &text_reads(0.0, 200.0, 10),
        );
        let times: Vec<f64> = said.iter().map(|(t, _)| *t).collect();
        // First within 1.05 s of the first bytes; then 10, 20, 40, 60, 60 s apart.
        assert!((1.0..1.06).contains(&times[0]), "{times:?}");
        let gaps: Vec<f64> = times.windows(2).map(|w| (w[1] - w[0]).round()).collect();
        assert_eq!(gaps, [10.0, 20.0, 40.0, 60.0, 60.0], "{times:?}");
        let WireNotice::NoSamples {
            diagnosis,
            for_s,
            repeat,
            ..
        } = &said[0].1
        else {
            panic!("{said:?}");
        };
        assert!(!repeat && (1.0..1.06).contains(for_s));
        assert_eq!(
            diagnosis.to_string(),
            "the stream looks like text lines (7 numbers a line): try --format text --columns \
             t,ax,ay,az,gx,gy,gz"
        );
        assert!(matches!(
            said[1].1,
            WireNotice::NoSamples { repeat: true, .. }
        ));
    }

    #[test]
    fn samples_after_a_notice_are_said_once_and_a_healthy_stream_is_quiet() {
        let text =
            WireFormat::Text(TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("spec"));
        // A banner for 3 s, then lines.
        let mut reads: Vec<(f64, Vec<u8>)> = (0..60)
            .map(|i| (i as f64 * 0.05, b"Calibrating...\r\n".to_vec()))
            .collect();
        reads.extend(text_reads(3.0, 6.0, 5));
        let said = drive(text.clone(), &reads);
        assert_eq!(said.len(), 2, "{said:?}");
        assert!(matches!(said[0].1, WireNotice::NoSamples { .. }));
        let (t, WireNotice::Flowing { after_s }) = &said[1] else {
            panic!("{said:?}");
        };
        assert_eq!(*t, 3.0);
        assert!((after_s - 3.0).abs() < 1e-9);
        // Lines torn across reads (every other read without a newline) never trouble it.
        let mut torn = Vec::new();
        for (i, (t, b)) in text_reads(0.0, 30.0, 1).into_iter().enumerate() {
            let (a, z) = b.split_at(if i % 2 == 0 { 5 } else { 0 });
            torn.push((t, a.to_vec()));
            torn.push((t + 0.01, z.to_vec()));
        }
        assert_eq!(drive(text.clone(), &torn), vec![]);
        // A banner, a pause, then samples: no trouble either.
        let mut reads = vec![(0.0, b"boot\r\nready\r\n".to_vec())];
        reads.extend(text_reads(2.5, 5.0, 3));
        assert_eq!(drive(text, &reads), vec![]);
    }

    #[test]
    fn auto_says_its_choice_once_before_the_first_sample() {
        let auto = WireFormat::Auto(AutoConfig::new(
            TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("spec"),
        ));
        let said = drive(auto, &text_reads(0.0, 2.0, 1));
        assert_eq!(said.len(), 1, "{said:?}");
        let WireNotice::Chosen { detected, format } = &said[0].1 else {
            panic!("{said:?}");
        };
        assert_eq!(*detected, Detected::TextLines { fields: 7 });
        assert!(matches!(format, WireFormat::Text(_)));
        // One line a read: the fourth line decides (the first is taken for a torn one).
        assert!((said[0].0 - 0.15).abs() < 1e-9, "{said:?}");
    }

    #[test]
    fn the_stop_diagnosis_covers_the_whole_silent_stream() {
        let format = WireFormat::Witmotion(WitmotionConfig::default());
        let reads = text_reads(0.0, 0.5, 10);
        let mut d = decoder(&format);
        let mut c = WireCheck::new(format);
        for (t, b) in &reads {
            let mut out = Vec::new();
            d.feed(b, &mut out);
            assert!(c.observe(*t, b, out.len(), d.as_ref()).is_empty());
        }
        let why = c.diagnosis(d.stats());
        assert!(
            why.summary()
                .contains("the stream looked like text lines (7 numbers a line)"),
            "{}",
            why.summary()
        );
        let bytes = crate::wire::diagnose::grouped(d.stats().bytes);
        assert!(why
            .summary()
            .starts_with(&format!("{bytes} bytes received, 0 valid WitMotion frames")));
    }

    #[test]
    fn repeat_gaps() {
        let g: Vec<f64> = (1..7).map(repeat_gap).collect();
        assert_eq!(g, [10.0, 20.0, 40.0, 60.0, 60.0, 60.0]);
    }
}
