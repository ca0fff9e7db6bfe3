//! Supervision of every cable and servo, every cycle: slack, over-tension, alarms, goals not held,
//! tracking error and a lost pose estimate, each against one threshold defined here.

use crate::Real;
use core::fmt;

use nalgebra::SVector;

use super::{Flags, Reading};
use crate::control::ConfigError;
use crate::error::CoreError;
use crate::pattern::MotionPattern;
use crate::robot::Robot;

/// The status bits that are alarms: voltage (bit 0), angle sensor (1), overheat (2), over-current (3)
/// and overload (5) (feetech-protocol.md section 2).
pub const ALARM_BITS: u8 = 0x01 | 0x02 | 0x04 | 0x08 | 0x20;

/// The names of the alarm bits set in `bits`, in bit order.
pub fn alarm_names(bits: u8) -> impl Iterator<Item = &'static str> {
    const NAMES: [(u8, &str); 5] =
        [(0x01, "voltage"), (0x02, "angle sensor"), (0x04, "overheat"), (0x08, "over-current"), (0x20, "overload")];
    NAMES.into_iter().filter(move |(b, _)| bits & b != 0).map(|(_, n)| n)
}

/// A cable planned below this many times the slack threshold is not judged slack (see
/// [`Supervisor::check`]): twice the threshold keeps the estimate's half-newton error at rest clear of it.
pub const SLACK_PLAN_FACTOR: Real = 2.0;

/// Thresholds of the supervisor, each defined once.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SupervisorConfig {
    /// An estimated tension below this is slack, N. 0.5 N: a 0.5 mm steel wire of 1.5 m keeps less than
    /// half of its axial stiffness below ~0.75 N because of sag (Ernst, cdpr-math.md section 6).
    pub slack_tension: Real,
    /// Slack, over-tension or a lost pose estimate lasting this long stops the robot, s. The servo's
    /// load reading carries the torque that accelerates its rotor (a few newtons at a path corner for
    /// tens of milliseconds), which a stop on one reading would mistake for a cable's tension.
    pub grace: Real,
    /// An estimated tension above `f_max` times this for the grace time stops the robot.
    pub over_tension_factor: Real,
    /// A pose estimate further than this from the set pose stops the robot, m.
    pub tracking_limit: Real,
    /// A servo reporting another goal than the one sent this many cycles in a row stops the robot.
    pub goal_mismatch_cycles: u32,
    /// Reported goals within this many steps of the sent one count as held (0: exact, as the
    /// register holds what was written).
    pub goal_tolerance: i32,
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig {
            slack_tension: 0.5,
            grace: 0.1,
            over_tension_factor: 1.2,
            tracking_limit: 0.015,
            goal_mismatch_cycles: 3,
            goal_tolerance: 0,
        }
    }
}

impl SupervisorConfig {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let checks: [(&'static str, Real, bool); 5] = [
            ("slack_tension", self.slack_tension, self.slack_tension >= 0.0),
            ("grace", self.grace, self.grace >= 0.0),
            ("over_tension_factor", self.over_tension_factor, self.over_tension_factor >= 1.0),
            ("tracking_limit", self.tracking_limit, self.tracking_limit > 0.0),
            ("goal_tolerance", self.goal_tolerance as Real, self.goal_tolerance >= 0),
        ];
        for (name, value, ok) in checks {
            if !value.is_finite() || !ok {
                return Err(ConfigError::Field { name, value });
            }
        }
        if self.goal_mismatch_cycles == 0 {
            return Err(ConfigError::Field { name: "goal_mismatch_cycles", value: 0.0 });
        }
        Ok(())
    }
}

/// Why the cycle asks to stop. Cable numbers count from 1 in messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StopReason {
    /// A cable stayed slack for the grace time.
    Slack {
        /// Cable index (0-based).
        cable: usize,
        /// Its estimated tension, N.
        tension: Real,
        /// How long it has been slack, s.
        seconds: Real,
    },
    /// A cable's estimated tension exceeded `f_max` times the factor.
    OverTension {
        /// Cable index (0-based).
        cable: usize,
        /// Its estimated tension, N.
        tension: Real,
        /// The limit, N.
        limit: Real,
    },
    /// A servo reports an alarm.
    Alarm {
        /// Cable index (0-based).
        cable: usize,
        /// The alarm bits.
        bits: u8,
    },
    /// A servo does not hold the goal sent to it (a lost SYNC_WRITE, or a servo not in multi-turn mode
    /// clamping its goal).
    GoalNotHeld {
        /// Cable index (0-based).
        cable: usize,
        /// Goal sent, steps.
        sent: i32,
        /// Goal reported, steps.
        reported: i32,
    },
    /// The pose estimate is too far from the set pose.
    Tracking {
        /// The error, m.
        error: Real,
        /// The limit, m.
        limit: Real,
    },
    /// Forward kinematics has not converged for the grace time.
    EstimateLost {
        /// How long, s.
        seconds: Real,
    },
    /// The hybrid loop needs tensions and the readings give none (a calibration gives non-finite values).
    NoTensionEstimate,
    /// The controller refused its input (a pose outside the frame, steps out of range, a NaN set-point).
    Controller(CoreError),
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            StopReason::Slack { cable, tension, seconds } => {
                write!(f, "cable {} slack ({tension:.2} N) for {:.0} ms", cable + 1, seconds * 1e3)
            }
            StopReason::OverTension { cable, tension, limit } => {
                write!(f, "cable {} over-tension ({tension:.1} N > {limit:.1} N)", cable + 1)
            }
            StopReason::Alarm { cable, bits } => {
                write!(f, "servo of cable {} reports ", cable + 1)?;
                for (k, name) in alarm_names(bits).enumerate() {
                    write!(f, "{}{name}", if k > 0 { ", " } else { "" })?;
                }
                write!(f, " (status 0x{bits:02x})")
            }
            StopReason::GoalNotHeld { cable, sent, reported } => write!(
                f,
                "servo of cable {} holds goal {reported} steps, not the {sent} sent (a lost SYNC_WRITE, or not in \
                 multi-turn mode)",
                cable + 1
            ),
            StopReason::Tracking { error, limit } => {
                write!(f, "tracking error {:.1} mm above the limit of {:.1} mm", error * 1e3, limit * 1e3)
            }
            StopReason::EstimateLost { seconds } => {
                write!(f, "the encoder lengths fit no pose (forward kinematics) for {:.0} ms", seconds * 1e3)
            }
            StopReason::NoTensionEstimate => write!(f, "no tension estimate from the servo loads"),
            StopReason::Controller(e) => write!(f, "controller: {e}"),
        }
    }
}

/// The supervisor's memory: how long each condition has lasted.
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor<const M: usize> {
    config: SupervisorConfig,
    slack_for: [Real; M],
    over_for: [Real; M],
    mismatch_for: [u32; M],
    lost_for: Real,
}

fn bit(i: usize) -> u32 {
    1u32.checked_shl(i as u32).unwrap_or(0)
}

impl<const M: usize> Supervisor<M> {
    /// A supervisor with no history.
    pub fn new(config: SupervisorConfig) -> Self {
        Supervisor { config, slack_for: [0.0; M], over_for: [0.0; M], mismatch_for: [0; M], lost_for: 0.0 }
    }

    /// The thresholds.
    pub fn config(&self) -> &SupervisorConfig {
        &self.config
    }

    /// Checks one cycle; sets `flags` and returns the most urgent reason to stop, if any. `sent` is the
    /// goal sent in the transaction these readings came from (`None` before the first), `planned` the
    /// tensions planned for it.
    ///
    /// A cable is judged slack only where its plan asks for at least [`SLACK_PLAN_FACTOR`] times the
    /// slack threshold (or nothing is planned yet): a pretension ramp starts from cables barely taut, and
    /// an estimate of a fraction of a newton cannot tell a slack cable from one planned that low.
    #[allow(clippy::too_many_arguments)]
    pub fn check<P: MotionPattern<N>, const N: usize>(
        &mut self,
        robot: &Robot<P, N, M>,
        dt: Real,
        tensions: &SVector<Real, M>,
        readings: &[Reading; M],
        sent: Option<&[i32; M]>,
        planned: Option<&SVector<Real, M>>,
        tracking_error: Real,
        estimate_lost: bool,
        flags: &mut Flags,
    ) -> Option<StopReason> {
        let c = self.config;
        let mut stop: Option<StopReason> = None;
        // Alarms first: the servo itself says something is wrong.
        for (i, r) in readings.iter().enumerate() {
            if r.status & ALARM_BITS != 0 {
                flags.alarm |= bit(i);
                stop = stop.or(Some(StopReason::Alarm { cable: i, bits: r.status & ALARM_BITS }));
            }
        }
        for i in 0..M {
            let f = tensions[i];
            let limit = robot.cable(i).f_max * c.over_tension_factor;
            if f > robot.cable(i).f_max {
                flags.over_tension |= bit(i);
            }
            // NaN is neither slack nor tight: it cannot be trusted, so it counts as both.
            if f > limit || f.is_nan() {
                self.over_for[i] += dt;
                if self.over_for[i] >= c.grace {
                    stop = stop.or(Some(StopReason::OverTension { cable: i, tension: f, limit }));
                }
            } else {
                self.over_for[i] = 0.0;
            }
            let judged = planned.is_none_or(|p| !(p[i] < SLACK_PLAN_FACTOR * c.slack_tension));
            if judged && (f < c.slack_tension || f.is_nan()) {
                flags.slack |= bit(i);
                self.slack_for[i] += dt;
                if self.slack_for[i] >= c.grace {
                    stop = stop.or(Some(StopReason::Slack { cable: i, tension: f, seconds: self.slack_for[i] }));
                }
            } else {
                self.slack_for[i] = 0.0;
            }
        }
        if let Some(sent) = sent {
            for (i, r) in readings.iter().enumerate() {
                if (r.goal as i64 - sent[i] as i64).abs() > c.goal_tolerance as i64 {
                    flags.goal_mismatch |= bit(i);
                    self.mismatch_for[i] += 1;
                    if self.mismatch_for[i] >= c.goal_mismatch_cycles {
                        stop = stop.or(Some(StopReason::GoalNotHeld { cable: i, sent: sent[i], reported: r.goal }));
                    }
                } else {
                    self.mismatch_for[i] = 0;
                }
            }
        }
        if !(tracking_error <= c.tracking_limit) {
            flags.tracking = true;
            stop = stop.or(Some(StopReason::Tracking { error: tracking_error, limit: c.tracking_limit }));
        }
        if estimate_lost {
            self.lost_for += dt;
            if self.lost_for >= c.grace {
                stop = stop.or(Some(StopReason::EstimateLost { seconds: self.lost_for }));
            }
        } else {
            self.lost_for = 0.0;
        }
        stop
    }
}
