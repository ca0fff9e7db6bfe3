"""The seed paper's circle (Xin, Wang, Yang 2022, eq. 7) from the Python bindings.

Redraws Fig. 5 (the four cable lengths against the path angle s) and Fig. 6 (the closed-form
tensions against s), for the crossed wiring that keeps the circle wrench-closure, and adds what
the paper does not show: the same tensions for Table 3's wiring taken literally (infeasible for s
in about 131..316 degrees) and the wrench-feasible workspace for a +-2 N disturbance.

    pip install ./crates/cdpr-py matplotlib
    python crates/cdpr-py/examples/seed_circle.py --out figures/

Then runs the three controllers through the one control cycle on cdpr-sim's plant (2 N random
disturbance, model errors, elastic cables, servos with their own position loops) along the circle and prints Table 4 (trajectory errors in cm at
s = 0, 72, 144, 216, 288 degrees), plotting the error along the circle.

Writes fig5_lengths.png, fig6_tensions.png, workspace.png and table4_errors.png.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import cdpr


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="folder for the PNG files")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    args.out.mkdir(parents=True, exist_ok=True)
    robot, literal = cdpr.Robot.seed(), cdpr.Robot.seed_literal()
    s_deg = np.linspace(0.0, 360.0, 721)
    poses = cdpr.seed_circle(np.radians(s_deg))

    # Fig. 5: cable lengths, mm.
    lengths = robot.inverse_kinematics(poses) * 1e3
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(robot.cable_count):
        ax.plot(s_deg, lengths[:, i], label=f"L{i + 1}")
    ax.set(xlabel="s (degrees)", ylabel="cable length (mm)", title="Fig. 5: cable lengths on the seed circle", xlim=(0, 360))
    ax.set_xticks(np.arange(0, 361, 72))
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "fig5_lengths.png", dpi=120)

    # Fig. 6: closed-form tensions, N, with the limits; the literal wiring for comparison.
    crossed = robot.tensions(poses)
    lit = literal.tensions(poses, method="exact")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    for i in range(robot.cable_count):
        a1.plot(s_deg, crossed.tensions[:, i], label=f"F{i + 1}")
    for ax in (a1, a2):
        ax.axhline(robot.f_min[0], color="k", lw=0.8, ls="--")
        ax.axhline(robot.f_max[0], color="k", lw=0.8, ls="--")
        ax.grid(True, alpha=0.3)
        ax.set_ylabel("tension (N)")
    a1.set_title(f"Fig. 6: closed-form tensions, crossed wiring ({crossed.feasible.mean():.0%} feasible)")
    a1.legend(ncol=4, loc="upper center")
    t = np.where(lit.feasible[:, None], lit.tensions, np.nan)
    for i in range(literal.cable_count):
        a2.plot(s_deg, t[:, i], label=f"F{i + 1}")
    lost = lit.reason == cdpr.Reason.NOT_WRENCH_CLOSURE
    a2.fill_between(s_deg, 0, robot.f_max[0], where=lost, color="red", alpha=0.12, label="not wrench-closure")
    a2.set_title("Table 3's wiring as printed, exact method: no tensions exist on the red arc")
    a2.set(xlabel="s (degrees)", xlim=(0, 360))
    a2.set_xticks(np.arange(0, 361, 72))
    a2.legend(ncol=5, loc="upper center", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "fig6_tensions.png", dpi=120)

    # The wrench-feasible workspace (+-2 N in the plane, phi = 0) with the circle on it.
    x = np.linspace(robot.frame_min[0], robot.frame_max[0], 321)
    y = np.linspace(robot.frame_min[1], robot.frame_max[1], 301)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, r, name in [(axes[0], robot, "crossed wiring"), (axes[1], literal, "Table 3 wiring")]:
        m = r.workspace(x, y, wrench_box=cdpr.WrenchBox.symmetric(2.0))
        margin = np.where(np.isfinite(m.margin), m.margin, np.nan)
        im = ax.pcolormesh(x * 1e3, y * 1e3, np.where(m.feasible, margin, np.nan), shading="auto", cmap="viridis")
        ax.plot(poses[:, 0] * 1e3, poses[:, 1] * 1e3, "w-", lw=1.5)
        ax.plot(r.anchors[:, 0] * 1e3, r.anchors[:, 1] * 1e3, "rs")
        ax.set(title=f"{name}: {m.feasible_fraction:.0%} of the frame", xlabel="x (mm)", ylabel="y (mm)", aspect="equal")
        fig.colorbar(im, ax=ax, label="capacity margin (N)")
    fig.suptitle("Wrench-feasible workspace for a +-2 N disturbance (phi = 0)")
    fig.tight_layout()
    fig.savefig(args.out / "workspace.png", dpi=120)

    # Table 4: trajectory errors (true - set) of the controllers in the simulator, cm.
    runs = cdpr.simulate(robot, cdpr.Path.seed_circle(), control="all", disturbance=2.0, seed=0)
    table_s = np.array([0.0, 72.0, 144.0, 216.0, 288.0])
    print("Table 4 (simulated): trajectory error, cm")
    print("| s (deg) | " + " | ".join(f"{k} dX | {k} dY" for k in runs) + " |")
    print("|---" * (1 + 2 * len(runs)) + "|")
    rows = {}
    for name, run in runs.items():
        angle = np.degrees(run["progress"] / cdpr.SEED_CIRCLE_RADIUS)
        # 0 degrees is taken at the end of the lap, in the steady state (the start is the homed pose
        # itself, as in the CLI's table).
        rows[name] = [run["error"][np.argmin(np.abs(angle - (a if a > 0 else 360.0)))] * 100 for a in table_s]
    for i, a in enumerate(table_s):
        cells = " | ".join(f"{rows[k][i][0]:.3e} | {rows[k][i][1]:.3e}" for k in runs)
        print(f"| {a:.0f} | {cells} |")
    for name, run in runs.items():
        s_ = run["summary"]
        print(f"{name:8s}: {run['outcome']}, max error {s_['max_error'] * 1e3:.3f} mm, rms {s_['rms_error'] * 1e3:.3f} mm, "
              f"tensions {s_['tension_min']:.2f}..{s_['tension_max']:.2f} N (estimated to {s_['tension_error_rms']:.2f} N rms), "
              f"slack samples {s_['slack_samples']}")
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, run in runs.items():
        angle = np.degrees(run["progress"] / cdpr.SEED_CIRCLE_RADIUS)
        ax.plot(angle, np.hypot(run["error"][:, 0], run["error"][:, 1]) * 1e3, label=name, lw=0.8)
    ax.set(xlabel="s (degrees)", ylabel="|position error| (mm)", xlim=(0, 360),
           title="Table 4 in simulation: position error along the seed circle")
    ax.set_xticks(np.arange(0, 361, 72))
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "table4_errors.png", dpi=120)

    print(f"wrote {', '.join(p.name for p in sorted(args.out.glob('*.png')))} to {args.out.resolve()}")
    print(f"lengths {lengths.min():.1f}..{lengths.max():.1f} mm; CF tensions {crossed.tensions.min():.2f}..{crossed.tensions.max():.2f} N")


if __name__ == "__main__":
    main()
