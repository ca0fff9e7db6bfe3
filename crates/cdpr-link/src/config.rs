//! What the firmware needs besides the core's configuration: the session's settings, the servo IDs,
//! the watchdog and the telemetry rate. The cycle's configuration itself travels as the core's
//! [`cdpr_core_f32::cycle::CycleConfig`].

use cdpr_core_f32::session::SessionConfig;
use serde::{Deserialize, Serialize};

/// The session's configuration and what only the firmware needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// The session around the cycle (stop deceleration, shortest stop, hold after an interrupt).
    pub session: SessionConfig,
    /// Bus ID of the servo of each cable (cable i is driven by `servo_ids[i]`; 1..=4 on the seed).
    pub servo_ids: [u8; 4],
    /// The firmware stops the robot (a controlled stop, then hold) when no valid frame arrived for
    /// this long, s.
    pub watchdog: f32,
    /// One [`crate::Telemetry`] every this many control cycles (at least 1).
    pub telemetry_every: u16,
}
