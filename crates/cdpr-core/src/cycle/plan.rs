//! A plan held in memory (std): samples at one period in named segments (`ramp`, `circle`, ...).

use crate::Real;
use std::vec::Vec;

use super::runner::{Plan, PlanSample};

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
