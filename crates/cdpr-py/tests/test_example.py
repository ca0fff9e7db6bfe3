"""The example script runs end to end and writes its figures (scripts/test-python.sh installs matplotlib)."""

import pathlib
import runpy
import sys

import matplotlib  # noqa: F401  (the example needs it; a missing one should fail here, not skip)

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "seed_circle.py"


def test_seed_circle_example_writes_its_figures(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [str(EXAMPLE), "--out", str(tmp_path)])
    runpy.run_path(str(EXAMPLE), run_name="__main__")
    names = {p.name for p in tmp_path.glob("*.png")}
    assert names == {"fig5_lengths.png", "fig6_tensions.png", "workspace.png", "table4_errors.png"}
    out = capsys.readouterr().out
    assert "Table 4 (simulated)" in out and "| 144 |" in out
