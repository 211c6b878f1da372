//! The IMU messages by what they carry ([`ImuMessage`]): their names and ids, their units, and
//! how a user names one (`--mavlink-message`). Depends on nothing else of the decoder, so every
//! layer may name a message.

use std::fmt;
use std::str::FromStr;

/// Standard gravity, m/s^2 per g (MAVLink's mG are thousandths of it).
pub const G: f64 = 9.80665;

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

    /// The message id that carries IMU `index`: `SCALED_IMU`, `SCALED_IMU2` and `SCALED_IMU3`
    /// are one IMU each (`None` beyond the third); the others carry the index in a field.
    pub fn message_id(&self, index: u8) -> Option<u32> {
        match (self, index) {
            (ImuMessage::Raw, _) => Some(27),
            (ImuMessage::Highres, _) => Some(105),
            (ImuMessage::Scaled, 0) => Some(26),
            (ImuMessage::Scaled, 1) => Some(116),
            (ImuMessage::Scaled, 2) => Some(129),
            (ImuMessage::Scaled, _) => None,
        }
    }

    /// The name of the message that carries IMU `index` (`SCALED_IMU2` for the second).
    pub fn name_for(&self, index: u8) -> String {
        match (self, index) {
            (ImuMessage::Scaled, 1..=2) => format!("SCALED_IMU{}", index + 1),
            _ => self.name().to_owned(),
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

/// `RAW_IMU`.
impl fmt::Display for ImuMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The value of `--mavlink-message` that is not one of the IMU messages.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "`{0}` is not an IMU message: expected RAW_IMU, SCALED_IMU or HIGHRES_IMU (or their ids 27, \
     26, 105; SCALED_IMU2 and SCALED_IMU3 are SCALED_IMU with --imu-index 1 and 2)"
)]
pub struct NotAnImuMessage(pub String);

/// `RAW_IMU`, `scaled_imu`, `105`: a name in any case or the message id.
impl FromStr for ImuMessage {
    type Err = NotAnImuMessage;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_uppercase().as_str() {
            "RAW_IMU" | "27" => Ok(ImuMessage::Raw),
            "SCALED_IMU" | "26" => Ok(ImuMessage::Scaled),
            "HIGHRES_IMU" | "105" => Ok(ImuMessage::Highres),
            _ => Err(NotAnImuMessage(s.to_owned())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_ids_and_units() {
        for (text, kind) in [
            ("RAW_IMU", ImuMessage::Raw),
            ("scaled_imu", ImuMessage::Scaled),
            (" 105 ", ImuMessage::Highres),
        ] {
            assert_eq!(text.parse::<ImuMessage>(), Ok(kind));
        }
        let e = "SCALED_IMU2".parse::<ImuMessage>().unwrap_err().to_string();
        assert!(e.contains("SCALED_IMU with --imu-index 1"), "{e}");
        assert_eq!(ImuMessage::Scaled.message_id(2), Some(129));
        assert_eq!(ImuMessage::Scaled.message_id(3), None);
        assert_eq!(ImuMessage::Scaled.name_for(1), "SCALED_IMU2");
        assert_eq!(ImuMessage::Raw.message_id(3), Some(27));
        assert_eq!(ImuMessage::Raw.nominal_scales(), None);
        assert_eq!(ImuMessage::Highres.nominal_scales(), Some((1.0, 1.0)));
    }
}
