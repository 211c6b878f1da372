//! ROS 2 bags: rosbag2's two storages ([`mcap`], [`sqlite`]) and the CDR payload ([`cdr`]).
//!
//! A message stored with rosbag2's message-mode compression is a zstd frame around the CDR
//! payload; it is told by the zstd magic (a CDR payload starts with a zero byte), so a lone
//! `.db3` file is read right without its metadata.yaml.

pub mod cdr;
pub mod mcap;
pub mod sqlite;

use super::imu::{Imu, PayloadError};

const ZSTD_MAGIC: [u8; 4] = [0x28, 0xb5, 0x2f, 0xfd];

/// A decompressed IMU message is a few hundred bytes; a frame claiming more is not one.
const MAX_MESSAGE: usize = 1 << 20;

/// Decode a CDR Imu, decompressing it first when it is a zstd frame.
pub fn decode_cdr_imu(data: &[u8]) -> Result<Imu, PayloadError> {
    if data.starts_with(&ZSTD_MAGIC) {
        // The frame's declared size when it has one, so a message costs its own size only.
        let cap = match zstd::zstd_safe::get_frame_content_size(data) {
            Ok(Some(n)) => usize::try_from(n).unwrap_or(MAX_MESSAGE).min(MAX_MESSAGE),
            _ => MAX_MESSAGE,
        };
        let plain = zstd::bulk::decompress(data, cap).map_err(|e| {
            PayloadError::new(
                "message (zstd, message-mode compression)",
                format!("a zstd frame of at most {MAX_MESSAGE} bytes: {e}"),
            )
        })?;
        return cdr::decode_imu(&plain);
    }
    cdr::decode_imu(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zstd_framed_message_is_decompressed() {
        let plain = cdr::tests::encode(false, 3, 4, "imu", [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]);
        let packed = zstd::bulk::compress(&plain, 3).unwrap();
        assert_eq!(
            decode_cdr_imu(&packed).unwrap(),
            cdr::decode_imu(&plain).unwrap()
        );
        let e = decode_cdr_imu(&packed[..packed.len() - 3]).unwrap_err();
        assert!(e.field.contains("zstd"), "{e:?}");
    }
}
