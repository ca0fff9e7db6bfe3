//! The session's own facts: stops decelerate along the plan and hold, every trigger is recorded, the
//! outcome says what happened, and procedures chain on one cycle.

use crate::Real;
use nalgebra::SVector;

use super::*;
use crate::control::ControlKind;
use crate::cycle::tests::still_readings;
use crate::cycle::{CycleConfig, StopReason};
use crate::seed;
use crate::sensing::TensionSensor;

fn session(kind: ControlKind, config: SessionConfig) -> Session<3, 4> {
    let robot = seed::robot();
    let cycle =
        Cycle::new(&robot, CycleConfig::new(kind, 1e-3), TensionSensor::nominal(&robot), seed::circle_pose(0.0))
            .unwrap();
    Session::new(cycle, config).unwrap()
}

/// A straight line along +x at `speed` m/s from the seed circle's start, `n` samples at 1 ms.
fn line(speed: Real, n: usize) -> SampledPlan<3> {
    let p = seed::circle_pose(0.0);
    let mut plan = SampledPlan::new(1e-3);
    plan.push(
        "line",
        (0..n).map(|k| PlanSample {
            pose: p + SVector::from([speed * k as Real * 1e-3, 0.0, 0.0]),
            velocity: SVector::from([speed, 0.0, 0.0]),
            acceleration: SVector::zeros(),
        }),
    );
    plan
}

/// Steps `s` on `plan` with readings that follow the goals (the servos hold what they are sent),
/// calling `each(k, &mut readings, &mut session)` before cycle k; returns every output.
fn drive(
    s: &mut Session<3, 4>,
    plan: &dyn Plan<3>,
    cycles: usize,
    mut each: impl FnMut(usize, &mut [Reading; 4], &mut Session<3, 4>),
) -> std::vec::Vec<SessionOutput<3, 4>> {
    let robot = seed::robot();
    let mut r = still_readings(seed::circle_pose(0.0));
    let mut outs = std::vec::Vec::new();
    for k in 0..cycles {
        each(k, &mut r, s);
        let out = s.step(&robot, k as Real * 1e-3, plan, &r);
        if let Some(g) = out.cycle.goals {
            for i in 0..4 {
                r[i].goal = g[i];
            }
        }
        outs.push(out);
        if out.done.is_some() {
            break;
        }
    }
    outs
}

/// The set-point's speed along the path, m/s.
fn speed(o: &SessionOutput<3, 4>) -> Real {
    o.set.velocity.fixed_rows::<2>(0).norm()
}

#[test]
fn a_request_decelerates_along_the_plan_then_holds_and_the_hold_stays_supervised() {
    let config = SessionConfig { hold_after_interrupt: true, ..Default::default() };
    let mut s = session(ControlKind::Tension, config);
    let plan = line(0.05, 5000);
    let outs = drive(&mut s, &plan, 2000, |k, r, s| {
        if k == 10 {
            s.interrupt(Interrupt::Request);
        }
        if k == 800 {
            r[0].status = 0x04; // overheat while holding
        }
    });
    let done = outs.last().unwrap().done;
    assert_eq!(done, Some(Outcome::SafetyStop(StopReason::Alarm { cable: 0, bits: 0x04 })));
    assert!(outs.len() > 800, "the hold after a request lasts until a safety trigger ({})", outs.len());
    // The speed falls along the path from 50 mm/s to 0 at the stop's deceleration, 0.5 m/s^2: 0.1 s.
    let stop: std::vec::Vec<_> = outs.iter().filter(|o| o.phase == Phase::Stop).collect();
    assert!((95..=105).contains(&stop.len()), "{} stop cycles", stop.len());
    assert!(stop.windows(2).all(|w| speed(w[1]) <= speed(w[0]) + 1e-12), "the speed never rises in a stop");
    assert!(speed(stop[0]) > 0.045 && speed(stop[stop.len() - 1]) < 1e-3);
    // The set pose keeps moving along +x while it slows: half the distance of the full speed.
    let travelled = stop[stop.len() - 1].set.pose[0] - stop[0].set.pose[0];
    assert!((travelled - 0.0025).abs() < 0.0003, "{travelled} m in the stop");
    assert!(outs[200..800].iter().all(|o| o.phase == Phase::Hold && speed(o) == 0.0));
}

#[test]
fn a_trigger_during_a_requested_stop_decides_the_outcome() {
    // Ctrl-C, then an over-tension while decelerating: the run ends as the safety stop it was (exit 5),
    // not as interrupted. At 100 mm/s the stop takes 0.2 s; the over-tension from cycle 20 passes 24 N
    // through the 50 ms filter within about 30 ms and lasts its 100 ms of grace by cycle ~150.
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    let plan = line(0.1, 5000);
    let outs = drive(&mut s, &plan, 2000, |k, r, s| {
        if k == 10 {
            s.interrupt(Interrupt::Request);
        }
        if k == 20 {
            r[1].load *= 4; // about 40 N on a 20 N cable, from here on
        }
    });
    let last = outs.last().unwrap();
    assert!(
        matches!(last.done, Some(Outcome::SafetyStop(StopReason::OverTension { cable: 1, .. }))),
        "{:?}",
        last.done
    );
    // Only one stop began, the requested one; the trigger did not restart it.
    let began: std::vec::Vec<_> = outs.iter().filter_map(|o| o.stop_began).collect();
    assert_eq!(began, [StopCause::Interrupt(Interrupt::Request)]);
}

#[test]
fn terminate_ends_after_the_stop_even_where_a_request_would_hold() {
    let config = SessionConfig { hold_after_interrupt: true, ..Default::default() };
    let mut s = session(ControlKind::Tension, config);
    let plan = line(0.05, 5000);
    let outs = drive(&mut s, &plan, 2000, |k, _, s| {
        if k == 10 {
            s.interrupt(Interrupt::Terminate);
        }
    });
    let last = outs.last().unwrap();
    assert_eq!(last.done, Some(Outcome::Interrupted(Interrupt::Terminate)));
    // Ended at the end of the 0.1 s stop, not held.
    assert!(outs.len() < 200, "{} cycles", outs.len());
    // A SIGTERM during a requested stop that would hold also ends it.
    let mut s = session(ControlKind::Tension, config);
    let outs = drive(&mut s, &plan, 3000, |k, _, s| match k {
        10 => s.interrupt(Interrupt::Request),
        500 => s.interrupt(Interrupt::Terminate),
        _ => {}
    });
    assert_eq!(outs.last().unwrap().done, Some(Outcome::Interrupted(Interrupt::Terminate)));
    assert!((500..510).contains(&outs.len()), "{}", outs.len());
}

#[test]
fn release_ends_at_once() {
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    let outs = drive(&mut s, &line(0.05, 5000), 100, |k, _, s| {
        if k == 5 {
            s.interrupt(Interrupt::Release);
        }
    });
    assert_eq!(outs.len(), 6);
    assert_eq!(outs[5].done, Some(Outcome::Interrupted(Interrupt::Release)));
}

/// A plan that has received only its first `arrived` samples.
struct Streaming {
    plan: SampledPlan<3>,
    arrived: usize,
}

impl Plan<3> for Streaming {
    fn period(&self) -> Real {
        self.plan.period
    }
    fn len(&self) -> usize {
        self.plan.samples.len()
    }
    fn sample(&self, k: usize) -> PlanSample<3> {
        assert!(k < self.arrived, "sample {k} read before it arrived ({})", self.arrived);
        self.plan.samples[k]
    }
    fn available(&self) -> usize {
        self.arrived
    }
}

#[test]
fn an_underrun_slows_along_the_samples_that_arrived_and_is_reported() {
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    // 200 of 5000 samples arrive, and no more: the session slows down within them and holds.
    let plan = Streaming { plan: line(0.05, 5000), arrived: 200 };
    let outs = drive(&mut s, &plan, 1000, |_, _, _| {});
    let last = outs.last().unwrap();
    assert_eq!(last.done, Some(Outcome::PlanUnderrun { needed: 200 }));
    let stop: std::vec::Vec<_> = outs.iter().filter(|o| o.phase == Phase::Stop).collect();
    assert!(stop.len() >= 2, "a slow-down, not a freeze: {} stop cycles", stop.len());
    assert!(stop.windows(2).all(|w| speed(w[1]) <= speed(w[0]) + 1e-12));
    // Never past the last sample that arrived.
    assert!(outs.iter().all(|o| o.progress <= 199.0 + 1e-9));
}

#[test]
fn failed_transactions_step_on_the_last_readings_until_the_policy_ends_the_session() {
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    for _ in 1..FAILED_TRANSACTIONS {
        assert_eq!(s.transaction_failed(2, false), None);
    }
    s.transaction_ok();
    for _ in 1..FAILED_TRANSACTIONS {
        assert_eq!(s.transaction_failed(2, false), None, "a success in between resets the count");
    }
    assert_eq!(s.transaction_failed(2, false), Some(Outcome::BusLost { cable: 2 }));
    // A port that is gone ends the session at the first failure.
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    assert_eq!(s.transaction_failed(0, true), Some(Outcome::BusLost { cable: 0 }));
}

#[test]
fn a_lost_link_stops_under_control() {
    let mut s = session(ControlKind::Tension, SessionConfig { hold_after_interrupt: true, ..Default::default() });
    let outs = drive(&mut s, &line(0.05, 5000), 1000, |k, _, s| {
        if k == 10 {
            s.link_lost();
        }
    });
    assert_eq!(outs.last().unwrap().done, Some(Outcome::LinkLost));
    assert!(outs.iter().any(|o| o.phase == Phase::Stop));
}

#[test]
fn a_pretension_ramp_from_zero_is_supervised_without_calling_barely_taut_cables_slack() {
    // Homing: the cables are barely taut (no load on the servos) and the plan ramps the tension level
    // from 0 to the robot's own over 1 s, holding the pose.
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    s.begin(Procedure::follow().with_pretension(Pretension { from: 0.0, to: 1.0, floor: 0.0 }));
    let plan = Still::new(p, 1.0, 1e-3);
    let mut r = still_readings(p);
    for x in r.iter_mut() {
        x.load = 0;
    }
    let mut planned = std::vec::Vec::new();
    let mut last = None;
    for k in 0..1200 {
        let out = s.step(&robot, k as Real * 1e-3, &plan, &r);
        planned.push(out.cycle.tensions_set.min());
        // Servos that wound in show their tension as it is planned (a perfect sensor, for the test).
        let sensor = TensionSensor::nominal(&robot);
        for i in 0..4 {
            r[i].goal = out.cycle.goals.unwrap()[i];
            if k < 600 {
                r[i].load = (out.cycle.tensions_set[i] / sensor.servos[i].newton_per_count).round() as i32;
            }
        }
        last = Some(out);
        if out.done.is_some() {
            break;
        }
    }
    // The plan starts at nothing and rises to the full level's planned tensions (>= f_min + margin).
    assert!(planned[0] < 1e-9, "{}", planned[0]);
    assert!(planned.windows(2).all(|w| w[1] >= w[0] - 1e-9), "the planned tensions rise through the ramp");
    // From cycle 600 the loads stop following (a cable that stays at its 60 % tension, 0.6 f): only
    // when the plan asks for more than the slack factor allows does the supervisor judge; here every
    // estimate stays above 0.5 N, so the ramp completes.
    let last = last.unwrap();
    assert_eq!(last.done, Some(Outcome::Completed), "{:?}", last.cycle.stop);
    // Now a cable that really goes slack during a ramp is caught: its load reads zero from cycle 700.
    let mut s = session(ControlKind::Tension, SessionConfig::default());
    s.begin(Procedure::follow().with_pretension(Pretension { from: 0.0, to: 1.0, floor: 0.0 }));
    let mut r = still_readings(p);
    let mut stop = None;
    for k in 0..1200 {
        let out = s.step(&robot, k as Real * 1e-3, &plan, &r);
        let sensor = TensionSensor::nominal(&robot);
        for i in 0..4 {
            r[i].goal = out.cycle.goals.unwrap()[i];
            let f = if i == 3 && k >= 700 { 0.0 } else { out.cycle.tensions_set[i] };
            r[i].load = (f / sensor.servos[i].newton_per_count).round() as i32;
        }
        if let Some(c) = out.stop_began {
            stop = Some((k, c));
            break;
        }
    }
    let (k, cause) = stop.expect("the slack cable stops the ramp");
    assert!(matches!(cause, StopCause::Safety(StopReason::Slack { cable: 3, .. })), "{cause}");
    // The 50 ms filter takes the estimate from its ~5 N below 0.5 N in 50 ms ln(10), about 0.12 s, then
    // the grace of 0.1 s passes: the stop comes 0.2-0.3 s after the cable fell.
    assert!((900..1000).contains(&k), "{k}");
}

#[test]
fn procedures_chain_on_one_cycle_with_sampling_windows_and_a_frozen_hold() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut s = session(ControlKind::Hybrid, SessionConfig::default());
    let hold = Procedure::step().frozen_from(0.3).sampling(0.5, 1.0);
    assert!(s.begin(hold));
    let plan = Still::new(p, 1.0, 1e-3);
    let mut r = still_readings(p);
    let (mut sampled, mut k, mut done_at) = (0, 0usize, None);
    let mut corrections = std::vec::Vec::new();
    while k < 2000 {
        let out = s.step(&robot, k as Real * 1e-3, &plan, &r);
        for i in 0..4 {
            r[i].goal = out.cycle.goals.unwrap()[i];
        }
        sampled += usize::from(out.sampling);
        if out.sampling {
            corrections.push(*s.cycle().controller().length_correction());
        }
        if out.procedure_done && done_at.is_none() {
            done_at = Some(k);
        }
        assert_eq!(out.done, None, "a step procedure holds at its end");
        k += 1;
        if k == 1500 {
            break;
        }
    }
    // 0.5 s of 1 ms cycles sampled; the procedure is done at its 1 s end, and holds there after.
    assert_eq!(sampled, 500);
    assert_eq!(done_at, Some(1000));
    assert!(corrections.windows(2).all(|w| w[0] == w[1]), "frozen corrections while sampled");
    // The next procedure follows a line from here, on the same cycle, and ends the session.
    assert!(s.begin(Procedure::follow()));
    let plan = line(0.02, 300);
    let mut end = None;
    for j in 0..400 {
        let out = s.step(&robot, (k + j) as Real * 1e-3, &plan, &r);
        for i in 0..4 {
            r[i].goal = out.cycle.goals.unwrap()[i];
        }
        if j == 0 {
            assert_eq!(out.progress, 0.0, "a begun procedure starts at its plan's first sample");
        }
        if let Some(o) = out.done {
            end = Some((j, o));
            break;
        }
    }
    assert_eq!(end, Some((299, Outcome::Completed)));
}

#[test]
fn dither_and_timed_plans_are_smooth_and_end_where_they_began() {
    let p = seed::circle_pose(0.0);
    let d = Dither::new(p, 0.002, 2.0, 4.0, 1e-3);
    assert_eq!(d.len(), 4001);
    // Whole turns: the dither ends on the pose it started from, to rounding of the angle.
    assert!((d.sample(4000).pose - p).norm() < 1e-12);
    // Its velocity is the pose's derivative: central differences at h = 1 ms err by (w h)^2 / 6 of the
    // speed r w = 6.3 mm/s, 1e-8 m/s; 1e-7 leaves rounding room.
    for k in [1, 500, 1999] {
        let fd = (d.sample(k + 1).pose - d.sample(k - 1).pose) / 2e-3;
        assert!((fd - d.sample(k).velocity).norm() < 1e-7, "{k}");
    }
    let robot = seed::robot();
    let to = p + SVector::from([0.05, 0.02, 0.0]);
    let caps = SVector::<Real, 4>::repeat(0.05);
    let limits = crate::trajectory::MotionLimits { speed: 0.02, acceleration: 0.2, jerk: 2.0 };
    let m =
        crate::trajectory::pose_move(&robot, p, to, crate::trajectory::ProfileKind::SCurve, &limits, &caps).unwrap();
    let plan = TimedPlan::new(m, 1e-3);
    assert!((plan.sample(0).pose - p).norm() < 1e-12);
    assert!((plan.sample(plan.len() - 1).pose - to).norm() < 1e-9);
    assert!(plan.sample(plan.len() - 1).velocity.norm() < 1e-9, "rest to rest");
}
