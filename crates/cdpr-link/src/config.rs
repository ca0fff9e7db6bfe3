//! The cycle's configuration as it travels to the firmware, in three messages that each fit a frame.
//!
//! [`ControlConfig`], [`SupervisorConfig`], [`FkSettings`] and [`RunnerConfig`] mirror the core's types of
//! the same names field for field (`f32`, SI units). [`CycleSettings`] is `cdpr_core::cycle::CycleConfig`
//! without its `control` field, which travels alone; [`RunSettings`] holds the runner's configuration
//! and what only the firmware needs (servo IDs, watchdog, telemetry rate).

use serde::{Deserialize, Serialize};

/// Which controller (`cdpr_core::control::ControlKind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ControlKind {
    /// Inverse kinematics only.
    Position,
    /// Closed-form tensions and stretch compensation, open loop.
    Tension,
    /// Tension optimisation plus force and position feedback from measured tensions.
    Hybrid,
}

/// Controller gains and limits (`cdpr_core::control::ControlConfig`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControlConfig {
    /// Which controller.
    pub kind: ControlKind,
    /// Planned tensions are kept this far inside [f_min, f_max], N.
    pub tension_margin: f32,
    /// Force-loop integral gain g_f, 1/s.
    pub force_gain: f32,
    /// Position-loop gain g_x (dimensionless).
    pub pose_gain: f32,
    /// Project the force error on the null space of the structure matrix.
    pub project_null_space: bool,
    /// Bound on the accumulated force-loop length correction per cable, m.
    pub max_length_correction: f32,
    /// Bound on the rate of the force-loop correction per cable, m/s.
    pub max_length_rate: f32,
    /// Bound on the position-loop correction, m.
    pub max_pose_correction: f32,
    /// Time constant of the position-loop correction, s.
    pub pose_time_constant: f32,
    /// Bound on the rate of the position-loop correction, m/s.
    pub max_pose_rate: f32,
}

/// Supervision thresholds (`cdpr_core::cycle::SupervisorConfig`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SupervisorConfig {
    /// An estimated tension below this is slack, N.
    pub slack_tension: f32,
    /// Slack, over-tension or a lost estimate lasting this long stops the robot, s.
    pub grace: f32,
    /// An estimated tension above `f_max` times this for the grace time stops the robot.
    pub over_tension_factor: f32,
    /// A pose estimate further than this from the set pose stops the robot, m.
    pub tracking_limit: f32,
    /// A servo reporting another goal this many cycles in a row stops the robot.
    pub goal_mismatch_cycles: u32,
    /// Reported goals within this many steps of the sent one count as held.
    pub goal_tolerance: i32,
}

/// Forward-kinematics settings of the pose estimate (`cdpr_core::fk::FkSettings`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FkSettings {
    /// Stop when an accepted step is shorter than this (m and rad, infinity norm).
    pub step_tolerance: f32,
    /// Stop when the residual norm is below this, m.
    pub residual_tolerance: f32,
    /// Iteration cap.
    pub max_iterations: u32,
    /// Initial damping.
    pub mu: f32,
    /// A stationary point whose length residual exceeds this (m) is reported as not converged.
    pub max_residual: f32,
}

/// The cycle's settings besides the controller's (`cdpr_core::cycle::CycleConfig` less `control`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CycleSettings {
    /// Supervision thresholds.
    pub supervision: SupervisorConfig,
    /// The platform's mass, kg.
    pub mass: f32,
    /// The platform's rotational inertia, kg m^2.
    pub inertia: f32,
    /// The servos' lag, s.
    pub servo_lag: f32,
    /// Time constant of the low-pass filter on estimated tensions, s (0 = none).
    pub tension_filter: f32,
    /// Control period, s (the firmware's tick; the first cycle assumes it).
    pub period: f32,
    /// Forward-kinematics settings of the pose estimate.
    pub fk: FkSettings,
}

/// Settings of the session around the cycle (`cdpr_core::session::SessionConfig`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunnerConfig {
    /// Deceleration of a controlled stop along the path, m/s^2.
    pub stop_decel: f32,
    /// Shortest stop, s.
    pub min_stop: f32,
    /// After an interrupt, hold (supervised) instead of ending the run.
    pub hold_after_interrupt: bool,
}

/// The runner's configuration and what only the firmware needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunSettings {
    /// The runner.
    pub runner: RunnerConfig,
    /// Bus ID of the servo of each cable (cable i is driven by `servo_ids[i]`; 1..=4 on the seed).
    pub servo_ids: [u8; 4],
    /// The firmware stops the robot (a controlled stop, then hold) when no valid frame arrived for
    /// this long, s.
    pub watchdog: f32,
    /// One [`crate::Telemetry`] every this many control cycles (at least 1).
    pub telemetry_every: u16,
}
