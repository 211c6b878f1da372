//! The udev rule that gives one USB serial adapter a stable name (`/dev/imu0`), for
//! `imu-dumper udev-rule`.
//!
//! The rule matches what survives a replug and a renumbering: the USB vendor and product ids and
//! the serial number, read from sysfs as [`list_ports_in`] reads them. An adapter without a
//! serial number is matched on the USB port it is plugged into instead (`KERNELS==`, the USB
//! device's sysfs name). The rule keeps the ownership the service relies on
//! (`GROUP="dialout"`, `MODE="0660"`), makes the device visible to systemd (`TAG+="systemd"`),
//! keeps ModemManager from probing it (`ENV{ID_MM_DEVICE_IGNORE}="1"`: its probe writes AT
//! commands to every new tty, which an IMU would take as garbage, and holds the port for
//! seconds) and starts the unit that records the name when the adapter is plugged in
//! (`ENV{SYSTEMD_WANTS}`, see [`service_for`]).
//!
//! A port without a USB identity (a pseudo-terminal, a built-in UART) is refused with what to
//! use instead: its path as it is, or a rule on the kernel name.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::info::{PortInfo, PortKind};
use super::sysfs::list_ports_in;

/// Why no rule could be written.
#[derive(Debug, thiserror::Error)]
pub enum UdevRuleError {
    /// The path does not lead to a device node.
    #[error(
        "{}: no such device; plug the adapter in and run `imu-dumper ports` to list the serial \
         ports",
        path.display()
    )]
    Missing {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The device has no USB vendor/product ids to match on.
    #[error(
        "{}: {what}, with no USB identity (vendor id, product id, serial number) for a udev \
         rule to match; {instead}",
        path.display()
    )]
    NoUsbIdentity {
        path: PathBuf,
        /// What the port is, as far as sysfs tells.
        what: String,
        /// What to write instead.
        instead: String,
    },
    /// `--name` is not a plain `/dev` name.
    #[error("--name {name:?}: {why}")]
    BadName { name: String, why: &'static str },
}

/// The rule for the adapter at `port` on this machine (`/sys`, `/dev`, `/dev/serial/by-id`).
pub fn udev_rule(port: &Path, name: &str) -> Result<String, UdevRuleError> {
    udev_rule_in(
        port,
        name,
        Path::new("/sys"),
        Path::new("/dev"),
        Path::new("/dev/serial/by-id"),
    )
}

/// [`udev_rule`] with the sysfs root, the device root and the by-id folder as parameters, as
/// [`list_ports_in`] takes them.
///
/// `port` may be the device node or any symlink to it (a by-id name, an existing alias). The
/// result is one or two comment lines and the rule, each ending in a newline.
pub fn udev_rule_in(
    port: &Path,
    name: &str,
    sys_root: &Path,
    dev_root: &Path,
    by_id_dir: &Path,
) -> Result<String, UdevRuleError> {
    check_name(name)?;
    let canon = std::fs::canonicalize(port).map_err(|source| UdevRuleError::Missing {
        path: port.to_path_buf(),
        source,
    })?;
    let ports = list_ports_in(sys_root, dev_root, by_id_dir);
    let found = ports
        .iter()
        .find(|p| std::fs::canonicalize(&p.path).is_ok_and(|c| c == canon));
    let kernel_name = canon
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    match found {
        Some(
            info @ PortInfo {
                kind: PortKind::Usb,
                vid: Some(vid),
                pid: Some(pid),
                ..
            },
        ) => Ok(usb_rule(info, *vid, *pid, name)),
        Some(info) => Err(UdevRuleError::NoUsbIdentity {
            path: port.to_path_buf(),
            what: format!("a {} serial port", kind_words(info.kind)),
            instead: format!(
                "its name does not change, so set port.path = \"{}\" in \
                 /etc/imu-dumper/config.toml (or --port), or, for the name {name}, write the rule \
                 on the kernel name: KERNEL==\"{kernel_name}\", SYMLINK+=\"{name}\", \
                 GROUP=\"dialout\", MODE=\"0660\", TAG+=\"systemd\"",
                info.path.display()
            ),
        }),
        None => Err(UdevRuleError::NoUsbIdentity {
            path: port.to_path_buf(),
            what: "a pseudo-terminal or another tty without hardware behind it".to_owned(),
            instead: format!(
                "use the path directly (--port {}, or port.path in /etc/imu-dumper/config.toml)",
                port.display()
            ),
        }),
    }
}

/// What a [`PortKind`] is, in words.
fn kind_words(kind: PortKind) -> &'static str {
    match kind {
        PortKind::Usb => "USB",
        PortKind::Pci => "PCI card",
        PortKind::Platform => "built-in (system-on-chip)",
        PortKind::Pnp => "built-in (PC)",
        PortKind::Bluetooth => "Bluetooth",
        PortKind::Other => "non-USB",
    }
}

/// A symlink name udev and the service template both take as it is: letters, digits, `_`, `.`
/// and `-`, not starting with `.` or `-`.
fn check_name(name: &str) -> Result<(), UdevRuleError> {
    let bad = |why| {
        Err(UdevRuleError::BadName {
            name: name.to_owned(),
            why,
        })
    };
    if name.is_empty() {
        return bad("empty");
    }
    if name.starts_with(['.', '-']) {
        return bad("must not start with '.' or '-'");
    }
    if !name
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '.' | '-'))
    {
        return bad("only letters, digits, '_', '.' and '-' (a name in /dev, such as imu0)");
    }
    Ok(())
}

/// A sysfs string as a udev match value: characters udev would read as a pattern or an end of
/// the string (`*?[]|"\`, control characters) become `?`, which matches any one character.
fn match_value(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() || matches!(c, '*' | '?' | '[' | ']' | '|' | '"' | '\\') {
                '?'
            } else {
                c
            }
        })
        .collect()
}

/// The unit that records `/dev/<name>`: `imu-dumper.service` for `imu0` (its configuration's
/// port), else the template's instance `imu-dumper@<name>.service`, with `-` escaped as
/// `systemd-escape` does (the template unescapes the instance name for the port).
pub fn service_for(name: &str) -> String {
    if name == "imu0" {
        return "imu-dumper.service".to_owned();
    }
    format!("imu-dumper@{}.service", name.replace('-', "\\x2d"))
}

fn usb_rule(info: &PortInfo, vid: u16, pid: u16, name: &str) -> String {
    let mut what = format!("{vid:04x}:{pid:04x}");
    for text in [&info.manufacturer, &info.product].into_iter().flatten() {
        write!(what, " {text}").ok();
    }
    let mut out = String::new();
    let mut matches = vec![r#"SUBSYSTEM=="tty""#.to_owned()];
    match (&info.serial_number, &info.usb_path) {
        (Some(serial), _) => {
            writeln!(
                out,
                "# imu-dumper: /dev/{name} for the USB serial adapter {what}, serial {serial} \
                 (now {}), in whichever USB port it is plugged.",
                info.path.display()
            )
            .ok();
            matches.push(format!(r#"ATTRS{{idVendor}}=="{vid:04x}""#));
            matches.push(format!(r#"ATTRS{{idProduct}}=="{pid:04x}""#));
            matches.push(format!(r#"ATTRS{{serial}}=="{}""#, match_value(serial)));
        }
        (None, usb_path) => {
            writeln!(
                out,
                "# imu-dumper: /dev/{name} for the USB serial adapter {what} (now {}).",
                info.path.display()
            )
            .ok();
            let port = usb_path.as_deref().unwrap_or("?");
            writeln!(
                out,
                "# This adapter has no serial number, so the rule matches the USB port it is \
                 plugged into (KERNELS==\"{port}\"): keep it in that port (any adapter of this \
                 model plugged in there becomes /dev/{name})."
            )
            .ok();
            matches.push(format!(r#"KERNELS=="{}""#, match_value(port)));
            matches.push(format!(r#"ATTRS{{idVendor}}=="{vid:04x}""#));
            matches.push(format!(r#"ATTRS{{idProduct}}=="{pid:04x}""#));
        }
    }
    let actions = [
        format!(r#"SYMLINK+="{name}""#),
        r#"GROUP="dialout""#.to_owned(),
        r#"MODE="0660""#.to_owned(),
        r#"TAG+="systemd""#.to_owned(),
        r#"ENV{ID_MM_DEVICE_IGNORE}="1""#.to_owned(),
        format!(r#"ENV{{SYSTEMD_WANTS}}+="{}""#, service_for(name)),
    ];
    let rule: Vec<String> = matches.into_iter().chain(actions).collect();
    writeln!(out, "{}", rule.join(", ")).ok();
    out
}

#[cfg(all(test, unix))]
mod tests {
    use super::super::fake_tree::{fake_machine, CP2102_BY_ID};
    use super::*;
    use std::io;

    fn rule_lines(text: &str) -> Vec<&str> {
        text.lines().filter(|l| !l.starts_with('#')).collect()
    }

    #[test]
    fn adapter_with_a_serial_number_is_matched_on_ids_and_serial() -> io::Result<()> {
        let root = fake_machine()?;
        let text = udev_rule_in(
            &root.dev().join("ttyUSB0"),
            "imu0",
            &root.sys(),
            &root.dev(),
            &root.by_id(),
        )
        .expect("a rule");
        let comments: Vec<&str> = text.lines().filter(|l| l.starts_with('#')).collect();
        assert_eq!(comments.len(), 1, "{text}");
        assert!(
            comments[0].contains("/dev/imu0")
                && comments[0].contains("10c4:ea60 Silicon Labs CP2102")
                && comments[0].contains("serial 0001"),
            "{text}"
        );
        assert_eq!(
            rule_lines(&text),
            [concat!(
                r#"SUBSYSTEM=="tty", ATTRS{idVendor}=="10c4", "#,
                r#"ATTRS{idProduct}=="ea60", ATTRS{serial}=="0001", SYMLINK+="imu0", "#,
                r#"GROUP="dialout", MODE="0660", TAG+="systemd", ENV{ID_MM_DEVICE_IGNORE}="1", "#,
                r#"ENV{SYSTEMD_WANTS}+="imu-dumper.service""#
            )]
        );
        assert!(text.ends_with('\n'));
        // The by-id name leads to the same device, and so to the same rule.
        let by_id = udev_rule_in(
            &root.by_id().join(CP2102_BY_ID),
            "imu0",
            &root.sys(),
            &root.dev(),
            &root.by_id(),
        )
        .expect("a rule");
        assert_eq!(rule_lines(&by_id), rule_lines(&text));
        Ok(())
    }

    #[test]
    fn adapter_without_a_serial_number_is_matched_on_its_usb_port() -> io::Result<()> {
        let root = fake_machine()?;
        let text = udev_rule_in(
            &root.dev().join("ttyACM0"),
            "imu1",
            &root.sys(),
            &root.dev(),
            &root.by_id(),
        )
        .expect("a rule");
        assert!(
            text.lines()
                .any(|l| l.starts_with('#') && l.contains("no serial number")),
            "{text}"
        );
        assert_eq!(
            rule_lines(&text),
            [concat!(
                r#"SUBSYSTEM=="tty", KERNELS=="1-3", "#,
                r#"ATTRS{idVendor}=="2341", ATTRS{idProduct}=="0043", SYMLINK+="imu1", "#,
                r#"GROUP="dialout", MODE="0660", TAG+="systemd", ENV{ID_MM_DEVICE_IGNORE}="1", "#,
                r#"ENV{SYSTEMD_WANTS}+="imu-dumper@imu1.service""#
            )]
        );
        Ok(())
    }

    #[test]
    fn ports_without_usb_identity_are_refused_with_what_to_do() -> io::Result<()> {
        let root = fake_machine()?;
        let rule =
            |path: &Path| udev_rule_in(path, "imu0", &root.sys(), &root.dev(), &root.by_id());

        let uart = root.dev().join("ttyAMA0");
        let err = rule(&uart).expect_err("a SoC UART has no USB identity");
        let msg = err.to_string();
        assert!(
            matches!(err, UdevRuleError::NoUsbIdentity { .. }),
            "{err:?}"
        );
        assert!(
            msg.starts_with(&uart.display().to_string())
                && msg.contains("built-in")
                && msg.contains(r#"KERNEL=="ttyAMA0", SYMLINK+="imu0""#)
                && msg.contains("port.path"),
            "{msg}"
        );

        // A pseudo-terminal (or anything else without a sysfs device): not listed at all.
        let pty = root.dir.path().join("pts-3");
        std::fs::write(&pty, b"")?;
        let msg = rule(&pty).expect_err("a pty").to_string();
        assert!(
            msg.starts_with(&pty.display().to_string()) && msg.contains("pseudo-terminal"),
            "{msg}"
        );

        let missing = root.dev().join("ttyUSB9");
        let err = rule(&missing).expect_err("no such device");
        assert!(matches!(err, UdevRuleError::Missing { .. }), "{err:?}");
        assert!(err.to_string().contains("ttyUSB9"));
        Ok(())
    }

    #[test]
    fn names_and_serials_are_kept_to_what_udev_reads_literally() {
        for bad in ["", "-imu", ".imu", "imu 0", "imu/0", "imu\"0"] {
            assert!(check_name(bad).is_err(), "{bad:?} accepted");
        }
        for good in ["imu0", "imu_left", "imu-1", "imu.a"] {
            assert!(check_name(good).is_ok(), "{good:?} refused");
        }
        assert_eq!(match_value("A1*B?[c]|\"d\\"), "A1?B??c???d?");
        assert_eq!(match_value("0001"), "0001");
    }
}
