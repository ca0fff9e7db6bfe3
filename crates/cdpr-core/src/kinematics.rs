//! Inverse kinematics (seed eq. 2), the structure matrix (eq. 5) and cable speeds.
//!
//! `l_i = a_i - p - R b_i`, `L_i = |l_i|`, `t_i = l_i / L_i` (from the platform towards the anchor), and
//! column i of `A = C^T` is `[t_i ; (R b_i) x t_i]` on the pattern's axes. With a pulley, the exit point C_i
//! replaces a_i in `t_i` and `L_i = l_free + r * wrap` (cdpr-math.md section 8). Either way
//! `dL/dt = -A^T T(x) dx/dt`.
#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "`!(x > y)` is also true for NaN: that is how these checks refuse NaN, and why they are written so"
)]

use crate::Real;
use nalgebra::{SMatrix, SVector, Vector3};

use crate::error::CoreError;
use crate::math::all_finite;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// Everything inverse kinematics knows about one pose. The tension, wrench and stiffness functions take
/// this value, so they can never see a structure matrix from another pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics<const N: usize, const M: usize> {
    /// The pose this was computed for.
    pub pose: SVector<Real, N>,
    /// Cable lengths L_i, m (pulley-corrected where pulleys are configured).
    pub lengths: SVector<Real, M>,
    /// Unit vectors t_i, world frame, from the attachment towards the exit point.
    pub units: [Vector3<Real>; M],
    /// Arms r_i = R b_i, world frame, m.
    pub arms: [Vector3<Real>; M],
    /// Exit points (the anchors, or the pulley exit points), world frame, m.
    pub exits: [Vector3<Real>; M],
    /// Straight free length from exit point to attachment, m (equals `lengths` without pulleys).
    pub free_lengths: SVector<Real, M>,
    /// Structure matrix A = C^T (n x m).
    pub structure: SMatrix<Real, N, M>,
}

impl<const N: usize, const M: usize> Kinematics<N, M> {
    /// All zeros: storage for [`inverse_into`], which fills it. Always inlined: out of line, the
    /// ATmega2560 build made it in a temporary and copied that out (3 000 cycles a call).
    #[inline(always)]
    pub fn zeros() -> Self {
        Kinematics {
            pose: SVector::zeros(),
            lengths: SVector::zeros(),
            units: [Vector3::zeros(); M],
            arms: [Vector3::zeros(); M],
            exits: [Vector3::zeros(); M],
            free_lengths: SVector::zeros(),
            structure: SMatrix::zeros(),
        }
    }

    /// Cable speeds dL/dt, m/s, for a pose-coordinate rate `pose_rate` (`-A^T T(x) x'`).
    pub fn cable_speeds<P: MotionPattern<N>>(&self, pose_rate: &SVector<Real, N>) -> SVector<Real, M> {
        let twist = if P::IDENTITY_RATE_MAP { *pose_rate } else { P::rate_map(&self.pose) * pose_rate };
        -(self.structure.transpose() * twist)
    }
}

/// Checks that a pose is finite and that its position lies inside the frame (the anchors' bounding box).
pub fn check_pose<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
) -> Result<(), CoreError> {
    check_finite(pose)?;
    check_frame(robot, &P::placement(pose).0)
}

fn check_finite<const N: usize>(pose: &SVector<Real, N>) -> Result<(), CoreError> {
    if all_finite(pose) { Ok(()) } else { Err(CoreError::NotFinite { what: "pose" }) }
}

fn check_frame<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    p: &Vector3<Real>,
) -> Result<(), CoreError> {
    let (lo, hi) = (robot.frame_min(), robot.frame_max());
    // Planar patterns live in z = 0 whatever the anchors' heights; spatial ones are bounded on all axes.
    let axes = if P::PLANAR { 2 } else { 3 };
    for axis in 0..axes {
        // A tolerance of 1 nm keeps poses exactly on the frame's edge valid despite rounding.
        if p[axis] < lo[axis] - 1e-9 || p[axis] > hi[axis] + 1e-9 {
            return Err(CoreError::OutsideFrame { axis, value: p[axis], min: lo[axis], max: hi[axis] });
        }
    }
    Ok(())
}

/// Inverse kinematics and structure matrix of `robot` at `pose`.
#[inline]
pub fn inverse<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
) -> Result<Kinematics<N, M>, CoreError> {
    let mut k = Kinematics::zeros();
    inverse_into(robot, pose, &mut k)?;
    Ok(k)
}

/// [`inverse`] into caller-owned storage (the Model/Data split): no copy of the result, which is what
/// a control loop that runs it every cycle wants. On error `out` holds partial values.
#[inline]
pub fn inverse_into<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
    out: &mut Kinematics<N, M>,
) -> Result<(), CoreError> {
    check_finite(pose)?;
    let (p, rot) = P::placement(pose);
    check_frame(robot, &p)?;
    fill(robot, pose, &p, &rot, out)
}

/// Cable lengths only (m), without unit vectors or the structure matrix: for callers that need just
/// the lengths (the hybrid loop's second IK, batch IK in the bindings). Pulleys take the full path.
#[inline]
pub fn lengths<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
) -> Result<SVector<Real, M>, CoreError> {
    check_finite(pose)?;
    let (p, rot) = P::placement(pose);
    check_frame(robot, &p)?;
    if robot.has_pulleys() {
        let mut k = Kinematics::zeros();
        fill(robot, pose, &p, &rot, &mut k)?;
        return Ok(k.lengths);
    }
    let (anchors, attachments) = (robot.anchors(), robot.attachments());
    // `sqrt(norm_squared)` is nalgebra's `norm`, through the core's own sqrt (avr-libc's on the Mega).
    let l = SVector::<Real, M>::from_fn(|i, _| {
        crate::math::sqrt((anchors[i] - p - P::arm(&rot, &attachments[i])).norm_squared())
    });
    check_lengths(&l).map(|()| l)
}

/// Inverse kinematics without the frame check (the pose must still be finite). Forward kinematics
/// and the simulator use it on intermediate poses that may stray outside the frame.
pub fn inverse_unchecked<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
) -> Result<Kinematics<N, M>, CoreError> {
    let mut k = Kinematics::zeros();
    inverse_unchecked_into(robot, pose, &mut k)?;
    Ok(k)
}

/// [`inverse_unchecked`] into caller-owned storage (no copy of the result).
pub fn inverse_unchecked_into<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
    out: &mut Kinematics<N, M>,
) -> Result<(), CoreError> {
    check_finite(pose)?;
    let (p, rot) = P::placement(pose);
    fill(robot, pose, &p, &rot, out)
}

/// [`inverse_unchecked_into`] at a placement given directly (position `p`, rotation `rot`), with
/// `pose` only recorded: a simulator that integrates the rotation itself (not through the pose's
/// Euler angles, singular at some orientations) takes its cable geometry from here.
pub fn inverse_placed_into<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
    p: &Vector3<Real>,
    rot: &nalgebra::Matrix3<Real>,
    out: &mut Kinematics<N, M>,
) -> Result<(), CoreError> {
    check_finite(pose)?;
    if !(p.iter().chain(rot.iter()).all(|x| x.is_finite())) {
        return Err(CoreError::NotFinite { what: "placement" });
    }
    fill(robot, pose, p, rot, out)
}

#[inline(always)]
fn fill<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    pose: &SVector<Real, N>,
    p: &Vector3<Real>,
    rot: &nalgebra::Matrix3<Real>,
    k: &mut Kinematics<N, M>,
) -> Result<(), CoreError> {
    k.pose = *pose;
    if !robot.has_pulleys() {
        // The common case, on packed arrays and without the pulley branch.
        let (anchors, attachments) = (robot.anchors(), robot.attachments());
        for i in 0..M {
            let r = P::arm(rot, &attachments[i]);
            let l = anchors[i] - p - r;
            let free = crate::math::sqrt(l.norm_squared());
            let t = l * (1.0 / free);
            k.units[i] = t;
            k.arms[i] = r;
            k.exits[i] = anchors[i];
            k.free_lengths[i] = free;
            k.lengths[i] = free;
            k.structure.set_column(i, &P::column(&t, &r));
        }
        return check_lengths(&k.free_lengths);
    }
    for (i, c) in robot.cables().iter().enumerate() {
        let r = P::arm(rot, &c.attachment);
        let b = p + r;
        let (exit, length) = match &c.pulley {
            None => (c.anchor, None),
            Some(pulley) => {
                let e = pulley.exit(&c.anchor, &b).ok_or(CoreError::InsidePulley { cable: i })?;
                (e.exit, Some(e.free_length + pulley.radius * e.wrap))
            }
        };
        let l = exit - b;
        let free = crate::math::sqrt(l.norm_squared());
        let t = l * (1.0 / free);
        k.units[i] = t;
        k.arms[i] = r;
        k.exits[i] = exit;
        k.free_lengths[i] = free;
        k.lengths[i] = length.unwrap_or(free);
        k.structure.set_column(i, &P::column(&t, &r));
    }
    check_lengths(&k.free_lengths)
}

/// Checked after the loop so that the loop has no early exit; below 1 um a cable's direction is
/// numerical noise, and such a pose is a collision with the anchor.
fn check_lengths<const M: usize>(free_lengths: &SVector<Real, M>) -> Result<(), CoreError> {
    match free_lengths.iter().position(|&f| !(f > 1e-6)) {
        Some(cable) => Err(CoreError::ZeroLength { cable }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::PlanarPose;
    use crate::pulley::Pulley;
    use crate::seed;

    fn pose(x: Real, y: Real, phi: Real) -> SVector<Real, 3> {
        SVector::from([x, y, phi])
    }

    #[test]
    fn seed_structure_matrix_at_s0_matches_the_reference() {
        // cdpr-math.md section 4, s = 0, crossed wiring; the moment row there is in N mm.
        let k = inverse(&seed::robot(), &pose(0.225, -0.110, 0.0)).unwrap();
        let expect = [
            [0.4588, 0.3642, -0.7919, -0.9063],
            [-0.8885, 0.9313, 0.6107, -0.4227],
            [-67.3677, 64.7768, -70.1282, 66.4475],
        ];
        for (r, row) in expect.iter().enumerate() {
            for (c, &e) in row.iter().enumerate() {
                let scale = if r == 2 { 1e3 } else { 1.0 };
                // The reference prints 4 decimals.
                assert!((k.structure[(r, c)] * scale - e).abs() < 6e-5, "A[{r},{c}]");
            }
        }
    }

    #[test]
    fn cable_speeds_are_the_derivative_of_the_lengths() {
        let robot = seed::robot();
        let x = pose(-0.1, 0.05, 0.2);
        let v = pose(0.3, -0.2, 0.7);
        let h = 1e-6;
        let k = inverse(&robot, &x).unwrap();
        let fd = (inverse(&robot, &(x + v * h)).unwrap().lengths - inverse(&robot, &(x - v * h)).unwrap().lengths)
            / (2.0 * h);
        // Central differences: truncation ~h^2 * L''' ~ 1e-12, rounding ~1e-16 / 1e-6 = 1e-10.
        assert!((k.cable_speeds::<PlanarPose>(&v) - fd).abs().max() < 1e-8);
    }

    #[test]
    fn pulley_lengths_have_the_exit_direction_as_gradient() {
        // With a swivelling pulley, dL/dx = -A^T still holds with t taken from the exit point.
        let mut cables = *seed::robot().cables();
        for c in cables.iter_mut() {
            c.pulley = Pulley::with_axis(0.015, Vector3::new(0.0, 0.0, 1.0));
            c.anchor.z = -0.015;
        }
        let robot = crate::SeedRobot::new(cables).unwrap();
        let x = pose(0.05, -0.1, 0.1);
        let k = inverse(&robot, &x).unwrap();
        let h = 1e-6;
        for dir in 0..3 {
            let mut e = pose(0.0, 0.0, 0.0);
            e[dir] = 1.0;
            let fd = (inverse(&robot, &(x + e * h)).unwrap().lengths - inverse(&robot, &(x - e * h)).unwrap().lengths)
                / (2.0 * h);
            let an = k.cable_speeds::<PlanarPose>(&e);
            // Same finite-difference budget as above.
            assert!((an - fd).abs().max() < 1e-8, "direction {dir}: {an} vs {fd}");
        }
        // The pulley adds wrap length: at least the free length, at most free + pi r.
        let plain = inverse(&seed::robot(), &x).unwrap();
        for i in 0..4 {
            assert!(k.lengths[i] > k.free_lengths[i]);
            assert!(k.lengths[i] < k.free_lengths[i] + crate::consts::PI * 0.015);
            // and it is close to the point-anchor length (within a few pulley radii).
            assert!((k.lengths[i] - plain.lengths[i]).abs() < 0.05);
        }
    }

    #[test]
    fn lengths_only_equals_the_full_inverse() {
        let robot = seed::robot();
        let x = pose(-0.2, 0.3, -0.4);
        // The same arithmetic on the same values: equal to the last bit.
        assert_eq!(lengths(&robot, &x).unwrap(), inverse(&robot, &x).unwrap().lengths);
        assert!(lengths(&robot, &pose(9.0, 0.0, 0.0)).is_err());
    }

    #[test]
    fn bad_poses_are_errors_not_panics() {
        let robot = seed::robot();
        assert!(matches!(inverse(&robot, &pose(Real::NAN, 0.0, 0.0)), Err(CoreError::NotFinite { .. })));
        assert!(matches!(inverse(&robot, &pose(0.0, Real::INFINITY, 0.0)), Err(CoreError::NotFinite { .. })));
        assert!(matches!(inverse(&robot, &pose(2.0, 0.0, 0.0)), Err(CoreError::OutsideFrame { axis: 0, .. })));
    }
}
