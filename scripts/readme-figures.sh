#!/usr/bin/env bash
# Makes the README's figures with the project's own command: the seed circle under hybrid control on
# the simulated robot (`cdpr-cli simulate circle --out DIR`, seed 0, so the same figures every time),
# its true cable tensions with f_min and f_max, and its tracking error. Writes docs/img/*.svg.
set -euo pipefail
cd "$(dirname "$0")/.."
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
cargo run --release -q -p cdpr-cli -- simulate circle --out "$out"
mkdir -p docs/img
cp "$out/hybrid-tensions.svg" docs/img/circle-tensions.svg
cp "$out/hybrid-error.svg" docs/img/circle-error.svg
echo "wrote docs/img/circle-tensions.svg and docs/img/circle-error.svg"
