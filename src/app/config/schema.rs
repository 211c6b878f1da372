//! The configuration file's schema: every key ([`KEYS`], with the option it sets), the
//! sections as serde sees them (unknown keys are errors), and the checked value types that
//! make a bad value an error with its line and column ([`Checked`], [`Choice`]).
//!
//! Pure data and parsers; loading, merging and validation are in the parent module, rendering
//! in `render`.

use std::fmt;
use std::marker::PhantomData;
use std::path::PathBuf;
use std::str::FromStr;

use clap::ValueEnum;
use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;

use imu_dumper::serial::{DataBits, FlowControl, Parity, StopBits};
use imu_dumper::wire::mavlink::ImuMessage;
use imu_dumper::wire::text::{TextConfig, TimeUnit};

use crate::app::args::{FormatArg, RecoverPolicy};

/// `(section, key, clap argument id)` of every setting, in the order they are rendered.
pub const KEYS: &[(&str, &str, &str)] = &[
    ("port", "path", "port"),
    ("port", "baud", "baud"),
    ("port", "data_bits", "data_bits"),
    ("port", "parity", "parity"),
    ("port", "stop_bits", "stop_bits"),
    ("port", "flow", "flow"),
    ("port", "wait_device", "wait_device"),
    ("port", "unplugged_timeout", "unplugged_timeout"),
    ("port", "lock_dir", "lock_dir"),
    ("wire", "format", "format"),
    ("wire", "columns", "columns"),
    ("wire", "time_unit", "time_unit"),
    ("wire", "imu_index", "imu_index"),
    ("wire", "mavlink_message", "mavlink_message"),
    ("wire", "mavlink_rate", "mavlink_rate"),
    ("session", "t_wait", "t_wait"),
    ("session", "poses", "poses"),
    ("session", "target_acc_ppm", "target_acc_ppm"),
    ("session", "target_gyr_ppm", "target_gyr_ppm"),
    ("session", "min_poses", "min_poses"),
    ("session", "bell", "bell"),
    ("session", "warmup", "warmup"),
    ("session", "auto_stop", "auto_stop"),
    ("session", "recover", "recover"),
    ("session", "calibrate", "no_calibrate"),
    ("output", "sessions_dir", "sessions_dir"),
    ("output", "acc_file", "acc_file"),
    ("output", "gyr_file", "gyr_file"),
    ("output", "mag_file", "mag_file"),
    ("output", "overwrite", "overwrite"),
    ("output", "write_retry_timeout", "write_retry_timeout"),
    ("output", "fallback_dir", "fallback_dir"),
    ("output", "suffix", "suffix"),
    ("output", "plot", "plot"),
    ("output", "ini", "ini"),
    ("output", "ini_g_line", "ini_g_line"),
    ("calibration", "g_mag", "g_mag"),
    (
        "calibration",
        "init_interval_duration",
        "init_interval_duration",
    ),
    ("calibration", "gyr_dt", "gyr_dt"),
    ("calibration", "nominal_1g_norm", "nominal_1g_norm"),
    ("calibration", "min_num_intervals", "min_num_intervals"),
    ("calibration", "interval_n_samples", "interval_n_samples"),
    ("calibration", "win_n_samples", "win_n_samples"),
    ("calibration", "max_iter", "max_iter"),
    ("calibration", "acc_use_means", "acc_use_means"),
    ("calibration", "opt_gyr_b", "opt_gyr_b"),
    ("calibration", "use_gyr_G", "use_gyr_g"),
    ("calibration", "init_acc_bias", "init_acc_bias"),
    ("calibration", "init_gyr_scale", "init_gyr_scale"),
    ("calibration", "acc_bias_bound", "acc_bias_bound"),
    ("calibration", "legacy_spans", "legacy_spans"),
    ("log", "level", "log_level"),
];

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ConfigFile {
    #[serde(default)]
    pub(super) port: PortKeys,
    #[serde(default)]
    pub(super) wire: WireKeys,
    #[serde(default)]
    pub(super) session: SessionKeys,
    #[serde(default)]
    pub(super) output: OutputKeys,
    #[serde(default)]
    pub(super) calibration: CalibrationKeys,
    #[serde(default)]
    pub(super) log: LogKeys,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PortKeys {
    pub(super) path: Option<PathBuf>,
    pub(super) baud: Option<u32>,
    pub(super) data_bits: Option<Checked<DataBits>>,
    pub(super) parity: Option<Checked<Parity>>,
    pub(super) stop_bits: Option<Checked<StopBits>>,
    pub(super) flow: Option<Checked<FlowControl>>,
    pub(super) wait_device: Option<f64>,
    pub(super) unplugged_timeout: Option<f64>,
    pub(super) lock_dir: Option<PathBuf>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct WireKeys {
    pub(super) format: Option<Choice<FormatArg>>,
    pub(super) columns: Option<Checked<ColumnSpec>>,
    pub(super) time_unit: Option<Checked<TimeUnit>>,
    pub(super) imu_index: Option<u8>,
    pub(super) mavlink_message: Option<Checked<ImuMessage>>,
    pub(super) mavlink_rate: Option<f64>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SessionKeys {
    pub(super) t_wait: Option<f64>,
    pub(super) poses: Option<usize>,
    pub(super) target_acc_ppm: Option<f64>,
    pub(super) target_gyr_ppm: Option<f64>,
    pub(super) min_poses: Option<usize>,
    pub(super) bell: Option<bool>,
    pub(super) warmup: Option<f64>,
    pub(super) auto_stop: Option<bool>,
    pub(super) recover: Option<Choice<RecoverPolicy>>,
    pub(super) calibrate: Option<bool>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct OutputKeys {
    pub(super) sessions_dir: Option<PathBuf>,
    pub(super) acc_file: Option<PathBuf>,
    pub(super) gyr_file: Option<PathBuf>,
    pub(super) mag_file: Option<Checked<FilePath>>,
    pub(super) overwrite: Option<bool>,
    pub(super) write_retry_timeout: Option<f64>,
    pub(super) fallback_dir: Option<PathBuf>,
    pub(super) suffix: Option<String>,
    pub(super) plot: Option<PathBuf>,
    pub(super) ini: Option<PathBuf>,
    pub(super) ini_g_line: Option<bool>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CalibrationKeys {
    pub(super) g_mag: Option<f64>,
    pub(super) init_interval_duration: Option<f64>,
    pub(super) gyr_dt: Option<f64>,
    pub(super) nominal_1g_norm: Option<f64>,
    pub(super) min_num_intervals: Option<usize>,
    pub(super) interval_n_samples: Option<usize>,
    pub(super) win_n_samples: Option<usize>,
    pub(super) max_iter: Option<usize>,
    pub(super) acc_use_means: Option<bool>,
    pub(super) opt_gyr_b: Option<bool>,
    #[serde(rename = "use_gyr_G")]
    pub(super) use_gyr_g: Option<bool>,
    pub(super) init_acc_bias: Option<f64>,
    pub(super) init_gyr_scale: Option<f64>,
    pub(super) acc_bias_bound: Option<bool>,
    pub(super) legacy_spans: Option<bool>,
}

#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LogKeys {
    pub(super) level: Option<Checked<LogFilter>>,
}

/// A text setting kept as written (`RecordArgs` holds it as text) but checked on load by the
/// parser that reads it later, so that toml puts the line and column on the error. Integers are
/// accepted too: `data_bits = 8` is the natural spelling.
pub(super) struct Checked<T>(String, PhantomData<fn() -> T>);

impl<T> From<Checked<T>> for String {
    fn from(v: Checked<T>) -> String {
        v.0
    }
}

impl<'de, T> Deserialize<'de> for Checked<T>
where
    T: FromStr,
    T::Err: fmt::Display,
{
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TextVisitor(|s: &str| match s.parse::<T>() {
            Ok(_) => Ok(Checked(s.to_owned(), PhantomData)),
            Err(e) => Err(e.to_string()),
        }))
    }
}

/// A value of one of the command line's enums, spelled as on the command line.
pub(super) struct Choice<T>(T);

impl<'de, T: ValueEnum> Deserialize<'de> for Choice<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(TextVisitor(|s: &str| {
            T::from_str(s, false).map(Choice).map_err(|_| {
                let names: Vec<String> = T::value_variants()
                    .iter()
                    .filter_map(|v| v.to_possible_value())
                    .map(|v| format!("`{}`", v.get_name()))
                    .collect();
                format!("`{s}` is not one of {}", names.join(", "))
            })
        }))
    }
}

impl From<Choice<FormatArg>> for FormatArg {
    fn from(v: Choice<FormatArg>) -> FormatArg {
        v.0
    }
}

impl From<Choice<RecoverPolicy>> for RecoverPolicy {
    fn from(v: Choice<RecoverPolicy>) -> RecoverPolicy {
        v.0
    }
}

/// Deserializes a string (or an integer, as its decimal text) through `F`.
pub(super) struct TextVisitor<F>(F);

impl<'de, R, F: FnOnce(&str) -> Result<R, String>> Visitor<'de> for TextVisitor<F> {
    type Value = R;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a string")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<R, E> {
        (self.0)(v).map_err(E::custom)
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<R, E> {
        self.visit_str(&v.to_string())
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<R, E> {
        self.visit_str(&v.to_string())
    }
}

/// A text-format column spec (the time unit does not affect which specs are valid).
pub(super) struct ColumnSpec;

impl FromStr for ColumnSpec {
    type Err = imu_dumper::wire::WireConfigError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        TextConfig::parse(s, TimeUnit::Us).map(|_| ColumnSpec)
    }
}

/// A path that names a file: not empty, and not a folder's (`data/`, `..`). Checked on load, so
/// that the error names the line, rather than when the file is written at the stop.
pub(super) struct FilePath;

impl FromStr for FilePath {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s.is_empty() {
            return Err("an empty path: name a file".to_owned());
        }
        let names_file = !s.ends_with('/') && std::path::Path::new(s).file_name().is_some();
        if !names_file {
            return Err(format!("`{s}` names a folder, not a file"));
        }
        Ok(FilePath)
    }
}

/// A log filter: a level, or `tracing` directives such as `info,imu_dumper=debug`.
pub(super) struct LogFilter;

impl FromStr for LogFilter {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        const LEVELS: [&str; 6] = ["error", "warn", "info", "debug", "trace", "off"];
        let expected = "expected error, warn, info, debug, trace or off, or directives such as \
                        `info,imu_dumper=debug`";
        if s.trim().is_empty() {
            return Err(format!("empty log level: {expected}"));
        }
        // A bare word is a *target* to EnvFilter: a misspelt level would pass and silence
        // everything else.
        for d in s.split(',').map(str::trim).filter(|d| !d.is_empty()) {
            let bare = !d.contains(['=', '[']);
            if bare && !LEVELS.iter().any(|l| l.eq_ignore_ascii_case(d)) {
                return Err(format!("unknown log level `{d}`: {expected}"));
            }
        }
        tracing_subscriber::EnvFilter::try_new(s)
            .map(|_| LogFilter)
            .map_err(|e| format!("invalid log filter `{s}`: {e}"))
    }
}
