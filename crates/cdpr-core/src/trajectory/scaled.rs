//! Time scaling under a speed-limit curve: the path goes as fast as the motors allow at each point,
//! not only at the slowest one (cdpr-math.md section 9, the limits paragraph).
//!
//! On a grid of arc lengths the speed limit is `min(V, min_i v_i / |dL_i/ds|)`. A forward pass keeps
//! each speed reachable from the previous one with acceleration A (`v_{k+1}^2 <= v_k^2 + 2 A ds`), a
//! backward pass keeps the next one reachable with deceleration A, and the speed squared is linear in s
//! between grid points, so the acceleration is constant per segment and the time per segment is
//! `2 ds / (v_k + v_{k+1})`. The result respects the speed and acceleration limits but not a jerk limit
//! (the acceleration jumps at grid points), like a trapezoid; for a jerk-limited profile use
//! [`Trajectory::with_motor_limits`](super::Trajectory::with_motor_limits) with an S-curve (a uniform
//! slowdown to the slowest point).
use crate::Real;
use nalgebra::SVector;

use super::error::{TrajectoryError, positive};
use super::path::{Path, position_dims, position_norm};
use super::profile::{MotionLimits, ProfileState};
use super::speed_cap::{SpeedCap, point_cap};
use super::timed::{Sample, Sampler, Timed, sample_path};
use crate::math::{acos, clamp_to, cos, sqrt};
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// A path timed under the motors' speed-limit curve. `S` is the storage of the two grid tables
/// (speeds m/s, times s): arrays or `&mut [Real]` without an allocator, `Vec<Real>` with one.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledTrajectory<Pa, S, const N: usize> {
    path: Pa,
    speeds: S,
    times: S,
    step: Real,
    cap: SpeedCap,
}

impl<Pa: Path<N>, S: AsRef<[Real]> + AsMut<[Real]>, const N: usize> ScaledTrajectory<Pa, S, N> {
    /// Plans `path` for `robot` with path limits `limits` (speed m/s and acceleration m/s^2; the
    /// jerk is not used) and cable speed limits `cable_speed_max` (m/s, one per cable), on a grid of
    /// `speeds.len()` equally spaced arc lengths, ends included. `speeds` and `times` must have the
    /// same length, at least 3; a step of 1 mm or finer keeps the cap's sampling error below 1e-5
    /// relative on the seed circle (see [`CAP_STEP`](super::CAP_STEP)).
    ///
    /// The acceleration limit also bounds the normal acceleration: `v^2 |x_ss| <= A` on curves, and
    /// at corners (a turn of the tangent between grid points that the curvature does not explain, as
    /// at polyline waypoints) the speed is at most `sqrt(A R)` with `R = delta c / (1 - c)`,
    /// `c = cos(turn / 2)`: the arc that deviates `delta = corner_deviation` (m, > 0) from the corner
    /// (the "junction deviation" of CNC planners such as grbl). A full reversal cannot stop between
    /// grid points; it is crossed at `sqrt(A step) / 20` (1.6 mm/s for A = 1 m/s^2 and 1 mm steps), a
    /// small velocity jump.
    pub fn new<P: MotionPattern<N>, const M: usize>(
        robot: &Robot<P, N, M>,
        path: Pa,
        limits: &MotionLimits,
        cable_speed_max: &SVector<Real, M>,
        corner_deviation: Real,
        mut speeds: S,
        mut times: S,
    ) -> Result<Self, TrajectoryError> {
        let v_max = positive("speed", limits.speed)?;
        let a_max = positive("acceleration", limits.acceleration)?;
        let delta = positive("corner deviation", corner_deviation)?;
        for &v in cable_speed_max.iter() {
            positive("cable speed limit", v)?;
        }
        let (v, t) = (speeds.as_mut(), times.as_mut());
        let n = v.len();
        if n < 3 {
            return Err(TrajectoryError::BufferLength { expected: 3, actual: n });
        }
        if t.len() != n {
            return Err(TrajectoryError::BufferLength { expected: n, actual: t.len() });
        }
        // A `Path` of the caller's own may report any length; the grid needs a positive, finite one.
        let length = positive("path length", path.length())?;
        let step = length / (n - 1) as Real;
        let dims = position_dims::<P, N>();
        // The speed limit at each grid point; `t` holds it for now.
        let mut slowest = SpeedCap { speed: Real::INFINITY, s: 0.0, cable: 0, ratio: 0.0 };
        for (k, slot) in t.iter_mut().enumerate() {
            let here = point_cap(robot, &path, step * k as Real, cable_speed_max)?;
            if here.speed < slowest.speed {
                slowest = here;
            }
            // Normal acceleration v^2 kappa <= A on the curved parts.
            let kappa = position_norm(&path.d2(step * k as Real), dims);
            let v_curve = if kappa > 0.0 { sqrt(a_max / kappa) } else { Real::INFINITY };
            *slot = here.speed.min(v_max).min(v_curve);
        }
        for k in 0..n - 1 {
            let v_corner = corner_speed(&path, dims, step * k as Real, step, a_max, delta);
            t[k] = t[k].min(v_corner);
            t[k + 1] = t[k + 1].min(v_corner);
        }
        // Within a segment the speed lies between its end speeds, and the cap between its end caps
        // (to second order at the cap's minima): hold each point to the caps on both sides.
        for k in 0..n {
            let lo = if k > 0 { t[k - 1] } else { t[k] };
            let hi = if k + 1 < n { t[k + 1] } else { t[k] };
            v[k] = t[k].min(lo).min(hi);
        }
        v[0] = 0.0;
        v[n - 1] = 0.0;
        let reach = 2.0 * a_max * step;
        for k in 1..n {
            v[k] = v[k].min(sqrt(v[k - 1] * v[k - 1] + reach));
        }
        for k in (0..n - 1).rev() {
            v[k] = v[k].min(sqrt(v[k + 1] * v[k + 1] + reach));
        }
        t[0] = 0.0;
        for k in 1..n {
            // Both ends at rest only on a segment next to two zero speeds, which the passes exclude
            // for n >= 3 (v_1 > 0); the guard keeps a degenerate cap from dividing by zero.
            let sum = v[k - 1] + v[k];
            if sum.is_nan() || sum <= 0.0 {
                return Err(TrajectoryError::NotPositive { what: "speed limit curve", value: sum });
            }
            t[k] = t[k - 1] + 2.0 * step / sum;
        }
        Ok(ScaledTrajectory { path, speeds, times, step, cap: slowest })
    }

    /// The path.
    pub fn path(&self) -> &Pa {
        &self.path
    }

    /// The slowest point of the motors' cap (before the path speed limit is applied).
    pub fn speed_cap(&self) -> &SpeedCap {
        &self.cap
    }

    /// Grid speeds, m/s, at arc lengths `k * step`.
    pub fn speeds(&self) -> &[Real] {
        self.speeds.as_ref()
    }

    /// Total time, s.
    pub fn duration(&self) -> Real {
        let t = self.times.as_ref();
        t[t.len() - 1]
    }

    /// The arc-length state at time `t` (s, clamped): constant acceleration within each segment.
    pub fn state(&self, t: Real) -> ProfileState {
        let (v, times) = (self.speeds.as_ref(), self.times.as_ref());
        let n = v.len();
        let length = self.path.length();
        let t = if t.is_nan() { 0.0 } else { t };
        if t <= 0.0 {
            return ProfileState::default();
        }
        if t >= times[n - 1] {
            return ProfileState { s: length, v: 0.0, a: 0.0 };
        }
        let k = (times.partition_point(|&x| x <= t).max(1) - 1).min(n - 2);
        let a = (v[k + 1] * v[k + 1] - v[k] * v[k]) / (2.0 * self.step);
        let tau = t - times[k];
        let s0 = self.step * k as Real;
        let s = clamp_to(s0 + v[k] * tau + 0.5 * a * tau * tau, s0, (s0 + self.step).min(length));
        ProfileState { s, v: (v[k] + a * tau).max(0.0), a }
    }

    /// The set-point at time `t` (s, clamped); exactly the end pose, at rest, at the duration.
    pub fn sample(&self, t: Real) -> Sample<N> {
        let t = if t.is_nan() { 0.0 } else { clamp_to(t, 0.0, self.duration()) };
        sample_path(&self.path, t, &self.state(t))
    }

    /// Samples every `period` (s), as [`Trajectory::sampler`](super::Trajectory::sampler) does.
    pub fn sampler(&self, period: Real) -> Result<Sampler<'_, Self, N>, TrajectoryError> {
        Sampler::new(self, period)
    }
}

/// The corner speed limit on the grid segment [s, s + step]: infinite unless the tangent turns there by
/// more than twice what the curvature at its ends explains (plus 1e-6 rad of rounding).
fn corner_speed<Pa: Path<N>, const N: usize>(
    path: &Pa,
    dims: usize,
    s: Real,
    step: Real,
    a: Real,
    delta: Real,
) -> Real {
    let (t0, t1) = (path.tangent(s), path.tangent(s + step));
    let (n0, n1) = (position_norm(&t0, dims), position_norm(&t1, dims));
    // Turns in place have no position tangent; nothing to corner.
    if !(n0 > 1e-9 && n1 > 1e-9) {
        return Real::INFINITY;
    }
    let dot = t0.iter().zip(t1.iter()).take(dims).map(|(a, b)| a * b).sum::<Real>() / (n0 * n1);
    let turn = acos(dot);
    let kappa = position_norm(&path.d2(s), dims).max(position_norm(&path.d2(s + step), dims));
    if turn <= 2.0 * kappa * step + 1e-6 {
        return Real::INFINITY;
    }
    let c = cos(0.5 * turn);
    let radius = delta * c / (1.0 - c);
    // The floor only matters near a full reversal (c -> 0), which would otherwise stop the grid.
    sqrt(a * radius).max(0.05 * sqrt(a * step))
}

impl<Pa: Path<N>, S: AsRef<[Real]> + AsMut<[Real]>, const N: usize> Timed<N> for ScaledTrajectory<Pa, S, N> {
    fn duration(&self) -> Real {
        ScaledTrajectory::duration(self)
    }
    fn sample(&self, t: Real) -> Sample<N> {
        ScaledTrajectory::sample(self, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse;
    use crate::pattern::PlanarPose;
    use crate::seed;
    use crate::trajectory::{Circle, ProfileKind, Trajectory};

    #[test]
    fn speed_limit_curve_beats_the_uniform_slowdown_within_the_same_limits() {
        let robot = seed::robot();
        let v_cable = 0.05;
        let vmax = SVector::repeat(v_cable);
        let limits = MotionLimits::REFERENCE;
        let mut speeds = [0.0; 2200]; // about 1 mm steps on the 2.2 m circle
        let mut times = [0.0; 2200];
        let scaled =
            ScaledTrajectory::new(&robot, Circle::seed(), &limits, &vmax, 5e-5, &mut speeds[..], &mut times[..])
                .unwrap();
        let uniform =
            Trajectory::with_motor_limits(&robot, Circle::seed(), ProfileKind::Trapezoid, &limits, &vmax).unwrap();
        // Going faster where the cables allow it can only shorten the lap (42.6 s against 44.0 s at
        // 50 mm/s: on the seed circle some cable is nearly tangent most of the way, so little is won).
        assert!(scaled.duration() < uniform.duration(), "{} vs {}", scaled.duration(), uniform.duration());
        // Each cable is tangent to the circle somewhere (ratio 1), so which one limits is a matter of
        // sampling; the cap's value agrees to the sampling error of either grid (1e-5 relative).
        let (a, b) = (scaled.speed_cap().speed, uniform.speed_cap().unwrap().speed);
        assert!((a - b).abs() < 1e-5 * b, "{a} vs {b}");
        let end = scaled.sample(scaled.duration());
        assert_eq!(end.pose, Path::<3>::pose(&Circle::seed(), 10.0));
        assert_eq!(end.s_dot, 0.0);
        let n = 20_000;
        let mut prev = scaled.state(0.0);
        for k in 1..=n {
            let t = scaled.duration() * k as Real / n as Real;
            let st = scaled.state(t);
            // Path limits: speed and acceleration to rounding.
            assert!(st.v <= limits.speed * (1.0 + 1e-12) && st.a.abs() <= limits.acceleration * (1.0 + 1e-9));
            assert!(st.s >= prev.s - 1e-15, "s decreases at {t}");
            let smp = scaled.sample(t);
            let speeds = inverse(&robot, &smp.pose).unwrap().cable_speeds::<PlanarPose>(&smp.velocity);
            // The cap is held on both sides of each 1 mm segment; within it |dL/ds| varies by second
            // order at its maxima, ~1e-6 relative (as for the uniform cap).
            assert!(speeds.abs().max() <= v_cable * (1.0 + 1e-5), "{} m/s at {t}", speeds.abs().max());
            prev = st;
        }
    }

    #[test]
    fn corners_and_curves_are_taken_within_the_acceleration_limit() {
        let robot = seed::robot();
        let vmax = SVector::repeat(1.0); // cables fast enough not to matter
        let lim = MotionLimits { speed: 0.5, acceleration: 1.0, jerk: 10.0 };
        let delta = 5e-5;
        // A 100 mm square: three 90 degree corners at s = 0.1, 0.2, 0.3 m.
        let pts = [[0.0, 0.0], [0.1, 0.0], [0.1, 0.1], [0.0, 0.1], [0.0, 0.0]]
            .map(|p| SVector::<Real, 3>::from([p[0] - 0.1, p[1] - 0.1, 0.0]));
        let mut cum = [0.0; 5];
        let square = crate::trajectory::Polyline::new::<PlanarPose>(&pts, &mut cum).unwrap();
        let (mut v, mut t) = ([0.0; 401], [0.0; 401]); // 1 mm steps
        let traj = ScaledTrajectory::new(&robot, &square, &lim, &vmax, delta, &mut v[..], &mut t[..]).unwrap();
        // grbl's junction speed for 90 degrees: c = cos 45, R = delta c / (1 - c).
        let c = crate::consts::FRAC_1_SQRT_2;
        let v_j = sqrt(lim.acceleration * delta * c / (1.0 - c));
        for corner in [0.1, 0.2, 0.3] {
            let k = (corner / 1e-3) as usize;
            // The grid points around the corner are held to the junction speed (rounding only).
            for j in k - 1..=k + 1 {
                assert!(traj.speeds()[j] <= v_j * (1.0 + 1e-12), "corner {corner}: {} m/s", traj.speeds()[j]);
            }
        }
        assert!(traj.speeds()[50] > 10.0 * v_j); // but it does not crawl along the sides

        // The seed circle at 1 m/s: the normal acceleration v^2 / R holds the speed to sqrt(A R).
        let lim = MotionLimits { speed: 1.0, ..lim };
        let (mut v, mut t) = ([0.0; 2200], [0.0; 2200]);
        let traj = ScaledTrajectory::new(&robot, Circle::seed(), &lim, &vmax, delta, &mut v[..], &mut t[..]).unwrap();
        let v_curve = sqrt(lim.acceleration * seed::CIRCLE_RADIUS);
        // Rounding only: the curvature of the circle is exact.
        assert!(traj.speeds().iter().all(|&s| s <= v_curve * (1.0 + 1e-12)));
        assert!(traj.speeds()[1100] > 0.99 * v_curve);
    }

    #[test]
    fn bad_grids_are_errors() {
        let robot = seed::robot();
        let vmax = SVector::repeat(0.05);
        let lim = MotionLimits::REFERENCE;
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        assert!(matches!(
            ScaledTrajectory::new(&robot, Circle::seed(), &lim, &vmax, 5e-5, &mut a[..], &mut b[..]),
            Err(TrajectoryError::BufferLength { expected: 3, actual: 2 })
        ));
        let (mut a, mut b) = ([0.0; 10], [0.0; 9]);
        assert!(ScaledTrajectory::new(&robot, Circle::seed(), &lim, &vmax, 5e-5, &mut a[..], &mut b[..]).is_err());
    }
}
