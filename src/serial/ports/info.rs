//! What is known about a serial port, and what tells one USB serial device from another.
//!
//! A [`PortInfo`] is filled by whichever source lists the ports (sysfs on Linux, `serialport`
//! elsewhere); a [`DeviceIdentity`] is the part of it that survives a replug (vendor and product
//! ids, serial number), so the reader can tell whether the device that came back at a path is
//! the one it was recording.
//!
//! Invariant: every list of ports is sorted by [`sort_ports`] (`ttyUSB2` before `ttyUSB10`),
//! whatever its source.

use std::fmt;
use std::fs;
use std::path::{Path, PathBuf};

/// What kind of hardware is behind a port.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PortKind {
    /// A USB adapter or a USB CDC-ACM device (`ttyUSB*`, `ttyACM*`).
    Usb,
    /// A PCI or PCIe serial card.
    Pci,
    /// A UART of the system on chip (`ttyAMA*`, `ttyS*` on a Raspberry Pi, `ttyTHS*`).
    Platform,
    /// A legacy PC port (`ttyS0` on a motherboard header).
    Pnp,
    /// A Bluetooth serial link (`rfcomm*`).
    Bluetooth,
    /// Anything else.
    Other,
}

impl fmt::Display for PortKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Usb => "usb",
            Self::Pci => "pci",
            Self::Platform => "platform",
            Self::Pnp => "pnp",
            Self::Bluetooth => "bluetooth",
            Self::Other => "other",
        })
    }
}

/// One serial port and what is known about it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortInfo {
    /// Device node, e.g. `/dev/ttyUSB0`.
    pub path: PathBuf,
    /// The `/dev/serial/by-id/` name pointing at it (USB only): stable across replugs and
    /// renumbering, so the one to record with.
    pub by_id: Option<PathBuf>,
    /// Hardware kind.
    pub kind: PortKind,
    /// USB vendor id.
    pub vid: Option<u16>,
    /// USB product id.
    pub pid: Option<u16>,
    /// USB manufacturer string.
    pub manufacturer: Option<String>,
    /// USB product string.
    pub product: Option<String>,
    /// USB serial number string (not every adapter has one).
    pub serial_number: Option<String>,
    /// The USB device's name in sysfs, its port path (`1-1.2`: bus 1, hub port 1, port 2), which
    /// udev matches as `KERNELS==`; Linux only.
    pub usb_path: Option<String>,
}

impl PortInfo {
    /// A port with nothing known but its path.
    pub(super) fn bare(path: PathBuf, kind: PortKind) -> Self {
        Self {
            path,
            by_id: None,
            kind,
            vid: None,
            pid: None,
            manufacturer: None,
            product: None,
            serial_number: None,
            usb_path: None,
        }
    }

    /// The path to record with: the by-id name when there is one, else the device node.
    pub fn stable_path(&self) -> &Path {
        self.by_id.as_deref().unwrap_or(&self.path)
    }
}

/// One line `path  kind vid:pid  manufacturer  product  serial S`, then the by-id name
/// indented on a second line when there is one:
///
/// ```text
/// /dev/ttyUSB0  usb 10c4:ea60  Silicon Labs  CP2102 USB to UART Bridge Controller  serial 0001
///     by-id: /dev/serial/by-id/usb-Silicon_Labs_CP2102_USB_to_UART_Bridge_Controller_0001-if00-port0
/// ```
impl fmt::Display for PortInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}  {}", self.path.display(), self.kind)?;
        if let (Some(vid), Some(pid)) = (self.vid, self.pid) {
            write!(f, " {vid:04x}:{pid:04x}")?;
        }
        for text in [&self.manufacturer, &self.product].into_iter().flatten() {
            write!(f, "  {text}")?;
        }
        if let Some(serial) = &self.serial_number {
            write!(f, "  serial {serial}")?;
        }
        if let Some(by_id) = &self.by_id {
            write!(f, "\n    by-id: {}", by_id.display())?;
        }
        Ok(())
    }
}

/// What tells one USB serial device from another behind the same path: vendor and product ids
/// and, when the adapter has one, its serial number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceIdentity {
    pub vid: Option<u16>,
    pub pid: Option<u16>,
    pub serial_number: Option<String>,
}

impl DeviceIdentity {
    /// Whether `other` may be this device: everything both know agrees. A path whose device
    /// reports nothing (a pty, a built-in UART) is never taken for another device.
    pub fn same_as(&self, other: &DeviceIdentity) -> bool {
        let agree = |a: &Option<u16>, b: &Option<u16>| a.is_none() || b.is_none() || a == b;
        let serial = match (&self.serial_number, &other.serial_number) {
            (Some(a), Some(b)) => a == b,
            _ => true,
        };
        agree(&self.vid, &other.vid) && agree(&self.pid, &other.pid) && serial
    }
}

impl std::fmt::Display for DeviceIdentity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.vid, self.pid) {
            (Some(v), Some(p)) => write!(f, "USB {v:04x}:{p:04x}")?,
            _ => write!(f, "USB ?:?")?,
        }
        if let Some(sn) = &self.serial_number {
            write!(f, " serial {sn}")?;
        }
        Ok(())
    }
}

/// The identity of the device at `path` (a device node or a symlink to one, such as a by-id
/// name or a udev alias) among `ports`; `None` when the path is not a listed USB port.
pub fn identity_of(ports: &[PortInfo], path: &Path) -> Option<DeviceIdentity> {
    let canon = fs::canonicalize(path).ok()?;
    let p = ports
        .iter()
        .find(|p| fs::canonicalize(&p.path).map_or(p.path == canon, |c| c == canon))?;
    (p.kind == PortKind::Usb).then(|| DeviceIdentity {
        vid: p.vid,
        pid: p.pid,
        serial_number: p.serial_number.clone(),
    })
}

/// Sorts by file name prefix, then the number at its end, then the whole path.
pub(super) fn sort_ports(ports: &mut [PortInfo]) {
    ports.sort_by_cached_key(|p| {
        let name = p
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = name
            .trim_end_matches(|c: char| c.is_ascii_digit())
            .to_owned();
        let number: u64 = name[prefix.len()..].parse().unwrap_or(0);
        (prefix, number, p.path.clone())
    });
}
