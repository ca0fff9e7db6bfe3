//! Cross-module tests: the motors' speed cap on the seed circle, sampling, and timed derivatives.

use crate::Real;
use nalgebra::SVector;

use super::*;
use crate::kinematics::inverse;
use crate::pattern::PlanarPose;
use crate::seed;

#[test]
fn seed_circle_cap_is_the_cable_speed_limit() {
    // cdpr-math.md section 9: on the seed circle |dL_i/ds| <= 1, and it reaches 1 where a cable is
    // tangent to the circle, so the cap equals the cable speed limit.
    let robot = seed::robot();
    let v = 0.08;
    let cap = motor_speed_cap(&robot, &Circle::seed(), &SVector::repeat(v)).unwrap();
    assert!(cap.ratio <= 1.0 + 1e-12, "ratio {}", cap.ratio); // a unit vector dotted with a unit tangent
    // Sampling every 1 mm misses the exact tangent point by at most 0.5 mm: relative error of the
    // ratio (1 - cos) ~ (0.5 mm / 350 mm)^2 / 2 ~ 1e-6.
    assert!(cap.speed >= v && cap.speed <= v * (1.0 + 1e-5), "cap {} m/s", cap.speed);
    assert!(cap.cable < 4 && cap.s >= 0.0 && cap.s <= Path::<3>::length(&Circle::seed()));
}

#[test]
fn motor_limited_trajectory_never_exceeds_the_cable_speed() {
    let robot = seed::robot();
    let v_cable = 0.05;
    let limits = MotionLimits::REFERENCE; // path speed 0.2 m/s, four times what the cables allow
    let traj =
        Trajectory::with_motor_limits(&robot, Circle::seed(), ProfileKind::SCurve, &limits, &SVector::repeat(v_cable))
            .unwrap();
    let cap = *traj.speed_cap().unwrap();
    assert!(traj.profile().peak_speed() <= cap.speed && cap.speed < limits.speed);
    let period = 0.01;
    let mut prev: Option<(Real, SVector<Real, 4>)> = None;
    let mut fastest = 0.0 as Real;
    for sample in traj.sampler(period).unwrap() {
        let kin = inverse(&robot, &sample.pose).unwrap();
        // Analytic cable speeds at the sample; 1e-5 relative is the sampling slack of the cap (above).
        let speeds = kin.cable_speeds::<PlanarPose>(&sample.velocity);
        assert!(speeds.abs().max() <= v_cable * (1.0 + 1e-5), "{} m/s at t = {}", speeds.abs().max(), sample.t);
        if let Some((t0, l0)) = prev {
            // Mean speed over a period is at most the largest speed within it.
            let mean = (kin.lengths - l0).abs().max() / (sample.t - t0);
            assert!(mean <= v_cable * (1.0 + 1e-5), "mean {mean} m/s at t = {}", sample.t);
            fastest = fastest.max(mean);
        }
        prev = Some((sample.t, kin.lengths));
    }
    // And the cap is not needlessly low: some cable gets within 1 % of its limit during the cruise.
    assert!(fastest > 0.99 * v_cable, "fastest cable {fastest} m/s");
}

#[cfg(feature = "std")] // collects into a Vec
#[test]
fn sampler_starts_at_zero_spaces_by_the_period_and_ends_exactly() {
    let traj = Trajectory::new(Circle::seed(), ProfileKind::SCurve, &MotionLimits::REFERENCE).unwrap();
    let period = 0.004;
    let samples: Vec<Sample<3>> = traj.sampler(period).unwrap().collect();
    let first = samples[0];
    assert_eq!(first.t, 0.0);
    assert_eq!(first.pose, seed::circle_pose(0.0));
    let last = samples[samples.len() - 1];
    assert_eq!(last.t, traj.duration());
    assert_eq!(last.pose, Path::<3>::pose(&Circle::seed(), Path::<3>::length(&Circle::seed())));
    assert_eq!(last.s_dot, 0.0);
    // The end pose is the start pose of a full lap: 2 pi rounding, 1e-15 m.
    assert!((last.pose - first.pose).norm() < 1e-12);
    for (k, w) in samples.windows(2).enumerate() {
        let dt = w[1].t - w[0].t;
        if k + 2 < samples.len() {
            // t = k * period exactly as computed, so the spacing is the period to rounding.
            assert!((dt - period).abs() < 1e-12, "dt {dt} at {k}");
        } else {
            assert!(dt > 0.0 && dt <= period + 1e-12, "last interval {dt}");
        }
    }
    let expect = crate::math::ceil(traj.duration() / period) as usize + 1;
    assert!(samples.len() == expect || samples.len() == expect - 1 || samples.len() == expect + 1);
    let (lo, hi) = traj.sampler(period).unwrap().size_hint();
    assert!(lo <= samples.len() && samples.len() <= hi.unwrap());
    assert!(traj.sampler(0.0).is_err() && traj.sampler(Real::NAN).is_err());
}

#[cfg(feature = "std")] // collects into a Vec
#[test]
fn sampler_period_dividing_the_duration_gives_no_duplicate_end() {
    // Reference example: T = 3.8 s; with a 0.1 s period the last regular time is 3.8 s itself.
    let line = Line::new::<PlanarPose>(SVector::from([0.0, 0.0, 0.0]), SVector::from([0.7, 0.0, 0.0])).unwrap();
    let traj = Trajectory::new(line, ProfileKind::SCurve, &MotionLimits::REFERENCE).unwrap();
    let samples: Vec<_> = traj.sampler(0.1).unwrap().collect();
    assert_eq!(samples.len(), 39); // t = 0.0, 0.1, ..., 3.8
    assert_eq!(samples[38].t, traj.duration());
    assert_eq!(samples[38].pose, SVector::from([0.7, 0.0, 0.0]));
}

#[test]
fn sample_velocity_and_acceleration_are_time_derivatives() {
    let c = Circle::new([-0.1, 0.0], 0.2, 0.5, -1, 0.75, 0.1).unwrap();
    let traj: Trajectory<Circle, 3> = Trajectory::new(c, ProfileKind::SCurve, &MotionLimits::REFERENCE).unwrap();
    let h = 1e-5;
    // Times inside the phases: at a phase joint the jerk jumps and a central difference of the
    // velocity is off by ~J h / 4.
    for t in [0.05, 0.25, 1.0, traj.duration() - 0.15] {
        let (a, b, m) = (traj.sample(t - h), traj.sample(t + h), traj.sample(t));
        let fd_v = (b.pose - a.pose) / (2.0 * h);
        let fd_a = (b.velocity - a.velocity) / (2.0 * h);
        // Central differences: truncation ~h^2 * |x'''| (jerk 10 m/s^3 plus curvature terms) ~ 1e-9,
        // rounding 1e-16 / h ~ 1e-11; the profile's phase joints are C2 in s for the S-curve.
        assert!((m.velocity - fd_v).norm() < 1e-7, "velocity at {t}");
        assert!((m.acceleration - fd_a).norm() < 1e-6, "acceleration at {t}");
    }
}

#[test]
fn pose_move_reaches_its_target_within_the_cable_limits() {
    let robot = seed::robot();
    let (x0, x1) = (seed::circle_pose(0.0), seed::circle_pose(crate::consts::PI));
    let traj =
        pose_move(&robot, x0, x1, ProfileKind::Trapezoid, &MotionLimits::REFERENCE, &SVector::repeat(0.1)).unwrap();
    assert_eq!(traj.sample(0.0).pose, x0);
    assert_eq!(traj.sample(traj.duration()).pose, x1);
    for k in 0..=1000 {
        let s = traj.sample(traj.duration() * k as Real / 1000.0);
        let speeds = inverse(&robot, &s.pose).unwrap().cable_speeds::<PlanarPose>(&s.velocity);
        // The cap is sampled every 0.7 mm on this 700 mm line; 1e-5 relative slack as above.
        assert!(speeds.abs().max() <= 0.1 * (1.0 + 1e-5));
    }
    // A turn in place is a move too (rotation weighted by the platform's reach).
    let x2 = SVector::from([x0[0], x0[1], 0.3]);
    let turn = pose_move(&robot, x0, x2, ProfileKind::SCurve, &MotionLimits::REFERENCE, &SVector::repeat(0.1)).unwrap();
    assert_eq!(turn.sample(turn.duration()).pose, x2);
}

#[test]
fn paths_outside_the_frame_name_the_arc_length() {
    let robot = seed::robot();
    let big = Circle::new([0.0, 0.0], 2.0, 0.0, 1, 1.0, 0.0).unwrap();
    let err = motor_speed_cap(&robot, &big, &SVector::repeat(0.1)).unwrap_err();
    assert!(matches!(err, TrajectoryError::Kinematics { s, .. } if s == 0.0));
    assert!(motor_speed_cap(&robot, &Circle::seed(), &SVector::repeat(-0.1)).is_err());
    // A NaN path limit is an error, not replaced by the motors' cap.
    let nan = MotionLimits { speed: Real::NAN, ..MotionLimits::REFERENCE };
    let v = SVector::repeat(0.1);
    assert!(matches!(
        Trajectory::with_motor_limits(&robot, Circle::seed(), ProfileKind::SCurve, &nan, &v),
        Err(TrajectoryError::NotFinite { what: "speed" })
    ));
    let nan = MotionLimits { acceleration: Real::NAN, ..MotionLimits::REFERENCE };
    assert!(Trajectory::with_cable_limits(&robot, Circle::seed(), ProfileKind::Trapezoid, &nan, &v, &v).is_err());
}

#[test]
fn polyline_trajectory_ends_on_the_last_waypoint() {
    let pts = [
        SVector::from([0.0, 0.0, 0.0]),
        SVector::from([0.1, 0.0, 0.0]),
        SVector::from([0.1, 0.1, 0.0]),
        SVector::from([0.0, 0.1, 0.0]),
    ];
    let mut cum = [0.0; 4];
    let pl = Polyline::new::<PlanarPose>(&pts, &mut cum).unwrap();
    let traj = Trajectory::new(&pl, ProfileKind::Trapezoid, &MotionLimits::REFERENCE).unwrap();
    let last = traj.sampler(0.01).unwrap().last().unwrap();
    assert_eq!(last.pose, pts[3]);
    // Trapezoid over 0.3 m: 0.3 / 0.2 + 0.2 / 1 = 1.7 s (closed form, rounding only).
    assert!((traj.duration() - 1.7).abs() < 1e-12);
}

#[cfg(feature = "std")]
#[test]
fn boxed_paths_let_callers_choose_the_shape_at_run_time() {
    // The CLI picks circle, line or file at run time: one trajectory type for all of them.
    let line = Line::new::<PlanarPose>(seed::circle_pose(0.0), seed::circle_pose(1.0)).unwrap();
    let shapes: Vec<Box<dyn Path<3>>> = vec![Box::new(Circle::seed()), Box::new(line)];
    for shape in shapes {
        let end = shape.pose(shape.length());
        let traj = Trajectory::new(shape, ProfileKind::SCurve, &MotionLimits::REFERENCE).unwrap();
        assert_eq!(traj.sample(traj.duration()).pose, end);
    }
}

#[test]
fn cable_speed_from_the_servo_speed() {
    // One servo turn per second (4096 steps/s) winds one helix length per second (winch.rs).
    let w = seed::WINCH;
    assert!((cable_speed_from_servo(&w, 4096.0).unwrap() - w.length_per_rev()).abs() < 1e-15);
    assert!(cable_speed_from_servo(&w, -1.0).is_err());
}

#[test]
fn cable_acceleration_limits_hold_on_the_sampled_trajectory() {
    // A slow-accelerating winch (0.05 m/s^2) on the seed circle at up to 0.1 m/s of cable.
    let robot = seed::robot();
    let (v_cable, a_cable) = (0.1, 0.05);
    for kind in [ProfileKind::Trapezoid, ProfileKind::SCurve] {
        let traj = Trajectory::with_cable_limits(
            &robot,
            Circle::seed(),
            kind,
            &MotionLimits::REFERENCE,
            &SVector::repeat(v_cable),
            &SVector::repeat(a_cable),
        )
        .unwrap();
        let acc = *traj.accel_cap().unwrap();
        assert!(acc.acceleration < 1.0 && acc.speed <= 0.1); // both limits bind before the path's own
        let peaks = check::cable_peaks(&robot, &traj, 0.005).unwrap();
        for i in 0..4 {
            // The bound |L'| A + |L''| V^2 is conservative; its inputs are sampled every 1 mm (1e-5
            // relative, as for the speed cap) and L'' is a central difference over 1 mm on a 350 mm
            // circle ((h/R)^2 ~ 1e-5). The peaks' own differences over 0.1 ms add ~J h^2 ~ 1e-7.
            assert!(peaks.acceleration[i] <= a_cable * (1.0 + 1e-4), "{kind:?} cable {i}: {}", peaks.acceleration[i]);
            assert!(peaks.speed[i] <= v_cable * (1.0 + 1e-5));
        }
        // And the bound is not far off: some cable uses more than half of its acceleration limit.
        assert!(peaks.acceleration.max() > 0.5 * a_cable, "{kind:?}: {}", peaks.acceleration.max());
    }
}
