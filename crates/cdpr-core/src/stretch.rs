//! Cable stretch: the one place that turns a cable's rest length into its geometric length under
//! tension and back (cdpr-math.md section 6).
//!
//! A cable of rest (unstretched) length `L0` and axial stiffness `EA` carries `F = EA (L - L0) / L0`
//! when stretched to the geometric length `L`, so `L = L0 (1 + F / EA)` and `L0 = L EA / (EA + F)`.
//! A negative tension (an estimate below zero) stretches nothing: a slack cable is not compressed.
use crate::Real;
use nalgebra::SVector;

use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// Geometric length, m, of a cable of rest length `rest` (m) under tension `tension` (N).
#[inline]
pub fn geometric_length(rest: Real, tension: Real, ea: Real) -> Real {
    rest * (1.0 + tension.max(0.0) / ea)
}

/// Rest length, m, that a cable of geometric length `length` (m) has under tension `tension` (N).
#[inline]
pub fn rest_length(length: Real, tension: Real, ea: Real) -> Real {
    length * ea / (ea + tension.max(0.0))
}

/// [`geometric_length`] of every cable of `robot`.
pub fn geometric_lengths<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    rest: &SVector<Real, M>,
    tensions: &SVector<Real, M>,
) -> SVector<Real, M> {
    SVector::from_fn(|i, _| geometric_length(rest[i], tensions[i], robot.cable(i).ea))
}

/// [`rest_length`] of every cable of `robot`.
pub fn rest_lengths<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    lengths: &SVector<Real, M>,
    tensions: &SVector<Real, M>,
) -> SVector<Real, M> {
    SVector::from_fn(|i, _| rest_length(lengths[i], tensions[i], robot.cable(i).ea))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rest_and_geometric_lengths_invert_each_other_and_follow_hooke() {
        let (l0, ea) = (1.2, 1.0e4);
        let l = geometric_length(l0, 10.0, ea);
        // Hooke's law on the rest length: EA (L - L0) / L0 is the tension, to rounding.
        assert!((ea * (l - l0) / l0 - 10.0).abs() < 1e-9);
        assert!((rest_length(l, 10.0, ea) - l0).abs() < 1e-15);
        // A negative estimate stretches nothing.
        assert_eq!(geometric_length(l0, -3.0, ea), l0);
    }
}
