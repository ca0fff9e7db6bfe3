//! Motion patterns: what a pose vector means, and which rows of the spatial wrench a robot controls.
//!
//! Every pattern maps its pose coordinates to a placement (position p, rotation R) and selects, from the
//! spatial wrench `(f_x, f_y, f_z, m_x, m_y, m_z)`, the `N` components it controls (`AXES`). The structure
//! matrix column of cable i is then `[t_i ; r_i x t_i]` restricted to `AXES`, with `r_i = R b_i` the arm in
//! world coordinates (the seed's eq. 5 written with `b_i` holds only for R = I).
use crate::Real;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::math::{cos, sin};

/// A motion pattern with `N` degrees of freedom (cdpyr and WireX use the same names).
pub trait MotionPattern<const N: usize>: Copy + Default + core::fmt::Debug + Send + Sync + 'static {
    /// Name used in robot description files, e.g. `"planar-pose"`.
    const NAME: &'static str;
    /// Indices into the spatial wrench (f_x, f_y, f_z, m_x, m_y, m_z) that this pattern controls.
    const AXES: [usize; N];
    /// True for the planar patterns: anchors and attachments lie in the plane z = 0.
    const PLANAR: bool;

    /// Platform position p (m) and rotation R of a pose.
    fn placement(pose: &SVector<Real, N>) -> (Vector3<Real>, Matrix3<Real>);

    /// The arm `R b` in world coordinates of an attachment `b` (platform frame), for the `R` of
    /// [`Self::placement`]. Patterns whose rotations have known zeros skip them: in floating point
    /// `0 * x` is not folded away, and inverse kinematics runs this for every cable several times a
    /// cycle (on the ATmega2560 a float multiply costs ~150 cycles).
    #[inline]
    fn arm(rot: &Matrix3<Real>, b: &Vector3<Real>) -> Vector3<Real> {
        rot * b
    }

    /// True when [`Self::rate_map`] is the identity at every pose, so that callers skip the product
    /// with it (for the reason given at [`Self::arm`]).
    const IDENTITY_RATE_MAP: bool = true;

    /// The matrix T(x) that maps pose-coordinate rates to the controlled twist components, so that the
    /// cable speeds are `dL/dt = -A^T T(x) dx/dt`. Identity for all but the ZYZ Euler-angle pose.
    fn rate_map(pose: &SVector<Real, N>) -> SMatrix<Real, N, N> {
        let _ = pose;
        SMatrix::identity()
    }

    /// Selects this pattern's components from a spatial 6-vector.
    #[inline]
    fn select(v6: &SVector<Real, 6>) -> SVector<Real, N> {
        SVector::from_fn(|i, _| v6[Self::AXES[i]])
    }

    /// Structure-matrix column for a cable of unit vector `t` and world arm `r`.
    #[inline]
    fn column(t: &Vector3<Real>, r: &Vector3<Real>) -> SVector<Real, N> {
        let m = r.cross(t);
        Self::select(&SVector::<Real, 6>::new(t.x, t.y, t.z, m.x, m.y, m.z))
    }
}

/// Planar body, 1R2T: pose (x, y, phi) in m and rad; controls f_x, f_y, m_z. The seed robot.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlanarPose;

impl MotionPattern<3> for PlanarPose {
    const NAME: &'static str = "planar-pose";
    const AXES: [usize; 3] = [0, 1, 5];
    const PLANAR: bool = true;
    #[inline]
    fn placement(pose: &SVector<Real, 3>) -> (Vector3<Real>, Matrix3<Real>) {
        let (s, c) = (sin(pose[2]), cos(pose[2]));
        (Vector3::new(pose[0], pose[1], 0.0), Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0))
    }
    /// A rotation about z: the plane's part only (the same values as the full product).
    #[inline]
    fn arm(rot: &Matrix3<Real>, b: &Vector3<Real>) -> Vector3<Real> {
        Vector3::new(rot[(0, 0)] * b.x + rot[(0, 1)] * b.y, rot[(1, 0)] * b.x + rot[(1, 1)] * b.y, b.z)
    }
}

/// Planar point, 2T: pose (x, y) in m; controls f_x, f_y. The platform does not rotate.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlanarPoint;

impl MotionPattern<2> for PlanarPoint {
    const NAME: &'static str = "planar-point";
    const AXES: [usize; 2] = [0, 1];
    const PLANAR: bool = true;
    fn placement(pose: &SVector<Real, 2>) -> (Vector3<Real>, Matrix3<Real>) {
        (Vector3::new(pose[0], pose[1], 0.0), Matrix3::identity())
    }
    /// No rotation.
    #[inline]
    fn arm(_rot: &Matrix3<Real>, b: &Vector3<Real>) -> Vector3<Real> {
        *b
    }
}

/// Spatial point, 3T: pose (x, y, z) in m; controls the force only.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SpatialPoint;

impl MotionPattern<3> for SpatialPoint {
    const NAME: &'static str = "spatial-point";
    const AXES: [usize; 3] = [0, 1, 2];
    const PLANAR: bool = false;
    fn placement(pose: &SVector<Real, 3>) -> (Vector3<Real>, Matrix3<Real>) {
        (Vector3::new(pose[0], pose[1], pose[2]), Matrix3::identity())
    }
    /// No rotation.
    #[inline]
    fn arm(_rot: &Matrix3<Real>, b: &Vector3<Real>) -> Vector3<Real> {
        *b
    }
}

/// Spatial body, 3R3T: pose (x, y, z, alpha, beta, gamma) with the seed's ZYZ Euler angles (eq. 1),
/// R = Rz(alpha) Ry(beta) Rz(gamma). beta = 0 is the ZYZ singularity (alpha and gamma merge); there
/// `rate_map` loses rank and forward kinematics reports no convergence rather than guessing.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SpatialPose;

impl SpatialPose {
    /// The seed's eq. 1: R = Rz(alpha) Ry(beta) Rz(gamma).
    pub fn rotation(alpha: Real, beta: Real, gamma: Real) -> Matrix3<Real> {
        let (sa, ca) = (sin(alpha), cos(alpha));
        let (sb, cb) = (sin(beta), cos(beta));
        let (sg, cg) = (sin(gamma), cos(gamma));
        Matrix3::new(
            ca * cb * cg - sa * sg,
            -ca * cb * sg - sa * cg,
            ca * sb,
            sa * cb * cg + ca * sg,
            -sa * cb * sg + ca * cg,
            sa * sb,
            -sb * cg,
            sb * sg,
            cb,
        )
    }
}

impl MotionPattern<6> for SpatialPose {
    const NAME: &'static str = "spatial-pose";
    const AXES: [usize; 6] = [0, 1, 2, 3, 4, 5];
    const PLANAR: bool = false;
    const IDENTITY_RATE_MAP: bool = false;
    fn placement(pose: &SVector<Real, 6>) -> (Vector3<Real>, Matrix3<Real>) {
        (Vector3::new(pose[0], pose[1], pose[2]), Self::rotation(pose[3], pose[4], pose[5]))
    }
    /// omega = alpha' e_z + beta' Rz(alpha) e_y + gamma' Rz(alpha) Ry(beta) e_z.
    fn rate_map(pose: &SVector<Real, 6>) -> SMatrix<Real, 6, 6> {
        let (sa, ca) = (sin(pose[3]), cos(pose[3]));
        let (sb, cb) = (sin(pose[4]), cos(pose[4]));
        let mut t = SMatrix::<Real, 6, 6>::identity();
        let e = Matrix3::new(0.0, -sa, ca * sb, 0.0, ca, sa * sb, 1.0, 0.0, cb);
        t.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zyz_matches_the_product_of_elementary_rotations() {
        use nalgebra::Rotation3;
        let (a, b, g) = (0.3, -0.7, 1.1);
        let expect = Rotation3::from_axis_angle(&Vector3::z_axis(), a)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), b)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), g);
        // Both are products of exact trig values: agreement to rounding error (1e-15) is expected.
        assert!((SpatialPose::rotation(a, b, g) - expect.matrix()).abs().max() < 1e-14);
    }

    #[test]
    fn zyz_rate_map_gives_the_angular_velocity() {
        // omega from finite differences of R: [omega]x = dR/dt R^T.
        let x = SVector::<Real, 6>::from([0.0, 0.0, 0.0, 0.4, 0.9, -0.2]);
        let xd = SVector::<Real, 6>::from([0.0, 0.0, 0.0, 0.3, -0.5, 0.8]);
        let h = 1e-6;
        let (_, r1) = SpatialPose::placement(&(x + xd * h));
        let (_, r0) = SpatialPose::placement(&(x - xd * h));
        let (_, r) = SpatialPose::placement(&x);
        let w = (r1 - r0) / (2.0 * h) * r.transpose();
        let omega = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
        let mapped = SpatialPose::rate_map(&x) * xd;
        // Central differences with h = 1e-6 are accurate to about h^2 ~ 1e-12 plus rounding ~1e-10.
        assert!((mapped.fixed_rows::<3>(3) - omega).abs().max() < 1e-8);
    }
}
