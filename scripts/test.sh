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

echo "== cargo fmt --check"
cargo fmt --all --check

echo "== cargo clippy (every crate and target, warnings denied)"
cargo clippy --workspace --all-targets -- -D warnings

echo "== cargo test (workspace)"
cargo test --workspace --exclude cdpr-py

echo "== embedded builds of cdpr-core and the cdpr-servo codec (thumbv7em-none-eabihf, no std, no allocator, warnings denied)"
RUSTFLAGS="-D warnings" cargo build -p cdpr-core -p cdpr-servo --no-default-features --target thumbv7em-none-eabihf

echo "== Python bindings: pip install ./crates/cdpr-py and pytest"
bash scripts/test-python.sh
