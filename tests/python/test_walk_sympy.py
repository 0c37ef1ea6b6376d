"""PassiveExo5Walk's heel strike through the FMU against the independent sympy referee, and the
strike located by Co-Simulation against the one fmpy's CVode locates in Model Exchange.

1. The strike map. For 30 pre-impact states (the swing ankle just below the floor, moving down;
   default walking parameters and perturbed ones), the Model Exchange FMU is set to the state and
   fmi2NewDiscreteStates applies the pending strike. The post-event state must equal the sympy
   referee's (passive_exo5_impact_sympy.py): the impact case the referee's consistency rule
   chooses, the leg exchange and, where the FMU reports that the rear foot came straight back
   (double support after a rear-foot-leaves strike), the referee's both-feet-down impulse in the
   new labels. Also from the FMU's outputs before and after: the momentum jumps by the floor's
   impulses the FMU reports (Lambda_stance, Lambda_rear), the angular momentum about the strike
   point by r_rear x Lambda_rear, and W_impact by the kinetic energy the referee says is lost.
2. CS against ME. From the default start with no inputs, the swing foot comes down and strikes;
   the strike time t_strike of fmi2DoStep (located on the stepper's dense output) and of CVode's
   event location agree to 1e-6 s.
"""

from __future__ import annotations

import math
import sys
from ctypes import c_double
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import passive_exo5_impact_sympy as imp  # noqa: E402
import passive_exo5_sympy as ref  # noqa: E402

N_CASES = 30
SEED = 20261224
RTOL = 1e-10
NX = 25  # Model Exchange's continuous states: q, q', W_in, W_diss, the three effort integrals


def walk_params(rng=None):
    """PassiveExo5Walk's default body parameters in the referee's vector (docs/WALKING.md §10),
    or every mass, length, inertia and spring scaled by a factor in [0.8, 1.2]."""
    p = ref.default_params().copy()
    idx = {n: k for k, n in enumerate(ref.PARAM_NAMES)}
    c = [0.0, 60.0, 30.0, 60.0, 0.0]
    r = [math.pi / 2, 0.0, 0.0, 0.0, 0.0]
    for i in range(5):
        p[idx[f"c_hinge[{i + 1}]"]] = c[i]
        p[idx[f"phi_rest[{i + 1}]"]] = r[i]
        p[idx[f"b_link[{i + 1}]"]] = 2000.0
    if rng is not None:
        for name in ["m", "l_part", "I_part", "xi_rest", "k_link"]:
            for i in range(1, 6):
                p[idx[f"{name}[{i}]"]] *= rng.uniform(0.8, 1.2)
        for i in range(1, 6):
            m, l = p[idx[f"m[{i}]"]], p[idx[f"l_part[{i}]"]]
            k = idx[f"I_part[{i}]"]
            p[k] = max(p[k], 1.05 * (m / 2) * (l / 2) ** 2)
    return p


def a5y(p, q):
    return ref.positions(p, q)["A"][4][1]


def strike_state(p, rng):
    """The stance leg leaning forward, the hip angle bisected so that the swing ankle is just below
    the floor (between -1e-9 m and 0), the torso near upright, random velocities with the swing
    ankle moving down; None where the perturbed legs cannot reach the floor."""
    idx = {n: k for k, n in enumerate(ref.PARAM_NAMES)}
    q = np.zeros(10)
    alpha = rng.uniform(0.2, 0.45)
    q[0] = math.pi / 2 - alpha
    q[1] = rng.uniform(0.0, 0.15)
    q[3] = rng.uniform(-0.1, 0.05)
    q[5:] = [p[idx[f"xi_rest[{i}]"]] * rng.uniform(0.85, 1.0) for i in range(1, 6)]
    q[4] = math.pi / 2 + rng.uniform(-0.2, 0.2) - q[0] - q[1]
    lo, hi = alpha, 1.6
    ql, qh = q.copy(), q.copy()
    ql[2], qh[2] = lo, hi
    if not a5y(p, ql) < 0 < a5y(p, qh):
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        q[2] = mid
        if a5y(p, q) < 0:
            lo = mid
        else:
            hi = mid
        q[2] = lo
        if -1e-9 < a5y(p, q) < 0:
            break
    assert -1e-9 < a5y(p, q) < 0
    qd = np.concatenate([rng.uniform(-2, 2, 5), rng.uniform(-0.2, 0.2, 5)])
    _, E2 = imp.jacobians(p, q)
    if (E2[:, :10] @ qd)[1] > 0:
        qd = -qd
    return q, qd


class WalkME:
    """The walking FMU in Model Exchange, driven by fmpy's low-level API."""

    def __init__(self, path):
        self.md = read_model_description(path)
        self.dir = extract(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.modelExchange.modelIdentifier,
                             instanceName="walk")
        self.fmu.instantiate()

    def start(self, p):
        f = self.fmu
        f.reset()
        f.setupExperiment(startTime=0.0)
        names = ref.PARAM_NAMES
        f.setReal([self.vr[n] for n in names], [float(v) for v in p])
        # A start posture with the swing foot well clear of the floor for perturbed legs too (the
        # strike is then armed); the states are set to the case's afterwards.
        start = [math.radians(a) for a in (92.2, 15.4, -23.9, -80.0, -17.6)]
        f.setReal([self.vr[f"phi[{i}]"] for i in range(1, 6)], start)
        f.enterInitializationMode()
        f.exitInitializationMode()
        f.newDiscreteStates()
        f.enterContinuousTimeMode()

    def real(self, *names):
        """The values of `names` as floats, each read with the getter of its type."""
        out = []
        for n in names:
            v = self.types[n]
            if v == "Integer":
                out.append(float(self.fmu.getInteger([self.vr[n]])[0]))
            elif v == "Boolean":
                out.append(1.0 if self.fmu.getBoolean([self.vr[n]])[0] else 0.0)
            else:
                out.append(self.fmu.getReal([self.vr[n]])[0])
        return np.array(out)

    def set_states(self, x):
        arr = (c_double * NX)(*x)
        self.fmu.setContinuousStates(arr, NX)

    def states(self):
        arr = (c_double * NX)()
        self.fmu.getContinuousStates(arr, NX)
        return np.array(arr[:])

    def event(self):
        self.fmu.enterEventMode()
        info = self.fmu.newDiscreteStates()
        self.fmu.enterContinuousTimeMode()
        return info


@pytest.fixture(scope="module")
def walk_fmu(fmu_file):
    return fmu_file("PassiveExo5Walk")


@pytest.fixture(scope="module")
def me(walk_fmu):
    w = WalkME(walk_fmu)
    yield w
    w.fmu.terminate()
    w.fmu.freeInstance()


OUT = ["stance_leg", "n_strikes", "double_support", "swing_armed", "x_stance", "x_rear", "W_impact",
       "p_x", "p_y", "H_A1", "A_x[5]", "A_y[5]", "Lambda_stance_x", "Lambda_stance_y",
       "Lambda_rear_x", "Lambda_rear_y", "E_kin", "E_pot"]


def test_the_fmu_strike_is_the_sympy_impact_map(me):
    rng = np.random.default_rng(SEED)
    worst = {"state": 0.0, "energy": 0.0, "p": 0.0, "H": 0.0}
    seen = {"leave": 0, "catch": 0, "both": 0, "refused": 0}
    n = 0
    while n < N_CASES:
        p = walk_params() if n % 2 == 0 else walk_params(rng)
        case = strike_state(p, rng)
        if case is None:
            continue
        q, qd = case
        me.start(p)
        assert me.real("swing_armed")[0] == 1.0, "the default start posture arms the strike"
        x = np.zeros(NX)
        x[:10], x[10:20] = q, qd
        me.fmu.setTime(0.5)
        me.set_states(x)
        before = dict(zip(OUT, me.real(*OUT)))
        assert before["A_y[5]"] < 0
        chosen, _, leave, both = imp.heel_strike(p, q, qd)
        if chosen == 0:
            # Neither case is consistent: the FMU refuses the strike (fmi2Error, logged) and
            # changes nothing.
            me.fmu.enterEventMode()
            with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
                me.fmu.newDiscreteStates()
            seen["refused"] += 1
            n += 1
            continue
        info = me.event()
        assert info[3], "valuesOfContinuousStatesChanged after a strike"
        after = dict(zip(OUT, me.real(*OUT)))
        xa = me.states()
        assert after["n_strikes"] == 1 and after["stance_leg"] == 2
        # The referee: the case its consistency rule chooses, then the leg exchange.
        sol = leave if chosen == 1 else both
        qe = np.concatenate([q, [0.0, 0.0]])
        nq, nqd = imp.relabel(p, qe, sol["qd_plus"])
        loss = sol["loss"]
        if chosen == 1 and after["double_support"] == 1.0:
            # The rear foot came straight back: the contact impulse with both ankles held, in the
            # new labels (leg-symmetric or not, the impact needs only the links' masses and
            # lengths, which relabel_params permutes).
            p2 = imp.relabel_params(p)
            catch = imp.solve_case(p2, nq[:10], nqd[:10], "both")
            nqd = catch["qd_plus"]
            loss += catch["loss"]
            seen["catch"] += 1
        else:
            seen["leave" if chosen == 1 else "both"] += 1
        scale = max(np.abs(qd).max(), 1.0)
        err = max(np.abs(xa[:10] - nq[:10]).max(), np.abs(xa[10:20] - nqd[:10]).max()) / scale
        worst["state"] = max(worst["state"], err)
        assert err < RTOL, f"case {n}: post-impact state differs by {err:e}"
        assert after["x_stance"] == pytest.approx(before["A_x[5]"], abs=1e-12)
        # W_impact: the kinetic energy lost, and the potential's change through the instant: the
        # new stance ankle is put on the floor, so the heights shift by the old A5's (the
        # gravity reference y = 0 is the stance ankle): m_tot g A5_y.
        idx = {nm: k for k, nm in enumerate(ref.PARAM_NAMES)}
        m_tot = p[idx["mass_factor"]] * sum(p[idx[f"m[{i}]"]] for i in range(1, 6))
        booked = loss + m_tot * p[idx["g"]] * before["A_y[5]"]
        e_err = abs(after["W_impact"] - booked) / max(before["E_kin"], 1.0)
        worst["energy"] = max(worst["energy"], e_err)
        assert e_err < RTOL, f"case {n}: W_impact {after['W_impact']} vs {loss}"
        # Momentum from the outputs: the jump is the floor's impulses; about the strike point only
        # the rear foot's counts.
        ls = np.array([after["Lambda_stance_x"], after["Lambda_stance_y"]])
        lr = np.array([after["Lambda_rear_x"], after["Lambda_rear_y"]])
        p0 = np.array([before["p_x"], before["p_y"]])
        p1 = np.array([after["p_x"], after["p_y"]])
        dp = np.abs(p1 - p0 - ls - lr).max() / np.abs(p0).max()
        a5 = np.array([before["A_x[5]"], before["A_y[5]"]])
        h0 = before["H_A1"] - (a5[0] * p0[1] - a5[1] * p0[0])  # about the strike point
        r = np.array([after["x_rear"] - after["x_stance"], -a5[1]])
        dh = abs(after["H_A1"] - h0 - (r[0] * lr[1] - r[1] * lr[0])) / max(abs(h0), 1.0)
        worst["p"], worst["H"] = max(worst["p"], dp), max(worst["H"], dh)
        assert dp < 1e-10 and dh < 1e-10, f"case {n}: momentum {dp:e}, {dh:e}"
        if chosen == 1 and after["double_support"] == 0.0:
            assert np.abs(lr).max() == 0.0, "the rear foot left: no impulse on it"
        n += 1
    print(f"worst: {worst}; cases: {seen}")
    assert seen["catch"] + seen["both"] > 0 and sum(seen.values()) == N_CASES
    assert seen["refused"] < N_CASES // 5


def test_cs_and_me_locate_the_first_strike_at_the_same_time(walk_fmu):
    """No inputs, the default start (the swing foot lifted behind): it comes down and strikes."""
    common = dict(stop_time=0.12, output_interval=1e-3, output=["n_strikes", "t_strike", "stance_leg"])
    cs = simulate_fmu(walk_fmu, fmi_type="CoSimulation", **common)
    me_run = simulate_fmu(walk_fmu, fmi_type="ModelExchange", solver="CVode",
                          relative_tolerance=1e-10, **common)
    t_cs = cs["t_strike"][cs["n_strikes"] == 1]
    t_me = me_run["t_strike"][me_run["n_strikes"] == 1]
    assert t_cs.size > 0 and t_me.size > 0, "both runs strike"
    print(f"strike: CS {t_cs[0]:.12f} s, ME {t_me[0]:.12f} s, difference {abs(t_cs[0] - t_me[0]):.2e} s")
    assert 0.02 < t_cs[0] < 0.12
    assert abs(t_cs[0] - t_me[0]) < 1e-6
    assert cs["stance_leg"][-1] == me_run["stance_leg"][-1] == 2
