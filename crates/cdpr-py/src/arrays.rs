//! numpy at the boundary: array-likes in (checked for dtype and shape, converted to C-contiguous
//! float64 only when they are not already), numpy arrays out.
//!
//! Batches follow numpy's generalised-ufunc convention: an input of shape `(..., W)` is a batch of
//! rows of width `W`, and every output has the same leading shape (`()` for a single row).

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{Element, IntoPyArray, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::batch::{PerPose, RowError};
use crate::errors::Error;

/// A shape as Python prints it: `(5, 2)`, `(3,)`, `()`.
pub fn shape_str(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => format!("({})", shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// Any array-like of real numbers as a C-contiguous float64 array (no copy when it already is one).
pub fn float_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> Result<PyReadonlyArrayDyn<'py, f64>, PyErr> {
    if let Ok(a) = obj.downcast::<PyArrayDyn<f64>>() {
        if a.is_c_contiguous() {
            return a.try_readonly().map_err(|e| Error::input(format!("{name}: {e}")).into());
        }
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj,))
        .map_err(|e| Error::input(format!("{name} must be an array of real numbers: {}", e.value(py))))?;
    let dtype = arr.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        return Err(Error::input(format!("{name} must be real numbers (float64), got dtype {}", dtype.str()?)).into());
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    // Not ascontiguousarray: it turns 0-d arrays into 1-d ones.
    kwargs.set_item("order", "C")?;
    let converted = np.call_method("asarray", (arr,), Some(&kwargs))?;
    let a = converted.downcast_into::<PyArrayDyn<f64>>().map_err(PyErr::from)?;
    a.try_readonly().map_err(|e| Error::input(format!("{name}: {e}")).into())
}

/// A batch of rows of width `width`: shape `(..., width)`.
pub struct Rows<'py> {
    array: PyReadonlyArrayDyn<'py, f64>,
    /// The leading (batch) shape.
    pub batch: Vec<usize>,
    name: String,
}

impl<'py> Rows<'py> {
    /// Reads `obj` as rows of `width` numbers; `what` describes a row in the error message.
    pub fn new(obj: &Bound<'py, PyAny>, name: &str, width: usize) -> Result<Self, PyErr> {
        let array = float_array(obj, name)?;
        let shape = array.shape().to_vec();
        if shape.last() != Some(&width) {
            return Err(Error::input(format!(
                "{name} must have shape (N, {width}) or (..., {width}), got {}",
                shape_str(&shape)
            ))
            .into());
        }
        Ok(Rows { array, batch: shape[..shape.len() - 1].to_vec(), name: name.to_string() })
    }

    /// The numbers, row-major.
    pub fn data(&self) -> &[f64] {
        // float_array returns C-contiguous arrays only.
        self.array.as_slice().unwrap_or(&[])
    }

    /// The error of row `index` (flat), named like `poses[3]` or `poses[1, 2]`.
    pub fn row_error(&self, (index, error): RowError) -> Error {
        Error::Core { context: index_name(&self.name, &self.batch, index), error }
    }
}

/// `name[i, j]` for flat index `index` in a batch of shape `batch`.
pub fn index_name(name: &str, batch: &[usize], index: usize) -> String {
    if batch.is_empty() {
        return name.to_string();
    }
    let mut rest = index;
    let mut idx = vec![0; batch.len()];
    for (k, d) in batch.iter().enumerate().rev() {
        idx[k] = rest % d.max(&1);
        rest /= d.max(&1);
    }
    format!("{name}[{}]", idx.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "))
}

/// An optional input that is one row shared by all poses, `(width,)`, or one row per pose,
/// `batch + (width,)`.
pub struct Shared<'py> {
    array: Option<PyReadonlyArrayDyn<'py, f64>>,
    each: bool,
}

impl<'py> Shared<'py> {
    /// Reads `obj` (None allowed) against the poses' batch shape.
    pub fn new(obj: Option<&Bound<'py, PyAny>>, name: &str, width: usize, batch: &[usize]) -> Result<Self, PyErr> {
        let Some(obj) = obj.filter(|o| !o.is_none()) else {
            return Ok(Shared { array: None, each: false });
        };
        let array = float_array(obj, name)?;
        let shape = array.shape().to_vec();
        let mut per = batch.to_vec();
        per.push(width);
        let each = if shape == [width] {
            false
        } else if shape == per {
            true
        } else {
            return Err(Error::input(format!(
                "{name} must have shape ({width},) or {} to match the poses, got {}",
                shape_str(&per),
                shape_str(&shape)
            ))
            .into());
        };
        if !array.as_slice().unwrap_or(&[]).iter().all(|x| x.is_finite()) {
            return Err(Error::input(format!("{name} contains NaN or infinity")).into());
        }
        Ok(Shared { array: Some(array), each })
    }

    /// The values as the batch functions take them.
    pub fn per_pose(&self) -> PerPose<'_> {
        match &self.array {
            None => PerPose::None,
            Some(a) if self.each => PerPose::Each(a.as_slice().unwrap_or(&[])),
            Some(a) => PerPose::Shared(a.as_slice().unwrap_or(&[])),
        }
    }
}

/// A numpy array of shape `batch + core` holding `data` (moved, not copied).
pub fn output<'py, T: Element>(py: Python<'py>, data: Vec<T>, batch: &[usize], core: &[usize]) -> PyResult<Py<PyAny>> {
    let mut shape = batch.to_vec();
    shape.extend_from_slice(core);
    let a = ArrayD::from_shape_vec(IxDyn(&shape), data)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(format!("internal shape error: {e}")))?;
    Ok(a.into_pyarray(py).into_any().unbind())
}

/// One field of every row as an array of shape `batch + core`.
pub fn field<'py, R, T: Element, const K: usize>(
    py: Python<'py>,
    rows: &[R],
    batch: &[usize],
    core: &[usize],
    f: impl Fn(&R) -> [T; K],
) -> PyResult<Py<PyAny>> {
    let data: Vec<T> = rows.iter().flat_map(&f).collect();
    output(py, data, batch, core)
}
