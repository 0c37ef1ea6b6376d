"""PassiveExo5 written in Python for PythonFMU: the comparison peer of bench/run_bench.py (built by the
benchmark with `pythonfmu build`, never shipped).

The same model as the Rust FMU (docs/MODEL.md §1) coded the way a Python user would: the 2x10 Jacobians of the
ten part centres built along the chain with numpy, M = sum m J^T J + I_c w^T w, h = sum m J^T (Jdot qdot),
the gravity gradient sum m g dy/dq, springs, and numpy.linalg.solve. Inside fmi2DoStep a fixed-step
integrator: classical RK4 (method 0) or the explicit midpoint rule (method 1) with `substeps` steps per
communication step. Inputs tau[1..5] are held over the step.
"""

import math

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

NL, NQ = 5, 10
G = 9.81
MASS_FACTOR = 1.5
M_LINK = (2.91, 8.93, 8.93, 2.91, 28.93)
L_PART = (0.15, 0.20, 0.20, 0.15, 0.30)
I_PART = (0.011, 0.060, 0.060, 0.011, 0.434)
XI_REST = np.array((0.085, 0.077, 0.077, 0.085, 0.171))
K_LINK = np.full(5, 40000.0)
C_HINGE = np.array((100.0, 100.0, 15.0, 10.0, 0.0))
PHI_REST = np.radians((122.0, 17.0, -25.0, -68.0, 0.0))
UPRIGHT = np.array((math.pi / 2, 0.0, 0.0, 0.0, 0.0))
PARENT = (None, 0, 1, 2, 1)
# d theta_a / d phi_k
T = np.array([[1, 0, 0, 0, 0], [1, 1, 0, 0, 0], [1, 1, 1, 0, 0], [1, 1, 1, 1, 0], [1, 1, 0, 0, 1]], float)
OFFSET = np.array((0.0, 0.0, math.pi, math.pi, 0.0))
PART_M = [MASS_FACTOR * m / 2 for m in M_LINK]
PART_IC = [MASS_FACTOR * i - mp * (l / 2) ** 2 for i, mp, l in zip(I_PART, PART_M, L_PART)]
ROT = sum(2 * PART_IC[i] * np.outer(T[i], T[i]) for i in range(NL))


def accelerations(q, qd, tau):
    th = T @ q[:NL] + OFFSET
    om = T @ qd[:NL]
    e = np.stack([np.cos(th), np.sin(th)], axis=1)
    n = np.stack([-np.sin(th), np.cos(th)], axis=1)
    mass = np.zeros((NQ, NQ))
    mass[:NL, :NL] = ROT
    h = np.zeros(NQ)
    grad = np.zeros(NQ)
    s_jac = [None] * NL
    s_acc = [None] * NL
    for i in range(NL):
        par = PARENT[i]
        if par is None:
            jac0, acc0 = np.zeros((2, NQ)), np.zeros(2)
        else:
            length = 2 * L_PART[par] + q[NL + par]
            jac0 = s_jac[par].copy()
            jac0[:, :NL] += length * np.outer(n[par], T[par])
            jac0[:, NL + par] += e[par]
            acc0 = s_acc[par] + n[par] * (2 * qd[NL + par] * om[par]) - e[par] * (length * om[par] ** 2)
        s_jac[i], s_acc[i] = jac0, acc0
        l = L_PART[i]
        for beyond, dist in ((False, 0.5 * l), (True, 1.5 * l + q[NL + i])):
            jac = jac0.copy()
            jac[:, :NL] += dist * np.outer(n[i], T[i])
            acc = acc0 - e[i] * (dist * om[i] ** 2)
            if beyond:
                jac[:, NL + i] += e[i]
                acc = acc + n[i] * (2 * qd[NL + i] * om[i])
            m = PART_M[i]
            mass += m * jac.T @ jac
            h += m * jac.T @ acc
            grad += m * G * jac[1]
    grad[:NL] += C_HINGE * (q[:NL] - PHI_REST)
    grad[NL:] += K_LINK * (q[NL:] - XI_REST)
    rhs = np.concatenate([tau, np.zeros(NL)]) - h - grad
    return np.linalg.solve(mass, rhs)


class PassiveExo5Py(Fmi2Slave):
    author = "exo-fmu benchmark"
    description = "PassiveExo5 in Python (numpy), fixed-step RK4 or midpoint inside fmi2DoStep"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.q = np.concatenate([UPRIGHT, XI_REST])
        self.qd = np.zeros(NQ)
        self.tau = np.zeros(NL)
        self.substeps = 1
        self.method = 0
        for i in range(NL):
            self.register_variable(Real(f"tau[{i + 1}]", causality=Fmi2Causality.input, start=0.0,
                                        getter=lambda i=i: float(self.tau[i]),
                                        setter=lambda v, i=i: self.tau.__setitem__(i, v)))
        for base, arr, off in (("phi", "q", 0), ("xi", "q", NL), ("dphi", "qd", 0), ("dxi", "qd", NL)):
            for i in range(NL):
                self.register_variable(Real(f"{base}[{i + 1}]", causality=Fmi2Causality.output,
                                            getter=lambda a=arr, k=off + i: float(getattr(self, a)[k]),
                                            setter=lambda v, a=arr, k=off + i: getattr(self, a).__setitem__(k, v)))
        self.register_variable(Integer("substeps", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Integer("method", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        n = max(1, int(self.substeps))
        dt = step_size / n
        q, qd, tau = self.q, self.qd, self.tau.copy()

        def f(q, qd):
            return qd, accelerations(q, qd, tau)

        for _ in range(n):
            if self.method == 1:
                k1q, k1v = f(q, qd)
                k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
                q, qd = q + dt * k2q, qd + dt * k2v
            else:
                k1q, k1v = f(q, qd)
                k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
                k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
                k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
                q = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
                qd = qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        self.q, self.qd = q, qd
        return True
