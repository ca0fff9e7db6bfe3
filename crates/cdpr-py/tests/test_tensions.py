"""Tension distribution: the five methods against the reference values, status codes, wrenches."""

import numpy as np
import pytest

import cdpr

# cdpr-math.md section 4, crossed wiring, f in [1, 20] N, w = 0 (3 decimals printed).
CF = np.array(
    [
        [13.017, 12.121, 5.226, 6.896],
        [10.411, 12.788, 10.153, 6.911],
        [7.744, 6.427, 12.238, 12.586],
        [10.873, 4.025, 8.609, 13.364],
        [12.812, 5.645, 3.674, 12.351],
    ]
)
MIN_NORM = np.array(
    [
        [2.491, 2.320, 1.000, 1.320],
        [1.507, 1.850, 1.469, 1.000],
        [1.205, 1.000, 1.904, 1.958],
        [2.702, 1.000, 2.139, 3.321],
        [3.488, 1.537, 1.000, 3.362],
    ]
)
TABLE = 6e-4  # half a unit of the third decimal, plus rounding
METHODS = ["closed_form", "improved_closed_form", "exact", "dykstra", "qp"]


def test_closed_form_on_the_circle_matches_the_reference(robot, circle):
    r = robot.tensions(circle)
    assert r.tensions.shape == (5, 4) and r.status.shape == (5,) and r.status.dtype == np.int8
    assert (r.status == cdpr.Status.FEASIBLE).all() and r.feasible.all()
    assert np.abs(r.tensions - CF).max() < TABLE
    assert r.residual.max() < 1e-12 and (r.margin > 0).all()


def test_methods_that_aim_at_the_mean_equal_the_closed_form_where_it_is_feasible(robot, circle):
    # Clamped CF equals CF at all five points (the reference says so); ICF stops after one step;
    # Dykstra towards f_m converges to the same point (its polish makes it exact).
    cf = robot.tensions(circle).tensions
    for method in ["improved_closed_form", "exact", "dykstra"]:
        r = robot.tensions(circle, method=method)
        assert r.feasible.all(), method
        assert np.abs(r.tensions - cf).max() < 1e-9, method


def test_minimum_norm_methods_match_the_reference(robot, circle):
    exact = robot.tensions(circle, method="exact", choice="min_norm")
    assert np.abs(exact.tensions - MIN_NORM).max() < TABLE
    # The exact min-norm choice matches Clarabel to 1e-4 N (cdpr-math.md 2.3), and Dykstra towards zero.
    qp = robot.tensions(circle, method="qp")
    assert qp.feasible.all() and np.abs(qp.tensions - exact.tensions).max() < 1e-4
    dyk = robot.tensions(circle, method="dykstra", reference="zero")
    assert dyk.feasible.all() and np.abs(dyk.tensions - exact.tensions).max() < 1e-6
    mid = robot.tensions(circle, method="exact", choice="midpoint")
    # The midpoint of the interval keeps off both ends; the minimum-norm point sits on one (margin 0).
    assert mid.feasible.all() and (mid.margin > 1.0).all()
    assert np.abs(exact.margin).max() < 1e-12


def test_wrench_at_s0_matches_the_reference(robot, circle):
    # w = (2 N, -1 N, 50 N mm): SI moment 0.05 N m.
    w = np.array([2.0, -1.0, 0.05])
    cf = robot.tensions(circle[0], w)
    assert cf.feasible and np.abs(cf.tensions - [12.4113, 11.8515, 6.7264, 7.3762]).max() < 6e-5
    mn = robot.tensions(circle[0], w, method="exact", choice="min_norm")
    assert np.abs(mn.tensions - [1.0000, 1.2252, 2.1452, 1.3311]).max() < 6e-5
    # Equilibrium A f + w = 0, through the structure matrix of the same pose.
    a = robot.structure_matrix(circle[0])
    for r in [cf, mn]:
        assert np.abs(a @ r.tensions + w).max() < 1e-12


def test_a_heavy_load_is_still_feasible(robot, circle):
    w = np.array([0.0, -15.0, 0.0])
    cf = robot.tensions(circle[0], w)
    assert cf.feasible and np.abs(cf.tensions - [8.124, 17.833, 10.589, 2.027]).max() < TABLE
    mn = robot.tensions(circle[0], w, method="qp")
    assert mn.feasible and np.abs(mn.tensions - [6.184, 16.027, 9.811, 1.000]).max() < TABLE


def test_where_the_closed_form_fails_the_exact_method_does_not(robot, circle):
    w = np.array([-9.03, -8.02, -49.95e-3])
    cf = robot.tensions(circle[0], w)
    assert cf.status == cdpr.Status.INFEASIBLE
    # CF gives f4 = -0.085 N: cable 4 (index 3) is the most violated, below f_min.
    assert cf.reason == cdpr.Reason.BELOW_MIN and cf.cable == 3
    # Nothing is clamped silently: the tensions are inside the box, the residual shows the cost.
    assert robot.f_min[3] <= cf.tensions[3] and cf.residual > 1e-3
    for choice in ["clamped_closed_form", "min_norm"]:
        r = robot.tensions(circle[0], w, method="exact", choice=choice)
        assert r.feasible and np.abs(r.tensions - [14.185, 19.543, 4.660, 1.000]).max() < TABLE
    for method in ["improved_closed_form", "dykstra", "qp"]:
        assert robot.tensions(circle[0], w, method=method).feasible, method


def test_an_impossible_wrench_is_infeasible_for_every_method(robot, circle):
    w = np.array([-6.0, -12.0, 0.0])
    for method in METHODS:
        r = robot.tensions(circle[0], w, method=method)
        assert r.status == cdpr.Status.INFEASIBLE, method
        assert r.reason != cdpr.Reason.NONE, method
        assert (r.tensions >= robot.f_min).all() and (r.tensions <= robot.f_max).all(), method


def test_literal_wiring_at_144_degrees_is_not_wrench_closure(literal):
    pose = cdpr.seed_circle(np.radians(144.0))
    r = literal.tensions(pose, method="exact")
    assert r.status == cdpr.Status.INFEASIBLE and r.reason == cdpr.Reason.NOT_WRENCH_CLOSURE
    assert cdpr.status_names(r.status) == "infeasible" and cdpr.reason_names(r.reason) == "not_wrench_closure"
    for method in METHODS:
        assert not literal.tensions(pose, method=method).feasible, method
    f = literal.wrench_feasible(pose)
    assert not f.closure and not f.feasible and f.tension_factor == 0.0


def test_literal_wiring_loses_closure_only_on_the_documented_arc(literal):
    # h has mixed signs for s in about 130.5..316.5 degrees (cdpr-math.md section 4).
    s = np.arange(0.0, 360.0, 0.5)
    r = literal.tensions(cdpr.seed_circle(np.radians(s)), method="exact")
    lost = r.reason == cdpr.Reason.NOT_WRENCH_CLOSURE
    assert lost[(s > 131.0) & (s < 316.0)].all()
    assert not lost[(s < 130.0) | (s > 317.0)].any()


def test_circle_wide_closed_form_stays_in_the_reference_band(robot):
    r = robot.tensions(cdpr.seed_circle(np.radians(np.arange(360.0))))
    assert r.feasible.all()
    # CF stays within [3.61, 13.37] N; the largest change per degree is 0.159 N (2-3 decimals printed).
    assert r.tensions.min() > 3.605 and r.tensions.max() < 13.375
    step = np.abs(np.diff(r.tensions, axis=0, append=r.tensions[:1])).max()
    assert 0.15 < step < 0.1595


def test_per_pose_wrenches_and_broadcasting(robot, circle):
    rng = np.random.default_rng(3)
    w = rng.uniform(-1, 1, (5, 3)) * [2.0, 2.0, 0.02]
    both = robot.tensions(circle, w)
    for i in range(5):
        one = robot.tensions(circle[i], w[i])
        assert np.array_equal(one.tensions, both.tensions[i])
    shared = robot.tensions(circle, w[0])
    assert np.array_equal(shared.tensions[3], robot.tensions(circle[3], w[0]).tensions)
    f, status = robot.tensions(circle)  # unpacking
    assert f.shape == (5, 4) and status.shape == (5,)


def test_all_methods_keep_tensions_within_limits_on_random_cases(robot):
    rng = np.random.default_rng(11)
    n = 400
    poses = np.column_stack([rng.uniform(-0.6, 0.4, n), rng.uniform(-0.4, 0.6, n), rng.uniform(-0.3, 0.3, n)])
    w = rng.uniform(-1, 1, (n, 3)) * [8.0, 8.0, 0.1]
    results = {m: robot.tensions(poses, w, method=m) for m in METHODS}
    a = robot.structure_matrix(poses)
    for m, r in results.items():
        assert (r.tensions >= robot.f_min - 1e-9).all() and (r.tensions <= robot.f_max + 1e-9).all(), m
        ok = r.feasible
        # Most of the sample is feasible (317 of 400 for the closed form, 340 for the others), so the
        # residual check below covers hundreds of cases, not an empty set.
        assert ok.sum() > 300, (m, ok.sum())
        res = np.abs(np.einsum("nij,nj->ni", a[ok], r.tensions[ok]) + w[ok]).max()
        assert res < 1e-6, m  # QP interior point: ~1e-8; the others rounding-level
    # The exact method finds every feasible case, so the others never find more.
    exact = results["exact"].feasible
    for m in ["closed_form", "improved_closed_form", "qp", "dykstra"]:
        assert not (results[m].feasible & ~exact).any(), m
    assert (results["qp"].feasible == exact).mean() > 0.99
    assert results["closed_form"].feasible.sum() <= results["improved_closed_form"].feasible.sum()


def test_dykstra_respects_its_iteration_cap(robot, circle):
    r = robot.tensions(circle, method="dykstra", reference="zero", max_iterations=1)
    assert (r.iterations <= 1).all()
    # After one sweep (and the core's active-set polish) a pose is either solved or says so.
    assert np.isin(r.status, [cdpr.Status.FEASIBLE, cdpr.Status.NOT_CONVERGED]).all()
    # One sweep plus the polish solves four of the five poses (all but 144 degrees), so the comparison
    # below is over solved poses, not an empty set.
    assert r.feasible.sum() >= 4, r.status
    assert np.abs(r.tensions[r.feasible] - MIN_NORM[r.feasible]).max() < TABLE
    assert (r.tensions >= robot.f_min).all() and (r.tensions <= robot.f_max).all()
    full = robot.tensions(circle, method="dykstra", reference="zero")
    assert full.feasible.all() and np.abs(full.tensions - MIN_NORM).max() < TABLE
    with pytest.raises(cdpr.InputError, match="max_iterations >= 1"):
        robot.tensions(circle, method="dykstra", max_iterations=0)
    given = robot.tensions(circle, method="qp", reference=[5.0, 5.0, 5.0, 5.0])
    assert given.feasible.all()


def test_status_codes_match_the_native_names():
    assert [s.name.lower() for s in cdpr.Status] == list(cdpr.STATUS_NAMES)
    assert [r.name.lower() for r in cdpr.Reason] == list(cdpr.REASON_NAMES)


def test_bad_options_are_input_errors(robot, circle):
    with pytest.raises(cdpr.InputError, match=r"unknown method 'cf'; expected one of closed_form, improved_closed_form, exact, dykstra, qp"):
        robot.tensions(circle, method="cf")
    with pytest.raises(cdpr.InputError, match=r"unknown choice 'max'"):
        robot.tensions(circle, method="exact", choice="max")
    with pytest.raises(cdpr.InputError, match=r"reference applies to the dykstra and qp methods"):
        robot.tensions(circle, reference="zero")
    with pytest.raises(cdpr.InputError, match=r"reference must have shape \(4,\), got \(3,\)"):
        robot.tensions(circle, method="qp", reference=[1.0, 2.0, 3.0])
    with pytest.raises(cdpr.InputError, match=r"wrench must have shape \(3,\) or \(5, 3\) to match the poses, got \(4, 3\)"):
        robot.tensions(circle, np.zeros((4, 3)))
    with pytest.raises(cdpr.InputError, match=r"wrench contains NaN or infinity"):
        robot.tensions(circle, [np.nan, 0.0, 0.0])
