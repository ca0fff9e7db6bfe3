"""Inverse and forward kinematics, structure matrix, cable speeds; shapes and dtypes."""

import numpy as np
import pytest

import cdpr

# cdpr-math.md section 4, crossed wiring, mm (3 decimals printed).
LENGTHS_MM = np.array(
    [
        [686.531, 1084.493, 966.087, 1230.295],
        [1095.025, 929.557, 582.931, 1220.569],
        [1250.762, 1305.359, 406.264, 871.120],
        [1030.746, 1592.197, 806.574, 575.276],
        [621.994, 1486.227, 1060.840, 892.983],
    ]
)


def test_seed_circle_poses_are_eq_7(circle):
    # p(s) = (-125 + 350 cos s, -110 + 350 sin s) mm; the table prints 3 decimals.
    expect_mm = np.array([[225.0, -110.0], [-16.844, 222.870], [-408.156, 95.725], [-408.156, -315.725], [-16.844, -442.870]])
    assert np.allclose(circle[:, :2] * 1e3, expect_mm, atol=6e-4)
    assert np.all(circle[:, 2] == 0.0)


def test_lengths_on_the_seed_circle_match_the_reference(robot, circle):
    lengths = robot.inverse_kinematics(circle)
    assert lengths.shape == (5, 4) and lengths.dtype == np.float64
    # Issue 2's tolerance: 0.01 mm against a 3-decimal table.
    assert np.abs(lengths * 1e3 - LENGTHS_MM).max() < 0.01


def test_literal_wiring_lengths_at_144_degrees(literal):
    pose = cdpr.seed_circle(np.radians(144.0))
    lengths = literal.inverse_kinematics(pose)
    assert lengths.shape == (4,)
    assert np.abs(lengths * 1e3 - [1187.965, 1246.238, 313.361, 789.750]).max() < 0.01


def test_structure_matrix_at_s0_matches_the_reference(robot, circle):
    a = robot.structure_matrix(circle)
    assert a.shape == (5, 3, 4)
    expect = np.array(
        [
            [0.4588, 0.3642, -0.7919, -0.9063],
            [-0.8885, 0.9313, 0.6107, -0.4227],
            [-67.3677, 64.7768, -70.1282, 66.4475],  # N mm per N: the moment row times 1e3
        ]
    )
    got = a[0] * np.array([[1.0], [1.0], [1e3]])
    assert np.abs(got - expect).max() < 6e-5  # 4 printed decimals


def test_structure_matrix_columns_are_unit_force_directions(robot):
    rng = np.random.default_rng(1)
    poses = np.column_stack([rng.uniform(-0.6, 0.4, 200), rng.uniform(-0.4, 0.6, 200), rng.uniform(-0.5, 0.5, 200)])
    a = robot.structure_matrix(poses)
    # The force rows of each column are the unit vector t_i (exact up to rounding).
    assert np.allclose(np.hypot(a[:, 0, :], a[:, 1, :]), 1.0, atol=1e-12)


def test_cable_speeds_are_the_derivative_of_the_lengths(robot):
    x = np.array([-0.1, 0.05, 0.2])
    v = np.array([0.3, -0.2, 0.7])
    h = 1e-6
    fd = (robot.inverse_kinematics(x + h * v) - robot.inverse_kinematics(x - h * v)) / (2 * h)
    # Central differences: truncation ~h^2, rounding ~1e-16 / h = 1e-10.
    assert np.abs(robot.cable_speeds(x, v) - fd).max() < 1e-8
    # and -A^T v by the structure matrix
    assert np.allclose(robot.cable_speeds(x, v), -robot.structure_matrix(x).T @ v, atol=1e-14)


def test_batch_shapes_follow_the_poses(robot, circle):
    assert robot.inverse_kinematics(circle[0]).shape == (4,)
    grid = np.broadcast_to(circle, (2, 5, 3))
    out = robot.inverse_kinematics(grid)
    assert out.shape == (2, 5, 4)
    assert np.array_equal(out[1], robot.inverse_kinematics(circle))
    assert robot.inverse_kinematics(np.zeros((0, 3))).shape == (0, 4)
    assert robot.structure_matrix(circle[0]).shape == (3, 4)


def test_any_real_dtype_and_layout_is_accepted(robot, circle):
    expect = robot.inverse_kinematics(circle)
    assert np.array_equal(robot.inverse_kinematics(circle.tolist()), expect)
    assert np.array_equal(robot.inverse_kinematics(np.asfortranarray(circle)), expect)
    strided = np.zeros((5, 6))
    strided[:, ::2] = circle
    assert np.array_equal(robot.inverse_kinematics(strided[:, ::2]), expect)
    assert np.array_equal(robot.inverse_kinematics(circle.astype(">f8")), expect)
    ints = np.array([[0, 0, 0]], dtype=np.int32)
    assert np.array_equal(robot.inverse_kinematics(ints), robot.inverse_kinematics([[0.0, 0.0, 0.0]]))
    # float32 is converted to float64 (the values are the float32 ones).
    f32 = circle.astype(np.float32)
    assert np.array_equal(robot.inverse_kinematics(f32), robot.inverse_kinematics(f32.astype(np.float64)))


def test_wrong_shapes_and_dtypes_are_input_errors(robot):
    with pytest.raises(cdpr.InputError, match=r"^poses must have shape \(N, 3\) or \(\.\.\., 3\), got \(5, 2\)$"):
        robot.inverse_kinematics(np.zeros((5, 2)))
    with pytest.raises(cdpr.InputError, match=r"got \(\)"):
        robot.inverse_kinematics(1.0)
    with pytest.raises(cdpr.InputError, match=r"poses must be real numbers \(float64\), got dtype <U1"):
        robot.inverse_kinematics(np.array([["a", "b", "c"]]))
    with pytest.raises(cdpr.InputError, match=r"got dtype complex128"):
        robot.inverse_kinematics(np.zeros((1, 3), dtype=complex))
    with pytest.raises(cdpr.InputError, match=r"got dtype bool"):
        robot.inverse_kinematics(np.zeros((1, 3), dtype=bool))
    with pytest.raises(cdpr.InputError, match=r"poses must be an array of real numbers"):
        robot.inverse_kinematics([[0.0, 0.0, 0.0], [0.0, 0.0]])
    with pytest.raises(cdpr.InputError, match=r"lengths must have shape \(N, 4\)"):
        robot.forward_kinematics(np.ones((2, 3)))
    # Input errors are ValueErrors too.
    with pytest.raises(ValueError):
        robot.structure_matrix(np.zeros(4))


def test_bad_poses_name_the_row_and_keep_the_core_message(robot):
    poses = np.zeros((6, 3))
    poses[4, 0] = 2.0
    with pytest.raises(cdpr.InputError) as e:
        robot.inverse_kinematics(poses)
    assert str(e.value) == "poses[4]: pose x = 2.0000 m is outside the frame [-0.9400, 0.6700] m"
    poses[4, 0] = 0.0
    poses[1, 2] = np.nan
    with pytest.raises(cdpr.InputError, match=r"^poses\[1\]: pose contains NaN or infinity$"):
        robot.inverse_kinematics(poses)
    with pytest.raises(cdpr.InputError, match=r"^poses\[1, 0\]: "):
        robot.inverse_kinematics(np.array([[[0.0, 0.0, 0.0]], [[0.0, 5.0, 0.0]]]))
    # The lowest failing row is reported whatever the threads (a batch big enough to split).
    big = np.zeros((50_000, 3))
    big[[30_000, 45_000], 1] = 3.0
    with pytest.raises(cdpr.InputError, match=r"^poses\[30000\]"):
        robot.inverse_kinematics(big)


def test_forward_kinematics_cold_start_on_the_seed_circle(robot):
    poses = cdpr.seed_circle(np.radians(np.arange(0.0, 360.0, 10.0)))
    fk = robot.forward_kinematics(robot.inverse_kinematics(poses))  # from the frame centre
    assert fk.converged.all() and np.abs(fk.poses - poses).max() < 1e-9
    # The core reports 5-7 iterations from the centroid; damping may reject a few steps.
    assert fk.iterations.max() <= 20


def test_forward_kinematics_recovers_random_poses_from_nearby_guesses(robot):
    rng = np.random.default_rng(7)
    n = 300
    poses = np.column_stack([rng.uniform(-0.6, 0.4, n), rng.uniform(-0.4, 0.6, n), rng.uniform(-0.4, 0.4, n)])
    guess = poses + rng.uniform(-1, 1, (n, 3)) * [0.05, 0.05, 0.1]
    lengths = robot.inverse_kinematics(poses)
    fk = robot.forward_kinematics(lengths, guess=guess)
    assert fk.poses.shape == (300, 3) and fk.converged.dtype == np.bool_
    assert fk.converged.all()
    # Issue 2: exact lengths give the pose to 1e-9 m and 1e-9 rad.
    assert np.abs(fk.poses - poses).max() < 1e-9
    assert fk.residual.max() < 1e-9
    assert fk.iterations.max() <= 60


def test_forward_kinematics_guess_and_warm_start(robot):
    s = np.radians(np.arange(0.0, 360.0, 5.0))
    poses = cdpr.seed_circle(s)
    lengths = robot.inverse_kinematics(poses)
    warm = robot.forward_kinematics(lengths, guess=poses[0], warm_start=True)
    assert warm.converged.all() and np.abs(warm.poses - poses).max() < 1e-9
    per_row = robot.forward_kinematics(lengths, guess=poses + 0.01)
    assert np.abs(per_row.poses - poses).max() < 1e-9
    # Unpacking gives poses, residuals, converged.
    p, res, ok = robot.forward_kinematics(lengths[0])
    assert p.shape == (3,) and res.shape == () and ok
    with pytest.raises(cdpr.InputError, match=r"guess must have shape \(3,\) or \(72, 3\)"):
        robot.forward_kinematics(lengths, guess=np.zeros((2, 3)))


def test_forward_kinematics_of_noisy_lengths_is_least_squares(robot):
    pose = cdpr.seed_circle(1.0)
    lengths = robot.inverse_kinematics(pose) + np.array([1e-4, -1e-4, 5e-5, 0.0])
    fk = robot.forward_kinematics(lengths, guess=pose)
    assert fk.converged
    # 0.1 mm of length noise moves a well-conditioned pose by about as much.
    d = fk.poses - pose
    assert np.hypot(d[0], d[1]) < 5e-4
    assert fk.residual > 1e-6  # redundant noisy lengths cannot all be met
