//! Controllers: position control, tension optimisation, and the seed's hybrid force-position loop.
//!
//! One [`Controller::step`] per control cycle; it is a pure function of the robot, the state the
//! caller owns (the controller value), the cycle's input and the time step, and returns the commanded
//! cable lengths and winch steps. It is one stage of [`crate::cycle::Cycle`], which adds the tension
//! estimate, the pose estimate and supervision; shells drive the cycle, never the controller alone.
//! Every gain is per second or dimensionless, so one tuning holds at any control rate. Signs and units follow cdpr-math.md section 7:
//! - statics `A f + w = 0`; `W_real = -A F_real` is the external wrench the measured tensions balance;
//! - to raise a tension, shorten the cable: `dL = -g_f (L / EA) (F_set - F_real)`;
//! - the deflection under a wrench error is `K^-1 (W_real - W_set)`, so the pose command is
//!   `X_new = X_set + g_x K^-1 (W_set - W_real)`.
//!
//! The three kinds:
//! - [`ControlKind::Position`]: IK of the set pose to winch steps, minus a constant pretension stretch
//!   fixed at the first cycle (homing), as a position-controlled robot is run in practice;
//! - [`ControlKind::Tension`] (the paper's ref. [12]): closed-form tensions for the planned wrench and
//!   the cable stretch they imply, `L_cmd = L - L F_set / EA`; no feedback;
//! - [`ControlKind::Hybrid`] (the paper's Fig. 4): tension optimisation plus the force loop and the
//!   position loop on measured tensions. The paper applies `dL` to each cycle's IK; we accumulate it
//!   (the correction persists from cycle to cycle), which gives the force loop integral action: applied
//!   once per cycle only, it would leave `(EA / L) e / (1 + g_f)` of tension error for a length error e.
//!   The law is the integral `d(dL)/dt = -g_f (L / EA) dF` with `g_f` in 1/s.
use crate::Real;
use nalgebra::{SMatrix, SVector};

use crate::error::CoreError;
use crate::kinematics::{Kinematics, inverse_into, lengths};
use crate::pattern::MotionPattern;
use crate::robot::Robot;
use crate::stiffness::{cartesian, compliance_solve};
use crate::stretch::rest_lengths;
use crate::tension::{
    Choice, Limits, TensionResult, TensionStatus, closed_form, dykstra, exact_with_null, null_vector,
};

/// Which controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ControlKind {
    /// Inverse kinematics only.
    Position,
    /// Closed-form tensions and stretch compensation, open loop.
    Tension,
    /// Tension optimisation plus force and position feedback from measured tensions.
    Hybrid,
}

impl ControlKind {
    /// The name used on the command line and in logs.
    pub fn name(self) -> &'static str {
        match self {
            ControlKind::Position => "position",
            ControlKind::Tension => "tension",
            ControlKind::Hybrid => "hybrid",
        }
    }

    /// Parses `position`, `tension` or `hybrid`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "position" => Some(ControlKind::Position),
            "tension" => Some(ControlKind::Tension),
            "hybrid" => Some(ControlKind::Hybrid),
            _ => None,
        }
    }
}

/// Gains and limits, every value in SI units and independent of the control rate. Defaults are tuned
/// on the simulator's seed plant (docs/paper-reproduction.md) and hold from 100 Hz to 1 kHz.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ControlConfig {
    /// Which controller.
    pub kind: ControlKind,
    /// Planned tensions are kept this far inside [f_min, f_max], N (cdpr-math.md section 7).
    pub tension_margin: Real,
    /// Force-loop integral gain g_f, 1/s: the correction grows at `g_f (L / EA) dF` per second.
    pub force_gain: Real,
    /// Position-loop gain g_x (dimensionless): the fraction of the compliance correction `K^-1 dW` applied.
    pub pose_gain: Real,
    /// Project the force error on the null space of A before turning it into lengths, so that the force
    /// loop changes only the internal force and never moves the platform (cdpr-math.md section 7).
    pub project_null_space: bool,
    /// Bound on the accumulated force-loop length correction per cable, m.
    pub max_length_correction: Real,
    /// Bound on the rate of the force-loop correction per cable, m/s.
    pub max_length_rate: Real,
    /// Bound on the position-loop correction of the position, m (rotations: this over the
    /// robot's characteristic length, rad).
    pub max_pose_correction: Real,
    /// Time constant with which the position-loop correction follows `K^-1 dW`, s. The servo's load
    /// reading carries the torque that accelerates its rotor, so a pose loop faster than the servo
    /// would chase its own accelerations; 0 applies the correction at once.
    pub pose_time_constant: Real,
    /// Bound on the rate of the position-loop correction, m/s (rotations: over the reach).
    pub max_pose_rate: Real,
}

impl ControlConfig {
    /// Defaults for a controller kind.
    pub fn new(kind: ControlKind) -> Self {
        ControlConfig {
            kind,
            tension_margin: 0.5,
            force_gain: 20.0,
            pose_gain: 0.3,
            project_null_space: true,
            max_length_correction: 0.005,
            max_length_rate: 0.01,
            max_pose_correction: 0.01,
            pose_time_constant: 0.05,
            max_pose_rate: 0.02,
        }
    }

    /// Checks that every value is finite and in range; names the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let checks: [(&'static str, Real, bool); 8] = [
            ("pose_time_constant", self.pose_time_constant, self.pose_time_constant >= 0.0),
            ("max_pose_rate", self.max_pose_rate, self.max_pose_rate >= 0.0),
            ("tension_margin", self.tension_margin, self.tension_margin >= 0.0),
            ("force_gain", self.force_gain, (0.0..=1000.0).contains(&self.force_gain)),
            ("pose_gain", self.pose_gain, (0.0..=1.0).contains(&self.pose_gain)),
            ("max_length_correction", self.max_length_correction, self.max_length_correction >= 0.0),
            ("max_length_rate", self.max_length_rate, self.max_length_rate >= 0.0),
            ("max_pose_correction", self.max_pose_correction, self.max_pose_correction >= 0.0),
        ];
        for (name, v, ok) in checks {
            if !v.is_finite() || !ok {
                return Err(ConfigError::Field { name, value: v });
            }
        }
        Ok(())
    }
}

/// A controller setting that cannot work, or one the robot's limits cannot take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConfigError {
    /// A field is NaN, infinite or out of its range.
    Field {
        /// Field name, as in [`ControlConfig`] (and the cycle's configurations).
        name: &'static str,
        /// The value given.
        value: Real,
    },
    /// The robot's tension limits cannot take the setting (a margin that leaves no range).
    Limits(CoreError),
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::Field { name, value } => write!(f, "controller setting `{name}` = {value} is out of range"),
            ConfigError::Limits(e) => write!(f, "{e}"),
        }
    }
}

/// `limits` narrowed by `margin` on both sides, or the first cable whose range is too narrow for it.
pub fn narrowed_limits<const M: usize>(limits: &Limits<M>, margin: Real) -> Result<Limits<M>, ConfigError> {
    limits.try_narrowed(margin).map_err(ConfigError::Limits)
}

/// The tension level the distribution plans at: each cable's limits scaled by `scale` (the internal
/// force scales with them; the wrench balance does not), with `f_min` raised to at least `floor` N. A
/// pretension ramp (homing) runs `scale` from 0 to 1; a calibration holds at a low level, where the
/// stretch is small but every cable stays taut. It is an input of each cycle, never a second robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TensionLevel {
    /// Scale of the limits (1: the robot's own), >= 0.
    pub scale: Real,
    /// Smallest planned lower limit, N (0: none).
    pub floor: Real,
}

impl TensionLevel {
    /// The robot's own limits.
    pub const FULL: TensionLevel = TensionLevel { scale: 1.0, floor: 0.0 };

    /// `scale` of the limits with lower limits of at least `floor` N.
    pub const fn new(scale: Real, floor: Real) -> Self {
        TensionLevel { scale, floor }
    }

    /// The limits the distribution plans within at this level, narrowed by `margin` (at most a
    /// quarter of each scaled range, so that a low level keeps room between its bounds).
    pub fn limits<const M: usize>(&self, raw: &Limits<M>, margin: Real) -> Limits<M> {
        let mut l = *raw;
        for i in 0..M {
            let lo = (raw.f_min[i] * self.scale).max(self.floor);
            let hi = (raw.f_max[i] * self.scale).max(lo);
            let m = margin.min(0.25 * (hi - lo));
            l.f_min[i] = lo + m;
            l.f_max[i] = hi - m;
        }
        l
    }

    fn is_valid(&self) -> bool {
        self.scale.is_finite() && self.scale >= 0.0 && self.floor.is_finite() && self.floor >= 0.0
    }
}

impl Default for TensionLevel {
    fn default() -> Self {
        TensionLevel::FULL
    }
}

/// What the controller gets each cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput<const N: usize, const M: usize> {
    /// Set pose X_set.
    pub pose_set: SVector<Real, N>,
    /// Planned external wrench W_set on the platform (N, N m), e.g. the inertial wrench `-M a`.
    pub wrench_set: SVector<Real, N>,
    /// Measured cable tensions F_real, N, if the robot senses them (the hybrid loop needs them).
    pub tensions: Option<SVector<Real, M>>,
    /// Time since the previous cycle, s (the integral and rate bounds of the force loop use it).
    pub dt: Real,
    /// The tension level to plan at ([`TensionLevel::FULL`]: the robot's limits).
    pub level: TensionLevel,
}

/// What the controller flags about its own command (bit i = cable i).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Flags {
    /// The force-loop correction hit its magnitude bound.
    pub saturated: u32,
    /// The position-loop correction hit its bound.
    pub pose_saturated: bool,
    /// The tension distribution for the set pose was not feasible (whole robot).
    pub infeasible: bool,
}

impl Flags {
    /// True if any flag is raised.
    pub fn any(&self) -> bool {
        self.saturated != 0 || self.pose_saturated || self.infeasible
    }
}

/// The controller's output for one cycle.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<const N: usize, const M: usize> {
    /// Commanded cable (rest) lengths L_new, m.
    pub lengths: SVector<Real, M>,
    /// The same as winch goals, servo steps.
    pub steps: [i32; M],
    /// The pose the IK was evaluated at, X_new.
    pub pose_command: SVector<Real, N>,
    /// Planned tensions F_set, N.
    pub tensions_set: SVector<Real, M>,
    /// Status of the tension distribution at the set pose.
    pub tension_status: TensionStatus,
    /// Saturation and infeasibility.
    pub flags: Flags,
}

/// A controller: configuration plus the memory it carries from cycle to cycle (owned by the caller).
#[derive(Debug, Clone, PartialEq)]
pub struct Controller<const M: usize> {
    config: ControlConfig,
    /// The robot's own limits, and those the distribution plans within at `level`.
    raw: Limits<M>,
    limits: Limits<M>,
    level: TensionLevel,
    correction: SVector<Real, M>,
    /// The position loop's present correction (the first N entries; six cover every motion pattern).
    pose_dx: [Real; 6],
    /// Corrections held as they are (see [`Controller::freeze`]).
    frozen: bool,
    pretension_stretch: Option<SVector<Real, M>>,
}

impl<const M: usize> Controller<M> {
    /// A controller for `robot` in its initial state. Errors name the first invalid configuration field,
    /// or the cable whose tension range the margin leaves empty.
    pub fn new<P: MotionPattern<N>, const N: usize>(
        robot: &Robot<P, N, M>,
        config: ControlConfig,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        let limits = narrowed_limits(robot.limits(), config.tension_margin)?;
        Ok(Controller {
            config,
            raw: *robot.limits(),
            limits,
            level: TensionLevel::FULL,
            correction: SVector::zeros(),
            pose_dx: [0.0; 6],
            frozen: false,
            pretension_stretch: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ControlConfig {
        &self.config
    }

    /// The accumulated force-loop length correction, m.
    pub fn length_correction(&self) -> &SVector<Real, M> {
        &self.correction
    }

    /// Holds the force- and position-loop corrections where they are (`true`) or lets them follow the
    /// measured tensions again (`false`). A calibration sample is taken frozen: the hybrid loop brings
    /// the tensions near the plan, then the drums stand still while the servos are read.
    pub fn freeze(&mut self, frozen: bool) {
        self.frozen = frozen;
    }

    /// Forgets all memory (corrections, homing pretension).
    pub fn reset(&mut self) {
        self.correction = SVector::zeros();
        self.pose_dx = [0.0; 6];
        self.pretension_stretch = None;
    }

    /// One control cycle.
    pub fn step<P: MotionPattern<N>, const N: usize>(
        &mut self,
        robot: &Robot<P, N, M>,
        input: &ControlInput<N, M>,
    ) -> Result<Command<N, M>, CoreError> {
        if !input.wrench_set.iter().all(|x| x.is_finite()) {
            return Err(CoreError::NotFinite { what: "planned wrench" });
        }
        if !(input.dt.is_finite() && input.dt >= 0.0) {
            return Err(CoreError::NotFinite { what: "control time step" });
        }
        if input.level != self.level {
            if !input.level.is_valid() {
                return Err(CoreError::NotFinite { what: "tension level" });
            }
            // The robot's own level keeps the margin exactly as validated at construction.
            self.limits = if input.level == TensionLevel::FULL {
                self.raw.narrowed(self.config.tension_margin)
            } else {
                input.level.limits(&self.raw, self.config.tension_margin)
            };
            self.level = input.level;
        }
        // IK into local storage: `inverse` would copy the result out once more (the hot path).
        let mut kin_set = Kinematics::zeros();
        inverse_into(robot, &input.pose_set, &mut kin_set)?;
        let (f_set, status, null) = plan_tensions(&kin_set, &input.wrench_set, &self.limits);
        let mut flags = Flags { infeasible: status != TensionStatus::Feasible, ..Flags::default() };
        let measured = match input.tensions {
            Some(f) if f.iter().all(|x| x.is_finite()) => Some(f),
            Some(_) => return Err(CoreError::NotFinite { what: "measured tensions" }),
            None => None,
        };

        let (pose_command, lengths) = match self.config.kind {
            ControlKind::Position => {
                // Homing fixes the pretension stretch once, at the first cycle's pose.
                let stretch = *self
                    .pretension_stretch
                    .get_or_insert_with(|| kin_set.lengths - rest_lengths(robot, &kin_set.lengths, &f_set));
                (input.pose_set, kin_set.lengths - stretch)
            }
            ControlKind::Tension => (input.pose_set, rest_lengths(robot, &kin_set.lengths, &f_set)),
            ControlKind::Hybrid => {
                let mut pose = input.pose_set;
                if self.frozen {
                    // Held: the corrections stay as they are, so the drums stand still.
                    for i in 0..N.min(6) {
                        pose[i] += self.pose_dx[i];
                    }
                } else if let Some(f_real) = measured {
                    let (target, saturated) =
                        self.pose_correction(robot, &kin_set, &f_set, &f_real, &input.wrench_set)?;
                    pose += self.follow_pose_correction(robot, &target, input.dt);
                    flags.pose_saturated = saturated;
                    let ea = robot.axial_stiffness();
                    flags.saturated = self.force_loop(&kin_set, &f_set, &f_real, &ea, null.as_ref(), input.dt);
                }
                let l = if pose == input.pose_set { kin_set.lengths } else { lengths(robot, &pose)? };
                (pose, rest_lengths(robot, &l, &f_set) + self.correction)
            }
        };
        let mut steps = [0i32; M];
        for (i, s) in steps.iter_mut().enumerate() {
            *s = robot.winch_steps(i, lengths[i])?;
        }
        Ok(Command { lengths, steps, pose_command, tensions_set: f_set, tension_status: status, flags })
    }

    /// Moves the applied position-loop correction towards `target` with the loop's time constant and
    /// rate bound; returns the correction to apply.
    fn follow_pose_correction<P: MotionPattern<N>, const N: usize>(
        &mut self,
        robot: &Robot<P, N, M>,
        target: &SVector<Real, N>,
        dt: Real,
    ) -> SVector<Real, N> {
        let tau = self.config.pose_time_constant;
        let alpha = if tau > 0.0 { dt / (tau + dt) } else { 1.0 };
        let ell = robot.characteristic_length();
        let max = self.config.max_pose_rate * dt;
        let mut out = SVector::<Real, N>::zeros();
        let per_ell = 1.0 / ell;
        for i in 0..N.min(6) {
            let move_by = (target[i] - self.pose_dx[i]) * alpha;
            // Rotations are bounded at the reach: scaled there and back (a multiply, not a division).
            let step =
                if P::AXES[i] < 3 { move_by.clamp(-max, max) } else { (move_by * ell).clamp(-max, max) * per_ell };
            self.pose_dx[i] += step;
            out[i] = self.pose_dx[i];
        }
        out
    }

    /// Position loop: `dX = g_x K^-1 (W_set - W_real)` with `W_real = -A F_real`, bounded.
    // Always inlined on the AVR: called, at opt-level 2 it takes an argument on the stack, and LLVM-AVR
    // (nightly-2026-05-20) reads stack arguments one byte low on the ATmega2560, whose calls push a
    // 3-byte return address (docs/firmware.md; simavr: an invalid read at the first hybrid cycle).
    #[cfg_attr(target_arch = "avr", inline(always))]
    fn pose_correction<P: MotionPattern<N>, const N: usize>(
        &self,
        robot: &Robot<P, N, M>,
        kin: &Kinematics<N, M>,
        f_set: &SVector<Real, M>,
        f_real: &SVector<Real, M>,
        w_set: &SVector<Real, N>,
    ) -> Result<(SVector<Real, N>, bool), CoreError> {
        let w_real = -(kin.structure * f_real);
        let k = cartesian(robot, kin, f_set).total();
        // A regularisation of 1e-9 of K's scale keeps the solve defined at near-singular poses.
        let eps = 1e-9 * k.diagonal().iter().fold(0.0 as Real, |m, d| m.max(d.abs()));
        let twist = compliance_solve(&k, &(w_set - w_real), eps)? * self.config.pose_gain;
        // Bound the correction: translations by max_pose_correction, rotations by it over the reach.
        let ell = robot.characteristic_length();
        let size =
            (0..N).fold(0.0 as Real, |m, i| m.max(if P::AXES[i] < 3 { twist[i].abs() } else { twist[i].abs() * ell }));
        let saturated = size > self.config.max_pose_correction;
        let scale = if saturated { self.config.max_pose_correction / size } else { 1.0 };
        let twist = twist * scale;
        // The compliance gives a twist; pose coordinates differ from it only for Euler angles.
        let dx = if P::IDENTITY_RATE_MAP {
            twist
        } else {
            crate::math::solve(&P::rate_map(&kin.pose), &twist).unwrap_or(twist)
        };
        Ok((dx, saturated))
    }

    /// Force loop: accumulates `dL = -g_f (L / EA) dF`, rate- and magnitude-bounded; returns the
    /// saturation mask.
    fn force_loop<const N: usize>(
        &mut self,
        kin: &Kinematics<N, M>,
        f_set: &SVector<Real, M>,
        f_real: &SVector<Real, M>,
        ea: &SVector<Real, M>,
        null: Option<&SVector<Real, M>>,
        dt: Real,
    ) -> u32 {
        let mut df = f_set - f_real;
        if self.config.project_null_space {
            df = match null {
                Some(h) => h * h.dot(&df),
                None => project_null(&kin.structure, &df),
            };
        }
        let max_step = self.config.max_length_rate * dt;
        // The integral gain per cycle, g_f dt, is held under FORCE_STEP_GAIN: at low rates (20 Hz on the
        // ATmega2560) the per-second gain tuned for 100 Hz and up would take more than the loop's lags
        // allow in one step.
        let gain = (self.config.force_gain * dt).min(FORCE_STEP_GAIN);
        let mut saturated = 0;
        for i in 0..M {
            let step = (-gain * kin.lengths[i] / ea[i] * df[i]).clamp(-max_step, max_step);
            let c = self.correction[i] + step;
            let bound = self.config.max_length_correction;
            if c.abs() > bound {
                saturated |= 1u32.checked_shl(i as u32).unwrap_or(0);
            }
            self.correction[i] = c.clamp(-bound, bound);
        }
        saturated
    }
}

/// Largest force-loop integral gain per cycle, `g_f dt`. The loop is an integrator behind the tension
/// filter (`tension_filter`, 50 ms) and about one period of delay (compute, then the servo reaches its
/// goal a period after it is sent); for that loop the largest root of `z (z - 1) (z - p) + K a = 0`
/// (a = dt / (tau + dt), p = 1 - a) crosses the unit circle near K = 0.55 at every rate from 10 to 50
/// ms, and is 0.95-0.97 at K = 0.4. The default 20 /s reaches 0.4 at 50 Hz, so only slower loops are
/// held (20 Hz: 8 /s instead of 20), where the full gain was unstable (the Mega at 20 Hz stopped on
/// swinging tension estimates in about half its runs).
pub const FORCE_STEP_GAIN: Real = 0.4;

/// Planned tensions for the set pose: the clamped closed form for redundancy one (equal to the paper's
/// closed form wherever that is feasible), Dykstra towards the mean otherwise; with the null vector
/// when redundancy one gave one.
fn plan_tensions<const N: usize, const M: usize>(
    kin: &Kinematics<N, M>,
    w: &SVector<Real, N>,
    limits: &Limits<M>,
) -> (SVector<Real, M>, TensionStatus, Option<SVector<Real, M>>) {
    // Decided on the redundancy, which is known at compile time: a robot of redundancy one carries no
    // Dykstra code (10-20 KB of the ATmega2560's flash), whereas the exact method's error for other
    // redundancies would keep it.
    let (r, h) = if M == N + 1 {
        match exact_with_null(&kin.structure, w, limits, Choice::ClampedClosedForm) {
            Ok(rh) => rh,
            // Not reached (its only error is the redundancy); the closed form below takes over.
            Err(_) => (TensionResult::rank_deficient(&kin.structure, w, limits), None),
        }
    } else {
        (dykstra(&kin.structure, w, limits, &limits.mean(), &Default::default()), None)
    };
    if r.status == TensionStatus::RankDeficient {
        let cf = closed_form(&kin.structure, w, limits);
        return (cf.tensions, cf.status, None);
    }
    (r.tensions, r.status, h)
}

/// The part of `df` in the null space of A: what lengths can change without moving the platform.
fn project_null<const N: usize, const M: usize>(a: &SMatrix<Real, N, M>, df: &SVector<Real, M>) -> SVector<Real, M> {
    if let Some(h) = null_vector(a) {
        return h * h.dot(df);
    }
    // General redundancy: df - A^+ A df.
    match crate::math::spd_solve(&crate::math::gram(a), &(a * df)) {
        Some(y) => df - a.transpose() * y,
        None => SVector::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::inverse;
    use crate::seed;
    use crate::tension::{exact, null_vector};

    fn input(pose: SVector<Real, 3>, tensions: Option<SVector<Real, 4>>) -> ControlInput<3, 4> {
        ControlInput { pose_set: pose, wrench_set: SVector::zeros(), tensions, dt: 1e-3, level: TensionLevel::FULL }
    }

    /// Hooke's law on a rest length: the tension a cable of rest length `l0` carries at length `l`.
    fn hooke(ea: Real, l: Real, l0: Real) -> Real {
        (ea * (l - l0) / l0).max(0.0)
    }

    #[test]
    fn position_control_is_inverse_kinematics_minus_the_homing_stretch() {
        let robot = seed::robot();
        let mut c = Controller::new(&robot, ControlConfig::new(ControlKind::Position)).unwrap();
        let p0 = seed::circle_pose(0.0);
        let first = c.step(&robot, &input(p0, None)).unwrap();
        let p1 = seed::circle_pose(0.5);
        let second = c.step(&robot, &input(p1, None)).unwrap();
        let (k0, k1) = (inverse(&robot, &p0).unwrap(), inverse(&robot, &p1).unwrap());
        // The stretch is fixed at homing, so length changes equal IK changes exactly (to rounding).
        assert!(((second.lengths - first.lengths) - (k1.lengths - k0.lengths)).abs().max() < 1e-12);
        // ... and at the home pose the rest lengths carry the planned tensions by Hooke's law (1e-9
        // relative: the rest length is computed in closed form, so only rounding remains).
        for i in 0..4 {
            let f = hooke(robot.cable(i).ea, k0.lengths[i], first.lengths[i]);
            assert!((f - first.tensions_set[i]).abs() < 1e-9 * first.tensions_set[i], "cable {i}: {f}");
        }
    }

    #[test]
    fn tension_control_commands_the_rest_lengths_of_the_planned_tensions() {
        let robot = seed::robot();
        let mut c = Controller::new(&robot, ControlConfig::new(ControlKind::Tension)).unwrap();
        let p = seed::circle_pose(2.0);
        let cmd = c.step(&robot, &input(p, None)).unwrap();
        let k = inverse(&robot, &p).unwrap();
        for i in 0..4 {
            // Hooke's law on the commanded rest length gives back the planned tension (1e-9 relative,
            // as above).
            let f = hooke(robot.cable(i).ea, k.lengths[i], cmd.lengths[i]);
            assert!((f - cmd.tensions_set[i]).abs() < 1e-9 * cmd.tensions_set[i]);
            assert!(cmd.tensions_set[i] >= 1.5 - 1e-9 && cmd.tensions_set[i] <= 19.5 + 1e-9); // margin 0.5 N
        }
        assert_eq!(cmd.tension_status, TensionStatus::Feasible);
    }

    #[test]
    fn a_tension_level_plans_within_the_scaled_limits_and_level_zero_plans_nothing() {
        let robot = seed::robot();
        let mut c = Controller::new(&robot, ControlConfig::new(ControlKind::Tension)).unwrap();
        let p = seed::circle_pose(1.0);
        let full = c.clone().step(&robot, &input(p, None)).unwrap();
        // 0.55 of [1, 20] N with lower limits of at least 3.5 N is [3.5, 11] N, narrowed by the 0.5 N
        // margin to [4, 10.5] N; the closed form plans inside it (to its 1e-9 N tolerance).
        let low = ControlInput { level: TensionLevel::new(0.55, 3.5), ..input(p, None) };
        let cmd = c.step(&robot, &low).unwrap();
        assert!(cmd.tensions_set.iter().all(|f| (4.0 - 1e-9..=10.5 + 1e-9).contains(f)), "{}", cmd.tensions_set);
        assert_eq!(cmd.tension_status, TensionStatus::Feasible);
        assert!(cmd.tensions_set.max() < full.tensions_set.max());
        // Level zero: no tension planned, so the rest lengths are the geometric ones (homing's start).
        let zero = ControlInput { level: TensionLevel::new(0.0, 0.0), ..input(p, None) };
        let cmd = c.step(&robot, &zero).unwrap();
        let k = inverse(&robot, &p).unwrap();
        assert!(cmd.tensions_set.abs().max() < 1e-9, "{}", cmd.tensions_set);
        assert!((cmd.lengths - k.lengths).abs().max() < 1e-12);
        // Back at the robot's own level, the command is a fresh controller's.
        assert_eq!(c.step(&robot, &input(p, None)).unwrap(), full);
        // A level that is not a number is refused.
        let bad = ControlInput { level: TensionLevel::new(Real::NAN, 0.0), ..input(p, None) };
        assert!(c.step(&robot, &bad).is_err());
    }

    #[test]
    fn raising_a_tension_shortens_the_cable_and_leaves_the_platform_in_place() {
        let robot = seed::robot();
        let mut c = Controller::new(&robot, ControlConfig::new(ControlKind::Hybrid)).unwrap();
        let p = seed::circle_pose(1.0);
        let plain = c.clone().step(&robot, &input(p, None)).unwrap();
        // Measured tensions below plan by a null-space pattern: the loop must shorten along h only.
        let k = inverse(&robot, &p).unwrap();
        let h = null_vector(&k.structure).unwrap();
        let measured = plain.tensions_set - h * 2.0;
        let cmd = c.step(&robot, &input(p, Some(measured))).unwrap();
        let dl = cmd.lengths - plain.lengths;
        for i in 0..4 {
            assert!(dl[i] < 0.0, "cable {i} must shorten, dL = {}", dl[i]);
        }
        // A balanced null-space error leaves W_real = W_set: no pose correction (to rounding).
        assert!((cmd.pose_command - p).abs().max() < 1e-12);
        // By Hooke's law at the fixed pose, the shortening raises each tension by g_f dt of its error
        // (20 /s * 1 ms = 2 %), i.e. by 0.02 * 2 h_i: checked to 1 % of that change (Hooke's law is
        // nonlinear in L0 only at the relative order dL / L0 ~ 1e-6).
        for i in 0..4 {
            let ea = robot.cable(i).ea;
            let raised = hooke(ea, k.lengths[i], cmd.lengths[i]) - hooke(ea, k.lengths[i], plain.lengths[i]);
            let expect = 0.02 * 2.0 * h[i];
            assert!((raised - expect).abs() < 1e-2 * expect.abs(), "cable {i}: {raised} vs {expect}");
        }
    }

    /// The pose where cables of rest lengths `rest` balance the external wrench `w`, by Newton's
    /// method on finite differences of the cable wrench (independent of the controller's stiffness).
    fn equilibrium(
        robot: &crate::SeedRobot,
        rest: &SVector<Real, 4>,
        w: &SVector<Real, 3>,
        x0: SVector<Real, 3>,
    ) -> SVector<Real, 3> {
        let residual = |x: &SVector<Real, 3>| {
            let k = inverse(robot, x).unwrap();
            let f = SVector::<Real, 4>::from_fn(|i, _| hooke(robot.cable(i).ea, k.lengths[i], rest[i]));
            k.structure * f + w
        };
        let mut x = x0;
        for _ in 0..20 {
            let r = residual(&x);
            let mut jac = SMatrix::<Real, 3, 3>::zeros();
            for j in 0..3 {
                let mut dx = SVector::<Real, 3>::zeros();
                dx[j] = 1e-7;
                jac.set_column(j, &((residual(&(x + dx)) - residual(&(x - dx))) / 2e-7));
            }
            x -= jac.lu().solve(&r).unwrap();
        }
        x
    }

    #[test]
    fn a_measured_external_force_is_compensated_so_the_platform_rests_at_the_set_pose() {
        let robot = seed::robot();
        let mut config = ControlConfig::new(ControlKind::Hybrid);
        config.force_gain = 0.0; // the position loop alone, applied at once
        config.pose_time_constant = 0.0;
        config.pose_gain = 1.0;
        config.max_pose_rate = 1e3;
        let mut c = Controller::new(&robot, config).unwrap();
        let p = seed::circle_pose(0.0);
        let k = inverse(&robot, &p).unwrap();
        // Tensions balancing an external push of +1 N in x: A F = -w.
        let w_ext = SVector::from([1.0, 0.0, 0.0]);
        let f = exact(&k.structure, &w_ext, robot.limits(), Choice::ClampedClosedForm).unwrap().tensions;
        let open = c.clone().step(&robot, &input(p, None)).unwrap();
        let cmd = c.step(&robot, &input(p, Some(f))).unwrap();
        // Without correction the push deflects the platform by K^-1 w; the corrected rest lengths put
        // the equilibrium under the push back on the set pose, to second order in the deflection (K
        // varies with the pose and the planned tensions are the controller's): within 10 % of the
        // uncorrected deflection.
        let deflected = equilibrium(&robot, &open.lengths, &w_ext, p);
        let corrected = equilibrium(&robot, &cmd.lengths, &w_ext, p);
        let d0 = (deflected - p).fixed_rows::<2>(0).norm();
        assert!(d0 > 1e-5 && deflected[0] > p[0], "the push moves the platform along +x: {d0}");
        let d1 = (corrected - p).fixed_rows::<2>(0).norm();
        assert!(d1 < 0.1 * d0, "corrected {d1} m vs uncorrected {d0} m");
        assert!(cmd.pose_command[0] < p[0]);
    }

    #[test]
    fn bad_input_and_settings_are_errors_naming_what_is_wrong() {
        let robot = seed::robot();
        let mut c = Controller::new(&robot, ControlConfig::new(ControlKind::Hybrid)).unwrap();
        let p = seed::circle_pose(0.0);
        assert!(c.step(&robot, &input(p, Some(SVector::repeat(Real::NAN)))).is_err());
        assert!(c.step(&robot, &input(SVector::from([5.0, 0.0, 0.0]), None)).is_err());
        assert!(c.step(&robot, &ControlInput { dt: Real::NAN, ..input(p, None) }).is_err());
        let mut bad = ControlConfig::new(ControlKind::Hybrid);
        bad.force_gain = Real::NAN;
        assert!(matches!(Controller::<4>::new(&robot, bad), Err(ConfigError::Field { name: "force_gain", .. })));
        // The seed's tensions lie in [1, 20] N: a 10 N margin leaves nothing, and says so.
        let mut wide = ControlConfig::new(ControlKind::Hybrid);
        wide.tension_margin = 10.0;
        let e = Controller::<4>::new(&robot, wide).unwrap_err();
        assert!(matches!(e, ConfigError::Limits(CoreError::TensionMargin { cable: 0, .. })));
        let text = std::format!("{e}");
        assert!(text.contains("[1, 20] N") && text.contains("10 N"), "{text}");
    }
}
