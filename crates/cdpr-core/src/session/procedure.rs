//! What a session follows: a plan of set-points at one period, and the procedure around it (the known
//! wrench, the tension level, when to freeze the controller and when to sample, how it ends).

use crate::Real;

use nalgebra::SVector;

use crate::control::TensionLevel;
use crate::trajectory::Timed;

/// One sample of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlanSample<const N: usize> {
    /// Pose.
    pub pose: SVector<Real, N>,
    /// Its rate.
    pub velocity: SVector<Real, N>,
    /// Its second rate.
    pub acceleration: SVector<Real, N>,
}

impl<const N: usize> PlanSample<N> {
    /// At rest at `pose`.
    pub fn still(pose: SVector<Real, N>) -> Self {
        PlanSample { pose, velocity: SVector::zeros(), acceleration: SVector::zeros() }
    }
}

/// A planned motion sampled at a fixed period.
pub trait Plan<const N: usize> {
    /// Sample period, s.
    fn period(&self) -> Real;
    /// Number of samples (at least one).
    fn len(&self) -> usize;
    /// Sample `k` (`k < len()`).
    fn sample(&self, k: usize) -> PlanSample<N>;
    /// Samples that can be read now, from the first: `len()` for a plan held whole, fewer for one that
    /// is still streaming in (the firmware's ring). Past them the session stops (an underrun).
    fn available(&self) -> usize {
        self.len()
    }
    /// True when the plan has no samples.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// The plan at fractional sample index `u`, linearly interpolated and clamped to the ends.
    fn at(&self, u: Real) -> PlanSample<N> {
        let last = self.len().saturating_sub(1);
        let u = if u.is_finite() { u.clamp(0.0, last as Real) } else { 0.0 };
        let k = (u as usize).min(last);
        self.between(k, u - k as Real)
    }
    /// The plan a fraction `f` (in [0, 1)) of the way from sample `k` to the next, clamped to the end.
    fn between(&self, k: usize, f: Real) -> PlanSample<N> {
        let last = self.len().saturating_sub(1);
        let k = k.min(last);
        let f = if f.is_finite() { f.clamp(0.0, 1.0) } else { 0.0 };
        let a = self.sample(k);
        if k == last || f == 0.0 {
            return a;
        }
        let b = self.sample(k + 1);
        PlanSample {
            pose: a.pose.lerp(&b.pose, f),
            velocity: a.velocity.lerp(&b.velocity, f),
            acceleration: a.acceleration.lerp(&b.acceleration, f),
        }
    }
}

/// Samples at a period for `duration` s (at least one sample, the last at the duration or just past it).
fn samples_for(duration: Real, period: Real) -> usize {
    if !(duration > 0.0 && period > 0.0 && duration.is_finite()) {
        return 1;
    }
    // The count saturates rather than wrapping for an absurd duration (the plan then ends early).
    let n = crate::math::ceil(duration / period - crate::tol(1e-9, 1e-4));
    if n >= (usize::MAX / 2) as Real { usize::MAX / 2 } else { n as usize + 1 }
}

/// The platform held at one pose for a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Still<const N: usize> {
    /// The pose.
    pub pose: SVector<Real, N>,
    /// Period, s.
    pub period: Real,
    /// Samples.
    pub len: usize,
}

impl<const N: usize> Still<N> {
    /// `pose` for `duration` s at `period`.
    pub fn new(pose: SVector<Real, N>, duration: Real, period: Real) -> Self {
        Still { pose, period, len: samples_for(duration, period) }
    }
}

impl<const N: usize> Plan<N> for Still<N> {
    fn period(&self) -> Real {
        self.period
    }
    fn len(&self) -> usize {
        self.len
    }
    fn sample(&self, _k: usize) -> PlanSample<N> {
        PlanSample::still(self.pose)
    }
}

/// Small circles about a pose in the plane of its first two coordinates, from the pose and back to it:
/// every winch turns both ways equally often, so gear friction, stiction and back-EMF cancel in the
/// mean of the loads over whole turns (the load calibration's holds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dither<const N: usize> {
    /// The pose circled (the circle passes through it).
    pub pose: SVector<Real, N>,
    /// Radius, m.
    pub radius: Real,
    /// Time of one turn, s.
    pub turn: Real,
    /// Period, s.
    pub period: Real,
    /// Samples.
    pub len: usize,
}

impl<const N: usize> Dither<N> {
    /// Circles of `radius` m, one every `turn` s, about `pose` for `duration` s at `period`.
    pub fn new(pose: SVector<Real, N>, radius: Real, turn: Real, duration: Real, period: Real) -> Self {
        Dither { pose, radius, turn, period, len: samples_for(duration, period) }
    }
}

impl<const N: usize> Plan<N> for Dither<N> {
    fn period(&self) -> Real {
        self.period
    }
    fn len(&self) -> usize {
        self.len
    }
    fn sample(&self, k: usize) -> PlanSample<N> {
        let mut s = PlanSample::still(self.pose);
        if N < 2 || !(self.turn > 0.0) {
            return s;
        }
        let w = 2.0 * crate::consts::PI / self.turn;
        let phi = w * k as Real * self.period;
        let (sn, cs) = (crate::math::sin(phi), crate::math::cos(phi));
        let r = self.radius;
        s.pose[0] += r * cs - r;
        s.pose[1] += r * sn;
        s.velocity[0] = -r * w * sn;
        s.velocity[1] = r * w * cs;
        s.acceleration[0] = -r * w * w * cs;
        s.acceleration[1] = -r * w * w * sn;
        s
    }
}

/// A timed trajectory (a pose-space move, a sweep, a curve) read as a plan at `period`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPlan<T> {
    /// The trajectory.
    pub timed: T,
    /// Period, s.
    pub period: Real,
    len: usize,
}

impl<T> TimedPlan<T> {
    /// `timed` sampled every `period` s, from its start to its end.
    pub fn new<const N: usize>(timed: T, period: Real) -> Self
    where
        T: Timed<N>,
    {
        let len = samples_for(timed.duration(), period);
        TimedPlan { timed, period, len }
    }
}

impl<T: Timed<N>, const N: usize> Plan<N> for TimedPlan<T> {
    fn period(&self) -> Real {
        self.period
    }
    fn len(&self) -> usize {
        self.len
    }
    fn sample(&self, k: usize) -> PlanSample<N> {
        let s = self.timed.sample(k as Real * self.period);
        PlanSample { pose: s.pose, velocity: s.velocity, acceleration: s.acceleration }
    }
}

/// How the tension level changes over a procedure: linearly in its progress from `from` to `to`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pretension {
    /// Scale at the procedure's start.
    pub from: Real,
    /// Scale at its end.
    pub to: Real,
    /// Smallest planned lower limit, N.
    pub floor: Real,
}

impl Pretension {
    /// The robot's own tension level throughout.
    pub const FULL: Pretension = Pretension { from: 1.0, to: 1.0, floor: 0.0 };

    /// A constant level.
    pub const fn at(scale: Real, floor: Real) -> Self {
        Pretension { from: scale, to: scale, floor }
    }

    /// The level a fraction `u` in [0, 1] of the way through.
    pub fn level(&self, u: Real) -> TensionLevel {
        let u = if u.is_finite() { u.clamp(0.0, 1.0) } else { 1.0 };
        TensionLevel { scale: self.from + (self.to - self.from) * u, floor: self.floor }
    }
}

/// What the session does when a procedure's plan reaches its end.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// The session ends: [`super::Outcome::Completed`].
    Complete,
    /// It holds the last sample (supervised) and reports the procedure done, until the caller begins
    /// the next one.
    Hold,
}

/// A procedure: the plan's companions. The plan itself is passed to every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Procedure<const N: usize> {
    /// Known external wrench on the platform (a calibration weight), N and N m.
    pub wrench: SVector<Real, N>,
    /// The tension level over the procedure.
    pub pretension: Pretension,
    /// Plan time (s from the procedure's start) from which the controller's corrections are held as
    /// they are (a still calibration sample: the drums stand still while read).
    pub freeze_from: Option<Real>,
    /// Plan times (s) between which the cycles are marked for sampling.
    pub sample: Option<(Real, Real)>,
    /// What happens at the plan's end.
    pub end: End,
}

impl<const N: usize> Procedure<N> {
    /// Follow a plan at the robot's own tension level and end the session at its end: a run.
    pub fn follow() -> Self {
        Procedure {
            wrench: SVector::zeros(),
            pretension: Pretension::FULL,
            freeze_from: None,
            sample: None,
            end: End::Complete,
        }
    }

    /// A step of a longer procedure: hold at its end until the next.
    pub fn step() -> Self {
        Procedure { end: End::Hold, ..Self::follow() }
    }

    /// With the known wrench `w`.
    pub fn with_wrench(self, w: SVector<Real, N>) -> Self {
        Procedure { wrench: w, ..self }
    }

    /// With the tension level `p`.
    pub fn with_pretension(self, p: Pretension) -> Self {
        Procedure { pretension: p, ..self }
    }

    /// Sampling between plan times `from` and `to` (s).
    pub fn sampling(self, from: Real, to: Real) -> Self {
        Procedure { sample: Some((from, to)), ..self }
    }

    /// Frozen corrections from plan time `t` (s).
    pub fn frozen_from(self, t: Real) -> Self {
        Procedure { freeze_from: Some(t), ..self }
    }
}
