//! MAVLink's IMU messages as samples: the reading each message carries, in its own units and
//! with its own clock.
//!
//! Samples are in each message's own units, as every decoder here gives them: counts for
//! `RAW_IMU` (by the MAVLink spec raw sensor values; ArduPilot fills it with its calibrated
//! accelerometer in mG and gyroscope in mrad/s), mG and mrad/s for `SCALED_IMU*`, m/s^2 and
//! rad/s for `HIGHRES_IMU`; [`ImuMessage::nominal_scales`] converts the latter two. The device
//! time is the message's own field (`time_usec` or `time_boot_ms`).
//!
//! The magnetometer rides in the same messages, as sent: `RAW_IMU`'s `xmag..zmag` in raw
//! counts, `SCALED_IMU*`'s in mgauss, `HIGHRES_IMU`'s in gauss. Autopilots without a compass
//! send zeros in the integer messages, so all three zero is no reading; `HIGHRES_IMU` says in
//! `fields_updated` (bits 6 to 8) whether its three are new, and only then they are one. A
//! reading that is not finite is none either (the files could not hold it).

use mavlink::dialects::common::{HighresImuUpdatedFlags, MavMessage};

use super::kind::ImuMessage;
use crate::wire::decode::WireSample;

/// One IMU reading out of a message: kind, IMU index, sample.
pub(super) fn imu_sample(msg: &MavMessage) -> Option<(ImuMessage, u8, WireSample)> {
    let cdeg = |t: i16| (t != 0).then(|| f64::from(t) / 100.0);
    let (kind, index, mut s, mag) = match msg {
        MavMessage::RAW_IMU(m) => (
            ImuMessage::Raw,
            m.id,
            sample(
                m.time_usec as f64 / 1e6,
                [m.xacc, m.yacc, m.zacc].map(f64::from),
                [m.xgyro, m.ygyro, m.zgyro].map(f64::from),
                cdeg(m.temperature),
            ),
            counts([m.xmag, m.ymag, m.zmag]),
        ),
        MavMessage::SCALED_IMU(m) => scaled(
            0,
            m.time_boot_ms,
            [m.xacc, m.yacc, m.zacc, m.xgyro, m.ygyro, m.zgyro],
            [m.xmag, m.ymag, m.zmag],
            cdeg(m.temperature),
        ),
        MavMessage::SCALED_IMU2(m) => scaled(
            1,
            m.time_boot_ms,
            [m.xacc, m.yacc, m.zacc, m.xgyro, m.ygyro, m.zgyro],
            [m.xmag, m.ymag, m.zmag],
            cdeg(m.temperature),
        ),
        MavMessage::SCALED_IMU3(m) => scaled(
            2,
            m.time_boot_ms,
            [m.xacc, m.yacc, m.zacc, m.xgyro, m.ygyro, m.zgyro],
            [m.xmag, m.ymag, m.zmag],
            cdeg(m.temperature),
        ),
        MavMessage::HIGHRES_IMU(m) => {
            let all_mag = HighresImuUpdatedFlags::HIGHRES_IMU_UPDATED_XMAG
                | HighresImuUpdatedFlags::HIGHRES_IMU_UPDATED_YMAG
                | HighresImuUpdatedFlags::HIGHRES_IMU_UPDATED_ZMAG;
            (
                ImuMessage::Highres,
                m.id,
                sample(
                    m.time_usec as f64 / 1e6,
                    [m.xacc, m.yacc, m.zacc].map(f64::from),
                    [m.xgyro, m.ygyro, m.zgyro].map(f64::from),
                    Some(f64::from(m.temperature)).filter(|t| t.is_finite()),
                ),
                m.fields_updated
                    .contains(all_mag)
                    .then(|| [m.xmag, m.ymag, m.zmag].map(f64::from)),
            )
        }
        _ => return None,
    };
    s.mag = mag.filter(|m| m.iter().all(|v| v.is_finite()));
    Some((kind, index, s))
}

/// An integer message's magnetometer: `None` when all three are zero (no compass).
fn counts(mag: [i16; 3]) -> Option<[f64; 3]> {
    (mag != [0; 3]).then(|| mag.map(f64::from))
}

/// `SCALED_IMU*`: acc then gyr in `imu`, mG and mrad/s; the magnetometer in mgauss.
fn scaled(
    index: u8,
    time_boot_ms: u32,
    imu: [i16; 6],
    mag: [i16; 3],
    temperature_c: Option<f64>,
) -> (ImuMessage, u8, WireSample, Option<[f64; 3]>) {
    let s = sample(
        f64::from(time_boot_ms) / 1e3,
        [imu[0], imu[1], imu[2]].map(f64::from),
        [imu[3], imu[4], imu[5]].map(f64::from),
        temperature_c,
    );
    (ImuMessage::Scaled, index, s, counts(mag))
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
