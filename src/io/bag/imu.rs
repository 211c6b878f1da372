//! What is kept of a `sensor_msgs/Imu` message, whatever its encoding: the header stamp and the
//! two triads in SI units. Orientation, covariances and the frame id are not needed for the
//! calibration and are skipped.
//!
//! Both payload decoders ([`super::ros2::cdr`], [`super::ros1::imu`]) read through [`Fields`],
//! which never reads past the payload and names the field it was reading when it ends.

use nalgebra::Vector3;

/// One IMU message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    /// Header stamp, nanoseconds since the epoch (or whatever the driver's clock counts).
    pub stamp_ns: i64,
    /// Angular velocity, rad/s.
    pub gyr: Vector3<f64>,
    /// Linear acceleration, m/s^2.
    pub acc: Vector3<f64>,
}

/// Why a payload is not an IMU message: the field and what it should have been.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PayloadError {
    pub field: &'static str,
    pub expected: String,
}

impl PayloadError {
    pub fn new(field: &'static str, expected: impl Into<String>) -> Self {
        Self {
            field,
            expected: expected.into(),
        }
    }
}

/// A cursor over a payload: little or big endian, with CDR's alignment (relative to `origin`)
/// or none (ROS 1).
pub struct Fields<'a> {
    data: &'a [u8],
    pos: usize,
    origin: usize,
    big_endian: bool,
    align: bool,
}

impl<'a> Fields<'a> {
    pub fn new(data: &'a [u8], origin: usize, big_endian: bool, align: bool) -> Self {
        Self {
            data,
            pos: origin,
            origin,
            big_endian,
            align,
        }
    }

    /// The message ends before the `n` bytes of `field`.
    #[cold]
    #[inline(never)]
    fn short(&self, n: usize, field: &'static str) -> PayloadError {
        PayloadError::new(
            field,
            format!(
                "{n} more bytes at byte {}, found the end of the {}-byte message",
                self.pos,
                self.data.len()
            ),
        )
    }

    #[inline]
    fn take<const N: usize>(&mut self, field: &'static str) -> Result<[u8; N], PayloadError> {
        if self.align {
            let rel = self.pos - self.origin;
            self.pos += (N - rel % N) % N;
        }
        let Some(bytes) = self
            .pos
            .checked_add(N)
            .and_then(|end| self.data.get(self.pos..end))
        else {
            return Err(self.short(N, field));
        };
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        self.pos += N;
        if self.big_endian {
            out.reverse();
        }
        Ok(out)
    }

    pub fn u32(&mut self, field: &'static str) -> Result<u32, PayloadError> {
        self.take::<4>(field).map(u32::from_le_bytes)
    }

    pub fn i32(&mut self, field: &'static str) -> Result<i32, PayloadError> {
        self.take::<4>(field).map(i32::from_le_bytes)
    }

    pub fn f64(&mut self, field: &'static str) -> Result<f64, PayloadError> {
        self.take::<8>(field).map(f64::from_le_bytes)
    }

    /// A finite f64 (a NaN or infinite reading is a driver's error, not a sample).
    pub fn finite(&mut self, field: &'static str) -> Result<f64, PayloadError> {
        let v = self.f64(field)?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(PayloadError::new(
                field,
                format!("a finite number, found {v}"),
            ))
        }
    }

    /// Skip `n` f64s (orientation, covariances): one bounds check, no reads.
    pub fn skip_f64s(&mut self, n: usize, field: &'static str) -> Result<(), PayloadError> {
        if self.align {
            let rel = self.pos - self.origin;
            self.pos += (8 - rel % 8) % 8;
        }
        match self
            .pos
            .checked_add(8 * n)
            .filter(|&e| e <= self.data.len())
        {
            Some(end) => {
                self.pos = end;
                Ok(())
            }
            None => Err(self.short(8 * n, field)),
        }
    }

    /// Skip a string of `len` bytes (its length already read).
    pub fn skip_bytes(&mut self, len: u32, field: &'static str) -> Result<(), PayloadError> {
        let end = usize::try_from(len)
            .ok()
            .and_then(|l| self.pos.checked_add(l))
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                PayloadError::new(
                    field,
                    format!(
                        "a string of {len} bytes at byte {}, found the end of the {}-byte message",
                        self.pos,
                        self.data.len()
                    ),
                )
            })?;
        self.pos = end;
        Ok(())
    }

    /// The three fields of a `geometry_msgs/Vector3`.
    pub fn vector3(&mut self, names: [&'static str; 3]) -> Result<Vector3<f64>, PayloadError> {
        Ok(Vector3::new(
            self.finite(names[0])?,
            self.finite(names[1])?,
            self.finite(names[2])?,
        ))
    }

    /// The rest of the message after the fields before: orientation, angular velocity and
    /// linear acceleration with their covariances, which every encoding lays out alike.
    pub fn imu_body(&mut self) -> Result<(Vector3<f64>, Vector3<f64>), PayloadError> {
        self.skip_f64s(4, "orientation")?;
        self.skip_f64s(9, "orientation_covariance")?;
        let gyr = self.vector3([
            "angular_velocity.x",
            "angular_velocity.y",
            "angular_velocity.z",
        ])?;
        self.skip_f64s(9, "angular_velocity_covariance")?;
        let acc = self.vector3([
            "linear_acceleration.x",
            "linear_acceleration.y",
            "linear_acceleration.z",
        ])?;
        self.skip_f64s(9, "linear_acceleration_covariance")?;
        Ok((gyr, acc))
    }
}

/// Nanoseconds of a stamp, refusing a nanosecond field of a second or more.
pub fn stamp_ns(sec: i64, nanosec: u32) -> Result<i64, PayloadError> {
    if nanosec >= 1_000_000_000 {
        return Err(PayloadError::new(
            "header.stamp.nanosec",
            format!("less than 1000000000, found {nanosec}"),
        ));
    }
    Ok(sec * 1_000_000_000 + i64::from(nanosec))
}
