//! fmi2Get* and fmi2Set*: the per-value-reference slots that make the usual calls one short
//! pass, and the checked paths that produce the refusal messages.

use fmu_core::sim::{Role, StateInit, VarType};

use super::{FmiResult, Instance, Refusal};
use crate::state::MachineState;

/// What get/set need to know of a variable, in a few bytes per value reference, so that the
/// per-step calls skip the full variable table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Slot {
    pub(super) ty: VarType,
    pub(super) class: Class,
    /// Whether initialization may replace the start value (a state with initial="approx").
    pub(super) approx: bool,
    /// Inclusive minimum (−∞ when there is none).
    pub(super) min: f64,
    /// Inclusive maximum (+∞ when there is none).
    pub(super) max: f64,
}

/// The role of a variable, as far as get and set care.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Class {
    Parameter,
    Input,
    State,
    Output,
}

impl Slot {
    /// The slot of `v`.
    pub(super) fn of(v: &fmu_core::sim::Variable) -> Slot {
        Slot {
            ty: v.ty,
            class: match v.role {
                Role::Parameter => Class::Parameter,
                Role::Input => Class::Input,
                Role::State { .. } => Class::State,
                Role::Output { .. } => Class::Output,
            },
            approx: matches!(
                v.role,
                Role::State {
                    init: StateInit::Approx { .. },
                    ..
                }
            ),
            min: v.min.unwrap_or(f64::NEG_INFINITY),
            max: v.max.unwrap_or(f64::INFINITY),
        }
    }

    /// Whether a set of `x` as a `ty` value is accepted (before the end of initialization when
    /// `before_init_end`): exactly what the checked path of `set_values` accepts, without its
    /// messages.
    #[inline(always)]
    fn accepts(&self, ty: VarType, x: f64, before_init_end: bool) -> bool {
        let role_ok = match self.class {
            Class::Input => true,
            Class::Parameter | Class::State => before_init_end,
            Class::Output => false,
        };
        self.ty == ty && role_ok && x.is_finite() && !(x < self.min) && !(x > self.max)
    }
}

impl Instance {
    /// The variable `vr`, refused (with the message naming the call `fname`) when it is unknown
    /// or not of base type `ty`.
    pub(super) fn variable(
        &self,
        vr: u32,
        ty: VarType,
        fname: &str,
    ) -> FmiResult<&fmu_core::sim::Variable> {
        let v = self.info.variables.get(vr as usize).ok_or_else(|| {
            Refusal::error(format!(
                "{fname}: unknown value reference {vr} (the model {} has value references 0..{})",
                self.info.name,
                self.info.variables.len() - 1
            ))
        })?;
        if v.ty != ty {
            return Err(Refusal::error(format!(
                "{fname}: value reference {vr} ({}) is a {:?} variable, not {ty:?}",
                v.name, v.ty
            )));
        }
        Ok(v)
    }

    /// Recomputes the outputs in initialization mode, where parameters and start values may have

    /// Values of `vrs` of base type `ty` (as f64), written through `put`.
    #[inline]
    pub fn get_values(
        &mut self,
        vrs: &[u32],
        ty: VarType,
        fname: &str,
        mut put: impl FnMut(usize, f64),
    ) -> FmiResult {
        // The usual case, in two short passes: every value reference known, of this type, and
        // no output whose value is still to be computed; then the copies. Anything else (a
        // refusal, or outputs to compute first) takes the checked path. Nothing is written
        // through `put` before the checks pass.
        let ready = self.outputs_valid || self.state == MachineState::Instantiated;
        let n = self.values.len().min(self.slots.len());
        let fast = vrs.iter().all(|&vr| {
            (vr as usize) < n && {
                let s = &self.slots[vr as usize];
                s.ty == ty && (ready || s.class != Class::Output)
            }
        });
        if !fast {
            return self.get_values_checked(vrs, ty, fname, put);
        }
        for (i, &vr) in vrs.iter().enumerate() {
            put(i, self.values[vr as usize]);
        }
        Ok(())
    }

    /// [`Self::get_values`] with the checks first: the refusal of an unknown value reference
    /// or a wrong type, and the outputs computed before any is read.
    #[inline(never)]
    fn get_values_checked(
        &mut self,
        vrs: &[u32],
        ty: VarType,
        fname: &str,
        mut put: impl FnMut(usize, f64),
    ) -> FmiResult {
        let mut needs_outputs = false;
        for &vr in vrs {
            match self.slots.get(vr as usize) {
                Some(s) if s.ty == ty => needs_outputs |= s.class == Class::Output,
                // Unknown or of another type: the refusal with its message.
                _ => {
                    self.variable(vr, ty, fname)?;
                }
            }
        }
        if needs_outputs && self.state != MachineState::Instantiated {
            self.refresh_outputs()
                .map_err(|r| Refusal::error(format!("{fname}: {}", r.message)))?;
        }
        for (i, &vr) in vrs.iter().enumerate() {
            put(i, self.values[vr as usize]);
        }
        Ok(())
    }

    /// Sets `vrs` of base type `ty` to `vals` (already as f64), applying the causality and
    /// variability rules. All-or-nothing: nothing is written unless every value is accepted.
    #[inline]
    pub fn set_values(&mut self, vrs: &[u32], vals: &[f64], ty: VarType, fname: &str) -> FmiResult {
        // One pass in the usual case (a few values, all accepted): each is checked and written,
        // its old value kept; the first one refused puts the old values back and leaves the
        // refusal to the checked path.
        const FAST: usize = 16;
        if vrs.len() > FAST || vals.len() < vrs.len() {
            return self.set_values_checked(vrs, vals, ty, fname);
        }
        let before_init_end = matches!(
            self.state,
            MachineState::Instantiated | MachineState::InitializationMode
        );
        let mut old = [0.0; FAST];
        for (i, (&vr, &x)) in vrs.iter().zip(vals).enumerate() {
            let accepted = match (
                self.slots.get(vr as usize),
                self.values.get_mut(vr as usize),
            ) {
                (Some(s), Some(v)) if s.accepts(ty, x, before_init_end) => {
                    old[i] = std::mem::replace(v, x);
                    true
                }
                _ => false,
            };
            if !accepted {
                for (j, &vr) in vrs[..i].iter().enumerate().rev() {
                    self.values[vr as usize] = old[j];
                }
                return self.set_values_checked(vrs, vals, ty, fname);
            }
        }
        // Outputs with direct feedthrough (the accelerations) follow new inputs at the next get;
        // computed lazily, so a master that sets inputs and steps pays nothing for it.
        self.outputs_valid = false;
        self.outputs_after_step = false;
        self.end_ramp();
        Ok(())
    }

    /// [`Self::set_values`] with every check before any write, and the refusal's message.
    #[inline(never)]
    fn set_values_checked(
        &mut self,
        vrs: &[u32],
        vals: &[f64],
        ty: VarType,
        fname: &str,
    ) -> FmiResult {
        let before_init_end = matches!(
            self.state,
            MachineState::Instantiated | MachineState::InitializationMode
        );
        for (&vr, &x) in vrs.iter().zip(vals) {
            // The fast path accepts exactly what the checks below accept; anything else goes
            // through them for its refusal message.
            if self
                .slots
                .get(vr as usize)
                .is_some_and(|s| s.accepts(ty, x, before_init_end))
            {
                continue;
            }
            let v = self.variable(vr, ty, fname)?;
            match v.role {
                Role::Parameter if !before_init_end => {
                    return Err(Refusal::error(format!(
                        "{fname}: {} is a fixed parameter; it can be set only before fmi2ExitInitializationMode (state is {})",
                        v.name,
                        self.state.name_in(self.version)
                    )))
                }
                Role::State { .. } if !before_init_end => {
                    return Err(Refusal::error(format!(
                        "{fname}: {} is a state; its start value can be set only before fmi2ExitInitializationMode (use fmi2SetFMUstate to change the state later)",
                        v.name
                    )))
                }
                Role::Output { .. } => {
                    return Err(Refusal::error(format!("{fname}: {} is a calculated output and cannot be set", v.name)))
                }
                _ => {}
            }
            if !x.is_finite() {
                return Err(Refusal::error(format!(
                    "{fname}: refusing {x} for {}: values must be finite",
                    v.name
                )));
            }
            if let Some(min) = v.min.filter(|m| x < *m) {
                return Err(Refusal::error(format!(
                    "{fname}: {} = {x} is below its minimum {min}",
                    v.name
                )));
            }
            if let Some(max) = v.max.filter(|m| x > *m) {
                return Err(Refusal::error(format!(
                    "{fname}: {} = {x} is above its maximum {max}",
                    v.name
                )));
            }
        }
        for (&vr, &x) in vrs.iter().zip(vals) {
            self.values[vr as usize] = x;
        }
        // Outputs with direct feedthrough (the accelerations) follow new inputs at the next get;
        // computed lazily, so a master that sets inputs and steps pays nothing for it.
        self.outputs_valid = false;
        self.outputs_after_step = false;
        self.end_ramp();
        Ok(())
    }

    /// fmi2GetString: this library's models have no String variables.
    pub fn get_string(&mut self, vrs: &[u32], fname: &str) -> FmiResult {
        match vrs.first() {
            None => Ok(()),
            Some(&vr) => match self.info.variables.get(vr as usize) {
                Some(v) => Err(Refusal::error(format!(
                    "{fname}: value reference {vr} ({}) is a {:?} variable, not String",
                    v.name, v.ty
                ))),
                None => Err(Refusal::error(format!(
                    "{fname}: unknown value reference {vr}"
                ))),
            },
        }
    }
}
