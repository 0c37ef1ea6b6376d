//! What FMI 3.0 asks of an instance beyond FMI 2.0's calls: the variables its description adds
//! after the table's (`time`, and the event indicators as variables), and the dependencies of a
//! variable (fmi3GetVariableDependencies).

use fmu_core::sim::{Role, VarType};

use super::{FmiResult, Instance, Refusal};

impl Instance {
    /// The value reference of FMI 3.0's `time`: the first after the table's. The event
    /// indicators follow it.
    fn time_vr(&self) -> u32 {
        self.info.variables.len() as u32
    }

    /// fmi3GetFloat64: the table's Real variables as fmi2GetReal reads them, and `time` and the
    /// event indicators `event_indicator[k]` the FMI 3.0 description adds after them. Every
    /// value reference is checked before anything is written.
    pub fn get_float64(&mut self, vrs: &[u32], out: &mut [f64]) -> FmiResult {
        const F: &str = "fmi3GetFloat64";
        let t = self.time_vr();
        if vrs.iter().all(|&vr| vr < t) {
            return self.get_values(vrs, VarType::Real, F, |k, x| out[k] = x);
        }
        let nz = self.sim.event_indicator_count() as u32;
        for &vr in vrs {
            if vr < t {
                self.variable(vr, VarType::Real, F)?;
            } else if vr > t + nz {
                return Err(Refusal::error(format!(
                    "{F}: unknown value reference {vr} (the model {} has value references 0..{})",
                    self.info.name,
                    t + nz
                )));
            }
        }
        let table: Vec<u32> = vrs.iter().copied().filter(|&vr| vr < t).collect();
        let mut values = vec![0.0; table.len()];
        self.get_values(&table, VarType::Real, F, |k, x| values[k] = x)?;
        let mut z = vec![0.0; nz as usize];
        if vrs.iter().any(|&vr| vr > t) {
            self.parameters_before_init_end(F)?;
            self.sim
                .event_indicators(&self.values, &mut z)
                .map_err(|e| Refusal::discard(format!("{F} at t = {} s: {e}", self.time)))?;
        }
        let mut next = values.into_iter();
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = if vr < t {
                next.next().unwrap_or(f64::NAN)
            } else if vr == t {
                self.time
            } else {
                z[(vr - t - 1) as usize]
            };
        }
        Ok(())
    }

    /// The knowns the variable `vr` depends on directly (fmi3GetVariableDependencies), as the
    /// description's ModelStructure says: an output or a state derivative on the states and
    /// inputs it is declared with, a state on itself, an event indicator on every continuous
    /// state and input.
    pub fn variable_dependencies(&self, vr: u32, fname: &str) -> FmiResult<Vec<u32>> {
        let t = self.time_vr();
        let nz = self.sim.event_indicator_count() as u32;
        if vr > t && vr <= t + nz {
            let mut all: Vec<u32> = self.continuous_states.iter().map(|(s, _)| *s).collect();
            all.extend(
                self.info
                    .variables
                    .iter()
                    .filter(|v| v.role == Role::Input)
                    .map(|v| v.vr),
            );
            return Ok(all);
        }
        let v = self.info.variables.get(vr as usize).ok_or_else(|| {
            Refusal::error(format!(
                "{fname}: value reference {vr} is not a variable with dependencies (the model {} has value references 0..{}; {t} is time, an independent variable)",
                self.info.name,
                t + nz
            ))
        })?;
        match &v.role {
            Role::Output { depends_on, .. } => Ok(depends_on.clone()),
            Role::State { .. } => Ok(vec![vr]),
            Role::Parameter | Role::Input => Err(Refusal::error(format!(
                "{fname}: {} is a known (a parameter or an input), not an unknown with dependencies",
                v.name
            ))),
        }
    }
}
