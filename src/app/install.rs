//! What installing on a robot PC needs from the binary itself: `udev-rule` (the rule that gives
//! the IMU's adapter a stable name), `completions` (shell completions from the clap
//! definitions) and `man` (the man pages the Debian package ships, written into a folder). The
//! rule and the completions are these commands' output, so they go to stdout.
//!
//! `udev-rule` reads `/sys` and `/dev`; the tests point it at a fake tree with the environment
//! variables `IMU_DUMPER_SYSFS_ROOT` and `IMU_DUMPER_DEV_ROOT` (not options, so that they stay
//! out of the help, the man pages and the completions).

use std::fs;
use std::io::{self, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::CommandFactory;

use imu_dumper::serial::ports::udev_rule_in;

use super::args::{Cli, CompletionsArgs, ManArgs, UdevRuleArgs};

/// `imu-dumper udev-rule`: the rule for the adapter at `--port`, on stdout.
pub fn udev_rule(a: &UdevRuleArgs) -> Result<()> {
    let root = |var: &str, default: &str| {
        std::env::var_os(var).map_or_else(|| PathBuf::from(default), PathBuf::from)
    };
    let sys_root = root("IMU_DUMPER_SYSFS_ROOT", "/sys");
    let dev_root = root("IMU_DUMPER_DEV_ROOT", "/dev");
    let by_id = dev_root.join("serial").join("by-id");
    let rule = udev_rule_in(&a.port, &a.name, &sys_root, &dev_root, &by_id)?;
    let mut out = io::stdout().lock();
    out.write_all(rule.as_bytes())
        .and_then(|()| out.flush())
        .context("writing the rule to stdout")?;
    Ok(())
}

/// `imu-dumper completions SHELL`: the completion script, on stdout.
pub fn completions(a: &CompletionsArgs) -> Result<()> {
    let mut cmd = Cli::command();
    let mut out = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, "imu-dumper", &mut out);
    let mut stdout = io::stdout().lock();
    stdout
        .write_all(&out)
        .and_then(|()| stdout.flush())
        .context("writing the completions to stdout")?;
    Ok(())
}

/// `imu-dumper man --out-dir DIR`: `imu-dumper.1` and `imu-dumper-<command>.1` for every
/// command. The pages carry the package version without the commit, so they
/// stay the same from one commit to the next (tests/generated.rs compares them with the
/// committed copies in packaging/man/).
pub fn man_pages(a: &ManArgs) -> Result<()> {
    fs::create_dir_all(&a.out_dir).with_context(|| format!("creating {}", a.out_dir.display()))?;
    let cmd = Cli::command().version(env!("CARGO_PKG_VERSION"));
    clap_mangen::generate_to(cmd, &a.out_dir)
        .with_context(|| format!("writing the man pages into {}", a.out_dir.display()))?;
    Ok(())
}
