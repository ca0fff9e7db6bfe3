//! Plans a run follows (std): a shape (the seed circle, a polyline from a file) timed with the
//! jerk-limited S-curve along its arc length and slowed to the motors' cap, the straight pose-space
//! ramp from where the platform is to the shape's start, sampled into one
//! [`SampledPlan`](crate::session::SampledPlan) with named segments. The pre-flight check still
//! verifies every sample.

use crate::Real;
use std::vec::Vec;

use nalgebra::SVector;

use super::{Circle, MotionLimits, OwnedPolyline, Path, ProfileKind, Sampler, Timed, Trajectory, TrajectoryError};
use super::{cable_speed_from_servo, pose_move};
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::session::{PlanSample, SampledPlan};

/// A geometric shape to follow.
#[derive(Clone, Debug)]
pub enum Shape<const N: usize> {
    /// The circle of eq. 7 (any centre, radius, start, direction, laps).
    Circle(Circle),
    /// Straight segments through poses.
    Polyline(OwnedPolyline<N>),
}

impl<const N: usize> Shape<N> {
    /// Name for logs and segments.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Circle(_) => "circle",
            Shape::Polyline(_) => "path",
        }
    }
}

impl Shape<3> {
    /// The first pose.
    pub fn start(&self) -> SVector<Real, 3> {
        match self {
            Shape::Circle(c) => Path::pose(c, 0.0),
            Shape::Polyline(p) => Path::pose(p, 0.0),
        }
    }
}

/// Path limits and the motors' speed limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Path speed, m/s.
    pub speed: Real,
    /// Path acceleration, m/s^2.
    pub accel: Real,
    /// Path jerk, m/s^3.
    pub jerk: Real,
    /// Servo speed limit, steps/s.
    pub max_motor_speed: Real,
}

impl Timing {
    fn limits(&self) -> MotionLimits {
        MotionLimits { speed: self.speed, acceleration: self.accel, jerk: self.jerk }
    }
}

/// Why a plan could not be made.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanError {
    /// The motors' speed limit is not a positive number.
    MotorLimit(TrajectoryError),
    /// The shape cannot be timed under the limits.
    Shape {
        /// The shape's name.
        name: &'static str,
        /// Why.
        error: TrajectoryError,
    },
    /// The straight move between two poses cannot be timed.
    Move {
        /// From.
        from: Vec<Real>,
        /// To.
        to: Vec<Real>,
        /// Why.
        error: TrajectoryError,
    },
    /// The sampling period is not a positive number, or the plan would have too many samples.
    Sampling(TrajectoryError),
}

impl core::fmt::Display for PlanError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            PlanError::MotorLimit(e) => write!(f, "the motor speed limit: {e}"),
            PlanError::Shape { name, error } => write!(f, "cannot plan the {name}: {error}"),
            PlanError::Move { from, to, error } => write!(f, "cannot plan the move from {from:?} to {to:?}: {error}"),
            PlanError::Sampling(e) => write!(f, "sampling: {e}"),
        }
    }
}

impl std::error::Error for PlanError {}

/// Most samples a plan may have (about 14 hours at 200 Hz): a period or a speed far off would
/// otherwise ask for more memory than a machine has.
pub const MAX_PLAN_SAMPLES: usize = 10_000_000;

fn cable_speeds<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    timing: &Timing,
) -> Result<SVector<Real, M>, PlanError> {
    let mut v = SVector::<Real, M>::zeros();
    for i in 0..M {
        v[i] = cable_speed_from_servo(&robot.cable(i).winch, timing.max_motor_speed).map_err(PlanError::MotorLimit)?;
    }
    Ok(v)
}

fn collect<T: Timed<N>, const N: usize>(t: &T, period: Real) -> Result<Vec<PlanSample<N>>, PlanError> {
    let n = t.duration() / period;
    if !(n < MAX_PLAN_SAMPLES as Real) {
        return Err(PlanError::Sampling(TrajectoryError::NotPositive {
            what: "samples within the plan's limit",
            value: n,
        }));
    }
    let sampler = Sampler::new(t, period).map_err(PlanError::Sampling)?;
    Ok(sampler.map(|s| PlanSample { pose: s.pose, velocity: s.velocity, acceleration: s.acceleration }).collect())
}

/// Samples of `shape` under `timing` every `period` s, from rest to rest.
pub fn shape_samples<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    shape: &Shape<N>,
    timing: Timing,
    period: Real,
) -> Result<Vec<PlanSample<N>>, PlanError>
where
    Circle: Path<N>,
{
    let caps = cable_speeds(robot, &timing)?;
    let name = shape.name();
    let plan = |error| PlanError::Shape { name, error };
    match shape {
        Shape::Circle(c) => collect(
            &Trajectory::with_motor_limits(robot, *c, ProfileKind::SCurve, &timing.limits(), &caps).map_err(plan)?,
            period,
        ),
        Shape::Polyline(p) => collect(
            &Trajectory::with_motor_limits(robot, p.clone(), ProfileKind::SCurve, &timing.limits(), &caps)
                .map_err(plan)?,
            period,
        ),
    }
}

/// A straight pose-space move from `from` to `to` (the ramp to a trajectory's start, and `goto`);
/// empty when the two poses are within 1 µm and 1 µrad.
pub fn ramp<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    from: &SVector<Real, N>,
    to: &SVector<Real, N>,
    timing: Timing,
    period: Real,
) -> Result<Vec<PlanSample<N>>, PlanError> {
    if (to - from).abs().max() < 1e-6 {
        return Ok(Vec::new());
    }
    let caps = cable_speeds(robot, &timing)?;
    let t = pose_move(robot, *from, *to, ProfileKind::SCurve, &timing.limits(), &caps).map_err(|error| {
        PlanError::Move { from: from.iter().copied().collect(), to: to.iter().copied().collect(), error }
    })?;
    collect(&t, period)
}

/// A ramp from `from` (if given) to the shape's start, then the shape.
pub fn build<P: MotionPattern<3>, const M: usize>(
    robot: &Robot<P, 3, M>,
    from: Option<&SVector<Real, 3>>,
    shape: &Shape<3>,
    timing: Timing,
    ramp_timing: Timing,
    period: Real,
) -> Result<SampledPlan<3>, PlanError> {
    let mut plan = SampledPlan::new(period);
    if let Some(f) = from {
        plan.push("ramp", ramp(robot, f, &shape.start(), ramp_timing, period)?);
    }
    plan.push(shape.name(), shape_samples(robot, shape, timing, period)?);
    Ok(plan)
}

/// The circle a robot follows when no shape is given, as (centre x, y; radius; height z), m: the
/// middle of the file's frame where it gives one (a wall plotter's region below its anchors), else
/// the anchors' centroid, over a Hangprinter's low anchors and at their mean height (not the middle
/// of their bounding box, where its ceiling cable would lean and the low ones pull down too steeply
/// for f_max); the radius a quarter of the frame's smaller half-width.
pub fn default_circle<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
) -> ([Real; 2], Real, Real) {
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    let mut centre = (lo + hi) * 0.5;
    if robot.layout().frame.is_none() {
        centre = robot.anchors().iter().fold(nalgebra::Vector3::zeros(), |a, b| a + b) / M as Real;
    }
    ([centre.x, centre.y], 0.25 * 0.5 * (hi.x - lo.x).min(hi.y - lo.y), centre.z)
}

/// A ramp from `from` (if given) to the start of `path`, then `path` as the segment `name`: the
/// plan of any motion pattern (a [`super::PatternCircle`], a polyline of the pattern's poses).
#[allow(clippy::too_many_arguments)]
pub fn build_path<P: MotionPattern<N>, const N: usize, const M: usize, Pa: Path<N>>(
    robot: &Robot<P, N, M>,
    from: Option<&SVector<Real, N>>,
    path: Pa,
    name: &'static str,
    timing: Timing,
    ramp_timing: Timing,
    period: Real,
) -> Result<SampledPlan<N>, PlanError> {
    let mut plan = SampledPlan::new(period);
    let start = path.pose(0.0);
    if let Some(f) = from {
        plan.push("ramp", ramp(robot, f, &start, ramp_timing, period)?);
    }
    let caps = cable_speeds(robot, &timing)?;
    let t = Trajectory::with_motor_limits(robot, path, ProfileKind::SCurve, &timing.limits(), &caps)
        .map_err(|error| PlanError::Shape { name, error })?;
    plan.push(name, collect(&t, period)?);
    Ok(plan)
}

/// A straight move from `from` to `to` (`goto`), or a one-sample hold where the two coincide.
pub fn move_to<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    from: &SVector<Real, N>,
    to: &SVector<Real, N>,
    timing: Timing,
    period: Real,
) -> Result<SampledPlan<N>, PlanError> {
    let mut plan = SampledPlan::new(period);
    plan.push("goto", ramp(robot, from, to, timing, period)?);
    if plan.samples.is_empty() {
        plan.push("hold", [PlanSample::still(*from)]);
    }
    Ok(plan)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::Plan;

    fn timing() -> Timing {
        Timing { speed: 0.06, accel: 0.5, jerk: 5.0, max_motor_speed: 3400.0 }
    }

    #[test]
    fn a_plan_is_a_ramp_then_the_circle_at_one_period() {
        let robot = crate::seed::robot();
        let circle = Circle::new([-0.125, -0.11], 0.35, 0.0, 1, 0.25, 0.0).unwrap();
        let shape = Shape::Circle(circle);
        let plan = build(&robot, Some(&SVector::zeros()), &shape, timing(), timing(), 0.01).unwrap();
        assert_eq!(plan.segments.len(), 2);
        let first = plan.segments[1].first;
        // The circle starts at (x' + R, y') = (0.225, -0.110) m, where the ramp ends (to rounding).
        assert!((plan.samples[first].pose - SVector::from([0.225, -0.11, 0.0])).norm() < 1e-9);
        assert!((plan.samples[first - 1].pose - plan.samples[first].pose).norm() < 1e-9);
        assert!(plan.samples.iter().all(|s| s.velocity.xy().norm() <= 0.06 + 1e-9));
        // Between two samples the session's view interpolates linearly.
        let mid = plan.at(first as Real + 0.5);
        let halfway = plan.samples[first].pose.lerp(&plan.samples[first + 1].pose, 0.5);
        assert!((mid.pose - halfway).norm() < 1e-12);
    }

    #[test]
    fn a_plan_that_would_not_fit_in_memory_is_refused() {
        let robot = crate::seed::robot();
        let shape = Shape::Circle(Circle::seed());
        // 1e-9 m/s: the circle would take 70 years, 4e11 samples at 200 Hz.
        let slow = Timing { speed: 1e-9, ..timing() };
        let e = build(&robot, None, &shape, slow, timing(), 0.005).unwrap_err();
        assert!(matches!(e, PlanError::Sampling(_)), "{e}");
        // A period of 1 ns at the default speed asks for 1e10 samples: refused too.
        let e = build(&robot, None, &shape, timing(), timing(), 1e-9).unwrap_err();
        assert!(matches!(e, PlanError::Sampling(_)), "{e}");
    }
}
