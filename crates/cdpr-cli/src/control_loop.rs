//! The real-time shell around the one control cycle (`cdpr_core::cycle::Runner`): a fixed period
//! with drift-free deadlines (`t0 + k T`, never `last + T`); each cycle the runner steps on the last
//! readings, then one bus transaction writes the goals (SYNC_WRITE of position and goal speed) and
//! reads every servo back (SYNC_READ of the feedback block), then the log record. Everything that
//! decides what the servos do (tension estimate, forward kinematics, supervision, controller, stop
//! and hold) is the cycle's; this shell only owns the clock, the bus, the signals and the log. The
//! in-process simulator (`cdpr_sim::run_plan`) drives the same runner in the same order.
//!
//! Stopping: the first Ctrl-C or SIGTERM interrupts the runner, which slows the plan down to a stop
//! along the path and holds (supervised); a safety trigger of the cycle does the same and ends the
//! run. After a Ctrl-C the loop keeps holding until a second Ctrl-C, which releases the torque and
//! ends the run (exit 130). A bus error (lost port, no reply) ends the loop at once: nothing can be
//! commanded.

use std::time::Instant;

use cdpr_core::SeedRobot;
use cdpr_core::cycle::{self, Outcome as CycleOutcome, Reading, Runner};
use cdpr_servo::{Feedback, Goal, ServoId};
use serde::Serialize;

use crate::ids::servo_ids;
use crate::mcap_log::{CycleRecord, Logger};
use crate::progress::Progress;
use crate::rig::Rig;
use crate::signals::Interrupts;
use crate::traj::Plan;

/// How the loop ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// The plan ran to its end.
    Completed,
    /// Stopped by Ctrl-C or SIGTERM; `released` if the torque was switched off.
    Interrupted {
        /// Torque released (second Ctrl-C).
        released: bool,
    },
    /// Controlled stop after a safety trigger.
    SafetyStop(String),
    /// The bus failed (lost port, no reply).
    BusLost(String),
}

impl Outcome {
    /// Name for the summary.
    pub fn name(&self) -> &'static str {
        match self {
            Outcome::Completed => "completed",
            Outcome::Interrupted { .. } => "interrupted",
            Outcome::SafetyStop(_) => "safety_stop",
            Outcome::BusLost(_) => "port_lost",
        }
    }
}

/// Percentiles of a time series, µs.
#[derive(Clone, Copy, Debug, Default, Serialize)]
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

/// Min and max, N.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct MinMax {
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
}

/// What the loop measured (the run summary adds the run's context).
#[derive(Clone, Debug, Serialize)]
pub struct LoopStats {
    /// `completed`, `interrupted`, `safety_stop` or `port_lost`.
    pub outcome: String,
    /// Why the run stopped early, if it did.
    pub message: Option<String>,
    /// Clock the loop ran on: `wall` or `simulated`.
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
    /// Controller step, FK, tension estimate, supervision and log hand-off per cycle, µs (wall time).
    pub compute_us: Percentiles,
    /// Fraction of the loop time the bus transaction took (host view, includes USB latency).
    pub bus_utilisation: f64,
    /// Fraction of the loop time the bytes need on the wire (116 bytes per cycle, ref §7).
    pub wire_utilisation: f64,
    /// CPU time of the control thread per cycle, µs (from /proc/thread-self/schedstat).
    pub cpu_us_per_cycle: Option<f64>,
    /// Largest position error |set - FK estimate|, m.
    pub max_tracking_error_m: f64,
    /// RMS position error, m.
    pub rms_tracking_error_m: f64,
    /// Same against the simulator's true pose (mock runs with the physical simulator).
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

fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

struct Acc {
    min: f64,
    max: f64,
    any: bool,
}

impl Acc {
    fn new() -> Acc {
        Acc { min: f64::INFINITY, max: f64::NEG_INFINITY, any: false }
    }
    fn add(&mut self, v: &[f64]) {
        for &x in v {
            self.min = self.min.min(x);
            self.max = self.max.max(x);
            self.any = true;
        }
    }
    fn get(&self) -> Option<MinMax> {
        self.any.then_some(MinMax { min: self.min, max: self.max })
    }
}

/// A stop reason with the servo ID where the reason concerns one servo (servo ID i drives cable i).
pub fn describe(r: &cycle::StopReason, ids: &[ServoId; 4]) -> String {
    match r {
        cycle::StopReason::Alarm { cable, .. } | cycle::StopReason::GoalNotHeld { cable, .. } => {
            format!("servo {}: {r}", ids[*cable])
        }
        _ => r.to_string(),
    }
}

/// The cycle's reading of one servo's feedback block.
pub fn reading(f: &Feedback) -> Reading {
    Reading { position: f.position, speed: f.speed, load: f.load, status: f.status.bits(), goal: f.goal_position }
}

/// Runs `plan` on `rig` through `runner`. The servos must be armed (torque on, goals at the present
/// position) and `fb` must hold the feedback read when they were.
#[allow(clippy::too_many_arguments)]
pub fn run(
    rig: &mut Rig,
    robot: &SeedRobot,
    plan: &Plan,
    runner: &mut Runner<3, 4>,
    mut logger: Option<&mut Logger>,
    progress: &mut Progress,
    interrupts: &Interrupts,
    mut fb: [Feedback; 4],
) -> (Outcome, LoopStats) {
    let ids = servo_ids();
    let period = plan.period;
    let retries0 = rig.bus.stats().cycle.retries;
    let fallback0 = rig.bus.stats().fallback_reads;

    let mut goals: [(ServoId, Goal); 4] =
        std::array::from_fn(|i| (ids[i], Goal { position: fb[i].goal_position, speed: Some(0), ..Goal::default() }));
    let mut seen_ints = 0usize;
    let (mut jitters, mut periods, mut bus_times, mut computes) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut err_max, mut err_sq, mut true_max, mut true_sq, mut n_true) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0u64);
    let (mut t_est, mut t_set, mut t_true) = (Acc::new(), Acc::new(), Acc::new());
    let mut counts = [0u64; 6];
    let mut faults: Vec<String> = Vec::new();
    let mut bus_total = 0.0;

    let wall0 = Instant::now();
    let cpu0 = cpu_ns();
    let t0 = rig.clock.now();
    let mut prev_start: Option<f64> = None;
    let mut mean_period = period;
    let mut first_start = t0;
    let mut last_start;
    let mut k: u64 = 0;
    let outcome = loop {
        // Drift-free schedule: deadline k of the loop, whatever the previous cycles took.
        let deadline = t0 + k as f64 * period;
        rig.clock.sleep_until(deadline);
        let start = rig.clock.now();
        let jitter = (start - deadline).max(0.0);
        if k == 0 {
            first_start = start;
        }
        last_start = start;

        // Signals: a second Ctrl-C releases the torque at once; the first (or SIGTERM) stops.
        let ints = interrupts.ints();
        if ints >= 2 {
            for id in ids {
                let _ = rig.bus.set_torque(id, false);
            }
            if let Some(l) = logger.as_deref_mut() {
                l.event(start - t0, "warning", "second Ctrl-C: torque released");
            }
            eprintln!("cdpr-cli: second Ctrl-C: torque released");
            break Outcome::Interrupted { released: true };
        }
        if ints > seen_ints || interrupts.terminated() {
            if ints > seen_ints || seen_ints == 0 {
                let what = if interrupts.terminated() { "SIGTERM" } else { "Ctrl-C" };
                let msg = format!("{what}: decelerating to a stop and holding (supervised)");
                eprintln!("cdpr-cli: {msg}");
                if let Some(l) = logger.as_deref_mut() {
                    l.event(start - t0, "warning", msg);
                }
            }
            runner.interrupt();
            seen_ints = ints.max(1);
        }

        // The one control cycle.
        let readings = fb.map(|f| reading(&f));
        let c0 = Instant::now();
        // The cycle's time is its deadline: the plan advances one period per cycle on the drift-free
        // schedule, and a late cycle catches up instead of stretching the plan.
        let out = runner.step(robot, deadline, plan, &readings);
        let c = &out.cycle;
        if let Some(g) = c.goals {
            for i in 0..4 {
                goals[i].1 = Goal { position: g[i], speed: Some(c.speeds[i]), ..Goal::default() };
            }
        }
        if let Some(reason) = out.stop_began {
            let msg = match reason {
                Some(r) => describe(&r, &ids),
                None => "interrupt: stopping".to_string(),
            };
            if reason.is_some() {
                faults.push(msg.clone());
                eprintln!("cdpr-cli: {msg}: decelerating to a stop");
            }
            if let Some(l) = logger.as_deref_mut() {
                l.event(start - t0, "warning", msg);
            }
        }
        let compute_a = c0.elapsed().as_secs_f64();

        let b0 = Instant::now();
        let cycle_result = rig.bus.cycle(&goals, &ids, &mut fb);
        let bus_time = b0.elapsed().as_secs_f64();
        if let Err(e) = cycle_result {
            let msg = if e.is_closed() {
                format!("lost the port {}: {e}", rig.label)
            } else {
                format!("bus error on {}: {e}", rig.label)
            };
            break Outcome::BusLost(msg);
        }
        bus_total += bus_time;
        bus_times.push(bus_time);
        // A late SYNC_READ reply makes the bus read that servo with READ from then on (ref §2); every
        // second, try SYNC_READ again, so one hiccup does not cost four round trips per cycle for good.
        if k % (1.0 / period).ceil().max(1.0) as u64 == 0 && ids.iter().any(|&id| rig.bus.uses_read_fallback(id)) {
            rig.bus.reset_read_fallback();
        }
        let c1 = Instant::now();

        // Bookkeeping for the summary and the log (truth only from a simulated plant's probe).
        err_max = err_max.max(c.tracking_error);
        err_sq += c.tracking_error * c.tracking_error;
        let truth = rig.probe.as_ref().and_then(|p| p.true_pose());
        if let Some(tp) = truth {
            let e = (tp.xy() - out.set.pose.xy()).norm();
            true_max = true_max.max(e);
            true_sq += e * e;
            n_true += 1;
        }
        let true_tensions = rig.probe.as_ref().and_then(|p| p.tensions());
        if let Some(t) = true_tensions {
            t_true.add(t.as_slice());
        }
        if c.tensions_set.iter().all(|x| x.is_finite()) {
            t_set.add(c.tensions_set.as_slice());
        }
        t_est.add(c.tensions_est.as_slice());
        let f = &c.flags;
        for (n, on) in counts.iter_mut().zip([
            f.slack != 0,
            f.over_tension != 0,
            f.saturated != 0 || f.pose_saturated,
            f.infeasible,
            f.goal_mismatch != 0,
            f.estimate_lost,
        ]) {
            *n += u64::from(on);
        }

        let period_now = prev_start.map_or(period, |p| start - p);
        prev_start = Some(start);
        if k > 0 {
            periods.push(period_now);
        }
        jitters.push(jitter);
        let compute_time = compute_a + c1.elapsed().as_secs_f64();
        computes.push(compute_time);
        let segment = match out.phase {
            cycle::Phase::Follow => plan.segment_of(out.progress as usize),
            p => p.name(),
        };
        if let Some(l) = logger.as_deref_mut() {
            let steps: [i32; 4] = std::array::from_fn(|i| fb[i].position);
            l.cycle(CycleRecord {
                cycle: k,
                t: start - t0,
                phase: segment,
                commanded: c.lengths.into(),
                commanded_steps: goals.map(|g| g.1.position),
                measured: std::array::from_fn(|i| robot.cable(i).winch.length(steps[i])),
                measured_steps: steps,
                tension_set: c.tensions_set.into(),
                tension_est: Some(c.tensions_est.into()),
                tension_true: true_tensions.map(Into::into),
                pose_set: out.set.pose.into(),
                pose_est: c.pose_est.into(),
                pose_true: truth.map(Into::into),
                flags: flag_bits(&c.flags),
                period: period_now,
                jitter,
                bus_time,
                compute_time,
                servo: std::array::from_fn(|i| {
                    let f = &fb[i];
                    [
                        f.speed,
                        f.load,
                        f.current,
                        i32::from(f.voltage),
                        i32::from(f.temperature),
                        i32::from(f.status.bits()),
                    ]
                }),
            });
        }
        // Live loop rate for the progress display: periods averaged over about 50 cycles.
        mean_period = if k == 0 { period } else { mean_period + (period_now - mean_period) * 0.02 };
        let live_rate = if mean_period > 0.0 { 1.0 / mean_period } else { 0.0 };
        progress.update(out.progress as usize, segment, live_rate, c.tracking_error);
        k += 1;

        if let Some(done) = out.done {
            break match done {
                CycleOutcome::Completed => Outcome::Completed,
                CycleOutcome::Interrupted => Outcome::Interrupted { released: false },
                CycleOutcome::SafetyStop(r) => Outcome::SafetyStop(describe(&r, &ids)),
            };
        }
    };
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_ns()) {
        (Some(a), Some(b)) if k > 0 => Some((b - a) as f64 / 1e3 / k as f64),
        _ => None,
    };
    let duration = (last_start - first_start).max(0.0);
    let achieved = if duration > 0.0 { (k.saturating_sub(1)) as f64 / duration } else { 0.0 };
    let wire = cdpr_servo::timing::transfer_time(cdpr_servo::timing::cycle_bytes(4, 6, 15), rig.baud).as_secs_f64();
    let elapsed = if duration > 0.0 { duration + period } else { 0.0 };
    let n = k.max(1) as f64;
    let message = match &outcome {
        Outcome::Completed => None,
        Outcome::Interrupted { released } => Some(if *released {
            "interrupted: torque released".into()
        } else {
            "interrupted: stopped and holding".into()
        }),
        Outcome::SafetyStop(m) | Outcome::BusLost(m) => Some(m.clone()),
    };
    let stats = LoopStats {
        outcome: outcome.name().to_string(),
        message,
        clock: rig.clock.name(),
        samples: k,
        plan_samples: plan.samples.len(),
        duration_s: duration,
        wall_time_s: wall,
        rate_hz: 1.0 / period,
        achieved_rate_hz: achieved,
        jitter_us: percentiles_us(&mut jitters),
        period_us: percentiles_us(&mut periods),
        bus_time_us: percentiles_us(&mut bus_times),
        compute_us: percentiles_us(&mut computes),
        bus_utilisation: if elapsed > 0.0 { bus_total / elapsed } else { 0.0 },
        wire_utilisation: if elapsed > 0.0 { wire * k as f64 / elapsed } else { 0.0 },
        cpu_us_per_cycle: cpu,
        max_tracking_error_m: err_max,
        rms_tracking_error_m: (err_sq / n).sqrt(),
        max_true_error_m: (n_true > 0).then_some(true_max),
        rms_true_error_m: (n_true > 0).then(|| (true_sq / n_true as f64).sqrt()),
        tension_estimated_n: t_est.get(),
        tension_desired_n: t_set.get().unwrap_or(MinMax { min: 0.0, max: 0.0 }),
        tension_true_n: t_true.get(),
        slack_samples: counts[0],
        over_tension_samples: counts[1],
        saturated_samples: counts[2],
        infeasible_samples: counts[3],
        goal_mismatch_samples: counts[4],
        estimate_lost_samples: counts[5],
        faults,
        bus_retries: rig.bus.stats().cycle.retries - retries0,
        fallback_reads: rig.bus.stats().fallback_reads - fallback0,
    };
    (outcome, stats)
}

/// The cycle's flags as one word per kind for the log: slack, over-tension, alarm, goal mismatch and
/// saturated masks (bit i = cable i), then pose-saturated, infeasible, tracking, estimate-lost as 0/1.
pub fn flag_bits(f: &cycle::Flags) -> [u32; 9] {
    [
        f.slack,
        f.over_tension,
        f.alarm,
        f.goal_mismatch,
        f.saturated,
        u32::from(f.pose_saturated),
        u32::from(f.infeasible),
        u32::from(f.tracking),
        u32::from(f.estimate_lost),
    ]
}
