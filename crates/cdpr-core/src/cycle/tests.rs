//! The cycle's own facts: supervision of every cable and servo, and no panic from any input.

use crate::Real;
use nalgebra::SVector;
use proptest::prelude::*;

use super::*;
use crate::control::ControlKind;
use crate::kinematics::inverse;
use crate::seed;
use crate::sensing::TensionSensor;
use crate::stretch::rest_length;
use crate::tension::{Choice, exact};

/// Readings of servos holding the platform still at `pose` under its closed-form tensions, as the
/// nominal calibration reads them (load = tension / gain).
pub(crate) fn still_readings(pose: SVector<Real, 3>) -> [Reading; 4] {
    try_still_readings(pose).expect("a pose the seed robot can hold")
}

/// [`still_readings`], `None` where the robot cannot hold the pose (no kinematics, steps out of range).
fn try_still_readings(pose: SVector<Real, 3>) -> Option<[Reading; 4]> {
    let robot = seed::robot();
    let k = inverse(&robot, &pose).ok()?;
    let f = exact(&k.structure, &SVector::zeros(), robot.limits(), Choice::ClampedClosedForm).ok()?.tensions;
    let sensor = TensionSensor::nominal(&robot);
    let mut out = [Reading::default(); 4];
    for (i, r) in out.iter_mut().enumerate() {
        let c = robot.cable(i);
        let steps = c.winch.steps(i, rest_length(k.lengths[i], f[i], c.ea)).ok()?;
        let load = (f[i] / sensor.servos[i].newton_per_count).round() as i32;
        *r = Reading { position: steps, speed: 0, load, status: 0, goal: steps };
    }
    Some(out)
}

fn cycle(kind: ControlKind) -> Cycle<3, 4> {
    let robot = seed::robot();
    Cycle::new(&robot, CycleConfig::new(kind, 1e-3), TensionSensor::nominal(&robot), seed::circle_pose(0.0)).unwrap()
}

#[test]
fn still_readings_give_back_the_pose_and_tensions_and_no_stop() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut c = cycle(ControlKind::Hybrid);
    let r = still_readings(p);
    let out = c.step(&robot, 0.0, &SetPoint::still(p), &r);
    assert_eq!(out.stop, None, "{:?}", out.flags);
    // One step of quantisation is 0.025 mm of cable: the pose estimate is within 0.05 mm.
    assert!(out.tracking_error < 5e-5, "{}", out.tracking_error);
    // A load count is 0.18 N: the estimate is within half of it of the closed-form tensions.
    assert!(
        (out.tensions_est - out.tensions_set).abs().max() < 0.1 + 0.09,
        "{} vs {}",
        out.tensions_est,
        out.tensions_set
    );
    assert!(out.goals.is_some());
}

#[test]
fn every_cable_is_supervised_for_slack_and_over_tension_after_the_grace_time() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    for cable in 0..4 {
        for (load_scale, slack) in [(0.0, true), (3.0, false)] {
            let mut c = cycle(ControlKind::Tension);
            let mut r = still_readings(p);
            // 0: no load at all (slack); x3: 3 x ~10 N > 1.2 f_max = 24 N on the cables that carry > 8 N.
            r[cable].load = (r[cable].load as Real * load_scale) as i32;
            if !slack && (r[cable].load as Real * TensionSensor::nominal(&robot).servos[cable].newton_per_count) < 24.0
            {
                r[cable].load = (25.0 / TensionSensor::nominal(&robot).servos[cable].newton_per_count) as i32;
            }
            let mut first = None;
            for k in 0..400 {
                let out = c.step(&robot, k as Real * 1e-3, &SetPoint::still(p), &r);
                for g in 0..4 {
                    r[g].goal = out.goals.unwrap()[g];
                }
                if let Some(stop) = out.stop {
                    first = Some((k, stop));
                    break;
                }
            }
            let (k, reason) = first.unwrap_or_else(|| panic!("cable {cable} slack {slack}: no stop"));
            // The first reading enters the filter as it is, so the condition holds from the first cycle
            // (1 ms counted) and the 100 ms grace ends at cycle 99; never sooner, and not much later.
            assert!((99..110).contains(&k), "cable {cable}: stop after {k} ms: {reason}");
            match reason {
                StopReason::Slack { cable: c, .. } => assert!(slack && c == cable, "{reason}"),
                StopReason::OverTension { cable: c, .. } => assert!(!slack && c == cable, "{reason}"),
                other => panic!("cable {cable}: {other}"),
            }
        }
    }
}

#[test]
fn every_alarm_bit_stops_at_once_and_is_named() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    for (bit, name) in
        [(0x01, "voltage"), (0x02, "angle sensor"), (0x04, "overheat"), (0x08, "over-current"), (0x20, "overload")]
    {
        let mut c = cycle(ControlKind::Position);
        let mut r = still_readings(p);
        r[2].status = bit;
        let out = c.step(&robot, 0.0, &SetPoint::still(p), &r);
        assert_eq!(out.stop, Some(StopReason::Alarm { cable: 2, bits: bit }));
        let text = std::format!("{}", out.stop.unwrap());
        assert!(text.contains(name) && text.contains("cable 3"), "{text}");
        assert_eq!(out.flags.alarm, 0b0100);
    }
}

#[test]
fn a_goal_not_held_is_caught_in_three_cycles() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut c = cycle(ControlKind::Position);
    let mut r = still_readings(p);
    let held = r[1].goal;
    for k in 0..10 {
        let out = c.step(&robot, k as Real * 1e-3, &SetPoint::still(p), &r);
        if let Some(reason) = out.stop {
            assert!(matches!(reason, StopReason::GoalNotHeld { cable: 1, .. }), "{reason}");
            // The first comparison is at the second cycle; three mismatches in a row stop.
            assert_eq!(k, 3, "{reason}");
            return;
        }
        // Servo 2 keeps its old goal (a lost SYNC_WRITE, or one clamped out of multi-turn range) while
        // the others take theirs; the position controller moves every goal by the homing stretch.
        for g in 0..4 {
            r[g].goal = if g == 1 { held + 500 } else { out.goals.unwrap()[g] };
        }
    }
    panic!("no stop");
}

#[test]
fn tracking_error_above_the_limit_stops() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut c = cycle(ControlKind::Position);
    let r = still_readings(p);
    // The set pose is 20 mm from where the encoders put the platform; the limit is 15 mm.
    let far = p + SVector::from([0.02, 0.0, 0.0]);
    let out = c.step(&robot, 0.0, &SetPoint::still(far), &r);
    assert!(matches!(out.stop, Some(StopReason::Tracking { .. })), "{:?}", out.stop);
    assert!((out.tracking_error - 0.02).abs() < 1e-4);
}

#[test]
fn encoders_that_fit_no_pose_stop_as_a_lost_estimate_after_the_grace() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut c = cycle(ControlKind::Tension);
    let mut r = still_readings(p);
    // Cable 1 reads 0.5 m longer than the others allow: no pose has these four lengths.
    r[0].position += (0.5 / robot.cable(0).winch.length_per_step()) as i32;
    let mut first = None;
    for k in 0..300 {
        let out = c.step(&robot, k as Real * 1e-3, &SetPoint::still(p), &r);
        assert!(out.flags.estimate_lost, "cycle {k}: FK must not converge");
        for g in 0..4 {
            r[g].goal = out.goals.unwrap()[g];
        }
        if let Some(stop) = out.stop {
            first = Some((k, stop));
            break;
        }
    }
    let (k, reason) = first.expect("a lost estimate stops");
    assert!(matches!(reason, StopReason::EstimateLost { .. }), "{reason}");
    // Counted from the first cycle (1 ms), the 100 ms grace ends at cycle 99.
    assert!((99..102).contains(&k), "{k}");
}

#[test]
fn a_hybrid_cycle_without_a_tension_estimate_stops_at_once() {
    let robot = seed::robot();
    let p = seed::circle_pose(0.0);
    let mut sensor = TensionSensor::nominal(&robot);
    // A calibration that gives no number (a file's NaN slipped through): no estimate to close the
    // force loop on.
    sensor.servos[2].newton_per_count = Real::NAN;
    let mut c = Cycle::new(&robot, CycleConfig::new(ControlKind::Hybrid, 1e-3), sensor, p).unwrap();
    let out = c.step(&robot, 0.0, &SetPoint::still(p), &still_readings(p));
    // At the first cycle: the supervisor's NaN-as-over-tension waits for its grace, this does not.
    assert_eq!(out.stop, Some(StopReason::NoTensionEstimate));
    // Open-loop tension control does not need the estimate: it still plans and sends goals.
    let mut c = Cycle::new(&robot, CycleConfig::new(ControlKind::Tension, 1e-3), sensor, p).unwrap();
    let out = c.step(&robot, 0.0, &SetPoint::still(p), &still_readings(p));
    assert!(out.goals.is_some());
}

/// A reading of one servo: mostly the still readings at the pose (a consistent robot), sometimes
/// anything.
fn reading_at(still: Reading, noise: (i32, i32, i32), status: u8, wild: Option<Reading>) -> Reading {
    wild.unwrap_or(Reading {
        position: still.position + noise.0,
        speed: noise.1,
        load: still.load + noise.2,
        status,
        goal: still.goal,
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// Readings, set-points, times and gains, mostly of a robot in a sound state (poses inside the
    /// frame, consistent encoders, clear status bits) and sometimes not: the cycle never panics; when
    /// it asks for no stop its goals are within the servos' multi-turn range; with a non-finite
    /// set-point or time it asks to stop. (Counted once: 423 of 786 steps asked for no stop, so the
    /// goals are checked in over half the cases, not only the stop in nearly all of them.)
    #[test]
    fn the_cycle_never_panics_and_sends_only_goals_the_servos_take(
        x in prop_oneof![9 => -(0.45 as Real)..0.35, 1 => -(2.0 as Real)..2.0],
        y in prop_oneof![9 => -(0.45 as Real)..0.55, 1 => -(2.0 as Real)..2.0],
        phi in prop_oneof![9 => -(0.05 as Real)..0.05, 1 => -(1.0 as Real)..1.0],
        bad_pose in prop_oneof![19 => Just(None), 1 => prop_oneof![Just(Some(Real::NAN)), Just(Some(Real::INFINITY))]],
        noise in proptest::array::uniform4((-3i32..3, -50i32..50, -5i32..5)),
        status in proptest::array::uniform4(prop_oneof![19 => Just(0u8), 1 => 0u8..=255]),
        wild in proptest::array::uniform4(prop_oneof![19 => Just(None), 1 => (-40000i32..40000, -5000i32..5000,
            -1100i32..1100, 0u8..=255, -40000i32..40000).prop_map(|(position, speed, load, status, goal)| {
            Some(Reading { position, speed, load, status, goal })
        })]),
        acc in prop_oneof![19 => -(2.0 as Real)..2.0, 1 => Just(Real::NAN)],
        t in prop_oneof![19 => (0.0 as Real)..10.0, 1 => prop_oneof![Just(Real::NAN), Just(-1.0)]],
        gain in prop_oneof![19 => (0.0 as Real)..100.0, 1 => prop_oneof![Just(Real::NAN), Just(-1.0)]],
        margin in prop_oneof![19 => (0.0 as Real)..2.0, 1 => (2.0 as Real)..12.0, 1 => Just(Real::NAN)],
        kind in 0usize..3,
    ) {
        let robot = seed::robot();
        let kind = [ControlKind::Position, ControlKind::Tension, ControlKind::Hybrid][kind];
        let mut config = CycleConfig::new(kind, 1e-3);
        config.control.force_gain = gain;
        config.control.tension_margin = margin;
        let pose = SVector::from([x, y, phi]);
        let Ok(mut c) = Cycle::new(&robot, config, TensionSensor::nominal(&robot), pose) else {
            // A refused setting is an error, never a panic: that is the property.
            return Ok(());
        };
        // Consistent readings where the pose has inverse kinematics, else the seed circle's.
        let still = try_still_readings(pose).unwrap_or_else(|| still_readings(seed::circle_pose(0.0)));
        let readings: [Reading; 4] = core::array::from_fn(|i| reading_at(still[i], noise[i], status[i], wild[i]));
        let mut set = SetPoint::still(pose);
        set.acceleration[0] = acc;
        if let Some(b) = bad_pose {
            set.pose[1] = b;
        }
        let finite = set.pose.iter().all(|v| v.is_finite()) && acc.is_finite() && t.is_finite();
        for k in 0..3 {
            let tk = t + k as Real * 1e-3;
            let out = c.step(&robot, tk, &set, &readings);
            if !finite {
                prop_assert!(out.stop.is_some(), "a non-finite input asks to stop");
            }
            if out.stop.is_none() {
                let goals = out.goals.expect("no stop: goals to send");
                for g in goals {
                    prop_assert!(g.abs() <= crate::winch::MAX_STEPS, "goal {g} beyond the multi-turn range");
                }
                prop_assert!(out.speeds.iter().all(|v| (0..=32767).contains(v)));
            }
        }
    }
}

#[test]
fn a_wall_plotter_holds_its_pen_with_the_tensions_of_its_weight() {
    // Two cables, two degrees of freedom, gravity along -y: the planned tensions are the unique
    // solution of A f + m g = 0, solved here by hand (Cramer) from the unit vectors to the anchors.
    let d = crate::description::Description::from_toml(include_str!("../../../../examples/robots/wall-plotter.toml"))
        .unwrap();
    let robot = d.build::<crate::PlanarPoint, 2, 2>().unwrap();
    let platform = d.platform_model::<crate::PlanarPoint, 2>().unwrap().unwrap();
    let pose = SVector::<Real, 2>::from([0.15, -0.5]);
    let (m, g) = (0.25, 9.81);
    let u = |ax: Real| {
        let (dx, dy) = (ax - pose[0], 0.0 - pose[1]);
        let n = (dx * dx + dy * dy).sqrt();
        (dx / n, dy / n)
    };
    let ((u1x, u1y), (u2x, u2y)) = (u(-0.6), u(0.6));
    // f1 u1 + f2 u2 = (0, m g).
    let det = u1x * u2y - u2x * u1y;
    let f1 = (0.0 * u2y - u2x * m * g) / det;
    let f2 = (u1x * m * g - u1y * 0.0) / det;

    let sensor = TensionSensor::nominal(&robot);
    let kin = inverse(&robot, &pose).unwrap();
    let f = [f1, f2];
    let readings: [Reading; 2] = core::array::from_fn(|i| {
        let c = robot.cable(i);
        let steps = c.winch.steps(i, rest_length(kin.lengths[i], f[i], c.ea)).unwrap();
        let load = (f[i] / sensor.servos[i].newton_per_count).round() as i32;
        Reading { position: steps, speed: 0, load, status: 0, goal: steps }
    });
    for kind in [ControlKind::Position, ControlKind::Tension, ControlKind::Hybrid] {
        let mut config = CycleConfig::new(kind, 1e-2);
        config.platform = platform;
        let mut c = Cycle::new(&robot, config, sensor, pose).unwrap();
        let out = c.step(&robot, 0.0, &SetPoint::still(pose), &readings);
        assert_eq!(out.stop, None, "{kind:?}: {:?}", out.flags);
        // The planned tensions are the statics of the weight: equal to the hand solve to rounding.
        assert!((out.tensions_set[0] - f1).abs() < 1e-9 && (out.tensions_set[1] - f2).abs() < 1e-9, "{kind:?}");
        // One load count is ~0.18 N: the estimate is within half a count (plus rounding) of them.
        assert!((out.tensions_est - out.tensions_set).abs().max() < 0.1, "{kind:?}: {}", out.tensions_est);
    }
    // Without the weight (the bare statics), 2 cables cannot hold any wrench but zero: no tension
    // within [f_min, f_max] balances it, the cycle says so, and its tensions are not the weight's.
    let mut c = Cycle::new(&robot, CycleConfig::new(ControlKind::Tension, 1e-2), sensor, pose).unwrap();
    let out = c.step(&robot, 0.0, &SetPoint::still(pose), &readings);
    // (The weight's are 1.66 and 2.06 N here; anything else differs by more than a load count.)
    assert!((out.tensions_set - SVector::from(f)).abs().max() > 0.18, "{:?}", out.tensions_set);
    assert!(out.flags.infeasible, "{:?}", out.flags);
}

#[test]
fn the_distance_of_two_orientations_is_the_angle_between_them_even_at_the_zyz_singularity() {
    let d =
        crate::description::Description::from_toml(include_str!("../../../../examples/robots/ipanema-8.toml")).unwrap();
    let robot = d.build::<crate::SpatialPose, 6, 8>().unwrap();
    let level = SVector::<Real, 6>::from([0.0, 0.0, 0.6, 0.0, 0.0, 0.0]);
    // beta = 0 with alpha = -gamma is the identity again: its angles differ by 0.42 rad, it does not.
    let same = SVector::<Real, 6>::from([0.0, 0.0, 0.6, 0.3, 0.0, -0.3]);
    // acos near 1 resolves about 1e-8 rad.
    assert!(pose_distance(&robot, &level, &same) < 1e-7, "{}", pose_distance(&robot, &level, &same));
    // A tilt of 0.1 rad about y (beta) weighs 0.1 rad times the characteristic length.
    let tilted = SVector::<Real, 6>::from([0.0, 0.0, 0.6, 0.0, 0.1, 0.0]);
    let lc = robot.characteristic_length();
    assert!((pose_distance(&robot, &level, &tilted) - 0.1 * lc).abs() < 1e-9);
}
