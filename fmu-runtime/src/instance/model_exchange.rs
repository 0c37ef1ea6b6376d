//! The Model Exchange functions (FMI 2.0.4, chapter 3): the importer integrates the continuous
//! states x, setting the time and x and reading ẋ and the event indicators; the FMU evaluates.
//!
//! The state vector is the one `<Derivatives>` declares, in its order: every model integrates
//! x = (q, q̇, W_in, W_diss, quadratures), and the derivative variables are q̇, q̈, the powers
//! P_in, P_diss and the quadratures' rates. A model's discrete states (`Model::DISCRETE`, the
//! last entries of the driver's x: a counter, the time of the last impact, a contact mode) are
//! not among them: they are outputs whose values the instance keeps in its value array. In
//! Event Mode, fmi2NewDiscreteStates applies the model's pending events to that array
//! (`Simulation::update_discrete_states`: the event maps until none is pending, a fixed point
//! the driver iterates to itself, so newDiscreteStatesNeeded is always false); the maps may
//! change continuous states too (the velocity at an impact), which valuesOfContinuousStatesChanged
//! then says. A model without discrete states has no pending event: an event (a zero crossing
//! of an indicator, a time event) changes nothing but lets the importer restart its
//! integration where the right-hand side switches. The importer finds state events through the
//! indicators; fmi2CompletedIntegratorStep never asks for one.

use fmi::{fmi2EventInfo, fmi2False, fmi2True, Status};
use fmu_registry::LogCategory;

use super::{FmiResult, Instance, Refusal};
use crate::state::MachineState;

impl Instance {
    /// The number of continuous states.
    pub fn continuous_state_count(&self) -> usize {
        self.continuous_states.len()
    }

    /// The number of event indicators.
    pub fn event_indicator_count(&self) -> usize {
        self.sim.event_indicator_count()
    }

    /// Refuses an array length that differs from the model's count of `what`.
    fn check_len(&self, fname: &str, what: &str, n: usize, expected: usize) -> FmiResult {
        if n == expected {
            return Ok(());
        }
        Err(Refusal::error(format!(
            "{fname}: {n} {what} passed, but the model {} has {expected} (see modelDescription.xml: {})",
            self.info.name,
            if what == "event indicators" {
                "numberOfEventIndicators, or in FMI 3.0 its EventIndicator elements"
            } else {
                "the <Derivatives> of <ModelStructure>"
            }
        )))
    }

    /// fmi2SetTime: the time of the next evaluations. Any finite time is accepted: an importer
    /// may go back within a step it rejected or while it locates an event.
    pub fn set_time(&mut self, t: f64) -> FmiResult {
        if !t.is_finite() {
            return Err(Refusal::error(format!(
                "fmi2SetTime: time {t} is not finite"
            )));
        }
        self.time = t;
        self.sim.set_time(t);
        self.outputs_valid = false;
        Ok(())
    }

    /// fmi2SetContinuousStates: all states at once, all finite, or none is set.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> FmiResult {
        const F: &str = "fmi2SetContinuousStates";
        self.check_len(F, "states", x.len(), self.continuous_states.len())?;
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            let name = &self.info.variables[self.continuous_states[k].0 as usize].name;
            return Err(Refusal::error(format!(
                "{F}: refusing {} for state {k} ({name}): values must be finite",
                x[k]
            )));
        }
        for (&(state, _), &v) in self.continuous_states.iter().zip(x) {
            self.values[state as usize] = v;
        }
        self.outputs_valid = false;
        Ok(())
    }

    /// fmi2GetContinuousStates.
    pub fn get_continuous_states(&self, out: &mut [f64]) -> FmiResult {
        self.check_len(
            "fmi2GetContinuousStates",
            "states",
            out.len(),
            self.continuous_states.len(),
        )?;
        for (o, &(state, _)) in out.iter_mut().zip(&self.continuous_states) {
            *o = self.values[state as usize];
        }
        Ok(())
    }

    /// fmi2GetNominalsOfContinuousStates: each state's declared nominal value (1 where none is
    /// declared), the typical magnitude an importer scales its absolute tolerance with.
    pub fn get_nominals(&self, out: &mut [f64]) -> FmiResult {
        self.check_len(
            "fmi2GetNominalsOfContinuousStates",
            "states",
            out.len(),
            self.continuous_states.len(),
        )?;
        for (o, &(state, _)) in out.iter_mut().zip(&self.continuous_states) {
            *o = self.info.variables[state as usize].nominal.unwrap_or(1.0);
        }
        Ok(())
    }

    /// fmi2GetDerivatives: ẋ at the current time, states and inputs. A state at which the
    /// model cannot be evaluated (a singular mass matrix, say) is fmi2Discard, so that the
    /// importer retries with a smaller step (FMI 2.0.4, section 2.1.3).
    pub fn get_derivatives(&mut self, out: &mut [f64]) -> FmiResult {
        const F: &str = "fmi2GetDerivatives";
        self.check_len(F, "derivatives", out.len(), self.continuous_states.len())?;
        self.parameters_before_init_end(F)?;
        self.sim
            .derivatives(&self.values, &mut self.scratch)
            .map_err(|e| Refusal::discard(format!("{F} at t = {} s: {e}", self.time)))?;
        for (o, &(state, _)) in out.iter_mut().zip(&self.continuous_states) {
            *o = self.scratch[state as usize];
        }
        Ok(())
    }

    /// fmi2GetEventIndicators.
    pub fn get_event_indicators(&mut self, out: &mut [f64]) -> FmiResult {
        const F: &str = "fmi2GetEventIndicators";
        self.check_len(
            F,
            "event indicators",
            out.len(),
            self.sim.event_indicator_count(),
        )?;
        if out.is_empty() {
            return Ok(());
        }
        self.parameters_before_init_end(F)?;
        self.sim
            .event_indicators(&self.values, out)
            .map_err(|e| Refusal::discard(format!("{F} at t = {} s: {e}", self.time)))
    }

    /// Before the end of initialization the parameters may have changed since the last
    /// evaluation: the model is rebuilt from them first.
    pub(super) fn parameters_before_init_end(&mut self, fname: &str) -> FmiResult {
        if matches!(
            self.state,
            MachineState::Instantiated | MachineState::InitializationMode
        ) {
            self.sim
                .load_parameters(&self.values)
                .map_err(|e| Refusal::error(format!("{fname}: {e}")))?;
        }
        Ok(())
    }

    /// fmi2EnterEventMode.
    pub fn enter_event_mode(&mut self) -> FmiResult {
        self.state = MachineState::EventMode;
        Ok(())
    }

    /// fmi2NewDiscreteStates (and fmi3UpdateDiscreteStates): applies the model's pending events
    /// at the current time to the value array ([`fmu_core::sim::Simulation::update_discrete_states`],
    /// which iterates to the fixed point itself, so no further iteration is needed). An event map
    /// may change continuous states (the velocity at an impact), so their values are reported
    /// changed whenever an event was applied. The update works on a copy: a model error is
    /// fmi2Error with the reason logged, and leaves every value as it was. Also reports the next
    /// time event, if the model has one after the current time.
    pub fn new_discrete_states(&mut self, info: &mut fmi2EventInfo) -> FmiResult {
        const F: &str = "fmi2NewDiscreteStates";
        self.scratch.copy_from_slice(&self.values);
        let update = self
            .sim
            .update_discrete_states(&mut self.scratch)
            .map_err(|e| Refusal::error(format!("{F} at t = {} s: {e}", self.time)))?;
        if update.events > 0 {
            self.values.copy_from_slice(&self.scratch);
            // The driver computed the outputs of the new state into the copy; they are marked
            // stale all the same, so that the next get recomputes them from the values.
            self.outputs_valid = false;
            self.log(
                Status::Ok,
                LogCategory::Solver,
                &format!(
                    "{F}: {} event{} applied at t = {} s{}",
                    update.events,
                    if update.events == 1 { "" } else { "s" },
                    self.time,
                    if update.terminate {
                        "; the model asks to terminate the simulation"
                    } else {
                        ""
                    }
                ),
            );
        }
        let next = self.sim.next_time_event(self.time);
        let flag = |b: bool| if b { fmi2True } else { fmi2False };
        info.newDiscreteStatesNeeded = fmi2False;
        info.terminateSimulation = flag(update.terminate);
        info.nominalsOfContinuousStatesChanged = fmi2False;
        info.valuesOfContinuousStatesChanged = flag(update.events > 0);
        info.nextEventTimeDefined = flag(next.is_some());
        info.nextEventTime = next.unwrap_or(0.0);
        if let Some(t) = next {
            self.log(
                Status::Ok,
                LogCategory::Solver,
                &format!("event at t = {} s; next time event at t = {t} s", self.time),
            );
        }
        Ok(())
    }

    /// fmi2EnterContinuousTimeMode.
    pub fn enter_continuous_time_mode(&mut self) -> FmiResult {
        self.state = MachineState::ContinuousTimeMode;
        Ok(())
    }

    /// fmi2CompletedIntegratorStep: the models need no step events and never ask to stop.
    /// Returns (enterEventMode, terminateSimulation).
    pub fn completed_integrator_step(&mut self) -> (bool, bool) {
        (false, false)
    }
}
