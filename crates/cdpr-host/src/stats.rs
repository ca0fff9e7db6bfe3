//! What a run measured, added up cycle by cycle from its records ([`Stats`]), for every shell: the
//! bus, the in-process plant and the firmware's telemetry give the same summary ([`LoopStats`]).

use serde::Serialize;

use crate::record::CycleRecord;

/// Percentiles of a time series, µs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

/// p50, p99 and max of `v` (s) in µs; `v` is sorted in place.
pub fn percentiles_us(v: &mut [f64]) -> Percentiles {
    if v.is_empty() {
        return Percentiles::default();
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize] * 1e6;
    Percentiles { p50: at(0.5), p99: at(0.99), max: at(1.0) }
}

/// Min and max.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MinMax {
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

/// A running min and max.
#[derive(Clone, Copy, Debug)]
struct Range {
    min: f64,
    max: f64,
}

impl Range {
    fn new() -> Range {
        Range { min: f64::INFINITY, max: f64::NEG_INFINITY }
    }
    fn add(&mut self, v: &[f64]) {
        for &x in v.iter().filter(|x| x.is_finite()) {
            self.min = self.min.min(x);
            self.max = self.max.max(x);
        }
    }
    fn get(&self) -> Option<MinMax> {
        (self.min <= self.max).then_some(MinMax { min: self.min, max: self.max })
    }
}

/// Cycles on which a condition held.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Counts {
    /// An estimated tension below the slack threshold.
    pub slack: u64,
    /// An estimated tension above f_max.
    pub over_tension: u64,
    /// A force- or position-loop correction at its bound.
    pub saturated: u64,
    /// The planned tensions infeasible.
    pub infeasible: u64,
    /// A servo reporting another goal than the one sent.
    pub goal_mismatch: u64,
    /// Forward kinematics of the encoders not converged.
    pub estimate_lost: u64,
}

/// What the loop measured (a run's summary adds the run's context).
#[derive(Clone, Debug, Serialize)]
pub struct LoopStats {
    /// `completed`, `interrupted`, `safety_stop`, `bus_lost`, `link_lost` or `underrun`.
    pub outcome: String,
    /// Why the run stopped early, if it did.
    pub message: Option<String>,
    /// Clock the loop ran on: `wall`, `simulated` or `firmware`.
    pub clock: &'static str,
    /// Control cycles run.
    pub samples: u64,
    /// Samples of the plan (ramp plus trajectory).
    pub plan_samples: usize,
    /// Loop time from the first to the last cycle, s.
    pub duration_s: f64,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// Target rate, Hz.
    pub rate_hz: f64,
    /// Achieved rate over the run, Hz.
    pub achieved_rate_hz: f64,
    /// Lateness of the cycle starts against their deadlines, µs.
    pub jitter_us: Percentiles,
    /// Start-to-start periods, µs.
    pub period_us: Percentiles,
    /// Bus transaction time per cycle, µs.
    pub bus_time_us: Percentiles,
    /// The session's step (controller, FK, tension estimate, supervision) per cycle, µs.
    pub compute_us: Percentiles,
    /// Fraction of the loop time the bus transaction took (host view, includes USB latency).
    pub bus_utilisation: f64,
    /// Fraction of the loop time the bytes need on the wire (ref §7).
    pub wire_utilisation: f64,
    /// CPU time of the control thread per cycle, µs (from /proc/thread-self/schedstat).
    pub cpu_us_per_cycle: Option<f64>,
    /// Largest tracking error (the cycle's: its estimate against the set pose), m.
    pub max_tracking_error_m: f64,
    /// RMS tracking error, m.
    pub rms_tracking_error_m: f64,
    /// Largest position error of the simulator's true pose against the set pose, m.
    pub max_true_error_m: Option<f64>,
    /// RMS against the true pose.
    pub rms_true_error_m: Option<f64>,
    /// Estimated tensions, N (null when the servo loads give no estimate).
    pub tension_estimated_n: Option<MinMax>,
    /// Planned (desired) tensions, N.
    pub tension_desired_n: MinMax,
    /// True tensions of the simulated plant, N.
    pub tension_true_n: Option<MinMax>,
    /// Cycles with an estimated tension below the slack threshold.
    pub slack_samples: u64,
    /// Cycles with an estimated tension above f_max.
    pub over_tension_samples: u64,
    /// Cycles where a force- or position-loop correction hit its bound.
    pub saturated_samples: u64,
    /// Cycles where the planned tensions were infeasible.
    pub infeasible_samples: u64,
    /// Cycles where a servo reported another goal than the one sent.
    pub goal_mismatch_samples: u64,
    /// Cycles where forward kinematics of the encoders did not converge.
    pub estimate_lost_samples: u64,
    /// Faults seen (servo alarms, controller errors), in order.
    pub faults: Vec<String>,
    /// Bus retries during the run.
    pub bus_retries: u64,
    /// Servo reads that fell back from SYNC_READ to READ (late or missing SYNC_READ replies).
    pub fallback_reads: u64,
}

/// The run's context the records do not carry.
#[derive(Clone, Debug, Default)]
pub struct Context {
    /// The loop's clock.
    pub clock: &'static str,
    /// Samples of the plan.
    pub plan_samples: usize,
    /// Target period, s.
    pub period: f64,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// Time one cycle's bytes take on the wire, s (0: unknown).
    pub wire_time: f64,
    /// CPU time of the control thread per cycle, µs.
    pub cpu_us_per_cycle: Option<f64>,
    /// Bus retries during the run.
    pub bus_retries: u64,
    /// Fallback reads during the run.
    pub fallback_reads: u64,
}

/// Adds up a run's records.
#[derive(Clone, Debug)]
pub struct Stats {
    jitters: Vec<f64>,
    periods: Vec<f64>,
    bus_times: Vec<f64>,
    computes: Vec<f64>,
    err_max: f64,
    err_sq: f64,
    true_max: f64,
    true_sq: f64,
    n_true: u64,
    n: u64,
    est: Range,
    set: Range,
    truth: Range,
    counts: Counts,
    faults: Vec<String>,
    first: Option<f64>,
    last: f64,
}

impl Default for Stats {
    fn default() -> Self {
        Self::new()
    }
}

impl Stats {
    /// Nothing added yet.
    pub fn new() -> Self {
        Stats {
            jitters: Vec::new(),
            periods: Vec::new(),
            bus_times: Vec::new(),
            computes: Vec::new(),
            err_max: 0.0,
            err_sq: 0.0,
            true_max: 0.0,
            true_sq: 0.0,
            n_true: 0,
            n: 0,
            est: Range::new(),
            set: Range::new(),
            truth: Range::new(),
            counts: Counts::default(),
            faults: Vec::new(),
            first: None,
            last: 0.0,
        }
    }

    /// Adds one cycle.
    pub fn add(&mut self, r: &CycleRecord) {
        if self.first.is_none() {
            self.first = Some(r.t);
        } else if r.period > 0.0 {
            self.periods.push(r.period);
        }
        self.last = r.t;
        self.n += 1;
        self.jitters.push(r.jitter);
        self.bus_times.push(r.bus_time);
        self.computes.push(r.compute_time);
        if r.tracking_error.is_finite() {
            self.err_max = self.err_max.max(r.tracking_error);
            self.err_sq += r.tracking_error * r.tracking_error;
        }
        if let Some(e) = r.true_error() {
            self.true_max = self.true_max.max(e);
            self.true_sq += e * e;
            self.n_true += 1;
        }
        if let Some(t) = &r.tension_est {
            self.est.add(t);
        }
        self.set.add(&r.tension_set);
        if let Some(t) = &r.tension_true {
            self.truth.add(t);
        }
        let f = &r.flags;
        let c = &mut self.counts;
        c.slack += u64::from(f.slack != 0);
        c.over_tension += u64::from(f.over_tension != 0);
        c.saturated += u64::from(f.saturated != 0 || f.pose_saturated);
        c.infeasible += u64::from(f.infeasible);
        c.goal_mismatch += u64::from(f.goal_mismatch != 0);
        c.estimate_lost += u64::from(f.estimate_lost);
    }

    /// Notes a fault (a stop's reason, an alarm, a controller error).
    pub fn fault(&mut self, message: impl Into<String>) {
        self.faults.push(message.into());
    }

    /// Cycles added.
    pub fn cycles(&self) -> u64 {
        self.n
    }

    /// The largest tracking error so far, m.
    pub fn max_tracking_error(&self) -> f64 {
        self.err_max
    }

    /// The summary of a run that ended as `outcome` (its name) with `message`.
    pub fn summary(mut self, outcome: &str, message: Option<String>, ctx: &Context) -> LoopStats {
        let duration = (self.last - self.first.unwrap_or(0.0)).max(0.0);
        let achieved = if duration > 0.0 { self.n.saturating_sub(1) as f64 / duration } else { 0.0 };
        let elapsed = if duration > 0.0 { duration + ctx.period } else { 0.0 };
        let bus_total: f64 = self.bus_times.iter().sum();
        let n = self.n.max(1) as f64;
        LoopStats {
            outcome: outcome.to_string(),
            message,
            clock: ctx.clock,
            samples: self.n,
            plan_samples: ctx.plan_samples,
            duration_s: duration,
            wall_time_s: ctx.wall_time_s,
            rate_hz: if ctx.period > 0.0 { 1.0 / ctx.period } else { 0.0 },
            achieved_rate_hz: achieved,
            jitter_us: percentiles_us(&mut self.jitters),
            period_us: percentiles_us(&mut self.periods),
            bus_time_us: percentiles_us(&mut self.bus_times),
            compute_us: percentiles_us(&mut self.computes),
            bus_utilisation: if elapsed > 0.0 { bus_total / elapsed } else { 0.0 },
            wire_utilisation: if elapsed > 0.0 { ctx.wire_time * self.n as f64 / elapsed } else { 0.0 },
            cpu_us_per_cycle: ctx.cpu_us_per_cycle,
            max_tracking_error_m: self.err_max,
            rms_tracking_error_m: (self.err_sq / n).sqrt(),
            max_true_error_m: (self.n_true > 0).then_some(self.true_max),
            rms_true_error_m: (self.n_true > 0).then(|| (self.true_sq / self.n_true as f64).sqrt()),
            tension_estimated_n: self.est.get(),
            tension_desired_n: self.set.get().unwrap_or(MinMax { min: 0.0, max: 0.0 }),
            tension_true_n: self.truth.get(),
            slack_samples: self.counts.slack,
            over_tension_samples: self.counts.over_tension,
            saturated_samples: self.counts.saturated,
            infeasible_samples: self.counts.infeasible,
            goal_mismatch_samples: self.counts.goal_mismatch,
            estimate_lost_samples: self.counts.estimate_lost,
            faults: self.faults,
            bus_retries: ctx.bus_retries,
            fallback_reads: ctx.fallback_reads,
        }
    }
}
