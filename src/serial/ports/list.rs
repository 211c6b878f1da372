//! [`list_ports`]: the serial ports of this machine, from sysfs on Linux (`sysfs`) and from
//! `serialport::available_ports()` elsewhere (macOS, Windows).
//!
//! `serialport::available_ports()` is not used on Linux: built without libudev it reads the same
//! sysfs, panics when `/sys/class/tty` is missing, and lists the 8250 placeholders.

#[cfg(target_os = "linux")]
use std::path::Path;
use std::path::PathBuf;

#[cfg(not(target_os = "linux"))]
use super::info::sort_ports;
use super::info::{PortInfo, PortKind};
#[cfg(target_os = "linux")]
use super::sysfs::list_ports_in;

/// The serial ports of this machine, sorted by path (`ttyUSB2` before `ttyUSB10`). Never fails:
/// what cannot be read is left out.
pub fn list_ports() -> Vec<PortInfo> {
    #[cfg(target_os = "linux")]
    {
        list_ports_in(
            Path::new("/sys"),
            Path::new("/dev"),
            Path::new("/dev/serial/by-id"),
        )
    }
    #[cfg(not(target_os = "linux"))]
    {
        let mut ports: Vec<PortInfo> = serialport::available_ports()
            .unwrap_or_default()
            .into_iter()
            .map(from_serialport)
            .collect();
        sort_ports(&mut ports);
        ports
    }
}

/// A port as `serialport` describes it (the source outside Linux).
#[cfg_attr(target_os = "linux", allow(dead_code))]
fn from_serialport(port: serialport::SerialPortInfo) -> PortInfo {
    let path = PathBuf::from(port.port_name);
    match port.port_type {
        serialport::SerialPortType::UsbPort(usb) => PortInfo {
            vid: Some(usb.vid),
            pid: Some(usb.pid),
            manufacturer: usb.manufacturer,
            product: usb.product,
            serial_number: usb.serial_number,
            ..PortInfo::bare(path, PortKind::Usb)
        },
        serialport::SerialPortType::PciPort => PortInfo::bare(path, PortKind::Pci),
        serialport::SerialPortType::BluetoothPort => PortInfo::bare(path, PortKind::Bluetooth),
        serialport::SerialPortType::Unknown => PortInfo::bare(path, PortKind::Other),
    }
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::fs;

    #[test]
    fn the_real_machine_lists_without_panicking() {
        // Whatever this machine has (often nothing): it returns, and lists only existing nodes.
        for port in list_ports() {
            assert!(fs::metadata(&port.path).is_ok(), "{port}");
        }
    }

    #[test]
    fn serialport_descriptions_convert() {
        let usb = from_serialport(serialport::SerialPortInfo {
            port_name: "/dev/cu.usbserial-0001".to_owned(),
            port_type: serialport::SerialPortType::UsbPort(serialport::UsbPortInfo {
                vid: 0x10c4,
                pid: 0xea60,
                serial_number: Some("0001".to_owned()),
                manufacturer: Some("Silicon Labs".to_owned()),
                product: None,
            }),
        });
        assert_eq!(usb.kind, PortKind::Usb);
        assert_eq!((usb.vid, usb.pid), (Some(0x10c4), Some(0xea60)));
        assert_eq!(usb.serial_number.as_deref(), Some("0001"));
        let bt = from_serialport(serialport::SerialPortInfo {
            port_name: "COM7".to_owned(),
            port_type: serialport::SerialPortType::BluetoothPort,
        });
        assert_eq!(bt.kind, PortKind::Bluetooth);
        assert_eq!(bt.to_string(), "COM7  bluetooth");
    }
}
