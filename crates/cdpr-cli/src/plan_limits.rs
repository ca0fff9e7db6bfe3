//! The motion and pre-flight limits that `run` and `check` share, so both judge a trajectory alike.

use clap::Args;

use crate::exit;
use crate::preflight::{self, DEFAULT_MAX_MOTOR_SPEED};
use crate::traj::Timing;

/// Path timing and pre-flight options (flattened into `run` and `check`).
#[derive(Args, Debug, Clone)]
pub struct PlanLimits {
    /// Path acceleration limit, m/s^2.
    #[arg(long, default_value_t = 0.5)]
    pub accel: f64,
    /// Path jerk limit, m/s^3 (S-curve timing).
    #[arg(long, default_value_t = 5.0)]
    pub jerk: f64,
    /// Speed of the ramp from the current pose to the start, m/s.
    #[arg(long, default_value_t = 0.05)]
    pub ramp_speed: f64,
    /// Platform mass for the planned inertial wrench, kg (the robot file's platform; the simulated
    /// plant's true mass differs).
    #[arg(long, default_value_t = cdpr_core::seed::PLATFORM_MASS)]
    pub mass: f64,
    /// Disturbance force every sample must balance (pre-flight check), N; with --mock also the largest
    /// random force the simulated plant draws (every millisecond, in a random direction).
    #[arg(long, default_value_t = 2.0)]
    pub disturbance: f64,
    /// Motor speed limit, steps/s.
    #[arg(long, default_value_t = DEFAULT_MAX_MOTOR_SPEED)]
    pub max_motor_speed: f64,
}

impl PlanLimits {
    /// Path limits at `speed` (m/s).
    pub fn timing(&self, speed: f64) -> Timing {
        Timing { speed, accel: self.accel, jerk: self.jerk, max_motor_speed: self.max_motor_speed }
    }

    /// The limits of the ramp to the start.
    pub fn ramp(&self) -> Timing {
        self.timing(self.ramp_speed)
    }

    /// What the pre-flight check holds every sample to, for commands of the controller `control`.
    pub fn preflight(
        &self,
        robot: &cdpr_core::SeedRobot,
        control: &cdpr_core::control::ControlConfig,
    ) -> preflight::Limits {
        preflight::Limits {
            disturbance: self.disturbance,
            mass: self.mass,
            max_motor_speed: self.max_motor_speed,
            command_band: preflight::command_band(robot, control),
        }
    }

    /// Refuses non-positive limits, naming the flags.
    pub fn validate(&self) -> anyhow::Result<()> {
        if !(self.accel > 0.0 && self.jerk > 0.0 && self.ramp_speed > 0.0 && self.max_motor_speed > 0.0) {
            return Err(exit::coded(
                exit::USAGE,
                "--accel, --jerk, --ramp-speed and --max-motor-speed must be positive",
            ));
        }
        Ok(())
    }
}
