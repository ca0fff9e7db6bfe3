//! The closed form (Pott, Bruckmann, Mikelsons 2009) and the improved closed form (Pott 2014).

use crate::Real;
use nalgebra::{SMatrix, SVector};

use super::{BOUND_TOL, Infeasibility, Limits, TensionResult, TensionStatus, masked_projection};

/// Closed form: `f = f_m - A^+ (w + A f_m)`, the point of `{A f = -w}` nearest the mean tension.
/// Feasible when it lies in the box; otherwise the status names the most violated cable and the
/// tensions are clamped into the box.
pub fn closed_form<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
) -> TensionResult<M> {
    if let Some(bad) = TensionResult::reject_non_finite(a, w, limits) {
        return bad;
    }
    let fm = limits.mean();
    // The all-free case of `masked_projection`, written out: it runs every control cycle.
    let Some(chol) = crate::math::spd_factor(&crate::math::gram(a)) else {
        return TensionResult::rank_deficient(a, w, limits);
    };
    let f = fm - a.transpose() * chol.solve(&(w + a * fm));
    finish(a, w, limits, f, 1)
}

/// Improved closed form: closed form on the free cables; while a cable violates a bound, fix the most
/// violated one at that bound and repeat with the rest. Infeasible when fewer than n cables stay free.
pub fn improved_closed_form<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
) -> TensionResult<M> {
    if let Some(bad) = TensionResult::reject_non_finite(a, w, limits) {
        return bad;
    }
    let fm = limits.mean();
    let mut free = [true; M];
    let mut fixed = fm;
    let mut last = fm;
    for iteration in 1..=(M - N + 1) as u32 {
        let Some((f, _)) = masked_projection(a, w, &free, &fixed, &fm) else {
            if iteration == 1 {
                return TensionResult::rank_deficient(a, w, limits);
            }
            // The remaining free columns lost rank: report with the last iterate.
            let status = TensionStatus::Infeasible(Infeasibility::TooFewFree);
            return TensionResult::new(a, w, limits, limits.clamp(&last), status, iteration);
        };
        last = f;
        let Some(bound) = limits.worst_bound(&f, BOUND_TOL) else {
            return TensionResult::new(a, w, limits, f, TensionStatus::Feasible, iteration);
        };
        if free.iter().filter(|&&x| x).count() <= N {
            let status = TensionStatus::Infeasible(Infeasibility::TooFewFree);
            return TensionResult::new(a, w, limits, limits.clamp(&f), status, iteration);
        }
        free[bound.cable] = false;
        fixed[bound.cable] = bound.value;
    }
    let status = TensionStatus::Infeasible(Infeasibility::TooFewFree);
    TensionResult::new(a, w, limits, limits.clamp(&last), status, (M - N + 1) as u32)
}

fn finish<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    f: SVector<Real, M>,
    iterations: u32,
) -> TensionResult<M> {
    match limits.worst_violation(&f, BOUND_TOL) {
        None => TensionResult::new(a, w, limits, f, TensionStatus::Feasible, iterations),
        Some(v) => TensionResult::new(a, w, limits, limits.clamp(&f), TensionStatus::Infeasible(v), iterations),
    }
}
