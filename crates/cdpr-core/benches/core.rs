//! Criterion benchmarks of the core's hot paths, against the targets of issue 2 (see BENCHMARKS.md).

use std::hint::black_box;
use std::time::Duration;

use cdpr_core::fk::{FkSettings, forward};
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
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

    c.bench_function("ik_structure_matrix", |b| b.iter(|| inverse(&robot, black_box(&pose))));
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
