//! Errors of the trajectory module: invalid paths, limits and periods, and (std) unreadable path files.

use crate::Real;
use core::fmt;

use crate::error::CoreError;

/// A path, profile or sampler that cannot be built. Never a panic: bad numbers come back as one of these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrajectoryError {
    /// An input is NaN or infinite.
    NotFinite {
        /// Which input, e.g. `"speed"`, `"waypoint"`.
        what: &'static str,
    },
    /// An input that must be strictly positive is not (zero, negative or NaN).
    NotPositive {
        /// Which input, e.g. `"acceleration"`.
        what: &'static str,
        /// The value given, in the input's SI unit.
        value: Real,
    },
    /// The path has zero length (position part), so there is nothing to time along.
    ZeroLength,
    /// A polyline needs at least two waypoints.
    TooFewPoints {
        /// Waypoints given.
        points: usize,
    },
    /// A caller-owned buffer has the wrong length.
    BufferLength {
        /// Length needed (one entry per waypoint).
        expected: usize,
        /// Length given.
        actual: usize,
    },
    /// The cumulative lengths given with a polyline do not start at 0 or decrease.
    NotMonotone {
        /// Waypoint index (0-based) where the order breaks.
        index: usize,
    },
    /// Two consecutive waypoints share a position but not an orientation: the orientation would jump.
    OrientationJump {
        /// Index (0-based) of the segment's first waypoint.
        segment: usize,
    },
    /// A circle's direction is neither +1 (counter-clockwise) nor -1 (clockwise).
    Direction {
        /// The value given.
        value: i32,
    },
    /// A profile's distance differs from the path's length.
    DistanceMismatch {
        /// Path length, m.
        path: Real,
        /// Profile distance, m.
        profile: Real,
    },
    /// Inverse kinematics failed at a point of the path (outside the frame, zero cable length, ...).
    Kinematics {
        /// Arc length along the path where it failed, m.
        s: Real,
        /// The kinematics error.
        error: CoreError,
    },
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TrajectoryError::NotFinite { what } => write!(f, "{what} contains NaN or infinity"),
            TrajectoryError::NotPositive { what, value } => write!(f, "{what} {value} must be positive"),
            TrajectoryError::ZeroLength => write!(f, "the path has zero length"),
            TrajectoryError::TooFewPoints { points } => {
                write!(f, "a polyline needs at least 2 waypoints, got {points}")
            }
            TrajectoryError::BufferLength { expected, actual } => {
                write!(f, "buffer holds {actual} entries, {expected} needed (one per waypoint)")
            }
            TrajectoryError::NotMonotone { index } => {
                write!(f, "cumulative lengths must start at 0 and never decrease (waypoint {index})")
            }
            TrajectoryError::OrientationJump { segment } => {
                write!(f, "waypoints {segment} and {} share a position but not an orientation", segment + 1)
            }
            TrajectoryError::Direction { value } => {
                write!(f, "circle direction {value} must be +1 (counter-clockwise) or -1 (clockwise)")
            }
            TrajectoryError::DistanceMismatch { path, profile } => {
                write!(f, "profile distance {profile} m differs from path length {path} m")
            }
            TrajectoryError::Kinematics { s, error } => {
                write!(f, "at s = {:.1} mm along the path: {error}", s * 1e3)
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for TrajectoryError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            TrajectoryError::Kinematics { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(what: &'static str, value: Real) -> Result<Real, TrajectoryError> {
    if !value.is_finite() {
        return Err(TrajectoryError::NotFinite { what });
    }
    if value > 0.0 { Ok(value) } else { Err(TrajectoryError::NotPositive { what, value }) }
}

/// Checks that `value` is finite.
pub(crate) fn finite(what: &'static str, value: Real) -> Result<Real, TrajectoryError> {
    if value.is_finite() { Ok(value) } else { Err(TrajectoryError::NotFinite { what }) }
}

/// A path file (SVG path data or CSV) that cannot be read. Messages name the line and column, or the
/// command and its index, so that the drawing can be fixed.
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
pub enum ParseError {
    /// SVG path data: a command that cannot be read.
    Svg {
        /// Index (0-based) of the command in the path data, counting implicit repetitions.
        index: usize,
        /// The command letter (`'?'` before the first command).
        command: char,
        /// What is wrong.
        reason: String,
    },
    /// CSV: a field or line that cannot be read.
    Csv {
        /// Line number, counted from 1.
        line: usize,
        /// Column name from the header (empty for whole-line problems).
        column: String,
        /// What is wrong.
        reason: String,
    },
    /// The file was read but the path it gives is not usable (e.g. zero length).
    Path(TrajectoryError),
}

#[cfg(feature = "std")]
impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParseError::Svg { index, command, reason } => {
                write!(f, "SVG path command {index} ('{command}'): {reason}")
            }
            ParseError::Csv { line, column, reason } if column.is_empty() => {
                write!(f, "line {line}: {reason}")
            }
            ParseError::Csv { line, column, reason } => write!(f, "line {line}, column {column}: {reason}"),
            ParseError::Path(e) => write!(f, "{e}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ParseError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ParseError::Path(e) => Some(e),
            _ => None,
        }
    }
}

#[cfg(feature = "std")]
impl From<TrajectoryError> for ParseError {
    fn from(e: TrajectoryError) -> Self {
        ParseError::Path(e)
    }
}
