"""read_log: the CLI's MCAP logs as numpy arrays (docs/logs.md)."""

import json
import os
import pathlib
import struct
import subprocess

import numpy as np
import pytest

import cdpr

ROOT = pathlib.Path(__file__).resolve().parents[3]


def record(op: int, content: bytes) -> bytes:
    return bytes([op]) + struct.pack("<Q", len(content)) + content


def s(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def tiny_log(messages, chunked=True, end=True, meta=True) -> bytes:
    """A minimal MCAP file as the CLI writes them: schema, channel, JSON messages in a chunk."""
    schema = record(0x03, struct.pack("<H", 1) + s("cdpr.CableLengths") + s("jsonschema") + s("{}"))
    channel = record(0x04, struct.pack("<HH", 1, 1) + s("/cdpr/cables/length") + s("json") + struct.pack("<I", 0))
    body = b"".join(
        record(0x05, struct.pack("<HIQQ", 1, i, t, t) + json.dumps(m).encode()) for i, (t, m) in enumerate(messages)
    )
    inner = schema + channel + body
    chunk = record(0x06, struct.pack("<QQQI", 0, 0, len(inner), 0) + s("") + struct.pack("<Q", len(inner)) + inner)
    meta_record = record(0x0C, s("cdpr-run") + struct.pack("<I", len(s("robot") + s("seed"))) + s("robot") + s("seed"))
    out = b"\x89MCAP0\r\n" + record(0x01, s("") + s("cdpr")) + (chunk if chunked else inner) + (meta_record if meta else b"")
    return out + (record(0x02, bytes(20)) + b"\x89MCAP0\r\n" if end else b"")


MESSAGES = [
    (1_000_000_000 + 5_000_000 * k, {"cycle": k, "phase": "circle", "commanded": [1.0, 2.0, 3.0, 4.0 + k],
                                       "estimated": None if k == 0 else [1.0, 2.0, None, 4.0]})
    for k in range(3)
]


def test_reads_json_messages_into_arrays(tmp_path):
    path = tmp_path / "tiny.mcap"
    path.write_bytes(tiny_log(MESSAGES))
    log = cdpr.read_log(path)
    assert log.topics == ["/cdpr/cables/length"] and log.metadata == {"cdpr-run": {"robot": "seed"}}
    cols = log["/cdpr/cables/length"]
    assert np.array_equal(cols["cycle"], [0, 1, 2]) and cols["cycle"].dtype == np.int64
    assert cols["commanded"].shape == (3, 4) and cols["commanded"][2, 3] == 6.0
    assert np.isnan(cols["estimated"][0]).all() and np.isnan(cols["estimated"][1, 2]) and cols["estimated"][1, 0] == 1.0
    assert np.allclose(cols["log_time"], [1.0, 1.005, 1.010])
    assert list(cols["phase"]) == ["circle"] * 3
    assert log.messages("/cdpr/cables/length")[1]["cycle"] == 1
    with pytest.raises(KeyError, match="no topic '/cdpr/timing'"):
        log["/cdpr/timing"]


def test_is_lenient_with_a_log_cut_short(tmp_path):
    data = tiny_log(MESSAGES, chunked=False, end=False, meta=False)
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:-10])  # the last message is incomplete
    log = cdpr.read_log(path)
    assert len(log["/cdpr/cables/length"]["cycle"]) == 2


def test_refuses_files_that_are_not_mcap(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(cdpr.Robot.seed().to_toml())
    with pytest.raises(cdpr.InputError, match="not an MCAP file"):
        cdpr.read_log(path)


def cli() -> pathlib.Path:
    for profile in ("debug", "release"):
        exe = ROOT / "target" / profile / "cdpr-cli"
        if exe.exists():
            return exe
    pytest.skip("cdpr-cli is not built (cargo build -p cdpr-cli)")


def test_reads_a_log_of_the_cli(tmp_path, robot):
    path = tmp_path / "run.mcap"
    subprocess.run([str(cli()), "run", "circle", "--mock", "--laps", "0.02", "--speed", "0.06", "--quiet", "--log", str(path)],
                   check=True, timeout=120, capture_output=True)
    log = cdpr.read_log(path)
    assert log.metadata["cdpr-run"]["robot"] == "seed"
    per_cycle = ["/cdpr/cables/length", "/cdpr/cables/tension", "/cdpr/pose/set", "/cdpr/pose/estimated", "/cdpr/timing"]
    counts = {t: len(log[t]["log_time"]) for t in per_cycle}
    assert len(set(counts.values())) == 1 and counts["/cdpr/timing"] > 10, counts
    lengths = log["/cdpr/cables/length"]
    assert lengths["commanded"].shape[1] == 4
    assert np.array_equal(lengths["commanded_steps"], robot.length_to_steps(lengths["commanded"]))
    pose_set = log["/cdpr/pose/set"]["pose"]
    assert pose_set.shape[1] == 3 and np.abs(pose_set[:, 2]).max() < 0.05  # phi, rad
    # The estimate follows the set pose to millimetres in the simulator.
    err = log["/cdpr/pose/estimated"]["pose"][:, :2] - pose_set[:, :2]
    assert np.abs(err).max() < 0.01


def test_frames_are_pandas_data_frames(tmp_path):
    import pandas as pd  # scripts/test-python.sh installs it: a missing pandas fails, never skips
    path = tmp_path / "tiny.mcap"
    path.write_bytes(tiny_log(MESSAGES))
    frame = cdpr.read_log(path).frame("/cdpr/cables/length")
    assert isinstance(frame, pd.DataFrame) and len(frame) == 3
    assert list(frame["commanded_4"]) == [4.0, 5.0, 6.0] and frame.index.name == "log_time"
