//! The layout of a one-file log: how to read it ([`TableOptions`]), what was found
//! ([`TableLayout`], [`LayoutSource`]) or why nothing could be ([`LayoutProblem`]), and the
//! decision itself (`resolve_layout`), taken once from the lines before the first sample line
//! and that line: `--columns`, else a header line, else a `#` comment whose names give every
//! column, else the field count.
//!
//! Invariants of a layout it returns: each of `ax..gz` is claimed by exactly one column and the
//! time by at most one (of the best rank: a stamp beats ROS's receipt `%time`); a header has as
//! many names as the first sample line has fields; there is a time column or a rate, never both,
//! and the rate is finite and positive. Columns not recognised are skipped, but listed in one
//! warning; every problem names the header line it read, else the first sample line.

use std::path::Path;

use super::fields::{parse_number, Fields, Separator};
use super::names::{role_of, Role, RECOGNISED, TRIAD_ROLES};
use crate::io::FormatError;
use crate::wire::text::{Column, TimeUnit};

/// How to read a one-file log; every field may be left unset.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TableOptions {
    /// The roles of the fields in line order (`--columns`); `None`: from the header line, or
    /// the default layout.
    pub columns: Option<Vec<Column>>,
    /// The unit of the time column; `None`: the unit its header names, else seconds.
    pub time_unit: Option<TimeUnit>,
    /// The sample rate of a file without a time column, Hz.
    pub rate_hz: Option<f64>,
}

/// Where a [`TableLayout`]'s columns came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LayoutSource {
    /// [`TableOptions::columns`].
    Columns,
    /// The header line (its 1-based number).
    Header(usize),
    /// Neither: assumed from the field count of the first sample line.
    Default,
}

/// The layout of a one-file log, as found.
#[derive(Debug, Clone, PartialEq)]
pub struct TableLayout {
    pub separator: Separator,
    /// The role of every field, in line order; a line has exactly this many fields.
    pub roles: Vec<Role>,
    /// The name of every field for messages: the header's, else the role's.
    pub names: Vec<String>,
    pub source: LayoutSource,
    /// The unit of the time column (seconds when there is none).
    pub time_unit: TimeUnit,
    /// The sample rate of a file without a time column.
    pub rate_hz: Option<f64>,
}

impl TableLayout {
    pub fn has_time(&self) -> bool {
        self.roles.contains(&Role::Time)
    }

    /// The roles as a `--columns` spec (`t,ax,ay,az,gx,gy,gz,_`).
    pub fn spec(&self) -> String {
        self.roles
            .iter()
            .map(|r| r.name())
            .collect::<Vec<_>>()
            .join(",")
    }
}

/// Why the columns of a one-file log cannot be told. The [`FormatError::Layout`] that carries
/// it names the file and the line (the header's, or the first sample line's).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutProblem {
    /// Columns the calibration needs are not in the header.
    #[error(
        "no column for {missing} in the header `{header}` (read as {found}); {RECOGNISED}; or \
         name the columns with --columns (`_` skips one)"
    )]
    Missing {
        /// The roles, comma separated (`gx, gy`).
        missing: String,
        /// The header line as written.
        header: String,
        /// What each recognised name was read as (`time=t, ax=acc_x, ...`).
        found: String,
    },
    /// Two columns claim the same role.
    #[error(
        "columns `{first}` and `{second}` of the header `{header}` both read as {role}: name \
         the columns with --columns (`_` skips one)"
    )]
    Ambiguous {
        role: &'static str,
        first: String,
        second: String,
        header: String,
    },
    /// The header and the first sample line do not have the same number of fields.
    #[error(
        "the header `{header}` has {names} {separator}-separated names but the first sample \
         line (line {data_line}) has {fields} fields"
    )]
    HeaderFields {
        header: String,
        names: usize,
        fields: usize,
        data_line: usize,
        separator: Separator,
    },
    /// Without a header or `--columns`, a line with fewer than six fields.
    #[error(
        "{fields} fields and no header line: an IMU line needs 6 (ax,ay,az,gx,gy,gz) or 7 or \
         more (t,ax,ay,az,gx,gy,gz,...); name the columns with --columns"
    )]
    TooFewFields { fields: usize },
    /// No time column and no rate.
    #[error(
        "no time column (columns {columns}): pass --rate HZ, the sample rate (sample i is at \
         i/HZ s)"
    )]
    NoTime { columns: String },
    /// A rate for a file whose time column gives the times.
    #[error(
        "the time column `{column}` gives the samples their times: --rate is only for a file \
         without one (--gyr-dt fixes the gyroscope's integration step instead)"
    )]
    RateWithTime { column: String },
    /// A rate that is not a finite positive number.
    #[error("--rate {rate_hz}: expected a sample rate > 0 Hz")]
    BadRate { rate_hz: f64 },
}

/// The roles of a header's names, with the time unit they imply and the unknown names.
struct Resolved {
    roles: Vec<Role>,
    unit: Option<TimeUnit>,
    unknown: Vec<String>,
}

/// Give every header name its role: each of `ax..gz` must be claimed by exactly one name, the
/// time by at most one of the best rank.
fn resolve_names(names: &[String], header: &str) -> Result<Resolved, LayoutProblem> {
    let found: Vec<Option<(Role, u8, Option<TimeUnit>)>> =
        names.iter().map(|n| role_of(n)).collect();
    let mut roles = vec![Role::Skip; names.len()];
    let best_time = found
        .iter()
        .flatten()
        .filter(|(r, _, _)| *r == Role::Time)
        .map(|(_, rank, _)| *rank)
        .min();
    let mut unit = None;
    for (k, f) in found.iter().enumerate() {
        let Some((role, rank, u)) = *f else { continue };
        if role == Role::Time && Some(rank) != best_time {
            continue;
        }
        if role != Role::Temperature {
            if let Some(j) = roles[..k].iter().position(|r| *r == role) {
                return Err(LayoutProblem::Ambiguous {
                    role: role.name(),
                    first: names[j].trim().to_owned(),
                    second: names[k].trim().to_owned(),
                    header: header.to_owned(),
                });
            }
        }
        if role == Role::Time {
            unit = u;
        }
        roles[k] = role;
    }
    let missing: Vec<&str> = TRIAD_ROLES
        .iter()
        .filter(|r| !roles.contains(r))
        .map(|r| r.name())
        .collect();
    if !missing.is_empty() {
        let found = roles
            .iter()
            .zip(names)
            .filter(|(r, _)| **r != Role::Skip)
            .map(|(r, n)| format!("{}=`{}`", r.name(), n.trim()))
            .collect::<Vec<_>>();
        return Err(LayoutProblem::Missing {
            missing: missing.join(", "),
            header: header.to_owned(),
            found: if found.is_empty() {
                "nothing recognised".to_owned()
            } else {
                found.join(", ")
            },
        });
    }
    let unknown = roles
        .iter()
        .zip(names)
        .filter(|(r, _)| **r == Role::Skip)
        .map(|(_, n)| n.trim().to_owned())
        .collect();
    Ok(Resolved {
        roles,
        unit,
        unknown,
    })
}

/// What the lines before the first sample line held.
#[derive(Default)]
pub(super) struct Preamble {
    /// The first line that is neither blank, a comment nor numbers only: 1-based line, text.
    pub(super) header: Option<(usize, String)>,
    /// The last comment line before the first sample line.
    pub(super) last_comment: Option<(usize, String)>,
}

/// Whether `line` (the first that is neither blank nor a comment) is a header rather than a
/// sample: with `--columns`, when a field the columns read is not a number (the other fields
/// may be text in a sample too); else when any field is not a number.
pub(super) fn is_header(line: &[u8], columns: Option<&[Column]>) -> bool {
    let sep = Separator::detect(line);
    let mut fields = Fields::new(line, sep);
    match columns {
        Some(cols) => cols
            .iter()
            .zip(&mut fields)
            .any(|(c, (a, b))| Role::of_column(*c).is_read() && parse_number(&line[a..b]).is_err()),
        None => fields.any(|(a, b)| parse_number(&line[a..b]).is_err()),
    }
}

/// The names of a header split with `sep`.
fn header_names(text: &str, sep: Separator) -> Vec<String> {
    Fields::new(text.as_bytes(), sep)
        .map(|(a, b)| text[a..b].to_owned())
        .collect()
}

/// Decide the layout from the options, the lines before the first sample line and that line.
pub(super) fn resolve_layout(
    path: &Path,
    opts: &TableOptions,
    pre: &Preamble,
    first: &[u8],
    first_line: usize,
) -> Result<TableLayout, FormatError> {
    let err = |line: usize, problem: LayoutProblem| FormatError::Layout {
        path: path.to_path_buf(),
        line,
        problem,
    };
    let separator = Separator::detect(first);
    let fields = Fields::new(first, separator).count();
    let mut unknown = Vec::new();
    let (roles, names, source, named_unit) = if let Some(cols) = &opts.columns {
        if let Some((line, _)) = &pre.header {
            tracing::info!(
                "{}: the header on line {line} is not read: --columns names the columns",
                path.display()
            );
        }
        let roles: Vec<Role> = cols.iter().map(|c| Role::of_column(*c)).collect();
        let names = roles.iter().map(|r| r.name().to_owned()).collect();
        (roles, names, LayoutSource::Columns, None)
    } else if let Some((line, text)) = &pre.header {
        let names = header_names(text, separator);
        if names.len() != fields {
            return Err(err(
                *line,
                LayoutProblem::HeaderFields {
                    header: text.clone(),
                    names: names.len(),
                    fields,
                    data_line: first_line,
                    separator,
                },
            ));
        }
        let r = resolve_names(&names, text).map_err(|p| err(*line, p))?;
        unknown = r.unknown;
        (r.roles, names, LayoutSource::Header(*line), r.unit)
    } else if let Some(r) = pre.last_comment.as_ref().and_then(|(line, text)| {
        // A comment is the header only when its names give every column.
        let text = text.trim_start_matches('#').trim_start();
        let names = header_names(text, separator);
        let r = (names.len() == fields)
            .then(|| resolve_names(&names, text).ok())
            .flatten()?;
        Some((*line, names, r))
    }) {
        let (line, names, r) = r;
        unknown = r.unknown;
        (r.roles, names, LayoutSource::Header(line), r.unit)
    } else {
        let roles: Vec<Role> = match fields {
            6 => TRIAD_ROLES.to_vec(),
            n if n >= 7 => std::iter::once(Role::Time)
                .chain(TRIAD_ROLES)
                .chain(std::iter::repeat_n(Role::Skip, n - 7))
                .collect(),
            n => return Err(err(first_line, LayoutProblem::TooFewFields { fields: n })),
        };
        let names = roles.iter().map(|r| r.name().to_owned()).collect();
        tracing::info!(
            "{}: no header line and no --columns: {fields} {separator}-separated numbers on \
             line {first_line}, assumed {}",
            path.display(),
            if fields == 6 {
                "ax,ay,az,gx,gy,gz (no time column)".to_owned()
            } else if fields == 7 {
                "t,ax,ay,az,gx,gy,gz".to_owned()
            } else {
                format!("t,ax,ay,az,gx,gy,gz and the other {} skipped", fields - 7)
            }
        );
        (roles, names, LayoutSource::Default, None)
    };
    let line = match source {
        LayoutSource::Header(l) => l,
        _ => first_line,
    };
    let time_at = roles.iter().position(|r| *r == Role::Time);
    match (time_at, opts.rate_hz) {
        (Some(k), Some(_)) => {
            return Err(err(
                line,
                LayoutProblem::RateWithTime {
                    column: names[k].trim().to_owned(),
                },
            ))
        }
        (None, None) => {
            return Err(err(
                line,
                LayoutProblem::NoTime {
                    columns: roles.iter().map(|r| r.name()).collect::<Vec<_>>().join(","),
                },
            ))
        }
        (None, Some(r)) if !(r.is_finite() && r > 0.0) => {
            return Err(err(line, LayoutProblem::BadRate { rate_hz: r }))
        }
        (None, Some(_)) if opts.time_unit.is_some() => tracing::warn!(
            "{}: no time column: --time-unit is not used (the times come from --rate)",
            path.display()
        ),
        _ => {}
    }
    let time_unit = match (opts.time_unit, named_unit) {
        (Some(given), Some(named)) if given != named => {
            tracing::warn!(
                "{}: the time column's header says {named}, --time-unit says {given}: read as \
                 {given}",
                path.display()
            );
            given
        }
        (Some(given), _) => given,
        (None, named) => named.unwrap_or(TimeUnit::S),
    };
    unknown.retain(|n| !n.is_empty());
    if !unknown.is_empty() {
        let listed: Vec<String> = unknown.iter().map(|n| format!("`{n}`")).collect();
        tracing::warn!(
            "{}:{line}: {} columns not recognised, skipped (apply passes them through): {}",
            path.display(),
            unknown.len(),
            listed.join(", ")
        );
    }
    let layout = TableLayout {
        separator,
        roles,
        names,
        source,
        time_unit,
        rate_hz: if time_at.is_some() {
            None
        } else {
            opts.rate_hz
        },
    };
    tracing::info!(
        "{}: {} separated columns {} ({}), {}",
        path.display(),
        layout.separator,
        layout.spec(),
        match source {
            LayoutSource::Columns => "from --columns".to_owned(),
            LayoutSource::Header(l) => format!("from the header on line {l}"),
            LayoutSource::Default => "assumed".to_owned(),
        },
        match layout.rate_hz {
            Some(r) => format!("no time column: sample i at i/{r} s"),
            None => format!("time in {}", layout.time_unit),
        }
    );
    Ok(layout)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{err, no_opts, read, v};
    use super::*;

    #[test]
    fn a_plain_csv_header_is_read() {
        let f = read(
            "timestamp,ax,ay,az,gx,gy,gz\n0.01,1,2,3,4,5,6\n0.02,1.5,-2,3e1,4,5,6.25\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.separator, Separator::Comma);
        assert_eq!(f.layout.source, LayoutSource::Header(1));
        assert_eq!(f.acc.t_s, vec![0.01, 0.02]);
        assert_eq!(f.gyr.t_s, f.acc.t_s);
        assert_eq!(f.acc.xyz, vec![v(1.0, 2.0, 3.0), v(1.5, -2.0, 30.0)]);
        assert_eq!(f.gyr.xyz, vec![v(4.0, 5.0, 6.0), v(4.0, 5.0, 6.25)]);
        assert_eq!((f.acc.line_of(0), f.acc.line_of(1)), (2, 3));
        assert_eq!(f.acc.path, f.gyr.path);
    }

    /// `rostopic echo -p /imu > imu.csv`: `%time` (receipt) and the stamp, both nanoseconds,
    /// a text frame id, orientation and covariances, the gyroscope before the accelerometer.
    #[test]
    fn rostopic_csv_takes_the_header_stamp_in_nanoseconds() {
        let cov = |p: &str| {
            (0..9)
                .map(|i| format!(",field.{p}_covariance{i}"))
                .collect::<String>()
        };
        let header = format!(
            "%time,field.header.seq,field.header.stamp,field.header.frame_id,\
             field.orientation.x,field.orientation.y,field.orientation.z,field.orientation.w{}\
             ,field.angular_velocity.x,field.angular_velocity.y,field.angular_velocity.z{}\
             ,field.linear_acceleration.x,field.linear_acceleration.y,field.linear_acceleration.z{}",
            cov("orientation"),
            cov("angular_velocity"),
            cov("linear_acceleration")
        );
        let zeros = ",0".repeat(9);
        let line = |recv: u64, seq: u32, stamp: u64, w: [f64; 3], a: [f64; 3]| {
            format!(
                "{recv},{seq},{stamp},imu_link,0,0,0,1{zeros},{},{},{}{zeros},{},{},{}{zeros}\n",
                w[0], w[1], w[2], a[0], a[1], a[2]
            )
        };
        let text = format!(
            "{header}\n{}{}",
            line(
                1_700_000_000_123_456_789,
                1,
                1_700_000_000_100_000_001,
                [0.1, 0.2, 0.3],
                [9.8, 0.1, -0.2]
            ),
            line(
                1_700_000_000_128_456_789,
                2,
                1_700_000_000_105_000_001,
                [0.4, 0.5, 0.6],
                [9.7, 0.2, -0.3]
            )
        );
        let f = read(&text, &no_opts()).unwrap();
        assert_eq!(f.layout.time_unit, TimeUnit::Ns);
        assert_eq!(f.layout.names[2], "field.header.stamp");
        assert_eq!(f.layout.roles[2], Role::Time);
        assert_eq!(
            f.layout.roles[0],
            Role::Skip,
            "receipt time loses to the stamp"
        );
        assert_eq!(f.gyr.xyz[1], v(0.4, 0.5, 0.6));
        assert_eq!(f.acc.xyz[0], v(9.8, 0.1, -0.2));
        // Integer nanoseconds are split exactly: 1 ns after the 100 ms.
        assert_eq!(f.acc.t_s[0], 1_700_000_000.0 + 100_000_001.0 / 1e9);
        assert!((f.acc.t_s[1] - f.acc.t_s[0] - 0.005).abs() < 1e-6);
    }

    #[test]
    fn a_semicolon_header_with_units_is_read() {
        let f = read(
            "time [s]; acc_x [m/s^2]; acc_y [m/s^2]; acc_z [m/s^2]; gyr_x [rad/s]; gyr_y [rad/s]; gyr_z [rad/s]\n\
             0.000; 0.1; 0.2; 9.8; 0.01; 0.02; 0.03\r\n\
             0.005; 0.1; 0.2; 9.7; 0.01; 0.02; 0.04\r\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.separator, Separator::Semicolon);
        assert_eq!(f.layout.time_unit, TimeUnit::S);
        assert_eq!(f.acc.t_s, vec![0.0, 0.005]);
        assert_eq!(f.gyr.xyz[1], v(0.01, 0.02, 0.04));
    }

    #[test]
    fn tab_separated_with_extra_columns_skips_them() {
        let f = read(
            "time_ms\ttemp\tax\tay\taz\tmx\tmy\tmz\tgx\tgy\tgz\n\
             10\t25.5\t1\t2\t3\t-40\t12\t300\t4\t5\t6\n\
             15\t25.6\t1\t2\t4\tn/a\t12\t300\t4\t5\t7\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.separator, Separator::Tab);
        assert_eq!(f.layout.time_unit, TimeUnit::Ms, "the name says ms");
        assert_eq!(f.layout.spec(), "t,temp,ax,ay,az,_,_,_,gx,gy,gz");
        assert_eq!(f.acc.t_s, vec![0.01, 0.015]);
        assert_eq!(f.gyr.xyz[1], v(4.0, 5.0, 7.0));
    }

    #[test]
    fn euroc_comment_header_names_the_columns() {
        let f = read(
            "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],\
             a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n\
             1403636579758555392,-0.099,0.142,0.025,8.13,-0.374,-2.44\n\
             1403636579763555584,-0.099,0.139,0.024,8.03,-0.383,-2.44\n",
            &no_opts(),
        )
        .unwrap();
        assert_eq!(f.layout.source, LayoutSource::Header(1));
        assert_eq!(f.layout.time_unit, TimeUnit::Ns);
        assert_eq!(f.gyr.xyz[0], v(-0.099, 0.142, 0.025));
        assert_eq!(f.acc.xyz[1], v(8.03, -0.383, -2.44));
        // Seconds since 1970 in an f64 keep 0.24 us.
        assert!((f.acc.t_s[1] - f.acc.t_s[0] - 0.005_000_192).abs() < 3e-7);
    }

    #[test]
    fn without_header_seven_fields_have_a_time_and_six_do_not() {
        let f = read("0.0 1 2 3 4 5 6 99\n0.01 1 2 3 4 5 6 98\n", &no_opts()).unwrap();
        assert_eq!(f.layout.source, LayoutSource::Default);
        assert_eq!(f.layout.separator, Separator::Spaces);
        assert_eq!(f.layout.spec(), "t,ax,ay,az,gx,gy,gz,_");
        assert_eq!(f.acc.t_s, vec![0.0, 0.01]);

        let six = "1,2,3,4,5,6\n1,2,3,4,5,7\n1,2,3,4,5,8\n";
        let e = err(six, &no_opts());
        assert!(
            e.starts_with("imu.csv:1: no time column (columns ax,ay,az,gx,gy,gz): pass --rate"),
            "{e}"
        );
        let rate = TableOptions {
            rate_hz: Some(200.0),
            ..no_opts()
        };
        let f = read(six, &rate).unwrap();
        assert_eq!(f.acc.t_s, vec![0.0, 1.0 / 200.0, 2.0 / 200.0]);
        assert_eq!(f.gyr.xyz[2], v(4.0, 5.0, 8.0));

        let e = err("0.0 1 2 3 4 5 6\n", &rate);
        assert!(
            e.contains("the time column `t` gives the samples their times: --rate is only"),
            "{e}"
        );
        let e = err("1 2 3 4 5\n", &no_opts());
        assert!(
            e.starts_with("imu.csv:1: 5 fields and no header line"),
            "{e}"
        );
    }

    #[test]
    fn columns_option_wins_over_the_header() {
        let opts = TableOptions {
            columns: Some(vec![
                Column::Gx,
                Column::Gy,
                Column::Gz,
                Column::Ax,
                Column::Ay,
                Column::Az,
                Column::Ignore,
                Column::Time,
            ]),
            time_unit: Some(TimeUnit::Us),
            rate_hz: None,
        };
        let f = read("a,b,c,d,e,f,g,h\n4,5,6,1,2,3,text,1500\n", &opts).unwrap();
        assert_eq!(f.layout.source, LayoutSource::Columns);
        assert_eq!(f.acc.xyz[0], v(1.0, 2.0, 3.0));
        assert_eq!(f.gyr.xyz[0], v(4.0, 5.0, 6.0));
        assert_eq!(f.acc.t_s[0], 0.0015);
        // Without a header, a first sample line with text in a skipped column is a sample.
        let f = read(
            "4,5,6,1,2,3,imu_link,1500\n4,5,6,1,2,4,imu_link,1600\n",
            &opts,
        )
        .unwrap();
        assert_eq!(f.acc.t_s, vec![0.0015, 0.0016]);
        assert_eq!(f.acc.line_of(0), 1);
    }

    #[test]
    fn a_missing_or_doubled_column_names_file_line_and_column() {
        let e = err(
            "# logger v2\ntime,ax,ay,az,gx,gy\n0,1,2,3,4,5\n",
            &no_opts(),
        );
        assert!(
            e.starts_with("imu.csv:2: no column for gz in the header `time,ax,ay,az,gx,gy`"),
            "{e}"
        );
        assert!(e.contains("read as t=`time`, ax=`ax`"), "{e}");
        assert!(
            e.contains("names recognised") && e.contains("gyro_x"),
            "{e}"
        );
        assert!(e.contains("--columns"), "{e}");

        let e = err("t,ax,ay,az,acc_x,gx,gy,gz\n0,1,2,3,4,5,6,7\n", &no_opts());
        assert!(
            e.starts_with("imu.csv:1: columns `ax` and `acc_x` of the header `t,ax,ay,az,acc_x,gx,gy,gz` both read as ax"),
            "{e}"
        );
        let e = err("t,time,ax,ay,az,gx,gy,gz\n0,0,1,2,3,4,5,6\n", &no_opts());
        assert!(e.contains("columns `t` and `time`"), "{e}");

        let e = err("t,ax,ay,az,gx,gy,gz\n0,1,2,3,4,5\n", &no_opts());
        assert!(e.starts_with("imu.csv:1: the header `t,ax,ay,az,gx,gy,gz` has 7 comma-separated names but the first sample line (line 2) has 6 fields"), "{e}");
    }
}
