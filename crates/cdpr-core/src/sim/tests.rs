//! Physical facts the simulator and the controllers must show (issue 4), each from simulated runs.

use nalgebra::SVector;

use super::plant::{Plant, PlantConfig};
use super::run::{SetPoint, SimOptions, run};
use super::scenario::{Curve, Scenario, calibrate};
use crate::control::{ControlConfig, ControlKind};
use crate::seed;
use crate::sensing::TensionSensor;

fn hold(pose: SVector<f64, 3>, seconds: f64) -> Vec<SetPoint> {
    (0..(seconds / 1e-3) as usize)
        .map(|k| SetPoint { t: k as f64 * 1e-3, pose, acceleration: SVector::zeros(), progress: 0.0 })
        .collect()
}

#[test]
fn an_ideal_plant_without_disturbance_holds_the_platform_still() {
    let robot = seed::robot();
    let config = PlantConfig { disturbance: 0.0, ..PlantConfig::ideal() };
    let start = seed::circle_pose(0.0);
    let mut plant = Plant::new(&robot, config, start).unwrap();
    let rec = run(
        &robot,
        &mut plant,
        hold(start, 0.5),
        &SimOptions::new(&robot, ControlConfig::new(ControlKind::Tension, 1e-3)),
    )
    .unwrap();
    let s = rec.summary();
    // Homed at the planned tensions, the platform only settles the servos' step quantisation:
    // 1 step is 0.025 mm of cable, so it stays within a few hundredths of a millimetre.
    assert!(s.max_error < 5e-5, "drifted {} m", s.max_error);
    // Open loop, the servos' own compliance pays out cable under load: 10 N on the 16 mm drum is
    // 0.16 N m, ~2.8 steps of following error at the servo's stiffness, ~0.07 mm of cable, which at
    // EA/L ~ 10 N/mm loses up to ~0.7 N (plus up to half a step of quantisation, ~0.1 N). It never adds.
    let f_set = rec.tensions_set.last().unwrap();
    let df = rec.tensions.last().unwrap() - f_set;
    assert!(df.max() < 0.15 && df.min() > -1.2, "tension error {df}");
}

#[test]
fn the_same_seed_gives_the_same_numbers() {
    let robot = seed::robot();
    let mut sc = Scenario::new(Curve::SeedCircle, PlantConfig::seed());
    sc.limits.speed = 0.3; // a short run: the property does not depend on speed
    sc.limits.acceleration = 1.0;
    let a = sc.run(&robot, ControlKind::Hybrid).unwrap();
    let b = sc.run(&robot, ControlKind::Hybrid).unwrap();
    assert_eq!(a.pose_true, b.pose_true);
    assert_eq!(a.tensions, b.tensions);
    sc.plant.seed = 1;
    let c = sc.run(&robot, ControlKind::Hybrid).unwrap();
    assert_ne!(a.pose_true, c.pose_true, "another seed draws other errors and disturbances");
}

#[test]
fn calibration_from_static_holds_recovers_the_load_gains() {
    let robot = seed::robot();
    let plant = PlantConfig::seed();
    let fitted = calibrate(&robot, &plant, 1e-3).unwrap();
    let nominal = TensionSensor::nominal(&robot);
    // The plant draws each true gain within +-3 % of nominal (seeded); statics fix their ratios and
    // the weak prior the scale, so the fit lands within 1 % of each true gain.
    let truth = Plant::new(&robot, plant, seed::circle_pose(0.0)).unwrap();
    for i in 0..4 {
        let t = truth.sensor_truth().servos[i].newton_per_count;
        let f = fitted.servos[i].newton_per_count;
        assert!(
            ((f - t) / t).abs() < 0.01,
            "servo {}: fitted {f}, true {t}, nominal {}",
            i + 1,
            nominal.servos[i].newton_per_count
        );
    }
}

#[test]
fn on_the_seed_circle_hybrid_keeps_tensions_within_limits_where_open_loop_control_does_not() {
    let robot = seed::robot();
    let sc = Scenario::new(Curve::SeedCircle, PlantConfig::seed());
    let (f_min, f_max) = (robot.cable(0).f_min, robot.cable(0).f_max);
    let hybrid = sc.run(&robot, ControlKind::Hybrid).unwrap().summary();
    let position = sc.run(&robot, ControlKind::Position).unwrap().summary();
    let tension = sc.run(&robot, ControlKind::Tension).unwrap().summary();
    // The unknown anchor and drum errors (2 mm, 0.2 %) turn into tension errors of EA/L * mm ~ 10 N
    // without feedback; the force loop removes them.
    assert!(hybrid.tension_min >= f_min && hybrid.tension_max <= f_max, "hybrid {hybrid:?}");
    assert!(position.tension_max > f_max, "position {position:?}");
    assert!(tension.tension_max > f_max, "tension {tension:?}");
    assert_eq!(hybrid.slack_samples, 0);
}

#[test]
fn with_a_perfect_model_hybrid_halves_the_error_of_position_control() {
    // What position control leaves is the stretch change along the path (L dF / EA ~ 1 mm for 10 N on
    // 1 m of 10 kN wire) and the deflection under the disturbance; hybrid control compensates both.
    let robot = seed::robot();
    let sc = Scenario::new(Curve::SeedCircle, PlantConfig::ideal());
    let hybrid = sc.run(&robot, ControlKind::Hybrid).unwrap().summary();
    let position = sc.run(&robot, ControlKind::Position).unwrap().summary();
    assert!(
        hybrid.max_error < 0.5 * position.max_error,
        "hybrid {:.3} mm, position {:.3} mm",
        hybrid.max_error * 1e3,
        position.max_error * 1e3
    );
    assert!(hybrid.rms_error < 0.5 * position.rms_error);
}

#[test]
fn near_the_edge_position_control_goes_slack_and_hybrid_does_not() {
    let robot = seed::robot();
    let sc = Scenario::new(Curve::Edge, PlantConfig::seed());
    let hybrid = sc.run(&robot, ControlKind::Hybrid).unwrap().summary();
    let position = sc.run(&robot, ControlKind::Position).unwrap().summary();
    assert!(position.slack_samples > 0, "position {position:?}");
    assert_eq!(hybrid.slack_samples, 0, "hybrid {hybrid:?}");
    assert!(hybrid.tension_min >= robot.cable(0).f_min * 0.5);
}
