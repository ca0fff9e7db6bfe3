//! The path speed and acceleration allowed by the motors' acceleration limits.
//!
//! Along a path, `L_i'' = (dL_i/ds) s'' + (d^2 L_i/ds^2) s'^2` (cdpr-math.md section 9, the limits
//! paragraph), so with `|s'| <= V` and `|s''| <= A` every cable stays within its acceleration limit a_i
//! if `|dL_i/ds| A + |d^2 L_i/ds^2| V^2 <= a_i` at every point. This module first lowers V until the
//! second term takes at most half of a_i, then takes the largest A that fits: a uniform (conservative)
//! bound, valid for the trapezoid and the S-curve alike.
use crate::Real;
use nalgebra::SVector;

use super::error::{TrajectoryError, positive};
use super::path::Path;
use super::speed_cap::{CAP_STEP, MAX_SAMPLES, MIN_SAMPLES};
use crate::kinematics::inverse;
use crate::math::sqrt;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// The motors' limits on path speed and acceleration from their acceleration limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AccelCap {
    /// Path speed, m/s: the speed asked for, or lower where the cables' curvature `d^2 L/ds^2` would
    /// use more than half of an acceleration limit at that speed.
    pub speed: Real,
    /// Largest path acceleration, m/s^2, at that speed (infinite if no cable moves with the path).
    pub acceleration: Real,
    /// Arc length where the acceleration is limited, m.
    pub s: Real,
    /// The cable that limits it there (0-based).
    pub cable: usize,
}

/// dL/ds and d^2 L/ds^2 at `s`: the latter by central differences over `h` (clamped to the path), so a
/// polyline corner counts as a turn spread over 2 h.
fn derivatives<P, Pa, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    path: &Pa,
    s: Real,
    h: Real,
) -> Result<(SVector<Real, M>, SVector<Real, M>), TrajectoryError>
where
    P: MotionPattern<N>,
    Pa: Path<N> + ?Sized,
{
    let d1 = |s: Real| -> Result<SVector<Real, M>, TrajectoryError> {
        let kin = inverse(robot, &path.pose(s)).map_err(|error| TrajectoryError::Kinematics { s, error })?;
        Ok(kin.cable_speeds::<P>(&path.tangent(s)))
    };
    let (lo, hi) = ((s - h).max(0.0), (s + h).min(path.length()));
    Ok((d1(s)?, (d1(hi)? - d1(lo)?) / (hi - lo)))
}

/// The motors' cap on path speed and acceleration for `path` on `robot` at a planned path speed
/// `speed` (m/s, positive), with cable acceleration limits `cable_accel_max` (m/s^2, one per cable,
/// positive). Samples the path as [`motor_speed_cap`](super::motor_speed_cap) does; d^2 L/ds^2 comes
/// from central differences over one sampling step.
pub fn motor_accel_cap<P, Pa, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    path: &Pa,
    speed: Real,
    cable_accel_max: &SVector<Real, M>,
) -> Result<AccelCap, TrajectoryError>
where
    P: MotionPattern<N>,
    Pa: Path<N> + ?Sized,
{
    let mut v = positive("path speed", speed)?;
    for &a in cable_accel_max.iter() {
        positive("cable acceleration limit", a)?;
    }
    let length = path.length();
    let step = CAP_STEP.min(length / MIN_SAMPLES as Real);
    // `as u32` saturates (and maps NaN to 0), so the clamp below bounds every length.
    let n = (crate::math::ceil(length / step) as u32).clamp(MIN_SAMPLES, MAX_SAMPLES);
    let h = length / n as Real;
    // Pass 1: the speed at which the centripetal-like term v^2 |L''| takes half of a limit.
    for k in 0..=n {
        let (_, d2) = derivatives(robot, path, length * (k as Real / n as Real), h)?;
        for i in 0..M {
            let c = d2[i].abs();
            if c > 0.0 {
                v = v.min(sqrt(0.5 * cable_accel_max[i] / c));
            }
        }
    }
    // Pass 2: the largest path acceleration that fits in what is left of each limit.
    let mut cap = AccelCap { speed: v, acceleration: Real::INFINITY, s: 0.0, cable: 0 };
    for k in 0..=n {
        let s = length * (k as Real / n as Real);
        let (d1, d2) = derivatives(robot, path, s, h)?;
        for i in 0..M {
            let room = cable_accel_max[i] - v * v * d2[i].abs();
            let a = room / d1[i].abs();
            if a < cap.acceleration {
                cap = AccelCap { acceleration: a, s, cable: i, ..cap };
            }
        }
    }
    Ok(cap)
}
