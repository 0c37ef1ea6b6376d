//! The calculated outputs: computed lazily after a set or a step, the inputs where the last
//! step's ramp has brought them, and the output and directional derivatives.

use fmu_core::sim::{Role, VarType};

use super::values::Class;
use super::{FmiResult, Instance, Refusal};
use crate::state::MachineState;

impl Instance {
    /// changed since the last computation.
    pub(super) fn refresh_outputs(&mut self) -> FmiResult {
        if self.outputs_valid {
            return Ok(());
        }
        if self.outputs_after_step {
            return match self.sim.step_outputs(&mut self.values) {
                Ok(()) => {
                    self.outputs_valid = true;
                    Ok(())
                }
                Err(e) => Err(Refusal::error(format!(
                    "cannot compute the outputs at t = {}: {e}",
                    self.time
                ))),
            };
        }
        // Parameters are fixed after initialization; before, they may have changed.
        let before_init_end = matches!(
            self.state,
            MachineState::Instantiated | MachineState::InitializationMode
        );
        let r = if before_init_end {
            self.sim.load_parameters(&self.values)
        } else {
            Ok(())
        }
        .and_then(|_| {
            if !self.fill_now() {
                return self.sim.compute_outputs(&mut self.values);
            }
            // A restored state whose step ramped the inputs: the outputs of the inputs now.
            self.sim.compute_outputs(&mut self.now)?;
            for ((v, n), s) in self.values.iter_mut().zip(&self.now).zip(&self.slots) {
                if s.class == Class::Output {
                    *v = *n;
                }
            }
            Ok(())
        });
        match r {
            Ok(()) => {
                self.outputs_valid = true;
                Ok(())
            }
            Err(e) => Err(Refusal::error(format!(
                "cannot compute the outputs from the current parameters and start values: {e}"
            ))),
        }
    }

    /// Computes outputs left for later (lazy), so that a snapshot carries them; a failure
    /// leaves them marked as not computed.
    pub(super) fn settle_outputs(&mut self) {
        if !self.outputs_valid && self.outputs_after_step {
            let _ = self.refresh_outputs();
        }
    }

    /// Writes the values at the current time into `now` and returns true when the last step's
    /// ramp still applies (the inputs are then where it brought them); false when `values`
    /// holds them as they are.
    fn fill_now(&mut self) -> bool {
        let Some(t0) = self.ramp_from else {
            return false;
        };
        let dt = self.time - t0;
        self.now.copy_from_slice(&self.values);
        for ((x, s), d) in self.now.iter_mut().zip(&self.slots).zip(&self.input_derivs) {
            if s.class == Class::Input {
                // The form of the models' input signals, u0 + du·(t − t0), so the same bits.
                *x += d * dt;
            }
        }
        true
    }

    /// fmi2GetRealOutputDerivatives (order 1).
    pub fn get_real_output_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> FmiResult {
        const F: &str = "fmi2GetRealOutputDerivatives";
        for (&vr, &order) in vrs.iter().zip(orders) {
            let v = self.variable(vr, VarType::Real, F)?;
            if !matches!(v.role, Role::Output { .. } | Role::State { .. }) {
                return Err(Refusal::error(format!("{F}: {} is not an output", v.name)));
            }
            if order != 1 {
                return Err(Refusal::error(format!(
                    "{F}: derivative order {order} for {}: maxOutputDerivativeOrder is 1",
                    v.name
                )));
            }
        }
        let values = if self.fill_now() {
            &self.now
        } else {
            &self.values
        };
        self.sim
            .output_derivatives(values, &self.input_derivs, &mut self.scratch)
            .map_err(|e| Refusal::error(format!("{F}: {e}")))?;
        for (i, &vr) in vrs.iter().enumerate() {
            out[i] = self.scratch[vr as usize];
        }
        Ok(())
    }

    /// fmi2GetDirectionalDerivative: Σ_j ∂unknown_i/∂known_j · dv_j of the output function
    /// (outputs and state derivatives as functions of the states and inputs at the current
    /// instant), by the fourth-order central difference
    /// (8 [y(+ε) − y(−ε)] − [y(+2ε) − y(−2ε)]) / 12ε along dv: its truncation error is O(ε⁴), so
    /// with ε = 1e-4 of the knowns' scale the result is accurate to about 1e-10 relative where the
    /// model is smooth (across a contact onset of KneeExo4Bar no difference quotient is).
    pub fn get_directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        dv: &[f64],
        out: &mut [f64],
    ) -> FmiResult {
        const F: &str = "fmi2GetDirectionalDerivative";
        for &vr in unknowns {
            let v = self.variable(vr, VarType::Real, F)?;
            if !matches!(v.role, Role::Output { .. } | Role::State { .. }) {
                return Err(Refusal::error(format!(
                    "{F}: unknown {} is not an output or state",
                    v.name
                )));
            }
        }
        for (&vr, &d) in knowns.iter().zip(dv) {
            let v = self.variable(vr, VarType::Real, F)?;
            if !matches!(v.role, Role::Input | Role::State { .. }) {
                return Err(Refusal::error(format!(
                    "{F}: known {} is not an input or state",
                    v.name
                )));
            }
            if !d.is_finite() {
                return Err(Refusal::error(format!(
                    "{F}: seed {d} for {} is not finite",
                    v.name
                )));
            }
        }
        self.sim
            .load_parameters(&self.values)
            .map_err(|e| Refusal::error(format!("{F}: {e}")))?;
        let norm = dv.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        if norm == 0.0 {
            out.iter_mut().for_each(|o| *o = 0.0);
            return Ok(());
        }
        // The outputs at the current time: with the inputs where a ramp has brought them.
        let ramp = self.fill_now();
        let base = if ramp { &self.now } else { &self.values };
        let scale = knowns
            .iter()
            .fold(1.0f64, |a, &vr| a.max(base[vr as usize].abs()));
        let eps = 1e-4 * scale / norm;
        // The sum of weight · y(base + h·dv) over h = ±ε, ±2ε, kept in scratch2 (indexed by
        // value reference) so that the importer's array is written only once it is complete.
        self.scratch2.fill(0.0);
        for (h, weight) in [
            (eps, 8.0),
            (-eps, -8.0),
            (2.0 * eps, -1.0),
            (-2.0 * eps, 1.0),
        ] {
            let base = if ramp { &self.now } else { &self.values };
            self.scratch.copy_from_slice(base);
            for (&vr, &d) in knowns.iter().zip(dv) {
                self.scratch[vr as usize] += h * d;
            }
            self.sim
                .compute_outputs(&mut self.scratch)
                .map_err(|e| Refusal::error(format!("{F}: {e}")))?;
            for (acc, y) in self.scratch2.iter_mut().zip(&self.scratch) {
                *acc += weight * y;
            }
        }
        for (o, &vr) in out.iter_mut().zip(unknowns) {
            *o = self.scratch2[vr as usize] / (12.0 * eps);
        }
        Ok(())
    }
}
