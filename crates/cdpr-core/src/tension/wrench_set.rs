//! The available wrench set `Z = {A f : f_min <= f <= f_max}` (a zonotope) and distances to its facets.
//!
//! Its facets have normals orthogonal to n - 1 of the columns, so testing
//! `|n^T (p - A f_m)| <= sum_k (Delta_k / 2) |n^T a_k|` on every such normal is exact for any m and n
//! (hyperplane shifting, cdpr-math.md section 3). Dykstra uses it as a certificate of infeasibility; the
//! workspace module builds its capacity margin on it.
use crate::Real;
use nalgebra::{SMatrix, SVector};

use super::Limits;
use crate::math::{for_each_facet_normal, spd_factor};

/// The smallest signed distance from the points `points` emits to the facets of Z, in the units of A's
/// rows: non-negative exactly when every point lies in Z. `-inf` when A has rank below n (Z is flat).
pub(crate) fn wrench_set_margin<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    limits: &Limits<M>,
    mut points: impl FnMut(&mut dyn FnMut(SVector<Real, N>)),
) -> Real {
    if spd_factor(&crate::math::gram(a)).is_none() {
        return Real::NEG_INFINITY;
    }
    let centre = a * limits.mean();
    let half = (limits.f_max - limits.f_min) * 0.5;
    let mut margin = Real::INFINITY;
    for_each_facet_normal(a, |n| {
        let d: Real = (0..M).map(|k| half[k] * n.dot(&a.column(k)).abs()).sum();
        let nc = n.dot(&centre);
        points(&mut |p| margin = margin.min(d - (n.dot(&p) - nc).abs()));
    });
    margin
}

/// True when `-w` is certainly outside Z (so no tensions within the limits balance `w`), beyond 1e-9.
pub(crate) fn outside_wrench_set<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
) -> bool {
    wrench_set_margin(a, limits, |emit| emit(-w)) < -1e-9
}
