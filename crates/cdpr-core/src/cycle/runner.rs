//! The run around the cycle: where on the plan to be (time scaling from 1 to 0 on a stop), the
//! phases follow, stop and hold, and how the run ends. Every shell drives the same runner.

use crate::Real;
use core::fmt;

use nalgebra::SVector;

use super::{Cycle, Output, Reading, SetPoint, StopReason};
use crate::control::ConfigError;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// One sample of a plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanSample<const N: usize> {
    /// Pose.
    pub pose: SVector<Real, N>,
    /// Its rate.
    pub velocity: SVector<Real, N>,
    /// Its second rate.
    pub acceleration: SVector<Real, N>,
}

/// A planned motion sampled at a fixed period (a ramp to the start, then the trajectory).
pub trait Plan<const N: usize> {
    /// Sample period, s.
    fn period(&self) -> Real;
    /// Number of samples (at least one).
    fn len(&self) -> usize;
    /// Sample `k` (`k < len()`).
    fn sample(&self, k: usize) -> PlanSample<N>;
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

/// Where the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Following the plan at full speed.
    Follow,
    /// Decelerating along the plan to a stop.
    Stop,
    /// Holding the pose where the stop ended (supervised like every phase).
    Hold,
}

impl Phase {
    /// Name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Follow => "follow",
            Phase::Stop => "stop",
            Phase::Hold => "hold",
        }
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The plan ran to its end.
    Completed,
    /// Stopped on request (Ctrl-C, SIGTERM, a host command) and, unless holding, ended.
    Interrupted,
    /// Stopped under control after a safety trigger.
    SafetyStop(StopReason),
}

impl Outcome {
    /// Name for summaries.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Interrupted => "interrupted",
            Outcome::SafetyStop(_) => "safety_stop",
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Completed => write!(f, "completed"),
            Outcome::Interrupted => write!(f, "interrupted"),
            Outcome::SafetyStop(r) => write!(f, "safety stop: {r}"),
        }
    }
}

/// Settings of the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunnerConfig {
    /// Deceleration of a controlled stop along the path, m/s^2.
    pub stop_decel: Real,
    /// Shortest stop, s (a stop from rest still takes this long).
    pub min_stop: Real,
    /// After an interrupt, hold (supervised) until the shell ends the run; otherwise end after the stop.
    pub hold_after_interrupt: bool,
}

impl Default for RunnerConfig {
    fn default() -> Self {
        RunnerConfig { stop_decel: 0.5, min_stop: 0.05, hold_after_interrupt: false }
    }
}

/// The runner's output for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOutput<const N: usize, const M: usize> {
    /// The cycle's output (goals to send, estimates, flags).
    pub cycle: Output<N, M>,
    /// The set-point this cycle used (time-scaled).
    pub set: SetPoint<N>,
    /// Fractional plan index of the set-point.
    pub progress: Real,
    /// The phase of this cycle.
    pub phase: Phase,
    /// A stop began this cycle, for this reason (`None` for an interrupt).
    pub stop_began: Option<Option<StopReason>>,
    /// The run is over: send this cycle's goals, then end.
    pub done: Option<Outcome>,
}

/// A cycle plus the plan's time scaling and phases.
#[derive(Debug, Clone)]
pub struct Runner<const N: usize, const M: usize> {
    cycle: Cycle<N, M>,
    config: RunnerConfig,
    /// Where on the plan: sample `k` plus a fraction. Kept apart so that a long plan advances as
    /// finely at its end as at its start (a single f32 index near 10 000 moves in steps of 1e-3).
    k: usize,
    frac: Real,
    rate: Real,
    stop_rate: Real,
    phase: Phase,
    started: bool,
    stopping: Option<Option<StopReason>>,
    interrupt: bool,
}

impl<const N: usize, const M: usize> Runner<N, M> {
    /// A runner at the start of a plan.
    pub fn new(cycle: Cycle<N, M>, config: RunnerConfig) -> Result<Self, ConfigError> {
        for (name, value, ok) in [
            ("stop_decel", config.stop_decel, config.stop_decel > 0.0),
            ("min_stop", config.min_stop, config.min_stop > 0.0),
        ] {
            if !value.is_finite() || !ok {
                return Err(ConfigError::Field { name, value });
            }
        }
        Ok(Runner {
            cycle,
            config,
            k: 0,
            frac: 0.0,
            rate: 1.0,
            stop_rate: 0.0,
            phase: Phase::Follow,
            started: false,
            stopping: None,
            interrupt: false,
        })
    }

    /// The cycle.
    pub fn cycle(&self) -> &Cycle<N, M> {
        &self.cycle
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Asks for a controlled stop (Ctrl-C, SIGTERM, a host command); taken at the next step.
    pub fn interrupt(&mut self) {
        self.interrupt = true;
    }

    /// One cycle at time `t`: the set-point from the plan, the cycle, the phase logic.
    pub fn step<P: MotionPattern<N>, L: Plan<N> + ?Sized>(
        &mut self,
        robot: &Robot<P, N, M>,
        t: Real,
        plan: &L,
        readings: &[Reading; M],
    ) -> RunOutput<N, M> {
        let last = plan.len().saturating_sub(1);
        let period = plan.period();
        let dt_plan = self.cycle.last_t.map_or(0.0, |l| if t.is_finite() && t > l { t - l } else { 0.0 });
        // Time scaling: the plan advances with the clock (a late cycle does not slow it), times the rate.
        if self.started && period > 0.0 {
            match self.phase {
                Phase::Follow => {}
                Phase::Stop => {
                    self.rate = (self.rate - self.stop_rate * dt_plan).max(0.0);
                    if self.rate == 0.0 {
                        self.phase = Phase::Hold;
                    }
                }
                Phase::Hold => self.rate = 0.0,
            }
            self.frac += self.rate * dt_plan / period;
            // A time step is a difference of clock times and carries their rounding (k T - (k-1) T is
            // not exactly T): within this of a whole sample counts as reaching it, so that a loop on a
            // drift-free schedule takes exactly one cycle per sample.
            let reach = crate::tol(1e-9, 1e-5);
            if self.frac + reach >= 1.0 {
                let whole = (self.frac + reach) as usize;
                self.k = self.k.saturating_add(whole);
                self.frac = (self.frac - whole as Real).max(0.0);
            }
            if self.k >= last {
                self.k = last;
                self.frac = 0.0;
            }
        }
        self.started = true;
        let s = plan.between(self.k, self.frac);
        let set = SetPoint {
            pose: s.pose,
            velocity: s.velocity * self.rate,
            acceleration: s.acceleration * (self.rate * self.rate),
            wrench: SVector::zeros(),
        };
        let out = self.cycle.step(robot, t, &set, readings);

        let mut stop_began = None;
        let mut done = None;
        let request = if self.interrupt && self.stopping.is_none() {
            Some(None)
        } else {
            out.stop.filter(|_| self.stopping.is_none()).map(Some)
        };
        if let Some(reason) = request {
            self.stopping = Some(reason);
            stop_began = Some(reason);
            if self.phase == Phase::Follow {
                let v = crate::math::sqrt(
                    (0..N).filter(|&i| P::AXES[i] < 3).map(|i| s.velocity[i] * s.velocity[i]).sum::<Real>(),
                );
                let t_stop = (v / self.config.stop_decel).max(self.config.min_stop);
                self.stop_rate = 1.0 / t_stop;
                self.phase = Phase::Stop;
            }
        }
        let phase = self.phase;
        match (phase, self.stopping) {
            (Phase::Follow, _) if self.k >= last => done = Some(Outcome::Completed),
            (Phase::Hold, Some(None)) if self.config.hold_after_interrupt => {
                // Held after an interrupt: a safety trigger still ends the run.
                if let Some(r) = out.stop {
                    done = Some(Outcome::SafetyStop(r));
                }
            }
            (Phase::Hold, Some(None)) => done = Some(Outcome::Interrupted),
            (Phase::Hold, Some(Some(r))) => done = Some(Outcome::SafetyStop(r)),
            _ => {}
        }
        RunOutput { cycle: out, set, progress: self.k as Real + self.frac, phase, stop_began, done }
    }
}
