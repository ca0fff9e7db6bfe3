//! The plan as the host streams it: a ring of the next samples, read by the session through the
//! core's `Plan` trait. The session never reads past the samples that arrived (`available`): it stops
//! on them, an underrun.

use cdpr_core_f32::session::{Plan, PlanSample};

/// Samples held ahead: the Mega's RAM allows a short ring (8 samples of 36 bytes; 0.16 s at the
/// host's 20 ms plan period, refilled three at a time), a Cortex-M a long one.
#[cfg(target_arch = "avr")]
pub const CAPACITY: usize = 8;
/// Samples held ahead: the Mega's RAM allows a short ring, a Cortex-M a long one.
#[cfg(not(target_arch = "avr"))]
pub const CAPACITY: usize = 256;

/// Why samples were refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refused {
    /// Not the next index (`expected`).
    OutOfOrder { expected: u32 },
    /// Beyond the plan's announced length.
    PastEnd,
    /// The ring would overwrite a sample the runner has not passed yet.
    Full,
    /// A value is not finite.
    NotFinite,
}

/// A streamed plan: period, length, and a ring of received samples.
pub struct StreamPlan {
    period: f32,
    len: u32,
    received: u32,
    ring: [PlanSample<3>; CAPACITY],
    /// The oldest index the runner may still read (its present sample).
    floor: u32,
}

impl StreamPlan {
    /// A plan of `len` samples every `period` seconds, none received yet.
    pub fn new(period: f32, len: u32) -> Self {
        let zero =
            PlanSample { pose: Default::default(), velocity: Default::default(), acceleration: Default::default() };
        StreamPlan { period, len, received: 0, ring: [zero; CAPACITY], floor: 0 }
    }

    /// Samples received so far.
    pub fn received(&self) -> u32 {
        self.received
    }

    /// True once every sample has arrived.
    pub fn complete(&self) -> bool {
        self.received >= self.len
    }

    /// Appends samples starting at index `first`.
    pub fn push(&mut self, first: u32, samples: &[PlanSample<3>]) -> Result<(), Refused> {
        if first != self.received {
            return Err(Refused::OutOfOrder { expected: self.received });
        }
        let n = samples.len() as u32;
        if first.saturating_add(n) > self.len {
            return Err(Refused::PastEnd);
        }
        // The runner reads its present sample and the next: both must survive.
        if first.saturating_add(n) > self.floor.saturating_add(CAPACITY as u32) {
            return Err(Refused::Full);
        }
        let finite = |s: &PlanSample<3>| {
            s.pose.iter().chain(s.velocity.iter()).chain(s.acceleration.iter()).all(|x| x.is_finite())
        };
        if !samples.iter().all(finite) {
            return Err(Refused::NotFinite);
        }
        for (j, s) in samples.iter().enumerate() {
            self.ring[(first as usize + j) % CAPACITY] = *s;
        }
        self.received += n;
        Ok(())
    }

    /// The runner has reached sample `k`: older ones may be overwritten.
    pub fn advance_floor(&mut self, k: u32) {
        self.floor = self.floor.max(k);
    }
}

impl Plan<3> for StreamPlan {
    fn period(&self) -> f32 {
        self.period
    }

    fn len(&self) -> usize {
        self.len as usize
    }

    fn available(&self) -> usize {
        self.received as usize
    }

    fn sample(&self, k: usize) -> PlanSample<3> {
        let k32 = k as u32;
        let held = k32 < self.received && k32 + CAPACITY as u32 >= self.received;
        if held {
            return self.ring[k % CAPACITY];
        }
        // Not reached through the session, which stops within `available`; the newest sample is the
        // nearest thing to a plan the robot has.
        self.ring[(self.received.max(1) as usize - 1) % CAPACITY]
    }
}
