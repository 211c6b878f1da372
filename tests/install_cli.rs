//! The commands a robot PC's installation uses, run as the real binary: `udev-rule` on the fake
//! sysfs tree of the `ports` tests (`src/serial/ports/fake_tree.rs`, included here by path, so
//! both run on one machine), `completions` for each shell, and `--version` naming the commit.

use std::path::Path;
use std::process::{Command, Output};

#[path = "../src/serial/ports/fake_tree.rs"]
mod fake_tree;

const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");
/// Exit code 64, EX_USAGE: a port or `--name` the rule cannot be written for (src/app/errors.rs).
const EXIT_USAGE: i32 = 64;

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .env("NO_COLOR", "1")
        .output()
        .expect("run imu-dumper")
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn udev_rule(root: &fake_tree::FakeRoot, port: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "udev-rule",
        "--port",
        port.to_str().expect("utf-8 temp path"),
    ];
    args.extend_from_slice(extra);
    Command::new(BIN)
        .args(&args)
        .env("IMU_DUMPER_SYSFS_ROOT", root.sys())
        .env("IMU_DUMPER_DEV_ROOT", root.dev())
        .output()
        .expect("run imu-dumper")
}

#[test]
fn udev_rule_prints_a_rule_for_a_usb_adapter() {
    let root = fake_tree::fake_machine().expect("fake tree");
    let out = udev_rule(&root, &root.dev().join("ttyUSB0"), &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "a comment and the rule:\n{text}");
    assert!(lines[0].starts_with("# imu-dumper: /dev/imu0 "), "{text}");
    assert_eq!(
        lines[1],
        concat!(
            r#"SUBSYSTEM=="tty", ATTRS{idVendor}=="10c4", ATTRS{idProduct}=="ea60", "#,
            r#"ATTRS{serial}=="0001", SYMLINK+="imu0", GROUP="dialout", MODE="0660", "#,
            r#"TAG+="systemd", ENV{ID_MM_DEVICE_IGNORE}="1", "#,
            r#"ENV{SYSTEMD_WANTS}+="imu-dumper.service""#
        )
    );
    // The example rule of systemd/ is the one the command writes for the same adapter.
    let example = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("systemd/99-imu-dumper.rules"),
    )
    .expect("example rule");
    let example: Vec<&str> = example.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(example, [lines[1]], "systemd/99-imu-dumper.rules");
    // Nothing but the rule on stdout: it is piped into the rules file.
    assert!(!text.contains("INFO") && !text.contains("WARN"), "{text}");

    // --name, through the by-id name.
    let by_id = root.by_id().join(fake_tree::CP2102_BY_ID);
    let out = udev_rule(&root, &by_id, &["--name", "imu_left"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains(r#"SYMLINK+="imu_left""#));
    // Another name is recorded by the template's instance for it.
    assert!(stdout(&out).contains(r#"ENV{SYSTEMD_WANTS}+="imu-dumper@imu_left.service""#));
}

#[test]
fn udev_rule_matches_the_usb_port_of_an_adapter_without_serial_number() {
    let root = fake_tree::fake_machine().expect("fake tree");
    let out = udev_rule(&root, &root.dev().join("ttyUSB2"), &[]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.lines()
            .any(|l| l.starts_with('#') && l.contains("no serial number")),
        "{text}"
    );
    let rule = text.lines().find(|l| !l.starts_with('#')).expect("a rule");
    assert!(
        rule.contains(r#"KERNELS=="1-6""#)
            && rule.contains(r#"ATTRS{idVendor}=="0403""#)
            && !rule.contains("ATTRS{serial}"),
        "{rule}"
    );
}

#[test]
fn udev_rule_refuses_ports_without_usb_identity() {
    let root = fake_tree::fake_machine().expect("fake tree");
    let uart = root.dev().join("ttyS0");
    let out = udev_rule(&root, &uart, &[]);
    assert_eq!(out.status.code(), Some(EXIT_USAGE), "{}", stderr(&out));
    assert!(stdout(&out).is_empty(), "no rule on stdout");
    let err = stderr(&out);
    assert!(
        err.contains(&uart.display().to_string())
            && err.contains(r#"KERNEL=="ttyS0""#)
            && err.contains("port.path"),
        "{err}"
    );

    // Anything without a sysfs tty device (a pseudo-terminal; here a plain file): not listed.
    let pty = tempfile::NamedTempFile::new().expect("temp file");
    let out = udev_rule(&root, pty.path(), &[]);
    assert_eq!(out.status.code(), Some(EXIT_USAGE));
    let err = stderr(&out);
    assert!(
        err.contains(&pty.path().display().to_string()) && err.contains("pseudo-terminal"),
        "{err}"
    );

    let out = udev_rule(&root, &root.dev().join("ttyUSB0"), &["--name", "imu 0"]);
    assert_eq!(out.status.code(), Some(EXIT_USAGE));
    assert!(stderr(&out).contains("--name"), "{}", stderr(&out));
}

#[test]
fn completions_cover_every_command() {
    for (shell, marker) in [
        ("bash", "complete -F"),
        ("zsh", "#compdef imu-dumper"),
        ("fish", "complete -c imu-dumper"),
    ] {
        let out = run(&["completions", shell]);
        assert!(out.status.success(), "{shell}: {}", stderr(&out));
        let text = stdout(&out);
        assert!(text.contains(marker), "{shell}: no {marker:?}");
        for command in [
            "calibrate",
            "record",
            "ports",
            "udev-rule",
            "check-config",
            "completions",
        ] {
            assert!(text.contains(command), "{shell}: {command} missing");
        }
    }
    let out = run(&["completions", "tcsh"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "an unknown shell is a usage error"
    );
}

/// The commit `git` reports for the source tree, when it is a git checkout.
fn git_head() -> Option<String> {
    let dir = env!("CARGO_MANIFEST_DIR");
    let top = Command::new("git")
        .args(["rev-parse", "--show-toplevel"])
        .current_dir(dir)
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    let top = String::from_utf8_lossy(&top.stdout).trim().to_owned();
    let same = Path::new(&top).canonicalize().ok()? == Path::new(dir).canonicalize().ok()?;
    if !same {
        return None;
    }
    let out = Command::new("git")
        .args(["rev-parse", "--short", "HEAD"])
        .current_dir(dir)
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    Some(String::from_utf8_lossy(&out.stdout).trim().to_owned())
}

#[test]
fn version_names_the_commit() {
    let out = run(&["--version"]);
    assert!(out.status.success());
    let text = stdout(&out);
    let commit = std::env::var("IMU_DUMPER_COMMIT")
        .ok()
        .filter(|c| !c.trim().is_empty())
        .or_else(git_head)
        .unwrap_or_else(|| "unknown".to_owned());
    assert_eq!(
        text.trim_end(),
        format!("imu-dumper {} (commit {commit})", env!("CARGO_PKG_VERSION"))
    );
}
