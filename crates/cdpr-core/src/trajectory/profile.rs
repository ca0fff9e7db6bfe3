//! Rest-to-rest timing profiles along a distance: the trapezoid and the symmetric 7-segment S-curve.
//!
//! Formulas of cdpr-math.md section 9. Both profiles start and end at rest (speed and acceleration
//! zero), reach exactly the distance at the duration, and never exceed the given limits; when the
//! distance is too short for the cruise speed, the cruise speed is lowered in closed form.
use super::error::{TrajectoryError, positive};
use crate::Real;
use crate::math::sqrt;

/// Limits of a 1-D motion: speed (m/s), acceleration (m/s^2) and jerk (m/s^3). For a path they act on
/// the arc length; for a cable on its length. The trapezoid ignores the jerk.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// Largest speed, m/s.
    pub speed: Real,
    /// Largest acceleration and deceleration, m/s^2.
    pub acceleration: Real,
    /// Largest jerk, m/s^3 (S-curve only).
    pub jerk: Real,
}

impl MotionLimits {
    /// The reference example of cdpr-math.md section 9: V = 0.2 m/s, A = 1 m/s^2, J = 10 m/s^3.
    pub const REFERENCE: MotionLimits = MotionLimits { speed: 0.2, acceleration: 1.0, jerk: 10.0 };

    /// The same limits with the speed lowered to at most `speed` (m/s).
    pub fn with_speed_at_most(self, speed: Real) -> Self {
        // Not Real::min, which would replace a NaN limit by `speed` and hide it from validation.
        MotionLimits { speed: if speed < self.speed { speed } else { self.speed }, ..self }
    }
}

/// Which profile shape to plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProfileKind {
    /// Trapezoidal speed: bounded speed and acceleration, jumps in acceleration.
    Trapezoid,
    /// 7-segment jerk-limited S-curve: bounded speed, acceleration and jerk. The default, because
    /// steps in acceleration excite the cables' spring-mass modes.
    #[default]
    SCurve,
}

/// Position, speed and acceleration of a profile at one time: `s` (m), `v = ds/dt` (m/s),
/// `a = d^2 s/dt^2` (m/s^2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProfileState {
    /// Distance travelled, m.
    pub s: Real,
    /// Speed, m/s.
    pub v: Real,
    /// Acceleration, m/s^2.
    pub a: Real,
}

/// The trapezoidal rest-to-rest profile over a distance D: accelerate at A to the cruise speed,
/// cruise, decelerate at A. If D < V^2 / A it is a triangle with peak speed sqrt(D A).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trapezoid {
    distance: Real,
    cruise: Real,
    accel: Real,
    t_acc: Real,
    t_cruise: Real,
}

impl Trapezoid {
    /// Plans distance `distance` (m, > 0) under `limits` (speed and acceleration > 0, finite).
    pub fn new(distance: Real, limits: &MotionLimits) -> Result<Self, TrajectoryError> {
        let d = positive("distance", distance)?;
        let v = positive("speed", limits.speed)?;
        let a = positive("acceleration", limits.acceleration)?;
        // Section 9: with D >= V^2/A the cruise speed V is reached; otherwise the peak is sqrt(D A).
        let v = if d >= v * v / a { v } else { sqrt(d * a) };
        let t_acc = v / a;
        let t_cruise = (d / v - t_acc).max(0.0);
        Ok(Trapezoid { distance: d, cruise: v, accel: a, t_acc, t_cruise })
    }

    /// Total time, s: D/V + V/A, or 2 sqrt(D/A) for the triangle.
    pub fn duration(&self) -> Real {
        2.0 * self.t_acc + self.t_cruise
    }

    /// Distance, m.
    pub fn distance(&self) -> Real {
        self.distance
    }

    /// Speed reached, m/s (the limit, or sqrt(D A) for a triangle).
    pub fn peak_speed(&self) -> Real {
        self.cruise
    }

    /// Time spent accelerating, s (the same is spent decelerating).
    pub fn accel_time(&self) -> Real {
        self.t_acc
    }

    /// Time at cruise speed, s.
    pub fn cruise_time(&self) -> Real {
        self.t_cruise
    }

    /// State at time `t` (s, clamped to [0, duration]).
    pub fn at(&self, t: Real) -> ProfileState {
        let t_end = self.duration();
        if t.is_nan() || t <= 0.0 {
            return ProfileState::default();
        }
        if t >= t_end {
            return ProfileState { s: self.distance, v: 0.0, a: 0.0 };
        }
        let (a, v) = (self.accel, self.cruise);
        let d_acc = 0.5 * v * self.t_acc;
        if t < self.t_acc {
            ProfileState { s: 0.5 * a * t * t, v: a * t, a }
        } else if t <= self.t_acc + self.t_cruise {
            ProfileState { s: d_acc + v * (t - self.t_acc), v, a: 0.0 }
        } else {
            // Mirror of the acceleration phase, so that s(T) = D exactly.
            let w = t_end - t;
            ProfileState { s: self.distance - 0.5 * a * w * w, v: a * w, a: -a }
        }
    }
}

/// The symmetric 7-segment jerk-limited S-curve, rest to rest, over a distance D (section 9):
/// jerk +J for T_j, constant acceleration for T_a, jerk -J for T_j, cruise for T_v, and the mirror.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SCurve {
    distance: Real,
    cruise: Real,
    jerk: Real,
    t_j: Real,
    t_a: Real,
    t_v: Real,
}

impl SCurve {
    /// Plans distance `distance` (m, > 0) under `limits` (speed, acceleration and jerk > 0, finite).
    pub fn new(distance: Real, limits: &MotionLimits) -> Result<Self, TrajectoryError> {
        let d = positive("distance", distance)?;
        let v = positive("speed", limits.speed)?;
        let a = positive("acceleration", limits.acceleration)?;
        let j = positive("jerk", limits.jerk)?;
        let (t_j, t_a) = Self::accel_times(v, a, j);
        let d_acc = v * (t_a + 2.0 * t_j) * 0.5;
        if 2.0 * d_acc <= d {
            let t_v = (d - 2.0 * d_acc) / v;
            return Ok(SCurve { distance: d, cruise: v, jerk: j, t_j, t_a, t_v });
        }
        // Too short to reach V: the largest cruise speed v with 2 d_acc(v) = D, in closed form.
        // With v >= A^2/J: d_acc = v^2/(2A) + v A/(2J), a quadratic in v.
        // With v < A^2/J (A never reached): d_acc = v sqrt(v/J), so v = (D^2 J / 4)^(1/3).
        let v_quad = 0.5 * a * (-a / j + sqrt(a * a / (j * j) + 4.0 * d / a));
        let v = if v_quad >= a * a / j { v_quad } else { crate::math::cbrt(d * d * j * 0.25) };
        let (t_j, t_a) = Self::accel_times(v, a, j);
        Ok(SCurve { distance: d, cruise: v, jerk: j, t_j, t_a, t_v: 0.0 })
    }

    /// (T_j, T_a) for cruise speed v: T_j = A/J, T_a = v/A - A/J if v J >= A^2, else T_j = sqrt(v/J).
    fn accel_times(v: Real, a: Real, j: Real) -> (Real, Real) {
        if v * j >= a * a { (a / j, (v / a - a / j).max(0.0)) } else { (sqrt(v / j), 0.0) }
    }

    /// Total time, s: 2 (T_a + 2 T_j) + T_v.
    pub fn duration(&self) -> Real {
        2.0 * self.accel_duration() + self.t_v
    }

    /// Distance, m.
    pub fn distance(&self) -> Real {
        self.distance
    }

    /// Cruise speed, m/s (the limit, or lower for short distances).
    pub fn peak_speed(&self) -> Real {
        self.cruise
    }

    /// Peak acceleration J T_j, m/s^2.
    pub fn peak_acceleration(&self) -> Real {
        self.jerk * self.t_j
    }

    /// Jerk phase duration T_j, s.
    pub fn jerk_time(&self) -> Real {
        self.t_j
    }

    /// Constant-acceleration duration T_a, s.
    pub fn constant_accel_time(&self) -> Real {
        self.t_a
    }

    /// Cruise duration T_v, s.
    pub fn cruise_time(&self) -> Real {
        self.t_v
    }

    fn accel_duration(&self) -> Real {
        self.t_a + 2.0 * self.t_j
    }

    /// The acceleration phase at time tau in [0, T_acc] from rest.
    fn accel_phase(&self, tau: Real) -> ProfileState {
        let (j, t_j, v) = (self.jerk, self.t_j, self.cruise);
        let t_acc = self.accel_duration();
        if tau <= t_j {
            ProfileState { s: j * tau * tau * tau / 6.0, v: 0.5 * j * tau * tau, a: j * tau }
        } else if tau <= t_j + self.t_a {
            let (a_p, v1, s1) = (j * t_j, 0.5 * j * t_j * t_j, j * t_j * t_j * t_j / 6.0);
            let u = tau - t_j;
            ProfileState { s: s1 + v1 * u + 0.5 * a_p * u * u, v: v1 + a_p * u, a: a_p }
        } else {
            // Counted back from the end of the phase, where v = V, a = 0 and s = d_acc = V T_acc / 2.
            let w = t_acc - tau;
            let d_acc = 0.5 * v * t_acc;
            ProfileState { s: d_acc - v * w + j * w * w * w / 6.0, v: v - 0.5 * j * w * w, a: j * w }
        }
    }

    /// State at time `t` (s, clamped to [0, duration]).
    pub fn at(&self, t: Real) -> ProfileState {
        let t_end = self.duration();
        if t.is_nan() || t <= 0.0 {
            return ProfileState::default();
        }
        if t >= t_end {
            return ProfileState { s: self.distance, v: 0.0, a: 0.0 };
        }
        let t_acc = self.accel_duration();
        if t <= t_acc {
            self.accel_phase(t)
        } else if t <= t_acc + self.t_v {
            ProfileState { s: 0.5 * self.cruise * t_acc + self.cruise * (t - t_acc), v: self.cruise, a: 0.0 }
        } else {
            // The deceleration mirrors the acceleration: s(t) = D - s_acc(T - t).
            let m = self.accel_phase(t_end - t);
            ProfileState { s: self.distance - m.s, v: m.v, a: -m.a }
        }
    }
}

/// A planned profile of either kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Profile {
    /// Trapezoidal speed.
    Trapezoid(Trapezoid),
    /// Jerk-limited S-curve.
    SCurve(SCurve),
}

impl Profile {
    /// Plans `distance` (m) with the shape `kind` under `limits`.
    pub fn new(kind: ProfileKind, distance: Real, limits: &MotionLimits) -> Result<Self, TrajectoryError> {
        Ok(match kind {
            ProfileKind::Trapezoid => Profile::Trapezoid(Trapezoid::new(distance, limits)?),
            ProfileKind::SCurve => Profile::SCurve(SCurve::new(distance, limits)?),
        })
    }

    /// Total time, s.
    pub fn duration(&self) -> Real {
        match self {
            Profile::Trapezoid(p) => p.duration(),
            Profile::SCurve(p) => p.duration(),
        }
    }

    /// Distance, m.
    pub fn distance(&self) -> Real {
        match self {
            Profile::Trapezoid(p) => p.distance(),
            Profile::SCurve(p) => p.distance(),
        }
    }

    /// Highest speed reached, m/s.
    pub fn peak_speed(&self) -> Real {
        match self {
            Profile::Trapezoid(p) => p.peak_speed(),
            Profile::SCurve(p) => p.peak_speed(),
        }
    }

    /// State at time `t` (s, clamped to [0, duration]).
    pub fn at(&self, t: Real) -> ProfileState {
        match self {
            Profile::Trapezoid(p) => p.at(t),
            Profile::SCurve(p) => p.at(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Samples `f` on a fine grid and checks the profile's kinematics: starts at 0, ends at D, speed,
    /// acceleration and jerk (by finite differences) within the limits, and s monotone.
    fn check(p: &Profile, lim: &MotionLimits, jerk_limited: bool) {
        let t_end = p.duration();
        let n = 20_000;
        let dt = t_end / n as Real;
        assert_eq!(p.at(0.0), ProfileState::default());
        assert_eq!(p.at(t_end).s, p.distance()); // exactly D at T, by construction
        let mut prev = p.at(0.0);
        for k in 1..=n {
            let st = p.at(k as Real * dt);
            // The limits hold to rounding; 1e-12 relative covers the closed-form lowering of V.
            assert!(st.v <= lim.speed * (1.0 + 1e-12) && st.v >= -1e-15, "v {}", st.v);
            assert!(st.a.abs() <= lim.acceleration * (1.0 + 1e-12), "a {}", st.a);
            assert!(st.s >= prev.s - 1e-15, "s decreases at step {k}");
            // Consistency: ds/dt matches the finite difference of s; the error of the mean-value speed
            // against the midpoint speed is dt^2 * max|jerk| / 24 (or dt * A for a trapezoid's corners).
            let fd_v = (st.s - prev.s) / dt;
            let mid = p.at((k as Real - 0.5) * dt);
            let tol = if jerk_limited { dt * dt * lim.jerk / 24.0 + 1e-9 } else { dt * lim.acceleration };
            assert!((fd_v - mid.v).abs() <= tol, "fd speed {fd_v} vs {} at step {k}", mid.v);
            if jerk_limited {
                // Continuous acceleration with slope at most J (finite difference, plus rounding).
                assert!((st.a - prev.a).abs() <= lim.jerk * dt * (1.0 + 1e-9) + 1e-12, "jerk at step {k}");
            }
            prev = st;
        }
        assert_eq!(p.at(t_end), ProfileState { s: p.distance(), v: 0.0, a: 0.0 });
        // n dt may fall short of T by rounding; the state there is at rest to rounding.
        assert!((prev.s - p.distance()).abs() < 1e-12 && prev.v.abs() < 1e-12 && prev.a.abs() < 1e-9);
    }

    #[test]
    fn reference_example_durations() {
        // cdpr-math.md section 9: D = 0.7 m gives T = 3.70 s (trapezoid) and 3.80 s (S-curve).
        let lim = MotionLimits::REFERENCE;
        let t = Trapezoid::new(0.7, &lim).unwrap();
        // Closed forms in exact decimals: rounding only (1e-15 s).
        assert!((t.duration() - 3.70).abs() < 1e-12);
        let s = SCurve::new(0.7, &lim).unwrap();
        assert!((s.duration() - 3.80).abs() < 1e-12);
        assert!((s.jerk_time() - 0.1).abs() < 1e-12);
        assert!((s.constant_accel_time() - 0.1).abs() < 1e-12);
        assert!((s.cruise_time() - 3.2).abs() < 1e-12);
        check(&Profile::Trapezoid(t), &lim, false);
        check(&Profile::SCurve(s), &lim, true);
    }

    #[test]
    fn triangle_and_short_s_curves() {
        let lim = MotionLimits::REFERENCE;
        // D = 0.02 m < V^2/A = 0.04 m: triangle, T = 2 sqrt(D/A), peak sqrt(D A).
        let t = Trapezoid::new(0.02, &lim).unwrap();
        assert!((t.duration() - 2.0 * sqrt(0.02)).abs() < 1e-12);
        assert!((t.peak_speed() - sqrt(0.02)).abs() < 1e-12);
        check(&Profile::Trapezoid(t), &lim, false);
        // S-curve below 2 d_acc = 0.06 m, still reaching A (v >= A^2/J = 0.1 m/s): D = 0.05 m.
        // And far below it, A is never reached: D = 0.001 m gives v = (D^2 J / 4)^(1/3).
        for d in [0.05, 0.001, 0.059_999] {
            let s = SCurve::new(d, &lim).unwrap();
            assert_eq!(s.cruise_time(), 0.0);
            assert!(s.peak_speed() < lim.speed);
            check(&Profile::SCurve(s), &lim, true);
        }
        let tiny = SCurve::new(0.001, &lim).unwrap();
        assert!((tiny.peak_speed() - crate::math::cbrt(0.001 * 0.001 * 10.0 / 4.0)).abs() < 1e-15);
        assert!(tiny.peak_acceleration() < lim.acceleration);
        // Long distances that just reach V are continuous with the short-distance branch.
        let edge = SCurve::new(0.06, &lim).unwrap();
        assert!((edge.peak_speed() - 0.2).abs() < 1e-12 && edge.cruise_time().abs() < 1e-12);
    }

    #[test]
    fn low_jerk_s_curve_never_reaches_the_acceleration_limit() {
        // V J < A^2: T_j = sqrt(V/J), T_a = 0 (section 9, second case).
        let lim = MotionLimits { speed: 0.2, acceleration: 1.0, jerk: 2.0 };
        let s = SCurve::new(1.0, &lim).unwrap();
        assert!((s.jerk_time() - sqrt(0.1)).abs() < 1e-15);
        assert_eq!(s.constant_accel_time(), 0.0);
        check(&Profile::SCurve(s), &lim, true);
    }

    #[test]
    fn bad_limits_are_typed_errors() {
        let good = MotionLimits::REFERENCE;
        for (lim, d) in [
            (MotionLimits { speed: -1.0, ..good }, 1.0),
            (MotionLimits { acceleration: 0.0, ..good }, 1.0),
            (MotionLimits { jerk: Real::NAN, ..good }, 1.0),
            (good, 0.0),
            (good, Real::INFINITY),
        ] {
            assert!(SCurve::new(d, &lim).is_err());
        }
        assert!(matches!(
            Trapezoid::new(1.0, &MotionLimits { speed: -1.0, ..good }),
            Err(TrajectoryError::NotPositive { what: "speed", .. })
        ));
        assert!(matches!(
            SCurve::new(1.0, &MotionLimits { jerk: Real::NAN, ..good }),
            Err(TrajectoryError::NotFinite { what: "jerk" })
        ));
        // The trapezoid ignores the jerk.
        assert!(Trapezoid::new(1.0, &MotionLimits { jerk: Real::NAN, ..good }).is_ok());
    }
}
