//! `cdpr.Controller` (the core's controller, one step at a time, around any plant) and `cdpr.simulate`
//! (the simulator `cdpr_sim` driven through the one control cycle, `cdpr_core::session::Session`, as the
//! CLI's `simulate` does).

use cdpr_core::control::{Command, ControlConfig, ControlInput, ControlKind, Controller};
use cdpr_core::cycle::{Cycle, CycleConfig, Flags};
use cdpr_core::platform::Platform;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{Outcome, PlanSample, SampledPlan, Session, SessionConfig};
use cdpr_core::{MotionPattern, Robot};
use cdpr_sim::{Plant, PlantConfig, Record, Summary};
use nalgebra::SVector;
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::arrays::{float_array, output, shape_str};
use crate::batch::status_code;
use crate::errors::Error;
use crate::robot::{AnyRobot, PyRobot};
use crate::trajectory::{self, PyPath, Timing};

/// Control periods a controller or a simulation takes, s: 0.1 ms (10 kHz, ten times the simulator's
/// own step) to 1 s. A period far below would make a simulation's plan larger than memory.
const PERIODS: (f64, f64) = (1e-4, 1.0);

/// Refuses a period outside [`PERIODS`], naming it.
fn check_period(period: f64) -> Result<(), Error> {
    if !(period >= PERIODS.0 && period <= PERIODS.1) {
        return Err(Error::input(format!("period {period} s is out of range: give {} to {} s", PERIODS.0, PERIODS.1)));
    }
    Ok(())
}

fn parse_kind(kind: &str) -> Result<ControlKind, Error> {
    ControlKind::parse(kind).ok_or_else(|| {
        Error::input(format!("unknown controller kind '{kind}'; expected 'position', 'tension' or 'hybrid'"))
    })
}

/// The controller's own gains (`cdpr_core::control::ControlConfig`), accepted by both entry points.
const CONTROL_GAINS: &str = "tension_margin, force_gain, pose_gain, project_null_space, max_length_correction, \
                             max_length_rate, max_pose_correction, pose_time_constant, max_pose_rate";

/// The cycle's settings (`CycleConfig`, its `SupervisorConfig`, `SessionConfig`), accepted by `simulate`.
const CYCLE_GAINS: &str = "tension_filter, servo_lag, mass, inertia, slack_tension, grace, over_tension_factor, \
                           tracking_limit, stop_decel";

fn number(key: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    v.extract::<f64>().map_err(|_| Error::input(format!("gain {key} must be a number")).into())
}

/// Applies one controller gain; false if `key` is not one.
fn control_gain(config: &mut ControlConfig, key: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    match key {
        "tension_margin" => config.tension_margin = number(key, v)?,
        "force_gain" => config.force_gain = number(key, v)?,
        "pose_gain" => config.pose_gain = number(key, v)?,
        "max_length_correction" => config.max_length_correction = number(key, v)?,
        "max_length_rate" => config.max_length_rate = number(key, v)?,
        "max_pose_correction" => config.max_pose_correction = number(key, v)?,
        "pose_time_constant" => config.pose_time_constant = number(key, v)?,
        "max_pose_rate" => config.max_pose_rate = number(key, v)?,
        "project_null_space" => config.project_null_space = v.extract::<bool>()?,
        _ => return Ok(false),
    }
    Ok(true)
}

/// The gains `Controller` accepts as keywords, applied to the core's defaults. The tension filter and
/// the supervision thresholds belong to the cycle (`simulate`), not to the controller.
fn apply_control_gains(config: &mut ControlConfig, gains: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    let Some(gains) = gains else { return Ok(()) };
    for (k, v) in gains.iter() {
        let key: String = k.extract()?;
        if !control_gain(config, &key, &v)? {
            let hint = if CYCLE_GAINS.split(", ").any(|g| g == key) {
                " (a setting of the control cycle: cdpr.simulate takes it, the bare controller has no tension \
                 filter or supervision)"
            } else {
                ""
            };
            return Err(Error::input(format!("unknown gain '{key}'{hint}; expected {CONTROL_GAINS}")).into());
        }
    }
    config.validate().map_err(Error::from)?;
    Ok(())
}

/// The gains `simulate` accepts as keywords: the controller's, the cycle's, the supervisor's and the
/// runner's, applied to the core's defaults.
fn apply_cycle_gains(
    config: &mut CycleConfig,
    runner: &mut SessionConfig,
    gains: Option<&Bound<'_, PyDict>>,
) -> PyResult<()> {
    let Some(gains) = gains else { return Ok(()) };
    for (k, v) in gains.iter() {
        let key: String = k.extract()?;
        if control_gain(&mut config.control, &key, &v)? {
            continue;
        }
        let x = number(&key, &v);
        match key.as_str() {
            "tension_filter" => config.tension_filter = x?,
            "servo_lag" => config.servo_lag = x?,
            "mass" => config.platform.mass = x?,
            "inertia" => config.platform.inertia[(2, 2)] = x?,
            "slack_tension" => config.supervision.slack_tension = x?,
            "grace" => config.supervision.grace = x?,
            "over_tension_factor" => config.supervision.over_tension_factor = x?,
            "tracking_limit" => config.supervision.tracking_limit = x?,
            "stop_decel" => runner.stop_decel = x?,
            other => {
                return Err(
                    Error::input(format!("unknown gain '{other}'; expected {CONTROL_GAINS}, {CYCLE_GAINS}")).into()
                );
            }
        }
    }
    config.validate().map_err(Error::from)?;
    Ok(())
}

/// The error for what `simulate` does not run yet: robots other than the seed's type.
fn seed_type_only(what: &str, robot: &AnyRobot) -> Error {
    let t = robot.robot_type();
    Error::input(format!(
        "{what} runs planar-pose robots with 4 cables so far, not {} with {} cables (`cdpr-cli simulate \
         circle --robot FILE` simulates every type; cdpr.Controller steps any robot's controller)",
        t.pattern, t.cables
    ))
}

/// A controller with its own robot (the model it believes in), of any supported type, behind one
/// object: its pose has `dims().0` coordinates and it drives `dims().1` cables.
trait AnyController: Send + Sync {
    /// (degrees of freedom, cables).
    fn dims(&self) -> (usize, usize);
    /// One step at set pose `pose` (the weight of `platform`, if given, added to `wrench`).
    fn step(
        &mut self,
        pose: &[f64],
        tensions: Option<&[f64]>,
        wrench: Option<&[f64]>,
        platform: Option<&Platform>,
        dt: f64,
    ) -> Result<Cmd, Error>;
    fn reset(&mut self);
    fn length_correction(&self) -> Vec<f64>;
    fn config(&self) -> ControlConfig;
}

/// The controller of one robot type.
struct Typed<P: MotionPattern<N>, const N: usize, const M: usize> {
    robot: Robot<P, N, M>,
    controller: Controller<M>,
}

impl<P: MotionPattern<N>, const N: usize, const M: usize> AnyController for Typed<P, N, M> {
    fn dims(&self) -> (usize, usize) {
        (N, M)
    }
    fn step(
        &mut self,
        pose: &[f64],
        tensions: Option<&[f64]>,
        wrench: Option<&[f64]>,
        platform: Option<&Platform>,
        dt: f64,
    ) -> Result<Cmd, Error> {
        let pose_set = SVector::<f64, N>::from_column_slice(pose);
        let mut wrench_set = wrench.map_or_else(SVector::zeros, SVector::from_column_slice);
        if let Some(p) = platform {
            wrench_set += p.weight::<P, N>(&pose_set);
        }
        let input = ControlInput {
            pose_set,
            wrench_set,
            tensions: tensions.map(SVector::from_column_slice),
            dt,
            level: cdpr_core::control::TensionLevel::FULL,
        };
        self.controller
            .step(&self.robot, &input)
            .map(|c| cmd(&c))
            .map_err(|error| Error::Core { context: "step".into(), error })
    }
    fn reset(&mut self) {
        self.controller.reset();
    }
    fn length_correction(&self) -> Vec<f64> {
        self.controller.length_correction().iter().copied().collect()
    }
    fn config(&self) -> ControlConfig {
        *self.controller.config()
    }
}

fn controller_of<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    config: ControlConfig,
) -> Result<Box<dyn AnyController>, Error> {
    let controller = Controller::new(robot, config).map_err(Error::from)?;
    Ok(Box::new(Typed { robot: robot.clone(), controller }))
}

/// One cycle's command, as Python values.
struct Cmd {
    lengths: Vec<f64>,
    steps: Vec<i32>,
    pose_command: Vec<f64>,
    tensions_set: Vec<f64>,
    status: i8,
    reason: i8,
    saturated: u32,
    pose_saturated: bool,
    infeasible: bool,
}

fn cmd<const N: usize, const M: usize>(c: &Command<N, M>) -> Cmd {
    let (status, reason, _) = status_code(&c.tension_status);
    Cmd {
        lengths: c.lengths.iter().copied().collect(),
        steps: c.steps.to_vec(),
        pose_command: c.pose_command.iter().copied().collect(),
        tensions_set: c.tensions_set.iter().copied().collect(),
        status,
        reason,
        saturated: c.flags.saturated,
        pose_saturated: c.flags.pose_saturated,
        infeasible: c.flags.infeasible,
    }
}

fn vector_arg(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
    let a = float_array(obj, name)?;
    if a.shape() != [len] {
        return Err(Error::input(format!("{name} must have shape ({len},), got {}", shape_str(a.shape()))).into());
    }
    Ok(a.as_slice().unwrap_or(&[]).to_vec())
}

fn bits(py: Python<'_>, mask: u32, m: usize) -> PyResult<Py<PyAny>> {
    output(py, (0..m).map(|i| mask >> i & 1 == 1).collect::<Vec<bool>>(), &[], &[m])
}

/// A position, tension or hybrid controller (the seed's Fig. 4) for closing the loop around any
/// plant: call `step` once per control period with the set pose and the measured tensions.
#[pyclass(module = "cdpr", name = "Controller")]
pub struct PyController {
    inner: Box<dyn AnyController>,
    kind: ControlKind,
    period: f64,
    /// The robot file's platform where it gives gravity: its weight joins the planned wrench.
    platform: Option<Platform>,
}

#[pymethods]
impl PyController {
    /// `kind`: 'position' (IK only), 'tension' (closed-form tensions and stretch compensation, open
    /// loop) or 'hybrid' (tension optimisation plus force and position feedback). `period`: the time
    /// step `step` assumes unless given its own `dt`, s. Keyword gains (SI, per second where they have
    /// a time scale): tension_margin, force_gain (1/s), pose_gain, project_null_space,
    /// max_length_correction, max_length_rate, max_pose_correction, pose_time_constant (s),
    /// max_pose_rate (m/s).
    #[new]
    #[pyo3(signature = (robot, kind = "hybrid", period = 1e-3, **gains))]
    fn new(robot: &PyRobot, kind: &str, period: f64, gains: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let k = parse_kind(kind)?;
        check_period(period)?;
        let mut config = ControlConfig::new(k);
        apply_control_gains(&mut config, gains)?;
        let inner = cdpr_core::with_any_robot!(robot.inner(), r => controller_of(r, config))?;
        Ok(PyController { inner, kind: k, period, platform: robot.gravity_platform() })
    }

    /// One control step. `pose_set` (dof,), `measured_tensions` (m,) N or None (the hybrid
    /// controller's feedback), `wrench_set` (dof,) the planned external wrench (default zero), `dt` the
    /// time since the previous step, s (default: the controller's period). When the robot file gives
    /// gravity the platform's weight at the set pose is added to the wrench (`weight=False`: not).
    /// Returns a dict: lengths (m, commanded rest lengths), steps (int32 winch goals), pose_command,
    /// tensions_set, status and reason (cdpr.Status / cdpr.Reason codes of the tension
    /// distribution), saturated (bool per cable), pose_saturated and infeasible.
    #[pyo3(signature = (pose_set, measured_tensions = None, wrench_set = None, dt = None, weight = true))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        pose_set: &Bound<'py, PyAny>,
        measured_tensions: Option<&Bound<'py, PyAny>>,
        wrench_set: Option<&Bound<'py, PyAny>>,
        dt: Option<f64>,
        weight: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (n, m) = self.inner.dims();
        let pose = vector_arg(pose_set, "pose_set", n)?;
        let f =
            measured_tensions.filter(|x| !x.is_none()).map(|x| vector_arg(x, "measured_tensions", m)).transpose()?;
        let w = wrench_set.filter(|x| !x.is_none()).map(|x| vector_arg(x, "wrench_set", n)).transpose()?;
        let dt = dt.unwrap_or(self.period);
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(Error::input(format!("dt {dt} s must be finite and non-negative")).into());
        }
        let platform = self.platform.filter(|_| weight);
        let c = self.inner.step(&pose, f.as_deref(), w.as_deref(), platform.as_ref(), dt)?;
        let d = PyDict::new(py);
        d.set_item("lengths", output(py, c.lengths, &[], &[m])?)?;
        d.set_item("steps", output(py, c.steps, &[], &[m])?)?;
        d.set_item("pose_command", output(py, c.pose_command, &[], &[n])?)?;
        d.set_item("tensions_set", output(py, c.tensions_set, &[], &[m])?)?;
        d.set_item("status", c.status)?;
        d.set_item("reason", c.reason)?;
        d.set_item("saturated", bits(py, c.saturated, m)?)?;
        d.set_item("pose_saturated", c.pose_saturated)?;
        d.set_item("infeasible", c.infeasible)?;
        Ok(d)
    }

    /// Forgets all memory: the force- and position-loop corrections, the homing pretension.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The accumulated force-loop length correction per cable, m.
    #[getter]
    fn length_correction(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = self.inner.length_correction();
        let m = v.len();
        output(py, v, &[], &[m])
    }

    /// 'position', 'tension' or 'hybrid'.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind.name()
    }

    /// The time step `step` assumes by default, s.
    #[getter]
    fn period(&self) -> f64 {
        self.period
    }

    /// The settings in force (gains and limits, SI).
    #[getter]
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("tension_margin", c.tension_margin)?;
        d.set_item("force_gain", c.force_gain)?;
        d.set_item("pose_gain", c.pose_gain)?;
        d.set_item("project_null_space", c.project_null_space)?;
        d.set_item("max_length_correction", c.max_length_correction)?;
        d.set_item("max_length_rate", c.max_length_rate)?;
        d.set_item("max_pose_correction", c.max_pose_correction)?;
        d.set_item("pose_time_constant", c.pose_time_constant)?;
        d.set_item("max_pose_rate", c.max_pose_rate)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Controller(kind='{}', period={})", self.kind.name(), self.period)
    }
}

/// One simulated run.
struct Run<const M: usize, const N: usize> {
    record: Record<M, N>,
    summary: Summary,
}

/// One controller on a fresh plant at the plan's start, located by forward kinematics of the first
/// readings, driven by the runner until it ends the run (as `cdpr_sim::scenario::Scenario::run_with`).
fn run_one<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    plan: &SampledPlan<N>,
    config: &CycleConfig,
    runner: &SessionConfig,
    plant: &PlantConfig,
    sensor: TensionSensor<M>,
) -> Result<Run<M, N>, Error> {
    let core = |error| Error::Core { context: "simulate".into(), error };
    let start = plan.samples.first().map(|s| s.pose).ok_or_else(|| Error::input("the trajectory has no samples"))?;
    let mut p = Plant::<M, P, N>::new(robot, *plant, start).map_err(core)?;
    let located = cdpr_core::session::locate(robot, &p.readings().map(|r| r.position))
        .map_err(|e| Error::input(format!("simulate: {e}")))?;
    let cycle = Cycle::new(robot, *config, sensor, located)?;
    let mut runner = Session::new(cycle, *runner)?;
    let record = cdpr_sim::run(robot, &mut p, plan, &mut runner).map_err(core)?;
    let summary = record.summary();
    Ok(Run { record, summary })
}

fn outcome_parts(o: Option<Outcome>) -> (&'static str, Option<String>) {
    match o {
        Some(Outcome::SafetyStop(r)) => ("safety_stop", Some(r.to_string())),
        Some(o) => (o.name(), None),
        None => ("unfinished", Some("the run did not end within its cycle cap".into())),
    }
}

fn run_dict<'py, const M: usize, const N: usize>(
    py: Python<'py>,
    r: Run<M, N>,
    path_s: &[f64],
) -> PyResult<Bound<'py, PyDict>> {
    let k = r.record.t.len();
    let rec = &r.record;
    let flat3 = |v: &[SVector<f64, N>]| -> Vec<f64> { v.iter().flat_map(|x| x.iter().copied()).collect() };
    let flat4 = |v: &[SVector<f64, M>]| -> Vec<f64> { v.iter().flat_map(|x| x.iter().copied()).collect() };
    let positions = rec.positions.min(3);
    // The runner's fractional plan index, as arc length along the path (linear between samples).
    let along = |u: f64| -> f64 {
        let last = path_s.len().saturating_sub(1);
        let u = u.clamp(0.0, last as f64);
        let i = (u as usize).min(last);
        let f = u - i as f64;
        if i == last { path_s[last] } else { path_s[i] + (path_s[i + 1] - path_s[i]) * f }
    };
    let d = PyDict::new(py);
    d.set_item("time", output(py, rec.t.clone(), &[], &[k])?)?;
    d.set_item("progress", output(py, rec.progress.iter().map(|&u| along(u)).collect::<Vec<_>>(), &[], &[k])?)?;
    d.set_item("plan_index", output(py, rec.progress.clone(), &[], &[k])?)?;
    d.set_item("phase", rec.phase.iter().map(|p| p.name()).collect::<Vec<_>>())?;
    d.set_item("pose_set", output(py, flat3(&rec.pose_set), &[k], &[N])?)?;
    d.set_item("pose", output(py, flat3(&rec.pose_true), &[k], &[N])?)?;
    d.set_item("pose_est", output(py, flat3(&rec.pose_est), &[k], &[N])?)?;
    let err: Vec<f64> = (0..k)
        .flat_map(|i| {
            let e = rec.error(i);
            (0..positions).map(move |j| e[j])
        })
        .collect();
    d.set_item("error", output(py, err, &[k], &[positions])?)?;
    d.set_item("tensions", output(py, flat4(&rec.tensions), &[k], &[M])?)?;
    d.set_item("tensions_est", output(py, flat4(&rec.tensions_est), &[k], &[M])?)?;
    d.set_item("tensions_set", output(py, flat4(&rec.tensions_set), &[k], &[M])?)?;
    d.set_item("lengths", output(py, flat4(&rec.lengths), &[k], &[M])?)?;
    let mask = |f: fn(&Flags) -> u32| -> Vec<bool> {
        rec.flags
            .iter()
            .flat_map(|x| {
                let b = f(x);
                (0..M).map(move |i| b >> i & 1 == 1)
            })
            .collect()
    };
    let each = |f: fn(&Flags) -> bool| -> Vec<bool> { rec.flags.iter().map(f).collect() };
    d.set_item("slack", output(py, mask(|f| f.slack), &[k], &[M])?)?;
    d.set_item("over_tension", output(py, mask(|f| f.over_tension), &[k], &[M])?)?;
    d.set_item("saturated", output(py, mask(|f| f.saturated), &[k], &[M])?)?;
    d.set_item("infeasible", output(py, each(|f| f.infeasible), &[], &[k])?)?;
    d.set_item("pose_saturated", output(py, each(|f| f.pose_saturated), &[], &[k])?)?;
    d.set_item("tracking", output(py, each(|f| f.tracking), &[], &[k])?)?;
    let (outcome, reason) = outcome_parts(rec.outcome);
    d.set_item("outcome", outcome)?;
    d.set_item("stop_reason", reason)?;
    let s = PyDict::new(py);
    let m = &r.summary;
    s.set_item("samples", m.samples)?;
    s.set_item("max_error", m.max_error)?;
    s.set_item("rms_error", m.rms_error)?;
    s.set_item("tension_min", m.tension_min)?;
    s.set_item("tension_max", m.tension_max)?;
    s.set_item("tension_error_max", m.tension_error_max)?;
    s.set_item("tension_error_rms", m.tension_error_rms)?;
    s.set_item("slack_samples", m.slack_samples)?;
    s.set_item("over_tension_samples", m.over_tension_samples)?;
    s.set_item("infeasible_samples", m.infeasible_samples)?;
    s.set_item("saturated_samples", m.saturated_samples)?;
    d.set_item("summary", s)?;
    Ok(d)
}

/// Simulates the closed loop on `cdpr_sim`'s physical plant of any supported robot (elastic cables,
/// servos with their own position loops, stiction and gear friction, table friction or gravity,
/// model errors, a random disturbance below `disturbance` N) along `trajectory` (a `cdpr.Path`,
/// default the seed circle for the seed's type, else the robot's own default circle,
/// timed by an S-curve under `speed`, `acceleration`, `jerk`), through the one control cycle: tension
/// estimates from the servo loads, pose from the encoders, supervision, the controller, with a
/// controlled stop and hold on a safety trigger. `control`: 'position', 'tension', 'hybrid', or a list
/// of them ('all' for the three). Returns for one controller a dict of arrays (time, progress (m along
/// the path), plan_index, phase, pose_set, pose (true), pose_est, error (true - set, x y, m), tensions
/// (true), tensions_est, tensions_set, lengths, slack, over_tension, saturated, infeasible,
/// pose_saturated, tracking, outcome, stop_reason, summary); for several, a dict of such dicts by name.
/// `ideal` removes the model errors; `calibrate` fits the tension sensors by static holds with known
/// weights first, as on the real robot (default for the seed's type, which alone runs it; else the
/// nominal calibration). Every controller meets the same
/// plant and disturbances. Keyword gains: the controller's, and the cycle's tension_filter, servo_lag,
/// mass, inertia, slack_tension, grace, over_tension_factor, tracking_limit, stop_decel.
#[pyfunction]
#[pyo3(signature = (robot, trajectory = None, control = None, disturbance = 2.0, seed = 0, period = 1e-3,
    speed = 0.06, acceleration = 0.2, jerk = 2.0, ideal = false, calibrate = None, **gains))]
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
    calibrate: Option<bool>,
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
    check_period(period)?;
    if !(disturbance >= 0.0 && disturbance.is_finite()) {
        return Err(Error::input(format!("disturbance {disturbance} N must be finite and non-negative")).into());
    }
    let mut config = CycleConfig::new(ControlKind::Hybrid, period);
    let mut runner = SessionConfig::default();
    apply_cycle_gains(&mut config, &mut runner, gains)?;
    let mut plant = if ideal { PlantConfig::ideal() } else { PlantConfig::seed() };
    plant.disturbance = disturbance;
    plant.seed = seed;
    // The seed's circle for the seed's type; any other robot's own default circle
    // (`cdpr_core::trajectory::plan::default_circle`).
    let path = match trajectory {
        Some(p) => p,
        None => match robot.inner() {
            AnyRobot::PlanarPose4(_) => PyPath::seed_circle_spec(),
            other => {
                let (centre, radius, z) =
                    cdpr_core::with_any_robot!(other, r => cdpr_core::trajectory::plan::default_circle(r));
                PyPath {
                    spec: trajectory::PathSpec::Circle {
                        centre,
                        radius,
                        start: 0.0,
                        direction: 1,
                        laps: 1.0,
                        phi: 0.0,
                        z,
                    },
                }
            }
        },
    };
    let timing = Timing {
        kind: cdpr_core::trajectory::ProfileKind::SCurve,
        limits: cdpr_core::trajectory::MotionLimits { speed, acceleration, jerk },
        period,
        cable_speed_max: None,
    };
    let seed_type = matches!(robot.inner(), AnyRobot::PlanarPose4(_)) && robot.gravity_platform().is_none();
    if calibrate == Some(true) && !seed_type {
        return Err(seed_type_only("simulate's calibrate=True (the load calibration)", robot.inner()).into());
    }
    let setup = Setup { kinds: &kinds, config, runner, plant, seed_type, calibrate: calibrate.unwrap_or(seed_type) };
    let dicts = cdpr_core::with_any_robot!(robot.inner(), r => simulate_typed(py, r, robot, &path, &timing, &setup))?;
    let mut dicts = dicts;
    if control.is_some_and(|c| c.is_instance_of::<PyString>() && c.extract::<String>().is_ok_and(|s| s != "all")) {
        return Ok(dicts.remove(0).into_any());
    }
    let all = PyDict::new(py);
    for (name, d) in names.iter().zip(dicts) {
        all.set_item(name, d)?;
    }
    Ok(all.into_any())
}

/// What every controller of one `simulate` call shares.
struct Setup<'a> {
    kinds: &'a [ControlKind],
    config: CycleConfig,
    runner: SessionConfig,
    plant: PlantConfig,
    /// Planar pose, 4 cables, on a table: the seed plant's platform and the load calibration apply.
    seed_type: bool,
    calibrate: bool,
}

/// `simulate` on `r`, of any type: the plan along `path`, then every controller on its own plant.
/// The seed's type keeps the seed plant's platform and may calibrate its sensors first; any other
/// type's plant carries the file's platform (15 % heavier, 25 % more inertia, its gravity) and its
/// cycle plans with the file's platform.
fn simulate_typed<'py, P: MotionPattern<N>, const N: usize, const M: usize>(
    py: Python<'py>,
    r: &Robot<P, N, M>,
    robot: &PyRobot,
    path: &PyPath,
    timing: &Timing,
    setup: &Setup<'_>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let samples = trajectory::sample(r, &path.spec, timing)?;
    let vn = |v: &[f64], i: usize| SVector::<f64, N>::from_column_slice(&v[N * i..N * i + N]);
    let mut plan = SampledPlan::new(timing.period);
    plan.push(
        "path",
        (0..samples.t.len()).map(|i| PlanSample {
            pose: vn(&samples.poses, i),
            velocity: vn(&samples.velocities, i),
            acceleration: vn(&samples.accelerations, i),
        }),
    );
    let (mut config, mut plant) = (setup.config, setup.plant);
    if !setup.seed_type {
        config.platform = robot.platform_or_table::<P, N>(config.platform.mass);
        plant = plant.on_platform(&config.platform);
    }
    let inner = robot.inner();
    let calibrate = setup.calibrate;
    let runs = py.allow_threads(|| -> Result<Vec<Result<Run<M, N>, Error>>, Error> {
        // One sensor for every controller: calibrated once on the plant (the seed's type), or nominal.
        let sensor = match (calibrate, inner) {
            (true, AnyRobot::PlanarPose4(seed)) if M == 4 => {
                let s =
                    cdpr_sim::scenario::calibrate(seed, &plant).map_err(|e| Error::input(format!("simulate: {e}")))?;
                TensionSensor { servos: core::array::from_fn(|i| s.servos[i]) }
            }
            _ => TensionSensor::nominal(r),
        };
        // The controllers are independent runs: one thread each.
        std::thread::scope(|s| {
            let handles: Vec<_> = setup
                .kinds
                .iter()
                .map(|&k| {
                    let (plan, runner, plant) = (&plan, &setup.runner, &plant);
                    let config = CycleConfig { control: ControlConfig { kind: k, ..config.control }, ..config };
                    s.spawn(move || run_one(r, plan, &config, runner, plant, sensor))
                })
                .collect();
            Ok(handles.into_iter().map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))).collect())
        })
    })?;
    runs.into_iter().map(|run| run_dict(py, run?, &samples.s)).collect()
}
