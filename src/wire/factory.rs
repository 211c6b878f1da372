//! [`WireFormat`], the choice of wire format with its options, and [`decoder`], the factory that
//! turns it into a boxed [`Decoder`]: the one place that knows every format, so adding one means
//! a file beside `text` and `witmotion` and a variant here.

use super::decode::Decoder;
use super::text::{TextConfig, TextDecoder};
use super::witmotion::{WitmotionConfig, WitmotionDecoder};

/// Which wire format to decode, with its options.
#[derive(Debug, Clone, PartialEq)]
pub enum WireFormat {
    /// ASCII lines of numbers.
    Text(TextConfig),
    /// WitMotion / HiWonder binary frames.
    Witmotion(WitmotionConfig),
}

/// A fresh decoder for `format`.
pub fn decoder(format: &WireFormat) -> Box<dyn Decoder> {
    match format {
        WireFormat::Text(config) => Box::new(TextDecoder::new(config.clone())),
        WireFormat::Witmotion(config) => Box::new(WitmotionDecoder::new(config.clone())),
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
    }
}
