#!/usr/bin/env python3
"""Plots KneeExo4Bar's balance-spring sweep (docs/ASSIST.md section 2).

    cargo run --release -p exo-examples --example knee_spring_sweep -- --fmu dist/KneeExo4Bar.fmu
    python examples/python/knee_spring_sweep.py [--csv out/knee_spring_sweep.csv] [--png docs/img/knee_spring_sweep.png]

Left: the largest hip excursion from standing against the spring's torque on the thigh in the standing
posture, per free length / preload / anchor angle / spring fraction of the grid. Right: what it costs, the RMS
of the crank torque and of the stability torque against the hip excursion. Filled markers are springs whose
tension stays within 210 N (the full eq. 8 balancer's 207 N) over the run; hollow ones pull harder.
"""

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
#: Largest tension of a physically sized hip-belt spring, N (docs/ASSIST.md section 2).
T_MAX = 210.0


def load(path):
    rows = [r for r in csv.DictReader(open(path)) if r["ok"] == "1"]
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", default=ROOT / "out/knee_spring_sweep.csv", type=Path)
    ap.add_argument("--png", default=ROOT / "docs/img/knee_spring_sweep.png", type=Path)
    a = ap.parse_args()
    d = load(a.csv)
    phys = d["T_max_N"] <= T_MAX
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    sc = None
    for mask, face in ((phys, None), (~phys, "none")):
        kw = dict(c=d["anchor_deg"][mask], cmap="viridis", vmin=-90, vmax=0, s=22)
        if face == "none":
            ax1.scatter(d["spring_torque0_Nm"][mask], d["hip_max_deg"][mask], facecolors="none",
                        edgecolors=plt.cm.viridis((d["anchor_deg"][mask] + 90) / 90), s=22, linewidths=0.8)
        else:
            sc = ax1.scatter(d["spring_torque0_Nm"][mask], d["hip_max_deg"][mask], **kw)
    ax1.axhline(10.0, color="k", ls="--", lw=0.8)
    ax1.text(0.2, 10.8, "seed: hip up to +10°", fontsize=8)
    ax1.set_xlabel("spring torque on the thigh, standing (N·m, + flexes the hip)")
    ax1.set_ylabel("largest hip excursion from standing (deg)")
    ax1.set_ylim(-2, 60)
    ax1.set_title("hip excursion against the spring's bias")
    fig.colorbar(sc, ax=ax1, label="hip-belt anchor angle (deg)")
    ax2.scatter(d["hip_max_deg"][phys], d["crank_rms_Nm"][phys], s=18, label="tau_crank RMS")
    ax2.scatter(d["hip_max_deg"][phys], d["stab_rms_Nm"][phys], s=18, marker="^", label="tau_stab RMS")
    none = (d["f"] == 0) & (d["preload_N"] == 0)
    bal = (d["f"] == 0.5) & (d["preload_N"] == 0) & (d["free_length_m"] == 0) & (d["anchor_deg"] == 0)
    bias = (d["f"] == 1) & (d["preload_N"] == 0) & (d["free_length_m"] == 0) & (d["anchor_deg"] == -30)
    for m, name in ((none, "no spring"), (bal, "balancer"), (bias, "biased")):
        i = np.flatnonzero(m)[0]
        for y in (d["crank_rms_Nm"][i], d["stab_rms_Nm"][i]):
            ax2.annotate(name, (d["hip_max_deg"][i], y), xytext=(4, 4), textcoords="offset points", fontsize=8)
    ax2.axvline(10.0, color="k", ls="--", lw=0.8)
    ax2.set_xlim(-2, 40)
    ax2.set_xlabel("largest hip excursion from standing (deg)")
    ax2.set_ylabel("RMS torque over the run (N·m)")
    ax2.set_title(f"cost, springs with tension ≤ {T_MAX:.0f} N")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    a.png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.png, dpi=110)
    print(f"wrote {a.png}")


if __name__ == "__main__":
    main()
