//! The closed loop in simulation: set-points in, controller step, servo goals to the plant, a record out.

use std::collections::VecDeque;

use nalgebra::SVector;

use super::plant::Plant;
use crate::PlanarRobot;
use crate::control::{ControlConfig, ControlInput, ControlKind, Controller, Flags};
use crate::error::CoreError;
use crate::sensing::TensionSensor;

/// One sample of the planned motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPoint {
    /// Time, s.
    pub t: f64,
    /// Set pose (x, y, phi).
    pub pose: SVector<f64, 3>,
    /// Planned acceleration, for the inertial wrench `W_set = -M a`.
    pub acceleration: SVector<f64, 3>,
    /// Path parameter (arc length, m, or any monotone measure), carried into the record.
    pub progress: f64,
}

/// How the loop is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOptions<const M: usize> {
    /// The controller.
    pub control: ControlConfig,
    /// The tension sensor the controller believes in (its calibration).
    pub sensor: TensionSensor<M>,
    /// Set-points are sent this far ahead of the time they are for, s, to cancel the servos' lag;
    /// errors are always taken against the set-point of the same time.
    pub lead: f64,
    /// A true tension below this counts the sample as slack, N.
    pub slack_threshold: f64,
}

impl<const M: usize> SimOptions<M> {
    /// Defaults for a robot and controller: the nominal sensor, a lead of the servo time constant
    /// (10 ms), and slack below half of the smallest f_min: a 0.5 mm steel wire of 1.5 m keeps less
    /// than half its axial stiffness below ~0.75 N because of sag (Ernst, cdpr-math.md section 6).
    pub fn new(robot: &PlanarRobot<M>, control: ControlConfig) -> Self {
        let f_min = robot.limits().f_min.min();
        SimOptions { control, sensor: TensionSensor::nominal(robot), lead: 0.01, slack_threshold: 0.5 * f_min }
    }
}

/// Everything recorded, one entry per control cycle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Record<const M: usize> {
    /// Time, s.
    pub t: Vec<f64>,
    /// Path parameter of the set-point.
    pub progress: Vec<f64>,
    /// Set pose.
    pub pose_set: Vec<SVector<f64, 3>>,
    /// True pose at the same time.
    pub pose_true: Vec<SVector<f64, 3>>,
    /// True tensions, N.
    pub tensions: Vec<SVector<f64, M>>,
    /// Tensions as the controller measured them, N.
    pub tensions_measured: Vec<SVector<f64, M>>,
    /// Planned tensions, N.
    pub tensions_set: Vec<SVector<f64, M>>,
    /// Commanded rest lengths, m.
    pub lengths: Vec<SVector<f64, M>>,
    /// Controller flags.
    pub flags: Vec<Flags>,
    /// The slack threshold the summary uses, N.
    pub slack_threshold: f64,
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
    /// Samples with any cable below the slack threshold.
    pub slack_samples: usize,
    /// Samples where the controller flagged over-tension.
    pub over_tension_samples: usize,
    /// Samples where the tension distribution was infeasible.
    pub infeasible_samples: usize,
}

impl<const M: usize> Record<M> {
    /// Position error of sample k (true minus set), m.
    pub fn error(&self, k: usize) -> SVector<f64, 2> {
        let d = self.pose_true[k] - self.pose_set[k];
        SVector::from([d[0], d[1]])
    }

    /// The index of the first sample whose progress is at least `p` (the last one if none).
    pub fn at_progress(&self, p: f64) -> usize {
        self.progress.iter().position(|&q| q >= p - 1e-12).unwrap_or(self.progress.len().saturating_sub(1))
    }

    /// Summary over samples `from..`.
    pub fn summary_from(&self, from: usize) -> Summary {
        let n = self.t.len().saturating_sub(from);
        let (mut max, mut sq) = (0.0f64, 0.0);
        let (mut tmin, mut tmax) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut slack = 0;
        for k in from..self.t.len() {
            let e = self.error(k).norm();
            max = max.max(e);
            sq += e * e;
            let f = &self.tensions[k];
            tmin = tmin.min(f.min());
            tmax = tmax.max(f.max());
            if f.min() < self.slack_threshold {
                slack += 1;
            }
        }
        let flags = &self.flags[from.min(self.flags.len())..];
        Summary {
            samples: n,
            max_error: max,
            rms_error: if n > 0 { (sq / n as f64).sqrt() } else { 0.0 },
            tension_min: tmin,
            tension_max: tmax,
            slack_samples: slack,
            over_tension_samples: flags.iter().filter(|f| f.over_tension != 0).count(),
            infeasible_samples: flags.iter().filter(|f| f.infeasible).count(),
        }
    }

    /// Summary over every sample.
    pub fn summary(&self) -> Summary {
        self.summary_from(0)
    }
}

/// Runs `setpoints` through the controller against `plant`, one control period per set-point.
pub fn run<const M: usize>(
    robot: &PlanarRobot<M>,
    plant: &mut Plant<M>,
    setpoints: impl IntoIterator<Item = SetPoint>,
    options: &SimOptions<M>,
) -> Result<Record<M>, CoreError> {
    let mut controller =
        Controller::<M>::new(options.control).map_err(|_| CoreError::NotFinite { what: "control configuration" })?;
    let period = options.control.period;
    let lead = (options.lead / period).round().max(0.0) as usize;
    let mut ahead: VecDeque<SetPoint> = VecDeque::with_capacity(lead + 1);
    let mut points = setpoints.into_iter();
    let mut record = Record { slack_threshold: options.slack_threshold, ..Record::default() };
    let mut last: Option<SetPoint> = None;
    // Fill the look-ahead window; at the end of the motion the last set-point is repeated.
    for p in points.by_ref().take(lead + 1) {
        ahead.push_back(p);
    }
    while let Some(now) = ahead.pop_front() {
        let target = ahead.back().copied().or(last).unwrap_or(now);
        let readings = plant.readings();
        let loads = readings.map(|r| r.load);
        let speeds = readings.map(|r| r.speed);
        let measured = options.sensor.tensions(&loads, &speeds);
        let input = ControlInput {
            pose_set: target.pose,
            // The cables must supply M a: A f = M a, i.e. W_set = -M a (rotation: I alpha).
            wrench_set: -SVector::from([
                plant_mass(plant) * target.acceleration[0],
                plant_mass(plant) * target.acceleration[1],
                plant_inertia(plant) * target.acceleration[2],
            ]),
            tensions: (options.control.kind == ControlKind::Hybrid).then_some(measured),
        };
        let cmd = controller.step(robot, &input)?;
        plant.set_goals(&cmd.steps);
        record.t.push(now.t);
        record.progress.push(now.progress);
        record.pose_set.push(now.pose);
        record.pose_true.push(plant.true_pose());
        record.tensions.push(plant.tensions());
        record.tensions_measured.push(measured);
        record.tensions_set.push(cmd.tensions_set);
        record.lengths.push(cmd.lengths);
        record.flags.push(cmd.flags);
        plant.advance(period)?;
        match points.next() {
            Some(p) => ahead.push_back(p),
            None => last = last.or(Some(target)),
        }
    }
    Ok(record)
}

fn plant_mass<const M: usize>(p: &Plant<M>) -> f64 {
    p.config().mass
}

fn plant_inertia<const M: usize>(p: &Plant<M>) -> f64 {
    p.config().inertia
}
