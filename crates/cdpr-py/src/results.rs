//! Result objects: frozen bundles of numpy arrays, one entry per pose.

use pyo3::prelude::*;

/// Tensions of a batch of poses (see `Robot.tensions`).
#[pyclass(frozen, module = "cdpr", name = "TensionResult")]
pub struct TensionResult {
    /// Tensions, N, shape (..., m).
    #[pyo3(get)]
    pub tensions: Py<PyAny>,
    /// Status code per pose (int8, `cdpr.Status`), shape (...).
    #[pyo3(get)]
    pub status: Py<PyAny>,
    /// Reason code per pose (int8, `cdpr.Reason`), 0 unless infeasible.
    #[pyo3(get)]
    pub reason: Py<PyAny>,
    /// The cable (0-based, int8) the reason names, -1 when none.
    #[pyo3(get)]
    pub cable: Py<PyAny>,
    /// status == FEASIBLE, bool.
    #[pyo3(get)]
    pub feasible: Py<PyAny>,
    /// Equilibrium residual |A f + w| (N and N m mixed, as in A).
    #[pyo3(get)]
    pub residual: Py<PyAny>,
    /// Smallest distance to the tension limits, N; negative when a limit is violated.
    #[pyo3(get)]
    pub margin: Py<PyAny>,
    /// Iterations (sweeps, clamps, solver iterations), uint32.
    #[pyo3(get)]
    pub iterations: Py<PyAny>,
    /// The method used.
    #[pyo3(get)]
    pub method: String,
    pub count: usize,
    pub feasible_count: usize,
}

#[pymethods]
impl TensionResult {
    fn __repr__(&self) -> String {
        format!("TensionResult(method='{}', poses={}, feasible={})", self.method, self.count, self.feasible_count)
    }

    /// `(tensions, status)`, so that `f, status = robot.tensions(poses)` works.
    fn __iter__(slf: &Bound<'_, Self>) -> PyResult<Py<PyAny>> {
        let py = slf.py();
        let me = slf.get();
        let pair = (me.tensions.clone_ref(py), me.status.clone_ref(py)).into_pyobject(py)?;
        Ok(pair.try_iter()?.into_any().unbind())
    }
}

/// Forward kinematics of a batch of length sets (see `Robot.forward_kinematics`).
#[pyclass(frozen, module = "cdpr", name = "FkResult")]
pub struct FkResult {
    /// Pose estimates, shape (..., dof).
    #[pyo3(get)]
    pub poses: Py<PyAny>,
    /// Norm of the length residual at each pose, m.
    #[pyo3(get)]
    pub residual: Py<PyAny>,
    /// Iterations used (uint32).
    #[pyo3(get)]
    pub iterations: Py<PyAny>,
    /// Whether each solve converged (bool).
    #[pyo3(get)]
    pub converged: Py<PyAny>,
    pub count: usize,
    pub converged_count: usize,
}

#[pymethods]
impl FkResult {
    fn __repr__(&self) -> String {
        format!("FkResult(sets={}, converged={})", self.count, self.converged_count)
    }

    /// `(poses, residual, converged)`.
    fn __iter__(slf: &Bound<'_, Self>) -> PyResult<Py<PyAny>> {
        let py = slf.py();
        let me = slf.get();
        let t = (me.poses.clone_ref(py), me.residual.clone_ref(py), me.converged.clone_ref(py)).into_pyobject(py)?;
        Ok(t.try_iter()?.into_any().unbind())
    }
}

/// Wrench feasibility of a batch of poses (see `Robot.wrench_feasible`).
#[pyclass(frozen, module = "cdpr", name = "Feasibility")]
pub struct Feasibility {
    /// Every wrench of the required box can be balanced within the limits (bool).
    #[pyo3(get)]
    pub feasible: Py<PyAny>,
    /// Capacity margin, N (moments divided by the robot's characteristic length); >= 0 iff feasible.
    #[pyo3(get)]
    pub margin: Py<PyAny>,
    /// The pose is wrench-closure (bool).
    #[pyo3(get)]
    pub closure: Py<PyAny>,
    /// Tension factor min h / max h (redundancy one), 0 where not wrench-closure.
    #[pyo3(get)]
    pub tension_factor: Py<PyAny>,
    pub count: usize,
    pub feasible_count: usize,
}

#[pymethods]
impl Feasibility {
    fn __repr__(&self) -> String {
        format!("Feasibility(poses={}, feasible={})", self.count, self.feasible_count)
    }
}

/// A planar workspace map (see `Robot.workspace`); maps have shape (ny, nx), y then x.
#[pyclass(frozen, module = "cdpr", name = "WorkspaceMap")]
pub struct WorkspaceMap {
    /// x coordinates of the columns, m.
    #[pyo3(get)]
    pub x: Py<PyAny>,
    /// y coordinates of the rows, m.
    #[pyo3(get)]
    pub y: Py<PyAny>,
    /// Orientation of the platform, rad.
    #[pyo3(get)]
    pub phi: f64,
    /// Wrench-feasible (bool, (ny, nx)).
    #[pyo3(get)]
    pub feasible: Py<PyAny>,
    /// Capacity margin, N; -inf where the robot cannot be (outside the frame).
    #[pyo3(get)]
    pub margin: Py<PyAny>,
    /// Wrench closure (bool).
    #[pyo3(get)]
    pub closure: Py<PyAny>,
    /// Tension factor.
    #[pyo3(get)]
    pub tension_factor: Py<PyAny>,
    /// Fraction of feasible grid points.
    #[pyo3(get)]
    pub feasible_fraction: f64,
    pub nx: usize,
    pub ny: usize,
}

#[pymethods]
impl WorkspaceMap {
    fn __repr__(&self) -> String {
        format!(
            "WorkspaceMap(nx={}, ny={}, phi={}, feasible_fraction={:.4})",
            self.nx, self.ny, self.phi, self.feasible_fraction
        )
    }
}

/// Cartesian stiffness of a batch of poses (see `Robot.stiffness`).
#[pyclass(frozen, module = "cdpr", name = "StiffnessResult")]
pub struct StiffnessResult {
    /// Elastic part A diag(EA / L) A^T, shape (..., dof, dof) (N/m, N, N m per rad).
    #[pyo3(get)]
    pub elastic: Py<PyAny>,
    /// Geometric part from the tensions turning with the cables, same shape.
    #[pyo3(get)]
    pub geometric: Py<PyAny>,
    /// elastic + geometric.
    #[pyo3(get)]
    pub total: Py<PyAny>,
    /// The tensions used, N, shape (..., m).
    #[pyo3(get)]
    pub tensions: Py<PyAny>,
    pub count: usize,
}

#[pymethods]
impl StiffnessResult {
    fn __repr__(&self) -> String {
        format!("StiffnessResult(poses={})", self.count)
    }
}

/// A sampled trajectory (see `Robot.sample_trajectory`): one row per control period.
#[pyclass(frozen, module = "cdpr", name = "TrajectorySamples")]
pub struct TrajectorySamples {
    /// Sample times, s, shape (K,): 0, T, 2T, ... and the duration exactly.
    #[pyo3(get)]
    pub t: Py<PyAny>,
    /// Arc length along the path, m, shape (K,).
    #[pyo3(get)]
    pub s: Py<PyAny>,
    /// Path speed ds/dt, m/s, shape (K,).
    #[pyo3(get)]
    pub s_dot: Py<PyAny>,
    /// Set-point poses, shape (K, dof).
    #[pyo3(get)]
    pub poses: Py<PyAny>,
    /// Pose rates, shape (K, dof) (m/s, rad/s).
    #[pyo3(get)]
    pub velocities: Py<PyAny>,
    /// Pose accelerations, shape (K, dof).
    #[pyo3(get)]
    pub accelerations: Py<PyAny>,
    /// Total time, s.
    #[pyo3(get)]
    pub duration: f64,
    /// The path speed the motors' limits allow (m/s), when `cable_speed_max` was given.
    #[pyo3(get)]
    pub speed_cap: Option<f64>,
    pub count: usize,
}

#[pymethods]
impl TrajectorySamples {
    fn __repr__(&self) -> String {
        format!("TrajectorySamples(samples={}, duration={:.4} s)", self.count, self.duration)
    }

    /// `(t, poses)`.
    fn __iter__(slf: &Bound<'_, Self>) -> PyResult<Py<PyAny>> {
        let py = slf.py();
        let me = slf.get();
        let pair = (me.t.clone_ref(py), me.poses.clone_ref(py)).into_pyobject(py)?;
        Ok(pair.try_iter()?.into_any().unbind())
    }
}
