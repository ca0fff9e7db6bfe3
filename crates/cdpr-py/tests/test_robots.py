"""Every example robot in examples/robots/ through cdpr.Robot, checked against formulas written here.

The inverse kinematics and structure matrices are computed in this file from the definitions
(cdpr-math.md sections 2-3), not by the core; the wall plotter's tensions are its 2 x 2 solve by hand.
"""

import math
import pathlib

import numpy as np
import pytest

import cdpr

ROBOTS = pathlib.Path(__file__).resolve().parents[3] / "examples" / "robots"

# name: (pattern, dof, cables, a pose inside its working region)
EXAMPLES = {
    "seed": ("planar-pose", 3, 4, [-0.1, -0.1, 0.05]),
    "planar-point-3": ("planar-point", 2, 3, [0.05, -0.02]),
    "wall-plotter": ("planar-point", 2, 2, [0.1, -0.5]),
    "maslow": ("planar-point", 2, 4, [0.1, 0.0]),
    "hangprinter": ("spatial-point", 3, 4, [0.05, -0.05, 0.3]),
    "ipanema-8": ("spatial-pose", 6, 8, [0.05, -0.03, 0.6, 0.2, 0.1, -0.1]),
}


def load(name):
    return cdpr.Robot.from_toml(ROBOTS / f"{name}.toml")


def zyz(a, b, g):
    """R = Rz(a) Ry(b) Rz(g), the seed's eq. 1."""

    def rz(t):
        return np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])

    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    return rz(a) @ ry @ rz(g)


def placement(pattern, pose):
    """Position (3,) and rotation (3, 3) of a pose, and the wrench rows the pattern controls."""
    pose = np.asarray(pose, float)
    if pattern == "planar-point":
        return np.array([pose[0], pose[1], 0.0]), np.eye(3), [0, 1]
    if pattern == "planar-pose":
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return np.array([pose[0], pose[1], 0.0]), np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), [0, 1, 5]
    if pattern == "spatial-point":
        return pose[:3], np.eye(3), [0, 1, 2]
    return pose[:3], zyz(*pose[3:]), [0, 1, 2, 3, 4, 5]


def by_hand(robot, pattern, pose):
    """Cable lengths and the structure matrix from their definitions: L_i = |a_i - p - R b_i|, column
    i = [u_i ; (R b_i) x u_i] on the pattern's rows, u_i the unit vector from attachment to anchor."""
    p, rot, rows = placement(pattern, pose)
    anchors = np.asarray(robot.anchors)
    attachments = np.asarray(robot.attachments)
    lengths, columns = [], []
    for a, b in zip(anchors, attachments):
        arm = rot @ b
        d = a - p - arm
        length = np.linalg.norm(d)
        u = d / length
        lengths.append(length)
        columns.append(np.concatenate([u, np.cross(arm, u)])[rows])
    return np.array(lengths), np.array(columns).T


@pytest.mark.parametrize("name", EXAMPLES)
def test_each_example_loads_with_its_shapes_and_matches_the_kinematics_by_hand(name):
    pattern, dof, cables, pose = EXAMPLES[name]
    robot = load(name)
    assert (robot.pattern, robot.dof, robot.cable_count) == (pattern, dof, cables)
    lengths, a = by_hand(robot, pattern, pose)
    # Both sides evaluate the same closed forms in double precision: 1e-12 m and 1e-12 are rounding.
    assert np.abs(robot.inverse_kinematics(pose) - lengths).max() < 1e-12
    assert robot.structure_matrix(pose).shape == (dof, cables)
    assert np.abs(robot.structure_matrix(pose) - a).max() < 1e-12
    # A batch (N, dof) gives (N, m) and (N, dof, m).
    poses = np.array([pose, pose])
    assert robot.inverse_kinematics(poses).shape == (2, cables)
    assert robot.structure_matrix(poses).shape == (2, dof, cables)
    # The round trip through TOML keeps the robot (and its platform: the tensions below need it).
    back = cdpr.Robot.from_toml(robot.to_toml())
    assert back == robot
    assert np.allclose(back.tensions(pose).tensions, robot.tensions(pose).tensions, atol=1e-9)


def hand_tensions(x, y, m=0.25, g=9.81):
    """The wall plotter's two tensions at (x, y): unit vectors u1, u2 from the pen to the motors at
    (-0.6, 0) and (0.6, 0), u1 f1 + u2 f2 + (0, -m g) = 0 solved by Cramer's rule."""
    u1 = np.array([-0.6 - x, -y]) / math.hypot(-0.6 - x, -y)
    u2 = np.array([0.6 - x, -y]) / math.hypot(0.6 - x, -y)
    det = u1[0] * u2[1] - u1[1] * u2[0]
    return ((0.0 * u2[1] - m * g * u2[0]) / det, (u1[0] * m * g - u1[1] * 0.0) / det)


def test_the_wall_plotter_hangs_on_the_tensions_of_its_2x2_solve():
    robot = load("wall-plotter")
    for pose in ([0.0, -0.5], [0.3, -0.4], [-0.25, -0.7]):
        f1, f2 = hand_tensions(*pose)
        assert 1.0 < min(f1, f2) and max(f1, f2) < 20.0  # inside the limits: the pose is feasible
        got = robot.tensions(pose)
        # Two cables, two degrees of freedom: the tensions are unique, and any method finds them to
        # the solver's rounding (1e-9 N).
        assert got.feasible, (pose, got.status)
        assert np.abs(got.tensions - [f1, f2]).max() < 1e-9, (pose, got.tensions, (f1, f2))
        # Without the weight nothing tensions the cables: zero, below f_min, so not feasible.
        assert not robot.tensions(pose, weight=False).feasible


def test_the_wall_plotter_cannot_reach_the_top_edge():
    robot = load("wall-plotter")
    # At x = 0 each cable carries m g / (2 sin t), sin t = |y| / sqrt(0.36 + y^2): f_max = 20 N is
    # reached at |y| = 36.9 mm below the motors' line. f_min = 1 N is never reached (m g / 2 = 1.23 N).
    s = 0.25 * 9.81 / 40.0
    y_top = s * 0.6 / math.sqrt(1 - s * s)
    assert abs(y_top - 0.03687) < 1e-4
    ys = np.array([-y_top * 0.8, -y_top * 1.2, -0.3, -0.85])
    feasible = robot.wrench_feasible(np.stack([np.zeros(4), ys], axis=1)).feasible
    assert list(feasible) == [False, True, True, True]
    # Its workspace map is the same test on a grid, which the 2 x 2 solve by hand decides cell by cell:
    # 30 mm below the motors the middle is out (24.5 N at x = 0) but towards a motor its cable steepens
    # and the tensions fall back under 20 N.
    xs, ys = np.linspace(-0.4, 0.4, 9), np.array([-0.03, -0.5])
    ws = robot.workspace(xs, ys)
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            f = hand_tensions(x, y)
            assert ws.feasible[j, i] == (1.0 <= min(f) and max(f) <= 20.0), (x, y, f)
    # Both outcomes occur, so the comparison above decides something: the top row's middle is out, its
    # ends in; at 0.5 m the middle is in, and 0.4 m to a side the far cable would drop under 1 N.
    assert list(ws.feasible[0]) == [True, True] + [False] * 5 + [True, True]
    assert list(ws.feasible[1]) == [False] + [True] * 7 + [False]
    # Poses outside the file's frame box are refused, naming the coordinate.
    with pytest.raises(cdpr.InputError, match=r"^poses: pose y = -0.0100 m is outside the frame \[-0.9000, -0.0200\] m$"):
        robot.wrench_feasible([0.0, -0.01])
    # Far to one side, low down, the far cable would have to push: below f_min = 1 N at (-0.45, -0.8)
    # (by hand 0.5 N), so the pose is out, and the solver says which cable.
    low = robot.tensions([-0.45, -0.8])
    assert not low.feasible and low.cable == 1


@pytest.mark.parametrize("name", ["maslow", "hangprinter", "ipanema-8"])
def test_gravity_robots_balance_their_weight(name):
    pattern, dof, cables, pose = EXAMPLES[name]
    robot = load(name)
    method = "dykstra" if robot.redundancy > 1 else "closed_form"
    got = robot.tensions(pose, method=method)
    assert got.feasible, got.status
    f = got.tensions
    assert (f >= 1.0 - 1e-9).all() and (f <= 20.0 + 1e-9).all()
    # A f + w = 0 with w the weight: by hand, m g on the force rows and no moment (the centre of mass
    # is the platform's origin).
    _, a = by_hand(robot, pattern, pose)
    gravity = {"maslow": [0.0, -9.81 * math.cos(math.radians(15))], "hangprinter": [0.0, 0.0, -9.81]}
    weight = np.zeros(dof)
    weight[: len(gravity.get(name, [0.0, 0.0, -9.81]))] = 1.0 * np.array(gravity.get(name, [0.0, 0.0, -9.81]))
    # The equality residual: the closed form solves it exactly (rounding, 1e-12 N); Dykstra stops when a
    # sweep moves the tensions by under 1e-7 N, which leaves up to 3.2e-5 N measured (maslow), so
    # 1e-4 N: a hundredth of a percent of the 1 N floor.
    tol = 1e-4 if method == "dykstra" else 1e-9
    assert np.abs(a @ f + weight).max() < tol
    # Without the weight the same pose needs other tensions (or none in the limits can do it).
    bare = robot.tensions(pose, method=method, weight=False)
    assert not bare.feasible or np.abs(bare.tensions - f).max() > 0.1


def test_the_crossing_cables_hold_every_turn_of_the_eight_cable_platform():
    robot = load("ipanema-8")
    centre = [0.0, 0.0, 0.6, 0.0, 0.0, 0.0]
    # Full rank at the centre (the near-corner layout has rank 5 there: no moment about z) ...
    a = robot.structure_matrix(centre)
    assert np.linalg.matrix_rank(a) == 6
    # ... and wrench closure: the zero wrench within [f_min, f_max] with margin, and the weight too.
    assert robot.wrench_feasible(centre, weight=False).feasible
    assert robot.wrench_feasible(centre).feasible
    # Redundancy 2: two methods for it find tensions balancing the weight; they differ (different
    # objectives), each inside the limits.
    d = robot.tensions(centre, method="dykstra")
    q = robot.tensions(centre, method="qp")
    assert d.feasible and q.feasible
    weight = np.array([0, 0, -9.81, 0, 0, 0])
    for f in (d.tensions, q.tensions):
        assert np.abs(a @ f + weight).max() < 1e-4  # Dykstra's stopping residual, as above


def test_a_spatial_circle_lies_in_the_horizontal_plane_at_its_height():
    robot = load("hangprinter")
    path = cdpr.Path.circle((0.0, 0.0), 0.1, z=0.3)
    s = robot.sample_trajectory(path, period=0.02, speed=0.05, acceleration=0.2, jerk=2.0)
    assert s.poses.shape[1] == 3
    # The circle is in the plane z = 0.3 exactly, of radius 0.1 m (1e-12: rounding of cos/sin).
    assert np.abs(s.poses[:, 2] - 0.3).max() < 1e-12
    assert np.abs(np.hypot(s.poses[:, 0], s.poses[:, 1]) - 0.1).max() < 1e-12


def test_what_runs_only_on_the_seed_type_says_so():
    robot = load("wall-plotter")
    with pytest.raises(cdpr.InputError, match=r"the load calibration\) runs planar-pose robots with 4 cables so far"):
        cdpr.simulate(robot, calibrate=True)


# Per example: simulate's options where the defaults do not hold (docs/robots.md explains each).
SIMULATED = {
    "planar-point-3": {},
    "maslow": {},
    "wall-plotter": {"speed": 0.01, "disturbance": 0.2},
    "hangprinter": {},
    "ipanema-8": {},
}


@pytest.mark.parametrize("name", list(SIMULATED))
def test_simulate_runs_every_robot_on_its_own_plant(name):
    _, dof, cables, _ = EXAMPLES[name]
    robot = load(name)
    run = cdpr.simulate(robot, control="hybrid", period=5e-3, **SIMULATED[name])
    k = len(run["time"])
    assert run["outcome"] == "completed", run["stop_reason"]
    assert run["pose"].shape == run["pose_set"].shape == (k, dof)
    assert run["tensions"].shape == run["lengths"].shape == run["slack"].shape == (k, cables)
    positions = 2 if dof <= 3 and name != "hangprinter" else 3
    assert run["error"].shape == (k, positions)
    # The default circle, a quarter of the frame's smaller half-width about its centre; the anchor
    # errors (2 mm) move the platform by up to ~3 mm (the CLI's simulate: 0.5-1.4 mm).
    assert run["summary"]["max_error"] < 3e-3, run["summary"]
    # error is the true position minus the set one.
    assert np.allclose(run["error"], (run["pose"] - run["pose_set"])[:, :positions], atol=1e-12)


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_the_controller_steps_every_robot_with_its_shapes(name):
    _, dof, cables, pose = EXAMPLES[name]
    robot = load(name)
    c = cdpr.Controller(robot, "tension")
    cmd = c.step(pose)
    assert cmd["lengths"].shape == cmd["tensions_set"].shape == cmd["steps"].shape == (cables,)
    assert cmd["pose_command"].shape == (dof,) and cmd["saturated"].shape == (cables,)
    # The planned tensions are the statics' with the weight (robot.tensions balances it too), inside
    # the limits by the controller's 0.5 N margin; the commanded rest lengths carry them at the IK
    # lengths by Hooke's law on the rest length (1e-9 relative: rounding).
    f = cmd["tensions_set"]
    a = robot.structure_matrix(pose)
    weight = robot.tensions(pose).tensions
    assert np.abs(a @ f - a @ weight).max() < 1e-9, (f, weight)
    lengths = robot.inverse_kinematics(pose)
    assert np.allclose(robot.axial_stiffness * (lengths - cmd["lengths"]) / cmd["lengths"], f, rtol=1e-9, atol=0)
    assert len(c.length_correction) == cables


def test_the_wall_plotter_controller_plans_the_tensions_that_hold_its_pen():
    robot = load("wall-plotter")
    pose = [0.1, -0.5]
    f1, f2 = hand_tensions(*pose)
    # Two cables, two degrees of freedom: the tensions are unique, the 2 x 2 solve by hand (1e-9 N:
    # rounding), with the weight; without it the zero wrench needs tensions below f_min.
    got = cdpr.Controller(robot, "tension").step(pose)
    assert np.allclose(got["tensions_set"], [f1, f2], atol=1e-9), got["tensions_set"]
    assert not got["infeasible"]
    bare = cdpr.Controller(robot, "tension").step(pose, weight=False)
    assert bare["infeasible"]
