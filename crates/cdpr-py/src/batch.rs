//! The batch algorithms behind the Python methods: plain Rust, generic over the motion pattern and
//! the cable count, no Python types. Inputs are row-major `f64` slices (one pose, one set of lengths
//! ... per row); outputs are one value per row, computed in parallel by [`map_rows`]. A failing row
//! comes back as `(row index, CoreError)`.

use cdpr_core::fk::{self, FkSettings};
use cdpr_core::kinematics::{self, Kinematics};
use cdpr_core::platform::Platform;
use cdpr_core::stiffness;
use cdpr_core::tension::{self, Choice, DykstraSettings, Infeasibility, Method, TensionResult, TensionStatus};
use cdpr_core::workspace::{self, WrenchBox};
use cdpr_core::{CoreError, MotionPattern, Robot};
use nalgebra::SVector;

use crate::parallel::{MIN_ROWS_PER_THREAD, Rows, map_chunks, map_rows};

/// A failed row: its flat index and the core's error.
pub type RowError = (usize, CoreError);

fn row<const W: usize>(data: &[f64], i: usize) -> SVector<f64, W> {
    SVector::from_column_slice(&data[i * W..(i + 1) * W])
}

/// An input that is either one row shared by every pose or one row per pose.
#[derive(Debug, Clone, Copy)]
pub enum PerPose<'a> {
    /// No value given: zeros (a wrench) or the method's default.
    None,
    /// One row for all poses.
    Shared(&'a [f64]),
    /// One row per pose, row-major.
    Each(&'a [f64]),
}

impl PerPose<'_> {
    fn get<const W: usize>(&self, i: usize) -> Option<SVector<f64, W>> {
        match self {
            PerPose::None => None,
            PerPose::Shared(d) => Some(SVector::from_column_slice(&d[..W])),
            PerPose::Each(d) => Some(row::<W>(d, i)),
        }
    }
}

/// Cable lengths, m, `M` per pose.
pub fn inverse_kinematics<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    poses: &[f64],
) -> Result<Vec<f64>, RowError> {
    let mut out = vec![[0.0; M]; poses.len() / N];
    map_rows(&mut out, MIN_ROWS_PER_THREAD, |i, r| {
        // The lengths alone, with the same checks as `inverse`: no unit vectors, arms or structure
        // matrix (for 8 cables in space a kilobyte a pose, half the time).
        let l = kinematics::lengths(robot, &row::<N>(poses, i))?;
        r.copy_from_slice(l.as_slice());
        Ok(())
    })?;
    Ok(out.into_flattened())
}

/// Structure matrices A = C^T, `N x M` row-major per pose.
pub fn structure_matrix<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    poses: &[f64],
) -> Result<Vec<f64>, RowError> {
    let mut out = vec![[[0.0; M]; N]; poses.len() / N];
    map_rows(&mut out, MIN_ROWS_PER_THREAD, |i, r| {
        let k = kinematics::inverse(robot, &row::<N>(poses, i))?;
        for (rr, line) in r.iter_mut().enumerate() {
            for (c, v) in line.iter_mut().enumerate() {
                *v = k.structure[(rr, c)];
            }
        }
        Ok(())
    })?;
    Ok(out.into_flattened().into_flattened())
}

/// Cable speeds dL/dt, m/s, for pose rates (`-A^T T(x) x'`).
pub fn cable_speeds<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    poses: &[f64],
    rates: PerPose<'_>,
) -> Result<Vec<f64>, RowError> {
    let mut out = vec![[0.0; M]; poses.len() / N];
    map_rows(&mut out, MIN_ROWS_PER_THREAD, |i, r| {
        let k = kinematics::inverse(robot, &row::<N>(poses, i))?;
        let v = k.cable_speeds::<P>(&rates.get::<N>(i).unwrap_or_else(SVector::zeros));
        r.copy_from_slice(v.as_slice());
        Ok(())
    })?;
    Ok(out.into_flattened())
}

/// One forward-kinematics result.
#[derive(Debug, Clone, Copy)]
pub struct FkRow<const N: usize> {
    pub pose: [f64; N],
    pub residual: f64,
    pub iterations: u32,
    pub converged: bool,
}

/// Forward kinematics per row of lengths. The guess is per row, shared, or the frame centre; with
/// `warm_start` every row after the first starts from the previous row's answer (one thread).
pub fn forward_kinematics<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    lengths: &[f64],
    guess: PerPose<'_>,
    warm_start: bool,
    settings: &FkSettings,
) -> Result<Vec<FkRow<N>>, RowError> {
    let n = lengths.len() / M;
    let empty = FkRow { pose: [0.0; N], residual: 0.0, iterations: 0, converged: false };
    let mut out = vec![empty; n];
    let solve = |i: usize, g: SVector<f64, N>, r: &mut FkRow<N>| -> Result<(), CoreError> {
        let res = fk::forward(robot, &row::<M>(lengths, i), &g, settings)?;
        r.pose.copy_from_slice(res.pose.as_slice());
        r.residual = res.residual;
        r.iterations = res.iterations;
        r.converged = res.converged;
        Ok(())
    };
    if warm_start {
        let mut g = guess.get::<N>(0).unwrap_or_else(|| robot.centre_pose());
        for (i, r) in out.iter_mut().enumerate() {
            solve(i, g, r).map_err(|e| (i, e))?;
            g = SVector::from(r.pose);
        }
    } else {
        // FK costs about 50 times an IK, so smaller chunks already pay for a thread.
        map_rows(&mut out, MIN_ROWS_PER_THREAD / 32, |i, r| {
            solve(i, guess.get::<N>(i).unwrap_or_else(|| robot.centre_pose()), r)
        })?;
    }
    Ok(out)
}

/// The reference tensions of Dykstra's method and the QP.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// The method's default: the mean tension for Dykstra, zero (minimum norm) for the QP.
    Default,
    /// The mean tension (f_min + f_max) / 2 of every cable.
    Mean,
    /// Zero: minimum-norm tensions.
    Zero,
    /// Given tensions, N, one per cable.
    Given(Vec<f64>),
}

/// A tension method with its settings.
#[derive(Debug, Clone, PartialEq)]
pub enum Solver {
    ClosedForm,
    ImprovedClosedForm,
    Exact(Choice),
    Dykstra { reference: Reference, settings: DykstraSettings },
    Qp { reference: Reference },
}

impl Solver {
    /// Relative cost of one solve, to size the chunks per thread.
    fn min_rows(&self) -> usize {
        match self {
            Solver::ClosedForm | Solver::ImprovedClosedForm | Solver::Exact(_) => MIN_ROWS_PER_THREAD,
            Solver::Dykstra { .. } => MIN_ROWS_PER_THREAD / 16,
            Solver::Qp { .. } => 16,
        }
    }
}

fn reference_vector<const M: usize>(r: &Reference, default: SVector<f64, M>, mean: SVector<f64, M>) -> SVector<f64, M> {
    match r {
        Reference::Default => default,
        Reference::Mean => mean,
        Reference::Zero => SVector::zeros(),
        Reference::Given(v) => SVector::from_column_slice(&v[..M]),
    }
}

/// Tension results as columns, one entry (or row of M) per pose: see [`status_code`].
#[derive(Debug, Default)]
pub struct TensionColumns<const M: usize> {
    pub tensions: Vec<[f64; M]>,
    pub status: Vec<i8>,
    pub reason: Vec<i8>,
    pub cable: Vec<i8>,
    pub residual: Vec<f64>,
    pub margin: Vec<f64>,
    pub iterations: Vec<u32>,
}

/// Disjoint row ranges of [`TensionColumns`], for the threads.
struct TensionChunk<'a, const M: usize> {
    tensions: &'a mut [[f64; M]],
    status: &'a mut [i8],
    reason: &'a mut [i8],
    cable: &'a mut [i8],
    residual: &'a mut [f64],
    margin: &'a mut [f64],
    iterations: &'a mut [u32],
}

impl<const M: usize> Rows for TensionChunk<'_, M> {
    fn rows(&self) -> usize {
        self.status.len()
    }
    fn split(self, at: usize) -> (Self, Self) {
        let (t0, t1) = self.tensions.split_at_mut(at);
        let (s0, s1) = self.status.split_at_mut(at);
        let (r0, r1) = self.reason.split_at_mut(at);
        let (c0, c1) = self.cable.split_at_mut(at);
        let (e0, e1) = self.residual.split_at_mut(at);
        let (m0, m1) = self.margin.split_at_mut(at);
        let (i0, i1) = self.iterations.split_at_mut(at);
        (
            TensionChunk { tensions: t0, status: s0, reason: r0, cable: c0, residual: e0, margin: m0, iterations: i0 },
            TensionChunk { tensions: t1, status: s1, reason: r1, cable: c1, residual: e1, margin: m1, iterations: i1 },
        )
    }
}

impl<const M: usize> TensionColumns<M> {
    fn zeros(n: usize) -> Self {
        TensionColumns {
            tensions: vec![[0.0; M]; n],
            status: vec![0; n],
            reason: vec![0; n],
            cable: vec![0; n],
            residual: vec![0.0; n],
            margin: vec![0.0; n],
            iterations: vec![0; n],
        }
    }

    fn chunk(&mut self) -> TensionChunk<'_, M> {
        TensionChunk {
            tensions: &mut self.tensions,
            status: &mut self.status,
            reason: &mut self.reason,
            cable: &mut self.cable,
            residual: &mut self.residual,
            margin: &mut self.margin,
            iterations: &mut self.iterations,
        }
    }
}

impl<const M: usize> TensionChunk<'_, M> {
    fn set(&mut self, k: usize, r: &TensionResult<M>) {
        let (status, reason, cable) = status_code(&r.status);
        self.tensions[k].copy_from_slice(r.tensions.as_slice());
        self.status[k] = status;
        self.reason[k] = reason;
        self.cable[k] = cable;
        self.residual[k] = r.residual;
        self.margin[k] = r.margin;
        self.iterations[k] = r.iterations;
    }
}

/// Names of the status codes, indexed by code (Python's `cdpr.Status`).
pub const STATUS_NAMES: [&str; 5] = ["feasible", "infeasible", "rank_deficient", "not_converged", "invalid_input"];
/// Names of the reason codes, indexed by code (Python's `cdpr.Reason`).
pub const REASON_NAMES: [&str; 8] = [
    "none",
    "below_min",
    "above_max",
    "empty_interval",
    "not_wrench_closure",
    "too_few_free",
    "outside_wrench_set",
    "solver_infeasible",
];

/// The one place where a [`TensionStatus`] becomes numbers: (status, reason, cable). The cable is the
/// most violated one (0-based) for `below_min` and `above_max`, the one setting the lower end of the
/// interval for `empty_interval`, and -1 otherwise. Codes index [`STATUS_NAMES`] and [`REASON_NAMES`].
pub fn status_code(s: &TensionStatus) -> (i8, i8, i8) {
    let c = |i: usize| i8::try_from(i).unwrap_or(i8::MAX);
    match s {
        TensionStatus::Feasible => (0, 0, -1),
        TensionStatus::Infeasible(why) => match why {
            Infeasibility::BelowMin { cable } => (1, 1, c(*cable)),
            Infeasibility::AboveMax { cable } => (1, 2, c(*cable)),
            Infeasibility::EmptyInterval { lower, .. } => (1, 3, c(*lower)),
            Infeasibility::NotWrenchClosure => (1, 4, -1),
            Infeasibility::TooFewFree => (1, 5, -1),
            Infeasibility::OutsideWrenchSet => (1, 6, -1),
            Infeasibility::SolverInfeasible => (1, 7, -1),
        },
        TensionStatus::RankDeficient => (2, 0, -1),
        TensionStatus::NotConverged => (3, 0, -1),
        TensionStatus::InvalidInput => (4, 0, -1),
    }
}

/// Tension distribution at one pose.
fn solve_one<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    kin: &Kinematics<N, M>,
    w: &SVector<f64, N>,
    solver: &Solver,
    reference: &SVector<f64, M>,
) -> TensionResult<M> {
    let (a, limits) = (&kin.structure, robot.limits());
    match solver {
        Solver::ClosedForm => tension::closed_form(a, w, limits),
        Solver::ImprovedClosedForm => tension::improved_closed_form(a, w, limits),
        Solver::Exact(choice) => tension::distribute(kin, w, limits, Method::Exact(*choice)),
        Solver::Dykstra { settings, .. } => tension::dykstra(a, w, limits, reference, settings),
        Solver::Qp { .. } => tension::qp(a, w, limits, reference),
    }
}

fn resolved_reference<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    solver: &Solver,
) -> SVector<f64, M> {
    let mean = robot.limits().mean();
    match solver {
        Solver::Dykstra { reference, .. } => reference_vector(reference, mean, mean),
        Solver::Qp { reference } => reference_vector(reference, SVector::zeros(), mean),
        _ => mean,
    }
}

/// Tensions per pose for the wrench `w` (zero when absent), by `solver`.
pub fn tensions<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    poses: &[f64],
    wrench: PerPose<'_>,
    weight: Option<&Platform>,
    solver: &Solver,
) -> Result<TensionColumns<M>, RowError> {
    let reference = resolved_reference(robot, solver);
    let mut out = TensionColumns::zeros(poses.len() / N);
    map_chunks(out.chunk(), solver.min_rows(), |start, mut chunk| {
        for k in 0..chunk.rows() {
            let i = start + k;
            let pose = row::<N>(poses, i);
            let kin = kinematics::inverse(robot, &pose).map_err(|e| (i, e))?;
            let w = wrench.get::<N>(i).unwrap_or_else(SVector::zeros) + weight_at::<P, N>(weight, &pose);
            chunk.set(k, &solve_one(robot, &kin, &w, solver, &reference));
        }
        Ok(())
    })?;
    Ok(out)
}

/// A required wrench set before it meets a motion pattern.
#[derive(Debug, Clone, PartialEq)]
pub enum BoxSpec {
    /// +-force on every force axis, +-moment on every moment axis.
    Symmetric { force: f64, moment: f64 },
    /// Explicit corners, one value per degree of freedom.
    Bounds { lower: Vec<f64>, upper: Vec<f64> },
}

impl BoxSpec {
    /// The box for pattern `P`; `None` when the bounds have the wrong length.
    pub fn resolve<P: MotionPattern<N>, const N: usize>(&self) -> Option<WrenchBox<N>> {
        match self {
            BoxSpec::Symmetric { force, moment } => Some(WrenchBox::symmetric::<P>(*force, *moment)),
            BoxSpec::Bounds { lower, upper } if lower.len() == N && upper.len() == N => {
                Some(WrenchBox { lower: SVector::from_column_slice(lower), upper: SVector::from_column_slice(upper) })
            }
            BoxSpec::Bounds { .. } => None,
        }
    }
}

/// Wrench feasibility of one pose.
#[derive(Debug, Clone, Copy)]
pub struct FeasibilityRow {
    pub feasible: bool,
    pub margin: f64,
    pub closure: bool,
    pub tension_factor: f64,
}

impl FeasibilityRow {
    /// A pose the robot cannot take (outside the frame, a cable of zero length).
    const UNREACHABLE: Self =
        FeasibilityRow { feasible: false, margin: f64::NEG_INFINITY, closure: false, tension_factor: 0.0 };
}

/// The platform's weight at `pose` as an external wrench, if it is to be balanced.
fn weight_at<P: MotionPattern<N>, const N: usize>(
    weight: Option<&Platform>,
    pose: &SVector<f64, N>,
) -> SVector<f64, N> {
    weight.map_or_else(SVector::zeros, |p| p.weight::<P, N>(pose))
}

fn feasibility_at<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    kin: &Kinematics<N, M>,
    required: &WrenchBox<N>,
    weight: Option<&Platform>,
) -> FeasibilityRow {
    let f = workspace::feasibility_with_weight(robot, kin, required, weight);
    FeasibilityRow {
        feasible: f.feasible,
        margin: f.margin,
        closure: f.closure,
        tension_factor: workspace::tension_factor(&kin.structure),
    }
}

/// Wrench feasibility per pose.
pub fn wrench_feasible<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    poses: &[f64],
    required: &WrenchBox<N>,
    weight: Option<&Platform>,
) -> Result<Vec<FeasibilityRow>, RowError> {
    let mut out = vec![FeasibilityRow::UNREACHABLE; poses.len() / N];
    map_rows(&mut out, MIN_ROWS_PER_THREAD / 8, |i, r| {
        let kin = kinematics::inverse(robot, &row::<N>(poses, i))?;
        *r = feasibility_at(robot, &kin, required, weight);
        Ok(())
    })?;
    Ok(out)
}

/// The pose of pattern `P` at plane point (x, y) with orientation `phi`; `None` for patterns that
/// are not planar (a workspace map is a planar grid).
pub fn planar_pose<P: MotionPattern<N>, const N: usize>(x: f64, y: f64, phi: f64) -> Option<SVector<f64, N>> {
    if !P::PLANAR {
        return None;
    }
    let mut pose = SVector::<f64, N>::zeros();
    for (i, axis) in P::AXES.iter().enumerate() {
        pose[i] = match axis {
            0 => x,
            1 => y,
            5 => phi,
            _ => return None,
        };
    }
    Some(pose)
}

/// Wrench feasibility over the grid `ys x xs` (row-major: y then x) at orientation `phi`. Points the
/// robot cannot reach (outside the frame, on an anchor) are infeasible with margin `-inf`.
pub fn workspace_map<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    xs: &[f64],
    ys: &[f64],
    phi: f64,
    required: &WrenchBox<N>,
    weight: Option<&Platform>,
) -> Option<Vec<FeasibilityRow>> {
    planar_pose::<P, N>(0.0, 0.0, phi)?;
    let nx = xs.len();
    let mut out = vec![FeasibilityRow::UNREACHABLE; nx * ys.len()];
    let ok: Result<(), RowError> = map_rows(&mut out, MIN_ROWS_PER_THREAD / 8, |i, r| {
        let pose = planar_pose::<P, N>(xs[i % nx], ys[i / nx], phi).unwrap_or_else(SVector::zeros);
        if let Ok(kin) = kinematics::inverse(robot, &pose) {
            *r = feasibility_at(robot, &kin, required, weight);
        }
        Ok(())
    });
    ok.ok()?;
    Some(out)
}

/// Cartesian stiffness at one pose: elastic and geometric parts, and the tensions used.
#[derive(Debug, Clone, Copy)]
pub struct StiffnessRow<const N: usize, const M: usize> {
    pub elastic: [[f64; N]; N],
    pub geometric: [[f64; N]; N],
    pub tensions: [f64; M],
}

/// Stiffness per pose under the given tensions, or under the tensions `solver` finds for `wrench`.
pub fn stiffness<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    poses: &[f64],
    given: PerPose<'_>,
    wrench: PerPose<'_>,
    weight: Option<&Platform>,
    solver: &Solver,
) -> Result<Vec<StiffnessRow<N, M>>, RowError> {
    let reference = resolved_reference(robot, solver);
    let empty = StiffnessRow { elastic: [[0.0; N]; N], geometric: [[0.0; N]; N], tensions: [0.0; M] };
    let mut out = vec![empty; poses.len() / N];
    map_rows(&mut out, solver.min_rows() / 2, |i, r| {
        let pose = row::<N>(poses, i);
        let kin = kinematics::inverse(robot, &pose)?;
        let f = match given.get::<M>(i) {
            Some(f) => f,
            None => {
                let w = wrench.get::<N>(i).unwrap_or_else(SVector::zeros) + weight_at::<P, N>(weight, &pose);
                solve_one(robot, &kin, &w, solver, &reference).tensions
            }
        };
        let s = stiffness::cartesian(robot, &kin, &f);
        for a in 0..N {
            for b in 0..N {
                r.elastic[a][b] = s.elastic[(a, b)];
                r.geometric[a][b] = s.geometric[(a, b)];
            }
        }
        r.tensions.copy_from_slice(f.as_slice());
        Ok(())
    })?;
    Ok(out)
}

/// Winch steps per cable for lengths (m): whole steps, or unrounded with `exact`. Whole steps
/// outside the servo's multi-turn range are an error.
pub fn length_to_steps<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    lengths: &[f64],
) -> Result<Vec<i32>, RowError> {
    let mut out = vec![[0i32; M]; lengths.len() / M];
    map_rows(&mut out, MIN_ROWS_PER_THREAD, |i, r| {
        for (c, s) in r.iter_mut().enumerate() {
            *s = robot.cable(c).winch.steps(c, lengths[i * M + c])?;
        }
        Ok(())
    })?;
    Ok(out.into_flattened())
}

/// Unrounded winch steps per cable for lengths (m).
pub fn length_to_steps_exact<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    lengths: &[f64],
) -> Vec<f64> {
    (0..lengths.len()).map(|k| robot.cable(k % M).winch.steps_exact(lengths[k])).collect()
}

/// Cable lengths, m, for winch steps (whole or fractional).
pub fn steps_to_length<P: MotionPattern<N> + Sync, const N: usize, const M: usize>(
    robot: &Robot<P, N, M>,
    steps: &[f64],
) -> Vec<f64> {
    (0..steps.len()).map(|k| robot.cable(k % M).winch.length_exact(steps[k])).collect()
}
