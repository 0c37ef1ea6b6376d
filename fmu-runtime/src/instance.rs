//! One FMU instance and its safe methods, named after the fmi2 calls. Raw arrays never reach
//! this module: `ffi.rs` turns them into slices first; the FMU-state pointers the importer holds
//! are only compared, in [`Snapshots`], never dereferenced.
//!
//! This file holds the instance, its logging, its life cycle and stepping; the other concerns
//! have their own files: [`values`] (fmi2Get*/fmi2Set* and the per-variable slots), [`outputs`]
//! (the calculated outputs and their derivatives) and [`snapshot`] (FMU states).
//!
//! Every refused call returns a [`Refusal`] and changes nothing: arguments are checked before
//! anything is written, so the instance stays usable (a stricter guarantee than the standard's,
//! which allows an FMU to be unusable after fmi2Error).

use std::ffi::CString;

use fmi::{
    fmi2CallbackFunctions, fmi2String, fmi3InstanceEnvironment, fmi3LogMessageCallback, Status,
};
use fmu_core::sim::{ModelInfo, Role, Simulation, VarType};
use fmu_core::IntegratorError;
use fmu_registry::registry::ModelEntry;
use fmu_registry::LogCategory;

use crate::state::{Call, FmiVersion, Interface, MachineState};

mod fmi3;
mod model_exchange;
mod outputs;
mod snapshot;
mod values;

pub use snapshot::{Snapshot, Snapshots};
use values::{Class, Slot};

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

/// The importer's logger, as FMI 2.0 (in the callback functions) or FMI 3.0 (a function and the
/// instance environment) hands it over. Either may be null.
#[derive(Clone, Copy)]
pub enum Logger {
    /// FMI 2.0: `fmi2CallbackFunctions`, whose logger takes a format string.
    Fmi2(fmi2CallbackFunctions),
    /// FMI 3.0: `fmi3LogMessageCallback`, which takes the finished message.
    Fmi3 {
        /// Passed back as the callback's first argument.
        environment: fmi3InstanceEnvironment,
        /// The callback.
        log: fmi3LogMessageCallback,
    },
}

impl Logger {
    fn is_set(&self) -> bool {
        match self {
            Logger::Fmi2(cb) => cb.logger.is_some(),
            Logger::Fmi3 { log, .. } => log.is_some(),
        }
    }
}

/// One instance of a model.
pub struct Instance {
    pub(crate) name: CString,
    pub(crate) guid: String,
    pub(crate) info: ModelInfo,
    entry: ModelEntry,
    /// Model Exchange or Co-Simulation, as fmi2Instantiate's fmuType asked.
    pub(crate) interface: Interface,
    /// FMI 2.0 or FMI 3.0: which functions the importer calls, and which names the messages use.
    pub(crate) version: FmiVersion,
    /// The continuous states as value references (state, its derivative), in the order of the
    /// Model Exchange state vector ([`ModelInfo::continuous_states`]).
    continuous_states: Vec<(u32, u32)>,
    logger: Logger,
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
    /// FMU states made by this instance and not yet freed.
    pub(crate) snapshots: Snapshots,
}

// The importer's callbacks hold raw pointers (its component environment), which it hands over
// with the instance; FMI 2.0 lets it call one instance from different threads, one call at a time.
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
        interface: Interface,
        logger: Logger,
        logging_on: bool,
    ) -> Self {
        let values = info.start_values();
        let continuous_states = info.continuous_states();
        let n = values.len();
        Instance {
            name,
            guid,
            entry,
            interface,
            version: match logger {
                Logger::Fmi2(_) => FmiVersion::V2,
                Logger::Fmi3 { .. } => FmiVersion::V3,
            },
            continuous_states,
            logger,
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
            snapshots: Snapshots::default(),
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
        match self.logger {
            Logger::Fmi2(cb) => {
                let Some(logger) = cb.logger else {
                    return;
                };
                let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
                // SAFETY: the logger is the importer's callback from fmi2Instantiate; every
                // string passed is NUL-terminated and lives across the call; the text goes
                // through "%s", so a '%' in it is harmless.
                unsafe {
                    logger(
                        cb.componentEnvironment,
                        self.name.as_ptr(),
                        status.code(),
                        category.c_name().as_ptr(),
                        c"%s".as_ptr(),
                        text.as_ptr(),
                    );
                }
            }
            Logger::Fmi3 { environment, log } => {
                let Some(log) = log else {
                    return;
                };
                // The safe methods name the FMI 2.0 functions; an FMI 3.0 importer reads the
                // names it called.
                let text = crate::ffi3::fmi3_names(message);
                let text = CString::new(text.replace('\0', " ")).unwrap_or_default();
                // SAFETY: the callback is the importer's from fmi3Instantiate*; both strings are
                // NUL-terminated and live across the call (FMI 3.0 passes the finished message,
                // no format).
                unsafe {
                    log(
                        environment,
                        status.code(),
                        category.c_name().as_ptr(),
                        text.as_ptr(),
                    );
                }
            }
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
        if self.logging_on && self.categories[LogCategory::Calls.index()] && self.logger.is_set() {
            self.log(Status::Ok, LogCategory::Calls, &f());
        }
    }

    /// Checks the state machine for `call` (named `fname` in the message).
    #[inline]
    pub fn check_state(&self, call: Call, fname: &str) -> FmiResult {
        if call.allowed(self.version, self.state) && call.of().is_none_or(|i| i == self.interface) {
            Ok(())
        } else {
            Err(self.state_refusal(call, fname))
        }
    }

    /// Refuses a function of the other version of the standard (`fname` starts with `fmi2` or
    /// `fmi3`): an instance answers the functions of the version it was instantiated through.
    #[inline]
    pub fn check_version(&self, fname: &str) -> FmiResult {
        let v3 = fname.as_bytes().get(3) == Some(&b'3');
        if v3 == (self.version == FmiVersion::V3) {
            return Ok(());
        }
        // The function's name without its prefix, so that the FMI 3.0 logger's renaming of
        // fmi2 names leaves the message as it is.
        let (called, own) = if v3 { ("3.0", "2.0") } else { ("2.0", "3.0") };
        Err(Refusal::error(format!(
            "the FMI {called} function {} was called, but this instance was instantiated through FMI {own}; call the FMI {own} functions",
            fname.get(4..).unwrap_or(fname)
        )))
    }

    #[cold]
    #[inline(never)]
    fn state_refusal(&self, call: Call, fname: &str) -> Refusal {
        match call.of() {
            // FMI 3.0 has an event mode in Co-Simulation too; this FMU does not offer it.
            Some(_)
                if call == Call::EnterEventMode
                    && self.version == FmiVersion::V3
                    && self.interface == Interface::CoSimulation =>
            {
                Refusal::error(format!(
                    "{fname}: this FMU has no event mode in Co-Simulation (hasEventMode=\"false\"); Co-Simulation instances stay in Step Mode"
                ))
            }
            Some(i) if i != self.interface => Refusal::error(format!(
                "{fname}: a {} function, but this instance was instantiated for {} (fmuType of fmi2Instantiate)",
                i.name(),
                self.interface.name()
            )),
            _ => Refusal::error(format!(
                "{fname}: not allowed in state {} ({})",
                self.state.name_in(self.version),
                self.interface.name()
            )),
        }
    }

    /// Moves to the error state (after an internal failure).
    #[inline]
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
        // Evaluations before the end of initialization (Model Exchange's derivatives and event
        // indicators in Initialization Mode) are at the start time.
        self.sim.set_time(start);
        Ok(())
    }

    /// The experiment fmi2SetupExperiment set: (tolerance, start time, stop time, time), so that
    /// fmi3EnterInitializationMode, which sets it and then enters Initialization Mode, can put it
    /// back when entering fails.
    pub(crate) fn experiment(&self) -> (Option<f64>, f64, Option<f64>, f64) {
        (self.tolerance, self.start_time, self.stop_time, self.time)
    }

    /// Puts back an experiment saved by [`Instance::experiment`].
    pub(crate) fn restore_experiment(&mut self, e: (Option<f64>, f64, Option<f64>, f64)) {
        (self.tolerance, self.start_time, self.stop_time, self.time) = e;
        self.sim.set_time(self.time);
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

    /// fmi2ExitInitializationMode: sets up the integrator from the start values (Co-Simulation),
    /// or the model's evaluations at the start time (Model Exchange, which then is in EventMode).
    pub fn exit_initialization_mode(&mut self) -> FmiResult {
        // Work on a copy so that a failure leaves the values as the importer set them.
        self.scratch.copy_from_slice(&self.values);
        let r = match self.interface {
            Interface::CoSimulation => {
                self.sim
                    .initialize(&mut self.scratch, self.start_time, self.tolerance)
            }
            Interface::ModelExchange => self
                .sim
                .initialize_model_exchange(&mut self.scratch, self.start_time),
        };
        r.map_err(|e| Refusal::error(format!("fmi2ExitInitializationMode: {e}")))?;
        self.check_start_values_kept()?;
        self.values.copy_from_slice(&self.scratch);
        self.time = self.start_time;
        self.outputs_valid = true;
        self.last_step_status = Status::Ok;
        self.wants_terminate = false;
        let how = match self.interface {
            Interface::CoSimulation => {
                self.state = MachineState::StepComplete;
                format!("integrator: {}", self.sim.solver_summary())
            }
            Interface::ModelExchange => {
                self.state = MachineState::EventMode;
                format!(
                    "Model Exchange with {} continuous states and {} event indicators; the importer integrates",
                    self.continuous_states.len(),
                    self.sim.event_indicator_count()
                )
            }
        };
        self.log(
            Status::Ok,
            LogCategory::Solver,
            &format!("initialized at t = {} s; {how}", self.time),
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
        if self.interface == Interface::ModelExchange {
            self.log(
                Status::Ok,
                LogCategory::Solver,
                &format!("terminated at t = {} s", self.time),
            );
            self.state = MachineState::Terminated;
            return Ok(());
        }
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
                // FMI 2.0 has a StepFailed state; FMI 3.0 has none: the instance stays in Step
                // Mode at lastSuccessfulTime, from where the importer may step on or terminate.
                self.state = match self.version {
                    FmiVersion::V2 => MachineState::StepFailed,
                    FmiVersion::V3 => MachineState::StepComplete,
                };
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
