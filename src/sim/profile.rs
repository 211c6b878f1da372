//! The closed-form motion of one piece of a trajectory: smooth angle profiles, rotations about
//! fixed body axes by those angles, and from them the piece's orientation, body angular
//! velocity and linear acceleration, all in closed form.
//!
//! `trajectory` strings pieces together into sessions; this file knows nothing of sessions,
//! segments or sampling.
//!
//! Invariants: every profile starts at zero angle (the tremor and the bump also end there) with
//! zero rate at both ends (tested) and zero angular acceleration (by construction: minimum-jerk
//! ramps and windows), so pieces join in C1; the rate [`Profile::eval`] gives is the derivative
//! of its angle (tested).

use nalgebra::{Unit, UnitQuaternion, Vector3};

/// Closed-form angle profile of one elementary rotation over a piece of duration `dur`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Profile {
    /// `th = total * s(tau)`, `s = 10 tau^3 - 15 tau^4 + 6 tau^5`: minimum-jerk, rest to rest.
    MinJerk { total_rad: f64 },
    /// `th = peak * 64 tau^3 (1 - tau)^3`: a smooth excursion that starts and ends at zero (with
    /// zero rate and acceleration at both ends), used for the wobble.
    Bump { peak_rad: f64 },
    /// Rate ramps up smoothly (rate = `rate_rads * s(t / ramp_s)`), cruises, and ramps down
    /// symmetrically; total angle `rate_rads * (dur - ramp_s)`. Needs `dur >= 2 ramp_s`.
    Cruise { rate_rads: f64, ramp_s: f64 },
    /// `th = amp * win(t) * sin(2 pi f t + phase)`, `win` a plateau window with smooth ramps of
    /// `ramp_s` at both ends, so it starts and ends at zero: a hand tremor during a hold.
    Tremor {
        amp_rad: f64,
        freq_hz: f64,
        phase_rad: f64,
        ramp_s: f64,
    },
}

/// Minimum-jerk position `s(u)` and its first two derivatives with respect to `u`.
pub(super) fn min_jerk(u: f64) -> (f64, f64, f64) {
    let u = u.clamp(0.0, 1.0);
    let s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u);
    let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u);
    (s, ds, dds)
}

/// Integral of the minimum-jerk curve from 0 to `u` (its value at 1 is 1/2).
fn min_jerk_integral(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u.powi(4) * (2.5 + u * (-3.0 + u))
}

impl Profile {
    /// Angle (rad) and angle rate (rad/s) at local time `t` in `[0, dur]`.
    pub fn eval(&self, t: f64, dur: f64) -> (f64, f64) {
        let t = t.clamp(0.0, dur);
        match *self {
            Profile::MinJerk { total_rad } => {
                let (s, ds, _) = min_jerk(t / dur);
                (total_rad * s, total_rad * ds / dur)
            }
            Profile::Bump { peak_rad } => {
                let u = t / dur;
                let v = u * (1.0 - u);
                let ang = peak_rad * 64.0 * v * v * v;
                let rate = peak_rad * 192.0 * v * v * (1.0 - 2.0 * u) / dur;
                (ang, rate)
            }
            Profile::Cruise { rate_rads, ramp_s } => {
                if t < ramp_s {
                    let u = t / ramp_s;
                    let (s, _, _) = min_jerk(u);
                    (rate_rads * ramp_s * min_jerk_integral(u), rate_rads * s)
                } else if t <= dur - ramp_s {
                    (rate_rads * (0.5 * ramp_s + t - ramp_s), rate_rads)
                } else {
                    let u = (dur - t) / ramp_s;
                    let (s, _, _) = min_jerk(u);
                    let total = rate_rads * (dur - ramp_s);
                    (
                        total - rate_rads * ramp_s * min_jerk_integral(u),
                        rate_rads * s,
                    )
                }
            }
            Profile::Tremor {
                amp_rad,
                freq_hz,
                phase_rad,
                ramp_s,
            } => {
                let (win, dwin) = if t < ramp_s {
                    let (s, ds, _) = min_jerk(t / ramp_s);
                    (s, ds / ramp_s)
                } else if t > dur - ramp_s {
                    let (s, ds, _) = min_jerk((dur - t) / ramp_s);
                    (s, -ds / ramp_s)
                } else {
                    (1.0, 0.0)
                };
                let omega = 2.0 * std::f64::consts::PI * freq_hz;
                let psi = omega * t + phase_rad;
                let (sin, cos) = psi.sin_cos();
                (
                    amp_rad * win * sin,
                    amp_rad * (dwin * sin + win * omega * cos),
                )
            }
        }
    }
}

/// Rotation about a fixed body axis by a profiled angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct ElemRot {
    pub axis: Unit<Vector3<f64>>,
    pub profile: Profile,
}

/// The motion of one piece of a trajectory, on the piece's own clock `[0, dur_s]`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Motion {
    /// Duration, seconds (> 0).
    pub dur_s: f64,
    /// Orientation at the start, body to world.
    pub q_start: UnitQuaternion<f64>,
    /// Applied left to right after `q_start` (at most three in practice).
    pub rots: Vec<ElemRot>,
    /// Minimum-jerk displacement over the piece, world frame, metres (zero for none).
    pub displacement_m: Vector3<f64>,
}

/// Rotate `v` by `angle` about the unit `axis` (Rodrigues).
fn rotate(axis: &Vector3<f64>, angle: f64, v: &Vector3<f64>) -> Vector3<f64> {
    let (s, c) = angle.sin_cos();
    v * c + axis.cross(v) * s + axis * (axis.dot(v) * (1.0 - c))
}

impl Motion {
    pub fn omega_body(&self, t_local: f64) -> Vector3<f64> {
        // w = E_n^T (... (E_2^T (a_1 th_1') + a_2 th_2') ...) + a_n th_n', built inside out.
        let mut w = Vector3::zeros();
        for r in &self.rots {
            let (ang, rate) = r.profile.eval(t_local, self.dur_s);
            w = rotate(&r.axis, -ang, &w) + r.axis.into_inner() * rate;
        }
        w
    }

    pub fn orientation(&self, t_local: f64) -> UnitQuaternion<f64> {
        let mut q = self.q_start;
        for r in &self.rots {
            let (ang, _) = r.profile.eval(t_local, self.dur_s);
            q *= UnitQuaternion::from_axis_angle(&r.axis, ang);
        }
        q
    }

    pub fn accel_world(&self, t_local: f64) -> Vector3<f64> {
        if self.displacement_m == Vector3::zeros() {
            return Vector3::zeros();
        }
        let (_, _, dds) = min_jerk(t_local / self.dur_s);
        self.displacement_m * (dds / (self.dur_s * self.dur_s))
    }

    pub fn end_orientation(&self) -> UnitQuaternion<f64> {
        self.orientation(self.dur_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles_start_and_end_at_rest_and_reach_their_totals() {
        let cases = [
            (Profile::MinJerk { total_rad: 1.3 }, 1.3),
            (Profile::Bump { peak_rad: 0.05 }, 0.0),
            (
                Profile::Cruise {
                    rate_rads: 0.7,
                    ramp_s: 2.0,
                },
                0.7 * (10.0 - 2.0),
            ),
            (
                Profile::Tremor {
                    amp_rad: 0.01,
                    freq_hz: 7.0,
                    phase_rad: 0.3,
                    ramp_s: 0.2,
                },
                0.0,
            ),
        ];
        let dur = 10.0;
        for (p, total) in cases {
            let (a0, r0) = p.eval(0.0, dur);
            let (a1, r1) = p.eval(dur, dur);
            assert!(a0.abs() < 1e-15 && r0.abs() < 1e-15, "{p:?} start");
            assert!((a1 - total).abs() < 1e-12 && r1.abs() < 1e-12, "{p:?} end");
            // The rate is the derivative of the angle (central difference, O(h^2) = 1e-10).
            for i in 1..100 {
                let t = dur * i as f64 / 100.0 + 1e-3;
                let h = 1e-5;
                let num = (p.eval(t + h, dur).0 - p.eval(t - h, dur).0) / (2.0 * h);
                assert!((num - p.eval(t, dur).1).abs() < 1e-6, "{p:?} at {t}");
            }
        }
    }
}
