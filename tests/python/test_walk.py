"""The fmpy master of the walking demo (examples/python/walk.py): PassiveExo5Walk.fmu walks ten steps under the
gait's PI + feed-forward controller, and the fmpy master agrees with the Rust master
(examples/examples/walk.rs, through exo_examples::passive_walk) to 1e-9, record and per-step table.

Run from the repository root:  .venv/bin/python -m pytest -q tests/python/test_walk.py

The FMU comes from conftest.py's session build (``fmu_file``), never from dist/. The walk's own bounds (periodic
post-impact states, clearance, the energy balance, strike times) are asserted on the Rust side
(tests/tests/walk.rs); here a few of them are checked again on the fmpy record, so that a master that agrees with
a wrong Rust master would still fail.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "examples" / "python"))

import walk  # noqa: E402

#: The agreement the issue asks of the two masters (absolute, and relative for values above 1).
AGREE = 1e-9


@pytest.fixture(scope="module")
def fmu(fmu_file) -> Path:
    return fmu_file("PassiveExo5Walk")


@pytest.fixture(scope="module")
def record(fmu):
    return walk.demo_walk(fmu, walk.load_table())


@pytest.fixture(scope="module")
def per_step(record):
    return walk.steps(record)


@pytest.fixture(scope="module")
def rust(fmu, tmp_path_factory):
    """The Rust master's two CSVs (run on the same freshly built FMU)."""
    out = tmp_path_factory.mktemp("walk_rust")
    cmd = ["cargo", "run", "--release", "-q", "-p", "exo-examples", "--example", "walk", "--",
           "--fmu", str(fmu), "--out", str(out)]
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, f"the Rust master failed ({' '.join(cmd)}):\n{r.stdout}\n{r.stderr}"
    paths = [out / n for n in walk.RUST_CSV_NAMES]
    for p in paths:
        assert p.is_file(), f"the Rust master did not write {p}:\n{r.stdout}\n{r.stderr}"
    return [walk.read_csv(p) for p in paths]


def _compare(rust: np.ndarray, py: np.ndarray, what: str):
    assert rust.dtype.names == py.dtype.names, f"{what}: columns differ"
    assert len(rust) == len(py), f"{what}: {len(rust)} rows from Rust, {len(py)} from fmpy"
    worst = []
    for n in rust.dtype.names:
        d = np.abs(rust[n] - py[n])
        bound = AGREE * np.maximum(1.0, np.abs(rust[n]))
        if np.any(~(d <= bound)):
            k = int(np.argmax(np.nan_to_num(d / bound, nan=np.inf)))
            worst.append((float(d[k]), n, k))
    worst.sort(reverse=True)
    assert not worst, f"{what}: Rust and fmpy differ beyond {AGREE} in {len(worst)} columns, first {worst[:4]}"


def test_rust_and_fmpy_records_agree(rust, record):
    _compare(rust[0], record, "record")
    assert rust[0].dtype.names[0] == "time"


def test_rust_and_fmpy_per_step_tables_agree(rust, per_step):
    _compare(rust[1], per_step, "per-step table")
    assert len(per_step) == walk.STRIKES


def test_csv_round_trip(record, per_step, tmp_path):
    for rec, name in ((record, walk.CSV_NAME), (per_step, walk.STEPS_CSV_NAME)):
        p = walk.write_csv(rec, tmp_path / name)
        assert p.read_text().splitlines()[0].startswith('"')
        back = walk.read_csv(p)
        for n in rec.dtype.names:
            np.testing.assert_array_equal(back[n], rec[n], err_msg=n)


def test_the_fmpy_walk_meets_the_issue_bounds(record, per_step):
    st = per_step
    assert int(record["n_strikes"][-1]) == 10
    for p in ("phi_post", "xi_post"):
        for i in range(1, 6):
            spread = np.ptp(st[f"{p}[{i}]"][4:])
            assert spread <= (1e-3 if p == "phi_post" else 1e-4), (p, i, spread)
    lengths = st["step_length"][4:]
    assert np.ptp(lengths) / np.mean(lengths) <= 0.01
    assert np.all(st["clearance"] >= 0.010), st["clearance"]
    assert record["swing_y"].min() >= -1e-6 and record["y_rear"].min() >= -1e-6
    assert np.max(np.abs(walk.energy_residual(record))) <= 1e-6 * walk.energy_scale(record)
    assert np.all(np.abs(st["duration"] - 0.45) <= 1e-3), st["duration"]


def test_the_gains_are_the_documented_ones():
    """README.md: Kp = (360, 225, 100, 30, 105) N.m.s/rad, Ki = 10 Kp (the Rust master's Gains::WALK; the
    records agreeing to 1e-9 checks that both use them)."""
    assert walk.KP == (360.0, 225.0, 100.0, 30.0, 105.0)
    assert walk.KI == tuple(10.0 * k for k in walk.KP)


def test_fmpy_validates_the_walking_fmu(fmu):
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(fmu))
    assert problems == [], problems


def test_plots_and_animation_are_written(record, per_step, tmp_path):
    paths = walk.plot(record, per_step, tmp_path)
    assert [p.name for p in paths] == [f"{walk.PREFIX}_{k}.png" for k in ("angles", "torques", "energy", "clearance")]
    gif = walk.animate(record, tmp_path / "walk.gif", frame_png=tmp_path / "frame.png")
    for p in paths + [gif, tmp_path / "frame.png"]:
        assert p.is_file() and p.stat().st_size > 10_000, p
    assert gif.stat().st_size < 3_000_000, f"GIF {gif.stat().st_size} bytes"
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames >= 100, im.n_frames
        assert im.size[0] >= 400
