#!/usr/bin/env python3
"""Work–precision of KneeExo4Bar under seed 001's PI loops, through the Rust master (bench_master knee).

    .venv/bin/python bench/knee_work_precision.py [--fmu dist/KneeExo4Bar.fmu] [--master PATH] [--reps 5]
                                                  [--out results.json]

For each solver (0 auto, 1 DOPRI5, 2 BS32, 4 RKN32, 5 KN32) and rtol = atol in 1e-3 … 1e-9, and for RK4 (3) at
several max_step, runs `bench_master knee --traj --stats` and compares knee_angle at the 1501 communication
points with a reference run (DOPRI5, rtol = atol = 1e-12): error = max |knee_angle − ref|. Prints one JSON
line per setting (solver, rtol, max_step, error_rad, loop and run times, accepted, rejected, rhs_evals) and
writes them all to --out if given.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def run(master, fmu, args, traj):
    cmd = [master, "knee", "--fmu", fmu, "--traj", traj, "--stats"] + args
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return None, p.stderr.strip()
    return json.loads(p.stdout), None


def knee(traj):
    return np.loadtxt(traj, delimiter=",", skiprows=1)[:, 1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fmu", default=str(ROOT / "dist" / "KneeExo4Bar.fmu"))
    tgt = os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))
    ap.add_argument("--master", default=str(Path(tgt) / "release" / "examples" / "bench_master"))
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--solvers", default="0,1,2,4,5")
    ap.add_argument("--tols", default="1e-3,1e-4,1e-5,1e-6,1e-7,1e-8,1e-9")
    ap.add_argument("--rk4-steps", default="2e-4,1e-4,5e-5,2e-5,1e-5")
    ap.add_argument("--out")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp()
    ref_path = os.path.join(tmp, "ref.csv")
    ref, e = run(a.master, a.fmu, ["--solver", "1", "--rtol", "1e-12", "--atol", "1e-12", "--reps", "1"], ref_path)
    if ref is None:
        print(f"reference failed: {e}", file=sys.stderr)
        return 1
    k_ref = knee(ref_path)
    settings = [(["--solver", s, "--rtol", t, "--atol", t]) for s in a.solvers.split(",") for t in a.tols.split(",")]
    settings += [["--solver", "3", "--max-step", h] for h in a.rk4_steps.split(",") if h]
    rows = []
    for args in settings:
        path = os.path.join(tmp, "run.csv")
        out, e = run(a.master, a.fmu, args + ["--reps", str(a.reps)], path)
        d = dict(zip(args[::2], args[1::2]))
        row = {"solver": int(d["--solver"]), "rtol": float(d.get("--rtol", "nan")),
               "max_step": float(d["--max-step"]) if "--max-step" in d else None}
        if out is None:
            row["failed"] = e
        else:
            row["error_rad"] = float(np.max(np.abs(knee(path) - k_ref)))
            row.update({k: out[k] for k in ("loop_s_median", "loop_s_min", "run_s_median", "run_s_min")})
            row.update(out["stats"] or {})
        rows.append(row)
        print(json.dumps(row), flush=True)
    if a.out:
        Path(a.out).write_text(json.dumps({"reference": ref["stats"], "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
