#!/usr/bin/env python3
"""Checks the Arduino Mega board in the simavr harness: the echo example must echo host bytes back on
usart0 and forward them to usart1, and forward usart1 bytes to usart0; the ticks example must tick at
50 Hz of simulated time, count missed ticks, and the harness must run at about real time.

Also runs the f32bench example linked both ways (feature avr-libc-float off and on).

Usage: firmware/scripts/simavr-check.py [--skip-build] [--skip-float]
(builds the harness and the examples first)
Exits non-zero on the first failed check; prints 'N passed, N failed' at the end.
"""
import os
import re
import select
import subprocess
import sys
import termios
import time
import tty

FW = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
BOARD = os.path.join(FW, "boards", "arduino-mega")
HARNESS = os.path.join(FW, "simavr", "build", "cdpr-simavr")
EXAMPLES = os.path.join(FW, "target", "avr-none", "release", "examples")

results = []


def check(name, ok, detail=""):
    results.append(ok)
    print(f"{'ok  ' if ok else 'FAIL'} {name} {detail}", flush=True)


def build():
    subprocess.run([os.path.join(FW, "scripts", "simavr-build.sh")], check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["cargo", "build", "--release", "--example", "echo", "--example", "ticks", "--example", "panic"],
                   cwd=BOARD, check=True)


def start(elf, *args):
    p = subprocess.Popen([HARNESS, *args, elf], stdout=subprocess.PIPE, text=True)
    ports = {}
    for _ in range(2):
        name, path = p.stdout.readline().split()
        ports[name] = path
    return p, ports


def open_raw(path):
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY)
    tty.setraw(fd)
    return fd


def read_for(fd, seconds, want=None):
    """Reads what arrives within `seconds`, stopping early once `want` bytes are in."""
    data = b""
    end = time.monotonic() + seconds
    while time.monotonic() < end and (want is None or len(data) < want):
        r, _, _ = select.select([fd], [], [], max(0, end - time.monotonic()))
        if r:
            data += os.read(fd, 4096)
    return data


def stop(p):
    p.terminate()
    out, _ = p.communicate(timeout=10)
    m = re.search(r"exit (.*)", out)
    return dict(kv.split("=") for kv in m.group(1).split()) if m else {}, p.returncode


def echo_test():
    p, ports = start(os.path.join(EXAMPLES, "echo.elf"))
    print(f"harness: usart0 {ports['usart0']} usart1 {ports['usart1']}")
    h, b = open_raw(ports["usart0"]), open_raw(ports["usart1"])
    time.sleep(0.2)  # let the firmware boot and enable its receivers
    msg = bytes(range(256)) * 2  # every byte value, more than the 64-byte host ring
    os.write(h, msg)
    got_h = read_for(h, 3.0, len(msg))
    got_b = read_for(b, 1.0, len(msg))
    check("usart0 -> usart0 echo", got_h == msg, f"({len(got_h)}/{len(msg)} bytes)")
    check("usart0 -> usart1 forward", got_b == msg, f"({len(got_b)}/{len(msg)} bytes)")
    reply = b"\xff\xff\x01\x02\x00\xfc" * 20  # SM30-like status frames
    t0 = time.monotonic()
    os.write(b, reply)
    got = read_for(h, 3.0, len(reply))
    dt = time.monotonic() - t0
    check("usart1 -> usart0 forward", got == reply, f"({len(got)}/{len(reply)} bytes in {dt*1e3:.1f} ms)")
    stats, rc = stop(p)
    print("harness exit:", stats)
    check("every tty byte fed to its UART", stats.get("fed0") == str(len(msg)) and stats.get("fed1") == str(len(reply)),
          f"(fed0={stats.get('fed0')} fed1={stats.get('fed1')})")
    check("harness exits cleanly on SIGTERM", rc == 0 and stats.get("state") in ("running", "sleeping"),
          f"(rc={rc})")
    ratio = float(stats.get("realtime_ratio", 0))
    check("echo: real-time ratio about 1", 0.95 < ratio < 1.05, f"(ratio={ratio})")


def ticks_test():
    seconds = 10
    p, ports = start(os.path.join(EXAMPLES, "ticks.elf"), "--seconds", str(seconds))
    h = open_raw(ports["usart0"])
    out = b""
    while p.poll() is None:
        out += read_for(h, 0.2)
    out += read_for(h, 0.2)
    stats, rc = stop(p)
    lines = [l for l in out.decode(errors="replace").splitlines() if l.startswith("ticks=")]
    for l in lines:
        print("  ", l)
    print("harness exit:", stats)
    recs = [dict(kv.split("=") for kv in l.split()) for l in lines]
    sim_s = float(stats["sim_s"])
    last = recs[-1]
    # the last report is at tick `ticks`; the simulation ran on by less than 50 ticks after it
    rate = int(last["ticks"]) / (int(last["us"]) / 1e6)
    check("50 ticks per simulated second", abs(rate - 50) < 0.01, f"(rate={rate:.4f} Hz over {last['us']} µs)")
    exact = [r for r in recs[1:] if abs(int(r["dedge"]) - 16_000_000) <= 8 and int(r["dus"]) == 1_000_000]
    check("50 ticks = 16 000 000 cycles (±8) = 1 000 000 µs", len(exact) == len(recs) - 1,
          f"({len(exact)}/{len(recs) - 1} intervals exact)")
    # a stall follows every 4th line and shows in the next one
    check("missed ticks counted", int(last["missed"]) == 3 * ((len(recs) - 1) // 4), f"(missed={last['missed']})")
    check("micros tracks simulated time", abs(int(last["us"]) / 1e6 - sim_s) < 1.0, f"(sim_s={sim_s})")
    ratio = float(stats["realtime_ratio"])
    check("ticks: real-time ratio about 1", 0.95 < ratio < 1.05, f"(ratio={ratio})")


def run_collect(elf, seconds=1):
    p, ports = start(elf, "--seconds", str(seconds), "--no-throttle")
    h = open_raw(ports["usart0"])
    out = b""
    while p.poll() is None:
        out += read_for(h, 0.1)
    out += read_for(h, 0.1)
    p.communicate(timeout=10)
    return out.decode(errors="replace")


def float_test():
    """f32bench under both linkings: same results, avr-libc's routines much faster, f64 intact."""
    elf = os.path.join(EXAMPLES, "f32bench.elf")
    runs = {}
    # avr-libc-float is a default feature: the compiler_builtins linking is the one without it.
    # avr-libc last, so that the examples are left built the default way.
    for label, feat in (("compiler_builtins", ["--no-default-features"]), ("avr-libc", [])):
        subprocess.run(["cargo", "build", "--release", "--example", "f32bench", *feat], cwd=BOARD, check=True,
                       stderr=subprocess.DEVNULL)
        line = next(l for l in run_collect(elf).splitlines() if l.startswith("mul_add="))
        print(f"   {label}: {line}")
        runs[label] = dict(kv.split("=") for kv in line.split())
    cb, al = runs["compiler_builtins"], runs["avr-libc"]
    same = all(cb[k] == al[k] for k in ("acc", "q", "s", "z", "sub_out", "sub_in"))
    check("f32 results identical under both linkings", same)
    check("subnormal results are IEEE's", cb["sub_out"] == al["sub_out"] == "71362" and cb["sub_in"] == "34086074")
    check("f64 sqrt, comparisons, conversions right under both",
          all(r[k] == "1" for r in runs.values() for k in ("sqrt64_ok", "cmp_ok", "conv_ok")))
    speedup = int(cb["mul_add"]) / int(al["mul_add"])
    check("avr-libc f32 mul+add at least 3x faster", speedup > 3, f"({speedup:.1f}x)")


def usart1_tty_test():
    """--usart1 PATH: the bus side is an existing pty (as the virtual servo bus serves one)."""
    master, slave = os.openpty()
    tty.setraw(master)
    p, ports = start(os.path.join(EXAMPLES, "echo.elf"), "--usart1", os.ttyname(slave))
    h = open_raw(ports["usart0"])
    time.sleep(0.2)
    os.write(h, b"ping")
    got_bus = read_for(master, 2.0, 4)
    os.write(master, b"pong")
    got_h = read_for(h, 2.0, 8)
    stats, rc = stop(p)
    check("--usart1 existing tty: both directions", got_bus == b"ping" and got_h == b"pingpong",
          f"(bus={got_bus!r} host={got_h!r}, printed {ports['usart1']})")


def hangup_test():
    """A --usart1 tty whose other end goes away (the virtual bus stopped) must not unthrottle the run."""
    master, slave = os.openpty()
    p, ports = start(os.path.join(EXAMPLES, "echo.elf"), "--usart1", os.ttyname(slave), "--seconds", "1")
    os.close(slave)
    os.close(master)  # the slave the harness holds now reads EIO and polls as hung up
    out, _ = p.communicate(timeout=10)
    m = re.search(r"exit (.*)", out)
    stats = dict(kv.split("=") for kv in m.group(1).split()) if m else {}
    ratio = float(stats.get("realtime_ratio", 0))
    check("hung-up --usart1 tty: still real time", 0.95 < ratio < 1.05, f"(ratio={ratio})")


def panic_test():
    p, ports = start(os.path.join(EXAMPLES, "panic.elf"))
    h = open_raw(ports["usart0"])
    got = read_for(h, 2.0, len(b"boot\n\n!PANIC\n"))
    out, _ = p.communicate(timeout=10)
    check("panic: marker on usart0, harness exits 1 (halted)",
          got == b"boot\n\n!PANIC\n" and p.returncode == 1 and "state=halted" in out,
          f"(got {got!r}, rc={p.returncode})")


def bad_elf_test():
    r = subprocess.run([HARNESS, "/nonexistent/fw.elf"], capture_output=True, text=True)
    check("bad ELF path: exit 2 naming the file", r.returncode == 2 and "/nonexistent/fw.elf" in r.stderr,
          f"({r.stderr.strip()})")


if __name__ == "__main__":
    if "--skip-build" not in sys.argv:
        build()
    bad_elf_test()
    echo_test()
    usart1_tty_test()
    hangup_test()
    panic_test()
    ticks_test()
    if "--skip-float" not in sys.argv:
        float_test()
    passed = sum(results)
    print(f"{passed} passed, {len(results) - passed} failed")
    sys.exit(0 if passed == len(results) else 1)
