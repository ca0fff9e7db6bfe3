//! The least-squares problem behind [`fit`](super::fit): the parameter layout, the weighted residual
//! rows with their sparse Jacobian, and a Levenberg-Marquardt iteration over them.
//!
//! Parameters, in this order: anchor (x, y) of every cable (2 M, m), drum scale s_i (M, relative),
//! length offset o_i (M, m), then the pose (x, y, phi) of every sample in the fit except a home sample
//! (3 each, m and rad). Each row touches at most 7 parameters, so the normal matrix `J^T J` is assembled
//! row by row instead of from a dense Jacobian; the dense solve of the normal matrix is what is left.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, SVector, Vector3};

use super::{FitOptions, Sample};
use crate::PlanarRobot;
use crate::kinematics::inverse_unchecked;
use crate::robot::Cable;

/// Most parameters a row depends on: 2 anchor + scale + offset + 3 pose.
const ROW_WIDTH: usize = 7;

/// What a residual row measures; outlier rejection and the per-cable rms read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Owner {
    /// Cable `cable`'s length at sample `sample` (index into the caller's samples).
    Length { sample: usize, cable: usize },
    /// The known-pose prior of sample `sample`.
    Placement { sample: usize },
    /// A prior on a cable parameter.
    Prior,
}

/// One weighted residual row and its non-zero Jacobian entries.
#[derive(Debug, Clone, Copy)]
pub(super) struct Row {
    pub value: f64,
    cols: [usize; ROW_WIDTH],
    vals: [f64; ROW_WIDTH],
    len: usize,
    pub owner: Owner,
}

impl Row {
    fn new(value: f64, owner: Owner) -> Self {
        Row { value, cols: [0; ROW_WIDTH], vals: [0.0; ROW_WIDTH], len: 0, owner }
    }

    fn push(&mut self, col: usize, val: f64) {
        self.cols[self.len] = col;
        self.vals[self.len] = val;
        self.len += 1;
    }
}

/// The samples of one fit and where their parameters live.
pub(super) struct Problem<'a, const M: usize> {
    pub robot: &'a PlanarRobot<M>,
    pub samples: &'a [Sample<M>],
    /// Indices (into `samples`) of the samples in the fit.
    pub used: Vec<usize>,
    /// For each entry of `used`: the column of its pose's x, or `None` for the home sample.
    pub pose_cols: Vec<Option<usize>>,
    /// The home pose when the frame is `Frame::Home` (held by sample `used[0]`).
    pub home: Option<SVector<f64, 3>>,
    pub options: &'a FitOptions,
}

/// The outcome of the iteration.
pub(super) struct Solution {
    pub params: DVector<f64>,
    pub rows: Vec<Row>,
    pub iterations: u32,
    pub converged: bool,
}

impl<const M: usize> Problem<'_, M> {
    /// Number of parameters.
    pub fn dim(&self) -> usize {
        4 * M + 3 * self.pose_cols.iter().filter(|c| c.is_some()).count()
    }

    /// The pose of `used[k]` under `params`.
    pub fn pose(&self, params: &DVector<f64>, k: usize) -> SVector<f64, 3> {
        match (self.pose_cols[k], self.home) {
            (Some(c), _) => SVector::from([params[c], params[c + 1], params[c + 2]]),
            (None, Some(h)) => h,
            // Every sample but the home one has a pose column.
            (None, None) => SVector::zeros(),
        }
    }

    /// The robot with the anchors of `params` (the winches are scaled in the model, not here).
    /// `None` if those anchors do not make a valid robot (collinear, say): such a step is rejected.
    pub fn robot_with_anchors(&self, params: &DVector<f64>) -> Option<PlanarRobot<M>> {
        let cables: [Cable; M] = core::array::from_fn(|i| {
            let mut c = *self.robot.cable(i);
            c.anchor = Vector3::new(params[2 * i], params[2 * i + 1], c.anchor.z);
            c
        });
        PlanarRobot::new(cables).ok()
    }

    /// All weighted residual rows at `params`. Errors with the sample whose inverse kinematics fails
    /// there, or `None` when the anchors do not make a valid robot.
    pub fn rows(&self, params: &DVector<f64>) -> Result<Vec<Row>, Option<usize>> {
        let o = self.options;
        let robot = self.robot_with_anchors(params).ok_or(None)?;
        let mut rows = Vec::with_capacity(self.used.len() * (M + 3) + 4 * M);
        for (k, &s) in self.used.iter().enumerate() {
            let sample = &self.samples[s];
            let pose = self.pose(params, k);
            let kin = inverse_unchecked(&robot, &pose).map_err(|_| Some(s))?;
            for i in 0..M {
                let cable = robot.cable(i);
                let w = &cable.winch;
                // The model of the fitted winch: length = reference + o + dir (steps - zero) lps (1 + s),
                // stretched by the sample's tension (stretch::geometric_length, written out for the
                // derivatives).
                let stretch = 1.0 + sample.tensions[i].max(0.0) / cable.ea;
                let turned = w.direction as f64 * (sample.steps[i] - w.zero_offset) as f64 * w.length_per_step();
                let rest = w.reference_length + params[3 * M + i] + turned * (1.0 + params[2 * M + i]);
                let inv = 1.0 / o.length_sigma;
                let mut row = Row::new((kin.lengths[i] - rest * stretch) * inv, Owner::Length { sample: s, cable: i });
                // dL/da_i = t_i: moving the anchor moves the exit point with it (pulley geometry rides along).
                let t = kin.units[i];
                row.push(2 * i, t.x * inv);
                row.push(2 * i + 1, t.y * inv);
                row.push(2 * M + i, -turned * stretch * inv);
                row.push(3 * M + i, -stretch * inv);
                if let Some(c) = self.pose_cols[k] {
                    // dL/dx = -A^T: the structure matrix column is [t ; (R b) x t] (cdpr-math.md section 1).
                    let col = kin.structure.column(i);
                    for j in 0..3 {
                        row.push(c + j, -col[j] * inv);
                    }
                }
                rows.push(row);
            }
            if let (Some(known), Some(c)) = (sample.known, self.pose_cols[k]) {
                let d = pose - known;
                // The angle difference wrapped to (-pi, pi], so a known phi of pi and a pose of -pi agree.
                let dphi = crate::math::atan2(crate::math::sin(d[2]), crate::math::cos(d[2]));
                let sig = [o.placement_sigma, o.placement_sigma, o.rotation_sigma];
                for (j, dj) in [d[0], d[1], dphi].into_iter().enumerate() {
                    let mut row = Row::new(dj / sig[j], Owner::Placement { sample: s });
                    row.push(c + j, 1.0 / sig[j]);
                    rows.push(row);
                }
            }
        }
        for i in 0..M {
            let a = self.robot.cable(i).anchor;
            for (j, nominal) in [a.x, a.y].into_iter().enumerate() {
                let mut row = Row::new((params[2 * i + j] - nominal) / o.anchor_sigma, Owner::Prior);
                row.push(2 * i + j, 1.0 / o.anchor_sigma);
                rows.push(row);
            }
            let mut row = Row::new(params[2 * M + i] / o.drum_sigma, Owner::Prior);
            row.push(2 * M + i, 1.0 / o.drum_sigma);
            rows.push(row);
            let mut row = Row::new(params[3 * M + i] / o.offset_sigma, Owner::Prior);
            row.push(3 * M + i, 1.0 / o.offset_sigma);
            rows.push(row);
        }
        Ok(rows)
    }

    /// Levenberg-Marquardt from `start`: steps solve `(J^T J + mu diag(J^T J)) dx = -J^T r` (the diagonal
    /// scaling makes metres, radians and relative scales comparable, as in fk.rs), accepted when the cost
    /// falls. With `huber = Some(k)` the sample rows (not the priors) cost Huber's loss with threshold k
    /// sigmas, solved by reweighting each step. Errors as [`Problem::rows`] does at `start`.
    pub fn solve(&self, start: DVector<f64>, huber: Option<f64>) -> Result<Solution, Option<usize>> {
        let cost_of = |rows: &[Row]| robust_cost(rows, huber);
        let mut params = start;
        let mut rows = self.rows(&params)?;
        let mut cost = cost_of(&rows);
        let mut mu = 1e-4;
        let dim = self.dim();
        let max = self.options.max_iterations;
        for iteration in 1..=max {
            let (normal, gradient) = normal_equations(&rows, dim, huber);
            let mut damped = normal.clone();
            for j in 0..dim {
                // The floor keeps the damping active on a direction nothing constrains.
                damped[(j, j)] += mu * normal[(j, j)].max(1e-12);
            }
            let Some(chol) = Cholesky::<f64, Dyn>::new(damped) else {
                mu *= 10.0;
                if mu > 1e10 {
                    break;
                }
                continue;
            };
            let step = chol.solve(&(-gradient));
            let step_size = step.amax();
            let trial = &params + &step;
            match self.rows(&trial) {
                Ok(r) if cost_of(&r) < cost => {
                    let new_cost = cost_of(&r);
                    // Converged when the step is below a nanometre (or 1e-9 relative) or the cost stops
                    // falling to rounding.
                    let done = step_size < 1e-9 || cost - new_cost < 1e-12 * cost;
                    params = trial;
                    rows = r;
                    cost = new_cost;
                    mu = (mu * 0.3).max(1e-12);
                    if done {
                        return Ok(Solution { params, rows, iterations: iteration, converged: true });
                    }
                }
                _ => {
                    // A step this short that does not lower the cost is rounding: the minimum is here.
                    if step_size < 1e-9 {
                        return Ok(Solution { params, rows, iterations: iteration, converged: true });
                    }
                    mu *= 10.0;
                    if mu > 1e10 {
                        break;
                    }
                }
            }
        }
        Ok(Solution { params, rows, iterations: max, converged: false })
    }
}

/// Sum of squared weighted residuals.
pub(super) fn cost_of(rows: &[Row]) -> f64 {
    robust_cost(rows, None)
}

/// The iteratively reweighted least-squares weight of a row: 1, or `k / |r|` for a sample row beyond
/// Huber's threshold `k`, so that its pull on the parameters stays that of a k-sigma residual.
fn weight(row: &Row, huber: Option<f64>) -> f64 {
    match huber {
        Some(k) if row.owner != Owner::Prior && row.value.abs() > k => k / row.value.abs(),
        _ => 1.0,
    }
}

/// Twice Huber's loss summed over the rows: `r^2` within the threshold, `2 k |r| - k^2` beyond it
/// (plain least squares without a threshold).
fn robust_cost(rows: &[Row], huber: Option<f64>) -> f64 {
    rows.iter()
        .map(|r| match huber {
            Some(k) if r.owner != Owner::Prior && r.value.abs() > k => 2.0 * k * r.value.abs() - k * k,
            _ => r.value * r.value,
        })
        .sum()
}

/// `J^T W J` and `J^T W r` (W the [`weight`]s, all 1 without a Huber threshold), accumulated row by row
/// from the sparse entries.
pub(super) fn normal_equations(rows: &[Row], dim: usize, huber: Option<f64>) -> (DMatrix<f64>, DVector<f64>) {
    let mut normal = DMatrix::<f64>::zeros(dim, dim);
    let mut gradient = DVector::<f64>::zeros(dim);
    for row in rows {
        let w = weight(row, huber);
        for a in 0..row.len {
            let (ca, va) = (row.cols[a], row.vals[a] * w);
            gradient[ca] += va * row.value;
            for b in 0..row.len {
                normal[(ca, row.cols[b])] += va * row.vals[b];
            }
        }
    }
    (normal, gradient)
}
