//! What a column holds ([`Role`]) and what a header name says it holds ([`role_of`]): the
//! spellings loggers use for the time, the accelerometer's and the gyroscope's axes and the
//! temperature, and the time unit a name implies.
//!
//! One name at a time: which of several names wins, and what a header lacks, is decided in
//! `layout`. Invariant: [`RECOGNISED`], quoted by every message about a header, says exactly
//! what [`role_of`] accepts (the stems and time names below), so the two change together.

use crate::wire::text::{Column, TimeUnit};

/// What a field of a line holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The sample's time.
    Time,
    /// Accelerometer axis 0, 1 or 2 (x, y, z).
    Acc(usize),
    /// Gyroscope axis 0, 1 or 2.
    Gyr(usize),
    /// A temperature: passed through, not read.
    Temperature,
    /// Anything else: not read (it need not be a number).
    Skip,
}

impl Role {
    /// `record`'s column name of the role (`_` for a skipped one).
    pub fn name(self) -> &'static str {
        match self {
            Role::Time => "t",
            Role::Acc(0) => "ax",
            Role::Acc(1) => "ay",
            Role::Acc(_) => "az",
            Role::Gyr(0) => "gx",
            Role::Gyr(1) => "gy",
            Role::Gyr(_) => "gz",
            Role::Temperature => "temp",
            Role::Skip => "_",
        }
    }

    pub(super) fn of_column(c: Column) -> Self {
        match c {
            Column::Time => Role::Time,
            Column::Ax => Role::Acc(0),
            Column::Ay => Role::Acc(1),
            Column::Az => Role::Acc(2),
            Column::Gx => Role::Gyr(0),
            Column::Gy => Role::Gyr(1),
            Column::Gz => Role::Gyr(2),
            Column::Temperature => Role::Temperature,
            // The calibration of acc and gyr reads no magnetometer: its columns are skipped.
            Column::Ignore | Column::Mx | Column::My | Column::Mz => Role::Skip,
        }
    }

    /// Whether the reader parses the field.
    pub(super) fn is_read(self) -> bool {
        matches!(self, Role::Time | Role::Acc(_) | Role::Gyr(_))
    }
}

/// The six roles every layout must have, in `ax..gz` order.
pub(super) const TRIAD_ROLES: [Role; 6] = [
    Role::Acc(0),
    Role::Acc(1),
    Role::Acc(2),
    Role::Gyr(0),
    Role::Gyr(1),
    Role::Gyr(2),
];

/// What the header names are matched against, for the messages.
pub(super) const RECOGNISED: &str =
    "names recognised (any case, quotes and a unit in [] or () ignored): \
     time: t, time, timestamp, stamp, ts, header.stamp, field.header.stamp, %time, __time, \
     with _s/_ms/_us/_ns or not (time_s, t_ms, timestamp_ns); \
     accelerometer: a stem of a, acc, accel, accl, accelerometer, acceleration, \
     linear_acceleration, lin_acc or a_rs_s, then x, y or z after _, ., -, a space or nothing \
     (ax, acc_x, accel.x, field.linear_acceleration.x, a_x); \
     gyroscope: the same after g, gyr, gyro, gyroscope, w, omega, angular_velocity, ang_vel or \
     w_rs_s (gx, gyro_x, angular_velocity.x, w_x, omega_x); temperature: temp, temperature";

const ACC_STEMS: &[&str] = &[
    "a",
    "acc",
    "accel",
    "accl",
    "accelerometer",
    "acceleration",
    "linear_acceleration",
    "lin_acc",
    "a_rs_s",
];
const GYR_STEMS: &[&str] = &[
    "g",
    "gyr",
    "gyro",
    "gyroscope",
    "w",
    "omega",
    "angular_velocity",
    "ang_vel",
    "w_rs_s",
];
const TIME_BASES: &[&str] = &["t", "time", "timestamp", "stamp", "ts"];

/// A header name without quotes, surrounding blanks, a leading `#` and a unit in brackets or
/// parentheses, lower case; and the unit.
fn normalise(raw: &str) -> (String, Option<String>) {
    let mut s = raw.trim();
    for q in ['"', '\''] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            s = s[1..s.len() - 1].trim();
        }
    }
    s = s.trim_start_matches('#').trim();
    let mut unit = None;
    for (open, close) in [('[', ']'), ('(', ')')] {
        if s.ends_with(close) {
            if let Some(p) = s.rfind(open) {
                unit = Some(s[p + 1..s.len() - 1].trim().to_lowercase());
                s = s[..p].trim();
            }
        }
    }
    (s.to_lowercase(), unit)
}

/// The time unit a unit text or a name suffix names.
fn unit_of(text: &str) -> Option<TimeUnit> {
    match text {
        "s" | "sec" | "secs" | "seconds" => Some(TimeUnit::S),
        "ms" | "msec" => Some(TimeUnit::Ms),
        "us" | "µs" | "μs" | "usec" => Some(TimeUnit::Us),
        "ns" | "nsec" => Some(TimeUnit::Ns),
        _ => None,
    }
}

/// What a header name says a column holds: the role, a rank among time columns (0: the
/// sample's stamp, 1: ROS's receipt time `%time`, which loses to a stamp), and the time unit
/// the name implies.
pub fn role_of(raw: &str) -> Option<(Role, u8, Option<TimeUnit>)> {
    let (name, unit) = normalise(raw);
    let named_unit = unit.as_deref().and_then(unit_of);
    // rostopic echo -p writes integer nanoseconds.
    match name.as_str() {
        "%time" => return Some((Role::Time, 1, named_unit.or(Some(TimeUnit::Ns)))),
        "field.header.stamp" | "header.stamp" => {
            return Some((Role::Time, 0, named_unit.or(Some(TimeUnit::Ns))))
        }
        "__time" => return Some((Role::Time, 0, named_unit)),
        "temp" | "temperature" => return Some((Role::Temperature, 0, None)),
        _ => {}
    }
    for base in TIME_BASES {
        if name == *base {
            return Some((Role::Time, 0, named_unit));
        }
        if let Some(suffix) = name
            .strip_prefix(base)
            .and_then(|rest| rest.strip_prefix('_'))
        {
            if let Some(u) = unit_of(suffix) {
                return Some((Role::Time, 0, named_unit.or(Some(u))));
            }
        }
    }
    let axis = match name.as_bytes().last()? {
        b'x' => 0,
        b'y' => 1,
        b'z' => 2,
        _ => return None,
    };
    let rest = name[..name.len() - 1].trim_end_matches(['_', '.', '-', ' ', '/']);
    // `field.linear_acceleration`, `/imu/angular_velocity`: the last part names the sensor.
    let stem = rest.rsplit(['.', '/']).next().unwrap_or(rest);
    if ACC_STEMS.contains(&stem) {
        Some((Role::Acc(axis), 0, None))
    } else if GYR_STEMS.contains(&stem) {
        Some((Role::Gyr(axis), 0, None))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_of_every_style_are_recognised() {
        let cases: &[(&str, Option<Role>)] = &[
            ("t", Some(Role::Time)),
            ("Timestamp", Some(Role::Time)),
            ("\"time [s]\"", Some(Role::Time)),
            ("time_ns", Some(Role::Time)),
            ("%time", Some(Role::Time)),
            ("field.header.stamp", Some(Role::Time)),
            ("ax", Some(Role::Acc(0))),
            ("acc_y", Some(Role::Acc(1))),
            ("ACCEL_Z", Some(Role::Acc(2))),
            ("accX", Some(Role::Acc(0))),
            ("acc.y", Some(Role::Acc(1))),
            ("a_z", Some(Role::Acc(2))),
            ("acc_x(g)", Some(Role::Acc(0))),
            ("ax [m/s^2]", Some(Role::Acc(0))),
            ("Acceleration x (m/s^2)", Some(Role::Acc(0))),
            ("linear_acceleration.y", Some(Role::Acc(1))),
            ("field.linear_acceleration.z", Some(Role::Acc(2))),
            ("/imu/linear_acceleration/x", Some(Role::Acc(0))),
            ("a_RS_S_x [m s^-2]", Some(Role::Acc(0))),
            ("gx", Some(Role::Gyr(0))),
            ("gyro_y", Some(Role::Gyr(1))),
            ("gyr_z", Some(Role::Gyr(2))),
            ("gyrx", Some(Role::Gyr(0))),
            ("angular_velocity.y", Some(Role::Gyr(1))),
            ("field.angular_velocity.z", Some(Role::Gyr(2))),
            ("w_x", Some(Role::Gyr(0))),
            ("wy", Some(Role::Gyr(1))),
            ("omega_z", Some(Role::Gyr(2))),
            ("w_RS_S_x [rad s^-1]", Some(Role::Gyr(0))),
            ("temp", Some(Role::Temperature)),
            ("mx", None),
            ("field.orientation.x", None),
            ("field.header.frame_id", None),
            ("field.angular_velocity_covariance0", None),
            ("x", None),
            ("", None),
        ];
        for (name, want) in cases {
            assert_eq!(role_of(name).map(|r| r.0), *want, "{name:?}");
        }
        assert_eq!(role_of("time [ms]").and_then(|r| r.2), Some(TimeUnit::Ms));
        assert_eq!(
            role_of("timestamp_us").and_then(|r| r.2),
            Some(TimeUnit::Us)
        );
        assert_eq!(
            role_of("%time").map(|r| (r.1, r.2)),
            Some((1, Some(TimeUnit::Ns)))
        );
        assert_eq!(role_of("t").and_then(|r| r.2), None);
    }
}
