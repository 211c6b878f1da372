//! One figure per sensor out of three axes, as Kalibr's `imu.yaml` takes them, and an estimate
//! of how much longer to record when no axis shows a random walk.
//!
//! Kalibr has one noise density and one random walk per sensor. The largest of the axes is the
//! safe choice: a filter that trusts the IMU a little less than it could stays consistent, one
//! that trusts it more than it should does not. An axis whose curve does not show the slope a
//! figure is read from says nothing about that figure, so it is left out instead of holding
//! back the other two: on an hour of still data the random walk of one axis can still be
//! hidden under its bias-instability floor while the others show it. The axes left out are
//! named ([`SensorFigure::note`]) so the choice stays visible. Only when no axis shows a figure
//! is there nothing to write; for the random walk, [`longer_recording`] then estimates from the
//! curve how long a recording would have to be. [`MissingFigure`] says so in words, and
//! [`KalibrRefused`] is the error of an imu.yaml that cannot be written (the binary maps it to
//! exit code 65, EX_DATAERR, as a calibration the data cannot support).

use serde::Serialize;

use super::allan::{NoiseFit, SLOPE_TOLERANCE};
use super::analyze::{NoiseOptions, TriadNoise};

/// The axis names, in the order of [`TriadNoise::fits`].
pub const AXES: [&str; 3] = ["x", "y", "z"];

/// A figure of a [`NoiseFit`] that Kalibr takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Figure {
    /// The white-noise density `N`, read off the `-1/2` slope.
    WhiteNoise,
    /// The bias random walk `K`, read off the `+1/2` slope.
    RandomWalk,
}

impl Figure {
    /// This figure of one axis.
    pub fn of(self, fit: &NoiseFit) -> Option<f64> {
        match self {
            Self::WhiteNoise => fit.white,
            Self::RandomWalk => fit.random_walk,
        }
    }

    /// The slope of the Allan deviation it is read from.
    pub fn slope(self) -> &'static str {
        match self {
            Self::WhiteNoise => "-1/2",
            Self::RandomWalk => "+1/2",
        }
    }
}

/// One sensor's figure: the largest of the axes that show it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFigure {
    pub figure: Figure,
    /// The largest of the axes that show it; `None` when no axis does.
    pub value: Option<f64>,
    /// Per axis (x, y, z): whether its curve shows the figure.
    pub shown: [bool; 3],
}

impl SensorFigure {
    /// `figure` of the three axes' fits.
    pub fn of(fits: &[NoiseFit; 3], figure: Figure) -> Self {
        // A figure that is not a positive number is as good as none (Kalibr refuses it).
        let values = fits.map(|f| figure.of(&f).filter(|v| v.is_finite() && *v > 0.0));
        Self {
            figure,
            value: values.iter().flatten().copied().reduce(f64::max),
            shown: values.map(|v| v.is_some()),
        }
    }

    /// Whether every axis shows it.
    pub fn is_complete(&self) -> bool {
        self.shown.iter().all(|s| *s)
    }

    /// The names of the axes that show it (`true`) or do not (`false`).
    pub fn axes(&self, shown: bool) -> Vec<&'static str> {
        AXES.iter()
            .zip(self.shown)
            .filter(|(_, s)| *s == shown)
            .map(|(a, _)| *a)
            .collect()
    }

    /// Which axes the value comes from when some show none, e.g. `largest of x, z; y shows no
    /// +1/2 slope (the recording is too short for it on that axis)`. `None` when all three show
    /// it (nothing to add) or none does (there is no value).
    pub fn note(&self) -> Option<String> {
        let (used, missing) = (self.axes(true), self.axes(false));
        if used.is_empty() || missing.is_empty() {
            return None;
        }
        let from = match used.as_slice() {
            [one] => format!("{one} alone"),
            _ => format!("largest of {}", used.join(", ")),
        };
        let one = missing.len() == 1;
        let why = match self.figure {
            Figure::RandomWalk => format!(
                "the recording is too short for it on {}",
                if one { "that axis" } else { "those axes" }
            ),
            Figure::WhiteNoise => format!(
                "white noise does not dominate {} shortest averaging times",
                if one { "its" } else { "their" }
            ),
        };
        Some(format!(
            "{from}; {} {} no {} slope ({why})",
            missing.join(", "),
            if one { "shows" } else { "show" },
            self.figure.slope()
        ))
    }
}

/// The local slope [`random_walk_tau`] asks of the model curve: inside the fit's acceptance
/// (`+1/2` within [`SLOPE_TOLERANCE`]) with a margin, since the last points of a curve rest on
/// few independent clusters and scatter.
pub const RISE_SLOPE: f64 = 0.5 - SLOPE_TOLERANCE + 0.05;

/// The averaging time (s) at which the `+1/2` slope of a bias random walk would show on an axis
/// whose curve has none, with the random walk as large as the curve allows: an estimate, and a
/// lower bound in the sense that a smaller random walk shows later.
///
/// `white` is the axis' white-noise density `N`, `minimum` the `(tau, sigma)` of its curve's
/// minimum and `end` that of its longest tau. The rule:
///
/// - Beyond the measured range the curve is modelled as
///   `sigma^2 = N^2 / tau + F^2 + K^2 tau / 3`: white noise, a flat floor `F` (the part of the
///   minimum white noise does not explain, `F^2 = sigma_min^2 - N^2 / tau_min`; flicker noise,
///   the bias instability, keeps the curve flat) and the random walk.
/// - The random-walk term alone cannot exceed the curve: `K^2 tau_end / 3 <= sigma_end^2`, so
///   `K` is at most `K_max = sigma_end sqrt(3 / tau_end)`.
/// - The fit reads `K` off points whose local slope `d ln sigma / d ln tau
///   = (K^2 tau / 3 - N^2 / tau) / (2 sigma^2)` is near `+1/2`; with `K_max` the model reaches
///   [`RISE_SLOPE`] where `(1/2 - s) K^2 tau^2 / 3 - s F^2 tau - (1/2 + s) N^2 = 0`. Against a
///   flat floor alone that is where `K sqrt(tau / 3)` is twice the floor (4 `tau_end`); against
///   white noise alone, at 3 `tau_end`.
/// - At least 2 `tau_end`: the fit found no slope within the measured range, so it takes new
///   points beyond it to show one.
///
/// `None` when the curve gives no bound (no positive deviation at `end`, or values that are not
/// finite).
pub fn random_walk_tau(white: Option<f64>, minimum: (f64, f64), end: (f64, f64)) -> Option<f64> {
    let (tau_min, s_min) = minimum;
    let (tau_end, s_end) = end;
    let usable = |v: f64| v.is_finite() && v > 0.0;
    if !(usable(tau_min) && usable(tau_end) && usable(s_end) && s_min.is_finite()) {
        return None;
    }
    // K_max^2 / 3.
    let a = s_end * s_end / tau_end;
    let b = white.filter(|n| usable(*n)).map_or(0.0, |n| n * n);
    let f = (s_min * s_min - b / tau_min).max(0.0);
    let s = RISE_SLOPE;
    // The positive root of (1/2 - s) a tau^2 - s f tau - (1/2 + s) b = 0.
    let tau = (s * f + ((s * f).powi(2) + 4.0 * (0.5 - s) * (0.5 + s) * a * b).sqrt())
        / (2.0 * (0.5 - s) * a);
    usable(tau).then(|| tau.max(2.0 * tau_end))
}

/// How long a recording would have to be for a random walk to show ([`longer_recording`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LongerRecording {
    /// The averaging time (s) the curve would have to reach.
    pub tau_s: f64,
    /// The length (s) of a recording whose curve reaches it (`tau_s / max_tau_fraction`).
    pub duration_s: f64,
    /// How much longer (s) than the analysed recording; 0 when only the cap on tau is in the way.
    pub more_s: f64,
    /// The cap on tau ([`NoiseOptions::max_tau_s`]) when it is below `tau_s`: it has to be
    /// raised too.
    pub max_tau_cap_s: Option<f64>,
}

/// The recording `r` would need for its random walk to show on at least one axis (one is
/// enough for Kalibr): [`random_walk_tau`] of each axis, the earliest of them, and the length
/// whose curve reaches that far (it runs to `max_tau_fraction` of the recording). An estimate;
/// `None` when no axis' curve gives one.
pub fn longer_recording(r: &TriadNoise, opts: &NoiseOptions) -> Option<LongerRecording> {
    let tau = (0..3)
        .filter_map(|axis| {
            let pts = r
                .curve
                .iter()
                .map(|p| (p.tau_s, p.adev[axis]))
                .filter(|(_, s)| s.is_finite() && *s > 0.0);
            let end = pts.clone().next_back()?;
            let minimum = pts.min_by(|a, b| a.1.total_cmp(&b.1))?;
            random_walk_tau(r.fits[axis].white, minimum, end)
        })
        .min_by(f64::total_cmp)?;
    let fraction = opts.max_tau_fraction;
    if !(fraction.is_finite() && fraction > 0.0) {
        return None;
    }
    let duration = tau / fraction;
    Some(LongerRecording {
        tau_s: tau,
        duration_s: duration,
        more_s: (duration - r.duration_s).max(0.0),
        max_tau_cap_s: opts.max_tau_s.filter(|cap| *cap < tau),
    })
}

/// A figure of imu.yaml that no axis of a sensor shows.
#[derive(Debug, Clone, PartialEq)]
pub enum MissingFigure {
    WhiteNoise {
        sensor: &'static str,
    },
    RandomWalk {
        sensor: &'static str,
        /// The estimate of the recording that would show it (`None`: the curve gives none).
        longer: Option<LongerRecording>,
    },
}

/// `s` seconds as a recording length, rounded up: the estimate is a lower bound.
fn length(s: f64) -> String {
    if s >= 3600.0 {
        format!("{:.1} h", (s / 360.0).ceil() / 10.0)
    } else if s >= 60.0 {
        format!("{:.0} min", (s / 60.0).ceil())
    } else {
        format!("{:.0} s", s.ceil())
    }
}

fn seconds(s: f64) -> String {
    if s >= 10.0 {
        format!("{s:.0}")
    } else {
        format!("{s:.3}")
    }
}

impl std::fmt::Display for MissingFigure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::WhiteNoise { sensor } => write!(
                f,
                "{sensor} white noise could not be read off the curve (no axis shows the -1/2 \
                 slope): it shows at the shortest averaging times, where a longer recording \
                 changes little (--plot shows what the curve does there)"
            ),
            Self::RandomWalk { sensor, longer } => {
                write!(
                    f,
                    "{sensor} random walk could not be read off the curve (no axis shows the +1/2 \
                     slope): "
                )?;
                let Some(l) = longer else {
                    return write!(f, "record longer");
                };
                let tau = seconds(l.tau_s);
                let reach = format!("1/{:.0}", l.duration_s / l.tau_s);
                match (l.more_s > 0.0, l.max_tau_cap_s) {
                    (true, cap) => {
                        write!(
                            f,
                            "record at least about {} more (an estimate from the curve: it would \
                             need tau up to {tau} s, and the curve runs to {reach} of the \
                             recording)",
                            length(l.more_s)
                        )?;
                        match cap {
                            Some(cap) => write!(
                                f,
                                ", and raise --max-tau to at least {tau} s (it stops the curve at \
                                 {} s)",
                                seconds(cap)
                            ),
                            None => Ok(()),
                        }
                    }
                    (false, Some(cap)) => write!(
                        f,
                        "raise --max-tau to at least {tau} s (it stops the curve at {} s, and the \
                         recording is long enough to reach that, by an estimate from the curve)",
                        seconds(cap)
                    ),
                    // The recording already reaches the estimate and nothing caps the curve:
                    // the estimate has nothing to add.
                    (false, None) => write!(f, "record longer"),
                }
            }
        }
    }
}

/// imu.yaml refused: the figures no axis of a sensor shows, listed in one message (`; `
/// between figures).
#[derive(Debug, thiserror::Error)]
#[error("imu.yaml not written: {}", .0.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
pub struct KalibrRefused(pub Vec<MissingFigure>);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise::allan::AdevPoint;

    fn fit(white: Option<f64>, random_walk: Option<f64>) -> NoiseFit {
        NoiseFit {
            white,
            random_walk,
            instability: None,
            instability_tau_s: None,
            white_rel_sigma: None,
            random_walk_rel_sigma: None,
        }
    }

    #[test]
    fn the_figure_is_the_largest_of_the_axes_that_show_it() {
        let fits = [
            fit(Some(2.0e-3), Some(8.9e-5)),
            fit(Some(2.1e-3), None),
            fit(Some(1.9e-3), Some(1.1e-4)),
        ];
        let rw = SensorFigure::of(&fits, Figure::RandomWalk);
        assert_eq!(rw.value, Some(1.1e-4));
        assert_eq!(rw.shown, [true, false, true]);
        assert!(!rw.is_complete());
        assert_eq!(
            rw.note().as_deref(),
            Some(
                "largest of x, z; y shows no +1/2 slope (the recording is too short for it on \
                 that axis)"
            )
        );
        // Complete: the largest of all three, nothing to add.
        let white = SensorFigure::of(&fits, Figure::WhiteNoise);
        assert_eq!(white.value, Some(2.1e-3));
        assert!(white.is_complete());
        assert_eq!(white.note(), None);
    }

    #[test]
    fn one_axis_is_enough_and_none_gives_no_value() {
        let one = [
            fit(None, None),
            fit(None, Some(3.0e-5)),
            fit(Some(f64::NAN), Some(0.0)),
        ];
        let rw = SensorFigure::of(&one, Figure::RandomWalk);
        assert_eq!(rw.value, Some(3.0e-5));
        assert_eq!(rw.axes(false), ["x", "z"]);
        assert_eq!(
            rw.note().as_deref(),
            Some(
                "y alone; x, z show no +1/2 slope (the recording is too short for it on those \
                 axes)"
            )
        );
        let white = SensorFigure::of(&one, Figure::WhiteNoise);
        assert_eq!(white.value, None);
        assert_eq!(white.shown, [false; 3]);
        assert_eq!(white.note(), None);
    }

    /// The local slope of `sigma^2 = N^2 / tau + F^2 + K^2 tau / 3`.
    fn model_slope(n: f64, f: f64, k: f64, tau: f64) -> f64 {
        let (w, r) = (n * n / tau, k * k * tau / 3.0);
        0.5 * (r - w) / (w + f * f + r)
    }

    #[test]
    fn against_white_noise_alone_the_slope_shows_at_three_times_the_longest_tau() {
        let n = 1.0e-3;
        let end = (400.0, n / 400f64.sqrt());
        let tau = random_walk_tau(Some(n), end, end).expect("an estimate");
        assert!((tau / 1200.0 - 1.0).abs() < 1e-12, "{tau}");
    }

    #[test]
    fn against_a_flat_floor_the_walk_must_rise_to_twice_it() {
        let floor = 7.5e-4;
        let tau = random_walk_tau(None, (40.0, floor), (400.0, floor)).expect("an estimate");
        assert!((tau / 1600.0 - 1.0).abs() < 1e-12, "{tau}");
        let k_max = floor * (3.0f64 / 400.0).sqrt();
        assert!((k_max * (tau / 3.0).sqrt() / floor - 2.0).abs() < 1e-12);
    }

    #[test]
    fn the_model_curve_reaches_the_rise_slope_exactly_there() {
        // White noise and a floor both matter: the closed form must be the root of the slope
        // condition, and the slope must still be short of it a little earlier.
        for (n, floor, tau_min, tau_end) in [
            (2.0e-3f64, 3.0e-4f64, 40.0f64, 400.0f64),
            (1.2e-4, 2.0e-5, 12.0, 390.0),
            (5.0e-3, 1.0e-4, 100.0, 270.0),
        ] {
            let s_min = (n * n / tau_min + floor * floor).sqrt();
            let s_end = (n * n / tau_end + floor * floor).sqrt();
            let tau = random_walk_tau(Some(n), (tau_min, s_min), (tau_end, s_end)).expect("tau");
            let k_max = s_end * (3.0 / tau_end).sqrt();
            let slope = model_slope(n, floor, k_max, tau);
            assert!((slope - RISE_SLOPE).abs() < 1e-9, "{n} {floor}: {slope}");
            assert!(model_slope(n, floor, k_max, 0.98 * tau) < RISE_SLOPE);
            assert!(
                tau > 3.0 * tau_end && tau < 4.0 * tau_end,
                "{tau} vs {tau_end}"
            );
        }
    }

    #[test]
    fn a_curve_rising_at_its_end_still_needs_new_points() {
        // The end is three times the floor: by the model the slope would already show, but the
        // fit found none, so the estimate asks for an octave more.
        let tau = random_walk_tau(Some(1e-3), (40.0, 1e-4), (400.0, 3e-4)).expect("tau");
        assert_eq!(tau, 800.0);
    }

    #[test]
    fn no_bound_no_estimate() {
        assert_eq!(random_walk_tau(Some(1e-3), (1.0, 0.0), (10.0, 0.0)), None);
        assert_eq!(random_walk_tau(None, (1.0, 1e-3), (f64::NAN, 1e-3)), None);
        assert_eq!(
            random_walk_tau(None, (1.0, 1e-3), (10.0, f64::INFINITY)),
            None
        );
    }

    /// A white-noise-only triad of `duration` seconds whose curve ends at `tau_end`: axis `i`'s
    /// density is `n[i]`.
    fn white_triad(n: [f64; 3], duration: f64, tau_end: f64) -> TriadNoise {
        let taus = [0.01, 0.1, 1.0, 10.0, tau_end];
        TriadNoise {
            samples: (duration * 100.0) as usize + 1,
            duration_s: duration,
            rate_hz: 100.0,
            gaps: 0,
            curve: taus
                .iter()
                .map(|&tau| AdevPoint {
                    tau_s: tau,
                    adev: n.map(|n| n / tau.sqrt()),
                    terms: 1,
                })
                .collect(),
            fits: n.map(|n| fit(Some(n), None)),
            memory_bytes: 0,
        }
    }

    #[test]
    fn the_recording_must_reach_the_earliest_axis_nine_times_over() {
        // White noise alone: each axis needs 3 tau_end whatever its level, the same 3x.
        let r = white_triad([1e-3, 2e-3, 3e-3], 900.0, 100.0);
        let opts = NoiseOptions::default();
        let l = longer_recording(&r, &opts).expect("an estimate");
        assert!((l.tau_s / 300.0 - 1.0).abs() < 1e-12, "{l:?}");
        assert!((l.duration_s / 2700.0 - 1.0).abs() < 1e-12, "{l:?}");
        assert!((l.more_s / 1800.0 - 1.0).abs() < 1e-12, "{l:?}");
        assert_eq!(l.max_tau_cap_s, None);

        // One axis with a floor needs more than the others: the earliest one counts.
        let mut r = white_triad([1e-3, 1e-3, 1e-3], 900.0, 100.0);
        for p in &mut r.curve {
            p.adev[0] = (p.adev[0].powi(2) + 1e-8).sqrt();
            p.adev[2] = (p.adev[2].powi(2) + 1e-8).sqrt();
        }
        let l = longer_recording(&r, &opts).expect("an estimate");
        assert!((l.tau_s / 300.0 - 1.0).abs() < 1e-12, "{l:?}");
    }

    #[test]
    fn a_cap_on_tau_below_the_estimate_is_reported() {
        // 9000 s would reach 1000 s, but the curve was cut at 100 s: the length is enough, the
        // cap is what is in the way.
        let r = white_triad([1e-3; 3], 9000.0, 100.0);
        let opts = NoiseOptions {
            max_tau_s: Some(100.0),
            ..NoiseOptions::default()
        };
        let l = longer_recording(&r, &opts).expect("an estimate");
        assert!((l.tau_s / 300.0 - 1.0).abs() < 1e-12, "{l:?}");
        assert_eq!(l.more_s, 0.0, "{l:?}");
        assert_eq!(l.max_tau_cap_s, Some(100.0));
        // Without the cap, nothing to raise.
        let l = longer_recording(&r, &NoiseOptions::default()).expect("an estimate");
        assert_eq!(l.max_tau_cap_s, None);
    }

    fn walk(tau_s: f64, more_s: f64, max_tau_cap_s: Option<f64>) -> MissingFigure {
        MissingFigure::RandomWalk {
            sensor: "accelerometer",
            longer: Some(LongerRecording {
                tau_s,
                duration_s: 9.0 * tau_s,
                more_s,
                max_tau_cap_s,
            }),
        }
    }

    #[test]
    fn the_refusal_says_how_much_longer_rounded_up() {
        let m = walk(1400.0, 9000.0, None).to_string();
        assert!(
            m.ends_with(
                "no axis shows the +1/2 slope): record at least about 2.5 h more (an estimate \
                 from the curve: it would need tau up to 1400 s, and the curve runs to 1/9 of the \
                 recording)"
            ),
            "{m}"
        );
        // 2.46 h is "at least about 2.5 h", 20.1 min "21 min": the estimate is a lower bound.
        assert!(walk(1400.0, 8856.0, None)
            .to_string()
            .contains("about 2.5 h more"));
        assert!(walk(200.0, 1206.0, None)
            .to_string()
            .contains("about 21 min more"));
        let m = walk(200.0, 1206.0, Some(60.0)).to_string();
        assert!(
            m.ends_with(
                "recording), and raise --max-tau to at least 200 s (it stops the curve at 60 s)"
            ),
            "{m}"
        );
    }

    #[test]
    fn a_cap_on_tau_alone_asks_to_raise_it() {
        let m = walk(60.0, 0.0, Some(20.0)).to_string();
        assert!(
            m.ends_with(
                "no axis shows the +1/2 slope): raise --max-tau to at least 60 s (it stops the \
                 curve at 20 s, and the recording is long enough to reach that, by an estimate \
                 from the curve)"
            ),
            "{m}"
        );
        // No ";": that separates the figures of one refusal.
        assert!(!m.contains(';'), "{m}");
    }

    #[test]
    fn refusals_of_several_figures_are_listed_in_one_message() {
        let e = KalibrRefused(vec![
            MissingFigure::WhiteNoise {
                sensor: "gyroscope",
            },
            MissingFigure::RandomWalk {
                sensor: "gyroscope",
                longer: None,
            },
        ]);
        let m = e.to_string();
        assert!(
            m.starts_with("imu.yaml not written: gyroscope white noise"),
            "{m}"
        );
        assert!(m.ends_with("; gyroscope random walk could not be read off the curve (no axis shows the +1/2 slope): record longer"), "{m}");
        assert_eq!(
            m.matches("; ").count(),
            1,
            "one separator between figures: {m}"
        );
    }
}
