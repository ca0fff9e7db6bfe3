//! cdpr-sim: the physical simulator of a cable robot of any motion pattern on SM30-like bus servos,
//! with errors the controller does not know about and a random disturbance.
//!
//! - Platform: its own mass, inertia and centre of mass (not the robot file's): a point mass, a body
//!   turning in the plane, or a 6-DOF body (Newton-Euler about its centre of mass, the rotation as a
//!   quaternion); gravity, or a table with regularised Coulomb plus viscous friction.
//! - Cables: unilateral elastic springs `f = EA (L - L0) / L0` with damping while taut, slack (zero
//!   force) when the rest length L0 exceeds the geometric length.
//! - Winch: steps to rest length through the true drum (its radius off the model's).
//! - Servo ([`ServoModel`]): a DC motor behind a gearbox, driven by PWM from its own proportional
//!   position loop, with back-EMF, duty saturation, gear friction proportional to the torque, a
//!   stiction band, 4096-step quantisation; the load register reports the loop's duty (plus noise), so
//!   the reading is hysteretic as on real servos. The tension estimator of the controller never sees
//!   these parameters: it keeps its own calibratable model (`cdpr_core::sensing`).
//! - Geometry errors: each true anchor is `anchor_error` away from the model's in a random direction.
//! - Disturbance: each disturbance period a random force (in the plane for planar robots) of
//!   magnitude below `disturbance`.
//! - Fixed-step semi-implicit Euler; everything random comes from one seed.
//!
//! [`Plant`] implements cdpr-servo's `ServoPhysics`, so the same plant stands behind the virtual bus;
//! [`PlantShell`] is the in-process shell of `cdpr_core::session`, driven by the same loop that drives
//! servos on a bus ([`run`]).

// `!(x >= 0.0)` rejects NaN too; cables are indexed by number, as in the paper's equations.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

#[cfg(test)]
mod patterns;
mod plant;
mod rng;
mod run;
pub mod scenario;
#[cfg(test)]
mod tests;
pub mod virtual_robot;

pub use plant::{ModelErrors, Plant, PlantConfig, ServoModel, ServoReading, zyz_angles};
pub use rng::Rng;
pub use run::{PlantShell, Record, Summary, run, run_plan, run_plan_observed, stop_reason};
