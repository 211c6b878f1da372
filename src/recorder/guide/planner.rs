//! The choice of the next pose: [`Planner`] and its [`Suggestion`].
//!
//! Candidates are the orientations one turn about a board axis away from the last pose (X, Y
//! or Z, both signs, [`MIN_TURN_DEG`]..=[`MAX_TURN_DEG`] in steps of [`TURN_STEP_DEG`]). Each is
//! scored by
//!
//! 1. the accelerometer ([`AccTerm`]): the information matrix `M` of its nine parameters
//!    (three scales, three misalignments, three biases of `a = T K (raw - b)`), linearised at
//!    the nominal sensor. A static pose with up direction `u` (in g) has the residual
//!    `|a|^2 - g^2`, whose Jacobian row is, up to the factor `2 g^2`,
//!    `r = [ux^2, uy^2, uz^2, ux uy, ux uz, uy uz, -ux, -uy, -uz]` (biases in g); `M` is the
//!    sum of `r r^T` over the poses plus a small ridge, so the first poses have an answer. By
//!    default ([`AccTerm::Scales`]) a pose scores the log of the fall of the sum of the three
//!    scale variances (the first three diagonal entries of `M^-1`, updated by
//!    Sherman-Morrison), since the stop rule compares the largest scale sigma;
//!    [`AccTerm::LnDet`] scores the gain in `ln det M`, `ln(1 + r^T M^-1 r)` (all nine
//!    parameters alike). On the simulator with targets tight enough to bind (60 ppm / 90 ppm,
//!    20 seeds), the scale term met them in 30 poses on average against 36 for `ln det`.
//! 2. the gyroscope ([`GyroTerm`]): its scale about an axis is seen only through turns about
//!    that axis that move gravity. By default ([`GyroTerm::Balance`]) a turn adds
//!    `weight * angle * sin(up, axis) / (1 + turned)`, `turned` being the rotation accumulated
//!    about that axis so far (the absolute components of the turns' rotation vectors,
//!    radians). [`GyroTerm::Information`] uses the gain in `ln det` of an information matrix
//!    instead: that of the nine entries of the gyroscope's small error matrix `E = T K - I`
//!    (the bias comes from the initial still period). A turn with rotation vector `phi` is
//!    measured as `phi + E phi`, and the pose after it shows the part of the error rotation
//!    perpendicular to gravity `u`, so it adds `P(u) (x) phi phi^T` with `P = I - u u^T`
//!    (entry `(3i + j, 3k + l) = P_ik phi_j phi_l`). On the simulator (`cargo bench --bench
//!    guided`, 40 seeds, with the `ln det` accelerometer term) the two gave the same gyroscope
//!    errors within the spread of the seeds, and the balance term left the accelerometer
//!    better (rms of the largest scale error at 18 poses 93 against 116 ppm), so it is the
//!    default.
//!
//! 3. what the live calibration says is **not determined** ([`Wanted`], from
//!    `calib::determined`, the rule the report's warnings use) comes before the information
//!    terms: candidates are ranked by how well they give it, in steps of [`WANTED_STEP`]
//!    (gravity along a loose accelerometer scale's axis, `u_a^2`; gravity between two axes
//!    whose misalignment is loose, `2 |u_r u_c|`, 1 at 45 deg; a turn about a loose gyroscope
//!    axis that moves gravity, its lever), and the terms above choose among equals. Weighed
//!    against them instead, it lost to the large information gains of the first poses.
//!
//! The largest turn ([`MAX_TURN_DEG`], 85 degrees) is not the calibration's limit: it
//! integrates whole rotations, and on the simulator turns of up to 180 degrees cost it nothing
//! (`calib::quality`'s module docs). It is the coverage's: the balance term grows with the
//! angle, so the planner mostly takes the largest turn it may, and with a larger limit it flips
//! the board between opposite faces. With a limit of 180 degrees (135 in brackets) guided
//! persons on seeds 1-6 reached good coverage after 58 (54) poses in all instead of 40, against
//! 47 for the random protocol, and twelve followed suggestions left the accelerometer's
//! information a smallest eigenvalue of 0.017 (0.096) instead of 0.148 (what the tests below
//! check). On `cargo bench --bench guided` (40 seeds) 180 degrees took 19.3 poses on average to
//! the stop instead of 18.4 (at most 34 instead of 24), though it lowered the rms over seeds of
//! the largest true gyroscope scale error at the stop from 141 to 90 ppm. Capping the balance
//! term at 90 degrees with the limit at 180 covered faster (36 poses) but put twelve poses on
//! the six faces only, which say nothing of the misalignments. So the limit stays; a planner
//! that also uses flips for the gyroscope needs a term for them that keeps the coverage.
//!
//! Candidates whose up direction is within [`REPEAT_AVOID_DEG`] of a captured pose are left
//! out (the tracker counts those as repeats; the margin above its 15 degrees allows for a
//! person missing the target); if every candidate is such a repeat, the best of them is given
//! anyway.
//!
//! Invariants: pure and deterministic (the same poses give the same suggestion); every
//! suggestion is a turn about one board axis by [`MIN_TURN_DEG`] to [`MAX_TURN_DEG`] degrees,
//! from the last pose added.

use std::fmt;

use nalgebra::{SMatrix, SVector, Vector3};

use super::words::{sentence, up_label, BoardAxis};

/// Smallest suggested turn, degrees.
pub const MIN_TURN_DEG: f64 = 30.0;
/// Largest suggested turn, degrees: the coverage's choice, not the calibration's (module docs).
pub const MAX_TURN_DEG: f64 = 85.0;
/// Step of the candidate angles, degrees.
pub const TURN_STEP_DEG: f64 = 5.0;
/// Candidates this close to a captured up direction are left out, degrees.
pub const REPEAT_AVOID_DEG: f64 = 20.0;
/// Weight of the gyroscope term against the accelerometer's `ln det` gain.
pub const GYRO_WEIGHT: f64 = 1.0;
/// Steps in which candidates are ranked by what the calibration asks for (module doc).
pub const WANTED_STEP: f64 = 0.25;

/// A pose the live calibration asks for, because its parameters are not determined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wanted {
    /// Gravity along this board axis (an accelerometer scale).
    Along(usize),
    /// Gravity between these two axes (an accelerometer misalignment).
    Between(usize, usize),
    /// A turn about this axis (a gyroscope column).
    TurnAbout(usize),
}

impl Wanted {
    /// The poses that determine `u`, in the planner's terms.
    pub fn of(u: &crate::calib::determined::Undetermined) -> Option<Wanted> {
        use crate::calib::determined::Triad;
        let idx: Vec<usize> = u
            .parameter
            .split(|c: char| !c.is_ascii_digit())
            .filter_map(|d| d.parse().ok())
            .collect();
        match (u.triad, u.parameter.starts_with("scale"), idx.as_slice()) {
            (Triad::Accelerometer, true, [a]) => Some(Wanted::Along(*a)),
            (Triad::Accelerometer, false, [r, c]) => Some(Wanted::Between(*r, *c)),
            (Triad::Gyroscope, true, [a]) => Some(Wanted::TurnAbout(*a)),
            (Triad::Gyroscope, false, [_, c]) => Some(Wanted::TurnAbout(*c)),
            _ => None,
        }
        .filter(|w| match *w {
            Wanted::Along(a) | Wanted::TurnAbout(a) => a < 3,
            Wanted::Between(r, c) => r < 3 && c < 3,
        })
    }

    /// How well a turn about `axis` to up direction `u` gives it, in 0..=1.
    fn score(self, axis: BoardAxis, u: &Vector3<f64>) -> f64 {
        match self {
            Wanted::Along(a) => u[a] * u[a],
            Wanted::Between(r, c) => 2.0 * (u[r] * u[c]).abs(),
            Wanted::TurnAbout(a) if axis.index() == a => axis.unit().cross(u).norm(),
            Wanted::TurnAbout(_) => 0.0,
        }
    }
}

/// How the planner scores a turn for the gyroscope (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroTerm {
    /// Gain in `ln det` of the gyroscope error matrix's information.
    Information,
    /// Angle over the rotation accumulated about the axis.
    Balance,
    /// None: the accelerometer alone.
    Off,
}

/// The planner's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerOptions {
    pub gyro: GyroTerm,
    pub gyro_weight: f64,
    pub acc: AccTerm,
}

/// How the planner scores a pose for the accelerometer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AccTerm {
    /// Gain in `ln det` of the information of all nine parameters (D-optimal).
    LnDet,
    /// Log of the fall of the sum of the three scale variances (`M^-1` diagonal; A-optimal
    /// on the scales, which are what the stop rule compares).
    Scales,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        Self {
            gyro: GyroTerm::Balance,
            gyro_weight: GYRO_WEIGHT,
            acc: AccTerm::Scales,
        }
    }
}

/// Gyroscope information of a turn `phi` that ends with up `u` (module docs).
fn gyro_info(u: &Vector3<f64>, phi: &Vector3<f64>) -> Info {
    let p = nalgebra::Matrix3::identity() - u * u.transpose();
    let ff = phi * phi.transpose();
    let mut h = Info::zeros();
    for i in 0..3 {
        for k in 0..3 {
            for j in 0..3 {
                for l in 0..3 {
                    h[(3 * i + j, 3 * k + l)] = p[(i, k)] * ff[(j, l)];
                }
            }
        }
    }
    h
}

/// `ln det` of a positive definite matrix (`None` when it is not).
fn ln_det(m: &Info) -> Option<f64> {
    let c = m.cholesky()?;
    Some(2.0 * c.l().diagonal().iter().map(|d| d.ln()).sum::<f64>())
}
/// Ridge on the information matrix, so that the first poses have a finite `ln det`.
const RIDGE: f64 = 1e-3;

type Info = SMatrix<f64, 9, 9>;
type Row = SVector<f64, 9>;

/// The Jacobian row of one static pose with unit up direction `u` (see the module docs).
fn jacobian_row(u: &Vector3<f64>) -> Row {
    Row::from_column_slice(&[
        u.x * u.x,
        u.y * u.y,
        u.z * u.z,
        u.x * u.y,
        u.x * u.z,
        u.y * u.z,
        -u.x,
        -u.y,
        -u.z,
    ])
}

/// Up direction after turning the board about its `axis` by `angle_rad` (right-hand rule):
/// the board turns by `R(axis, angle)`, so a world direction seen in board axes turns by the
/// inverse.
pub fn up_after_turn(up: &Vector3<f64>, axis: BoardAxis, angle_rad: f64) -> Vector3<f64> {
    let a = axis.unit();
    let (s, c) = (-angle_rad).sin_cos();
    up * c + a.cross(up) * s + a * (a.dot(up) * (1.0 - c))
}

/// The next pose to take.
#[derive(Debug, Clone, PartialEq)]
pub struct Suggestion {
    /// Target gravity direction (body frame, unit).
    pub target_up: Vector3<f64>,
    /// The board axis to turn about.
    pub axis: BoardAxis,
    /// Signed angle of the turn, degrees, right-hand rule about the board's axis (positive:
    /// counter-clockwise seen from the tip of the axis); `|angle| <= MAX_TURN_DEG`.
    pub angle_deg: f64,
    /// The face, edge or corner of the board nearest to the target up ([`up_label`]).
    pub up_label: String,
}

impl fmt::Display for Suggestion {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&sentence(self.axis, self.angle_deg, &self.up_label))
    }
}

/// Chooses the next pose from the poses captured so far.
#[derive(Debug, Clone)]
pub struct Planner {
    /// Unit up directions of the poses, in order (the initial still period first).
    poses: Vec<Vector3<f64>>,
    /// Accelerometer information of the poses (with the ridge).
    info: Info,
    /// Rotation accumulated about each board axis, radians.
    turned_rad: [f64; 3],
    /// Gyroscope information of the turns (with the ridge).
    gyro_info: Info,
    /// What the live calibration asks for.
    wanted: Vec<Wanted>,
    opts: PlannerOptions,
}

impl Default for Planner {
    fn default() -> Self {
        Self::new()
    }
}

impl Planner {
    pub fn new() -> Self {
        Self::with_options(PlannerOptions::default())
    }

    pub fn with_options(opts: PlannerOptions) -> Self {
        Self {
            poses: Vec::new(),
            info: Info::identity() * RIDGE,
            turned_rad: [0.0; 3],
            gyro_info: Info::identity() * RIDGE,
            wanted: Vec::new(),
            opts,
        }
    }

    /// Ask for the poses that determine what the live calibration leaves undetermined
    /// (replaces what was asked before).
    pub fn set_wanted(&mut self, wanted: Vec<Wanted>) {
        self.wanted = wanted;
    }

    /// A pose was captured: its up direction in the body frame (normalised here; a zero or
    /// non-finite one is ignored) and, when known, the rotation vector of the turn from the
    /// previous pose to it (body frame, radians; non-finite ones are ignored). The initial
    /// still period is the first pose (turn `None`).
    pub fn add_pose(&mut self, up_body: Vector3<f64>, turn: Option<Vector3<f64>>) {
        let n = up_body.norm();
        if !(n > 0.0 && n.is_finite()) {
            return;
        }
        let u = up_body / n;
        let r = jacobian_row(&u);
        self.info += r * r.transpose();
        self.poses.push(u);
        if let Some(t) = turn.filter(|t| t.iter().all(|v| v.is_finite())) {
            for (acc, c) in self.turned_rad.iter_mut().zip(t.iter()) {
                *acc += c.abs();
            }
            self.gyro_info += gyro_info(&u, &t);
        }
    }

    /// Up directions of the poses added (unit), the first one first.
    pub fn poses(&self) -> &[Vector3<f64>] {
        &self.poses
    }

    /// Rotation accumulated about each board axis (X, Y, Z), radians.
    pub fn turned_rad(&self) -> [f64; 3] {
        self.turned_rad
    }

    /// The suggestion for the next pose, from the last pose added; `None` before any pose.
    pub fn suggest(&self) -> Option<Suggestion> {
        let current = *self.poses.last()?;
        // The information is positive definite (ridge), so this only fails on non-finite
        // input, which add_pose keeps out; without it no choice can be scored.
        let inv = self.info.cholesky()?.inverse();
        let gyro_base = ln_det(&self.gyro_info)?;
        let w = self.opts.gyro_weight;
        let repeat_cos = REPEAT_AVOID_DEG.to_radians().cos();
        // (is new, asked for, score, axis, angle, up)
        let mut best: Option<(bool, i64, f64, BoardAxis, f64, Vector3<f64>)> = None;
        let steps = ((MAX_TURN_DEG - MIN_TURN_DEG) / TURN_STEP_DEG).round() as usize;
        for axis in BoardAxis::ALL {
            let a = axis.unit();
            let lever = a.cross(&current).norm();
            let balance_per_rad = w * lever / (1.0 + self.turned_rad[axis.index()]);
            for k in 0..=steps {
                for sign in [1.0, -1.0] {
                    let deg = sign * (MIN_TURN_DEG + k as f64 * TURN_STEP_DEG);
                    let rad = deg.to_radians();
                    let u = up_after_turn(&current, axis, rad);
                    let new = self.poses.iter().all(|p| p.dot(&u) < repeat_cos);
                    let r = jacobian_row(&u);
                    let ir = inv * r;
                    let q = 1.0 + r.dot(&ir);
                    let gain = match self.opts.acc {
                        AccTerm::LnDet => q.ln(),
                        AccTerm::Scales => {
                            // Sherman-Morrison: the new diagonal is the old minus ir_i^2 / q.
                            let old: f64 = (0..3).map(|i| inv[(i, i)]).sum();
                            let fall: f64 = (0..3).map(|i| ir[i] * ir[i]).sum::<f64>() / q;
                            (old / (old - fall).max(f64::MIN_POSITIVE)).ln()
                        }
                    };
                    let gyro = match self.opts.gyro {
                        GyroTerm::Information => {
                            let m = self.gyro_info + gyro_info(&u, &(a * rad));
                            w * (ln_det(&m).unwrap_or(gyro_base) - gyro_base)
                        }
                        GyroTerm::Balance => balance_per_rad * rad.abs(),
                        GyroTerm::Off => 0.0,
                    };
                    let asked: f64 = self.wanted.iter().map(|w| w.score(axis, &u)).sum();
                    let asked = (asked / WANTED_STEP).round() as i64;
                    let score = gain + gyro;
                    let better = match best {
                        None => true,
                        Some((bn, ba, bs, ..)) => {
                            (new, asked) > (bn, ba) || ((new, asked) == (bn, ba) && score > bs)
                        }
                    };
                    if better {
                        best = Some((new, asked, score, axis, deg, u));
                    }
                }
            }
        }
        let (_, _, _, axis, angle_deg, target_up) = best?;
        Some(Suggestion {
            target_up,
            axis,
            angle_deg,
            up_label: up_label(&target_up),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::quality::coverage_eigenvalues;
    use crate::recorder::poses::coverage;

    fn follow(n: usize) -> (Planner, Vec<Suggestion>) {
        let mut p = Planner::new();
        p.add_pose(Vector3::z(), None);
        let mut out = Vec::new();
        for _ in 0..n {
            let s = p.suggest().expect("suggestion");
            let turn = s.axis.unit() * s.angle_deg.to_radians();
            p.add_pose(s.target_up, Some(turn));
            out.push(s);
        }
        (p, out)
    }

    #[test]
    fn a_loose_misalignment_gets_a_pose_between_its_axes() {
        // The last of these poses has gravity near -Y, so one turn about Z reaches between X
        // and Y; the plain choice goes elsewhere.
        let (mut p, _) = follow(5);
        let plain = p.suggest().expect("suggestion");
        p.set_wanted(vec![Wanted::Between(0, 1)]);
        let asked = p.suggest().expect("suggestion");
        let between = |s: &Suggestion| (s.target_up.x * s.target_up.y).abs();
        assert!(
            between(&asked) > 0.35 && between(&asked) > between(&plain),
            "asked {:?} (|ux uy| {:.2}), plain {:?} ({:.2})",
            asked.target_up,
            between(&asked),
            plain.target_up,
            between(&plain)
        );
        p.set_wanted(vec![Wanted::TurnAbout(2)]);
        let turn = p.suggest().expect("suggestion");
        assert_eq!(turn.axis.index(), 2, "{turn:?}");
    }

    #[test]
    fn wanted_follows_the_parameter_names_of_the_report() {
        use crate::calib::determined::{Triad, Undetermined};
        let u = |triad, parameter: &str| Undetermined {
            triad,
            parameter: parameter.into(),
            value: 0.0,
            std_dev: None,
            add: String::new(),
        };
        assert_eq!(
            Wanted::of(&u(Triad::Accelerometer, "scale[2]")),
            Some(Wanted::Along(2))
        );
        assert_eq!(
            Wanted::of(&u(Triad::Accelerometer, "misalignment[0][1]")),
            Some(Wanted::Between(0, 1))
        );
        assert_eq!(
            Wanted::of(&u(Triad::Gyroscope, "misalignment[2][0]")),
            Some(Wanted::TurnAbout(0))
        );
        assert_eq!(
            Wanted::of(&u(Triad::Gyroscope, "scale[1]")),
            Some(Wanted::TurnAbout(1))
        );
        assert_eq!(Wanted::of(&u(Triad::Gyroscope, "bias[9]")), None);
    }

    #[test]
    fn nothing_is_suggested_before_a_pose() {
        assert!(Planner::new().suggest().is_none());
        let mut p = Planner::new();
        p.add_pose(Vector3::zeros(), None);
        p.add_pose(Vector3::new(f64::NAN, 0.0, 1.0), None);
        assert!(p.suggest().is_none());
        assert!(p.poses().is_empty());
    }

    #[test]
    fn the_sign_convention_is_the_right_hand_rule() {
        // Counter-clockwise about +X seen from +X brings +Y up.
        let u = up_after_turn(&Vector3::z(), BoardAxis::X, 90f64.to_radians());
        assert!((u - Vector3::y()).norm() < 1e-12, "{u}");
        let u = up_after_turn(&Vector3::z(), BoardAxis::Y, 90f64.to_radians());
        assert!((u + Vector3::x()).norm() < 1e-12, "{u}");
        // The same as nalgebra's rotation of the board (body to world) seen from the body.
        let q = nalgebra::UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.7)
            * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.4);
        let up0 = q.inverse_transform_vector(&Vector3::z());
        let q1 = q * nalgebra::UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -0.9);
        let up1 = q1.inverse_transform_vector(&Vector3::z());
        assert!((up_after_turn(&up0, BoardAxis::Y, -0.9) - up1).norm() < 1e-12);
    }

    #[test]
    fn suggestions_are_turns_within_the_limits_that_reach_their_target() {
        let (p, sugg) = follow(30);
        let poses = p.poses();
        for (k, s) in sugg.iter().enumerate() {
            assert!(
                s.angle_deg.abs() <= MAX_TURN_DEG && s.angle_deg.abs() >= MIN_TURN_DEG,
                "{s}"
            );
            let u = up_after_turn(&poses[k], s.axis, s.angle_deg.to_radians());
            assert!((u - s.target_up).norm() < 1e-12);
            assert!((s.target_up.norm() - 1.0).abs() < 1e-12);
            assert_eq!(s.up_label, up_label(&s.target_up));
        }
    }

    #[test]
    fn following_from_flat_covers_all_faces_within_twelve_poses() {
        let (p, sugg) = follow(12);
        let dirs = p.poses();
        let c = coverage(dirs);
        assert_eq!(c.axes_visited(), 6, "{c} {sugg:?}");
        assert!(c.is_good(), "{c}");
        // The scatter matrix 1/n sum u u^T, and the calibrator's covariance measure.
        let mut m = nalgebra::Matrix3::zeros();
        for u in dirs {
            m += u * u.transpose();
        }
        m /= dirs.len() as f64;
        let min = m.symmetric_eigenvalues().min();
        assert!(min >= 0.2, "scatter {min}");
        assert!(coverage_eigenvalues(dirs)[0] >= 0.15, "{c}");
        // No suggested pose repeats an earlier one.
        for (i, a) in dirs.iter().enumerate() {
            for b in &dirs[..i] {
                assert!(a.angle(b).to_degrees() >= REPEAT_AVOID_DEG - 1e-9);
            }
        }
    }

    #[test]
    fn the_accelerometer_information_is_well_conditioned_after_a_dozen_poses() {
        let (p, _) = follow(12);
        let mut m = Info::zeros();
        for u in p.poses() {
            let r = jacobian_row(u);
            m += r * r.transpose();
        }
        let e = m.symmetric_eigenvalues();
        let (lo, hi) = (e.min(), e.max());
        assert!(lo > 0.05 * p.poses().len() as f64 / 9.0, "{e}");
        assert!(hi / lo < 100.0, "condition {}", hi / lo);
    }

    #[test]
    fn turns_are_spread_over_the_three_axes() {
        let (p, sugg) = follow(24);
        let mut count = [0usize; 3];
        for s in &sugg {
            count[s.axis.index()] += 1;
        }
        assert!(count.iter().all(|c| *c >= 4), "{count:?}");
        let t = p.turned_rad();
        let (lo, hi) = (
            t.iter().fold(f64::MAX, |a, b| a.min(*b)),
            t.iter().fold(0.0f64, |a, b| a.max(*b)),
        );
        assert!(hi / lo < 2.5, "{t:?}");
    }

    #[test]
    fn the_next_suggestion_starts_from_where_the_person_went() {
        let mut p = Planner::new();
        p.add_pose(Vector3::z(), None);
        let s = p.suggest().expect("suggestion");
        // The person turned somewhere else: about Y by -60 deg.
        let went = up_after_turn(&Vector3::z(), BoardAxis::Y, -60f64.to_radians());
        p.add_pose(went * 2.0, Some(Vector3::y() * -60f64.to_radians()));
        let s2 = p.suggest().expect("suggestion");
        let u = up_after_turn(&went, s2.axis, s2.angle_deg.to_radians());
        assert!((u - s2.target_up).norm() < 1e-12);
        assert_ne!(s, s2);
    }

    #[test]
    fn the_sentence_and_the_signed_angle_agree() {
        let (_, sugg) = follow(5);
        for s in &sugg {
            let text = s.to_string();
            assert!(text.starts_with(&format!("next: turn about {} by about ", s.axis)));
            assert!(text.contains(&format!("{:+.0} deg", s.angle_deg)), "{text}");
            let face = format!("until {} points up", s.up_label);
            let edge = format!("until the {} edge points up", s.up_label);
            let corner = format!("until the {} corner points up", s.up_label);
            assert!(
                [face, edge, corner]
                    .iter()
                    .any(|e| text.ends_with(e.as_str())),
                "{text}"
            );
        }
    }
}
