//! A plan held in memory (std): samples at one period in named segments (`ramp`, `circle`, ...).

use crate::Real;
use std::vec::Vec;

use super::procedure::{Plan, PlanSample};

/// One named part of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Name.
    pub name: &'static str,
    /// Index of its first sample in the plan.
    pub first: usize,
}

/// The samples a run follows, at one period, with named segments.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampledPlan<const N: usize> {
    /// Sample period, s.
    pub period: Real,
    /// Samples, sample k at `t = k * period`.
    pub samples: Vec<PlanSample<N>>,
    /// Segments in order.
    pub segments: Vec<Segment>,
}

impl<const N: usize> SampledPlan<N> {
    /// An empty plan at `period`.
    pub fn new(period: Real) -> Self {
        SampledPlan { period, samples: Vec::new(), segments: Vec::new() }
    }

    /// Appends samples as a segment (they follow the previous ones in time).
    pub fn push(&mut self, name: &'static str, samples: impl IntoIterator<Item = PlanSample<N>>) {
        let first = self.samples.len();
        self.samples.extend(samples);
        if self.samples.len() > first {
            self.segments.push(Segment { name, first });
        }
    }

    /// The segment sample `k` belongs to.
    pub fn segment_of(&self, k: usize) -> &'static str {
        self.segments.iter().rev().find(|s| s.first <= k).map_or("", |s| s.name)
    }

    /// The planned path's first two coordinates (x, y), at most about 2000 points (a log's scene).
    pub fn path_xy(&self) -> Vec<[Real; 2]> {
        let every = (self.samples.len() / 2000).max(1);
        self.samples.iter().step_by(every).map(|s| [s.pose[0], if N > 1 { s.pose[1] } else { 0.0 }]).collect()
    }

    /// Time of sample `k` from the plan's start, s.
    pub fn time_of(&self, k: usize) -> Real {
        k as Real * self.period
    }

    /// Duration, s.
    pub fn duration(&self) -> Real {
        self.samples.len().saturating_sub(1) as Real * self.period
    }
}

impl<const N: usize> Plan<N> for SampledPlan<N> {
    fn period(&self) -> Real {
        self.period
    }
    fn len(&self) -> usize {
        self.samples.len()
    }
    fn sample(&self, k: usize) -> PlanSample<N> {
        self.samples[k.min(self.samples.len().saturating_sub(1))]
    }
}
