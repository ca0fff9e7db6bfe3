#!/usr/bin/env bash
# Runs every test of the project: formatting and lints, the Rust workspace, the embedded build of the core,
# and the Python side.
# Usage: bash scripts/test.sh        (from anywhere; needs rustup, cargo and python3 >= 3.9)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)

# A venv of our own keeps the Python tools (Feetech's SDK for the interoperability test, maturin, pytest)
# away from the system's; it is made once and reused.
venv="$root/.venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r scripts/requirements-test.txt
export CDPR_PYTHON="$venv/bin/python"

# Each stage's wall time, printed as a table at the end (BENCHMARKS.md records what they cost in CI).
times=()
stage_name=""
stage_start=$SECONDS
stage() {
    if [ -n "$stage_name" ]; then times+=("$(printf '%5d s  %s' $((SECONDS - stage_start)) "$stage_name")"); fi
    stage_name="$1"
    stage_start=$SECONDS
    if [ -n "$1" ]; then echo "== $1"; fi
}

stage "cargo fmt --check (and the firmware's sources, outside the workspace)"
cargo fmt --all --check
git ls-files -z 'firmware/*.rs' | xargs -0 rustfmt --check --edition 2024 --config-path rustfmt.toml

# Two groups run beside the workspace's own builds, each in a target directory of its own, to fill the
# cores where the other leaves them idle (links, emulators, test runs): the firmware beside clippy, the
# Python wheel's release build beside `cargo test`. Each writes to its log, shown when it is waited for.
logs="$root/target/test-logs"
mkdir -p "$logs"
waitfor() { # PID LOG NAME: the group's output, and its exit status
    local status=0
    wait "$1" || status=$?
    cat "$2"
    if [ "$status" -ne 0 ]; then echo "== $3 FAILED (exit $status)"; exit "$status"; fi
}

(
    t0=$SECONDS
    echo "== firmware: the Arduino Mega (avr-none), MPS2-AN386 and STM32F411 (thumbv7em) builds on the pinned nightly, and the simavr harness"
    # (Each board builds from its own directory so that its .cargo/config.toml and firmware/rust-toolchain.toml apply.)
    (cd firmware/boards/arduino-mega && env -u RUSTUP_TOOLCHAIN cargo build --release)
    (cd firmware/boards/mps2-an386 && env -u RUSTUP_TOOLCHAIN cargo build --release)
    (cd firmware/boards/stm32f411 && env -u RUSTUP_TOOLCHAIN cargo build --release)
    avr-size firmware/target/avr-none/release/cdpr-fw-mega.elf
    sh firmware/scripts/simavr-build.sh
    echo "== firmware/app and firmware/cortex-m on the host: the state machine against a fake board, the tick's catch-up"
    (cd firmware/app && env -u RUSTUP_TOOLCHAIN cargo test --quiet)
    (cd firmware/cortex-m && env -u RUSTUP_TOOLCHAIN cargo test --quiet)
    echo "== firmware clippy (every board, every target: the bring-up examples and benchmarks too; warnings denied)"
    (cd firmware/boards/arduino-mega && env -u RUSTUP_TOOLCHAIN cargo clippy --release --all-targets -- -D warnings)
    (cd firmware/boards/mps2-an386 && env -u RUSTUP_TOOLCHAIN cargo clippy --release --all-targets -- -D warnings)
    (cd firmware/boards/stm32f411 && env -u RUSTUP_TOOLCHAIN cargo clippy --release --all-targets -- -D warnings)
    echo "== firmware group: $((SECONDS - t0)) s"
) > "$logs/firmware.log" 2>&1 &
firmware_pid=$!

stage "cargo clippy (every crate and target, warnings denied; the firmware builds beside it)"
cargo clippy --workspace --all-targets -- -D warnings

stage "firmware (waiting for its group)"
waitfor "$firmware_pid" "$logs/firmware.log" firmware

(
    t0=$SECONDS
    # Release, as a user's `pip install` builds it, in its own target directory: `cargo test` holds
    # the workspace's meanwhile.
    CARGO_TARGET_DIR="$root/target/wheel" bash scripts/test-python.sh install
    echo "== wheel group: $((SECONDS - t0)) s"
) > "$logs/wheel.log" 2>&1 &
wheel_pid=$!

stage "cargo test (workspace; tests/firmware.rs runs both builds in their emulators; the wheel builds beside it)"
cargo test --workspace --exclude cdpr-py

stage "embedded checks of cdpr-core, the cdpr-servo codec and cdpr-link (thumbv7em-none-eabihf, no std, no allocator, warnings denied)"
# (Checked, not built: the firmware's builds above already run codegen for the f32 core, the codec
# and the link on thumbv7em; this adds the f64 core without std and every crate's warnings.)
RUSTFLAGS="-D warnings" cargo check -p cdpr-core -p cdpr-servo -p cdpr-link --no-default-features --target thumbv7em-none-eabihf
RUSTFLAGS="-D warnings" cargo check -p cdpr-core-f32 --target thumbv7em-none-eabihf

stage "Python bindings: the wheel (waiting for its group), then pytest (it runs the cdpr-cli that cargo test built)"
waitfor "$wheel_pid" "$logs/wheel.log" wheel
bash scripts/test-python.sh test
stage ""
echo "== stage times (the firmware's and the wheel's groups ran beside clippy and cargo test: their own times are in their logs above)"
printf '%s\n' "${times[@]}"
