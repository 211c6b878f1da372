//! [`WireFormat`], the choice of wire format with its options, and [`decoder`], the factory that
//! turns it into a boxed [`Decoder`]: the one place that knows every format, so adding one means
//! a file beside `text`, `witmotion` and `mavlink` and a variant here.

use super::auto::{AutoConfig, AutoDecoder};
use super::decode::{Decoder, Detected};
use super::mavlink::{MavlinkConfig, MavlinkDecoder};
use super::text::{TextConfig, TextDecoder};
use super::witmotion::{WitmotionConfig, WitmotionDecoder};

/// Which wire format to decode, with its options.
#[derive(Debug, Clone, PartialEq)]
pub enum WireFormat {
    /// ASCII lines of numbers.
    Text(TextConfig),
    /// WitMotion / HiWonder binary frames.
    Witmotion(WitmotionConfig),
    /// MAVLink frames of a flight controller, and their IMU messages.
    Mavlink(MavlinkConfig),
    /// Any of them, recognised from the first bytes ([`AutoDecoder`]).
    Auto(AutoConfig),
}

impl WireFormat {
    /// The format decoded once `detected` was recognised: for [`WireFormat::Auto`] the chosen
    /// format with its options, for MAVLink the IMU message chosen, for a fixed format itself.
    pub fn resolve(&self, detected: Detected) -> WireFormat {
        let message = |c: &MavlinkConfig, m: Option<_>| MavlinkConfig {
            message: m.or(c.message),
            ..*c
        };
        match (self, detected) {
            (WireFormat::Auto(c), Detected::TextLines { .. }) => WireFormat::Text(c.text.clone()),
            (WireFormat::Auto(c), Detected::Witmotion) => {
                WireFormat::Witmotion(c.witmotion.clone())
            }
            (WireFormat::Auto(c), Detected::Mavlink(m)) => {
                WireFormat::Mavlink(message(&c.mavlink, m))
            }
            (WireFormat::Mavlink(c), Detected::Mavlink(m)) => WireFormat::Mavlink(message(c, m)),
            (fixed, _) => fixed.clone(),
        }
    }
}

/// A fresh decoder for `format`.
pub fn decoder(format: &WireFormat) -> Box<dyn Decoder> {
    match format {
        WireFormat::Text(config) => Box::new(TextDecoder::new(config.clone())),
        WireFormat::Witmotion(config) => Box::new(WitmotionDecoder::new(config.clone())),
        WireFormat::Mavlink(config) => Box::new(MavlinkDecoder::new(*config)),
        WireFormat::Auto(config) => Box::new(AutoDecoder::new(config.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::{TimeUnit, WireConfigError};

    #[test]
    fn factory_builds_each_format() -> Result<(), WireConfigError> {
        let text = decoder(&WireFormat::Text(TextConfig::parse(
            "ax,ay,az,gx,gy,gz",
            TimeUnit::S,
        )?));
        assert_eq!(text.name(), "text");
        assert_eq!(text.nominal_scales(), None);
        let wit = decoder(&WireFormat::Witmotion(WitmotionConfig::default()));
        assert_eq!(wit.name(), "witmotion");
        assert!(wit.nominal_scales().is_some());
        let auto = decoder(&WireFormat::Auto(AutoConfig::new(TextConfig::parse(
            "ax,ay,az,gx,gy,gz",
            TimeUnit::S,
        )?)));
        assert_eq!((auto.name(), auto.detected()), ("auto", None));
        Ok(())
    }

    #[test]
    fn auto_resolves_to_the_chosen_format_with_its_options() -> Result<(), WireConfigError> {
        let text = TextConfig::parse("t,ax,ay,az,gx,gy,gz", TimeUnit::Ms)?;
        let auto = WireFormat::Auto(AutoConfig::new(text.clone()));
        assert_eq!(
            auto.resolve(Detected::TextLines { fields: 9 }),
            WireFormat::Text(text.clone())
        );
        assert_eq!(
            auto.resolve(Detected::Witmotion),
            WireFormat::Witmotion(WitmotionConfig::default())
        );
        let raw = MavlinkConfig {
            imu_index: 1,
            message: Some(super::super::mavlink::ImuMessage::Raw),
        };
        assert_eq!(
            WireFormat::Auto(AutoConfig {
                mavlink: MavlinkConfig {
                    message: None,
                    ..raw
                },
                ..AutoConfig::new(text.clone())
            })
            .resolve(Detected::Mavlink(raw.message)),
            WireFormat::Mavlink(raw)
        );
        let fixed = WireFormat::Text(text);
        assert_eq!(fixed.resolve(Detected::Witmotion), fixed);
        Ok(())
    }

    #[test]
    fn boxed_decoder_decodes_through_the_trait() -> Result<(), WireConfigError> {
        let mut d = decoder(&WireFormat::Text(TextConfig::parse(
            "ax,ay,az,gx,gy,gz",
            TimeUnit::S,
        )?));
        let mut out = Vec::new();
        d.feed(b"1,2,3,4,5,6\n", &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(d.stats().samples, 1);
        assert_eq!(d.stats().bytes, 12);
        Ok(())
    }

    #[test]
    fn decoders_are_send() {
        fn is_send<T: Send>() {}
        is_send::<Box<dyn Decoder>>();
        is_send::<TextDecoder>();
        is_send::<WitmotionDecoder>();
        is_send::<AutoDecoder>();
        is_send::<MavlinkDecoder>();
    }
}
