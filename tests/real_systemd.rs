//! The service under a real systemd: the Debian package installed with apt in a minimal Debian
//! tree booted with `systemd-nspawn`, a simulated IMU on a pseudo-terminal linked as
//! `/dev/imu0`, and what systemd and the files show in each scenario a robot meets: a boot
//! without the IMU, the IMU's arrival, a full session to auto-stop, `systemctl stop`, a
//! `kill -s KILL` and the recovery at the next start, the watchdog, unplug and replug (also in
//! the initial still period), a busy port, an IMU that sends nothing decodable, `dpkg -r`
//! during a session and `dpkg -P`.
//!
//! It needs root, `debootstrap`, `systemd-nspawn` and `nsenter`, and the package: it runs only
//! when `IMU_DUMPER_DEB` names the `.deb` that `cargo deb` built (`.ci/run` does that). Without
//! it, or elsewhere without root, it says why and passes; with `CI=true` a tree that cannot be
//! built or booted fails.
//!
//! There is no udev in the container and a pseudo-terminal makes no uevent: where the design
//! relies on udev (the rule's `ENV{SYSTEMD_WANTS}`), the test starts the unit the rule wants
//! (tests/systemd_units.rs checks the rule's text). The booted units are the shipped ones; the
//! one drop-in shortens `WatchdogSec=` and `RestartSec=` for time, and the configuration's
//! initial still period is 30 s instead of 50 (the simulated sessions hold still for 50 s, so a
//! recorder that joins late still finds one). Bounds are generous (no timed assertions); the
//! times measured are printed.
//!
//! The minimal tree is cached in `IMU_DUMPER_NSPAWN_CACHE` (default
//! `/var/cache/imu-dumper-test/<suite>-minbase`), built once by debootstrap from the archive apt
//! is configured with; each run boots a fresh copy and removes it, and the empty cgroups nspawn
//! leaves, at the end.

use std::collections::BTreeSet;
use std::fs;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Packages of the tree beside minbase: systemd as PID 1, and what `systemctl` and apt use.
const INCLUDE: &str = "systemd,dbus,systemd-sysv,udev";
/// What the boot must not wait for, and the watchdog's interval in the test's drop-in.
const WATCHDOG_S: u64 = 6;
const DROP_IN: &str = "[Service]\nWatchdogSec=6s\nRestartSec=2s\n";
const UNIT: &str = "imu-dumper.service";
/// The simulated IMU of the third boot: started before the service, as its user, and linked as
/// /dev/imu0 by [`BOOT_SIM_LINK`] once its pseudo-terminal exists (ExecStartPost= ends before
/// the service starts).
const BOOT_SIM: &str = "[Unit]
Before=imu-dumper.service
[Service]
User=imu-dumper
ExecStart=/usr/bin/imu-dumper simulate --pty --rate 100 --seed 12 --speed 1
ExecStartPost=+/usr/local/sbin/imu-sim-link
[Install]
WantedBy=multi-user.target
";
const BOOT_SIM_LINK: &str = "#!/bin/sh
for i in $(seq 100); do
    p=$(journalctl -u imu-sim-boot -o cat | grep -m1 '^/dev/pts/')
    if [ -n \"$p\" ]; then ln -sfn \"$p\" /dev/imu0; exit 0; fi
    sleep 0.1
done
exit 1
";
const STATE: &str = "/var/lib/imu-dumper";
/// The services' runtime directories: the watch sockets.
const RUN: &str = "/run/imu-dumper";

/// `imu-dumper watch` on a terminal of the host's tmux, run inside the container: what a person
/// sees over SSH. `None` (and said) without tmux on the host.
struct HostTmux {
    socket: String,
}

impl HostTmux {
    fn start(c: &Container, command: &str) -> Option<HostTmux> {
        if !have("tmux") {
            eprintln!("no tmux on the host: the watcher's screen is not captured");
            return None;
        }
        let t = HostTmux {
            socket: format!("imu-dumper-ci-{}", std::process::id()),
        };
        let line = format!(
            "nsenter -t {} -a -- /bin/sh -c {}; sleep 600",
            c.leader,
            shell_quote(command)
        );
        let out = run(Command::new("tmux").args([
            "-L",
            &t.socket,
            "new-session",
            "-d",
            "-x",
            "100",
            "-y",
            "40",
            &line,
        ]));
        assert!(out.status.success(), "tmux: {}", text(&out.stderr));
        Some(t)
    }

    fn screen(&self) -> String {
        let out = run(Command::new("tmux").args(["-L", &self.socket, "capture-pane", "-p"]));
        text(&out.stdout)
    }

    fn wait_for(&self, needle: &str) -> String {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let s = self.screen();
            if s.contains(needle) || Instant::now() > deadline {
                assert!(
                    s.contains(needle),
                    "no {needle:?} on the watcher's screen:\n{s}"
                );
                return s;
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for HostTmux {
    fn drop(&mut self) {
        let _ = Command::new("tmux")
            .args(["-L", &self.socket, "kill-server"])
            .output();
    }
}

fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// Why the test cannot run here: fails under CI, passes with the reason elsewhere.
fn unavailable(why: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("real systemd scenarios cannot run under CI: {why}");
    }
    eprintln!("skipped: {why}");
}

fn run(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("running {cmd:?}: {e}"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).trim().to_owned()
}

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The suite and the archive apt is configured with (deb822 `.sources` or `sources.list`).
fn archive() -> Option<(String, String)> {
    let os = fs::read_to_string("/etc/os-release").ok()?;
    let suite = os
        .lines()
        .find_map(|l| l.strip_prefix("VERSION_CODENAME="))?
        .trim_matches('"')
        .to_owned();
    let mut files = vec![PathBuf::from("/etc/apt/sources.list")];
    if let Ok(dir) = fs::read_dir("/etc/apt/sources.list.d") {
        let mut listed: Vec<PathBuf> = dir
            .filter_map(Result::ok)
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "list" || x == "sources"))
            .collect();
        listed.sort();
        files.extend(listed);
    }
    for f in files {
        let Ok(t) = fs::read_to_string(&f) else {
            continue;
        };
        let uri = t.lines().map(str::trim).find_map(|l| {
            if let Some(u) = l.strip_prefix("URIs:") {
                return u.split_whitespace().next();
            }
            let mut w = l.split_whitespace();
            (w.next() == Some("deb")).then(|| w.find(|x| x.contains("://")))?
        });
        if let Some(u) = uri.filter(|u| !u.contains("security")) {
            return Some((suite, u.to_owned()));
        }
    }
    None
}

/// The cached minimal tree, built by debootstrap when missing (into a temporary folder, renamed
/// when complete, so an interrupted build is never taken for a tree).
fn base_tree() -> Result<PathBuf, String> {
    let (suite, mirror) = archive().ok_or("no Debian archive in apt's sources")?;
    let dir = std::env::var_os("IMU_DUMPER_NSPAWN_CACHE").map_or_else(
        || PathBuf::from(format!("/var/cache/imu-dumper-test/{suite}-minbase")),
        PathBuf::from,
    );
    if dir.join("usr/lib/systemd/systemd").exists() || dir.join("lib/systemd/systemd").exists() {
        return Ok(dir);
    }
    let tmp = dir.with_extension("partial");
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(tmp.parent().unwrap_or(Path::new("/")))
        .map_err(|e| format!("{}: {e}", dir.display()))?;
    let t = Instant::now();
    let out = run(Command::new("debootstrap")
        .arg("--variant=minbase")
        .arg(format!("--include={INCLUDE}"))
        .args([&suite, &tmp.display().to_string(), &mirror]));
    if !out.status.success() {
        return Err(format!(
            "debootstrap {suite} from {mirror} failed: {}",
            text(&out.stderr)
        ));
    }
    fs::rename(&tmp, &dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    eprintln!(
        "built the {suite} tree in {:.0} s ({})",
        t.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(dir)
}

/// One booted container, powered off and removed on drop.
struct Container {
    root: PathBuf,
    name: String,
    nspawn: Child,
    leader: u32,
    /// Every STATUS= text seen, in order of first sight.
    statuses: std::cell::RefCell<Vec<String>>,
}

impl Container {
    /// Boot `root` (a tree of ours) and wait until systemd answers.
    fn boot(root: &Path, name: &str) -> Result<Container, String> {
        let log = fs::File::create(root.with_extension("console.log"))
            .map_err(|e| format!("console log: {e}"))?;
        let t = Instant::now();
        let nspawn = Command::new("systemd-nspawn")
            .env("SYSTEMD_NSPAWN_UNIFIED_HIERARCHY", "1")
            .arg("-D")
            .arg(root)
            .args([
                "-b",
                "-M",
                name,
                "--register=no",
                "--keep-unit",
                "--console=read-only",
                "--private-network",
                "--capability=CAP_BPF,CAP_NET_ADMIN",
                "--system-call-filter=bpf",
            ])
            .stdin(Stdio::null())
            .stdout(log.try_clone().map_err(|e| e.to_string())?)
            .stderr(log)
            .spawn()
            .map_err(|e| format!("systemd-nspawn: {e}"))?;
        let pid = nspawn.id();
        let mut c = Container {
            root: root.to_path_buf(),
            name: name.to_owned(),
            nspawn,
            leader: 0,
            statuses: Default::default(),
        };
        while t.elapsed() < Duration::from_secs(60) {
            if let Ok(Some(st)) = c.nspawn.try_wait() {
                return Err(format!("systemd-nspawn exited: {st}: {}", c.console()));
            }
            let children =
                fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
            if let Some(l) = children
                .split_whitespace()
                .next()
                .and_then(|s| s.parse().ok())
            {
                c.leader = l;
                if c.sh("test -S /run/systemd/private").status.success() {
                    eprintln!(
                        "{name}: systemd answers {:.1} s after the start of nspawn",
                        t.elapsed().as_secs_f64()
                    );
                    return Ok(c);
                }
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        Err(format!("no systemd in the container: {}", c.console()))
    }

    fn console(&self) -> String {
        fs::read_to_string(self.root.with_extension("console.log")).unwrap_or_default()
    }

    /// `script` by /bin/sh inside the container.
    fn sh(&self, script: &str) -> Output {
        run(Command::new("nsenter")
            .args(["-t", &self.leader.to_string(), "-a", "--", "/bin/sh", "-c"])
            .arg(script)
            .env("SYSTEMD_COLORS", "0")
            .env("SYSTEMD_PAGER", "cat")
            .env("LC_ALL", "C"))
    }

    /// `script`'s stdout; it must succeed.
    fn ok(&self, script: &str) -> String {
        let out = self.sh(script);
        assert!(
            out.status.success(),
            "`{script}` failed ({}):\n{}\n{}\n{}",
            out.status,
            text(&out.stdout),
            text(&out.stderr),
            self.journal_tail()
        );
        text(&out.stdout)
    }

    fn journal_tail(&self) -> String {
        text(
            &self
                .sh("journalctl -n 60 --no-pager -o short-monotonic")
                .stdout,
        )
    }

    fn show(&self, unit: &str, prop: &str) -> String {
        self.ok(&format!("systemctl show -p {prop} --value {unit}"))
    }

    /// The unit's STATUS= text now (and remembered).
    fn status(&self) -> String {
        let s = self.show(UNIT, "StatusText");
        let mut seen = self.statuses.borrow_mut();
        if !s.is_empty() && !seen.contains(&s) {
            seen.push(s.clone());
        }
        s
    }

    /// Poll `f` every 200 ms until it gives a value; panics with the journal after `limit`.
    fn wait<T>(&self, what: &str, limit: Duration, mut f: impl FnMut() -> Option<T>) -> T {
        let t = Instant::now();
        loop {
            if let Some(v) = f() {
                return v;
            }
            assert!(
                t.elapsed() < limit,
                "waited {limit:?} for {what}; status {:?}\n{}",
                self.status(),
                self.journal_tail()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// Wait until the unit's status contains `needle` (it must stay active meanwhile).
    fn wait_status(&self, needle: &str, limit: Duration) -> String {
        self.wait(&format!("STATUS= with {needle:?}"), limit, || {
            let s = self.status();
            s.contains(needle).then_some(s)
        })
    }

    /// Wait until the session is at pose `n` or later (STATUS= comes at most once a second, so
    /// a given pose's text may never be seen).
    fn wait_pose(&self, n: usize, limit: Duration) -> String {
        self.wait(&format!("pose {n} or later"), limit, || {
            let s = self.status();
            (pose_of(&s) >= Some(n)).then_some(s)
        })
    }

    /// Wait until the boot is over (neither starting nor initializing): the state it reached.
    fn wait_boot(&self) -> String {
        self.wait("the end of the boot", Duration::from_secs(90), || {
            let s = text(&self.sh("systemctl is-system-running").stdout);
            (!matches!(s.as_str(), "starting" | "initializing" | "")).then_some(s)
        })
    }

    fn active(&self) -> String {
        text(&self.sh(&format!("systemctl is-active {UNIT}")).stdout)
    }

    /// The unit's current (or last) invocation: its log, systemd's lines about it included.
    fn invocation_log(&self, id: &str) -> String {
        self.ok(&format!(
            "journalctl --no-pager -o cat _SYSTEMD_INVOCATION_ID={id} + INVOCATION_ID={id} + \
             USER_INVOCATION_ID={id}"
        ))
    }

    /// The simulated IMU: `simulate --pty` as the service's user (so that the service may open
    /// its pseudo-terminal), linked as /dev/imu0. `extra` goes to `simulate`.
    fn plug(&self, n: u32, speed: f64, extra: &str) -> String {
        let unit = format!("imu-sim-{n}");
        self.ok(&format!(
            "systemd-run --unit={unit} --uid=imu-dumper --gid=imu-dumper --property=KillSignal=SIGTERM \
             /usr/bin/imu-dumper simulate --pty --rate 100 --seed {n} --speed {speed} {extra}"
        ));
        let pty = self.wait(
            "the simulated IMU's pseudo-terminal",
            Duration::from_secs(30),
            || {
                let log = text(
                    &self
                        .sh(&format!("journalctl -u {unit} -o cat --no-pager"))
                        .stdout,
                );
                log.lines()
                    .find(|l| l.starts_with("/dev/pts/"))
                    .map(str::to_owned)
            },
        );
        self.ok(&format!("ln -sfn {pty} /dev/imu0"));
        unit
    }

    /// Pull the cable: the link goes, and the simulated IMU with its pseudo-terminal.
    fn unplug(&self, sim: &str) {
        self.ok(&format!("rm -f /dev/imu0; systemctl stop {sim}"));
    }

    /// The newest session folder and the number of samples in its acc.txt.
    fn newest_session(&self) -> (String, usize) {
        let dir = self.ok(&format!("ls -1d {STATE}/2* | sort | tail -n1"));
        let n = self
            .ok(&format!("grep -cv '^#' {dir}/acc.txt || true"))
            .parse()
            .unwrap_or(0);
        (dir, n)
    }

    fn restarts(&self) -> u32 {
        self.show(UNIT, "NRestarts").parse().unwrap_or(0)
    }

    /// `systemctl stop` of the unit; how long it took.
    fn stop(&self) -> Duration {
        let t = Instant::now();
        self.ok(&format!("systemctl stop {UNIT}"));
        t.elapsed()
    }

    fn poweroff(&mut self) {
        if self.nspawn.try_wait().ok().flatten().is_some() {
            return;
        }
        let _ = self.sh("systemctl poweroff --no-block");
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(30) {
            if self.nspawn.try_wait().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        let _ = self.nspawn.kill();
        let _ = self.nspawn.wait();
    }
}

impl Drop for Container {
    fn drop(&mut self) {
        self.poweroff();
        // nspawn leaves its empty cgroups (payload, supervisor) where it ran, and a propagation
        // folder.
        for h in ["unified", "systemd", ""] {
            for sub in ["payload", "supervisor"] {
                remove_empty_cgroups(&Path::new("/sys/fs/cgroup").join(h).join(sub));
            }
        }
        let _ = fs::remove_dir_all(Path::new("/run/systemd/nspawn/propagate").join(&self.name));
    }
}

/// Remove a cgroup folder and its children, deepest first (only empty cgroups can go).
fn remove_empty_cgroups(dir: &Path) {
    if let Ok(entries) = fs::read_dir(dir) {
        for e in entries.filter_map(Result::ok) {
            if e.file_type().is_ok_and(|t| t.is_dir()) {
                remove_empty_cgroups(&e.path());
            }
        }
        let _ = fs::remove_dir(dir);
    }
}

/// The pose a STATUS= text names ("pose 12/40: ..."), if any.
fn pose_of(status: &str) -> Option<usize> {
    status
        .split("pose ")
        .skip(1)
        .find_map(|rest| rest.split('/').next()?.parse().ok())
}

/// A fresh copy of the cached tree, removed on drop.
struct Tree(PathBuf);

impl Drop for Tree {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
        let _ = fs::remove_file(self.0.with_extension("console.log"));
    }
}

fn fresh_tree(base: &Path, deb: &Path) -> Result<Tree, String> {
    let dir = PathBuf::from(format!(
        "/var/tmp/imu-dumper-systemd-{}",
        std::process::id()
    ));
    let _ = fs::remove_dir_all(&dir);
    let out = run(Command::new("cp")
        .args(["-a", "--reflink=auto"])
        .arg(base)
        .arg(&dir));
    if !out.status.success() {
        return Err(format!("copying the tree: {}", text(&out.stderr)));
    }
    let tree = Tree(dir);
    fs::copy(deb, tree.0.join("root/imu-dumper.deb")).map_err(|e| format!("{e}"))?;
    Ok(tree)
}

/// The samples of a recording are contiguous: no step between two timestamps of acc.txt is
/// longer than `max_gap_s` (a lost sample would be one).
fn assert_contiguous(c: &Container, dir: &str, max_gap_s: f64) {
    let body = c.ok(&format!("grep -v '^#' {dir}/acc.txt"));
    let t: Vec<f64> = body
        .lines()
        .filter_map(|l| l.split_whitespace().next()?.parse().ok())
        .collect();
    assert!(t.len() > 100, "{dir}: {} samples", t.len());
    let worst = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    assert!(
        worst <= max_gap_s,
        "{dir}: a gap of {worst} s between two samples"
    );
}

#[test]
fn the_service_under_a_real_systemd() {
    let Some(deb) = std::env::var_os("IMU_DUMPER_DEB").map(PathBuf::from) else {
        eprintln!("skipped: set IMU_DUMPER_DEB to the .deb `cargo deb` built (.ci/run does)");
        return;
    };
    if !is_root() {
        return unavailable("needs root (debootstrap, systemd-nspawn)");
    }
    for tool in ["debootstrap", "systemd-nspawn", "nsenter"] {
        if !have(tool) {
            return unavailable(&format!("{tool} is not installed"));
        }
    }
    assert!(
        deb.is_file(),
        "IMU_DUMPER_DEB={}: no such file",
        deb.display()
    );
    let t_all = Instant::now();
    let base = match base_tree() {
        Ok(b) => b,
        Err(e) => return unavailable(&e),
    };
    let tree = match fresh_tree(&base, &deb) {
        Ok(t) => t,
        Err(e) => return unavailable(&e),
    };
    let name = format!("imu-dumper-ci-{}", std::process::id());

    // --- boot 1: install with apt under a running systemd, enable, power off ----------------
    {
        let mut c = match Container::boot(&tree.0, &name) {
            Ok(c) => c,
            Err(e) => return unavailable(&e),
        };
        c.ok("apt-get install -y /root/imu-dumper.deb");
        assert_eq!(c.ok("id -gn imu-dumper"), "imu-dumper");
        assert!(c.ok("id -Gn imu-dumper").split(' ').any(|g| g == "dialout"));
        c.ok("test -d /run/imu-dumper-fallback");
        // A robot's account in the service's group (may watch its sessions), and one outside it.
        c.ok("useradd -m -G imu-dumper robot && useradd -m guest");
        c.ok(&format!(
            "mkdir -p /etc/systemd/system/{UNIT}.d && printf '{}' > /etc/systemd/system/{UNIT}.d/ci.conf",
            DROP_IN.replace('\n', "\\n")
        ));
        // A shorter initial still period than the simulated session's 50 s, so that a
        // recorder that joins late (a restart, a replug) still finds one.
        c.ok(
            "sed -i 's/^init_interval_duration = 50.0$/init_interval_duration = 30.0/' \
             /etc/imu-dumper/config.toml && grep -q '^init_interval_duration = 30.0$' \
             /etc/imu-dumper/config.toml",
        );
        c.ok(&format!("systemctl enable {UNIT}"));
        c.poweroff();
    }

    // --- boot 2 ---------------------------------------------------------------------------
    let mut c = match Container::boot(&tree.0, &name) {
        Ok(c) => c,
        Err(e) => return unavailable(&e),
    };
    let t_boot = Instant::now();

    // 1. Enabled, no IMU: the boot finishes, and stays "running", not "degraded".
    let state = c.wait_boot();
    eprintln!(
        "1. no IMU: is-system-running = {state} {:.1} s after boot; {}",
        t_boot.elapsed().as_secs_f64(),
        c.ok("systemd-analyze")
    );
    assert_eq!(
        state,
        "running",
        "{}",
        c.ok("systemctl --failed --no-pager")
    );
    assert!(c.ok("systemctl list-jobs --no-legend").is_empty());
    assert_eq!(c.active(), "active");
    assert_eq!(c.status(), "waiting for /dev/imu0 to appear");
    // Well past the watchdog interval (twice over): still running, no restart, no error line.
    std::thread::sleep(Duration::from_secs(3 * WATCHDOG_S));
    assert_eq!(text(&c.sh("systemctl is-system-running").stdout), "running");
    assert_eq!(c.active(), "active");
    assert_eq!(c.restarts(), 0);
    let errors = c.ok(&format!("journalctl -u {UNIT} -p err --no-pager -o cat"));
    assert!(
        errors.is_empty() || errors == "-- No entries --",
        "{errors}"
    );
    let waits = c
        .ok(&format!("journalctl -u {UNIT} --no-pager -o cat"))
        .lines()
        .filter(|l| l.contains("waiting"))
        .count();
    assert!(waits <= 2, "{waits} lines about the wait in 20 s");
    eprintln!(
        "1. after {} s without the IMU: running, unit active, {waits} log line(s) about the wait, no error line",
        3 * WATCHDOG_S
    );

    // 2. The IMU appears: the waiting service opens it; a full session ends by auto-stop.
    let t = Instant::now();
    let sim = c.plug(1, 10.0, "");
    c.wait_pose(1, Duration::from_secs(90));
    let id = c.show(UNIT, "InvocationID");
    // Watching the service: its socket in a runtime directory of its own, for its group only.
    assert_eq!(
        c.ok(&format!(
            "stat -c '%U:%G %a' {RUN}/default {RUN}/default/watch.sock"
        )),
        "imu-dumper:imu-dumper 750\nimu-dumper:imu-dumper 660"
    );
    c.ok(
        "systemd-run --unit=imu-watch --uid=robot --property=StandardOutput=file:/tmp/watch.jsonl \
          /usr/bin/imu-dumper watch --json",
    );
    let tmux = HostTmux::start(&c, "runuser -u robot -- /usr/bin/imu-dumper watch --bell");
    let status = c.ok("runuser -u robot -- imu-dumper status");
    assert!(
        status.starts_with("session default (imu-dumper "),
        "{status}"
    );
    let denied = c.sh("runuser -u guest -- imu-dumper status");
    assert_eq!(denied.status.code(), Some(77), "{}", text(&denied.stderr));
    assert!(
        text(&denied.stderr).contains("join the group (`sudo usermod -aG imu-dumper $USER`"),
        "{}",
        text(&denied.stderr)
    );
    c.wait_pose(12, Duration::from_secs(120));
    if let Some(t) = &tmux {
        let screen = t.screen();
        eprintln!("2. `imu-dumper watch` over the service's socket, as user robot (tmux, 100x40):\n{screen}");
        assert!(
            screen.contains("next: ") && screen.contains("acc scale"),
            "{screen}"
        );
        assert!(screen.contains(" captured"), "{screen}");
    }
    c.wait("the auto-stop", Duration::from_secs(300), || {
        c.status();
        (c.active() != "active").then_some(())
    });
    // Both watchers followed the session to its end; the socket went with the unit.
    c.wait("the watcher's end", Duration::from_secs(30), || {
        (c.show("imu-watch.service", "ActiveState") != "active").then_some(())
    });
    assert_eq!(c.show("imu-watch.service", "ExecMainStatus"), "0");
    let lines = c.ok("cat /tmp/watch.jsonl");
    let first: serde_json::Value =
        serde_json::from_str(lines.lines().next().unwrap_or_default()).expect("a hello");
    assert_eq!(first["instance"], "default", "{lines}");
    let last: serde_json::Value =
        serde_json::from_str(lines.lines().last().unwrap_or_default()).expect("an end");
    assert_eq!(
        (last["type"].as_str(), last["exit_status"].as_u64()),
        (Some("end"), Some(0))
    );
    if let Some(t) = &tmux {
        let screen = t.wait_for("session default ended: exit status 0 (a complete session)");
        eprintln!("2. watch at the end of the session:\n{screen}");
    }
    c.ok(&format!("test ! -e {RUN}/default && test -d {RUN}"));
    c.unplug(&sim);
    let log = c.invocation_log(&id);
    assert_eq!(c.show(UNIT, "Result"), "success", "{log}");
    assert_eq!(c.show(UNIT, "ExecMainStatus"), "0", "{log}");
    let (dir, n_auto) = c.newest_session();
    assert_eq!(
        c.ok(&format!("readlink {STATE}/latest")),
        dir.rsplit('/').next().unwrap_or_default()
    );
    for f in [
        "acc.txt",
        "gyr.txt",
        "acc.txt.params",
        "gyr.txt.params",
        "acc.txt.params.json",
        "acc_norm.svg",
    ] {
        assert_eq!(
            c.ok(&format!("stat -c '%U:%G %a' {dir}/{f}")),
            "imu-dumper:imu-dumper 640",
            "{dir}/{f}"
        );
    }
    assert_eq!(
        c.ok(&format!("stat -c '%U:%G %a' {dir} {STATE}")),
        "imu-dumper:imu-dumper 750\nimu-dumper:imu-dumper 750"
    );
    assert_contiguous(&c, &dir, 0.015);
    assert!(c
        .ok("ls /run/lock")
        .lines()
        .all(|l| !l.starts_with("LCK..")));
    let poses = log.lines().filter(|l| l.contains("captured")).count();
    eprintln!(
        "2. plugged in: session to auto-stop in {:.1} s, {poses} poses, {n_auto} samples, exit 0, latest -> {dir}",
        t.elapsed().as_secs_f64()
    );

    // 2b. A second IMU, /dev/imu1: the unit its rule wants (the template's instance, as
    // `imu-dumper udev-rule --name imu1` writes it) records it into its own folder.
    let instance = imu_dumper::serial::ports::service_for("imu1");
    assert_eq!(instance, "imu-dumper@imu1.service");
    let sim = c.plug(13, 10.0, "");
    c.ok("ln -sfn $(readlink /dev/imu0) /dev/imu1 && rm /dev/imu0");
    c.ok(&format!("systemctl start {instance}"));
    c.wait("the instance's session", Duration::from_secs(90), || {
        (pose_of(&c.show(&instance, "StatusText")) >= Some(10)).then_some(())
    });
    // A third instance, waiting for its device: each has its own socket, `watch` without a name
    // asks which, and one stopping leaves the other's socket alone.
    c.ok("systemctl start imu-dumper@imu2");
    c.wait("the second socket", Duration::from_secs(30), || {
        c.sh(&format!("test -S {RUN}/imu2/watch.sock"))
            .status
            .success()
            .then_some(())
    });
    let both = c.sh("runuser -u robot -- imu-dumper watch");
    assert_eq!(both.status.code(), Some(64), "{}", text(&both.stderr));
    assert!(
        text(&both.stderr).contains("2 sessions are running (imu1, imu2)"),
        "{}",
        text(&both.stderr)
    );
    let waiting = c.ok("runuser -u robot -- imu-dumper status imu2");
    assert!(
        waiting.contains("waiting for /dev/imu2 to appear"),
        "{waiting}"
    );
    c.ok("systemctl stop imu-dumper@imu2");
    c.ok(&format!(
        "test -S {RUN}/imu1/watch.sock && test ! -e {RUN}/imu2"
    ));
    c.ok(&format!("systemctl stop {instance}"));
    c.ok(&format!("rm -f /dev/imu1; systemctl stop {sim}"));
    assert_eq!(c.show(&instance, "ExecMainStatus"), "0");
    let inst_dir = c.ok(&format!("readlink -f {STATE}/imu1/latest"));
    assert!(
        inst_dir.starts_with(&format!("{STATE}/imu1/2")),
        "{inst_dir}"
    );
    c.ok(&format!("test -s {inst_dir}/acc.txt.params"));
    assert_eq!(
        c.ok(&format!("stat -c '%U %a' {STATE}/imu1 {inst_dir}")),
        "imu-dumper 750\nimu-dumper 750"
    );
    eprintln!("2b. {instance} on /dev/imu1: stopped at pose 10, exit 0, {inst_dir}");

    // 3. `systemctl stop` in the middle of a session: flushed, calibrated, exit 0.
    let sim = c.plug(2, 5.0, "");
    c.ok(&format!("systemctl start {UNIT}"));
    c.wait_pose(12, Duration::from_secs(120));
    let id = c.show(UNIT, "InvocationID");
    let took = c.stop();
    c.unplug(&sim);
    let log = c.invocation_log(&id);
    assert_eq!(c.show(UNIT, "ExecMainStatus"), "0", "{log}");
    assert_eq!(c.show(UNIT, "Result"), "success", "{log}");
    let (dir, n_stop) = c.newest_session();
    c.ok(&format!(
        "test -s {dir}/acc.txt.params && test -s {dir}/gyr.txt.params"
    ));
    assert_eq!(
        format!("{STATE}/{}", c.ok(&format!("readlink {STATE}/latest"))),
        dir
    );
    assert_contiguous(&c, &dir, 0.015);
    assert!(c
        .ok("ls /run/lock")
        .lines()
        .all(|l| !l.starts_with("LCK..")));
    eprintln!(
        "3. systemctl stop at pose 12: {:.2} s, exit 0, {n_stop} samples, calibrated",
        took.as_secs_f64()
    );

    // 4. kill -s KILL: the restart recovers the interrupted session and takes over the lock.
    let sim = c.plug(3, 5.0, "");
    c.ok(&format!("systemctl start {UNIT}"));
    c.wait_pose(3, Duration::from_secs(90));
    let killed = c.show(UNIT, "InvocationID");
    let (killed_dir, _) = c.newest_session();
    c.ok(&format!("systemctl kill -s KILL {UNIT}"));
    let restarted = c.wait("the restart after SIGKILL", Duration::from_secs(60), || {
        let id = c.show(UNIT, "InvocationID");
        (id != killed && c.active() == "active").then_some(id)
    });
    let killed_log = c.invocation_log(&killed);
    assert!(
        killed_log.contains("status=9/KILL"),
        "systemd names the signal: {killed_log}"
    );
    c.wait("the recovery", Duration::from_secs(60), || {
        c.invocation_log(&restarted)
            .contains("recovered")
            .then_some(())
    });
    let log = c.invocation_log(&restarted);
    assert!(
        log.contains(&format!("of the interrupted session {killed_dir}")),
        "{log}"
    );
    assert!(log.contains("took over the stale lock file"), "{log}");
    let recovered = c
        .ok(&format!("grep -cv '^#' {killed_dir}/acc.txt"))
        .parse::<usize>()
        .unwrap_or(0);
    assert!(recovered > 100, "{recovered} samples recovered");
    // The restarted process joined the simulated session in the middle of its turns, where no
    // initial still period comes: a new session from its start (a replug), stopped before it
    // has enough poses: exit 65, named by systemd.
    c.unplug(&sim);
    let sim = c.plug(11, 5.0, "");
    c.wait_pose(2, Duration::from_secs(90));
    c.stop();
    c.unplug(&sim);
    let log = c.invocation_log(&restarted);
    assert_eq!(c.show(UNIT, "ExecMainStatus"), "65", "{log}");
    assert!(log.contains("status=65/DATAERR"), "{log}");
    eprintln!(
        "4. kill -s KILL at pose 3: status=9/KILL, restarted, {recovered} samples recovered, stale lock taken over; the short session after it: status=65/DATAERR"
    );

    // 5. The watchdog: a stopped process is stopped with SIGTERM, and still calibrates.
    c.ok(&format!("systemctl reset-failed {UNIT}"));
    let sim = c.plug(4, 5.0, "");
    c.ok(&format!("systemctl start {UNIT}"));
    c.wait_pose(12, Duration::from_secs(120));
    let id = c.show(UNIT, "InvocationID");
    let (dir, _) = c.newest_session();
    let t = Instant::now();
    c.ok(&format!("kill -STOP {}", c.show(UNIT, "MainPID")));
    c.wait("the watchdog", Duration::from_secs(60), || {
        c.invocation_log(&id)
            .contains("Watchdog timeout")
            .then_some(())
    });
    c.wait(
        "the end of the watchdog's stop",
        Duration::from_secs(120),
        || (c.show(UNIT, "InvocationID") != id).then_some(()),
    );
    let log = c.invocation_log(&id);
    c.ok(&format!(
        "test -s {dir}/acc.txt.params && test -s {dir}/gyr.txt.params"
    ));
    assert_contiguous(&c, &dir, 0.015);
    eprintln!(
        "5. SIGSTOP at pose 12: watchdog timeout and stop after {:.1} s, calibrated: {}",
        t.elapsed().as_secs_f64(),
        log.lines()
            .filter(|l| l.contains("Watchdog") || l.contains("status="))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    // The restart it caused (Restart=on-failure) waits for the device; end it. Whether the
    // restarted process opened the simulated IMU before it was unplugged depends on timing
    // (under load it did): then it waits as "device unplugged", else for the device to appear.
    c.unplug(&sim);
    c.wait(
        "the restarted process to wait for the device",
        Duration::from_secs(60),
        || {
            let s = c.status();
            (s.contains("waiting for /dev/imu0") || s.contains("device unplugged, waiting"))
                .then_some(())
        },
    );
    c.stop();

    // 6. Unplug and replug in the initial still period and during the poses.
    c.ok(&format!("systemctl reset-failed {UNIT}"));
    let sim = c.plug(5, 5.0, "");
    c.ok(&format!("systemctl start {UNIT}"));
    c.wait_status("initial still period", Duration::from_secs(60));
    let id = c.show(UNIT, "InvocationID");
    let restarts = c.restarts();
    c.unplug(&sim);
    c.wait_status("device unplugged", Duration::from_secs(30));
    let sim = c.plug(6, 5.0, "");
    c.wait_status("initial still period", Duration::from_secs(60));
    c.wait_pose(3, Duration::from_secs(120));
    c.unplug(&sim);
    c.wait_status("device unplugged", Duration::from_secs(30));
    let sim = c.plug(7, 5.0, "");
    c.wait("samples again", Duration::from_secs(60), || {
        let s = c.status();
        (!s.contains("unplugged")).then_some(())
    });
    assert_eq!(c.show(UNIT, "InvocationID"), id, "one process throughout");
    assert_eq!(c.restarts(), restarts);
    let log = c.invocation_log(&id);
    assert_eq!(
        log.matches("device unplugged").count(),
        2,
        "two unplugs: {log}"
    );
    // The unplug in the initial still period is a gap: the period starts again after it.
    assert!(
        log.contains("initial still period restarted") && log.contains("no samples for"),
        "{log}"
    );
    let errors = c.ok(&format!(
        "journalctl _SYSTEMD_INVOCATION_ID={id} -p err --no-pager -o cat"
    ));
    assert!(
        errors.is_empty() || errors == "-- No entries --",
        "{errors}"
    );
    c.stop();
    c.unplug(&sim);
    let (_, n_replug) = c.newest_session();
    eprintln!(
        "6. unplugged and replugged in the initial still period and at pose 3: one process, no restart, no error line, {n_replug} samples, exit {}",
        c.show(UNIT, "ExecMainStatus")
    );

    // 7. A busy port: another recorder holds the device's lock; exit 75, restarted.
    c.ok(&format!("systemctl reset-failed {UNIT}"));
    let sim = c.plug(8, 5.0, "");
    c.ok(
        "systemd-run --unit=other-recorder /usr/bin/imu-dumper record --port /dev/imu0 \
         --acc-file /root/other/acc.txt --gyr-file /root/other/gyr.txt --overwrite",
    );
    c.wait("the other recorder's lock", Duration::from_secs(30), || {
        c.ok("ls /run/lock").contains("LCK..").then_some(())
    });
    let start = c.sh(&format!("systemctl start {UNIT}"));
    assert!(
        !start.status.success(),
        "the start of a busy port must fail"
    );
    let id = c.show(UNIT, "InvocationID");
    let log = c.invocation_log(&id);
    assert!(log.contains("status=75/TEMPFAIL"), "{log}");
    assert!(log.contains("Not recording"), "says why: {log}");
    let before = c.restarts();
    c.wait(
        "a restart of the busy port",
        Duration::from_secs(30),
        || (c.restarts() > before).then_some(()),
    );
    c.ok(&format!("systemctl stop {UNIT} other-recorder"));
    c.unplug(&sim);
    eprintln!(
        "7. busy port: status=75/TEMPFAIL, the message says why, restarted after RestartSec="
    );

    // 8. A boot with an IMU present that sends nothing decodable (text lines, where the
    // configuration says WitMotion frames): the boot does not wait for it either. The simulated
    // IMU starts at boot before the service, as a unit of the test's, and links /dev/imu0.
    c.ok(&format!("systemctl reset-failed {UNIT}"));
    c.ok("sed -i 's/^format = \"auto\"/format = \"witmotion\"/' /etc/imu-dumper/config.toml");
    c.ok("grep -q '^format = \"witmotion\"' /etc/imu-dumper/config.toml");
    // Written from outside: the tree is the container's root.
    fs::write(
        tree.0.join("etc/systemd/system/imu-sim-boot.service"),
        BOOT_SIM,
    )
    .expect("the boot-time IMU's unit");
    let link = tree.0.join("usr/local/sbin/imu-sim-link");
    fs::write(&link, BOOT_SIM_LINK).expect("the boot-time IMU's link script");
    fs::set_permissions(&link, fs::Permissions::from_mode(0o755)).expect("chmod");
    c.ok("systemctl enable imu-sim-boot");
    c.poweroff();
    let seen_before = c.statuses.take();
    let c = match Container::boot(&tree.0, &name) {
        Ok(c) => c,
        Err(e) => panic!("the third boot: {e}"),
    };
    c.statuses.replace(seen_before);
    let t_boot = Instant::now();
    let state = c.wait_boot();
    let booted = t_boot.elapsed();
    assert_eq!(
        state,
        "running",
        "{}",
        c.ok("systemctl --failed --no-pager")
    );
    assert_eq!(c.show("imu-sim-boot", "ActiveState"), "active");
    assert!(c.ok("systemctl list-jobs --no-legend").is_empty());
    let diagnosis = c.wait_status("no sample", Duration::from_secs(60));
    std::thread::sleep(Duration::from_secs(2 * WATCHDOG_S));
    assert_eq!(text(&c.sh("systemctl is-system-running").stdout), "running");
    assert_eq!(c.active(), "active");
    assert_eq!(c.restarts(), 0);
    eprintln!(
        "8. boot with an IMU sending nothing decodable: is-system-running = {state} {:.1} s after \
         boot, still running {} s later; {diagnosis:?}",
        booted.as_secs_f64(),
        2 * WATCHDOG_S
    );
    c.stop();
    c.ok("systemctl disable --now imu-sim-boot && rm -f /dev/imu0");
    c.ok("sed -i 's/^format = \"witmotion\"/format = \"auto\"/' /etc/imu-dumper/config.toml");

    // 9. dpkg -r during a session stops and calibrates it; dpkg -P keeps sessions and user.
    c.ok(&format!("systemctl reset-failed {UNIT}"));
    let sim = c.plug(10, 5.0, "");
    c.ok(&format!("systemctl start {UNIT}"));
    c.wait_pose(12, Duration::from_secs(120));
    let (dir, _) = c.newest_session();
    let t = Instant::now();
    c.ok("dpkg -r imu-dumper");
    let took_remove = t.elapsed();
    c.unplug(&sim);
    c.ok(&format!(
        "test -s {dir}/acc.txt.params && test -s {dir}/gyr.txt.params"
    ));
    assert_eq!(
        format!("{STATE}/{}", c.ok(&format!("readlink {STATE}/latest"))),
        dir
    );
    c.ok("test -f /etc/imu-dumper/config.toml");
    c.ok("dpkg -P imu-dumper");
    c.ok("test ! -e /etc/imu-dumper && test -d /var/lib/imu-dumper && id imu-dumper");
    eprintln!(
        "9. dpkg -r at pose 12: {:.1} s, session calibrated; dpkg -P: /etc/imu-dumper gone, sessions and user kept",
        took_remove.as_secs_f64()
    );

    let seen = c.statuses.borrow().clone();
    assert!(seen.iter().any(|s| s.starts_with("initial still period")));
    assert!(seen.iter().any(|s| s.contains("next:")), "{seen:?}");
    let distinct: BTreeSet<String> = seen
        .iter()
        .map(|s| s.split(':').next().unwrap_or_default().to_owned())
        .collect();
    eprintln!("STATUS= texts seen (first words): {distinct:?}");
    if let Some(example) = seen.iter().find(|s| s.contains("next:")) {
        eprintln!("a STATUS= of the poses: {example:?}");
    }
    eprintln!("all scenarios: {:.0} s", t_all.elapsed().as_secs_f64());
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}
