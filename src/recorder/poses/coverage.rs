//! Coverage of the sphere of gravity directions by the poses (the initial one included): how
//! evenly the directions spread, and which axes have pointed up.
//!
//! The spread is the calibrator's own measure (`calib::quality::coverage_eigenvalues`) held
//! to its warning level, so "good" here means the report will not warn about the coverage of
//! these directions; every axis pointing up once is asked for in addition, so that the user
//! has a simple list of what is missing.

use std::fmt;

use nalgebra::Vector3;

use crate::calib::quality::{coverage_eigenvalues, WARN_COVERAGE_EIGENVALUE};

/// An axis counts as visited when gravity came within this of it, degrees.
pub const AXIS_VISIT_DEG: f64 = 45.0;

/// Coverage of the sphere of gravity directions by the poses (the initial one included).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coverage {
    /// Eigenvalues (ascending) of the covariance of the directions
    /// (`calib::quality::coverage_eigenvalues`; a uniform cover gives 1/3 each).
    pub eigenvalues: [f64; 3],
    /// Whether gravity came within [`AXIS_VISIT_DEG`] of +x, -x, +y, -y, +z, -z (that axis
    /// pointing up).
    pub axes: [bool; 6],
}

/// Axis names in the order of [`Coverage::axes`].
pub const AXIS_NAMES: [&str; 6] = ["+x", "-x", "+y", "-y", "+z", "-z"];

impl Coverage {
    pub fn axes_visited(&self) -> usize {
        self.axes.iter().filter(|a| **a).count()
    }

    /// Good: the smallest eigenvalue reaches the calibrator's warning level and every axis has
    /// pointed up.
    pub fn is_good(&self) -> bool {
        self.eigenvalues[0] >= WARN_COVERAGE_EIGENVALUE && self.axes_visited() == 6
    }

    /// Names of the axes that have not pointed up yet.
    pub fn missing(&self) -> Vec<&'static str> {
        AXIS_NAMES
            .iter()
            .zip(self.axes)
            .filter(|(_, v)| !v)
            .map(|(n, _)| *n)
            .collect()
    }
}

impl fmt::Display for Coverage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}/6 axes up, spread {:.2}",
            self.axes_visited(),
            self.eigenvalues[0]
        )?;
        let missing = self.missing();
        if !missing.is_empty() {
            write!(f, " (still to point up: {})", missing.join(" "))?;
        }
        Ok(())
    }
}

/// Coverage of a set of unit gravity directions.
pub fn coverage(dirs: &[Vector3<f64>]) -> Coverage {
    let cos_limit = AXIS_VISIT_DEG.to_radians().cos();
    let mut axes = [false; 6];
    for d in dirs {
        for (a, hit) in axes.iter_mut().enumerate() {
            let sign = if a % 2 == 0 { 1.0 } else { -1.0 };
            if sign * d[a / 2] >= cos_limit {
                *hit = true;
            }
        }
    }
    Coverage {
        eigenvalues: coverage_eigenvalues(dirs),
        axes,
    }
}
