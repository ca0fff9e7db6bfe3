"""Python batch inverse kinematics of the 8-cable spatial example against a vectorised numpy (issue 18,
item 8: at least 10x). Both compute L_i = |a_i - p - R(alpha, beta, gamma) b_i| for 1e6 poses with
the seed's ZYZ angles; the script checks that they agree and prints the best of five timings.

Usage: python scripts/bench-python-ik.py   (with the cdpr wheel installed: scripts/test-python.sh makes one)
"""

import os
import time

import numpy as np

import cdpr

HERE = os.path.dirname(os.path.abspath(__file__))
N = 1_000_000


def zyz(alpha, beta, gamma):
    """R = Rz(alpha) Ry(beta) Rz(gamma) for arrays of angles: shape (N, 3, 3)."""
    sa, ca = np.sin(alpha), np.cos(alpha)
    sb, cb = np.sin(beta), np.cos(beta)
    sg, cg = np.sin(gamma), np.cos(gamma)
    r = np.empty(alpha.shape + (3, 3))
    r[:, 0, 0] = ca * cb * cg - sa * sg
    r[:, 0, 1] = -ca * cb * sg - sa * cg
    r[:, 0, 2] = ca * sb
    r[:, 1, 0] = sa * cb * cg + ca * sg
    r[:, 1, 1] = -sa * cb * sg + ca * cg
    r[:, 1, 2] = sa * sb
    r[:, 2, 0] = -sb * cg
    r[:, 2, 1] = sb * sg
    r[:, 2, 2] = cb
    return r


def numpy_lengths(anchors, attachments, poses):
    """Cable lengths (N, m), vectorised over poses and cables."""
    rot = zyz(poses[:, 3], poses[:, 4], poses[:, 5])
    arms = np.einsum("nij,mj->nmi", rot, attachments)
    d = anchors[None, :, :] - poses[:, None, :3] - arms
    return np.sqrt(np.einsum("nmi,nmi->nm", d, d))


def best(f, repeat=5):
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main():
    robot = cdpr.Robot.from_toml(os.path.join(HERE, "..", "examples", "robots", "ipanema-8.toml"))
    rng = np.random.default_rng(0)
    centre = robot.centre_pose
    poses = np.empty((N, 6))
    poses[:, :3] = centre[:3] + rng.uniform(-0.2, 0.2, (N, 3))
    poses[:, 3:] = rng.uniform(-0.3, 0.3, (N, 3))
    anchors, attachments = np.asarray(robot.anchors), np.asarray(robot.attachments)

    t_rust, lengths = best(lambda: robot.inverse_kinematics(poses))
    t_numpy, expect = best(lambda: numpy_lengths(anchors, attachments, poses))
    worst = float(np.abs(lengths - expect).max())
    print(f"poses {N}, cables {robot.cable_count}, largest difference {worst:.2e} m")
    print(f"cdpr.Robot.inverse_kinematics: {t_rust * 1e3:.1f} ms ({t_rust / N * 1e9:.0f} ns a pose)")
    print(f"vectorised numpy:              {t_numpy * 1e3:.1f} ms ({t_numpy / N * 1e9:.0f} ns a pose)")
    print(f"ratio {t_numpy / t_rust:.1f}x (target >= 10x)")
    # Both are the same formula in double precision: agreement to rounding (lengths ~1 m).
    assert worst < 1e-12, worst


if __name__ == "__main__":
    main()
