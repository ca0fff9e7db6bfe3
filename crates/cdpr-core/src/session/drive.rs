//! The loop that drives a session on a shell with a clock: the in-process plant and the host's servo
//! bus both run it; the firmware steps the session from its own tick instead.
//!
//! Each cycle, in this order: wait for the cycle's deadline (`t0 + k T`, drift-free, never
//! `last + T`), take the shell's requests, step the session on the readings of the last transaction,
//! then one transaction writes the goals and reads the servos back, then the shell observes the cycle
//! (log, progress, live view). The cycle's time is its deadline: the plan advances one period per
//! cycle, and a late cycle catches up instead of stretching the plan.

use crate::Real;

use super::{Interrupt, Outcome, Plan, Session, SessionOutput};
use crate::cycle::Reading;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// A failed transaction: the servo that did not answer, and whether the port itself is gone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Failure {
    /// Cable index (0-based) of the first servo that did not answer.
    pub cable: usize,
    /// The port is closed or lost: no later transaction can succeed.
    pub gone: bool,
}

/// What the loop tells the shell after each cycle.
#[derive(Debug, Clone, Copy)]
pub struct Observed<'a, const N: usize, const M: usize> {
    /// Cycle number from the loop's start.
    pub k: u64,
    /// The cycle's deadline, s on the shell's clock.
    pub deadline: Real,
    /// When it started, s on the shell's clock (its lateness is `start - deadline`).
    pub start: Real,
    /// The session's output.
    pub out: &'a SessionOutput<N, M>,
    /// The readings the transaction brought back (the last ones if it failed).
    pub readings: &'a [Reading; M],
    /// The transaction failed (the session stepped on the last readings).
    pub failed: Option<Failure>,
    /// Measured time of the session's step, s (0 where the shell has no stopwatch).
    pub compute: Real,
    /// Measured time of the transaction, s.
    pub transaction: Real,
}

/// Where the session's servos are: a clock, one transaction per cycle, and the world around.
pub trait Shell<const N: usize, const M: usize> {
    /// Waits until `t` (s on this clock) and returns the time now (a simulated clock jumps there).
    fn wait_until(&mut self, t: Real) -> Real;
    /// One transaction: sends the goals and goal speeds (if any), returns every servo's reading.
    fn transact(&mut self, goals: Option<(&[i32; M], &[i32; M])>) -> Result<[Reading; M], Failure>;
    /// Arms the servos: holds them at `hold` (their present positions, [`super::arm`]), then torque on.
    fn arm(&mut self, hold: &[i32; M]) -> Result<(), Failure>;
    /// A stop asked for from outside since the last cycle (a signal, a host message).
    fn request(&mut self) -> Option<Interrupt> {
        None
    }
    /// A stopwatch for the timings of [`Observed`], s (wall time; any origin).
    fn stopwatch(&self) -> Real {
        0.0
    }
    /// After each cycle's transaction.
    fn observe(&mut self, cycle: &Observed<'_, N, M>) {
        let _ = cycle;
    }
}

/// How a [`Driver::run`] returned.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Ended {
    /// The session is over.
    Outcome(Outcome),
    /// The procedure (one that holds at its end) reached its end: begin the next one and run again.
    ProcedureDone,
    /// The cycle cap passed first (a plan whose stop never ends: a bug, not a physical state).
    Cap,
}

/// The loop's clock and memory across the procedures of one session.
#[derive(Debug, Clone)]
pub struct Driver<const M: usize> {
    t0: Real,
    period: Real,
    k: u64,
    readings: [Reading; M],
}

impl<const M: usize> Driver<M> {
    /// A loop at `period` s from time `t0` (s on the shell's clock), whose servos were last read as
    /// `readings` (armed: each reports holding its present position).
    pub fn new(t0: Real, period: Real, readings: [Reading; M]) -> Self {
        Driver { t0, period, k: 0, readings }
    }

    /// The last readings.
    pub fn readings(&self) -> &[Reading; M] {
        &self.readings
    }

    /// Cycles run.
    pub fn cycles(&self) -> u64 {
        self.k
    }

    /// Runs `session` on `plan` (its procedure's) until it ends, or the procedure is done, or after
    /// `max_cycles` more cycles.
    pub fn run<P: MotionPattern<N>, L: Plan<N> + ?Sized, S: Shell<N, M> + ?Sized, const N: usize>(
        &mut self,
        session: &mut Session<N, M>,
        robot: &Robot<P, N, M>,
        plan: &L,
        shell: &mut S,
        max_cycles: u64,
    ) -> Ended {
        let hold_at_end = session.procedure().end == super::End::Hold;
        for _ in 0..max_cycles {
            let deadline = self.t0 + self.k as Real * self.period;
            let start = shell.wait_until(deadline);
            if let Some(i) = shell.request() {
                session.interrupt(i);
            }
            let c0 = shell.stopwatch();
            let out = session.step(robot, deadline, plan, &self.readings);
            let compute = shell.stopwatch() - c0;
            let b0 = shell.stopwatch();
            // Released: the shell takes the torque off; nothing more is sent.
            let released = matches!(out.done, Some(Outcome::Interrupted(Interrupt::Release)));
            let (result, transaction) = if released {
                (Ok(self.readings), 0.0)
            } else {
                let r = shell.transact(out.cycle.goals.as_ref().map(|g| (g, &out.cycle.speeds)));
                (r, shell.stopwatch() - b0)
            };
            let mut done = out.done;
            let failed = match result {
                Ok(r) => {
                    self.readings = r;
                    session.transaction_ok();
                    None
                }
                Err(f) => {
                    done = session.transaction_failed(f.cable, f.gone).or(done);
                    Some(f)
                }
            };
            let out = SessionOutput { done, ..out };
            shell.observe(&Observed {
                k: self.k,
                deadline,
                start,
                out: &out,
                readings: &self.readings,
                failed,
                compute,
                transaction,
            });
            self.k += 1;
            if let Some(o) = done {
                return Ended::Outcome(o);
            }
            if hold_at_end && out.procedure_done {
                return Ended::ProcedureDone;
            }
        }
        Ended::Cap
    }
}
