//! The files in `systemd/`: the service unit and its template pass `systemd-analyze verify`
//! without a warning, stay at or below an exposure of 3.0 in `systemd-analyze security`, and
//! carry the settings the service depends on (notify protocol, SIGTERM on watchdog, serial
//! device access, a readable state directory, a writable lock folder for the port lock, no
//! network, exit 75 "port busy" restarted, boot not waiting for the IMU). The sysusers file is applied to a
//! scratch root with `systemd-sysusers`, and the udev rule is checked for the names the units
//! rely on.
//!
//! `systemd-analyze` and `systemd-sysusers` (Debian package `systemd`) are required: without them
//! these tests fail, they do not skip. `.ci/run` installs the package when it is missing.
//!
//! The units exist in two variants, and every unit test runs on both: the source in `systemd/`
//! (the manual install of docs/service.md, binary in `/usr/local/bin`) and the Debian package's
//! copies in `packaging/systemd/` (binary in `/usr/bin`), generated from the source
//! (`tests/generated.rs` fails when they are stale).
//!
//! `verify` checks that every `ExecStart=` binary exists and is executable, so each unit is
//! copied into a scratch folder with its binary path replaced by the binary cargo just built. It does not look up `User=`/`Group=` (systemd 252 resolves them only when it
//! starts the service), so the missing `imu-dumper` user is no problem here; the sysusers test
//! covers creating it.

use std::ffi::OsStr;
use std::fs;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_imu-dumper");
/// One copy of the units: its folder and where its units expect the binary.
#[derive(Debug, Clone, Copy)]
struct Variant {
    dir: &'static str,
    bin: &'static str,
}

/// The source units (`cargo install --path . --root /usr/local`, docs/service.md).
const SOURCE: Variant = Variant {
    dir: "systemd",
    bin: "/usr/local/bin/imu-dumper",
};
/// The Debian package's units, generated from the source ones.
const PACKAGE: Variant = Variant {
    dir: "packaging/systemd",
    bin: "/usr/bin/imu-dumper",
};
const VARIANTS: [Variant; 2] = [SOURCE, PACKAGE];
const UNIT: &str = "imu-dumper.service";
const TEMPLATE: &str = "imu-dumper@.service";
/// The instance verified and scored in place of the template.
const INSTANCE: &str = "imu-dumper@imu0.service";
/// Highest acceptable "Overall exposure level" (0 = fully locked down, 10 = no sandbox).
const MAX_EXPOSURE: f64 = 3.0;

impl Variant {
    fn path(self, name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(self.dir)
            .join(name)
    }

    fn read(self, name: &str) -> String {
        let path = self.path(name);
        fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
    }
}

/// A file of `systemd/` that has one copy only (sysusers, tmpfiles, udev rule).
fn read(name: &str) -> String {
    SOURCE.read(name)
}

// ---------------------------------------------------------------------------------------------
// Running the systemd tools
// ---------------------------------------------------------------------------------------------

/// Runs a systemd tool with a pinned environment: no colours, no pager, C locale, and log level
/// `info`, so that a `SYSTEMD_LOG_LEVEL=debug` in the caller's environment cannot flood the
/// output the tests read (the warnings they look for are above `info`).
fn run_tool<I, S>(tool: &str, args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = Command::new(tool)
        .args(args)
        .env("SYSTEMD_LOG_LEVEL", "info")
        .env("SYSTEMD_COLORS", "0")
        .env("SYSTEMD_PAGER", "cat")
        .env("LC_ALL", "C")
        .output();
    match out {
        Ok(out) => out,
        Err(e) if e.kind() == ErrorKind::NotFound => panic!(
            "`{tool}` is not installed (Debian: apt-get install systemd; .ci/run does it): \
             these tests check the systemd units and must not be skipped"
        ),
        Err(e) => panic!("cannot run `{tool}`: {e}"),
    }
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// Unit type suffixes, to recognise a message that starts with another unit's name or path.
const UNIT_SUFFIXES: &[&str] = &[
    ".service",
    ".socket",
    ".target",
    ".device",
    ".mount",
    ".automount",
    ".swap",
    ".timer",
    ".path",
    ".slice",
    ".scope",
];

/// The lines of `verify`/`security` output that concern our units.
///
/// `verify` loads our unit together with the system units it references (multi-user.target,
/// basic.target, shutdown.target, ...) and reports problems of any of them. A host's broken
/// units are not ours to fix, so a line is set aside as unrelated exactly when it starts with
/// another unit's name or file, `name.type:` or `/path/name.type:` (systemd's format for unit
/// messages), and does not mention imu-dumper anywhere (an ordering cycle reported on
/// multi-user.target that names our unit is ours). Every other line counts: a message we cannot
/// attribute to another unit is not assumed harmless. Set-aside lines are printed, so a CI log
/// still shows them.
fn our_lines(output: &str) -> Vec<String> {
    let mut ours = Vec::new();
    for line in output.lines().map(str::trim_end).filter(|l| !l.is_empty()) {
        if !line.contains("imu-dumper") && is_about_another_unit(line) {
            eprintln!("ignored (about another unit): {line}");
        } else {
            ours.push(line.to_owned());
        }
    }
    ours
}

fn is_about_another_unit(line: &str) -> bool {
    let Some((head, _)) = line.split_once(':') else {
        return false;
    };
    let name = head.rsplit('/').next().unwrap_or(head);
    !name.contains(char::is_whitespace) && UNIT_SUFFIXES.iter().any(|s| name.ends_with(s))
}

/// A scratch folder with `unit` copied in as `file_name`, its binary path pointing at the test
/// binary, so that `verify`'s check that the binary exists passes.
fn staged(variant: Variant, unit: &str, file_name: &str) -> (tempfile::TempDir, PathBuf) {
    assert!(
        !BIN.contains(char::is_whitespace),
        "the test binary path {BIN:?} has whitespace, which the unit syntax would split"
    );
    let text = variant.read(unit);
    assert!(
        text.contains(variant.bin),
        "{}/{unit} does not run {}",
        variant.dir,
        variant.bin
    );
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join(file_name);
    fs::write(&path, text.replace(variant.bin, BIN)).expect("write unit");
    (dir, path)
}

fn verify(path: &Path) -> (Output, Vec<String>) {
    let out = run_tool(
        "systemd-analyze",
        [
            OsStr::new("--no-pager"),
            OsStr::new("verify"),
            path.as_os_str(),
        ],
    );
    let lines = our_lines(&text(&out));
    (out, lines)
}

fn assert_verifies(path: &Path) {
    let (out, lines) = verify(path);
    assert!(
        out.status.success() && lines.is_empty(),
        "systemd-analyze verify {}: {}\n{}",
        path.display(),
        out.status,
        lines.join("\n")
    );
}

#[test]
fn unit_verifies_without_warnings() {
    for variant in VARIANTS {
        let (_dir, path) = staged(variant, UNIT, UNIT);
        assert_verifies(&path);
    }
}

#[test]
fn template_instance_verifies_without_warnings() {
    // verify loads imu-dumper@imu0.service from imu-dumper@.service in the same folder, with %i
    // and %I resolved.
    for variant in VARIANTS {
        let (dir, _template) = staged(variant, TEMPLATE, TEMPLATE);
        assert_verifies(&dir.path().join(INSTANCE));
    }
}

/// The check above is only worth something if verify reports what it should and the line
/// filter keeps it: an unknown directive (exit status 0, a warning on stderr) and a missing
/// executable (a failure).
#[test]
fn verify_reports_broken_units() {
    let (dir, path) = staged(SOURCE, UNIT, UNIT);
    let mut text = fs::read_to_string(&path).unwrap();
    text.push_str("\n[Service]\nNoSuchDirective=yes\n");
    fs::write(&path, &text).unwrap();
    let (_, lines) = verify(&path);
    assert!(
        lines.iter().any(|l| l.contains("NoSuchDirective")),
        "verify did not report an unknown key: {lines:?}"
    );

    let path = dir.path().join("missing-binary").join(UNIT);
    fs::create_dir(path.parent().unwrap()).unwrap();
    fs::write(
        &path,
        read(UNIT).replace(SOURCE.bin, "/nonexistent/imu-dumper"),
    )
    .unwrap();
    let (out, lines) = verify(&path);
    assert!(
        !out.status.success() && lines.iter().any(|l| l.contains("/nonexistent/imu-dumper")),
        "verify did not fail on a missing binary: {} {lines:?}",
        out.status
    );
}

/// `systemd-analyze security --offline=yes --threshold=T FILE`: the exposure it prints, and
/// whether it exited 0. The threshold is on the internal 0..100 scale (30 = exposure 3.0).
fn security(path: &Path, threshold: u32) -> (f64, bool, String) {
    let threshold = format!("--threshold={threshold}");
    let out = run_tool(
        "systemd-analyze",
        [
            OsStr::new("--no-pager"),
            OsStr::new("security"),
            OsStr::new("--offline=yes"),
            OsStr::new(&threshold),
            path.as_os_str(),
        ],
    );
    let all = text(&out);
    let line = all
        .lines()
        .find(|l| l.contains("Overall exposure level for"))
        .unwrap_or_else(|| panic!("no exposure line from systemd-analyze security:\n{all}"));
    let value = line
        .rsplit_once(": ")
        .and_then(|(_, v)| v.split_whitespace().next())
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("cannot read the exposure in {line:?}"));
    // The table's own lines (a check mark or cross per setting, the header, the verdict) are
    // expected; warnings about the unit file are not.
    let warnings: Vec<String> = String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(str::to_owned)
        .collect();
    assert!(
        our_lines(&warnings.join("\n")).is_empty(),
        "systemd-analyze security {} warned:\n{}",
        path.display(),
        warnings.join("\n")
    );
    (value, out.status.success(), all)
}

fn assert_exposure(path: &Path) {
    let (exposure, ok, all) = security(path, (MAX_EXPOSURE * 10.0) as u32);
    eprintln!("{}: exposure {exposure}", path.display());
    assert!(
        exposure <= MAX_EXPOSURE && ok,
        "{}: exposure {exposure} above {MAX_EXPOSURE}:\n{all}",
        path.display()
    );
    // And the threshold really is applied (so the exit status above means something): below
    // the measured level it fails. PrivateDevices= alone keeps the level above 0.1, and it
    // must stay off (see `check_settings`).
    let (_, ok_strict, _) = security(path, 1);
    assert!(
        !ok_strict,
        "--threshold=1 passed at exposure {exposure}: the threshold is not applied"
    );
}

#[test]
fn unit_exposure_is_at_most_3() {
    for variant in VARIANTS {
        assert_exposure(&variant.path(UNIT));
    }
}

#[test]
fn template_exposure_is_at_most_3() {
    // Scored as an instance, as it runs (scoring the bare template works but names it
    // "imu-dumper@i.service").
    for variant in VARIANTS {
        let (dir, _template) = staged(variant, TEMPLATE, TEMPLATE);
        assert_exposure(&dir.path().join(INSTANCE));
    }
}

// ---------------------------------------------------------------------------------------------
// The settings themselves
// ---------------------------------------------------------------------------------------------

/// One `Key=value` assignment of a unit file.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    section: String,
    key: String,
    value: String,
}

/// A unit file as systemd reads it, simplified: `[Section]` headers, `Key=value` lines, `#` and
/// `;` comments, a trailing backslash continues the line. Anything else is an error.
fn parse_unit(name: &str, text: &str) -> Vec<Entry> {
    let mut entries = Vec::new();
    let mut section = String::new();
    let mut pending = String::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if pending.is_empty() && (line.is_empty() || line.starts_with(['#', ';'])) {
            continue;
        }
        if let Some(cont) = line.strip_suffix('\\') {
            pending.push_str(cont);
            pending.push(' ');
            continue;
        }
        let line = format!("{pending}{line}");
        pending.clear();
        if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = s.to_owned();
            continue;
        }
        let (key, value) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("{name}:{}: not a Key=value line: {raw:?}", i + 1));
        assert!(!section.is_empty(), "{name}:{}: before any section", i + 1);
        entries.push(Entry {
            section: section.clone(),
            key: key.trim().to_owned(),
            value: value.trim().to_owned(),
        });
    }
    assert!(pending.is_empty(), "{name}: ends in a continuation line");
    entries
}

struct Unit {
    /// `dir/file`, for messages.
    name: String,
    text: String,
    /// Where ExecStart= must find the binary.
    bin: &'static str,
    entries: Vec<Entry>,
}

impl Unit {
    fn load(variant: Variant, file: &str) -> Unit {
        let name = format!("{}/{file}", variant.dir);
        let text = variant.read(file);
        Unit {
            entries: parse_unit(&name, &text),
            name,
            text,
            bin: variant.bin,
        }
    }

    /// Every value of a list setting, as systemd accumulates them: an empty assignment resets
    /// the list.
    fn all(&self, section: &str, key: &str) -> Vec<&str> {
        let mut values = Vec::new();
        for e in &self.entries {
            if e.section == section && e.key == key {
                if e.value.is_empty() {
                    values.clear();
                } else {
                    values.push(e.value.as_str());
                }
            }
        }
        values
    }

    /// The effective value of a single-valued setting (the last assignment wins).
    fn get(&self, section: &str, key: &str) -> Option<&str> {
        self.entries
            .iter()
            .rev()
            .find(|e| e.section == section && e.key == key)
            .map(|e| e.value.as_str())
    }

    fn service(&self, key: &str) -> Option<&str> {
        self.get("Service", key)
    }

    fn expect(&self, key: &str, want: &str) {
        assert_eq!(
            self.service(key),
            Some(want),
            "{}: [Service] {key}= should be {want}",
            self.name
        );
    }

    /// Whitespace-separated words of every assignment of a list setting.
    fn words(&self, section: &str, key: &str) -> Vec<String> {
        self.all(section, key)
            .iter()
            .flat_map(|v| v.split_whitespace())
            .map(str::to_owned)
            .collect()
    }
}

fn is_true(v: &str) -> bool {
    matches!(
        v.to_ascii_lowercase().as_str(),
        "1" | "yes" | "y" | "true" | "t" | "on"
    )
}

/// A systemd time span in seconds: `15min`, `30s`, `1h 30min`, `90` (seconds).
fn timespan_s(v: &str) -> f64 {
    let mut total = 0.0;
    for word in v.split_whitespace() {
        let split = word
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(word.len());
        let (num, unit) = word.split_at(split);
        let num: f64 = num
            .parse()
            .unwrap_or_else(|_| panic!("bad time span {v:?}"));
        let scale = match unit {
            "" | "s" | "sec" | "second" | "seconds" => 1.0,
            "ms" | "msec" => 1e-3,
            "us" | "usec" => 1e-6,
            "m" | "min" | "minute" | "minutes" => 60.0,
            "h" | "hr" | "hour" | "hours" => 3600.0,
            "d" | "day" | "days" => 86_400.0,
            _ => panic!("unknown time unit in {v:?}"),
        };
        total += num * scale;
    }
    total
}

/// The shipped configuration, `config/imu-dumper.toml`.
fn shipped_config() -> toml::Table {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/imu-dumper.toml");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.parse()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `output.fallback_dir` of the shipped configuration: the folder the service's fallback needs.
fn fallback_dir() -> String {
    shipped_config()
        .get("output")
        .and_then(|o| o.get("fallback_dir"))
        .and_then(|v| v.as_str())
        .expect("the shipped config sets output.fallback_dir")
        .to_owned()
}

/// `port.wait_device` of the shipped configuration, `config/imu-dumper.toml` (the built-in
/// default, 0, when the key is left out).
fn wait_device() -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/imu-dumper.toml");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc: toml::Table = text
        .parse()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    doc.get("port")
        .and_then(|p| p.get("wait_device"))
        .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
        .unwrap_or(0.0)
}

/// `port.lock_dir` of the shipped configuration, or the built-in default when the file leaves
/// it unset: the folder the service must be able to write its port lock into.
fn lock_dir() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/imu-dumper.toml");
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let doc: toml::Table = text
        .parse()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    doc.get("port")
        .and_then(|p| p.get("lock_dir"))
        .and_then(|v| v.as_str())
        .unwrap_or(imu_dumper::serial::lock::DEFAULT_LOCK_DIR)
        .to_owned()
}

fn check_settings(unit: &Unit) {
    let name = &unit.name;

    // The notify protocol: READY=1 after the first sample, WATCHDOG=1 from the supervisor.
    unit.expect("Type", "notify");
    unit.expect("NotifyAccess", "main");
    assert!(unit
        .service("WatchdogSec")
        .is_some_and(|v| timespan_s(v) > 0.0));
    // A watchdog stop must still flush and calibrate.
    unit.expect("WatchdogSignal", "SIGTERM");
    unit.expect("KillSignal", "SIGTERM");

    // ExecStart runs `record` on the shipped config path.
    let exec = unit.all("Service", "ExecStart");
    assert_eq!(exec.len(), 1, "{name}: one ExecStart= expected: {exec:?}");
    let argv: Vec<&str> = exec[0].split_whitespace().collect();
    assert_eq!(argv[0], unit.bin, "{name}: ExecStart binary");
    assert_eq!(
        argv.get(1),
        Some(&"record"),
        "{name}: ExecStart must run `record`"
    );
    assert!(
        argv.windows(2)
            .any(|w| w == ["--config", "/etc/imu-dumper/config.toml"]),
        "{name}: ExecStart must read /etc/imu-dumper/config.toml: {argv:?}"
    );

    // Boot never waits for the IMU: the shipped config waits for the device as long as it
    // takes (so the unit does not fail while the IMU is away), READY=1 comes before that wait,
    // and the start timeout bounds only the set-up. No ordering after multi-user.target, which
    // would not keep the start job out of the boot transaction anyway.
    let wait = wait_device();
    assert!(
        wait.is_infinite(),
        "{name}: the shipped port.wait_device must be inf, not {wait} s: a finite wait ends in \
         exit 69 and a degraded system on a boot without the IMU"
    );
    let start = timespan_s(unit.service("TimeoutStartSec").expect("TimeoutStartSec"));
    assert!(
        (60.0..=900.0).contains(&start),
        "{name}: TimeoutStartSec {start} s bounds the set-up before READY=1"
    );
    assert!(
        !unit
            .words("Unit", "After")
            .iter()
            .any(|u| u == "multi-user.target"),
        "{name}: After=multi-user.target does not keep the boot from waiting for a start job"
    );
    let stop = timespan_s(unit.service("TimeoutStopSec").expect("TimeoutStopSec"));
    assert!(
        (20.0..=300.0).contains(&stop),
        "{name}: TimeoutStopSec {stop} s"
    );

    // Restart restartable failures only.
    unit.expect("Restart", "on-failure");
    let prevent = unit.words("Service", "RestartPreventExitStatus");
    // sysexits codes: 64 usage, 65 data, 69 device never appeared, 73 written to the fallback
    // folder (move it first), 74 samples lost (fix the storage first), 78 configuration. A
    // restart would only start the next session on the same fault.
    for code in ["2", "64", "65", "69", "73", "74", "78", "130"] {
        assert!(
            prevent.iter().any(|c| c == code),
            "{name}: exit {code} must not restart: {prevent:?}"
        );
    }
    assert!(
        !prevent.iter().any(|c| c == "1"),
        "{name}: exit 1 must restart"
    );
    // Exit 75, port busy: the other recorder or serial monitor may end, so a later attempt is
    // worth it; the unit says so where a reader of the restart policy looks.
    assert!(
        !prevent.iter().any(|c| c == "75"),
        "{name}: exit 75 (port busy) must restart: {prevent:?}"
    );
    // The comments as one text, so that the wrapping of the lines does not matter.
    let comments = unit
        .text
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix('#'))
        .map(str::trim)
        .collect::<Vec<_>>()
        .join(" ");
    assert!(
        comments.contains("Exit 75/TEMPFAIL (port busy")
            && comments
                .contains("restarted on purpose and must stay out of RestartPreventExitStatus="),
        "{name}: a comment must state that exit 75 (port busy) is restarted on purpose"
    );
    assert!(unit.get("Unit", "StartLimitIntervalSec").is_some());
    assert!(unit.get("Unit", "StartLimitBurst").is_some());

    // Identity: the static user, dialout for the tty, a state directory the group can read.
    unit.expect("User", "imu-dumper");
    unit.expect("Group", "imu-dumper");
    assert!(
        !unit.service("DynamicUser").is_some_and(is_true),
        "{name}: DynamicUser= would hide the results under /var/lib/private"
    );
    assert!(
        unit.words("Service", "SupplementaryGroups")
            .iter()
            .any(|g| g == "dialout"),
        "{name}: SupplementaryGroups= must contain dialout"
    );
    unit.expect("StateDirectoryMode", "0750");
    unit.expect("UMask", "0027");
    // ProtectSystem=strict: the fallback folder must be writable, and must outlive the unit (a
    // RuntimeDirectory= is removed at stop, /dev/shm emptied by RemoveIPC=).
    let fallback = fallback_dir();
    assert!(
        unit.words("Service", "ReadWritePaths")
            .iter()
            .any(|p| p.trim_start_matches('-') == fallback),
        "{name}: ReadWritePaths= must contain the fallback folder {fallback}"
    );
    let runtime: Vec<String> = unit
        .words("Service", "RuntimeDirectory")
        .iter()
        .map(|d| format!("/run/{d}"))
        .collect();
    assert!(
        !fallback.starts_with("/dev/shm")
            && !runtime.iter().any(|r| fallback.starts_with(r.as_str())),
        "{name}: the fallback must outlive the unit (not in {runtime:?})"
    );
    // The watch socket's folder: one per instance under /run/imu-dumper, open to the group.
    assert!(
        matches!(runtime.as_slice(), [r] if r.starts_with("/run/imu-dumper/")),
        "{name}: RuntimeDirectory= must be one folder below imu-dumper/: {runtime:?}"
    );
    unit.expect("RuntimeDirectoryMode", "0750");

    // Devices: never PrivateDevices (no /dev/ttyUSB* then), a closed device policy that lets
    // the serial drivers through read-write.
    assert!(
        !unit.service("PrivateDevices").is_some_and(is_true),
        "{name}: PrivateDevices= hides the serial devices"
    );
    unit.expect("DevicePolicy", "closed");
    let allow: Vec<(&str, &str)> = unit
        .all("Service", "DeviceAllow")
        .into_iter()
        .map(|v| {
            let mut w = v.split_whitespace();
            let dev = w.next().unwrap_or("");
            (dev, w.next().unwrap_or("rwm"))
        })
        .collect();
    // ttyUSB and ttyACM by name and, for drivers loaded only when the adapter is plugged in
    // after the unit started, by their fixed majors (188, 166).
    for dev in ["char-ttyUSB", "char-ttyACM", "char-188", "char-166"] {
        assert!(
            allow
                .iter()
                .any(|(d, acc)| *d == dev && acc.contains('r') && acc.contains('w')),
            "{name}: DeviceAllow={dev} rw missing: {allow:?}"
        );
    }
    for (dev, acc) in &allow {
        assert!(
            dev.starts_with("char-") && !acc.contains('m') && !dev.contains('*'),
            "{name}: DeviceAllow={dev} {acc}: only serial character devices, no mknod"
        );
    }

    // No network: the notify socket is AF_UNIX.
    unit.expect("RestrictAddressFamilies", "AF_UNIX");
    unit.expect("PrivateNetwork", "yes");
    unit.expect("ProtectSystem", "strict");
    // ProtectSystem=strict makes /run read-only: the port lock's folder must be writable.
    let lock_dir = lock_dir();
    let rw = unit.words("Service", "ReadWritePaths");
    assert!(
        rw.iter()
            .any(|p| p.trim_start_matches(['-', '+']) == lock_dir),
        "{name}: ReadWritePaths= must contain the lock folder {lock_dir}: {rw:?}"
    );
    unit.expect("NoNewPrivileges", "yes");
    assert_eq!(
        unit.all("Service", "CapabilityBoundingSet"),
        Vec::<&str>::new(),
        "{name}: no capabilities"
    );

    assert_eq!(
        unit.all("Install", "WantedBy"),
        ["multi-user.target"],
        "{name}: a session per boot"
    );
}

#[test]
fn unit_settings() {
    for variant in VARIANTS {
        let unit = Unit::load(variant, UNIT);
        check_settings(&unit);
        unit.expect("StateDirectory", "imu-dumper");
    }
}

#[test]
fn template_settings() {
    for variant in VARIANTS {
        let unit = Unit::load(variant, TEMPLATE);
        check_settings(&unit);
        unit.expect("StateDirectory", "imu-dumper/%i");
        let exec = unit.all("Service", "ExecStart");
        assert!(
            exec[0]
                .split_whitespace()
                .collect::<Vec<_>>()
                .windows(2)
                .any(|w| w == ["--port", "/dev/%I"]),
            "{}: the instance names the device: {exec:?}",
            unit.name
        );
    }
}

/// The template is the plain unit with an instance: same policy and sandbox, so a change to one
/// cannot silently miss the other.
#[test]
fn template_matches_unit() {
    // Lines that differ on purpose: the instance's device, state and runtime folders, the description
    // naming the device, and the default instance.
    let instance_specific = |e: &Entry| {
        matches!(
            e.key.as_str(),
            "ExecStart" | "StateDirectory" | "RuntimeDirectory" | "Description" | "DefaultInstance"
        )
    };
    for variant in VARIANTS {
        let plain: Vec<Entry> = Unit::load(variant, UNIT)
            .entries
            .into_iter()
            .filter(|e| !instance_specific(e))
            .collect();
        let template: Vec<Entry> = Unit::load(variant, TEMPLATE)
            .entries
            .into_iter()
            .filter(|e| !instance_specific(e))
            .collect();
        assert_eq!(plain, template, "{}", variant.dir);
    }
}

// ---------------------------------------------------------------------------------------------
// sysusers and udev
// ---------------------------------------------------------------------------------------------

/// `systemd-sysusers --root` on an empty root with the file installed where docs/service.md says:
/// the user and group exist afterwards, with the home the units' state directory uses, and the
/// user is a member of dialout.
#[test]
fn sysusers_creates_user_and_dialout_membership() {
    let root = tempfile::tempdir().expect("temp dir");
    let conf = root.path().join("usr/lib/sysusers.d");
    fs::create_dir_all(&conf).unwrap();
    fs::create_dir_all(root.path().join("etc")).unwrap();
    fs::write(conf.join("imu-dumper.conf"), read("imu-dumper.sysusers")).unwrap();
    let out = run_tool(
        "systemd-sysusers",
        [OsStr::new("--root"), root.path().as_os_str()],
    );
    assert!(out.status.success(), "systemd-sysusers: {}", text(&out));

    let passwd = fs::read_to_string(root.path().join("etc/passwd")).unwrap();
    let user: Vec<&str> = passwd
        .lines()
        .find(|l| l.starts_with("imu-dumper:"))
        .unwrap_or_else(|| panic!("no imu-dumper user in\n{passwd}"))
        .split(':')
        .collect();
    let uid: u32 = user[2].parse().unwrap();
    assert!(uid > 0 && uid < 1000, "a system user: uid {uid}");
    assert_eq!(user[5], "/var/lib/imu-dumper", "home");
    assert!(user[6].ends_with("nologin"), "no login shell: {}", user[6]);

    let group = fs::read_to_string(root.path().join("etc/group")).unwrap();
    let find = |name: &str| -> Vec<String> {
        group
            .lines()
            .find(|l| l.starts_with(&format!("{name}:")))
            .unwrap_or_else(|| panic!("no group {name} in\n{group}"))
            .split(':')
            .map(str::to_owned)
            .collect()
    };
    let own = find("imu-dumper");
    assert_eq!(own[2], user[3], "the user's primary group is imu-dumper");
    let dialout = find("dialout");
    assert!(
        dialout[3].split(',').any(|m| m == "imu-dumper"),
        "imu-dumper is a member of dialout: {dialout:?}"
    );
}

/// The tmpfiles.d file creates the shipped config's fallback folder for the service's user:
/// `systemd-sysusers` then `systemd-tmpfiles --create` on a scratch root.
#[test]
fn tmpfiles_creates_the_fallback_folder_for_the_service_user() {
    let root = tempfile::tempdir().expect("temp dir");
    let sysusers = root.path().join("usr/lib/sysusers.d");
    let tmpfiles = root.path().join("usr/lib/tmpfiles.d");
    fs::create_dir_all(&sysusers).unwrap();
    fs::create_dir_all(&tmpfiles).unwrap();
    fs::create_dir_all(root.path().join("etc")).unwrap();
    fs::write(
        sysusers.join("imu-dumper.conf"),
        read("imu-dumper.sysusers"),
    )
    .unwrap();
    fs::write(
        tmpfiles.join("imu-dumper.conf"),
        read("imu-dumper.tmpfiles"),
    )
    .unwrap();
    let out = run_tool(
        "systemd-sysusers",
        [OsStr::new("--root"), root.path().as_os_str()],
    );
    assert!(out.status.success(), "systemd-sysusers: {}", text(&out));
    let out = run_tool(
        "systemd-tmpfiles",
        [
            OsStr::new("--create"),
            OsStr::new("--root"),
            root.path().as_os_str(),
        ],
    );
    assert!(out.status.success(), "systemd-tmpfiles: {}", text(&out));

    let fallback = fallback_dir();
    let dir = root.path().join(fallback.trim_start_matches('/'));
    let meta = fs::metadata(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    assert!(meta.is_dir());
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    assert_eq!(meta.permissions().mode() & 0o7777, 0o750);
    let passwd = fs::read_to_string(root.path().join("etc/passwd")).unwrap();
    let uid: u32 = passwd
        .lines()
        .find(|l| l.starts_with("imu-dumper:"))
        .and_then(|l| l.split(':').nth(2))
        .and_then(|u| u.parse().ok())
        .expect("imu-dumper uid");
    assert_eq!(meta.uid(), uid, "owned by the service user");
    assert!(
        fallback.starts_with("/run/"),
        "a RAM file system, not the disk that filled up: {fallback}"
    );
}

/// The udev rule gives the device the name the template's default instance and the shipped
/// config use, with the ownership SupplementaryGroups=dialout relies on.
#[test]
fn udev_rule_names_the_device() {
    let text = read("99-imu-dumper.rules");
    let rules: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .collect();
    assert_eq!(rules.len(), 1, "one example rule: {rules:?}");
    let keys: Vec<&str> = rules[0].split(", ").map(str::trim).collect();
    for want in [
        r#"SUBSYSTEM=="tty""#,
        r#"SYMLINK+="imu0""#,
        r#"GROUP="dialout""#,
        r#"MODE="0660""#,
        r#"TAG+="systemd""#,
        r#"ENV{ID_MM_DEVICE_IGNORE}="1""#,
        // Plugging the adapter in starts the unit that records /dev/imu0 (the shipped config's
        // port), a no-op when it already runs and waits for the device.
        r#"ENV{SYSTEMD_WANTS}+="imu-dumper.service""#,
    ] {
        assert!(keys.contains(&want), "{want} missing in {keys:?}");
    }
    for attr in ["ATTRS{idVendor}==", "ATTRS{idProduct}==", "ATTRS{serial}=="] {
        assert!(
            keys.iter().any(|k| k.starts_with(attr)),
            "{attr} match missing in {keys:?}"
        );
    }
    // The template's default instance is the device the rule creates.
    assert_eq!(
        Unit::load(SOURCE, TEMPLATE).get("Install", "DefaultInstance"),
        Some("imu0")
    );
}

/// The unit a rule for another name wants is the template's instance for that name, spelled as
/// systemd spells it (`systemd-escape --template`, the real program): the instance unescapes to
/// the device name, which is what `--port /dev/%I` opens.
#[test]
fn udev_rule_wants_the_instance_systemd_escape_names() {
    use imu_dumper::serial::ports::service_for;
    assert_eq!(service_for("imu0"), "imu-dumper.service");
    for name in ["imu1", "imu_left", "imu-left", "imu.a-b"] {
        let out = Command::new("systemd-escape")
            .args(["--template", "imu-dumper@.service", name])
            .output()
            .expect("systemd-escape (package systemd)");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let want = String::from_utf8_lossy(&out.stdout).trim().to_owned();
        assert_eq!(service_for(name), want, "{name}");
    }
}
