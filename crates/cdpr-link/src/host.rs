//! The host's side of the conversion (feature `host`): the robot, its calibration and the cycle's
//! configuration of the f64 core as the messages that upload them, f64 to the wire's f32.

use crate as link;
use crate::ToFirmware;
use cdpr_core::SeedRobot;
use cdpr_core::control::{ControlConfig, ControlKind};
use cdpr_core::cycle::CycleConfig;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::SessionConfig;

fn v3(v: &cdpr_core::nalgebra::Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// The messages that upload `robot`, its `sensor` and the configuration, in order, before `Commit`.
pub fn upload(
    robot: &SeedRobot,
    sensor: &TensionSensor<4>,
    config: &CycleConfig,
    runner: &SessionConfig,
    servo_ids: [u8; 4],
    watchdog: f64,
    telemetry_every: u16,
) -> std::vec::Vec<ToFirmware> {
    let mut out = std::vec::Vec::with_capacity(12);
    for (i, c) in robot.cables().iter().enumerate() {
        let w = &c.winch;
        let cable = link::Cable {
            anchor: v3(&c.anchor),
            attachment: v3(&c.attachment),
            pulley: c.pulley.map(|p| link::Pulley {
                radius: p.radius as f32,
                frame: std::array::from_fn(|k| p.frame.as_slice()[k] as f32),
            }),
            f_min: c.f_min as f32,
            f_max: c.f_max as f32,
            length_min: c.length_min as f32,
            length_max: c.length_max as f32,
            ea: c.ea as f32,
            winch: link::Winch {
                drum_diameter: w.drum_diameter as f32,
                cable_diameter: w.cable_diameter as f32,
                pitch: w.pitch as f32,
                steps_per_rev: w.steps_per_rev,
                gear_ratio: w.gear_ratio as f32,
                direction: w.direction,
                zero_offset: w.zero_offset,
                reference_length: w.reference_length as f32,
            },
        };
        out.push(ToFirmware::Cable { index: i as u8, cable });
    }
    for (i, s) in sensor.servos.iter().enumerate() {
        let calibration = link::LoadCalibration {
            newton_per_count: s.newton_per_count as f32,
            offset: s.offset as f32,
            friction: s.friction as f32,
            back_emf: s.back_emf as f32,
            still_speed: s.still_speed as f32,
            winding: s.winding as f32,
        };
        out.push(ToFirmware::Sensor { index: i as u8, calibration });
    }
    out.push(ToFirmware::Control(control(&config.control)));
    let s = &config.supervision;
    let f = &config.fk;
    out.push(ToFirmware::Cycle(link::CycleSettings {
        supervision: link::SupervisorConfig {
            slack_tension: s.slack_tension as f32,
            grace: s.grace as f32,
            over_tension_factor: s.over_tension_factor as f32,
            tracking_limit: s.tracking_limit as f32,
            goal_mismatch_cycles: s.goal_mismatch_cycles,
            goal_tolerance: s.goal_tolerance,
        },
        mass: config.mass as f32,
        inertia: config.inertia as f32,
        servo_lag: config.servo_lag as f32,
        tension_filter: config.tension_filter as f32,
        period: config.period as f32,
        // The firmware iterates in f32: its tolerances are the f32 core's (`CycleConfig::new`), not the host's.
        fk: link::FkSettings {
            step_tolerance: (f.step_tolerance as f32).max(cdpr_core::cycle::SINGLE_FK_STEP_TOLERANCE),
            residual_tolerance: (f.residual_tolerance as f32).max(1e-8),
            max_iterations: f.max_iterations,
            mu: f.mu as f32,
            max_residual: f.max_residual as f32,
        },
    }));
    out.push(ToFirmware::Run(link::RunSettings {
        runner: link::RunnerConfig {
            stop_decel: runner.stop_decel as f32,
            min_stop: runner.min_stop as f32,
            hold_after_interrupt: runner.hold_after_interrupt,
        },
        servo_ids,
        watchdog: watchdog as f32,
        telemetry_every,
    }));
    out
}

fn control(c: &ControlConfig) -> link::ControlConfig {
    link::ControlConfig {
        kind: match c.kind {
            ControlKind::Position => link::ControlKind::Position,
            ControlKind::Tension => link::ControlKind::Tension,
            ControlKind::Hybrid => link::ControlKind::Hybrid,
        },
        tension_margin: c.tension_margin as f32,
        force_gain: c.force_gain as f32,
        pose_gain: c.pose_gain as f32,
        project_null_space: c.project_null_space,
        max_length_correction: c.max_length_correction as f32,
        max_length_rate: c.max_length_rate as f32,
        max_pose_correction: c.max_pose_correction as f32,
        pose_time_constant: c.pose_time_constant as f32,
        max_pose_rate: c.max_pose_rate as f32,
    }
}

/// A plan sample on the wire: pose, velocity and acceleration.
pub fn sample(
    pose: &cdpr_core::nalgebra::Vector3<f64>,
    velocity: &cdpr_core::nalgebra::Vector3<f64>,
    acceleration: &cdpr_core::nalgebra::Vector3<f64>,
) -> link::PlanSample {
    link::PlanSample { pose: v3(pose), velocity: v3(velocity), acceleration: v3(acceleration) }
}
