//! Point-to-point moves planned per motor (the seed's point control, section 3), synchronised.
//!
//! Every cable follows the same normalised profile u(t) in [0, 1]: `L_i(t) = L0_i + u(t) (L1_i - L0_i)`,
//! so all motors start and stop together (cdpr-math.md section 9). The duration is set by the slowest
//! motor. The lengths in between are not those of any pose on the straight line: on the seed robot the
//! move across the circle's diameter is off by up to 59.5 mm, enough to slacken or overload cables, so
//! prefer [`pose_move`](super::pose_move) unless the move is short.
use crate::Real;
use nalgebra::SVector;

use super::error::{TrajectoryError, finite};
use super::profile::{MotionLimits, Profile, ProfileKind};
use super::timed::SampleTimes;
use crate::kinematics::inverse;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// A synchronised per-motor move between two sets of cable lengths (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMove<const M: usize> {
    from: SVector<Real, M>,
    to: SVector<Real, M>,
    /// The normalised profile, distance 1.
    profile: Profile,
}

impl<const M: usize> JointMove<M> {
    /// Plans the move from lengths `from` to `to` (m) with shape `kind` and per-cable limits
    /// `limits[i]` (cable speed m/s, acceleration m/s^2, jerk m/s^3). The common profile is the
    /// fastest one whose scaled copies respect every cable's limits: on the fraction u, the limits are
    /// `min_i limit_i / |L1_i - L0_i|` over the cables that move, so at least one cable meets each of
    /// its limits and none exceeds any. Errors if no cable moves or an input is not finite/positive.
    pub fn new(
        from: SVector<Real, M>,
        to: SVector<Real, M>,
        kind: ProfileKind,
        limits: &[MotionLimits; M],
    ) -> Result<Self, TrajectoryError> {
        for v in from.iter().chain(to.iter()) {
            finite("cable length", *v)?;
        }
        let mut unit = MotionLimits { speed: Real::INFINITY, acceleration: Real::INFINITY, jerk: Real::INFINITY };
        for i in 0..M {
            let d = (to[i] - from[i]).abs();
            // Validate every cable's limits, moving or not, so that bad input never passes silently.
            let lim = Profile::new(kind, 1.0, &limits[i]).map(|_| limits[i])?;
            // 1 nm: below any winch's resolution, such a cable does not move.
            if d > 1e-9 {
                unit.speed = unit.speed.min(lim.speed / d);
                unit.acceleration = unit.acceleration.min(lim.acceleration / d);
                unit.jerk = unit.jerk.min(lim.jerk / d);
            }
        }
        if !unit.speed.is_finite() {
            return Err(TrajectoryError::ZeroLength);
        }
        if kind == ProfileKind::Trapezoid {
            // The trapezoid ignores the jerk; keep it finite for validation.
            unit.jerk = 1.0;
        }
        let profile = Profile::new(kind, 1.0, &unit)?;
        Ok(JointMove { from, to, profile })
    }

    /// The per-motor move between two poses of `robot`: the lengths come from inverse kinematics at
    /// the ends only (see the module docs for what happens in between).
    pub fn between_poses<P: MotionPattern<N>, const N: usize>(
        robot: &Robot<P, N, M>,
        from: &SVector<Real, N>,
        to: &SVector<Real, N>,
        kind: ProfileKind,
        limits: &[MotionLimits; M],
    ) -> Result<Self, TrajectoryError> {
        let ik = |x: &SVector<Real, N>, s: Real| {
            inverse(robot, x).map(|k| k.lengths).map_err(|error| TrajectoryError::Kinematics { s, error })
        };
        Self::new(ik(from, 0.0)?, ik(to, 1.0)?, kind, limits)
    }

    /// Times for [`JointMove::lengths`] every `period` (s), the last exactly at the end.
    pub fn sample_times(&self, period: Real) -> Result<SampleTimes, TrajectoryError> {
        SampleTimes::new(self.duration(), period)
    }

    /// Total time, s (the same for every motor).
    pub fn duration(&self) -> Real {
        self.profile.duration()
    }

    /// Start lengths, m.
    pub fn from(&self) -> SVector<Real, M> {
        self.from
    }

    /// End lengths, m.
    pub fn to(&self) -> SVector<Real, M> {
        self.to
    }

    /// The normalised progress u(t) in [0, 1] (1 at and after the end).
    pub fn fraction(&self, t: Real) -> Real {
        let t = if t.is_nan() { 0.0 } else { t };
        self.profile.at(t).s
    }

    /// Cable lengths at time `t` (s, clamped), m; exactly `to` at the end.
    pub fn lengths(&self, t: Real) -> SVector<Real, M> {
        let u = self.fraction(t);
        self.from * (1.0 - u) + self.to * u
    }

    /// Cable speeds dL/dt at time `t`, m/s.
    pub fn speeds(&self, t: Real) -> SVector<Real, M> {
        let t = if t.is_nan() { 0.0 } else { t };
        (self.to - self.from) * self.profile.at(t).v
    }

    /// Cable accelerations d^2 L/dt^2 at time `t`, m/s^2.
    pub fn accelerations(&self, t: Real) -> SVector<Real, M> {
        let t = if t.is_nan() { 0.0 } else { t };
        (self.to - self.from) * self.profile.at(t).a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed;

    /// Largest |L_joint(t) - L_IK(x(t))| (mm) over a move between two circle angles, where x(t) is
    /// the straight pose line timed with the same normalised profile (so "the same time" means the
    /// same fraction u), and the cable where it occurs.
    fn inconsistency_mm(deg0: Real, deg1: Real, kind: ProfileKind) -> (Real, usize) {
        let robot = seed::robot();
        let (x0, x1) = (seed::circle_pose(deg0.to_radians()), seed::circle_pose(deg1.to_radians()));
        let l0 = inverse(&robot, &x0).unwrap().lengths;
        let l1 = inverse(&robot, &x1).unwrap().lengths;
        let mv = JointMove::between_poses(&robot, &x0, &x1, kind, &[MotionLimits::REFERENCE; 4]).unwrap();
        assert_eq!(mv.lengths(0.0), l0);
        assert_eq!(mv.lengths(mv.duration()), l1);
        // 20 000 samples of the move.
        let mut worst = (0.0, 0);
        for t in mv.sample_times(mv.duration() / 20_000.0).unwrap() {
            let u = mv.fraction(t);
            let ik = inverse(&robot, &(x0 * (1.0 - u) + x1 * u)).unwrap().lengths;
            let d = mv.lengths(t) - ik;
            for i in 0..4 {
                if d[i].abs() * 1e3 > worst.0 {
                    worst = (d[i].abs() * 1e3, i);
                }
            }
        }
        worst
    }

    #[test]
    fn per_motor_moves_leave_the_ik_lengths_mid_move() {
        // cdpr-math.md section 9: 59.5 mm across the 700 mm diameter (0 -> 180 degrees), 18.2 mm on
        // the 0 -> 72 degree chord. The references print 0.1 mm; 20 000 samples of u resolve the
        // maximum (a smooth function of u) to far better than that.
        for kind in [ProfileKind::Trapezoid, ProfileKind::SCurve] {
            let (diam, cable) = inconsistency_mm(0.0, 180.0, kind);
            assert!((diam - 59.5).abs() < 0.1, "diameter: {diam} mm");
            assert_eq!(cable, 2); // cable 3, the one whose anchor the line passes closest to
            let (chord, _) = inconsistency_mm(0.0, 72.0, kind);
            assert!((chord - 18.2).abs() < 0.1, "chord: {chord} mm");
        }
    }

    #[test]
    fn all_motors_share_the_duration_and_respect_their_limits() {
        let from = SVector::from([1.0, 1.0, 1.0, 1.0]);
        let to = SVector::from([1.5, 0.9, 1.0, 1.2]);
        let lim = MotionLimits::REFERENCE;
        let mv = JointMove::new(from, to, ProfileKind::SCurve, &[lim; 4]).unwrap();
        // The slowest motor (0.5 m) alone would take the S-curve time of 0.5 m.
        let alone = Profile::new(ProfileKind::SCurve, 0.5, &lim).unwrap().duration();
        // Same closed form scaled by 0.5: rounding only.
        assert!((mv.duration() - alone).abs() < 1e-12);
        assert_eq!(mv.lengths(0.0), from);
        assert_eq!(mv.lengths(mv.duration()), to);
        let n = 5000;
        for k in 0..=n {
            let t = mv.duration() * k as Real / n as Real;
            // 1e-12 relative: rounding of the scaled limits.
            assert!(mv.speeds(t).abs().max() <= lim.speed * (1.0 + 1e-12));
            assert!(mv.accelerations(t).abs().max() <= lim.acceleration * (1.0 + 1e-12));
        }
        assert!(matches!(JointMove::new(from, from, ProfileKind::SCurve, &[lim; 4]), Err(TrajectoryError::ZeroLength)));
        let mut bad = [lim; 4];
        bad[2].speed = -1.0; // a bad limit on a cable that does not move is still an error
        assert!(JointMove::new(from, to, ProfileKind::Trapezoid, &bad).is_err());
    }
}
