//! Forward kinematics: the pose from measured cable lengths, by Levenberg-Marquardt.
//!
//! Residual `rho_i(x) = L_i(x) - L_i,measured`, Jacobian `-A^T T(x)`; steps solve
//! `(J^T J + mu diag(J^T J)) dx = -J^T rho` (the diagonal scaling keeps metres and radians comparable),
//! accepted when the residual falls (cdpr-math.md section 5). Warm-start from the previous estimate in a
//! control loop; with redundant cables and noisy lengths it converges to the least-squares pose.

use nalgebra::{SMatrix, SVector};

use crate::error::CoreError;
use crate::kinematics::inverse_unchecked;
use crate::math::{all_finite, norm_inf, spd_solve};
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// Iteration limits of [`forward`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSettings {
    /// Stop when an accepted step is shorter than this (m and rad, infinity norm).
    pub step_tolerance: f64,
    /// Stop when the residual norm is below this, m.
    pub residual_tolerance: f64,
    /// Iteration cap (accepted and rejected steps together).
    pub max_iterations: u32,
    /// Initial damping.
    pub mu: f64,
}

impl Default for FkSettings {
    fn default() -> Self {
        // The reference's settings (section 5): mu0 = 1e-6 and 1e-10 on the step; the residual floor
        // sits near f64 rounding of metre-scale lengths.
        FkSettings { step_tolerance: 1e-10, residual_tolerance: 1e-13, max_iterations: 60, mu: 1e-6 }
    }
}

/// The outcome of forward kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkResult<const N: usize> {
    /// The pose estimate (the last accepted iterate).
    pub pose: SVector<f64, N>,
    /// Norm of the length residual at `pose`, m.
    pub residual: f64,
    /// Iterations used.
    pub iterations: u32,
    /// False when the cap was reached or the damping blew up (a singular or unreachable set of lengths).
    pub converged: bool,
}

/// Forward kinematics of `robot` for measured `lengths` (m), starting at `guess`.
pub fn forward<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    lengths: &SVector<f64, M>,
    guess: &SVector<f64, N>,
    settings: &FkSettings,
) -> Result<FkResult<N>, CoreError> {
    if !all_finite(lengths) {
        return Err(CoreError::NotFinite { what: "cable lengths" });
    }
    if !all_finite(guess) {
        return Err(CoreError::NotFinite { what: "forward-kinematics guess" });
    }
    let eval = |x: &SVector<f64, N>| -> Option<(SVector<f64, M>, SMatrix<f64, M, N>)> {
        let k = inverse_unchecked(robot, x).ok()?;
        Some((k.lengths - lengths, -(k.structure.transpose() * P::rate_map(x))))
    };
    let mut x = *guess;
    let Some((mut rho, mut jac)) = eval(&x) else {
        return Err(CoreError::Singular { what: "inverse kinematics at the forward-kinematics guess" });
    };
    let mut cost = rho.norm_squared();
    let mut mu = settings.mu;
    for iteration in 1..=settings.max_iterations {
        if cost.sqrt() < settings.residual_tolerance {
            return Ok(FkResult { pose: x, residual: cost.sqrt(), iterations: iteration - 1, converged: true });
        }
        let jtj = jac.transpose() * jac;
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
        let trial = x + step;
        match eval(&trial) {
            Some((r, j)) if r.norm_squared() < cost => {
                x = trial;
                rho = r;
                jac = j;
                cost = rho.norm_squared();
                mu = (mu * 0.3).max(1e-15);
                if norm_inf(&step) < settings.step_tolerance {
                    return Ok(FkResult { pose: x, residual: cost.sqrt(), iterations: iteration, converged: true });
                }
            }
            _ => {
                // A step that does not lower the residual is rounding-level once it is this short.
                if norm_inf(&step) < settings.step_tolerance {
                    return Ok(FkResult { pose: x, residual: cost.sqrt(), iterations: iteration, converged: true });
                }
                mu *= 10.0;
                if mu > 1e12 {
                    break;
                }
            }
        }
    }
    Ok(FkResult { pose: x, residual: cost.sqrt(), iterations: settings.max_iterations, converged: false })
}
