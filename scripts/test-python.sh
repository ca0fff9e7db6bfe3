#!/usr/bin/env bash
# Builds the Python bindings (crates/cdpr-py) as the abi3 wheel a user installs without Rust (maturin,
# the workspace's `wheel` profile), installs it into a fresh venv whose PATH has no cargo or rustc, and
# runs the pytest suite there against that wheel. The build runs from $CDPR_PYTHON's venv
# (scripts/test.sh makes .venv and sets it; without it, .venv at the repository root is made here).
# Exits non-zero when the build, the install or a test fails.
# The benchmark (crates/cdpr-py/bench/bench.py) is not run here.
# Usage: bash scripts/test-python.sh [install|test]   (both by default; the log tests run the cdpr-cli
# that `cargo test` builds, so scripts/test.sh calls this after it)
set -euo pipefail
what="${1:-all}"
cd "$(dirname "$0")/.."
root=$(pwd)

py="${CDPR_PYTHON:-}"
if [ -z "$py" ]; then
    if [ ! -x .venv/bin/python ]; then
        python3 -m venv .venv
    fi
    py=.venv/bin/python
fi
# The wheel's own venv, and a PATH with the system's tools but neither cargo nor rustc: what a Python
# user without Rust has.
wheel_venv="$root/.venv-wheel"
wheels="$root/target/wheels-test"
no_rust_path="$wheel_venv/bin:$(printf '%s' "$PATH" | tr ':' '\n' | grep -v -e cargo -e rustup | paste -sd: -)"
tpy="$wheel_venv/bin/python"
pip_quiet=(--quiet --disable-pip-version-check)

if [ "$what" != test ]; then
    echo "== cdpr-py: building the abi3 wheel (maturin build)"
    "$py" -m pip install "${pip_quiet[@]}" "maturin>=1.5,<2"
    rm -rf "$wheels"
    "$py" -m maturin build --quiet -m crates/cdpr-py/Cargo.toml --out "$wheels"
    wheel=$(ls "$wheels"/cdpr-*-abi3-*.whl)
    echo "== cdpr-py: installing $(basename "$wheel") into a fresh venv without cargo on the PATH"
    rm -rf "$wheel_venv"
    python3 -m venv "$wheel_venv"
    env PATH="$no_rust_path" bash -c '! command -v cargo && ! command -v rustc' >/dev/null \
        || { echo "cargo or rustc is still on the PATH of the wheel's venv" >&2; exit 1; }
    # mypy: its stubtest checks the type stubs against the built module (tests/test_package.py).
    # matplotlib (the example script, tests/test_example.py) and pandas (Log.frame, tests/test_log.py):
    # the tests import them directly, so a fresh venv must have them or the tests fail, not skip.
    env PATH="$no_rust_path" "$tpy" -m pip install "${pip_quiet[@]}" "$wheel" pytest mypy matplotlib pandas
fi
if [ "$what" = install ]; then
    exit 0
fi

echo "== cdpr-py: pytest against the installed wheel"
# From the repository root, so that `import cdpr` finds the installed package, not the sources.
env PATH="$no_rust_path" "$tpy" -m pytest crates/cdpr-py/tests -q
