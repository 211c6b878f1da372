//! What the command line or the config file says about a serial link: [`PortSettings`] with
//! [`DataBits`], [`Parity`], [`StopBits`] and [`FlowControl`].
//!
//! Invariant: each setting parses with `FromStr` (case-insensitively, surrounding space ignored)
//! and prints back with `Display` in the same spelling (`8`, `none`, `1`, `none`); a value that
//! does not parse is a [`ParseSettingError`] listing the values that would.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// Baud rate when none is given.
pub const DEFAULT_BAUD: u32 = 115_200;

/// Everything needed to open a serial link.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortSettings {
    /// Device path. Prefer a stable name (`/dev/serial/by-id/...` or a udev symlink): a reopen
    /// after a replug opens this path again, and `/dev/ttyUSB0` may come back as `ttyUSB1`.
    pub path: PathBuf,
    /// Line rate in bit/s; ignored by pseudo-terminals.
    pub baud: u32,
    /// Bits per character.
    pub data_bits: DataBits,
    /// Parity bit.
    pub parity: Parity,
    /// Stop bits.
    pub stop_bits: StopBits,
    /// Flow control. Software flow control swallows the XON/XOFF bytes 0x11 and 0x13, so it
    /// corrupts binary formats; leave it off unless the device really needs it.
    pub flow_control: FlowControl,
}

impl PortSettings {
    /// `path` at 115200 baud, 8N1, no flow control.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            baud: DEFAULT_BAUD,
            data_bits: DataBits::default(),
            parity: Parity::default(),
            stop_bits: StopBits::default(),
            flow_control: FlowControl::default(),
        }
    }

    /// The character framing in the usual short form: `8N1`, `7E2`.
    pub fn framing(&self) -> String {
        let parity = match self.parity {
            Parity::None => 'N',
            Parity::Odd => 'O',
            Parity::Even => 'E',
        };
        format!("{}{}{}", self.data_bits, parity, self.stop_bits)
    }
}

/// `/dev/ttyUSB0 at 115200 baud 8N1`, with `, flow control hardware` when flow control is on.
impl fmt::Display for PortSettings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} at {} baud {}",
            self.path.display(),
            self.baud,
            self.framing()
        )?;
        if self.flow_control != FlowControl::None {
            write!(f, ", flow control {}", self.flow_control)?;
        }
        Ok(())
    }
}

/// A port setting that does not parse, with the values that would.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid {setting} `{value}`: expected {expected}")]
pub struct ParseSettingError {
    /// Which setting: "data bits", "parity", "stop bits", "flow control".
    pub setting: &'static str,
    /// The text as given.
    pub value: String,
    /// The accepted spellings.
    pub expected: &'static str,
}

/// Parses `s` case-insensitively against `table`, or says what would have parsed.
fn parse_setting<T: Copy>(
    s: &str,
    setting: &'static str,
    expected: &'static str,
    table: &[(&str, T)],
) -> Result<T, ParseSettingError> {
    let trimmed = s.trim();
    table
        .iter()
        .find(|(name, _)| name.eq_ignore_ascii_case(trimmed))
        .map(|&(_, value)| value)
        .ok_or_else(|| ParseSettingError {
            setting,
            value: s.to_owned(),
            expected,
        })
}

/// Bits per character: `5`, `6`, `7` or `8` (default 8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DataBits {
    /// 5 bits.
    Five,
    /// 6 bits.
    Six,
    /// 7 bits.
    Seven,
    /// 8 bits.
    #[default]
    Eight,
}

impl FromStr for DataBits {
    type Err = ParseSettingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_setting(
            s,
            "data bits",
            "5, 6, 7 or 8",
            &[
                ("5", Self::Five),
                ("6", Self::Six),
                ("7", Self::Seven),
                ("8", Self::Eight),
            ],
        )
    }
}

impl fmt::Display for DataBits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Five => "5",
            Self::Six => "6",
            Self::Seven => "7",
            Self::Eight => "8",
        })
    }
}

impl From<DataBits> for serialport::DataBits {
    fn from(value: DataBits) -> Self {
        match value {
            DataBits::Five => Self::Five,
            DataBits::Six => Self::Six,
            DataBits::Seven => Self::Seven,
            DataBits::Eight => Self::Eight,
        }
    }
}

/// Parity bit: `none`, `odd` or `even` (default none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Parity {
    /// No parity bit.
    #[default]
    None,
    /// Odd parity.
    Odd,
    /// Even parity.
    Even,
}

impl FromStr for Parity {
    type Err = ParseSettingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_setting(
            s,
            "parity",
            "none, odd or even",
            &[
                ("none", Self::None),
                ("odd", Self::Odd),
                ("even", Self::Even),
            ],
        )
    }
}

impl fmt::Display for Parity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::None => "none",
            Self::Odd => "odd",
            Self::Even => "even",
        })
    }
}

impl From<Parity> for serialport::Parity {
    fn from(value: Parity) -> Self {
        match value {
            Parity::None => Self::None,
            Parity::Odd => Self::Odd,
            Parity::Even => Self::Even,
        }
    }
}

/// Stop bits: `1` or `2` (default 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum StopBits {
    /// One stop bit.
    #[default]
    One,
    /// Two stop bits.
    Two,
}

impl FromStr for StopBits {
    type Err = ParseSettingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_setting(
            s,
            "stop bits",
            "1 or 2",
            &[("1", Self::One), ("2", Self::Two)],
        )
    }
}

impl fmt::Display for StopBits {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::One => "1",
            Self::Two => "2",
        })
    }
}

impl From<StopBits> for serialport::StopBits {
    fn from(value: StopBits) -> Self {
        match value {
            StopBits::One => Self::One,
            StopBits::Two => Self::Two,
        }
    }
}

/// Flow control: `none`, `software` (XON/XOFF) or `hardware` (RTS/CTS); default none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FlowControl {
    /// No flow control: what IMU modules expect.
    #[default]
    None,
    /// XON/XOFF in band; eats the bytes 0x11 and 0x13, so never for binary formats.
    Software,
    /// RTS/CTS lines.
    Hardware,
}

impl FromStr for FlowControl {
    type Err = ParseSettingError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_setting(
            s,
            "flow control",
            "none, software or hardware",
            &[
                ("none", Self::None),
                ("software", Self::Software),
                ("hardware", Self::Hardware),
            ],
        )
    }
}

impl fmt::Display for FlowControl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::None => "none",
            Self::Software => "software",
            Self::Hardware => "hardware",
        })
    }
}

impl From<FlowControl> for serialport::FlowControl {
    fn from(value: FlowControl) -> Self {
        match value {
            FlowControl::None => Self::None,
            FlowControl::Software => Self::Software,
            FlowControl::Hardware => Self::Hardware,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_115200_8n1_without_flow_control() {
        let s = PortSettings::new("/dev/ttyUSB0");
        assert_eq!(s.baud, 115_200);
        assert_eq!(s.data_bits, DataBits::Eight);
        assert_eq!(s.parity, Parity::None);
        assert_eq!(s.stop_bits, StopBits::One);
        assert_eq!(s.flow_control, FlowControl::None);
        assert_eq!(s.framing(), "8N1");
        assert_eq!(s.to_string(), "/dev/ttyUSB0 at 115200 baud 8N1");
    }

    #[test]
    fn display_names_framing_and_flow_control() {
        let s = PortSettings {
            baud: 921_600,
            data_bits: DataBits::Seven,
            parity: Parity::Even,
            stop_bits: StopBits::Two,
            flow_control: FlowControl::Hardware,
            ..PortSettings::new("/dev/ttyACM0")
        };
        assert_eq!(
            s.to_string(),
            "/dev/ttyACM0 at 921600 baud 7E2, flow control hardware"
        );
        let odd = PortSettings {
            parity: Parity::Odd,
            ..PortSettings::new("p")
        };
        assert_eq!(odd.framing(), "8O1");
    }

    #[test]
    fn every_setting_parses_and_round_trips() -> Result<(), ParseSettingError> {
        for (text, bits) in [
            ("5", DataBits::Five),
            ("6", DataBits::Six),
            ("7", DataBits::Seven),
            ("8", DataBits::Eight),
        ] {
            assert_eq!(text.parse::<DataBits>()?, bits);
            assert_eq!(bits.to_string(), text);
        }
        for (text, parity) in [
            ("none", Parity::None),
            ("odd", Parity::Odd),
            ("even", Parity::Even),
        ] {
            assert_eq!(text.parse::<Parity>()?, parity);
            assert_eq!(parity.to_string(), text);
        }
        for (text, stop) in [("1", StopBits::One), ("2", StopBits::Two)] {
            assert_eq!(text.parse::<StopBits>()?, stop);
            assert_eq!(stop.to_string(), text);
        }
        for (text, flow) in [
            ("none", FlowControl::None),
            ("software", FlowControl::Software),
            ("hardware", FlowControl::Hardware),
        ] {
            assert_eq!(text.parse::<FlowControl>()?, flow);
            assert_eq!(flow.to_string(), text);
        }
        Ok(())
    }

    #[test]
    fn parsing_ignores_case_and_surrounding_space() -> Result<(), ParseSettingError> {
        assert_eq!("EVEN".parse::<Parity>()?, Parity::Even);
        assert_eq!(" Hardware ".parse::<FlowControl>()?, FlowControl::Hardware);
        assert_eq!("8\n".parse::<DataBits>()?, DataBits::Eight);
        Ok(())
    }

    #[test]
    fn bad_settings_say_what_would_parse() {
        let cases: [(Result<(), ParseSettingError>, &str); 6] = [
            (
                "9".parse::<DataBits>().map(drop),
                "invalid data bits `9`: expected 5, 6, 7 or 8",
            ),
            (
                "4".parse::<DataBits>().map(drop),
                "invalid data bits `4`: expected 5, 6, 7 or 8",
            ),
            (
                "mark".parse::<Parity>().map(drop),
                "invalid parity `mark`: expected none, odd or even",
            ),
            (
                "1.5".parse::<StopBits>().map(drop),
                "invalid stop bits `1.5`: expected 1 or 2",
            ),
            (
                "rtscts".parse::<FlowControl>().map(drop),
                "invalid flow control `rtscts`: expected none, software or hardware",
            ),
            (
                "".parse::<Parity>().map(drop),
                "invalid parity ``: expected none, odd or even",
            ),
        ];
        for (result, message) in cases {
            match result {
                Err(e) => assert_eq!(e.to_string(), message),
                Ok(()) => panic!("expected `{message}`"),
            }
        }
    }
}
