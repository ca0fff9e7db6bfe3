//! Stiffness: cable stiffness EA / L, the Cartesian stiffness with its tension-dependent geometric term,
//! and the compliance solve dX = K^-1 dW.
//!
//! `K = -d(A f)/dx = A diag(k) A^T + K_g`, where `k_i = EA_i / L_i` and `K_g = -sum_i f_i d(col_i)/dx` at
//! fixed tensions (cdpr-math.md section 6). Displacements are small twists: translation dp and rotation
//! dtheta about the world axes, restricted to the pattern's axes (for the planar pose this is exactly
//! (dx, dy, dphi)). Exit pulleys are treated as fixed points here; their motion changes K by O(r / L).
use crate::Real;
use nalgebra::{Matrix3, SMatrix, SVector};

use crate::error::CoreError;
use crate::kinematics::Kinematics;
use crate::math::{skew, solve};
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// A Cartesian stiffness matrix split into its two parts (N/m, N, N m per rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness<const N: usize> {
    /// Elastic part `A diag(EA / L) A^T`.
    pub elastic: SMatrix<Real, N, N>,
    /// Geometric part from the tensions turning with the cables.
    pub geometric: SMatrix<Real, N, N>,
}

impl<const N: usize> Stiffness<N> {
    /// The total stiffness K = K_e + K_g.
    pub fn total(&self) -> SMatrix<Real, N, N> {
        self.elastic + self.geometric
    }
}

/// Axial stiffness of each cable, EA / L, N/m.
pub fn cable_stiffness<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    kin: &Kinematics<N, M>,
) -> SVector<Real, M> {
    SVector::from_fn(|i, _| robot.cable(i).ea / kin.lengths[i])
}

/// Cartesian stiffness at the pose of `kin` under `tensions` (N).
pub fn cartesian<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    kin: &Kinematics<N, M>,
    tensions: &SVector<Real, M>,
) -> Stiffness<N> {
    let k = cable_stiffness(robot, kin);
    let a = &kin.structure;
    // A diag(k) A^T without the M x M diagonal matrix (two thirds of the flops of the plain product are
    // multiplications by its zeros), on the upper triangle.
    let elastic =
        crate::math::symmetric::<N>(|r, c| (0..M).fold(0.0 as Real, |acc, i| acc + a[(r, i)] * k[i] * a[(c, i)]));
    let planar = P::AXES.len() == 3 && P::AXES[0] == 0 && P::AXES[1] == 1 && P::AXES[2] == 5;
    if planar && kin.units.iter().chain(kin.arms.iter()).all(|v| v.z == 0.0) {
        return Stiffness { elastic, geometric: planar_geometric(kin, tensions) };
    }
    let mut g6 = SMatrix::<Real, 6, 6>::zeros();
    for i in 0..M {
        let (t, r, l, f) = (kin.units[i], kin.arms[i], kin.free_lengths[i], tensions[i]);
        let p = Matrix3::identity() - t * t.transpose();
        let (sr, st) = (skew(&r), skew(&t));
        let blocks = [
            (0, 0, p * (f / l)),
            (0, 3, -(p * sr) * (f / l)),
            (3, 0, (sr * p) * (f / l)),
            (3, 3, -(st * sr) * f - (sr * p * sr) * (f / l)),
        ];
        for (r, c, b) in blocks {
            let mut view = g6.fixed_view_mut::<3, 3>(r, c);
            view += b;
        }
    }
    let geometric = SMatrix::from_fn(|r, c| g6[(P::AXES[r], P::AXES[c])]);
    Stiffness { elastic, geometric }
}

/// The planar form of K_g (cdpr-math.md section 6), for (x, y, phi) with every vector in the plane:
/// `sum_i (f_i / L_i) [[P, P E r], [r^T E^T P, r^T E^T P E r]] + f_i [[0, 0], [0, r^T t]]` with
/// `P = I - t t^T` and `E` the rotation by +90 degrees. Equal to the general form, at a fraction of
/// its cost (the hybrid loop evaluates it every cycle).
fn planar_geometric<const N: usize, const M: usize>(
    kin: &Kinematics<N, M>,
    f: &SVector<Real, M>,
) -> SMatrix<Real, N, N> {
    let mut g = SMatrix::<Real, N, N>::zeros();
    for i in 0..M {
        let (t, r) = (kin.units[i], kin.arms[i]);
        let c = f[i] / kin.free_lengths[i];
        let (p00, p01, p11) = (1.0 - t.x * t.x, -t.x * t.y, 1.0 - t.y * t.y);
        // E r = (-r_y, r_x); P E r:
        let er = (-r.y, r.x);
        let per = (p00 * er.0 + p01 * er.1, p01 * er.0 + p11 * er.1);
        let rr = er.0 * per.0 + er.1 * per.1;
        g[(0, 0)] += c * p00;
        g[(0, 1)] += c * p01;
        g[(1, 0)] += c * p01;
        g[(1, 1)] += c * p11;
        g[(0, 2)] += c * per.0;
        g[(1, 2)] += c * per.1;
        g[(2, 0)] += c * per.0;
        g[(2, 1)] += c * per.1;
        g[(2, 2)] += c * rr + f[i] * (r.x * t.x + r.y * t.y);
    }
    g
}

/// Compliance solve `dX = (K + eps I)^-1 dW`, with `eps` a small regularisation (0 for none).
/// Errors when K is singular to working precision (a pose at a singularity, or slack cables).
pub fn compliance_solve<const N: usize>(
    k: &SMatrix<Real, N, N>,
    dw: &SVector<Real, N>,
    eps: Real,
) -> Result<SVector<Real, N>, CoreError> {
    let mut reg = *k;
    for i in 0..N {
        reg[(i, i)] += eps;
    }
    solve(&reg, dw).ok_or(CoreError::Singular { what: "Cartesian stiffness" })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{inverse, inverse_unchecked};
    use crate::seed;
    use crate::tension::{Limits, closed_form};

    /// K from finite differences of the net cable wrench -A f(x), with tensions from linear springs
    /// at fixed rest lengths: f(x) = f0 + EA/L0 (L(x) - L0).
    fn fd_stiffness(robot: &crate::SeedRobot, x: SVector<Real, 3>, f0: SVector<Real, 4>) -> SMatrix<Real, 3, 3> {
        let k0 = inverse(robot, &x).unwrap();
        let stiff = cable_stiffness(robot, &k0);
        let wrench = |x: &SVector<Real, 3>| {
            let k = inverse_unchecked(robot, x).unwrap();
            let f = f0 + stiff.component_mul(&(k.lengths - k0.lengths));
            -(k.structure * f)
        };
        let h = 1e-7;
        SMatrix::from_fn(|r, c| {
            let mut e = SVector::<Real, 3>::zeros();
            e[c] = h;
            (wrench(&(x + e))[r] - wrench(&(x - e))[r]) / (2.0 * h)
        })
    }

    #[test]
    fn cartesian_stiffness_matches_finite_differences() {
        let robot = seed::robot();
        for x in [seed::circle_pose(0.0), SVector::from([-0.2, 0.1, 0.3]), SVector::from([0.1, -0.3, -0.25])] {
            let kin = inverse(&robot, &x).unwrap();
            let f = closed_form(&kin.structure, &SVector::zeros(), robot.limits()).tensions;
            let k = cartesian(&robot, &kin, &f).total();
            let fd = fd_stiffness(&robot, x, f);
            // Central differences with h = 1e-7 m: truncation ~h^2 K''' and rounding ~1e-16 * 2e4 N / h;
            // both stay below 1e-6 of the largest entry (~4e4 N/m).
            let rel = (k - fd).abs().max() / fd.abs().max();
            assert!(rel < 1e-6, "relative error {rel:e} at {x}");
        }
    }

    #[test]
    fn seed_stiffness_at_s0_matches_the_reference() {
        // cdpr-math.md section 6: EA = 1000 N, f = f_CF, units N/mm, N, N mm.
        let mut cables = *seed::robot().cables();
        for c in cables.iter_mut() {
            c.ea = 1000.0;
        }
        let robot = crate::SeedRobot::new(cables).unwrap();
        let kin = inverse(&robot, &seed::circle_pose(0.0)).unwrap();
        let f = closed_form(&kin.structure, &SVector::zeros(), &Limits::uniform(1.0, 20.0)).tensions;
        let s = cartesian(&robot, &kin, &f);
        let ke = [[1.7456, -0.4703, -14.7359], [-0.4703, 2.4810, 75.6568], [-14.7359, 75.6568, 19159.14]];
        let kg = [[0.0277, 0.0044, -0.0394], [0.0044, 0.0135, -0.4640], [-0.0394, -0.4640, -387.83]];
        // SI (N/m, N, N m) to the reference's (N/mm, N, N mm): the force block scales by 1e-3, the
        // mixed entries (N per rad, N m per m) not at all, the moment entry by 1e3.
        for r in 0..3 {
            for c in 0..3 {
                let conv = match (r == 2, c == 2) {
                    (false, false) => 1e-3,
                    (true, true) => 1e3,
                    _ => 1.0,
                };
                let (e, g) = (s.elastic[(r, c)] * conv, s.geometric[(r, c)] * conv);
                // The reference prints 4 decimals (2 for the largest entry): compare to half a unit of
                // the last digit, relative to the entry's size.
                assert!((e - ke[r][c]).abs() < 1e-4 + 1e-5 * ke[r][c].abs(), "K_e[{r},{c}] = {e}");
                assert!((g - kg[r][c]).abs() < 1e-4 + 1e-5 * kg[r][c].abs(), "K_g[{r},{c}] = {g}");
            }
        }
    }

    #[test]
    fn planar_fast_path_equals_the_general_form() {
        // The general 6 x 6 form, restricted to (x, y, phi), must give the same K_g.
        let robot = seed::robot();
        let kin = inverse(&robot, &SVector::from([-0.1, 0.2, 0.4])).unwrap();
        let f = SVector::from([3.0, 7.0, 11.0, 5.0]);
        let fast = planar_geometric(&kin, &f);
        let mut g6 = SMatrix::<Real, 6, 6>::zeros();
        for i in 0..4 {
            let (t, r, l) = (kin.units[i], kin.arms[i], kin.free_lengths[i]);
            let p = Matrix3::identity() - t * t.transpose();
            let (sr, st) = (skew(&r), skew(&t));
            let blocks =
                [(0, 0, p / l), (0, 3, -(p * sr) / l), (3, 0, (sr * p) / l), (3, 3, -(st * sr) - (sr * p * sr) / l)];
            for (a, b, m) in blocks {
                let mut v = g6.fixed_view_mut::<3, 3>(a, b);
                v += m * f[i];
            }
        }
        let general = SMatrix::<Real, 3, 3>::from_fn(|r, c| g6[([0, 1, 5][r], [0, 1, 5][c])]);
        // Same arithmetic in another order: agreement to rounding.
        assert!((fast - general).abs().max() < 1e-12 * general.abs().max());
    }

    #[test]
    fn compliance_undoes_stiffness_and_rejects_singular_matrices() {
        let robot = seed::robot();
        let kin = inverse(&robot, &seed::circle_pose(1.0)).unwrap();
        let f = closed_form(&kin.structure, &SVector::zeros(), robot.limits()).tensions;
        let k = cartesian(&robot, &kin, &f).total();
        let dw = SVector::from([2.0, -1.0, 0.01]);
        let dx = compliance_solve(&k, &dw, 0.0).unwrap();
        // K is well conditioned here (cond ~ 1e4), so the round trip holds to ~1e-12 relative.
        assert!((k * dx - dw).norm() < 1e-9);
        assert!(compliance_solve(&SMatrix::<Real, 3, 3>::zeros(), &dw, 0.0).is_err());
    }
}
