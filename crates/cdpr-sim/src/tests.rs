//! Physical facts the simulator and the one control cycle must show, each from simulated runs.

use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::nalgebra::SVector;
use cdpr_core::seed;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::{Outcome, PlanSample, SampledPlan, Session, SessionConfig, locate};

use crate::plant::{Plant, PlantConfig};
use crate::run::run;
use crate::scenario::{Curve, Scenario, calibrate};

fn hold_plan(pose: SVector<f64, 3>, seconds: f64, period: f64) -> SampledPlan<3> {
    let mut plan = SampledPlan::new(period);
    let still = PlanSample { pose, velocity: SVector::zeros(), acceleration: SVector::zeros() };
    plan.push("hold", (0..(seconds / period) as usize).map(|_| still));
    plan
}

#[test]
fn an_ideal_plant_without_disturbance_holds_the_platform_still() {
    let robot = seed::robot();
    let config = PlantConfig { disturbance: 0.0, ..PlantConfig::ideal() };
    let start = seed::circle_pose(0.0);
    let mut plant = Plant::new(&robot, config, start).unwrap();
    let cycle = Cycle::new(
        &robot,
        CycleConfig::new(ControlKind::Tension, 1e-3),
        TensionSensor::nominal(&robot),
        locate(&robot, &plant.readings().map(|r| r.position)).unwrap(),
    )
    .unwrap();
    let mut session = Session::new(cycle, SessionConfig::default()).unwrap();
    let rec = run(&robot, &mut plant, &hold_plan(start, 0.5, 1e-3), &mut session).unwrap();
    assert_eq!(rec.outcome, Some(Outcome::Completed));
    let s = rec.summary();
    // Homed at the planned tensions, the platform only settles the servos' following error and the
    // step quantisation: 1 step is 0.025 mm of cable, a few steps of following error ~0.1 mm.
    assert!(s.max_error < 2e-4, "drifted {} m", s.max_error);
    // Open loop, the servos' stiction and following error leave the tensions near plan: the stiction
    // band is 0.3 N and 1 step of cable at EA/L ~ 10 N/mm is 0.25 N, so within 1.5 N.
    let f_set = rec.tensions_set.last().unwrap();
    let df = rec.tensions.last().unwrap() - f_set;
    assert!(df.abs().max() < 1.5, "tension error {df}");
}

#[test]
fn the_load_reading_is_hysteretic_through_the_stiction_band() {
    // One servo holding the same tension after winding in and after paying out reports different
    // duties: the stiction band (0.3 N at the cable, 0.3 * 16.3 mm / 2.94 N m * 1000 = 1.7 counts each
    // way) holds the drum wherever the last motion left the duty inside it.
    let robot = seed::robot();
    let config = PlantConfig {
        disturbance: 0.0,
        servo: crate::ServoModel { load_noise: 0.0, stiction: 1.5, ..Default::default() },
        ..PlantConfig::ideal()
    };
    let start = seed::circle_pose(0.0);
    let mut plant = Plant::new(&robot, config, start).unwrap();
    let g0 = plant.readings().map(|r| r.goal);
    let mut loads = Vec::new();
    for delta in [40, -40] {
        // Move servo 1 away and back to the same goal, then let it settle.
        let mut g = g0;
        g[0] += delta;
        plant.set_goals(&g);
        plant.advance(0.3).unwrap();
        plant.set_goals(&g0);
        plant.advance(0.5).unwrap();
        loads.push((plant.readings()[0].load, plant.tensions()[0]));
    }
    let (a, b) = (loads[0], loads[1]);
    // Same goal, so nearly the same tension (within the stiction band's effect on position: < 1 N),
    // but loads apart by more than the 1 count of rounding.
    assert!((a.1 - b.1).abs() < 1.0, "{loads:?}");
    assert!((a.0 - b.0).abs() >= 2, "{loads:?}");
}

#[test]
fn the_same_seed_gives_the_same_numbers() {
    let robot = seed::robot();
    let mut sc = Scenario::new(Curve::SeedCircle, PlantConfig::seed());
    sc.limits.speed = 0.3; // a short run: the property does not depend on speed
    sc.limits.acceleration = 1.0;
    sc.calibrate = false;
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
    let fitted = calibrate(&robot, &plant).unwrap();
    let nominal = TensionSensor::nominal(&robot);
    let truth = Plant::new(&robot, plant, seed::circle_pose(0.0)).unwrap();
    for i in 0..4 {
        // The plant draws each torque-per-duty within +-3 % of nominal (seeded); statics fix the gains'
        // ratios and the known weights the scale. The stiction band (+-1.7 counts on holds of ~50-100
        // counts) leaves a few per cent: within 2 %.
        let t = truth.true_calibration(i).newton_per_count;
        let f = fitted.servos[i].newton_per_count;
        eprintln!(
            "servo {i}: fitted {f:.5} true {t:.5} ratio {:.4} nominal ratio {:.4} offset {:.3} friction {:.3}",
            f / t,
            nominal.servos[i].newton_per_count / t,
            fitted.servos[i].offset,
            fitted.servos[i].friction
        );
    }
    for i in 0..4 {
        let t = truth.true_calibration(i).newton_per_count;
        let f = fitted.servos[i].newton_per_count;
        assert!(
            ((f - t) / t).abs() < 0.02,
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
    let hybrid = sc.run(&robot, ControlKind::Hybrid).unwrap();
    let tension = sc.run(&robot, ControlKind::Tension).unwrap();
    let (h, t) = (hybrid.summary(), tension.summary());
    // The unknown anchor and drum errors (2 mm, 0.2 %) turn into tension errors of EA/L * mm ~ 10 N
    // without feedback; the force loop removes them.
    assert_eq!(hybrid.outcome, Some(Outcome::Completed), "{h:?}");
    assert!(h.tension_min >= f_min && h.tension_max <= f_max, "hybrid {h:?}");
    assert!(t.tension_max > f_max || t.tension_min < f_min, "tension {t:?}");
    assert_eq!(h.slack_samples, 0);
}

#[test]
fn with_a_perfect_model_hybrid_halves_the_error_of_position_control() {
    // What position control leaves is the stretch change along the path (L dF / EA ~ 1 mm for 10 N on
    // 1 m of 10 kN wire) and the deflection under the disturbance; hybrid control compensates both.
    let robot = seed::robot();
    let sc = Scenario::new(Curve::SeedCircle, PlantConfig::ideal());
    let hybrid = sc.run(&robot, ControlKind::Hybrid).unwrap();
    let position = sc.run(&robot, ControlKind::Position).unwrap();
    assert_eq!(hybrid.outcome, Some(Outcome::Completed));
    let (h, p) = (hybrid.summary(), position.summary());
    assert!(
        h.max_error < 0.5 * p.max_error,
        "hybrid {:.3} mm, position {:.3} mm",
        h.max_error * 1e3,
        p.max_error * 1e3
    );
    assert!(h.rms_error < 0.5 * p.rms_error);
}

/// RMS of true minus planned tension over all cables and samples, N.
fn tension_tracking_rms(rec: &crate::Record<4>) -> f64 {
    let sq: f64 = rec.tensions.iter().zip(&rec.tensions_set).map(|(f, s)| (f - s).norm_squared() / 4.0).sum();
    (sq / rec.t.len() as f64).sqrt()
}

#[test]
fn near_the_edge_hybrid_keeps_the_planned_tensions_better_than_position_control() {
    // The paper's Table 5 claim is that position control loses the tensions near the workspace edge
    // and hybrid control keeps them near the planned ones. With the servo's own load reading (stiction,
    // gear friction, rotor inertia and a +-5 % back-EMF error in it) hybrid control does not hold the
    // minimum tension higher (docs/paper-reproduction.md gives the numbers); what holds is that its
    // true tensions stay nearer the plan (seen: 1.23 vs 1.77 N rms, so a 20 % margin on the ratio)
    // and its largest tension lower (seen: 15.6 vs 18.2 N).
    let robot = seed::robot();
    let sc = Scenario::new(Curve::Edge, PlantConfig::seed());
    let hybrid = sc.run(&robot, ControlKind::Hybrid).unwrap();
    let position = sc.run(&robot, ControlKind::Position).unwrap();
    let (h, p) = (hybrid.summary(), position.summary());
    assert_eq!(hybrid.outcome, Some(Outcome::Completed));
    let (th, tp) = (tension_tracking_rms(&hybrid), tension_tracking_rms(&position));
    assert!(th < 0.8 * tp, "tension tracking rms: hybrid {th:.2} N, position {tp:.2} N");
    assert!(h.tension_max < p.tension_max - 1.0, "position {p:?}\nhybrid {h:?}");
}

#[test]
fn one_tuning_holds_at_100_200_and_1000_hz() {
    // Gains per second, filter constants in seconds, and the plant's disturbance drawn on its own
    // clock: the hybrid loop's true error on the seed circle is the same within 20 % at the three rates.
    let robot = seed::robot();
    let mut errors = Vec::new();
    for rate in [100.0, 200.0, 1000.0] {
        let mut sc = Scenario::new(Curve::SeedCircle, PlantConfig::ideal());
        sc.period = 1.0 / rate;
        sc.calibrate = false;
        let rec = sc.run(&robot, ControlKind::Hybrid).unwrap();
        assert_eq!(rec.outcome, Some(Outcome::Completed), "{rate} Hz");
        errors.push((rate, rec.summary().max_error, rec.summary().rms_error));
    }
    let reference = errors[2];
    for e in &errors {
        assert!((e.1 / reference.1 - 1.0).abs() < 0.2, "max errors {errors:?}");
        eprintln!("rate {} Hz: max {:.3} mm rms {:.3} mm", e.0, e.1 * 1e3, e.2 * 1e3);
        assert!((e.2 / reference.2 - 1.0).abs() < 0.2, "rms errors {errors:?}");
    }
}

/// The seed circle under hybrid control at 50 Hz, stepped as the firmware steps it: the cycle's time
/// is its tick's, and the bus transaction (goals out, readings in) follows the cycle's compute time.
/// `schedule(k)` gives cycle k's period and compute time, s. Returns the largest gap between the
/// estimated and the true tension of any cable after the first second, and the outcome.
fn estimate_gap(schedule: impl Fn(usize) -> (f64, f64)) -> (f64, Option<Outcome>) {
    let robot = seed::robot();
    let period = 0.02;
    let mut sc = Scenario::new(Curve::SeedCircle, PlantConfig::seed());
    sc.period = period;
    sc.calibrate = false;
    let plan = sc.plan().unwrap();
    let start = plan.samples[0].pose;
    let mut plant = Plant::new(&robot, sc.plant, start).unwrap();
    let located = locate(&robot, &plant.readings().map(|r| r.position)).unwrap();
    let config = CycleConfig::new(ControlKind::Hybrid, period);
    let cycle = Cycle::new(&robot, config, TensionSensor::nominal(&robot), located).unwrap();
    let mut session = Session::new(cycle, SessionConfig::default()).unwrap();
    let mut readings = plant.readings();
    let hold = cdpr_core::session::arm(&mut readings);
    plant.set_goals(&hold);
    let mut readings = plant.readings();
    let t0 = plant.time();
    let (mut t, mut gap) = (t0, 0.0f64);
    for k in 0..(plan.samples.len() * 2) {
        let (dt, compute) = schedule(k);
        t += dt;
        plant.advance_to(t).unwrap();
        let truth = plant.tensions();
        let out = session.step(&robot, t, &plan, &readings);
        plant.advance_to(t + compute).unwrap();
        if let Some(g) = out.cycle.goals {
            plant.set_goals_at(&g, &out.cycle.speeds);
        }
        readings = plant.readings();
        if t - t0 > 1.0 {
            gap = gap.max((out.cycle.tensions_est - truth).abs().max());
        }
        if let Some(o) = out.done {
            return (gap, Some(o));
        }
    }
    (gap, None)
}

#[test]
fn overrunning_and_late_ticks_do_not_stop_the_run_and_overruns_keep_the_estimate() {
    // On time: 20 ms ticks, 18 ms of compute before the transaction (the Mega's hybrid cycle). The
    // nominal load calibration leaves gaps of several newtons (the plant's load gains are 3 % off,
    // its friction and stiction unmodelled): the reference the others are held to.
    let (steady, o) = estimate_gap(|_| (0.02, 0.018));
    // Every cycle overrunning its tick (compute, bus and telemetry 22.5 ms at 50 Hz on the Mega):
    // back to back. Goals spanning the nominal period left the servos standing 2.5 ms a cycle, and
    // the restarts' load readings stopped the run for slack within a second; spanning the measured
    // period, the estimate is as good as on time (1 N of margin: the runs differ in timing only).
    let (overrun, o2) = estimate_gap(|_| (0.0225, 0.018));
    // Every tenth tick late by one to three periods (ticks skipped). The servos caught up at up to four
    // times the speed and the run stopped (slack, or tracking); now the plan waits (a cycle advances
    // it at most MAX_ADVANCE periods) and the run completes. The estimate is not yet held: the
    // servos stand through a late tick, and their restart's acceleration duty in the load readings
    // sets the hybrid loop ringing for more than 100 ms (23 N of gap measured).
    let (late, o3) = estimate_gap(|k| (if k % 10 == 9 { 0.02 * (2 + (k / 10) % 3) as f64 } else { 0.02 }, 0.018));
    eprintln!("tension estimate's gap: on time {steady:.2} N, overrunning {overrun:.2} N, late ticks {late:.2} N");
    assert_eq!(o, Some(Outcome::Completed));
    assert_eq!(o2, Some(Outcome::Completed), "overrunning");
    assert_eq!(o3, Some(Outcome::Completed), "late ticks");
    assert!(overrun < steady + 1.0, "on time {steady:.2} N, overrunning {overrun:.2} N");
}
