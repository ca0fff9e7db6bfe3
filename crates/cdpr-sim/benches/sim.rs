//! Criterion benchmark of the simulator (issue 9: at least 300x real time at 1 kHz): one second of the
//! seed plant driven by the one control cycle at 1 kHz, exactly as `simulate` runs it; and one second
//! of the 8-cable spatial example (issue 18: at least 100x real time).

use std::hint::black_box;
use std::time::Duration;

use cdpr_core::control::ControlKind;
use cdpr_core::cycle::{Cycle, CycleConfig};
use cdpr_core::nalgebra::SVector;
use cdpr_core::seed;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::session::locate;
use cdpr_core::session::{PlanSample, SampledPlan, Session, SessionConfig};
use cdpr_sim::{Plant, PlantConfig, run_plan};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    let robot = seed::robot();
    let start = seed::circle_pose(0.0);
    // One second along the seed circle's start at 50 mm/s (a plan the hybrid loop follows).
    let mut plan = SampledPlan::new(1e-3);
    plan.push(
        "arc",
        (0..1000).map(|k| {
            let s = 0.05 * k as f64 * 1e-3;
            let a = s / seed::CIRCLE_RADIUS;
            PlanSample {
                pose: seed::circle_pose(a),
                velocity: SVector::from([-0.05 * a.sin(), 0.05 * a.cos(), 0.0]),
                acceleration: SVector::zeros(),
            }
        }),
    );
    let plant0 = Plant::new(&robot, PlantConfig::seed(), start).unwrap();
    let located = locate(&robot, &plant0.readings().map(|r| r.position)).unwrap();
    let mut g = c.benchmark_group("simulator");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    g.bench_function("hybrid_1s_at_1khz", |b| {
        b.iter_batched(
            || {
                let cycle = Cycle::new(
                    &robot,
                    CycleConfig::new(ControlKind::Hybrid, 1e-3),
                    TensionSensor::nominal(&robot),
                    located,
                )
                .unwrap();
                (plant0.clone(), Session::new(cycle, SessionConfig::default()).unwrap())
            },
            |(mut p, mut r)| black_box(run_plan(&robot, &mut p, &plan, &mut r, 1000).unwrap()),
            BatchSize::SmallInput,
        )
    });
    g.finish();
    spatial(c);
}

/// One second of `examples/robots/ipanema-8.toml` (6-DOF body, 8 cables, gravity) on the seed plant's
/// servos and errors, hybrid control at 1 kHz along its default circle at 50 mm/s.
fn spatial(c: &mut Criterion) {
    use cdpr_core::trajectory::{Circle, Path, PatternCircle};
    let path = format!("{}/../../examples/robots/ipanema-8.toml", env!("CARGO_MANIFEST_DIR"));
    let d = cdpr_core::description::Description::from_path(std::path::Path::new(&path)).unwrap();
    let robot = d.build::<cdpr_core::SpatialPose, 6, 8>().unwrap();
    let platform = d.platform_model::<cdpr_core::SpatialPose, 6>().unwrap().unwrap();
    let (centre, radius, z) = cdpr_core::trajectory::plan::default_circle(&robot);
    let circle =
        PatternCircle::<cdpr_core::SpatialPose>::new(Circle::new(centre, radius, 0.0, 1, 1.0, 0.0).unwrap(), z)
            .unwrap();
    let mut plan = SampledPlan::new(1e-3);
    plan.push(
        "arc",
        (0..1000).map(|k| {
            let s = 0.05 * k as f64 * 1e-3;
            PlanSample { pose: circle.pose(s), velocity: circle.tangent(s) * 0.05, acceleration: SVector::zeros() }
        }),
    );
    let config = PlantConfig::for_platform(&platform);
    let plant0 = Plant::new(&robot, config, circle.pose(0.0)).unwrap();
    let located = locate(&robot, &plant0.readings().map(|r| r.position)).unwrap();
    let mut g = c.benchmark_group("simulator");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("ipanema8_hybrid_1s_at_1khz", |b| {
        b.iter_batched(
            || {
                let mut cc = CycleConfig::new(ControlKind::Hybrid, 1e-3);
                cc.platform = platform;
                let cycle = Cycle::new(&robot, cc, TensionSensor::nominal(&robot), located).unwrap();
                (plant0.clone(), Session::new(cycle, SessionConfig::default()).unwrap())
            },
            |(mut p, mut r)| black_box(run_plan(&robot, &mut p, &plan, &mut r, 1000).unwrap()),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(sim, benches);
criterion_main!(sim);
