"""Helpers for the qemu-mps2-*.py checks: start qemu-mps2.sh, open its ptys raw, read with a deadline."""

import os
import select
import subprocess
import sys
import termios
import time
import tty
from pathlib import Path

SCRIPT = Path(__file__).with_name("qemu-mps2.sh")


def start(elf, bus_tty=None):
    """Starts QEMU on `elf`; returns (process, {"host": path, "bus": path})."""
    args = [str(SCRIPT), str(elf)] + ([bus_tty] if bus_tty else [])
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
    ptys = {}
    deadline = time.monotonic() + 10
    while len(ptys) < 2:
        if time.monotonic() > deadline or proc.poll() is not None:
            proc.kill()
            sys.exit(f"qemu-mps2.sh printed {ptys}, expected host and bus")
        key, path = proc.stdout.readline().split()
        ptys[key] = path
    return proc, ptys


def open_raw(path):
    """Opens a tty read-write, non-blocking, in raw mode (no echo, no line editing)."""
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd, termios.TCSANOW)
    return fd


def read_for(fd, want, timeout):
    """Reads until `want` bytes have come or `timeout` s have passed; returns the bytes."""
    got = b""
    deadline = time.monotonic() + timeout
    while len(got) < want:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            break
        got += os.read(fd, 4096)
    return got


def drain(fd, quiet=0.2):
    """Reads and returns whatever arrives until the line is quiet for `quiet` s."""
    got = b""
    while select.select([fd], [], [], quiet)[0]:
        got += os.read(fd, 4096)
    return got


def stop(proc):
    proc.terminate()
    proc.wait(5)
