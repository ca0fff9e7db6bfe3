#!/usr/bin/env bash
# Builds the Python bindings (crates/cdpr-py) the way a user installs them, `pip install
# ./crates/cdpr-py` (maturin through pip's build isolation, an abi3 wheel), into a venv, and runs
# their pytest suite. The venv is $CDPR_PYTHON's (scripts/test.sh makes .venv and sets it); without
# it, .venv at the repository root is made here. Exits non-zero when the build or a test fails.
# The benchmark (crates/cdpr-py/bench/bench.py) is not run here.
# Usage: bash scripts/test-python.sh [install|test]   (both by default; the log tests run the cdpr-cli
# that `cargo test` builds, so scripts/test.sh calls this after it)
set -euo pipefail
what="${1:-all}"
cd "$(dirname "$0")/.."

py="${CDPR_PYTHON:-}"
if [ -z "$py" ]; then
    if [ ! -x .venv/bin/python ]; then
        python3 -m venv .venv
    fi
    py=.venv/bin/python
fi

pip=("$py" -m pip install --quiet --disable-pip-version-check)
if [ "$what" != test ]; then
    echo "== cdpr-py: building and installing the wheel (pip install ./crates/cdpr-py)"
    # mypy: its stubtest checks the type stubs against the built module (tests/test_package.py).
    # matplotlib (the example script, tests/test_example.py) and pandas (Log.frame, tests/test_log.py):
    # the tests import them directly, so a fresh venv must have them or the tests fail, not skip.
    "${pip[@]}" numpy pytest mypy matplotlib pandas
    # --force-reinstall: the version does not change between commits, the code does.
    "${pip[@]}" --force-reinstall --no-deps ./crates/cdpr-py
fi
if [ "$what" = install ]; then
    exit 0
fi

echo "== cdpr-py: pytest"
# From the repository root, so that `import cdpr` finds the installed package, not the sources.
"$py" -m pytest crates/cdpr-py/tests -q
