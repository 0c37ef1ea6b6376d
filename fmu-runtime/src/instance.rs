//! One FMU instance and its safe methods, named after the fmi2 calls. Raw pointers never reach
//! this module: `ffi.rs` turns them into slices first.
//!
//! Every refused call returns a [`Refusal`] and changes nothing: arguments are checked before
//! anything is written, so the instance stays usable (a stricter guarantee than the standard's,
//! which allows an FMU to be unusable after fmi2Error).

use std::ffi::CString;

use fmi::{fmi2CallbackFunctions, fmi2String, Status};
use fmu_core::sim::{ModelInfo, Role, Simulation, StateInit, VarType};
use fmu_core::IntegratorError;

use crate::state::{Call, MachineState};
use fmu_registry::registry::ModelEntry;
use fmu_registry::LogCategory;

/// Why a call was refused or failed: the status to return and the message to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    /// fmi2Error, fmi2Discard, ...
    pub status: Status,
    /// Human-readable reason, logged through the importer's logger.
    pub message: String,
}

impl Refusal {
    /// A refusal with fmi2Error.
    pub fn error(message: impl Into<String>) -> Self {
        Refusal {
            status: Status::Error,
            message: message.into(),
        }
    }

    /// A refusal with fmi2Discard.
    pub fn discard(message: impl Into<String>) -> Self {
        Refusal {
            status: Status::Discard,
            message: message.into(),
        }
    }
}

/// Result of a safe method.
pub type FmiResult<T = ()> = Result<T, Refusal>;

/// What get/set need to know of a variable, in a few bytes per value reference, so that the
/// per-step calls skip the full variable table.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slot {
    ty: VarType,
    class: Class,
    /// Whether initialization may replace the start value (a state with initial="approx").
    approx: bool,
    /// Inclusive minimum (−∞ when there is none).
    min: f64,
    /// Inclusive maximum (+∞ when there is none).
    max: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Class {
    Parameter,
    Input,
    State,
    Output,
}

impl Slot {
    fn of(v: &fmu_core::sim::Variable) -> Slot {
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

/// A saved FMU state (fmi2GetFMUstate), owned by the instance that made it.
pub struct Snapshot {
    pub(crate) state: MachineState,
    pub(crate) time: f64,
    pub(crate) values: Vec<f64>,
    pub(crate) input_derivs: Vec<f64>,
    /// See [`Instance`]'s field of the same name.
    pub(crate) ramp_from: Option<f64>,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) tolerance: Option<f64>,
    pub(crate) wants_terminate: bool,
    /// Whether `values` holds the calculated outputs of its state (false: compute them when
    /// read).
    pub(crate) outputs_valid: bool,
    pub(crate) sim: Box<dyn Simulation>,
}

/// One instance of a model.
pub struct Instance {
    pub(crate) name: CString,
    pub(crate) guid: String,
    pub(crate) info: ModelInfo,
    entry: ModelEntry,
    callbacks: fmi2CallbackFunctions,
    logging_on_at_instantiate: bool,
    logging_on: bool,
    categories: [bool; LogCategory::COUNT],
    pub(crate) state: MachineState,
    pub(crate) time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    tolerance: Option<f64>,
    pub(crate) values: Vec<f64>,
    input_derivs: Vec<f64>,
    /// Whether `input_derivs` may hold a non-zero value (so that a step clears it only then).
    input_derivs_set: bool,
    /// The start of the last step while its input ramp still describes the inputs at the
    /// current time: each input is then `values + input_derivs · (time − ramp_from)`, which is
    /// what the outputs, their derivatives and the directional derivatives see. None when the
    /// derivatives in `input_derivs` (if any) are set for the next step and apply from now.
    ramp_from: Option<f64>,
    /// The values at the current time when a ramp applies ([`Instance::fill_now`]).
    now: Vec<f64>,
    /// Base type, role class and minimum of every value reference: the get/set fast path.
    slots: Vec<Slot>,
    scratch: Vec<f64>,
    scratch2: Vec<f64>,
    sim: Box<dyn Simulation>,
    /// Whether `values` holds the calculated outputs of the current state and inputs.
    outputs_valid: bool,
    /// Whether the outputs to compute are those after the last fmi2DoStep (the model's
    /// `step_outputs`, with the inputs as the step had them at its end) rather than those of the
    /// values as they are (`compute_outputs`, after a set).
    outputs_after_step: bool,
    last_step_status: Status,
    wants_terminate: bool,
    /// FMU states made by this instance and not yet freed; checked before any pointer the
    /// importer hands back is dereferenced.
    pub(crate) snapshots: Vec<*mut Snapshot>,
}

// The raw snapshot pointers are owned by the instance; nothing is shared between instances.
unsafe impl Send for Instance {}

/// Relative closeness used for communication points and the stop time (FMI-PITFALLS 12).
fn is_close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

impl Instance {
    /// A new instance in state Instantiated.
    pub fn new(
        name: CString,
        guid: String,
        info: ModelInfo,
        entry: ModelEntry,
        callbacks: fmi2CallbackFunctions,
        logging_on: bool,
    ) -> Self {
        let values = info.start_values();
        let n = values.len();
        Instance {
            name,
            guid,
            entry,
            callbacks,
            logging_on_at_instantiate: logging_on,
            logging_on,
            categories: [true; LogCategory::COUNT],
            state: MachineState::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            input_derivs: vec![0.0; n],
            input_derivs_set: false,
            ramp_from: None,
            now: vec![0.0; n],
            slots: info.variables.iter().map(Slot::of).collect(),
            scratch: vec![0.0; n],
            scratch2: vec![0.0; n],
            values,
            sim: (entry.create)(),
            outputs_valid: false,
            outputs_after_step: false,
            last_step_status: Status::Ok,
            wants_terminate: false,
            snapshots: Vec::new(),
            info,
        }
    }

    /// Sends a message to the importer's logger. Refusals (Error, Discard, Warning, Fatal) are
    /// always sent, also with logging off; chatter categories only when logging is on and the
    /// category is enabled. A null logger is tolerated.
    pub fn log(&self, status: Status, category: LogCategory, message: &str) {
        let always = matches!(
            status,
            Status::Warning | Status::Discard | Status::Error | Status::Fatal
        );
        if !always && !(self.logging_on && self.categories[category.index()]) {
            return;
        }
        let Some(logger) = self.callbacks.logger else {
            return;
        };
        let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
        // SAFETY: the logger is the importer's callback from fmi2Instantiate; every string passed
        // is NUL-terminated and lives across the call; the text goes through "%s", so a '%' in it
        // is harmless.
        unsafe {
            logger(
                self.callbacks.componentEnvironment,
                self.name.as_ptr(),
                status.code(),
                category.c_name().as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            );
        }
    }

    /// Logs a refusal in the category of its status.
    pub fn log_refusal(&self, r: &Refusal) {
        let c = match r.status {
            Status::Discard => LogCategory::StatusDiscard,
            Status::Warning => LogCategory::StatusWarning,
            Status::Fatal => LogCategory::StatusFatal,
            _ => LogCategory::StatusError,
        };
        self.log(r.status, c, &r.message);
    }

    /// Logs a call in category logCalls, formatting only when it will be sent.
    #[inline]
    pub fn log_call(&self, f: impl FnOnce() -> String) {
        if self.logging_on
            && self.categories[LogCategory::Calls.index()]
            && self.callbacks.logger.is_some()
        {
            self.log(Status::Ok, LogCategory::Calls, &f());
        }
    }

    /// Checks the state machine for `call` (named `fname` in the message).
    #[inline]
    pub fn check_state(&self, call: Call, fname: &str) -> FmiResult {
        if call.allowed_in(self.state) {
            Ok(())
        } else {
            Err(self.state_refusal(fname))
        }
    }

    #[cold]
    #[inline(never)]
    fn state_refusal(&self, fname: &str) -> Refusal {
        Refusal::error(format!(
            "{fname}: not allowed in state {}",
            self.state.name()
        ))
    }

    /// Moves to the error state (after an internal failure).
    pub fn enter_error_state(&mut self) {
        self.state = MachineState::Error;
    }

    // --- lifecycle ------------------------------------------------------------------------

    /// fmi2SetDebugLogging.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[fmi2String]) -> FmiResult {
        let mut names = Vec::with_capacity(categories.len());
        for &c in categories {
            if c.is_null() {
                return Err(Refusal::error(
                    "fmi2SetDebugLogging: a category name is a null pointer",
                ));
            }
            // SAFETY: non-null, NUL-terminated by the caller's contract.
            let s = unsafe { std::ffi::CStr::from_ptr(c) }
                .to_string_lossy()
                .into_owned();
            match LogCategory::from_name(&s) {
                Some(c) => names.push(c.index()),
                None => {
                    let known: Vec<&str> = LogCategory::ALL.iter().map(|c| c.name()).collect();
                    return Err(Refusal::error(format!(
                        "fmi2SetDebugLogging: unknown log category {s:?}; the categories are {}",
                        known.join(", ")
                    )));
                }
            }
        }
        // No categories: all of them on or off. Categories with loggingOn: exactly those are
        // logged. Categories with loggingOff: those are switched off, the others stay.
        if names.is_empty() {
            self.logging_on = on;
            self.categories = [on; LogCategory::COUNT];
        } else if on {
            self.logging_on = true;
            self.categories = [false; LogCategory::COUNT];
            for i in names {
                self.categories[i] = true;
            }
        } else {
            for i in names {
                self.categories[i] = false;
            }
        }
        Ok(())
    }

    /// fmi2SetupExperiment.
    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> FmiResult {
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return Err(Refusal::error(format!(
                    "fmi2SetupExperiment: tolerance {t} must be positive and finite"
                )));
            }
        }
        if !start.is_finite() {
            return Err(Refusal::error(format!(
                "fmi2SetupExperiment: startTime {start} is not finite"
            )));
        }
        if let Some(s) = stop {
            if !(s.is_finite() && s >= start) {
                return Err(Refusal::error(format!(
                    "fmi2SetupExperiment: stopTime {s} must be finite and not before startTime {start}"
                )));
            }
        }
        self.tolerance = tolerance;
        self.start_time = start;
        self.stop_time = stop;
        self.time = start;
        Ok(())
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> FmiResult {
        self.sim
            .load_parameters(&self.values)
            .map_err(|e| Refusal::error(format!("fmi2EnterInitializationMode: {e}")))?;
        self.state = MachineState::InitializationMode;
        self.outputs_valid = false;
        self.outputs_after_step = false;
        Ok(())
    }

    /// fmi2ExitInitializationMode: sets up the integrator from the start values.
    pub fn exit_initialization_mode(&mut self) -> FmiResult {
        // Work on a copy so that a failure leaves the values as the importer set them.
        self.scratch.copy_from_slice(&self.values);
        self.sim
            .initialize(&mut self.scratch, self.start_time, self.tolerance)
            .map_err(|e| Refusal::error(format!("fmi2ExitInitializationMode: {e}")))?;
        self.check_start_values_kept()?;
        self.values.copy_from_slice(&self.scratch);
        self.time = self.start_time;
        self.state = MachineState::StepComplete;
        self.outputs_valid = true;
        self.last_step_status = Status::Ok;
        self.wants_terminate = false;
        let summary = self.sim.solver_summary();
        self.log(
            Status::Ok,
            LogCategory::Solver,
            &format!("initialized at t = {} s; integrator: {summary}", self.time),
        );
        Ok(())
    }

    /// Compares the values after initialization (in `scratch`) with those the importer set (in
    /// `values`): a parameter, an input or a state with initial="exact" must keep its start
    /// value bit for bit; the states initialization replaced (initial="approx") are logged with
    /// their old and new values.
    fn check_start_values_kept(&self) -> FmiResult {
        let mut replaced = Vec::new();
        for (k, s) in self.slots.iter().enumerate() {
            let (old, new) = (self.values[k], self.scratch[k]);
            if s.class == Class::Output || old.to_bits() == new.to_bits() {
                continue;
            }
            let name = &self.info.variables[k].name;
            if !s.approx {
                return Err(Refusal::error(format!(
                    "fmi2ExitInitializationMode: initialization changed {name} from {old} to {new}, but its start value is exact; this is a defect of the model {}",
                    self.info.name
                )));
            }
            replaced.push(format!("{name} {old} -> {new}"));
        }
        if !replaced.is_empty() {
            self.log(
                Status::Ok,
                LogCategory::Initialization,
                &format!(
                    "fmi2ExitInitializationMode: initialization replaced the start values (initial=\"approx\") of {}",
                    replaced.join(", ")
                ),
            );
        }
        Ok(())
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> FmiResult {
        let s = self.sim.stats();
        self.log(
            Status::Ok,
            LogCategory::Solver,
            &format!(
                "terminated at t = {} s: {} accepted and {} rejected steps, {} right-hand-side evaluations",
                self.time, s.accepted, s.rejected, s.rhs_evals
            ),
        );
        self.state = MachineState::Terminated;
        Ok(())
    }

    /// fmi2Reset: back to the state right after fmi2Instantiate, time included. FMU states made
    /// before stay valid (they are owned by the instance until freed).
    pub fn reset(&mut self) -> FmiResult {
        self.values = self.info.start_values();
        self.input_derivs.iter_mut().for_each(|d| *d = 0.0);
        self.input_derivs_set = false;
        self.ramp_from = None;
        self.sim = (self.entry.create)();
        self.state = MachineState::Instantiated;
        self.time = 0.0;
        self.start_time = 0.0;
        self.stop_time = None;
        self.tolerance = None;
        self.outputs_valid = false;
        self.outputs_after_step = false;
        self.last_step_status = Status::Ok;
        self.wants_terminate = false;
        self.logging_on = self.logging_on_at_instantiate;
        self.categories = [true; LogCategory::COUNT];
        Ok(())
    }

    // --- get / set ------------------------------------------------------------------------

    fn variable(&self, vr: u32, ty: VarType, fname: &str) -> FmiResult<&fmu_core::sim::Variable> {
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
    /// changed since the last computation.
    fn refresh_outputs(&mut self) -> FmiResult {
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
                        self.state.name()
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

    // --- stepping -------------------------------------------------------------------------

    /// fmi2DoStep.
    pub fn do_step(&mut self, t: f64, h: f64) -> FmiResult {
        if !(h.is_finite() && h > 0.0) {
            return Err(Refusal::error(format!(
                "fmi2DoStep: communicationStepSize {h} must be positive and finite"
            )));
        }
        if !t.is_finite() || !is_close(t, self.time) {
            return Err(Refusal::error(format!(
                "fmi2DoStep: currentCommunicationPoint {t} is not the current time {} of the FMU",
                self.time
            )));
        }
        let mut t_end = t + h;
        if let Some(stop) = self.stop_time {
            if t_end > stop && !is_close(t_end, stop) {
                return Err(Refusal::error(format!(
                    "fmi2DoStep: a step from {t} by {h} ends at {t_end}, past the stopTime {stop} of fmi2SetupExperiment"
                )));
            }
            if t_end > stop {
                t_end = stop;
            }
        }
        if !(t_end > self.time) {
            return Err(Refusal::error(format!(
                "fmi2DoStep: step size {h} is too small to advance the time {t}"
            )));
        }
        let t0 = self.time;
        // Derivatives that ramped the inputs over the last step do not apply to this one.
        self.end_ramp();
        let result = self
            .sim
            .do_step(&mut self.values, t_end, &self.input_derivs);
        // After the step its ramp describes the inputs at the new time, until the next set.
        self.ramp_from = self.input_derivs_set.then_some(t0);
        match result {
            Ok(()) => {
                self.time = t_end;
                self.last_step_status = Status::Ok;
                // A model with lazy outputs computes them at the first get that asks for one.
                self.outputs_valid = !self.sim.lazy_outputs();
                self.outputs_after_step = true;
                Ok(())
            }
            Err(e) => {
                self.time = e.last_successful_time().unwrap_or_else(|| self.sim.time());
                self.state = MachineState::StepFailed;
                self.last_step_status = Status::Discard;
                self.outputs_valid = !self.sim.lazy_outputs();
                self.outputs_after_step = true;
                self.wants_terminate = !e.is_recoverable();
                Err(Refusal::discard(discard_message(&e, t, t_end, self.time)))
            }
        }
    }

    /// fmi2SetRealInputDerivatives: first derivatives extrapolate the inputs linearly over the
    /// next communication step. Derivatives of order 2 and higher are accepted and ignored, with
    /// fmi2Warning and a logged reason (the FMU declares canInterpolateInputs, which allows any
    /// order, and uses only the first).
    pub fn set_real_input_derivatives(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        vals: &[f64],
    ) -> FmiResult<Status> {
        const F: &str = "fmi2SetRealInputDerivatives";
        let mut ignored = false;
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(vals) {
            let v = self.variable(vr, VarType::Real, F)?;
            if v.role != Role::Input {
                return Err(Refusal::error(format!("{F}: {} is not an input", v.name)));
            }
            if order < 1 {
                return Err(Refusal::error(format!(
                    "{F}: derivative order {order} for {}: the order of a derivative is at least 1",
                    v.name
                )));
            }
            if !x.is_finite() {
                return Err(Refusal::error(format!(
                    "{F}: refusing {x} for the derivative of {}: values must be finite",
                    v.name
                )));
            }
            ignored |= order > 1;
        }
        // Derivatives of the last step's ramp give way to those set for the next step.
        self.end_ramp();
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(vals) {
            if order == 1 {
                self.input_derivs[vr as usize] = x;
                self.input_derivs_set = true;
            }
        }
        if !ignored {
            return Ok(Status::Ok);
        }
        let names: Vec<String> = vrs
            .iter()
            .zip(orders)
            .filter(|(_, &o)| o > 1)
            .map(|(&vr, &o)| format!("order {o} of {}", self.info.variables[vr as usize].name))
            .collect();
        self.log(
            Status::Warning,
            LogCategory::StatusWarning,
            &format!(
                "{F}: ignored {} (this FMU extrapolates its inputs with their first derivatives only)",
                names.join(", ")
            ),
        );
        Ok(Status::Warning)
    }

    /// Ends the last step's input ramp, if one applies: its derivatives no longer apply, and
    /// outputs computed for its end give way to those of the values as they are set.
    #[inline]
    fn end_ramp(&mut self) {
        if self.ramp_from.take().is_some() {
            self.clear_ramp();
        }
    }

    /// The out-of-line part of [`Self::end_ramp`].
    #[inline(never)]
    fn clear_ramp(&mut self) {
        if std::mem::take(&mut self.input_derivs_set) {
            self.input_derivs.iter_mut().for_each(|d| *d = 0.0);
        }
        if self.outputs_after_step {
            self.outputs_valid = false;
            self.outputs_after_step = false;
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

    /// fmi2GetDirectionalDerivative: Σ_j ∂unknown_i/∂known_j · dv_j by central differences of the
    /// output function (outputs as functions of states and inputs at the current instant).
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
        let base = if self.fill_now() {
            &self.now
        } else {
            &self.values
        };
        let scale = knowns
            .iter()
            .fold(1.0f64, |a, &vr| a.max(base[vr as usize].abs()));
        let eps = 1e-6 * scale / norm;
        self.scratch.copy_from_slice(base);
        self.scratch2.copy_from_slice(base);
        for (&vr, &d) in knowns.iter().zip(dv) {
            self.scratch[vr as usize] += eps * d;
            self.scratch2[vr as usize] -= eps * d;
        }
        self.sim
            .compute_outputs(&mut self.scratch)
            .map_err(|e| Refusal::error(format!("{F}: {e}")))?;
        self.sim
            .compute_outputs(&mut self.scratch2)
            .map_err(|e| Refusal::error(format!("{F}: {e}")))?;
        for (i, &vr) in unknowns.iter().enumerate() {
            out[i] = (self.scratch[vr as usize] - self.scratch2[vr as usize]) / (2.0 * eps);
        }
        Ok(())
    }

    // --- status ---------------------------------------------------------------------------

    /// fmi2GetStatus(fmi2DoStepStatus): the status of the last fmi2DoStep.
    pub fn do_step_status(&self) -> Status {
        self.last_step_status
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&self) -> f64 {
        self.time
    }

    /// fmi2GetBooleanStatus(fmi2Terminated): true after a discarded step the model cannot go on
    /// from (see [`IntegratorError::is_recoverable`]); false after one a restored FMU state and
    /// shorter steps get past (the step budget ran out).
    pub fn terminated(&self) -> bool {
        self.wants_terminate
    }

    // --- FMU states -----------------------------------------------------------------------

    /// Computes outputs left for later (lazy), so that a snapshot carries them; a failure
    /// leaves them marked as not computed.
    fn settle_outputs(&mut self) {
        if !self.outputs_valid && self.outputs_after_step {
            let _ = self.refresh_outputs();
        }
    }

    /// A copy of everything that evolves.
    pub fn snapshot(&mut self) -> Snapshot {
        self.settle_outputs();
        Snapshot {
            state: self.state,
            time: self.time,
            values: self.values.clone(),
            input_derivs: self.input_derivs.clone(),
            ramp_from: self.ramp_from,
            start_time: self.start_time,
            stop_time: self.stop_time,
            tolerance: self.tolerance,
            wants_terminate: self.wants_terminate,
            outputs_valid: self.outputs_valid,
            sim: self.sim.clone_box(),
        }
    }

    /// Copies `s` into `dst`, reusing its buffers.
    pub fn snapshot_into(&mut self, dst: &mut Snapshot) {
        self.settle_outputs();
        dst.state = self.state;
        dst.time = self.time;
        dst.values.clone_from(&self.values);
        dst.input_derivs.clone_from(&self.input_derivs);
        dst.ramp_from = self.ramp_from;
        dst.start_time = self.start_time;
        dst.stop_time = self.stop_time;
        dst.tolerance = self.tolerance;
        dst.wants_terminate = self.wants_terminate;
        dst.outputs_valid = self.outputs_valid;
        dst.sim = self.sim.clone_box();
    }

    /// Restores a snapshot (fmi2SetFMUstate).
    pub fn restore(&mut self, s: &Snapshot) {
        self.state = match s.state {
            // A state saved in the error state restores to the last consistent one it had.
            MachineState::Error => MachineState::StepFailed,
            st => st,
        };
        self.time = s.time;
        self.values.clone_from(&s.values);
        self.input_derivs.clone_from(&s.input_derivs);
        self.input_derivs_set = true;
        self.ramp_from = s.ramp_from;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.tolerance = s.tolerance;
        self.wants_terminate = s.wants_terminate;
        self.sim = s.sim.clone_box();
        self.outputs_valid = s.outputs_valid
            && self.state != MachineState::Instantiated
            && self.state != MachineState::InitializationMode;
        self.outputs_after_step = false;
        self.last_step_status = if self.state == MachineState::StepFailed {
            Status::Discard
        } else {
            Status::Ok
        };
    }

    /// A fresh simulation object of this model (for deserialization).
    pub fn new_simulation(&self) -> Box<dyn Simulation> {
        (self.entry.create)()
    }
}

fn discard_message(e: &IntegratorError, t: f64, t_end: f64, t_ok: f64) -> String {
    let next = if e.is_recoverable() {
        "fmi2Terminated is false: restore a saved FMU state and take shorter communication steps, or reset the instance"
    } else {
        "the model cannot go on from this state, so fmi2Terminated is true: call fmi2Terminate, or restore an earlier FMU state or reset the instance and change the inputs"
    };
    format!(
        "fmi2DoStep from {t} s to {t_end} s failed: {e}. The state is kept at the last successful time {t_ok} s \
         (fmi2GetRealStatus(fmi2LastSuccessfulTime)); {next}"
    )
}

impl Drop for Instance {
    fn drop(&mut self) {
        for p in self.snapshots.drain(..) {
            // SAFETY: every pointer in `snapshots` came from Box::into_raw and is freed only here
            // or in fmi2FreeFMUstate, which removes it from the list first.
            drop(unsafe { Box::from_raw(p) });
        }
    }
}
