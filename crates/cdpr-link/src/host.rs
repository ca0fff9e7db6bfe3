//! The host's side of the link (feature `host`): the f64 core's robot, calibration, configuration and
//! plan samples narrowed to the f32 core's types the messages carry, and the firmware's telemetry
//! widened back. The one place where the two precisions meet: each conversion names every field, so
//! a field added to the core does not compile until it is carried here.

use cdpr_core::SeedRobot;
use cdpr_core::cycle::CycleConfig;
use cdpr_core::sensing::{LoadCalibration, TensionSensor};
use cdpr_core::session::SessionConfig;
use cdpr_core::{Cable, control, cycle, session};
use cdpr_core_f32 as f32c;

use crate::{RunSettings, ToFirmware};

/// A cable of the f64 core as the f32 core's.
pub fn cable(c: &Cable) -> f32c::Cable {
    let w = &c.winch;
    f32c::Cable {
        anchor: c.anchor.cast(),
        attachment: c.attachment.cast(),
        pulley: c.pulley.map(|p| f32c::pulley::Pulley { radius: p.radius as f32, frame: p.frame.cast() }),
        f_min: c.f_min as f32,
        f_max: c.f_max as f32,
        length_min: c.length_min as f32,
        length_max: c.length_max as f32,
        ea: c.ea as f32,
        winch: f32c::Winch {
            drum_diameter: w.drum_diameter as f32,
            cable_diameter: w.cable_diameter as f32,
            pitch: w.pitch as f32,
            steps_per_rev: w.steps_per_rev,
            gear_ratio: w.gear_ratio as f32,
            direction: w.direction,
            zero_offset: w.zero_offset,
            reference_length: w.reference_length as f32,
        },
    }
}

/// A servo's load calibration as the f32 core's.
pub fn calibration(s: &LoadCalibration) -> f32c::sensing::LoadCalibration {
    f32c::sensing::LoadCalibration {
        newton_per_count: s.newton_per_count as f32,
        offset: s.offset as f32,
        friction: s.friction as f32,
        back_emf: s.back_emf as f32,
        still_speed: s.still_speed as f32,
        winding: s.winding as f32,
    }
}

/// The cycle's configuration as the f32 core's. Forward kinematics iterates in f32 on the firmware:
/// its tolerances are the f32 core's floor (`CycleConfig::new`), not the host's.
pub fn cycle_config(c: &CycleConfig) -> f32c::cycle::CycleConfig {
    let k = &c.control;
    let s = &c.supervision;
    let f = &c.fk;
    f32c::cycle::CycleConfig {
        control: f32c::control::ControlConfig {
            kind: match k.kind {
                control::ControlKind::Position => f32c::control::ControlKind::Position,
                control::ControlKind::Tension => f32c::control::ControlKind::Tension,
                control::ControlKind::Hybrid => f32c::control::ControlKind::Hybrid,
            },
            tension_margin: k.tension_margin as f32,
            force_gain: k.force_gain as f32,
            pose_gain: k.pose_gain as f32,
            project_null_space: k.project_null_space,
            max_length_correction: k.max_length_correction as f32,
            max_length_rate: k.max_length_rate as f32,
            max_pose_correction: k.max_pose_correction as f32,
            pose_time_constant: k.pose_time_constant as f32,
            max_pose_rate: k.max_pose_rate as f32,
        },
        supervision: f32c::cycle::SupervisorConfig {
            slack_tension: s.slack_tension as f32,
            grace: s.grace as f32,
            over_tension_factor: s.over_tension_factor as f32,
            tracking_limit: s.tracking_limit as f32,
            goal_mismatch_cycles: s.goal_mismatch_cycles,
            goal_tolerance: s.goal_tolerance,
        },
        platform: f32c::platform::Platform {
            mass: c.platform.mass as f32,
            inertia: c.platform.inertia.cast(),
            center_of_mass: c.platform.center_of_mass.cast(),
            gravity: c.platform.gravity.cast(),
        },
        servo_lag: c.servo_lag as f32,
        tension_filter: c.tension_filter as f32,
        period: c.period as f32,
        fk: f32c::fk::FkSettings {
            step_tolerance: (f.step_tolerance as f32).max(cycle::SINGLE_FK_STEP_TOLERANCE),
            residual_tolerance: (f.residual_tolerance as f32).max(1e-8),
            max_iterations: f.max_iterations,
            mu: f.mu as f32,
            max_residual: f.max_residual as f32,
        },
    }
}

/// The session's configuration as the f32 core's.
pub fn session_config(c: &SessionConfig) -> f32c::session::SessionConfig {
    f32c::session::SessionConfig {
        stop_decel: c.stop_decel as f32,
        min_stop: c.min_stop as f32,
        hold_after_interrupt: c.hold_after_interrupt,
    }
}

/// A plan sample as the f32 core's.
pub fn sample(s: &session::PlanSample<3>) -> crate::PlanSample {
    crate::PlanSample { pose: s.pose.cast(), velocity: s.velocity.cast(), acceleration: s.acceleration.cast() }
}

/// The firmware's flags as the f64 core's (the same fields; the two builds are two types).
pub fn flags(f: &f32c::cycle::Flags) -> cycle::Flags {
    cycle::Flags {
        slack: f.slack,
        over_tension: f.over_tension,
        alarm: f.alarm,
        goal_mismatch: f.goal_mismatch,
        saturated: f.saturated,
        pose_saturated: f.pose_saturated,
        infeasible: f.infeasible,
        tracking: f.tracking,
        estimate_lost: f.estimate_lost,
    }
}

/// The firmware's phase as the f64 core's.
pub fn phase(p: f32c::session::Phase) -> session::Phase {
    match p {
        f32c::session::Phase::Follow => session::Phase::Follow,
        f32c::session::Phase::Stop => session::Phase::Stop,
        f32c::session::Phase::Hold => session::Phase::Hold,
    }
}

/// The messages that upload `robot`, its `sensor` and the configuration, in order, before `Commit`.
pub fn upload(
    robot: &SeedRobot,
    sensor: &TensionSensor<4>,
    config: &CycleConfig,
    session: &SessionConfig,
    servo_ids: [u8; 4],
    watchdog: f64,
    telemetry_every: u16,
) -> std::vec::Vec<ToFirmware> {
    let mut out = std::vec::Vec::with_capacity(11);
    for (i, c) in robot.cables().iter().enumerate() {
        out.push(ToFirmware::Cable { index: i as u8, cable: cable(c) });
    }
    for (i, s) in sensor.servos.iter().enumerate() {
        out.push(ToFirmware::Sensor { index: i as u8, calibration: calibration(s) });
    }
    out.push(ToFirmware::Cycle(cycle_config(config)));
    out.push(ToFirmware::Run(RunSettings {
        session: session_config(session),
        servo_ids,
        watchdog: watchdog as f32,
        telemetry_every,
    }));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use cdpr_core::control::ControlKind;

    /// The seed robot narrowed is a robot the f32 core accepts, each value the nearest f32 of the f64
    /// one (`as f32` rounds to nearest: the only error the link adds).
    #[test]
    fn the_seed_narrows_to_a_valid_f32_robot_value_for_value() {
        let robot = cdpr_core::seed::robot();
        let sensor = TensionSensor::nominal(&robot);
        let config = CycleConfig::new(ControlKind::Hybrid, 0.01);
        let msgs = upload(&robot, &sensor, &config, &SessionConfig::default(), [1, 2, 3, 4], 0.5, 5);
        assert_eq!(msgs.len(), 4 + 4 + 2);
        let cables: std::vec::Vec<f32c::Cable> = msgs
            .iter()
            .filter_map(|m| match m {
                ToFirmware::Cable { cable, .. } => Some(*cable),
                _ => None,
            })
            .collect();
        for (c, f) in robot.cables().iter().zip(&cables) {
            for k in 0..3 {
                assert_eq!(f.anchor[k], c.anchor[k] as f32);
                assert_eq!(f.attachment[k], c.attachment[k] as f32);
            }
            assert_eq!((f.f_max, f.ea), (c.f_max as f32, c.ea as f32));
            assert_eq!((f.winch.zero_offset, f.winch.steps_per_rev), (c.winch.zero_offset, c.winch.steps_per_rev));
            assert_eq!(f.winch.reference_length, c.winch.reference_length as f32);
        }
        let cables: [f32c::Cable; 4] = cables.try_into().unwrap();
        assert!(f32c::PlanarRobot::<4>::new(cables).is_ok());
        let Some(ToFirmware::Cycle(c)) = msgs.iter().find(|m| matches!(m, ToFirmware::Cycle(_))) else {
            panic!("no Cycle message in {msgs:?}");
        };
        assert_eq!(c.validate(), Ok(()));
        assert_eq!(c.control.kind, f32c::control::ControlKind::Hybrid);
        assert_eq!((c.platform.mass, c.period), (config.platform.mass as f32, 0.01));
        // The host's FK step tolerance (1e-9) is below what f32 resolves: the firmware gets the f32 floor.
        assert_eq!(c.fk.step_tolerance, cycle::SINGLE_FK_STEP_TOLERANCE);
    }

    #[test]
    fn flags_and_phases_widen_field_for_field() {
        let f = f32c::cycle::Flags { slack: 0b0101, over_tension: 0b0010, estimate_lost: true, ..Default::default() };
        let w = flags(&f);
        assert_eq!((w.slack, w.over_tension, w.alarm, w.estimate_lost, w.tracking), (0b0101, 0b0010, 0, true, false));
        assert_eq!(phase(f32c::session::Phase::Stop), session::Phase::Stop);
        assert_eq!(phase(f32c::session::Phase::Hold), session::Phase::Hold);
    }
}
