//! A simulated person who is told which turn to make next ("turn about X by about +70 deg")
//! and makes it with a hand's errors, or now and then ignores the advice and turns anywhere.
//!
//! The person answers each request with a [`Move`] for [`Trajectory::from_moves`]: the turn
//! about the requested body axis, tilted by a random angle ([`PersonSpec::axis_tilt_deg`],
//! Gaussian, towards a random perpendicular), by the requested angle plus a Gaussian error
//! ([`PersonSpec::angle_sd_deg`]); with the defaults the pose reached is typically 15 to 20
//! degrees from the one asked for. A move lasts 1 to 2.5 s, wobbles about a random
//! perpendicular axis and translates the hand a few centimetres. With probability
//! [`PersonSpec::ignore_prob`] (or when nothing is asked) the person turns by 60 to 85 degrees
//! about a random axis instead.
//!
//! Invariants: all randomness comes from the seed given to [`Person::new`] (ChaCha8, its own
//! stream), so a person is reproducible; the moves are always valid for
//! [`Trajectory::from_moves`] (angles within 180 degrees, finite axes).
//!
//! [`Trajectory::from_moves`]: super::Trajectory::from_moves

use nalgebra::{Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal, UnitSphere};

use super::trajectory::Move;

/// The person's stream of the seed (the session's streams are 1 to 5).
const STREAM_PERSON: u64 = 6;

/// How a simulated person moves.
#[derive(Debug, Clone, PartialEq)]
pub struct PersonSpec {
    /// Probability of ignoring a request and turning anywhere, in [0, 1].
    pub ignore_prob: f64,
    /// Standard deviation of the tilt of the turn axis away from the requested one, degrees.
    pub axis_tilt_deg: f64,
    /// Standard deviation of the angle error, degrees.
    pub angle_sd_deg: f64,
    /// Range of the duration of a move, seconds.
    pub min_move_s: f64,
    pub max_move_s: f64,
    /// Peak wobble (drawn in [0.5, 1] times this, random sign and perpendicular axis), degrees.
    pub wobble_deg: f64,
    /// Hand translation per move (drawn in [0.5, 1] times this, random direction), metres.
    pub translation_m: f64,
    /// Hold after each move, seconds.
    pub hold_s: f64,
    /// Range of an ignoring person's turn, degrees.
    pub random_min_deg: f64,
    pub random_max_deg: f64,
}

impl Default for PersonSpec {
    fn default() -> Self {
        Self {
            ignore_prob: 0.15,
            axis_tilt_deg: 10.0,
            angle_sd_deg: 10.0,
            min_move_s: 1.0,
            max_move_s: 2.5,
            wobble_deg: 3.0,
            translation_m: 0.03,
            hold_s: 3.0,
            random_min_deg: 60.0,
            random_max_deg: 85.0,
        }
    }
}

/// A simulated person; see the module docs.
#[derive(Debug, Clone)]
pub struct Person {
    spec: PersonSpec,
    rng: ChaCha8Rng,
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let [x, y, z]: [f64; 3] = UnitSphere.sample(rng);
    Vector3::new(x, y, z)
}

/// A unit vector perpendicular to the unit `axis`, from a random draw.
fn perpendicular(rng: &mut ChaCha8Rng, axis: &Vector3<f64>) -> Vector3<f64> {
    let v = random_unit(rng);
    let p = v - axis * axis.dot(&v);
    if p.norm() > 1e-6 {
        p.normalize()
    } else {
        axis.cross(&Vector3::x())
            .try_normalize(1e-6)
            .unwrap_or_else(Vector3::y)
    }
}

impl Person {
    pub fn new(spec: PersonSpec, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(STREAM_PERSON);
        Self { spec, rng }
    }

    /// The next move, asked to turn about the body axis `request.0` (need not be unit) by
    /// `request.1` degrees (right-hand rule); `None` or an unusable request (zero or
    /// non-finite): a turn anywhere. Returns the move and whether it followed the request.
    pub fn respond(&mut self, request: Option<(Vector3<f64>, f64)>) -> (Move, bool) {
        let request =
            request.filter(|(a, d)| a.norm() > 1e-9 && a.norm().is_finite() && d.is_finite());
        // Drawn every time, so the rest of the draws do not depend on whether a request came.
        let ignore = self.rng.random::<f64>() < self.spec.ignore_prob;
        let (axis, angle_deg, followed) = match request {
            Some((a, deg)) if !ignore => {
                let a = a.normalize();
                let tilt = self.spec.axis_tilt_deg.to_radians()
                    * self.rng.sample::<f64, _>(StandardNormal);
                let towards = perpendicular(&mut self.rng, &a);
                let q =
                    UnitQuaternion::from_axis_angle(&Unit::new_normalize(a.cross(&towards)), tilt);
                let err = self.spec.angle_sd_deg * self.rng.sample::<f64, _>(StandardNormal);
                let deg = (deg + err).clamp(-175.0, 175.0);
                (q * a, deg, true)
            }
            _ => {
                let a = random_unit(&mut self.rng);
                let deg = uniform(
                    &mut self.rng,
                    self.spec.random_min_deg,
                    self.spec.random_max_deg,
                );
                (a, deg, false)
            }
        };
        let duration_s = uniform(&mut self.rng, self.spec.min_move_s, self.spec.max_move_s);
        let wobble_axis = perpendicular(&mut self.rng, &axis.normalize());
        let sign = if self.rng.random::<bool>() { 1.0 } else { -1.0 };
        let wobble_deg = sign * self.spec.wobble_deg * uniform(&mut self.rng, 0.5, 1.0);
        let translation_m = random_unit(&mut self.rng)
            * (self.spec.translation_m * uniform(&mut self.rng, 0.5, 1.0));
        let m = Move {
            axis,
            angle_deg,
            duration_s,
            wobble_axis,
            wobble_deg,
            translation_m,
            hold_s: self.spec.hold_s,
        };
        (m, followed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{trajectory::gravity_direction_body, SessionConfig, Trajectory};

    #[test]
    fn a_person_reaches_about_the_requested_pose() {
        let mut p = Person::new(PersonSpec::default(), 1);
        let cfg = SessionConfig::calibration(200.0, 1);
        let mut followed = 0;
        let mut errs = Vec::new();
        for _ in 0..200 {
            let (m, f) = p.respond(Some((Vector3::x(), 70.0)));
            if !f {
                continue;
            }
            followed += 1;
            let traj = Trajectory::from_moves(&cfg, &[m]).expect("valid move");
            let q = traj.analytic_orientation(traj.duration_s());
            let asked = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 70f64.to_radians());
            errs.push(q.angle_to(&asked).to_degrees());
            // The hold is still: gravity there is a real pose.
            assert!(gravity_direction_body(&q).norm() > 0.99);
            assert!((1.0..=2.5).contains(&m.duration_s));
        }
        // About 15 % ignore.
        assert!((150..=190).contains(&followed), "{followed}");
        errs.sort_by(f64::total_cmp);
        let median = errs[errs.len() / 2];
        assert!((8.0..25.0).contains(&median), "median error {median} deg");
    }

    #[test]
    fn the_same_seed_gives_the_same_person() {
        let mut a = Person::new(PersonSpec::default(), 5);
        let mut b = Person::new(PersonSpec::default(), 5);
        for k in 0..20 {
            let req = (k % 3 != 0).then_some((Vector3::y(), -45.0));
            assert_eq!(a.respond(req), b.respond(req));
        }
        let (m, f) = a.respond(Some((Vector3::zeros(), 40.0)));
        assert!(!f && (60.0..=85.0).contains(&m.angle_deg));
    }
}
