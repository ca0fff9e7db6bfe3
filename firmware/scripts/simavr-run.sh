#!/usr/bin/env bash
# Runs 5 % of the seed circle through the Mega firmware in simavr, as tests/firmware.rs does, at a
# rate of your choice, and prints the run's firmware summary (rate, compute, bus and telemetry time,
# overruns, outcome). For measuring loop rates; the test keeps 20 Hz.
#   simavr-run.sh RATE [N] [-- RUN_ARGS...]
# N runs (default 1), each with a fresh mock bus and emulator. RUN_ARGS go to `cdpr-cli run circle`
# (e.g. `--control position`); MOCK_ARGS in the environment go to `cdpr-cli mock-bus` (e.g. --no-wire).
# Needs the Mega ELF (`cargo build --release` in firmware/boards/arduino-mega), the harness
# (firmware/scripts/simavr-build.sh) and cdpr-cli (CDPR_CLI, default target/debug/cdpr-cli).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

if [[ $# -lt 1 ]]; then
    echo "usage: $0 RATE [N] [-- RUN_ARGS...]" >&2
    exit 2
fi
rate=$1
shift
runs=1
if [[ $# -gt 0 && $1 != -- ]]; then
    runs=$1
    shift
fi
[[ ${1:-} == -- ]] && shift
cli=${CDPR_CLI:-$root/target/debug/cdpr-cli}
harness=$root/firmware/simavr/build/cdpr-simavr
elf=$root/firmware/target/avr-none/release/cdpr-fw-mega.elf
for f in "$cli" "$harness" "$elf"; do
    [[ -x $f || -f $f ]] || { echo "$0: missing $f (see the header of this script)" >&2; exit 2; }
done

work=$(mktemp -d)
pids=()
cleanup() {
    for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
    rm -rf "$work"
}
trap cleanup EXIT

# Fit the load sensing on the simulated robot first, as a user would (and as the test does).
"$cli" calibrate load --mock --weight 0.1 --out "$work/robot.toml" >/dev/null

# The first line of the form "KEY /dev/pts/N" in FILE, waiting up to 5 s for it.
pty_of() {
    for _ in $(seq 50); do
        local p
        p=$(grep -o "$2 /dev/pts/[0-9]*" "$1" 2>/dev/null | head -1 | awk '{print $2}') || true
        [[ -n $p ]] && { echo "$p"; return; }
        sleep 0.1
    done
    echo "$0: no '$2' pty in $1" >&2
    exit 1
}

for i in $(seq "$runs"); do
    # shellcheck disable=SC2086
    "$cli" mock-bus --start=0.225,-0.11 ${MOCK_ARGS:-} >"$work/mock.out" 2>&1 &
    mock=$!
    pids=("$mock")
    bus=$(pty_of "$work/mock.out" "on")
    "$harness" --usart1 "$bus" "$elf" >"$work/sim.out" 2>"$work/sim.err" &
    sim=$!
    pids+=("$sim")
    host=$(pty_of "$work/sim.out" usart0)
    # mock-bus starts its platform at rest but not in equilibrium: let it settle (docs/firmware.md).
    sleep 1.5
    code=0
    "$cli" run circle --robot "$work/robot.toml" --port "$host" --firmware --laps 0.05 --rate "$rate" \
        --control hybrid --json -q "$@" >"$work/run.json" 2>"$work/run.err" || code=$?
    kill -TERM "$sim" "$mock" 2>/dev/null || true
    wait "$sim" "$mock" 2>/dev/null || true
    echo "run $i of $runs at $rate Hz: exit $code"
    python3 - "$work/run.json" <<'EOF' || cat "$work/run.err"
import json, sys
f = json.load(open(sys.argv[1]))["firmware"]
p = lambda k: "p50 %.0f, max %.0f" % (f[k]["p50"], f[k]["max"])
print("  %s%s" % (f["outcome"], " (%s)" % f["message"] if f.get("message") else ""))
print("  rate %.2f Hz of %.0f, %d overruns; period us %s" % (f["achieved_rate_hz"], f["rate_hz"], f["overruns"], p("period_us")))
print("  compute us %s; bus us %s; telemetry us %s" % (p("compute_us"), p("bus_us"), p("host_us")))
print("  tracking max %.2f mm; stack never touched %s B" % (f["max_tracking_error_m"] * 1e3, f["min_stack_free"]))
EOF
done
