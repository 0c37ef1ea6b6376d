"""The fmpy master of the KneeExo4Bar benchmark: seed 001's two PI loops (examples/python/knee_pi_control.py,
the same operations in the same order), reading only what the loops need.

Per communication step k: getReal(w_crank, w_torso, knee_angle); the crank and torso PI torques; setReal
(tau_crank, tau_stab); doStep(t_k, 1 ms). One run = instantiate, set up, spring_fraction and contra_extension,
initialize, 1,500 steps, terminate, free; the stepping loop (first doStep to last) is timed on its own.
`knee_angle` at the 1,501 communication points is the trajectory the error is measured on.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path

_EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "python"
if _EXAMPLES.is_dir() and str(_EXAMPLES) not in sys.path:
    sys.path.insert(0, str(_EXAMPLES))

import knee_pi_control as knee  # noqa: E402  (the constants and the desired crank profile)

T_END = knee.T_END


class FmpyKnee:
    """KneeExo4Bar.fmu extracted once; `run` instantiates a fresh slave per call."""

    def __init__(self, fmu_path: str):
        from fmpy import extract, read_model_description

        self.path = str(fmu_path)
        self.md = read_model_description(self.path)
        self.unzipdir = extract(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}

    def close(self):
        shutil.rmtree(self.unzipdir, ignore_errors=True)

    def run(self, start: dict | None = None, tolerance: float | None = knee.TOLERANCE, record: bool = True,
            n_steps: int = knee.N_STEPS, spring_fraction: float = knee.SPRING_WITH):
        """(knee_angle at every communication point, stepping time in s, whole run in s)."""
        from fmpy.fmi2 import FMU2Slave

        vr = self.vr
        t_run = time.perf_counter()
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="bench_knee")
        fmu.instantiate()
        try:
            fmu.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=n_steps * knee.H)
            fmu.setReal([vr["spring_fraction"], vr["contra_extension"]],
                        [float(spring_fraction), knee.CONTRA_EXTENSION])
            for name, value in (start or {}).items():
                ty = self.types[name]
                if ty == "Real":
                    fmu.setReal([vr[name]], [float(value)])
                elif ty == "Integer":
                    fmu.setInteger([vr[name]], [int(value)])
                elif ty == "Boolean":
                    fmu.setBoolean([vr[name]], [bool(value)])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            tc0, ts0 = fmu.getReal([vr["tau_crank_static"], vr["tau_stab_static"]])
            vr_obs = [vr["w_crank"], vr["w_torso"], vr["knee_angle"]]
            vr_tau = [vr["tau_crank"], vr["tau_stab"]]
            h = knee.H
            ic = is_ = 0.0
            traj = []
            t0 = time.perf_counter()
            for k in range(n_steps):
                t = k * h
                w_crank, w_torso, knee_angle = fmu.getReal(vr_obs)
                if record:
                    traj.append(knee_angle)
                ec = knee.desired_crank_velocity(t) - w_crank
                ic = ic + ec * h
                tc = (tc0 + knee.KP_CRANK * ec) + knee.KI_CRANK * ic
                es = 0.0 - w_torso
                is_ = is_ + es * h
                ts = (ts0 + knee.KP_TORSO * es) + knee.KI_TORSO * is_
                fmu.setReal(vr_tau, [tc, ts])
                fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            elapsed = time.perf_counter() - t0
            traj.append(fmu.getReal(vr_obs)[2])
            fmu.terminate()
        finally:
            fmu.freeInstance()
        return traj, elapsed, time.perf_counter() - t_run
