//! MAVLink v1 and v2 frames from a flight controller (PX4, ArduPilot), and the IMU messages in
//! them: `RAW_IMU` (#27), `SCALED_IMU` / `SCALED_IMU2` / `SCALED_IMU3` (#26, #116, #129) and
//! `HIGHRES_IMU` (#105).
//!
//! The framing is ours (sans-I/O, held back across `feed` calls like every decoder here:
//! [`frame`]); the message definitions, their CRC extra bytes and the payload layouts are the
//! `mavlink` crate's (its `common` dialect), whose `parse` also zero-fills a v2 payload that the
//! sender truncated. [`kind`] names the IMU messages, [`imu`] reads each one's sample,
//! [`event`] is what the link says besides samples, [`scan`] is the framing as the sniffer sees
//! it.
//!
//! What is skipped, and counted: bytes before a start byte ([`DecodeStats::resync_bytes`]),
//! frames whose checksum fails ([`DecodeStats::checksum_errors`]; the search resumes one byte
//! after their start), frames of messages the dialect does not define
//! ([`DecodeStats::other_frames`]; taken for frames only when a start byte follows them, else
//! skipped as garbage), and IMU messages of another IMU or kind than the one followed
//! ([`MavlinkDecoder::seen`] says what arrived).
//!
//! Besides samples, the decoder keeps what the recorder's rate request needs to hear
//! ([`LinkEvent`]: the autopilot's `HEARTBEAT`, its `COMMAND_ACK`s, another IMU message kind for
//! the IMU followed), at most [`MAX_EVENTS`] of them until they are taken.

pub mod event;
pub mod frame;
pub mod imu;
pub mod kind;
pub mod scan;

use mavlink::dialects::common::MavMessage;

use super::decode::{DecodeStats, Decoder, Detected, WireSample};
pub use event::LinkEvent;
pub use frame::{encode, encode_v1, encode_v2, Origin, MAX_FRAME};
use frame::{head, Head};
pub use kind::{ImuMessage, NotAnImuMessage};

/// Events held until taken; older ones are dropped beyond this (a recorder that never takes
/// them must not grow without bound).
pub const MAX_EVENTS: usize = 64;

/// Which IMU to follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MavlinkConfig {
    /// The `id` field of `RAW_IMU` and `HIGHRES_IMU`; for `SCALED_IMU*` the message: 0 is
    /// `SCALED_IMU`, 1 `SCALED_IMU2`, 2 `SCALED_IMU3`.
    pub imu_index: u8,
    /// The message kind to take; `None`: the first kind that arrives for the IMU.
    pub message: Option<ImuMessage>,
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
    /// Link events not taken yet.
    events: Vec<LinkEvent>,
}

impl MavlinkDecoder {
    pub fn new(cfg: MavlinkConfig) -> Self {
        Self {
            chosen: cfg.message,
            cfg,
            buf: Vec::with_capacity(2 * MAX_FRAME),
            stats: DecodeStats::default(),
            seen: Vec::new(),
            events: Vec::new(),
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

    fn event(&mut self, e: LinkEvent) {
        if self.events.len() >= MAX_EVENTS {
            self.events.remove(0);
        }
        self.events.push(e);
    }

    fn take(&mut self, origin: Origin, msg: &MavMessage, out: &mut Vec<WireSample>) {
        match msg {
            MavMessage::HEARTBEAT(h) => {
                return self.event(LinkEvent::Heartbeat {
                    from: origin,
                    autopilot: h.autopilot,
                    mav_type: h.mavtype,
                })
            }
            MavMessage::COMMAND_ACK(a) => {
                return self.event(LinkEvent::CommandAck {
                    from: origin,
                    command: a.command,
                    result: a.result,
                })
            }
            _ => {}
        }
        let Some((kind, index, sample)) = imu::imu_sample(msg) else {
            return;
        };
        let first_of_kind = match self.seen.iter_mut().find(|s| s.0 == kind && s.1 == index) {
            Some(s) => {
                s.2 += 1;
                false
            }
            None => {
                self.seen.push((kind, index, 1));
                true
            }
        };
        if index != self.cfg.imu_index {
            return;
        }
        let chosen = *self.chosen.get_or_insert(kind);
        if kind == chosen {
            self.stats.samples += 1;
            out.push(sample);
        } else if first_of_kind {
            self.event(LinkEvent::AlsoArrives {
                kind,
                followed: chosen,
            });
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
                Head::Frame {
                    len, origin, msg, ..
                } => {
                    if let Some(m) = msg {
                        self.take(origin, &m, out);
                    }
                    pos += len;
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

    /// The kind it chose, when it chose one from the bytes (not when it was told).
    fn detected(&self) -> Option<Detected> {
        match (self.cfg.message, self.chosen) {
            (None, Some(k)) => Some(Detected::Mavlink(Some(k))),
            _ => None,
        }
    }

    fn link_events(&mut self) -> Vec<LinkEvent> {
        std::mem::take(&mut self.events)
    }
}

#[cfg(test)]
mod tests {
    use super::frame::{frame_crc, SIGNATURE_LEN, SIGNED, STX_V2};
    use super::kind::G;
    use super::*;
    use mavlink::dialects::common::{HIGHRES_IMU_DATA, RAW_IMU_DATA, SCALED_IMU2_DATA};
    use mavlink::Message;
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
            // A compass reading too, so that the split tests cover it (no start byte 0xFD or
            // 0xFE among its bytes, which the damaged-frame test would trip over).
            xmag: 100,
            ymag: acc[0],
            zmag: 7,
            id,
            temperature: 2512,
        })
    }

    fn decode_all(bytes: &[u8], cfg: MavlinkConfig) -> (Vec<WireSample>, DecodeStats) {
        let mut d = MavlinkDecoder::new(cfg);
        let mut out = Vec::new();
        d.feed(bytes, &mut out);
        (out, d.stats().clone())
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
    fn the_magnetometer_rides_in_each_imu_message_as_sent() {
        use mavlink::dialects::common::HighresImuUpdatedFlags as F;
        let first = |m: &MavMessage, imu_index: u8| {
            let cfg = MavlinkConfig {
                imu_index,
                message: None,
            };
            decode_all(&encode_v2(m, 0), cfg)
                .0
                .first()
                .and_then(|s| s.mag)
        };
        let raw = |mag: [i16; 3]| {
            MavMessage::RAW_IMU(RAW_IMU_DATA {
                xmag: mag[0],
                ymag: mag[1],
                zmag: mag[2],
                ..RAW_IMU_DATA::default()
            })
        };
        assert_eq!(first(&raw([100, -200, 0]), 0), Some([100.0, -200.0, 0.0]));
        assert_eq!(first(&raw([0, 0, 0]), 0), None, "no compass");
        let scaled = |mag: [i16; 3]| {
            MavMessage::SCALED_IMU2(SCALED_IMU2_DATA {
                xmag: mag[0],
                ymag: mag[1],
                zmag: mag[2],
                ..SCALED_IMU2_DATA::default()
            })
        };
        assert_eq!(
            first(&scaled([-250, 180, 410]), 1),
            Some([-250.0, 180.0, 410.0])
        );
        assert_eq!(first(&scaled([0; 3]), 1), None);
        let hr = |flags: F, z: f32| {
            MavMessage::HIGHRES_IMU(HIGHRES_IMU_DATA {
                xmag: 0.25,
                ymag: -0.5,
                zmag: z,
                fields_updated: flags,
                ..HIGHRES_IMU_DATA::default()
            })
        };
        let mag =
            F::HIGHRES_IMU_UPDATED_XMAG | F::HIGHRES_IMU_UPDATED_YMAG | F::HIGHRES_IMU_UPDATED_ZMAG;
        assert_eq!(first(&hr(mag, 0.125), 0), Some([0.25, -0.5, 0.125]));
        // Not all three updated, or not a number: no reading.
        let two = F::HIGHRES_IMU_UPDATED_XMAG | F::HIGHRES_IMU_UPDATED_YMAG;
        assert_eq!(first(&hr(two, 0.125), 0), None);
        assert_eq!(
            first(&hr(mag | F::HIGHRES_IMU_UPDATED_XACC, f32::NAN), 0),
            None
        );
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
        let bytes = include_bytes!("../../../tests/data/mavlink/imu_stream.bin");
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
        // pymavlink's HEARTBEAT from system 1, component 1, and the HIGHRES_IMU that arrived
        // for the IMU besides its RAW_IMU.
        assert_eq!(
            d.link_events(),
            [
                LinkEvent::Heartbeat {
                    from: frame::AUTOPILOT,
                    autopilot: mavlink::dialects::common::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                    mav_type: mavlink::dialects::common::MavType::MAV_TYPE_QUADROTOR,
                },
                LinkEvent::AlsoArrives {
                    kind: ImuMessage::Highres,
                    followed: ImuMessage::Raw,
                },
            ]
        );
        assert!(d.link_events().is_empty(), "taken once");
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
