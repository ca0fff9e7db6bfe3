//! Error types of the core: invalid robot models and invalid inputs to the algorithms.

use crate::Real;
use core::fmt;

/// A robot model that cannot be built. Cable numbers in messages count from 1, as in the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelError {
    /// A number is NaN or infinite.
    NotFinite {
        /// Cable index (0-based), if the field belongs to a cable.
        cable: Option<usize>,
        /// Field name, as in the description file.
        field: &'static str,
    },
    /// A number that must be positive (or non-negative) is not.
    NotPositive {
        /// Cable index (0-based), if the field belongs to a cable.
        cable: Option<usize>,
        /// Field name.
        field: &'static str,
        /// The offending value, in the field's unit.
        value: Real,
        /// The unit the value is printed in.
        unit: &'static str,
    },
    /// A lower bound is not below its upper bound.
    BoundsOrder {
        /// Cable index (0-based).
        cable: usize,
        /// Name of the lower bound.
        lower: &'static str,
        /// Its value.
        lower_value: Real,
        /// Name of the upper bound.
        upper: &'static str,
        /// Its value.
        upper_value: Real,
        /// The unit both are printed in.
        unit: &'static str,
    },
    /// The winch direction is neither +1 nor -1.
    Direction {
        /// Cable index (0-based).
        cable: usize,
        /// The value given.
        value: i32,
    },
    /// The anchors all lie on one line, so the frame cannot hold the platform.
    CollinearAnchors,
    /// Fewer cables than the motion pattern needs: m >= n + 1, or m >= n for a suspended robot.
    TooFewCables {
        /// Cables given.
        cables: usize,
        /// Degrees of freedom of the motion pattern.
        dof: usize,
    },
    /// The cable's length range needs more servo steps than the multi-turn register holds.
    StepRange {
        /// Cable index (0-based).
        cable: usize,
        /// Steps the length range needs at its far end.
        needed: Real,
        /// Largest step count the servo can report.
        limit: i32,
    },
    /// A pulley's swivel axis has zero length.
    PulleyAxis {
        /// Cable index (0-based).
        cable: usize,
    },
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let prefix = |f: &mut fmt::Formatter<'_>, cable: &Option<usize>| match cable {
            Some(i) => write!(f, "cable {}: ", i + 1),
            None => Ok(()),
        };
        match self {
            ModelError::NotFinite { cable, field } => {
                prefix(f, cable)?;
                write!(f, "{field} is not a finite number")
            }
            ModelError::NotPositive { cable, field, value, unit } => {
                prefix(f, cable)?;
                write!(f, "{field} {value} {unit} must be positive")
            }
            ModelError::BoundsOrder { cable, lower, lower_value, upper, upper_value, unit } => {
                write!(f, "cable {}: {lower} {lower_value} {unit} is not below {upper} {upper_value} {unit}", cable + 1)
            }
            ModelError::Direction { cable, value } => {
                write!(f, "cable {}: winch direction {value} must be +1 or -1", cable + 1)
            }
            ModelError::CollinearAnchors => write!(f, "anchors are collinear"),
            ModelError::TooFewCables { cables, dof } => {
                write!(
                    f,
                    "{cables} cables cannot hold {dof} degrees of freedom: at least {} are needed, or {dof} where \
                     gravity pulls the platform against them ([platform] gravity_m_s2)",
                    dof + 1
                )
            }
            ModelError::StepRange { cable, needed, limit } => write!(
                f,
                "cable {}: the length range needs {needed:.0} servo steps, beyond the multi-turn limit of +-{limit}",
                cable + 1
            ),
            ModelError::PulleyAxis { cable } => {
                write!(f, "cable {}: pulley axis has zero length", cable + 1)
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ModelError {}

/// An input the algorithms cannot work with. Never a panic: every such case comes back as one of these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CoreError {
    /// An input contains NaN or an infinity.
    NotFinite {
        /// Which input.
        what: &'static str,
    },
    /// The platform reference point lies outside the frame (the anchors' bounding box).
    OutsideFrame {
        /// The coordinate that is out of range (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Its value, m.
        value: Real,
        /// Lower end of the frame on that axis, m.
        min: Real,
        /// Upper end, m.
        max: Real,
    },
    /// A cable has (nearly) zero length, so its direction is undefined.
    ZeroLength {
        /// Cable index (0-based).
        cable: usize,
    },
    /// The attachment point lies inside the exit pulley's circle.
    InsidePulley {
        /// Cable index (0-based).
        cable: usize,
    },
    /// A matrix that must be invertible is singular (or too ill-conditioned to trust).
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// The method needs redundancy one (m = n + 1).
    Redundancy {
        /// Redundancy the method needs.
        needed: usize,
        /// Redundancy of the robot.
        actual: usize,
    },
    /// A length maps to a step count outside the servo's multi-turn range.
    StepsOutOfRange {
        /// Cable index (0-based).
        cable: usize,
        /// Steps asked for.
        steps: Real,
    },
    /// Narrowing the tension limits by the margin leaves a cable no range (f_min + margin >= f_max - margin).
    TensionMargin {
        /// Cable index (0-based), the first one without a range.
        cable: usize,
        /// Its lower tension limit, N.
        f_min: Real,
        /// Its upper tension limit, N.
        f_max: Real,
        /// The margin asked for on each side, N.
        margin: Real,
    },
    /// A tension margin that is negative, NaN or infinite.
    NegativeMargin {
        /// The margin given, N.
        margin: Real,
    },
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::NotFinite { what } => write!(f, "{what} contains NaN or infinity"),
            CoreError::OutsideFrame { axis, value, min, max } => write!(
                f,
                "pose {} = {value:.4} m is outside the frame [{min:.4}, {max:.4}] m",
                ["x", "y", "z"][*axis.min(&2)]
            ),
            CoreError::ZeroLength { cable } => write!(f, "cable {} has zero length", cable + 1),
            CoreError::InsidePulley { cable } => {
                write!(f, "cable {}: attachment lies inside the exit pulley", cable + 1)
            }
            CoreError::Singular { what } => write!(f, "{what} is singular"),
            CoreError::Redundancy { needed, actual } => {
                write!(f, "this method needs redundancy {needed} (m = n + {needed}); the robot has {actual}")
            }
            CoreError::StepsOutOfRange { cable, steps } => {
                write!(f, "cable {}: {steps:.0} steps is outside the servo's multi-turn range", cable + 1)
            }
            CoreError::TensionMargin { cable, f_min, f_max, margin } => {
                write!(f, "cable {}: tension margin {margin} N leaves no range inside [{f_min}, {f_max}] N", cable + 1)
            }
            CoreError::NegativeMargin { margin } => {
                write!(f, "tension margin {margin} N must be a finite, non-negative number")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for CoreError {}
