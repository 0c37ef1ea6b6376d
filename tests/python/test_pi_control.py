"""The fmpy co-simulation master of examples/python/pi_control.py: velocity-PI + feed-forward control of
PassiveExo5.fmu along the reference single-support motion (docs/MODEL.md §1), and its agreement with the Rust
master (examples/examples/pi_control.rs).

Run from the repository root:  .venv/bin/python -m pytest tests/python/test_pi_control.py

The FMU comes from the session fixture `fmu_path` of conftest.py when there is one; otherwise this module
builds it itself with `cargo run --release -q -p fmu-export -- build --out <tmpdir>`.
The limits are the documented ones of pi_control.py (RMS_LIMIT_DEG, torque_bounds, FEEDBACK_BOUND,
OFF_MIN_ERROR_DEG, ENERGY_REL_LIMIT), except the largest tracking error, which is the README's figure
(MAX_ERROR_DEG below), and the agreement of the two masters, which is bit for bit (the README's
"identical trajectories").
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(REPO / "examples" / "python"))

import pi_control as pc  # noqa: E402

RUST_EXAMPLE = REPO / "examples" / "examples" / "pi_control.rs"
#: The README: "both track the reference within 0.7° at every hinge". Observed max |phi - phi_ref|
#: (deg): 0.268, 0.215, 0.462, 0.618, 0.417 (the swing knee is the largest). The integrator's error
#: at tolerance 1e-6 is about 1e-5 deg, so the figure moves only when the model, the reference, the
#: feed-forward or the controller do, and then the README's figure must be checked again.
MAX_ERROR_DEG = 0.7
COMPARED = ["phi", "xi", "dphi", "dxi", "tau"]


@pytest.fixture(scope="module")
def fmu(request, tmp_path_factory) -> Path:
    """PassiveExo5.fmu: conftest's `fmu_path` if it exists, else built here."""
    try:
        return Path(request.getfixturevalue("fmu_path"))
    except pytest.FixtureLookupError:
        pass
    out = tmp_path_factory.mktemp("fmu_pi")
    r = subprocess.run(["cargo", "run", "--release", "-q", "-p", "fmu-export", "--", "build", "--out", str(out)],
                       cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, f"building the FMU failed:\n{r.stdout}\n{r.stderr}"
    path = out / "PassiveExo5.fmu"
    assert path.is_file(), f"fmu-export did not write {path}:\n{r.stdout}"
    return path


@pytest.fixture(scope="module")
def table():
    return pc.load_feedforward(pc.DEFAULT_FEEDFORWARD)


@pytest.fixture(scope="module")
def result_on(fmu):
    return pc.run(fmu, controller_on=True)


@pytest.fixture(scope="module")
def result_off(fmu):
    return pc.run(fmu, controller_on=False)


def _n(base):
    return [f"{base}[{i}]" for i in range(1, 6)]


# ----------------------------------------------------------------------------------------------------------


def test_record_layout(result_on, table):
    r = result_on
    assert r.dtype.names[0] == "time"
    for n in _n("phi") + _n("xi") + _n("dphi") + _n("dxi") + _n("tau") + _n("phi_ref") + [
            "E_kin", "E_pot", "E_total", "W_in", "W_diss"]:
        assert n in r.dtype.names, n
    assert len(r) == pc.N_STEPS + 1
    np.testing.assert_array_equal(r["time"], np.arange(pc.N_STEPS + 1) * pc.H)
    for n in _n("phi_ref") + _n("dphi_ref") + _n("tau_ff"):
        np.testing.assert_array_equal(r[n], table[n], err_msg=n)


def test_start_state(result_on, table):
    """Start on the reference, link springs in static equilibrium (stance shin about 19 mm compressed)."""
    r0 = result_on[0]
    for i in range(1, 6):
        assert r0[f"phi[{i}]"] == table[f"phi_ref[{i}]"][0]
        assert r0[f"dphi[{i}]"] == table[f"dphi_ref[{i}]"][0]
        assert r0[f"dxi[{i}]"] == 0.0
        assert abs(r0[f"xi[{i}]"] - table[f"xi_eq[{i}]"][0]) < 1e-9, i
    shin = pc.XI_REST[0] - r0["xi[1]"]
    assert 0.015 < shin < 0.023, f"stance shin compression {shin * 1e3:.1f} mm, docs/MODEL.md says 18.8 mm"


def test_tracking(result_on):
    rms, mx = pc.tracking_errors(result_on)
    report = ", ".join(f"{pc.HINGE_NAMES[i]}: RMS {rms[i]:.3f} max {mx[i]:.3f}" for i in range(5))
    bad = [pc.HINGE_NAMES[i] for i in range(5) if not (rms[i] < pc.RMS_LIMIT_DEG and mx[i] < MAX_ERROR_DEG)]
    assert not bad, f"tracking fails at {bad} (deg; limits RMS {pc.RMS_LIMIT_DEG}, max {MAX_ERROR_DEG}): {report}"


def test_velocity_tracking(result_on):
    """The controlled quantity itself: velocity errors stay small against the reference speeds."""
    for i in range(1, 6):
        e = result_on[f"dphi[{i}]"] - result_on[f"dphi_ref[{i}]"]
        scale = np.max(np.abs(result_on[f"dphi_ref[{i}]"]))
        assert np.max(np.abs(e)) < 0.1 * scale, (i, np.max(np.abs(e)), scale)


def test_torques_finite_and_bounded(result_on, table):
    bounds = pc.torque_bounds(table)
    fb = pc.feedback_share(result_on)
    for i in range(5):
        tau = result_on[f"tau[{i + 1}]"]
        assert np.all(np.isfinite(tau)), i + 1
        assert np.max(np.abs(tau)) <= bounds[i], (
            f"tau[{i + 1}] ({pc.HINGE_NAMES[i]}) reaches {np.max(np.abs(tau)):.1f} N.m > {bounds[i]:.1f} N.m")
        assert fb[i] <= pc.FEEDBACK_BOUND[i], (
            f"feedback share of tau[{i + 1}] ({pc.HINGE_NAMES[i]}) {fb[i]:.2f} N.m > {pc.FEEDBACK_BOUND[i]} N.m")
    # row 360 repeats the last applied torque
    for n in _n("tau"):
        assert result_on[n][-1] == result_on[n][-2]


def test_the_gains_are_the_readme_ones():
    """README: "Gains Kp = (120, 75, 20, 6, 35) N·m·s/rad, Ki = 10 Kp" (the Rust master's are the
    same: test_rust_master_agrees compares the records bit for bit)."""
    assert pc.KP == (120.0, 75.0, 20.0, 6.0, 35.0)
    assert pc.KI == tuple(10.0 * k for k in pc.KP)


def test_controller_implementation(result_on):
    """Recompute the torques from the recorded velocities with the documented formula, bit for bit."""
    r = result_on
    integ = [0.0] * 5
    for k in range(pc.N_STEPS):
        for i in range(5):
            e = r[f"dphi_ref[{i + 1}]"][k] - r[f"dphi[{i + 1}]"][k]
            integ[i] = integ[i] + e * pc.H
            tau = (r[f"tau_ff[{i + 1}]"][k] + pc.KP[i] * e) + pc.KI[i] * integ[i]
            assert tau == r[f"tau[{i + 1}]"][k], (k, i + 1)


def test_controller_off_diverges(result_off, table):
    _, mx = pc.tracking_errors(result_off)
    assert np.max(mx) > pc.OFF_MIN_ERROR_DEG, f"without feedback the max error is only {mx} deg"
    for i in range(1, 6):
        assert np.all(result_off[f"tau[{i}]"] == table[f"tau_ff[{i}]"][0])


@pytest.mark.parametrize("which", ["on", "off"])
def test_energy_balance(which, result_on, result_off):
    r = result_on if which == "on" else result_off
    res = pc.energy_residual(r)
    scale = pc.energy_scale(r)
    assert scale > 10.0
    assert np.max(np.abs(res)) < pc.ENERGY_REL_LIMIT * scale, (
        f"max |E_total - E_total(0) - (W_in - W_diss)| = {np.max(np.abs(res)):.3e} J, "
        f"energy scale {scale:.1f} J")


def test_csv_round_trip(result_on, tmp_path):
    p = pc.write_csv(result_on, tmp_path / pc.CSV_NAME)
    first = p.read_text().splitlines()[0]
    assert first.startswith('"time","phi[1]"'), first  # fmpy's conventions: quoted header, time first
    back = pc.read_csv(p)
    assert back.dtype.names == result_on.dtype.names
    for n in result_on.dtype.names:
        np.testing.assert_array_equal(back[n], result_on[n], err_msg=n)


def test_figures_and_animation(result_on, tmp_path):
    paths = pc.plot(result_on, tmp_path)
    paths.append(pc.frames_png(result_on, tmp_path / "frames.png"))
    gif = pc.animate(result_on, tmp_path / "anim.gif", frame_png=tmp_path / "mid.png")
    for p in paths + [gif, tmp_path / "mid.png"]:
        assert p.is_file() and p.stat().st_size > 10_000, p
    assert gif.stat().st_size < 3_000_000, f"GIF {gif.stat().st_size} bytes"
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames >= 50


def test_drawing_kinematics_match_fmu(result_on):
    """pi_control.posture (used for the reference ghost) reproduces the FMU's drawing outputs."""
    for k in (0, 123, 360):
        row = result_on[k]
        p = pc.posture([row[f"phi[{i}]"] for i in range(1, 6)], [row[f"xi[{i}]"] for i in range(1, 6)])
        for i in range(1, 7):
            assert abs(p["A"][i - 1][0] - row[f"A_x[{i}]"]) < 1e-12
            assert abs(p["A"][i - 1][1] - row[f"A_y[{i}]"]) < 1e-12
        for i in range(1, 6):
            assert abs(p["B"][i - 1][1] - row[f"B_y[{i}]"]) < 1e-12
            assert abs(p["C"][i - 1][0] - row[f"C_x[{i}]"]) < 1e-12
    # the figure: stance ankle at the origin, torso upright, hip above the stance foot region
    r = result_on
    assert np.all(r["A_x[1]"] == 0.0) and np.all(r["A_y[1]"] == 0.0)
    torso = np.degrees(np.arctan2(r["A_y[6]"] - r["A_y[3]"], r["A_x[6]"] - r["A_x[3]"]))
    assert np.max(np.abs(torso - 90.0)) < 3.0
    assert r["A_x[5]"][-1] > r["A_x[5]"][0] + 0.8  # the swing ankle moves forward


# ----------------------------------------------------------------------------------------------------------
# the Rust master


@pytest.mark.parametrize("which", ["on", "off"])
def test_rust_master_agrees(which, fmu, result_on, result_off, tmp_path):
    """The Rust master (cargo example pi_control) and this fmpy master give the same record bit for
    bit: both perform the same floating-point operations in the same order (pi_control.py's
    docstring) on a deterministic FMU, and the Rust CSV prints every double so that it reads back
    exactly. The README states it ("identical trajectories"); the largest difference is reported.

    Any failure to build or run the Rust master fails this test.
    """
    assert RUST_EXAMPLE.is_file(), f"the Rust master {RUST_EXAMPLE} is missing"
    out = tmp_path / f"passive_exo5_pi_rust_{which}.csv"
    cmd = ["cargo", "run", "--release", "-q", "-p", "exo-examples", "--example", "pi_control", "--",
           "--fmu", str(fmu), "--out", str(out)]
    if which == "off":
        cmd.append("--controller-off")
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, f"the Rust master failed ({' '.join(cmd)}):\n{r.stdout}\n{r.stderr}"
    assert out.is_file(), f"the Rust master did not write {out}:\n{r.stdout}\n{r.stderr}"
    rust = pc.read_csv(out)
    py = result_on if which == "on" else result_off
    assert rust.dtype.names[0] == "time", rust.dtype.names[:3]
    assert len(rust) == len(py), f"{len(rust)} rows from Rust, {len(py)} from fmpy"
    missing = [n for base in COMPARED for n in _n(base) if n not in rust.dtype.names]
    assert not missing, f"the Rust CSV lacks the columns {missing}"
    unknown = [n for n in rust.dtype.names if n not in py.dtype.names]
    assert not unknown, f"the Rust CSV has columns the fmpy master does not record: {unknown}"
    differ = []
    for n in rust.dtype.names:  # every column the Rust master writes, time included
        if not np.array_equal(rust[n], py[n]):
            d = np.abs(rust[n] - py[n])
            k = int(np.argmax(np.nan_to_num(d, nan=np.inf)))
            differ.append((float(d[k]), n, k))
    differ.sort(reverse=True)
    assert not differ, (
        f"Rust and fmpy masters differ in {len(differ)} of {len(rust.dtype.names)} columns; the most "
        f"by {differ[0][0]:.3e} in {differ[0][1]} at row {differ[0][2]} (t = {differ[0][2] * pc.H:.3f} s); "
        f"next: {differ[1:4]}")


# ----------------------------------------------------------------------------------------------------------
# accuracy of the integrators on this phase at the default tolerance (README and DESIGN.md figures)

#: solver -> (max angle error as the README / DESIGN.md write it, accepted internal steps or None) at
#: the default tolerance, rtol 1e-6 with each state's absolute tolerance rtol × its nominal, against
#: Dormand-Prince 5(4) at rtol = atol = 1e-13 (bench/results/RESULTS.md's accuracy). Observed:
#: 5.95e-8 rad in 679 steps (Kutta-Nystrom 3(2)), 1.76e-7 rad in 680 (Runge-Kutta-Nystrom 3(2)),
#: 3.18e-7 rad in 680 (Bogacki-Shampine 3(2)), 5.93e-8 rad (auto).
ACCURACY = {5: ("6.0e-8", 679), 4: ("1.8e-7", 680), 2: ("3.2e-7", 680), 0: ("5.9e-8", None)}


def _bench_phase(fmu, tmp_path, solver, tol, atol=None):
    """(phi at the 361 communication points, integrator statistics) of the bench's Rust master
    (examples/examples/bench_master.rs: this controller, the FMU's logged statistics), with the
    tolerance `tol` and `solver_atol` = `atol` (None: the FMU's default)."""
    import json

    traj = tmp_path / f"traj_{solver}_{tol:g}.csv"
    cmd = ["cargo", "run", "--release", "-q", "-p", "exo-examples", "--example", "bench_master", "--",
           "phase", "--fmu", str(fmu), "--solver", str(solver), "--rtol", repr(tol),
           "--reps", "1", "--traj", str(traj), "--stats"] + ([] if atol is None else ["--atol", repr(atol)])
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, f"{' '.join(cmd)} failed:\n{r.stdout}\n{r.stderr[-4000:]}"
    out = json.loads(r.stdout.strip().splitlines()[-1])
    phi = np.loadtxt(traj, delimiter=",", skiprows=1)
    assert phi.shape == (pc.N_STEPS + 1, 6), phi.shape
    return phi[:, 1:], out["stats"]


@pytest.fixture(scope="module")
def accurate_phase(fmu, tmp_path_factory):
    return _bench_phase(fmu, tmp_path_factory.mktemp("accurate"), 1, 1e-13, atol=1e-13)[0]


@pytest.mark.parametrize("solver", sorted(ACCURACY))
def test_accuracy_at_the_default_tolerance_is_the_documented_figure(solver, fmu, accurate_phase, tmp_path):
    text, steps = ACCURACY[solver]
    phi, stats = _bench_phase(fmu, tmp_path, solver, 1e-6)
    err = float(np.max(np.abs(phi - accurate_phase)))
    half = 0.05 * 10.0 ** int(text.partition("e")[2])  # the rounding of the figure's last digit
    assert abs(err - float(text)) <= half, f"solver {solver}: max angle error {err:.3e} rad, documented {text}"
    if steps is not None:
        assert stats["accepted"] == steps, f"solver {solver}: {stats}"
