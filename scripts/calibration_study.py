#!/usr/bin/env python3
"""The calibration study of issue 10, through the CLI as a user runs it, on the simulated robot.

For each seed (the plant's unknown errors: anchors 2 mm off, drums 0.2 % large plus +-0.1 % each,
servo load gains +-3 %): `calibrate geometry --mock --sheet 3x3` and `--self 50`, `calibrate load
--mock`, then `simulate circle` and `simulate edge` (a path not used in the calibration) with the
controller's model from each file, against the same plant. Prints markdown tables of the max true
error (median and 95th percentile over seeds) and the tension estimate error.

Also prints the per-seed improvement ratio (uncalibrated / calibrated max true error) and counts the
safety stops that the tension estimate tripped while the true tensions stayed inside the supervisor's band.

Usage: python3 scripts/calibration_study.py [--seeds 20] [--cli target/release/cdpr-cli] [--keep DIR]
       python3 scripts/calibration_study.py --from DIR/results.json   (the tables again, no runs)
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
    ap.add_argument("--keep", help="keep the robot files and write every run's JSON (results.json) in this directory")
    ap.add_argument("--from", dest="source", help="print the tables again from a results.json written by --keep")
    a = ap.parse_args()
    if a.source:
        return reanalyse(a.source)
    rows = {}
    gains = []
    reports = {}
    if a.keep:
        os.makedirs(a.keep, exist_ok=True)
    tmp = a.keep or tempfile.mkdtemp(prefix="cdpr-calib-")
    for seed in range(a.seeds):
        s = str(seed)
        files = {"none": "seed"}
        for name, mode in [("sheet 3x3", ["--sheet", "3x3"]), ("self 50", ["--self", "50"])]:
            path = os.path.join(tmp, f"{name.replace(' ', '-')}-{s}.toml")
            reports[(name, seed)] = run(a.cli, "calibrate", "geometry", "--mock", "--seed", s, *mode, "--out", path,
                                        "--json")
            files[name] = path
        load = os.path.join(tmp, f"load-{s}.toml")
        r = run(a.cli, "calibrate", "load", "--mock", "--seed", s, "--weight", "0.5", "--robot", files["sheet 3x3"],
                "--out", load, "--json")
        reports[("load", seed)] = r
        gains += [abs(x["newton_per_count"] / x["plant_newton_per_count"] - 1) for x in r["servos"]]
        files["sheet 3x3 + load"] = load
        for name, robot in files.items():
            for curve in ["circle", "edge"]:
                for control in ["position", "hybrid"]:
                    j = run(a.cli, "simulate", curve, "--control", control, "--seed", s, "--rate", a.rate,
                            "--robot", robot, "--json")
                    rows.setdefault((name, curve, control), []).append(j)
        print(f"seed {seed} done", file=sys.stderr)
    if a.keep:
        with open(os.path.join(a.keep, "results.json"), "w") as f:
            json.dump({"seeds": a.seeds, "rate": a.rate, "gains": gains,
                       "runs": [{"calibration": n, "curve": c, "control": k, "seed": i, **j}
                                for (n, c, k), js in rows.items() for i, j in enumerate(js)],
                       "calibrations": [{"mode": n, "seed": i, **r} for (n, i), r in reports.items()]}, f, indent=1)
    report(rows, gains, a.seeds, a.rate)


# A stop is false if the true tensions never left the supervisor's band (slack 0.5 N, 1.2 f_max = 24 N):
# the estimate tripped it, not the cables.
SLACK_N, OVER_N = 0.5, 24.0


def report(rows, gains, seeds, rate):
    done = lambda j: j["outcome"] == "completed"
    print(f"{seeds} seeds, {rate} Hz; max true error over each run, mm (a stopped run counts up to its stop); "
          f"tension estimate error rms, N\n")
    print("| calibration | curve | control | max error median | 95th pct | completed runs only: median | 95th pct "
          "| est. error rms median | safety stops (false) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (name, curve, control), js in rows.items():
        e = [j["max_true_error_m"] * 1e3 for j in js]
        ec = [j["max_true_error_m"] * 1e3 for j in js if done(j)]
        t = [j["tension_error_rms_n"] for j in js]
        stops = [j for j in js if not done(j)]
        false = sum(j["tension_min_n"] > SLACK_N and j["tension_max_n"] < OVER_N for j in stops)
        c = f"{statistics.median(ec):.2f} | {pct(ec, 0.95):.2f}" if ec else "- | -"
        print(f"| {name} | {curve} | {control} | {statistics.median(e):.2f} | {pct(e, 0.95):.2f} | {c} | "
              f"{statistics.median(t):.2f} | {len(stops)}/{len(js)} ({false}) |")
    print(f"\nload calibration: fitted gain vs the plant's, over {len(gains)} servos: "
          f"median {statistics.median(gains) * 100:.2f} %, largest {max(gains) * 100:.2f} %, "
          f"within 2 %: {sum(g <= 0.02 for g in gains)}/{len(gains)}")
    # Improvement ratio per seed: max true error uncalibrated / calibrated, same seed, curve and control.
    print("\nimprovement ratio per seed (uncalibrated / calibrated max true error), over all seeds and over the "
          "seeds where both runs completed:\n")
    print("| calibration | curve | control | ratio median | ratio min | both completed: seeds | ratio median |")
    print("|---|---|---|---|---|---|---|")
    for (name, curve, control), js in rows.items():
        if name == "none":
            continue
        pairs = list(zip(rows[("none", curve, control)], js))
        r = [b["max_true_error_m"] / j["max_true_error_m"] for b, j in pairs]
        rc = [b["max_true_error_m"] / j["max_true_error_m"] for b, j in pairs if done(b) and done(j)]
        m = f"{statistics.median(rc):.2f}" if rc else "-"
        print(f"| {name} | {curve} | {control} | {statistics.median(r):.2f} | {min(r):.2f} | {len(rc)} | {m} |")
    # Tension estimate error of hybrid control with and without the load calibration (same geometry).
    for curve in ["circle", "edge"]:
        a_ = [j["tension_error_rms_n"] for j in rows.get(("sheet 3x3", curve, "hybrid"), [])]
        b_ = [j["tension_error_rms_n"] for j in rows.get(("sheet 3x3 + load", curve, "hybrid"), [])]
        if a_ and b_:
            d = [y - x for x, y in zip(a_, b_)]
            print(f"\nhybrid, {curve}, tension estimate error rms, N: nominal sensor median {statistics.median(a_):.2f} "
                  f"(95th pct {pct(a_, 0.95):.2f}), load-calibrated {statistics.median(b_):.2f} "
                  f"(95th pct {pct(b_, 0.95):.2f}); per-seed change median {statistics.median(d):+.3f}")


def reanalyse(path):
    with open(path) as f:
        d = json.load(f)
    rows = {}
    for r in sorted(d["runs"], key=lambda r: r["seed"]):
        rows.setdefault((r["calibration"], r["curve"], r["control"]), []).append(r)
    report(rows, d["gains"], d["seeds"], d["rate"])


if __name__ == "__main__":
    main()
