//! Criterion benchmark of the geometry calibration: 9 sheet points and 50 free poses on the seed robot
//! (issue 10 target: at most 50 ms per fit).

use std::hint::black_box;

use cdpr_core::calibration::{FitOptions, Frame, Sample, fit};
use cdpr_core::kinematics::inverse;
use cdpr_core::nalgebra::SVector;
use cdpr_core::seed;
use cdpr_core::stretch::rest_length;
use criterion::{Criterion, criterion_group, criterion_main};

/// Samples of the nominal seed robot with anchors 2 mm off (what the fit has to find) and a
/// deterministic +-1 step of count noise.
fn samples() -> Vec<Sample<4>> {
    let mut cables = *seed::robot().cables();
    for (i, c) in cables.iter_mut().enumerate() {
        let a = 1.7 * i as f64;
        c.anchor.x += 2e-3 * a.cos();
        c.anchor.y += 2e-3 * a.sin();
    }
    let truth = cdpr_core::SeedRobot::new(cables).unwrap();
    let (cx, cy) = (seed::CIRCLE_CENTRE[0], seed::CIRCLE_CENTRE[1]);
    let mut poses: Vec<(SVector<f64, 3>, bool)> = Vec::new();
    for j in -1..=1 {
        for i in -1..=1 {
            poses.push((SVector::from([cx + 0.32 * i as f64, cy + 0.32 * j as f64, 0.0]), true));
        }
    }
    for k in 0..50 {
        let (r, a) = (0.4 * ((k as f64 + 0.5) / 50.0).sqrt(), 2.4 * k as f64);
        poses.push((SVector::from([cx + r * a.cos(), cy + r * a.sin(), 0.1 * (0.7 * k as f64).sin()]), false));
    }
    poses
        .iter()
        .enumerate()
        .map(|(k, (p, known))| {
            let l = inverse(&truth, p).unwrap().lengths;
            let steps = core::array::from_fn(|i| {
                let w = &truth.cable(i).winch;
                w.steps(i, rest_length(l[i], 5.0, 10_000.0)).unwrap() + ((k + i) % 3) as i32 - 1
            });
            Sample { steps, tensions: SVector::repeat(5.0), known: known.then_some(*p) }
        })
        .collect()
}

fn benches(c: &mut Criterion) {
    let robot = seed::robot();
    let samples = samples();
    let options = FitOptions::new(Frame::KnownPoints);
    let mut group = c.benchmark_group("calibration");
    group.sample_size(20);
    group.bench_function("fit_9_sheet_50_free", |b| b.iter(|| fit(&robot, black_box(&samples), &options).unwrap()));
    group.finish();
}

criterion_group!(calibration, benches);
criterion_main!(calibration);
