"""The FMI 3.0 FMUs (``--fmi-version 3``) through fmpy and fmi-sim: they validate cleanly, declare the same
scalar variables as the FMI 2.0 ones, give the FMI 2.0 co-simulation's results (the same library and solver
inside), agree with it under CVODE on their Model Exchange interface, run in fmi-sim in both interfaces, and
carry the unchanged PI master of examples/python/pi_control.py.

Run from the repository root:  .venv/bin/python -m pytest tests/python/test_fmi3.py

The FMI 3.0 FMUs come from conftest.py's ``fmu3_file`` (a second packager build), the FMI 2.0 ones from
``fmu_file``.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "examples" / "python"))

import pi_control as pc  # noqa: E402

MODELS = ["PassiveExo5", "KneeExo4Bar"]
PASSIVE_START = {"phi[2]": 0.3, "phi[4]": -0.2, "tau[1]": 5.0, "tau[3]": 2.0}
KNEE_START = {"theta_torso": 0.02, "tau_stab": 3.0}
START = {"PassiveExo5": PASSIVE_START, "KneeExo4Bar": KNEE_START}
STOP = {"PassiveExo5": 0.36, "KneeExo4Bar": 0.5}


@pytest.mark.parametrize("model", MODELS)
def test_fmpy_validation_is_clean(fmu3_file, model):
    path = fmu3_file(model)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path), validate=True)
    assert md.fmiVersion == "3.0"
    assert md.modelExchange is not None and md.coSimulation is not None
    with zipfile.ZipFile(path) as z:
        assert f"binaries/x86_64-linux/{model}.so" in z.namelist()


@pytest.mark.parametrize("model", MODELS)
def test_the_scalar_variables_are_the_fmi2_ones(fmu_file, fmu3_file, model):
    """Same names, value references, causalities, units and start values; FMI 3.0 adds only `time` and the
    event indicators as variables."""
    md2 = fmpy.read_model_description(str(fmu_file(model)))
    md3 = fmpy.read_model_description(str(fmu3_file(model)))
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables}
    extra = [v.name for v in md3.modelVariables if v.name not in v2]
    assert set(v2) <= set(v3)
    assert extra == ["time"] + [f"event_indicator[{k}]" for k in range(1, md2.numberOfEventIndicators + 1)]
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}

    def unit(v):
        # FMI 3.0 takes the unit from the declared type when the variable has none.
        return v.unit if v.unit is not None else (v.declaredType.unit if v.declaredType else None)

    for name, a in v2.items():
        b = v3[name]
        assert (b.valueReference, b.causality, b.variability, unit(b), b.start) == \
            (a.valueReference, a.causality, a.variability, unit(a), a.start), name
        assert b.type == types[a.type], name
        nominal = lambda v: v.nominal if v.nominal is not None else (v.declaredType.nominal if v.declaredType else None)
        assert nominal(b) == nominal(a), name
    assert md3.numberOfContinuousStates == md2.numberOfContinuousStates
    assert md3.numberOfEventIndicators == md2.numberOfEventIndicators
    assert [d.variable.name for d in md3.derivatives] == [d.variable.name for d in md2.derivatives]


@pytest.mark.parametrize("model", MODELS)
def test_fmi3_co_simulation_equals_fmi2(fmu_file, fmu3_file, model):
    kw = dict(output_interval=1e-3, stop_time=STOP[model], start_values=START[model])
    r2 = fmpy.simulate_fmu(str(fmu_file(model)), fmi_type="CoSimulation", **kw)
    r3 = fmpy.simulate_fmu(str(fmu3_file(model)), fmi_type="CoSimulation", **kw)
    assert np.array_equal(r2["time"], r3["time"])
    names = [n for n in r2.dtype.names if n != "time"]
    assert len(names) > 20
    for n in names:
        scale = max(1.0, float(np.max(np.abs(r2[n]))))
        err = float(np.max(np.abs(r2[n] - r3[n])))
        assert err <= 1e-12 * scale, f"{model} {n}: {err:.2e}"


def test_fmi3_model_exchange_under_cvode_agrees_with_co_simulation(fmu_file, fmu3_file):
    """As for FMI 2.0 (test_model_exchange.py): CVODE at rtol 1e-10 against DOPRI5 at 1e-10, every angle
    within 1e-7 rad."""
    me = fmpy.simulate_fmu(str(fmu3_file("PassiveExo5")), fmi_type="ModelExchange", solver="CVode",
                           relative_tolerance=1e-10, output_interval=1e-3, start_values=PASSIVE_START,
                           stop_time=0.36)
    cs = fmpy.simulate_fmu(str(fmu_file("PassiveExo5")), fmi_type="CoSimulation", output_interval=1e-3,
                           stop_time=0.36,
                           start_values={**PASSIVE_START, "solver_rtol": 1e-10, "solver_atol": 1e-12})
    assert np.array_equal(me["time"], cs["time"])
    worst = max(float(np.max(np.abs(me[f"phi[{i}]"] - cs[f"phi[{i}]"]))) for i in range(1, 6))
    print(f"FMI 3.0 Model Exchange under CVODE vs co-simulation: {worst:.2e} rad")
    assert worst < 1e-7


def test_fmi3_model_exchange_reports_the_knee_events(fmu3_file):
    """KneeExo4Bar dropped from 7 cm: CVODE through FMI 3.0 locates the landing of the contralateral foot."""
    start = {"init_equilibrium": False, "y_hip": 0.93, "w_thigh": 2.0}
    r = fmpy.simulate_fmu(str(fmu3_file("KneeExo4Bar")), fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=1e-8, output_interval=1e-3, start_values=start, stop_time=0.4,
                          record_events=True)
    t = r["time"]
    assert len(t) > 401, "state events add rows at the event instants"
    assert float(np.max(r["Fn_contra"])) > 1000.0


def _fmi_sim() -> str:
    exe = shutil.which("fmi-sim") or str(Path.home() / ".cargo" / "bin" / "fmi-sim")
    if not Path(exe).is_file():
        pytest.fail("fmi-sim is not installed (neither on PATH nor in ~/.cargo/bin): install it with "
                    "`cargo install fmi-sim --version 0.7.0 --locked`")
    return exe


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("interface", ["co-simulation", "model-exchange"])
def test_fmi_sim_runs_the_fmi3_fmus(fmu3_file, tmp_path, model, interface):
    out = tmp_path / "out.csv"
    stop = 0.2
    res = subprocess.run([_fmi_sim(), "--model", str(fmu3_file(model)), "-o", str(out), interface,
                          "--output-interval", "1e-3", "-f", str(stop)], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["time"]) == pytest.approx(stop, abs=1e-9)
    assert all(np.isfinite(float(v)) for r in rows for k, v in r.items() if k != "time")


def test_the_pi_master_runs_unchanged_on_the_fmi3_fmu(fmu_file, fmu3_file):
    """examples/python/pi_control.py picks fmpy's FMI 3.0 wrapper from the FMU; the closed loop gives the FMI
    2.0 trajectory and tracks within the documented 0.7 degrees."""
    r2 = pc.run(fmu_file("PassiveExo5"))
    r3 = pc.run(fmu3_file("PassiveExo5"))
    for i in range(1, 6):
        n = f"phi[{i}]"
        assert float(np.max(np.abs(r2[n] - r3[n]))) <= 1e-12, n
    err = max(float(np.max(np.abs(r3[f"phi[{i}]"] - r3[f"phi_ref[{i}]"]))) for i in range(1, 6))
    assert np.degrees(err) < 0.7
