"""Shared fixtures for the Python tests of the exoskeleton FMUs.

The FMUs are built once per pytest session, with the project's own packager, into a temporary
directory (never into dist/):

    cargo run --release -q -p fmu-export -- build --out <tmpdir>

One library serves every model, so one build writes every <Model>.fmu. Fixtures:

* ``repo_root``  the workspace root (found relative to this file);
* ``fmu_dir``    the directory holding every built .fmu;
* ``fmu_file``   a function ``fmu_file("KneeExo4Bar") -> Path`` that fails clearly if that model
                 was not built;
* ``fmu_path``   the PassiveExo5 FMU (``fmu_file("PassiveExo5")``);
* ``fmu3_file``  like ``fmu_file`` for the FMI 3.0 FMUs (``--fmi-version 3``, a second build into its own
                 directory).

To add a model, add a fixture like ``fmu_path`` (e.g. ``knee_fmu_path``) that calls ``fmu_file``.
The fixture names used by test_sympy_dynamics.py (``reference``, ``rust_binary``,
``rust_results``) are left to that module.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parent.parent

#: The packager command; the output directory is appended.
BUILD_COMMAND = ["cargo", "run", "--release", "-q", "-p", "fmu-export", "--", "build", "--out"]

#: A cold release build of the workspace takes a few minutes on a small machine.
BUILD_TIMEOUT_S = 1800


def build_fmus(out_dir: Path, extra: list[str] | None = None) -> subprocess.CompletedProcess:
    """Runs the packager into ``out_dir`` (with ``extra`` arguments such as ``--fmi-version 3``); fails
    the requesting test with the build output."""
    cmd = BUILD_COMMAND + [str(out_dir)] + (extra or [])
    try:
        res = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True,
                             timeout=BUILD_TIMEOUT_S, env=os.environ.copy())
    except FileNotFoundError:
        pytest.fail("`cargo` is not on PATH: the FMUs cannot be built (install Rust via rustup)")
    except subprocess.TimeoutExpired as e:
        pytest.fail(f"`{' '.join(cmd)}` did not finish within {BUILD_TIMEOUT_S} s:\n{e.stderr or ''}")
    if res.returncode != 0:
        pytest.fail(f"`{' '.join(cmd)}` failed (exit code {res.returncode}) in {REPO_ROOT}:\n"
                    f"--- stdout ---\n{res.stdout[-4000:]}\n--- stderr ---\n{res.stderr[-8000:]}")
    return res


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The workspace root (the directory with the top-level Cargo.toml)."""
    assert (REPO_ROOT / "Cargo.toml").is_file(), f"no Cargo.toml in {REPO_ROOT}"
    return REPO_ROOT


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory, repo_root) -> Path:
    """A temporary directory with every FMU of the library, built once per session."""
    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    built = sorted(p.name for p in out.glob("*.fmu"))
    if not built:
        pytest.fail(f"the packager wrote no .fmu file into {out}")
    return out


@pytest.fixture(scope="session")
def fmu_file(fmu_dir):
    """``fmu_file(model_name) -> Path`` of ``<fmu_dir>/<model_name>.fmu``."""

    def get(model: str) -> Path:
        p = fmu_dir / f"{model}.fmu"
        if not p.is_file():
            built = sorted(q.name for q in fmu_dir.glob("*.fmu"))
            pytest.fail(f"the packager did not write {p.name} (it wrote: {', '.join(built)})")
        return p

    return get


@pytest.fixture(scope="session")
def fmu3_file(tmp_path_factory, repo_root):
    """``fmu3_file(model_name) -> Path`` of the FMI 3.0 FMU (``--fmi-version 3``), built once per session."""
    out = tmp_path_factory.mktemp("fmus3")
    build_fmus(out, ["--fmi-version", "3"])

    def get(model: str) -> Path:
        p = out / f"{model}.fmu"
        if not p.is_file():
            built = sorted(q.name for q in out.glob("*.fmu"))
            pytest.fail(f"the packager did not write {p.name} with --fmi-version 3 (it wrote: {', '.join(built)})")
        return p

    return get


@pytest.fixture(scope="session")
def fmu_path(fmu_file) -> Path:
    """Path of the built PassiveExo5.fmu."""
    return fmu_file("PassiveExo5")
