//! A plan followed on the servo bus, from the armed servos to the outcome: the session's loop on a
//! [`BusShell`], each cycle recorded once ([`Recorder`]) for the caller's log and added up
//! ([`Stats`]) for the summary.

use std::time::Instant;

use cdpr_core::cycle::{Reading, StopReason};
use cdpr_core::session::{Driver, Ended, Interrupt, Outcome, Phase, SampledPlan, Session, SessionOutput, StopCause};
use cdpr_core::{MotionPattern, Robot};
use cdpr_servo::ServoId;

use crate::record::{CycleRecord, Recorder};
use crate::rig::Rig;
use crate::shell::{BusShell, Hooks};
use crate::stats::{Context, LoopStats, Stats};

/// A stop reason with the servo ID where the reason concerns one servo (servo `ids[i]` drives cable i).
pub fn describe(r: &StopReason, ids: &[ServoId]) -> String {
    match r {
        StopReason::Alarm { cable, .. } | StopReason::GoalNotHeld { cable, .. } => match ids.get(*cable) {
            Some(id) => format!("servo {id}: {r}"),
            None => r.to_string(),
        },
        _ => r.to_string(),
    }
}

/// The outcome in words for a summary (servo IDs named), `None` for a completed run.
pub fn outcome_message(o: &Outcome, ids: &[ServoId], bus_error: Option<&str>) -> Option<String> {
    match o {
        Outcome::Completed => None,
        Outcome::Interrupted(Interrupt::Request) => Some("interrupted: stopped".into()),
        Outcome::Interrupted(Interrupt::Terminate) => Some("interrupted (SIGTERM): stopped".into()),
        Outcome::Interrupted(Interrupt::Release) => Some("interrupted: torque released".into()),
        Outcome::SafetyStop(r) => Some(describe(r, ids)),
        Outcome::BusLost { cable } => Some(match bus_error {
            Some(e) => e.to_string(),
            None => ids.get(*cable).map_or("the bus failed".into(), |id| format!("servo {id} stopped answering")),
        }),
        other => Some(other.to_string()),
    }
}

/// The segment a cycle is in: the plan's, or the session's stop or hold.
pub fn segment<const N: usize, const M: usize>(plan: &SampledPlan<N>, out: &SessionOutput<N, M>) -> &'static str {
    match out.phase {
        Phase::Follow => plan.segment_of(out.progress as usize),
        p => p.name(),
    }
}

/// What the caller sees of a run.
pub struct RunHooks<'a> {
    /// A stop asked for from outside since the last cycle (Ctrl-C, SIGTERM).
    pub request: &'a mut dyn FnMut() -> Option<Interrupt>,
    /// Each cycle's record (for the log, the live view and the progress display).
    pub record: &'a mut dyn FnMut(&CycleRecord, f64),
    /// An event: loop time (s), level (`info`, `warning`, `error`), text.
    pub event: &'a mut dyn FnMut(f64, &'static str, String),
}

/// How a run on the bus ended, and what it measured.
pub struct Run {
    /// The outcome.
    pub outcome: Outcome,
    /// The measurements.
    pub stats: LoopStats,
}

fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Follows `plan` through `session` on `rig`'s servos `ids`, which must be armed (torque on, holding
/// the positions `readings` report). A second-Ctrl-C release takes the torque off.
pub fn follow<P: MotionPattern<N>, const N: usize, const M: usize>(
    rig: &mut Rig,
    ids: [ServoId; M],
    robot: &Robot<P, N, M>,
    plan: &SampledPlan<N>,
    session: &mut Session<N, M>,
    readings: [Reading; M],
    hooks: RunHooks<'_>,
) -> Run {
    let period = plan.period;
    let retries0 = rig.bus.stats().cycle.retries;
    let fallback0 = rig.bus.stats().fallback_reads;
    let baud = rig.baud;
    let clock = rig.clock.name();
    let t0 = rig.clock.now();
    let wall0 = Instant::now();
    let cpu0 = cpu_ns();
    let mut stats = Stats::new();
    let mut recorder = Recorder::new();
    let RunHooks { request, record, event } = hooks;
    let mut observe = |c: &crate::shell::BusCycle<'_, N, M>| {
        let out = c.observed.out;
        let r = recorder.record(robot, c.observed, segment(plan, out), Some(c.feedback), c.truth);
        if let Some(cause) = out.stop_began {
            let msg = match cause {
                StopCause::Safety(r) => describe(&r, &ids),
                other => other.to_string(),
            };
            if matches!(cause, StopCause::Safety(_)) {
                stats.fault(msg.clone());
            }
            event(r.t, "warning", format!("{msg}: decelerating to a stop"));
        }
        stats.add(&r);
        record(&r, out.progress);
    };
    let mut shell = BusShell::new(rig, ids, period, Hooks { request, observe: &mut observe, prompt: None });
    let mut driver = Driver::new(t0, period, readings);
    // The plan's own length plus 10 s for a stop: a run that holds after a Ctrl-C runs until released.
    let ended = loop {
        let cap = plan.samples.len() as u64 + (10.0 / period) as u64;
        match driver.run(session, robot, plan, &mut shell, cap) {
            Ended::Outcome(o) => break o,
            // Holding after a request: on, until the second Ctrl-C or a trigger.
            _ => continue,
        }
    };
    if ended == Outcome::Interrupted(Interrupt::Release) {
        shell.release();
    }
    let label = shell.rig().label.clone();
    let bus_error = shell.last_error.as_ref().map(|e| {
        // A port closed by the other end (a pulled USB adapter, a killed mock) is not one servo's fault.
        if e.is_closed() { format!("lost the port {label}: {e}") } else { format!("bus error on {label}: {e}") }
    });
    drop(shell);
    let wire = cdpr_servo::timing::transfer_time(cdpr_servo::timing::cycle_bytes(M, 6, 15), baud).as_secs_f64();
    let k = stats.cycles();
    let cpu = match (cpu0, cpu_ns()) {
        (Some(a), Some(b)) if k > 0 => Some((b - a) as f64 / 1e3 / k as f64),
        _ => None,
    };
    let ctx = Context {
        clock,
        plan_samples: plan.samples.len(),
        period,
        wall_time_s: wall0.elapsed().as_secs_f64(),
        wire_time: wire,
        cpu_us_per_cycle: cpu,
        bus_retries: rig.bus.stats().cycle.retries - retries0,
        fallback_reads: rig.bus.stats().fallback_reads - fallback0,
    };
    let message = outcome_message(&ended, &ids, bus_error.as_deref());
    Run { outcome: ended, stats: stats.summary(ended.name(), message, &ctx) }
}
