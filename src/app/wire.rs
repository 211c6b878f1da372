//! The wire options (`--format`, `--columns`, `--time-unit`) as the recorder's decoder and
//! clock, or as the encoding the simulator streams: `record`, `demo` and `simulate --port/--pty`
//! read them alike.

use anyhow::{Context, Result};

use imu_dumper::recorder::timebase::{
    Clock, DeviceClock, DeviceClockConfig, HostClock, HostClockConfig, Stamper,
};
use imu_dumper::sim::stream::StreamFormat;
use imu_dumper::wire::text::{TextConfig, TimeUnit};
use imu_dumper::wire::witmotion::WitmotionConfig;
use imu_dumper::wire::WireFormat;

use super::args::{FormatArg, WireArgs};

/// The decoder of the wire format and the clock that stamps its samples: the device's clock when
/// the text columns carry a time, else the host's.
pub fn wire_format(w: &WireArgs) -> Result<(WireFormat, Stamper)> {
    match w.format {
        FormatArg::Witmotion => Ok((
            WireFormat::Witmotion(WitmotionConfig::default()),
            Stamper::new(Clock::Host(HostClock::new(HostClockConfig::default()))),
        )),
        FormatArg::Text => {
            let unit: TimeUnit = w
                .time_unit
                .parse()
                .map_err(|e| anyhow::anyhow!("--time-unit: {e}"))?;
            let cfg = TextConfig::parse(&w.columns, unit).context("--columns")?;
            let clock = if cfg.has_time() {
                Clock::Device(DeviceClock::new(DeviceClockConfig::for_unit(unit)))
            } else {
                Clock::Host(HostClock::new(HostClockConfig::default()))
            };
            Ok((WireFormat::Text(cfg), Stamper::new(clock)))
        }
    }
}

/// The simulator's encoding of the same wire options.
pub fn stream_format(w: &WireArgs) -> Result<StreamFormat> {
    Ok(match wire_format(w)?.0 {
        WireFormat::Text(c) => StreamFormat::Text(c),
        WireFormat::Witmotion(_) => StreamFormat::Witmotion,
    })
}
