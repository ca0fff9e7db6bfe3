//! `cdpr.calibration.fit`: the core's geometry calibration (`cdpr_core::calibration::fit`, issue 10)
//! on numpy arrays of samples. The typed Python signature lives in `python/cdpr/calibration.py`; this
//! is the native function it forwards to, `cdpr._core.calibration_fit`.
//!
//! The bindings check what the core cannot see in its typed samples (shapes, whole steps, a known row
//! that is partly NaN) and leave every other check to the core, whose messages name the sample index.

use cdpr_core::SeedRobot;
use cdpr_core::calibration::{self, FitOptions, Frame, Report, Sample};
use nalgebra::SVector;
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::arrays::{float_array, output, shape_str};
use crate::errors::Error;
use crate::robot::{AnyRobot, PyRobot};

/// The core's default settings (`FitOptions::new`), by keyword: the defaults of the Python signature.
pub fn defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let o = FitOptions::new(Frame::KnownPoints);
    let d = PyDict::new(py);
    d.set_item("length_sigma", o.length_sigma)?;
    d.set_item("anchor_sigma", o.anchor_sigma)?;
    d.set_item("drum_sigma", o.drum_sigma)?;
    d.set_item("offset_sigma", o.offset_sigma)?;
    d.set_item("placement_sigma", o.placement_sigma)?;
    d.set_item("rotation_sigma", o.rotation_sigma)?;
    d.set_item("outlier_sigmas", o.outlier_sigmas)?;
    d.set_item("max_iterations", o.max_iterations)?;
    Ok(d)
}

/// A 2-d array of `width` columns; `rows` (if given) is the sample count it must match.
fn table<'py>(obj: &Bound<'py, PyAny>, name: &str, width: usize, rows: Option<usize>) -> PyResult<(usize, Vec<f64>)> {
    let a = float_array(obj, name)?;
    let shape = a.shape().to_vec();
    let ok = shape.len() == 2 && shape[1] == width && rows.is_none_or(|n| shape[0] == n);
    if !ok {
        let expected = match rows {
            Some(n) => format!("({n}, {width}), one row per sample of steps"),
            None => format!("(N, {width}), one row per sample"),
        };
        return Err(Error::input(format!("{name} must have shape {expected}, got {}", shape_str(&shape))).into());
    }
    Ok((shape[0], a.as_slice().unwrap_or(&[]).to_vec()))
}

/// The samples from the arrays: steps (n, M) whole numbers, tensions (n, M), known (n, 3) with rows of
/// NaN for free samples (or none at all).
fn samples<const M: usize>(
    steps: &Bound<'_, PyAny>,
    tensions: &Bound<'_, PyAny>,
    known: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Sample<M>>> {
    let (n, steps) = table(steps, "steps", M, None)?;
    let (_, tensions) = table(tensions, "tensions", M, Some(n))?;
    let known = match known.filter(|k| !k.is_none()) {
        Some(k) => Some(table(k, "known", 3, Some(n))?.1),
        None => None,
    };
    (0..n)
        .map(|k| {
            let mut whole = [0i32; M];
            for (i, w) in whole.iter_mut().enumerate() {
                let v = steps[k * M + i];
                // Whole steps within int32: a servo's multi-turn reading (the core checks its range).
                if !(v.is_finite() && v.fract() == 0.0 && v.abs() <= i32::MAX as f64) {
                    return Err(Error::input(format!(
                        "sample index {k}, cable {}: steps[{k}, {i}] = {v} is not a whole number of steps",
                        i + 1
                    ))
                    .into());
                }
                *w = v as i32;
            }
            let known = match &known {
                None => None,
                Some(rows) => {
                    let row = &rows[3 * k..3 * k + 3];
                    match row.iter().filter(|v| v.is_nan()).count() {
                        3 => None,
                        0 => Some(SVector::from_column_slice(row)),
                        _ => {
                            return Err(Error::input(format!(
                                "sample index {k}: known[{k}] = {row:?} is partly NaN (a free sample's row must be all \
                                 NaN, a known point's all numbers)"
                            ))
                            .into());
                        }
                    }
                }
            };
            Ok(Sample { steps: whole, tensions: SVector::from_column_slice(&tensions[k * M..(k + 1) * M]), known })
        })
        .collect()
}

/// The frame from `frame` and `home` (the robot's centre pose by default, where the CLI homes).
fn parse_frame(robot: &SeedRobot, frame: &str, home: Option<&Bound<'_, PyAny>>) -> PyResult<Frame> {
    let home = home.filter(|h| !h.is_none());
    match frame {
        "known-points" => {
            if home.is_some() {
                return Err(Error::input("home applies to frame='home' only, not to frame='known-points'").into());
            }
            Ok(Frame::KnownPoints)
        }
        "home" => {
            let Some(h) = home else { return Ok(Frame::Home(robot.centre_pose())) };
            let a = float_array(h, "home")?;
            if a.shape() != [3] {
                return Err(Error::input(format!(
                    "home must be a pose (x, y, phi) of shape (3,), got {}",
                    shape_str(a.shape())
                ))
                .into());
            }
            // The core refuses a home pose with NaN or infinity.
            Ok(Frame::Home(SVector::from_column_slice(a.as_slice().unwrap_or(&[]))))
        }
        other => Err(Error::input(format!("unknown frame '{other}'; expected 'known-points' or 'home'")).into()),
    }
}

/// Hold-out sample indices: a sequence of non-negative ints.
fn parse_holdout(holdout: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<usize>> {
    let Some(h) = holdout.filter(|h| !h.is_none()) else { return Ok(Vec::new()) };
    if h.downcast::<PyString>().is_ok() {
        return Err(Error::input("holdout must be a sequence of sample indices, not a str").into());
    }
    let v: Vec<i64> = h.extract().map_err(|_| Error::input("holdout must be a sequence of sample indices (ints)"))?;
    v.into_iter()
        .map(|k| usize::try_from(k).map_err(|_| Error::input(format!("hold-out index {k} is negative")).into()))
        .collect()
}

/// The report as a dict: numpy arrays per cable, Python numbers and lists for the rest.
fn report_dict<'py, const M: usize>(py: Python<'py>, r: &Report<M>) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let per_cable = |v: &[f64; M]| output(py, v.to_vec(), &[], &[M]);
    d.set_item("residual_rms", per_cable(&r.residual_rms)?)?;
    d.set_item("anchor_std", output(py, r.anchor_std.as_flattened().to_vec(), &[M], &[2])?)?;
    d.set_item("drum_scale", per_cable(&r.drum_scale)?)?;
    d.set_item("drum_scale_std", per_cable(&r.drum_scale_std)?)?;
    d.set_item("offset", per_cable(&r.offset)?)?;
    d.set_item("offset_std", per_cable(&r.offset_std)?)?;
    d.set_item("condition", r.condition)?;
    d.set_item("outliers", r.outliers.clone())?;
    d.set_item("outlier_threshold_m", r.outlier_threshold_m)?;
    d.set_item("holdout_error_m", r.holdout_error_m)?;
    d.set_item("holdout_errors_m", r.holdout_errors_m.clone())?;
    d.set_item("reduced_chi_square", r.reduced_chi_square)?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("converged", r.converged)?;
    d.set_item("samples_used", r.samples_used)?;
    Ok(d)
}

/// Calibrates `robot`'s anchors, drum scales and length offsets from samples: `steps` (n, m) servo
/// steps, `tensions` (n, m) N, `known` (n, 3) placed poses with rows of NaN for free samples (None:
/// all free). Returns `(fitted robot, report dict)`. `None` for a setting means the core's default
/// (`CALIBRATION_DEFAULTS`); `cdpr.calibration.fit` documents every keyword.
#[pyfunction]
#[pyo3(signature = (
    robot, steps, tensions, known = None, *, frame = "known-points", home = None, length_sigma = None,
    anchor_sigma = None, drum_sigma = None, offset_sigma = None, placement_sigma = None, rotation_sigma = None,
    outlier_sigmas = None, holdout = None, max_iterations = None
))]
#[allow(clippy::too_many_arguments)]
pub fn calibration_fit<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    steps: &Bound<'py, PyAny>,
    tensions: &Bound<'py, PyAny>,
    known: Option<&Bound<'py, PyAny>>,
    frame: &str,
    home: Option<&Bound<'py, PyAny>>,
    length_sigma: Option<f64>,
    anchor_sigma: Option<f64>,
    drum_sigma: Option<f64>,
    offset_sigma: Option<f64>,
    placement_sigma: Option<f64>,
    rotation_sigma: Option<f64>,
    outlier_sigmas: Option<f64>,
    holdout: Option<&Bound<'py, PyAny>>,
    max_iterations: Option<i64>,
) -> PyResult<(PyRobot, Bound<'py, PyDict>)> {
    // The fit (cdpr_core::calibration) is written for the seed's type: planar pose, four cables.
    let AnyRobot::PlanarPose4(r) = robot.inner() else {
        let t = robot.inner().robot_type();
        return Err(Error::input(format!(
            "calibration_fit needs a planar-pose robot with 4 cables so far, not {} with {} cables",
            t.pattern, t.cables
        ))
        .into());
    };
    let mut options = FitOptions::new(parse_frame(r, frame, home)?);
    let set = |field: &mut f64, v: Option<f64>| {
        if let Some(v) = v {
            *field = v;
        }
    };
    set(&mut options.length_sigma, length_sigma);
    set(&mut options.anchor_sigma, anchor_sigma);
    set(&mut options.drum_sigma, drum_sigma);
    set(&mut options.offset_sigma, offset_sigma);
    set(&mut options.placement_sigma, placement_sigma);
    set(&mut options.rotation_sigma, rotation_sigma);
    set(&mut options.outlier_sigmas, outlier_sigmas);
    if let Some(m) = max_iterations {
        options.max_iterations = u32::try_from(m)
            .ok()
            .filter(|&m| m >= 1)
            .ok_or_else(|| Error::input(format!("max_iterations must be at least 1, got {m}")))?;
    }
    options.holdout = parse_holdout(holdout)?;
    let samples = samples::<4>(steps, tensions, known)?;
    let fitted = py.allow_threads(|| calibration::fit(r, &samples, &options)).map_err(Error::from)?;
    let name = format!("{} calibrated", robot.name_str().unwrap_or("robot"));
    let report = report_dict(py, &fitted.report)?;
    Ok((PyRobot::from_parts(AnyRobot::PlanarPose4(fitted.robot), Some(name), robot), report))
}
