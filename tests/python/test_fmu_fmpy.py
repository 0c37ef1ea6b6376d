"""Black-box tests of PassiveExo5.fmu (FMI 2.0, linux64; Co-Simulation here, Model Exchange in test_model_exchange.py) through fmpy and fmi-sim.

The FMU is built once per session by conftest.py (fixture ``fmu_path``). Run from the repository
root:  .venv/bin/python -m pytest -q tests/python

Facts about the tools these tests rely on (checked against fmpy 0.3.32 and fmi-sim 0.7.0):

* fmpy's ``FMU2Slave`` raises ``FMICallException`` (attribute ``status``) for any status above
  fmi2Warning, so a Discard from ``doStep`` arrives as ``FMICallException(status=2)``.
* fmpy's native logger proxy (``fmpy.logging.addLoggerProxy``, which expands the printf varargs)
  keeps ONE process-wide Python target: every ``addLoggerProxy`` call, also the one inside
  ``simulate_fmu(logger=...)``, redirects the log messages of every live instance. So this module
  installs one persistent hub (``HUB``) that records every message with its instance name, gives
  every instance a unique name, and re-installs the hub after each ``simulate_fmu(logger=...)``
  (whose temporary callback is freed when it returns).
* ``simulate_fmu(set_input_derivatives=True)`` cannot be used with this FMU: fmpy allocates room
  for exactly 9 input derivatives (``(value_type * 9)()`` in simulation.py), and PassiveExo5 has
  10 continuous inputs (ValueError "Can only assign sequence of same size"). Input derivatives are
  therefore tested with the low-level ``FMU2Slave.setRealInputDerivatives``.
"""

from __future__ import annotations

import math
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import zipfile
import xml.etree.ElementTree as ET
from ctypes import byref, c_void_p
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2DoStepStatus,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

# ----------------------------------------------------------------------------------------------
# Constants of the model interface (docs/MODEL.md §1, fmu-core/src/passive_exo5/mod.rs)
# ----------------------------------------------------------------------------------------------

STOP = 0.36
DT = 1e-3
FMI_OK, FMI_WARNING, FMI_DISCARD, FMI_ERROR = 0, 1, 2, 3


def names(prefix: str, n: int = 5) -> list[str]:
    return [f"{prefix}[{i}]" for i in range(1, n + 1)]


PHI, XI, DPHI, DXI = names("phi"), names("xi"), names("dphi"), names("dxi")
POSITIONS = PHI + XI
VELOCITIES = DPHI + DXI
STATES = POSITIONS + VELOCITIES
ACCELERATIONS = names("ddphi") + names("ddxi")
INPUTS = names("tau") + names("F")
ENERGIES = ["E_kin", "E_pot", "E_total"]
#: The works are integrated states (initial exact, start 0); the powers are their derivatives.
WORKS = ["W_in", "W_diss"]
POWERS = ["P_in", "P_diss"]
DRAWING = names("A_x", 6) + names("A_y", 6) + names("B_x") + names("B_y") + names("C_x") + names("C_y")
#: The human's effort (docs/MODEL.md §1.5): per-hinge outputs, three integrated states and their
#: rates.
EFFORT_OUTPUTS = names("P_human") + names("tau_spring") + names("P_spring")
EFFORT_STATES = ["W_human_pos", "W_human_neg", "J_tau2"]
EFFORT_RATES = ["P_human_pos", "P_human_neg", "tau_sq"]
OUTPUTS = (STATES + ACCELERATIONS + ENERGIES + WORKS + DRAWING + POWERS + EFFORT_OUTPUTS
           + EFFORT_STATES + EFFORT_RATES)

#: docs/MODEL.md: "Unit strings, exactly as they appear in modelDescription.xml".
MODEL_MD_UNITS = ["rad", "m", "rad/s", "m/s", "N.m", "N", "J", "kg", "kg.m2", "N/m", "N.s/m",
                  "N.m/rad", "N.m.s/rad", "m/s2", "s", "1", "W", "N2.m2", "N2.m2.s"]

#: SI exponents (kg, m, s, rad) every unit must decompose into.
BASE_UNITS = {
    "rad": (0, 0, 0, 1), "m": (0, 1, 0, 0), "rad/s": (0, 0, -1, 1), "rad/s2": (0, 0, -2, 1),
    "m/s": (0, 1, -1, 0), "m/s2": (0, 1, -2, 0), "N.m": (1, 2, -2, 0), "N": (1, 1, -2, 0),
    "J": (1, 2, -2, 0), "kg": (1, 0, 0, 0), "kg.m2": (1, 2, 0, 0), "N/m": (1, 0, -2, 0),
    "N.s/m": (1, 0, -1, 0), "N.m/rad": (1, 2, -2, -1), "N.m.s/rad": (1, 2, -1, -1),
    "s": (0, 0, 1, 0), "1": (0, 0, 0, 0), "W": (1, 2, -3, 0),
    "N2.m2": (2, 4, -4, 0), "N2.m2.s": (2, 4, -3, 0),
}

#: Unit of each FMU variable, by name.
EXPECTED_UNITS = {
    **{n: "rad" for n in PHI}, **{n: "m" for n in XI}, **{n: "rad/s" for n in DPHI},
    **{n: "m/s" for n in DXI}, **{n: "rad/s2" for n in names("ddphi")},
    **{n: "m/s2" for n in names("ddxi")}, **{n: "N.m" for n in names("tau")},
    **{n: "N" for n in names("F")}, **{n: "J" for n in ENERGIES + WORKS}, **{n: "W" for n in POWERS}, **{n: "m" for n in DRAWING},
    "g": "m/s2", "mass_factor": "1", **{n: "kg" for n in names("m")},
    **{n: "m" for n in names("l_part")}, **{n: "kg.m2" for n in names("I_part")},
    **{n: "m" for n in names("xi_rest")}, **{n: "N/m" for n in names("k_link")},
    **{n: "N.s/m" for n in names("b_link")}, **{n: "N.m/rad" for n in names("c_hinge")},
    **{n: "rad" for n in names("phi_rest")}, **{n: "N.m.s/rad" for n in names("d_hinge")},
    **{n: "W" for n in names("P_human") + names("P_spring") + ["P_human_pos", "P_human_neg"]},
    **{n: "N.m" for n in names("tau_spring")}, "W_human_pos": "J", "W_human_neg": "J",
    "J_tau2": "N2.m2.s", "tau_sq": "N2.m2",
}

#: docs/MODEL.md §1.4 parameter table defaults.
MODEL_MD_DEFAULTS = {
    "g": 9.81, "mass_factor": 1.5,
    **dict(zip(names("m"), [2.91, 8.93, 8.93, 2.91, 28.93])),
    **dict(zip(names("l_part"), [0.15, 0.20, 0.20, 0.15, 0.30])),
    **dict(zip(names("I_part"), [0.011, 0.060, 0.060, 0.011, 0.434])),
    **dict(zip(names("xi_rest"), [0.085, 0.077, 0.077, 0.085, 0.171])),
    **dict(zip(names("k_link"), [40000.0] * 5)), **dict(zip(names("b_link"), [0.0] * 5)),
    **dict(zip(names("c_hinge"), [100.0, 100.0, 15.0, 10.0, 0.0])),
    **dict(zip(names("phi_rest"), [math.radians(d) for d in (122.0, 17.0, -25.0, -68.0, 0.0)])),
    **dict(zip(names("d_hinge"), [0.0] * 5)),
}

#: A configuration away from the upright default (for derivative checks).
Q_TEST = [1.45, 0.30, -0.40, -0.50, 0.10, 0.081, 0.074, 0.079, 0.086, 0.168]
QD_TEST = [0.5, -1.0, 1.2, 2.0, -0.3, 0.05, -0.02, 0.03, 0.01, -0.04]


# ----------------------------------------------------------------------------------------------
# Logging: one persistent hub behind fmpy's (process-global) logger proxy
# ----------------------------------------------------------------------------------------------

@dataclass
class Record:
    instance: str
    status: int
    category: str
    message: str


class LogHub:
    """Receives every FMU log message of this process (see the module docstring)."""

    def __init__(self):
        self.records: list[Record] = []
        self.c_logger = fmi2CallbackLoggerTYPE(self)  # kept alive for the whole session
        self._structs = []

    def __call__(self, env, instance, status, category, message):
        try:
            self.records.append(Record(
                instance.decode("utf-8", "replace") if instance else "",
                int(status),
                category.decode("utf-8", "replace") if category else "",
                message.decode("utf-8", "replace") if message else ""))
        except Exception as e:  # never raise into the FMU
            self.records.append(Record("?", -1, "?", f"logger failed: {e!r}"))

    def callbacks(self) -> fmi2CallbackFunctions:
        """A callbacks struct whose logger goes (through the proxy) to this hub."""
        cb = fmi2CallbackFunctions()
        cb.logger = self.c_logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        # stepFinished and componentEnvironment stay NULL
        addLoggerProxy(byref(cb))  # also points the process-wide proxy target at this hub
        self._structs.append(cb)
        return cb

    def reinstall(self):
        self.callbacks()

    def mark(self) -> int:
        return len(self.records)

    def since(self, mark: int = 0, instance: str | None = None) -> list[Record]:
        return [r for r in self.records[mark:] if instance is None or r.instance == instance]


HUB = LogHub()
HUB.reinstall()
_instance_counter = 0


def unique_name(prefix="exo") -> str:
    global _instance_counter
    _instance_counter += 1
    return f"{prefix}{_instance_counter}"


def simulate(fmu_path, **kw):
    """fmpy.simulate_fmu as Co-Simulation; with logger=True the messages go to HUB (instance
    name = modelIdentifier) and the hub is re-installed afterwards."""
    use_logger = kw.pop("logger", False)
    kw.setdefault("fmi_type", "CoSimulation")
    try:
        if use_logger:
            kw["logger"] = HUB
        res = simulate_fmu(str(fmu_path), **kw)
    finally:
        if use_logger:
            HUB.reinstall()
    return {n: np.asarray(res[n]) for n in res.dtype.names}


# ----------------------------------------------------------------------------------------------
# A thin wrapper around FMU2Slave
# ----------------------------------------------------------------------------------------------

class Exo:
    """One PassiveExo5 instance through fmpy's low-level FMU2Slave."""

    def __init__(self, md, unzipdir, *, guid=None, name=None, logging_on=False):
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.name = unique_name() if name is None else name
        self.fmu = FMU2Slave(guid=md.guid if guid is None else guid, unzipDirectory=unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=self.name)
        self.freed = False
        self.mark0 = HUB.mark()
        try:
            self.fmu.instantiate(callbacks=HUB.callbacks(), loggingOn=logging_on)
        except Exception:
            self.fmu.freeLibrary()
            self.freed = True
            raise
        self.t = 0.0

    # --- helpers
    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def vrs(self, names_) -> list[int]:
        return [self.vr(n) for n in names_]

    def setup(self, tolerance=None, stop=STOP, values=None, exit=True):
        self.fmu.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=stop)
        self.fmu.enterInitializationMode()
        if values:
            self.set(values)
        if exit:
            self.fmu.exitInitializationMode()
        self.t = 0.0
        return self

    def set(self, values: dict):
        for name, x in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(x)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(x)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(x)])
            else:
                raise TypeError(name)

    def get(self, names_) -> np.ndarray:
        return np.array(self.fmu.getReal(self.vrs(names_)))

    def reals(self) -> np.ndarray:
        """Every Real variable (parameters, inputs, states, outputs)."""
        return np.array(self.fmu.getReal([v.valueReference for v in self.md.modelVariables
                                          if v.type == "Real"]))

    def step(self, h=DT):
        self.fmu.doStep(self.t, h)
        self.t += h

    def run(self, n, h=DT):
        for _ in range(n):
            self.step(h)

    def step_to(self, t_next):
        """One step to t_next as fmpy does it (h = t_next - t, so t + h == t_next exactly)."""
        h = t_next - self.t
        self.fmu.doStep(self.t, h)
        self.t += h
        assert self.t == t_next

    def time(self) -> float:
        return self.fmu.getRealStatus(fmi2LastSuccessfulTime)

    def log(self, mark=None) -> list[Record]:
        return HUB.since(self.mark0 if mark is None else mark, self.name)

    def free(self):
        if not self.freed:
            self.freed = True
            self.fmu.freeInstance()


def refused(call, *args, status=FMI_ERROR, expect=(), exo: Exo | None = None, mark=None):
    """Asserts that call(*args) raises FMICallException with `status` and, when `exo` is given,
    that a message with that status naming every string of `expect` was logged for it."""
    m = HUB.mark() if mark is None else mark
    with pytest.raises(FMICallException) as ei:
        call(*args)
    assert ei.value.status == status, f"{ei.value} (expected status {status})"
    if exo is not None:
        recs = [r for r in exo.log(m) if r.status == status]
        assert recs, f"no log message with status {status} for {exo.name}; got {exo.log(m)}"
        cat = {FMI_ERROR: "logStatusError", FMI_DISCARD: "logStatusDiscard"}[status]
        assert all(r.category == cat for r in recs), recs
        text = " | ".join(r.message for r in recs)
        for s in expect:
            assert s in text, f"{s!r} not in the logged reason: {text}"
        return text
    return None


# ----------------------------------------------------------------------------------------------
# Result comparison helpers
# ----------------------------------------------------------------------------------------------

def parse_csv(text: str) -> dict[str, np.ndarray]:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    header = [h.strip().strip('"') for h in lines[0].split(",")]
    rows = [[float(x) for x in ln.split(",")] for ln in lines[1:]]
    data = np.array(rows, dtype=float)
    assert data.shape[1] == len(header), "ragged CSV"
    return {h: data[:, k] for k, h in enumerate(header)}


def column_errors(a: dict, b: dict, cols, floor=0.0) -> dict[str, float]:
    """max |a-b| / max(max|b|, floor) per column."""
    out = {}
    for c in cols:
        assert len(a[c]) == len(b[c]), f"{c}: {len(a[c])} vs {len(b[c])} rows"
        scale = max(float(np.max(np.abs(b[c]))), floor)
        d = float(np.max(np.abs(a[c] - b[c])))
        out[c] = d / scale if scale > 0 else d
    return out


def worst(errs: dict[str, float]) -> tuple[str, float]:
    k = max(errs, key=errs.get)
    return k, errs[k]


def fnv1a(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def resign(body: bytes) -> bytes:
    """Appends a valid checksum (the layout of fmu-runtime/src/serialize.rs) to a state body."""
    return body + struct.pack("<Q", fnv1a(body))


# ----------------------------------------------------------------------------------------------
# Fixtures
# ----------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def md(fmu_path):
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="module")
def xml_root(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def unzipdir(fmu_path):
    d = extract(str(fmu_path))
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def new_exo(md, unzipdir):
    """Factory of Exo instances; frees them at the end of the test."""
    made: list[Exo] = []

    def make(**kw) -> Exo:
        e = Exo(md, unzipdir, **kw)
        made.append(e)
        return e

    yield make
    for e in made:
        e.free()


@pytest.fixture(scope="module")
def default_run(repo_root):
    """default_run(rtol=None) -> columns of `cargo run -p fmu-core --example default_run [rtol]`
    (fmu-core integrated directly, no FMI), cached per rtol."""
    cmd = ["cargo", "build", "--release", "-q", "-p", "fmu-core", "--example", "default_run"]
    res = subprocess.run(cmd, cwd=repo_root, capture_output=True, text=True, timeout=1800)
    if res.returncode != 0:
        pytest.fail(f"`{' '.join(cmd)}` failed:\n{res.stderr[-4000:]}")
    target = Path(os.environ.get("CARGO_TARGET_DIR", "target"))
    if not target.is_absolute():
        target = repo_root / target
    exe = target / "release" / "examples" / "default_run"
    assert exe.is_file(), f"{exe} not found after the build"
    cache = {}

    def run(rtol=None):
        if rtol not in cache:
            args = [str(exe)] + ([repr(float(rtol))] if rtol is not None else [])
            r = subprocess.run(args, capture_output=True, text=True, timeout=120)
            assert r.returncode == 0, f"{args} failed:\n{r.stderr[-4000:]}"
            cache[rtol] = parse_csv(r.stdout)
        return cache[rtol]

    return run


@pytest.fixture(scope="module")
def tight_reference(fmu_path):
    """The default experiment with Dormand-Prince at rtol 1e-12, atol 1e-15 (self-consistency
    against rtol 1e-11 / atol 1e-14 is about 2e-10)."""
    return simulate(fmu_path, relative_tolerance=1e-12,
                    start_values={"solver": 1, "solver_atol": 1e-15})


@pytest.fixture(scope="module")
def fmpy_default(fmu_path):
    return simulate(fmu_path)


def fmi_sim_exe() -> str:
    exe = shutil.which("fmi-sim") or str(Path.home() / ".cargo" / "bin" / "fmi-sim")
    if not Path(exe).is_file():
        pytest.fail("fmi-sim is not installed (neither on PATH nor in ~/.cargo/bin): "
                    "install it with `cargo install fmi-sim --version 0.7.0 --locked`")
    return exe


# ==============================================================================================
# 1. Validation and model description
# ==============================================================================================

def test_validate_fmu_api_finds_no_problems(fmu_path):
    problems = validate_fmu(str(fmu_path))
    assert problems == [], "fmpy.validation.validate_fmu:\n" + "\n".join(problems)


def test_fmpy_validate_cli_prints_no_problems(fmu_path):
    res = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu_path)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, f"fmpy validate exit code {res.returncode}:\n{res.stdout}{res.stderr}"
    assert "No problems found" in res.stdout, res.stdout + res.stderr


def test_fmu_archive_layout(fmu_path):
    with zipfile.ZipFile(fmu_path) as z:
        files = set(z.namelist())
    assert "modelDescription.xml" in files
    assert "binaries/linux64/PassiveExo5.so" in files
    assert not any("\\" in f or f.startswith("/") for f in files), files


def test_guid_format(md):
    assert re.fullmatch(r"\{[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}",
                        md.guid), md.guid
    assert md.fmiVersion == "2.0"
    assert md.modelName == "PassiveExo5"
    assert md.variableNamingConvention == "structured"


def test_guid_is_reproducible(repo_root, md, tmp_path):
    """The GUID is derived from the content: a second build gives the same one."""
    from conftest import build_fmus
    build_fmus(tmp_path)
    md2 = read_model_description(str(tmp_path / "PassiveExo5.fmu"))
    assert md2.guid == md.guid


def test_interface_capabilities(md):
    me = md.modelExchange
    assert me is not None and me.modelIdentifier == "PassiveExo5"
    assert me.needsCompletedIntegratorStep is False  # fmpy reads completedIntegratorStepNotNeeded="true" so
    assert me.canGetAndSetFMUstate is True and me.canSerializeFMUstate is True
    assert me.providesDirectionalDerivative is True
    assert me.needsExecutionTool is False and me.canBeInstantiatedOnlyOncePerProcess is False
    cs = md.coSimulation
    assert cs is not None and cs.modelIdentifier == "PassiveExo5"
    assert cs.canHandleVariableCommunicationStepSize is True
    assert cs.canGetAndSetFMUstate is True
    assert cs.canSerializeFMUstate is True
    assert cs.canInterpolateInputs is True
    assert int(cs.maxOutputDerivativeOrder) == 1
    assert cs.providesDirectionalDerivative is True
    assert cs.needsExecutionTool is False
    assert cs.canBeInstantiatedOnlyOncePerProcess is False


def test_default_experiment(md):
    de = md.defaultExperiment
    assert de is not None
    assert float(de.startTime) == 0.0
    assert float(de.stopTime) == STOP
    assert float(de.stepSize) == DT
    assert de.tolerance is not None and 0 < float(de.tolerance) < 1e-3


def test_units_of_model_md_are_defined_exactly(md):
    units = {u.name: u for u in md.unitDefinitions}
    missing = [u for u in MODEL_MD_UNITS if u not in units]
    assert not missing, f"units missing from UnitDefinitions: {missing} (have {sorted(units)})"
    for name, (kg, m, s, rad) in BASE_UNITS.items():
        if name not in units:
            continue
        b = units[name].baseUnit
        assert b is not None, name
        assert (b.kg, b.m, b.s, b.rad, b.A, b.K, b.mol, b.cd) == (kg, m, s, rad, 0, 0, 0, 0), name
        assert (float(b.factor), float(b.offset)) == (1.0, 0.0), name
    unknown = sorted(set(units) - set(BASE_UNITS))
    assert not unknown, f"unexpected units {unknown}"


def test_rad_has_display_unit_deg(md):
    rad = next(u for u in md.unitDefinitions if u.name == "rad")
    deg = [d for d in rad.displayUnits if d.name == "deg"]
    assert len(deg) == 1, rad.displayUnits
    assert float(deg[0].factor) == pytest.approx(180 / math.pi, rel=1e-15)
    assert float(deg[0].offset) == 0.0
    for v in md.modelVariables:
        if v.unit == "rad" and v.displayUnit is not None:
            assert v.displayUnit == "deg", v.name


def test_every_variable_has_its_unit(md):
    by_name = {v.name: v for v in md.modelVariables}
    for name, unit in EXPECTED_UNITS.items():
        v = by_name.get(name)
        assert v is not None, f"variable {name} is missing"
        u = v.unit if v.unit is not None else (v.declaredType.unit if v.declaredType else None)
        assert u == unit, f"{name}: unit {u!r}, expected {unit!r}"


def test_variable_table(md):
    by_name = {v.name: v for v in md.modelVariables}
    assert len(by_name) == len(md.modelVariables), "duplicate names"
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(set(vrs)) == len(vrs), "duplicate value references"
    for n in INPUTS:
        v = by_name[n]
        assert (v.type, v.causality, v.variability) == ("Real", "input", "continuous"), n
        assert float(v.start) == 0.0, n
    starts = dict(zip(STATES, [math.pi / 2, 0, 0, 0, 0, 0.085, 0.077, 0.077, 0.085, 0.171]
                      + [0.0] * 10))
    for n in STATES:
        v = by_name[n]
        # xi is replaced by the static equilibrium when init_equilibrium is on
        initial = "approx" if n.startswith("xi[") else "exact"
        assert (v.type, v.causality, v.variability, v.initial) == \
            ("Real", "output", "continuous", initial), n
        assert float(v.start) == pytest.approx(starts[n], abs=1e-15), n
    for n in ACCELERATIONS + ENERGIES + DRAWING + POWERS + EFFORT_OUTPUTS + EFFORT_RATES:
        v = by_name[n]
        assert (v.causality, v.variability, v.initial) == ("output", "continuous", "calculated"), n
        assert v.start is None, n
    for n in WORKS + EFFORT_STATES:
        v = by_name[n]
        assert (v.type, v.causality, v.variability, v.initial) == ("Real", "output", "continuous", "exact"), n
        assert float(v.start) == 0.0, n
    for n, x in MODEL_MD_DEFAULTS.items():
        v = by_name[n]
        assert (v.type, v.causality, v.variability, v.initial) == \
            ("Real", "parameter", "fixed", "exact"), n
        assert float(v.start) == pytest.approx(x, rel=1e-15), n
    # the README's variable table: types and defaults of the solver settings
    parse = {"Real": float, "Integer": int, "Boolean": lambda x: {"true": True, "false": False}[x]}
    for n, ty, start in [("solver_rtol", "Real", 1e-6), ("solver_atol", "Real", 0.0),
                         ("solver_max_step", "Real", 0.01), ("solver", "Integer", 0),
                         ("solver_max_steps", "Integer", 10000),
                         ("init_equilibrium", "Boolean", False)]:
        v = by_name[n]
        assert (v.type, v.causality, v.variability) == (ty, "parameter", "fixed"), n
        assert parse[ty](v.start) == start, f"{n}: start {v.start!r}, the README says {start}"
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == OUTPUTS


def test_model_structure_indices_are_one_based_positions(md, xml_root):
    mv = xml_root.find("ModelVariables").findall("ScalarVariable")
    name_at = {k + 1: sv.get("name") for k, sv in enumerate(mv)}  # 1-based index -> name
    index_of = {n: k for k, n in name_at.items()}
    real = {sv.get("name"): sv.find("Real") for sv in mv}
    ms = xml_root.find("ModelStructure")

    # derivative= attributes: dphi[i] -> phi[i], dxi -> xi, ddphi -> dphi, ddxi -> dxi
    pairs = list(zip(DPHI + DXI + names("ddphi") + names("ddxi"), PHI + XI + DPHI + DXI))
    for der, state in pairs:
        assert real[der].get("derivative") == str(index_of[state]), \
            f"{der} derivative={real[der].get('derivative')}, expected {index_of[state]} ({state})"
    by_name = {v.name: v for v in md.modelVariables}
    for der, state in pairs:
        assert by_name[der].derivative is not None and by_name[der].derivative.name == state

    # Derivatives/Unknown: the derivatives of the 22 states (the works' are the powers), by
    # 1-based index
    ders = [name_at[int(u.get("index"))] for u in ms.find("Derivatives").findall("Unknown")]
    assert ders == DPHI + DXI + ACCELERATIONS + POWERS + EFFORT_RATES, ders
    for rate, state in zip(EFFORT_RATES, EFFORT_STATES):
        assert real[rate].get("derivative") == str(index_of[state]), rate
    assert real["P_in"].get("derivative") == str(index_of["W_in"])
    assert real["P_diss"].get("derivative") == str(index_of["W_diss"])
    first = ms.find("Derivatives").find("Unknown")
    assert name_at[int(first.get("index"))] == "dphi[1]"
    assert name_at[int(real["dphi[1]"].get("derivative"))] == "phi[1]"

    # Outputs/Unknown: exactly the outputs, in order
    outs = ms.find("Outputs").findall("Unknown")
    assert [name_at[int(u.get("index"))] for u in outs] == OUTPUTS

    def deps(name):
        u = next(u for u in outs if name_at[int(u.get("index"))] == name)
        d = u.get("dependencies")
        kinds = (u.get("dependenciesKind") or "").split()
        listed = [name_at[int(k)] for k in d.split()] if d is not None else None
        if listed is not None:
            assert len(kinds) == len(listed), name
        return listed

    assert deps("ddphi[1]") == INPUTS + STATES
    assert deps("ddxi[5]") == INPUTS + STATES
    assert deps("E_kin") == STATES
    assert deps("E_pot") == POSITIONS
    assert deps("A_x[3]") == POSITIONS
    assert deps("W_in") == ["W_in"] and deps("W_diss") == ["W_diss"]
    assert deps("P_in") == INPUTS + VELOCITIES and deps("P_diss") == VELOCITIES
    assert deps("P_human[2]") == names("tau") + DPHI and deps("P_human_neg") == names("tau") + DPHI
    assert deps("tau_spring[3]") == PHI and deps("P_spring[1]") == PHI + DPHI
    assert deps("tau_sq") == names("tau")
    assert all(deps(n) == [n] for n in EFFORT_STATES)

    # InitialUnknowns: the states initialization may replace, then the calculated outputs; xi
    # after initialization depends on the knowns of the static equilibrium.
    unknowns = ms.find("InitialUnknowns").findall("Unknown")
    init = [name_at[int(u.get("index"))] for u in unknowns]
    assert init == XI + ACCELERATIONS + ENERGIES + DRAWING + POWERS + EFFORT_OUTPUTS + EFFORT_RATES
    def init_deps(k):
        return sorted(name_at[int(i)] for i in unknowns[k].get("dependencies").split())
    # xi[1] carries the whole body above the stance shin's spring; xi[4] the swing shin's lower part
    assert init_deps(0) == sorted(["init_equilibrium", "g", "mass_factor"] + names("m")
                                  + ["xi_rest[1]", "k_link[1]", "F[1]", "phi[1]"])
    assert init_deps(3) == sorted(["init_equilibrium", "g", "mass_factor", "m[4]", "xi_rest[4]",
                                   "k_link[4]", "F[4]", "phi[1]", "phi[2]", "phi[3]", "phi[4]"])


# ==============================================================================================
# 2. fmpy.simulate_fmu against fmu-core integrated directly
# ==============================================================================================

def test_simulate_matches_fmu_core_bit_for_bit(fmpy_default, default_run):
    """fmpy's default experiment equals fmu-core's own integration (default_run) exactly.

    fmpy's step sizes vary in the last bits (h = (n+1)*dt - t), but t + h == (n+1)*dt exactly
    (Sterbenz: the subtraction of two numbers within a factor 2 is exact), so the FMU integrates
    to the same points as default_run (t = i*dt), with the same code: no tolerance is needed."""
    ref = default_run()
    r = fmpy_default
    assert len(r["time"]) == len(ref["time"]) == round(STOP / DT) + 1
    np.testing.assert_array_equal(r["time"], ref["time"])
    cols = [c for c in ref if c != "time"]
    assert set(cols) == set(OUTPUTS), set(cols) ^ set(OUTPUTS)
    errs = column_errors(r, ref, cols)
    bad = {c: e for c, e in errs.items() if e != 0.0}
    assert not bad, f"FMU (fmpy) differs from default_run: {sorted(bad.items(), key=lambda x: -x[1])[:8]}"


def test_default_experiment_conserves_energy(fmpy_default):
    E = fmpy_default["E_total"]
    drift = float(np.max(np.abs(E - E[0])) / abs(E[0]))
    assert drift < 1e-7, f"relative E_total drift {drift:.3e} at the default tolerance"
    assert np.ptp(fmpy_default["E_kin"]) > 1.0, "the springs should ring (E_kin varies)"
    assert np.all(fmpy_default["W_in"] == 0.0) and np.all(fmpy_default["W_diss"] == 0.0)


def test_tight_tolerance_conserves_energy_better(fmu_path, fmpy_default):
    r = simulate(fmu_path, relative_tolerance=1e-10)
    E = r["E_total"]
    drift = float(np.max(np.abs(E - E[0])) / abs(E[0]))
    E0 = fmpy_default["E_total"]
    drift_default = float(np.max(np.abs(E0 - E0[0])) / abs(E0[0]))
    assert drift < 1e-10, f"relative E_total drift {drift:.3e} at relative_tolerance=1e-10"
    assert drift < 1e-2 * drift_default


def test_energy_balance_with_inputs_and_damping(fmu_path):
    """E_total(t) - E_total(0) = W_in - W_diss with damping and constant inputs."""
    sv = {"d_hinge[1]": 2.0, "d_hinge[3]": 1.0, "b_link[1]": 150.0, "b_link[5]": 80.0,
          "tau[1]": 5.0, "tau[3]": -3.0, "F[5]": -60.0, "F[2]": 20.0}
    r = simulate(fmu_path, relative_tolerance=1e-9, start_values=sv)
    E, Win, Wd = r["E_total"], r["W_in"], r["W_diss"]
    scale = max(np.max(np.abs(Win)), np.max(np.abs(Wd)), np.ptp(r["E_kin"]))
    assert np.max(np.abs(Win)) > 0.1 and np.max(Wd) > 0.1, "inputs and damping must do work"
    assert np.all(np.diff(Wd) >= -1e-12 * scale), "W_diss must not decrease"
    err = float(np.max(np.abs((E - E[0]) - (Win - Wd))) / scale)
    assert err < 1e-7, f"energy balance error {err:.3e}"


@pytest.mark.parametrize("rtol", [1e-9, 1e-5])
def test_setup_experiment_tolerance_is_used(fmu_path, default_run, rtol):
    """relative_tolerance reaches the integrator: the FMU equals fmu-core run with that rtol
    (and not the default one), and it replaces the solver_rtol parameter."""
    ref = default_run(rtol)
    r = simulate(fmu_path, relative_tolerance=rtol)
    errs = column_errors(r, ref, STATES + ["E_total"])
    assert max(errs.values()) == 0.0, worst(errs)
    other = default_run()
    assert max(column_errors(r, other, XI).values()) > 0, "the tolerance made no difference"
    r2 = simulate(fmu_path, relative_tolerance=rtol, start_values={"solver_rtol": 1e-3})
    assert max(column_errors(r2, ref, STATES).values()) == 0.0, \
        "solver_rtol must be replaced by the fmi2SetupExperiment tolerance"


def test_solver_rtol_is_used_without_setup_tolerance(new_exo, default_run):
    """With toleranceDefined = false the solver_rtol parameter sets the tolerance."""
    ref = default_run(1e-9)
    e = new_exo().setup(tolerance=None, values={"solver_rtol": 1e-9})
    rows = [e.get(STATES)]
    for n in range(1, 101):
        e.step_to(n * DT)
        rows.append(e.get(STATES))
    rows = np.array(rows)
    want = np.array([ref[c][:101] for c in STATES]).T
    np.testing.assert_array_equal(rows, want)


def test_tighter_tolerance_is_closer_to_tight_reference(fmu_path, tight_reference):
    """The link lengths and their rates, the fastest states, come closer to the reference as the
    tolerance tightens. From 1e-4 to 1e-6 only a little: at 1e-4 the 1 ms communication grid, not
    the tolerance, sets the steps (one per communication step), and at 1e-6 the tolerance starts
    to bind."""
    errs = {}
    for tol in [1e-4, 1e-6, 1e-8]:
        r = simulate(fmu_path, relative_tolerance=tol)
        errs[tol] = worst(column_errors(r, tight_reference, XI + DXI))[1]
    assert errs[1e-6] < errs[1e-4], errs
    assert errs[1e-8] < 1e-2 * errs[1e-6], errs
    assert errs[1e-8] < 1e-6, errs


@pytest.mark.parametrize("solver,name", [(1, "Dormand-Prince 5(4)"), (2, "Bogacki-Shampine 3(2)"),
                                         (3, "RK4"), (4, "Runge-Kutta-Nystrom 3(2)"),
                                         (5, "Kutta-Nystrom 3(2)"), (6, "TR-BDF2")])
def test_every_solver_choice_runs_and_agrees_with_the_tight_reference(fmu_path, tight_reference,
                                                                       solver, name):
    """Each value of the `solver` parameter integrates the default experiment to within its
    accuracy of the tight reference, and the solver log names the method that ran."""
    mark = HUB.mark()
    r = simulate(fmu_path, relative_tolerance=1e-8, debug_logging=True, logger=True,
                 start_values={"solver": solver, "solver_atol": 1e-8, "solver_max_step": 1e-4})
    text = " | ".join(m.message for m in HUB.since(mark, "PassiveExo5") if m.category == "logSolver")
    assert name in text, text
    if solver == 5:  # "Kutta-Nystrom 3(2)" is also the end of the other pair's name
        assert "Runge-Kutta-Nystrom" not in text, text
    col, err = worst(column_errors(r, tight_reference, PHI + XI))
    # TR-BDF2 is second order and its step control lets more through at this tolerance: 2.2e-6 rad
    # observed on the default experiment, where the preloaded default springs fold the model from
    # upright (the explicit methods stay below 1e-8).
    assert err < (1e-5 if solver == 6 else 1e-6), (solver, col, err)
    assert err > 0.0, "a different method must not give the reference's bits"


# ==============================================================================================
# 3. Low-level API: refusals leave the instance untouched
# ==============================================================================================

NAN, INF = float("nan"), float("inf")


def _wrong_state_pointer(e):
    e.fmu.setFMUstate(c_void_p(0x1234560))


REFUSALS = [
    ("setReal NaN input", lambda e: e.fmu.setReal([e.vr("tau[1]")], [NAN]), ["tau[1]", "NaN"]),
    ("setReal +Inf input", lambda e: e.fmu.setReal([e.vr("F[2]")], [INF]), ["F[2]", "inf"]),
    ("setReal -Inf input", lambda e: e.fmu.setReal([e.vr("tau[3]")], [-INF]), ["tau[3]"]),
    ("setReal batch with one NaN is atomic",
     lambda e: e.fmu.setReal(e.vrs(["tau[1]", "tau[2]"]), [5.0, NAN]), ["tau[2]"]),
    ("setReal unknown vr", lambda e: e.fmu.setReal([100000], [1.0]),
     ["unknown value reference 100000"]),
    ("getReal unknown vr", lambda e: e.fmu.getReal([100000]), ["unknown value reference 100000"]),
    ("setReal fixed parameter", lambda e: e.fmu.setReal([e.vr("g")], [1.0]), ["g", "fixed parameter"]),
    ("setReal fixed parameter k_link", lambda e: e.fmu.setReal([e.vr("k_link[2]")], [1.0]),
     ["k_link[2]"]),
    ("setInteger fixed parameter", lambda e: e.fmu.setInteger([e.vr("solver_max_steps")], [5]),
     ["solver_max_steps"]),
    ("setBoolean fixed parameter", lambda e: e.fmu.setBoolean([e.vr("init_equilibrium")], [True]),
     ["init_equilibrium"]),
    ("setReal state", lambda e: e.fmu.setReal([e.vr("phi[1]")], [1.0]), ["phi[1]"]),
    ("setReal calculated output", lambda e: e.fmu.setReal([e.vr("E_total")], [1.0]), ["E_total"]),
    ("setInteger on a Real", lambda e: e.fmu.setInteger([e.vr("tau[1]")], [1]), ["tau[1]"]),
    ("getInteger on a Real", lambda e: e.fmu.getInteger([e.vr("phi[1]")]), ["phi[1]"]),
    ("doStep h=0", lambda e: e.fmu.doStep(e.t, 0.0), ["communicationStepSize"]),
    ("doStep h<0", lambda e: e.fmu.doStep(e.t, -DT), ["communicationStepSize"]),
    ("doStep h=NaN", lambda e: e.fmu.doStep(e.t, NAN), ["communicationStepSize"]),
    ("doStep h=Inf", lambda e: e.fmu.doStep(e.t, INF), ["communicationStepSize"]),
    ("doStep point ahead", lambda e: e.fmu.doStep(e.t + 1e-6, DT), ["currentCommunicationPoint"]),
    ("doStep point behind", lambda e: e.fmu.doStep(e.t - DT, DT), ["currentCommunicationPoint"]),
    ("doStep point NaN", lambda e: e.fmu.doStep(NAN, DT), ["currentCommunicationPoint"]),
    ("doStep past stopTime", lambda e: e.fmu.doStep(e.t, STOP - e.t + 1e-3), ["stopTime"]),
    ("doStep slightly past stopTime", lambda e: e.fmu.doStep(e.t, STOP - e.t + 1e-7), ["stopTime"]),
    ("setRealInputDerivatives order 0",
     lambda e: e.fmu.setRealInputDerivatives([e.vr("tau[1]")], [0], [1.0]), ["order 0"]),
    ("setRealInputDerivatives on a state",
     lambda e: e.fmu.setRealInputDerivatives([e.vr("phi[1]")], [1], [1.0]), ["phi[1]"]),
    ("setRealInputDerivatives NaN",
     lambda e: e.fmu.setRealInputDerivatives([e.vr("F[1]")], [1], [NAN]), ["F[1]"]),
    ("getRealOutputDerivatives order 2",
     lambda e: e.fmu.getRealOutputDerivatives([e.vr("phi[1]")], [2]), ["order 2"]),
    ("getRealOutputDerivatives of an input",
     lambda e: e.fmu.getRealOutputDerivatives([e.vr("tau[1]")], [1]), ["tau[1]"]),
    ("getDirectionalDerivative unknown is an input",
     lambda e: e.fmu.getDirectionalDerivative([e.vr("tau[1]")], [e.vr("tau[2]")], [1.0]), ["tau[1]"]),
    ("getDirectionalDerivative known is a parameter",
     lambda e: e.fmu.getDirectionalDerivative([e.vr("ddphi[1]")], [e.vr("g")], [1.0]), ["g"]),
    ("setDebugLogging unknown category", lambda e: e.fmu.setDebugLogging(True, ["logNope"]),
     ["logNope"]),
    ("setFMUstate foreign pointer", _wrong_state_pointer, ["fmi2SetFMUstate"]),
    ("deserialize garbage", lambda e: e.fmu.deSerializeFMUstate(b"garbage" * 40),
     ["fmi2DeSerializeFMUstate"]),
    ("enterInitializationMode again", lambda e: e.fmu.enterInitializationMode(), ["StepComplete"]),
    ("exitInitializationMode again", lambda e: e.fmu.exitInitializationMode(), ["StepComplete"]),
    ("setupExperiment after init", lambda e: e.fmu.setupExperiment(None, 0.0, 1.0), ["StepComplete"]),
    ("cancelStep", lambda e: e.fmu.cancelStep(), ["fmi2CancelStep"]),
]


@pytest.mark.parametrize("what,call,expect", REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusal_is_logged_and_changes_nothing(new_exo, what, call, expect):
    e = new_exo().setup()
    untouched = new_exo().setup()
    e.run(10)
    untouched.run(10)
    text = refused(call, e, exo=e, expect=expect)
    assert text, what
    assert e.time() == untouched.time()
    assert e.fmu.getBooleanStatus(fmi2Terminated) is False
    e.step()
    untouched.step()
    np.testing.assert_array_equal(e.reals(), untouched.reals(), err_msg=f"after refusal: {what}")


def test_wrong_guid_makes_instantiate_fail_with_a_reason(md, unzipdir):
    name = unique_name("badguid")
    mark = HUB.mark()
    bad = "{00000000-0000-0000-0000-000000000000}"
    with pytest.raises(Exception, match="Failed to instantiate"):
        Exo(md, unzipdir, guid=bad, name=name)
    recs = HUB.since(mark, name)
    assert recs and all(r.status == FMI_ERROR and r.category == "logStatusError" for r in recs), recs
    assert bad in recs[0].message and "GUID" in recs[0].message, recs[0].message


def test_model_exchange_instantiates_and_a_co_simulation_call_on_it_is_refused(md, unzipdir):
    """The same library serves Model Exchange (tests/python/test_model_exchange.py runs it); a
    Co-Simulation function on such an instance is fmi2Error with the reason."""
    name = unique_name("me")
    mark = HUB.mark()
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName=name)
    try:
        fmu.instantiate(callbacks=HUB.callbacks())
        import ctypes
        do_step = fmu.dll.fmi2DoStep
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        do_step.restype = ctypes.c_int
        status = do_step(fmu.component, 0.0, 1e-3, 1)
        fmu.freeInstance()
    finally:
        fmu.freeLibrary()
    assert status == FMI_ERROR
    recs = HUB.since(mark, name)
    assert recs and recs[-1].status == FMI_ERROR, recs
    assert "Co-Simulation function" in recs[-1].message, recs[-1].message


def test_empty_instance_name_is_refused(md, unzipdir):
    mark = HUB.mark()
    with pytest.raises(Exception, match="Failed to instantiate"):
        Exo(md, unzipdir, name="")
    assert any("instanceName" in r.message and r.status == FMI_ERROR for r in HUB.since(mark)), \
        HUB.since(mark)


def test_calls_in_the_wrong_state_are_refused(new_exo):
    e = new_exo()
    refused(e.fmu.doStep, 0.0, DT, exo=e, expect=["not allowed in state Instantiated"])
    refused(e.fmu.getReal, [e.vr("phi[1]")], exo=e, expect=["Instantiated"])
    refused(e.fmu.exitInitializationMode, exo=e, expect=["Instantiated"])
    e.setup(exit=False)
    refused(e.fmu.doStep, 0.0, DT, exo=e, expect=["InitializationMode"])
    e.fmu.exitInitializationMode()
    e.step()
    phi1 = e.get(["phi[1]"])[0]
    e.fmu.terminate()
    refused(e.fmu.doStep, e.t, DT, exo=e, expect=["Terminated"])
    refused(e.fmu.setReal, [e.vr("tau[1]")], [1.0], exo=e, expect=["Terminated"])
    assert e.get(["phi[1]"])[0] == phi1  # getters stay allowed, and give the last state


def test_parameters_can_be_set_before_exit_initialization(new_exo):
    upright = dict(zip(names("phi_rest"), [math.pi / 2, 0.0, 0.0, 0.0, 0.0]))
    e = new_exo().setup(values={"g": 0.0, "k_link[1]": 1e4, "solver": 1, "init_equilibrium": False, **upright})
    assert e.get(["g", "k_link[1]", "phi_rest[1]"]).tolist() == [0.0, 1e4, math.pi / 2]
    e.run(20)
    assert e.get(["dxi[1]"])[0] == 0.0, "without gravity, springs relaxed, the upright pose at rest stays at rest"
    assert e.get(["dphi[1]"])[0] == 0.0


def test_status_kinds_the_slave_cannot_answer_are_discard(new_exo):
    """FMI 2.0.4 section 4.2.3: a status the slave cannot return is fmi2Discard."""
    e = new_exo().setup()
    e.run(3)
    refused(e.fmu.getRealStatus, fmi2DoStepStatus, status=FMI_DISCARD, exo=e,
            expect=["fmi2GetRealStatus", "cannot be answered"])
    refused(e.fmu.getBooleanStatus, fmi2LastSuccessfulTime, status=FMI_DISCARD, exo=e,
            expect=["fmi2GetBooleanStatus"])
    assert e.fmu.getBooleanStatus(fmi2Terminated) is False
    e.step()


def test_invalid_parameter_refused_at_initialization(new_exo):
    e = new_exo().setup(exit=False)
    refused(e.fmu.setReal, [e.vr("m[1]")], [-1.0], exo=e, expect=["m[1]"])  # min="0"
    refused(e.fmu.setInteger, [e.vr("solver")], [7], exo=e, expect=["solver", "maximum 6"])
    # solver_rtol = 0 passes its min="0" but is not a usable tolerance
    e.set({"solver_rtol": 0.0})
    refused(e.fmu.exitInitializationMode, exo=e, expect=["solver_rtol"])


def test_last_step_ending_at_stop_time_plus_rounding_is_accepted(new_exo):
    stop = 0.005
    e = new_exo().setup(stop=stop)
    e.run(4)
    h = (stop - e.t) + 5e-10  # within 1e-9 * max(1, |stop|)
    e.fmu.doStep(e.t, h)
    assert e.time() == stop, "the step must end exactly at stopTime"
    refused(e.fmu.doStep, stop, DT, exo=e, expect=["stopTime"])
    f = new_exo().setup(stop=stop)
    f.run(4)
    refused(f.fmu.doStep, f.t, (stop - f.t) + 1e-8, exo=f, expect=["stopTime"])
    f.fmu.doStep(f.t, stop - f.t)
    assert f.time() == stop
    np.testing.assert_array_equal(e.reals(), f.reals())


def test_communication_point_drift_of_a_few_ulps_is_accepted(new_exo):
    """fmi-sim passes t = n*h, which differs from the FMU's t + h in the last bits."""
    e = new_exo().setup()
    for n in range(1, 50):
        e.fmu.doStep((n - 1) * DT * (1 + 1e-13), DT)
    assert e.time() == pytest.approx(49 * DT, rel=1e-12)


def test_communication_point_bound_is_1e_9(new_exo):
    """The bound GUARANTEES.md states: a communication point within 1e-9 * max(1, |t|) of the FMU's
    time is taken as that time, one further off is refused."""
    e = new_exo().setup()
    e.run(10)
    refused(e.fmu.doStep, e.t + 2e-9, DT, exo=e, expect=["currentCommunicationPoint"])
    refused(e.fmu.doStep, e.t - 2e-9, DT, exo=e, expect=["currentCommunicationPoint"])
    e.fmu.doStep(e.t + 5e-10, DT)
    assert e.time() == pytest.approx(e.t + 5e-10 + DT, abs=1e-15)


# ==============================================================================================
# 4. Discard
# ==============================================================================================

def test_discard_when_the_integrator_needs_too_many_steps(new_exo):
    e = new_exo().setup(tolerance=1e-12, values={"solver_max_steps": 1, "solver_atol": 1e-14})
    start = e.get(STATES)
    text = refused(e.fmu.doStep, 0.0, DT, status=FMI_DISCARD, exo=e,
                   expect=["maximum number of steps"])
    assert "fmi2GetRealStatus(fmi2LastSuccessfulTime)" in text
    # A spent step budget is recoverable (restore a state, take shorter steps): the slave does
    # not ask to terminate.
    assert e.fmu.getBooleanStatus(fmi2Terminated) is False
    assert "fmi2Terminated is false" in text
    lst = e.time()
    assert 0.0 <= lst < DT, lst
    if lst == 0.0:
        np.testing.assert_array_equal(e.get(STATES), start)
    refused(e.fmu.doStep, lst, DT, exo=e, expect=["StepFailed"])
    refused(e.fmu.setReal, [e.vr("tau[1]")], [1.0], exo=e, expect=["StepFailed"])
    e.fmu.terminate()


def test_discard_then_restore_a_saved_state_and_go_on(new_exo):
    """A huge compressive force collapses the stance shin spring within one step: Discard,
    Terminated, a reason; restoring the state saved before brings the instance back."""
    e = new_exo().setup()
    untouched = new_exo().setup()
    e.run(10)
    untouched.run(10)
    saved = e.fmu.getFMUstate()
    t_before = e.t
    e.set({"F[1]": -1e7})
    refused(e.fmu.doStep, t_before, DT, status=FMI_DISCARD, exo=e, expect=["xi[1]"])
    assert e.fmu.getBooleanStatus(fmi2Terminated) is True
    lst = e.time()
    assert t_before <= lst < t_before + DT, (t_before, lst)
    assert e.get(["xi[1]"])[0] > 0.0, "the state is kept at the last physical one"
    refused(e.fmu.doStep, lst, DT, exo=e, expect=["StepFailed"])

    e.fmu.setFMUstate(saved)
    assert e.fmu.getBooleanStatus(fmi2Terminated) is False
    assert e.time() == t_before
    np.testing.assert_array_equal(e.reals(), untouched.reals())
    e.set({"F[1]": 0.0})
    e.t = t_before
    e.step()
    untouched.step()
    np.testing.assert_array_equal(e.reals(), untouched.reals())
    e.fmu.freeFMUstate(saved)


def test_outputs_after_discard_belong_to_the_last_successful_time(new_exo):
    """After a Discard the states are those at fmi2LastSuccessfulTime; the calculated outputs
    (accelerations, energies, points) must belong to the same instant, since importers (fmpy,
    fmi-sim) record a row at that time."""
    e = new_exo().setup()
    e.run(10)
    e.set({"F[1]": -1e7})
    refused(e.fmu.doStep, e.t, DT, status=FMI_DISCARD)
    states = e.get(STATES)
    outs = ACCELERATIONS + ["E_kin", "E_pot", "E_total"] + DRAWING
    reported = e.get(outs)
    fresh = new_exo().setup(exit=False, values={**dict(zip(STATES, states)), "F[1]": -1e7})
    expected = fresh.get(outs)
    errs = {n: abs(a - b) / max(abs(b), 1e-9) for n, a, b in zip(outs, reported, expected)}
    bad = {n: x for n, x in errs.items() if x > 1e-9}
    assert not bad, ("after fmi2Discard the outputs are not those of the states at "
                     f"fmi2LastSuccessfulTime = {e.time()}: {sorted(bad.items(), key=lambda x: -x[1])[:6]}")


def test_simulate_fmu_ends_cleanly_on_a_discard_the_model_cannot_go_on_from(fmu_path):
    """A collapsing link spring: fmi2Terminated is true, so fmpy records the last successful
    time and stops."""
    mark = HUB.mark()
    r = simulate(fmu_path, timeout=30, logger=True, start_values={"F[1]": -1e7})
    assert r["time"][-1] < 0.36, r["time"][-5:]
    assert any(x.status == FMI_DISCARD and "fmi2Terminated is true" in x.message
               for x in HUB.since(mark, "PassiveExo5"))


def test_simulate_fmu_reports_a_recoverable_discard(fmu_path):
    """A spent step budget: fmi2Terminated is false, so fmpy (which does not restore states)
    calls fmi2DoStep again, which the state machine refuses; the user sees why in the log."""
    mark = HUB.mark()
    with pytest.raises(FMICallException):
        simulate(fmu_path, relative_tolerance=1e-12, timeout=30, logger=True,
                 start_values={"solver_max_steps": 1, "solver_atol": 1e-14})
    log = HUB.since(mark, "PassiveExo5")
    assert any(x.status == FMI_DISCARD and "maximum number of steps" in x.message for x in log)
    assert any(x.status == FMI_ERROR and "StepFailed" in x.message for x in log)


# ==============================================================================================
# 5. FMU states
# ==============================================================================================

def _record(e: Exo, n: int) -> np.ndarray:
    rows = []
    for _ in range(n):
        e.step()
        rows.append(e.reals())
    return np.array(rows)


def test_get_set_fmu_state_round_trip(new_exo):
    e = new_exo().setup()
    e.set({"tau[2]": 3.0, "F[5]": -40.0})
    e.run(100)
    saved, t_saved = e.fmu.getFMUstate(), e.t
    first = _record(e, 100)
    e.fmu.setFMUstate(saved)
    assert e.time() == t_saved
    e.t = t_saved
    np.testing.assert_array_equal(_record(e, 100), first)
    e.fmu.setFMUstate(saved)  # a state can be restored more than once
    e.t = t_saved
    np.testing.assert_array_equal(_record(e, 100), first)
    e.fmu.freeFMUstate(saved)


def test_serialize_deserialize_round_trip(new_exo):
    e = new_exo().setup()
    e.set({"tau[2]": 3.0, "F[5]": -40.0})
    e.run(100)
    saved, t_saved = e.fmu.getFMUstate(), e.t
    blob = e.fmu.serializeFMUstate(saved)
    assert isinstance(blob, bytes) and len(blob) > 100
    first = _record(e, 100)
    # the same instance
    st = e.fmu.deSerializeFMUstate(blob)
    e.fmu.setFMUstate(st)
    e.t = t_saved
    np.testing.assert_array_equal(_record(e, 100), first)
    assert e.fmu.serializeFMUstate(st) == blob, "serialization is deterministic"
    # a fresh instance
    f = new_exo().setup()
    st2 = f.fmu.deSerializeFMUstate(blob)
    f.fmu.setFMUstate(st2)
    assert f.time() == t_saved
    f.t = t_saved
    np.testing.assert_array_equal(_record(f, 100), first)


def _state_layout(blob: bytes):
    glen = struct.unpack_from("<I", blob, 12)[0]
    off_state = 16 + glen
    off_time = off_state + 2
    off_n = off_time + 40  # time, start time, stop time, tolerance, start of the ramp's step
    n = struct.unpack_from("<I", blob, off_n)[0]
    off_nm = off_n + 4 + 16 * n
    return glen, off_state, off_time, off_n, n, off_nm


def _bad_buffers(blob: bytes):
    body = blob[:-8]
    glen, off_state, off_time, off_n, n, off_nm = _state_layout(blob)
    rng = random.Random(20240611)

    def patch(b, off, fmt, value):
        b = bytearray(b)
        struct.pack_into(fmt, b, off, value)
        return bytes(b)

    cases = {
        "empty": b"",
        "magic only": blob[:8],
        "truncated by 1": blob[:-1],
        "truncated to half": blob[: len(blob) // 2],
        "one extra byte": blob + b"\0",
        "random bytes": bytes(rng.getrandbits(8) for _ in range(len(blob))),
        "random bytes after the magic": blob[:8] + bytes(rng.getrandbits(8) for _ in range(len(blob) - 8)),
        # Re-signed with a valid checksum, so that the parser itself must refuse them:
        "re-signed, body truncated by 8": resign(body[:-8]),
        "re-signed, body truncated to 100 bytes": resign(body[:100]),
        "re-signed, extra bytes": resign(body + b"\0" * 8),
        "re-signed, version 99": resign(patch(body, 8, "<I", 99)),
        "re-signed, GUID length huge": resign(patch(body, 12, "<I", 0xFFFFFFF0)),
        "re-signed, other GUID": resign(patch(body, 17, "<B", ord("0") if body[17] != ord("0") else ord("1"))),
        "re-signed, machine state 9": resign(patch(body, off_state, "<B", 9)),
        "re-signed, unknown flags": resign(patch(body, off_state + 1, "<B", 0x80)),
        "re-signed, time NaN": resign(patch(body, off_time, "<d", NAN)),
        "re-signed, n_values + 1": resign(patch(body, off_n, "<I", n + 1)),
        "re-signed, n_values huge": resign(patch(body, off_n, "<I", 0xFFFFFFFF)),
        "re-signed, a value Inf": resign(patch(body, off_n + 4 + 8 * 60, "<d", INF)),
        "re-signed, model words huge": resign(patch(body, off_nm, "<I", 0xFFFFFFFF)),
        "re-signed, model words - 1": resign(patch(body, off_nm, "<I",
                                                   struct.unpack_from("<I", body, off_nm)[0] - 1)),
        "re-signed, integrator kind 9": resign(patch(body, off_nm + 4, "<d", 9.0)),
    }
    for pos in list(range(0, len(blob), 97)) + [len(blob) - 1]:
        b = bytearray(blob)
        b[pos] ^= 0x01
        cases[f"bit flipped at byte {pos}"] = bytes(b)
    return cases


def test_corrupted_serialized_states_are_refused(new_exo):
    e = new_exo().setup()
    untouched = new_exo().setup()
    e.run(20)
    untouched.run(20)
    blob = e.fmu.serializeFMUstate(e.fmu.getFMUstate())
    failures = []
    for label, buf in _bad_buffers(blob).items():
        m = HUB.mark()
        try:
            e.fmu.deSerializeFMUstate(buf)
            failures.append(f"{label}: accepted")
        except FMICallException as ex:
            if ex.status != FMI_ERROR:
                failures.append(f"{label}: status {ex.status}")
            elif not any(r.status == FMI_ERROR and "fmi2DeSerializeFMUstate" in r.message
                         for r in e.log(m)):
                failures.append(f"{label}: refused without a logged reason")
    assert not failures, "\n".join(failures)
    e.step()
    untouched.step()
    np.testing.assert_array_equal(e.reals(), untouched.reals())


def test_state_of_a_terminated_and_of_a_failed_instance(new_exo):
    """A state saved after a Discard restores the failed state; one saved before restores a
    working instance, also after fmi2Terminate."""
    e = new_exo().setup()
    e.run(5)
    ok_state = e.fmu.getFMUstate()
    e.set({"F[1]": -1e7})
    refused(e.fmu.doStep, e.t, DT, status=FMI_DISCARD)
    failed = e.fmu.getFMUstate()
    e.fmu.setFMUstate(ok_state)
    e.fmu.setFMUstate(failed)
    assert e.fmu.getBooleanStatus(fmi2Terminated) is True
    refused(e.fmu.doStep, e.time(), DT, exo=e, expect=["StepFailed"])
    e.fmu.setFMUstate(ok_state)
    e.fmu.terminate()
    e.fmu.setFMUstate(ok_state)
    assert e.fmu.getBooleanStatus(fmi2Terminated) is False
    untouched = new_exo().setup()
    untouched.run(6)
    e.t = e.time()
    e.step()
    np.testing.assert_array_equal(e.reals(), untouched.reals())


# ==============================================================================================
# 6. Reset
# ==============================================================================================

def test_reset_gives_a_bit_identical_rerun(new_exo):
    e = new_exo().setup()
    e.set({"tau[1]": 2.0})
    first = _record(e, 60)
    e.fmu.reset()
    e.setup()
    e.set({"tau[1]": 2.0})
    np.testing.assert_array_equal(_record(e, 60), first)


def test_reset_returns_to_the_just_instantiated_state(new_exo):
    fresh = new_exo().setup()
    e = new_exo().setup(tolerance=1e-9, stop=0.1, values={"g": 3.0, "solver": 2, "phi[2]": 0.2})
    e.set({"tau[1]": 4.0})
    e.run(30)
    e.fmu.reset()
    refused(e.fmu.getReal, [e.vr("phi[1]")], exo=e, expect=["Instantiated"])
    refused(e.fmu.doStep, 0.0, DT, exo=e, expect=["Instantiated"])
    e.setup()  # default parameters, start values, no tolerance given, stopTime 0.36
    assert e.time() == 0.0
    np.testing.assert_array_equal(e.reals(), fresh.reals())
    refused(e.fmu.doStep, 30 * DT, DT, exo=e, expect=["currentCommunicationPoint"])
    np.testing.assert_array_equal(_record(e, 40), _record(fresh, 40))


def test_reset_after_discard_and_after_terminate(new_exo):
    fresh = new_exo().setup()
    expected = _record(fresh, 10)
    e = new_exo().setup()
    e.run(3)
    e.set({"F[1]": -1e7})
    refused(e.fmu.doStep, e.t, DT, status=FMI_DISCARD)
    e.fmu.reset()
    assert e.setup() is e
    np.testing.assert_array_equal(_record(e, 10), expected)
    e.fmu.terminate()
    e.fmu.reset()
    e.setup()
    np.testing.assert_array_equal(_record(e, 10), expected)


# ==============================================================================================
# 7. Input derivatives, output derivatives, directional derivatives
# ==============================================================================================

def _at(e_factory, t_steps=50, tol=1e-10):
    e = e_factory().setup(tolerance=tol)
    e.run(t_steps)
    return e


def test_input_derivative_makes_a_ramp_within_the_step(new_exo):
    """tau[1] with derivative R over one 20 ms step equals a fine piecewise simulation of the
    ramp; without the derivative the step holds tau constant (far off)."""
    R, H = 500.0, 0.02
    a = _at(new_exo)
    a.fmu.setRealInputDerivatives([a.vr("tau[1]")], [1], [R])
    a.step(H)
    with_der = a.get(STATES)

    b = _at(new_exo)
    b.step(H)
    without = b.get(STATES)

    c = _at(new_exo)  # 200 sub-steps, tau at each sub-step's midpoint
    t0, n = c.t, 200
    for k in range(n):
        c.set({"tau[1]": R * (k + 0.5) * H / n})
        c.step(H / n)
    fine = c.get(STATES)

    d = _at(new_exo)  # 10 sub-steps, each a ramp piece with its own derivative
    for k in range(10):
        d.set({"tau[1]": R * k * H / 10})
        d.fmu.setRealInputDerivatives([d.vr("tau[1]")], [1], [R])
        d.step(H / 10)
    pieces = d.get(STATES)

    gap = np.max(np.abs(without - fine))
    assert gap > 1e-2, "the ramp should matter"
    assert np.max(np.abs(with_der - fine)) < 1e-6 * gap
    assert np.max(np.abs(with_der - pieces)) < 1e-6 * gap
    assert a.get(["tau[1]"])[0] == 0.0, "the importer's input value is not changed"
    W = a.get(["W_in"])[0]
    assert W != 0.0, "the ramp torque does work"


def test_input_derivative_applies_to_one_step_only(new_exo):
    a = _at(new_exo)
    a.fmu.setRealInputDerivatives([a.vr("tau[1]")], [1], [300.0])
    a.step()
    a.step()
    b = _at(new_exo)
    b.fmu.setRealInputDerivatives([b.vr("tau[1]")], [1], [300.0])
    b.step()
    b.fmu.setRealInputDerivatives([b.vr("tau[1]")], [1], [0.0])
    b.step()
    np.testing.assert_array_equal(a.reals(), b.reals())


def test_output_derivatives_of_states_are_their_rates(new_exo):
    e = _at(new_exo)
    d = np.array(e.fmu.getRealOutputDerivatives(e.vrs(POSITIONS), [1] * 10))
    np.testing.assert_array_equal(d, e.get(VELOCITIES))
    d = np.array(e.fmu.getRealOutputDerivatives(e.vrs(VELOCITIES), [1] * 10))
    acc = e.get(ACCELERATIONS)
    assert np.max(np.abs(d - acc)) <= 1e-12 * np.max(np.abs(acc))
    assert e.fmu.getRealOutputDerivatives([e.vr("phi[1]")], [1])[0] == e.get(["dphi[1]"])[0]


def test_output_derivative_of_accelerations_matches_finite_differences(new_exo):
    e = _at(new_exo, tol=1e-12)
    d = np.array(e.fmu.getRealOutputDerivatives(e.vrs(ACCELERATIONS), [1] * 10))
    a0 = e.get(ACCELERATIONS)
    h = 1e-5
    e.step(h)
    a1 = e.get(ACCELERATIONS)
    e.step(h)
    a2 = e.get(ACCELERATIONS)
    fd = (-3 * a0 + 4 * a1 - a2) / (2 * h)  # second order, one-sided
    err = np.max(np.abs(d - fd)) / np.max(np.abs(fd))
    assert err < 1e-5, f"d(acc)/dt vs finite differences: {err:.2e}\n{d}\n{fd}"
    # the energies: dE_total/dt = 0 (no inputs, no damping), dE_kin/dt = -dE_pot/dt
    dE = e.fmu.getRealOutputDerivatives(e.vrs(["E_kin", "E_pot", "E_total"]), [1, 1, 1])
    assert abs(dE[0]) > 1.0
    assert abs(dE[2]) < 1e-8 * abs(dE[0]), dE


def test_output_derivative_includes_the_input_derivative(new_exo):
    e = _at(new_exo)
    acc = e.vrs(ACCELERATIONS)
    d0 = np.array(e.fmu.getRealOutputDerivatives(acc, [1] * 10))
    col = np.array(e.fmu.getDirectionalDerivative(acc, [e.vr("tau[1]")], [1.0]))
    R = 200.0
    e.fmu.setRealInputDerivatives([e.vr("tau[1]")], [1], [R])
    d1 = np.array(e.fmu.getRealOutputDerivatives(acc, [1] * 10))
    assert np.max(np.abs((d1 - d0) - R * col)) < 1e-5 * np.max(np.abs(R * col))


@pytest.fixture
def probe(new_exo):
    """An instance in initialization mode at Q_TEST, QD_TEST (outputs recompute on getReal)."""
    return new_exo().setup(exit=False, values=dict(zip(STATES, Q_TEST + QD_TEST)))


def _mass_matrix_from_kinetic_energy(e: Exo) -> np.ndarray:
    """M from E_kin = 1/2 qd^T M qd, probing velocities in initialization mode."""
    vel = e.vrs(VELOCITIES)
    ekin = e.vr("E_kin")

    def E(v):
        e.fmu.setReal(vel, list(map(float, v)))
        return e.fmu.getReal([ekin])[0]

    I = np.eye(10)
    Ei = [E(I[i]) for i in range(10)]
    M = np.zeros((10, 10))
    for i in range(10):
        M[i, i] = 2 * Ei[i]
        for j in range(i + 1, 10):
            M[i, j] = M[j, i] = E(I[i] + I[j]) - Ei[i] - Ei[j]
    e.fmu.setReal(vel, QD_TEST)
    return M


def test_directional_derivative_of_accelerations_wrt_inputs_is_inverse_mass_matrix(probe):
    e = probe
    acc, inputs = e.vrs(ACCELERATIONS), e.vrs(INPUTS)
    J = np.array([e.fmu.getDirectionalDerivative(acc, [k], [1.0]) for k in inputs]).T
    # finite differences through setReal on the inputs (the accelerations are linear in them)
    FD = np.zeros((10, 10))
    for j, k in enumerate(inputs):
        e.fmu.setReal([k], [1.0])
        plus = np.array(e.fmu.getReal(acc))
        e.fmu.setReal([k], [-1.0])
        minus = np.array(e.fmu.getReal(acc))
        e.fmu.setReal([k], [0.0])
        FD[:, j] = (plus - minus) / 2.0
    scale = np.max(np.abs(FD))
    assert np.max(np.abs(J - FD)) < 1e-7 * scale, np.max(np.abs(J - FD)) / scale
    # ... and equal M^-1, with M taken from the E_kin output
    M = _mass_matrix_from_kinetic_energy(e)
    assert np.all(np.linalg.eigvalsh(M) > 0), "M must be positive definite"
    Minv = np.linalg.inv(M)
    assert np.max(np.abs(J - Minv)) < 1e-7 * np.max(np.abs(Minv)), \
        np.max(np.abs(J - Minv)) / np.max(np.abs(Minv))
    # linearity in the seed
    combo = np.array(e.fmu.getDirectionalDerivative(acc, [inputs[0], inputs[7]], [1.0, 2.0]))
    assert np.max(np.abs(combo - (J[:, 0] + 2 * J[:, 7]))) < 1e-7 * scale
    assert e.fmu.getDirectionalDerivative(acc[:1], inputs[:1], [0.0]) == [0.0]


def test_directional_derivative_wrt_a_state_matches_finite_differences(probe):
    e = probe
    acc = e.vrs(ACCELERATIONS) + e.vrs(["E_pot", "A_y[3]"])
    k = e.vr("phi[2]")
    J = np.array(e.fmu.getDirectionalDerivative(acc, [k], [1.0]))
    d = 1e-5  # not the FMU's own increment (1e-6), so that this is an independent estimate
    e.fmu.setReal([k], [Q_TEST[1] + d])
    plus = np.array(e.fmu.getReal(acc))
    e.fmu.setReal([k], [Q_TEST[1] - d])
    minus = np.array(e.fmu.getReal(acc))
    fd = (plus - minus) / (2 * d)
    assert np.max(np.abs(J - fd)) < 1e-5 * np.max(np.abs(fd))


def test_directional_derivative_after_a_step(new_exo):
    e = _at(new_exo)
    acc = e.vrs(ACCELERATIONS)
    J = np.array([e.fmu.getDirectionalDerivative(acc, [k], [1.0]) for k in e.vrs(INPUTS)]).T
    assert np.max(np.abs(J - J.T)) < 1e-7 * np.max(np.abs(J)), "M^-1 is symmetric"
    assert np.all(np.linalg.eigvalsh((J + J.T) / 2) > 0), "M^-1 is positive definite"


def test_accelerations_follow_a_changed_input_at_once(new_exo):
    """Direct feedthrough: after fmi2SetReal of an input, the accelerations (declared dependent on
    tau and F in ModelStructure) follow at the next fmi2GetReal, without a step."""
    e = _at(new_exo)
    acc = e.vrs(ACCELERATIONS)
    col = np.array(e.fmu.getDirectionalDerivative(acc, [e.vr("tau[1]")], [1.0]))
    before = np.array(e.fmu.getReal(acc))
    e.set({"tau[1]": 10.0})
    after = np.array(e.fmu.getReal(acc))
    assert np.max(np.abs((after - before) - 10.0 * col)) < 1e-6 * np.max(np.abs(10 * col))


def test_accelerations_reflect_the_input_after_the_next_step(new_exo):
    """The outputs after a step are those of the new state with the input in force."""
    e = _at(new_exo)
    e.set({"tau[1]": 10.0})
    e.step()
    states = e.get(STATES)
    fresh = new_exo().setup(exit=False, values={**dict(zip(STATES, states)), "tau[1]": 10.0})
    np.testing.assert_allclose(e.get(ACCELERATIONS), fresh.get(ACCELERATIONS), rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(fresh.get(ACCELERATIONS))))


# ==============================================================================================
# 8. fmi-sim
# ==============================================================================================

def test_fmi_sim_runs_the_fmu_like_fmpy(fmu_path, fmpy_default, tmp_path):
    exe = fmi_sim_exe()
    out = tmp_path / "fmi_sim.csv"
    cmd = [exe, "--model", str(fmu_path), "-o", str(out), "co-simulation",
           "--output-interval", repr(DT), "-f", repr(STOP)]
    res = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         timeout=120)
    assert res.returncode == 0, f"{' '.join(cmd)} exited {res.returncode}:\n{res.stderr[-4000:]}"
    data = parse_csv(out.read_text())
    assert list(data) == ["time"] + OUTPUTS, list(data)[:12]
    assert len(data["time"]) == round(STOP / DT) + 1
    assert data["time"][-1] == pytest.approx(STOP, abs=1e-12)
    np.testing.assert_allclose(data["time"], fmpy_default["time"], rtol=0, atol=1e-12)
    # fmi-sim steps from n*h, fmpy from the previous end point (the FMU integrates to
    # currentCommunicationPoint + h), so the step ends differ in the last bits. Observed: phi
    # 1e-31, xi 2e-15, dphi 2e-27, dxi 1.5e-13 relative to the group's largest value; the bound is
    # the README's 1e-12.
    for group in (PHI, XI, DPHI, DXI):
        scale = max(1e-3, max(float(np.max(np.abs(fmpy_default[c]))) for c in group))
        for c in group:
            err = float(np.max(np.abs(data[c] - fmpy_default[c]))) / scale
            assert err < 1e-12, f"fmi-sim vs fmpy: {c} differs by {err:.2e} (relative to {scale:.3g})"
    E = data["E_total"]
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-7


# ==============================================================================================
# 9. Logging
# ==============================================================================================

def test_debug_logging_reports_the_solver(fmu_path):
    mark = HUB.mark()
    simulate(fmu_path, debug_logging=True, logger=True)
    recs = HUB.since(mark, "PassiveExo5")
    solver = [r for r in recs if r.category == "logSolver"]
    assert solver, f"no logSolver message with debug_logging=True; got {recs}"
    assert all(r.status == FMI_OK for r in solver)
    text = " | ".join(r.message for r in solver)
    assert "initialized at t = 0" in text and "terminated at t = 0.36" in text, text
    assert not [r for r in recs if r.status >= FMI_WARNING], recs
    cats = {r.category for r in recs}
    assert cats <= {"logSolver", "logCalls"}, cats


def test_no_debug_messages_with_logging_off(fmu_path):
    mark = HUB.mark()
    simulate(fmu_path, debug_logging=False, logger=True)
    assert HUB.since(mark, "PassiveExo5") == []


def test_refusal_is_logged_with_logging_off(fmu_path, new_exo):
    mark = HUB.mark()
    with pytest.raises(Exception):
        simulate(fmu_path, start_values={"tau[1]": NAN}, logger=True)
    recs = HUB.since(mark, "PassiveExo5")
    assert any(r.status == FMI_ERROR and r.category == "logStatusError" and "tau[1]" in r.message
               for r in recs), recs
    e = new_exo(logging_on=False).setup()
    refused(e.fmu.setReal, [e.vr("F[3]")], [INF], exo=e, expect=["F[3]"])
    assert all(r.status != FMI_OK for r in e.log()), "no chatter with logging off"


def test_set_debug_logging_off_silences_chatter_but_not_refusals(new_exo):
    e = new_exo(logging_on=True)
    e.fmu.setDebugLogging(False, [])
    m = HUB.mark()
    e.setup()
    e.run(3)
    e.fmu.terminate()
    assert e.log(m) == []
    refused(e.fmu.doStep, e.t, DT, exo=e, expect=["Terminated"])


def test_set_debug_logging_categories_select_what_is_logged(new_exo):
    """FMI 2.0 fmi2SetDebugLogging: with loggingOn = true and nCategories > 0, only the listed
    categories are logged."""
    e = new_exo(logging_on=False)
    e.fmu.setDebugLogging(True, ["logSolver"])
    m = HUB.mark()
    e.setup()
    e.run(2)
    e.fmu.terminate()
    cats = [r.category for r in e.log(m)]
    assert "logSolver" in cats, cats
    assert set(cats) == {"logSolver"}, f"categories logged after setDebugLogging(True, ['logSolver']): {cats}"


def test_log_text_is_not_a_format_string(new_exo):
    """A '%' in a logged reason reaches the logger literally (the FMU logs through "%s")."""
    e = new_exo()
    cat = "log%s%d%n%p"
    refused(e.fmu.setDebugLogging, True, [cat], exo=e, expect=[cat])


def test_log_messages_carry_the_instance_name(new_exo):
    e = new_exo(name="my exo instance")
    refused(e.fmu.doStep, 0.0, DT, exo=e)
    assert all(r.instance == "my exo instance" for r in e.log())
