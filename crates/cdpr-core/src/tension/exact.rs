//! The exact method for redundancy one (m = n + 1): the lambda interval along the null vector.
//!
//! All solutions of `A f = -w` are `f = f0 + lambda h` with `f0 = -A^+ w` and `h` the unit null vector from
//! cofactors, `h_i = (-1)^(i+1) det(A without column i)`. Each cable bounds lambda; the pose and wrench
//! are feasible exactly when the interval [lambda_lo, lambda_hi] is non-empty (cdpr-math.md section 2.3).
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > y)` is also true for NaN: that is how these checks refuse NaN, and why they are written so"
)]

use crate::Real;
use nalgebra::{SMatrix, SVector};

use super::{Infeasibility, Limits, TensionResult, TensionStatus};
use crate::error::CoreError;
use crate::math::{clamp_to, spd_solve};

/// Which point of the feasible interval to return.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Choice {
    /// Minimum 2-norm tensions (equals the minimum-norm QP).
    MinNorm,
    /// Nearest to the mean tension: equals the closed form wherever it is feasible; continuous.
    ClampedClosedForm,
    /// Middle of the interval: the largest margin to the bounds.
    Midpoint,
}

/// Unit null vector of `A` (n x (n+1)) by cofactors, signed so that its entries sum to a positive
/// number; `None` if `A` has rank below n.
pub fn null_vector<const N: usize, const M: usize>(a: &SMatrix<Real, N, M>) -> Option<SVector<Real, M>> {
    if M != N + 1 {
        return None;
    }
    let mut h = SVector::<Real, M>::zeros();
    if N == 3 {
        // The planar pose (and spatial point) with four cables: cofactors as triple products.
        let c = |j: usize| nalgebra::Vector3::new(a[(0, j)], a[(1, j)], a[(2, j)]);
        let (c0, c1, c2, c3) = (c(0), c(1), c(2), c(3));
        let (x23, x13, x12) = (c2.cross(&c3), c1.cross(&c3), c1.cross(&c2));
        h[0] = c1.dot(&x23);
        h[1] = -c0.dot(&x23);
        h[2] = c0.dot(&x13);
        h[3] = -c0.dot(&x12);
    } else {
        let mut sub = SMatrix::<Real, N, N>::zeros();
        for i in 0..M {
            for (k, j) in (0..M).filter(|&j| j != i).enumerate() {
                sub.set_column(k, &a.column(j));
            }
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            h[i] = sign * crate::math::det(&sub);
        }
    }
    let norm = crate::math::norm(&h);
    // Relative to the size of A's entries: below this, the cofactors are rounding noise.
    let scale = a.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
    if !(norm > 1e-12 * crate::math::powi(scale, N)) || !norm.is_finite() {
        return None;
    }
    h *= 1.0 / norm;
    if h.sum() < 0.0 {
        h = -h;
    }
    Some(h)
}

/// The exact tension distribution for redundancy one. Errors only if the robot's redundancy is not one.
pub fn exact<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    choice: Choice,
) -> Result<TensionResult<M>, CoreError> {
    exact_with_null(a, w, limits, choice).map(|(r, _)| r)
}

/// [`exact`], also handing back the unit null vector it used (the hybrid loop projects on it).
pub(crate) fn exact_with_null<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    choice: Choice,
) -> Result<(TensionResult<M>, Option<SVector<Real, M>>), CoreError> {
    if M != N + 1 {
        return Err(CoreError::Redundancy { needed: 1, actual: M.saturating_sub(N) });
    }
    if let Some(bad) = TensionResult::reject_non_finite(a, w, limits) {
        return Ok((bad, None));
    }
    let (Some(h), Some(y)) = (null_vector(a), spd_solve(&crate::math::gram(a), w)) else {
        return Ok((TensionResult::rank_deficient(a, w, limits), None));
    };
    let f0 = -(a.transpose() * y);
    let Interval { lo, hi, lo_cable, hi_cable, fixed_violation } = interval(&h, &f0, limits);
    // An interval that is empty only by rounding (1e-12 N) still counts as a single feasible point.
    let empty = lo > hi + 1e-12 || fixed_violation.is_some();
    if empty {
        let closure = h.iter().all(|&x| x > H_EPS) || h.iter().all(|&x| x < -H_EPS);
        let why = if !closure {
            Infeasibility::NotWrenchClosure
        } else if let Some(c) = fixed_violation {
            Infeasibility::EmptyInterval { lower: c, upper: c }
        } else {
            Infeasibility::EmptyInterval { lower: lo_cable, upper: hi_cable }
        };
        // A safe set-point: the middle of the crossed bounds, clamped into the box.
        let mid = if lo.is_finite() && hi.is_finite() { 0.5 * (lo + hi) } else { 0.0 };
        let f = limits.clamp(&(f0 + h * mid));
        return Ok((TensionResult::new(a, w, limits, f, TensionStatus::Infeasible(why), 1), Some(h)));
    }
    let lambda = match choice {
        Choice::MinNorm => clamp_to(0.0, lo, hi.max(lo)),
        Choice::ClampedClosedForm => clamp_to(h.dot(&(limits.mean() - f0)), lo, hi.max(lo)),
        Choice::Midpoint => 0.5 * (lo + hi),
    };
    let f = f0 + h * lambda;
    Ok((TensionResult::new(a, w, limits, f, TensionStatus::Feasible, 1), Some(h)))
}

/// Entries of h this small (relative to |h| = 1) fix the cable's tension at f0: the pose is on the
/// wrench-closure boundary for that cable.
const H_EPS: Real = 1e-12;

struct Interval {
    lo: Real,
    hi: Real,
    lo_cable: usize,
    hi_cable: usize,
    fixed_violation: Option<usize>,
}

/// Intersects every cable's bounds on lambda for `f = f0 + lambda h`.
fn interval<const M: usize>(h: &SVector<Real, M>, f0: &SVector<Real, M>, limits: &Limits<M>) -> Interval {
    let mut iv =
        Interval { lo: Real::NEG_INFINITY, hi: Real::INFINITY, lo_cable: 0, hi_cable: 0, fixed_violation: None };
    for i in 0..M {
        if h[i].abs() <= H_EPS {
            if f0[i] < limits.f_min[i] - super::BOUND_TOL || f0[i] > limits.f_max[i] + super::BOUND_TOL {
                iv.fixed_violation = Some(i);
            }
            continue;
        }
        let inv = 1.0 / h[i];
        let (mut l, mut u) = ((limits.f_min[i] - f0[i]) * inv, (limits.f_max[i] - f0[i]) * inv);
        if h[i] < 0.0 {
            core::mem::swap(&mut l, &mut u);
        }
        if l > iv.lo {
            iv.lo = l;
            iv.lo_cable = i;
        }
        if u < iv.hi {
            iv.hi = u;
            iv.hi_cable = i;
        }
    }
    iv
}

/// The feasible interval [lambda_lo, lambda_hi] for the unit null vector, `None` if empty or singular.
/// Exposed for workspace tests and plots (cdpr-math.md section 4 lists it for the seed circle).
pub fn lambda_interval<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
) -> Option<(Real, Real)> {
    let h = null_vector(a)?;
    let f0 = -(a.transpose() * spd_solve(&crate::math::gram(a), w)?);
    let iv = interval(&h, &f0, limits);
    (iv.lo <= iv.hi && iv.fixed_violation.is_none()).then_some((iv.lo, iv.hi))
}
