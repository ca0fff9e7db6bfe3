"""Draws the wrench-feasible workspace of every example robot (examples/robots/*.toml) with cdpr.Robot:
the map in the plane for planar robots, a horizontal slice for spatial ones, with the anchors and,
where the file gives one, the frame box. Writes docs/img/robot-<name>.png.

Usage: python scripts/robot-pictures.py   (with cdpr installed: pip install ./crates/cdpr-py; matplotlib)
"""

import pathlib
import tomllib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cdpr  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
# Spatial robots: the height of the slice (m) and the orientation held (spatial pose: ZYZ angles).
SLICES = {"hangprinter": 0.3, "ipanema-8": 0.6}


def main():
    out = ROOT / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    for path in sorted((ROOT / "examples" / "robots").glob("*.toml")):
        name = path.stem
        robot = cdpr.Robot.from_toml(path)
        frame = tomllib.loads(path.read_text()).get("frame")
        lo, hi = np.asarray(robot.frame_min), np.asarray(robot.frame_max)
        xs = np.linspace(lo[0], hi[0], 161)
        ys = np.linspace(lo[1], hi[1], 161)
        gx, gy = np.meshgrid(xs, ys)
        if robot.pattern.startswith("planar"):
            ws = robot.workspace(xs, ys)
            feasible, title = ws.feasible, f"{name}: {robot.pattern}, {robot.cable_count} cables"
        else:
            z = SLICES[name]
            poses = np.zeros((gx.size, robot.dof))
            poses[:, 0], poses[:, 1], poses[:, 2] = gx.ravel(), gy.ravel(), z
            feasible = robot.wrench_feasible(poses).feasible.reshape(gx.shape)
            title = f"{name}: {robot.pattern}, {robot.cable_count} cables, slice z = {z} m"
        fig, ax = plt.subplots(figsize=(5.2, 4.6), dpi=110)
        ax.contourf(gx, gy, feasible.astype(float), levels=[-0.5, 0.5, 1.5], colors=["#f3f3f3", "#7fb8e6"])
        anchors = np.asarray(robot.anchors)
        ax.plot(anchors[:, 0], anchors[:, 1], "ks", ms=6, label="anchors")
        if frame:
            f0, f1 = np.asarray(frame["min_mm"]) * 1e-3, np.asarray(frame["max_mm"]) * 1e-3
            ax.plot([f0[0], f1[0], f1[0], f0[0], f0[0]], [f0[1], f0[1], f1[1], f1[1], f0[1]], "k--", lw=0.8,
                    label="[frame]")
        share = feasible.mean()
        ax.set_title(f"{title}\nwrench-feasible (blue): {100 * share:.0f} % of the box", fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        margin = 0.08
        ax.set_xlim(min(lo[0], anchors[:, 0].min()) - margin, max(hi[0], anchors[:, 0].max()) + margin)
        ax.set_ylim(min(lo[1], anchors[:, 1].min()) - margin, max(hi[1], anchors[:, 1].max()) + margin)
        ax.legend(loc="lower right", fontsize=7)
        fig.tight_layout()
        fig.savefig(out / f"robot-{name}.png")
        plt.close(fig)
        print(f"docs/img/robot-{name}.png: {100 * share:.1f} % feasible")


if __name__ == "__main__":
    main()
