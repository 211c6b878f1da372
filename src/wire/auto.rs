//! `--format auto`: a decoder that recognises text lines, WitMotion frames or MAVLink frames from
//! the first bytes ([`sniff`](super::sniff)) and then decodes them as the explicit format would.
//!
//! # Invariants
//!
//! - Until the sniffer's verdict the bytes are held (nothing is decoded, nothing is thrown
//!   away); at the byte that completes the verdict, a decoder of the chosen format is made and
//!   fed everything held, then the rest. Decoders are split-invariant, so when the choice comes
//!   within the first [`HOLD_LIMIT`] bytes, the samples and the counters are exactly those of
//!   the explicit format's decoder fed the whole stream (with the text columns and time unit of
//!   [`AutoConfig::text`]).
//! - Memory is bounded: at most [`HOLD_LIMIT`] bytes are held. A stream still undecided beyond
//!   that drops its oldest bytes in blocks of [`HOLD_LIMIT`] / 2, so what is held depends only on
//!   how many bytes came, never on how they were cut; the counters still count every byte.
//! - The choice is made once and never changes ([`Decoder::detected`]). For MAVLink it is
//!   complete when the MAVLink decoder has chosen its IMU message: until then `detected` is
//!   `None`, so the recorder learns format and units at once, before the first sample.
//! - Before the choice, [`Decoder::name`] is `auto` and there are no nominal scales; after it,
//!   they are the chosen decoder's.

use super::decode::{DecodeStats, Decoder, Detected, WireSample};
use super::mavlink::{LinkEvent, MavlinkConfig, MavlinkDecoder};
use super::sniff::Sniffer;
use super::text::{TextConfig, TextDecoder};
use super::witmotion::{WitmotionConfig, WitmotionDecoder};

/// The most bytes held while the format is not known yet.
pub const HOLD_LIMIT: usize = 16 * 1024;
/// Bytes dropped at a time from a hold that overflows.
const HOLD_BLOCK: usize = HOLD_LIMIT / 2;

/// The options of each format `auto` may choose.
#[derive(Debug, Clone, PartialEq)]
pub struct AutoConfig {
    /// Used when the stream is text lines.
    pub text: TextConfig,
    /// Used when the stream is WitMotion frames.
    pub witmotion: WitmotionConfig,
    /// Used when the stream is MAVLink frames.
    pub mavlink: MavlinkConfig,
}

/// The decoder for `--format auto`; see the module docs.
///
/// ```
/// use imu_dumper::wire::{decoder, AutoConfig, Detected, TextConfig, TimeUnit, WireFormat};
/// # fn main() -> Result<(), imu_dumper::wire::WireConfigError> {
/// let text = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Ms)?;
/// let mut d = decoder(&WireFormat::Auto(AutoConfig::new(text)));
/// let mut out = Vec::new();
/// d.feed(b"5,6\n1000,1,2,3,4,5,6\n1010,1,2,3,4,5,6\n", &mut out);
/// assert_eq!((d.name(), out.len()), ("auto", 0));
/// d.feed(b"1020,1,2,3,4,5,6\n", &mut out);
/// assert_eq!(d.detected(), Some(Detected::TextLines { fields: 7 }));
/// // Every line the text decoder would have decoded, the held ones included.
/// assert_eq!((d.name(), out.len()), ("text", 3));
/// # Ok(())
/// # }
/// ```
pub struct AutoDecoder {
    config: AutoConfig,
    /// `None` once the choice is made.
    sniffer: Option<Sniffer>,
    /// Bytes held until the choice.
    hold: Vec<u8>,
    /// Bytes dropped from the hold.
    dropped: u64,
    chosen: Option<(Detected, Box<dyn Decoder>)>,
    stats: DecodeStats,
}

impl AutoConfig {
    /// `text`'s columns, and the other formats' defaults (WitMotion's units, MAVLink's first
    /// IMU with the first IMU message to arrive).
    pub fn new(text: TextConfig) -> AutoConfig {
        AutoConfig {
            text,
            witmotion: WitmotionConfig::default(),
            mavlink: MavlinkConfig::default(),
        }
    }
}

impl AutoDecoder {
    /// A decoder that has seen nothing yet.
    pub fn new(config: AutoConfig) -> AutoDecoder {
        AutoDecoder {
            config,
            sniffer: Some(Sniffer::new()),
            hold: Vec::new(),
            dropped: 0,
            chosen: None,
            stats: DecodeStats::default(),
        }
    }

    /// The options it chooses from.
    pub fn config(&self) -> &AutoConfig {
        &self.config
    }

    fn hold(&mut self, bytes: &[u8]) {
        self.hold.extend_from_slice(bytes);
        while self.hold.len() > HOLD_LIMIT {
            self.hold.drain(..HOLD_BLOCK);
            self.dropped += HOLD_BLOCK as u64;
        }
    }

    fn make(&self, d: Detected) -> Box<dyn Decoder> {
        match d {
            Detected::TextLines { .. } => Box::new(TextDecoder::new(self.config.text.clone())),
            Detected::Witmotion => Box::new(WitmotionDecoder::new(self.config.witmotion.clone())),
            Detected::Mavlink(_) => Box::new(MavlinkDecoder::new(self.config.mavlink)),
        }
    }

    fn sync_stats(&mut self) {
        if let Some((_, inner)) = &self.chosen {
            self.stats = inner.stats().clone();
            self.stats.bytes += self.dropped;
        }
    }
}

impl Decoder for AutoDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<WireSample>) {
        if let Some((_, inner)) = &mut self.chosen {
            inner.feed(bytes, out);
            self.sync_stats();
            return;
        }
        let sniffer = self.sniffer.get_or_insert_with(Sniffer::new);
        let used = sniffer.feed_until_decided(bytes);
        let verdict = sniffer.verdict();
        let (head, tail) = bytes.split_at(used);
        self.hold(head);
        match verdict {
            None => self.stats.bytes += bytes.len() as u64,
            Some(d) => {
                let mut inner = self.make(d);
                inner.feed(&std::mem::take(&mut self.hold), out);
                inner.feed(tail, out);
                self.sniffer = None;
                self.chosen = Some((d, inner));
                self.sync_stats();
            }
        }
    }

    fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    fn name(&self) -> &'static str {
        match &self.chosen {
            Some((_, inner)) => inner.name(),
            None => "auto",
        }
    }

    fn nominal_scales(&self) -> Option<(f64, f64)> {
        self.chosen.as_ref().and_then(|(_, d)| d.nominal_scales())
    }

    fn detected(&self) -> Option<Detected> {
        match self.chosen.as_ref()? {
            (Detected::Mavlink(_), inner) => inner.detected(),
            (d, _) => Some(*d),
        }
    }

    fn link_events(&mut self) -> Vec<LinkEvent> {
        match &mut self.chosen {
            Some((_, inner)) => inner.link_events(),
            None => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::text::{encode_text_line, TimeUnit};
    use crate::wire::witmotion::{encode_witmotion_frame, encode_witmotion_pair};
    use proptest::prelude::*;

    fn config(spec: &str) -> AutoConfig {
        AutoConfig::new(TextConfig::parse(spec, TimeUnit::Us).expect("spec"))
    }

    fn run(d: &mut dyn Decoder, bytes: &[u8], cuts: &[usize]) -> Vec<WireSample> {
        let mut out = Vec::new();
        let mut rest = bytes;
        for &c in cuts {
            let (a, b) = rest.split_at(c.min(rest.len()));
            d.feed(a, &mut out);
            rest = b;
        }
        d.feed(rest, &mut out);
        out
    }

    /// Text lines or WitMotion frames of random samples, with a torn start and some damage.
    fn arb_stream() -> impl Strategy<Value = (Vec<u8>, bool)> {
        (
            any::<bool>(),
            prop::collection::vec((any::<[i16; 3]>(), any::<[i16; 3]>(), any::<u32>()), 6..40),
            0usize..30,
            prop::collection::vec(any::<u8>(), 0..12),
            1usize..9,
        )
            .prop_map(|(text, rows, cut, garbage, corrupt)| {
                let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("spec");
                let mut s = Vec::new();
                for (i, (a, g, t)) in rows.iter().enumerate() {
                    if i % 5 == 4 {
                        if text {
                            s.extend_from_slice(b"#noise\n");
                        } else {
                            s.extend_from_slice(&garbage);
                        }
                    }
                    if text {
                        let mut line = Vec::new();
                        let w = WireSample {
                            device_time_s: Some(f64::from(*t) * 1e-6),
                            acc: a.map(f64::from),
                            gyr: g.map(f64::from),
                            temperature_c: None,
                            mag: None,
                        };
                        encode_text_line(&cfg, &w, &mut line);
                        if i % 9 == corrupt {
                            line[0] = b'x';
                        }
                        s.extend_from_slice(&line);
                    } else {
                        let mut p = encode_witmotion_pair(*a, *g, 2400);
                        if i % 9 == corrupt {
                            p[10] ^= 1;
                        }
                        s.extend_from_slice(&p);
                        s.extend_from_slice(&encode_witmotion_frame(0x53, [0, 1, 2, 3]));
                    }
                }
                // Inside the first line or frame.
                let cut = cut.min(10);
                (s[cut..].to_vec(), text)
            })
    }

    #[test]
    fn samples_and_counters_equal_the_explicit_decoder_at_every_split() {
        let cfg = config("t,ax,ay,az,gx,gy,gz");
        let mut text = b"34,5\r\nIMU ready\r\n".to_vec();
        for k in 0..12u32 {
            text.extend_from_slice(format!("{},{k},2,3,4,5,{}\r\n", 1000 * k, k * 7).as_bytes());
        }
        let mut wit = encode_witmotion_pair([1, 2, 3], [4, 5, 6], 7)[4..].to_vec();
        for k in 0..8i16 {
            wit.extend_from_slice(&encode_witmotion_pair([k, 2, 3], [4, 5, k], 7));
        }
        for (input, explicit) in [
            (
                &text,
                Box::new(TextDecoder::new(cfg.text.clone())) as Box<dyn Decoder>,
            ),
            (&wit, Box::new(WitmotionDecoder::default())),
        ] {
            let mut explicit = explicit;
            let want = run(explicit.as_mut(), input, &[]);
            assert!(want.len() >= 8);
            for i in 0..=input.len() {
                for j in (i..=input.len()).step_by(7) {
                    let mut d = AutoDecoder::new(cfg.clone());
                    let got = run(&mut d, input, &[i, j - i]);
                    assert_eq!(got, want, "splits {i}, {j}");
                    assert_eq!(d.stats(), explicit.stats(), "splits {i}, {j}");
                    assert_eq!(d.name(), explicit.name());
                    assert_eq!(d.nominal_scales(), explicit.nominal_scales());
                }
            }
        }
    }

    #[test]
    fn nine_axis_streams_keep_their_magnetometer_readings_at_every_split() {
        use crate::wire::witmotion::encode_witmotion_mag_frame;
        let cfg = config("t,ax,ay,az,gx,gy,gz,mx,my,mz");
        let mut text = b"5,6,_,_\r\n".to_vec();
        let mut wit = encode_witmotion_pair([1, 2, 3], [4, 5, 6], 7)[4..].to_vec();
        for k in 0..12i16 {
            let mag = (k % 3 == 0).then_some([f64::from(k), -2.0, 300.0]);
            let w = WireSample {
                device_time_s: Some(f64::from(k) * 1e-3),
                acc: [f64::from(k), 2.0, 3.0],
                gyr: [4.0, 5.0, 6.0],
                temperature_c: None,
                mag,
            };
            encode_text_line(&cfg.text, &w, &mut text);
            if k % 3 == 0 {
                wit.extend_from_slice(&encode_witmotion_mag_frame([k, -2, 300], 2500));
            }
            wit.extend_from_slice(&encode_witmotion_pair([k, 2, 3], [4, 5, 6], 7));
        }
        for (input, explicit) in [
            (
                &text,
                Box::new(TextDecoder::new(cfg.text.clone())) as Box<dyn Decoder>,
            ),
            (&wit, Box::new(WitmotionDecoder::default())),
        ] {
            let mut explicit = explicit;
            let want = run(explicit.as_mut(), input, &[]);
            let readings = want.iter().filter(|s| s.mag.is_some()).count();
            assert_eq!((want.len(), readings), (12, 4));
            for i in (0..=input.len()).step_by(3) {
                let mut d = AutoDecoder::new(cfg.clone());
                assert_eq!(run(&mut d, input, &[i]), want, "split {i}");
                assert_eq!(d.stats(), explicit.stats(), "split {i}");
            }
        }
    }

    #[test]
    fn undecided_streams_hold_bounded_bytes_and_count_them_all() {
        let mut d = AutoDecoder::new(config("ax,ay,az,gx,gy,gz"));
        let mut out = Vec::new();
        let noise: Vec<u8> = (0..1000u32).map(|i| (i % 200) as u8 | 0x80).collect();
        for _ in 0..100 {
            d.feed(&noise, &mut out);
            assert!(d.hold.len() <= HOLD_LIMIT);
        }
        assert_eq!(d.stats().bytes, 100_000);
        assert_eq!((d.detected(), d.name(), out.len()), (None, "auto", 0));
        // The hold depends only on the byte count.
        let mut whole = AutoDecoder::new(config("ax,ay,az,gx,gy,gz"));
        whole.feed(&noise.repeat(100), &mut out);
        assert_eq!(whole.hold, d.hold);
        assert_eq!(whole.dropped, d.dropped);
        // Text after the noise is still recognised and decoded.
        d.feed(b"\n1,2,3,4,5,6\n1,2,3,4,5,6\n1,2,3,4,5,6\n", &mut out);
        assert_eq!(d.detected(), Some(Detected::TextLines { fields: 6 }));
        assert_eq!(out.len(), 3);
        assert_eq!(d.stats().bytes, 100_000 + 37);
    }

    proptest! {
        #[test]
        fn auto_delivers_what_the_explicit_format_delivers(
            (stream, text) in arb_stream(),
            cuts in prop::collection::vec(0usize..64, 0..16),
        ) {
            let cfg = config("t,ax,ay,az,gx,gy,gz");
            let mut explicit: Box<dyn Decoder> = if text {
                Box::new(TextDecoder::new(cfg.text.clone()))
            } else {
                Box::new(WitmotionDecoder::default())
            };
            let want = run(explicit.as_mut(), &stream, &[]);
            let mut d = AutoDecoder::new(cfg);
            let got = run(&mut d, &stream, &cuts);
            let expect = if text {
                Detected::TextLines { fields: 7 }
            } else {
                Detected::Witmotion
            };
            prop_assert_eq!(d.detected(), Some(expect));
            prop_assert_eq!(got, want);
            prop_assert_eq!(d.stats(), explicit.stats());
        }
    }
}
