//! File formats: what the recorder writes and the calibrator reads, and what the calibrator
//! hands to other tools.
//!
//! - [`dumper`]: the IMUCalibDumper accelerometer/gyroscope text files (`timestamp_s x y z`, one
//!   sample a line), read in parallel and paired by timestamp into a [`crate::sample::Recording`];
//!   and one-file logs with both triads on a line ([`dumper::table`]: `t,ax,ay,az,gx,gy,gz`, a
//!   header, any separator), read into the same two triads.
//! - [`input`]: opening those files, plain or gzip (by their magic bytes), in line-aligned blocks.
//! - [`space`]: what a failed write means (full, quota, read-only, failing, permission, removed),
//!   where, and the room needed against what is free.
//! - [`bag`]: ROS 1 and ROS 2 bags (MCAP, SQLite; compressed or not), the
//!   `sensor_msgs/Imu` messages of one topic read into the same two triads.
//! - [`params`]: the IMU-TK parameter files (`T`, `K`, bias, optionally `G`) and the robotology
//!   event-driven ini.
//!
//! Every reader reports a malformed input as a [`FormatError`] naming the file, the 1-based line
//! and what was expected: nothing is skipped silently (the C++ tools skip bad lines; we do not).

pub mod bag;
pub mod dumper;
pub mod durable;
pub mod input;
pub mod journal;
pub mod kalibr;
pub mod mag_params;
pub mod number;
pub mod outputs;
pub mod params;
pub mod space;

use std::fmt;
use std::path::PathBuf;

/// Which column of a `timestamp_s x y z` line a parse error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    Timestamp,
    X,
    Y,
    Z,
    /// A column past the fourth; the number is 1-based (5 is the first extra one).
    Extra(usize),
}

impl Field {
    /// The field in column `i` (0-based).
    pub fn from_column(i: usize) -> Self {
        match i {
            0 => Field::Timestamp,
            1 => Field::X,
            2 => Field::Y,
            3 => Field::Z,
            n => Field::Extra(n + 1),
        }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::Timestamp => f.write_str("field `timestamp`"),
            Field::X => f.write_str("field `x`"),
            Field::Y => f.write_str("field `y`"),
            Field::Z => f.write_str("field `z`"),
            Field::Extra(n) => write!(f, "extra field {n}"),
        }
    }
}

/// Everything that can be wrong with an input or output file.
///
/// Messages follow the compiler convention `path:line: what`, so editors can jump to the line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The operating system refused to read or write the file. The reason is the `source`, so
    /// an error chain printed with `{:#}` names it once.
    #[error("{}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// Writing to a caller-supplied writer failed (the path is the caller's to know).
    #[error("writing {what} failed")]
    Write {
        what: &'static str,
        #[source]
        source: std::io::Error,
    },

    /// A compressed input cannot be decompressed: its gzip data are damaged or cut short.
    /// `after_line` whole lines were read before the damage.
    #[error(
        "{}: the gzip data are damaged or cut short after line {after_line}",
        path.display()
    )]
    Decompress {
        path: PathBuf,
        after_line: usize,
        #[source]
        source: std::io::Error,
    },

    /// A line of a sample file is not `timestamp x y z` with four finite numbers.
    /// `found` is already quoted for display (a backticked token, or "the end of the line").
    #[error("{}:{line}: {field}: expected {expected}, found {found}", path.display())]
    Parse {
        path: PathBuf,
        line: usize,
        field: Field,
        found: String,
        expected: &'static str,
    },

    /// A field of a one-file log ([`dumper::table`]) is not what its column needs.
    /// `column` is 1-based; `name` is the header's name for it, or the role's (`ax`).
    #[error(
        "{}:{line}: column {column} `{name}`: expected {expected}, found {found}",
        path.display()
    )]
    Column {
        path: PathBuf,
        line: usize,
        column: usize,
        name: String,
        found: String,
        expected: String,
    },

    /// The columns of a one-file log cannot be told: `line` is the header's, or the first
    /// sample line's.
    #[error("{}:{line}: {problem}", path.display())]
    Layout {
        path: PathBuf,
        line: usize,
        problem: dumper::LayoutProblem,
    },

    /// A timestamp is smaller than the one of the sample before it.
    #[error(
        "{}:{line}: timestamp {this_s} s is earlier than {prev_s} s on line {prev_line}; \
         timestamps must not decrease",
        path.display()
    )]
    Unsorted {
        path: PathBuf,
        line: usize,
        prev_line: usize,
        prev_s: f64,
        this_s: f64,
    },

    /// A ROS bag cannot be read, or has no usable IMU topic ([`bag`]).
    #[error(transparent)]
    Bag(#[from] bag::BagError),

    /// The file has no sample at all (empty, or only blank and `#` lines).
    #[error("{}: no samples (the file is empty or has only blank and comment lines)", path.display())]
    Empty { path: PathBuf },

    /// Both files have samples, but no timestamp of one matches a timestamp of the other.
    #[error(
        "no sample of {} has a sample with the same timestamp in {} (tolerance {tolerance_s:e} s; \
         times {acc_first_s} s to {acc_last_s} s against {gyr_first_s} s to {gyr_last_s} s): \
         are these files from the same recording?",
        acc.display(),
        gyr.display()
    )]
    NoMatchedSamples {
        acc: PathBuf,
        gyr: PathBuf,
        tolerance_s: f64,
        acc_first_s: f64,
        acc_last_s: f64,
        gyr_first_s: f64,
        gyr_last_s: f64,
    },

    /// A parameter file does not have the IMU-TK layout.
    #[error("{}:{line}: {msg}", path.display())]
    Params {
        path: PathBuf,
        line: usize,
        msg: String,
    },

    /// The event-driven ini cannot carry the gyroscope's acceleration sensitivity `G`.
    #[error(
        "the event-driven ini has no entry for the gyroscope's acceleration sensitivity G, and G \
         is not zero: calibrate without G, or allow the extra `GYR_ACC_SENS` line (which the \
         event-driven stack does not read)"
    )]
    IniHasG,

    /// A parameter to be written is NaN or infinite; the file could not be read back.
    #[error("refusing to write {what}: {name} is not finite ({value})")]
    NotFinite {
        what: &'static str,
        name: &'static str,
        value: f64,
    },
}

/// Golden-file comparison shared by the format tests (and `plot`'s).
#[cfg(test)]
pub(crate) mod golden {
    use std::path::{Path, PathBuf};

    pub(crate) fn golden_path(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/golden")
            .join(name)
    }

    /// Compare `got` with `tests/golden/<name>`, panicking with a line diff. `UPDATE_GOLDEN=1`
    /// rewrites the file instead (review the change in git before committing it).
    pub(crate) fn assert_golden(name: &str, got: &str) {
        let path = golden_path(name);
        if std::env::var_os("UPDATE_GOLDEN").is_some() {
            if let Err(e) = std::fs::write(&path, got) {
                panic!("{}: {e}", path.display());
            }
            return;
        }
        let want = match std::fs::read_to_string(&path) {
            Ok(w) => w,
            Err(e) => panic!("{}: {e} (UPDATE_GOLDEN=1 creates it)", path.display()),
        };
        if want != got {
            panic!(
                "{} differs from the writer's output (- golden, + got):\n{}",
                path.display(),
                line_diff(&want, got)
            );
        }
    }

    /// A minimal line diff with line numbers; lines are shown with `{:?}` where they differ so
    /// that tabs and trailing spaces are visible. Enough for short files.
    pub(crate) fn line_diff(want: &str, got: &str) -> String {
        let (w, g): (Vec<&str>, Vec<&str>) =
            (want.split('\n').collect(), got.split('\n').collect());
        let mut out = String::new();
        for i in 0..w.len().max(g.len()) {
            match (w.get(i), g.get(i)) {
                (Some(a), Some(b)) if a == b => out.push_str(&format!("  {:3} {a}\n", i + 1)),
                (a, b) => {
                    if let Some(a) = a {
                        out.push_str(&format!("- {:3} {a:?}\n", i + 1));
                    }
                    if let Some(b) = b {
                        out.push_str(&format!("+ {:3} {b:?}\n", i + 1));
                    }
                }
            }
        }
        out
    }

    #[test]
    fn diff_marks_only_changed_lines() {
        let d = line_diff("a\nb\nc", "a\nB\nc\nd");
        assert_eq!(
            d,
            "    1 a\n-   2 \"b\"\n+   2 \"B\"\n    3 c\n+   4 \"d\"\n"
        );
    }
}
