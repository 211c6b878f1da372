//! The generated files the Debian package ships, committed under `packaging/` so that a plain
//! `cargo deb` finds them, must be what their sources give today:
//!
//! - `packaging/systemd/*.service`: the units of `systemd/` (the one source) with `ExecStart=`
//!   in `/usr/bin`, where the package puts the binary (`systemd/` keeps `/usr/local/bin` for
//!   the manual install of docs/service.md);
//! - `packaging/man/*.1`: `imu-dumper man` (clap_mangen, from the clap definitions);
//! - `packaging/completions/`: `imu-dumper completions bash|zsh|fish`.
//!
//! A test fails when a committed copy is stale, missing or left over. To regenerate them all:
//!
//! ```sh
//! IMU_DUMPER_REGENERATE=1 cargo test --test generated
//! ```

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");
/// Where the manual install puts the binary, and the units of `systemd/` run it.
const SOURCE_BIN: &str = "/usr/local/bin/imu-dumper";
/// Where the package puts it.
const PACKAGE_BIN: &str = "/usr/bin/imu-dumper";
const UNITS: &[&str] = &["imu-dumper.service", "imu-dumper@.service"];
/// Generated folders: every file in them is generated (so a left-over one is stale too).
const GENERATED_DIRS: &[&str] = &[
    "packaging/systemd",
    "packaging/man",
    "packaging/completions",
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn regenerate() -> bool {
    std::env::var_os("IMU_DUMPER_REGENERATE").is_some_and(|v| v != "0" && !v.is_empty())
}

/// The package's copy of a unit of `systemd/`.
fn package_unit(name: &str) -> Vec<u8> {
    let path = repo().join("systemd").join(name);
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        text.contains(SOURCE_BIN),
        "{}: no {SOURCE_BIN} to replace",
        path.display()
    );
    format!(
        "# Generated from systemd/{name} for the Debian package (ExecStart= in /usr/bin): edit \
         that file, then\n# run `IMU_DUMPER_REGENERATE=1 cargo test --test generated`.\n{}",
        text.replace(SOURCE_BIN, PACKAGE_BIN)
    )
    .into_bytes()
}

fn run(args: &[&str]) -> Vec<u8> {
    let out = Command::new(BIN)
        .args(args)
        .output()
        .expect("run imu-dumper");
    assert!(
        out.status.success(),
        "imu-dumper {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// Every generated file, by path relative to the repository, with the content it should have.
fn expected() -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    for unit in UNITS {
        files.insert(
            Path::new("packaging/systemd").join(unit),
            package_unit(unit),
        );
    }
    let man = tempfile::tempdir().expect("temp dir");
    let out_dir = man.path().to_str().expect("utf-8 temp path");
    run(&["man", "--out-dir", out_dir]);
    for entry in fs::read_dir(man.path()).expect("man pages").flatten() {
        let content = fs::read(entry.path()).expect("read man page");
        files.insert(Path::new("packaging/man").join(entry.file_name()), content);
    }
    for (shell, name) in [
        ("bash", "imu-dumper.bash"),
        ("zsh", "_imu-dumper"),
        ("fish", "imu-dumper.fish"),
    ] {
        files.insert(
            Path::new("packaging/completions").join(name),
            run(&["completions", shell]),
        );
    }
    files
}

/// The files now in the generated folders.
fn committed() -> Vec<PathBuf> {
    let mut found = Vec::new();
    for dir in GENERATED_DIRS {
        let Ok(entries) = fs::read_dir(repo().join(dir)) else {
            continue;
        };
        for entry in entries.flatten() {
            found.push(Path::new(dir).join(entry.file_name()));
        }
    }
    found.sort();
    found
}

#[test]
fn packaged_copies_are_up_to_date() {
    let expected = expected();
    if regenerate() {
        for stale in committed() {
            if !expected.contains_key(&stale) {
                fs::remove_file(repo().join(&stale)).expect("remove a stale file");
                eprintln!("removed {}", stale.display());
            }
        }
        for (path, content) in &expected {
            let full = repo().join(path);
            fs::create_dir_all(full.parent().expect("a folder")).expect("create folder");
            if fs::read(&full).ok().as_deref() != Some(content.as_slice()) {
                fs::write(&full, content).expect("write a generated file");
                eprintln!("wrote {}", path.display());
            }
        }
        return;
    }
    let mut problems = Vec::new();
    for (path, content) in &expected {
        match fs::read(repo().join(path)) {
            Ok(now) if now == *content => {}
            Ok(_) => problems.push(format!("{} is stale", path.display())),
            Err(e) => problems.push(format!("{} is missing ({e})", path.display())),
        }
    }
    for path in committed() {
        if !expected.contains_key(&path) {
            problems.push(format!("{} is no longer generated", path.display()));
        }
    }
    assert!(
        problems.is_empty(),
        "{}\nregenerate with `IMU_DUMPER_REGENERATE=1 cargo test --test generated` and review \
         the diff",
        problems.join("\n")
    );
}

/// The package's changelog (packaging/debian/changelog, hand-written) starts with this
/// version: cargo-deb takes the package version from Cargo.toml, and a changelog that lags
/// behind it would describe another release.
#[test]
fn changelog_names_the_crate_version() {
    let path = repo().join("packaging/debian/changelog");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let first = text.lines().next().unwrap_or_default();
    let want = format!("imu-dumper ({}-1) ", env!("CARGO_PKG_VERSION"));
    assert!(
        first.starts_with(&want),
        "{}: the first entry is {first:?}, not version {}-1: add an entry for it",
        path.display(),
        env!("CARGO_PKG_VERSION")
    );
}

/// The man pages cover the main command and every command, and the package's units differ
/// from the source units in the binary path only.
#[test]
fn generated_set_is_complete() {
    let expected = expected();
    for page in [
        "imu-dumper.1",
        "imu-dumper-record.1",
        "imu-dumper-calibrate.1",
        "imu-dumper-udev-rule.1",
        "imu-dumper-completions.1",
    ] {
        assert!(
            expected.contains_key(&Path::new("packaging/man").join(page)),
            "no {page}"
        );
    }
    for unit in UNITS {
        let text = String::from_utf8(package_unit(unit)).expect("utf-8");
        assert!(!text.contains(SOURCE_BIN) && text.contains(PACKAGE_BIN));
    }
}
