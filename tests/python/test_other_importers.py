"""PassiveExo5.fmu through two more independent importers: ecos (ecospy) and OSP libcosim
(libcosimpy), against fmpy's simulate_fmu (FMI-PITFALLS.md item 16).

The FMU is built once per session by conftest.py (fixture ``fmu_path``). Run from the repository
root:  .venv/bin/python -m pytest -q tests/python/test_other_importers.py

Each importer runs one FMU instance with a fixed communication step of 1 ms from 0 to 0.36 s and
records phi, xi, dphi, dxi at every communication point (361 rows, t = 0 included). Three
settings (CASES): the default experiment; a constant input tau[3] = 5 N.m given as a start value
through the importer's own API; and the same with the fixed parameter solver_rtol = 1e-9.

Two assertions per importer and setting:

1. the trajectory equals fmpy's simulate_fmu of the same setting to 1e-12 relative to each group's
   largest value (the README's figure; observed at most 1.0e-13, libcosim's dxi in the default
   setting, 8.7e-14 for ecos);
2. replaying the importer's own communication points (currentCommunicationPoint, step size) and
   its way of setting up the experiment through fmpy's low-level FMU2Slave gives the importer's
   trajectory bit for bit. So the small residual of 1. comes only from how each importer rounds
   its communication points, and nothing else (tolerance handling, when start values are set).

Facts about the importers these tests rely on (read in their sources; ecospy 0.7.2 = ecos
v0.7.2, libcosimpy 0.0.6 bundling libcosim/libcosimc 0.11.2):

* Neither passes a tolerance or a stop time to fmi2SetupExperiment (ecos:
  ``fmi2_slave::enter_initialization_mode(start, 0, 0)`` -> toleranceDefined = stopTimeDefined =
  false; libcosim: ``fixed_step_algorithm::initialize`` calls ``setup(start, stop, nullopt)`` and
  the execution has no stop time). The FMU then integrates with its ``solver_rtol`` parameter,
  whose default (1e-6) equals the DefaultExperiment tolerance that fmpy passes. With
  solver_rtol = 1e-9 the fmpy reference is therefore ``relative_tolerance=1e-9``.
* ecos: ``EcosSimulation.init(parameter_set=...)`` applies a parameter set (keys
  ``instance::variable``) after fmi2EnterInitializationMode; an unknown name only logs a warning.
  Its time is accumulated (t += h), and doStep gets (t, h) with h the step size itself. The fixed
  step algorithm ignores doStep's status, so ecos would not notice a Discard: the comparison with
  fmpy is what catches a failed step. ``step_until(0.36)`` (and the ``ecos simulate`` CLI with
  ``--stopTime 0.36``) stops at 0.359, one step short, because 0.359 + 0.001 rounds above 0.36,
  so these tests call ``step(1)`` 360 times. The CSV writer prints six decimals, so values are
  read with ``get_real`` instead. The bundled ``libecosc.so`` needs Debian's libtbb12
  (libtbb.so.12); the ``ecos`` CLI binary (not used here) is installed without its exec bit.
* libcosim: time is integer nanoseconds; doStep gets t_n = ns_n / 1e9 and
  h = t_{n+1} - t_n (``to_double_duration``). ``CosimExecution.real_initial_value`` values are
  set before fmi2SetupExperiment for parameters and, for inputs, in initialization mode (and
  again before each step).
* libcosimpy 0.0.6 ``time_series_real_samples`` trims its result by the number of step numbers
  equal to 0, and step 0 (t = 0) is a real sample, so a request from step 0 loses the last
  sample: ``_cosim_samples`` fetches that one separately and checks the step numbers.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

STOP = 0.36
DT = 1e-3
N_STEPS = 360
NS = 1_000_000  # DT in nanoseconds (libcosim)
INSTANCE = "exo"


def names(prefix: str, n: int = 5) -> list[str]:
    return [f"{prefix}[{i}]" for i in range(1, n + 1)]


GROUPS = {"phi": names("phi"), "xi": names("xi"), "dphi": names("dphi"), "dxi": names("dxi")}
RECORDED = [c for cols in GROUPS.values() for c in cols]

#: name -> (start values given to the importer, extra keyword arguments of fmpy's simulate_fmu)
CASES = {
    "default": ({}, {}),
    "tau3": ({"tau[3]": 5.0}, {}),
    "tau3_solver_rtol": ({"tau[3]": 5.0, "solver_rtol": 1e-9}, {"relative_tolerance": 1e-9}),
}

#: Agreement with fmpy, relative to the largest |value| of each group (floor 1e-3): the README's
#: "to 1e-12". Observed at most 1.0e-13 (ecos 8.7e-14, libcosim 1.0e-13, both in dxi of the default
#: setting). The residual is only the rounding of the communication points (test 2 below): ecos
#: accumulates t += h (up to 2.8e-16 off n*h), libcosim converts integer nanoseconds (5.6e-17), fmpy
#: passes n*h; the FMU lands each step on t + h exactly, so the adaptive integrator sees step ends a
#: few ulps apart and nothing else.
REL_TOL = 1e-12

SETUP_HINT = "run scripts/setup.sh --fmi-sim (or `.venv/bin/pip install -r tests/python/requirements.txt`)"


# ----------------------------------------------------------------------------------------------
# Importers: load them or fail with the reason
# ----------------------------------------------------------------------------------------------

def require_ecospy():
    try:
        import ecospy
    except ImportError as e:
        pytest.fail(f"ecospy cannot be imported ({e}): {SETUP_HINT}")
    except OSError as e:  # libecosc.so is loaded at import
        pytest.fail(f"ecospy's bundled libecosc.so cannot be loaded ({e}); it needs Debian's "
                    f"libtbb12 (`apt-get install libtbb12`, done by scripts/setup.sh --fmi-sim)")
    return ecospy


def require_libcosimpy():
    try:
        from libcosimpy import CosimEnums, CosimExecution, CosimLogging, CosimObserver, CosimSlave
        from libcosimpy._internal import libcosimc
        libcosimc()
    except ImportError as e:
        pytest.fail(f"libcosimpy cannot be imported ({e}): {SETUP_HINT}")
    except OSError as e:
        pytest.fail(f"libcosimpy's bundled libcosimc.so cannot be loaded: {e}")
    return CosimEnums, CosimExecution, CosimLogging, CosimObserver, CosimSlave


# ----------------------------------------------------------------------------------------------
# Runs. Each returns (columns, communication points): columns "time" + RECORDED, 361 rows;
# points [(currentCommunicationPoint, communicationStepSize)] exactly as the importer passes them.
# ----------------------------------------------------------------------------------------------

def run_fmpy(fmu_path: Path, case: str) -> dict[str, np.ndarray]:
    start, kw = CASES[case]
    r = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", start_values=dict(start),
                     output=RECORDED, output_interval=DT, stop_time=STOP, **kw)
    return {n: np.asarray(r[n]) for n in r.dtype.names}


def run_ecos(fmu_path: Path, case: str):
    ecospy = require_ecospy()
    start, _ = CASES[case]
    ecospy.EcosLib.set_log_level("warn")
    cols = {c: [] for c in ["time"] + RECORDED}
    with ecospy.EcosSimulationStructure() as ss:
        ss.add_model(INSTANCE, str(fmu_path))
        if start:
            assert ss.add_parameter_set("start", {f"{INSTANCE}::{k}": float(v) for k, v in start.items()}), \
                ecospy.EcosLib.get_last_error()
        with ecospy.EcosSimulation(structure=ss, step_size=DT) as sim:
            assert sim.init(parameter_set="start" if start else None), \
                f"ecos init failed: {ecospy.EcosLib.get_last_error()}"
            for k, v in start.items():  # the parameter set reached the FMU
                assert sim.get_real(f"{INSTANCE}::{k}") == v, k

            def record():
                cols["time"].append(sim.get_time())
                for c in RECORDED:
                    cols[c].append(sim.get_real(f"{INSTANCE}::{c}"))

            record()
            for _ in range(N_STEPS):
                sim.step(1)
                record()
            sim.terminate()
    data = {k: np.array(v) for k, v in cols.items()}
    t = data["time"]
    # ecos's fixed-step algorithm: doStep(t_n, DT), then t_{n+1} = t_n + DT
    assert np.array_equal(t[1:], t[:-1] + DT), "ecos time is not t += DT"
    return data, [(float(tn), DT) for tn in t[:-1]]


def _cosim_samples(observer, index: int, vr: int) -> tuple[list[int], list[float]]:
    """(time points in ns, values) of steps 0..N_STEPS from a time-series observer, working
    around libcosimpy 0.0.6's trimming (module docstring)."""
    t, steps, v = observer.time_series_real_samples(index, vr, from_step=0, sample_count=N_STEPS + 1)
    t, steps, v = list(t), list(steps), list(v)
    if len(steps) == N_STEPS:
        t2, s2, v2 = observer.time_series_real_samples(index, vr, from_step=N_STEPS, sample_count=1)
        t, steps, v = t + list(t2), steps + list(s2), v + list(v2)
    assert steps == list(range(N_STEPS + 1)), f"libcosim step numbers {steps[:3]}...{steps[-3:]}"
    return t, v


def run_libcosim(fmu_path: Path, case: str):
    CosimEnums, CosimExecution, CosimLogging, CosimObserver, CosimSlave = require_libcosimpy()
    from libcosimpy._internal import get_last_error_message
    start, _ = CASES[case]
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.WARNING)
    ex = CosimExecution.CosimExecution.from_step_size(step_size=NS)
    slave = CosimSlave.CosimLocalSlave(fmu_path=str(fmu_path), instance_name=INSTANCE)
    index = ex.add_local_slave(local_slave=slave)
    assert index >= 0, f"libcosim could not add {fmu_path.name}: {get_last_error_message()}"
    vrs = {v.name.decode(): v.reference for v in ex.slave_variables(index)}
    observer = CosimObserver.CosimObserver.create_time_series(buffer_size=N_STEPS + 10)
    assert ex.add_observer(observer=observer)
    for c in RECORDED:
        assert observer.start_time_series(index, vrs[c], CosimEnums.CosimVariableType.REAL), c
    for k, v in start.items():
        assert ex.real_initial_value(index, vrs[k], float(v)), f"{k}: {get_last_error_message()}"
    assert ex.simulate_until(target_time=N_STEPS * NS), \
        f"libcosim simulate_until failed: {get_last_error_message()}"
    status = ex.status()
    assert status.current_time == N_STEPS * NS, status
    assert status.error_code == CosimEnums.CosimErrorCode.SUCCESS.value, status
    data = {}
    for c in RECORDED:
        t_ns, data[c] = _cosim_samples(observer, index, vrs[c])
        data[c] = np.array(data[c])
    assert t_ns == [n * NS for n in range(N_STEPS + 1)], "libcosim time points"
    t = [tn / 1e9 for tn in t_ns]  # to_double_time_point
    data["time"] = np.array(t)
    return data, [(t[n], t[n + 1] - t[n]) for n in range(N_STEPS)]


RUNNERS = {"ecos": run_ecos, "libcosim": run_libcosim}


@pytest.fixture(scope="module")
def runs(fmu_path):
    """runs(importer, case) -> (columns, points), and runs("fmpy", case) -> columns; cached."""
    cache = {}

    def get(importer: str, case: str):
        key = (importer, case)
        if key not in cache:
            cache[key] = run_fmpy(fmu_path, case) if importer == "fmpy" else RUNNERS[importer](fmu_path, case)
        return cache[key]

    return get


@pytest.fixture(scope="module")
def replay(fmu_path):
    """replay(case, points) -> columns: fmpy's FMU2Slave driven like ecos and libcosim
    (setupExperiment without tolerance or stop time, start values in initialization mode)."""
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    counter = [0]

    def run(case: str, points) -> dict[str, np.ndarray]:
        start, _ = CASES[case]
        counter[0] += 1
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=f"replay{counter[0]}")
        fmu.instantiate()
        try:
            fmu.setupExperiment(tolerance=None, startTime=0.0, stopTime=None)
            fmu.enterInitializationMode()
            for k, v in start.items():
                fmu.setReal([vr[k]], [float(v)])
            fmu.exitInitializationMode()
            refs = [vr[c] for c in RECORDED]
            rows = [fmu.getReal(refs)]
            for t, h in points:
                fmu.doStep(t, h)
                rows.append(fmu.getReal(refs))
            fmu.terminate()
        finally:
            fmu.freeInstance()
        a = np.array(rows)
        return {c: a[:, k] for k, c in enumerate(RECORDED)}

    yield run
    shutil.rmtree(unzipdir, ignore_errors=True)


def group_errors(got: dict, ref: dict) -> dict[str, tuple[float, str, float]]:
    """group -> (max |got - ref| / scale, worst column, scale); scale = max(1e-3, max |ref|)."""
    out = {}
    for g, cols in GROUPS.items():
        scale = max(1e-3, max(float(np.max(np.abs(ref[c]))) for c in cols))
        errs = {c: float(np.max(np.abs(got[c] - ref[c]))) / scale for c in cols}
        c = max(errs, key=errs.get)
        out[g] = (errs[c], c, scale)
    return out


# ==============================================================================================
# The references are distinct (so that agreeing with the right one means something)
# ==============================================================================================

def test_the_cases_give_different_trajectories(runs):
    d, tau, rtol = runs("fmpy", "default"), runs("fmpy", "tau3"), runs("fmpy", "tau3_solver_rtol")
    for r in (d, tau, rtol):
        assert len(r["time"]) == N_STEPS + 1 and r["time"][-1] == pytest.approx(STOP, abs=1e-12)
    assert max(e for e, _, _ in group_errors(tau, d).values()) > 0.1, "tau[3] = 5 N.m should matter"
    assert np.ptp(tau["phi[3]"]) > 0.1, "tau[3] should swing the hip"
    # the tolerance moves the trajectory far more than REL_TOL (observed 1.5e-6, in dxi), so
    # agreeing with the right reference checks that solver_rtol reached the FMU
    assert max(e for e, _, _ in group_errors(rtol, tau).values()) > 1e5 * REL_TOL


# ==============================================================================================
# ecos and libcosim against fmpy, and against their own communication points replayed
# ==============================================================================================

@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("importer", list(RUNNERS))
def test_importer_matches_fmpy(runs, importer, case):
    got, _ = runs(importer, case)
    ref = runs("fmpy", case)
    assert len(got["time"]) == len(ref["time"]) == N_STEPS + 1
    np.testing.assert_allclose(got["time"], ref["time"], rtol=0, atol=1e-12)
    bad = {g: v for g, v in group_errors(got, ref).items() if not v[0] < REL_TOL}
    assert not bad, "\n".join(
        f"{importer} vs fmpy ({case}): {c} differs by {e:.2e} relative to the {g} scale {s:.3g}"
        for g, (e, c, s) in bad.items())


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("importer", list(RUNNERS))
def test_importer_equals_its_communication_points_replayed_bit_for_bit(runs, replay, importer, case):
    got, points = runs(importer, case)
    assert len(points) == N_STEPS
    want = replay(case, points)
    diff = {c: float(np.max(np.abs(got[c] - want[c]))) for c in RECORDED
            if not np.array_equal(got[c], want[c])}
    assert not diff, (f"{importer} ({case}) differs from fmpy's FMU2Slave replaying its "
                      f"communication points: {sorted(diff.items(), key=lambda x: -x[1])[:6]}")
