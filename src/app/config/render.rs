//! The settings as TOML, as `check-config` prints them: every key of [`KEYS`] in its section,
//! unset optional ones as comments; the output is itself a valid configuration file.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::ValueEnum;

use super::schema::KEYS;
use crate::app::args::RecordArgs;

/// All settings as TOML, in the sections of the file; unset optional ones as comments
/// (`# nominal_1g_norm = (unset)`). The output is itself a valid configuration file.
pub fn render(a: &RecordArgs) -> String {
    let mut out = String::new();
    let mut section = "";
    for &(sec, key, id) in KEYS {
        if sec != section {
            if !section.is_empty() {
                out.push('\n');
            }
            let _ = writeln!(out, "[{sec}]");
            section = sec;
        }
        let _ = match value_of(a, id) {
            Some(v) => writeln!(out, "{key} = {v}"),
            None => writeln!(out, "# {key} = (unset)"),
        };
    }
    out
}

/// The TOML spelling of one setting; `None`: unset.
fn value_of(a: &RecordArgs, id: &str) -> Option<String> {
    let text = |v: &str| toml::Value::String(v.to_owned()).to_string();
    let path = |v: &Option<PathBuf>| v.as_ref().map(|p| text(&p.to_string_lossy()));
    let float = |v: f64| toml::Value::Float(v).to_string();
    // data_bits and stop_bits are numbers to a reader, text to clap.
    let number_or_text = |v: &str| match v.trim().parse::<u8>() {
        Ok(n) => n.to_string(),
        Err(_) => text(v),
    };
    let choice = |v: Option<clap::builder::PossibleValue>| v.map(|v| text(v.get_name()));
    let (p, c) = (&a.port, &a.calib);
    Some(match id {
        "port" => return path(&p.port),
        "baud" => p.baud.to_string(),
        "data_bits" => number_or_text(&p.data_bits),
        "parity" => text(&p.parity),
        "stop_bits" => number_or_text(&p.stop_bits),
        "flow" => text(&p.flow),
        "wait_device" => float(p.wait_device),
        "unplugged_timeout" => float(p.unplugged_timeout),
        "lock_dir" => return path(&p.lock_dir),
        "format" => return choice(a.wire.format.to_possible_value()),
        "columns" => text(&a.wire.columns),
        "time_unit" => text(&a.wire.time_unit),
        "imu_index" => a.wire.imu_index.to_string(),
        "mavlink_message" => return a.wire.mavlink_message.as_deref().map(text),
        "mavlink_rate" => return a.wire.mavlink_rate.map(float),
        "t_wait" => float(a.t_wait),
        "poses" => a.poses.to_string(),
        "target_acc_ppm" => float(a.target_acc_ppm),
        "target_gyr_ppm" => float(a.target_gyr_ppm),
        "min_poses" => a.min_poses.to_string(),
        "bell" => a.bell.to_string(),
        "warmup" => float(a.warmup),
        "auto_stop" => a.auto_stop.to_string(),
        "recover" => return choice(a.recover.to_possible_value()),
        "no_calibrate" => (!a.no_calibrate).to_string(),
        "sessions_dir" => return path(&a.sessions_dir),
        "acc_file" => return path(&a.acc_file),
        "gyr_file" => return path(&a.gyr_file),
        "mag_file" => return path(&a.mag_file),
        "overwrite" => a.overwrite.to_string(),
        "write_retry_timeout" => float(a.write_retry_timeout),
        "fallback_dir" => return path(&a.fallback_dir),
        "suffix" => text(&a.suffix),
        "plot" => return path(&a.plot),
        "ini" => return path(&a.ini),
        "ini_g_line" => a.ini_g_line.to_string(),
        "g_mag" => float(c.g_mag),
        "init_interval_duration" => float(c.init_interval_duration),
        "gyr_dt" => float(c.gyr_dt),
        "nominal_1g_norm" => return c.nominal_1g_norm.map(float),
        "min_num_intervals" => c.min_num_intervals.to_string(),
        "interval_n_samples" => return c.interval_n_samples.map(|v| v.to_string()),
        "win_n_samples" => return c.win_n_samples.map(|v| v.to_string()),
        "max_iter" => c.max_iter.to_string(),
        "acc_use_means" => c.acc_use_means.to_string(),
        "opt_gyr_b" => c.opt_gyr_b.to_string(),
        "use_gyr_g" => c.use_gyr_g.to_string(),
        "init_acc_bias" => return c.init_acc_bias.map(float),
        "init_gyr_scale" => return c.init_gyr_scale.map(float),
        "acc_bias_bound" => c.acc_bias_bound.to_string(),
        "legacy_spans" => c.legacy_spans.to_string(),
        "log_level" => text(&a.log_level),
        // Not reachable through KEYS (the tests render every key).
        _ => return None,
    })
}
