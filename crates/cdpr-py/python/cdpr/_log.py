"""Reading the CLI's MCAP run logs (docs/logs.md) into numpy arrays, without extra dependencies.

The CLI writes uncompressed chunks of JSON messages and flushes whole chunks, so a log of a killed
run lacks its summary and end magic: the reader is lenient and stops at the first incomplete record.
"""

from __future__ import annotations

import json
import math
import os
import struct
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple, Union

import numpy as np

from ._core import InputError

MAGIC = b"\x89MCAP0\r\n"
_SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _METADATA = 0x03, 0x04, 0x05, 0x06, 0x0C


class _Reader:
    def __init__(self, data: bytes, pos: int = 0) -> None:
        self.data, self.pos = data, pos

    def take(self, n: int) -> bytes:
        if self.pos + n > len(self.data):
            raise EOFError
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return struct.unpack("<H", self.take(2))[0]

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def u64(self) -> int:
        return struct.unpack("<Q", self.take(8))[0]

    def string(self) -> str:
        return self.take(self.u32()).decode("utf-8")

    def string_map(self) -> Dict[str, str]:
        end = self.u32() + self.pos
        out = {}
        while self.pos < end:
            k = self.string()
            out[k] = self.string()
        return out


def _records(data: bytes, pos: int) -> Iterator[Tuple[int, bytes]]:
    """(opcode, content) of every complete record from pos; stops at a truncated one."""
    r = _Reader(data, pos)
    while r.pos < len(data):
        try:
            op = r.take(1)[0]
            content = r.take(r.u64())
        except EOFError:
            return
        yield op, content


class Log:
    """An MCAP run log: per topic, the messages' fields as numpy arrays (see :func:`read_log`)."""

    def __init__(self, path: str, topics: Dict[str, List[Tuple[int, Any]]], schemas: Dict[str, str],
                 metadata: Dict[str, Dict[str, str]]) -> None:
        self.path = path
        self._messages = topics
        self.schemas = schemas
        """Schema name per topic, e.g. 'foxglove.PoseInFrame'."""
        self.metadata = metadata
        """Metadata records by name, e.g. ``log.metadata['cdpr-run']['robot']``."""
        self._arrays: Dict[str, Dict[str, np.ndarray]] = {}

    @property
    def topics(self) -> List[str]:
        """The topics, in the order their channels appear."""
        return list(self._messages)

    def messages(self, topic: str) -> List[Any]:
        """The decoded JSON messages of a topic."""
        return [m for _, m in self._messages[self._check(topic)]]

    def _check(self, topic: str) -> str:
        if topic not in self._messages:
            raise KeyError(f"{self.path}: no topic {topic!r}; the log has {', '.join(self._messages)}")
        return topic

    def __getitem__(self, topic: str) -> Dict[str, np.ndarray]:
        """The fields of a topic as arrays, one entry per message: ``log_time`` (s, Unix epoch),
        nested keys joined by '.', per-cable lists as (K, 4) arrays (null as NaN), and for poses
        ``pose`` = (x, y, phi), shape (K, 3)."""
        if topic not in self._arrays:
            self._arrays[topic] = _columns(self._messages[self._check(topic)], self.schemas.get(topic, ""))
        return self._arrays[topic]

    def __contains__(self, topic: object) -> bool:
        return topic in self._messages

    def __len__(self) -> int:
        return len(self._messages)

    def __repr__(self) -> str:
        counts = ", ".join(f"{t}: {len(m)}" for t, m in self._messages.items())
        return f"Log({self.path!r}, {counts})"

    def frame(self, topic: str) -> Any:
        """The topic as a pandas DataFrame (vector columns split into ``name_1 .. name_n``), indexed
        by ``log_time``. Needs pandas."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Log.frame needs pandas (pip install pandas); Log[topic] gives numpy arrays") from e
        cols: Dict[str, Any] = {}
        for k, v in self[topic].items():
            if v.ndim == 1:
                cols[k] = v
            elif v.ndim == 2:
                for i in range(v.shape[1]):
                    cols[f"{k}_{i + 1}"] = v[:, i]
        return pd.DataFrame(cols).set_index("log_time")


def _flatten(obj: Any, prefix: str, out: Dict[str, Any]) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            _flatten(v, f"{prefix}.{k}" if prefix else k, out)
    elif isinstance(obj, list) and obj and all(isinstance(x, dict) for x in obj):
        # A list of records (e.g. one per servo): one list per field.
        keys: List[str] = []
        for x in obj:
            keys += [k for k in x if k not in keys]
        for k in keys:
            out[f"{prefix}.{k}"] = [x.get(k) for x in obj]
    else:
        out[prefix] = obj


def _column(values: List[Any]) -> np.ndarray:
    if all(isinstance(v, bool) for v in values):
        return np.array(values, dtype=bool)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return np.array(values, dtype=np.int64)
    if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values):
        return np.array([math.nan if v is None else v for v in values], dtype=np.float64)
    if all(isinstance(v, str) for v in values):
        return np.array(values, dtype=str)
    lists = [v for v in values if isinstance(v, list)]
    if lists and all(v is None or isinstance(v, list) for v in values):
        width = max(len(v) for v in lists)
        flat = [x for v in lists for x in v]
        if all(x is None or (isinstance(x, (int, float)) and not isinstance(x, bool)) for x in flat):
            is_int = all(isinstance(x, int) for x in flat) and len(lists) == len(values)
            rows = [[math.nan] * width if v is None else [math.nan if x is None else x for x in v] + [math.nan] * (width - len(v)) for v in values]
            a = np.array(rows, dtype=np.float64)
            return a.astype(np.int64) if is_int and not np.isnan(a).any() else a
    out = np.empty(len(values), dtype=object)
    out[:] = values
    return out


def _columns(messages: List[Tuple[int, Any]], schema: str) -> Dict[str, np.ndarray]:
    flat: List[Dict[str, Any]] = []
    for _, m in messages:
        row: Dict[str, Any] = {}
        _flatten(m if isinstance(m, dict) else {"value": m}, "", row)
        flat.append(row)
    keys: List[str] = []
    for row in flat:
        keys += [k for k in row if k not in keys]
    cols = {"log_time": np.array([t for t, _ in messages], dtype=np.float64) * 1e-9}
    for k in keys:
        cols[k] = _column([row.get(k) for row in flat])
    if schema == "foxglove.PoseInFrame" and "pose.position.x" in cols:
        phi = 2.0 * np.arctan2(cols["pose.orientation.z"], cols["pose.orientation.w"])
        cols["pose"] = np.stack([cols["pose.position.x"], cols["pose.position.y"], phi], axis=-1)
    return cols


def read_log(path: Union[str, "os.PathLike[str]"], topics: Optional[Sequence[str]] = None) -> Log:
    """Reads a cdpr MCAP run log (``cdpr-cli run ... --log FILE.mcap``): ``log[topic]`` gives the
    fields of every message as numpy arrays, ``log.frame(topic)`` a pandas DataFrame, and
    ``log.metadata['cdpr-run']`` the run's robot, controller and rate. ``topics`` limits what is
    decoded. Lenient: a log cut short by a killed run reads up to its last complete chunk.
    Raises InputError for a file that is not MCAP or uses a compression this reader lacks."""
    p = os.fspath(path)
    with open(p, "rb") as f:
        data = f.read()
    if not data.startswith(MAGIC):
        raise InputError(f"{p}: not an MCAP file (no MCAP magic at the start)")
    wanted = set(topics) if topics is not None else None
    schemas: Dict[int, str] = {}
    channels: Dict[int, Tuple[str, str]] = {}
    by_topic: Dict[str, List[Tuple[int, Any]]] = {}
    schema_of: Dict[str, str] = {}
    metadata: Dict[str, Dict[str, str]] = {}

    def handle(op: int, content: bytes) -> None:
        r = _Reader(content)
        if op == _SCHEMA:
            sid = r.u16()
            schemas[sid] = r.string()
        elif op == _CHANNEL:
            cid, sid = r.u16(), r.u16()
            topic, encoding = r.string(), r.string()
            channels[cid] = (topic, encoding)
            if wanted is None or topic in wanted:
                by_topic.setdefault(topic, [])
                schema_of[topic] = schemas.get(sid, "")
        elif op == _MESSAGE:
            cid = r.u16()
            r.u32()  # sequence
            log_time = r.u64()
            r.u64()  # publish time
            topic, encoding = channels.get(cid, ("", ""))
            if topic in by_topic:
                body = content[r.pos :]
                by_topic[topic].append((log_time, json.loads(body) if encoding == "json" else body))
        elif op == _CHUNK:
            r.u64(), r.u64(), r.u64(), r.u32()
            compression = r.string()
            if compression:
                raise InputError(f"{p}: chunk compression {compression!r} is not supported (the CLI writes uncompressed logs)")
            records = r.take(r.u64())
            for op2, c2 in _records(records, 0):
                handle(op2, c2)
        elif op == _METADATA:
            name = r.string()
            metadata[name] = r.string_map()

    for op, content in _records(data, len(MAGIC)):
        try:
            handle(op, content)
        except (EOFError, UnicodeDecodeError, json.JSONDecodeError):
            break  # a damaged record ends a lenient read
    return Log(p, by_topic, schema_of, metadata)
