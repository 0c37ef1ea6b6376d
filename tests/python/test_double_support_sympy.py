"""Compare the Rust double-support dynamics (fmu-core example `dump_double_support`) with an
independent sympy derivation.

Run from the repository root:  python -m pytest tests/python/test_double_support_sympy.py

The referee: M, h and dV/dq from tests/python/passive_exo5_sympy.py (the single-support referee,
derived from docs/MODEL.md alone); the rear ankle A5(q) from that module's kinematics helper, its
Jacobian J5 by sympy's `jacobian` and J5dot qd as the derivative of J5 qd along qd (both symbolic,
not the closed forms of the Rust module); the constrained equations of docs/WALKING.md §9

    M qdd + h + dV/dq = Q + J5^T lambda,
    J5 qdd = -J5dot qd - 2 alpha (J5 qd) - beta^2 (A5 - anchor),

solved as one 12x12 KKT system by numpy (the Rust module uses a Schur complement).

Protocol of `dump_double_support` (stdin/stdout, one line per case; see its header):
  in : 81 floats = the 47 parameters, q (10), qd (10), tau (5), F (5), anchor (2), alpha, beta.
  out: 37 floats = A5 (2), J5 row-major (20), J5dot qd (2), qdd (10), lambda (2), lambda . (J5 qd).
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

import passive_exo5_sympy as ref  # noqa: E402

TARGET = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
BIN = TARGET / "release" / "examples" / "dump_double_support"
#: Agreement required (relative, see the test); the observed worst is printed and recorded in
#: docs/WALKING.md §9.
RTOL = 1e-9
N_CONSISTENT = 24  # q-dot projected onto the null space of J5, A5 on its anchor
N_OFF = 8  # off the constraint manifold (anchor moved, q-dot not projected): the Baumgarte terms act
SEED = 20261219
N_OUT = 37
IDX = {n: k for k, n in enumerate(ref.PARAM_NAMES)}


class _AnkleDerivation:
    """A5(q), J5 = dA5/dq and J5dot qd = d(J5 qd)/dq qd, lambdified."""

    def __init__(self):
        p = sp.symbols("p0:%d" % ref.N_PARAMS, real=True)
        q = sp.symbols("q0:%d" % ref.N_DOF, real=True)
        qd = sp.symbols("qd0:%d" % ref.N_DOF, real=True)
        _, _, groups = ref._unpack(p)
        _, A, _ = ref._kinematics(q[:5], q[5:], groups["l_part"], sp.cos, sp.sin, sp.pi)
        a5 = sp.Matrix(A[4])
        qv, qdv = sp.Matrix(q), sp.Matrix(qd)
        j5 = a5.jacobian(qv)
        jdot_qd = (j5 * qdv).jacobian(qv) * qdv
        self.fn = sp.lambdify((p, q, qd), [list(a5), list(j5), list(jdot_qd)], modules="numpy", cse=True)

    def __call__(self, pv, q, qd):
        a5, j5, jd = self.fn(pv, q, qd)
        return (np.array(a5, float), np.array(j5, float).reshape(2, ref.N_DOF), np.array(jd, float))


_ANKLE: dict = {}


def ankle(pv, q, qd):
    if "d" not in _ANKLE:
        _ANKLE["d"] = _AnkleDerivation()
    return _ANKLE["d"](pv, q, qd)


def referee(pv, q, qd, tau, force, anchor, alpha, beta):
    """q-dot-dot and lambda from the 12x12 KKT system."""
    M, h, grad_v, _, _ = ref.evaluate(pv, q, qd)
    a5, j5, jd = ankle(pv, q, qd)
    b_link = pv[IDX["b_link[1]"]: IDX["b_link[1]"] + 5]
    d_hinge = pv[IDX["d_hinge[1]"]: IDX["d_hinge[1]"] + 5]
    Q = np.concatenate([tau - d_hinge * qd[:5], force - b_link * qd[5:]])
    kkt = np.zeros((12, 12))
    kkt[:10, :10] = M
    kkt[:10, 10:] = -j5.T
    kkt[10:, :10] = j5
    rhs = np.concatenate([Q - h - grad_v, -jd - 2 * alpha * (j5 @ qd) - beta ** 2 * (a5 - anchor)])
    sol = np.linalg.solve(kkt, rhs)
    return a5, j5, jd, sol[:10], sol[10:]


def _perturbed(rng):
    """Every parameter scaled by a factor in [0.8, 1.2], rest angles shifted by up to 0.2 rad,
    damping on, part inertias kept above their point-mass bound (so that I_c > 0)."""
    p = ref.default_params().copy()
    p *= rng.uniform(0.8, 1.2, p.size)
    for i in range(1, 6):
        p[IDX[f"phi_rest[{i}]"]] += rng.uniform(-0.2, 0.2)
        p[IDX[f"b_link[{i}]"]] = rng.uniform(0.0, 200.0)
        p[IDX[f"d_hinge[{i}]"]] = rng.uniform(0.0, 2.0)
        m, l = p[IDX[f"m[{i}]"]], p[IDX[f"l_part[{i}]"]]
        k = IDX[f"I_part[{i}]"]
        p[k] = max(p[k], 1.05 * (m / 2) * (l / 2) ** 2)
    return p


def _posture(p, rng):
    """The stance leg leaning back from A1, the rear leg spread behind it, the hip angle bisected
    so that A5 is on the floor where the perturbed legs allow it, the torso near upright."""
    q = np.zeros(10)
    lean = rng.uniform(0.1, 0.35)
    q[0] = math.pi / 2 + lean
    q[1] = rng.uniform(0.0, 0.2)
    q[3] = rng.uniform(-0.2, 0.0)
    q[5:] = [p[IDX[f"xi_rest[{i}]"]] * rng.uniform(0.8, 1.1) for i in range(1, 6)]
    q[4] = math.pi / 2 + rng.uniform(-0.2, 0.2) - q[0] - q[1]
    a5y = lambda qq: ref.positions(p, qq)["A"][4][1]  # noqa: E731
    lo, hi = 0.1 - math.pi / 2 - lean, -lean
    ql, qh = q.copy(), q.copy()
    ql[2], qh[2] = lo, hi
    if a5y(ql) > 0 > a5y(qh):
        for _ in range(60):
            q[2] = 0.5 * (lo + hi)
            lo, hi = (q[2], hi) if a5y(q) > 0 else (lo, q[2])
    else:
        q[2] = -2 * lean
    return q


def make_cases(seed=SEED):
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(N_CONSISTENT + N_OFF):
        p = ref.default_params() if k % 2 == 0 else _perturbed(rng)
        q = _posture(p, rng)
        qd = np.concatenate([rng.uniform(-3, 3, 5), rng.uniform(-0.3, 0.3, 5)])
        a5, j5, _ = ankle(p, q, qd)
        anchor = a5.copy()
        if k < N_CONSISTENT:
            qd = qd - j5.T @ np.linalg.solve(j5 @ j5.T, j5 @ qd)
        else:
            anchor = anchor + rng.uniform(-0.01, 0.01, 2)
        tau = rng.uniform(-30, 30, 5)
        force = rng.uniform(-300, 300, 5)
        alpha, beta = (20.0, 20.0) if k % 3 else (rng.uniform(0, 50), rng.uniform(0, 50))
        cases.append((p, q, qd, tau, force, anchor, alpha, beta))
    return cases


@pytest.fixture(scope="module")
def cases():
    return make_cases()


@pytest.fixture(scope="module")
def rust_binary():
    cmd = ["cargo", "build", "--release", "-q", "-p", "fmu-core", "--example", "dump_double_support"]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if res.returncode != 0:
        pytest.fail(f"`{' '.join(cmd)}` failed (rc={res.returncode}):\n{res.stderr[-4000:]}")
    assert BIN.exists(), f"{BIN} not found after build"
    return BIN


@pytest.fixture(scope="module")
def rust_results(rust_binary, cases):
    lines = []
    for p, q, qd, tau, force, anchor, alpha, beta in cases:
        vals = np.concatenate([p, q, qd, tau, force, anchor, [alpha, beta]])
        lines.append(" ".join(repr(float(x)) for x in vals))
    res = subprocess.run([str(rust_binary)], input="\n".join(lines) + "\n", capture_output=True,
                         text=True, cwd=REPO, timeout=120)
    assert res.returncode == 0, res.stderr[-4000:]
    out = [np.array(line.split(), float) for line in res.stdout.splitlines() if line.strip()]
    assert len(out) == len(cases) and all(o.size == N_OUT for o in out)
    return out


def test_double_support_matches_sympy(cases, rust_results):
    worst = {"A5": 0.0, "J5": 0.0, "J5dot qd": 0.0, "qdd": 0.0, "lambda": 0.0, "lambda.v5 (consistent)": 0.0}
    for k, ((p, q, qd, tau, force, anchor, alpha, beta), r) in enumerate(zip(cases, rust_results)):
        a5, j5, jd, qdd, lam = referee(p, q, qd, tau, force, anchor, alpha, beta)
        weight = p[IDX["mass_factor"]] * p[IDX["g"]] * sum(p[IDX[f"m[{i}]"]] for i in range(1, 6))
        got = {"A5": r[0:2], "J5": r[2:22].reshape(2, 10), "J5dot qd": r[22:24], "qdd": r[24:34],
               "lambda": r[34:36]}
        want = {"A5": a5, "J5": j5, "J5dot qd": jd, "qdd": qdd, "lambda": lam}
        scale = {"A5": np.abs(a5).max(), "J5": np.abs(j5).max(), "J5dot qd": max(np.abs(jd).max(), 1.0),
                 "qdd": np.abs(qdd).max(), "lambda": max(np.abs(lam).max(), 1e-3 * weight)}
        for key in want:
            e = np.abs(got[key] - want[key]).max() / scale[key]
            worst[key] = max(worst[key], e)
            assert e < RTOL, f"case {k}: {key} differs by {e:.2e} relative:\n{got[key]}\n{want[key]}"
        if k < N_CONSISTENT:
            # lambda does no work on the null space of J5.
            e = abs(r[36]) / (np.abs(lam).max() * np.abs(qd).max())
            worst["lambda.v5 (consistent)"] = max(worst["lambda.v5 (consistent)"], e)
            assert e < 1e-12, f"case {k}: lambda . v5 = {r[36]}"
    print("worst relative differences: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))


def test_cases_cover_the_posture_and_both_signs_of_the_floor_force(cases, rust_results):
    on_floor = sum(abs(a5y) < 1e-12 for a5y in (ref.positions(c[0], c[1])["A"][4][1] for c in cases))
    lam_y = [r[35] for r in rust_results]
    print(f"{on_floor} of {len(cases)} postures with A5 on the floor; lambda_y from {min(lam_y):.1f} to "
          f"{max(lam_y):.1f} N")
    assert on_floor >= len(cases) // 2
    assert min(lam_y) < 0 < max(lam_y)
