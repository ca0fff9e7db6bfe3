//! Forward kinematics: the pose from measured cable lengths, by Levenberg-Marquardt.
//!
//! Residual `rho_i(x) = L_i(x) - L_i,measured`, Jacobian `-A^T T(x)`; steps solve
//! `(J^T J + mu diag(J^T J)) dx = -J^T rho` (the diagonal scaling keeps metres and radians comparable),
//! accepted when the residual falls (cdpr-math.md section 5); a step shorter than the tolerance ends
//! the iteration. Warm-start from the previous estimate in a control loop; with redundant cables and
//! noisy lengths it converges to the least-squares pose.
use crate::Real;
use nalgebra::{SMatrix, SVector};

use crate::error::CoreError;
use crate::kinematics::{Kinematics, inverse_unchecked_into};
use crate::math::{all_finite, gram, norm_inf, spd_solve, sqrt};
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::stretch::geometric_lengths;

/// Iteration limits of [`forward`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FkSettings {
    /// Stop when an accepted step is shorter than this (m and rad, infinity norm).
    pub step_tolerance: Real,
    /// Stop when the residual norm is below this, m.
    pub residual_tolerance: Real,
    /// Iteration cap (accepted and rejected steps together).
    pub max_iterations: u32,
    /// Initial damping.
    pub mu: Real,
    /// A stationary point whose length residual exceeds this (m) is a local minimum, not the pose:
    /// reported as not converged. The default, 10 mm, sits above what model errors of a real build give
    /// (anchors a few mm off leave ~2 mm of residual) and below the local minima seen on the seed robot
    /// from a cold start (27-87 mm).
    pub max_residual: Real,
}

impl Default for FkSettings {
    fn default() -> Self {
        // The reference's settings (section 5): mu0 = 1e-6 and 1e-10 on the step; the residual floor
        // sits near the rounding of metre-scale lengths (in f32: a micrometre step, 10 nm residual).
        FkSettings {
            step_tolerance: crate::tol(1e-10, 1e-5),
            residual_tolerance: crate::tol(1e-13, 1e-8),
            max_iterations: 60,
            mu: 1e-6,
            max_residual: 1e-2,
        }
    }
}

/// The outcome of forward kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkResult<const N: usize> {
    /// The pose estimate (the last accepted iterate).
    pub pose: SVector<Real, N>,
    /// Norm of the length residual at `pose`, m.
    pub residual: Real,
    /// Iterations used.
    pub iterations: u32,
    /// False when the cap was reached, the damping blew up (a singular or unreachable set of lengths),
    /// or the iteration stalled in a local minimum with a residual above `max_residual`.
    pub converged: bool,
}

/// Forward kinematics of `robot` for measured `lengths` (m), starting at `guess`.
pub fn forward<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    lengths: &SVector<Real, M>,
    guess: &SVector<Real, N>,
    settings: &FkSettings,
) -> Result<FkResult<N>, CoreError> {
    if !all_finite(lengths) {
        return Err(CoreError::NotFinite { what: "cable lengths" });
    }
    if !all_finite(guess) {
        return Err(CoreError::NotFinite { what: "forward-kinematics guess" });
    }
    // One kinematics buffer for every evaluation, filled in place: returned by value, each would be
    // copied twice (a third of the cycle's time on the ATmega2560 went to such copies).
    let mut k = Kinematics::zeros();
    let mut eval = |x: &SVector<Real, N>| -> Option<(SVector<Real, M>, SMatrix<Real, M, N>)> {
        inverse_unchecked_into(robot, x, &mut k).ok()?;
        let at = k.structure.transpose();
        let jac = if P::IDENTITY_RATE_MAP { -at } else { -(at * P::rate_map(x)) };
        Some((k.lengths - lengths, jac))
    };
    let mut x = *guess;
    let Some((mut rho, mut jac)) = eval(&x) else {
        return Err(CoreError::Singular { what: "inverse kinematics at the forward-kinematics guess" });
    };
    let mut cost = rho.norm_squared();
    let mut mu = settings.mu;
    for iteration in 1..=settings.max_iterations {
        if sqrt(cost) < settings.residual_tolerance {
            return Ok(FkResult { pose: x, residual: sqrt(cost), iterations: iteration - 1, converged: true });
        }
        let jtj = gram(&jac.transpose());
        let g = jac.transpose() * rho;
        let mut damped = jtj;
        for i in 0..N {
            // The floor keeps the damping active on a direction the cables do not see at all.
            damped[(i, i)] += mu * jtj[(i, i)].max(1e-12);
        }
        let step = match spd_solve(&damped, &(-g)) {
            Some(s) => s,
            None => {
                mu *= 10.0;
                continue;
            }
        };
        if norm_inf(&step) < settings.step_tolerance {
            // A step this short is taken without evaluating where it lands: that pose is within the
            // tolerance of the last evaluated iterate, which is all the tolerance promises, and it saves
            // an inverse kinematics and a Jacobian per call (in the control cycle, warm-started, a third
            // of the estimate's cost). The residual reported is the evaluated iterate's.
            let residual = sqrt(cost);
            let converged = residual <= settings.max_residual;
            return Ok(FkResult { pose: x + step, residual, iterations: iteration, converged });
        }
        let trial = x + step;
        match eval(&trial) {
            Some((r, j)) if r.norm_squared() < cost => {
                x = trial;
                rho = r;
                jac = j;
                cost = rho.norm_squared();
                mu = (mu * 0.3).max(1e-15);
            }
            _ => {
                mu *= 10.0;
                if mu > 1e12 {
                    break;
                }
            }
        }
    }
    Ok(FkResult { pose: x, residual: sqrt(cost), iterations: settings.max_iterations, converged: false })
}

/// The pose from the servos' encoder readings: each winch's steps give the cable's rest length, the
/// tensions (measured or planned) stretch it to the geometric length, and [`forward`] finds the pose,
/// warm-started at `guess`. The one place where encoder readings become a pose.
pub fn pose_from_encoders<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    steps: &[i32; M],
    tensions: &SVector<Real, M>,
    guess: &SVector<Real, N>,
    settings: &FkSettings,
) -> Result<FkResult<N>, CoreError> {
    if !all_finite(tensions) {
        return Err(CoreError::NotFinite { what: "tensions for the encoder stretch" });
    }
    let rest = SVector::<Real, M>::from_fn(|i, _| robot.winch_length(i, steps[i]));
    forward(robot, &geometric_lengths(robot, &rest, tensions), guess, settings)
}

/// Why the platform could not be located from the encoders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LocateError {
    /// A reading is out of the winch's range, or the lengths are not finite.
    Core(CoreError),
    /// The encoder lengths fit no pose: the winches were never homed, or a cable is off its drum.
    NoFit {
        /// Norm of the length residual where forward kinematics stopped, m.
        residual: Real,
    },
}

impl core::fmt::Display for LocateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LocateError::Core(e) => write!(f, "cannot locate the platform from the encoders: {e}"),
            LocateError::NoFit { residual } => write!(
                f,
                "the encoder lengths fit no pose (forward kinematics residual {:.2} mm): home the robot first",
                residual * 1e3
            ),
        }
    }
}

/// Where the platform is before anything moves: forward kinematics of the encoder lengths, taken as
/// unstretched, from the frame's centre. Every shell locates the platform this way (the host before
/// it plans, the firmware at its commit, the simulator at its start).
pub fn locate<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    steps: &[i32; M],
) -> Result<SVector<Real, N>, LocateError> {
    let r = pose_from_encoders(robot, steps, &SVector::zeros(), &robot.centre_pose(), &FkSettings::default())
        .map_err(LocateError::Core)?;
    if r.converged { Ok(r.pose) } else { Err(LocateError::NoFit { residual: r.residual }) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse;
    use crate::pattern::SpatialPose;
    use crate::seed;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(500))]

        #[test]
        fn round_trip_recovers_the_pose(
            x in -(0.7 as Real)..0.5, y in -(0.5 as Real)..0.7, phi in -(0.5 as Real)..0.5,
            dx in -(0.05 as Real)..0.05, dy in -(0.05 as Real)..0.05, dphi in -(0.1 as Real)..0.1,
        ) {
            let robot = seed::robot();
            let pose = SVector::from([x, y, phi]);
            let Ok(k) = inverse(&robot, &pose) else { return Ok(()) };
            let guess = pose + SVector::from([dx, dy, dphi]);
            let r = forward(&robot, &k.lengths, &guess, &FkSettings::default()).unwrap();
            prop_assert!(r.converged);
            // Issue 2: pose error below 1e-9 m (and 1e-9 rad) for exact lengths.
            prop_assert!((r.pose - pose).abs().max() < 1e-9, "{} vs {}", r.pose, pose);
            prop_assert!(r.residual < 1e-9);
        }
    }

    #[test]
    fn cold_start_from_the_frame_centre_converges_on_the_seed_circle() {
        let robot = seed::robot();
        for deg in (0..360).step_by(10) {
            let pose = seed::circle_pose((deg as Real).to_radians());
            let k = inverse(&robot, &pose).unwrap();
            let r = forward(&robot, &k.lengths, &robot.centre_pose(), &FkSettings::default()).unwrap();
            assert!(r.converged && (r.pose - pose).abs().max() < 1e-9, "s = {deg}: {:?}", r);
            // The reference reports 5-7 iterations from the centroid; allow damping's extra rejects.
            assert!(r.iterations <= 20, "s = {deg}: {} iterations", r.iterations);
        }
    }

    #[test]
    fn noisy_lengths_give_the_least_squares_pose_and_unreachable_ones_say_so() {
        let robot = seed::robot();
        let pose = seed::circle_pose(1.0);
        let k = inverse(&robot, &pose).unwrap();
        let noisy = k.lengths + SVector::from([1e-4, -1e-4, 5e-5, 0.0]);
        let r = forward(&robot, &noisy, &pose, &FkSettings::default()).unwrap();
        // 0.1 mm of length noise moves a well-conditioned pose by about as much.
        assert!(r.converged && (r.pose - pose).fixed_rows::<2>(0).norm() < 5e-4);
        assert!(r.residual > 1e-6, "redundant noisy lengths cannot all be met");
        // Negative lengths cannot be met at all, and NaN is refused.
        let bad = SVector::from([-1.0, -1.0, -1.0, -1.0]);
        let r = forward(&robot, &bad, &pose, &FkSettings::default()).unwrap();
        assert!(r.residual > 1.0 && !r.converged);
        assert!(forward(&robot, &SVector::repeat(Real::NAN), &pose, &FkSettings::default()).is_err());
    }

    #[test]
    fn a_local_minimum_is_not_reported_as_converged() {
        // Seen from the frame centre, this pose near the edge has a local minimum 27-87 mm off.
        let robot = seed::robot();
        let pose = SVector::from([-0.596, -0.332, 0.103]);
        let k = inverse(&robot, &pose).unwrap();
        let r = forward(&robot, &k.lengths, &robot.centre_pose(), &FkSettings::default()).unwrap();
        // Either it finds the pose, or it says it did not.
        assert!(!r.converged || (r.pose - pose).abs().max() < 1e-9, "{r:?}");
        assert!(r.converged == (r.residual <= 1e-2));
    }

    #[test]
    fn spatial_pose_round_trip_with_zyz_angles() {
        // An 8-cable spatial robot (a cube frame), away from the ZYZ singularity beta = 0.
        use crate::robot::{Cable, Robot};
        use nalgebra::Vector3;
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
        let cables: [Cable; 8] = core::array::from_fn(|i| {
            let (cx, cy) = corners[i % 4];
            let z = if i < 4 { 0.0 } else { 2.0 };
            let bz = if i < 4 { -0.05 } else { 0.05 };
            Cable {
                anchor: Vector3::new(cx, cy, z),
                attachment: Vector3::new(cx * 0.1, -cy * 0.1, bz),
                ..seed::robot().cables()[0]
            }
        });
        let robot = Robot::<SpatialPose, 6, 8>::new(cables).unwrap();
        let pose = SVector::from([0.1, -0.2, 1.1, 0.3, 0.4, -0.2]);
        let k = inverse(&robot, &pose).unwrap();
        let guess = pose + SVector::from([0.02, 0.01, -0.02, 0.03, 0.02, -0.02]);
        let r = forward(&robot, &k.lengths, &guess, &FkSettings::default()).unwrap();
        assert!(r.converged && (r.pose - pose).abs().max() < 1e-9, "{:?}", r);
    }
}
