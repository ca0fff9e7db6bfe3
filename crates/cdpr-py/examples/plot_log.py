"""The plots of `cdpr-cli report` from Python: a run's MCAP log read with `cdpr.read_log`.

    cdpr-cli run circle --mock --log run.mcap
    pip install ./crates/cdpr-py matplotlib
    python crates/cdpr-py/examples/plot_log.py run.mcap --out figures/

Writes lengths.png (commanded and measured per cable, with the length limits), tensions.png
(desired, estimated and, from a simulated run, true per cable, with f_min and f_max), error.png
(estimate minus set, and true minus set, with 0) and timing.png (period with the nominal T, jitter,
bus and compute times), and prints the sample count, the errors and the tension ranges. A log cut
short by a killed run reads up to its last complete chunk.
"""

from __future__ import annotations

import argparse
import json
import pathlib
from typing import Dict, List, Optional

import numpy as np

import cdpr


def limits(log: cdpr.Log) -> Dict[str, Optional[List[float]]]:
    """The robot's limits per cable from the log's metadata (N, m); None where the log has none."""
    meta = log.metadata.get("cdpr-run", {})
    return {k: (json.loads(meta[k]) if k in meta else None) for k in ("f_min_n", "f_max_n", "length_min_m", "length_max_m")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("log", type=pathlib.Path, help="an MCAP log of cdpr-cli run --log")
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("."), help="folder for the PNG files")
    args = ap.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = cdpr.read_log(args.log)
    args.out.mkdir(parents=True, exist_ok=True)
    timing = log["/cdpr/timing"]
    lengths, tensions = log["/cdpr/cables/length"], log["/cdpr/cables/tension"]
    pose_set, pose_est = log["/cdpr/pose/set"]["pose"], log["/cdpr/pose/estimated"]["pose"]
    # A kill can cut a cycle's messages between two chunks: keep the cycles every channel holds.
    n = min(len(timing["t"]), len(lengths["commanded"]), len(tensions["desired"]), len(pose_set), len(pose_est))
    if n == 0:
        raise SystemExit(f"{args.log}: no control cycles in the log")
    t = timing["t"][:n]
    lim = limits(log)
    truth = tensions.get("true")
    has_truth = truth is not None and truth.ndim == 2 and not np.isnan(truth[:n]).all()
    pose_true = log["/cdpr/pose/true"]["pose"][:n] if "/cdpr/pose/true" in log and len(log["/cdpr/pose/true"]["log_time"]) >= n else None

    def per_cable(file: str, name: str, ylabel: str, lines, lo: Optional[List[float]], hi: Optional[List[float]], lo_name: str, hi_name: str, unit: str, scale: float) -> None:
        fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
        for i, ax in enumerate(axes.flat):
            for label, values, kw in lines:
                ax.plot(t, values[:n, i] * scale, label=label, **kw)
            for v, vname in ((lo, lo_name), (hi, hi_name)):
                if v is not None:
                    ax.axhline(v[i] * scale, color="0.35", lw=0.9, ls="--", label=f"{vname} = {v[i] * scale:g} {unit}")
            ax.set(title=f"cable {i + 1}", ylabel=ylabel)
            ax.grid(True, alpha=0.3)
        for ax in axes[1]:
            ax.set_xlabel("t [s]")
        axes[0, 1].legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
        fig.suptitle(name)
        fig.tight_layout()
        fig.savefig(args.out / file, dpi=110)
        plt.close(fig)

    per_cable("lengths.png", "Cable lengths", "length [mm]",
              [("commanded", lengths["commanded"], {"lw": 1.6}), ("measured (encoders)", lengths["measured"], {"lw": 0.9})],
              lim["length_min_m"], lim["length_max_m"], "L_min", "L_max", "mm", 1e3)
    tension_lines = [("desired", tensions["desired"], {"lw": 1.6}), ("estimated", tensions["estimated"], {"lw": 0.9})]
    if has_truth:
        tension_lines.append(("true (simulator)", truth, {"lw": 0.9, "color": "k"}))
    per_cable("tensions.png", "Cable tensions", "tension [N]", tension_lines, lim["f_min_n"], lim["f_max_n"], "f_min", "f_max", "N", 1.0)

    panels = [("estimate (FK on encoders) minus set pose", pose_est[:n] - pose_set[:n])]
    if pose_true is not None:
        panels.append(("true: simulator's pose minus set pose", pose_true - pose_set[:n]))
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 3.6 * len(panels)), squeeze=False)
    for ax, (title, e) in zip(axes[:, 0], panels):
        ax.plot(t, e[:, 0] * 1e3, label="dX")
        ax.plot(t, e[:, 1] * 1e3, label="dY")
        ax.axhline(0.0, color="0.35", lw=0.9, ls="--", label="0 mm")
        ax.set(title=title, xlabel="t [s]", ylabel="error [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle("Pose error")
    fig.tight_layout()
    fig.savefig(args.out / "error.png", dpi=110)
    plt.close(fig)

    rate = float(log.metadata.get("cdpr-run", {}).get("rate_hz", "nan"))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    a1.plot(t, timing["period"][:n] * 1e3, label="period")
    if np.isfinite(rate) and rate > 0:
        a1.axhline(1e3 / rate, color="0.35", lw=0.9, ls="--", label=f"T = {1e3 / rate:g} ms")
    a1.set(title="period (start to start)", ylabel="period [ms]")
    for key, label in (("jitter", "jitter"), ("bus_time", "bus"), ("compute_time", "compute")):
        a2.plot(t, timing[key][:n] * 1e3, label=label, lw=0.8)
    a2.axhline(0.0, color="0.35", lw=0.9, ls="--", label="0 ms")
    a2.set(title="jitter, bus transaction, compute", xlabel="t [s]", ylabel="time [ms]")
    for ax in (a1, a2):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle("Loop timing")
    fig.tight_layout()
    fig.savefig(args.out / "timing.png", dpi=110)
    plt.close(fig)

    track = np.hypot(*(pose_est[:n, :2] - pose_set[:n, :2]).T)
    print(f"{args.log}: {n} cycles, {t[-1] - t[0]:.2f} s; tracking error (x, y) max {track.max() * 1e3:.3f} mm, "
          f"rms {np.sqrt(np.mean(track ** 2)) * 1e3:.3f} mm")
    if pose_true is not None:
        e = np.hypot(*(pose_true[:, :2] - pose_set[:n, :2]).T)
        print(f"true error max {e.max() * 1e3:.3f} mm, rms {np.sqrt(np.mean(e ** 2)) * 1e3:.3f} mm")
    d = tensions["desired"][:n]
    print(f"tension desired {np.nanmin(d):.2f} .. {np.nanmax(d):.2f} N")
    print(f"wrote {', '.join(p.name for p in sorted(args.out.glob('*.png')))} to {args.out.resolve()}")


if __name__ == "__main__":
    main()
