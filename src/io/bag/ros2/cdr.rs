//! `sensor_msgs/msg/Imu` in CDR, as rosbag2 stores ROS 2 messages.
//!
//! A payload starts with the 4-byte encapsulation header (`00 01` little endian, `00 00` big
//! endian, then two option bytes); every primitive is aligned to its size counted from after
//! that header. A message stored with rosbag2's message-mode compression is a zstd frame
//! holding that payload ([`super::decode_cdr_imu`] undoes it first).
//!
//! Invariant: nothing past the payload is read, whatever the lengths inside it say.

use super::super::imu::{stamp_ns, Fields, Imu, PayloadError};

/// Decode one CDR payload.
pub fn decode_imu(data: &[u8]) -> Result<Imu, PayloadError> {
    let big_endian = match data.get(..2) {
        Some([0, 1]) | Some([0, 3]) => false,
        Some([0, 0]) | Some([0, 2]) => true,
        Some(h) => {
            return Err(PayloadError::new(
                "encapsulation header",
                format!("CDR (00 01 or 00 00), found {:02x} {:02x}", h[0], h[1]),
            ))
        }
        None => {
            return Err(PayloadError::new(
                "encapsulation header",
                format!("4 bytes, found a {}-byte message", data.len()),
            ))
        }
    };
    if data.len() < 4 {
        return Err(PayloadError::new(
            "encapsulation header",
            format!("4 bytes, found a {}-byte message", data.len()),
        ));
    }
    let mut f = Fields::new(data, 4, big_endian, true);
    let sec = f.i32("header.stamp.sec")?;
    let nanosec = f.u32("header.stamp.nanosec")?;
    let stamp_ns = stamp_ns(i64::from(sec), nanosec)?;
    let len = f.u32("header.frame_id")?;
    f.skip_bytes(len, "header.frame_id")?;
    let (gyr, acc) = f.imu_body()?;
    Ok(Imu { stamp_ns, gyr, acc })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A CDR Imu as rclcpp lays it out: little or big endian, the frame id with its NUL.
    pub(crate) fn encode(
        big: bool,
        sec: i32,
        nsec: u32,
        frame: &str,
        gyr: [f64; 3],
        acc: [f64; 3],
    ) -> Vec<u8> {
        let mut v = vec![0, if big { 0 } else { 1 }, 0, 0];
        let pad = |v: &mut Vec<u8>, n: usize| {
            while !(v.len() - 4).is_multiple_of(n) {
                v.push(0);
            }
        };
        let u32b = |x: u32| {
            if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            }
        };
        let f64b = |x: f64| {
            if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            }
        };
        v.extend(u32b(sec as u32));
        v.extend(u32b(nsec));
        v.extend(u32b(frame.len() as u32 + 1));
        v.extend(frame.as_bytes());
        v.push(0);
        let mut doubles = vec![0.0, 0.0, 0.0, 1.0];
        doubles.extend([0.0; 9]);
        doubles.extend(gyr);
        doubles.extend([0.0; 9]);
        doubles.extend(acc);
        doubles.extend([0.0; 9]);
        for d in doubles {
            pad(&mut v, 8);
            v.extend(f64b(d));
        }
        v
    }

    #[test]
    fn both_endiannesses_decode_to_the_same_message() {
        for big in [false, true] {
            for frame in ["", "imu", "imu_link"] {
                let b = encode(
                    big,
                    1_700_000_000,
                    123_456_789,
                    frame,
                    [0.1, -0.2, 0.3],
                    [1.0, 2.0, 9.8],
                );
                let m = decode_imu(&b).unwrap();
                assert_eq!(m.stamp_ns, 1_700_000_000_123_456_789);
                assert_eq!(m.gyr.as_slice(), &[0.1, -0.2, 0.3]);
                assert_eq!(m.acc.as_slice(), &[1.0, 2.0, 9.8]);
            }
        }
    }

    #[test]
    fn a_cut_message_names_the_field() {
        let b = encode(false, 1, 2, "imu", [0.0; 3], [0.0; 3]);
        let e = decode_imu(&b[..b.len() - 80]).unwrap_err();
        assert_eq!(e.field, "linear_acceleration.z");
        let e = decode_imu(&b[..14]).unwrap_err();
        assert_eq!(e.field, "header.frame_id");
        let e = decode_imu(&[0x28, 0xb5, 0x2f, 0xfd]).unwrap_err();
        assert_eq!(e.field, "encapsulation header");
    }

    #[test]
    fn a_lying_string_length_and_bad_values_are_refused() {
        let mut b = encode(false, 1, 2, "imu", [0.0; 3], [0.0; 3]);
        b[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert_eq!(decode_imu(&b).unwrap_err().field, "header.frame_id");
        let b = encode(false, 1, 2, "imu", [f64::NAN, 0.0, 0.0], [0.0; 3]);
        let e = decode_imu(&b).unwrap_err();
        assert_eq!(
            (e.field, e.expected.as_str()),
            ("angular_velocity.x", "a finite number, found NaN")
        );
        let b = encode(false, 1, 1_000_000_000, "imu", [0.0; 3], [0.0; 3]);
        assert_eq!(decode_imu(&b).unwrap_err().field, "header.stamp.nanosec");
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = decode_imu(&data);
        }

        #[test]
        fn every_truncation_is_an_error(cut in 0usize..400, big in any::<bool>()) {
            let b = encode(big, 5, 6, "frame", [1.0; 3], [2.0; 3]);
            let cut = cut.min(b.len() - 1);
            prop_assert!(decode_imu(&b[..cut]).is_err());
        }
    }
}
