//! Errors of the geometry calibration: inputs it cannot use and problems it cannot solve.

use core::fmt;

use crate::error::{CoreError, ModelError};

/// Why [`fit`](super::fit) could not calibrate. Sample indices are 0-based positions in the input
/// slice; cable numbers in messages count from 1, as everywhere in the core.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CalibrationError {
    /// Fewer samples take part in the fit than the cable parameters need.
    TooFewSamples {
        /// Samples left for the fit (after hold-out and outlier rejection).
        used: usize,
        /// Samples needed: each sample's `M - 3` redundant lengths must together cover the `4 M`
        /// cable parameters, so `ceil(4 M / (M - 3))`.
        needed: usize,
    },
    /// `Frame::KnownPoints` needs at least three known points in the fit to fix the frame.
    TooFewKnownPoints {
        /// Known points left for the fit (after hold-out and outlier rejection).
        known: usize,
        /// Known points needed.
        needed: usize,
    },
    /// An input is NaN or infinite.
    NotFinite {
        /// Sample index, if the input belongs to a sample.
        sample: Option<usize>,
        /// Which input, e.g. `"tensions"`, `"known pose"`, `"home pose"`.
        what: &'static str,
    },
    /// A fit option that must be a positive finite number is not.
    BadOption {
        /// The option's field name in [`FitOptions`](super::FitOptions).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A sample's servo reading lies outside the multi-turn register or maps to a rest length outside
    /// the cable's `[length_min, length_max]` on the robot being calibrated.
    StepsOutOfRange {
        /// Sample index.
        sample: usize,
        /// Cable index (0-based).
        cable: usize,
        /// The reading, steps.
        steps: i32,
        /// The rest length it maps to on the nominal winch, m.
        length: f64,
    },
    /// A hold-out index does not name a sample.
    HoldoutIndex {
        /// The index given.
        sample: usize,
        /// Number of samples.
        samples: usize,
    },
    /// A hold-out sample has no known pose, so it has nothing to be compared against.
    HoldoutNotKnown {
        /// Sample index.
        sample: usize,
    },
    /// With `Frame::Home` the first sample defines the frame: it can be neither held out nor rejected.
    HomeSample {
        /// `"held out"` or `"rejected as an outlier"`.
        why: &'static str,
        /// Its largest weighted residual (in sigmas) when rejected, 0 when held out.
        residual_sigmas: f64,
    },
    /// Forward kinematics on the nominal robot found no starting pose for a free sample.
    InitialPose {
        /// Sample index.
        sample: usize,
    },
    /// Inverse kinematics fails at a sample's starting pose (a cable of zero length, inside a pulley).
    Kinematics {
        /// Sample index.
        sample: usize,
        /// What inverse kinematics said.
        source: CoreError,
    },
    /// The normal matrix at the solution is singular: some parameter is not determined by the data
    /// and the priors.
    Singular,
    /// The fitted geometry does not make a valid robot (e.g. a drum scale that leaves no diameter).
    FittedRobot(ModelError),
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibrationError::TooFewSamples { used, needed } => {
                write!(f, "{used} samples take part in the calibration; at least {needed} are needed")
            }
            CalibrationError::TooFewKnownPoints { known, needed } => write!(
                f,
                "{known} known points take part in the calibration; the known-points frame needs at least {needed}"
            ),
            CalibrationError::NotFinite { sample: Some(s), what } => {
                write!(f, "sample index {s}: {what} contains NaN or infinity")
            }
            CalibrationError::NotFinite { sample: None, what } => write!(f, "{what} contains NaN or infinity"),
            CalibrationError::BadOption { name, value } => {
                write!(f, "calibration option {name} = {value} must be a positive finite number")
            }
            CalibrationError::StepsOutOfRange { sample, cable, steps, length } => write!(
                f,
                "sample index {sample}, cable {}: {steps} steps ({:.1} mm) is outside the winch's range",
                cable + 1,
                length * 1e3
            ),
            CalibrationError::HoldoutIndex { sample, samples } => {
                write!(f, "hold-out index {sample} does not name one of the {samples} samples")
            }
            CalibrationError::HoldoutNotKnown { sample } => {
                write!(f, "hold-out sample index {sample} has no known pose to compare against")
            }
            CalibrationError::HomeSample { why, residual_sigmas } => {
                write!(f, "the home sample (index 0) defines the frame and cannot be {why}")?;
                if *residual_sigmas > 0.0 {
                    write!(f, " (its largest residual is {residual_sigmas:.1} sigma)")?;
                }
                Ok(())
            }
            CalibrationError::InitialPose { sample } => {
                write!(f, "sample index {sample}: forward kinematics finds no pose for its encoder readings")
            }
            CalibrationError::Kinematics { sample, source } => write!(f, "sample index {sample}: {source}"),
            CalibrationError::Singular => {
                write!(f, "the calibration is singular: the samples and priors do not determine every parameter")
            }
            CalibrationError::FittedRobot(e) => write!(f, "the fitted robot is not valid: {e}"),
        }
    }
}

impl std::error::Error for CalibrationError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            CalibrationError::Kinematics { source, .. } => Some(source),
            CalibrationError::FittedRobot(e) => Some(e),
            _ => None,
        }
    }
}
