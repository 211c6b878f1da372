//! Small samples: the degrees of freedom of a clustered variance and what they do to the
//! reported standard deviation.
//!
//! A sandwich estimated from `C` clusters carries about `C - p` independent pieces of
//! information on `p` parameters, fewer when a few clusters weigh most. With 40 poses that
//! does not matter; with 10 the accelerometer's nine parameters leave about one, and the
//! variance itself is then a guess: the true error over the reported sigma follows a
//! Student t, not a normal, and "within 2 sigma" covers far less than 95 %.
//!
//! - **Degrees of freedom** per parameter by Bell and McCaffrey's rule (2002) for the CR2
//!   sandwich: under a working model of independent residuals of one variance, the estimate
//!   of `c^T Cov c` is the quadratic form `e^T M e` with `M = sum_c b_c b_c^T`,
//!   `b_c = (I - H)_{., c} (I - H_cc)^-1/2 X_c P c`, and Satterthwaite's match of its first
//!   two moments gives `(tr M)^2 / tr M^2`. Everything reduces to 9 x 9 products per cluster
//!   ([`ClusterDof`]): `b_c . b_d = delta_cd n_c - s_c^T P s_d` with `n_c = |a_c|^2` and
//!   `s_c = X_c^T a_c`.
//! - **Terms added to a sandwich** (a drift, a propagated covariance) combine by
//!   Satterthwaite ([`combine`]): each brings its own degrees of freedom, infinite for a
//!   term taken as known.
//! - **The reported sigma** is the first-order one times [`inflation`]: the smallest factor at
//!   or above 1 that makes 2 sigma a 95 % and 3 sigma a 99 % interval of a t with those
//!   degrees of freedom. It vanishes with many clusters (1.04 at 20 degrees of freedom, 1 in
//!   the limit). Below [`MIN_DOF`] no factor gives both bands (the t's tails are too heavy)
//!   and the parameter is reported as not determined.
//!
//! Pure functions, no state; never NaN for finite input (degrees of freedom of a zero or
//! non-finite variance are infinite, and an infinite count gives the factor 1).

use nalgebra::{DMatrix, DVector};

/// Below this many degrees of freedom a standard deviation is not reported: at 2 the factor
/// that makes 3 sigma a 99 % interval already puts 2 sigma at 97.8 %, and at 1 no factor keeps
/// 2 sigma under 98 % and 3 sigma above 99 % at once.
pub const MIN_DOF: f64 = 2.0;

/// What one cluster gives the degrees of freedom of every parameter: `n[k] = |a_c|^2` and
/// `s[., k] = X_c^T a_c` for the contrast of parameter `k` (module doc).
pub struct ClusterDof {
    pub n: DVector<f64>,
    pub s: DMatrix<f64>,
}

/// Bell and McCaffrey's degrees of freedom of each parameter's variance, from every cluster's
/// [`ClusterDof`] and the pseudo-inverse `pinv` of the normal matrix. Infinite for a parameter
/// whose variance is zero.
pub fn bell_mccaffrey(pinv: &DMatrix<f64>, clusters: &[ClusterDof]) -> Vec<f64> {
    let n_par = pinv.nrows();
    let ps: Vec<DMatrix<f64>> = clusters.iter().map(|c| pinv * &c.s).collect();
    (0..n_par)
        .map(|k| {
            let (mut tr, mut tr2) = (0.0, 0.0);
            for (i, ci) in clusters.iter().enumerate() {
                let si = ci.s.column(k);
                tr += ci.n[k] - si.dot(&ps[i].column(k));
                for (j, cj) in clusters.iter().enumerate() {
                    let mut b = -si.dot(&ps[j].column(k));
                    if i == j {
                        b += cj.n[k];
                    }
                    tr2 += b * b;
                }
            }
            if tr2 > 0.0 && tr.is_finite() && tr2.is_finite() {
                tr * tr / tr2
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// Satterthwaite's degrees of freedom of a sum of variances, each `(variance, dof)`.
pub fn combine(parts: &[(f64, f64)]) -> f64 {
    let total: f64 = parts.iter().map(|p| p.0.max(0.0)).sum();
    let denom: f64 = parts
        .iter()
        .filter(|p| p.1.is_finite() && p.1 > 0.0)
        .map(|p| p.0.max(0.0).powi(2) / p.1)
        .sum();
    if denom > 0.0 && total.is_finite() {
        total * total / denom
    } else {
        f64::INFINITY
    }
}

/// The factor on a first-order standard deviation with `dof` degrees of freedom (module doc);
/// `None` below [`MIN_DOF`].
pub fn inflation(dof: f64) -> Option<f64> {
    if dof.is_nan() || dof < MIN_DOF {
        return None;
    }
    if dof.is_infinite() || dof > 1e6 {
        return Some(1.0);
    }
    let two = t_quantile(0.975, dof) / 2.0;
    let three = t_quantile(0.995, dof) / 3.0;
    Some(two.max(three).max(1.0))
}

/// The `p` quantile (`0.5 < p < 1`) of Student's t with `dof > 0` degrees of freedom, by
/// bisection on [`t_cdf`] (to a relative 1e-10: far below what a coverage can show).
pub fn t_quantile(p: f64, dof: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    while t_cdf(hi, dof) < p && hi < 1e12 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-10 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The distribution function of Student's t with `dof` degrees of freedom.
pub fn t_cdf(t: f64, dof: f64) -> f64 {
    let tail = 0.5 * inc_beta(0.5 * dof, 0.5, dof / (dof + t * t));
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// The regularised incomplete beta function `I_x(a, b)`, by its continued fraction (evaluated
/// with the modified Lentz method) on the side of `x` where it converges fast.
fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_fraction(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_fraction(b, a, 1.0 - x) / b
    }
}

fn beta_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut c = 1.0;
    let mut d = 1.0 - (a + b) * x / (a + 1.0);
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        for num in [
            m * (b - m) * x / ((a + m2 - 1.0) * (a + m2)),
            -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0)),
        ] {
            d = 1.0 + num * d;
            if d.abs() < TINY {
                d = TINY;
            }
            c = 1.0 + num / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            h *= d * c;
        }
        if (d * c - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, nine terms: about 15 digits).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // Values from any t table (to the digits printed there).
        for (p, dof, want) in [
            (0.975, 1.0, 12.7062),
            (0.975, 2.0, 4.3027),
            (0.975, 3.0, 3.1824),
            (0.975, 10.0, 2.2281),
            (0.995, 2.0, 9.9248),
            (0.995, 5.0, 4.0321),
            (0.995, 30.0, 2.7500),
            (0.975, 1e5, 1.9600),
        ] {
            let got = t_quantile(p, dof);
            assert!(
                (got - want).abs() < 1e-4 * want,
                "t({p}, {dof}) = {got}, want {want}"
            );
        }
        // One degree of freedom is the Cauchy distribution: F(1) = 3/4 exactly.
        assert!((t_cdf(1.0, 1.0) - 0.75).abs() < 1e-12);
        assert!((t_cdf(-1.0, 1.0) - 0.25).abs() < 1e-12);
        // Half-integer and fractional degrees of freedom are continuous in between.
        let (a, b, c) = (
            t_quantile(0.975, 3.0),
            t_quantile(0.975, 3.5),
            t_quantile(0.975, 4.0),
        );
        assert!(a > b && b > c, "{a} {b} {c}");
    }

    #[test]
    fn the_factor_vanishes_with_many_degrees_of_freedom_and_refuses_too_few() {
        assert_eq!(inflation(f64::INFINITY), Some(1.0));
        assert_eq!(inflation(1.5), None);
        assert_eq!(inflation(f64::NAN), None);
        let at = |d: f64| inflation(d).unwrap_or(f64::NAN);
        assert!((at(1000.0) - 1.0).abs() < 1e-9);
        assert!((at(20.0) - 2.086 / 2.0).abs() < 1e-3, "{}", at(20.0));
        // Few: the 3-sigma band decides (t_0.995(3) = 5.841).
        assert!((at(3.0) - 5.8409 / 3.0).abs() < 1e-3, "{}", at(3.0));
        // Whatever the count, 2 sigma covers 95-98 % and 3 sigma at least 99 % of a t.
        for dof in [2.0, 2.5, 3.0, 4.0, 6.0, 10.0, 25.0, 100.0] {
            let f = at(dof);
            let cover = |k: f64| 2.0 * t_cdf(k * f, dof) - 1.0;
            assert!(
                (0.95 - 1e-9..=0.98).contains(&cover(2.0)),
                "{dof}: {}",
                cover(2.0)
            );
            assert!(cover(3.0) >= 0.99 - 1e-9, "{dof}: {}", cover(3.0));
        }
    }

    #[test]
    fn satterthwaite_of_one_part_is_its_own_and_known_parts_add_information() {
        assert_eq!(combine(&[(2.0, 5.0)]), 5.0);
        assert_eq!(combine(&[(2.0, f64::INFINITY)]), f64::INFINITY);
        // A known part of the same size doubles the information: (2v)^2 / (v^2 / 5) = 20.
        assert!((combine(&[(1.0, 5.0), (1.0, f64::INFINITY)]) - 20.0).abs() < 1e-12);
        // Two equal estimated parts: (2v)^2 / (2 v^2 / 5) = 10.
        assert!((combine(&[(1.0, 5.0), (1.0, 5.0)]) - 10.0).abs() < 1e-12);
    }

    /// Ordinary least squares with one observation per cluster: the CR2 sandwich is then
    /// the HC2 estimator, whose Bell-McCaffrey degrees of freedom for a mean of `n`
    /// observations are exactly `n - 1` (the t test of a mean).
    #[test]
    fn a_mean_of_n_single_observation_clusters_has_n_minus_1_degrees_of_freedom() {
        for n in [3usize, 5, 12] {
            // X = column of ones, P = 1/n, H_cc = 1/n, a_c = (1 - 1/n)^-1/2 / n.
            let pinv = DMatrix::from_element(1, 1, 1.0 / n as f64);
            let h = 1.0 / n as f64;
            let a = (1.0 - h).powf(-0.5) / n as f64;
            let clusters: Vec<ClusterDof> = (0..n)
                .map(|_| ClusterDof {
                    n: DVector::from_element(1, a * a),
                    s: DMatrix::from_element(1, 1, a),
                })
                .collect();
            let dof = bell_mccaffrey(&pinv, &clusters)[0];
            assert!((dof - (n - 1) as f64).abs() < 1e-9, "{n}: {dof}");
        }
    }
}
