//! Criterion benchmarks of the core's hot paths, against the targets of issue 2 (see BENCHMARKS.md).

use std::hint::black_box;
use std::time::Duration;

use cdpr_core::control::{ControlConfig, ControlInput, ControlKind, Controller};
use cdpr_core::cycle::{Cycle, CycleConfig, Reading, SetPoint};
use cdpr_core::fk::{FkSettings, forward};
use cdpr_core::kinematics::{inverse, inverse_into};
use cdpr_core::nalgebra::SVector;
use cdpr_core::sensing::TensionSensor;
use cdpr_core::stretch::rest_length;
use cdpr_core::tension::{Choice, DykstraSettings, closed_form, dykstra, exact, improved_closed_form, qp};
use cdpr_core::workspace::{WrenchBox, planar_grid};
use cdpr_core::{PlanarPose, seed};
use criterion::{Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    let robot = seed::robot();
    let pose = seed::circle_pose(1.0);
    let kin = inverse(&robot, &pose).unwrap();
    let a = kin.structure;
    let limits = *robot.limits();
    // A disturbance-sized wrench (2 N, 1 N, 0.05 N m): the control loop's typical case.
    let w = SVector::from([2.0, -1.0, 0.05]);

    // Into caller-owned storage, as a control loop runs it (`inverse` adds one copy of the result).
    let mut out = cdpr_core::Kinematics::zeros();
    c.bench_function("ik_structure_matrix", |b| b.iter(|| inverse_into(&robot, black_box(&pose), &mut out)));
    c.bench_function("ik_structure_matrix_by_value", |b| b.iter(|| inverse(&robot, black_box(&pose))));
    c.bench_function("closed_form", |b| b.iter(|| closed_form(black_box(&a), black_box(&w), &limits)));
    c.bench_function("improved_closed_form", |b| {
        b.iter(|| improved_closed_form(black_box(&a), black_box(&w), &limits))
    });
    c.bench_function("exact_r1_clamped_cf", |b| {
        b.iter(|| exact(black_box(&a), black_box(&w), &limits, Choice::ClampedClosedForm))
    });
    c.bench_function("exact_r1_min_norm", |b| b.iter(|| exact(black_box(&a), black_box(&w), &limits, Choice::MinNorm)));
    let zero = SVector::zeros();
    let settings = DykstraSettings::default();
    c.bench_function("dykstra_min_norm", |b| {
        b.iter(|| dykstra(black_box(&a), black_box(&w), &limits, &zero, &settings))
    });
    let fm = limits.mean();
    c.bench_function("dykstra_towards_mean", |b| {
        b.iter(|| dykstra(black_box(&a), black_box(&w), &limits, &fm, &settings))
    });
    c.bench_function("clarabel_qp_min_norm", |b| b.iter(|| qp(black_box(&a), black_box(&w), &limits, &zero)));
    // Warm start: the previous cycle's estimate, 1 mm and 0.01 rad off (a 1 kHz loop moves far less).
    let guess = pose + SVector::from([0.001, -0.001, 0.01]);
    let fk = FkSettings::default();
    c.bench_function("fk_warm_start", |b| b.iter(|| forward(&robot, black_box(&kin.lengths), black_box(&guess), &fk)));

    // One full hybrid step: IK, structure matrix, tension distribution, stiffness and compliance,
    // force loop, IK at the corrected pose, winch steps.
    let mut controller = Controller::<4>::new(&robot, ControlConfig::new(ControlKind::Hybrid)).unwrap();
    let f0 = exact(&a, &SVector::zeros(), &limits, Choice::ClampedClosedForm).unwrap().tensions;
    let measured = f0 + SVector::from([0.3, -0.2, 0.1, -0.4]);
    let input = ControlInput {
        pose_set: pose,
        wrench_set: SVector::from([0.5, -0.5, 0.0]),
        tensions: Some(measured),
        dt: 1e-3,
        level: cdpr_core::control::TensionLevel::FULL,
    };
    c.bench_function("hybrid_step", |b| b.iter(|| controller.step(&robot, black_box(&input))));

    // One whole control cycle (issue 9: at most 1 us): tension estimate from four load readings,
    // stretch-corrected forward kinematics warm-started at the last estimate, supervision of every
    // cable and servo, the hybrid controller at the led set-point, goal speeds. The readings are those
    // of servos holding the platform a few steps off the set pose, so FK has work to do every cycle.
    let sensor = TensionSensor::nominal(&robot);
    let readings: [Reading; 4] = std::array::from_fn(|i| {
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
        velocity: SVector::from([0.03, 0.04, 0.0]),
        acceleration: SVector::from([0.01, -0.01, 0.0]),
        wrench: SVector::zeros(),
        tension: cdpr_core::control::TensionLevel::FULL,
    };
    let mut cycle = Cycle::new(&robot, CycleConfig::new(ControlKind::Hybrid, 1e-3), sensor, pose).unwrap();
    let mut t = 0.0;
    c.bench_function("cycle_hybrid", |b| {
        b.iter(|| {
            t += 1e-3;
            cycle.step(&robot, t, black_box(&set), black_box(&readings))
        })
    });

    let mut slow = c.benchmark_group("grid");
    slow.sample_size(10).measurement_time(Duration::from_secs(10));
    let required = WrenchBox::symmetric::<PlanarPose>(2.0, 0.0);
    slow.bench_function("wrench_feasible_grid_1000x1000", |b| {
        b.iter(|| planar_grid(&robot, (-0.94, 0.67), (-0.67, 0.85), 1000, 1000, 0.0, black_box(&required)))
    });
    slow.finish();
}

criterion_group! {
    name = core;
    config = Criterion::default().measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    targets = benches
}
criterion_main!(core);
