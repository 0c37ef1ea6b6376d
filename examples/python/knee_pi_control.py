#!/usr/bin/env python3
"""KneeExo4Bar under seed 001's two PI loops: an fmpy co-simulation master, plus the figures of the design.

Module and script. The master imports ``KneeExo4Bar.fmu`` (FMI 2.0 Co-Simulation, built by
``cargo run --release -q -p fmu-export -- build --out dist``) through fmpy and closes the seed's two loops
(ADAMS plant, Simulink PI controllers): a PI on the crank angular velocity that tracks a desired crank velocity
profile, and a PI on the torso angular velocity that keeps the torso upright. It runs with the balance spring
(spring_fraction 0.5, the model's default partial compensation) and without it (0).

    python examples/python/knee_pi_control.py --fmu dist/KneeExo4Bar.fmu --out out/

writes ``out/knee_pi_spring_fmpy.csv`` and ``out/knee_pi_nospring_fmpy.csv``, the result figures, a
stroboscopic PNG and a GIF animation, and prints the figures compared with the seed's in docs/KNEE_RESULTS.md.
``--design`` also draws the design (docs/img/knee_exo4bar_design.png) and the seed's Fig. 8, the rocker against
the crank angular velocity under the STEP drive (docs/img/knee_exo4bar_velocity_ratio.png).

The scenario (docs/KNEE_RESULTS.md)
===================================
- 0 to 0.25 s, standing: the user stands on the exoskeleton leg (knee flexed 5 deg, torso upright, the
  contralateral foot 5 mm above the floor); the FMU starts in static equilibrium (init_equilibrium) and reports
  the holding torques tau_crank_static, tau_stab_static, which preset the PI outputs (bumpless start).
- 0.25 to 0.45 s, weight shift: the contralateral leg extends by contra_extension = 35 mm (an Adams STEP, the
  model's shift_time/shift_duration), takes the weight and lifts the pelvis about 27 mm; the exoskeleton foot
  leaves the floor.
- 0.45 to 1.25 s, swing: the crank follows the desired velocity profile, a flexion pulse and the mirror
  extension pulse: w_ref(t) = d/dt { -0.8 rad * [STEP(t, 0.45, 0, 0.85, 1) - STEP(t, 0.85, 0, 1.25, 1)] },
  peak 3 rad/s. -0.8 rad is clockwise, the knee-flexion direction of the default linkage; with the thigh held
  still this stroke would flex the knee from 5 to 26.6 deg.
- 1.25 to 1.45 s, weight return: the contralateral leg retracts and the exoskeleton leg takes the weight again.

The algorithm, exactly (the Rust master examples/src/knee_pi.rs does the same operations in the
same order; the tests require the two to agree to 1e-9):

- h = 1e-3 s, N = 1500, t_k = k * h. Instantiate; setupExperiment(tolerance 1e-6, start 0, stop 1.5); set
  spring_fraction = F and contra_extension = 0.035; enter and exit initialization mode.
- tc0 = tau_crank_static, ts0 = tau_stab_static, th0 = theta_crank; Ic = Is = 0.
- For k = 0..1499: read the outputs at t_k; ec = w_ref(t_k) - w_crank; Ic = Ic + ec * h;
  tau_crank = (tc0 + KP_CRANK * ec) + KI_CRANK * Ic; es = 0.0 - w_torso; Is = Is + es * h;
  tau_stab = (ts0 + KP_TORSO * es) + KI_TORSO * Is; setReal; doStep(t_k, h).
- Row k of the record: the outputs at t_k, the torques applied over [t_k, t_k + h] (row 1500 repeats the last),
  w_ref(t_k) and theta_crank_ref = th0 + offset(t_k).

Gains: KP_CRANK = 10 N.m.s/rad, KI_CRANK = 100 N.m/rad. The loop is sampled (torque held over 1 ms); it stays
stable while Kp h / J < 2 for the smallest inertia the crank meets, about 0.0105 kg.m2 (the motor's reflected
0.01 plus the bars) near the knee's extension toggle; Kp = 10 keeps Kp h / J near 1. KP_TORSO = 300 N.m.s/rad,
KI_TORSO = 3000 N.m/rad: with the torso's 9.5 kg.m2 about the hip, omega_n = 18 rad/s, damping 0.9. Both
Ki = 10 Kp (integral corner 10 rad/s, as in the PassiveExo5 master).

Units: angles rad in the data, deg in the figures and the printed figures.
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

H = 1e-3
N_STEPS = 1500
T_END = 1.5
TOLERANCE = 1e-6
KP_CRANK = 10.0  # N.m.s/rad
KI_CRANK = 100.0  # N.m/rad
KP_TORSO = 300.0  # N.m.s/rad
KI_TORSO = 3000.0  # N.m/rad
CRANK_STROKE = -0.8  # rad
FLEX_START, FLEX_END, EXT_END = 0.45, 0.85, 1.25  # s
CONTRA_EXTENSION = 0.035  # m
SPRING_WITH = 0.5
STANDING_END = 0.25  # s, the seed's standing phase
PHASES = ((0.0, 0.25, "standing"), (0.25, 0.45, "weight shift"), (0.45, 1.25, "swing"),
          (1.25, 1.45, "weight return"))

OUTPUTS = [
    "x_hip", "y_hip", "theta_torso", "theta_thigh", "phi_crank", "vx_hip", "vy_hip", "w_torso", "w_thigh",
    "dphi_crank", "w_crank", "w_shank", "knee_angle", "hip_angle", "theta_crank", "transmission_angle",
    "velocity_ratio", "tau_crank_reaction", "tau_hip_reaction", "Fn_heel", "Ft_heel", "Fn_toe", "Ft_toe",
    "Fn_contra", "Ft_contra", "Fn_foot", "Ft_foot", "E_kin", "E_pot", "E_total", "W_in", "W_diss",
    "knee_x", "knee_y", "ankle_x", "ankle_y", "heel_x", "heel_y", "toe_x", "toe_y", "crank_x", "crank_y",
    "rocker_x", "rocker_y", "shoulder_x", "shoulder_y", "contra_x", "contra_y", "spring_torso_x",
    "spring_torso_y", "spring_thigh_x", "spring_thigh_y",
]
EXTRA = ["tau_crank", "tau_stab", "w_crank_ref", "theta_crank_ref"]
RUNS = (("spring", SPRING_WITH), ("nospring", 0.0))

# The seed's figures (docs/KNEE_RESULTS.md).
SEED = {"knee_rom": 20.0, "hip_rom_spring": 10.0, "crank_standing": 14.0, "crank_swing_nospring": 1.0,
        "crank_swing_spring": 2.0}


# --------------------------------------------------------------------------------------------------------
# Adams STEP and the desired profile


def step(x, x0, h0, x1, h1):
    """Adams STEP(x, x0, h0, x1, h1): h0 + (h1 - h0) D^2 (3 - 2 D), D = (x - x0)/(x1 - x0), clamped."""
    if x <= x0:
        return h0
    if x >= x1:
        return h1
    d = (x - x0) / (x1 - x0)
    return h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d)


def step_dx(x, x0, h0, x1, h1):
    """d STEP / dx."""
    if x <= x0 or x >= x1:
        return 0.0
    d = (x - x0) / (x1 - x0)
    return (h1 - h0) * 6.0 * d * (1.0 - d) / (x1 - x0)


def desired_crank_velocity(t: float) -> float:
    """w_ref(t) in rad/s."""
    return CRANK_STROKE * (step_dx(t, FLEX_START, 0.0, FLEX_END, 1.0) - step_dx(t, FLEX_END, 0.0, EXT_END, 1.0))


def desired_crank_offset(t: float) -> float:
    """Desired crank angle change from the start, rad."""
    return CRANK_STROKE * (step(t, FLEX_START, 0.0, FLEX_END, 1.0) - step(t, FLEX_END, 0.0, EXT_END, 1.0))


# --------------------------------------------------------------------------------------------------------
# the master


def run(fmu_path: str | Path, spring_fraction: float, crank_pi: bool = True, tolerance: float = TOLERANCE,
        interface: str = "CoSimulation") -> np.ndarray:
    """Co-simulate; return the record as a structured array (fields "time", OUTPUTS, EXTRA; 1501 rows).

    interface="ModelExchange" runs the same loop on the FMU's Model Exchange interface, integrated by CVODE
    between the communication points (model_exchange.py), with `tolerance` as CVODE's relative tolerance."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave

    if interface not in ("CoSimulation", "ModelExchange"):
        raise ValueError(f"interface {interface!r}: use 'CoSimulation' or 'ModelExchange'")
    me = interface == "ModelExchange"

    fmu_path = str(fmu_path)
    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    missing = [n for n in OUTPUTS + ["tau_crank", "tau_stab", "spring_fraction", "contra_extension",
                                     "tau_crank_static", "tau_stab_static"] if n not in vr]
    if missing:
        raise ValueError(f"{fmu_path}: no variables {missing}")
    vr_out = [vr[n] for n in OUTPUTS]
    i_wc, i_wt = OUTPUTS.index("w_crank"), OUTPUTS.index("w_torso")
    fields = ["time"] + OUTPUTS + EXTRA
    result = np.zeros(N_STEPS + 1, dtype=[(n, np.float64) for n in fields])

    unzipdir = extract(fmu_path)
    kind = FMU2Model if me else FMU2Slave
    identifier = (md.modelExchange if me else md.coSimulation).modelIdentifier
    fmu = kind(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=identifier, instanceName="knee_pi_control")
    try:
        fmu.instantiate()
        fmu.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=T_END)
        fmu.setReal([vr["spring_fraction"], vr["contra_extension"]], [float(spring_fraction), CONTRA_EXTENSION])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        stepper = None
        if me:
            from model_exchange import ModelExchangeStepper

            stepper = ModelExchangeStepper(fmu, md, 0.0, tolerance)
        tc0, ts0, th0 = fmu.getReal([vr["tau_crank_static"], vr["tau_stab_static"], vr["theta_crank"]])
        ic = 0.0
        is_ = 0.0
        tc, ts = tc0, ts0
        for k in range(N_STEPS + 1):
            t = k * H
            y = fmu.getReal(vr_out)
            w_ref = desired_crank_velocity(t)
            if k < N_STEPS:
                ec = w_ref - y[i_wc]
                ic = ic + ec * H
                if crank_pi:
                    tc = (tc0 + KP_CRANK * ec) + KI_CRANK * ic
                es = 0.0 - y[i_wt]
                is_ = is_ + es * H
                ts = (ts0 + KP_TORSO * es) + KI_TORSO * is_
            result[k] = tuple([t] + list(y) + [tc, ts, w_ref, th0 + desired_crank_offset(t)])
            if k < N_STEPS:
                if not (math.isfinite(tc) and math.isfinite(ts)):
                    raise RuntimeError(f"non-finite torque at t = {t}")
                fmu.setReal([vr["tau_crank"], vr["tau_stab"]], [tc, ts])
                if stepper is None:
                    fmu.doStep(currentCommunicationPoint=t, communicationStepSize=H)
                else:
                    stepper.inputs_changed()
                    stepper.do_step(t, H)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    return result


# --------------------------------------------------------------------------------------------------------
# evaluation


def metrics(r: np.ndarray) -> dict:
    """The figures of docs/KNEE_RESULTS.md (angles deg, torques N.m, times s, energies J).

    knee_rom, hip_rom: max - min of knee_angle and hip_angle; hip_min/hip_max: extremes of hip_angle - hip_angle(0);
    crank_standing: max |tau_crank| for t < 0.25 s (the seed's standing phase, the leg bears the weight);
    crank_bearing: max |tau_crank| while the exoskeleton foot carries >= 90 % of the weight (also at the return);
    crank_swing: max |tau_crank| while the exoskeleton foot is off the floor; swing_time: how long it is off;
    crank_error: max |theta_crank - theta_crank_ref|; torso_tilt: max |theta_torso|;
    energy_residual: max |E_total - E_total(0) - (W_in - W_diss)|; energy_scale: max of E_kin, |W_in|, W_diss.
    Torques over the applied rows 0..1499 (row 1500 repeats the last).
    """
    deg = 180.0 / math.pi
    t = r["time"]
    tau = np.abs(r["tau_crank"][:-1])
    fn = r["Fn_foot"]
    weight = fn[0] + r["Fn_contra"][0]
    hip = r["hip_angle"]

    def pick(mask):
        m = mask[:-1]
        return float(tau[m].max()) if m.any() else 0.0

    e = r["E_total"]
    return {
        "knee_rom": float(np.ptp(r["knee_angle"]) * deg),
        "hip_min": float((hip - hip[0]).min() * deg),
        "hip_max": float((hip - hip[0]).max() * deg),
        "hip_rom": float(np.ptp(hip) * deg),
        "crank_standing": pick(t < STANDING_END),
        "crank_bearing": pick(fn >= 0.9 * weight),
        "crank_swing": pick(fn == 0.0),
        "swing_time": float(np.count_nonzero(fn == 0.0) * H),
        "crank_error": float(np.abs(r["theta_crank"] - r["theta_crank_ref"]).max() * deg),
        "torso_tilt": float(np.abs(r["theta_torso"]).max() * deg),
        "energy_residual": float(np.abs(e - e[0] - (r["W_in"] - r["W_diss"])).max()),
        "energy_scale": float(np.max(np.maximum(np.maximum(r["E_kin"], np.abs(r["W_in"])), r["W_diss"]))),
        "weight": float(weight),
    }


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
        rows = [tuple(float(x) for x in row) for row in reader if row]
    return np.array(rows, dtype=[(n, np.float64) for n in header])


# --------------------------------------------------------------------------------------------------------
# the four-bar, re-implemented independently of fmu-core (the tests compare it with the FMU's outputs)

# The default design (docs/KNEE_EXO4BAR.md).
L_CRANK, L_COUPLER, L_ROCKER, L_FRAME, BRANCH = 0.06, 0.40, 0.10, 0.4008, 1.0


def closure(phi: float, a=L_CRANK, b=L_COUPLER, c=L_ROCKER, d=L_FRAME, branch=BRANCH):
    """Exact closure at crank angle phi (rad, frame coordinates: O2 at 0, O4 at (d, 0)): returns
    (psi, chi, dpsi/dphi, A, B), by the law of cosines in the triangle A-O4-B."""
    ax, ay = a * math.cos(phi), a * math.sin(phi)
    dx, dy = d - ax, -ay
    e = math.hypot(dx, dy)
    # angle at A between A->O4 and A->B
    cos_a = (b * b + e * e - c * c) / (2.0 * b * e)
    ang = math.acos(max(-1.0, min(1.0, cos_a)))
    chi = math.atan2(dy, dx) + branch * ang
    bx, by = ax + b * math.cos(chi), ay + b * math.sin(chi)
    psi = math.atan2(by, bx - d)
    dpsi = a * math.sin(chi - phi) / (c * math.sin(chi - psi))
    return psi, chi, dpsi, (ax, ay), (bx, by)


def psi_max(a=L_CRANK, b=L_COUPLER, c=L_ROCKER, d=L_FRAME, branch=BRANCH) -> float:
    """Largest rocker angle: crank and coupler collinear, |O2 B| = b - a (folded) for branch +1."""
    best = -1e9
    for r in (b - a, b + a):
        cos_o4 = (d * d + c * c - r * r) / (2 * d * c)
        best = max(best, branch * (math.pi - math.acos(cos_o4)))
    return best


def knee_of_crank(phi: float) -> float:
    """Knee flexion (rad) at crank angle phi relative to the thigh (knee straight at psi_max)."""
    return psi_max() - closure(phi)[0]


def crank_for_knee(knee: float) -> float:
    """Crank angle (rad) for knee flexion `knee` on the default stroke (dpsi/dphi > 0), by bisection between the
    two limit positions (the knee falls monotonically from 74 deg to 0 as phi goes from 10.8 to 192.3 deg)."""
    lo, hi = math.radians(10.8), math.radians(192.35)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if knee_of_crank(mid) > knee:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


STANDING_KNEE = math.radians(5.0)


def step_drive(t: float, phi0: float) -> tuple[float, float]:
    """The seed's kinematic drive, STEP(t, 0, 0, 5, 90 deg) + STEP(t, 10, 0, 15, -90 deg), applied in the flexion
    direction (clockwise) from phi0: returns (phi, dphi/dt) in rad and rad/s."""
    q = math.pi / 2
    s = step(t, 0.0, 0.0, 5.0, q) + step(t, 10.0, 0.0, 15.0, -q)
    ds = step_dx(t, 0.0, 0.0, 5.0, q) + step_dx(t, 10.0, 0.0, 15.0, -q)
    return phi0 - s, -ds


def kinematics_table(n: int = 1501) -> dict[str, np.ndarray]:
    """The STEP drive over 0..15 s from the standing crank angle: time, crank and rocker angular velocities
    (relative to the thigh), their ratio, knee and transmission angles."""
    phi0 = crank_for_knee(STANDING_KNEE)
    t = np.linspace(0.0, 15.0, n)
    out = {k: np.zeros(n) for k in ("phi", "w_crank", "w_rocker", "ratio", "knee", "mu")}
    for i, ti in enumerate(t):
        phi, dphi = step_drive(ti, phi0)
        psi, chi, dpsi, _, _ = closure(phi)
        out["phi"][i] = phi
        out["w_crank"][i] = dphi
        out["w_rocker"][i] = dpsi * dphi
        out["ratio"][i] = dpsi
        out["knee"][i] = psi_max() - psi
        out["mu"][i] = abs(math.remainder(psi - chi, 2 * math.pi))
    out["time"] = t
    return out


# --------------------------------------------------------------------------------------------------------
# figures


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _shade_phases(ax):
    colours = ("0.93", "#fdebd0", "#e8f6f3", "#fdebd0")
    for (t0, t1, _), c in zip(PHASES, colours):
        ax.axvspan(t0, t1, color=c, zorder=0)


def plot_results(results: dict[str, np.ndarray], out_dir: str | Path) -> list[Path]:
    """Four PNG figures: angles, torques, contact forces, energy balance."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    deg = 180.0 / math.pi
    style = {"spring": ("C0", f"with spring (f = {SPRING_WITH})"), "nospring": ("C3", "without spring (f = 0)")}
    paths = []

    fig, ax = plt.subplots(3, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    fig.suptitle("KneeExo4Bar, seed 001's co-simulation: crank-velocity PI and torso PI")
    for a in ax:
        _shade_phases(a)
        a.grid(alpha=0.3)
    for name, r in results.items():
        c, lab = style[name]
        t = r["time"]
        ax[0].plot(t, r["knee_angle"] * deg, c, lw=1.6, label=f"knee, {lab}")
        ax[1].plot(t, (r["hip_angle"] - r["hip_angle"][0]) * deg, c, lw=1.6, label=f"hip - hip(0), {lab}")
        ax[2].plot(t, r["theta_crank"] * deg, c, lw=1.6, label=f"crank, {lab}")
    r = results["spring"]
    ax[2].plot(r["time"], r["theta_crank_ref"] * deg, "k--", lw=1.0, label="crank, desired")
    ax[0].set_ylabel("knee flexion (deg)")
    ax[1].set_ylabel("hip flexion change (deg)")
    ax[2].set_ylabel("crank angle from the downward vertical (deg)")
    ax[2].set_xlabel("time (s); shaded: standing, weight shift, swing, weight return")
    for a in ax:
        a.legend(loc="best", fontsize=8)
    p = out_dir / "knee_pi_angles.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(3, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    fig.suptitle("KneeExo4Bar: crank torque (the seed's Fig. 15), hip reaction torque (Fig. 16), stability torque")
    for a in ax:
        _shade_phases(a)
        a.grid(alpha=0.3)
    for name, r in results.items():
        c, lab = style[name]
        t = r["time"][:-1]
        ax[0].plot(t, r["tau_crank"][:-1], c, lw=1.4, drawstyle="steps-post", label=lab)
        ax[1].plot(r["time"], r["tau_hip_reaction"], c, lw=1.4, label=lab)
        ax[2].plot(t, r["tau_stab"][:-1], c, lw=1.4, drawstyle="steps-post", label=lab)
    ax[0].set_ylabel("tau_crank (N.m)")
    ax[1].set_ylabel("tau_hip_reaction on the torso (N.m)")
    ax[2].set_ylabel("tau_stab (N.m)")
    ax[2].set_xlabel("time (s)")
    for a in ax:
        a.legend(loc="best", fontsize=8)
    p = out_dir / "knee_pi_torques.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True, constrained_layout=True)
    fig.suptitle("KneeExo4Bar: contact forces (with spring)")
    r = results["spring"]
    for a in ax:
        _shade_phases(a)
        a.grid(alpha=0.3)
    for n, c in (("Fn_heel", "C0"), ("Fn_toe", "C1"), ("Fn_contra", "C2")):
        ax[0].plot(r["time"], r[n], c, lw=1.4, label=n)
    for n, c in (("Ft_heel", "C0"), ("Ft_toe", "C1"), ("Ft_contra", "C2")):
        ax[1].plot(r["time"], r[n], c, lw=1.4, label=n)
    ax[0].set_ylabel("normal force (N)")
    ax[1].set_ylabel("friction force (N)")
    ax[1].set_xlabel("time (s)")
    for a in ax:
        a.legend(loc="best", fontsize=8)
    p = out_dir / "knee_pi_contact.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True, constrained_layout=True)
    fig.suptitle("KneeExo4Bar: energy balance E_total(t) - E_total(0) = W_in - W_diss")
    for name, r in results.items():
        c, lab = style[name]
        de = r["E_total"] - r["E_total"][0]
        w = r["W_in"] - r["W_diss"]
        ax[0].plot(r["time"], de, c, lw=2.2, label=f"E_total - E_total(0), {lab}")
        ax[0].plot(r["time"], w, "k:", lw=1.0)
        ax[1].plot(r["time"], de - w, c, lw=1.2, label=lab)
    ax[0].set_ylabel("energy (J); dotted: W_in - W_diss")
    ax[1].set_ylabel("residual (J)")
    ax[1].set_xlabel("time (s)")
    ax[1].ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    p = out_dir / "knee_pi_energy.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)
    return paths


def _points(row) -> dict[str, np.ndarray]:
    names = ["knee", "ankle", "heel", "toe", "crank", "rocker", "shoulder", "contra", "spring_torso", "spring_thigh"]
    pts = {n: np.array([row[f"{n}_x"], row[f"{n}_y"]]) for n in names}
    pts["hip"] = np.array([row["x_hip"], row["y_hip"]])
    return pts


def _spring_line(p0, p1, turns=7, width=0.008):
    """A zigzag between p0 and p1 (the zero-free-length balance spring)."""
    p0, p1 = np.asarray(p0), np.asarray(p1)
    d = p1 - p0
    n = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
    s = np.linspace(0, 1, 2 * turns + 3)
    off = np.zeros_like(s)
    off[1:-1:2] = width
    off[2:-1:2] = -width
    off[1] = off[-2] = 0.0
    return p0[None, :] + s[:, None] * d[None, :] + off[:, None] * n[None, :]


def draw_posture(ax, row, alpha=1.0, labels=False, human=True):
    """Draw one posture from a record row (the FMU's drawing outputs); return the artists."""
    p = _points(row)
    arts = []

    def seg(a, b, **kw):
        (ln,) = ax.plot([p[a][0], p[b][0]], [p[a][1], p[b][1]], alpha=alpha, **kw)
        arts.append(ln)

    if human:
        seg("hip", "shoulder", color="0.55", lw=10, solid_capstyle="round", zorder=2)
        seg("hip", "knee", color="0.7", lw=9, solid_capstyle="round", zorder=2)
        seg("knee", "ankle", color="0.7", lw=8, solid_capstyle="round", zorder=2)
        foot = np.array([p["ankle"], p["toe"], p["heel"], p["ankle"]])
        (ln,) = ax.plot(foot[:, 0], foot[:, 1], color="0.45", lw=3, alpha=alpha, zorder=3)
        arts.append(ln)
        seg("hip", "contra", color="0.8", lw=5, ls="--", zorder=1)
    # exoskeleton
    seg("hip", "knee", color="k", lw=2.2, zorder=5)  # frame link = thigh bar
    seg("hip", "crank", color="C3", lw=3.5, zorder=6)
    seg("crank", "rocker", color="C0", lw=2.5, zorder=6)
    seg("knee", "rocker", color="C2", lw=3.5, zorder=6)
    z = _spring_line(p["spring_torso"], p["spring_thigh"])
    (ln,) = ax.plot(z[:, 0], z[:, 1], color="C1", lw=1.2, alpha=alpha, zorder=7)
    arts.append(ln)
    pins = np.array([p["hip"], p["knee"], p["crank"], p["rocker"]])
    (ln,) = ax.plot(pins[:, 0], pins[:, 1], "o", ms=5, mfc="white", mec="k", alpha=alpha, zorder=8)
    arts.append(ln)
    if labels:
        for name, text, off in (("hip", "O2 hip (crank pivot)", (0.03, 0.0)), ("knee", "O4 knee", (0.03, -0.01)),
                                ("crank", "A", (-0.04, 0.01)), ("rocker", "B", (0.02, 0.0)),
                                ("contra", "contralateral sole", (0.02, 0.02)),
                                ("spring_torso", "spring (a)", (0.02, 0.0)), ("heel", "heel", (-0.05, -0.03)),
                                ("toe", "toe", (0.0, -0.03))):
            arts.append(ax.annotate(text, p[name], xytext=(p[name][0] + off[0], p[name][1] + off[1]), fontsize=8))
    return arts


def _floor(ax, x0=-0.6, x1=0.6):
    ax.axhline(0.0, color="saddlebrown", lw=1.5, zorder=0)
    ax.fill_between([x0, x1], [-0.05, -0.05], [0.0, 0.0], color="tan", alpha=0.4, zorder=0)
    ax.set_aspect("equal")


def frames_png(r: np.ndarray, path: str | Path, times=(0.0, 0.3, 0.6, 0.85, 1.1, 1.5)) -> Path:
    """Stroboscopic figure after the seed's Figs. 12 and 14: postures at the given times."""
    plt = _pyplot()
    path = Path(path)
    fig, axes = plt.subplots(1, len(times), figsize=(2.2 * len(times), 4.6), sharey=True, constrained_layout=True)
    for ax, tt in zip(axes, times):
        row = r[int(round(tt / H))]
        _floor(ax)
        draw_posture(ax, row)
        ax.set_xlim(-0.35, 0.35)
        ax.set_ylim(-0.05, 1.4)
        ax.set_title(f"t = {row['time']:.2f} s\nknee {math.degrees(row['knee_angle']):.0f} deg", fontsize=9)
        ax.set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    fig.suptitle("KneeExo4Bar under the two PI loops (with spring): grey human, black thigh bar, red crank, "
                 "blue coupler, green rocker, orange spring, dashed contralateral leg", fontsize=9)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def animate(r: np.ndarray, path: str | Path, every: int = 20, fps: int = 25) -> Path:
    """GIF of the motion (every `every`-th record row)."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter

    path = Path(path)
    idx = list(range(0, len(r), every))
    if idx[-1] != len(r) - 1:
        idx.append(len(r) - 1)
    fig, ax = plt.subplots(figsize=(4.4, 6.2), constrained_layout=True)
    _floor(ax)
    ax.set_xlim(-0.4, 0.4)
    ax.set_ylim(-0.05, 1.4)
    ax.set_xlabel("x, walking direction (m)")
    ax.set_ylabel("y, up (m)")
    ax.set_title("KneeExo4Bar, seed 001's co-simulation", fontsize=10)
    (trace,) = ax.plot([], [], color="C3", lw=0.8, ls=":")
    label = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=8)
    dynamic: list = []

    def phase(t):
        for t0, t1, name in PHASES:
            if t0 <= t < t1:
                return name
        return "standing"

    def draw(j):
        for a in dynamic:
            a.remove()
        dynamic.clear()
        k = idx[j]
        row = r[k]
        dynamic.extend(draw_posture(ax, row))
        trace.set_data(r["toe_x"][: k + 1], r["toe_y"][: k + 1])
        label.set_text(f"t = {row['time']:.2f} s  {phase(row['time'])}\n"
                       f"knee {math.degrees(row['knee_angle']):5.1f} deg, hip {math.degrees(row['hip_angle']):5.1f} deg\n"
                       f"tau_crank {row['tau_crank']:6.2f} N.m")
        return dynamic + [trace, label]

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


def standing_row(fmu_path: str | Path) -> np.ndarray:
    """The FMU's outputs at its default start (the standing posture), as a one-row record."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="design")
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        y = fmu.getReal([vr[n] for n in OUTPUTS])
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    rec = np.zeros(1, dtype=[(n, np.float64) for n in ["time"] + OUTPUTS])
    rec[0] = tuple([0.0] + list(y))
    return rec[0]


def design_png(fmu_path: str | Path, path: str | Path) -> Path:
    """The design drawing: the standing posture from the FMU's own geometry outputs, and the linkage in its frame
    with the rocker's full swing and the working stroke."""
    plt = _pyplot()
    path = Path(path)
    row = standing_row(fmu_path)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 7.2), gridspec_kw={"width_ratios": [1, 1.25]},
                                 constrained_layout=True)
    _floor(a1, -0.3, 0.4)
    draw_posture(a1, row, labels=True)
    a1.set_xlim(-0.3, 0.4)
    a1.set_ylim(-0.05, 1.38)
    a1.set_xlabel("x, walking direction (m)")
    a1.set_ylabel("y, up (m)")
    a1.set_title("standing posture (default start values, knee flexed 5 deg)", fontsize=10)

    # The linkage in the thigh frame, drawn with the thigh hanging: frame x' down, y' forward.
    def to_plot(xp, yp):
        return np.array([yp, -xp])

    lim = (math.radians(10.8), math.radians(192.35))
    phis = np.linspace(-math.pi, math.pi, 721)
    bs = np.array([to_plot(*closure(ph)[4]) for ph in phis])
    a2.plot(bs[:, 0], bs[:, 1], color="C2", lw=0.8, ls=":", label="path of B over a crank turn")
    circ = np.array([to_plot(L_CRANK * math.cos(ph), L_CRANK * math.sin(ph)) for ph in phis])
    a2.plot(circ[:, 0], circ[:, 1], color="C3", lw=0.8, ls=":", label="path of A")
    phi0 = crank_for_knee(STANDING_KNEE)
    stroke = np.linspace(phi0, phi0 - math.pi / 2, 7)
    for i, ph in enumerate(stroke):
        psi, chi, _, A, B = closure(ph)
        A, B, O4 = to_plot(*A), to_plot(*B), to_plot(L_FRAME, 0.0)
        al = 1.0 if i in (0, len(stroke) - 1) else 0.25
        a2.plot([0, A[0]], [0, A[1]], color="C3", lw=3, alpha=al)
        a2.plot([A[0], B[0]], [A[1], B[1]], color="C0", lw=2, alpha=al)
        a2.plot([O4[0], B[0]], [O4[1], B[1]], color="C2", lw=3, alpha=al)
        shank_dir = psi - psi_max()  # the shank is the rocker turned by gamma = -psi_max
        S = O4 + 0.12 * to_plot(math.cos(shank_dir), math.sin(shank_dir))
        a2.plot([O4[0], S[0]], [O4[1], S[1]], color="0.6", lw=6, alpha=al * 0.8, solid_capstyle="round")
    for ph, name in ((lim[1], "extension limit (knee 0 deg)"), (lim[0], "flexion limit (knee 74 deg)")):
        psi, chi, _, A, B = closure(ph)
        A, B = to_plot(*A), to_plot(*B)
        a2.plot([0, A[0], B[0]], [0, A[1], B[1]], color="k", lw=0.8, ls="--")
        a2.annotate(name, B, xytext=(B[0] + 0.01, B[1] + 0.015), fontsize=8)
    a2.plot([0, 0], [0, -L_FRAME], color="k", lw=2.2)
    a2.plot([0, 0], [0, -L_FRAME], "o", mfc="white", mec="k")
    a2.annotate(f"frame d = l_thigh = {L_FRAME} m", (0.0, -0.2), xytext=(-0.15, -0.2), fontsize=8)
    a2.annotate(f"crank a = {L_CRANK} m", (0.0, 0.0), xytext=(0.05, 0.03), fontsize=8, color="C3")
    a2.annotate(f"coupler b = {L_COUPLER} m", (0.08, -0.2), xytext=(0.1, -0.15), fontsize=8, color="C0")
    a2.annotate(f"rocker c = {L_ROCKER} m", (0.08, -0.38), xytext=(0.1, -0.33), fontsize=8, color="C2")
    a2.set_aspect("equal")
    a2.set_xlim(-0.2, 0.3)
    a2.set_ylim(-0.56, 0.08)
    a2.set_xlabel("y' forward (m)")
    a2.set_ylabel("x' along the thigh, down (m)")
    k_end = math.degrees(knee_of_crank(phi0 - math.pi / 2))
    a2.set_title(f"the Grashof crank-rocker in the thigh frame (thigh hanging): the working stroke,\n"
                 f"crank 90 deg clockwise from standing, knee 5 to {k_end:.1f} deg (solid ends; grey: shank);\n"
                 f"the two toggle positions of the rocker (dashed)", fontsize=10)
    a2.legend(loc="lower left", fontsize=8)
    a2.grid(alpha=0.3)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def velocity_ratio_png(path: str | Path) -> Path:
    """The seed's Fig. 8: rocker against crank angular velocity under the STEP drive, and their ratio."""
    plt = _pyplot()
    path = Path(path)
    k = kinematics_table()
    t = k["time"]
    fig = plt.figure(figsize=(13, 9), constrained_layout=True)
    gs = fig.add_gridspec(3, 2, width_ratios=[1.6, 1])
    ax = [fig.add_subplot(gs[0, 0])]
    ax += [fig.add_subplot(gs[i, 0], sharex=ax[0]) for i in (1, 2)]
    side = fig.add_subplot(gs[:, 1])
    fig.suptitle("KneeExo4Bar four-bar under the seed's drive STEP(t,0,0,5,90 deg) + STEP(t,10,0,15,-90 deg)\n"
                 "(from the standing position, in the flexion direction); velocities relative to the thigh")
    side.plot(np.degrees(k["w_crank"]), np.degrees(k["w_rocker"]), "C2", lw=1.6)
    side.axhline(0, color="k", lw=0.6)
    side.axvline(0, color="k", lw=0.6)
    side.set_xlabel("crank angular velocity (deg/s)")
    side.set_ylabel("rocker angular velocity (deg/s)")
    side.set_title("rocker against crank angular velocity (the seed's Fig. 8)", fontsize=10)
    side.grid(alpha=0.3)
    ax[0].plot(t, np.degrees(k["w_crank"]), "C3", label="crank angular velocity")
    ax[0].plot(t, np.degrees(k["w_rocker"]), "C2", label="rocker (shank) angular velocity")
    ax[0].set_ylabel("deg/s")
    m = np.abs(k["w_crank"]) > 1e-3
    ax[1].plot(t[m], k["ratio"][m], "k.", ms=2, label="omega_rocker / omega_crank (closure Jacobian)")
    ax[1].set_ylabel("velocity ratio (1)")
    ax[2].plot(t, np.degrees(k["knee"]), "C0", label="knee flexion")
    ax[2].plot(t, np.degrees(k["mu"]), "C1", label="transmission angle")
    ax[2].set_ylabel("deg")
    ax[2].set_xlabel("time (s)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=8)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------------------
# script


def print_table(ms: dict[str, dict]):
    s, n = ms["spring"], ms["nospring"]
    print(f"\n{'figure':<46}{'with spring':>14}{'without':>12}{'seed':>22}")
    print(f"{'knee range of motion (deg)':<46}{s['knee_rom']:>14.1f}{n['knee_rom']:>12.1f}{'about 20':>22}")
    print(f"{'hip excursion from standing, min..max (deg)':<46}{s['hip_min']:>7.1f}..{s['hip_max']:<5.1f}"
          f"{n['hip_min']:>6.1f}..{n['hip_max']:<4.1f}{'10 / negative':>21}")
    print(f"{'hip range of motion (deg)':<46}{s['hip_rom']:>14.1f}{n['hip_rom']:>12.1f}")
    print(f"{'peak crank torque, standing t < 0.25 s (N.m)':<46}{s['crank_standing']:>14.2f}"
          f"{n['crank_standing']:>12.2f}{'about 14':>22}")
    print(f"{'peak crank torque, bearing weight (N.m)':<46}{s['crank_bearing']:>14.2f}{n['crank_bearing']:>12.2f}")
    print(f"{'peak crank torque in swing (N.m)':<46}{s['crank_swing']:>14.2f}{n['crank_swing']:>12.2f}"
          f"{'< 2 / < 1':>22}")
    print(f"{'foot off the floor (s)':<46}{s['swing_time']:>14.3f}{n['swing_time']:>12.3f}")
    print(f"{'crank tracking error, max (deg)':<46}{s['crank_error']:>14.2f}{n['crank_error']:>12.2f}")
    print(f"{'torso tilt, max (deg)':<46}{s['torso_tilt']:>14.2f}{n['torso_tilt']:>12.2f}")
    print(f"{'energy balance residual (J)':<46}{s['energy_residual']:>14.2e}{n['energy_residual']:>12.2e}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default=str(REPO / "dist" / "KneeExo4Bar.fmu"), help="path of KneeExo4Bar.fmu")
    ap.add_argument("--out", default=str(REPO / "out"), help="output directory")
    ap.add_argument("--no-figures", action="store_true", help="write the CSV files only")
    ap.add_argument("--design", action="store_true",
                    help="also draw the design and the velocity ratio (Fig. 8) into docs/img/")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, ms, written = {}, {}, []
    for name, f in RUNS:
        results[name] = run(args.fmu, f)
        ms[name] = metrics(results[name])
        written.append(write_csv(results[name], out / f"knee_pi_{name}_fmpy.csv"))
    if not args.no_figures:
        written += plot_results(results, out)
        written.append(frames_png(results["spring"], out / "knee_pi_frames.png"))
        written.append(animate(results["spring"], out / "knee_pi.gif"))
    if args.design:
        img = REPO / "docs" / "img"
        img.mkdir(parents=True, exist_ok=True)
        written.append(design_png(args.fmu, img / "knee_exo4bar_design.png"))
        written.append(velocity_ratio_png(img / "knee_exo4bar_velocity_ratio.png"))
    for p in written:
        print(p)
    print_table(ms)
    return 0


if __name__ == "__main__":
    sys.exit(main())
