"""The human torque per hinge along the reference motion for three spring designs (docs/ASSIST.md §1):
no springs, the old placeholder defaults and the FMU's defaults (the optimized design, rounded).

Reads the torque series that the spring design example writes and draws docs/img/passive_exo5_assist_torques.png:

    cargo run --release -p exo-examples --example spring_design -- \
        --out examples/data/passive_exo5_springs.csv --torques out/passive_exo5_assist_torques.csv
    .venv/bin/python examples/python/plot_assist.py [out/passive_exo5_assist_torques.csv] [docs/img/passive_exo5_assist_torques.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
HINGES = ["1 stance ankle", "2 stance knee", "3 hip, between the thighs", "4 swing knee", "5 hip, torso"]
DESIGNS = [("none", "no springs", "0.5"), ("old", "old defaults (50/60/30/60/30, relaxed upright)", "tab:red"),
           ("defaults", "new defaults (optimized, rounded)", "tab:blue")]


def main(src: Path, dst: Path) -> None:
    data = np.genfromtxt(src, delimiter=",", names=True, deletechars="")
    fig, axes = plt.subplots(5, 1, figsize=(7.5, 10), sharex=True)
    for i, ax in enumerate(axes):
        for key, label, color in DESIGNS:
            ax.plot(data["time"], data[f"{key}_tau[{i + 1}]"], color=color, label=label)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel("τ (N·m)")
        ax.set_title(f"hinge {HINGES[i]}", fontsize=10, loc="left")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("PassiveExo5: human torque along the reference single-support motion (inverse dynamics)", fontsize=10)
    fig.tight_layout()
    dst.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(dst, dpi=110)
    print(f"wrote {dst}")


if __name__ == "__main__":
    args = sys.argv[1:]
    main(Path(args[0]) if args else REPO / "out" / "passive_exo5_assist_torques.csv",
         Path(args[1]) if len(args) > 1 else REPO / "docs" / "img" / "passive_exo5_assist_torques.png")
