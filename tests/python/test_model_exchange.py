"""FMI 2.0 Model Exchange of PassiveExo5.fmu and KneeExo4Bar.fmu through fmpy and fmi-sim: two independent
integrators (fmpy's CVODE on the FMU's right-hand side, the FMU's own Dormand-Prince 5(4) in co-simulation)
agree; fmpy's fixed-step Euler converges at first order; fmi-sim's Model Exchange runs both FMUs; the knee's
contact switches are located as state events; the description declares the interface cleanly.

Run from the repository root:  .venv/bin/python -m pytest tests/python/test_model_exchange.py

The FMUs come from conftest.py's session fixture ``fmu_file``. The ME master of the knee's seed loops is
examples/python/model_exchange.py, used by examples/python/knee_pi_control.py with interface="ModelExchange".
"""

from __future__ import annotations

import csv
import ctypes
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "examples" / "python"))

import knee_pi_control as kpc  # noqa: E402
from model_exchange import ModelExchangeStepper  # noqa: E402

#: Both integrators at this relative tolerance (CVODE's absolute tolerances are it times the nominals).
RTOL = 1e-10
#: The bound on every angle between the Model Exchange and the co-simulation runs, in rad.
ANGLE_BOUND = 1e-7
PASSIVE_START = {"phi[2]": 0.3, "phi[4]": -0.2, "tau[1]": 5.0, "tau[3]": 2.0}
PASSIVE_ANGLES = [f"phi[{i}]" for i in range(1, 6)]
KNEE_ANGLES = ["theta_torso", "theta_thigh", "phi_crank", "knee_angle", "hip_angle", "theta_crank"]


@pytest.fixture(scope="module")
def passive(fmu_file) -> Path:
    return fmu_file("PassiveExo5")


@pytest.fixture(scope="module")
def knee(fmu_file) -> Path:
    return fmu_file("KneeExo4Bar")


def co_simulation(path: Path, start: dict, stop: float) -> np.ndarray:
    return fmpy.simulate_fmu(str(path), fmi_type="CoSimulation", output_interval=1e-3, stop_time=stop,
                             start_values={**start, "solver_rtol": RTOL, "solver_atol": 1e-12})


@pytest.mark.parametrize("model,nx,nz", [("PassiveExo5", 25, 0), ("KneeExo4Bar", 18, 6)])
def test_both_interfaces_are_declared_and_validate_cleanly(fmu_file, model, nx, nz):
    path = fmu_file(model)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path), validate=True)
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == model
    assert md.modelExchange.providesDirectionalDerivative
    assert md.numberOfContinuousStates == nx
    assert md.numberOfEventIndicators == nz
    states = [d.variable.derivative.name for d in md.derivatives]
    rates = [d.variable.name for d in md.derivatives]
    effort = {"PassiveExo5": ["W_human_pos", "W_human_neg", "J_tau2"],
              "KneeExo4Bar": ["W_human_pos", "W_human_neg", "J_tau2", "W_motor_pos", "W_motor_neg", "J_motor2"]}
    # the works, then the effort integrals (quadratures), each with its rate as derivative
    k = len(effort[model])
    assert states[-k - 2:] == ["W_in", "W_diss"] + effort[model]
    assert rates[-k - 2:-k] == ["P_in", "P_diss"]
    assert rates[-k:][:3] == ["P_human_pos", "P_human_neg", "tau_sq"]


def test_cvode_and_the_co_simulation_agree_on_passive_exo5(passive):
    """PassiveExo5 from a bent stance knee and a bent swing knee under constant torques, 0.36 s."""
    me = fmpy.simulate_fmu(str(passive), fmi_type="ModelExchange", solver="CVode", relative_tolerance=RTOL,
                           output_interval=1e-3, start_values=PASSIVE_START, stop_time=0.36)
    cs = co_simulation(passive, PASSIVE_START, 0.36)
    assert np.array_equal(me["time"], cs["time"])
    worst = {n: float(np.max(np.abs(me[n] - cs[n]))) for n in PASSIVE_ANGLES}
    print("PassiveExo5 CVODE vs co-simulation, rad:", worst)
    assert max(worst.values()) < ANGLE_BOUND, worst
    assert max(float(np.ptp(cs[n])) for n in PASSIVE_ANGLES) > 0.3, "the run should move"


def test_the_knee_seed_loops_through_model_exchange_agree_with_co_simulation(knee):
    """Seed 001's two PI loops sampled every 1 ms (examples/python/knee_pi_control.py), once with the FMU's
    co-simulation and once on its Model Exchange interface integrated by CVODE between the samples."""
    me = kpc.run(knee, kpc.SPRING_WITH, tolerance=RTOL, interface="ModelExchange")
    cs = kpc.run(knee, kpc.SPRING_WITH, tolerance=RTOL)
    worst = {n: float(np.max(np.abs(me[n] - cs[n]))) for n in KNEE_ANGLES}
    print("KneeExo4Bar seed loops, CVODE vs co-simulation, rad:", worst)
    assert max(worst.values()) < ANGLE_BOUND, worst
    assert np.ptp(cs["knee_angle"]) > 0.2, "the knee should flex"


def test_cvode_locates_the_knee_landing_as_state_events(knee):
    """KneeExo4Bar dropped from 7 cm with the thigh swinging forward: it lands on the contralateral foot.
    CVODE stops at the contact switches (the onset, the clamp of the normal force) and the run stays with the
    co-simulation through the impact, to 1e-4 rad in every angle (measured 2.1e-5 in the freely turning
    crank)."""
    start = {"init_equilibrium": False, "y_hip": 0.93, "w_thigh": 2.0}
    md = fmpy.read_model_description(str(knee))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = fmpy.extract(str(knee))
    fmu = fmpy.fmi2.FMU2Model(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="KneeExo4Bar",
                              instanceName="drop")
    names = ["theta_torso", "theta_thigh", "phi_crank"]
    rows = []
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setBoolean([vr["init_equilibrium"]], [False])
        fmu.setReal([vr["y_hip"], vr["w_thigh"]], [0.93, 2.0])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        stepper = ModelExchangeStepper(fmu, md, 0.0, RTOL)
        for k in range(400):
            stepper.do_step(k * 1e-3, 1e-3)
            rows.append(fmu.getReal([vr[n] for n in names]))
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    assert stepper.state_events >= 2, stepper.state_events
    cs = co_simulation(knee, start, 0.4)
    me = np.array(rows)
    for j, n in enumerate(names):
        err = float(np.max(np.abs(me[:, j] - cs[n][1:])))
        assert err < 1e-4, f"{n}: {err:.2e}"
    assert float(cs["Fn_contra"][0]) == 0.0 and float(np.max(cs["Fn_contra"])) > 1000.0, "the walker lands"


def test_fmpy_euler_converges_at_first_order(passive):
    """Fixed-step importers: fmpy's forward Euler (which steps at the output interval) at 0.2 and 0.1 ms;
    halving the step halves the error against the co-simulation at rtol 1e-10."""
    cs = co_simulation(passive, PASSIVE_START, 0.36)
    ref = np.array([cs[n] for n in PASSIVE_ANGLES]).T
    errors = []
    for h in (2e-4, 1e-4):
        eu = fmpy.simulate_fmu(str(passive), fmi_type="ModelExchange", solver="Euler", step_size=h,
                               output_interval=h, start_values=PASSIVE_START, stop_time=0.36)
        every = int(round(1e-3 / h))
        e = np.array([eu[n] for n in PASSIVE_ANGLES]).T[::every]
        errors.append(float(np.max(np.abs(e - ref))))
    print("Euler errors at 0.2 and 0.1 ms, rad:", errors)
    assert errors[1] < 0.1
    assert 1.7 < errors[0] / errors[1] < 2.3, errors


def _fmi_sim() -> str:
    exe = shutil.which("fmi-sim") or str(Path.home() / ".cargo" / "bin" / "fmi-sim")
    if not Path(exe).is_file():
        pytest.fail("fmi-sim is not installed (neither on PATH nor in ~/.cargo/bin): install it with "
                    "`cargo install fmi-sim --version 0.7.0 --locked`")
    return exe


@pytest.mark.parametrize("model,stop", [("PassiveExo5", 0.36), ("KneeExo4Bar", 0.2)])
def test_fmi_sim_runs_model_exchange(fmu_file, tmp_path, model, stop):
    """fmi-sim's Model Exchange runs both FMUs to the stop time; for PassiveExo5 it lands within a fixed-step
    method's error (0.05 rad) of the co-simulation."""
    path = fmu_file(model)
    out = tmp_path / "me.csv"
    args = [_fmi_sim(), "--model", str(path), "-o", str(out), "model-exchange", "--output-interval", "1e-3",
            "-f", str(stop)]
    if model == "PassiveExo5":
        for name, v in PASSIVE_START.items():
            args += ["--init-values", f"{name}={v}"]
    res = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    assert float(rows[-1]["time"]) == pytest.approx(stop, abs=1e-9)
    assert all(np.isfinite(float(v)) for r in rows for k, v in r.items() if k != "time")
    if model == "PassiveExo5":
        # fmi-sim 0.7.0 integrates with its own fixed step (its --step option changes nothing here): it
        # lands 0.026 rad from the reference at most, in phi[4].
        cs = co_simulation(path, PASSIVE_START, stop)
        for n in PASSIVE_ANGLES:
            err = abs(float(rows[-1][n]) - float(cs[n][-1]))
            print(f"fmi-sim Euler vs co-simulation at {stop} s, {n}: {err:.2e} rad")
            assert err < 0.05, (n, err)


@pytest.mark.parametrize("model", ["PassiveExo5", "KneeExo4Bar"])
def test_the_derivatives_depend_on_the_knowns_their_dependencies_list(fmu_file, model):
    """ModelStructure/Derivatives by perturbation: at a state that moves, perturb every continuous state and
    every input in turn (relative 1e-6) and see which derivatives change. Each one that changes must list the
    known. For PassiveExo5 (damping on, so that P_diss depends on the velocities) the powers' lists are also
    exact. The accelerations list every state and input; a given state may not show each pair (KneeExo4Bar's
    x_hip enters only through the contact law), so for them only the first direction is required."""
    path = fmu_file(model)
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    index = {v.name: k + 1 for k, v in enumerate(md.modelVariables)}
    name_at = {k + 1: v.name for k, v in enumerate(md.modelVariables)}
    states = [d.variable.derivative.name for d in md.derivatives]
    ders = [d.variable.name for d in md.derivatives]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    listed = {d.variable.name: {name_at[index[x.name]] for x in d.dependencies} for d in md.derivatives}
    if model == "PassiveExo5":
        # Every input and velocity non-zero, so that each term of the powers shows.
        start = {"phi[2]": 0.3, "phi[4]": -0.2,
                 **{f"dphi[{i}]": 0.1 * i - 0.25 for i in range(1, 6)},
                 **{f"dxi[{i}]": 0.01 * i for i in range(1, 6)},
                 **{f"tau[{i}]": 1.0 + 0.3 * i for i in range(1, 6)},
                 **{f"F[{i}]": 5.0 * i for i in range(1, 6)},
                 **{f"d_hinge[{i}]": 0.5 for i in range(1, 6)}, **{f"b_link[{i}]": 20.0 for i in range(1, 6)}}
    else:
        start = {"theta_torso": 0.03, "w_thigh": 0.4, "dphi_crank": -0.5, "vx_hip": 0.01, "tau_stab": 2.0}
    unzipdir = fmpy.extract(str(path))
    fmu = fmpy.fmi2.FMU2Model(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=model, instanceName="deps")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        for n, x in start.items():
            fmu.setReal([vr[n]], [x])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        fmu.enterContinuousTimeMode()
        der_vrs = [vr[n] for n in ders]
        base = np.array(fmu.getReal(der_vrs))
        nx = len(states)

        def ptr(a):
            return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

        x0 = np.zeros(nx)
        fmu.getContinuousStates(ptr(x0), nx)
        moved = {d: set() for d in ders}
        for known in states + inputs:
            if known in states:
                k = states.index(known)
                x = x0.copy()
                x[k] += 1e-6 * max(1.0, abs(x[k]))
                fmu.setContinuousStates(ptr(x), nx)
                y = np.array(fmu.getReal(der_vrs))
                fmu.setContinuousStates(ptr(x0), nx)
            else:
                u0 = fmu.getReal([vr[known]])[0]
                fmu.setReal([vr[known]], [u0 + 1e-6 * max(1.0, abs(u0))])
                y = np.array(fmu.getReal(der_vrs))
                fmu.setReal([vr[known]], [u0])
            for d, a, b in zip(ders, base, y):
                if a != b:
                    moved[d].add(known)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    for d in ders:
        assert moved[d] <= listed[d], f"{model} {d} depends on {sorted(moved[d] - listed[d])}, not listed"
    if model == "PassiveExo5":
        # The powers' lists are exact; the accelerations list every state and input (the mass
        # matrix couples them all), and each of those moves at least one acceleration.
        for d in ("P_in", "P_diss"):
            assert moved[d] == listed[d], f"{d}: listed {sorted(listed[d] - moved[d])} but they do not move it"
        accelerations = [d for d in ders if d.startswith("dd")]
        assert set().union(*(moved[d] for d in accelerations)) == set(states[:20]) | set(inputs)
    assert any(moved[d] for d in ders)
