//! A fake Linux `/sys` and `/dev` for tests: the layout the kernel gives USB adapters, CDC-ACM
//! boards, 8250, PL011 and PCI UARTs, Bluetooth and virtual consoles, built in a temporary
//! folder. Used by the unit tests of `sysfs` and `udev`, and included by path from
//! `tests/udev_rule.rs`, so the command line is tested on the same machine.
#![allow(dead_code)]

use std::fs;
use std::io;
use std::os::unix::fs::symlink;
use std::path::{Path, PathBuf};

/// Builds a fake `/sys` and `/dev` the way Linux lays them out: class entries and `device`,
/// `subsystem` links as relative symlinks into `devices/`.
pub struct FakeRoot {
    pub dir: tempfile::TempDir,
}

impl FakeRoot {
    pub fn new() -> io::Result<Self> {
        let dir = tempfile::tempdir()?;
        for d in ["sys/class/tty", "sys/bus", "dev/serial/by-id"] {
            fs::create_dir_all(dir.path().join(d))?;
        }
        Ok(Self { dir })
    }
    pub fn sys(&self) -> PathBuf {
        self.dir.path().join("sys")
    }
    pub fn dev(&self) -> PathBuf {
        self.dir.path().join("dev")
    }
    pub fn by_id(&self) -> PathBuf {
        self.dir.path().join("dev/serial/by-id")
    }
    /// A device directory under `sys/devices` with a subsystem link and attributes.
    pub fn device(&self, rel: &str, subsystem: &str, attrs: &[(&str, &str)]) -> io::Result<()> {
        let dir = self.sys().join("devices").join(rel);
        fs::create_dir_all(&dir)?;
        let depth = Path::new("devices").join(rel).components().count();
        let up = "../".repeat(depth);
        symlink(format!("{up}bus/{subsystem}"), dir.join("subsystem"))?;
        for (name, value) in attrs {
            fs::write(dir.join(name), format!("{value}\n"))?;
        }
        Ok(())
    }
    /// A tty class device at `devices/<parent>/tty/<name>` whose `device` link points at
    /// `devices/<parent>` (`None`: a virtual tty without one), plus its `/dev` node.
    pub fn tty(
        &self,
        name: &str,
        parent: Option<&str>,
        attrs: &[(&str, &str)],
        dev_node: bool,
    ) -> io::Result<()> {
        let rel = match parent {
            Some(p) => format!("{p}/tty/{name}"),
            None => format!("virtual/tty/{name}"),
        };
        let dir = self.sys().join("devices").join(&rel);
        fs::create_dir_all(&dir)?;
        if parent.is_some() {
            symlink("../..", dir.join("device"))?;
        }
        for (attr, value) in attrs {
            fs::write(dir.join(attr), format!("{value}\n"))?;
        }
        symlink(
            format!("../../devices/{rel}"),
            self.sys().join("class/tty").join(name),
        )?;
        if dev_node {
            fs::write(self.dev().join(name), b"")?;
        }
        Ok(())
    }
    pub fn by_id_link(&self, link: &str, tty: &str) -> io::Result<()> {
        symlink(format!("../../{tty}"), self.by_id().join(link))
    }
}

pub const CP2102_BY_ID: &str =
    "usb-Silicon_Labs_CP2102_USB_to_UART_Bridge_Controller_0001-if00-port0";

/// A machine with a CP2102 (ttyUSB0, by-id), an Arduino (ttyACM0, no serial number), a
/// real and a placeholder 8250 port, a Raspberry Pi UART, a PCI card, Bluetooth, a virtual
/// console and a USB port whose `/dev` node is missing.
pub fn fake_machine() -> io::Result<FakeRoot> {
    let root = FakeRoot::new()?;
    let usb_bus = "pci0000:00/0000:00:14.0/usb1";
    root.device("pci0000:00/0000:00:14.0", "pci", &[])?;
    root.device(
        usb_bus,
        "usb",
        &[("idVendor", "1d6b"), ("idProduct", "0002")],
    )?;
    // CP2102: device 1-2, interface 1-2:1.0, usb-serial port ttyUSB0.
    root.device(
        &format!("{usb_bus}/1-2"),
        "usb",
        &[
            ("idVendor", "10c4"),
            ("idProduct", "ea60"),
            ("manufacturer", "Silicon Labs"),
            ("product", "CP2102 USB to UART Bridge Controller"),
            ("serial", "0001"),
        ],
    )?;
    root.device(
        &format!("{usb_bus}/1-2/1-2:1.0"),
        "usb",
        &[("bInterfaceNumber", "00")],
    )?;
    root.device(&format!("{usb_bus}/1-2/1-2:1.0/ttyUSB0"), "usb-serial", &[])?;
    root.tty(
        "ttyUSB0",
        Some(&format!("{usb_bus}/1-2/1-2:1.0/ttyUSB0")),
        &[],
        true,
    )?;
    // Arduino Uno (CDC-ACM): the tty's device is the interface.
    root.device(
        &format!("{usb_bus}/1-3"),
        "usb",
        &[
            ("idVendor", "2341"),
            ("idProduct", "0043"),
            ("manufacturer", "Arduino (www.arduino.cc)"),
            ("product", "Arduino Uno"),
        ],
    )?;
    root.device(&format!("{usb_bus}/1-3/1-3:1.0"), "usb", &[])?;
    root.tty(
        "ttyACM0",
        Some(&format!("{usb_bus}/1-3/1-3:1.0")),
        &[],
        true,
    )?;
    // A second CH340 whose /dev node is not there.
    root.device(
        &format!("{usb_bus}/1-4"),
        "usb",
        &[("idVendor", "1a86"), ("idProduct", "7523")],
    )?;
    root.device(&format!("{usb_bus}/1-4/1-4:1.0"), "usb", &[])?;
    root.device(&format!("{usb_bus}/1-4/1-4:1.0/ttyUSB1"), "usb-serial", &[])?;
    root.tty(
        "ttyUSB1",
        Some(&format!("{usb_bus}/1-4/1-4:1.0/ttyUSB1")),
        &[],
        false,
    )?;
    // Legacy 16550A on pnp behind serial-base (kernel 6.5+ layout), and a placeholder.
    root.device("pnp0/00:01", "pnp", &[])?;
    root.device("pnp0/00:01/00:01:0", "serial-base", &[])?;
    root.device("pnp0/00:01/00:01:0/00:01:0.0", "serial-base", &[])?;
    root.tty(
        "ttyS0",
        Some("pnp0/00:01/00:01:0/00:01:0.0"),
        &[("type", "4")],
        true,
    )?;
    root.device("platform/serial8250", "platform", &[])?;
    root.tty("ttyS1", Some("platform/serial8250"), &[("type", "0")], true)?;
    // Raspberry Pi PL011 and an Exar PCI card.
    root.device("platform/soc/fe201000.serial", "amba", &[])?;
    root.tty(
        "ttyAMA0",
        Some("platform/soc/fe201000.serial"),
        &[("type", "32")],
        true,
    )?;
    root.device("pci0000:00/0000:00:1c.0/0000:03:00.0", "pci", &[])?;
    root.tty(
        "ttyS4",
        Some("pci0000:00/0000:00:1c.0/0000:03:00.0"),
        &[("type", "4")],
        true,
    )?;
    // Bluetooth (no device link) and a virtual console (no device link, not listed).
    root.tty("rfcomm0", None, &[], true)?;
    root.tty("tty0", None, &[], true)?;
    // ttyUSB10 sorts after ttyUSB0 and ttyUSB2.
    for (name, port) in [("ttyUSB10", "1-5"), ("ttyUSB2", "1-6")] {
        root.device(
            &format!("{usb_bus}/{port}"),
            "usb",
            &[("idVendor", "0403"), ("idProduct", "6001")],
        )?;
        root.device(&format!("{usb_bus}/{port}/{port}:1.0"), "usb", &[])?;
        root.device(
            &format!("{usb_bus}/{port}/{port}:1.0/{name}"),
            "usb-serial",
            &[],
        )?;
        root.tty(
            name,
            Some(&format!("{usb_bus}/{port}/{port}:1.0/{name}")),
            &[],
            true,
        )?;
    }
    root.by_id_link(CP2102_BY_ID, "ttyUSB0")?;
    root.by_id_link("usb-Arduino__www.arduino.cc__Arduino_Uno-if00", "ttyACM0")?;
    Ok(root)
}
