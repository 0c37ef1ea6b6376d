"""Independent symbolic referee for the PassiveExo5 equations of motion.

Derived only from docs/MODEL.md §1 (not from the Rust code):

* q = (phi_1..phi_5, xi_1..xi_5), relative hinge angles and spring-section lengths.
* theta_1 = phi_1, theta_2 = theta_1 + phi_2, theta_3 = theta_2 + pi + phi_3,
  theta_4 = theta_3 + phi_4, theta_5 = theta_2 + phi_5; e_i = (cos theta_i, sin theta_i).
* Chain A1 (origin) -link1-> A2 -link2-> A3 -link3-> A4 -link4-> A5; link 5 from A3 to A6.
  L_i = 2 l_part[i] + xi_i.
* Two weighty parts per link, centres at l/2 and l + xi + l/2 from the link's first hinge.
  Part mass m_ij = mass_factor m[i] / 2; inertia about the part's end = mass_factor I_part[i];
  about its centre I_c = mass_factor I_part[i] - m_ij (l_part[i]/2)^2.
* T = sum_parts 1/2 m |v_c|^2 + 1/2 I_c theta_i'^2
  V = sum_parts m g y_c + sum 1/2 c_hinge[i] (phi_i - phi_rest[i])^2
      + sum 1/2 k_link[i] (xi_i - xi_rest[i])^2
* M(q) q'' + h(q, q') + dV/dq = Q, with M = d^2T/dq'^2, h = (d^2T/dq' dq) q' - dT/dq.

All 47 parameters are sympy symbols (order as in the dump_dynamics protocol):
  g, mass_factor, m[1..5], l_part[1..5], I_part[1..5], xi_rest[1..5], k_link[1..5],
  b_link[1..5], c_hinge[1..5], phi_rest[1..5], d_hinge[1..5]
(b_link and d_hinge do not enter M, h, dV/dq, T, V; they are accepted for protocol symmetry).

Public API:
  PARAM_NAMES, N_PARAMS, default_params(), params_to_vector(p),
  evaluate(params, q, qd) -> (M (10,10), h (10,), gradV (10,), T, V)   numpy arrays / floats
  positions(params, q) -> dict of numeric hinge points and part centres (plain numpy, for checks)
"""

from __future__ import annotations

import math
import time

import numpy as np
import sympy as sp

N_LINKS = 5
N_DOF = 10

_ARRAY_GROUPS = ["m", "l_part", "I_part", "xi_rest", "k_link", "b_link", "c_hinge", "phi_rest", "d_hinge"]
PARAM_NAMES = ["g", "mass_factor"] + [f"{grp}[{i}]" for grp in _ARRAY_GROUPS for i in range(1, 6)]
N_PARAMS = len(PARAM_NAMES)
# NOTE: the brief says "52 parameters" / "72 floats", but its own named list (2 scalars + 9 groups
# of 5) has 47 entries, so a protocol line is 47 + 10 + 10 = 67 floats. The named list is followed.
assert N_PARAMS == 47

_DEFAULTS = {
    "g": 9.81,
    "mass_factor": 1.5,
    "m": [2.91, 8.93, 8.93, 2.91, 28.93],
    "l_part": [0.15, 0.20, 0.20, 0.15, 0.30],
    "I_part": [0.011, 0.060, 0.060, 0.011, 0.434],
    "xi_rest": [0.085, 0.077, 0.077, 0.085, 0.171],
    "k_link": [40000.0] * 5,
    "b_link": [0.0] * 5,
    "c_hinge": [100.0, 100.0, 15.0, 10.0, 0.0],
    "phi_rest": [math.radians(122.0), math.radians(17.0), math.radians(-25.0), math.radians(-68.0), 0.0],
    "d_hinge": [0.0] * 5,
}


def default_params() -> np.ndarray:
    """docs/MODEL.md §1.4 table defaults as a 47-vector in protocol order."""
    return params_to_vector(_DEFAULTS)


def params_to_vector(p) -> np.ndarray:
    """Accept a 47-vector, a dict with array groups ({'m': [..5..], ...}) or flat names ('m[1]')."""
    if isinstance(p, dict):
        out = []
        for name in PARAM_NAMES:
            if name in p:
                out.append(float(p[name]))
                continue
            if "[" in name:
                grp, idx = name[:-1].split("[")
                out.append(float(p[grp][int(idx) - 1]))
            else:
                out.append(float(p[name]))
        return np.array(out, dtype=float)
    v = np.asarray(p, dtype=float).reshape(-1)
    if v.size != N_PARAMS:
        raise ValueError(f"expected {N_PARAMS} parameters, got {v.size}")
    return v


def _unpack(v):
    """Split a parameter sequence (symbols or numbers) into named groups (0-based lists)."""
    g, mf = v[0], v[1]
    groups = {}
    for k, grp in enumerate(_ARRAY_GROUPS):
        groups[grp] = list(v[2 + 5 * k: 2 + 5 * (k + 1)])
    return g, mf, groups


# ----------------------------------------------------------------------------------------------
# Symbolic derivation
# ----------------------------------------------------------------------------------------------

def _angles(phi, pi):
    th1 = phi[0]
    th2 = th1 + phi[1]
    th3 = th2 + pi + phi[2]
    th4 = th3 + phi[3]
    th5 = th2 + phi[4]
    return [th1, th2, th3, th4, th5]


def _kinematics(phi, xi, lp, cos, sin, pi):
    """Hinge points and part centres for either sympy or numpy arithmetic.

    Returns (theta[5], A[6] points, centres: list of (link index, point) for the 10 parts).
    """
    th = _angles(phi, pi)
    e = [(cos(t), sin(t)) for t in th]
    L = [2 * lp[i] + xi[i] for i in range(5)]
    A = [None] * 6
    A[0] = (0 * lp[0], 0 * lp[0])
    for i in range(4):  # A1 -> A2 -> A3 -> A4 -> A5 along links 1..4
        A[i + 1] = (A[i][0] + L[i] * e[i][0], A[i][1] + L[i] * e[i][1])
    A[5] = (A[2][0] + L[4] * e[4][0], A[2][1] + L[4] * e[4][1])  # link 5 from hip A3 to A6
    first_hinge = [A[0], A[1], A[2], A[3], A[2]]
    centres = []
    for i in range(5):
        P = first_hinge[i]
        d1 = lp[i] / 2
        d2 = lp[i] + xi[i] + lp[i] / 2
        centres.append((i, (P[0] + d1 * e[i][0], P[1] + d1 * e[i][1])))
        centres.append((i, (P[0] + d2 * e[i][0], P[1] + d2 * e[i][1])))
    return th, A, centres


class _Derivation:
    def __init__(self):
        t0 = time.perf_counter()
        self.p = sp.symbols("p0:%d" % N_PARAMS, real=True)
        self.q = sp.symbols("q0:%d" % N_DOF, real=True)
        self.qd = sp.symbols("qd0:%d" % N_DOF, real=True)
        g, mf, G = _unpack(self.p)
        m, lp, Ip = G["m"], G["l_part"], G["I_part"]
        xr, kl, ch, pr = G["xi_rest"], G["k_link"], G["c_hinge"], G["phi_rest"]
        phi, xi = self.q[:5], self.q[5:]
        q, qd = sp.Matrix(self.q), sp.Matrix(self.qd)

        th, A, centres = _kinematics(phi, xi, lp, sp.cos, sp.sin, sp.pi)

        T = sp.Integer(0)
        Vg = sp.Integer(0)
        for i, (cx, cy) in centres:
            mij = mf * m[i] / 2
            Ic = mf * Ip[i] - mij * (lp[i] / 2) ** 2
            # velocity of the centre: v = J(q) q'  (exact time derivative of the position)
            vx = sum(sp.diff(cx, q[k]) * qd[k] for k in range(N_DOF))
            vy = sum(sp.diff(cy, q[k]) * qd[k] for k in range(N_DOF))
            w = sum(sp.diff(th[i], q[k]) * qd[k] for k in range(N_DOF))
            T += sp.Rational(1, 2) * mij * (vx ** 2 + vy ** 2) + sp.Rational(1, 2) * Ic * w ** 2
            Vg += mij * g * cy
        Vs = sum(sp.Rational(1, 2) * ch[i] * (phi[i] - pr[i]) ** 2 for i in range(5))
        Vs += sum(sp.Rational(1, 2) * kl[i] * (xi[i] - xr[i]) ** 2 for i in range(5))
        V = Vg + Vs

        # M = Hessian of T in q'. T is a quadratic form in q', so M does not depend on q'.
        dT_dqd = [sp.diff(T, qd[j]) for j in range(N_DOF)]
        Mmat = sp.Matrix(N_DOF, N_DOF, lambda r, c: sp.diff(dT_dqd[r], qd[c]))
        # Symmetric by construction (mixed partials); use the upper triangle for both halves.
        for r in range(N_DOF):
            for c in range(r):
                Mmat[r, c] = Mmat[c, r]
        # h = (d^2 T / dq' dq) q' - dT/dq. Since dT/dq' = M(q) q':  d/dq_k (M q')_r = sum_j dM_rj/dq_k q'_j
        # and dT/dq_r = 1/2 q'^T (dM/dq_r) q'. Computed from the same T (not via Christoffel symbols).
        dT_dq = [sp.diff(T, q[r]) for r in range(N_DOF)]
        h = []
        for r in range(N_DOF):
            term = sum(sp.diff(dT_dqd[r], q[k]) * qd[k] for k in range(N_DOF))
            h.append(term - dT_dq[r])
        gradV = [sp.diff(V, q[r]) for r in range(N_DOF)]

        self.T, self.V, self.M, self.h, self.gradV = T, V, Mmat, h, gradV
        t1 = time.perf_counter()
        args = (self.p, self.q, self.qd)
        out = [list(Mmat), h, gradV, [T, V]]
        self.fn = sp.lambdify(args, out, modules="numpy", cse=True)
        self.fn_T = sp.lambdify(args, T, modules="numpy", cse=True)
        self.fn_V = sp.lambdify((self.p, self.q), V, modules="numpy", cse=True)
        t2 = time.perf_counter()
        self.derive_seconds = t1 - t0
        self.lambdify_seconds = t2 - t1


_CACHE: dict = {}


def derivation() -> _Derivation:
    """The (cached, per process) symbolic derivation."""
    if "d" not in _CACHE:
        _CACHE["d"] = _Derivation()
    return _CACHE["d"]


def evaluate(params, q, qd):
    """Return (M (10,10), h (10,), gradV (10,), T, V) at the given state."""
    d = derivation()
    pv = params_to_vector(params)
    qv = np.asarray(q, dtype=float).reshape(N_DOF)
    qdv = np.asarray(qd, dtype=float).reshape(N_DOF)
    Mflat, h, gv, (T, V) = d.fn(pv, qv, qdv)
    M = np.array([float(x) for x in Mflat]).reshape(N_DOF, N_DOF)
    return (M, np.array([float(x) for x in h]), np.array([float(x) for x in gv]), float(T), float(V))


def kinetic_energy(params, q, qd) -> float:
    return float(derivation().fn_T(params_to_vector(params), np.asarray(q, float), np.asarray(qd, float)))


def potential_energy(params, q) -> float:
    return float(derivation().fn_V(params_to_vector(params), np.asarray(q, float)))


# ----------------------------------------------------------------------------------------------
# Plain numeric kinematics (no sympy) — used by the self-checks for an independent T via
# finite differences of positions.
# ----------------------------------------------------------------------------------------------

def positions(params, q):
    pv = params_to_vector(params)
    g, mf, G = _unpack(list(pv))
    qv = np.asarray(q, dtype=float)
    th, A, centres = _kinematics(list(qv[:5]), list(qv[5:]), G["l_part"], math.cos, math.sin, math.pi)
    return {"theta": np.array(th), "A": np.array(A), "centres": [(i, np.array(c)) for i, c in centres]}


def numeric_energies_fd(params, q, qd, eps=1e-6):
    """T and V by plain numerics: centre velocities by central differences of positions along q + t qd."""
    pv = params_to_vector(params)
    g, mf, G = _unpack(list(pv))
    m, lp, Ip = G["m"], G["l_part"], G["I_part"]
    q = np.asarray(q, float)
    qd = np.asarray(qd, float)
    Pp = positions(pv, q + eps * qd)
    Pm = positions(pv, q - eps * qd)
    P0 = positions(pv, q)
    T = 0.0
    V = 0.0
    w = (Pp["theta"] - Pm["theta"]) / (2 * eps)
    for (i, cp), (_, cm), (_, c0) in zip(Pp["centres"], Pm["centres"], P0["centres"]):
        mij = mf * m[i] / 2
        Ic = mf * Ip[i] - mij * (lp[i] / 2) ** 2
        v = (cp - cm) / (2 * eps)
        T += 0.5 * mij * v @ v + 0.5 * Ic * w[i] ** 2
        V += mij * g * c0[1]
    for i in range(5):
        V += 0.5 * G["c_hinge"][i] * (q[i] - G["phi_rest"][i]) ** 2
        V += 0.5 * G["k_link"][i] * (q[5 + i] - G["xi_rest"][i]) ** 2
    return T, V


if __name__ == "__main__":
    t = time.perf_counter()
    d = derivation()
    print(f"derivation {d.derive_seconds:.2f} s, lambdify {d.lambdify_seconds:.2f} s, "
          f"total {time.perf_counter() - t:.2f} s")
    q0 = np.array([math.pi / 2, 0, 0, 0, 0] + _DEFAULTS["xi_rest"])
    M, h, gV, T, V = evaluate(default_params(), q0, np.zeros(10))
    np.set_printoptions(precision=6, suppress=True, linewidth=160)
    print("M=\n", M)
    print("gradV=", gV)
