//! Byte streams of a simulated recording in the serial wire formats, as a device would send
//! them: for the simulated IMU on a pseudo-terminal, the recorder's tests and the demo.
//!
//! Each sample becomes one text line, one WitMotion frame pair or one MAVLink IMU message (with
//! a heartbeat every second, as [`Autopilot`] sends them), grouped into chunks by send
//! time so a writer can pace them in real time (or faster). Damage can be injected on purpose
//! (a banner, garbage bursts, corrupted frames); the stream records which samples a correct
//! decoder must deliver, so tests can check that every valid sample arrived.
//!
//! A magnetometer, when given ([`MagRecording`] on the recording's time origin, raw counts),
//! goes out as a 9-axis device sends it: in text, each reading on the line of the first IMU
//! sample at or after its time (`_` in the magnetometer's columns of the other lines, or no
//! such columns when the layout has none); in WitMotion, a `0x54` frame before that sample's
//! `0x51`/`0x52` pair. An IMU sample carries at most one reading, the newest due. MAVLink
//! streams leave it out (the simulated autopilot sends no compass). The stream records which
//! readings a correct decoder must deliver and with which sample ([`Stream::mag_valid`]).
//! Without a magnetometer the bytes are exactly those of a 6-axis device.

use crate::sample::{MagRecording, Recording};
use crate::sim::autopilot::{Autopilot, AutopilotConfig};
use crate::wire::text::{encode_text_line, TextConfig};
use crate::wire::witmotion::{encode_witmotion_mag_frame, encode_witmotion_pair};
use crate::wire::WireSample;

/// Which wire format to produce.
#[derive(Debug, Clone)]
pub enum StreamFormat {
    /// ASCII lines in the given column layout (the device time, when the layout has one,
    /// starts at `device_time_offset_s`).
    Text(TextConfig),
    /// WitMotion 0x51/0x52 frame pairs of the raw int16 counts.
    Witmotion,
    /// MAVLink v2 IMU messages of an autopilot that sends every sample (its
    /// `default_rate_hz` is not used here; the device time starts at `device_time_offset_s`).
    Mavlink(AutopilotConfig),
}

/// Damage to inject, all off by default.
#[derive(Debug, Clone, Default)]
pub struct Damage {
    /// A banner line (text) or a burst of non-frame bytes (WitMotion) before the first sample.
    pub banner: bool,
    /// Every `n`-th sample is corrupted (a text line gets a letter in a number, a WitMotion
    /// frame a wrong checksum): a decoder must drop exactly those.
    pub corrupt_every: Option<usize>,
    /// Every `n`-th sample is preceded by a burst of garbage bytes (a noise line of its own in
    /// text, bytes without a frame start in WitMotion), so no valid sample is lost.
    pub garbage_every: Option<usize>,
}

/// One chunk of bytes and the time at which a device would have sent it, seconds from the
/// first sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    pub send_s: f64,
    pub bytes: Vec<u8>,
}

/// An encoded recording.
#[derive(Debug, Clone)]
pub struct Stream {
    pub chunks: Vec<Chunk>,
    /// Indices (into the recording) of the samples sent undamaged, in order.
    pub valid: Vec<usize>,
    /// The magnetometer readings a correct decoder delivers: (index into the
    /// [`MagRecording`], index into the recording of the sample it arrives with), in order.
    /// Empty without a magnetometer.
    pub mag_valid: Vec<(usize, usize)>,
}

impl Stream {
    pub fn total_bytes(&self) -> usize {
        self.chunks.iter().map(|c| c.bytes.len()).sum()
    }
}

/// Saturate a raw reading to the int16 a WitMotion frame carries.
fn to_i16(v: f64) -> i16 {
    v.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}

/// Encode `rec` (raw counts) in `format`, in chunks of `chunk_s` seconds of sample time.
/// `temperature_c` is sent where the format has a temperature; `mag`, when given, as the
/// module docs say (its times on the time origin of `rec`).
pub fn encode(
    rec: &Recording,
    format: &StreamFormat,
    damage: &Damage,
    chunk_s: f64,
    device_time_offset_s: f64,
    temperature_c: f64,
    mag: Option<&MagRecording>,
) -> Stream {
    let mut chunks: Vec<Chunk> = Vec::new();
    let mut valid = Vec::with_capacity(rec.len());
    let mut mag_valid = Vec::new();
    // The next reading not yet put on a sample.
    let mut next_mag = 0usize;
    // WitMotion: a reading sent in its own frame waits in the decoder for the next whole pair.
    let mut mag_waiting: Option<usize> = None;
    let mut cur = Vec::new();
    let mut cur_start = rec.t_s.first().copied().unwrap_or(0.0);
    let t0 = cur_start;
    if damage.banner {
        match format {
            StreamFormat::Text(_) => {
                cur.extend_from_slice(b"\r\nIMU ready (simulated)\r\nax,ay,az,gx,gy,gz\r\n")
            }
            StreamFormat::Witmotion => cur.extend_from_slice(&[0x00, 0xff, 0x12, 0x34, 0x56, 0x00]),
            StreamFormat::Mavlink(_) => cur.extend_from_slice(b"\r\nAP: booting\r\n"),
        }
    }
    let mut autopilot = match format {
        StreamFormat::Mavlink(c) => Some(Autopilot::new(
            AutopilotConfig {
                default_rate_hz: None,
                ..*c
            },
            1.0,
        )),
        _ => None,
    };
    let mut line = Vec::with_capacity(64);
    for i in 0..rec.len() {
        let t = rec.t_s[i];
        if t - cur_start >= chunk_s && !cur.is_empty() {
            chunks.push(Chunk {
                send_s: cur_start - t0,
                bytes: std::mem::take(&mut cur),
            });
            cur_start = t;
        }
        let n = i + 1;
        if damage.garbage_every.is_some_and(|k| k > 0 && n % k == 0) {
            match format {
                // A noise line of its own: it never glues onto a sample's line.
                StreamFormat::Text(_) => cur.extend_from_slice(b"\x13#!\xaa\x7f\n"),
                // No 0x55 (frame start): garbage can never hide a frame.
                StreamFormat::Witmotion => cur.extend_from_slice(&[0x13, 0x37, 0xAA, 0x01, 0x7F]),
                // No 0xFD or 0xFE (frame starts) either.
                StreamFormat::Mavlink(_) => cur.extend_from_slice(&[0x13, 0x37, 0xAA, 0x01, 0x7F]),
            }
        }
        let corrupt = damage.corrupt_every.is_some_and(|k| k > 0 && n % k == 0);
        let a = rec.acc_raw[i];
        let g = rec.gyr_raw[i];
        // The newest reading due at this sample (at or before its time), the older ones
        // skipped: a sample carries one.
        let mut reading = None;
        if let Some(m) = mag {
            while next_mag < m.len() && m.t_s[next_mag] <= t {
                reading = Some(next_mag);
                next_mag += 1;
            }
        }
        let reading_xyz =
            reading.and_then(|j| mag.and_then(|m| m.mag_raw.get(j)).map(|v| [v.x, v.y, v.z]));
        match format {
            StreamFormat::Text(cfg) => {
                line.clear();
                let s = WireSample {
                    device_time_s: Some(t - t0 + device_time_offset_s),
                    acc: [a.x, a.y, a.z],
                    gyr: [g.x, g.y, g.z],
                    temperature_c: Some(temperature_c),
                    mag: reading_xyz.filter(|_| cfg.has_mag()),
                };
                encode_text_line(cfg, &s, &mut line);
                if corrupt {
                    // A letter in the first number: the decoder skips the line.
                    line.insert(0, b'x');
                } else if let (Some(j), true) = (reading, cfg.has_mag()) {
                    mag_valid.push((j, i));
                }
                cur.extend_from_slice(&line);
            }
            StreamFormat::Witmotion => {
                if let (Some(j), Some(m)) = (reading, reading_xyz) {
                    cur.extend_from_slice(&encode_witmotion_mag_frame(
                        m.map(to_i16),
                        to_i16(temperature_c * 100.0),
                    ));
                    mag_waiting = Some(j);
                }
                let mut pair = encode_witmotion_pair(
                    [to_i16(a.x), to_i16(a.y), to_i16(a.z)],
                    [to_i16(g.x), to_i16(g.y), to_i16(g.z)],
                    to_i16(temperature_c * 100.0),
                );
                if corrupt {
                    // Wrong checksum on the acceleration frame: the pair is incomplete.
                    pair[10] = pair[10].wrapping_add(1);
                } else if let Some(j) = mag_waiting.take() {
                    mag_valid.push((j, i));
                }
                cur.extend_from_slice(&pair);
            }
            StreamFormat::Mavlink(_) => {
                if let Some(ap) = autopilot.as_mut() {
                    ap.sample(t - t0 + device_time_offset_s, &a, &g, temperature_c);
                    let mut frames = ap.take();
                    if corrupt {
                        // A payload byte of the IMU message (the last frame): its checksum fails.
                        let n = frames.len();
                        frames[n.saturating_sub(3)] ^= 0x5A;
                    }
                    cur.extend_from_slice(&frames);
                }
            }
        }
        if !corrupt {
            valid.push(i);
        }
    }
    if !cur.is_empty() {
        chunks.push(Chunk {
            send_s: cur_start - t0,
            bytes: cur,
        });
    }
    Stream {
        chunks,
        valid,
        mag_valid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::Sample;
    use crate::wire::text::{TextDecoder, TimeUnit};
    use crate::wire::witmotion::WitmotionDecoder;
    use crate::wire::Decoder;
    use nalgebra::Vector3;

    fn rec(n: usize) -> Recording {
        let mut r = Recording::default();
        for i in 0..n {
            let k = i as f64;
            r.push(Sample {
                t_s: k * 0.005,
                acc_raw: Vector3::new(k, -2.0 * k, 8192.0),
                gyr_raw: Vector3::new(3.0, -k, 17.0),
            });
        }
        r
    }

    fn decode_all(d: &mut dyn Decoder, s: &Stream) -> Vec<WireSample> {
        let mut out = Vec::new();
        for c in &s.chunks {
            d.feed(&c.bytes, &mut out);
        }
        out
    }

    #[test]
    fn damaged_text_stream_delivers_exactly_the_valid_samples() {
        let r = rec(500);
        let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns");
        let damage = Damage {
            banner: true,
            corrupt_every: Some(7),
            garbage_every: Some(11),
        };
        let s = encode(
            &r,
            &StreamFormat::Text(cfg.clone()),
            &damage,
            0.05,
            12.0,
            25.0,
            None,
        );
        let got = decode_all(&mut TextDecoder::new(cfg), &s);
        assert_eq!(got.len(), s.valid.len());
        assert!(s.valid.len() < 500 && s.valid.len() > 400);
        for (w, &i) in got.iter().zip(&s.valid) {
            assert_eq!(w.acc, [r.acc_raw[i].x, r.acc_raw[i].y, r.acc_raw[i].z]);
            let t = w.device_time_s.expect("time column");
            assert!((t - (r.t_s[i] + 12.0)).abs() < 1e-6);
        }
    }

    #[test]
    fn damaged_witmotion_stream_delivers_exactly_the_valid_samples() {
        let r = rec(300);
        let damage = Damage {
            banner: true,
            corrupt_every: Some(5),
            garbage_every: Some(3),
        };
        let s = encode(&r, &StreamFormat::Witmotion, &damage, 0.02, 0.0, 21.5, None);
        let got = decode_all(&mut WitmotionDecoder::default(), &s);
        assert_eq!(got.len(), s.valid.len());
        for (w, &i) in got.iter().zip(&s.valid) {
            assert_eq!(w.gyr, [r.gyr_raw[i].x, r.gyr_raw[i].y, r.gyr_raw[i].z]);
            assert_eq!(w.temperature_c, Some(21.5));
        }
    }

    /// `--format auto` on both simulated formats, damaged, with a torn start, split anywhere:
    /// exactly the samples and counters of the explicit format's decoder, which are exactly the
    /// valid samples sent.
    #[test]
    fn auto_delivers_exactly_what_the_explicit_format_delivers_at_every_split() {
        use crate::wire::mavlink::{ImuMessage, MavlinkConfig};
        use crate::wire::{decoder, AutoConfig, Detected, WireFormat, WitmotionConfig};
        let r = rec(150);
        let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns");
        let auto = WireFormat::Auto(AutoConfig::new(cfg.clone()));
        let damage = Damage {
            banner: true,
            corrupt_every: Some(7),
            garbage_every: Some(5),
        };
        for (sent, explicit, detected) in [
            (
                StreamFormat::Text(cfg.clone()),
                WireFormat::Text(cfg.clone()),
                Detected::TextLines { fields: 7 },
            ),
            (
                StreamFormat::Witmotion,
                WireFormat::Witmotion(WitmotionConfig::default()),
                Detected::Witmotion,
            ),
            (
                StreamFormat::Mavlink(AutopilotConfig::raw_counts()),
                WireFormat::Mavlink(MavlinkConfig::default()),
                Detected::Mavlink(Some(ImuMessage::Raw)),
            ),
        ] {
            let s = encode(&r, &sent, &damage, 0.02, 12.0, 25.0, None);
            let bytes: Vec<u8> = s.chunks.iter().flat_map(|c| c.bytes.clone()).collect();
            let whole = |format: &WireFormat, b: &[u8]| {
                let mut d = decoder(format);
                let mut out = Vec::new();
                d.feed(b, &mut out);
                (out, d.stats().clone())
            };
            let (want, _) = whole(&explicit, &bytes);
            assert_eq!(want.len(), s.valid.len());
            for (w, &i) in want.iter().zip(&s.valid) {
                assert_eq!(w.acc, [r.acc_raw[i].x, r.acc_raw[i].y, r.acc_raw[i].z]);
            }
            // A torn first line or frame: the recorder may open the port mid-stream.
            for start in [0, 3, 9, 30] {
                let b = &bytes[start..];
                let (want, want_stats) = whole(&explicit, b);
                for split in 0..=b.len() {
                    let mut d = decoder(&auto);
                    let mut got = Vec::new();
                    d.feed(&b[..split], &mut got);
                    d.feed(&b[split..], &mut got);
                    assert_eq!(got, want, "start {start}, split {split}");
                    assert_eq!(d.stats(), &want_stats, "start {start}, split {split}");
                    assert_eq!(d.detected(), Some(detected));
                }
                // And as the recorder reads it, chunk by chunk.
                let mut d = decoder(&auto);
                let mut got = Vec::new();
                for c in b.chunks(61) {
                    d.feed(c, &mut got);
                }
                assert_eq!(got, want);
            }
        }
    }

    /// A magnetometer at a quarter of the rate, a little after every fourth IMU sample, and
    /// one reading that shares its sample with the next (the older is skipped).
    fn mag(r: &Recording) -> MagRecording {
        let mut m = MagRecording::default();
        for (k, &t) in r.t_s.iter().enumerate().step_by(4) {
            let t = if k == 40 {
                r.t_s[36] + 0.002
            } else {
                t + 0.001
            };
            m.push(t, Vector3::new(k as f64, -300.0, 2.0 * k as f64 - 7.0));
        }
        m
    }

    /// What a decoder made of a 9-axis stream against what the stream says it must deliver.
    fn assert_mag_delivered(r: &Recording, m: &MagRecording, s: &Stream, got: &[WireSample]) {
        assert!(s
            .mag_valid
            .windows(2)
            .all(|w| w[1].0 > w[0].0 && w[1].1 > w[0].1));
        assert_eq!(got.len(), s.valid.len());
        let mut want = vec![None; r.len()];
        for &(j, i) in &s.mag_valid {
            want[i] = Some([m.mag_raw[j].x, m.mag_raw[j].y, m.mag_raw[j].z]);
        }
        for (w, &i) in got.iter().zip(&s.valid) {
            assert_eq!(w.mag, want[i], "sample {i}");
            if let Some(&(j, _)) = s.mag_valid.iter().find(|(_, k)| *k == i) {
                assert!(
                    r.t_s[i] >= m.t_s[j],
                    "a reading rides on a sample at or after it"
                );
            }
        }
    }

    #[test]
    fn nine_axis_streams_deliver_each_reading_with_its_sample() {
        let r = rec(400);
        let m = mag(&r);
        let damage = Damage {
            banner: true,
            corrupt_every: Some(9),
            garbage_every: Some(7),
        };
        let cfg = TextConfig::parse("t,ax,ay,az,gx,gy,gz,mx,my,mz", TimeUnit::Us).expect("columns");
        let text = encode(
            &r,
            &StreamFormat::Text(cfg.clone()),
            &damage,
            0.05,
            3.0,
            25.0,
            Some(&m),
        );
        let got = decode_all(&mut TextDecoder::new(cfg), &text);
        assert_mag_delivered(&r, &m, &text, &got);
        // In text, on the line of the first sample at or after its time.
        for &(j, i) in &text.mag_valid {
            assert!(
                i == 0 || r.t_s[i - 1] < m.t_s[j],
                "reading {j} on sample {i}"
            );
        }
        // Lost: the one skipped for a newer one, and those on corrupted lines.
        assert!(text.mag_valid.len() < m.len() - 1 && text.mag_valid.len() > 80);
        let wit = encode(
            &r,
            &StreamFormat::Witmotion,
            &damage,
            0.05,
            0.0,
            25.0,
            Some(&m),
        );
        let got = decode_all(&mut WitmotionDecoder::default(), &wit);
        assert_mag_delivered(&r, &m, &wit, &got);
        // A reading before a corrupted pair waits for the next whole one.
        assert_eq!(wit.mag_valid.len(), m.len() - 1);
        assert!(wit
            .mag_valid
            .iter()
            .any(|&(j, i)| r.t_s[i] - m.t_s[j] > 0.005));
    }

    #[test]
    fn without_magnetometer_columns_or_readings_the_bytes_are_a_six_axis_device_s() {
        let r = rec(200);
        let bytes = |format: &StreamFormat, m: Option<&MagRecording>| -> Vec<u8> {
            let s = encode(&r, format, &Damage::default(), 0.05, 1.0, 25.0, m);
            assert!(m.is_some() || s.mag_valid.is_empty());
            s.chunks.into_iter().flat_map(|c| c.bytes).collect()
        };
        let six = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Us).expect("columns");
        let m = mag(&r);
        let text = StreamFormat::Text(six.clone());
        assert_eq!(bytes(&text, None), bytes(&text, Some(&m)));
        let mut lines = Vec::new();
        for i in 0..r.len() {
            let w = WireSample {
                device_time_s: Some(r.t_s[i] + 1.0),
                acc: r.acc_raw[i].into(),
                gyr: r.gyr_raw[i].into(),
                temperature_c: Some(25.0),
                mag: None,
            };
            encode_text_line(&six, &w, &mut lines);
        }
        assert_eq!(bytes(&text, None), lines);
        let pairs: Vec<u8> = (0..r.len())
            .flat_map(|i| {
                let (a, g) = (r.acc_raw[i], r.gyr_raw[i]);
                encode_witmotion_pair(
                    [to_i16(a.x), to_i16(a.y), to_i16(a.z)],
                    [to_i16(g.x), to_i16(g.y), to_i16(g.z)],
                    2500,
                )
            })
            .collect();
        assert_eq!(bytes(&StreamFormat::Witmotion, None), pairs);
        assert_eq!(
            bytes(&StreamFormat::Witmotion, Some(&MagRecording::default())),
            pairs
        );
    }

    #[test]
    fn chunks_follow_sample_time() {
        let r = rec(1000); // 5 s at 200 Hz
        let s = encode(
            &r,
            &StreamFormat::Witmotion,
            &Damage::default(),
            0.1,
            0.0,
            20.0,
            None,
        );
        // 5 s in 0.1 s chunks; rounding of the sample times may merge one boundary.
        assert!((49..=50).contains(&s.chunks.len()), "{}", s.chunks.len());
        assert!(s.chunks.windows(2).all(|w| w[1].send_s > w[0].send_s));
        assert_eq!(s.total_bytes(), 1000 * 22);
    }
}
