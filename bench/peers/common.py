"""What every peer of the benchmark shares: docs/MODEL.md §1's parameters, the feed-forward table, the reference
PI + feed-forward controller and the error measure.

The controller is the one of examples/python/pi_control.py and examples/src/passive_pi.rs, with the floating-point
operations in the same order: at t_k = k * 1e-3 s, e = dphi_ref(k) - dphi, I += e * h,
tau = (tau_ff(k) + Kp e) + Ki I, held over [t_k, t_k + h].
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FEEDFORWARD = REPO / "examples" / "data" / "passive_exo5_feedforward.csv"

NL = 5
H = 1e-3
N_STEPS = 360
KP = (120.0, 75.0, 20.0, 6.0, 35.0)  # N.m.s/rad
KI = tuple(10.0 * kp for kp in KP)  # N.m/rad

# docs/MODEL.md §1 defaults.
PARAMS = dict(
    g=9.81,
    mass_factor=1.5,
    m=(2.91, 8.93, 8.93, 2.91, 28.93),
    l_part=(0.15, 0.20, 0.20, 0.15, 0.30),
    I_part=(0.011, 0.060, 0.060, 0.011, 0.434),
    xi_rest=(0.085, 0.077, 0.077, 0.085, 0.171),
    k_link=(40000.0,) * 5,
    b_link=(0.0,) * 5,
    c_hinge=(100.0, 100.0, 15.0, 10.0, 0.0),
    phi_rest=tuple(math.radians(d) for d in (122.0, 17.0, -25.0, -68.0, 0.0)),
    d_hinge=(0.0,) * 5,
)
PARENT = (None, 0, 1, 2, 1)  # link 5 (torso) starts at the hip, the end of link 2


def names(base: str, n: int = NL) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, n + 1)]


def load_feedforward(path: Path = FEEDFORWARD) -> dict[str, list[list[float]]]:
    """{'phi_ref': rows of 5, 'dphi_ref': ..., 'xi_eq': ..., 'tau_ff': ...}, 361 rows each."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader)]
        rows = [[float(x) for x in r] for r in reader if r]
    out = {}
    for base in ("phi_ref", "dphi_ref", "xi_eq", "tau_ff"):
        idx = [header.index(n) for n in names(base)]
        out[base] = [[r[j] for j in idx] for r in rows]
    return out


class Controller:
    """Velocity PI per hinge plus the feed-forward torque of the table."""

    def __init__(self, ff: dict):
        self.ff_dphi = ff["dphi_ref"]
        self.ff_tau = ff["tau_ff"]
        self.integral = [0.0] * NL

    def torques(self, k: int, dphi) -> list[float]:
        row_d = self.ff_dphi[k]
        row_t = self.ff_tau[k]
        tau = [0.0] * NL
        for i in range(NL):
            e = row_d[i] - dphi[i]
            self.integral[i] = self.integral[i] + e * H
            tau[i] = (row_t[i] + KP[i] * e) + KI[i] * self.integral[i]
        return tau


def max_angle_error(traj, ref) -> float:
    """Largest |phi_i(t_k) - phi_ref_i(t_k)| over every communication point and hinge (rad)."""
    worst = 0.0
    for a, b in zip(traj, ref):
        for x, y in zip(a, b):
            worst = max(worst, abs(x - y))
    if len(traj) != len(ref):
        return math.inf
    return worst
