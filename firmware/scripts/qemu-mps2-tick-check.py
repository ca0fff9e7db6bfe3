#!/usr/bin/env python3
"""Runs the tick-check build (feature `tick-check`) of the mps2-an386 board in QEMU and compares its
once-a-second reports (1000 ticks of `wait_tick` at 1 kHz, with the `micros()`/`cycles()` elapsed) with
the host's wall clock. Prints `N passed, N failed`.
    qemu-mps2-tick-check.py ELF [SECONDS]
"""

import importlib.util
import re
import sys
import time
from pathlib import Path

# The helpers live in qemu-mps2-lib.py (a name no `import` statement can spell).
_spec = importlib.util.spec_from_file_location("qemu_mps2", Path(__file__).with_name("qemu-mps2-lib.py"))
q = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(q)

LINE = re.compile(rb"tick n=(\d+) missed=(\d+) us=(\d+) cyc=(\d+) stack_free=(\d+)/(\d+) lost=(\d+),(\d+) stack_free_cyc=(\d+)")
TOLERANCE = 0.03  # 1000 ticks (and 1 s of micros and cycles) per wall second, within 3 %


def main():
    seconds = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    proc, ptys = q.start(sys.argv[1])
    reports = []
    try:
        host = q.open_raw(ptys["host"])
        buf = b""
        deadline = time.monotonic() + seconds + 5
        while len(reports) < seconds + 1 and time.monotonic() < deadline:
            buf += q.read_for(host, 1, 1.5)
            while b"\n" in buf:
                line, buf = buf.split(b"\n", 1)
                if m := LINE.search(line):
                    reports.append((time.monotonic(), [int(g) for g in m.groups()]))
    finally:
        q.stop(proc)
    checks = []
    # The first report may be partial (QEMU drops output until it sees the pty's reader): skip it.
    pairs = list(zip(reports, reports[1:]))[1:]
    for (t0, _), (t1, (n, missed, us, cyc, free, size, lost_h, lost_b, free_cyc)) in pairs:
        wall = t1 - t0
        rate = n / wall
        ok = abs(rate / 1000 - 1) < TOLERANCE and abs(us / 1e6 / wall - 1) < TOLERANCE and abs(cyc / 25e6 / wall - 1) < TOLERANCE
        checks.append(ok)
        print(f"{'ok  ' if ok else 'FAIL'} wall={wall:.4f} s ticks={n} ({rate:.1f}/s) missed={missed} "
              f"micros={us} cycles={cyc} ({cyc / 25:.0f} us) stack_free={free}/{size} ({free_cyc / 25:.0f} us) lost={lost_h},{lost_b}")
    if pairs:
        (t0, _), (t1, _) = pairs[0][0], pairs[-1][1]
        total = sum(r[0] for (_, (_, r)) in pairs)
        rate = total / (t1 - t0)
        ok = abs(rate / 1000 - 1) < TOLERANCE
        checks.append(ok)
        print(f"{'ok  ' if ok else 'FAIL'} overall: {total} ticks in {t1 - t0:.3f} s wall = {rate:.2f}/s")
    if len(pairs) < seconds - 3:
        checks.append(False)
        print(f"FAIL only {len(reports)} reports in {seconds} s")
    print(f"{sum(checks)} passed, {len(checks) - sum(checks)} failed")
    return 0 if all(checks) else 1


if __name__ == "__main__":
    sys.exit(main())
