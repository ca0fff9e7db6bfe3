//! Criterion benchmarks of every example robot (issue 18, item 8; see BENCHMARKS.md): inverse
//! kinematics with the structure matrix, the tension distribution that its redundancy calls for,
//! and one whole hybrid control cycle with the platform's weight.

use std::hint::black_box;
use std::time::Duration;

use cdpr_core::control::{ControlKind, TensionLevel};
use cdpr_core::cycle::{Cycle, CycleConfig, Reading, SetPoint};
use cdpr_core::description::Description;
use cdpr_core::kinematics::{inverse, inverse_into};
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::stretch::rest_length;
use cdpr_core::tension::{Choice, DykstraSettings, Method, distribute, dykstra, exact, qp};
use cdpr_core::trajectory::plan::default_circle;
use cdpr_core::{Kinematics, MotionPattern, PlanarPoint, Robot, SpatialPoint, SpatialPose};
use criterion::{Criterion, criterion_group, criterion_main};

fn example(name: &str) -> Description {
    let path = format!("{}/../../examples/robots/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    Description::from_path(std::path::Path::new(&path)).unwrap()
}

/// The benches of one robot at the start of its default circle (a pose inside its workspace).
fn robot<P: MotionPattern<N>, const N: usize, const M: usize>(c: &mut Criterion, name: &str) {
    let d = example(name);
    let robot: Robot<P, N, M> = d.build().unwrap();
    let platform = d.platform_model::<P, N>().unwrap().unwrap();
    let (centre, radius, z) = default_circle(&robot);
    let pose = SVector::<f64, N>::from_fn(|i, _| match P::AXES[i] {
        0 => centre[0] + radius,
        1 => centre[1],
        2 => z,
        _ => 0.05,
    });
    let kin = inverse(&robot, &pose).unwrap();
    let weight = platform.weight::<P, N>(&pose);
    let limits = *robot.limits();

    let mut out = Kinematics::zeros();
    c.bench_function(&format!("{name}/ik_structure_matrix"), |b| {
        b.iter(|| inverse_into(&robot, black_box(&pose), &mut out))
    });
    let a = kin.structure;
    if M == N + 1 {
        c.bench_function(&format!("{name}/tensions_exact_clamped_cf"), |b| {
            b.iter(|| exact(black_box(&a), black_box(&weight), &limits, Choice::ClampedClosedForm))
        });
    }
    if M == N {
        // Two cables, two degrees of freedom: the one solution, by Dykstra as `distribute` falls back.
        let d = DykstraSettings::default();
        let mean = limits.mean();
        c.bench_function(&format!("{name}/tensions_dykstra_unique"), |b| {
            b.iter(|| dykstra(black_box(&a), black_box(&weight), &limits, &mean, &d))
        });
    }
    if M == N + 2 {
        let zero = SVector::<f64, M>::zeros();
        let settings = DykstraSettings::default();
        c.bench_function(&format!("{name}/tensions_dykstra_min_norm"), |b| {
            b.iter(|| dykstra(black_box(&a), black_box(&weight), &limits, &zero, &settings))
        });
        c.bench_function(&format!("{name}/tensions_qp_min_norm"), |b| {
            b.iter(|| qp(black_box(&a), black_box(&weight), &limits, &zero))
        });
    }

    // One whole hybrid cycle with the weight in its planned wrench: readings of servos holding the
    // platform a few steps off the set pose under the weight's tensions, so that forward kinematics
    // has work to do every cycle (as the seed's `cycle_hybrid`).
    let f0 = distribute(&kin, &weight, &limits, Method::Exact(Choice::ClampedClosedForm)).tensions;
    let sensor = TensionSensor::nominal(&robot);
    let readings: [Reading; M] = std::array::from_fn(|i| {
        let cab = robot.cable(i);
        let steps = cab.winch.steps(i, rest_length(kin.lengths[i], f0[i], cab.ea)).unwrap() + 3;
        Reading {
            position: steps,
            speed: 40,
            load: (f0[i] / sensor.servos[i].newton_per_count) as i32,
            status: 0,
            goal: steps,
        }
    });
    let set = SetPoint {
        pose,
        velocity: SVector::from_fn(|i, _| if P::AXES[i] == 1 { 0.05 } else { 0.0 }),
        acceleration: SVector::zeros(),
        wrench: SVector::zeros(),
        tension: TensionLevel::FULL,
    };
    let mut config = CycleConfig::new(ControlKind::Hybrid, 1e-3);
    config.platform = platform;
    let mut cycle = Cycle::new(&robot, config, sensor, pose).unwrap();
    let mut t = 0.0;
    c.bench_function(&format!("{name}/cycle_hybrid"), |b| {
        b.iter(|| {
            t += 1e-3;
            cycle.step(&robot, t, black_box(&set), black_box(&readings))
        })
    });
}

fn benches(c: &mut Criterion) {
    robot::<PlanarPoint, 2, 2>(c, "wall-plotter");
    robot::<PlanarPoint, 2, 3>(c, "planar-point-3");
    robot::<PlanarPoint, 2, 4>(c, "maslow");
    robot::<SpatialPoint, 3, 4>(c, "hangprinter");
    robot::<SpatialPose, 6, 8>(c, "ipanema-8");
}

criterion_group! {
    name = robots;
    config = Criterion::default().measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    targets = benches
}
criterion_main!(robots);
