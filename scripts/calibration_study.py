#!/usr/bin/env python3
"""The calibration study of issue 10, through the CLI as a user runs it, on the simulated robot.

For each seed (the plant's unknown errors: anchors 2 mm off, drums 0.2 % large plus +-0.1 % each,
servo load gains +-3 %): `calibrate geometry --mock --sheet 3x3` and `--self 50`, `calibrate load
--mock`, then `simulate circle` and `simulate edge` (a path not used in the calibration) with the
controller's model from each file, against the same plant. Prints markdown tables of the max true
error (median and 95th percentile over seeds) and the tension estimate error.

Usage: python3 scripts/calibration_study.py [--seeds 20] [--cli target/release/cdpr-cli]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run(cli, *args):
    out = subprocess.run([cli, *args], capture_output=True, text=True)
    if out.returncode not in (0, 5):
        sys.exit(f"{' '.join(args)}: exit {out.returncode}\n{out.stderr}")
    return json.loads(out.stdout)


def pct(values, q):
    v = sorted(values)
    k = (len(v) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--cli", default="target/release/cdpr-cli")
    ap.add_argument("--rate", default="200")
    a = ap.parse_args()
    rows = {}
    gains = []
    tmp = tempfile.mkdtemp(prefix="cdpr-calib-")
    for seed in range(a.seeds):
        s = str(seed)
        files = {"none": "seed"}
        for name, mode in [("sheet 3x3", ["--sheet", "3x3"]), ("self 50", ["--self", "50"])]:
            path = os.path.join(tmp, f"{name.replace(' ', '-')}-{s}.toml")
            run(a.cli, "calibrate", "geometry", "--mock", "--seed", s, *mode, "--out", path, "--json")
            files[name] = path
        load = os.path.join(tmp, f"load-{s}.toml")
        r = run(a.cli, "calibrate", "load", "--mock", "--seed", s, "--weight", "0.5", "--robot", files["sheet 3x3"],
                "--out", load, "--json")
        gains += [abs(x["newton_per_count"] / x["plant_newton_per_count"] - 1) for x in r["servos"]]
        files["sheet 3x3 + load"] = load
        for name, robot in files.items():
            for curve in ["circle", "edge"]:
                for control in ["position", "hybrid"]:
                    j = run(a.cli, "simulate", curve, "--control", control, "--seed", s, "--rate", a.rate,
                            "--robot", robot, "--json")
                    rows.setdefault((name, curve, control), []).append(j)
        print(f"seed {seed} done", file=sys.stderr)
    print(f"{a.seeds} seeds, {a.rate} Hz; max true error over each run, mm; tension estimate error rms, N\n")
    print("| calibration | curve | control | max error median | 95th pct | est. error rms median | safety stops |")
    print("|---|---|---|---|---|---|---|")
    for (name, curve, control), js in rows.items():
        e = [j["max_true_error_m"] * 1e3 for j in js]
        t = [j["tension_error_rms_n"] for j in js]
        stops = sum(j["outcome"] != "completed" for j in js)
        print(f"| {name} | {curve} | {control} | {statistics.median(e):.2f} | {pct(e, 0.95):.2f} | "
              f"{statistics.median(t):.2f} | {stops}/{len(js)} |")
    print(f"\nload calibration: fitted gain vs the plant's, over {len(gains)} servos: "
          f"median {statistics.median(gains) * 100:.2f} %, largest {max(gains) * 100:.2f} %")


if __name__ == "__main__":
    main()
