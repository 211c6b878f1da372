//! The configuration file of `record` and `check-config`, through the real binary. Every run
//! names its file (or `/dev/null`) so that the machine's /etc/imu-dumper/config.toml never
//! matters.

use std::io::Write;
use std::path::Path;
use std::process::Command;

/// EX_CONFIG: the configuration file cannot be read or used (src/app/errors.rs).
const EXIT_CONFIG: i32 = 78;
/// EX_USAGE: an option value that cannot be used, whatever the file says.
const EXIT_USAGE: i32 = 64;

struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

fn imu_dumper(args: &[&str], config_env: Option<&Path>) -> Run {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_imu-dumper"));
    cmd.args(args)
        .env("NO_COLOR", "1")
        .env_remove("RUST_LOG")
        .env_remove("STATE_DIRECTORY")
        .env_remove("NOTIFY_SOCKET");
    match config_env {
        Some(p) => cmd.env("IMU_DUMPER_CONFIG", p),
        None => cmd.env("IMU_DUMPER_CONFIG", "/dev/null"),
    };
    let out = cmd.output().expect("run imu-dumper");
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

fn config_file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new()
        .suffix(".toml")
        .tempfile()
        .expect("temp file");
    f.write_all(text.as_bytes()).expect("write the config");
    f
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("UTF-8 temp path")
}

#[test]
fn check_config_accepts_the_shipped_file_and_prints_its_service_values() {
    let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/config/imu-dumper.toml");
    let r = imu_dumper(&["check-config", shipped], None);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout.starts_with(&format!("# {shipped}: valid\n")),
        "{}",
        r.stdout
    );
    for line in [
        "path = \"/dev/imu0\"",
        "wait_device = inf",
        "auto_stop = true",
        "recover = \"auto\"",
        "plot = \"acc_norm.svg\"",
        "baud = 115200",
        "# nominal_1g_norm = (unset)",
        "# sessions_dir = (unset)",
    ] {
        assert!(r.stdout.contains(line), "missing `{line}` in\n{}", r.stdout);
    }
}

#[test]
fn check_config_without_a_file_argument_reads_imu_dumper_config() {
    let f = config_file("[port]\nbaud = 9600\n[calibration]\ng_mag = 9.81\n");
    let r = imu_dumper(&["check-config"], Some(f.path()));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stdout.contains(path_str(f.path())), "{}", r.stdout);
    assert!(r.stdout.contains("\nbaud = 9600\n"), "{}", r.stdout);
    assert!(r.stdout.contains("\ng_mag = 9.81\n"), "{}", r.stdout);
}

#[test]
fn an_unknown_key_is_a_config_error_naming_the_file_the_key_and_the_line() {
    let f = config_file("[port]\nbaud = 9600\nbad_key = 1\n");
    let p = path_str(f.path());
    for r in [
        imu_dumper(&["check-config", p], None),
        // `record` checks its file before anything else: no port is opened.
        imu_dumper(
            &["record", "--port", "/dev/nonexistent-imu"],
            Some(f.path()),
        ),
        imu_dumper(&["record", "--config", p], None),
    ] {
        assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
        assert!(r.stderr.contains(p), "{}", r.stderr);
        assert!(r.stderr.contains("line 3"), "{}", r.stderr);
        assert!(r.stderr.contains("unknown field `bad_key`"), "{}", r.stderr);
        assert!(!r.stderr.contains("nonexistent-imu"), "{}", r.stderr);
    }
}

#[test]
fn a_wrong_type_names_the_line() {
    let f = config_file("# serial\n[port]\nbaud = \"fast\"\n");
    let r = imu_dumper(&["check-config", path_str(f.path())], None);
    assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
    assert!(r.stderr.contains(path_str(f.path())), "{}", r.stderr);
    assert!(r.stderr.contains("line 3, column 8"), "{}", r.stderr);
    assert!(
        r.stderr.contains("invalid type: string \"fast\""),
        "{}",
        r.stderr
    );
}

#[test]
fn check_config_rejects_values_that_are_parsed_later() {
    for (text, says) in [
        ("[port]\nparity = \"mark\"\n", "invalid parity `mark`"),
        ("[port]\nflow = \"rts\"\n", "invalid flow control `rts`"),
        ("[port]\nstop_bits = 3\n", "invalid stop bits `3`"),
        ("[wire]\ntime_unit = \"min\"\n", "unknown time unit `min`"),
        ("[wire]\ncolumns = \"t,ax,ay,az,gx,gy\"\n", "gz"),
        ("[log]\nlevel = \"loud\"\n", "unknown log level `loud`"),
        (
            "[calibration]\nwin_n_samples = 10\n",
            "win_n_samples must be odd",
        ),
    ] {
        let f = config_file(text);
        let r = imu_dumper(&["check-config", path_str(f.path())], None);
        assert_eq!(r.code, Some(EXIT_CONFIG), "{text}: {}", r.stderr);
        assert!(r.stderr.contains(says), "{text}: {}", r.stderr);
        assert!(
            r.stderr.contains(path_str(f.path())),
            "{text}: {}",
            r.stderr
        );
    }
}

#[test]
fn a_missing_explicit_file_is_a_config_error() {
    let dir = tempfile::tempdir().expect("temp dir");
    let missing = dir.path().join("nope.toml");
    let r = imu_dumper(&["record", "--config", path_str(&missing)], None);
    assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
    assert!(r.stderr.contains(path_str(&missing)), "{}", r.stderr);
    let r = imu_dumper(&["check-config"], Some(&missing));
    assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
}

#[test]
fn record_logs_at_the_level_of_its_file_unless_the_command_line_says_otherwise() {
    // No port anywhere: `record` stops right after logging which file it read.
    let f = config_file("[log]\nlevel = \"debug\"\n");
    let r = imu_dumper(&["record"], Some(f.path()));
    assert_ne!(r.code, Some(0));
    let read = format!("configuration file {}", path_str(f.path()));
    assert!(r.stderr.contains(&read), "{}", r.stderr);
    let r = imu_dumper(&["record", "--log-level", "info"], Some(f.path()));
    assert_ne!(r.code, Some(0));
    assert!(!r.stderr.contains(&read), "{}", r.stderr);
}

#[test]
fn an_unusable_option_is_a_usage_error_and_a_file_value_a_config_error() {
    let good = config_file("[port]\nbaud = 9600\n");
    // Parses, but the merged settings are invalid (checked after the merge).
    let bad = config_file("[calibration]\ng_mag = -1.0\n");
    // The command line by itself is at fault: 64, with or without a file, whatever it says.
    for (args, file) in [
        (&["record", "--parity", "mark"][..], None),
        (&["record", "--parity", "mark"][..], Some(good.path())),
        (&["record", "--poses", "0"][..], Some(bad.path())),
    ] {
        let r = imu_dumper(args, file);
        assert_eq!(r.code, Some(EXIT_USAGE), "{args:?}: {}", r.stderr);
        let option = args[1];
        assert!(r.stderr.contains(option), "{args:?}: {}", r.stderr);
        assert!(
            r.stderr.contains("invalid settings"),
            "{args:?}: {}",
            r.stderr
        );
    }
    // The file's value is at fault: 78, from `record` and from `check-config`.
    for r in [
        imu_dumper(&["record"], Some(bad.path())),
        imu_dumper(&["check-config", path_str(bad.path())], None),
    ] {
        assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
        assert!(r.stderr.contains("g_mag"), "{}", r.stderr);
        assert!(r.stderr.contains(path_str(bad.path())), "{}", r.stderr);
    }
    // A file that does not parse is reported first, even with a bad option beside it.
    let broken = config_file("[port]\nparity = \"mark\"\n");
    let r = imu_dumper(&["record", "--poses", "0"], Some(broken.path()));
    assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
    assert!(r.stderr.contains("invalid parity `mark`"), "{}", r.stderr);
    assert!(r.stderr.contains("line 2"), "{}", r.stderr);
}

#[test]
fn a_bad_magnetometer_file_names_the_file_the_key_and_the_line() {
    let f =
        config_file("[output]\nacc_file = \"a.txt\"\ngyr_file = \"g.txt\"\nmag_file = \"out/\"\n");
    let p = path_str(f.path());
    for r in [
        imu_dumper(&["check-config", p], None),
        imu_dumper(
            &["record", "--port", "/dev/nonexistent-imu"],
            Some(f.path()),
        ),
    ] {
        assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
        assert!(r.stderr.contains(p), "{}", r.stderr);
        assert!(r.stderr.contains("line 4, column 12"), "{}", r.stderr);
        assert!(
            r.stderr.contains("`out/` names a folder, not a file"),
            "{}",
            r.stderr
        );
    }
    // A valid one is rendered back; the same file as the gyroscope's is refused.
    let ok = config_file("[output]\nmag_file = \"/data/compass.txt\"\n");
    let r = imu_dumper(&["check-config", path_str(ok.path())], None);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(
        r.stdout.contains("\nmag_file = \"/data/compass.txt\"\n"),
        "{}",
        r.stdout
    );
    let same = config_file("[output]\nacc_file = \"a\"\ngyr_file = \"g\"\nmag_file = \"g\"\n");
    let r = imu_dumper(&["check-config", path_str(same.path())], None);
    assert_eq!(r.code, Some(EXIT_CONFIG), "{}", r.stderr);
    assert!(
        r.stderr.contains("output.mag_file (--mag-file)"),
        "{}",
        r.stderr
    );
}
