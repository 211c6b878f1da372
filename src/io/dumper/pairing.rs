//! Pairing the two files of a recording into one [`Recording`].
//!
//! [`pair`] drops repeated lines (a line with the stamp and the values of the line before: a
//! logger that wrote it twice; [`stamps::repeated_lines`] tells them from the chance repeats of
//! coarse stamps), checks that timestamps never decrease, rebuilds the sample times of stamps
//! coarser than the sample period ([`stamps`]), drops the other exact duplicates (keeping the
//! first) and
//! matches accelerometer and gyroscope samples by timestamp within a tolerance of
//! `max(1e-3 * median period, 1 us)`. A matched sample takes the accelerometer's timestamp, so
//! the [`Recording`]'s `t_s` increases strictly and is exactly as in the files (not shifted to
//! zero: the calibrator owns the time origin). [`pair_owned`] and [`read_recording`] do the same
//! without copying the samples, so only the `Recording` stays in memory.
//!
//! [`pair_one_file`] does the same for the two triads of a one-file log ([`super::table`]),
//! whose lines hold both: a line is repeated when both triads and the stamp repeat, it is dropped
//! from both, and every warning is given once, for the one file.
//!
//! Invariants: a match never writes ahead of the samples still to be read (the in-place
//! compaction of [`pair_owned`] relies on it), and [`pair`] and [`pair_owned`] give the same
//! recording and report (tested).

use std::path::Path;

use super::reading::{log_duplicates, order_and_duplicates, read_pair, TriadFile};
use super::stamps::{self, Verdict};
use crate::io::FormatError;
use crate::sample::Recording;

/// What [`pair`] did besides matching.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairReport {
    /// Samples in the [`Recording`].
    pub matched: usize,
    /// Accelerometer samples (after dropping duplicates) without a gyroscope sample.
    pub acc_only: usize,
    /// Gyroscope samples (after dropping duplicates) without an accelerometer sample.
    pub gyr_only: usize,
    /// Accelerometer samples dropped because their timestamp equals the previous one.
    pub duplicates_acc: usize,
    /// Gyroscope samples dropped because their timestamp equals the previous one.
    pub duplicates_gyr: usize,
    /// Accelerometer lines dropped because they repeat the stamp and the values of the line
    /// before (a line written twice). In a one-file log, the lines of both triads.
    pub repeated_acc: usize,
    /// Gyroscope lines dropped as repeated (in a one-file log, the same lines as `repeated_acc`).
    pub repeated_gyr: usize,
    /// Timestamps at most this far apart were matched, in seconds:
    /// `max(1e-3 * median period, 1e-6)`.
    pub tolerance_s: f64,
    /// Coarse stamps whose sample times were rebuilt ([`stamps`]): the resolution and the
    /// fitted rate, per file (accelerometer, gyroscope).
    pub rebuilt: [Option<StampRebuild>; 2],
}

/// Sample times rebuilt from the coarse stamps of one file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampRebuild {
    /// The stamps' resolution, seconds.
    pub resolution_s: f64,
    /// The rate fitted to them, Hz.
    pub rate_hz: f64,
    /// Samples whose stamp repeated the one before (they would have been dropped).
    pub repeated_stamps: usize,
}

impl PairReport {
    /// True when every sample of both files made it into the recording.
    pub fn is_clean(&self) -> bool {
        self.acc_only == 0
            && self.gyr_only == 0
            && self.duplicates_acc == 0
            && self.duplicates_gyr == 0
            && self.repeated_acc == 0
            && self.repeated_gyr == 0
    }
}

/// Match the samples of an accelerometer file and a gyroscope file by timestamp.
///
/// Errors: an empty file, a decreasing timestamp (naming file, line and both values), or no
/// matching timestamp at all. Repeated lines, duplicates and unmatched samples are dropped,
/// counted in the report, and logged. [`pair_owned`] does the same without copying the samples
/// (`pair` copies the files into it when a file has a repeated line to drop).
pub fn pair(acc: &TriadFile, gyr: &TriadFile) -> Result<(Recording, PairReport), FormatError> {
    if !repeat_candidates(&[acc]).is_empty() || !repeat_candidates(&[gyr]).is_empty() {
        return pair_owned(acc.clone(), gyr.clone());
    }
    let (acc_t, gyr_t) = (times(acc)?, times(gyr)?);
    let pre = prepare(
        (acc, acc_t.t_s.as_deref().unwrap_or(&acc.t_s)),
        (gyr, gyr_t.t_s.as_deref().unwrap_or(&gyr.t_s)),
        [&acc_t, &gyr_t],
    )?;
    let n = acc.len().min(gyr.len());
    let gyr_ts = gyr_t.t_s.as_deref().unwrap_or(&gyr.t_s);
    let mut t_s = acc_t.t_s.unwrap_or_else(|| acc.t_s.clone());
    let (mut acc_raw, mut gyr_raw) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let counts = merge_in_place(&mut t_s, gyr_ts, pre.tolerance_s, |_, i, j| {
        acc_raw.push(acc.xyz[i]);
        gyr_raw.push(gyr.xyz[j]);
    });
    let rec = Recording {
        t_s,
        acc_raw,
        gyr_raw,
    };
    finish(rec, counts, pre, acc, gyr, [0, 0])
}

/// [`pair`], consuming the files: the matched samples are compacted in place and the columns
/// become the [`Recording`], so no second copy of the data is ever alive.
pub fn pair_owned(
    mut acc: TriadFile,
    mut gyr: TriadFile,
) -> Result<(Recording, PairReport), FormatError> {
    let repeated = [
        drop_repeated_lines(&mut [&mut acc]),
        drop_repeated_lines(&mut [&mut gyr]),
    ];
    let (acc_t, gyr_t) = (times(&acc)?, times(&gyr)?);
    pair_settled(acc, gyr, acc_t, gyr_t, repeated)
}

/// [`pair_owned`] for the two triads of a one-file log (one sample of each per line, so both
/// have the same stamps and line map): a line is repeated when its stamp and all six values
/// repeat, and it is dropped from both triads; the stamps are judged once, and each warning is
/// given once. Crate-visible for ROS bags ([`crate::io::bag`]), whose messages hold both
/// triads as a one-file log's lines do.
pub(crate) fn pair_one_file(
    mut acc: TriadFile,
    mut gyr: TriadFile,
) -> Result<(Recording, PairReport), FormatError> {
    let repeated = drop_repeated_lines(&mut [&mut acc, &mut gyr]);
    let acc_t = times(&acc)?;
    let gyr_t = Times {
        t_s: acc_t.t_s.clone(),
        rebuilt: acc_t.rebuilt,
        duplicates: acc_t.duplicates,
    };
    pair_settled(acc, gyr, acc_t, gyr_t, [repeated, repeated])
}

/// The matching of [`pair_owned`], once the repeated lines are gone and the times are known.
fn pair_settled(
    mut acc: TriadFile,
    mut gyr: TriadFile,
    mut acc_t: Times,
    mut gyr_t: Times,
    repeated: [usize; 2],
) -> Result<(Recording, PairReport), FormatError> {
    if let Some(t) = acc_t.t_s.take() {
        acc.t_s = t;
    }
    if let Some(t) = gyr_t.t_s.take() {
        gyr.t_s = t;
    }
    let pre = prepare((&acc, &acc.t_s), (&gyr, &gyr.t_s), [&acc_t, &gyr_t])?;
    // Writes go to index `w`, never ahead of the reads at `i` and `j` (w <= i, w <= j).
    let counts = merge_in_place(&mut acc.t_s, &gyr.t_s, pre.tolerance_s, |w, i, j| {
        acc.xyz[w] = acc.xyz[i];
        gyr.xyz[w] = gyr.xyz[j];
    });
    acc.xyz.truncate(counts.matched);
    gyr.xyz.truncate(counts.matched);
    let rec = Recording {
        t_s: std::mem::take(&mut acc.t_s),
        acc_raw: std::mem::take(&mut acc.xyz),
        gyr_raw: std::mem::take(&mut gyr.xyz),
    };
    finish(rec, counts, pre, &acc, &gyr, repeated)
}

/// Samples (after the first) whose stamp and values equal the sample before's in each of
/// `files` (the files of one log, with the same samples: one triad file, or the two triads of a
/// one-file log).
fn repeat_candidates(files: &[&TriadFile]) -> Vec<usize> {
    let Some(first) = files.first() else {
        return Vec::new();
    };
    (1..first.len())
        .filter(|&i| {
            files.iter().all(|f| {
                f.t_s.get(i) == f.t_s.get(i - 1)
                    && f.xyz.get(i).is_some()
                    && f.xyz.get(i) == f.xyz.get(i - 1)
            })
        })
        .collect()
}

/// Drop the repeated lines of one log ([`repeat_candidates`] judged by
/// [`stamps::repeated_lines`]) from each of `files`, with one warning naming the file, the count
/// and the first line. Returns the lines dropped.
fn drop_repeated_lines(files: &mut [&mut TriadFile]) -> usize {
    let candidates = {
        let views: Vec<&TriadFile> = files.iter().map(|f| &**f).collect();
        repeat_candidates(&views)
    };
    let Some(f) = files.first() else {
        return 0;
    };
    if candidates.is_empty() {
        return 0;
    }
    let drop = stamps::repeated_lines(&f.t_s, &candidates);
    if drop.len() < candidates.len() {
        tracing::info!(
            "{}: {} lines repeat the stamp and the values of the line before but are samples by \
             the count of the coarse stamps (a still sensor repeats its values by chance): kept",
            f.path.display(),
            candidates.len() - drop.len()
        );
    }
    let Some(&first) = drop.first() else {
        return 0;
    };
    let unit = f.unit();
    tracing::warn!(
        "{}: {} repeated {unit}{} dropped (duplicates of the {unit} before: the same stamp and \
         values, written twice), the first on {unit} {}",
        f.path.display(),
        drop.len(),
        if drop.len() == 1 { "" } else { "s" },
        f.line_of(first)
    );
    for f in files.iter_mut() {
        f.drop_samples(&drop);
    }
    drop.len()
}

/// Read both files and pair them, keeping only the [`Recording`]: the calibrator's entry point.
pub fn read_recording(acc: &Path, gyr: &Path) -> Result<(Recording, PairReport), FormatError> {
    let (a, g) = read_pair(acc, gyr)?;
    pair_owned(a, g)
}

/// The times pairing uses for one file.
struct Times {
    /// Rebuilt sample times when the stamps are coarse; `None` keeps the stamps.
    t_s: Option<Vec<f64>>,
    /// What was rebuilt.
    rebuilt: Option<StampRebuild>,
    /// Repeated stamps kept as written (pairing drops all but the first of each).
    duplicates: usize,
}

/// A file's [`Times`], from one pass over its stamps: fails on a decreasing one, rebuilds coarse
/// ones, and logs the duplicates it keeps.
fn times(f: &TriadFile) -> Result<Times, FormatError> {
    let (dups, first) = order_and_duplicates(f)?;
    let kept = || {
        log_duplicates(f, dups, first);
        Times {
            t_s: None,
            rebuilt: None,
            duplicates: dups,
        }
    };
    if dups == 0 {
        return Ok(kept());
    }
    match stamps::rebuild(&f.t_s) {
        Verdict::Fine => Ok(kept()),
        Verdict::Rebuilt(r) => {
            tracing::warn!(
                "{}: timestamps coarser than the sample period ({:.3} ms stamps, {} of {} \
                 repeated): every sample time rebuilt from its index and a {:.3} Hz rate \
                 fitted per gap-free segment ({}), each within its stamp's resolution",
                f.path.display(),
                r.resolution_s * 1e3,
                r.repeated_stamps,
                r.t_s.len(),
                r.rate_hz,
                r.segments
            );
            let rebuilt = Some(StampRebuild {
                resolution_s: r.resolution_s,
                rate_hz: r.rate_hz,
                repeated_stamps: r.repeated_stamps,
            });
            Ok(Times {
                t_s: Some(r.t_s),
                rebuilt,
                duplicates: 0,
            })
        }
        Verdict::Irregular {
            resolution_s,
            segment_start,
        } => {
            let unit = f.unit();
            tracing::warn!(
                "{}, {unit} {}: timestamps look coarse ({:.3} ms stamps), but no steady rate fits \
                 the samples from this {unit} to the next gap: stamps kept as written",
                f.path.display(),
                f.line_of(segment_start),
                resolution_s * 1e3
            );
            Ok(kept())
        }
    }
}

/// What [`pair`] knows before matching.
struct Prepared {
    duplicates_acc: usize,
    duplicates_gyr: usize,
    rebuilt: [Option<StampRebuild>; 2],
    tolerance_s: f64,
    /// First and last timestamps of each file, for the no-match message.
    acc_span: (f64, f64),
    gyr_span: (f64, f64),
}

/// `acc` and `gyr` with the times pairing uses (the stamps, or the rebuilt times).
fn prepare(
    acc: (&TriadFile, &[f64]),
    gyr: (&TriadFile, &[f64]),
    times: [&Times; 2],
) -> Result<Prepared, FormatError> {
    let mut spans = [(0.0, 0.0); 2];
    for (k, (f, t)) in [acc, gyr].into_iter().enumerate() {
        match (t.first(), t.last()) {
            (Some(&a), Some(&b)) if t.len() == f.xyz.len() => spans[k] = (a, b),
            _ => {
                return Err(FormatError::Empty {
                    path: f.path.clone(),
                })
            }
        }
    }
    let period = median_period(acc.1)
        .or_else(|| median_period(gyr.1))
        .unwrap_or(0.0);
    Ok(Prepared {
        duplicates_acc: times[0].duplicates,
        duplicates_gyr: times[1].duplicates,
        rebuilt: [times[0].rebuilt, times[1].rebuilt],
        tolerance_s: (1e-3 * period).max(1e-6),
        acc_span: spans[0],
        gyr_span: spans[1],
    })
}

struct MergeCounts {
    matched: usize,
    acc_only: usize,
    gyr_only: usize,
}

/// Walk both sorted timestamp columns, skipping duplicates. For the `w`-th match of `ta[i]` with
/// `tg[j]`, `ta[w] = ta[i]` (the accelerometer's timestamp is kept) and `on_match(w, i, j)` moves
/// the values; `ta` is truncated to the matches.
fn merge_in_place(
    ta: &mut Vec<f64>,
    tg: &[f64],
    tolerance_s: f64,
    mut on_match: impl FnMut(usize, usize, usize),
) -> MergeCounts {
    let (mut acc_only, mut gyr_only) = (0, 0);
    let (mut i, mut j, mut w) = (0, 0, 0);
    while i < ta.len() && j < tg.len() {
        if (ta[i] - tg[j]).abs() <= tolerance_s {
            let next_i = next_distinct(ta, i);
            ta[w] = ta[i];
            on_match(w, i, j);
            w += 1;
            i = next_i;
            j = next_distinct(tg, j);
        } else if ta[i] < tg[j] {
            acc_only += 1;
            i = next_distinct(ta, i);
        } else {
            gyr_only += 1;
            j = next_distinct(tg, j);
        }
    }
    acc_only += distinct_from(ta, i);
    gyr_only += distinct_from(tg, j);
    ta.truncate(w);
    MergeCounts {
        matched: w,
        acc_only,
        gyr_only,
    }
}

fn finish(
    rec: Recording,
    counts: MergeCounts,
    pre: Prepared,
    acc: &TriadFile,
    gyr: &TriadFile,
    repeated: [usize; 2],
) -> Result<(Recording, PairReport), FormatError> {
    if rec.is_empty() {
        return Err(FormatError::NoMatchedSamples {
            acc: acc.path.clone(),
            gyr: gyr.path.clone(),
            tolerance_s: pre.tolerance_s,
            acc_first_s: pre.acc_span.0,
            acc_last_s: pre.acc_span.1,
            gyr_first_s: pre.gyr_span.0,
            gyr_last_s: pre.gyr_span.1,
        });
    }
    if counts.acc_only + counts.gyr_only > 0 {
        tracing::warn!(
            acc = %acc.path.display(),
            gyr = %gyr.path.display(),
            acc_only = counts.acc_only,
            gyr_only = counts.gyr_only,
            matched = counts.matched,
            "samples without a partner in the other file were dropped"
        );
    }
    let report = PairReport {
        matched: counts.matched,
        acc_only: counts.acc_only,
        gyr_only: counts.gyr_only,
        duplicates_acc: pre.duplicates_acc,
        duplicates_gyr: pre.duplicates_gyr,
        repeated_acc: repeated[0],
        repeated_gyr: repeated[1],
        tolerance_s: pre.tolerance_s,
        rebuilt: pre.rebuilt,
    };
    Ok((rec, report))
}

/// Median of the positive timestamp steps, on at most ~64k of them (enough for a tolerance).
fn median_period(t: &[f64]) -> Option<f64> {
    let stride = (t.len() / 65_536).max(1);
    let mut steps: Vec<f64> = t
        .windows(2)
        .step_by(stride)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return None;
    }
    let mid = steps.len() / 2;
    let (_, m, _) = steps.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// Index of the next sample whose timestamp differs from `t[i]` (skipping duplicates).
#[inline]
fn next_distinct(t: &[f64], i: usize) -> usize {
    let mut k = i + 1;
    while k < t.len() && t[k] == t[i] {
        k += 1;
    }
    k
}

/// Distinct timestamps in `t[i..]` (already known to be sorted).
fn distinct_from(t: &[f64], i: usize) -> usize {
    match t.get(i..) {
        Some(rest) if !rest.is_empty() => 1 + rest.windows(2).filter(|w| w[1] != w[0]).count(),
        _ => 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::dumper::parse_triad;
    use nalgebra::Vector3;
    use std::path::PathBuf;

    fn parse_str(s: &str) -> Result<TriadFile, FormatError> {
        parse_triad(s.as_bytes(), Path::new("test.txt"))
    }

    /// Samples at `t` whose values differ from sample to sample (the index is the z value), so
    /// that an equal stamp is a duplicate or a coarse stamp, never a repeated line.
    fn triad(name: &str, t: &[f64]) -> TriadFile {
        let xyz = t
            .iter()
            .enumerate()
            .map(|(i, &t)| Vector3::new(t, -t, i as f64))
            .collect();
        TriadFile::from_samples(PathBuf::from(name), t.to_vec(), xyz).unwrap()
    }

    /// `f` with the samples `at` (indices into `f`) written twice, as a logger that repeats a
    /// line does.
    fn with_repeats(f: &TriadFile, at: &[usize]) -> TriadFile {
        let (mut t, mut xyz) = (Vec::new(), Vec::new());
        for i in 0..f.len() {
            t.push(f.t_s[i]);
            xyz.push(f.xyz[i]);
            if at.contains(&i) {
                t.push(f.t_s[i]);
                xyz.push(f.xyz[i]);
            }
        }
        TriadFile::from_samples(f.path.clone(), t, xyz).unwrap()
    }

    /// A line written twice is dropped and counted (not a duplicate timestamp), and the rest
    /// pairs as without it; `pair` and `pair_owned` agree.
    #[test]
    fn repeated_lines_are_dropped_and_counted() {
        let t: Vec<f64> = (0..500).map(|i| 0.03 + i as f64 * 0.005).collect();
        let (a, g) = (triad("a", &t), triad("g", &t));
        let (clean, _) = pair(&a, &g).unwrap();
        let (a2, g2) = (with_repeats(&a, &[10, 11, 300]), with_repeats(&g, &[300]));
        let (rec, rep) = pair(&a2, &g2).unwrap();
        assert_eq!(rec, clean, "the repeats are gone, nothing else");
        assert_eq!((rep.repeated_acc, rep.repeated_gyr), (3, 1), "{rep:?}");
        assert_eq!((rep.duplicates_acc, rep.duplicates_gyr), (0, 0), "{rep:?}");
        assert!(!rep.is_clean());
        assert_eq!(pair_owned(a2.clone(), g2.clone()).unwrap(), (rec, rep));
        // The line map follows the samples that stay: sample 12 was on line 13, now on 15.
        let mut a3 = a2.clone();
        assert_eq!(drop_repeated_lines(&mut [&mut a3]), 3);
        assert_eq!(a3.t_s, a.t_s);
        assert_eq!(
            (a3.line_of(10), a3.line_of(11), a3.line_of(12)),
            (11, 13, 15)
        );
        assert_eq!(a3.line_of(301), 305);
        // A same stamp with other values is a duplicate, as before.
        let mut g4 = g.clone();
        g4.t_s[200] = g4.t_s[199];
        let (_, rep) = pair(&a, &g4).unwrap();
        assert_eq!((rep.duplicates_gyr, rep.repeated_gyr), (1, 0), "{rep:?}");
    }

    /// Coarse stamps (two samples a 10 ms stamp at 200 Hz) with lines written twice: the
    /// repeats are dropped, every real sample kept, and the times rebuilt as without them.
    #[test]
    fn coarse_stamps_with_repeated_lines_drop_the_repeats_and_rebuild_the_rest() {
        let n = 4_000;
        let stamps: Vec<f64> = (0..n)
            .map(|k| 1_700_000_000.0 + ((k as u64 * 5) / 10 * 10) as f64 * 1e-3)
            .collect();
        let (a, g) = (triad("a", &stamps), triad("g", &stamps));
        let (clean, clean_rep) = pair(&a, &g).unwrap();
        let at = [17, 18, 999, 2_500, 3_001];
        let (rec, rep) = pair(&with_repeats(&a, &at), &with_repeats(&g, &at)).unwrap();
        assert_eq!(rec.len(), n, "every real sample kept");
        assert_eq!(rec, clean);
        assert_eq!((rep.repeated_acc, rep.repeated_gyr), (5, 5));
        assert_eq!(rep.rebuilt, clean_rep.rebuilt);
    }

    #[test]
    fn pairs_identical_timestamps() {
        let t: Vec<f64> = (0..100).map(|i| 0.03 + i as f64 * 0.01).collect();
        let (rec, rep) = pair(&triad("a", &t), &triad("g", &t)).unwrap();
        assert_eq!(rec.t_s, t, "timestamps must not be shifted");
        assert_eq!(rep.matched, 100);
        assert!(rep.is_clean());
    }

    #[test]
    fn drops_duplicates_and_unmatched_samples() {
        let a = triad("a", &[0.0, 0.01, 0.01, 0.02, 0.03, 0.05, 0.06]);
        // gyro misses 0.02, has an extra 0.04, a jittered 0.05 and a duplicate 0.06
        let g = triad(
            "g",
            &[0.0, 0.01, 0.03, 0.04, 0.050_000_005, 0.06, 0.06, 0.07],
        );
        let (rec, rep) = pair(&a, &g).unwrap();
        assert_eq!(rec.t_s, vec![0.0, 0.01, 0.03, 0.05, 0.06]);
        assert_eq!(rec.acc_raw[1].x, 0.01);
        assert_eq!(
            rec.gyr_raw[3].x, 0.050_000_005,
            "gyro value paired, acc timestamp kept"
        );
        assert_eq!(
            rep,
            PairReport {
                matched: 5,
                acc_only: 1,
                gyr_only: 2,
                duplicates_acc: 1,
                duplicates_gyr: 1,
                repeated_acc: 0,
                repeated_gyr: 0,
                tolerance_s: 1e-5,
                rebuilt: [None, None],
            }
        );
        assert!(rec.t_s.windows(2).all(|w| w[1] > w[0]));
    }

    /// The finding of a RealSense log: epoch seconds to 10 ms at 200 Hz, where the repeats used
    /// to be dropped as duplicates (half the samples). Both files' times are rebuilt the same
    /// way, so every sample pairs, and `pair` and `pair_owned` agree.
    #[test]
    fn coarse_stamps_are_rebuilt_and_every_sample_pairs() {
        let n = 4_000;
        let stamps: Vec<f64> = (0..n)
            .map(|k| 1_700_000_000.0 + ((k as u64 * 5) / 10 * 10) as f64 * 1e-3)
            .collect();
        let a = triad("a", &stamps);
        let g = triad("g", &stamps);
        let (rec, rep) = pair(&a, &g).unwrap();
        assert_eq!(rec.len(), n, "no sample dropped");
        assert!(rep.is_clean(), "{rep:?}");
        let r = rep.rebuilt[0].expect("rebuilt");
        assert!(
            (r.resolution_s - 0.01).abs() < 1e-6 && (r.rate_hz - 200.0).abs() < 0.01,
            "{r:?}"
        );
        assert_eq!(r.repeated_stamps, n / 2);
        assert!(rec
            .t_s
            .windows(2)
            .all(|w| (w[1] - w[0] - 0.005).abs() < 1e-6));
        let (owned, rep_owned) = pair_owned(a.clone(), g.clone()).unwrap();
        assert_eq!(owned.t_s, rec.t_s);
        assert_eq!(rep_owned, rep);
    }

    #[test]
    fn pair_owned_gives_what_pair_gives() {
        let a = triad("a", &[0.0, 0.01, 0.01, 0.02, 0.03, 0.05, 0.06, 0.08]);
        let g = triad(
            "g",
            &[0.0, 0.01, 0.03, 0.04, 0.050_000_005, 0.06, 0.06, 0.07],
        );
        let by_ref = pair(&a, &g).unwrap();
        assert_eq!(pair_owned(a.clone(), g.clone()).unwrap(), by_ref);
        // and the reverse roles, where the gyroscope has the extra samples
        assert_eq!(
            pair_owned(g.clone(), a.clone()).unwrap(),
            pair(&g, &a).unwrap()
        );
    }

    #[test]
    fn unsorted_timestamp_names_file_line_and_values() {
        let text = "0.0 1 2 3\n\n0.02 1 2 3\n0.01 1 2 3\n";
        let a = parse_str(text).unwrap();
        let e = pair(&a, &a).unwrap_err().to_string();
        assert_eq!(
            e,
            "test.txt:4: timestamp 0.01 s is earlier than 0.02 s on line 3; timestamps must not decrease"
        );
    }

    #[test]
    fn no_match_is_an_error() {
        let a = triad("a", &[0.0, 0.01]);
        let g = triad("g", &[100.0, 100.01]);
        assert!(matches!(
            pair(&a, &g),
            Err(FormatError::NoMatchedSamples { .. })
        ));
        let e = triad("e", &[]);
        assert!(matches!(pair(&e, &g), Err(FormatError::Empty { .. })));
    }
}
