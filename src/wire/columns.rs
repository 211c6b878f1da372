//! The column layout of text lines: which field of a line holds what ([`Column`]), the validated
//! spec ([`TextConfig`], parsed from `--columns` such as `t,ax,ay,az,gx,gy,gz,mx,my,mz`), the
//! unit of the time column ([`TimeUnit`]) and what a spec can get wrong ([`WireConfigError`]).
//!
//! Pure configuration: nothing here reads bytes. The [`text`](super::text) decoder and encoder
//! follow a [`TextConfig`]; the one-file reader of `io::dumper::table` takes `--columns` in the
//! same names.
//!
//! # Invariants of a [`TextConfig`]
//!
//! - Each of `ax, ay, az, gx, gy, gz` appears exactly once; `t` and `temp` at most once; any
//!   number of `_`.
//! - The magnetometer's `mx, my, mz` appear all three once, or none of them: a reading is a
//!   triad or nothing.
//! - At most [`MAX_COLUMNS`] columns, so that a line within [`MAX_LINE_BYTES`] can match.
//! - [`TextConfig::to_string`](ToString::to_string) gives a spec that parses back to the same
//!   config.

use std::fmt;
use std::str::FromStr;

/// The most bytes a line may hold before its `\n` (a trailing `\r` counts).
///
/// Realistic lines are well under 100 bytes; 256 leaves room for long float formats while
/// keeping the buffer for a line torn across reads small.
pub const MAX_LINE_BYTES: usize = 256;

/// The most columns a line within [`MAX_LINE_BYTES`] can carry: one-byte fields, one separator
/// between each. A spec with more could never match a line.
pub const MAX_COLUMNS: usize = MAX_LINE_BYTES.div_ceil(2);

/// A wire format option that cannot work, with what to write instead.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireConfigError {
    /// The column spec has no names at all.
    #[error("empty column spec: name the columns in order, e.g. `t,ax,ay,az,gx,gy,gz`")]
    EmptyColumns,
    /// Two commas in a row, or a leading/trailing comma.
    #[error(
        "empty column name at position {position} in `{spec}`: \
         use `_` for a column to ignore"
    )]
    EmptyColumnName {
        /// 1-based position of the empty name.
        position: usize,
        /// The spec as given.
        spec: String,
    },
    /// A name that is not a column.
    #[error(
        "unknown column `{name}` at position {position} in `{spec}`: \
         expected t, ax, ay, az, gx, gy, gz, mx, my, mz, temp or _"
    )]
    UnknownColumn {
        /// The name as given.
        name: String,
        /// 1-based position of the name.
        position: usize,
        /// The spec as given.
        spec: String,
    },
    /// A column other than `_` named twice.
    #[error("column `{name}` appears more than once in `{spec}`: each column may appear once")]
    DuplicateColumn {
        /// The repeated column.
        name: &'static str,
        /// The spec as given.
        spec: String,
    },
    /// Some of ax..gz are missing.
    #[error(
        "column spec `{spec}` lacks {missing}: ax, ay, az, gx, gy and gz must each appear once"
    )]
    MissingColumns {
        /// The missing names, comma separated.
        missing: String,
        /// The spec as given.
        spec: String,
    },
    /// Some but not all of mx, my, mz: a magnetometer reading is a triad.
    #[error(
        "column spec `{spec}` lacks {missing}: the magnetometer's mx, my and mz go together \
         (all three, or none)"
    )]
    IncompleteMag {
        /// The missing names, comma separated.
        missing: String,
        /// The spec as given.
        spec: String,
    },
    /// More columns than a line within the length bound can hold.
    #[error(
        "column spec `{spec}` has {count} columns, more than the {max} that fit in a \
         {line_bytes}-byte line"
    )]
    TooManyColumns {
        /// Columns in the spec.
        count: usize,
        /// The most a line can carry.
        max: usize,
        /// The line length bound.
        line_bytes: usize,
        /// The spec as given.
        spec: String,
    },
    /// A time unit other than s, ms, us or ns.
    #[error("unknown time unit `{0}`: expected s, ms, us or ns")]
    UnknownTimeUnit(String),
}

/// The unit of the `t` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    /// Seconds.
    S,
    /// Milliseconds (Arduino `millis()`).
    Ms,
    /// Microseconds (Arduino `micros()`).
    Us,
    /// Nanoseconds (ROS stamps, `rostopic echo -p`).
    Ns,
}

impl TimeUnit {
    /// `value` in this unit, in seconds.
    ///
    /// Divides rather than multiplying by 1e-3, so whole milliseconds give the closest `f64` to
    /// the true number of seconds.
    pub fn to_seconds(self, value: f64) -> f64 {
        match self {
            TimeUnit::S => value,
            TimeUnit::Ms => value / 1e3,
            TimeUnit::Us => value / 1e6,
            TimeUnit::Ns => value / 1e9,
        }
    }

    /// `seconds` in this unit (the inverse of [`TimeUnit::to_seconds`], up to rounding).
    pub fn from_seconds(self, seconds: f64) -> f64 {
        match self {
            TimeUnit::S => seconds,
            TimeUnit::Ms => seconds * 1e3,
            TimeUnit::Us => seconds * 1e6,
            TimeUnit::Ns => seconds * 1e9,
        }
    }
}

impl FromStr for TimeUnit {
    type Err = WireConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "s" => Ok(TimeUnit::S),
            "ms" => Ok(TimeUnit::Ms),
            "us" => Ok(TimeUnit::Us),
            "ns" => Ok(TimeUnit::Ns),
            other => Err(WireConfigError::UnknownTimeUnit(other.to_owned())),
        }
    }
}

impl fmt::Display for TimeUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        })
    }
}

/// What one field of a line holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Device time, in the config's [`TimeUnit`] (`t`).
    Time,
    /// Accelerometer x (`ax`).
    Ax,
    /// Accelerometer y (`ay`).
    Ay,
    /// Accelerometer z (`az`).
    Az,
    /// Gyroscope x (`gx`).
    Gx,
    /// Gyroscope y (`gy`).
    Gy,
    /// Gyroscope z (`gz`).
    Gz,
    /// Magnetometer x (`mx`), as the device sends it.
    Mx,
    /// Magnetometer y (`my`).
    My,
    /// Magnetometer z (`mz`).
    Mz,
    /// Temperature in degrees Celsius (`temp`).
    Temperature,
    /// A field to ignore, whatever it holds (`_`); it need not be a number.
    Ignore,
}

impl Column {
    /// The six columns every spec must name exactly once.
    const REQUIRED: [Column; 6] = [
        Column::Ax,
        Column::Ay,
        Column::Az,
        Column::Gx,
        Column::Gy,
        Column::Gz,
    ];

    /// The magnetometer's columns, which a spec names all or none of.
    pub const MAG: [Column; 3] = [Column::Mx, Column::My, Column::Mz];

    /// Whether this is one of the magnetometer's columns.
    pub fn is_mag(self) -> bool {
        self.mag_axis().is_some()
    }

    /// The magnetometer axis (0, 1, 2 for x, y, z) of `mx`, `my`, `mz`; `None` for the others.
    pub fn mag_axis(self) -> Option<usize> {
        Column::MAG.iter().position(|&c| c == self)
    }

    /// The spec name of this column.
    pub fn name(self) -> &'static str {
        match self {
            Column::Time => "t",
            Column::Ax => "ax",
            Column::Ay => "ay",
            Column::Az => "az",
            Column::Gx => "gx",
            Column::Gy => "gy",
            Column::Gz => "gz",
            Column::Mx => "mx",
            Column::My => "my",
            Column::Mz => "mz",
            Column::Temperature => "temp",
            Column::Ignore => "_",
        }
    }

    fn from_name(name: &str) -> Option<Column> {
        [
            Column::Time,
            Column::Ax,
            Column::Ay,
            Column::Az,
            Column::Gx,
            Column::Gy,
            Column::Gz,
            Column::Mx,
            Column::My,
            Column::Mz,
            Column::Temperature,
            Column::Ignore,
        ]
        .into_iter()
        .find(|c| c.name().eq_ignore_ascii_case(name))
    }
}

/// A validated column layout for the [`TextDecoder`](super::text::TextDecoder): each of ax..gz
/// exactly once, mx, my, mz all once or not at all, `t` and `temp` at most once, any number of
/// `_`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextConfig {
    /// Field roles in line order.
    columns: Vec<Column>,
    /// Unit of the `t` column (unused without one).
    time_unit: TimeUnit,
}

impl TextConfig {
    /// Parse a comma-separated column spec such as `t,ax,ay,az,gx,gy,gz` or
    /// `ax,ay,az,gx,gy,gz,_`. Names are case-insensitive; spaces around them are ignored.
    pub fn parse(columns: &str, time_unit: TimeUnit) -> Result<TextConfig, WireConfigError> {
        if columns.trim().is_empty() {
            return Err(WireConfigError::EmptyColumns);
        }
        let mut parsed: Vec<Column> = Vec::new();
        for (i, raw) in columns.split(',').enumerate() {
            let name = raw.trim();
            if name.is_empty() {
                return Err(WireConfigError::EmptyColumnName {
                    position: i + 1,
                    spec: columns.to_owned(),
                });
            }
            let column = Column::from_name(name).ok_or_else(|| WireConfigError::UnknownColumn {
                name: name.to_owned(),
                position: i + 1,
                spec: columns.to_owned(),
            })?;
            if column != Column::Ignore && parsed.contains(&column) {
                return Err(WireConfigError::DuplicateColumn {
                    name: column.name(),
                    spec: columns.to_owned(),
                });
            }
            parsed.push(column);
        }
        let missing: Vec<&str> = Column::REQUIRED
            .iter()
            .filter(|c| !parsed.contains(c))
            .map(|c| c.name())
            .collect();
        if !missing.is_empty() {
            return Err(WireConfigError::MissingColumns {
                missing: missing.join(", "),
                spec: columns.to_owned(),
            });
        }
        let mag_missing: Vec<&str> = Column::MAG
            .iter()
            .filter(|c| !parsed.contains(c))
            .map(|c| c.name())
            .collect();
        if !mag_missing.is_empty() && mag_missing.len() < Column::MAG.len() {
            return Err(WireConfigError::IncompleteMag {
                missing: mag_missing.join(", "),
                spec: columns.to_owned(),
            });
        }
        if parsed.len() > MAX_COLUMNS {
            return Err(WireConfigError::TooManyColumns {
                count: parsed.len(),
                max: MAX_COLUMNS,
                line_bytes: MAX_LINE_BYTES,
                spec: columns.to_owned(),
            });
        }
        Ok(TextConfig {
            columns: parsed,
            time_unit,
        })
    }

    /// Field roles in line order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// Unit of the `t` column.
    pub fn time_unit(&self) -> TimeUnit {
        self.time_unit
    }

    /// Whether lines carry a device timestamp.
    pub fn has_time(&self) -> bool {
        self.columns.contains(&Column::Time)
    }

    /// Whether lines carry the magnetometer's `mx, my, mz`.
    pub fn has_mag(&self) -> bool {
        self.columns.contains(&Column::Mx)
    }

    /// Whether the magnetometer's columns are the last three (in any order): a line may then
    /// end before them, as a device that sends its slower magnetometer only on some lines
    /// prints the others.
    pub fn mag_last(&self) -> bool {
        let n = self.columns.len();
        self.has_mag()
            && self
                .columns
                .get(n.saturating_sub(3)..)
                .is_some_and(|tail| tail.iter().all(|c| c.is_mag()))
    }
}

/// The spec string, which [`TextConfig::parse`] reads back to the same columns.
impl fmt::Display for TextConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, c) in self.columns.iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            f.write_str(c.name())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type TestResult = Result<(), WireConfigError>;

    fn six() -> Result<TextConfig, WireConfigError> {
        TextConfig::parse("ax,ay,az,gx,gy,gz", TimeUnit::S)
    }

    #[test]
    fn config_accepts_valid_specs() -> TestResult {
        let cfg = TextConfig::parse(" T , ax,ay,az,gx,gy,gz,_,_,temp ", TimeUnit::Ms)?;
        assert_eq!(cfg.columns().len(), 10);
        assert_eq!(cfg.columns()[0], Column::Time);
        assert!(cfg.has_time());
        assert_eq!(cfg.time_unit(), TimeUnit::Ms);
        assert_eq!(cfg.to_string(), "t,ax,ay,az,gx,gy,gz,_,_,temp");
        assert_eq!(TextConfig::parse(&cfg.to_string(), TimeUnit::Ms)?, cfg);
        assert!(!six()?.has_time());
        Ok(())
    }

    #[test]
    fn config_rejects_bad_specs_with_named_problems() {
        let cases: [(&str, &str); 12] = [
            ("", "empty column spec"),
            ("ax,ay,,az,gx,gy,gz", "empty column name at position 3"),
            ("ax,ay,az,gx,gy,gz,", "empty column name at position 7"),
            ("ax,ay,az,gx,gy,gz,hx", "unknown column `hx` at position 7"),
            (
                "ax,ay,az,gx,gy,gz,mx",
                "lacks my, mz: the magnetometer's mx, my and mz go",
            ),
            ("ax,ay,az,gx,gy,gz,mz,mx", "lacks my: the magnetometer's"),
            (
                "ax,ay,az,gx,gy,gz,mx,my,mz,mx",
                "column `mx` appears more than once",
            ),
            ("ax,ay,az,ax,gx,gy,gz", "column `ax` appears more than once"),
            ("t,ax,ay,az,gx,gy,gz,t", "column `t` appears more than once"),
            (
                "temp,ax,ay,az,gx,gy,gz,temp",
                "column `temp` appears more than once",
            ),
            ("t,ax,az,gx", "lacks ay, gy, gz"),
            (
                "t,ax,ay,az,gx,gy,gz,m",
                "expected t, ax, ay, az, gx, gy, gz, mx, my, mz, temp",
            ),
        ];
        for (spec, message) in cases {
            match TextConfig::parse(spec, TimeUnit::S) {
                Ok(cfg) => panic!("`{spec}` accepted as {cfg}"),
                Err(e) => assert!(
                    e.to_string().contains(message),
                    "`{spec}`: `{e}` lacks `{message}`"
                ),
            }
        }
        let many = format!("ax,ay,az,gx,gy,gz{}", ",_".repeat(MAX_COLUMNS));
        assert!(matches!(
            TextConfig::parse(&many, TimeUnit::S),
            Err(WireConfigError::TooManyColumns { .. })
        ));
    }

    #[test]
    fn time_unit_from_str() {
        assert_eq!("s".parse::<TimeUnit>(), Ok(TimeUnit::S));
        assert_eq!("ms".parse::<TimeUnit>(), Ok(TimeUnit::Ms));
        assert_eq!("us".parse::<TimeUnit>(), Ok(TimeUnit::Us));
        assert_eq!("ns".parse::<TimeUnit>(), Ok(TimeUnit::Ns));
        for unit in [TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns] {
            assert_eq!(unit.to_string().parse::<TimeUnit>(), Ok(unit));
        }
        let err = "min".parse::<TimeUnit>();
        assert_eq!(err, Err(WireConfigError::UnknownTimeUnit("min".into())));
        if let Err(e) = err {
            assert!(e.to_string().contains("expected s, ms, us or ns"));
        }
    }

    #[test]
    fn magnetometer_columns_all_or_none_and_where_they_are() -> TestResult {
        let last = TextConfig::parse("t,ax,ay,az,gx,gy,gz,MX,my,mz", TimeUnit::Us)?;
        assert!(last.has_mag() && last.mag_last());
        assert_eq!(last.to_string(), "t,ax,ay,az,gx,gy,gz,mx,my,mz");
        assert_eq!(TextConfig::parse(&last.to_string(), TimeUnit::Us)?, last);
        // Any order of the three at the end.
        assert!(TextConfig::parse("ax,ay,az,gx,gy,gz,mz,mx,my", TimeUnit::Us)?.mag_last());
        let inside = TextConfig::parse("t,mx,my,mz,ax,ay,az,gx,gy,gz", TimeUnit::Us)?;
        assert!(inside.has_mag() && !inside.mag_last());
        let after = TextConfig::parse("ax,ay,az,gx,gy,gz,mx,my,mz,temp", TimeUnit::Us)?;
        assert!(!after.mag_last());
        assert!(!six()?.has_mag() && !six()?.mag_last());
        assert_eq!(Column::Mx.mag_axis(), Some(0));
        assert_eq!(Column::Mz.mag_axis(), Some(2));
        assert_eq!(Column::Gz.mag_axis(), None);
        Ok(())
    }
}
