"""Compare the Rust heel-strike map and leg exchange (fmu-core example `dump_impact`) with the independent
sympy referee in passive_exo5_impact_sympy.py, and check the referee's relabelling symbolically.

Run from the repository root:  python -m pytest tests/python/test_impact_sympy.py

Protocol of `dump_impact` (stdin/stdout, one line per case; see its header):
  in : 67 floats = the 47 parameters, q (10), qd (10): a single-support state at heel strike.
  out: 275 floats = M_e (144), E2 (24), rear-foot-leaves (qd+ 12, Lambda2 2, loss, consistent),
       both-feet-down (qd+ 12, Lambda1 2, Lambda2 2, loss, consistent), chosen case, both consistent,
       relabelled rear-foot-leaves state (qe' 12, qde' 12), relabelled parameters (47).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))

import passive_exo5_impact_sympy as imp  # noqa: E402
import passive_exo5_sympy as ref  # noqa: E402

TARGET = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
BIN = TARGET / "release" / "examples" / "dump_impact"
#: Agreement required (relative, see compare()); the observed worst is printed by the test and
#: recorded in docs/WALKING.md.
RTOL = 1e-10
N_CASES = 30  # the even ones with default parameters, the odd ones perturbed by +-20 %
SEED = 20261218
N_OUT = 144 + 24 + 16 + 18 + 2 + 24 + 47


def _perturbed(rng):
    """Every parameter scaled by a factor in [0.8, 1.2], rest angles shifted by up to 0.2 rad, part
    inertias kept above their point-mass bound (so that I_c > 0)."""
    p = ref.default_params().copy()
    idx = {n: k for k, n in enumerate(ref.PARAM_NAMES)}
    p *= rng.uniform(0.8, 1.2, p.size)
    for i in range(1, 6):
        p[idx[f"phi_rest[{i}]"]] += rng.uniform(-0.2, 0.2)
        m, l = p[idx[f"m[{i}]"]], p[idx[f"l_part[{i}]"]]
        k = idx[f"I_part[{i}]"]
        p[k] = max(p[k], 1.05 * (m / 2) * (l / 2) ** 2)
    return p


def _a5y(p, q):
    return ref.positions(p, q)["A"][4][1]


def heel_strike_state(p, rng):
    """Stance leg leaning forward by alpha, the hip angle phi3 found by bisection so that the swing
    ankle is on the floor (if the perturbed legs allow it; else phi3 = 2 alpha), torso near upright,
    random velocities, reversed if needed so that the swing ankle moves down."""
    idx = {n: k for k, n in enumerate(ref.PARAM_NAMES)}
    q = np.zeros(10)
    alpha = rng.uniform(0.2, 0.45)
    q[0] = math.pi / 2 - alpha
    q[1] = rng.uniform(0.0, 0.15)
    q[3] = rng.uniform(-0.1, 0.05)
    q[5:] = [p[idx[f"xi_rest[{i}]"]] * rng.uniform(0.8, 1.1) for i in range(1, 6)]
    q[4] = math.pi / 2 + rng.uniform(-0.2, 0.2) - q[0] - q[1]
    lo, hi = alpha, 1.6
    ql, qh = q.copy(), q.copy()
    ql[2], qh[2] = lo, hi
    if _a5y(p, ql) < 0 < _a5y(p, qh):
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            q[2] = mid
            lo, hi = (mid, hi) if _a5y(p, q) < 0 else (lo, mid)
        q[2] = 0.5 * (lo + hi)
    else:
        q[2] = 2 * alpha
    qd = np.concatenate([rng.uniform(-3, 3, 5), rng.uniform(-0.3, 0.3, 5)])
    _, E2 = imp.jacobians(p, q)
    if (E2[:, :10] @ qd)[1] > 0:
        qd = -qd
    return q, qd


def make_cases(n=N_CASES, seed=SEED):
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        p = ref.default_params() if k % 2 == 0 else _perturbed(rng)
        q, qd = heel_strike_state(p, rng)
        cases.append((p, q, qd))
    return cases


@pytest.fixture(scope="module")
def cases():
    return make_cases()


@pytest.fixture(scope="module")
def rust_binary():
    cmd = ["cargo", "build", "--release", "-q", "-p", "fmu-core", "--example", "dump_impact"]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if res.returncode != 0:
        pytest.fail(f"`{' '.join(cmd)}` failed (rc={res.returncode}):\n{res.stderr[-4000:]}")
    assert BIN.exists(), f"{BIN} not found after build"
    return BIN


def _parse(vals):
    v = np.array(vals, float)
    out, k = {}, 0
    for name, n in [("Me", 144), ("E2", 24), ("a_qd", 12), ("a_l2", 2), ("a_loss", 1), ("a_ok", 1),
                    ("b_qd", 12), ("b_l1", 2), ("b_l2", 2), ("b_loss", 1), ("b_ok", 1), ("chosen", 1),
                    ("ambiguous", 1), ("r_q", 12), ("r_qd", 12), ("r_p", 47)]:
        out[name] = v[k:k + n]
        k += n
    assert k == N_OUT
    out["Me"] = out["Me"].reshape(12, 12)
    out["E2"] = out["E2"].reshape(2, 12)
    return out


@pytest.fixture(scope="module")
def rust_results(rust_binary, cases):
    stdin = "".join(" ".join(repr(float(x)) for x in np.concatenate([p, q, qd])) + "\n" for p, q, qd in cases)
    res = subprocess.run([str(rust_binary)], input=stdin, capture_output=True, text=True, cwd=REPO, timeout=120)
    assert res.returncode == 0, f"dump_impact failed (rc={res.returncode}):\n{res.stderr[-4000:]}"
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == len(cases)
    out = []
    for ln in lines:
        vals = ln.split()
        assert len(vals) == N_OUT
        out.append(_parse([float(x) for x in vals]))
    return out


def _rel(x, r, scale):
    return float(np.max(np.abs(np.asarray(x) - np.asarray(r))) / scale)


def test_rust_impact_matches_sympy(cases, rust_results):
    worst = {}
    counts = {0: 0, 1: 0, 2: 0}
    n_ambiguous = 0
    losses = []

    def note(key, e, k):
        if not (e <= worst.get(key, (0.0, -1))[0]):
            worst[key] = (e, k)

    for k, ((p, q, qd), x) in enumerate(zip(cases, rust_results)):
        Me = imp.mass_matrix_ext(p, q)
        _, E2 = imp.jacobians(p, q)
        chosen, ambiguous, a, b = imp.heel_strike(p, q, qd)
        note("M_e", _rel(x["Me"], Me, np.max(np.abs(Me))), k)
        note("E2", _rel(x["E2"], E2, np.max(np.abs(E2))), k)
        vscale = np.max(np.abs(qd))
        for tag, s in (("a", a), ("b", b)):
            note(f"{tag} qd+", _rel(x[f"{tag}_qd"], s["qd_plus"], vscale), k)
            lam = np.concatenate([s["lambda1"], s["lambda2"]])
            lam_x = np.concatenate([x["b_l1"] if tag == "b" else np.zeros(2), x[f"{tag}_l2"]])
            note(f"{tag} impulses", _rel(lam_x, lam, np.max(np.abs(lam))), k)
            note(f"{tag} loss", abs(x[f"{tag}_loss"][0] - s["loss"]) / s["T_minus"], k)
            assert bool(x[f"{tag}_ok"][0]) == s["consistent"], f"case {k} {tag}: consistency differs"
            # The referee's own checks: the energy formula and the contact velocities.
            assert abs(s["loss"] - (s["T_minus"] - s["T_plus"])) <= 1e-12 * s["T_minus"]
            assert s["loss"] >= 0
        assert int(x["chosen"][0]) == chosen, f"case {k}: chosen {x['chosen'][0]} vs {chosen}"
        assert bool(x["ambiguous"][0]) == ambiguous
        counts[chosen] += 1
        n_ambiguous += ambiguous
        chosen_loss = a["loss"] if chosen == 1 else b["loss"] if chosen == 2 else float("nan")
        losses.append((k, chosen, a["T_minus"], chosen_loss))
    print("\nworst relative error (case):")
    for key, (e, k) in worst.items():
        print(f"  {key:12s} {e:.2e} ({k})")
    print(f"chosen: none {counts[0]}, rear foot leaves {counts[1]}, both feet down {counts[2]}, "
          f"both consistent {n_ambiguous}")
    for k, c, t, loss in losses[:6]:
        print(f"  case {k}: chosen {c}, T- = {t:.3f} J, lost {loss:.3f} J")
    bad = {key: v for key, v in worst.items() if not v[0] <= RTOL}
    assert not bad, f"disagreement above {RTOL}: {bad}"


def test_relabelling_matches_sympy(cases, rust_results):
    worst = 0.0
    for k, ((p, q, qd), x) in enumerate(zip(cases, rust_results)):
        qe = np.concatenate([q, [0.0, 0.0]])
        a = imp.solve_case(p, q, qd, "leave")
        nq, nqd = imp.relabel(p, qe, a["qd_plus"])
        for j in range(5):
            assert -math.pi < x["r_q"][j] <= math.pi
        dq = np.abs(x["r_q"] - nq)
        dq[:5] = [abs(imp.wrap(d)) for d in (x["r_q"] - nq)[:5]]  # a wrap at +-pi may differ by 2 pi
        worst = max(worst, float(np.max(dq)), _rel(x["r_qd"], nqd, np.max(np.abs(qd))))
        assert np.array_equal(x["r_p"], imp.relabel_params(p)), f"case {k}: relabelled parameters differ"
        # The new stance ankle stands still after the strike.
        assert np.max(np.abs(nqd[10:])) <= 1e-12 * np.max(np.abs(qd))
    print(f"\nrelabelling: worst difference {worst:.2e}")
    assert worst <= RTOL


def test_relabelling_keeps_every_point_symbolically():
    phi_new, residuals = imp.relabel_identity_residuals()
    nonzero = [(name, d) for name, d in residuals if any(c != 0 for c in d)]
    assert not nonzero, f"points that move under the relabelling: {nonzero}"
    assert len(residuals) == 6 + 2 * 5 + 10
    # The affine map, before wrapping: phi' = (phi1+phi2+phi3+phi4 + 2pi, -phi4, -phi3 - 2pi, -phi2,
    # phi5 - phi3 - 2pi); applied twice it is the identity modulo 2 pi.
    phi = sp.symbols("f1:6", real=True)
    twice = [sp.expand(e.subs(dict(zip(phi, phi_new)), simultaneous=True)) for e in phi_new]
    for k in range(5):
        turns = sp.simplify((twice[k] - phi[k]) / (2 * sp.pi))
        assert turns.is_integer, f"phi{k + 1}'' - phi{k + 1} = {twice[k] - phi[k]}"


def test_relabelled_hinge_springs_of_the_knees_and_the_thighs_are_unchanged(cases):
    """The knee and between-thigh springs are physical joints: their energy is the same in both labels
    (hinges 1 and 5 are not the same joints after the exchange; docs/WALKING.md says so)."""
    for p, q, qd in cases:
        pn = imp.relabel_params(p)
        nq, _ = imp.relabel(p, np.concatenate([q, [0, 0]]), np.zeros(12))
        _, _, G = ref._unpack(list(p))
        _, _, Gn = ref._unpack(list(pn))

        def v(G, phi, i):
            return 0.5 * G["c_hinge"][i] * (imp.wrap(phi[i] - G["phi_rest"][i])) ** 2

        old = v(G, q, 1) + v(G, q, 2) + v(G, q, 3)
        new = v(Gn, nq, 1) + v(Gn, nq, 2) + v(Gn, nq, 3)
        assert abs(old - new) <= 1e-12 * max(old, 1e-12)
