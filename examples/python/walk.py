#!/usr/bin/env python3
"""PassiveExo5Walk walking ten steps: an fmpy co-simulation master of the walking FMU.

Module and script. The master imports ``PassiveExo5Walk.fmu`` (FMI 2.0 Co-Simulation, built by
``cargo run --release -q -p fmu-export -- build --out dist``) through fmpy and walks it under the reference
gait's PI + feed-forward controller (fmu_core::passive_exo5::gait, docs/WALKING.md §11):

    python examples/python/walk.py --fmu dist/PassiveExo5Walk.fmu --out out

writes ``out/passive_exo5_walk_fmpy.csv`` (the record) and ``out/passive_exo5_walk_steps_fmpy.csv`` (one row per
step; the Rust master writes the same as ``passive_exo5_walk.csv`` and ``passive_exo5_walk_steps.csv``),
four PNG figures (angles, torques, energy balance, foot clearance), a GIF animation, and prints the per-step
table. ``--docs docs/img`` also copies the figures and the animation there.

The algorithm is the Rust master's (examples/src/passive_walk.rs, whose module docs are the reference); the
floating-point operations are the same, in the same order, so the two records agree (the tests ask 1e-9):

- Table: examples/data/passive_exo5_walk_feedforward.csv (time = the phase s, phi_ref, dphi_ref, xi_eq, tau_ff,
  every 1 ms from 0 to T = 0.45 s), interpolated linearly in s, the last row held beyond T.
- Controller: e = dphi_ref(s) - dphi; I = I + e * dt; tau = (tau_ff(s) + Kp e) + Ki I, Kp = (360, 225, 100,
  30, 105) N.m.s/rad, Ki = 10 Kp; at the start and at every communication point where n_strikes has changed,
  the phase origin becomes t_strike and I = phi_ref(s) - phi first.
- Grid: t_k = k * 1e-3; fmi2SetupExperiment(tolerance 1e-6, start 0, no stop time). When a step contains a
  strike, the master restores the FMU state saved before it and steps to the reported t_strike instead (plus
  1e-9 s if the step ended just before the event), which becomes a communication point: the state there is the
  post-impact state, and the controller restarts there; the next step goes on to the next grid point.
- Start: a lead-in walk from the reference at s = 0.1 s (the springs in static equilibrium) to 5 strikes and on
  to the first communication point at s >= 0.2 s; the demo walk starts at that state (init_equilibrium false)
  and phase, and ends at its 10th strike.
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pi_control import _pyplot, read_csv  # noqa: E402  (PassiveExo5's master: the CSV reader, matplotlib)

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
DEFAULT_TABLE = REPO / "examples" / "data" / "passive_exo5_walk_feedforward.csv"

NL = 5
H = 1e-3
TOLERANCE = 1e-6
STRIKES = 10
LEAD_IN_ROW = 100
LEAD_IN_STRIKES = 5
LEAD_IN_PHASE = 0.2
STRIKE_NUDGE = 1e-9
KP = (360.0, 225.0, 100.0, 30.0, 105.0)  # N.m.s/rad
KI = (3600.0, 2250.0, 1000.0, 300.0, 1050.0)  # N.m/rad

CSV_NAME = "passive_exo5_walk_fmpy.csv"
STEPS_CSV_NAME = "passive_exo5_walk_steps_fmpy.csv"
#: What the Rust master writes (the same columns and values).
RUST_CSV_NAMES = ("passive_exo5_walk.csv", "passive_exo5_walk_steps.csv")
PREFIX = "passive_exo5_walk"

HINGE_NAMES = ("stance ankle", "stance knee", "hip between the thighs", "swing knee", "hip, torso to stance thigh")


def _names(base: str, n: int = NL) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, n + 1)]


REAL_SCALARS = ["E_total", "W_in", "W_diss", "W_impact", "E_spring", "cop_x", "lambda_y", "t_lift_off"]
COLUMNS = (["time", "n_strikes", "stance_leg", "double_support", "t_strike", "s", "x_stance", "swing_y", "y_rear"]
           + _names("phi") + _names("xi") + _names("dphi") + _names("dxi") + _names("tau") + _names("phi_ref")
           + REAL_SCALARS + _names("A_x", 6) + _names("A_y", 6)
           + _names("B_x") + _names("B_y") + _names("C_x") + _names("C_y"))
STEP_COLUMNS = (["step", "t_strike", "duration", "step_length", "double_support", "clearance", "lowest",
                 "energy_lost", "spring_energy"]
                + _names("phi_post") + _names("xi_post") + _names("dphi_post") + _names("dxi_post"))
#: The columns read with fmi2GetReal (the rest are the master's or Integer/Boolean outputs).
REAL_READ = [c for c in COLUMNS if c not in ("time", "n_strikes", "stance_leg", "double_support", "s")
             and not c.startswith("tau[") and not c.startswith("phi_ref[")]


# --------------------------------------------------------------------------------------------------------
# the table and the controller


def load_table(path: str | Path = DEFAULT_TABLE) -> list[dict]:
    """The feed-forward table as a list of rows {"t", "phi", "dphi", "xi", "tau"} (lists of 5 floats)."""
    path = Path(path)
    regen = f"cargo run --release -p fmu-core --example walk_feedforward {path}"
    try:
        text = path.read_text()
    except OSError as e:
        raise SystemExit(f"cannot read the feed-forward table {path}: {e}; regenerate it with `{regen}`")
    rows = []
    for n, line in enumerate(text.splitlines()[1:], start=2):
        v = [float(x) for x in line.split(",")]
        if len(v) != 21:
            raise ValueError(f"{path}:{n}: expected 21 columns, found {len(v)}")
        rows.append({"t": v[0], "phi": v[1:6], "dphi": v[6:11], "xi": v[11:16], "tau": v[16:21]})
    if len(rows) < 2 or rows[0]["t"] != 0.0:
        raise ValueError(f"{path}: expected rows every 1 ms from s = 0; regenerate it with `{regen}`")
    return rows


def interpolate(rows: list[dict], s: float) -> dict:
    """Linear interpolation at phase s, held at the last row beyond T (fmu_core's closed_loop::interpolate)."""
    dt = rows[1]["t"] - rows[0]["t"]
    n = len(rows)
    if s <= 0.0:
        return rows[0]
    if s >= rows[n - 1]["t"]:
        return rows[n - 1]
    i = min(int(math.floor(s / dt)), n - 2)
    a, b = rows[i], rows[i + 1]
    w = (s - a["t"]) / (b["t"] - a["t"])
    lerp = lambda x, y: [x[j] + w * (y[j] - x[j]) for j in range(NL)]  # noqa: E731
    return {"t": s, "phi": lerp(a["phi"], b["phi"]), "dphi": lerp(a["dphi"], b["dphi"]),
            "xi": lerp(a["xi"], b["xi"]), "tau": lerp(a["tau"], b["tau"])}


class Controller:
    """PI + feed-forward on the angular velocities with the phase restarted at each strike."""

    def __init__(self):
        self.integral = [0.0] * NL

    def torques(self, table, s, restart, phi, dphi, dt):
        ff = interpolate(table, s)
        tau = [0.0] * NL
        for j in range(NL):
            if restart:
                self.integral[j] = ff["phi"][j] - phi[j]
            e = ff["dphi"][j] - dphi[j]
            self.integral[j] += e * dt
            tau[j] = ff["tau"][j] + KP[j] * e + KI[j] * self.integral[j]
        return tau, ff


# --------------------------------------------------------------------------------------------------------
# the master


def run(fmu_path: str | Path, table: list[dict], start: dict, strikes: int) -> np.ndarray:
    """Walk the FMU from ``start`` to ``strikes`` strikes; the record as a structured array of COLUMNS.

    ``start``: {"row": r} (the reference at table row r, springs in static equilibrium) or {"phase", "phi",
    "xi", "dphi", "dxi"} (a given single-support state)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    fmu_path = str(fmu_path)
    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(fmu_path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="walk")
    vrs = lambda p: [vr[n] for n in _names(p)]  # noqa: E731
    col = {c: i for i, c in enumerate(COLUMNS)}
    real_vrs = [vr[n] for n in REAL_READ]
    real_at = [col[n] for n in REAL_READ]
    rows = []
    try:
        fmu.instantiate()
        fmu.setupExperiment(tolerance=TOLERANCE, startTime=0.0)
        if "row" in start:
            r0 = table[start["row"]]
            phi0, xi0, dphi0, dxi0, equilibrium, phase0 = r0["phi"], r0["xi"], r0["dphi"], [0.0] * NL, True, r0["t"]
        else:
            phi0, xi0, dphi0, dxi0 = start["phi"], start["xi"], start["dphi"], start["dxi"]
            equilibrium, phase0 = False, start["phase"]
        fmu.setReal(vrs("phi"), list(phi0))
        fmu.setReal(vrs("dphi"), list(dphi0))
        fmu.setReal(vrs("xi"), list(xi0))
        fmu.setReal(vrs("dxi"), list(dxi0))
        fmu.setBoolean([vr["init_equilibrium"]], [equilibrium])
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()

        ctl = Controller()
        t_end_phase = table[-1]["t"]
        origin = -phase0
        n_seen = 0
        t = 0.0
        k = 0
        vr_int = [vr["n_strikes"], vr["stance_leg"]]
        while True:
            t_next = (k + 1) * H
            real = fmu.getReal(real_vrs)
            ints = fmu.getInteger(vr_int)
            ds = fmu.getBoolean([vr["double_support"]])[0]
            row = [0.0] * len(COLUMNS)
            for v, i in zip(real, real_at):
                row[i] = v
            row[col["time"]] = t
            row[col["n_strikes"]] = float(ints[0])
            row[col["stance_leg"]] = float(ints[1])
            row[col["double_support"]] = 1.0 if ds else 0.0
            restart = not rows or ints[0] != n_seen
            if ints[0] != n_seen:
                origin = row[col["t_strike"]]
                n_seen = ints[0]
            s = t - origin
            row[col["s"]] = s
            done = n_seen >= strikes
            if not done and s > 2.0 * t_end_phase:
                raise RuntimeError(f"no heel strike for {s:.3f} s after t = {origin:.4f} s: the walker stopped")
            phi = [row[col["phi[1]"] + j] for j in range(NL)]
            dphi = [row[col["dphi[1]"] + j] for j in range(NL)]
            dt = t_next - t
            if done:
                tau = [rows[-1][col["tau[1]"] + j] for j in range(NL)]
                ff = interpolate(table, s)
            else:
                tau, ff = ctl.torques(table, s, restart, phi, dphi, dt)
            for j in range(NL):
                row[col["tau[1]"] + j] = tau[j]
                row[col["phi_ref[1]"] + j] = ff["phi"][j]
            rows.append(row)
            if done:
                break
            if not all(math.isfinite(x) for x in tau):
                raise RuntimeError(f"non-finite torque at t = {t}: {tau}")
            fmu.setReal(vrs("tau"), tau)
            before = fmu.getFMUstate()
            try:
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            except FMICallException as e:
                raise RuntimeError(f"fmi2DoStep({t}, {dt:e}) at n_strikes = {n_seen}: {e}") from e
            n_now = fmu.getInteger([vr["n_strikes"]])[0]
            if n_now != n_seen:
                ts = fmu.getReal([vr["t_strike"]])[0]
                fmu.setFMUstate(before)
                to_strike = ts - t
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=to_strike)
                t_new = t + to_strike
                if fmu.getInteger([vr["n_strikes"]])[0] != n_now:
                    fmu.doStep(currentCommunicationPoint=t_new, communicationStepSize=STRIKE_NUDGE)
                    t_new += STRIKE_NUDGE
                if fmu.getInteger([vr["n_strikes"]])[0] != n_now:
                    raise RuntimeError(f"stepping from t = {t} to the strike at t = {ts} did not strike")
                fmu.freeFMUstate(before)
                t = t_new
                while (k + 1) * H <= t + 1e-9:
                    k += 1
                continue
            fmu.freeFMUstate(before)
            t = t_next
            k += 1
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    return np.array([tuple(r) for r in rows], dtype=[(c, np.float64) for c in COLUMNS])


def lead_in(fmu_path, table) -> dict:
    """The demo walk's start: the lead-in walk's state at the first point at s >= 0.2 s after its 5th strike."""
    lead = run(fmu_path, table, {"row": LEAD_IN_ROW}, LEAD_IN_STRIKES + 1)
    for r in lead:
        if r["n_strikes"] == LEAD_IN_STRIKES and r["s"] >= LEAD_IN_PHASE:
            get = lambda p: [float(r[n]) for n in _names(p)]  # noqa: E731
            return {"phase": float(r["s"]), "phi": get("phi"), "xi": get("xi"), "dphi": get("dphi"),
                    "dxi": get("dxi")}
    raise RuntimeError("the lead-in walk has no communication point at the start phase")


def demo_walk(fmu_path, table=None, strikes: int = STRIKES) -> np.ndarray:
    if table is None:
        table = load_table()
    return run(fmu_path, table, lead_in(fmu_path, table), strikes)


# --------------------------------------------------------------------------------------------------------
# the per-step summary (passive_walk::steps)


def steps(rec: np.ndarray) -> np.ndarray:
    t, n, ds = rec["time"], rec["n_strikes"], rec["double_support"]
    out = []
    first = 0
    origin = -float(rec["s"][0])
    n_strikes = int(n[-1])
    for j in range(1, n_strikes + 1):
        after = next(r for r in range(first, len(t)) if n[r] >= j)
        last = after - 1
        ts = float(rec["t_strike"][after])
        if j == 1:
            t_lift, dsup = float(t[first]), 0.0
        else:
            r = next((q for q in range(first, last + 1) if ds[q] == 0.0), None)
            if r is not None and r > first:
                # The FMU's lift-off time, read at the first point after it.
                tl = float(rec["t_lift_off"][r])
                t_lift, dsup = tl, tl - origin
            else:
                t_lift, dsup = origin, 0.0
        w0, w1 = t_lift + 0.15 * (ts - t_lift), t_lift + 0.85 * (ts - t_lift)
        clearance = lowest = math.inf
        e_min, e_max = math.inf, -math.inf
        for r in range(first, last + 1):
            e = float(rec["E_spring"][r])
            e_min, e_max = min(e_min, e), max(e_max, e)
            if t[r] >= t_lift and ds[r] == 0.0:
                y = float(rec["swing_y"][r])
                lowest = min(lowest, y)
                if w0 <= t[r] <= w1:
                    clearance = min(clearance, y)
        post = rec[after]
        values = [float(j), ts, ts - origin, float(rec["x_stance"][after] - rec["x_stance"][last]), dsup, clearance,
                  lowest, float(rec["W_impact"][after] - rec["W_impact"][last]), e_max - e_min]
        for p in ("phi", "xi", "dphi", "dxi"):
            values += [float(post[q]) for q in _names(p)]
        out.append(tuple(values))
        origin = ts
        first = after
    return np.array(out, dtype=[(c, np.float64) for c in STEP_COLUMNS])


def table_text(st: np.ndarray) -> str:
    lines = [" step  t_strike  duration  length  double   clear  lost  spring   phi_post (deg)",
             "           (s)       (s)     (m)    (ms)    (mm)   (J)     (J)"]
    for r in st:
        p = " ".join(f"{math.degrees(r[n]):.2f}" for n in _names("phi_post"))
        lines.append(f"{int(r['step']):5d} {r['t_strike']:9.4f} {r['duration']:9.4f} {r['step_length']:7.4f} "
                     f"{r['double_support'] * 1e3:7.2f} {r['clearance'] * 1e3:7.2f} {r['energy_lost']:5.3f} "
                     f"{r['spring_energy']:7.3f}   {p}")
    return "\n".join(lines) + "\n"


def energy_residual(rec: np.ndarray) -> np.ndarray:
    """E_total - W_in + W_diss + W_impact minus its start value (J)."""
    b = rec["E_total"] - rec["W_in"] + rec["W_diss"] + rec["W_impact"]
    return b - b[0]


def energy_scale(rec: np.ndarray) -> float:
    """The largest of max |E_total - E_total(0)|, |W_in|, W_diss, W_impact and E_spring (J)."""
    return float(max(np.max(np.abs(rec["E_total"] - rec["E_total"][0])), np.max(np.abs(rec["W_in"])),
                     np.max(rec["W_diss"]), np.max(rec["W_impact"]), np.max(rec["E_spring"])))


# --------------------------------------------------------------------------------------------------------
# CSV


def write_csv(rec: np.ndarray, path: str | Path) -> Path:
    """A quoted header and every value as repr (reads back exactly)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        f.write(",".join(f'"{c}"' for c in rec.dtype.names) + "\n")
        for r in rec:
            f.write(",".join(repr(float(v)) for v in r) + "\n")
    return path


# --------------------------------------------------------------------------------------------------------
# figures


def _strike_lines(ax, rec):
    ts = np.unique(rec["t_strike"][rec["n_strikes"] > 0])
    for x in ts:
        ax.axvline(x, color="0.75", lw=0.6, zorder=0)


def plot(rec: np.ndarray, st: np.ndarray, out_dir: str | Path) -> list[Path]:
    """Angles, torques, energy balance and foot clearance over time, as PNG; returns the paths."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t = rec["time"]
    paths = []

    fig, axes = plt.subplots(5, 1, figsize=(11, 10), sharex=True, constrained_layout=True)
    fig.suptitle("PassiveExo5Walk, ten steps: hinge angles in the current labels (grey lines: heel strikes)")
    for i, a in enumerate(axes):
        _strike_lines(a, rec)
        a.plot(t, np.degrees(rec[f"phi_ref[{i + 1}]"]), "k--", lw=1.0, label="reference phi_ref(s)")
        a.plot(t, np.degrees(rec[f"phi[{i + 1}]"]), "C0", lw=1.3, label="phi (FMU)")
        a.set_ylabel(f"phi[{i + 1}] (deg)")
        a.set_title(HINGE_NAMES[i], fontsize=9, loc="left")
        a.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time (s)")
    p = out_dir / f"{PREFIX}_angles.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, axes = plt.subplots(5, 1, figsize=(11, 10), sharex=True, constrained_layout=True)
    fig.suptitle("PassiveExo5Walk: hinge torques applied by the PI + feed-forward controller")
    for i, a in enumerate(axes):
        _strike_lines(a, rec)
        a.plot(t, rec[f"tau[{i + 1}]"], "C3", lw=1.0, drawstyle="steps-post")
        a.set_ylabel(f"tau[{i + 1}] (N.m)")
        a.set_title(HINGE_NAMES[i], fontsize=9, loc="left")
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    p = out_dir / f"{PREFIX}_torques.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True, constrained_layout=True)
    fig.suptitle("PassiveExo5Walk: energy balance, E_total - W_in + W_diss + W_impact is constant")
    a1.plot(t, rec["E_total"] - rec["E_total"][0], "C0", lw=1.6, label="E_total - E_total(0)")
    a1.plot(t, rec["W_in"], "C1", lw=1.2, label="W_in (the torques' work)")
    a1.plot(t, rec["W_diss"], "C2", lw=1.2, label="W_diss (hinge and link damping)")
    a1.plot(t, rec["W_impact"], "C3", lw=1.2, drawstyle="steps-post", label="W_impact (heel strikes)")
    a1.plot(t, rec["E_spring"], "C4", lw=0.9, label="E_spring (stored in the springs)")
    a1.set_ylabel("energy (J)")
    a1.grid(alpha=0.3)
    a1.legend(loc="upper left", fontsize=8)
    res = energy_residual(rec)
    a2.plot(t, res, "C3", lw=1.0)
    _strike_lines(a2, rec)
    a2.set_ylabel("residual (J)")
    a2.set_xlabel("time (s)")
    a2.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    a2.grid(alpha=0.3)
    a2.set_title(f"(E_total - W_in + W_diss + W_impact) minus its start value: max |.| = {np.max(np.abs(res)):.2e} J"
                 f" (energy scale {energy_scale(rec):.0f} J)", fontsize=10)
    p = out_dir / f"{PREFIX}_energy.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True, constrained_layout=True,
                                 gridspec_kw={"height_ratios": [3, 1]})
    fig.suptitle("PassiveExo5Walk: the swing foot's height (ankle A5) and the feet on the floor")
    _strike_lines(a1, rec)
    a1.plot(t, 1e3 * rec["swing_y"], "C3", lw=1.2, label="swing_y: swing ankle A5 (rear ankle in double support)")
    a1.plot(t, 1e3 * rec["y_rear"], "C0", lw=0.9, ls="--", label="y_rear: the ankle further back")
    a1.axhline(10.0, color="k", ls=":", lw=1.0, label="10 mm (the tests' clearance bound)")
    a1.axhline(0.0, color="saddlebrown", lw=1.2)
    a1.set_ylabel("height (mm)")
    a1.grid(alpha=0.3)
    a1.legend(loc="upper right", fontsize=8)
    a1.set_title("lowest swing_y from 15 % to 85 % of each swing: "
                 + ", ".join(f"{1e3 * c:.1f}" for c in st["clearance"]) + " mm", fontsize=9)
    a2.fill_between(t, 0, rec["double_support"], step="post", color="C2", alpha=0.6, label="double support")
    a2.set_yticks([0, 1])
    a2.set_yticklabels(["single", "double"])
    a2.set_xlabel("time (s)")
    a2.grid(alpha=0.3)
    p = out_dir / f"{PREFIX}_clearance.png"
    fig.savefig(p, dpi=100)
    plt.close(fig)
    paths.append(p)
    return paths


# the links' hinge points, as indices into A, and the colours of the two physical legs
_LINK_START = (0, 1, 2, 3, 2)
_LINK_END = (1, 2, 3, 4, 5)
LEG_COLOURS = ("C0", "C3")  # physical leg 1 blue, leg 2 red
TORSO_COLOUR = "C2"


def _link_colours(stance_leg: int):
    stance, swing = LEG_COLOURS[stance_leg - 1], LEG_COLOURS[2 - stance_leg]
    return (stance, stance, swing, swing, TORSO_COLOUR)


def animate(rec: np.ndarray, path: str | Path, every: int = 25, fps: int = 20,
            frame_png: str | Path | None = None, frame_time: float | None = None) -> Path:
    """GIF of the walk (every `every`-th grid row): a window following the hip, the floor with a metre scale,
    the footprints of the strikes and the stance foot marked. Optionally one frame (at ``frame_time``, default
    the middle) as PNG."""
    plt = _pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.lines import Line2D

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    grid = np.where(np.abs(rec["time"] / H - np.round(rec["time"] / H)) < 1e-6)[0]
    idx = list(grid[::every])
    if idx[-1] != len(rec) - 1:
        idx.append(len(rec) - 1)
    half = 1.1
    fig, ax = plt.subplots(figsize=(6.4, 4.6), dpi=80, constrained_layout=True)
    x_max = float(np.max(rec["A_x[5]"])) + 2.0
    ax.axhline(0.0, color="saddlebrown", lw=1.5, zorder=1)
    ax.fill_between([-2.0, x_max], [-0.12, -0.12], [0.0, 0.0], color="tan", alpha=0.4, zorder=0)
    for m in range(-2, int(x_max) + 1):
        ax.plot([m, m], [-0.12, 0.0], color="saddlebrown", lw=0.8, zorder=1)
        ax.text(m + 0.02, -0.10, f"{m} m", fontsize=7, color="saddlebrown", zorder=1, clip_on=True)
    ax.set_aspect("equal")
    ax.set_ylim(-0.12, 1.75)
    ax.set_xlabel("x, walking direction (m)")
    ax.set_ylabel("y, up (m)")
    ax.set_title("PassiveExo5Walk: ten steps under PI + feed-forward control", fontsize=10)
    label = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8, family="monospace")
    handles = [Line2D([], [], color=LEG_COLOURS[0], lw=6, label="leg 1"),
               Line2D([], [], color=LEG_COLOURS[1], lw=6, label="leg 2"),
               Line2D([], [], color=TORSO_COLOUR, lw=6, label="torso"),
               Line2D([], [], color="k", lw=1.2, label="spring sections"),
               Line2D([], [], marker="^", color="k", ls="", ms=8, label="stance foot"),
               Line2D([], [], marker="|", color="0.4", ls="", ms=8, label="heel strikes")]
    ax.legend(handles=handles, loc="upper right", fontsize=7, ncol=2)
    dynamic: list = []
    x_strikes = rec["x_stance"]

    def draw(j):
        for a in dynamic:
            a.remove()
        dynamic.clear()
        k = idx[j]
        r = rec[k]
        hip = float(r["A_x[3]"])
        ax.set_xlim(hip - half, hip + half)
        A = np.array([[r[f"A_x[{i}]"], r[f"A_y[{i}]"]] for i in range(1, 7)])
        B = np.array([[r[f"B_x[{i}]"], r[f"B_y[{i}]"]] for i in range(1, NL + 1)])
        C = np.array([[r[f"C_x[{i}]"], r[f"C_y[{i}]"]] for i in range(1, NL + 1)])
        colours = _link_colours(int(r["stance_leg"]))
        for i in range(NL):
            a0, a1 = A[_LINK_START[i]], A[_LINK_END[i]]
            for p0, p1 in ((a0, B[i]), (C[i], a1)):
                (ln,) = ax.plot([p0[0], p1[0]], [p0[1], p1[1]], color=colours[i], lw=6, solid_capstyle="round",
                                zorder=4 if i in (0, 1, 4) else 3)
                dynamic.append(ln)
            (sp,) = ax.plot([B[i][0], C[i][0]], [B[i][1], C[i][1]], color="k", lw=1.2, zorder=5)
            dynamic.append(sp)
        (pts,) = ax.plot(A[:, 0], A[:, 1], "o", ms=4, mfc="white", mec="k", zorder=6)
        dynamic.append(pts)
        seen = np.unique(x_strikes[: k + 1])
        (fp,) = ax.plot(seen[1:], np.zeros(len(seen) - 1), "|", color="0.4", ms=10, zorder=2)
        dynamic.append(fp)
        (st,) = ax.plot([r["x_stance"]], [0.0], "^", color="k", ms=9, zorder=7)
        dynamic.append(st)
        if r["double_support"]:
            (rear,) = ax.plot([r["A_x[5]"]], [0.0], "^", color="0.5", ms=9, zorder=7)
            dynamic.append(rear)
        label.set_text(f"t = {r['time']:5.2f} s   strikes {int(r['n_strikes']):2d}\n"
                       f"stance leg {int(r['stance_leg'])}   {'double' if r['double_support'] else 'single'} support")
        return dynamic + [label]

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    if frame_png is not None:
        j = len(idx) // 2 if frame_time is None else int(np.argmin([abs(rec["time"][i] - frame_time) for i in idx]))
        draw(j)
        fig.savefig(str(frame_png), dpi=100)
    plt.close(fig)
    return path


# --------------------------------------------------------------------------------------------------------
# script


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default=str(REPO / "dist" / "PassiveExo5Walk.fmu"), help="path of PassiveExo5Walk.fmu")
    ap.add_argument("--out", default=str(REPO / "out"), help="output directory")
    ap.add_argument("--feedforward", default=str(DEFAULT_TABLE), help="feed-forward table (CSV)")
    ap.add_argument("--docs", default=None, help="also copy the figures and the animation into this directory")
    ap.add_argument("--no-figures", action="store_true", help="write the CSVs only")
    args = ap.parse_args(argv)
    if not Path(args.fmu).is_file():
        print(f"walk.py: error: {args.fmu} does not exist (build it with "
              "`cargo run --release -p fmu-export -- build --out dist`)", file=sys.stderr)
        return 1
    out = Path(args.out)
    table = load_table(args.feedforward)
    rec = demo_walk(args.fmu, table)
    st = steps(rec)
    written = [write_csv(rec, out / CSV_NAME), write_csv(st, out / STEPS_CSV_NAME)]
    if not args.no_figures:
        figs = plot(rec, st, out)
        gif = animate(rec, out / f"{PREFIX}.gif", frame_png=out / f"{PREFIX}_frame.png")
        written += figs + [gif, out / f"{PREFIX}_frame.png"]
        if args.docs:
            docs = Path(args.docs)
            docs.mkdir(parents=True, exist_ok=True)
            for p in figs + [gif]:
                shutil.copy(p, docs / p.name)
                written.append(docs / p.name)
    for p in written:
        print(p)
    print()
    print(table_text(st), end="")
    res = energy_residual(rec)
    print(f"\nenergy balance: max |E_total - W_in + W_diss + W_impact - start| = {np.max(np.abs(res)):.3e} J, "
          f"energy scale {energy_scale(rec):.1f} J")
    return 0


if __name__ == "__main__":
    sys.exit(main())
