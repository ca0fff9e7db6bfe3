//! The single-precision build of the core against the double one, on the seed circle and the seed
//! plant: the same readings give the same goals (replay), and each closed loop tracks as well.

use cdpr_core::cycle as c64;
use cdpr_core::nalgebra::SVector;
use cdpr_core::session as s64;
use cdpr_core::session::locate;
use cdpr_core_f32 as f32core;
use cdpr_core_f32::cycle as c32;
use cdpr_core_f32::nalgebra::SVector as SVector32;
use cdpr_core_f32::session as s32;
use cdpr_sim::scenario::{Curve, Scenario};
use cdpr_sim::{Plant, PlantConfig};

/// The f64 plan seen through the f32 core's `Plan` trait (`SampledPlan` needs std, which the f32 build
/// leaves out).
struct Plan32<'a>(&'a s64::SampledPlan<3>);

impl s32::Plan<3> for Plan32<'_> {
    fn period(&self) -> f32 {
        s64::Plan::period(self.0) as f32
    }
    fn len(&self) -> usize {
        s64::Plan::len(self.0)
    }
    fn sample(&self, k: usize) -> s32::PlanSample<3> {
        let s = s64::Plan::sample(self.0, k);
        s32::PlanSample { pose: narrow(&s.pose), velocity: narrow(&s.velocity), acceleration: narrow(&s.acceleration) }
    }
}

fn narrow(v: &SVector<f64, 3>) -> SVector32<f32, 3> {
    v.map(|x| x as f32)
}

fn reading32(r: &c64::Reading) -> c32::Reading {
    c32::Reading { position: r.position, speed: r.speed, load: r.load, status: r.status, goal: r.goal }
}

fn scenario(period: f64) -> Scenario {
    // The nominal sensor calibration, the one both builds can make from the robot alone.
    Scenario { period, calibrate: false, ..Scenario::new(Curve::SeedCircle, PlantConfig::seed()) }
}

fn runners(period: f64, plant: &Plant<4>) -> (s64::Session<3, 4>, s32::Session<3, 4>) {
    let robot64 = cdpr_core::seed::robot();
    let robot32 = f32core::seed::robot();
    let start = locate(&robot64, &plant.readings().map(|r| r.position)).unwrap();
    let kind64 = cdpr_core::control::ControlKind::Hybrid;
    let kind32 = f32core::control::ControlKind::Hybrid;
    let cycle64 = c64::Cycle::new(
        &robot64,
        c64::CycleConfig::new(kind64, period),
        cdpr_core::sensing::TensionSensor::nominal(&robot64),
        start,
    )
    .unwrap();
    let cycle32 = c32::Cycle::new(
        &robot32,
        c32::CycleConfig::new(kind32, period as f32),
        f32core::sensing::TensionSensor::nominal(&robot32),
        narrow(&start),
    )
    .unwrap();
    (
        s64::Session::new(cycle64, s64::SessionConfig::default()).unwrap(),
        s32::Session::new(cycle32, s32::SessionConfig::default()).unwrap(),
    )
}

/// Fed the readings of the f64 closed loop, the f32 cycle commands the same goals. Tolerances: an f32
/// carries 24 bits, so a cable length near 1 m is known to ~0.1 um, and a goal (0.016 mm per step on
/// the seed's 20 mm drum... 4096 steps per turn) within a step; the force loop integrates the
/// tension difference, whose f32 rounding (~1e-6 N per cycle) stays far below one step of correction.
#[test]
fn same_readings_give_the_same_goals() {
    let period = 5e-3;
    let sc = scenario(period);
    let plan = sc.plan().unwrap();
    let robot64 = cdpr_core::seed::robot();
    let robot32 = f32core::seed::robot();
    let start = plan.samples[0].pose;
    let mut plant = Plant::new(&robot64, sc.plant, start).unwrap();
    let (mut r64, mut r32) = runners(period, &plant);
    let plan32 = Plan32(&plan);
    plant.set_goals(&plant.readings().map(|r| r.position));
    let mut readings = plant.readings();
    let mut sent32: Option<[i32; 4]> = None;
    let (mut worst_goal, mut worst_tension, mut worst_pose, mut cycles) = (0i32, 0.0f64, 0.0f64, 0usize);
    for k in 0.. {
        let t = k as f64 * period;
        let o64 = r64.step(&robot64, t, &plan, &readings);
        // Each cycle supervises the goal its servos report against the one it sent: the f32 cycle is
        // shown its own (the plant holds the f64 goals, which may be a step apart).
        let mut seen32 = readings.map(|r| reading32(&r));
        if let Some(g) = sent32 {
            for (r, g) in seen32.iter_mut().zip(g) {
                r.goal = g;
            }
        }
        let o32 = r32.step(&robot32, t as f32, &plan32, &seen32);
        sent32 = o32.cycle.goals;
        let (g64, g32) = (o64.cycle.goals.unwrap(), o32.cycle.goals.unwrap());
        for i in 0..4 {
            worst_goal = worst_goal.max((g64[i] - g32[i]).abs());
            worst_tension = worst_tension.max((o64.cycle.tensions_est[i] - o32.cycle.tensions_est[i] as f64).abs());
        }
        for i in 0..2 {
            worst_pose = worst_pose.max((o64.cycle.pose_est[i] - o32.cycle.pose_est[i] as f64).abs());
        }
        cycles += 1;
        // The plan index accumulates in f32 too, so the last cycle may come one period apart.
        if o64.done.is_some() || o32.done.is_some() {
            break;
        }
        plant.advance_to(t).unwrap();
        plant.set_goals_at(&g64, &o64.cycle.speeds);
        readings = plant.readings();
    }
    assert!(cycles + 1 >= plan.samples.len(), "a whole lap ran ({cycles} cycles of {})", plan.samples.len());
    eprintln!("replay: goals {worst_goal} steps, tensions {worst_tension:.2e} N, pose {worst_pose:.2e} m");
    assert!(worst_goal <= 1, "goals differ by {worst_goal} steps");
    // The tension estimate is a linear map of integer readings plus a filter: f32 rounding of ~20 N.
    assert!(worst_tension < 1e-3, "estimated tensions differ by {worst_tension} N");
    // Forward kinematics stops at a 1 um step in f32.
    assert!(worst_pose < 1e-5, "pose estimates differ by {worst_pose} m");
}

/// Each build closes the loop on its own plant (the same seed): the f32 controller follows the seed
/// circle as closely as the f64 one. Tolerance: 0.05 mm on a maximum error of ~1.6 mm, three orders
/// above the goal rounding's effect and a twentieth of the tracking error itself.
#[test]
fn both_builds_track_the_seed_circle_alike() {
    let period = 5e-3;
    let sc = scenario(period);
    let plan = sc.plan().unwrap();
    let robot64 = cdpr_core::seed::robot();
    let robot32 = f32core::seed::robot();
    let start = plan.samples[0].pose;
    let mut p64 = Plant::new(&robot64, sc.plant, start).unwrap();
    let mut p32 = Plant::new(&robot64, sc.plant, start).unwrap();
    let (mut r64, _) = runners(period, &p64);
    let (_, mut r32) = runners(period, &p32);
    let plan32 = Plan32(&plan);
    let rec64 = cdpr_sim::run(&robot64, &mut p64, &plan, &mut r64).unwrap();
    let mut worst32 = 0.0f64;
    p32.set_goals(&p32.readings().map(|r| r.position));
    let mut readings = p32.readings();
    let mut done = None;
    for k in 0..plan.samples.len() + 2000 {
        let t = k as f64 * period;
        let o = r32.step(&robot32, t as f32, &plan32, &readings.map(|r| reading32(&r)));
        p32.advance_to(t).unwrap();
        if let Some(g) = o.cycle.goals {
            p32.set_goals_at(&g, &o.cycle.speeds);
        }
        readings = p32.readings();
        let set = SVector::<f64, 3>::from([o.set.pose[0] as f64, o.set.pose[1] as f64, o.set.pose[2] as f64]);
        let e = p32.true_pose() - set;
        worst32 = worst32.max(e.fixed_rows::<2>(0).norm());
        if o.done.is_some() {
            done = o.done;
            break;
        }
    }
    assert_eq!(done, Some(s32::Outcome::Completed), "the f32 run completes");
    assert_eq!(rec64.outcome, Some(s64::Outcome::Completed), "the f64 run completes");
    let worst64 = rec64.summary().max_error;
    assert!(worst64 < 3e-3, "the f64 loop tracks ({:.3} mm)", worst64 * 1e3);
    eprintln!("closed loop: f32 {:.4} mm, f64 {:.4} mm", worst32 * 1e3, worst64 * 1e3);
    assert!((worst32 - worst64).abs() < 5e-5, "f32 {:.4} mm vs f64 {:.4} mm", worst32 * 1e3, worst64 * 1e3);
}
