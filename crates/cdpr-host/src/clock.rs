//! The loop's time source: the wall clock, or the simulated time of the in-process virtual bus.

use std::time::{Duration, Instant};

use cdpr_servo::link::SimTime;

/// Time source of the control loop, in seconds from its start.
pub trait Clock: Send {
    /// Now, s.
    fn now(&self) -> f64;
    /// Waits until `t` (s); a simulated clock jumps there.
    fn sleep_until(&mut self, t: f64);
    /// Name for the summary: `wall` or `simulated`.
    fn name(&self) -> &'static str;
}

/// The wall clock (monotonic).
pub struct WallClock(Instant);

impl WallClock {
    /// Starts now.
    pub fn new() -> Self {
        WallClock(Instant::now())
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> f64 {
        self.0.elapsed().as_secs_f64()
    }
    fn sleep_until(&mut self, t: f64) {
        if t.is_finite() && t > 0.0 {
            cdpr_servo::link::wait_until(self.0 + Duration::from_secs_f64(t));
        }
    }
    fn name(&self) -> &'static str {
        "wall"
    }
}

/// The loop's view of [`SimTime`]: waiting jumps there, so a run goes as fast as the CPU allows.
pub struct SimClock(pub SimTime);

impl Clock for SimClock {
    fn now(&self) -> f64 {
        self.0.get()
    }
    fn sleep_until(&mut self, t: f64) {
        if t > self.0.get() {
            self.0.set(t);
        }
    }
    fn name(&self) -> &'static str {
        "simulated"
    }
}
