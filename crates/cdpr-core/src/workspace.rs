//! Workspace conditions: wrench closure, wrench feasibility for a required wrench box, capacity margin,
//! and (std) their evaluation over a grid of poses.
//!
//! The available wrench set is the zonotope `Z = A f_m + sum_k (Delta_k / 2) [-1, 1] a_k`; a wrench w is
//! feasible when `-w` lies in Z. Its facets have normals orthogonal to n - 1 of the columns, so testing
//! `|n^T (-w - A f_m)| <= sum_k (Delta_k / 2) |n^T a_k|` on every such normal is exact for any m and n
//! (hyperplane shifting, cdpr-math.md section 3). Moments are divided by the robot's characteristic length
//! so that margins are in newtons.
use crate::Real;
use nalgebra::{SMatrix, SVector};

use crate::kinematics::Kinematics;
use crate::math::{for_each_facet_normal, spd_factor};
use crate::pattern::MotionPattern;
use crate::platform::Platform;
use crate::robot::Robot;
use crate::tension::{Limits, null_vector, wrench_set_margin};

/// An axis-aligned box of wrenches that must all be balanced (e.g. +-2 N of disturbance force).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchBox<const N: usize> {
    /// Lower corner (N, N m).
    pub lower: SVector<Real, N>,
    /// Upper corner (N, N m).
    pub upper: SVector<Real, N>,
}

impl<const N: usize> WrenchBox<N> {
    /// A single wrench.
    pub fn point(w: SVector<Real, N>) -> Self {
        WrenchBox { lower: w, upper: w }
    }

    /// `+-force` on each force axis and `+-moment` on each moment axis of pattern `P`.
    pub fn symmetric<P: MotionPattern<N>>(force: Real, moment: Real) -> Self {
        let upper = SVector::from_fn(|i, _| if P::AXES[i] < 3 { force } else { moment });
        WrenchBox { lower: -upper, upper }
    }

    /// Vertex k (0 <= k < 2^N) of the box; degenerate axes repeat vertices, which is harmless.
    pub fn vertex(&self, k: usize) -> SVector<Real, N> {
        SVector::from_fn(|i, _| if (k >> i) & 1 == 1 { self.upper[i] } else { self.lower[i] })
    }

    /// Number of distinct vertices, `2^(axes with non-zero width)`.
    pub fn vertex_count(&self) -> usize {
        1 << (0..N).filter(|&i| self.upper[i] != self.lower[i]).count()
    }

    /// The distinct vertices, visited in order.
    pub fn for_each_vertex(&self, mut f: impl FnMut(SVector<Real, N>)) {
        let wide: [bool; N] = core::array::from_fn(|i| self.upper[i] != self.lower[i]);
        'outer: for k in 0..(1usize << N) {
            for (i, &w) in wide.iter().enumerate() {
                if !w && (k >> i) & 1 == 1 {
                    continue 'outer;
                }
            }
            f(self.vertex(k));
        }
    }
}

/// Wrench closure: every wrench can be balanced by non-negative tensions. For m = n + 1 the null vector
/// has entries of one sign; otherwise no facet normal of the column cone has all columns on one side.
pub fn wrench_closure<const N: usize, const M: usize>(a: &SMatrix<Real, N, M>) -> bool {
    if spd_factor(&crate::math::gram(a)).is_none() {
        return false;
    }
    if M == N + 1 {
        // Relative to |h| = 1; entries this small put the pose on the closure boundary.
        return null_vector(a).is_some_and(|h| h.iter().all(|&x| x > 1e-12));
    }
    let scale = a.iter().fold(0.0 as Real, |m, x| m.max(x.abs()));
    let mut closure = true;
    for_each_facet_normal(a, |n| {
        let (mut pos, mut neg) = (false, false);
        for k in 0..M {
            let d = n.dot(&a.column(k));
            pos |= d > 1e-12 * scale;
            neg |= d < -1e-12 * scale;
        }
        closure &= pos && neg;
    });
    closure
}

/// The tension factor min h / max h for redundancy one (Pham et al. 2009); 0 when not wrench-closure.
pub fn tension_factor<const N: usize, const M: usize>(a: &SMatrix<Real, N, M>) -> Real {
    match null_vector(a) {
        Some(h) if h.iter().all(|&x| x > 0.0) => h.min() / h.max(),
        _ => 0.0,
    }
}

/// Capacity margin, N: the smallest distance from any required wrench (as `-w`) to a facet of the
/// available wrench set, in the row-scaled wrench space. Non-negative exactly when the whole box is
/// feasible. `row_scale` multiplies each wrench row (1 for forces, 1 / length for moments).
/// Returns `-inf` when A has rank below n.
pub fn capacity_margin<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, M>,
    limits: &Limits<M>,
    required: &WrenchBox<N>,
    row_scale: &SVector<Real, N>,
) -> Real {
    let a_s = SMatrix::<Real, N, M>::from_fn(|r, c| a[(r, c)] * row_scale[r]);
    // The tensions must supply -w for every required w; the vertices of the box suffice (Z is convex).
    wrench_set_margin(&a_s, limits, |emit| {
        required.for_each_vertex(|w| emit(-SVector::from_fn(|i, _| w[i] * row_scale[i])))
    })
}

/// Rows scales for pattern `P`: 1 for forces, 1 / `length` for moments.
pub fn row_scale<P: MotionPattern<N>, const N: usize>(length: Real) -> SVector<Real, N> {
    SVector::from_fn(|i, _| if P::AXES[i] < 3 { 1.0 } else { 1.0 / length })
}

/// Wrench feasibility of one pose for a box of required wrenches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feasibility {
    /// Every wrench of the box can be balanced within the limits.
    pub feasible: bool,
    /// Capacity margin, N (moments divided by the robot's characteristic length).
    pub margin: Real,
    /// The pose is wrench-closure.
    pub closure: bool,
}

/// Wrench closure and wrench feasibility of `robot` at the pose of `kin`.
pub fn feasibility<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    kin: &Kinematics<N, M>,
    required: &WrenchBox<N>,
) -> Feasibility {
    let scale = row_scale::<P, N>(robot.characteristic_length());
    let margin = capacity_margin(&kin.structure, robot.limits(), required, &scale);
    Feasibility { feasible: margin >= 0.0, margin, closure: wrench_closure(&kin.structure) }
}

/// [`feasibility`] with the platform's weight at the pose of `kin` added to every wrench of `required`
/// (as given without `weight`): what the cables must hold when gravity acts on the platform.
pub fn feasibility_with_weight<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    kin: &Kinematics<N, M>,
    required: &WrenchBox<N>,
    weight: Option<&Platform>,
) -> Feasibility {
    let Some(platform) = weight else { return feasibility(robot, kin, required) };
    let w = platform.weight::<P, N>(&kin.pose);
    feasibility(robot, kin, &WrenchBox { lower: required.lower + w, upper: required.upper + w })
}

#[cfg(feature = "std")]
pub use grid::{Grid, axis_of, planar_grid, slice_grid};

#[cfg(feature = "std")]
mod grid {
    use super::*;
    use crate::PlanarRobot;
    use crate::kinematics::inverse;

    /// A planar grid of wrench-feasibility results, row-major in y then x (index `iy * nx + ix`).
    #[derive(Debug, Clone, PartialEq)]
    pub struct Grid {
        /// x coordinates of the columns, m.
        pub xs: Vec<Real>,
        /// y coordinates of the rows, m.
        pub ys: Vec<Real>,
        /// Capacity margin per point, N; `-inf` outside the frame or at singular poses.
        pub margin: Vec<Real>,
    }

    impl Grid {
        /// Whether point (ix, iy) is wrench-feasible.
        pub fn feasible(&self, ix: usize, iy: usize) -> bool {
            self.margin[iy * self.xs.len() + ix] >= 0.0
        }

        /// Fraction of feasible points.
        pub fn feasible_fraction(&self) -> Real {
            self.margin.iter().filter(|m| **m >= 0.0).count() as Real / self.margin.len().max(1) as Real
        }
    }

    /// Evaluates wrench feasibility on an nx x ny grid over [x0, x1] x [y0, y1] at orientation `phi`,
    /// split over the machine's cores.
    #[allow(clippy::too_many_arguments)]
    pub fn planar_grid<const M: usize>(
        robot: &PlanarRobot<M>,
        x: (Real, Real),
        y: (Real, Real),
        nx: usize,
        ny: usize,
        phi: Real,
        required: &WrenchBox<3>,
    ) -> Grid {
        slice_grid(robot, x, y, nx, ny, &SVector::from([0.0, 0.0, phi]), required, None)
    }

    /// Evaluates wrench feasibility on an nx x ny grid of x over [x0, x1] and y over [y0, y1], every
    /// other pose coordinate taken from `rest` (a spatial robot's height and orientation, a planar
    /// pose's phi), split over the machine's cores. With `weight`, the platform's weight at each pose
    /// is added to every wrench of `required`.
    #[allow(clippy::too_many_arguments)]
    pub fn slice_grid<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
        robot: &Robot<P, N, M>,
        x: (Real, Real),
        y: (Real, Real),
        nx: usize,
        ny: usize,
        rest: &SVector<Real, N>,
        required: &WrenchBox<N>,
        weight: Option<&Platform>,
    ) -> Grid {
        let lin = |(a, b): (Real, Real), n: usize| -> Vec<Real> {
            (0..n).map(|i| if n == 1 { a } else { a + (b - a) * i as Real / (n - 1) as Real }).collect()
        };
        let (xs, ys) = (lin(x, nx), lin(y, ny));
        let mut margin = vec![Real::NEG_INFINITY; nx * ny];
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(ny.max(1));
        let rows_per = ny.div_ceil(threads.max(1)).max(1);
        let (ix, iy) = (axis_of::<P, N>(0), axis_of::<P, N>(1));
        std::thread::scope(|s| {
            for (chunk_index, chunk) in margin.chunks_mut(rows_per * nx.max(1)).enumerate() {
                let (xs, ys) = (&xs, &ys);
                s.spawn(move || {
                    for (k, out) in chunk.iter_mut().enumerate() {
                        let row = chunk_index * rows_per + k / nx;
                        let mut pose = *rest;
                        if let (Some(ix), Some(iy)) = (ix, iy) {
                            (pose[ix], pose[iy]) = (xs[k % nx], ys[row]);
                        }
                        if let Ok(kin) = inverse(robot, &pose) {
                            *out = feasibility_with_weight(robot, &kin, required, weight).margin;
                        }
                    }
                });
            }
        });
        Grid { xs, ys, margin }
    }

    /// The pose coordinate of spatial axis `axis` (0 = x, 1 = y, 2 = z, 5 = rotation about z).
    pub fn axis_of<P: MotionPattern<N>, const N: usize>(axis: usize) -> Option<usize> {
        P::AXES.iter().position(|&a| a == axis)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse;
    use crate::pattern::PlanarPose;
    use crate::seed;
    use crate::tension::{Choice, exact};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// The facet test and the per-vertex lambda-interval test are two exact answers to one question.
        #[test]
        fn capacity_margin_agrees_with_the_exact_method_on_every_vertex(
            x in -(0.8 as Real)..0.55, y in -(0.6 as Real)..0.8, phi in -(0.4 as Real)..0.4, force in (0.0 as Real)..12.0, moment in (0.0 as Real)..0.3,
        ) {
            let robot = seed::robot();
            let Ok(k) = inverse(&robot, &SVector::from([x, y, phi])) else { return Ok(()) };
            let required = WrenchBox::symmetric::<PlanarPose>(force, moment);
            let f = feasibility(&robot, &k, &required);
            let mut all = true;
            required.for_each_vertex(|w| {
                all &= exact(&k.structure, &w, robot.limits(), Choice::MinNorm).unwrap().is_feasible();
            });
            // Exactly on a facet the two may round differently: skip margins within 1e-9 N of zero.
            prop_assume!(f.margin.abs() > 1e-9);
            prop_assert_eq!(f.feasible, all, "margin {}", f.margin);
        }

        #[test]
        fn general_closure_test_agrees_with_the_null_vector(x in -(0.9 as Real)..0.65, y in -(0.65 as Real)..0.85, phi in -(1.5 as Real)..1.5) {
            let robot = seed::literal();
            let Ok(k) = inverse(&robot, &SVector::from([x, y, phi])) else { return Ok(()) };
            let h = null_vector(&k.structure).unwrap();
            let mut by_facets = true;
            // The facet form of the test, which serves m > n + 1, applied to m = n + 1 for comparison.
            for_each_facet_normal(&k.structure, |n| {
                let d: [Real; 4] = core::array::from_fn(|c| n.dot(&k.structure.column(c)));
                by_facets &= d.iter().any(|&v| v > 1e-12) && d.iter().any(|&v| v < -1e-12);
            });
            prop_assume!(h.min().abs() > 1e-9); // away from the closure boundary
            prop_assert_eq!(by_facets, wrench_closure(&k.structure));
        }
    }

    #[test]
    fn seed_circle_is_wrench_feasible_for_a_2_newton_disturbance() {
        let robot = seed::robot();
        let required = WrenchBox::symmetric::<PlanarPose>(2.0, 0.0);
        for deg in 0..360 {
            let k = inverse(&robot, &seed::circle_pose((deg as Real).to_radians())).unwrap();
            let f = feasibility(&robot, &k, &required);
            assert!(f.closure && f.feasible, "s = {deg}: margin {}", f.margin);
        }
        // The literal wiring fails at s = 200 (inside the lost arc) even for w = 0.
        let k = inverse(&seed::literal(), &seed::circle_pose((200 as Real).to_radians())).unwrap();
        let f = feasibility(&seed::literal(), &k, &WrenchBox::point(SVector::zeros()));
        assert!(!f.closure && !f.feasible);
    }

    #[test]
    fn grid_matches_pointwise_evaluation_and_excludes_the_outside() {
        let robot = seed::robot();
        let required = WrenchBox::symmetric::<PlanarPose>(2.0, 0.0);
        let g = planar_grid(&robot, (-1.0, 0.8), (-0.8, 1.0), 37, 29, 0.0, &required);
        for iy in 0..29 {
            for ix in 0..37 {
                let pose = SVector::from([g.xs[ix], g.ys[iy], 0.0]);
                let expect = inverse(&robot, &pose).is_ok_and(|k| feasibility(&robot, &k, &required).feasible);
                assert_eq!(g.feasible(ix, iy), expect, "({ix}, {iy})");
            }
        }
        let frac = g.feasible_fraction();
        assert!(frac > 0.2 && frac < 0.9, "a seed-frame grid is partly feasible: {frac}");
    }
}
