"""Cartesian stiffness against the reference values and as the derivative of the cable wrench."""

import numpy as np

import cdpr

# cdpr-math.md section 6: s = 0, crossed wiring, EA = 1000 N, f = f_CF; units N/mm, N, N mm.
KE = np.array([[1.7456, -0.4703, -14.7359], [-0.4703, 2.4810, 75.6568], [-14.7359, 75.6568, 19159.14]])
KG = np.array([[0.0277, 0.0044, -0.0394], [0.0044, 0.0135, -0.4640], [-0.0394, -0.4640, -387.83]])
# SI (N/m, N, N m) to the reference's units: the force block by 1e-3, the moment entry by 1e3.
TO_MM = np.array([[1e-3, 1e-3, 1.0], [1e-3, 1e-3, 1.0], [1.0, 1.0, 1e3]])


def soft_robot(robot: cdpr.Robot) -> cdpr.Robot:
    return cdpr.Robot.from_toml(robot.to_toml().replace("ea_n = 10000.0", "ea_n = 1000.0"))


def test_stiffness_at_s0_matches_the_reference(robot, circle):
    soft = soft_robot(robot)
    assert np.array_equal(soft.axial_stiffness, [1000.0] * 4)
    k = soft.stiffness(circle[0])
    assert k.elastic.shape == (3, 3) and k.tensions.shape == (4,)
    # The reference prints 4 decimals (2 for the largest entry).
    assert np.abs(k.elastic * TO_MM - KE).max() < 1e-4 + 1e-5 * np.abs(KE).max()
    assert np.all(np.abs(k.geometric * TO_MM - KG) < 1e-4 + 1e-5 * np.abs(KG))
    assert np.array_equal(k.total, k.elastic + k.geometric)
    assert np.array_equal(k.tensions, soft.tensions(circle[0]).tensions)


def test_stiffness_is_the_derivative_of_the_cable_wrench(robot):
    # Springs at fixed rest lengths: f(x) = f0 + EA/L0 (L(x) - L0); K = -d(A f)/dx.
    x0 = np.array([-0.2, 0.1, 0.3])
    k = robot.stiffness(x0)
    f0 = k.tensions
    l0 = robot.inverse_kinematics(x0)
    ks = robot.axial_stiffness / l0
    h = 1e-7

    def wrench(x):
        f = f0 + ks * (robot.inverse_kinematics(x) - l0)
        return -robot.structure_matrix(x) @ f

    fd = np.column_stack([(wrench(x0 + h * e) - wrench(x0 - h * e)) / (2 * h) for e in np.eye(3)])
    # Central differences, h = 1e-7: truncation and rounding stay below 1e-6 of the largest entry.
    assert np.abs(k.total - fd).max() / np.abs(fd).max() < 1e-6


def test_worst_deflection_under_2_newtons_matches_the_reference(robot, circle):
    # cdpr-math.md section 6: 1343 / EA mm at s = 0 (EA = 1e4 N gives 0.13 mm).
    k = robot.stiffness(circle[0]).total
    compliance = np.linalg.inv(k)[:2, :2]
    worst_mm = 2.0 * np.linalg.svd(compliance, compute_uv=False)[0] * 1e3
    assert abs(worst_mm - 1343 / 1e4) < 0.0015


def test_given_tensions_and_batches(robot, circle):
    k = robot.stiffness(circle, tensions=[5.0, 5.0, 5.0, 5.0])
    assert k.total.shape == (5, 3, 3) and np.array_equal(k.tensions, np.full((5, 4), 5.0))
    assert np.allclose(k.elastic, np.swapaxes(k.elastic, 1, 2), rtol=0, atol=1e-9)
    heavy = robot.stiffness(circle, wrench=[0.0, -15.0, 0.0])
    assert np.array_equal(heavy.tensions[0], robot.tensions(circle[0], [0.0, -15.0, 0.0]).tensions)
