#!/usr/bin/env python3
"""The cost landscape of PassiveExo5's hinge-spring sweep: J_tau2 over its two most influential parameters.

    .venv/bin/python examples/python/sweep_plot.py [--csv out/sweep_passive_exo5.csv] [--out docs/img/sweep_landscape.png]

reads a sweep table (the Rust example ``sweep`` or examples/python/sweep_dask.py; the rows with status ok),
ranks the 10 parameters by their influence on J_tau2, prints the ranking and draws docs/img/sweep_landscape.png.

Influence measure: the first-order variance fraction S_j = Var(E[J_tau2 | x_j]) / Var(J_tau2), the share of
J_tau2's variance that parameter x_j explains alone (the first-order Sobol index). Estimated over the Latin
hypercube as the R^2 of a least-squares cubic polynomial in x_j alone (``first_order``). The two parameters
with the largest S_j are the "two most influential". As a cross-check it also prints the total effect of each
parameter within a full quadratic response surface (all 66 terms: constant, linear, squares and products):
the drop of R^2 when every term containing x_j is removed and the rest refitted (``quadratic_total``); it
counts x_j's interactions too (a hinge's stiffness and rest angle act as a product c (phi - phi_rest)).

The figure: left, the mean J_tau2 in 24 x 24 bins of the two parameters (every other parameter varying over
its range, so the colour is an estimate of E[J_tau2 | x_a, x_b]), the default springs marked; right, S_j and
the quadratic total effect of all 10 parameters.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from itertools import combinations_with_replacement
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
PARAMS = [f"c_hinge[{i}]" for i in range(1, 6)] + [f"phi_rest[{i}]" for i in range(1, 6)]
HINGES = ("stance ankle", "stance knee", "hip between the thighs", "swing knee", "hip, torso")


def load(path) -> tuple[np.ndarray, np.ndarray]:
    """(X: the parameters of the rows with status ok, one column per PARAMS entry; J: their J_tau2)."""
    with open(path, newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    if len(rows) < 20:
        raise SystemExit(f"{path}: {len(rows)} rows with status ok; run a larger sweep (--runs) first")
    x = np.array([[float(r[p]) for p in PARAMS] for r in rows])
    j = np.array([float(r["J_tau2"]) for r in rows])
    return x, j


def first_order(x: np.ndarray, j: np.ndarray, degree: int = 3) -> np.ndarray:
    """S_j per parameter: R^2 of a polynomial of ``degree`` in that parameter alone."""
    var = np.var(j)
    out = []
    for k in range(x.shape[1]):
        coef = np.polynomial.polynomial.polyfit(x[:, k], j, degree)
        out.append(1.0 - np.var(j - np.polynomial.polynomial.polyval(x[:, k], coef)) / var)
    return np.array(out)


def _quadratic_r2(x: np.ndarray, j: np.ndarray, keep: list[int]) -> float:
    cols = [np.ones(len(j))] + [x[:, a] for a in keep]
    cols += [x[:, a] * x[:, b] for a, b in combinations_with_replacement(keep, 2)]
    a = np.array(cols).T
    coef, *_ = np.linalg.lstsq(a, j, rcond=None)
    return 1.0 - np.var(j - a @ coef) / np.var(j)


def quadratic_total(x: np.ndarray, j: np.ndarray) -> tuple[float, np.ndarray]:
    """(R^2 of the full quadratic surface, per parameter the drop of R^2 without its terms)."""
    n = x.shape[1]
    full = _quadratic_r2(x, j, list(range(n)))
    return full, np.array([full - _quadratic_r2(x, j, [a for a in range(n) if a != k]) for k in range(n)])


def _label(k: int) -> str:
    i = k % 5
    return f"{PARAMS[k]} ({HINGES[i]})" + (" [N·m/rad]" if k < 5 else " [deg]")


def _axis_values(x: np.ndarray, k: int) -> np.ndarray:
    return np.degrees(x[:, k]) if k >= 5 else x[:, k]


def plot(x: np.ndarray, j: np.ndarray, s1: np.ndarray, total: np.ndarray, r2: float, out, default=None,
         default_j: float | None = None, bins: int = 24) -> Path:
    """The figure (module docs); ``default``: the default springs in PARAMS order (marked), ``default_j`` their
    J_tau2."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, b = (int(k) for k in np.argsort(-s1)[:2])
    xa, xb = _axis_values(x, a), _axis_values(x, b)
    ea = np.linspace(xa.min(), xa.max(), bins + 1)
    eb = np.linspace(xb.min(), xb.max(), bins + 1)
    total_j, _, _ = np.histogram2d(xa, xb, [ea, eb], weights=j)
    count, _, _ = np.histogram2d(xa, xb, [ea, eb])
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total_j / count

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 5.4), gridspec_kw={"width_ratios": [1.15, 1]})
    mesh = ax.pcolormesh(ea, eb, mean.T, cmap="viridis", shading="flat")
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("mean J_tau2 in the bin [N²·m²·s]")
    if default is not None:
        da, db = _axis_values(default[None, :], a)[0], _axis_values(default[None, :], b)[0]
        label = "default springs" + ("" if default_j is None else f" (J_tau2 = {default_j:.0f})")
        ax.plot([da], [db], marker="*", color="white", markeredgecolor="black", markersize=16, label=label)
        ax.legend(loc="upper right", fontsize=9)
    ax.set_xlabel(_label(a))
    ax.set_ylabel(_label(b))
    ax.set_title(f"J_tau2 = ∫Σ τ² dt over the two most influential parameters\n"
                 f"({len(j)} sets; the other 8 parameters vary across their ranges)", fontsize=10)

    pos = np.arange(len(PARAMS))
    bx.barh(pos - 0.2, s1, height=0.4, label="first-order share S_j (cubic fit in x_j alone)")
    bx.barh(pos + 0.2, total, height=0.4, label=f"total effect in a quadratic surface (R² = {r2:.2f})")
    bx.set_yticks(pos, PARAMS)
    bx.invert_yaxis()
    bx.set_xlabel("fraction of Var(J_tau2)")
    bx.set_title("influence of each parameter on J_tau2", fontsize=10)
    bx.legend(loc="lower right", fontsize=8)
    bx.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--csv", default=str(REPO / "out" / "sweep_passive_exo5.csv"),
                    help="the sweep table (cargo run --release -p exo-examples --example sweep)")
    ap.add_argument("--out", default=str(REPO / "docs" / "img" / "sweep_landscape.png"), help="the PNG")
    args = ap.parse_args(argv)
    if not Path(args.csv).is_file():
        ap.error(f"no sweep table at {args.csv}: run `cargo run --release -p exo-examples --example sweep` "
                 "first, or give --csv")
    x, j = load(args.csv)
    with open(args.csv, newline="") as f:
        first = next(csv.DictReader(f))
    default = np.array([float(first[p]) for p in PARAMS]) if first["set"] == "0" else None
    default_j = float(first["J_tau2"]) if default is not None and first["status"] == "ok" else None
    s1 = first_order(x, j)
    r2, total = quadratic_total(x, j)
    order = np.argsort(-s1)
    print(f"{len(j)} sets, J_tau2 from {j.min():.1f} to {j.max():.1f} N²·m²·s, mean {j.mean():.1f}")
    print("parameter      S_j (first order)  total (quadratic surface)")
    for k in order:
        print(f"{PARAMS[k]:<14} {s1[k]:>8.3f}           {total[k]:>8.3f}")
    print(f"sum of S_j {s1.sum():.3f}; full quadratic R² {r2:.3f}")
    print(f"two most influential (largest S_j): {PARAMS[order[0]]}, {PARAMS[order[1]]}")
    out = plot(x, j, s1, total, r2, args.out, default, default_j)
    print(f"wrote {out}")
    return 0 if all(math.isfinite(v) for v in s1) else 1


if __name__ == "__main__":
    sys.exit(main())
