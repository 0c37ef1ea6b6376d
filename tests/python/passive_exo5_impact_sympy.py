"""Independent symbolic referee for the PassiveExo5 heel-strike map and leg exchange (docs/WALKING.md).

Derived from docs/MODEL.md §1 and the impact model of docs/WALKING.md, not from the Rust code. The
kinematics (hinge points and part centres of MODEL.md §1.1) come from passive_exo5_sympy._kinematics;
everything else is derived here:

* extended coordinates q_e = (q, x0, y0): every point is (x0, y0) + p(q);
* T_e = sum over the ten parts of 1/2 m |v_c|^2 + 1/2 I_c theta_i'^2 with v_c = d/dt of the extended
  position; M_e = the Hessian of T_e in q_e' (12 x 12);
* E1 = d(A1 + (x0, y0))/dq_e, E2 = d(A5 + (x0, y0))/dq_e (2 x 12), by sympy's jacobian;
* the impact cases solved numerically as one KKT system each (numpy, not the Schur complement the
  Rust code uses):  [M_e  -E^T; E  0] [qe'+; Lambda] = [M_e qe'-; 0];
* the leg exchange from the geometry alone: new link j is old link perm[j] run the other way
  (theta'_j = theta_perm[j] + pi for the legs, theta'_5 = theta_5), and the new relative angles follow
  from inverting MODEL.md's theta definitions. relabel_identity_residuals() checks symbolically that
  every hinge point, spring end and part centre is the same point before and after.

Public API:
  derivation()                       cached symbolic derivation (lambdified once per process)
  mass_matrix_ext(params, q)         M_e (12, 12)
  jacobians(params, q)               (E1, E2), each (2, 12)
  solve_case(params, q, qd, case)    case 'leave' or 'both' -> dict(qd_plus, lambda1, lambda2, loss,
                                     consistent)
  heel_strike(params, q, qd)         -> (chosen 0/1/2, both_consistent, leave, both)
  relabel(params, qe, qde)           -> (qe', qde') in the new labels, angles in (-pi, pi]
  relabel_params(params)             the parameter vector in the new labels
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))

from passive_exo5_sympy import N_PARAMS, PARAM_NAMES, _kinematics, _unpack, params_to_vector  # noqa: E402

NE = 12
#: New link j is the physical link of old label PERM[j] (0-based); links 0..3 are run the other way.
PERM = [3, 2, 1, 0, 4]
REVERSED = [True, True, True, True, False]


def wrap(x: float) -> float:
    """Angle into (-pi, pi]."""
    y = math.fmod(x + math.pi, 2 * math.pi)
    if y <= 0:
        y += 2 * math.pi
    return y - math.pi


def _new_phi_from_theta(th_new, pi):
    """Invert MODEL.md's theta_1 = phi_1, theta_2 = theta_1 + phi_2, theta_3 = theta_2 + pi + phi_3,
    theta_4 = theta_3 + phi_4, theta_5 = theta_2 + phi_5."""
    t1, t2, t3, t4, t5 = th_new
    return [t1, t2 - t1, t3 - t2 - pi, t4 - t3, t5 - t2]


def _relabel_theta(th, pi):
    """New absolute directions: new link j is old link PERM[j], reversed (+pi) for the legs."""
    return [th[PERM[j]] + (pi if REVERSED[j] else 0) for j in range(5)]


class _Derivation:
    def __init__(self):
        t0 = time.perf_counter()
        self.p = sp.symbols("p0:%d" % N_PARAMS, real=True)
        self.q = sp.symbols("q0:10", real=True)
        x0, y0 = sp.symbols("x0 y0", real=True)
        self.qe = list(self.q) + [x0, y0]
        self.qde = sp.symbols("qd0:%d" % NE, real=True)
        g, mf, G = _unpack(self.p)
        m, lp, Ip = G["m"], G["l_part"], G["I_part"]
        phi, xi = self.q[:5], self.q[5:]
        th, A, centres = _kinematics(phi, xi, lp, sp.cos, sp.sin, sp.pi)
        qe, qde = self.qe, self.qde

        def rate(expr):
            return sum(sp.diff(expr, qe[k]) * qde[k] for k in range(NE))

        T = sp.Integer(0)
        for i, (cx, cy) in centres:
            mij = mf * m[i] / 2
            Ic = mf * Ip[i] - mij * (lp[i] / 2) ** 2
            vx, vy = rate(cx + x0), rate(cy + y0)
            T += sp.Rational(1, 2) * mij * (vx ** 2 + vy ** 2) + sp.Rational(1, 2) * Ic * rate(th[i]) ** 2
        dT = [sp.diff(T, qde[r]) for r in range(NE)]
        Me = sp.Matrix(NE, NE, lambda r, c: sp.diff(dT[r], qde[c]) if c >= r else 0)
        for r in range(NE):
            for c in range(r):
                Me[r, c] = Me[c, r]
        a1 = sp.Matrix([A[0][0] + x0, A[0][1] + y0])
        a5 = sp.Matrix([A[4][0] + x0, A[4][1] + y0])
        E1 = a1.jacobian(sp.Matrix(qe))
        E2 = a5.jacobian(sp.Matrix(qe))
        assert not (Me.free_symbols | E2.free_symbols) & {x0, y0}, "M_e and E2 must not depend on x0, y0"
        self.T, self.Me, self.E1, self.E2 = T, Me, E1, E2
        self.th, self.A, self.centres = th, A, centres
        t1 = time.perf_counter()
        args = (self.p, self.q)
        self.fn = sp.lambdify(args, [list(Me), list(E1), list(E2), [A[4][0], A[4][1]]], modules="numpy", cse=True)
        self.derive_seconds = t1 - t0
        self.lambdify_seconds = time.perf_counter() - t1


_CACHE: dict = {}


def derivation() -> _Derivation:
    if "d" not in _CACHE:
        _CACHE["d"] = _Derivation()
    return _CACHE["d"]


def _eval(params, q):
    pv = params_to_vector(params)
    Me, E1, E2, a5 = derivation().fn(pv, np.asarray(q, float))
    f = np.vectorize(float)
    return (f(np.array(Me, dtype=object)).reshape(NE, NE), f(np.array(E1, dtype=object)).reshape(2, NE),
            f(np.array(E2, dtype=object)).reshape(2, NE), np.array([float(a5[0]), float(a5[1])]))


def mass_matrix_ext(params, q):
    return _eval(params, q)[0]


def jacobians(params, q):
    _, E1, E2, _ = _eval(params, q)
    return E1, E2


def solve_case(params, q, qd, case):
    """qd: the 10 single-support velocities (base at rest) or 12 extended ones."""
    Me, E1, E2, _ = _eval(params, q)
    qdm = np.zeros(NE)
    qd = np.asarray(qd, float)
    qdm[: qd.size] = qd
    E = E2 if case == "leave" else np.vstack([E1, E2])
    nc = E.shape[0]
    K = np.zeros((NE + nc, NE + nc))
    K[:NE, :NE] = Me
    K[:NE, NE:] = -E.T
    K[NE:, :NE] = E
    rhs = np.concatenate([Me @ qdm, np.zeros(nc)])
    sol = np.linalg.solve(K, rhs)
    qdp, lam = sol[:NE], sol[NE:]
    lam1 = np.zeros(2) if case == "leave" else lam[:2]
    lam2 = lam[-2:]
    d = qdp - qdm
    loss = 0.5 * d @ Me @ d
    if case == "leave":
        consistent = lam2[1] > 0 and qdp[11] > 0
    else:
        consistent = lam1[1] >= 0 and lam2[1] > 0
    return {"qd_plus": qdp, "lambda1": lam1, "lambda2": lam2, "loss": float(loss),
            "consistent": bool(consistent), "T_minus": float(0.5 * qdm @ Me @ qdm),
            "T_plus": float(0.5 * qdp @ Me @ qdp)}


def heel_strike(params, q, qd):
    """(chosen: 0 none, 1 rear foot leaves, 2 both feet down; both consistent; leave; both)."""
    a = solve_case(params, q, qd, "leave")
    b = solve_case(params, q, qd, "both")
    chosen = 1 if a["consistent"] else (2 if b["consistent"] else 0)
    return chosen, a["consistent"] and b["consistent"], a, b


# ----------------------------------------------------------------------------------------------
# Leg exchange
# ----------------------------------------------------------------------------------------------

def relabel_params(params):
    """Link parameters follow the physical links (new j = old PERM[j]); the knee hinges exchange
    with their rest angles negated, hinge 3's rest angle is negated (phi3' = -phi3), hinges 1 and 5
    keep their labels' values (see docs/WALKING.md)."""
    pv = list(params_to_vector(params))
    out = pv[:2]
    _, _, G = _unpack(pv)
    for grp in ["m", "l_part", "I_part", "xi_rest", "k_link", "b_link"]:
        out += [G[grp][PERM[j]] for j in range(5)]
    c, r, d = G["c_hinge"], G["phi_rest"], G["d_hinge"]
    out += [c[0], c[3], c[2], c[1], c[4]]
    out += [r[0], -r[3], -r[2], -r[1], r[4]]
    out += [d[0], d[3], d[2], d[1], d[4]]
    return np.array(out, float)


def relabel(params, qe, qde):
    """The new labels' extended state: angles from the geometry (theta'), wrapped into (-pi, pi];
    xi permuted; the base moved to the old A5, its velocity E2 qe'."""
    qe = np.asarray(qe, float)
    qde = np.asarray(qde, float)
    _, _, E2, a5 = _eval(params, qe[:10])
    th = [qe[0], qe[0] + qe[1], qe[0] + qe[1] + math.pi + qe[2], qe[0] + qe[1] + math.pi + qe[2] + qe[3],
          qe[0] + qe[1] + qe[4]]
    w = [qde[0], qde[0] + qde[1], qde[0] + qde[1] + qde[2], qde[0] + qde[1] + qde[2] + qde[3], qde[0] + qde[1] + qde[4]]
    phi_new = _new_phi_from_theta(_relabel_theta(th, math.pi), math.pi)
    dphi_new = _new_phi_from_theta(_relabel_theta(w, 0.0), 0.0)
    out_q = np.zeros(NE)
    out_qd = np.zeros(NE)
    out_q[:5] = [wrap(x) for x in phi_new]
    out_qd[:5] = dphi_new
    out_q[5:10] = [qe[5 + PERM[j]] for j in range(5)]
    out_qd[5:10] = [qde[5 + PERM[j]] for j in range(5)]
    out_q[10:] = qe[10:] + a5
    out_qd[10:] = E2 @ qde
    return out_q, out_qd


def _points_sym(phi, xi, lp, base):
    """Every hinge point, spring end (B_i, C_i) and part centre, world frame, symbolic."""
    th, A, centres = _kinematics(phi, xi, lp, sp.cos, sp.sin, sp.pi)
    first = [A[0], A[1], A[2], A[3], A[2]]
    B = [(first[i][0] + lp[i] * sp.cos(th[i]), first[i][1] + lp[i] * sp.sin(th[i])) for i in range(5)]
    C = [(B[i][0] + xi[i] * sp.cos(th[i]), B[i][1] + xi[i] * sp.sin(th[i])) for i in range(5)]
    def sh(pt):
        return (pt[0] + base[0], pt[1] + base[1])

    return [sh(a) for a in A], [sh(b) for b in B], [sh(c) for c in C], [sh(c) for _, c in centres]


def relabel_identity_residuals():
    """Symbolic differences between every point before and after the leg exchange (all must
    simplify to 0): new A1..A5 = old A5..A1, new A6 = old A6; a reversed link's B and C, and its
    two parts, exchange. The new angles are the unwrapped affine functions of the old ones."""
    phi = sp.symbols("f1:6", real=True)
    xi = sp.symbols("x1:6", positive=True)
    lp = sp.symbols("l1:6", positive=True)
    bx, by = sp.symbols("bx by", real=True)
    th_old = [phi[0], phi[0] + phi[1], phi[0] + phi[1] + sp.pi + phi[2],
              phi[0] + phi[1] + sp.pi + phi[2] + phi[3], phi[0] + phi[1] + phi[4]]
    phi_new = _new_phi_from_theta(_relabel_theta(th_old, sp.pi), sp.pi)
    xi_new = [xi[PERM[j]] for j in range(5)]
    lp_new = [lp[PERM[j]] for j in range(5)]
    A0, B0, C0, P0 = _points_sym(phi, xi, lp, (bx, by))
    new_base = A0[4]
    A1, B1, C1, P1 = _points_sym(phi_new, xi_new, lp_new, new_base)
    res = []
    for k in range(5):
        res.append((f"A{k + 1}'", A1[k], A0[4 - k]))
    res.append(("A6'", A1[5], A0[5]))
    for j in range(5):
        o = PERM[j]
        b0, c0 = (C0[o], B0[o]) if REVERSED[j] else (B0[o], C0[o])
        res.append((f"B{j + 1}'", B1[j], b0))
        res.append((f"C{j + 1}'", C1[j], c0))
        for part in range(2):
            op = 1 - part if REVERSED[j] else part
            res.append((f"centre {j + 1}.{part + 1}'", P1[2 * j + part], P0[2 * o + op]))
    out = []
    for name, new, old in res:
        d = [sp.simplify(sp.expand(new[c] - old[c])) for c in range(2)]
        out.append((name, d))
    return phi_new, out


__all__ = ["PARAM_NAMES", "derivation", "mass_matrix_ext", "jacobians", "solve_case", "heel_strike", "relabel",
           "relabel_params", "relabel_identity_residuals", "wrap", "PERM", "REVERSED"]


if __name__ == "__main__":
    t = time.perf_counter()
    d = derivation()
    print(f"derivation {d.derive_seconds:.2f} s, lambdify {d.lambdify_seconds:.2f} s")
    t = time.perf_counter()
    phi_new, res = relabel_identity_residuals()
    print("phi' =", phi_new, f"({time.perf_counter() - t:.2f} s)")
    print("nonzero residuals:", [r for r in res if any(x != 0 for x in r[1])])
