//! `cdpr.Robot`: a thin, immutable handle over a core robot, plus `cdpr.WrenchBox`.
//!
//! The core's robot is generic over motion pattern and cable count; the core's [`AnyRobot`] lists
//! every supported type (`cdpr_core::any_robot`) and [`with_robot!`] runs generic code on whichever
//! one a handle holds. A handle also keeps the file's platform: with gravity, the statics balance its
//! weight as well as the wrench given.

use std::path::PathBuf;

use cdpr_core::MotionPattern;
use cdpr_core::description::{Description, DescriptionError as CoreDescriptionError, PlatformDescription};
use cdpr_core::fk::FkSettings;
use cdpr_core::platform::Platform;
use cdpr_core::tension::{Choice, DykstraSettings};
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};

use crate::arrays::{Rows, Shared, field, float_array, output, shape_str};
use crate::batch::{self, BoxSpec, Reference, Solver};
use crate::errors::Error;
use crate::results::{Feasibility, FkResult, StiffnessResult, TensionResult, TrajectorySamples, WorkspaceMap};
use crate::trajectory::{self, PyPath, Timing};

pub use cdpr_core::any_robot::AnyRobot;

/// Runs `$body` with `$r` bound to the concrete robot inside `$any` (the core's dispatch over every
/// supported robot type).
macro_rules! with_robot {
    ($any:expr, $r:ident => $body:expr) => {
        cdpr_core::with_any_robot!($any, $r => $body)
    };
}

/// The error with the file's name, for descriptions read from a file.
fn named(mut e: CoreDescriptionError, p: &std::path::Path) -> CoreDescriptionError {
    match &mut e {
        CoreDescriptionError::Io { .. } => {}
        CoreDescriptionError::Parse { path, .. }
        | CoreDescriptionError::Missing { path, .. }
        | CoreDescriptionError::Dimension { path, .. }
        | CoreDescriptionError::Shape { path, .. }
        | CoreDescriptionError::Invalid { path, .. }
        | CoreDescriptionError::Model { path, .. } => *path = Some(p.display().to_string()),
    }
    e
}

/// The robot a description describes, and its platform, if its type is supported (the core says why
/// not).
fn from_description(desc: &Description, path: Option<&std::path::Path>) -> Result<(AnyRobot, Option<Platform>), Error> {
    let with_path = |e: CoreDescriptionError| {
        Error::Description(match path {
            Some(p) => named(e, p),
            None => e,
        })
    };
    let robot = AnyRobot::build(desc).map_err(with_path)?;
    let platform = with_robot!(&robot, r => platform_of(r, desc)).map_err(with_path)?;
    Ok((robot, platform))
}

/// The file's `[platform]` for robot `r`'s pattern.
fn platform_of<P: MotionPattern<N>, const N: usize, const M: usize>(
    _: &cdpr_core::Robot<P, N, M>,
    desc: &Description,
) -> Result<Option<Platform>, CoreDescriptionError> {
    desc.platform_model::<P, N>()
}

fn kind(robot: &AnyRobot) -> (&'static str, usize, usize) {
    let t = robot.robot_type();
    (t.pattern, t.dof, t.cables)
}

fn parse_choice(choice: &str) -> Result<Choice, Error> {
    match choice {
        "clamped_closed_form" => Ok(Choice::ClampedClosedForm),
        "min_norm" => Ok(Choice::MinNorm),
        "midpoint" => Ok(Choice::Midpoint),
        other => Err(Error::input(format!(
            "unknown choice '{other}'; expected one of clamped_closed_form, min_norm, midpoint"
        ))),
    }
}

fn parse_reference(reference: Option<&Bound<'_, PyAny>>, m: usize) -> Result<Reference, PyErr> {
    let Some(r) = reference.filter(|r| !r.is_none()) else {
        return Ok(Reference::Default);
    };
    if let Ok(s) = r.downcast::<PyString>() {
        return match s.extract::<String>()?.as_str() {
            "mean" => Ok(Reference::Mean),
            "zero" => Ok(Reference::Zero),
            other => {
                Err(Error::input(format!("unknown reference '{other}'; expected 'mean', 'zero' or {m} tensions"))
                    .into())
            }
        };
    }
    let a = float_array(r, "reference")?;
    if a.shape() != [m] {
        return Err(Error::input(format!("reference must have shape ({m},), got {}", shape_str(a.shape()))).into());
    }
    let v = a.as_slice().unwrap_or(&[]).to_vec();
    if !v.iter().all(|x| x.is_finite()) {
        return Err(Error::input("reference contains NaN or infinity").into());
    }
    Ok(Reference::Given(v))
}

fn parse_solver(
    method: &str,
    choice: &str,
    reference: Option<&Bound<'_, PyAny>>,
    tolerance: f64,
    max_iterations: u32,
    m: usize,
) -> Result<Solver, PyErr> {
    let choice = parse_choice(choice)?;
    let reference = parse_reference(reference, m)?;
    if reference != Reference::Default && !matches!(method, "dykstra" | "qp") {
        return Err(Error::input(format!("reference applies to the dykstra and qp methods, not to {method}")).into());
    }
    Ok(match method {
        "closed_form" => Solver::ClosedForm,
        "improved_closed_form" => Solver::ImprovedClosedForm,
        "exact" => Solver::Exact(choice),
        "dykstra" => {
            if tolerance.is_nan() || tolerance <= 0.0 || max_iterations == 0 {
                return Err(Error::input("dykstra needs tolerance > 0 and max_iterations >= 1").into());
            }
            Solver::Dykstra { reference, settings: DykstraSettings { tolerance, max_sweeps: max_iterations } }
        }
        "qp" => Solver::Qp { reference },
        other => {
            return Err(Error::input(format!(
                "unknown method '{other}'; expected one of closed_form, improved_closed_form, exact, dykstra, qp"
            ))
            .into());
        }
    })
}

/// A required set of wrenches on the platform: an axis-aligned box (N on force axes, N m on moment
/// axes), resolved against a robot's degrees of freedom when used.
#[pyclass(frozen, module = "cdpr", name = "WrenchBox")]
#[derive(Clone)]
pub struct PyWrenchBox {
    pub spec: BoxSpec,
}

#[pymethods]
impl PyWrenchBox {
    /// A box with corners `lower` and `upper` (one value per degree of freedom, N and N m).
    #[new]
    fn new(lower: &Bound<'_, PyAny>, upper: &Bound<'_, PyAny>) -> PyResult<Self> {
        let lo = float_array(lower, "lower")?;
        let hi = float_array(upper, "upper")?;
        if lo.ndim() != 1 || lo.shape() != hi.shape() {
            return Err(Error::input(format!(
                "lower and upper must be 1-d and of equal shape, got {} and {}",
                shape_str(lo.shape()),
                shape_str(hi.shape())
            ))
            .into());
        }
        let (lo, hi) = (lo.as_slice().unwrap_or(&[]).to_vec(), hi.as_slice().unwrap_or(&[]).to_vec());
        if !lo.iter().chain(&hi).all(|x| x.is_finite()) || lo.iter().zip(&hi).any(|(a, b)| a > b) {
            return Err(Error::input("wrench box corners must be finite with lower <= upper").into());
        }
        Ok(PyWrenchBox { spec: BoxSpec::Bounds { lower: lo, upper: hi } })
    }

    /// +-`force` (N) on every force axis and +-`moment` (N m) on every moment axis.
    #[staticmethod]
    #[pyo3(signature = (force, moment = 0.0))]
    fn symmetric(force: f64, moment: f64) -> PyResult<Self> {
        if !(force >= 0.0 && moment >= 0.0 && force.is_finite() && moment.is_finite()) {
            return Err(
                Error::input(format!("force and moment must be finite and >= 0, got {force} and {moment}")).into()
            );
        }
        Ok(PyWrenchBox { spec: BoxSpec::Symmetric { force, moment } })
    }

    /// A single wrench (one value per degree of freedom).
    #[staticmethod]
    fn point(wrench: &Bound<'_, PyAny>) -> PyResult<Self> {
        Self::new(wrench, wrench)
    }

    fn __repr__(&self) -> String {
        match &self.spec {
            BoxSpec::Symmetric { force, moment } => format!("WrenchBox.symmetric(force={force}, moment={moment})"),
            BoxSpec::Bounds { lower, upper } => format!("WrenchBox(lower={lower:?}, upper={upper:?})"),
        }
    }
}

fn resolve_box<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    _: &cdpr_core::Robot<P, N, M>,
    b: Option<&PyWrenchBox>,
) -> Result<cdpr_core::workspace::WrenchBox<N>, Error> {
    match b {
        None => Ok(cdpr_core::workspace::WrenchBox::point(nalgebra::SVector::zeros())),
        Some(b) => b.spec.resolve::<P, N>().ok_or_else(|| {
            Error::input(format!("the wrench box must have {N} values per corner for a {} robot", P::NAME))
        }),
    }
}

/// A cable robot: immutable geometry, limits and winches. SI units: m, N, N m, rad.
#[pyclass(frozen, module = "cdpr", name = "Robot")]
pub struct PyRobot {
    inner: AnyRobot,
    name: Option<String>,
    /// The file's `[platform]`: as written (for `to_toml`) and checked against the pattern.
    platform: Option<(PlatformDescription, Platform)>,
}

fn vec_field<P: MotionPattern<N>, const N: usize, const M: usize>(
    r: &cdpr_core::Robot<P, N, M>,
    f: impl Fn(&cdpr_core::Cable) -> f64,
) -> Vec<f64> {
    r.cables().iter().map(f).collect()
}

impl PyRobot {
    /// A handle over `inner`, named `name` (its description's name, used by `to_toml`), with the
    /// platform of `like` (a robot it was fitted from).
    pub fn from_parts(inner: AnyRobot, name: Option<String>, like: &PyRobot) -> Self {
        PyRobot { inner, name, platform: like.platform.clone() }
    }

    /// The platform's weight at each pose, when the file gives gravity and `weight` is asked for.
    fn weight(&self, weight: bool) -> Option<&Platform> {
        self.platform.as_ref().map(|(_, p)| p).filter(|p| weight && p.has_gravity())
    }

    /// The file's platform, else `mass` (kg) on a table, turning (where the pattern turns) like the
    /// seed's plate scaled to it: what a controller plans with and a simulated plant is built on.
    pub fn platform_or_table<P: MotionPattern<N>, const N: usize>(&self, mass: f64) -> Platform {
        self.platform.as_ref().map(|(_, p)| *p).unwrap_or_else(|| {
            let turns = P::AXES.iter().any(|&a| a >= 3);
            let inertia =
                if turns { mass * cdpr_core::seed::PLATFORM_INERTIA / cdpr_core::seed::PLATFORM_MASS } else { 0.0 };
            Platform::on_table(mass, inertia)
        })
    }

    /// The file's platform, when it gives gravity (its weight is then part of the statics).
    pub fn gravity_platform(&self) -> Option<Platform> {
        self.weight(true).copied()
    }

    /// The robot inside.
    pub fn inner(&self) -> &AnyRobot {
        &self.inner
    }

    /// The name from the description, if any.
    pub fn name_str(&self) -> Option<&str> {
        self.name.as_deref()
    }
}

#[pymethods]
impl PyRobot {
    /// The seed paper's robot with the crossed wiring that keeps its circle wrench-closure.
    #[staticmethod]
    fn seed() -> Self {
        PyRobot { inner: AnyRobot::PlanarPose4(cdpr_core::seed::robot()), name: Some("seed".into()), platform: None }
    }

    /// The seed paper's robot with Table 3's wiring taken literally (loses wrench closure on part
    /// of the circle).
    #[staticmethod]
    fn seed_literal() -> Self {
        PyRobot {
            inner: AnyRobot::PlanarPose4(cdpr_core::seed::literal()),
            name: Some("seed-literal".into()),
            platform: None,
        }
    }

    /// A robot from a TOML description: a path (str or os.PathLike) or the TOML text itself. A str
    /// is taken as TOML text when it contains a newline or '=', else as a path.
    #[staticmethod]
    fn from_toml(source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = match source.downcast::<PyString>() {
            Ok(s) => {
                let s: String = s.extract()?;
                (s.contains('\n') || s.contains('=')).then(|| s.to_string())
            }
            Err(_) => None,
        };
        let (desc, path) = match text {
            Some(t) => (Description::from_toml(&t).map_err(Error::from)?, None),
            None => {
                let path: PathBuf = source.extract().map_err(|_| {
                    Error::input(format!(
                        "from_toml takes a path or TOML text, got {}",
                        source.get_type().name().map(|n| n.to_string()).unwrap_or_default()
                    ))
                })?;
                (Description::from_path(&path).map_err(Error::from)?, Some(path))
            }
        };
        let (inner, platform) = from_description(&desc, path.as_deref())?;
        let platform = desc.platform.clone().zip(platform);
        Ok(PyRobot { inner, name: desc.name.clone(), platform })
    }

    /// The robot's TOML description (the format `from_toml` reads; lengths in mm as the keys say).
    fn to_toml(&self) -> String {
        let name = self.name.as_deref().unwrap_or("robot");
        let mut d = with_robot!(&self.inner, r => Description::of(r, name));
        d.platform = self.platform.as_ref().map(|(p, _)| p.clone());
        d.to_toml()
    }

    fn __repr__(&self) -> String {
        let (pattern, _, m) = kind(&self.inner);
        match &self.name {
            Some(n) => format!("Robot(name='{n}', pattern='{pattern}', cables={m})"),
            None => format!("Robot(pattern='{pattern}', cables={m})"),
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.downcast::<PyRobot>().is_ok_and(|o| o.get().inner == self.inner)
    }

    /// Pickling goes through the TOML description.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((slf.get_type().getattr("from_toml")?, (slf.get().to_toml(),)))
    }

    /// The name from the description, if any.
    #[getter]
    fn name(&self) -> Option<String> {
        self.name.clone()
    }

    /// Motion pattern, e.g. 'planar-pose'.
    #[getter]
    fn pattern(&self) -> &'static str {
        kind(&self.inner).0
    }

    /// Degrees of freedom n (3 for a planar pose (x, y, phi)).
    #[getter]
    fn dof(&self) -> usize {
        kind(&self.inner).1
    }

    /// Number of cables m.
    #[getter]
    fn cable_count(&self) -> usize {
        kind(&self.inner).2
    }

    /// Redundancy r = m - n.
    #[getter]
    fn redundancy(&self) -> usize {
        let (_, n, m) = kind(&self.inner);
        m - n
    }

    /// Anchors a_i (cable exit points), world frame, m, shape (m, 3).
    #[getter]
    fn anchors(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let m = self.cable_count();
        let v = with_robot!(&self.inner, r => r.cables().iter().flat_map(|c| c.anchor.iter().copied().collect::<Vec<_>>()).collect());
        output(py, v, &[m], &[3])
    }

    /// Attachments b_i, platform frame, m, shape (m, 3).
    #[getter]
    fn attachments(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let m = self.cable_count();
        let v = with_robot!(&self.inner, r => r.cables().iter().flat_map(|c| c.attachment.iter().copied().collect::<Vec<_>>()).collect());
        output(py, v, &[m], &[3])
    }

    /// Smallest allowed tension per cable, N, shape (m,).
    #[getter]
    fn f_min(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => vec_field(r, |c| c.f_min));
        output(py, v, &[], &[self.cable_count()])
    }

    /// Largest allowed tension per cable, N, shape (m,).
    #[getter]
    fn f_max(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => vec_field(r, |c| c.f_max));
        output(py, v, &[], &[self.cable_count()])
    }

    /// Shortest allowed cable length, m, shape (m,).
    #[getter]
    fn length_min(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => vec_field(r, |c| c.length_min));
        output(py, v, &[], &[self.cable_count()])
    }

    /// Longest allowed cable length, m, shape (m,).
    #[getter]
    fn length_max(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => vec_field(r, |c| c.length_max));
        output(py, v, &[], &[self.cable_count()])
    }

    /// Axial stiffness EA per cable, N (a cable's stiffness is EA / L), shape (m,).
    #[getter]
    fn axial_stiffness(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => vec_field(r, |c| c.ea));
        output(py, v, &[], &[self.cable_count()])
    }

    /// Cable length per winch step, m, shape (m,).
    #[getter]
    fn length_per_step(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => vec_field(r, |c| c.winch.length_per_step()));
        output(py, v, &[], &[self.cable_count()])
    }

    /// Lower corner of the frame (the anchors' bounding box), m, shape (3,).
    #[getter]
    fn frame_min(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => r.frame_min().iter().copied().collect());
        output(py, v, &[], &[3])
    }

    /// Upper corner of the frame, m, shape (3,).
    #[getter]
    fn frame_max(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v = with_robot!(&self.inner, r => r.frame_max().iter().copied().collect());
        output(py, v, &[], &[3])
    }

    /// Length, m, that turns moments into forces in margins (the platform's reach).
    #[getter]
    fn characteristic_length(&self) -> f64 {
        with_robot!(&self.inner, r => r.characteristic_length())
    }

    /// The winch of every cable as a dict (SI units: m; steps per servo revolution; direction +-1).
    #[getter]
    fn winches<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        let winches: Vec<cdpr_core::Winch> =
            with_robot!(&self.inner, r => r.cables().iter().map(|c| c.winch).collect());
        for w in winches {
            let d = PyDict::new(py);
            d.set_item("drum_diameter", w.drum_diameter)?;
            d.set_item("cable_diameter", w.cable_diameter)?;
            d.set_item("pitch", w.pitch)?;
            d.set_item("steps_per_rev", w.steps_per_rev)?;
            d.set_item("gear_ratio", w.gear_ratio)?;
            d.set_item("direction", w.direction)?;
            d.set_item("zero_offset", w.zero_offset)?;
            d.set_item("reference_length", w.reference_length)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The frame centre with zero orientation (the default forward-kinematics guess), shape (dof,).
    #[getter]
    fn centre_pose(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let v: Vec<f64> = with_robot!(&self.inner, r => r.centre_pose().iter().copied().collect());
        output(py, v, &[], &[self.dof()])
    }

    /// Cable lengths (m) for poses of shape (N, dof): shape (N, m).
    fn inverse_kinematics(&self, py: Python<'_>, poses: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let (_, n, m) = kind(&self.inner);
        let rows = Rows::new(poses, "poses", n)?;
        let data = rows.data();
        let out = with_robot!(&self.inner, r => py.allow_threads(|| batch::inverse_kinematics(r, data)));
        output(py, out.map_err(|e| rows.row_error(e))?, &rows.batch, &[m])
    }

    /// Structure matrices A = C^T (column i = [t_i ; (R b_i) x t_i] on the pattern's axes) for poses
    /// (N, dof): shape (N, dof, m). Statics: A f + w = 0.
    fn structure_matrix(&self, py: Python<'_>, poses: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let (_, n, m) = kind(&self.inner);
        let rows = Rows::new(poses, "poses", n)?;
        let data = rows.data();
        let out = with_robot!(&self.inner, r => py.allow_threads(|| batch::structure_matrix(r, data)));
        output(py, out.map_err(|e| rows.row_error(e))?, &rows.batch, &[n, m])
    }

    /// Cable speeds dL/dt (m/s) for poses (N, dof) moving at pose rates (dof,) or (N, dof).
    fn cable_speeds(
        &self,
        py: Python<'_>,
        poses: &Bound<'_, PyAny>,
        pose_rates: &Bound<'_, PyAny>,
    ) -> PyResult<Py<PyAny>> {
        let (_, n, m) = kind(&self.inner);
        let rows = Rows::new(poses, "poses", n)?;
        let rates = Shared::new(Some(pose_rates), "pose_rates", n, &rows.batch)?;
        let (data, rates) = (rows.data(), rates.per_pose());
        let out = with_robot!(&self.inner, r => py.allow_threads(|| batch::cable_speeds(r, data, rates)));
        output(py, out.map_err(|e| rows.row_error(e))?, &rows.batch, &[m])
    }

    /// Poses from cable lengths (N, m) by Levenberg-Marquardt. `guess`: (dof,) or (N, dof); by
    /// default the frame centre. With `warm_start` each set starts from the previous answer (for
    /// trajectories; runs on one thread).
    #[pyo3(signature = (lengths, guess = None, warm_start = false, max_iterations = 60))]
    fn forward_kinematics(
        &self,
        py: Python<'_>,
        lengths: &Bound<'_, PyAny>,
        guess: Option<&Bound<'_, PyAny>>,
        warm_start: bool,
        max_iterations: u32,
    ) -> PyResult<FkResult> {
        let (_, n, m) = kind(&self.inner);
        let rows = Rows::new(lengths, "lengths", m)?;
        let guess = Shared::new(guess, "guess", n, &rows.batch)?;
        let settings = FkSettings { max_iterations, ..FkSettings::default() };
        let (data, g) = (rows.data(), guess.per_pose());
        let out = with_robot!(&self.inner, r => py.allow_threads(|| {
            batch::forward_kinematics(r, data, g, warm_start, &settings).map(|rows| {
                let poses: Vec<f64> = rows.iter().flat_map(|x| x.pose).collect();
                let rest: Vec<(f64, u32, bool)> = rows.iter().map(|x| (x.residual, x.iterations, x.converged)).collect();
                (poses, rest)
            })
        }));
        let (poses, rest) = out.map_err(|e| rows.row_error(e))?;
        let b = &rows.batch;
        Ok(FkResult {
            poses: output(py, poses, b, &[n])?,
            residual: field(py, &rest, b, &[], |x| [x.0])?,
            iterations: field(py, &rest, b, &[], |x| [x.1])?,
            converged: field(py, &rest, b, &[], |x| [x.2])?,
            count: rest.len(),
            converged_count: rest.iter().filter(|x| x.2).count(),
        })
    }

    /// Cable tensions (N) that balance `wrench` (N, N m; (dof,) or (N, dof); default zero) at poses
    /// (N, dof), by `method`: closed_form, improved_closed_form, exact (redundancy one; `choice`
    /// clamped_closed_form | min_norm | midpoint), dykstra or qp (towards `reference`: 'mean',
    /// 'zero' or m tensions; by default the mean for dykstra, zero for qp). `tolerance` (N) and
    /// `max_iterations` (sweeps) apply to dykstra. Infeasible poses are not errors: see `status`.
    /// When the file gives gravity the platform's weight is balanced too (`weight=False`: the bare
    /// statics of `wrench`).
    #[pyo3(signature = (poses, wrench = None, method = "closed_form", choice = "clamped_closed_form", reference = None, tolerance = 1e-7, max_iterations = 2000, weight = true))]
    #[allow(clippy::too_many_arguments)]
    fn tensions(
        &self,
        py: Python<'_>,
        poses: &Bound<'_, PyAny>,
        wrench: Option<&Bound<'_, PyAny>>,
        method: &str,
        choice: &str,
        reference: Option<&Bound<'_, PyAny>>,
        tolerance: f64,
        max_iterations: u32,
        weight: bool,
    ) -> PyResult<TensionResult> {
        let (_, n, m) = kind(&self.inner);
        let solver = parse_solver(method, choice, reference, tolerance, max_iterations, m)?;
        let rows = Rows::new(poses, "poses", n)?;
        let wrench = Shared::new(wrench, "wrench", n, &rows.batch)?;
        let (data, w) = (rows.data(), wrench.per_pose());
        let b = rows.batch.clone();
        let g = self.weight(weight);
        with_robot!(&self.inner, r => {
            let out = py.allow_threads(|| batch::tensions(r, data, w, g, &solver)).map_err(|e| rows.row_error(e))?;
            let count = out.status.len();
            let feasible: Vec<bool> = out.status.iter().map(|&s| s == 0).collect();
            let feasible_count = feasible.iter().filter(|&&f| f).count();
            Ok(TensionResult {
                tensions: output(py, out.tensions.into_flattened(), &b, &[m])?,
                status: output(py, out.status, &b, &[])?,
                reason: output(py, out.reason, &b, &[])?,
                cable: output(py, out.cable, &b, &[])?,
                feasible: output(py, feasible, &b, &[])?,
                residual: output(py, out.residual, &b, &[])?,
                margin: output(py, out.margin, &b, &[])?,
                iterations: output(py, out.iterations, &b, &[])?,
                method: method.to_string(),
                count,
                feasible_count,
            })
        })
    }

    /// Wrench feasibility at poses (N, dof) for a `cdpr.WrenchBox` of required wrenches (default:
    /// the zero wrench only), by the exact zonotope facet test; with gravity in the file, each
    /// required wrench plus the platform's weight (`weight=False`: without).
    #[pyo3(signature = (poses, wrench_box = None, weight = true))]
    fn wrench_feasible(
        &self,
        py: Python<'_>,
        poses: &Bound<'_, PyAny>,
        wrench_box: Option<PyWrenchBox>,
        weight: bool,
    ) -> PyResult<Feasibility> {
        let (_, n, _) = kind(&self.inner);
        let rows = Rows::new(poses, "poses", n)?;
        let data = rows.data();
        let b = rows.batch.clone();
        let out = with_robot!(&self.inner, r => {
            let required = resolve_box(r, wrench_box.as_ref())?;
            let g = self.weight(weight);
            py.allow_threads(|| batch::wrench_feasible(r, data, &required, g)).map_err(|e| rows.row_error(e))?
        });
        Ok(Feasibility {
            feasible: field(py, &out, &b, &[], |x| [x.feasible])?,
            margin: field(py, &out, &b, &[], |x| [x.margin])?,
            closure: field(py, &out, &b, &[], |x| [x.closure])?,
            tension_factor: field(py, &out, &b, &[], |x| [x.tension_factor])?,
            count: out.len(),
            feasible_count: out.iter().filter(|x| x.feasible).count(),
        })
    }

    /// Wrench-feasibility map over the grid x (nx,) by y (ny,) (m) at orientation `phi` (rad):
    /// maps of shape (ny, nx), as numpy.meshgrid(x, y) lays them out; the platform's weight counts
    /// as in `wrench_feasible`. Planar robots only.
    #[pyo3(signature = (x, y, phi = 0.0, wrench_box = None, weight = true))]
    #[allow(clippy::too_many_arguments)]
    fn workspace(
        &self,
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        phi: f64,
        wrench_box: Option<PyWrenchBox>,
        weight: bool,
    ) -> PyResult<WorkspaceMap> {
        let xa = float_array(x, "x")?;
        let ya = float_array(y, "y")?;
        for (a, name) in [(&xa, "x"), (&ya, "y")] {
            if a.ndim() != 1 || !a.as_slice().unwrap_or(&[]).iter().all(|v| v.is_finite()) {
                return Err(Error::input(format!(
                    "{name} must be a 1-d array of finite coordinates, got shape {}",
                    shape_str(a.shape())
                ))
                .into());
            }
        }
        if !phi.is_finite() {
            return Err(Error::input("phi must be finite").into());
        }
        let (xs, ys) = (xa.as_slice().unwrap_or(&[]), ya.as_slice().unwrap_or(&[]));
        let (nx, ny) = (xs.len(), ys.len());
        // 16 million cells is a 4000 x 4000 map, some 1.5 GB of results: beyond it, a mistake.
        if nx.checked_mul(ny).is_none_or(|n| n > 16_000_000) {
            return Err(Error::input(format!("a {nx} x {ny} grid is too large: at most 16 million cells")).into());
        }
        let out = with_robot!(&self.inner, r => {
            let required = resolve_box(r, wrench_box.as_ref())?;
            let g = self.weight(weight);
            py.allow_threads(|| batch::workspace_map(r, xs, ys, phi, &required, g))
        })
        .ok_or_else(|| Error::input(format!("workspace maps need a planar robot, not {}", self.pattern())))?;
        let feasible = out.iter().filter(|x| x.feasible).count();
        Ok(WorkspaceMap {
            x: output(py, xs.to_vec(), &[], &[nx])?,
            y: output(py, ys.to_vec(), &[], &[ny])?,
            phi,
            feasible: field(py, &out, &[ny, nx], &[], |x| [x.feasible])?,
            margin: field(py, &out, &[ny, nx], &[], |x| [x.margin])?,
            closure: field(py, &out, &[ny, nx], &[], |x| [x.closure])?,
            tension_factor: field(py, &out, &[ny, nx], &[], |x| [x.tension_factor])?,
            feasible_fraction: feasible as f64 / out.len().max(1) as f64,
            nx,
            ny,
        })
    }

    /// Cartesian stiffness K = K_e + K_g at poses (N, dof) under `tensions` ((m,) or (N, m), N), or
    /// by default under the tensions `method` gives for `wrench` (default zero) and, with gravity in
    /// the file, the platform's weight (`weight=False`: without).
    #[pyo3(signature = (poses, tensions = None, wrench = None, method = "closed_form", weight = true))]
    fn stiffness(
        &self,
        py: Python<'_>,
        poses: &Bound<'_, PyAny>,
        tensions: Option<&Bound<'_, PyAny>>,
        wrench: Option<&Bound<'_, PyAny>>,
        method: &str,
        weight: bool,
    ) -> PyResult<StiffnessResult> {
        let (_, n, m) = kind(&self.inner);
        let solver = parse_solver(method, "clamped_closed_form", None, 1e-7, 2000, m)?;
        let rows = Rows::new(poses, "poses", n)?;
        let given = Shared::new(tensions, "tensions", m, &rows.batch)?;
        let wrench = Shared::new(wrench, "wrench", n, &rows.batch)?;
        let (data, g, w) = (rows.data(), given.per_pose(), wrench.per_pose());
        let b = rows.batch.clone();
        with_robot!(&self.inner, r => {
            let out = py
                .allow_threads(|| batch::stiffness(r, data, g, w, self.weight(weight), &solver))
                .map_err(|e| rows.row_error(e))?;
            let flat = |part: &dyn Fn(usize, usize, usize) -> f64| -> Vec<f64> {
                (0..out.len() * n * n).map(|k| part(k / (n * n), (k / n) % n, k % n)).collect()
            };
            Ok(StiffnessResult {
                elastic: output(py, flat(&|i, a, c| out[i].elastic[a][c]), &b, &[n, n])?,
                geometric: output(py, flat(&|i, a, c| out[i].geometric[a][c]), &b, &[n, n])?,
                total: output(py, flat(&|i, a, c| out[i].elastic[a][c] + out[i].geometric[a][c]), &b, &[n, n])?,
                tensions: field(py, &out, &b, &[m], |x| x.tensions)?,
                count: out.len(),
            })
        })
    }

    /// Times `path` (a `cdpr.Path`) with a rest-to-rest `profile` ('s_curve' or 'trapezoid') under
    /// the path limits `speed` (m/s), `acceleration` (m/s^2) and `jerk` (m/s^3, s_curve only) on
    /// the arc length, slowed further so that no cable exceeds `cable_speed_max` (m/s; a number or
    /// one per cable) when given, and samples it every `period` seconds (plus the end exactly).
    #[pyo3(signature = (path, period, speed, acceleration, jerk = None, profile = "s_curve", cable_speed_max = None))]
    #[allow(clippy::too_many_arguments)]
    fn sample_trajectory(
        &self,
        py: Python<'_>,
        path: PyPath,
        period: f64,
        speed: f64,
        acceleration: f64,
        jerk: Option<f64>,
        profile: &str,
        cable_speed_max: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<TrajectorySamples> {
        let (_, n, m) = kind(&self.inner);
        let kind = trajectory::parse_profile(profile)?;
        if !(period > 0.0 && period.is_finite()) {
            return Err(Error::input(format!("period {period} s must be positive and finite")).into());
        }
        let jerk = match (kind, jerk) {
            (_, Some(j)) => j,
            (cdpr_core::trajectory::ProfileKind::Trapezoid, None) => f64::INFINITY,
            (_, None) => {
                return Err(Error::input("the s_curve profile needs jerk (m/s^3); or use profile='trapezoid'").into());
            }
        };
        let caps = match cable_speed_max.filter(|c| !c.is_none()) {
            None => None,
            Some(c) => {
                let a = float_array(c, "cable_speed_max")?;
                let v = a.as_slice().unwrap_or(&[]).to_vec();
                match v.len() {
                    1 if a.ndim() == 0 => Some(vec![v[0]; m]),
                    k if k == m && a.ndim() == 1 => Some(v),
                    _ => {
                        return Err(Error::input(format!(
                            "cable_speed_max must be a number or have shape ({m},), got {}",
                            shape_str(a.shape())
                        ))
                        .into());
                    }
                }
            }
        };
        let timing = Timing {
            kind,
            limits: cdpr_core::trajectory::MotionLimits { speed, acceleration, jerk },
            period,
            cable_speed_max: caps,
        };
        let spec = path.spec.clone();
        let out = with_robot!(&self.inner, r => py.allow_threads(|| trajectory::sample(r, &spec, &timing)))?;
        let k = out.t.len();
        Ok(TrajectorySamples {
            t: output(py, out.t, &[], &[k])?,
            s: output(py, out.s, &[], &[k])?,
            s_dot: output(py, out.s_dot, &[], &[k])?,
            poses: output(py, out.poses, &[k], &[n])?,
            velocities: output(py, out.velocities, &[k], &[n])?,
            accelerations: output(py, out.accelerations, &[k], &[n])?,
            duration: out.duration,
            speed_cap: out.speed_cap,
            count: k,
        })
    }

    /// Winch steps for cable lengths (N, m), m: whole steps (int32; an error beyond the servo's
    /// multi-turn range) or, with `exact`, unrounded (float64).
    #[pyo3(signature = (lengths, exact = false))]
    fn length_to_steps(&self, py: Python<'_>, lengths: &Bound<'_, PyAny>, exact: bool) -> PyResult<Py<PyAny>> {
        let m = self.cable_count();
        let rows = Rows::new(lengths, "lengths", m)?;
        let data = rows.data();
        if exact {
            let v = with_robot!(&self.inner, r => batch::length_to_steps_exact(r, data));
            return output(py, v, &rows.batch, &[m]);
        }
        let out = with_robot!(&self.inner, r => py.allow_threads(|| batch::length_to_steps(r, data)));
        output(py, out.map_err(|e| rows.row_error(e))?, &rows.batch, &[m])
    }

    /// Cable lengths (m) for winch steps (N, m) (whole or fractional).
    fn steps_to_length(&self, py: Python<'_>, steps: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
        let m = self.cable_count();
        let rows = Rows::new(steps, "steps", m)?;
        if !rows.data().iter().all(|x| x.is_finite()) {
            return Err(Error::input("steps contains NaN or infinity").into());
        }
        let data = rows.data();
        let v = with_robot!(&self.inner, r => batch::steps_to_length(r, data));
        output(py, v, &rows.batch, &[m])
    }
}
