#!/usr/bin/env python3
"""PassiveExo5's hinge-spring sweep on a dask.distributed cluster through fmpy: the Python twin of the Rust
example ``sweep`` (examples/examples/sweep.rs, logic in examples/src/sweep.rs).

    .venv/bin/python examples/python/sweep_dask.py [--runs 10000] [--seed 2026] [--workers 2]
        [--scheduler tcp://HOST:8786] [--fmu dist/PassiveExo5.fmu] [--out out/sweep_passive_exo5_dask.csv]

Without ``--scheduler`` it starts a LocalCluster of ``--workers`` single-threaded worker processes bound to
127.0.0.1 (no dashboard) and shuts it down at the end; with ``--scheduler ADDRESS`` the same code runs on that
cluster. The FMU travels to the workers as bytes and the feed-forward table as data (a remote worker needs no
copy of the repository), together with this module and pi_control.py (client.upload_file); each worker
process extracts the FMU once and reuses it.

Each parameter set runs the Python PI + feed-forward master ``pi_control.run`` with ``springs=`` (that set's
c_hinge and phi_rest, set before initialization, and its exact feed-forward ``pi_control.feedforward_for``).

Parameter sets: generated here by the same design as the Rust sweep, implemented in both languages (row 0 the
FMU's default springs, read from its model description; rows 1..N-1 a Latin hypercube from SplitMix64(seed);
c_hinge[i] in [0, 100] N.m/rad, phi_rest[i] within each joint's range of motion; see ``design``).
For the same --runs and --seed the two sweeps run the same doubles (tests/python/test_sweep.py checks it).

Output: one CSV with the columns of the Rust table (``COLUMNS``): set, c_hinge[1..5], phi_rest[1..5], J_tau2,
W_human_pos, W_human_neg (the FMU's states at the end of the phase), metabolic_proxy = W_human_pos/0.25 +
W_human_neg/1.2, max_track_err_deg (the largest |phi_i - phi_ref_i| over the 361 communication points and the
5 hinges) and status (ok; fmu_error: an FMI call failed; nonfinite: a non-finite torque). A failed set is
recorded with NaN figures, the sweep goes on.
"""

from __future__ import annotations

import argparse
import atexit
import csv
import hashlib
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import pi_control  # noqa: E402

C_MAX = 100.0  # N.m/rad, upper bound of every c_hinge[i] (lower bound 0)
# phi_rest[i] within each joint's range of motion, deg: the spring design's bounds
# (exo_examples::spring_design::REST_MIN_DEG, REST_MAX_DEG)
REST_MIN_DEG = [60.0, 0.0, -150.0, -140.0, -120.0]
REST_MAX_DEG = [140.0, 140.0, 150.0, 0.0, 30.0]
DEFAULT_SEED = 2026
EFF_POS = 0.25  # metabolic proxy W_pos / 0.25 + W_neg / 1.2
EFF_NEG = 1.2
PARAMS = pi_control._names("c_hinge") + pi_control._names("phi_rest")
FIGURES = ["J_tau2", "W_human_pos", "W_human_neg", "metabolic_proxy", "max_track_err_deg"]
COLUMNS = ["set"] + PARAMS + FIGURES + ["status"]
MASK = (1 << 64) - 1


class SplitMix64:
    """SplitMix64, bit for bit the generator of exo_examples::sweep::SplitMix64."""

    def __init__(self, seed: int):
        self.state = seed & MASK

    def next_u64(self) -> int:
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def next_f64(self) -> float:
        """A double in [0, 1): the top 53 bits times 2**-53."""
        return (self.next_u64() >> 11) * (1.0 / (1 << 53))


def bounds() -> tuple[list[float], list[float]]:
    """(lower, upper) bounds in the order c_hinge[1..5], phi_rest[1..5]: c in [0, C_MAX], phi_rest within each
    joint's range of motion (REST_MIN_DEG, REST_MAX_DEG)."""
    lo = [0.0] * 5 + [math.radians(x) for x in REST_MIN_DEG]
    hi = [C_MAX] * 5 + [math.radians(x) for x in REST_MAX_DEG]
    return lo, hi


def design(n: int, seed: int, defaults: dict, bnds) -> list[dict]:
    """The n parameter sets as {"c_hinge": [5], "phi_rest": [5]}: row 0 ``defaults``; rows 1..n-1 a Latin
    hypercube of m = n - 1 points: per parameter j (c_hinge[1..5], then phi_rest[1..5]) a permutation p of
    0..m-1 by Fisher-Yates (i from m-1 down to 1, k = next_u64 mod (i + 1), swap p[i], p[k]), then for each
    point the unit value (p[point] + next_f64) / m, mapped to lo + (hi - lo) * u."""
    if n <= 0:
        return []
    sets = [{"c_hinge": list(defaults["c_hinge"]), "phi_rest": list(defaults["phi_rest"])}]
    m = n - 1
    if m == 0:
        return sets
    rng = SplitMix64(seed)
    u = [[0.0] * 10 for _ in range(m)]
    for j in range(10):
        perm = list(range(m))
        for i in range(m - 1, 0, -1):
            k = rng.next_u64() % (i + 1)
            perm[i], perm[k] = perm[k], perm[i]
        for row, p in zip(u, perm):
            row[j] = (float(p) + rng.next_f64()) / float(m)
    lo, hi = bnds
    for row in u:
        x = [lo[j] + (hi[j] - lo[j]) * row[j] for j in range(10)]
        sets.append({"c_hinge": x[:5], "phi_rest": x[5:]})
    return sets


def figures(result) -> dict:
    """The effort figures of one pi_control.run record (its last row: the end of the phase)."""
    last = result[-1]
    w_pos, w_neg = float(last["W_human_pos"]), float(last["W_human_neg"])
    worst = 0.0
    for i in range(1, 6):
        for e in result[f"phi[{i}]"] - result[f"phi_ref[{i}]"]:
            worst = max(worst, abs(float(e)))
    return {"J_tau2": float(last["J_tau2"]), "W_human_pos": w_pos, "W_human_neg": w_neg,
            "metabolic_proxy": w_pos / EFF_POS + w_neg / EFF_NEG, "max_track_err_deg": math.degrees(worst)}


def run_set(fmu_path, unzipdir, table, springs) -> dict:
    """One set through pi_control.run; the row of the table (without "set")."""
    row = {n: v for n, v in zip(PARAMS, list(springs["c_hinge"]) + list(springs["phi_rest"]))}
    try:
        row.update(figures(pi_control.run(fmu_path, springs=springs, table=table, unzipdir=unzipdir)))
        row["status"] = "ok"
    except Exception as e:  # a set the FMU refuses is recorded, not fatal
        row.update({n: math.nan for n in FIGURES})
        row["status"] = "nonfinite" if "non-finite" in str(e) else "fmu_error"
        row["message"] = str(e)
    return row


_CACHE: dict = {}


def _extracted(fmu_bytes: bytes) -> tuple[str, str]:
    """(path of the .fmu, folder it is extracted into) on this worker process, made once per FMU."""
    key = hashlib.sha1(fmu_bytes).hexdigest()
    if key not in _CACHE:
        from fmpy import extract

        folder = tempfile.mkdtemp(prefix=f"sweep-{key[:12]}-")
        atexit.register(shutil.rmtree, folder, True)
        path = os.path.join(folder, "PassiveExo5.fmu")
        with open(path, "wb") as f:
            f.write(fmu_bytes)
        _CACHE[key] = (path, extract(path, unzipdir=os.path.join(folder, "unzipped")))
    return _CACHE[key]


def run_batch(fmu_bytes: bytes, table, batch: list) -> list[dict]:
    """The task: the sets ``batch`` = [(index, springs)] on this worker; their rows with "set" = index."""
    path, unzipdir = _extracted(fmu_bytes)
    out = []
    for index, springs in batch:
        row = run_set(path, unzipdir, table, springs)
        row["set"] = index
        out.append(row)
    return out


def sweep(client, fmu_path, sets: list[dict], table, batch: int = 20, progress=None) -> list[dict]:
    """Every set on the cluster of ``client``, in batches of ``batch`` sets per task; the rows in set order.
    ``progress(done, total)`` is called as batches finish."""
    from dask.distributed import as_completed

    # The workers of a remote cluster import these two modules from the uploaded copies. load=False: the
    # scheduler of a LocalCluster runs in this process, and loading would re-execute the modules here from
    # the scratch copies (their paths to the repository then point into the scratch folder).
    for p in (HERE / "pi_control.py", HERE / "sweep_dask.py"):
        client.upload_file(str(p), load=False)
    fmu_f = client.scatter(Path(fmu_path).read_bytes(), broadcast=True)
    table_f = client.scatter(table, broadcast=True)
    indexed = list(enumerate(sets))
    batches = [indexed[s:s + batch] for s in range(0, len(indexed), batch)]
    futures = [client.submit(run_batch, fmu_f, table_f, b, pure=False) for b in batches]
    rows: list[dict] = []
    for fut in as_completed(futures):
        rows.extend(fut.result())
        if progress is not None:
            progress(len(rows), len(sets))
    rows.sort(key=lambda r: r["set"])
    return rows


def write_csv(rows: list[dict], path) -> Path:
    """The table: the header COLUMNS, numbers as Python's shortest round-trip repr (read back exactly)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        for r in rows:
            w.writerow([r["set"]] + [repr(float(r[n])) for n in PARAMS + FIGURES] + [r["status"]])
    return path


def read_csv(path) -> list[dict]:
    """A sweep table (this script's or the Rust example's) as rows of {column: float, "status": str}."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames != COLUMNS:
            raise ValueError(f"{path}: columns {reader.fieldnames}, expected {COLUMNS}")
        return [{k: (v if k == "status" else int(v) if k == "set" else float(v)) for k, v in r.items()}
                for r in reader]


def start_client(scheduler: str | None, workers: int):
    """(client, cluster or None): a client of ``scheduler``, or of a new LocalCluster on 127.0.0.1."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=10_000, help="number of parameter sets (row 0: the defaults)")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED, help="seed of the Latin hypercube")
    ap.add_argument("--scheduler", help="address of a running dask scheduler (default: start a LocalCluster)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the LocalCluster")
    ap.add_argument("--batch", type=int, default=20, help="parameter sets per dask task")
    ap.add_argument("--fmu", default=str(REPO / "dist" / "PassiveExo5.fmu"), help="path of PassiveExo5.fmu")
    ap.add_argument("--feedforward", default=str(pi_control.DEFAULT_FEEDFORWARD), help="feed-forward table")
    ap.add_argument("--out", default=str(REPO / "out" / "sweep_passive_exo5_dask.csv"), help="the CSV to write")
    ap.add_argument("--quiet", action="store_true", help="no progress line")
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error("--runs must be at least 1")
    if args.workers < 1 or args.batch < 1:
        ap.error("--workers and --batch must be at least 1")
    if not Path(args.fmu).is_file():
        ap.error(f"no FMU at {args.fmu}: build it with `cargo run --release -p fmu-export -- build --out dist`, "
                 "or give --fmu")
    from fmpy import read_model_description

    table = pi_control.load_feedforward(args.feedforward)
    defaults = pi_control.default_springs(read_model_description(args.fmu))
    sets = design(args.runs, args.seed, defaults, bounds())

    def progress(done, total):
        if not args.quiet:
            dt = time.perf_counter() - t0
            print(f"\r{done}/{total} sets, {done / dt:.1f} runs/s", end="", file=sys.stderr, flush=True)

    client, cluster = start_client(args.scheduler, args.workers)
    try:
        n_workers = len(client.scheduler_info()["workers"])
        t0 = time.perf_counter()
        rows = sweep(client, args.fmu, sets, table, args.batch, progress)
        wall = time.perf_counter() - t0
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    if not args.quiet:
        print(file=sys.stderr)
    out = write_csv(rows, args.out)
    failed = [r for r in rows if r["status"] != "ok"]
    for r in failed[:5]:
        print(f"set {r['set']}: {r['status']}: {r.get('message', '')}", file=sys.stderr)
    print(f"wrote {out}")
    print(f"{len(rows)} sets on {n_workers} dask workers in {wall:.2f} s ({len(rows) / wall:.1f} runs/s), "
          f"{len(failed)} failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
