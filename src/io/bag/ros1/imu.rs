//! `sensor_msgs/Imu` in ROS 1's serialisation: little endian, packed (no alignment), the header
//! `seq` u32, `stamp` secs u32 + nsecs u32, `frame_id` u32 length + bytes, then the f64s.
//!
//! Invariant: nothing past the payload is read, whatever the lengths inside it say.

use super::super::imu::{stamp_ns, Fields, Imu, PayloadError};

/// `sensor_msgs/Imu`'s md5sum: a connection with this type and another sum has another layout.
pub const IMU_MD5: &str = "6a62c6daae103f4ff57a132d6f95cec2";

pub fn decode_imu(data: &[u8]) -> Result<Imu, PayloadError> {
    let mut f = Fields::new(data, 0, false, false);
    f.u32("header.seq")?;
    let secs = f.u32("header.stamp.secs")?;
    let nsecs = f.u32("header.stamp.nsecs")?;
    let stamp_ns = stamp_ns(i64::from(secs), nsecs).map_err(|mut e| {
        e.field = "header.stamp.nsecs";
        e
    })?;
    let len = f.u32("header.frame_id")?;
    f.skip_bytes(len, "header.frame_id")?;
    let (gyr, acc) = f.imu_body()?;
    Ok(Imu { stamp_ns, gyr, acc })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    pub(crate) fn encode(
        seq: u32,
        secs: u32,
        nsecs: u32,
        frame: &str,
        gyr: [f64; 3],
        acc: [f64; 3],
    ) -> Vec<u8> {
        let mut v = Vec::new();
        v.extend(seq.to_le_bytes());
        v.extend(secs.to_le_bytes());
        v.extend(nsecs.to_le_bytes());
        v.extend((frame.len() as u32).to_le_bytes());
        v.extend(frame.as_bytes());
        let mut d = vec![0.0, 0.0, 0.0, 1.0];
        d.extend([0.0; 9]);
        d.extend(gyr);
        d.extend([0.0; 9]);
        d.extend(acc);
        d.extend([0.0; 9]);
        for x in d {
            v.extend(x.to_le_bytes());
        }
        v
    }

    #[test]
    fn decodes_packed_fields() {
        let b = encode(
            7,
            1_600_000_000,
            5,
            "imu_link",
            [0.5, 0.25, -1.0],
            [0.0, 0.0, 9.81],
        );
        assert_eq!(b.len(), 4 * 4 + 8 + 37 * 8);
        let m = decode_imu(&b).unwrap();
        assert_eq!(m.stamp_ns, 1_600_000_000_000_000_005);
        assert_eq!(m.gyr.as_slice(), &[0.5, 0.25, -1.0]);
        assert_eq!(m.acc.as_slice(), &[0.0, 0.0, 9.81]);
    }

    #[test]
    fn a_short_message_names_the_field() {
        let b = encode(7, 1, 5, "", [0.0; 3], [0.0; 3]);
        assert_eq!(
            decode_imu(&b[..b.len() - 1]).unwrap_err().field,
            "linear_acceleration_covariance"
        );
        assert_eq!(decode_imu(&b[..6]).unwrap_err().field, "header.stamp.secs");
        let b = encode(7, 1, 2_000_000_000, "", [0.0; 3], [0.0; 3]);
        assert_eq!(decode_imu(&b).unwrap_err().field, "header.stamp.nsecs");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = decode_imu(&data);
        }
    }
}
