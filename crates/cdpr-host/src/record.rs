//! What a run records of each cycle, built in one place for every shell ([`Recorder`]): the log and
//! the live view write it, the statistics add it up.

use cdpr_core::cycle::Flags;
use cdpr_core::nalgebra::SVector;
use cdpr_core::session::Observed;
use cdpr_core::{MotionPattern, Robot};
use cdpr_servo::Feedback;

/// One servo's feedback beyond what the cycle reads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ServoStatus {
    /// Speed, steps/s.
    pub speed: i32,
    /// Load, 0.1 % of duty.
    pub load: i32,
    /// Current, 6.5 mA counts (0 where not read).
    pub current: i32,
    /// Supply voltage, V (0 where not read).
    pub voltage: f64,
    /// Temperature, degC (0 where not read).
    pub temperature: i32,
    /// Status bits.
    pub status: u8,
}

/// Everything a run records of one control cycle. SI units; one entry per cable in the vectors.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleRecord {
    /// Cycle number from 0.
    pub cycle: u64,
    /// Loop time of the cycle's start, s.
    pub t: f64,
    /// Plan segment (`ramp`, `circle`, ...), or the session's phase (`stop`, `hold`).
    pub phase: &'static str,
    /// Commanded (rest) lengths, m.
    pub commanded: Vec<f64>,
    /// Commanded winch steps.
    pub commanded_steps: Vec<i32>,
    /// Rest lengths from the encoders, m.
    pub measured: Vec<f64>,
    /// Encoder steps.
    pub measured_steps: Vec<i32>,
    /// Planned tensions, N.
    pub tension_set: Vec<f64>,
    /// Estimated tensions (from the servo loads), N, if sensed.
    pub tension_est: Option<Vec<f64>>,
    /// True tensions of a simulated plant, N, if known.
    pub tension_true: Option<Vec<f64>>,
    /// Set pose, in the pattern's coordinates (the seed's x, y, phi).
    pub pose_set: Vec<f64>,
    /// Pose estimate of the cycle (forward kinematics of the encoders).
    pub pose_est: Vec<f64>,
    /// True pose of a simulated plant, if known.
    pub pose_true: Option<Vec<f64>>,
    /// How many of the pose's leading coordinates are positions, m (2 in the plane, 3 in space).
    pub positions: usize,
    /// The cycle's flags.
    pub flags: Flags,
    /// The cycle's tracking error: its pose estimate's distance from the set pose, m
    /// (`cdpr_core::cycle::pose_distance`, the one the supervisor judges).
    pub tracking_error: f64,
    /// Period since the previous cycle's start, s.
    pub period: f64,
    /// Lateness of the cycle's start against its deadline, s.
    pub jitter: f64,
    /// Bus transaction time, s.
    pub bus_time: f64,
    /// The session's step (controller, FK, supervision), s.
    pub compute_time: f64,
    /// Per servo: what its feedback reports.
    pub servo: Vec<ServoStatus>,
}

impl CycleRecord {
    /// The position error of the truth against the set pose, m (the translation: the paper's
    /// measure), if the truth is known.
    pub fn true_error(&self) -> Option<f64> {
        let p = self.pose_true.as_ref()?;
        Some((0..self.positions).map(|i| (p[i] - self.pose_set[i]).powi(2)).sum::<f64>().sqrt())
    }
}

/// The plant's truth at a cycle (simulated runs only): pose and tensions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth<const N: usize, const M: usize> {
    /// True pose.
    pub pose: SVector<f64, N>,
    /// True tensions, N.
    pub tensions: SVector<f64, M>,
}

/// Builds the records of one run from the session's cycles.
#[derive(Clone, Debug, Default)]
pub struct Recorder {
    t0: Option<f64>,
    prev_start: Option<f64>,
}

impl Recorder {
    /// A recorder for a new run.
    pub fn new() -> Self {
        Recorder::default()
    }

    /// The record of cycle `c` of a session on `robot`, in plan segment `phase`, with the servos'
    /// full feedback (a bus) and the plant's truth (a simulation) where the shell has them.
    pub fn record<P: MotionPattern<N>, const N: usize, const M: usize>(
        &mut self,
        robot: &Robot<P, N, M>,
        c: &Observed<'_, N, M>,
        phase: &'static str,
        feedback: Option<&[Feedback; M]>,
        truth: Option<Truth<N, M>>,
    ) -> CycleRecord {
        let t0 = *self.t0.get_or_insert(c.deadline);
        let out = &c.out.cycle;
        let period = self.prev_start.map_or(0.0, |p| c.start - p);
        self.prev_start = Some(c.start);
        let steps: Vec<i32> = c.readings.iter().map(|r| r.position).collect();
        let commanded_steps = out.goals.map_or_else(|| c.readings.iter().map(|r| r.goal).collect(), |g| g.to_vec());
        let servo = (0..M)
            .map(|i| match feedback {
                Some(f) => ServoStatus {
                    speed: f[i].speed,
                    load: f[i].load,
                    current: f[i].current,
                    voltage: f64::from(f[i].voltage) / 10.0,
                    temperature: i32::from(f[i].temperature),
                    status: f[i].status.bits(),
                },
                None => ServoStatus {
                    speed: c.readings[i].speed,
                    load: c.readings[i].load,
                    status: c.readings[i].status,
                    ..ServoStatus::default()
                },
            })
            .collect();
        CycleRecord {
            cycle: c.k,
            t: c.start - t0,
            phase,
            commanded: out.lengths.iter().copied().collect(),
            commanded_steps,
            measured: (0..M).map(|i| robot.winch_length(i, steps[i])).collect(),
            measured_steps: steps,
            tension_set: out.tensions_set.iter().copied().collect(),
            tension_est: Some(out.tensions_est.iter().copied().collect()),
            tension_true: truth.map(|t| t.tensions.iter().copied().collect()),
            pose_set: c.out.set.pose.iter().copied().collect(),
            pose_est: out.pose_est.iter().copied().collect(),
            pose_true: truth.map(|t| t.pose.iter().copied().collect()),
            positions: positions::<P, N>(),
            flags: out.flags,
            tracking_error: out.tracking_error,
            period,
            jitter: (c.start - c.deadline).max(0.0),
            bus_time: c.transaction,
            compute_time: c.compute,
            servo,
        }
    }
}

/// How many of pattern `P`'s leading pose coordinates are positions (its forces' axes).
pub fn positions<P: MotionPattern<N>, const N: usize>() -> usize {
    P::AXES.iter().filter(|&&a| a < 3).count()
}
