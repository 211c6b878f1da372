//! WitMotion / HiWonder binary frames (WT901, JY901, HWT905, ... in their default protocol).
//!
//! A frame is 11 bytes: `0x55`, a type byte, four little-endian `i16` words, and a checksum
//! that is the low byte of the sum of the first 10 bytes. A `0x51` acceleration frame
//! (ax, ay, az, temperature) followed by a `0x52` angular-rate frame (wx, wy, wz, and a fourth
//! word that is temperature on some models and supply voltage on others) makes one sample.
//! A `0x54` magnetic-field frame (Hx, Hy, Hz, temperature) carries the magnetometer of a 9-axis
//! model (WT901, JY901), usually at a lower rate. Other frame types (`0x50` time, `0x53` angle,
//! ...) are valid but carry nothing the recorder uses; they are skipped and show up only in
//! [`DecodeStats::bytes`].
//!
//! Samples hold the raw `i16` counts (the magnetometer's too); the temperature is the `0x51`
//! frame's fourth word / 100
//! (degrees Celsius, the WitMotion convention), taken from the acceleration frame because that
//! word is a temperature on every model. The format has no device timestamp usable here, so
//! [`WireSample::device_time_s`] is `None`.
//!
//! # Resynchronisation, and what it guarantees
//!
//! A frame start is a `0x55` followed by a type byte in `0x50..=0x5F`; anything else is skipped
//! byte by byte and counted in [`DecodeStats::resync_bytes`]. A start whose 11 bytes fail the
//! checksum is counted in [`DecodeStats::checksum_errors`] and the search resumes at the byte
//! after that `0x55`, not after all 11 bytes, so a real frame that begins inside a torn or
//! corrupt one is still found.
//!
//! - Garbage that contains no `0x55` byte costs nothing but its own bytes: every valid frame
//!   after it is decoded.
//! - A `0x55` in garbage is harmless unless its 11 bytes happen to pass the checksum (about 1 in
//!   4096 for random bytes: 1 in 16 for the type, 1 in 256 for the sum). Such a false frame
//!   swallows the start of a real frame beginning within the next 10 bytes, losing at most that
//!   one frame's sample. The search then resumes inside the real data, where a `0x55` data byte
//!   can again (with the same small odds) pass a false checksum. So every lost pair needs its own
//!   chance checksum match at a `0x55` that is not a real frame start; garbage alone, against
//!   real frames whose data holds no `0x55`, loses at most as many pairs as it holds `0x55`s.
//! - Output stays in stream order; a false frame can add a spurious sample (a false `0x52` after
//!   a `0x51`) but never reorders real ones.
//!
//! # Pairing
//!
//! A `0x51` waits for the next `0x52`, across any other frames and garbage in between. A `0x52`
//! with no `0x51` waiting, or a `0x51` replacing one that was still waiting, counts one
//! [`DecodeStats::incomplete_pairs`].
//!
//! A `0x54` reading waits for the next sample to complete (its `0x52`), wherever it came among
//! the frames, and goes out with it as [`WireSample::mag`], taking that sample's timestamp; each
//! reading goes out once. A second `0x54` before that replaces the first (the newest reading is
//! the one nearest the sample). A `0x54` is never an error and does not touch the pairing.

use super::decode::{DecodeStats, Decoder, WireSample};

/// Bytes in a frame.
pub const FRAME_LEN: usize = 11;
/// First byte of every frame.
pub const SYNC: u8 = 0x55;
/// Acceleration frame: ax, ay, az, temperature.
pub const TYPE_ACC: u8 = 0x51;
/// Angular-rate frame: wx, wy, wz, temperature or voltage.
pub const TYPE_GYR: u8 = 0x52;
/// Magnetic-field frame: Hx, Hy, Hz (raw counts), temperature.
pub const TYPE_MAG: u8 = 0x54;

/// Full scale the device normalises accelerations to: ±16 g over the `i16` range.
const ACC_FULL_SCALE_G: f64 = 16.0;
/// Full scale the device normalises angular rates to: ±2000 deg/s over the `i16` range.
const GYR_FULL_SCALE_DPS: f64 = 2000.0;
/// Standard gravity, m/s^2 per g.
const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// Options for [`WitmotionDecoder`]. There are none yet; the struct exists so that options can
/// be added without changing [`WireFormat`](super::WireFormat).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct WitmotionConfig {}

/// Decoder for WitMotion frames; see the module docs for framing, pairing and resync.
#[derive(Debug, Clone)]
pub struct WitmotionDecoder {
    /// A frame candidate cut off by the end of the last `feed`: empty, or a `0x55` and fewer
    /// than [`FRAME_LEN`] bytes in all. Held so that frames split across reads decode.
    carry: Vec<u8>,
    /// Pairing state and counters.
    core: Core,
}

/// Everything but the carry, so the scan can borrow the carry and the state separately.
#[derive(Debug, Clone, Default)]
struct Core {
    /// Acceleration counts and temperature of a `0x51` waiting for its `0x52`.
    pending: Option<([i16; 3], i16)>,
    /// The newest `0x54` reading, waiting for the next sample to complete.
    pending_mag: Option<[i16; 3]>,
    /// Counters.
    stats: DecodeStats,
}

impl WitmotionDecoder {
    /// A fresh decoder.
    pub fn new(config: WitmotionConfig) -> WitmotionDecoder {
        let WitmotionConfig {} = config;
        WitmotionDecoder {
            carry: Vec::with_capacity(2 * FRAME_LEN),
            core: Core::default(),
        }
    }
}

impl Default for WitmotionDecoder {
    fn default() -> Self {
        WitmotionDecoder::new(WitmotionConfig::default())
    }
}

impl Decoder for WitmotionDecoder {
    fn feed(&mut self, bytes: &[u8], out: &mut Vec<WireSample>) {
        self.core.stats.bytes += bytes.len() as u64;
        let mut input = bytes;
        if !self.carry.is_empty() {
            // Every candidate in the carry starts at most FRAME_LEN - 2 bytes in, so FRAME_LEN - 1
            // more bytes settle them all; scanning just that much keeps the copy small.
            let held = self.carry.len();
            let (head, tail) = input.split_at(input.len().min(FRAME_LEN - 1));
            let mut joined = std::mem::take(&mut self.carry);
            joined.extend_from_slice(head);
            let used = self.core.scan(&joined, out);
            if used >= held {
                // The carry is settled; the scan may also have used part of `head`, and any
                // candidate it stopped at in `head` is looked at again with all of the input.
                input = input.get(used - held..).unwrap_or_default();
                joined.clear();
            } else {
                // A candidate in the carry is still short: only when all the input fit in
                // `head`, so there is nothing more to scan now.
                debug_assert!(tail.is_empty());
                joined.drain(..used);
                input = &[];
            }
            self.carry = joined;
        }
        let used = self.core.scan(input, out);
        self.carry
            .extend_from_slice(input.get(used..).unwrap_or_default());
    }

    fn stats(&self) -> &DecodeStats {
        &self.core.stats
    }

    fn name(&self) -> &'static str {
        "witmotion"
    }

    fn nominal_scales(&self) -> Option<(f64, f64)> {
        let acc_mps2_per_count = ACC_FULL_SCALE_G / 32768.0 * STANDARD_GRAVITY_MPS2;
        let gyr_rads_per_count = GYR_FULL_SCALE_DPS.to_radians() / 32768.0;
        Some((acc_mps2_per_count, gyr_rads_per_count))
    }
}

/// Whether `b` can follow [`SYNC`] as a frame type: WitMotion uses `0x50..=0x5F`.
pub(crate) fn is_frame_type(b: u8) -> bool {
    (0x50..=0x5F).contains(&b)
}

/// Low byte of the sum of the first 10 bytes.
pub(crate) fn checksum(first_ten: &[u8]) -> u8 {
    first_ten.iter().fold(0u8, |sum, &b| sum.wrapping_add(b))
}

/// The four data words of a frame.
fn words(frame: &[u8; FRAME_LEN]) -> [i16; 4] {
    [
        i16::from_le_bytes([frame[2], frame[3]]),
        i16::from_le_bytes([frame[4], frame[5]]),
        i16::from_le_bytes([frame[6], frame[7]]),
        i16::from_le_bytes([frame[8], frame[9]]),
    ]
}

impl Core {
    /// Decode every frame in `buf` that is settled; return how many bytes were used.
    ///
    /// Stops early only at a candidate start (a `0x55` that may yet be a frame) with too few
    /// bytes after it; those bytes must be offered again, with more, in the next call. Each
    /// decision depends only on the bytes from the candidate on, which is what makes the output
    /// independent of how the stream is split.
    fn scan(&mut self, buf: &[u8], out: &mut Vec<WireSample>) -> usize {
        let mut pos = 0;
        loop {
            let rest = buf.get(pos..).unwrap_or_default();
            let Some(skip) = rest.iter().position(|&b| b == SYNC) else {
                self.stats.resync_bytes += rest.len() as u64;
                return buf.len();
            };
            self.stats.resync_bytes += skip as u64;
            pos += skip;
            let candidate = buf.get(pos..).unwrap_or_default();
            match candidate.get(1) {
                None => return pos,
                Some(&t) if !is_frame_type(t) => {
                    // Not a frame start: skip just the 0x55, the next byte may be one.
                    self.stats.resync_bytes += 1;
                    pos += 1;
                    continue;
                }
                Some(_) => {}
            }
            let Some(frame) = candidate.first_chunk::<FRAME_LEN>() else {
                return pos;
            };
            if checksum(&frame[..FRAME_LEN - 1]) == frame[FRAME_LEN - 1] {
                self.frame(frame, out);
                pos += FRAME_LEN;
            } else {
                self.stats.checksum_errors += 1;
                self.stats.resync_bytes += 1;
                pos += 1;
            }
        }
    }

    /// Act on one frame that passed its checksum.
    fn frame(&mut self, frame: &[u8; FRAME_LEN], out: &mut Vec<WireSample>) {
        let [x, y, z, fourth] = words(frame);
        match frame[1] {
            TYPE_ACC => {
                // A 0x51 still waiting has lost its 0x52: its sample is gone.
                let orphaned = self.pending.replace(([x, y, z], fourth)).is_some();
                if orphaned {
                    self.stats.incomplete_pairs += 1;
                }
            }
            TYPE_GYR => match self.pending.take() {
                Some((acc, temp_centi)) => {
                    self.stats.samples += 1;
                    out.push(WireSample {
                        device_time_s: None,
                        acc: acc.map(f64::from),
                        gyr: [x, y, z].map(f64::from),
                        temperature_c: Some(f64::from(temp_centi) / 100.0),
                        mag: self.pending_mag.take().map(|m| m.map(f64::from)),
                    });
                }
                None => self.stats.incomplete_pairs += 1,
            },
            TYPE_MAG => self.pending_mag = Some([x, y, z]),
            _ => {}
        }
    }
}

/// One frame of type `kind` carrying `words`, checksum included.
pub fn encode_witmotion_frame(kind: u8, words: [i16; 4]) -> [u8; FRAME_LEN] {
    let mut frame = [0u8; FRAME_LEN];
    frame[0] = SYNC;
    frame[1] = kind;
    for (slot, word) in frame[2..FRAME_LEN - 1].chunks_exact_mut(2).zip(words) {
        slot.copy_from_slice(&word.to_le_bytes());
    }
    frame[FRAME_LEN - 1] = checksum(&frame[..FRAME_LEN - 1]);
    frame
}

/// A `0x54` magnetic-field frame of raw counts, the temperature in hundredths of a degree
/// Celsius in its fourth word.
pub fn encode_witmotion_mag_frame(mag: [i16; 3], temp_centi: i16) -> [u8; FRAME_LEN] {
    encode_witmotion_frame(TYPE_MAG, [mag[0], mag[1], mag[2], temp_centi])
}

/// A `0x51` frame then a `0x52` frame: one sample of raw counts, the temperature in hundredths
/// of a degree Celsius in both frames' fourth word.
pub fn encode_witmotion_pair(acc: [i16; 3], gyr: [i16; 3], temp_centi: i16) -> [u8; 22] {
    let mut pair = [0u8; 2 * FRAME_LEN];
    let (a, g) = pair.split_at_mut(FRAME_LEN);
    a.copy_from_slice(&encode_witmotion_frame(
        TYPE_ACC,
        [acc[0], acc[1], acc[2], temp_centi],
    ));
    g.copy_from_slice(&encode_witmotion_frame(
        TYPE_GYR,
        [gyr[0], gyr[1], gyr[2], temp_centi],
    ));
    pair
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    type Pair = ([i16; 3], [i16; 3], i16);

    fn expected(&(acc, gyr, temp): &Pair) -> WireSample {
        WireSample {
            device_time_s: None,
            acc: acc.map(f64::from),
            gyr: gyr.map(f64::from),
            temperature_c: Some(f64::from(temp) / 100.0),
            mag: None,
        }
    }

    fn decode(input: &[u8]) -> (Vec<WireSample>, DecodeStats) {
        let mut d = WitmotionDecoder::default();
        let mut out = Vec::new();
        d.feed(input, &mut out);
        (out, d.stats().clone())
    }

    /// Checksums worked out by hand, so the encoder is checked too.
    const HAND_BUILT: [u8; 22] = [
        0x55, 0x51, 0xE8, 0x03, 0x18, 0xFC, 0x00, 0x40, 0xC4, 0x09,
        0xB2, // 1000, -1000, 16384, 2500
        0x55, 0x52, 0xFF, 0xFF, 0x02, 0x00, 0x2C, 0x01, 0xC4, 0x09, 0xA1, // -1, 2, 300, 2500
    ];

    #[test]
    fn hand_built_pair_decodes_to_known_counts() {
        let (out, stats) = decode(&HAND_BUILT);
        assert_eq!(
            out,
            vec![WireSample {
                device_time_s: None,
                acc: [1000.0, -1000.0, 16384.0],
                gyr: [-1.0, 2.0, 300.0],
                temperature_c: Some(25.0),
                mag: None,
            }]
        );
        assert_eq!(
            stats,
            DecodeStats {
                samples: 1,
                bytes: 22,
                ..DecodeStats::default()
            }
        );
        assert_eq!(
            encode_witmotion_pair([1000, -1000, 16384], [-1, 2, 300], 2500),
            HAND_BUILT
        );
    }

    #[test]
    fn temperature_is_hundredths_and_negative_counts_survive() {
        let (out, _) = decode(&encode_witmotion_pair(
            [i16::MIN, i16::MAX, 0],
            [-32768, 32767, -1],
            -1234,
        ));
        assert_eq!(out[0].acc, [-32768.0, 32767.0, 0.0]);
        assert_eq!(out[0].gyr, [-32768.0, 32767.0, -1.0]);
        assert_eq!(out[0].temperature_c, Some(-12.34));
    }

    #[test]
    fn nominal_scales_are_datasheet_full_scales() {
        let Some((acc, gyr)) = WitmotionDecoder::default().nominal_scales() else {
            panic!("witmotion implies scales");
        };
        // 16 g over 32768 counts; 2000 deg/s over 32768 counts.
        assert!((acc * 32768.0 - 16.0 * 9.80665).abs() < 1e-12, "{acc}");
        assert!((gyr * 32768.0 - 2000.0 * std::f64::consts::PI / 180.0).abs() < 1e-12);
    }

    /// Several pairs with the other frame types a default WitMotion stream carries.
    fn realistic_stream() -> (Vec<u8>, Vec<WireSample>) {
        let pairs: [Pair; 4] = [
            ([1, 2, 3], [4, 5, 6], 2501),
            ([-16384, 0x5555, 0x55], [0x5500, -0x55, 21845], 2502),
            ([0, 0, 0], [0, 0, 0], 0),
            ([i16::MAX, i16::MIN, 7], [8, 9, 10], -500),
        ];
        let mut s = Vec::new();
        let mut want = Vec::new();
        for (i, p) in pairs.iter().enumerate() {
            s.extend_from_slice(&encode_witmotion_frame(0x50, [i as i16, 0x55, 0, 0]));
            s.extend_from_slice(&encode_witmotion_pair(p.0, p.1, p.2));
            s.extend_from_slice(&encode_witmotion_frame(0x53, [100, -100, 0x5555, 0]));
            s.extend_from_slice(&encode_witmotion_mag_frame([i as i16, -2, 0x5555], 2500));
            // The reading after a pair rides on the next one.
            let mag = i.checked_sub(1).map(|k| [k as f64, -2.0, 21845.0]);
            want.push(WireSample { mag, ..expected(p) });
        }
        s.extend_from_slice(&encode_witmotion_pair([9, 9, 9], [9, 9, 9], 9)[..15]);
        (s, want)
    }

    #[test]
    fn hand_built_mag_frame_decodes_to_known_counts() {
        // 100, -200, 300, 2500; checksum 0x3E worked out by hand.
        const MAG: [u8; 11] = [
            0x55, 0x54, 0x64, 0x00, 0x38, 0xFF, 0x2C, 0x01, 0xC4, 0x09, 0x3E,
        ];
        assert_eq!(encode_witmotion_mag_frame([100, -200, 300], 2500), MAG);
        let (out, stats) = decode(&[&MAG[..], &HAND_BUILT].concat());
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].mag, Some([100.0, -200.0, 300.0]));
        assert_eq!(out[0].acc, [1000.0, -1000.0, 16384.0]);
        assert_eq!(
            stats,
            DecodeStats {
                samples: 1,
                bytes: 33,
                ..DecodeStats::default()
            }
        );
    }

    #[test]
    fn a_mag_reading_rides_on_the_next_completed_sample_once() {
        let acc = encode_witmotion_frame(TYPE_ACC, [1, 2, 3, 2500]);
        let gyr = encode_witmotion_frame(TYPE_GYR, [4, 5, 6, 2500]);
        let mag = |k: i16| encode_witmotion_mag_frame([k, -k, 7], 2500);
        let input = [
            // Between the halves of a pair, and replaced by a newer one first.
            mag(1),
            acc,
            mag(2),
            gyr,
            // A pair without a reading.
            acc,
            gyr,
            // A 0x52 alone completes nothing: the reading waits for the next whole pair.
            mag(3),
            gyr,
            acc,
            gyr,
            // Left waiting at the end: never sent.
            mag(4),
        ]
        .concat();
        let (out, stats) = decode(&input);
        let mags: Vec<Option<[f64; 3]>> = out.iter().map(|s| s.mag).collect();
        assert_eq!(mags, [Some([2.0, -2.0, 7.0]), None, Some([3.0, -3.0, 7.0])]);
        assert_eq!(stats.incomplete_pairs, 1, "only the lone 0x52");
        assert_eq!((stats.checksum_errors, stats.resync_bytes), (0, 0));
    }

    #[test]
    fn other_frame_types_ignored_but_counted_in_bytes() {
        let (input, want) = realistic_stream();
        let (out, stats) = decode(&input);
        assert_eq!(out, want);
        assert_eq!(
            stats,
            DecodeStats {
                samples: 4,
                bytes: input.len() as u64,
                ..DecodeStats::default()
            }
        );
    }

    #[test]
    fn every_split_point_gives_identical_output() {
        let (input, want) = realistic_stream();
        let (_, whole_stats) = decode(&input);
        for split in 0..=input.len() {
            let (a, b) = input.split_at(split);
            let mut d = WitmotionDecoder::default();
            let mut out = Vec::new();
            d.feed(a, &mut out);
            d.feed(b, &mut out);
            assert_eq!(out, want, "split at {split}");
            assert_eq!(d.stats(), &whole_stats, "split at {split}");
        }
    }

    #[test]
    fn every_pair_of_split_points_with_garbage_gives_identical_output() {
        // Garbage and a corrupt frame make the carry path hold partial candidates.
        let mut input = vec![0x55, 0x00, 0x55, 0x55, 0x51, 1, 2, 3];
        input.extend_from_slice(&encode_witmotion_pair([1, 2, 3], [4, 5, 6], 7));
        let mut bad = encode_witmotion_pair([7, 8, 9], [1, 2, 3], 4);
        bad[5] ^= 0x10;
        input.extend_from_slice(&bad);
        input.extend_from_slice(&encode_witmotion_pair([-7, -8, -9], [-1, -2, -3], -4));
        let (whole, whole_stats) = decode(&input);
        assert_eq!(whole.len(), 2);
        for i in 0..=input.len() {
            for j in i..=input.len() {
                let mut d = WitmotionDecoder::default();
                let mut out = Vec::new();
                d.feed(&input[..i], &mut out);
                d.feed(&input[i..j], &mut out);
                d.feed(&input[j..], &mut out);
                assert_eq!(out, whole, "splits at {i}, {j}");
                assert_eq!(d.stats(), &whole_stats, "splits at {i}, {j}");
            }
        }
    }

    #[test]
    fn one_byte_at_a_time_gives_identical_output() {
        let (input, want) = realistic_stream();
        let (_, whole_stats) = decode(&input);
        let mut d = WitmotionDecoder::default();
        let mut out = Vec::new();
        for b in &input {
            d.feed(std::slice::from_ref(b), &mut out);
            d.feed(&[], &mut out);
            assert!(d.carry.len() < FRAME_LEN);
        }
        assert_eq!(out, want);
        assert_eq!(d.stats(), &whole_stats);
    }

    #[test]
    fn checksum_error_counted_and_following_frames_recovered() {
        let mut input = encode_witmotion_pair([1, 1, 1], [1, 1, 1], 1).to_vec();
        // Corrupt a data byte of the first pair's 0x51 frame; no 0x55 appears inside it.
        input[4] = input[4].wrapping_add(1);
        input.extend_from_slice(&encode_witmotion_pair([2, 2, 2], [2, 2, 2], 2));
        let (out, stats) = decode(&input);
        assert_eq!(out, vec![expected(&([2, 2, 2], [2, 2, 2], 2))]);
        assert_eq!(stats.checksum_errors, 1);
        // The first 0x52 arrives with its 0x51 lost.
        assert_eq!(stats.incomplete_pairs, 1);
        assert_eq!(stats.resync_bytes, 11);
        assert_eq!(stats.samples, 1);
    }

    #[test]
    fn truncated_frame_followed_by_valid_one() {
        // A 0x51 frame cut after 6 bytes (a reset mid-frame), then a whole pair. The torn
        // candidate's 11 bytes run into the real frame and fail the checksum; the search
        // resumes one byte after it and finds the real frame 6 bytes in.
        let mut input = encode_witmotion_pair([3, 3, 3], [3, 3, 3], 3)[..6].to_vec();
        input.extend_from_slice(&encode_witmotion_pair([4, 5, 6], [7, 8, 9], 10));
        let (out, stats) = decode(&input);
        assert_eq!(out, vec![expected(&([4, 5, 6], [7, 8, 9], 10))]);
        assert_eq!(stats.checksum_errors, 1);
        assert_eq!(stats.resync_bytes, 6);
        assert_eq!(stats.incomplete_pairs, 0);
    }

    #[test]
    fn sync_byte_without_frame_type_is_resync_not_checksum_error() {
        let mut input = vec![0x55, 0x00, 0x55, 0xAA, 0x13];
        input.extend_from_slice(&HAND_BUILT);
        let (out, stats) = decode(&input);
        assert_eq!(out.len(), 1);
        assert_eq!(stats.checksum_errors, 0);
        assert_eq!(stats.resync_bytes, 5);
    }

    #[test]
    fn unpaired_frames_count_incomplete_pairs() {
        let acc = encode_witmotion_frame(TYPE_ACC, [1, 2, 3, 4]);
        let gyr = encode_witmotion_frame(TYPE_GYR, [5, 6, 7, 8]);
        let angle = encode_witmotion_frame(0x53, [0, 0, 0, 0]);
        // gyr alone; acc acc gyr (first acc lost); acc angle gyr (pairs across other frames).
        let input = [gyr, acc, acc, gyr, acc, angle, gyr].concat();
        let (out, stats) = decode(&input);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].acc, [1.0, 2.0, 3.0]);
        assert_eq!(out[0].gyr, [5.0, 6.0, 7.0]);
        assert_eq!(out[0].temperature_c, Some(0.04));
        assert_eq!(stats.incomplete_pairs, 2);
    }

    #[test]
    fn false_sync_in_garbage_can_swallow_one_pair_at_worst() {
        // The documented worst case, built on purpose: garbage ending in 0x55 0x53 and five
        // bytes chosen so that those 7 bytes plus the first 4 bytes of the real 0x51 frame pass
        // the checksum. The false frame eats the real frame's start; that sample is lost, the
        // next pair decodes.
        let first = encode_witmotion_pair([1, 2, 3], [4, 5, 6], 7);
        let second = encode_witmotion_pair([8, 9, 10], [11, 12, 13], 14);
        let mut garbage = vec![0x01, 0x02, 0x55, 0x53, 0, 0, 0, 0];
        let partial: u8 = garbage[2..]
            .iter()
            .chain(&first[..3])
            .fold(0u8, |s, &b| s.wrapping_add(b));
        // Checksum position of the false frame is first[3]; choose the last garbage byte so the
        // sum of the false frame's first 10 bytes equals it.
        garbage.push(first[3].wrapping_sub(partial));
        let mut input = garbage.clone();
        input.extend_from_slice(&first);
        input.extend_from_slice(&second);
        let (out, stats) = decode(&input);
        assert_eq!(out, vec![expected(&([8, 9, 10], [11, 12, 13], 14))]);
        assert_eq!(stats.checksum_errors, 0);
        assert_eq!(stats.incomplete_pairs, 1, "the orphaned 0x52");
    }

    /// Whether `frame` holds a 0x55 anywhere but its first byte.
    fn has_stray_sync(frame: &[u8]) -> bool {
        frame.iter().skip(1).any(|&b| b == SYNC)
    }

    /// Length of the longest common subsequence: how many expected samples appear in `out` in
    /// order.
    fn in_order_matches(want: &[WireSample], out: &[WireSample]) -> usize {
        let mut row = vec![0usize; out.len() + 1];
        for w in want {
            let mut diagonal = 0;
            for (j, o) in out.iter().enumerate() {
                let above = row[j + 1];
                row[j + 1] = if w == o {
                    diagonal + 1
                } else {
                    above.max(row[j])
                };
                diagonal = above;
            }
        }
        row[out.len()]
    }

    fn pair() -> impl Strategy<Value = Pair> {
        (any::<[i16; 3]>(), any::<[i16; 3]>(), any::<i16>())
    }

    /// A byte other than 0x55, uniformly.
    fn not_sync() -> impl Strategy<Value = u8> {
        (0u8..=0xFE).prop_map(|b| if b >= SYNC { b + 1 } else { b })
    }

    /// Garbage rich in 0x55 and frame types, so false starts and chance checksum matches occur.
    fn sync_rich() -> impl Strategy<Value = u8> {
        prop_oneof![
            2 => any::<u8>(),
            1 => Just(SYNC),
            1 => prop::sample::select(vec![0x50, TYPE_ACC, TYPE_GYR, 0x53, 0x54]),
        ]
    }

    fn feed_in_chunks(input: &[u8], cuts: &[usize]) -> (Vec<WireSample>, DecodeStats) {
        let mut d = WitmotionDecoder::default();
        let mut out = Vec::new();
        let mut rest = input;
        for &cut in cuts {
            let (a, b) = rest.split_at(cut.min(rest.len()));
            d.feed(a, &mut out);
            rest = b;
        }
        d.feed(rest, &mut out);
        (out, d.stats().clone())
    }

    /// Garbage runs and pairs interleaved: (stream, samples expected, 0x55 bytes in garbage,
    /// real frames holding a stray 0x55).
    fn interleave(runs: &[(Vec<u8>, Pair)]) -> (Vec<u8>, Vec<WireSample>, usize, usize) {
        let mut input = Vec::new();
        let mut want = Vec::new();
        let mut garbage_syncs = 0;
        let mut stray_frames = 0;
        for (garbage, p) in runs {
            garbage_syncs += garbage.iter().filter(|&&b| b == SYNC).count();
            input.extend_from_slice(garbage);
            let encoded = encode_witmotion_pair(p.0, p.1, p.2);
            stray_frames += encoded
                .chunks_exact(FRAME_LEN)
                .filter(|f| has_stray_sync(f))
                .count();
            input.extend_from_slice(&encoded);
            want.push(expected(p));
        }
        (input, want, garbage_syncs, stray_frames)
    }

    /// Garbage, a reading (or none), a pair, and whether the reading comes between the pair's
    /// halves.
    type MagRun = (Vec<u8>, Option<[i16; 3]>, Pair, bool);

    /// Pairs with an optional `0x54` frame before each or between its halves (and garbage
    /// without 0x55 between them):
    /// (stream, samples expected).
    fn with_mag_frames(runs: &[MagRun]) -> (Vec<u8>, Vec<WireSample>) {
        let mut input = Vec::new();
        let mut want = Vec::new();
        let mut waiting = None;
        for (garbage, mag, p, mag_after_acc) in runs {
            input.extend_from_slice(garbage);
            let pair = encode_witmotion_pair(p.0, p.1, p.2);
            let frame = mag.map(|m| encode_witmotion_mag_frame(m, 2400));
            if let (Some(f), false) = (frame, *mag_after_acc) {
                input.extend_from_slice(&f);
            }
            input.extend_from_slice(&pair[..FRAME_LEN]);
            if let (Some(f), true) = (frame, *mag_after_acc) {
                input.extend_from_slice(&f);
            }
            input.extend_from_slice(&pair[FRAME_LEN..]);
            waiting = mag.map(|m| m.map(f64::from)).or(waiting);
            want.push(WireSample {
                mag: waiting.take(),
                ..expected(p)
            });
        }
        (input, want)
    }

    proptest! {
        /// 0x54 frames anywhere around the pairs: every pair recovered with the reading sent
        /// before it, at every split, no error counted, and the counters only grow.
        #[test]
        fn mag_frames_split_anywhere_ride_on_their_sample(
            runs in prop::collection::vec(
                (
                    prop::collection::vec(not_sync(), 0..12),
                    prop::option::of(any::<[i16; 3]>()),
                    pair(),
                    any::<bool>(),
                ),
                1..30,
            ),
            cuts in prop::collection::vec(0usize..64, 0..16),
        ) {
            let (input, want) = with_mag_frames(&runs);
            let mut d = WitmotionDecoder::default();
            let mut out = Vec::new();
            let mut rest = &input[..];
            let mut before = d.stats().clone();
            for &cut in cuts.iter().chain(std::iter::once(&usize::MAX)) {
                let (a, b) = rest.split_at(cut.min(rest.len()));
                d.feed(a, &mut out);
                rest = b;
                let now = d.stats().clone();
                prop_assert!(now.samples >= before.samples && now.bytes >= before.bytes);
                prop_assert!(now.resync_bytes >= before.resync_bytes);
                before = now;
            }
            prop_assert_eq!(&out, &want);
            prop_assert_eq!(d.stats().checksum_errors, 0);
            prop_assert_eq!(d.stats().incomplete_pairs, 0);
            prop_assert_eq!(d.stats().bytes, input.len() as u64);
        }

        #[test]
        fn random_garbage_never_panics(
            input in prop::collection::vec(sync_rich(), 0..3000),
            cuts in prop::collection::vec(0usize..64, 0..16),
        ) {
            let (out, stats) = feed_in_chunks(&input, &cuts);
            prop_assert_eq!(stats.bytes, input.len() as u64);
            prop_assert_eq!(stats.samples, out.len() as u64);
        }

        /// Garbage without 0x55 never looks like a frame start: every pair is recovered, in
        /// order, and every garbage byte is counted as resync.
        #[test]
        fn all_pairs_recovered_after_garbage_without_sync(
            runs in prop::collection::vec(
                (prop::collection::vec(not_sync(), 0..40), pair()),
                1..30,
            ),
            cuts in prop::collection::vec(0usize..64, 0..16),
        ) {
            let (input, want, _, _) = interleave(&runs);
            let (out, stats) = feed_in_chunks(&input, &cuts);
            prop_assert_eq!(&out, &want);
            let garbage: usize = runs.iter().map(|(g, _)| g.len()).sum();
            prop_assert_eq!(stats.resync_bytes, garbage as u64);
            prop_assert_eq!(stats.checksum_errors, 0);
            prop_assert_eq!(stats.incomplete_pairs, 0);
        }

        /// Garbage with 0x55, real frames whose data holds no 0x55: each lost pair needs a false
        /// frame starting at a garbage 0x55, so at most that many pairs are lost.
        #[test]
        fn garbage_sync_bytes_bound_the_pairs_lost(
            runs in prop::collection::vec(
                (
                    prop::collection::vec(sync_rich(), 0..40),
                    pair().prop_filter("no stray 0x55 in the frames", |p| {
                        !encode_witmotion_pair(p.0, p.1, p.2)
                            .chunks_exact(FRAME_LEN)
                            .any(has_stray_sync)
                    }),
                ),
                1..30,
            ),
            cuts in prop::collection::vec(0usize..64, 0..16),
        ) {
            let (input, want, garbage_syncs, _) = interleave(&runs);
            let (out, _) = feed_in_chunks(&input, &cuts);
            let lost = want.len() - in_order_matches(&want, &out);
            prop_assert!(lost <= garbage_syncs, "lost {} > {} syncs", lost, garbage_syncs);
            // Each output sample needs a 0x52 frame; false ones need a false frame.
            prop_assert!(out.len() <= want.len() + garbage_syncs);
        }

        /// Any frames, any garbage: output is in order and the losses are bounded by the 0x55
        /// bytes that can start a false frame (in garbage, or inside real frames).
        #[test]
        fn arbitrary_garbage_loses_pairs_only_at_false_syncs(
            runs in prop::collection::vec(
                (prop::collection::vec(sync_rich(), 0..40), pair()),
                1..30,
            ),
            cuts in prop::collection::vec(0usize..64, 0..16),
        ) {
            let (input, want, garbage_syncs, stray_frames) = interleave(&runs);
            let stray_syncs = input.iter().filter(|&&b| b == SYNC).count()
                - garbage_syncs
                - 2 * runs.len();
            let (out, stats) = feed_in_chunks(&input, &cuts);
            let lost = want.len() - in_order_matches(&want, &out);
            prop_assert!(lost <= garbage_syncs + stray_syncs);
            prop_assert!(out.len() <= want.len() + garbage_syncs + stray_syncs);
            prop_assert_eq!(stats.samples, out.len() as u64);
            // Without false syncs at all, nothing may be lost.
            if garbage_syncs == 0 {
                prop_assert_eq!(lost, 0, "{} frames with stray 0x55", stray_frames);
            }
        }
    }
}
