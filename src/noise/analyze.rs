//! The Allan analysis of one triad file: [`analyze_file`] streams the file once through the
//! overlapping Allan deviation of each axis (in SI, through the calibration's `T K`) and reads the
//! noise figures off the curve, in constant memory whatever the recording's length.
//! [`analyze_imu_file`] does the same for both triads of a one-file log, in one pass.
//!
//! Invariants: the file is never held (one pass, [`for_each_sample`] or [`for_each_imu_sample`]
//! in blocks); the shortest tau (one sample period) is always in the curve; gaps are counted, not
//! filled (the estimator assumes uniform sampling, so a caller can warn).

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::allan::{cluster_sizes, fit_axis, AdevPoint, AllanAccumulator, NoiseFit};
use crate::io::dumper::{for_each_imu_sample, for_each_sample, TableOptions};
use crate::io::FormatError;

/// Chunk size of the streamed reads.
const CHUNK_BYTES: usize = 8 << 20;
/// The largest cluster considered: 11.6 days at 1 kHz.
const MAX_CLUSTER: usize = 1_000_000_000;
/// Sample periods whose median is the reference for gaps.
const EARLY_PERIODS: usize = 101;

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// How the curve is sampled.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct NoiseOptions {
    /// Cluster sizes per decade of tau.
    pub per_decade: usize,
    /// The longest tau as a fraction of the recording (1/9: at least 8 independent clusters).
    pub max_tau_fraction: f64,
    /// A cap on the longest tau (s).
    pub max_tau_s: Option<f64>,
}

impl Default for NoiseOptions {
    fn default() -> Self {
        Self {
            per_decade: 10,
            max_tau_fraction: 1.0 / 9.0,
            max_tau_s: None,
        }
    }
}

/// The Allan analysis of one triad file.
#[derive(Debug, Clone, Serialize)]
pub struct TriadNoise {
    pub samples: usize,
    pub duration_s: f64,
    pub rate_hz: f64,
    /// Gaps longer than 1.5 sample periods (the estimator assumes uniform sampling).
    pub gaps: usize,
    pub curve: Vec<AdevPoint>,
    pub fits: [NoiseFit; 3],
    /// Bytes the estimator held.
    pub memory_bytes: usize,
}

/// One triad's samples on their way through the estimator: the Allan accumulator, the sample
/// count, the time span and the gaps.
struct TriadStream {
    acc: AllanAccumulator,
    scale: Matrix3<f64>,
    n: usize,
    first: f64,
    prev_t: f64,
    /// Gaps are judged against the median of the first periods (the mean is known only at
    /// the end).
    early: Vec<f64>,
    reference: Option<f64>,
    gaps: usize,
}

impl TriadStream {
    fn new(scale: &Matrix3<f64>, opts: &NoiseOptions) -> Self {
        // One pass: the estimator does not need the sample period until the curve is labelled,
        // and the sizes beyond the recording's reach cost a ring of at most 257 values each.
        Self {
            acc: AllanAccumulator::new(cluster_sizes(MAX_CLUSTER, opts.per_decade)),
            scale: *scale,
            n: 0,
            first: f64::NAN,
            prev_t: f64::NAN,
            early: Vec::with_capacity(EARLY_PERIODS),
            reference: None,
            gaps: 0,
        }
    }

    fn push(&mut self, t: f64, v: &Vector3<f64>) {
        if self.n == 0 {
            self.first = t;
        } else {
            let dt = t - self.prev_t;
            match self.reference {
                Some(r) => self.gaps += usize::from(dt > 1.5 * r),
                // Coarse stamps (two samples to a 10 ms stamp) step by 0 or one resolution: the
                // zero steps say nothing of the period, and would make every step look a gap.
                None if dt <= 0.0 => {}
                None => {
                    self.early.push(dt);
                    if self.early.len() == EARLY_PERIODS {
                        let r = median(&self.early);
                        self.gaps += self.early.iter().filter(|d| **d > 1.5 * r).count();
                        self.reference = Some(r);
                    }
                }
            }
        }
        self.prev_t = t;
        self.n += 1;
        self.acc.push(&(self.scale * v));
    }

    fn finish(mut self, opts: &NoiseOptions) -> TriadNoise {
        if self.reference.is_none() && !self.early.is_empty() {
            let r = median(&self.early);
            self.gaps += self.early.iter().filter(|d| **d > 1.5 * r).count();
        }
        let n = self.n;
        let duration = self.prev_t - self.first;
        let tau0 = if n > 1 && duration > 0.0 {
            duration / (n - 1) as f64
        } else {
            1.0
        };
        let mut tau_max = n as f64 * opts.max_tau_fraction * tau0;
        if let Some(cap) = opts.max_tau_s {
            tau_max = tau_max.min(cap);
        }
        // The shortest tau is always kept: one sample period.
        let curve: Vec<AdevPoint> = self
            .acc
            .curve(tau0)
            .into_iter()
            .filter(|p| p.tau_s <= tau_max.max(tau0) * (1.0 + 1e-9))
            .collect();
        let fits = [0, 1, 2].map(|a| fit_axis(&curve, a, n, tau0));
        TriadNoise {
            samples: n,
            duration_s: duration,
            rate_hz: 1.0 / tau0,
            gaps: self.gaps,
            curve,
            fits,
            memory_bytes: self.acc.memory_bytes(),
        }
    }
}

/// Stream `path` once through the Allan deviation of `scale * raw`, never holding it.
/// `scale` maps raw counts to SI (the calibration's `T K`; the bias is irrelevant here).
pub fn analyze_file(
    path: &Path,
    scale: &Matrix3<f64>,
    opts: &NoiseOptions,
) -> Result<TriadNoise, FormatError> {
    let mut s = TriadStream::new(scale, opts);
    for_each_sample(path, CHUNK_BYTES, |t, v| s.push(t, v))?;
    Ok(s.finish(opts))
}

/// [`analyze_file`] for both triads of a one-file log ([`crate::io::dumper::table`]), in one
/// pass over the file: (accelerometer, gyroscope).
pub fn analyze_imu_file(
    path: &Path,
    table: &TableOptions,
    acc_scale: &Matrix3<f64>,
    gyr_scale: &Matrix3<f64>,
    opts: &NoiseOptions,
) -> Result<(TriadNoise, TriadNoise), FormatError> {
    let mut acc = TriadStream::new(acc_scale, opts);
    let mut gyr = TriadStream::new(gyr_scale, opts);
    for_each_imu_sample(path, table, CHUNK_BYTES, |t, a, g| {
        acc.push(t, a);
        gyr.push(t, g);
    })?;
    Ok((acc.finish(opts), gyr.finish(opts)))
}

/// [`analyze_imu_file`] for any stream of samples with both triads: `read` hands every sample
/// to the callback it is given, in time order (a ROS bag, [`crate::io::bag`]).
pub fn analyze_imu_stream<E>(
    acc_scale: &Matrix3<f64>,
    gyr_scale: &Matrix3<f64>,
    opts: &NoiseOptions,
    read: impl FnOnce(&mut dyn FnMut(f64, &Vector3<f64>, &Vector3<f64>)) -> Result<(), E>,
) -> Result<(TriadNoise, TriadNoise), E> {
    let mut acc = TriadStream::new(acc_scale, opts);
    let mut gyr = TriadStream::new(gyr_scale, opts);
    read(&mut |t, a, g| {
        acc.push(t, a);
        gyr.push(t, g);
    })?;
    Ok((acc.finish(opts), gyr.finish(opts)))
}

/// `T K` of a scale-only calibration (explicit datasheet scales).
pub fn isotropic(scale: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::repeat(scale))
}
