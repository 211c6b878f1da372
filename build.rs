//! Build script: the git commit the binary is built from, for `imu-dumper --version`.
//!
//! Sets `IMU_DUMPER_COMMIT` for the crate: `$IMU_DUMPER_COMMIT` when the builder sets it (a
//! distribution building from a tarball that knows its commit), else `git rev-parse --short
//! HEAD` when this package is the top of a git checkout, else `unknown` (a crates.io tarball,
//! or a source tree without git). The script reruns when HEAD moves (a commit, a checkout) so
//! the commit stays right without a clean build.

use std::path::{Path, PathBuf};
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-env-changed=IMU_DUMPER_COMMIT");
    let commit = match std::env::var("IMU_DUMPER_COMMIT") {
        Ok(c) if !c.trim().is_empty() => c.trim().to_owned(),
        _ => git_commit().unwrap_or_else(|| "unknown".to_owned()),
    };
    println!("cargo:rustc-env=IMU_DUMPER_COMMIT={commit}");
}

/// Runs git in the package folder; its trimmed stdout when it succeeds.
fn git(args: &[&str]) -> Option<String> {
    let dir = std::env::var_os("CARGO_MANIFEST_DIR")?;
    let out = Command::new("git")
        .args(args)
        .current_dir(&dir)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?.trim().to_owned();
    (!text.is_empty()).then_some(text)
}

/// The short commit of HEAD, when the package folder is the top of a git work tree (not a
/// tarball unpacked somewhere inside another repository), with the files whose change moves
/// HEAD registered for a rerun.
fn git_commit() -> Option<String> {
    let manifest_dir = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR")?);
    let top = PathBuf::from(git(&["rev-parse", "--show-toplevel"])?);
    if !same_dir(&top, &manifest_dir) {
        return None;
    }
    // A linked work tree keeps HEAD in its own git dir and the branch refs in the common one.
    let git_dir = absolute(&manifest_dir, &git(&["rev-parse", "--git-dir"])?);
    let common_dir = absolute(&manifest_dir, &git(&["rev-parse", "--git-common-dir"])?);
    // Only files that exist: Cargo would rerun the script (and rebuild the crate) on every
    // build for a missing one. A branch ref lives either in its own file or in packed-refs.
    let mut watched = vec![git_dir.join("HEAD"), common_dir.join("packed-refs")];
    if let Some(head_ref) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watched.push(common_dir.join(head_ref));
    }
    for path in watched.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }
    git(&["rev-parse", "--short", "HEAD"])
}

fn absolute(base: &Path, path: &str) -> PathBuf {
    let path = Path::new(path);
    if path.is_absolute() {
        path.to_path_buf()
    } else {
        base.join(path)
    }
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}
