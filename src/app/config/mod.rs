//! The configuration file of `record` and the `check-config` command.
//!
//! The file is TOML (the commented reference is `config/imu-dumper.toml`, installed as
//! [`SYSTEM_CONFIG`] for the systemd service). This module owns which file is read, its schema
//! (`schema`: the keys and their checked types), merging it into [`RecordArgs`], the validation
//! of the merged settings, and their rendering (`render`).
//!
//! Invariants:
//! - Precedence: command line (and environment) > file > built-in defaults. A file value is
//!   taken only when clap reports the option as defaulted or absent, so an option given on the
//!   command line wins even when it equals the built-in default (`--baud 115200`).
//! - Where the recording goes is one choice (`acc_file` + `gyr_file`, or a session folder in
//!   `sessions_dir`): if the command line names any of the three, the file's three are all
//!   ignored, so the file's pair can never silently override `--sessions-dir`; the file's
//!   `mag_file` goes with them (it was meant beside the file's pair).
//! - Every option of `record` has exactly one key (`schema::KEYS`), except `--config` itself and
//!   imu_tk2's accepted-but-unused `alpha` and `use_acc_G`; unknown keys are errors. Tests hold
//!   the key table, the schema, the merge, the rendering and the shipped file to each other.
//! - Every error names the file; an error in the file also gives its line and column.
//! - Values are checked by the same parsers that use them later, and the merged settings are
//!   validated before `record` touches the port: a setting can only fail before the recording,
//!   never after it.
//! - Paths are kept as written: relative ones are relative to the working directory; `plot`,
//!   `ini` and `mag_file` are relative to the session folder in sessions mode (resolved by
//!   `record`).

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use anyhow::{Context, Result};
use clap::parser::ValueSource;
use clap::{ArgMatches, CommandFactory, FromArgMatches};

use imu_dumper::serial::{DataBits, FlowControl, Parity, StopBits};
use imu_dumper::wire::text::{TextConfig, TimeUnit};

use super::args::{CheckConfigArgs, Cli, FormatArg, RecordArgs};
use super::errors::ConfigError;

mod render;
mod schema;

pub use render::render;
#[cfg(test)]
use schema::KEYS;
use schema::{ConfigFile, FilePath, LogFilter};

/// The file `record` and `check-config` read when neither `--config` nor `IMU_DUMPER_CONFIG`
/// names one (and it exists).
pub const SYSTEM_CONFIG: &str = "/etc/imu-dumper/config.toml";

// ---- loading and merging ----------------------------------------------------------------

/// Read and parse one file.
fn load(path: &Path) -> Result<ConfigFile, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|error| ConfigError::Read {
        path: path.to_path_buf(),
        error,
    })?;
    toml::from_str(&text).map_err(|e| ConfigError::Parse {
        path: path.to_path_buf(),
        position: e.span().and_then(|s| line_column(&text, s.start)),
        message: e.message().trim_end().to_owned(),
    })
}

/// 1-based line and column (in characters) of a byte offset.
fn line_column(text: &str, offset: usize) -> Option<(usize, usize)> {
    let before = text.get(..offset)?;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    Some((
        before.matches('\n').count() + 1,
        before[line_start..].chars().count() + 1,
    ))
}

/// Whether the user set the option (the file must not override it).
fn given(m: &ArgMatches, id: &str) -> bool {
    matches!(
        m.value_source(id),
        Some(ValueSource::CommandLine | ValueSource::EnvVariable)
    )
}

/// Take the file's value unless the option was given.
fn take<T>(m: &ArgMatches, id: &str, dst: &mut T, file: Option<T>) {
    if let Some(v) = file {
        if !given(m, id) {
            *dst = v;
        }
    }
}

/// One line per key: `"clap id" => destination, file value;` (converted with `Into`, e.g. a
/// path into `Some(path)`).
macro_rules! take {
    ($m:expr; $($id:literal => $dst:expr, $src:expr;)*) => {
        $( take($m, $id, &mut $dst, $src.map(Into::into)); )*
    };
}

fn merge(a: &mut RecordArgs, f: ConfigFile, m: &ArgMatches) {
    let (p, w, s, o, c) = (f.port, f.wire, f.session, f.output, f.calibration);
    take! { m;
        "port" => a.port.port, p.path;
        "baud" => a.port.baud, p.baud;
        "data_bits" => a.port.data_bits, p.data_bits;
        "parity" => a.port.parity, p.parity;
        "stop_bits" => a.port.stop_bits, p.stop_bits;
        "flow" => a.port.flow, p.flow;
        "wait_device" => a.port.wait_device, p.wait_device;
        "unplugged_timeout" => a.port.unplugged_timeout, p.unplugged_timeout;
        "lock_dir" => a.port.lock_dir, p.lock_dir;

        "format" => a.wire.format, w.format;
        "columns" => a.wire.columns, w.columns;
        "time_unit" => a.wire.time_unit, w.time_unit;
        "imu_index" => a.wire.imu_index, w.imu_index;
        "mavlink_message" => a.wire.mavlink_message, w.mavlink_message.map(String::from);
        "mavlink_rate" => a.wire.mavlink_rate, w.mavlink_rate;

        "t_wait" => a.t_wait, s.t_wait;
        "poses" => a.poses, s.poses;
        "target_acc_ppm" => a.target_acc_ppm, s.target_acc_ppm;
        "target_gyr_ppm" => a.target_gyr_ppm, s.target_gyr_ppm;
        "min_poses" => a.min_poses, s.min_poses;
        "bell" => a.bell, s.bell;
        "warmup" => a.warmup, s.warmup;
        "auto_stop" => a.auto_stop, s.auto_stop;
        "recover" => a.recover, s.recover;
        "no_calibrate" => a.no_calibrate, s.calibrate.map(|v| !v);

        "overwrite" => a.overwrite, o.overwrite;
        "write_retry_timeout" => a.write_retry_timeout, o.write_retry_timeout;
        "fallback_dir" => a.fallback_dir, o.fallback_dir;
        "suffix" => a.suffix, o.suffix;
        "plot" => a.plot, o.plot;
        "ini" => a.ini, o.ini;
        "ini_g_line" => a.ini_g_line, o.ini_g_line;

        "g_mag" => a.calib.g_mag, c.g_mag;
        "init_interval_duration" => a.calib.init_interval_duration, c.init_interval_duration;
        "gyr_dt" => a.calib.gyr_dt, c.gyr_dt;
        "nominal_1g_norm" => a.calib.nominal_1g_norm, c.nominal_1g_norm;
        "min_num_intervals" => a.calib.min_num_intervals, c.min_num_intervals;
        "interval_n_samples" => a.calib.interval_n_samples, c.interval_n_samples;
        "win_n_samples" => a.calib.win_n_samples, c.win_n_samples;
        "max_iter" => a.calib.max_iter, c.max_iter;
        "acc_use_means" => a.calib.acc_use_means, c.acc_use_means;
        "opt_gyr_b" => a.calib.opt_gyr_b, c.opt_gyr_b;
        "use_gyr_g" => a.calib.use_gyr_g, c.use_gyr_g;
        "init_acc_bias" => a.calib.init_acc_bias, c.init_acc_bias;
        "init_gyr_scale" => a.calib.init_gyr_scale, c.init_gyr_scale;
        "acc_bias_bound" => a.calib.acc_bias_bound, c.acc_bias_bound;
        "legacy_spans" => a.calib.legacy_spans, c.legacy_spans;

        "log_level" => a.log_level, f.log.level;
    }
    // The destination is one choice (see the module invariants).
    if !["acc_file", "gyr_file", "sessions_dir"]
        .iter()
        .any(|id| given(m, id))
    {
        take! { m;
            "sessions_dir" => a.sessions_dir, o.sessions_dir;
            "acc_file" => a.acc_file, o.acc_file;
            "gyr_file" => a.gyr_file, o.gyr_file;
            "mag_file" => a.mag_file, o.mag_file.map(|p| PathBuf::from(String::from(p)));
        }
    }
}

/// The merged settings as `record` will use them. File values were checked on load; this also
/// covers the command line's, and what only the combination can get wrong.
fn validate(a: &RecordArgs) -> Result<(), String> {
    fn check<T: FromStr>(v: &str, key: &str) -> Result<(), String>
    where
        T::Err: fmt::Display,
    {
        v.parse::<T>()
            .map(|_| ())
            .map_err(|e| format!("{key}: {e}"))
    }
    let p = &a.port;
    check::<DataBits>(&p.data_bits, "port.data_bits (--data-bits)")?;
    check::<Parity>(&p.parity, "port.parity (--parity)")?;
    check::<StopBits>(&p.stop_bits, "port.stop_bits (--stop-bits)")?;
    check::<FlowControl>(&p.flow, "port.flow (--flow)")?;
    // `auto` may choose text: its columns must be usable too.
    if matches!(a.wire.format, FormatArg::Text | FormatArg::Auto) {
        let unit: TimeUnit = a
            .wire
            .time_unit
            .parse()
            .map_err(|e| format!("wire.time_unit (--time-unit): {e}"))?;
        TextConfig::parse(&a.wire.columns, unit)
            .map_err(|e| format!("wire.columns (--columns): {e}"))?;
    }
    super::wire::mavlink_config(&a.wire)?;
    check::<LogFilter>(&a.log_level, "log.level (--log-level)")?;
    // These become Durations (which panic on NaN, infinity and negatives) or drive the timer.
    // inf: wait for the device as long as it takes (the service's setting).
    if p.wait_device.is_nan() || p.wait_device < 0.0 {
        return Err(format!(
            "port.wait_device (--wait-device) must be a number of seconds >= 0, or inf for no \
             limit, got {}",
            p.wait_device
        ));
    }
    for (v, key, positive) in [
        (
            p.unplugged_timeout,
            "port.unplugged_timeout (--unplugged-timeout)",
            false,
        ),
        (a.warmup, "session.warmup (--warmup)", false),
        (
            a.write_retry_timeout,
            "output.write_retry_timeout (--write-retry-timeout)",
            false,
        ),
        (a.t_wait, "session.t_wait (--t-wait)", true),
    ] {
        let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
        if !ok {
            let want = if positive { "> 0" } else { ">= 0" };
            return Err(format!("{key} must be a number of seconds {want}, got {v}"));
        }
    }
    if p.lock_dir
        .as_ref()
        .is_some_and(|d| d.as_os_str().is_empty())
    {
        return Err("port.lock_dir (--lock-dir) must name a folder, not be empty".to_owned());
    }
    for (v, key) in [
        (
            a.target_acc_ppm,
            "session.target_acc_ppm (--target-acc-ppm)",
        ),
        (
            a.target_gyr_ppm,
            "session.target_gyr_ppm (--target-gyr-ppm)",
        ),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("{key} must be a number of ppm > 0, got {v}"));
        }
    }
    if a.poses == 0 {
        return Err("session.poses (--poses) must be at least 1, got 0".to_owned());
    }
    if let Some(mag) = &a.mag_file {
        let key = "output.mag_file (--mag-file)";
        mag.to_str()
            .map_or(Ok(FilePath), str::parse::<FilePath>)
            .map_err(|e| format!("{key}: {e}"))?;
        if [&a.acc_file, &a.gyr_file]
            .into_iter()
            .any(|f| f.as_ref() == Some(mag))
        {
            return Err(format!(
                "{key} must be another file than output.acc_file and output.gyr_file, got {}",
                mag.display()
            ));
        }
    }
    if a.acc_file.is_some() != a.gyr_file.is_some() {
        return Err(
            "output.acc_file and output.gyr_file go together: set both, or neither \
                    to record into a session folder of output.sessions_dir"
                .to_owned(),
        );
    }
    // Checked here and not only by the calibration, which runs after the recording.
    a.calib
        .to_options()
        .validate()
        .map_err(|e| format!("calibration: {e}"))
}

/// Merge the configuration file into `args` and validate the result; `system` is the file read
/// when `args.config` names none. On success `args.config` is the file that was read.
fn resolve_from(
    mut args: RecordArgs,
    m: &ArgMatches,
    system: &Path,
) -> Result<RecordArgs, ConfigError> {
    let file = match args.config.take() {
        Some(p) => Some(p),
        // Only a system file that is certainly absent is skipped: an unreadable one is an error.
        None => match system.try_exists() {
            Ok(false) => None,
            _ => Some(system.to_path_buf()),
        },
    };
    // The command line with the built-in defaults alone: if that is invalid, an option is at
    // fault (exit 64) whatever the file says; otherwise an invalid merge is the file's (exit 78).
    // A file that cannot be read or parsed is reported first, as before any check of the
    // settings.
    let options = validate(&args);
    let loaded = file.as_deref().map(load).transpose()?;
    options.map_err(|message| ConfigError::Options { message })?;
    if let (Some(path), Some(loaded)) = (&file, loaded) {
        merge(&mut args, loaded, m);
        validate(&args).map_err(|message| ConfigError::Invalid {
            file: path.clone(),
            message,
        })?;
    }
    args.config = file;
    Ok(args)
}

/// The settings `record` runs with: `args` as clap parsed them (`m`: the `record` subcommand's
/// matches) with the configuration file merged in and validated. The file is `args.config`
/// (`--config` or `IMU_DUMPER_CONFIG`), which must exist, else [`SYSTEM_CONFIG`] if it exists,
/// else none. Afterwards `config` names the file that was read, for [`describe_source`].
pub fn resolve_record(args: RecordArgs, m: &ArgMatches) -> Result<RecordArgs> {
    Ok(resolve_from(args, m, Path::new(SYSTEM_CONFIG))?)
}

/// Where resolved settings came from, for the log.
pub fn describe_source(a: &RecordArgs) -> String {
    match &a.config {
        Some(p) => format!("configuration file {}", p.display()),
        None => {
            format!("no configuration file ({SYSTEM_CONFIG} does not exist): built-in defaults")
        }
    }
}

// ---- check-config -----------------------------------------------------------------------

/// `check-config [FILE]`: resolve exactly as `record` would without options, print the file
/// and the effective settings.
pub fn check_config(a: &CheckConfigArgs) -> Result<()> {
    let matches = Cli::command()
        .try_get_matches_from(["imu-dumper", "record"])
        .context("building the default settings of record")?;
    let m = matches
        .subcommand_matches("record")
        .context("building the default settings of record")?;
    let mut args = RecordArgs::from_arg_matches(m).context("building the default settings")?;
    args.config = a.file.clone();
    let args = resolve_from(args, m, Path::new(SYSTEM_CONFIG))?;
    match &args.config {
        Some(p) => println!("# {}: valid", p.display()),
        None => println!("# {}", describe_source(&args)),
    }
    println!("# the settings `imu-dumper record` uses (options on its command line override them)");
    println!();
    print!("{}", render(&args));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::app::args::RecoverPolicy;
    use std::io::Write;

    /// A file with every key set to a value other than the built-in default.
    const FULL: &str = r#"
[port]
path = "/dev/ttyUSB3"
baud = 9600
data_bits = 7
parity = "even"
stop_bits = 2
flow = "hardware"
wait_device = 12.5
unplugged_timeout = 60.0
lock_dir = "/tmp/imu-locks"

[wire]
format = "mavlink"
columns = "ax,ay,az,gx,gy,gz,_"
time_unit = "ms"
imu_index = 1
mavlink_message = "SCALED_IMU"
mavlink_rate = 250.0

[session]
t_wait = 4.0
poses = 30
target_acc_ppm = 100.0
target_gyr_ppm = 300.0
min_poses = 12
bell = true
warmup = 10.0
auto_stop = true
recover = "never"
calibrate = false

[output]
sessions_dir = "sessions"
acc_file = "a.txt"
gyr_file = "g.txt"
mag_file = "m.txt"
overwrite = true
write_retry_timeout = 30.0
fallback_dir = "/var/tmp/fb"
suffix = "cal"
plot = "norm.svg"
ini = "calib.ini"
ini_g_line = true

[calibration]
g_mag = 9.81
init_interval_duration = 30.0
gyr_dt = 0.01
nominal_1g_norm = 16384.0
min_num_intervals = 12
interval_n_samples = 200
win_n_samples = 51
max_iter = 50
acc_use_means = true
opt_gyr_b = true
use_gyr_G = true
init_acc_bias = 1.0
init_gyr_scale = 0.000266
acc_bias_bound = true
legacy_spans = true

[log]
level = "debug"
"#;

    const SHIPPED: &str = include_str!("../../../config/imu-dumper.toml");

    fn matches(argv: &[&str]) -> ArgMatches {
        let full = ["imu-dumper", "record"].iter().chain(argv);
        let m = Cli::command()
            .try_get_matches_from(full)
            .expect("a valid command line");
        m.subcommand_matches("record").expect("record").clone()
    }

    fn args(m: &ArgMatches) -> RecordArgs {
        RecordArgs::from_arg_matches(m).expect("record arguments")
    }

    fn temp_file(text: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().expect("temp file");
        f.write_all(text.as_bytes()).expect("write temp file");
        f
    }

    /// `record --config <file with text> argv...` through the public entry point.
    fn resolve(text: &str, argv: &[&str]) -> Result<RecordArgs> {
        let f = temp_file(text);
        let path = f.path().to_str().expect("UTF-8 temp path");
        let mut full = vec!["--config", path];
        full.extend_from_slice(argv);
        let m = matches(&full);
        resolve_record(args(&m), &m)
    }

    fn defaults() -> RecordArgs {
        let m = matches(&["--config", "/dev/null"]);
        resolve_record(args(&m), &m).expect("defaults are valid")
    }

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).expect("valid TOML")
    }

    /// The key names a section accepts, from serde's unknown-field message.
    fn schema_fields(doc: &str) -> Vec<String> {
        let err = match toml::from_str::<ConfigFile>(doc) {
            Ok(_) => panic!("an unknown key must be rejected: {doc}"),
            Err(e) => e,
        };
        let msg = err.message();
        let list = msg.split_once("expected").map_or("", |(_, l)| l);
        list.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_owned)
            .collect()
    }

    fn sections() -> Vec<&'static str> {
        let mut s: Vec<&str> = KEYS.iter().map(|k| k.0).collect();
        s.dedup();
        s
    }

    #[test]
    fn every_record_option_has_a_key() {
        let cmd = Cli::command();
        let record = cmd.find_subcommand("record").expect("record subcommand");
        let skip = ["help", "version", "config", "alpha", "use_acc_g"];
        let ids: Vec<&str> = KEYS.iter().map(|k| k.2).collect();
        for arg in record.get_arguments() {
            let id = arg.get_id().as_str();
            if !skip.contains(&id) {
                assert!(ids.contains(&id), "--{id} has no configuration key");
            }
        }
        for id in &ids {
            assert!(
                record.get_arguments().any(|a| a.get_id() == *id),
                "key table names `{id}`, which is not an option of record"
            );
        }
        let mut keys: Vec<(&str, &str)> = KEYS.iter().map(|k| (k.0, k.1)).collect();
        keys.sort();
        keys.dedup();
        assert_eq!(keys.len(), KEYS.len(), "a key appears twice");
    }

    #[test]
    fn the_schema_has_exactly_the_keys_of_the_table() {
        let mut top = schema_fields("[zz_unknown]\n");
        top.sort();
        let mut want = sections();
        want.sort();
        assert_eq!(top, want);
        for sec in sections() {
            let mut got = schema_fields(&format!("[{sec}]\nzz_unknown = 1\n"));
            got.sort();
            let mut want: Vec<&str> = KEYS.iter().filter(|k| k.0 == sec).map(|k| k.1).collect();
            want.sort();
            assert_eq!(got, want, "[{sec}]");
        }
    }

    #[test]
    fn every_key_is_merged_and_rendered() {
        let a = resolve(FULL, &[]).expect("FULL is valid");
        let rendered = render(&a);
        assert!(!rendered.contains("(unset)"), "{rendered}");
        assert_eq!(table(&rendered), table(FULL), "{rendered}");
        // And nothing in FULL is a default by accident.
        let d = table(&render(&defaults()));
        for (sec, key, _) in KEYS {
            assert_ne!(
                d.get(*sec).and_then(|s| s.get(*key)),
                table(FULL).get(*sec).and_then(|s| s.get(*key)),
                "{sec}.{key} in FULL is the default"
            );
        }
    }

    #[test]
    fn defaults_render_unset_options_as_comments() {
        let r = render(&defaults());
        for key in [
            "path",
            "lock_dir",
            "sessions_dir",
            "acc_file",
            "gyr_file",
            "mag_file",
            "plot",
            "ini",
            "nominal_1g_norm",
            "interval_n_samples",
            "win_n_samples",
            "init_acc_bias",
            "init_gyr_scale",
            "mavlink_message",
            "mavlink_rate",
        ] {
            assert!(r.contains(&format!("\n# {key} = (unset)\n")), "{key}: {r}");
        }
        assert!(r.contains("\nbaud = 115200\n"), "{r}");
        assert!(r.contains("\ng_mag = 9.805622\n"), "{r}");
        assert!(r.contains("\ncalibrate = true\n"), "{r}");
        // The rendering reads back as the same settings.
        assert_eq!(
            render(&resolve(&r, &[]).expect("rendered file is valid")),
            r
        );
    }

    #[test]
    fn the_shipped_file_mentions_every_key_in_its_section() {
        let mut section = String::new();
        let mut found = Vec::new();
        for line in SHIPPED.lines().map(str::trim) {
            if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                section = name.to_owned();
                continue;
            }
            let body = line.trim_start_matches('#').trim_start();
            if let Some((key, _)) = body.split_once('=') {
                found.push((section.clone(), key.trim().to_owned()));
            }
        }
        for (sec, key, _) in KEYS {
            assert!(
                found.iter().any(|(s, k)| s == sec && k == key),
                "config/imu-dumper.toml does not mention {sec}.{key}"
            );
        }
    }

    #[test]
    fn the_shipped_file_sets_the_service_values_and_otherwise_the_defaults() {
        let a = resolve(SHIPPED, &[]).expect("the shipped file is valid");
        assert_eq!(a.port.port.as_deref(), Some(Path::new("/dev/imu0")));
        assert!(
            a.port.wait_device.is_infinite(),
            "the service waits as long as it takes"
        );
        assert!(a.auto_stop);
        assert_eq!(a.recover, RecoverPolicy::Auto);
        assert_eq!(a.plot.as_deref(), Some(Path::new("acc_norm.svg")));
        assert_eq!(
            a.fallback_dir.as_deref(),
            Some(Path::new("/run/imu-dumper-fallback"))
        );
        let (file, builtin) = (table(&render(&a)), table(&render(&defaults())));
        let service = [
            ("port", "path"),
            ("port", "wait_device"),
            ("session", "auto_stop"),
            ("session", "recover"),
            ("output", "plot"),
            ("output", "fallback_dir"),
        ];
        for (sec, key, _) in KEYS {
            if !service.contains(&(*sec, *key)) {
                assert_eq!(
                    file[*sec].get(*key),
                    builtin[*sec].get(*key),
                    "{sec}.{key}: the shipped value is not the built-in default"
                );
            }
        }
    }

    #[test]
    fn the_file_applies_where_the_command_line_is_silent() {
        let text = "[port]\nbaud = 9600\n[calibration]\ng_mag = 9.81\n";
        let a = resolve(text, &[]).expect("valid");
        assert_eq!((a.port.baud, a.calib.g_mag), (9600, 9.81));
        assert_eq!(a.port.parity, "none", "untouched keys keep the default");
    }

    #[test]
    fn the_command_line_wins_even_with_the_default_value() {
        let text = "[port]\nbaud = 9600\n[calibration]\ng_mag = 9.81\n";
        let a = resolve(text, &["--baud", "115200"]).expect("valid");
        assert_eq!((a.port.baud, a.calib.g_mag), (115_200, 9.81));
        for argv in [["--g_mag=9.7"], ["--g-mag=9.7"]] {
            let a = resolve(text, &argv).expect("valid");
            assert_eq!((a.port.baud, a.calib.g_mag), (9600, 9.7), "{argv:?}");
        }
        let a = resolve(text, &["--g_mag", "9.805622"]).expect("valid");
        assert_eq!(a.calib.g_mag, 9.805622);
    }

    #[test]
    fn booleans_and_the_negated_calibrate_key() {
        let text = "[session]\ncalibrate = false\nauto_stop = true\n";
        let a = resolve(text, &[]).expect("valid");
        assert!(a.no_calibrate && a.auto_stop);
        let a = resolve(text, &["--no-calibrate=false", "--auto-stop=false"]).expect("valid");
        assert!(!a.no_calibrate && !a.auto_stop);
    }

    #[test]
    fn a_destination_on_the_command_line_replaces_the_files() {
        let text = "[output]\nacc_file = \"a\"\ngyr_file = \"g\"\nsessions_dir = \"s\"\n";
        let a = resolve(text, &["--sessions-dir", "/tmp/x"]).expect("valid");
        assert_eq!(a.sessions_dir.as_deref(), Some(Path::new("/tmp/x")));
        assert_eq!((a.acc_file, a.gyr_file), (None, None));
        let a = resolve(text, &["--acc-file", "A", "--gyr-file", "G"]).expect("valid");
        assert_eq!(a.acc_file.as_deref(), Some(Path::new("A")));
        assert_eq!(a.sessions_dir, None);
        let a = resolve(text, &[]).expect("valid");
        assert_eq!(a.gyr_file.as_deref(), Some(Path::new("g")));
    }

    #[test]
    fn the_magnetometer_file_goes_with_the_destination_and_is_checked() {
        let text = "[output]\nacc_file = \"a\"\ngyr_file = \"g\"\nmag_file = \"m\"\n";
        let a = resolve(text, &[]).expect("valid");
        assert_eq!(a.mag_file.as_deref(), Some(Path::new("m")));
        // The file's is meant beside the file's pair: another destination drops it.
        for argv in [
            &["--sessions-dir", "/tmp/x"][..],
            &["--acc-file", "A", "--gyr-file", "G"],
        ] {
            assert_eq!(
                resolve(text, argv).expect("valid").mag_file,
                None,
                "{argv:?}"
            );
        }
        let a = resolve(text, &["--mag-file", "M"]).expect("valid");
        assert_eq!(a.mag_file.as_deref(), Some(Path::new("M")));
        for (bad, words) in [
            ("mag_file = \"\"", "an empty path"),
            ("mag_file = \"data/\"", "`data/` names a folder, not a file"),
            ("mag_file = \"..\"", "`..` names a folder"),
            ("mag_file = true", "a string"),
        ] {
            let msg = format!(
                "{:#}",
                resolve(&format!("[output]\n{bad}\n"), &[]).expect_err(bad)
            );
            assert!(
                msg.contains("line 2") && msg.contains(words),
                "{bad}: {msg}"
            );
        }
        let msg = format!(
            "{:#}",
            resolve(
                "[output]\nacc_file = \"a\"\ngyr_file = \"g\"\nmag_file = \"g\"\n",
                &[]
            )
            .expect_err("same file")
        );
        assert!(
            msg.contains("output.mag_file (--mag-file) must be another file"),
            "{msg}"
        );
        // On the command line (clap itself refuses an empty one).
        let e = resolve("", &["--mag-file", "out/"]).expect_err("a folder");
        assert!(
            format!("{e:#}").contains("--mag-file): `out/` names a folder"),
            "{e:#}"
        );
    }

    #[test]
    fn acc_file_without_gyr_file_is_an_error() {
        let e = resolve("[output]\nacc_file = \"a\"\n", &[]).expect_err("half a pair");
        let msg = format!("{e:#}");
        assert!(msg.contains("gyr_file"), "{msg}");
        assert!(e.downcast_ref::<ConfigError>().is_some());
    }

    #[test]
    fn errors_name_the_file_the_key_and_the_line() {
        let f = temp_file("[port]\nbaud = 9600\nbad_key = 1\n");
        let path = f.path().to_str().expect("UTF-8").to_owned();
        let m = matches(&["--config", &path]);
        let e = resolve_record(args(&m), &m).expect_err("unknown key");
        let msg = format!("{e:#}");
        assert!(msg.contains(&path), "{msg}");
        assert!(msg.contains("line 3, column 1"), "{msg}");
        assert!(msg.contains("unknown field `bad_key`"), "{msg}");

        let msg = format!(
            "{:#}",
            resolve("[port]\n\nbaud = \"fast\"\n", &[]).expect_err("type")
        );
        assert!(msg.contains("line 3, column 8"), "{msg}");
        let msg = format!(
            "{:#}",
            resolve("[port]\nparity = \"mark\"\n", &[]).expect_err("parity")
        );
        assert!(
            msg.contains("line 2") && msg.contains("invalid parity `mark`"),
            "{msg}"
        );
        let msg = format!(
            "{:#}",
            resolve("[port]\ndata_bits = 9\n", &[]).expect_err("bits")
        );
        assert!(
            msg.contains("line 2") && msg.contains("5, 6, 7 or 8"),
            "{msg}"
        );
        let msg = format!(
            "{:#}",
            resolve("[wire]\nformat = \"csv\"\n", &[]).expect_err("fmt")
        );
        assert!(
            msg.contains("line 2") && msg.contains("`witmotion`"),
            "{msg}"
        );
        let msg = format!(
            "{:#}",
            resolve("[wire]\ncolumns = \"t,ax\"\n", &[]).expect_err("cols")
        );
        assert!(msg.contains("line 2") && msg.contains("ay"), "{msg}");
        let msg = format!(
            "{:#}",
            resolve("[log]\nlevel = \"verbose\"\n", &[]).expect_err("lvl")
        );
        assert!(msg.contains("line 2") && msg.contains("`verbose`"), "{msg}");
        let msg = format!(
            "{:#}",
            resolve("[calibration]\nalpha = 1.0\n", &[]).expect_err("a")
        );
        assert!(msg.contains("unknown field `alpha`"), "{msg}");
        let msg = format!("{:#}", resolve("[port\n", &[]).expect_err("syntax"));
        assert!(msg.contains("line 1"), "{msg}");
    }

    #[test]
    fn auto_is_the_default_format_and_needs_usable_text_columns() {
        assert_eq!(defaults().wire.format, FormatArg::Auto);
        assert!(render(&defaults()).contains("\nformat = \"auto\"\n"));
        // `auto` may choose text, so its columns are checked before the port is opened.
        let e = resolve("", &["--columns", "t,ax"]).expect_err("auto with bad columns");
        assert!(
            format!("{e:#}").contains("wire.columns (--columns)"),
            "{e:#}"
        );
        let e = resolve("", &["--format", "auto", "--time-unit", "min"]).expect_err("unit");
        assert!(format!("{e:#}").contains("--time-unit"), "{e:#}");
        assert!(resolve("", &["--format", "witmotion", "--columns", "t,ax"]).is_ok());
        let a = resolve("[wire]\nformat = \"text\"\n", &[]).expect("valid");
        assert_eq!(a.wire.format, FormatArg::Text);
    }

    #[test]
    fn merged_values_are_validated_before_recording() {
        let msg = format!(
            "{:#}",
            resolve("[calibration]\ng_mag = -1.0\n", &[]).expect_err("g")
        );
        assert!(msg.contains("g_mag must be a positive number"), "{msg}");
        let msg = format!(
            "{:#}",
            resolve("[port]\nwait_device = -1\n", &[]).expect_err("negative")
        );
        assert!(msg.contains("port.wait_device"), "{msg}");
        let msg = format!(
            "{:#}",
            resolve("[port]\nunplugged_timeout = inf\n", &[]).expect_err("inf")
        );
        assert!(msg.contains("port.unplugged_timeout"), "{msg}");
        // No limit on the wait for the device: the service's setting.
        let a = resolve("[port]\nwait_device = inf\n", &[]).expect("inf is no limit");
        assert!(a.port.wait_device.is_infinite());
        let e = resolve("", &["--parity", "mark"]).expect_err("command line parity");
        assert!(format!("{e:#}").contains("--parity"), "{e:#}");
        let e = resolve("", &["--win_n_samples", "10"]).expect_err("window");
        assert!(format!("{e:#}").contains("win_n_samples"), "{e:#}");
        assert!(resolve("[log]\nlevel = \"warn,imu_dumper=debug\"\n", &[]).is_ok());
    }

    #[test]
    fn integers_are_accepted_for_seconds_and_text_for_bits() {
        let a = resolve("[port]\nwait_device = 600\ndata_bits = \"7\"\n", &[]).expect("valid");
        assert_eq!(
            (a.port.wait_device, a.port.data_bits.as_str()),
            (600.0, "7")
        );
    }

    #[test]
    fn the_files_to_read() {
        let m = matches(&["--config", "/nonexistent/imu-dumper.toml"]);
        let e = resolve_record(args(&m), &m).expect_err("an explicit file must exist");
        assert!(
            format!("{e:#}").contains("/nonexistent/imu-dumper.toml"),
            "{e:#}"
        );

        // No --config: the system file when it exists, else defaults.
        let f = temp_file("[port]\nbaud = 9600\n");
        let mut m = matches(&[]);
        // The process environment may name a file; these tests must not depend on it.
        let mut a = args(&m);
        a.config = None;
        let a = resolve_from(a, &m, f.path()).expect("valid");
        assert_eq!((a.port.baud, a.config.as_deref()), (9600, Some(f.path())));
        m = matches(&[]);
        let mut a = args(&m);
        a.config = None;
        let a = resolve_from(a, &m, Path::new("/nonexistent/config.toml")).expect("valid");
        assert_eq!((a.port.baud, a.config), (115_200, None));
    }

    #[test]
    fn line_and_column_count_characters() {
        assert_eq!(line_column("a\nbé = 1", 5), Some((2, 3)));
        assert_eq!(line_column("abc", 0), Some((1, 1)));
        assert_eq!(line_column("é", 1), None);
    }
}
