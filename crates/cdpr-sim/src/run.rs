//! The in-process shell around the one control loop: the plant stands where the bus would be.
//!
//! The loop is the session's own ([`cdpr_core::session::Driver`], the one the host's bus runs), so each
//! cycle does exactly what a run on a bus does, in the same order and at the same instants: the
//! session steps on the readings of the last transaction, then the transaction at the cycle's time
//! writes the goals and reads the servos back. What is recorded beside it (true pose,
//! true tensions) is read from the plant for judging the run, never passed to the controller.

use cdpr_core::cycle::{Flags, Reading, StopReason};
use cdpr_core::error::CoreError;
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::pattern::{MotionPattern, PlanarPose};
use cdpr_core::robot::Robot;
use cdpr_core::session::station::LoadShell;
use cdpr_core::session::{self, Driver, Ended, Failure, Observed, Outcome, Phase, Plan, Session, SessionOutput, Shell};

use crate::plant::Plant;

/// Everything recorded, one entry per control cycle, of a robot with `M` cables and `N` pose
/// coordinates (the seed's 3 by default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record<const M: usize, const N: usize = 3> {
    /// Time, s.
    pub t: Vec<f64>,
    /// Fractional plan index of the set-point.
    pub progress: Vec<f64>,
    /// Phase of each cycle.
    pub phase: Vec<Phase>,
    /// Set pose (time-scaled, before the servo-lag lead).
    pub pose_set: Vec<SVector<f64, N>>,
    /// True pose after the cycle's transaction.
    pub pose_true: Vec<SVector<f64, N>>,
    /// Pose estimate of the cycle (forward kinematics of the encoders).
    pub pose_est: Vec<SVector<f64, N>>,
    /// True tensions, N.
    pub tensions: Vec<SVector<f64, M>>,
    /// Tensions as the cycle estimated them from the servo loads, N.
    pub tensions_est: Vec<SVector<f64, M>>,
    /// Planned tensions, N.
    pub tensions_set: Vec<SVector<f64, M>>,
    /// Commanded rest lengths, m.
    pub lengths: Vec<SVector<f64, M>>,
    /// Flags of each cycle.
    pub flags: Vec<Flags>,
    /// How the run ended.
    pub outcome: Option<Outcome>,
    /// The slack threshold of the supervisor, N (the summary counts true tensions below it).
    pub slack_threshold: f64,
    /// How many leading pose coordinates are a position (x, y: 2 in the plane; x, y, z: 3 in space).
    pub positions: usize,
}

/// The numbers a run is judged by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Samples.
    pub samples: usize,
    /// Largest position error |p_true - p_set|, m.
    pub max_error: f64,
    /// RMS position error, m.
    pub rms_error: f64,
    /// Smallest true tension, N.
    pub tension_min: f64,
    /// Largest true tension, N.
    pub tension_max: f64,
    /// Largest |estimated - true| tension, N.
    pub tension_error_max: f64,
    /// RMS of estimated - true tension over all cables, N.
    pub tension_error_rms: f64,
    /// Samples with any true tension below the slack threshold.
    pub slack_samples: usize,
    /// Samples where the estimate exceeded f_max.
    pub over_tension_samples: usize,
    /// Samples where the tension distribution was infeasible.
    pub infeasible_samples: usize,
    /// Samples with a saturated correction (force or position loop).
    pub saturated_samples: usize,
}

impl<const M: usize, const N: usize> Record<M, N> {
    /// Position error of sample k (true minus set), m; z is 0 in the plane.
    pub fn error(&self, k: usize) -> Vector3<f64> {
        let d = self.pose_true[k] - self.pose_set[k];
        Vector3::from_fn(|i, _| if i < self.positions.min(N) { d[i] } else { 0.0 })
    }

    /// Summary over the samples in `range`.
    pub fn summary_of(&self, range: core::ops::Range<usize>) -> Summary {
        let range = range.start.min(self.t.len())..range.end.min(self.t.len());
        let n = range.len();
        let (mut max, mut sq) = (0.0f64, 0.0);
        let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut emax, mut esq) = (0.0f64, 0.0);
        let mut slack = 0;
        for k in range.clone() {
            let e = self.error(k).norm();
            max = max.max(e);
            sq += e * e;
            let f = &self.tensions[k];
            tmin = tmin.min(f.min());
            tmax = tmax.max(f.max());
            let de = self.tensions_est[k] - f;
            emax = emax.max(de.abs().max());
            esq += de.norm_squared() / M as f64;
            if f.min() < self.slack_threshold {
                slack += 1;
            }
        }
        let flags = &self.flags[range];
        let rms = |s: f64| if n > 0 { (s / n as f64).sqrt() } else { 0.0 };
        Summary {
            samples: n,
            max_error: max,
            rms_error: rms(sq),
            tension_min: tmin,
            tension_max: tmax,
            tension_error_max: emax,
            tension_error_rms: rms(esq),
            slack_samples: slack,
            over_tension_samples: flags.iter().filter(|f| f.over_tension != 0).count(),
            infeasible_samples: flags.iter().filter(|f| f.infeasible).count(),
            saturated_samples: flags.iter().filter(|f| f.saturated != 0 || f.pose_saturated).count(),
        }
    }

    /// Summary over every sample.
    pub fn summary(&self) -> Summary {
        self.summary_of(0..self.t.len())
    }

    /// The first recorded sample at or after plan index `k` (the last sample if none).
    pub fn at_plan_index(&self, k: f64) -> usize {
        self.progress.iter().position(|&u| u >= k - 1e-9).unwrap_or(self.t.len().saturating_sub(1))
    }

    fn push(&mut self, out: &SessionOutput<N, M>, t: f64, truth: (SVector<f64, N>, SVector<f64, M>)) {
        self.t.push(t);
        self.progress.push(out.progress);
        self.phase.push(out.phase);
        self.pose_set.push(out.set.pose);
        self.pose_true.push(truth.0);
        self.pose_est.push(out.cycle.pose_est);
        self.tensions.push(truth.1);
        self.tensions_est.push(out.cycle.tensions_est);
        self.tensions_set.push(out.cycle.tensions_set);
        self.lengths.push(out.cycle.lengths);
        self.flags.push(out.cycle.flags);
    }
}

/// The plant where the bus would be: a [`Shell`] whose clock is the plant's own and whose transaction
/// integrates the plant to the cycle's time, sets the goals and reads the servos back. Each cycle
/// calls `observe(cycle, plant)` after the transaction.
pub struct PlantShell<'a, const M: usize, P: MotionPattern<N> = PlanarPose, const N: usize = 3> {
    /// The plant.
    pub plant: &'a mut Plant<M, P, N>,
    t: f64,
    wall0: std::time::Instant,
    error: Option<CoreError>,
    record: Option<&'a mut Record<M, N>>,
    observe: &'a mut dyn FnMut(&Observed<'_, N, M>, &Plant<M, P, N>),
}

impl<'a, const M: usize, P: MotionPattern<N>, const N: usize> PlantShell<'a, M, P, N> {
    /// A shell on `plant` that records into `record` (if any) and calls `observe` after each cycle.
    pub fn new(
        plant: &'a mut Plant<M, P, N>,
        record: Option<&'a mut Record<M, N>>,
        observe: &'a mut dyn FnMut(&Observed<'_, N, M>, &Plant<M, P, N>),
    ) -> Self {
        let t = plant.time();
        PlantShell { plant, t, wall0: std::time::Instant::now(), error: None, record, observe }
    }

    /// The integration error that ended the run, if one did.
    pub fn error(&self) -> Option<CoreError> {
        self.error
    }

    /// Arms the plant's servos where they are (as a shell arms a bus: hold the present positions) and
    /// returns the readings the session starts from.
    pub fn arm_here(&mut self) -> [Reading; M] {
        let mut r = self.plant.readings();
        let hold = session::arm(&mut r);
        self.plant.set_goals(&hold);
        self.plant.readings()
    }
}

impl<const M: usize, P: MotionPattern<N>, const N: usize> LoadShell<N, M> for PlantShell<'_, M, P, N> {
    /// The simulated user hangs the weight at once (its force; a load's moment is not simulated).
    fn place_load(&mut self, w: &SVector<f64, N>) -> bool {
        self.plant.hang(w);
        true
    }
}

impl<const M: usize, P: MotionPattern<N>, const N: usize> Shell<N, M> for PlantShell<'_, M, P, N> {
    fn wait_until(&mut self, t: f64) -> f64 {
        self.t = t;
        t
    }

    fn transact(&mut self, goals: Option<(&[i32; M], &[i32; M])>) -> Result<[Reading; M], Failure> {
        if let Err(e) = self.plant.advance_to(self.t) {
            // The plant cannot go on (a pose outside its frame): a bus that is gone, for the session.
            self.error = Some(e);
            return Err(Failure { cable: 0, gone: true });
        }
        if let Some((g, v)) = goals {
            self.plant.set_goals_at(g, v);
        }
        Ok(self.plant.readings())
    }

    fn arm(&mut self, hold: &[i32; M]) -> Result<(), Failure> {
        self.plant.set_goals(hold);
        Ok(())
    }

    /// Wall time, for the step's and the plant's timings (the plant's clock is simulated).
    fn stopwatch(&self) -> f64 {
        self.wall0.elapsed().as_secs_f64()
    }

    fn observe(&mut self, c: &Observed<'_, N, M>) {
        if let Some(r) = self.record.as_deref_mut() {
            r.push(c.out, c.deadline, (self.plant.true_pose(), self.plant.tensions()));
        }
        (self.observe)(c, self.plant);
    }
}

/// Runs `plan` through `session` against `plant`, one control period per cycle on the plant's clock,
/// until the session ends (or `max_cycles`, then the outcome stays `None`).
pub fn run_plan<const M: usize, P: MotionPattern<N>, const N: usize, L: Plan<N> + ?Sized>(
    robot: &Robot<P, N, M>,
    plant: &mut Plant<M, P, N>,
    plan: &L,
    session: &mut Session<N, M>,
    max_cycles: usize,
) -> Result<Record<M, N>, CoreError> {
    run_plan_observed(robot, plant, plan, session, max_cycles, &mut |_, _| {})
}

/// [`run_plan`], calling `observe(cycle, plant)` after each cycle's transaction: a live view or a
/// real-time pacer watches the run without changing it.
pub fn run_plan_observed<const M: usize, P: MotionPattern<N>, const N: usize, L: Plan<N> + ?Sized>(
    robot: &Robot<P, N, M>,
    plant: &mut Plant<M, P, N>,
    plan: &L,
    session: &mut Session<N, M>,
    max_cycles: usize,
    observe: &mut dyn FnMut(&Observed<'_, N, M>, &Plant<M, P, N>),
) -> Result<Record<M, N>, CoreError> {
    let period = plan.period();
    if !(period > 0.0 && period.is_finite()) {
        return Err(CoreError::NotFinite { what: "plan period" });
    }
    let mut record = Record {
        slack_threshold: session.cycle().config().supervision.slack_tension,
        positions: P::AXES.iter().filter(|&&a| a < 3).count(),
        ..Record::default()
    };
    let t0 = plant.time();
    let ended = {
        let mut shell = PlantShell::new(plant, Some(&mut record), observe);
        let readings = shell.arm_here();
        let mut driver = Driver::new(t0, period, readings);
        let ended = driver.run(session, robot, plan, &mut shell, max_cycles as u64);
        if let Some(e) = shell.error() {
            return Err(e);
        }
        ended
    };
    if let Ended::Outcome(o) = ended {
        record.outcome = Some(o);
    }
    Ok(record)
}

/// [`run_plan`] with a cycle cap of the plan's length plus 10 s (a stop and hold always end sooner).
pub fn run<const M: usize, P: MotionPattern<N>, const N: usize, L: Plan<N> + ?Sized>(
    robot: &Robot<P, N, M>,
    plant: &mut Plant<M, P, N>,
    plan: &L,
    session: &mut Session<N, M>,
) -> Result<Record<M, N>, CoreError> {
    let cap = plan.len() + (10.0 / plan.period()).ceil() as usize;
    run_plan(robot, plant, plan, session, cap)
}

/// The reason a record's run stopped early, if it did.
pub fn stop_reason<const M: usize, const N: usize>(record: &Record<M, N>) -> Option<StopReason> {
    match record.outcome {
        Some(Outcome::SafetyStop(r)) => Some(r),
        _ => None,
    }
}
