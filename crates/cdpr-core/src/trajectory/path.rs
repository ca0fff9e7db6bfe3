//! Geometric paths parameterised by arc length: the trait, the circle of seed eq. 7 and the straight line.
//!
//! A path maps arc length `s` (m, along the platform's position, cdpr-math.md section 9) to a pose, so
//! that a 1-D profile `s(t)` times it: `x(t) = x(s(t))`, `x' = x_s s'`, `x'' = x_s s'' + x_ss s'^2`.
use crate::Real;
use nalgebra::SVector;

use super::error::{TrajectoryError, finite, positive};
use crate::math::{clamp_to, cos, sin, sqrt};
use crate::pattern::MotionPattern;

/// A path in pose space, parameterised by the arc length `s` of its position part, m.
///
/// Every method clamps `s` to `[0, length()]`. The orientation coordinates (if any) follow the
/// position, so they are functions of `s` too, but they do not add to the length (the one exception:
/// [`Line::with_rotation_length`], which weights the rotation so that turns in place can be timed).
pub trait Path<const N: usize> {
    /// Arc length of the position part, m. Always positive for a constructed path.
    fn length(&self) -> Real;
    /// Pose at arc length `s` (m), in the motion pattern's coordinates (m and rad).
    fn pose(&self, s: Real) -> SVector<Real, N>;
    /// d pose / d s at `s`: unit length on the position part (m/m), orientation part in rad/m.
    fn tangent(&self, s: Real) -> SVector<Real, N>;
    /// d^2 pose / d s^2 at `s` (1/m on the position part: curvature times the normal), for
    /// feed-forward acceleration. Zero on straight pieces; polyline corners are not included.
    fn d2(&self, s: Real) -> SVector<Real, N>;
}

#[cfg(feature = "std")]
impl<T: Path<N> + ?Sized, const N: usize> Path<N> for Box<T> {
    fn length(&self) -> Real {
        (**self).length()
    }
    fn pose(&self, s: Real) -> SVector<Real, N> {
        (**self).pose(s)
    }
    fn tangent(&self, s: Real) -> SVector<Real, N> {
        (**self).tangent(s)
    }
    fn d2(&self, s: Real) -> SVector<Real, N> {
        (**self).d2(s)
    }
}

impl<T: Path<N> + ?Sized, const N: usize> Path<N> for &T {
    fn length(&self) -> Real {
        (**self).length()
    }
    fn pose(&self, s: Real) -> SVector<Real, N> {
        (**self).pose(s)
    }
    fn tangent(&self, s: Real) -> SVector<Real, N> {
        (**self).tangent(s)
    }
    fn d2(&self, s: Real) -> SVector<Real, N> {
        (**self).d2(s)
    }
}

/// Number of leading pose coordinates that are positions (m) for pattern `P`: 2 for the planar
/// patterns, 3 for the spatial ones. Every pattern lists its force axes (0..3) before its moments.
pub fn position_dims<P: MotionPattern<N>, const N: usize>() -> usize {
    P::AXES.iter().filter(|&&a| a < 3).count()
}

/// Length of a pose step `d` with `k` position coordinates, the rotation weighted by `rho` (m/rad):
/// `sqrt(|d_pos|^2 + rho^2 |d_rot|^2)`.
pub(crate) fn step_length<const N: usize>(d: &SVector<Real, N>, k: usize, rho: Real) -> Real {
    let p = position_norm(d, k);
    if rho == 0.0 {
        return p;
    }
    let r = rho * sqrt(d.iter().skip(k).map(|x| x * x).sum::<Real>());
    sqrt(p * p + r * r)
}

/// Checks a rotation length (m/rad): finite and not negative.
pub(crate) fn check_rotation_length(rho: Real) -> Result<Real, TrajectoryError> {
    if rho.is_finite() && rho >= 0.0 {
        Ok(rho)
    } else {
        Err(TrajectoryError::NotPositive { what: "rotation length", value: rho })
    }
}

/// Euclidean norm of the first `k` coordinates of `v`.
pub(crate) fn position_norm<const N: usize>(v: &SVector<Real, N>, k: usize) -> Real {
    sqrt(v.iter().take(k).map(|x| x * x).sum::<Real>())
}

/// The circle of the seed's eq. 7, `X = R cos(theta) + x'`, `Y = R sin(theta) + y'`, with
/// `theta = start + direction * s / R`, at a constant orientation. It is a path for planar poses
/// (N = 3, `(x, y, phi)`) and planar points (N = 2, `(x, y)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    centre: [Real; 2],
    radius: Real,
    start: Real,
    direction: Real,
    laps: Real,
    phi: Real,
}

impl Circle {
    /// A circle of `centre` (m) and `radius` (m), starting at angle `start` (rad, from the x axis),
    /// turning counter-clockwise for `direction = +1` and clockwise for `-1`, for `laps` turns (may be
    /// fractional, must be positive), with the platform held at orientation `phi` (rad; ignored by
    /// planar points).
    pub fn new(
        centre: [Real; 2],
        radius: Real,
        start: Real,
        direction: i32,
        laps: Real,
        phi: Real,
    ) -> Result<Self, TrajectoryError> {
        finite("circle centre", centre[0])?;
        finite("circle centre", centre[1])?;
        positive("circle radius", radius)?;
        finite("circle start angle", start)?;
        positive("circle laps", laps)?;
        finite("circle orientation", phi)?;
        if direction != 1 && direction != -1 {
            return Err(TrajectoryError::Direction { value: direction });
        }
        Ok(Circle { centre, radius, start, direction: direction as Real, laps, phi })
    }

    /// The seed paper's circle (eq. 7): R = 350 mm about (-125, -110) mm, one counter-clockwise lap
    /// from s = 0 (the eq. 7 angle), phi = 0.
    pub fn seed() -> Self {
        Circle {
            centre: crate::seed::CIRCLE_CENTRE,
            radius: crate::seed::CIRCLE_RADIUS,
            start: 0.0,
            direction: 1.0,
            laps: 1.0,
            phi: 0.0,
        }
    }

    /// Radius, m.
    pub fn radius(&self) -> Real {
        self.radius
    }

    /// Centre, m.
    pub fn center(&self) -> [Real; 2] {
        self.centre
    }

    /// The eq. 7 angle theta (rad, not wrapped) at arc length `s` (m, clamped to the path).
    pub fn angle(&self, s: Real) -> Real {
        let s = clamp_to(s, 0.0, self.arc_length());
        self.start + self.direction * s / self.radius
    }

    /// Arc length (m) at which the eq. 7 angle has turned by `angle` (rad) from the start.
    pub fn arc_at(&self, angle: Real) -> Real {
        angle * self.radius
    }

    fn arc_length(&self) -> Real {
        2.0 * crate::consts::PI * self.radius * self.laps
    }

    /// (cos theta, sin theta) at `s`.
    fn cs(&self, s: Real) -> (Real, Real) {
        let th = self.angle(s);
        (cos(th), sin(th))
    }
}

impl Path<3> for Circle {
    fn length(&self) -> Real {
        self.arc_length()
    }
    fn pose(&self, s: Real) -> SVector<Real, 3> {
        let (c, sn) = self.cs(s);
        SVector::from([self.centre[0] + self.radius * c, self.centre[1] + self.radius * sn, self.phi])
    }
    fn tangent(&self, s: Real) -> SVector<Real, 3> {
        let (c, sn) = self.cs(s);
        SVector::from([-self.direction * sn, self.direction * c, 0.0])
    }
    fn d2(&self, s: Real) -> SVector<Real, 3> {
        let (c, sn) = self.cs(s);
        SVector::from([-c / self.radius, -sn / self.radius, 0.0])
    }
}

/// A [`Circle`] in any motion pattern's coordinates: in the plane for planar patterns, in the
/// horizontal plane at height `z` for spatial ones, the platform held at `phi` about the normal
/// (spatial pose: alpha = beta = 0, gamma = phi).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternCircle<P> {
    circle: Circle,
    z: Real,
    _pattern: core::marker::PhantomData<P>,
}

impl<P> PatternCircle<P> {
    /// `circle` at height `z` (m; ignored by planar patterns).
    pub fn new(circle: Circle, z: Real) -> Result<Self, TrajectoryError> {
        finite("circle height", z)?;
        Ok(PatternCircle { circle, z, _pattern: core::marker::PhantomData })
    }

    /// The planar circle inside.
    pub fn circle(&self) -> &Circle {
        &self.circle
    }

    /// The height of its plane, m (spatial patterns).
    pub fn z(&self) -> Real {
        self.z
    }
}

/// (x, y, phi) of the plane, and `z0` for the height, on pattern `P`'s axes.
fn on_axes<P: MotionPattern<N>, const N: usize>(v: SVector<Real, 3>, z0: Real) -> SVector<Real, N> {
    SVector::from_fn(|i, _| match P::AXES[i] {
        0 => v[0],
        1 => v[1],
        2 => z0,
        5 => v[2],
        _ => 0.0,
    })
}

impl<P: MotionPattern<N>, const N: usize> Path<N> for PatternCircle<P> {
    fn length(&self) -> Real {
        self.circle.arc_length()
    }
    fn pose(&self, s: Real) -> SVector<Real, N> {
        on_axes::<P, N>(Path::<3>::pose(&self.circle, s), self.z)
    }
    fn tangent(&self, s: Real) -> SVector<Real, N> {
        on_axes::<P, N>(Path::<3>::tangent(&self.circle, s), 0.0)
    }
    fn d2(&self, s: Real) -> SVector<Real, N> {
        on_axes::<P, N>(Path::<3>::d2(&self.circle, s), 0.0)
    }
}

impl Path<2> for Circle {
    fn length(&self) -> Real {
        self.arc_length()
    }
    fn pose(&self, s: Real) -> SVector<Real, 2> {
        let p: SVector<Real, 3> = Path::<3>::pose(self, s);
        SVector::from([p[0], p[1]])
    }
    fn tangent(&self, s: Real) -> SVector<Real, 2> {
        let p: SVector<Real, 3> = Path::<3>::tangent(self, s);
        SVector::from([p[0], p[1]])
    }
    fn d2(&self, s: Real) -> SVector<Real, 2> {
        let p: SVector<Real, 3> = Path::<3>::d2(self, s);
        SVector::from([p[0], p[1]])
    }
}

/// A straight line between two poses; the orientation coordinates are interpolated linearly in the
/// position's arc length (so a line that only rotates has zero length and is rejected, unless built
/// with [`Line::with_rotation_length`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line<const N: usize> {
    from: SVector<Real, N>,
    to: SVector<Real, N>,
    length: Real,
}

impl<const N: usize> Line<N> {
    /// The line from `from` to `to` (poses of pattern `P`, m and rad). Errors on non-finite poses and
    /// on a zero-length position part.
    pub fn new<P: MotionPattern<N>>(from: SVector<Real, N>, to: SVector<Real, N>) -> Result<Self, TrajectoryError> {
        Self::with_rotation_length::<P>(from, to, 0.0)
    }

    /// The line from `from` to `to` whose parameter also counts rotation: `s` runs over
    /// `sqrt(|dp|^2 + (rho |d angles|)^2)` with `rho = rotation_length` (m/rad, >= 0), so that a pure
    /// rotation (a turn in place) is a path too. With rho the platform's reach, `ds/dt` bounds the
    /// speed of its attachment points to within a factor sqrt(2). `rho = 0` is [`Line::new`].
    pub fn with_rotation_length<P: MotionPattern<N>>(
        from: SVector<Real, N>,
        to: SVector<Real, N>,
        rotation_length: Real,
    ) -> Result<Self, TrajectoryError> {
        if !from.iter().chain(to.iter()).all(|v| v.is_finite()) {
            return Err(TrajectoryError::NotFinite { what: "line end" });
        }
        let rho = check_rotation_length(rotation_length)?;
        let length = step_length(&(to - from), position_dims::<P, N>(), rho);
        // Below 1 nm the direction is rounding noise (and far below any winch's resolution).
        if length.is_nan() || length <= 1e-9 {
            return Err(TrajectoryError::ZeroLength);
        }
        Ok(Line { from, to, length })
    }

    /// Start pose.
    pub fn from(&self) -> SVector<Real, N> {
        self.from
    }

    /// End pose.
    pub fn to(&self) -> SVector<Real, N> {
        self.to
    }
}

impl<const N: usize> Path<N> for Line<N> {
    fn length(&self) -> Real {
        self.length
    }
    fn pose(&self, s: Real) -> SVector<Real, N> {
        let u = clamp_to(s, 0.0, self.length) / self.length;
        // Written as a blend so that u = 1 gives `to` exactly.
        self.from * (1.0 - u) + self.to * u
    }
    fn tangent(&self, _s: Real) -> SVector<Real, N> {
        (self.to - self.from) / self.length
    }
    fn d2(&self, _s: Real) -> SVector<Real, N> {
        SVector::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::consts::PI;
    use crate::pattern::{PlanarPoint, PlanarPose};
    use crate::seed;

    #[test]
    fn seed_circle_points_are_eq7() {
        let c = Circle::seed();
        // 2 pi R laps, to rounding.
        assert!((Path::<3>::length(&c) - 2.0 * PI * 0.35).abs() < 1e-15);
        for deg in [0.0, 72.0, 144.0, 216.0, 288.0, 360.0] {
            let s = c.arc_at(Real::to_radians(deg));
            let p: SVector<Real, 3> = c.pose(s);
            // Same formula evaluated along a different route (s / R): rounding only, 1e-15 m.
            assert!((p - seed::circle_pose(Real::to_radians(deg))).norm() < 1e-12, "{deg} deg");
        }
    }

    #[test]
    fn circle_tangent_and_curvature_are_the_derivatives() {
        let c = Circle::new([0.1, -0.2], 0.3, 1.0, -1, 1.5, 0.2).unwrap();
        assert!((Path::<3>::length(&c) - 2.0 * PI * 0.3 * 1.5).abs() < 1e-14);
        let h = 1e-5;
        for s in [0.1, 0.5, 1.2, 2.7] {
            let fd = (Path::<3>::pose(&c, s + h) - Path::<3>::pose(&c, s - h)) / (2.0 * h);
            let fd2 = (Path::<3>::tangent(&c, s + h) - Path::<3>::tangent(&c, s - h)) / (2.0 * h);
            // Central differences: truncation h^2 / (6 R^2) ~ 2e-10, rounding 1e-16 / h ~ 1e-11.
            assert!((Path::<3>::tangent(&c, s) - fd).norm() < 1e-9);
            assert!((Path::<3>::d2(&c, s) - fd2).norm() < 1e-8);
            assert!((Path::<3>::tangent(&c, s).norm() - 1.0).abs() < 1e-15); // unit speed
        }
    }

    #[test]
    fn circle_direction_and_start_angle() {
        let cw = Circle::new([0.0, 0.0], 0.5, PI / 2.0, -1, 0.25, 0.0).unwrap();
        let p0: SVector<Real, 2> = cw.pose(0.0);
        let p1: SVector<Real, 2> = cw.pose(Path::<2>::length(&cw));
        // Quarter turn clockwise from the top ends on the +x axis (exact trig up to 1e-16).
        assert!((p0 - SVector::from([0.0, 0.5])).norm() < 1e-15);
        assert!((p1 - SVector::from([0.5, 0.0])).norm() < 1e-15);
        let t: SVector<Real, 2> = cw.tangent(0.0);
        assert!((t - SVector::from([1.0, 0.0])).norm() < 1e-15);
        // Clamping: beyond the end stays at the end.
        let p2: SVector<Real, 2> = cw.pose(10.0);
        assert_eq!(p1, p2);
    }

    #[test]
    fn bad_circles_are_errors() {
        assert!(matches!(Circle::new([0.0, 0.0], -1.0, 0.0, 1, 1.0, 0.0), Err(TrajectoryError::NotPositive { .. })));
        assert!(matches!(Circle::new([Real::NAN, 0.0], 1.0, 0.0, 1, 1.0, 0.0), Err(TrajectoryError::NotFinite { .. })));
        assert!(matches!(Circle::new([0.0, 0.0], 1.0, 0.0, 0, 1.0, 0.0), Err(TrajectoryError::Direction { value: 0 })));
        assert!(matches!(Circle::new([0.0, 0.0], 1.0, 0.0, 1, 0.0, 0.0), Err(TrajectoryError::NotPositive { .. })));
    }

    #[test]
    fn line_interpolates_orientation_by_position_arc_length() {
        let a = SVector::from([0.0, 0.0, 0.0]);
        let b = SVector::from([0.3, 0.4, 1.0]);
        let l = Line::new::<PlanarPose>(a, b).unwrap();
        assert!((l.length() - 0.5).abs() < 1e-15); // 3-4-5, phi does not count
        assert_eq!(l.pose(l.length()), b);
        assert!((l.pose(0.25) - SVector::from([0.15, 0.2, 0.5])).norm() < 1e-15);
        assert!((l.tangent(0.1) - SVector::from([0.6, 0.8, 2.0])).norm() < 1e-15);
        assert!(matches!(Line::new::<PlanarPose>(a, SVector::from([0.0, 0.0, 1.0])), Err(TrajectoryError::ZeroLength)));
        let p = Line::new::<PlanarPoint>(SVector::from([0.0, 0.0]), SVector::from([0.0, 2.0])).unwrap();
        assert_eq!(p.length(), 2.0);
        // A turn in place with rho = 0.05 m/rad: 1 rad counts as 50 mm.
        let turn = Line::with_rotation_length::<PlanarPose>(a, SVector::from([0.0, 0.0, 1.0]), 0.05).unwrap();
        assert!((turn.length() - 0.05).abs() < 1e-15);
        assert!((turn.tangent(0.0) - SVector::from([0.0, 0.0, 20.0])).norm() < 1e-12);
        assert!(Line::with_rotation_length::<PlanarPose>(a, b, -1.0).is_err());
    }
}
