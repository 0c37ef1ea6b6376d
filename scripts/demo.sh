#!/usr/bin/env bash
# The main job: builds the FMUs into dist/ and runs the demonstration co-simulations: PassiveExo5
# under the reference PI + feed-forward controller and PassiveExo5Walk walking ten steps, from
# Rust and from Python, with CSV results, plots and animations in out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo run --release -q -p fmu-export -- build --out dist
.venv/bin/fmpy validate dist/PassiveExo5.fmu
.venv/bin/fmpy validate dist/KneeExo4Bar.fmu
echo "== PassiveExo5: reference PI + feed-forward control =="
cargo run --release -q -p exo-examples --example pi_control -- --fmu dist/PassiveExo5.fmu --out out/passive_exo5_pi_rust.csv
.venv/bin/python examples/python/pi_control.py --fmu dist/PassiveExo5.fmu --out out
echo "== KneeExo4Bar: seed 001's crank-velocity and torso PI loops, with and without the spring =="
cargo run --release -q -p exo-examples --example knee_pi_control -- --fmu dist/KneeExo4Bar.fmu --out out
.venv/bin/python examples/python/knee_pi_control.py --fmu dist/KneeExo4Bar.fmu --out out
echo "== PassiveExo5Walk: ten steps =="
.venv/bin/fmpy validate dist/PassiveExo5Walk.fmu
cargo run --release -q -p exo-examples --example walk -- --fmu dist/PassiveExo5Walk.fmu --out out
.venv/bin/python examples/python/walk.py --fmu dist/PassiveExo5Walk.fmu --out out --docs docs/img
echo "== Does the exoskeleton help? The human's effort with and without the springs (docs/ASSIST.md) =="
cargo run --release -q -p exo-examples --example assist -- --dist dist
echo
echo "FMUs:        $(ls dist/*.fmu | tr '\n' ' ')"
echo "Results:     $(ls out/*.csv | tr '\n' ' ')"
echo "Plots:       $(ls out/*.png 2>/dev/null | tr '\n' ' ')"
echo "Animation:   $(ls out/*.gif out/*.html 2>/dev/null | tr '\n' ' ')"
