//! The neutral interface between a model and an exporter: each model declares one variable table
//! (the single source of truth for value references, names, roles, units and start values) and
//! implements [`Simulation`], which works on a flat array of values indexed by value reference.
//!
//! The exporter (`fmu-export`) maps [`Role`] to FMI's causality, variability and initial, writes
//! modelDescription.xml from the same table, and dispatches get/set through it, so the library
//! and the XML cannot drift apart.

use crate::error::{IntegratorError, ModelError};
use crate::ode::Stats;

/// The base type of a variable. Integer and Boolean values are stored in the value array as
/// exact f64 (an i32 and 0.0/1.0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// A real number.
    Real,
    /// A 32-bit integer.
    Integer,
    /// A Boolean.
    Boolean,
}

/// What a variable is, in neutral terms.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// A parameter fixed once the simulation is initialized.
    Parameter,
    /// An input, continuous in time (Real) with a start value.
    Input,
    /// A continuous state, exposed as an output whose start value is the initial condition.
    /// `derivative_of` is the value reference of the state this one is the derivative of.
    State {
        /// Value reference of the variable this is the time derivative of.
        derivative_of: Option<u32>,
    },
    /// A computed output (a function of states, inputs and parameters, or an integral kept
    /// by the model such as a work).
    Output {
        /// Value reference of the state this output is the time derivative of.
        derivative_of: Option<u32>,
        /// Value references of the states and inputs this output depends on directly.
        depends_on: Vec<u32>,
    },
}

/// One row of the variable table.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name as in the FMU interface, e.g. `phi[1]`.
    pub name: String,
    /// Value reference: its position in the table (0-based).
    pub vr: u32,
    /// Base type.
    pub ty: VarType,
    /// Role.
    pub role: Role,
    /// Unit string as in MODEL.md (`""` for none).
    pub unit: &'static str,
    /// Start value (states, inputs, parameters).
    pub start: f64,
    /// Inclusive lower bound, if any.
    pub min: Option<f64>,
    /// Inclusive upper bound, if any.
    pub max: Option<f64>,
    /// Human-readable description, with frame and sign conventions.
    pub description: String,
}

/// Default experiment of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Experiment {
    /// Start time in s.
    pub start: f64,
    /// Stop time in s.
    pub stop: f64,
    /// Communication step in s.
    pub step: f64,
    /// Relative tolerance.
    pub tolerance: f64,
}

/// Static description of a model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelInfo {
    /// Model name, also the FMU's model identifier and file name.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Longer documentation (Markdown-ish plain text) for the FMU's documentation page.
    pub documentation: &'static str,
    /// The variable table; `variables[i].vr == i`.
    pub variables: Vec<Variable>,
    /// Default experiment.
    pub experiment: Experiment,
    /// A scenario for the documentation plot: start-value overrides (by name) and a caption.
    /// `None`: the plot shows the default experiment.
    pub example: Option<Example>,
}

/// A documented scenario of a model (start values that show its behaviour).
#[derive(Debug, Clone, PartialEq)]
pub struct Example {
    /// What the scenario shows.
    pub caption: &'static str,
    /// Start values to override, by variable name.
    pub start_values: Vec<(String, f64)>,
}

impl ModelInfo {
    /// The start values of every variable, indexed by value reference.
    pub fn start_values(&self) -> Vec<f64> {
        self.variables.iter().map(|v| v.start).collect()
    }

    /// Looks a variable up by name.
    pub fn by_name(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

/// A simulation instance of a model, driven by an exporter.
///
/// `values` is always the exporter's array of all variable values, indexed by value reference.
/// Methods read parameters, inputs and state start values from it and write states and outputs
/// back into it.
pub trait Simulation: Send {
    /// Reads and validates the parameters (before or during initialization).
    fn load_parameters(&mut self, values: &[f64]) -> Result<(), ModelError>;
    /// Computes every calculated output from the parameters last loaded and the states and
    /// inputs in `values`; a pure function of those. Must not allocate.
    fn compute_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError>;
    /// Sets up the integration at `t0` from the states in `values` (which it may change, e.g. to
    /// solve a static equilibrium), with the importer's relative tolerance if it gave one.
    fn initialize(
        &mut self,
        values: &mut [f64],
        t0: f64,
        tolerance: Option<f64>,
    ) -> Result<(), ModelError>;
    /// Integrates from the current time to exactly `t_end`, with the inputs in `values` and their
    /// time derivatives `input_derivatives` (indexed by value reference, zero where not set),
    /// which apply from the current time. Writes the states into `values`, and the calculated
    /// outputs too unless the model has [`Simulation::lazy_outputs`]. Must not allocate. On error, `time()` is the last successful time and `values` holds that state.
    fn do_step(
        &mut self,
        values: &mut [f64],
        t_end: f64,
        input_derivatives: &[f64],
    ) -> Result<(), IntegratorError>;
    /// Whether `do_step` leaves the calculated outputs to [`Simulation::step_outputs`], so that
    /// they are computed only when an importer reads them (false: `do_step` writes them).
    fn lazy_outputs(&self) -> bool {
        false
    }
    /// Writes the calculated outputs that belong to the state after the last `do_step` (the
    /// inputs as that step had them at its end) into `values`. Only called for a model with
    /// [`Simulation::lazy_outputs`]; must not allocate.
    fn step_outputs(&mut self, values: &mut [f64]) -> Result<(), ModelError> {
        self.compute_outputs(values)
    }
    /// Current time of the integrator in s.
    fn time(&self) -> f64;
    /// First time derivative of every Real variable (indexed by value reference; 0 for
    /// parameters) at the current state, with the given input derivatives.
    fn output_derivatives(
        &mut self,
        values: &[f64],
        input_derivatives: &[f64],
        out: &mut [f64],
    ) -> Result<(), ModelError>;
    /// Appends the model's internal state (integrator state included) to `out`.
    fn save_state(&self, out: &mut Vec<f64>);
    /// Restores a state written by `save_state`; refuses a slice of the wrong length or content.
    fn restore_state(&mut self, words: &[f64]) -> Result<(), ModelError>;
    /// A boxed copy (for fmi2GetFMUstate).
    fn clone_box(&self) -> Box<dyn Simulation>;
    /// Integrator statistics.
    fn stats(&self) -> Stats;
    /// A line that says which integrator and settings are in use, for the log.
    fn solver_summary(&self) -> String;
}
