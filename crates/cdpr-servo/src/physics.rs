//! The plant behind the virtual servos: a bus-level trait one object implements for all IDs (the
//! cable-robot simulator plugs in here). `no_std`, so a plant crate can implement it without `std`;
//! the default model is `first_order` (feature `std`).

use crate::id::ServoId;
use crate::status::StatusFlags;

/// What one servo's registers command, in plant terms. Positions are absolute plant steps (the
/// virtual servo has already removed its turn count and offset, see `VirtualServo`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ServoCommand {
    /// Servo.
    pub id: ServoId,
    /// Torque enable (register 40 ≠ 0).
    pub torque_enabled: bool,
    /// Goal position, absolute plant steps (4096 per revolution).
    pub goal_position: i32,
    /// Goal speed magnitude (register 46, steps/s by the SDK convention); 0 = maximum.
    pub goal_speed: i32,
    /// Acceleration (register 41, 100 steps/s²); 0 = maximum.
    pub acceleration: u8,
    /// Torque limit (register 48, 0.1 % duty).
    pub torque_limit: u16,
}

/// What the plant reports for one servo, in register units.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ServoState {
    /// Absolute plant position, steps (not wrapped; the virtual servo maps it to the register).
    pub position: i32,
    /// Speed, steps/s (signed).
    pub speed: i32,
    /// Load, 0.1 % of PWM duty (signed, ±1000).
    pub load: i32,
    /// Phase current, 6.5 mA counts (signed).
    pub current: i32,
    /// Supply voltage, 0.1 V.
    pub voltage: u8,
    /// Temperature, °C.
    pub temperature: u8,
    /// Fault bits (status register 65 and the reply's status byte).
    pub faults: StatusFlags,
}

/// A plant serving every servo on a virtual bus.
///
/// The virtual bus calls [`ServoPhysics::advance`] with the current time and all commands before it
/// executes each instruction, then reads [`ServoPhysics::state`] for the replies. Time `now_s` is in
/// seconds on the caller's monotonic clock and never decreases.
pub trait ServoPhysics: Send {
    /// Advances the plant to `now_s` with the commands that were in force since the last call.
    fn advance(&mut self, now_s: f64, commands: &[ServoCommand]);
    /// The state of servo `id`, or `None` if the plant does not model it (its registers then stay put).
    fn state(&self, id: ServoId) -> Option<ServoState>;
}

/// A plant shared with its owner: the virtual bus (or the pty thread) drives it while the owner keeps
/// a handle, e.g. the simulator reading cable tensions. A poisoned lock still yields the plant.
#[cfg(feature = "std")]
impl<P: ServoPhysics> ServoPhysics for std::sync::Arc<std::sync::Mutex<P>> {
    fn advance(&mut self, now_s: f64, commands: &[ServoCommand]) {
        self.lock().unwrap_or_else(|p| p.into_inner()).advance(now_s, commands);
    }
    fn state(&self, id: ServoId) -> Option<ServoState> {
        self.lock().unwrap_or_else(|p| p.into_inner()).state(id)
    }
}
