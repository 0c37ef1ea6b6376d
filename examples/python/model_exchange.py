"""A sampled-data master's step through FMI 2.0 Model Exchange: the importer's own integrator (CVODE, the one
fmpy ships) advances an FMU instantiated for Model Exchange from one communication point to the next,
stopping at the FMU's time events and at the zero crossings of its event indicators.

A controller that samples its plant every h seconds (the PI loops of pi_control.py and knee_pi_control.py)
uses it in place of fmi2DoStep:

    stepper = ModelExchangeStepper(fmu, md, t0, relative_tolerance)   # after fmi2ExitInitializationMode
    for k in ...:
        fmu.setReal(inputs, u)        # new inputs at t_k
        stepper.inputs_changed()      # they jump: CVODE restarts from t_k
        stepper.do_step(t_k, h)       # integrate to t_k + h

The algorithm is FMI 2.0.4's (section 3.2.3): after initialization an event iteration (fmi2NewDiscreteStates
until no new discrete states are needed) and fmi2EnterContinuousTimeMode; then CVODE steps, and after each
step fmi2CompletedIntegratorStep. At a state event (an event indicator changed sign), a time event
(nextEventTime reached) or a step event, fmi2EnterEventMode, the event iteration, fmi2EnterContinuousTimeMode
and a restart of CVODE from the event's state. CVODE's absolute tolerances are the relative tolerance times the
FMU's nominal values of its states (fmpy's rule).
"""

from __future__ import annotations

import math


class _NoInput:
    """fmpy's CVODE wrapper applies its input object in the root function; the master sets inputs itself."""

    def apply(self, time: float) -> None:
        pass


class ModelExchangeStepper:
    """Integrates a Model Exchange instance (fmpy's FMU2Model, initialized and in Event Mode) between
    communication points with CVODE, handling time, state and step events."""

    def __init__(self, fmu, model_description, start_time: float, relative_tolerance: float,
                 max_steps: int = 100_000):
        from fmpy.sundials import CVodeSolver

        self.fmu = fmu
        self.time = start_time
        self.state_events = 0
        self.time_events = 0
        self.next_time_event = self._event_iteration()
        fmu.enterContinuousTimeMode()
        self.solver = CVodeSolver(
            nx=model_description.numberOfContinuousStates,
            nz=model_description.numberOfEventIndicators,
            get_x=fmu.getContinuousStates,
            set_x=fmu.setContinuousStates,
            get_dx=fmu.getDerivatives,
            get_z=fmu.getEventIndicators,
            get_nominals=fmu.getNominalsOfContinuousStates,
            set_time=fmu.setTime,
            input=_NoInput(),
            startTime=start_time,
            relativeTolerance=relative_tolerance,
            maxNumSteps=max_steps,
        )

    def _event_iteration(self) -> float:
        """fmi2NewDiscreteStates until the FMU needs no further iteration; the next time event (inf if none)."""
        while True:
            needed, terminate, _, _, defined, next_time = self.fmu.newDiscreteStates()
            if terminate:
                raise RuntimeError(f"the FMU asked to terminate at t = {self.time}")
            if not needed:
                return next_time if defined else math.inf

    def _handle_event(self) -> None:
        self.fmu.enterEventMode()
        self.next_time_event = self._event_iteration()
        self.fmu.enterContinuousTimeMode()
        self.solver.reset(self.time)

    def inputs_changed(self) -> None:
        """The master set new inputs at the current time: restart CVODE, whose history saw the old ones."""
        self.solver.reset(self.time)

    def do_step(self, t: float, h: float) -> None:
        """Integrates from t (the current time) to t + h."""
        if abs(t - self.time) > 1e-9 * max(1.0, abs(t)):
            raise ValueError(f"do_step from {t}, but the instance is at {self.time}")
        t_end = t + h
        while self.time < t_end:
            t_stop = min(t_end, self.next_time_event)
            state_event, _, t_reached = self.solver.step(self.time, t_stop)
            self.time = t_reached
            self.fmu.setTime(t_reached)
            step_event, terminate = self.fmu.completedIntegratorStep()
            if terminate:
                raise RuntimeError(f"the FMU asked to terminate at t = {self.time}")
            time_event = self.time >= self.next_time_event - 1e-12 * max(1.0, abs(self.time))
            if state_event or time_event or step_event:
                self.state_events += int(state_event)
                self.time_events += int(time_event)
                self._handle_event()
            if abs(self.time - t_end) <= 1e-12 * max(1.0, abs(t_end)):
                self.time = t_end
