//! Calibration on synthetic data from a "true" robot: the seed robot with anchors moved 2 mm in random
//! directions and drums 0.2 % large in common plus +-0.1 % each; steps from the true robot's inverse
//! kinematics through the true winch, with 1 step of count noise. Calibrations are judged by the poses
//! they predict on the seed circle, never by anchor recovery (anchors trade against scales and offsets).

use super::*;
use crate::fk::{FkSettings, pose_from_encoders};
use crate::kinematics::inverse;
use crate::seed;
use crate::stretch::rest_length;

/// A tiny deterministic generator (Knuth's MMIX LCG), so the data are the same on every machine.
struct Lcg(u64);

impl Lcg {
    /// Uniform in [0, 1).
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [-1, 1).
    fn signed(&mut self) -> f64 {
        2.0 * self.next() - 1.0
    }

    /// A vector of length `len` in a uniformly random direction.
    fn direction(&mut self, len: f64) -> (f64, f64) {
        let a = 2.0 * core::f64::consts::PI * self.next();
        (len * a.cos(), len * a.sin())
    }
}

/// The pre-tension every sample carries, N (a planned tension the model stretches by).
const TENSION: f64 = 5.0;

fn true_robot(rng: &mut Lcg) -> PlanarRobot<4> {
    let mut cables = *seed::robot().cables();
    for (i, c) in cables.iter_mut().enumerate() {
        let (dx, dy) = rng.direction(2e-3);
        c.anchor.x += dx;
        c.anchor.y += dy;
        let scale = 0.002 + 0.001 * rng.signed();
        c.winch = adjusted_winch(i, &c.winch, scale, 0.0).unwrap();
    }
    PlanarRobot::new(cables).unwrap()
}

/// Encoder readings of `robot` at `pose` under `TENSION`, rounded, plus `noise` steps of count noise.
fn steps_at(robot: &PlanarRobot<4>, pose: &SVector<f64, 3>, rng: Option<&mut Lcg>) -> [i32; 4] {
    let k = inverse(robot, pose).unwrap();
    let mut steps: [i32; 4] = core::array::from_fn(|i| {
        robot.cable(i).winch.steps(i, rest_length(k.lengths[i], TENSION, robot.cable(i).ea)).unwrap()
    });
    if let Some(rng) = rng {
        for s in steps.iter_mut() {
            // Count noise: -1, 0 or +1 step.
            *s += (rng.next() * 3.0).floor() as i32 - 1;
        }
    }
    steps
}

fn sample(steps: [i32; 4], known: Option<SVector<f64, 3>>) -> Sample<4> {
    Sample { steps, tensions: SVector::repeat(TENSION), known }
}

/// `count` free poses spread over a disc of 400 mm radius about the seed circle's centre, |phi| < 0.1.
fn free_poses(rng: &mut Lcg, count: usize) -> Vec<SVector<f64, 3>> {
    (0..count)
        .map(|_| {
            let r = 0.4 * rng.next().sqrt();
            let (dx, dy) = rng.direction(r);
            SVector::from([seed::CIRCLE_CENTRE[0] + dx, seed::CIRCLE_CENTRE[1] + dy, 0.1 * rng.signed()])
        })
        .collect()
}

/// The 3 x 3 sheet grid spanning 640 mm about the circle's centre, phi = 0.
fn grid() -> Vec<SVector<f64, 3>> {
    let mut g = Vec::new();
    for j in -1..=1 {
        for i in -1..=1 {
            g.push(SVector::from([
                seed::CIRCLE_CENTRE[0] + 0.32 * i as f64,
                seed::CIRCLE_CENTRE[1] + 0.32 * j as f64,
                0.0,
            ]));
        }
    }
    g
}

/// Sheet points as placed: 0.3 mm off in a random direction and up to 3 mrad turned.
fn sheet_samples(truth: &PlanarRobot<4>, rng: &mut Lcg) -> Vec<Sample<4>> {
    grid()
        .iter()
        .map(|p| {
            let steps = steps_at(truth, p, Some(rng));
            let (dx, dy) = rng.direction(3e-4);
            sample(steps, Some(p + SVector::from([dx, dy, 0.003 * rng.signed()])))
        })
        .collect()
}

/// Position errors, m, at 72 poses of the seed circle: FK on `model` of the true robot's encoder
/// readings against the true pose. Returns (max, median).
fn circle_errors(truth: &PlanarRobot<4>, model: &PlanarRobot<4>) -> (f64, f64) {
    let settings = FkSettings::default();
    let mut errors: Vec<f64> = (0..72)
        .map(|k| {
            let pose = seed::circle_pose(f64::to_radians(5.0 * k as f64));
            let steps = steps_at(truth, &pose, None);
            let r = pose_from_encoders(model, &steps, &SVector::repeat(TENSION), &pose, &settings).unwrap();
            assert!(r.converged);
            (r.pose.fixed_rows::<2>(0) - pose.fixed_rows::<2>(0)).norm()
        })
        .collect();
    errors.sort_by(f64::total_cmp);
    (errors[71], 0.5 * (errors[35] + errors[36]))
}

fn sheet_problem(seed_value: u64) -> (PlanarRobot<4>, Vec<Sample<4>>) {
    let mut rng = Lcg(seed_value);
    let truth = true_robot(&mut rng);
    let mut samples = sheet_samples(&truth, &mut rng);
    for p in free_poses(&mut rng, 50) {
        samples.push(sample(steps_at(&truth, &p, Some(&mut rng)), None));
    }
    (truth, samples)
}

#[test]
fn sheet_calibration_predicts_the_circle_within_0_8_mm() {
    // Five data sets, so that one lucky draw cannot pass the test.
    for seed_value in 1..=5 {
        sheet_calibration_on(seed_value);
    }
}

fn sheet_calibration_on(seed_value: u64) {
    let (truth, samples) = sheet_problem(seed_value);
    let nominal = seed::robot();
    let fitted = fit(&nominal, &samples, &FitOptions::new(Frame::KnownPoints)).unwrap();
    let (before, before_median) = circle_errors(&truth, &nominal);
    let (after, after_median) = circle_errors(&truth, &fitted.robot);
    eprintln!(
        "sheet {seed_value}: before max {:.3} median {:.3} mm, after max {:.3} median {:.3} mm; {:?}",
        before * 1e3,
        before_median * 1e3,
        after * 1e3,
        after_median * 1e3,
        fitted.report
    );
    let r = &fitted.report;
    assert!(r.converged && r.outliers.is_empty() && r.samples_used == 59);
    // Issue 10: below 0.8 mm over the circle and at least 3x better than the uncalibrated model.
    assert!(after < 0.8e-3, "max error after calibration {:.3} mm", after * 1e3);
    assert!(before > 3.0 * after, "before {:.3} mm, after {:.3} mm", before * 1e3, after * 1e3);
    // The residuals are the encoder noise (1 step of 24.7 um plus rounding: ~22 um rms), not model error.
    assert!(r.residual_rms.iter().all(|&e| e < 40e-6), "{:?}", r.residual_rms);
    // The fitted winch pays out 1 + s_i times the nominal length per step (to f64 rounding).
    for i in 0..4 {
        let ratio = fitted.robot.cable(i).winch.length_per_step() / nominal.cable(i).winch.length_per_step();
        assert!((ratio - 1.0 - r.drum_scale[i]).abs() < 1e-12);
        // and its reference length is the nominal one plus the offset (to f64 rounding of 1 m).
        let shift = fitted.robot.cable(i).winch.reference_length - nominal.cable(i).winch.reference_length;
        assert!((shift - r.offset[i]).abs() < 1e-15);
    }
}

#[test]
fn home_self_calibration_improves_the_circle_1_8_fold() {
    for seed_value in 1..=5 {
        home_calibration_on(seed_value);
    }
}

fn home_calibration_on(seed_value: u64) {
    let mut rng = Lcg(seed_value);
    let truth = true_robot(&mut rng);
    let home = SVector::from([seed::CIRCLE_CENTRE[0], seed::CIRCLE_CENTRE[1], 0.0]);
    let mut samples = vec![sample(steps_at(&truth, &home, Some(&mut rng)), None)];
    for p in free_poses(&mut rng, 50) {
        samples.push(sample(steps_at(&truth, &p, Some(&mut rng)), None));
    }
    let nominal = seed::robot();
    let fitted = fit(&nominal, &samples, &FitOptions::new(Frame::Home(home))).unwrap();
    let (before, before_median) = circle_errors(&truth, &nominal);
    let (after, after_median) = circle_errors(&truth, &fitted.robot);
    eprintln!(
        "home {seed_value}: before max {:.3} median {:.3} mm, after max {:.3} median {:.3} mm; {:?}",
        before * 1e3,
        before_median * 1e3,
        after * 1e3,
        after_median * 1e3,
        fitted.report
    );
    assert!(fitted.report.converged && fitted.report.samples_used == 51);
    assert!(before > 1.8 * after, "before {:.3} mm, after {:.3} mm", before * 1e3, after * 1e3);
}

#[test]
fn an_outlier_sample_is_rejected_and_named() {
    let (truth, mut samples) = sheet_problem(3);
    // One cable's count off by 400 steps (about 10 mm): a skipped encoder turn-count.
    samples[20].steps[2] += 400;
    let fitted = fit(&seed::robot(), &samples, &FitOptions::default()).unwrap();
    assert_eq!(fitted.report.outliers, vec![20]);
    assert_eq!(fitted.report.samples_used, 58);
    assert!((fitted.report.outlier_threshold_m - 4.0 * 5e-5).abs() < 1e-15);
    // Without it the calibration is as good as with clean data.
    assert!(circle_errors(&truth, &fitted.robot).0 < 0.8e-3);
}

#[test]
fn a_held_out_point_is_predicted_within_a_millimetre() {
    let (truth, samples) = sheet_problem(4);
    // The grid's centre point.
    let options = FitOptions { holdout: vec![4], ..FitOptions::default() };
    let fitted = fit(&seed::robot(), &samples, &options).unwrap();
    let r = &fitted.report;
    assert_eq!(r.samples_used, 58);
    assert_eq!(r.holdout_errors_m.len(), 1);
    let e = r.holdout_error_m.unwrap();
    // Its own placement error is 0.3 mm, so the prediction cannot be judged closer than that; the model
    // error adds at most what the circle test allows.
    eprintln!("hold-out error {:.3} mm", e * 1e3);
    assert!(e < 0.3e-3 + 0.8e-3, "{:.3} mm", e * 1e3);
    // And the fit without it still predicts the circle.
    assert!(circle_errors(&truth, &fitted.robot).0 < 0.8e-3);
}

#[test]
fn bad_inputs_are_typed_errors() {
    let (_, samples) = sheet_problem(5);
    let robot = seed::robot();
    let options = FitOptions::default();
    assert!(matches!(
        fit(&robot, &samples[..10], &options),
        Err(CalibrationError::TooFewSamples { used: 10, needed: 16 })
    ));
    // Only two sheet points left with the known-points frame.
    let few_known = &samples[7..];
    assert!(matches!(
        fit(&robot, few_known, &options),
        Err(CalibrationError::TooFewKnownPoints { known: 2, needed: 3 })
    ));
    let mut bad = samples.clone();
    bad[12].tensions[1] = f64::NAN;
    let e = fit(&robot, &bad, &options).unwrap_err();
    assert_eq!(e, CalibrationError::NotFinite { sample: Some(12), what: "tensions" });
    assert!(e.to_string().contains("sample index 12"), "{e}");
    let mut bad = samples.clone();
    bad[3].known = Some(SVector::from([0.0, f64::INFINITY, 0.0]));
    assert!(matches!(fit(&robot, &bad, &options), Err(CalibrationError::NotFinite { sample: Some(3), .. })));
    let mut bad = samples.clone();
    bad[30].steps[3] = 40_000;
    assert!(matches!(
        fit(&robot, &bad, &options),
        Err(CalibrationError::StepsOutOfRange { sample: 30, cable: 3, steps: 40_000, .. })
    ));
    let mut bad = samples.clone();
    bad[31].steps[0] = -32_700; // within the register, but a rest length below length_min
    assert!(matches!(fit(&robot, &bad, &options), Err(CalibrationError::StepsOutOfRange { sample: 31, .. })));
    let mut o = options.clone();
    o.length_sigma = 0.0;
    assert!(matches!(fit(&robot, &samples, &o), Err(CalibrationError::BadOption { name: "length_sigma", .. })));
    let mut o = options.clone();
    o.holdout = vec![100];
    assert!(matches!(fit(&robot, &samples, &o), Err(CalibrationError::HoldoutIndex { sample: 100, samples: 59 })));
    o.holdout = vec![40];
    assert!(matches!(fit(&robot, &samples, &o), Err(CalibrationError::HoldoutNotKnown { sample: 40 })));
    let home = FitOptions { holdout: vec![0], ..FitOptions::new(Frame::Home(SVector::zeros())) };
    assert!(matches!(fit(&robot, &samples, &home), Err(CalibrationError::HomeSample { .. })));
    let nan_home = FitOptions::new(Frame::Home(SVector::from([f64::NAN, 0.0, 0.0])));
    assert!(matches!(fit(&robot, &samples, &nan_home), Err(CalibrationError::NotFinite { sample: None, .. })));
    // A drum scale of -100 % leaves no drum: the fitted robot cannot be built.
    assert!(matches!(adjusted_winch(0, &seed::WINCH, -1.0, 0.0), Err(CalibrationError::FittedRobot(_))));
}

#[test]
fn jacobian_rows_match_finite_differences() {
    let (_, samples) = sheet_problem(6);
    let robot = seed::robot();
    let options = FitOptions::new(Frame::Home(SVector::from([-0.1, -0.1, 0.0])));
    let used: Vec<usize> = (0..20).collect();
    let pose_cols = (0..20).map(|k| if k == 0 { None } else { Some(16 + 3 * (k - 1)) }).collect();
    let problem =
        Problem { robot: &robot, samples: &samples, used, pose_cols, home: Some(SVector::zeros()), options: &options };
    let mut p = DVector::<f64>::zeros(problem.dim());
    for i in 0..4 {
        p[2 * i] = robot.cable(i).anchor.x + 1e-3;
        p[2 * i + 1] = robot.cable(i).anchor.y - 1e-3;
        p[8 + i] = 0.002;
        p[12 + i] = 1e-3;
    }
    // Poses near the samples' own (forward kinematics on the nominal robot), so that the residuals and
    // the cost stay small enough for finite differences to resolve.
    let start = initial_poses(&robot, &samples, &FitOptions::default()).unwrap();
    for k in 1..20 {
        p.rows_mut(16 + 3 * (k - 1), 3).copy_from(&(start[k] + SVector::from([2e-4, -1e-4, 3e-3])));
    }
    let (normal, gradient) = normal_equations(&problem.rows(&p).unwrap(), problem.dim(), None);
    // J^T r is half the gradient of the cost: compare it with central differences of the cost.
    let h = 1e-7;
    for j in 0..problem.dim() {
        let mut e = DVector::<f64>::zeros(problem.dim());
        e[j] = h;
        let up = problem::cost_of(&problem.rows(&(&p + &e)).unwrap());
        let down = problem::cost_of(&problem.rows(&(&p - &e)).unwrap());
        let fd = (up - down) / (4.0 * h);
        // Central differences with residuals of a few sigma: h^2 truncation and the cost's rounding over
        // 2h both stay well below 1e-5 of the gradient's scale.
        let tol = 1e-5 * (gradient[j].abs() + normal[(j, j)].sqrt());
        assert!((fd - gradient[j]).abs() < tol, "parameter {j}: {fd} vs {}", gradient[j]);
    }
}

#[test]
fn consistency_judges_a_geometry_on_samples_whose_poses_are_unknown() {
    let mut rng = Lcg(77);
    let truth = true_robot(&mut rng);
    let samples: Vec<Sample<4>> =
        free_poses(&mut rng, 30).iter().map(|p| sample(steps_at(&truth, p, Some(&mut rng)), None)).collect();
    let exact = consistency_rms(&truth, &samples);
    let nominal = consistency_rms(&seed::robot(), &samples);
    // The true geometry leaves only the count noise: +-1 step (25 um of cable) on each of four cables,
    // some 20 um of residual. The nominal file, 2 mm off at every anchor and 0.2 % off on the drums,
    // cannot explain the four lengths at once: a residual of a millimetre's order, well above it.
    eprintln!("consistency: true {:.1} um, nominal {:.1} um", exact * 1e6, nominal * 1e6);
    assert!(exact < 3e-5, "true geometry: {:.1} um", exact * 1e6);
    assert!(nominal > 10.0 * exact, "nominal {:.1} um against true {:.1} um", nominal * 1e6, exact * 1e6);
    assert_eq!(consistency_rms(&truth, &[]), 0.0);
}
