//! The motion and pre-flight limits that `run` and `check` share, so both judge a trajectory alike.

use cdpr_core::preflight::DEFAULT_MAX_MOTOR_SPEED;
use cdpr_core::trajectory::plan::Timing;
use clap::Args;

use crate::exit;

/// Control rates a run may ask for, Hz: up to 5 kHz, six times what the bus carries at 1 Mbit/s
/// (862 Hz for four servos): above that a loop only waits on the wire.
pub const MAX_RATE: f64 = 5000.0;

/// Refuses a control rate that is not in (0, [`MAX_RATE`]] Hz, naming the flag.
pub fn check_rate(rate: f64) -> anyhow::Result<()> {
    if !(rate > 0.0 && rate <= MAX_RATE) {
        return Err(exit::coded(
            exit::USAGE,
            format!("--rate {rate} Hz is out of range: give more than 0 and at most {MAX_RATE} Hz"),
        ));
    }
    Ok(())
}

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

    /// Refuses non-positive limits, naming the flags.
    pub fn validate(&self) -> anyhow::Result<()> {
        let finite = [self.accel, self.jerk, self.ramp_speed, self.max_motor_speed].iter().all(|v| v.is_finite());
        if !(finite && self.accel > 0.0 && self.jerk > 0.0 && self.ramp_speed > 0.0 && self.max_motor_speed > 0.0) {
            return Err(exit::coded(
                exit::USAGE,
                "--accel, --jerk, --ramp-speed and --max-motor-speed must be positive numbers",
            ));
        }
        super::shape::check_speed(self.ramp_speed).map_err(|_| {
            exit::coded(exit::USAGE, format!("--ramp-speed {} m/s is out of range (0.0001 to 2 m/s)", self.ramp_speed))
        })?;
        if !(self.disturbance >= 0.0 && self.disturbance.is_finite()) {
            return Err(exit::coded(exit::USAGE, "--disturbance must be finite and >= 0"));
        }
        if !(self.mass > 0.0 && self.mass.is_finite()) {
            return Err(exit::coded(exit::USAGE, format!("--mass {} kg must be a positive number", self.mass)));
        }
        Ok(())
    }
}
