#!/usr/bin/env python3
"""How stiff KneeExo4Bar is along seed 001's co-simulation: the eigenvalues of the Jacobian ∂f/∂x of its
right-hand side at a few instants, and what they mean for explicit steps.

    .venv/bin/python bench/knee_stiffness.py [--fmu dist/KneeExo4Bar.fmu] [--times 0.1,0.3,...] [--spring-fraction 0.5]

Runs the co-simulation once (examples/python/knee_pi_control.py, the PI loops through the Co-Simulation
interface at the FMU's default tolerance), takes the states and the applied torques at each instant, sets them
on a Model Exchange instance of the same FMU and differentiates fmi2GetDerivatives by central differences
(step 1e-7 times max(1, |x_i|)). Prints one JSON line:

    {"times": [{"t": ..., "eigenvalues": [[re, im], ...] (by decreasing |λ|), "rho": max |λ|,
                "min_re": most negative real part,
                "stiffest_mode": {velocity state: |component| relative to the largest}, "contacts": {"Fn_heel": ..., "Fn_toe": ..., "Fn_contra": ...},
                "h_stable": {"BS32": h, "DOPRI5": h, "RK4": h, "RKC72": h}}, ...]}

h_stable is the largest step h for which h·λ lies in the method's region of absolute stability (|R(hλ)| ≤ 1
for its stability polynomial R) for every decaying mode (Re λ < 0; the standing posture's few growing modes,
Re λ of a few s⁻¹, are the physics the controllers stabilize, not a limit of the method): an explicit step
longer than that grows the error along the stiffest modes whatever the tolerance. RKC72 is a
seven-stage Runge–Kutta–Chebyshev method (bench/rkc_coefficients.py), measured in bench/results/knee.md.
"""
from __future__ import annotations

import argparse
import ctypes
import json
import shutil
import sys
from math import factorial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "examples" / "python"))
sys.path.insert(0, str(ROOT / "bench"))
import rkc_coefficients as rkc  # noqa: E402

RKC = rkc.rkc()[:2]

# Stability polynomials R(z) = Σ c_k z^k of the explicit pairs' propagating solutions: the order-3 solution of
# Bogacki–Shampine (3 stages: 1 + z + z²/2 + z³/6), the order-5 solution of Dormand–Prince (6 stages: the Taylor
# polynomial to degree 5 plus z⁶/600) and classical RK4.
R = {
    "BS32": [1.0 / factorial(k) for k in range(4)],
    "DOPRI5": [1.0 / factorial(k) for k in range(6)] + [1.0 / 600.0],
    "RK4": [1.0 / factorial(k) for k in range(5)],
}


def stable(method: str, z: np.ndarray) -> bool:
    if method == "RKC72":
        r = rkc.stability(*RKC, z)
    else:
        r = np.polyval(R[method][::-1], z)
    return bool(np.all(np.abs(r) <= 1.0 + 1e-12))


def h_stable(method: str, lam: np.ndarray) -> float:
    lam = lam[lam.real < 0]
    if lam.size == 0:
        return float("inf")
    lo, hi = 0.0, 60.0 / np.max(np.abs(lam))
    # The region is not star-shaped in general; scan, then refine the first failure.
    hs = np.linspace(hi / 2000, hi, 2000)
    first_bad = next((h for h in hs if not stable(method, h * lam)), None)
    if first_bad is None:
        return float(hi)
    lo, hi = first_bad - hi / 2000, first_bad
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if stable(method, mid * lam):
            lo = mid
        else:
            hi = mid
    return float(lo)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default=str(ROOT / "dist" / "KneeExo4Bar.fmu"))
    ap.add_argument("--times", default="0.1,0.3,0.4,0.6,1.0,1.35,1.5")
    ap.add_argument("--spring-fraction", type=float, default=0.5)
    args = ap.parse_args()

    import knee_pi_control as kp
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    rec = kp.run(args.fmu, args.spring_fraction)
    md = read_model_description(args.fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    states = [d.variable.derivative.name for d in md.derivatives]
    unzipdir = extract(args.fmu)
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="stiffness")
    out = []
    try:
        fmu.instantiate()
        fmu.setupExperiment(tolerance=kp.TOLERANCE, startTime=0.0)
        fmu.setReal([vr["spring_fraction"], vr["contra_extension"]], [args.spring_fraction, kp.CONTRA_EXTENSION])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.enterContinuousTimeMode()
        n = len(states)
        for t in [float(s) for s in args.times.split(",")]:
            k = min(int(round(t / kp.H)), kp.N_STEPS)
            row = rec[k]
            # The effort integrals are quadratures, not in the master's record: they do not feed back
            # (zero columns of the Jacobian, eigenvalues 0), so any value does; 0 is taken.
            x0 = np.array([row[s] if s in row.dtype.names else 0.0 for s in states], dtype=float)
            fmu.setTime(row["time"])
            fmu.setReal([vr["tau_crank"], vr["tau_stab"]], [row["tau_crank"], row["tau_stab"]])

            def f(x):
                fmu.setContinuousStates((ctypes.c_double * n)(*x), n)
                dx = (ctypes.c_double * n)()
                fmu.getDerivatives(dx, n)
                return np.array(dx[:])

            jac = np.zeros((n, n))
            for i in range(n):
                d = 1e-7 * max(1.0, abs(x0[i]))
                xp, xm = x0.copy(), x0.copy()
                xp[i] += d
                xm[i] -= d
                jac[:, i] = (f(xp) - f(xm)) / (2 * d)
            f(x0)
            lam, vec = np.linalg.eig(jac)
            order = np.argsort(-np.abs(lam))
            lam, vec = lam[order], vec[:, order]
            # The stiffest mode's shape: its components on the velocities, largest first.
            v = np.abs(vec[:, 0])
            vel = [i for i in range(n) if states[i].startswith(("v", "w_", "dphi"))]
            shape = {states[i]: round(float(v[i] / max(v[vel])), 3) for i in sorted(vel, key=lambda i: -v[i])}
            out.append({
                "t": row["time"],
                "eigenvalues": [[float(l.real), float(l.imag)] for l in lam],
                "rho": float(np.max(np.abs(lam))),
                "min_re": float(np.min(lam.real)),
                "stiffest_mode": shape,
                "contacts": {c: float(row[c]) for c in ("Fn_heel", "Fn_toe", "Fn_contra")},
                "h_stable": {m: h_stable(m, lam) for m in list(R) + ["RKC72"]},
            })
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    print(json.dumps({"spring_fraction": args.spring_fraction, "times": out}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
