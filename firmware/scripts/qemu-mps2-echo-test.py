#!/usr/bin/env python3
"""Runs the echo build (the placeholder `cdpr_firmware::run`) of the mps2-an386 board in QEMU and checks
the links: host bytes come back on the host pty and go out on the bus pty; bus bytes reach the host.
Then sends bursts to measure how fast QEMU's UARTs carry bytes. Prints `N passed, N failed`.
    qemu-mps2-echo-test.py ELF
"""

import os
import importlib.util
import sys
import time
from pathlib import Path

# The helpers live in qemu-mps2-lib.py (a name no `import` statement can spell).
_spec = importlib.util.spec_from_file_location("qemu_mps2", Path(__file__).with_name("qemu-mps2-lib.py"))
q = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(q)

results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name} {detail}")


def main():
    proc, ptys = q.start(sys.argv[1])
    print(f"ptys: {ptys}")
    try:
        host, bus = q.open_raw(ptys["host"]), q.open_raw(ptys["bus"])
        time.sleep(1.5)  # QEMU notices a pty's reader within about a second
        q.drain(host), q.drain(bus)

        msg = b"hello cdpr \x00\xff\x55"
        os.write(host, msg)
        back, out = q.read_for(host, len(msg), 2), q.read_for(bus, len(msg), 2)
        check("host -> host echo", back == msg, repr(back))
        check("host -> bus", out == msg, repr(out))

        msg = b"\xff\xff\x01\x04\x02\x38\x02\xbe"  # a servo-reply-like frame
        os.write(bus, msg)
        up = q.read_for(host, len(msg), 2)
        check("bus -> host", up == msg, repr(up))
        check("bus -> nothing back on bus", q.drain(bus) == b"")

        for n in (256, 1000):
            data = bytes(i & 0xFF for i in range(n))
            t0 = time.monotonic()
            os.write(bus, data)
            up = q.read_for(host, n, 10)
            dt = time.monotonic() - t0
            check(f"bus -> host burst {n} B", up == data, f"{len(up)} B in {dt * 1e3:.1f} ms = {len(up) / dt / 1e3:.1f} kB/s")
        for n in (256, 1000):
            data = bytes((i * 7) & 0xFF for i in range(n))
            t0 = time.monotonic()
            os.write(host, data)
            back = q.read_for(host, n, 10)
            dt = time.monotonic() - t0
            out = q.read_for(bus, n, 2)
            check(f"host -> host+bus burst {n} B", back == data and out == data,
                  f"{len(back)}+{len(out)} B, echo in {dt * 1e3:.1f} ms = {len(back) / dt / 1e3:.1f} kB/s")
    finally:
        q.stop(proc)
    print(f"{sum(results)} passed, {len(results) - sum(results)} failed")
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
