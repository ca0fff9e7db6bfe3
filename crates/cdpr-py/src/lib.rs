//! Python bindings for cdpr (issue 6): the private native module `cdpr._core`, wrapped by the typed
//! package `cdpr` (`python/cdpr/`).
//!
//! numpy arrays in and out; batches of poses are processed with the GIL released and split over the
//! machine's cores. SI units everywhere: m, N, N m, rad; a planar pose is (x, y, phi).
//!
//! Layout: [`robot`] (the `Robot` handle and its methods), [`trajectory`] (paths and sampling),
//! [`control`] (`Controller` and `simulate`), [`calibration`] (`calibration.fit`, the geometry
//! calibration), [`batch`] (the generic batch algorithms, no Python), [`parallel`] (threads),
//! [`arrays`] (dtype and shape checks, conversions), [`results`] (result objects), [`errors`] (the
//! exception classes and the one mapping to them).

use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;

mod arrays;
mod batch;
mod calibration;
mod control;
mod errors;
mod parallel;
mod results;
mod robot;
mod trajectory;

/// Poses on the seed paper's circle (eq. 7) at angles `s` (rad, any shape): shape s.shape + (3,),
/// (x, y, phi) with phi = 0.
#[pyfunction]
fn seed_circle(py: Python<'_>, s: &Bound<'_, PyAny>) -> PyResult<Py<PyAny>> {
    let a = arrays::float_array(s, "s")?;
    let shape = a.shape().to_vec();
    let v: Vec<f64> = a
        .as_slice()
        .unwrap_or(&[])
        .iter()
        .flat_map(|&s| cdpr_core::seed::circle_pose(s).iter().copied().collect::<Vec<_>>())
        .collect();
    arrays::output(py, v, &shape, &[3])
}

#[pymodule]
#[pyo3(name = "_core")]
fn cdpr_core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<robot::PyWrenchBox>()?;
    m.add_class::<results::TensionResult>()?;
    m.add_class::<results::FkResult>()?;
    m.add_class::<results::Feasibility>()?;
    m.add_class::<results::WorkspaceMap>()?;
    m.add_class::<results::StiffnessResult>()?;
    m.add_class::<results::TrajectorySamples>()?;
    m.add_class::<trajectory::PyPath>()?;
    m.add_function(wrap_pyfunction!(seed_circle, m)?)?;
    m.add_function(wrap_pyfunction!(control::simulate, m)?)?;
    m.add_class::<control::PyController>()?;
    m.add_function(wrap_pyfunction!(calibration::calibration_fit, m)?)?;
    m.add("CALIBRATION_DEFAULTS", calibration::defaults(m.py())?)?;
    m.add("STATUS_NAMES", batch::STATUS_NAMES.to_vec())?;
    m.add("REASON_NAMES", batch::REASON_NAMES.to_vec())?;
    m.add("SEED_CIRCLE_RADIUS", cdpr_core::seed::CIRCLE_RADIUS)?;
    m.add("SEED_CIRCLE_CENTRE", cdpr_core::seed::CIRCLE_CENTRE.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
