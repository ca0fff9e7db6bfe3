//! Geometry calibration of a planar robot from encoder samples: anchors, drum scales and length offsets
//! by weighted Levenberg-Marquardt (std only; issue 10, item 1).
//!
//! Each [`Sample`] is one resting pose: the servos' step readings, the tension estimate the cables carry
//! there, and, for a printed-sheet target, the pose it was placed at. The model of cable i at a sample:
//!
//! - rest length `l0 = reference_length + o_i + direction (steps - zero_offset) length_per_step (1 + s_i)`,
//!   i.e. [`Winch::length`] with the drum scaled by `1 + s_i` about its zero and shifted by `o_i`;
//! - geometric length `l0 (1 + f / EA)` ([`stretch::geometric_length`](crate::stretch::geometric_length));
//! - residual `(IK_i(pose; anchors) - geometric length) / length_sigma`.
//!
//! The unknowns are every anchor's (x, y), every `s_i` and `o_i`, and the pose of every sample. Priors
//! (weighted rows) hold the anchors near the robot file's, the scales and offsets near 0, and known
//! points near their known poses. The frame must be fixed explicitly ([`Frame`]): anchors, scales and
//! offsets trade against each other, so a calibration is judged by the poses it predicts, not by how
//! well it recovers the anchors.
//!
//! Outliers: a first fit with Huber's loss (threshold [`FitOptions::outlier_sigmas`] on the sample rows,
//! so that one gross error cannot drag every other sample past the threshold), then every sample with a
//! weighted residual above `outlier_sigmas` (length or placement row) is dropped and the fit is repeated
//! once, as plain weighted least squares. Without outliers the first fit is redone as plain least
//! squares from its own solution, so the reported solution and uncertainties are always least squares.

use nalgebra::{Cholesky, DVector, Dyn, SVector, Vector3};

use crate::PlanarRobot;
use crate::fk::{FkSettings, pose_from_encoders};
use crate::kinematics::inverse_unchecked;
use crate::robot::Cable;
use crate::winch::{MAX_STEPS, Winch};

mod error;
mod problem;

pub use error::CalibrationError;

use problem::{Owner, Problem, Solution, normal_equations};

/// One resting pose of the platform, as the servos and the tension estimate see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<const M: usize> {
    /// Multi-turn servo readings, steps, one per cable.
    pub steps: [i32; M],
    /// Tension estimate of every cable at this pose, N (measured or planned); stretches the rest lengths.
    pub tensions: SVector<f64, M>,
    /// The pose (x, y, phi) in m and rad the platform was placed at (a printed-sheet target), if known.
    pub known: Option<SVector<f64, 3>>,
}

/// How the calibration fixes the world frame, which the data alone leave free.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Frame {
    /// The known points' priors fix it; at least three known points must take part in the fit.
    KnownPoints,
    /// The first sample's pose is held at this pose (x, y, phi; m, rad) exactly and is not a parameter
    /// (its `known` pose, if any, is ignored): self-calibration from the homing pose. Other samples'
    /// known poses still add their priors.
    Home(SVector<f64, 3>),
}

/// Settings of [`fit`]: the frame, the standard deviations of the data and priors (SI units), the
/// outlier rule, the hold-out set and the iteration cap.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// How the frame is fixed.
    pub frame: Frame,
    /// Standard deviation of a cable length residual, m. Default 0.05 mm: two 25 um encoder steps
    /// (quantisation, count noise and unmodelled stretch).
    pub length_sigma: f64,
    /// Prior standard deviation of each anchor coordinate about the robot file's, m. Default 5 mm, a
    /// tape-measured frame.
    pub anchor_sigma: f64,
    /// Prior standard deviation of each drum scale s_i about 0 (relative). Default 0.01: a 32 mm drum
    /// measured to about 0.3 mm.
    pub drum_sigma: f64,
    /// Prior standard deviation of each length offset about 0, m. Default 5 mm, homing by eye.
    pub offset_sigma: f64,
    /// Standard deviation of a known point's placement, m. Default 0.5 mm, a pen on a printed mark.
    pub placement_sigma: f64,
    /// Standard deviation of a known point's orientation, rad. Default 0.01 rad (0.6 degrees).
    pub rotation_sigma: f64,
    /// A sample with any weighted residual above this many sigmas after the first fit is rejected.
    /// Default 4.
    pub outlier_sigmas: f64,
    /// Indices of known points left out of the fit; their prediction error is reported.
    pub holdout: Vec<usize>,
    /// Levenberg-Marquardt iteration cap per fit (accepted and rejected steps together). Default 50.
    pub max_iterations: u32,
}

impl FitOptions {
    /// The default settings (see each field) with frame `frame`.
    pub fn new(frame: Frame) -> Self {
        FitOptions {
            frame,
            length_sigma: 5e-5,
            anchor_sigma: 5e-3,
            drum_sigma: 0.01,
            offset_sigma: 5e-3,
            placement_sigma: 5e-4,
            rotation_sigma: 0.01,
            outlier_sigmas: 4.0,
            holdout: Vec::new(),
            max_iterations: 50,
        }
    }
}

impl Default for FitOptions {
    /// [`FitOptions::new`] with [`Frame::KnownPoints`].
    fn default() -> Self {
        FitOptions::new(Frame::KnownPoints)
    }
}

/// What the calibration found and how well determined it is. Cable arrays are indexed by cable.
#[derive(Debug, Clone, PartialEq)]
pub struct Report<const M: usize> {
    /// Root mean square of each cable's length residual over the samples used, m.
    pub residual_rms: [f64; M],
    /// Standard deviation of each fitted anchor's (x, y), m.
    pub anchor_std: [[f64; 2]; M],
    /// Fitted drum scale s_i: the fitted winch pays out `1 + s_i` times the nominal length per step.
    pub drum_scale: [f64; M],
    /// Standard deviation of each drum scale.
    pub drum_scale_std: [f64; M],
    /// Fitted length offset o_i added to each winch's reference length, m.
    pub offset: [f64; M],
    /// Standard deviation of each offset, m.
    pub offset_std: [f64; M],
    /// Condition number of the weighted normal matrix `J^T J` (data and prior rows, SI parameter units)
    /// at the solution: the ratio of its largest to its smallest eigenvalue.
    pub condition: f64,
    /// Sample indices rejected as outliers after the first fit, ascending.
    pub outliers: Vec<usize>,
    /// The outlier threshold on a length residual, m (`outlier_sigmas * length_sigma`).
    pub outlier_threshold_m: f64,
    /// Largest position error (x, y), m, of the held-out known points: forward kinematics of their
    /// encoders on the fitted robot against their known position. `None` without hold-out points.
    pub holdout_error_m: Option<f64>,
    /// Position error of each hold-out point, m, in the order of [`FitOptions::holdout`] (infinite if
    /// forward kinematics fails for it).
    pub holdout_errors_m: Vec<f64>,
    /// Sum of squared weighted residuals over the degrees of freedom (rows minus parameters) of the final
    /// fit: near 1 when the sigmas describe the data. The standard deviations above are not scaled by
    /// it; multiply them by its square root for the posterior estimate.
    pub reduced_chi_square: f64,
    /// Levenberg-Marquardt iterations of the final fit (the least-squares refit after the robust one).
    pub iterations: u32,
    /// True if the final fit met its step or cost tolerance within the iteration cap.
    pub converged: bool,
    /// Samples in the final fit.
    pub samples_used: usize,
}

/// A calibrated robot and its report.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted<const M: usize> {
    /// The robot with the fitted anchors, each drum diameter scaled so that `length_per_step` grows by
    /// `1 + s_i`, and each `reference_length` shifted by `o_i`.
    pub robot: PlanarRobot<M>,
    /// How the fit went.
    pub report: Report<M>,
}

/// The position error (m) at which `robot` places a known point: forward kinematics of the sample's
/// encoders against the pose it was placed at; infinite if forward kinematics fails, `None` for a
/// sample of an unknown pose.
pub fn known_point_error<const M: usize>(robot: &PlanarRobot<M>, sample: &Sample<M>) -> Option<f64> {
    let known = sample.known?;
    Some(match pose_from_encoders(robot, &sample.steps, &sample.tensions, &known, &FkSettings::default()) {
        Ok(r) => (r.pose.fixed_rows::<2>(0) - known.fixed_rows::<2>(0)).norm(),
        Err(_) => f64::INFINITY,
    })
}

/// How well `robot` explains resting samples whose poses are not known: the root mean square over
/// `samples` of forward kinematics' length residual (m), each pose found from its encoders (from its
/// known pose if it has one, else the frame's centre). Four cables on three degrees of freedom
/// over-determine each pose, so a geometry closer to the machine leaves smaller residuals on samples
/// it was not fitted to: the measure by which a calibration is judged against the file it started
/// from. Infinite if forward kinematics fails on a sample.
pub fn consistency_rms<const M: usize>(robot: &PlanarRobot<M>, samples: &[Sample<M>]) -> f64 {
    if samples.is_empty() {
        return 0.0;
    }
    let settings = FkSettings::default();
    let sum: f64 = samples
        .iter()
        .map(|s| {
            let guess = s.known.unwrap_or_else(|| robot.centre_pose());
            match pose_from_encoders(robot, &s.steps, &s.tensions, &guess, &settings) {
                Ok(r) if r.converged || r.residual.is_finite() => r.residual * r.residual,
                _ => f64::INFINITY,
            }
        })
        .sum();
    (sum / samples.len() as f64).sqrt()
}

/// Calibrates `robot`'s anchors, drum scales and length offsets from `samples`.
///
/// Standard deviations come from the inverse of the Gauss-Newton normal matrix at the solution with the
/// stated sigmas (not scaled by the posterior residual variance; see [`Report::reduced_chi_square`]).
pub fn fit<const M: usize>(
    robot: &PlanarRobot<M>,
    samples: &[Sample<M>],
    options: &FitOptions,
) -> Result<Fitted<M>, CalibrationError> {
    check_options(options)?;
    check_samples(robot, samples)?;
    let n = samples.len();
    for &h in &options.holdout {
        if h >= n {
            return Err(CalibrationError::HoldoutIndex { sample: h, samples: n });
        }
        if matches!(options.frame, Frame::Home(_)) && h == 0 {
            return Err(CalibrationError::HomeSample { why: "held out", residual_sigmas: 0.0 });
        }
        if samples[h].known.is_none() {
            return Err(CalibrationError::HoldoutNotKnown { sample: h });
        }
    }
    let used: Vec<usize> = (0..n).filter(|k| !options.holdout.contains(k)).collect();
    check_counts(samples, &used, options)?;
    let start_poses = initial_poses(robot, samples, options)?;
    let mut cable_params = DVector::<f64>::zeros(4 * M);
    for i in 0..M {
        let a = robot.cable(i).anchor;
        cable_params[2 * i] = a.x;
        cable_params[2 * i + 1] = a.y;
    }

    let huber = Some(options.outlier_sigmas);
    let (first, problem) = fit_once(robot, samples, used, options, &cable_params, &start_poses, huber)?;
    let outliers = find_outliers(&first, &problem, options)?;
    let used: Vec<usize> = problem.used.iter().copied().filter(|k| !outliers.contains(k)).collect();
    check_counts(samples, &used, options)?;
    // Restart from the first fit: it is already close, only the rejected samples' pull is gone.
    let mut poses = start_poses;
    for (k, &s) in problem.used.iter().enumerate() {
        poses[s] = problem.pose(&first.params, k);
    }
    let cable_params = first.params.rows(0, 4 * M).into_owned();
    let (solution, problem) = fit_once(robot, samples, used, options, &cable_params, &poses, None)?;
    finish(robot, samples, options, &problem, &solution, outliers)
}

/// The fitted robot and the report from a solution.
fn finish<const M: usize>(
    robot: &PlanarRobot<M>,
    samples: &[Sample<M>],
    options: &FitOptions,
    problem: &Problem<'_, M>,
    solution: &Solution,
    outliers: Vec<usize>,
) -> Result<Fitted<M>, CalibrationError> {
    let p = &solution.params;
    let dim = problem.dim();
    let (normal, _) = normal_equations(&solution.rows, dim, None);
    let eigen = normal.clone().symmetric_eigenvalues();
    let (lo, hi) = eigen.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| (lo.min(e), hi.max(e)));
    let chol = Cholesky::<f64, Dyn>::new(normal).ok_or(CalibrationError::Singular)?;
    if !(lo > 0.0) {
        return Err(CalibrationError::Singular);
    }
    // Only the cable parameters' variances are reported: one solve per column of the identity.
    let std = |j: usize| {
        let mut e = DVector::<f64>::zeros(dim);
        e[j] = 1.0;
        chol.solve(&e)[j].max(0.0).sqrt()
    };

    let cables: Result<[Cable; M], CalibrationError> = (|| {
        let mut cables = *robot.cables();
        for (i, c) in cables.iter_mut().enumerate() {
            c.anchor = Vector3::new(p[2 * i], p[2 * i + 1], c.anchor.z);
            c.winch = adjusted_winch(i, &c.winch, p[2 * M + i], p[3 * M + i])?;
        }
        Ok(cables)
    })();
    let fitted = PlanarRobot::new(cables?).map_err(CalibrationError::FittedRobot)?;

    let mut sums = [0.0f64; M];
    for row in &solution.rows {
        if let Owner::Length { cable, .. } = row.owner {
            sums[cable] += (row.value * options.length_sigma).powi(2);
        }
    }
    let used = problem.used.len();
    let residual_rms = sums.map(|s| (s / used as f64).sqrt());

    // Hold-out indices were checked to be known points.
    let holdout_errors_m: Vec<f64> =
        options.holdout.iter().map(|&h| known_point_error(&fitted, &samples[h]).unwrap_or(f64::INFINITY)).collect();
    let holdout_error_m = holdout_errors_m.iter().copied().reduce(f64::max);

    let rows = solution.rows.len();
    let report = Report {
        residual_rms,
        anchor_std: core::array::from_fn(|i| [std(2 * i), std(2 * i + 1)]),
        drum_scale: core::array::from_fn(|i| p[2 * M + i]),
        drum_scale_std: core::array::from_fn(|i| std(2 * M + i)),
        offset: core::array::from_fn(|i| p[3 * M + i]),
        offset_std: core::array::from_fn(|i| std(3 * M + i)),
        condition: hi / lo,
        outliers,
        outlier_threshold_m: options.outlier_sigmas * options.length_sigma,
        holdout_error_m,
        holdout_errors_m,
        reduced_chi_square: problem::cost_of(&solution.rows) / (rows.saturating_sub(dim)).max(1) as f64,
        iterations: solution.iterations,
        converged: solution.converged,
        samples_used: used,
    };
    Ok(Fitted { robot: fitted, report })
}

/// `winch` with its length per step scaled by `1 + scale` (through the drum diameter, the one winch
/// dimension a calibration can stand for) and its reference length shifted by `offset` (m).
fn adjusted_winch(cable: usize, winch: &Winch, scale: f64, offset: f64) -> Result<Winch, CalibrationError> {
    use core::f64::consts::PI;
    let lead = winch.pitch / (2.0 * PI);
    let turn = winch.length_per_rev() * (1.0 + scale) / (2.0 * PI);
    // length_per_rev = 2 pi sqrt(r^2 + lead^2) with r = (drum + cable) / 2, solved for the drum.
    let r2 = turn * turn - lead * lead;
    let drum = 2.0 * r2.max(0.0).sqrt() - winch.cable_diameter;
    if !(r2 > 0.0 && drum > 0.0) {
        return Err(CalibrationError::FittedRobot(crate::error::ModelError::NotPositive {
            cable: Some(cable),
            field: "drum_diameter",
            value: drum * 1e3,
            unit: "mm",
        }));
    }
    Ok(Winch { drum_diameter: drum, reference_length: winch.reference_length + offset, ..*winch })
}

fn check_options(o: &FitOptions) -> Result<(), CalibrationError> {
    for (name, value) in [
        ("length_sigma", o.length_sigma),
        ("anchor_sigma", o.anchor_sigma),
        ("drum_sigma", o.drum_sigma),
        ("offset_sigma", o.offset_sigma),
        ("placement_sigma", o.placement_sigma),
        ("rotation_sigma", o.rotation_sigma),
        ("outlier_sigmas", o.outlier_sigmas),
    ] {
        if !(value > 0.0 && value.is_finite()) {
            return Err(CalibrationError::BadOption { name, value });
        }
    }
    if let Frame::Home(pose) = o.frame {
        if !pose.iter().all(|v| v.is_finite()) {
            return Err(CalibrationError::NotFinite { sample: None, what: "home pose" });
        }
    }
    Ok(())
}

fn check_samples<const M: usize>(robot: &PlanarRobot<M>, samples: &[Sample<M>]) -> Result<(), CalibrationError> {
    for (k, s) in samples.iter().enumerate() {
        if !s.tensions.iter().all(|v| v.is_finite()) {
            return Err(CalibrationError::NotFinite { sample: Some(k), what: "tensions" });
        }
        if let Some(known) = s.known {
            if !known.iter().all(|v| v.is_finite()) {
                return Err(CalibrationError::NotFinite { sample: Some(k), what: "known pose" });
            }
        }
        for i in 0..M {
            let c = robot.cable(i);
            let length = c.winch.length(s.steps[i]);
            if s.steps[i].abs() > MAX_STEPS || !(length >= c.length_min && length <= c.length_max) {
                return Err(CalibrationError::StepsOutOfRange { sample: k, cable: i, steps: s.steps[i], length });
            }
        }
    }
    Ok(())
}

/// Enough samples for the cable parameters, and enough known points for the known-points frame.
fn check_counts<const M: usize>(
    samples: &[Sample<M>],
    used: &[usize],
    options: &FitOptions,
) -> Result<(), CalibrationError> {
    // Each sample has M - 3 lengths beyond what its own pose takes; together they must cover 4 M.
    let needed = (4 * M).div_ceil(M.saturating_sub(3).max(1));
    if used.len() < needed {
        return Err(CalibrationError::TooFewSamples { used: used.len(), needed });
    }
    if options.frame == Frame::KnownPoints {
        let known = used.iter().filter(|&&k| samples[k].known.is_some()).count();
        if known < 3 {
            return Err(CalibrationError::TooFewKnownPoints { known, needed: 3 });
        }
    }
    Ok(())
}

/// A starting pose for every sample: the known pose, the home pose, or forward kinematics of its
/// encoders on the nominal robot (from the frame centre, else the previous sample's pose, else a 5 x 5
/// grid over the frame: from a far guess FK can stall in a local minimum).
fn initial_poses<const M: usize>(
    robot: &PlanarRobot<M>,
    samples: &[Sample<M>],
    options: &FitOptions,
) -> Result<Vec<SVector<f64, 3>>, CalibrationError> {
    let settings = FkSettings::default();
    let mut poses: Vec<SVector<f64, 3>> = Vec::with_capacity(samples.len());
    for (k, s) in samples.iter().enumerate() {
        let pose = match (options.frame, s.known) {
            (Frame::Home(home), _) if k == 0 => home,
            (_, Some(known)) => known,
            _ => {
                let mut guesses = vec![robot.centre_pose()];
                guesses.extend(poses.last().copied());
                let (lo, hi) = (robot.frame_min(), robot.frame_max());
                for i in 0..25 {
                    let (u, v) = ((i % 5) as f64 / 4.0, (i / 5) as f64 / 4.0);
                    guesses.push(SVector::from([
                        lo.x + (hi.x - lo.x) * (0.1 + 0.8 * u),
                        lo.y + (hi.y - lo.y) * (0.1 + 0.8 * v),
                        0.0,
                    ]));
                }
                guesses
                    .iter()
                    .find_map(|g| {
                        pose_from_encoders(robot, &s.steps, &s.tensions, g, &settings)
                            .ok()
                            .filter(|r| r.converged)
                            .map(|r| r.pose)
                    })
                    .ok_or(CalibrationError::InitialPose { sample: k })?
            }
        };
        poses.push(pose);
    }
    Ok(poses)
}

/// One weighted Levenberg-Marquardt fit over the samples `used` (with Huber's loss if `huber` is set).
fn fit_once<'a, const M: usize>(
    robot: &'a PlanarRobot<M>,
    samples: &'a [Sample<M>],
    used: Vec<usize>,
    options: &'a FitOptions,
    cable_params: &DVector<f64>,
    poses: &[SVector<f64, 3>],
    huber: Option<f64>,
) -> Result<(Solution, Problem<'a, M>), CalibrationError> {
    let home = match options.frame {
        Frame::Home(h) => Some(h),
        Frame::KnownPoints => None,
    };
    let mut next = 4 * M;
    let pose_cols: Vec<Option<usize>> = used
        .iter()
        .map(|&s| {
            if home.is_some() && s == 0 {
                None
            } else {
                next += 3;
                Some(next - 3)
            }
        })
        .collect();
    let problem = Problem { robot, samples, used, pose_cols, home, options };
    let mut start = DVector::<f64>::zeros(problem.dim());
    start.rows_mut(0, 4 * M).copy_from(cable_params);
    for (k, &s) in problem.used.iter().enumerate() {
        if let Some(c) = problem.pose_cols[k] {
            start.rows_mut(c, 3).copy_from(&poses[s]);
        }
    }
    let solution = problem.solve(start, huber).map_err(|e| match e {
        Some(sample) => {
            let pose = poses[sample];
            match inverse_unchecked(robot, &pose) {
                Err(source) => CalibrationError::Kinematics { sample, source },
                // The rows failed with the fitted anchors, not the nominal ones.
                Ok(_) => CalibrationError::Singular,
            }
        }
        // The starting anchors are the robot's own or an accepted step's, so they make a valid robot.
        None => CalibrationError::Singular,
    })?;
    Ok((solution, problem))
}

/// Samples whose largest weighted residual (length or placement row) exceeds `outlier_sigmas`.
fn find_outliers<const M: usize>(
    solution: &Solution,
    problem: &Problem<'_, M>,
    options: &FitOptions,
) -> Result<Vec<usize>, CalibrationError> {
    let mut worst = vec![0.0f64; problem.samples.len()];
    for row in &solution.rows {
        if let Owner::Length { sample, .. } | Owner::Placement { sample } = row.owner {
            worst[sample] = worst[sample].max(row.value.abs());
        }
    }
    let outliers: Vec<usize> =
        problem.used.iter().copied().filter(|&s| !(worst[s] <= options.outlier_sigmas)).collect();
    if matches!(options.frame, Frame::Home(_)) && outliers.first() == Some(&0) {
        return Err(CalibrationError::HomeSample { why: "rejected as an outlier", residual_sigmas: worst[0] });
    }
    Ok(outliers)
}

#[cfg(test)]
mod tests;
