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

use nalgebra::SVector;

use super::error::{positive, TrajectoryError};
use super::path::Path;
use super::profile::{MotionLimits, ProfileState};
use super::speed_cap::{point_cap, SpeedCap};
use super::timed::{sample_path, Sample, Sampler, Timed};
use crate::math::sqrt;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// A path timed under the motors' speed-limit curve. `S` is the storage of the two grid tables
/// (speeds m/s, times s): arrays or `&mut [f64]` without an allocator, `Vec<f64>` with one.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledTrajectory<Pa, S, const N: usize> {
    path: Pa,
    speeds: S,
    times: S,
    step: f64,
    cap: SpeedCap,
}

impl<Pa: Path<N>, S: AsRef<[f64]> + AsMut<[f64]>, const N: usize> ScaledTrajectory<Pa, S, N> {
    /// Plans `path` for `robot` with path limits `limits` (speed m/s and acceleration m/s^2; the
    /// jerk is not used) and cable speed limits `cable_speed_max` (m/s, one per cable), on a grid of
    /// `speeds.len()` equally spaced arc lengths, ends included. `speeds` and `times` must have the
    /// same length, at least 3; a step of 1 mm or finer keeps the cap's sampling error below 1e-5
    /// relative on the seed circle (see [`CAP_STEP`](super::CAP_STEP)).
    pub fn new<P: MotionPattern<N>, const M: usize>(
        robot: &Robot<P, N, M>,
        path: Pa,
        limits: &MotionLimits,
        cable_speed_max: &SVector<f64, M>,
        mut speeds: S,
        mut times: S,
    ) -> Result<Self, TrajectoryError> {
        let v_max = positive("speed", limits.speed)?;
        let a_max = positive("acceleration", limits.acceleration)?;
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
        let length = path.length();
        let step = length / (n - 1) as f64;
        // The speed limit at each grid point; `t` holds it for now.
        let mut slowest = SpeedCap { speed: f64::INFINITY, s: 0.0, cable: 0, ratio: 0.0 };
        for (k, slot) in t.iter_mut().enumerate() {
            let here = point_cap(robot, &path, step * k as f64, cable_speed_max)?;
            if here.speed < slowest.speed {
                slowest = here;
            }
            *slot = here.speed.min(v_max);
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
    pub fn speeds(&self) -> &[f64] {
        self.speeds.as_ref()
    }

    /// Total time, s.
    pub fn duration(&self) -> f64 {
        let t = self.times.as_ref();
        t[t.len() - 1]
    }

    /// The arc-length state at time `t` (s, clamped): constant acceleration within each segment.
    pub fn state(&self, t: f64) -> ProfileState {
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
        let s0 = self.step * k as f64;
        let s = (s0 + v[k] * tau + 0.5 * a * tau * tau).clamp(s0, (s0 + self.step).min(length));
        ProfileState { s, v: (v[k] + a * tau).max(0.0), a }
    }

    /// The set-point at time `t` (s, clamped); exactly the end pose, at rest, at the duration.
    pub fn sample(&self, t: f64) -> Sample<N> {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, self.duration()) };
        sample_path(&self.path, t, &self.state(t))
    }

    /// Samples every `period` (s), as [`Trajectory::sampler`](super::Trajectory::sampler) does.
    pub fn sampler(&self, period: f64) -> Result<Sampler<'_, Self, N>, TrajectoryError> {
        Sampler::new(self, period)
    }
}

impl<Pa: Path<N>, S: AsRef<[f64]> + AsMut<[f64]>, const N: usize> Timed<N> for ScaledTrajectory<Pa, S, N> {
    fn duration(&self) -> f64 {
        ScaledTrajectory::duration(self)
    }
    fn sample(&self, t: f64) -> Sample<N> {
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
            ScaledTrajectory::new(&robot, Circle::seed(), &limits, &vmax, &mut speeds[..], &mut times[..])
                .unwrap();
        let uniform =
            Trajectory::with_motor_limits(&robot, Circle::seed(), ProfileKind::Trapezoid, &limits, &vmax)
                .unwrap();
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
            let t = scaled.duration() * k as f64 / n as f64;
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
    fn bad_grids_are_errors() {
        let robot = seed::robot();
        let vmax = SVector::repeat(0.05);
        let lim = MotionLimits::REFERENCE;
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        assert!(matches!(
            ScaledTrajectory::new(&robot, Circle::seed(), &lim, &vmax, &mut a[..], &mut b[..]),
            Err(TrajectoryError::BufferLength { expected: 3, actual: 2 })
        ));
        let (mut a, mut b) = ([0.0; 10], [0.0; 9]);
        assert!(ScaledTrajectory::new(&robot, Circle::seed(), &lim, &vmax, &mut a[..], &mut b[..]).is_err());
    }
}
