//! The wire options (`--format`, `--columns`, `--time-unit`) as the recorder's decoder and
//! clock (`record`, `demo`), or as the encoding the simulator streams (`demo`'s simulated IMU,
//! `simulate --port/--pty`).

use anyhow::{Context, Result};

use imu_dumper::recorder::timebase::Stamper;
use imu_dumper::sim::autopilot::AutopilotConfig;
use imu_dumper::sim::stream::StreamFormat;
use imu_dumper::wire::mavlink::{ImuMessage, MavlinkConfig};
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use imu_dumper::wire::witmotion::WitmotionConfig;
use imu_dumper::wire::{AutoConfig, WireFormat};

use super::args::{FormatArg, SendFormatArg, SimWireArgs, WireArgs};

/// The text options as a column layout.
fn text_config(columns: &str, time_unit: &str) -> Result<TextConfig> {
    let unit: TimeUnit = time_unit
        .parse()
        .map_err(|e| anyhow::anyhow!("--time-unit: {e}"))?;
    TextConfig::parse(columns, unit).context("--columns")
}

/// The decoder of the wire format and the clock that stamps its samples: the device's clock when
/// the text columns carry a time, else the host's (`auto`: the chosen format's, once chosen).
pub fn wire_format(w: &WireArgs) -> Result<(WireFormat, Stamper)> {
    let mavlink = mavlink_config(w).map_err(anyhow::Error::msg)?;
    let format = match w.format {
        FormatArg::Witmotion => WireFormat::Witmotion(WitmotionConfig::default()),
        FormatArg::Text => WireFormat::Text(text_config(&w.columns, &w.time_unit)?),
        FormatArg::Mavlink => WireFormat::Mavlink(mavlink),
        FormatArg::Auto => WireFormat::Auto(AutoConfig {
            mavlink,
            ..AutoConfig::new(text_config(&w.columns, &w.time_unit)?)
        }),
    };
    let stamper = Stamper::for_format(&format);
    Ok((format, stamper))
}

/// The MAVLink options checked (`--mavlink-message` a message name, `--mavlink-rate` > 0), as
/// the decoder's; the error names the setting and what it expected.
pub fn mavlink_config(w: &WireArgs) -> Result<MavlinkConfig, String> {
    let message = w
        .mavlink_message
        .as_deref()
        .map(str::parse::<ImuMessage>)
        .transpose()
        .map_err(|e| format!("wire.mavlink_message (--mavlink-message): {e}"))?;
    if let Some(r) = w.mavlink_rate.filter(|r| !(r.is_finite() && *r > 0.0)) {
        return Err(format!(
            "wire.mavlink_rate (--mavlink-rate) must be a rate > 0 Hz, got {r}"
        ));
    }
    if w.mavlink_rate.is_some() && matches!(w.format, FormatArg::Text | FormatArg::Witmotion) {
        return Err(
            "wire.mavlink_rate (--mavlink-rate) asks a MAVLink autopilot for its IMU message: \
             it needs --format mavlink or auto"
                .to_owned(),
        );
    }
    Ok(MavlinkConfig {
        imu_index: w.imu_index,
        message,
    })
}

/// The simulator's encoding of its wire options.
pub fn stream_format(w: &SimWireArgs) -> Result<StreamFormat> {
    Ok(match w.format {
        SendFormatArg::Text => StreamFormat::Text(text_config(&w.columns, &w.time_unit)?),
        SendFormatArg::Witmotion => StreamFormat::Witmotion,
        SendFormatArg::Mavlink => StreamFormat::Mavlink(AutopilotConfig::raw_counts()),
    })
}
