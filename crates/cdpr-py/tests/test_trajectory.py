"""Trajectory sampling: paths timed by rest-to-rest profiles (cdpr-math.md section 9)."""

import numpy as np
import pytest

import cdpr


def test_seed_circle_with_a_trapezoid(robot):
    tr = robot.sample_trajectory(cdpr.Path.seed_circle(), period=0.01, speed=0.2, acceleration=1.0, profile="trapezoid")
    d = 2 * np.pi * cdpr.SEED_CIRCLE_RADIUS
    # Trapezoid, D >= V^2 / A: T = D / V + V / A.
    assert tr.duration == pytest.approx(d / 0.2 + 0.2 / 1.0, rel=1e-12)
    assert tr.t[0] == 0.0 and tr.t[-1] == tr.duration
    assert np.allclose(np.diff(tr.t)[:-1], 0.01, rtol=0, atol=1e-12) and 0 < tr.t[-1] - tr.t[-2] <= 0.01
    assert tr.poses.shape == (len(tr.t), 3) and tr.velocities.shape == tr.poses.shape
    r = np.hypot(tr.poses[:, 0] - cdpr.SEED_CIRCLE_CENTRE[0], tr.poses[:, 1] - cdpr.SEED_CIRCLE_CENTRE[1])
    assert np.abs(r - cdpr.SEED_CIRCLE_RADIUS).max() < 1e-12
    assert tr.s[-1] == pytest.approx(d) and tr.s_dot.max() == pytest.approx(0.2)
    assert np.abs(tr.velocities[[0, -1]]).max() < 1e-12  # rest to rest
    # The samples feed the other methods directly.
    assert robot.tensions(tr.poses).feasible.all()


def test_line_times_match_the_reference_profiles(robot):
    # D = 0.7 m, V = 0.2 m/s, A = 1 m/s^2, J = 10 m/s^3: 3.70 s trapezoid, 3.80 s S-curve.
    line = cdpr.Path.line([-0.4, -0.1, 0.0], [0.3, -0.1, 0.0])
    trap = robot.sample_trajectory(line, 0.005, 0.2, 1.0, profile="trapezoid")
    s = robot.sample_trajectory(line, 0.005, 0.2, 1.0, jerk=10.0)
    assert trap.duration == pytest.approx(3.70, abs=1e-9)
    assert s.duration == pytest.approx(3.80, abs=1e-9)
    assert np.abs(s.poses[:, 1] + 0.1).max() < 1e-12
    t, poses = s
    assert np.array_equal(poses[-1], [0.3, -0.1, 0.0])


def test_motor_limits_cap_the_cable_speeds(robot):
    cap = 0.08
    tr = robot.sample_trajectory(cdpr.Path.seed_circle(), 0.01, 0.3, 1.0, jerk=10.0, cable_speed_max=cap)
    assert tr.speed_cap is not None and tr.speed_cap < 0.3
    speeds = robot.cable_speeds(tr.poses, tr.velocities)
    # On the seed circle |dL/ds| <= 1 and the cap is sampled on a fine grid (1e-5 relative).
    assert np.abs(speeds).max() <= cap * (1 + 1e-4)
    assert np.abs(speeds).max() > 0.9 * cap


def test_polyline_and_circle_paths(robot):
    pts = np.array([[-0.3, -0.2, 0.0], [0.1, -0.2, 0.0], [0.1, 0.2, 0.1]])
    tr = robot.sample_trajectory(cdpr.Path.polyline(pts), 0.01, 0.1, 0.5, profile="trapezoid")
    assert tr.s[-1] == pytest.approx(0.8) and np.allclose(tr.poses[-1], pts[-1])
    c = cdpr.Path.circle((0.0, 0.0), 0.1, direction=-1, laps=0.5)
    tr = robot.sample_trajectory(c, 0.01, 0.1, 0.5, profile="trapezoid")
    assert np.allclose(tr.poses[-1, :2], [-0.1, 0.0], atol=1e-12)
    assert (tr.poses[1:-1, 1] < 0).all()  # clockwise from angle 0 goes below the x axis


def test_bad_trajectories_are_input_errors(robot):
    with pytest.raises(cdpr.InputError, match="circle radius -1 must be positive"):
        cdpr.Path.circle((0.0, 0.0), -1.0)
    with pytest.raises(cdpr.InputError, match="the s_curve profile needs jerk"):
        robot.sample_trajectory(cdpr.Path.seed_circle(), 0.01, 0.2, 1.0)
    with pytest.raises(cdpr.InputError, match="unknown profile 'linear'"):
        robot.sample_trajectory(cdpr.Path.seed_circle(), 0.01, 0.2, 1.0, profile="linear")
    with pytest.raises(cdpr.InputError, match="must be positive"):
        robot.sample_trajectory(cdpr.Path.seed_circle(), 0.0, 0.2, 1.0, profile="trapezoid")
    with pytest.raises(cdpr.InputError, match="start must have 3 coordinates"):
        robot.sample_trajectory(cdpr.Path.line([0.0, 0.0], [0.1, 0.0]), 0.01, 0.2, 1.0, profile="trapezoid")
    with pytest.raises(cdpr.InputError, match=r"cable_speed_max must be a number or have shape \(4,\)"):
        robot.sample_trajectory(cdpr.Path.seed_circle(), 0.01, 0.2, 1.0, profile="trapezoid", cable_speed_max=[1.0, 2.0])
