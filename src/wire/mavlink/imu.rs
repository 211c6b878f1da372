//! MAVLink's IMU messages as samples: which messages carry an IMU, in what units, with which
//! clock, and how a user names them.
//!
//! Samples are in each message's own units, as every decoder here gives them: counts for
//! `RAW_IMU` (by the MAVLink spec raw sensor values; ArduPilot fills it with its calibrated
//! accelerometer in mG and gyroscope in mrad/s), mG and mrad/s for `SCALED_IMU*`, m/s^2 and
//! rad/s for `HIGHRES_IMU`; [`ImuMessage::nominal_scales`] converts the latter two. The device
//! time is the message's own field (`time_usec` or `time_boot_ms`).

use std::fmt;
use std::str::FromStr;

use mavlink::dialects::common::MavMessage;

use crate::wire::decode::WireSample;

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

/// One IMU reading out of a message: kind, IMU index, sample.
pub(super) fn imu_sample(msg: &MavMessage) -> Option<(ImuMessage, u8, WireSample)> {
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
