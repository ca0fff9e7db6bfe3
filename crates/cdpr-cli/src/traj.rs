//! Trajectories sampled at the control period, on `cdpr_core::trajectory`: the seed circle (eq. 7),
//! polylines from CSV or SVG path data, and the straight pose-space move from the current pose to a
//! start (the ramp, and `goto`). Timing is the core's jerk-limited S-curve along the arc length under
//! `--speed`, `--accel` and `--jerk`, with the path speed lowered to the motors' cap so that no cable
//! exceeds `--max-motor-speed` (the pre-flight check still verifies every sample).

use std::path::Path;

use cdpr_core::SeedRobot;
use cdpr_core::nalgebra::{SVector, Vector3};
use cdpr_core::trajectory::{self as core_traj, Circle, MotionLimits, OwnedPolyline, ProfileKind, Trajectory};

use crate::exit;

/// A pose-space sample: time from the plan's start, pose (x, y, phi), its rate and second rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// s.
    pub t: f64,
    /// x, y in m; phi in rad.
    pub pose: Vector3<f64>,
    /// m/s, rad/s.
    pub vel: Vector3<f64>,
    /// m/s^2, rad/s^2.
    pub acc: Vector3<f64>,
}

/// A geometric shape to follow.
#[derive(Clone, Debug)]
pub enum Shape {
    /// The circle of eq. 7 (any centre, radius, start, direction, laps).
    Circle(Circle),
    /// Straight segments through poses (x, y, phi).
    Polyline(OwnedPolyline<3>),
}

impl Shape {
    /// Name for logs.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Circle(_) => "circle",
            Shape::Polyline(_) => "path",
        }
    }

    /// The first pose.
    pub fn start(&self) -> Vector3<f64> {
        match self {
            Shape::Circle(c) => core_traj::Path::pose(c, 0.0),
            Shape::Polyline(p) => core_traj::Path::pose(p, 0.0),
        }
    }
}

/// Path limits and the motors' speed limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Path speed, m/s.
    pub speed: f64,
    /// Path acceleration, m/s^2.
    pub accel: f64,
    /// Path jerk, m/s^3.
    pub jerk: f64,
    /// Servo speed limit, steps/s.
    pub max_motor_speed: f64,
}

impl Timing {
    fn limits(&self) -> MotionLimits {
        MotionLimits { speed: self.speed, acceleration: self.accel, jerk: self.jerk }
    }
    fn cable_speeds(&self, robot: &SeedRobot) -> anyhow::Result<SVector<f64, 4>> {
        let mut v = SVector::<f64, 4>::zeros();
        for i in 0..4 {
            v[i] = core_traj::cable_speed_from_servo(&robot.cable(i).winch, self.max_motor_speed)
                .map_err(|e| exit::coded(exit::USAGE, format!("--max-motor-speed: {e}")))?;
        }
        Ok(v)
    }
}

fn collect<T: core_traj::Timed<3>>(t: &T, period: f64) -> anyhow::Result<Vec<Sample>> {
    let sampler = core_traj::Sampler::new(t, period).map_err(|e| exit::coded(exit::USAGE, format!("sampling: {e}")))?;
    Ok(sampler.map(|s| Sample { t: s.t, pose: s.pose, vel: s.velocity, acc: s.acceleration }).collect())
}

/// Samples of `shape` under `timing` every `period` s, from rest to rest (t from 0).
pub fn shape_samples(robot: &SeedRobot, shape: &Shape, timing: Timing, period: f64) -> anyhow::Result<Vec<Sample>> {
    let caps = timing.cable_speeds(robot)?;
    let plan =
        |e: core_traj::TrajectoryError| exit::coded(exit::REFUSED, format!("cannot plan the {}: {e}", shape.name()));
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
pub fn ramp(
    robot: &SeedRobot,
    from: &Vector3<f64>,
    to: &Vector3<f64>,
    timing: Timing,
    period: f64,
) -> anyhow::Result<Vec<Sample>> {
    if (to - from).abs().max() < 1e-6 {
        return Ok(Vec::new());
    }
    let caps = timing.cable_speeds(robot)?;
    let t = core_traj::pose_move(robot, *from, *to, ProfileKind::SCurve, &timing.limits(), &caps).map_err(|e| {
        exit::coded(
            exit::REFUSED,
            format!("cannot plan the move from {:?} to {:?}: {e}", from.as_slice(), to.as_slice()),
        )
    })?;
    collect(&t, period)
}

/// One named part of a plan (e.g. `ramp`, `circle`).
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Name.
    pub name: &'static str,
    /// Index of its first sample in the plan.
    pub first: usize,
}

/// The samples a run follows, at one period, with named segments.
#[derive(Clone, Debug, Default)]
pub struct Plan {
    /// Control period, s.
    pub period: f64,
    /// Samples, `t = k * period`.
    pub samples: Vec<Sample>,
    /// Segments in order.
    pub segments: Vec<Segment>,
}

impl Plan {
    /// An empty plan at `period`.
    pub fn new(period: f64) -> Plan {
        Plan { period, samples: Vec::new(), segments: Vec::new() }
    }

    /// Appends samples as a segment, re-timing them to follow the previous ones.
    pub fn push(&mut self, name: &'static str, samples: Vec<Sample>) {
        if samples.is_empty() {
            return;
        }
        self.segments.push(Segment { name, first: self.samples.len() });
        let k0 = self.samples.len();
        for (j, mut s) in samples.into_iter().enumerate() {
            s.t = (k0 + j) as f64 * self.period;
            self.samples.push(s);
        }
    }

    /// The segment sample `k` belongs to.
    pub fn segment_of(&self, k: usize) -> &'static str {
        self.segments.iter().rev().find(|s| s.first <= k).map_or("", |s| s.name)
    }

    /// The planned path's (x, y), at most ~2000 points (for the log's scene).
    pub fn path_xy(&self) -> Vec<[f64; 2]> {
        self.samples.iter().step_by((self.samples.len() / 2000).max(1)).map(|s| [s.pose[0], s.pose[1]]).collect()
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.samples.len().saturating_sub(1) as f64 * self.period
    }
}

/// The plan as the control cycle reads it.
impl cdpr_core::cycle::Plan<3> for Plan {
    fn period(&self) -> f64 {
        self.period
    }
    fn len(&self) -> usize {
        self.samples.len()
    }
    fn sample(&self, k: usize) -> cdpr_core::cycle::PlanSample<3> {
        let s = &self.samples[k.min(self.samples.len().saturating_sub(1))];
        cdpr_core::cycle::PlanSample { pose: s.pose, velocity: s.vel, acceleration: s.acc }
    }
}

/// A ramp from `from` (if given) to the shape's start, then the shape.
pub fn build_plan(
    robot: &SeedRobot,
    from: Option<&Vector3<f64>>,
    shape: &Shape,
    timing: Timing,
    ramp_timing: Timing,
    period: f64,
) -> anyhow::Result<Plan> {
    let mut plan = Plan::new(period);
    if let Some(f) = from {
        plan.push("ramp", ramp(robot, f, &shape.start(), ramp_timing, period)?);
    }
    plan.push(shape.name(), shape_samples(robot, shape, timing, period)?);
    Ok(plan)
}

/// Reads a path file: CSV (`.csv`, a header naming the columns with units, `x_mm`/`x_m`, `y_mm`/`y_m`,
/// optional `phi_deg`/`phi_rad`) or SVG path data (anything else: the `d` attribute's text, or an SVG
/// document whose first path is taken), `svg_scale` m per SVG unit, y flipped, `svg_offset` added.
/// Errors name the file and the line and column, or the SVG command. Bad files exit with [`exit::USAGE`].
pub fn read_path(path: &Path, svg_scale: f64, svg_offset: [f64; 2]) -> anyhow::Result<OwnedPolyline<3>> {
    let text =
        std::fs::read_to_string(path).map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))?;
    let is_csv = path.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let r = if is_csv {
        core_traj::csv::read_planar_pose(&text)
    } else {
        let data = core_traj::svg::path_data(&text).unwrap_or(&text);
        let options = core_traj::svg::SvgOptions { scale: svg_scale, offset: svg_offset, ..Default::default() };
        core_traj::svg::read_planar_pose(data, &options, 0.0)
    };
    r.map_err(|e| exit::coded(exit::USAGE, format!("{}: {e}", path.display())))
}

/// Parses `X,Y` (m).
pub fn parse_xy(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if v.len() != 2 {
        return Err(format!("expected X,Y in m, found `{s}`"));
    }
    let p = |t: &str| t.parse::<f64>().map_err(|e| format!("`{t}`: {e}"));
    Ok([p(v[0])?, p(v[1])?])
}

/// Parses `X,Y[,PHI]` (m, m, rad).
pub fn parse_pose(s: &str) -> Result<SVector<f64, 3>, String> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    if !(2..=3).contains(&v.len()) {
        return Err(format!("expected X,Y[,PHI] in m and rad, found `{s}`"));
    }
    let p = |t: &str| t.parse::<f64>().map_err(|e| format!("`{t}`: {e}"));
    Ok(SVector::from([p(v[0])?, p(v[1])?, if v.len() == 3 { p(v[2])? } else { 0.0 }]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn timing() -> Timing {
        Timing { speed: 0.06, accel: 0.5, jerk: 5.0, max_motor_speed: 3400.0 }
    }

    #[test]
    fn a_plan_is_a_ramp_then_the_circle_at_one_period() {
        let robot = cdpr_core::seed::robot();
        let circle = Circle::new([-0.125, -0.11], 0.35, 0.0, 1, 0.25, 0.0).unwrap();
        let shape = Shape::Circle(circle);
        let mut plan = Plan::new(0.01);
        plan.push("ramp", ramp(&robot, &Vector3::new(0.0, 0.0, 0.0), &shape.start(), timing(), 0.01).unwrap());
        plan.push("circle", shape_samples(&robot, &shape, timing(), 0.01).unwrap());
        assert_eq!(plan.segments.len(), 2);
        let first = plan.segments[1].first;
        assert!((plan.samples[first].pose - Vector3::new(0.225, -0.11, 0.0)).norm() < 1e-9);
        assert!((plan.samples[first - 1].pose - plan.samples[first].pose).norm() < 1e-9);
        assert!(plan.samples.windows(2).all(|w| (w[1].t - w[0].t - 0.01).abs() < 1e-12));
        assert!(plan.samples.iter().all(|s| s.vel.xy().norm() <= 0.06 + 1e-9));
        // Between two samples the cycle's view interpolates linearly.
        let mid = cdpr_core::cycle::Plan::at(&plan, first as f64 + 0.5);
        let halfway = plan.samples[first].pose.lerp(&plan.samples[first + 1].pose, 0.5);
        assert!((mid.pose - halfway).norm() < 1e-12);
    }
}
