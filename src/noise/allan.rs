//! Overlapping Allan deviation, streamed in constant memory: samples go in one at a time, and
//! what is kept does not grow with the recording or with the longest averaging time.
//!
//! For a rate `y` sampled every `tau0`, the integrated signal `x_k = tau0 * sum_{i<k} y_i` (with
//! `x_0 = 0`) gives, for each cluster size `m`,
//!
//! ```text
//! AVAR(m tau0) = sum_k (x_{k+2m} - 2 x_{k+m} + x_k)^2 / (2 m^2 tau0^2 terms)
//! ```
//!
//! Up to `m = 127` every `k` is used (the fully overlapping estimator). Beyond, the sum runs
//! over every `s`-th `k` with the stride `s` a power of two below `m / 64`, and `m` a multiple
//! of `s`: those terms only need `x` at multiples of `s`, so each stride keeps a ring of at most
//! 257 values (memory grows with the logarithm of the longest tau only), and little information is lost: a
//! skipped term shares at least 63/64 of its samples with a kept neighbour.
//!
//! Invariants: the cluster sizes are strictly increasing, each a multiple of its stride; a size
//! that has seen no complete term reports nothing.

use nalgebra::Vector3;

/// Clusters at least this many strides long: the stride of `m` is the largest power of two
/// `s` with `64 s <= m`.
const STRIDE_RATIO: usize = 64;

/// The stride used for cluster size `m`.
pub fn stride_of(m: usize) -> usize {
    let mut s = 1usize;
    while s * 2 * STRIDE_RATIO <= m {
        s *= 2;
    }
    s
}

/// Log-spaced cluster sizes from 1 to `m_max`, about `per_decade` a decade, each rounded to a
/// multiple of its stride (distinct, increasing).
pub fn cluster_sizes(m_max: usize, per_decade: usize) -> Vec<usize> {
    let mut v: Vec<usize> = Vec::new();
    if m_max == 0 {
        return v;
    }
    let per = per_decade.max(1) as f64;
    let mut k = 0.0;
    loop {
        let raw = 10f64.powf(k / per).round() as usize;
        if raw > m_max {
            break;
        }
        let s = stride_of(raw);
        let m = (raw / s) * s;
        if v.last().is_none_or(|&l| m > l) {
            v.push(m);
        }
        k += 1.0;
    }
    v
}

/// The cluster sizes sharing one stride, and the ring of `x` at multiples of it.
#[derive(Debug, Clone)]
struct Level {
    stride: usize,
    /// Indices into the accumulator's per-size sums.
    sizes: Vec<(usize, usize)>,
    ring: Vec<Vector3<f64>>,
}

/// The streaming estimator for one triad.
#[derive(Debug, Clone)]
pub struct AllanAccumulator {
    ms: Vec<usize>,
    levels: Vec<Level>,
    /// Values of `x` so far (including `x_0`).
    count: usize,
    x: Vector3<f64>,
    sums: Vec<Vector3<f64>>,
    terms: Vec<u64>,
}

/// One point of the Allan deviation curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AdevPoint {
    pub tau_s: f64,
    /// Allan deviation per axis, in the rate's unit.
    pub adev: [f64; 3],
    /// Number of overlapping terms averaged.
    pub terms: u64,
}

impl AllanAccumulator {
    /// `ms` are the cluster sizes (see [`cluster_sizes`]; a size that is not a multiple of its
    /// stride is rounded down to one). The sample period is only needed to label the curve
    /// (`tau0` cancels out of the variance), so a stream can be read in one pass before it is
    /// known.
    pub fn new(ms: Vec<usize>) -> Self {
        let mut ms: Vec<usize> = ms
            .into_iter()
            .filter(|&m| m > 0)
            .map(|m| (m / stride_of(m)) * stride_of(m))
            .collect();
        ms.sort_unstable();
        ms.dedup();
        let mut levels: Vec<Level> = Vec::new();
        for (j, &m) in ms.iter().enumerate() {
            let s = stride_of(m);
            match levels.iter_mut().find(|l| l.stride == s) {
                Some(l) => l.sizes.push((j, m)),
                None => levels.push(Level {
                    stride: s,
                    sizes: vec![(j, m)],
                    ring: Vec::new(),
                }),
            }
        }
        for l in &mut levels {
            let m_max = l.sizes.iter().map(|&(_, m)| m).max().unwrap_or(0);
            l.ring = vec![Vector3::zeros(); 2 * m_max / l.stride + 1];
        }
        let n = ms.len();
        Self {
            ms,
            levels,
            count: 1,
            x: Vector3::zeros(),
            sums: vec![Vector3::zeros(); n],
            terms: vec![0; n],
        }
    }

    /// Bytes held: a few rings of at most 257 values, whatever the recording length.
    pub fn memory_bytes(&self) -> usize {
        self.levels
            .iter()
            .map(|l| l.ring.len() * std::mem::size_of::<Vector3<f64>>() + l.sizes.len() * 16)
            .sum::<usize>()
            + self.ms.len() * (std::mem::size_of::<Vector3<f64>>() + 8)
    }

    /// One rate sample.
    pub fn push(&mut self, y: &Vector3<f64>) {
        // x in units of rate x samples: tau0 cancels between the numerator and m^2 tau0^2.
        self.x += y;
        let k = self.count;
        self.count += 1;
        let x2 = self.x;
        for l in &mut self.levels {
            if !k.is_multiple_of(l.stride) {
                continue;
            }
            let len = l.ring.len();
            let ks = k / l.stride;
            l.ring[ks % len] = x2;
            for &(j, m) in &l.sizes {
                if k < 2 * m {
                    break;
                }
                let ms = m / l.stride;
                let x1 = l.ring[(ks - ms) % len];
                let x0 = l.ring[(ks - 2 * ms) % len];
                let d = x2 - 2.0 * x1 + x0;
                self.sums[j] += d.component_mul(&d);
                self.terms[j] += 1;
            }
        }
    }

    /// Samples pushed.
    pub fn samples(&self) -> usize {
        self.count - 1
    }

    /// The curve for sample period `tau0`: one point per cluster size with at least one term.
    pub fn curve(&self, tau0: f64) -> Vec<AdevPoint> {
        self.ms
            .iter()
            .zip(&self.sums)
            .zip(&self.terms)
            .filter(|(_, &n)| n > 0)
            .map(|((&m, s), &n)| {
                let tau = m as f64 * tau0;
                let denom = 2.0 * (m * m) as f64 * n as f64;
                AdevPoint {
                    tau_s: tau,
                    adev: [
                        (s.x / denom).sqrt(),
                        (s.y / denom).sqrt(),
                        (s.z / denom).sqrt(),
                    ],
                    terms: n,
                }
            })
            .collect()
    }
}

/// The noise figures of one axis read off its Allan deviation curve.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct NoiseFit {
    /// White-noise density `N` (`sigma(tau) = N / sqrt(tau)`, read at tau = 1 s): unit/sqrt(Hz).
    pub white: Option<f64>,
    /// Bias random walk `K` (`sigma(tau) = K sqrt(tau / 3)`): unit/s/sqrt(Hz) = unit/sqrt(s).
    pub random_walk: Option<f64>,
    /// Bias instability `B` = minimum of the curve / 0.664 (the flat part of the curve).
    pub instability: Option<f64>,
    /// Where the minimum is (s).
    pub instability_tau_s: Option<f64>,
    /// Relative 1-sigma uncertainty of the curve at the points the fits used.
    pub white_rel_sigma: Option<f64>,
    pub random_walk_rel_sigma: Option<f64>,
}

/// Relative 1-sigma uncertainty of an overlapping Allan deviation estimate with `terms`
/// overlapping terms at cluster size `m` from `n` samples (for white noise, the usual
/// `1 / sqrt(2 (N/m - 1))` on the number of independent clusters).
pub fn adev_rel_sigma(n: usize, m: usize) -> f64 {
    let clusters = (n as f64 / m as f64 - 1.0).max(1.0);
    1.0 / (2.0 * clusters).sqrt()
}

/// How far from -1/2 or +1/2 a point's local log-log slope may be for the fit to read white
/// noise or a random walk off it.
pub const SLOPE_TOLERANCE: f64 = 0.15;

/// Cluster sizes per octave of the default curve: neighbouring points within an octave share
/// most of their data, so this many count as one independent estimate.
const POINTS_PER_OCTAVE: f64 = 3.0;

/// Fit one axis (`axis` 0..3) of `curve`, computed from `n` samples at `tau0`.
///
/// - The white-noise (`-1/2`) and random-walk (`+1/2`) regions are the points whose local
///   log-log slope is within [`SLOPE_TOLERANCE`] of those values; a flat bias-instability
///   floor between them is left out. `N` and `K` are then fitted jointly to
///   `sigma^2 = N^2 / tau + K^2 tau / 3` over both regions by weighted least squares (weights
///   from each point's statistical uncertainty), so the crossover, where both terms matter,
///   does not bias either.
/// - `K` is `None` when no point shows the `+1/2` slope (a recording too short for it).
/// - `B`: the minimum of the curve over 0.664.
/// - The relative uncertainties combine the points' own ones, weighted by the share of the
///   variance each term explains there, counting three points an octave as one (neighbours share most of their data).
pub fn fit_axis(curve: &[AdevPoint], axis: usize, n: usize, tau0: f64) -> NoiseFit {
    let pts: Vec<(f64, f64)> = curve
        .iter()
        .filter(|p| p.adev[axis].is_finite() && p.adev[axis] > 0.0)
        .map(|p| (p.tau_s, p.adev[axis]))
        .collect();
    let empty = NoiseFit {
        white: None,
        random_walk: None,
        instability: None,
        instability_tau_s: None,
        white_rel_sigma: None,
        random_walk_rel_sigma: None,
    };
    let Some((i_min, &(tau_min, s_min))) = pts
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
    else {
        return empty;
    };
    let rel_of = |tau: f64| adev_rel_sigma(n, ((tau / tau0).round() as usize).max(1));
    let slope_at = |i: usize| -> Option<f64> {
        let (a, b) = match (i.checked_sub(1), pts.get(i + 1)) {
            (Some(a), Some(_)) => (a, i + 1),
            (None, Some(_)) => (i, i + 1),
            (Some(a), None) => (a, i),
            (None, None) => return None,
        };
        let (t0, s0) = pts[a];
        let (t1, s1) = pts[b];
        Some((s1.ln() - s0.ln()) / (t1.ln() - t0.ln()))
    };
    let white_idx: Vec<usize> = (0..=i_min)
        .filter(|&i| slope_at(i).is_some_and(|s| (s + 0.5).abs() <= SLOPE_TOLERANCE))
        .collect();
    let rw_idx: Vec<usize> = (i_min..pts.len())
        .filter(|&i| slope_at(i).is_some_and(|s| (s - 0.5).abs() <= SLOPE_TOLERANCE))
        .collect();
    let used: Vec<usize> = white_idx.iter().chain(&rw_idx).copied().collect();
    // Weighted least squares of sigma^2 on [1/tau, tau/3]; sigma^2's relative error is twice
    // sigma's.
    let fit = |with_k: bool| -> Option<(f64, f64)> {
        let (mut a11, mut a12, mut a22, mut b1, mut b2) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &i in &used {
            let (tau, sd) = pts[i];
            let v = sd * sd;
            let w = 1.0 / (2.0 * rel_of(tau) * v).powi(2);
            let (f1, f2) = (1.0 / tau, if with_k { tau / 3.0 } else { 0.0 });
            a11 += w * f1 * f1;
            a12 += w * f1 * f2;
            a22 += w * f2 * f2;
            b1 += w * f1 * v;
            b2 += w * f2 * v;
        }
        if !with_k {
            return (a11 > 0.0).then(|| (b1 / a11, 0.0));
        }
        let det = a11 * a22 - a12 * a12;
        (det.abs() > 0.0).then(|| ((b1 * a22 - b2 * a12) / det, (a11 * b2 - a12 * b1) / det))
    };
    let (n2, k2) = if rw_idx.is_empty() {
        match fit(false) {
            Some(v) => v,
            None => {
                return NoiseFit {
                    instability: Some(s_min / 0.664),
                    instability_tau_s: Some(tau_min),
                    ..empty
                }
            }
        }
    } else {
        fit(true).unwrap_or((f64::NAN, f64::NAN))
    };
    let white = (!white_idx.is_empty() && n2 > 0.0).then(|| n2.sqrt());
    let random_walk = (!rw_idx.is_empty() && k2 > 0.0).then(|| k2.sqrt());
    // Each term's uncertainty from the points where it explains the variance.
    let rel = |share: &dyn Fn(f64) -> f64| -> Option<f64> {
        let info: f64 = used
            .iter()
            .map(|&i| {
                let tau = pts[i].0;
                let r = rel_of(tau);
                share(tau).powi(2) / (r * r)
            })
            .sum::<f64>()
            / POINTS_PER_OCTAVE;
        (info > 0.0).then(|| 1.0 / info.sqrt())
    };
    let model = |tau: f64| n2.max(0.0) / tau + k2.max(0.0) * tau / 3.0;
    NoiseFit {
        white,
        random_walk,
        instability: Some(s_min / 0.664),
        instability_tau_s: Some(tau_min),
        white_rel_sigma: white.and_then(|_| rel(&|t| n2.max(0.0) / t / model(t))),
        random_walk_rel_sigma: random_walk.and_then(|_| rel(&|t| k2.max(0.0) * t / 3.0 / model(t))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn cluster_sizes_are_increasing_log_spaced_multiples_of_their_stride() {
        let m = cluster_sizes(100_000, 10);
        assert_eq!(m[0], 1);
        assert!(m.windows(2).all(|w| w[0] < w[1]));
        assert!(*m.last().unwrap() <= 100_000);
        assert!(m.len() > 40 && m.len() < 55, "{}", m.len());
        assert!(m.iter().all(|&m| m % stride_of(m) == 0));
        assert_eq!(stride_of(127), 1);
        assert_eq!(stride_of(128), 2);
        assert_eq!(stride_of(100_000), 1024);
    }

    #[test]
    fn memory_does_not_grow_with_the_longest_tau() {
        let small = AllanAccumulator::new(cluster_sizes(10_000, 10)).memory_bytes();
        let huge = AllanAccumulator::new(cluster_sizes(100_000_000, 10)).memory_bytes();
        // m up to 1e8 (a month at 1 kHz): one ring of at most 257 values per power-of-two
        // stride, about 24 strides: kilobytes, growing with log(m), not with m.
        assert!(huge < 256 * 1024, "{huge} bytes");
        assert!(huge < 8 * small, "{small} -> {huge}");
    }

    #[test]
    fn matches_the_direct_overlapping_formula() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let nd = Normal::new(0.0, 1.0).unwrap();
        let y: Vec<f64> = (0..2000).map(|_| nd.sample(&mut rng)).collect();
        let tau0 = 0.01;
        // 200 has stride 2 (a term every other k), 130 is rounded to 130 (stride 2).
        let ms = vec![1, 3, 10, 50, 130, 200];
        let mut acc = AllanAccumulator::new(ms.clone());
        for v in &y {
            acc.push(&Vector3::new(*v, 2.0 * v, 0.0));
        }
        let curve = acc.curve(tau0);
        let mut x = vec![0.0];
        for v in &y {
            x.push(x.last().unwrap() + v * tau0);
        }
        for (p, &m) in curve.iter().zip(&ms) {
            let n = y.len();
            let stride = stride_of(m);
            let mut s = 0.0;
            let mut terms = 0;
            // Terms end at k + 2m, a multiple of the stride.
            for k in (0..=(n - 2 * m)).filter(|k| (k + 2 * m) % stride == 0) {
                let d = x[k + 2 * m] - 2.0 * x[k + m] + x[k];
                s += d * d;
                terms += 1;
            }
            let tau = m as f64 * tau0;
            let want = (s / (2.0 * tau * tau * terms as f64)).sqrt();
            assert_eq!(p.terms as usize, terms);
            assert!((p.adev[0] - want).abs() < 1e-12 * want, "m {m}");
            assert!((p.adev[1] - 2.0 * want).abs() < 1e-12 * want);
            assert_eq!(p.adev[2], 0.0);
        }
    }

    /// Exact Allan variance of a stationary sequence with autocovariance `c(d)`, cluster `m`:
    /// `Var(sum of the second cluster - sum of the first) / (2 m^2)`.
    fn avar_exact(c: &dyn Fn(i64) -> f64, m: usize) -> f64 {
        let m = m as i64;
        let mut v = 0.0;
        for d in -(m - 1)..m {
            v += (m - d.abs()) as f64 * (2.0 * c(d) - c(d + m) - c(d - m));
        }
        v / (2.0 * (m * m) as f64)
    }

    #[test]
    fn coloured_noise_curve_and_its_flat_minimum_match_the_exact_allan_variance() {
        // White noise plus five Gauss-Markov processes of equal variance with time constants a
        // half decade apart: a curve that falls, flattens (as flicker noise does) and rises
        // again. Its exact Allan variance follows from the autocovariance; the streamed,
        // strided estimate must match it within its statistical uncertainty everywhere, and
        // its minimum gives the bias instability.
        let (tau0, n): (f64, usize) = (0.01, 400_000);
        let white = 0.002; // per-sample standard deviation
        let sigma = 0.001;
        let ts: [f64; 5] = [1.0, 3.16, 10.0, 31.6, 100.0];
        let phis: Vec<f64> = ts.iter().map(|t| (-tau0 / t).exp()).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let nd = Normal::new(0.0, 1.0).unwrap();
        let ms = cluster_sizes(n / 9, 10);
        let mut acc = AllanAccumulator::new(ms);
        let mut gm: Vec<f64> = ts.iter().map(|_| sigma * nd.sample(&mut rng)).collect();
        for _ in 0..n {
            let mut y = white * nd.sample(&mut rng);
            for (b, phi) in gm.iter_mut().zip(&phis) {
                *b = phi * *b + (1.0 - phi * phi).sqrt() * sigma * nd.sample(&mut rng);
                y += *b;
            }
            acc.push(&Vector3::new(y, 0.0, 0.0));
        }
        let c = |d: i64| {
            let mut v = if d == 0 { white * white } else { 0.0 };
            for phi in &phis {
                v += sigma * sigma * phi.powi(d.unsigned_abs() as i32);
            }
            v
        };
        let curve = acc.curve(tau0);
        for p in &curve {
            let m = (p.tau_s / tau0).round() as usize;
            let exact = avar_exact(&c, m).sqrt();
            let rel = adev_rel_sigma(n, m);
            let z = (p.adev[0] / exact - 1.0).abs() / rel;
            assert!(
                z < 4.5,
                "tau {} s: {} vs exact {exact} ({z:.1} sigma)",
                p.tau_s,
                p.adev[0]
            );
        }
        // The reported instability is the curve's minimum, and right where it lies.
        let fit = fit_axis(&curve, 0, n, tau0);
        let (b, tau_b) = (fit.instability.unwrap(), fit.instability_tau_s.unwrap());
        let m_b = (tau_b / tau0).round() as usize;
        let exact_b = avar_exact(&c, m_b).sqrt();
        let z = (b * 0.664 / exact_b - 1.0).abs() / adev_rel_sigma(n, m_b);
        assert!(
            z < 4.5,
            "B {b} at {tau_b} s vs exact {} ({z:.1} sigma)",
            exact_b / 0.664
        );
    }

    #[test]
    fn white_noise_and_random_walk_are_recovered_within_their_uncertainty() {
        // 200k samples at 100 Hz: white density N and random walk K, crossover near 30 s.
        let (rate, n) = (100.0, 200_000usize);
        let tau0: f64 = 1.0 / rate;
        let (big_n, big_k) = (0.01, 0.001);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let nd = Normal::new(0.0, 1.0).unwrap();
        let mut ms = cluster_sizes(n / 5, 10);
        ms.retain(|&m| m >= 1);
        let mut acc = AllanAccumulator::new(ms);
        let mut bias = 0.0;
        for _ in 0..n {
            bias += big_k * tau0.sqrt() * nd.sample(&mut rng);
            let w = big_n / tau0.sqrt() * nd.sample(&mut rng);
            acc.push(&Vector3::new(w + bias, w + bias, w + bias));
        }
        let fit = fit_axis(&acc.curve(tau0), 0, n, tau0);
        let w = fit.white.unwrap();
        let w_sig = fit.white_rel_sigma.unwrap();
        assert!((w / big_n - 1.0).abs() < 3.0 * w_sig, "{fit:?}");
        let k = fit.random_walk.expect("a +1/2 slope in 2000 s");
        let k_sig = fit.random_walk_rel_sigma.unwrap();
        // Few independent clusters at long taus: tens of percent.
        assert!(k_sig > 0.05 && k_sig < 0.6, "{fit:?}");
        assert!((k / big_k - 1.0).abs() < 3.0 * k_sig, "{fit:?}");
    }
}
