#!/usr/bin/env python3
"""The performance benchmark, in one invocation, side by side on this machine:

    .venv/bin/python bench/run_bench.py            # about 10 minutes; writes bench/results/
    .venv/bin/python bench/run_bench.py --quick    # fewer repetitions and no scaling runs (a smoke test)

The same work for every peer: the 0.36 s single-support phase of PassiveExo5 under the reference PI +
feed-forward controller (examples/src/passive_pi.rs) at 1 ms communication steps, from the first reference posture
with the link springs in static equilibrium. The peers:

1. our FMU (dist/PassiveExo5.fmu, built here) stepped by the Rust master (examples/examples/bench_master.rs,
   libloading);
2. our FMU stepped by fmpy (bench/peers/fmpy_master.py);
3. a does-nothing FMU stepped by fmpy (bench/nullfmu/NullFmu.c, compiled here with gcc): fmpy's own cost;
4. the same model written in Python as a PythonFMU FMU (bench/peers/pythonfmu/PassiveExo5Py.py, built here
   with `pythonfmu build`, not shipped), stepped by fmpy;
5. the same chain in MuJoCo (bench/peers/mujoco_exo5.py): hinge and slide joints with springs, stepped from
   the same Python loop through MuJoCo's Python bindings;
6. the same MuJoCo model stepped from a compiled loop through MuJoCo's C API (bench/peers/mujoco_exo5.c,
   compiled here with gcc against the headers and libmujoco.so of the `mujoco` wheel): the counterpart of 1.

Two harnesses, and each ratio is taken on one of them: compiled loops (1 against 6) and Python loops (2
against 5, and 2 against 4, both through fmpy). The controller, its gains, the feed-forward table and the
start state are the same numbers everywhere (bench/peers/common.py; the C loop reads them from a file written
here), and the C loop's trajectories are checked against the Python loop's, setting by setting.

Accuracy first: a tight-tolerance reference (our FMU, Dormand-Prince 5(4) at rtol = atol = 1e-13), against
which MuJoCo's and PythonFMU's trajectories are checked at fine steps before anything is timed. Then every
peer runs a ladder of solver settings (work-precision), and each is reported at the cheapest setting whose
maximum angle error over the 361 communication points is at most 1e-6 rad. Cost is the median wall time of
the stepping loop of one phase (first fmi2DoStep to last; instantiation and initialization reported apart).

The ratios of each equal-harness pair are then measured again in interleaved rounds (A, B, A, B, ...),
one ratio per round, so that both sides of a ratio see the same load of a shared machine; the median of the
rounds and their spread are reported.

Then KneeExo4Bar: seed 001's two PI loops over 1.5 s at 1 ms steps through the Rust master
(`bench_master knee`), a work-precision ladder per solver against Dormand-Prince 5(4) at 1e-12 (the error is
the largest |knee_angle| difference over the 1501 communication points), the same loop through fmpy
(bench/peers/knee_fmpy.py), and the eigenvalues of its Jacobian along the run (bench/knee_stiffness.py).

Then both models' right-hand sides on diffsol's explicit, SDIRK and BDF methods and on fmu-core's own driver,
in one in-process harness (bench/peers/diffsol, a crate outside the workspace, built here).

Then the scaling runs: 1,000 parameter sets (k_link and c_hinge scaled in [0.5, 2]) in one process on
1 and 2 threads (Rust master), and on a dask.distributed LocalCluster of 2 fmpy worker processes
(bench/scale_dask.py; it also takes --scheduler ADDRESS); and 300 KneeExo4Bar runs (spring_fraction and
contra_extension varied) on the same backends. Loopback only.

Outputs in bench/results/: RESULTS.md (the tables), results.json (every number), work_precision.png,
scaling.png. No test asserts on any of these times.

Peers it installs when missing (into the interpreter that runs it): bench/requirements.txt, i.e.
`python -m pip install -r bench/requirements.txt` (pythonfmu, mujoco, dask[distributed], on top of the test
requirements fmpy, numpy, matplotlib). It needs cargo, gcc and network access to PyPI on first use.
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
PEERS = HERE / "peers"
BUILD = HERE / "build"
RESULTS = HERE / "results"
TARGET_ERR = 1e-6  # rad
T_PHASE = 0.36  # s


def log(msg: str) -> None:
    print(f"[bench] {msg}", flush=True)


# ----------------------------------------------------------------------------------------------------------
# setup and builds


def ensure_peers() -> None:
    missing = []
    for mod in ("fmpy", "numpy", "matplotlib", "pythonfmu", "mujoco", "dask", "distributed"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        log(f"installing the benchmark's peers ({', '.join(missing)} missing): "
            f"{sys.executable} -m pip install -r bench/requirements.txt")
        subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
                        "-r", str(HERE / "requirements.txt")], check=True)


def run(cmd: list[str], **kw) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, check=True, text=True, **kw)


def build_all() -> dict[str, Path]:
    BUILD.mkdir(exist_ok=True)
    log("building the FMU and the Rust master (cargo, release)")
    run(["cargo", "build", "--release", "-q", "-p", "fmu-export", "-p", "exo-examples", "--example",
         "bench_master"], cwd=REPO)
    run(["cargo", "run", "--release", "-q", "-p", "fmu-export", "--", "build", "--out", str(BUILD / "dist")],
        cwd=REPO, stdout=subprocess.DEVNULL)
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    master = target / "release" / "examples" / "bench_master"

    log("building the does-nothing FMU (gcc)")
    nd = BUILD / "nullfmu"
    shutil.rmtree(nd, ignore_errors=True)
    (nd / "binaries" / "linux64").mkdir(parents=True)
    run(["gcc", "-O2", "-shared", "-fPIC", "-fvisibility=hidden", "-o",
         str(nd / "binaries" / "linux64" / "NullFmu.so"), str(HERE / "nullfmu" / "NullFmu.c")])
    shutil.copy(HERE / "nullfmu" / "modelDescription.xml", nd / "modelDescription.xml")
    null_fmu = BUILD / "NullFmu.fmu"
    null_fmu.unlink(missing_ok=True)
    shutil.make_archive(str(BUILD / "NullFmu"), "zip", nd)
    (BUILD / "NullFmu.zip").rename(null_fmu)

    log("building the MuJoCo C-API peer (gcc, against the mujoco wheel's headers and libmujoco)")
    inc, lib = mujoco_c_paths()
    mj_c = BUILD / "mujoco_exo5"
    run(["gcc", "-O2", "-Wall", "-Wextra", "-ffp-contract=off", "-I", str(inc), "-o", str(mj_c),
         str(PEERS / "mujoco_exo5.c"), str(lib), f"-Wl,-rpath,{lib.parent}"])

    log("building the PythonFMU peer (pythonfmu build)")
    pd = BUILD / "pythonfmu"
    shutil.rmtree(pd, ignore_errors=True)
    pd.mkdir()
    run([sys.executable, "-m", "pythonfmu", "build", "-f", str(PEERS / "pythonfmu" / "PassiveExo5Py.py"),
         "-d", str(pd), "--no-external-tool"], stdout=subprocess.DEVNULL)
    return {"master": master, "fmu": BUILD / "dist" / "PassiveExo5.fmu", "null": null_fmu,
            "knee_fmu": BUILD / "dist" / "KneeExo4Bar.fmu",
            "pyfmu": pd / "PassiveExo5Py.fmu", "mujoco_c": mj_c}


def mujoco_c_paths() -> tuple[Path, Path]:
    """(include directory, libmujoco.so) of the installed `mujoco` wheel: the library its Python bindings
    load, so that both MuJoCo peers run the same build of MuJoCo."""
    import mujoco

    base = Path(mujoco.__file__).resolve().parent
    inc = base / "include"
    libs = sorted(base.glob("libmujoco.so*"), key=lambda p: len(p.name))
    if not (inc / "mujoco" / "mujoco.h").is_file() or not libs:
        raise SystemExit(f"run_bench: no include/mujoco/mujoco.h or libmujoco.so* in {base}")
    return inc, libs[-1]


# ----------------------------------------------------------------------------------------------------------
# peers


def read_traj(path: Path) -> list[list[float]]:
    lines = path.read_text().splitlines()[1:]
    return [[float(x) for x in line.split(",")[1:]] for line in lines]


def rust_phase(paths, solver: int, rtol: float, atol: float | None = None, max_step: float | None = None,
               reps: int = 20, stats: bool = True, t_end: float = T_PHASE):
    traj_path = BUILD / "traj_rust.csv"
    cmd = [str(paths["master"]), "phase", "--fmu", str(paths["fmu"]), "--solver", str(solver), "--rtol",
           repr(rtol), "--reps", str(reps), "--traj", str(traj_path), "--t-end", repr(t_end)]
    if atol is not None:
        cmd += ["--atol", repr(atol)]
    if max_step is not None:
        cmd += ["--max-step", repr(max_step)]
    if stats:
        cmd.append("--stats")
    out = run(cmd, capture_output=True).stdout.strip().splitlines()[-1]
    return json.loads(out), read_traj(traj_path)


def write_mujoco_c_input(common, ff, xi0) -> Path:
    """The numbers the C loop reads (see bench/peers/mujoco_exo5.c): the gains, the start state and the
    feed-forward rows of common.py, in repr so that they come back bit for bit."""
    path = BUILD / "mujoco_c_input.txt"
    rows = [f"{common.N_STEPS} {common.H!r}",
            " ".join(repr(float(x)) for x in list(common.KP) + list(common.KI)),
            " ".join(repr(float(x)) for x in list(ff["phi_ref"][0]) + list(ff["dphi_ref"][0]) + list(xi0))]
    for k in range(common.N_STEPS):
        rows.append(" ".join(repr(float(x)) for x in list(ff["dphi_ref"][k]) + list(ff["tau_ff"][k])))
    path.write_text("\n".join(rows) + "\n")
    return path


def mujoco_c_phase(paths, integrator: str, substeps: int, reps: int):
    """The C-API peer at one setting: (its JSON line, phi at every communication point of its last run).
    The model is mujoco_exo5.mjcf(), the string the Python peer compiles, written to a file."""
    from mujoco_exo5 import mjcf
    import common

    model = BUILD / f"mujoco_{integrator}_{substeps}.xml"
    model.write_text(mjcf(common.PARAMS, integrator, common.H / substeps))
    traj_path = BUILD / "traj_mujoco_c.csv"
    out = run([str(paths["mujoco_c"]), "--model", str(model), "--input", str(paths["mujoco_c_input"]),
               "--substeps", str(substeps), "--reps", str(reps), "--traj", str(traj_path)],
              capture_output=True).stdout.strip().splitlines()[-1]
    return json.loads(out), read_traj(traj_path)


def fmu_start(ff, extra: dict | None = None, with_xi: bool = True) -> dict:
    start = {}
    for i in range(5):
        start[f"phi[{i + 1}]"] = ff["phi_ref"][0][i]
        start[f"dphi[{i + 1}]"] = ff["dphi_ref"][0][i]
        if with_xi:
            start[f"xi[{i + 1}]"] = ff["xi_eq"][0][i]
    start.update(extra or {})
    return start


def fmpy_start_of(ff, row) -> dict:
    """The start values that give our FMU through fmpy the setting of a Rust-master row."""
    extra = {"init_equilibrium": True, "solver": row["solver"]}
    if row["atol"] is not None:
        extra["solver_atol"] = row["atol"]
    if row["max_step"] is not None:
        extra["solver_max_step"] = row["max_step"]
    return fmu_start(ff, extra)


def time_python(fn, reps: int):
    """(median, min) of the stepping time over `reps` calls of fn() -> (traj, stepping s, run s), and the
    last trajectory and run time."""
    fn()  # warm-up
    times, runs = [], []
    traj = None
    for _ in range(reps):
        traj, t, r = fn()
        times.append(t)
        runs.append(r)
    return statistics.median(times), min(times), statistics.median(runs), traj


# ----------------------------------------------------------------------------------------------------------
# the benchmark

OURS_RUST = "our FMU, Rust master"
OURS_FMPY = "our FMU, fmpy"
MJ_PY = "MuJoCo (Python bindings)"
MJ_C = "MuJoCo (C API, compiled loop)"
PYFMU = "PythonFMU (numpy), fmpy"


def ladder_ours():
    """(series, solver code, rtol, atol, max_step, label) of the work-precision ladder of our FMU."""
    out = []
    for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        out.append(("auto, defaults (atol = rtol × nominal)", 0, r, None, None, f"rtol {r:g}"))
    out.append(("auto, solver_atol 1e-5", 0, 1e-6, 1e-5, None, "rtol 1e-06"))
    for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        out.append(("Kutta-Nystrom 3(2), atol = rtol × nominal", 5, r, r, None, f"tol {r:g}"))
    for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        out.append(("Runge-Kutta-Nystrom 3(2), atol = rtol × nominal", 4, r, r, None, f"tol {r:g}"))
    for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        out.append(("Bogacki-Shampine 3(2), atol = rtol × nominal", 2, r, r, None, f"tol {r:g}"))
    for r in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10):
        out.append(("Dormand-Prince 5(4), atol = rtol × nominal", 1, r, r, None, f"tol {r:g}"))
    for h in (1e-3, 5e-4, 2.5e-4):
        out.append(("RK4, fixed step", 3, 1e-6, None, h, f"h {h * 1e3:g} ms"))
    for r in (1e-5, 1e-6, 1e-7, 1e-8):
        out.append(("TR-BDF2 (implicit), atol = rtol × nominal", 6, r, r, None, f"tol {r:g}"))
    return out


def cheapest(rows):
    """The setting of least cost among those within 1e-6 rad; cost ranked by the minimum over the
    repetitions (the least disturbed by the other processes of a shared machine)."""
    ok = [r for r in rows if r["err"] <= TARGET_ERR]
    return min(ok, key=lambda r: r["phase_s_min"]) if ok else None


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, no scaling runs")
    ap.add_argument("--skip-scale", action="store_true", help="no scaling runs")
    ap.add_argument("--scheduler", help="dask scheduler address for the scaling runs (default LocalCluster)")
    ap.add_argument("--report-only", action="store_true",
                    help="rewrite RESULTS.md and the figures from bench/results/results.json")
    args = ap.parse_args(argv)
    quick = args.quick
    if args.report_only:
        res = json.loads((RESULTS / "results.json").read_text())
        plot_work_precision(res)
        if "scale" in res:
            plot_scaling(res)
        write_markdown(res)
        log(f"rewrote {RESULTS / 'RESULTS.md'}")
        return

    ensure_peers()
    sys.path.insert(0, str(PEERS))
    import common
    from fmpy_master import FmpySlave
    from mujoco_exo5 import MujocoExo5

    started = datetime.datetime.now(datetime.timezone.utc)
    load_before = os.getloadavg()
    paths = build_all()
    ff = common.load_feedforward()
    res: dict = {"started": started.isoformat(timespec="seconds"), "quick": quick, "rows": [], "checks": {}}

    # --- reference and cross-checks -------------------------------------------------------------------
    log("reference: our FMU, Dormand-Prince 5(4), rtol = atol = 1e-13")
    ref_info, ref = rust_phase(paths, 1, 1e-13, 1e-13, 1e-3, reps=1, stats=True)
    _, rk4_fine = rust_phase(paths, 3, 1e-6, None, 1e-4, reps=1, stats=False)
    res["checks"]["reference_vs_rk4_0.1ms"] = common.max_angle_error(rk4_fine, ref)
    res["checks"]["reference_stats"] = ref_info["stats"]

    # The start state every peer uses: the one the FMU computes (springs in static equilibrium).
    probe = FmpySlave(paths["fmu"])
    xi0 = _initial_xi(probe, ff)
    res["checks"]["xi0"] = xi0

    log("MuJoCo: check that it integrates the same model (RK4, 10 us steps), from Python and from C")
    paths["mujoco_c_input"] = write_mujoco_c_input(common, ff, xi0)
    mj_fine, _ = MujocoExo5("RK4", 100).run(ff, xi0)
    res["checks"]["mujoco_rk4_10us_vs_reference"] = common.max_angle_error(mj_fine, ref)
    _, mj_c_fine = mujoco_c_phase(paths, "RK4", 100, reps=1)
    res["checks"]["mujoco_c_rk4_10us_vs_reference"] = common.max_angle_error(mj_c_fine, ref)
    # The largest |phi_C - phi_Python| over the 361 points and 5 hinges, per setting (filled below).
    res["checks"]["mujoco_c_vs_python"] = {"RK4, h 0.01 ms": common.max_angle_error(mj_c_fine, mj_fine)}

    log("PythonFMU: check against our FMU with the same integrator (RK4, 1 ms)")
    pyfmu = FmpySlave(paths["pyfmu"])
    start_py = fmu_start(ff, {"substeps": 1, "method": 0}, with_xi=False)
    for i in range(5):
        start_py[f"xi[{i + 1}]"] = xi0[i]
    py_rk4, _, _ = pyfmu.run(ff, start_py)
    _, ours_rk4 = rust_phase(paths, 3, 1e-6, None, 1e-3, reps=1, stats=False)
    res["checks"]["pythonfmu_rk4_vs_our_rk4"] = common.max_angle_error(py_rk4, ours_rk4)
    res["checks"]["pythonfmu_rk4_vs_reference"] = common.max_angle_error(py_rk4, ref)

    # --- our FMU, Rust master ---------------------------------------------------------------------------
    reps = 5 if quick else 30
    log(f"our FMU through the Rust master: {len(ladder_ours())} settings x {reps} runs")
    for series, solver, rtol, atol, max_step, label in ladder_ours():
        info, traj = rust_phase(paths, solver, rtol, atol, max_step, reps=reps)
        st = info["stats"] or {}
        res["rows"].append(dict(peer="our FMU, Rust master", series=series, label=label, solver=solver,
                                rtol=rtol, atol=atol, max_step=max_step, err=common.max_angle_error(traj, ref),
                                phase_s=info["phase_s_median"], phase_s_min=info["phase_s_min"],
                                run_s=info["run_s_median"], rhs_evals=st.get("rhs_evals"),
                                steps=st.get("accepted")))
    ours = [r for r in res["rows"] if r["peer"] == "our FMU, Rust master"]
    best = cheapest(ours)
    default = next(r for r in ours if r["solver"] == 0 and r["rtol"] == 1e-6)
    res["ours_best"] = best
    res["ours_default"] = default

    # --- fmpy: our FMU and the null FMU -----------------------------------------------------------------
    reps_py = 5 if quick else 20
    log(f"fmpy: our FMU at the equal-accuracy setting and at the defaults, and the null FMU ({reps_py} runs)")
    ours_fmpy = FmpySlave(paths["fmu"])
    null = FmpySlave(paths["null"])
    start_null = fmu_start(ff, with_xi=False)
    null_runs = []
    for tag, row in (("equal accuracy", best), ("defaults", default)):
        start = fmpy_start_of(ff, row)
        # Interleaved with the does-nothing FMU, so that both see the same load of the machine.
        ours_fmpy.run(ff, start, tolerance=row["rtol"])
        null.run(ff, start_null)
        times, runs = [], []
        traj = None
        for _ in range(reps_py):
            traj, t, r = ours_fmpy.run(ff, start, tolerance=row["rtol"])
            times.append(t)
            runs.append(r)
            null_runs.append(null.run(ff, start_null))
        res["rows"].append(dict(peer="our FMU, fmpy", series=f"{row['series']} ({tag})", label=row["label"],
                                solver=row["solver"], rtol=row["rtol"], atol=row["atol"],
                                max_step=row["max_step"], err=common.max_angle_error(traj, ref),
                                phase_s=statistics.median(times), phase_s_min=min(times),
                                run_s=statistics.median(runs)))
    res["rows"].append(dict(peer="does-nothing FMU, fmpy", series="fmpy overhead", label="", err=math.nan,
                            phase_s=statistics.median(r[1] for r in null_runs),
                            phase_s_min=min(r[1] for r in null_runs),
                            run_s=statistics.median(r[2] for r in null_runs)))

    # --- PythonFMU ----------------------------------------------------------------------------------------
    reps_pf = 1 if quick else 3
    settings_pf = [(0, 1), (0, 2), (1, 1), (1, 2), (1, 4), (1, 8)]
    log(f"PythonFMU: {len(settings_pf)} settings x {reps_pf} runs (slow: about a second per phase)")
    for method, sub in settings_pf:
        st = dict(start_py, method=method, substeps=sub)
        med, mn, run_s, traj = time_python(lambda: pyfmu.run(ff, st), reps_pf)
        name = "RK4" if method == 0 else "explicit midpoint"
        res["rows"].append(dict(peer=PYFMU, series=f"{name}, fixed step", method=method, substeps=sub,
                                label=f"h {1 / sub:g} ms", err=common.max_angle_error(traj, ref), phase_s=med,
                                phase_s_min=mn, run_s=run_s))

    # --- MuJoCo -------------------------------------------------------------------------------------------
    reps_mj = 3 if quick else 20
    settings_mj = [("RK4", 1), ("RK4", 2), ("RK4", 4), ("Euler", 1), ("Euler", 10), ("Euler", 100),
                   ("implicitfast", 1), ("implicitfast", 10), ("implicitfast", 100)]
    log(f"MuJoCo, Python bindings: {len(settings_mj)} settings x {reps_mj} runs")
    py_traj = {}
    for integ, sub in settings_mj:
        sim = MujocoExo5(integ, sub)
        r = max(1, reps_mj // (1 if sub < 10 else sub // 5))

        def once(sim=sim):
            t_run = time.perf_counter()
            traj, el = sim.run(ff, xi0)
            return traj, el, time.perf_counter() - t_run

        med, mn, run_s, traj = time_python(once, r)
        steps_only = statistics.median(sim.stepping_only(xi0, ff) for _ in range(max(3, r)))
        res["rows"].append(dict(peer=MJ_PY, series=f"{integ}", label=f"h {1 / sub:g} ms", integrator=integ,
                                substeps=sub, err=common.max_angle_error(traj, ref), phase_s=med,
                                phase_s_min=mn, run_s=run_s, mj_step_only_s=steps_only))
        py_traj[(integ, sub)] = traj

    # --- MuJoCo through its C API, compiled loop -------------------------------------------------------
    log(f"MuJoCo, C API from a compiled loop: the same {len(settings_mj)} settings x {reps} runs")
    for integ, sub in settings_mj:
        r = reps if sub < 10 else max(5, reps // (sub // 5))
        info, traj = mujoco_c_phase(paths, integ, sub, reps=r)
        label = f"h {1 / sub:g} ms"
        res["checks"]["mujoco_c_vs_python"][f"{integ}, {label}"] = common.max_angle_error(traj,
                                                                                         py_traj[(integ, sub)])
        res["rows"].append(dict(peer=MJ_C, series=f"{integ}", label=label, integrator=integ, substeps=sub,
                                err=common.max_angle_error(traj, ref), phase_s=info["phase_s_median"],
                                phase_s_min=info["phase_s_min"], run_s=info["run_s_median"],
                                mj_step_only_s=info["step_only_s_median"], reps=r))
    res["mujoco_c_version"] = info["mujoco"]

    # --- equal-harness ratios, interleaved rounds ---------------------------------------------------------
    res["rounds"] = ratio_rounds(paths, res, ff, start_py, xi0, ours_fmpy, pyfmu, quick)
    ir = instructions_compiled(paths, res)
    if ir:
        res["instructions"] = ir

    # --- KneeExo4Bar ----------------------------------------------------------------------------------------
    res["knee"] = knee_bench(paths, quick)

    # --- diffsol against our steppers, one in-process harness -------------------------------------------
    res["diffsol"] = diffsol_peer(quick)

    # --- scaling ------------------------------------------------------------------------------------------
    if not (quick or args.skip_scale):
        res["scale"] = scaling(paths, best, res["knee"], args.scheduler)

    res["load_before"] = load_before
    res["load_after"] = os.getloadavg()
    res["env"] = environment()
    res["finished"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    RESULTS.mkdir(exist_ok=True)
    res["history"] = carry_history(RESULTS / "results.json")
    (RESULTS / "results.json").write_text(json.dumps(res, indent=1, default=float) + "\n")
    plot_work_precision(res)
    if "scale" in res:
        plot_scaling(res)
    write_markdown(res)
    log(f"wrote {RESULTS / 'RESULTS.md'}")


def ratio_rounds(paths, res, ff, start_py, xi0, ours_fmpy, pyfmu, quick) -> list[dict]:
    """Each equal-harness pair again, in rounds that alternate the two sides call by call (A B A B ..., the
    next round B A B A ...), so that both sides of one ratio see the same load of the machine. A call of a
    compiled side is one process (a warm-up and 30 timed runs: their median and minimum); a call of a Python
    side is one run. Per round two ratios B / A: of the minima (the runs least disturbed by other processes,
    as `cheapest` ranks settings; the figure reported) and of the medians. Every side at its cheapest setting
    within 1e-6 rad."""
    from mujoco_exo5 import MujocoExo5

    rows = res["rows"]
    best = res["ours_best"]
    fm_start = fmpy_start_of(ff, best)
    n_rounds = 3 if quick else 9
    out = []

    def rounds(pair, harness, a_name, a_setting, a_fn, b_name, b_setting, b_fn, n, per_round):
        a_s, b_s = [], []  # (median, min) of each round
        for i in range(n):
            a_c, b_c = [], []  # (median, min) of each call
            for j in range(per_round):
                if (i + j) % 2 == 0:
                    a_c.append(a_fn())
                    b_c.append(b_fn())
                else:
                    b_c.append(b_fn())
                    a_c.append(a_fn())
            for side, calls in ((a_s, a_c), (b_s, b_c)):
                side.append((statistics.median(c[0] for c in calls), min(c[1] for c in calls)))
        ratios = [b[1] / a[1] for a, b in zip(a_s, b_s)]
        ratios_med = [b[0] / a[0] for a, b in zip(a_s, b_s)]
        out.append(dict(pair=pair, harness=harness, a=a_name, a_setting=a_setting, b=b_name,
                        b_setting=b_setting, per_round=per_round, a_s=a_s, b_s=b_s, ratios=ratios,
                        ratios_of_medians=ratios_med, median=statistics.median(ratios), min=min(ratios),
                        max=max(ratios), median_of_medians=statistics.median(ratios_med)))
        log(f"  {pair} ({harness}): {statistics.median(ratios):.2f}x "
            f"(rounds {min(ratios):.2f} to {max(ratios):.2f}; of medians {statistics.median(ratios_med):.2f}x)")

    def setting(r):
        return f"{r['series']}, {r['label']}"

    def one(t):
        return t, t

    def fmpy_ours():
        return one(ours_fmpy.run(ff, fm_start, tolerance=best["rtol"])[1])

    mjc = cheapest([r for r in rows if r["peer"] == MJ_C])
    if mjc:
        reps = 10 if quick else 30
        log(f"ratio rounds, compiled loops: {n_rounds} rounds of one process ({reps} runs) a side")

        def ours_rust():
            info = rust_phase(paths, best["solver"], best["rtol"], best["atol"], best["max_step"], reps=reps,
                              stats=False)[0]
            return info["phase_s_median"], info["phase_s_min"]

        def mj_c():
            info = mujoco_c_phase(paths, mjc["integrator"], mjc["substeps"], reps)[0]
            return info["phase_s_median"], info["phase_s_min"]

        rounds("MuJoCo / our FMU", "both driven from a compiled loop (C API of MuJoCo; FMI C API of the FMU "
               "from Rust)", OURS_RUST, setting(best), ours_rust, MJ_C, setting(mjc), mj_c, n_rounds, 1)

    mjp = cheapest([r for r in rows if r["peer"] == MJ_PY])
    if mjp:
        n = 3 if quick else 10
        log(f"ratio rounds, Python loops: {n_rounds} rounds of {n} alternating runs a side")
        sim = MujocoExo5(mjp["integrator"], mjp["substeps"])

        def mj_py():
            return one(sim.run(ff, xi0)[1])

        rounds("MuJoCo / our FMU", "both driven from a Python loop (MuJoCo's bindings; fmpy for the FMU)",
               OURS_FMPY, setting(best), fmpy_ours, MJ_PY, setting(mjp), mj_py, n_rounds, n)

    pf = cheapest([r for r in rows if r["peer"] == PYFMU])
    if pf:
        n_pf, per_pf = (2, 2) if quick else (n_rounds, 4)
        log(f"ratio rounds, both through fmpy: {n_pf} rounds of {per_pf} alternating runs a side")
        st = dict(start_py, method=pf["method"], substeps=pf["substeps"])

        def py_fmu():
            return one(pyfmu.run(ff, st)[1])

        rounds("PythonFMU / our FMU", "both through fmpy", OURS_FMPY, setting(best), fmpy_ours, PYFMU,
               setting(pf), py_fmu, n_pf, per_pf)
    return out


def headline(res) -> dict:
    """The figures of one run that the README quotes, each ratio named by its harness (None where a run
    did not measure it; runs before the C-API peer have no compiled MuJoCo figure and no rounds)."""
    rows = res["rows"]
    best = res["ours_best"]

    def pick(peer):
        return cheapest([r for r in rows if r["peer"] == peer])

    fm = next((r for r in rows if r["peer"] == OURS_FMPY and "equal accuracy" in r["series"]), None)
    mjc, mjp, pf = pick(MJ_C), pick(MJ_PY), pick(PYFMU)
    rounds = {(r["pair"], r["harness"].split(" (")[0]): r["median"] for r in res.get("rounds", [])}

    def ratio(b, a):
        return b["phase_s"] / a["phase_s"] if a and b else None

    return {
        "started": res["started"],
        "ours_rust_rtf": T_PHASE / best["phase_s"],
        "mujoco_compiled": rounds.get(("MuJoCo / our FMU", "both driven from a compiled loop"),
                                      ratio(mjc, best)),
        "mujoco_python": rounds.get(("MuJoCo / our FMU", "both driven from a Python loop"), ratio(mjp, fm)),
        "pythonfmu_fmpy": rounds.get(("PythonFMU / our FMU", "both through fmpy"), ratio(pf, fm)),
        "mujoco_python_vs_rust": ratio(mjp, best),
        "pythonfmu_fmpy_vs_rust": ratio(pf, best),
        "from_rounds": bool(rounds),
        # How the rounds were taken (they changed over the first runs with the C-API peer).
        "rounds_of": (None if not rounds else
                      "alternating" if all("per_round" in r for r in res["rounds"]) else
                      "batches, minima" if all("median_of_medians" in r for r in res["rounds"]) else
                      "batches, medians"),
    }


def carry_history(path: Path) -> list[dict]:
    """The headline figures of earlier runs: those results.json carried, and the run it holds now unless
    that was a --quick smoke test."""
    if not path.is_file():
        return []
    try:
        old = json.loads(path.read_text())
        hist = list(old.get("history", []))
        if not old.get("quick"):
            hist.append(headline(old))
    except (ValueError, KeyError, TypeError, ZeroDivisionError):
        return []
    return hist[-12:]


def instructions_compiled(paths, res) -> dict | None:
    """Instructions per run of the two compiled loops under callgrind (valgrind), each the difference of
    runs with 2 and 4 repetitions, halved, so that start-up, loading and compiling the model cancel: a
    measure of the compiled pair that the load of a shared machine does not move. Ours per run: instantiate
    ... free through the FMI C API; MuJoCo's per run: mj_resetData, mj_forward and the loop. None without
    valgrind."""
    if shutil.which("valgrind") is None:
        log("no valgrind: no instruction counts of the compiled pair")
        return None
    best = res["ours_best"]
    mjc = cheapest([r for r in res["rows"] if r["peer"] == MJ_C])
    if not mjc:
        return None
    log("instruction counts of the compiled pair (callgrind, 2 and 4 runs a side)")

    def ir(cmd: list[str]) -> int:
        out = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null"] + cmd,
                             capture_output=True, text=True, check=True).stderr
        return int(next(line for line in out.splitlines() if "Collected" in line).split()[-1])

    def ours(n):
        cmd = [str(paths["master"]), "phase", "--fmu", str(paths["fmu"]), "--solver", str(best["solver"]),
               "--rtol", repr(best["rtol"]), "--reps", str(n)]
        if best["atol"] is not None:
            cmd += ["--atol", repr(best["atol"])]
        if best["max_step"] is not None:
            cmd += ["--max-step", repr(best["max_step"])]
        return ir(cmd)

    def mj(n):
        model = BUILD / f"mujoco_{mjc['integrator']}_{mjc['substeps']}.xml"
        return ir([str(paths["mujoco_c"]), "--model", str(model), "--input", str(paths["mujoco_c_input"]),
                   "--substeps", str(mjc["substeps"]), "--reps", str(n), "--step-only-reps", "0"])

    o = (ours(4) - ours(2)) // 2
    m = (mj(4) - mj(2)) // 2
    vg = subprocess.run(["valgrind", "--version"], capture_output=True, text=True).stdout.strip()
    log(f"  per run: our FMU {o:,} Ir, MuJoCo {m:,} Ir: {m / o:.2f}x")
    return dict(valgrind=vg, ours_per_run=o, mujoco_per_run=m, ratio=m / o, ours_setting=best["label"],
                mujoco_setting=f"{mjc['series']}, {mjc['label']}")


def _initial_xi(slave, ff) -> list[float]:
    """The spring lengths the FMU starts from (init_equilibrium), read after initialization."""
    from fmpy.fmi2 import FMU2Slave

    fmu = FMU2Slave(guid=slave.md.guid, unzipDirectory=slave.unzipdir,
                    modelIdentifier=slave.md.coSimulation.modelIdentifier, instanceName="xi0")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    for name, value in fmu_start(ff, {}).items():
        fmu.setReal([slave.vr[name]], [value])
    fmu.setBoolean([slave.vr["init_equilibrium"]], [True])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    xi = fmu.getReal([slave.vr[f"xi[{i + 1}]"] for i in range(5)])
    fmu.terminate()
    fmu.freeInstance()
    return list(xi)


def _scale_one(paths, model: str, setting: dict, runs: tuple, t_ends: tuple, scheduler) -> tuple[list, list]:
    """Throughput of one model at `setting`: `runs` runs of the whole scenario and the largest number of runs at
    each shorter simulated time in `t_ends`, on 1 and 2 threads of the Rust master, then on dask with fmpy."""
    knee = model == "knee"
    opts = ["--solver", str(setting["solver"]), "--rtol", repr(setting["rtol"])]
    if setting["atol"] is not None:
        opts += ["--atol", repr(setting["atol"])]
    sub, fmu = ("knee-sweep", paths["knee_fmu"]) if knee else ("sweep", paths["fmu"])
    ms = ["--max-step", repr(setting["max_step"])] if setting["max_step"] is not None else []
    base = [str(paths["master"]), sub, "--fmu", str(fmu)] + opts + ms
    n = runs[-1]
    log(f"scaling, {model}, Rust master: runs {', '.join(map(str, runs))} on 1 and 2 threads; "
        f"t_end {', '.join(f'{t:g}' for t in t_ends)} s and the whole scenario")
    rust = []
    for threads in (1, 2):
        cmds = [["--runs", str(r), "--threads", str(threads)] for r in runs]
        cmds += [["--runs", str(n), "--threads", str(threads), "--t-end", repr(t)] for t in t_ends]
        for c in cmds:
            line = run(base + c, capture_output=True).stdout
            rust.append(json.loads(line.strip().splitlines()[-1]))
    log(f"scaling, {model}, dask.distributed with fmpy workers (bench/scale_dask.py)")
    import scale_dask

    dargs = ["--model", model, "--fmu", str(fmu), "--runs", ",".join(map(str, runs)),
             "--t-ends", ",".join(repr(t) for t in t_ends), "--time-runs", str(n)] + opts
    if scheduler:
        dargs += ["--scheduler", scheduler]
    return rust, scale_dask.main(dargs)


def scaling(paths, best, knee, scheduler):
    out = {}
    out["rust"], out["dask"] = _scale_one(paths, "passive", best, (10, 100, 1000), (0.09, 0.18), scheduler)
    out["knee_rust"], out["knee_dask"] = _scale_one(paths, "knee", knee["best"] or knee["default"],
                                                    (10, 100, 300), (0.375, 0.75), scheduler)
    return out

KNEE_T = 1.5  # s, seed 001's co-simulation
KNEE_SOLVERS = {0: "auto", 1: "Dormand-Prince 5(4)", 2: "Bogacki-Shampine 3(2)", 3: "RK4", 4: "Runge-Kutta-Nystrom 3(2)",
                5: "Kutta-Nystrom 3(2)", 6: "TR-BDF2 (implicit)"}


def knee_ladder():
    """(series, solver, rtol, atol, max_step, label) of KneeExo4Bar's work-precision ladder."""
    out = [("auto, defaults (atol = rtol × nominal)", 0, r, None, None, f"rtol {r:g}")
           for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)]
    for code in sorted(KNEE_SOLVERS):
        if code in (0, 3):
            continue
        out += [(f"{KNEE_SOLVERS[code]}, atol = rtol × nominal", code, r, r, None, f"tol {r:g}")
                for r in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)]
    out += [("RK4, fixed step", 3, 1e-6, None, h, f"h {h * 1e6:g} µs") for h in (1e-4, 5e-5, 2e-5)]
    return out


def rust_knee(paths, solver: int, rtol: float, atol: float | None = None, max_step: float | None = None,
              reps: int = 10, stats: bool = True):
    traj_path = BUILD / "traj_knee.csv"
    cmd = [str(paths["master"]), "knee", "--fmu", str(paths["knee_fmu"]), "--solver", str(solver), "--rtol",
           repr(rtol), "--reps", str(reps), "--traj", str(traj_path)]
    if atol is not None:
        cmd += ["--atol", repr(atol)]
    if max_step is not None:
        cmd += ["--max-step", repr(max_step)]
    if stats:
        cmd.append("--stats")
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        return None, p.stderr.strip()[-300:]
    knee = [float(line.split(",")[1]) for line in traj_path.read_text().splitlines()[1:]]
    return json.loads(p.stdout.strip().splitlines()[-1]), knee


def knee_bench(paths, quick: bool) -> dict:
    """KneeExo4Bar under seed 001's PI loops: work-precision through the Rust master against a tight reference,
    the importer overhead through fmpy, the stiffness along the run."""
    out: dict = {"rows": []}
    log("KneeExo4Bar: reference, Dormand-Prince 5(4), rtol = atol = 1e-12")
    ref_info, ref = rust_knee(paths, 1, 1e-12, 1e-12, reps=1)
    out["reference_stats"] = ref_info["stats"]
    reps = 2 if quick else 7
    ladder = knee_ladder()
    log(f"KneeExo4Bar through the Rust master: {len(ladder)} settings x {reps} runs")
    for series, solver, rtol, atol, max_step, label in ladder:
        info, knee = rust_knee(paths, solver, rtol, atol, max_step, reps=reps)
        row = dict(series=series, solver=solver, rtol=rtol, atol=atol, max_step=max_step, label=label)
        if info is None:
            row["failed"] = knee
        else:
            st = info.get("stats") or {}
            row.update(err=max(abs(a - b) for a, b in zip(knee, ref)), loop_s=info["loop_s_median"],
                       loop_s_min=info["loop_s_min"], run_s=info["run_s_median"], rhs_evals=st.get("rhs_evals"),
                       steps=st.get("accepted"), rejected=st.get("rejected"))
        out["rows"].append(row)
    ok = [r for r in out["rows"] if "err" in r and r["err"] <= 1e-6]
    out["best"] = min(ok, key=lambda r: r["loop_s"]) if ok else None
    out["default"] = next(r for r in out["rows"] if r["solver"] == 0 and r["atol"] is None and r["rtol"] == 1e-6)

    log("KneeExo4Bar through fmpy: the same loop (bench/peers/knee_fmpy.py), defaults")
    from knee_fmpy import FmpyKnee

    slave = FmpyKnee(paths["knee_fmu"])
    try:
        traj, _, _ = slave.run()
        out["fmpy_vs_rust_default"] = max(abs(a - b) for a, b in zip(traj, rust_knee(paths, 0, 1e-6, reps=1)[1]))
        times = [slave.run(record=False)[1] for _ in range(3 if quick else 9)]
        out["fmpy_loop_s"] = sorted(times)[len(times) // 2]
        out["fmpy_loop_s_min"] = min(times)
    finally:
        slave.close()

    log("KneeExo4Bar: eigenvalues of the Jacobian along the run (bench/knee_stiffness.py)")
    p = subprocess.run([sys.executable, str(HERE / "knee_stiffness.py"), "--fmu", str(paths["knee_fmu"])],
                       capture_output=True, text=True)
    if p.returncode == 0:
        out["stiffness"] = json.loads(p.stdout.strip().splitlines()[-1])
    else:
        # Paths relative to the repository, so the results cite nothing outside it.
        out["stiffness_failed"] = p.stderr.strip().replace(str(REPO) + "/", "")[-300:]
    return out


def knee_markdown(k: dict) -> list[str]:
    L = ["## KneeExo4Bar: seed 001's co-simulation\n",
         f"The work: seed 001's two PI loops (crank velocity and torso) at 1 ms communication steps over "
         f"{KNEE_T:g} s, spring_fraction 0.5 (per step: fmi2GetReal(w_crank, w_torso), the two PI torques, "
         "fmi2SetReal(tau_crank, tau_stab), fmi2DoStep), through the Rust master (`bench_master knee`). Cost: "
         "median wall time of the stepping loop; real-time factor = 1.5 s / cost. Accuracy: the largest "
         "|knee_angle| error over the 1501 communication points against Dormand–Prince 5(4) at "
         "rtol = atol = 1e-12.\n"]
    best, d = k.get("best"), k["default"]
    if best:
        L.append(f"- Cheapest setting within 1e-6 rad: {best['series']}, {best['label']}: {fmt_t(best['loop_s'])} "
                 f"per run, {KNEE_T / best['loop_s']:.0f}× real time (target ≥ 300×), error {best['err']:.1e} rad, "
                 f"{best['rhs_evals']} evaluations in {best['steps']} steps ({best['rejected']} rejected).")
    L.append(f"- At the FMU's defaults (auto, rtol 1e-6): {fmt_t(d['loop_s'])}, {KNEE_T / d['loop_s']:.0f}× real "
             f"time, error {d['err']:.1e} rad, {d['rhs_evals']} evaluations in {d['steps']} steps "
             f"({d['rejected']} rejected).")
    if "fmpy_loop_s" in k:
        L.append(f"- Through fmpy (the same loop in Python, bench/peers/knee_fmpy.py; its knee angles equal the Rust "
                 f"master's to {k['fmpy_vs_rust_default']:.1e} rad): {fmt_t(k['fmpy_loop_s'])} per run, "
                 f"{KNEE_T / k['fmpy_loop_s']:.0f}× real time, {k['fmpy_loop_s'] / d['loop_s']:.2f}× the Rust master "
                 f"at the same setting.")
    st = k.get("stiffness")
    if st:
        L.append("\nHow stiff it is: eigenvalues of ∂f/∂x (central differences of the Model Exchange derivatives "
                 "at the states and torques of the run; bench/knee_stiffness.py), and the largest step each "
                 "explicit method's stability region allows along the decaying modes.\n")
        names = sorted({n for t in st["times"] for n in t.get("h_stable", {})})
        L.append("| t (s) | contacts | most negative Re λ (1/s) | max abs λ (1/s) | "
                 + " | ".join(f"stable h, {n}" for n in names) + " |")
        L.append("|---|---|---|---|" + "---|" * len(names))
        for t in st["times"]:
            c = ", ".join(f"{n} {v:.0f} N" for n, v in t.get("contacts", {}).items() if v > 0) or "none"
            L.append(f"| {t['t']:g} | {c} | {t['min_re']:.3g} | {t['rho']:.3g} | "
                     + " | ".join(fmt_t(t['h_stable'][n]) for n in names) + " |")
    L.append("\n| series | setting | max knee-angle error (rad) | wall per run (median) | real-time factor | "
             "RHS evaluations | steps (rejected) |")
    L.append("|---|---|---|---|---|---|---|")
    for r in k["rows"]:
        if "err" not in r:
            L.append(f"| {r['series']} | {r['label']} | failed: {r['failed']} | | | | |")
            continue
        L.append(f"| {r['series']} | {r['label']} | {r['err']:.1e} | {fmt_t(r['loop_s'])} | "
                 f"{KNEE_T / r['loop_s']:.0f}× | {r['rhs_evals']} | {r['steps']} ({r['rejected']}) |")
    L.append("")
    return L


def diffsol_peer(quick: bool) -> dict:
    """bench/peers/diffsol (a crate outside the workspace): both models' closed loops in-process on diffsol's
    explicit, SDIRK and BDF methods and on fmu-core's driver, one harness; JSON lines per setting."""
    crate = PEERS / "diffsol"
    target = BUILD / "diffsol-target"
    log("building the diffsol peer (cargo, release; the first build compiles diffsol and faer)")
    run(["cargo", "build", "--release", "-q", "--manifest-path", str(crate / "Cargo.toml")],
        env={**os.environ, "CARGO_TARGET_DIR": str(target)})
    exe = target / "release" / "diffsol_peer"
    out = {}
    for model, reps in (("passive", 3 if quick else 15), ("knee", 1 if quick else 5)):
        log(f"diffsol peer: {model}, {reps} repetitions per setting")
        text = run([str(exe), "--model", model, "--reps", str(reps)], capture_output=True).stdout
        out[model] = [json.loads(line) for line in text.splitlines() if line.startswith("{")]
    return out


def environment() -> dict:
    def ver(mod):
        try:
            return __import__(mod).__version__
        except Exception:
            return "?"

    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True).stdout.strip()
    return {"cpu": cpu, "logical_cpus": os.cpu_count(), "python": platform.python_version(), "rustc": rustc,
            "fmpy": ver("fmpy"), "mujoco": ver("mujoco"), "pythonfmu": ver("pythonfmu"), "dask": ver("dask"),
            "numpy": ver("numpy"), "kernel": platform.release()}


# ----------------------------------------------------------------------------------------------------------
# reports


def plot_work_precision(res) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(12.5, 6.5))
    series = {}
    for r in res["rows"]:
        if not (r["err"] == r["err"]) or r["peer"] == "our FMU, fmpy":
            continue
        series.setdefault((r["peer"], r["series"]), []).append(r)
    markers = {OURS_RUST: "o", PYFMU: "s", MJ_PY: "^", MJ_C: "v"}
    for (peer, name), rows in series.items():
        # In the order of the ladder (loose to tight), so each line runs from cheap to accurate.
        x = [r["phase_s"] * 1e3 for r in rows]
        y = [max(r["err"], 1e-16) for r in rows]
        ax.plot(x, y, marker=markers.get(peer, "x"), ls="--" if peer == MJ_C else "-", label=f"{peer}: {name}")
        last = None
        for r, xi, yi in zip(rows, x, y):
            # Points of a series that coincide (the comm step, not the tolerance, limits the
            # steps) get one label.
            if last and abs(math.log(xi / last[0])) < 0.08 and abs(math.log(yi / last[1])) < 0.3:
                continue
            ax.annotate(r["label"], (xi, yi), fontsize=6, xytext=(3, 3), textcoords="offset points")
            last = (xi, yi)
    for r in res["rows"]:
        if r["peer"] == "our FMU, fmpy":
            ax.plot([r["phase_s"] * 1e3], [max(r["err"], 1e-16)], "D", color="k", ms=5)
            ax.annotate(f"our FMU via fmpy ({r['series'].split('(')[-1].rstrip(')')})",
                        (r["phase_s"] * 1e3, max(r["err"], 1e-16)), fontsize=6, xytext=(3, -9),
                        textcoords="offset points")
        if r["peer"] == "does-nothing FMU, fmpy":
            ax.axvline(r["phase_s"] * 1e3, color="0.6", ls=":", lw=1)
            ax.annotate("fmpy stepping a does-nothing FMU", (r["phase_s"] * 1e3, 3e-11), rotation=90,
                        fontsize=7, color="0.4", xytext=(-9, 0), textcoords="offset points")
    ax.axhline(TARGET_ERR, color="r", ls="--", lw=1)
    ax.annotate("1e-6 rad", (ax.get_xlim()[0], TARGET_ERR), color="r", fontsize=8, xytext=(2, 2),
                textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time of the 0.36 s phase (ms, median; 360 communication steps of 1 ms)")
    ax.set_ylabel("max angle error against the reference (rad)")
    ax.set_title("Work-precision: PassiveExo5 under the PI + feed-forward controller")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(RESULTS / "work_precision.png", dpi=130)
    plt.close(fig)


def plot_scaling(res) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = res["scale"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    for label, rows in (("Rust master, 1 thread", [r for r in sc["rust"] if r["threads"] == 1]),
                        ("Rust master, 2 threads", [r for r in sc["rust"] if r["threads"] == 2]),
                        ("dask + fmpy, 2 workers", sc["dask"])):
        by_runs = sorted((r for r in rows if abs(r["t_end"] - 0.36) < 1e-9), key=lambda r: r["runs"])
        a1.plot([r["runs"] for r in by_runs], [r["wall_s"] for r in by_runs], "o-", label=label)
        n = max((r["runs"] for r in rows if abs(r["t_end"] - 0.36) > 1e-9), default=None)
        by_t = sorted((r for r in rows if r["runs"] == n), key=lambda r: r["t_end"])
        a2.plot([r["t_end"] for r in by_t], [r["wall_s"] for r in by_t], "o-", label=f"{label}, {n} runs")
    a1.set_xscale("log")
    a1.set_yscale("log")
    a1.set_xlabel("independent runs (0.36 s each)")
    a1.set_ylabel("wall time (s)")
    a1.set_title("cost against the number of runs")
    a2.set_xlabel("simulated time per run (s)")
    a2.set_ylabel("wall time (s)")
    a2.set_title("cost against simulated time")
    a2.set_ylim(bottom=0)
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(RESULTS / "scaling.png", dpi=130)
    plt.close(fig)


def _throughput_rows(rust: list, dask: list, digits: int) -> list[str]:
    """The table of the throughput runs of one model, Rust master rows then dask rows."""
    L = ["| backend | runs | simulated time per run | wall | runs/s | simulated s per wall s | failures |",
         "|---|---|---|---|---|---|---|"]
    for r in rust + dask:
        who = (f"dask + fmpy, {r['workers']} workers" if "workers" in r
               else f"Rust master, {r['threads']} thread{'s' if r['threads'] > 1 else ''}")
        L.append(f"| {who} | {r['runs']} | {r['t_end']:g} s | {fmt_t(r['wall_s'])} | {r['runs_per_s']:.{digits}f} | "
                 f"{r['runs'] * r['t_end'] / r['wall_s']:.0f} | {r['failures']} |")
    return L + [""]


def _throughput_fit(rust: list, dask: list, runs: int, t_full: float) -> list[str]:
    """Per backend: the fixed and the per-simulated-second cost of a run, fitted over the rows of `runs` runs."""
    L = [f"| backend | fixed wall per run | wall per simulated second of a run | wall for {runs:,} runs of {t_full:g} s |",
         "|---|---|---|---|"]
    groups = (("Rust master, 1 thread", [r for r in rust if r["threads"] == 1]),
              ("Rust master, 2 threads", [r for r in rust if r["threads"] == 2]),
              ("dask + fmpy, 2 workers", dask))
    for label, rows in groups:
        if not rows:
            continue
        fixed, per_s = _fit(rows, runs)
        full = next((r for r in rows if abs(r["t_end"] - t_full) < 1e-9 and r["runs"] == runs), None)
        L.append(f"| {label} | {fmt_t(fixed)} | {fmt_t(per_s)} | {fmt_t(full['wall_s']) if full else ''} |")
    return L + [""]


def _fit(rows, runs=1000):
    """(fixed s per run, s per simulated second per run) from the rows of `runs` runs."""
    pts = [(r["t_end"], r["wall_s"] / r["runs"]) for r in rows if r["runs"] == runs]
    n = len(pts)
    mx = sum(t for t, _ in pts) / n
    my = sum(w for _, w in pts) / n
    sxx = sum((t - mx) ** 2 for t, _ in pts)
    slope = sum((t - mx) * (w - my) for t, w in pts) / sxx if sxx > 0 else 0.0
    return my - slope * mx, slope


def _speedup(sc) -> float:
    one = next(r for r in sc["rust"] if r["threads"] == 1 and r["runs"] == 1000 and abs(r["t_end"] - 0.36) < 1e-9)
    two = next(r for r in sc["rust"] if r["threads"] == 2 and r["runs"] == 1000 and abs(r["t_end"] - 0.36) < 1e-9)
    return one["wall_s"] / two["wall_s"]


def rtf(phase_s: float) -> str:
    x = T_PHASE / phase_s
    return f"{x:.0f}×" if x >= 10 else f"{x:.2g}×"


def fmt_t(s: float) -> str:
    if s < 1e-3:
        return f"{s * 1e6:.0f} µs"
    if s < 1:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s"


DIFFSOL_NAMES = {"auto": "ours: auto", "dopri5": "ours: Dormand–Prince 5(4)", "bs32": "ours: Bogacki–Shampine 3(2)",
                 "kn32": "ours: Kutta–Nyström 3(2)", "rkn32": "ours: Runge–Kutta–Nyström 3(2)",
                 "ours_tr_bdf2": "ours: TR-BDF2 (implicit)",
                 "tsit45": "diffsol: Tsitouras 5(4) (explicit)", "tr_bdf2": "diffsol: TR-BDF2 (SDIRK)",
                 "esdirk34": "diffsol: ESDIRK 3(4)", "bdf": "diffsol: BDF, restarted at each input change",
                 "bdf_cont": "diffsol: BDF, history kept across input changes"}


def diffsol_markdown(d: dict) -> list[str]:
    L = ["## Our steppers against diffsol, one harness\n",
         "`bench/peers/diffsol` (a crate outside the workspace, never shipped) runs each model's closed loop "
         "in one process without FMI: the same right-hand side (`Model::rhs`), the same controller, the same "
         "1 ms communication grid, the same start and the same error measure, once on fmu-core's driver (the "
         "engine behind fmi2DoStep; checked against the packaged FMU: 0 difference) and once on diffsol "
         "(nalgebra backend, dense LU; the implicit methods get a forward-difference Jacobian, whose "
         "evaluations are counted). rtol = atol = tol (ours: each state's absolute tolerance tol × its "
         "nominal). Each method at the cheapest tolerance of its ladder (1e-3 … 1e-9) whose error is ≤ 1e-6 "
         "rad; the last column is the ratio to the cheapest of ours. PassiveExo5: max |φ error| over the "
         "361 points; KneeExo4Bar: max |knee_angle error| over the 1501 points, both against our "
         "Dormand–Prince 5(4) at 1e-12 on the same harness. See bench/peers/diffsol/README.md.\n"]
    for model, rows in d.items():
        ok = [r for r in rows if r.get("ok") and r["max_angle_error"] <= 1e-6]
        by = {}
        for r in ok:
            if r["solver"] not in by or r["wall_median_s"] < by[r["solver"]]["wall_median_s"]:
                by[r["solver"]] = r
        if not by:
            continue
        ours = min((r for r in by.values() if r["family"] == "fmu-core"), key=lambda r: r["wall_median_s"],
                   default=None)
        name = rows[0]["model"]
        L.append(f"**{name}**\n")
        L.append("| method | tol | error (rad) | wall per run (median / min) | RHS evaluations | steps (rejected) "
                 "| Jacobians | × our cheapest |")
        L.append("|---|---|---|---|---|---|---|---|")
        for r in sorted(by.values(), key=lambda r: r["wall_median_s"]):
            ratio = f"{r['wall_median_s'] / ours['wall_median_s']:.2f}" if ours else ""
            L.append(f"| {DIFFSOL_NAMES.get(r['solver'], r['solver'])} | {r['rtol']:g} | {r['max_angle_error']:.1e} | "
                     f"{fmt_t(r['wall_median_s'])} / {fmt_t(r['wall_min_s'])} | {r['rhs_evals']} | "
                     f"{r['steps']} ({r['rejected']}) | "
                     f"{r.get('jacobians', 0) if r['family'] == 'diffsol' else '—'} | {ratio} |")
        win = min(by.values(), key=lambda r: r["wall_median_s"])
        ladder = sorted((r for r in rows if r["solver"] == win["solver"] and r.get("ok")), key=lambda r: -r["rtol"])
        L.append(f"\nThe cheapest, {DIFFSOL_NAMES.get(win['solver'], win['solver'])}, over its whole ladder (tol: "
                 "error): " + ", ".join(f"{r['rtol']:g}: {r['max_angle_error']:.1e}" for r in ladder) + ".")
        missing = sorted({r["solver"] for r in rows} - set(by))
        if missing:
            L.append(f"\nNo setting within 1e-6 rad: {', '.join(DIFFSOL_NAMES.get(m, m) for m in missing)}.")
        L.append("")
    return L


def write_markdown(res) -> None:
    rows = res["rows"]
    best = res["ours_best"]
    ref_t = best["phase_s"]
    env = res["env"]

    def pick(peer):
        return cheapest([r for r in rows if r["peer"] == peer])

    L = []
    L.append("# Benchmark: PassiveExo5 against its peers\n")
    L.append(f"Measured by `.venv/bin/python bench/run_bench.py` on {res['started']} (UTC): {env['cpu']}, "
             f"{env['logical_cpus']} logical CPUs, Linux {env['kernel']}; {env['rustc']}, Python {env['python']}, "
             f"fmpy {env['fmpy']}, MuJoCo {env['mujoco']} (the wheel's libmujoco under both MuJoCo peers), PythonFMU {env['pythonfmu']}, dask {env['dask']}, "
             f"numpy {env['numpy']}. Load average before/after: "
             f"{' '.join(f'{x:.2f}' for x in res['load_before'])} / "
             f"{' '.join(f'{x:.2f}' for x in res['load_after'])} (a shared machine: the wall times carry that "
             f"noise; the instruction counts in [callgrind.md](callgrind.md) do not).\n")
    L.append("The work: the 0.36 s single-support phase under the reference PI + feed-forward controller at 1 ms "
             "communication steps (360 × get φ, φ̇ → controller → set τ → step). Cost: median wall time of the "
             "stepping loop of one phase; real-time factor = 0.36 s / cost. Accuracy: the largest angle error "
             "over the 361 communication points against a reference run of our FMU with Dormand–Prince 5(4) at "
             "rtol = atol = 1e-13.\n")
    c = res["checks"]
    L.append("## Same model, checked first\n")
    L.append(f"- MuJoCo chain (RK4, 10 µs steps) against the reference: max angle difference "
             f"{c['mujoco_rk4_10us_vs_reference']:.1e} rad from the Python loop"
             + (f", {c['mujoco_c_rk4_10us_vs_reference']:.1e} rad from the C loop."
                if "mujoco_c_rk4_10us_vs_reference" in c else "."))
    cvp = c.get("mujoco_c_vs_python")
    if cvp:
        worst = max(cvp.values())
        same = "bit for bit the same trajectories" if worst == 0 else f"at most {worst:.1e} rad apart"
        L.append(f"- MuJoCo through its C API from the compiled loop against MuJoCo through its Python bindings "
                 f"from the Python loop, the same MJCF, controller, gains, table and start state: {same} at "
                 f"every setting ({len(cvp)} settings, largest |Δφ| over the 361 points and 5 hinges: "
                 + ", ".join(f"{k} {v:.1e}" for k, v in cvp.items()) + ").")
    L.append(f"- PythonFMU model with RK4 at 1 ms against our FMU with RK4 at 1 ms (the same algorithm): "
             f"{c['pythonfmu_rk4_vs_our_rk4']:.1e} rad.")
    L.append(f"- The reference against our FMU with RK4 at 0.1 ms: {c['reference_vs_rk4_0.1ms']:.1e} rad.\n")

    fm = next(r for r in rows if r["peer"] == OURS_FMPY and "equal accuracy" in r["series"])
    null = next(r for r in rows if r["peer"] == "does-nothing FMU, fmpy")
    mj = pick(MJ_PY)
    mjc = pick(MJ_C)
    pf = pick(PYFMU)
    compiled = "compiled loop"
    harness = {OURS_RUST: (compiled, "Rust, FMI C API"), MJ_C: (compiled, "C, MuJoCo C API"),
               OURS_FMPY: ("Python loop", "fmpy"), "does-nothing FMU, fmpy": ("Python loop", "fmpy"),
               PYFMU: ("Python loop", "fmpy"), MJ_PY: ("Python loop", "MuJoCo's bindings")}

    L.append("## At equal accuracy (max angle error ≤ 1e-6 rad)\n")
    L.append("Each peer at the cheapest setting of its ladder that reaches 1e-6 rad (all settings below; "
             "cheapest by the minimum over the repetitions). Two harnesses: a compiled loop (our FMU through its "
             "FMI C API from the Rust master, MuJoCo through its C API from C) and a Python loop (fmpy for the "
             "FMUs, MuJoCo's bindings); the last column compares each peer with our FMU on its own harness "
             "(from these medians; the interleaved rounds below are the better measure of a ratio).\n")
    L.append("| peer | harness | setting | max angle error (rad) | wall per phase (median / min) | "
             "real-time factor | × our FMU, same harness |")
    L.append("|---|---|---|---|---|---|---|")

    def line(r, setting=None):
        err = "—" if r["err"] != r["err"] else f"{r['err']:.1e}"
        kind, how = harness[r["peer"]]
        base = best if kind == compiled else fm
        L.append(f"| {r['peer']} | {kind} ({how}) | "
                 f"{setting or (r['series'] + ', ' + r['label']).strip(', ')} | {err} | "
                 f"{fmt_t(r['phase_s'])} / {fmt_t(r['phase_s_min'])} | {rtf(r['phase_s'])} | "
                 f"{r['phase_s'] / base['phase_s']:.2f} |")

    line(best)
    if mjc:
        line(mjc)
    line(fm, setting=f"{best['series']}, {best['label']}")
    line(null, setting="(does nothing: fmpy's own cost)")
    for r in (pf, mj):
        if r:
            line(r)
    L.append("")

    rounds = res.get("rounds", [])
    if rounds:
        L.append("## Ratios, each on one harness\n")
        L.append("Each pair measured again in rounds that alternate its two sides (A B, B A, ...), so that both "
                 "sides of a ratio see the same load of this shared machine: the compiled loops one process "
                 "(30 runs) a side per round, the Python loops single runs alternating, 10 a side per round "
                 "(4 against PythonFMU). Per round the ratio B / A of the minima, the runs least disturbed by "
                 "other processes; the median over the rounds is the figure, with the spread of the rounds and, "
                 "for comparison, the median of the rounds' ratios of medians.\n")
        L.append("| ratio | harness | A (setting) | B (setting) | rounds | B / A: median of the rounds | spread | "
                 "of the medians |")
        L.append("|---|---|---|---|---|---|---|---|")
        for r in rounds:
            mm = r.get("median_of_medians")
            L.append(f"| {r['pair']} | {r['harness']} | {r['a']} ({r['a_setting']}) | {r['b']} "
                     f"({r['b_setting']}) | {len(r['ratios'])} | {r['median']:.2f}× | "
                     f"{r['min']:.2f}–{r['max']:.2f}× | {'' if mm is None else f'{mm:.2f}×'} |")
        L.append("")
        ir = res.get("instructions")
        if ir:
            L.append(f"Instruction counts of the compiled pair (callgrind, {ir['valgrind']}; per run, the "
                     f"difference of 4 and 2 runs halved): our FMU {ir['ours_per_run']:,} (instantiate … free "
                     f"through the FMI C API), MuJoCo {ir['mujoco_per_run']:,} (reset, `mj_forward` and the "
                     f"loop): {ir['ratio']:.1f}×. Instructions are not time (MuJoCo's may retire faster or "
                     f"slower per cycle than ours), but no load of the machine moves them.\n")

    L.append(f"- Through fmpy our FMU costs {fm['phase_s'] / null['phase_s']:.2f}× fmpy stepping the "
             f"does-nothing FMU (target ≤ 1.5×; runs interleaved, medians; minima "
             f"{fm['phase_s_min'] / null['phase_s_min']:.2f}×): fmpy's own cost, about "
             f"{null['phase_s'] / 360 * 1e6:.0f} µs per communication step, dominates.")
    h = headline(res)
    if mjc:
        L.append(f"- Both driven from a compiled loop, MuJoCo costs {h['mujoco_compiled']:.1f}× our FMU "
                 f"(target: ≥ 10×; from the ladder's medians above, each side measured at another moment: "
                 f"{mjc['phase_s'] / ref_t:.1f}×): its "
                 f"360 × {mjc['label'].split()[1]} ms of `mj_step` alone (inputs held, no controller) take "
                 f"{fmt_t(mjc['mj_step_only_s'])} (the loop around them only reads φ, φ̇ and writes τ); our "
                 f"FMU's loop goes through the FMI C API (fmi2GetReal, fmi2SetReal, fmi2DoStep per step).")
    if mj:
        L.append(f"- Both driven from a Python loop (the same controller code, common.Controller), MuJoCo through "
                 f"its bindings costs {h['mujoco_python']:.2f}× our FMU through fmpy: there the loop costs more "
                 f"than either model (MuJoCo's `mj_step` alone: {fmt_t(mj['mj_step_only_s'])} for the 360 steps; "
                 f"fmpy stepping a does-nothing FMU: {fmt_t(null['phase_s'])}).")
    if pf:
        L.append(f"- Both through fmpy, PythonFMU costs {h['pythonfmu_fmpy']:.0f}× our FMU (the target of "
                 f"≥ 100× was set against the Rust master, where it is {pf['phase_s'] / ref_t:.0f}×).")
    if mj or pf:
        L.append("- Across harnesses (the README's figures before the equal-harness comparison, kept for "
                 "continuity; they mix a compiled loop for our FMU with a Python loop for the peer): "
                 + "; ".join(x for x in (
                     f"MuJoCo from Python {mj['phase_s'] / ref_t:.1f}× our FMU from the Rust master" if mj else "",
                     f"PythonFMU through fmpy {pf['phase_s'] / ref_t:.0f}× our FMU from the Rust master"
                     if pf else "") if x) + ".")
    d = res["ours_default"]
    L.append(f"- At the FMU's defaults (solver auto, rtol 1e-6, each state's absolute tolerance rtol × its "
             f"nominal) the Rust master runs the phase in {fmt_t(d['phase_s'])} ({T_PHASE / d['phase_s']:.0f}× real "
             f"time, {d['rhs_evals']} right-hand-side evaluations in {d['steps']} steps, error {d['err']:.1e} rad, "
             f"within the tested bound of 10 × rtol; target ≥ 1000×). The link-length rates ξ̇ (about 0.1 m/s, "
             f"nominal 0.1, so held to 1e-7 m/s) limit the steps there: Kutta–Nyström 3(2) takes about two per "
             f"communication step where the angles alone need one.")
    loose = [r for r in rows if r["peer"] == "our FMU, Rust master" and r["solver"] == 0 and r["atol"] is None
             and r["rtol"] >= 1e-5]
    if loose:
        r5 = min(loose, key=lambda r: r["rtol"])
        L.append(f"- Asked for rtol {r5['rtol']:g} (the same defaults otherwise): {fmt_t(r5['phase_s'])}, "
                 f"{T_PHASE / r5['phase_s']:.0f}× real time, error {r5['err']:.1e} rad, {r5['rhs_evals']} evaluations "
                 f"in {r5['steps']} steps: one step per communication step, the floor that inputs changing every "
                 f"millisecond set.")
    a5 = next((r for r in rows if r["peer"] == "our FMU, Rust master" and r["solver"] == 0
               and r["rtol"] == 1e-6 and r["atol"] == 1e-5), None)
    if a5:
        L.append(f"- At rtol 1e-6 with `solver_atol` = 1e-5: {fmt_t(a5['phase_s'])}, "
                 f"{T_PHASE / a5['phase_s']:.0f}× real time, error {a5['err']:.1e} rad, {a5['rhs_evals']} "
                 f"evaluations in {a5['steps']} steps.")
    r6 = next((r for r in rows if r["peer"] == "our FMU, Rust master" and r["solver"] == 5
               and r["rtol"] == 1e-6), None)
    n6 = next((r for r in rows if r["peer"] == "our FMU, Rust master" and r["solver"] == 4
               and r["rtol"] == 1e-6), None)
    b6 = next((r for r in rows if r["peer"] == "our FMU, Rust master" and r["solver"] == 2
               and r["rtol"] == 1e-6), None)
    if r6:
        L.append(f"- Kutta–Nyström 3(2) alone at rtol 1e-6 (what auto runs there): "
                 f"{fmt_t(r6['phase_s'])}, {T_PHASE / r6['phase_s']:.0f}× real time, error {r6['err']:.1e} rad, "
                 f"{r6['rhs_evals']} evaluations in {r6['steps']} steps.")
    if n6:
        L.append(f"- Runge–Kutta–Nyström 3(2) at the same tolerance: {fmt_t(n6['phase_s'])}, "
                 f"{T_PHASE / n6['phase_s']:.0f}× real time, error {n6['err']:.1e} rad, {n6['rhs_evals']} "
                 f"evaluations in {n6['steps']} steps: per step the same two full evaluations and one velocity "
                 f"update, plus, since the inputs change at every communication step, an update of its FSAL "
                 f"stage for them and a fourth solve.")
    if b6:
        L.append(f"- Bogacki–Shampine 3(2) at the same tolerance: {fmt_t(b6['phase_s'])}, "
                 f"{T_PHASE / b6['phase_s']:.0f}× real time, error {b6['err']:.1e} rad, "
                 f"{b6['rhs_evals']} evaluations: its three new stages are full evaluations.")
    how = {5: "With the Kutta–Nyström pair a step is two full evaluations (stages 2 and 3, stage 3 at the new "
                 "position) and the first stage, at stage 3's coordinates with new velocities and inputs: the "
                 "velocity terms and a solve.",
           4: "With the Runge–Kutta–Nyström pair a step is two full evaluations (stages 2 and 4), one velocity "
                 "update (stage 3, at stage 2's position) and the first stage, which reuses the cached "
                 "factorization of the state (only the inputs changed)."}.get(best["solver"], "")
    L.append(f"- Our FMU at the equal-accuracy setting: {best['rhs_evals']} right-hand-side evaluations in "
             f"{best['steps']} steps for 360 communication steps. {how}\n")

    L.append("![work-precision](work_precision.png)\n")
    L.append("## Every setting (work–precision)\n")
    L.append("| peer | series | setting | max angle error (rad) | wall per phase (median) | real-time factor | "
             "RHS evaluations | whole run (instantiate … free) |")
    L.append("|---|---|---|---|---|---|---|---|")
    for r in rows:
        err = "—" if r["err"] != r["err"] else f"{r['err']:.1e}"
        ev = r.get("rhs_evals") or ""
        L.append(f"| {r['peer']} | {r['series']} | {r['label']} | {err} | {fmt_t(r['phase_s'])} | "
                 f"{rtf(r['phase_s'])} | {ev} | {fmt_t(r['run_s'])} |")
    L.append("")
    if "scale" in res:
        sc = res["scale"]
        L.append("## Many runs: throughput\n")
        L.append(f"Independent runs of the phase, each with its own parameter set (k_link and c_hinge scaled by "
                 f"factors in [0.5, 2]) and a fresh instance, at the equal-accuracy setting. Rust: "
                 f"`bench_master sweep` (threads in one process); dask: `bench/scale_dask.py` (a LocalCluster "
                 f"of 2 worker processes on 127.0.0.1 with fmpy, batches of runs per task).\n")
        L.extend(_throughput_rows(sc["rust"], sc["dask"], 0))
        L.append("How the cost grows: a least-squares fit of wall = runs × (fixed + per_second × simulated time) "
                 "over the 1,000-run rows (simulated time 0.09, 0.18, 0.36 s). `fixed` is what a run costs "
                 "besides integrating (instantiation, initialization, for dask the task and transfer "
                 "overhead), `per_second` what one simulated second costs. Both backends scale linearly in "
                 "the number of runs (the left figure: slope 1 in log-log), and 2 threads give "
                 f"{_speedup(sc):.2f}× one thread.\n")
        L.extend(_throughput_fit(sc["rust"], sc["dask"], 1000, T_PHASE))
        if sc.get("knee_rust"):
            L.append("KneeExo4Bar: independent runs of seed 001's co-simulation, spring_fraction in [0, 1] and "
                     "contra_extension in [0.025, 0.045] m (`bench_master knee-sweep`; dask: "
                     "`bench/scale_dask.py --model knee`), at the knee's equal-accuracy setting; the fit over "
                     "the 300-run rows (simulated time 0.375, 0.75, 1.5 s).\n")
            L.extend(_throughput_rows(sc["knee_rust"], sc.get("knee_dask", []), 1))
            L.extend(_throughput_fit(sc["knee_rust"], sc.get("knee_dask", []), 300, KNEE_T))
        L.append("\n![scaling](scaling.png)\n")
    if "knee" in res:
        L.extend(knee_markdown(res["knee"]))
    if "diffsol" in res:
        L.extend(diffsol_markdown(res["diffsol"]))
    hist = res.get("history", [])
    if hist:
        def x(v, digits=1):
            return "—" if v is None else f"{v:.{digits}f}×"

        L.append("## Earlier runs\n")
        L.append("The headline figures of the runs before this one (carried in results.json from run to run). "
                 "Runs before the C-API peer have no compiled MuJoCo figure, and their equal-harness ratios come "
                 "from the ladder's medians, not from interleaved rounds; the first two runs with it took the "
                 "rounds in batches (all of a side's runs in a row) and are marked so.\n")
        L.append("| run (UTC) | our FMU, Rust master: real-time factor | MuJoCo / ours, both compiled | "
                 "MuJoCo / ours, both Python | PythonFMU / ours, both fmpy | MuJoCo (Python) / ours (Rust) | "
                 "PythonFMU (fmpy) / ours (Rust) |")
        L.append("|---|---|---|---|---|---|---|")
        for e in hist + [dict(headline(res), started=f"{res['started']} (this run)")]:
            of = {"batches, medians": " (rounds: batches a side, ratio of medians)",
                  "medians": " (rounds: batches a side, ratio of medians)",
                  "batches, minima": " (rounds: batches a side, ratio of minima)"}.get(
                e.get("rounds_of", "batches, medians" if e.get("from_rounds") else None), "")
            L.append(f"| {e['started']}{of} | {e['ours_rust_rtf']:.0f}× | {x(e['mujoco_compiled'])} | "
                     f"{x(e['mujoco_python'], 2)} | {x(e['pythonfmu_fmpy'], 0)} | "
                     f"{x(e['mujoco_python_vs_rust'])} | {x(e['pythonfmu_fmpy_vs_rust'], 0)} |")
        L.append("")
    L.append("Reproduce: `.venv/bin/python bench/run_bench.py` (installs its peers from bench/requirements.txt "
             "on first use). The criterion benchmarks of fmu-core alone: `cargo bench -p fmu-core --bench "
             "passive_exo5` → [criterion_fmu_core.md](criterion_fmu_core.md).")
    (RESULTS / "RESULTS.md").write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
