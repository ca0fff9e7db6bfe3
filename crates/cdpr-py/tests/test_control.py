"""Controller (one cycle at a time) and simulate (the core's plant closing the loop)."""

import numpy as np
import pytest

import cdpr


def test_position_controller_is_ik_minus_a_constant_pretension_stretch(robot, circle):
    c = cdpr.Controller(robot, "position", period=1e-3)
    assert (c.kind, c.period) == ("position", 1e-3)
    first = c.step(circle[0])
    lengths = robot.inverse_kinematics(circle[0])
    stretch = lengths - first["lengths"]
    # The pretension stretch L F_set / EA of the first cycle (about 1 mm for 12 N on 10 kN).
    assert np.allclose(stretch, lengths * first["tensions_set"] / robot.axial_stiffness, rtol=0, atol=1e-12)
    for pose in circle[1:]:
        cmd = c.step(pose)
        # The stretch is fixed at the first cycle (homing); 1e-12 m is rounding.
        assert np.abs(robot.inverse_kinematics(pose) - cmd["lengths"] - stretch).max() < 1e-12
        assert np.array_equal(cmd["steps"], robot.length_to_steps(cmd["lengths"]))
        assert cmd["status"] == cdpr.Status.FEASIBLE and not cmd["infeasible"]


def test_tension_controller_compensates_the_planned_stretch(robot, circle):
    c = cdpr.Controller(robot, "tension")
    cmd = c.step(circle[1], wrench_set=[0.5, 0.0, 0.0])
    f_set = cmd["tensions_set"]
    # L_cmd = L - L F_set / EA (cdpr-math.md section 7), planned inside the limits by the margin.
    lengths = robot.inverse_kinematics(circle[1])
    assert np.allclose(cmd["lengths"], lengths - lengths * f_set / robot.axial_stiffness, rtol=0, atol=1e-12)
    assert (f_set >= robot.f_min + 0.5 - 1e-9).all()
    a = robot.structure_matrix(circle[1])
    assert np.abs(a @ f_set + [0.5, 0.0, 0.0]).max() < 1e-9


def test_hybrid_controller_corrects_only_from_measured_errors(robot, circle):
    c = cdpr.Controller(robot, "hybrid", force_gain=0.1)
    assert c.settings["force_gain"] == 0.1
    f_set = c.step(circle[0])["tensions_set"]
    c.reset()
    for _ in range(5):
        c.step(circle[0], measured_tensions=f_set)
    # Measured equals planned: no force-loop correction accumulates.
    assert np.abs(c.length_correction).max() < 1e-12
    low = f_set - np.array([0.0, 0.0, 1.0, 0.0])
    for _ in range(20):
        cmd = c.step(circle[0], measured_tensions=low)
    assert np.abs(c.length_correction).max() > 1e-7
    c = cdpr.Controller(robot, "hybrid", tension_filter=0.0)  # flags see the raw measurement
    slack = c.step(circle[0], measured_tensions=[0.0, 5.0, 5.0, 5.0])
    assert slack["slack"].tolist() == [True, False, False, False]
    over = c.step(circle[0], measured_tensions=[30.0, 5.0, 5.0, 5.0])
    assert over["over_tension"][0]
    c.reset()
    assert np.abs(c.length_correction).max() == 0.0


def test_controller_errors(robot, circle):
    with pytest.raises(cdpr.InputError, match="unknown controller kind 'pid'"):
        cdpr.Controller(robot, "pid")
    with pytest.raises(cdpr.InputError, match="unknown gain 'kp'"):
        cdpr.Controller(robot, kp=1.0)
    with pytest.raises(cdpr.InputError, match="controller setting force_gain is out of range"):
        cdpr.Controller(robot, force_gain=2.0)
    with pytest.raises(cdpr.InputError, match="controller setting period is out of range"):
        cdpr.Controller(robot, period=0.0)
    c = cdpr.Controller(robot)
    with pytest.raises(cdpr.InputError, match=r"pose_set must have shape \(3,\), got \(2,\)"):
        c.step([0.0, 0.0])
    with pytest.raises(cdpr.InputError, match=r"^step: pose x = 2.0000 m is outside the frame"):
        c.step([2.0, 0.0, 0.0])
    with pytest.raises(cdpr.InputError, match="measured tensions contains NaN"):
        c.step(circle[0], measured_tensions=[np.nan, 1.0, 1.0, 1.0])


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
        assert run["pose"].shape == (k, 3) and run["pose_set"].shape == (k, 3) and run["tensions"].shape == (k, 4)
        assert np.allclose(run["error"], run["pose"][:, :2] - run["pose_set"][:, :2], rtol=0, atol=1e-15)
        assert np.allclose(np.diff(run["time"])[:-1], 1e-3, rtol=0, atol=1e-12)
        s = run["summary"]
        assert s["samples"] == k and s["max_error"] < 0.01, (name, s)  # millimetres, not centimetres
        assert s["slack_samples"] == 0 and s["infeasible_samples"] == 0, (name, s)
        assert (run["tensions"] > 0).all()
    # Only the hybrid loop reads the tension sensors, but every run records them: the position run's
    # readings follow the true tensions to the simulated sensor's calibration error (gain 3 %, offset
    # 0.2 N: the plant's default model errors) once the load noise (1 count, about 0.2 N rms) averages
    # out over some 2000 cycles; 0.05 N covers that average and the friction model's residue. Readings
    # of zero (a sensor never read) would miss the true 6..12 N by far more.
    pos = short_runs["position"]
    bias = np.abs((pos["tensions_measured"] - pos["tensions"]).mean(axis=0))
    assert (bias < 0.03 * pos["tensions"].max() + 0.2 + 0.05).all(), bias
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
