#!/usr/bin/env bash
# Runs every test: the Rust workspace (unit, ABI, co-simulation, robustness) and the Python suite
# (sympy referee of the equations of motion, fmpy validation and simulation, fmi-sim, the fmpy
# master). Installs what it needs first (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --fmi-sim
export PATH="$HOME/.cargo/bin:$PATH"
unset RUST_BACKTRACE
cargo test --workspace --release
.venv/bin/python -m pytest -q tests/python
