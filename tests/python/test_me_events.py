"""Model Exchange events through fmpy, on the test-only BouncingBall FMU: CVode locates the impacts
through the event indicator, fmi2NewDiscreteStates applies them (v <- -e v, the discrete states
impacts and t_impact), and the impact times agree with the closed form.

A ball dropped from h0 = 1 m (defaults g = 9.81 m/s2, e = 0.8): the first impact at sqrt(2 h0 / g),
each rebound flight 2 e^k v1 / g long.
"""

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

REPO = Path(__file__).resolve().parents[2]
G, E, H0 = 9.81, 0.8, 1.0


def exact_impacts(n):
    t = math.sqrt(2 * H0 / G)
    v = G * t
    out = [t]
    for _ in range(1, n):
        v *= E
        t += 2 * v / G
        out.append(t)
    return np.array(out)


def _build(out, extra=()):
    cmd = ["cargo", "run", "--release", "-q", "-p", "fmu-export", "--", "build",
           "--model", "BouncingBall", "--out", str(out), *extra]
    env = dict(os.environ)
    env["PATH"] = str(Path.home() / ".cargo" / "bin") + os.pathsep + env.get("PATH", "")
    subprocess.run(cmd, cwd=REPO, check=True, env=env)
    path = out / "BouncingBall.fmu"
    assert path.is_file(), list(out.iterdir())
    return str(path)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    """Naming the test-only model makes the packager build the library with test-models."""
    return _build(tmp_path_factory.mktemp("bouncing_ball"))


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("bouncing_ball3"), ["--fmi-version", "3"])


def test_the_fmu_validates_in_fmpy(fmu):
    assert validate_fmu(fmu) == []


def test_the_discrete_states_are_discrete_outputs_not_continuous_states(fmu):
    md = read_model_description(fmu)
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states == ["h", "v", "W_in", "W_diss"]
    assert md.numberOfContinuousStates == 4
    assert md.numberOfEventIndicators == 1
    by_name = {v.name: v for v in md.modelVariables}
    impacts = by_name["impacts"]
    assert (impacts.type, impacts.causality, impacts.variability) == ("Integer", "output", "discrete")
    assert by_name["t_impact"].causality == "output"
    assert {u.variable.name for u in md.outputs} >= {"impacts", "t_impact"}


def _impact_times(r):
    """The FMU's t_impact after each increment of impacts, with the counts."""
    n = r["impacts"]
    changed = np.nonzero(np.diff(n) != 0)[0] + 1
    return n[changed], r["t_impact"][changed]


def _check(r, n_expected):
    counts, times = _impact_times(r)
    assert list(counts) == list(range(1, n_expected + 1)), counts
    exact = exact_impacts(n_expected)
    err = np.max(np.abs(times - exact))
    assert err < 1e-6, (times, exact)
    return err


def test_cvode_finds_the_impacts_at_the_closed_form_times(fmu):
    r = simulate_fmu(fmu, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8,
                     stop_time=3.0, output_interval=1e-3,
                     output=["h", "v", "impacts", "t_impact", "W_diss", "E_total"])
    err = _check(r, 6)
    print(f"largest impact time error {err:.2e} s over 6 impacts")
    # The ball never goes through the ground (more than the location tolerance), and the energy
    # lost in the impacts is booked: E(t) - E(0) = -W_diss.
    assert np.min(r["h"]) > -1e-6
    balance = r["E_total"] - r["E_total"][0] + r["W_diss"]
    assert np.max(np.abs(balance)) < 1e-6
    assert r["W_diss"][-1] > 0.5 * G * H0


def test_fmi3_model_exchange_in_fmpy(fmu3):
    assert validate_fmu(fmu3) == []
    r = simulate_fmu(fmu3, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8,
                     stop_time=3.0, output_interval=1e-3, output=["impacts", "t_impact"])
    _check(r, 6)
