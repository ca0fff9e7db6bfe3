//! The Clarabel QP (std): the oracle the tests hold the no_std methods against (cdpr-math.md 2.6).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT, ZeroConeT,
};
use nalgebra::{SMatrix, SVector};

use super::{Infeasibility, Limits, TensionResult, TensionStatus};

/// `min 1/2 |f - reference|^2` subject to `A f = -w` and the limits, by Clarabel's interior point.
pub fn qp<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, M>,
    w: &SVector<f64, N>,
    limits: &Limits<M>,
    reference: &SVector<f64, M>,
) -> TensionResult<M> {
    if let Some(bad) = TensionResult::reject_non_finite(a, w, limits) {
        return bad;
    }
    if !reference.iter().all(|x| x.is_finite()) {
        return TensionResult::invalid(limits);
    }
    let p = CscMatrix::identity(M);
    let q: Vec<f64> = reference.iter().map(|r| -r).collect();
    // Constraint rows: A f + s = -w (zero cone), f + s = f_max, -f + s = -f_min (non-negative cones).
    let rows = N + 2 * M;
    let mut dense = vec![vec![0.0; M]; rows];
    for r in 0..N {
        for c in 0..M {
            dense[r][c] = a[(r, c)];
        }
    }
    for c in 0..M {
        dense[N + c][c] = 1.0;
        dense[N + M + c][c] = -1.0;
    }
    let ac = dense_to_csc(&dense, M);
    let mut b = Vec::with_capacity(rows);
    b.extend(w.iter().map(|x| -x));
    b.extend(limits.f_max.iter().copied());
    b.extend(limits.f_min.iter().map(|x| -x));
    let cones: [SupportedConeT<f64>; 2] = [ZeroConeT(N), NonnegativeConeT(2 * M)];
    let Ok(settings) = DefaultSettingsBuilder::default()
        .verbose(false)
        // Tighter than the defaults (1e-8) so the oracle sits well inside the tests' 1e-6 N tolerance.
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
    else {
        return TensionResult::rank_deficient(a, w, limits);
    };
    let Ok(mut solver) = DefaultSolver::new(&p, &q, &ac, &b, &cones, settings) else {
        return TensionResult::rank_deficient(a, w, limits);
    };
    solver.solve();
    let iterations = solver.solution.iterations;
    let f = SVector::from_iterator(solver.solution.x.iter().copied());
    let status = match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => TensionStatus::Feasible,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            TensionStatus::Infeasible(Infeasibility::SolverInfeasible)
        }
        _ => TensionStatus::NotConverged,
    };
    let f = if status == TensionStatus::Feasible { f } else { limits.clamp(&limits.mean()) };
    TensionResult::new(a, w, limits, f, status, iterations)
}

fn dense_to_csc(rows: &[Vec<f64>], ncols: usize) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in 0..ncols {
        for (r, row) in rows.iter().enumerate() {
            if row[c] != 0.0 {
                rowval.push(r);
                nzval.push(row[c]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows.len(), ncols, colptr, rowval, nzval)
}
