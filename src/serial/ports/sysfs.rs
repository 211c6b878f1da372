//! Listing the serial ports of a Linux machine from sysfs and `/dev/serial/by-id/`, without
//! libudev.
//!
//! - every `/sys/class/tty/NAME` with a `device` link is a real device (virtual consoles and
//!   ptys have none), except 8250 placeholders whose `type` is 0 (`ttyS1`..`ttyS31` on most PCs,
//!   UARTs that were never found); `rfcomm*` (Bluetooth, no `device` link) counts too;
//! - the port is `/dev/NAME`, listed only if that node exists (a container may see the host's
//!   sysfs but not its devices);
//! - USB vendor and product ids, manufacturer, product and serial number come from the first
//!   directory with an `idVendor` attribute found walking up from the resolved `device` link
//!   (the USB device above the interface); otherwise the first `subsystem` on the way up says
//!   whether it is a PCI card, a SoC UART (`platform`, `amba`) or a legacy port (`pnp`);
//! - the stable name is the `/dev/serial/by-id/` symlink that points at `NAME`.
//!
//! Invariants: never fails and never panics on what it finds (what cannot be read is left out);
//! lists only ports whose `/dev` node exists; [`list_ports_in`] takes the roots as parameters,
//! so the tests run it against a fake tree.

use std::collections::HashMap;
use std::ffi::{OsStr, OsString};
use std::fs;
use std::path::{Path, PathBuf};

use super::info::{sort_ports, PortInfo, PortKind};

/// [`list_ports`](super::list_ports) on Linux, with the sysfs root (`/sys`), the device root (`/dev`) and the
/// by-id folder (`/dev/serial/by-id`) as parameters.
pub fn list_ports_in(sys_root: &Path, dev_root: &Path, by_id_dir: &Path) -> Vec<PortInfo> {
    let by_id = by_id_names(by_id_dir);
    let sys_root = fs::canonicalize(sys_root).unwrap_or_else(|_| sys_root.to_path_buf());
    let Ok(entries) = fs::read_dir(sys_root.join("class").join("tty")) else {
        return Vec::new();
    };
    let mut ports: Vec<PortInfo> = entries
        .flatten()
        .filter_map(|entry| {
            let name = entry.file_name();
            port_info(&entry.path(), &name, &sys_root, dev_root, &by_id)
        })
        .collect();
    sort_ports(&mut ports);
    ports
}

/// How far up from a tty's device to look for its USB device or bus.
const MAX_DEPTH: usize = 16;

fn port_info(
    tty_dir: &Path,
    name: &OsStr,
    sys_root: &Path,
    dev_root: &Path,
    by_id: &HashMap<OsString, PathBuf>,
) -> Option<PortInfo> {
    let rfcomm = name.to_string_lossy().starts_with("rfcomm");
    let device = fs::canonicalize(tty_dir.join("device")).ok();
    if device.is_none() && !rfcomm {
        return None;
    }
    // serial core's `type` is PORT_UNKNOWN (0) for a UART slot with no UART behind it.
    if read_attr(tty_dir, "type").as_deref() == Some("0") {
        return None;
    }
    let path = dev_root.join(name);
    if fs::metadata(&path).is_err() {
        return None;
    }
    let mut info = PortInfo::bare(path, PortKind::Other);
    info.by_id = by_id.get(name).cloned();
    if rfcomm {
        info.kind = PortKind::Bluetooth;
    } else if let Some(device) = device {
        classify(&device, sys_root, &mut info);
    }
    Some(info)
}

/// Fills kind and USB attributes from the device directory and its parents.
fn classify(device: &Path, sys_root: &Path, info: &mut PortInfo) {
    let mut kind = None;
    for dir in device.ancestors().take(MAX_DEPTH) {
        if dir == sys_root || !dir.starts_with(sys_root) {
            break;
        }
        if let Some(vid) = read_hex(dir, "idVendor") {
            info.kind = PortKind::Usb;
            info.vid = Some(vid);
            info.pid = read_hex(dir, "idProduct");
            info.manufacturer = read_attr(dir, "manufacturer");
            info.product = read_attr(dir, "product");
            info.serial_number = read_attr(dir, "serial");
            info.usb_path = dir.file_name().map(|n| n.to_string_lossy().into_owned());
            return;
        }
        if kind.is_none() {
            kind = match subsystem(dir).as_deref() {
                Some("usb") => Some(PortKind::Usb),
                Some("pci") => Some(PortKind::Pci),
                Some("platform" | "amba") => Some(PortKind::Platform),
                Some("pnp") => Some(PortKind::Pnp),
                // serial-base, usb-serial, tty and the like sit between the tty and its
                // hardware: keep climbing.
                _ => None,
            };
        }
    }
    info.kind = kind.unwrap_or(PortKind::Other);
}

/// The name of the subsystem a sysfs device directory belongs to.
fn subsystem(dir: &Path) -> Option<String> {
    let target = fs::read_link(dir.join("subsystem")).ok()?;
    Some(target.file_name()?.to_string_lossy().into_owned())
}

/// A sysfs attribute, trimmed; `None` when missing or empty.
fn read_attr(dir: &Path, name: &str) -> Option<String> {
    let bytes = fs::read(dir.join(name)).ok()?;
    let text = String::from_utf8_lossy(&bytes).trim().to_owned();
    (!text.is_empty()).then_some(text)
}

/// A hexadecimal sysfs attribute such as `idVendor` (`10c4`).
fn read_hex(dir: &Path, name: &str) -> Option<u16> {
    u16::from_str_radix(&read_attr(dir, name)?, 16).ok()
}

/// tty name -> by-id symlink, read from the links themselves (the first name in sorted order
/// when several point at one tty).
fn by_id_names(by_id_dir: &Path) -> HashMap<OsString, PathBuf> {
    let mut links: Vec<PathBuf> = match fs::read_dir(by_id_dir) {
        Ok(entries) => entries.flatten().map(|e| e.path()).collect(),
        Err(_) => return HashMap::new(),
    };
    links.sort();
    let mut names = HashMap::new();
    for link in links {
        let Ok(target) = fs::read_link(&link) else {
            continue;
        };
        if let Some(tty) = target.file_name() {
            names.entry(tty.to_os_string()).or_insert(link);
        }
    }
    names
}

#[cfg(all(test, unix))]
mod tests {
    use super::super::fake_tree::{fake_machine, CP2102_BY_ID};
    use super::super::info::DeviceIdentity;
    use super::*;
    use std::io;

    #[test]
    fn identities_tell_devices_apart_at_the_same_path() -> io::Result<()> {
        let root = fake_machine()?;
        let ports = list_ports_in(&root.sys(), &root.dev(), &root.by_id());
        // The fake tree's device nodes are plain names; match them as the ports list them.
        let id = |name: &str| {
            ports
                .iter()
                .find(|p| p.path == root.dev().join(name))
                .map(|p| DeviceIdentity {
                    vid: p.vid,
                    pid: p.pid,
                    serial_number: p.serial_number.clone(),
                })
                .expect("listed")
        };
        let cp2102 = id("ttyUSB0");
        let ftdi = id("ttyUSB2");
        assert_eq!(cp2102.serial_number.as_deref(), Some("0001"));
        assert!(cp2102.same_as(&cp2102));
        assert!(!cp2102.same_as(&ftdi), "another adapter model");
        let other_unit = DeviceIdentity {
            serial_number: Some("0002".into()),
            ..cp2102.clone()
        };
        assert!(
            !cp2102.same_as(&other_unit),
            "same model, another serial number"
        );
        let no_serial = DeviceIdentity {
            serial_number: None,
            ..cp2102.clone()
        };
        assert!(cp2102.same_as(&no_serial), "nothing contradicts it");
        assert_eq!(cp2102.to_string(), "USB 10c4:ea60 serial 0001");
        Ok(())
    }

    #[test]
    fn fake_sysfs_lists_real_ports_with_usb_details_and_by_id_names() -> io::Result<()> {
        let root = fake_machine()?;
        let ports = list_ports_in(&root.sys(), &root.dev(), &root.by_id());
        let dev = root.dev();
        let usb = |name: &str, vid: u16, pid: u16, usb_path: &str| PortInfo {
            vid: Some(vid),
            pid: Some(pid),
            usb_path: Some(usb_path.to_owned()),
            ..PortInfo::bare(dev.join(name), PortKind::Usb)
        };
        let expected =
            vec![
                PortInfo::bare(dev.join("rfcomm0"), PortKind::Bluetooth),
                PortInfo {
                    by_id: Some(
                        root.by_id()
                            .join("usb-Arduino__www.arduino.cc__Arduino_Uno-if00"),
                    ),
                    manufacturer: Some("Arduino (www.arduino.cc)".to_owned()),
                    product: Some("Arduino Uno".to_owned()),
                    ..usb("ttyACM0", 0x2341, 0x0043, "1-3")
                },
                PortInfo::bare(dev.join("ttyAMA0"), PortKind::Platform),
                PortInfo::bare(dev.join("ttyS0"), PortKind::Pnp),
                PortInfo::bare(dev.join("ttyS4"), PortKind::Pci),
                PortInfo {
                    by_id: Some(root.by_id().join(
                        "usb-Silicon_Labs_CP2102_USB_to_UART_Bridge_Controller_0001-if00-port0",
                    )),
                    manufacturer: Some("Silicon Labs".to_owned()),
                    product: Some("CP2102 USB to UART Bridge Controller".to_owned()),
                    serial_number: Some("0001".to_owned()),
                    ..usb("ttyUSB0", 0x10c4, 0xea60, "1-2")
                },
                usb("ttyUSB2", 0x0403, 0x6001, "1-6"),
                usb("ttyUSB10", 0x0403, 0x6001, "1-5"),
            ];
        assert_eq!(ports, expected);
        Ok(())
    }

    #[test]
    fn display_shows_ids_strings_and_the_stable_name() -> io::Result<()> {
        let root = fake_machine()?;
        let ports = list_ports_in(&root.sys(), &root.dev(), &root.by_id());
        let dev = root.dev().display().to_string();
        let by_id = root.by_id().display().to_string();
        let text: Vec<String> = ports.iter().map(ToString::to_string).collect();
        assert_eq!(
            text,
            [
                format!("{dev}/rfcomm0  bluetooth"),
                format!(
                    "{dev}/ttyACM0  usb 2341:0043  Arduino (www.arduino.cc)  Arduino Uno\n    \
                     by-id: {by_id}/usb-Arduino__www.arduino.cc__Arduino_Uno-if00"
                ),
                format!("{dev}/ttyAMA0  platform"),
                format!("{dev}/ttyS0  pnp"),
                format!("{dev}/ttyS4  pci"),
                format!(
                    "{dev}/ttyUSB0  usb 10c4:ea60  Silicon Labs  CP2102 USB to UART Bridge \
                     Controller  serial 0001\n    by-id: {by_id}/{CP2102_BY_ID}"
                ),
                format!("{dev}/ttyUSB2  usb 0403:6001"),
                format!("{dev}/ttyUSB10  usb 0403:6001"),
            ]
        );
        let cp2102 = &ports[5];
        assert_eq!(
            cp2102.stable_path(),
            cp2102.by_id.as_deref().unwrap_or(Path::new(""))
        );
        assert_eq!(ports[6].stable_path(), ports[6].path);
        Ok(())
    }

    #[test]
    fn missing_roots_give_an_empty_list() -> io::Result<()> {
        let dir = tempfile::tempdir()?;
        let nowhere = dir.path().join("nowhere");
        assert!(list_ports_in(&nowhere, &nowhere, &nowhere).is_empty());
        // A tree without a by-id folder still lists the ports.
        let root = fake_machine()?;
        let ports = list_ports_in(&root.sys(), &root.dev(), &nowhere);
        assert_eq!(ports.len(), 8);
        assert!(ports.iter().all(|p| p.by_id.is_none()));
        Ok(())
    }
}
