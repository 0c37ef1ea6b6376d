#!/usr/bin/env python3
"""PassiveExo5 under velocity-PI control with inverse-dynamics feed-forward: an fmpy co-simulation master.

Module and script. The master imports ``PassiveExo5.fmu`` (FMI 2.0 Co-Simulation, built by
``cargo run --release -q -p fmu-export -- build --out dist``) through fmpy, closes one velocity-PI loop per
hinge around it and makes the exoskeleton walk the reference single-support motion of docs/MODEL.md §1.

    python examples/python/pi_control.py --fmu dist/PassiveExo5.fmu --out out/

writes ``out/passive_exo5_pi_fmpy.csv``, four PNG figures, a stroboscopic PNG of the postures and a GIF
animation, and prints their paths and the tracking error per hinge.

Controller
==========
Loop form (seed 001, the ADAMS-Simulink co-simulation): the plant reports angular VELOCITIES; the error
between the desired and the measured velocity feeds a PI controller whose output is the joint torque. Here one
such loop per hinge, plus the inverse-dynamics feed-forward torque of the reference motion (docs/MODEL.md §1:
the phi rows of M q'' + h + dV/dq along the reference, link springs in static equilibrium), tabulated every
1 ms in ``examples/data/passive_exo5_feedforward.csv`` (columns time, phi_ref[i] rad, dphi_ref[i] rad/s,
xi_eq[i] m, tau_ff[i] N.m). Since the integral of the velocity error is the angle error (up to its start
value, zero here because the start state is the reference start), the velocity-PI is a PD on the angle
error: the Kp term damps, the Ki term pulls the angle back.

The algorithm, exactly (a Rust master implements the same and gives the same trajectory bit for bit,
so the floating-point operations are spelled out in their order):

- h = 1e-3 s, N = 360 communication steps, t_k = k * h (k * 1e-3 as a double), k = 0..360.
- Start: instantiate, fmi2SetupExperiment(tolerance 1e-6, start 0, stop 0.36); start values
  phi[i] = phi_ref[i](row 0), dphi[i] = dphi_ref[i](row 0), xi[i] = xi_eq[i](row 0), dxi[i] = 0,
  the Boolean parameter init_equilibrium = true (the FMU solves the static equilibrium of the link springs
  for the start angles; the xi start values are the first guess); enter and exit initialization mode.
- Gains Kp = (120, 75, 20, 6, 35) N.m.s/rad, Ki[i] = 10.0 * Kp[i] N.m/rad; integral state I[i] = 0.
- For k = 0..359: read the outputs at t_k; e[i] = dphi_ref[i](row k) - dphi[i];
  I[i] = I[i] + e[i] * h; tau[i] = (tau_ff[i](row k) + Kp[i] * e[i]) + Ki[i] * I[i];
  fmi2SetReal tau[1..5]; fmi2DoStep(t_k, h).
- Recording: row k holds the outputs read at t_k (k = 0..360, row 360 after the last step), the tau applied
  over [t_k, t_k+1] (row 360 repeats the last one) and the table row k (phi_ref, dphi_ref, tau_ff).
  The FMU evaluates its outputs at the end of each step with the input of that step, so the accelerations
  ddphi/ddxi of row k belong to the torque of row k-1 (row 0: tau = 0, the default input).
- "Controller off" (negative test): tau[i] = tau_ff[i](row 0) held constant, no feedback.

Gains and their reasoning:

- These are the gains of docs/MODEL.md §1.6; with them this master tracks the motion at 1 ms steps to 0.12 to
  0.29 deg RMS (below).
- Ki = 10 Kp: integral time constant Kp/Ki = 0.1 s, shorter than the 0.36 s phase, so the integral
  (angle) action removes drift within the step.
- Kp graded with the inertia each hinge drives: the diagonal of the phi block of M along the reference is
  about (76, 36, 2.9, 0.23, 9.0) kg.m2 (stance ankle and stance knee carry the whole body above them, the hip
  between the thighs swings the swing leg, the swing knee only the swing shin, the torso hip the torso).
  The gains are ordered the same way but not proportionally: Kp_i / M_ii is about (1.6, 2.1, 7, 26, 3.9) 1/s,
  so the light distal hinges get the relatively stiffer loops. Treating each hinge alone (M_ii s^2 + Kp s +
  Ki = 0 for the angle error) the natural frequencies are about (4, 5, 8, 16, 6) rad/s with damping ratios
  (0.2, 0.2, 0.4, 0.8, 0.3): slow loops, which is fine because the feed-forward does the work.
- The PI corrects what the feed-forward leaves out: the table assumes the link springs in static
  equilibrium (xi = xi_eq, xi'' = 0) while they vibrate by a few mm along the motion (see the xi figure), and
  the table is sampled at 1 ms and held over each step. So the torques stay close to the feed-forward.

Results and documented bounds (fmpy 0.3.32, default parameters, tolerance 1e-6):

- Tracking error phi[i] - phi_ref[i] over the 361 samples, deg:
  RMS (0.134, 0.123, 0.201, 0.292, 0.201), max (0.268, 0.215, 0.462, 0.618, 0.417).
  The tests require RMS < 1 deg and max < 0.7 deg per hinge (``RMS_LIMIT_DEG``, ``MAX_LIMIT_DEG``).
- Torques, N.m: tau ranges [-230.9, 178.1], [-155.2, 115.6], [-25.7, 29.1], [-10.3, 12.8], [-42.2, 47.9]
  against the feed-forward [-231.2, 181.8], [-154.5, 116.7], [-23.3, 32.0], [-9.3, 13.7], [-42.5, 47.4].
  Bound (``torque_bounds``): |tau_i| <= TAU_BOUND_FACTOR * max_t |tau_ff_i| + TAU_BOUND_MARGIN
  = 1.25 * max|tau_ff_i| + 5 N.m (about 294, 198, 45, 22, 64 N.m). Tighter, the feedback share
  |tau_i - tau_ff_i| over the applied rows 0..359 stays below ``FEEDBACK_BOUND`` = (15, 6, 5, 4, 9) N.m,
  about 1.5 times the observed (10.6, 4.0, 3.2, 2.4, 6.1) N.m; the largest, 10.6 N.m at the stance ankle near
  t = 0.28 s, is 5 % of that hinge's feed-forward peak.
  Note: the feed-forward is piecewise linear with kinks at the knots (the natural cubic spline of the
  reference has a piecewise linear acceleration), and its peaks (ankle 231 N.m, knee 155 N.m) are those the
  spline's accelerations demand of a 79 kg model, above a person's normal walking ankle torque.
- Controller off (tau = tau_ff(0) held): max errors (22.2, 23.8, 7.2, 64.9, 45.2) deg, largest at the
  swing knee and the torso (test: the largest exceeds 10 deg).
- Energy balance: E_total - E_total(0) - (W_in - W_diss) stays below about 5e-6 J, against an energy scale
  (``energy_scale``: the largest of max E_kin, max |E_total - E_total(0)|, max |W_in|) of about 91 J, i.e.
  below 1e-7 relative (test: < 1e-6).

Observation: the model has no contact for the swing leg. Along the reference the swing ankle A5 (a point;
the model has no swing foot) reaches the ground line at t = 0.298 s and ends 8.5 mm below it at 0.36 s, i.e.
the reference ends in heel strike slightly early; the drawings show it as is.

Units: angles rad in the data, deg in the figures; xi m in the data, mm in the figures.
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
DEFAULT_FEEDFORWARD = REPO / "examples" / "data" / "passive_exo5_feedforward.csv"

NL = 5
H = 1e-3
N_STEPS = 360
T_END = 0.36
TOLERANCE = 1e-6
KP = (120.0, 75.0, 20.0, 6.0, 35.0)  # N.m.s/rad
KI = tuple(10.0 * kp for kp in KP)  # N.m/rad

RMS_LIMIT_DEG = 1.0
MAX_LIMIT_DEG = 0.7
OFF_MIN_ERROR_DEG = 10.0
TAU_BOUND_FACTOR = 1.25
TAU_BOUND_MARGIN = 5.0  # N.m
FEEDBACK_BOUND = (15.0, 6.0, 5.0, 4.0, 9.0)  # N.m, bound on |tau - tau_ff| over rows 0..359
ENERGY_REL_LIMIT = 1e-6

# docs/MODEL.md §1 defaults, used by the drawings (the master runs the FMU with its default parameters).
L_PART = (0.15, 0.20, 0.20, 0.15, 0.30)  # m
XI_REST = (0.085, 0.077, 0.077, 0.085, 0.171)  # m

HINGE_NAMES = (
    "stance ankle",
    "stance knee",
    "hip between the thighs",
    "swing knee",
    "hip, torso to stance thigh",
)
LINK_NAMES = ("stance shin", "stance thigh", "swing thigh", "swing shin", "torso")

CSV_NAME = "passive_exo5_pi_fmpy.csv"
CSV_NAME_OFF = "passive_exo5_ff_only_fmpy.csv"


def _names(base: str, n: int = NL) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, n + 1)]


# --------------------------------------------------------------------------------------------------------
# feed-forward table


def load_feedforward(path: str | Path = DEFAULT_FEEDFORWARD) -> dict[str, np.ndarray]:
    """The feed-forward table as {column name: float array}; checks its 361 rows at t_k = k * 1e-3."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [h.strip().strip('"') for h in next(reader)]
        rows = [[float(x) for x in r] for r in reader if r]
    data = np.array(rows, dtype=float)
    table = {name: data[:, j].copy() for j, name in enumerate(header)}
    need = ["time"] + _names("phi_ref") + _names("dphi_ref") + _names("xi_eq") + _names("tau_ff")
    missing = [n for n in need if n not in table]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    if len(data) != N_STEPS + 1:
        raise ValueError(f"{path}: {len(data)} rows, expected {N_STEPS + 1} (every 1 ms from 0 to 0.36 s)")
    t_k = np.arange(N_STEPS + 1) * H
    if np.max(np.abs(table["time"] - t_k)) > 1e-9:
        raise ValueError(f"{path}: the time column is not k * 1e-3 s")
    return table


def torque_bounds(table: dict[str, np.ndarray]) -> np.ndarray:
    """Documented bound on |tau_i|: 1.25 * max_t |tau_ff_i| + 5 N.m."""
    ff = np.array([np.max(np.abs(table[n])) for n in _names("tau_ff")])
    return TAU_BOUND_FACTOR * ff + TAU_BOUND_MARGIN


# --------------------------------------------------------------------------------------------------------
# the master


def _slave(md, unzipdir: str, name: str):
    """fmpy's Co-Simulation wrapper of the FMU's version (FMU2Slave for FMI 2.0, FMU3Slave for 3.0)."""
    if md.fmiVersion.startswith("3"):
        from fmpy.fmi3 import FMU3Slave

        # fmpy keeps FMI 3.0's instantiationToken in `guid`.
        return FMU3Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                         instanceName=name)
    from fmpy.fmi2 import FMU2Slave

    return FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                     instanceName=name)


def default_springs(md) -> dict[str, list[float]]:
    """The FMU's default hinge springs: the start values of ``c_hinge[i]`` and ``phi_rest[i]`` in its model
    description (the springs the feed-forward table was made for), as {"c_hinge": [...], "phi_rest": [...]}."""
    start = {v.name: v.start for v in md.modelVariables}
    out = {}
    for base in ("c_hinge", "phi_rest"):
        missing = [n for n in _names(base) if start.get(n) is None]
        if missing:
            raise ValueError(f"the FMU has no start value for {missing}: is it PassiveExo5.fmu?")
        out[base] = [float(start[n]) for n in _names(base)]
    return out


def feedforward_for(table: dict[str, np.ndarray], c_hinge, phi_rest, defaults: dict[str, list[float]]
                    ) -> dict[str, np.ndarray]:
    """The feed-forward table for the hinge springs (c_hinge, phi_rest), from ``table`` made for ``defaults``.

    Exact: a hinge spring adds -c (phi - phi_rest) to its own hinge's equation only, and the table's link
    springs sit at static equilibrium whatever c_hinge is, so
    tau_ff[i](t) = tau_table[i](t) + ((c[i] - c_def[i]) * phi_ref[i](t) - (c[i] * phi_rest[i] - c_def[i] *
    phi_rest_def[i])), in this order (the Rust sweep, exo_examples::sweep::feedforward_for, does the same
    operations)."""
    out = dict(table)
    for i in range(NL):
        c, pr = float(c_hinge[i]), float(phi_rest[i])
        cd, prd = defaults["c_hinge"][i], defaults["phi_rest"][i]
        ref = table[f"phi_ref[{i + 1}]"]
        out[f"tau_ff[{i + 1}]"] = np.array(
            [float(tf) + ((c - cd) * float(p) - (c * pr - cd * prd))
             for tf, p in zip(table[f"tau_ff[{i + 1}]"], ref)])
    return out


def run(fmu_path: str | Path, controller_on: bool = True,
        feedforward_csv: str | Path = DEFAULT_FEEDFORWARD, springs: dict | None = None,
        table: dict[str, np.ndarray] | None = None, unzipdir: str | None = None) -> np.ndarray:
    """Co-simulate the FMU over the single-support phase; return the record as a structured array. The FMU may
    be an FMI 2.0 or an FMI 3.0 one (`cargo run --release -p fmu-export -- build --out DIR --fmi-version 3`):
    the loop is the same.

    Fields: "time", every output of the FMU in modelDescription order ("phi[1]", ..., "xi[i]", "dphi[i]",
    "dxi[i]", "ddphi[i]", "ddxi[i]", "E_kin", "E_pot", "E_total", "W_in", "W_diss", "A_x[i]", ...), then the
    applied inputs "tau[i]" and the table rows "phi_ref[i]", "dphi_ref[i]", "tau_ff[i]". 361 rows, t_k = k h.

    ``springs`` = {"c_hinge": 5 values, "phi_rest": 5 values}: set these parameters before initialization and
    use their exact feed-forward (``feedforward_for``, from the FMU's default springs); None leaves the FMU's
    defaults and the table as they are. ``table``: an already loaded feed-forward table (instead of reading
    ``feedforward_csv``). ``unzipdir``: the FMU already extracted there (kept; the sweep extracts once per
    worker), else it is extracted into a temporary folder and removed.
    """
    from fmpy import extract, read_model_description

    fmu_path = str(fmu_path)
    if table is None:
        table = load_feedforward(feedforward_csv)
    md = read_model_description(unzipdir if unzipdir is not None else fmu_path)
    if springs is not None:
        table = feedforward_for(table, springs["c_hinge"], springs["phi_rest"], default_springs(md))
    fmi3 = md.fmiVersion.startswith("3")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    for n in _names("phi") + _names("xi") + _names("dphi") + _names("dxi") + _names("tau") + [
            "init_equilibrium", "E_total", "W_in", "W_diss"]:
        if n not in vr:
            raise ValueError(f"{fmu_path}: no variable {n}")

    vr_phi, vr_xi = [vr[n] for n in _names("phi")], [vr[n] for n in _names("xi")]
    vr_dphi, vr_dxi = [vr[n] for n in _names("dphi")], [vr[n] for n in _names("dxi")]
    vr_tau = [vr[n] for n in _names("tau")]
    vr_out = [vr[n] for n in outputs]
    i_dphi = [outputs.index(n) for n in _names("dphi")]

    extra = _names("tau") + _names("phi_ref") + _names("dphi_ref") + _names("tau_ff")
    fields = ["time"] + outputs + extra
    result = np.zeros(N_STEPS + 1, dtype=[(n, np.float64) for n in fields])

    ref_phi = [table[n] for n in _names("phi_ref")]
    ref_dphi = [table[n] for n in _names("dphi_ref")]
    ref_xi = [table[n] for n in _names("xi_eq")]
    ref_tau = [table[n] for n in _names("tau_ff")]

    keep = unzipdir is not None
    if not keep:
        unzipdir = extract(fmu_path)
    fmu = _slave(md, unzipdir, "pi_control")
    # The same calls in FMI 2.0 and FMI 3.0, apart from their names: FMI 3.0 reads and writes
    # Float64 instead of Real, and takes the experiment with fmi3EnterInitializationMode.
    set_real = fmu.setFloat64 if fmi3 else fmu.setReal
    get_real = fmu.getFloat64 if fmi3 else fmu.getReal
    try:
        fmu.instantiate()
        if not fmi3:
            fmu.setupExperiment(tolerance=TOLERANCE, startTime=0.0, stopTime=T_END)
        set_real(vr_phi, [float(ref_phi[i][0]) for i in range(NL)])
        set_real(vr_dphi, [float(ref_dphi[i][0]) for i in range(NL)])
        set_real(vr_xi, [float(ref_xi[i][0]) for i in range(NL)])
        set_real(vr_dxi, [0.0] * NL)
        fmu.setBoolean([vr["init_equilibrium"]], [True])
        if springs is not None:
            set_real([vr[n] for n in _names("c_hinge")], [float(x) for x in springs["c_hinge"]])
            set_real([vr[n] for n in _names("phi_rest")], [float(x) for x in springs["phi_rest"]])
        if fmi3:
            fmu.enterInitializationMode(tolerance=TOLERANCE, startTime=0.0, stopTime=T_END)
        else:
            fmu.enterInitializationMode()
        fmu.exitInitializationMode()

        integ = [0.0] * NL
        tau = [0.0] * NL
        for k in range(N_STEPS + 1):
            t_k = k * H
            y = get_real(vr_out)
            if k < N_STEPS:
                if controller_on:
                    for i in range(NL):
                        e = float(ref_dphi[i][k]) - y[i_dphi[i]]
                        integ[i] = integ[i] + e * H
                        tau[i] = (float(ref_tau[i][k]) + KP[i] * e) + KI[i] * integ[i]
                else:
                    tau = [float(ref_tau[i][0]) for i in range(NL)]
            row = result[k]
            row["time"] = t_k
            for name, value in zip(outputs, y):
                row[name] = value
            for i in range(NL):
                row[f"tau[{i + 1}]"] = tau[i]
                row[f"phi_ref[{i + 1}]"] = ref_phi[i][k]
                row[f"dphi_ref[{i + 1}]"] = ref_dphi[i][k]
                row[f"tau_ff[{i + 1}]"] = ref_tau[i][k]
            if k < N_STEPS:
                if not all(math.isfinite(x) for x in tau):
                    raise RuntimeError(f"non-finite torque at t = {t_k}: {tau}")
                set_real(vr_tau, list(tau))
                fmu.doStep(currentCommunicationPoint=t_k, communicationStepSize=H)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        if not keep:
            shutil.rmtree(unzipdir, ignore_errors=True)
    return result


# --------------------------------------------------------------------------------------------------------
# evaluation


def tracking_errors(result: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(RMS, max |.|) over all rows of phi[i] - phi_ref[i], in degrees, per hinge."""
    err = np.degrees(np.stack([result[f"phi[{i}]"] - result[f"phi_ref[{i}]"] for i in range(1, NL + 1)]))
    return np.sqrt(np.mean(err ** 2, axis=1)), np.max(np.abs(err), axis=1)


def energy_residual(result: np.ndarray) -> np.ndarray:
    """E_total - E_total(0) - (W_in - W_diss), J, per row (zero for the exact continuous model)."""
    return result["E_total"] - result["E_total"][0] - (result["W_in"] - result["W_diss"])


def energy_scale(result: np.ndarray) -> float:
    """Energy scale of the motion, J: the largest of max E_kin, max |E_total - E_total(0)|, max |W_in|."""
    return float(max(np.max(result["E_kin"]),
                     np.max(np.abs(result["E_total"] - result["E_total"][0])),
                     np.max(np.abs(result["W_in"]))))


def feedback_share(result: np.ndarray) -> np.ndarray:
    """max |tau_i - tau_ff_i| over the applied rows 0..359, N.m, per hinge."""
    return np.array([np.max(np.abs(result[f"tau[{i}]"] - result[f"tau_ff[{i}]"])[:-1])
                     for i in range(1, NL + 1)])


def write_csv(result: np.ndarray, path: str | Path) -> Path:
    """Write the record with fmpy.util.write_csv (quoted header, first column "time")."""
    from fmpy.util import write_csv as fmpy_write_csv

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fmpy_write_csv(str(path), result)
    return path


def read_csv(path: str | Path) -> np.ndarray:
    """Read a CSV with a header row (quoted or not) into a structured array of float64 fields."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [h.strip().strip('"') for h in next(reader)]
        rows = [tuple(float(x) for x in r) for r in reader if r]
    return np.array(rows, dtype=[(n, np.float64) for n in header])


# --------------------------------------------------------------------------------------------------------
# figures


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _hinge_grid(plt, title: str):
    fig, axes = plt.subplots(3, 2, figsize=(11, 9.5), sharex=True, constrained_layout=True)
    fig.suptitle(title)
    return fig, axes.ravel()


def plot(result: np.ndarray, out_dir: str | Path, prefix: str = "passive_exo5_pi",
         xi_rest=XI_REST) -> list[Path]:
    """Write the PNG figures (angles, link springs, torques, energy balance); return their paths."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = result["time"]
    paths = []

    # 1. angles
    ctl = "velocity-PI + feed-forward" if np.any(np.diff(result["tau[1]"][:-1]) != 0) else "start feed-forward only"
    fig, ax = _hinge_grid(plt, f"PassiveExo5, {ctl}: hinge angles, reference vs actual")
    for i in range(NL):
        a = ax[i]
        a.plot(t, np.degrees(result[f"phi_ref[{i + 1}]"]), "k--", lw=1.2, label="reference phi_ref")
        a.plot(t, np.degrees(result[f"phi[{i + 1}]"]), "C0", lw=1.6, label="actual phi (FMU)")
        a.set_title(f"phi[{i + 1}]: {HINGE_NAMES[i]}")
        a.set_ylabel("angle (deg)")
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    a = ax[5]
    for i in range(NL):
        a.plot(t, np.degrees(result[f"phi[{i + 1}]"] - result[f"phi_ref[{i + 1}]"]), f"C{i}",
               label=f"phi[{i + 1}] {HINGE_NAMES[i]}")
    a.set_title("tracking error phi - phi_ref")
    a.set_ylabel("error (deg)")
    a.grid(alpha=0.3)
    a.legend(loc="best", fontsize=7)
    for a in ax[4:]:
        a.set_xlabel("time (s)")
    p = out_dir / f"{prefix}_angles.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    # 2. link springs
    fig, ax = _hinge_grid(plt, "PassiveExo5: spring section length xi of each link")
    for i in range(NL):
        a = ax[i]
        a.plot(t, 1e3 * result[f"xi[{i + 1}]"], "C1", lw=1.6, label="xi (FMU)")
        a.axhline(1e3 * xi_rest[i], color="k", ls=":", lw=1.2, label=f"xi_rest = {1e3 * xi_rest[i]:.0f} mm")
        a.set_title(f"xi[{i + 1}]: {LINK_NAMES[i]}")
        a.set_ylabel("length (mm)")
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    a = ax[5]
    for i in range(NL):
        a.plot(t, 1e3 * (result[f"xi[{i + 1}]"] - xi_rest[i]), f"C{i}", label=f"link {i + 1} {LINK_NAMES[i]}")
    a.axhline(0.0, color="k", ls=":", lw=1.0)
    a.set_title("xi - xi_rest (negative: compressed)")
    a.set_ylabel("deflection (mm)")
    a.grid(alpha=0.3)
    a.legend(loc="best", fontsize=7)
    for a in ax[4:]:
        a.set_xlabel("time (s)")
    p = out_dir / f"{prefix}_xi.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    # 3. torques
    fig, ax = _hinge_grid(plt, "PassiveExo5: hinge torques, applied vs inverse-dynamics feed-forward")
    for i in range(NL):
        a = ax[i]
        a.plot(t, result[f"tau_ff[{i + 1}]"], "k--", lw=1.2, label="feed-forward tau_ff")
        a.plot(t, result[f"tau[{i + 1}]"], "C3", lw=1.4, drawstyle="steps-post", label="applied tau")
        a.set_title(f"tau[{i + 1}]: {HINGE_NAMES[i]}")
        a.set_ylabel("torque (N.m)")
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    a = ax[5]
    for i in range(NL):  # rows 0..359: row 360 repeats the last tau against a new tau_ff
        a.plot(t[:-1], (result[f"tau[{i + 1}]"] - result[f"tau_ff[{i + 1}]"])[:-1], f"C{i}",
               drawstyle="steps-post", label=f"tau[{i + 1}] {HINGE_NAMES[i]}")
    a.set_title("feedback share tau - tau_ff")
    a.set_ylabel("torque (N.m)")
    a.grid(alpha=0.3)
    a.legend(loc="best", fontsize=7)
    for a in ax[4:]:
        a.set_xlabel("time (s)")
    p = out_dir / f"{prefix}_torques.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)

    # 4. energy balance
    de = result["E_total"] - result["E_total"][0]
    w = result["W_in"] - result["W_diss"]
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True, constrained_layout=True)
    fig.suptitle("PassiveExo5: energy balance E_total(t) - E_total(0) = W_in - W_diss")
    a1.plot(t, de, "C0", lw=2.4, label="E_total - E_total(0)")
    a1.plot(t, w, "C1--", lw=1.4, label="W_in - W_diss")
    a1.plot(t, result["E_kin"], "C2:", lw=1.2, label="E_kin (for scale)")
    a1.set_ylabel("energy (J)")
    a1.grid(alpha=0.3)
    a1.legend(loc="best")
    a2.plot(t, de - w, "C3", lw=1.4, label="(E_total - E_total(0)) - (W_in - W_diss)")
    a2.set_ylabel("residual (J)")
    a2.set_xlabel("time (s)")
    a2.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    a2.grid(alpha=0.3)
    a2.legend(loc="best")
    a2.set_title(f"residual, max |.| = {np.max(np.abs(de - w)):.2e} J "
                 f"(energy scale {energy_scale(result):.1f} J)", fontsize=10)
    p = out_dir / f"{prefix}_energy.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths


# --------------------------------------------------------------------------------------------------------
# drawings of the mechanism


def _segments_from_result(row) -> dict:
    """Hinge points A1..A6 and spring ends B_i, C_i (m) of one record row."""
    A = np.array([[row[f"A_x[{i}]"], row[f"A_y[{i}]"]] for i in range(1, 7)])
    B = np.array([[row[f"B_x[{i}]"], row[f"B_y[{i}]"]] for i in range(1, NL + 1)])
    C = np.array([[row[f"C_x[{i}]"], row[f"C_y[{i}]"]] for i in range(1, NL + 1)])
    return {"A": A, "B": B, "C": C}


def posture(phi, xi, l_part=L_PART) -> dict:
    """Forward kinematics of docs/MODEL.md §1: hinge points A1..A6 and spring ends B_i, C_i (m)."""
    th = np.zeros(NL)
    th[0] = phi[0]
    th[1] = th[0] + phi[1]
    th[2] = th[1] + math.pi + phi[2]
    th[3] = th[2] + phi[3]
    th[4] = th[1] + phi[4]
    start = {0: 0, 1: 1, 2: 2, 3: 3, 4: 2}  # first hinge of each link (index into A)
    end = {0: 1, 1: 2, 2: 3, 3: 4, 4: 5}
    A = np.zeros((6, 2))
    B = np.zeros((NL, 2))
    C = np.zeros((NL, 2))
    for i in range(NL):
        e = np.array([math.cos(th[i]), math.sin(th[i])])
        a = A[start[i]]
        B[i] = a + l_part[i] * e
        C[i] = B[i] + xi[i] * e
        A[end[i]] = C[i] + l_part[i] * e
    return {"A": A, "B": B, "C": C}


# first hinge A_(start) and second hinge A_(end) of each link, as indices into A
_LINK_START = (0, 1, 2, 3, 2)
_LINK_END = (1, 2, 3, 4, 5)
_FOOT = ((-0.05, 0.0), (0.17, 0.0))  # stance foot, weightless, flat on the ground (heel behind A1)
_LINK_COLOURS = ("C0", "C0", "C3", "C3", "C2")  # stance leg blue, swing leg red, torso green
GHOST_COLOUR = "0.6"
GHOST_ALPHA = 0.45


def _rigid_and_spring(p: dict):
    """Lists of (p0, p1, link index) for the thick rigid parts and the thin spring sections."""
    rigid, spring = [], []
    for i in range(NL):
        a0, a1 = p["A"][_LINK_START[i]], p["A"][_LINK_END[i]]
        rigid.append((a0, p["B"][i], i))
        rigid.append((p["C"][i], a1, i))
        spring.append((p["B"][i], p["C"][i], i))
    return rigid, spring


def _draw_posture(ax, p: dict, ghost: bool = False, alpha: float = 1.0):
    """Draw one posture; return the artists. ghost: faint grey reference posture."""
    artists = []
    rigid, spring = _rigid_and_spring(p)
    # The ghost is drawn wider than the actual posture, behind it, so that it shows as a grey halo even
    # where the tracking is good enough for the two to overlap.
    for p0, p1, i in rigid:
        colour = GHOST_COLOUR if ghost else _LINK_COLOURS[i]
        (ln,) = ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=colour, lw=13 if ghost else 7,
                        solid_capstyle="round", alpha=GHOST_ALPHA if ghost else alpha, zorder=2 if ghost else 4)
        artists.append(ln)
    for p0, p1, i in spring:
        colour = GHOST_COLOUR if ghost else "k"
        (ln,) = ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=colour, lw=4 if ghost else 1.2,
                        alpha=GHOST_ALPHA if ghost else alpha, zorder=2 if ghost else 5)
        artists.append(ln)
    if not ghost:
        (pts,) = ax.plot(p["A"][:, 0], p["A"][:, 1], "o", ms=5, mfc="white", mec="k", zorder=6, alpha=alpha)
        artists.append(pts)
    return artists


def _setup_axes(ax, title: str | None = None):
    ax.axhline(0.0, color="saddlebrown", lw=1.5, zorder=1)
    ax.fill_between([-1.0, 1.5], [-0.08, -0.08], [0.0, 0.0], color="tan", alpha=0.4, zorder=0)
    ax.plot([_FOOT[0][0], _FOOT[1][0]], [_FOOT[0][1] + 0.006, _FOOT[1][1] + 0.006], color="k", lw=4,
            solid_capstyle="butt", zorder=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x, walking direction (m)")
    ax.set_ylabel("y, up (m)")
    if title:
        ax.set_title(title)


def _legend_handles():
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], color="C0", lw=7, label="stance leg, rigid parts"),
        Line2D([], [], color="C3", lw=7, label="swing leg, rigid parts"),
        Line2D([], [], color="C2", lw=7, label="torso, rigid parts"),
        Line2D([], [], color="k", lw=1.2, label="spring sections (weightless)"),
        Line2D([], [], color=GHOST_COLOUR, lw=8, alpha=GHOST_ALPHA, label="reference posture (ghost)"),
        Line2D([], [], color="k", lw=4, label="stance foot (weightless)"),
    ]


def _reference_posture(row):
    phi = [row[f"phi_ref[{i}]"] for i in range(1, NL + 1)]
    xi = [row[f"xi[{i}]"] for i in range(1, NL + 1)]  # measured spring lengths, as the feed-forward
    return posture(phi, xi)


def _extent(result: np.ndarray):
    xs = np.concatenate([result[f"A_x[{i}]"] for i in range(1, 7)])
    ys = np.concatenate([result[f"A_y[{i}]"] for i in range(1, 7)])
    return (min(xs.min(), -0.1) - 0.12, max(xs.max(), 0.2) + 0.12, -0.08, ys.max() + 0.12)


def frames_png(result: np.ndarray, path: str | Path, times=(0.0, 0.06, 0.12, 0.18, 0.24, 0.30, 0.36),
               what: str = "under velocity-PI + feed-forward control") -> Path:
    """Stroboscopic figure after the seed's Figure 2: postures at the given times side by side."""
    plt = _pyplot()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, len(times), figsize=(1.9 * len(times), 3.4), sharey=True,
                             constrained_layout=True)
    x0, x1, y0, y1 = _extent(result)
    for ax, tt in zip(axes, times):
        k = int(round(tt / H))
        row = result[k]
        _setup_axes(ax)
        _draw_posture(ax, _reference_posture(row), ghost=True)
        _draw_posture(ax, _segments_from_result(row))
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_title(f"t = {row['time']:.2f} s", fontsize=10)
        if ax is not axes[0]:
            ax.set_ylabel("")
        ax.set_xlabel("x (m)")
    fig.suptitle(f"PassiveExo5 single-support phase {what} (thick: weighty rigid parts, "
                 "thin: spring sections, grey: reference)", fontsize=10)
    fig.legend(handles=_legend_handles(), loc="lower center", ncol=6, fontsize=7, bbox_to_anchor=(0.5, -0.06))
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def animate(result: np.ndarray, path: str | Path, every: int = 6, fps: int = 15,
            frame_png: str | Path | None = None, what: str = "under velocity-PI control") -> Path:
    """GIF of the motion (every `every`-th record row; PillowWriter). Optionally save the middle frame as PNG."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    idx = list(range(0, len(result), every))
    if idx[-1] != len(result) - 1:
        idx.append(len(result) - 1)
    x0, x1, y0, y1 = _extent(result)
    fig, ax = plt.subplots(figsize=(5.4, 7.4), constrained_layout=True)
    dynamic: list = []
    (trace,) = ax.plot([], [], color="C3", lw=0.8, ls=":", zorder=2)
    label = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9)
    _setup_axes(ax, f"PassiveExo5 {what}")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    from matplotlib.lines import Line2D

    handles = _legend_handles() + [Line2D([], [], color="C3", lw=0.8, ls=":", label="swing ankle A5 path")]
    fig.legend(handles=handles, loc="outside lower center", ncol=2, fontsize=7)

    def draw(j):
        for a in dynamic:
            a.remove()
        dynamic.clear()
        k = idx[j]
        row = result[k]
        dynamic.extend(_draw_posture(ax, _reference_posture(row), ghost=True))
        dynamic.extend(_draw_posture(ax, _segments_from_result(row)))
        trace.set_data(result["A_x[5]"][: k + 1], result["A_y[5]"][: k + 1])
        rms = max(abs(math.degrees(row[f"phi[{i}]"] - row[f"phi_ref[{i}]"])) for i in range(1, NL + 1))
        label.set_text(f"t = {row['time']:.3f} s\nmax |phi - phi_ref| = {rms:.2f} deg")
        return dynamic + [trace, label]

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    if frame_png is not None:
        draw(len(idx) // 2)
        fig.savefig(str(frame_png), dpi=100)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------------------
# script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default=str(REPO / "dist" / "PassiveExo5.fmu"), help="path of PassiveExo5.fmu")
    ap.add_argument("--out", default=str(REPO / "out"), help="output directory")
    ap.add_argument("--feedforward", default=str(DEFAULT_FEEDFORWARD), help="feed-forward table (CSV)")
    ap.add_argument("--controller-off", action="store_true",
                    help="feed-forward of the start only, no feedback (the negative case)")
    ap.add_argument("--no-figures", action="store_true", help="write the CSV only")
    args = ap.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    on = not args.controller_off
    result = run(args.fmu, controller_on=on, feedforward_csv=args.feedforward)
    prefix = "passive_exo5_pi" if on else "passive_exo5_ff_only"
    written = [write_csv(result, out / (CSV_NAME if on else CSV_NAME_OFF))]
    if not args.no_figures:
        written += plot(result, out, prefix=prefix)
        what = "under velocity-PI + feed-forward control" if on else "with the start feed-forward only"
        written.append(frames_png(result, out / f"{prefix}_frames.png", what=what))
        written.append(animate(result, out / f"{prefix}.gif",
                               what="under velocity-PI control" if on else "without feedback"))
    for p in written:
        print(p)

    rms, mx = tracking_errors(result)
    print(f"\ntracking error phi - phi_ref ({'PI + feed-forward' if on else 'controller off'}), deg:")
    print(f"{'hinge':<32}{'RMS':>10}{'max':>10}")
    for i in range(NL):
        print(f"{i + 1} {HINGE_NAMES[i]:<30}{rms[i]:10.3f}{mx[i]:10.3f}")
    fb = feedback_share(result)
    print("\ntorques, N.m:")
    for i in range(NL):
        tau = result[f"tau[{i + 1}]"]
        print(f"{i + 1} {HINGE_NAMES[i]:<30} [{tau.min():9.2f}, {tau.max():9.2f}]   "
              f"max |tau - tau_ff| = {fb[i]:7.3f}")
    res = energy_residual(result)
    print(f"\nenergy balance residual max |.| = {np.max(np.abs(res)):.3e} J, "
          f"energy scale {energy_scale(result):.2f} J")
    return 0


if __name__ == "__main__":
    sys.exit(main())
