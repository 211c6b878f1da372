//! A calibration's parameters against the known truth of a simulated unit: the errors of one
//! triad's estimate, entry by entry, in the units a reader compares (ppm, degrees, counts).

use serde::Serialize;

use crate::calib::model::TriadParams;

/// Errors of one triad's estimate against the truth, entry by entry.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TriadErrors {
    /// `(K_est - K_true) / K_true` per axis, parts per million.
    pub scale_ppm: [f64; 3],
    /// Largest `|T_est - T_true|` over the off-diagonal entries, degrees (small-angle).
    pub max_misalignment_deg: f64,
    /// `b_est - b_true`, raw counts.
    pub bias_counts: [f64; 3],
}

impl TriadErrors {
    pub fn max_scale_ppm(&self) -> f64 {
        self.scale_ppm.iter().fold(0.0, |m, v| m.max(v.abs()))
    }
}

pub fn triad_errors(est: &TriadParams, truth: &TriadParams) -> TriadErrors {
    let mut scale_ppm = [0.0; 3];
    for (a, s) in scale_ppm.iter_mut().enumerate() {
        *s = (est.scale[a] - truth.scale[a]) / truth.scale[a] * 1e6;
    }
    let mut mis = 0.0f64;
    for r in 0..3 {
        for c in 0..3 {
            if r != c {
                mis = mis.max((est.t[(r, c)] - truth.t[(r, c)]).abs());
            }
        }
    }
    let b = est.bias - truth.bias;
    TriadErrors {
        scale_ppm,
        max_misalignment_deg: mis.atan().to_degrees(),
        bias_counts: [b.x, b.y, b.z],
    }
}
