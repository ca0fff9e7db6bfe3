//! The one place where errors become Python exceptions.
//!
//! Every error of the bindings is an [`Error`]; `From<Error> for PyErr` picks the exception class.
//! The classes form one tree under `cdpr.CdprError` (itself a `ValueError`, so generic handlers
//! still catch it):
//!
//! - `ModelError`: a robot that cannot be built (the core's `ModelError`);
//!   - `DescriptionError`: a description file or text that cannot be read, parsed or built, or that
//!     describes a robot type the bindings do not support;
//! - `InputError`: an argument the algorithms cannot use: wrong shape or dtype, NaN, a pose outside
//!   the frame, a length beyond the winch's range, an unknown method name, a path or profile the
//!   trajectory module refuses, a controller or cycle setting out of range (`ConfigError::Field`,
//!   named), a tension margin that leaves a cable no range inside its limits (`ConfigError::Limits`,
//!   classed like the `CoreError` it carries), calibration samples or settings the calibration cannot
//!   use (too few, NaN, steps beyond the winch, a bad hold-out index, no starting pose: named by
//!   sample index);
//! - `SingularError`: a matrix that must be invertible is singular at this pose, or a calibration
//!   whose samples and priors leave some parameter undetermined.
//!
//! A calibration whose fitted geometry makes no valid robot is a `ModelError`.
//!
//! Messages are the core's, prefixed with the argument and row they concern (`poses[17]: ...`).

use cdpr_core::CoreError;
use cdpr_core::calibration::CalibrationError;
use cdpr_core::control::ConfigError;
use cdpr_core::description::DescriptionError as CoreDescriptionError;
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(cdpr, CdprError, PyValueError, "Base class of every error raised by cdpr.");
create_exception!(
    cdpr,
    ModelError,
    CdprError,
    "A robot model that cannot be built (a limit out of order, collinear anchors, ...)."
);
create_exception!(
    cdpr,
    DescriptionError,
    ModelError,
    "A robot description (TOML file or text) that cannot be read, parsed or built, or that describes an unsupported robot type."
);
create_exception!(
    cdpr,
    InputError,
    CdprError,
    "An argument the algorithms cannot use: wrong shape or dtype, NaN, a pose outside the frame, an unknown option."
);
create_exception!(cdpr, SingularError, CdprError, "A matrix that must be invertible is singular at this pose.");

/// Everything that can go wrong in the bindings.
#[derive(Debug)]
pub enum Error {
    /// The core refused a robot model.
    Model(cdpr_core::ModelError),
    /// A description could not be read, parsed or built.
    Description(CoreDescriptionError),
    /// The core refused an input; `context` names the argument and row, e.g. `poses[3]`.
    Core { context: String, error: CoreError },
    /// An argument of the wrong shape, dtype or value, detected by the bindings themselves.
    Input(String),
    /// A path, profile or sampling period the trajectory module refused.
    Trajectory(cdpr_core::trajectory::TrajectoryError),
    /// A controller or cycle setting the core refused (a field out of range, or a tension margin the
    /// robot's limits cannot take).
    Config(ConfigError),
    /// The geometry calibration refused its samples or settings, or could not solve.
    Calibration(CalibrationError),
}

impl Error {
    /// An input error with this message.
    pub fn input(message: impl Into<String>) -> Self {
        Error::Input(message.into())
    }
}

impl From<cdpr_core::ModelError> for Error {
    fn from(e: cdpr_core::ModelError) -> Self {
        Error::Model(e)
    }
}

impl From<ConfigError> for Error {
    fn from(e: ConfigError) -> Self {
        Error::Config(e)
    }
}

impl From<CalibrationError> for Error {
    fn from(e: CalibrationError) -> Self {
        Error::Calibration(e)
    }
}

impl From<CoreDescriptionError> for Error {
    fn from(e: CoreDescriptionError) -> Self {
        Error::Description(e)
    }
}

/// The exception class of a core error.
fn core_class(e: &CoreError, message: String) -> PyErr {
    match e {
        CoreError::NotFinite { .. }
        | CoreError::OutsideFrame { .. }
        | CoreError::ZeroLength { .. }
        | CoreError::InsidePulley { .. }
        | CoreError::Redundancy { .. }
        | CoreError::StepsOutOfRange { .. }
        // A tension margin the robot's limits cannot hold is a bad argument, like any other setting.
        | CoreError::TensionMargin { .. }
        | CoreError::NegativeMargin { .. } => InputError::new_err(message),
        CoreError::Singular { .. } => SingularError::new_err(message),
    }
}

/// The exception class of a calibration error; the core's message names the sample index.
fn calibration_class(e: &CalibrationError) -> PyErr {
    let message = e.to_string();
    match e {
        CalibrationError::TooFewSamples { .. }
        | CalibrationError::TooFewKnownPoints { .. }
        | CalibrationError::NotFinite { .. }
        | CalibrationError::BadOption { .. }
        | CalibrationError::StepsOutOfRange { .. }
        | CalibrationError::HoldoutIndex { .. }
        | CalibrationError::HoldoutNotKnown { .. }
        | CalibrationError::HomeSample { .. }
        | CalibrationError::InitialPose { .. } => InputError::new_err(message),
        // Inverse kinematics at a sample's starting pose: classed like the core error it carries.
        CalibrationError::Kinematics { source, .. } => core_class(source, message),
        CalibrationError::Singular => SingularError::new_err(message),
        CalibrationError::FittedRobot(_) => ModelError::new_err(message),
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Model(m) => ModelError::new_err(m.to_string()),
            Error::Description(d) => DescriptionError::new_err(d.to_string()),
            Error::Core { context, error } => core_class(&error, format!("{context}: {error}")),
            Error::Input(message) => InputError::new_err(message),
            Error::Trajectory(t) => InputError::new_err(t.to_string()),
            // Limits the setting cannot take are classed like the core error they carry; a field out
            // of range is a bad argument naming the field.
            Error::Config(ConfigError::Limits(error)) => core_class(&error, error.to_string()),
            Error::Config(field @ ConfigError::Field { .. }) => InputError::new_err(field.to_string()),
            Error::Calibration(c) => calibration_class(&c),
        }
    }
}

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CdprError", py.get_type::<CdprError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("DescriptionError", py.get_type::<DescriptionError>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("SingularError", py.get_type::<SingularError>())?;
    Ok(())
}
