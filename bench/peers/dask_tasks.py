"""Tasks of bench/scale_dask.py, in a module that is uploaded to the dask workers (client.upload_file), so
that its cache lives on in each worker process: the FMU is extracted once per worker, not once per task."""

from __future__ import annotations

import hashlib
import os
import tempfile
import time

import common
from fmpy_master import FmpySlave

_CACHE: dict = {}


def scales(i: int) -> tuple[float, float]:
    """The i-th parameter set of the sweep (same sequence as bench_master.rs): k_link and c_hinge factors
    in [0.5, 2]."""
    u = (0.5 + i * 0.618033988749895) % 1.0
    v = (0.5 + i * 0.754877666246693) % 1.0
    return 0.5 * 4.0 ** u, 0.5 * 4.0 ** v


def set_feedforward(table) -> None:
    """Gives the worker the feed-forward table (a remote worker has no copy of the repository)."""
    _CACHE["ff"] = table


def run_batch(fmu_bytes, indices, t_end: float, solver: int, rtol: float, atol: float | None):
    """The runs `indices` on this worker; returns ([(index, phi_1 at the end, or None if refused)], seconds)."""
    key = hashlib.sha1(fmu_bytes).hexdigest()
    slave = _CACHE.get(key)
    if slave is None:
        path = os.path.join(tempfile.gettempdir(), f"exo5-{key}-{os.getpid()}.fmu")
        with open(path, "wb") as f:
            f.write(fmu_bytes)
        slave = _CACHE[key] = FmpySlave(path)
    ff = _CACHE.get("ff")
    if ff is None:
        ff = _CACHE["ff"] = common.load_feedforward()
    n_steps = round(t_end / common.H)
    out = []
    t0 = time.perf_counter()
    for i in indices:
        k, c = scales(i)
        start = {"init_equilibrium": True, "solver": solver}
        if atol is not None:
            start["solver_atol"] = atol
        for j in range(common.NL):
            start[f"phi[{j + 1}]"] = ff["phi_ref"][0][j]
            start[f"dphi[{j + 1}]"] = ff["dphi_ref"][0][j]
            start[f"xi[{j + 1}]"] = ff["xi_eq"][0][j]
            start[f"k_link[{j + 1}]"] = common.PARAMS["k_link"][j] * k
            start[f"c_hinge[{j + 1}]"] = common.PARAMS["c_hinge"][j] * c
        try:
            traj, _, _ = slave.run(ff, start, tolerance=rtol, record=False, n_steps=n_steps)
            out.append((i, traj[-1][0]))
        except Exception:  # a parameter set the FMU refuses counts as a failed run
            out.append((i, None))
    return out, time.perf_counter() - t0


def knee_parameters(i: int) -> tuple[float, float]:
    """The i-th KneeExo4Bar parameter set of the sweep (the same sequence as bench_master.rs's knee-sweep):
    spring_fraction in [0, 1] and contra_extension in [0.025, 0.045] m."""
    u = (0.5 + i * 0.618033988749895) % 1.0
    v = (0.5 + i * 0.754877666246693) % 1.0
    return u, 0.025 + 0.02 * v


def run_knee_batch(fmu_bytes, indices, t_end: float, solver: int, rtol: float, atol: float | None):
    """The KneeExo4Bar runs `indices` (seed 001's two PI loops, bench/peers/knee_fmpy.py) on this worker;
    returns ([(index, knee_angle at the end, or None if refused)], seconds)."""
    from knee_fmpy import FmpyKnee

    key = "knee-" + hashlib.sha1(fmu_bytes).hexdigest()
    slave = _CACHE.get(key)
    if slave is None:
        path = os.path.join(tempfile.gettempdir(), f"exo-{key}-{os.getpid()}.fmu")
        with open(path, "wb") as f:
            f.write(fmu_bytes)
        slave = _CACHE[key] = FmpyKnee(path)
    n_steps = round(t_end / 1e-3)
    out = []
    t0 = time.perf_counter()
    for i in indices:
        fraction, extension = knee_parameters(i)
        start = {"solver": solver, "contra_extension": extension}
        if atol is not None:
            start["solver_atol"] = atol
        try:
            traj, _, _ = slave.run(start, tolerance=rtol, record=False, n_steps=n_steps,
                                   spring_fraction=fraction)
            out.append((i, traj[-1]))
        except Exception:  # a parameter set the FMU refuses counts as a failed run
            out.append((i, None))
    return out, time.perf_counter() - t0
