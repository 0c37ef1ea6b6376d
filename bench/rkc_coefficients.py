#!/usr/bin/env python3
"""The coefficients of RKC72, the seven-stage second-order Runge–Kutta–Chebyshev method with damping 2/13
as a Butcher tableau, and its error estimate: the stabilized explicit method that bench/results/knee.md
measured on KneeExo4Bar and that bench/knee_stiffness.py uses for its stable-step column. It was tried as a
stepper of fmu-core and not kept (bench/results/knee.md says why).

    .venv/bin/python bench/rkc_coefficients.py     # prints the Rust rows a, b, e, c and the checks

The method is van der Houwen and Sommeijer's recurrence (w0 = 1 + eps/s², w1 = T_s'(w0)/T_s''(w0),
b_j = T_j''(w0)/T_j'(w0)², b_0 = b_1 = b_2, a_j = 1 − b_j T_j(w0)), each stage written as Y0 + h Σ a_il F_l.
The estimate e (over the seven stages) satisfies Σe = 0, Σ e c = 0 and Σ e A c = b A c − 1/6, so that on
y' = λy it is the method's own local error to leading order; its other degrees of freedom minimize (by a
reweighted least-squares approximation of the minimax) the largest |E(z)| = |z Σ e_j P_j(z)| over
z in [−32.3, −1], where P_j are the stage polynomials.
"""
from __future__ import annotations

import numpy as np
from numpy.polynomial import chebyshev as C

S = 7
EPS = 2.0 / 13.0


def T(j, x, d=0):
    c = np.zeros(j + 1)
    c[j] = 1.0
    for _ in range(d):
        c = C.chebder(c)
    return C.chebval(x, c)


def rkc(s=S, eps=EPS):
    """(A, b, c) of the s-stage RKC method with damping eps."""
    w0 = 1 + eps / s**2
    w1 = T(s, w0, 1) / T(s, w0, 2)
    b = np.zeros(s + 1)
    for j in range(2, s + 1):
        b[j] = T(j, w0, 2) / T(j, w0, 1) ** 2
    b[0] = b[1] = b[2]
    a = np.array([1 - b[j] * T(j, w0) for j in range(s + 1)])
    Y = [np.zeros(s) for _ in range(s + 1)]
    Y[1][0] = b[1] * w1
    for j in range(2, s + 1):
        mu, nu = 2 * b[j] * w0 / b[j - 1], -b[j] / b[j - 2]
        mut = 2 * b[j] * w1 / b[j - 1]
        Y[j] = mu * Y[j - 1] + nu * Y[j - 2]
        Y[j][j - 1] += mut
        Y[j][0] += -a[j - 1] * mut
    A = np.array(Y[:s])
    return A, Y[s], A.sum(1)


def stage_polys(A, z):
    s = A.shape[0]
    z = np.asarray(z)
    out = np.zeros((len(z), s), dtype=z.dtype)
    for i, zz in enumerate(z):
        P = np.zeros(s, dtype=z.dtype)
        for j in range(s):
            P[j] = 1 + zz * A[j, :j] @ P[:j]
        out[i] = P
    return out


def stability(A, b, z):
    """R(z) of the propagated solution."""
    return 1 + z * (stage_polys(A, z) @ b)


def estimate(A, b, c, beta=32.2):
    s = len(b)
    z = np.linspace(-beta, 0, 3221)
    M = z[:, None] * stage_polys(A, z)
    Ac = A @ c
    rows = np.array([np.ones(s), c, Ac])
    rhs = np.array([0.0, 0.0, b @ Ac - 1 / 6])
    wt = np.ones(len(z))
    stiff = z < -1.0
    for _ in range(30):
        w = stiff * wt
        G = (M * w[:, None]).T @ (M * w[:, None])
        K = np.block([[2 * G, rows.T], [rows, np.zeros((3, 3))]])
        e = np.linalg.solve(K, np.concatenate([np.zeros(s), rhs]))[:s]
        E = np.abs(M @ e)
        wt = wt * (1 + E / E[stiff].max())
    for _ in range(3):  # onto the constraints exactly
        e = e - rows.T @ np.linalg.solve(rows @ rows.T, rows @ e - rhs)
    return e, float(np.abs(M @ e)[stiff].max())


def main():
    A, b, c = rkc()
    e, emax = estimate(A, b, c)
    z = np.linspace(-40, 0, 40001)
    R = stability(A, b, z)
    bad = z[np.abs(R) > 1 + 1e-12]
    print(f"real stability interval [{bad.max():.2f}, 0]; max |E| on [-32.2, -1]: {emax:.2f}")
    print(f"sum b - 1 = {b.sum() - 1:.1e}, b.c - 1/2 = {b @ c - 0.5:.1e}, sum e = {e.sum():.1e}, e.c = {e @ c:.1e}")
    lit = lambda v: repr(float(v))  # the shortest digits that give the same double
    print("a: [")
    for i in range(S):
        print("    [" + ", ".join(lit(A[i, j]) if j < S else "0.0" for j in range(7)) + "],")
    print("],")
    for name, v in (("b", b), ("e", e), ("c", c)):
        print(f"{name}: [" + ", ".join(lit(x) for x in v) + "],")


if __name__ == "__main__":
    main()
