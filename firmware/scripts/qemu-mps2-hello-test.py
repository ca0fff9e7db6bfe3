#!/usr/bin/env python3
"""Runs the application build of the mps2-an386 board in QEMU and checks that it answers a cdpr-link
`Hello` with a `HelloReply` naming the board (frame: COBS(postcard(message) ++ CRC-16/IBM-3740 LE) ++ 00).
Prints `N passed, N failed`.
    qemu-mps2-hello-test.py ELF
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

PROTOCOL_VERSION = 1


def crc16(data):
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else crc << 1
            crc &= 0xFFFF
    return crc


def cobs_encode(data):
    out, block = bytearray(), bytearray()
    for b in data:
        if b == 0:
            out += bytes([len(block) + 1]) + block
            block = bytearray()
        else:
            block.append(b)
            if len(block) == 254:
                out += b"\xff" + block
                block = bytearray()
    return bytes(out + bytes([len(block) + 1]) + block)


def cobs_decode(data):
    out, i = bytearray(), 0
    while i < len(data):
        code = data[i]
        out += data[i + 1:i + code]
        i += code
        if code < 0xFF and i < len(data):
            out.append(0)
    return bytes(out)


def varint(n):
    out = bytearray()
    while True:
        out.append((n & 0x7F) | (0x80 if n > 0x7F else 0))
        n >>= 7
        if not n:
            return bytes(out)


def frame(payload):
    c = crc16(payload)
    return cobs_encode(payload + bytes([c & 0xFF, c >> 8])) + b"\x00"


def main():
    proc, ptys = q.start(sys.argv[1])
    ok = False
    try:
        host = q.open_raw(ptys["host"])
        time.sleep(1.5)
        q.drain(host)
        os.write(host, frame(varint(0) + varint(PROTOCOL_VERSION)))  # ToFirmware::Hello { version }
        got = q.read_for(host, 1, 2)
        while got and not got.endswith(b"\x00"):
            more = q.read_for(host, 1, 0.5)
            if not more:
                break
            got += more
        body = cobs_decode(got[:-1])
        payload, crc = body[:-2], body[-2:]
        crc_ok = crc16(payload) == int.from_bytes(crc, "little")
        print(f"reply frame {got.hex()} payload {payload!r} crc {'ok' if crc_ok else 'BAD'}")
        # ToHost::HelloReply = variant 0, version varint, board name, cpu_hz, plan_capacity.
        ok = crc_ok and payload[:1] == b"\x00" and b"mps2-an386" in payload
    finally:
        q.stop(proc)
    print(f"{'ok  ' if ok else 'FAIL'} HelloReply naming mps2-an386")
    print(f"{int(ok)} passed, {int(not ok)} failed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
