//! Calibration stations (std): the platform moved, held and swept under tension control through one
//! session on any shell, with what the servos report averaged over each hold. Every move, hold, sweep
//! and tension ramp is a procedure of the session, so supervision (slack, over-tension, alarms, a
//! lost estimate) runs through all of them and a stop decelerates and holds as in any run.

use crate::Real;

use nalgebra::SVector;

use super::drive::{Driver, Ended, Failure, Observed, Shell};
use super::{Dither, Interrupt, Outcome, Pretension, Procedure, Session, Still, TimedPlan};
use crate::cycle::Reading;
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::trajectory::{MotionLimits, ProfileKind, TrajectoryError, pose_move};

/// What a hold measured, averaged over its sampling window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Averages<const M: usize> {
    /// Encoder steps.
    pub steps: [Real; M],
    /// Load readings, counts.
    pub loads: [Real; M],
    /// Speed readings, steps/s.
    pub speeds: [Real; M],
    /// Estimated tensions, N.
    pub tensions: SVector<Real, M>,
    /// The largest |speed| reading, steps/s (stillness check).
    pub speed_max: i32,
    /// The smallest estimated tension, N (tautness check).
    pub tension_min: Real,
    /// Cycles averaged.
    pub cycles: usize,
}

/// Sums over the cycles of a sampling window.
#[derive(Clone, Copy, Debug)]
struct Accumulator<const M: usize> {
    steps: [Real; M],
    loads: [Real; M],
    speeds: [Real; M],
    tensions: SVector<Real, M>,
    speed_max: i32,
    tension_min: Real,
    n: usize,
}

impl<const M: usize> Accumulator<M> {
    fn new() -> Self {
        Accumulator {
            steps: [0.0; M],
            loads: [0.0; M],
            speeds: [0.0; M],
            tensions: SVector::zeros(),
            speed_max: 0,
            tension_min: Real::INFINITY,
            n: 0,
        }
    }

    fn add(&mut self, r: &[Reading; M], tensions: &SVector<Real, M>) {
        for (i, f) in r.iter().enumerate() {
            self.steps[i] += f.position as Real;
            self.loads[i] += f.load as Real;
            self.speeds[i] += f.speed as Real;
            self.speed_max = self.speed_max.max(f.speed.saturating_abs());
        }
        self.tensions += tensions;
        self.tension_min = self.tension_min.min(tensions.min());
        self.n += 1;
    }

    fn averages(&self) -> Averages<M> {
        let m = self.n.max(1) as Real;
        Averages {
            steps: self.steps.map(|s| s / m),
            loads: self.loads.map(|l| l / m),
            speeds: self.speeds.map(|v| v / m),
            tensions: self.tensions / m,
            speed_max: self.speed_max,
            tension_min: self.tension_min,
            cycles: self.n,
        }
    }
}

/// A shell that also applies a known load (a calibration weight) to the platform.
pub trait LoadShell<const N: usize, const M: usize>: Shell<N, M> {
    /// Hangs (or, for zero, removes) the known external wrench `w`: true if the shell did it at once
    /// (a simulated plant); false if a person must, in which case the station holds, supervised, until
    /// [`LoadShell::load_placed`] says it is done.
    fn place_load(&mut self, w: &SVector<Real, N>) -> bool;
    /// Polled while the station waits for a person (true: done, e.g. Enter was pressed).
    fn load_placed(&mut self) -> bool {
        true
    }
}

/// Why a station could not do what it was asked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StationError {
    /// The session ended (a safety stop, a request, a lost bus) after a controlled stop.
    Ended(Outcome),
    /// A move could not be planned.
    Plan(TrajectoryError),
}

impl core::fmt::Display for StationError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StationError::Ended(o) => write!(f, "{o}"),
            StationError::Plan(e) => write!(f, "cannot plan the move: {e}"),
        }
    }
}

impl std::error::Error for StationError {}

/// Control period of the calibrations' stations, s.
pub const PERIOD: Real = 0.005;

/// The cycle of a calibration station for the controller `kind`: calibration moves to where the
/// model thinks the targets are, and until it is calibrated the estimate may be some millimetres off,
/// so the tracking limit is wider (30 mm); before the load calibration the estimate swings by newtons
/// while the drums start and stop (friction, rotor inertia), so a longer grace (0.3 s) keeps those
/// from reading as slack.
pub fn cycle_config(kind: crate::control::ControlKind) -> crate::cycle::CycleConfig {
    let mut config = crate::cycle::CycleConfig::new(kind, PERIOD);
    config.supervision.tracking_limit = 0.03;
    config.supervision.grace = 0.3;
    config
}

/// How fast a station moves between poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveLimits {
    /// Path limits of the moves (m/s, m/s^2, m/s^3).
    pub path: MotionLimits,
    /// Each cable's speed limit, m/s.
    pub cable_speed: Real,
    /// Time of a tension ramp ([`Station::set_level`]), s.
    pub level_ramp: Real,
}

impl MoveLimits {
    /// The calibrations' moves: slow, because before the load calibration the load reading's
    /// back-EMF share is only as good as the nominal no-load speed (+-5 % of it is 1 N of estimate at
    /// 8 mm/s, where the calibration tension is 2-5 N), and the supervisor judges slack by the estimate.
    pub const CALIBRATION: MoveLimits = MoveLimits {
        path: MotionLimits { speed: 0.008, acceleration: 0.05, jerk: 0.5 },
        cable_speed: 0.05,
        level_ramp: 2.0,
    };
}

/// The shell seen through a station: it forwards everything and sums the sampled cycles.
struct Sampling<'s, S: ?Sized, const M: usize> {
    shell: &'s mut S,
    acc: Accumulator<M>,
}

impl<S: Shell<N, M> + ?Sized, const N: usize, const M: usize> Shell<N, M> for Sampling<'_, S, M> {
    fn wait_until(&mut self, t: Real) -> Real {
        self.shell.wait_until(t)
    }
    fn transact(&mut self, goals: Option<(&[i32; M], &[i32; M])>) -> Result<[Reading; M], Failure> {
        self.shell.transact(goals)
    }
    fn arm(&mut self, hold: &[i32; M]) -> Result<(), Failure> {
        self.shell.arm(hold)
    }
    fn request(&mut self) -> Option<Interrupt> {
        self.shell.request()
    }
    fn stopwatch(&self) -> Real {
        self.shell.stopwatch()
    }
    fn observe(&mut self, c: &Observed<'_, N, M>) {
        if c.out.sampling && c.failed.is_none() {
            self.acc.add(c.readings, &c.out.cycle.tensions_est);
        }
        self.shell.observe(c);
    }
}

/// A session that holds the platform at stations: moves between poses, holds and sweeps.
pub struct Station<'a, P: MotionPattern<N>, S: ?Sized, const N: usize, const M: usize> {
    robot: &'a Robot<P, N, M>,
    shell: &'a mut S,
    session: Session<N, M>,
    driver: Driver<M>,
    period: Real,
    limits: MoveLimits,
    level: Pretension,
    /// Where the last set-point put the platform (the model's pose).
    pub pose: SVector<Real, N>,
}

impl<'a, P: MotionPattern<N>, S: Shell<N, M> + ?Sized, const N: usize, const M: usize> Station<'a, P, S, N, M> {
    /// A station around `session` (its cycle located at `start`) on `shell`, whose servos were armed
    /// with `readings` at time `t0` (s on the shell's clock), at `period` s.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        robot: &'a Robot<P, N, M>,
        shell: &'a mut S,
        session: Session<N, M>,
        readings: [Reading; M],
        start: SVector<Real, N>,
        t0: Real,
        period: Real,
        limits: MoveLimits,
    ) -> Self {
        Station {
            robot,
            shell,
            session,
            driver: Driver::new(t0, period, readings),
            period,
            limits,
            level: Pretension::FULL,
            pose: start,
        }
    }

    /// The shell.
    pub fn shell(&mut self) -> &mut S {
        self.shell
    }

    /// The session.
    pub fn session(&self) -> &Session<N, M> {
        &self.session
    }

    /// The tension level the station holds at now.
    pub fn level(&self) -> Pretension {
        self.level
    }

    /// Runs `procedure` on `plan` to its end; the sampled cycles' averages.
    fn run<L: super::Plan<N>>(&mut self, procedure: Procedure<N>, plan: &L) -> Result<Averages<M>, StationError> {
        let procedure = Procedure { end: super::End::Hold, ..procedure };
        if !self.session.begin(procedure) {
            return Err(StationError::Ended(self.finish_stop()));
        }
        let mut sampling = Sampling { shell: &mut *self.shell, acc: Accumulator::new() };
        // A plan's own length plus 10 s: any stop and hold ends within it.
        let cap = plan.len() as u64 + (10.0 / self.period) as u64;
        match self.driver.run(&mut self.session, self.robot, plan, &mut sampling, cap) {
            Ended::ProcedureDone => Ok(sampling.acc.averages()),
            Ended::Outcome(o) => Err(StationError::Ended(o)),
            Ended::Cap => Err(StationError::Ended(self.finish_stop())),
        }
    }

    /// A stop under way (or a procedure refused): hold until the session ends, and its outcome.
    fn finish_stop(&mut self) -> Outcome {
        let plan = Still::new(self.pose, 10.0, self.period);
        match self.driver.run(&mut self.session, self.robot, &plan, &mut *self.shell, plan.len as u64) {
            Ended::Outcome(o) => o,
            // A stop that never ends is not one a robot makes; report what the supervisor said last.
            _ => self.session.outcome().unwrap_or(Outcome::Interrupted(Interrupt::Request)),
        }
    }

    /// Ramps the planned tension to `scale` of the robot's (lower limits at least `floor` N) over the
    /// station's level ramp, holding the pose: a step would pay cable out or wind it in at once, and
    /// the drums' jerk reads as tension. The supervisor keeps the cables' real limits throughout.
    pub fn set_level(&mut self, scale: Real, floor: Real) -> Result<(), StationError> {
        let ramp = Pretension { from: self.level.to, to: scale, floor: if scale < 1.0 { floor } else { 0.0 } };
        let plan = Still::new(self.pose, self.limits.level_ramp, self.period);
        self.run(Procedure::step().with_pretension(ramp), &plan)?;
        self.level = Pretension::at(scale, ramp.floor);
        Ok(())
    }

    /// Moves in pose space to `to` (a straight line, S-curve timed under the move limits), with the
    /// known wrench `wrench` planned, then holds there for `settle` s. Never by jumping the winches:
    /// redundant cables would fight.
    pub fn move_to(
        &mut self,
        to: SVector<Real, N>,
        wrench: SVector<Real, N>,
        settle: Real,
    ) -> Result<(), StationError> {
        if (to - self.pose).abs().max() > 1e-9 {
            let caps = SVector::<Real, M>::repeat(self.limits.cable_speed);
            let m = pose_move(self.robot, self.pose, to, ProfileKind::SCurve, &self.limits.path, &caps)
                .map_err(StationError::Plan)?;
            let plan = TimedPlan::new(m, self.period);
            self.run(Procedure::step().with_wrench(wrench).with_pretension(self.level), &plan)?;
            self.pose = to;
        }
        if settle > 0.0 {
            let plan = Still::new(to, settle, self.period);
            self.run(Procedure::step().with_wrench(wrench).with_pretension(self.level), &plan)?;
        }
        Ok(())
    }

    /// Holds `pose` for `seconds` and averages. Still (no dither): the force loop settles for 0.3 s
    /// (several of its time constants, 1/20 s), then the corrections are frozen and the drums stand
    /// still for 0.2 s before the sampling starts. With `dither` (radius m, turn s) the platform
    /// circles the pose instead, so that every winch moves both ways equally often (the load
    /// calibration's holds), sampled over whole turns.
    pub fn hold(
        &mut self,
        pose: SVector<Real, N>,
        wrench: SVector<Real, N>,
        seconds: Real,
        dither: Option<(Real, Real)>,
    ) -> Result<Averages<M>, StationError> {
        let procedure = Procedure::step().with_wrench(wrench).with_pretension(self.level);
        let avg = match dither {
            None => {
                let (settle, freeze) = (0.3, 0.2);
                let plan = Still::new(pose, settle + freeze + seconds, self.period);
                let p =
                    procedure.frozen_from(settle).sampling(settle + freeze, settle + freeze + seconds + self.period);
                self.run(p, &plan)?
            }
            Some((radius, turn)) => {
                let plan = Dither::new(pose, radius, turn, seconds, self.period);
                self.run(procedure.sampling(0.0, seconds), &plan)?
            }
        };
        self.pose = pose;
        Ok(avg)
    }

    /// Moves to `from`, then sweeps to `to` at the steady speed `speed` (m/s; trapezoid ramps of 0.3 s
    /// at both ends) and averages the readings over the steady middle half: a moving hold, whose
    /// loads carry the back-EMF and the friction of the motion.
    pub fn sweep(
        &mut self,
        from: SVector<Real, N>,
        to: SVector<Real, N>,
        speed: Real,
        wrench: SVector<Real, N>,
    ) -> Result<Averages<M>, StationError> {
        self.move_to(from, wrench, 0.5)?;
        let limits = MotionLimits { speed, acceleration: speed / 0.3, jerk: speed / 0.03 };
        let caps = SVector::<Real, M>::repeat(self.limits.cable_speed);
        let m = pose_move(self.robot, from, to, ProfileKind::Trapezoid, &limits, &caps).map_err(StationError::Plan)?;
        let plan = TimedPlan::new(m, self.period);
        let total = crate::trajectory::Timed::duration(&plan.timed);
        let p = Procedure::step().with_wrench(wrench).with_pretension(self.level).sampling(0.25 * total, 0.75 * total);
        let avg = self.run(p, &plan)?;
        self.pose = to;
        Ok(avg)
    }

    /// The supervised hold while a person does something (hangs a weight, jogs, reads a prompt): the
    /// station holds its pose until `done` returns true (polled every 50 ms).
    pub fn hold_until(&mut self, mut done: impl FnMut(&mut S) -> bool) -> Result<(), StationError> {
        let plan = Still::new(self.pose, 0.05, self.period);
        loop {
            if done(&mut *self.shell) {
                return Ok(());
            }
            self.run(Procedure::step().with_pretension(self.level), &plan)?;
        }
    }

    /// Ends the session where the platform is, at the robot's own tension (ramped back if lower): the
    /// outcome, `Completed` unless something stopped it.
    pub fn finish(mut self) -> Outcome {
        if self.level.to != 1.0 {
            if let Err(StationError::Ended(o)) = self.set_level(1.0, 0.0) {
                return o;
            }
        }
        let plan = Still::new(self.pose, 0.0, self.period);
        if !self.session.begin(Procedure::follow()) {
            return self.finish_stop();
        }
        match self.driver.run(&mut self.session, self.robot, &plan, &mut *self.shell, 1000) {
            Ended::Outcome(o) => o,
            _ => self.finish_stop(),
        }
    }

    /// The last readings.
    pub fn readings(&self) -> &[Reading; M] {
        self.driver.readings()
    }
}

impl<'a, P: MotionPattern<N>, S: LoadShell<N, M> + ?Sized, const N: usize, const M: usize> Station<'a, P, S, N, M> {
    /// Hangs or removes the known wrench `w`: at once on a shell that can, else supervised while a
    /// person does it.
    pub fn place_load(&mut self, w: &SVector<Real, N>) -> Result<(), StationError> {
        if self.shell.place_load(w) {
            return Ok(());
        }
        self.hold_until(|s| s.load_placed())
    }
}
