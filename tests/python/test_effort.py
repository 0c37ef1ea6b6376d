"""The human-effort outputs of PassiveExo5.fmu (docs/MODEL.md §1.5) through fmpy, against hand and sympy
calculations:

- at random states and inputs, P_human, tau_spring, P_spring and the three rates are the hand formulas, and
  tau_spring is minus the derivative of the sympy model's potential energy with respect to each angle
  (gravity off, so the hinge springs are all of V that depends on the angles);
- along the demonstration co-simulation (examples/python/pi_control.py, torques held over each 1 ms step),
  J_tau2 is the sum over the steps of Σ τ² h, W_human_pos − W_human_neg is W_in (F = 0), and W_human_pos
  is the trapezoid rule over the recorded P_human_pos within 1 %.

Run from the repository root:  .venv/bin/python -m pytest tests/python/test_effort.py
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "examples" / "python"))
sys.path.insert(0, str(HERE))

import passive_exo5_sympy as ref  # noqa: E402
import pi_control as pc  # noqa: E402

NL = 5


def _n(base):
    return [f"{base}[{i}]" for i in range(1, NL + 1)]


@pytest.fixture(scope="module")
def demo(fmu_path):
    return pc.run(fmu_path, controller_on=True)


def _outputs_at(fmu_path, start: dict[str, float], names: list[str]) -> dict[str, float]:
    """The outputs `names` right after initialization with the start values `start`."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="effort")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setReal([vr[k] for k in start], list(start.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        values = fmu.getReal([vr[n] for n in names])
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    return dict(zip(names, values))


def test_effort_outputs_at_random_states_are_the_hand_and_sympy_values(fmu_path):
    rng = np.random.default_rng(18)
    names = (_n("P_human") + _n("tau_spring") + _n("P_spring") + ["P_human_pos", "P_human_neg", "tau_sq"])
    params = dict(ref._DEFAULTS)
    params["g"] = 0.0
    for case in range(6):
        phi = np.array([np.pi / 2, 0, 0, 0, 0]) + rng.uniform(-0.4, 0.4, NL)
        dphi = rng.uniform(-3, 3, NL)
        tau = rng.uniform(-40, 40, NL)
        c = rng.uniform(0, 100, NL)
        rest = np.array([np.pi / 2, 0, 0, 0, 0]) + rng.uniform(-0.5, 0.5, NL)
        start = {"g": 0.0}
        for i in range(NL):
            start.update({f"phi[{i + 1}]": phi[i], f"dphi[{i + 1}]": dphi[i], f"tau[{i + 1}]": tau[i],
                          f"c_hinge[{i + 1}]": c[i], f"phi_rest[{i + 1}]": rest[i]})
            params[f"c_hinge[{i + 1}]"] = c[i]
            params[f"phi_rest[{i + 1}]"] = rest[i]
        y = _outputs_at(fmu_path, start, names)
        p = tau * dphi
        for i in range(NL):
            assert y[f"P_human[{i + 1}]"] == pytest.approx(p[i], rel=1e-15, abs=1e-13)
            assert y[f"tau_spring[{i + 1}]"] == pytest.approx(-c[i] * (phi[i] - rest[i]), rel=1e-14, abs=1e-12)
            assert y[f"P_spring[{i + 1}]"] == pytest.approx(y[f"tau_spring[{i + 1}]"] * dphi[i], rel=1e-15)
        assert y["P_human_pos"] == pytest.approx(np.sum(np.maximum(p, 0)), rel=1e-14)
        assert y["P_human_neg"] == pytest.approx(np.sum(np.maximum(-p, 0)), rel=1e-14)
        assert y["tau_sq"] == pytest.approx(np.sum(tau ** 2), rel=1e-14)
        # The sympy model's V at the start state's coordinates (xi at the free lengths), differentiated
        # by central differences in each angle.
        q = np.concatenate([phi, ref._DEFAULTS["xi_rest"]])
        eps = 1e-6
        for i in range(NL):
            qp, qm = q.copy(), q.copy()
            qp[i] += eps
            qm[i] -= eps
            dv = (ref.potential_energy(params, qp) - ref.potential_energy(params, qm)) / (2 * eps)
            assert y[f"tau_spring[{i + 1}]"] == pytest.approx(-dv, rel=1e-7, abs=1e-7), (case, i)


def test_the_demonstration_effort_integrals_are_the_held_torques_and_close_with_w_in(demo):
    r = demo
    h = pc.H
    tau = np.column_stack([r[f"tau[{i}]"] for i in range(1, NL + 1)])[:-1]  # held over [t_k, t_k + h]
    expect_j = np.cumsum(np.sum(tau ** 2, axis=1) * h)
    j = r["J_tau2"][1:]
    assert np.max(np.abs(j - expect_j) / expect_j) < 1e-12
    assert r["J_tau2"][0] == 0.0
    pos, neg = r["W_human_pos"], r["W_human_neg"]
    assert np.all(np.diff(pos) >= 0) and np.all(np.diff(neg) >= 0), "both parts only grow"
    assert pos[-1] > 1.0 and neg[-1] > 1.0, (pos[-1], neg[-1])
    scale = pos[-1] + neg[-1]
    assert np.max(np.abs((pos - neg) - r["W_in"])) < 1e-7 * scale
    # The trapezoid rule over the 1 ms samples of P_human_pos. Row k's rate is the one at t_k with the torque of
    # the step that ends there, while the FMU integrates each step with its own torque, so the rule misses the
    # torque's jumps at the communication points: measured 0.36 % low, bound 1 %.
    trap = np.sum(0.5 * (r["P_human_pos"][1:] + r["P_human_pos"][:-1]) * h)
    assert abs(trap - pos[-1]) < 1e-2 * pos[-1], (trap, pos[-1])
