//! MAVLink frames as the [`Sniffer`](crate::wire::sniff::Sniffer) sees them: the decoder's own
//! greedy scan ([`head`]), one byte at a time, counting frames, runs of frames that follow each
//! other, the messages seen and the IMU messages among them, without keeping any message.
//!
//! Invariants: the counts depend only on the bytes, not on how they were cut; at most one frame
//! ([`MAX_FRAME`] bytes) is held; at most [`MAX_NAMES`] message names are kept.

use mavlink::Message;

use super::frame::{self, head, Head, MAX_FRAME};
use super::imu::imu_sample;
use super::kind::ImuMessage;

/// Distinct message names kept for a diagnosis.
pub const MAX_NAMES: usize = 12;

/// The scan's state; see the module docs.
#[derive(Debug, Clone, Default)]
pub struct FrameScan {
    buf: Vec<u8>,
    /// Valid frames (checksum, known message).
    pub frames: u64,
    /// Valid frames in a row so far (frames of other dialects between them do not break it).
    pub run: usize,
    pub max_run: usize,
    /// Message names seen, with their counts, in the order first seen.
    pub names: Vec<(&'static str, u64)>,
    /// IMU messages seen: kind, IMU index.
    pub imus: Vec<(ImuMessage, u8)>,
}

impl FrameScan {
    /// One more byte.
    pub fn push(&mut self, b: u8) {
        if self.buf.is_empty() && b != frame::STX_V1 && b != frame::STX_V2 {
            // Not a frame start: the common case of a non-MAVLink stream costs no buffering.
            self.run = 0;
            return;
        }
        self.buf.push(b);
        loop {
            match head(&self.buf) {
                Head::Wait => break,
                Head::Skip | Head::Bad => {
                    self.run = 0;
                    self.buf.remove(0);
                    self.skip_to_start();
                }
                Head::Other(n) => {
                    self.buf.drain(..n);
                }
                Head::Frame { len, msg, .. } => {
                    self.frames += 1;
                    self.run += 1;
                    self.max_run = self.max_run.max(self.run);
                    if let Some(m) = msg {
                        self.note(&m);
                    }
                    self.buf.drain(..len);
                    self.skip_to_start();
                }
            }
            if self.buf.is_empty() {
                break;
            }
        }
        debug_assert!(self.buf.len() <= MAX_FRAME + 1);
    }

    /// Drop bytes up to the next start byte: what the scan would skip one at a time.
    fn skip_to_start(&mut self) {
        let start = self
            .buf
            .iter()
            .position(|&b| b == frame::STX_V1 || b == frame::STX_V2)
            .unwrap_or(self.buf.len());
        if start > 0 {
            self.run = 0;
            self.buf.drain(..start);
        }
    }

    fn note(&mut self, m: &mavlink::dialects::common::MavMessage) {
        let name = m.message_name();
        match self.names.iter().position(|(n, _)| *n == name) {
            Some(i) => self.names[i].1 += 1,
            None if self.names.len() < MAX_NAMES => self.names.push((name, 1)),
            None => {}
        }
        if let Some((kind, index, _)) = imu_sample(m) {
            if !self.imus.contains(&(kind, index)) {
                self.imus.push((kind, index));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::mavlink::encode_v2;
    use mavlink::dialects::common::{MavMessage, HEARTBEAT_DATA, SCALED_IMU2_DATA};

    fn scan(bytes: &[u8]) -> FrameScan {
        let mut s = FrameScan::default();
        for &b in bytes {
            s.push(b);
        }
        s
    }

    #[test]
    fn runs_names_and_imus() {
        let hb = encode_v2(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()), 0);
        let imu = encode_v2(&MavMessage::SCALED_IMU2(SCALED_IMU2_DATA::default()), 1);
        let mut b = b"xx".to_vec();
        b.extend(&hb);
        b.extend(&imu);
        b.push(0x00);
        b.extend(&hb);
        let s = scan(&b);
        assert_eq!((s.frames, s.max_run, s.run), (3, 2, 1));
        assert_eq!(s.names, [("HEARTBEAT", 2), ("SCALED_IMU2", 1)]);
        assert_eq!(s.imus, [(ImuMessage::Scaled, 1)]);
    }

    #[test]
    fn a_false_start_does_not_hide_the_frame_after_it() {
        let hb = encode_v2(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()), 0);
        // 0xFE with a length that runs into the real frame: a bad checksum, then the frame.
        let mut b = vec![0xFE, 3, 0, 0];
        b.extend(&hb);
        b.extend(&hb);
        assert_eq!(scan(&b).frames, 2);
    }
}
