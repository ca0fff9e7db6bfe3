//! Polylines through waypoints: a borrowed, allocation-free one for `no_std` and (std) an owning one.
//!
//! The arc length at each waypoint is kept in a cumulative table (filled once by
//! [`cumulative_lengths`]), and a point is found by binary search, so sampling costs O(log n) and needs
//! no mutable cursor. Corners are not blended: the tangent jumps at a waypoint, so a polyline should be
//! fine (as a flattened curve is) or be driven slowly through its corners, which
//! [`ScaledTrajectory`](super::ScaledTrajectory) does (junction speed from a corner deviation).
use crate::Real;
use nalgebra::SVector;

use super::error::TrajectoryError;
use super::path::{Path, check_rotation_length, position_dims, step_length};
use crate::math::clamp_to;
use crate::pattern::MotionPattern;

/// Fills `out[i]` with the arc length (position part, m) from waypoint 0 to waypoint i and returns the
/// total. `out` must have one entry per waypoint. Zero-length segments are allowed (they are skipped
/// when sampling) unless the orientation changes across them, which would be a jump.
pub fn cumulative_lengths<P: MotionPattern<N>, const N: usize>(
    points: &[SVector<Real, N>],
    out: &mut [Real],
) -> Result<Real, TrajectoryError> {
    cumulative_lengths_with_rotation::<P, N>(points, 0.0, out)
}

/// [`cumulative_lengths`] with rotation counted in the arc length, weighted by `rotation_length`
/// (m/rad, >= 0) as in [`Line::with_rotation_length`](super::Line::with_rotation_length), so that
/// turns in place between waypoints are allowed.
pub fn cumulative_lengths_with_rotation<P: MotionPattern<N>, const N: usize>(
    points: &[SVector<Real, N>],
    rotation_length: Real,
    out: &mut [Real],
) -> Result<Real, TrajectoryError> {
    let rho = check_rotation_length(rotation_length)?;
    if points.len() < 2 {
        return Err(TrajectoryError::TooFewPoints { points: points.len() });
    }
    if out.len() != points.len() {
        return Err(TrajectoryError::BufferLength { expected: points.len(), actual: out.len() });
    }
    if !points.iter().all(|p| p.iter().all(|v| v.is_finite())) {
        return Err(TrajectoryError::NotFinite { what: "waypoint" });
    }
    let k = position_dims::<P, N>();
    let mut total = 0.0;
    out[0] = 0.0;
    for i in 1..points.len() {
        let d = points[i] - points[i - 1];
        let len = step_length(&d, k, rho);
        // 1 nm: below any winch's resolution; shorter segments only carry rounding noise.
        let len = if len > 1e-9 { len } else { 0.0 };
        if len == 0.0 && d.iter().skip(k).any(|v| v.abs() > 1e-12) {
            return Err(TrajectoryError::OrientationJump { segment: i - 1 });
        }
        total += len;
        out[i] = total;
    }
    if total > 0.0 { Ok(total) } else { Err(TrajectoryError::ZeroLength) }
}

/// A polyline over caller-owned waypoints and their cumulative arc lengths (no allocation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Polyline<'a, const N: usize> {
    points: &'a [SVector<Real, N>],
    cumulative: &'a [Real],
}

impl<'a, const N: usize> Polyline<'a, N> {
    /// Builds a polyline for pattern `P`, filling `cumulative` (one entry per waypoint) with
    /// [`cumulative_lengths`].
    pub fn new<P: MotionPattern<N>>(
        points: &'a [SVector<Real, N>],
        cumulative: &'a mut [Real],
    ) -> Result<Self, TrajectoryError> {
        cumulative_lengths::<P, N>(points, cumulative)?;
        Ok(Polyline { points, cumulative })
    }

    /// Builds a polyline whose arc length also counts rotation, weighted by `rotation_length` (m/rad),
    /// filling `cumulative` with [`cumulative_lengths_with_rotation`].
    pub fn with_rotation_length<P: MotionPattern<N>>(
        points: &'a [SVector<Real, N>],
        rotation_length: Real,
        cumulative: &'a mut [Real],
    ) -> Result<Self, TrajectoryError> {
        cumulative_lengths_with_rotation::<P, N>(points, rotation_length, cumulative)?;
        Ok(Polyline { points, cumulative })
    }

    /// Builds a polyline from cumulative lengths computed before (e.g. stored with the waypoints).
    /// Checks their shape (one per waypoint, starting at 0, never decreasing, positive total) but not
    /// that they match the waypoints.
    pub fn with_cumulative(points: &'a [SVector<Real, N>], cumulative: &'a [Real]) -> Result<Self, TrajectoryError> {
        if points.len() < 2 {
            return Err(TrajectoryError::TooFewPoints { points: points.len() });
        }
        if cumulative.len() != points.len() {
            return Err(TrajectoryError::BufferLength { expected: points.len(), actual: cumulative.len() });
        }
        if !points.iter().all(|p| p.iter().all(|v| v.is_finite())) || !cumulative.iter().all(|v| v.is_finite()) {
            return Err(TrajectoryError::NotFinite { what: "waypoint" });
        }
        if cumulative[0] != 0.0 {
            return Err(TrajectoryError::NotMonotone { index: 0 });
        }
        if let Some(i) = (1..cumulative.len()).find(|&i| cumulative[i] < cumulative[i - 1]) {
            return Err(TrajectoryError::NotMonotone { index: i });
        }
        if cumulative[cumulative.len() - 1] <= 0.0 {
            return Err(TrajectoryError::ZeroLength);
        }
        Ok(Polyline { points, cumulative })
    }

    /// The waypoints.
    pub fn points(&self) -> &'a [SVector<Real, N>] {
        self.points
    }

    /// Arc length at each waypoint, m.
    pub fn cumulative(&self) -> &'a [Real] {
        self.cumulative
    }

    /// The segment (index of its first waypoint) holding arc length `s`, never a zero-length one,
    /// and `s` clamped.
    fn segment(&self, s: Real) -> (usize, Real) {
        let n = self.cumulative.len();
        let total = self.cumulative[n - 1];
        let s = if s.is_nan() { 0.0 } else { clamp_to(s, 0.0, total) };
        // At s = 0 take the first segment that has length; elsewhere the one whose end reaches s.
        // Either way the chosen segment has c[i] < c[i + 1], so zero-length segments are skipped.
        let idx = if s <= 0.0 {
            self.cumulative.partition_point(|&c| c <= s)
        } else {
            self.cumulative.partition_point(|&c| c < s)
        };
        // n >= 2: the constructors refuse fewer waypoints, so the bounds never cross.
        (idx.clamp(1, n - 1) - 1, s)
    }
}

impl<const N: usize> Path<N> for Polyline<'_, N> {
    fn length(&self) -> Real {
        self.cumulative[self.cumulative.len() - 1]
    }
    fn pose(&self, s: Real) -> SVector<Real, N> {
        let (i, s) = self.segment(s);
        let (c0, c1) = (self.cumulative[i], self.cumulative[i + 1]);
        let u = ((s - c0) / (c1 - c0)).clamp(0.0, 1.0);
        self.points[i] * (1.0 - u) + self.points[i + 1] * u
    }
    fn tangent(&self, s: Real) -> SVector<Real, N> {
        let (i, _) = self.segment(s);
        (self.points[i + 1] - self.points[i]) / (self.cumulative[i + 1] - self.cumulative[i])
    }
    fn d2(&self, _s: Real) -> SVector<Real, N> {
        SVector::zeros()
    }
}

/// An owning polyline (std): waypoints and their cumulative lengths in `Vec`s, e.g. read from an
/// SVG or CSV file.
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
pub struct OwnedPolyline<const N: usize> {
    points: Vec<SVector<Real, N>>,
    cumulative: Vec<Real>,
}

#[cfg(feature = "std")]
impl<const N: usize> OwnedPolyline<N> {
    /// Builds the polyline of pattern `P` through `points`.
    pub fn new<P: MotionPattern<N>>(points: Vec<SVector<Real, N>>) -> Result<Self, TrajectoryError> {
        Self::with_rotation_length::<P>(points, 0.0)
    }

    /// Builds the polyline of pattern `P` through `points`, counting rotation in the arc length with
    /// weight `rotation_length` (m/rad), so that turns in place between waypoints are allowed.
    pub fn with_rotation_length<P: MotionPattern<N>>(
        points: Vec<SVector<Real, N>>,
        rotation_length: Real,
    ) -> Result<Self, TrajectoryError> {
        let mut cumulative = vec![0.0; points.len()];
        cumulative_lengths_with_rotation::<P, N>(&points, rotation_length, &mut cumulative)?;
        Ok(OwnedPolyline { points, cumulative })
    }

    /// The borrowed view, for code written against [`Polyline`].
    pub fn as_polyline(&self) -> Polyline<'_, N> {
        Polyline { points: &self.points, cumulative: &self.cumulative }
    }

    /// The waypoints.
    pub fn points(&self) -> &[SVector<Real, N>] {
        &self.points
    }
}

#[cfg(feature = "std")]
impl OwnedPolyline<3> {
    /// A planar-pose polyline through planar points `xy` (m) at constant orientation `phi` (rad).
    pub fn planar_pose(xy: &[[Real; 2]], phi: Real) -> Result<Self, TrajectoryError> {
        Self::new::<crate::pattern::PlanarPose>(xy.iter().map(|p| SVector::from([p[0], p[1], phi])).collect())
    }
}

#[cfg(feature = "std")]
impl OwnedPolyline<2> {
    /// A planar-point polyline through `xy` (m).
    pub fn planar_point(xy: &[[Real; 2]]) -> Result<Self, TrajectoryError> {
        Self::new::<crate::pattern::PlanarPoint>(xy.iter().map(|p| SVector::from(*p)).collect())
    }
}

#[cfg(feature = "std")]
impl<const N: usize> Path<N> for OwnedPolyline<N> {
    fn length(&self) -> Real {
        self.as_polyline().length()
    }
    fn pose(&self, s: Real) -> SVector<Real, N> {
        self.as_polyline().pose(s)
    }
    fn tangent(&self, s: Real) -> SVector<Real, N> {
        self.as_polyline().tangent(s)
    }
    fn d2(&self, s: Real) -> SVector<Real, N> {
        self.as_polyline().d2(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{PlanarPoint, PlanarPose};

    fn p3(x: Real, y: Real, phi: Real) -> SVector<Real, 3> {
        SVector::from([x, y, phi])
    }

    #[test]
    fn polyline_walks_its_segments_and_skips_zero_length_ones() {
        let pts = [p3(0.0, 0.0, 0.0), p3(0.0, 0.0, 0.0), p3(0.3, 0.0, 0.3), p3(0.3, 0.4, 0.3), p3(0.3, 0.4, 0.3)];
        let mut cum = [0.0; 5];
        let pl = Polyline::new::<PlanarPose>(&pts, &mut cum).unwrap();
        // 0.3 + 0.4 through sqrt of squares: rounding only.
        assert!((pl.length() - 0.7).abs() < 1e-15);
        let expect = [0.0, 0.0, 0.3, 0.7, 0.7];
        assert!(pl.cumulative().iter().zip(expect).all(|(c, e)| (c - e).abs() < 1e-15));
        // At the ends the tangent comes from the segments that have length.
        assert!((pl.tangent(0.0) - p3(1.0, 0.0, 1.0)).norm() < 1e-15);
        assert!((pl.tangent(0.7) - p3(0.0, 1.0, 0.0)).norm() < 1e-15);
        assert_eq!(pl.pose(0.0), pts[0]);
        assert_eq!(pl.pose(1.0), pts[4]);
        // Interior points lie on the right segment; phi follows the arc length on segment 1.
        assert!((pl.pose(0.15) - p3(0.15, 0.0, 0.15)).norm() < 1e-15);
        assert!((pl.pose(0.5) - p3(0.3, 0.2, 0.3)).norm() < 1e-15);
        assert_eq!(pl.pose(Real::NAN), pts[0]); // NaN is clamped to the start, not propagated
        assert_eq!(pl.pose(-1.0), pts[0]);
    }

    #[test]
    fn bad_polylines_are_errors() {
        let mut cum = [0.0; 3];
        let one = [p3(0.0, 0.0, 0.0)];
        assert!(matches!(
            Polyline::new::<PlanarPose>(&one, &mut cum[..1]),
            Err(TrajectoryError::TooFewPoints { points: 1 })
        ));
        let pts = [p3(0.0, 0.0, 0.0), p3(1.0, 0.0, 0.0)];
        assert!(matches!(
            Polyline::new::<PlanarPose>(&pts, &mut cum),
            Err(TrajectoryError::BufferLength { expected: 2, actual: 3 })
        ));
        let same = [p3(0.1, 0.0, 0.0), p3(0.1, 0.0, 0.0)];
        assert!(matches!(Polyline::new::<PlanarPose>(&same, &mut cum[..2]), Err(TrajectoryError::ZeroLength)));
        let turn = [p3(0.0, 0.0, 0.0), p3(0.0, 0.0, 0.5), p3(1.0, 0.0, 0.5)];
        assert!(matches!(
            Polyline::new::<PlanarPose>(&turn, &mut cum),
            Err(TrajectoryError::OrientationJump { segment: 0 })
        ));
        // With rotation counted (0.1 m/rad), the turn in place is a 50 mm segment instead.
        let mut c3 = [0.0; 3];
        let turning = Polyline::with_rotation_length::<PlanarPose>(&turn, 0.1, &mut c3).unwrap();
        assert!((turning.cumulative()[1] - 0.05).abs() < 1e-15 && (turning.length() - 1.05).abs() < 1e-15);
        assert_eq!(turning.pose(0.025), p3(0.0, 0.0, 0.25));
        let nan = [p3(0.0, 0.0, 0.0), p3(Real::NAN, 0.0, 0.0)];
        assert!(matches!(Polyline::new::<PlanarPose>(&nan, &mut cum[..2]), Err(TrajectoryError::NotFinite { .. })));
        assert!(matches!(
            Polyline::with_cumulative(&pts, &[0.0, -1.0]),
            Err(TrajectoryError::NotMonotone { index: 1 })
        ));
    }

    #[cfg(feature = "std")]
    #[test]
    fn owned_polyline_matches_the_borrowed_one() {
        let xy = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]];
        let owned = OwnedPolyline::planar_point(&xy).unwrap();
        let pts: [SVector<Real, 2>; 3] = [xy[0].into(), xy[1].into(), xy[2].into()];
        let mut cum = [0.0; 3];
        let borrowed = Polyline::new::<PlanarPoint>(&pts, &mut cum).unwrap();
        for s in [0.0, 0.05, 0.1, 0.15, 0.2] {
            assert_eq!(owned.pose(s), borrowed.pose(s));
        }
        let pose = OwnedPolyline::planar_pose(&xy, 0.25).unwrap();
        assert_eq!(pose.pose(0.2), p3(0.1, 0.1, 0.25));
    }
}
