"""Benchmarks of the Python bindings against straightforward vectorised numpy (issue 6, item 4).

Targets on the 2-core reference machine: IK of 1e6 poses <= 30 ms, closed-form tensions of 1e6
poses <= 200 ms, both at least 10 times faster than numpy. Every numpy implementation here is
checked against the bindings for equal results before anything is timed.

    python crates/cdpr-py/bench/bench.py            # 1e6 poses, best of 7
    python crates/cdpr-py/bench/bench.py --n 100000 --repeat 3

Timing is timeit's: the best of ``--repeat`` runs (the least disturbed by other processes), with
the median printed beside it. Not run by CI.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from typing import Callable

import numpy as np

import cdpr


def timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(best, median) wall time of fn() in seconds, after one warm-up call."""
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return min(runs), statistics.median(runs)


# ---------------------------------------------------------------------------------------------
# Straightforward vectorised numpy, written the way the formulas read (cdpr-math.md section 1):
# l_i = a_i - p - R b_i, L_i = |l_i|, t_i = l_i / L_i, column i of A = [t_i ; (R b_i) x t_i].


def rotations(phi: np.ndarray) -> np.ndarray:
    """R = Rz(phi), shape (N, 3, 3)."""
    c, s = np.cos(phi), np.sin(phi)
    r = np.zeros((len(phi), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 1, 0], r[:, 1, 1], r[:, 2, 2] = c, -s, s, c, 1.0
    return r


def cable_vectors(robot: cdpr.Robot, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cable vectors l (N, m, 3) and world arms r = R b (N, m, 3)."""
    p = np.zeros((len(poses), 3))
    p[:, :2] = poses[:, :2]
    arms = np.einsum("nij,mj->nmi", rotations(poses[:, 2]), robot.attachments)
    return robot.anchors[None, :, :] - p[:, None, :] - arms, arms


def ik_numpy(robot: cdpr.Robot, poses: np.ndarray) -> np.ndarray:
    """Cable lengths (N, m): the textbook form with rotation matrices and vector norms."""
    l, _ = cable_vectors(robot, poses)
    return np.linalg.norm(l, axis=-1)


def ik_numpy_planar(robot: cdpr.Robot, poses: np.ndarray) -> np.ndarray:
    """Cable lengths (N, m), hand-specialised to the plane: no 3-vectors, no matrices."""
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    bx, by = robot.attachments[:, 0], robot.attachments[:, 1]
    lx = robot.anchors[:, 0] - poses[:, 0:1] - (c * bx - s * by)
    ly = robot.anchors[:, 1] - poses[:, 1:2] - (s * bx + c * by)
    return np.hypot(lx, ly)


def structure_numpy(robot: cdpr.Robot, poses: np.ndarray) -> np.ndarray:
    """A = C^T, shape (N, 3, m), planar rows (t_x, t_y, (r x t)_z)."""
    l, arms = cable_vectors(robot, poses)
    t = l / np.linalg.norm(l, axis=-1, keepdims=True)
    moment = arms[..., 0] * t[..., 1] - arms[..., 1] * t[..., 0]
    return np.stack([t[..., 0], t[..., 1], moment], axis=1)


def closed_form_numpy(robot: cdpr.Robot, poses: np.ndarray, wrench: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed form f = f_m - A^T (A A^T)^-1 (w + A f_m), clamped into the limits where infeasible,
    as the core reports it. Returns (tensions (N, m), feasible (N,))."""
    a = structure_numpy(robot, poses)
    fm = 0.5 * (robot.f_min + robot.f_max)
    rhs = wrench + a @ fm
    nu = np.linalg.solve(a @ np.swapaxes(a, 1, 2), rhs[..., None])[..., 0]
    f = fm - np.einsum("nij,ni->nj", a, nu)
    tol = 1e-9  # the core's rounding allowance at the bounds
    feasible = np.all((f >= robot.f_min - tol) & (f <= robot.f_max + tol), axis=1)
    return np.clip(f, robot.f_min, robot.f_max), feasible


# ---------------------------------------------------------------------------------------------


def sample_poses(n: int, seed: int = 0) -> np.ndarray:
    """Poses inside the seed's frame, around its circle, |phi| <= 0.2 rad."""
    rng = np.random.default_rng(seed)
    s = rng.uniform(0, 2 * np.pi, n)
    radius = rng.uniform(0.0, cdpr.SEED_CIRCLE_RADIUS, n)
    cx, cy = cdpr.SEED_CIRCLE_CENTRE
    return np.column_stack([cx + radius * np.cos(s), cy + radius * np.sin(s), rng.uniform(-0.2, 0.2, n)])


def check(robot: cdpr.Robot) -> None:
    """The numpy implementations agree with the bindings (on 20 000 poses and random wrenches)."""
    poses = sample_poses(20_000, seed=1)
    lengths = robot.inverse_kinematics(poses)
    for fn in (ik_numpy, ik_numpy_planar):
        err = np.abs(fn(robot, poses) - lengths).max()
        assert err < 1e-12, (fn.__name__, err)
    assert np.abs(structure_numpy(robot, poses) - robot.structure_matrix(poses)).max() < 1e-12
    w = np.random.default_rng(2).uniform(-1, 1, (len(poses), 3)) * [6.0, 6.0, 0.1]
    f, feasible = closed_form_numpy(robot, poses, w)
    r = robot.tensions(poses, w)
    assert np.array_equal(feasible, r.feasible), "feasibility differs"
    assert 0 < feasible.sum() < len(poses), "the check needs feasible and infeasible cases"
    err = np.abs(f - r.tensions).max()
    assert err < 1e-9, err
    print(f"check: numpy and cdpr agree on {len(poses)} poses (IK to 1e-12 m, tensions to {err:.1e} N, "
          f"{feasible.mean():.1%} feasible)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000, help="poses per call (default 1e6)")
    ap.add_argument("--repeat", type=int, default=7, help="timed runs per case (best is reported)")
    ap.add_argument("--skip-slow", action="store_true", help="skip dykstra, qp, FK and the workspace map")
    args = ap.parse_args()

    robot = cdpr.Robot.seed()
    print(f"cdpr {cdpr.__version__}, numpy {np.__version__}, Python {platform.python_version()}, "
          f"{os.cpu_count()} logical CPUs, {platform.machine()}")
    check(robot)
    n, rep = args.n, args.repeat
    poses = sample_poses(n)
    rows = []

    def case(name: str, count: int, ours: Callable[[], object], numpy: Callable[[], object] | None = None,
             numpy_repeat: int | None = None) -> None:
        best, med = timed(ours, rep)
        line = {"case": name, "n": count, "cdpr_ms": best * 1e3, "cdpr_median_ms": med * 1e3}
        if numpy is not None:
            nb, nm = timed(numpy, numpy_repeat or max(2, rep // 2))
            line.update(numpy_ms=nb * 1e3, numpy_median_ms=nm * 1e3, speedup=nb / best)
        rows.append(line)
        extra = f"  numpy {line['numpy_ms']:9.1f} ms  x{line['speedup']:.1f}" if numpy is not None else ""
        print(f"{name:44s} n={count:>8d}  cdpr {best * 1e3:8.2f} ms (median {med * 1e3:8.2f}){extra}", flush=True)

    case("inverse_kinematics", n, lambda: robot.inverse_kinematics(poses),
         lambda: ik_numpy(robot, poses))
    case("inverse_kinematics vs planar-specialised numpy", n, lambda: robot.inverse_kinematics(poses),
         lambda: ik_numpy_planar(robot, poses))
    case("structure_matrix", n, lambda: robot.structure_matrix(poses), lambda: structure_numpy(robot, poses))
    zero = np.zeros((n, 3))
    case("tensions closed_form (w = 0)", n, lambda: robot.tensions(poses),
         lambda: closed_form_numpy(robot, poses, zero))
    case("tensions improved_closed_form", n, lambda: robot.tensions(poses, method="improved_closed_form"))
    case("tensions exact (clamped CF)", n, lambda: robot.tensions(poses, method="exact"))
    case("wrench_feasible (+-2 N box)", n, lambda: robot.wrench_feasible(poses, cdpr.WrenchBox.symmetric(2.0)))
    case("stiffness (CF tensions)", n, lambda: robot.stiffness(poses))
    if not args.skip_slow:
        small = poses[: n // 10]
        case("tensions dykstra (towards f_m)", len(small), lambda: robot.tensions(small, method="dykstra"))
        case("tensions dykstra min-norm", len(small), lambda: robot.tensions(small, method="dykstra", reference="zero"))
        tiny = poses[: n // 100]
        case("tensions qp (Clarabel)", len(tiny), lambda: robot.tensions(tiny, method="qp"))
        lengths = robot.inverse_kinematics(small)
        case("forward_kinematics (cold start)", len(small), lambda: robot.forward_kinematics(lengths))
        x, y = np.linspace(-0.94, 0.67, 500), np.linspace(-0.67, 0.85, 500)
        case("workspace 500 x 500 (+-2 N box)", 250_000, lambda: robot.workspace(x, y, wrench_box=cdpr.WrenchBox.symmetric(2.0)))

    print()
    print("| case | poses | cdpr best (median) ms | numpy best ms | speed-up |")
    print("|---|---|---|---|---|")
    for r in rows:
        num = f"{r['numpy_ms']:.1f} | {r['speedup']:.1f}x" if "numpy_ms" in r else "- | -"
        print(f"| {r['case']} | {r['n']:.0e} | {r['cdpr_ms']:.2f} ({r['cdpr_median_ms']:.2f}) | {num} |")


if __name__ == "__main__":
    main()
