"""The log-plotting example draws `cdpr-cli report`'s four figures from a log of the CLI."""

import pathlib
import runpy
import subprocess
import sys

import matplotlib  # noqa: F401  (the example needs it; a missing one should fail here, not skip)

ROOT = pathlib.Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "crates" / "cdpr-py" / "examples" / "plot_log.py"


def cli() -> pathlib.Path:
    # scripts/test.sh builds the workspace before the Python tests; a missing binary is a failure.
    found = [ROOT / "target" / p / "cdpr-cli" for p in ("debug", "release") if (ROOT / "target" / p / "cdpr-cli").exists()]
    assert found, "cdpr-cli is not built: run cargo build -p cdpr-cli (scripts/test.sh does)"
    return found[0]


def test_plot_log_example_draws_the_report_figures(tmp_path, monkeypatch, capsys):
    log = tmp_path / "run.mcap"
    subprocess.run([str(cli()), "run", "circle", "--mock", "--laps", "0.05", "--quiet", "--log", str(log)],
                   check=True, timeout=120, capture_output=True)
    out = tmp_path / "figs"
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), str(log), "--out", str(out)])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    assert {p.name for p in out.glob("*.png")} == {"lengths.png", "tensions.png", "error.png", "timing.png"}
    text = capsys.readouterr().out
    # A twentieth of a lap at 200 Hz and 50 mm/s: about 440 cycles (ramp included).
    cycles = int(text.split(": ", 1)[1].split(" cycles")[0])
    assert 300 < cycles < 800, text
    assert "true error max" in text and "tension desired" in text
