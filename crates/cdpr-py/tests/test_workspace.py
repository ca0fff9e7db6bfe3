"""Wrench feasibility, wrench closure, tension factor and the planar workspace map."""

import numpy as np
import pytest

import cdpr

# cdpr-math.md section 4: tension factor min h / max h at the reference angles (2 decimals printed).
TENSION_FACTOR = np.array([0.40, 0.54, 0.51, 0.30, 0.29])


def test_seed_circle_is_feasible_for_a_2_newton_disturbance(robot):
    poses = cdpr.seed_circle(np.radians(np.arange(360.0)))
    f = robot.wrench_feasible(poses, cdpr.WrenchBox.symmetric(2.0))
    assert f.feasible.shape == (360,) and f.feasible.all() and f.closure.all()
    assert (f.margin >= 0).all()


def test_literal_wiring_fails_inside_the_lost_arc_even_without_load(literal):
    f = literal.wrench_feasible(cdpr.seed_circle(np.radians(200.0)))
    assert not f.closure and not f.feasible and f.margin < 0


def test_tension_factor_matches_the_reference(robot, circle):
    f = robot.wrench_feasible(circle)
    assert np.abs(f.tension_factor - TENSION_FACTOR).max() < 0.006
    # With w = 0 and equal limits, feasible iff TF >= f_min / f_max = 0.05.
    assert f.feasible.all()


def test_margin_sign_agrees_with_the_exact_method_on_every_vertex(robot):
    rng = np.random.default_rng(5)
    n = 300
    poses = np.column_stack([rng.uniform(-0.8, 0.55, n), rng.uniform(-0.6, 0.8, n), rng.uniform(-0.4, 0.4, n)])
    inside = (poses[:, :2] > robot.frame_min[:2]).all(axis=1) & (poses[:, :2] < robot.frame_max[:2]).all(axis=1)
    poses = poses[inside]
    force, moment = 3.0, 0.05
    f = robot.wrench_feasible(poses, cdpr.WrenchBox.symmetric(force, moment))
    vertices = np.array([[sx * force, sy * force, sm * moment] for sx in (-1, 1) for sy in (-1, 1) for sm in (-1, 1)])
    every = np.ones(len(poses), dtype=bool)
    for v in vertices:
        every &= robot.tensions(poses, v, method="exact").feasible
    clear = np.abs(f.margin) > 1e-9  # exactly on a facet the two may round differently
    assert np.array_equal(f.feasible[clear], every[clear])
    assert 0 < every.sum() < len(poses)  # the sample has both kinds


def test_wrench_boxes(robot, circle):
    a = robot.wrench_feasible(circle, cdpr.WrenchBox([-2.0, -2.0, 0.0], [2.0, 2.0, 0.0]))
    b = robot.wrench_feasible(circle, cdpr.WrenchBox.symmetric(2.0))
    assert np.array_equal(a.margin, b.margin)
    p = robot.wrench_feasible(circle[0], cdpr.WrenchBox.point([-6.0, -12.0, 0.0]))
    assert not p.feasible  # the reference's impossible wrench
    with pytest.raises(cdpr.InputError, match="3 values per corner"):
        robot.wrench_feasible(circle, cdpr.WrenchBox([0.0, 0.0], [1.0, 1.0]))
    with pytest.raises(cdpr.InputError, match="lower <= upper"):
        cdpr.WrenchBox([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(cdpr.InputError):
        cdpr.WrenchBox.symmetric(-1.0)


def test_workspace_map_matches_pointwise_evaluation(robot):
    x = np.linspace(-1.0, 0.8, 37)
    y = np.linspace(-0.8, 1.0, 29)
    box = cdpr.WrenchBox.symmetric(2.0)
    m = robot.workspace(x, y, wrench_box=box)
    assert m.feasible.shape == (29, 37) and m.margin.shape == (29, 37)
    assert np.array_equal(m.x, x) and np.array_equal(m.y, y) and m.phi == 0.0
    xx, yy = np.meshgrid(x, y)
    inside = (xx >= -0.94) & (xx <= 0.67) & (yy >= -0.67) & (yy <= 0.85)
    assert np.isneginf(m.margin[~inside]).all() and not m.feasible[~inside].any()
    poses = np.stack([xx[inside], yy[inside], np.zeros(inside.sum())], axis=1)
    f = robot.wrench_feasible(poses, box)
    assert np.array_equal(m.feasible[inside], f.feasible)
    assert np.array_equal(m.margin[inside], f.margin)
    assert 0.2 < m.feasible_fraction < 0.9
    assert m.feasible_fraction == pytest.approx(m.feasible.mean())


def test_workspace_shrinks_when_the_platform_turns(robot):
    x = np.linspace(-0.9, 0.65, 60)
    y = np.linspace(-0.65, 0.8, 60)
    flat = robot.workspace(x, y)
    turned = robot.workspace(x, y, phi=0.8)
    assert turned.feasible_fraction < flat.feasible_fraction
    with pytest.raises(cdpr.InputError, match="x must be a 1-d array"):
        robot.workspace(np.zeros((2, 2)), y)
