//! MAVLink's IMU messages as samples: the reading each message carries, in its own units and
//! with its own clock.
//!
//! Samples are in each message's own units, as every decoder here gives them: counts for
//! `RAW_IMU` (by the MAVLink spec raw sensor values; ArduPilot fills it with its calibrated
//! accelerometer in mG and gyroscope in mrad/s), mG and mrad/s for `SCALED_IMU*`, m/s^2 and
//! rad/s for `HIGHRES_IMU`; [`ImuMessage::nominal_scales`] converts the latter two. The device
//! time is the message's own field (`time_usec` or `time_boot_ms`).

use mavlink::dialects::common::MavMessage;

use super::kind::ImuMessage;
use crate::wire::decode::WireSample;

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
        mag: None,
    }
}
