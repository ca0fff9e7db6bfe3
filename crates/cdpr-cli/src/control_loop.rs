//! The real-time loop: fixed period with drift-free deadlines (`t0 + k T`, never `last + T`); each
//! cycle one SYNC_WRITE of the goals and one SYNC_READ of the feedback in a single bus transaction,
//! then FK on the encoder lengths, the tension estimate, supervision, the log record and the next
//! controller step. It runs the same way on a serial port, a pty mock and the in-process simulator.
//!
//! Stopping: the first Ctrl-C, SIGTERM, or a safety trigger (slack or over-tension of the estimated
//! tensions, a servo alarm bit) slows the plan down to a stop along the path (time scaling from 1 to 0
//! at `stop_decel`), then holds the pose. After a Ctrl-C the loop keeps holding until a second Ctrl-C,
//! which releases the torque and ends the run (exit 130); a second Ctrl-C during the deceleration does
//! the same at once. A bus error (lost port, no reply) ends the loop at once: nothing can be commanded.

use std::time::Instant;

use cdpr_core::SeedRobot;
use cdpr_core::control::{ControlConfig, ControlInput, Controller};
use cdpr_core::fk::{FkSettings, forward};
use cdpr_core::nalgebra::SVector;
use cdpr_servo::{Feedback, Goal, ServoId, StatusFlags};
use serde::Serialize;

use crate::mcap_log::{CycleRecord, Logger};
use crate::progress::Progress;
use crate::rig::{Rig, servo_ids};
use crate::sensing;
use crate::signals::Interrupts;
use crate::traj::Plan;

/// Settings of the loop beyond the controller's.
#[derive(Clone, Copy, Debug)]
pub struct LoopConfig {
    /// Controller kind, period and gains.
    pub control: ControlConfig,
    /// Platform mass for the planned inertial wrench `-m a`, kg.
    pub mass: f64,
    /// Deceleration of a controlled stop, m/s^2 along the path.
    pub stop_decel: f64,
    /// Estimated tension below which a cable counts as slack, N.
    pub slack_tension: f64,
    /// Slack lasting this long triggers a safety stop, s.
    pub slack_grace: f64,
    /// Estimated tension above `f_max * over_tension_factor` triggers a safety stop.
    pub over_tension_factor: f64,
    /// After a first Ctrl-C, hold until a second one (interactive); otherwise end after the stop.
    pub hold_after_interrupt: bool,
}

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

fn percentiles_us(v: &mut [f64]) -> Percentiles {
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

#[derive(Clone, Copy, PartialEq)]
enum Phase {
    Follow,
    Stop,
    Hold,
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

const ALARMS: StatusFlags = StatusFlags::from_bits(
    StatusFlags::OVERLOAD.bits()
        | StatusFlags::OVERHEAT.bits()
        | StatusFlags::VOLTAGE.bits()
        | StatusFlags::OVERCURRENT.bits(),
);

fn and(a: StatusFlags, b: StatusFlags) -> StatusFlags {
    StatusFlags::from_bits(a.bits() & b.bits())
}

/// Runs `plan` on `rig`. The servos must be armed (torque on, goals at the current position).
#[allow(clippy::too_many_arguments)]
pub fn run(
    rig: &mut Rig,
    robot: &SeedRobot,
    plan: &Plan,
    cfg: &LoopConfig,
    mut logger: Option<&mut Logger>,
    progress: &mut Progress,
    interrupts: &Interrupts,
    start_estimate: SVector<f64, 3>,
) -> anyhow::Result<(Outcome, LoopStats)> {
    let ids = servo_ids();
    let period = cfg.control.period;
    let mut controller =
        Controller::<4>::new(cfg.control).map_err(|f| anyhow::anyhow!("invalid controller setting `{f}`"))?;
    let sensor = sensing::Sensor::new(robot);
    let last = plan.samples.len().saturating_sub(1) as f64;
    let retries0 = rig.bus.stats().cycle.retries;
    let fallback0 = rig.bus.stats().fallback_reads;

    let mut fb = [Feedback::default(); 4];
    let mut goals: [(ServoId, Goal); 4] = ids.map(|id| (id, Goal::default()));
    let mut tension_est: Option<SVector<f64, 4>> = None;
    let mut pose_est = start_estimate;
    let (mut u, mut rate, mut dr) = (0.0f64, 1.0f64, 0.0f64);
    let mut phase = Phase::Follow;
    let outcome: Option<Outcome>;
    let mut stop_reason: Option<(Outcome, String)> = None;
    let mut seen_ints = 0usize;

    let (mut jitters, mut periods, mut bus_times, mut computes) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut err_max, mut err_sq, mut true_max, mut true_sq, mut n_true) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0u64);
    let (mut t_est, mut t_set, mut t_true) = (Acc::new(), Acc::new(), Acc::new());
    let (mut slack_samples, mut over_samples, mut slack_run) = (0u64, 0u64, 0u64);
    let mut faults: Vec<String> = Vec::new();
    let mut bus_total = 0.0;
    let slack_limit = (cfg.slack_grace / period).ceil().max(1.0) as u64;

    let wall0 = Instant::now();
    let cpu0 = cpu_ns();
    let t0 = rig.clock.now();
    let mut prev_start: Option<f64> = None;
    let mut mean_period = period;
    let mut first_start = t0;
    let mut last_start;
    let mut k: u64 = 0;
    loop {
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
                l.event(start, "warning", "second Ctrl-C: torque released");
            }
            eprintln!("cdpr-cli: second Ctrl-C: torque released");
            outcome = Some(Outcome::Interrupted { released: true });
            break;
        }
        if ints > seen_ints || interrupts.terminated() {
            if stop_reason.is_none() {
                let what = if interrupts.terminated() { "SIGTERM" } else { "Ctrl-C" };
                let msg = if cfg.hold_after_interrupt && !interrupts.terminated() {
                    format!("{what}: decelerating to a stop and holding; Ctrl-C again releases the torque and exits")
                } else {
                    format!("{what}: decelerating to a stop")
                };
                eprintln!("cdpr-cli: {msg}");
                if let Some(l) = logger.as_deref_mut() {
                    l.event(start, "warning", msg.clone());
                }
                stop_reason = Some((Outcome::Interrupted { released: false }, msg));
            }
            seen_ints = ints;
        }

        // Where to be this cycle.
        if phase == Phase::Follow && stop_reason.is_some() {
            phase = Phase::Stop;
            let v = plan.at(u).vel.xy().norm();
            let t_stop = (v / cfg.stop_decel).max(0.05);
            dr = period / t_stop;
        }
        match phase {
            Phase::Follow => {}
            Phase::Stop => {
                rate = (rate - dr).max(0.0);
                if rate == 0.0 {
                    phase = Phase::Hold;
                }
            }
            Phase::Hold => rate = 0.0,
        }
        if k > 0 {
            u = (u + rate).min(last);
        }
        let sample = plan.at(u);
        let pose_set: SVector<f64, 3> = sample.pose;
        let wrench_set: SVector<f64, 3> = -sample.acc * (cfg.mass * rate * rate);

        let c0 = Instant::now();
        let input = ControlInput { pose_set, wrench_set, tensions: tension_est };
        let cmd = match controller.step(robot, &input) {
            Ok(c) => c,
            Err(e) => {
                let msg = format!("controller at sample {:.0}: {e}", u);
                faults.push(msg.clone());
                outcome = Some(Outcome::SafetyStop(msg));
                break;
            }
        };
        for (g, s) in goals.iter_mut().zip(cmd.steps) {
            g.1.position = s;
        }
        let compute_a = c0.elapsed().as_secs_f64();

        let b0 = Instant::now();
        let cycle = rig.bus.cycle(&goals, &ids, &mut fb);
        let bus_time = b0.elapsed().as_secs_f64();
        let alarms = match cycle {
            Ok(a) => a,
            Err(e) => {
                let msg = if e.is_closed() {
                    format!("lost the port {}: {e}", rig.label)
                } else {
                    format!("bus error on {}: {e}", rig.label)
                };
                outcome = Some(Outcome::BusLost(msg));
                break;
            }
        };
        bus_total += bus_time;
        bus_times.push(bus_time);
        // A late SYNC_READ reply makes the bus read that servo with READ from then on (ref §2); every
        // second, try SYNC_READ again, so one hiccup does not cost four round trips per cycle for good.
        if k % (1.0 / period).ceil().max(1.0) as u64 == 0 && ids.iter().any(|&id| rig.bus.uses_read_fallback(id)) {
            rig.bus.reset_read_fallback();
        }
        let c1 = Instant::now();

        // Feedback: encoder lengths, tension estimate, FK (warm start from the last estimate).
        let steps: [i32; 4] = std::array::from_fn(|i| fb[i].position);
        let measured: SVector<f64, 4> = SVector::from_fn(|i, _| robot.cable(i).winch.length(steps[i]));
        tension_est = sensor.estimate(&fb);
        let f_for_stretch = tension_est.unwrap_or(cmd.tensions_set);
        let geometric = SVector::from_fn(|i, _| measured[i] * (1.0 + f_for_stretch[i] / robot.cable(i).ea));
        if let Ok(r) = forward(robot, &geometric, &pose_est, &FkSettings::default()) {
            if r.converged {
                pose_est = r.pose;
            }
        }
        let err = (pose_est.xy() - pose_set.xy()).norm();
        err_max = err_max.max(err);
        err_sq += err * err;
        let truth = rig.probe.as_ref().and_then(|p| p.true_pose());
        if let Some(tp) = truth {
            let e = (tp.xy() - pose_set.xy()).norm();
            true_max = true_max.max(e);
            true_sq += e * e;
            n_true += 1;
        }
        if let Some(t) = rig.probe.as_ref().and_then(|p| p.tensions()) {
            t_true.add(t.as_slice());
        }
        t_set.add(cmd.tensions_set.as_slice());

        // Supervision.
        if !and(alarms, ALARMS).is_empty() {
            for (i, f) in fb.iter().enumerate() {
                if !and(f.status, ALARMS).is_empty() {
                    let msg = format!("servo {} (cable {}) reports {}", ids[i], i + 1, and(f.status, ALARMS));
                    if faults.last() != Some(&msg) {
                        faults.push(msg.clone());
                    }
                    if stop_reason.is_none() {
                        stop_reason = Some((Outcome::SafetyStop(msg.clone()), msg));
                    }
                }
            }
        }
        if let Some(f) = tension_est {
            t_est.add(f.as_slice());
            let slack = (0..4).filter(|&i| f[i] < cfg.slack_tension).collect::<Vec<_>>();
            if slack.is_empty() {
                slack_run = 0;
            } else {
                slack_samples += 1;
                slack_run += 1;
                if slack_run >= slack_limit && stop_reason.is_none() && phase == Phase::Follow {
                    let msg = format!(
                        "cable {} slack ({:.2} N) for {:.0} ms",
                        slack[0] + 1,
                        f[slack[0]],
                        slack_run as f64 * period * 1e3
                    );
                    faults.push(msg.clone());
                    stop_reason = Some((Outcome::SafetyStop(msg.clone()), msg));
                }
            }
            if let Some(i) = (0..4).find(|&i| f[i] > robot.cable(i).f_max) {
                over_samples += 1;
                if f[i] > robot.cable(i).f_max * cfg.over_tension_factor
                    && stop_reason.is_none()
                    && phase == Phase::Follow
                {
                    let msg = format!(
                        "cable {} over-tension ({:.1} N > {:.1} N)",
                        i + 1,
                        f[i],
                        robot.cable(i).f_max * cfg.over_tension_factor
                    );
                    faults.push(msg.clone());
                    stop_reason = Some((Outcome::SafetyStop(msg.clone()), msg));
                }
            }
        }
        if let Some((_, msg)) = &stop_reason {
            if phase == Phase::Follow {
                if let Some(l) = logger.as_deref_mut() {
                    l.event(start, "warning", msg.clone());
                }
            }
        }

        let period_now = prev_start.map_or(period, |p| start - p);
        prev_start = Some(start);
        if k > 0 {
            periods.push(period_now);
        }
        jitters.push(jitter);
        let compute_time = compute_a + c1.elapsed().as_secs_f64();
        computes.push(compute_time);
        if let Some(l) = logger.as_deref_mut() {
            l.cycle(CycleRecord {
                cycle: k,
                t: start - t0,
                phase: match phase {
                    Phase::Follow => plan.segment_of(u as usize),
                    Phase::Stop => "stop",
                    Phase::Hold => "hold",
                },
                commanded: cmd.lengths.into(),
                commanded_steps: cmd.steps,
                measured: measured.into(),
                measured_steps: steps,
                tension_set: cmd.tensions_set.into(),
                tension_est: tension_est.map(Into::into),
                pose_set: pose_set.into(),
                pose_est: pose_est.into(),
                pose_true: truth.map(Into::into),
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
        progress.update(u as usize, plan.segment_of(u as usize), live_rate, err);
        k += 1;

        // End conditions.
        if phase == Phase::Follow && u >= last {
            outcome = Some(Outcome::Completed);
            break;
        }
        if phase == Phase::Hold {
            match &stop_reason {
                Some((Outcome::Interrupted { .. }, _)) if cfg.hold_after_interrupt && !interrupts.terminated() => {}
                Some((o, _)) => {
                    outcome = Some(o.clone());
                    break;
                }
                None => {}
            }
        }
    }
    let outcome = outcome.unwrap_or(Outcome::Completed);
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_ns()) {
        (Some(a), Some(b)) if k > 0 => Some((b - a) as f64 / 1e3 / k as f64),
        _ => None,
    };
    let duration = (last_start - first_start).max(0.0);
    let achieved = if duration > 0.0 { (k.saturating_sub(1)) as f64 / duration } else { 0.0 };
    let wire = cdpr_servo::timing::transfer_time(cdpr_servo::timing::cycle_bytes(4, 2, 15), rig.baud).as_secs_f64();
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
        slack_samples,
        over_tension_samples: over_samples,
        faults,
        bus_retries: rig.bus.stats().cycle.retries - retries0,
        fallback_reads: rig.bus.stats().fallback_reads - fallback0,
    };
    Ok((outcome, stats))
}
