//! MAVLink framing, both ways: where a frame starts and ends in a byte buffer and whether its
//! checksum holds ([`head`]), and a message as the bytes of a frame ([`encode`]).
//!
//! A frame: `0xFE len seq sys comp msgid payload crc` (v1, 8 bytes around the payload), or
//! `0xFD len incompat compat seq sys comp msgid[3] payload crc [signature]` (v2, 12 bytes, and
//! 13 more when the incompat flag 0x01 says the frame is signed; the signature is skipped, not
//! checked: the recorder reads, it does not trust). The checksum is CRC-16/MCRF4XX over the
//! bytes after the start byte and the message's CRC extra byte.
//!
//! Invariant: [`head`] decides only on the bytes it is given (else [`Head::Wait`]), never looks
//! past one frame and never panics, so a decoder or sniffer built on it is split-invariant and
//! holds at most [`MAX_FRAME`] bytes.

use mavlink::dialects::common::MavMessage;
use mavlink::{MavlinkVersion, Message};

pub const STX_V1: u8 = 0xFE;
pub const STX_V2: u8 = 0xFD;
/// Incompat flag of a signed v2 frame.
pub const SIGNED: u8 = 0x01;
pub const SIGNATURE_LEN: usize = 13;
/// The longest frame: a v2 header, 255 payload bytes, the checksum and a signature.
pub const MAX_FRAME: usize = 10 + 255 + 2 + SIGNATURE_LEN;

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

/// Who sent a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Origin {
    pub system: u8,
    pub component: u8,
}

/// What a buffer starts with.
#[derive(Debug)]
pub enum Head {
    /// Not enough bytes to tell yet.
    Wait,
    /// Not the start of a frame: skip one byte.
    Skip,
    /// A frame whose checksum does not match: skip its start byte.
    Bad,
    /// A frame of `n` bytes of a message the dialect does not define.
    Other(usize),
    /// A valid frame of `n` bytes: who sent it, its message id and its message (`None`: the
    /// payload did not parse).
    Frame {
        len: usize,
        origin: Origin,
        id: u32,
        msg: Option<Box<MavMessage>>,
    },
}

/// Look at the start of `b`; decides only on bytes it has (else `Wait`), so that the result
/// does not depend on how the stream was cut.
pub fn head(b: &[u8]) -> Head {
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
    let (id, origin) = match version {
        MavlinkVersion::V1 => (u32::from(b[5]), (b[3], b[4])),
        MavlinkVersion::V2 => (
            u32::from(b[7]) | u32::from(b[8]) << 8 | u32::from(b[9]) << 16,
            (b[5], b[6]),
        ),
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
    Head::Frame {
        len: n,
        origin: Origin {
            system: origin.0,
            component: origin.1,
        },
        id,
        msg,
    }
}

/// `msg` as an unsigned frame of `version` from `origin` with sequence number `seq`. A v2
/// payload is truncated of its trailing zeros, as MAVLink 2 senders do; a v1 frame carries
/// the whole payload without extensions.
pub fn encode(msg: &MavMessage, version: MavlinkVersion, seq: u8, origin: Origin) -> Vec<u8> {
    let mut payload = [0u8; 255];
    let n = msg.ser(version, &mut payload);
    let id = msg.message_id();
    let mut f = match version {
        MavlinkVersion::V2 => {
            let mut f = vec![STX_V2, n as u8, 0, 0, seq, origin.system, origin.component];
            f.extend_from_slice(&id.to_le_bytes()[..3]);
            f
        }
        MavlinkVersion::V1 => vec![
            STX_V1,
            n as u8,
            seq,
            origin.system,
            origin.component,
            id as u8,
        ],
    };
    f.extend_from_slice(&payload[..n]);
    let crc = frame_crc(&f[1..], MavMessage::extra_crc(id));
    f.extend_from_slice(&crc.to_le_bytes());
    f
}

/// System 1, component 1: an autopilot, as tests and the simulator send.
pub const AUTOPILOT: Origin = Origin {
    system: 1,
    component: 1,
};

/// `msg` as a v2 frame from [`AUTOPILOT`]: for tests and the simulator.
pub fn encode_v2(msg: &MavMessage, seq: u8) -> Vec<u8> {
    encode(msg, MavlinkVersion::V2, seq, AUTOPILOT)
}

/// `msg` as a v1 frame from [`AUTOPILOT`], as [`encode_v2`].
pub fn encode_v1(msg: &MavMessage, seq: u8) -> Vec<u8> {
    encode(msg, MavlinkVersion::V1, seq, AUTOPILOT)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::HEARTBEAT_DATA;

    #[test]
    fn the_checksum_is_mcrf4xx() {
        // The check value of CRC-16/MCRF4XX ("123456789" -> 0x6F91).
        assert_eq!(crc_accumulate(0xFFFF, b"123456789"), 0x6F91);
    }

    #[test]
    fn a_frame_names_its_sender_and_message_in_both_versions() {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let from = Origin {
            system: 255,
            component: 190,
        };
        for v in [MavlinkVersion::V1, MavlinkVersion::V2] {
            let f = encode(&hb, v, 7, from);
            let Head::Frame {
                len,
                origin,
                id,
                msg,
            } = head(&f)
            else {
                panic!("{v:?}: not a frame");
            };
            assert_eq!((len, origin, id), (f.len(), from, 0));
            assert!(matches!(msg.as_deref(), Some(MavMessage::HEARTBEAT(_))));
            // One byte short: wait; the first byte changed: not a frame start.
            assert!(matches!(head(&f[..f.len() - 1]), Head::Wait));
            let mut g = f.clone();
            g[0] = 0x00;
            assert!(matches!(head(&g), Head::Skip));
        }
    }
}
