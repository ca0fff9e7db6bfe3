//! `cdpr.Path` and trajectory sampling (`Robot.sample_trajectory`): the core's paths timed by a
//! rest-to-rest profile along arc length and sampled at the control period (cdpr-math.md section 9).

use cdpr_core::trajectory::{
    Circle, Line, MotionLimits, OwnedPolyline, Path, PatternCircle, ProfileKind, Sample, Trajectory,
};
use cdpr_core::{MotionPattern, Robot};
use nalgebra::SVector;
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;

use crate::arrays::{float_array, shape_str};
use crate::errors::Error;

/// A path before it meets a robot's motion pattern.
#[derive(Debug, Clone, PartialEq)]
pub enum PathSpec {
    Circle { centre: [f64; 2], radius: f64, start: f64, direction: i32, laps: f64, phi: f64, z: f64 },
    Line { from: Vec<f64>, to: Vec<f64>, rotation_length: f64 },
    Polyline { points: Vec<f64>, width: usize },
}

/// A geometric path: a pose as a function of arc length s (m). Build one with `Path.circle`,
/// `Path.seed_circle`, `Path.line` or `Path.polyline`; time and sample it with
/// `Robot.sample_trajectory`.
#[pyclass(frozen, module = "cdpr", name = "Path")]
#[derive(Clone)]
pub struct PyPath {
    pub spec: PathSpec,
}

fn vector(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let a = float_array(obj, name)?;
    if a.ndim() != 1 {
        return Err(Error::input(format!("{name} must be 1-d (one pose), got shape {}", shape_str(a.shape()))).into());
    }
    Ok(a.as_slice().unwrap_or(&[]).to_vec())
}

impl PyPath {
    /// The seed circle as a value (the default trajectory of `simulate`).
    pub fn seed_circle_spec() -> Self {
        let (c, r) = (cdpr_core::seed::CIRCLE_CENTRE, cdpr_core::seed::CIRCLE_RADIUS);
        PyPath {
            spec: PathSpec::Circle { centre: c, radius: r, start: 0.0, direction: 1, laps: 1.0, phi: 0.0, z: 0.0 },
        }
    }
}

#[pymethods]
impl PyPath {
    /// A circle of `centre` (x, y) and `radius` (m) from angle `start` (rad), counter-clockwise for
    /// `direction` = +1 and clockwise for -1, for `laps` turns, at orientation `phi` (rad) about the
    /// normal; for spatial robots in the horizontal plane at height `z` (m).
    #[staticmethod]
    #[pyo3(signature = (centre, radius, start = 0.0, direction = 1, laps = 1.0, phi = 0.0, z = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn circle(
        centre: (f64, f64),
        radius: f64,
        start: f64,
        direction: i32,
        laps: f64,
        phi: f64,
        z: f64,
    ) -> PyResult<Self> {
        let centre = [centre.0, centre.1];
        let c = Circle::new(centre, radius, start, direction, laps, phi).map_err(Error::Trajectory)?;
        PatternCircle::<cdpr_core::PlanarPose>::new(c, z).map_err(Error::Trajectory)?;
        Ok(PyPath { spec: PathSpec::Circle { centre, radius, start, direction, laps, phi, z } })
    }

    /// The seed paper's circle (eq. 7): R = 350 mm about (-125, -110) mm, one lap from s = 0, phi = 0.
    #[staticmethod]
    fn seed_circle() -> Self {
        Self::seed_circle_spec()
    }

    /// A straight line between two poses; orientations are interpolated along the position's arc
    /// length, or along sqrt(|dp|^2 + (rotation_length * |dphi|)^2) when `rotation_length` (m/rad)
    /// is positive (so that a turn in place is a path too).
    #[staticmethod]
    #[pyo3(signature = (start, end, rotation_length = 0.0))]
    fn line(start: &Bound<'_, PyAny>, end: &Bound<'_, PyAny>, rotation_length: f64) -> PyResult<Self> {
        let (from, to) = (vector(start, "start")?, vector(end, "end")?);
        if from.len() != to.len() {
            return Err(Error::input(format!("start and end differ in length: {} and {}", from.len(), to.len())).into());
        }
        Ok(PyPath { spec: PathSpec::Line { from, to, rotation_length } })
    }

    /// A polyline through waypoints (K, dof), K >= 2, parametrised by the arc length of its positions.
    #[staticmethod]
    fn polyline(points: &Bound<'_, PyAny>) -> PyResult<Self> {
        let a = float_array(points, "points")?;
        if a.ndim() != 2 {
            return Err(Error::input(format!("points must have shape (K, dof), got {}", shape_str(a.shape()))).into());
        }
        let width = a.shape()[1];
        Ok(PyPath { spec: PathSpec::Polyline { points: a.as_slice().unwrap_or(&[]).to_vec(), width } })
    }

    fn __repr__(&self) -> String {
        match &self.spec {
            PathSpec::Circle { centre, radius, start, direction, laps, phi, z } => format!(
                "Path.circle(centre=({}, {}), radius={radius}, start={start}, direction={direction}, laps={laps}, phi={phi}, z={z})",
                centre[0], centre[1]
            ),
            PathSpec::Line { from, to, .. } => format!("Path.line({from:?}, {to:?})"),
            PathSpec::Polyline { points, width } => format!("Path.polyline(<{} points>)", points.len() / width.max(&1)),
        }
    }
}

/// Samples of a timed trajectory, one row per control period.
#[derive(Debug, Default)]
pub struct Samples {
    pub t: Vec<f64>,
    pub s: Vec<f64>,
    pub s_dot: Vec<f64>,
    pub poses: Vec<f64>,
    pub velocities: Vec<f64>,
    pub accelerations: Vec<f64>,
    pub duration: f64,
    pub speed_cap: Option<f64>,
}

/// Timing options.
#[derive(Debug, Clone)]
pub struct Timing {
    pub kind: ProfileKind,
    pub limits: MotionLimits,
    pub period: f64,
    pub cable_speed_max: Option<Vec<f64>>,
}

/// The most samples one call returns (a period far below the duration is a mistake, not a plan).
const MAX_SAMPLES: f64 = 5e7;

fn collect<Pa: Path<N>, P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    path: Pa,
    timing: &Timing,
) -> Result<Samples, Error> {
    let traj = match &timing.cable_speed_max {
        None => Trajectory::new(path, timing.kind, &timing.limits),
        Some(v) => {
            let cap = SVector::<f64, M>::from_column_slice(&v[..M]);
            Trajectory::with_motor_limits(robot, path, timing.kind, &timing.limits, &cap)
        }
    }
    .map_err(Error::Trajectory)?;
    if traj.duration() / timing.period > MAX_SAMPLES {
        return Err(Error::input(format!(
            "a period of {} s over {:.3} s gives more than {MAX_SAMPLES:.0} samples",
            timing.period,
            traj.duration()
        )));
    }
    let mut out =
        Samples { duration: traj.duration(), speed_cap: traj.speed_cap().map(|c| c.speed), ..Samples::default() };
    let push = |out: &mut Samples, x: Sample<N>| {
        out.t.push(x.t);
        out.s.push(x.s);
        out.s_dot.push(x.s_dot);
        out.poses.extend(x.pose.iter());
        out.velocities.extend(x.velocity.iter());
        out.accelerations.extend(x.acceleration.iter());
    };
    for x in traj.sampler(timing.period).map_err(Error::Trajectory)? {
        push(&mut out, x);
    }
    Ok(out)
}

/// Times and samples `spec` for `robot`.
pub fn sample<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    spec: &PathSpec,
    timing: &Timing,
) -> Result<Samples, Error> {
    let pose = |v: &[f64], name: &str| -> Result<SVector<f64, N>, Error> {
        if v.len() != N {
            return Err(Error::input(format!(
                "{name} must have {N} coordinates for a {} robot, got {}",
                P::NAME,
                v.len()
            )));
        }
        Ok(SVector::from_column_slice(v))
    };
    match spec {
        PathSpec::Circle { centre, radius, start, direction, laps, phi, z } => {
            let c = Circle::new(*centre, *radius, *start, *direction, *laps, *phi).map_err(Error::Trajectory)?;
            collect(robot, PatternCircle::<P>::new(c, *z).map_err(Error::Trajectory)?, timing)
        }
        PathSpec::Line { from, to, rotation_length } => {
            let line = Line::with_rotation_length::<P>(pose(from, "start")?, pose(to, "end")?, *rotation_length)
                .map_err(Error::Trajectory)?;
            collect(robot, line, timing)
        }
        PathSpec::Polyline { points, width } => {
            if *width != N {
                return Err(Error::input(format!("points must have shape (K, {N}), got (K, {width})")));
            }
            let pts = points.chunks_exact(N).map(SVector::<f64, N>::from_column_slice).collect();
            collect(robot, OwnedPolyline::new::<P>(pts).map_err(Error::Trajectory)?, timing)
        }
    }
}

/// The error kind for an unknown profile name.
pub fn parse_profile(name: &str) -> Result<ProfileKind, Error> {
    match name {
        "s_curve" => Ok(ProfileKind::SCurve),
        "trapezoid" => Ok(ProfileKind::Trapezoid),
        other => Err(Error::input(format!("unknown profile '{other}'; expected 's_curve' or 'trapezoid'"))),
    }
}
