//! The file formats on real data: the Xsens reference recording vendored in `tests/data/xsens/`
//! (gzip-compressed, read as it is), a write/read round trip through real files, and (ignored by
//! default) speed figures:
//!
//!     cargo test --release --test formats -- --ignored --nocapture

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use imu_dumper::io::dumper::{
    pair, parse_triad, read_pair, read_recording, read_triad_file, write_recording_files,
    write_triad, written_timestamp,
};
use imu_dumper::io::input::Input;
use imu_dumper::io::FormatError;
use imu_dumper::sample::Recording;
use nalgebra::Vector3;
use std::io::Read;

fn xsens_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/xsens")
}

fn xsens_paths() -> (PathBuf, PathBuf) {
    let d = xsens_dir();
    (d.join("xsens_acc.mat.gz"), d.join("xsens_gyro.mat.gz"))
}

/// The decompressed text of a vendored file.
fn unpacked(path: &Path) -> Vec<u8> {
    let mut text = Vec::new();
    Input::open(path)
        .and_then(|mut i| {
            i.read_to_end(&mut text).map_err(|source| FormatError::Io {
                path: path.to_path_buf(),
                source,
            })
        })
        .expect("the vendored file decompresses");
    text
}

#[test]
fn xsens_recording_parses_and_pairs_completely() {
    let (acc_path, gyr_path) = xsens_paths();
    let (acc, gyr) = read_pair(&acc_path, &gyr_path).expect("the reference files parse");
    assert_eq!((acc.len(), gyr.len()), (51175, 51175));
    // First and last lines as in the files (README: 0.02984 s to 511.718 s).
    assert_eq!(acc.t_s[0], 0.02984);
    assert_eq!(acc.xyz[0], Vector3::new(33108.0, 33329.0, 36429.0));
    assert_eq!(*gyr.t_s.last().unwrap(), 511.718);
    assert_eq!(
        *gyr.xyz.last().unwrap(),
        Vector3::new(48789.0, 17563.0, 13676.0)
    );
    assert_eq!(acc.line_of(51174), 51175);

    let (rec, report) = pair(&acc, &gyr).unwrap();
    assert!(report.is_clean(), "{report:?}");
    assert_eq!(rec.len(), 51175);
    assert_eq!(
        rec.t_s, acc.t_s,
        "timestamps kept as in the file, not shifted"
    );
    // 100 Hz: tolerance 1e-3 of the 10 ms median period.
    assert!(
        (report.tolerance_s - 1e-5).abs() < 1e-9,
        "{}",
        report.tolerance_s
    );
}

#[test]
fn xsens_round_trips_through_our_writer_bit_for_bit() {
    let (acc_path, gyr_path) = xsens_paths();
    let (acc, gyr) = read_pair(&acc_path, &gyr_path).unwrap();
    let (rec, _) = pair(&acc, &gyr).unwrap();

    let dir = tempfile::tempdir().unwrap();
    let (a2, g2) = (dir.path().join("acc.txt"), dir.path().join("gyr.txt"));
    write_recording_files(&a2, &g2, &rec).unwrap();
    let text = std::fs::read_to_string(&a2).unwrap();
    assert_eq!(
        text.lines().next(),
        Some("\t0.029840\t3.3108e4\t3.3329e4\t3.6429e4")
    );

    let (acc2, gyr2) = read_pair(&a2, &g2).unwrap();
    let (rec2, report) = pair(&acc2, &gyr2).unwrap();
    assert!(report.is_clean());
    // The Xsens timestamps have at most 6 decimals, so even they come back exactly.
    assert_eq!(rec2, rec);
}

#[test]
fn compressed_and_plain_copies_read_the_same() {
    let (acc_path, _) = xsens_paths();
    let text = unpacked(&acc_path);
    let dir = tempfile::tempdir().unwrap();
    let plain = dir.path().join("xsens_acc.mat");
    std::fs::write(&plain, &text).unwrap();
    // The same gzip data under a name without `.gz`: recognised by its magic bytes.
    let renamed = dir.path().join("acc.txt");
    std::fs::copy(&acc_path, &renamed).unwrap();

    let from_gz = read_triad_file(&acc_path).unwrap();
    let from_plain = read_triad_file(&plain).unwrap();
    let from_renamed = read_triad_file(&renamed).unwrap();
    assert_eq!(from_gz.t_s, from_plain.t_s);
    assert_eq!(from_gz.xyz, from_plain.xyz);
    assert_eq!(from_renamed.xyz, from_plain.xyz);
    assert_eq!(from_gz, parse_triad(&text, &acc_path).unwrap());
}

#[test]
fn errors_in_compressed_files_name_the_file_and_the_line() {
    use flate2::{write::GzEncoder, Compression};
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    // 300,000 good lines (several read blocks), then a damaged one.
    let mut text = String::new();
    for i in 0..300_000 {
        text.push_str(&format!("{}.{:03} 1 2 3\n", i / 1000, i % 1000));
    }
    text.push_str("300.000 1 2 3.31O8e4\n");
    let path = dir.path().join("acc.txt.gz");
    let mut e = GzEncoder::new(Vec::new(), Compression::fast());
    e.write_all(text.as_bytes()).unwrap();
    std::fs::write(&path, e.finish().unwrap()).unwrap();
    assert_eq!(
        read_triad_file(&path).unwrap_err().to_string(),
        format!(
            "{}:300001: field `z`: expected a number, found `3.31O8e4`",
            path.display()
        )
    );
}

#[test]
fn errors_name_the_real_path() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken_acc.txt");
    std::fs::write(&bad, "0 1 2 3\n0.01 1 2 3.31O8e4\n").unwrap();
    let e = read_triad_file(&bad).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}:2: field `z`: expected a number, found `3.31O8e4`",
            bad.display()
        )
    );
    // The OS reason is the error's source: the message names the path, the chain adds why.
    let missing = dir.path().join("missing.txt");
    let err = read_triad_file(&missing).unwrap_err();
    assert_eq!(err.to_string(), missing.display().to_string());
    let source = std::error::Error::source(&err).map(|s| s.to_string());
    assert!(
        source
            .as_deref()
            .is_some_and(|s| s.contains("No such file")),
        "{source:?}"
    );
}

/// 1 kHz for 10 minutes, float values (not integers), as a simulator would give.
fn synthetic(n: usize) -> (Vec<f64>, Vec<Vector3<f64>>) {
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 1e-3).collect();
    let xyz = (0..n)
        .map(|i| {
            let a = i as f64 * 0.001;
            Vector3::new(
                32768.0 + 4000.0 * a.sin(),
                32768.0 + 4000.0 * (0.7 * a).cos(),
                -123.456 * a,
            )
        })
        .collect();
    (t, xyz)
}

fn best_of<T>(runs: usize, mut f: impl FnMut() -> T) -> (Duration, T) {
    let mut best = Duration::MAX;
    let mut last = None;
    for _ in 0..runs {
        let start = Instant::now();
        let out = f();
        best = best.min(start.elapsed());
        last = Some(out);
    }
    (best, last.expect("runs > 0"))
}

#[test]
#[ignore = "speed figures; run in release with --ignored --nocapture"]
fn speed() {
    let (acc_path, gyr_path) = xsens_paths();
    let (t_read, _) = best_of(20, || {
        let (a, g) = read_pair(&acc_path, &gyr_path).unwrap();
        pair(&a, &g).unwrap()
    });
    println!("xsens: read_pair + pair (2 x 3.3 MB, 51175 lines): {t_read:?}");
    let (t_rec, _) = best_of(20, || read_recording(&acc_path, &gyr_path).unwrap());
    println!("xsens: read_recording (read_pair + pair_owned): {t_rec:?}");

    let bytes = unpacked(&acc_path);
    let (t_parse, _) = best_of(20, || parse_triad(&bytes, &acc_path).unwrap());
    println!("xsens: parse_triad one file from memory: {t_parse:?}");

    let (a, g) = read_pair(&acc_path, &gyr_path).unwrap();
    let (rec, _) = pair(&a, &g).unwrap();
    let (t_write, out) = best_of(20, || {
        let mut out = Vec::with_capacity(4 << 20);
        write_triad(&mut out, &rec.t_s, &rec.acc_raw).unwrap();
        out
    });
    println!(
        "xsens: write_triad one file to memory: {t_write:?} ({} bytes)",
        out.len()
    );

    let n = 600_000;
    let (t, xyz) = synthetic(n);
    // One reused buffer: this measures formatting, not page faults of a fresh 40 MB vector.
    let mut out = Vec::with_capacity(64 << 20);
    let (t_w, ()) = best_of(10, || {
        out.clear();
        write_triad(&mut out, &t, &xyz).unwrap();
    });
    let file = out.clone();
    println!(
        "synthetic 600k lines, float values: write_triad to memory {t_w:?} ({:.1} MB)",
        file.len() as f64 / 1e6
    );
    let p = Path::new("synthetic.txt");
    let (t_p, parsed) = best_of(10, || parse_triad(&file, p).unwrap());
    println!("synthetic 600k lines, float values: parse_triad {t_p:?}");
    assert_eq!(parsed.len(), n);

    let ints: Vec<Vector3<f64>> = xyz.iter().map(|v| v.map(f64::round)).collect();
    let (t_wi, ()) = best_of(10, || {
        out.clear();
        write_triad(&mut out, &t, &ints).unwrap();
    });
    let file_i = out.clone();
    let (t_pi, _) = best_of(10, || parse_triad(&file_i, p).unwrap());
    println!(
        "synthetic 600k lines, integer counts: write_triad {t_wi:?} ({:.1} MB), parse_triad {t_pi:?}",
        file_i.len() as f64 / 1e6
    );

    let dir = tempfile::tempdir().unwrap();
    let mut big = Recording::with_capacity(n);
    big.t_s = t.clone();
    big.acc_raw = xyz.clone();
    big.gyr_raw = ints;
    let (a2, g2) = (dir.path().join("a.txt"), dir.path().join("g.txt"));
    let (t_files, _) = best_of(5, || write_recording_files(&a2, &g2, &big).unwrap());
    let (t_back, back) = best_of(5, || {
        let (a, g) = read_pair(&a2, &g2).unwrap();
        pair(&a, &g).unwrap().0
    });
    println!("synthetic 600k: write_recording_files {t_files:?}, read_pair + pair {t_back:?}");
    assert_eq!(back.acc_raw, big.acc_raw);
    assert!(back
        .t_s
        .iter()
        .zip(&big.t_s)
        .all(|(b, t)| *b == written_timestamp(*t)));
}

#[test]
fn streaming_a_sample_file_in_chunks_gives_every_sample_and_true_line_numbers() {
    use imu_dumper::io::dumper::for_each_sample;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("acc.txt");
    let mut text = String::new();
    for i in 0..5000 {
        text.push_str(&format!(
            "{}.{:03} {} {} {}\n",
            i / 1000,
            i % 1000,
            i,
            -i,
            2 * i
        ));
    }
    std::fs::write(&p, &text).unwrap();
    let whole = imu_dumper::io::dumper::read_triad_file(&p).unwrap();
    let mut got = Vec::new();
    let n = for_each_sample(&p, 4096, |t, v| got.push((t, *v))).unwrap();
    assert_eq!(n, 5000);
    assert_eq!(got.len(), whole.t_s.len());
    for (k, (t, v)) in got.iter().enumerate() {
        assert_eq!(*t, whole.t_s[k]);
        assert_eq!(*v, whole.xyz[k]);
    }
    // A bad value far beyond the first chunk is reported at its real line.
    let mut bad = text.clone();
    bad.push_str("5.000 1 x 3\n");
    std::fs::write(&p, &bad).unwrap();
    let e = for_each_sample(&p, 4096, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains(":5001:"), "{e}");
    // Timestamps going back across a chunk boundary are caught too.
    let mut back = text;
    back.push_str("0.5 1 2 3\n");
    std::fs::write(&p, &back).unwrap();
    let e = for_each_sample(&p, 4096, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains(":5001:") && e.contains("earlier"), "{e}");
}
