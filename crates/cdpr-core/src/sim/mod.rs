//! The physical simulator (std): a planar platform on a table, elastic cables, winches and SM30-like
//! servos, with errors the controller does not know about and a random disturbance.
//!
//! - Platform: mass and inertia on a table with regularised Coulomb plus viscous friction.
//! - Cables: unilateral elastic springs `f = EA (L - L0) / L0` with damping while taut, slack (zero
//!   force) when the rest length L0 exceeds the geometric length, in series with the servo's compliance.
//! - Winch: steps to rest length through the true drum (its radius off the model's by `drum_error`).
//! - Servo: a position loop tracking its goal with a time constant and a speed limit, a finite
//!   stiffness (torque per step of following error), 3 N m torque saturation (it slips beyond) and
//!   4096-step quantisation; load readings as the servo reports them: PWM duty in 0.1 %, through the
//!   motor model of [`crate::sensing`] with per-servo gain and offset errors, back-EMF, friction,
//!   quantisation and noise.
//! - Geometry errors: each true anchor is `anchor_error` away from the model's in a random direction.
//! - Disturbance: each disturbance period a random in-plane force of magnitude below `disturbance`,
//!   in a random direction (the paper's "random force below 2 N every control cycle").
//! - Fixed-step semi-implicit Euler; everything random comes from one seed.
//!
//! [`Plant`] implements cdpr-servo's `ServoPhysics`, so the same plant stands behind the virtual bus.

mod plant;
mod rng;
mod run;
pub mod scenario;
#[cfg(test)]
mod tests;

pub use plant::{ModelErrors, Plant, PlantConfig, ServoModel, ServoReading};
pub use rng::Rng;
pub use run::{Record, SetPoint, SimOptions, Summary, run};
