//! A path timed by a profile: samples (pose, velocity, acceleration) at any time, and a sampler at the
//! control period with the final sample exactly at the end.

use crate::Real;
use nalgebra::SVector;

use super::accel_cap::{AccelCap, motor_accel_cap};
use super::error::{TrajectoryError, positive};
use super::path::{Line, Path};
use super::profile::{MotionLimits, Profile, ProfileKind};
use super::speed_cap::{SpeedCap, motor_speed_cap};
use crate::math::clamp_to;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// One set-point of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<const N: usize> {
    /// Time from the start, s.
    pub t: Real,
    /// Arc length along the path, m.
    pub s: Real,
    /// Path speed ds/dt, m/s.
    pub s_dot: Real,
    /// Pose (pattern coordinates, m and rad).
    pub pose: SVector<Real, N>,
    /// d pose / dt: `x_s s'` (m/s and rad/s).
    pub velocity: SVector<Real, N>,
    /// d^2 pose / dt^2: `x_s s'' + x_ss s'^2` (m/s^2 and rad/s^2), the feed-forward acceleration.
    /// Polyline corners are not included (there it is a velocity jump).
    pub acceleration: SVector<Real, N>,
}

/// A path `Pa` timed along its arc length by a rest-to-rest profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory<Pa, const N: usize> {
    path: Pa,
    profile: Profile,
    cap: Option<SpeedCap>,
    accel_cap: Option<AccelCap>,
}

impl<Pa: Path<N>, const N: usize> Trajectory<Pa, N> {
    /// Times `path` with a profile of shape `kind` under path limits `limits` (m/s, m/s^2, m/s^3 on
    /// the arc length). No motor limits: see [`Trajectory::with_motor_limits`].
    pub fn new(path: Pa, kind: ProfileKind, limits: &MotionLimits) -> Result<Self, TrajectoryError> {
        let profile = Profile::new(kind, path.length(), limits)?;
        Ok(Trajectory { path, profile, cap: None, accel_cap: None })
    }

    /// Times `path` with a profile planned elsewhere; its distance must equal the path length (to
    /// 1e-9 relative, rounding of a length computed another way).
    pub fn from_profile(path: Pa, profile: Profile) -> Result<Self, TrajectoryError> {
        let (l, d) = (path.length(), profile.distance());
        if !l.is_finite() || (l - d).abs() > 1e-9 * l {
            return Err(TrajectoryError::DistanceMismatch { path: l, profile: d });
        }
        Ok(Trajectory { path, profile, cap: None, accel_cap: None })
    }

    /// Times `path` for `robot` as [`Trajectory::new`] does, with the path speed lowered to the
    /// motors' cap ([`motor_speed_cap`]) so that no cable exceeds `cable_speed_max` (m/s, one per
    /// cable). The cap found (limiting arc length and cable) is kept in [`Trajectory::speed_cap`].
    pub fn with_motor_limits<P: MotionPattern<N>, const M: usize>(
        robot: &Robot<P, N, M>,
        path: Pa,
        kind: ProfileKind,
        limits: &MotionLimits,
        cable_speed_max: &SVector<Real, M>,
    ) -> Result<Self, TrajectoryError> {
        let cap = motor_speed_cap(robot, &path, cable_speed_max)?;
        let profile = Profile::new(kind, path.length(), &limits.with_speed_at_most(cap.speed))?;
        Ok(Trajectory { path, profile, cap: Some(cap), accel_cap: None })
    }

    /// As [`Trajectory::with_motor_limits`], and also within the cables' acceleration limits
    /// `cable_accel_max` (m/s^2, one per cable): the path speed and acceleration are lowered as
    /// [`motor_accel_cap`] finds (kept in [`Trajectory::accel_cap`]). The jerk limit stays as given.
    pub fn with_cable_limits<P: MotionPattern<N>, const M: usize>(
        robot: &Robot<P, N, M>,
        path: Pa,
        kind: ProfileKind,
        limits: &MotionLimits,
        cable_speed_max: &SVector<Real, M>,
        cable_accel_max: &SVector<Real, M>,
    ) -> Result<Self, TrajectoryError> {
        let cap = motor_speed_cap(robot, &path, cable_speed_max)?;
        let speed = positive("speed", limits.speed)?.min(cap.speed);
        let acceleration = positive("acceleration", limits.acceleration)?;
        let accel = motor_accel_cap(robot, &path, speed, cable_accel_max)?;
        let lowered =
            MotionLimits { speed: accel.speed, acceleration: acceleration.min(accel.acceleration), jerk: limits.jerk };
        let profile = Profile::new(kind, path.length(), &lowered)?;
        Ok(Trajectory { path, profile, cap: Some(cap), accel_cap: Some(accel) })
    }

    /// The motors' acceleration cap, if planned with [`Trajectory::with_cable_limits`].
    pub fn accel_cap(&self) -> Option<&AccelCap> {
        self.accel_cap.as_ref()
    }

    /// The path.
    pub fn path(&self) -> &Pa {
        &self.path
    }

    /// The profile along the arc length.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// The motors' speed cap, if the trajectory was planned with [`Trajectory::with_motor_limits`].
    pub fn speed_cap(&self) -> Option<&SpeedCap> {
        self.cap.as_ref()
    }

    /// Total time, s.
    pub fn duration(&self) -> Real {
        self.profile.duration()
    }

    /// The set-point at time `t` (s, clamped to [0, duration]); at the duration it is exactly the
    /// path's end pose, at rest.
    pub fn sample(&self, t: Real) -> Sample<N> {
        let t = if t.is_nan() { 0.0 } else { clamp_to(t, 0.0, self.duration()) };
        sample_path(&self.path, t, &self.profile.at(t))
    }

    /// Samples at `t = k * period` (s, positive) for k = 0, 1, ... while before the end, then one
    /// final sample exactly at the duration (a regular sample within 1e-9 periods of the end is
    /// replaced by it, so the last interval is in (1e-9 period, period]).
    pub fn sampler(&self, period: Real) -> Result<Sampler<'_, Self, N>, TrajectoryError> {
        Sampler::new(self, period)
    }
}

impl<Pa: Path<N>, const N: usize> Timed<N> for Trajectory<Pa, N> {
    fn duration(&self) -> Real {
        Trajectory::duration(self)
    }
    fn sample(&self, t: Real) -> Sample<N> {
        Trajectory::sample(self, t)
    }
}

/// The set-point on `path` at time `t` for the arc-length state `st`: `x(s)`, `x_s s'`,
/// `x_s s'' + x_ss s'^2`.
pub(crate) fn sample_path<Pa: Path<N> + ?Sized, const N: usize>(
    path: &Pa,
    t: Real,
    st: &super::profile::ProfileState,
) -> Sample<N> {
    let tangent = path.tangent(st.s);
    let velocity = tangent * st.v;
    let acceleration = tangent * st.a + path.d2(st.s) * (st.v * st.v);
    Sample { t, s: st.s, s_dot: st.v, pose: path.pose(st.s), velocity, acceleration }
}

/// Anything that gives a set-point at any time within a duration: [`Trajectory`] and
/// [`ScaledTrajectory`](super::ScaledTrajectory). The simulator and the CLI can take either.
pub trait Timed<const N: usize> {
    /// Total time, s.
    fn duration(&self) -> Real;
    /// The set-point at time `t` (s, clamped to [0, duration]); exactly the end pose at the duration.
    fn sample(&self, t: Real) -> Sample<N>;
}

/// Times `t = k * period` for k = 0, 1, ... while before `end`, then `end` itself exactly (a regular
/// time within 1e-9 periods of the end is replaced by it, so the last interval is in
/// (1e-9 period, period]). For moves that are not [`Timed`], e.g. [`JointMove`](super::JointMove).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleTimes {
    end: Real,
    period: Real,
    k: u64,
    done: bool,
}

impl SampleTimes {
    /// Times from 0 to `end` (s, >= 0) every `period` (s, positive).
    pub fn new(end: Real, period: Real) -> Result<Self, TrajectoryError> {
        let period = positive("sampling period", period)?;
        if !(end.is_finite() && end >= 0.0) {
            return Err(TrajectoryError::NotPositive { what: "duration", value: end });
        }
        Ok(SampleTimes { end, period, k: 0, done: false })
    }
}

impl Iterator for SampleTimes {
    type Item = Real;

    fn next(&mut self) -> Option<Real> {
        if self.done {
            return None;
        }
        // k * period rather than a running sum, so that the times do not drift.
        let t = self.k as Real * self.period;
        if t >= self.end - 1e-9 * self.period {
            self.done = true;
            return Some(self.end);
        }
        self.k += 1;
        Some(t)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        if self.done {
            return (0, Some(0));
        }
        // Regular times left plus the end; rounding of k * period can move the count by one.
        let total = crate::math::ceil(self.end / self.period).max(0.0) + 1.0;
        let left = (total - self.k as Real).max(1.0);
        if left > usize::MAX as Real / 2.0 {
            return (usize::MAX / 2, None);
        }
        ((left as usize).saturating_sub(1).max(1), Some(left as usize + 1))
    }
}

/// Iterator over set-points at the control period ([`Trajectory::sampler`], [`Sampler::new`]) at the
/// times of [`SampleTimes`]: the first at t = 0, the last exactly at the end. Allocates nothing.
#[derive(Debug, Clone)]
pub struct Sampler<'a, T: ?Sized, const N: usize> {
    trajectory: &'a T,
    times: SampleTimes,
}

impl<'a, T: Timed<N> + ?Sized, const N: usize> Sampler<'a, T, N> {
    /// Samples `trajectory` every `period` (s, positive).
    pub fn new(trajectory: &'a T, period: Real) -> Result<Self, TrajectoryError> {
        Ok(Sampler { trajectory, times: SampleTimes::new(trajectory.duration(), period)? })
    }
}

impl<T: Timed<N> + ?Sized, const N: usize> Iterator for Sampler<'_, T, N> {
    type Item = Sample<N>;

    fn next(&mut self) -> Option<Sample<N>> {
        self.times.next().map(|t| self.trajectory.sample(t))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.times.size_hint()
    }
}

/// The safer point-to-point move (cdpr-math.md section 9): a straight line in pose space from `from`
/// to `to`, timed with `kind` under the path limits and slowed to the motors' cap, so that every cable
/// length comes from inverse kinematics of a pose on the line. Rotation counts in the arc length with
/// the robot's characteristic length (its platform reach, [`Line::with_rotation_length`]), so a turn in
/// place is a move too.
pub fn pose_move<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    from: SVector<Real, N>,
    to: SVector<Real, N>,
    kind: ProfileKind,
    limits: &MotionLimits,
    cable_speed_max: &SVector<Real, M>,
) -> Result<Trajectory<Line<N>, N>, TrajectoryError> {
    let line = Line::with_rotation_length::<P>(from, to, robot.characteristic_length())?;
    Trajectory::with_motor_limits(robot, line, kind, limits, cable_speed_max)
}
