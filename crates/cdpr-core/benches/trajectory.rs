//! Criterion benchmarks of the trajectory module: per-cycle sampling (the control loop's cost) and the
//! one-off planning steps (motor speed cap, SVG reading).

use std::hint::black_box;
use std::time::Duration;

use cdpr_core::nalgebra::SVector;
use cdpr_core::seed;
use cdpr_core::trajectory::svg::{SvgOptions, parse_path};
use cdpr_core::trajectory::{Circle, MotionLimits, OwnedPolyline, Path, ProfileKind, Trajectory, motor_speed_cap};
use criterion::{Criterion, criterion_group, criterion_main};

fn benches(c: &mut Criterion) {
    let robot = seed::robot();
    let limits = MotionLimits { speed: 0.1, acceleration: 0.5, jerk: 5.0 };
    let circle: Trajectory<Circle, 3> = Trajectory::new(Circle::seed(), ProfileKind::SCurve, &limits).unwrap();
    let t_mid = 0.37 * circle.duration();
    // One set-point: what the control loop pays each cycle.
    c.bench_function("traj_sample_circle_scurve", |b| b.iter(|| circle.sample(black_box(t_mid))));
    // A 1000-vertex polyline (the flattened circle): binary search plus interpolation.
    let xy: Vec<[f64; 2]> = (0..=1000)
        .map(|k| {
            let p: SVector<f64, 3> = Circle::seed().pose(Path::<3>::length(&Circle::seed()) * k as f64 / 1000.0);
            [p[0], p[1]]
        })
        .collect();
    let poly = Trajectory::new(OwnedPolyline::planar_pose(&xy, 0.0).unwrap(), ProfileKind::SCurve, &limits).unwrap();
    c.bench_function("traj_sample_polyline_1000", |b| b.iter(|| poly.sample(black_box(t_mid))));
    // The whole lap at 1 kHz (about 24 000 samples).
    c.bench_function("traj_sampler_circle_1khz", |b| {
        b.iter(|| circle.sampler(black_box(1e-3)).unwrap().fold(0.0, |acc, s| acc + s.pose[0]))
    });

    let mut slow = c.benchmark_group("planning");
    slow.sample_size(20);
    // Planning: about 2200 IK evaluations along the 2.2 m circle.
    slow.bench_function("motor_speed_cap_seed_circle", |b| {
        b.iter(|| motor_speed_cap(&robot, black_box(&Circle::seed()), &SVector::repeat(0.08)))
    });
    let svg = "M 225 -110 A 350 350 0 0 1 -475 -110 A 350 350 0 0 1 225 -110 \
               C 225 0 100 100 0 100 S -200 0 -200 -100 Q -100 -300 0 -200 T 225 -110 Z";
    slow.bench_function("svg_parse_arcs_and_curves", |b| b.iter(|| parse_path(black_box(svg), &SvgOptions::default())));
    slow.finish();
}

criterion_group! {
    name = trajectory;
    config = Criterion::default().measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    targets = benches
}
criterion_main!(trajectory);
