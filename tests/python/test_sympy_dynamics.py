"""Compare the Rust PassiveExo5 dynamics (fmu-core example `dump_dynamics`) with the independent sympy
referee in passive_exo5_sympy.py, and check the referee itself.

Run from the repository root:  python -m pytest tests/python/test_sympy_dynamics.py

Protocol of `dump_dynamics` (stdin/stdout, one line per case):
  in : 67 floats = the 47 parameters PARAM_NAMES (g, mass_factor, m[1..5], l_part[1..5], I_part[1..5],
       xi_rest[1..5], k_link[1..5], b_link[1..5], c_hinge[1..5], phi_rest[1..5], d_hinge[1..5]),
       then q (phi1..5, xi1..5), then qd (10 values).
  out: M row-major (100), h (10), gradV (10), T, V  = 122 floats
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))

import passive_exo5_sympy as ref  # noqa: E402

BIN = REPO / "target" / "release" / "examples" / "dump_dynamics"
#: Agreement of the Rust dynamics with the referee, relative to the largest entry of each of M, h,
#: gradV and to |T|, |V| (with the floors of relative_errors): the README's and DESIGN.md's "to 1e-13
#: relative". Observed at the 60 states: at most 1.3e-15 (h, a perturbed case), M 4.2e-16, gradV
#: 2.1e-16, T 8.9e-16, V 4.2e-16; medians 1e-17 to 3e-16. So the margin is about 80.
RTOL = 1e-13
N_CASES = 60  # half default parameters, half perturbed
SEED = 20240611
N_OUT = 100 + 10 + 10 + 2
N_PAD = 0  # no unused slots between the 47 parameters and q
N_IN = ref.N_PARAMS + N_PAD + 20
assert N_IN == 67


# ----------------------------------------------------------------------------------------------
# Test cases
# ----------------------------------------------------------------------------------------------

def _perturbed_params(rng: np.random.Generator) -> np.ndarray:
    """Every parameter independently scaled by a factor in [0.7, 1.3]; parameters whose default is 0
    (b_link, d_hinge, phi_rest[2..5]) get a non-zero value instead, phi_rest also an additive +-0.3 rad.
    Part inertias are resampled until the centroidal inertia I_c stays positive (physical)."""
    names = ref.PARAM_NAMES
    p = ref.default_params().copy()
    idx = {n: k for k, n in enumerate(names)}
    for k, n in enumerate(names):
        p[k] *= rng.uniform(0.7, 1.3)
    for i in range(1, 6):
        p[idx[f"phi_rest[{i}]"]] += rng.uniform(-0.3, 0.3)
        p[idx[f"b_link[{i}]"]] = rng.uniform(0.0, 200.0)
        p[idx[f"d_hinge[{i}]"]] = rng.uniform(0.0, 5.0)
        m, l = p[idx[f"m[{i}]"]], p[idx[f"l_part[{i}]"]]
        I_min = 1.05 * (m / 2) * (l / 2) ** 2  # about the end, so that I_c > 0
        I_def = ref.default_params()[idx[f"I_part[{i}]"]]
        while p[idx[f"I_part[{i}]"]] < I_min:
            p[idx[f"I_part[{i}]"]] = I_def * rng.uniform(0.7, 1.3) + rng.uniform(0.0, I_min)
    return p


def _random_state(rng: np.random.Generator):
    phi = rng.uniform(-math.pi, math.pi, 5)
    phi[0] = math.pi / 2 + rng.uniform(-1.0, 1.0)
    xi = rng.uniform(0.03, 0.25, 5)
    dphi = rng.uniform(-5.0, 5.0, 5)
    dxi = rng.uniform(-1.0, 1.0, 5)
    return np.concatenate([phi, xi]), np.concatenate([dphi, dxi])


def make_cases(n=N_CASES, seed=SEED):
    rng = np.random.default_rng(seed)
    cases = []
    for k in range(n):
        p = ref.default_params() if k < n // 2 else _perturbed_params(rng)
        q, qd = _random_state(rng)
        cases.append((p, q, qd))
    return cases


CASES = make_cases()


@pytest.fixture(scope="module")
def reference():
    return [ref.evaluate(p, q, qd) for p, q, qd in CASES]


# ----------------------------------------------------------------------------------------------
# Comparison
# ----------------------------------------------------------------------------------------------

def _v_char(p):
    """Characteristic size of the potential energy: g * total mass * longest link (J)."""
    pv = ref.params_to_vector(p)
    g, mf, G = ref._unpack(list(pv))
    return abs(g) * mf * sum(G["m"]) * max(2 * l for l in G["l_part"])


def relative_errors(p, qd, r, x):
    """Relative errors of x = (M, h, gradV, T, V) against the reference r (same layout)."""
    M_r, h_r, g_r, T_r, V_r = r
    M_x, h_x, g_x, T_x, V_x = x
    sM = np.max(np.abs(M_r))
    sh = max(np.max(np.abs(h_r)), 1e-12 * sM * float(qd @ qd), 1e-300)
    sg = max(np.max(np.abs(g_r)), 1e-300)
    sT = max(abs(T_r), 1e-12 * sM * float(qd @ qd), 1e-300)
    sV = max(abs(V_r), 1e-3 * _v_char(p), 1e-300)
    return {
        "M": float(np.max(np.abs(M_x - M_r)) / sM),
        "h": float(np.max(np.abs(h_x - h_r)) / sh),
        "gradV": float(np.max(np.abs(g_x - g_r)) / sg),
        "T": abs(T_x - T_r) / sT,
        "V": abs(V_x - V_r) / sV,
    }


def compare(p, qd, r, x, rtol=RTOL):
    """(ok, errors): ok iff every relative error is <= rtol (NaN counts as failure)."""
    err = relative_errors(p, qd, r, x)
    ok = all(e <= rtol for e in err.values())  # NaN <= rtol is False
    return ok, err


def describe_diff(r, x, top=12):
    """Human-readable list of the worst per-entry differences (for failure messages)."""
    names = [f"M[{i},{j}]" for i in range(10) for j in range(10)]
    names += [f"h[{i}]" for i in range(10)] + [f"gradV[{i}]" for i in range(10)] + ["T", "V"]
    fr = np.concatenate([r[0].ravel(), r[1], r[2], [r[3], r[4]]])
    fx = np.concatenate([x[0].ravel(), x[1], x[2], [x[3], x[4]]])
    d = np.abs(fx - fr)
    order = np.argsort(-np.nan_to_num(d, nan=np.inf))[:top]
    lines = [f"  {names[k]:>12}: ref={fr[k]!r:>24} rust={fx[k]!r:>24} diff={d[k]:.3e}" for k in order if d[k] > 0]
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Rust side
# ----------------------------------------------------------------------------------------------

def _fmt_line(p, q, qd):
    vals = np.concatenate([ref.params_to_vector(p), np.full(N_PAD, np.nan), q, qd])
    assert vals.size == N_IN
    return " ".join(repr(float(v)) for v in vals)


def _parse_out(vals):
    a = np.array(vals, dtype=float)
    return (a[:100].reshape(10, 10), a[100:110], a[110:120], float(a[120]), float(a[121]))


@pytest.fixture(scope="module")
def rust_binary():
    cmd = ["cargo", "build", "--release", "-q", "-p", "fmu-core", "--example", "dump_dynamics"]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if res.returncode != 0:
        pytest.fail(f"`{' '.join(cmd)}` failed (rc={res.returncode}):\n{res.stderr[-4000:]}")
    assert BIN.exists(), f"{BIN} not found after build"
    return BIN


def run_rust(binary, cases):
    stdin = "".join(_fmt_line(p, q, qd) + "\n" for p, q, qd in cases)
    res = subprocess.run([str(binary)], input=stdin, capture_output=True, text=True, cwd=REPO, timeout=120)
    assert res.returncode == 0, f"dump_dynamics failed (rc={res.returncode}):\n{res.stderr[-4000:]}"
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    assert len(lines) == len(cases), (
        f"dump_dynamics printed {len(lines)} lines for {len(cases)} cases "
        f"(each input line has {N_IN} floats); stderr:\n{res.stderr[-2000:]}")
    out = []
    for k, ln in enumerate(lines):
        vals = ln.split()
        assert len(vals) == N_OUT, f"case {k}: expected {N_OUT} floats, got {len(vals)}"
        out.append(_parse_out([float(v) for v in vals]))
    return out


@pytest.fixture(scope="module")
def rust_results(rust_binary):
    return run_rust(rust_binary, CASES)


# ----------------------------------------------------------------------------------------------
# Referee vs Rust
# ----------------------------------------------------------------------------------------------

def test_rust_matches_sympy(reference, rust_results):
    worst = {k: (0.0, -1) for k in ("M", "h", "gradV", "T", "V")}
    failures = []
    for k, ((p, q, qd), r, x) in enumerate(zip(CASES, reference, rust_results)):
        ok, err = compare(p, qd, r, x)
        for key, e in err.items():
            if not (e <= worst[key][0]):
                worst[key] = (e, k)
        if not ok:
            failures.append((k, err, describe_diff(r, x)))
    summary = ", ".join(f"{k}={e:.2e} (case {c})" for k, (e, c) in worst.items())
    print("worst relative errors:", summary)
    if failures:
        msg = [f"{len(failures)}/{len(CASES)} cases disagree beyond {RTOL:g}; worst: {summary}"]
        for k, err, diff in failures[:4]:
            kind = "default" if k < N_CASES // 2 else "perturbed"
            msg.append(f"case {k} ({kind} params): " + ", ".join(f"{a}={b:.2e}" for a, b in err.items()))
            msg.append(diff)
        pytest.fail("\n".join(msg))


def test_comparison_detects_small_error_in_rust_output(reference, rust_results):
    """The referee is not vacuous: a 1e-6 relative change of one M entry must be flagged, and so
    must a change of 1e-12 of the largest entry (ten times RTOL)."""
    k = 0
    p, q, qd = CASES[k]
    M, h, gV, T, V = rust_results[k]
    off = np.abs(M - np.diag(np.diag(M)))
    i, j = np.unravel_index(np.argmax(off), M.shape)
    M_bad = M.copy()
    M_bad[i, j] *= 1.0 + 1e-6
    ok, err = compare(p, qd, reference[k], (M_bad, h, gV, T, V))
    assert not ok, f"perturbing M[{i},{j}] by 1e-6 was not detected: {err}"
    i, j = np.unravel_index(np.argmax(np.abs(M)), M.shape)
    M_bad = M.copy()
    M_bad[i, j] *= 1.0 + 10 * RTOL
    ok, err = compare(p, qd, reference[k], (M_bad, h, gV, T, V))
    assert not ok, f"perturbing M[{i},{j}] by {10 * RTOL:g} was not detected: {err}"
    ok_h, _ = compare(p, qd, reference[k], (M, h * (1 + 1e-6 * (np.arange(10) == 3)), gV, T, V))
    assert not ok_h, "perturbing h[3] by 1e-6 was not detected"


def test_comparison_detects_small_error_reference_only(reference):
    """Same non-vacuity check against the reference itself (runs without the Rust binary)."""
    for k in (0, N_CASES - 1):
        p, q, qd = CASES[k]
        r = reference[k]
        assert compare(p, qd, r, r)[0]
        M = r[0].copy()
        M[0, 1] *= 1 + 1e-6
        assert not compare(p, qd, r, (M,) + r[1:])[0]
        g = r[2].copy()
        g[7] *= 1 + 1e-6
        assert not compare(p, qd, r, r[:2] + (g,) + r[3:])[0]
        assert not compare(p, qd, r, r[:3] + (r[3] * (1 + 1e-6), r[4]))[0]
        assert not compare(p, qd, r, (r[0] * np.nan,) + r[1:])[0]


# ----------------------------------------------------------------------------------------------
# Referee self-checks (no Rust needed)
# ----------------------------------------------------------------------------------------------

def test_sympy_mass_matrix_spd_and_energy(reference):
    for k, ((p, q, qd), (M, h, gV, T, V)) in enumerate(zip(CASES, reference)):
        sM = np.max(np.abs(M))
        assert np.max(np.abs(M - M.T)) <= 1e-14 * sM, f"case {k}: M not symmetric"
        ev = np.linalg.eigvalsh(M)
        assert ev[0] > 0, f"case {k}: M not positive definite, eigenvalues {ev}"
        np.linalg.cholesky(M)
        Tq = 0.5 * qd @ M @ qd
        assert abs(T - Tq) <= 1e-12 * max(abs(T), 1e-300), f"case {k}: T={T!r} but 0.5 qd'Mqd={Tq!r}"


def test_sympy_energies_match_plain_numeric_kinematics():
    """T and V against a numpy-only computation (velocities by differencing positions)."""
    for k, (p, q, qd) in enumerate(CASES[:: 6]):
        M, h, gV, T, V = ref.evaluate(p, q, qd)
        Tn, Vn = ref.numeric_energies_fd(p, q, qd, eps=1e-5)
        assert abs(T - Tn) <= 1e-8 * abs(T), (k, T, Tn)
        assert abs(V - Vn) <= 1e-12 * max(abs(V), _v_char(p)), (k, V, Vn)


def _grad_fd(f, x, eps):
    g = np.zeros_like(x)
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = eps
        # 4th-order central difference
        g[i] = (-f(x + 2 * e) + 8 * f(x + e) - 8 * f(x - e) + f(x - 2 * e)) / (12 * eps)
    return g


def test_sympy_euler_lagrange_by_finite_differences():
    """M q'' + h must equal d/dt(dT/dq') - dT/dq computed by finite differences of T alone."""
    rng = np.random.default_rng(7)
    for k, (p, q, qd) in enumerate(CASES[:: 5]):
        M, h, gV, T, V = ref.evaluate(p, q, qd)
        qdd = np.concatenate([rng.uniform(-20, 20, 5), rng.uniform(-3, 3, 5)])

        def Tf(qq, vv):
            return ref.kinetic_energy(p, qq, vv)

        def momentum(t):
            qq = q + t * qd + 0.5 * t * t * qdd
            vv = qd + t * qdd
            # T is quadratic in q': a central difference of its gradient is exact up to rounding
            return _grad_fd(lambda v: Tf(qq, v), vv, 1e-2)

        dt = 1e-4
        dpdt = (-momentum(2 * dt) + 8 * momentum(dt) - 8 * momentum(-dt) + momentum(-2 * dt)) / (12 * dt)
        dTdq = _grad_fd(lambda x: Tf(x, qd), q, 1e-4)
        el = dpdt - dTdq
        lhs = M @ qdd + h
        scale = np.max(np.abs(el))
        assert np.max(np.abs(lhs - el)) <= 1e-6 * scale, (k, np.max(np.abs(lhs - el)) / scale)
        # M alone: Hessian of T in q' by differences
        Hfd = np.array([_grad_fd(lambda v: _grad_fd(lambda w: Tf(q, w), v, 1e-2)[i], qd, 1e-2)
                        for i in range(10)])
        assert np.max(np.abs(Hfd - M)) <= 1e-8 * np.max(np.abs(M)), k
        # gradV by differences of the plain-numeric V
        gfd = _grad_fd(lambda x: ref.numeric_energies_fd(p, x, qd)[1], q, 1e-4)
        assert np.max(np.abs(gfd - gV)) <= 1e-7 * np.max(np.abs(gV)), (k, gfd, gV)


def test_sympy_standing_upright_static():
    """phi = (pi/2, 0, 0, 0, 0), xi = xi_rest, default params: gravity has no moment about any hinge (all links
    vertical), so the hinge rows of dV/dq are the hinge springs' c_i (phi_i - phi_rest_i) alone;
    dV/dxi_i = +-g * (mass beyond the spring of link i), + where the link points up."""
    p = ref.default_params()
    d = ref._DEFAULTS
    g, mf = d["g"], d["mass_factor"]
    part = [mf * mi / 2 for mi in d["m"]]  # one part of each link
    q = np.array([math.pi / 2, 0, 0, 0, 0] + d["xi_rest"])
    M, h, gV, T, V = ref.evaluate(p, q, np.zeros(10))
    springs = [c * (qi - r) for c, qi, r in zip(d["c_hinge"], q[:5], d["phi_rest"])]
    assert any(abs(s) > 1.0 for s in springs), "the default springs are preloaded upright"
    assert np.allclose(gV[:5], springs, rtol=0, atol=1e-12)
    assert np.all(h == 0) and T == 0
    beyond = [
        part[0] + 2 * (part[1] + part[2] + part[3] + part[4]),  # link 1 up: everything above lifts
        part[1] + 2 * (part[2] + part[3] + part[4]),  # link 2 up: hip, swing leg, torso
        part[2] + 2 * part[3],  # link 3 down: lower swing thigh part and swing shin
        part[3],  # link 4 down
        part[4],  # torso up
    ]
    sign = [1, 1, -1, -1, 1]
    for i in range(5):
        assert gV[5 + i] == pytest.approx(sign[i] * g * beyond[i], rel=1e-13), i
        # translational inertia of the spring coordinate = mass carried beyond it
        assert M[5 + i, 5 + i] == pytest.approx(beyond[i], rel=1e-13), i
    # equilibrium compression of the stance shin under the gravity load (docs/MODEL.md §1 and
    # DESIGN.md: 18.8 mm, asserted at that rounding; the value is 18.82 mm)
    assert g * beyond[0] / d["k_link"][0] == pytest.approx(0.0188, abs=0.05e-3)


def test_sympy_h_structure():
    """h is quadratic in q' and holds no xi'xi' terms (docs/MODEL.md §1.3): h = 0 when only the springs move."""
    for k, (p, q, qd) in enumerate(CASES[::7]):
        M, h, gV, T, V = ref.evaluate(p, q, qd)
        h2 = ref.evaluate(p, q, 2 * qd)[1]
        assert np.max(np.abs(h2 - 4 * h)) <= 1e-13 * np.max(np.abs(h)), k
        qd_xi = qd.copy()
        qd_xi[:5] = 0
        h_xi = ref.evaluate(p, q, qd_xi)[1]
        assert np.max(np.abs(h_xi)) <= 1e-13 * np.max(np.abs(M)) * float(qd_xi @ qd_xi), (k, h_xi)


def test_derivation_time():
    d = ref.derivation()
    total = d.derive_seconds + d.lambdify_seconds
    print(f"sympy derivation {d.derive_seconds:.1f} s + lambdify {d.lambdify_seconds:.1f} s")
    assert total < 90


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-v", "-s"]))
