//! cdpr-core: the math of cable-driven parallel robots, from a microcontroller to a notebook.
//!
//! An immutable [`Robot`] (geometry, limits, winches) plus plain functions over it:
//! [`kinematics`] (inverse kinematics and the structure matrix), [`tension`] (tension distribution),
//! [`workspace`] (wrench closure and wrench feasibility), [`fk`] (forward kinematics),
//! [`stiffness`] (Cartesian stiffness and compliance) and [`winch`] (cable length to servo steps).
//!
//! Units are SI everywhere: m, N, N m, rad, s. Poses are coordinate vectors whose meaning the
//! [`MotionPattern`] gives; the structure matrix `A = C^T` has one column `[t_i ; (R b_i) x t_i]` per
//! cable (restricted to the pattern's axes), and the statics read `A f + w = 0`.
//!
//! Features: `std` (default) adds robot description files (TOML), the Clarabel QP oracle and
//! workspace grids. Without it the crate is `no_std` and allocates nothing, for embedded targets.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]
// `!(x <= limit)` is how the core says "fails unless a number and within the limit": NaN must fail
// every check, which `x > limit` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Tests index cables by number, as the paper's equations do.
#![cfg_attr(test, allow(clippy::needless_range_loop))]

#[cfg(all(feature = "f32", feature = "std"))]
compile_error!(
    "cdpr-core-f32 is the embedded build: its description files, calibration and QP oracle stay in cdpr-core (f64)"
);

pub mod control;
pub mod cycle;
pub mod error;
pub mod fk;
pub mod kinematics;
pub mod limits;
mod math;
pub mod pattern;
pub mod platform;
pub mod pulley;
pub mod robot;
pub mod seed;
pub mod sensing;
pub mod session;
pub mod stiffness;
pub mod stretch;
pub mod tension;
pub mod trajectory;
pub mod winch;
pub mod workspace;

#[cfg(feature = "std")]
pub mod any_robot;
#[cfg(feature = "std")]
pub mod calibration;
#[cfg(feature = "std")]
pub mod description;
#[cfg(feature = "std")]
pub mod preflight;

pub use error::{CoreError, ModelError};

/// The scalar of every computation: `f64` in `cdpr-core`, `f32` in `cdpr-core-f32` (the same source
/// built with the `f32` feature, for microcontrollers whose FPU, if any, is single precision).
#[cfg(not(feature = "f32"))]
pub type Real = f64;
/// The scalar of every computation: `f64` in `cdpr-core`, `f32` in `cdpr-core-f32` (the same source
/// built with the `f32` feature, for microcontrollers whose FPU, if any, is single precision).
#[cfg(feature = "f32")]
pub type Real = f32;

/// Mathematical constants in [`Real`].
pub mod consts {
    #[cfg(feature = "f32")]
    pub use core::f32::consts::*;
    #[cfg(not(feature = "f32"))]
    pub use core::f64::consts::*;
}

/// A tolerance by precision: `f64` iterations converge to `double`, `f32` ones only to `single`
/// (an f32 carries about 7 digits, so a step of 1e-10 m on a 1 m cable is below its resolution).
pub(crate) const fn tol(double: f64, single: f32) -> Real {
    #[cfg(not(feature = "f32"))]
    {
        let _ = single;
        double
    }
    #[cfg(feature = "f32")]
    {
        let _ = double;
        single
    }
}
pub use kinematics::Kinematics;
pub use pattern::{MotionPattern, PlanarPoint, PlanarPose, SpatialPoint, SpatialPose};
pub use robot::{Cable, Layout, Robot};
pub use tension::{Limits, TensionResult, TensionStatus};
pub use winch::Winch;

/// Re-exported so that users name the same matrix types as the core.
pub use nalgebra;

/// A robot moving in the plane with position and orientation (x, y, phi), as in the seed paper.
pub type PlanarRobot<const M: usize> = Robot<PlanarPose, 3, M>;
/// The seed paper's robot type: planar pose, four cables.
pub type SeedRobot = PlanarRobot<4>;
