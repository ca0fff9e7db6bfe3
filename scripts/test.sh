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

stage "cargo clippy (every crate and target, warnings denied)"
cargo clippy --workspace --all-targets -- -D warnings

stage "firmware: the Arduino Mega (avr-none), MPS2-AN386 and STM32F411 (thumbv7em) builds on the pinned nightly, and the simavr harness"
# (Each board builds from its own directory so that its .cargo/config.toml and firmware/rust-toolchain.toml apply.)
(cd firmware/boards/arduino-mega && env -u RUSTUP_TOOLCHAIN cargo build --release)
(cd firmware/boards/mps2-an386 && env -u RUSTUP_TOOLCHAIN cargo build --release)
(cd firmware/boards/stm32f411 && env -u RUSTUP_TOOLCHAIN cargo build --release)
avr-size firmware/target/avr-none/release/cdpr-fw-mega.elf
sh firmware/scripts/simavr-build.sh
stage "firmware/app and firmware/cortex-m on the host: the state machine against a fake board, the tick's catch-up"
(cd firmware/app && env -u RUSTUP_TOOLCHAIN cargo test --quiet)
(cd firmware/cortex-m && env -u RUSTUP_TOOLCHAIN cargo test --quiet)
stage "firmware clippy (every board, every target: the bring-up examples and benchmarks too; warnings denied)"
(cd firmware/boards/arduino-mega && env -u RUSTUP_TOOLCHAIN cargo clippy --release --all-targets -- -D warnings)
(cd firmware/boards/mps2-an386 && env -u RUSTUP_TOOLCHAIN cargo clippy --release --all-targets -- -D warnings)
(cd firmware/boards/stm32f411 && env -u RUSTUP_TOOLCHAIN cargo clippy --release --all-targets -- -D warnings)

stage "cargo test (workspace; tests/firmware.rs runs both builds in their emulators)"
cargo test --workspace --exclude cdpr-py

stage "embedded check of cdpr-core, the cdpr-servo codec and cdpr-link (thumbv7em-none-eabihf, no std, no allocator, warnings denied)"
# (Checked, not built: the firmware's builds above already run codegen for the f32 core, the codec
# and the link on thumbv7em; this adds the f64 core without std, and every crate's warnings: the
# link's dependency cdpr-core-f32, a path dependency, is linted too.)
RUSTFLAGS="-D warnings" cargo check -p cdpr-core -p cdpr-servo -p cdpr-link --no-default-features --target thumbv7em-none-eabihf

stage "Python bindings: the abi3 wheel (maturin build, a release build), installed into a venv without Rust, and pytest against it"
bash scripts/test-python.sh
stage ""
echo "== stage times"
printf '%s\n' "${times[@]}"
