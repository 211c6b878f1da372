//! Motion of the simulated IMU: analytic angular velocity, finely integrated orientation, and the
//! specific force that follows from them.
//!
//! A [`Trajectory`] is a contiguous sequence of pieces. Each piece starts at a known orientation
//! `q_start` and describes the orientation inside it as a product of elementary rotations about
//! fixed body axes, `q(t) = q_start * exp(a_1 th_1(t)) * exp(a_2 th_2(t)) * ...`, each angle
//! `th_i(t)` a closed-form smooth profile (the pieces' closed-form motion is in `profile`; this
//! file strings pieces into sessions and samples them). From that product the body angular velocity follows in
//! closed form (`w = E_n^T ... E_2^T a_1 th_1' + ... + a_n th_n'`), so there are two independent
//! descriptions of the same motion:
//!
//! - the *analytic* orientation ([`Trajectory::analytic_orientation`]), used to plan poses, to
//!   check the integrator, and at the magnetometer's instants (which are not the IMU's), and
//! - the *integrated* orientation ([`Trajectory::sample_truth`]): the analytic angular velocity
//!   integrated with quaternion RK4 at `substeps` (>= 10) steps per output sample, renormalised
//!   after every step. This is what the simulator reports as the truth and what the specific
//!   force is computed from; it is independent of whatever integrator the calibrator uses.
//!
//! Invariants:
//! - orientation quaternions map body to world; the body frame is the accelerometer's body frame;
//! - the world frame has z up and gravity `g_world = (0, 0, -g_mag)`, so the specific force in the
//!   body frame is `f = R^T (a_lin - g_world)` and a still, level IMU reads `(0, 0, +g_mag)`;
//! - every piece starts and ends with zero angular velocity and zero angular acceleration (the
//!   profiles are minimum-jerk or windowed), so the motion is C1 across piece boundaries and the
//!   RK4 error stays at the 1e-12 rad level;
//! - the trajectory starts level (`q = identity`) at `t = 0`; after its end it stays still.

use nalgebra::{Matrix3, Quaternion, Unit, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::UnitSphere;

use super::config::{check, SessionConfig, SimError};
use super::profile::{ElemRot, Motion, Profile};

/// What the IMU is doing during a span of time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// Lying still on a support: no motion at all (initial and final stills, pauses).
    Still,
    /// Held still by hand at a calibration pose: still up to the optional tremor.
    Hold,
    /// Rotating (and, for calibration moves, translating).
    Moving,
}

impl SegmentKind {
    /// True for the spans a static-interval detector should find (`Still` and `Hold`).
    pub fn is_still(self) -> bool {
        matches!(self, SegmentKind::Still | SegmentKind::Hold)
    }
}

/// A span of the trajectory, `[start_s, end_s)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub kind: SegmentKind,
    pub start_s: f64,
    pub end_s: f64,
}

impl Segment {
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }

    pub fn mid_s(&self) -> f64 {
        0.5 * (self.start_s + self.end_s)
    }
}

/// One pose of a session built pose by pose ([`Trajectory::from_moves`]): a minimum-jerk turn
/// about a body axis with a wobble and a hand translation, then a hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// Turn axis in the body frame (normalised; must be non-zero).
    pub axis: Vector3<f64>,
    /// Turn angle, degrees, right-hand rule about `axis`; `|angle| <= 180`.
    pub angle_deg: f64,
    /// Duration of the turn, seconds, in (0, 600].
    pub duration_s: f64,
    /// Axis of the wobble, body frame (only its part perpendicular to `axis` is used; zero or
    /// parallel: no wobble).
    pub wobble_axis: Vector3<f64>,
    /// Peak of the wobble, degrees, in [-30, 30] (a smooth excursion that returns to zero).
    pub wobble_deg: f64,
    /// Hand translation during the turn, world frame, metres (rest to rest), at most 2 m.
    pub translation_m: Vector3<f64>,
    /// Hold after the turn, seconds, in [0, 1e6].
    pub hold_s: f64,
}

/// One instant of the true motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSample {
    /// Trajectory time, seconds (exactly `k / rate_hz`).
    pub t_s: f64,
    /// Integrated orientation, body to world.
    pub orientation: UnitQuaternion<f64>,
    /// Angular velocity in the body frame, rad/s (analytic).
    pub angular_velocity_rads: Vector3<f64>,
    /// Specific force in the body frame, m/s^2, from the integrated orientation.
    pub specific_force_mps2: Vector3<f64>,
}

/// One contiguous part of the trajectory: a kind of span and its closed-form motion.
#[derive(Debug, Clone, PartialEq)]
struct Piece {
    kind: SegmentKind,
    start_s: f64,
    motion: Motion,
}

/// The analytic motion of a simulated session.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pieces: Vec<Piece>,
    duration_s: f64,
    q_end: UnitQuaternion<f64>,
    g_mag: f64,
}

/// Number of random candidate poses drawn per pose; the one whose gravity direction is farthest
/// from every direction visited so far wins. 24 keeps the spread close to a uniform covering
/// while each move stays an arbitrary-looking rotation.
const POSE_CANDIDATES: usize = 24;

/// Uniform draw in `[lo, hi]` that tolerates `lo == hi` (rand's ranges panic on empty ranges).
fn uniform(rng: &mut impl Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn random_unit(rng: &mut impl Rng) -> Unit<Vector3<f64>> {
    let [x, y, z]: [f64; 3] = rng.sample(UnitSphere);
    Unit::new_normalize(Vector3::new(x, y, z))
}

/// A random unit vector perpendicular to `axis`.
fn random_perpendicular(rng: &mut impl Rng, axis: &Vector3<f64>) -> Unit<Vector3<f64>> {
    let v = random_unit(rng).into_inner();
    let p = v - axis * axis.dot(&v);
    // A draw almost parallel to the axis is vanishingly rare; fall back to a fixed perpendicular
    // rather than looping so the RNG consumption stays fixed.
    if p.norm() > 1e-6 {
        Unit::new_normalize(p)
    } else {
        fixed_perpendicular(axis)
    }
}

/// A fixed unit vector perpendicular to `axis`.
fn fixed_perpendicular(axis: &Vector3<f64>) -> Unit<Vector3<f64>> {
    let helper = if axis.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    Unit::new_normalize(axis.cross(&helper))
}

/// Body-frame unit "up" direction seen by a still accelerometer at orientation `q`.
pub fn gravity_direction_body(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    q.inverse_transform_vector(&Vector3::z())
}

struct Builder {
    pieces: Vec<Piece>,
    t: f64,
    q: UnitQuaternion<f64>,
}

impl Builder {
    fn new() -> Self {
        Self {
            pieces: Vec::new(),
            t: 0.0,
            q: UnitQuaternion::identity(),
        }
    }

    fn push(&mut self, kind: SegmentKind, dur_s: f64, rots: Vec<ElemRot>, disp: Vector3<f64>) {
        // Zero-length pieces carry no motion and would divide by zero in the profiles.
        if dur_s <= 0.0 {
            return;
        }
        let piece = Piece {
            kind,
            start_s: self.t,
            motion: Motion {
                dur_s,
                q_start: self.q,
                rots,
                displacement_m: disp,
            },
        };
        self.q = piece.motion.end_orientation();
        self.t += dur_s;
        self.pieces.push(piece);
    }

    /// A minimum-jerk turn by `angle` about `axis` with a wobble bump about `wob_axis` and a
    /// hand translation `disp` (world, metres).
    fn turn(
        &mut self,
        dur_s: f64,
        axis: Unit<Vector3<f64>>,
        angle: f64,
        wob_axis: Unit<Vector3<f64>>,
        wob: f64,
        disp: Vector3<f64>,
    ) {
        let rots = vec![
            ElemRot {
                axis,
                profile: Profile::MinJerk { total_rad: angle },
            },
            ElemRot {
                axis: wob_axis,
                profile: Profile::Bump { peak_rad: wob },
            },
        ];
        self.push(SegmentKind::Moving, dur_s, rots, disp);
    }

    fn still(&mut self, kind: SegmentKind, dur_s: f64) {
        self.push(kind, dur_s, Vec::new(), Vector3::zeros());
    }

    fn finish(self, g_mag: f64) -> Trajectory {
        Trajectory {
            duration_s: self.t,
            q_end: self.q,
            pieces: self.pieces,
            g_mag,
        }
    }
}

impl Trajectory {
    /// A level IMU lying still for `duration_s`.
    pub fn still(duration_s: f64, g_mag: f64) -> Self {
        let mut b = Builder::new();
        b.still(SegmentKind::Still, duration_s);
        b.finish(g_mag)
    }

    /// The calibration session of the method doc (section 2): still for `t_init_s`, then
    /// `n_poses` times a minimum-jerk rotation with wobble and hand translation followed by a
    /// hold of `t_hold_s`, then still for `t_end_s`. `cfg` must have been validated.
    pub fn calibration(cfg: &SessionConfig, rng: &mut impl Rng) -> Self {
        let mut b = Builder::new();
        b.still(SegmentKind::Still, cfg.t_init_s);
        let mut visited = vec![gravity_direction_body(&b.q)];
        let (amin, amax) = (
            cfg.min_angle_deg.to_radians(),
            cfg.max_angle_deg.to_radians(),
        );
        for _ in 0..cfg.n_poses {
            // Best of N: the candidate whose gravity direction has the largest angular distance
            // to its nearest visited direction, i.e. the smallest largest cosine.
            let mut best: Option<(f64, Unit<Vector3<f64>>, f64)> = None;
            for _ in 0..POSE_CANDIDATES {
                let axis = random_unit(rng);
                let angle = uniform(rng, amin, amax);
                let q_new = b.q * UnitQuaternion::from_axis_angle(&axis, angle);
                let u = gravity_direction_body(&q_new);
                let nearest_cos = visited.iter().map(|v| v.dot(&u)).fold(-1.0, f64::max);
                if best.is_none_or(|(c, _, _)| nearest_cos < c) {
                    best = Some((nearest_cos, axis, angle));
                }
            }
            let Some((_, axis, angle)) = best else {
                break;
            };
            let frac = if amax > amin {
                (angle - amin) / (amax - amin)
            } else {
                0.5
            };
            let dur = cfg.min_move_s + (cfg.max_move_s - cfg.min_move_s) * frac;
            let wob_axis = random_perpendicular(rng, &axis);
            let wob_sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let wob = wob_sign * cfg.wobble_deg.to_radians() * uniform(rng, 0.5, 1.0);
            let disp = random_unit(rng).into_inner() * (cfg.translation_m * uniform(rng, 0.5, 1.0));
            b.turn(dur, axis, angle, wob_axis, wob, disp);
            visited.push(gravity_direction_body(&b.q));

            let mut tremor = Vec::new();
            if cfg.tremor_deg > 0.0 && cfg.t_hold_s > 0.0 {
                let ramp_s = (0.25 * cfg.t_hold_s).min(0.2);
                for axis in [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()] {
                    tremor.push(ElemRot {
                        axis,
                        profile: Profile::Tremor {
                            amp_rad: cfg.tremor_deg.to_radians() * uniform(rng, 0.5, 1.0),
                            // Physiological tremor sits at a few to about 10 Hz.
                            freq_hz: uniform(rng, 4.0, 10.0),
                            phase_rad: uniform(rng, 0.0, std::f64::consts::TAU),
                            ramp_s,
                        },
                    });
                }
            }
            b.push(SegmentKind::Hold, cfg.t_hold_s, tremor, Vector3::zeros());
        }
        b.still(SegmentKind::Still, cfg.t_end_s);
        b.finish(cfg.g_mag)
    }

    /// A session built pose by pose: still for `cfg.t_init_s`, then each move (a turn, then
    /// its hold without tremor), then still for `cfg.t_end_s`. Only `t_init_s`, `t_end_s` and
    /// `g_mag` of `cfg` are read; the moves are checked here (an invalid one is an
    /// [`SimError::InvalidSetting`] naming `moves[i].field`).
    ///
    /// Prefix property: the pieces of the first moves do not depend on the later ones, and
    /// every piece starts and ends at rest, so a trajectory with more moves (or a longer last
    /// hold) has exactly the same motion up to the end of the shorter one; sampled with the
    /// same seed, the common prefix of two recordings is bit-identical when nothing is dropped
    /// (tested in `session`).
    pub fn from_moves(cfg: &SessionConfig, moves: &[Move]) -> Result<Self, SimError> {
        for (i, m) in moves.iter().enumerate() {
            let n = |f: &str| format!("moves[{i}].{f}");
            let norm = m.axis.norm();
            check(&n("axis"), norm, norm > 1e-9, "a non-zero finite axis")?;
            check(
                &n("angle_deg"),
                m.angle_deg,
                m.angle_deg.abs() <= 180.0,
                "an angle of at most 180 degrees",
            )?;
            check(
                &n("duration_s"),
                m.duration_s,
                m.duration_s > 0.0 && m.duration_s <= 600.0,
                "a duration in (0, 600] s",
            )?;
            check(
                &n("wobble_deg"),
                m.wobble_deg,
                m.wobble_deg.abs() <= 30.0,
                "-30 to 30 degrees",
            )?;
            let wn = m.wobble_axis.norm();
            check(&n("wobble_axis"), wn, wn.is_finite(), "a finite axis")?;
            let tn = m.translation_m.norm();
            check(&n("translation_m"), tn, tn <= 2.0, "at most 2 m")?;
            check(
                &n("hold_s"),
                m.hold_s,
                (0.0..=1e6).contains(&m.hold_s),
                "0 to 1e6 seconds",
            )?;
        }
        let mut b = Builder::new();
        b.still(SegmentKind::Still, cfg.t_init_s);
        for m in moves {
            let axis = Unit::new_normalize(m.axis);
            let perp = m.wobble_axis - axis.into_inner() * axis.dot(&m.wobble_axis);
            // A wobble axis (nearly) along the turn axis adds nothing: no wobble.
            let (wob_axis, wob) = if perp.norm() > 1e-6 {
                (Unit::new_normalize(perp), m.wobble_deg.to_radians())
            } else {
                (fixed_perpendicular(&axis), 0.0)
            };
            b.turn(
                m.duration_s,
                axis,
                m.angle_deg.to_radians(),
                wob_axis,
                wob,
                m.translation_m,
            );
            b.still(SegmentKind::Hold, m.hold_s);
        }
        b.still(SegmentKind::Still, cfg.t_end_s);
        Ok(b.finish(cfg.g_mag))
    }

    /// The closed-loop test recording: still for `t_init_s`, then each of `cfg.turns` (a one-way
    /// rotation about a fixed body axis with smooth rate ramps, separated by `turn_pause_s` of
    /// stillness), then still for `t_end_s`. With whole revolutions it ends exactly in the start
    /// orientation. `cfg` must have been validated.
    pub fn closed_loop(cfg: &SessionConfig) -> Self {
        let mut b = Builder::new();
        b.still(SegmentKind::Still, cfg.t_init_s);
        for (i, turn) in cfg.turns.iter().enumerate() {
            if i > 0 {
                b.still(SegmentKind::Still, cfg.turn_pause_s);
            }
            let total = turn.revolutions * std::f64::consts::TAU;
            let rate_rads = total / (turn.duration_s - cfg.turn_ramp_s);
            let rots = vec![ElemRot {
                axis: Unit::new_normalize(turn.axis),
                profile: Profile::Cruise {
                    rate_rads,
                    ramp_s: cfg.turn_ramp_s,
                },
            }];
            b.push(SegmentKind::Moving, turn.duration_s, rots, Vector3::zeros());
        }
        b.still(SegmentKind::Still, cfg.t_end_s);
        b.finish(cfg.g_mag)
    }

    /// Total duration, seconds.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Gravity magnitude used for the specific force, m/s^2.
    pub fn g_mag(&self) -> f64 {
        self.g_mag
    }

    /// The still / hold / moving spans, in trajectory time.
    pub fn segments(&self) -> Vec<Segment> {
        self.pieces
            .iter()
            .map(|p| Segment {
                kind: p.kind,
                start_s: p.start_s,
                end_s: p.start_s + p.motion.dur_s,
            })
            .collect()
    }

    /// Index of the piece containing `t`, moving `cursor` (a hint) forwards or backwards;
    /// `None` before the start or after the end, where the IMU is still.
    fn locate(&self, t: f64, cursor: &mut usize) -> Option<&Piece> {
        if t < 0.0 || t >= self.duration_s || self.pieces.is_empty() {
            return None;
        }
        let mut i = (*cursor).min(self.pieces.len() - 1);
        while i + 1 < self.pieces.len() && t >= self.pieces[i + 1].start_s {
            i += 1;
        }
        while i > 0 && t < self.pieces[i].start_s {
            i -= 1;
        }
        *cursor = i;
        self.pieces.get(i)
    }

    fn omega_with(&self, t: f64, cursor: &mut usize) -> Vector3<f64> {
        match self.locate(t, cursor) {
            Some(p) => p.motion.omega_body(t - p.start_s),
            None => Vector3::zeros(),
        }
    }

    fn accel_with(&self, t: f64, cursor: &mut usize) -> Vector3<f64> {
        match self.locate(t, cursor) {
            Some(p) => p.motion.accel_world(t - p.start_s),
            None => Vector3::zeros(),
        }
    }

    /// Body angular velocity at `t`, rad/s (closed form).
    pub fn angular_velocity_body(&self, t_s: f64) -> Vector3<f64> {
        self.omega_with(t_s, &mut 0)
    }

    /// Linear acceleration of the IMU at `t`, world frame, m/s^2 (closed form).
    pub fn linear_acceleration_world(&self, t_s: f64) -> Vector3<f64> {
        self.accel_with(t_s, &mut 0)
    }

    /// Closed-form orientation at `t` (body to world). The reported truth is the integrated one;
    /// the two agree to about 1e-12 rad (tested).
    pub fn analytic_orientation(&self, t_s: f64) -> UnitQuaternion<f64> {
        if t_s < 0.0 {
            return UnitQuaternion::identity();
        }
        match self.locate(t_s, &mut 0) {
            Some(p) => p.motion.orientation(t_s - p.start_s),
            None => self.q_end,
        }
    }

    /// Specific force in the body frame for orientation `q` and world linear acceleration `a`.
    pub fn specific_force(&self, q: &UnitQuaternion<f64>, a_world: &Vector3<f64>) -> Vector3<f64> {
        q.inverse_transform_vector(&(a_world + Vector3::new(0.0, 0.0, self.g_mag)))
    }

    /// Number of output instants `k / rate_hz` in `[0, duration]`.
    pub fn sample_count(&self, rate_hz: f64) -> usize {
        // The small epsilon keeps an end that lands on a sample instant up to rounding.
        (self.duration_s * rate_hz + 1e-9).floor() as usize + 1
    }

    /// The truth at every output instant `k / rate_hz`, orientation integrated with RK4 at
    /// `substeps` steps per output period. Constant memory; `rate_hz > 0`, `substeps >= 1`.
    pub fn sample_truth(&self, rate_hz: f64, substeps: usize) -> TruthSampler<'_> {
        TruthSampler {
            traj: self,
            rate_hz,
            substeps: substeps.max(1),
            n: self.sample_count(rate_hz),
            k: 0,
            q: UnitQuaternion::identity(),
            cursor: 0,
        }
    }

    /// Integrated orientation at an arbitrary time (integrates from 0 with RK4 steps of at most
    /// `max_step_s`; cost linear in `t_s`).
    pub fn orientation_at(&self, t_s: f64, max_step_s: f64) -> UnitQuaternion<f64> {
        if t_s <= 0.0 || max_step_s <= 0.0 {
            return UnitQuaternion::identity();
        }
        let n = (t_s / max_step_s).ceil().max(1.0) as usize;
        let h = t_s / n as f64;
        let mut q = UnitQuaternion::identity();
        let mut cursor = 0;
        let mut w0 = self.omega_with(0.0, &mut cursor);
        for j in 0..n {
            let t0 = j as f64 * h;
            let wm = self.omega_with(t0 + 0.5 * h, &mut cursor);
            let w1 = self.omega_with((j + 1) as f64 * h, &mut cursor);
            q = rk4_step(&q, &w0, &wm, &w1, h);
            w0 = w1;
        }
        q
    }
}

/// `dq/dt = q (x) (0, w) / 2` for body-frame `w`.
fn qdot(q: &Quaternion<f64>, w: &Vector3<f64>) -> Quaternion<f64> {
    q * Quaternion::from_imag(*w) * 0.5
}

/// One classic RK4 step of the quaternion kinematics, renormalised (the RK4 update leaves the
/// unit sphere by O(h^5); renormalising keeps it a rotation without changing the order).
fn rk4_step(
    q: &UnitQuaternion<f64>,
    w0: &Vector3<f64>,
    wm: &Vector3<f64>,
    w1: &Vector3<f64>,
    h: f64,
) -> UnitQuaternion<f64> {
    let q0 = q.into_inner();
    let k1 = qdot(&q0, w0);
    let k2 = qdot(&(q0 + k1 * (0.5 * h)), wm);
    let k3 = qdot(&(q0 + k2 * (0.5 * h)), wm);
    let k4 = qdot(&(q0 + k3 * h), w1);
    UnitQuaternion::new_normalize(q0 + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0))
}

/// Iterator over the truth at the output instants; see [`Trajectory::sample_truth`].
#[derive(Debug, Clone)]
pub struct TruthSampler<'a> {
    traj: &'a Trajectory,
    rate_hz: f64,
    substeps: usize,
    n: usize,
    k: usize,
    q: UnitQuaternion<f64>,
    cursor: usize,
}

impl Iterator for TruthSampler<'_> {
    type Item = TruthSample;

    fn next(&mut self) -> Option<TruthSample> {
        if self.k >= self.n {
            return None;
        }
        let k = self.k;
        if k > 0 {
            // Substep instants are computed from integer indices, not accumulated, so they land
            // exactly on the output instants.
            let m = self.substeps;
            let denom = self.rate_hz * m as f64;
            let h = 1.0 / denom;
            let base = (k - 1) * m;
            let mut w0 = self.traj.omega_with(base as f64 / denom, &mut self.cursor);
            for j in 0..m {
                let t0 = (base + j) as f64 / denom;
                let wm = self.traj.omega_with(t0 + 0.5 * h, &mut self.cursor);
                let w1 = self
                    .traj
                    .omega_with((base + j + 1) as f64 / denom, &mut self.cursor);
                self.q = rk4_step(&self.q, &w0, &wm, &w1, h);
                w0 = w1;
            }
        }
        let t = k as f64 / self.rate_hz;
        let w = self.traj.omega_with(t, &mut self.cursor);
        let a = self.traj.accel_with(t, &mut self.cursor);
        self.k += 1;
        Some(TruthSample {
            t_s: t,
            orientation: self.q,
            angular_velocity_rads: w,
            specific_force_mps2: self.traj.specific_force(&self.q, &a),
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.n - self.k;
        (left, Some(left))
    }
}

impl ExactSizeIterator for TruthSampler<'_> {}

/// Scatter matrix `1/n sum u u^T` of unit vectors; its smallest eigenvalue measures how well the
/// directions cover the sphere (1/3 for a uniform covering, 0 when they lie in a plane).
pub fn scatter_matrix(dirs: &[Vector3<f64>]) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for u in dirs {
        m += u * u.transpose();
    }
    if !dirs.is_empty() {
        m /= dirs.len() as f64;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::config::SessionConfig;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn calib_traj(seed: u64, tremor_deg: f64) -> Trajectory {
        let mut cfg = SessionConfig::calibration(200.0, seed);
        cfg.tremor_deg = tremor_deg;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        Trajectory::calibration(&cfg, &mut rng)
    }

    #[test]
    fn integrated_orientation_matches_the_closed_form() {
        // Exercises wobble (non-commuting rotations) and tremor; a sign or frame error in the
        // angular velocity shows up here as an error of order the wobble amplitude.
        for (seed, tremor) in [(1, 0.0), (2, 0.2)] {
            let traj = calib_traj(seed, tremor);
            let mut worst: f64 = 0.0;
            for s in traj.sample_truth(200.0, 20) {
                let e = s.orientation.angle_to(&traj.analytic_orientation(s.t_s));
                worst = worst.max(e);
            }
            assert!(worst < 1e-9, "seed {seed}: worst {worst:e} rad");
        }
    }

    #[test]
    fn fine_integration_has_converged() {
        let traj = calib_traj(3, 0.1);
        let coarse: Vec<_> = traj.sample_truth(200.0, 10).collect();
        let fine: Vec<_> = traj.sample_truth(200.0, 40).collect();
        assert_eq!(coarse.len(), fine.len());
        let worst = coarse
            .iter()
            .zip(&fine)
            .map(|(a, b)| a.orientation.angle_to(&b.orientation))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "10x vs 40x substeps: {worst:e} rad");
    }

    #[test]
    fn closed_loop_test_returns_exactly_to_its_start() {
        let cfg = SessionConfig::closed_loop_test(200.0, 0);
        let traj = Trajectory::closed_loop(&cfg);
        let truth: Vec<_> = traj.sample_truth(200.0, 20).collect();
        let (first, last) = (truth[0], truth[truth.len() - 1]);
        let err = first.orientation.angle_to(&last.orientation);
        assert!(err < 1e-9, "final orientation off by {err:e} rad");
        // And it really turned in between: about 6 revolutions of integrated |w|.
        let dt = 1.0 / 200.0;
        let turned: f64 = truth
            .iter()
            .map(|s| s.angular_velocity_rads.norm() * dt)
            .sum();
        let revs = turned / std::f64::consts::TAU;
        assert!((revs - 6.0).abs() < 1e-3, "turned {revs} revolutions");
        // It ends with at least 10 s still.
        let segs = traj.segments();
        let end = segs.last().expect("segments");
        assert_eq!(end.kind, SegmentKind::Still);
        assert!((end.duration_s() - 10.0).abs() < 1e-12);
    }

    #[test]
    fn still_level_imu_reads_plus_g_on_z() {
        let traj = Trajectory::still(1.0, 9.8);
        for s in traj.sample_truth(100.0, 10) {
            assert!((s.specific_force_mps2 - Vector3::new(0.0, 0.0, 9.8)).norm() < 1e-15);
            assert_eq!(s.angular_velocity_rads, Vector3::zeros());
        }
    }

    #[test]
    fn pose_gravity_directions_cover_the_sphere() {
        for seed in 0..5 {
            let traj = calib_traj(seed, 0.0);
            let dirs: Vec<_> = traj
                .segments()
                .iter()
                .filter(|s| s.kind == SegmentKind::Hold)
                .map(|s| gravity_direction_body(&traj.analytic_orientation(s.mid_s())))
                .collect();
            assert_eq!(dirs.len(), 40);
            let eig = scatter_matrix(&dirs).symmetric_eigenvalues();
            let min = eig.min();
            assert!(min > 0.15, "seed {seed}: smallest eigenvalue {min}");
        }
    }

    #[test]
    fn calibration_moves_respect_the_configured_angles_and_durations() {
        let cfg = SessionConfig::calibration(200.0, 9);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let traj = Trajectory::calibration(&cfg, &mut rng);
        let segs = traj.segments();
        assert_eq!(segs[0].kind, SegmentKind::Still);
        assert!((segs[0].duration_s() - cfg.t_init_s).abs() < 1e-12);
        for s in segs.iter().filter(|s| s.kind == SegmentKind::Moving) {
            assert!(s.duration_s() >= cfg.min_move_s - 1e-12);
            assert!(s.duration_s() <= cfg.max_move_s + 1e-12);
            let q0 = traj.analytic_orientation(s.start_s);
            let q1 = traj.analytic_orientation(s.end_s);
            let ang = q0.angle_to(&q1).to_degrees();
            assert!(
                ang >= cfg.min_angle_deg - 1e-6 && ang <= cfg.max_angle_deg + 1e-6,
                "pose rotation {ang} deg"
            );
            // The hand translation is rest to rest: the acceleration integrates to zero velocity.
            let n = 4000;
            let h = s.duration_s() / n as f64;
            let mut v = Vector3::zeros();
            for i in 0..n {
                v += traj.linear_acceleration_world(s.start_s + (i as f64 + 0.5) * h) * h;
            }
            assert!(v.norm() < 1e-6, "velocity left after a move: {v}");
            let peak = (0..n)
                .map(|i| {
                    traj.linear_acceleration_world(s.start_s + i as f64 * h)
                        .norm()
                })
                .fold(0.0, f64::max);
            assert!(peak > 1e-3, "the move has a real linear acceleration");
        }
        let holds = segs.iter().filter(|s| s.kind == SegmentKind::Hold).count();
        assert_eq!(holds, cfg.n_poses);
    }

    #[test]
    fn orientation_at_agrees_with_the_sampler() {
        let traj = calib_traj(4, 0.0);
        let t = 57.3;
        let a = traj.orientation_at(t, 1e-4);
        let b = traj.analytic_orientation(t);
        assert!(a.angle_to(&b) < 1e-9);
    }
}
