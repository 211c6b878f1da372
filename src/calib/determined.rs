//! Which parameters the poses leave undetermined, and which poses would determine them.
//!
//! A parameter counts as **not determined** when its reported standard deviation is missing
//! (the data fix no value, or too few degrees of freedom to state one,
//! [`super::uncertainty::small_sample`]) or above [`MAX_SCALE_SIGMA`] (relative scale) or
//! [`MAX_MISALIGNMENT_SIGMA`] (misalignment, rad). Why these sizes: a MEMS unit leaves the
//! factory with gain errors of about 1-3 % and axis tilts of 0.5-1 deg (0.009-0.017 rad); with
//! a sigma of 0.3 % or 0.005 rad the 2-sigma interval spans a large part of that, so the
//! calibration of that parameter cannot be told from no calibration at all. A session of 40
//! varied poses gives about 0.01 % and 0.0002 rad: twenty times below the limits, so a
//! parameter over them points at the poses, not at the noise.
//!
//! Each finding names the poses that would determine it: an accelerometer scale wants gravity
//! along its axis; the misalignment between accelerometer axes `r` and `c` wants poses with
//! gravity between the two (both components large at once); a gyroscope column `c` (its scale
//! and the misalignments of the other axes onto it) wants pose changes that turn about `c`.
//!
//! Pure: standard deviations in, findings out.

use serde::Serialize;

use super::model::TriadParams;

/// Largest relative scale standard deviation that counts as determined (0.3 %).
pub const MAX_SCALE_SIGMA: f64 = 3e-3;
/// Largest misalignment standard deviation that counts as determined, rad.
pub const MAX_MISALIGNMENT_SIGMA: f64 = 5e-3;

const AXES: [char; 3] = ['X', 'Y', 'Z'];

/// Which triad.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Triad {
    Accelerometer,
    Gyroscope,
}

/// One parameter the poses do not determine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Undetermined {
    pub triad: Triad,
    /// `scale[a]` or `misalignment[r][c]`, as the report's layout names it.
    pub parameter: String,
    pub value: f64,
    /// Its standard deviation in the report's unit (relative for a scale), `None` when the
    /// report gives none.
    pub std_dev: Option<f64>,
    /// The poses that would determine it, in words.
    pub add: String,
}

impl Undetermined {
    /// The warning's sentence.
    pub fn sentence(&self) -> String {
        let what = match self.triad {
            Triad::Accelerometer => "accelerometer",
            Triad::Gyroscope => "gyroscope",
        };
        let sd = match self.std_dev {
            Some(s) if self.parameter.starts_with("scale") => {
                format!("sigma {:.2} %", 100.0 * s)
            }
            Some(s) => format!("sigma {s:.4} rad"),
            None => "no sigma (too few poses to state one)".to_string(),
        };
        format!(
            "{what} {} = {:.5} is not determined by the poses ({sd}): {}",
            self.parameter, self.value, self.add
        )
    }
}

/// A triad's reported standard deviations, in the report's layout (absolute scales); `None`
/// where the report gives none. The report's standard deviations are one
/// ([`report`](super::report) implements it: this module does not import the report).
pub trait Sigmas {
    fn scale(&self) -> [Option<f64>; 3];
    fn misalignment_rows(&self) -> [[Option<f64>; 3]; 3];
}

/// The parameters of one triad that are not determined: `sd` its reported standard
/// deviations, `scale` and `t` its estimated scales and misalignment matrix.
pub fn find(
    triad: Triad,
    sd: &impl Sigmas,
    scale: &[f64; 3],
    t: &[[f64; 3]; 3],
) -> Vec<Undetermined> {
    let mut out = Vec::new();
    for a in 0..3 {
        let rel = sd.scale()[a].map(|s| s / scale[a].abs().max(f64::MIN_POSITIVE));
        if !rel.is_some_and(|r| r <= MAX_SCALE_SIGMA) {
            out.push(Undetermined {
                triad,
                parameter: format!("scale[{a}]"),
                value: scale[a],
                std_dev: rel,
                add: match triad {
                    Triad::Accelerometer => {
                        format!(
                            "add poses with {0} pointing up and with {0} pointing down",
                            AXES[a]
                        )
                    }
                    Triad::Gyroscope => format!("add pose changes that turn about {}", AXES[a]),
                },
            });
        }
    }
    for r in 0..3 {
        for c in 0..3 {
            let free = match triad {
                Triad::Accelerometer => r < c,
                Triad::Gyroscope => r != c,
            };
            if !free {
                continue;
            }
            let s = sd.misalignment_rows()[r][c];
            if !s.is_some_and(|s| s <= MAX_MISALIGNMENT_SIGMA) {
                out.push(Undetermined {
                    triad,
                    parameter: format!("misalignment[{r}][{c}]"),
                    value: t[r][c],
                    std_dev: s,
                    add: match triad {
                        Triad::Accelerometer => format!(
                            "add poses with gravity between +{0} and +{1} and between +{0} and -{1} (both axes tilted about 45 deg from level)",
                            AXES[r], AXES[c]
                        ),
                        Triad::Gyroscope => format!("add pose changes that turn about {}", AXES[c]),
                    },
                });
            }
        }
    }
    out
}

/// [`find`] for both triads, the accelerometer's first: each with its standard deviations
/// and parameters.
pub fn find_both(
    acc: (&impl Sigmas, &TriadParams),
    gyr: (&impl Sigmas, &TriadParams),
) -> Vec<Undetermined> {
    let mut found = find(
        Triad::Accelerometer,
        acc.0,
        &acc.1.scale.into(),
        &super::model::rows(&acc.1.t),
    );
    found.extend(find(
        Triad::Gyroscope,
        gyr.0,
        &gyr.1.scale.into(),
        &super::model::rows(&gyr.1.t),
    ));
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sd {
        scale: [Option<f64>; 3],
        mis: [[Option<f64>; 3]; 3],
    }

    impl Sigmas for Sd {
        fn scale(&self) -> [Option<f64>; 3] {
            self.scale
        }
        fn misalignment_rows(&self) -> [[Option<f64>; 3]; 3] {
            self.mis
        }
    }

    fn sd(scale: [Option<f64>; 3], mis: [[Option<f64>; 3]; 3]) -> Sd {
        Sd { scale, mis }
    }

    const T: [[f64; 3]; 3] = [[1.0, 0.023, -0.001], [0.0, 1.0, 0.002], [0.0, 0.0, 1.0]];

    #[test]
    fn a_well_determined_triad_gives_nothing() {
        let k = [0.0012, 0.0011, 0.0012];
        let s = sd(
            [Some(1e-7), Some(1e-7), Some(1e-7)],
            [
                [Some(0.0), Some(2e-4), Some(2e-4)],
                [Some(0.0), Some(0.0), Some(2e-4)],
                [Some(0.0); 3],
            ],
        );
        assert!(find(Triad::Accelerometer, &s, &k, &T).is_empty());
    }

    #[test]
    fn a_loose_misalignment_is_named_with_its_value_sigma_and_the_poses_to_add() {
        // The AHRS recording of the field: misalignment 0.023 with sigma 0.110 rad.
        let k = [1.0, 1.0, 1.0];
        let s = sd(
            [Some(1e-4), Some(1e-4), Some(1e-4)],
            [
                [Some(0.0), Some(0.110), Some(2e-4)],
                [Some(0.0), Some(0.0), Some(2e-4)],
                [Some(0.0); 3],
            ],
        );
        let f = find(Triad::Accelerometer, &s, &k, &T);
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].parameter, "misalignment[0][1]");
        let text = f[0].sentence();
        assert!(
            text.contains("0.02300") && text.contains("sigma 0.1100 rad"),
            "{text}"
        );
        assert!(text.contains("between +X and +Y"), "{text}");
    }

    #[test]
    fn a_missing_sigma_and_a_loose_gyro_scale_are_both_findings() {
        let k = [1.0, 1.0, 1.0];
        let s = sd(
            [Some(1e-4), Some(4e-3), None],
            [
                [Some(0.0), Some(1e-4), Some(1e-4)],
                [Some(1e-4), Some(0.0), Some(1e-4)],
                [Some(1e-4), Some(1e-4), Some(0.0)],
            ],
        );
        let f = find(Triad::Gyroscope, &s, &k, &T);
        let names: Vec<&str> = f.iter().map(|u| u.parameter.as_str()).collect();
        assert_eq!(names, ["scale[1]", "scale[2]"]);
        assert!(
            f[0].sentence().contains("sigma 0.40 %"),
            "{}",
            f[0].sentence()
        );
        assert!(f[1].sentence().contains("no sigma"), "{}", f[1].sentence());
        assert!(f[1].add.contains("turn about Z"));
    }
}
