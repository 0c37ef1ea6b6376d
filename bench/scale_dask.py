#!/usr/bin/env python3
"""Throughput of many independent PassiveExo5 (or KneeExo4Bar) runs on a dask.distributed cluster with fmpy workers.

    .venv/bin/python bench/scale_dask.py                      # a LocalCluster: 2 worker processes on 127.0.0.1
    .venv/bin/python bench/scale_dask.py --scheduler tcp://host:8786 --fmu bench/build/dist/PassiveExo5.fmu

Each run is the 0.36 s phase (or its first --t-end seconds) under the reference PI + feed-forward controller
at 1 ms steps, with one parameter set of the sweep: k_link and c_hinge scaled by factors in [0.5, 2] (the
golden-ratio sequence of bench_master.rs's `sweep`). The FMU travels to the workers as bytes (so a remote
cluster needs no shared file system) together with the two helper modules; each worker process extracts it
once and reuses it for every run it gets. `--model knee` runs KneeExo4Bar's 1.5 s seed loops instead
(bench/peers/knee_fmpy.py), with spring_fraction in [0, 1] and contra_extension in [0.025, 0.045] m. Tasks are
batches of runs, so that dask's per-task overhead (about a millisecond) does not swamp a 10 ms run. Prints one
JSON line per (runs, t_end).

LocalCluster binds the scheduler and the workers to 127.0.0.1 and has no dashboard: nothing listens beyond
the loopback interface.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PEERS = HERE / "peers"


def measure(client, fmu_bytes_future, runs: int, t_end: float, batch: int, solver: int, rtol: float,
            atol: float | None, model: str = "passive") -> dict:
    n_workers = max(1, len(client.scheduler_info()["workers"]))
    # At least two batches per worker, so that a few runs still use every worker.
    batch = max(1, min(batch, -(-runs // (2 * n_workers))))
    batches = [list(range(s, min(s + batch, runs))) for s in range(0, runs, batch)]
    t0 = time.perf_counter()
    import dask_tasks

    task = dask_tasks.run_knee_batch if model == "knee" else dask_tasks.run_batch
    futures = [client.submit(task, fmu_bytes_future, b, t_end, solver, rtol, atol, pure=False)
               for b in batches]
    results = client.gather(futures)
    wall = time.perf_counter() - t0
    failures = sum(1 for r, _ in results for _, v in r if v is None)
    busy = sum(t for _, t in results)
    return {"peer": "dask_fmpy", "model": model, "runs": runs, "t_end": t_end, "batch": batch, "wall_s": wall,
            "runs_per_s": runs / wall, "busy_s": busy, "failures": failures}


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scheduler", help="address of a running dask scheduler (default: start a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the LocalCluster")
    ap.add_argument("--model", choices=("passive", "knee"), default="passive",
                    help="passive: PassiveExo5's 0.36 s phase; knee: KneeExo4Bar's 1.5 s seed loops")
    ap.add_argument("--fmu", help="the FMU (default: bench/build/dist/PassiveExo5.fmu or KneeExo4Bar.fmu)")
    ap.add_argument("--runs", default="10,100,1000", help="comma-separated numbers of runs of the whole scenario")
    ap.add_argument("--t-ends", default="0.09,0.18,0.36", help="simulated times for the --time-runs runs")
    ap.add_argument("--time-runs", type=int, default=100)
    ap.add_argument("--batch", type=int, default=25)
    ap.add_argument("--solver", type=int, default=0)
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=None)
    args = ap.parse_args(argv)
    knee = args.model == "knee"
    if args.fmu is None:
        args.fmu = str(HERE / "build" / "dist" / ("KneeExo4Bar.fmu" if knee else "PassiveExo5.fmu"))
    t_full = 1.5 if knee else 0.36

    sys.path.insert(0, str(PEERS))
    import common
    from dask.distributed import Client, LocalCluster

    cluster = None
    if args.scheduler:
        client = Client(args.scheduler)
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    out = []
    try:
        # Read the table first: upload_file also re-imports the modules here (the scheduler of a
        # LocalCluster runs in this process), from a scratch folder outside the repository.
        # By path: after a first call in this process `common` may be the scratch-folder copy.
        table = common.load_feedforward(HERE.parent / "examples" / "data" / "passive_exo5_feedforward.csv")
        client.upload_file(str(HERE.parent / "examples" / "python" / "knee_pi_control.py"))
        for mod in ("common.py", "fmpy_master.py", "knee_fmpy.py", "dask_tasks.py"):
            client.upload_file(str(PEERS / mod))
        import dask_tasks

        client.run(dask_tasks.set_feedforward, table)
        fmu_bytes = client.scatter(Path(args.fmu).read_bytes(), broadcast=True)
        n_workers = len(client.scheduler_info()["workers"])
        # Warm-up: every worker extracts the FMU once.
        measure(client, fmu_bytes, 2 * n_workers, 0.01, 1, args.solver, args.rtol, args.atol, args.model)
        for runs in [int(x) for x in args.runs.split(",")]:
            r = measure(client, fmu_bytes, runs, t_full, args.batch, args.solver, args.rtol, args.atol,
                        args.model)
            r["workers"] = n_workers
            print(json.dumps(r), flush=True)
            out.append(r)
        for t_end in [float(x) for x in args.t_ends.split(",")]:
            r = measure(client, fmu_bytes, args.time_runs, t_end, args.batch, args.solver, args.rtol,
                        args.atol, args.model)
            r["workers"] = n_workers
            print(json.dumps(r), flush=True)
            out.append(r)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return out


if __name__ == "__main__":
    main()
