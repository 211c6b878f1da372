//! The wire options (`--format`, `--columns`, `--time-unit`) as the recorder's decoder and
//! clock (`record`, `demo`), or as the encoding the simulator streams (`demo`'s simulated IMU,
//! `simulate --port/--pty`).

use anyhow::{Context, Result};

use imu_dumper::recorder::timebase::Stamper;
use imu_dumper::sim::stream::StreamFormat;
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
    let format = match w.format {
        FormatArg::Witmotion => WireFormat::Witmotion(WitmotionConfig::default()),
        FormatArg::Text => WireFormat::Text(text_config(&w.columns, &w.time_unit)?),
        FormatArg::Auto => WireFormat::Auto(AutoConfig {
            text: text_config(&w.columns, &w.time_unit)?,
            witmotion: WitmotionConfig::default(),
        }),
    };
    let stamper = Stamper::for_format(&format);
    Ok((format, stamper))
}

/// The simulator's encoding of its wire options.
pub fn stream_format(w: &SimWireArgs) -> Result<StreamFormat> {
    Ok(match w.format {
        SendFormatArg::Text => StreamFormat::Text(text_config(&w.columns, &w.time_unit)?),
        SendFormatArg::Witmotion => StreamFormat::Witmotion,
    })
}
