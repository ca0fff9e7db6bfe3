//! Checks a timed trajectory against the robot at the control period: cable length range, cable
//! speeds and cable accelerations, for the CLI's preflight and the simulator's reports.
//!
//! Speeds are `dL/dt = -A^T T(x) x'` at each sample; accelerations are central differences of those
//! speeds over a short time step (cdpr-math.md section 9 gives `L'' = -A^T x' s'' - (d/ds A^T x') s'^2`,
//! which this approximates without the derivative of the structure matrix).
use crate::Real;
use nalgebra::SVector;

use super::error::{TrajectoryError, positive};
use super::timed::{Sampler, Timed};
use crate::kinematics::inverse;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// Extremes of every cable over a trajectory sampled at the control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CablePeaks<const M: usize> {
    /// Shortest length of each cable, m.
    pub length_min: SVector<Real, M>,
    /// Longest length of each cable, m.
    pub length_max: SVector<Real, M>,
    /// Largest |dL/dt| of each cable, m/s.
    pub speed: SVector<Real, M>,
    /// Largest |d^2 L/dt^2| of each cable, m/s^2 (central differences over 0.1 ms, or half a period
    /// if shorter; at a jump of the path acceleration it is the mean over that step).
    pub acceleration: SVector<Real, M>,
}

/// Samples `trajectory` every `period` (s) and returns each cable's length range, peak speed and peak
/// acceleration on `robot`. Errors if the period is not positive or if inverse kinematics fails at a
/// sample (the error names the arc length).
pub fn cable_peaks<P, T, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    trajectory: &T,
    period: Real,
) -> Result<CablePeaks<M>, TrajectoryError>
where
    P: MotionPattern<N>,
    T: Timed<N> + ?Sized,
{
    let period = positive("sampling period", period)?;
    let h = (0.5 * period).min(1e-4);
    let speeds_at = |t: Real| -> Result<(SVector<Real, M>, SVector<Real, M>), TrajectoryError> {
        let s = trajectory.sample(t);
        let kin = inverse(robot, &s.pose).map_err(|error| TrajectoryError::Kinematics { s: s.s, error })?;
        Ok((kin.lengths, kin.cable_speeds::<P>(&s.velocity)))
    };
    let mut peaks = CablePeaks {
        length_min: SVector::repeat(Real::INFINITY),
        length_max: SVector::repeat(Real::NEG_INFINITY),
        speed: SVector::zeros(),
        acceleration: SVector::zeros(),
    };
    let end = trajectory.duration();
    for sample in Sampler::new(trajectory, period)? {
        let (lengths, speeds) = speeds_at(sample.t)?;
        // Times are clamped to the trajectory, so the differences become one-sided at its ends.
        let (t0, t1) = ((sample.t - h).max(0.0), (sample.t + h).min(end));
        let accel = if t1 > t0 { (speeds_at(t1)?.1 - speeds_at(t0)?.1) / (t1 - t0) } else { SVector::zeros() };
        for i in 0..M {
            peaks.length_min[i] = peaks.length_min[i].min(lengths[i]);
            peaks.length_max[i] = peaks.length_max[i].max(lengths[i]);
            peaks.speed[i] = peaks.speed[i].max(speeds[i].abs());
            peaks.acceleration[i] = peaks.acceleration[i].max(accel[i].abs());
        }
    }
    Ok(peaks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seed;
    use crate::trajectory::{MotionLimits, ProfileKind, pose_move};

    #[test]
    fn cable_peaks_of_a_pose_move_obey_the_point_bound() {
        // The platform translates without turning, so each attachment moves like a point and
        // d^2 L_i / ds^2 = sin^2(angle between cable and path) / L_i <= 1 / L_i. Hence
        // |L_i''| <= |L_i'| A + V^2 / L_i <= A + V^2 / L_min,i, and |L_i'| <= the cable speed cap.
        let robot = seed::robot();
        let (x0, x1) = (seed::circle_pose(0.0), seed::circle_pose(crate::consts::PI));
        let lim = MotionLimits { speed: 0.3, acceleration: 0.8, jerk: 8.0 };
        let v_cable = 0.1;
        let traj = pose_move(&robot, x0, x1, ProfileKind::SCurve, &lim, &SVector::repeat(v_cable)).unwrap();
        let peaks = cable_peaks(&robot, &traj, 0.002).unwrap();
        let v = traj.profile().peak_speed();
        let l0 = inverse(&robot, &x0).unwrap().lengths;
        let l1 = inverse(&robot, &x1).unwrap().lengths;
        for i in 0..4 {
            // The ends are samples, so the range includes both end lengths exactly.
            assert!(peaks.length_min[i] <= l0[i].min(l1[i]) && peaks.length_max[i] >= l0[i].max(l1[i]));
            // Cap sampling slack, 1e-5 relative (speed_cap.rs).
            assert!(peaks.speed[i] <= v_cable * (1.0 + 1e-5), "cable {i}: {} m/s", peaks.speed[i]);
            let bound = lim.acceleration + v * v / peaks.length_min[i];
            // Central differences over 0.1 ms of a jerk-limited profile: error ~ J h^2, negligible.
            assert!(peaks.acceleration[i] <= bound * (1.0 + 1e-6), "cable {i}: {} > {bound}", peaks.acceleration[i]);
            assert!(peaks.acceleration[i] > 0.0);
        }
        assert!(cable_peaks(&robot, &traj, 0.0).is_err());
    }
}
