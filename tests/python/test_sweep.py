"""The hinge-spring sweep on dask through fmpy (examples/python/sweep_dask.py) against the Rust sweep
(cargo example ``sweep``): the same 16 parameter sets, run on a LocalCluster of 2 worker processes bound to
127.0.0.1, give the same J_tau2 to 1e-9 relative (the two masters compute the same torques), and the default
row is the J_tau2 of a plain fmpy demo run (pi_control.run without springs)."""

from __future__ import annotations

import importlib
import math
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "examples" / "python"))

import pi_control as pc  # noqa: E402
import sweep_dask as sd  # noqa: E402

SETS = 16
REL_TOL = 1e-9


@pytest.fixture(scope="module")
def rust_rows(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep_rust") / "sweep.csv"
    cmd = ["cargo", "run", "--release", "-q", "-p", "exo-examples", "--example", "sweep", "--",
           "--runs", str(SETS), "--threads", "2", "--fmu", str(fmu_path), "--out", str(out), "--quiet"]
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr}"
    return sd.read_csv(out)


@pytest.fixture(scope="module")
def dask_rows(fmu_path, tmp_path_factory):
    try:
        importlib.import_module("dask.distributed")
    except ImportError:
        pytest.fail("dask.distributed is missing: install tests/python/requirements.txt (scripts/setup.sh)")
    from fmpy import read_model_description

    table = pc.load_feedforward()
    sets = sd.design(SETS, sd.DEFAULT_SEED, pc.default_springs(read_model_description(str(fmu_path))),
                     sd.bounds())
    client, cluster = sd.start_client(None, 2)
    try:
        assert len(client.scheduler_info()["workers"]) == 2
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:"), cluster.scheduler_address
        for addr in client.scheduler_info()["workers"]:
            assert addr.startswith("tcp://127.0.0.1:"), addr
        rows = sd.sweep(client, fmu_path, sets, table, batch=3)
    finally:
        client.close()
        cluster.close()
    assert cluster.status.name == "closed"
    out = sd.write_csv(rows, tmp_path_factory.mktemp("sweep_dask") / "sweep_dask.csv")
    back = sd.read_csv(out)
    assert [r["set"] for r in back] == list(range(SETS))
    for r, b in zip(rows, back):  # the CSV reads back exactly
        for n in sd.PARAMS + sd.FIGURES:
            assert b[n] == r[n], (r["set"], n)
    return back


def test_same_parameter_sets(rust_rows, dask_rows):
    """The design is implemented in both languages: the same doubles."""
    assert len(rust_rows) == len(dask_rows) == SETS
    for r, d in zip(rust_rows, dask_rows):
        assert r["set"] == d["set"]
        for n in sd.PARAMS:
            assert r[n] == d[n], (r["set"], n, r[n], d[n])


def test_j_tau2_agrees_with_the_rust_sweep(rust_rows, dask_rows):
    for r, d in zip(rust_rows, dask_rows):
        assert r["status"] == d["status"] == "ok", (r["set"], r["status"], d["status"])
        assert r["J_tau2"] > 0.0
        rel = abs(d["J_tau2"] - r["J_tau2"]) / r["J_tau2"]
        assert rel <= REL_TOL, f"set {r['set']}: J_tau2 Rust {r['J_tau2']!r}, dask {d['J_tau2']!r} ({rel:.2e})"
        for n in ("W_human_pos", "W_human_neg", "metabolic_proxy"):
            assert math.isclose(d[n], r[n], rel_tol=REL_TOL), (r["set"], n, r[n], d[n])
        assert math.isclose(d["max_track_err_deg"], r["max_track_err_deg"], rel_tol=REL_TOL)
    spread = max(r["J_tau2"] for r in rust_rows) / min(r["J_tau2"] for r in rust_rows)
    assert spread > 1.05, "the springs do not change J_tau2: the sets are not applied"


def test_default_row_is_the_plain_demo_run(fmu_path, dask_rows):
    plain = pc.run(fmu_path)
    assert dask_rows[0]["J_tau2"] == float(plain["J_tau2"][-1])
    assert dask_rows[0]["max_track_err_deg"] < pc.MAX_LIMIT_DEG


def test_feedforward_for_the_defaults_is_the_table(fmu_path):
    """At the default springs the per-set feed-forward is the table itself, bit for bit."""
    from fmpy import read_model_description

    table = pc.load_feedforward()
    d = pc.default_springs(read_model_description(str(fmu_path)))
    same = pc.feedforward_for(table, d["c_hinge"], d["phi_rest"], d)
    for i in range(1, 6):
        assert list(same[f"tau_ff[{i}]"]) == list(table[f"tau_ff[{i}]"])
    # and for other springs it adds exactly the spring torque difference
    c, pr = [10.0, 20.0, 30.0, 40.0, 50.0], [1.5, 0.1, 0.2, -0.3, 0.0]
    other = pc.feedforward_for(table, c, pr, d)
    for i in range(5):
        k = 200
        phi = table[f"phi_ref[{i + 1}]"][k]
        want = c[i] * (phi - pr[i]) - d["c_hinge"][i] * (phi - d["phi_rest"][i])
        got = other[f"tau_ff[{i + 1}]"][k] - table[f"tau_ff[{i + 1}]"][k]
        assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9), (i + 1, got, want)
