//! The crash journal and the durable final files, through the public API and the file system:
//! crash and recover, torn and corrupted journals, never overwriting, sync cadence, a real
//! kill -9 of a child process, and (ignored) speed figures.
//!
//! Speed: `cargo test --release --test journal -- --ignored --nocapture speed`.

use std::fs;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::read_recording;
use imu_dumper::io::durable::{session_samples_as_written, write_session_files, DurableError};
use imu_dumper::io::journal::{
    find_journal, journal_path, read_journal, recover, DamageKind, JournalError, JournalFate,
    JournalWriter, RECORD_BYTES,
};
use imu_dumper::sample::Sample;
use nalgebra::Vector3;

/// splitmix64: a fixed, seedless sequence of bits per index.
fn mix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE5_E9B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Sample `i` of a 1 kHz stream: jittered timestamps, integer counts on the accelerometer,
/// scaled floats (which need 17 digits) on the gyroscope.
fn sample(i: usize) -> Sample {
    let r = mix(i as u64);
    let count = |k: u32| ((r >> (k * 16)) & 0xffff) as f64 - 32768.0;
    Sample {
        t_s: i as f64 * 0.001 + ((r >> 60) as f64) * 1e-8,
        acc_raw: Vector3::new(count(0), count(1), 16384.0 + count(2) / 64.0),
        gyr_raw: Vector3::new(count(1) * 0.061, -count(2) * (1.0 / 3.0), count(3) * 1e-3),
    }
}

fn samples(n: usize) -> Vec<Sample> {
    (0..n).map(sample).collect()
}

fn assert_same_samples(got: &[Sample], want: &[Sample]) {
    assert_eq!(got.len(), want.len(), "sample count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let bits = |s: &Sample| {
            let mut v = vec![s.t_s.to_bits()];
            v.extend(
                s.acc_raw
                    .iter()
                    .chain(s.gyr_raw.iter())
                    .map(|x| x.to_bits()),
            );
            v
        };
        assert_eq!(bits(g), bits(w), "sample {i}");
    }
}

/// The bytes a clean stop writes for `s` (into a folder of its own).
fn clean_stop_bytes(s: &[Sample]) -> (Vec<u8>, Vec<u8>) {
    let dir = tempfile::tempdir().unwrap();
    let (a, g) = (dir.path().join("acc.txt"), dir.path().join("gyr.txt"));
    write_session_files(&a, &g, s, false).unwrap();
    (fs::read(&a).unwrap(), fs::read(&g).unwrap())
}

fn assert_files_are_clean_stop(acc: &Path, gyr: &Path, s: &[Sample]) {
    let (wa, wg) = clean_stop_bytes(s);
    assert!(fs::read(acc).unwrap() == wa, "{} differs", acc.display());
    assert!(fs::read(gyr).unwrap() == wg, "{} differs", gyr.display());
}

/// Names in a folder, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

struct Session {
    _dir: tempfile::TempDir,
    root: PathBuf,
    acc: PathBuf,
    gyr: PathBuf,
}

fn session() -> Session {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    Session {
        acc: root.join("acc.txt"),
        gyr: root.join("gyr.txt"),
        root,
        _dir: dir,
    }
}

/// Record `s` through a journal as the recorder does, then "crash" (drop without finishing).
fn record_and_crash(ses: &Session, s: &[Sample]) -> PathBuf {
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, r#"{"test":true}"#).unwrap();
    for x in s {
        w.append(x).unwrap();
        w.sync_if_due(x.t_s).unwrap();
    }
    let path = w.path().to_path_buf();
    drop(w);
    path
}

#[test]
fn crash_then_recover_gives_the_clean_stop_files() {
    let ses = session();
    let s = samples(5_000);
    let jp = record_and_crash(&ses, &s);
    assert_eq!(jp, ses.root.join("acc.txt.journal"));
    assert_eq!(find_journal(&ses.acc), Some(jp.clone()));

    let r = recover(&ses.acc, None).unwrap();
    assert_eq!(r.acc_path, ses.acc);
    assert_eq!(r.gyr_path, ses.gyr);
    assert_eq!(r.torn_bytes, 0);
    assert_eq!(r.damage, None);
    assert_eq!(r.journal, JournalFate::Removed);
    assert_eq!(r.header.provenance, r#"{"test":true}"#);
    assert_same_samples(&r.samples, &s);
    assert_files_are_clean_stop(&ses.acc, &ses.gyr, &s);
    assert_eq!(find_journal(&ses.acc), None);
    assert_eq!(listing(&ses.root), ["acc.txt", "gyr.txt"]);
}

/// A crash that runs no destructor at all loses at most what was not handed to the kernel.
#[test]
fn crash_without_drop_loses_only_the_unwritten_buffer() {
    let ses = session();
    let s = samples(3_000);
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
    for x in &s[..2_000] {
        w.append(x).unwrap();
    }
    w.sync_now().unwrap();
    for x in &s[2_000..] {
        w.append(x).unwrap();
    }
    let written = w.stats().written_records as usize;
    assert!(written >= 2_000 && written > s.len() - 256, "{written}");
    std::mem::forget(w); // no flush, like kill -9 (the descriptor leaks until the test ends)

    let c = read_journal(&journal_path(&ses.acc)).unwrap();
    assert_same_samples(&c.samples, &s[..written]);
    assert_eq!(c.torn_bytes, 0);
}

#[test]
fn a_torn_tail_at_any_offset_recovers_every_complete_record() {
    let n = 50;
    let s = samples(n);
    let ses = session();
    let jp = record_and_crash(&ses, &s);
    let full = fs::read(&jp).unwrap();
    let header_len = full.len() - n * RECORD_BYTES;

    for cut in full.len() - 2 * RECORD_BYTES..full.len() {
        let t = session();
        let tj = journal_path(&t.acc);
        fs::write(&tj, &full[..cut]).unwrap();
        let complete = (cut - header_len) / RECORD_BYTES;
        let torn = (cut - header_len - complete * RECORD_BYTES) as u64;

        let c = read_journal(&tj).unwrap();
        assert_same_samples(&c.samples, &s[..complete]);
        assert_eq!(c.torn_bytes, torn, "cut at {cut}");
        match c.damage {
            None => assert_eq!(torn, 0),
            Some(d) => {
                assert_eq!(d.kind, DamageKind::Incomplete, "cut at {cut}");
                assert_eq!(d.record as usize, complete);
                assert_eq!(d.offset as usize, header_len + complete * RECORD_BYTES);
            }
        }

        let r = recover(&tj, Some((&t.acc, &t.gyr))).unwrap();
        assert_eq!(r.torn_bytes, torn);
        assert_eq!(
            r.journal,
            JournalFate::Removed,
            "a torn tail is an ordinary crash"
        );
        assert_files_are_clean_stop(&t.acc, &t.gyr, &s[..complete]);
    }
}

#[test]
fn a_corrupted_record_in_the_middle_stops_the_samples_there() {
    let n = 100;
    let bad = 40;
    let s = samples(n);
    let ses = session();
    let jp = record_and_crash(&ses, &s);
    let full = fs::read(&jp).unwrap();
    let rec0 = full.len() - n * RECORD_BYTES;

    // A byte of t_s, of a gyro value, of the sequence number and of the CRC itself.
    for within in [0, 45, 57, 62] {
        let mut b = full.clone();
        b[rec0 + bad * RECORD_BYTES + within] ^= 0x10;
        fs::write(&jp, &b).unwrap();
        let c = read_journal(&jp).unwrap();
        assert_same_samples(&c.samples, &s[..bad]);
        let d = c.damage.expect("damage reported");
        assert_eq!(d.record as usize, bad);
        assert_eq!(d.kind, DamageKind::Checksum, "byte {within}");
        assert_eq!(d.intact_records_after as usize, n - bad - 1);
        assert_eq!(c.torn_bytes as usize, (n - bad) * RECORD_BYTES);
    }

    // Two records swapped: each CRC is fine, the sequence numbers are not.
    let mut b = full.clone();
    let (x, y) = (rec0 + 10 * RECORD_BYTES, rec0 + 11 * RECORD_BYTES);
    let tmp = b[x..y].to_vec();
    b.copy_within(y..y + RECORD_BYTES, x);
    b[y..y + RECORD_BYTES].copy_from_slice(&tmp);
    fs::write(&jp, &b).unwrap();
    let c = read_journal(&jp).unwrap();
    assert_same_samples(&c.samples, &s[..10]);
    assert_eq!(
        c.damage.unwrap().kind,
        DamageKind::Sequence {
            found: 11,
            expected: 10
        }
    );

    // Recovery writes the trustworthy prefix and keeps the journal aside for inspection.
    let mut b = full.clone();
    b[rec0 + bad * RECORD_BYTES + 3] ^= 1;
    fs::write(&jp, &b).unwrap();
    let r = recover(&ses.acc, None).unwrap();
    assert_files_are_clean_stop(&ses.acc, &ses.gyr, &s[..bad]);
    let kept = ses.root.join("acc.txt.journal.damaged");
    assert_eq!(r.journal, JournalFate::KeptAs(kept.clone()));
    assert_eq!(fs::read(&kept).unwrap(), b, "kept unchanged");
    assert_eq!(
        find_journal(&ses.acc),
        None,
        "the recorder must not find it again"
    );
}

#[test]
fn recover_never_overwrites() {
    let s = samples(500);
    for which in ["acc", "gyr"] {
        let ses = session();
        let jp = record_and_crash(&ses, &s);
        let target = if which == "acc" { &ses.acc } else { &ses.gyr };
        fs::write(target, "precious\n").unwrap();
        let before = listing(&ses.root);

        let e = recover(&ses.acc, None).unwrap_err();
        assert!(
            matches!(&e, JournalError::Files(DurableError::Exists { path }) if path == target),
            "{e:?}"
        );
        assert!(e.to_string().contains(&*target.to_string_lossy()), "{e}");
        assert_eq!(fs::read_to_string(target).unwrap(), "precious\n");
        assert!(jp.exists(), "the journal is kept");
        assert_eq!(listing(&ses.root), before, "nothing else written");
    }
}

/// A clean stop killed between the two moves leaves the acc file in place: recovery completes
/// the pair instead of refusing forever (the existing file holds exactly the recovered bytes).
#[test]
fn recover_finishes_an_interrupted_clean_stop() {
    let ses = session();
    let s = samples(700);
    record_and_crash(&ses, &s);
    let (wa, _) = clean_stop_bytes(&s);
    fs::write(&ses.acc, &wa).unwrap();

    let r = recover(&ses.acc, None).unwrap();
    assert_eq!(r.already_in_place, [true, false]);
    assert_files_are_clean_stop(&ses.acc, &ses.gyr, &s);
    assert_eq!(find_journal(&ses.acc), None);
}

#[test]
fn bad_headers_are_errors_naming_the_file() {
    let ses = session();
    let jp = record_and_crash(&ses, &samples(10));
    let good = fs::read(&jp).unwrap();
    let mut wrong_version = good.clone();
    wrong_version[8] = 9;
    let mut flipped = good.clone();
    flipped[40] ^= 0x20; // inside the acc path
    let cases: [(&str, Vec<u8>, &str); 6] = [
        (
            "empty",
            Vec::new(),
            "not an imu-dumper journal (the file is empty)",
        ),
        (
            "garbage",
            b"\t0.000000\t1e0\t2e0\t3e0\n".to_vec(),
            "not an imu-dumper journal",
        ),
        ("short", good[..20].to_vec(), "truncated journal header"),
        (
            "truncated",
            good[..100].to_vec(),
            "truncated journal header",
        ),
        (
            "version",
            wrong_version,
            "journal format version 9; this build reads versions 1 and 2",
        ),
        (
            "flipped",
            flipped,
            "corrupt journal header: checksum mismatch",
        ),
    ];
    for (name, bytes, msg) in cases {
        fs::write(&jp, &bytes).unwrap();
        let e = read_journal(&jp).unwrap_err();
        assert!(matches!(e, JournalError::BadHeader { .. }), "{name}: {e:?}");
        let text = e.to_string();
        assert!(
            text.starts_with(&format!("{}: {msg}", jp.display())),
            "{name}: {text}"
        );
        let e = recover(&ses.acc, None).unwrap_err();
        assert!(matches!(e, JournalError::BadHeader { .. }), "{name}: {e:?}");
        assert!(!ses.acc.exists() && !ses.gyr.exists(), "{name}");
    }

    fs::remove_file(&jp).unwrap();
    let e = read_journal(&jp).unwrap_err();
    assert!(e.to_string() == format!("reading {}", jp.display()), "{e}");
    let e = recover(&ses.acc, None).unwrap_err();
    assert!(matches!(e, JournalError::NoJournal { .. }), "{e:?}");
    assert!(e.to_string().contains("acc.txt.journal"), "{e}");
}

#[test]
fn sync_if_due_syncs_once_per_second_of_sample_time() {
    let ses = session();
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
    let mut synced_at = Vec::new();
    // 10.5 s of samples at 1 kHz, appended as fast as possible (far faster than real time).
    for i in 0..10_500 {
        let t = i as f64 * 0.001;
        w.append(&Sample {
            t_s: t,
            acc_raw: Vector3::zeros(),
            gyr_raw: Vector3::zeros(),
        })
        .unwrap();
        if w.sync_if_due(t).unwrap() {
            synced_at.push(i);
        }
    }
    // The oldest unsynced sample is 1 s old at 1000, then at 2001, 3002, ...
    let want: Vec<usize> = (1..=10).map(|k| k * 1000 + (k - 1)).collect();
    assert_eq!(synced_at, want);
    let st = w.stats();
    assert_eq!(st.syncs, 10);
    assert_eq!(st.synced_records, 10_000 + 9 + 1);

    // Nothing unsynced: nothing to do, whatever the time.
    w.sync_now().unwrap();
    assert!(!w.sync_if_due(1e9).unwrap());
    // Time that goes backwards, or NaN, syncs (when in doubt, sync).
    let z = Vector3::zeros();
    for t in [5.0, f64::NAN] {
        w.append(&Sample {
            t_s: 20.0,
            acc_raw: z,
            gyr_raw: z,
        })
        .unwrap();
        assert!(w.sync_if_due(t).unwrap(), "{t}");
    }
}

#[test]
fn write_session_files_round_trips_exactly_through_the_reader() {
    let ses = session();
    let mut s = samples(20_000);
    // Awkward values: negative zero, subnormal, huge, 17-digit.
    s[3].acc_raw = Vector3::new(-0.0, 5e-324, 1.7e308);
    s[4].gyr_raw = Vector3::new(0.1 + 0.2, -1.0 / 7.0, 123_456_789.123_456_79);
    write_session_files(&ses.acc, &ses.gyr, &s, false).unwrap();
    let (back, report) = read_recording(&ses.acc, &ses.gyr).unwrap();
    assert!(report.is_clean());
    let want = session_samples_as_written(&s).unwrap();
    assert_eq!(back.len(), s.len());
    let as_samples = |r: &imu_dumper::sample::Recording| -> Vec<Sample> {
        (0..r.len()).map(|i| r.get(i)).collect()
    };
    assert_same_samples(&as_samples(&back), &as_samples(&want));
    // Values are unchanged; only timestamps are rounded (to the microsecond).
    let mut rounded = 0;
    for (w, x) in as_samples(&want).iter().zip(&s) {
        assert_same_samples(&[Sample { t_s: x.t_s, ..*w }], &[*x]);
        assert!((w.t_s - x.t_s).abs() <= 0.5e-6 + 1e-12);
        rounded += usize::from(w.t_s != x.t_s);
    }
    assert!(
        rounded > s.len() / 2,
        "the test needs timestamps that round"
    );
}

#[test]
fn parent_folders_are_created() {
    let ses = session();
    let acc = ses.root.join("a/b/c/acc.txt");
    let gyr = ses.root.join("d/gyr.txt");
    let s = samples(10);
    let mut w = JournalWriter::create(&acc, &gyr, "").unwrap();
    assert!(ses.root.join("a/b/c/acc.txt.journal").is_file());
    for x in &s {
        w.append(x).unwrap();
    }
    w.commit(&s, false).unwrap();
    assert_files_are_clean_stop(&acc, &gyr, &s);
    assert_eq!(listing(&ses.root.join("a/b/c")), ["acc.txt"]);
}

#[test]
fn overwrite_only_when_asked_and_no_temporary_file_left() {
    let ses = session();
    let s = samples(100);
    fs::write(&ses.gyr, "old\n").unwrap();
    let e = write_session_files(&ses.acc, &ses.gyr, &s, false).unwrap_err();
    assert!(
        matches!(&e, DurableError::Exists { path } if *path == ses.gyr),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        format!(
            "{}: the file exists; refusing to overwrite it",
            ses.gyr.display()
        )
    );
    assert_eq!(fs::read_to_string(&ses.gyr).unwrap(), "old\n");
    assert_eq!(listing(&ses.root), ["gyr.txt"]);

    write_session_files(&ses.acc, &ses.gyr, &s, true).unwrap();
    assert_files_are_clean_stop(&ses.acc, &ses.gyr, &s);
    assert_eq!(listing(&ses.root), ["acc.txt", "gyr.txt"]);
}

#[test]
fn clean_stop_writes_the_files_and_removes_the_journal() {
    let ses = session();
    let s = samples(2_500);
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "p").unwrap();
    for x in &s {
        w.append(x).unwrap();
        w.sync_if_due(x.t_s).unwrap();
    }
    w.commit(&s, false).unwrap();
    assert_files_are_clean_stop(&ses.acc, &ses.gyr, &s);
    assert_eq!(listing(&ses.root), ["acc.txt", "gyr.txt"]);
}

#[test]
fn a_failed_clean_stop_keeps_a_complete_journal() {
    let ses = session();
    let s = samples(300);
    fs::write(&ses.acc, "in the way\n").unwrap();
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
    for x in &s {
        w.append(x).unwrap();
    }
    let e = w.commit(&s, false).unwrap_err();
    assert!(
        matches!(e, JournalError::Files(DurableError::Exists { .. })),
        "{e:?}"
    );
    let c = read_journal(&journal_path(&ses.acc)).unwrap();
    assert_same_samples(&c.samples, &s);
}

#[test]
fn one_journal_at_a_time_and_none_recovered_while_in_use() {
    let ses = session();
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
    w.append(&sample(0)).unwrap();
    let e = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap_err();
    assert!(matches!(e, JournalError::Exists { .. }), "{e:?}");
    let e = recover(&ses.acc, None).unwrap_err();
    assert!(matches!(e, JournalError::InUse { .. }), "{e:?}");
    assert!(!ses.acc.exists());
    drop(w);
    recover(&ses.acc, None).unwrap();
}

#[test]
fn non_finite_samples_are_refused_at_append() {
    let ses = session();
    let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
    w.append(&sample(0)).unwrap();
    let mut s = sample(1);
    s.acc_raw.z = f64::INFINITY;
    let e = w.append(&s).unwrap_err();
    assert!(
        matches!(e, JournalError::NotFinite { index: 1, .. }),
        "{e:?}"
    );
    assert_eq!(w.stats().records, 1);
}

// ---------------------------------------------------------------------------------------------
// kill -9

const CHILD_ENV: &str = "IMU_DUMPER_JOURNAL_CRASH_CHILD";

/// Runs only when re-invoked by `kill_9_loses_at_most_one_second`: record through a journal
/// and report on stdout after every append (`a <index>`) and every sync (`s <index>`), until
/// killed.
#[test]
fn journal_crash_child() {
    let Some(dir) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let dir = PathBuf::from(dir);
    let mut w = JournalWriter::create(&dir.join("acc.txt"), &dir.join("gyr.txt"), "child").unwrap();
    let mut out = std::io::stdout().lock();
    // 10 minutes of samples at most; the parent kills it long before.
    for i in 0..600_000 {
        let s = sample(i);
        w.append(&s).unwrap();
        let synced = w.sync_if_due(s.t_s).unwrap();
        let line = if synced {
            format!("s {i}\n")
        } else {
            format!("a {i}\n")
        };
        if out
            .write_all(line.as_bytes())
            .and_then(|_| out.flush())
            .is_err()
        {
            break;
        }
    }
}

#[test]
fn kill_9_loses_at_most_one_second() {
    let ses = session();
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "journal_crash_child",
            "--exact",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, &ses.root)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    let reader = std::thread::spawn(move || {
        let (mut last, mut last_sync) = (None, None);
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            let mut it = line.split(' ');
            let (Some(kind @ ("a" | "s")), Some(Ok(i))) =
                (it.next(), it.next().map(str::parse::<usize>))
            else {
                continue; // the test harness's own lines
            };
            last = Some(i);
            if kind == "s" {
                last_sync = Some(i);
            }
            let _ = tx.send(i);
        }
        (last, last_sync)
    });

    // Kill somewhere after 5.3 s of sample time (5 syncs), while it runs freely.
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        match rx.recv_timeout(Duration::from_secs(30)) {
            Ok(i) if i >= 5_300 => break,
            Ok(_) => assert!(Instant::now() < deadline, "child too slow"),
            Err(e) => {
                let _ = child.kill();
                let out = child.wait_with_output().unwrap();
                panic!(
                    "child stopped reporting ({e}): {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }
    std::thread::sleep(Duration::from_millis(3));
    child.kill().unwrap(); // SIGKILL
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the child must have been killed: {status}"
    );
    let (last, last_sync) = reader.join().unwrap();
    let last = last.unwrap();
    let last_sync = last_sync.unwrap();

    let r = recover(&ses.acc, None).unwrap();
    let n = r.samples.len();
    // The child may have appended one sample more than it reported.
    assert!(
        n <= last + 2,
        "{n} samples recovered but at most {} appended",
        last + 2
    );
    assert_same_samples(&r.samples, &samples(n));
    assert!(
        n > last_sync,
        "synced sample {last_sync} lost ({n} recovered)"
    );
    // The contract: every sample up to 1 s before the last one appended is present, i.e. the
    // first missing sample is less than 1 s older than the last appended one.
    let last_appended_t = sample(last + 1).t_s;
    let first_missing_t = sample(n).t_s;
    assert!(
        first_missing_t > last_appended_t - 1.0,
        "lost {:.3} s of samples",
        last_appended_t - first_missing_t
    );
    println!(
        "killed after sample {last}: {n} recovered, lost {} samples ({:.3} s), {} torn bytes",
        last + 1 - n.min(last + 1),
        (last_appended_t - first_missing_t).max(0.0),
        r.torn_bytes
    );
    assert_files_are_clean_stop(&ses.acc, &ses.gyr, &r.samples);
}

// ---------------------------------------------------------------------------------------------
// Speed (ignored; run with --release --ignored --nocapture)

/// CPU seconds (user + system) of this process so far, from `/proc/self/stat`; 0 elsewhere.
/// The wall figures are meaningless on a busy machine; CPU time is not.
fn cpu_s() -> f64 {
    let Ok(stat) = fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // Fields after the `(comm)`: utime and stime are the 12th and 13th, in clock ticks (100 Hz).
    let f: Vec<&str> = stat.rsplit(") ").next().unwrap_or("").split(' ').collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

#[test]
#[ignore = "speed figures; run in release with --ignored --nocapture"]
fn speed_journal_append() {
    let n = 1_000_000;
    let s = samples(n);
    let mut no_sync = Vec::new();
    let mut with_sync = Vec::new();
    let mut sync_ms = Vec::new();
    let mut cpu = Vec::new();
    let mut sync_cpu = Vec::new();
    for _ in 0..5 {
        let ses = session();
        let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
        let (t0, c0) = (Instant::now(), cpu_s());
        for x in &s {
            w.append(x).unwrap();
        }
        no_sync.push(t0.elapsed().as_nanos() as f64 / n as f64);
        cpu.push((cpu_s() - c0) * 1e9 / n as f64);
        drop(w);

        let ses = session();
        let mut w = JournalWriter::create(&ses.acc, &ses.gyr, "").unwrap();
        let (t0, c0) = (Instant::now(), cpu_s());
        for x in &s {
            w.append(x).unwrap();
            w.sync_if_due(x.t_s).unwrap();
        }
        with_sync.push(t0.elapsed().as_nanos() as f64 / n as f64);
        sync_cpu.push((cpu_s() - c0) * 1e9 / n as f64);
        for x in &s[..1000] {
            w.append(x).unwrap();
        }
        let t0 = Instant::now();
        w.sync_now().unwrap();
        sync_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "journal append (median of 5 x 1e6 samples): {:.0} ns/sample wall, {:.0} ns CPU, \
         buffered and written; with sync_if_due at 1 kHz sample time (a 64 kB fdatasync per \
         1000 samples) {:.0} ns/sample wall, {:.0} ns CPU; one fdatasync of 1000 records: \
         {:.2} ms",
        median(no_sync),
        median(cpu),
        median(with_sync),
        median(sync_cpu),
        median(sync_ms)
    );
}

#[test]
#[ignore = "speed figures; run in release with --ignored --nocapture"]
fn speed_write_session_files() {
    let s = samples(600_000);
    let mut ms = Vec::new();
    let mut cpu_ms = Vec::new();
    let mut bytes = 0;
    for _ in 0..7 {
        let ses = session();
        let (t0, c0) = (Instant::now(), cpu_s());
        write_session_files(&ses.acc, &ses.gyr, &s, false).unwrap();
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        cpu_ms.push((cpu_s() - c0) * 1e3);
        bytes = fs::metadata(&ses.acc).unwrap().len() + fs::metadata(&ses.gyr).unwrap().len();
    }
    let mut rec_ms = Vec::new();
    for _ in 0..3 {
        let ses = session();
        record_and_crash(&ses, &s);
        let t0 = Instant::now();
        recover(&ses.acc, None).unwrap();
        rec_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "write_session_files, 600,000 samples per file ({:.1} MB in all), fsyncs included: \
         median {:.0} ms wall ({:.0} ms CPU on {} threads), min {:.0} ms, max {:.0} ms \
         (7 runs); recover of the same: {:.0} ms; load average {}",
        bytes as f64 / 1e6,
        median(ms.clone()),
        median(cpu_ms),
        rayon::current_num_threads(),
        ms.iter().cloned().fold(f64::INFINITY, f64::min),
        ms.iter().cloned().fold(0.0, f64::max),
        median(rec_ms),
        fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split(' ')
            .next()
            .unwrap_or("?")
    );
}
