//! The path-speed cap set by the motors: the path is slowed where any cable would exceed its speed.
//!
//! Along a path, `dL/dt = -A^T T(x) x'(s) ds/dt` (cdpr-math.md section 9), so cable i stays within its
//! speed limit v_i while `ds/dt <= v_i / |dL_i/ds|`. The cap is the minimum of that over cables and over
//! dense samples of the path; planning the whole profile at or below it (a uniform slowdown to the
//! slowest point) keeps every cable within its limit, and keeps the S-curve jerk-limited.
use crate::Real;
use nalgebra::SVector;

use super::error::{TrajectoryError, positive};
use super::path::Path;
use crate::kinematics::inverse;
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::winch::Winch;

/// Sampling step of the cap along the path, m: 1 mm, or finer so that a path has at least
/// [`MIN_SAMPLES`] samples. Between samples |dL/ds| changes by O(step^2 / R^2) relative at its maxima
/// (its derivative vanishes there), about 4e-6 for 1 mm on the seed circle.
pub const CAP_STEP: Real = 1e-3;
// Sample counts are u32, not usize: 1_000_000 does not fit the 16-bit usize of an AVR, and the counts
// index nothing (they only space the samples).
/// Fewest samples the cap takes along a path.
pub const MIN_SAMPLES: u32 = 1000;
/// Most samples the cap takes (bounds the work on a very long path, e.g. an SVG read at the wrong scale).
pub const MAX_SAMPLES: u32 = 1_000_000;

/// Where and how much the motors limit the path speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedCap {
    /// Largest path speed, m/s, at which every cable stays within its speed limit on the whole path
    /// (infinite if no cable ever moves with the path).
    pub speed: Real,
    /// Arc length of the limiting sample, m.
    pub s: Real,
    /// The limiting cable (0-based).
    pub cable: usize,
    /// |dL_i/ds| of that cable there, m of cable per m of path.
    pub ratio: Real,
}

/// Largest cable speed, m/s, of a winch whose servo turns at most `steps_per_second` (steps/s):
/// the servo speed limit times the winch's length per step (its effective drum radius).
pub fn cable_speed_from_servo(winch: &Winch, steps_per_second: Real) -> Result<Real, TrajectoryError> {
    Ok(positive("servo speed", steps_per_second)? * winch.length_per_step())
}

/// The motors' cap on the path speed of `path` for `robot`, with cable speed limits
/// `cable_speed_max` (m/s, one per cable, positive). Samples the path every [`CAP_STEP`] (at least
/// [`MIN_SAMPLES`] samples, at most [`MAX_SAMPLES`]), ends included. Errors if a limit is not positive
/// or if inverse kinematics fails somewhere on the path (the error names the arc length).
///
/// Polyline segments shorter than the step may fall between samples; on a flattened curve their
/// direction lies between their neighbours', so the cap misses little.
pub fn motor_speed_cap<P, Pa, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    path: &Pa,
    cable_speed_max: &SVector<Real, M>,
) -> Result<SpeedCap, TrajectoryError>
where
    P: MotionPattern<N>,
    Pa: Path<N> + ?Sized,
{
    for &v in cable_speed_max.iter() {
        positive("cable speed limit", v)?;
    }
    let length = path.length();
    let step = CAP_STEP.min(length / MIN_SAMPLES as Real);
    // `as u32` saturates (and maps NaN to 0), so the clamp below bounds every length.
    let n = (crate::math::ceil(length / step) as u32).clamp(MIN_SAMPLES, MAX_SAMPLES);
    let mut cap = SpeedCap { speed: Real::INFINITY, s: 0.0, cable: 0, ratio: 0.0 };
    for k in 0..=n {
        let here = point_cap(robot, path, length * (k as Real / n as Real), cable_speed_max)?;
        if here.speed < cap.speed {
            cap = here;
        }
    }
    Ok(cap)
}

/// The cap at one arc length `s` (m): `min_i v_i / |dL_i/ds|`, with the limiting cable. The limits
/// must have been checked.
pub(crate) fn point_cap<P, Pa, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    path: &Pa,
    s: Real,
    cable_speed_max: &SVector<Real, M>,
) -> Result<SpeedCap, TrajectoryError>
where
    P: MotionPattern<N>,
    Pa: Path<N> + ?Sized,
{
    let kin = inverse(robot, &path.pose(s)).map_err(|error| TrajectoryError::Kinematics { s, error })?;
    // dL/ds: the cable speeds at unit path speed.
    let dl_ds = kin.cable_speeds::<P>(&path.tangent(s));
    let mut cap = SpeedCap { speed: Real::INFINITY, s, cable: 0, ratio: 0.0 };
    for i in 0..M {
        let ratio = dl_ds[i].abs();
        let speed = cable_speed_max[i] / ratio;
        if speed < cap.speed {
            cap = SpeedCap { speed, s, cable: i, ratio };
        }
    }
    Ok(cap)
}
