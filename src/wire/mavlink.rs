//! MAVLink v1 and v2 frames from a flight controller (PX4, ArduPilot), and the IMU messages in
//! them: `RAW_IMU` (#27), `SCALED_IMU` / `SCALED_IMU2` / `SCALED_IMU3` (#26, #116, #129) and
//! `HIGHRES_IMU` (#105).
//!
//! The framing is ours (sans-I/O, held back across `feed` calls like every decoder here); the
//! message definitions, their CRC extra bytes and the payload layouts are the `mavlink` crate's
//! (its `common` dialect), whose `parse` also zero-fills a v2 payload that the sender truncated.
//!
//! A frame: `0xFE len seq sys comp msgid payload crc` (v1, 8 bytes around the payload), or
//! `0xFD len incompat compat seq sys comp msgid[3] payload crc [signature]` (v2, 12 bytes, and
//! 13 more when the incompat flag 0x01 says the frame is signed; the signature is skipped, not
//! checked: the recorder reads, it does not trust). The checksum is CRC-16/MCRF4XX over the
//! bytes after the start byte and the message's CRC extra byte.
//!
//! What is skipped, and counted: bytes before a start byte ([`DecodeStats::resync_bytes`]),
//! frames whose checksum fails ([`DecodeStats::checksum_errors`]; the search resumes one byte
//! after their start), frames of messages the dialect does not define
//! ([`DecodeStats::other_frames`]; taken for frames only when a start byte follows them, else
//! skipped as garbage), and IMU messages of another IMU or kind than the one followed
//! ([`MavlinkDecoder::seen`] says what arrived).
//!
//! Samples are in each message's own units, as every decoder here gives them: counts for
//! `RAW_IMU`, mG and mrad/s for `SCALED_IMU*`, m/s^2 and rad/s for `HIGHRES_IMU`;
//! [`Decoder::nominal_scales`] converts the latter two. The device time is the message's own
//! field (`time_usec` or `time_boot_ms`).

use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message};

use super::decode::{DecodeStats, Decoder, WireSample};

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
/// Incompat flag of a signed v2 frame.
const SIGNED: u8 = 0x01;
const SIGNATURE_LEN: usize = 13;
/// The longest frame: a v2 header, 255 payload bytes, the checksum and a signature.
pub const MAX_FRAME: usize = 10 + 255 + 2 + SIGNATURE_LEN;

/// Standard gravity, m/s^2 per g (MAVLink's mG are thousandths of it).
const G: f64 = 9.80665;

/// The IMU messages, by what they carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ImuMessage {
    /// `RAW_IMU` (#27): raw sensor values (ArduPilot: its calibrated mG and mrad/s).
    Raw,
    /// `SCALED_IMU` (#26), `SCALED_IMU2` (#116), `SCALED_IMU3` (#129): mG and mrad/s.
    Scaled,
    /// `HIGHRES_IMU` (#105): m/s^2 and rad/s.
    Highres,
}

impl ImuMessage {
    pub fn name(&self) -> &'static str {
        match self {
            ImuMessage::Raw => "RAW_IMU",
            ImuMessage::Scaled => "SCALED_IMU",
            ImuMessage::Highres => "HIGHRES_IMU",
        }
    }

    /// m/s^2 and rad/s per unit of the message, when its units are fixed.
    pub fn nominal_scales(&self) -> Option<(f64, f64)> {
        match self {
            ImuMessage::Raw => None,
            ImuMessage::Scaled => Some((G * 1e-3, 1e-3)),
            ImuMessage::Highres => Some((1.0, 1.0)),
        }
    }
}

/// Which IMU to follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MavlinkConfig {
    /// The `id` field of `RAW_IMU` and `HIGHRES_IMU`; for `SCALED_IMU*` the message: 0 is
    /// `SCALED_IMU`, 1 `SCALED_IMU2`, 2 `SCALED_IMU3`.
    pub imu_index: u8,
    /// The message kind to take; `None`: the first kind that arrives for the IMU.
    pub message: Option<ImuMessage>,
}

/// One IMU reading out of a message: kind, IMU index, sample.
fn imu_sample(msg: &MavMessage) -> Option<(ImuMessage, u8, WireSample)> {
    let cdeg = |t: i16| (t != 0).then(|| f64::from(t) / 100.0);
    match msg {
        MavMessage::RAW_IMU(m) => Some((
            ImuMessage::Raw,
            m.id,
            sample(
                m.time_usec as f64 / 1e6,
                [m.xacc, m.yacc, m.zacc].map(f64::from),
                [m.xgyro, m.ygyro, m.zgyro].map(f64::from),
                cdeg(m.temperature),
            ),
        )),
        MavMessage::SCALED_IMU(m) => Some(scaled(
            0,
            m.time_boot_ms,
            [m.xacc, m.yacc, m.zacc],
            [m.xgyro, m.ygyro, m.zgyro],
            cdeg(m.temperature),
        )),
        MavMessage::SCALED_IMU2(m) => Some(scaled(
            1,
            m.time_boot_ms,
            [m.xacc, m.yacc, m.zacc],
            [m.xgyro, m.ygyro, m.zgyro],
            cdeg(m.temperature),
        )),
        MavMessage::SCALED_IMU3(m) => Some(scaled(
            2,
            m.time_boot_ms,
            [m.xacc, m.yacc, m.zacc],
            [m.xgyro, m.ygyro, m.zgyro],
            cdeg(m.temperature),
        )),
        MavMessage::HIGHRES_IMU(m) => Some((
            ImuMessage::Highres,
            m.id,
            sample(
                m.time_usec as f64 / 1e6,
                [m.xacc, m.yacc, m.zacc].map(f64::from),
                [m.xgyro, m.ygyro, m.zgyro].map(f64::from),
                Some(f64::from(m.temperature)).filter(|t| t.is_finite()),
            ),
        )),
        _ => None,
    }
}

fn scaled(
    index: u8,
    time_boot_ms: u32,
    acc: [i16; 3],
    gyr: [i16; 3],
    temperature_c: Option<f64>,
) -> (ImuMessage, u8, WireSample) {
    let s = sample(
        f64::from(time_boot_ms) / 1e3,
        acc.map(f64::from),
        gyr.map(f64::from),
        temperature_c,
    );
    (ImuMessage::Scaled, index, s)
}

fn sample(t_s: f64, acc: [f64; 3], gyr: [f64; 3], temperature_c: Option<f64>) -> WireSample {
    WireSample {
        device_time_s: Some(t_s),
        acc,
        gyr,
        temperature_c,
    }
}

/// CRC-16/MCRF4XX (X.25) of `bytes`, continued from `crc`.
pub fn crc_accumulate(mut crc: u16, bytes: &[u8]) -> u16 {
    for &b in bytes {
        let mut t = b ^ (crc & 0xFF) as u8;
        t ^= t << 4;
        crc = (crc >> 8) ^ (u16::from(t) << 8) ^ (u16::from(t) << 3) ^ (u16::from(t) >> 4);
    }
    crc
}

/// The checksum of a frame: over `body` (the bytes after the start byte, payload included) and
/// the message's CRC extra byte.
pub fn frame_crc(body: &[u8], extra: u8) -> u16 {
    crc_accumulate(crc_accumulate(0xFFFF, body), &[extra])
}

/// The CRC extra byte of message `id` in the common dialect, `None` for a message it does not
/// define.
fn extra_crc(id: u32) -> Option<u8> {
    // Unknown ids have no default message.
    MavMessage::default_message_from_id(id).map(|_| MavMessage::extra_crc(id))
}

/// What a buffer starts with.
#[derive(Debug)]
enum Head {
    /// Not enough bytes to tell yet.
    Wait,
    /// Not the start of a frame: skip one byte.
    Skip,
    /// A frame whose checksum does not match: skip its start byte.
    Bad,
    /// A frame of `n` bytes of a message the dialect does not define.
    Other(usize),
    /// A valid frame of `n` bytes, and its message (`None`: the payload did not parse).
    Frame(usize, Option<Box<MavMessage>>),
}

/// Look at the start of `b`; decides only on bytes it has (else `Wait`), so that the result
/// does not depend on how the stream was cut.
fn head(b: &[u8]) -> Head {
    let (header, overhead, version) = match b.first() {
        None => return Head::Wait,
        Some(&STX_V1) => (6, 8, MavlinkVersion::V1),
        Some(&STX_V2) => (10, 12, MavlinkVersion::V2),
        Some(_) => return Head::Skip,
    };
    let Some(&payload_len) = b.get(1) else {
        return Head::Wait;
    };
    let mut signed = false;
    if version == MavlinkVersion::V2 {
        let Some(&flags) = b.get(2) else {
            return Head::Wait;
        };
        if flags & !SIGNED != 0 {
            // An incompat flag this decoder does not know: not a frame it can read.
            return Head::Skip;
        }
        signed = flags & SIGNED != 0;
    }
    let n = overhead + usize::from(payload_len) + if signed { SIGNATURE_LEN } else { 0 };
    if b.len() < n {
        return Head::Wait;
    }
    let id = match version {
        MavlinkVersion::V1 => u32::from(b[5]),
        MavlinkVersion::V2 => u32::from(b[7]) | u32::from(b[8]) << 8 | u32::from(b[9]) << 16,
    };
    let payload_end = header + usize::from(payload_len);
    let Some(extra) = extra_crc(id) else {
        // Another dialect's message: a frame only if another frame starts right after it.
        return match b.get(n) {
            None => Head::Wait,
            Some(&STX_V1 | &STX_V2) => Head::Other(n),
            Some(_) => Head::Skip,
        };
    };
    let crc = u16::from_le_bytes([b[payload_end], b[payload_end + 1]]);
    if frame_crc(&b[1..payload_end], extra) != crc {
        return Head::Bad;
    }
    let msg = MavMessage::parse(version, id, &b[header..payload_end])
        .ok()
        .map(Box::new);
    Head::Frame(n, msg)
}

/// MAVLink's IMU messages as samples.
#[derive(Debug)]
pub struct MavlinkDecoder {
    cfg: MavlinkConfig,
    buf: Vec<u8>,
    stats: DecodeStats,
    /// The kind followed, once chosen.
    chosen: Option<ImuMessage>,
    /// Every IMU message that arrived: kind, index, count.
    seen: Vec<(ImuMessage, u8, u64)>,
}

impl MavlinkDecoder {
    pub fn new(cfg: MavlinkConfig) -> Self {
        Self {
            chosen: cfg.message,
            cfg,
            buf: Vec::with_capacity(2 * MAX_FRAME),
            stats: DecodeStats::default(),
            seen: Vec::new(),
        }
    }

    /// The message kind followed (`None` until one arrived for the IMU).
    pub fn chosen(&self) -> Option<ImuMessage> {
        self.chosen
    }

    /// Every IMU message that arrived so far: kind, IMU index, count.
    pub fn seen(&self) -> &[(ImuMessage, u8, u64)] {
        &self.seen
    }

    fn take(&mut self, msg: &MavMessage, out: &mut Vec<WireSample>) {
        let Some((kind, index, sample)) = imu_sample(msg) else {
            return;
        };
        match self.seen.iter_mut().find(|s| s.0 == kind && s.1 == index) {
            Some(s) => s.2 += 1,
            None => self.seen.push((kind, index, 1)),
        }
        if index != self.cfg.imu_index {
            return;
        }
        let chosen = *self.chosen.get_or_insert(kind);
        if kind == chosen {
            self.stats.samples += 1;
            out.push(sample);
        }
    }
}

impl Decoder for MavlinkDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<WireSample>) {
        self.stats.bytes += bytes.len() as u64;
        self.buf.extend_from_slice(bytes);
        let mut pos = 0;
        loop {
            match head(&self.buf[pos..]) {
                Head::Wait => break,
                Head::Skip => {
                    self.stats.resync_bytes += 1;
                    pos += 1;
                }
                Head::Bad => {
                    self.stats.checksum_errors += 1;
                    pos += 1;
                }
                Head::Other(n) => {
                    self.stats.other_frames += 1;
                    pos += n;
                }
                Head::Frame(n, msg) => {
                    if let Some(m) = msg {
                        self.take(&m, out);
                    }
                    pos += n;
                }
            }
        }
        self.buf.drain(..pos);
    }

    fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    fn name(&self) -> &'static str {
        "mavlink"
    }

    fn nominal_scales(&self) -> Option<(f64, f64)> {
        self.chosen.and_then(|k| k.nominal_scales())
    }
}

/// `msg` as a v2 frame (unsigned, payload truncated as MAVLink 2 senders do), from system 1,
/// component 1, sequence `seq`: for tests and the simulator.
pub fn encode_v2(msg: &MavMessage, seq: u8) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = msg.ser(MavlinkVersion::V2, &mut payload);
    let id = msg.message_id();
    let mut f = vec![STX_V2, n as u8, 0, 0, seq, 1, 1];
    f.extend_from_slice(&id.to_le_bytes()[..3]);
    f.extend_from_slice(&payload[..n]);
    let crc = frame_crc(&f[1..], MavMessage::extra_crc(id));
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// `msg` as a v1 frame (the whole payload, extensions dropped), as [`encode_v2`].
pub fn encode_v1(msg: &MavMessage, seq: u8) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = msg.ser(MavlinkVersion::V1, &mut payload);
    let id = msg.message_id();
    let mut f = vec![STX_V1, n as u8, seq, 1, 1, id as u8];
    f.extend_from_slice(&payload[..n]);
    let crc = frame_crc(&f[1..], MavMessage::extra_crc(id));
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{HIGHRES_IMU_DATA, RAW_IMU_DATA, SCALED_IMU2_DATA};
    use proptest::prelude::*;

    fn raw(t_us: u64, acc: [i16; 3], id: u8) -> MavMessage {
        MavMessage::RAW_IMU(RAW_IMU_DATA {
            time_usec: t_us,
            xacc: acc[0],
            yacc: acc[1],
            zacc: acc[2],
            xgyro: 3,
            ygyro: -4,
            zgyro: 5,
            id,
            temperature: 2512,
            ..RAW_IMU_DATA::default()
        })
    }

    fn decode_all(bytes: &[u8], cfg: MavlinkConfig) -> (Vec<WireSample>, DecodeStats) {
        let mut d = MavlinkDecoder::new(cfg);
        let mut out = Vec::new();
        d.feed(bytes, &mut out);
        (out, d.stats().clone())
    }

    #[test]
    fn the_checksum_is_mcrf4xx() {
        // The check value of CRC-16/MCRF4XX ("123456789" -> 0x6F91).
        assert_eq!(crc_accumulate(0xFFFF, b"123456789"), 0x6F91);
    }

    #[test]
    fn each_imu_message_gives_its_sample_in_its_own_units() {
        let (s, st) = decode_all(
            &encode_v2(&raw(2_500_000, [10, -20, 1000], 0), 0),
            MavlinkConfig::default(),
        );
        assert_eq!(st.samples, 1);
        assert_eq!(s[0].device_time_s, Some(2.5));
        assert_eq!(s[0].acc, [10.0, -20.0, 1000.0]);
        assert_eq!(s[0].gyr, [3.0, -4.0, 5.0]);
        assert_eq!(s[0].temperature_c, Some(25.12));

        let scaled = MavMessage::SCALED_IMU2(SCALED_IMU2_DATA {
            time_boot_ms: 1234,
            xacc: 5,
            yacc: 6,
            zacc: -1000,
            xgyro: 7,
            ..SCALED_IMU2_DATA::default()
        });
        let cfg = MavlinkConfig {
            imu_index: 1,
            message: None,
        };
        let mut d = MavlinkDecoder::new(cfg);
        let mut out = Vec::new();
        d.feed(&encode_v1(&scaled, 3), &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].device_time_s, Some(1.234));
        assert_eq!(out[0].acc, [5.0, 6.0, -1000.0]);
        assert_eq!(d.chosen(), Some(ImuMessage::Scaled));
        let (acc, gyr) = d.nominal_scales().expect("mG and mrad/s");
        assert!((acc * 1000.0 - G).abs() < 1e-12 && (gyr - 1e-3).abs() < 1e-15);

        let hr = MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
            time_usec: 10,
            xacc: 0.5,
            zacc: -9.81,
            ygyro: 0.25,
            temperature: 31.5,
            ..HIGHRES_IMU_DATA::default()
        });
        let (s, _) = decode_all(&encode_v2(&hr, 9), MavlinkConfig::default());
        assert_eq!(s[0].acc, [0.5, 0.0, f64::from(-9.81f32)]);
        assert_eq!(s[0].gyr, [0.0, 0.25, 0.0]);
        assert_eq!(s[0].temperature_c, Some(31.5));
    }

    #[test]
    fn another_imu_or_kind_is_counted_not_taken() {
        let mut bytes = encode_v2(&raw(1, [1, 1, 1], 1), 0);
        bytes.extend(encode_v2(&raw(2, [2, 2, 2], 0), 1));
        let hr = MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA::default());
        bytes.extend(encode_v2(&hr, 2));
        let mut d = MavlinkDecoder::new(MavlinkConfig::default());
        let mut out = Vec::new();
        d.feed(&bytes, &mut out);
        assert_eq!(out.len(), 1, "IMU 0's RAW_IMU, the first kind for it");
        assert_eq!(out[0].acc, [2.0; 3]);
        assert_eq!(d.chosen(), Some(ImuMessage::Raw));
        assert_eq!(
            d.seen(),
            [
                (ImuMessage::Raw, 1, 1),
                (ImuMessage::Raw, 0, 1),
                (ImuMessage::Highres, 0, 1)
            ]
        );
        // Chosen by the user: HIGHRES_IMU only.
        let (s, _) = decode_all(
            &bytes,
            MavlinkConfig {
                imu_index: 0,
                message: Some(ImuMessage::Highres),
            },
        );
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].acc, [0.0; 3]);
    }

    #[test]
    fn garbage_bad_checksums_signed_and_foreign_frames_are_skipped_and_counted() {
        let good = encode_v2(&raw(1, [7, 8, 9], 0), 0);
        let mut bad = good.clone();
        let k = bad.len() - 3;
        bad[k] ^= 0x40;
        // A signed frame: flag 0x01 and 13 bytes of signature after the checksum.
        let mut signed = good.clone();
        signed[2] = SIGNED;
        let crc = frame_crc(&signed[1..signed.len() - 2], MavMessage::extra_crc(27));
        let n = signed.len();
        signed[n - 2..].copy_from_slice(&crc.to_le_bytes());
        signed.extend([0xAA; SIGNATURE_LEN]);
        // A message id no common definition has (a foreign dialect), followed by a frame.
        let mut foreign = vec![STX_V2, 2, 0, 0, 0, 1, 1, 0x77, 0x77, 0x07, 1, 2, 0, 0];
        foreign.extend(&good);
        let mut stream = b"noise\xFD\x03".to_vec();
        stream.extend(&bad);
        stream.extend(&signed);
        stream.extend(&foreign);
        let (s, st) = decode_all(&stream, MavlinkConfig::default());
        assert_eq!(
            s.len(),
            2,
            "the signed frame and the one after the foreign frame"
        );
        assert_eq!(st.checksum_errors, 1);
        assert_eq!(st.other_frames, 1);
        assert!(st.resync_bytes >= 5, "{st:?}");
    }

    /// Frames written by pymavlink, the reference implementation
    /// (tests/data/mavlink/make_imu_stream.py says what is in them).
    #[test]
    fn frames_written_by_pymavlink_decode_to_their_values() {
        let bytes = include_bytes!("../../tests/data/mavlink/imu_stream.bin");
        let mut d = MavlinkDecoder::new(MavlinkConfig::default());
        let mut out = Vec::new();
        for chunk in bytes.chunks(7) {
            d.feed(chunk, &mut out);
        }
        let ks: Vec<i64> = (0..10).chain([100, 101, 70]).collect();
        assert_eq!(out.len(), ks.len(), "{:?}", d.stats());
        for (s, k) in out.iter().zip(&ks) {
            let k = *k as f64;
            assert_eq!(s.acc, [k, -k, 1000.0]);
            assert_eq!(s.gyr, [2.0 * k, -3.0, 4.0]);
            let t = if k == 70.0 { 7.0 } else { k / 1e3 };
            assert!(
                s.device_time_s.is_some_and(|d| (d - t).abs() < 1e-12),
                "{s:?}"
            );
        }
        // MAVLink 2 frames carry the temperature extension; MAVLink 1 frames cannot.
        assert_eq!(out[3].temperature_c, Some(25.03));
        assert_eq!(out[10].temperature_c, None);
        assert_eq!(
            d.seen(),
            [
                (ImuMessage::Raw, 0, 13),
                (ImuMessage::Scaled, 1, 10),
                (ImuMessage::Highres, 0, 10)
            ]
        );
        let st = d.stats();
        assert_eq!((st.checksum_errors, st.other_frames), (0, 0));
        assert_eq!(st.resync_bytes, 6, "the two runs of three garbage bytes");
        assert_eq!(st.bytes, bytes.len() as u64);
    }

    fn stream() -> Vec<u8> {
        let mut b = Vec::new();
        for k in 0..20u16 {
            let m = raw(u64::from(k) * 1000, [k as i16, -(k as i16), 1000], 0);
            if k % 3 == 0 {
                b.extend(encode_v1(&m, k as u8));
            } else {
                b.extend(encode_v2(&m, k as u8));
            }
            b.extend(&[0x55, STX_V2][..usize::from(k % 3)]);
        }
        b
    }

    proptest! {
        /// Split invariance: the samples and counters do not depend on where the stream is cut.
        #[test]
        fn any_split_gives_the_same_samples(cuts in proptest::collection::vec(0usize..2000, 0..12)) {
            let s = stream();
            let (whole, whole_stats) = decode_all(&s, MavlinkConfig::default());
            let mut cuts: Vec<usize> = cuts.into_iter().map(|c| c % (s.len() + 1)).collect();
            cuts.sort_unstable();
            let mut d = MavlinkDecoder::new(MavlinkConfig::default());
            let mut out = Vec::new();
            let mut at = 0;
            for c in cuts.into_iter().chain([s.len()]) {
                d.feed(&s[at..c], &mut out);
                at = c;
            }
            prop_assert_eq!(whole.len(), 20);
            prop_assert_eq!(&out, &whole);
            prop_assert_eq!(d.stats(), &whole_stats);
        }

        /// Whatever the bytes: no panic, and no more held back than one frame.
        #[test]
        fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4000)) {
            let mut d = MavlinkDecoder::new(MavlinkConfig::default());
            let mut out = Vec::new();
            for chunk in bytes.chunks(97) {
                d.feed(chunk, &mut out);
                prop_assert!(d.buf.len() <= MAX_FRAME + 1);
            }
        }
    }
}
