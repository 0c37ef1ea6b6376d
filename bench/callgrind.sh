#!/usr/bin/env bash
# Instruction counts of the hot path under valgrind's callgrind: repeatable to a few instructions on a
# noisy shared machine, where wall time is not. Each figure is the difference of two runs with N and 2N
# units of work, divided by N, so start-up, table reading and instantiation cancel out.
#
#   bench/callgrind.sh            # builds (release), measures, writes bench/results/callgrind.md
#
# Units:
#   rhs            one full right-hand-side evaluation (fmu-core, benches/perf_probe.rs)
#   rhs_new_inputs one evaluation at the cached state with new inputs (the first stage of a step)
#   rhs_new_velocities one evaluation at the cached coordinates with new velocities (the third
#                  stage of the Runge–Kutta–Nyström pair, the first of the Kutta–Nyström pair)
#   phase          the 0.36 s PI phase in fmu-core directly (360 calls of Simulation::do_step)
#   FMU step       one communication step through the FMU's C API from the Rust master
#                  (bench_master: fmi2GetReal of 10 values, fmi2SetReal of 5, fmi2DoStep), per step,
#                  instantiation and initialization amortized over the 360 steps of a run
#   knee FMU step  one communication step of KneeExo4Bar under seed 001's PI loops (bench_master
#                  knee: fmi2GetReal of w_crank and w_torso, fmi2SetReal of the two torques,
#                  fmi2DoStep), instantiation and initialization amortized over the 1500 steps
# PROBE, MASTER, FMU and KNEE_FMU in the environment override the binaries (to measure another
# build).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v valgrind >/dev/null || { echo "callgrind.sh: needs valgrind (apt-get install valgrind)" >&2; exit 1; }
TARGET=${CARGO_TARGET_DIR:-target}
if [ -z "${PROBE:-}" ]; then
  cargo build --release -q -p fmu-core --example perf_probe
  cargo build --release -q -p fmu-export -p exo-examples --example bench_master
  cargo run --release -q -p fmu-export -- build --out bench/build/dist >/dev/null
fi
PROBE=${PROBE:-$TARGET/release/examples/perf_probe}
MASTER=${MASTER:-$TARGET/release/examples/bench_master}
FMU=${FMU:-bench/build/dist/PassiveExo5.fmu}
KNEE_FMU=${KNEE_FMU:-bench/build/dist/KneeExo4Bar.fmu}

ir() { valgrind --tool=callgrind --callgrind-out-file=/dev/null "$@" 2>&1 | awk '/Collected/ {print $4}'; }
per() { # per N CMD... with the count as the placeholder {}
  local n=$1; shift
  local a b
  a=$(ir "${@//\{\}/$n}") || return 1
  b=$(ir "${@//\{\}/$((2 * n))}") || return 1
  [ -n "$a" ] && [ -n "$b" ] && echo $(((b - a) / n))
}

rows=()
add() { rows+=("| $1 | $2 | $3 |"); echo "$1: $2 $3" >&2; }
if v=$(per 1000 "$PROBE" rhs {}); then add "one full right-hand-side evaluation" "$v" "Ir"; fi
if v=$(per 1000 "$PROBE" rhs_new_inputs {}); then add "one evaluation at the cached state, new inputs" "$v" "Ir"; fi
if v=$(per 1000 "$PROBE" rhs_new_velocities {}); then add "one evaluation at the cached coordinates, new velocities" "$v" "Ir"; fi
if v=$(per 1 "$PROBE" phase {} 0 1e-6); then add "0.36 s phase in fmu-core, defaults (auto, rtol 1e-6, atol rtol × nominal)" "$v" "Ir ($((v / 360)) per 1 ms step)"; fi
if v=$(per 1 "$PROBE" phase {} 0 1e-6 1e-5); then add "0.36 s phase in fmu-core, rtol 1e-6, solver_atol 1e-5" "$v" "Ir ($((v / 360)) per 1 ms step)"; fi
if [ -x "$MASTER" ] && [ -f "$FMU" ]; then
  if v=$(per 2 "$MASTER" phase --fmu "$FMU" --reps {}); then add "FMU step via the C API, defaults" "$((v / 360))" "Ir per communication step"; fi
  if v=$(per 2 "$MASTER" phase --fmu "$FMU" --reps {} --atol 1e-5); then add "FMU step via the C API, rtol 1e-6, solver_atol 1e-5" "$((v / 360))" "Ir per communication step"; fi
fi
if [ -x "$MASTER" ] && [ -f "$KNEE_FMU" ]; then
  if v=$(per 2 "$MASTER" knee --fmu "$KNEE_FMU" --reps {}); then add "KneeExo4Bar seed loops, FMU step via the C API, defaults (auto, rtol 1e-6)" "$((v / 1500))" "Ir per communication step"; fi
  if v=$(per 2 "$MASTER" knee --fmu "$KNEE_FMU" --reps {} --solver 2); then add "KneeExo4Bar seed loops, FMU step via the C API, Bogacki-Shampine 3(2), rtol 1e-6" "$((v / 1500))" "Ir per communication step"; fi
fi

if [ -z "${NO_WRITE:-}" ]; then
  mkdir -p bench/results
  {
    echo "# Instruction counts (callgrind)"
    echo
    echo "Written by \`bench/callgrind.sh\` on $(date -u +%Y-%m-%dT%H:%MZ), $(valgrind --version), $(rustc --version)."
    echo "Each figure: the difference of two runs with N and 2N units, divided by N."
    echo
    echo "| unit | instructions | |"
    echo "|---|---|---|"
    printf '%s\n' "${rows[@]}"
  } > bench/results/callgrind.md
  echo "wrote bench/results/callgrind.md" >&2
else
  printf '%s\n' "${rows[@]}"
fi
