//! Trajectories: paths, timing profiles along arc length and sampling at the control period (`no_std`).
//!
//! The pieces (cdpr-math.md section 9):
//! - [`Path`]: a pose as a function of arc length s (m): the seed's [`Circle`] (eq. 7), a [`Line`],
//!   a [`Polyline`] over caller-owned waypoints, and with `std` an `OwnedPolyline` read from SVG path
//!   data (module `svg`) or CSV (module `csv`).
//! - [`Profile`]: rest-to-rest timing of s(t), [`Trapezoid`] or jerk-limited [`SCurve`], under
//!   [`MotionLimits`].
//! - [`motor_speed_cap`]: the path speed at which the fastest cable reaches its speed limit;
//!   [`Trajectory::with_motor_limits`] plans below it; [`motor_accel_cap`] and
//!   [`Trajectory::with_cable_limits`] add the cables' acceleration limits.
//! - [`Trajectory`]: path plus profile, sampled at any time ([`Sample`]: pose, velocity, acceleration)
//!   or at the control period ([`Sampler`]).
//! - [`ScaledTrajectory`]: the faster alternative to the uniform slowdown, timed under the motors'
//!   speed-limit curve by forward and backward acceleration passes (speed and acceleration limited,
//!   not jerk-limited), slowing for curvature and for polyline corners. Both implement [`Timed`].
//! - [`cable_peaks`]: each cable's length range, peak speed and peak acceleration over a timed
//!   trajectory at the control period, for preflight checks.
//! - [`JointMove`]: the seed's per-motor point-to-point move, synchronised; [`pose_move`] is the
//!   safer pose-space move.
//!
//! The seed circle at path speed V with an S-curve, sampled every T seconds:
//! ```
//! use cdpr_core::nalgebra::SVector;
//! use cdpr_core::seed;
//! use cdpr_core::trajectory::{Circle, MotionLimits, ProfileKind, Trajectory};
//!
//! let robot = seed::robot();
//! let limits = MotionLimits { speed: 0.1, acceleration: 0.5, jerk: 5.0 }; // m/s, m/s^2, m/s^3
//! let cable_speed_max = SVector::<f64, 4>::repeat(0.08); // m/s per cable
//! let traj = Trajectory::with_motor_limits(&robot, Circle::seed(), ProfileKind::SCurve, &limits,
//!     &cable_speed_max)?;
//! for sample in traj.sampler(0.01)? {
//!     let _kin = cdpr_core::kinematics::inverse(&robot, &sample.pose);
//! }
//! # Ok::<(), cdpr_core::trajectory::TrajectoryError>(())
//! ```
mod accel_cap;
mod check;
mod error;
mod joint;
mod path;
mod polyline;
mod profile;
mod scaled;
mod speed_cap;
mod timed;

#[cfg(feature = "std")]
pub mod csv;
#[cfg(feature = "std")]
pub mod plan;
#[cfg(feature = "std")]
pub mod svg;

#[cfg(test)]
mod tests;

pub use accel_cap::{AccelCap, motor_accel_cap};
pub use check::{CablePeaks, cable_peaks};
#[cfg(feature = "std")]
pub use error::ParseError;
pub use error::TrajectoryError;
pub use joint::JointMove;
pub use path::{Circle, Line, Path, PatternCircle, position_dims};
#[cfg(feature = "std")]
pub use polyline::OwnedPolyline;
pub use polyline::{Polyline, cumulative_lengths, cumulative_lengths_with_rotation};
pub use profile::{MotionLimits, Profile, ProfileKind, ProfileState, SCurve, Trapezoid};
pub use scaled::ScaledTrajectory;
pub use speed_cap::{CAP_STEP, MAX_SAMPLES, MIN_SAMPLES, SpeedCap, cable_speed_from_servo, motor_speed_cap};
pub use timed::{Sample, SampleTimes, Sampler, Timed, Trajectory, pose_move};
