"""PassiveExo5Walk.fmu (docs/WALKING.md §10) through the independent importers: fmpy's validate_fmu (FMI 2.0
and FMI 3.0), fmpy's simulate_fmu of the default experiment in Co-Simulation and in Model Exchange (CVODE
locating the strikes through the event indicators), ecos (ecospy), OSP libcosim (libcosimpy) and fmi-sim in
both interfaces and both FMI versions.

The default experiment: 1 s from the seed's first posture with no inputs. The walker strikes twice, at
0.05166 s (leg 2 then stands) and at 0.75430 s (leg 1 again), and ends at 1 s without error.

Run from the repository root:  .venv/bin/python -m pytest -q tests/python/test_walk_importers.py
"""

from __future__ import annotations

import csv
import shutil
import subprocess
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

MODEL = "PassiveExo5Walk"
STOP = 1.0
DT = 1e-3
N_STEPS = 1000
NS = 1_000_000  # DT in nanoseconds (libcosim)
#: The strikes of the default experiment as fmi2DoStep locates them (to 1e-10 s, docs/DESIGN.md).
STRIKES = (0.0516567, 0.7542975)
RECORDED = ["phi[1]", "phi[3]", "phi[5]", "x_stance", "t_strike", "W_impact", "E_total"]
INTEGERS = ["n_strikes", "stance_leg"]
#: Agreement of ecos, libcosim and fmi-sim's co-simulation with fmpy's: each importer rounds its
#: communication points its own way (t += h, integer nanoseconds, n*h), so the adaptive integrator sees step
#: ends a few ulps apart; across two strikes that stays below 1e-12 relative to each column's largest value
#: (observed 1.4e-14 for fmi-sim).
REL_TOL = 1e-12


@pytest.fixture(scope="module")
def walk(fmu_file) -> Path:
    return fmu_file(MODEL)


@pytest.fixture(scope="module")
def walk3(fmu3_file) -> Path:
    return fmu3_file(MODEL)


@pytest.fixture(scope="module")
def fmpy_cs(walk):
    return fmpy.simulate_fmu(str(walk), fmi_type="CoSimulation", output=RECORDED + INTEGERS,
                             output_interval=DT)


def strike_times(n_strikes, t_strike):
    """The t_strike recorded right after each increment of n_strikes."""
    n = np.asarray(n_strikes)
    k = np.nonzero(np.diff(n) > 0)[0] + 1
    return [float(np.asarray(t_strike)[i]) for i in k]


def _fmi_sim() -> str:
    exe = shutil.which("fmi-sim") or str(Path.home() / ".cargo" / "bin" / "fmi-sim")
    if not Path(exe).is_file():
        pytest.fail("fmi-sim is not installed (neither on PATH nor in ~/.cargo/bin): install it with "
                    "`cargo install fmi-sim --version 0.7.0 --locked`")
    return exe


def assert_close(got: dict, ref: dict, who: str):
    for c in RECORDED:
        a, b = np.asarray(got[c], dtype=float), np.asarray(ref[c], dtype=float)
        assert a.shape == b.shape, (who, c, a.shape, b.shape)
        scale = max(1e-3, float(np.max(np.abs(b))))
        err = float(np.max(np.abs(a - b))) / scale
        assert err < REL_TOL, f"{who}: {c} differs from fmpy by {err:.2e} relative to {scale:.3g}"
    for c in INTEGERS:
        assert np.array_equal(np.asarray(got[c], dtype=int), np.asarray(ref[c], dtype=int)), (who, c)


# ==============================================================================================
# Validation
# ==============================================================================================

def test_fmpy_validation_is_clean_in_fmi2_and_fmi3(walk, walk3):
    assert validate_fmu(str(walk)) == [], validate_fmu(str(walk))
    assert validate_fmu(str(walk3)) == [], validate_fmu(str(walk3))
    for path, version in [(walk, "2.0"), (walk3, "3.0")]:
        md = fmpy.read_model_description(str(path), validate=True)
        assert md.fmiVersion == version
        assert md.modelExchange is not None and md.coSimulation is not None
        assert md.numberOfEventIndicators == 4
        assert (float(md.defaultExperiment.startTime), float(md.defaultExperiment.stopTime)) == (0.0, STOP)


# ==============================================================================================
# fmpy: the default experiment in both interfaces
# ==============================================================================================

def test_fmpy_co_simulation_of_the_default_experiment_strikes_twice(fmpy_cs, walk3):
    r = fmpy_cs
    assert len(r) == N_STEPS + 1 and r["time"][-1] == pytest.approx(STOP, abs=1e-12)
    assert (int(r["n_strikes"][-1]), int(r["stance_leg"][-1])) == (2, 1)
    got = strike_times(r["n_strikes"], r["t_strike"])
    assert np.allclose(got, STRIKES, rtol=0, atol=1e-7), got
    # Leg 2 stands between the strikes.
    between = (r["time"] > STRIKES[0] + DT) & (r["time"] < STRIKES[1])
    assert np.all(r["stance_leg"][between] == 2)
    # FMI 3.0 gives the same values.
    r3 = fmpy.simulate_fmu(str(walk3), fmi_type="CoSimulation", output=RECORDED + INTEGERS,
                           output_interval=DT)
    assert np.array_equal(r3["time"], r["time"])
    for c in RECORDED + INTEGERS:
        assert np.array_equal(r3[c], r[c]), c


@pytest.mark.parametrize("rtol,first,second", [(None, 1e-7, 1e-5), (1e-8, 1e-10, 1e-7)])
def test_fmpy_model_exchange_locates_the_strikes_of_the_co_simulation(walk, walk3, fmpy_cs, rtol, first,
                                                                      second):
    """CVODE (at the default experiment's tolerance 1e-6, and at 1e-8) locates the strikes through the event
    indicators, fmi2NewDiscreteStates applies them: the same two strikes, the first within 1e-7 s of the
    co-simulation's (observed 1.5e-8 s), the second within 1e-5 s (observed 2.2e-6 s); at 1e-8, 1e-10 s and
    1e-7 s (observed 2.4e-11 s and 2.6e-8 s). FMI 3.0 gives the FMI 2.0 results."""
    kw = {} if rtol is None else {"relative_tolerance": rtol}
    cs = strike_times(fmpy_cs["n_strikes"], fmpy_cs["t_strike"])
    results = []
    for path in (walk, walk3):
        me = fmpy.simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode",
                               output=RECORDED + INTEGERS, output_interval=DT, **kw)
        assert me["time"][-1] == pytest.approx(STOP, abs=1e-12)
        assert (int(me["n_strikes"][-1]), int(me["stance_leg"][-1])) == (2, 1)
        got = strike_times(me["n_strikes"], me["t_strike"])
        assert len(got) == 2
        assert abs(got[0] - cs[0]) < first, (got, cs)
        assert abs(got[1] - cs[1]) < second, (got, cs)
        results.append(me)
    for c in RECORDED + INTEGERS:
        assert np.array_equal(results[0][c], results[1][c]), c


# ==============================================================================================
# ecos and libcosim
# ==============================================================================================

def run_ecos(path: Path) -> dict:
    from test_other_importers import require_ecospy
    ecospy = require_ecospy()
    ecospy.EcosLib.set_log_level("warn")
    cols = {c: [] for c in ["time"] + RECORDED + INTEGERS}
    with ecospy.EcosSimulationStructure() as ss:
        ss.add_model("walk", str(path))
        with ecospy.EcosSimulation(structure=ss, step_size=DT) as sim:
            assert sim.init(), f"ecos init failed: {ecospy.EcosLib.get_last_error()}"

            def record():
                cols["time"].append(sim.get_time())
                for c in RECORDED:
                    cols[c].append(sim.get_real(f"walk::{c}"))
                for c in INTEGERS:
                    cols[c].append(sim.get_integer(f"walk::{c}"))

            record()
            for _ in range(N_STEPS):
                sim.step(1)
                record()
            sim.terminate()
    return {k: np.array(v) for k, v in cols.items()}


def run_libcosim(path: Path, reals: list[str], integers: list[str]) -> dict:
    """libcosim's run through a time-series observer (as test_other_importers.py does), recording `reals`
    and `integers`. libcosim reads the observed variables in Initialization Mode too; a refusal there makes
    it throw, and the process aborts."""
    from test_other_importers import require_libcosimpy
    CosimEnums, CosimExecution, CosimLogging, CosimObserver, CosimSlave = require_libcosimpy()
    from libcosimpy._internal import get_last_error_message
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)
    ex = CosimExecution.CosimExecution.from_step_size(step_size=NS)
    index = ex.add_local_slave(local_slave=CosimSlave.CosimLocalSlave(fmu_path=str(path), instance_name="walk"))
    assert index >= 0, get_last_error_message()
    vrs = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
    observer = CosimObserver.CosimObserver.create_time_series(buffer_size=N_STEPS + 10)
    assert ex.add_observer(observer=observer)
    for c in reals:
        assert observer.start_time_series(index, vrs[c], CosimEnums.CosimVariableType.REAL), c
    for c in integers:
        assert observer.start_time_series(index, vrs[c], CosimEnums.CosimVariableType.INTEGER), c
    assert ex.simulate_until(target_time=N_STEPS * NS), get_last_error_message()
    status = ex.status()
    assert status.current_time == N_STEPS * NS, status
    assert status.error_code == CosimEnums.CosimErrorCode.SUCCESS.value, status
    data = {}
    for c in reals + integers:
        fetch = observer.time_series_real_samples if c in reals else observer.time_series_integer_samples
        # libcosimpy 0.0.6 trims a request from step 0 by one sample (test_other_importers.py): fetch
        # the last one separately.
        t, steps, v = (list(a) for a in fetch(index, vrs[c], from_step=0, sample_count=N_STEPS + 1))
        if len(steps) == N_STEPS:
            t2, s2, v2 = fetch(index, vrs[c], from_step=N_STEPS, sample_count=1)
            t, steps, v = t + list(t2), steps + list(s2), v + list(v2)
        assert steps == list(range(N_STEPS + 1)), (c, steps[:3], steps[-3:])
        data[c] = np.array(v)
    assert t == [n * NS for n in range(N_STEPS + 1)]
    data["time"] = np.array(t) / 1e9
    return data


def test_ecos_runs_the_default_experiment_as_fmpy(walk, fmpy_cs):
    got = run_ecos(walk)
    assert len(got["time"]) == N_STEPS + 1 and got["time"][-1] == pytest.approx(STOP, abs=1e-12)
    assert (int(got["n_strikes"][-1]), int(got["stance_leg"][-1])) == (2, 1)
    assert_close(got, {c: fmpy_cs[c] for c in RECORDED + INTEGERS}, "ecos")


#: What libcosim can observe of the walker: the states, which need no computation in Initialization Mode.
LIBCOSIM_STATES = ["phi[1]", "phi[3]", "phi[5]", "xi[1]", "dphi[2]", "dxi[4]"]


def test_libcosim_runs_the_default_experiment_as_fmpy(walk):
    got = run_libcosim(walk, LIBCOSIM_STATES, [])
    ref = fmpy.simulate_fmu(str(walk), fmi_type="CoSimulation", output=LIBCOSIM_STATES + INTEGERS,
                            output_interval=DT)
    assert int(ref["n_strikes"][-1]) == 2, "the run holds both strikes"
    assert len(got["time"]) == N_STEPS + 1 and got["time"][-1] == pytest.approx(STOP, abs=1e-12)
    for c in LIBCOSIM_STATES:
        scale = max(1e-3, float(np.max(np.abs(ref[c]))))
        err = float(np.max(np.abs(got[c] - ref[c]))) / scale
        assert err < REL_TOL, f"libcosim: {c} differs from fmpy by {err:.2e} relative to {scale:.3g}"


LIBCOSIM_OUTPUTS = """
import sys
sys.path.insert(0, sys.argv[2])
from pathlib import Path
import test_walk_importers as w
d = w.run_libcosim(Path(sys.argv[1]), ["t_strike"], ["n_strikes"])
assert int(d["n_strikes"][-1]) == 2, d["n_strikes"][-1]
print("ok")
"""


def test_libcosim_observes_the_calculated_outputs(walk):
    """libcosim observing n_strikes and t_strike (read in Initialization Mode as well): run in a child
    process, since libcosim aborts its process on a refusal."""
    import sys
    res = subprocess.run([sys.executable, "-c", LIBCOSIM_OUTPUTS, str(walk), str(Path(__file__).parent)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "ok" in res.stdout, res.stderr[-2000:]


# ==============================================================================================
# fmi-sim
# ==============================================================================================

def fmi_sim(path: Path, interface: str, out: Path) -> dict:
    res = subprocess.run([_fmi_sim(), "--model", str(path), "-o", str(out), interface, "--output-interval",
                          str(DT), "-f", str(STOP)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in ["time"] + RECORDED + INTEGERS}


@pytest.mark.parametrize("version", [2, 3])
def test_fmi_sim_co_simulation_runs_the_default_experiment_as_fmpy(walk, walk3, fmpy_cs, tmp_path, version):
    got = fmi_sim(walk if version == 2 else walk3, "co-simulation", tmp_path / "cs.csv")
    assert got["time"][-1] == pytest.approx(STOP, abs=1e-9)
    assert_close(got, {c: fmpy_cs[c] for c in RECORDED + INTEGERS}, f"fmi-sim FMI {version}.0")


@pytest.mark.parametrize("version", [2, 3])
def test_fmi_sim_model_exchange_runs_the_default_experiment(walk, walk3, tmp_path, version):
    """fmi-sim 0.7.0's Model Exchange integrates with its own fixed step and applies each event at the end of
    the step that crossed it: the same two strikes, the first within two output intervals of the located one
    (observed 0.053 s, 1.3 ms late), the second within 0.01 s (observed 0.748 s, the fixed step's drift)."""
    got = fmi_sim(walk if version == 2 else walk3, "model-exchange", tmp_path / "me.csv")
    assert got["time"][-1] == pytest.approx(STOP, abs=1e-9)
    assert all(np.all(np.isfinite(got[c])) for c in RECORDED)
    assert (int(got["n_strikes"][-1]), int(got["stance_leg"][-1])) == (2, 1)
    s = strike_times(got["n_strikes"], got["t_strike"])
    assert abs(s[0] - STRIKES[0]) <= 2 * DT, s
    assert abs(s[1] - STRIKES[1]) < 0.01, s
