"""KneeExo4Bar.fmu from Python (docs/MODEL.md §2): fmpy validation, the DefaultExperiment, fmi-sim, the four-bar
against an independent re-implementation of its closure, and seed 001's co-simulation by the fmpy master of
examples/python/knee_pi_control.py, which must agree with the Rust master (examples/src/knee_pi.rs).

Run from the repository root:  .venv/bin/python -m pytest tests/python/test_knee_exo4bar.py

The FMU comes from conftest.py's session fixture ``fmu_file`` (one packager build per session). The documented
figures are those of docs/KNEE_EXO4BAR.md and docs/KNEE_RESULTS.md.
"""

from __future__ import annotations

import csv
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "examples" / "python"))

import knee_pi_control as kpc  # noqa: E402

AGREE_ABS = 1e-9
COMPARED = ["knee_angle", "hip_angle", "theta_crank", "w_crank", "w_torso", "y_hip", "Fn_foot", "Fn_contra",
            "tau_crank", "tau_stab", "E_total", "W_in"]


@pytest.fixture(scope="module")
def knee_fmu(fmu_file) -> Path:
    """KneeExo4Bar.fmu from the session build of conftest.py."""
    return fmu_file("KneeExo4Bar")


@pytest.fixture(scope="module")
def results(knee_fmu) -> dict[str, np.ndarray]:
    return {name: kpc.run(knee_fmu, f) for name, f in kpc.RUNS}


@pytest.fixture(scope="module")
def figures(results) -> dict[str, dict]:
    return {name: kpc.metrics(r) for name, r in results.items()}


def test_fmpy_validation_is_clean(knee_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(knee_fmu)) == []


def test_the_default_experiment_runs_to_stop_time_without_discard(knee_fmu):
    from fmpy import read_model_description, simulate_fmu

    md = read_model_description(str(knee_fmu))
    ex = md.defaultExperiment
    assert (float(ex.startTime), float(ex.stopTime), float(ex.stepSize)) == (0.0, 1.5, 0.001)
    # fmpy's defaults: the DefaultExperiment, inputs at their start values (the holding torques).
    r = simulate_fmu(str(knee_fmu), output=["y_hip", "theta_thigh", "knee_angle", "Fn_foot", "E_total"])
    assert r["time"][-1] == pytest.approx(1.5, abs=1e-12)
    # The user stands still on the exoskeleton leg.
    for n in ("y_hip", "theta_thigh", "knee_angle"):
        assert np.ptp(r[n]) < 1e-6, n
    assert r["knee_angle"][0] == pytest.approx(math.radians(5.0), abs=1e-12)
    assert r["Fn_foot"][0] == pytest.approx(76.5 * 9.81, rel=1e-9)


def _fmi_sim() -> str:
    """The fmi-sim executable; a required tool, so its absence fails the test with the install command."""
    found = shutil.which("fmi-sim")
    if found:
        return found
    home = Path.home() / ".cargo" / "bin" / "fmi-sim"
    if not home.is_file():
        pytest.fail("fmi-sim is not installed (neither on PATH nor in ~/.cargo/bin): install it with "
                    "`scripts/setup.sh --fmi-sim` or `cargo install fmi-sim --version 0.7.0 --locked`")
    return str(home)


def test_fmi_sim_runs_it(knee_fmu, tmp_path):
    exe = _fmi_sim()
    out = tmp_path / "fmi_sim.csv"
    res = subprocess.run([exe, "--model", str(knee_fmu), "-o", str(out), "co-simulation", "--output-interval",
                          "1e-3", "-f", "1.5"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.strip().strip('"') for h in rows[0]]
    assert header[0] == "time"
    assert float(rows[-1][0]) == pytest.approx(1.5, abs=1e-9)
    i_y = header.index("y_hip")
    y = np.array([float(r[i_y]) for r in rows[1:]])
    assert np.ptp(y) < 1e-6


def test_adams_step_example():
    assert [kpc.step(x, 3, 0, 4, 1) for x in (2, 3, 3.5, 4, 5)] == [0, 0, 0.5, 1, 1]


def _outputs_at_crank(knee_fmu, phis, names):
    """The FMU's outputs at the default posture with phi_crank set (no equilibrium solve), per crank angle."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(knee_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(knee_fmu))
    out = []
    try:
        for phi in phis:
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="KneeExo4Bar",
                            instanceName="closure")
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.setBoolean([vr["init_equilibrium"]], [False])
            fmu.setReal([vr["phi_crank"], vr["y_hip"]], [phi, 2.0])  # in the air: no contact
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            out.append(fmu.getReal([vr[n] for n in names]))
            fmu.terminate()
            fmu.freeInstance()
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return np.array(out)


def test_the_fmu_closure_agrees_with_an_independent_implementation(knee_fmu):
    phis = np.linspace(-math.pi, math.pi, 37)[:-1] + 0.01
    y = _outputs_at_crank(knee_fmu, phis, ["knee_angle", "velocity_ratio", "transmission_angle"])
    for phi, (knee, ratio, mu) in zip(phis, y):
        psi, chi, dpsi, _, _ = kpc.closure(phi)
        assert knee == pytest.approx(kpc.psi_max() - psi, abs=1e-12)
        assert ratio == pytest.approx(dpsi, abs=1e-12)
        assert mu == pytest.approx(abs(math.remainder(psi - chi, 2 * math.pi)), abs=1e-12)


def test_the_step_drive_covers_the_documented_range_without_toggle():
    k = kpc.kinematics_table(15001)
    deg = np.degrees
    assert deg(k["knee"][0]) == pytest.approx(5.0, abs=1e-9)
    assert deg(k["knee"].max()) == pytest.approx(52.67, abs=0.01)
    assert deg(k["knee"][-1]) == pytest.approx(5.0, abs=1e-9)
    assert 74.0 < deg(k["mu"].min()) and deg(k["mu"].max()) < 120.5
    assert 0.31 < k["ratio"].min() and k["ratio"].max() < 0.61
    # The rocker velocity of the closure Jacobian equals finite differences of the exact closure.
    phi0 = kpc.crank_for_knee(kpc.STANDING_KNEE)
    h = 1e-3
    worst = 0.0
    for t in np.arange(0.003, 15.0, 0.01):
        if min(abs(t - c) for c in (0.0, 5.0, 10.0, 15.0)) < 3 * h:
            continue
        phi, dphi = kpc.step_drive(t, phi0)
        jac = kpc.closure(phi)[2] * dphi
        p0 = kpc.closure(phi)[0]
        f = [p0 + math.remainder(kpc.closure(kpc.step_drive(t + s * h, phi0)[0])[0] - p0, 2 * math.pi)
             for s in (-2, -1, 1, 2)]
        fd = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * h)
        worst = max(worst, abs(jac - fd))
    assert worst < 1e-9


def test_the_seed_co_simulation_figures(figures):
    """The documented results of docs/KNEE_RESULTS.md, with margins (the same bounds as the Rust test)."""
    for name, m in figures.items():
        assert 18.0 < m["knee_rom"] < 30.0, name
        assert m["hip_min"] < -7.0, name
        assert 8.0 < m["hip_rom"] < 15.0, name
        assert 6.0 < m["crank_standing"] < 9.0, name
        assert m["crank_bearing"] < 20.0, name
        assert m["crank_swing"] < 1.5, name
        assert m["swing_time"] > 0.9, name
        assert m["crank_error"] < 10.0, name
        assert m["torso_tilt"] < 1.0, name
        assert m["energy_residual"] < 1e-6 * m["energy_scale"], name
    s, n = figures["spring"], figures["nospring"]
    assert s["hip_max"] > n["hip_max"] + 0.3
    assert s["hip_min"] > n["hip_min"]


#: The README's KneeExo4Bar table (section "KneeExo4Bar: seed 001's loops with the FMU in place of
#: ADAMS"), as written there: run -> metric -> the figure's text. Each is asserted to the rounding of
#: its last digit. Observed (spring / no spring): knee ROM 23.356 / 22.802 deg, hip ROM 11.260 /
#: 10.952 deg, hip excursion -10.181 .. +1.079 / -10.521 .. +0.431 deg, crank torque standing 7.405 /
#: 7.190 N.m, bearing the weight (at the return, 1.37 s) 14.257 / 14.747 N.m, swing 0.829 / 0.873 N.m.
README_KNEE_TABLE = {
    "spring": {"knee_rom": "23.4", "hip_rom": "11.3", "hip_min": "-10.2", "hip_max": "1.1",
               "crank_standing": "7.4", "crank_bearing": "14.3", "crank_swing": "0.83"},
    "nospring": {"knee_rom": "22.8", "hip_rom": "11.0", "hip_min": "-10.5", "hip_max": "0.4",
                 "crank_standing": "7.2", "crank_bearing": "14.7", "crank_swing": "0.87"},
}


def test_the_readme_table_states_the_figures_to_their_last_digit(figures):
    # README_KNEE_TABLE is the README's table and the paragraph under it (the weight-bearing
    # peak): every figure stands there.
    text = (REPO / "README.md").read_text()
    rows = text[text.index("| knee range of motion |"):]
    end = rows.index("\n\n")
    rows = rows[:rows.index("\n\n", end + 2)].replace("\u2212", "-").replace("+", "")
    for table in README_KNEE_TABLE.values():
        for figure in table.values():
            assert re.search(rf"(?<![\d.]){re.escape(figure)}(°| N·m)", rows), \
                f"{figure} is not in the README's KneeExo4Bar table:\n{rows}"
    bad = []
    for name, table in README_KNEE_TABLE.items():
        for metric, text in table.items():
            half = 0.5 * 10.0 ** -len(text.partition(".")[2])
            got = figures[name][metric]
            if not abs(got - float(text)) <= half * (1 + 1e-9):
                bad.append(f"{name} {metric}: README {text}, measured {got:.4f}")
    assert not bad, "the README's KneeExo4Bar table is off: " + "; ".join(bad)


def test_the_foot_is_off_the_floor_during_the_crank_motion(results):
    for r in results.values():
        t = r["time"]
        swing = (t >= kpc.FLEX_START) & (t <= kpc.EXT_END)
        assert np.all(r["Fn_foot"][swing] == 0.0)
        assert np.all(r["Fn_contra"][swing] > 0.0)
        # standing: the exoskeleton leg carries everything
        assert np.all(r["Fn_contra"][t < kpc.STANDING_END] == 0.0)


def test_the_python_and_rust_masters_agree(knee_fmu, results, tmp_path):
    cmd = ["cargo", "run", "--release", "-q", "-p", "exo-examples", "--example", "knee_pi_control", "--",
           "--fmu", str(knee_fmu), "--out", str(tmp_path)]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800, env=os.environ.copy())
    assert res.returncode == 0, f"{' '.join(cmd)}:\n{res.stdout}\n{res.stderr[-4000:]}"
    for name, r in results.items():
        rust = kpc.read_csv(tmp_path / f"knee_pi_{name}_rust.csv")
        assert len(rust) == len(r)
        for c in COMPARED + ["time"]:
            diff = np.max(np.abs(rust[c] - r[c]))
            assert diff <= AGREE_ABS, f"{name} {c}: {diff}"


def test_figures_and_animation(results, knee_fmu, tmp_path):
    paths = kpc.plot_results(results, tmp_path)
    paths.append(kpc.frames_png(results["spring"], tmp_path / "frames.png"))
    paths.append(kpc.animate(results["spring"], tmp_path / "knee.gif", every=100))
    paths.append(kpc.design_png(knee_fmu, tmp_path / "design.png"))
    paths.append(kpc.velocity_ratio_png(tmp_path / "ratio.png"))
    for p in paths:
        assert p.is_file() and p.stat().st_size > 5000, p
