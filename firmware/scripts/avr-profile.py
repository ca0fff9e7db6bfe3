#!/usr/bin/env python3
"""Flat profile of a firmware ELF run in simavr: cycles per function, and which functions call the helpers.

    python3 firmware/scripts/avr-profile.py ELF [SECONDS] [INSIDE]
    python3 firmware/scripts/avr-profile.py ELF --from PROFILE [INSIDE]

Runs ELF in the harness (firmware/simavr/build/cdpr-simavr, unthrottled, SECONDS simulated, default
6) with --profile, charging the time of avr-libc's memory and float routines to the function that
called them too, then prints the functions by self cycles (with their share) and the helpers' time
by caller. Symbols come from
avr-nm (demangled); a function is the symbol with the highest address at or below a sample. With
INSIDE (part of a function's name), the time of that function, its own and its helpers', is split by
the functions inlined into it (avr-addr2line -i on the debug info), one level down.
"""
import bisect
import os
import subprocess
import sys
import tempfile

here = os.path.dirname(os.path.abspath(__file__))
harness = os.path.join(here, "..", "simavr", "build", "cdpr-simavr")


def symbols(elf):
    out = subprocess.run(["avr-nm", "-n", "-S", "-C", elf], check=True, capture_output=True, text=True).stdout
    syms = []
    for line in out.splitlines():
        parts = line.split(maxsplit=3)
        if len(parts) == 4 and parts[2] in "tTwW":
            syms.append((int(parts[0], 16), int(parts[1], 16), parts[3]))
    return syms


def is_leaf(name):
    """avr-libc's memory and float routines, and the integer helpers: charged to their callers."""
    if name in ("memcpy", "memset", "memmove", "fmaximum_numf", "fminimum_numf") or name.startswith("cdpr_avr_"):
        return True
    return name.startswith("__") and ("sf" in name or name.startswith("__fp_") or name.startswith("__mul")
                                      or name.startswith("__div") or name.startswith("__udiv"))


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    elf = sys.argv[1]
    seconds = sys.argv[2] if len(sys.argv) > 2 else "6"
    # --from: a profile written by a harness run elsewhere (CDPR_SIMAVR_ARGS="--profile FILE --leaf ..."
    # for the end-to-end tests; `leaves ELF` prints the --leaf arguments)
    syms = symbols(elf)
    starts = [s[0] for s in syms]
    only_memory = os.environ.get("PROFILE_LEAVES") == "memory"
    leaves = [f"{a:x}:{a + n:x}" for a, n, name in syms if (name in ("memcpy", "memset", "memmove") if only_memory else is_leaf(name))][:64]
    if seconds == "leaves":
        print(" ".join(f"--leaf {leaf}" for leaf in leaves))
        return
    if seconds == "--from":
        lines = open(sys.argv[3]).read().splitlines()
        sys.argv = sys.argv[:2] + ["-"] + sys.argv[4:]
    else:
        with tempfile.TemporaryDirectory() as tmp:
            prof = os.path.join(tmp, "profile")
            args = [harness, "--no-throttle", "--seconds", seconds, "--profile", prof]
            for leaf in leaves:
                args += ["--leaf", leaf]
            subprocess.run(args + [elf], check=True, stdout=subprocess.DEVNULL)
            lines = open(prof).read().splitlines()

    def owner(pc):
        i = bisect.bisect_right(starts, pc) - 1
        return syms[i][2] if i >= 0 else "?"

    own, callers, total = {}, {}, 0
    inside = sys.argv[3] if len(sys.argv) > 3 else None
    within = {}
    for line in lines:
        parts = line.split()
        if parts[0] == "caller":
            pc, n = int(parts[1], 16), int(parts[2])
            name = owner(pc)
            callers[name] = callers.get(name, 0) + n
        else:
            pc, n = int(parts[0], 16), int(parts[1])
            name = owner(pc)
            own[name] = own.get(name, 0) + n
            total += n
        if inside and inside in name:
            within[pc] = within.get(pc, 0) + n
    print(f"total {total} cycles (give SECONDS that end the run before it idles, or the idle loop leads)")
    busy = total
    for name, n in sorted(own.items(), key=lambda kv: -kv[1])[:40]:
        print(f"{n:>12} {100 * n / busy:5.1f} %  {name[:140]}")
    print("memory, float and integer helpers by the Rust function that called them:")
    for name, n in sorted(callers.items(), key=lambda kv: -kv[1])[:25]:
        print(f"{n:>12} {100 * n / busy:5.1f} %  {name[:140]}")
    if within:
        split = split_inlined(elf, within)
        print(f"{inside}, own time and helpers, by what is inlined into it:")
        for name, n in sorted(split.items(), key=lambda kv: -kv[1])[:30]:
            print(f"{n:>12} {100 * n / busy:5.1f} %  {name[:140]}")


def split_inlined(elf, cycles_by_pc):
    """Cycles by the function one level inside the outermost one at each address (or its own line)."""
    pcs = sorted(cycles_by_pc)
    # a return address points after the call: look up the call itself
    query = "\n".join(f"{max(pc - 2, 0):x}" for pc in pcs) + "\n"
    out = subprocess.run(["avr-addr2line", "-f", "-i", "-C", "-e", elf, "-a"], input=query,
                         capture_output=True, text=True, check=True).stdout.splitlines()
    chains, cur = [], None
    for line in out:
        if line.startswith("0x"):
            cur = []
            chains.append(cur)
        elif cur is not None:
            cur.append(line)
    split = {}
    for pc, chain in zip(pcs, chains):
        # pairs (function, file:line), innermost first
        frames = [(chain[i], chain[i + 1]) for i in range(0, len(chain) - 1, 2)]
        if len(frames) >= 2:
            key = frames[-2][0]
        else:
            key = "(own) " + (frames[0][1].rsplit("/", 1)[-1] if frames else "?")
        split[key] = split.get(key, 0) + cycles_by_pc[pc]
    return split


if __name__ == "__main__":
    main()
