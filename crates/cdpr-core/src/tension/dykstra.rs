//! Dykstra's projection with its box correction, for any redundancy, no_std (Hassan & Khajepour 2008).
//!
//! Projects a reference tension (0 for minimum norm, f_m for the closed form's target) onto
//! `{A f = -w} ∩ box`. The affine correction can be dropped (it lies in range(A^T), which the affine
//! projection ignores); the box correction cannot (cdpr-math.md section 2.7). After the sweeps an
//! active-set polish solves the KKT system exactly on the cables Dykstra found free, so a converged
//! result is the exact optimum and its residual is rounding-level.
use crate::Real;
use nalgebra::{SMatrix, SVector};

use super::{Infeasibility, Limits, TensionResult, TensionStatus};
use crate::math::{norm_inf, spd_factor};

/// Stopping rule and cap for [`dykstra`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DykstraSettings {
    /// Both the feasibility gap and the step must fall below this, N.
    pub tolerance: Real,
    /// Sweep cap; at the cap the result is NotConverged (or Infeasible, when certified).
    pub max_sweeps: u32,
}

impl Default for DykstraSettings {
    fn default() -> Self {
        // 1e-7 N identifies the active set reliably; the polish then makes the answer exact.
        DykstraSettings { tolerance: crate::tol(1e-7, 1e-4), max_sweeps: 2000 }
    }
}

/// Tensions nearest to `reference` within the limits that balance `w`.
pub fn dykstra<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    reference: &SVector<Real, M>,
    settings: &DykstraSettings,
) -> TensionResult<M> {
    if let Some(bad) = TensionResult::reject_non_finite(a, w, limits) {
        return bad;
    }
    let Some(chol) = spd_factor(&crate::math::gram(a)) else {
        return TensionResult::rank_deficient(a, w, limits);
    };
    let project_affine = |z: &SVector<Real, M>| z - a.transpose() * chol.solve(&(a * z + w));
    let mut x = *reference;
    let mut q = SVector::<Real, M>::zeros();
    let mut sweeps = 0;
    let mut converged = false;
    while sweeps < settings.max_sweeps {
        sweeps += 1;
        let y = project_affine(&x);
        let x_new = limits.clamp(&(y + q));
        q = y + q - x_new;
        let gap = norm_inf(&(x_new - y));
        let step = norm_inf(&(x_new - x));
        x = x_new;
        if gap < settings.tolerance && step < settings.tolerance {
            converged = true;
            break;
        }
        // Dykstra finds the active set long before it converges on slowly-meeting sets; trying the exact
        // solve on it now and then ends those cases early, and the KKT check keeps the answer exact.
        if sweeps % POLISH_EVERY == 0 {
            if let Some(f) = polish(a, w, limits, reference, &chol, &x) {
                return TensionResult::new(a, w, limits, f, TensionStatus::Feasible, sweeps);
            }
        }
    }
    if let Some(f) = polish(a, w, limits, reference, &chol, &x) {
        return TensionResult::new(a, w, limits, f, TensionStatus::Feasible, sweeps);
    }
    let status = if converged {
        // Within tolerance of both sets but the active set would not polish (a degenerate vertex):
        // x is feasible to the tolerance, which the residual reports.
        TensionStatus::Feasible
    } else if super::outside_wrench_set(a, w, limits) {
        TensionStatus::Infeasible(Infeasibility::OutsideWrenchSet)
    } else {
        TensionStatus::NotConverged
    };
    TensionResult::new(a, w, limits, x, status, sweeps)
}

/// Sweeps between attempts at the active-set polish.
const POLISH_EVERY: u32 = 16;

/// Finishes the projection exactly by semismooth Newton on its dual, started from Dykstra's iterate.
///
/// For multipliers nu of `A f = -w`, the box-constrained minimiser is `f(nu) = clamp(ref - A^T nu)`, which
/// always satisfies the bounds and the stationarity conditions; only `A f(nu) + w = 0` remains, and that is
/// the gradient of the concave dual. Newton steps use the free cables' `A_F A_F^T` (the active set
/// Dykstra found) and a backtracking line search. Returns the exact optimum, or `None` if the
/// residual does not vanish within the iteration cap (an infeasible or not yet identified problem).
fn polish<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    reference: &SVector<Real, M>,
    chol: &crate::math::SpdFactor<N>,
    x: &SVector<Real, M>,
) -> Option<SVector<Real, M>> {
    let f_of = |nu: &SVector<Real, N>| limits.clamp(&(reference - a.transpose() * nu));
    let dual =
        |nu: &SVector<Real, N>, f: &SVector<Real, M>| 0.5 * (f - reference).norm_squared() + nu.dot(&(a * f + w));
    // Multipliers that best explain the iterate's offset from the reference.
    let mut nu = chol.solve(&(a * (reference - x)));
    let tol = 1e-11 * (1.0 + crate::math::norm(w));
    for _ in 0..POLISH_ITERATIONS {
        let f = f_of(&nu);
        let g = a * f + w;
        if crate::math::norm(&g) < tol {
            return Some(f);
        }
        let mut h = SMatrix::<Real, N, N>::zeros();
        let u = reference - a.transpose() * nu;
        for j in 0..M {
            if u[j] > limits.f_min[j] && u[j] < limits.f_max[j] {
                h += a.column(j) * a.column(j).transpose();
            }
        }
        // A small ridge keeps the step defined when the free cables do not span the wrench space.
        let ridge = 1e-10 * crate::math::gram(a).trace().max(1e-300);
        let d = crate::math::solve(&(h + SMatrix::identity() * ridge), &g)?;
        let (phi0, slope) = (dual(&nu, &f), g.dot(&d));
        let mut t = 1.0;
        loop {
            let trial = nu + d * t;
            if dual(&trial, &f_of(&trial)) >= phi0 + 1e-4 * t * slope || t < 1e-10 {
                nu = trial;
                break;
            }
            t *= 0.5;
        }
    }
    active_set_solve(a, w, limits, reference, x)
}

/// The primal fallback of the polish, for degenerate optima (a clamped cable with a zero multiplier,
/// where the dual's kink stalls Newton): fix the cables `x` has at a bound, solve the rest exactly, and
/// accept the result if it satisfies the KKT conditions to 1e-9 N.
fn active_set_solve<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    reference: &SVector<Real, M>,
    x: &SVector<Real, M>,
) -> Option<SVector<Real, M>> {
    let mut free = [true; M];
    let mut fixed = *x;
    for j in 0..M {
        if x[j] <= limits.f_min[j] {
            (free[j], fixed[j]) = (false, limits.f_min[j]);
        } else if x[j] >= limits.f_max[j] {
            (free[j], fixed[j]) = (false, limits.f_max[j]);
        }
    }
    let (f, nu) = super::masked_projection(a, w, &free, &fixed, reference)?;
    let g = f - reference + a.transpose() * nu;
    let kkt = (0..M).all(|j| free[j] || if fixed[j] == limits.f_min[j] { g[j] >= -1e-9 } else { g[j] <= 1e-9 });
    let feasible = limits.worst_violation(&f, super::BOUND_TOL).is_none();
    (kkt && feasible && crate::math::norm(&(a * f + w)) < 1e-9 * (1.0 + crate::math::norm(w))).then_some(f)
}

/// Newton steps of the polish; piecewise-quadratic duals need a handful once the active set is right.
const POLISH_ITERATIONS: u32 = 30;
