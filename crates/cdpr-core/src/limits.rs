//! Element-wise cable tension limits `f_min <= f <= f_max`: a leaf that the robot and the tension methods share.
//!
//! It sits apart from [`crate::tension`] so that the robot model can hold its limits without depending on
//! the tension methods (which depend on kinematics, which depends on the robot).
use crate::Real;
use nalgebra::SVector;

use crate::error::CoreError;
use crate::math::clamp_to;

/// Element-wise tension limits, N.
///
/// The fields are public, so nothing guarantees `f_min < f_max`: every tension method checks the box
/// first and reports crossed or non-finite limits as invalid input, and [`Limits::clamp`] never panics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits<const M: usize> {
    /// Lower limits f_min, N.
    pub f_min: SVector<Real, M>,
    /// Upper limits f_max, N.
    pub f_max: SVector<Real, M>,
}

impl<const M: usize> Limits<M> {
    /// The same limits for every cable.
    pub fn uniform(f_min: Real, f_max: Real) -> Self {
        Limits { f_min: SVector::repeat(f_min), f_max: SVector::repeat(f_max) }
    }

    /// The mean tension f_m = (f_min + f_max) / 2.
    pub fn mean(&self) -> SVector<Real, M> {
        (self.f_min + self.f_max) * 0.5
    }

    /// The smallest distance of `f` to the bounds, N; negative when a bound is violated.
    pub fn margin(&self, f: &SVector<Real, M>) -> Real {
        (0..M).fold(Real::INFINITY, |m, i| m.min(f[i] - self.f_min[i]).min(self.f_max[i] - f[i]))
    }

    /// True when every bound is finite and every cable's range `[f_min, f_max]` is non-empty.
    pub fn is_valid(&self) -> bool {
        (0..M).all(|i| self.f_min[i].is_finite() && self.f_max[i].is_finite() && self.f_min[i] <= self.f_max[i])
    }

    /// The limits narrowed by `margin` N on both sides, for set-points kept off the bounds.
    ///
    /// Errors: a margin that is NaN, infinite or negative ([`CoreError::NegativeMargin`]), and the first
    /// cable whose range is not wider than `2 margin` ([`CoreError::TensionMargin`]): narrowing it would
    /// put f_min above f_max.
    pub fn try_narrowed(&self, margin: Real) -> Result<Self, CoreError> {
        if !margin.is_finite() || margin < 0.0 {
            return Err(CoreError::NegativeMargin { margin });
        }
        for i in 0..M {
            let (f_min, f_max) = (self.f_min[i], self.f_max[i]);
            // Strictly inside: a zero-width range leaves the set-point no room, as crossed bounds would.
            if !f_min.is_finite() || !f_max.is_finite() || f_min + margin >= f_max - margin {
                return Err(CoreError::TensionMargin { cable: i, f_min, f_max, margin });
            }
        }
        Ok(self.narrowed(margin))
    }

    /// The limits narrowed by `margin` on both sides, unchecked: prefer [`Limits::try_narrowed`].
    ///
    /// A margin of half a range or more crosses that cable's bounds. That does not panic anywhere: the
    /// tension methods report such limits as [`crate::tension::TensionStatus::InvalidInput`].
    pub fn narrowed(&self, margin: Real) -> Self {
        Limits { f_min: self.f_min.add_scalar(margin), f_max: self.f_max.add_scalar(-margin) }
    }

    /// `f` clamped into the box. Never panics (unlike the float `clamp`): with crossed bounds a cable gets its
    /// f_max, and a NaN bound is ignored.
    pub fn clamp(&self, f: &SVector<Real, M>) -> SVector<Real, M> {
        SVector::from_fn(|i, _| clamp_to(f[i], self.f_min[i], self.f_max[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn narrowing_by_more_than_half_the_range_names_the_cable_and_the_limits() {
        // The seed's cables all hold 1..20 N; cable 3 (index 2) is narrowed to 9..12 N here.
        let mut limits = Limits::<4>::uniform(1.0, 20.0);
        limits.f_min[2] = 9.0;
        limits.f_max[2] = 12.0;
        let e = limits.try_narrowed(2.0).unwrap_err();
        assert_eq!(e, CoreError::TensionMargin { cable: 2, f_min: 9.0, f_max: 12.0, margin: 2.0 });
        assert_eq!(e.to_string(), "cable 3: tension margin 2 N leaves no range inside [9, 12] N");
        // The seed controller case: 10 N on each side of a 19 N range.
        let seed = Limits::<4>::uniform(1.0, 20.0);
        let e = seed.try_narrowed(10.0).unwrap_err().to_string();
        assert_eq!(e, "cable 1: tension margin 10 N leaves no range inside [1, 20] N");
        // Exactly half the range leaves a single point, which is refused too.
        assert!(seed.try_narrowed(9.5).is_err());
    }

    #[test]
    fn narrowing_inside_the_range_moves_both_bounds_by_the_margin() {
        let n = Limits::<4>::uniform(1.0, 20.0).try_narrowed(0.5).unwrap();
        // 1 + 0.5 and 20 - 0.5 are exact in binary floating point.
        assert_eq!(n, Limits::uniform(1.5, 19.5));
        assert_eq!(Limits::<4>::uniform(1.0, 20.0).try_narrowed(0.0).unwrap(), Limits::uniform(1.0, 20.0));
    }

    #[test]
    fn bad_margins_are_errors() {
        let l = Limits::<4>::uniform(1.0, 20.0);
        for m in [-0.1, Real::NAN, Real::INFINITY] {
            assert!(matches!(l.try_narrowed(m), Err(CoreError::NegativeMargin { .. })), "{m}");
        }
        assert!(l.try_narrowed(-0.1).unwrap_err().to_string().contains("tension margin -0.1 N"));
    }

    #[test]
    fn clamp_with_crossed_or_nan_bounds_does_not_panic() {
        let crossed = Limits::<4>::uniform(1.0, 20.0).narrowed(10.0); // [11, 10] N
        assert!(!crossed.is_valid());
        let f = crossed.clamp(&SVector::repeat(5.0));
        // Crossed bounds give f_max (10 N), exactly.
        assert_eq!(f, SVector::<Real, 4>::repeat(10.0));
        let nan = Limits::<4>::uniform(Real::NAN, 20.0);
        assert!(!nan.is_valid());
        assert_eq!(nan.clamp(&SVector::repeat(25.0)), SVector::<Real, 4>::repeat(20.0));
        assert!(Limits::<4>::uniform(1.0, 20.0).is_valid());
    }
}
