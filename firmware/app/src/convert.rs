//! The host link's plain messages to the core's types (robot, calibration, configuration) and the core's
//! reports back to the link's: field for field, the validation left to the core.

use cdpr_core_f32::control::{ConfigError, ControlConfig, ControlKind};
use cdpr_core_f32::cycle::{CycleConfig, Flags, StopReason, SupervisorConfig};
use cdpr_core_f32::error::{CoreError, ModelError};
use cdpr_core_f32::fk::FkSettings;
use cdpr_core_f32::nalgebra::{Matrix3, Vector3};
use cdpr_core_f32::pulley::Pulley;
use cdpr_core_f32::sensing::LoadCalibration;
use cdpr_core_f32::session::{Outcome, Phase, SessionConfig};
use cdpr_core_f32::{Cable, Winch};
use cdpr_link as link;
use cdpr_link::{Name, Problem};

/// A cable from its message.
pub fn cable(c: &link::Cable) -> Cable {
    let w = &c.winch;
    Cable {
        anchor: Vector3::from(c.anchor),
        attachment: Vector3::from(c.attachment),
        pulley: c.pulley.map(|p| Pulley { radius: p.radius, frame: Matrix3::from_column_slice(&p.frame) }),
        f_min: c.f_min,
        f_max: c.f_max,
        length_min: c.length_min,
        length_max: c.length_max,
        ea: c.ea,
        winch: Winch {
            drum_diameter: w.drum_diameter,
            cable_diameter: w.cable_diameter,
            pitch: w.pitch,
            steps_per_rev: w.steps_per_rev,
            gear_ratio: w.gear_ratio,
            direction: w.direction,
            zero_offset: w.zero_offset,
            reference_length: w.reference_length,
        },
    }
}

/// A servo's load calibration from its message.
pub fn calibration(c: &link::LoadCalibration) -> LoadCalibration {
    LoadCalibration {
        newton_per_count: c.newton_per_count,
        offset: c.offset,
        friction: c.friction,
        back_emf: c.back_emf,
        still_speed: c.still_speed,
        winding: c.winding,
    }
}

/// The controller's configuration.
pub fn control(c: &link::ControlConfig) -> ControlConfig {
    ControlConfig {
        kind: match c.kind {
            link::ControlKind::Position => ControlKind::Position,
            link::ControlKind::Tension => ControlKind::Tension,
            link::ControlKind::Hybrid => ControlKind::Hybrid,
        },
        tension_margin: c.tension_margin,
        force_gain: c.force_gain,
        pose_gain: c.pose_gain,
        project_null_space: c.project_null_space,
        max_length_correction: c.max_length_correction,
        max_length_rate: c.max_length_rate,
        max_pose_correction: c.max_pose_correction,
        pose_time_constant: c.pose_time_constant,
        max_pose_rate: c.max_pose_rate,
    }
}

/// The cycle's configuration from the controller's and the rest.
pub fn cycle(control: ControlConfig, c: &link::CycleSettings) -> CycleConfig {
    let s = &c.supervision;
    let f = &c.fk;
    CycleConfig {
        control,
        supervision: SupervisorConfig {
            slack_tension: s.slack_tension,
            grace: s.grace,
            over_tension_factor: s.over_tension_factor,
            tracking_limit: s.tracking_limit,
            goal_mismatch_cycles: s.goal_mismatch_cycles,
            goal_tolerance: s.goal_tolerance,
        },
        mass: c.mass,
        inertia: c.inertia,
        servo_lag: c.servo_lag,
        tension_filter: c.tension_filter,
        period: c.period,
        fk: FkSettings {
            step_tolerance: f.step_tolerance,
            residual_tolerance: f.residual_tolerance,
            max_iterations: f.max_iterations,
            mu: f.mu,
            max_residual: f.max_residual,
        },
    }
}

/// The runner's configuration.
pub fn runner(c: &link::RunnerConfig) -> SessionConfig {
    SessionConfig { stop_decel: c.stop_decel, min_stop: c.min_stop, hold_after_interrupt: c.hold_after_interrupt }
}

fn index(i: usize) -> u8 {
    i.min(u8::MAX as usize) as u8
}

/// A robot that does not validate, as the link's fault.
pub fn model_fault(e: &ModelError) -> link::Fault {
    let (cable, field, problem, value) = match *e {
        ModelError::NotFinite { cable, field } => (cable, field, Problem::NotFinite, f32::NAN),
        ModelError::NotPositive { cable, field, value, .. } => (cable, field, Problem::NotPositive, value),
        ModelError::BoundsOrder { cable, lower, lower_value, .. } => {
            (Some(cable), lower, Problem::BoundsOrder, lower_value)
        }
        ModelError::Direction { cable, value } => (Some(cable), "winch.direction", Problem::Direction, value as f32),
        ModelError::CollinearAnchors => (None, "anchor", Problem::CollinearAnchors, f32::NAN),
        ModelError::TooFewCables { cables, .. } => (None, "cables", Problem::OutOfRange, cables as f32),
        ModelError::StepRange { cable, needed, .. } => (Some(cable), "length_max", Problem::StepRange, needed),
        ModelError::PulleyAxis { cable } => (Some(cable), "pulley.axis", Problem::PulleyAxis, f32::NAN),
    };
    link::Fault::Invalid { cable: cable.map(index), field: Name::truncated(field), problem, value }
}

/// A configuration that does not validate, as the link's fault.
pub fn config_fault(e: &ConfigError) -> link::Fault {
    match *e {
        ConfigError::Field { name, value } => {
            link::Fault::Invalid { cable: None, field: Name::truncated(name), problem: Problem::OutOfRange, value }
        }
        ConfigError::Limits(CoreError::TensionMargin { cable, margin, .. }) => link::Fault::Invalid {
            cable: Some(index(cable)),
            field: Name::truncated("tension_margin"),
            problem: Problem::TensionMargin,
            value: margin,
        },
        ConfigError::Limits(_) => link::Fault::Invalid {
            cable: None,
            field: Name::truncated("tension_margin"),
            problem: Problem::TensionMargin,
            value: f32::NAN,
        },
    }
}

/// The core's error, as the link carries it.
pub fn core_error(e: &CoreError) -> link::CoreError {
    match *e {
        CoreError::NotFinite { what } => link::CoreError::NotFinite { what: Name::truncated(what) },
        CoreError::OutsideFrame { axis, value, min, max } => {
            link::CoreError::OutsideFrame { axis: index(axis), value, min, max }
        }
        CoreError::ZeroLength { cable } => link::CoreError::ZeroLength { cable: index(cable) },
        CoreError::InsidePulley { cable } => link::CoreError::InsidePulley { cable: index(cable) },
        CoreError::Singular { what } => link::CoreError::Singular { what: Name::truncated(what) },
        CoreError::Redundancy { needed, actual } => {
            link::CoreError::Redundancy { needed: index(needed), actual: index(actual) }
        }
        CoreError::StepsOutOfRange { cable, steps } => link::CoreError::StepsOutOfRange { cable: index(cable), steps },
        CoreError::TensionMargin { cable, f_min, f_max, margin } => {
            link::CoreError::TensionMargin { cable: index(cable), f_min, f_max, margin }
        }
        CoreError::NegativeMargin { margin } => link::CoreError::NegativeMargin { margin },
    }
}

/// A stop reason, as the link carries it.
pub fn stop_reason(r: &StopReason) -> link::StopReason {
    match *r {
        StopReason::Slack { cable, tension, seconds } => {
            link::StopReason::Slack { cable: index(cable), tension, seconds }
        }
        StopReason::OverTension { cable, tension, limit } => {
            link::StopReason::OverTension { cable: index(cable), tension, limit }
        }
        StopReason::Alarm { cable, bits } => link::StopReason::Alarm { cable: index(cable), bits },
        StopReason::GoalNotHeld { cable, sent, reported } => {
            link::StopReason::GoalNotHeld { cable: index(cable), sent, reported }
        }
        StopReason::Tracking { error, limit } => link::StopReason::Tracking { error, limit },
        StopReason::EstimateLost { seconds } => link::StopReason::EstimateLost { seconds },
        StopReason::NoTensionEstimate => link::StopReason::NoTensionEstimate,
        StopReason::Controller(e) => link::StopReason::Controller(core_error(&e)),
    }
}

/// How a run ended.
pub fn outcome(o: &Outcome) -> link::Outcome {
    match o {
        Outcome::Completed => link::Outcome::Completed,
        Outcome::Interrupted(cdpr_core_f32::session::Interrupt::Release) => link::Outcome::Released,
        Outcome::Interrupted(_) => link::Outcome::Interrupted,
        Outcome::SafetyStop(r) => link::Outcome::SafetyStop(stop_reason(r)),
        Outcome::LinkLost => link::Outcome::LinkLost,
        Outcome::PlanUnderrun { needed } => link::Outcome::Underrun { needed: *needed as u32 },
        // The app ends a run on a lost bus itself, naming the servo.
        Outcome::BusLost { .. } => link::Outcome::BusLost { servo: 0 },
    }
}

/// The runner's phase.
pub fn phase(p: Phase) -> link::Phase {
    match p {
        Phase::Follow => link::Phase::Follow,
        Phase::Stop => link::Phase::Stop,
        Phase::Hold => link::Phase::Hold,
    }
}

/// A cycle's flags (cable masks fit a byte: four cables).
pub fn flags(f: &Flags) -> link::Flags {
    let b = |m: u32| (m & 0xFF) as u8;
    link::Flags {
        slack: b(f.slack),
        over_tension: b(f.over_tension),
        alarm: b(f.alarm),
        goal_mismatch: b(f.goal_mismatch),
        saturated: b(f.saturated),
        pose_saturated: f.pose_saturated,
        infeasible: f.infeasible,
        tracking: f.tracking,
        estimate_lost: f.estimate_lost,
    }
}
