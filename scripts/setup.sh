#!/usr/bin/env bash
# Installs what the tests and the demonstration need, idempotently:
#  - a Python venv at .venv with fmpy, pytest and friends (from PyPI, tests/python/requirements.txt);
#  - with --fmi-sim (the test command): the independent importer fmi-sim (crates.io), which needs
#    Debian's libclang-dev; valgrind for the leak test; libtbb12 for ecospy.
set -euo pipefail
cd "$(dirname "$0")/.."

want_fmi_sim=0
[ "${1:-}" = "--fmi-sim" ] && want_fmi_sim=1

# Every package of tests/python/requirements.txt must be importable (find_spec does not load them,
# so ecospy's native library is not needed for this check).
have_all='import importlib.util, sys; sys.exit(any(importlib.util.find_spec(m) is None for m in ["fmpy", "pytest", "numpy", "sympy", "matplotlib", "PIL", "ecospy", "libcosimpy"]))'
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "$have_all" 2>/dev/null; then
  echo "setup: installing the Python venv .venv (tests/python/requirements.txt: fmpy, pytest, numpy, sympy, matplotlib, pillow, ecospy, libcosimpy)"
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt
fi

apt_install() {
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
  else
    sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null
  fi
}

if [ "$want_fmi_sim" = 1 ]; then
  export PATH="$HOME/.cargo/bin:$PATH"
  if ! ls /usr/lib/*/libtbb.so.12 >/dev/null 2>&1; then
    echo "setup: installing Debian's libtbb12 (ecospy's libecosc.so needs libtbb.so.12)"
    apt_install libtbb12
  fi
  if ! command -v valgrind >/dev/null 2>&1; then
    echo "setup: installing Debian's valgrind (the leak test runs under it)"
    apt_install valgrind
  fi
  if ! command -v fmi-sim >/dev/null 2>&1; then
    if ! ls /usr/lib/llvm-*/lib/libclang.so* >/dev/null 2>&1; then
      echo "setup: installing Debian's libclang-dev (fmi-sim's build needs it)"
      apt_install libclang-dev
    fi
    echo "setup: installing fmi-sim 0.7.0 from crates.io (about 6 minutes on 2 cores)"
    cargo install --quiet fmi-sim --version 0.7.0 --locked
  fi
fi
