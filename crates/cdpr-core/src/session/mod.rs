//! One session drives every procedure through the one control cycle: sans-IO, `no_std`, time as an
//! argument.
//!
//! A [`Session`] owns the [`Cycle`] from the first reading to the outcome. Its shell (the in-process
//! plant, the host's servo bus, the firmware's tick) only moves readings in and goals out:
//! 1. [`locate`]: where forward kinematics of the first readings puts the platform;
//! 2. [`arm`]: the goals that hold the servos where they are before torque goes on;
//! 3. [`Session::begin`] a [`Procedure`] (follow a plan, hold and sample, sweep, ramp the pretension),
//!    then [`Session::step`] once per cycle with the procedure's [`Plan`]: the plan advances with the
//!    clock, the cycle runs at its set-point, and supervision runs in every phase of every procedure;
//! 4. a stop (a safety trigger, a request, a lost link, a plan that ran dry) decelerates along the
//!    plan to rest and holds there, supervised; the [`Outcome`] says how the session ended.
//!
//! Scripts of several procedures (the calibrations) begin the next one when the last reports
//! [`SessionOutput::procedure_done`]; the cycle, its filters and its supervisor carry over, so a
//! procedure's start is never a fresh robot.
mod drive;
#[cfg(feature = "std")]
pub mod load;
#[cfg(feature = "std")]
mod plan;
mod procedure;
#[cfg(feature = "std")]
pub mod station;
#[cfg(test)]
mod tests;

use crate::Real;
use core::fmt;

pub use crate::fk::{LocateError, locate};
pub use drive::{Driver, Ended, Failure, Observed, Shell};
#[cfg(feature = "std")]
pub use plan::{SampledPlan, Segment};
pub use procedure::{Dither, End, Plan, PlanSample, Pretension, Procedure, Still, TimedPlan};

use crate::control::ConfigError;
use crate::cycle::{Cycle, Output, Reading, SetPoint, StopReason};
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// Failed servo transactions in a row that end a session (each already retried within its cycle).
/// Until then the cycle steps on the last readings: one late transaction (a servo busy writing its
/// EEPROM, a loaded emulator) costs a cycle, not the run. Host and firmware apply the same number.
pub const FAILED_TRANSACTIONS: u8 = 3;

/// A plan this close to running dry (samples past the present one) stops the session: an underrun.
pub const UNDERRUN_SAMPLES: Real = 2.0;

/// Where the session is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Phase {
    /// Following the procedure's plan at full speed (or holding its end, once done).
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

/// A request from outside the cycle to stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interrupt {
    /// Ctrl-C or the host's Stop: decelerate, then hold if the configuration says so, else end.
    Request,
    /// SIGTERM: decelerate, then end (never hold: nobody is there to release it).
    Terminate,
    /// A second Ctrl-C: end at once; the shell releases the torque.
    Release,
}

impl Interrupt {
    /// Name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Interrupt::Request => "request",
            Interrupt::Terminate => "terminate",
            Interrupt::Release => "release",
        }
    }
}

/// Why a stop began.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopCause {
    /// Supervision or the controller asked to stop.
    Safety(StopReason),
    /// A request from outside.
    Interrupt(Interrupt),
    /// The host link went silent (the firmware's watchdog).
    LinkLost,
    /// The plan ran dry: sample `needed` had not arrived.
    Underrun {
        /// The first sample the session would have needed.
        needed: usize,
    },
}

impl fmt::Display for StopCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopCause::Safety(r) => write!(f, "{r}"),
            StopCause::Interrupt(Interrupt::Request) => write!(f, "stop requested"),
            StopCause::Interrupt(Interrupt::Terminate) => write!(f, "terminated"),
            StopCause::Interrupt(Interrupt::Release) => write!(f, "torque released"),
            StopCause::LinkLost => write!(f, "the host link went silent"),
            StopCause::Underrun { needed } => write!(f, "the plan ran dry: sample {needed} had not arrived"),
        }
    }
}

/// How a session ended: one enum for every shell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The plan ran to its end.
    Completed,
    /// Stopped on request: decelerated and ended, or (`Release`) ended at once.
    Interrupted(Interrupt),
    /// Stopped under control after a safety trigger (also one that came during another stop).
    SafetyStop(StopReason),
    /// The servo bus failed: the servo of this cable answered no transaction
    /// ([`FAILED_TRANSACTIONS`] in a row), or the port is gone. Nothing can be commanded.
    BusLost {
        /// Cable index (0-based) of the servo that did not answer.
        cable: usize,
    },
    /// The host link went silent; the firmware stopped under control by itself.
    LinkLost,
    /// The streamed plan ran dry; the session stopped under control on the samples it had.
    PlanUnderrun {
        /// The first sample it needed and did not have.
        needed: usize,
    },
}

impl Outcome {
    /// Name for summaries and logs (`completed`, `interrupted`, `safety_stop`, `bus_lost`,
    /// `link_lost`, `underrun`).
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Interrupted(_) => "interrupted",
            Outcome::SafetyStop(_) => "safety_stop",
            Outcome::BusLost { .. } => "bus_lost",
            Outcome::LinkLost => "link_lost",
            Outcome::PlanUnderrun { .. } => "underrun",
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::Completed => write!(f, "completed"),
            Outcome::Interrupted(Interrupt::Request) => write!(f, "interrupted"),
            Outcome::Interrupted(Interrupt::Terminate) => write!(f, "interrupted (SIGTERM)"),
            Outcome::Interrupted(Interrupt::Release) => write!(f, "interrupted (torque released)"),
            Outcome::SafetyStop(r) => write!(f, "safety stop: {r}"),
            Outcome::BusLost { cable } => write!(f, "bus lost: the servo of cable {} does not answer", cable + 1),
            Outcome::LinkLost => write!(f, "link lost: the host went silent"),
            Outcome::PlanUnderrun { needed } => write!(f, "plan underrun: sample {needed} had not arrived"),
        }
    }
}

/// The most a cycle advances its plan, in nominal periods: a loop that overruns its tick a little keeps
/// to the plan's schedule; a tick late by more delays the plan by the rest (a shell on a drift-free
/// schedule, the host's, never comes near it).
pub const MAX_ADVANCE: Real = 1.5;

/// Settings of the session around the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SessionConfig {
    /// Deceleration of a controlled stop along the path, m/s^2.
    pub stop_decel: Real,
    /// Shortest stop, s (a stop from rest still takes this long).
    pub min_stop: Real,
    /// After a requested stop, hold (supervised) until the shell ends the session; otherwise end after
    /// the stop.
    pub hold_after_interrupt: bool,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig { stop_decel: 0.5, min_stop: 0.05, hold_after_interrupt: false }
    }
}

impl SessionConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, value, ok) in
            [("stop_decel", self.stop_decel, self.stop_decel > 0.0), ("min_stop", self.min_stop, self.min_stop > 0.0)]
        {
            if !value.is_finite() || !ok {
                return Err(ConfigError::Field { name, value });
            }
        }
        Ok(())
    }
}

/// The session's output for one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionOutput<const N: usize, const M: usize> {
    /// The cycle's output (goals to send, estimates, flags).
    pub cycle: Output<N, M>,
    /// The set-point this cycle used (time-scaled).
    pub set: SetPoint<N>,
    /// Fractional plan index of the set-point.
    pub progress: Real,
    /// The phase of this cycle.
    pub phase: Phase,
    /// A stop began this cycle, for this cause.
    pub stop_began: Option<StopCause>,
    /// The cycle lies in the procedure's sampling window (and no stop is under way).
    pub sampling: bool,
    /// The procedure's plan has reached its end (a procedure that holds there: begin the next one).
    pub procedure_done: bool,
    /// The session is over: send this cycle's goals, then end.
    pub done: Option<Outcome>,
}

/// The goals that hold every servo where `readings` put it, before torque goes on; afterwards each
/// servo reports holding them (`readings` are updated so).
pub fn arm<const M: usize>(readings: &mut [Reading; M]) -> [i32; M] {
    for r in readings.iter_mut() {
        r.goal = r.position;
    }
    readings.map(|r| r.position)
}

/// A session: the cycle, the procedure it runs, where on its plan it is, and how it is stopping.
#[derive(Debug, Clone)]
pub struct Session<const N: usize, const M: usize> {
    cycle: Cycle<N, M>,
    config: SessionConfig,
    procedure: Procedure<N>,
    /// Where on the plan: sample `k` plus a fraction. Kept apart so that a long plan advances as
    /// finely at its end as at its start (a single f32 index near 10 000 moves in steps of 1e-3).
    k: usize,
    frac: Real,
    rate: Real,
    stop_rate: Real,
    phase: Phase,
    started: bool,
    stopping: Option<StopCause>,
    /// The first safety trigger, whenever it came: it decides the outcome.
    trigger: Option<StopReason>,
    pending: Option<StopCause>,
    failed: u8,
    outcome: Option<Outcome>,
}

impl<const N: usize, const M: usize> Session<N, M> {
    /// A session around `cycle` (built on the robot file, its sensor and the located pose), ready
    /// for its first procedure ([`Procedure::follow`] until another is begun).
    pub fn new(cycle: Cycle<N, M>, config: SessionConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Session {
            cycle,
            config,
            procedure: Procedure::follow(),
            k: 0,
            frac: 0.0,
            rate: 1.0,
            stop_rate: 0.0,
            phase: Phase::Follow,
            started: false,
            stopping: None,
            trigger: None,
            pending: None,
            failed: 0,
            outcome: None,
        })
    }

    /// The cycle.
    pub fn cycle(&self) -> &Cycle<N, M> {
        &self.cycle
    }

    /// The configuration.
    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The outcome, once the session is over.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// The procedure under way.
    pub fn procedure(&self) -> &Procedure<N> {
        &self.procedure
    }

    /// Begins `procedure` at the start of its plan (the next step's plan), if no stop is under way;
    /// otherwise the stop goes on and this returns `false`.
    pub fn begin(&mut self, procedure: Procedure<N>) -> bool {
        if self.stopping.is_some() || self.outcome.is_some() {
            return false;
        }
        self.procedure = procedure;
        self.k = 0;
        self.frac = 0.0;
        self.rate = 1.0;
        self.started = false;
        self.cycle.freeze(false);
        true
    }

    /// Asks to stop; taken at the next step. [`Interrupt::Release`] ends the session at once (the
    /// shell releases the torque).
    pub fn interrupt(&mut self, how: Interrupt) {
        if how == Interrupt::Release {
            self.outcome.get_or_insert(Outcome::Interrupted(Interrupt::Release));
            return;
        }
        self.pending.get_or_insert(StopCause::Interrupt(how));
        // A SIGTERM during a stop that would hold ends it after all.
        if how == Interrupt::Terminate && matches!(self.stopping, Some(StopCause::Interrupt(Interrupt::Request))) {
            self.stopping = Some(StopCause::Interrupt(Interrupt::Terminate));
        }
    }

    /// The host link went silent: stop under control (the firmware's watchdog).
    pub fn link_lost(&mut self) {
        self.pending.get_or_insert(StopCause::LinkLost);
    }

    /// A transaction failed: the servo of `cable` did not answer (after the bus's own retry). Returns
    /// the outcome if that ends the session ([`FAILED_TRANSACTIONS`] in a row, or `gone`: the port
    /// itself is lost); otherwise the shell steps the next cycle on the last readings.
    pub fn transaction_failed(&mut self, cable: usize, gone: bool) -> Option<Outcome> {
        self.failed = self.failed.saturating_add(1);
        if gone || self.failed >= FAILED_TRANSACTIONS {
            self.outcome.get_or_insert(Outcome::BusLost { cable });
        }
        self.outcome
    }

    /// A transaction succeeded.
    pub fn transaction_ok(&mut self) {
        self.failed = 0;
    }

    /// One cycle at time `t` (s, never decreasing): the set-point from `plan` (the procedure's),
    /// the cycle, the phase logic.
    pub fn step<P: MotionPattern<N>, L: Plan<N> + ?Sized>(
        &mut self,
        robot: &Robot<P, N, M>,
        t: Real,
        plan: &L,
        readings: &[Reading; M],
    ) -> SessionOutput<N, M> {
        let last = plan.len().saturating_sub(1);
        let available = plan.available().min(plan.len());
        let period = plan.period();
        let dt_plan = self.cycle.last_time().map_or(0.0, |l| if t.is_finite() && t > l { t - l } else { 0.0 });
        // A late cycle (ticks skipped) advances the plan by at most MAX_ADVANCE nominal periods: the plan
        // runs late instead of the servos catching up at a multiple of the planned speed, whose
        // acceleration torque their load readings would carry into the tension estimate.
        let dt_plan = dt_plan.min(MAX_ADVANCE * self.cycle.config().period);
        // Time scaling: the plan advances with the clock (a cycle that is late by less than that does
        // not slow it), times the rate.
        if self.started && period > 0.0 && self.outcome.is_none() {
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
            // Never past what has arrived: with nothing newer, the set-point waits at the newest sample.
            if available > 0 && self.k + 1 >= available && available <= last {
                self.k = available - 1;
                self.frac = 0.0;
            }
        }
        self.started = true;
        let s = plan.between(self.k, self.frac);
        let u = if last > 0 { (self.k as Real + self.frac) / last as Real } else { 1.0 };
        let elapsed = (self.k as Real + self.frac) * period;
        let set = SetPoint {
            pose: s.pose,
            velocity: s.velocity * self.rate,
            acceleration: s.acceleration * (self.rate * self.rate),
            wrench: self.procedure.wrench,
            tension: self.procedure.pretension.level(u),
        };
        if let Some(from) = self.procedure.freeze_from {
            if elapsed >= from && self.phase == Phase::Follow {
                self.cycle.freeze(true);
            }
        }
        let out = self.cycle.step(robot, t, &set, readings);

        // Every safety trigger is recorded, during a stop of any cause too: the first decides the outcome.
        if let (Some(r), None) = (out.stop, self.trigger) {
            self.trigger = Some(r);
        }
        // The plan running dry: stop on the samples that have arrived.
        if self.stopping.is_none() && self.phase == Phase::Follow && available <= last {
            let ahead = available as Real - 1.0 - (self.k as Real + self.frac);
            if ahead < UNDERRUN_SAMPLES {
                self.pending.get_or_insert(StopCause::Underrun { needed: available });
            }
        }
        let mut stop_began = None;
        let cause = match (self.trigger, self.pending.take()) {
            (Some(r), _) if !matches!(self.stopping, Some(StopCause::Safety(_))) && self.stopping.is_none() => {
                Some(StopCause::Safety(r))
            }
            (_, Some(c)) if self.stopping.is_none() => Some(c),
            _ => None,
        };
        if let Some(cause) = cause {
            self.stopping = Some(cause);
            stop_began = Some(cause);
            if self.phase == Phase::Follow {
                let v = crate::math::sqrt(
                    (0..N).filter(|&i| P::AXES[i] < 3).map(|i| s.velocity[i] * s.velocity[i]).sum::<Real>(),
                ) * self.rate;
                let mut t_stop = (v / self.config.stop_decel).max(self.config.min_stop);
                // Within the samples that have arrived: the distance of a linear slow-down is half
                // the stop's time at the plan's pace.
                if available <= last && period > 0.0 {
                    let ahead = ((available as Real - 1.0 - (self.k as Real + self.frac)) * period).max(0.0);
                    t_stop = t_stop.min(2.0 * ahead / self.rate.max(1e-6)).max(period);
                }
                self.stop_rate = self.rate / t_stop;
                self.phase = Phase::Stop;
            }
        }
        let phase = self.phase;
        let at_end = self.k >= last;
        if self.outcome.is_none() {
            self.outcome = match (phase, self.stopping) {
                (Phase::Follow, None) if at_end && self.procedure.end == End::Complete => Some(Outcome::Completed),
                (Phase::Hold, Some(cause)) => match (self.trigger, cause) {
                    // A trigger decides, whatever the stop was for.
                    (Some(r), _) => Some(Outcome::SafetyStop(r)),
                    (None, StopCause::Interrupt(Interrupt::Request)) if self.config.hold_after_interrupt => None,
                    (None, StopCause::Interrupt(i)) => Some(Outcome::Interrupted(i)),
                    (None, StopCause::Safety(r)) => Some(Outcome::SafetyStop(r)),
                    (None, StopCause::LinkLost) => Some(Outcome::LinkLost),
                    (None, StopCause::Underrun { needed }) => Some(Outcome::PlanUnderrun { needed }),
                },
                _ => None,
            };
        }
        let sampling = self.stopping.is_none()
            && phase == Phase::Follow
            && self.procedure.sample.is_some_and(|(a, b)| elapsed >= a && elapsed < b);
        SessionOutput {
            cycle: out,
            set,
            progress: self.k as Real + self.frac,
            phase,
            stop_began,
            sampling,
            procedure_done: at_end && phase == Phase::Follow,
            done: self.outcome,
        }
    }
}
