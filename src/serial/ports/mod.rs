//! The serial ports of this machine, for `imu-dumper ports`, without libudev.
//!
//! On Linux the list comes from sysfs and `/dev/serial/by-id/` directly (real devices only, USB
//! ids and strings from the USB device above the tty, the by-id name as the stable path; the
//! rules are in `sysfs`). `serialport::available_ports()` is not used on Linux: built without
//! libudev it reads the same sysfs, panics when `/sys/class/tty` is missing, and lists the 8250
//! placeholders. Elsewhere (macOS, Windows) it is the source.
//!
//! # Parts
//!
//! - `info`: what is known about a port ([`PortInfo`], [`PortKind`]) and what tells one USB
//!   device from another behind the same path ([`DeviceIdentity`], [`identity_of`]).
//! - `sysfs`: reading the Linux tree: [`list_ports_in`] and the attribute walk behind it.
//! - `list`: [`list_ports`], sysfs on Linux and `serialport` elsewhere.
//! - `udev`: [`udev_rule`], the udev rule that names one USB adapter, from what `sysfs` reads.
//! - `fake_tree` (tests only): a fake `/sys` and `/dev` for the tests of `sysfs` and `udev`.
//!
//! Dependencies go one way: `sysfs` and `list` build on `info`, `list` and `udev` on `sysfs`.
//! This file only declares the parts and re-exports their public items, so every
//! `imu_dumper::serial::ports::X` path names the item wherever it lives.

#[cfg(all(test, unix))]
mod fake_tree;
mod info;
mod list;
mod sysfs;
mod udev;

pub use info::{identity_of, DeviceIdentity, PortInfo, PortKind};
pub use list::list_ports;
pub use sysfs::list_ports_in;
pub use udev::{service_for, udev_rule, udev_rule_in, UdevRuleError};
