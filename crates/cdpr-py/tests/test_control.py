"""Controller (one cycle at a time) and simulate (the core's plant closing the loop)."""

import numpy as np
import pytest

import cdpr


def hooke(robot, lengths, rest):
    """The tension a cable of rest length ``rest`` carries at length ``lengths`` (Hooke's law), N."""
    return robot.axial_stiffness * (lengths - rest) / rest


def null_vector(robot, pose):
    """The unit null vector h of the 3 x 4 structure matrix A (A h = 0), from its SVD."""
    return np.linalg.svd(robot.structure_matrix(pose))[2][-1]


def test_position_controller_is_ik_minus_a_constant_pretension_stretch(robot, circle):
    c = cdpr.Controller(robot, "position", period=1e-3)
    assert (c.kind, c.period) == ("position", 1e-3)
    first = c.step(circle[0])
    lengths = robot.inverse_kinematics(circle[0])
    stretch = lengths - first["lengths"]
    # The homing stretch makes the first cycle's rest lengths carry the planned tensions by Hooke's law
    # on the rest length, F = EA (L - L0) / L0 (about 1 mm for 12 N on 10 kN); 1e-9 relative is
    # rounding. (The core now stretches by L F / (EA + F), no longer by the first-order L F / EA.)
    f = hooke(robot, lengths, first["lengths"])
    assert np.allclose(f, first["tensions_set"], rtol=1e-9, atol=0), f - first["tensions_set"]
    assert 0.3e-3 < stretch.min() and stretch.max() < 2e-3, stretch
    for pose in circle[1:]:
        cmd = c.step(pose)
        # The stretch is fixed at the first cycle (homing); 1e-12 m is rounding.
        assert np.abs(robot.inverse_kinematics(pose) - cmd["lengths"] - stretch).max() < 1e-12
        assert np.array_equal(cmd["steps"], robot.length_to_steps(cmd["lengths"]))
        assert cmd["status"] == cdpr.Status.FEASIBLE and not cmd["infeasible"]
        assert not cmd["saturated"].any() and not cmd["pose_saturated"]


def test_tension_controller_compensates_the_planned_stretch(robot, circle):
    c = cdpr.Controller(robot, "tension")
    cmd = c.step(circle[1], wrench_set=[0.5, 0.0, 0.0])
    f_set = cmd["tensions_set"]
    # The commanded rest lengths carry F_set at the IK lengths by Hooke's law (cdpr-math.md section 7),
    # to 1e-9 relative (closed form, rounding only); planned inside the limits by the 0.5 N margin.
    lengths = robot.inverse_kinematics(circle[1])
    assert np.allclose(hooke(robot, lengths, cmd["lengths"]), f_set, rtol=1e-9, atol=0)
    assert (f_set >= robot.f_min + 0.5 - 1e-9).all() and (f_set <= robot.f_max - 0.5 + 1e-9).all()
    a = robot.structure_matrix(circle[1])
    assert np.abs(a @ f_set + [0.5, 0.0, 0.0]).max() < 1e-9


def test_hybrid_force_loop_integrates_the_null_space_error_per_second(robot, circle):
    pose = circle[0]
    c = cdpr.Controller(robot, "hybrid")
    assert c.settings["force_gain"] == 20.0  # 1/s, the core's default
    f_set = c.step(pose)["tensions_set"]
    c.reset()
    for _ in range(5):
        c.step(pose, measured_tensions=f_set)
    # Measured equals planned: no force-loop correction accumulates.
    assert np.abs(c.length_correction).max() < 1e-12
    # A constant error dF: the correction is the integral -g_f (L / EA) h (h . dF) dt (the error
    # projected on the null space, so the platform does not move), exact while no bound is reached:
    # 20 /s * 20 ms * 1 m / 10 kN * ~1 N is ~4e-5 m, below the 5 mm bound and the 10 mm/s rate bound.
    # 1e-9 relative covers rounding over 20 sums.
    low = f_set - np.array([0.0, 0.0, 1.0, 0.0])
    h = null_vector(robot, pose)
    lengths = robot.inverse_kinematics(pose)
    expect = -20.0 * 20e-3 * lengths / robot.axial_stiffness * h * (h @ (f_set - low))
    for _ in range(20):
        cmd = c.step(pose, measured_tensions=low)
    assert np.allclose(c.length_correction, expect, rtol=1e-9, atol=1e-15), (c.length_correction, expect)
    assert np.abs(expect).max() > 1e-6
    assert not cmd["saturated"].any()
    # Per-second gains: ten steps of 2 ms give the same correction as twenty of 1 ms.
    d = cdpr.Controller(robot, "hybrid")
    for _ in range(10):
        d.step(pose, measured_tensions=low, dt=2e-3)
    assert np.allclose(d.length_correction, expect, rtol=1e-9, atol=1e-15)
    # With a 0.1 um bound the correction saturates: flagged on every cable that moves, and held there.
    e = cdpr.Controller(robot, "hybrid", max_length_correction=1e-7)
    for _ in range(20):
        sat = e.step(pose, measured_tensions=low)
    assert sat["saturated"].all(), sat["saturated"]
    assert np.allclose(np.abs(e.length_correction), 1e-7, rtol=1e-12, atol=0)
    e.reset()
    assert np.abs(e.length_correction).max() == 0.0


def test_controller_errors(robot, circle):
    with pytest.raises(cdpr.InputError, match="unknown controller kind 'pid'"):
        cdpr.Controller(robot, "pid")
    with pytest.raises(cdpr.InputError, match="unknown gain 'kp'"):
        cdpr.Controller(robot, kp=1.0)
    # The tension filter and supervision are the cycle's: simulate takes them, the controller says so.
    with pytest.raises(cdpr.InputError, match=r"unknown gain 'tension_filter' \(a setting of the control cycle"):
        cdpr.Controller(robot, tension_filter=0.0)
    with pytest.raises(cdpr.InputError, match=r"controller setting `force_gain` = -1 is out of range"):
        cdpr.Controller(robot, force_gain=-1.0)
    with pytest.raises(cdpr.InputError, match=r"period 0 s is out of range: give 0\.0001 to 1 s"):
        cdpr.Controller(robot, period=0.0)
    # A period far below the simulator's step would ask for more plan than memory holds: refused.
    with pytest.raises(cdpr.InputError, match=r"period 0\.000000001 s is out of range: give 0\.0001 to 1 s"):
        cdpr.simulate(robot, period=1e-9)
    c = cdpr.Controller(robot)
    with pytest.raises(cdpr.InputError, match=r"pose_set must have shape \(3,\), got \(2,\)"):
        c.step([0.0, 0.0])
    with pytest.raises(cdpr.InputError, match=r"^step: pose x = 2.0000 m is outside the frame"):
        c.step([2.0, 0.0, 0.0])
    with pytest.raises(cdpr.InputError, match="measured tensions contains NaN"):
        c.step(circle[0], measured_tensions=[np.nan, 1.0, 1.0, 1.0])
    with pytest.raises(cdpr.InputError, match="dt -0.001 s must be finite and non-negative"):
        c.step(circle[0], dt=-1e-3)


def test_a_tension_margin_that_leaves_no_range_is_a_typed_error_naming_the_limits():
    # The seed's cables hold 1..20 N: 10 N off each bound would leave [11, 10] N, no range at all.
    # Every cable is alike, so the first one (cable 1) is the one named.
    with pytest.raises(cdpr.InputError, match=r"cable 1: tension margin 10 N leaves no range inside \[1, 20\] N") as e:
        cdpr.Controller(cdpr.Robot.seed(), "hybrid", tension_margin=10)
    assert isinstance(e.value, cdpr.CdprError)


@pytest.fixture(scope="module")
def short_runs(robot):
    line = cdpr.Path.line([-0.2, -0.1, 0.0], [-0.1, -0.1, 0.0])
    return cdpr.simulate(robot, line, control="all", speed=0.05, acceleration=0.2, jerk=2.0)


def test_simulate_returns_arrays_for_the_three_controllers(short_runs):
    assert list(short_runs) == ["position", "tension", "hybrid"]
    for name, run in short_runs.items():
        k = len(run["time"])
        for key in ("pose", "pose_set", "pose_est"):
            assert run[key].shape == (k, 3), key
        for key in ("tensions", "tensions_est", "tensions_set", "lengths", "slack", "over_tension", "saturated"):
            assert run[key].shape == (k, 4), key
        assert np.allclose(run["error"], run["pose"][:, :2] - run["pose_set"][:, :2], rtol=0, atol=1e-15)
        assert np.allclose(np.diff(run["time"]), 1e-3, rtol=0, atol=1e-12)
        # The run follows the whole line (0.1 m) and ends there, without a safety stop.
        assert run["outcome"] == "completed" and run["stop_reason"] is None, (name, run["stop_reason"])
        assert set(run["phase"]) == {"follow"} and len(run["phase"]) == k
        assert abs(run["progress"][-1] - 0.1) < 1e-9 and np.all(np.diff(run["progress"]) >= -1e-15)
        s = run["summary"]
        # The plant's anchors are 2 mm off the model's and its drums 0.2 % large; 0.1 m from where it was
        # homed that leaves well under their 2 mm (0.63-0.64 mm measured for all three controllers).
        assert s["samples"] == k and s["max_error"] < 2e-3, (name, s)
        assert s["slack_samples"] == 0 and s["infeasible_samples"] == 0, (name, s)
        assert (run["tensions"] > 0).all()
        # The pose estimate (encoders, stretch-corrected, through FK on the uncalibrated model) stays
        # within 2 mm of the true pose: the plant's anchors are 2 mm off and its drums 0.2 % (+-0.1 %) large,
        # its encoders homed at the frame's centre, about 0.2 m from this line (1.0 mm observed).
        assert np.abs(run["pose_est"][:, :2] - run["pose"][:, :2]).max() < 2e-3, name
        # True vs estimated tensions: the summary's statistics are those of the arrays.
        d = run["tensions_est"] - run["tensions"]
        assert np.isclose(s["tension_error_max"], np.abs(d).max(), rtol=1e-12, atol=0)
        assert np.isclose(s["tension_error_rms"], np.sqrt((d**2).mean()), rtol=1e-9, atol=0)
    # Every controller estimates tensions from the servos' own loads (the cycle supervises them in all
    # three). The simulated servos load their position loops with stiction, gear friction and rotor
    # inertia, and their no-load speeds spread by +-5 %, which the nominal back-EMF term does not know
    # (about 30 counts, 5 N, at full speed): moving at 50 mm/s the estimate carries errors of about 2 N,
    # 1.95 N rms over the four cables and at most 2.7 N of bias on a cable against true tensions of
    # 5.9..12.6 N (observed, seed 0; docs/paper-reproduction.md's sweep). The bounds below, 2.5 N rms and
    # 3.5 N bias per cable, leave room for that; a sensor never read (zero) or one off in scale would
    # miss the true 6..13 N by far more.
    for name, run in short_runs.items():
        d = run["tensions_est"] - run["tensions"]
        assert run["summary"]["tension_error_rms"] < 2.5, (name, run["summary"])
        assert (np.abs(d.mean(axis=0)) < 3.5).all(), (name, d.mean(axis=0))
    # (Along this short line the estimate does not follow the true tensions' slow changes, about 1 N per
    # cable: stiction and friction in the servos' loads, which change with the winches' direction,
    # are of the same size; so no correlation is claimed, only the error bounds above.)
    assert not np.array_equal(short_runs["hybrid"]["lengths"], short_runs["tension"]["lengths"])


def test_simulate_is_deterministic_in_its_seed(robot, short_runs):
    line = cdpr.Path.line([-0.2, -0.1, 0.0], [-0.1, -0.1, 0.0])
    again = cdpr.simulate(robot, line, control="position", speed=0.05, acceleration=0.2, jerk=2.0)
    assert np.array_equal(again["pose"], short_runs["position"]["pose"])
    other = cdpr.simulate(robot, line, control="position", seed=1, speed=0.05, acceleration=0.2, jerk=2.0)
    assert not np.array_equal(other["pose"], again["pose"])
    quiet = cdpr.simulate(robot, line, control="position", disturbance=0.0, ideal=True, speed=0.05, acceleration=0.2, jerk=2.0)
    assert quiet["summary"]["max_error"] <= again["summary"]["max_error"]
    with pytest.raises(cdpr.InputError, match="unknown controller kind"):
        cdpr.simulate(robot, line, control=["position", "pd"])


def test_simulate_maps_cycle_gains_and_reports_a_safety_stop(robot):
    # A tracking limit of 0.2 mm (the supervisor's, default 15 mm), passed as a keyword gain: the pose
    # estimate leaves it within the first 0.2 s of the line, and the runner stops along the path
    # (at least min_stop = 50 ms, decelerating at 0.5 m/s^2), then holds and ends the run.
    line = cdpr.Path.line([-0.2, -0.1, 0.0], [-0.1, -0.1, 0.0])
    run = cdpr.simulate(robot, line, control="hybrid", calibrate=False, tracking_limit=2e-4,
                        speed=0.05, acceleration=0.2, jerk=2.0)
    assert run["outcome"] == "safety_stop"
    assert run["stop_reason"].startswith("tracking error") and "limit of 0.2 mm" in run["stop_reason"]
    phase = np.array(run["phase"])
    first = int(np.argmax(phase != "follow"))
    # The trigger is the cycle the stop began; the phases run follow, stop, hold, in that order.
    assert run["tracking"][first] and not run["tracking"][:first].any()
    assert phase[first] == "stop" and phase[-1] == "hold"
    assert (phase[:first] == "follow").all() and (phase[first:-1] == "stop").all()
    assert 0.05 - 2e-3 <= (phase == "stop").sum() * 1e-3 <= 0.05 + 2e-3
    # Stopped short of the end of the 0.1 m line, with the set pose at rest (below 1 um per cycle).
    assert run["progress"][-1] < 0.05
    assert np.abs(np.diff(run["pose_set"][-3:, :2], axis=0)).max() < 1e-6
    with pytest.raises(cdpr.InputError, match="unknown gain 'kp'"):
        cdpr.simulate(robot, line, control="position", kp=1.0)
    with pytest.raises(cdpr.InputError, match=r"controller setting `tension_filter` = -1 is out of range"):
        cdpr.simulate(robot, line, control="position", tension_filter=-1.0)
    with pytest.raises(cdpr.InputError, match=r"cable 1: tension margin 10 N leaves no range inside \[1, 20\] N"):
        cdpr.simulate(robot, line, control="position", calibrate=False, tension_margin=10)
