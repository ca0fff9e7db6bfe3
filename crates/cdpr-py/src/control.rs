//! `cdpr.Controller` (one control cycle at a time, around any plant) and `cdpr.simulate` (the core's
//! physical simulator closing the loop for the three controllers).

use cdpr_core::control::{Command, ControlConfig, ControlInput, ControlKind, Controller};
use cdpr_core::sim::{self, Plant, PlantConfig, SetPoint, SimOptions};
use cdpr_core::{MotionPattern, Robot, SeedRobot};
use nalgebra::SVector;
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::arrays::{float_array, output, shape_str};
use crate::batch::status_code;
use crate::errors::Error;
use crate::robot::{AnyRobot, PyRobot};
use crate::trajectory::{self, PyPath, Timing};

fn parse_kind(kind: &str) -> Result<ControlKind, Error> {
    ControlKind::parse(kind).ok_or_else(|| {
        Error::input(format!("unknown controller kind '{kind}'; expected 'position', 'tension' or 'hybrid'"))
    })
}

/// The gains `Controller` and `simulate` accept as keywords, applied to the core's defaults.
fn apply_gains(config: &mut ControlConfig, gains: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let Some(gains) = gains else { return Ok(()) };
    for (k, v) in gains.iter() {
        let key: String = k.extract()?;
        let num = || -> PyResult<f64> {
            v.extract::<f64>().map_err(|_| Error::input(format!("gain {key} must be a number")).into())
        };
        match key.as_str() {
            "tension_margin" => config.tension_margin = num()?,
            "force_gain" => config.force_gain = num()?,
            "pose_gain" => config.pose_gain = num()?,
            "max_length_correction" => config.max_length_correction = num()?,
            "max_length_rate" => config.max_length_rate = num()?,
            "max_pose_correction" => config.max_pose_correction = num()?,
            "tension_filter" => config.tension_filter = num()?,
            "slack_tension" => config.slack_tension = num()?,
            "project_null_space" => config.project_null_space = v.extract::<bool>()?,
            other => {
                return Err(Error::input(format!(
                    "unknown gain '{other}'; expected tension_margin, force_gain, pose_gain, project_null_space, \
                     max_length_correction, max_length_rate, max_pose_correction, tension_filter, slack_tension"
                ))
                .into());
            }
        }
    }
    config.validate().map_err(|field| Error::input(format!("controller setting {field} is out of range")))?;
    Ok(())
}

/// A controller with its own robot (the model it believes in).
enum AnyController {
    PlanarPose4(SeedRobot, Controller<4>),
}

/// One cycle's command, as Python values.
struct Cmd {
    lengths: Vec<f64>,
    steps: Vec<i32>,
    pose_command: Vec<f64>,
    tensions_set: Vec<f64>,
    tensions_used: Vec<f64>,
    status: i8,
    reason: i8,
    flags: [u32; 3],
    infeasible: bool,
}

fn cmd<const N: usize, const M: usize>(c: &Command<N, M>) -> Cmd {
    let (status, reason, _) = status_code(&c.tension_status);
    Cmd {
        lengths: c.lengths.iter().copied().collect(),
        steps: c.steps.to_vec(),
        pose_command: c.pose_command.iter().copied().collect(),
        tensions_set: c.tensions_set.iter().copied().collect(),
        tensions_used: c.tensions_used.iter().copied().collect(),
        status,
        reason,
        flags: [c.flags.slack, c.flags.over_tension, c.flags.saturated],
        infeasible: c.flags.infeasible,
    }
}

fn step_one<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    ctl: &mut Controller<M>,
    pose: &[f64],
    tensions: Option<&[f64]>,
    wrench: Option<&[f64]>,
) -> Result<Cmd, Error> {
    let input = ControlInput {
        pose_set: SVector::from_column_slice(pose),
        wrench_set: wrench.map_or_else(SVector::zeros, SVector::from_column_slice),
        tensions: tensions.map(SVector::from_column_slice),
    };
    ctl.step(robot, &input).map(|c| cmd(&c)).map_err(|error| Error::Core { context: "step".into(), error })
}

fn vector_arg(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
    let a = float_array(obj, name)?;
    if a.shape() != [len] {
        return Err(Error::input(format!("{name} must have shape ({len},), got {}", shape_str(a.shape()))).into());
    }
    Ok(a.as_slice().unwrap_or(&[]).to_vec())
}

fn bits<'py>(py: Python<'py>, mask: u32, m: usize) -> PyResult<Py<PyAny>> {
    output(py, (0..m).map(|i| mask >> i & 1 == 1).collect::<Vec<bool>>(), &[], &[m])
}

/// A position, tension or hybrid controller (the seed's Fig. 4) for closing the loop around any
/// plant: call `step` once per control period with the set pose and the measured tensions.
#[pyclass(module = "cdpr", name = "Controller")]
pub struct PyController {
    inner: AnyController,
    kind: ControlKind,
    period: f64,
}

#[pymethods]
impl PyController {
    /// `kind`: 'position' (IK only), 'tension' (closed-form tensions and stretch compensation, open
    /// loop) or 'hybrid' (tension optimisation plus force and position feedback). `period` in s.
    /// Keyword gains (SI): tension_margin, force_gain, pose_gain, project_null_space,
    /// max_length_correction, max_length_rate, max_pose_correction, tension_filter, slack_tension.
    #[new]
    #[pyo3(signature = (robot, kind = "hybrid", period = 1e-3, **gains))]
    fn new(robot: &PyRobot, kind: &str, period: f64, gains: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let k = parse_kind(kind)?;
        let mut config = ControlConfig::new(k, period);
        apply_gains(&mut config, gains)?;
        let inner = match robot.inner() {
            AnyRobot::PlanarPose4(r) => AnyController::PlanarPose4(
                r.clone(),
                Controller::new(config).map_err(|f| Error::input(format!("controller setting {f} is out of range")))?,
            ),
        };
        Ok(PyController { inner, kind: k, period })
    }

    /// One control cycle. `pose_set` (dof,), `measured_tensions` (m,) N or None (the hybrid
    /// controller's feedback), `wrench_set` (dof,) the planned external wrench (default zero).
    /// Returns a dict: lengths (m, commanded rest lengths), steps (int32 winch goals), pose_command,
    /// tensions_set, tensions_used, status and reason (cdpr.Status / cdpr.Reason codes of the
    /// tension distribution), slack, over_tension, saturated (bool per cable) and infeasible.
    #[pyo3(signature = (pose_set, measured_tensions = None, wrench_set = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        pose_set: &Bound<'py, PyAny>,
        measured_tensions: Option<&Bound<'py, PyAny>>,
        wrench_set: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (n, m) = match &self.inner {
            AnyController::PlanarPose4(..) => (3, 4),
        };
        let pose = vector_arg(pose_set, "pose_set", n)?;
        let f =
            measured_tensions.filter(|x| !x.is_none()).map(|x| vector_arg(x, "measured_tensions", m)).transpose()?;
        let w = wrench_set.filter(|x| !x.is_none()).map(|x| vector_arg(x, "wrench_set", n)).transpose()?;
        let c = match &mut self.inner {
            AnyController::PlanarPose4(r, ctl) => step_one(r, ctl, &pose, f.as_deref(), w.as_deref())?,
        };
        let d = PyDict::new(py);
        d.set_item("lengths", output(py, c.lengths, &[], &[m])?)?;
        d.set_item("steps", output(py, c.steps, &[], &[m])?)?;
        d.set_item("pose_command", output(py, c.pose_command, &[], &[n])?)?;
        d.set_item("tensions_set", output(py, c.tensions_set, &[], &[m])?)?;
        d.set_item("tensions_used", output(py, c.tensions_used, &[], &[m])?)?;
        d.set_item("status", c.status)?;
        d.set_item("reason", c.reason)?;
        d.set_item("slack", bits(py, c.flags[0], m)?)?;
        d.set_item("over_tension", bits(py, c.flags[1], m)?)?;
        d.set_item("saturated", bits(py, c.flags[2], m)?)?;
        d.set_item("infeasible", c.infeasible)?;
        Ok(d)
    }

    /// Forgets all memory: force-loop corrections, the tension filter, the homing pretension.
    fn reset(&mut self) {
        match &mut self.inner {
            AnyController::PlanarPose4(_, c) => c.reset(),
        }
    }

    /// The accumulated force-loop length correction per cable, m.
    #[getter]
    fn length_correction(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v: Vec<f64> = match &self.inner {
            AnyController::PlanarPose4(_, c) => c.length_correction().iter().copied().collect(),
        };
        let m = v.len();
        output(py, v, &[], &[m])
    }

    /// 'position', 'tension' or 'hybrid'.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.name()
    }

    /// Control period, s.
    #[getter]
    fn period(&self) -> f64 {
        self.period
    }

    /// The settings in force (gains and limits, SI).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = match &self.inner {
            AnyController::PlanarPose4(_, c) => *c.config(),
        };
        let d = PyDict::new(py);
        d.set_item("tension_margin", c.tension_margin)?;
        d.set_item("force_gain", c.force_gain)?;
        d.set_item("pose_gain", c.pose_gain)?;
        d.set_item("project_null_space", c.project_null_space)?;
        d.set_item("max_length_correction", c.max_length_correction)?;
        d.set_item("max_length_rate", c.max_length_rate)?;
        d.set_item("max_pose_correction", c.max_pose_correction)?;
        d.set_item("tension_filter", c.tension_filter)?;
        d.set_item("slack_tension", c.slack_tension)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Controller(kind='{}', period={})", self.kind.name(), self.period)
    }
}

/// One simulated run, as arrays.
struct Run {
    record: sim::Record<4>,
    summary: sim::Summary,
}

fn run_one(
    robot: &SeedRobot,
    setpoints: &[SetPoint],
    kind: ControlKind,
    config: &ControlConfig,
    plant: &PlantConfig,
    calibrate: bool,
) -> Result<Run, Error> {
    let core = |error| Error::Core { context: "simulate".into(), error };
    let start = setpoints.first().map(|s| s.pose).ok_or_else(|| Error::input("the trajectory has no samples"))?;
    let mut options = SimOptions::new(robot, ControlConfig { kind, ..*config });
    if kind == ControlKind::Hybrid && calibrate {
        options.sensor = sim::scenario::calibrate(robot, plant, config.period)
            .map_err(|e| Error::input(format!("simulate: {e}")))?;
    }
    let mut p = Plant::new(robot, *plant, start).map_err(core)?;
    let record = sim::run(robot, &mut p, setpoints.iter().copied(), &options).map_err(core)?;
    let summary = record.summary();
    Ok(Run { record, summary })
}

fn run_dict<'py>(py: Python<'py>, r: Run) -> PyResult<Bound<'py, PyDict>> {
    let k = r.record.t.len();
    let rec = &r.record;
    let flat3 =
        |v: &[SVector<f64, 3>]| -> Vec<f64> { v.iter().flat_map(|x| x.iter().copied().collect::<Vec<_>>()).collect() };
    let flat4 =
        |v: &[SVector<f64, 4>]| -> Vec<f64> { v.iter().flat_map(|x| x.iter().copied().collect::<Vec<_>>()).collect() };
    let d = PyDict::new(py);
    d.set_item("time", output(py, rec.t.clone(), &[], &[k])?)?;
    d.set_item("progress", output(py, rec.progress.clone(), &[], &[k])?)?;
    d.set_item("pose_set", output(py, flat3(&rec.pose_set), &[k], &[3])?)?;
    d.set_item("pose", output(py, flat3(&rec.pose_true), &[k], &[3])?)?;
    let err: Vec<f64> = (0..k)
        .flat_map(|i| {
            let e = rec.error(i);
            [e[0], e[1]]
        })
        .collect();
    d.set_item("error", output(py, err, &[k], &[2])?)?;
    d.set_item("tensions", output(py, flat4(&rec.tensions), &[k], &[4])?)?;
    d.set_item("tensions_measured", output(py, flat4(&rec.tensions_measured), &[k], &[4])?)?;
    d.set_item("tensions_set", output(py, flat4(&rec.tensions_set), &[k], &[4])?)?;
    d.set_item("lengths", output(py, flat4(&rec.lengths), &[k], &[4])?)?;
    let mask = |f: fn(&cdpr_core::control::Flags) -> u32| -> Vec<bool> {
        rec.flags
            .iter()
            .flat_map(|x| {
                let b = f(x);
                (0..4).map(move |i| b >> i & 1 == 1)
            })
            .collect()
    };
    d.set_item("slack", output(py, mask(|f| f.slack), &[k], &[4])?)?;
    d.set_item("over_tension", output(py, mask(|f| f.over_tension), &[k], &[4])?)?;
    d.set_item("infeasible", output(py, rec.flags.iter().map(|f| f.infeasible).collect::<Vec<_>>(), &[], &[k])?)?;
    let s = PyDict::new(py);
    s.set_item("samples", r.summary.samples)?;
    s.set_item("max_error", r.summary.max_error)?;
    s.set_item("rms_error", r.summary.rms_error)?;
    s.set_item("tension_min", r.summary.tension_min)?;
    s.set_item("tension_max", r.summary.tension_max)?;
    s.set_item("slack_samples", r.summary.slack_samples)?;
    s.set_item("over_tension_samples", r.summary.over_tension_samples)?;
    s.set_item("infeasible_samples", r.summary.infeasible_samples)?;
    d.set_item("summary", s)?;
    Ok(d)
}

/// Simulates the closed loop on the core's physical plant (elastic cables, SM30-like servos, table
/// friction, model errors, a random in-plane disturbance below `disturbance` N every
/// `disturbance_period` s) along `trajectory` (a `cdpr.Path`, default the seed circle, timed by an
/// S-curve under `speed`, `acceleration`, `jerk`). `control`: 'position', 'tension', 'hybrid', or a
/// list of them ('all' for the three). Returns for one controller a dict of arrays (time, progress,
/// pose_set, pose, error (true - set, x y, m), tensions (true), tensions_measured, tensions_set,
/// lengths, slack, over_tension, infeasible, summary); for several, a dict of such dicts by name.
/// `ideal` removes the model errors; `calibrate` fits the hybrid loop's tension sensors by static
/// holds first, as on the real robot. Every controller meets the same plant and disturbances.
#[pyfunction]
#[pyo3(signature = (robot, trajectory = None, control = None, disturbance = 2.0, seed = 0, period = 1e-3,
    speed = 0.06, acceleration = 0.2, jerk = 2.0, ideal = false, calibrate = true, **gains))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    trajectory: Option<PyPath>,
    control: Option<&Bound<'py, PyAny>>,
    disturbance: f64,
    seed: u64,
    period: f64,
    speed: f64,
    acceleration: f64,
    jerk: f64,
    ideal: bool,
    calibrate: bool,
    gains: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let names: Vec<String> = match control {
        None => vec!["position".into(), "tension".into(), "hybrid".into()],
        Some(c) if c.is_instance_of::<PyString>() => {
            let s: String = c.extract()?;
            if s == "all" { vec!["position".into(), "tension".into(), "hybrid".into()] } else { vec![s] }
        }
        Some(c) => c
            .extract::<Vec<String>>()
            .map_err(|_| Error::input("control must be a controller name or a list of names"))?,
    };
    let kinds = names.iter().map(|n| parse_kind(n)).collect::<Result<Vec<_>, _>>()?;
    if !(period > 0.0 && period.is_finite()) {
        return Err(Error::input(format!("period {period} s must be positive and finite")).into());
    }
    let mut config = ControlConfig::new(ControlKind::Hybrid, period);
    apply_gains(&mut config, gains)?;
    let mut plant = if ideal { PlantConfig::ideal() } else { PlantConfig::seed() };
    plant.disturbance = disturbance;
    plant.seed = seed;
    let path = trajectory.unwrap_or_else(PyPath::seed_circle_spec);
    let timing = Timing {
        kind: cdpr_core::trajectory::ProfileKind::SCurve,
        limits: cdpr_core::trajectory::MotionLimits { speed, acceleration, jerk },
        period,
        cable_speed_max: None,
    };
    let runs = match robot.inner() {
        AnyRobot::PlanarPose4(r) => {
            let samples = trajectory::sample(r, &path.spec, &timing)?;
            let setpoints: Vec<SetPoint> = (0..samples.t.len())
                .map(|i| SetPoint {
                    t: samples.t[i],
                    pose: SVector::from_column_slice(&samples.poses[3 * i..3 * i + 3]),
                    acceleration: SVector::from_column_slice(&samples.accelerations[3 * i..3 * i + 3]),
                    progress: samples.s[i],
                })
                .collect();
            py.allow_threads(|| {
                // The controllers are independent runs: one thread each.
                std::thread::scope(|s| {
                    let handles: Vec<_> = kinds
                        .iter()
                        .map(|&k| {
                            let (setpoints, config, plant) = (&setpoints, &config, &plant);
                            s.spawn(move || run_one(r, setpoints, k, config, plant, calibrate))
                        })
                        .collect();
                    handles
                        .into_iter()
                        .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
                        .collect::<Vec<_>>()
                })
            })
        }
    };
    let mut dicts = Vec::new();
    for r in runs {
        dicts.push(run_dict(py, r?)?);
    }
    if control.is_some_and(|c| c.is_instance_of::<PyString>() && c.extract::<String>().is_ok_and(|s| s != "all")) {
        return Ok(dicts.remove(0).into_any());
    }
    let all = PyDict::new(py);
    for (name, d) in names.iter().zip(dicts) {
        all.set_item(name, d)?;
    }
    Ok(all.into_any())
}
