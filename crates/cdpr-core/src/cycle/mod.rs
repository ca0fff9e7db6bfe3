//! One control cycle as a pure step: servo readings in, winch goals and a stop request out.
//!
//! [`Cycle::step`] is the loop that drives servos, on hardware and in simulation alike: each call
//! takes the time, the set-point sample and one reading per servo (position, speed, load, alarm bits,
//! the goal the servo reports holding), and returns the goals to send, the estimated tensions and
//! pose, flags, and a stop request with its reason. Inside, in this order:
//! 1. the tension estimate from each servo's load and speed through its calibration
//!    ([`crate::sensing`]), low-pass filtered with a time constant in seconds;
//! 2. the pose estimate: the encoder lengths, stretch-corrected with the estimated tensions, through
//!    forward kinematics warm-started where the last two estimates head ([`crate::fk::pose_from_encoders`]);
//! 3. supervision of every cable and servo ([`Supervisor`]);
//! 4. the controller ([`crate::control`]) at the set pose led by the servos' lag, with the planned
//!    wrench `W_set = w + m g - M a` of the model platform (the robot file's mass, inertia, centre of
//!    mass and gravity; [`crate::platform::Platform::wrench`]).
//!
//! Everything with a time scale is in seconds (gains per second, filter constants, grace times), and
//! the cycle measures its own time step from the times it is given, so one tuning holds at any rate.
//! No allocation, `no_std`. The shells around it (the simulator, the host's bus, the firmware) only
//! move readings in and goals out; [`crate::session::Session`] adds the procedures (a plan to follow,
//! a hold, a pretension ramp), the stop and hold phases and the outcome.
mod supervisor;
#[cfg(test)]
pub(crate) mod tests;

use crate::Real;
pub use supervisor::{ALARM_BITS, SLACK_PLAN_FACTOR, StopReason, Supervisor, SupervisorConfig, alarm_names};

use nalgebra::SVector;

pub use crate::control::TensionLevel;
use crate::control::{Command, ConfigError, ControlConfig, ControlInput, ControlKind, Controller};
use crate::fk::{FkSettings, pose_from_encoders};
use crate::pattern::MotionPattern;
use crate::platform::Platform;
use crate::robot::Robot;
use crate::sensing::TensionSensor;

/// What one servo reports each cycle, in its own register units.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Reading {
    /// Present position, steps (multi-turn).
    pub position: i32,
    /// Present speed, steps/s (signed).
    pub speed: i32,
    /// Present load, 0.1 % of PWM duty (signed).
    pub load: i32,
    /// Alarm bits (status register 65 or the reply's status byte).
    pub status: u8,
    /// The goal position the servo reports holding, steps (register 67).
    pub goal: i32,
}

/// The planned motion at this cycle's time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetPoint<const N: usize> {
    /// Set pose.
    pub pose: SVector<Real, N>,
    /// Its rate (m/s, rad/s).
    pub velocity: SVector<Real, N>,
    /// Its second rate (m/s^2, rad/s^2).
    pub acceleration: SVector<Real, N>,
    /// A known external wrench on the platform besides inertia (a hung weight, a tool), N and N m.
    pub wrench: SVector<Real, N>,
    /// The tension level to plan at (a pretension ramp, a calibration's low level; else full).
    pub tension: TensionLevel,
}

impl<const N: usize> SetPoint<N> {
    /// A still set-point at `pose`.
    pub fn still(pose: SVector<Real, N>) -> Self {
        SetPoint {
            pose,
            velocity: SVector::zeros(),
            acceleration: SVector::zeros(),
            wrench: SVector::zeros(),
            tension: TensionLevel::FULL,
        }
    }
}

/// The step tolerance of the cycle's forward kinematics in f32, m (the reason is at
/// [`CycleConfig::new`]); a host that configures an f32 cycle (cdpr-link's upload) uses it too.
pub const SINGLE_FK_STEP_TOLERANCE: f32 = 1e-3;

/// The weight of each measured period in the estimate of when the next goal is due (an average over
/// about four cycles).
const PERIOD_AVERAGING: Real = 0.25;

/// Settings of the cycle beyond the controller's.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CycleConfig {
    /// The controller.
    pub control: ControlConfig,
    /// Supervision thresholds.
    pub supervision: SupervisorConfig,
    /// The platform as the robot file gives it (mass, inertia, centre of mass, gravity): the planned
    /// wrench adds its weight and d'Alembert's inertial wrench `-M a` ([`Platform::wrench`]).
    pub platform: Platform,
    /// The servos' lag, s: goals are computed for the set pose this much ahead, plus one period (the
    /// goal speed makes each servo reach a goal one period after it is sent).
    pub servo_lag: Real,
    /// Time constant of the low-pass filter on estimated tensions, s (0 = none).
    pub tension_filter: Real,
    /// Period assumed for the first cycle, s (later cycles measure theirs).
    pub period: Real,
    /// Forward-kinematics settings of the pose estimate.
    pub fk: FkSettings,
}

impl CycleConfig {
    /// Defaults for a controller kind at a nominal period: the seed platform (0.1 kg, a 100 mm plate),
    /// a 10 ms servo lag and tension filter.
    pub fn new(kind: ControlKind, period: Real) -> Self {
        CycleConfig {
            control: ControlConfig::new(kind),
            supervision: SupervisorConfig::default(),
            platform: Platform::seed(),
            servo_lag: 0.01,
            tension_filter: 0.05,
            period,
            // In f32 the iteration ends on a step under 1 mm, which is taken (crate::fk): a Gauss-Newton
            // step of s leaves an error of order s^2 / L, plus (rho / L) s for a length residual rho of a
            // few mm: about 6 um at s = 1 mm (L ~ 0.5 m), under one encoder step (15 um of cable). A
            // tighter tolerance costs another inverse kinematics in most cycles, 1.3 ms each on the
            // ATmega2560 (the tension estimate's noise moves the stretch-corrected pose by ~0.1 mm).
            fk: FkSettings {
                max_iterations: 20,
                step_tolerance: crate::tol(1e-9, SINGLE_FK_STEP_TOLERANCE),
                ..FkSettings::default()
            },
        }
    }

    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.control.validate()?;
        self.supervision.validate()?;
        if let Err((name, value)) = self.platform.check() {
            return Err(ConfigError::Field { name, value });
        }
        let checks: [(&'static str, Real, bool); 3] = [
            ("servo_lag", self.servo_lag, self.servo_lag >= 0.0),
            ("tension_filter", self.tension_filter, self.tension_filter >= 0.0),
            ("period", self.period, self.period > 0.0),
        ];
        for (name, value, ok) in checks {
            if !value.is_finite() || !ok {
                return Err(ConfigError::Field { name, value });
            }
        }
        Ok(())
    }
}

/// Per-cycle flags (bit i = cable i).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Flags {
    /// Estimated tension below the slack threshold.
    pub slack: u32,
    /// Estimated tension above f_max.
    pub over_tension: u32,
    /// A servo reports an alarm bit.
    pub alarm: u32,
    /// A servo reports holding another goal than the one sent.
    pub goal_mismatch: u32,
    /// The force-loop correction hit its bound.
    pub saturated: u32,
    /// The position-loop correction hit its bound.
    pub pose_saturated: bool,
    /// The tension distribution at the set pose was infeasible.
    pub infeasible: bool,
    /// The pose estimate is further from the set pose than the tracking limit.
    pub tracking: bool,
    /// Forward kinematics did not converge this cycle (the last estimate was kept).
    pub estimate_lost: bool,
}

/// The cycle's output.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<const N: usize, const M: usize> {
    /// Winch goals to send, steps; `None` when the controller could not compute them (the servos keep
    /// the last goals, and `stop` says why).
    pub goals: Option<[i32; M]>,
    /// Goal speeds to send with them, steps/s (register 46): each servo reaches its new goal in one
    /// period instead of jumping to it, so its own loop sees a ramp, not a staircase (0 = no move).
    pub speeds: [i32; M],
    /// Commanded rest lengths, m (the last valid ones when `goals` is `None`).
    pub lengths: SVector<Real, M>,
    /// Planned tensions, N.
    pub tensions_set: SVector<Real, M>,
    /// Estimated (filtered) tensions, N.
    pub tensions_est: SVector<Real, M>,
    /// Pose estimate from the encoders.
    pub pose_est: SVector<Real, N>,
    /// The pose the goals were computed for (led set pose plus the position-loop correction).
    pub pose_command: SVector<Real, N>,
    /// Distance of the pose estimate from the set pose (m; rotations over the characteristic length).
    pub tracking_error: Real,
    /// Time step the cycle measured, s.
    pub dt: Real,
    /// Flags of this cycle.
    pub flags: Flags,
    /// A reason to stop, if supervision or the controller found one this cycle.
    pub stop: Option<StopReason>,
}

/// The control cycle's state: controller, tension estimator, pose estimate, supervisor.
#[derive(Debug, Clone)]
pub struct Cycle<const N: usize, const M: usize> {
    config: CycleConfig,
    controller: Controller<M>,
    sensor: TensionSensor<M>,
    supervisor: Supervisor<M>,
    filtered: Option<SVector<Real, M>>,
    pose_est: SVector<Real, N>,
    /// Rate of the pose estimate over the last cycle (zero after a lost or first estimate).
    pose_rate: SVector<Real, N>,
    last_t: Option<Real>,
    /// The period the next goal is expected after, s: the measured periods, averaged (see `step`).
    period_est: Real,
    sent: Option<[i32; M]>,
    last: Option<Command<N, M>>,
}

impl<const N: usize, const M: usize> Cycle<N, M> {
    /// A cycle for `robot` with the tension `sensor` (its calibration), starting from the pose
    /// estimate `start` (e.g. forward kinematics of the first readings).
    pub fn new<P: MotionPattern<N>>(
        robot: &Robot<P, N, M>,
        config: CycleConfig,
        sensor: TensionSensor<M>,
        start: SVector<Real, N>,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        let controller = Controller::new(robot, config.control)?;
        Ok(Cycle {
            config,
            controller,
            sensor,
            supervisor: Supervisor::new(config.supervision),
            filtered: None,
            pose_est: start,
            pose_rate: SVector::zeros(),
            last_t: None,
            period_est: config.period,
            sent: None,
            last: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &CycleConfig {
        &self.config
    }

    /// The controller (its accumulated corrections).
    pub fn controller(&self) -> &Controller<M> {
        &self.controller
    }

    /// Holds the controller's corrections as they are, or releases them ([`Controller::freeze`]).
    pub fn freeze(&mut self, frozen: bool) {
        self.controller.freeze(frozen);
    }

    /// The present pose estimate.
    pub fn pose_estimate(&self) -> &SVector<Real, N> {
        &self.pose_est
    }

    /// The time of the last step, if any (s).
    pub fn last_time(&self) -> Option<Real> {
        self.last_t
    }

    /// One control cycle at time `t` (s, any origin, never decreasing).
    pub fn step<P: MotionPattern<N>>(
        &mut self,
        robot: &Robot<P, N, M>,
        t: Real,
        set: &SetPoint<N>,
        readings: &[Reading; M],
    ) -> Output<N, M> {
        let dt = match self.last_t {
            Some(last) if t.is_finite() && t >= last => t - last,
            _ => self.config.period,
        };
        if t.is_finite() {
            self.last_t = Some(t);
        }
        // When the next goal will be due: the shell's periods averaged over a few cycles, never under
        // the nominal one. A loop that overruns its tick runs back to back at its own period, and its
        // goals must span that; one late tick must not stretch the next goals as if all were late.
        if dt.is_finite() && dt > 0.0 {
            self.period_est += (dt - self.period_est) * PERIOD_AVERAGING;
        }
        let next = self.period_est.max(self.config.period);

        // 1. Tensions from the servos' own loads.
        let loads = readings.map(|r| r.load);
        let speeds = readings.map(|r| r.speed);
        let raw = self.sensor.tensions(&loads, &speeds);
        let tau = self.config.tension_filter;
        let f_est = match self.filtered {
            Some(prev) if raw.iter().all(|x| x.is_finite()) => {
                let alpha = if tau > 0.0 { dt / (tau + dt) } else { 1.0 };
                prev + (raw - prev) * alpha
            }
            _ => raw,
        };
        let sensed = f_est.iter().all(|x| x.is_finite());
        if sensed {
            self.filtered = Some(f_est);
        }

        // 2. Pose from the encoders, stretch-corrected with the estimated tensions.
        let steps = readings.map(|r| r.position);
        let stretch_by = if sensed { f_est } else { SVector::zeros() };
        let mut estimate_lost = true;
        // Warm-started where the last two estimates head: on a smooth path the first step is then under
        // the tolerance, and forward kinematics costs one evaluation instead of two.
        let guess = self.pose_est + self.pose_rate * dt;
        match pose_from_encoders(robot, &steps, &stretch_by, &guess, &self.config.fk) {
            Ok(r) if r.converged => {
                self.pose_rate = if dt > 0.0 { (r.pose - self.pose_est) * (1.0 / dt) } else { SVector::zeros() };
                self.pose_est = r.pose;
                estimate_lost = false;
            }
            _ => self.pose_rate = SVector::zeros(),
        }
        let tracking_error = if set.pose.iter().all(|x| x.is_finite()) {
            pose_distance(robot, &self.pose_est, &set.pose)
        } else {
            Real::INFINITY
        };

        // 3. Supervision of every cable and servo, every cycle.
        let mut flags = Flags { estimate_lost, ..Flags::default() };
        let mut stop = self.supervisor.check(
            robot,
            dt,
            &f_est,
            readings,
            self.sent.as_ref(),
            self.last.as_ref().map(|c| &c.tensions_set),
            tracking_error,
            estimate_lost,
            &mut flags,
        );

        // 4. The controller at the led set pose.
        let lead = self.config.servo_lag + next;
        let pose_set = set.pose + set.velocity * lead + set.acceleration * (0.5 * lead * lead);
        // The platform's weight and inertial wrench, at the pose the goals are for.
        let inertial = self.config.platform.wrench::<P, N>(&pose_set, &set.acceleration);
        let hybrid = self.config.control.kind == ControlKind::Hybrid;
        let input = ControlInput {
            pose_set,
            wrench_set: set.wrench + inertial,
            tensions: (hybrid && sensed).then_some(f_est),
            dt,
            level: set.tension,
        };
        let mut speeds = [0i32; M];
        let goals = match self.controller.step(robot, &input) {
            Ok(cmd) => {
                flags.saturated = cmd.flags.saturated;
                flags.pose_saturated = cmd.flags.pose_saturated;
                flags.infeasible = cmd.flags.infeasible;
                // From the goal the servo holds now to the new one by the time the next is due, rounded
                // up; a later one only makes the servo wait there.
                let per_period = 1.0 / next;
                for (i, v) in speeds.iter_mut().enumerate() {
                    let d = (cmd.steps[i] as i64 - readings[i].goal as i64).unsigned_abs() as Real;
                    *v = if d == 0.0 { 0 } else { crate::math::ceil(d * per_period).clamp(1.0, 32767.0) as i32 };
                }
                self.sent = Some(cmd.steps);
                self.last = Some(cmd);
                Some(cmd.steps)
            }
            Err(e) => {
                stop = stop.or(Some(StopReason::Controller(e)));
                None
            }
        };
        let (lengths, tensions_set, pose_command) = match &self.last {
            Some(c) => (c.lengths, c.tensions_set, c.pose_command),
            None => (SVector::repeat(Real::NAN), SVector::repeat(Real::NAN), pose_set),
        };
        if hybrid && !sensed {
            stop = stop.or(Some(StopReason::NoTensionEstimate));
        }
        // A time that is not a number cannot schedule the next goal: the shell's clock is broken.
        if !t.is_finite() {
            stop = stop.or(Some(StopReason::Controller(crate::CoreError::NotFinite { what: "cycle time" })));
        }
        Output {
            goals,
            speeds,
            lengths,
            tensions_set,
            tensions_est: f_est,
            pose_est: self.pose_est,
            pose_command,
            tracking_error,
            dt,
            flags,
            stop,
        }
    }
}

/// Distance between two poses: the larger of the translation's norm (m) and the rotation's norm
/// times the robot's characteristic length.
pub fn pose_distance<P: MotionPattern<N>, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    a: &SVector<Real, N>,
    b: &SVector<Real, N>,
) -> Real {
    let (mut t, mut r) = ((0.0 as Real), (0.0 as Real));
    for i in 0..N {
        let d = a[i] - b[i];
        if P::AXES[i] < 3 {
            t += d * d;
        } else {
            r += d * d;
        }
    }
    let rotation = if P::IDENTITY_RATE_MAP {
        crate::math::sqrt(r)
    } else {
        // Euler angles: the angle of the rotation between the two orientations, not the angles'
        // differences (at the ZYZ singularity beta = 0 only alpha + gamma is defined, and an
        // estimate may hold alpha = -gamma = 0.3 for the identity).
        let (_, ra) = P::placement(a);
        let (_, rb) = P::placement(b);
        let c = (((ra.transpose() * rb).trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
        crate::math::acos(c)
    };
    crate::math::sqrt(t).max(rotation * robot.characteristic_length())
}
