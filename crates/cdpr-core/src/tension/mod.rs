//! Tension distribution: cable tensions f with `A f + w = 0` and `f_min <= f <= f_max`.
//!
//! Every method returns a [`TensionResult`]: the tensions, a [`TensionStatus`] (feasible, or why not),
//! the equilibrium residual `|A f + w|` and the margin to the bounds. None clamps silently: where a method
//! hands back clamped, safe set-points for an infeasible case, the status says infeasible and the residual
//! shows what equilibrium was given up (cdpr-math.md section 2).
//!
//! Methods: [`closed_form`] (Pott 2009), [`improved_closed_form`] (Pott 2014), [`exact`] for redundancy one
//! (clamped closed form, minimum norm, midpoint), [`dykstra`] for any redundancy (no_std), and with `std`
//! [`qp`] (Clarabel), the oracle of the tests.
use crate::Real;
use nalgebra::{SMatrix, SVector};

use crate::kinematics::Kinematics;
pub use crate::limits::Limits;
use crate::math::spd_solve;

mod closed_form;
mod dykstra;
mod exact;
#[cfg(feature = "std")]
mod qp;
mod wrench_set;

pub use closed_form::{closed_form, improved_closed_form};
pub use dykstra::{DykstraSettings, dykstra};
pub(crate) use exact::exact_with_null;
pub use exact::{Choice, exact, lambda_interval, null_vector};
#[cfg(feature = "std")]
pub use qp::qp;
pub(crate) use wrench_set::{outside_wrench_set, wrench_set_margin};

// Defined in the leaf module `limits` (so that `robot` need not depend on `tension`); the bound checks
// below belong to the tension methods because they report an `Infeasibility`.
impl<const M: usize> Limits<M> {
    /// The most violated bound of `f` beyond `tol`, if any.
    pub fn worst_violation(&self, f: &SVector<Real, M>, tol: Real) -> Option<Infeasibility> {
        self.worst_bound(f, tol).map(|b| b.kind)
    }

    /// The most violated bound of `f` beyond `tol`: which cable, which bound and its value.
    pub(crate) fn worst_bound(&self, f: &SVector<Real, M>, tol: Real) -> Option<Bound> {
        let mut worst: Option<(Real, Bound)> = None;
        for i in 0..M {
            let below = (
                self.f_min[i] - f[i],
                Bound { kind: Infeasibility::BelowMin { cable: i }, cable: i, value: self.f_min[i] },
            );
            let above = (
                f[i] - self.f_max[i],
                Bound { kind: Infeasibility::AboveMax { cable: i }, cable: i, value: self.f_max[i] },
            );
            for (v, bound) in [below, above] {
                if v > tol && worst.is_none_or(|(w, _)| v > w) {
                    worst = Some((v, bound));
                }
            }
        }
        worst.map(|(_, b)| b)
    }
}

/// A violated bound: the cable, the bound's value and the kind of violation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Bound {
    pub kind: Infeasibility,
    pub cable: usize,
    pub value: Real,
}

/// Why no tensions within the limits were found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Infeasibility {
    /// The method's tensions put this cable (0-based) below its f_min (the most violated cable).
    BelowMin {
        /// Cable index, 0-based.
        cable: usize,
    },
    /// The method's tensions put this cable above its f_max (the most violated cable).
    AboveMax {
        /// Cable index, 0-based.
        cable: usize,
    },
    /// Redundancy one: the bounds of cable `lower` and cable `upper` leave no common null-space coordinate.
    EmptyInterval {
        /// The cable whose bound sets the lower end of the interval.
        lower: usize,
        /// The cable whose bound sets the upper end.
        upper: usize,
    },
    /// The pose is not wrench-closure (the null vector has mixed signs) and no tensions balance `w`.
    NotWrenchClosure,
    /// The improved closed form clamped so many cables that fewer than n remain free.
    TooFewFree,
    /// `-w` lies outside the available wrench set (an exact certificate, from the zonotope facets).
    OutsideWrenchSet,
    /// The QP solver reported the problem primal infeasible.
    SolverInfeasible,
}

/// The outcome of a tension distribution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TensionStatus {
    /// The tensions are within the limits and balance the wrench.
    Feasible,
    /// No tensions within the limits were found; the tensions returned are safe, clamped set-points.
    Infeasible(Infeasibility),
    /// The structure matrix has rank below n (a singular pose).
    RankDeficient,
    /// An iterative method hit its iteration cap; the tensions are the last iterate.
    NotConverged,
    /// The structure matrix, the wrench or the limits contain NaN or an infinity, or a cable's f_min
    /// exceeds its f_max.
    InvalidInput,
}

/// Tensions plus the status they carry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionResult<const M: usize> {
    /// Outcome.
    pub status: TensionStatus,
    /// Tensions, N (within the limits in every case; see `status` and `residual`).
    pub tensions: SVector<Real, M>,
    /// Equilibrium residual |A f + w| (N and N m mixed, as in A).
    pub residual: Real,
    /// Smallest distance to the bounds, N; negative if a bound is violated.
    pub margin: Real,
    /// Iterations (sweeps, clamps or solver iterations) the method took.
    pub iterations: u32,
}

impl<const M: usize> TensionResult<M> {
    /// True when the status is [`TensionStatus::Feasible`].
    pub fn is_feasible(&self) -> bool {
        self.status == TensionStatus::Feasible
    }

    pub(crate) fn new<const N: usize>(
        a: &SMatrix<Real, N, M>,
        w: &SVector<Real, N>,
        limits: &Limits<M>,
        tensions: SVector<Real, M>,
        status: TensionStatus,
        iterations: u32,
    ) -> Self {
        TensionResult {
            status,
            residual: crate::math::norm(&(a * tensions + w)),
            margin: limits.margin(&tensions),
            tensions,
            iterations,
        }
    }

    /// A result for a singular structure matrix: the mean tensions as a safe set-point.
    pub(crate) fn rank_deficient<const N: usize>(
        a: &SMatrix<Real, N, M>,
        w: &SVector<Real, N>,
        limits: &Limits<M>,
    ) -> Self {
        Self::new(a, w, limits, limits.mean(), TensionStatus::RankDeficient, 0)
    }

    /// `Some(result)` saying InvalidInput when any input is not finite or the limits are crossed; every
    /// method starts with this.
    pub(crate) fn reject_non_finite<const N: usize>(
        a: &SMatrix<Real, N, M>,
        w: &SVector<Real, N>,
        limits: &Limits<M>,
    ) -> Option<Self> {
        // x * 0 is 0 for finite x and NaN for NaN or infinities: one sum tests them all, branch-free.
        fn probe<'a>(it: impl Iterator<Item = &'a Real>) -> Real {
            it.fold(0.0, |acc, x| acc + x * 0.0)
        }
        let sum = probe(a.iter()) + probe(w.iter()) + probe(limits.f_min.iter()) + probe(limits.f_max.iter());
        // Crossed limits (f_min > f_max, e.g. narrowed by too large a margin) leave no box to work in.
        let crossed = (0..M).any(|i| limits.f_min[i] > limits.f_max[i]);
        if sum == 0.0 && !crossed { None } else { Some(Self::invalid(limits)) }
    }

    /// The InvalidInput result: f_min (or zeros if even that is not finite) as the set-point.
    pub(crate) fn invalid(limits: &Limits<M>) -> Self {
        let f = if limits.f_min.iter().all(|x| x.is_finite()) { limits.f_min } else { SVector::zeros() };
        TensionResult {
            status: TensionStatus::InvalidInput,
            tensions: f,
            residual: Real::NAN,
            margin: Real::NAN,
            iterations: 0,
        }
    }
}

/// Bound violations below this (N) count as rounding, not infeasibility (f32 tensions near 20 N carry ~2e-6).
pub(crate) const BOUND_TOL: Real = crate::tol(1e-9, 1e-4);

/// The methods, by name, for callers that choose at run time (the CLI and the Python bindings).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// [`closed_form`].
    ClosedForm,
    /// [`improved_closed_form`].
    ImprovedClosedForm,
    /// [`exact`] with a choice of the null-space coordinate.
    Exact(Choice),
    /// [`dykstra`] towards the mean tension (the closed form's target).
    Dykstra,
    /// [`qp`] (Clarabel, std only), minimum norm.
    #[cfg(feature = "std")]
    Qp,
}

/// Tension distribution at a pose computed by [`crate::kinematics::inverse`], by any method.
pub fn distribute<const N: usize, const M: usize>(
    kin: &Kinematics<N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
    method: Method,
) -> TensionResult<M> {
    let a = &kin.structure;
    match method {
        Method::ClosedForm => closed_form(a, w, limits),
        Method::ImprovedClosedForm => improved_closed_form(a, w, limits),
        Method::Exact(choice) => match exact(a, w, limits, choice) {
            Ok(r) => r,
            // Not redundancy one: fall back to the general method aiming at the same target.
            Err(_) => dykstra(a, w, limits, &choice_reference(choice, limits), &DykstraSettings::default()),
        },
        Method::Dykstra => dykstra(a, w, limits, &limits.mean(), &DykstraSettings::default()),
        #[cfg(feature = "std")]
        Method::Qp => qp(a, w, limits, &SVector::zeros()),
    }
}

fn choice_reference<const M: usize>(choice: Choice, limits: &Limits<M>) -> SVector<Real, M> {
    match choice {
        Choice::MinNorm => SVector::zeros(),
        Choice::ClampedClosedForm | Choice::Midpoint => limits.mean(),
    }
}

/// The point of `{f : A f = -w, f_j = fixed_j for j not free}` nearest to `reference` on the free cables.
/// Returns it with the multipliers nu of the equality (`f_F = ref_F - A_F^T nu`), or `None` when the free
/// columns do not span R^n. This one routine is the closed form, each step of the improved closed form
/// and the active-set polish after Dykstra.
pub(crate) fn masked_projection<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    free: &[bool; M],
    fixed: &SVector<Real, M>,
    reference: &SVector<Real, M>,
) -> Option<(SVector<Real, M>, SVector<Real, N>)> {
    let mut af = *a;
    let mut rhs = *w;
    for j in 0..M {
        if free[j] {
            rhs += a.column(j) * reference[j];
        } else {
            af.column_mut(j).fill(0.0);
            rhs += a.column(j) * fixed[j];
        }
    }
    let nu = spd_solve(&(af * af.transpose()), &rhs)?;
    let step = af.transpose() * nu;
    let f = SVector::from_fn(|j, _| if free[j] { reference[j] - step[j] } else { fixed[j] });
    Some((f, nu))
}

#[cfg(test)]
mod tests;
