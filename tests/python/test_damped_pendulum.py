"""The test-only DampedPendulum FMU, added by following docs/ADDING_A_MODEL.md: it validates in
fmpy and its simulation through fmpy matches closed-form solutions of the pendulum.

m l² θ̈ = τ − d θ̇ − m g l sin θ, θ from the downward vertical (defaults g = 9.81, m = l = 1,
d = 0.1).
"""

import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

REPO = Path(__file__).resolve().parents[2]
G, M, L, D = 9.81, 1.0, 1.0, 0.1
TIGHT = {"solver_rtol": 1e-10, "solver_atol": 1e-13}
# fmpy passes its relative tolerance to fmi2SetupExperiment, which replaces solver_rtol.
RTOL = 1e-10


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    """Packages the pendulum with the command the guide gives: naming a test-only model makes the
    packager build the library with the test-models feature."""
    out = tmp_path_factory.mktemp("test_models")
    cmd = ["cargo", "run", "--release", "-q", "-p", "fmu-export", "--", "build",
           "--model", "DampedPendulum", "--out", str(out)]
    env = dict(os.environ)
    env["PATH"] = str(Path.home() / ".cargo" / "bin") + os.pathsep + env.get("PATH", "")
    subprocess.run(cmd, cwd=REPO, check=True, env=env)
    path = out / "DampedPendulum.fmu"
    assert path.is_file(), list(out.iterdir())
    return str(path)


def test_the_fmu_validates_in_fmpy(fmu):
    assert validate_fmu(fmu) == []


def test_the_default_build_leaves_the_test_model_out(fmu_dir):
    assert sorted(p.name for p in fmu_dir.glob("*.fmu")) == ["KneeExo4Bar.fmu", "PassiveExo5.fmu", "PassiveExo5Walk.fmu"]


def test_the_outputs_are_the_bob_position_and_the_equation_of_motion(fmu):
    tau = 0.3
    r = simulate_fmu(fmu, stop_time=2.0, output_interval=0.01,
                     start_values={"theta": 1.0, "tau": tau, **TIGHT},
                     output=["theta", "omega", "alpha", "x", "y"], relative_tolerance=RTOL)
    th = r["theta"]
    assert np.max(np.abs(r["x"] - L * np.sin(th))) < 1e-14
    assert np.max(np.abs(r["y"] + L * np.cos(th))) < 1e-14
    alpha = (tau - D * r["omega"] - M * G * L * np.sin(th)) / (M * L * L)
    assert np.max(np.abs(r["alpha"] - alpha)) < 1e-12
    assert np.max(np.abs(r["alpha"])) > 1.0


def test_small_swings_follow_the_damped_linear_oscillator(fmu):
    theta0 = 1e-3
    r = simulate_fmu(fmu, stop_time=5.0, output_interval=0.01,
                     start_values={"theta": theta0, **TIGHT}, output=["theta"], relative_tolerance=RTOL)
    w0 = math.sqrt(G / L)
    zeta = D / (2 * M * L * L * w0)
    wd = w0 * math.sqrt(1 - zeta * zeta)
    t = r["time"]
    exact = theta0 * np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))
    # sin θ ≈ θ shifts the period by about θ0²/16 = 6e-8: a phase error of 1e-6 rad after 5 s,
    # 1e-9 rad of θ.
    err = np.max(np.abs(r["theta"] - exact))
    assert err < 1e-8, err
    assert np.max(np.abs(r["theta"])) > 0.5 * theta0


def _agm(a, b):
    while abs(a - b) > 1e-15 * a:
        a, b = (a + b) / 2, math.sqrt(a * b)
    return a


def test_large_undamped_swings_have_the_elliptic_period(fmu):
    theta0 = 2.0
    k = math.sin(theta0 / 2)
    period = 4 * math.sqrt(L / G) * math.pi / (2 * _agm(1.0, math.sqrt(1 - k * k)))
    r = simulate_fmu(fmu, stop_time=period, output_interval=period / 1000,
                     start_values={"theta": theta0, "d": 0.0, **TIGHT},
                     output=["theta", "omega", "E_total"], relative_tolerance=RTOL)
    assert abs(r["time"][-1] - period) < 1e-12
    half = np.argmin(np.abs(r["time"] - period / 2))
    assert abs(r["time"][half] - period / 2) < 1e-12
    # Half a period: the other turning point; a full period: back at the start.
    assert abs(r["theta"][half] + theta0) < 1e-7, r["theta"][half]
    assert abs(r["theta"][-1] - theta0) < 1e-7, r["theta"][-1]
    assert abs(r["omega"][-1]) < 1e-6, r["omega"][-1]
    e0 = M * G * L * (1 - math.cos(theta0))
    assert np.max(np.abs(r["E_total"] - e0)) < 1e-8 * e0


def test_the_works_close_the_energy_balance_and_a_held_torque_does_tau_times_the_turn(fmu):
    tau = 0.5
    r = simulate_fmu(fmu, stop_time=4.0, output_interval=0.01,
                     start_values={"theta": 0.8, "tau": tau, **TIGHT},
                     output=["theta", "E_total", "W_in", "W_diss"],
                     relative_tolerance=RTOL)
    e0 = r["E_total"][0]
    balance = r["E_total"] - e0 - (r["W_in"] - r["W_diss"])
    assert np.max(np.abs(balance)) < 1e-8 * e0
    # W_in = ∫ τ θ̇ dt = τ (θ(t) − θ(0)) for a constant τ.
    assert np.max(np.abs(r["W_in"] - tau * (r["theta"] - 0.8))) < 1e-9
    assert r["W_diss"][-1] > 0.1 * e0
