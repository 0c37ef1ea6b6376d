"""The fmpy master of the benchmark: the same loop as bench_master.rs, through fmpy's FMU2Slave.

Per communication step k: getReal(phi[1..5], dphi[1..5]); the PI + feed-forward torques; setReal(tau[1..5]);
doStep(t_k, 1 ms). One run = instantiate, set up, start values, initialize, 360 steps, terminate, free; the
stepping loop (first doStep to last) is timed on its own.
"""

from __future__ import annotations

import shutil
import time

from common import N_STEPS, H, Controller, names


class FmpySlave:
    """An FMU extracted once; `run` instantiates a fresh slave per call."""

    def __init__(self, fmu_path: str):
        from fmpy import extract, read_model_description

        self.path = str(fmu_path)
        self.md = read_model_description(self.path)
        self.unzipdir = extract(self.path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.vr_obs = [self.vr[n] for n in names("phi") + names("dphi")]
        self.vr_tau = [self.vr[n] for n in names("tau")]

    def close(self):
        shutil.rmtree(self.unzipdir, ignore_errors=True)

    def run(self, ff: dict, start: dict, tolerance: float | None = None, record: bool = True,
            n_steps: int = N_STEPS):
        """(phi at every communication point, stepping time in s, whole run in s, states after init)."""
        from fmpy.fmi2 import FMU2Slave

        t_run = time.perf_counter()
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="bench")
        fmu.instantiate()
        try:
            fmu.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=n_steps * H)
            for name, value in start.items():
                ty = self.types[name]
                if ty == "Real":
                    fmu.setReal([self.vr[name]], [float(value)])
                elif ty == "Integer":
                    fmu.setInteger([self.vr[name]], [int(value)])
                elif ty == "Boolean":
                    fmu.setBoolean([self.vr[name]], [bool(value)])
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            ctl = Controller(ff)
            vr_obs, vr_tau = self.vr_obs, self.vr_tau
            traj = []
            y = None
            t0 = time.perf_counter()
            for k in range(n_steps):
                y = fmu.getReal(vr_obs)
                if record:
                    traj.append(y[:5])
                tau = ctl.torques(k, y[5:])
                fmu.setReal(vr_tau, tau)
                fmu.doStep(currentCommunicationPoint=k * H, communicationStepSize=H)
            elapsed = time.perf_counter() - t0
            y = fmu.getReal(vr_obs)
            traj.append(y[:5])
            fmu.terminate()
        finally:
            fmu.freeInstance()
        return traj, elapsed, time.perf_counter() - t_run
