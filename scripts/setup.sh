#!/usr/bin/env bash
# Installs what a command needs, idempotently (a second run checks and installs nothing):
#  - the demonstration (scripts/demo.sh, no argument): a Python venv at .venv with what
#    examples/python/*.py import (fmpy, numpy, matplotlib, pillow) and the packager's glibc-2.17
#    linker (cargo-zigbuild, ziglang), from PyPI (scripts/requirements-demo.txt);
#  - the tests (scripts/test.sh: --fmi-sim): that plus pytest, sympy and the independent importers
#    ecospy and libcosimpy (tests/python/requirements.txt), the importer fmi-sim (crates.io), which
#    needs Debian's libclang-dev, valgrind for the leak test and libtbb12 for ecospy.
set -euo pipefail
cd "$(dirname "$0")/.."

want_fmi_sim=0
[ "${1:-}" = "--fmi-sim" ] && want_fmi_sim=1

# Import names of the requirements (find_spec does not load them, so ecospy's native library is not
# needed for this check); cargo-zigbuild is a program, checked apart.
if [ "$want_fmi_sim" = 1 ]; then
  requirements=tests/python/requirements.txt
  modules="fmpy numpy matplotlib PIL ziglang pytest sympy ecospy libcosimpy dask distributed"
  what="fmpy, numpy, matplotlib, pillow, cargo-zigbuild, ziglang, pytest, sympy, ecospy, libcosimpy, dask[distributed]"
else
  requirements=scripts/requirements-demo.txt
  modules="fmpy numpy matplotlib PIL ziglang"
  what="fmpy, numpy, matplotlib, pillow, cargo-zigbuild, ziglang"
fi
have_all='import importlib.util, sys; sys.exit(any(importlib.util.find_spec(m) is None for m in sys.argv[1:]))'
# shellcheck disable=SC2086 # $modules is a list of words
if [ ! -x .venv/bin/python ] || [ ! -x .venv/bin/cargo-zigbuild ] \
  || ! .venv/bin/python -c "$have_all" $modules 2>/dev/null; then
  echo "setup: installing into the Python venv .venv ($requirements: $what)"
  [ -x .venv/bin/python ] || python3 -m venv .venv
  .venv/bin/pip install --quiet --disable-pip-version-check -r "$requirements"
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
